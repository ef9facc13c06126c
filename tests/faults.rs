//! Faults (S23) through the `ashlight` binary: no Vulkan driver, no such device, a shadow-map
//! array over the device's memory or layer limit, a lost device (injected with
//! ASHLIGHT_FAULT=device-lost, docs/RELIABILITY.md) and a render interrupted by SIGINT/SIGTERM.
//! Each must end with a clear message (or the signal) and a non-zero exit, never hang, and leave
//! neither the output file nor a temporary file behind.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use tempfile::TempDir;

/// Runs `ashlight` in `dir` with `envs`, validation forced off; killed after 60 s (a hang).
fn ashlight(dir: &Path, args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ashlight"))
        .args(args)
        .current_dir(dir)
        .env_remove("ASHLIGHT_VALIDATION")
        .env_remove("ASHLIGHT_FAULT")
        .env("RUST_LOG", "warn")
        .envs(envs.iter().copied())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the ashlight binary runs");
    let start = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("ashlight {args:?} hung (killed after 60 s)");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("the folder can be listed")
        .map(|e| e.expect("an entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Exit code 1, a last line `error: …` containing every needle, no panic, no out.png and no
/// temporary file in `dir`. Returns stderr. (With validation on, as `ashlight stress` runs, the
/// loader's own complaints are logged before the error.)
fn assert_clean_failure(dir: &Path, out: &Output, needles: &[&str]) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "expected exit code 1:\n{stderr}");
    assert!(!stderr.contains("panicked"), "panicked:\n{stderr}");
    let last = stderr.lines().last().unwrap_or_default();
    assert!(last.starts_with("error: "), "the last line must start with `error: `:\n{stderr}");
    for needle in needles {
        assert!(last.contains(needle), "the error lacks {needle:?}:\n{stderr}");
    }
    let names = entries(dir);
    assert!(!names.iter().any(|n| n == "out.png"), "a failed run wrote out.png: {names:?}");
    assert!(!names.iter().any(|n| n.contains(".tmp-")), "a failed run left a temporary file: {names:?}");
    stderr
}

/// A ground, a cube and `lights` shadowing point lights around it (each needs 6 layers).
fn ring_of_lights(lights: usize, resolution: u32) -> TempDir {
    ring_of_lights_with(lights, resolution, "")
}

/// `ring_of_lights` with more `[scene.shadows]` lines.
fn ring_of_lights_with(lights: usize, resolution: u32, shadows: &str) -> TempDir {
    let mut scene = format!(
        "[scene.shadows]\nresolution = {resolution}\n{shadows}\n[camera]\nposition = [0.0, 6.0, 8.0]\n\n\
         [[objects]]\nprimitive = \"plane\"\nscale = [40.0, 1.0, 40.0]\n\n\
         [[objects]]\nprimitive = \"cube\"\nposition = [0.0, 0.5, 0.0]\n"
    );
    for i in 0..lights {
        let a = std::f64::consts::TAU * i as f64 / lights as f64;
        scene.push_str(&format!(
            "\n[[lights]]\ntype = \"point\"\nposition = [{:.3}, 2.0, {:.3}]\ncast_shadows = true\n",
            3.0 * a.cos(),
            3.0 * a.sin()
        ));
    }
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.toml"), scene).expect("scene written");
    dir
}

// If this fails, a machine without a Vulkan driver gets a confusing failure from `ashlight stress`
// (tests/cli.rs checks `info` and `render` the same way).
#[test]
fn no_vulkan_driver_fails_the_stress_command_clearly() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = ashlight(
        dir.path(),
        &["stress", "-o", "out.png"],
        &[("VK_ICD_FILENAMES", "/nonexistent/icd.json"), ("VK_DRIVER_FILES", "/nonexistent/icd.json")],
    );
    assert_clean_failure(dir.path(), &out, &["no Vulkan driver", "mesa-vulkan-drivers"]);
}

// If this fails, asking for a device that does not exist panics or picks another one silently.
#[test]
fn device_index_out_of_range_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out =
        ashlight(dir.path(), &["render", "-o", "out.png", "--width", "32", "--height", "32", "--device", "99"], &[]);
    assert_clean_failure(dir.path(), &out, &["device index 99 out of range", "device(s) found", "ashlight info"]);
}

