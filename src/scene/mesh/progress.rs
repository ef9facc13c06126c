//! Progress of loading a large OBJ file: a bar over the loader's stages on stderr (drawn only
//! when stderr is a terminal; indicatif hides it otherwise) and, at the end, each stage's time in
//! the log (`RUST_LOG=info`). Files under `PROGRESS_BYTES` load without either: they take well
//! under a second.

use std::path::Path;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// Files at least this large show the bar (about a million triangles of OBJ text).
pub const PROGRESS_BYTES: usize = 32 << 20;

/// The loader's stages, in order (`LoadProgress::stage`).
const STAGES: [&str; 5] = ["scanning", "reading with tobj", "welding positions", "normals", "vertices"];

pub(super) struct LoadProgress {
    bar: Option<ProgressBar>,
    file: String,
    times: Vec<(&'static str, Duration)>,
    started: Instant,
}

impl LoadProgress {
    /// Progress for `file` of `bytes` bytes: silent under `PROGRESS_BYTES`.
    pub(super) fn new(file: &Path, bytes: usize) -> Self {
        let bar = (bytes >= PROGRESS_BYTES).then(|| {
            let b = ProgressBar::new(STAGES.len() as u64);
            if let Ok(style) = ProgressStyle::with_template("{prefix} {bar:30} {pos}/{len} {msg} ({elapsed})") {
                b.set_style(style);
            }
            b.set_prefix(format!("loading {} ({} MiB)", file.display(), bytes >> 20));
            b
        });
        Self { bar, file: file.display().to_string(), times: Vec::new(), started: Instant::now() }
    }

    /// Stage `k` of `STAGES` begins (the one before it has ended).
    pub(super) fn stage(&mut self, k: usize) {
        self.end_stage();
        if let Some(b) = &self.bar {
            b.set_position(k as u64);
            b.set_message(STAGES.get(k).copied().unwrap_or(""));
        }
        self.times.push((STAGES.get(k).copied().unwrap_or("?"), Duration::ZERO));
        self.started = Instant::now();
    }

    fn end_stage(&mut self) {
        if let Some(last) = self.times.last_mut() {
            last.1 = self.started.elapsed();
        }
    }

    /// The load is over: clear the bar and log the stages' times for a large file. (A load that
    /// fails drops the progress instead, which clears the bar: `Drop`.)
    pub(super) fn finish(mut self) {
        self.end_stage();
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
            let stages: Vec<String> =
                self.times.iter().map(|(name, t)| format!("{name} {:.1} s", t.as_secs_f64())).collect();
            log::info!("loaded {}: {}", self.file, stages.join(", "));
        }
    }
}

impl Drop for LoadProgress {
    /// A failed load's bar is cleared, so its error is not printed beside a half-drawn bar.
    fn drop(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}
