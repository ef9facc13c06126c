//! What shadow layers a scene needs, computed on the CPU without a GPU: the `ShadowPlan` (one
//! layer per directional and spot light, six per point light, only for lights whose views see a
//! caster; a transparent-depth and transmittance layer where a view sees a transparent caster),
//! each layer's bias and bias clamp, the caster culling tests, and the views as the GPU reads them.

use ash::vk;

use crate::render::bounds::{Aabb, SceneBounds};
use crate::render::constants::*;
use crate::render::gpu_types::{GpuShadowView, LightShadowInfo};
use crate::render::light_views::{LightView, Projection, views_of};
use crate::scene::{LightKind, Scene, ShadowBias, ShadowFilter};

pub const SHADOW_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
pub const TRANSMITTANCE_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;

/// Default Poisson radius in texels.
pub const POISSON_RADIUS_TEXELS: f32 = 2.5;

/// One layer to render: a light view and how to render it.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowLayer {
    pub view: LightView,
    pub bias: ShadowBias,
    /// Side of the rendered square (resolution × the light's scale).
    pub size: u32,
    /// Index among transparent layers, for views that see a transparent caster.
    pub transparent: Option<u32>,
    /// Transparent receivers (`MAX_RECEIVERS` at most): the transparent casters this view sees
    /// after the nearest (in `light_order`), each with the transmittance layer that composes only
    /// the casters before it, so a transparent surface is tinted by those and not by itself.
    pub receivers: Vec<(usize, u32)>,
    /// Largest depth bias (depth units, ≥ 0) the rasteriser may add to this layer's casters: the
    /// slope-scaled bias of a surface at `BIAS_CLAMP_DEGREES` to the light at the nearest caster
    /// distance (see `bias_clamp`). Applied where the device has `depthBiasClamp`.
    pub bias_clamp: f32,
}

/// Transparent receivers per view: the casters after the nearest (cut-out ones aside: their shader
/// reads no transmittance) that get a transmittance layer of their own, the second to the fifth
/// in light order. A sixth or later transparent caster in one view receives no transparent
/// shadow (as every transparent surface did before receivers), nor does a transparent object that
/// casts no shadow (it is in no light order); each receiver costs one RGBA16F layer and a draw of
/// each caster before it.
pub const MAX_RECEIVERS: usize = 4;
// The shader's ShadowView holds four receivers (uvec4 / vec4).
const _: () = assert!(MAX_RECEIVERS == 4);

/// The slope-scaled bias stops growing at this angle between a caster's surface and the light's
/// view direction. The slope term is slope × tan θ texels of depth, unbounded as a face turns
/// edge-on (θ → 90°): such faces would be pushed back by many texels and their shadows detach
/// (light leaks under thin or grazing casters). 87° (tan 87° ≈ 19 texels of depth per texel) lies
/// beyond the 85° that the acne test covers, so every receiver the test sweeps keeps its full
/// bias (measured: zero acne pixels at every angle and filter, docs/ACCURACY.md).
pub const BIAS_CLAMP_DEGREES: f32 = 87.0;

/// The depth-bias clamp of a layer rendered at `size` texels with `bias` (see `ShadowLayer::bias_clamp`).
/// `nearest` is the smallest view-axis distance of any caster in the view (perspective only).
///
/// Orthographic: depth is linear, one world unit is 1 / (far − near) of depth, and a surface at θ
/// changes depth by tan θ × texel width per texel. Perspective (reversed Z): depth = n·(f − d) /
/// (d·(f − n)), whose derivative n·f / (d²·(f − n)) times the texel width d × 2·tan(fov/2) / size
/// gives the per-texel depth change tan θ × 2·tan(fov/2)·n·f / (size·d·(f − n)), largest for the
/// nearest caster; 1 / cos²(fov/2) covers the wider texels at the edge of the view.
pub fn bias_clamp(view: &LightView, size: u32, bias: &ShadowBias, nearest: f32) -> f32 {
    let tan_max = BIAS_CLAMP_DEGREES.to_radians().tan();
    let per_texel = match view.projection {
        Projection::Orthographic { width } => width / size as f32 / (view.far - view.near).max(1e-30),
        Projection::Perspective { fov_rad } => {
            let t = (fov_rad * 0.5).tan();
            let (n, f) = (view.near, view.far);
            2.0 * t * n * f / (size as f32 * nearest.max(n) * (f - n).max(1e-30)) * (1.0 + t * t)
        }
    };
    // The constant term (a few units of D32's 2^-23-relative step) is far below this; the factor
    // 2 keeps the clamp clear of the max(|dz/dx|, |dz/dy|) or length approximation of m.
    2.0 * bias.slope.max(0.0) * tan_max * per_texel
}

