//! Shadow receiver tiers: for each opaque draw (an object, or a chunk of a planar one, from
//! `chunks.rs`) and each light slot (`light_slots.rs`; every light in slot 0 without slots), the
//! least shadow code its fragments can need, decided on the CPU from each light view and the
//! casters' boxes, so that the opaque pass draws it with that variant of the lit shader
//! (`forward.rs`). lavapipe runs both sides of every branch, so a filter behind a test that
//! fails for every fragment still costs what running it costs; only a draw whose shader has no
//! filter is free of it. The tiers are conservative: a draw gets a lower tier only where every
//! filter tap its fragments could take would read "lit", so the image is the one the full shader
//! gives (`receiver_tiers_change_nothing` in tests/gpu_skips.rs compares the two).
//!
//! In a light view, a caster can shadow a receiver only if (1) the receiver's rectangle in the
//! view, widened by the filter's reach (its kernel, normal offset and bilinear tap), meets the
//! caster's, (2) some point of the caster is nearer the light than the receiver's farthest point,
//! with a slack for the receiver plane's extrapolation across the kernel, and (3) for a planar
//! caster, the receiver reaches to within that slack of the plane's far side. A planar receiver
//! never shadows itself; any other object may.

use glam::{Vec2, Vec3};

use super::bounds::Aabb;
use super::constants::{FILTER_HARD, FILTER_PCF, FILTER_PCSS, MAX_FILTER_RADIUS_TEXELS, POINT_LIGHT_VIEWS};
use super::gpu_types::LightShadowInfo;
use super::light_slots::{SLOTS, SlotTiers};
use super::light_views::{LightView, Projection};
use crate::render::shadow::BIAS_CLAMP_DEGREES;

/// The least shadow code a draw needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Tier {
    /// No caster can shadow any point of it: the unshadowed variant.
    Unshadowed,
    /// Only opaque casters can: the shadow variant without the transparent layer.
    Opaque,
    /// A transparent caster can too: every shadow feature the scene has.
    Transmitted,
}

impl Tier {
    pub const ALL: [Tier; 3] = [Tier::Unshadowed, Tier::Opaque, Tier::Transmitted];
}

/// One light view as the tiers see it.
#[derive(Clone, Copy, Debug)]
pub struct TierView<'a> {
    pub view: &'a LightView,
    /// Side of the layer's rendered square in texels.
    pub size: u32,
    /// How far from its centre, in texels, a lookup of this light reads: the filter's reach
    /// (`filter_reach` in shadow.glsl), the normal offset and a texel for rounding.
    pub reach_texels: f32,
    /// The view has a transparent-depth layer (transparent casters matter in it).
    pub transparent: bool,
    /// The light slot of the view's light (`light_slots.rs`), 0 for every view without slots:
    /// the tier its casters raise.
    pub slot: usize,
}

/// A shadow caster: its world box, whether it is transparent, and the world plane (unit normal,
/// offset) it lies on if its mesh is planar.
#[derive(Clone, Copy, Debug)]
pub struct Caster {
    pub object: usize,
    pub bounds: Aabb,
    pub transparent: bool,
    pub plane: Option<(Vec3, f32)>,
}

/// An opaque draw: its object, world box, and whether its object is planar (cannot shadow itself).
#[derive(Clone, Copy, Debug)]
pub struct Receiver {
    pub object: usize,
    pub bounds: Aabb,
    pub planar: bool,
}

/// The widest PCSS kernel and blocker search as a share of the layer's side (`PCSS_WIDEST` in
/// shadow.glsl, which a test below reads).
pub const PCSS_WIDEST: f32 = 0.25;

/// How far from its centre, in texels, a lookup of a light with shadow `info` reads in a layer
/// of an array of side `resolution`: `filter_reach` in shadow.glsl (the kernel's half side,
/// Poisson's radius or the widest PCSS kernel, and the bilinear tap), twice that for a cube
/// face's views (taps are rays through the receiver's tangent plane, and a face's uv stretch is
/// at most 2), plus the normal offset and a texel for rounding.
pub fn reach_texels(info: &LightShadowInfo, resolution: u32, normal_offset: f32) -> f32 {
    let filter = match info.filter {
        FILTER_HARD => 1.0,
        FILTER_PCF => (info.filter_size as i32 / 2) as f32 + 1.0,
        FILTER_PCSS => PCSS_WIDEST * resolution as f32 + 1.0,
        _ => info.filter_size.min(MAX_FILTER_RADIUS_TEXELS as f32) + 1.0,
    };
    let stretch = if info.view_count == POINT_LIGHT_VIEWS { 2.0 } else { 1.0 };
    stretch * filter + normal_offset.max(0.0) + 1.0
}

