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
// must be bit-identical, in the layered shadow pass and one pass per layer (two tests, so that
// they run on two test threads).
#[test]
fn batching_changes_no_pixel_in_the_layered_pass() {
    batching_changes_no_pixel(true);
}

#[test]
fn batching_changes_no_pixel_in_a_pass_per_layer() {
    batching_changes_no_pixel(false);
}

fn batching_changes_no_pixel(layered: bool) {
    let gpu = common::gpu();
    let unbatched = Skips::ALL.without("batching").expect("a skip");
    let mut scenes = shipped_scenes();
    scenes.push(("default × 40".into(), crowd(40)));
    for (name, scene) in scenes {
        let on = render(&gpu, &scene, Skips::ALL, layered);
        let off = render(&gpu, &scene, unbatched, layered);
        let diff = max_difference(&on, &off);
        println!("{name} (layered {layered}): max |batched − unbatched| = {diff}");
        assert_eq!(diff, 0.0, "{name}, layered {layered}");
    }
}

// If this fails, the welded triangles the shadow passes draw (`GpuMesh::welded`) are not the
// mesh's: a corner moved, a triangle lost or turned (a culled back face), or a cut-out caster
// drawn without its coordinates. Same positions bit for bit, so every layer, and so every image,
// must be bit-identical with the `welded-casters` skip off: every shipped scene in the layered
// shadow pass, and the default scene and a crowd of its objects in a pass per layer too (both
// draw through `draw_batches`).
#[test]
fn welded_casters_change_no_pixel() {
    let gpu = common::gpu();
    let unwelded = Skips::ALL.without("welded-casters").expect("a skip");
    // Positive control: the default scene's cubes are welded, so the comparison compares.
    let scene = default_scene().expect("default scene");
    let h = Headless::new(&gpu.device, &scene, 16, 16, 1).expect("renderer");
    assert!(h.renderer.scene_gpu.meshes.iter().any(|m| m.welded.is_some()), "no mesh is welded");
    drop(h);
    let mut scenes = shipped_scenes();
    scenes.push(("default × 8".into(), crowd(8)));
    for (name, scene) in scenes {
        let both = name.contains("default");
        for layered in [true, false].into_iter().filter(|&l| l || both) {
            let on = render(&gpu, &scene, Skips::ALL, layered);
            let off = render(&gpu, &scene, unwelded, layered);
            let diff = max_difference(&on, &off);
            println!("{name} (layered {layered}): max |welded − unwelded| = {diff}");
            assert_eq!(diff, 0.0, "{name}, layered {layered}");
        }
    }
}

/// The default scene's objects (but its ground) repeated `copies` times on a grid: objects
/// sharing meshes and materials.
fn crowd(copies: usize) -> Scene {
    let mut crowd = default_scene().expect("default scene");
    let originals = crowd.objects.clone();
    // Apart, and not the ground: where two surfaces coincide, depth testing keeps the one drawn
    // last, so a batch order other than front to back would pick the other.
    for k in 1..copies {
        for o in originals.iter().filter(|o| o.name != "ground") {
            let mut copy = o.clone();
            let offset = Vec3::new((k % 8) as f32 * 7.3 - 26.0, 0.0, -((k / 8) as f32) * 7.9);
            copy.transform = glam::Mat4::from_translation(offset) * copy.transform;
            crowd.objects.push(copy);
        }
    }
    crowd
}

// If this fails, the instance buffer is replaced while a frame in flight still reads it, or a
// grown buffer is not the one the frame's sets point at: the first frames look away from a
// crowd of 480 objects (a few entries: the markers), then at all of it, which needs larger
// buffers in both frame slots; the images must be a fresh renderer's. No shadows, so the first
// frames' shadow passes do not grow the buffers first.
#[test]
fn instance_buffer_grows_between_frames() {
    let gpu = common::gpu();
    let mut scene = crowd(60);
    scene.lights.iter_mut().for_each(|l| l.cast_shadows = false);
    scene.camera.position = Vec3::new(0.0, 60.0, 30.0);
    scene.camera.target = Vec3::new(0.0, 0.0, -25.0);
    let mut away = scene.camera;
    away.target = away.position + (away.position - scene.camera.target);
    let mut h = Headless::new(&gpu.device, &scene, 96, 54, 4).expect("renderer");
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
    let expected = fresh.render(&scene, &scene.camera).expect("render");
    drop(fresh);
    gpu.assert_clean();
    assert_eq!(max_difference(&grown, &expected), 0.0);
}