/// The smallest view-axis distance (≥ the near plane) of any box corner in `boxes` that the view sees.
pub(super) fn nearest_caster(view: &LightView, boxes: &[Aabb], casts: impl Fn(usize) -> bool) -> f32 {
    let mut nearest = view.far;
    for (i, b) in boxes.iter().enumerate() {
        if !casts(i) || b.outside(view.view_proj) {
            continue;
        }
        for p in b.corners() {
            nearest = nearest.min(-view.view.transform_point3(p).z);
        }
    }
    nearest.max(view.near)
}

/// The CPU plan of the shadow passes: which layers exist and what each light's shader data is.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShadowPlan {
    pub resolution: u32,
    pub layers: Vec<ShadowLayer>,
    pub light_info: Vec<LightShadowInfo>,
    pub transparent_layers: u32,
    /// Transmittance layers of transparent receivers (`ShadowLayer::receivers`), after the
    /// `transparent_layers` in the transmittance array.
    pub receiver_layers: u32,
    /// What the shadow budget decided (`budget.rs`).
    pub budget: super::budget::BudgetDecision,
}

impl ShadowPlan {
    pub fn is_empty(&self) -> bool {
        self.layers.is_empty()
    }

    /// Per scene light, whether it has shadow layers.
    pub fn lights_with_layers(&self) -> Vec<bool> {
        self.light_info.iter().map(|l| l.view_count > 0).collect()
    }

    /// Bytes the shadow images take at this plan's resolution (`bytes_at`).
    pub fn bytes(&self) -> u64 {
        self.bytes_at(self.resolution)
    }

    /// Bytes the shadow images of this plan's layers would take at `resolution`: D32 depth per
    /// layer, RGBA16F transmittance per transparent layer, and the min/max hierarchy of every
    /// depth layer (two floats per texel from half the side down).
    pub fn bytes_at(&self, resolution: u32) -> u64 {
        let texels = u64::from(resolution) * u64::from(resolution);
        texels * 4 * u64::from(self.depth_layers())
            + texels * 8 * u64::from(self.transmittance_layers())
            + super::hierarchy::bytes(resolution, self.depth_layers())
    }

    /// Layers in the transmittance array: one per view that sees a transparent caster, then the
    /// transparent receivers'.
    pub fn transmittance_layers(&self) -> u32 {
        self.transparent_layers + self.receiver_layers
    }

    /// Layers in the depth array: opaque layers first, then transparent-depth layers.
    pub fn depth_layers(&self) -> u32 {
        self.layers.len() as u32 + self.transparent_layers
    }

    /// Depth layers (opaque and transparent) of the lights marked in `lights`.
    pub fn layers_of(&self, lights: &[bool]) -> u32 {
        let rendered = |l: &ShadowLayer| lights.get(l.view.light).copied().unwrap_or(false);
        self.layers.iter().filter(|l| rendered(l)).map(|l| 1 + u32::from(l.transparent.is_some())).sum()
    }

    /// Depth layer `layer`'s stored depths as an RGBA image of linear distance from its light
    /// (the mapping of `render --debug-shadow` and the viewer's layer view): white at the light,
    /// black at the far plane and where nothing was drawn; black past the last layer.
    pub fn layer_as_distance(&self, layer: u32, depth: &[f32]) -> Vec<f32> {
        let view = self.depth_layer_view(layer).map(|l| l.view);
        depth
            .iter()
            .flat_map(|&z| {
                let v = view.map_or(0.0, |view| (1.0 - view.distance_at_depth(z) / view.far).clamp(0.0, 1.0));
                [v, v, v, 1.0]
            })
            .collect()
    }

    /// The view that rendered depth layer `layer` (an opaque layer, or the transparent-depth layer
    /// of a view that sees transparent casters); `None` past the last depth layer.
    pub fn depth_layer_view(&self, layer: u32) -> Option<&ShadowLayer> {
        let opaque = self.layers.len() as u32;
        if layer < opaque {
            self.layers.get(layer as usize)
        } else {
            self.layers.iter().find(|l| l.transparent.is_some_and(|t| opaque + t == layer))
        }
    }
}

