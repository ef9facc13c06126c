//! Rendering without a window (S17): the main pass into offscreen targets, then a copy of the
//! resolved linear image to a host-visible buffer. Used by `ashlight render`, the tests and the
//! benchmarks; `frame` renders without readback so frames can be timed back to back.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::Renderer;
use super::plan::FramePlan;
use super::targets::{Consumer, Targets};
use crate::scene::{Camera, Scene};
use crate::vk::commands::transfer_to_host_barrier;
use crate::vk::frame::Frames;
use crate::vk::query::{PassStats, PassTime};
use crate::vk::{Buffer, Device, Error, Recorder, Result};

/// A rendered image: linear RGBA, f32, rows top to bottom.
#[derive(Clone, Debug)]
pub struct RenderedImage {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<f32>,
}

impl RenderedImage {
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 4] {
        let i = 4 * (y as usize * self.width as usize + x as usize);
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }

    /// Number of components that are NaN or infinite.
    pub fn non_finite_count(&self) -> usize {
        self.rgba.iter().filter(|v| !v.is_finite()).count()
    }
}

/// Where a frame's CPU time went, ms: waiting for its frame slot's fence, building the frame
/// plan, assigning lights to clusters, recording (the rest of `Renderer::record`: uniforms,
/// shadow and main passes) and submitting.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CpuPhases {
    pub wait_ms: f64,
    pub plan_ms: f64,
    pub clusters_ms: f64,
    pub record_ms: f64,
    pub submit_ms: f64,
}

impl CpuPhases {
    /// The phases as (name, ms), in order.
    pub fn named(&self) -> [(&'static str, f64); 5] {
        [
            ("wait", self.wait_ms),
            ("plan", self.plan_ms),
            ("clusters", self.clusters_ms),
            ("record", self.record_ms),
            ("submit", self.submit_ms),
        ]
    }
}

pub struct Headless {
    /// The CPU phases of the last frame recorded and submitted.
    pub last_cpu: CpuPhases,
    readback: Buffer,
    frames: Frames,
    targets: Targets,
    pub renderer: Renderer,
    /// Shader invocation counts of the frame whose pass times `frame` last returned.
    last_stats: Vec<PassStats>,
    device: Arc<Device>,
}

/// Largest image side accepted for headless output (also bounded by the device's limit).
pub const MAX_SIDE: u32 = 16384;

impl Headless {
    pub fn new(device: &Arc<Device>, scene: &Scene, width: u32, height: u32, samples: u32) -> Result<Self> {
        check_size(device, width, height)?;
        let renderer = Renderer::new(device, scene, samples, Consumer::Readback)?;
        let extent = vk::Extent2D { width, height };
        let targets = Targets::new(device, &renderer.pass, extent)?;
        let frames = Frames::new(device)?;
        let readback = readback_buffer(device, extent)?;
        Ok(Self {
            last_cpu: CpuPhases::default(),
            readback,
            frames,
            targets,
            renderer,
            last_stats: Vec::new(),
            device: device.clone(),
        })
    }

    /// Render at `width`×`height` from now on. Waits for every frame in flight, then recreates
    /// the main pass's targets as the viewer does on a window resize (`Targets::new` with the
    /// renderer's pass; the old targets are dropped when replaced) and the readback buffer.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        check_size(&self.device, width, height)?;
        self.frames.wait_all()?;
        let extent = vk::Extent2D { width, height };
        self.targets = Targets::new(&self.device, &self.renderer.pass, extent)?;
        self.readback = readback_buffer(&self.device, extent)?;
        Ok(())
    }

    pub fn extent(&self) -> vk::Extent2D {
        self.targets.extent
    }

    /// Record and submit one frame without reading it back. Returns the pass times of an earlier
    /// frame that used the same slot (empty for the first frames).
    pub fn frame(&mut self, scene: &Scene, camera: &Camera) -> Result<(FramePlan, Vec<PassTime>)> {
        let (plan, times) = self.record(scene, camera, false)?;
        let submitting = std::time::Instant::now();
        self.frames.submit(None, None)?;
        self.last_cpu.submit_ms = submitting.elapsed().as_secs_f64() * 1e3;
        Ok((plan, times))
    }

