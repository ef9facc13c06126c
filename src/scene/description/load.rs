//! The last stage of scene loading: every model, MTL library and texture a validated description
//! names is read once through a `FileSource`; each model is split into its material parts
//! (`mesh::parse_obj_model`), and each object becomes one scene object per part, so culling,
//! shadows and the reference treat sub-meshes as ordinary objects (the renderer is unchanged).
//!
//! A part's material: the object's `material` where it sets one; else its `materials` table's
//! entry for the part's `usemtl` name; else that name's material in the model's libraries
//! (converted once per library and name); else the default material. What is missing or unusable
//! among a model's own files (a library or texture that cannot be read or decoded, a `usemtl` no
//! library defines) is a warning naming the resolved path, and the default is used, as other
//! loaders do; a file the scene itself names that cannot be read stays an error.

use std::collections::{HashMap, HashSet};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use glam::Vec3;

use super::{
    DEFAULT_SHININESS, DEFAULT_SURFACE_COLOUR, FileSource, ModelMaterials, OverrideTarget, SceneDescription,
    normalise_path,
};
use crate::scene::mesh::mtl::{MtlLibrary, MtlMaterial, TextureRef, parse_mtl};
use crate::scene::mesh::{LibraryRef, MaterialUse, Mesh, parse_obj_model};
use crate::scene::warnings::Warnings;
use crate::scene::{ColourSource, InputError, Material, MeshSource, Object, Scene, TextureImage, primitives, texture};

/// Most objects a scene may have once models are split into their material parts.
pub const MAX_SCENE_OBJECTS: usize = 65_536;
/// Most textures a scene's models may add through their MTL libraries; past it, a warning and
/// the materials' colours.
pub const MAX_MODEL_TEXTURES: usize = 4096;
/// Most distinct libraries one model's `mtllib` lines may name.
pub const MAX_LIBRARIES_PER_MODEL: usize = 256;

/// What a description mesh became: its range in `Scene::meshes`, and for a model what each part
/// was (its `usemtl`) and which libraries the file names.
struct LoadedMesh {
    parts: Range<usize>,
    model: Option<ModelParts>,
}

struct ModelParts {
    path: PathBuf,
    uses: Vec<Option<MaterialUse>>,
    libraries: Vec<LibraryRef>,
}

/// A model's libraries once read: (resolved path, library), in `mtllib` order.
type Libraries = Rc<Vec<(PathBuf, MtlLibrary)>>;

pub(super) fn load(d: SceneDescription, files: &dyn FileSource, warnings: &mut Warnings) -> Result<Scene, InputError> {
    let mut loader = Loader {
        files,
        warnings,
        scene_file: d.file.clone(),
        materials: d.materials.clone(),
        textures: Vec::with_capacity(d.textures.len()),
        texture_index: HashMap::new(),
        libraries: HashMap::new(),
        converted: HashMap::new(),
        model_textures: 0,
    };
    for t in &d.textures {
        let bytes = files.read(&t.source).map_err(|e| {
            InputError::new(&d.file, format!("cannot read texture `{}`: {e}", t.source.display()))
                .at(t.line, t.column)
                .field(&t.field)
        })?;
        loader.texture_index.insert(t.source.clone(), Some(loader.textures.len()));
        loader.textures.push(texture::decode_texture(&bytes, &t.source)?);
    }
    let (meshes, loaded) = read_meshes(&d, files)?;
    let objects = loader.objects(&d, &loaded)?;
    Ok(Scene {
        source: d.source,
        origin: d.origin,
        camera: d.camera,
        lights: d.lights,
        materials: loader.materials,
        meshes,
        textures: loader.textures,
        objects,
        shading: d.shading,
        shadows: d.shadows,
        background: d.background,
        markers: d.markers,
    })
}

/// Every mesh of the description, models split into parts (consecutive in the result).
fn read_meshes(d: &SceneDescription, files: &dyn FileSource) -> Result<(Vec<Mesh>, Vec<LoadedMesh>), InputError> {
    let mut meshes = Vec::with_capacity(d.meshes.len());
    let mut loaded = Vec::with_capacity(d.meshes.len());
    for m in &d.meshes {
        let start = meshes.len();
        let model = match &m.source {
            MeshSource::Obj { path, crease_angle_deg } => {
                let model = match files.parsed_model(path, *crease_angle_deg) {
                    Some(model) => model,
                    None => {
                        let bytes = files.read(path).map_err(|e| {
                            InputError::new(&d.file, format!("cannot read model `{}`: {e}", path.display()))
                                .at(m.line, m.column)
                                .field(&m.field)
                        })?;
                        parse_obj_model(&bytes, path, *crease_angle_deg)?
                    }
                };
                let uses = model.parts.iter().map(|p| p.material.clone()).collect();
                meshes.extend(model.parts.into_iter().map(|p| p.mesh));
                Some(ModelParts { path: path.clone(), uses, libraries: model.libraries })
            }
            MeshSource::Primitive(p) => {
                meshes.push(primitives::build(*p));
                None
            }
        };
        loaded.push(LoadedMesh { parts: start..meshes.len(), model });
    }
    Ok((meshes, loaded))
}

