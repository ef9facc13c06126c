//! Physical-device choice (discrete > integrated > virtual > CPU, or `--device N`), the logical
//! device with its one graphics queue, and the memory allocator. The allocator is dropped before
//! the device (gpu-allocator requires it), which is dropped before the instance it holds.

use std::ffi::CStr;
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex, MutexGuard};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use super::pipeline::PipelineBuilds;
use super::sampler::{SamplerCache, SamplerDesc};
use super::{Error, Instance, Result, VkResultExt};

/// What to ask of the device.
#[derive(Clone, Default)]
pub struct DeviceRequest {
    /// Index into the physical-device list (`ashlight info`); `None`: the best one.
    pub index: Option<usize>,
    /// The queue must also present to this surface.
    pub surface: Option<(vk::SurfaceKHR, ash::khr::surface::Instance)>,
    /// Device extensions to enable (the swapchain, when windowed).
    pub extensions: Vec<&'static CStr>,
}

/// The facts about a physical device that the renderer relies on.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub name: String,
    pub device_type: vk::PhysicalDeviceType,
    pub api_version: u32,
    pub driver: String,
    /// Sample counts usable for both colour and depth framebuffer attachments.
    pub sample_counts: vk::SampleCountFlags,
    pub max_image_array_layers: u32,
    pub max_image_dimension_2d: u32,
    pub max_push_constants_size: u32,
    pub max_storage_buffer_range: u32,
    /// Nanoseconds per timestamp tick; 0 when the queue has no timestamps.
    pub timestamp_period_ns: f32,
    pub timestamp_valid_bits: u32,
    pub pipeline_statistics: bool,
    pub sampler_anisotropy: bool,
    pub depth_bias_clamp: bool,
    pub depth_clamp: bool,
    /// Vulkan 1.2 `shaderOutputLayer`: a vertex shader may write gl_Layer (layered shadow pass).
    pub shader_output_layer: bool,
}

impl DeviceInfo {
    /// The largest supported sample count not above `wanted` (1 is always supported).
    pub fn clamp_samples(&self, wanted: u32) -> vk::SampleCountFlags {
        [64, 32, 16, 8, 4, 2]
            .into_iter()
            .filter(|&n| n <= wanted)
            .map(vk::SampleCountFlags::from_raw)
            .find(|&f| self.sample_counts.contains(f))
            .unwrap_or(vk::SampleCountFlags::TYPE_1)
    }

    pub fn type_name(&self) -> &'static str {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
            vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
            vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
            vk::PhysicalDeviceType::CPU => "CPU",
            _ => "other",
        }
    }
}

pub struct Device {
    allocator: ManuallyDrop<Mutex<Allocator>>,
    pub raw: ash::Device,
    pub physical: vk::PhysicalDevice,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub info: DeviceInfo,
    samplers: SamplerCache,
    /// Every pipeline built on this device, counted and timed (`PipelineBuilds`).
    pub pipeline_builds: PipelineBuilds,
    /// Object names and command-buffer labels (`Instance::debug_utils`), else `None`.
    debug_utils: Option<ash::ext::debug_utils::Device>,
    pub instance: Arc<Instance>,
}

