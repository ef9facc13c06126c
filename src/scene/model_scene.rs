//! The scene made for a model opened on its own (`ashlight view MODEL.obj`, and `render`,
//! `profile`, `plan`, `reference`): a camera framing the model's bounding box from a
//! three-quarter view, a default light rig sized to the model (a key spot light with shadows, a
//! fill light without), and a ground plane under it unless asked not to.
//!
//! The scene is made as scene-file text and loaded through the ordinary loader, so what
//! `--save-scene` writes is exactly what was rendered: loading the saved file gives the same
//! scene. The model keeps its own MTL materials. Every placement scales with the model's
//! bounding sphere and the lights do not fall off with distance (attenuation [1, 0, 0]), so a
//! model in millimetres and the same model in metres render alike.

use std::path::{Component, Path, PathBuf};

use glam::Vec3;

use super::description::{DiskFiles, FileSource, MAX_MAGNITUDE, load_scene_str_reporting, normalise_path};
use super::mesh::{DEFAULT_CREASE_ANGLE_DEG, ObjModel, parse_obj_model};
use super::{InputError, Scene, Warnings};

/// What the scene made for a model includes.
#[derive(Clone, Copy, Debug)]
pub struct ModelSceneOptions {
    /// A ground plane just under the model's lowest point.
    pub ground: bool,
}

impl Default for ModelSceneOptions {
    fn default() -> Self {
        Self { ground: true }
    }
}

/// A model's scene: its text (what `--save-scene` writes), the loaded scene and what loading
/// warned about.
#[derive(Debug)]
pub struct ModelScene {
    pub text: String,
    pub scene: Scene,
    pub warnings: Warnings,
}

/// The camera's vertical field of view, degrees.
const FOV_Y_DEG: f32 = 40.0;
/// The camera's direction from the model's centre: 35° round from the front (+Z, where OBJ
/// exporters put a model's front) towards +X, 25° up.
const VIEW_AZIMUTH_DEG: f32 = 35.0;
const VIEW_ELEVATION_DEG: f32 = 25.0;
/// The key light: from the other side of the front, higher, at this many radii from the centre.
const KEY_AZIMUTH_DEG: f32 = -40.0;
const KEY_ELEVATION_DEG: f32 = 50.0;
const KEY_DISTANCE: f32 = 4.0;
/// The fill light: low on the camera's side, where the key leaves shadow.
const FILL_AZIMUTH_DEG: f32 = 70.0;
const FILL_ELEVATION_DEG: f32 = 15.0;
const FILL_DISTANCE: f32 = 5.0;
/// Side of the ground plane in radii: to the horizon the camera sees at its 25° elevation.
const GROUND_SIDE: f32 = 40.0;

/// True for a path the CLI treats as a model rather than a scene file: `.obj`, in any case.
pub fn is_model_path(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj"))
}

/// The scene for the model `obj`. `scene_file` is where the scene is to live (the `--save-scene`
/// file): the model's path is written relative to its folder. Without it, the scene lives beside
/// the model.
pub fn load_model_scene(
    obj: &Path,
    scene_file: Option<&Path>,
    options: &ModelSceneOptions,
) -> Result<ModelScene, InputError> {
    let obj = absolute(obj)?;
    let bytes = DiskFiles.read(&obj).map_err(|e| InputError::new(&obj, format!("cannot read model: {e}")))?;
    // Parsed once: the scene's loader takes this parse (`Preloaded::parsed_model`).
    let model = parse_obj_model(&bytes, &obj, DEFAULT_CREASE_ANGLE_DEG)?;
    let (lo, hi) = model
        .parts
        .iter()
        .flat_map(|p| &p.mesh.positions)
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let scene_file = match scene_file {
        Some(f) => absolute(f)?,
        None => obj.with_extension("obj.toml"),
    };
    let folder = scene_file.parent().unwrap_or(Path::new("/"));
    let model_ref = relative_path(&obj, folder);
    let Some(model_ref) = model_ref.to_str() else {
        return Err(InputError::new(&obj, "the model's path is not UTF-8, so no scene file can name it"));
    };
    let name = obj.file_stem().map_or_else(|| "model".to_owned(), |s| s.to_string_lossy().into_owned());
    let text = model_scene_text(model_ref, &name, lo, hi, options).map_err(|m| InputError::new(&obj, m))?;
    // The file's bytes are not needed again: the loader takes the parse.
    drop(bytes);
    let files = Preloaded { path: &obj, model: std::cell::RefCell::new(Some(model)) };
    let (mut scene, warnings) = load_scene_str_reporting(&text, &scene_file, &files)?;
    scene.source = format!("{} (the scene made for the model)", obj.display());
    Ok(ModelScene { text, scene, warnings })
}

