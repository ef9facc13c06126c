//! Penumbrae as wide as the light asks (issue 13, item 1): PCSS without the 6-texel clamp, a point
//! light's taps read in whichever cube face they land in, against the CPU reference's area-light
//! visibility (64 shadow rays per point); validation on, any message fails a test.

mod common;

use ashlight::bench::load_bench_scene;
use ashlight::bench::visibility::{gpu_visibility, reference_visibility, visibility_errors};
use ashlight::scene::Scene;
use common::*;

const W: u32 = 256;
const H: u32 = 144;

fn bench(name: &str) -> Scene {
    let path = format!("{}/assets/scenes/bench/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let mut bench = load_bench_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    bench.scene.markers = false;
    bench.scene
}

/// Light `light`'s mean penumbra error |s̃ − (1 − V)| and the GPU's and the reference's penumbra
/// pixel counts (0.02 < value < 0.98).
fn penumbra(gpu: &Gpu, scene: &Scene, light: usize) -> (f64, usize, usize) {
    let reference = reference_visibility(scene, W, H, light, 64).expect("reference visibility");
    let image = gpu_visibility(&gpu.device, scene, W, H, light).expect("GPU visibility");
    gpu.assert_clean();
    assert!(image.iter().all(|v| v.is_finite()), "non-finite visibility");
    let e = visibility_errors(&image, &reference).expect("errors");
    let soft = |rgba: &[f32]| rgba.chunks_exact(4).filter(|p| p[2] > 0.5 && p[0] > 0.02 && p[0] < 0.98).count();
    (e.penumbra_mean_error, soft(&image), soft(&reference))
}

// If this fails, a wide light's penumbra is cut again (PCSS clamped: the issue measured a mean
// error of 0.18 and 0.12 on this scene with the 6-texel clamp) or a point light's kernel breaks
// at a cube face's edge (its taps leaving the face): both lights within the 0.05.
#[test]
fn the_soft_shadow_scene_s_penumbrae_match_the_reference() {
    let gpu = gpu();
    let scene = bench("soft-shadow");
    for light in 0..2 {
        let (error, soft, expected) = penumbra(&gpu, &scene, light);
        eprintln!(
            "soft-shadow light {light}: penumbra error {error:.4}, {soft} penumbra pixels (reference {expected})"
        );
        assert!(error <= 0.05, "light {light}: penumbra error {error:.4}");
    }
}

// If this fails, the softbox's penumbra (a light of radius 1 four metres above a floating cube,
// about a metre wide) is narrower than the reference's, as it was when the kernel stopped at 6
// texels (then it had 136 penumbra pixels here, 7 % of the reference's 2,007): the GPU's penumbra
// must cover at least 90 % of the reference's pixels (measured 98 %). Or the cube's sides, turned
// away from the light's centre but facing a fifth of the metre-wide light, read fully shadowed
// again (the reference's rays reach the light's points above their horizon): the mean error was
// 0.061 so, 0.0235 with the horizon (pcss_taps); the issue asks ≤ 0.05.
#[test]
fn a_softbox_casts_a_penumbra_as_wide_as_the_reference_s() {
    let gpu = gpu();
    let (error, soft, expected) = penumbra(&gpu, &bench("softbox"), 0);
    eprintln!("softbox: penumbra error {error:.4}, {soft} penumbra pixels (reference {expected})");
    assert!(soft as f64 >= 0.9 * expected as f64, "{soft} penumbra pixels, the reference has {expected}");
    assert!(error <= 0.05, "penumbra error {error:.4}");
}

// If this fails, an extreme PCSS light breaks the filter: a light whose radius exceeds its distance
// to the caster (the penumbra covers the whole view), a light lying on the floor it lights (a
// receiver at the light's position) and layers of 16 texels must still give
// finite shadow fractions in [0, 1] with no validation message, and the huge light must still
// shade the ground under the cube more than the ground far from it.
#[test]
fn extreme_lights_and_layers_stay_finite() {
    let gpu = gpu();
    let mut huge = bench("softbox");
    huge.lights[0].shadow.radius = 6.0;
    let mut tiny = bench("softbox");
    tiny.shadows.resolution = 16;
    // The light on the floor: receivers at (and around) the light's own position.
    let mut on_floor = bench("softbox");
    if let ashlight::scene::LightKind::Point { position } = &mut on_floor.lights[0].kind {
        position.y = 0.0;
    }
    for (name, scene) in [("radius 6", &huge), ("16² layers", &tiny), ("light on the floor", &on_floor)] {
        let image = gpu_visibility(&gpu.device, scene, W, H, 0).expect("GPU visibility");
        gpu.assert_clean();
        assert!(
            image.chunks_exact(4).all(|p| p[0].is_finite() && (0.0..=1.0).contains(&p[0])),
            "{name}: s outside [0, 1]"
        );
        let at = |x: u32, y: u32| image[((y * W + x) * 4) as usize];
        eprintln!("{name}: s under the cube {:.3}, at the corner {:.3}", at(W / 2, H * 3 / 4), at(8, H - 8));
        if name == "radius 6" {
            assert!(at(W / 2, H * 3 / 4) > at(8, H - 8), "{name}: no shadow under the cube");
        }
    }
}
