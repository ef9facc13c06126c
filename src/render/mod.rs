//! Rendering techniques, one file each, above the scene-agnostic `vk` core. `Renderer` owns a
//! scene's GPU data and pipelines and records one frame: it consumes a `FramePlan` and draws it
//! into `Targets`. Headless rendering (`headless`) and the viewer (`crate::viewer`) both use it.

pub mod constants;
pub mod forward;
pub mod gpu_types;
pub mod headless;
pub mod light_views;
pub mod markers;
pub mod plan;
pub mod present;
pub mod shadow;
pub mod targets;
pub mod transparent;
pub mod upload;

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::scene::{Camera, Scene};
use crate::vk::descriptors::{DescriptorPool, DescriptorSetLayout, binding, write_buffer};
use crate::vk::frame::FRAMES_IN_FLIGHT;
use crate::vk::pipeline::{Pipeline, PipelineLayout, set_viewport};
use crate::vk::query::Timestamps;
use crate::vk::shader::ShaderModule;
use crate::vk::{Buffer, Device, Result};
use constants::*;
use gpu_types::{FrameUniforms, PushConstants};
use plan::FramePlan;
use targets::{Consumer, MainPass, Targets};
use upload::SceneGpu;

macro_rules! spirv {
    ($name:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".spv"))
    };
}

/// Which shader paths a scene needs; the rest are never built (S21).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Features {
    /// Some light has a shadow layer.
    pub shadows: bool,
    /// Some shadow view sees a transparent caster.
    pub transmittance: bool,
}

/// The fragment shader variant for one combination of features.
fn lit_variant(textured: bool, shadows: bool, transmittance: bool) -> (&'static str, &'static [u8]) {
    match (textured, shadows, transmittance && shadows) {
        (false, false, _) => ("lit.frag", spirv!("lit.frag")),
        (true, false, _) => ("lit_textured.frag", spirv!("lit_textured.frag")),
        (false, true, false) => ("lit_shadow.frag", spirv!("lit_shadow.frag")),
        (true, true, false) => ("lit_textured_shadow.frag", spirv!("lit_textured_shadow.frag")),
        (false, true, true) => ("lit_shadow_transmit.frag", spirv!("lit_shadow_transmit.frag")),
        (true, true, true) => ("lit_textured_shadow_transmit.frag", spirv!("lit_textured_shadow_transmit.frag")),
    }
}

/// Every shader module, loaded while pipelines are built.
pub struct Shaders {
    pub lit_vert: ShaderModule,
    /// Opaque surfaces: every feature the scene uses.
    pub lit_frag: ShaderModule,
    pub lit_textured_frag: ShaderModule,
    /// Transparent surfaces: shadows, but never transmittance (no object tints itself).
    pub transparent_frag: ShaderModule,
    pub transparent_textured_frag: ShaderModule,
    pub marker_frag: ShaderModule,
}

impl Shaders {
    fn load(device: &Arc<Device>, features: Features) -> Result<Self> {
        let load = |(name, spirv): (&str, &[u8])| ShaderModule::new(device, name, spirv);
        Ok(Self {
            lit_vert: ShaderModule::new(device, "lit.vert", spirv!("lit.vert"))?,
            lit_frag: load(lit_variant(false, features.shadows, features.transmittance))?,
            lit_textured_frag: load(lit_variant(true, features.shadows, features.transmittance))?,
            transparent_frag: load(lit_variant(false, features.shadows, false))?,
            transparent_textured_frag: load(lit_variant(true, features.shadows, false))?,
            marker_frag: ShaderModule::new(device, "marker.frag", spirv!("marker.frag"))?,
        })
    }
}

/// What every pipeline of the main pass shares.
pub struct PipelineContext<'a> {
    pub shaders: &'a Shaders,
    pub layout: vk::PipelineLayout,
    pub render_pass: vk::RenderPass,
    pub samples: vk::SampleCountFlags,
}

/// What recording a technique needs.
pub struct DrawContext<'a> {
    pub device: &'a Device,
    pub cmd: vk::CommandBuffer,
    pub layout: vk::PipelineLayout,
    pub scene: &'a Scene,
    pub scene_gpu: &'a SceneGpu,
}