impl std::fmt::Display for ShadowPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.layers.is_empty() {
            return write!(f, "shadow layers:       none (no light casts a shadow onto anything: no array, no pass)");
        }
        writeln!(
            f,
            "shadow layers:       {} opaque + {} transparent depth, {} transmittance ({} for transparent receivers), {}² texels",
            self.layers.len(),
            self.transparent_layers,
            self.transmittance_layers(),
            self.receiver_layers,
            self.resolution
        )?;
        if let Some(budget) = self.budget.budget {
            let mib = self.bytes().div_ceil(1 << 20);
            match (self.budget.lowered_from, self.budget.dropped.as_slice()) {
                (None, []) => writeln!(f, "shadow budget:       {budget}: fits ({mib} MiB)")?,
                (lowered, dropped) => writeln!(
                    f,
                    "shadow budget:       {budget}: over it, so {}{}{} ({mib} MiB)",
                    lowered.map_or(String::new(), |r| format!("resolution lowered from {r}²")),
                    if lowered.is_some() && !dropped.is_empty() { "; " } else { "" },
                    if dropped.is_empty() {
                        String::new()
                    } else {
                        format!(
                            "lights {dropped:?} lost their shadow for this camera (re-decided as it moves, hysteresis ×{})",
                            super::budget::HYSTERESIS
                        )
                    }
                )?,
            }
        }
        for (i, l) in self.layers.iter().enumerate() {
            let kind = match l.view.projection {
                Projection::Perspective { fov_rad } => format!("perspective {:.1}°", fov_rad.to_degrees()),
                Projection::Orthographic { width } => format!("orthographic {width:.2} wide"),
            };
            writeln!(
                f,
                "  layer {i:3}: light {} face {} {kind}, near {:.4} far {:.3}, {}², transparent {}{}",
                l.view.light,
                l.view.face,
                l.view.near,
                l.view.far,
                l.size,
                l.transparent.map_or("-".to_string(), |t| t.to_string()),
                if l.receivers.is_empty() {
                    String::new()
                } else {
                    let r: Vec<String> = l.receivers.iter().map(|(o, t)| format!("object {o} in {t}")).collect();
                    format!(", receivers {}", r.join(", "))
                }
            )?;
        }
        Ok(())
    }
}

pub(super) fn is_transparent_caster(scene: &Scene, i: usize) -> bool {
    let o = &scene.objects[i];
    o.casts_shadows && scene.materials[o.material].is_transparent()
}

pub(super) fn is_opaque_caster(scene: &Scene, i: usize) -> bool {
    let o = &scene.objects[i];
    o.casts_shadows && !scene.materials[o.material].is_transparent()
}

/// The transparent casters `view` sees, nearest its light first (by box centre: the distance
/// from a point or spot light, the depth along a directional light; ties by index), with that
/// key. The transmittance blend composes in this order, and a receiver's layer composes what
/// comes before it; objects whose boxes interleave along the light are ordered by their centres
/// only (docs/ARCHITECTURE.md, "Transparent receivers").
pub(super) fn light_order(scene: &Scene, boxes: &[Aabb], view: &LightView) -> Vec<(f32, usize)> {
    let mut casters: Vec<(f32, usize)> = (0..scene.objects.len())
        .filter(|&i| is_transparent_caster(scene, i) && boxes.get(i).is_some_and(|b| !b.outside(view.view_proj)))
        .map(|i| (light_distance(scene, boxes, view, i), i))
        .collect();
    casters.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    casters
}

/// `light_order`'s key of object `i` in `view`.
pub(super) fn light_distance(scene: &Scene, boxes: &[Aabb], view: &LightView, i: usize) -> f32 {
    let centre = boxes[i].centre();
    match scene.lights[view.light].kind {
        LightKind::Directional { direction } => centre.dot(direction),
        _ => centre.distance(view.origin),
    }
}

/// Which layers the scene needs: lights that cast shadows and have a caster in some view.
pub fn plan(scene: &Scene) -> ShadowPlan {
    plan_with_boxes(scene, &SceneBounds::new(scene).objects)
}

/// `plan`, from each object's world box (`SceneBounds::objects`) computed once by the caller,
/// with no budget (`budget::plan_within` applies one).
pub fn plan_with_boxes(scene: &Scene, boxes: &[Aabb]) -> ShadowPlan {
    plan_filtered(scene, boxes, scene.shadows.resolution.max(16), &[])
}

