//! Shadow visibility images (S18) for one light, from both renderers, and the shadow-specific
//! error between them: `ashlight render --visibility`, `ashlight reference --visibility` and
//! `ashlight compare --shadow`, also used by tests/gpu_reference.rs.
//!
//! Both images use the same channels, so they can be viewed side by side:
//!
//! - GPU: red = s̃ (share of the light blocked by opaque casters), green = s̃_t (share of the
//!   unblocked light that crossed a transparent caster), blue = 1 inside the light's shadow
//!   frustum; black where the light is not shadow-tested (outside a spot's cone, background).
//!   It is the renderer's debug output (`Renderer::debug_shadow_fractions`), rendered at one
//!   sample per pixel (the pixel centre, where the reference looks) without light markers.
//! - Reference: red = s̃ from exact ray casts (sphere-sampled for lights with a `radius`, as the
//!   reference shades), green = 1 where light arrives tinted by a transparent caster, blue = 1
//!   where the pixel centre sees an opaque surface with nothing transparent in front: the pixels
//!   where both images describe the same surface, and the only ones `compare --shadow` measures.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, bail};
use serde::Serialize;

use super::metrics::{ShadowErrors, shadow_errors};
use crate::output::read_image_linear;
use crate::reference::{Options, Reference, primary_ray};
use crate::render::headless::Headless;
use crate::scene::Scene;
use crate::vk::Device;

/// Check that `light` names a light of `scene` that casts shadows; the message says what exists.
pub fn check_light(scene: &Scene, light: usize) -> anyhow::Result<()> {
    let count = scene.lights.len();
    let Some(l) = scene.lights.get(light) else {
        bail!(
            "--visibility {light}: {} has {count} light(s), numbered 0..={} in file order",
            scene.source,
            count.saturating_sub(1)
        );
    };
    if !l.cast_shadows {
        bail!("--visibility {light}: light {light} (`{}`) has cast_shadows = false, so it has no shadow", l.name);
    }
    Ok(())
}

/// The GPU's visibility image of `light` (RGBA linear, channels as in the module header).
pub fn gpu_visibility(
    device: &Arc<Device>,
    scene: &Scene,
    width: u32,
    height: u32,
    light: usize,
) -> anyhow::Result<Vec<f32>> {
    check_light(scene, light)?;
    // Markers are drawn in their own colour even in the debug output.
    let mut scene = scene.clone();
    scene.markers = false;
    let mut headless = Headless::new(device, &scene, width, height, 1)?;
    headless.renderer.debug_shadow_fractions = Some(u32::try_from(light).context("light index too large")?);
    let image = headless.render(&scene, &scene.camera)?;
    Ok(image.rgba)
}

/// The reference's visibility image of `light` at the pixel centres (RGBA linear, channels as
/// in the module header), with `light_samples` shadow rays per area light.
pub fn reference_visibility(
    scene: &Scene,
    width: u32,
    height: u32,
    light: usize,
    light_samples: u32,
) -> anyhow::Result<Vec<f32>> {
    check_light(scene, light)?;
    // `shadow_image` takes light radii from the options only; use the scene's, as `shade` does.
    let light_radius =
        scene.lights.iter().map(|l| (l.shadow.radius > 0.0).then_some(f64::from(l.shadow.radius))).collect();
    let options = Options { width, height, spp: 1, light_samples, light_radius, ..Options::default() };
    let reference = Reference::new(scene, options);
    let shadow = reference.shadow_image(light);
    let transparent_in_front = |x: u32, y: u32| {
        let ray = primary_ray(&scene.camera, width, height, x, y, 0.5, 0.5);
        reference.tracer.intersect_filtered(&ray, f64::INFINITY, |h| reference.is_solid(h)).is_some_and(|h| {
            let material = scene.objects.get(h.object as usize).and_then(|o| scene.materials.get(o.material));
            material.is_some_and(|m| m.is_transparent())
        })
    };
    let mut rgba = Vec::with_capacity(shadow.len() * 4);
    for (i, v) in shadow.iter().enumerate() {
        let (x, y) = ((i % width as usize) as u32, (i / width as usize) as u32);
        match v {
            Some((blocked, tinted)) => {
                let measured = !transparent_in_front(x, y);
                rgba.extend([*blocked as f32, f32::from(u8::from(*tinted)), f32::from(u8::from(measured)), 1.0]);
            }
            None => rgba.extend([0.0, 0.0, 0.0, 1.0]),
        }
    }
    Ok(rgba)
}

/// Shadow errors of a GPU visibility image against a reference one (both RGBA linear, channels
/// as in the module header), over the pixels the reference marks as measured (blue > 0.5).
pub fn visibility_errors(gpu: &[f32], reference: &[f32]) -> anyhow::Result<ShadowErrors> {
    if gpu.len() != reference.len() {
        bail!("the visibility images differ in size ({} and {} values)", gpu.len(), reference.len());
    }
    let s: Vec<f32> = gpu.chunks_exact(4).map(|p| p[0]).collect();
    let v: Vec<f32> = reference.chunks_exact(4).map(|p| 1.0 - p[0]).collect();
    let mask: Vec<bool> = reference.chunks_exact(4).map(|p| p[2] > 0.5).collect();
    if !mask.contains(&true) {
        bail!("the reference visibility image marks no pixel as measured (blue channel): is it one?");
    }
    Ok(shadow_errors(&s, &v, Some(&mask))?)
}