/// The scene text for a model at `model_ref` (as a scene file names it) whose bounding box is
/// `lo`..`hi`; an error where the box is empty or too large for a scene file's numbers.
pub fn model_scene_text(
    model_ref: &str,
    name: &str,
    lo: Vec3,
    hi: Vec3,
    options: &ModelSceneOptions,
) -> Result<String, String> {
    if !(lo.is_finite() && hi.is_finite()) || lo.cmpgt(hi).any() {
        return Err("the model has no vertices to frame".into());
    }
    let centre = (lo + hi) * 0.5;
    // A model that is a single point still gets a camera and lights at a sensible distance.
    let radius = ((hi - lo).length() * 0.5).max(1e-3 * centre.abs().max_element()).max(1e-6);
    let distance = radius / (FOV_Y_DEG.to_radians() * 0.5).sin() * 1.1;
    let camera = centre + direction(VIEW_AZIMUTH_DEG, VIEW_ELEVATION_DEG) * distance;
    let key_dir = direction(KEY_AZIMUTH_DEG, KEY_ELEVATION_DEG);
    let key = centre + key_dir * (KEY_DISTANCE * radius);
    let fill = centre + direction(FILL_AZIMUTH_DEG, FILL_ELEVATION_DEG) * (FILL_DISTANCE * radius);
    let reach = centre.abs().max_element() + GROUND_SIDE * radius;
    if !reach.is_finite() || reach >= MAX_MAGNITUDE {
        return Err(format!(
            "the model is too large to frame: its scene would need numbers beyond ±{MAX_MAGNITUDE:e} (docs/SCENE.md)"
        ));
    }
    let string = |s: &str| toml::Value::String(s.to_owned()).to_string();
    let mut text = format!(
        "# The scene ashlight made for the model {model}.\n\
         # The camera frames the model's bounding box from a three-quarter view; a key spot light\n\
         # with shadows and a fill light without are placed by the model's size and do not fall\n\
         # off with distance; a ground plane lies under it. See docs/SCENE.md.\n\n\
         [scene]\nmarkers = false\nbackground = [0.02, 0.02, 0.03]\n\n\
         [camera]\nposition = {camera}\ntarget = {centre}\nfov_y_deg = {FOV_Y_DEG:.1}\nnear = {near}\n\n\
         [[lights]]\nname = \"key\"\ntype = \"spot\"\nposition = {key}\ndirection = {key_axis}\n\
         colour = [1.0, 0.97, 0.92]\nambient_strength = 0.15\ndiffuse_strength = 1.0\nspecular_strength = 1.0\n\
         attenuation = [1.0, 0.0, 0.0]\nouter_deg = 32.0\ninner_deg = 22.0\n\n\
         [[lights]]\nname = \"fill\"\ntype = \"point\"\nposition = {fill}\ncolour = [0.85, 0.9, 1.0]\n\
         ambient_strength = 0.05\ndiffuse_strength = 0.3\nspecular_strength = 0.0\n\
         attenuation = [1.0, 0.0, 0.0]\ncast_shadows = false\nmarker = false\n",
        model = string(model_ref),
        camera = vector(camera),
        centre = vector(centre),
        near = number(0.02 * radius),
        key = vector(key),
        key_axis = vector(-key_dir),
        fill = vector(fill),
    );
    if options.ground {
        // Just under the lowest point, so a model's own floor does not fight the ground's depth.
        let ground = Vec3::new(centre.x, lo.y - 1e-3 * radius, centre.z);
        let side = number(GROUND_SIDE * radius);
        text.push_str(&format!(
            "\n[[materials]]\nname = \"ground\"\ndiffuse = [0.4, 0.4, 0.4]\nspecular = [0.1, 0.1, 0.1]\nshininess = 16\n\n\
             [[objects]]\nname = \"ground\"\nprimitive = \"plane\"\nposition = {}\nscale = [{side}, 1.0, {side}]\n\
             material = \"ground\"\n",
            vector(ground)
        ));
    }
    text.push_str(&format!("\n[[objects]]\nname = {}\nmodel = {}\n", string(name), string(model_ref)));
    Ok(text)
}

