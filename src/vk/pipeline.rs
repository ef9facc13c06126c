//! Pipeline layouts and graphics pipelines. `GraphicsDesc` states everything that differs between
//! the renderer's pipelines; the rest (dynamic viewport/scissor, triangle lists) is fixed here.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use ash::vk;

use super::shader::ShaderModule;
use super::{Device, Result, VkResultExt};

pub struct PipelineLayout {
    pub raw: vk::PipelineLayout,
    device: Arc<Device>,
}

impl PipelineLayout {
    pub fn new(
        device: &Arc<Device>,
        set_layouts: &[vk::DescriptorSetLayout],
        push_constants: &[vk::PushConstantRange],
    ) -> Result<Self> {
        let info =
            vk::PipelineLayoutCreateInfo::default().set_layouts(set_layouts).push_constant_ranges(push_constants);
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_pipeline_layout(&info, None) }.vk("vkCreatePipelineLayout")?;
        Ok(Self { raw, device: device.clone() })
    }
}

impl Drop for PipelineLayout {
    fn drop(&mut self) {
        // SAFETY: made by this device, which outlives it (every resource holds an `Arc<Device>`); its owner
        // drops it only once the GPU is done with it (`Frames::defer`, or after waiting for idle).
        unsafe { self.device.raw.destroy_pipeline_layout(self.raw, None) };
    }
}

/// How a pipeline blends its colour output.
#[derive(Clone, Copy, Debug)]
pub enum Blend {
    /// No colour attachment (depth-only passes).
    NoColour,
    Opaque,
    /// Straight alpha: src·α + dst·(1 − α).
    Alpha,
    /// Any other fixed-function blend state.
    Custom(vk::PipelineColorBlendAttachmentState),
}

/// Everything that varies between the renderer's graphics pipelines.
pub struct GraphicsDesc<'a> {
    pub vertex: &'a ShaderModule,
    /// `None`: depth-only.
    pub fragment: Option<&'a ShaderModule>,
    pub specialization: Option<&'a vk::SpecializationInfo<'a>>,
    pub vertex_bindings: &'a [vk::VertexInputBindingDescription],
    pub vertex_attributes: &'a [vk::VertexInputAttributeDescription],
    pub cull: vk::CullModeFlags,
    pub depth_test: bool,
    pub depth_write: bool,
    pub depth_compare: vk::CompareOp,
    /// Depth bias set per draw with vkCmdSetDepthBias (shadow passes).
    pub dynamic_depth_bias: bool,
    pub depth_clamp: bool,
    pub blend: Blend,
    pub samples: vk::SampleCountFlags,
    /// Sample coverage from the fragment's alpha (cut-outs, multisampled).
    pub alpha_to_coverage: bool,
    pub layout: vk::PipelineLayout,
    pub render_pass: vk::RenderPass,
}

impl<'a> GraphicsDesc<'a> {
    /// A pipeline with `vertex` only (depth-only unless a fragment shader is set), no vertex
    /// input, no culling, no depth test or write, opaque colour, one sample. A pipeline states
    /// what differs: `GraphicsDesc { fragment: Some(&frag), cull: ..., ..GraphicsDesc::new(...) }`.
    pub fn new(vertex: &'a ShaderModule, layout: vk::PipelineLayout, render_pass: vk::RenderPass) -> Self {
        GraphicsDesc {
            vertex,
            fragment: None,
            specialization: None,
            vertex_bindings: &[],
            vertex_attributes: &[],
            cull: vk::CullModeFlags::NONE,
            depth_test: false,
            depth_write: false,
            depth_compare: vk::CompareOp::ALWAYS,
            dynamic_depth_bias: false,
            depth_clamp: false,
            blend: Blend::Opaque,
            samples: vk::SampleCountFlags::TYPE_1,
            alpha_to_coverage: false,
            layout,
            render_pass,
        }
    }
}

pub struct Pipeline {
    pub raw: vk::Pipeline,
    device: Arc<Device>,
}

