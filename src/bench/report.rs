//! The text outputs of `ashlight bench` (S19): `bench.csv` (one row per sweep point, the
//! issue's columns), `passes.csv` (per-pass median and p95 per point) and `bench.md` (the same
//! as Markdown tables per scene, Pareto rows marked).

use std::fmt::Write as _;

use super::results::{BenchRun, PointResult};
use super::sweep::{cascades_name, filter_name};

/// The columns of `bench.csv`, in order.
pub const CSV_COLUMNS: [&str; 15] = [
    "scene",
    "resolution",
    "filter",
    "samples",
    "bias",
    "gpu_ms_median",
    "gpu_ms_p95",
    "shadow_ms",
    "frame_ms",
    "flip_mean",
    "flip_p99",
    "rmse",
    "share_over_2_255",
    "pareto",
    "cascades",
];

/// One row per point. `samples` is the count the device used; `shadow_ms` and `frame_ms` are
/// medians. Scene and bias names never hold commas (see `run::load_bench_scene`, `sweep`).
pub fn csv(results: &[PointResult]) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    for r in results {
        let m = &r.metrics;
        // Writing to a String cannot fail.
        let _ = writeln!(
            out,
            "{},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{}",
            r.scene,
            r.point.resolution,
            filter_name(r.point.filter),
            r.samples_used,
            r.point.bias,
            r.gpu_ms.median,
            r.gpu_ms.p95,
            r.shadow_ms.median,
            r.frame_ms.median,
            m.flip_mean,
            m.flip_p99,
            m.rmse,
            m.share_over_2_255,
            r.pareto,
            cascades_name(r.point.cascades)
        );
    }
    out
}

/// Per point and pass: `scene,resolution,filter,samples,bias,pass,ms_median,ms_p95`.
pub fn passes_csv(results: &[PointResult]) -> String {
    let mut out = String::from("scene,resolution,filter,samples,bias,pass,ms_median,ms_p95\n");
    for r in results {
        for p in &r.passes {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{:.6},{:.6}",
                r.scene,
                r.point.resolution,
                filter_name(r.point.filter),
                r.samples_used,
                r.point.bias,
                p.name,
                p.ms.median,
                p.ms.p95
            );
        }
    }
    out
}

