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

use glam::{DVec2, Vec2, Vec3};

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

/// A shadow caster: its world box, the corners of its mesh's box in the world (`oriented`), its
/// mesh's vertices in the world (`points`; empty for a mesh of more than `bounds::HULL_VERTICES`),
/// whether it is transparent, and the world plane (unit normal, offset) it lies on if its mesh is
/// planar.
#[derive(Clone, Copy, Debug)]
pub struct Caster<'a> {
    pub object: usize,
    pub bounds: Aabb,
    pub corners: [Vec3; 8],
    pub points: &'a [Vec3],
    pub transparent: bool,
    pub plane: Option<(Vec3, f32)>,
}

/// An opaque draw: its object, world box, the corners of its mesh (or chunk) box in the world
/// (`oriented`), and whether its object is planar (cannot shadow itself).
#[derive(Clone, Copy, Debug)]
pub struct Receiver {
    pub object: usize,
    pub bounds: Aabb,
    pub corners: [Vec3; 8],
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

/// The planning work one frame may spend on receiver tiers, in steps: a receiver or caster seen
/// in a view, a caster's entry in a view's grid, a caster gathered for a receiver (before the
/// tests that follow). A view that does not fit what is left of it is not tested this frame
/// (every receiver takes its highest tier there, `TierCache::tiers`) and is tried again the next;
/// one that does not fit a whole frame's is never tested. So the planning work per frame stays
/// bounded (not timed: the shipped scenes and the scale series stay below it).
pub const MAX_TESTS: usize = 4_000_000;

/// The slack of test (2), in filter reaches: a receiver plane at `BIAS_CLAMP_DEGREES` to the light
/// moves this many texels of depth per texel across the kernel.
fn slack() -> f32 {
    BIAS_CLAMP_DEGREES.to_radians().tan()
}

/// The corners of `b` in the world through `transform` (a mesh-space box): a parallelepiped,
/// corner `i` at the `i & 1`, `i & 2`, `i & 4` ends of its three edge directions, as
/// `Aabb::corners` orders them. It holds the transformed mesh (an affine map keeps it inside
/// the map of its box) and, for a rotated object, far less else than its world box: a thin pane
/// turned 37° has a world box 30 times its own volume.
pub fn oriented(b: &Aabb, transform: glam::Mat4) -> [Vec3; 8] {
    if b.is_empty() {
        return b.corners();
    }
    b.corners().map(|c| transform.transform_point3(c))
}

/// Points on a convex hull at most: a box's 8 corners, the 12 points where its edges cross a
/// perspective view's clipping plane, and 4 more from cutting it to the `SEEN_LIMIT` square.
const HULL_POINTS: usize = 24;

/// A box seen from a light view: the rectangle in normalised device coordinates of its part in
/// front of a perspective view's eye (clamped to `SEEN_LIMIT`: a point just in front of the eye
/// projects arbitrarily far out, and no lookup reads beyond the view's edge by more than its
/// reach), and that part's range of distances along the view axis. Also, where `hull_of` finds
/// one, the convex hull of its projection cut to the `SEEN_LIMIT` square (`hull`,
/// counter-clockwise, `hull_len` points; 0 for none): two hulls apart mean no ray from the light
/// that a lookup in the view follows meets both.
#[derive(Clone, Copy, Debug)]
struct Seen {
    lo: Vec2,
    hi: Vec2,
    near: f32,
    far: f32,
    hull: [Vec2; HULL_POINTS],
    hull_len: usize,
    /// A caster mesh's outline from its vertices (`seen_points`), `outline_len` points (0: none).
    outline: [Vec2; HULL_POINTS],
    outline_len: usize,
}

/// The convex hull of `points` (Andrew's monotone chain), counter-clockwise, written into `out`;
/// returns how many points it has (collinear points dropped, so 1 or 2 for a degenerate set).
fn convex_hull(points: &mut [DVec2], out: &mut [DVec2; HULL_POINTS]) -> usize {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut chain = [DVec2::ZERO; 2 * HULL_POINTS];
    let mut k = 0;
    for &p in points.iter() {
        while k >= 2 && cross(chain[k - 2], chain[k - 1], p) <= 0.0 {
            k -= 1;
        }
        chain[k] = p;
        k += 1;
    }
    let lower = k + 1;
    for &p in points.iter().rev().skip(1) {
        while k >= lower && cross(chain[k - 2], chain[k - 1], p) <= 0.0 {
            k -= 1;
        }
        chain[k] = p;
        k += 1;
    }
    // The last point repeats the first (for more than one point).
    let n = if points.len() > 1 { k - 1 } else { k };
    let n = n.min(HULL_POINTS);
    out[..n].copy_from_slice(&chain[..n]);
    n
}

/// `polygon` (convex, `n` points) cut to the square of half-side `limit` (Sutherland–Hodgman, one
/// side at a time); returns the points left.
fn clip_to_square(polygon: &mut [DVec2; HULL_POINTS], mut n: usize, limit: f64) -> usize {
    for (axis, sign) in [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)] {
        // Inside: sign · coordinate ≤ limit.
        let inside = |p: DVec2| sign * p[axis] <= limit;
        let mut out = [DVec2::ZERO; HULL_POINTS];
        let mut m = 0;
        for i in 0..n {
            let (a, b) = (polygon[i], polygon[(i + 1) % n]);
            if inside(a) && m < HULL_POINTS {
                out[m] = a;
                m += 1;
            }
            if inside(a) != inside(b) && m < HULL_POINTS {
                let t = (sign * limit - a[axis]) / (b[axis] - a[axis]);
                out[m] = a + (b - a) * t;
                m += 1;
            }
        }
        *polygon = out;
        n = m;
    }
    n
}