// If this fails, a shadow array far over its budget (128 point lights × 6 layers at 8192², 192
// GiB of depth, within a scene budget of 64 MiB) is refused, crashes or eats the machine's
// memory instead of rendering within the budget: every layer lowered to 256² first, then the
// least important lights' shadows dropped, and a warning that names both.
#[test]
fn shadow_array_over_its_budget_renders_within_it() {
    let dir = ring_of_lights_with(128, 8192, "max_memory_mib = 64\n");
    let out = ashlight(dir.path(), &["render", "scene.toml", "-o", "out.png", "--width", "32", "--height", "32"], &[]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("lowered from 8192² to 256²") && stderr.contains("lost their shadow"), "{stderr}");
    assert!(stderr.contains("\"\"") || stderr.contains("light(s) lost"), "{stderr}");
    let plan = ashlight(dir.path(), &["plan", "scene.toml"], &[]);
    let printed = String::from_utf8_lossy(&plan.stdout).into_owned();
    assert!(printed.contains("shadow budget:") && printed.contains("resolution lowered from 8192²"), "{printed}");
}

// If this fails, a scene whose single shadowed light cannot fit its budget even at the lowest
// resolution renders over it, or fails without saying which limit: one point light at 8192²
// within 1 MiB (six layers of 256² are 1.5 MiB) is refused, naming the budget.
#[test]
fn one_light_over_the_budget_is_refused() {
    let dir = ring_of_lights_with(1, 8192, "max_memory_mib = 1\n");
    let out = ashlight(dir.path(), &["render", "scene.toml", "-o", "out.png", "--width", "32", "--height", "32"], &[]);
    assert_clean_failure(dir.path(), &out, &["exceed the shadow budget", "1 MiB", "max_memory_mib"]);
}

// If this fails, more shadow layers than the device allows (400 point lights: 2400 layers, over
// the 2048 of maxImageArrayLayers and the 372 light views the shaders' uniform block holds)
// reach vkCreateImage (invalid usage) or overflow the block, or are refused, instead of the
// least important lights losing their shadows with a warning naming them (62 lights keep theirs).
#[test]
fn shadow_layers_over_the_device_limit_drop_the_least_important() {
    let dir = ring_of_lights(400, 64);
    let out = ashlight(dir.path(), &["render", "scene.toml", "-o", "out.png", "--width", "32", "--height", "32"], &[]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("338 light(s) lost their shadow"), "{stderr}");
}

// If this fails, a lost device (injected at queue submission) panics, hangs waiting on a fence
// that never signals, writes a file, or gives no advice.
#[test]
fn lost_device_says_what_to_do() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = ashlight(
        dir.path(),
        &["render", "-o", "out.png", "--width", "32", "--height", "32"],
        &[("ASHLIGHT_FAULT", "device-lost")],
    );
    let stderr = assert_clean_failure(
        dir.path(),
        &out,
        &["GPU device was lost", "vkQueueSubmit", "Nothing was written", "Run again", "--validate", "driver"],
    );
    eprintln!("{stderr}");
}

/// Starts a 4096×4096 render, waits until the device is up (its log line) and a little longer,
/// sends `signal`, and checks the process ended by it promptly, leaving no file behind.
fn interrupt_render(signal: &str, number: i32) {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().expect("tempdir");
    let mut child = Command::new(env!("CARGO_BIN_EXE_ashlight"))
        .args(["render", "-o", "out.png", "--width", "4096", "--height", "4096"])
        .current_dir(dir.path())
        .env_remove("ASHLIGHT_VALIDATION")
        .env_remove("ASHLIGHT_FAULT")
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the ashlight binary runs");
    let stderr = child.stderr.take().expect("stderr");
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains("using ") {
                let _ = tx.send(());
            }
        }
    });
    rx.recv_timeout(Duration::from_secs(30)).expect("the device came up");
    // The device exists; the scene upload and the render follow (seconds at this size).
    std::thread::sleep(Duration::from_millis(700));
    assert!(child.try_wait().expect("wait").is_none(), "the render finished before it could be interrupted");
    let pid = child.id().to_string();
    let sent = Command::new("kill").args([signal, pid.as_str()]).status().expect("kill runs");
    assert!(sent.success(), "kill {signal} {pid} failed");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if start.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("ashlight did not end within 20 s of {signal}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(!status.success(), "an interrupted render exited 0");
    assert_eq!(status.signal(), Some(number), "ended by {status}, not by {signal}");
    assert_eq!(entries(dir.path()), Vec::<String>::new(), "an interrupted render left files");
    eprintln!("{signal}: ended after {:?} with {status}, no files", start.elapsed());
}

// If this fails, Ctrl-C (SIGINT) or a service stop (SIGTERM) during a long render leaves a
// partial output or a temporary file, or the process ignores the signal.
#[test]
fn interrupted_render_leaves_no_file() {
    interrupt_render("-INT", 2);
    interrupt_render("-TERM", 15);
}
