//! Error metrics between a rendered image and the CPU reference (S18), used by `ashlight
//! compare` and the quality/time sweep (S19):
//!
//! - `compare`: RMSE, PSNR and max absolute error in linear RGB, the share of pixels that change
//!   by more than 2/255 after 8-bit sRGB encoding, and NVIDIA FLIP (LDR-FLIP, Andersson et al.
//!   2020) mean and 99th percentile, optionally over a pixel mask (e.g. leaving out edge pixels);
//! - `flip_map` and `heat_map`: the per-pixel FLIP error and a magma-coloured picture of any
//!   per-pixel error in [0, 1];
//! - `shadow_errors`: shadow-specific errors between the GPU shadow fraction and the reference
//!   visibility (acne, light leaking, penumbra error).
//!
//! FLIP comes from the `nv-flip` crate, bindings to NVIDIA's own C++ implementation (the one
//! wgpu's tests use), so the numbers match the published tool rather than a re-implementation.
//! Images are RGBA linear f32, row-major, top row first; alpha is ignored throughout.

use serde::{Serialize, Serializer};

use crate::scene::texture::{linear_to_srgb_byte, srgb_to_linear};

/// FLIP's default observer: a 0.7 m wide 4K monitor seen from 0.7 m, 3840·π/180 pixels per
/// degree of visual angle (the paper's setting; `nv-flip`'s own constant rounds it to 67.0).
pub const PIXELS_PER_DEGREE: f32 = 67.020_64;

/// Largest image `compare` and `flip_map` accept, the same bound `output::read_image_linear`
/// applies; it also keeps `nv-flip`'s internal `u32` size arithmetic from overflowing.
pub const MAX_PIXELS: u64 = 8192 * 8192;

/// Two sRGB bytes further apart than this count as a visible change in `share_over_2_255`.
const SRGB_TOLERANCE: u8 = 2;

/// Reference visibility at or above this counts as fully lit in `shadow_errors`: it leaves room
/// for the reference's rounding without letting a real penumbra pixel pass as lit.
pub const FULLY_LIT_VISIBILITY: f32 = 0.999;

/// Reference visibility at or below this counts as fully shadowed in `shadow_errors`.
pub const FULLY_SHADOWED_VISIBILITY: f32 = 0.001;

/// A GPU shadow fraction strictly above this calls a pixel shadowed, strictly below it lit; a
/// pixel at exactly 0.5 is neither wrongly shadowed nor wrongly lit.
pub const SHADOW_DECISION: f32 = 0.5;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    #[error("image {which} holds {len} floats, but a {width}×{height} RGBA image needs {expected}")]
    BufferSize { which: &'static str, len: usize, width: u32, height: u32, expected: u64 },
    #[error("image size {width}×{height} is not allowed: it must be non-empty and at most {MAX_PIXELS} pixels")]
    ImageSize { width: u32, height: u32 },
    #[error("{what} holds {len} entries, but the image has {expected} pixels")]
    PerPixelLength { what: &'static str, len: usize, expected: u64 },
    #[error("the mask includes no pixels, so there is nothing to measure")]
    EmptySelection,
}

/// Metrics between an image `a` and a reference `b` over the selected pixels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImageMetrics {
    /// Root mean square error over the R, G and B channels in linear space.
    pub rmse: f64,
    /// 20·log10(1 / rmse): peak 1, the linear white level. `f64::INFINITY` when the images are
    /// identical; serialised as `null` then (JSON has no infinity).
    #[serde(serialize_with = "finite_or_null")]
    pub psnr_db: f64,
    /// Largest absolute difference of any R, G or B channel, in linear space.
    pub max_abs: f64,
    /// Share (0 to 1) of pixels where some channel differs by more than 2 after both images are
    /// encoded to 8-bit sRGB: the pixels a viewer could see change in a PNG.
    pub share_over_2_255: f64,
    /// Mean of the per-pixel LDR-FLIP error (0 identical, 1 the largest perceived difference).
    pub flip_mean: f64,
    /// 99th percentile (nearest rank) of the per-pixel FLIP error. Computed exactly from the
    /// sorted values, not from FLIP's 100-bucket histogram, so it may differ slightly from the
    /// `flip` command-line tool's weighted percentile.
    pub flip_p99: f64,
    /// Pixels measured (those the mask includes).
    pub pixels: usize,
    /// Measured pixels where either image holds a NaN or infinite R, G or B value. They are left
    /// out of `rmse`, `psnr_db` and `max_abs` (one NaN would otherwise make them meaningless) but
    /// stay in the sRGB share and FLIP, where encoding turns NaN into 0 and infinity into 1.
    pub non_finite_pixels: usize,
}