/// Unit vector at `azimuth` degrees from +Z towards +X and `elevation` degrees above the ground.
fn direction(azimuth_deg: f32, elevation_deg: f32) -> Vec3 {
    let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    Vec3::new(a.sin() * e.cos(), e.sin(), a.cos() * e.cos())
}

/// A TOML float that reads back to the same f32 (Rust's shortest round-trip form).
fn number(x: f32) -> String {
    let s = format!("{x}");
    if s.contains(['.', 'e', 'E']) { s } else { format!("{s}.0") }
}

fn vector(v: Vec3) -> String {
    format!("[{}, {}, {}]", number(v.x), number(v.y), number(v.z))
}

/// `path` made absolute against the working folder, `.` and `..` removed.
fn absolute(path: &Path) -> Result<PathBuf, InputError> {
    std::path::absolute(path)
        .map(|p| normalise_path(&p))
        .map_err(|e| InputError::new(path, format!("cannot make the path absolute: {e}")))
}

/// `target` as seen from the folder `base` (both absolute and normalised): `..` for each folder
/// of `base` past what they share. Where they share no root, `target` itself.
fn relative_path(target: &Path, base: &Path) -> PathBuf {
    let t: Vec<Component> = target.components().collect();
    let b: Vec<Component> = base.components().collect();
    let shared = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    // Sharing only the root, `../../..` up to it says less than the absolute path.
    if shared <= 1 {
        return target.to_path_buf();
    }
    let mut out: PathBuf = b[shared..].iter().map(|_| Component::ParentDir).collect();
    out.extend(&t[shared..]);
    out
}

/// The disk, except the model, already parsed to frame it.
struct Preloaded<'a> {
    path: &'a Path,
    /// The model's parse at the default crease angle, until the loader takes it.
    model: std::cell::RefCell<Option<ObjModel>>,
}

