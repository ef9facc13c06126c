//! The present pass (viewer only): copies the resolved linear image onto an sRGB swapchain image
//! with a full-screen triangle; the swapchain format encodes to sRGB once (S13).

use std::sync::Arc;

use ash::vk;

use crate::vk::descriptors::{DescriptorPool, DescriptorSetLayout, binding, write_image};
use crate::vk::frame::FRAMES_IN_FLIGHT;
use crate::vk::pipeline::{Blend, GraphicsDesc, Pipeline, PipelineLayout, set_viewport};
use crate::vk::render_pass::{Framebuffer, RenderPass};
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, Result, Sampler};

pub struct Present {
    pipeline: Pipeline,
    layout: PipelineLayout,
    sets: Vec<vk::DescriptorSet>,
    _pool: DescriptorPool,
    _set_layout: DescriptorSetLayout,
    sampler: Sampler,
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

        let set_layout = DescriptorSetLayout::new(
            device,
            &[binding(0, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT)],
        )?;
        let layout = PipelineLayout::new(device, &[set_layout.raw], &[])?;
        let n = FRAMES_IN_FLIGHT as u32;
        let pool = DescriptorPool::new(
            device,
            n,
            &[vk::DescriptorPoolSize { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, descriptor_count: n }],
        )?;
        let sets = pool.allocate(&[set_layout.raw; FRAMES_IN_FLIGHT])?;
        let sampler = Sampler::new(
            device,
            &vk::SamplerCreateInfo::default()
                .mag_filter(vk::Filter::NEAREST)
                .min_filter(vk::Filter::NEAREST)
                .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE),
        )?;
        let vert =
            ShaderModule::new(device, "present.vert", include_bytes!(concat!(env!("OUT_DIR"), "/present.vert.spv")))?;
        let frag =
            ShaderModule::new(device, "present.frag", include_bytes!(concat!(env!("OUT_DIR"), "/present.frag.spv")))?;
        let pipeline = Pipeline::graphics(
            device,
            &GraphicsDesc {
                vertex: &vert,
                fragment: Some(&frag),
                specialization: None,
                vertex_bindings: &[],
                vertex_attributes: &[],
                cull: vk::CullModeFlags::NONE,
                depth_test: false,
                depth_write: false,
                depth_compare: vk::CompareOp::ALWAYS,
                dynamic_depth_bias: false,
                depth_clamp: false,
                blend: Blend::Opaque,
                samples: vk::SampleCountFlags::TYPE_1,
                layout: layout.raw,
                render_pass: pass.raw,
            },
        )?;
        Ok(Self { pipeline, layout, sets, _pool: pool, _set_layout: set_layout, sampler, pass, device: device.clone() })
    }

    /// Record the present pass for frame slot `slot`, sampling `resolved` into `framebuffer`.
    /// The slot's set is rewritten each frame: its previous use has completed (the caller waited
    /// on that slot's fence), and the resolved image may have been recreated since.
    pub fn record(&self, cmd: vk::CommandBuffer, slot: usize, resolved: vk::ImageView, framebuffer: &Framebuffer) {
        let d = &self.device.raw;
        let set = self.sets[slot % self.sets.len()];
        write_image(&self.device, set, 0, resolved, self.sampler.raw);
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(self.pass.raw)
            .framebuffer(framebuffer.raw)
            .render_area(vk::Rect2D { offset: vk::Offset2D::default(), extent: framebuffer.extent });
        unsafe {
            d.cmd_begin_render_pass(cmd, &begin, vk::SubpassContents::INLINE);
            set_viewport(&self.device, cmd, framebuffer.extent);
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline.raw);
            d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, self.layout.raw, 0, &[set], &[]);
            d.cmd_draw(cmd, 3, 1, 0, 0);
            d.cmd_end_render_pass(cmd);
        }
    }
}
