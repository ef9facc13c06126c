//! `ashlight render --visibility`, `ashlight reference --visibility` and `ashlight compare
//! --shadow` end to end through the real binary (S18): the GPU's and the reference's shadow
//! visibility of one light, and the shadow-specific error between them. Needs a Vulkan driver
//! (lavapipe in CI) and the validation layer (the GPU runs use `--validate`). Bad input must
//! exit 1 with a clear message and write nothing.

use std::path::Path;
use std::process::{Command, Output};

use tempfile::TempDir;

fn ashlight(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ashlight"))
        .args(args)
        .current_dir(dir)
        .env_remove("ASHLIGHT_VALIDATION")
        .output()
        .expect("the ashlight binary runs")
}

fn text(out: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr))
}

fn scene(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench").join(name).to_string_lossy().into_owned()
}

/// Exit code 1, an `error: ` line containing every needle, no panic, and no `file` in `dir`.
fn assert_clean_failure(dir: &Path, out: &Output, file: &str, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "expected exit code 1:\n{}", text(out));
    assert!(!stderr.contains("panicked"), "panicked:\n{stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "stderr lacks {needle:?}:\n{stderr}");
    }
    assert!(!dir.join(file).exists(), "a failed run wrote {file}");
}

// The three commands chained: both visibility images have the asked size and the documented
// channels (GPU blue = inside the frustum, reference blue = measured), and `compare --shadow`
// reports every class in JSON and as text. If this fails, the visibility outputs or the shadow
// report are not what docs/ACCURACY.md says.
#[test]
fn gpu_and_reference_visibility_compare() {
    let dir = TempDir::new().expect("a temporary folder");
    let d = dir.path();
    let grazing = scene("grazing.toml");
    let size = ["--width", "64", "--height", "36"];
    let mut args = vec!["--validate", "render", grazing.as_str(), "--visibility", "0", "-o", "gpu.png"];
    args.extend(size);
    let run = ashlight(d, &args);
    assert!(run.status.success(), "render --visibility failed:\n{}", text(&run));
    let mut args = vec!["reference", grazing.as_str(), "--visibility", "0", "-o", "ref.exr"];
    args.extend(size);
    let run = ashlight(d, &args);
    assert!(run.status.success(), "reference --visibility failed:\n{}", text(&run));

    let (w, h, gpu) = ashlight::output::read_image_linear(&d.join("gpu.png")).expect("gpu.png");
    assert_eq!((w, h), (64, 36));
    let (w, h, reference) = ashlight::output::read_image_linear(&d.join("ref.exr")).expect("ref.exr");
    assert_eq!((w, h), (64, 36));
    // The low sun covers the whole ground: most pixels are inside its frustum and measured.
    let inside = gpu.chunks_exact(4).filter(|p| p[2] > 0.5).count();
    let measured = reference.chunks_exact(4).filter(|p| p[2] > 0.5).count();
    assert!(inside > 64 * 36 / 2 && measured > 64 * 36 / 2, "inside {inside}, measured {measured}");
    // Its long shadows are in both.
    assert!(gpu.chunks_exact(4).any(|p| p[0] > 0.5) && reference.chunks_exact(4).any(|p| p[0] > 0.5));

    let run = ashlight(d, &["compare", "--shadow", "gpu.png", "ref.exr", "--json"]);
    assert!(run.status.success(), "{}", text(&run));
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).expect("JSON");
    for key in ["wrongly_shadowed_share", "wrongly_lit_share", "penumbra_mean_error"] {
        let v = json[key].as_f64().unwrap_or_else(|| panic!("{key} missing: {json}"));
        assert!((0.0..=1.0).contains(&v), "{key} = {v}");
    }
    assert_eq!(json["pixels"].as_u64(), Some(measured as u64), "{json}");
    // Default settings on this scene: well under 1 % of the pixels in either wrong class.
    assert!(json["wrongly_shadowed_share"].as_f64().unwrap() < 0.01, "{json}");
    assert!(json["wrongly_lit_share"].as_f64().unwrap() < 0.01, "{json}");
    let run = ashlight(d, &["compare", "--shadow", "gpu.png", "ref.exr"]);
    assert!(run.status.success(), "{}", text(&run));
    for needle in ["acne", "leaking", "penumbra"] {
        assert!(text(&run).contains(needle), "{}", text(&run));
    }
}

// A light index past the end, a light without shadows, and images of different sizes must each
// fail with a message saying what is wrong, before anything is written.
#[test]
fn bad_visibility_input_fails_cleanly() {
    let dir = TempDir::new().expect("a temporary folder");
    let d = dir.path();
    let grazing = scene("grazing.toml");
    let coloured = scene("coloured-shadow.toml");
    let size = ["--width", "32", "--height", "16"];

    for command in ["render", "reference"] {
        let mut args = vec![command, grazing.as_str(), "--visibility", "2", "-o", "out.png"];
        args.extend(size);
        let out = ashlight(d, &args);
        assert_clean_failure(d, &out, "out.png", &["--visibility 2", "2 light(s)"]);
        // coloured-shadow's light 1 (`fill`) casts no shadow.
        let mut args = vec![command, coloured.as_str(), "--visibility", "1", "-o", "out.png"];
        args.extend(size);
        let out = ashlight(d, &args);
        assert_clean_failure(d, &out, "out.png", &["fill", "cast_shadows = false"]);
    }
    // A bad output name is refused before any rendering.
    let mut args = vec!["reference", grazing.as_str(), "--visibility", "0", "-o", "out.bmp"];
    args.extend(size);
    assert_clean_failure(d, &ashlight(d, &args), "out.bmp", &["out.bmp"]);

    let mut args = vec!["reference", grazing.as_str(), "--visibility", "0", "-o", "a.exr"];
    args.extend(size);
    assert!(ashlight(d, &args).status.success());
    let args = ["reference", grazing.as_str(), "--visibility", "0", "-o", "b.exr", "--width", "16", "--height", "16"];
    assert!(ashlight(d, &args).status.success());
    let out = ashlight(d, &["compare", "--shadow", "a.exr", "b.exr"]);
    assert_clean_failure(d, &out, "none", &["a.exr is 32×16", "b.exr is 16×16"]);
    // An ordinary image has no measured pixels in its blue channel.
    let black: Vec<f32> = (0..32 * 16).flat_map(|_| [0.0, 0.0, 0.0, 1.0]).collect();
    ashlight::output::write_image(&d.join("black.exr"), 32, 16, &black).expect("write");
    let out = ashlight(d, &["compare", "--shadow", "a.exr", "black.exr"]);
    assert_clean_failure(d, &out, "none", &["black.exr", "no pixel as measured"]);
    // --shadow does not take --diff or --mask.
    let out = ashlight(d, &["compare", "--shadow", "a.exr", "a.exr", "--diff", "heat.png"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(!d.join("heat.png").exists());
}
