//! The Vulkan core: one module per Vulkan concept, knowing nothing about scenes. Everything above
//! (`render`, `viewer`) builds on these RAII types; destruction order is fixed by ownership:
//! resources hold an `Arc<Device>`, the device holds an `Arc<Instance>`, so no resource can outlive
//! the device it came from and the instance goes last.

pub mod buffer;
pub mod commands;
pub mod descriptors;
pub mod device;
pub mod frame;
pub mod image;
pub mod instance;
pub mod pipeline;
pub mod query;
pub mod recorder;
pub mod render_pass;
pub mod sampler;
pub mod shader;
pub mod swapchain;

pub use ash::vk;
pub use buffer::Buffer;
pub use device::{Device, DeviceInfo, DeviceRequest};
pub use image::{Image, ImageView};
pub use instance::{Instance, InstanceRequest, ValidationCounts};
pub use recorder::Recorder;
pub use sampler::SamplerDesc;

/// Everything that can go wrong at the Vulkan boundary.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(
        "no Vulkan driver found ({0}). Install one: on Debian/Ubuntu `apt-get install libvulkan1 mesa-vulkan-drivers` (lavapipe, a CPU driver) or your GPU vendor's driver"
    )]
    NoDriver(String),
    #[error("no suitable Vulkan device: {0}")]
    NoSuitableDevice(String),
    #[error("device index {index} out of range: {count} device(s) found (see `ashlight info`)")]
    DeviceIndex { index: usize, count: usize },
    #[error("Vulkan call {call} failed: {result}")]
    Vk { call: &'static str, result: vk::Result },
    #[error("GPU memory allocation `{name}` failed: {source}")]
    Alloc {
        name: String,
        #[source]
        source: gpu_allocator::AllocationError,
    },
    #[error(
        "the GPU device was lost (driver crash, GPU reset or hang) during {0}. Nothing was written. Run again; if it \
         happens again, lower the load (--shadow-resolution, image size, --samples), run with --validate to look for \
         a renderer bug, and update the GPU driver"
    )]
    DeviceLost(&'static str),
    #[error("invalid SPIR-V for shader `{name}`: {source}")]
    Shader {
        name: String,
        #[source]
        source: std::io::Error,
    },
    /// A resource the scene asks for does not fit the device's limits or memory (the text names
    /// the request, the limit and what to change).
    #[error("not enough GPU memory or device limits exceeded: {0}")]
    OutOfMemory(String),
    #[error("window system: {0}")]
    Window(String),
    #[error("{0}")]
    Unsupported(String),
}

pub type Result<T> = std::result::Result<T, Error>;

/// Fault injection for tests (docs/RELIABILITY.md): `ASHLIGHT_FAULT=device-lost` makes every queue
/// submission fail with `VK_ERROR_DEVICE_LOST`, which no real GPU can be made to do on demand.
/// Read once per process; unset (the normal case) costs one comparison per submit.
pub(crate) fn fault(name: &str) -> bool {
    static FAULT: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    FAULT.get_or_init(|| std::env::var("ASHLIGHT_FAULT").ok()).as_deref() == Some(name)
}

/// Turns a `vk::Result` into our error, naming the call; a lost device gets its own variant so
/// callers can say so plainly.
pub(crate) trait VkResultExt<T> {
    fn vk(self, call: &'static str) -> Result<T>;
}

impl<T> VkResultExt<T> for std::result::Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T> {
        self.map_err(|result| match result {
            vk::Result::ERROR_DEVICE_LOST => Error::DeviceLost(call),
            result => Error::Vk { call, result },
        })
    }
}