/// What loading keeps between objects: the scene's materials and textures as they grow, and
/// every model file read so far.
struct Loader<'a> {
    files: &'a dyn FileSource,
    warnings: &'a mut Warnings,
    scene_file: PathBuf,
    materials: Vec<Material>,
    textures: Vec<TextureImage>,
    /// Resolved path → texture index; `None`: it could not be used (already warned).
    texture_index: HashMap<PathBuf, Option<usize>>,
    /// OBJ path → its libraries, read the first time one of its parts needs a material.
    libraries: HashMap<PathBuf, Libraries>,
    /// (library path, material name) → index into `materials`.
    converted: HashMap<(PathBuf, String), usize>,
    /// Textures added by MTL libraries so far.
    model_textures: usize,
}

impl Loader<'_> {
    /// One scene object per part of each object's mesh, each with its part's material.
    fn objects(&mut self, d: &SceneDescription, loaded: &[LoadedMesh]) -> Result<Vec<Object>, InputError> {
        let mut out = Vec::with_capacity(d.objects.len());
        for (i, o) in d.objects.iter().enumerate() {
            let Some(mesh) = loaded.get(o.mesh) else { continue };
            let choice = d.model_materials.get(i).and_then(Option::as_ref);
            let many = mesh.parts.len() > 1;
            for (k, mesh_index) in mesh.parts.clone().enumerate() {
                let (material, label) = match (choice, &mesh.model) {
                    (Some(choice), Some(model)) => self.part_material(model, k, choice, o.material)?,
                    _ => (o.material, None),
                };
                let name = match (many, label) {
                    (true, Some(label)) => format!("{} [{label}]", o.name),
                    (true, None) => format!("{} [part {k}]", o.name),
                    (false, _) => o.name.clone(),
                };
                out.push(Object { name, mesh: mesh_index, material, ..o.clone() });
            }
            if out.len() > MAX_SCENE_OBJECTS {
                return Err(InputError::new(
                    &self.scene_file,
                    format!(
                        "the scene has more than {MAX_SCENE_OBJECTS} objects once its models are split into one \
                         object per material"
                    ),
                )
                .field(format!("objects[{i}]")));
            }
            if let (Some(choice), Some(model)) = (choice, &mesh.model) {
                self.unused_overrides(choice, model);
            }
        }
        Ok(out)
    }

    /// The material of part `k` of `model`, and the name it goes by (for the object's name).
    fn part_material(
        &mut self,
        model: &ModelParts,
        k: usize,
        choice: &ModelMaterials,
        default: usize,
    ) -> Result<(usize, Option<String>), InputError> {
        let Some(Some(used)) = model.uses.get(k) else { return Ok((default, None)) };
        let label = Some(used.name.clone());
        if let Some(o) = choice.overrides.iter().find(|o| o.mtl_name == used.name) {
            let material = match &o.target {
                OverrideTarget::Scene(m) => *m,
                OverrideTarget::Model(name) => self.model_material(model, name)?.ok_or_else(|| {
                    InputError::new(
                        &self.scene_file,
                        format!(
                            "no scene material and no material of `{}`'s libraries is named `{name}`",
                            model.path.display()
                        ),
                    )
                    .at(o.line, o.column)
                    .field(&o.field)
                })?,
            };
            return Ok((material, label));
        }
        if let Some(m) = self.model_material(model, &used.name)? {
            return Ok((m, label));
        }
        let libraries = self.libraries_of(model)?;
        let defined: Vec<String> = libraries
            .iter()
            .map(|(path, lib)| {
                let names: Vec<String> = lib.materials().iter().take(4).map(|m| format!("`{}`", m.name)).collect();
                let more = if lib.materials().len() > 4 { ", ..." } else { "" };
                format!(
                    "`{}` defines {}{more}",
                    path.display(),
                    if names.is_empty() { "none".into() } else { names.join(", ") }
                )
            })
            .collect();
        let read = if defined.is_empty() {
            "no material library of this model could be read".into()
        } else {
            defined.join("; ")
        };
        // A library with a single material is what the model was made with, whatever its
        // `usemtl` says (the Vulkan tutorial's viking room says `Texture1`, its MTL defines only
        // `room`): that material, with a warning, rather than the default.
        let only: Vec<String> =
            libraries.iter().flat_map(|(_, lib)| lib.materials().iter().map(|m| m.name.clone())).collect();
        if let [name] = &only[..]
            && let Some(m) = self.model_material(model, name)?
        {
            self.warnings.push_once(
                format!("usemtl\0{}\0{}", model.path.display(), used.name),
                InputError::new(
                    &model.path,
                    format!("no material `{}` ({read}); its only material `{name}` is used", used.name),
                )
                .at(used.line, used.column)
                .field("usemtl"),
            );
            return Ok((m, label));
        }
        self.warnings.push_once(
            format!("usemtl\0{}\0{}", model.path.display(), used.name),
            InputError::new(
                &model.path,
                format!(
                    "no material `{}` ({read}); the default material is used (an object's `materials` table can map it)",
                    used.name
                ),
            )
            .at(used.line, used.column)
            .field("usemtl"),
        );
        Ok((default, label))
    }

    /// An override for a name no part of the model uses does nothing: say so.
    fn unused_overrides(&mut self, choice: &ModelMaterials, model: &ModelParts) {
        for o in &choice.overrides {
            if !model.uses.iter().flatten().any(|u| u.name == o.mtl_name) {
                self.warnings.push_once(
                    format!("override\0{}", o.field),
                    InputError::new(
                        &self.scene_file,
                        format!(
                            "`{}` uses no material `{}`; this entry changes nothing",
                            model.path.display(),
                            o.mtl_name
                        ),
                    )
                    .at(o.line, o.column)
                    .field(&o.field),
                );
            }
        }
    }

    /// The scene material for `name` from `model`'s libraries (the first that defines it).
    fn model_material(&mut self, model: &ModelParts, name: &str) -> Result<Option<usize>, InputError> {
        let libraries = self.libraries_of(model)?;
        let Some((path, m)) = libraries.iter().find_map(|(path, lib)| lib.get(name).map(|m| (path, m))) else {
            return Ok(None);
        };
        let key = (path.clone(), name.to_owned());
        if let Some(&i) = self.converted.get(&key) {
            return Ok(Some(i));
        }
        let material = self.convert(path, m);
        self.materials.push(material);
        self.converted.insert(key, self.materials.len() - 1);
        Ok(Some(self.materials.len() - 1))
    }

    /// S1 and S9 from an MTL material: a texture where it names one that can be used, else its
    /// colour; no `Kd` is S4's untextured colour, no `Ks` no highlight (MTL's default).
    fn convert(&mut self, library: &Path, m: &MtlMaterial) -> Material {
        let folder = library.parent().unwrap_or(Path::new(""));
        let diffuse_colour = m.diffuse.unwrap_or(Vec3::from_array(DEFAULT_SURFACE_COLOUR));
        let mut layer = |map: &Option<TextureRef>, key: &str, colour: Vec3| {
            map.as_ref()
                .and_then(|t| self.texture(folder, library, t, key))
                .map_or(ColourSource::Constant(colour), ColourSource::Texture)
        };
        let diffuse = layer(&m.diffuse_map, "map_Kd", diffuse_colour);
        let specular = layer(&m.specular_map, "map_Ks", m.specular.unwrap_or(Vec3::ZERO));
        // `map_d` is the mask; without one, a diffuse texture with an alpha channel that is not
        // opaque everywhere is (as other OBJ loaders read foliage exports).
        let cutout = m.cutout_map.as_ref().and_then(|t| self.texture(folder, library, t, "map_d")).or(match diffuse {
            ColourSource::Texture(t) if self.textures.get(t).is_some_and(TextureImage::has_alpha) => Some(t),
            _ => None,
        });
        Material {
            name: m.name.clone(),
            diffuse,
            specular,
            shininess: m.shininess.unwrap_or(DEFAULT_SHININESS),
            alpha: m.alpha.unwrap_or(1.0),
            cutout,
            model: None,
        }
    }

    /// The texture a library names, read once; `None` (with a warning naming the resolved path)
    /// where it cannot be read or is not a usable image.
    fn texture(&mut self, folder: &Path, library: &Path, t: &TextureRef, key: &str) -> Option<usize> {
        // Exporters on Windows write `textures\wood.png`.
        let path = normalise_path(&folder.join(t.path.replace('\\', "/")));
        if let Some(&known) = self.texture_index.get(&path) {
            return known;
        }
        let warn = |message: String| InputError::new(library, message).at(t.line, t.column).field(key);
        let result = if self.model_textures >= MAX_MODEL_TEXTURES {
            Err(warn(format!("more than {MAX_MODEL_TEXTURES} textures from material libraries")))
        } else {
            match self.files.read(&path) {
                Ok(bytes) => texture::decode_texture(&bytes, &path)
                    .map_err(|e| warn(format!("texture `{}` is not usable: {}", path.display(), e.message))),
                Err(e) => Err(warn(format!("cannot read texture `{}`: {e}", path.display()))),
            }
        };
        let index = match result {
            Ok(image) => {
                self.textures.push(image);
                self.model_textures += 1;
                Some(self.textures.len() - 1)
            }
            Err(mut w) => {
                w.message.push_str(if key == "map_d" {
                    "; the material has no cut-out"
                } else {
                    "; the material's colour is used instead"
                });
                self.warnings.push(w);
                None
            }
        };
        self.texture_index.insert(path, index);
        index
    }

    /// `model`'s libraries, read and parsed the first time they are needed.
    fn libraries_of(&mut self, model: &ModelParts) -> Result<Libraries, InputError> {
        if let Some(libraries) = self.libraries.get(&model.path) {
            return Ok(libraries.clone());
        }
        let folder = model.path.parent().unwrap_or(Path::new("")).to_path_buf();
        let mut seen = HashSet::new();
        let mut read = Vec::new();
        for r in &model.libraries {
            for (path, bytes) in self.read_library(&folder, r, &model.path, &mut seen) {
                read.push((path.clone(), parse_mtl(&bytes, &path, self.warnings)?));
            }
        }
        let libraries = Rc::new(read);
        self.libraries.insert(model.path.clone(), libraries.clone());
        Ok(libraries)
    }

    /// The files one `mtllib` names that were not read before: the whole text as one file name
    /// (names may hold spaces), else each space-separated name. A file that cannot be read is a
    /// warning naming its resolved path (the whole text's, where no separate name can be read).
    fn read_library(
        &mut self,
        folder: &Path,
        r: &LibraryRef,
        obj: &Path,
        seen: &mut HashSet<PathBuf>,
    ) -> Vec<(PathBuf, Vec<u8>)> {
        let warn = |message: String| InputError::new(obj, message).at(r.line, r.column).field("mtllib");
        let whole = match self.read_one(normalise_path(&folder.join(&r.text)), obj, seen) {
            Read::Bytes(path, bytes) => return vec![(path, bytes)],
            Read::Skipped => return Vec::new(),
            Read::Failed(message) => message,
        };
        let separate: Vec<Read> = if r.names.len() > 1 || r.names.first() != Some(&r.text) {
            r.names.iter().map(|n| self.read_one(normalise_path(&folder.join(n)), obj, seen)).collect()
        } else {
            Vec::new()
        };
        if separate.iter().all(|r| matches!(r, Read::Failed(_))) {
            let names: Vec<String> = r.names.iter().map(|n| format!("`{n}`")).collect();
            let nor = if separate.is_empty() { String::new() } else { format!(" (nor {} apart)", names.join(", ")) };
            self.warnings.push(warn(format!("{whole}{nor}; its materials are replaced by the default material")));
            return Vec::new();
        }
        let mut out = Vec::new();
        for read in separate {
            match read {
                Read::Bytes(path, bytes) => out.push((path, bytes)),
                Read::Failed(message) => self.warnings.push(warn(message)),
                Read::Skipped => {}
            }
        }
        out
    }

    /// One library file, unless it was read before, is the model itself, or is past the limit.
    fn read_one(&mut self, path: PathBuf, obj: &Path, seen: &mut HashSet<PathBuf>) -> Read {
        if !seen.insert(path.clone()) {
            return Read::Skipped;
        }
        if seen.len() > MAX_LIBRARIES_PER_MODEL {
            return Read::Failed(format!(
                "more than {MAX_LIBRARIES_PER_MODEL} material libraries; the rest are not read"
            ));
        }
        if path == obj {
            return Read::Failed(format!("`{}` names the model itself as its material library", path.display()));
        }
        match self.files.read(&path) {
            Ok(bytes) => Read::Bytes(path, bytes),
            Err(e) => Read::Failed(format!("cannot read material library `{}`: {e}", path.display())),
        }
    }
}

/// What reading one library file gave.
enum Read {
    Bytes(PathBuf, Vec<u8>),
    /// Read before, for this model.
    Skipped,
    Failed(String),
}