/// Shadow-specific error of a GPU shadow fraction `s` (1 = fully shadowed) against the
/// reference visibility `V` (1 = fully lit) over the selected pixels; see the thresholds
/// [`FULLY_LIT_VISIBILITY`], [`FULLY_SHADOWED_VISIBILITY`] and [`SHADOW_DECISION`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShadowErrors {
    /// Pixels the reference sees fully lit (V ≥ 0.999) but the GPU calls shadowed (s > 0.5):
    /// shadow acne and over-wide shadows.
    pub wrongly_shadowed: usize,
    /// Pixels the reference sees fully shadowed (V ≤ 0.001) but the GPU calls lit (s < 0.5):
    /// light leaking and peter-panning.
    pub wrongly_lit: usize,
    /// `wrongly_shadowed` as a share of `pixels`.
    pub wrongly_shadowed_share: f64,
    /// `wrongly_lit` as a share of `pixels`.
    pub wrongly_lit_share: f64,
    /// Pixels the reference sees fully lit.
    pub lit_pixels: usize,
    /// Pixels the reference sees fully shadowed.
    pub shadowed_pixels: usize,
    /// Mean |s − (1 − V)| over penumbra pixels (0.001 < V < 0.999); 0 when there are none
    /// (then `penumbra_pixels` is 0).
    pub penumbra_mean_error: f64,
    /// Pixels in the reference's penumbra.
    pub penumbra_pixels: usize,
    /// Pixels measured: those the mask includes, less `non_finite_pixels`.
    pub pixels: usize,
    /// Included pixels where s or V is NaN or infinite; counted nowhere else.
    pub non_finite_pixels: usize,
}

/// Serialise a non-finite float as `null`: JSON has no infinity or NaN.
fn finite_or_null<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    if value.is_finite() { serializer.serialize_f64(*value) } else { serializer.serialize_none() }
}

/// Check the image size and that `a` and `b` are both RGBA of that size; returns the pixel count.
fn check_images(a: &[f32], b: &[f32], width: u32, height: u32) -> Result<usize, MetricsError> {
    let pixels = u64::from(width) * u64::from(height);
    if pixels == 0 || pixels > MAX_PIXELS {
        return Err(MetricsError::ImageSize { width, height });
    }
    let expected = pixels * 4;
    for (which, image) in [("a", a), ("b", b)] {
        if image.len() as u64 != expected {
            return Err(MetricsError::BufferSize { which, len: image.len(), width, height, expected });
        }
    }
    // Bounded by MAX_PIXELS above, so it fits in usize on every supported target.
    Ok(pixels as usize)
}

fn check_per_pixel(what: &'static str, len: usize, pixels: usize) -> Result<(), MetricsError> {
    if len == pixels { Ok(()) } else { Err(MetricsError::PerPixelLength { what, len, expected: pixels as u64 }) }
}

/// The RGB channels of a linear RGBA image as tightly packed 8-bit sRGB, FLIP's LDR input.
fn srgb_rgb8(rgba: &[f32]) -> Vec<u8> {
    rgba.chunks_exact(4)
        .flat_map(|p| [linear_to_srgb_byte(p[0]), linear_to_srgb_byte(p[1]), linear_to_srgb_byte(p[2])])
        .collect()
}

