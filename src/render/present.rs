//! The present pass (viewer only): copies the resolved linear image onto an sRGB swapchain image
//! with a full-screen triangle; the swapchain format encodes to sRGB once (S13). Its second
//! pipeline, the layer view (`layer_view.frag`), shows one depth layer of the shadow-map array
//! instead, fitted to the window.

use std::sync::Arc;

use ash::vk;

use super::constants::{BINDING_PRESENT_IMAGE, SET_PRESENT};
use crate::vk::descriptors::{DescriptorPool, DescriptorSetLayout, binding, write_image};
use crate::vk::frame::{FRAMES_IN_FLIGHT, PerFrame, Slot};
use crate::vk::pipeline::{GraphicsDesc, Pipeline, PipelineLayout};
use crate::vk::render_pass::{Framebuffer, RenderPass};
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, Recorder, Result, SamplerDesc};

/// What the layer view shows: one layer of the shadow depth array and how to linearise it.
#[derive(Clone, Copy, Debug)]
pub struct LayerSource {
    /// The depth array's 2D-array view, in SHADER_READ_ONLY_OPTIMAL, and a non-comparison sampler.
    pub view: vk::ImageView,
    pub sampler: vk::Sampler,
    pub layer: u32,
    /// Side of the rendered square in texels (from the array's corner; a light's resolution
    /// scale renders less than the whole layer).
    pub texels: u32,
    pub near: f32,
    pub far: f32,
    pub perspective: bool,
}

/// `layer_view.frag`'s push constants.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct LayerPush {
    rect: [f32; 4],
    range: [f32; 4],
    layer: [i32; 4],
}

/// The rectangle (x, y, width, height, in whole pixels) that shows `content` as large as fits in
/// `window` with its aspect kept, centred. Empty content or window gives an empty rectangle.
pub fn fit_rect(content: (u32, u32), window: (u32, u32)) -> [u32; 4] {
    let (cw, ch) = content;
    let (ww, wh) = window;
    if cw == 0 || ch == 0 || ww == 0 || wh == 0 {
        return [0; 4];
    }
    // Compare ww / cw with wh / ch without rounding: the side that limits the scale fills.
    let (w, h) = if u64::from(ww) * u64::from(ch) <= u64::from(wh) * u64::from(cw) {
        (ww, ((u64::from(ww) * u64::from(ch) + u64::from(cw) / 2) / u64::from(cw)) as u32)
    } else {
        (((u64::from(wh) * u64::from(cw) + u64::from(ch) / 2) / u64::from(ch)) as u32, wh)
    };
    let (w, h) = (w.clamp(1, ww), h.clamp(1, wh));
    [(ww - w) / 2, (wh - h) / 2, w, h]
}

/// The layer view's pipeline and descriptor sets, created only when first used: only a scene
/// with shadow layers has a depth array to bind, and lavapipe (Mesa 22.3) crashes on a bound set
/// whose combined-image-sampler binding was never written, so the sets live apart from the copy
/// pass's and each is written right before it is bound.
struct LayerView {
    pipeline: Pipeline,
    layout: PipelineLayout,
    sets: PerFrame<vk::DescriptorSet>,
    _pool: DescriptorPool,
    _set_layout: DescriptorSetLayout,
}

impl LayerView {
    fn new(device: &Arc<Device>, pass: &RenderPass, vert: &ShaderModule) -> Result<Self> {
        let (set_layout, pool, sets) = sampler_sets(device)?;
        let push = [vk::PushConstantRange {
            stage_flags: vk::ShaderStageFlags::FRAGMENT,
            offset: 0,
            size: std::mem::size_of::<LayerPush>() as u32,
        }];
        let layout = PipelineLayout::new(device, &[set_layout.raw], &push)?;
        let frag = ShaderModule::new(
            device,
            "layer_view.frag",
            include_bytes!(concat!(env!("OUT_DIR"), "/layer_view.frag.spv")),
        )?;
        let pipeline = Pipeline::graphics(device, &full_screen(vert, &frag, layout.raw, pass.raw))?;
        Ok(Self { pipeline, layout, sets, _pool: pool, _set_layout: set_layout })
    }
}