/// The convex hull of the projection of the solid with clip-space corners `clip` (as
/// `Aabb::corners` orders them), cut to the `SEEN_LIMIT` square, or none (0 points): in a
/// perspective view the solid is cut at w = `cut` (the view's near distance), and a solid within
/// `cut`·√(1 + 2·SEEN_LIMIT²) of the eye, whose part before the cut may project into the square
/// (the shadow pass clamps depth, so that part is drawn), has none; so has a corner that is not a
/// number. `eye_distance`: the solid's box's distance from the view's eye.
fn hull_of(
    clip: &[glam::Vec4; 8],
    perspective: bool,
    cut: f32,
    eye_distance: f32,
    out: &mut [DVec2; HULL_POINTS],
) -> usize {
    let cut = f64::from(cut);
    let limit = f64::from(SEEN_LIMIT);
    if perspective && f64::from(eye_distance) <= cut * (1.0 + 2.0 * limit * limit).sqrt() * 1.01 {
        return 0;
    }
    let c = clip.map(|c| c.as_dvec4());
    if c.iter().any(|c| !c.is_finite()) {
        return 0;
    }
    let mut points = [DVec2::ZERO; 2 * HULL_POINTS];
    let mut count = 0;
    let mut add = |p: glam::DVec4| {
        let w = if perspective { p.w } else { 1.0 };
        points[count] = DVec2::new(p.x, p.y) / w;
        count += 1;
    };
    for (i, &ci) in c.iter().enumerate() {
        if !perspective || ci.w >= cut {
            add(ci);
        }
        if !perspective {
            continue;
        }
        for bit in [1, 2, 4] {
            let j = i | bit;
            let cj = c[j];
            if j == i || (ci.w >= cut) == (cj.w >= cut) {
                continue;
            }
            add(ci + (cj - ci) * ((cut - ci.w) / (cj.w - ci.w)));
        }
    }
    if count == 0 {
        return 0;
    }
    let mut hull = [DVec2::ZERO; HULL_POINTS];
    let n = convex_hull(&mut points[..count], &mut hull);
    if n == 0 {
        return 0;
    }
    let n = clip_to_square(&mut hull, n, limit);
    *out = hull;
    n
}

/// Whether caster `a`'s hull, or its outline, and receiver `b`'s hull, one widened by a square of
/// half-side `e` (the rectangles' margin), are apart (`polygons_apart`): each holds the caster's
/// projection, the box's hull more tightly for a box-like mesh, the outline for a round one.
fn hulls_apart(a: &Seen, b: &Seen, e: f32) -> bool {
    let hb = &b.hull[..b.hull_len];
    polygons_apart(&a.hull[..a.hull_len], hb, e) || polygons_apart(&a.outline[..a.outline_len], hb, e)
}

/// Whether convex polygons `ha` and `hb`, one widened by a square of half-side `e`, are apart
/// along one of their edges' normals (the separating-axis test; the square's own axes are the
/// rectangles' test). Only where both have points; otherwise not apart.
fn polygons_apart(ha: &[Vec2], hb: &[Vec2], e: f32) -> bool {
    if ha.is_empty() || hb.is_empty() {
        return false;
    }
    let apart_along = |n: Vec2| {
        let (mut a_lo, mut a_hi) = (f32::MAX, f32::MIN);
        for p in ha {
            let d = n.dot(*p);
            a_lo = a_lo.min(d);
            a_hi = a_hi.max(d);
        }
        let (mut b_lo, mut b_hi) = (f32::MAX, f32::MIN);
        for p in hb {
            let d = n.dot(*p);
            b_lo = b_lo.min(d);
            b_hi = b_hi.max(d);
        }
        let m = e * (n.x.abs() + n.y.abs());
        a_hi + m < b_lo || b_hi + m < a_lo
    };
    [ha, hb].into_iter().any(|h| {
        let n = h.len();
        (0..if n > 1 { n } else { 0 }).any(|i| {
            let normal = (h[(i + 1) % n] - h[i]).perp();
            normal != Vec2::ZERO && apart_along(normal)
        })
    })
}

/// Farther out than this in normalised device coordinates is as good as infinitely far: a
/// filter's reach is a small share of the view.
const SEEN_LIMIT: f32 = 8.0;