/// Per-pixel LDR-FLIP error between image `a` and reference `b` (each RGBA linear, alpha
/// ignored), both encoded to 8-bit sRGB first, at [`PIXELS_PER_DEGREE`]. One value in [0, 1]
/// per pixel, row-major. FLIP is spatial, so it always runs on the whole image; masks apply
/// only when its values are pooled.
pub fn flip_map(a: &[f32], b: &[f32], width: u32, height: u32) -> Result<Vec<f32>, MetricsError> {
    check_images(a, b, width, height)?;
    let test = nv_flip::FlipImageRgb8::with_data(width, height, &srgb_rgb8(a));
    let reference = nv_flip::FlipImageRgb8::with_data(width, height, &srgb_rgb8(b));
    Ok(nv_flip::flip(reference, test, PIXELS_PER_DEGREE).to_vec())
}

/// All metrics between image `a` and reference `b` (RGBA linear, alpha ignored) over the pixels
/// where `mask` is true (all pixels without a mask).
pub fn compare(
    a: &[f32],
    b: &[f32],
    width: u32,
    height: u32,
    mask: Option<&[bool]>,
) -> Result<ImageMetrics, MetricsError> {
    let flip = flip_map(a, b, width, height)?;
    compare_with_flip_map(a, b, width, height, mask, &flip)
}

/// [`compare`] with the FLIP map already computed by [`flip_map`], so one FLIP run can serve
/// several masks and a heat map.
pub fn compare_with_flip_map(
    a: &[f32],
    b: &[f32],
    width: u32,
    height: u32,
    mask: Option<&[bool]>,
    flip: &[f32],
) -> Result<ImageMetrics, MetricsError> {
    let pixels = check_images(a, b, width, height)?;
    check_per_pixel("FLIP map", flip.len(), pixels)?;
    if let Some(mask) = mask {
        check_per_pixel("mask", mask.len(), pixels)?;
    }
    let included = |i: usize| mask.is_none_or(|m| m.get(i).copied().unwrap_or(false));

    let mut squared_sum = 0.0f64;
    let mut finite_pixels = 0usize;
    let mut non_finite_pixels = 0usize;
    let mut max_abs = 0.0f64;
    let mut over_tolerance = 0usize;
    let mut flip_values = Vec::with_capacity(mask.map_or(pixels, |m| m.iter().filter(|&&x| x).count()));
    for (i, ((pa, pb), &f)) in a.chunks_exact(4).zip(b.chunks_exact(4)).zip(flip).enumerate() {
        if !included(i) {
            continue;
        }
        flip_values.push(f);
        let (ra, rb) = (&pa[..3], &pb[..3]);
        if ra.iter().chain(rb).all(|c| c.is_finite()) {
            finite_pixels += 1;
            for (&ca, &cb) in ra.iter().zip(rb) {
                let d = f64::from(ca) - f64::from(cb);
                squared_sum += d * d;
                max_abs = max_abs.max(d.abs());
            }
        } else {
            non_finite_pixels += 1;
        }
        if ra
            .iter()
            .zip(rb)
            .any(|(&ca, &cb)| linear_to_srgb_byte(ca).abs_diff(linear_to_srgb_byte(cb)) > SRGB_TOLERANCE)
        {
            over_tolerance += 1;
        }
    }
    let measured = flip_values.len();
    if measured == 0 {
        return Err(MetricsError::EmptySelection);
    }
    let rmse = if finite_pixels == 0 { 0.0 } else { (squared_sum / (3 * finite_pixels) as f64).sqrt() };
    let psnr_db = if rmse == 0.0 { f64::INFINITY } else { 20.0 * (1.0 / rmse).log10() };
    let flip_mean = flip_values.iter().map(|&f| f64::from(f)).sum::<f64>() / measured as f64;
    Ok(ImageMetrics {
        rmse,
        psnr_db,
        max_abs,
        share_over_2_255: over_tolerance as f64 / measured as f64,
        flip_mean,
        flip_p99: f64::from(percentile(&mut flip_values, 0.99)),
        pixels: measured,
        non_finite_pixels,
    })
}

