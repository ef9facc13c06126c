//! Cut-out materials (alpha testing, issue 14) on the GPU against the CPU reference: a leaf
//! mask with three holes (assets/textures/leaf.png) on a quad. The shadow it casts has the mask's
//! shape (holes included) in the depth passes, the camera sees through its holes, and with MSAA
//! its edges are anti-aliased by testing the mask at each sample. Validation on: any message fails a test.

mod common;

use std::path::Path;

use ashlight::bench::metrics::compare;
use ashlight::bench::visibility::{gpu_visibility, reference_visibility, visibility_errors};
use ashlight::reference::Options;
use ashlight::scene::description::{DiskFiles, load_scene_str};
use ashlight::scene::{Scene, ShadowFilter};
use common::*;
use glam::DVec3;

const W: u32 = 160;
const H: u32 = 120;

/// A floor, the leaf quad 1.2 above it facing up (the mask's holes well inside it), and a point
/// light above with hard shadows; the camera looks down at both.
fn leaf_scene() -> Scene {
    let text = r#"
[scene]
markers = false
[scene.shadows]
filter = "hard"
[camera]
position = [0.0, 5.0, 3.0]
target = [0.0, 0.4, 0.0]
fov_y_deg = 45.0
[[lights]]
type = "point"
position = [0.3, 4.5, 0.4]
attenuation = [1.0, 0.0, 0.0]
ambient_strength = 0.1
[[materials]]
name = "floor"
diffuse = [0.8, 0.8, 0.8]
specular = [0.0, 0.0, 0.0]
[[materials]]
name = "leaf"
diffuse = [0.2, 0.7, 0.1]
specular = [0.0, 0.0, 0.0]
cutout = "../textures/leaf.png"
[[objects]]
name = "floor"
primitive = "plane"
scale = [8.0, 1.0, 8.0]
material = "floor"
[[objects]]
name = "leaf"
primitive = "plane"
position = [0.0, 1.2, 0.0]
scale = [2.4, 1.0, 2.4]
material = "leaf"
"#;
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/cutout-test.toml");
    load_scene_str(text, &source, &DiskFiles).unwrap_or_else(|e| panic!("{e}"))
}

/// The same scene with the leaf's mask removed: a solid quad.
fn without_mask(scene: &Scene) -> Scene {
    let mut solid = scene.clone();
    solid.materials.iter_mut().for_each(|m| m.cutout = None);
    solid
}

fn shadowed_pixels(visibility: &[f32]) -> usize {
    visibility.chunks_exact(4).filter(|p| p[2] > 0.5 && p[0] > 0.5).count()
}

/// Measured pixels where the GPU's shadow decision (s̃ > 0.5) differs from the reference's and
/// no reference pixel next to it (3×3) makes the GPU's decision: wrong away from the shadow's
/// edges, where the pixel grid and the shadow map's texels cannot explain it.
fn wrong_off_the_edge(gpu: &[f32], reference: &[f32]) -> Vec<(u32, u32)> {
    let shadowed = |v: &[f32], x: i64, y: i64| -> Option<bool> {
        if !(0..i64::from(W)).contains(&x) || !(0..i64::from(H)).contains(&y) {
            return None;
        }
        let p = &v[4 * (y as usize * W as usize + x as usize)..][..4];
        Some(p[0] > 0.5)
    };
    let mut wrong = Vec::new();
    for (x, y) in (0..i64::from(H)).flat_map(|y| (0..i64::from(W)).map(move |x| (x, y))) {
        let i = 4 * (y as usize * W as usize + x as usize);
        if reference[i + 2] < 0.5 {
            continue;
        }
        let g = shadowed(gpu, x, y);
        if g == shadowed(reference, x, y) {
            continue;
        }
        let near = (-1..=1).any(|dy| (-1..=1).any(|dx| shadowed(reference, x + dx, y + dy) == g));
        if !near {
            wrong.push((x as u32, y as u32));
        }
    }
    wrong
}