/// `None` where no part of the box (`corners`, as `Aabb::corners` orders them, or `oriented`'s)
/// is in front of the view's eye. The hull only `with_hull` (a receiver's is needed only where
/// its rectangle meets a caster's, and a frame decides every receiver in every view).
fn seen(view: &LightView, world: &[Vec3; 8], with_hull: bool) -> Option<Seen> {
    let perspective = matches!(view.projection, Projection::Perspective { .. });
    let corners = world.map(|c| (view.view_proj * c.extend(1.0), -view.view.transform_point3(c).z));
    // In front of the eye: w above a sliver of the near distance (w is the view-axis distance).
    let w_min = 1e-4 * view.near.max(1e-30);
    let mut s = Seen {
        lo: Vec2::splat(f32::MAX),
        hi: Vec2::splat(f32::MIN),
        near: f32::MAX,
        far: f32::MIN,
        hull: [Vec2::ZERO; HULL_POINTS],
        hull_len: 0,
        outline: [Vec2::ZERO; HULL_POINTS],
        outline_len: 0,
    };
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
    if with_hull && s.near <= s.far {
        // A perspective view's origin is its eye (the light); the distance matters only there.
        let around = Aabb::union_of(&world.map(|c| Aabb::new(c, c)));
        let clip = corners.map(|(c, _)| c);
        let mut hull = [DVec2::ZERO; HULL_POINTS];
        s.hull_len = hull_of(&clip, perspective, view.near, around.distance_to(view.origin), &mut hull);
        for (h, d) in s.hull.iter_mut().zip(hull) {
            *h = d.as_vec2();
        }
    }
    (s.near <= s.far).then_some(s)
}

/// Directions of the polygon around a mesh's projected vertices (`seen_points`): a regular
/// 16-gon around a disc has 1.3 % more area than the disc.
const OUTLINE_SIDES: usize = 16;

/// `boxed` (a solid's `seen` from its box) narrowed to its mesh's vertices `points` where it has
/// them and every one is at least the view's near distance in front of the eye: the projection of
/// a mesh wholly in front of the eye is inside the hull of its vertices' projections, and so
/// inside the polygon of that hull's supporting lines in `OUTLINE_SIDES` directions, which stands
/// in for it (a round caster is then its own outline rather than its box's: a sphere's box
/// projects to a hexagon half as large again as the sphere's disc). Otherwise `boxed` as it is.
fn seen_points(view: &LightView, points: &[Vec3], boxed: Seen) -> Seen {
    if points.is_empty() {
        return boxed;
    }
    let perspective = matches!(view.projection, Projection::Perspective { .. });
    let normals: [DVec2; OUTLINE_SIDES] =
        std::array::from_fn(|k| DVec2::from_angle(std::f64::consts::TAU * k as f64 / OUTLINE_SIDES as f64));
    let mut support = [f64::MIN; OUTLINE_SIDES];
    let mut s = Seen { lo: Vec2::splat(f32::MAX), hi: Vec2::splat(f32::MIN), near: f32::MAX, far: f32::MIN, ..boxed };
    for p in points {
        let clip = view.view_proj * p.extend(1.0);
        // Also a w that is not a number.
        if perspective && clip.w.partial_cmp(&view.near).is_none_or(|o| o == std::cmp::Ordering::Less) {
            return boxed;
        }
        let w = if perspective { f64::from(clip.w) } else { 1.0 };
        let ndc = DVec2::new(f64::from(clip.x), f64::from(clip.y)) / w;
        if !ndc.is_finite() {
            return boxed;
        }
        for (h, n) in support.iter_mut().zip(&normals) {
            *h = h.max(n.dot(ndc));
        }
        let kept = ndc.as_vec2().clamp(Vec2::splat(-SEEN_LIMIT), Vec2::splat(SEEN_LIMIT));
        s.lo = s.lo.min(kept);
        s.hi = s.hi.max(kept);
        let d = -view.view.transform_point3(*p).z;
        s.near = s.near.min(d);
        s.far = s.far.max(d);
    }
    // Corner k: where the supporting lines of directions k and k + 1 meet.
    let mut outline = [DVec2::ZERO; HULL_POINTS];
    for k in 0..OUTLINE_SIDES {
        let (a, b) = (normals[k], normals[(k + 1) % OUTLINE_SIDES]);
        let (h1, h2) = (support[k], support[(k + 1) % OUTLINE_SIDES]);
        let det = a.perp_dot(b);
        outline[k] = DVec2::new(h1 * b.y - h2 * a.y, a.x * h2 - b.x * h1) / det;
    }
    let n = clip_to_square(&mut outline, OUTLINE_SIDES, f64::from(SEEN_LIMIT));
    s.outline_len = n;
    for (h, d) in s.outline.iter_mut().zip(outline) {
        *h = d.as_vec2();
    }
    s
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

/// Cells per side of a view's caster grid (`CasterGrid`) at most: 4096 cells.
const GRID_CELLS: usize = 64;

/// The casters seen in one light view, binned by their rectangles on a square grid over the
/// view's [-1, 1]² (a rectangle past an edge goes in the edge's cells): a receiver tests only the
/// casters in the cells its widened rectangle meets. The cell of a coordinate is monotone in it,
/// so two rectangles that meet share a cell, and a caster left out could not pass test (1).
/// A caster whose rectangle spans more cells than this is kept in one list every receiver
/// gathers (`CasterGrid::wide`): a floor, or stacked panes, in every cell would make each
/// gather, and the grid, as large as the cells times the casters.
const WIDE_CELLS: usize = 16;

struct CasterGrid {
    side: usize,
    cells: Vec<Vec<u32>>,
    wide: Vec<u32>,
    /// Entries in `cells` and `wide`: the work of building it.
    entries: usize,
}

impl CasterGrid {
    fn new(seen: &[Option<(Seen, f32)>]) -> Self {
        let count = seen.iter().flatten().count();
        let side = ((count as f64).sqrt() as usize).clamp(1, GRID_CELLS);
        let mut grid = Self { side, cells: vec![Vec::new(); side * side], wide: Vec::new(), entries: 0 };
        for (i, s) in seen.iter().enumerate() {
            if let Some((s, _)) = s {
                let ((x0, x1), (y0, y1)) = grid.span(s.lo, s.hi);
                if (x1 - x0 + 1) * (y1 - y0 + 1) > WIDE_CELLS {
                    grid.wide.push(i as u32);
                    grid.entries += 1;
                    continue;
                }
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        grid.cells[y * side + x].push(i as u32);
                        grid.entries += 1;
                    }
                }
            }
        }
        grid
    }

    /// The cells from `lo` to `hi` on each axis (a coordinate that is not a number: cell 0).
    fn span(&self, lo: Vec2, hi: Vec2) -> ((usize, usize), (usize, usize)) {
        let cell = |v: f32| (((v + 1.0) * 0.5 * self.side as f32).floor().max(0.0) as usize).min(self.side - 1);
        ((cell(lo.x), cell(hi.x).max(cell(lo.x))), (cell(lo.y), cell(hi.y).max(cell(lo.y))))
    }

    /// The casters in the cells from `lo` to `hi` and the wide ones, each once, in their order;
    /// returns how many entries it gathered (its work, before the duplicates went).
    fn near(&self, lo: Vec2, hi: Vec2, out: &mut Vec<u32>) -> usize {
        out.clear();
        out.extend_from_slice(&self.wide);
        let ((x0, x1), (y0, y1)) = self.span(lo, hi);
        for y in y0..=y1 {
            for x in x0..=x1 {
                out.extend_from_slice(&self.cells[y * self.side + x]);
            }
        }
        let gathered = out.len();
        out.sort_unstable();
        out.dedup();
        gathered
    }
}

