//! `ashlight info`: the Vulkan devices and the limits the renderer relies on.

use anyhow::bail;
use ash::vk;

use super::{GpuArgs, validation_wanted};
use crate::vk::{Instance, InstanceRequest};

pub(super) fn run(args: &GpuArgs) -> anyhow::Result<()> {
    let instance = Instance::new(&InstanceRequest { validation: validation_wanted(args), extensions: Vec::new() })?;
    let devices = crate::vk::device::enumerate(&instance)?;
    if devices.is_empty() {
        bail!("the Vulkan loader lists no devices");
    }
    for (i, (_, d)) in devices.iter().enumerate() {
        let v = d.api_version;
        println!("device {i}: {} ({})", d.name, d.type_name());
        println!("  driver:                 {}", d.driver);
        println!(
            "  Vulkan:                 {}.{}.{}",
            vk::api_version_major(v),
            vk::api_version_minor(v),
            vk::api_version_patch(v)
        );
        let samples: Vec<String> = [1u32, 2, 4, 8, 16, 32, 64]
            .into_iter()
            .filter(|&n| d.sample_counts.contains(vk::SampleCountFlags::from_raw(n)))
            .map(|n| n.to_string())
            .collect();
        println!("  MSAA (colour & depth):  {}", samples.join(", "));
        println!("  max image array layers: {}", d.max_image_array_layers);
        println!("  max 2D image side:      {}", d.max_image_dimension_2d);
        println!("  max push constants:     {} bytes", d.max_push_constants_size);
        println!("  max storage buffer:     {} bytes", d.max_storage_buffer_range);
        println!(
            "  timestamps:             {} valid bits, {} ns per tick",
            d.timestamp_valid_bits, d.timestamp_period_ns
        );
        println!("  pipeline statistics:    {}", d.pipeline_statistics);
        println!("  depth bias clamp:       {}", d.depth_bias_clamp);
    }
    Ok(())
}
