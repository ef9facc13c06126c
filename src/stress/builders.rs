//! Scene-building helpers shared by the stress cases: materials, lamps, the ground scene, mesh
//! insertion, projection and image measures, and uniform scaling of a whole scene.

use glam::{Mat4, Vec2, Vec3};

use crate::render::headless::RenderedImage;
use crate::scene::primitives::{self, Primitive};
use crate::scene::{
    Camera, ColourSource, Light, LightKind, Material, Mesh, Object, Scene, ShadingModel, ShadowSettings,
};

pub(super) fn material(name: &str, colour: Vec3, alpha: f32) -> Material {
    Material {
        name: name.into(),
        diffuse: ColourSource::Constant(colour),
        specular: ColourSource::Constant(Vec3::ONE),
        shininess: 32.0,
        alpha,
        cutout: None,
        model: None,
    }
}

/// SPEC S4's light colour and strengths.
pub(super) fn lamp(kind: LightKind, shadows: bool) -> Light {
    Light { cast_shadows: shadows, ..Light::with_defaults(kind) }
}

/// Red channel of a light's unshadowed ambient term on a grey 0.4 surface (S1): 1·0.125·0.4.
pub(super) const AMBIENT_RED: f32 = 0.05;

/// A 20×20 grey (0.4) ground at y = 0 (mesh 0, material 0), seen from (0, 4, 5).
pub(super) fn ground_scene(lights: Vec<Light>) -> Scene {
    Scene {
        origin: glam::DVec3::ZERO,
        source: "stress".into(),
        camera: Camera {
            position: Vec3::new(0.0, 4.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 50.0,
            near: 0.1,
        },
        lights,
        materials: vec![material("grey", Vec3::splat(0.4), 1.0)],
        meshes: vec![primitives::build(Primitive::Plane)],
        textures: Vec::new(),
        objects: vec![object("ground", 0, Mat4::from_scale(Vec3::new(20.0, 1.0, 20.0)), 0)],
        shading: ShadingModel::BlinnPhong,
        shadows: ShadowSettings::default(),
        background: Vec3::ZERO,
        markers: false,
    }
}

pub(super) fn object(name: &str, mesh: usize, transform: Mat4, material: usize) -> Object {
    Object { name: name.into(), mesh, transform, material, casts_shadows: true }
}

/// Adds `mesh` to the scene and an object of it; returns the object's index.
pub(super) fn add(scene: &mut Scene, name: &str, mesh: Mesh, transform: Mat4, material: usize) -> usize {
    scene.meshes.push(mesh);
    scene.objects.push(object(name, scene.meshes.len() - 1, transform, material));
    scene.objects.len() - 1
}

pub(super) fn red(image: &RenderedImage) -> impl Iterator<Item = f32> + '_ {
    image.rgba.chunks_exact(4).map(|p| p[0])
}

/// Largest component difference between two images of one size.
pub(super) fn max_difference(a: &RenderedImage, b: &RenderedImage) -> f32 {
    a.rgba.iter().zip(&b.rgba).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Pixel (x, y) of world point `p` seen by `camera` in a `width`×`height` image, if in front.
pub(super) fn project(camera: &Camera, width: u32, height: u32, p: Vec3) -> Option<Vec2> {
    let clip = camera.view_projection(width as f32 / height as f32) * p.extend(1.0);
    (clip.w > 0.0)
        .then(|| Vec2::new((clip.x / clip.w * 0.5 + 0.5) * width as f32, (clip.y / clip.w * 0.5 + 0.5) * height as f32))
}

/// `scene` with every length multiplied by `s`, attenuation rescaled so that light falls off the
/// same way relative to the scene (b/s, c/s²), light radii scaled; bias is in texels already.
pub fn scaled(scene: &Scene, s: f32) -> Scene {
    let mut out = scene.clone();
    out.camera.position *= s;
    out.camera.target *= s;
    out.camera.near *= s;
    for o in &mut out.objects {
        o.transform = Mat4::from_scale(Vec3::splat(s)) * o.transform;
    }
    for l in &mut out.lights {
        match &mut l.kind {
            LightKind::Point { position } | LightKind::Spot { position, .. } => *position *= s,
            LightKind::Directional { .. } => {}
        }
        l.attenuation[1] /= s;
        l.attenuation[2] /= s * s;
        l.shadow.radius *= s;
    }
    out
}