/// Every physical device with its facts, in the loader's order (the `--device` index).
pub fn enumerate(instance: &Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
    // SAFETY: queries of a live instance.
    let devices = unsafe { instance.raw.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
    Ok(devices.into_iter().map(|pd| (pd, describe(instance, pd))).collect())
}

fn describe(instance: &Instance, pd: vk::PhysicalDevice) -> DeviceInfo {
    let mut driver_props = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver_props);
    // SAFETY: `pd` comes from this instance; the chained struct lives until the call returns.
    unsafe { instance.raw.get_physical_device_properties2(pd, &mut props2) };
    let props = props2.properties;
    // SAFETY: as above.
    let features = unsafe { instance.raw.get_physical_device_features(pd) };
    let mut v12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut features2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut v12);
    if props.api_version >= vk::API_VERSION_1_2 {
        // SAFETY: as above; Vulkan 1.2 features are queried only where the device reports 1.2.
        unsafe { instance.raw.get_physical_device_features2(pd, &mut features2) };
    }
    let shader_output_layer = v12.shader_output_layer == vk::TRUE;
    let limits = props.limits;
    // SAFETY: as above.
    let families = unsafe { instance.raw.get_physical_device_queue_family_properties(pd) };
    let valid_bits = families
        .iter()
        .find(|f| f.queue_flags.contains(vk::QueueFlags::GRAPHICS))
        .map_or(0, |f| f.timestamp_valid_bits);
    let driver = format!(
        "{} {}",
        driver_props.driver_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        driver_props.driver_info_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
    );
    DeviceInfo {
        name: props.device_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        device_type: props.device_type,
        api_version: props.api_version,
        driver: driver.trim().to_owned(),
        sample_counts: limits.framebuffer_color_sample_counts & limits.framebuffer_depth_sample_counts,
        max_image_array_layers: limits.max_image_array_layers,
        max_image_dimension_2d: limits.max_image_dimension2_d,
        max_push_constants_size: limits.max_push_constants_size,
        max_storage_buffer_range: limits.max_storage_buffer_range,
        timestamp_period_ns: if valid_bits > 0 { limits.timestamp_period } else { 0.0 },
        timestamp_valid_bits: valid_bits,
        pipeline_statistics: features.pipeline_statistics_query == vk::TRUE,
        sampler_anisotropy: features.sampler_anisotropy == vk::TRUE,
        depth_bias_clamp: features.depth_bias_clamp == vk::TRUE,
        depth_clamp: features.depth_clamp == vk::TRUE,
        shader_output_layer,
    }
}

fn type_rank(t: vk::PhysicalDeviceType) -> u32 {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => 0,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
        vk::PhysicalDeviceType::CPU => 3,
        _ => 4,
    }
}

