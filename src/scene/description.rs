//! Scene files (TOML, documented key by key in docs/SCENE.md) to a validated `Scene`.
//!
//! Three stages, each testable alone: `raw` reads the file with serde (unknown keys and wrong
//! types are errors there), `validate` checks ranges and cross-field rules and resolves names and
//! paths into a `SceneDescription`, and `SceneDescription::load` (`load.rs`) reads every model,
//! MTL library and texture once through a `FileSource` (the disk, or the files embedded in the
//! binary) and makes each model object one scene object per material part. Every error is an
//! `InputError` naming the file, line, column and field (S23); what loading tolerates (a missing
//! MTL library or texture) is a warning of the same shape. No input can make this panic, and
//! sizes are bounded before anything big is built.

mod load;
mod locate;
mod raw;
pub mod translate;
mod validate;

#[cfg(test)]
mod model_tests;
#[cfg(test)]
mod tests;

pub use load::{MAX_LIBRARIES_PER_MODEL, MAX_MODEL_TEXTURES, MAX_SCENE_OBJECTS};
pub use validate::primitive_vertex_bound;

use std::io::{self, Read};
use std::path::{Path, PathBuf};

use glam::Vec3;

use super::warnings::Warnings;
use super::{Camera, InputError, Light, Material, MeshSource, Object, Scene, ShadingModel, ShadowSettings};

/// Scene files larger than this are refused before parsing: a real scene is a few kilobytes, and
/// parsing builds a tree proportional to the text.
pub const MAX_SCENE_FILE_BYTES: u64 = 16 << 20;
/// Most `[[lights]]` a scene may have (each may need up to six shadow layers).
pub const MAX_LIGHTS: usize = 4096;
/// Most `[[materials]]`.
pub const MAX_MATERIALS: usize = 4096;
/// Most `[[objects]]`.
pub const MAX_OBJECTS: usize = 16384;
/// Largest model or texture file `DiskFiles` reads.
pub const MAX_ASSET_BYTES: u64 = 512 << 20;
/// Every number in a scene file must be finite and at most this in magnitude, so sums and
/// products of a few of them stay finite in f32.
pub const MAX_MAGNITUDE: f32 = 1.0e7;
/// Range of each scale factor: zero would collapse a mesh (and its normal matrix), negative
/// would mirror it and turn its triangles inside out.
pub const MIN_SCALE: f32 = 1.0e-6;
pub const MAX_SCALE: f32 = 1.0e6;
/// Smallest accepted `camera.fov_y_deg`: narrower views make the projection's 1/tan(fov/2)
/// overflow f32 (or divide by zero once the angle underflows to 0 radians).
pub const MIN_FOV_Y_DEG: f32 = 0.01;
/// Spot cone half-angles must stay below this: a perspective shadow view needs fov < 180°.
pub const MAX_SPOT_OUTER_DEG: f32 = 90.0;
/// `outer_deg` when a spot light gives none; `inner_deg` defaults to this fraction of outer.
pub const DEFAULT_SPOT_OUTER_DEG: f32 = 30.0;
pub const SPOT_INNER_FRACTION: f32 = 0.75;
/// Segments around and rings top to bottom of round primitives, and their bounds (which bound
/// the vertex count whatever a file asks for).
pub const DEFAULT_SEGMENTS: u32 = 32;
pub const DEFAULT_RINGS: u32 = 16;
pub const MIN_PRIMITIVE_SEGMENTS: u32 = 3;
pub const MIN_PRIMITIVE_RINGS: u32 = 2;
pub const MAX_PRIMITIVE_SEGMENTS: u32 = 1024;
/// Most vertices all distinct primitives of a scene may have together (about 16.8 million,
/// roughly 1 GiB of mesh data): fifteen spheres at the finest `segments` and `rings`.
pub const MAX_PRIMITIVE_VERTICES: u64 = 1 << 24;

/// S4's light defaults: colour (1.0, 0.9, 0.8), strengths ambient/diffuse/specular, attenuation.
pub const DEFAULT_LIGHT_COLOUR: [f32; 3] = [1.0, 0.9, 0.8];
pub const DEFAULT_STRENGTHS: [f32; 3] = [0.125, 1.25, 2.375];
pub const DEFAULT_ATTENUATION: [f32; 3] = [1.0, 0.09, 0.032];
/// S4's material defaults: untextured colour (255, 227, 132)/255 and shininess 32.
pub const DEFAULT_SURFACE_COLOUR: [f32; 3] = [1.0, 227.0 / 255.0, 132.0 / 255.0];
pub const DEFAULT_SHININESS: f32 = 32.0;
/// The material an object without `material` uses; built in unless the scene defines one.
pub const DEFAULT_MATERIAL_NAME: &str = "default";