impl FileSource for Preloaded<'_> {
    fn read(&self, path: &Path) -> std::io::Result<Vec<u8>> {
        DiskFiles.read(path)
    }

    fn parsed_model(&self, path: &Path, crease_angle_deg: f32) -> Option<ObjModel> {
        let same = path == self.path && crease_angle_deg.to_bits() == DEFAULT_CREASE_ANGLE_DEG.to_bits();
        if same { self.model.borrow_mut().take() } else { None }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::LightKind;
    use crate::scene::description::parse_scene_str;

    // If this fails, the scene made for a model does not parse, or does not frame the model: the
    // camera must look at the box's centre from outside its bounding sphere, every light must be
    // placed by the model's size, and the ground must lie under the lowest point.
    #[test]
    fn the_made_scene_frames_the_model_at_any_scale() {
        for scale in [1e-3f32, 1.0, 550.0] {
            let (lo, hi) = (Vec3::new(-1.0, 0.0, -2.0) * scale, Vec3::new(3.0, 2.0, 2.0) * scale);
            let text = model_scene_text("m.obj", "m", lo, hi, &ModelSceneOptions::default()).expect("text");
            let d = parse_scene_str(&text, Path::new("/x/m.obj.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"));
            let (centre, radius) = ((lo + hi) * 0.5, (hi - lo).length() * 0.5);
            // Positions are relative to the scene's origin (the grid point nearest the camera).
            let world = |p: Vec3| (p.as_dvec3() + d.origin).as_vec3();
            assert!((world(d.camera.target) - centre).length() < 1e-4 * scale);
            let distance = (world(d.camera.position) - centre).length() / radius;
            assert!((2.5..4.0).contains(&distance), "camera at {distance} radii");
            assert!(d.camera.near < (distance - 1.0) * radius, "near plane cuts the model");
            assert_eq!(d.lights.len(), 2);
            let LightKind::Spot { position, .. } = d.lights[0].kind else { panic!("the key is a spot light") };
            assert!(((world(position) - centre).length() / radius - KEY_DISTANCE).abs() < 1e-3);
            assert!(d.lights[0].cast_shadows && !d.lights[1].cast_shadows);
            let ground = world(d.objects[0].transform.w_axis.truncate());
            assert!(ground.y < lo.y && ground.y > lo.y - 0.01 * radius, "ground at {}", ground.y);
            assert_eq!(d.objects.len(), 2);
        }
        let bare = model_scene_text("m.obj", "m", Vec3::ZERO, Vec3::ONE, &ModelSceneOptions { ground: false });
        assert_eq!(parse_scene_str(&bare.expect("text"), Path::new("/x/m.toml")).map(|d| d.objects.len()), Ok(1));
    }

    // If this fails, a saved scene names its model by a path that does not lead back to it from
    // the saved file's folder.
    #[test]
    fn relative_paths_lead_back() {
        let p = |s: &str| PathBuf::from(s);
        assert_eq!(relative_path(&p("/a/b/m.obj"), &p("/a/b")), p("m.obj"));
        assert_eq!(relative_path(&p("/a/b/m.obj"), &p("/a/c/d")), p("../../b/m.obj"));
        assert_eq!(relative_path(&p("/m/x.obj"), &p("/a")), p("/m/x.obj"));
    }

    // If this fails, a model too large for a scene file's numbers, or with no vertices, would
    // produce a scene that fails to load with a message about the made-up file.
    #[test]
    fn unframeable_boxes_are_refused() {
        let options = ModelSceneOptions::default();
        assert!(model_scene_text("m.obj", "m", Vec3::splat(-1e6), Vec3::splat(1e6), &options).is_err());
        assert!(model_scene_text("m.obj", "m", Vec3::INFINITY, Vec3::NEG_INFINITY, &options).is_err());
        let odd = model_scene_text("dir with \"quotes\"/m.obj", "m \"1\"", Vec3::ZERO, Vec3::ONE, &options);
        let d = parse_scene_str(&odd.expect("text"), Path::new("/x/s.toml")).expect("quotes are escaped");
        assert_eq!(d.objects[1].name, "m \"1\"");
    }

    // If this fails, the scene made for a model parses the model twice (a 10M-triangle OBJ took
    // twice as long: docs/PERF.md) or hands the loader another parse than its own: the preloaded
    // parse is given once, for its own path at the default crease angle only, and the scene
    // loaded through it has the model's triangles.
    #[test]
    fn the_model_is_parsed_once() {
        let text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        let path = Path::new("/m/tri.obj");
        let model = parse_obj_model(text, path, DEFAULT_CREASE_ANGLE_DEG).expect("parses");
        let files = Preloaded { path, model: std::cell::RefCell::new(Some(model.clone())) };
        assert_eq!(files.parsed_model(Path::new("/m/other.obj"), DEFAULT_CREASE_ANGLE_DEG), None);
        assert_eq!(files.parsed_model(path, 30.0), None);
        assert_eq!(files.parsed_model(path, DEFAULT_CREASE_ANGLE_DEG), Some(model));
        assert_eq!(files.parsed_model(path, DEFAULT_CREASE_ANGLE_DEG), None, "taken once");
        let scene_text =
            model_scene_text("tri.obj", "tri", Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), &ModelSceneOptions::default())
                .expect("frames");
        let files = Preloaded {
            path,
            model: std::cell::RefCell::new(parse_obj_model(text, path, DEFAULT_CREASE_ANGLE_DEG).ok()),
        };
        let (scene, _) = load_scene_str_reporting(&scene_text, Path::new("/m/tri.obj.toml"), &files).expect("loads");
        assert!(files.model.borrow().is_none(), "the loader took the preloaded parse");
        assert!(scene.meshes.iter().any(|m| m.indices.len() == 3), "the model's one triangle is in the scene");
    }
}
