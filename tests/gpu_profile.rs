//! The profiler and the shadow cache (S21, S22) on the GPU: every pass has a timestamp (the
//! shadow passes one per group of layers), the pass times add up to no more than the frame's wall
//! time, and a static scene renders its shadow maps once.

mod common;

use ashlight::profile::{ProfileOptions, StartUp, profile};
use ashlight::render::headless::Headless;
use ashlight::render::light_views::Projection;
use ashlight::render::shadow::is_shadow_pass;
use ashlight::scene::description::default_scene;

/// Names of the shadow groups a report has.
fn shadow_groups(report: &ashlight::profile::ProfileReport) -> Vec<&'static str> {
    report.passes.iter().map(|p| p.0).filter(|n| is_shadow_pass(n)).collect()
}

// If this fails, the profiler misses a pass or reports times that cannot be (passes summing to
// more than the wall time between frames), or the shadow passes are not timed per group: the
// default scene's two point lights render as one layered pass where the device supports it, as a
// "point" group one pass per layer otherwise or when asked, and its transparent pane's layers as
// a transmittance group; the shadow total is the sum of the groups.
#[test]
fn profiler_reports_every_pass_consistently() {
    let scene = default_scene().expect("default scene");
    let gpu = common::gpu();
    for per_layer_shadows in [false, true] {
        let options = ProfileOptions {
            width: 96,
            height: 64,
            samples: 4,
            warmup: 2,
            frames: 8,
            rerender_shadows: true,
            per_layer_shadows,
            ..Default::default()
        };
        let report = profile(&gpu.device, &scene, &options).expect("profile");
        gpu.assert_clean();
        let names: Vec<&str> = report.passes.iter().map(|p| p.0).collect();
        for pass in ["opaque", "markers", "transparent", "resolve"] {
            assert!(names.contains(&pass), "pass {pass} missing from {names:?}");
        }
        let layered = !per_layer_shadows && gpu.device.info.shader_output_layer;
        let opaque_group = if layered { "shadows: layered" } else { "shadows: point" };
        // No min/max chain: at this size its build would cover more changed texels per pixel
        // than a re-rendered frame's chain may (`CHAIN_TEXELS_PER_PIXEL`, src/render/mod.rs).
        let groups = [opaque_group, "shadows: transmittance"];
        assert_eq!(shadow_groups(&report), groups, "per layer: {per_layer_shadows}");
        let frames = report.frame_ms.len();
        assert_eq!(frames, 8);
        // Frames in flight: the times of frame i are read when its slot comes round again, so the
        // last frames have none; every reported frame's passes fit inside the total wall time.
        let total_wall: f64 = report.frame_ms.iter().sum();
        let total_gpu: f64 = report.passes.iter().flat_map(|p| p.1.iter()).sum();
        assert!(total_gpu > 0.0, "GPU times are measured");
        assert!(total_gpu <= total_wall * 1.05, "passes {total_gpu:.2} ms exceed wall time {total_wall:.2} ms");
        assert!(report.passes.iter().all(|p| p.1.iter().all(|t| t.is_finite() && *t >= 0.0)));
        // Every timed frame rendered every group, so the totals add up to the groups' times.
        let groups: f64 = report.passes.iter().filter(|p| is_shadow_pass(p.0)).flat_map(|p| p.1.iter()).sum();
        let totals: f64 = report.shadow_total_ms.iter().sum();
        assert!((groups - totals).abs() <= 1e-9 * groups.max(1.0), "groups {groups} ms, totals {totals} ms");
        assert!(format!("{report}").contains("| shadows (total) |"), "{report}");
        // The CPU frame is split into its phases, one value per timed frame each, and together
        // they fit in the frame's wall time (the loop's own bookkeeping is the rest).
        let phases: Vec<&str> = report.cpu_phases.iter().map(|p| p.0).collect();
        assert_eq!(phases, ["wait", "plan", "clusters", "record", "submit"]);
        assert!(report.cpu_phases.iter().all(|p| p.1.len() == 8 && p.1.iter().all(|t| t.is_finite() && *t >= 0.0)));
        let cpu: f64 = report.cpu_phases.iter().flat_map(|p| p.1.iter()).sum();
        assert!(cpu > 0.0 && cpu <= total_wall * 1.01, "CPU phases {cpu:.3} ms against {total_wall:.3} ms of frames");
        assert_eq!(report.cpu_scopes.len(), 8 * 5);
        assert!(report.cpu_scopes.iter().any(|s| s.name == "frame 0: plan"), "{:?}", report.cpu_scopes.first());
        assert!(format!("{report}").contains("| CPU | median ms | p95 ms |"), "{report}");
        // Start-up: the renderer's own pipelines are counted in its creation (not the earlier
        // renderers' on the same device), the lit shader's lower tiers (the default scene's
        // floor is partly out of every shadow) and the full pipelines of the kinds it draws
        // (built on first use) over the frames, and their build time is inside
        // the creation's wall time.
        let StartUp { renderer_ms, pipelines_at_creation: (n, n_ms), pipelines_in_frames: (m, m_ms) } = report.start_up;
        assert!((8..100).contains(&n), "{n} pipelines at creation");
        assert!(m > 0 && m_ms > 0.0, "{m} pipelines over the frames, {m_ms} ms");
        assert!(n_ms > 0.0 && n_ms <= renderer_ms, "pipelines {n_ms} ms of a {renderer_ms} ms creation");
        assert!(format!("{report}").contains(&format!("{n} pipelines built in it")), "{report}");
    }
}

