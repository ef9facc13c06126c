//! Shadows for every light (S7-S12): ONE depth image array with a layer per directional and spot
//! light and six per point light, rendered one layer at a time through single-layer views, and
//! sampled in the main pass through one 2D-array view with a comparison sampler (the layer is a
//! texture coordinate, so no descriptor indexing is needed).
//!
//! Light through transparent objects (S9, S10): for each view that sees a transparent caster, a
//! second layer of the same depth array holds the depth of the transparent surface nearest the
//! light, and a layer of a colour array holds the composed transmittance (A, B) of every
//! transparent surface along the ray (`transmittance.rs`, `transmit.frag`). Exact for transparent
//! layers that do not interleave with receivers along a light ray; docs/ARCHITECTURE.md says more.

pub mod budget;
mod cutout;
mod dirty;
mod draws;
pub mod hierarchy;
mod layers;
mod targets;
mod transmittance;

use cutout::{CasterPipelines, CutoutShaders, is_cutout_caster};
use dirty::{DirtyRects, TexelRect};
pub use draws::{CasterChoice, ShadowDraws, TransparentDraws};
use hierarchy::Hierarchy;
pub use layers::*;
use targets::*;
pub use targets::{SHADOW_ADVICE, check_shadow_budget};
use transmittance::Transmittance;

use std::sync::Arc;

use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;

use super::bounds::Aabb;
use super::constants::*;
use super::gpu_types::{CUTOUT_ATTRIBUTES, GpuShadowView, SHADOW_ATTRIBUTES, ShadowPush, VERTEX_BINDINGS};
use super::instances::Batch;
use super::light_views::{LightView, Projection, views_for_camera};
use super::upload::SceneGpu;
use crate::scene::{Camera, ColourSource, LightKind, Scene, ShadowBias};
use crate::vk::commands::{ImageState, image_barrier, one_shot, record_buffer_updates, transfer_to_host_barrier};
use crate::vk::descriptors::{DescriptorPool, DescriptorSetLayout, binding, write_buffer, write_image, write_images};
use crate::vk::pipeline::{Blend, GraphicsDesc, Pipeline, PipelineLayout};
use crate::vk::query::Timestamps;
use crate::vk::render_pass::{Framebuffer, RenderPass};
use crate::vk::shader::ShaderModule;
use crate::vk::{Buffer, Device, ImageView, Recorder, Result, SamplerDesc};

pub struct Shadows {
    layered: Option<Layered>,
    /// Render opaque layers in one layered pass, instead of one pass per layer, when every layer
    /// is re-rendered (on by default where supported: measured faster, docs/PERF.md). A subset
    /// (a light coming into view, a refitted directional box) always renders layer by layer.
    pub use_layered: bool,
    /// Draw non-cut-out casters from their meshes' welded triangles (`GpuMesh::welded`; the
    /// `welded-casters` skip), set by the renderer before each frame's shadow passes.
    pub welded_casters: bool,
    depth_pipeline: CasterPipelines,
    /// Coloured shadows: `Some` when some light view sees a transparent caster.
    transmittance: Option<Transmittance>,
    /// The min/max chain of every depth layer (opaque and transparent), rebuilt over what their
    /// renders changed.
    hierarchy: Hierarchy,
    pipeline_layout: PipelineLayout,
    pass_set: vk::DescriptorSet,
    /// The frame's instance buffer (`instances.rs`), bound as a vertex buffer by `begin`.
    instance_buffer: std::cell::Cell<vk::Buffer>,
    /// Set `SET_SHADOW` of the main pass.
    pub main_set: vk::DescriptorSet,
    _pool: DescriptorPool,
    _pass_set_layout: DescriptorSetLayout,
    depth: LayeredTarget,
    depth_pass: RenderPass,
    /// Per depth layer, the texels its last render drew: what its next render clears.
    dirty: DirtyRects,
    /// Per depth layer, the texels its renders changed since its min/max chain was last built
    /// there: what the next build covers (no build runs while both hierarchy skips are off or a
    /// frame is over its budget, so the changes add up until one does).
    unbuilt: DirtyRects,
    /// The texels this frame's renders changed, over every depth layer: what the chain's
    /// budget is compared with (a stale chain's catch-up is not counted against it).
    changed_now: std::cell::Cell<u64>,
    views: Buffer,
    /// The box around every object, for refitting directional boxes to the camera.
    scene_box: Aabb,
    /// The device's `DEPTH_SAMPLER`, for the layer view.
    depth_sampler: vk::Sampler,
    pub plan: ShadowPlan,
    /// World-space bounds of every object, computed once: culling casters per view must not walk
    /// every vertex every frame.
    bounds: Vec<Aabb>,
    /// The (planar object, light) pairs where the plane can shadow nothing (`plane_shadows`),
    /// found the first time the draws are planned: objects and lights do not move.
    idle_planes: std::cell::OnceCell<std::collections::HashSet<(usize, usize)>>,
    device: Arc<Device>,
}

