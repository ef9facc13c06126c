//! Command pools and one-shot submissions (uploads at load time), and the staging path that
//! copies data into device-local buffers and images. Per-frame command buffers live in `frame`.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::image::ImageDesc;
use super::{Buffer, Device, Image, Result, VkResultExt};

pub struct CommandPool {
    pub raw: vk::CommandPool,
    device: Arc<Device>,
}

impl CommandPool {
    pub fn new(device: &Arc<Device>, flags: vk::CommandPoolCreateFlags) -> Result<Self> {
        let info = vk::CommandPoolCreateInfo::default().queue_family_index(device.queue_family).flags(flags);
        // SAFETY: a valid create info for this device's queue family; destroyed by `Drop`, after every command
        // buffer from it has executed (their owners wait first).
        let raw = unsafe { device.raw.create_command_pool(&info, None) }.vk("vkCreateCommandPool")?;
        Ok(Self { raw, device: device.clone() })
    }

    pub fn allocate(&self, count: u32) -> Result<Vec<vk::CommandBuffer>> {
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.raw)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(count);
        // SAFETY: the pool is live and used from this thread only.
        unsafe { self.device.raw.allocate_command_buffers(&info) }.vk("vkAllocateCommandBuffers")
    }
}

impl Drop for CommandPool {
    fn drop(&mut self) {
        // SAFETY: owners drop the pool only after its command buffers completed (a fence wait or idle).
        unsafe { self.device.raw.destroy_command_pool(self.raw, None) };
    }
}

/// Record with `record`, submit, and wait for completion. For load-time work only.
pub fn one_shot(device: &Arc<Device>, record: impl FnOnce(vk::CommandBuffer)) -> Result<()> {
    let pool = CommandPool::new(device, vk::CommandPoolCreateFlags::TRANSIENT)?;
    let cmd = pool.allocate(1)?[0];
    let d = &device.raw;
    // SAFETY: `cmd` was just allocated from a pool of this thread; it is begun, recorded by `record`, ended,
    // submitted and waited for here, and the fence is destroyed after the wait.
    unsafe {
        d.begin_command_buffer(
            cmd,
            &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
        )
        .vk("vkBeginCommandBuffer")?;
        record(cmd);
        d.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
        let fence = d.create_fence(&vk::FenceCreateInfo::default(), None).vk("vkCreateFence")?;
        let cmds = [cmd];
        let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
        let result = d
            .queue_submit(device.queue, &submit, fence)
            .vk("vkQueueSubmit")
            .and_then(|_| d.wait_for_fences(&[fence], true, u64::MAX).vk("vkWaitForFences"));
        d.destroy_fence(fence, None);
        result
    }
}

/// One side of an image layout transition: the layout, and the stage and access that must
/// finish before it (source side) or wait for it (destination side).
#[derive(Clone, Copy, Debug)]
pub struct ImageState {
    pub layout: vk::ImageLayout,
    pub stage: vk::PipelineStageFlags,
    pub access: vk::AccessFlags,
}

impl ImageState {
    /// Contents discarded: the first use of an image.
    pub const UNDEFINED: Self = Self {
        layout: vk::ImageLayout::UNDEFINED,
        stage: vk::PipelineStageFlags::TOP_OF_PIPE,
        access: vk::AccessFlags::empty(),
    };
    /// Written by a copy or clear.
    pub const TRANSFER_DST: Self = Self {
        layout: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
        stage: vk::PipelineStageFlags::TRANSFER,
        access: vk::AccessFlags::TRANSFER_WRITE,
    };
    /// Read by a copy.
    pub const TRANSFER_SRC: Self = Self {
        layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
        stage: vk::PipelineStageFlags::TRANSFER,
        access: vk::AccessFlags::TRANSFER_READ,
    };
    /// Sampled by fragment shaders.
    pub const SAMPLED: Self = Self {
        layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        stage: vk::PipelineStageFlags::FRAGMENT_SHADER,
        access: vk::AccessFlags::SHADER_READ,
    };
}

