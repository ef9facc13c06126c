//! The viewer in a real window under Xvfb: it opens, renders frames, survives repeated resizes
//! (swapchain recreation) and exits cleanly with zero validation messages; the shadow-layer view
//! (`--shadow-layer N`, key M) is validation-clean and refuses a layer the scene lacks; the
//! benchmark mode (`--frames N`, `--camera-path orbit`, `--screenshot`) prints profile's table and
//! exits 0; a model opens directly. Skipped, with a message, only where xvfb-run is not installed
//! (a failure under ASHLIGHT_NO_SKIPS, as in CI).

use std::process::{Command, Output};

/// True where xvfb-run exists; otherwise prints why the test is skipped.
fn xvfb_available() -> bool {
    if Command::new("xvfb-run").arg("--help").output().is_err() {
        ashlight::testing::skip("xvfb-run not installed (apt-get install xvfb xauth)");
        return false;
    }
    true
}

/// Run `ashlight ARGS` in a fresh virtual X server, in `dir`.
fn run_in_xvfb(dir: &std::path::Path, args: &[&str]) -> Output {
    Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 640x480x24"])
        .arg(env!("CARGO_BIN_EXE_ashlight"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run xvfb-run")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The numbers of the `viewer: N frames, M swapchain recreations` summary line.
fn summary(out: &Output) -> Vec<u64> {
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert!(out.status.success(), "viewer failed:\nstdout: {stdout}\nstderr: {stderr}");
    let line = stdout.lines().find(|l| l.starts_with("viewer:")).unwrap_or_else(|| panic!("no summary: {stdout}"));
    line.split(|c: char| !c.is_ascii_digit()).filter_map(|s| s.parse().ok()).collect()
}

/// The default scene's depth-layer count, from `ashlight plan`'s "N opaque + M transparent depth".
fn default_depth_layers() -> u32 {
    let out = Command::new(env!("CARGO_BIN_EXE_ashlight")).arg("plan").output().expect("run ashlight plan");
    let stdout = text(&out.stdout);
    let line =
        stdout.lines().find(|l| l.starts_with("shadow layers:")).unwrap_or_else(|| panic!("no layers: {stdout}"));
    let numbers: Vec<u32> = line.split(|c: char| !c.is_ascii_digit()).filter_map(|s| s.parse().ok()).collect();
    match numbers[..] {
        [opaque, transparent, ..] => opaque + transparent,
        _ => panic!("unexpected plan line: {line}"),
    }
}

// If this fails, the windowed path (surface, swapchain, present pass, recreation on resize) is
// broken or not validation-clean.
#[test]
fn viewer_opens_renders_resizes_and_exits() {
    if !xvfb_available() {
        return;
    }
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = run_in_xvfb(
        dir.path(),
        &["--validate", "view", "--width", "160", "--height", "120", "--frames", "60", "--resize-every", "10"],
    );
    let numbers = summary(&out);
    assert_eq!(numbers.first(), Some(&60), "frames presented: {numbers:?}");
    assert!(numbers.get(1).is_some_and(|&n| n >= 3), "swapchain recreated on resize: {numbers:?}");
}

// If this fails, the shadow-layer view (the present pass's second pipeline sampling the depth
// array) is broken, not validation-clean (a missing barrier, a wrong layout, an unwritten
// descriptor), or does not name the layer it shows; the first and the last depth layer (a
// transparent-depth layer in the default scene) are both checked, the second through resizes.
#[test]
fn shadow_layer_view_is_validation_clean() {
    if !xvfb_available() {
        return;
    }
    let layers = default_depth_layers();
    assert!(layers >= 2, "the default scene has {layers} depth layers; the test wants a first and a last");
    let dir = tempfile::tempdir().expect("a temporary folder");
    for (layer, resize) in [(0, None), (layers - 1, Some("7"))] {
        let layer = layer.to_string();
        let mut args = vec!["--validate", "view", "--width", "160", "--height", "120", "--frames", "30"];
        args.extend(["--shadow-layer", &layer]);
        if let Some(k) = resize {
            args.extend(["--resize-every", k]);
        }
        let out = run_in_xvfb(dir.path(), &args);
        assert_eq!(summary(&out).first(), Some(&30), "frames presented with --shadow-layer {layer}");
        let stdout = text(&out.stdout);
        let named = format!("shadow layer view: shadow layer {layer} of {layers}: light ");
        assert!(stdout.contains(&named), "the layer is not named ({named:?}):\n{stdout}");
    }
}

// If this fails, a layer the scene does not have opens a window anyway, crashes, or fails without
// saying how many layers there are; a scene without shadow layers must say it has none.
#[test]
fn shadow_layer_out_of_range_is_refused() {
    if !xvfb_available() {
        return;
    }
    let layers = default_depth_layers();
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = run_in_xvfb(dir.path(), &["--validate", "view", "--shadow-layer", "999", "--frames", "5"]);
    let stderr = text(&out.stderr);
    assert!(!out.status.success(), "--shadow-layer 999 succeeded:\n{stderr}");
    assert!(!stderr.contains("panicked"), "panicked:\n{stderr}");
    let expected = format!(
        "error: --shadow-layer 999: the scene has {layers} shadow depth layer(s), numbered 0 to {}",
        layers - 1
    );
    assert!(stderr.contains(&expected), "stderr lacks {expected:?}:\n{stderr}");
    assert!(!text(&out.stdout).contains("viewer:"), "a window was opened anyway");

    let scene = "[camera]\nposition = [0.0, 2.0, 6.0]\n\n[[lights]]\ntype = \"point\"\nposition = [1.0, 3.0, 1.0]\n\
                 cast_shadows = false\n\n[[objects]]\nprimitive = \"cube\"\n";
    std::fs::write(dir.path().join("scene.toml"), scene).expect("the scene is written");
    let out = run_in_xvfb(dir.path(), &["--validate", "view", "scene.toml", "--shadow-layer", "0", "--frames", "5"]);
    let stderr = text(&out.stderr);
    assert!(!out.status.success(), "--shadow-layer 0 without shadow layers succeeded:\n{stderr}");
    assert!(stderr.contains("error: --shadow-layer 0: the scene has no shadow layers"), "stderr:\n{stderr}");
}

/// The rows of a `| pass | median ms | p95 ms |` table, as (pass, median, p95).
fn pass_rows(stdout: &str) -> Vec<(String, f64, f64)> {
    let table = stdout.lines().skip_while(|l| !l.starts_with("| pass | median ms | p95 ms |")).skip(2);
    table
        .take_while(|l| l.starts_with("| "))
        .filter_map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            match cells[..] {
                [name, median, p95] => Some((name.to_owned(), median.parse().ok()?, p95.parse().ok()?)),
                _ => None,
            }
        })
        .collect()
}

// If this fails, `view --frames 200` (the benchmark run, on the default scene) does not
// render its frames continuously and exit 0, or does not print `ashlight profile`'s table: the
// frame time line and a median and p95 GPU time for each pass the frame records.
#[test]
fn benchmark_mode_prints_the_profile_table() {
    if !xvfb_available() {
        return;
    }
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = run_in_xvfb(dir.path(), &["--validate", "view", "--width", "160", "--height", "120", "--frames", "200"]);
    assert_eq!(summary(&out).first(), Some(&200), "frames presented");
    let stdout = text(&out.stdout);
    assert!(stdout.contains("160×120, 4 samples, 200 frames in the viewer"), "{stdout}");
    let frame = stdout.lines().find(|l| l.starts_with("frame time: median ")).unwrap_or_else(|| panic!("{stdout}"));
    assert!(frame.contains(" ms (") && frame.contains("p95 "), "{frame}");
    let rows = pass_rows(&stdout);
    let names: Vec<&str> = rows.iter().map(|r| r.0.as_str()).collect();
    for pass in ["opaque", "transparent", "resolve", "present"] {
        assert!(names.contains(&pass), "no `{pass}` row in:\n{stdout}");
    }
    assert!(rows.iter().all(|(_, median, p95)| median.is_finite() && *median >= 0.0 && p95 >= median), "{stdout}");
    assert!(stdout.contains("CPU submit → fence: median "), "{stdout}");
}

// If this fails, the orbit path or `--screenshot` is broken: the run must go round the scene
// (validation-clean) and write the last frame as a PNG of the window's size; `--camera-path`
// without `--frames` must be refused, since the orbit's length is the run's.
#[test]
fn orbit_and_screenshot_write_the_last_frame() {
    if !xvfb_available() {
        return;
    }
    let dir = tempfile::tempdir().expect("a temporary folder");
    let args = ["--validate", "view", "--width", "96", "--height", "64", "--frames", "24", "--camera-path", "orbit"];
    let out = run_in_xvfb(dir.path(), &[&args[..], &["--screenshot", "last.png"]].concat());
    assert_eq!(summary(&out).first(), Some(&24));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("camera orbiting the scene centre"), "{stdout}");
    assert!(stdout.contains("screenshot of the last frame written to last.png"), "{stdout}");
    let shot = image::open(dir.path().join("last.png")).expect("a PNG");
    assert_eq!((shot.width(), shot.height()), (96, 64));

    let out = run_in_xvfb(dir.path(), &["view", "--camera-path", "orbit"]);
    assert!(!out.status.success(), "--camera-path without --frames was accepted");
    assert!(text(&out.stderr).contains("--frames"), "{}", text(&out.stderr));
}

// If this fails, `ashlight view MODEL.obj` does not open the model the way `render` does (the
// scene made for it: framed, lit, on a ground), or is not validation-clean in a window.
#[test]
fn a_model_opens_in_the_viewer() {
    if !xvfb_available() {
        return;
    }
    let dir = tempfile::tempdir().expect("a temporary folder");
    let obj = "v -1 0 0\nv 1 0 0\nv 0 1.5 0\nv 0 0 -1\nf 1 2 3\nf 2 4 3\nf 4 1 3\n";
    std::fs::write(dir.path().join("tent.obj"), obj).expect("the model is written");
    let out = run_in_xvfb(
        dir.path(),
        &["--validate", "view", "tent.obj", "--width", "96", "--height", "64", "--frames", "5"],
    );
    assert_eq!(summary(&out).first(), Some(&5));
}
