//! The stress suite (S20) from `ashlight::stress`, one test per case, on a validated device
//! (lavapipe in CI), and `ashlight stress` end to end. Each case renders at most 128×128; a case
//! fails on its property, on any NaN/Inf pixel, or on any validation message.

mod common;

use std::process::Command;

use common::gpu;

/// Runs the named case and fails with its message. If a case test fails, the renderer broke the
/// property the case names (see `ashlight::stress::cases` for each one's check).
fn run(name: &str) {
    let gpu = gpu();
    let case = ashlight::stress::case(name).expect("the case exists");
    let result = ashlight::stress::run_case(&gpu.device, &case);
    eprintln!("{name}: {:?} ({:.2} s)", result.outcome, result.seconds);
    if let Err(e) = &result.outcome {
        panic!("stress case {name} ({}): {e}", case.property);
    }
    gpu.assert_clean();
}

macro_rules! cases {
    ($($test:ident => $name:literal),* $(,)?) => {
        $(
            #[test]
            fn $test() {
                run($name);
            }
        )*

        // If this fails, a case was added to the library without a test here (or renamed).
        #[test]
        fn every_case_has_a_test() {
            let mut tested = vec![$($name),*];
            let mut all: Vec<&str> = ashlight::stress::cases().iter().map(|c| c.name).collect();
            tested.sort_unstable();
            all.sort_unstable();
            assert_eq!(tested, all);
        }
    };
}

cases! {
    grazing_light_89deg => "grazing-light-89deg",
    light_inside_closed_cube => "light-inside-closed-cube",
    light_on_surface => "light-on-surface",
    camera_inside_object => "camera-inside-object",
    degenerate_triangles => "degenerate-triangles",
    scale_1e6_and_1e_6 => "scale-1e6-and-1e-6",
    translation_1e4_to_1e6 => "translation-1e4-to-1e6",
    million_triangles => "million-triangles",
    shadowed_lights_64 => "64-shadowed-lights",
    shininess_0_1_1e4 => "shininess-0-1-1e4",
    alpha_0_and_1 => "alpha-0-and-1",
    hdr_light_colours => "hdr-light-colours",
}

// If this fails, `ashlight stress` does not run the suite to completion, exits non-zero although
// every case passes, or does not write its Markdown report.
#[test]
fn stress_command_passes_and_writes_the_report() {
    // The binary opens its own device: keep the GPU tests of this file out of its way.
    let _gpu = gpu();
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = Command::new(env!("CARGO_BIN_EXE_ashlight"))
        .args(["stress", "-o", "report.md"])
        .current_dir(dir.path())
        .env("RUST_LOG", "warn")
        .output()
        .expect("the ashlight binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "ashlight stress failed ({}):\n{stdout}\n{stderr}", out.status);
    let report = std::fs::read_to_string(dir.path().join("report.md")).expect("report.md was written");
    assert_eq!(report, stdout, "the report on stdout and in the file differ");
    for case in ashlight::stress::cases() {
        let row = report.lines().find(|l| l.starts_with(&format!("| {} |", case.name)));
        let row = row.unwrap_or_else(|| panic!("the report has no row for {}:\n{report}", case.name));
        assert!(row.contains("| pass |"), "{} did not pass: {row}", case.name);
    }
    assert!(report.contains("0 failed"), "{report}");
}
