//! The `reference`, `compare` and `bench` subcommands end to end, through the real binary (S18,
//! S19). Needs a Vulkan driver (lavapipe in CI) and the Khronos validation layer: `bench` runs
//! with `--validate` and fails on any validation message.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ashlight(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ashlight")).args(args).output().expect("running ashlight")
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

/// A fresh scratch folder per test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ashlight-bench-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn scene(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench").join(name).to_string_lossy().into_owned()
}

// A two-point sweep must write a CSV with the header and two rows of finite numbers, a
// Markdown table with both rows, and the plot; a second run must reuse the cached reference. If
// any of this fails, `ashlight bench` does not deliver S19's table, CSV and plot.
#[test]
fn bench_two_point_sweep() {
    let dir = scratch("sweep");
    let out = dir.join("out");
    let out_str = out.to_string_lossy().into_owned();
    let grazing = scene("grazing.toml");
    let args = [
        "--validate",
        "bench",
        grazing.as_str(),
        "--width",
        "64",
        "--height",
        "64",
        "--frames",
        "5",
        "--warmup",
        "1",
        "--spp",
        "1",
        "--sweep",
        "resolution=256",
        "--sweep",
        "filter=hard,pcf3",
        "--sweep",
        "samples=1",
        "--sweep",
        "bias=default",
        "-o",
        out_str.as_str(),
    ];
    let run = ashlight(&args);
    assert!(run.status.success(), "bench failed:\n{}", text(&run));
    assert!(text(&run).contains("[2/2]"), "no progress lines:\n{}", text(&run));

    let csv = std::fs::read_to_string(out.join("bench.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "scene,resolution,filter,samples,bias,gpu_ms_median,gpu_ms_p95,shadow_ms,frame_ms,flip_mean,flip_p99,rmse,share_over_2_255,pareto,cascades"
    );
    assert_eq!(lines.len(), 3, "{csv}");
    for (row, filter) in lines[1..].iter().zip(["hard", "pcf3"]) {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells.len(), 15, "{row}");
        assert_eq!(cells[14], "scene", "{row}");
        assert_eq!(&cells[..5], ["grazing", "256", filter, "1", "default"], "{row}");
        for cell in &cells[5..13] {
            let v: f64 = cell.parse().unwrap_or_else(|_| panic!("not a number: {cell} in {row}"));
            assert!(v.is_finite() && v >= 0.0, "{row}");
        }
        let gpu_ms: f64 = cells[5].parse().unwrap();
        assert!(gpu_ms > 0.0, "no GPU time measured: {row}");
        assert!(["true", "false"].contains(&cells[13]), "{row}");
    }
    // At least one of two points is always on the front.
    assert!(lines[1..].iter().any(|r| r.ends_with(",true,scene")), "{csv}");

    let md = std::fs::read_to_string(out.join("bench.md")).unwrap();
    assert!(md.contains("## grazing") && (md.contains("| pcf3 |") || md.contains("**pcf3**")), "{md}");
    assert!(md.contains("★"), "no Pareto row marked:\n{md}");
    let plot = image::open(out.join("plot-grazing.png")).expect("the plot is a PNG");
    assert!(plot.width() > 100 && plot.height() > 100);
    assert!(out.join("ref-grazing.exr").exists() && out.join("passes.csv").exists());

    // The reference is cached: a second run must not render it again.
    let again = ashlight(&args);
    assert!(again.status.success(), "second bench failed:\n{}", text(&again));
    assert!(text(&again).contains("reusing"), "reference was not reused:\n{}", text(&again));
    let _ = std::fs::remove_dir_all(&dir);
}

// A bad sweep must fail before any work, naming the axis and value.
#[test]
fn bench_rejects_bad_sweep() {
    let dir = scratch("bad");
    let out = dir.join("out");
    let run = ashlight(&["bench", "default", "--sweep", "filter=hard,pcf4", "-o", out.to_str().unwrap()]);
    assert!(!run.status.success());
    let message = text(&run);
    assert!(message.contains("filter") && message.contains("pcf4"), "{message}");
    assert!(!out.exists(), "output written despite the error");
    let _ = std::fs::remove_dir_all(&dir);
}

// `reference` must write a linear EXR of the asked size and refuse a bad extension before
// rendering; `compare` of an image with itself must report zero error in every metric.
#[test]
fn reference_and_compare_identical() {
    let dir = scratch("ref");
    let exr = dir.join("ref.exr");
    let grazing = scene("grazing.toml");
    let run = ashlight(&[
        "reference",
        grazing.as_str(),
        "-o",
        exr.to_str().unwrap(),
        "--width",
        "32",
        "--height",
        "24",
        "--spp",
        "1",
    ]);
    assert!(run.status.success(), "{}", text(&run));
    let (w, h, rgba) = ashlight::output::read_image_linear(&exr).unwrap();
    assert_eq!((w, h), (32, 24));
    assert!(rgba.iter().all(|v| v.is_finite()) && rgba.iter().any(|&v| v > 0.0));

    let bad = dir.join("ref.bmp");
    let run = ashlight(&["reference", grazing.as_str(), "-o", bad.to_str().unwrap()]);
    assert!(!run.status.success());
    assert!(text(&run).contains("ref.bmp"), "{}", text(&run));
    assert!(!bad.exists());

    let run = ashlight(&["compare", exr.to_str().unwrap(), exr.to_str().unwrap(), "--json"]);
    assert!(run.status.success(), "{}", text(&run));
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    for metric in ["rmse", "max_abs", "share_over_2_255", "flip_mean", "flip_p99"] {
        assert_eq!(json["all"][metric].as_f64(), Some(0.0), "{metric}: {json}");
    }
    let run = ashlight(&["compare", exr.to_str().unwrap(), exr.to_str().unwrap()]);
    assert!(run.status.success() && text(&run).contains("FLIP mean"), "{}", text(&run));
    let _ = std::fs::remove_dir_all(&dir);
}
