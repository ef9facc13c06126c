//! What a frame's shadow passes draw, planned on the CPU before recording (their instance
//! entries must be in the frame's buffer before any command binds it): per pass, the casters
//! each light view sees, as instanced batches (`instances.rs`). Opaque casters are batched by
//! mesh, cut-out ones by mesh and material (depth is order-free); transparent casters are one draw each, nearest the light first
//! (the transmittance blend composes in drawing order).

use super::cutout::is_cutout_caster;
use super::dirty::{TexelRect, caster_rect};
use super::layers::{is_opaque_caster, light_distance, light_order};
use super::{Shadows, kind_group};
use crate::render::instances::{Batch, FrameInstances};
use crate::scene::Scene;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShadowDraws {
    /// The one layered pass (every opaque layer re-rendered): per light, its casters of each
    /// mesh into every view of the light that sees them.
    pub layered: Option<Vec<(usize, Vec<Batch>)>>,
    /// Opaque layers rendered one pass each, grouped by light kind (`KIND_GROUPS`): (layer,
    /// batches).
    pub layers: [Vec<(usize, Vec<Batch>)>; 3],
    /// Views whose transparent layers render.
    pub transparent: Vec<TransparentDraws>,
    /// Every depth layer rendered, ascending (the count; whether a min/max chain build runs).
    pub rendered: Vec<u32>,
    /// Per depth layer (opaque, then transparent-depth), the texels this frame's casters can
    /// reach (`dirty::caster_rect`; `None`: nothing drawn there), and the same per transmittance
    /// layer: what the next render of that layer clears (`dirty.rs`).
    pub depth_rects: Vec<Option<TexelRect>>,
    pub colour_rects: Vec<Option<TexelRect>>,
}

impl ShadowDraws {
    /// What depth layer `layer` (of side `size`) drew into this frame; the whole layer where
    /// the plan did not say (so it is never left uncleared).
    pub fn depth_rect(&self, layer: usize, size: u32) -> Option<TexelRect> {
        self.depth_rects.get(layer).copied().unwrap_or(Some(TexelRect::full(size)))
    }

    /// The same for transmittance layer `layer`.
    pub fn colour_rect(&self, layer: usize, size: u32) -> Option<TexelRect> {
        self.colour_rects.get(layer).copied().unwrap_or(Some(TexelRect::full(size)))
    }
}

/// What the shadow passes' draws are made of: see `Shadows::draws`.
#[derive(Clone, Copy, Debug)]
pub struct CasterChoice<'a> {
    pub batch: bool,
    pub closed: &'a [bool],
    pub planes: &'a [Option<(glam::Vec3, f32)>],
    /// Clear and rebuild only what the casters reach (`dirty.rs`); off, each layer's rectangle
    /// is the whole layer (the `layer-clears` skip).
    pub layer_clears: bool,
}

/// One view's transparent layers: its casters, nearest the light first, and per transparent
/// receiver (`ShadowLayer::receivers`) its transmittance layer and the casters before it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TransparentDraws {
    pub view: usize,
    pub casters: Vec<Batch>,
    pub receivers: Vec<(u32, Vec<Batch>)>,
}

