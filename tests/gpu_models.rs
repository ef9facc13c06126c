//! Models with their own materials (MTL, issue 14) on the GPU: the Cornell box renders with its
//! red and green side walls and white back wall; the viking room renders textured and near the
//! CPU reference rendered from the same scene (FLIP); and every model of the MTL and OBJ corpora
//! (../shared/testdata/{mtl,obj}), opened as `ashlight render MODEL.obj` opens it, loads and
//! renders validation-clean. ≤ 256×256, validation on.

mod common;

use std::path::Path;

use ashlight::bench::metrics::compare;
use ashlight::reference::{Options, Reference, primary_ray};
use ashlight::render::headless::RenderedImage;
use ashlight::scene::description::{DiskFiles, load_scene_str_reporting};
use ashlight::scene::model_scene::{ModelSceneOptions, load_model_scene};
use ashlight::scene::{ColourSource, Scene};
use common::*;
use glam::DVec3;

/// A scene file's text placed beside the model, loaded from disk with its warnings.
fn scene_beside(dir: &Path, text: &str) -> (Scene, Vec<String>) {
    let source = dir.join("test-scene.toml");
    let (scene, warnings) =
        load_scene_str_reporting(text, &source, &DiskFiles).unwrap_or_else(|e| panic!("{e}\n{text}"));
    (scene, warnings.lines())
}

/// The classic Cornell box camera, looking into the open side, lit by one white point light
/// under the ceiling's lamp, with no fall-off across the box (550 units wide).
const CORNELL: &str = r#"
[camera]
position = [278.0, 273.0, -800.0]
target = [278.0, 273.0, 0.0]
fov_y_deg = 39.3
near = 1.0

[[lights]]
type = "point"
position = [278.0, 500.0, 279.6]
colour = [1.0, 1.0, 1.0]
attenuation = [1.0, 0.0, 0.0]
ambient_strength = 0.2
diffuse_strength = 0.8
specular_strength = 0.0
marker = false

[[objects]]
name = "box"
model = "cornell_box.obj"
"#;

/// What the centre of pixel (x, y) sees first: the object's name, and for the white group
/// whether it is the back wall (z = 559.2) rather than the floor, ceiling or blocks.
fn surface_at(r: &Reference, scene: &Scene, side: u32, x: u32, y: u32) -> Option<String> {
    let ray = primary_ray(&scene.camera, side, side, x, y, 0.5, 0.5);
    let hit = r.tracer.intersect(&ray, f64::INFINITY)?;
    let name = scene.objects.get(hit.object as usize)?.name.clone();
    let back = (ray.origin + ray.dir * hit.t).z > 559.0;
    Some(if name == "box [white]" && back { "back wall".into() } else { name })
}

/// Mean linear colour over the pixels that see `surface`, and how many there are.
fn colour_of(image: &RenderedImage, seen: &[Option<String>], side: u32, surface: &str) -> (DVec3, usize) {
    let mut sum = DVec3::ZERO;
    let mut n = 0;
    for (i, s) in seen.iter().enumerate() {
        if s.as_deref() == Some(surface) {
            sum += rgb(image, i as u32 % side, i as u32 / side);
            n += 1;
        }
    }
    (sum / n.max(1) as f64, n)
}

/// Red, green and white, as the issue asks: a channel at least three times each other one, or
/// all three within 15 % of each other, and bright enough to be lit.
fn is_red(c: DVec3) -> bool {
    c.x > 0.05 && c.x > 3.0 * c.y && c.x > 3.0 * c.z
}
fn is_green(c: DVec3) -> bool {
    c.y > 0.05 && c.y > 3.0 * c.x && c.y > 3.0 * c.z
}
fn is_white(c: DVec3) -> bool {
    c.min_element() > 0.05 && c.max_element() < 1.15 * c.min_element()
}

// If this fails, the Cornell box does not render as its MTL file says (the issue's "every wall in
// the default gold"): its `usemtl` groups must become objects with their own materials, so the
// pixels of the wall at x ≈ 552 are red, those at x = 0 green, the back wall white. A control
// with every part overridden by the default material must fail the same checks.
#[test]
fn cornell_box_walls_have_their_mtl_colours() {
    let Some(dir) = ashlight::testing::corpus("mtl/cornell-box") else { return };
    let side = 128;
    let (scene, warnings) = scene_beside(&dir, CORNELL);
    assert!(warnings.is_empty(), "the Cornell box's MTL loads without warnings: {warnings:?}");
    let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
    for wall in ["box [red]", "box [green]", "box [white]"] {
        assert!(names.contains(&wall), "{wall} is one of the objects: {names:?}");
    }
    let gpu = gpu();
    let image = gpu.render(&scene, side, side, 4);
    let r = Reference::new(&scene, Options { width: side, height: side, spp: 1, ..Options::default() });
    let seen: Vec<Option<String>> =
        (0..side * side).map(|i| surface_at(&r, &scene, side, i % side, i / side)).collect();
    let check = |image, what: &str| {
        let (red, n_red) = colour_of(image, &seen, side, "box [red]");
        let (green, n_green) = colour_of(image, &seen, side, "box [green]");
        let (white, n_white) = colour_of(image, &seen, side, "back wall");
        eprintln!(
            "{what}: red wall {red:.3} ({n_red} px), green wall {green:.3} ({n_green}), back wall {white:.3} ({n_white})"
        );
        assert!(n_red > 500 && n_green > 500 && n_white > 1000, "walls in view: {n_red}, {n_green}, {n_white}");
        (is_red(red), is_green(green), is_white(white))
    };
    assert_eq!(check(&image, "MTL materials"), (true, true, true));
    // Red on the left, as the classic image has it: the camera looks along +Z, so +X is left.
    assert_eq!(seen[(side / 2 * side + 4) as usize].as_deref(), Some("box [red]"), "the red wall is on the left");

    let (mut gold, _) = scene_beside(&dir, CORNELL);
    let default = gold.materials.iter().position(|m| m.name == "default").expect("a default material");
    gold.objects.iter_mut().for_each(|o| o.material = default);
    let control = gpu.render(&gold, side, side, 4);
    assert_eq!(check(&control, "control, all default"), (false, false, false), "the checks can fail");
}

