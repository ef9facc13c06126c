//! Command recording through typed objects, so the techniques in `src/render` record passes,
//! binds, push constants and draws without raw Vulkan calls: the one `unsafe` is `Recorder::new`,
//! whose caller vouches that the command buffer is recording. The same recorder names what it
//! records for GPU tools: `label` opens a VK_EXT_debug_utils region ("shadow layer 3 (light 1,
//! face +Y)") that RenderDoc, Nsight Graphics and the validation layer's messages show; without
//! the extension it records nothing.

use ash::vk;
use bytemuck::Pod;

use super::Device;
use super::buffer::Buffer;
use super::pipeline::Pipeline;
use super::render_pass::{Framebuffer, RenderPass};

/// A command buffer in the recording state and the device it belongs to.
#[derive(Clone, Copy)]
pub struct Recorder<'a> {
    device: &'a Device,
    cmd: vk::CommandBuffer,
}

/// An open debug label; closed when dropped (nothing when the device has no debug utils).
#[must_use = "the label closes when this is dropped"]
pub struct Label<'a> {
    recorder: Option<Recorder<'a>>,
}

impl Drop for Label<'_> {
    fn drop(&mut self) {
        if let Some(r) = self.recorder
            && let Some(debug) = r.device.debug_utils()
        {
            // SAFETY: `r.cmd` is recording (Recorder::new) and this closes the label `label` opened.
            unsafe { debug.cmd_end_debug_utils_label(r.cmd) };
        }
    }
}

impl<'a> Recorder<'a> {
    /// # Safety
    /// `cmd` was allocated from `device`, is in the recording state for as long as the recorder
    /// is used, and no other thread records into it. Every method below relies on this, and on
    /// the objects it is given being alive until the command buffer has executed (they are
    /// borrowed here and owned by structures that outlive the frame, or handed to
    /// `Frames::defer`).
    pub unsafe fn new(device: &'a Device, cmd: vk::CommandBuffer) -> Self {
        Recorder { device, cmd }
    }

    pub fn raw(&self) -> vk::CommandBuffer {
        self.cmd
    }

