//! The viewer in a real window under Xvfb: it opens, renders frames, survives repeated resizes
//! (swapchain recreation) and exits cleanly with zero validation messages. Skipped, with a
//! message, only where xvfb-run is not installed.

use std::process::Command;

// If this fails, the windowed path (surface, swapchain, present pass, recreation on resize) is
// broken or not validation-clean.
#[test]
fn viewer_opens_renders_resizes_and_exits() {
    if Command::new("xvfb-run").arg("--help").output().is_err() {
        eprintln!("skipped: xvfb-run not installed (apt-get install xvfb xauth)");
        return;
    }
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 640x480x24"])
        .arg(env!("CARGO_BIN_EXE_ashlight"))
        .args(["--validate", "view", "--width", "160", "--height", "120", "--frames", "60", "--resize-every", "10"])
        .output()
        .expect("run xvfb-run");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "viewer failed:\nstdout: {stdout}\nstderr: {stderr}");
    let line = stdout.lines().find(|l| l.starts_with("viewer:")).unwrap_or_else(|| panic!("no summary: {stdout}"));
    let numbers: Vec<u64> = line.split(|c: char| !c.is_ascii_digit()).filter_map(|s| s.parse().ok()).collect();
    assert_eq!(numbers.first(), Some(&60), "frames presented: {line}");
    assert!(numbers.get(1).is_some_and(|&n| n >= 3), "swapchain recreated on resize: {line}");
}