/// How the lit shader compares against the depth array: bilinear comparisons (so PCF taps
/// interpolate), and outside the map depth 0, the far plane, which reads as lit (S12).
const COMPARE_SAMPLER: SamplerDesc = SamplerDesc {
    filter: vk::Filter::LINEAR,
    mipmap: vk::SamplerMipmapMode::NEAREST,
    address: [
        vk::SamplerAddressMode::CLAMP_TO_BORDER,
        vk::SamplerAddressMode::CLAMP_TO_BORDER,
        vk::SamplerAddressMode::CLAMP_TO_EDGE,
    ],
    border: vk::BorderColor::FLOAT_TRANSPARENT_BLACK,
    compare: Some(vk::CompareOp::GREATER_OR_EQUAL),
    all_levels: false,
    max_anisotropy: None,
};

/// Stored depths read as they are (PCSS's blocker search, the transparent-depth test and the
/// layer view): nearest texel, depth 0 outside.
const DEPTH_SAMPLER: SamplerDesc = SamplerDesc { filter: vk::Filter::NEAREST, compare: None, ..COMPARE_SAMPLER };

impl Shadows {
    /// `None` when no light needs a shadow layer: then no image, pass or descriptor exists.
    pub fn new(
        device: &Arc<Device>,
        scene: &Scene,
        plan: ShadowPlan,
        bounds: Vec<Aabb>,
        main_layout: &DescriptorSetLayout,
        material_layout: &DescriptorSetLayout,
    ) -> Result<Option<Self>> {
        if plan.is_empty() {
            return Ok(None);
        }
        // The budget keeps the plan inside the uniform block (`ShadowBudget::of_device`).
        if plan.layers.len() > MAX_SHADOW_VIEWS as usize {
            let n = plan.layers.len();
            return Err(crate::vk::Error::OutOfMemory(format!(
                "{n} shadow views, more than the {MAX_SHADOW_VIEWS} the shaders hold; lower scene.shadows.max_layers"
            )));
        }
        let depth_pass = layer_pass(device, SHADOW_FORMAT, true)?;
        let depth = LayeredTarget::new(
            device,
            "shadow depth array",
            SHADOW_FORMAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            plan.resolution,
            plan.depth_layers(),
            &depth_pass,
        )?;
        // Reversed depth: 0 is the far plane, so a cleared texel never occludes.
        depth.initialise(
            device,
            vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } },
        )?;
        let views = Buffer::with_data(
            device,
            "shadow views",
            bytemuck::cast_slice(&block_of(gpu_views(scene, &plan, &bounds))),
            // Transfer destination: directional views are refitted inside the command buffer.
            vk::BufferUsageFlags::UNIFORM_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::CpuToGpu,
        )?;
        let pass_set_layout = DescriptorSetLayout::new(
            device,
            &[binding(BINDING_SHADOW_PASS_VIEWS, vk::DescriptorType::UNIFORM_BUFFER, vk::ShaderStageFlags::VERTEX)],
        )?;
        let push = [vk::PushConstantRange {
            stage_flags: vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            offset: 0,
            size: std::mem::size_of::<ShadowPush>() as u32,
        }];
        let set_layouts = [pass_set_layout.raw, material_layout.raw];
        let pipeline_layout = PipelineLayout::new(device, &set_layouts, &push)?;
        let vert =
            ShaderModule::new(device, "shadow.vert", include_bytes!(concat!(env!("OUT_DIR"), "/shadow.vert.spv")))?;
        let cutout = CutoutShaders::load(device, scene)?;
        let layout = pipeline_layout.raw;
        let none = vk::CullModeFlags::NONE;
        let depth_pipeline = CasterPipelines {
            solid: depth_only_pipeline(device, (&vert, None), layout, &depth_pass, none)?,
            cutout: cutout
                .as_ref()
                .map(|c| depth_only_pipeline(device, (&c.vert, Some(&c.frag)), layout, &depth_pass, none))
                .transpose()?,
            front_faces: Some(depth_only_pipeline(
                device,
                (&vert, None),
                layout,
                &depth_pass,
                vk::CullModeFlags::BACK,
            )?),
        };
        let layered = layered_pass(device, &plan, &depth, &depth_pass, (layout, cutout.as_ref()))?;
        let transmittance = Transmittance::new(device, &plan, (&vert, cutout.as_ref()), layout)?;
        let depth_sampler = device.sampler(&DEPTH_SAMPLER)?;
        let hierarchy =
            Hierarchy::new(device, plan.resolution, plan.depth_layers(), depth.array_view.raw, depth_sampler)?;

        let pool = DescriptorPool::new(
            device,
            2,
            &[
                vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 2 },
                vk::DescriptorPoolSize { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, descriptor_count: 4 },
            ],
        )?;
        let sets = pool.allocate(&[pass_set_layout.raw, main_layout.raw])?;
        let (pass_set, main_set) = (sets[0], sets[1]);
        write_buffer(device, pass_set, BINDING_SHADOW_PASS_VIEWS, vk::DescriptorType::UNIFORM_BUFFER, views.raw);
        write_buffer(device, main_set, BINDING_SHADOW_VIEWS, vk::DescriptorType::UNIFORM_BUFFER, views.raw);
        let array = depth.array_view.raw;
        write_image(device, main_set, BINDING_SHADOW_MAP, array, device.sampler(&COMPARE_SAMPLER)?);
        write_image(device, main_set, BINDING_SHADOW_DEPTH, array, depth_sampler);
        let hierarchy_sampler = device.sampler(&hierarchy::HIERARCHY_SAMPLER)?;
        let (chain, general) = (hierarchy.view.raw, vk::ImageLayout::GENERAL);
        write_images(device, main_set, BINDING_SHADOW_HIERARCHY, chain, hierarchy_sampler, general);
        if let Some(t) = &transmittance {
            let sampler = device.sampler(&transmittance::TRANSMITTANCE_SAMPLER)?;
            write_image(device, main_set, BINDING_TRANSMITTANCE, t.target.array_view.raw, sampler);
        }

        Ok(Some(Self {
            use_layered: layered.is_some(),
            welded_casters: true,
            layered,
            depth_pipeline,
            transmittance,
            hierarchy,
            pipeline_layout,
            pass_set,
            instance_buffer: std::cell::Cell::new(vk::Buffer::null()),
            main_set,
            _pool: pool,
            _pass_set_layout: pass_set_layout,
            dirty: DirtyRects::new(plan.depth_layers() as usize),
            unbuilt: DirtyRects::new(plan.depth_layers() as usize),
            changed_now: std::cell::Cell::new(0),
            depth,
            depth_pass,
            views,
            scene_box: Aabb::union_of(&bounds),
            depth_sampler,
            plan,
            bounds,
            idle_planes: std::cell::OnceCell::new(),
            device: device.clone(),
        }))
    }

    /// Take the per-light shadow settings (bias, filter) of `new`, a plan of the same scene made
    /// after only those changed, keeping everything else: the views (directional ones stay
    /// fitted to the camera), images, passes and pipelines. The views buffer is rewritten, so the
    /// GPU must be idle. Returns false, changing nothing, where `new` has other layers (another
    /// resolution, a light that gained or lost its shadow): that needs new shadow resources.
    pub(super) fn retune(&mut self, scene: &Scene, new: &ShadowPlan) -> Result<bool> {
        let same_layers = new.resolution == self.plan.resolution
            && new.transparent_layers == self.plan.transparent_layers
            && new.receiver_layers == self.plan.receiver_layers
            && new.layers.len() == self.plan.layers.len()
            && new.layers.iter().zip(&self.plan.layers).all(|(n, l)| {
                (n.view.light, n.view.face, n.size, n.transparent, &n.receivers)
                    == (l.view.light, l.view.face, l.size, l.transparent, &l.receivers)
            });
        if !same_layers {
            return Ok(false);
        }
        for (layer, n) in self.plan.layers.iter_mut().zip(&new.layers) {
            layer.bias = n.bias;
            layer.bias_clamp = match layer.view.projection {
                // Refitted to the camera: the clamp of the view in use (as `fit_to_camera`).
                Projection::Orthographic { .. } => bias_clamp(&layer.view, layer.size, &layer.bias, layer.view.near),
                // Perspective views never move, so the new plan's clamp is this view's.
                Projection::Perspective { .. } => n.bias_clamp,
            };
        }
        self.plan.light_info = new.light_info.clone();
        self.views.write(0, bytemuck::cast_slice(&block_of(gpu_views(scene, &self.plan, &self.bounds))))?;
        Ok(true)
    }

    /// Fit every directional light's box to `camera` (aspect = width / height). Layers whose view
    /// changed get their new view written into the views buffer, recorded into `cmd` (ordered
    /// after earlier frames' reads and before this frame's passes), and are returned: they need
    /// re-rendering. Stable boxes (light_views::views_for_camera) make this empty for small moves.
    pub fn fit_to_camera(&mut self, cmd: vk::CommandBuffer, scene: &Scene, camera: &Camera, aspect: f32) -> Vec<usize> {
        let mut changed = Vec::new();
        for (li, info) in self.plan.light_info.iter().enumerate() {
            if info.view_count == 0
                || !matches!(scene.lights.get(li).map(|l| l.kind), Some(LightKind::Directional { .. }))
            {
                continue;
            }
            let res = self.plan.resolution;
            // One view per cascade, in the order of the light's layers; a box that still holds
            // its slice stays (hysteresis: `light_views::keeps`).
            let first = info.first_view as usize;
            let previous: Vec<LightView> =
                self.plan.layers[first..first + info.view_count as usize].iter().map(|l| l.view).collect();
            let fitted =
                views_for_camera(scene, li, res, self.scene_box.sphere(), self.scene_box, camera, aspect, &previous);
            for (k, view) in fitted.iter().enumerate().take(info.view_count as usize) {
                let i = info.first_view as usize + k;
                let Some(layer) = self.plan.layers.get_mut(i) else { continue };
                if *view != layer.view {
                    layer.view = *view;
                    // Orthographic: the clamp does not depend on the nearest caster.
                    layer.bias_clamp = bias_clamp(view, layer.size, &layer.bias, view.near);
                    changed.push(i);
                }
            }
        }
        self.record_view_updates(cmd, scene, &changed);
        changed
    }

    /// Take `plan`, the plan in use with the layers `changed` given to other lights
    /// (`budget::swapped_in_place`): their views are written into the views buffer, recorded into
    /// `cmd` as `fit_to_camera` does; every other layer keeps its view and its cached map.
    pub fn adopt_in_place(&mut self, cmd: vk::CommandBuffer, scene: &Scene, plan: ShadowPlan, changed: &[usize]) {
        self.plan = plan;
        self.record_view_updates(cmd, scene, changed);
    }

    /// Record into `cmd` the writes of layers `changed`'s views into the views buffer, ordered after
    /// earlier frames' reads and before this frame's passes.
    fn record_view_updates(&self, cmd: vk::CommandBuffer, scene: &Scene, changed: &[usize]) {
        if changed.is_empty() {
            return;
        }
        let views = gpu_views(scene, &self.plan, &self.bounds);
        let size = std::mem::size_of::<GpuShadowView>();
        let updates: Vec<(u64, &[u8])> =
            changed.iter().map(|&i| ((i * size) as u64, bytemuck::bytes_of(&views[i]))).collect();
        record_buffer_updates(&self.device, cmd, &self.views, &updates);
    }

    /// Read back depth layer `layer` (after the frame that rendered it has completed), as
    /// linear depth values in [0, 1] (1 = at the light's near plane). For `--debug-shadow`.
    pub fn read_layer(&self, layer: u32) -> Result<(u32, Vec<f32>)> {
        let res = self.plan.resolution;
        let bytes = u64::from(res) * u64::from(res) * 4;
        let buffer = Buffer::new(
            &self.device,
            "shadow layer readback",
            bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let range = vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::DEPTH,
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: layer,
            layer_count: 1,
        };
        let image = self.depth.image.raw;
        let d = &self.device.raw;
        // SAFETY: `one_shot` hands over a recording command buffer and waits for it; the image
        // and buffer outlive that wait; the barriers return the layer to SHADER_READ_ONLY_OPTIMAL.
        one_shot(&self.device, |cmd| unsafe {
            // The earlier frame finished (the caller waited); the copy only waits for layouts.
            let sampled_before = ImageState { access: vk::AccessFlags::empty(), ..ImageState::SAMPLED };
            image_barrier(&self.device, cmd, image, range, sampled_before, ImageState::TRANSFER_SRC);
            let extent = vk::Extent2D { width: res, height: res };
            let region = [crate::vk::commands::level_to_buffer(vk::ImageAspectFlags::DEPTH, 0, layer, extent)];
            d.cmd_copy_image_to_buffer(cmd, image, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, buffer.raw, &region);
            // The copy's writes reach the host; the layer goes back to being sampled.
            transfer_to_host_barrier(&self.device, cmd);
            let read_done = ImageState { access: vk::AccessFlags::empty(), ..ImageState::TRANSFER_SRC };
            image_barrier(&self.device, cmd, image, range, read_done, ImageState::SAMPLED);
        })?;
        let data = buffer.mapped().map(|b| bytemuck::cast_slice::<u8, f32>(b).to_vec()).unwrap_or_default();
        Ok((res, data))
    }

    /// Depth layer `vi` (opaque or transparent) is rendered: its texels `cleared` and `drawn`
    /// change (for its chain).
    fn changed(&self, vi: usize, cleared: Option<TexelRect>, drawn: Option<TexelRect>) {
        let both = cleared.into_iter().chain(drawn).reduce(TexelRect::union);
        self.changed_now.set(self.changed_now.get() + both.map_or(0, |r| r.area()));
        self.unbuilt.add(vi, both);
    }

    /// Whether the min/max chain holds what every depth layer holds (no render changed a layer
    /// since its chain was last built): only then may the lit shader decide by it.
    pub fn chain_current(&self) -> bool {
        (0..self.plan.depth_layers() as usize).all(|l| self.unbuilt.get(l).is_none())
    }

    /// Read back level `level` of the min/max hierarchy of depth layer `layer` (after the frame
    /// that built it has completed), as (side, (farthest, nearest) per texel).
    pub fn read_hierarchy(&self, layer: u32, level: u32) -> Result<(u32, Vec<[f32; 2]>)> {
        self.hierarchy.read(&self.device, layer, level)
    }

    /// Every opaque layer in one render pass: per light and mesh, one instanced draw covers every
    /// caster in every view of that light that sees it (each entry's view picks gl_Layer).
    fn record_layered(
        &self,
        rec: Recorder<'_>,
        gpu: &SceneGpu,
        scene: &Scene,
        layered: &Layered,
        lights: &[(usize, Vec<Batch>)],
        draws: &ShadowDraws,
    ) {
        // Every layer of these lights is re-rendered: each clears what it last drew (the
        // framebuffer's layer k is array layer k).
        let clears: Vec<vk::ClearRect> = lights
            .iter()
            .flat_map(|(light, _)| {
                let info = &self.plan.light_info[*light];
                info.first_view as usize..(info.first_view + info.view_count) as usize
            })
            .filter_map(|vi| {
                let drawn = draws.depth_rect(vi, self.plan.layers[vi].size);
                let cleared = self.dirty.replace(vi, drawn);
                self.changed(vi, cleared, drawn);
                cleared.map(|r| r.clear_rect(vi as u32))
            })
            .collect();
        self.begin(rec, &self.depth_pass, &layered.framebuffer, self.plan.resolution, (DEPTH_CLEAR, &clears));
        for (light, batches) in lights {
            let info = &self.plan.light_info[*light];
            let first = info.first_view as usize;
            let views = &self.plan.layers[first..first + info.view_count as usize];
            let layer = &views[0];
            let _label = rec.label_with(|| format!("shadow layers of light {light} (layered)"));
            rec.set_viewport(vk::Extent2D { width: layer.size, height: layer.size });
            // One bias for all of the light's layers: the loosest clamp of them, so no face gets
            // less bias than its own clamp allows (a face that sees no caster has a tiny one, and
            // a wide spot's first face may be such a face).
            let loosest = views.iter().map(|l| l.bias_clamp).fold(0.0f32, f32::max);
            self.set_depth_bias(rec, &layer.bias, loosest);
            self.draw_batches(rec, scene, gpu, batches, &layered.pipeline);
        }
        rec.end_render_pass();
    }

    /// A layer's rasteriser bias and its clamp (`ShadowLayer::bias_clamp`). Reversed depth:
    /// pushing a caster away from the light makes its depth smaller, so every term is negative,
    /// and so is the clamp (a floor on the sum). Without the `depthBiasClamp` feature the clamp
    /// must be 0 (none).
    fn set_depth_bias(&self, rec: Recorder<'_>, bias: &ShadowBias, bias_clamp: f32) {
        let clamp = if self.device.info.depth_bias_clamp { -bias_clamp } else { 0.0 };
        rec.set_depth_bias(-bias.constant, clamp, -bias.slope);
    }

    /// The depth array's 2D-array view (every layer) and the non-comparison sampler that reads
    /// raw depth. Outside the shadow passes the array is in SHADER_READ_ONLY_OPTIMAL, and the
    /// passes' final dependency makes their writes visible to later fragment-shader reads.
    pub fn depth_array(&self) -> (vk::ImageView, vk::Sampler) {
        (self.depth.array_view.raw, self.depth_sampler)
    }

    pub fn supports_layered(&self) -> bool {
        self.layered.is_some()
    }

    pub fn has_transmittance(&self) -> bool {
        self.transmittance.is_some()
    }

    fn push(&self, rec: Recorder<'_>, push: &ShadowPush) {
        rec.push(self.pipeline_layout.raw, vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT, push);
    }

    /// Draw `batches` of casters with `pipelines` (cut-out casters with its cut-out variant and
    /// their material's set, for the mask), each with its object's colour and alpha in the push
    /// constants (read only by the transmittance pass). Binds a pipeline only when it changes.
    fn draw_batches(
        &self,
        rec: Recorder<'_>,
        scene: &Scene,
        gpu: &SceneGpu,
        batches: &[Batch],
        pipelines: &CasterPipelines,
    ) {
        let mut bound = vk::Pipeline::null();
        for b in batches {
            let o = &scene.objects[b.object];
            let m = &scene.materials[o.material];
            let cutout = is_cutout_caster(scene, b.object);
            let pipeline = pipelines.of(cutout, b.front_faces);
            if pipeline.raw != bound {
                rec.bind_pipeline(pipeline);
                bound = pipeline.raw;
            }
            if let Some(set) = gpu.material_sets.get(o.material).copied().flatten().filter(|_| cutout) {
                rec.bind_sets(self.pipeline_layout.raw, SET_MATERIAL, &[set]);
            }
            let c = match m.diffuse {
                ColourSource::Constant(c) => c,
                ColourSource::Texture(_) => Vec3::ONE,
            };
            self.push(rec, &ShadowPush { colour: [c.x, c.y, c.z, m.alpha] });
            gpu.meshes[o.mesh].draw_caster(&rec, b.count, b.first, self.welded_casters && !cutout);
        }
    }

    /// Begin `pass` on `framebuffer`, clear `rects` of its attachment with `clear` (what the
    /// layers' last renders drew: the pass loads the rest), bind the shadow passes' set, and
    /// draw into the `size`² square the layer uses (a light with resolution scale < 1 uses a
    /// corner of the array).
    fn begin(
        &self,
        rec: Recorder<'_>,
        pass: &RenderPass,
        framebuffer: &Framebuffer,
        size: u32,
        (clear, rects): (vk::ClearAttachment, &[vk::ClearRect]),
    ) {
        rec.begin_render_pass(pass, framebuffer, &[]);
        rec.clear_attachments(clear, rects);
        rec.bind_sets(self.pipeline_layout.raw, SET_SHADOW_PASS, &[self.pass_set]);
        rec.bind_instance_buffer(self.instance_buffer.get());
        rec.set_viewport(vk::Extent2D { width: size, height: size });
    }

    /// Record `draws` (`Shadows::draws`, whose entries are in the frame's instance buffer,
    /// bound as `instances`), then, with `hierarchy` (the most changed texels a build may cover),
    /// the min/max chain over what the layers' renders changed since its last build; more than
    /// that many and the changes wait for a later build (`chain_current` says whether the chain
    /// holds every layer's contents). Returns the depth layers rendered.
    ///
    /// Timed per group (`SHADOW_GROUPS`), a mark after each group that rendered something, so at
    /// most four marks a frame whatever the layer count: the opaque layers grouped by their
    /// light's kind (or the one layered pass), then every transmittance layer. Each layer has its
    /// own framebuffer and render pass, so the order they are recorded in changes nothing.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        rec: Recorder<'_>,
        scene: &Scene,
        gpu: &SceneGpu,
        draws: &ShadowDraws,
        instances: vk::Buffer,
        hierarchy: Option<u64>,
        mut timestamps: Option<&mut Timestamps>,
    ) -> u32 {
        self.instance_buffer.set(instances);
        self.changed_now.set(0);
        let mut mark = |name: &'static str| {
            if let Some(ts) = timestamps.as_deref_mut() {
                ts.mark(rec.raw(), name);
            }
        };
        if let (Some(layered), Some(lights)) = (&self.layered, &draws.layered) {
            let _label = rec.label(LAYERED_GROUP);
            self.record_layered(rec, gpu, scene, layered, lights, draws);
            mark(LAYERED_GROUP);
        }
        for (group, name) in draws.layers.iter().zip(KIND_GROUPS) {
            let _label = (!group.is_empty()).then(|| rec.label(name));
            for (vi, batches) in group {
                let drawn = draws.depth_rect(*vi, self.plan.layers[*vi].size);
                self.record_opaque_layer(rec, scene, gpu, *vi, batches, drawn);
            }
            if !group.is_empty() {
                mark(name);
            }
        }
        let label = (!draws.transparent.is_empty()).then(|| rec.label(TRANSMITTANCE_GROUP));
        for t in &draws.transparent {
            self.record_transparent_layers(rec, scene, gpu, t, draws);
        }
        drop(label);
        if !draws.transparent.is_empty() {
            mark(TRANSMITTANCE_GROUP);
        }
        if hierarchy.is_some_and(|most| !self.chain_current() && self.changed_now.get() <= most) {
            // Each depth layer, opaque and transparent, over what changed since its last build.
            let changed: Vec<(u32, TexelRect)> =
                (0..self.plan.depth_layers()).filter_map(|l| self.unbuilt.take(l as usize).map(|r| (l, r))).collect();
            self.hierarchy.record(rec, &changed);
            mark(HIERARCHY_GROUP);
        }
        draws.rendered.len() as u32
    }

    /// Opaque depth layer `vi`: the opaque casters its view sees, batched by mesh, which draw
    /// within `drawn` (`ShadowDraws::depth_rect`).
    fn record_opaque_layer(
        &self,
        rec: Recorder<'_>,
        scene: &Scene,
        gpu: &SceneGpu,
        vi: usize,
        batches: &[Batch],
        drawn: Option<TexelRect>,
    ) {
        let layer = &self.plan.layers[vi];
        let _label = rec.label_with(|| self.layer_label(scene, vi, vi));
        let cleared = self.dirty.replace(vi, drawn);
        self.changed(vi, cleared, drawn);
        let clears: Vec<vk::ClearRect> = cleared.iter().map(|r| r.clear_rect(0)).collect();
        self.begin(rec, &self.depth_pass, &self.depth.framebuffers[vi], layer.size, (DEPTH_CLEAR, &clears));
        self.set_depth_bias(rec, &layer.bias, layer.bias_clamp);
        self.draw_batches(rec, scene, gpu, batches, &self.depth_pipeline);
        rec.end_render_pass();
    }

    /// What GPU tools show for depth layer `depth_layer` of view `vi`: "shadow layer 3 (light 1
    /// "lamp", face +Y)".
    fn layer_label(&self, scene: &Scene, vi: usize, depth_layer: usize) -> String {
        const FACES: [&str; 6] = ["+X", "-X", "+Y", "-Y", "+Z", "-Z"];
        let v = &self.plan.layers[vi].view;
        let name = scene.lights.get(v.light).map_or("", |l| l.name.as_str());
        let kind = if depth_layer >= self.plan.layers.len() { "transparent shadow layer" } else { "shadow layer" };
        let faces = self.plan.light_info.get(v.light).is_some_and(|i| i.view_count == POINT_LIGHT_VIEWS);
        match scene.lights.get(v.light).map(|l| l.kind) {
            Some(LightKind::Point { .. } | LightKind::Spot { .. }) if faces => {
                let face = FACES.get(v.face as usize).copied().unwrap_or("?");
                format!("{kind} {depth_layer} (light {} \"{name}\", face {face})", v.light)
            }
            _ => format!("{kind} {depth_layer} (light {} \"{name}\")", v.light),
        }
    }

    /// Whether object `i`'s box is inside `view`'s frustum (casters outside are not drawn).
    fn sees(&self, view: &LightView, i: usize) -> bool {
        !self.bounds[i].outside(view.view_proj)
    }

    /// Whether opaque caster `i` is drawn into light `light`'s opaque depth layers: not where it
    /// is planar (`planes`, per object, `SceneGpu::planes`) and no other object reaches past the
    /// plane's far side from the light (`plane_shadows`).
    pub(super) fn casts_into(&self, scene: &Scene, planes: &[Option<(Vec3, f32)>], i: usize, light: usize) -> bool {
        // The skip off (no planes given): every plane casts, and the cache is left for the planes.
        if planes.is_empty() {
            return true;
        }
        let idle = self.idle_planes.get_or_init(|| {
            let mut idle = std::collections::HashSet::new();
            for (p, plane) in planes.iter().enumerate().filter_map(|(p, plane)| Some((p, (*plane)?))) {
                for (l, source) in scene.lights.iter().enumerate() {
                    if !plane_shadows((&self.bounds, self.scene_box), p, plane, source) {
                        idle.insert((p, l));
                    }
                }
            }
            idle
        });
        !idle.contains(&(i, light))
    }

    /// Whether caster `i` may cull its back faces in light `light`'s opaque depth layers: a
    /// closed, unmirrored mesh (`closed`, `SceneGpu::closed`) that the light sees from outside.
    /// A ray from the light enters such a solid through a front face, so its front faces alone
    /// hold the nearest depth of every texel it covers, and the layer keeps its depths with half
    /// the triangles rasterised. From outside: a point or spot light outside the object's box by
    /// more than its views' near planes reach (a near plane cutting into the solid would show its
    /// inside); a directional light's views are fitted around their casters, and only where the
    /// device clamps depth (no near-plane clipping) is that enough.
    pub(super) fn front_faces_cast(&self, closed: &[bool], i: usize, light: usize) -> bool {
        if !closed.get(i).copied().unwrap_or(false) {
            return false;
        }
        let Some(info) = self.plan.light_info.get(light).filter(|info| info.view_count > 0) else {
            return false;
        };
        let Some(layer) = self.plan.layers.get(info.first_view as usize) else {
            return false;
        };
        let view = &layer.view;
        match view.projection {
            Projection::Orthographic { .. } => self.device.info.depth_clamp,
            Projection::Perspective { fov_rad } => {
                // The near plane's corners, with a margin.
                let reach = view.near * (1.0 + (fov_rad * 0.5).tan() * std::f32::consts::SQRT_2) * 1.01;
                let b = self.bounds[i];
                let inside = view.origin.cmpge(b.lo - reach).all() && view.origin.cmple(b.hi + reach).all();
                !inside
            }
        }
    }

    /// The transparent layers of one view: the nearest transparent depth, the composed
    /// transmittance of its casters (nearest the light first), and each transparent receiver's
    /// transmittance of the casters before it.
    fn record_transparent_layers(
        &self,
        rec: Recorder<'_>,
        scene: &Scene,
        gpu: &SceneGpu,
        draws: &TransparentDraws,
        all: &ShadowDraws,
    ) {
        let (vi, casters) = (draws.view, draws.casters.as_slice());
        let layer = &self.plan.layers[vi];
        let (Some(t), Some(transmittance)) = (layer.transparent, &self.transmittance) else {
            return;
        };
        let depth_layer = self.plan.layers.len() + t as usize;
        let label = rec.label_with(|| self.layer_label(scene, vi, depth_layer));
        let drawn = all.depth_rect(depth_layer, layer.size);
        let cleared = self.dirty.replace(depth_layer, drawn);
        self.changed(depth_layer, cleared, drawn);
        let clears: Vec<vk::ClearRect> = cleared.iter().map(|r| r.clear_rect(0)).collect();
        let framebuffer = &self.depth.framebuffers[depth_layer];
        self.begin(rec, &self.depth_pass, framebuffer, layer.size, (DEPTH_CLEAR, &clears));
        self.set_depth_bias(rec, &layer.bias, layer.bias_clamp);
        self.draw_batches(rec, scene, gpu, casters, &self.depth_pipeline);
        rec.end_render_pass();
        drop(label);
        let label = rec.label_with(|| format!("transmittance layer {t} (view {vi})"));
        transmittance.record(self, rec, scene, gpu, (t, layer.size, all.colour_rect(t as usize, layer.size)), casters);
        drop(label);
        for (r, before) in &draws.receivers {
            let _label = rec.label_with(|| format!("transmittance layer {r} (view {vi}, a transparent receiver)"));
            let drawn = all.colour_rect(*r as usize, layer.size);
            transmittance.record(self, rec, scene, gpu, (*r, layer.size, drawn), before);
        }
    }
}

