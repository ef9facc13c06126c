//! Images with their memory, image views and samplers, each destroyed by its own `Drop`.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};

use super::{Device, Error, Result, VkResultExt};

/// What an image is for; everything `vkCreateImage` needs.
#[derive(Clone, Copy, Debug)]
pub struct ImageDesc {
    pub extent: vk::Extent2D,
    pub format: vk::Format,
    pub usage: vk::ImageUsageFlags,
    pub samples: vk::SampleCountFlags,
    pub mip_levels: u32,
    pub layers: u32,
}

impl ImageDesc {
    pub fn new_2d(extent: vk::Extent2D, format: vk::Format, usage: vk::ImageUsageFlags) -> Self {
        Self { extent, format, usage, samples: vk::SampleCountFlags::TYPE_1, mip_levels: 1, layers: 1 }
    }
}

pub struct Image {
    pub raw: vk::Image,
    pub desc: ImageDesc,
    allocation: Option<Allocation>,
    device: Arc<Device>,
}

pub fn aspect_of(format: vk::Format) -> vk::ImageAspectFlags {
    match format {
        vk::Format::D32_SFLOAT | vk::Format::D16_UNORM | vk::Format::X8_D24_UNORM_PACK32 => vk::ImageAspectFlags::DEPTH,
        vk::Format::D24_UNORM_S8_UINT | vk::Format::D32_SFLOAT_S8_UINT => {
            vk::ImageAspectFlags::DEPTH | vk::ImageAspectFlags::STENCIL
        }
        _ => vk::ImageAspectFlags::COLOR,
    }
}

impl Image {
    pub fn new(device: &Arc<Device>, name: &str, desc: ImageDesc) -> Result<Self> {
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(desc.format)
            .extent(vk::Extent3D { width: desc.extent.width, height: desc.extent.height, depth: 1 })
            .mip_levels(desc.mip_levels)
            .array_layers(desc.layers)
            .samples(desc.samples)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_image(&info, None) }.vk("vkCreateImage")?;
        device.set_name(raw, name);
        // SAFETY: `raw` was created just above on this device.
        let requirements = unsafe { device.raw.get_image_memory_requirements(raw) };
        let allocation = device.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(source) => {
                // SAFETY: `raw` was created just above and never used.
                unsafe { device.raw.destroy_image(raw, None) };
                return Err(Error::Alloc { name: name.into(), source });
            }
        };
        let image = Self { raw, desc, allocation: Some(allocation), device: device.clone() };
        if let Some(a) = &image.allocation {
            // SAFETY: the allocation was made for this object's requirements and is bound once, before any
            // use.
            unsafe { device.raw.bind_image_memory(raw, a.memory(), a.offset()) }.vk("vkBindImageMemory")?;
        }
        Ok(image)
    }

    pub fn aspect(&self) -> vk::ImageAspectFlags {
        aspect_of(self.desc.format)
    }

    /// Every mip level and layer.
    pub fn full_range(&self) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange {
            aspect_mask: self.aspect(),
            base_mip_level: 0,
            level_count: self.desc.mip_levels,
            base_array_layer: 0,
            layer_count: self.desc.layers,
        }
    }

    /// A view of all levels; `D2_ARRAY` when the image has several layers.
    pub fn view(&self, name: &str) -> Result<ImageView> {
        let view_type =
            if self.desc.layers > 1 { vk::ImageViewType::TYPE_2D_ARRAY } else { vk::ImageViewType::TYPE_2D };
        ImageView::new(&self.device, name, self.raw, self.desc.format, view_type, self.full_range())
    }

    /// A single-layer, single-level view (a render target for one layer of an array).
    pub fn layer_view(&self, name: &str, layer: u32) -> Result<ImageView> {
        let range = vk::ImageSubresourceRange {
            aspect_mask: self.aspect(),
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: layer,
            layer_count: 1,
        };
        ImageView::new(&self.device, name, self.raw, self.desc.format, vk::ImageViewType::TYPE_2D, range)
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        // SAFETY: made by this device, which outlives it (every resource holds an `Arc<Device>`); its owner
        // drops it only once the GPU is done with it (`Frames::defer`, or after waiting for idle).
        unsafe { self.device.raw.destroy_image(self.raw, None) };
        if let Some(a) = self.allocation.take() {
            let _ = self.device.allocator().free(a);
        }
    }
}

pub struct ImageView {
    pub raw: vk::ImageView,
    device: Arc<Device>,
}

impl ImageView {
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        image: vk::Image,
        format: vk::Format,
        view_type: vk::ImageViewType,
        range: vk::ImageSubresourceRange,
    ) -> Result<Self> {
        let info = vk::ImageViewCreateInfo::default()
            .image(image)
            .view_type(view_type)
            .format(format)
            .subresource_range(range);
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_image_view(&info, None) }.vk("vkCreateImageView")?;
        device.set_name(raw, name);
        Ok(Self { raw, device: device.clone() })
    }
}

impl Drop for ImageView {
    fn drop(&mut self) {
        // SAFETY: made by this device, which outlives it (every resource holds an `Arc<Device>`); its owner
        // drops it only once the GPU is done with it (`Frames::defer`, or after waiting for idle).
        unsafe { self.device.raw.destroy_image_view(self.raw, None) };
    }
}
