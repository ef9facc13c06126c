//! What a scene is, independent of any GPU: the validated `Scene` value that every later stage
//! (GPU upload, per-frame plan, CPU reference) reads. Parsing and validation live in
//! `description`, meshes and MTL libraries in `mesh` and `primitives`, images in `texture`,
//! what loading tolerates in `warnings`, the scene made for a model opened alone in
//! `model_scene`.
//!
//! Conventions: right-handed world space, +Y up, metres are whatever the scene says; colours are
//! linear RGB; angles in the file are degrees, here radians where the field name says `_rad`.

pub mod assets;
pub mod camera;
pub mod description;
pub mod error;
pub mod light;
pub mod mesh;
pub mod model_scene;
pub mod primitives;
pub mod texture;
pub mod warnings;

use std::path::PathBuf;

use glam::{Mat4, Vec3};

pub use camera::Camera;
pub use error::InputError;
pub use light::{Light, LightKind, LightShadow, ShadowBias, ShadowFilter};
pub use mesh::Mesh;
pub use texture::TextureImage;
pub use warnings::Warnings;

/// Which specular lobe a material uses (S2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ShadingModel {
    /// `max(r·v, 0)^sn` with `r = reflect(-l, n)`.
    Phong,
    /// `max(n·h, 0)^sn` with `h = normalize(l + v)`.
    #[default]
    BlinnPhong,
}

/// A surface colour: a constant, or a texture sampled with the mesh's texture coordinates (S6).
#[derive(Clone, Debug, PartialEq)]
pub enum ColourSource {
    /// Linear RGB.
    Constant(Vec3),
    /// Index into `Scene::textures`; the image is sRGB-encoded and decoded to linear on sampling.
    Texture(usize),
}

/// A material: the surface side of S1 plus transparency (S9).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// R_xd.
    pub diffuse: ColourSource,
    /// R_xs.
    pub specular: ColourSource,
    /// sn (used as sn' with Blinn-Phong). Zero is allowed: the specular term is then 1 where lit.
    pub shininess: f32,
    /// 0 = fully transparent, 1 = opaque. Objects with alpha < 1 are drawn blended, after opaque ones.
    pub alpha: f32,
    /// A cut-out mask (alpha testing): index into `Scene::textures` of the image whose mask
    /// channel (`TextureImage::mask_channel`) removes the surface wherever it is below
    /// `CUTOUT_THRESHOLD`, for the camera and for every light.
    pub cutout: Option<usize>,
    /// `None`: the scene's model.
    pub model: Option<ShadingModel>,
}

/// A cut-out mask removes the surface where it is below this (MTL `map_d`, foliage).
pub const CUTOUT_THRESHOLD: f64 = 0.5;

impl Material {
    pub fn is_transparent(&self) -> bool {
        self.alpha < 1.0
    }

    pub fn is_cutout(&self) -> bool {
        self.cutout.is_some()
    }
}

/// Where an object's triangles come from.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshSource {
    /// An OBJ file (absolute path, already resolved against the scene file's folder).
    Obj {
        path: PathBuf,
        crease_angle_deg: f32,
    },
    Primitive(primitives::Primitive),
}

/// One drawable thing.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    /// Index into `Scene::meshes`.
    pub mesh: usize,
    /// Object to world.
    pub transform: Mat4,
    /// Index into `Scene::materials`.
    pub material: usize,
    /// False: never drawn into shadow maps (S21 / shadows issue).
    pub casts_shadows: bool,
}

/// Scene-wide shadow settings (S7, S8, S11); lights may override filter and bias.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowSettings {
    /// Ambient scale inside a shadow, 0 < reduce <= 1.
    pub reduce: f32,
    pub filter: ShadowFilter,
    /// Side of each shadow map layer in texels.
    pub resolution: u32,
    pub bias: ShadowBias,
    /// The scene's own limits on the shadow maps' array layers and memory (MiB), below the
    /// device's (`render/shadow/budget.rs`).
    pub max_layers: Option<u32>,
    pub max_memory_mib: Option<u32>,
    /// Cascades of every directional light (`render/cascades.rs`): `None` chooses by the depth
    /// range the camera sees (`cascades::auto_count`), 1 is one box fitted to the view.
    pub cascades: Option<u32>,
    /// The practical split scheme's blend of logarithmic (1) and uniform (0) splits.
    pub cascade_lambda: f32,
    /// Where the last cascade ends (from the camera, along its view); beyond it directional
    /// lights are unshadowed. `None`: the farthest point of the scene from the scene's camera.
    pub shadow_distance: Option<f32>,
}

/// Most cascades a directional light may have.
pub const MAX_CASCADES: u32 = 8;
/// The split scheme's default λ (measured: docs/ACCURACY.md, cascades).
pub const DEFAULT_CASCADE_LAMBDA: f32 = 0.95;

/// Default bias, chosen by measurement (docs/ACCURACY.md: the acne sweep).
pub const DEFAULT_SHADOW_BIAS: ShadowBias = ShadowBias { slope: 1.5, constant: 1.0, normal_offset: 1.0 };

impl Default for ShadowSettings {
    fn default() -> Self {
        Self {
            reduce: 0.5,
            filter: ShadowFilter::default(),
            resolution: 1024,
            bias: DEFAULT_SHADOW_BIAS,
            max_layers: None,
            max_memory_mib: None,
            cascades: None,
            cascade_lambda: DEFAULT_CASCADE_LAMBDA,
            shadow_distance: None,
        }
    }
}

/// A validated scene with every file it names already loaded.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Where it came from (a path, or `<embedded default>`), for messages.
    pub source: String,
    /// Where, in the scene file's world coordinates, this scene's origin is: every position
    /// below (camera, lights, object transforms) is relative to it, rebased in f64 when the file
    /// was read (`description::validate::origin_of`: the grid point nearest the camera), so the
    /// renderer and the reference work in f32 near the camera wherever the scene lies.
    pub origin: glam::DVec3,
    pub camera: Camera,
    pub lights: Vec<Light>,
    pub materials: Vec<Material>,
    pub meshes: Vec<Mesh>,
    pub textures: Vec<TextureImage>,
    pub objects: Vec<Object>,
    /// Default specular model for materials that do not choose.
    pub shading: ShadingModel,
    pub shadows: ShadowSettings,
    /// Linear RGB clear colour.
    pub background: Vec3,
    /// Draw light markers (S14).
    pub markers: bool,
}

impl Scene {
    /// The shading model a material resolves to.
    pub fn model_of(&self, material: &Material) -> ShadingModel {
        material.model.unwrap_or(self.shading)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, the opaque/blended split moved: alpha 1 is opaque (S9: drawn in the opaque
    // pass, casting an opaque shadow) and anything below it, however close, is blended.
    #[test]
    fn alpha_one_is_opaque_and_anything_below_is_transparent() {
        let m = |alpha| Material {
            name: "m".into(),
            diffuse: ColourSource::Constant(Vec3::ONE),
            specular: ColourSource::Constant(Vec3::ONE),
            shininess: 1.0,
            alpha,
            cutout: None,
            model: None,
        };
        assert!(!m(1.0).is_transparent());
        for alpha in [0.0, 0.2, 0.999, 1.0 - f32::EPSILON] {
            assert!(m(alpha).is_transparent(), "alpha {alpha}");
        }
    }
}