/// Per scene: the results table (Pareto rows marked ★ and in bold) and a per-pass table.
pub fn markdown(run: &BenchRun) -> String {
    let o = &run.options;
    let mut out = String::new();
    let _ = writeln!(out, "# ashlight bench\n");
    let _ = writeln!(out, "- device: {}", run.device);
    let _ = writeln!(
        out,
        "- image {}×{}; {} timed frames after {} warm-up frames per point; reference {} spp (CPU, exact shadows)",
        o.width, o.height, o.frames, o.warmup, o.spp
    );
    let _ = writeln!(
        out,
        "- GPU ms: per frame, the sum of all timed passes (shadow maps + main passes), median and p95 over the \
         timed frames; shadow ms and frame ms (wall time between submissions) are medians"
    );
    let _ = writeln!(
        out,
        "- error against the reference: FLIP mean and p99, RMSE (linear), share of pixels off by more than 2/255 in sRGB"
    );
    let _ = writeln!(out, "- ★ = on the scene's Pareto front of (GPU ms median, FLIP mean)\n");
    for scene in &run.scenes {
        let rows: Vec<&PointResult> = run.results.iter().filter(|r| &r.scene == scene).collect();
        let _ = writeln!(out, "## {scene}\n");
        let _ = writeln!(out, "![time against error](plot-{scene}.png)\n");
        let _ = writeln!(
            out,
            "| pareto | resolution | filter | samples | bias | GPU ms median | GPU ms p95 | shadow ms | frame ms | \
             FLIP mean | FLIP p99 | RMSE | > 2/255 | cascades |"
        );
        let _ = writeln!(out, "|:---:|---:|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
        for r in &rows {
            let m = &r.metrics;
            let cells = [
                r.point.resolution.to_string(),
                filter_name(r.point.filter),
                r.samples_used.to_string(),
                r.point.bias.to_string(),
                format!("{:.3}", r.gpu_ms.median),
                format!("{:.3}", r.gpu_ms.p95),
                format!("{:.3}", r.shadow_ms.median),
                format!("{:.3}", r.frame_ms.median),
                format!("{:.5}", m.flip_mean),
                format!("{:.5}", m.flip_p99),
                format!("{:.5}", m.rmse),
                format!("{:.2}%", m.share_over_2_255 * 100.0),
                cascades_name(r.point.cascades),
            ];
            let cells: Vec<String> =
                if r.pareto { cells.iter().map(|c| format!("**{c}**")).collect() } else { cells.to_vec() };
            let _ = writeln!(out, "| {} | {} |", if r.pareto { "★" } else { "" }, cells.join(" | "));
        }
        // Per-pass medians and p95, one column pair per pass in the order the frame runs them.
        let mut passes: Vec<&str> = Vec::new();
        for r in &rows {
            for p in &r.passes {
                if !passes.contains(&p.name) {
                    passes.push(p.name);
                }
            }
        }
        if !passes.is_empty() {
            let _ = writeln!(out, "\nPer pass, ms (median / p95):\n");
            let _ = writeln!(out, "| point | {} |", passes.join(" | "));
            let _ = writeln!(out, "|---|{}", "---:|".repeat(passes.len()));
            for r in &rows {
                let cells: Vec<String> = passes
                    .iter()
                    .map(|name| match r.passes.iter().find(|p| p.name == *name) {
                        Some(p) => format!("{:.3} / {:.3}", p.ms.median, p.ms.p95),
                        None => "–".into(),
                    })
                    .collect();
                let _ = writeln!(out, "| {} | {} |", r.point.slug(), cells.join(" | "));
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::metrics::ImageMetrics;
    use crate::bench::results::{BenchOptions, PassTiming};
    use crate::bench::sweep::{BiasPreset, SweepPoint};
    use crate::profile::Summary;
    use crate::scene::ShadowFilter;

    fn result(filter: ShadowFilter, ms: f64, flip: f64, pareto: bool) -> PointResult {
        PointResult {
            scene: "s".into(),
            point: SweepPoint { resolution: 512, filter, samples: 1, bias: BiasPreset::Default, cascades: None },
            samples_used: 1,
            gpu_ms: Summary { median: ms, p95: ms * 1.5 },
            shadow_ms: Summary { median: ms / 2.0, p95: ms },
            frame_ms: Summary { median: ms * 2.0, p95: ms * 3.0 },
            passes: vec![PassTiming { name: "shadows", ms: Summary { median: ms / 2.0, p95: ms } }],
            timed_frames: 5,
            metrics: ImageMetrics {
                rmse: 0.1,
                psnr_db: 20.0,
                max_abs: 0.5,
                share_over_2_255: 0.25,
                flip_mean: flip,
                flip_p99: flip * 2.0,
                pixels: 4,
                non_finite_pixels: 0,
            },
            pareto,
        }
    }

    // The CSV must have the header and one row per point with the columns in that
    // order; a swapped or missing column would break every script reading it.
    #[test]
    fn csv_columns_and_rows() {
        let text = csv(&[result(ShadowFilter::Hard, 2.0, 0.1, true), result(ShadowFilter::Pcss, 3.0, 0.2, false)]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0], CSV_COLUMNS.join(","));
        let row: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(row.len(), CSV_COLUMNS.len());
        assert_eq!(&row[..5], ["s", "512", "hard", "1", "default"]);
        assert_eq!(row[5].parse::<f64>().unwrap(), 2.0);
        assert_eq!(row[6].parse::<f64>().unwrap(), 3.0);
        assert_eq!(row[9].parse::<f64>().unwrap(), 0.1);
        assert_eq!(row[13], "true");
        assert_eq!(row[14], "scene");
        assert!(lines[2].starts_with("s,512,pcss,") && lines[2].ends_with(",false,scene"));
    }

    // The Markdown must mark exactly the Pareto rows and list the passes.
    #[test]
    fn markdown_marks_pareto_rows() {
        let run = BenchRun {
            device: "test".into(),
            options: BenchOptions {
                width: 2,
                height: 2,
                frames: 5,
                warmup: 1,
                spp: 1,
                out_dir: ".".into(),
                save_images: false,
            },
            scenes: vec!["s".into()],
            results: vec![result(ShadowFilter::Hard, 2.0, 0.1, true), result(ShadowFilter::Pcss, 3.0, 0.2, false)],
            files: vec![],
        };
        let text = markdown(&run);
        let rows: Vec<&str> = text.lines().filter(|l| l.contains("| 512 |") || l.contains("**512**")).collect();
        assert_eq!(rows.len(), 2, "{text}");
        assert!(rows[0].starts_with("| ★ | **512**"), "{text}");
        assert!(rows[1].starts_with("|  | 512 | pcss"), "{text}");
        assert!(text.contains("| point | shadows |") && text.contains("plot-s.png"), "{text}");
    }
}