    /// Open a debug label named `name` until the returned guard drops.
    pub fn label(&self, name: &str) -> Label<'a> {
        self.label_with(|| name.to_owned())
    }

    /// `label` with a name built only where labels are recorded: no formatting in the frame's
    /// path when debug utils are off (the default).
    pub fn label_with(&self, name: impl FnOnce() -> String) -> Label<'a> {
        let Some(debug) = self.device.debug_utils() else {
            return Label { recorder: None };
        };
        let text = std::ffi::CString::new(name().replace('\0', " ")).unwrap_or_default();
        let info = vk::DebugUtilsLabelEXT::default().label_name(&text);
        // SAFETY: the command buffer is recording (Recorder::new); the name outlives the call.
        unsafe { debug.cmd_begin_debug_utils_label(self.cmd, &info) };
        Label { recorder: Some(*self) }
    }

    /// Begin `pass` on `framebuffer` over its whole extent, clearing with `clear`.
    pub fn begin_render_pass(&self, pass: &RenderPass, framebuffer: &Framebuffer, clear: &[vk::ClearValue]) {
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(pass.raw)
            .framebuffer(framebuffer.raw)
            .render_area(vk::Rect2D { offset: vk::Offset2D::default(), extent: framebuffer.extent })
            .clear_values(clear);
        // SAFETY: recording (Recorder::new); the framebuffer was made for a pass compatible with `pass`.
        unsafe { self.device.raw.cmd_begin_render_pass(self.cmd, &begin, vk::SubpassContents::INLINE) };
    }

    /// Bind `buffer` as the per-instance vertex buffer (`gpu_types::INSTANCE_BINDING`) that the
    /// following draws read; `draw_indexed` binds only the vertex buffer at binding 0.
    pub fn bind_instance_buffer(&self, buffer: vk::Buffer) {
        // SAFETY: recording; the buffer is alive until the command buffer completes (the frame
        // slot's instance buffer is replaced only after its fence).
        unsafe {
            self.device.raw.cmd_bind_vertex_buffers(
                self.cmd,
                crate::render::gpu_types::INSTANCE_BINDING,
                &[buffer],
                &[0],
            )
        };
    }

    /// Clear `rects` of the current subpass's attachment `attachment` (inside a render pass).
    pub fn clear_attachments(&self, attachment: vk::ClearAttachment, rects: &[vk::ClearRect]) {
        if rects.is_empty() {
            return;
        }
        // SAFETY: recording inside a render pass whose subpass has the attachment; the callers
        // keep every rect inside the render area and the framebuffer's layers.
        unsafe { self.device.raw.cmd_clear_attachments(self.cmd, &[attachment], rects) };
    }

    /// Viewport and scissor covering `extent` from the origin (both dynamic in every pipeline):
    /// the whole attachment, or the corner a smaller shadow layer uses.
    pub fn set_viewport(&self, extent: vk::Extent2D) {
        let viewport = [vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: extent.width as f32,
            height: extent.height as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        }];
        let scissor = [vk::Rect2D { offset: vk::Offset2D::default(), extent }];
        // SAFETY: recording (Recorder::new).
        unsafe {
            self.device.raw.cmd_set_viewport(self.cmd, 0, &viewport);
            self.device.raw.cmd_set_scissor(self.cmd, 0, &scissor);
        }
    }

    pub fn end_render_pass(&self) {
        // SAFETY: recording, inside the pass begun by `begin_render_pass`.
        unsafe { self.device.raw.cmd_end_render_pass(self.cmd) };
    }

    pub fn bind_pipeline(&self, pipeline: &Pipeline) {
        // SAFETY: recording; the pipeline is alive (borrowed).
        unsafe { self.device.raw.cmd_bind_pipeline(self.cmd, vk::PipelineBindPoint::GRAPHICS, pipeline.raw) };
    }

    /// Bind `sets` from set number `first` of `layout`.
    pub fn bind_sets(&self, layout: vk::PipelineLayout, first: u32, sets: &[vk::DescriptorSet]) {
        // SAFETY: recording; the sets were allocated for layouts compatible with `layout`.
        unsafe {
            self.device.raw.cmd_bind_descriptor_sets(
                self.cmd,
                vk::PipelineBindPoint::GRAPHICS,
                layout,
                first,
                sets,
                &[],
            )
        };
    }

    /// Push `value` at offset 0 of `layout`'s push-constant range for `stages`.
    pub fn push<T: Pod>(&self, layout: vk::PipelineLayout, stages: vk::ShaderStageFlags, value: &T) {
        // SAFETY: recording; `T` is plain data and the layout's range covers it (the Rust twins'
        // sizes are checked against the shaders in gpu_types.rs).
        unsafe { self.device.raw.cmd_push_constants(self.cmd, layout, stages, 0, bytemuck::bytes_of(value)) };
    }

    /// The rasteriser's depth bias (pipelines with dynamic depth bias).
    pub fn set_depth_bias(&self, constant: f32, clamp: f32, slope: f32) {
        // SAFETY: recording; the bound pipeline has dynamic depth bias.
        unsafe { self.device.raw.cmd_set_depth_bias(self.cmd, constant, clamp, slope) };
    }

    /// `count` instances from `first` of an indexed mesh (32-bit indices, interleaved vertices
    /// at binding 0).
    /// Indices `(first_index, index_count)` of `count` instances from instance `first`.
    pub fn draw_indexed(
        &self,
        vertices: &Buffer,
        indices: &Buffer,
        (first_index, index_count): (u32, u32),
        count: u32,
        first: u32,
    ) {
        let d = &self.device.raw;
        // SAFETY: recording inside a render pass with a bound pipeline; the buffers are alive and
        // hold the range's indices into the vertices.
        unsafe {
            d.cmd_bind_vertex_buffers(self.cmd, 0, &[vertices.raw], &[0]);
            d.cmd_bind_index_buffer(self.cmd, indices.raw, 0, vk::IndexType::UINT32);
            d.cmd_draw_indexed(self.cmd, index_count, count, first_index, 0, first);
        }
    }

    /// Bind a compute pipeline and its descriptor sets from set number `first` of `layout`.
    pub fn bind_compute(
        &self,
        pipeline: &Pipeline,
        layout: vk::PipelineLayout,
        first: u32,
        sets: &[vk::DescriptorSet],
    ) {
        let d = &self.device.raw;
        // SAFETY: recording outside a render pass; the pipeline and sets are alive (borrowed) and
        // the sets were allocated for layouts compatible with `layout`.
        unsafe {
            d.cmd_bind_pipeline(self.cmd, vk::PipelineBindPoint::COMPUTE, pipeline.raw);
            d.cmd_bind_descriptor_sets(self.cmd, vk::PipelineBindPoint::COMPUTE, layout, first, sets, &[]);
        }
    }

    /// `groups` workgroups of the bound compute pipeline.
    pub fn dispatch(&self, groups: [u32; 3]) {
        // SAFETY: recording outside a render pass with a bound compute pipeline.
        unsafe { self.device.raw.cmd_dispatch(self.cmd, groups[0], groups[1], groups[2]) };
    }

    /// A global memory barrier: `src_access` by `src` stages before `dst_access` by `dst` stages
    /// (images that stay in one layout, such as a storage image in GENERAL, need no more).
    pub fn memory_barrier(
        &self,
        (src, src_access): (vk::PipelineStageFlags, vk::AccessFlags),
        (dst, dst_access): (vk::PipelineStageFlags, vk::AccessFlags),
    ) {
        let barrier = [vk::MemoryBarrier::default().src_access_mask(src_access).dst_access_mask(dst_access)];
        // SAFETY: recording outside a render pass; a memory barrier names no object.
        unsafe {
            self.device.raw.cmd_pipeline_barrier(self.cmd, src, dst, vk::DependencyFlags::empty(), &barrier, &[], &[])
        };
    }

    /// A draw without vertex buffers (full-screen triangles).
    pub fn draw(&self, vertex_count: u32) {
        // SAFETY: recording inside a render pass with a bound pipeline that reads no vertices.
        unsafe { self.device.raw.cmd_draw(self.cmd, vertex_count, 1, 0, 0) };
    }
}