/// Raise each receiver's tier in `slot` to its tier in one view (`view_tiers`' order).
fn raise(out: &mut [SlotTiers], slot: usize, view: &[Tier]) {
    let slot = slot.min(SLOTS - 1);
    for (o, &t) in out.iter_mut().zip(view) {
        o.0[slot] = o.0[slot].max(t);
    }
}

/// The highest tier a receiver can take in one view: `Transmitted` only where the view has a
/// transparent-depth layer and a caster is transparent.
fn view_top(tv: &TierView<'_>, casters: &[Caster<'_>]) -> Tier {
    if tv.transparent && casters.iter().any(|c| c.transparent) { Tier::Transmitted } else { Tier::Opaque }
}

/// Each receiver's tier from one light view (the least code its lookups in that view need) and
/// the steps that took (`MAX_TESTS`), or `None` where it would take more than `budget` steps.
fn view_tiers(
    tv: &TierView<'_>,
    casters: &[Caster<'_>],
    receivers: &[Receiver],
    budget: usize,
) -> Option<(Vec<Tier>, usize)> {
    let mut tests = receivers.len().saturating_add(casters.len());
    if tests > budget {
        return None;
    }
    let top = view_top(tv, casters);
    let mut out = vec![Tier::Unshadowed; receivers.len()];
    let mut near = Vec::new();
    let view = tv.view;
    let cast: Vec<Option<(Seen, f32)>> = casters
        .iter()
        .map(|c| {
            Some((
                seen(view, &c.corners, true).map(|s| seen_points(view, c.points, s))?,
                c.plane.map_or(0.0, |p| light_side(view, p)),
            ))
        })
        .collect();
    let grid = CasterGrid::new(&cast);
    tests += grid.entries;
    if tests > budget {
        return None;
    }
    let e = 2.0 * tv.reach_texels / tv.size.max(1) as f32;
    for (r, tier) in receivers.iter().zip(out.iter_mut()) {
        if r.bounds.is_empty() {
            continue;
        }
        let Some(mut rs) = seen(view, &r.corners, false) else { continue };
        let mut hulled = false;
        // Beyond the far plane a lookup reads lit (S12); outside the view it takes none here.
        let outside = rs.hi.x + e < -1.0 || rs.lo.x - e > 1.0 || rs.hi.y + e < -1.0 || rs.lo.y - e > 1.0;
        if rs.near > view.far || outside {
            continue;
        }
        let margin = slack() * tv.reach_texels * view.texel_world(rs.far.max(view.near), tv.size.max(1));
        tests += grid.near(rs.lo - e, rs.hi + e, &mut near);
        if tests > budget {
            return None;
        }
        for (c, (cs, side)) in near.iter().filter_map(|&i| Some((&casters[i as usize], cast[i as usize].as_ref()?))) {
            let needs = if c.transparent { Tier::Transmitted } else { Tier::Opaque };
            if needs <= *tier || c.bounds.is_empty() || (c.transparent && !tv.transparent) {
                continue;
            }
            if c.object == r.object && r.planar {
                continue;
            }
            let overlaps =
                cs.lo.x <= rs.hi.x + e && cs.hi.x >= rs.lo.x - e && cs.lo.y <= rs.hi.y + e && cs.hi.y >= rs.lo.y - e;
            if !overlaps || cs.near >= rs.far + margin {
                continue;
            }
            if let Some((n, d)) = c.plane
                && *side != 0.0
                && r.corners.iter().all(|x| side * (n.dot(*x) - d) > margin)
            {
                // Wholly on the light's side of a planar caster.
                continue;
            }
            if !hulled {
                rs = seen(view, &r.corners, true).unwrap_or(rs);
                hulled = true;
            }
            if hulls_apart(cs, &rs, e) {
                continue;
            }
            *tier = needs;
            if *tier == top {
                break;
            }
        }
    }
    Some((out, tests))
}

/// What a view's tiers depend on besides the scene's casters and receivers, which do not change
/// for a renderer (objects do not move): the view, its layer's side, the filter's reach and
/// whether it has a transparent-depth layer.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ViewKey {
    view: LightView,
    size: u32,
    reach_texels: f32,
    transparent: bool,
}

