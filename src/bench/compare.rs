//! The `ashlight compare A B [--diff heat.png] [--json] [--mask mask.png]` runner (S18): reads
//! two PNG or EXR images, measures `a` against the reference `b` with `metrics`, writes a FLIP
//! heat map when asked, and returns the report as an aligned table or JSON for the caller to
//! print. With a mask (pixels whose red channel is above 0.5 are included, so edge pixels of
//! mixed coverage can be left out), it reports all pixels, the pixels inside the mask and the
//! pixels outside it separately.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, bail};
use serde::Serialize;

use super::metrics::{ImageMetrics, PIXELS_PER_DEGREE, compare_with_flip_map, flip_map, heat_map, mask_from_rgba};
use crate::output::{OutputFormat, read_image_linear, write_image};

/// The `--json` report.
#[derive(Serialize)]
struct Report {
    a: String,
    b: String,
    width: u32,
    height: u32,
    pixels_per_degree: f32,
    /// Every pixel.
    all: ImageMetrics,
    mask: Option<String>,
    /// Pixels the mask includes; null without a mask.
    masked: Option<ImageMetrics>,
    /// Pixels the mask leaves out (the edge pixels); null without a mask or when it leaves out
    /// nothing.
    excluded: Option<ImageMetrics>,
    diff: Option<String>,
}

/// Compare image `a` against the reference `b` (PNG or EXR) and return the text to print: an
/// aligned table, or JSON when `json` is set. Writes the FLIP heat map to `diff` (PNG or EXR by
/// extension) when given. Every error names the file it is about.
pub fn run_compare(a: &Path, b: &Path, diff: Option<&Path>, json: bool, mask: Option<&Path>) -> anyhow::Result<String> {
    // Reject a bad output name before the (possibly long) comparison.
    if let Some(diff) = diff {
        OutputFormat::from_path(diff)?;
    }
    let (width, height, image_a) = read_image_linear(a)?;
    let (width_b, height_b, image_b) = read_image_linear(b)?;
    if (width, height) != (width_b, height_b) {
        bail!("{} is {width}×{height} but {} is {width_b}×{height_b}", a.display(), b.display());
    }
    let mask_pixels = match mask {
        Some(path) => {
            let (mask_width, mask_height, rgba) = read_image_linear(path)?;
            if (mask_width, mask_height) != (width, height) {
                bail!(
                    "mask {} is {mask_width}×{mask_height} but the images ({}) are {width}×{height}",
                    path.display(),
                    a.display()
                );
            }
            let included = mask_from_rgba(&rgba);
            if !included.contains(&true) {
                bail!(
                    "mask {}: includes no pixels (a pixel is included where its red channel is above 0.5)",
                    path.display()
                );
            }
            Some(included)
        }
        None => None,
    };

    let context = || format!("comparing {} with {}", a.display(), b.display());
    let flip = flip_map(&image_a, &image_b, width, height).with_context(context)?;
    let measure = |m: Option<&[bool]>| compare_with_flip_map(&image_a, &image_b, width, height, m, &flip);
    let all = measure(None).with_context(context)?;
    let (masked, excluded) = match &mask_pixels {
        Some(included) => {
            let masked = measure(Some(included)).with_context(context)?;
            let outside: Vec<bool> = included.iter().map(|&x| !x).collect();
            let excluded =
                if outside.contains(&true) { Some(measure(Some(&outside)).with_context(context)?) } else { None };
            (Some(masked), excluded)
        }
        None => (None, None),
    };

    if let Some(diff) = diff {
        let heat = heat_map(&flip, width, height).with_context(|| format!("heat map for {}", diff.display()))?;
        write_image(diff, width, height, &heat)?;
    }

    let report = Report {
        a: a.display().to_string(),
        b: b.display().to_string(),
        width,
        height,
        pixels_per_degree: PIXELS_PER_DEGREE,
        all,
        mask: mask.map(|p| p.display().to_string()),
        masked,
        excluded,
        diff: diff.map(|p| p.display().to_string()),
    };
    if json {
        let mut text = serde_json::to_string_pretty(&report).context("cannot encode the report as JSON")?;
        text.push('\n');
        Ok(text)
    } else {
        Ok(table(&report))
    }
}