/// The views buffer's contents: `views`, then empty views up to the uniform block's
/// `MAX_SHADOW_VIEWS` (the shaders declare that many, so the buffer holds that many).
fn block_of(mut views: Vec<GpuShadowView>) -> Vec<GpuShadowView> {
    views.resize(views.len().max(MAX_SHADOW_VIEWS as usize), bytemuck::Zeroable::zeroed());
    views
}

/// Whether planar object `p` (its world plane `(n, d)`) can shadow anything from `light`: only a
/// point on the plane's far side from the light can have the plane between it and the light, so
/// where every other object's box lies on the light's side (or on the plane, within a hair of the
/// scene's size: a box standing on a floor), the plane is left out of the light's opaque layers.
/// Its depth there only ever occluded what it cannot shadow: the receiver plane's extrapolation
/// across a filter, near the contact of an object standing on it, and the floor's own acne. A
/// light in the plane (or a directional light along it) keeps it.
/// `bounds`: every object's box, and the box around them all.
fn plane_shadows((bounds, scene): (&[Aabb], Aabb), p: usize, (n, d): (Vec3, f32), light: &crate::scene::Light) -> bool {
    let side = match light.kind {
        LightKind::Directional { direction } => -n.dot(direction),
        LightKind::Point { position } | LightKind::Spot { position, .. } => n.dot(position) - d,
    };
    let hair = 1e-5 * (scene.hi - scene.lo).length().max(1e-30) + 1e-6;
    if side.abs() <= hair || !side.is_finite() {
        return true;
    }
    bounds
        .iter()
        .enumerate()
        .filter(|(j, b)| *j != p && !b.is_empty())
        .any(|(_, b)| b.corners().iter().any(|c| side.signum() * (n.dot(*c) - d) < -hair))
}

