//! Rendering techniques, one file each, above the scene-agnostic `vk` core. `Renderer` owns a
//! scene's GPU data and pipelines and records one frame: it consumes a `FramePlan` and draws it
//! into `Targets`. Headless rendering (`headless`) and the viewer (`crate::viewer`) both use it.

pub mod bounds;
pub mod cascades;
pub mod chunks;
pub mod clusters;
pub mod constants;
pub mod forward;
pub mod gpu_types;
pub mod headless;
pub mod instances;
pub mod light_slots;
pub mod light_views;
pub mod markers;
pub mod plan;
pub mod present;
pub mod receivers;
pub mod shadow;
pub mod specialisation;
pub mod targets;
pub mod transparent;
pub mod upload;

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::scene::{Camera, Scene};
use crate::vk::descriptors::{DescriptorPool, DescriptorSetLayout, binding, write_buffer};
use crate::vk::frame::{FRAMES_IN_FLIGHT, PerFrame, Slot};
use crate::vk::pipeline::{Pipeline, PipelineLayout};
use crate::vk::query::Timestamps;
use crate::vk::shader::ShaderModule;
use crate::vk::{Buffer, Device, Error, Recorder, Result};
use clusters::{ClusterBuffers, ClusterLists};
use constants::*;
use gpu_types::{FrameUniforms, PushConstants};
use instances::{Batch, FrameInstances, Instances};
use light_slots::SlotTiers;
use plan::{FramePlan, SceneBounds, Skips};
use receivers::{Caster, Receiver, TierView};
use specialisation::Specialisation;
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
    /// Some shadow view sees a transparent caster behind another: transparent surfaces then
    /// read the transmittance too (their receiver layers).
    pub receivers: bool,
}

impl Features {
    /// The features a scene's shadow plan needs: shadows where some light has a layer, and
    /// transmittance where some layer sees a transparent caster.
    pub fn of(plan: &shadow::ShadowPlan) -> Self {
        Self {
            shadows: !plan.is_empty(),
            transmittance: !plan.is_empty() && plan.transparent_layers > 0,
            receivers: !plan.is_empty() && plan.receiver_layers > 0,
        }
    }

    /// The fragment shader variants the opaque pass uses: (untextured, textured).
    pub fn opaque_variants(self) -> (&'static str, &'static str) {
        (lit_variant(false, self.shadows, self.transmittance).0, lit_variant(true, self.shadows, self.transmittance).0)
    }
}

impl std::fmt::Display for Features {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (plain, textured) = self.opaque_variants();
        let transparent = if self.receivers { "with" } else { "without" };
        write!(f, "shader variants:     {plain}, {textured} (opaque); transparent {transparent} transmittance")
    }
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

/// The lit fragment shader variant with light slots (`light_slots.rs`), always with shadows.
fn lit_slots_variant(textured: bool, transmittance: bool) -> (&'static str, &'static [u8]) {
    match (textured, transmittance) {
        (false, false) => ("lit_shadow_slots.frag", spirv!("lit_shadow_slots.frag")),
        (true, false) => ("lit_textured_shadow_slots.frag", spirv!("lit_textured_shadow_slots.frag")),
        (false, true) => ("lit_shadow_transmit_slots.frag", spirv!("lit_shadow_transmit_slots.frag")),
        (true, true) => ("lit_textured_shadow_transmit_slots.frag", spirv!("lit_textured_shadow_transmit_slots.frag")),
    }
}

/// The lit fragment shader variant with light slots, as a module.
fn lit_slots_module(device: &Arc<Device>, textured: bool, transmittance: bool) -> Result<ShaderModule> {
    let (name, spirv) = lit_slots_variant(textured, transmittance);
    ShaderModule::new(device, name, spirv)
}

/// The lit fragment shader variant, as a module.
fn lit_module(device: &Arc<Device>, textured: bool, shadows: bool, transmittance: bool) -> Result<ShaderModule> {
    let (name, spirv) = lit_variant(textured, shadows, transmittance);
    ShaderModule::new(device, name, spirv)
}

/// The lit vertex shaders: for fragment shaders that read no texture coordinate and for those
/// that do (a vertex shader writes only what its fragment shader reads).
pub struct LitVertex {
    plain: ShaderModule,
    textured: ShaderModule,
}

impl LitVertex {
    fn load(device: &Arc<Device>) -> Result<Self> {
        Ok(Self {
            plain: ShaderModule::new(device, "lit.vert", spirv!("lit.vert"))?,
            textured: ShaderModule::new(device, "lit_textured.vert", spirv!("lit_textured.vert"))?,
        })
    }

    /// The vertex shader for a textured or plain fragment shader, and the attributes it reads.
    fn for_fragment(&self, textured: bool) -> (&ShaderModule, &'static [vk::VertexInputAttributeDescription]) {
        if textured {
            (&self.textured, &gpu_types::LIT_TEXTURED_ATTRIBUTES)
        } else {
            (&self.plain, &gpu_types::LIT_ATTRIBUTES)
        }
    }
}

/// The cut-out fragment shader variant (always textured: the mask is in the material set).
fn cutout_variant(shadows: bool, transmittance: bool) -> (&'static str, &'static [u8]) {
    match (shadows, transmittance && shadows) {
        (false, _) => ("lit_cutout.frag", spirv!("lit_cutout.frag")),
        (true, false) => ("lit_cutout_shadow.frag", spirv!("lit_cutout_shadow.frag")),
        (true, true) => ("lit_cutout_shadow_transmit.frag", spirv!("lit_cutout_shadow_transmit.frag")),
    }
}

/// Every shader module, loaded while pipelines are built.
pub struct Shaders {
    pub lit_vert: LitVertex,
    pub marker_vert: ShaderModule,
    /// Transparent surfaces: shadows, and transmittance where a view has transparent receivers
    /// (each reads the layer that stops before it, so no object tints itself).
    pub transparent_frag: ShaderModule,
    pub transparent_textured_frag: ShaderModule,
    /// Cut-out materials, opaque and transparent: only where the scene draws one (S21).
    pub lit_cutout_frag: Option<ShaderModule>,
    pub transparent_cutout_frag: Option<ShaderModule>,
    pub marker_frag: ShaderModule,
}

impl Shaders {
    fn load(device: &Arc<Device>, features: Features, cutouts: bool) -> Result<Self> {
        let load = |(name, spirv): (&str, &[u8])| ShaderModule::new(device, name, spirv);
        let cutout = |transmittance| cutouts.then(|| load(cutout_variant(features.shadows, transmittance))).transpose();
        Ok(Self {
            lit_vert: LitVertex::load(device)?,
            marker_vert: ShaderModule::new(device, "marker.vert", spirv!("marker.vert"))?,
            transparent_frag: load(lit_variant(false, features.shadows, features.receivers))?,
            transparent_textured_frag: load(lit_variant(true, features.shadows, features.receivers))?,
            lit_cutout_frag: cutout(features.transmittance)?,
            transparent_cutout_frag: cutout(false)?,
            marker_frag: ShaderModule::new(device, "marker.frag", spirv!("marker.frag"))?,
        })
    }
}

/// Whether `scene` has an object of a transparent material: the transparent pipelines are
/// built only then (the frame plan draws no transparent object otherwise).
fn draws_transparent(scene: &Scene) -> bool {
    scene.objects.iter().any(|o| scene.materials.get(o.material).is_some_and(|m| m.is_transparent()))
}

/// What every pipeline of the main pass shares.
pub struct PipelineContext<'a> {
    pub shaders: &'a Shaders,
    pub layout: vk::PipelineLayout,
    pub render_pass: vk::RenderPass,
    pub samples: vk::SampleCountFlags,
    /// The lit pipelines' specialisation constants (`None`: the shader's defaults, every path).
    pub specialisation: Option<Specialisation>,
}

/// What recording a technique needs.
pub struct DrawContext<'a> {
    pub rec: Recorder<'a>,
    pub layout: vk::PipelineLayout,
    pub scene: &'a Scene,
    pub scene_gpu: &'a SceneGpu,
    /// More than one sample: opaque cut-outs take their coverage from alpha.
    pub multisampled: bool,
}