impl ViewKey {
    fn of(tv: &TierView<'_>) -> Self {
        Self { view: *tv.view, size: tv.size, reach_texels: tv.reach_texels, transparent: tv.transparent }
    }
}

/// The receiver tiers of every light view a frame shaded, kept while the view is unchanged: a
/// static scene's point and spot views, and a directional view between its whole-step refits,
/// decide their tiers once, not every frame. They are kept for every possible receiver (each
/// opaque draw's object or chunk, seen or not), so a moving camera changes no view's tiers; a
/// frame only gathers its drawn receivers' tiers from its views. A view with too many tests to
/// run keeps `None`: each receiver takes that view's highest tier.
#[derive(Default)]
pub struct TierCache {
    views: Vec<(ViewKey, Option<Vec<Tier>>)>,
}

impl TierCache {
    /// Forget every view's tiers (the shadow settings or the skips changed).
    pub fn clear(&mut self) {
        self.views.clear();
    }

    /// Each of `receivers`' tiers in each slot from `views` (testing the views not kept, within
    /// one frame's `MAX_TESTS` steps, and dropping those the frame does not have), and whether
    /// every view was tested. A view past what is left of the frame's steps takes its highest
    /// tier and is tried again next frame; one past a whole frame's keeps that (`None`).
    /// `receivers` must be the same list on every call.
    pub fn tiers(
        &mut self,
        views: &[TierView<'_>],
        casters: &[Caster<'_>],
        receivers: &[Receiver],
    ) -> (Vec<SlotTiers>, bool) {
        let mut kept = std::mem::take(&mut self.views);
        let mut out = vec![SlotTiers::UNSHADOWED; receivers.len()];
        let mut tested = true;
        let mut left = MAX_TESTS;
        for tv in views {
            let key = ViewKey::of(tv);
            let entry = match kept.iter().position(|(k, _)| *k == key) {
                Some(i) => Some(kept.swap_remove(i)),
                None => match view_tiers(tv, casters, receivers, left) {
                    Some((t, steps)) => {
                        left -= steps;
                        Some((key, Some(t)))
                    }
                    // Too many for any frame: kept as such. Else left for a later frame.
                    None if left == MAX_TESTS => Some((key, None)),
                    None => None,
                },
            };
            match entry.as_ref().and_then(|e| e.1.as_ref()) {
                Some(t) => raise(&mut out, tv.slot, t),
                None => {
                    tested = false;
                    let (top, slot) = (view_top(tv, casters), tv.slot.min(SLOTS - 1));
                    out.iter_mut().for_each(|o| o.0[slot] = o.0[slot].max(top));
                }
            }
            self.views.extend(entry);
        }
        (out, tested)
    }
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

    /// Every receiver's tier in each light slot from every view, or `None` where some view has
    /// more than `MAX_TESTS` steps (`view_tiers`): what `TierCache::tiers` gives in one frame
    /// from an empty cache.
    fn tiers(views: &[TierView<'_>], casters: &[Caster<'_>], receivers: &[Receiver]) -> Option<Vec<SlotTiers>> {
        let mut out = vec![SlotTiers::UNSHADOWED; receivers.len()];
        for tv in views {
            raise(&mut out, tv.slot, &view_tiers(tv, casters, receivers, MAX_TESTS)?.0);
        }
        Some(out)
    }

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

    /// A receiver or caster whose mesh box is its world box.
    fn receiver(object: usize, bounds: Aabb, planar: bool) -> Receiver {
        Receiver { object, bounds, corners: bounds.corners(), planar }
    }

    fn caster(object: usize, bounds: Aabb, transparent: bool, plane: Option<(Vec3, f32)>) -> Caster<'static> {
        Caster { object, bounds, corners: bounds.corners(), points: &[], transparent, plane }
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
            caster(0, Aabb::new(Vec3::new(-10.0, 0.0, -10.0), Vec3::new(10.0, 0.0, 10.0)), false, floor_plane),
            caster(1, cube_at(Vec3::new(0.0, 0.5, 0.0), 0.5), false, None),
        ];
        let receivers = [
            // Under the cube, beside it (in its shadow's reach: the light is 4 m above a 1 m cube),
            // far from it, the cube itself.
            receiver(0, floor_chunk(0.0, 0.0), true),
            receiver(0, floor_chunk(1.0, 0.0), true),
            receiver(0, floor_chunk(3.0, 3.0), true),
            Receiver { object: 1, bounds: casters[1].bounds, corners: casters[1].corners, planar: false },
        ];
        let t = tiers(&views, &casters, &receivers).unwrap();
        assert_eq!(slot0(t.clone()), [Tier::Opaque, Tier::Opaque, Tier::Unshadowed, Tier::Opaque]);
        assert!(t.iter().all(|s| s.0[1..].iter().all(|&o| o == Tier::Unshadowed)), "no view in the other slots");
        // A floor 1 m lower, under the floor caster, is in its shadow.
        let below = [receiver(2, floor_chunk(3.0, 3.0).union(cube_at(Vec3::new(3.0, -1.0, 3.0), 0.1)), true)];
        assert_eq!(slot0(tiers(&views, &casters, &below).unwrap()), [Tier::Opaque]);
    }