impl DrawContext<'_> {
    pub fn push(&self, push: &PushConstants) {
        unsafe {
            self.device.raw.cmd_push_constants(
                self.cmd,
                self.layout,
                vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(push),
            )
        };
    }

    /// Draw objects with `plain` or, for textured materials, `textured` (binding the material's
    /// set), rebinding a pipeline only when it changes.
    pub fn draw_objects(&self, objects: &[usize], plain: &Pipeline, textured: &Pipeline) {
        let d = &self.device.raw;
        let mut bound = vk::Pipeline::null();
        for &i in objects {
            let o = &self.scene.objects[i];
            let set = self.scene_gpu.material_sets.get(o.material).copied().flatten();
            let pipeline = if set.is_some() { textured.raw } else { plain.raw };
            unsafe {
                if pipeline != bound {
                    d.cmd_bind_pipeline(self.cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
                    bound = pipeline;
                }
                if let Some(set) = set {
                    d.cmd_bind_descriptor_sets(
                        self.cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        self.layout,
                        SET_MATERIAL,
                        &[set],
                        &[],
                    );
                }
            }
            self.push(&forward::push_constants(self.scene, i));
            self.scene_gpu.meshes[o.mesh].bind_and_draw(self.device, self.cmd);
        }
    }
}

/// Per frame in flight: the uniform buffer the CPU writes while the other frame is on the GPU.
struct FrameSlot {
    set: vk::DescriptorSet,
    uniforms: Buffer,
}

pub struct Renderer {
    shadows: Option<shadow::Shadows>,
    markers: markers::Markers,
    transparent: transparent::Transparent,
    forward: forward::Forward,
    slots: Vec<FrameSlot>,
    _frame_pool: DescriptorPool,
    pub scene_gpu: SceneGpu,
    pub pass: MainPass,
    pipeline_layout: PipelineLayout,
    _frame_layout: DescriptorSetLayout,
    _material_layout: DescriptorSetLayout,
    _shadow_layout: DescriptorSetLayout,
    pub features: Features,
    /// Debug output: Some(light) writes (s~, s~_t, inside) of that light instead of colour.
    pub debug_shadow_fractions: Option<u32>,
    /// Re-render shadow maps only when they are out of date (true by default; false re-renders
    /// every frame, to measure the shadow passes).
    pub cache_shadows: bool,
    shadow_maps_valid: bool,
    /// Depth layers rendered by the last recorded frame (0 when the cache was used).
    pub shadow_layers_rendered: u32,
    scene_radius: f32,
    /// World-space object centres, computed once (the plan sorts by them every frame).
    centres: Vec<glam::Vec3>,
    device: Arc<Device>,
}