/// Where models and textures come from: the disk, or bytes compiled into the binary.
pub trait FileSource {
    /// The whole file at `path` (already resolved against the scene file's folder).
    fn read(&self, path: &Path) -> io::Result<Vec<u8>>;

    /// The OBJ model at `path` with `crease_angle_deg`, where the caller has parsed it already
    /// (the scene made for a model, which parses it first to frame it): taken once, so a large
    /// model is not read and parsed twice. `None`: read and parse it here.
    fn parsed_model(&self, _path: &Path, _crease_angle_deg: f32) -> Option<crate::scene::mesh::ObjModel> {
        None
    }
}

/// Reads files from the file system, refusing any larger than `MAX_ASSET_BYTES`.
#[derive(Clone, Copy, Debug, Default)]
pub struct DiskFiles;

impl FileSource for DiskFiles {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        read_bounded(path, MAX_ASSET_BYTES).map_err(|e| match e {
            ReadError::Io(e) => e,
            too_large => io::Error::other(too_large.to_string()),
        })
    }
}

/// Why `read_bounded` failed: the size refusal is told apart from I/O errors.
enum ReadError {
    Io(io::Error),
    TooLarge { limit: u64 },
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Io(e) => write!(f, "{e}"),
            Self::TooLarge { limit } => write!(f, "refused: the file is larger than {limit} bytes"),
        }
    }
}

/// Reads at most `limit` bytes, failing (without reading further) on a longer file.
fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    let file = std::fs::File::open(path).map_err(ReadError::Io)?;
    let len = file.metadata().map_err(ReadError::Io)?.len();
    if len > limit {
        return Err(ReadError::TooLarge { limit });
    }
    let mut bytes = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
    // A file growing while we read is still cut off at the limit.
    file.take(limit + 1).read_to_end(&mut bytes).map_err(ReadError::Io)?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge { limit });
    }
    Ok(bytes)
}

/// A model or texture a scene names, with the place of its first mention (for read errors).
#[derive(Clone, Debug, PartialEq)]
pub struct AssetRef<T> {
    pub source: T,
    pub line: usize,
    pub column: usize,
    /// e.g. `objects[3].model` or `materials[0].diffuse`.
    pub field: String,
}

/// How a model object without `material` picks each part's material: its MTL material, unless
/// the object's `materials` table maps that MTL name elsewhere.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelMaterials {
    pub overrides: Vec<MaterialOverride>,
}

/// One entry of an object's `materials` table, with the place of its value (for messages).
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialOverride {
    /// The name a `usemtl` gives.
    pub mtl_name: String,
    pub target: OverrideTarget,
    pub line: usize,
    pub column: usize,
    /// e.g. `objects[2].materials.white`.
    pub field: String,
}

/// What an override names: a scene material (resolved during validation), or else a material
/// of the model's own libraries (resolved when they are read).
#[derive(Clone, Debug, PartialEq)]
pub enum OverrideTarget {
    Scene(usize),
    Model(String),
}

/// A validated scene whose models and textures are named (and de-duplicated) but not yet read.
/// `objects[i].mesh` indexes `meshes`, `ColourSource::Texture(i)` indexes `textures`; `load`
/// keeps the texture order, and keeps the mesh and object order where every model has one
/// material (a model of k materials becomes k consecutive meshes and objects).
#[derive(Clone, Debug)]
pub struct SceneDescription {
    /// For messages: the scene file as given.
    pub source: String,
    pub file: PathBuf,
    pub camera: Camera,
    pub lights: Vec<Light>,
    pub materials: Vec<Material>,
    /// `objects[i].material` is the object's `material`, or the default material for the parts
    /// of a model that have no MTL material of their own.
    pub objects: Vec<Object>,
    /// One per object: `Some` for a model object that takes its materials from the model.
    pub model_materials: Vec<Option<ModelMaterials>>,
    /// The world position every position here is relative to (`Scene::origin`).
    pub origin: glam::DVec3,
    pub meshes: Vec<AssetRef<MeshSource>>,
    /// Resolved texture paths.
    pub textures: Vec<AssetRef<PathBuf>>,
    pub shading: ShadingModel,
    pub shadows: ShadowSettings,
    pub background: Vec3,
    pub markers: bool,
}