impl DrawContext<'_> {
    pub fn push(&self, push: &PushConstants) {
        self.rec.push(self.layout, vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT, push);
    }

    /// Draw `batches` with `plain` or, for textured materials, `textured`.
    pub fn draw_batches(&self, batches: &[Batch], plain: &Pipeline, textured: &Pipeline) {
        self.draw_batches_with(batches, &|_, t| if t { textured } else { plain });
    }

    /// Draw `batches`, each with the pipeline `pick(object, textured)` names for its object,
    /// binding the material's set where it has textures and a pipeline only when it changes.
    pub fn draw_batches_with<'p>(&self, batches: &[Batch], pick: &dyn Fn(usize, bool) -> &'p Pipeline) {
        let mut bound = vk::Pipeline::null();
        for b in batches {
            let o = &self.scene.objects[b.object];
            let set = self.scene_gpu.material_sets.get(o.material).copied().flatten();
            let pipeline = pick(b.object, set.is_some());
            if pipeline.raw != bound {
                self.rec.bind_pipeline(pipeline);
                bound = pipeline.raw;
            }
            if let Some(set) = set {
                self.rec.bind_sets(self.layout, SET_MATERIAL, &[set]);
            }
            let mut push = forward::push_constants(self.scene, b.object);
            if self.multisampled && forward::is_cutout(self.scene, b.object) && push.diffuse[3] >= 1.0 {
                push.flags[0] |= MATERIAL_CUTOUT_COVERAGE;
            }
            if self.scene_gpu.closed.get(b.object).copied().unwrap_or(false) && push.diffuse[3] >= 1.0 {
                push.flags[0] |= MATERIAL_CLOSED;
            }
            // The batch's first object: a transparent draw (one object) finds its receiver layer by it.
            push.flags[1] = b.object as u32;
            self.push(&push);
            let mesh = &self.scene_gpu.meshes[o.mesh];
            match b.range {
                Some(range) => mesh.draw_range(&self.rec, range, b.count, b.first),
                None => mesh.draw_instanced(&self.rec, b.count, b.first),
            }
        }
    }
}

/// A frame's receiver tiers: per opaque receiver object (in the plan's order), its index in
/// `draws`, where it has one tier, or one per chunk of a chunked object.
struct FrameTiers {
    objects: Vec<(usize, usize)>,
    draws: Vec<SlotTiers>,
    /// Every view decided by the tests (none past the planning bound, `receivers::TierCache`).
    tested: bool,
}

/// Every opaque draw the receiver tiers could decide (`receivers.rs`), built once per renderer
/// (objects do not move): each opaque object's, or each of a chunked object's chunks (cut-outs
/// keep the full shader: their variant has no lower tiers), and per object its range of them.
struct TierReceivers {
    receivers: Vec<Receiver>,
    ranges: Vec<Option<(usize, usize)>>,
}

impl TierReceivers {
    fn of(scene: &Scene, bounds: &SceneBounds, scene_gpu: &SceneGpu) -> Self {
        let mut receivers = Vec::new();
        let mut ranges = vec![None; scene.objects.len()];
        for (o, range) in ranges.iter_mut().enumerate() {
            let transparent = scene.materials.get(scene.objects[o].material).is_none_or(|m| m.is_transparent());
            if transparent || forward::is_cutout(scene, o) {
                continue;
            }
            let first = receivers.len();
            let planar = scene_gpu.planes[o].is_some();
            let chunks = &scene_gpu.chunk_boxes[o];
            if chunks.is_empty() {
                receivers.push(Receiver { object: o, bounds: bounds.objects[o], corners: bounds.oriented[o], planar });
            }
            let corners = &scene_gpu.chunk_corners[o];
            receivers.extend(chunks.iter().zip(corners).map(|(&bounds, &corners)| Receiver {
                object: o,
                bounds,
                corners,
                planar,
            }));
            *range = Some((first, receivers.len()));
        }
        Self { receivers, ranges }
    }
}

/// Light slots' pipelines built per frame at most (`Forward::prepare`): each takes lavapipe a few
/// hundred milliseconds, so a frame builds a few and the others wait.
const SLOTTED_BUILDS_PER_FRAME: usize = 4;

/// Per frame in flight: the buffers the CPU writes while the other frame is on the GPU.
struct FrameSlot {
    set: vk::DescriptorSet,
    uniforms: Buffer,
    /// The frame's light clusters (`ClusterData`, `ClusterLightData`).
    clusters: ClusterBuffers,
}

/// With maps re-rendered every frame, a frame's min/max chain build may cover up to this many
/// changed shadow texels per pixel of the frame. Measured on lavapipe (docs/PERF.md, "Layers
/// cleared where they were drawn"): at 1.4 changed texels per pixel the build saved 7–11 % of
/// the frame (the peer and default scenes at 1280×720), at 5.6 it cost what it saved (the peer
/// scene at 640×360), at 19–21 it cost 12 % (cube grids at 640×360).
const CHAIN_TEXELS_PER_PIXEL: u64 = 4;

/// Frames running with the chain stale (or current) before the lit pipelines drop (or take back)
/// its reads (`Renderer::chain_code_wanted`).
const CHAIN_STREAK: i32 = 3;

pub struct Renderer {
    shadows: Option<shadow::Shadows>,
    markers: markers::Markers,
    /// Where the scene has a transparent object (S21: its pipelines are built only then).
    transparent: Option<transparent::Transparent>,
    forward: forward::Forward,
    slots: PerFrame<FrameSlot>,
    _frame_pool: DescriptorPool,
    pub scene_gpu: SceneGpu,
    pub pass: MainPass,
    pipeline_layout: PipelineLayout,
    _frame_layout: DescriptorSetLayout,
    _material_layout: DescriptorSetLayout,
    _shadow_layout: DescriptorSetLayout,
    /// Object transforms and each frame slot's instance buffer (per-instance vertex input of the
    /// lit and shadow pipelines).
    instances: Instances,
    pub features: Features,
    /// Some object has a cut-out material: the cut-out variants are built (S21).
    draws_cutouts: bool,
    /// The light kinds and shadow filters the scene uses (`ashlight plan` prints them).
    pub specialisation: Specialisation,
    /// Whether the lit pipelines are specialised with `specialisation` (the default).
    specialised: bool,
    /// Debug output: Some(light) writes (s~, s~_t, inside) of that light instead of colour.
    pub debug_shadow_fractions: Option<u32>,
    /// Debug output: opaque surfaces write 1 and nothing else is drawn, so the resolved image's
    /// red channel summed over pixels is the covered area in pixels (for the overdraw factor).
    pub debug_coverage: bool,
    /// Debug output: opaque surfaces write a heat map of the lights their cluster lists, the
    /// count in alpha; nothing else is drawn.
    pub debug_clusters: bool,
    /// Debug output: opaque surfaces write the cascade they read of the first cascaded
    /// directional light (`DEBUG_CASCADES`); nothing else is drawn.
    pub debug_cascades: bool,
    /// Debug: draw every opaque draw with the full shader, after the receiver tiers decided the
    /// draws (the chunks as they are): the lower tiers must render this image bit for bit.
    pub full_shader_everywhere: bool,
    /// Re-render shadow maps only when they are out of date (true by default; false re-renders
    /// every frame, to measure the shadow passes).
    pub cache_shadows: bool,
    /// The plan's work-skipping decisions (all on by default; off to measure them: `set_skips`).
    skips: Skips,
    /// Per light: its shadow layers hold the current scene (false until first rendered).
    shadow_valid: Vec<bool>,
    /// Whether the cached layers' min/max hierarchy was built with them (see `hierarchy_active`;
    /// when it becomes active the layers are re-rendered, so that their chain is built).
    hierarchy_built: bool,
    /// Whether the lit pipelines hold the filters' reads of the min/max chain (the
    /// `SKIP_SHADOW_HIERARCHY` specialisation bit, with the skip on): dropped while re-rendered
    /// frames keep the chain stale, since lavapipe runs those reads even where the frame flag
    /// says the chain is stale (`chain_code_wanted`).
    chain_code: bool,
    /// Consecutive re-rendered frames (maps not cached, hierarchy on) whose chain was current
    /// (positive) or stale (negative); back to 0 at each switch of `chain_code` and each change
    /// of the skips.
    chain_streak: i32,
    /// Depth layers rendered by the last recorded frame (0 when the cache was used).
    pub shadow_layers_rendered: u32,
    /// CPU time the last recorded frame spent building its plan (culling, sorting), ms.
    pub last_plan_ms: f64,
    /// CPU time the last recorded frame spent building its light clusters, ms.
    pub last_clusters_ms: f64,
    /// What the last recorded frame's clusters were: grid and lights per cluster (`None`
    /// before the first frame), for `profile` and tests.
    pub last_clusters: Option<ClusterSummary>,
    /// Whether a cluster list has overflowed its budget yet (warned once).
    warned_overflow: bool,
    /// Receivers per tier in the last recorded frame, and whether they were tested (`last_tiers`).
    last_tiers: Option<([usize; 3], bool)>,
    /// The receivers the tiers decide, built on first use, and each light view's tiers.
    tier_receivers: Option<TierReceivers>,
    tier_cache: receivers::TierCache,
    /// The last frame's opaque draws whose lights' tiers differ drawn with a light slots'
    /// pipeline (`last_mixed_draws`).
    last_mixed_draws: usize,
    /// Whether a frame was recorded yet (slotted pipelines are not built in the first).
    recorded_a_frame: bool,
    /// World-space object boxes, computed once (the plan culls and sorts by them every frame).
    bounds: SceneBounds,
    /// Where the shadow budget dropped lights' maps: re-decides which lights keep them as the
    /// camera moves (`redecide_shadows`).
    redecider: Option<shadow::budget::Redecider>,
    /// Each time a camera move changed which lights have shadow maps: how long the CPU took to
    /// decide and make the change (ms; with new resources, the wait for the GPU too), for the
    /// viewer's benchmark and tests.
    pub shadow_swap_ms: Vec<f64>,
    /// How many of those swaps needed new shadow resources (the rest were made in place).
    pub shadow_rebuilds: u32,
    device: Arc<Device>,
}