/// The one helper for image barriers outside render passes (render-pass hazards are subpass
/// dependencies next to their pass).
pub fn image_barrier(
    device: &Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    range: vk::ImageSubresourceRange,
    from: ImageState,
    to: ImageState,
) {
    let barrier = [vk::ImageMemoryBarrier::default()
        .src_access_mask(from.access)
        .dst_access_mask(to.access)
        .old_layout(from.layout)
        .new_layout(to.layout)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(range)];
    // SAFETY: `cmd` is recording (the caller's); the image and range are live and the states describe its real
    // layout.
    unsafe {
        device.raw.cmd_pipeline_barrier(cmd, from.stage, to.stage, vk::DependencyFlags::empty(), &[], &[], &barrier)
    };
}

/// A copy of one whole level (`level`, of side `extent`) of one layer of an image into a tightly
/// packed buffer: what every readback copies.
pub fn level_to_buffer(
    aspect: vk::ImageAspectFlags,
    level: u32,
    layer: u32,
    extent: vk::Extent2D,
) -> vk::BufferImageCopy {
    vk::BufferImageCopy {
        buffer_offset: 0,
        buffer_row_length: 0,
        buffer_image_height: 0,
        image_subresource: vk::ImageSubresourceLayers {
            aspect_mask: aspect,
            mip_level: level,
            base_array_layer: layer,
            layer_count: 1,
        },
        image_offset: vk::Offset3D::default(),
        image_extent: vk::Extent3D { width: extent.width, height: extent.height, depth: 1 },
    }
}

/// Copies into host-visible memory become visible to host reads after the fence (readbacks).
pub fn transfer_to_host_barrier(device: &Device, cmd: vk::CommandBuffer) {
    let barrier = [vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
        .dst_access_mask(vk::AccessFlags::HOST_READ)];
    // SAFETY: `cmd` is recording (the caller's); a global memory barrier names no object.
    unsafe {
        device.raw.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::HOST,
            vk::DependencyFlags::empty(),
            &barrier,
            &[],
            &[],
        )
    };
}

/// A device-local buffer holding `data`, filled through a staging buffer.
pub fn upload_buffer(device: &Arc<Device>, name: &str, data: &[u8], usage: vk::BufferUsageFlags) -> Result<Buffer> {
    let staging = Buffer::with_data(
        device,
        &format!("{name} (staging)"),
        data,
        vk::BufferUsageFlags::TRANSFER_SRC,
        MemoryLocation::CpuToGpu,
    )?;
    let buffer = Buffer::new(
        device,
        name,
        data.len() as u64,
        usage | vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuOnly,
    )?;
    // SAFETY: `one_shot` hands over a recording command buffer and waits for it; the staging buffer and the
    // destination outlive that wait.
    one_shot(device, |cmd| unsafe {
        let region = [vk::BufferCopy { src_offset: 0, dst_offset: 0, size: data.len() as u64 }];
        device.raw.cmd_copy_buffer(cmd, staging.raw, buffer.raw, &region);
        // The copy must land before any vertex/index/shader read of the buffer.
        let barrier = [vk::MemoryBarrier::default().src_access_mask(vk::AccessFlags::TRANSFER_WRITE).dst_access_mask(
            vk::AccessFlags::VERTEX_ATTRIBUTE_READ | vk::AccessFlags::INDEX_READ | vk::AccessFlags::SHADER_READ,
        )];
        device.raw.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::VERTEX_INPUT
                | vk::PipelineStageFlags::VERTEX_SHADER
                | vk::PipelineStageFlags::FRAGMENT_SHADER,
            vk::DependencyFlags::empty(),
            &barrier,
            &[],
            &[],
        );
    })?;
    Ok(buffer)
}