/// The plan at `resolution` without the lights marked in `excluded` (the budget's choices).
pub(super) fn plan_filtered(scene: &Scene, boxes: &[Aabb], resolution: u32, excluded: &[bool]) -> ShadowPlan {
    let mut plan = ShadowPlan {
        resolution,
        light_info: vec![LightShadowInfo::default(); scene.lights.len()],
        ..Default::default()
    };
    let scene_box = Aabb::union_of(boxes);
    for (li, light) in scene.lights.iter().enumerate() {
        if !light.cast_shadows || excluded.get(li).copied().unwrap_or(false) {
            continue;
        }
        let views = views_of(scene, li, resolution, scene_box);
        let sees = |v: &LightView, pred: &dyn Fn(usize) -> bool| {
            (0..scene.objects.len()).any(|i| pred(i) && !boxes[i].outside(v.view_proj))
        };
        // A light with no caster in any of its views needs no layer and no pass (S21).
        if !views.iter().any(|v| sees(v, &|i| scene.objects[i].casts_shadows)) {
            continue;
        }
        let filter = light.shadow.filter.unwrap_or(scene.shadows.filter);
        let (kind, size) = match filter {
            ShadowFilter::Hard => (FILTER_HARD, 1.0),
            ShadowFilter::Pcf { size } => (FILTER_PCF, size.clamp(1, 7) as f32),
            ShadowFilter::Poisson => (FILTER_POISSON, POISSON_RADIUS_TEXELS),
            ShadowFilter::Pcss => (FILTER_PCSS, 0.0),
        };
        let scale =
            if light.shadow.resolution_scale > 0.0 { light.shadow.resolution_scale.clamp(0.0625, 1.0) } else { 1.0 };
        let size_texels = ((resolution as f32 * scale) as u32).max(16);
        plan.light_info[li] = LightShadowInfo {
            first_view: plan.layers.len() as u32,
            view_count: views.len() as u32,
            filter: kind,
            filter_size: size,
        };
        for v in views {
            let transparent = if sees(&v, &|i| is_transparent_caster(scene, i)) {
                plan.transparent_layers += 1;
                Some(plan.transparent_layers - 1)
            } else {
                None
            };
            let bias = light.shadow.bias.unwrap_or(scene.shadows.bias);
            let nearest = nearest_caster(&v, boxes, |i| scene.objects[i].casts_shadows);
            let bias_clamp = bias_clamp(&v, size_texels, &bias, nearest);
            plan.layers.push(ShadowLayer {
                view: v,
                bias,
                size: size_texels,
                transparent,
                receivers: Vec::new(),
                bias_clamp,
            });
        }
    }
    // Receiver layers follow every view's own transmittance layer in the array.
    let first = plan.transparent_layers;
    for layer in plan.layers.iter_mut().filter(|l| l.transparent.is_some()) {
        let order = light_order(scene, boxes, &layer.view);
        let receivers = order.iter().skip(1).filter(|&&(_, o)| !super::cutout::is_cutout_caster(scene, o));
        for &(_, object) in receivers.take(MAX_RECEIVERS) {
            layer.receivers.push((object, first + plan.receiver_layers));
            plan.receiver_layers += 1;
        }
    }
    plan
}

/// Where view `layer` can see a transparent caster: the box around the casters' boxes in its
/// layer's uv (array-normalised, as the lit shader's `sc.uv`) and the nearest depth any of them
/// reaches (reversed Z: the largest). A receiver outside the box, or nearer the light than that
/// depth, cannot be in a transparent shadow, so the lit shader takes no transparent-layer tap
/// there. Conservative: a caster reaching behind the light's plane covers the whole layer; no
/// transparent caster, an empty box.
pub(super) fn transparent_extent(
    scene: &Scene,
    bounds: &[Aabb],
    layer: &ShadowLayer,
    resolution: u32,
) -> ([f32; 4], f32) {
    let scale = layer.size as f32 / resolution as f32;
    let (mut lo, mut hi, mut nearest) =
        (glam::Vec2::splat(f32::INFINITY), glam::Vec2::splat(f32::NEG_INFINITY), 0.0f32);
    let view_proj = layer.view.view_proj;
    for i in (0..scene.objects.len()).filter(|&i| is_transparent_caster(scene, i)) {
        let Some(b) = bounds.get(i).filter(|b| !b.outside(view_proj)) else { continue };
        for corner in b.corners() {
            let c = view_proj * corner.extend(1.0);
            if c.w <= 1e-6 * c.z.abs().max(1.0) {
                return ([0.0, 0.0, scale, scale], 1.0);
            }
            let ndc = c.truncate() / c.w;
            let uv = (ndc.truncate() * 0.5 + 0.5) * scale;
            (lo, hi, nearest) = (lo.min(uv), hi.max(uv), nearest.max(ndc.z.min(1.0)));
        }
    }
    if lo.x > hi.x {
        return ([1.0, 1.0, 0.0, 0.0], 0.0);
    }
    let (lo, hi) = (lo.max(glam::Vec2::ZERO), hi.min(glam::Vec2::splat(scale)));
    ([lo.x, lo.y, hi.x, hi.y], nearest)
}

