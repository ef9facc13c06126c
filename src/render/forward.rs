//! Forward shading of opaque objects (S1-S3, S16 "lit textured objects" and "lit uniform-colour
//! objects"): one pipeline per material kind (plain, textured, cut-out), every light of the
//! fragment's cluster evaluated per fragment.

use std::sync::Arc;

use ash::vk;

use super::DrawContext;
use super::constants::*;
use super::gpu_types::{PushConstants, VERTEX_BINDINGS};
use super::instances::Batch;
use super::light_slots::SlotTiers;
use super::receivers::Tier;
use super::specialisation::Specialisation;
use super::upload::SceneGpu;
use crate::scene::{ColourSource, Scene, ShadingModel};
use crate::vk::pipeline::{Blend, GraphicsDesc, Pipeline};
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, Result};

/// A lit pipeline with a given fragment shader variant (`textured`: one that reads the texture
/// coordinate, which picks the vertex shader), specialised for the light kinds and
/// shadow filters the scene uses when `ctx.specialisation` says so. (Opaque cut-outs in a
/// multisampled pass need no alpha to coverage: `lit_cutout*` writes each sample's coverage
/// from the mask at that sample, `cutout_sample_mask` in cutout.glsl.)
pub fn lit_pipeline_with(
    device: &Arc<Device>,
    ctx: &super::PipelineContext<'_>,
    fragment: &ShaderModule,
    textured: bool,
    cull: vk::CullModeFlags,
    blend: Blend,
) -> Result<Pipeline> {
    let target = Target::of(ctx);
    lit_pipeline_for(device, ctx.shaders.lit_vert.for_fragment(textured), &target, fragment, cull, blend)
}

/// What a lit pipeline is built for: the layout, render pass, samples and specialisation.
#[derive(Clone, Copy)]
struct Target {
    layout: vk::PipelineLayout,
    render_pass: vk::RenderPass,
    samples: vk::SampleCountFlags,
    specialisation: Option<Specialisation>,
}

impl Target {
    fn of(ctx: &super::PipelineContext<'_>) -> Self {
        Self {
            layout: ctx.layout,
            render_pass: ctx.render_pass,
            samples: ctx.samples,
            specialisation: ctx.specialisation,
        }
    }
}

fn lit_pipeline_for(
    device: &Arc<Device>,
    (vertex, attributes): (&ShaderModule, &[vk::VertexInputAttributeDescription]),
    ctx: &Target,
    fragment: &ShaderModule,
    cull: vk::CullModeFlags,
    blend: Blend,
) -> Result<Pipeline> {
    let data = ctx.specialisation.map(|s| s.data());
    let info = data.as_ref().map(Specialisation::info);
    Pipeline::graphics(
        device,
        &GraphicsDesc {
            fragment: Some(fragment),
            specialization: info.as_ref(),
            vertex_bindings: &VERTEX_BINDINGS,
            vertex_attributes: attributes,
            cull,
            depth_test: true,
            // Transparent surfaces are tested against opaque depth but do not occlude each other.
            depth_write: !matches!(blend, Blend::Alpha),
            // Reversed Z: nearer is larger.
            depth_compare: vk::CompareOp::GREATER_OR_EQUAL,
            blend,
            samples: ctx.samples,
            ..GraphicsDesc::new(vertex, ctx.layout, ctx.render_pass)
        },
    )
}

/// Whether object `object` is drawn with a cut-out mask.
pub fn is_cutout(scene: &Scene, object: usize) -> bool {
    scene.objects.get(object).and_then(|o| scene.materials.get(o.material)).is_some_and(|m| m.is_cutout())
}

/// The push constants of one object's draw.
pub fn push_constants(scene: &Scene, object: usize) -> PushConstants {
    let o = &scene.objects[object];
    let m = &scene.materials[o.material];
    let mut flags = 0;
    let diffuse = match m.diffuse {
        ColourSource::Constant(c) => c,
        ColourSource::Texture(_) => {
            flags |= MATERIAL_DIFFUSE_TEXTURE;
            glam::Vec3::ONE
        }
    };
    let specular = match m.specular {
        ColourSource::Constant(c) => c,
        ColourSource::Texture(_) => {
            flags |= MATERIAL_SPECULAR_TEXTURE;
            glam::Vec3::ONE
        }
    };
    if scene.model_of(m) == ShadingModel::BlinnPhong {
        flags |= MATERIAL_BLINN_PHONG;
    }
    PushConstants {
        diffuse: [diffuse.x, diffuse.y, diffuse.z, m.alpha],
        specular: [specular.x, specular.y, specular.z, m.shininess],
        flags: [flags, 0, 0, 0],
    }
}