impl Renderer {
    /// Upload `scene` and build every pipeline for `samples` (clamped to what the device supports).
    pub fn new(device: &Arc<Device>, scene: &Scene, samples: u32, consumer: Consumer) -> Result<Self> {
        let samples = device.info.clamp_samples(samples);
        // Every object's world box, computed once (it walks every vertex): the plan culls and
        // sorts by them every frame, and the shadow plan and passes cull casters by them.
        let bounds = SceneBounds::new(scene);
        // The shadow maps within the device's budget (and the scene's): a lower resolution, then
        // the least important lights' shadows dropped, rather than a refusal.
        let shadow_budget = shadow::budget::ShadowBudget::of_device(device).with_scene(&scene.shadows);
        let (shadow_plan, redecider) = shadow::budget::plan_and_redecider(scene, &bounds.objects, shadow_budget);
        if let Some(warning) = shadow_plan.budget.warning(scene, shadow_plan.resolution) {
            log::warn!("{warning}");
        }
        if !shadow_budget.fits(&shadow_plan) {
            return Err(Error::OutOfMemory(format!(
                "shadow maps at resolution {} ({} depth layer(s), {} MiB) exceed the shadow budget ({shadow_budget}) \
                 even with one light's shadow at the lowest resolution; raise the scene's [scene.shadows] \
                 max_memory_mib or max_layers, or {}",
                shadow_plan.resolution,
                shadow_plan.depth_layers(),
                shadow_plan.bytes().div_ceil(1 << 20),
                shadow::SHADOW_ADVICE
            )));
        }
        let features = Features::of(&shadow_plan);
        let specialisation = Specialisation::of(scene, bounds.scene_box(), &shadow_plan.light_info);
        let (frame_layout, material_layout, shadow_layout) = set_layouts(device, &shadow_plan)?;
        // How far the objects' centres spread, measured from the middle of their box (not from the
        // world's origin: a scene's markers keep their size wherever it lies).
        let centres: Vec<glam::Vec3> = (0..scene.objects.len()).map(|i| bounds.centre(scene, i)).collect();
        let middle = centres.iter().fold(bounds::Aabb::EMPTY, |b, &c| b.union(bounds::Aabb::new(c, c))).centre();
        let scene_radius = centres.iter().map(|c| c.distance(middle)).fold(1.0f32, f32::max);
        let instances = Instances::new(device, scene, scene_radius)?;
        let pipeline_layout = lit_pipeline_layout(device, [&frame_layout, &material_layout, &shadow_layout])?;
        let pass = MainPass::new(device, samples, consumer)?;
        let scene_gpu = SceneGpu::new(device, scene, &material_layout, &shadow_plan.light_info)?;
        let budget = shadow::check_shadow_budget(device, &shadow_plan)?;
        let shadows =
            shadow::Shadows::new(device, scene, shadow_plan, bounds.objects.clone(), &shadow_layout, &material_layout)
                .map_err(|e| shadow_alloc_error(&budget, e))?;

        let (frame_pool, slots) = frame_slots(device, scene, &frame_layout, &scene_gpu)?;

        let draws_cutouts = (0..scene.objects.len()).any(|i| forward::is_cutout(scene, i));
        let shaders = Shaders::load(device, features, draws_cutouts)?;
        let ctx = PipelineContext {
            shaders: &shaders,
            layout: pipeline_layout.raw,
            render_pass: pass.raw.raw,
            samples,
            specialisation: Some(specialisation),
        };
        let forward = forward::Forward::new(device, &ctx, features)?;
        let transparent = draws_transparent(scene).then(|| transparent::Transparent::new(device, &ctx)).transpose()?;
        let markers = markers::Markers::new(device, &ctx)?;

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
            instances,
            features,
            draws_cutouts,
            specialisation,
            specialised: true,
            debug_shadow_fractions: None,
            debug_coverage: false,
            debug_clusters: false,
            debug_cascades: false,
            cache_shadows: true,
            full_shader_everywhere: false,
            skips: Skips::ALL,
            shadow_valid: vec![false; scene.lights.len()],
            hierarchy_built: true,
            chain_code: true,
            chain_streak: 0,
            shadow_layers_rendered: 0,
            last_plan_ms: 0.0,
            last_clusters_ms: 0.0,
            last_clusters: None,
            warned_overflow: false,
            last_tiers: None,
            tier_receivers: None,
            tier_cache: receivers::TierCache::default(),
            last_mixed_draws: 0,
            recorded_a_frame: false,
            bounds,
            redecider,
            shadow_swap_ms: Vec::new(),
            shadow_rebuilds: 0,
            device: device.clone(),
        })
    }

    /// Whether opaque shadow layers are rendered in one layered pass (gl_Layer) when all of them
    /// are re-rendered (the default where supported), or always one pass per layer. Returns
    /// whether the device supports the layered pass (Vulkan 1.2 `shaderOutputLayer`).
    pub fn set_layered_shadows(&mut self, on: bool) -> bool {
        match &mut self.shadows {
            Some(s) if s.supports_layered() => {
                s.use_layered = on;
                self.invalidate_shadows();
                true
            }
            _ => false,
        }
    }

    /// Rebuild the lit pipelines specialised for the scene's light kinds and shadow filters (`on`,
    /// the default) or with every path of the shader (its default constants), to check and
    /// measure what specialising changes. Waits for the device to go idle: the old pipelines may
    /// still be in use.
    pub fn set_specialised(&mut self, on: bool) -> Result<()> {
        if on == self.specialised {
            return Ok(());
        }
        self.device.wait_idle()?;
        self.specialised = on;
        self.rebuild_lit_pipelines()
    }

    /// Whether shadow layers get their min/max hierarchy, built over the texels their renders
    /// changed (`shadow/dirty.rs`) within `chain_budget`, and the lit shader reads it in the
    /// frames where it is current (`shadow_chain_current`): with either hierarchy skip on (the
    /// opaque layers' `shadow-hierarchy`, the transparent-depth layers' `transparent-hierarchy`).
    fn hierarchy_active(&self) -> bool {
        self.skips.shadow_hierarchy || self.skips.transparent_hierarchy
    }

    /// The most changed shadow texels a frame's chain build may cover: any number with maps
    /// cached (built once, read by every later frame); with maps re-rendered every frame,
    /// `CHAIN_TEXELS_PER_PIXEL` per pixel of the frame, about where a build costs lavapipe what
    /// its early-outs save (docs/PERF.md). A frame whose renders change more leaves the chain
    /// stale, and its lit shader takes every tap; the first frame within it rebuilds the chain
    /// over everything changed since its last build.
    fn chain_budget(&self, extent: vk::Extent2D) -> Option<u64> {
        let pixels = u64::from(extent.width) * u64::from(extent.height);
        self.hierarchy_active().then_some(if self.cache_shadows { u64::MAX } else { CHAIN_TEXELS_PER_PIXEL * pixels })
    }

    /// Per object, whether it shows only its outside from `camera` at `aspect`, so its back
    /// faces may be culled: a closed, unmirrored mesh (`SceneGpu::closed`), with the eye outside
    /// its box by more than the near plane reaches (the near plane cutting into it would show
    /// its inside). Only `objects` (the opaque draws) are decided; the rest stay false.
    fn shows_outside_only(&self, camera: &Camera, aspect: f32, objects: &[usize]) -> Vec<bool> {
        let mut outside = vec![false; self.bounds.objects.len()];
        if !self.skips.back_faces {
            return outside;
        }
        // The near plane's corners: near · √(1 + tan²(fov/2) · (1 + aspect²)), with a margin.
        let tan = (camera.fov_y_deg.to_radians() * 0.5).tan();
        let reach = glam::Vec3::splat(camera.near * (1.0 + tan * tan * (1.0 + aspect * aspect)).sqrt() * 1.01);
        for &i in objects.iter().filter(|&&i| self.scene_gpu.closed[i]) {
            let b = self.bounds.objects[i];
            let inside = camera.position.cmpge(b.lo - reach).all() && camera.position.cmple(b.hi + reach).all();
            outside[i] = !inside;
        }
        outside
    }

    /// The receiver tiers of `plan`'s opaque draws (`receivers.rs`), with the `receiver-tiers`
    /// skip on and shadows in the scene (a view past the planning bound giving each receiver its
    /// highest tier, `FrameTiers::tested` false); `None` otherwise.
    /// Each light's views raise its slot's tier, `slot_lights` naming each slot's light (empty
    /// without light slots: every view raises slot 0).
    fn receiver_tiers(&mut self, scene: &Scene, plan: &FramePlan, slot_lights: &[u32]) -> Option<FrameTiers> {
        let shadows = self.shadows.as_ref().filter(|_| self.skips.receiver_tiers)?;
        let sp = &shadows.plan;
        let views: Vec<TierView<'_>> = sp
            .layers
            .iter()
            .filter(|layer| plan.shades(layer.view.light))
            .filter_map(|layer| {
                let info = sp.light_info.get(layer.view.light)?;
                Some(TierView {
                    view: &layer.view,
                    size: layer.size,
                    reach_texels: receivers::reach_texels(info, sp.resolution, layer.bias.normal_offset),
                    transparent: layer.transparent.is_some(),
                    slot: slot_lights.iter().position(|&l| l as usize == layer.view.light).unwrap_or(0),
                })
            })
            .collect();
        let casters: Vec<Caster> = (0..scene.objects.len())
            .filter(|&i| scene.objects[i].casts_shadows)
            .map(|i| Caster {
                object: i,
                bounds: self.bounds.objects[i],
                corners: self.bounds.oriented[i],
                points: &self.bounds.points[i],
                transparent: scene.materials.get(scene.objects[i].material).is_some_and(|m| m.is_transparent()),
                plane: self.scene_gpu.planes[i],
            })
            .collect();
        let (bounds, scene_gpu) = (&self.bounds, &self.scene_gpu);
        let all = self.tier_receivers.get_or_insert_with(|| TierReceivers::of(scene, bounds, scene_gpu));
        let (every, tested) = self.tier_cache.tiers(&views, &casters, &all.receivers);
        // Cut-outs keep the full shader (their variant has no lower tiers); the others are
        // receivers, a chunked object's chunks each.
        let mut objects = Vec::new();
        let mut draws = Vec::new();
        for &o in &plan.opaque {
            if let Some((first, end)) = all.ranges[o] {
                objects.push((o, draws.len()));
                draws.extend_from_slice(&every[first..end]);
            }
        }
        Some(FrameTiers { objects, draws, tested })
    }

    /// The opaque pass's draws in order, each with its receiver tier: objects sharing a mesh, a
    /// material and a tier batched (with the `batching` skip), then each chunked object's runs of
    /// chunks of one tier. Without `tiers` every object is one draw of the full shader.
    fn opaque_draws(
        &self,
        scene: &Scene,
        plan: &FramePlan,
        tiers: Option<&FrameTiers>,
        screen: (glam::Mat4, [u32; 2]),
        closed: &dyn Fn(usize) -> bool,
        frame: &mut FrameInstances,
    ) -> Vec<forward::OpaqueDraw> {
        let mut tier_of = vec![SlotTiers::FULL; scene.objects.len()];
        let mut chunked: Vec<(usize, Vec<chunks::Piece<SlotTiers>>)> = Vec::new();
        let slots = self.tier_slots();
        if let Some(t) = tiers {
            for (k, &(o, first)) in t.objects.iter().enumerate() {
                let end = t.objects.get(k + 1).map_or(t.draws.len(), |n| n.1);
                let chunk_tiers = &t.draws[first..end];
                let boxes = &self.scene_gpu.chunk_boxes[o];
                let pieces = (!boxes.is_empty())
                    .then(|| chunks::pieces(&self.scene_gpu.meshes[scene.objects[o].mesh].regions, chunk_tiers))
                    .filter(|pieces| receivers::chunking_pays(screen, boxes, chunk_tiers, pieces, slots));
                if let Some(pieces) = pieces {
                    chunked.push((o, pieces));
                } else {
                    tier_of[o] = SlotTiers::highest(chunk_tiers);
                }
            }
        }
        let whole: Vec<usize> = plan.opaque.iter().copied().filter(|o| !chunked.iter().any(|c| c.0 == *o)).collect();
        let batches = if self.skips.batching {
            let key = |i: usize| (scene.objects[i].mesh, scene.objects[i].material, closed(i), tier_of[i]);
            frame.grouped(&instances::lit(&whole), key)
        } else {
            frame.each(&instances::lit(&whole))
        };
        // A chunked mesh drawn whole is drawn as its outline where it has one (no inner edges).
        let outline = |b: &Batch| self.scene_gpu.meshes[scene.objects[b.object].mesh].outline;
        let mut draws: Vec<forward::OpaqueDraw> =
            batches.into_iter().map(|b| (Batch { range: b.range.or(outline(&b)), ..b }, tier_of[b.object])).collect();
        for (o, pieces) in chunked {
            let Some(&entry) = frame.each(&[(o, 0)]).first() else { continue };
            let mesh = &self.scene_gpu.meshes[scene.objects[o].mesh];
            for p in pieces {
                let outline = p.region.and_then(|r| mesh.region_outlines.get(r).copied().flatten());
                let range = outline.unwrap_or_else(|| {
                    let (first, last) = (mesh.chunks[p.chunks.0].first_index, &mesh.chunks[p.chunks.1 - 1]);
                    (first, last.first_index + last.index_count - first)
                });
                draws.push((Batch { range: Some(range), ..entry }, p.tier));
            }
        }
        draws
    }

    /// Receivers per tier in the last recorded frame (`Tier::ALL`'s order); `None` when the
    /// tiers were not decided (no shadows, the skip off, a debug view) or not tested (too many
    /// tests: `last_tier_counts`).
    pub fn last_tiers(&self) -> Option<[usize; 3]> {
        self.last_tiers.filter(|t| t.1).map(|t| t.0)
    }

    /// Receivers per tier in the last recorded frame, and whether every view was tested (false:
    /// some took its highest tier in a view past the planning bound, `receivers::TierCache`).
    pub fn last_tier_counts(&self) -> Option<([usize; 3], bool)> {
        self.last_tiers
    }

    /// The light slots the receiver tiers are decided for, one tier per light (`light_slots.rs`):
    /// the specialisation's, with the `light-slots` skip on or off (off, every draw takes its top
    /// tier's pipeline, so the two render the same image).
    fn tier_slots(&self) -> u32 {
        if self.specialised { self.specialisation.light_slots } else { 0 }
    }

    /// The last frame's opaque draws whose lights' tiers differ drawn with a light slots'
    /// pipeline specialised for those tiers (`light_slots.rs`; built from the second frame on).
    pub fn last_mixed_draws(&self) -> usize {
        self.last_mixed_draws
    }

    /// The opaque pass's full lit pipelines built so far, by kind (plain, textured, closed
    /// plain, closed textured; `forward.rs`): each only once a draw has needed it.
    pub fn full_pipelines_built(&self) -> [bool; 4] {
        self.forward.full_kinds_built()
    }

    /// Bytes each frame slot's instance buffer holds now (`instances.rs`; it grows on demand).
    pub fn instance_capacity(&self) -> Vec<u64> {
        self.instances.capacity()
    }

    /// The work-skipping decisions in use.
    pub fn skips(&self) -> Skips {
        self.skips
    }

    /// Turn skips on or off (all on by default; off to measure them). The shadow skips are
    /// specialisation constants of the lit shader, so changing one rebuilds its pipelines (after
    /// waiting for the device to go idle); turning the hierarchy on re-renders the shadow layers,
    /// whose hierarchy was not built while it was off.
    pub fn set_skips(&mut self, skips: Skips) -> Result<()> {
        let bits_before = self.pipeline_shadow_bits();
        // What the shadow passes draw changed: cached layers are stale.
        let casters = |s: &Skips| (s.caster_back_faces, s.idle_planes, s.welded_casters);
        let casters_changed = casters(&skips) != casters(&self.skips);
        if skips != self.skips {
            self.chain_streak = 0;
        }
        self.skips = skips;
        let shader_changed = self.pipeline_shadow_bits() != bits_before;
        if casters_changed {
            self.invalidate_shadows();
        }
        if shader_changed {
            self.device.wait_idle()?;
            self.rebuild_lit_pipelines()?;
        }
        Ok(())
    }

    /// The shadow skips the lit pipelines are specialised with: the skips', less the chain's
    /// reads (the opaque layers' and the transparent-depth layers') while `chain_code` is off.
    fn pipeline_shadow_bits(&self) -> u32 {
        let bits = self.skips.shadow_bits();
        if self.chain_code { bits } else { bits & !(SKIP_SHADOW_HIERARCHY | SKIP_TRANSPARENT_HIERARCHY) }
    }

    /// Whether the lit pipelines should hold the chain's reads: unless maps re-render every frame
    /// and the chain has been stale for `CHAIN_STREAK` frames running (over its budget); back once
    /// it has been current as long. On lavapipe the reads cost a re-rendered frame of the peer
    /// scene 9 % at 640×360 where the chain was not built (docs/PERF.md); the hysteresis keeps a
    /// frame rate near the budget from rebuilding the pipelines every frame.
    fn chain_code_wanted(&self) -> bool {
        if !self.chain_may_drop() {
            return true;
        }
        if self.chain_code { self.chain_streak > -CHAIN_STREAK } else { self.chain_streak >= CHAIN_STREAK }
    }

    /// Whether the chain's reads may leave the lit pipelines: maps re-render every frame and the
    /// hierarchy is on (the frames `chain_streak` counts).
    fn chain_may_drop(&self) -> bool {
        !self.cache_shadows && self.hierarchy_active()
    }

    /// Whether the lit pipelines read the min/max chain (see `chain_code_wanted`).
    pub fn lit_reads_chain(&self) -> bool {
        self.chain_code && self.hierarchy_active()
    }

    /// New opaque and transparent pipelines for the current specialisation (the GPU is idle).
    /// Unspecialised pipelines keep every light kind and filter, but the shadow skips still come
    /// from `pipeline_shadow_bits` (the skips, less the chain's reads while `chain_code` is off):
    /// the hierarchy a pipeline reads must be the one the frames build.
    fn rebuild_lit_pipelines(&mut self) -> Result<()> {
        let shaders = Shaders::load(&self.device, self.features, self.draws_cutouts)?;
        let base = if self.specialised { self.specialisation } else { Specialisation::ALL };
        let ctx = PipelineContext {
            shaders: &shaders,
            layout: self.pipeline_layout.raw,
            render_pass: self.pass.raw.raw,
            samples: self.pass.samples,
            specialisation: Some(Specialisation { shadow_skips: self.pipeline_shadow_bits(), ..base }),
        };
        self.forward = forward::Forward::new(&self.device, &ctx, self.features)?;
        self.transparent =
            self.transparent.is_some().then(|| transparent::Transparent::new(&self.device, &ctx)).transpose()?;
        Ok(())
    }

    /// Apply the scene's changed shadow filter or bias (the viewer's F, B and N keys) in place:
    /// the layers' bias, the lights' filter, and the lit pipelines where the filters the scene
    /// uses changed (a specialisation constant); meshes, textures and shadow images stay. Waits
    /// for the GPU to go idle. Returns false, changing nothing, where the new settings need other
    /// shadow layers or shader variants: build a new renderer then.
    pub fn retune_shadows(&mut self, scene: &Scene) -> Result<bool> {
        let new = match &self.redecider {
            // The lights that have maps now keep them, in the layers they have now.
            Some(r) => {
                let fresh = r.plan_in_use(scene, &self.bounds.objects);
                let current = self.shadows.as_ref().map(|s| &s.plan);
                current.and_then(|c| shadow::budget::in_layout_of(c, &fresh)).unwrap_or(fresh)
            }
            None => {
                let budget = shadow::budget::ShadowBudget::of_device(&self.device).with_scene(&scene.shadows);
                shadow::budget::plan_within(scene, &self.bounds.objects, budget)
            }
        };
        if Features::of(&new) != self.features {
            return Ok(false);
        }
        let Some(shadows) = &mut self.shadows else {
            return Ok(true);
        };
        self.device.wait_idle()?;
        if !shadows.retune(scene, &new)? {
            return Ok(false);
        }
        self.write_lights(scene, &new.light_info)?;
        let specialisation = Specialisation::of(scene, self.bounds.scene_box(), &new.light_info);
        if specialisation != self.specialisation {
            self.specialisation = specialisation;
            self.rebuild_lit_pipelines()?;
        }
        self.invalidate_shadows();
        Ok(true)
    }

    /// A new lights buffer with each light's shadow layers `info`, in every frame slot's set (the
    /// GPU is idle).
    fn write_lights(&mut self, scene: &Scene, info: &[gpu_types::LightShadowInfo]) -> Result<()> {
        (self.scene_gpu.lights, self.scene_gpu.light_data) = upload::lights_buffer(&self.device, scene, info)?;
        for slot in self.slots.iter() {
            let lights = self.scene_gpu.lights.raw;
            write_buffer(&self.device, slot.set, BINDING_LIGHTS, vk::DescriptorType::STORAGE_BUFFER, lights);
        }
        Ok(())
    }

    /// Where the shadow budget dropped lights' maps, re-decide for `camera` which lights keep
    /// them (`budget::Redecider`: unmoved cameras and changes within the hysteresis decide
    /// nothing), logged as a warning naming the lights that gained and lost their shadow. Where
    /// each light that gained maps can take the layers of one that lost them
    /// (`budget::swapped_in_place`) and the specialisation stays, the swap is recorded into `rec`:
    /// the changed views and lights are written in the command buffer, every other light keeps
    /// its cached maps, nothing waits. Otherwise the choice gets new shadow resources
    /// (`replace_shadows`).
    fn redecide_shadows(&mut self, rec: Recorder<'_>, scene: &Scene, camera: &Camera, aspect: f32) -> Result<()> {
        let Some(redecider) = &mut self.redecider else {
            return Ok(());
        };
        let start = std::time::Instant::now();
        let Some((fresh, gained, lost)) = redecider.redecide(scene, &self.bounds.objects, camera, aspect) else {
            return Ok(());
        };
        let in_place = self
            .shadows
            .as_ref()
            .and_then(|s| shadow::budget::swapped_in_place(&s.plan, &fresh, &gained, &lost))
            .filter(|(p, _)| Specialisation::of(scene, self.bounds.scene_box(), &p.light_info) == self.specialisation);
        let how = match (in_place, self.shadows.as_mut()) {
            (Some((plan, changed)), Some(shadows)) => {
                let info = plan.light_info.clone();
                shadows.adopt_in_place(rec.raw(), scene, plan, &changed);
                let size = std::mem::size_of::<gpu_types::GpuLight>();
                let lights: Vec<(usize, gpu_types::GpuLight)> = gained
                    .iter()
                    .chain(&lost)
                    .map(|&l| (l, gpu_types::GpuLight::from_light(&scene.lights[l], info[l])))
                    .collect();
                let updates: Vec<(u64, &[u8])> =
                    lights.iter().map(|(l, g)| ((l * size) as u64, bytemuck::bytes_of(g))).collect();
                crate::vk::commands::record_buffer_updates(&self.device, rec.raw(), &self.scene_gpu.lights, &updates);
                for (l, g) in &lights {
                    self.scene_gpu.light_data[*l] = *g;
                }
                gained.iter().for_each(|&l| self.shadow_valid[l] = false);
                "in place"
            }
            _ => {
                self.replace_shadows(scene, fresh)?;
                self.shadow_rebuilds += 1;
                "new shadow resources"
            }
        };
        let ms = start.elapsed().as_secs_f64() * 1e3;
        self.shadow_swap_ms.push(ms);
        let warning = shadow::budget::Redecider::swap_warning(scene, &gained, &lost);
        // A moving camera may re-decide every frame: the first is a warning, the rest information.
        if self.shadow_swap_ms.len() == 1 {
            log::warn!("{warning} ({how}, {ms:.1} ms; later re-decisions are logged at the info level)");
        } else {
            log::info!("{warning} ({how}, {ms:.1} ms)");
        }
        Ok(())
    }

    /// New shadow resources for `plan`, another choice of lights within the same budget and
    /// resolution: the images, views and passes follow the layers, the lights buffer each light's
    /// layers, and the lit pipelines (with their layout) where the shader variants or the
    /// specialisation change. Waits for the GPU to go idle; every layer is re-rendered when next
    /// needed. An error (the memory free now too small for the new maps) leaves the renderer
    /// without shadow resources: like any error from `record`, it ends the renderer's use.
    fn replace_shadows(&mut self, scene: &Scene, plan: shadow::ShadowPlan) -> Result<()> {
        self.device.wait_idle()?;
        let layered = self.shadows.as_ref().map(|s| s.use_layered);
        // The old maps go first: the budget counts the memory they hold.
        self.shadows = None;
        let features = Features::of(&plan);
        let relayout = features != self.features;
        if relayout {
            // The shadow set has a transmittance binding only where there are transmittance layers.
            self._shadow_layout = shadow_set_layout(&self.device, &plan)?;
            let layouts = [&self._frame_layout, &self._material_layout, &self._shadow_layout];
            self.pipeline_layout = lit_pipeline_layout(&self.device, layouts)?;
            self.features = features;
        }
        let bounds = self.bounds.objects.clone();
        let budget = shadow::check_shadow_budget(&self.device, &plan)?;
        let mut shadows =
            shadow::Shadows::new(&self.device, scene, plan, bounds, &self._shadow_layout, &self._material_layout)
                .map_err(|e| shadow_alloc_error(&budget, e))?;
        if let (Some(s), Some(on)) = (shadows.as_mut(), layered) {
            s.use_layered = on && s.supports_layered();
        }
        let info = shadows.as_ref().map(|s| s.plan.light_info.clone()).unwrap_or_default();
        self.shadows = shadows;
        self.write_lights(scene, &info)?;
        let specialisation = Specialisation::of(scene, self.bounds.scene_box(), &info);
        if relayout || specialisation != self.specialisation {
            self.specialisation = specialisation;
            self.rebuild_lit_pipelines()?;
        }
        if relayout {
            let shaders = Shaders::load(&self.device, self.features, self.draws_cutouts)?;
            let ctx = PipelineContext {
                shaders: &shaders,
                layout: self.pipeline_layout.raw,
                render_pass: self.pass.raw.raw,
                samples: self.pass.samples,
                specialisation: Some(self.specialisation),
            };
            self.markers = markers::Markers::new(&self.device, &ctx)?;
        }
        self.invalidate_shadows();
        Ok(())
    }

    /// Mark the shadow maps out of date (their settings changed): the next frame re-renders them.
    /// Objects do not move: their transforms are uploaded once (`instances.rs`), so moving one
    /// needs a new renderer.
    pub fn invalidate_shadows(&mut self) {
        self.shadow_valid.iter_mut().for_each(|v| *v = false);
        self.tier_cache.clear();
    }

    /// Depth layer `layer` of the shadow array as (side, values), for `--debug-shadow`.
    pub fn read_shadow_layer(&self, layer: u32) -> Result<Option<(u32, Vec<f32>)>> {
        match &self.shadows {
            Some(s) if layer < s.plan.depth_layers() => Ok(Some(s.read_layer(layer)?)),
            _ => Ok(None),
        }
    }

    /// Level `level` of the min/max hierarchy of depth layer `layer` (`shadow/hierarchy.rs`), as
    /// (side, (farthest, nearest) per texel); `None` without shadows or past the depth layers.
    pub fn read_shadow_hierarchy(&self, layer: u32, level: u32) -> Result<Option<(u32, Vec<[f32; 2]>)>> {
        match &self.shadows {
            Some(s) if layer < s.plan.depth_layers() => Ok(Some(s.read_hierarchy(layer, level)?)),
            _ => Ok(None),
        }
    }

    /// The shadow depth array for display (its 2D-array view and a non-comparison sampler), for
    /// the viewer's layer view; `None` when the scene renders no shadow layer.
    pub fn shadow_depth_array(&self) -> Option<(vk::ImageView, vk::Sampler)> {
        self.shadows.as_ref().map(|s| s.depth_array())
    }

    /// Whether depth layer `layer` holds its light's current shadow map: false until a frame has
    /// shaded that light (a light outside every view so far has cleared layers), or past the end.
    pub fn shadow_layer_current(&self, layer: u32) -> bool {
        let light = self.shadow_plan().and_then(|p| p.depth_layer_view(layer)).map(|l| l.view.light);
        light.and_then(|l| self.shadow_valid.get(l)).copied().unwrap_or(false)
    }

    /// Whether the shadow layers' min/max chain holds what every layer holds, so the last frame's
    /// lit shader decided by it (false without shadows or with the hierarchy off).
    pub fn shadow_chain_current(&self) -> bool {
        self.hierarchy_active() && self.shadows.as_ref().is_some_and(|s| s.chain_current())
    }

    /// The shadow passes' plan (`None`: the scene renders no shadow layer).
    pub fn shadow_plan(&self) -> Option<&shadow::ShadowPlan> {
        self.shadows.as_ref().map(|s| &s.plan)
    }

    /// Plan the shadow layers this frame needs: those of the lights the plan shades whose
    /// layers are out of date, their casters' entries appended to `frame` (`None`: none).
    /// Shadow maps depend on the lights and casters, and a directional light's also on the
    /// camera (its box is fitted to the view and changes only in whole steps: the refit is
    /// recorded into `rec` here), so a static scene seen from a still camera renders each light's
    /// layers once, when it first comes into view (S21); a moving camera re-renders the
    /// directional layers whose box changed.
    fn plan_shadows(
        &mut self,
        rec: Recorder<'_>,
        scene: &Scene,
        camera: &Camera,
        aspect: f32,
        plan: &FramePlan,
        frame: &mut FrameInstances,
    ) -> Option<shadow::ShadowDraws> {
        let hierarchy = self.hierarchy_active();
        let shadows = self.shadows.as_mut()?;
        shadows.welded_casters = self.skips.welded_casters;
        // The chain turned on, or left stale by re-rendered frames over its budget now that the
        // maps are cached: render the layers once more, so that the chain is built with them.
        if hierarchy && (!self.hierarchy_built || (self.cache_shadows && !shadows.chain_current())) {
            self.shadow_valid.iter_mut().for_each(|v| *v = false);
        }
        self.hierarchy_built = hierarchy;
        for moved in shadows.fit_to_camera(rec.raw(), scene, camera, aspect) {
            self.shadow_valid[shadows.plan.layers[moved].view.light] = false;
        }
        let has_layers = |l: usize| shadows.plan.light_info[l].view_count > 0;
        let stale = |l: usize| !self.shadow_valid[l] || !self.cache_shadows;
        if !plan.lights.iter().any(|&l| has_layers(l) && stale(l)) {
            return None;
        }
        let render: Vec<bool> = (0..scene.lights.len()).map(|l| has_layers(l) && plan.shades(l) && stale(l)).collect();
        let layers: Vec<bool> = shadows.plan.layers.iter().map(|layer| render[layer.view.light]).collect();
        for (valid, rendered) in self.shadow_valid.iter_mut().zip(&render) {
            *valid |= *rendered;
        }
        let closed: &[bool] = if self.skips.caster_back_faces { &self.scene_gpu.closed } else { &[] };
        let planes: &[Option<(glam::Vec3, f32)>] = if self.skips.idle_planes { &self.scene_gpu.planes } else { &[] };
        let choice =
            shadow::CasterChoice { batch: self.skips.batching, closed, planes, layer_clears: self.skips.layer_clears };
        Some(shadows.draws(scene, &layers, choice, frame))
    }

    pub fn samples(&self) -> u32 {
        self.pass.samples.as_raw()
    }

    /// Record the main pass of one frame into `rec`, using the resources of frame slot `slot`
    /// (`Frames::begin` has waited for that slot's previous frame). Timestamps mark each technique.
    /// Where the lit pipelines are to take or drop the min/max chain's reads
    /// (`chain_code_wanted`), first waits for the device to go idle and rebuilds them.
    pub fn record(
        &mut self,
        rec: Recorder<'_>,
        slot: Slot,
        targets: &Targets,
        scene: &Scene,
        camera: &Camera,
        mut timestamps: Option<&mut Timestamps>,
    ) -> Result<FramePlan> {
        let extent = targets.extent;
        let aspect = extent.width as f32 / extent.height.max(1) as f32;
        // Before anything of this frame uses the shadow resources: a new choice replaces them.
        self.redecide_shadows(rec, scene, camera, aspect)?;
        // Before any lit pipeline is bound: the chain's reads in or out (`chain_code_wanted`).
        let wanted = self.chain_code_wanted();
        if wanted != self.chain_code {
            let before = self.pipeline_shadow_bits();
            self.chain_code = wanted;
            self.chain_streak = 0;
            if self.pipeline_shadow_bits() != before {
                self.device.wait_idle()?;
                self.rebuild_lit_pipelines()?;
            }
        }
        let planning = std::time::Instant::now();
        let plan = FramePlan::build(scene, camera, aspect, &self.bounds, self.skips);
        self.last_plan_ms = planning.elapsed().as_secs_f64() * 1e3;
        let clustering = std::time::Instant::now();
        let extent_wh = [extent.width, extent.height];
        let shadowed = self.shadows.as_ref().map(|s| s.plan.lights_with_layers()).unwrap_or_default();
        let lists = ClusterLists::for_plan(scene, camera, extent_wh, &plan, &self.bounds, self.skips, &shadowed);
        self.last_clusters_ms = clustering.elapsed().as_secs_f64() * 1e3;
        if lists.dropped > 0 && !self.warned_overflow {
            self.warned_overflow = true;
            log::warn!(
                "{} light cluster(s) are reached by more than {} lights: {} of their lights add only their ambient \
                 there (the nearest are kept; `ashlight plan` prints the lists)",
                lists.overflowed,
                clusters::MAX_LIGHTS_PER_CLUSTER,
                lists.dropped
            );
        }
        self.last_clusters = Some(ClusterSummary::of(&lists));
        let mut uniforms =
            FrameUniforms::new(camera.view_projection(aspect), camera.position, camera.forward(), scene.shadows.reduce);
        let g = &lists.grid;
        uniforms.cluster_grid = [g.tiles[0], g.tiles[1], g.slices, g.tile_pixels];
        [uniforms.slice_scale, uniforms.slice_bias] = g.slice_scale_bias();
        if plan.per_fragment_range {
            uniforms.skips |= SKIP_LIGHT_RANGE;
        }
        uniforms.samples = self.pass.samples.as_raw();
        uniforms.slot_lights = light_slots::slot_uniform(&lists.slot_lights);
        uniforms.slot_light_data = light_slots::slot_light_data(&uniforms.slot_lights, &self.scene_gpu.light_data);
        if let Some(light) = self.debug_shadow_fractions {
            uniforms.debug_mode = DEBUG_SHADOW_FRACTIONS;
            uniforms.debug_light = light;
        }
        if self.debug_coverage {
            uniforms.debug_mode = DEBUG_COVERAGE;
        }
        if self.debug_clusters {
            uniforms.debug_mode = DEBUG_CLUSTERS;
        }
        if self.debug_cascades {
            uniforms.debug_mode = DEBUG_CASCADES;
        }
        let frame_slot = &mut self.slots[slot];
        frame_slot.clusters.write(&self.device, frame_slot.set, &lists)?;
        let frame_set = frame_slot.set;

        // Every draw's instance entries, written before any command binds them.
        let mut frame = FrameInstances::default();
        let shadow_draws = self.plan_shadows(rec, scene, camera, aspect, &plan, &mut frame);
        let debug_opaque_only = self.debug_coverage || self.debug_clusters || self.debug_cascades;
        let outside_only = self.shows_outside_only(camera, aspect, &plan.opaque);
        let closed = |i: usize| outside_only[i];
        let tiers = if debug_opaque_only || self.debug_shadow_fractions.is_some() {
            None
        } else {
            let slot_lights = if self.tier_slots() > 0 { &lists.slot_lights[..] } else { &[] };
            self.receiver_tiers(scene, &plan, slot_lights)
        };
        self.last_tiers = tiers.as_ref().map(|t| (receivers::counts(&t.draws), t.tested));
        let screen = (camera.view_projection(aspect), extent_wh);
        let mut opaque = self.opaque_draws(scene, &plan, tiers.as_ref(), screen, &closed, &mut frame);
        if self.full_shader_everywhere {
            opaque.iter_mut().for_each(|d| d.1 = SlotTiers::FULL);
        }
        // No slotted pipeline is built in a renderer's first frame (a one-frame render would pay
        // their compiles for nothing), and a few per frame after it.
        let budget = if self.recorded_a_frame { SLOTTED_BUILDS_PER_FRAME } else { 0 };
        self.recorded_a_frame = true;
        self.last_mixed_draws = self.forward.prepare(scene, &self.scene_gpu, &opaque, &closed, budget)?;
        let (transparent, markers) = if debug_opaque_only {
            (Vec::new(), Vec::new())
        } else {
            let marked: Vec<usize> = plan.markers.iter().map(|&l| instances::marker_object(scene, l)).collect();
            let markers: Vec<(usize, Batch)> =
                plan.markers.iter().copied().zip(frame.each(&instances::lit(&marked))).collect();
            (frame.each(&instances::lit(&plan.transparent)), markers)
        };
        let instance_buffer = self.instances.write(&self.device, slot, &frame)?;
        self.shadow_layers_rendered = match (&self.shadows, &shadow_draws) {
            (Some(shadows), Some(draws)) => {
                let budget = self.chain_budget(extent);
                shadows.record(rec, scene, &self.scene_gpu, draws, instance_buffer, budget, timestamps.as_deref_mut())
            }
            _ => 0,
        };
        // The lit shader decides by the chain only where it holds every layer's contents.
        let current = self.shadow_chain_current();
        if current {
            uniforms.skips |= SKIP_HIERARCHY_BUILT;
        }
        if self.shadows.is_some() && self.chain_may_drop() {
            self.chain_streak = match (current, self.chain_streak) {
                (true, n) => n.max(0).saturating_add(1),
                (false, n) => n.min(0).saturating_sub(1),
            };
        }
        self.slots[slot].uniforms.write(0, bytemuck::bytes_of(&uniforms))?;
        let cmd = rec.raw();
        let bg = if debug_opaque_only { glam::Vec3::ZERO } else { scene.background };
        let clear = [
            vk::ClearValue { color: vk::ClearColorValue { float32: [bg.x, bg.y, bg.z, 1.0] } },
            // Reversed Z: the far plane is depth 0.
            vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } },
        ];
        let main_pass = rec.label("main pass");
        rec.begin_render_pass(&self.pass.raw, &targets.framebuffer, &clear);
        rec.set_viewport(extent);
        rec.bind_sets(self.pipeline_layout.raw, SET_FRAME, &[frame_set]);
        if let Some(shadows) = &self.shadows {
            rec.bind_sets(self.pipeline_layout.raw, SET_SHADOW, &[shadows.main_set]);
        }
        rec.bind_instance_buffer(instance_buffer);
        let multisampled = self.pass.samples != vk::SampleCountFlags::TYPE_1;
        let ctx =
            DrawContext { rec, layout: self.pipeline_layout.raw, scene, scene_gpu: &self.scene_gpu, multisampled };
        let mut pass = |name: &'static str, draw: &dyn Fn()| {
            let _label = rec.label(name);
            if let Some(ts) = timestamps.as_deref_mut() {
                ts.begin_stats(cmd, name);
            }
            draw();
            if let Some(ts) = timestamps.as_deref_mut() {
                ts.end_stats(cmd);
                ts.mark(cmd, name);
            }
        };
        // Mesa 22.3's lavapipe crashes when a pipeline-statistics query begins in a command buffer
        // that has bound no graphics pipeline yet (a frame whose shadow maps are cached), so one
        // is bound before the first query; the opaque pass binds its own again.
        rec.bind_pipeline(self.forward.plain());
        pass("opaque", &|| self.forward.record(&ctx, &opaque, &closed));
        pass("markers", &|| self.markers.record(&ctx, scene, &markers));
        pass("transparent", &|| {
            if let Some(t) = &self.transparent {
                t.record(&ctx, &transparent);
            }
        });
        rec.end_render_pass();
        drop(main_pass);
        if let Some(ts) = timestamps {
            ts.mark(cmd, "resolve");
        }
        Ok(plan)
    }
}