    // If this fails, a transparent caster's coloured shadow is lost (its receivers drawn without
    // the transparent layer), or the transparent layer is paid for where it cannot tint.
    #[test]
    fn transparent_casters_need_the_transparent_layer_only_where_they_reach() {
        let view = down_from(Vec3::new(0.0, 4.0, 0.0));
        let pane = caster(1, Aabb::new(Vec3::new(-0.4, 1.0, -0.05), Vec3::new(0.4, 2.0, 0.05)), true, None);
        let receivers = [receiver(0, floor_chunk(0.0, 0.0), true), receiver(0, floor_chunk(3.0, 3.0), true)];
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
        let shelf = receiver(0, Aabb::new(Vec3::new(-1.0, 3.0, -1.0), Vec3::new(1.0, 3.0, 1.0)), true);
        let deep = caster(1, cube_at(Vec3::new(0.0, 0.5, 0.0), 0.5), false, None);
        assert_eq!(slot0(tiers(&views, &[deep], &[shelf]).unwrap()), [Tier::Unshadowed]);
        let just_behind = Caster {
            bounds: cube_at(Vec3::new(0.0, 2.99, 0.0), 0.005),
            corners: cube_at(Vec3::new(0.0, 2.99, 0.0), 0.005).corners(),
            ..deep
        };
        assert_eq!(slot0(tiers(&views, &[just_behind], &[shelf]).unwrap()), [Tier::Opaque]);
    }

