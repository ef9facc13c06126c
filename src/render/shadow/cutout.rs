//! Cut-out casters in the shadow passes (alpha testing: a leaf casts a leaf-shaped shadow). Every
//! pass that draws casters (the per-layer and layered depth passes, the transparent-depth layers
//! and the transmittance pass) has its ordinary pipeline and, only where the scene has a
//! cut-out caster (S21), a variant that also reads the texture coordinate and discards where the
//! material's mask (`shaders/include/cutout.glsl`) removes the surface. Each draw picks its
//! pipeline by its caster's material and binds the material's set (set 1 of the shadow layout,
//! the lit pipelines' material layout) for the mask.

use std::sync::Arc;

use crate::scene::Scene;
use crate::vk::pipeline::Pipeline;
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, Result};

/// One pass's pipelines: for ordinary casters, for cut-out ones where the scene has any, and in
/// the opaque depth passes for casters whose back faces are culled (`Batch::front_faces`).
pub(super) struct CasterPipelines {
    pub(super) solid: Pipeline,
    pub(super) cutout: Option<Pipeline>,
    pub(super) front_faces: Option<Pipeline>,
}

impl CasterPipelines {
    /// The pipeline that draws a caster, cut-out or not, culling its back faces or not.
    pub(super) fn of(&self, cutout: bool, front_faces: bool) -> &Pipeline {
        match (&self.cutout, &self.front_faces) {
            (Some(c), _) if cutout => c,
            (_, Some(f)) if front_faces => f,
            _ => &self.solid,
        }
    }
}

/// The cut-out variants' shaders, loaded only for a scene with a cut-out caster.
pub(super) struct CutoutShaders {
    pub(super) vert: ShaderModule,
    pub(super) frag: ShaderModule,
    pub(super) transmit_frag: ShaderModule,
}

impl CutoutShaders {
    pub(super) fn load(device: &Arc<Device>, scene: &Scene) -> Result<Option<Self>> {
        if !has_cutout_casters(scene) {
            return Ok(None);
        }
        let module = |name: &str, spirv: &[u8]| ShaderModule::new(device, name, spirv);
        Ok(Some(Self {
            vert: module("shadow_cutout.vert", include_bytes!(concat!(env!("OUT_DIR"), "/shadow_cutout.vert.spv")))?,
            frag: module("shadow_cutout.frag", include_bytes!(concat!(env!("OUT_DIR"), "/shadow_cutout.frag.spv")))?,
            transmit_frag: module(
                "transmit_cutout.frag",
                include_bytes!(concat!(env!("OUT_DIR"), "/transmit_cutout.frag.spv")),
            )?,
        }))
    }

    /// The layered pass's cut-out vertex shader (writes gl_Layer).
    pub(super) fn layered_vert(device: &Arc<Device>) -> Result<ShaderModule> {
        ShaderModule::new(
            device,
            "shadow_layered_cutout.vert",
            include_bytes!(concat!(env!("OUT_DIR"), "/shadow_layered_cutout.vert.spv")),
        )
    }
}

/// Whether object `i` casts shadows through a cut-out mask.
pub(super) fn is_cutout_caster(scene: &Scene, i: usize) -> bool {
    let o = &scene.objects[i];
    o.casts_shadows && scene.materials.get(o.material).is_some_and(|m| m.is_cutout())
}

fn has_cutout_casters(scene: &Scene) -> bool {
    (0..scene.objects.len()).any(|i| is_cutout_caster(scene, i))
}
