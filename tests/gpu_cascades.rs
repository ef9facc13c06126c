//! Cascaded shadow maps for directional lights (issue 17) on the horizon bench scene (an 800 m
//! ground under a sun, the camera at eye height, pillars from 2 m to the horizon), against the
//! CPU reference's ray-cast visibility; validation on, any message fails a test.

mod common;

use ashlight::bench::load_bench_scene;
use ashlight::bench::metrics::compare;
use ashlight::bench::visibility::{gpu_visibility, reference_visibility, visibility_errors};
use ashlight::reference::Options;
use ashlight::render::bounds::Aabb;
use ashlight::render::light_views::{Projection, views_for_camera};
use ashlight::render::plan::SceneBounds;
use ashlight::scene::Scene;
use common::*;
use glam::Vec3;

const W: u32 = 240;
const H: u32 = 135;

fn horizon() -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/bench/horizon.toml");
    let mut bench = load_bench_scene(path).unwrap_or_else(|e| panic!("{e}"));
    bench.scene.markers = false;
    bench.scene
}

fn with_cascades(scene: &Scene, n: u32) -> Scene {
    let mut s = scene.clone();
    s.shadows.cascades = Some(n);
    s
}

// If this fails, the sun's shadows are lost again at a distance (the 100 % leak with
// one 2.6 km box) or in the hand-over between cascades: of the pixels the ray cast calls fully
// shadowed, at most 2 % may read as lit, against a control with one box that must leak most.
// The image stays near the reference too (FLIP measured at this size, docs/ACCURACY.md).
#[test]
fn cascades_keep_the_sun_s_shadows_at_every_distance() {
    let gpu = gpu();
    let scene = horizon();
    let reference = reference_visibility(&scene, W, H, 0, 1).expect("reference visibility");
    let cascaded = gpu_visibility(&gpu.device, &scene, W, H, 0).expect("GPU visibility");
    let one_box = gpu_visibility(&gpu.device, &with_cascades(&scene, 1), W, H, 0).expect("GPU visibility");
    gpu.assert_clean();
    let e = visibility_errors(&cascaded, &reference).expect("errors");
    let c = visibility_errors(&one_box, &reference).expect("errors");
    let image = gpu.render(&scene, W, H, 4);
    let options = Options { width: W, height: H, spp: 4, ..Options::default() };
    let expected = ashlight::reference::render(&scene, &options).to_rgba_f32();
    let m = compare(&image.rgba, &expected, W, H, None).expect("metrics");
    gpu.assert_clean();
    eprintln!(
        "cascades: leaking {:.2} % of {} fully shadowed, acne {:.2} %, FLIP {:.4}; one box: leaking {:.2} %",
        100.0 * e.wrongly_lit_share,
        e.shadowed_pixels,
        100.0 * e.wrongly_shadowed_share,
        m.flip_mean,
        100.0 * c.wrongly_lit_share
    );
    assert!(e.shadowed_pixels > 1000, "the reference has only {} shadowed pixels", e.shadowed_pixels);
    assert!(e.wrongly_lit_share <= 0.02, "leaking {:.2} %", 100.0 * e.wrongly_lit_share);
    assert!(e.wrongly_shadowed_share <= 0.02, "acne {:.2} %", 100.0 * e.wrongly_shadowed_share);
    assert!(c.wrongly_lit_share > 0.02, "the control (one box) leaks only {:.2} %", 100.0 * c.wrongly_lit_share);
    assert!(m.flip_mean <= 0.025, "FLIP {:.4}", m.flip_mean);
}

// If this fails, the cascade that holds a point 10 m from the camera has coarse texels (the
// issue asks at most 5 cm at 1024²; one box gives 2.6 m here), or the splits do not cover the
// view in order.
#[test]
fn texels_ten_metres_from_the_camera_are_centimetres() {
    let scene = horizon();
    let bounds = SceneBounds::new(&scene);
    let scene_box = Aabb::union_of(&bounds.objects);
    let texel_at = |scene: &Scene, depth: f32| {
        let views = views_for_camera(scene, 0, 1024, scene_box.sphere(), scene_box, &scene.camera, 16.0 / 9.0, &[]);
        let v = views.iter().find(|v| v.cascade.is_none_or(|c| c.start <= depth && depth < c.end)).expect("a view");
        let Projection::Orthographic { width } = v.projection else { panic!("not orthographic") };
        (width / 1024.0, views)
    };
    let (texel, views) = texel_at(&scene, 10.0);
    assert!(views.len() >= 2, "{} cascades", views.len());
    for w in views.windows(2) {
        let (a, b) = (w[0].cascade.expect("a cascade"), w[1].cascade.expect("a cascade"));
        assert_eq!(a.end, b.start, "slices must meet");
    }
    let (one_box, _) = texel_at(&with_cascades(&scene, 1), 10.0);
    eprintln!("texel at 10 m: {texel:.4} m with cascades, {one_box:.3} m with one box");
    assert!(texel <= 0.05, "texel at 10 m is {texel} m");
    assert!(one_box > 0.2, "the control (one box) has {one_box} m texels: not the scene meant");
}