impl SceneDescription {
    /// Read and decode every model, MTL library and texture once, printing the warnings through
    /// `log::warn!`. A file the scene names that cannot be read is reported at the scene field
    /// that names it; a file that fails to parse reports its own place.
    pub fn load(self, files: &dyn FileSource) -> Result<Scene, InputError> {
        let (scene, warnings) = self.load_reporting(files)?;
        warnings.log();
        Ok(scene)
    }

    /// `load`, returning the warnings instead of printing them.
    pub fn load_reporting(self, files: &dyn FileSource) -> Result<(Scene, Warnings), InputError> {
        let mut warnings = Warnings::new();
        let scene = load::load(self, files, &mut warnings)?;
        Ok((scene, warnings))
    }
}

/// Parse and validate scene text without reading any model or texture. `source` names the file
/// in messages, and its folder is where relative paths in the scene start.
pub fn parse_scene_str(text: &str, source: &Path) -> Result<SceneDescription, InputError> {
    if text.len() as u64 > MAX_SCENE_FILE_BYTES {
        return Err(too_large(source, text.len() as u64));
    }
    let raw: raw::RawFile = toml::from_str(text).map_err(|e| {
        let mut message = e.message().trim().replace('\n', "; ");
        if message.is_empty() {
            message = "invalid TOML: a value is missing or malformed here".to_owned();
        }
        locate_error(text, source, e.span(), message)
    })?;
    validate::validate(raw, text, source).map_err(|f| locate_error(text, source, f.span, f.message))
}

/// Parse, validate and load a scene given as text; models and textures come from `files`.
pub fn load_scene_str(text: &str, source: &Path, files: &dyn FileSource) -> Result<Scene, InputError> {
    parse_scene_str(text, source)?.load(files)
}

/// `load_scene_str`, returning the warnings instead of printing them.
pub fn load_scene_str_reporting(
    text: &str,
    source: &Path,
    files: &dyn FileSource,
) -> Result<(Scene, Warnings), InputError> {
    parse_scene_str(text, source)?.load_reporting(files)
}

/// Read, parse, validate a scene file and load every model and texture it names.
pub fn load_scene_file(path: &Path) -> Result<Scene, InputError> {
    let (scene, warnings) = load_scene_file_reporting(path)?;
    warnings.log();
    Ok(scene)
}

/// `load_scene_file`, returning the warnings instead of printing them.
pub fn load_scene_file_reporting(path: &Path) -> Result<(Scene, Warnings), InputError> {
    let bytes = read_bounded(path, MAX_SCENE_FILE_BYTES).map_err(|e| match e {
        ReadError::Io(e) => InputError::new(path, format!("cannot read scene file: {e}")),
        ReadError::TooLarge { .. } => InputError::new(path, format!("{e} (the limit for scene files)")),
    })?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        let valid = bytes.get(..e.valid_up_to()).unwrap_or_default();
        // The prefix is valid UTF-8 by definition; lossy keeps this free of unwraps.
        let prefix = String::from_utf8_lossy(valid);
        let (line, column) = locate::LineIndex::new(&prefix).line_column(prefix.len());
        InputError::new(path, "scene files must be UTF-8 text").at(line, column)
    })?;
    load_scene_str_reporting(text, path, &DiskFiles)
}

/// The embedded default scene (the seed report's scene with SPEC S4's values).
pub fn default_scene() -> Result<Scene, InputError> {
    load_scene_str(
        super::assets::DEFAULT_SCENE_TOML,
        Path::new(super::assets::DEFAULT_SCENE_SOURCE),
        &super::assets::EmbeddedFiles::default_assets(),
    )
}

fn too_large(source: &Path, len: u64) -> InputError {
    InputError::new(
        source,
        format!("refused: the scene file is {len} bytes, more than the {MAX_SCENE_FILE_BYTES} allowed"),
    )
}

fn locate_error(text: &str, source: &Path, span: Option<std::ops::Range<usize>>, message: String) -> InputError {
    let mut err = InputError::new(source, message);
    if let Some(span) = span {
        let (line, column) = locate::LineIndex::new(text).line_column(span.start);
        err = err.at(line, column);
        if let Some(field) = locate::field_at(text, &span) {
            err = err.field(field);
        }
    }
    err
}

/// Lexically resolved (`.` and `..` removed) form of a path, as scene paths are stored.
pub fn normalise_path(path: &Path) -> PathBuf {
    validate::normalise(path)
}
