//! Frames in flight: per frame a command buffer, the fence that says the GPU is done with it, the
//! semaphore that swapchain acquisition signals, its timestamp queries and its garbage list.
//! With `swapchain`, this module owns every fence and semaphore in the renderer.
//!
//! Objects a frame in flight may still use are not destroyed at once but handed to `defer`, and
//! dropped after that frame's fence has signalled (Granite's `PerFrame`, kajiya's `defer_release`).

use std::any::Any;
use std::sync::Arc;

use ash::vk;

use super::commands::CommandPool;
use super::query::{PassStats, PassTime, Timestamps};
use super::{Device, Result, VkResultExt};

pub const FRAMES_IN_FLIGHT: usize = 2;
const TIMESTAMPS_PER_FRAME: u32 = 64;

/// Which slot of the ring a frame uses: handed out with the frame by `Frames::begin`, and the only
/// way to index a `PerFrame` resource, so no caller computes `% FRAMES_IN_FLIGHT` (or gets it
/// wrong by counting frames rather than slots).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slot(usize);

impl Slot {
    pub fn index(self) -> usize {
        self.0
    }
}

/// One `T` per frame in flight (uniform buffers, descriptor sets), indexed by the frame's `Slot`:
/// a frame writes only its own, which the GPU is done with once `Frames::begin` has waited for the
/// slot's fence.
pub struct PerFrame<T>(Vec<T>);

impl<T> PerFrame<T> {
    pub fn new<E>(mut make: impl FnMut(Slot) -> std::result::Result<T, E>) -> std::result::Result<Self, E> {
        (0..FRAMES_IN_FLIGHT).map(|i| make(Slot(i))).collect::<std::result::Result<Vec<_>, _>>().map(Self)
    }

    pub fn iter(&self) -> impl Iterator<Item = &T> {
        self.0.iter()
    }
}

impl<T> std::ops::Index<Slot> for PerFrame<T> {
    type Output = T;
    fn index(&self, slot: Slot) -> &T {
        &self.0[slot.0]
    }
}

impl<T> std::ops::IndexMut<Slot> for PerFrame<T> {
    fn index_mut(&mut self, slot: Slot) -> &mut T {
        &mut self.0[slot.0]
    }
}

pub struct Frame {
    /// This frame's slot in the ring.
    pub slot: Slot,
    pub cmd: vk::CommandBuffer,
    pub fence: vk::Fence,
    /// Signalled by vkAcquireNextImageKHR, waited on by this frame's submission.
    pub image_available: vk::Semaphore,
    pub timestamps: Option<Timestamps>,
    /// Pass times of the previous use of this frame slot (read without stalling).
    pub last_times: Vec<PassTime>,
    /// Shader invocation counts of the previous use of this frame slot.
    pub last_stats: Vec<PassStats>,
    garbage: Vec<Box<dyn Any>>,
    pool: CommandPool,
}

pub struct Frames {
    frames: Vec<Frame>,
    index: usize,
    /// Whether the current frame's command buffer is recording.
    recording: bool,
    device: Arc<Device>,
}