// If this fails, layers are timed in the wrong group: the grazing bench scene has one
// directional and one spot light, each casting, and no point light or transparent caster. With
// 16² layers a re-rendered frame's changes are within the min/max chain's budget
// (`CHAIN_TEXELS_PER_PIXEL`), so its build is timed too, as its own group.
#[test]
fn shadow_layers_are_timed_per_light_kind() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench/grazing.toml");
    let mut scene = ashlight::scene::description::load_scene_file(&path).expect("bench scene");
    scene.shadows.resolution = 16;
    let gpu = common::gpu();
    let options = ProfileOptions {
        width: 64,
        height: 36,
        samples: 1,
        warmup: 1,
        frames: 4,
        rerender_shadows: true,
        per_layer_shadows: true,
        ..Default::default()
    };
    let report = profile(&gpu.device, &scene, &options).expect("profile");
    gpu.assert_clean();
    assert_eq!(shadow_groups(&report), ["shadows: directional", "shadows: spot", "shadows: hierarchy"]);
    let total_wall: f64 = report.frame_ms.iter().sum();
    let total_gpu: f64 = report.passes.iter().flat_map(|p| p.1.iter()).sum();
    assert!(total_gpu <= total_wall * 1.05, "passes {total_gpu:.2} ms exceed wall time {total_wall:.2} ms");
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

/// Two screen-filling planes, the far one first in scene order, seen from straight above.
fn stacked_planes() -> ashlight::scene::Scene {
    use glam::{Mat4, Vec3};
    let mut scene = common::plane_scene(
        vec![common::light(ashlight::scene::LightKind::Directional { direction: Vec3::NEG_Y })],
        ashlight::scene::ShadingModel::Phong,
    );
    scene.camera.position = Vec3::new(0.0, 5.0, 0.0);
    scene.camera.up = Vec3::NEG_Z;
    let mut near = scene.objects[0].clone();
    near.name = "near".into();
    near.transform = Mat4::from_translation(Vec3::Y) * Mat4::from_scale(Vec3::new(100.0, 1.0, 100.0));
    scene.objects[0].transform = Mat4::from_scale(Vec3::new(100.0, 1.0, 100.0));
    scene.objects.push(near);
    scene
}

// If this fails, the pipeline-statistics counts or the overdraw factor are wrong on scenes whose
// answer is known. One screen-filling plane covers every pixel once: at least one invocation per
// pixel, and at most what the rasteriser's granularity adds (helper invocations may be counted;
// llvmpipe counts whole 4×4 blocks per triangle). Two stacked planes drawn back to front shade
// every pixel twice; drawn front to back, early depth testing can only lower the count (llvmpipe
// tests depth inside the shader, after counting, so there it stays the same).
#[test]
fn fragment_invocations_match_known_overdraw() {
    use ashlight::render::plan::Skips;
    let two = stacked_planes();
    let mut one = two.clone();
    one.objects.truncate(1);
    let gpu = common::gpu();
    if !gpu.device.info.pipeline_statistics {
        ashlight::testing::skip("no pipeline-statistics queries on this device");
        return;
    }
    let (w, h) = (64u32, 48u32);
    let run = |scene: &ashlight::scene::Scene, skips: Skips| {
        let options =
            ProfileOptions { width: w, height: h, samples: 1, warmup: 1, frames: 4, skips, ..Default::default() };
        profile(&gpu.device, scene, &options).expect("profile")
    };
    let single = run(&one, Skips::ALL);
    let front_to_back = run(&two, Skips::ALL);
    let back_to_front = run(&two, Skips::ALL.without("front-to-back").expect("skip name"));
    gpu.assert_clean();
    let pixels = f64::from(w * h);
    assert_eq!(single.covered_pixels, pixels, "one screen-filling plane covers every pixel");
    let (s, f, b) = (
        single.overdraw().expect("counts"),
        front_to_back.overdraw().expect("counts"),
        back_to_front.overdraw().expect("counts"),
    );
    println!(
        "fragment invocations per covered pixel: one plane {s:.4}, two front to back {f:.4}, back to front {b:.4}"
    );
    assert!((1.0..1.35).contains(&s), "one plane: {s}");
    assert!(b >= 2.0 && b <= 2.0 * s + 1e-9, "back to front: {b} (one plane {s})");
    assert!(f >= 1.0 && f <= b, "front to back {f} is between 1 and back to front {b}");
}
