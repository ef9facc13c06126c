//! Light markers (S14): a small unlit sphere in each point or spot light's colour (its transform
//! is numbered after the scene's objects' in the instance entries: `instances.rs`).

use std::sync::Arc;

use ash::vk;

use super::DrawContext;
use super::gpu_types::PushConstants;
use super::gpu_types::{MARKER_ATTRIBUTES, VERTEX_BINDINGS};
use super::instances::Batch;
use crate::scene::Scene;
use crate::vk::pipeline::{GraphicsDesc, Pipeline};
use crate::vk::{Device, Result};

pub struct Markers {
    pipeline: Pipeline,
}

impl Markers {
    pub fn new(device: &Arc<Device>, ctx: &super::PipelineContext<'_>) -> Result<Self> {
        let pipeline = Pipeline::graphics(
            device,
            &GraphicsDesc {
                fragment: Some(&ctx.shaders.marker_frag),
                vertex_bindings: &VERTEX_BINDINGS,
                vertex_attributes: &MARKER_ATTRIBUTES,
                cull: vk::CullModeFlags::BACK,
                depth_test: true,
                depth_write: true,
                depth_compare: vk::CompareOp::GREATER_OR_EQUAL,
                samples: ctx.samples,
                ..GraphicsDesc::new(&ctx.shaders.marker_vert, ctx.layout, ctx.render_pass)
            },
        )?;
        Ok(Self { pipeline })
    }

    /// Draw the markers of `lights` (one batch each: `instances::marker_object`).
    pub fn record(&self, ctx: &DrawContext<'_>, scene: &Scene, lights: &[(usize, Batch)]) {
        if lights.is_empty() {
            return;
        }
        ctx.rec.bind_pipeline(&self.pipeline);
        for (i, batch) in lights {
            let colour = scene.lights[*i].marker_colour();
            let push =
                PushConstants { diffuse: [colour.x, colour.y, colour.z, 1.0], specular: [0.0; 4], flags: [0; 4] };
            ctx.push(&push);
            ctx.scene_gpu.marker_mesh.draw_instanced(&ctx.rec, batch.count, batch.first);
        }
    }
}