/// Nearest-rank percentile (`q` in (0, 1]) of a non-empty slice, reordering it; 0 when empty.
fn percentile(values: &mut [f32], q: f64) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let rank = (q * values.len() as f64).ceil() as usize;
    let index = rank.clamp(1, values.len()) - 1;
    *values.select_nth_unstable_by(index, f32::total_cmp).1
}

/// FLIP's magma colour map as 256 linear RGB entries (the map itself is sRGB-encoded).
fn magma_linear() -> &'static [[f32; 3]] {
    static MAP: std::sync::OnceLock<Vec<[f32; 3]>> = std::sync::OnceLock::new();
    MAP.get_or_init(|| {
        nv_flip::magma_lut()
            .to_vec()
            .chunks_exact(3)
            .map(|c| [0, 1, 2].map(|k| srgb_to_linear(f32::from(c[k]) / 255.0)))
            .collect()
    })
}

/// A linear RGBA picture (alpha 1) of a per-pixel error map with values in [0, 1], in FLIP's
/// magma colour map: 0 is near black (sRGB (0, 0, 4)), 1 pale yellow. Values are clamped; NaN
/// shows as 1 so a broken pixel stands out. Write it with `output::write_image`.
pub fn heat_map(errors: &[f32], width: u32, height: u32) -> Result<Vec<f32>, MetricsError> {
    let pixels = u64::from(width) * u64::from(height);
    if pixels == 0 || pixels > MAX_PIXELS {
        return Err(MetricsError::ImageSize { width, height });
    }
    check_per_pixel("error map", errors.len(), pixels as usize)?;
    let map = magma_linear();
    let last = map.len().saturating_sub(1);
    Ok(errors
        .iter()
        .flat_map(|&e| {
            let e = if e.is_nan() { 1.0 } else { e.clamp(0.0, 1.0) };
            let [r, g, b] = map.get(((e * last as f32).round() as usize).min(last)).copied().unwrap_or([1.0; 3]);
            [r, g, b, 1.0]
        })
        .collect())
}

/// A pixel mask from an RGBA linear image: a pixel is included where its red channel is above
/// 0.5 (masks are meant to be black and white; NaN excludes).
pub fn mask_from_rgba(rgba: &[f32]) -> Vec<bool> {
    rgba.chunks_exact(4).map(|p| p[0] > 0.5).collect()
}