/// The lit pipelines' descriptor set layouts: per frame (uniforms, lights, light clusters), per
/// material (two textures and a cut-out mask) and the shadow set. Every binding of a bound set is written: the
/// transmittance binding exists only when the scene has transmittance layers (lavapipe also
/// reads all bindings of a bound set).
fn set_layouts(
    device: &Arc<Device>,
    shadow_plan: &shadow::ShadowPlan,
) -> Result<(DescriptorSetLayout, DescriptorSetLayout, DescriptorSetLayout)> {
    let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
    let fragment = vk::ShaderStageFlags::FRAGMENT;
    let frame = DescriptorSetLayout::new(
        device,
        &[
            binding(BINDING_FRAME_UBO, vk::DescriptorType::UNIFORM_BUFFER, stages),
            binding(BINDING_LIGHTS, vk::DescriptorType::STORAGE_BUFFER, fragment),
            binding(BINDING_CLUSTERS, vk::DescriptorType::STORAGE_BUFFER, fragment),
            binding(BINDING_CLUSTER_LIGHTS, vk::DescriptorType::STORAGE_BUFFER, fragment),
        ],
    )?;
    let material = DescriptorSetLayout::new(
        device,
        &[
            binding(BINDING_DIFFUSE_TEXTURE, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment),
            binding(BINDING_SPECULAR_TEXTURE, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment),
            binding(BINDING_CUTOUT_MASK, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment),
        ],
    )?;
    Ok((frame, material, shadow_set_layout(device, shadow_plan)?))
}

