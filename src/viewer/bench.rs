//! What the viewer measures: each finished frame's cost (CPU from submission to its fence, and its
//! GPU pass times from the viewer's own timestamp queries), shown in the title; and the benchmark
//! mode of `ashlight view --frames N`: N frames rendered back to back, optionally along a camera
//! path, then the frame times and per-pass GPU times in `ashlight profile`'s table
//! (`profile::write_timing_table`). Pure values and arithmetic, testable without a window.

use std::fmt::Write as _;
use std::time::Instant;

use glam::Vec3;

use crate::profile::{add_pass_times, summarise, write_timing_table};
use crate::scene::Camera;
use crate::vk::query::PassTime;

/// A camera path for benchmark runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraPath {
    /// Once round the scene's centre (the centre of its bounding box) over the run, about the
    /// vertical axis, keeping the scene camera's height above the centre and horizontal
    /// distance from it, looking at the centre. Frame i of N is at i/N of the turn.
    Orbit,
}

/// The camera for frame `frame` of `frames` on `path`, starting from `start`.
pub fn camera_on_path(path: CameraPath, start: &Camera, centre: Vec3, frame: u64, frames: u64) -> Camera {
    match path {
        CameraPath::Orbit => {
            let offset = start.position - centre;
            let span = offset.length().max(1e-3);
            // Never straight above the centre, where looking at it leaves no roll defined.
            let radius = Vec3::new(offset.x, 0.0, offset.z).length().max(0.25 * span);
            let turn = frame as f32 / frames.max(1) as f32 * std::f32::consts::TAU;
            let angle = offset.x.atan2(offset.z) + turn;
            let position = centre + Vec3::new(radius * angle.sin(), offset.y, radius * angle.cos());
            Camera { position, target: centre, up: Vec3::Y, ..*start }
        }
    }
}

/// What one finished frame cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameCost {
    /// From the end of recording (just before submission) to when the CPU saw the frame's fence
    /// signalled: at once where the viewer was idle, else when the frame ring next needed the
    /// slot (an upper bound while the CPU is the slower side).
    pub cpu_ms: f64,
    /// The frame's GPU passes (empty without timestamp queries).
    pub passes: Vec<PassTime>,
}

impl FrameCost {
    pub fn new(submitted: Instant, passes: Vec<PassTime>) -> Self {
        Self { cpu_ms: submitted.elapsed().as_secs_f64() * 1e3, passes }
    }

    /// The title's figure: the cost, then each pass.
    pub fn title(&self) -> String {
        let gpu: Vec<String> = self.passes.iter().map(|p| format!("{} {:.2}", p.name, p.ms)).collect();
        let total: f64 = self.passes.iter().map(|p| p.ms).sum();
        let gpu = if gpu.is_empty() { "no timestamps".into() } else { format!("{total:.2} ({})", gpu.join(", ")) };
        format!("last frame {:.2} ms CPU submit→fence | GPU ms {gpu}", self.cpu_ms)
    }
}

/// A benchmark run's measurements.
#[derive(Clone, Debug, Default)]
pub struct BenchRecord {
    /// Time between consecutive presented frames, ms.
    frame_ms: Vec<f64>,
    last_present: Option<Instant>,
    cpu_ms: Vec<f64>,
    passes: Vec<(&'static str, Vec<f64>)>,
    shadow_total_ms: Vec<f64>,
}

impl BenchRecord {
    /// A frame was presented now.
    pub fn presented(&mut self, now: Instant) {
        if let Some(last) = self.last_present.replace(now) {
            self.frame_ms.push(now.duration_since(last).as_secs_f64() * 1e3);
        }
    }

    pub fn add(&mut self, cost: &FrameCost) {
        self.cpu_ms.push(cost.cpu_ms);
        add_pass_times(&mut self.passes, &mut self.shadow_total_ms, &cost.passes);
    }

    /// The report `view --frames N` prints: `ashlight profile`'s table, with the frames'
    /// CPU cost (submission to fence) as one more line.
    pub fn report(&self, device: &str, width: u32, height: u32, samples: u32, path: Option<CameraPath>) -> String {
        let mut out = String::new();
        let along = match path {
            Some(CameraPath::Orbit) => ", camera orbiting the scene centre",
            None => "",
        };
        let frames = self.frame_ms.len() + usize::from(self.last_present.is_some());
        // Writing to a String cannot fail.
        let _ = writeln!(out, "device: {device}");
        let _ = writeln!(out, "{width}×{height}, {samples} samples, {frames} frames in the viewer{along}");
        let _ = write_timing_table(&mut out, &self.frame_ms, &self.passes, &self.shadow_total_ms);
        let cpu = summarise(&self.cpu_ms);
        let _ = writeln!(
            out,
            "CPU submit → fence: median {:.3} ms, p95 {:.3} ms ({} frames)",
            cpu.median,
            cpu.p95,
            self.cpu_ms.len()
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, the documented orbit is not what runs: it must start at the scene camera,
    // keep its height and distance, look at the centre, and come back round after N frames.
    #[test]
    fn orbit_starts_at_the_camera_and_goes_once_round() {
        let start = Camera { position: Vec3::new(4.0, 3.0, 0.0), target: Vec3::ZERO, ..Camera::default() };
        let centre = Vec3::new(0.0, 1.0, 0.0);
        let at = |i| camera_on_path(CameraPath::Orbit, &start, centre, i, 8);
        assert!((at(0).position - start.position).length() < 1e-5);
        assert!((at(8).position - start.position).length() < 1e-4);
        let quarter = at(2).position;
        assert!((quarter - Vec3::new(0.0, 3.0, -4.0)).length() < 1e-4, "{quarter}");
        for i in 0..8 {
            let c = at(i);
            assert_eq!(c.target, centre);
            assert!((c.position.y - 3.0).abs() < 1e-6);
            let d = c.position - centre;
            assert!((Vec3::new(d.x, 0.0, d.z).length() - 4.0).abs() < 1e-4, "{d}");
        }
    }

    // If this fails, the benchmark's table is not profile's (median, p95 per pass), or frames
    // are miscounted.
    #[test]
    fn the_report_is_profiles_table() {
        let mut record = BenchRecord::default();
        let t0 = Instant::now();
        for i in 0..3u64 {
            record.presented(t0 + std::time::Duration::from_millis(10 * i));
            let pass = |name, ms| PassTime { name, ms, start_ms: 0.0 };
            record.add(&FrameCost { cpu_ms: 5.0, passes: vec![pass("shadows: point", 1.0), pass("opaque", 2.0)] });
        }
        let text = record.report("test", 160, 120, 4, Some(CameraPath::Orbit));
        assert!(text.contains("3 frames in the viewer, camera orbiting"), "{text}");
        assert!(text.contains("frame time: median 10.000 ms"), "{text}");
        assert!(text.contains("| opaque | 2.000 | 2.000 |"), "{text}");
        assert!(text.contains("| shadows (total) | 1.000 | 1.000 |"), "{text}");
        assert!(text.contains("CPU submit → fence: median 5.000 ms"), "{text}");
    }
}