// If this fails, cascaded shadows shimmer: moving the camera 1 cm sideways resizes a cascade's
// box or moves it by a fraction of a texel (its edges would crawl), or changes the GPU's shadow decision on more
// pixels than twice those the same move changes in the ray cast (edges shifting under the pixel
// grid; the filtered edge is wider than the ray cast's, so more of its pixels cross 0.5).
#[test]
fn a_centimetre_of_camera_motion_moves_no_shadow_edge() {
    let gpu = gpu();
    let scene = horizon();
    let mut moved = scene.clone();
    let step = Vec3::new(0.01, 0.0, 0.0);
    moved.camera.position += step;
    moved.camera.target += step;
    let bounds = SceneBounds::new(&scene);
    let scene_box = Aabb::union_of(&bounds.objects);
    let aspect = W as f32 / H as f32;
    let boxes = |s: &Scene| views_for_camera(s, 0, 1024, scene_box.sphere(), scene_box, &s.camera, aspect, &[]);
    for (a, b) in boxes(&scene).iter().zip(&boxes(&moved)) {
        assert_eq!(a.projection, b.projection, "a cascade's box changed size with a 1 cm camera move");
        let Projection::Orthographic { width } = a.projection else { panic!("not orthographic") };
        // The move in the light's own x and y (the view's translation), in texels.
        let shift = (b.view.w_axis - a.view.w_axis).truncate() / (width / 1024.0);
        let off_grid = (shift.x - shift.x.round()).abs().max((shift.y - shift.y.round()).abs());
        assert!(off_grid < 0.05, "a cascade's box moved by {shift:?} texels: not whole texels");
    }
    let shadowed = |v: &[f32]| v.chunks_exact(4).map(|p| p[2] > 0.5 && p[0] > 0.5).collect::<Vec<bool>>();
    let changed = |a: &[bool], b: &[bool]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    let g0 = shadowed(&gpu_visibility(&gpu.device, &scene, W, H, 0).expect("GPU visibility"));
    let g1 = shadowed(&gpu_visibility(&gpu.device, &moved, W, H, 0).expect("GPU visibility"));
    gpu.assert_clean();
    let r0 = shadowed(&reference_visibility(&scene, W, H, 0, 1).expect("reference"));
    let r1 = shadowed(&reference_visibility(&moved, W, H, 0, 1).expect("reference"));
    let (gpu_changed, ref_changed) = (changed(&g0, &g1), changed(&r0, &r1));
    eprintln!("1 cm sideways: {gpu_changed} pixels change their shadow on the GPU, {ref_changed} in the reference");
    let slack = (W * H) as usize / 1000;
    assert!(
        gpu_changed <= 2 * ref_changed + slack,
        "{gpu_changed} changed pixels against the reference's {ref_changed}"
    );
}

// If this fails, the cascade debug view does not show which cascade a pixel reads: on the
// horizon scene every cascade must appear, the nearest ground (the image's bottom row) in
// cascade 0 (red) and farther ground, higher in the image, in later ones.
#[test]
fn the_debug_view_shows_each_cascade() {
    let gpu = gpu();
    let scene = horizon();
    let cascades = cascade_per_pixel(&gpu, &scene, W, H);
    gpu.assert_clean();
    let mut seen = [0usize; 4];
    for k in cascades.iter().flatten() {
        seen[*k] += 1;
    }
    let row = |y: u32| (0..W).filter_map(|x| cascades[(y * W + x) as usize]).max();
    eprintln!("pixels per cascade: {seen:?}; bottom row's highest {:?}, row 70's {:?}", row(H - 1), row(70));
    assert!(seen.iter().all(|&n| n > 0), "every cascade must show: {seen:?}");
    assert_eq!(row(H - 1), Some(0), "the nearest ground reads cascade 0");
    assert!(row(70) > Some(1), "the far ground reads a far cascade");
}