/// Shadow errors of the GPU shadow fraction `gpu_shadow` (s, 1 = fully shadowed) against the
/// reference visibility `reference_visibility` (V, 1 = fully lit), one value per pixel each,
/// over the pixels where `mask` is true. Thresholds: fully lit V ≥ 0.999, fully shadowed
/// V ≤ 0.001, penumbra between; the GPU calls a pixel shadowed when s > 0.5, lit when s < 0.5.
pub fn shadow_errors(
    gpu_shadow: &[f32],
    reference_visibility: &[f32],
    mask: Option<&[bool]>,
) -> Result<ShadowErrors, MetricsError> {
    let pixels = gpu_shadow.len();
    check_per_pixel("reference visibility", reference_visibility.len(), pixels)?;
    if let Some(mask) = mask {
        check_per_pixel("mask", mask.len(), pixels)?;
    }
    let mut errors = ShadowErrors {
        wrongly_shadowed: 0,
        wrongly_lit: 0,
        wrongly_shadowed_share: 0.0,
        wrongly_lit_share: 0.0,
        lit_pixels: 0,
        shadowed_pixels: 0,
        penumbra_mean_error: 0.0,
        penumbra_pixels: 0,
        pixels: 0,
        non_finite_pixels: 0,
    };
    let mut penumbra_sum = 0.0f64;
    for (i, (&s, &v)) in gpu_shadow.iter().zip(reference_visibility).enumerate() {
        if !mask.is_none_or(|m| m.get(i).copied().unwrap_or(false)) {
            continue;
        }
        if !s.is_finite() || !v.is_finite() {
            errors.non_finite_pixels += 1;
            continue;
        }
        errors.pixels += 1;
        if v >= FULLY_LIT_VISIBILITY {
            errors.lit_pixels += 1;
            errors.wrongly_shadowed += usize::from(s > SHADOW_DECISION);
        } else if v <= FULLY_SHADOWED_VISIBILITY {
            errors.shadowed_pixels += 1;
            errors.wrongly_lit += usize::from(s < SHADOW_DECISION);
        } else {
            errors.penumbra_pixels += 1;
            penumbra_sum += (f64::from(s) - (1.0 - f64::from(v))).abs();
        }
    }
    if errors.pixels > 0 {
        errors.wrongly_shadowed_share = errors.wrongly_shadowed as f64 / errors.pixels as f64;
        errors.wrongly_lit_share = errors.wrongly_lit as f64 / errors.pixels as f64;
    }
    if errors.penumbra_pixels > 0 {
        errors.penumbra_mean_error = penumbra_sum / errors.penumbra_pixels as f64;
    }
    Ok(errors)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(width: u32, height: u32, rgb: [f32; 3]) -> Vec<f32> {
        (0..width * height).flat_map(|_| [rgb[0], rgb[1], rgb[2], 1.0]).collect()
    }

    /// Deterministic noise in [-1, 1] (xorshift), so tests need no random crate and never flake.
    fn noise(n: usize, seed: u32) -> Vec<f32> {
        let mut state = seed.max(1);
        (0..n)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                state as f32 / u32::MAX as f32 * 2.0 - 1.0
            })
            .collect()
    }

    fn noisy_grey(width: u32, height: u32, amplitude: f32) -> Vec<f32> {
        let n = noise((width * height * 3) as usize, 7);
        let mut image = uniform(width, height, [0.5; 3]);
        for (i, p) in image.chunks_exact_mut(4).enumerate() {
            for c in 0..3 {
                p[c] = (0.5 + amplitude * n[i * 3 + c]).clamp(0.0, 1.0);
            }
        }
        image
    }

    // Identical images must measure as no error at all: a non-zero value means the metric
    // pipeline (or FLIP's input conversion) introduces error of its own.
    #[test]
    fn identical_images_have_zero_error() {
        let image = noisy_grey(32, 24, 0.3);
        let m = compare(&image, &image, 32, 24, None).unwrap();
        assert_eq!(m.rmse, 0.0);
        assert_eq!(m.psnr_db, f64::INFINITY);
        assert_eq!(m.max_abs, 0.0);
        assert_eq!(m.share_over_2_255, 0.0);
        assert_eq!(m.flip_mean, 0.0);
        assert_eq!(m.flip_p99, 0.0);
        assert_eq!(m.pixels, 32 * 24);
        // JSON has no infinity: the identical case must still serialise, as null.
        let json = serde_json::to_value(&m).unwrap();
        assert!(json["psnr_db"].is_null(), "{json}");
    }

    // A uniform offset of one channel has a closed-form RMSE: a wrong channel count (alpha
    // included, or one channel instead of three) or a missing square root breaks it.
    #[test]
    fn known_perturbation_gives_closed_form_metrics() {
        let (w, h) = (16, 8);
        let grey = uniform(w, h, [0.5; 3]);
        let mut shifted = grey.clone();
        for p in shifted.chunks_exact_mut(4) {
            p[1] += 0.1;
        }
        let m = compare(&shifted, &grey, w, h, None).unwrap();
        // 0.6f32 − 0.5f32 is 0.1 only to f32 precision.
        let d = f64::from(0.6f32) - 0.5;
        assert!((m.rmse - d / 3f64.sqrt()).abs() < 1e-12, "rmse {}", m.rmse);
        assert!((m.rmse - 0.1 / 3f64.sqrt()).abs() < 1e-7);
        assert!((m.max_abs - 0.1).abs() < 1e-7);
        assert!((m.psnr_db - 20.0 * (3f64.sqrt() / d).log10()).abs() < 1e-9);
        // sRGB 188 against 203: every pixel changes visibly.
        assert_eq!(m.share_over_2_255, 1.0);

        // With an offset exact in binary, the RMSE is exact too.
        for p in shifted.chunks_exact_mut(4) {
            p[1] = 0.625;
        }
        let m = compare(&shifted, &grey, w, h, None).unwrap();
        assert_eq!(m.rmse, (0.125f64 * 0.125 / 3.0).sqrt());
        assert_eq!(m.max_abs, 0.125);
    }

    // One visibly changed pixel out of N must give a share of exactly 1/N; a share counted per
    // channel or over the wrong denominator fails.
    #[test]
    fn single_changed_pixel_share_is_one_over_n() {
        let (w, h) = (10, 10);
        let a = uniform(w, h, [0.2; 3]);
        let mut b = a.clone();
        b[4 * 37..4 * 37 + 3].copy_from_slice(&[0.9, 0.9, 0.9]);
        let m = compare(&a, &b, w, h, None).unwrap();
        assert_eq!(m.share_over_2_255, 1.0 / 100.0);
        assert!(m.flip_mean > 0.0 && m.flip_mean < 0.1, "flip mean {}", m.flip_mean);
        // Alpha is ignored: changing it alone changes nothing.
        let mut c = a.clone();
        c[3] = 0.0;
        assert_eq!(compare(&a, &c, w, h, None).unwrap().share_over_2_255, 0.0);
    }

    // The 2/255 tolerance: a change of 2 sRGB steps is within it, 3 steps is not. An off-by-one
    // in the comparison (>= instead of >) fails.
    #[test]
    fn srgb_tolerance_boundary() {
        let lin = |byte: u8| srgb_to_linear(f32::from(byte) / 255.0);
        let a = uniform(4, 4, [lin(100); 3]);
        let two = uniform(4, 4, [lin(102), lin(100), lin(100)]);
        let three = uniform(4, 4, [lin(100), lin(100), lin(103)]);
        assert_eq!(compare(&two, &a, 4, 4, None).unwrap().share_over_2_255, 0.0);
        assert_eq!(compare(&three, &a, 4, 4, None).unwrap().share_over_2_255, 1.0);
    }

    // FLIP's scale: black against white is the largest possible difference, near 1. A much
    // smaller value means the inputs reach FLIP wrongly scaled (e.g. 0–1 read as 0–255).
    #[test]
    fn black_vs_white_flip_near_one() {
        let black = uniform(32, 32, [0.0; 3]);
        let white = uniform(32, 32, [1.0; 3]);
        let m = compare(&black, &white, 32, 32, None).unwrap();
        assert!(m.flip_mean > 0.9 && m.flip_mean <= 1.0, "flip mean {}", m.flip_mean);
        assert!(m.flip_p99 > 0.9 && m.flip_p99 <= 1.0);
        assert_eq!(m.rmse, 1.0);
        assert_eq!(m.psnr_db, 0.0);
    }

    // FLIP must grow with the size of the error; a constant or shrinking value means the map is
    // not what is pooled.
    #[test]
    fn flip_grows_with_noise_amplitude() {
        let (w, h) = (48, 48);
        let reference = uniform(w, h, [0.5; 3]);
        let means: Vec<f64> = [0.02, 0.05, 0.1, 0.2, 0.4]
            .iter()
            .map(|&amp| compare(&noisy_grey(w, h, amp), &reference, w, h, None).unwrap().flip_mean)
            .collect();
        assert!(means[0] > 0.0);
        assert!(means.windows(2).all(|p| p[0] < p[1]), "FLIP means {means:?}");
    }

    // FLIP is symmetric up to rounding, so which argument is the reference barely matters; a
    // large asymmetry means the images were passed in a way FLIP does not expect.
    #[test]
    fn flip_nearly_symmetric() {
        let a = noisy_grey(24, 24, 0.2);
        let b = uniform(24, 24, [0.3, 0.5, 0.7]);
        let ab = compare(&a, &b, 24, 24, None).unwrap().flip_mean;
        let ba = compare(&b, &a, 24, 24, None).unwrap().flip_mean;
        assert!((ab - ba).abs() < 1e-3 * ab.max(1e-6), "{ab} vs {ba}");
    }

    // The mask must select pixels: with the only changed pixel masked out, the error vanishes
    // (except FLIP, which spreads over neighbours); with only it included, share is 1.
    #[test]
    fn mask_excludes_pixels() {
        let (w, h) = (8, 8);
        let a = uniform(w, h, [0.4; 3]);
        let mut b = a.clone();
        b[4 * 10] = 1.0;
        let mut mask = vec![true; 64];
        mask[10] = false;
        let m = compare(&a, &b, w, h, Some(&mask)).unwrap();
        assert_eq!(m.pixels, 63);
        assert_eq!(m.rmse, 0.0);
        assert_eq!(m.share_over_2_255, 0.0);
        let only: Vec<bool> = (0..64).map(|i| i == 10).collect();
        let m = compare(&a, &b, w, h, Some(&only)).unwrap();
        assert_eq!(m.pixels, 1);
        assert_eq!(m.share_over_2_255, 1.0);
        assert!((m.max_abs - 0.6).abs() < 1e-6);
        assert!(m.flip_mean > 0.1);
        assert_eq!(compare(&a, &b, w, h, Some(&[false; 64])), Err(MetricsError::EmptySelection));
        assert!(matches!(compare(&a, &b, w, h, Some(&[true; 63])), Err(MetricsError::PerPixelLength { .. })));
    }

    // Mismatched or impossible sizes must be errors, never a panic inside FLIP's C++ code.
    #[test]
    fn size_mismatch_is_an_error() {
        let a = uniform(4, 4, [0.5; 3]);
        let b = uniform(4, 2, [0.5; 3]);
        assert!(matches!(compare(&a, &b, 4, 4, None), Err(MetricsError::BufferSize { which: "b", .. })));
        assert!(matches!(compare(&a, &a, 4, 2, None), Err(MetricsError::BufferSize { which: "a", .. })));
        assert!(matches!(compare(&[], &[], 0, 4, None), Err(MetricsError::ImageSize { .. })));
        assert!(matches!(compare(&a, &a, 70000, 70000, None), Err(MetricsError::ImageSize { .. })));
        assert!(flip_map(&a, &b, 4, 4).is_err());
        assert!(compare_with_flip_map(&a, &a, 4, 4, None, &[0.0; 15]).is_err());
    }

    // A 1×1 image is smaller than every FLIP filter kernel; it must still work.
    #[test]
    fn tiny_images_work() {
        let a = uniform(1, 1, [0.1; 3]);
        let b = uniform(1, 1, [0.8; 3]);
        let m = compare(&a, &b, 1, 1, None).unwrap();
        assert!(m.flip_mean > 0.0 && m.flip_mean <= 1.0);
        assert_eq!(m.pixels, 1);
        let m = compare(&a, &b, 3, 1, None);
        assert!(m.is_err());
    }

    // NaN pixels are counted and kept out of RMSE; without that one NaN would make RMSE NaN.
    #[test]
    fn non_finite_pixels_are_counted_not_averaged() {
        let a = uniform(4, 4, [0.5; 3]);
        let mut b = a.clone();
        b[0] = f32::NAN;
        b[5] = f32::INFINITY;
        let m = compare(&a, &b, 4, 4, None).unwrap();
        assert_eq!(m.non_finite_pixels, 2);
        assert_eq!(m.rmse, 0.0);
        assert!(m.flip_mean.is_finite() && m.flip_p99.is_finite());
        // NaN encodes as 0 and infinity as 1: both far from grey, both visible.
        assert_eq!(m.share_over_2_255, 2.0 / 16.0);
    }

    // Nearest-rank percentile on a known set: a wrong rank (off by one, or q·n floored) fails.
    #[test]
    fn percentile_nearest_rank() {
        let mut v: Vec<f32> = (1..=200).rev().map(|i| i as f32).collect();
        assert_eq!(percentile(&mut v, 0.99), 198.0);
        let mut v = vec![3.0, 1.0, 2.0];
        assert_eq!(percentile(&mut v, 0.99), 3.0);
        assert_eq!(percentile(&mut [], 0.99), 0.0);
    }

    // Zero error must draw as (near) black and full error as bright; a reversed or unconverted
    // colour map fails. Magma's first entry is sRGB (0, 0, 4), linear about 0.0012.
    #[test]
    fn heat_map_of_zeros_is_black() {
        let map = heat_map(&[0.0; 6], 3, 2).unwrap();
        assert_eq!(map.len(), 24);
        for p in map.chunks_exact(4) {
            assert!(p[..3].iter().all(|&c| c < 0.002), "{p:?}");
            assert_eq!(p[3], 1.0);
        }
        let top = heat_map(&[1.0, f32::NAN, 7.0], 3, 1).unwrap();
        for p in top.chunks_exact(4) {
            assert!(p[0] > 0.9 && p[1] > 0.9, "{p:?}");
        }
        let mid = heat_map(&[0.5], 1, 1).unwrap();
        assert!(mid[0] > mid[1] && mid[0] < 0.9, "{mid:?}");
        assert!(heat_map(&[0.0; 5], 3, 2).is_err());
    }

    // Exact counts on a hand-made case, one pixel per class; also the thresholds' edges
    // (V = 0.999 is lit, V = 0.001 shadowed, s = 0.5 neither).
    #[test]
    fn shadow_errors_exact_counts() {
        // (s, V): what each pixel tests.
        let cases: [(f32, f32); 10] = [
            (0.9, 1.0),      // acne: lit in reference, shadowed on GPU
            (0.0, 1.0),      // correctly lit
            (0.6, 0.999),    // acne at the lit threshold
            (0.5, 1.0),      // s = 0.5: not shadowed
            (0.1, 0.0),      // leak: shadowed in reference, lit on GPU
            (1.0, 0.0),      // correctly shadowed
            (0.4, 0.001),    // leak at the shadow threshold
            (0.25, 0.5),     // penumbra, error |0.25 − 0.5| = 0.25
            (0.5, 0.25),     // penumbra, error |0.5 − 0.75| = 0.25
            (f32::NAN, 0.5), // non-finite GPU value: counted apart
        ];
        let s: Vec<f32> = cases.iter().map(|c| c.0).collect();
        let v: Vec<f32> = cases.iter().map(|c| c.1).collect();
        let e = shadow_errors(&s, &v, None).unwrap();
        assert_eq!(e.wrongly_shadowed, 2);
        assert_eq!(e.wrongly_lit, 2);
        assert_eq!(e.lit_pixels, 4);
        assert_eq!(e.shadowed_pixels, 3);
        assert_eq!(e.penumbra_pixels, 2);
        assert_eq!(e.non_finite_pixels, 1);
        assert_eq!(e.pixels, 9);
        assert_eq!(e.wrongly_shadowed_share, 2.0 / 9.0);
        assert!((e.penumbra_mean_error - 0.25).abs() < 1e-12, "{}", e.penumbra_mean_error);

        // The mask keeps only the first two pixels.
        let mask: Vec<bool> = (0..10).map(|i| i < 2).collect();
        let e = shadow_errors(&s, &v, Some(&mask)).unwrap();
        assert_eq!((e.pixels, e.wrongly_shadowed, e.wrongly_lit, e.penumbra_pixels), (2, 1, 0, 0));
        assert_eq!(e.penumbra_mean_error, 0.0);
        assert_eq!(e.wrongly_shadowed_share, 0.5);

        assert!(shadow_errors(&s, &v[..9], None).is_err());
        assert!(shadow_errors(&s, &v, Some(&mask[..3])).is_err());
    }

    // The red channel above 0.5 decides inclusion; NaN must exclude rather than include.
    #[test]
    fn mask_from_red_channel() {
        let rgba = [1.0, 0.0, 0.0, 1.0, 0.2, 1.0, 1.0, 1.0, f32::NAN, 1.0, 1.0, 1.0, 0.51, 0.0, 0.0, 0.0];
        assert_eq!(mask_from_rgba(&rgba), vec![true, false, false, true]);
    }
}