// If this fails, a cut-out casts the wrong shadow: the depth pass ignores the mask (a square
// shadow without holes), reads it elsewhere than the reference does (the shadow's holes move),
// or the camera's view of the mask and the shadow's disagree. The reference's shadow is the
// ray cast through the mask; a control without the mask on the GPU must fail the same bound.
#[test]
fn a_cut_out_quad_casts_the_shadow_of_its_mask() {
    let gpu = gpu();
    let scene = leaf_scene();
    let reference = reference_visibility(&scene, W, H, 0, 1).expect("reference visibility");
    let masked = gpu_visibility(&gpu.device, &scene, W, H, 0).expect("GPU visibility");
    gpu.assert_clean();
    let e = visibility_errors(&masked, &reference).expect("errors");
    let solid_reference = reference_visibility(&without_mask(&scene), W, H, 0, 1).expect("reference");
    let holes = shadowed_pixels(&solid_reference) - shadowed_pixels(&reference);
    let control = gpu_visibility(&gpu.device, &without_mask(&scene), W, H, 0).expect("GPU visibility");
    let c = visibility_errors(&control, &reference).expect("errors");
    eprintln!(
        "mask: {} wrongly shadowed, {} wrongly lit of {} shadowed; holes and outside the leaf: {holes} pixels; \
         control without the mask: {} wrongly shadowed",
        e.wrongly_shadowed, e.wrongly_lit, e.shadowed_pixels, c.wrongly_shadowed
    );
    let wrong = e.wrongly_shadowed + e.wrongly_lit;
    let off_edge = wrong_off_the_edge(&masked, &reference);
    let control_off_edge = wrong_off_the_edge(&control, &reference).len();
    eprintln!("wrong away from the shadow's edges: {off_edge:?}; control: {control_off_edge}");
    if !off_edge.is_empty() || images_wanted() {
        let picture = |v: &[f32]| v.chunks_exact(4).map(|p| DVec3::splat(f64::from(p[0]))).collect::<Vec<_>>();
        write_failure_images("cutout-shadow", W, H, &picture(&masked), &picture(&reference));
    }
    // The holes and the lens's outline are hundreds of pixels of the reference's shadow.
    assert!(holes > 300, "the reference's shadow has no holes ({holes} pixels): not the scene meant");
    // Along the outline the pixel grid and the texels may disagree by a pixel; nowhere else, and
    // not on more than 3 % of the shadow.
    assert!(off_edge.is_empty(), "wrong away from the edges at {off_edge:?}");
    assert!(wrong * 100 <= 3 * e.shadowed_pixels, "{wrong} pixels wrong of {} shadowed", e.shadowed_pixels);
    assert!(control_off_edge > 100, "the control cannot fail: {control_off_edge} pixels off the edges");
    assert!(c.wrongly_shadowed > 10 * wrong, "the control cannot fail: {} wrongly shadowed", c.wrongly_shadowed);
}

fn images_wanted() -> bool {
    std::env::var_os("ASHLIGHT_TEST_IMAGES").is_some()
}

/// Pixels of `rgba` whose green lies strictly between the leaf's `lo` and the floor's `hi` (by
/// more than 2/255 from each): partly covered ones, along the mask's edges.
fn partial_pixels(rgba: &[f32], lo: f32, hi: f32) -> usize {
    let step = 2.0 / 255.0;
    rgba.chunks_exact(4).filter(|p| p[1] > lo + step && p[1] < hi - step).count()
}