impl Renderer {
    /// Upload `scene` and build every pipeline for `samples` (clamped to what the device supports).
    pub fn new(device: &Arc<Device>, scene: &Scene, samples: u32, consumer: Consumer) -> Result<Self> {
        let samples = device.info.clamp_samples(samples);
        let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let frame_layout = DescriptorSetLayout::new(
            device,
            &[
                binding(BINDING_FRAME_UBO, vk::DescriptorType::UNIFORM_BUFFER, stages),
                binding(BINDING_LIGHTS, vk::DescriptorType::STORAGE_BUFFER, vk::ShaderStageFlags::FRAGMENT),
            ],
        )?;
        let material_layout = DescriptorSetLayout::new(
            device,
            &[
                binding(
                    BINDING_DIFFUSE_TEXTURE,
                    vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                    vk::ShaderStageFlags::FRAGMENT,
                ),
                binding(
                    BINDING_SPECULAR_TEXTURE,
                    vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                    vk::ShaderStageFlags::FRAGMENT,
                ),
            ],
        )?;
        let fragment = vk::ShaderStageFlags::FRAGMENT;
        let shadow_plan = shadow::plan(scene);
        // Every binding of a bound set is written: the transmittance binding exists only when
        // the scene has transmittance layers (lavapipe also reads all bindings of a bound set).
        let mut shadow_bindings = vec![
            binding(BINDING_SHADOW_VIEWS, vk::DescriptorType::STORAGE_BUFFER, fragment),
            binding(BINDING_SHADOW_MAP, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment),
            binding(BINDING_SHADOW_DEPTH, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment),
        ];
        if shadow_plan.transparent_layers > 0 {
            shadow_bindings.push(binding(BINDING_TRANSMITTANCE, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment));
        }
        let shadow_layout = DescriptorSetLayout::new(device, &shadow_bindings)?;
        let push_range = [vk::PushConstantRange {
            stage_flags: stages,
            offset: 0,
            size: std::mem::size_of::<PushConstants>() as u32,
        }];
        let pipeline_layout =
            PipelineLayout::new(device, &[frame_layout.raw, material_layout.raw, shadow_layout.raw], &push_range)?;
        let pass = MainPass::new(device, samples, consumer)?;
        let scene_gpu = SceneGpu::new(device, scene, &material_layout, &shadow_plan.light_info)?;
        let shadows = shadow::Shadows::new(device, scene, shadow_plan, &shadow_layout)?;
        let features = Features {
            shadows: shadows.is_some(),
            transmittance: shadows.as_ref().is_some_and(|s| s.has_transmittance()),
        };

        let n = FRAMES_IN_FLIGHT as u32;
        let frame_pool = DescriptorPool::new(
            device,
            n,
            &[
                vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: n },
                vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_BUFFER, descriptor_count: n },
            ],
        )?;
        let sets = frame_pool.allocate(&[frame_layout.raw; FRAMES_IN_FLIGHT])?;
        let mut slots = Vec::with_capacity(FRAMES_IN_FLIGHT);
        for (i, set) in sets.into_iter().enumerate() {
            let uniforms = Buffer::new(
                device,
                &format!("frame uniforms {i}"),
                std::mem::size_of::<FrameUniforms>() as u64,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                MemoryLocation::CpuToGpu,
            )?;
            write_buffer(device, set, BINDING_FRAME_UBO, vk::DescriptorType::UNIFORM_BUFFER, uniforms.raw);
            write_buffer(device, set, BINDING_LIGHTS, vk::DescriptorType::STORAGE_BUFFER, scene_gpu.lights.raw);
            slots.push(FrameSlot { set, uniforms });
        }

        let shaders = Shaders::load(device, features)?;
        let ctx =
            PipelineContext { shaders: &shaders, layout: pipeline_layout.raw, render_pass: pass.raw.raw, samples };
        let forward = forward::Forward::new(device, &ctx)?;
        let transparent = transparent::Transparent::new(device, &ctx)?;
        let markers = markers::Markers::new(device, &ctx)?;

        let centres: Vec<glam::Vec3> = (0..scene.objects.len()).map(|i| plan::object_centre(scene, i)).collect();
        let scene_radius = centres.iter().map(|c| c.length()).fold(1.0f32, f32::max);

        Ok(Self {
            shadows,
            markers,
            transparent,
            forward,
            slots,
            _frame_pool: frame_pool,
            scene_gpu,
            pass,
            pipeline_layout,
            _frame_layout: frame_layout,
            _material_layout: material_layout,
            _shadow_layout: shadow_layout,
            features,
            debug_shadow_fractions: None,
            cache_shadows: true,
            shadow_maps_valid: false,
            shadow_layers_rendered: 0,
            scene_radius,
            centres,
            device: device.clone(),
        })
    }

    /// Render opaque shadow layers in one layered pass (gl_Layer) instead of one pass per layer.
    /// Returns whether the device supports it (Vulkan 1.2 `shaderOutputLayer`).
    pub fn set_layered_shadows(&mut self, on: bool) -> bool {
        match &mut self.shadows {
            Some(s) if s.supports_layered() => {
                s.use_layered = on;
                self.shadow_maps_valid = false;
                true
            }
            _ => false,
        }
    }

    /// Mark the shadow maps out of date (a light or caster moved): the next frame re-renders them.
    pub fn invalidate_shadows(&mut self) {
        self.shadow_maps_valid = false;
    }

    /// Depth layer `layer` of the shadow array as (side, values), for `--debug-shadow`.
    pub fn read_shadow_layer(&self, layer: u32) -> Result<Option<(u32, Vec<f32>)>> {
        match &self.shadows {
            Some(s) if layer < s.plan.depth_layers() => Ok(Some(s.read_layer(layer)?)),
            _ => Ok(None),
        }
    }

    /// The shadow passes' plan (`None`: the scene renders no shadow layer).
    pub fn shadow_plan(&self) -> Option<&shadow::ShadowPlan> {
        self.shadows.as_ref().map(|s| &s.plan)
    }

    pub fn samples(&self) -> u32 {
        self.pass.samples.as_raw()
    }

    /// Record the main pass of one frame into `cmd`, using frame slot `slot` (the caller has
    /// waited for that slot's previous frame). Timestamps mark each technique.
    pub fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        slot: usize,
        targets: &Targets,
        scene: &Scene,
        camera: &Camera,
        mut timestamps: Option<&mut Timestamps>,
    ) -> Result<FramePlan> {
        let plan = FramePlan::with_centres(scene, camera.position, &self.centres);
        let extent = targets.extent;
        let aspect = extent.width as f32 / extent.height.max(1) as f32;
        let mut uniforms = FrameUniforms::new(
            camera.view_projection(aspect),
            camera.position,
            self.scene_gpu.light_count,
            scene.shadows.reduce,
        );
        if let Some(light) = self.debug_shadow_fractions {
            uniforms.counts[1] = 1;
            uniforms.counts[2] = light;
        }
        let frame_slot = &mut self.slots[slot % FRAMES_IN_FLIGHT];
        frame_slot.uniforms.write(0, bytemuck::bytes_of(&uniforms))?;

        let d = &self.device.raw;
        // Shadow maps depend on the lights and casters, and a directional light's also on the
        // camera (its box is fitted to the view, and changes only in whole steps): a static
        // scene seen from a still camera renders them once (S21); a moving camera re-renders
        // the directional layers whose box changed, and only those.
        self.shadow_layers_rendered = 0;
        if let Some(shadows) = &mut self.shadows {
            let moved = shadows.fit_to_camera(cmd, scene, camera, aspect);
            let all = !self.shadow_maps_valid || !self.cache_shadows;
            if all || !moved.is_empty() {
                let only = if all { None } else { Some(moved.as_slice()) };
                let ts = timestamps.as_deref_mut();
                self.shadow_layers_rendered = shadows.record_layers(cmd, scene, &self.scene_gpu, ts, only);
                self.shadow_maps_valid = true;
            }
        }
        let bg = scene.background;
        let clear = [
            vk::ClearValue { color: vk::ClearColorValue { float32: [bg.x, bg.y, bg.z, 1.0] } },
            // Reversed Z: the far plane is depth 0.
            vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } },
        ];
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(self.pass.raw.raw)
            .framebuffer(targets.framebuffer.raw)
            .render_area(vk::Rect2D { offset: vk::Offset2D::default(), extent })
            .clear_values(&clear);
        unsafe {
            d.cmd_begin_render_pass(cmd, &begin, vk::SubpassContents::INLINE);
            set_viewport(&self.device, cmd, extent);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.pipeline_layout.raw,
                SET_FRAME,
                &[frame_slot.set],
                &[],
            );
            if let Some(shadows) = &self.shadows {
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    self.pipeline_layout.raw,
                    SET_SHADOW,
                    &[shadows.main_set],
                    &[],
                );
            }
        }
        let ctx = DrawContext {
            device: &self.device,
            cmd,
            layout: self.pipeline_layout.raw,
            scene,
            scene_gpu: &self.scene_gpu,
        };
        self.forward.record(&ctx, &plan.opaque);
        if let Some(ts) = timestamps.as_deref_mut() {
            ts.mark(cmd, "opaque");
        }
        self.markers.record(&ctx, scene, &plan.markers, self.scene_radius);
        if let Some(ts) = timestamps.as_deref_mut() {
            ts.mark(cmd, "markers");
        }
        self.transparent.record(&ctx, &plan.transparent);
        if let Some(ts) = timestamps.as_deref_mut() {
            ts.mark(cmd, "transparent");
        }
        unsafe { d.cmd_end_render_pass(cmd) };
        if let Some(ts) = timestamps {
            ts.mark(cmd, "resolve");
        }
        Ok(plan)
    }
}