/// The depth-only pipeline of the shadow passes, for the per-layer vertex shader or the layered
/// one (with a fragment shader: a cut-out caster's, which reads the mask at the texture
/// coordinate): both faces cast (`cull` NONE: open meshes and planes shadow from either side)
/// or, for closed casters the light sees from outside, the front faces only (BACK), reversed-Z
/// depth, depth bias set per layer, and depth clamping where the device has it, so casters
/// between the light and its near plane still cast (pancaking).
fn depth_only_pipeline(
    device: &Arc<Device>,
    (vertex, fragment): (&ShaderModule, Option<&ShaderModule>),
    layout: vk::PipelineLayout,
    pass: &RenderPass,
    cull: vk::CullModeFlags,
) -> Result<Pipeline> {
    Pipeline::graphics(
        device,
        &GraphicsDesc {
            fragment,
            vertex_bindings: &VERTEX_BINDINGS,
            vertex_attributes: if fragment.is_some() { &CUTOUT_ATTRIBUTES } else { &SHADOW_ATTRIBUTES },
            depth_test: true,
            depth_write: true,
            depth_compare: vk::CompareOp::GREATER_OR_EQUAL,
            dynamic_depth_bias: true,
            depth_clamp: device.info.depth_clamp,
            blend: Blend::NoColour,
            cull,
            ..GraphicsDesc::new(vertex, layout, pass.raw)
        },
    )
}

