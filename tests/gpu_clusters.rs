//! Clustered light lists on the GPU (`render/clusters.rs`): the image with them is the image
//! without them (a fragment's list holds every light that reaches it), the heat map counts what
//! the lists hold, and a list over its budget is cut without a bad read.

mod common;

use std::path::Path;

use ashlight::render::headless::{Headless, RenderedImage};
use ashlight::render::plan::Skips;
use ashlight::scene::description::load_scene_file;
use ashlight::scene::{LightKind, Scene};
use glam::Vec3;

/// Half an 8-bit step (linear): the documented error of culling one light by its range.
const HALF_STEP: f32 = 0.5 / 255.0;

fn clusters_off() -> Skips {
    Skips::ALL.without("clusters").expect("a skip")
}

fn render(gpu: &common::Gpu, scene: &Scene, skips: Skips, heat_map: bool, size: [u32; 2]) -> (RenderedImage, Headless) {
    // The heat map one sample per pixel, so no edge pixel averages a count with the background.
    let samples = if heat_map { 1 } else { 4 };
    let mut h = Headless::new(&gpu.device, scene, size[0], size[1], samples).expect("renderer");
    h.renderer.set_skips(skips).expect("skips");
    h.renderer.debug_clusters = heat_map;
    let image = h.render(scene, &scene.camera).expect("render");
    gpu.assert_clean();
    assert_eq!(image.non_finite_count(), 0);
    (image, h)
}

fn scene_file(path: &str) -> Scene {
    load_scene_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).expect("scene loads")
}

fn shipped_scenes() -> Vec<(String, Scene)> {
    common::scenes_in(
        &["assets/scenes", "assets/scenes/bench", "assets/scenes/bench/lights"],
        &["lights-1024.toml", "lights-256.toml"],
    )
}

fn max_difference(a: &RenderedImage, b: &RenderedImage) -> f32 {
    a.rgba.iter().zip(&b.rgba).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

// If this fails, a cluster misses a light that reaches some of its fragments (a hole or a cut
// edge in a pool of light), or a cluster's ambient is not that of the lights it leaves out:
// every shipped scene (and the 16- and 64-light bench scenes) must render with clusters as
// without, within half an 8-bit step in all (the sums' order differs, and the target is half
// float; nothing is culled that the per-fragment range test would shade).
#[test]
fn clusters_change_no_shipped_scene() {
    let gpu = common::gpu();
    for (name, scene) in shipped_scenes() {
        let (on, h) = render(&gpu, &scene, Skips::ALL, false, [256, 144]);
        let summary = h.renderer.last_clusters.expect("a frame was recorded");
        drop(h);
        let (off, _) = render(&gpu, &scene, clusters_off(), false, [256, 144]);
        let diff = max_difference(&on, &off);
        println!(
            "{name}: max |clusters on − off| = {diff:.6}; {} clusters, lights per cluster {} to {} (mean {:.2})",
            summary.clusters, summary.min, summary.max, summary.mean
        );
        assert!(summary.clusters > 1, "{name}: the clusters are on");
        assert!(diff <= HALF_STEP, "{name}: {diff}");
    }
}

/// Covered pixels (the heat map's colour is not black) and the mean and largest count in alpha.
fn heat(image: &RenderedImage) -> (usize, f64, f32) {
    let mut covered = 0;
    let (mut sum, mut max) = (0.0f64, 0.0f32);
    for px in image.rgba.chunks_exact(4) {
        if px[..3].iter().any(|&c| c > 0.0) {
            covered += 1;
            sum += f64::from(px[3]);
            max = max.max(px[3]);
        }
    }
    (covered, sum / covered.max(1) as f64, max)
}

// If this fails, the heat map does not show what each pixel visits: with the clusters off every
// covered pixel visits all 64 lights (alpha exactly 64); with them on, far fewer, and never more
// than the fullest cluster the CPU built.
#[test]
fn heat_map_counts_the_lights_each_pixel_visits() {
    let gpu = common::gpu();
    let scene = scene_file("assets/scenes/bench/lights/lights-64.toml");
    let (off, _) = render(&gpu, &scene, clusters_off(), true, [256, 144]);
    let (covered, mean, max) = heat(&off);
    assert!(covered > 256 * 144 / 3, "{covered} covered pixels");
    assert!(mean > 63.99 && max == 64.0, "clusters off: mean {mean}, max {max}");
    let (on, h) = render(&gpu, &scene, Skips::ALL, true, [256, 144]);
    let summary = h.renderer.last_clusters.expect("a frame");
    let (covered_on, mean, max) = heat(&on);
    println!("lights-64: {mean:.2} lights per pixel (max {max}), clusters {summary:?}");
    assert_eq!(covered_on, covered);
    assert!(mean < 8.0, "{mean} lights visited per pixel with clusters");
    assert!(max <= summary.max as f32 + 1e-3, "{max} > the fullest cluster's {}", summary.max);
}

// If this fails, a cluster reached by more lights than its budget reads past its list or
// renders garbage: 300 lights whose ranges cover the whole view (so every list overflows)
// render finite, without validation messages, with the overflow counted; the lights kept are
// the nearest, so the image is close to the one with every light (the dropped are dim).
#[test]
fn lists_over_budget_are_cut_cleanly() {
    let gpu = common::gpu();
    let mut scene = scene_file("assets/scenes/bench/lights/lights-16.toml");
    let template = scene.lights[8].clone();
    scene.lights.clear();
    for k in 0..300 {
        let mut l = template.clone();
        let a = k as f32 * 0.7;
        l.kind = LightKind::Point { position: Vec3::new(18.0 * a.cos() * (k as f32 / 300.0), 2.0, 18.0 * a.sin()) };
        l.range = Some(200.0);
        l.cast_shadows = false;
        scene.lights.push(l);
    }
    let (on, h) = render(&gpu, &scene, Skips::ALL, false, [128, 72]);
    let summary = h.renderer.last_clusters.expect("a frame");
    assert!(summary.dropped > 0 && summary.max as usize == ashlight::render::clusters::MAX_LIGHTS_PER_CLUSTER);
    drop(h);
    let (off, _) = render(&gpu, &scene, clusters_off(), false, [128, 72]);
    let mean_abs =
        on.rgba.iter().zip(&off.rgba).map(|(a, b)| f64::from((a - b).abs())).sum::<f64>() / on.rgba.len() as f64;
    println!("300 lights in every cluster: {summary:?}, mean |on − off| {mean_abs:.5}");
    assert!(mean_abs < 0.05, "{mean_abs}");
}

// If this fails, the grid breaks at the extremes of the view size: a 1×1 view and an
// 8192-wide strip (tiles capped at 64 per axis, so a tile is 128 px wide) must render as the
// clusters-off loop does, on the 64-light scene.
#[test]
fn tiny_and_very_wide_views() {
    let gpu = common::gpu();
    let scene = scene_file("assets/scenes/bench/lights/lights-64.toml");
    for size in [[1, 1], [8192, 8], [7, 3]] {
        let (on, h) = render(&gpu, &scene, Skips::ALL, false, size);
        let summary = h.renderer.last_clusters.expect("a frame");
        drop(h);
        let (off, _) = render(&gpu, &scene, clusters_off(), false, size);
        let diff = max_difference(&on, &off);
        println!("{size:?}: {} clusters, max |on − off| {diff:.6}", summary.clusters);
        assert!(diff <= HALF_STEP, "{size:?}: {diff}");
    }
}
