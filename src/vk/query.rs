//! GPU timestamps and pipeline statistics: one set of query pools per frame in flight, read back
//! after that frame's fence has signalled, so reading never stalls the GPU (S22).

use std::sync::Arc;

use ash::vk;

use super::{Device, Result, VkResultExt};

/// Timestamps named by the pass that ends at them. Scope `i` spans marks `i` to `i + 1`. Where
/// the device has pipeline-statistics queries, also shader invocation counts of named scopes.
pub struct Timestamps {
    pool: vk::QueryPool,
    capacity: u32,
    names: Vec<&'static str>,
    stats: Option<vk::QueryPool>,
    /// Names of the statistics scopes begun this frame, in order; `stats_open`: one is open.
    stats_names: Vec<&'static str>,
    stats_open: bool,
    device: Arc<Device>,
}

/// One pass's GPU time in one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PassTime {
    pub name: &'static str,
    pub ms: f64,
    /// When the pass began on the GPU's clock, ms (only differences between frames mean anything).
    pub start_ms: f64,
}

/// Shader invocations of one scope in one frame (pipeline-statistics queries).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PassStats {
    pub name: &'static str,
    pub vertex_invocations: u64,
    /// Counts may include helper invocations (the spec allows it), so they are an upper bound.
    pub fragment_invocations: u64,
}

/// The statistics each query records, in the order their results are written.
const STATISTICS: vk::QueryPipelineStatisticFlags = vk::QueryPipelineStatisticFlags::from_raw(
    vk::QueryPipelineStatisticFlags::VERTEX_SHADER_INVOCATIONS.as_raw()
        | vk::QueryPipelineStatisticFlags::FRAGMENT_SHADER_INVOCATIONS.as_raw(),
);
const STATISTICS_CAPACITY: u32 = 8;

impl Timestamps {
    /// `None` when the device has no timestamps on its graphics queue.
    pub fn new(device: &Arc<Device>, capacity: u32) -> Result<Option<Self>> {
        if device.info.timestamp_valid_bits == 0 {
            return Ok(None);
        }
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(capacity);
        // SAFETY: a valid create info on a live device; destroyed in `Drop`.
        let pool = unsafe { device.raw.create_query_pool(&info, None) }.vk("vkCreateQueryPool")?;
        let stats = if device.info.pipeline_statistics {
            let info = vk::QueryPoolCreateInfo::default()
                .query_type(vk::QueryType::PIPELINE_STATISTICS)
                .query_count(STATISTICS_CAPACITY)
                .pipeline_statistics(STATISTICS);
            // SAFETY: as above.
            match unsafe { device.raw.create_query_pool(&info, None) }.vk("vkCreateQueryPool") {
                Ok(p) => Some(p),
                Err(e) => {
                    // SAFETY: the pool was created just above and never used.
                    unsafe { device.raw.destroy_query_pool(pool, None) };
                    return Err(e);
                }
            }
        } else {
            None
        };
        Ok(Some(Self {
            pool,
            capacity,
            names: Vec::new(),
            stats,
            stats_names: Vec::new(),
            stats_open: false,
            device: device.clone(),
        }))
    }

    /// Start of a command buffer: reset the pools and write the frame's first mark.
    pub fn begin(&mut self, cmd: vk::CommandBuffer) {
        self.names.clear();
        self.stats_names.clear();
        self.stats_open = false;
        // SAFETY: `cmd` is recording, outside a render pass (the frame's start); the pools belong to this
        // device.
        unsafe {
            self.device.raw.cmd_reset_query_pool(cmd, self.pool, 0, self.capacity);
            if let Some(stats) = self.stats {
                self.device.raw.cmd_reset_query_pool(cmd, stats, 0, STATISTICS_CAPACITY);
            }
        }
        self.mark(cmd, "begin");
    }

