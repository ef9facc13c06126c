//! Forward shading of opaque objects (S1-S3, S16 "lit textured objects" and "lit uniform-colour
//! objects"): one pipeline per material kind (plain, textured, cut-out), every light of the
//! fragment's cluster evaluated per fragment.

use std::sync::Arc;

use ash::vk;

use super::constants::*;
use super::gpu_types::{PushConstants, VERTEX_ATTRIBUTES, VERTEX_BINDINGS};
use super::instances::Batch;
use super::specialisation::Specialisation;
use super::{DrawContext, Shaders};
use crate::scene::{ColourSource, Scene, ShadingModel};
use crate::vk::pipeline::{Blend, GraphicsDesc, Pipeline};
use crate::vk::{Device, Result};

/// A lit pipeline: `lit.vert` with the plain or textured fragment shader.
pub fn lit_pipeline(
    device: &Arc<Device>,
    ctx: &super::PipelineContext<'_>,
    textured: bool,
    cull: vk::CullModeFlags,
    blend: Blend,
) -> Result<Pipeline> {
    let shaders: &Shaders = ctx.shaders;
    let fragment = if textured { &shaders.lit_textured_frag } else { &shaders.lit_frag };
    lit_pipeline_with(device, ctx, fragment, cull, blend, false)
}

/// A lit pipeline with a given fragment shader variant, specialised for the light kinds and
/// shadow filters the scene uses when `ctx.specialisation` says so. With `alpha_to_coverage`
/// (opaque cut-outs, multisampled: `lit_cutout*` writes the sharpened mask as alpha) it takes
/// its coverage from alpha and writes none: the coverage is not the surface's opacity, and the
/// target keeps the alpha 1 it was cleared to.
pub fn lit_pipeline_with(
    device: &Arc<Device>,
    ctx: &super::PipelineContext<'_>,
    fragment: &crate::vk::shader::ShaderModule,
    cull: vk::CullModeFlags,
    blend: Blend,
    alpha_to_coverage: bool,
) -> Result<Pipeline> {
    let data = ctx.specialisation.map(|s| s.data());
    let info = data.as_ref().map(Specialisation::info);
    let rgb = vk::ColorComponentFlags::R | vk::ColorComponentFlags::G | vk::ColorComponentFlags::B;
    let blend = match blend {
        Blend::Opaque if alpha_to_coverage => {
            Blend::Custom(vk::PipelineColorBlendAttachmentState::default().color_write_mask(rgb))
        }
        other => other,
    };
    Pipeline::graphics(
        device,
        &GraphicsDesc {
            fragment: Some(fragment),
            specialization: info.as_ref(),
            vertex_bindings: &VERTEX_BINDINGS,
            vertex_attributes: &VERTEX_ATTRIBUTES,
            cull,
            depth_test: true,
            // Transparent surfaces are tested against opaque depth but do not occlude each other.
            depth_write: !matches!(blend, Blend::Alpha),
            // Reversed Z: nearer is larger.
            depth_compare: vk::CompareOp::GREATER_OR_EQUAL,
            blend,
            samples: ctx.samples,
            alpha_to_coverage,
            ..GraphicsDesc::new(&ctx.shaders.lit_vert, ctx.layout, ctx.render_pass)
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

pub struct Forward {
    pub plain: Pipeline,
    textured: Pipeline,
    closed_plain: Pipeline,
    closed_textured: Pipeline,
    /// Where the scene draws an opaque cut-out material (S21: no variant otherwise).
    cutout: Option<Pipeline>,
}

impl Forward {
    pub fn new(device: &Arc<Device>, ctx: &super::PipelineContext<'_>) -> Result<Self> {
        let multisampled = ctx.samples != vk::SampleCountFlags::TYPE_1;
        // Not culled: planes and open meshes are two-sided; the fragment shader flips back-face
        // normals towards the viewer. Closed meshes seen from outside cull their back faces,
        // which are hidden behind their front faces anyway.
        Ok(Self {
            plain: lit_pipeline(device, ctx, false, vk::CullModeFlags::NONE, Blend::Opaque)?,
            textured: lit_pipeline(device, ctx, true, vk::CullModeFlags::NONE, Blend::Opaque)?,
            closed_plain: lit_pipeline(device, ctx, false, vk::CullModeFlags::BACK, Blend::Opaque)?,
            closed_textured: lit_pipeline(device, ctx, true, vk::CullModeFlags::BACK, Blend::Opaque)?,
            // Never culled: the mask opens the surface, and its back faces show through.
            cutout: ctx
                .shaders
                .lit_cutout_frag
                .as_ref()
                .map(|f| lit_pipeline_with(device, ctx, f, vk::CullModeFlags::NONE, Blend::Opaque, multisampled))
                .transpose()?,
        })
    }

    /// Draw `batches` (opaque, already in order) with the pipeline their material needs, culling
    /// back faces where `closed` says the batch's objects are closed and seen from outside (a
    /// cut-out object never is).
    pub fn record(&self, ctx: &DrawContext<'_>, batches: &[Batch], closed: &dyn Fn(usize) -> bool) {
        ctx.draw_batches_with(batches, &|object, textured| match (closed(object), textured) {
            _ if is_cutout(ctx.scene, object) => self.cutout.as_ref().unwrap_or(&self.textured),
            (false, false) => &self.plain,
            (false, true) => &self.textured,
            (true, false) => &self.closed_plain,
            (true, true) => &self.closed_textured,
        });
    }
}
