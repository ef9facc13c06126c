//! Transparent objects (S9's "drawn with the depth buffer and blending"): after all opaque
//! objects, back to front, each object's back faces first and then its front faces, so a convex
//! object's far wall is blended before its near wall.

use std::sync::Arc;

use ash::vk;

use super::DrawContext;
use super::forward::lit_pipeline_with;
use super::instances::Batch;
use crate::vk::pipeline::{Blend, Pipeline};
use crate::vk::{Device, Result};

pub struct Transparent {
    back_plain: Pipeline,
    back_textured: Pipeline,
    front_plain: Pipeline,
    front_textured: Pipeline,
}

impl Transparent {
    pub fn new(device: &Arc<Device>, ctx: &super::PipelineContext<'_>) -> Result<Self> {
        Ok(Self {
            back_plain: lit_pipeline_with(
                device,
                ctx,
                &ctx.shaders.transparent_frag,
                vk::CullModeFlags::FRONT,
                Blend::Alpha,
            )?,
            back_textured: lit_pipeline_with(
                device,
                ctx,
                &ctx.shaders.transparent_textured_frag,
                vk::CullModeFlags::FRONT,
                Blend::Alpha,
            )?,
            front_plain: lit_pipeline_with(
                device,
                ctx,
                &ctx.shaders.transparent_frag,
                vk::CullModeFlags::BACK,
                Blend::Alpha,
            )?,
            front_textured: lit_pipeline_with(
                device,
                ctx,
                &ctx.shaders.transparent_textured_frag,
                vk::CullModeFlags::BACK,
                Blend::Alpha,
            )?,
        })
    }

    /// Draw `objects` (transparent, sorted back to front, one batch each).
    pub fn record(&self, ctx: &DrawContext<'_>, objects: &[Batch]) {
        for object in objects {
            let one = std::slice::from_ref(object);
            ctx.draw_batches(one, &self.back_plain, &self.back_textured);
            ctx.draw_batches(one, &self.front_plain, &self.front_textured);
        }
    }
}