// If this fails, multisampled cut-out edges are not anti-aliased (the per-sample coverage off,
// or tested at the wrong positions), or the covered area moved: at 4× the leaf's edge pixels take
// partial coverage where 1× has none, the image is closer to the 16-sample reference of the same
// scene, and against a 4-sample reference (the same standard sample positions) the edge pixels
// take the same coverage.
#[test]
fn multisampled_cut_out_edges_take_each_samples_coverage() {
    let gpu = gpu();
    let mut scene = leaf_scene();
    // Unshadowed and lit only by ambient: every leaf pixel is one colour, the floor another.
    scene.lights.iter_mut().for_each(|l| {
        l.cast_shadows = false;
        l.ambient = glam::Vec3::ONE;
        (l.k_ambient, l.k_diffuse, l.k_specular) = (1.0, 0.0, 0.0);
    });
    scene.shadows.filter = ShadowFilter::Hard;
    let floor = 0.8f32;
    let leaf = 0.7f32;
    let one = gpu.render(&scene, W, H, 1);
    let four = gpu.render(&scene, W, H, 4);
    gpu.assert_clean();
    let (p1, p4) = (partial_pixels(&one.rgba, leaf, floor), partial_pixels(&four.rgba, leaf, floor));
    let options = Options { width: W, height: H, spp: 16, shadows: false, ..Options::default() };
    let reference = ashlight::reference::render(&scene, &options).to_rgba_f32();
    let m4 = compare(&four.rgba, &reference, W, H, None).expect("metrics");
    let m1 = compare(&one.rgba, &reference, W, H, None).expect("metrics");
    eprintln!(
        "partly covered pixels: {p1} at 1×, {p4} at 4×; RMSE against 16 spp: {:.5} at 1×, {:.5} at 4×",
        m1.rmse, m4.rmse
    );
    if images_wanted() {
        let rgb = |v: &[f32]| {
            v.chunks_exact(4).map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))).collect::<Vec<_>>()
        };
        write_failure_images("cutout-coverage", W, H, &rgb(&four.rgba), &rgb(&reference));
    }
    assert_eq!(p1, 0, "one sample: every pixel is the leaf or the floor");
    assert!(p4 > 50, "4×: only {p4} partly covered pixels along the outline and the holes");
    assert!(m4.rmse < 0.6 * m1.rmse, "4× ({:.5}) is not closer to the reference than 1× ({:.5})", m4.rmse, m1.rmse);
    // The same four sample positions: a pixel off by half a sample's share of the contrast or
    // more took another coverage than the reference's.
    let options = Options { spp: 4, ..options };
    let four_ref = ashlight::reference::render(&scene, &options).to_rgba_f32();
    // Only pixels between the leaf and the floor: the floor's far edge lies on a sample row, where
    // the rasteriser's tie rule and the ray cast may differ by a sample (a geometric edge, no cut-out).
    let half_sample = (floor - leaf) / 8.0;
    let on_leaf_or_floor = |v: f32| v > leaf - half_sample && v < floor + half_sample;
    let off = four
        .rgba
        .chunks_exact(4)
        .zip(four_ref.chunks_exact(4))
        .filter(|(a, b)| on_leaf_or_floor(a[1]) || on_leaf_or_floor(b[1]))
        .filter(|(a, b)| (a[1] - b[1]).abs() > half_sample)
        .count();
    eprintln!("against the 4-sample reference: {off} of {p4} partly covered pixels take another coverage");
    assert!(
        off * 50 <= p4,
        "{off} pixels take another coverage than the reference's four samples ({p4} partly covered)"
    );
}

// If this fails, the cut-out variants cost a scene that has no cut-out (S21), or a scene that has
// one does not say so in its plan.
#[test]
fn only_a_scene_with_a_cut_out_plans_the_cut_out_pipelines() {
    use ashlight::render::plan::{FramePlan, SceneBounds};
    let plan = |scene: &Scene| {
        let bounds = SceneBounds::new(scene);
        FramePlan::build(scene, &scene.camera, 4.0 / 3.0, &bounds, ashlight::render::plan::Skips::ALL)
    };
    let scene = leaf_scene();
    assert_eq!(plan(&scene).cutouts, [1]);
    assert!(plan(&without_mask(&scene)).cutouts.is_empty());
    let default = ashlight::scene::description::default_scene().expect("the default scene");
    assert!(plan(&default).to_string().contains("cut-out pipelines:   not used"));
}
