//! Shader modules from the SPIR-V that build.rs compiled into OUT_DIR and the binary embeds.

use std::sync::Arc;

use ash::vk;

use super::{Device, Error, Result, VkResultExt};

pub struct ShaderModule {
    pub raw: vk::ShaderModule,
    /// The source's file name (`lit_shadow.frag`): the module's debug name, and part of the name
    /// of every pipeline made from it.
    pub name: String,
    device: Arc<Device>,
}

impl ShaderModule {
    /// `read_spv` checks the magic number and fixes the alignment of the embedded bytes.
    pub fn new(device: &Arc<Device>, name: &str, spirv: &[u8]) -> Result<Self> {
        let words = ash::util::read_spv(&mut std::io::Cursor::new(spirv))
            .map_err(|source| Error::Shader { name: name.into(), source })?;
        let info = vk::ShaderModuleCreateInfo::default().code(&words);
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_shader_module(&info, None) }.vk("vkCreateShaderModule")?;
        device.set_name(raw, name);
        Ok(Self { raw, name: name.into(), device: device.clone() })
    }
}

impl Drop for ShaderModule {
    fn drop(&mut self) {
        // SAFETY: made by this device, which outlives it (every resource holds an `Arc<Device>`); its owner
        // drops it only once the GPU is done with it (`Frames::defer`, or after waiting for idle).
        unsafe { self.device.raw.destroy_shader_module(self.raw, None) };
    }
}