/// Above this many (receiver, caster, view) triples the tiers are not decided (every draw gets
/// the full shader, as with the skip off), so the planning work per frame stays bounded
/// (not timed: the shipped scenes stay far below it).
pub const MAX_TESTS: usize = 4_000_000;

/// The slack of test (2), in filter reaches: a receiver plane at `BIAS_CLAMP_DEGREES` to the light
/// moves this many texels of depth per texel across the kernel.
fn slack() -> f32 {
    BIAS_CLAMP_DEGREES.to_radians().tan()
}

/// A box seen from a light view: the rectangle in normalised device coordinates of its part in
/// front of a perspective view's eye (clamped to `SEEN_LIMIT`: a point just in front of the eye
/// projects arbitrarily far out, and no lookup reads beyond the view's edge by more than its
/// reach), and that part's range of distances along the view axis.
#[derive(Clone, Copy, Debug)]
struct Seen {
    lo: Vec2,
    hi: Vec2,
    near: f32,
    far: f32,
}

/// Farther out than this in normalised device coordinates is as good as infinitely far: a
/// filter's reach is a small share of the view.
const SEEN_LIMIT: f32 = 8.0;

/// `None` where no part of the box is in front of the view's eye.
fn seen(view: &LightView, b: &Aabb) -> Option<Seen> {
    let perspective = matches!(view.projection, Projection::Perspective { .. });
    let corners = b.corners().map(|c| (view.view_proj * c.extend(1.0), -view.view.transform_point3(c).z));
    // In front of the eye: w above a sliver of the near distance (w is the view-axis distance).
    let w_min = 1e-4 * view.near.max(1e-30);
    let mut s = Seen { lo: Vec2::splat(f32::MAX), hi: Vec2::splat(f32::MIN), near: f32::MAX, far: f32::MIN };
    let mut add = |clip: glam::Vec4, d: f32| {
        let ndc = Vec2::new(clip.x, clip.y) / if perspective { clip.w } else { 1.0 };
        let ndc = ndc.clamp(Vec2::splat(-SEEN_LIMIT), Vec2::splat(SEEN_LIMIT));
        s.lo = s.lo.min(ndc);
        s.hi = s.hi.max(ndc);
        s.near = s.near.min(d);
        s.far = s.far.max(d);
    };
    for (i, &(clip, d)) in corners.iter().enumerate() {
        if !perspective || clip.w >= w_min {
            add(clip, d);
        }
        if !perspective {
            continue;
        }
        // Where an edge crosses w = w_min, its point there: the box cut at the eye's plane.
        for bit in [1, 2, 4] {
            let j = i | bit;
            let (cj, dj) = corners[j];
            if j == i || (clip.w >= w_min) == (cj.w >= w_min) {
                continue;
            }
            let t = (w_min - clip.w) / (cj.w - clip.w);
            add(clip + (cj - clip) * t, d + (dj - d) * t);
        }
    }
    (s.near <= s.far).then_some(s)
}

/// Which side of a world plane the view's light is on: +1, -1, or 0 (in the plane: no side).
fn light_side(view: &LightView, (n, d): (Vec3, f32)) -> f32 {
    let inverse = view.view.inverse();
    let v = match view.projection {
        Projection::Perspective { .. } => n.dot(inverse.transform_point3(Vec3::ZERO)) - d,
        // An orthographic view looks along its -Z: the light is towards +Z.
        Projection::Orthographic { .. } => n.dot(inverse.transform_vector3(Vec3::Z)),
    };
    if v.abs() <= 1e-6 * (1.0 + d.abs()) { 0.0 } else { v.signum() }
}