/// The Vulkan tutorial's viking room: Z up in the file, so turned onto Y up. Its faces say
/// `usemtl Texture1` while its MTL defines `room`: the `materials` table maps one to the other.
const VIKING: &str = r#"
[camera]
position = [1.5, 1.3, -1.5]
target = [0.0, 0.25, 0.0]
fov_y_deg = 40

[[lights]]
type = "point"
position = [0.2, 0.9, -0.3]
colour = [1.0, 1.0, 1.0]
attenuation = [1.0, 0.0, 0.0]
diffuse_strength = 0.9
specular_strength = 0.3
marker = false

[[objects]]
name = "room"
model = "viking_room.obj"
rotation_deg = [-90.0, 0.0, 0.0]
materials = { Texture1 = "room" }
"#;

/// FLIP mean of the viking room against the reference, at most: the issue's figure. Measured on
/// lavapipe: 0.0272. What remains is texture filtering (the GPU samples mipmaps, the reference the
/// base level, as docs/ACCURACY.md says) and surfaces facing away from the light, whose ambient
/// the shadow map reduces where the ray cast from the thin geometry does not.
const VIKING_FLIP: f64 = 0.03;

// If this fails, the viking room does not render textured (`map_Kd` must reach the material and
// the GPU sample it like the reference does), or the GPU image is farther than FLIP 0.03 from the
// CPU reference of the same scene at 256×256. The control, the room in the default material
// against the textured reference, must exceed the threshold, or the threshold could not catch
// a lost texture.
#[test]
fn viking_room_is_textured_and_near_the_reference() {
    let Some(dir) = ashlight::testing::corpus("mtl/viking-room") else { return };
    let side = 256;
    let (scene, warnings) = scene_beside(&dir, VIKING);
    assert_eq!(warnings.len(), 1, "one warning, for Ni, Tf and illum: {warnings:?}");
    let room = &scene.materials[scene.objects[0].material];
    assert!(matches!(room.diffuse, ColourSource::Texture(_)), "map_Kd became the diffuse texture: {room:?}");
    assert_eq!(scene.textures.first().map(|t| (t.width, t.height)), Some((1024, 1024)));
    let gpu = gpu();
    let image = gpu.render(&scene, side, side, 4);
    let options = Options { width: side, height: side, spp: 4, shadows: true, ..Options::default() };
    let reference = ashlight::reference::render(&scene, &options).to_rgba_f32();
    let m = compare(&image.rgba, &reference, side, side, None).expect("metrics");
    eprintln!("viking room: FLIP mean {:.5}, p99 {:.5}, RMSE {:.5}", m.flip_mean, m.flip_p99, m.rmse);

    let (mut plain, _) = scene_beside(&dir, VIKING);
    let default = plain.materials.iter().position(|m| m.name == "default").expect("a default material");
    plain.objects.iter_mut().for_each(|o| o.material = default);
    plain.markers = false;
    let untextured = gpu.render(&plain, side, side, 4);
    let control = compare(&untextured.rgba, &reference, side, side, None).expect("metrics");
    eprintln!("control (default material): FLIP mean {:.5}", control.flip_mean);
    let to_dvec3 = |rgba: &[f32]| -> Vec<DVec3> {
        rgba.chunks_exact(4).map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))).collect()
    };
    if m.flip_mean > VIKING_FLIP || std::env::var_os("ASHLIGHT_TEST_IMAGES").is_some() {
        write_failure_images("viking-room", side, side, &to_dvec3(&image.rgba), &to_dvec3(&reference));
    }
    assert!(
        control.flip_mean > VIKING_FLIP,
        "the control passes ({:.5}): the threshold cannot fail",
        control.flip_mean
    );
    assert!(m.flip_mean <= VIKING_FLIP, "FLIP mean {:.5} > {VIKING_FLIP}", m.flip_mean);
}

// If this fails, a model of the corpora cannot be opened the way `ashlight render MODEL.obj`
// opens it (framed, lit, on a ground), panics, gives NaN, draws nothing, or is not
// validation-clean.
#[test]
fn every_corpus_model_opens_directly() {
    let (Some(mtl), Some(obj)) = (ashlight::testing::corpus("mtl"), ashlight::testing::corpus("obj")) else { return };
    let mut models: Vec<std::path::PathBuf> = ["cornell-box/cornell_box.obj", "viking-room/viking_room.obj"]
        .iter()
        .map(|m| mtl.join(m))
        .chain(std::fs::read_dir(&obj).expect("the OBJ corpus").filter_map(|e| e.ok().map(|e| e.path())))
        .filter(|p| p.extension().is_some_and(|e| e == "obj"))
        .collect();
    models.sort();
    let gpu = gpu();
    for path in &models {
        let made = load_model_scene(path, None, &ModelSceneOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        for w in made.warnings.lines() {
            eprintln!("{}: warning: {w}", path.display());
        }
        let image = gpu.render(&made.scene, 96, 96, 4);
        let bg = made.scene.background;
        let drawn = image.rgba.chunks_exact(4).filter(|p| (0..3).any(|k| (p[k] - bg[k]).abs() > 0.01)).count();
        assert!(drawn > 96 * 96 / 4, "{}: only {drawn} pixels drawn", path.display());
    }
    assert!(models.len() >= 9, "two MTL models and seven OBJ models ({})", models.len());
}