/// A failed shadow allocation under the limits (too much for the memory free now), said with
/// what asked for it (`budget`: `check_shadow_budget`'s description of the shadow maps).
fn shadow_alloc_error(budget: &str, e: Error) -> Error {
    match e {
        Error::Alloc { name, source } => {
            Error::OutOfMemory(format!("{budget}: allocating `{name}` failed ({source}); {}", shadow::SHADOW_ADVICE))
        }
        e => e,
    }
}

/// The lit pipelines' layout over the frame, material and shadow sets, with the push constants.
fn lit_pipeline_layout(device: &Arc<Device>, sets: [&DescriptorSetLayout; 3]) -> Result<PipelineLayout> {
    let push_range = [vk::PushConstantRange {
        stage_flags: vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
        offset: 0,
        size: std::mem::size_of::<PushConstants>() as u32,
    }];
    PipelineLayout::new(device, &sets.map(|s| s.raw), &push_range)
}

/// The shadow set's layout for `shadow_plan`: views, the comparison and depth views of the
/// array, the hierarchy, and the transmittance array where the plan has transmittance layers.
fn shadow_set_layout(device: &Arc<Device>, shadow_plan: &shadow::ShadowPlan) -> Result<DescriptorSetLayout> {
    let fragment = vk::ShaderStageFlags::FRAGMENT;
    let mut shadow_bindings = vec![
        binding(BINDING_SHADOW_VIEWS, vk::DescriptorType::UNIFORM_BUFFER, fragment),
        binding(BINDING_SHADOW_MAP, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment),
        binding(BINDING_SHADOW_DEPTH, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment),
        binding(BINDING_SHADOW_HIERARCHY, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment),
    ];
    if shadow_plan.transparent_layers > 0 {
        shadow_bindings.push(binding(BINDING_TRANSMITTANCE, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment));
    }
    DescriptorSetLayout::new(device, &shadow_bindings)
}

