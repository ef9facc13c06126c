//! The Vulkan instance: loader entry, validation layer with synchronisation validation, and the
//! debug messenger that counts every error and warning (tests assert the counts are zero).
//! Owns the messenger; must outlive every device (the device holds an `Arc<Instance>`).

use std::ffi::{CStr, CString, c_void};
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};

use ash::vk;

use super::{Error, Result, VkResultExt};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// What to ask of the instance.
#[derive(Clone, Debug, Default)]
pub struct InstanceRequest {
    /// Enable `VK_LAYER_KHRONOS_validation` with synchronisation validation and count its messages.
    pub validation: bool,
    /// Instance extensions the window system needs (empty when headless).
    pub extensions: Vec<&'static CStr>,
}

/// Validation messages seen so far. Shared with the messenger callback.
#[derive(Debug, Default)]
pub struct ValidationCounts {
    errors: AtomicU32,
    warnings: AtomicU32,
    first: std::sync::Mutex<Option<String>>,
}

impl ValidationCounts {
    pub fn errors(&self) -> u32 {
        self.errors.load(Ordering::Relaxed)
    }
    pub fn warnings(&self) -> u32 {
        self.warnings.load(Ordering::Relaxed)
    }
    /// The first error or warning message, for a test's failure message.
    pub fn first_message(&self) -> Option<String> {
        self.first.lock().ok().and_then(|m| m.clone())
    }
    fn record(&self, severity: vk::DebugUtilsMessageSeverityFlagsEXT, text: &str) {
        if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
            self.errors.fetch_add(1, Ordering::Relaxed);
        } else {
            self.warnings.fetch_add(1, Ordering::Relaxed);
        }
        if let Ok(mut first) = self.first.lock() {
            first.get_or_insert_with(|| text.to_owned());
        }
    }
}

pub struct Instance {
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// Kept alive for the messenger callback, which holds a raw pointer to it.
    counts: Arc<ValidationCounts>,
    pub raw: ash::Instance,
    pub entry: ash::Entry,
    pub validation: bool,
    /// VK_EXT_debug_utils is enabled, so objects can be named and command buffers labelled for
    /// RenderDoc, Nsight Graphics and the validation layer's messages: with validation, or with
    /// `ASHLIGHT_DEBUG_LABELS=1` where the loader lists the extension (a capture tool's layer).
    pub debug_utils: bool,
}

unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the loader passes valid callback data; `user` is the `ValidationCounts` that the
    // `Instance` keeps alive for as long as the messenger exists.
    let text = unsafe {
        data.as_ref()
            .and_then(|d| (!d.p_message.is_null()).then(|| CStr::from_ptr(d.p_message)))
            .map(|m| m.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    // SAFETY: `user` is `Arc::as_ptr` of the instance's `counts`, which the instance keeps alive for as long
    // as the messenger exists; `as_ref` checks for null.
    let counts = unsafe { (user as *const ValidationCounts).as_ref() };
    let counted = severity
        .intersects(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING);
    if counted {
        if let Some(counts) = counts {
            counts.record(severity, &text);
        }
        log::error!("[vulkan {kind:?}] {text}");
    } else {
        log::debug!("[vulkan {kind:?}] {text}");
    }
    vk::FALSE
}

impl Instance {
    pub fn new(request: &InstanceRequest) -> Result<Arc<Self>> {
        // SAFETY: loading the system loader library; failure is reported, not assumed.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| Error::NoDriver(e.to_string()))?;

        let mut layers: Vec<*const i8> = Vec::new();
        let mut extensions: Vec<*const i8> = request.extensions.iter().map(|e| e.as_ptr()).collect();
        let validation = request.validation;
        if validation {
            let available =
                // SAFETY: a query of the loaded entry.
                unsafe { entry.enumerate_instance_layer_properties() }.vk("vkEnumerateInstanceLayerProperties")?;
            let has_layer = available.iter().any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION_LAYER));
            if !has_layer {
                return Err(Error::Unsupported(
                    "validation requested but VK_LAYER_KHRONOS_validation is not installed \
                     (Debian/Ubuntu: apt-get install vulkan-validationlayers)"
                        .into(),
                ));
            }
            layers.push(VALIDATION_LAYER.as_ptr());
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        // Without validation, only on request: some drivers and older loaders crash on label
        // calls that no layer implements, so the extension must come from a capture tool's layer.
        let labels_wanted = std::env::var("ASHLIGHT_DEBUG_LABELS").is_ok_and(|v| v == "1");
        let debug_utils = validation
            || (labels_wanted
                // SAFETY: as above.
                && unsafe { entry.enumerate_instance_extension_properties(None) }
                    .unwrap_or_default()
                    .iter()
                    .any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == ash::ext::debug_utils::NAME)));
        if debug_utils && !validation {
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }

        let app_name = CString::new("ashlight").unwrap_or_default();
        let app = vk::ApplicationInfo::default()
            .application_name(&app_name)
            .application_version(vk::make_api_version(0, 0, 1, 0))
            .engine_name(&app_name)
            .api_version(vk::API_VERSION_1_2);

        let counts = Arc::new(ValidationCounts::default());
        let severity = vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
            | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
            | vk::DebugUtilsMessageSeverityFlagsEXT::INFO;
        let kinds = vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
            | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
            | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE;
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(severity)
            .message_type(kinds)
            .pfn_user_callback(Some(debug_callback))
            .user_data(Arc::as_ptr(&counts) as *mut c_void);
        let enabled = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled);

        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        if validation {
            // Chained so that instance creation and destruction are validated too.
            info = info.push_next(&mut messenger_info).push_next(&mut features);
        }
        // SAFETY: the create info and the strings and structs it points at live until the call returns;
        // destroyed in `Drop`, after every device (devices hold an `Arc<Instance>`).
        let raw = unsafe { entry.create_instance(&info, None) }.map_err(|r| match r {
            vk::Result::ERROR_INCOMPATIBLE_DRIVER => {
                Error::NoDriver("the Vulkan loader found no compatible driver (ERROR_INCOMPATIBLE_DRIVER)".into())
            }
            result => Error::Vk { call: "vkCreateInstance", result },
        })?;

        let debug = if validation {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &raw);
            let messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(severity)
                .message_type(kinds)
                .pfn_user_callback(Some(debug_callback))
                .user_data(Arc::as_ptr(&counts) as *mut c_void);
            // SAFETY: the instance is live; the messenger's user data outlives it (see `debug_callback`).
            match unsafe { loader.create_debug_utils_messenger(&messenger_info, None) } {
                Ok(m) => Some((loader, m)),
                Err(result) => {
                    // SAFETY: nothing else was created on this instance yet.
                    unsafe { raw.destroy_instance(None) };
                    return Err(Error::Vk { call: "vkCreateDebugUtilsMessengerEXT", result });
                }
            }
        } else {
            None
        };

        Ok(Arc::new(Self { debug, counts, raw, entry, validation, debug_utils }))
    }

    /// Validation messages counted so far (always zero without validation).
    pub fn validation_counts(&self) -> &ValidationCounts {
        &self.counts
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: no device is left (each holds an `Arc<Instance>`); the messenger is destroyed before the
        // instance.
        unsafe {
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.raw.destroy_instance(None);
        }
    }
}
