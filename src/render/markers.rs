//! Light markers (S14): a small unlit sphere in each point or spot light's colour.

use std::sync::Arc;

use ash::vk;
use glam::{Mat4, Vec3};

use super::DrawContext;
use super::gpu_types::PushConstants;
use super::gpu_types::{VERTEX_ATTRIBUTES, VERTEX_BINDINGS};
use crate::scene::Scene;
use crate::vk::pipeline::{GraphicsDesc, Pipeline};
use crate::vk::{Device, Result};

/// Marker radius relative to the scene: small enough not to hide what the light shines on.
const MARKER_RADIUS_FRACTION: f32 = 0.012;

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
                vertex_attributes: &VERTEX_ATTRIBUTES,
                cull: vk::CullModeFlags::BACK,
                depth_test: true,
                depth_write: true,
                depth_compare: vk::CompareOp::GREATER_OR_EQUAL,
                samples: ctx.samples,
                ..GraphicsDesc::new(&ctx.shaders.lit_vert, ctx.layout, ctx.render_pass)
            },
        )?;
        Ok(Self { pipeline })
    }

    pub fn record(&self, ctx: &DrawContext<'_>, scene: &Scene, lights: &[usize], scene_radius: f32) {
        if lights.is_empty() {
            return;
        }
        ctx.rec.bind_pipeline(&self.pipeline);
        // The marker mesh is a unit-diameter sphere.
        let size = (scene_radius * MARKER_RADIUS_FRACTION * 2.0).max(1e-6);
        for &i in lights {
            let light = &scene.lights[i];
            let Some(position) = light.position() else {
                continue;
            };
            let colour = light.marker_colour();
            let push = PushConstants {
                model: (Mat4::from_translation(position) * Mat4::from_scale(Vec3::splat(size))).to_cols_array_2d(),
                diffuse: [colour.x, colour.y, colour.z, 1.0],
                specular: [0.0; 4],
                flags: [0; 4],
            };
            ctx.push(&push);
            ctx.scene_gpu.marker_mesh.draw(&ctx.rec);
        }
    }
}
