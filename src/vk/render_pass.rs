//! Render pass and framebuffer objects. The passes themselves (attachments, subpass dependencies
//! and the hazards they cover) are written next to the technique that uses them in `render/`.

use std::sync::Arc;

use ash::vk;

use super::{Device, Result, VkResultExt};

pub struct RenderPass {
    pub raw: vk::RenderPass,
    device: Arc<Device>,
}

impl RenderPass {
    pub fn new(device: &Arc<Device>, info: &vk::RenderPassCreateInfo<'_>) -> Result<Self> {
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_render_pass(info, None) }.vk("vkCreateRenderPass")?;
        Ok(Self { raw, device: device.clone() })
    }
}

impl Drop for RenderPass {
    fn drop(&mut self) {
        // SAFETY: made by this device, which outlives it (every resource holds an `Arc<Device>`); its owner
        // drops it only once the GPU is done with it (`Frames::defer`, or after waiting for idle).
        unsafe { self.device.raw.destroy_render_pass(self.raw, None) };
    }
}

pub struct Framebuffer {
    pub raw: vk::Framebuffer,
    pub extent: vk::Extent2D,
    device: Arc<Device>,
}

impl Framebuffer {
    pub fn new(
        device: &Arc<Device>,
        pass: &RenderPass,
        attachments: &[vk::ImageView],
        extent: vk::Extent2D,
    ) -> Result<Self> {
        Self::layered(device, pass, attachments, extent, 1)
    }

    /// A framebuffer over `layers` array layers (a vertex shader picks one with gl_Layer).
    pub fn layered(
        device: &Arc<Device>,
        pass: &RenderPass,
        attachments: &[vk::ImageView],
        extent: vk::Extent2D,
        layers: u32,
    ) -> Result<Self> {
        let info = vk::FramebufferCreateInfo::default()
            .render_pass(pass.raw)
            .attachments(attachments)
            .width(extent.width)
            .height(extent.height)
            .layers(layers);
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_framebuffer(&info, None) }.vk("vkCreateFramebuffer")?;
        Ok(Self { raw, extent, device: device.clone() })
    }
}

impl Drop for Framebuffer {
    fn drop(&mut self) {
        // SAFETY: made by this device, which outlives it (every resource holds an `Arc<Device>`); its owner
        // drops it only once the GPU is done with it (`Frames::defer`, or after waiting for idle).
        unsafe { self.device.raw.destroy_framebuffer(self.raw, None) };
    }
}
