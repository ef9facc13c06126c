//! What the test suites share that the library itself does not use: where the external model
//! corpus is, and how a test that cannot run here says so. A skip prints its reason and lets the
//! test pass on a developer's machine; with `ASHLIGHT_NO_SKIPS=1` (which `.ci/run` sets, since CI
//! installs the corpus, Xvfb and lavapipe) the same skip fails the test, so a missing corpus or
//! display in CI cannot read as a pass.

use std::path::PathBuf;

/// The environment variable that turns every skip into a failure.
pub const NO_SKIPS: &str = "ASHLIGHT_NO_SKIPS";

/// Report that a test cannot run here: prints `skipped: {reason}`, or panics with it where
/// `ASHLIGHT_NO_SKIPS` is set to anything but `0` or empty.
pub fn skip(reason: &str) {
    if std::env::var(NO_SKIPS).is_ok_and(|v| !v.is_empty() && v != "0") {
        panic!("{NO_SKIPS} is set, so this test may not be skipped: {reason}");
    }
    eprintln!("skipped: {reason}");
}

/// `../shared/testdata/<sub>` beside the checkout, or `$ASHLIGHT_TESTDATA/<sub>`; `None` (after
/// `skip`) when that folder does not exist.
pub fn corpus(sub: &str) -> Option<PathBuf> {
    let root = std::env::var_os("ASHLIGHT_TESTDATA")
        .map_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/testdata")), PathBuf::from);
    let dir = root.join(sub);
    if dir.is_dir() {
        Some(dir)
    } else {
        skip(&format!("external corpus not found at {} (set ASHLIGHT_TESTDATA)", dir.display()));
        None
    }
}
