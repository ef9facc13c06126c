//! Scenes far from the world's origin (issue 13, item 5): every shipped scene moved 10⁴, 10⁵ and
//! 10⁶ m along x and z renders as it does at the origin, because positions are rebased onto the
//! scene's origin in f64 when the file is read (`Scene::origin`) and so reach the renderer near
//! the camera. A control renders the same scene with world coordinates rounded to f32, as the
//! renderer did before, and must fail the bound: the test can tell the two apart.

mod common;

use std::path::{Path, PathBuf};

use ashlight::render::headless::RenderedImage;
use ashlight::scene::description::{DiskFiles, load_scene_str, translate};
use ashlight::scene::{LightKind, Scene};
use glam::{DVec3, Mat4};

const WIDTH: u32 = 128;
const HEIGHT: u32 = 72;
/// The bound on FLIP mean against the scene at the origin.
const LIMIT: f64 = 0.002;

/// Every shipped scene file (the default scene's file included).
fn scene_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["assets/scenes", "assets/scenes/bench", "assets/scenes/bench/lights"] {
        let mut in_dir: Vec<_> = std::fs::read_dir(root.join(dir))
            .expect("scene folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        in_dir.sort();
        files.extend(in_dir);
    }
    files
}

fn moved(path: &Path, offset: DVec3) -> Scene {
    let text = std::fs::read_to_string(path).expect("scene file");
    let text = translate::translated(&text, offset).expect("translates");
    load_scene_str(&text, path, &DiskFiles).expect("moved scene loads")
}

fn flip(a: &RenderedImage, b: &RenderedImage) -> f64 {
    ashlight::bench::compare(&a.rgba, &b.rgba, a.width, a.height, None).expect("same size").flip_mean
}

fn write_failure(name: &str, actual: &RenderedImage, expected: &RenderedImage) {
    let pixels = |img: &RenderedImage| -> Vec<DVec3> {
        (0..img.height).flat_map(|y| (0..img.width).map(move |x| (x, y))).map(|(x, y)| common::rgb(img, x, y)).collect()
    };
    common::write_failure_images(name, actual.width, actual.height, &pixels(actual), &pixels(expected));
}

// If this fails, a scene placed far from the world's origin renders differently from the same
// scene at the origin: a position rounded to f32 in world coordinates somewhere between the file
// and the shaders (acne speckles on curved objects, shifted shadow edges, wobbling geometry).
#[test]
fn every_shipped_scene_renders_far_from_the_origin_as_at_it_1_of_2() {
    far_from_the_origin_as_at_it(0);
}

#[test]
fn every_shipped_scene_renders_far_from_the_origin_as_at_it_2_of_2() {
    far_from_the_origin_as_at_it(1);
}

/// The scene files of one half (`half` 0: the even places in `scene_files`' order, 1: the odd),
/// so that the two tests run on two test threads.
fn far_from_the_origin_as_at_it(half: usize) {
    let gpu = common::gpu();
    let mut worst = 0.0f64;
    for path in scene_files().into_iter().skip(half).step_by(2) {
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let here = moved(&path, DVec3::ZERO);
        assert_eq!(here.origin, DVec3::ZERO, "{name}: a shipped scene keeps the world's origin");
        let base = gpu.render(&here, WIDTH, HEIGHT, 4);
        for d in [1e4, 1e5, 1e6] {
            let far = moved(&path, DVec3::new(d, 0.0, d));
            assert_ne!(far.origin, DVec3::ZERO);
            let image = gpu.render(&far, WIDTH, HEIGHT, 4);
            let f = flip(&image, &base);
            println!("{name} moved by {d:e}: FLIP {f:.5} against the origin");
            if f > LIMIT {
                write_failure(&format!("far-origin-{name}-{d:e}"), &image, &base);
            }
            assert!(f <= LIMIT, "{name} moved by {d:e}: FLIP {f:.5} > {LIMIT}");
            worst = worst.max(f);
        }
    }
    println!("worst FLIP {worst:.5} (limit {LIMIT})");
}

/// `scene` with its positions in world coordinates rounded to f32: what the renderer saw before
/// scenes were rebased.
fn in_world_f32(scene: &Scene) -> Scene {
    let o = scene.origin.as_vec3();
    let mut s = scene.clone();
    s.origin = DVec3::ZERO;
    s.camera.position += o;
    s.camera.target += o;
    for l in &mut s.lights {
        match &mut l.kind {
            LightKind::Point { position } | LightKind::Spot { position, .. } => *position += o,
            LightKind::Directional { .. } => {}
        }
    }
    for obj in &mut s.objects {
        obj.transform = Mat4::from_translation(o) * obj.transform;
    }
    s
}

// If this fails, the first test above could not have failed: the default scene 10⁵ m out with
// f32 world coordinates (the renderer before the rebase) must render measurably differently
// from the scene at the origin (the issue measured FLIP 0.026 on the peer scene).
#[test]
fn world_coordinates_in_f32_fail_the_bound() {
    let gpu = common::gpu();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/default.toml");
    let base = gpu.render(&moved(&path, DVec3::ZERO), WIDTH, HEIGHT, 4);
    let far = moved(&path, DVec3::new(1e5, 0.0, 1e5));
    let rebased = flip(&gpu.render(&far, WIDTH, HEIGHT, 4), &base);
    let naive = flip(&gpu.render(&in_world_f32(&far), WIDTH, HEIGHT, 4), &base);
    println!("default scene 1e5 out: FLIP {rebased:.5} rebased, {naive:.5} in f32 world coordinates");
    assert!(rebased <= LIMIT, "rebased {rebased}");
    assert!(naive > LIMIT, "f32 world coordinates: FLIP {naive} — the bound cannot tell them apart");
}