impl Device {
    pub fn new(instance: Arc<Instance>, request: &DeviceRequest) -> Result<Arc<Self>> {
        let all = enumerate(&instance)?;
        if all.is_empty() {
            return Err(Error::NoDriver("the Vulkan loader lists no physical devices".into()));
        }
        let queue_family_of = |pd: vk::PhysicalDevice| -> Option<u32> {
            // SAFETY: as above.
            let families = unsafe { instance.raw.get_physical_device_queue_family_properties(pd) };
            families.iter().enumerate().find_map(|(i, f)| {
                let i = i as u32;
                let graphics = f.queue_flags.contains(vk::QueueFlags::GRAPHICS);
                // SAFETY: `surface` was created on this instance and outlives the device choice.
                let present = request.surface.as_ref().is_none_or(|(surface, loader)| unsafe {
                    loader.get_physical_device_surface_support(pd, i, *surface).unwrap_or(false)
                });
                (graphics && present).then_some(i)
            })
        };
        let (physical, info, queue_family) = match request.index {
            Some(index) => {
                let (pd, info) = all.get(index).cloned().ok_or(Error::DeviceIndex { index, count: all.len() })?;
                let family = queue_family_of(pd).ok_or_else(|| {
                    Error::NoSuitableDevice(format!(
                        "device {index} ({}) has no graphics queue{}",
                        info.name,
                        if request.surface.is_some() { " that can present to the window" } else { "" }
                    ))
                })?;
                (pd, info, family)
            }
            None => {
                let mut candidates: Vec<_> =
                    all.iter().filter_map(|(pd, info)| queue_family_of(*pd).map(|f| (*pd, info.clone(), f))).collect();
                candidates.sort_by_key(|(_, info, _)| type_rank(info.device_type));
                candidates.into_iter().next().ok_or_else(|| {
                    Error::NoSuitableDevice(format!(
                        "none of the {} device(s) has a graphics queue{}",
                        all.len(),
                        if request.surface.is_some() { " that can present to the window" } else { "" }
                    ))
                })?
            }
        };

        let priorities = [1.0f32];
        let queue_info =
            [vk::DeviceQueueCreateInfo::default().queue_family_index(queue_family).queue_priorities(&priorities)];
        // Only features the renderer uses, and only where the device has them.
        let features = vk::PhysicalDeviceFeatures::default()
            .sampler_anisotropy(info.sampler_anisotropy)
            .depth_bias_clamp(info.depth_bias_clamp)
            .depth_clamp(info.depth_clamp)
            .pipeline_statistics_query(info.pipeline_statistics);
        let extensions: Vec<*const i8> = request.extensions.iter().map(|e| e.as_ptr()).collect();
        let mut v12 = vk::PhysicalDeviceVulkan12Features::default().shader_output_layer(info.shader_output_layer);
        let mut device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(&extensions)
            .enabled_features(&features);
        if info.api_version >= vk::API_VERSION_1_2 {
            device_info = device_info.push_next(&mut v12);
        }
        // SAFETY: `physical` comes from this instance; the create info and everything it points at live until
        // the call returns; the device is destroyed in `Drop`, after its allocator and samplers.
        let raw = unsafe { instance.raw.create_device(physical, &device_info, None) }.vk("vkCreateDevice")?;
        // SAFETY: queue 0 of a family the device was created with.
        let queue = unsafe { raw.get_device_queue(queue_family, 0) };

        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.raw.clone(),
            device: raw.clone(),
            physical_device: physical,
            debug_settings: gpu_allocator::AllocatorDebugSettings { log_leaks_on_shutdown: true, ..Default::default() },
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        });
        let allocator = match allocator {
            Ok(a) => a,
            Err(source) => {
                // SAFETY: nothing was created on `raw` yet (the allocator failed to start).
                unsafe { raw.destroy_device(None) };
                return Err(Error::Alloc { name: "allocator".into(), source });
            }
        };

        log::info!("using {} ({}), {}", info.name, info.type_name(), info.driver);
        let debug_utils = instance.debug_utils.then(|| ash::ext::debug_utils::Device::new(&instance.raw, &raw));
        Ok(Arc::new(Self {
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            raw,
            physical,
            queue,
            queue_family,
            info,
            samplers: SamplerCache::default(),
            pipeline_builds: PipelineBuilds::default(),
            debug_utils,
            instance,
        }))
    }

    /// The allocator. Poisoning can only follow a panic elsewhere; recover the guard then.
    pub fn allocator(&self) -> MutexGuard<'_, Allocator> {
        self.allocator.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Bytes currently allocated through gpu-allocator (for leak checks in long runs).
    pub fn allocated_bytes(&self) -> u64 {
        self.allocator().generate_report().total_allocated_bytes
    }

    /// Name `handle` for RenderDoc, Nsight Graphics and validation messages ("shadow depth array"
    /// instead of a number); nothing without VK_EXT_debug_utils. A name is a debugging aid, so a
    /// failure to set it is ignored.
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(debug) = &self.debug_utils else { return };
        let Ok(name) = std::ffi::CString::new(name.replace('\0', " ")) else { return };
        let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&name);
        // SAFETY: `handle` is a live object of this device (every caller names what it just
        // created) and the name outlives the call.
        let _ = unsafe { debug.set_debug_utils_object_name(&info) };
    }

    /// The label functions, when VK_EXT_debug_utils is enabled (`vk/recorder.rs`).
    pub(super) fn debug_utils(&self) -> Option<&ash::ext::debug_utils::Device> {
        self.debug_utils.as_ref()
    }

    /// The device's sampler for `desc`, created on first use (`vk/sampler.rs`).
    pub fn sampler(&self, desc: &SamplerDesc) -> Result<vk::Sampler> {
        self.samplers.get(self, desc)
    }

    pub fn wait_idle(&self) -> Result<()> {
        // SAFETY: vkDeviceWaitIdle needs the device's queue externally synchronised: every caller
        // submits from the thread that owns the renderer, so no submission runs at the same time.
        unsafe { self.raw.device_wait_idle() }.vk("vkDeviceWaitIdle")
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: every resource holds an `Arc<Device>`, so none is left when this runs; after the wait
        // nothing is in flight, so the samplers, the allocator's memory and the device can go, in that order.
        unsafe {
            // Nothing may be in flight when the allocator's memory goes away.
            let _ = self.raw.device_wait_idle();
            self.samplers.destroy(&self.raw);
            ManuallyDrop::drop(&mut self.allocator);
            self.raw.destroy_device(None);
        }
    }
}