    /// Start counting shader invocations as scope `name` (within one subpass, until `end_stats`).
    /// Does nothing without pipeline-statistics queries.
    pub fn begin_stats(&mut self, cmd: vk::CommandBuffer, name: &'static str) {
        let index = self.stats_names.len() as u32;
        let Some(stats) = self.stats.filter(|_| index < STATISTICS_CAPACITY && !self.stats_open) else {
            return;
        };
        self.stats_names.push(name);
        self.stats_open = true;
        // SAFETY: `cmd` is recording; the query at `index` was reset this frame and is not active
        // (`stats_open`).
        unsafe { self.device.raw.cmd_begin_query(cmd, stats, index, vk::QueryControlFlags::empty()) };
    }

    pub fn end_stats(&mut self, cmd: vk::CommandBuffer) {
        if let (Some(stats), true) = (self.stats, self.stats_open) {
            self.stats_open = false;
            let index = self.stats_names.len() as u32 - 1;
            // SAFETY: `cmd` is recording; the query at `index` is the one begun by `begin_stats`.
            unsafe { self.device.raw.cmd_end_query(cmd, stats, index) };
        }
    }

    /// The invocation counts of the frame last recorded into this pool (after its fence).
    pub fn read_stats(&self) -> Result<Vec<PassStats>> {
        let (Some(stats), n) = (self.stats, self.stats_names.len()) else { return Ok(Vec::new()) };
        if n == 0 {
            return Ok(Vec::new());
        }
        // Two statistics per query, in bit order: vertex, then fragment invocations.
        let mut values = vec![[0u64; 2]; n];
        // SAFETY: the frame's fence was waited for before this read (`Frames::begin`), so the results are
        // available.
        unsafe { self.device.raw.get_query_pool_results(stats, 0, &mut values, vk::QueryResultFlags::TYPE_64) }
            .vk("vkGetQueryPoolResults")?;
        Ok(self
            .stats_names
            .iter()
            .zip(values)
            .map(|(&name, [vertex, fragment])| PassStats {
                name,
                vertex_invocations: vertex,
                fragment_invocations: fragment,
            })
            .collect())
    }

    /// A mark after all previous commands complete; the time since the previous mark is `name`'s.
    pub fn mark(&mut self, cmd: vk::CommandBuffer, name: &'static str) {
        let index = self.names.len() as u32;
        if index >= self.capacity {
            return;
        }
        self.names.push(name);
        // SAFETY: `cmd` is recording; `index` is below the pool's capacity (checked above).
        unsafe { self.device.raw.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, self.pool, index) };
    }

    /// The pass times of the frame last recorded into this pool. Call only after its fence signalled.
    pub fn read(&self) -> Result<Vec<PassTime>> {
        let n = self.names.len();
        if n < 2 {
            return Ok(Vec::new());
        }
        let mut ticks = vec![0u64; n];
        // SAFETY: as for the statistics: read after the slot's fence.
        unsafe { self.device.raw.get_query_pool_results(self.pool, 0, &mut ticks, vk::QueryResultFlags::TYPE_64) }
            .vk("vkGetQueryPoolResults")?;
        let bits = self.device.info.timestamp_valid_bits;
        let mask = if bits >= 64 { u64::MAX } else { (1u64 << bits) - 1 };
        let period = f64::from(self.device.info.timestamp_period_ns);
        Ok((1..n)
            .map(|i| PassTime {
                name: self.names[i],
                ms: ((ticks[i] & mask).wrapping_sub(ticks[i - 1] & mask) & mask) as f64 * period * 1e-6,
                start_ms: (ticks[i - 1] & mask) as f64 * period * 1e-6,
            })
            .collect())
    }
}

impl Drop for Timestamps {
    fn drop(&mut self) {
        // SAFETY: the owning frame slot was waited for (Frames' `Drop` waits for idle first).
        unsafe {
            self.device.raw.destroy_query_pool(self.pool, None);
            if let Some(stats) = self.stats {
                self.device.raw.destroy_query_pool(stats, None);
            }
        }
    }
}
