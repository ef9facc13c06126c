//! The long run (S23): thousands of frames with target recreations, watching gpu-allocator's
//! totals for growth and for anything left allocated at the end.

use std::sync::Arc;
use std::time::Instant;

use glam::{Mat4, Vec3};

use crate::render::headless::Headless;
use crate::scene::primitives::{self, Primitive};
use crate::scene::{LightKind, Scene};
use crate::vk::Device;

use super::builders::*;

/// Allocator totals at one moment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AllocatorBytes {
    /// Bytes in live allocations.
    pub allocated: u64,
    /// Bytes in memory blocks gpu-allocator holds from the driver (used or not).
    pub reserved: u64,
}

impl AllocatorBytes {
    pub fn now(device: &Device) -> Self {
        let report = device.allocator().generate_report();
        Self { allocated: report.total_allocated_bytes, reserved: report.total_reserved_bytes }
    }

    fn max(self, other: Self) -> Self {
        Self { allocated: self.allocated.max(other.allocated), reserved: self.reserved.max(other.reserved) }
    }
}

/// What a long run measured.
#[derive(Clone, Debug)]
pub struct LongRun {
    pub frames: u64,
    pub recreations: u64,
    pub seconds: f64,
    /// After the renderer was created, before the first frame.
    pub start: AllocatorBytes,
    /// At the end of the first full cycle of sizes (the same size as `end`).
    pub first_cycle: AllocatorBytes,
    /// Largest values seen after any recreation.
    pub peak: AllocatorBytes,
    /// After the last frame, renderer still alive.
    pub end: AllocatorBytes,
    /// After the renderer was dropped: what is left is held by nobody but the allocator.
    pub after_drop: AllocatorBytes,
}

/// The sizes the long run cycles through (small, so a CPU driver keeps up). It starts at the
/// first; after each full cycle it is back there, so with a multiple of 10 recreations the first
/// cycle's end and the run's end are at the same size.
pub const LONG_RUN_SIZES: [(u32, u32); 10] =
    [(64, 48), (96, 32), (33, 77), (128, 96), (17, 9), (80, 80), (47, 113), (120, 24), (1, 1), (100, 60)];

/// A light scene with every pass: a shadowing point light and spot light, an opaque cube and a
/// transparent sphere (transmittance layers), MSAA. (The default scene's 70k-triangle models cost
/// a CPU driver 45 ms a frame, too slow for 10,000 frames in CI.)
pub fn long_run_scene() -> Scene {
    let mut scene = ground_scene(vec![
        lamp(LightKind::Point { position: Vec3::new(1.0, 3.0, 1.0) }, true),
        lamp(
            LightKind::Spot {
                position: Vec3::new(-2.0, 3.0, 1.0),
                direction: Vec3::new(0.5, -1.0, -0.3).normalize(),
                inner_deg: 20.0,
                outer_deg: 35.0,
            },
            true,
        ),
    ]);
    scene.shadows.resolution = 512;
    scene.materials.push(material("glass", Vec3::new(1.0, 0.2, 0.1), 0.4));
    let cube = Mat4::from_translation(Vec3::new(-0.8, 0.5, 0.0));
    add(&mut scene, "cube", primitives::build(Primitive::Cube), cube, 0);
    let ball = Mat4::from_translation(Vec3::new(0.8, 0.6, 0.3)) * Mat4::from_scale(Vec3::splat(1.2));
    add(&mut scene, "ball", primitives::build(Primitive::Sphere { segments: 32, rings: 16 }), ball, 1);
    scene
}

/// Render `frames` frames of [`long_run_scene`] headless, changing the target size `recreations`
/// times through [`Headless::resize`] (the viewer's target recreation), cycling through
/// [`LONG_RUN_SIZES`]. Every resize is followed by a read-back frame checked for NaN/Inf. Fails
/// if the allocator holds more after the run than after the first cycle of sizes, or anything is
/// still allocated after the renderer is dropped.
pub fn long_run(device: &Arc<Device>, frames: u64, recreations: u64) -> Result<LongRun, String> {
    let scene = long_run_scene();
    let start_time = Instant::now();
    let cycle = LONG_RUN_SIZES.len() as u64;
    let every = (frames / recreations.max(1)).max(1);
    let (w0, h0) = LONG_RUN_SIZES[0];
    let mut headless = Headless::new(device, &scene, w0, h0, 4).map_err(|e| e.to_string())?;
    let start = AllocatorBytes::now(device);
    let (mut first_cycle, mut peak) = (start, start);
    let mut done = 0u64;
    for frame in 1..=frames {
        if frame.is_multiple_of(every) && done < recreations {
            done += 1;
            let (w, h) = LONG_RUN_SIZES[(done % cycle) as usize];
            headless.resize(w, h).map_err(|e| format!("resize {done} to {w}×{h}: {e}"))?;
            let image = headless.render(&scene, &scene.camera).map_err(|e| format!("frame {frame}: {e}"))?;
            if image.non_finite_count() > 0 {
                return Err(format!("frame {frame} at {w}×{h}: {} NaN/Inf values", image.non_finite_count()));
            }
            let now = AllocatorBytes::now(device);
            peak = peak.max(now);
            if done == cycle {
                first_cycle = now;
            }
        } else {
            headless.frame(&scene, &scene.camera).map_err(|e| format!("frame {frame}: {e}"))?;
        }
    }
    headless.finish().map_err(|e| e.to_string())?;
    let end = AllocatorBytes::now(device);
    drop(headless);
    let after_drop = AllocatorBytes::now(device);
    let run = LongRun {
        frames,
        recreations: done,
        seconds: start_time.elapsed().as_secs_f64(),
        start,
        first_cycle,
        peak,
        end,
        after_drop,
    };
    if done >= cycle
        && done.is_multiple_of(cycle)
        && (end.allocated > first_cycle.allocated || end.reserved > first_cycle.reserved)
    {
        return Err(format!("the allocator grew between the first cycle of sizes and the end: {run:?}"));
    }
    if after_drop.allocated > 0 {
        return Err(format!("{} bytes still allocated after the renderer was dropped: {run:?}", after_drop.allocated));
    }
    Ok(run)
}
