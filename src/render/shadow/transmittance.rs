//! Coloured shadows (S9): for every light view that sees a transparent caster, one layer of the
//! transmittance array holding the light's affine change (A, B) through every transparent caster
//! in the view, composed in order from the light (`transmit.frag`'s blend). The lit shader reads
//! it where the transparent-depth layer (rendered with the opaque depth pipeline into the depth
//! array) says the fragment lies behind a transparent surface. Everything here exists only when
//! the scene has a transparent caster: `Shadows::transmittance` is then `Some`. After those
//! layers come the transparent receivers' (`ShadowLayer::receivers`): the same composition
//! stopped before the receiver, so a transparent surface is tinted by what lies between it and
//! the light and not by itself.

use std::sync::Arc;

use ash::vk;

use super::TRANSMITTANCE_FORMAT;
use super::cutout::{CasterPipelines, CutoutShaders};
use super::dirty::{DirtyRects, TexelRect};
use super::targets::{LayeredTarget, layer_pass};
use super::{ShadowPlan, Shadows};
use crate::render::gpu_types::{CUTOUT_ATTRIBUTES, SHADOW_ATTRIBUTES, VERTEX_BINDINGS};
use crate::render::instances::Batch;
use crate::render::upload::SceneGpu;
use crate::scene::Scene;
use crate::vk::pipeline::{Blend, GraphicsDesc, Pipeline};
use crate::vk::render_pass::RenderPass;
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, Recorder, Result, SamplerDesc};

/// How the lit shader samples the transmittance array: bilinear, and outside the map (B, A) =
/// (0, 1), light passing unchanged.
pub(super) const TRANSMITTANCE_SAMPLER: SamplerDesc =
    SamplerDesc { border: vk::BorderColor::FLOAT_OPAQUE_BLACK, compare: None, ..super::COMPARE_SAMPLER };

/// The transmittance pass, its array and its two pipelines (the faces towards the light, then
/// those away from it).
pub(super) struct Transmittance {
    front: CasterPipelines,
    back: CasterPipelines,
    pub(super) target: LayeredTarget,
    pass: RenderPass,
    /// Per transmittance layer, the texels its last render drew: what its next render clears.
    dirty: DirtyRects,
}

impl Transmittance {
    /// `None` when no light view sees a transparent caster. `vert` is the per-layer shadow vertex
    /// shader, with the cut-out shaders where the scene has cut-out casters; `layout` the shadow
    /// passes' pipeline layout.
    pub(super) fn new(
        device: &Arc<Device>,
        plan: &ShadowPlan,
        (vert, cutout): (&ShaderModule, Option<&CutoutShaders>),
        layout: vk::PipelineLayout,
    ) -> Result<Option<Self>> {
        if plan.transparent_layers == 0 {
            return Ok(None);
        }
        let pass = layer_pass(device, TRANSMITTANCE_FORMAT, false)?;
        let target = LayeredTarget::new(
            device,
            "transmittance array",
            TRANSMITTANCE_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT,
            plan.resolution,
            plan.transmittance_layers(),
            &pass,
        )?;
        target.initialise(device, vk::ClearValue { color: vk::ClearColorValue { float32: [0.0, 0.0, 0.0, 1.0] } })?;
        let frag =
            ShaderModule::new(device, "transmit.frag", include_bytes!(concat!(env!("OUT_DIR"), "/transmit.frag.spv")))?;
        // (A, B) <- (a·A, a·B + b) with src = (b, a).
        let blend = vk::PipelineColorBlendAttachmentState::default()
            .blend_enable(true)
            .src_color_blend_factor(vk::BlendFactor::ONE)
            .dst_color_blend_factor(vk::BlendFactor::SRC_ALPHA)
            .color_blend_op(vk::BlendOp::ADD)
            .src_alpha_blend_factor(vk::BlendFactor::ZERO)
            .dst_alpha_blend_factor(vk::BlendFactor::SRC_ALPHA)
            .alpha_blend_op(vk::BlendOp::ADD)
            .color_write_mask(vk::ColorComponentFlags::RGBA);
        let make =
            |cull, vert: &ShaderModule, frag: &ShaderModule, attributes: &[vk::VertexInputAttributeDescription]| {
                Pipeline::graphics(
                    device,
                    &GraphicsDesc {
                        fragment: Some(frag),
                        vertex_bindings: &VERTEX_BINDINGS,
                        vertex_attributes: attributes,
                        cull,
                        blend: Blend::Custom(blend),
                        ..GraphicsDesc::new(vert, layout, pass.raw)
                    },
                )
            };
        let both = |cull| -> Result<CasterPipelines> {
            Ok(CasterPipelines {
                solid: make(cull, vert, &frag, &SHADOW_ATTRIBUTES)?,
                cutout: cutout.map(|c| make(cull, &c.vert, &c.transmit_frag, &CUTOUT_ATTRIBUTES)).transpose()?,
                front_faces: None,
            })
        };
        // The light views flip y like the camera, so front faces face the light.
        let (front, back) = (both(vk::CullModeFlags::BACK)?, both(vk::CullModeFlags::FRONT)?);
        let dirty = DirtyRects::new(plan.transmittance_layers() as usize);
        Ok(Some(Self { front, back, target, pass, dirty }))
    }

    /// Compose transmittance layer `t` from the transparent casters `ordered` (one batch each,
    /// nearest the light first: the blend composes in drawing order), each object's faces
    /// towards the light before those away from it.
    pub(super) fn record(
        &self,
        shadows: &Shadows,
        rec: Recorder<'_>,
        scene: &Scene,
        gpu: &SceneGpu,
        (t, size, drawn): (u32, u32, Option<TexelRect>),
        ordered: &[Batch],
    ) {
        // The identity (B, A) = (0, 1) over what this layer's last render drew (`dirty.rs`).
        let clear = vk::ClearAttachment {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            color_attachment: 0,
            clear_value: vk::ClearValue { color: vk::ClearColorValue { float32: [0.0, 0.0, 0.0, 1.0] } },
        };
        let clears: Vec<vk::ClearRect> =
            self.dirty.replace(t as usize, drawn).iter().map(|r| r.clear_rect(0)).collect();
        shadows.begin(rec, &self.pass, &self.target.framebuffers[t as usize], size, (clear, &clears));
        for batch in ordered {
            shadows.draw_batches(rec, scene, gpu, std::slice::from_ref(batch), &self.front);
            shadows.draw_batches(rec, scene, gpu, std::slice::from_ref(batch), &self.back);
        }
        rec.end_render_pass();
    }
}