/// A sampled image with every mip level given in `levels` (tightly packed texels, level 0 first),
/// left in SHADER_READ_ONLY_OPTIMAL.
pub fn upload_image(device: &Arc<Device>, name: &str, desc: ImageDesc, levels: &[&[u8]]) -> Result<Image> {
    let total: usize = levels.iter().map(|l| l.len()).sum();
    let mut packed = Vec::with_capacity(total);
    let mut offsets = Vec::with_capacity(levels.len());
    for level in levels {
        // Every level at a 4-byte offset (one-byte texels, cut-out masks, may leave odd ends).
        packed.resize(packed.len().next_multiple_of(4), 0);
        offsets.push(packed.len() as u64);
        packed.extend_from_slice(level);
    }
    let staging = Buffer::with_data(
        device,
        &format!("{name} (staging)"),
        &packed,
        vk::BufferUsageFlags::TRANSFER_SRC,
        MemoryLocation::CpuToGpu,
    )?;
    let desc =
        ImageDesc { usage: desc.usage | vk::ImageUsageFlags::TRANSFER_DST, mip_levels: levels.len() as u32, ..desc };
    let image = Image::new(device, name, desc)?;
    let range = image.full_range();
    // SAFETY: as above: a recording one-shot command buffer; the staging buffer and the image outlive the
    // wait, and the barriers leave the image in SHADER_READ_ONLY_OPTIMAL.
    one_shot(device, |cmd| unsafe {
        image_barrier(device, cmd, image.raw, range, ImageState::UNDEFINED, ImageState::TRANSFER_DST);
        let regions: Vec<vk::BufferImageCopy> = offsets
            .iter()
            .enumerate()
            .map(|(level, &offset)| vk::BufferImageCopy {
                buffer_offset: offset,
                buffer_row_length: 0,
                buffer_image_height: 0,
                image_subresource: vk::ImageSubresourceLayers {
                    aspect_mask: range.aspect_mask,
                    mip_level: level as u32,
                    base_array_layer: 0,
                    layer_count: 1,
                },
                image_offset: vk::Offset3D::default(),
                image_extent: vk::Extent3D {
                    width: (desc.extent.width >> level).max(1),
                    height: (desc.extent.height >> level).max(1),
                    depth: 1,
                },
            })
            .collect();
        device.raw.cmd_copy_buffer_to_image(
            cmd,
            staging.raw,
            image.raw,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            &regions,
        );
        // Copies complete before fragment shaders sample the texture.
        image_barrier(device, cmd, image.raw, range, ImageState::TRANSFER_DST, ImageState::SAMPLED);
    })?;
    Ok(image)
}

/// Record into `cmd` (recording, outside any render pass) writes of `updates` ((offset, bytes),
/// each a multiple of 4 bytes at a 4-byte offset, at most 65,536 bytes) into `buffer` (created
/// with `TRANSFER_DST`), between barriers: after earlier submissions' vertex and fragment shader
/// reads of it (frames in flight may still read the old contents) and before this submission's.
/// For the few small per-frame changes of a buffer the shaders read (`vkCmdUpdateBuffer`).
pub fn record_buffer_updates(device: &Device, cmd: vk::CommandBuffer, buffer: &Buffer, updates: &[(u64, &[u8])]) {
    if updates.is_empty() {
        return;
    }
    let d = &device.raw;
    let shaders = vk::PipelineStageFlags::VERTEX_SHADER | vk::PipelineStageFlags::FRAGMENT_SHADER;
    // Shader reads of storage and uniform buffers alike (the light views are a uniform block).
    let reads = vk::AccessFlags::SHADER_READ | vk::AccessFlags::UNIFORM_READ;
    let before = vk::MemoryBarrier::default().src_access_mask(reads).dst_access_mask(vk::AccessFlags::TRANSFER_WRITE);
    let after = vk::MemoryBarrier::default().src_access_mask(vk::AccessFlags::TRANSFER_WRITE).dst_access_mask(reads);
    // SAFETY: the caller hands over a recording command buffer outside a render pass and a
    // buffer that outlives its execution; the updates lie inside it with the alignment
    // vkCmdUpdateBuffer needs, and the barriers order them against every shader read around.
    unsafe {
        d.cmd_pipeline_barrier(
            cmd,
            shaders,
            vk::PipelineStageFlags::TRANSFER,
            vk::DependencyFlags::empty(),
            &[before],
            &[],
            &[],
        );
        for &(offset, bytes) in updates {
            d.cmd_update_buffer(cmd, buffer.raw, offset, bytes);
        }
        d.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            shaders,
            vk::DependencyFlags::empty(),
            &[after],
            &[],
            &[],
        );
    }
}