/// The layered pass over every opaque layer (`shadow_layered.vert` writes gl_Layer): `None`
/// where the device has no `shaderOutputLayer`.
fn layered_pass(
    device: &Arc<Device>,
    plan: &ShadowPlan,
    depth: &LayeredTarget,
    depth_pass: &RenderPass,
    (layout, cutout): (vk::PipelineLayout, Option<&CutoutShaders>),
) -> Result<Option<Layered>> {
    if !device.info.shader_output_layer {
        return Ok(None);
    }
    let vert = ShaderModule::new(
        device,
        "shadow_layered.vert",
        include_bytes!(concat!(env!("OUT_DIR"), "/shadow_layered.vert.spv")),
    )?;
    let none = vk::CullModeFlags::NONE;
    let pipeline = CasterPipelines {
        solid: depth_only_pipeline(device, (&vert, None), layout, depth_pass, none)?,
        cutout: match cutout {
            Some(c) => Some(depth_only_pipeline(
                device,
                (&CutoutShaders::layered_vert(device)?, Some(&c.frag)),
                layout,
                depth_pass,
                none,
            )?),
            None => None,
        },
        front_faces: Some(depth_only_pipeline(device, (&vert, None), layout, depth_pass, vk::CullModeFlags::BACK)?),
    };
    let n = plan.layers.len() as u32;
    let range = vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::DEPTH,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: n,
    };
    let view = ImageView::new(
        device,
        "shadow opaque layers",
        depth.image.raw,
        SHADOW_FORMAT,
        vk::ImageViewType::TYPE_2D_ARRAY,
        range,
    )?;
    let extent = vk::Extent2D { width: plan.resolution, height: plan.resolution };
    let framebuffer = Framebuffer::layered(device, depth_pass, &[view.raw], extent, n)?;
    Ok(Some(Layered { pipeline, framebuffer, _view: view }))
}

