//! The images shadow layers are rendered into: an array image with one view and framebuffer per
//! layer (`LayeredTarget`), the render passes that draw them, and the single layered framebuffer
//! of the gl_Layer path (`Layered`); and the check that the array fits the device before any of
//! it is created.

use std::sync::Arc;

use ash::vk;

use crate::vk::commands::{ImageState, image_barrier, one_shot};
use crate::vk::image::ImageDesc;
use crate::vk::render_pass::{Framebuffer, RenderPass};
use crate::vk::{Device, Error, Image, ImageView, Result};

/// One array image with a view per layer and a framebuffer per layer.
pub(super) struct LayeredTarget {
    pub(super) framebuffers: Vec<Framebuffer>,
    pub(super) _layer_views: Vec<ImageView>,
    pub(super) array_view: ImageView,
    pub(super) image: Image,
}

impl LayeredTarget {
    pub(super) fn new(
        device: &Arc<Device>,
        name: &str,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        resolution: u32,
        layers: u32,
        pass: &RenderPass,
    ) -> Result<Self> {
        let extent = vk::Extent2D { width: resolution, height: resolution };
        let image = Image::new(
            device,
            name,
            ImageDesc {
                layers,
                ..ImageDesc::new_2d(
                    extent,
                    format,
                    usage
                        | vk::ImageUsageFlags::SAMPLED
                        | vk::ImageUsageFlags::TRANSFER_DST
                        | vk::ImageUsageFlags::TRANSFER_SRC,
                )
            },
        )?;
        // Always a 2D-array view, even with one layer: the shader samples an array.
        let range = image.full_range();
        let array_view = ImageView::new(device, name, image.raw, format, vk::ImageViewType::TYPE_2D_ARRAY, range)?;
        let mut layer_views = Vec::with_capacity(layers as usize);
        let mut framebuffers = Vec::with_capacity(layers as usize);
        for l in 0..layers {
            let view = image.layer_view(&format!("{name} layer {l}"), l)?;
            framebuffers.push(Framebuffer::new(device, pass, &[view.raw], extent)?);
            layer_views.push(view);
        }
        Ok(Self { framebuffers, _layer_views: layer_views, array_view, image })
    }

    /// Clear every layer once and leave it readable, so layers that are never rendered (and
    /// texels outside a smaller light's corner) read as lit and are in the sampled layout.
    pub(super) fn initialise(&self, device: &Arc<Device>, clear: vk::ClearValue) -> Result<()> {
        let range = self.image.full_range();
        let raw = self.image.raw;
        let is_depth = range.aspect_mask.contains(vk::ImageAspectFlags::DEPTH);
        // SAFETY: `one_shot` hands over a recording command buffer and waits for it; the image
        // is alive, fresh (UNDEFINED), and left in SHADER_READ_ONLY_OPTIMAL as the passes expect.
        one_shot(device, |cmd| unsafe {
            image_barrier(device, cmd, raw, range, ImageState::UNDEFINED, ImageState::TRANSFER_DST);
            if is_depth {
                device.raw.cmd_clear_depth_stencil_image(
                    cmd,
                    raw,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    &clear.depth_stencil,
                    &[range],
                );
            } else {
                device.raw.cmd_clear_color_image(
                    cmd,
                    raw,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    &clear.color,
                    &[range],
                );
            }
            image_barrier(device, cmd, raw, range, ImageState::TRANSFER_DST, ImageState::SAMPLED);
        })
    }
}

/// A render pass with one attachment that is loaded, rendered and left for fragment-shader reads.
/// Loaded, not cleared: the recorder clears what the layer's last render drew (`dirty.rs`), and
/// every layer is in SHADER_READ_ONLY_OPTIMAL between passes (`LayeredTarget::initialise`).
pub(super) fn layer_pass(device: &Arc<Device>, format: vk::Format, depth: bool) -> Result<RenderPass> {
    let attachment = [vk::AttachmentDescription::default()
        .format(format)
        .samples(vk::SampleCountFlags::TYPE_1)
        .load_op(vk::AttachmentLoadOp::LOAD)
        .store_op(vk::AttachmentStoreOp::STORE)
        .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
        .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
        .initial_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)
        .final_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)];
    let (layout, stages, access) = if depth {
        (
            vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
            vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS,
            vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
        )
    } else {
        (
            vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT,
            vk::AccessFlags::COLOR_ATTACHMENT_READ | vk::AccessFlags::COLOR_ATTACHMENT_WRITE,
        )
    };
    let reference = [vk::AttachmentReference { attachment: 0, layout }];
    let mut subpass = vk::SubpassDescription::default().pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS);
    subpass =
        if depth { subpass.depth_stencil_attachment(&reference[0]) } else { subpass.color_attachments(&reference) };
    let dependencies = [
        // Before: the previous frame's main pass sampled this layer, and its hierarchy build
        // read it (write-after-read); the load and the clears read and write what the last
        // render of the layer wrote, which the dependency after that render made available.
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            .src_stage_mask(vk::PipelineStageFlags::FRAGMENT_SHADER | vk::PipelineStageFlags::COMPUTE_SHADER)
            .src_access_mask(vk::AccessFlags::empty())
            .dst_stage_mask(stages)
            .dst_access_mask(access),
        // After: the main pass samples what this pass wrote (read-after-write: depth or colour
        // attachment writes, then fragment-shader reads), as Sascha Willems' shadow samples do.
        vk::SubpassDependency::default()
            .src_subpass(0)
            .dst_subpass(vk::SUBPASS_EXTERNAL)
            .src_stage_mask(stages)
            .src_access_mask(access)
            .dst_stage_mask(vk::PipelineStageFlags::FRAGMENT_SHADER)
            .dst_access_mask(vk::AccessFlags::SHADER_READ),
    ];
    let subpasses = [subpass];
    let info =
        vk::RenderPassCreateInfo::default().attachments(&attachment).subpasses(&subpasses).dependencies(&dependencies);
    RenderPass::new(device, &info)
}

