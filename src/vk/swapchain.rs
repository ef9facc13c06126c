//! The window surface and the swapchain, with one render-finished semaphore per swapchain image
//! (a semaphore per frame in flight can still be in use by the presentation engine: ash PR #1009,
//! VUID-vkQueueSubmit-pSignalSemaphores-00067). Out-of-date and suboptimal come back as
//! `Acquire::Recreate` / `true` from `present`, never as errors.

use std::sync::Arc;

use ash::vk;

use super::image::ImageView;
use super::{Device, Error, Instance, Result, VkResultExt};

pub struct Surface {
    pub raw: vk::SurfaceKHR,
    pub loader: ash::khr::surface::Instance,
    _instance: Arc<Instance>,
}

impl Surface {
    pub fn new(
        instance: &Arc<Instance>,
        display: raw_window_handle::RawDisplayHandle,
        window: raw_window_handle::RawWindowHandle,
    ) -> Result<Self> {
        // SAFETY: the window and display handles are valid for the window's lifetime, which outlives the
        // surface (the viewer's `State` drops the surface before the window).
        let raw = unsafe { ash_window::create_surface(&instance.entry, &instance.raw, display, window, None) }
            .vk("vkCreate*SurfaceKHR")?;
        let loader = ash::khr::surface::Instance::new(&instance.entry, &instance.raw);
        Ok(Self { raw, loader, _instance: instance.clone() })
    }
}

impl Drop for Surface {
    fn drop(&mut self) {
        // SAFETY: the swapchain made from this surface is destroyed first (field order in the viewer's
        // `State`).
        unsafe { self.loader.destroy_surface(self.raw, None) };
    }
}

pub enum Acquire {
    Image(u32),
    Recreate,
}

pub struct Swapchain {
    pub raw: vk::SwapchainKHR,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    pub images: Vec<vk::Image>,
    pub views: Vec<ImageView>,
    /// Indexed by swapchain image.
    pub render_finished: Vec<vk::Semaphore>,
    loader: ash::khr::swapchain::Device,
    device: Arc<Device>,
}

impl Swapchain {
    /// A swapchain for `surface` of about `wanted` pixels; `old` is retired by the new one.
    pub fn new(device: &Arc<Device>, surface: &Surface, wanted: vk::Extent2D, old: Option<&Swapchain>) -> Result<Self> {
        let pd = device.physical;
        // SAFETY: `pd` and the surface belong to this instance.
        let caps = unsafe { surface.loader.get_physical_device_surface_capabilities(pd, surface.raw) }
            .vk("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")?;
        // SAFETY: as above.
        let formats = unsafe { surface.loader.get_physical_device_surface_formats(pd, surface.raw) }
            .vk("vkGetPhysicalDeviceSurfaceFormatsKHR")?;
        // An sRGB swapchain: the hardware encodes linear shading results once (S13).
        let format = formats
            .iter()
            .find(|f| {
                matches!(f.format, vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB)
                    && f.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR
            })
            .copied()
            .ok_or_else(|| Error::Unsupported("the window surface offers no 8-bit sRGB format".into()))?;
        // SAFETY: as above.
        let modes = unsafe { surface.loader.get_physical_device_surface_present_modes(pd, surface.raw) }
            .vk("vkGetPhysicalDeviceSurfacePresentModesKHR")?;
        // MAILBOX when available (low latency without tearing), FIFO (always supported) otherwise.
        let mode = if modes.contains(&vk::PresentModeKHR::MAILBOX) {
            vk::PresentModeKHR::MAILBOX
        } else {
            vk::PresentModeKHR::FIFO
        };
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: wanted.width.clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: wanted.height.clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let loader = ash::khr::swapchain::Device::new(&device.instance.raw, &device.raw);
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(surface.raw)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(vk::ImageUsageFlags::COLOR_ATTACHMENT)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(vk::CompositeAlphaFlagsKHR::OPAQUE)
            .present_mode(mode)
            .clipped(true)
            .old_swapchain(old.map_or(vk::SwapchainKHR::null(), |o| o.raw));
        // SAFETY: a valid create info for this surface; the old swapchain, if any, is retired by it and
        // destroyed in its own `Drop`.
        let raw = unsafe { loader.create_swapchain(&info, None) }.vk("vkCreateSwapchainKHR")?;
        // SAFETY: `raw` was just created.
        let images = unsafe { loader.get_swapchain_images(raw) }.vk("vkGetSwapchainImagesKHR")?;
        let range = vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: 0,
            layer_count: 1,
        };
        let mut swapchain = Self {
            raw,
            format: format.format,
            extent,
            images: images.clone(),
            views: Vec::new(),
            render_finished: Vec::new(),
            loader,
            device: device.clone(),
        };
        for &image in &images {
            swapchain.views.push(ImageView::new(
                device,
                "swapchain",
                image,
                format.format,
                vk::ImageViewType::TYPE_2D,
                range,
            )?);
            // SAFETY: a plain create info on a live device; destroyed in `Drop`.
            let sem = unsafe { device.raw.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }
                .vk("vkCreateSemaphore")?;
            swapchain.render_finished.push(sem);
        }
        Ok(swapchain)
    }

    pub fn acquire(&self, signal: vk::Semaphore) -> Result<Acquire> {
        // SAFETY: `signal` is this frame's acquire semaphore, unsignalled (its last wait completed before the
        // slot's fence).
        match unsafe { self.loader.acquire_next_image(self.raw, u64::MAX, signal, vk::Fence::null()) } {
            // A suboptimal image is still presentable; `present` reports it so the caller recreates.
            Ok((index, _suboptimal)) => Ok(Acquire::Image(index)),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(Acquire::Recreate),
            Err(e) => Err(e).vk("vkAcquireNextImageKHR"),
        }
    }

    /// Present image `index` after its render-finished semaphore; true: recreate the swapchain.
    pub fn present(&self, index: u32) -> Result<bool> {
        let wait = [self.render_finished[index as usize]];
        let swapchains = [self.raw];
        let indices = [index];
        let info = vk::PresentInfoKHR::default().wait_semaphores(&wait).swapchains(&swapchains).image_indices(&indices);
        // SAFETY: the image index came from `acquire` and the wait semaphore is signalled by the frame that
        // rendered it.
        match unsafe { self.loader.queue_present(self.device.queue, &info) } {
            Ok(suboptimal) => Ok(suboptimal),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(true),
            Err(e) => Err(e).vk("vkQueuePresentKHR"),
        }
    }
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        // SAFETY: the idle wait below means nothing uses the semaphores, views or swapchain any more.
        unsafe {
            // The presentation engine may still wait on the semaphores; only an idle device is safe.
            let _ = self.device.raw.device_wait_idle();
            for &s in &self.render_finished {
                self.device.raw.destroy_semaphore(s, None);
            }
            self.views.clear();
            self.loader.destroy_swapchain(self.raw, None);
        }
    }
}