/// The `compare --shadow --json` report.
#[derive(Serialize)]
struct ShadowReport {
    gpu: String,
    reference: String,
    width: u32,
    height: u32,
    #[serde(flatten)]
    errors: ShadowErrors,
}

/// `ashlight compare --shadow GPU REF`: read a GPU visibility image and a reference one (PNG or
/// EXR, from `render --visibility` and `reference --visibility`) and return the shadow errors as
/// a table, or JSON when `json` is set. Every error names the file it is about.
pub fn run_shadow_compare(gpu: &Path, reference: &Path, json: bool) -> anyhow::Result<String> {
    let (width, height, a) = read_image_linear(gpu)?;
    let (width_b, height_b, b) = read_image_linear(reference)?;
    if (width, height) != (width_b, height_b) {
        bail!("{} is {width}×{height} but {} is {width_b}×{height_b}", gpu.display(), reference.display());
    }
    let errors = visibility_errors(&a, &b).with_context(|| format!("{}", reference.display()))?;
    let report = ShadowReport {
        gpu: gpu.display().to_string(),
        reference: reference.display().to_string(),
        width,
        height,
        errors,
    };
    if json {
        let mut text = serde_json::to_string_pretty(&report).context("cannot encode the report as JSON")?;
        text.push('\n');
        return Ok(text);
    }
    let e = &report.errors;
    let share = |n: usize, of: usize| if of == 0 { 0.0 } else { 100.0 * n as f64 / of as f64 };
    let mut out = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(out, "gpu:       {}", report.gpu);
    let _ = writeln!(out, "reference: {}", report.reference);
    let _ = writeln!(out, "{width}×{height}, {} measured pixels (reference blue > 0.5)", e.pixels);
    let _ = writeln!(
        out,
        "wrongly in shadow (acne):   {:>7} pixels  {:>8.4}% of measured, {:.4}% of the {} fully lit",
        e.wrongly_shadowed,
        100.0 * e.wrongly_shadowed_share,
        share(e.wrongly_shadowed, e.lit_pixels),
        e.lit_pixels
    );
    let _ = writeln!(
        out,
        "wrongly lit (leaking):      {:>7} pixels  {:>8.4}% of measured, {:.4}% of the {} fully shadowed",
        e.wrongly_lit,
        100.0 * e.wrongly_lit_share,
        share(e.wrongly_lit, e.shadowed_pixels),
        e.shadowed_pixels
    );
    let _ = writeln!(
        out,
        "penumbra mean |s - (1 - V)|: {:.5} over {} penumbra pixels",
        e.penumbra_mean_error, e.penumbra_pixels
    );
    if e.non_finite_pixels > 0 {
        let _ = writeln!(out, "warning: {} pixels hold NaN or infinite values and were left out", e.non_finite_pixels);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::write_image;

    fn pixels(values: &[[f32; 3]]) -> Vec<f32> {
        values.iter().flat_map(|p| [p[0], p[1], p[2], 1.0]).collect()
    }

    // Each class counted once, the unmeasured pixel (reference blue 0) left out: a swapped
    // channel, an unconverted V = 1 − s or an ignored mask gives other counts.
    #[test]
    fn errors_follow_the_reference_mask() {
        let gpu = pixels(&[[0.9, 0.0, 1.0], [0.1, 0.0, 1.0], [0.3, 0.0, 1.0], [0.9, 0.0, 1.0]]);
        let reference = pixels(&[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.5, 0.0, 1.0], [0.0, 0.0, 0.0]]);
        let e = visibility_errors(&gpu, &reference).unwrap();
        assert_eq!((e.pixels, e.wrongly_shadowed, e.wrongly_lit, e.penumbra_pixels), (3, 1, 1, 1));
        assert!((e.penumbra_mean_error - 0.2).abs() < 1e-6, "{}", e.penumbra_mean_error);
        assert!(visibility_errors(&gpu, &reference[..8]).is_err());
        let unmeasured = pixels(&[[0.0, 0.0, 0.0]; 4]);
        assert!(visibility_errors(&gpu, &unmeasured).is_err());
    }

    // The command's table and JSON carry the counts, and a size mismatch names both files.
    #[test]
    fn shadow_compare_files() {
        let dir = std::env::temp_dir().join(format!("ashlight-shadow-compare-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (g, r, small) = (dir.join("g.exr"), dir.join("r.exr"), dir.join("small.exr"));
        write_image(&g, 2, 2, &pixels(&[[0.9, 0.0, 1.0], [0.1, 0.0, 1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0]])).unwrap();
        write_image(&r, 2, 2, &pixels(&[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0]])).unwrap();
        write_image(&small, 1, 2, &pixels(&[[0.0, 0.0, 1.0]; 2])).unwrap();
        let json: serde_json::Value = serde_json::from_str(&run_shadow_compare(&g, &r, true).unwrap()).unwrap();
        assert_eq!(json["wrongly_shadowed"], 1);
        assert_eq!(json["wrongly_lit"], 1);
        assert_eq!(json["pixels"], 4);
        assert_eq!(json["width"], 2);
        let text = run_shadow_compare(&g, &r, false).unwrap();
        assert!(text.contains("acne") && text.contains("leaking") && text.contains("penumbra"), "{text}");
        let err = run_shadow_compare(&g, &small, false).unwrap_err().to_string();
        assert!(err.contains("g.exr is 2×2") && err.contains("small.exr is 1×2"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