/// The cascade (0 to 3) each pixel of `scene` reads, from the renderer's cascade debug view (cascade
/// k's colour, lit or in shadow, by its dominant channels); None where none applies.
fn cascade_per_pixel(gpu: &Gpu, scene: &Scene, w: u32, h: u32) -> Vec<Option<usize>> {
    use ashlight::render::headless::Headless;
    let mut headless = Headless::new(&gpu.device, scene, w, h, 1).expect("renderer");
    headless.renderer.debug_cascades = true;
    let image = headless.render(scene, &scene.camera).expect("render");
    let cascade = |p: &[f32]| -> Option<usize> {
        let [r, g, b] = [p[0], p[1], p[2]];
        let hi = |x: f32| x > 0.5 * r.max(g).max(b);
        match (hi(r), hi(g), hi(b)) {
            _ if r.max(g).max(b) < 0.05 => None,
            (true, false, false) => Some(0),
            (false, true, false) => Some(1),
            (false, false, true) => Some(2),
            (true, true, false) => Some(3),
            _ => None,
        }
    };
    image.rgba.chunks_exact(4).map(cascade).collect()
}

/// Per cascade 0 to 3 of `scene`'s sun, over the ground the reference measures: its penumbra
/// pixels (0.02 < 1 − V < 0.98), the GPU's (0.02 < s̃ < 0.98), and the GPU's mean |error| and
/// mean signed error over the reference's penumbra pixels.
fn penumbra_per_cascade(gpu: &Gpu, scene: &Scene, w: u32, h: u32) -> [(usize, usize, f64, f64); 4] {
    let reference = reference_visibility(scene, w, h, 0, 64).expect("reference visibility");
    let image = gpu_visibility(&gpu.device, scene, w, h, 0).expect("GPU visibility");
    let cascades = cascade_per_pixel(gpu, scene, w, h);
    gpu.assert_clean();
    let soft = |v: f32| v > 0.02 && v < 0.98;
    let mut per = [(0usize, 0usize, 0.0f64, 0.0f64); 4];
    for ((g, r), k) in image.chunks_exact(4).zip(reference.chunks_exact(4)).zip(&cascades) {
        let Some(k) = *k else { continue };
        if r[2] <= 0.5 {
            continue;
        }
        if soft(r[0]) {
            let e = f64::from(g[0] - r[0]);
            per[k].0 += 1;
            per[k].2 += e.abs();
            per[k].3 += e;
        }
        if soft(g[0]) {
            per[k].1 += 1;
        }
    }
    for p in &mut per {
        let n = p.0.max(1) as f64;
        (p.2, p.3) = (p.2 / n, p.3 / n);
    }
    per
}

// If this fails, a wide sun's penumbra changes width in metres where its shadow crosses from one
// cascade to the next (a kernel or a blocker search sized in one cascade's texels), or it is
// cut again: by a blocker search that reaches only what a blocker 1 m up can shadow (0.62× the
// reference's penumbra, mean error 0.089 / 0.102 in cascades 1 / 2), or by the hierarchy's wrong
// early-outs (lit specks in the umbra: 0.127 in cascade 1). Along a 120 m wall whose top edge
// casts a penumbra of one width in metres everywhere, the GPU's penumbra covers the same share of
// the reference's in each cascade that has one (within 25 % from cascade to cascade) with a mean
// error of at most 0.05 (the penumbra bound of issue 13), against a control whose kernel is a
// fixed number of texels (PCF 5), which must jump. Measured: 0.97× and 0.96× the reference's
// pixels in cascades 1 and 2, mean error 0.024 and 0.037.
#[test]
fn a_wide_sun_s_penumbra_keeps_its_width_across_cascades() {
    const PW: u32 = 256;
    const PH: u32 = 144;
    let gpu = gpu();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sun-wall.toml");
    let mut bench = load_bench_scene(path).unwrap_or_else(|e| panic!("{e}"));
    bench.scene.markers = false;
    let scene = bench.scene;
    let mut texels = scene.clone();
    texels.shadows.filter = ashlight::scene::ShadowFilter::Pcf { size: 5 };
    // Cascades with a penumbra wide enough on screen to measure.
    let measured = |per: &[(usize, usize, f64, f64); 4]| -> Vec<(usize, f64)> {
        (0..4).filter(|&k| per[k].0 >= 100).map(|k| (k, per[k].1 as f64 / per[k].0 as f64)).collect()
    };
    let pcss = penumbra_per_cascade(&gpu, &scene, PW, PH);
    let pcf = penumbra_per_cascade(&gpu, &texels, PW, PH);
    for (name, per) in [("pcss", &pcss), ("pcf5 (control)", &pcf)] {
        for (k, (n_ref, n_gpu, abs, signed)) in per.iter().enumerate() {
            eprintln!(
                "{name}, cascade {k}: reference {n_ref} penumbra pixels, GPU {n_gpu} ({:.2}×), error {abs:.4} (signed {signed:+.4})",
                *n_gpu as f64 / (*n_ref).max(1) as f64
            );
        }
    }
    let jumps = |m: &[(usize, f64)]| m.windows(2).map(|w| w[1].1 / w[0].1).collect::<Vec<f64>>();
    let (m, c) = (measured(&pcss), measured(&pcf));
    assert!(m.len() >= 2, "only cascades {m:?} show a penumbra: not the scene meant");
    for j in jumps(&m) {
        assert!((0.8..=1.25).contains(&j), "the penumbra's share changes by {j:.2}× at a cascade boundary: {m:?}");
    }
    for &(k, _) in &m {
        assert!(pcss[k].2 <= 0.05, "cascade {k}: mean penumbra error {:.4}", pcss[k].2);
    }
    assert!(
        jumps(&c).iter().any(|j| !(0.8..=1.25).contains(j)),
        "the control (a kernel in texels) does not jump either ({c:?}): the test cannot see a jump"
    );
}