/// A full-screen triangle writing every pixel of the present pass's one attachment.
fn full_screen<'a>(
    vertex: &'a ShaderModule,
    fragment: &'a ShaderModule,
    layout: vk::PipelineLayout,
    render_pass: vk::RenderPass,
) -> GraphicsDesc<'a> {
    GraphicsDesc { fragment: Some(fragment), ..GraphicsDesc::new(vertex, layout, render_pass) }
}

pub struct Present {
    layer_view: Option<LayerView>,
    vert: ShaderModule,
    pipeline: Pipeline,
    layout: PipelineLayout,
    sets: PerFrame<vk::DescriptorSet>,
    _pool: DescriptorPool,
    _set_layout: DescriptorSetLayout,
    sampler: vk::Sampler,
    pub pass: RenderPass,
    device: Arc<Device>,
}

impl Present {
    pub fn new(device: &Arc<Device>, format: vk::Format) -> Result<Self> {
        let attachment = [vk::AttachmentDescription::default()
            .format(format)
            .samples(vk::SampleCountFlags::TYPE_1)
            // Every pixel is overwritten by the full-screen triangle.
            .load_op(vk::AttachmentLoadOp::DONT_CARE)
            .store_op(vk::AttachmentStoreOp::STORE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(vk::ImageLayout::PRESENT_SRC_KHR)];
        let colour_ref = [vk::AttachmentReference { attachment: 0, layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL }];
        let subpass = [vk::SubpassDescription::default()
            .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
            .color_attachments(&colour_ref)];
        let dependencies = [
            // The submission waits on the acquire semaphore at COLOR_ATTACHMENT_OUTPUT; this makes
            // the layout transition of the swapchain image wait for it too (write-after-read with
            // the presentation engine).
            vk::SubpassDependency::default()
                .src_subpass(vk::SUBPASS_EXTERNAL)
                .dst_subpass(0)
                .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                .src_access_mask(vk::AccessFlags::empty())
                .dst_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                .dst_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE),
            // After: (1) the transition to PRESENT_SRC must follow our colour writes
            // (write-after-write with the layout transition); (2) the next frame's main pass
            // overwrites the resolved image this pass samples (write-after-read). Presentation
            // itself waits on the render-finished semaphore.
            vk::SubpassDependency::default()
                .src_subpass(0)
                .dst_subpass(vk::SUBPASS_EXTERNAL)
                .src_stage_mask(
                    vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | vk::PipelineStageFlags::FRAGMENT_SHADER,
                )
                .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
                .dst_stage_mask(
                    vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                )
                .dst_access_mask(vk::AccessFlags::empty()),
        ];
        let info = vk::RenderPassCreateInfo::default()
            .attachments(&attachment)
            .subpasses(&subpass)
            .dependencies(&dependencies);
        let pass = RenderPass::new(device, &info)?;

        let (set_layout, pool, sets) = sampler_sets(device)?;
        let layout = PipelineLayout::new(device, &[set_layout.raw], &[])?;
        let sampler = device.sampler(&SamplerDesc::NEAREST_CLAMP)?;
        let vert =
            ShaderModule::new(device, "present.vert", include_bytes!(concat!(env!("OUT_DIR"), "/present.vert.spv")))?;
        let frag =
            ShaderModule::new(device, "present.frag", include_bytes!(concat!(env!("OUT_DIR"), "/present.frag.spv")))?;
        let pipeline = Pipeline::graphics(device, &full_screen(&vert, &frag, layout.raw, pass.raw))?;
        Ok(Self {
            layer_view: None,
            vert,
            pipeline,
            layout,
            sets,
            _pool: pool,
            _set_layout: set_layout,
            sampler,
            pass,
            device: device.clone(),
        })
    }

    /// Record the present pass for frame slot `slot`, sampling `resolved` into `framebuffer`.
    /// The slot's set is rewritten each frame: its previous use has completed (the caller waited
    /// on that slot's fence), and the resolved image may have been recreated since.
    pub fn record(&self, rec: Recorder<'_>, slot: Slot, resolved: vk::ImageView, framebuffer: &Framebuffer) {
        let set = self.sets[slot];
        write_image(&self.device, set, BINDING_PRESENT_IMAGE, resolved, self.sampler);
        let _label = rec.label("present");
        rec.begin_render_pass(&self.pass, framebuffer, &[]);
        rec.set_viewport(framebuffer.extent);
        rec.bind_pipeline(&self.pipeline);
        rec.bind_sets(self.layout.raw, SET_PRESENT, &[set]);
        rec.draw(3);
        rec.end_render_pass();
    }

