//! What a bench run measured, as plain values: the options it ran with, each sweep point's
//! times and error, and the whole run. Written by `run` (the driver), read by `report` and `plot`,
//! so neither of those depends on the driver.

use std::path::PathBuf;

use super::metrics::ImageMetrics;
use super::sweep::SweepPoint;
use crate::profile::Summary;

/// How `run_bench` measures.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchOptions {
    pub width: u32,
    pub height: u32,
    /// Timed frames per point (the issue asks for at least 50).
    pub frames: u32,
    /// Untimed frames per point before timing.
    pub warmup: u32,
    /// Samples per pixel of the CPU reference.
    pub spp: u32,
    /// Folder for every output file (created if missing).
    pub out_dir: PathBuf,
    /// Also write each point's GPU image as `gpu-<scene>-<point>.png`.
    pub save_images: bool,
}

impl BenchOptions {
    /// The image size a sweep uses unless told otherwise: 256×256 on a CPU device such as
    /// lavapipe (which renders on the same cores as the reference, so it is kept small), else
    /// 1280×720.
    pub fn default_size(device: &crate::vk::Device) -> (u32, u32) {
        if device.info.device_type == ash::vk::PhysicalDeviceType::CPU { (256, 256) } else { (1280, 720) }
    }
}

/// Median and 95th percentile of one pass's GPU time over the measured frames (the shader
/// invocation counts of a pass are `vk::query::PassStats`).
#[derive(Clone, Debug, PartialEq)]
pub struct PassTiming {
    pub name: &'static str,
    pub ms: Summary,
}

/// What one sweep point measured.
#[derive(Clone, Debug, PartialEq)]
pub struct PointResult {
    pub scene: String,
    pub point: SweepPoint,
    /// The MSAA count the device actually used (the requested one, clamped to what it supports).
    pub samples_used: u32,
    /// Per frame, the sum of all timed passes, ms.
    pub gpu_ms: Summary,
    /// The shadow-map passes alone: per frame, the sum of every shadow group (layered or per
    /// light kind, and transmittance); 0 when the scene renders no shadow maps.
    pub shadow_ms: Summary,
    /// Wall time between consecutive frame submissions, ms.
    pub frame_ms: Summary,
    pub passes: Vec<PassTiming>,
    /// Frames whose timestamps were read.
    pub timed_frames: usize,
    /// The GPU image against the reference.
    pub metrics: ImageMetrics,
    /// On the scene's Pareto front of (gpu_ms median, FLIP mean).
    pub pareto: bool,
}

/// A finished bench run.
#[derive(Clone, Debug)]
pub struct BenchRun {
    /// The device's name and driver.
    pub device: String,
    pub options: BenchOptions,
    /// Scene names in the order given.
    pub scenes: Vec<String>,
    pub results: Vec<PointResult>,
    /// Every file written, in order.
    pub files: Vec<PathBuf>,
}