/// The report as an aligned text table, one column per pixel set.
fn table(report: &Report) -> String {
    let mut columns: Vec<(&str, &ImageMetrics)> = vec![("all pixels", &report.all)];
    if let Some(m) = &report.masked {
        columns.push(("in mask", m));
    }
    if let Some(m) = &report.excluded {
        columns.push(("outside mask", m));
    }
    type Row = (&'static str, fn(&ImageMetrics) -> String);
    let rows: [Row; 7] = [
        ("pixels", |m| m.pixels.to_string()),
        ("RMSE (linear)", |m| format!("{:.6}", m.rmse)),
        ("PSNR (dB)", |m| if m.psnr_db.is_finite() { format!("{:.2}", m.psnr_db) } else { "inf".into() }),
        ("max |error|", |m| format!("{:.6}", m.max_abs)),
        ("> 2/255 sRGB", |m| format!("{:.3}%", m.share_over_2_255 * 100.0)),
        ("FLIP mean", |m| format!("{:.5}", m.flip_mean)),
        ("FLIP p99", |m| format!("{:.5}", m.flip_p99)),
    ];
    let mut out = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(out, "a: {}", report.a);
    let _ = writeln!(out, "b: {} (reference)", report.b);
    let _ =
        writeln!(out, "{}×{}, FLIP at {:.2} pixels per degree", report.width, report.height, report.pixels_per_degree);
    if let Some(mask) = &report.mask {
        let _ = writeln!(out, "mask: {mask}");
    }
    let _ = write!(out, "{:<14}", "");
    for (title, _) in &columns {
        let _ = write!(out, " {title:>14}");
    }
    out.push('\n');
    for (label, value) in rows {
        let _ = write!(out, "{label:<14}");
        for (_, m) in &columns {
            let _ = write!(out, " {:>14}", value(m));
        }
        out.push('\n');
    }
    if report.all.non_finite_pixels > 0 {
        let _ = writeln!(
            out,
            "warning: {} pixels hold NaN or infinite values; RMSE, PSNR and max |error| leave them out",
            report.all.non_finite_pixels
        );
    }
    if let Some(diff) = &report.diff {
        let _ = writeln!(out, "FLIP heat map written to {diff}");
    }
    out
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;

    /// A fresh scratch folder per test, so parallel tests never share files.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("ashlight-compare-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn grey(width: u32, height: u32, value: f32) -> Vec<f32> {
        (0..width * height).flat_map(|_| [value, value, value, 1.0]).collect()
    }

    // The table must carry every metric and say identical PSNR as "inf"; a missing row or a
    // NaN/garbage value for identical images fails.
    #[test]
    fn table_for_identical_images() {
        let dir = scratch("identical");
        let a = dir.join("a.png");
        write_image(&a, 16, 16, &grey(16, 16, 0.3)).unwrap();
        let text = run_compare(&a, &a, None, false, None).unwrap();
        for label in ["RMSE (linear)", "PSNR (dB)", "max |error|", "> 2/255 sRGB", "FLIP mean", "FLIP p99"] {
            assert!(text.contains(label), "{text}");
        }
        assert!(text.contains("inf"), "{text}");
        assert!(!text.contains("NaN"), "{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    // JSON with a mask: all three pixel sets present with the right counts, PSNR of the
    // identical (masked-in) part null, and the heat map written at the image size.
    #[test]
    fn json_with_mask_and_diff() {
        let dir = scratch("json");
        let (a, b, mask, diff) = (dir.join("a.exr"), dir.join("b.exr"), dir.join("mask.png"), dir.join("diff.png"));
        let image_a = grey(8, 4, 0.5);
        let mut image_b = image_a.clone();
        // Change the two pixels of column 0 in rows 0 and 1; the mask leaves out column 0.
        image_b[0] = 1.0;
        image_b[4 * 8] = 1.0;
        let mask_image: Vec<f32> =
            (0..32).flat_map(|i| if i % 8 == 0 { [0.0, 0.0, 0.0, 1.0] } else { [1.0; 4] }).collect();
        write_image(&a, 8, 4, &image_a).unwrap();
        write_image(&b, 8, 4, &image_b).unwrap();
        write_image(&mask, 8, 4, &mask_image).unwrap();
        let text = run_compare(&a, &b, Some(&diff), true, Some(&mask)).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(json["all"]["pixels"], 32);
        assert_eq!(json["masked"]["pixels"], 28);
        assert_eq!(json["excluded"]["pixels"], 4);
        assert_eq!(json["masked"]["share_over_2_255"], 0.0);
        assert!(json["masked"]["psnr_db"].is_null(), "{json}");
        assert_eq!(json["excluded"]["share_over_2_255"], 0.5);
        assert_eq!(json["all"]["share_over_2_255"], 2.0 / 32.0);
        assert!(json["all"]["flip_mean"].as_f64().unwrap() > 0.0);
        let (w, h, heat) = read_image_linear(&diff).unwrap();
        assert_eq!((w, h), (8, 4));
        // The changed pixel is brighter in the heat map than a far, unchanged one.
        assert!(heat[0] > heat[4 * 31], "{} vs {}", heat[0], heat[4 * 31]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    // Error messages must name the offending file and, for a size mismatch, both sizes.
    #[test]
    fn errors_name_the_file() {
        let dir = scratch("errors");
        let (a, b, missing) = (dir.join("a.png"), dir.join("b.exr"), dir.join("missing.png"));
        write_image(&a, 256, 256, &grey(256, 256, 0.5)).unwrap();
        write_image(&b, 128, 128, &grey(128, 128, 0.5)).unwrap();

        let err = run_compare(&a, &b, None, false, None).unwrap_err().to_string();
        assert!(err.contains("a.png is 256×256 but") && err.contains("b.exr is 128×128"), "{err}");

        let err = run_compare(&a, &missing, None, false, None).unwrap_err().to_string();
        assert!(err.contains("missing.png"), "{err}");

        let junk = dir.join("junk.png");
        std::fs::write(&junk, b"not an image").unwrap();
        let err = run_compare(&junk, &a, None, false, None).unwrap_err().to_string();
        assert!(err.contains("junk.png"), "{err}");

        let err = run_compare(&a, &a, None, false, Some(&b)).unwrap_err().to_string();
        assert!(err.contains("b.exr") && err.contains("128×128"), "{err}");

        let black = dir.join("black.png");
        write_image(&black, 256, 256, &grey(256, 256, 0.0)).unwrap();
        let err = run_compare(&a, &a, None, false, Some(&black)).unwrap_err().to_string();
        assert!(err.contains("black.png") && err.contains("no pixels"), "{err}");

        let bad_diff = dir.join("diff.bmp");
        let err = run_compare(&a, &a, Some(&bad_diff), false, None).unwrap_err().to_string();
        assert!(err.contains("diff.bmp"), "{err}");
        assert!(!bad_diff.exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