impl Frames {
    pub fn new(device: &Arc<Device>) -> Result<Self> {
        let mut frames = Vec::with_capacity(FRAMES_IN_FLIGHT);
        for i in 0..FRAMES_IN_FLIGHT {
            let pool = CommandPool::new(device, vk::CommandPoolCreateFlags::TRANSIENT)?;
            let cmd = pool.allocate(1)?[0];
            // Created signalled so the first wait on each slot returns at once.
            // SAFETY: plain create infos on a live device; destroyed in `Drop` after waiting for idle.
            let fence = unsafe {
                device.raw.create_fence(&vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED), None)
            }
            .vk("vkCreateFence")?;
            // SAFETY: as above.
            let image_available = unsafe { device.raw.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }
                .vk("vkCreateSemaphore")?;
            let timestamps = Timestamps::new(device, TIMESTAMPS_PER_FRAME)?;
            frames.push(Frame {
                slot: Slot(i),
                cmd,
                fence,
                image_available,
                timestamps,
                last_times: Vec::new(),
                last_stats: Vec::new(),
                garbage: Vec::new(),
                pool,
            });
        }
        Ok(Self { frames, index: 0, recording: false, device: device.clone() })
    }

    /// Wait until the GPU is done with the next frame slot, free its garbage, read its timings and
    /// start recording its command buffer. The fence is not reset here: a viewer may still fail to
    /// acquire an image, and a reset fence that is never submitted would deadlock the next wait.
    pub fn begin(&mut self) -> Result<&mut Frame> {
        let d = &self.device.raw;
        let frame = &mut self.frames[self.index];
        // SAFETY: the fence belongs to this device and was created signalled or submitted with this slot's
        // last frame.
        unsafe { d.wait_for_fences(&[frame.fence], true, u64::MAX) }.vk("vkWaitForFences")?;
        frame.garbage.clear();
        if let Some(ts) = &frame.timestamps {
            frame.last_times = ts.read()?;
            frame.last_stats = ts.read_stats()?;
        }
        // SAFETY: the fence wait above means the GPU is done with this slot's command buffer, so its pool may
        // be reset and the buffer begun again.
        unsafe {
            d.reset_command_pool(frame.pool.raw, vk::CommandPoolResetFlags::empty()).vk("vkResetCommandPool")?;
            d.begin_command_buffer(
                frame.cmd,
                &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .vk("vkBeginCommandBuffer")?;
        }
        self.recording = true;
        if let Some(ts) = &mut frame.timestamps {
            ts.begin(frame.cmd);
        }
        Ok(frame)
    }

    /// The frame being recorded.
    pub fn current(&mut self) -> &mut Frame {
        &mut self.frames[self.index]
    }

    /// Keep `object` alive until the GPU has finished the current frame.
    pub fn defer(&mut self, object: impl Any) {
        self.frames[self.index].garbage.push(Box::new(object));
    }

    /// End recording, reset the fence and submit; move on to the next slot.
    pub fn submit(
        &mut self,
        wait: Option<(vk::Semaphore, vk::PipelineStageFlags)>,
        signal: Option<vk::Semaphore>,
    ) -> Result<()> {
        let d = &self.device.raw;
        let frame = &self.frames[self.index];
        self.recording = false;
        // SAFETY: the buffer is recording (`begin` set `recording`).
        unsafe { d.end_command_buffer(frame.cmd) }.vk("vkEndCommandBuffer")?;
        let cmds = [frame.cmd];
        let (wait_sems, wait_stages): (Vec<_>, Vec<_>) = wait.into_iter().unzip();
        let signal_sems: Vec<_> = signal.into_iter().collect();
        let submit = [vk::SubmitInfo::default()
            .command_buffers(&cmds)
            .wait_semaphores(&wait_sems)
            .wait_dst_stage_mask(&wait_stages)
            .signal_semaphores(&signal_sems)];
        if super::fault("device-lost") {
            // Injected before the fence is reset, so later waits on it still return.
            return Err(vk::Result::ERROR_DEVICE_LOST).vk("vkQueueSubmit");
        }
        // SAFETY: the fence is not in use by any pending submission (waited for in `begin`); the command
        // buffer is ended and everything it uses lives until this slot's next `begin` (`defer`).
        unsafe {
            d.reset_fences(&[frame.fence]).vk("vkResetFences")?;
            d.queue_submit(self.device.queue, &submit, frame.fence).vk("vkQueueSubmit")?;
        }
        self.index = (self.index + 1) % self.frames.len();
        Ok(())
    }

    /// Abandon the current recording (e.g. the swapchain went out of date after `begin`). The
    /// command buffer is reset by the next `begin` of this slot; the fence stays signalled.
    pub fn abandon(&mut self) -> Result<()> {
        if self.recording {
            let frame = &self.frames[self.index];
            // SAFETY: `recording` says the buffer is in the recording state.
            unsafe { self.device.raw.end_command_buffer(frame.cmd) }.vk("vkEndCommandBuffer")?;
            self.recording = false;
        }
        Ok(())
    }

    /// Wait for every frame and free all garbage.
    pub fn wait_all(&mut self) -> Result<()> {
        let fences: Vec<_> = self.frames.iter().map(|f| f.fence).collect();
        // SAFETY: fences of this device.
        unsafe { self.device.raw.wait_for_fences(&fences, true, u64::MAX) }.vk("vkWaitForFences")?;
        for f in &mut self.frames {
            f.garbage.clear();
        }
        Ok(())
    }
}

impl Drop for Frames {
    fn drop(&mut self) {
        let d = &self.device.raw;
        // SAFETY: after the idle wait nothing uses the fences or semaphores.
        unsafe {
            let _ = d.device_wait_idle();
            for f in &mut self.frames {
                f.garbage.clear();
                d.destroy_fence(f.fence, None);
                d.destroy_semaphore(f.image_available, None);
            }
        }
    }
}