/// The timestamp scope of the layered pass (every opaque layer at once).
pub const LAYERED_GROUP: &str = "shadows: layered";
/// The scopes of the opaque layers rendered one pass per layer, by light kind (`kind_group`).
pub const KIND_GROUPS: [&str; 3] = ["shadows: directional", "shadows: spot", "shadows: point"];
/// The scope of every transmittance layer (transparent depth and composed (A, B)): a technique
/// of its own (S9), timed apart in both paths, since the layered pass renders only opaque layers.
pub const TRANSMITTANCE_GROUP: &str = "shadows: transmittance";
/// A depth layer's clear: reversed depth, 0 is the far plane, so a cleared texel never occludes.
const DEPTH_CLEAR: vk::ClearAttachment = vk::ClearAttachment {
    aspect_mask: vk::ImageAspectFlags::DEPTH,
    color_attachment: 0,
    clear_value: vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } },
};

/// The scope of the min/max hierarchy build of the layers rendered (`hierarchy.rs`).
pub const HIERARCHY_GROUP: &str = "shadows: hierarchy";
/// Every shadow scope a frame may have, in recording order.
pub const SHADOW_GROUPS: [&str; 6] =
    [LAYERED_GROUP, KIND_GROUPS[0], KIND_GROUPS[1], KIND_GROUPS[2], TRANSMITTANCE_GROUP, HIERARCHY_GROUP];

/// Whether a timestamp scope is one of the shadow passes' (their sum is the shadow time).
pub fn is_shadow_pass(name: &str) -> bool {
    SHADOW_GROUPS.contains(&name)
}

/// Index into `KIND_GROUPS` of the light that `layer` belongs to.
fn kind_group(scene: &Scene, layer: &ShadowLayer) -> usize {
    match scene.lights.get(layer.view.light).map(|l| l.kind) {
        Some(LightKind::Directional { .. }) => 0,
        Some(LightKind::Spot { .. }) => 1,
        _ => 2,
    }
}
