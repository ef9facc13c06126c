//! Buffers with their memory: created, bound and freed together; every allocation is named so
//! gpu-allocator's leak report says what leaked.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};

use super::{Device, Error, Result, VkResultExt};

pub struct Buffer {
    pub raw: vk::Buffer,
    pub size: vk::DeviceSize,
    allocation: Option<Allocation>,
    device: Arc<Device>,
}

impl Buffer {
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        size: vk::DeviceSize,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Self> {
        let info =
            vk::BufferCreateInfo::default().size(size.max(4)).usage(usage).sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_buffer(&info, None) }.vk("vkCreateBuffer")?;
        // SAFETY: `raw` was created just above on this device.
        let requirements = unsafe { device.raw.get_buffer_memory_requirements(raw) };
        let allocation = device.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(source) => {
                // SAFETY: `raw` was created just above and never used.
                unsafe { device.raw.destroy_buffer(raw, None) };
                return Err(Error::Alloc { name: name.into(), source });
            }
        };
        device.set_name(raw, name);
        let buffer = Self { raw, size, allocation: Some(allocation), device: device.clone() };
        if let Some(a) = &buffer.allocation {
            // SAFETY: the allocation was made for this object's requirements and is bound once, before any
            // use.
            unsafe { device.raw.bind_buffer_memory(raw, a.memory(), a.offset()) }.vk("vkBindBufferMemory")?;
        }
        Ok(buffer)
    }

    /// A host-visible buffer filled with `data`.
    pub fn with_data(
        device: &Arc<Device>,
        name: &str,
        data: &[u8],
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Self> {
        let mut buffer = Self::new(device, name, data.len() as u64, usage, location)?;
        buffer.write(0, data)?;
        Ok(buffer)
    }

    /// The mapped bytes (host-visible buffers only).
    pub fn mapped(&self) -> Option<&[u8]> {
        self.allocation.as_ref().and_then(|a| a.mapped_slice()).map(|s| &s[..self.size as usize])
    }

    /// The mapped memory, to write in place (`Error::Unsupported` where it is not host-visible).
    pub fn mapped_mut(&mut self) -> Result<&mut [u8]> {
        let size = self.size as usize;
        self.allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .map(|s| &mut s[..size])
            .ok_or_else(|| Error::Unsupported("write to a buffer that is not host-visible".into()))
    }

    /// Copy `data` into the mapped memory at `offset`.
    pub fn write(&mut self, offset: usize, data: &[u8]) -> Result<()> {
        let size = self.size as usize;
        let slice = self
            .allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .ok_or_else(|| Error::Unsupported("write to a buffer that is not host-visible".into()))?;
        let end = offset + data.len();
        if end > size {
            return Err(Error::Unsupported(format!("buffer write of {end} bytes past its size {size}")));
        }
        slice[offset..end].copy_from_slice(data);
        Ok(())
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: made by this device, which outlives it (every resource holds an `Arc<Device>`); its owner
        // drops it only once the GPU is done with it (`Frames::defer`, or after waiting for idle).
        unsafe { self.device.raw.destroy_buffer(self.raw, None) };
        if let Some(a) = self.allocation.take() {
            let _ = self.device.allocator().free(a);
        }
    }
}