/// One descriptor set, uniform buffer and pair of cluster buffers per frame in flight.
fn frame_slots(
    device: &Arc<Device>,
    scene: &Scene,
    frame_layout: &DescriptorSetLayout,
    scene_gpu: &SceneGpu,
) -> Result<(DescriptorPool, PerFrame<FrameSlot>)> {
    let n = FRAMES_IN_FLIGHT as u32;
    let frame_pool = DescriptorPool::new(
        device,
        n,
        &[
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: n },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_BUFFER, descriptor_count: 3 * n },
        ],
    )?;
    let sets = frame_pool.allocate(&[frame_layout.raw; FRAMES_IN_FLIGHT])?;
    let slots = PerFrame::new(|slot| {
        let (i, set) = (slot.index(), sets[slot.index()]);
        let uniforms = Buffer::new(
            device,
            &format!("frame uniforms {i}"),
            std::mem::size_of::<FrameUniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        write_buffer(device, set, BINDING_FRAME_UBO, vk::DescriptorType::UNIFORM_BUFFER, uniforms.raw);
        write_buffer(device, set, BINDING_LIGHTS, vk::DescriptorType::STORAGE_BUFFER, scene_gpu.lights.raw);
        let clusters = ClusterBuffers::new(device, set, i, scene.lights.len())?;
        Ok::<_, crate::vk::Error>(FrameSlot { set, uniforms, clusters })
    })?;
    Ok((frame_pool, slots))
}

/// A frame's light clusters in brief: the grid and the lights per cluster.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClusterSummary {
    pub clusters: usize,
    pub min: u32,
    pub mean: f64,
    pub max: u32,
    /// Lights dropped from lists over their budget.
    pub dropped: usize,
}

impl ClusterSummary {
    fn of(lists: &ClusterLists) -> Self {
        let (min, mean, max) = lists.per_cluster();
        Self { clusters: lists.clusters.len(), min, mean, max, dropped: lists.dropped }
    }
}