/// Every receiver's tier in each light slot, or `None` where there are more than `MAX_TESTS`
/// tests to run.
pub fn tiers(views: &[TierView<'_>], casters: &[Caster], receivers: &[Receiver]) -> Option<Vec<SlotTiers>> {
    if receivers.len().saturating_mul(casters.len()).saturating_mul(views.len()) > MAX_TESTS {
        return None;
    }
    let top = if views.iter().any(|v| v.transparent) && casters.iter().any(|c| c.transparent) {
        Tier::Transmitted
    } else {
        Tier::Opaque
    };
    let mut out = vec![SlotTiers::UNSHADOWED; receivers.len()];
    for tv in views {
        let view = tv.view;
        let slot = tv.slot.min(SLOTS - 1);
        let cast: Vec<Option<(Seen, f32)>> = casters
            .iter()
            .map(|c| Some((seen(view, &c.bounds)?, c.plane.map_or(0.0, |p| light_side(view, p)))))
            .collect();
        let e = 2.0 * tv.reach_texels / tv.size.max(1) as f32;
        for (r, tiers) in receivers.iter().zip(out.iter_mut()) {
            let tier = &mut tiers.0[slot];
            if *tier == top || r.bounds.is_empty() {
                continue;
            }
            let Some(rs) = seen(view, &r.bounds) else { continue };
            // Beyond the far plane a lookup reads lit (S12); outside the view it takes none here.
            let outside = rs.hi.x + e < -1.0 || rs.lo.x - e > 1.0 || rs.hi.y + e < -1.0 || rs.lo.y - e > 1.0;
            if rs.near > view.far || outside {
                continue;
            }
            let margin = slack() * tv.reach_texels * view.texel_world(rs.far.max(view.near), tv.size.max(1));
            for (c, (cs, side)) in casters.iter().zip(&cast).filter_map(|(c, s)| Some((c, s.as_ref()?))) {
                let needs = if c.transparent { Tier::Transmitted } else { Tier::Opaque };
                if needs <= *tier || c.bounds.is_empty() || (c.transparent && !tv.transparent) {
                    continue;
                }
                if c.object == r.object && r.planar {
                    continue;
                }
                let overlaps = cs.lo.x <= rs.hi.x + e
                    && cs.hi.x >= rs.lo.x - e
                    && cs.lo.y <= rs.hi.y + e
                    && cs.hi.y >= rs.lo.y - e;
                if !overlaps || cs.near >= rs.far + margin {
                    continue;
                }
                if let Some((n, d)) = c.plane
                    && *side != 0.0
                    && r.bounds.corners().iter().all(|x| side * (n.dot(*x) - d) > margin)
                {
                    // Wholly on the light's side of a planar caster.
                    continue;
                }
                *tier = needs;
                if *tier == top {
                    break;
                }
            }
        }
    }
    Some(out)
}

/// Relative cost per fragment of each tier's shader on lavapipe, and the fragments a triangle
/// edge adds per pixel of its length (the rasteriser shades whole pixel blocks along an edge):
/// measured on the peer and default scenes (docs/PERF.md, "Receiver tiers").
pub const TIER_COST: [f32; 3] = [1.0, 2.5, 4.0];
pub const EDGE_FRAGMENTS_PER_PIXEL: f32 = 2.0;

/// Whether drawing a chunked object in `pieces` (`chunks::pieces`: each with its tier, each
/// piece's edges shaded twice, and a piece drawn as its run of chunks their inner edges too) is
/// estimated to cost less than drawing its outline whole with its highest tier, from each
/// chunk's box (`chunks`, with its tier in `tiers`) on screen (`view_proj`, an `extent` view):
/// a floor mostly in shadow gains less from its unshadowed chunks than its pieces' edges cost.
/// `slots`: the pipelines' light slots (`SlotTiers::cost`).
pub fn chunking_pays(
    (view_proj, extent): (glam::Mat4, [u32; 2]),
    chunks: &[Aabb],
    tiers: &[SlotTiers],
    pieces: &[crate::render::chunks::Piece<SlotTiers>],
    slots: u32,
) -> bool {
    let whole_tiers = SlotTiers::highest(tiers);
    // Each chunk's (area, perimeter) on screen, once.
    let rects: Vec<(f32, f32)> = chunks.iter().map(|b| screen_box(view_proj, extent, b)).collect();
    let whole: f32 = rects.iter().map(|r| r.0 * whole_tiers.cost(slots)).sum();
    let mut split = 0.0f32;
    for p in pieces {
        let cost = p.tier.cost(slots);
        let inside = rects.get(p.chunks.0..p.chunks.1).unwrap_or(&[]);
        let area: f32 = inside.iter().map(|r| r.0).sum();
        let edges: f32 = if p.region.is_some() {
            let boxes = chunks.get(p.chunks.0..p.chunks.1).unwrap_or(&[]);
            screen_box(view_proj, extent, &Aabb::union_of(boxes)).1
        } else {
            inside.iter().map(|r| r.1).sum()
        };
        split += (area + EDGE_FRAGMENTS_PER_PIXEL * edges) * cost;
    }
    split < whole
}

/// The area (pixels) and perimeter (pixels) of box `b`'s bounding rectangle on an `extent`
/// screen, clipped to it (a box reaching behind the eye covers the screen).
fn screen_box(view_proj: glam::Mat4, extent: [u32; 2], b: &Aabb) -> (f32, f32) {
    let (w, h) = (extent[0] as f32, extent[1] as f32);
    let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
    let mut behind = false;
    for c in b.corners() {
        let clip = view_proj * c.extend(1.0);
        behind |= clip.w <= 1e-6;
        let ndc = Vec2::new(clip.x, clip.y) / clip.w.max(1e-6);
        lo = lo.min(ndc);
        hi = hi.max(ndc);
    }
    let (lo, hi) = if behind {
        (Vec2::splat(-1.0), Vec2::splat(1.0))
    } else {
        (lo.max(Vec2::splat(-1.0)), hi.min(Vec2::splat(1.0)))
    };
    let size = ((hi - lo) * 0.5 * Vec2::new(w, h)).max(Vec2::ZERO);
    let area = size.x * size.y;
    let edges = if area > 0.0 { 2.0 * (size.x + size.y) } else { 0.0 };
    (area, edges)
}

/// Receivers per tier (`Tier::ALL`'s order), each counted at its highest slot's.
pub fn counts(tiers: &[SlotTiers]) -> [usize; 3] {
    let mut n = [0; 3];
    for t in tiers {
        n[t.top() as usize] += 1;
    }
    n
}

#[cfg(test)]
mod tests {
    use glam::{Mat4, Vec3};

    use super::*;
    use crate::render::light_views::perspective_reversed;

    /// Each receiver's tier in slot 0, where these tests' views put every light.
    fn slot0(t: Vec<SlotTiers>) -> Vec<Tier> {
        t.iter().map(|s| s.0[0]).collect()
    }

    /// A 90° view from `eye` looking down -Y (a point light's floor face).
    fn down_from(eye: Vec3) -> LightView {
        let view = Mat4::look_at_rh(eye, eye - Vec3::Y, Vec3::Z);
        let fov = std::f32::consts::FRAC_PI_2;
        let projection = perspective_reversed(fov, 0.05, 50.0);
        LightView {
            light: 0,
            face: 0,
            view,
            view_proj: projection * view,
            projection: Projection::Perspective { fov_rad: fov },
            near: 0.05,
            far: 50.0,
            origin: eye,
            cascade: None,
        }
    }

    fn cube_at(centre: Vec3, half: f32) -> Aabb {
        Aabb::new(centre - Vec3::splat(half), centre + Vec3::splat(half))
    }

    fn floor_chunk(x: f32, z: f32) -> Aabb {
        Aabb::new(Vec3::new(x - 0.5, 0.0, z - 0.5), Vec3::new(x + 0.5, 0.0, z + 0.5))
    }

    // If this fails, a part of the floor in a caster's shadow is drawn without shadow code (its
    // shadow vanishes), or one far from every caster still pays for the filter; or the floor is
    // taken to shadow itself, or a cube not to.
    #[test]
    fn a_light_over_a_floor_and_a_cube() {
        let view = down_from(Vec3::new(0.0, 4.0, 0.0));
        let views = [TierView { view: &view, size: 1024, reach_texels: 6.5, transparent: false, slot: 0 }];
        let floor_plane = Some((Vec3::Y, 0.0));
        let casters = [
            Caster {
                object: 0,
                bounds: Aabb::new(Vec3::new(-10.0, 0.0, -10.0), Vec3::new(10.0, 0.0, 10.0)),
                transparent: false,
                plane: floor_plane,
            },
            Caster { object: 1, bounds: cube_at(Vec3::new(0.0, 0.5, 0.0), 0.5), transparent: false, plane: None },
        ];
        let receivers = [
            // Under the cube, beside it (in its shadow's reach: the light is 4 m above a 1 m cube),
            // far from it, the cube itself.
            Receiver { object: 0, bounds: floor_chunk(0.0, 0.0), planar: true },
            Receiver { object: 0, bounds: floor_chunk(1.0, 0.0), planar: true },
            Receiver { object: 0, bounds: floor_chunk(3.0, 3.0), planar: true },
            Receiver { object: 1, bounds: casters[1].bounds, planar: false },
        ];
        let t = tiers(&views, &casters, &receivers).unwrap();
        assert_eq!(slot0(t.clone()), [Tier::Opaque, Tier::Opaque, Tier::Unshadowed, Tier::Opaque]);
        assert!(t.iter().all(|s| s.0[1..].iter().all(|&o| o == Tier::Unshadowed)), "no view in the other slots");
        // A floor 1 m lower, under the floor caster, is in its shadow.
        let below = [Receiver {
            object: 2,
            bounds: floor_chunk(3.0, 3.0).union(cube_at(Vec3::new(3.0, -1.0, 3.0), 0.1)),
            planar: true,
        }];
        assert_eq!(slot0(tiers(&views, &casters, &below).unwrap()), [Tier::Opaque]);
    }

    // If this fails, a transparent caster's coloured shadow is lost (its receivers drawn without
    // the transparent layer), or the transparent layer is paid for where it cannot tint.
    #[test]
    fn transparent_casters_need_the_transparent_layer_only_where_they_reach() {
        let view = down_from(Vec3::new(0.0, 4.0, 0.0));
        let pane = Caster {
            object: 1,
            bounds: Aabb::new(Vec3::new(-0.4, 1.0, -0.05), Vec3::new(0.4, 2.0, 0.05)),
            transparent: true,
            plane: None,
        };
        let receivers = [
            Receiver { object: 0, bounds: floor_chunk(0.0, 0.0), planar: true },
            Receiver { object: 0, bounds: floor_chunk(3.0, 3.0), planar: true },
        ];
        let with = [TierView { view: &view, size: 1024, reach_texels: 6.5, transparent: true, slot: 0 }];
        assert_eq!(slot0(tiers(&with, &[pane], &receivers).unwrap()), [Tier::Transmitted, Tier::Unshadowed]);
        // A view without a transparent layer: the pane is not in any map it reads.
        let without = [TierView { view: &view, size: 1024, reach_texels: 6.5, transparent: false, slot: 0 }];
        assert_eq!(slot0(tiers(&without, &[pane], &receivers).unwrap()), [Tier::Unshadowed, Tier::Unshadowed]);
    }

    // If this fails, a caster behind the receiver (farther from the light) is taken to shadow it,
    // or one just behind, within the receiver plane's slack, is not.
    #[test]
    fn casters_beyond_the_receiver_do_not_shadow_it() {
        let view = down_from(Vec3::new(0.0, 4.0, 0.0));
        let views = [TierView { view: &view, size: 1024, reach_texels: 6.5, transparent: false, slot: 0 }];
        let shelf = Receiver {
            object: 0,
            bounds: Aabb::new(Vec3::new(-1.0, 3.0, -1.0), Vec3::new(1.0, 3.0, 1.0)),
            planar: true,
        };
        let deep =
            Caster { object: 1, bounds: cube_at(Vec3::new(0.0, 0.5, 0.0), 0.5), transparent: false, plane: None };
        assert_eq!(slot0(tiers(&views, &[deep], &[shelf]).unwrap()), [Tier::Unshadowed]);
        let just_behind = Caster { bounds: cube_at(Vec3::new(0.0, 2.99, 0.0), 0.005), ..deep };
        assert_eq!(slot0(tiers(&views, &[just_behind], &[shelf]).unwrap()), [Tier::Opaque]);
    }

    // If this fails, the CPU's idea of how far a filter reads is not the shader's.
    #[test]
    fn the_widest_pcss_kernel_is_the_shaders() {
        let shader = include_str!("../../shaders/include/shadow.glsl");
        assert!(shader.contains(&format!("const float PCSS_WIDEST = {PCSS_WIDEST:?};")));
    }

    /// Runs of one tier, chunk by chunk (no cut tree).
    fn runs(tiers: &[SlotTiers]) -> Vec<crate::render::chunks::Piece<SlotTiers>> {
        crate::render::chunks::pieces(&[], tiers)
    }

    /// Tier `t` for the one light of a scene without slots.
    fn one(t: Tier) -> SlotTiers {
        let mut s = SlotTiers::UNSHADOWED;
        s.0[0] = t;
        s
    }

    // If this fails, one light's casters raise another light's tier (a pane in one light's view
    // costs the transparent filter for both), or a light's own casters are missed: two lights,
    // each in its slot, over a floor with a cube under the first light only.
    #[test]
    fn each_light_raises_its_own_slot() {
        let over = down_from(Vec3::new(0.0, 4.0, 0.0));
        let far = down_from(Vec3::new(30.0, 4.0, 0.0));
        let views = [
            TierView { view: &over, size: 1024, reach_texels: 6.5, transparent: false, slot: 0 },
            TierView { view: &far, size: 1024, reach_texels: 6.5, transparent: false, slot: 1 },
        ];
        let cube =
            Caster { object: 1, bounds: cube_at(Vec3::new(0.0, 0.5, 0.0), 0.5), transparent: false, plane: None };
        let floor = [Receiver { object: 0, bounds: floor_chunk(1.0, 0.0), planar: true }];
        let t = tiers(&views, &[cube], &floor).unwrap();
        assert_eq!(t[0].0, [Tier::Opaque, Tier::Unshadowed, Tier::Unshadowed, Tier::Unshadowed]);
        assert_eq!(t[0].top(), Tier::Opaque);
    }

    // If this fails, a floor far from every shadow is drawn whole with the shadow shader, or
    // one in shadow everywhere is drawn in chunks whose edges cost more than they save.
    #[test]
    fn chunks_are_drawn_apart_only_where_it_pays() {
        let view_proj = glam::Mat4::perspective_rh(1.0, 16.0 / 9.0, 0.1, 100.0)
            * Mat4::look_at_rh(Vec3::new(0.0, 4.0, 8.0), Vec3::ZERO, Vec3::Y);
        let chunks: Vec<Aabb> = (0..16).map(|k| floor_chunk((k % 4) as f32 - 1.5, (k / 4) as f32 - 1.5)).collect();
        let screen = (view_proj, [1280, 720]);
        for slots in [0, 1] {
            let mut tiers = vec![one(Tier::Unshadowed); 16];
            tiers[5] = one(Tier::Transmitted);
            assert!(chunking_pays(screen, &chunks, &tiers, &runs(&tiers), slots));
            let mut shadowed = vec![one(Tier::Transmitted); 16];
            shadowed[0] = one(Tier::Opaque);
            assert!(!chunking_pays(screen, &chunks, &shadowed, &runs(&shadowed), slots));
            let none = [one(Tier::Unshadowed); 16];
            assert!(!chunking_pays(screen, &chunks, &none, &runs(&none), slots));
        }
    }

    // If this fails, the planning cost is unbounded on scenes of many objects.
    #[test]
    fn too_many_tests_are_not_run() {
        let view = down_from(Vec3::new(0.0, 4.0, 0.0));
        let views = [TierView { view: &view, size: 1024, reach_texels: 6.5, transparent: false, slot: 0 }];
        let caster = Caster { object: 1, bounds: cube_at(Vec3::ZERO, 0.5), transparent: false, plane: None };
        let receiver = Receiver { object: 0, bounds: cube_at(Vec3::ONE, 0.5), planar: false };
        let n = (MAX_TESTS as f64).sqrt() as usize + 1;
        assert!(tiers(&views, &vec![caster; n], &vec![receiver; n]).is_none());
        assert!(tiers(&views, &vec![caster; 10], &vec![receiver; 10]).is_some());
    }
}