// If this fails, a shadow layer re-rendered after its view moved keeps texels of what it drew
// before, or loses some of what it draws now, or its min/max chain is left stale where the old
// casters were: each render clears only the rectangle the layer's last render drew and rebuilds
// the chain over what changed (src/render/shadow/dirty.rs). The oracle is the same renderer with
// the `layer-clears` skip off (every render clears and rebuilds the whole layer), walked along
// the same cameras: as the camera walks 150 m the sun's cascades refit and re-render, and at
// every step both must hold the same layers and chains and give the same image, bit for bit. A
// control shows the walk re-rendered layers with their casters elsewhere.
#[test]
fn a_refitted_cascade_keeps_nothing_of_its_last_render() {
    use ashlight::render::headless::Headless;
    use ashlight::render::plan::Skips;
    let gpu = gpu();
    let scene = horizon();
    let (w, h) = (96, 54);
    let new = |skips: Skips| {
        let mut r = Headless::new(&gpu.device, &scene, w, h, 1).expect("renderer");
        r.renderer.set_skips(skips).expect("skips");
        r
    };
    let mut partial = new(Skips::ALL);
    let mut whole = new(Skips::ALL.without("layer-clears").expect("a skip"));
    let state = |r: &mut Headless| -> (Vec<Vec<f32>>, Vec<Vec<[f32; 2]>>) {
        r.finish().expect("finish");
        let n = r.renderer.shadow_plan().expect("shadows").layers.len() as u32;
        let layers = (0..n).map(|l| r.renderer.read_shadow_layer(l).expect("readback").expect("a layer").1).collect();
        let chains = (0..n)
            .flat_map(|l| (0..4).map(move |k| (l, k)))
            .map(|(l, k)| r.renderer.read_shadow_hierarchy(l, k).expect("readback").expect("a chain").1)
            .collect();
        (layers, chains)
    };
    let mut previous: Option<Vec<Vec<f32>>> = None;
    let mut moved = 0;
    for step in 0..4 {
        let mut camera = scene.camera;
        let offset = Vec3::new(12.0, 0.0, -30.0) * step as f32 + Vec3::new(0.0, 0.0, (step % 2) as f32 * 7.0);
        camera.position += offset;
        camera.target += offset;
        let a = partial.render(&scene, &camera).expect("render");
        let b = whole.render(&scene, &camera).expect("render");
        let (layers_a, chains_a) = state(&mut partial);
        let (layers_b, chains_b) = state(&mut whole);
        for (k, (x, y)) in layers_a.iter().zip(&layers_b).enumerate() {
            let differ = x.iter().zip(y).filter(|(p, q)| p != q).count();
            assert_eq!(differ, 0, "step {step}, layer {k}: {differ} texels differ from whole-layer clears");
        }
        assert!(chains_a == chains_b, "step {step}: the min/max chains differ from whole-layer rebuilds");
        assert!(a.rgba == b.rgba, "step {step}: the image differs from whole-layer clears");
        if let Some(p) = &previous {
            moved += p.iter().zip(&layers_a).filter(|(x, y)| x != y).count();
        }
        previous = Some(layers_a);
    }
    drop(partial);
    drop(whole);
    gpu.assert_clean();
    assert!(moved > 0, "the walk re-rendered no layer with other contents: the test shows nothing");
}
