//! GPU timestamps: one query pool per frame in flight, read back after that frame's fence has
//! signalled, so reading never stalls the GPU (S22).

use std::sync::Arc;

use ash::vk;

use super::{Device, Result, VkResultExt};

/// Timestamps named by the pass that ends at them. Scope `i` spans marks `i` to `i + 1`.
pub struct Timestamps {
    pool: vk::QueryPool,
    capacity: u32,
    names: Vec<&'static str>,
    device: Arc<Device>,
}

/// One pass's GPU time in one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PassTime {
    pub name: &'static str,
    pub ms: f64,
}

impl Timestamps {
    /// `None` when the device has no timestamps on its graphics queue.
    pub fn new(device: &Arc<Device>, capacity: u32) -> Result<Option<Self>> {
        if device.info.timestamp_valid_bits == 0 {
            return Ok(None);
        }
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(capacity);
        let pool = unsafe { device.raw.create_query_pool(&info, None) }.vk("vkCreateQueryPool")?;
        Ok(Some(Self { pool, capacity, names: Vec::new(), device: device.clone() }))
    }

    /// Start of a command buffer: reset the pool and write the frame's first mark.
    pub fn begin(&mut self, cmd: vk::CommandBuffer) {
        self.names.clear();
        unsafe { self.device.raw.cmd_reset_query_pool(cmd, self.pool, 0, self.capacity) };
        self.mark(cmd, "begin");
    }

    /// A mark after all previous commands complete; the time since the previous mark is `name`'s.
    pub fn mark(&mut self, cmd: vk::CommandBuffer, name: &'static str) {
        let index = self.names.len() as u32;
        if index >= self.capacity {
            return;
        }
        self.names.push(name);
        unsafe { self.device.raw.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, self.pool, index) };
    }

    /// The pass times of the frame last recorded into this pool. Call only after its fence signalled.
    pub fn read(&self) -> Result<Vec<PassTime>> {
        let n = self.names.len();
        if n < 2 {
            return Ok(Vec::new());
        }
        let mut ticks = vec![0u64; n];
        unsafe { self.device.raw.get_query_pool_results(self.pool, 0, &mut ticks, vk::QueryResultFlags::TYPE_64) }
            .vk("vkGetQueryPoolResults")?;
        let bits = self.device.info.timestamp_valid_bits;
        let mask = if bits >= 64 { u64::MAX } else { (1u64 << bits) - 1 };
        let period = f64::from(self.device.info.timestamp_period_ns);
        Ok((1..n)
            .map(|i| PassTime {
                name: self.names[i],
                ms: ((ticks[i] & mask).wrapping_sub(ticks[i - 1] & mask) & mask) as f64 * period * 1e-6,
            })
            .collect())
    }
}

impl Drop for Timestamps {
    fn drop(&mut self) {
        unsafe { self.device.raw.destroy_query_pool(self.pool, None) };
    }
}