/// An opaque draw and the least shadow code it needs for each light slot (`receivers.rs`,
/// `light_slots.rs`).
pub type OpaqueDraw = (Batch, SlotTiers);

/// Which pipeline a draw of receiver tiers `tiers` takes, for pipelines of `slots` light slots:
/// without slots, the one of its tier (`Uniform`; the full pipelines for the top tier); with
/// them, no shadowed light's code at all where every light's tier is unshadowed (`Uniform`), else
/// the slots' variant of the highest tier with each slot's tier as a constant (`Slotted`, the
/// packed `SLOT_TIERS`), also where the tiers are all the same: the slots read their lights from
/// the frame's uniform block (`FrameData.slot_light_data`), which lavapipe reads with one load
/// where the cluster loop's storage-buffer read costs a loop over the lanes (docs/PERF.md,
/// "Light slots for every shadowed draw").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum PipelineKey {
    Uniform(Tier),
    Slotted(Tier, u32),
}

impl PipelineKey {
    fn of(tiers: SlotTiers, slots: u32) -> Self {
        let top = tiers.top();
        if slots == 0 || top == Tier::Unshadowed { Self::Uniform(top) } else { Self::Slotted(top, tiers.packed(slots)) }
    }
}

/// The lower receiver tiers' pipelines (`Tier::Unshadowed`, and `Tier::Opaque` where the scene
/// has transmittance: otherwise the full pipelines are that tier), and the light slots' ones
/// (`PipelineKey::Slotted`), each built the first time a draw needs it (a slotted one within the
/// frame's budget: `prepare`): most scenes use a few, and each costs a shader compile on lavapipe.
struct LowerTiers {
    device: Arc<Device>,
    vertex: super::LitVertex,
    /// [tier][textured]: the unshadowed variant, and the shadow variant without transmittance
    /// (where the scene has transmittance; else the full pipelines are that tier).
    fragments: [[Option<ShaderModule>; 2]; 2],
    /// [transmittance][textured]: the light slots' variants, for shadowed draws whose top tier is
    /// opaque shadows (or a scene without transmittance) and every shadow feature.
    slots_fragments: [[ShaderModule; 2]; 2],
    target: Target,
    /// [tier][kind]: kind = textured + 2 · closed.
    pipelines: [[Option<Pipeline>; 4]; 2],
    /// The slotted pipelines, by key and kind.
    slotted: std::collections::HashMap<(PipelineKey, usize), Pipeline>,
}

impl LowerTiers {
    fn new(device: &Arc<Device>, ctx: &super::PipelineContext<'_>, transmittance: bool) -> Result<Self> {
        let module = |textured, shadows| super::lit_module(device, textured, shadows, false).map(Some);
        let opaque = |textured| if transmittance { module(textured, true) } else { Ok(None) };
        let slots = |textured, transmit| super::lit_slots_module(device, textured, transmit && transmittance);
        Ok(Self {
            device: device.clone(),
            vertex: super::LitVertex::load(device)?,
            fragments: [[module(false, false)?, module(true, false)?], [opaque(false)?, opaque(true)?]],
            slots_fragments: [[slots(false, false)?, slots(true, false)?], [slots(false, true)?, slots(true, true)?]],
            target: Target::of(ctx),
            pipelines: Default::default(),
            slotted: Default::default(),
        })
    }

    fn ensure(&mut self, key: PipelineKey, kind: usize) -> Result<()> {
        let cull = if kind >= 2 { vk::CullModeFlags::BACK } else { vk::CullModeFlags::NONE };
        match key {
            PipelineKey::Uniform(Tier::Transmitted) => {}
            PipelineKey::Uniform(tier) => {
                let tier = tier as usize;
                if self.pipelines[tier][kind].is_none()
                    && let Some(fragment) = &self.fragments[tier][kind & 1]
                {
                    let vertex = self.vertex.for_fragment(kind & 1 == 1);
                    let p = lit_pipeline_for(&self.device, vertex, &self.target, fragment, cull, Blend::Opaque)?;
                    self.pipelines[tier][kind] = Some(p);
                }
            }
            PipelineKey::Slotted(top, packed) => {
                let Some(spec) = self.target.specialisation else { return Ok(()) };
                // The variant of the top tier (without transmittance in the scene, both are the
                // variant without it).
                if !self.slotted.contains_key(&(key, kind)) {
                    let fragment = &self.slots_fragments[usize::from(top == Tier::Transmitted)][kind & 1];
                    let target =
                        Target { specialisation: Some(Specialisation { slot_tiers: packed, ..spec }), ..self.target };
                    let vertex = self.vertex.for_fragment(kind & 1 == 1);
                    let p = lit_pipeline_for(&self.device, vertex, &target, fragment, cull, Blend::Opaque)?;
                    self.slotted.insert((key, kind), p);
                }
            }
        }
        Ok(())
    }