    // If this fails, a turned caster is taken to shadow what its world box covers rather than
    // what it covers (a pane turned 45° over a floor: its box's rectangle holds both diagonals,
    // the pane one of them), or what it does shadow is missed.
    #[test]
    fn a_turned_pane_shadows_only_along_its_own_diagonal() {
        let view = down_from(Vec3::new(0.0, 4.0, 0.0));
        let views = [TierView { view: &view, size: 1024, reach_texels: 6.5, transparent: true, slot: 0 }];
        let turn = Mat4::from_rotation_translation(
            glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_4),
            Vec3::new(0.0, 1.5, 0.0),
        );
        let corners = oriented(&Aabb::new(Vec3::new(-1.0, -0.5, -0.025), Vec3::new(1.0, 0.5, 0.025)), turn);
        let bounds = Aabb::union_of(&corners.map(|c| Aabb::new(c, c)));
        let pane = Caster { object: 1, bounds, corners, points: &[], transparent: true, plane: None };
        // The pane's local x runs along (1, 0, -1): under it, and across the other diagonal.
        let chunk = |x: f32, z: f32| {
            let b = Aabb::new(Vec3::new(x - 0.125, 0.0, z - 0.125), Vec3::new(x + 0.125, 0.0, z + 0.125));
            Receiver { object: 0, bounds: b, corners: b.corners(), planar: true }
        };
        let receivers = [chunk(1.0, -1.0), chunk(1.0, 1.0), chunk(-1.0, -1.0)];
        assert_eq!(
            slot0(tiers(&views, &[pane], &receivers).unwrap()),
            [Tier::Transmitted, Tier::Unshadowed, Tier::Unshadowed]
        );
        // With only its world box, all three are in its reach.
        let boxed = Caster { corners: bounds.corners(), ..pane };
        assert_eq!(slot0(tiers(&views, &[boxed], &receivers).unwrap()), [Tier::Transmitted; 3]);
    }

    // If this fails, a round caster's outline in a light view is its box's (no gain) or misses
    // part of it (a shadow lost): a sphere of vertices 2 m below a light.
    #[test]
    fn a_sphere_of_vertices_is_outlined_by_its_own_disc() {
        let view = down_from(Vec3::new(0.0, 4.0, 0.0));
        let centre = Vec3::new(0.5, 2.0, 0.0);
        let points: Vec<Vec3> = (0..400)
            .map(|i| {
                let (t, p) = (i as f32 * 2.399_963, (i as f32 + 0.5) / 400.0);
                let z = 1.0 - 2.0 * p;
                let r = (1.0 - z * z).sqrt();
                centre + 0.5 * Vec3::new(r * t.cos(), z, r * t.sin())
            })
            .collect();
        let b = cube_at(centre, 0.5);
        let boxed = seen(&view, &b.corners(), true).unwrap();
        let s = seen_points(&view, &points, boxed);
        let area = |h: &[Vec2]| (0..h.len()).map(|i| h[i].perp_dot(h[(i + 1) % h.len()])).sum::<f32>() / 2.0;
        let (disc, square) = (area(&s.outline[..s.outline_len]), area(&boxed.hull[..boxed.hull_len]));
        assert!(disc < 0.85 * square, "outline {disc} against the box's {square}");
        for p in &points {
            let clip = view.view_proj * p.extend(1.0);
            let q = Vec2::new(clip.x, clip.y) / clip.w;
            let h = &s.outline[..s.outline_len];
            for i in 0..h.len() {
                let (a, b) = (h[i], h[(i + 1) % h.len()]);
                assert!((b - a).perp_dot(q - a) >= -1e-5, "{q} outside the outline");
            }
        }
    }

    proptest::proptest! {
        // If this fails, a point of a solid projects outside its hull in a light view, so a
        // receiver its shadow falls on can be drawn without the shadow code: boxes of every size
        // and turn, in front of the light, behind it, across its eye plane and around it.
        #[test]
        fn every_point_of_a_box_projects_inside_its_hull(
            centre in proptest::array::uniform3(-6.0f32..6.0),
            half in proptest::array::uniform3(0.01f32..3.0),
            axis in proptest::array::uniform3(-1.0f32..1.0),
            angle in 0.0f32..6.3,
            at in proptest::collection::vec(proptest::array::uniform3(0.0f32..1.0), 64),
        ) {
            let eye = Vec3::new(0.0, 4.0, 0.0);
            let view = down_from(eye);
            let axis = Vec3::from(axis).try_normalize().unwrap_or(Vec3::Y);
            let transform = Mat4::from_rotation_translation(glam::Quat::from_axis_angle(axis, angle), eye + Vec3::from(centre));
            let half = Vec3::from(half);
            let corners = oriented(&Aabb::new(-half, half), transform);
            let Some(s) = seen(&view, &corners, true) else { return Ok(()) };
            let hull = &s.hull[..s.hull_len];
            for u in at {
                let q = corners[0] + (corners[1] - corners[0]) * u[0] + (corners[2] - corners[0]) * u[1]
                    + (corners[4] - corners[0]) * u[2];
                let clip = view.view_proj * q.extend(1.0);
                if clip.w <= 0.0 {
                    continue;
                }
                let p = Vec2::new(clip.x, clip.y) / clip.w;
                // Where a lookup can read: the view and a margin.
                if p.abs().max_element() > 1.5 {
                    continue;
                }
                proptest::prop_assert!(p.x >= s.lo.x - 1e-4 && p.x <= s.hi.x + 1e-4 && p.y >= s.lo.y - 1e-4 && p.y <= s.hi.y + 1e-4);
                if hull.len() < 3 {
                    continue;
                }
                for i in 0..hull.len() {
                    let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
                    let side = (b - a).perp_dot(p - a);
                    proptest::prop_assert!(side >= -1e-4 * (b - a).length().max(1.0), "{p} outside the hull {hull:?}");
                }
            }
        }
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
        let cube = caster(1, cube_at(Vec3::new(0.0, 0.5, 0.0), 0.5), false, None);
        let floor = [receiver(0, floor_chunk(1.0, 0.0), true)];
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

    /// A `Seen` with no hull or outline, its rectangle to be set.
    fn seen_rect() -> Seen {
        Seen {
            lo: Vec2::ZERO,
            hi: Vec2::ZERO,
            near: 0.0,
            far: 1.0,
            hull: [Vec2::ZERO; HULL_POINTS],
            hull_len: 0,
            outline: [Vec2::ZERO; HULL_POINTS],
            outline_len: 0,
        }
    }

    // If this fails, the caster grid leaves out a caster whose rectangle meets a receiver's
    // (a shadow it casts is lost: its receiver drawn without shadow code), or it tests each
    // caster more than once.
    #[test]
    fn the_caster_grid_finds_every_caster_that_can_meet_a_rectangle() {
        // A small linear congruential generator: the test needs spread, not quality.
        let mut state = 12345u64;
        let mut next = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 33) as f32 / (1u64 << 31) as f32) * 2.5 - 1.25
        };
        // Small rectangles, some past the view's edges, and a few wider than the view, as a
        // floor is.
        let mut rect = || {
            let (centre, a, b) = (Vec2::new(next(), next()), next(), next());
            let half = if a > 1.1 { Vec2::splat(3.0) } else { Vec2::new(a.abs(), b.abs()) * 0.05 };
            (centre - half, centre + half)
        };
        let mut seen: Vec<Option<(Seen, f32)>> = Vec::new();
        for i in 0..2000 {
            let (lo, hi) = rect();
            let mut s = seen_rect();
            (s.lo, s.hi) = (lo, hi);
            seen.push((i % 7 != 0).then_some((s, 0.0)));
        }
        let grid = CasterGrid::new(&seen);
        assert_eq!(grid.side, 41, "about one caster per cell: 1714 seen");
        // The rectangles wider than the view are listed once, not in every cell.
        assert!(!grid.wide.is_empty() && grid.entries <= WIDE_CELLS * 1714, "{} entries", grid.entries);
        let mut near = Vec::new();
        for _ in 0..500 {
            let (lo, hi) = rect();
            let gathered = grid.near(lo, hi, &mut near);
            assert!(gathered >= near.len());
            let meets = |s: &Seen| s.lo.x <= hi.x && s.hi.x >= lo.x && s.lo.y <= hi.y && s.hi.y >= lo.y;
            let expected: Vec<u32> =
                (0..seen.len() as u32).filter(|&i| seen[i as usize].as_ref().is_some_and(|(s, _)| meets(s))).collect();
            let found: Vec<u32> =
                near.iter().copied().filter(|&i| meets(&seen[i as usize].as_ref().unwrap().0)).collect();
            assert_eq!(found, expected, "{lo} {hi}");
            assert!(near.windows(2).all(|w| w[0] < w[1]), "once each, in order");
            if hi.x - lo.x < 1.0 {
                assert!(near.len() < seen.len() / 10, "the grid prunes: {} of {}", near.len(), seen.len());
            }
        }
    }

    // If this fails, a frame re-tests views whose tiers it kept (the planning cost of a static
    // scene is paid every frame), keeps a view's tiers after the view changed (a moved light's
    // shadows drawn with the old receivers' tiers), or a view with too many tests gives a
    // receiver less than its highest tier.
    #[test]
    fn kept_tiers_follow_their_views() {
        let high = down_from(Vec3::new(0.0, 4.0, 0.0));
        let aside = down_from(Vec3::new(30.0, 4.0, 0.0));
        let casters = [caster(1, cube_at(Vec3::new(0.0, 0.5, 0.0), 0.5), false, None)];
        let receivers = [receiver(0, floor_chunk(0.0, 0.0), true), receiver(0, floor_chunk(6.0, 6.0), true)];
        let tv = |view| TierView { view, size: 1024, reach_texels: 6.5, transparent: false, slot: 1 };
        let mut cache = TierCache::default();
        let (t, tested) = cache.tiers(&[tv(&high)], &casters, &receivers);
        assert!(tested);
        assert_eq!(t.iter().map(|s| s.0[1]).collect::<Vec<_>>(), [Tier::Opaque, Tier::Unshadowed]);
        assert_eq!(cache.views.len(), 1);
        // Kept: the same answer, the entry not rebuilt (a marker written into it survives).
        cache.views[0].1.as_mut().unwrap()[1] = Tier::Transmitted;
        let (t, _) = cache.tiers(&[tv(&high)], &casters, &receivers);
        assert_eq!(t[1].0[1], Tier::Transmitted);
        // The light moved: tested again, and the old view dropped.
        let (t, _) = cache.tiers(&[tv(&aside)], &casters, &receivers);
        assert_eq!(t.iter().map(|s| s.0[1]).collect::<Vec<_>>(), [Tier::Unshadowed, Tier::Unshadowed]);
        assert_eq!(cache.views.len(), 1);
        // Too many tests: every receiver at the view's highest tier, and said so.
        let n = (MAX_TESTS as f64).sqrt() as usize + 1;
        let (many_casters, many) = (vec![casters[0]; n], vec![receivers[0]; n]);
        let (t, tested) = TierCache::default().tiers(&[tv(&high)], &many_casters, &many);
        assert!(!tested);
        assert!(t.iter().all(|s| s.0 == [Tier::Unshadowed, Tier::Opaque, Tier::Unshadowed, Tier::Unshadowed]));
    }

    // If this fails, one frame's planning is not bounded (two new views each take most of a
    // frame's steps, and both run in one frame), or a view left for a later frame is never
    // tested, or is kept untested.
    #[test]
    fn one_frame_tests_what_fits_and_the_next_the_rest() {
        let (a, b) = (down_from(Vec3::new(0.0, 4.0, 0.0)), down_from(Vec3::new(0.0, 5.0, 0.0)));
        let tv = |view| TierView { view, size: 1024, reach_texels: 6.5, transparent: false, slot: 0 };
        // n casters over n receivers, all meeting: n² gathered per view, most of a frame's steps.
        let n = ((MAX_TESTS as f64 * 0.6).sqrt()) as usize;
        let casters = vec![caster(1, cube_at(Vec3::new(0.0, 0.5, 0.0), 0.5), false, None); n];
        let receivers = vec![receiver(0, floor_chunk(0.0, 0.0), true); n];
        let mut cache = TierCache::default();
        let (t, tested) = cache.tiers(&[tv(&a), tv(&b)], &casters, &receivers);
        assert!(!tested, "the second view is past the first frame's steps");
        assert!(t.iter().all(|s| s.0[0] == Tier::Opaque), "untested: the highest tier");
        assert_eq!(cache.views.len(), 1, "only the first view is kept");
        let (t, tested) = cache.tiers(&[tv(&a), tv(&b)], &casters, &receivers);
        assert!(tested, "the next frame tests the second view");
        assert!(t.iter().all(|s| s.0[0] == Tier::Opaque));
        assert_eq!(cache.views.len(), 2);
    }

    // If this fails, the planning cost is unbounded on scenes of many objects.
    #[test]
    fn too_many_tests_are_not_run() {
        let view = down_from(Vec3::new(0.0, 4.0, 0.0));
        let views = [TierView { view: &view, size: 1024, reach_texels: 6.5, transparent: false, slot: 0 }];
        let caster = caster(1, cube_at(Vec3::ZERO, 0.5), false, None);
        let receiver = receiver(0, cube_at(Vec3::ONE, 0.5), false);
        let n = (MAX_TESTS as f64).sqrt() as usize + 1;
        assert!(tiers(&views, &vec![caster; n], &vec![receiver; n]).is_none());
        assert!(tiers(&views, &vec![caster; 10], &vec![receiver; 10]).is_some());
    }
}
