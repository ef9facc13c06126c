//! Batched, instanced drawing (`render/instances.rs`, `render/shadow/draws.rs`) on the GPU:
//! batching changes no pixel of any shipped scene, in either shadow path, and the per-frame
//! instance buffer grows between frames without a read of a buffer in flight.

mod common;

use ashlight::render::headless::{Headless, RenderedImage};
use ashlight::render::plan::Skips;
use ashlight::scene::Scene;
use ashlight::scene::description::default_scene;
use glam::Vec3;

fn shipped_scenes() -> Vec<(String, Scene)> {
    common::scenes_in(&["assets/scenes", "assets/scenes/bench"], &[])
}

/// Render `scene` once with maps re-rendered (the layered pass) or one layer per pass.
fn render(gpu: &common::Gpu, scene: &Scene, skips: Skips, layered: bool) -> RenderedImage {
    let mut h = Headless::new(&gpu.device, scene, 128, 72, 4).expect("renderer");
    h.renderer.set_skips(skips).expect("skips");
    h.renderer.cache_shadows = false;
    h.renderer.set_layered_shadows(layered);
    let image = h.render(scene, &scene.camera).expect("render");
    gpu.assert_clean();
    assert_eq!(image.non_finite_count(), 0);
    image
}

fn max_difference(a: &RenderedImage, b: &RenderedImage) -> f32 {
    a.rgba.iter().zip(&b.rgba).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

// If this fails, batching draws something other than what one draw per object draws: an object
// lost, repeated or drawn with another's transform or material, a caster missing from a view
// that sees it, or a blend order broken. Same instance path with batches of one, so the images
// must be bit-identical, in the layered shadow pass and one pass per layer.
#[test]
fn batching_changes_no_pixel() {
    let gpu = common::gpu();
    let unbatched = Skips::ALL.without("batching").expect("a skip");
    let mut scenes = shipped_scenes();
    scenes.push(("default × 40".into(), crowd(40)));
    for (name, scene) in scenes {
        for layered in [true, false] {
            let on = render(&gpu, &scene, Skips::ALL, layered);
            let off = render(&gpu, &scene, unbatched, layered);
            let diff = max_difference(&on, &off);
            println!("{name} (layered {layered}): max |batched − unbatched| = {diff}");
            assert_eq!(diff, 0.0, "{name}, layered {layered}");
        }
    }
}

/// The default scene's objects repeated `copies` times on a grid: objects sharing meshes and
/// materials.
fn crowd(copies: usize) -> Scene {
    let mut crowd = default_scene().expect("default scene");
    let originals = crowd.objects.clone();
    for k in 1..copies {
        for o in &originals {
            let mut copy = o.clone();
            let offset = Vec3::new((k % 8) as f32 * 2.5 - 9.0, 0.0, -((k / 8) as f32) * 2.5);
            copy.transform = glam::Mat4::from_translation(offset) * copy.transform;
            crowd.objects.push(copy);
        }
    }
    crowd
}

// If this fails, the instance buffer is replaced while a frame in flight still reads it, or a
// grown buffer is not the one the frame's sets point at: the first frames look away from a
// crowd of objects (few entries), then at it with every layer re-rendered, which needs larger
// buffers in both frame slots; the images must be a fresh renderer's.
#[test]
fn instance_buffer_grows_between_frames() {
    let gpu = common::gpu();
    let scene = crowd(40);
    let mut away = scene.camera;
    away.target = away.position + (away.position - scene.camera.target);
    let mut h = Headless::new(&gpu.device, &scene, 96, 54, 4).expect("renderer");
    h.renderer.cache_shadows = false;
    h.renderer.set_skips(Skips::ALL.without("light-culling").expect("a skip")).expect("skips");
    for _ in 0..3 {
        h.frame(&scene, &away).expect("frame");
    }
    let before = h.renderer.instance_capacity();
    h.frame(&scene, &scene.camera).expect("frame");
    let grown = h.render(&scene, &scene.camera).expect("render");
    let after = h.renderer.instance_capacity();
    drop(h);
    println!("instance buffers: {before:?} bytes, then {after:?}");
    assert!(before.iter().zip(&after).all(|(b, a)| a > b), "{before:?} → {after:?}");
    let mut fresh = Headless::new(&gpu.device, &scene, 96, 54, 4).expect("renderer");
    fresh.renderer.cache_shadows = false;
    fresh.renderer.set_skips(Skips::ALL.without("light-culling").expect("a skip")).expect("skips");
    let expected = fresh.render(&scene, &scene.camera).expect("render");
    drop(fresh);
    gpu.assert_clean();
    assert_eq!(max_difference(&grown, &expected), 0.0);
}