    /// The pipeline built for `key` and `kind`, if any (else the full one draws). A slotted key
    /// not built yet takes its top tier's pipeline: the same image (the tiers are exact).
    fn get(&self, key: PipelineKey, kind: usize) -> Option<&Pipeline> {
        match key {
            PipelineKey::Uniform(Tier::Transmitted) => None,
            PipelineKey::Uniform(tier) => self.pipelines[tier as usize][kind].as_ref(),
            PipelineKey::Slotted(top, _) => {
                self.slotted.get(&(key, kind)).or_else(|| self.get(PipelineKey::Uniform(top), kind))
            }
        }
    }
}

/// The pipelines with every shadow feature the scene has, one per kind (`kind_of`), each built
/// the first time a draw needs it (`Forward::prepare`), but the plain one, built at creation: a
/// frame binds it before its first query (`Forward::plain`). A scene without a textured
/// material, say, never builds a textured one.
struct Full {
    device: Arc<Device>,
    vertex: super::LitVertex,
    /// [textured]
    fragments: [ShaderModule; 2],
    target: Target,
    plain: Pipeline,
    /// [kind − 1]: textured, closed plain, closed textured.
    others: [Option<Pipeline>; 3],
}

impl Full {
    fn new(device: &Arc<Device>, ctx: &super::PipelineContext<'_>, features: super::Features) -> Result<Self> {
        let module = |textured| super::lit_module(device, textured, features.shadows, features.transmittance);
        let (vertex, fragments, target) =
            (super::LitVertex::load(device)?, [module(false)?, module(true)?], Target::of(ctx));
        let none = vk::CullModeFlags::NONE;
        let plain = lit_pipeline_for(device, vertex.for_fragment(false), &target, &fragments[0], none, Blend::Opaque)?;
        Ok(Self { device: device.clone(), vertex, fragments, target, plain, others: Default::default() })
    }

    fn ensure(&mut self, kind: usize) -> Result<()> {
        let Some(slot) = kind.checked_sub(1).and_then(|i| self.others.get_mut(i)) else { return Ok(()) };
        if slot.is_none() {
            // Not culled: planes and open meshes are two-sided; the fragment shader flips
            // back-face normals towards the viewer. Closed meshes seen from outside cull their
            // back faces, which are hidden behind their front faces anyway.
            let cull = if kind >= 2 { vk::CullModeFlags::BACK } else { vk::CullModeFlags::NONE };
            let textured = kind & 1 == 1;
            let fragment = &self.fragments[usize::from(textured)];
            let vertex = self.vertex.for_fragment(textured);
            *slot = Some(lit_pipeline_for(&self.device, vertex, &self.target, fragment, cull, Blend::Opaque)?);
        }
        Ok(())
    }

    /// The pipeline of `kind`, the plain one if `prepare` has not built it (never, as `prepare`
    /// runs over the draws `record` draws).
    fn get(&self, kind: usize) -> &Pipeline {
        kind.checked_sub(1).and_then(|i| self.others.get(i)).and_then(Option::as_ref).unwrap_or(&self.plain)
    }
}

pub struct Forward {
    full: Full,
    /// Where the scene draws an opaque cut-out material (S21: no variant otherwise).
    cutout: Option<Pipeline>,
    /// Where the scene has shadows: the pipelines of the lower receiver tiers.
    lower: Option<LowerTiers>,
    /// The light slots of the lit pipelines (`Specialisation::light_slots`, 0 where the
    /// `light-slots` skip is off).
    slots: u32,
}

impl Forward {
    /// `features`: with shadow layers, the scene's draws may take the lower tiers.
    pub fn new(device: &Arc<Device>, ctx: &super::PipelineContext<'_>, features: super::Features) -> Result<Self> {
        Ok(Self {
            lower: features.shadows.then(|| LowerTiers::new(device, ctx, features.transmittance)).transpose()?,
            slots: ctx.specialisation.filter(|s| s.shadow_skips & SKIP_LIGHT_SLOTS != 0).map_or(0, |s| s.light_slots),
            full: Full::new(device, ctx, features)?,
            // Never culled: the mask opens the surface, and its back faces show through.
            cutout: ctx
                .shaders
                .lit_cutout_frag
                .as_ref()
                .map(|f| lit_pipeline_with(device, ctx, f, true, vk::CullModeFlags::NONE, Blend::Opaque))
                .transpose()?,
        })
    }