impl Shadows {
    /// The draws that render the opaque layers marked in `layers` (indexed like `plan.layers`)
    /// and their views' transparent layers, their entries appended to `frame`. Every layer
    /// re-rendered goes through the layered pass where it exists and is on. Without `batch`
    /// every caster is a draw of its own (the `batching` skip off). `closed` (per object,
    /// `SceneGpu::closed`; empty with the `caster-back-faces` skip off): the opaque casters that may
    /// cull their back faces (`front_faces_cast`). `planes` (per object, `SceneGpu::planes`;
    /// empty with the `idle-planes` skip off): the planar casters left out of a light's layers
    /// where they can shadow nothing (`casts_into`).
    pub fn draws(
        &self,
        scene: &Scene,
        layers: &[bool],
        CasterChoice { batch, closed, planes, layer_clears }: CasterChoice<'_>,
        frame: &mut FrameInstances,
    ) -> ShadowDraws {
        let mut draws = ShadowDraws::default();
        let wanted = |vi: usize| layers.get(vi).copied().unwrap_or(false);
        let n = self.plan.layers.len();
        draws.depth_rects = vec![None; n + self.plan.transparent_layers as usize];
        draws.colour_rects = vec![None; self.plan.transmittance_layers() as usize];
        // The texels view vi's layer can take from objects `objects`.
        let rect = |vi: usize, objects: &mut dyn Iterator<Item = usize>| {
            let layer = &self.plan.layers[vi];
            if !layer_clears {
                return Some(TexelRect::full(layer.size));
            }
            caster_rect(layer.view.view_proj, layer.size, objects.map(|i| &self.bounds[i]))
        };
        let every_layer = layers.len() == n && layers.iter().all(|&m| m);
        let group = |frame: &mut FrameInstances, pairs: &[(usize, u32)], light: usize| {
            let front = |i: usize| self.front_faces_cast(closed, i, light);
            // Cut-out casters apart, by material: each draws with its own mask; culled and
            // two-sided casters apart, each with its pipeline.
            let key = |i: usize| {
                let o = &scene.objects[i];
                (o.mesh, is_cutout_caster(scene, i).then_some(o.material), front(i))
            };
            let mut batches = if batch { frame.grouped(pairs, key) } else { frame.each(pairs) };
            for b in &mut batches {
                b.front_faces = front(b.object);
            }
            batches
        };
        if self.layered.is_some() && self.use_layered && every_layer {
            let mut lights = Vec::new();
            for (l, info) in self.plan.light_info.iter().enumerate().filter(|(_, i)| i.view_count > 0) {
                let views = info.first_view as usize..(info.first_view + info.view_count) as usize;
                let pairs: Vec<(usize, u32)> = (0..scene.objects.len())
                    .filter(|&i| is_opaque_caster(scene, i) && self.casts_into(scene, planes, i, l))
                    .flat_map(|i| {
                        views
                            .clone()
                            .filter(move |&vi| self.sees(&self.plan.layers[vi].view, i))
                            .map(move |vi| (i, vi as u32))
                    })
                    .collect();
                // Each view's casters, in one pass over the pairs (not one per view).
                let mut per_view: Vec<Vec<usize>> = vec![Vec::new(); views.len()];
                for &(i, v) in &pairs {
                    per_view[v as usize - views.start].push(i);
                }
                for (vi, objects) in views.clone().zip(&per_view) {
                    draws.depth_rects[vi] = rect(vi, &mut objects.iter().copied());
                }
                lights.push((l, group(frame, &pairs, l)));
                draws.rendered.extend(views.map(|vi| vi as u32));
            }
            draws.layered = Some(lights);
        } else {
            for vi in (0..n).filter(|&vi| wanted(vi)) {
                let view = &self.plan.layers[vi].view;
                let pairs: Vec<(usize, u32)> = (0..scene.objects.len())
                    .filter(|&i| {
                        is_opaque_caster(scene, i)
                            && self.sees(view, i)
                            && self.casts_into(scene, planes, i, view.light)
                    })
                    .map(|i| (i, vi as u32))
                    .collect();
                draws.depth_rects[vi] = rect(vi, &mut pairs.iter().map(|&(i, _)| i));
                let batches = group(frame, &pairs, view.light);
                draws.layers[kind_group(scene, &self.plan.layers[vi])].push((vi, batches));
                draws.rendered.push(vi as u32);
            }
        }
        for vi in (0..n).filter(|&vi| wanted(vi)) {
            let layer = &self.plan.layers[vi];
            let Some(t) = layer.transparent.filter(|_| self.has_transmittance()) else { continue };
            let v = &layer.view;
            let casters = light_order(scene, &self.bounds, v);
            let ordered: Vec<(usize, u32)> = casters.iter().map(|&(_, i)| (i, vi as u32)).collect();
            let batches = frame.each(&ordered);
            let drawn = rect(vi, &mut casters.iter().map(|&(_, i)| i));
            draws.depth_rects[n + t as usize] = drawn;
            draws.colour_rects[t as usize] = drawn;
            // A receiver's layer: the casters before it in the same order (this frame's, which a
            // fitted view may have narrowed; one it no longer sees covers none of its texels).
            let receivers = layer
                .receivers
                .iter()
                .map(|&(r, t)| {
                    let key = (light_distance(scene, &self.bounds, v, r), r);
                    let before = casters.iter().take_while(|&&(d, i)| (d, i) < key).count();
                    draws.colour_rects[t as usize] = rect(vi, &mut casters[..before].iter().map(|&(_, i)| i));
                    (t, batches[..before].to_vec())
                })
                .collect();
            draws.transparent.push(TransparentDraws { view: vi, casters: batches, receivers });
            draws.rendered.push((n + t as usize) as u32);
        }
        draws.rendered.sort_unstable();
        draws
    }
}