    /// Render one frame and read it back (waits for the GPU).
    pub fn render(&mut self, scene: &Scene, camera: &Camera) -> Result<RenderedImage> {
        self.record(scene, camera, true)?;
        self.frames.submit(None, None)?;
        self.frames.wait_all()?;
        let extent = self.targets.extent;
        let bytes = self.readback.mapped().ok_or_else(|| Error::Unsupported("readback buffer is not mapped".into()))?;
        let halves: &[half::f16] = bytemuck::cast_slice(bytes);
        Ok(RenderedImage {
            width: extent.width,
            height: extent.height,
            rgba: halves.iter().map(|h| h.to_f32()).collect(),
        })
    }

    /// Shader invocation counts (pipeline statistics) of the frame whose pass times the last call
    /// of `frame` returned; empty where the device has no pipeline-statistics queries.
    pub fn last_stats(&self) -> &[PassStats] {
        &self.last_stats
    }

    /// Wait for every submitted frame; returns the pass times of the last frames.
    pub fn finish(&mut self) -> Result<()> {
        self.frames.wait_all()
    }

    fn record(&mut self, scene: &Scene, camera: &Camera, readback: bool) -> Result<(FramePlan, Vec<PassTime>)> {
        let waiting = std::time::Instant::now();
        let frame = self.frames.begin()?;
        let recording = std::time::Instant::now();
        self.last_cpu.wait_ms = recording.duration_since(waiting).as_secs_f64() * 1e3;
        let slot = frame.slot;
        let cmd = frame.cmd;
        let times = std::mem::take(&mut frame.last_times);
        self.last_stats = std::mem::take(&mut frame.last_stats);
        let slot_timestamps = frame.timestamps.as_mut();
        // SAFETY: `frames.begin()` put `cmd` in the recording state; it is submitted by `frame`.
        let rec = unsafe { Recorder::new(&self.device, cmd) };
        let plan = self.renderer.record(rec, slot, &self.targets, scene, camera, slot_timestamps)?;
        self.last_cpu.plan_ms = self.renderer.last_plan_ms;
        self.last_cpu.clusters_ms = self.renderer.last_clusters_ms;
        let recorded = recording.elapsed().as_secs_f64() * 1e3;
        self.last_cpu.record_ms = (recorded - self.last_cpu.plan_ms - self.last_cpu.clusters_ms).max(0.0);
        if readback {
            let extent = self.targets.extent;
            let d = &self.device.raw;
            let region = [crate::vk::commands::level_to_buffer(vk::ImageAspectFlags::COLOR, 0, 0, extent)];
            // SAFETY: recording (above); the resolved image and the readback buffer live as long
            // as `self`, and the frame's fence is waited for before the buffer is read.
            unsafe {
                // The main pass left the resolved image in TRANSFER_SRC_OPTIMAL, and its outgoing
                // subpass dependency orders the resolve before this copy.
                d.cmd_copy_image_to_buffer(
                    cmd,
                    self.targets.resolved.0.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    self.readback.raw,
                    &region,
                );
            }
            // The copy's writes must be visible to the host read after the fence.
            transfer_to_host_barrier(&self.device, cmd);
        }
        Ok((plan, times))
    }
}

fn check_size(device: &Device, width: u32, height: u32) -> Result<()> {
    let limit = device.info.max_image_dimension_2d.min(MAX_SIDE);
    if width == 0 || height == 0 || width > limit || height > limit {
        return Err(Error::Unsupported(format!(
            "image size {width}×{height} is out of range: each side must be 1..={limit}"
        )));
    }
    Ok(())
}

/// Host-visible buffer for one resolved RGBA16F image (8 bytes per pixel).
fn readback_buffer(device: &Arc<Device>, extent: vk::Extent2D) -> Result<Buffer> {
    let bytes = u64::from(extent.width) * u64::from(extent.height) * 8;
    Buffer::new(device, "readback", bytes, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)
}

/// Render `scene` once at `width`×`height` with `samples` per pixel.
pub fn render_image(
    device: &Arc<Device>,
    scene: &Scene,
    width: u32,
    height: u32,
    samples: u32,
) -> Result<RenderedImage> {
    let mut headless = Headless::new(device, scene, width, height, samples)?;
    headless.render(scene, &scene.camera)
}