    /// Build the pipelines `draws` need that are not built yet (before recording them): every
    /// tier's, the full ones of the kinds drawn with them, and at most `slotted_budget` of the
    /// light slots' pipelines (each a compile of several copies of the shadow code, worth it only
    /// over many frames: until it is built, such a draw takes its top tier's pipeline). Returns
    /// how many draws whose lights' tiers differ take a slotted pipeline.
    pub fn prepare(
        &mut self,
        scene: &Scene,
        scene_gpu: &SceneGpu,
        draws: &[OpaqueDraw],
        closed: &dyn Fn(usize) -> bool,
        mut slotted_budget: usize,
    ) -> Result<usize> {
        let slots = self.slots;
        let mut slotted = 0;
        for (b, tiers) in draws {
            let kind = kind(scene, scene_gpu, b.object, closed);
            if is_cutout(scene, b.object) {
                if self.cutout.is_none() {
                    self.full.ensure(kind_of(true, false))?;
                }
                continue;
            }
            let key = PipelineKey::of(*tiers, slots);
            let Some(lower) = self.lower.as_mut() else {
                self.full.ensure(kind)?;
                continue;
            };
            match key {
                PipelineKey::Slotted(..) if !lower.slotted.contains_key(&(key, kind)) => {
                    if slotted_budget > 0 {
                        slotted_budget -= 1;
                        lower.ensure(key, kind)?;
                    }
                }
                _ => lower.ensure(key, kind)?,
            }
            // Counted where the lights' tiers differ: the draws only slots can give each its own.
            let mixed = tiers.0.iter().take(slots as usize).any(|&t| t != tiers.top());
            slotted += usize::from(mixed && lower.slotted.contains_key(&(key, kind)));
            if lower.get(key, kind).is_none() {
                self.full.ensure(kind)?;
            }
        }
        Ok(slotted)
    }

    /// Draw `draws` (opaque, already in order) with the pipeline their material and tier need,
    /// culling back faces where `closed` says the batch's objects are closed and seen from outside
    /// (a cut-out object never is). A cut-out, and a tier without a pipeline of its own (opaque
    /// shadows in a scene without transmittance), takes the full one.
    pub fn record(&self, ctx: &DrawContext<'_>, draws: &[OpaqueDraw], closed: &dyn Fn(usize) -> bool) {
        let mut start = 0;
        while start < draws.len() {
            let tiers = draws[start].1;
            let end = start + draws[start..].iter().take_while(|d| d.1 == tiers).count();
            let batches: Vec<Batch> = draws[start..end].iter().map(|d| d.0).collect();
            let key = PipelineKey::of(tiers, self.slots);
            ctx.draw_batches_with(&batches, &|object, textured| {
                let k = kind_of(textured, closed(object));
                match self.lower.as_ref().and_then(|l| l.get(key, k)) {
                    Some(p) if !is_cutout(ctx.scene, object) => p,
                    _ => self.full(ctx.scene, object, k),
                }
            });
            start = end;
        }
    }

    /// The pipeline with every shadow feature the scene has, for an object of `kind`.
    fn full(&self, scene: &Scene, object: usize, kind: usize) -> &Pipeline {
        if is_cutout(scene, object) {
            return self.cutout.as_ref().unwrap_or_else(|| self.full.get(kind_of(true, false)));
        }
        self.full.get(kind)
    }

    /// Which full pipelines are built, by kind (plain, textured, closed plain, closed textured):
    /// the plain one always, the others once a draw of their kind has needed one.
    pub fn full_kinds_built(&self) -> [bool; 4] {
        let [t, cp, ct] = self.full.others.each_ref().map(Option::is_some);
        [true, t, cp, ct]
    }

    /// The plain full pipeline, always built: Mesa 22.3's lavapipe crashes when a
    /// pipeline-statistics query begins in a command buffer that has bound no graphics pipeline.
    pub fn plain(&self) -> &Pipeline {
        &self.full.plain
    }
}

/// An object's pipeline kind: textured + 2 · closed (as `draw_batches_with` decides textured:
/// a material set, which cut-outs also have).
fn kind(scene: &Scene, scene_gpu: &SceneGpu, object: usize, closed: &dyn Fn(usize) -> bool) -> usize {
    let textured =
        scene.objects.get(object).and_then(|o| scene_gpu.material_sets.get(o.material)).is_some_and(|s| s.is_some());
    kind_of(textured, closed(object))
}

/// The index of a pipeline kind in `LowerTiers::pipelines` and `Forward::full`.
fn kind_of(textured: bool, closed: bool) -> usize {
    usize::from(textured) + 2 * usize::from(closed)
}
