//! Samplers from one cache on the device, one per description (as Granite's stock samplers and
//! kajiya's sampler map): a pass asks for what it samples with and gets the same handle as every
//! other pass that asked for the same. The device owns them and destroys them before itself, so
//! a handle stays valid as long as anything holding the `Arc<Device>` lives.

use std::collections::HashMap;
use std::sync::Mutex;

use ash::vk;

use super::{Device, Result, VkResultExt};

/// Everything that distinguishes the renderer's samplers. Hashable, unlike
/// `vk::SamplerCreateInfo`; the same filter is used for magnification and minification.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SamplerDesc {
    pub filter: vk::Filter,
    pub mipmap: vk::SamplerMipmapMode,
    /// u, v, w.
    pub address: [vk::SamplerAddressMode; 3],
    pub border: vk::BorderColor,
    /// Depth comparison (a `sampler2DArrayShadow`), or none.
    pub compare: Option<vk::CompareOp>,
    /// Sample every mip level (else level 0 only).
    pub all_levels: bool,
    /// Anisotropic filtering up to this many samples, where the device supports it.
    pub max_anisotropy: Option<u8>,
}

impl SamplerDesc {
    /// Nearest texel, clamped to the edge, one level: full-screen copies.
    pub const NEAREST_CLAMP: SamplerDesc = SamplerDesc {
        filter: vk::Filter::NEAREST,
        mipmap: vk::SamplerMipmapMode::NEAREST,
        address: [vk::SamplerAddressMode::CLAMP_TO_EDGE; 3],
        border: vk::BorderColor::FLOAT_TRANSPARENT_BLACK,
        compare: None,
        all_levels: false,
        max_anisotropy: None,
    };

    fn create_info(&self, device: &Device) -> vk::SamplerCreateInfo<'static> {
        let anisotropy = self.max_anisotropy.filter(|_| device.info.sampler_anisotropy);
        let [u, v, w] = self.address;
        vk::SamplerCreateInfo::default()
            .mag_filter(self.filter)
            .min_filter(self.filter)
            .mipmap_mode(self.mipmap)
            .address_mode_u(u)
            .address_mode_v(v)
            .address_mode_w(w)
            .border_color(self.border)
            .compare_enable(self.compare.is_some())
            .compare_op(self.compare.unwrap_or(vk::CompareOp::NEVER))
            .max_lod(if self.all_levels { vk::LOD_CLAMP_NONE } else { 0.0 })
            .anisotropy_enable(anisotropy.is_some())
            .max_anisotropy(anisotropy.map_or(1.0, f32::from))
    }
}

/// The device's samplers by description.
#[derive(Default)]
pub(super) struct SamplerCache {
    samplers: Mutex<HashMap<SamplerDesc, vk::Sampler>>,
}

impl SamplerCache {
    pub(super) fn get(&self, device: &Device, desc: &SamplerDesc) -> Result<vk::Sampler> {
        let mut samplers = self.samplers.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(&s) = samplers.get(desc) {
            return Ok(s);
        }
        // SAFETY: the create info is complete and valid for any device (anisotropy only where
        // the device has the feature); the sampler is destroyed by `destroy`, before the device.
        let s = unsafe { device.raw.create_sampler(&desc.create_info(device), None) }.vk("vkCreateSampler")?;
        samplers.insert(*desc, s);
        Ok(s)
    }

    /// Destroy every sampler: only from `Device::drop`, after the device is idle.
    pub(super) fn destroy(&self, raw: &ash::Device) {
        let mut samplers = self.samplers.lock().unwrap_or_else(|p| p.into_inner());
        for (_, s) in samplers.drain() {
            // SAFETY: the device is idle and nothing can use a sampler once the device drops.
            unsafe { raw.destroy_sampler(s, None) };
        }
    }
}
