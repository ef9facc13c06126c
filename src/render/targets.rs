//! The main pass's render targets: multisampled linear HDR colour and depth, resolved into a
//! single-sample image (S13), and the render pass that draws into them, with its subpass
//! dependencies and the hazards they cover.

use std::sync::Arc;

use ash::vk;

use crate::vk::image::ImageDesc;
use crate::vk::render_pass::{Framebuffer, RenderPass};
use crate::vk::{Device, Image, ImageView, Result};

/// Linear HDR colour: shading results above 1 survive into EXR output and blending.
pub const COLOUR_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
/// Float depth for reversed Z (1 at the near plane, 0 at infinity).
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// Who reads the resolved image after the pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Consumer {
    /// Copied to a host buffer (headless rendering).
    Readback,
    /// Sampled by the present pass (the viewer).
    Present,
}

pub struct MainPass {
    pub raw: RenderPass,
    pub samples: vk::SampleCountFlags,
    pub consumer: Consumer,
}

impl MainPass {
    pub fn new(device: &Arc<Device>, samples: vk::SampleCountFlags, consumer: Consumer) -> Result<Self> {
        let msaa = samples != vk::SampleCountFlags::TYPE_1;
        let final_layout = match consumer {
            Consumer::Readback => vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            Consumer::Present => vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        };
        let colour = vk::AttachmentDescription::default()
            .format(COLOUR_FORMAT)
            .samples(samples)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            // Multisampled colour lives only until the resolve at the end of the subpass.
            .store_op(if msaa { vk::AttachmentStoreOp::DONT_CARE } else { vk::AttachmentStoreOp::STORE })
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(if msaa { vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL } else { final_layout });
        let depth = vk::AttachmentDescription::default()
            .format(DEPTH_FORMAT)
            .samples(samples)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::DONT_CARE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL);
        let resolve = vk::AttachmentDescription::default()
            .format(COLOUR_FORMAT)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(vk::AttachmentLoadOp::DONT_CARE)
            .store_op(vk::AttachmentStoreOp::STORE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(final_layout);
        let mut attachments = vec![colour, depth];
        if msaa {
            attachments.push(resolve);
        }
        let colour_ref = [vk::AttachmentReference { attachment: 0, layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL }];
        let depth_ref =
            vk::AttachmentReference { attachment: 1, layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL };
        let resolve_ref =
            [vk::AttachmentReference { attachment: 2, layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL }];
        let mut subpass = vk::SubpassDescription::default()
            .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
            .color_attachments(&colour_ref)
            .depth_stencil_attachment(&depth_ref);
        if msaa {
            subpass = subpass.resolve_attachments(&resolve_ref);
        }
        let dependencies = [
            // Before: the previous frame used the same attachments. Its colour/depth writes must
            // finish before ours (write-after-write), and its read of the resolved image (present
            // pass sampling or readback copy) before we overwrite it (write-after-read). The shadow
            // pass's depth writes are ordered by that pass's own dependencies.
            vk::SubpassDependency::default()
                .src_subpass(vk::SUBPASS_EXTERNAL)
                .dst_subpass(0)
                .src_stage_mask(
                    vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT
                        | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS
                        | vk::PipelineStageFlags::FRAGMENT_SHADER
                        | vk::PipelineStageFlags::TRANSFER,
                )
                .src_access_mask(
                    vk::AccessFlags::COLOR_ATTACHMENT_WRITE | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
                )
                .dst_stage_mask(
                    vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT
                        | vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS
                        | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS,
                )
                .dst_access_mask(
                    vk::AccessFlags::COLOR_ATTACHMENT_READ
                        | vk::AccessFlags::COLOR_ATTACHMENT_WRITE
                        | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ
                        | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
                ),
            // After: the resolved image is read by the present pass's fragment shader or copied to
            // the host (read-after-write).
            vk::SubpassDependency::default()
                .src_subpass(0)
                .dst_subpass(vk::SUBPASS_EXTERNAL)
                .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags::FRAGMENT_SHADER | vk::PipelineStageFlags::TRANSFER)
                .dst_access_mask(vk::AccessFlags::SHADER_READ | vk::AccessFlags::TRANSFER_READ),
        ];
        let subpasses = [subpass];
        let info = vk::RenderPassCreateInfo::default()
            .attachments(&attachments)
            .subpasses(&subpasses)
            .dependencies(&dependencies);
        Ok(Self { raw: RenderPass::new(device, &info)?, samples, consumer })
    }
}

/// The attachments of one main pass at one size. Recreated on resize.
pub struct Targets {
    pub extent: vk::Extent2D,
    pub framebuffer: Framebuffer,
    /// The single-sample linear result: the resolve target, or the colour target without MSAA.
    pub resolved: (Image, ImageView),
    _msaa_colour: Option<(Image, ImageView)>,
    _depth: (Image, ImageView),
}

impl Targets {
    pub fn new(device: &Arc<Device>, pass: &MainPass, extent: vk::Extent2D) -> Result<Self> {
        let msaa = pass.samples != vk::SampleCountFlags::TYPE_1;
        let make = |name: &str, format, usage, samples| -> Result<(Image, ImageView)> {
            let image = Image::new(device, name, ImageDesc { samples, ..ImageDesc::new_2d(extent, format, usage) })?;
            let view = image.view(name)?;
            Ok((image, view))
        };
        let resolved_usage =
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC | vk::ImageUsageFlags::SAMPLED;
        let resolved = make("resolved colour", COLOUR_FORMAT, resolved_usage, vk::SampleCountFlags::TYPE_1)?;
        let msaa_colour = if msaa {
            Some(make(
                "msaa colour",
                COLOUR_FORMAT,
                vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSIENT_ATTACHMENT,
                pass.samples,
            )?)
        } else {
            None
        };
        let depth = make("depth", DEPTH_FORMAT, vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT, pass.samples)?;
        let views: Vec<vk::ImageView> = match &msaa_colour {
            Some((_, colour)) => vec![colour.raw, depth.1.raw, resolved.1.raw],
            None => vec![resolved.1.raw, depth.1.raw],
        };
        let framebuffer = Framebuffer::new(device, &pass.raw, &views, extent)?;
        Ok(Self { extent, framebuffer, resolved, _msaa_colour: msaa_colour, _depth: depth })
    }
}