// If this fails, culling the back faces of closed meshes removes something visible: on every
// shipped scene, a scene whose camera stands inside a closed cube (its inside walls are all that
// is seen) and one with mirrored closed objects (negative scale turns the winding inside out),
// the image with the culling must be the one without it, but for samples exactly on a
// silhouette edge, which the rasteriser's tie rule may give to the culled back face (one sample
// of four: a change of at most a quarter of the colour step there, in under 0.3 % of pixels).
#[test]
fn back_face_culling_changes_no_pixel() {
    use ashlight::scene::primitives::{Primitive, build};
    let gpu = common::gpu();
    let no_culling = Skips::ALL.without("back-faces").expect("a skip");
    let mut scenes = shipped_scenes();
    let mut inside = default_scene().expect("default scene");
    inside.meshes.push(build(Primitive::Cube));
    let mut room = inside.objects[0].clone();
    room.mesh = inside.meshes.len() - 1;
    room.transform = glam::Mat4::from_translation(inside.camera.position) * glam::Mat4::from_scale(Vec3::splat(30.0));
    room.casts_shadows = false;
    inside.objects.push(room);
    scenes.push(("camera inside a cube".into(), inside));
    let mut mirrored = default_scene().expect("default scene");
    for o in &mut mirrored.objects {
        o.transform = glam::Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)) * o.transform;
    }
    scenes.push(("mirrored".into(), mirrored));
    // A 150° view at 16:9 whose near plane (0.2 ahead, 1.33 to each side) cuts into the side of
    // a cube 1.0 from the eye (between 4 and 7.7 × near, where its corners reach): the cut shows
    // the cube's inside, all back faces.
    let mut cut = default_scene().expect("default scene");
    cut.meshes.push(build(Primitive::Cube));
    let mut block = cut.objects[0].clone();
    block.mesh = cut.meshes.len() - 1;
    block.transform = glam::Mat4::from_translation(Vec3::new(3.0, 0.0, 0.0)) * glam::Mat4::from_scale(Vec3::splat(4.0));
    cut.objects = vec![block];
    cut.camera.fov_y_deg = 150.0;
    cut.camera.near = 0.2;
    cut.camera.position = Vec3::ZERO;
    cut.camera.target = Vec3::new(0.0, 0.0, -1.0);
    scenes.push(("near plane cutting a cube".into(), cut));
    for (name, scene) in scenes {
        let on = render(&gpu, &scene, Skips::ALL, true);
        let off = render(&gpu, &scene, no_culling, true);
        let diff = max_difference(&on, &off);
        let changed = on.rgba.chunks_exact(4).zip(off.rgba.chunks_exact(4)).filter(|(a, b)| a != b).count();
        let share = changed as f64 / (on.rgba.len() / 4) as f64;
        println!("{name}: max |back faces culled − drawn| = {diff}, {changed} pixels ({:.3} %)", share * 100.0);
        assert!(share < 0.003, "{name}: {changed} pixels changed");
        assert!(diff <= 0.25 * on.rgba.iter().chain(&off.rgba).fold(0.0f32, |m, v| m.max(v.abs())), "{name}: {diff}");
    }
}

// If this fails, a scene with no object and no light (an empty file is a valid scene) makes an
// empty transforms buffer, a zero-byte copy the validation layer rejects.
#[test]
fn an_empty_scene_renders_clean() {
    let gpu = common::gpu();
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("empty.toml");
    std::fs::write(&path, "").expect("written");
    let scene = ashlight::scene::description::load_scene_file(&path).expect("an empty scene loads");
    assert!(scene.objects.is_empty() && scene.lights.is_empty());
    let image = render(&gpu, &scene, Skips::ALL, true);
    assert_eq!(image.non_finite_count(), 0);
}
