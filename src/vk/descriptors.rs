//! Descriptor set layouts, pools and the writes that fill sets.

use std::sync::Arc;

use ash::vk;

use super::{Device, Result, VkResultExt};

pub struct DescriptorSetLayout {
    pub raw: vk::DescriptorSetLayout,
    device: Arc<Device>,
}

impl DescriptorSetLayout {
    pub fn new(device: &Arc<Device>, bindings: &[vk::DescriptorSetLayoutBinding<'_>]) -> Result<Self> {
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(bindings);
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_descriptor_set_layout(&info, None) }.vk("vkCreateDescriptorSetLayout")?;
        Ok(Self { raw, device: device.clone() })
    }
}

impl Drop for DescriptorSetLayout {
    fn drop(&mut self) {
        // SAFETY: made by this device, which outlives it (every resource holds an `Arc<Device>`); its owner
        // drops it only once the GPU is done with it (`Frames::defer`, or after waiting for idle).
        unsafe { self.device.raw.destroy_descriptor_set_layout(self.raw, None) };
    }
}

/// A pool sized exactly for what the renderer allocates from it; sets die with the pool.
pub struct DescriptorPool {
    pub raw: vk::DescriptorPool,
    device: Arc<Device>,
}

impl DescriptorPool {
    pub fn new(device: &Arc<Device>, max_sets: u32, sizes: &[vk::DescriptorPoolSize]) -> Result<Self> {
        let sizes: Vec<_> = sizes.iter().copied().filter(|s| s.descriptor_count > 0).collect();
        let info = vk::DescriptorPoolCreateInfo::default().max_sets(max_sets.max(1)).pool_sizes(&sizes);
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_descriptor_pool(&info, None) }.vk("vkCreateDescriptorPool")?;
        Ok(Self { raw, device: device.clone() })
    }

    pub fn allocate(&self, layouts: &[vk::DescriptorSetLayout]) -> Result<Vec<vk::DescriptorSet>> {
        let info = vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.raw).set_layouts(layouts);
        // SAFETY: the layouts are live and the pool was sized for these sets by its owner.
        unsafe { self.device.raw.allocate_descriptor_sets(&info) }.vk("vkAllocateDescriptorSets")
    }
}

impl Drop for DescriptorPool {
    fn drop(&mut self) {
        // SAFETY: made by this device, which outlives it (every resource holds an `Arc<Device>`); its owner
        // drops it only once the GPU is done with it (`Frames::defer`, or after waiting for idle).
        unsafe { self.device.raw.destroy_descriptor_pool(self.raw, None) };
    }
}

/// One binding of a layout, visible to the given stages.
pub fn binding(
    index: u32,
    kind: vk::DescriptorType,
    stages: vk::ShaderStageFlags,
) -> vk::DescriptorSetLayoutBinding<'static> {
    vk::DescriptorSetLayoutBinding::default()
        .binding(index)
        .descriptor_type(kind)
        .descriptor_count(1)
        .stage_flags(stages)
}

/// Point `set.binding` at a whole buffer.
pub fn write_buffer(
    device: &Device,
    set: vk::DescriptorSet,
    binding: u32,
    kind: vk::DescriptorType,
    buffer: vk::Buffer,
) {
    let info = [vk::DescriptorBufferInfo { buffer, offset: 0, range: vk::WHOLE_SIZE }];
    let write =
        [vk::WriteDescriptorSet::default().dst_set(set).dst_binding(binding).descriptor_type(kind).buffer_info(&info)];
    // SAFETY: the set and what it points at are live; a set is written only while no submitted frame uses it
    // (one set per frame in flight, before the first frame, or after waiting for idle).
    unsafe { device.raw.update_descriptor_sets(&write, &[]) };
}

/// Point `set.binding` at a sampled image in SHADER_READ_ONLY_OPTIMAL.
pub fn write_image(device: &Device, set: vk::DescriptorSet, binding: u32, view: vk::ImageView, sampler: vk::Sampler) {
    write_images(device, set, binding, view, sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL);
}

/// Point `set.binding` at a storage image (read and written in GENERAL).
pub fn write_storage_image(device: &Device, set: vk::DescriptorSet, binding: u32, view: vk::ImageView) {
    write_images(device, set, binding, view, vk::Sampler::null(), vk::ImageLayout::GENERAL);
}

/// Point `set.binding` at a sampled image (`sampler` non-null) or a storage image (null), in `layout`.
pub fn write_images(
    device: &Device,
    set: vk::DescriptorSet,
    binding: u32,
    view: vk::ImageView,
    sampler: vk::Sampler,
    layout: vk::ImageLayout,
) {
    let info = [vk::DescriptorImageInfo { sampler, image_view: view, image_layout: layout }];
    let kind = if sampler == vk::Sampler::null() {
        vk::DescriptorType::STORAGE_IMAGE
    } else {
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER
    };
    let write =
        [vk::WriteDescriptorSet::default().dst_set(set).dst_binding(binding).descriptor_type(kind).image_info(&info)];
    // SAFETY: the set and what it points at are live; a set is written only while no submitted frame uses it
    // (one set per frame in flight, before the first frame, or after waiting for idle).
    unsafe { device.raw.update_descriptor_sets(&write, &[]) };
}
