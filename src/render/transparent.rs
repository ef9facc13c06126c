//! Transparent objects (S9's "drawn with the depth buffer and blending"): after all opaque
//! objects, back to front, each object's back faces first and then its front faces, so a convex
//! object's far wall is blended before its near wall.

use std::sync::Arc;

use ash::vk;

use super::DrawContext;
use super::forward::{is_cutout, lit_pipeline_with};
use super::instances::Batch;
use crate::vk::pipeline::{Blend, Pipeline};
use crate::vk::{Device, Result};

pub struct Transparent {
    back_plain: Pipeline,
    back_textured: Pipeline,
    front_plain: Pipeline,
    front_textured: Pipeline,
    /// Back and front faces of transparent cut-outs, where the scene has them (a plain test of
    /// the mask: alpha is the material's, for blending).
    cutout: Option<[Pipeline; 2]>,
}

impl Transparent {
    pub fn new(device: &Arc<Device>, ctx: &super::PipelineContext<'_>) -> Result<Self> {
        Ok(Self {
            back_plain: lit_pipeline_with(
                device,
                ctx,
                &ctx.shaders.transparent_frag,
                false,
                vk::CullModeFlags::FRONT,
                Blend::Alpha,
            )?,
            back_textured: lit_pipeline_with(
                device,
                ctx,
                &ctx.shaders.transparent_textured_frag,
                true,
                vk::CullModeFlags::FRONT,
                Blend::Alpha,
            )?,
            front_plain: lit_pipeline_with(
                device,
                ctx,
                &ctx.shaders.transparent_frag,
                false,
                vk::CullModeFlags::BACK,
                Blend::Alpha,
            )?,
            front_textured: lit_pipeline_with(
                device,
                ctx,
                &ctx.shaders.transparent_textured_frag,
                true,
                vk::CullModeFlags::BACK,
                Blend::Alpha,
            )?,
            cutout: match &ctx.shaders.transparent_cutout_frag {
                Some(f) => Some([
                    lit_pipeline_with(device, ctx, f, true, vk::CullModeFlags::FRONT, Blend::Alpha)?,
                    lit_pipeline_with(device, ctx, f, true, vk::CullModeFlags::BACK, Blend::Alpha)?,
                ]),
                None => None,
            },
        })
    }

    /// Draw `objects` (transparent, sorted back to front, one batch each).
    pub fn record(&self, ctx: &DrawContext<'_>, objects: &[Batch]) {
        for object in objects {
            let one = std::slice::from_ref(object);
            if let Some([back, front]) = self.cutout.as_ref().filter(|_| is_cutout(ctx.scene, object.object)) {
                ctx.draw_batches(one, back, back);
                ctx.draw_batches(one, front, front);
                continue;
            }
            ctx.draw_batches(one, &self.back_plain, &self.back_textured);
            ctx.draw_batches(one, &self.front_plain, &self.front_textured);
        }
    }
}