/// The layered alternative to one render pass per layer (measured in docs/PERF.md).
pub(super) struct Layered {
    pub(super) pipeline: super::cutout::CasterPipelines,
    pub(super) framebuffer: Framebuffer,
    pub(super) _view: ImageView,
}

pub const SHADOW_ADVICE: &str = "lower the shadow resolution (--shadow-resolution or [shadows] resolution) or cast fewer shadows \
     (a point light takes 6 layers, `ashlight plan` lists them)";

/// Bytes of the device's largest device-local memory heap (the shadow arrays' limit).
pub fn largest_device_local_heap(device: &Device) -> u64 {
    // SAFETY: a query of the physical device this device was made from.
    let memory = unsafe { device.instance.raw.get_physical_device_memory_properties(device.physical) };
    let heaps = memory.memory_heaps_as_slice().iter().filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL));
    heaps.map(|h| h.size).max().unwrap_or(0)
}

/// Refuses a shadow-map array the device cannot hold before anything is created: a side over
/// maxImageDimension2D, more layers than maxImageArrayLayers, or more bytes than the largest
/// device-local heap holds. Without this a huge array fails deep in the driver, or on a CPU
/// driver is allocated lazily and then touched page by page until the machine runs out of
/// memory. Returns the array's description for a later allocation failure's message.
pub fn check_shadow_budget(device: &Device, plan: &super::ShadowPlan) -> Result<String> {
    if plan.is_empty() {
        return Ok(String::new());
    }
    let info = &device.info;
    let (res, layers, transparent) = (plan.resolution, plan.depth_layers(), plan.transmittance_layers());
    // D32 depth per layer, plus RGBA16F transmittance per transparent layer, plus the min/max
    // hierarchy (two floats per texel from half the side down, about two thirds of the depth).
    let texels = u64::from(res) * u64::from(res);
    let depth_bytes = texels * 4 * u64::from(layers);
    let bytes = plan.bytes();
    let mib = |b: u64| b.div_ceil(1 << 20);
    let what = format!(
        "shadow maps at resolution {res} ({layers} depth layer(s) of {res}×{res}{}, {} MiB)",
        if transparent > 0 { format!(", {transparent} transmittance layer(s)") } else { String::new() },
        mib(bytes)
    );
    if res > info.max_image_dimension_2d {
        return Err(Error::OutOfMemory(format!(
            "{what}: the side {res} exceeds the device's maxImageDimension2D of {}; {SHADOW_ADVICE}",
            info.max_image_dimension_2d
        )));
    }
    if layers.max(transparent) > info.max_image_array_layers {
        return Err(Error::OutOfMemory(format!(
            "{what}: {} layers exceed the device's maxImageArrayLayers of {}; {SHADOW_ADVICE}",
            layers.max(transparent),
            info.max_image_array_layers
        )));
    }
    let instance = &device.instance.raw;
    let heap = largest_device_local_heap(device);
    if bytes > heap {
        return Err(Error::OutOfMemory(format!(
            "{what}: more than the device's {} MiB of device-local memory; {SHADOW_ADVICE}",
            mib(heap)
        )));
    }
    // One allocation over maxMemoryAllocationSize may still succeed (the limit only promises
    // what will): try, and name the limit if the allocation then fails.
    let mut maintenance3 = vk::PhysicalDeviceMaintenance3Properties::default();
    let mut props = vk::PhysicalDeviceProperties2::default().push_next(&mut maintenance3);
    // SAFETY: as above; the chained struct lives until the call returns.
    unsafe { instance.get_physical_device_properties2(device.physical, &mut props) };
    let max_allocation = maintenance3.max_memory_allocation_size;
    if max_allocation > 0 && depth_bytes > max_allocation {
        return Ok(format!(
            "{what}, one allocation over the device's maxMemoryAllocationSize of {} MiB",
            mib(max_allocation)
        ));
    }
    Ok(what)
}
