//! The GPU copy of a frame's `ClusterLists`: its clusters and their light indices, two
//! host-visible storage buffers per frame in flight, bound in that frame's set. A buffer grows
//! (to the next power of two) when a frame's lists outgrow it, which is safe without deferring
//! the old one: `Frames::begin` has waited for the slot's previous frame, the only one that read
//! it, and the slot's descriptor set is rewritten before this frame records.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::ClusterLists;
use crate::render::constants::{BINDING_CLUSTER_LIGHTS, BINDING_CLUSTERS};
use crate::render::gpu_types::GpuCluster;
use crate::vk::descriptors::write_buffer;
use crate::vk::{Buffer, Device, Result};

pub struct ClusterBuffers {
    clusters: Buffer,
    lights: Buffer,
    slot: usize,
}

impl ClusterBuffers {
    /// Buffers for frame slot `slot`, bound at their bindings of `set`, sized for one cluster
    /// listing `lights` lights (they grow on demand).
    pub fn new(device: &Arc<Device>, set: vk::DescriptorSet, slot: usize, lights: usize) -> Result<Self> {
        let clusters = storage(device, &format!("light clusters {slot}"), size_of::<GpuCluster>())?;
        let lights = storage(device, &format!("cluster lights {slot}"), 4 * lights.max(1))?;
        let buffers = Self { clusters, lights, slot };
        buffers.bind(device, set);
        Ok(buffers)
    }

    /// Copy `lists` in, growing a buffer (and rebinding it in `set`) where they do not fit.
    pub fn write(&mut self, device: &Arc<Device>, set: vk::DescriptorSet, lists: &ClusterLists) -> Result<()> {
        let clusters: &[u8] = bytemuck::cast_slice(&lists.clusters);
        let lights: &[u8] = bytemuck::cast_slice(&lists.lights);
        let mut grown = false;
        if clusters.len() as u64 > self.clusters.size {
            self.clusters =
                storage(device, &format!("light clusters {}", self.slot), clusters.len().next_power_of_two())?;
            grown = true;
        }
        if lights.len() as u64 > self.lights.size {
            self.lights = storage(device, &format!("cluster lights {}", self.slot), lights.len().next_power_of_two())?;
            grown = true;
        }
        if grown {
            self.bind(device, set);
        }
        self.clusters.write(0, clusters)?;
        if !lights.is_empty() {
            self.lights.write(0, lights)?;
        }
        Ok(())
    }

    fn bind(&self, device: &Device, set: vk::DescriptorSet) {
        write_buffer(device, set, BINDING_CLUSTERS, vk::DescriptorType::STORAGE_BUFFER, self.clusters.raw);
        write_buffer(device, set, BINDING_CLUSTER_LIGHTS, vk::DescriptorType::STORAGE_BUFFER, self.lights.raw);
    }
}

fn storage(device: &Arc<Device>, name: &str, bytes: usize) -> Result<Buffer> {
    Buffer::new(device, name, bytes as u64, vk::BufferUsageFlags::STORAGE_BUFFER, MemoryLocation::CpuToGpu)
}