impl Pipeline {
    pub fn graphics(device: &Arc<Device>, desc: &GraphicsDesc<'_>) -> Result<Self> {
        let mut stages = vec![
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(desc.vertex.raw)
                .name(c"main"),
        ];
        if let Some(fragment) = desc.fragment {
            let mut stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(fragment.raw)
                .name(c"main");
            if let Some(spec) = desc.specialization {
                stage = stage.specialization_info(spec);
            }
            stages.push(stage);
        }
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(desc.vertex_bindings)
            .vertex_attribute_descriptions(desc.vertex_attributes);
        let assembly =
            vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(desc.cull)
            // Meshes are counter-clockwise seen from the front. The projection flips y and the
            // framebuffer's y points down: the two flips cancel, so the winding is kept.
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .depth_clamp_enable(desc.depth_clamp)
            .depth_bias_enable(desc.dynamic_depth_bias)
            .line_width(1.0);
        let multisample = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(desc.samples)
            .alpha_to_coverage_enable(desc.alpha_to_coverage);
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(desc.depth_test)
            .depth_write_enable(desc.depth_write)
            .depth_compare_op(desc.depth_compare);
        let attachment = match desc.blend {
            Blend::NoColour | Blend::Opaque => vk::PipelineColorBlendAttachmentState::default()
                .blend_enable(false)
                .color_write_mask(vk::ColorComponentFlags::RGBA),
            Blend::Alpha => vk::PipelineColorBlendAttachmentState::default()
                .blend_enable(true)
                .src_color_blend_factor(vk::BlendFactor::SRC_ALPHA)
                .dst_color_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
                .color_blend_op(vk::BlendOp::ADD)
                .src_alpha_blend_factor(vk::BlendFactor::ONE)
                .dst_alpha_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
                .alpha_blend_op(vk::BlendOp::ADD)
                .color_write_mask(vk::ColorComponentFlags::RGBA),
            Blend::Custom(state) => state,
        };
        let attachments = [attachment];
        let blend = if matches!(desc.blend, Blend::NoColour) {
            vk::PipelineColorBlendStateCreateInfo::default()
        } else {
            vk::PipelineColorBlendStateCreateInfo::default().attachments(&attachments)
        };
        let mut dynamic = vec![vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        if desc.dynamic_depth_bias {
            dynamic.push(vk::DynamicState::DEPTH_BIAS);
        }
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic);
        let info = [vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(desc.layout)
            .render_pass(desc.render_pass)
            .subpass(0)];
        let started = Instant::now();
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_graphics_pipelines(vk::PipelineCache::null(), &info, None) }
            .map_err(|(_, e)| e)
            .vk("vkCreateGraphicsPipelines")?[0];
        device.pipeline_builds.add(started.elapsed());
        // Named after its shaders and the state that tells same-shader pipelines apart.
        let fragment = desc.fragment.map_or_else(|| "depth only".to_owned(), |f| f.name.clone());
        let blend = match desc.blend {
            Blend::NoColour => "no colour",
            Blend::Opaque => "opaque",
            Blend::Alpha => "alpha blend",
            Blend::Custom(_) => "custom blend",
        };
        device.set_name(raw, &format!("{} + {fragment} (cull {:?}, {blend})", desc.vertex.name, desc.cull));
        Ok(Self { raw, device: device.clone() })
    }
}

impl Pipeline {
    /// A compute pipeline: one shader, its layout.
    pub fn compute(device: &Arc<Device>, shader: &ShaderModule, layout: vk::PipelineLayout) -> Result<Self> {
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(shader.raw)
            .name(c"main");
        let info = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout)];
        let started = Instant::now();
        // SAFETY: the create info is complete and valid (built above); the handle is destroyed by this type's
        // `Drop`, before the device.
        let raw = unsafe { device.raw.create_compute_pipelines(vk::PipelineCache::null(), &info, None) }
            .map_err(|(_, e)| e)
            .vk("vkCreateComputePipelines")?[0];
        device.pipeline_builds.add(started.elapsed());
        device.set_name(raw, &shader.name);
        Ok(Self { raw, device: device.clone() })
    }
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        // SAFETY: made by this device, which outlives it (every resource holds an `Arc<Device>`); its owner
        // drops it only once the GPU is done with it (`Frames::defer`, or after waiting for idle).
        unsafe { self.device.raw.destroy_pipeline(self.raw, None) };
    }
}

/// How many pipelines a device has built and the time its `vkCreate*Pipelines` calls took: what
/// a renderer's start-up mostly is on lavapipe, whose compiler runs in those calls (`ashlight
/// profile` prints it; docs/PERF.md, "Shaders optimised at build time").
#[derive(Debug, Default)]
pub struct PipelineBuilds {
    count: AtomicU64,
    nanos: AtomicU64,
}

impl PipelineBuilds {
    fn add(&self, took: Duration) {
        self.count.fetch_add(1, Ordering::Relaxed);
        self.nanos.fetch_add(u64::try_from(took.as_nanos()).unwrap_or(u64::MAX), Ordering::Relaxed);
    }

    /// Pipelines built so far and their build time in ms.
    pub fn total(&self) -> (u64, f64) {
        (self.count.load(Ordering::Relaxed), self.nanos.load(Ordering::Relaxed) as f64 * 1e-6)
    }
}
