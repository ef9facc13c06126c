//! Frame timing of a scene rendered headless: wall-clock frame times with frames in flight (the
//! throughput a viewer would see) and per-pass GPU times from timestamp queries (S22). Printed as
//! a table by `ashlight profile` and recorded in docs/PERF.md.

use std::fmt;
use std::sync::Arc;
use std::time::Instant;

use crate::render::headless::Headless;
use crate::scene::Scene;
use crate::vk::{Device, Result};

#[derive(Clone, Debug)]
pub struct ProfileOptions {
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    pub warmup: u32,
    pub frames: u32,
    /// Re-render the shadow maps every frame (what a scene with moving lights or casters costs).
    pub rerender_shadows: bool,
    /// Render opaque shadow layers in one layered pass (where supported).
    pub layered_shadows: bool,
}

/// Median and 95th percentile of a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    pub median: f64,
    pub p95: f64,
}

pub fn summarise(values: &[f64]) -> Summary {
    if values.is_empty() {
        return Summary { median: f64::NAN, p95: f64::NAN };
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    Summary { median: at(0.5), p95: at(0.95) }
}

#[derive(Clone, Debug)]
pub struct ProfileReport {
    pub device: String,
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    /// Wall-clock time between consecutive frame submissions, ms.
    pub frame_ms: Vec<f64>,
    /// GPU time per pass per frame, ms, in pass order.
    pub passes: Vec<(&'static str, Vec<f64>)>,
}

pub fn profile(device: &Arc<Device>, scene: &Scene, options: &ProfileOptions) -> Result<ProfileReport> {
    let mut headless = Headless::new(device, scene, options.width, options.height, options.samples)?;
    headless.renderer.cache_shadows = !options.rerender_shadows;
    if options.layered_shadows && !headless.renderer.set_layered_shadows(true) {
        log::warn!("layered shadow pass not supported here (needs shaderOutputLayer); using one pass per layer");
    }
    for _ in 0..options.warmup {
        headless.frame(scene, &scene.camera)?;
    }
    let mut frame_ms = Vec::with_capacity(options.frames as usize);
    // Keyed by name in order of first appearance: a cached pass (shadows) is absent from later frames.
    let mut passes: Vec<(&'static str, Vec<f64>)> = Vec::new();
    let mut last = Instant::now();
    for _ in 0..options.frames {
        let (_, times) = headless.frame(scene, &scene.camera)?;
        let now = Instant::now();
        frame_ms.push(now.duration_since(last).as_secs_f64() * 1e3);
        last = now;
        for t in &times {
            match passes.iter_mut().find(|p| p.0 == t.name) {
                Some(p) => p.1.push(t.ms),
                None => passes.push((t.name, vec![t.ms])),
            }
        }
    }
    headless.finish()?;
    Ok(ProfileReport {
        device: format!("{} ({})", device.info.name, device.info.driver),
        width: options.width,
        height: options.height,
        samples: headless.renderer.samples(),
        frame_ms,
        passes,
    })
}

impl fmt::Display for ProfileReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let frame = summarise(&self.frame_ms);
        writeln!(f, "device: {}", self.device)?;
        writeln!(f, "{}×{}, {} samples, {} frames", self.width, self.height, self.samples, self.frame_ms.len())?;
        writeln!(
            f,
            "frame time: median {:.3} ms ({:.1} fps), p95 {:.3} ms ({:.1} fps)",
            frame.median,
            1e3 / frame.median,
            frame.p95,
            1e3 / frame.p95
        )?;
        writeln!(f, "| pass | median ms | p95 ms |")?;
        writeln!(f, "|---|---:|---:|")?;
        for (name, values) in &self.passes {
            let s = summarise(values);
            writeln!(f, "| {name} | {:.3} | {:.3} |", s.median, s.p95)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, the reported median/p95 would not be what the numbers say.
    #[test]
    fn summary_of_known_values() {
        let v: Vec<f64> = (1..=101).map(f64::from).collect();
        let s = summarise(&v);
        assert_eq!(s.median, 51.0);
        assert_eq!(s.p95, 96.0);
        assert!(summarise(&[]).median.is_nan());
    }
}