/// The shader's view of each layer (`bounds`: every object's world box, for the transparent
/// casters' extent).
pub(super) fn gpu_views(scene: &Scene, plan: &ShadowPlan, bounds: &[Aabb]) -> Vec<GpuShadowView> {
    let opaque = plan.layers.len() as f32;
    plan.layers
        .iter()
        .enumerate()
        .map(|(i, layer)| {
            let v = &layer.view;
            let light = &scene.lights[v.light];
            let (texel, perspective) = match v.projection {
                Projection::Perspective { fov_rad } => (2.0 * (fov_rad * 0.5).tan() / layer.size as f32, 1),
                Projection::Orthographic { width } => (width / layer.size as f32, 0),
            };
            let radius = match light.kind {
                LightKind::Directional { .. } => light.shadow.radius.to_radians().tan(),
                _ => light.shadow.radius,
            };
            let extent = match layer.transparent {
                Some(_) => transparent_extent(scene, bounds, layer, plan.resolution),
                None => ([1.0, 1.0, 0.0, 0.0], 0.0),
            };
            GpuShadowView {
                view_proj: v.view_proj.to_cols_array_2d(),
                texel_size: texel,
                perspective,
                near: v.near,
                far: v.far,
                depth_layer: i as f32,
                transparent_layer: layer.transparent.map_or(-1.0, |t| opaque + t as f32),
                uv_scale: layer.size as f32 / plan.resolution as f32,
                normal_offset: layer.bias.normal_offset,
                light_radius: radius,
                resolution: plan.resolution as f32,
                transmittance_layer: layer.transparent.map_or(0.0, |t| t as f32),
                transparent_depth: extent.1,
                transparent_rect: extent.0,
                receiver_objects: std::array::from_fn(|j| layer.receivers.get(j).map_or(u32::MAX, |r| r.0 as u32)),
                receiver_layers: std::array::from_fn(|j| layer.receivers.get(j).map_or(-1.0, |r| r.1 as f32)),
                cascade: v.cascade.map_or([f32::MAX, f32::MAX, 0.0, 0.0], |c| [c.band_start, c.end, 0.0, 0.0]),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    // If this fails, the box the lit shader skips the transparent layer outside of misses part of
    // a transparent caster (its shadow would be lost there) or is not empty without one: every
    // point of every transparent caster's box that a view sees projects inside that view's box,
    // no nearer the light than its nearest depth, and views without transparent casters skip
    // everywhere.
    #[test]
    fn transparent_extent_covers_every_transparent_caster() {
        use crate::render::bounds::SceneBounds;
        let scene = crate::scene::description::default_scene().expect("default scene");
        let plan = super::plan(&scene);
        let bounds = SceneBounds::new(&scene).objects;
        let mut checked = 0;
        for layer in &plan.layers {
            let (rect, nearest) = super::transparent_extent(&scene, &bounds, layer, plan.resolution);
            if layer.transparent.is_none() {
                continue;
            }
            assert!(rect[0] <= rect[2] && rect[1] <= rect[3], "{rect:?}");
            for i in (0..scene.objects.len()).filter(|&i| super::is_transparent_caster(&scene, i)) {
                let b = bounds[i];
                for k in 0..=8 {
                    // The centre and points between it and each corner, inside the box.
                    let p = if k == 8 { b.centre() } else { b.centre().lerp(b.corners()[k], 0.9) };
                    let c = layer.view.view_proj * p.extend(1.0);
                    let ndc = c.truncate() / c.w;
                    let inside = c.w > 0.0 && ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0 && ndc.z >= 0.0;
                    if !inside {
                        continue;
                    }
                    let uv = (ndc.truncate() * 0.5 + 0.5) * (layer.size as f32 / plan.resolution as f32);
                    assert!(uv.x >= rect[0] - 1e-6 && uv.x <= rect[2] + 1e-6, "{uv} outside {rect:?}");
                    assert!(uv.y >= rect[1] - 1e-6 && uv.y <= rect[3] + 1e-6, "{uv} outside {rect:?}");
                    assert!(ndc.z <= nearest + 1e-6, "depth {} nearer than {nearest}", ndc.z);
                    checked += 1;
                }
            }
        }
        assert!(checked >= 9, "only {checked} points were inside a view");
        let mut none = scene.clone();
        none.objects.retain(|o| !none.materials[o.material].is_transparent());
        let bounds = SceneBounds::new(&none).objects;
        let layer = &plan.layers[0];
        assert_eq!(super::transparent_extent(&none, &bounds, layer, plan.resolution), ([1.0, 1.0, 0.0, 0.0], 0.0));
    }

    // If this fails, a depth layer is labelled (and linearised, in the viewer's layer view) with
    // another view's light, face or depth range: opaque layers are the plan's layers in order,
    // and each transparent-depth layer belongs to the view whose `transparent` index it carries.
    #[test]
    fn depth_layer_view_maps_every_depth_layer() {
        let scene = crate::scene::description::default_scene().expect("default scene");
        let plan = super::plan(&scene);
        let opaque = plan.layers.len() as u32;
        assert!(plan.transparent_layers > 0, "the default scene has transparent layers to check");
        for layer in 0..opaque {
            assert_eq!(plan.depth_layer_view(layer), plan.layers.get(layer as usize));
        }
        for t in 0..plan.transparent_layers {
            let view = plan.depth_layer_view(opaque + t).expect("every transparent-depth layer has a view");
            assert_eq!(view.transparent, Some(t));
        }
        assert_eq!(plan.depth_layer_view(plan.depth_layers()), None);
        assert_eq!(plan.depth_layer_view(u32::MAX), None);
    }

    // If this fails, a transparent receiver reads a transmittance layer that is not its own or
    // composes the wrong casters: six panes in a row under a spot light give the five after the
    // nearest, in light order, the first MAX_RECEIVERS of them a layer each after the views'
    // own transmittance layers (distinct, counted in the plan's bytes), the sixth none.
    #[test]
    fn receivers_are_the_casters_after_the_nearest_in_light_order() {
        use crate::render::bounds::SceneBounds;
        let mut scene = crate::scene::description::default_scene().expect("default scene");
        let glass = scene.materials.iter().position(|m| m.is_transparent()).expect("a transparent material");
        scene.objects.retain(|o| !scene.materials[o.material].is_transparent());
        scene.lights.truncate(1);
        scene.lights[0].kind = crate::scene::LightKind::Spot {
            position: glam::Vec3::new(0.0, 8.0, 0.0),
            direction: glam::Vec3::NEG_Y,
            inner_deg: 30.0,
            outer_deg: 40.0,
        };
        scene.lights[0].cast_shadows = true;
        let mesh = scene.objects[0].mesh;
        // Listed far to near, so the order is the light's and not the file's.
        for k in 0..6 {
            scene.objects.push(crate::scene::Object {
                name: format!("pane {k}"),
                mesh,
                transform: glam::Mat4::from_translation(glam::Vec3::new(0.0, 1.0 + k as f32, 0.0))
                    * glam::Mat4::from_scale(glam::Vec3::new(1.0, 0.02, 1.0)),
                material: glass,
                casts_shadows: true,
            });
        }
        let first = scene.objects.len() - 6;
        let plan = super::plan(&scene);
        let layer = plan.layers.iter().find(|l| l.transparent.is_some()).expect("the spot sees the panes");
        let receivers: Vec<usize> = layer.receivers.iter().map(|r| r.0).collect();
        // Nearest the light: pane 5 (y = 6); the receivers are panes 4, 3, 2, 1; pane 0 none.
        assert_eq!(receivers, (first + 1..first + 5).rev().collect::<Vec<_>>());
        let t: Vec<u32> = layer.receivers.iter().map(|r| r.1).collect();
        assert_eq!(t, (plan.transparent_layers..plan.transparent_layers + 4).collect::<Vec<_>>());
        assert_eq!(plan.receiver_layers, 4);
        let bounds = SceneBounds::new(&scene).objects;
        let order: Vec<usize> = super::light_order(&scene, &bounds, &layer.view).iter().map(|o| o.1).collect();
        assert_eq!(order, (first..first + 6).rev().collect::<Vec<_>>());
        let mut without = plan.clone();
        without.receiver_layers = 0;
        let texels = u64::from(plan.resolution).pow(2);
        assert_eq!(plan.bytes() - without.bytes(), 4 * texels * 8, "receiver layers are RGBA16F, counted");
    }
}
