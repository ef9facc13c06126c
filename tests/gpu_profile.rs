//! The profiler and the shadow cache (S21, S22) on the GPU: every pass has a timestamp, the pass
//! times add up to no more than the frame's wall time, and a static scene renders its shadow maps
//! once.

mod common;

use ashlight::profile::{ProfileOptions, profile};
use ashlight::render::headless::Headless;
use ashlight::render::light_views::Projection;
use ashlight::scene::description::default_scene;

// If this fails, the profiler misses a pass or reports times that cannot be (passes summing to
// more than the wall time between frames).
#[test]
fn profiler_reports_every_pass_consistently() {
    let scene = default_scene().expect("default scene");
    let gpu = common::gpu();
    let options = ProfileOptions {
        width: 96,
        height: 64,
        samples: 4,
        warmup: 2,
        frames: 8,
        rerender_shadows: true,
        layered_shadows: false,
    };
    let report = profile(&gpu.device, &scene, &options).expect("profile");
    gpu.assert_clean();
    let names: Vec<&str> = report.passes.iter().map(|p| p.0).collect();
    for pass in ["shadows", "opaque", "markers", "transparent", "resolve"] {
        assert!(names.contains(&pass), "pass {pass} missing from {names:?}");
    }
    let frames = report.frame_ms.len();
    assert_eq!(frames, 8);
    // Frames in flight: the times of frame i are read when its slot comes round again, so the
    // last frames have none; every reported frame's passes fit inside the total wall time.
    let total_wall: f64 = report.frame_ms.iter().sum();
    let total_gpu: f64 = report.passes.iter().flat_map(|p| p.1.iter()).sum();
    assert!(total_gpu > 0.0, "GPU times are measured");
    assert!(total_gpu <= total_wall * 1.05, "passes {total_gpu:.2} ms exceed wall time {total_wall:.2} ms");
    assert!(report.passes.iter().all(|p| p.1.iter().all(|t| t.is_finite() && *t >= 0.0)));
}

// If this fails, a static scene re-renders its shadow maps every frame (wasted work, S21), or the
// cache is never filled: from a still camera no frame after the first renders a layer, and a
// moved camera re-renders at most the directional lights' layers (their box follows the view).
#[test]
fn a_static_scene_renders_its_shadow_maps_once() {
    let scene = default_scene().expect("default scene");
    let gpu = common::gpu();
    let mut h = Headless::new(&gpu.device, &scene, 64, 48, 1).expect("renderer");
    let plan = h.renderer.shadow_plan().expect("the default scene has shadows");
    let layers = plan.depth_layers();
    let directional: u32 = plan
        .layers
        .iter()
        .filter(|l| matches!(l.view.projection, Projection::Orthographic { .. }))
        .map(|l| 1 + u32::from(l.transparent.is_some()))
        .sum();
    h.frame(&scene, &scene.camera).expect("frame");
    assert_eq!(h.renderer.shadow_layers_rendered, layers, "the first frame renders every layer");
    for _ in 0..4 {
        h.frame(&scene, &scene.camera).expect("frame");
        assert_eq!(h.renderer.shadow_layers_rendered, 0, "a still camera does not re-render shadows");
    }
    for k in 1..=4 {
        let mut camera = scene.camera;
        camera.position.x += 0.3 * k as f32;
        h.frame(&scene, &camera).expect("frame");
        let n = h.renderer.shadow_layers_rendered;
        assert!(n <= directional, "a moved camera re-rendered {n} layers, more than the {directional} directional");
    }
    h.renderer.invalidate_shadows();
    h.frame(&scene, &scene.camera).expect("frame");
    assert_eq!(h.renderer.shadow_layers_rendered, layers, "invalidation re-renders them");
    h.finish().expect("finish");
    drop(h);
    gpu.assert_clean();
}