    /// Record the layer view instead of the copy: `source`'s layer fitted to `framebuffer`,
    /// letterboxed. The depth array needs no barrier here: it stays in SHADER_READ_ONLY_OPTIMAL
    /// outside the shadow passes, whose final subpass dependency orders their depth writes before
    /// every later fragment-shader read (this pass's included), and their first dependency orders
    /// this read before the next frame's depth writes.
    pub fn record_layer(
        &mut self,
        rec: Recorder<'_>,
        slot: Slot,
        source: &LayerSource,
        framebuffer: &Framebuffer,
    ) -> Result<()> {
        if self.layer_view.is_none() {
            self.layer_view = Some(LayerView::new(&self.device, &self.pass, &self.vert)?);
        }
        let Some(view) = &self.layer_view else { return Ok(()) };
        let set = view.sets[slot];
        write_image(&self.device, set, BINDING_PRESENT_IMAGE, source.view, source.sampler);
        let extent = framebuffer.extent;
        let rect = fit_rect((source.texels, source.texels), (extent.width, extent.height));
        let push = LayerPush {
            rect: rect.map(|v| v as f32),
            range: [source.near, source.far, if source.perspective { 1.0 } else { 0.0 }, 0.0],
            layer: [source.layer as i32, source.texels as i32, 0, 0],
        };
        let _label = rec.label_with(|| format!("layer view (depth layer {})", source.layer));
        rec.begin_render_pass(&self.pass, framebuffer, &[]);
        rec.set_viewport(extent);
        rec.bind_pipeline(&view.pipeline);
        rec.bind_sets(view.layout.raw, SET_PRESENT, &[set]);
        rec.push(view.layout.raw, vk::ShaderStageFlags::FRAGMENT, &push);
        rec.draw(3);
        rec.end_render_pass();
        Ok(())
    }
}

/// One combined-image-sampler binding at 0 (fragment stage) and a set of it per frame in flight.
fn sampler_sets(device: &Arc<Device>) -> Result<(DescriptorSetLayout, DescriptorPool, PerFrame<vk::DescriptorSet>)> {
    let set_layout = DescriptorSetLayout::new(
        device,
        &[binding(BINDING_PRESENT_IMAGE, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT)],
    )?;
    let n = FRAMES_IN_FLIGHT as u32;
    let pool = DescriptorPool::new(
        device,
        n,
        &[vk::DescriptorPoolSize { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, descriptor_count: n }],
    )?;
    let sets = pool.allocate(&[set_layout.raw; FRAMES_IN_FLIGHT])?;
    let sets = PerFrame::new(|slot| Ok::<_, crate::vk::Error>(sets[slot.index()]))?;
    Ok((set_layout, pool, sets))
}

#[cfg(test)]
mod tests {
    use super::fit_rect;

    // If this fails, the layer view stretches the square layer, is not centred, or overflows the
    // window (a wide window letterboxes left and right, a tall one top and bottom).
    #[test]
    fn fit_rect_keeps_aspect_and_centres() {
        assert_eq!(fit_rect((512, 512), (1280, 720)), [280, 0, 720, 720]);
        assert_eq!(fit_rect((512, 512), (160, 120)), [20, 0, 120, 120]);
        assert_eq!(fit_rect((512, 512), (300, 500)), [0, 100, 300, 300]);
        assert_eq!(fit_rect((512, 512), (256, 256)), [0, 0, 256, 256]);
        // A non-square content: 2:1 into a square window fills the width.
        assert_eq!(fit_rect((200, 100), (400, 400)), [0, 100, 400, 200]);
        assert_eq!(fit_rect((100, 200), (400, 100)), [175, 0, 50, 100]);
        // An odd leftover splits with the extra pixel on the far side.
        assert_eq!(fit_rect((1, 1), (5, 2)), [1, 0, 2, 2]);
    }

    // If this fails, a minimised window (0 pixels) or an empty layer divides by zero or panics.
    #[test]
    fn fit_rect_of_nothing_is_empty() {
        assert_eq!(fit_rect((0, 512), (100, 100)), [0; 4]);
        assert_eq!(fit_rect((512, 512), (0, 100)), [0; 4]);
        // Extreme aspect: never a zero side inside a real window.
        assert_eq!(fit_rect((1, 100_000), (100, 100)), [49, 0, 1, 100]);
    }
}
