//! Which texels of each shadow layer a render can have written, so that re-rendering a layer
//! clears only those: the rectangle (in the layer's texels) around its casters' boxes as its view
//! projects them (`caster_rect`), and per array layer the rectangle its last render drew into
//! (`DirtyRects`). A layer is cleared in full once, when its array is made; after that, every
//! texel outside what its last render drew still holds the clear value, so clearing that
//! rectangle (and drawing the new casters, which write only inside theirs) leaves the layer as a
//! full clear would, texel for texel. On a CPU driver the full clear of every layer each frame
//! was two thirds of the peer scene's timed shadow passes (docs/PERF.md). The `layer-clears`
//! skip off makes every rectangle the whole layer.

use std::cell::RefCell;

use ash::vk;
use glam::Mat4;

use crate::render::bounds::Aabb;

/// A rectangle of texels, `lo` inclusive and `hi` exclusive, never empty.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TexelRect {
    pub lo: [u32; 2],
    pub hi: [u32; 2],
}

impl TexelRect {
    pub fn full(size: u32) -> Self {
        TexelRect { lo: [0, 0], hi: [size.max(1), size.max(1)] }
    }

    pub fn area(&self) -> u64 {
        u64::from(self.hi[0] - self.lo[0]) * u64::from(self.hi[1] - self.lo[1])
    }

    pub fn union(self, other: TexelRect) -> TexelRect {
        TexelRect {
            lo: [self.lo[0].min(other.lo[0]), self.lo[1].min(other.lo[1])],
            hi: [self.hi[0].max(other.hi[0]), self.hi[1].max(other.hi[1])],
        }
    }

    /// The clear of this rectangle on framebuffer layer `layer`.
    pub fn clear_rect(&self, layer: u32) -> vk::ClearRect {
        vk::ClearRect {
            rect: vk::Rect2D {
                offset: vk::Offset2D { x: self.lo[0] as i32, y: self.lo[1] as i32 },
                extent: vk::Extent2D { width: self.hi[0] - self.lo[0], height: self.hi[1] - self.lo[1] },
            },
            base_array_layer: layer,
            layer_count: 1,
        }
    }
}

/// Texels beyond a box's projected corners that a render may still touch: the rasteriser's
/// rounding, and the GPU's transform of the vertices against the CPU's of the box's corners
/// (the same matrices, multiplied in another order).
const MARGIN_TEXELS: f32 = 2.0;

/// The texels of a `size`² layer that view `view_proj` (world to clip, the viewport mapping ndc
/// [−1, 1] onto [0, size) on both axes) can draw `boxes` into: the rectangle around their
/// projected corners, widened by `MARGIN_TEXELS` and clipped to the layer. A box with a corner at
/// or behind the view's eye plane (w ≤ 0) does not project to a bounded rectangle: then the whole
/// layer. Where every corner is in front, each point of the box is too (w is affine), and a
/// perspective map takes segments to segments there, so the box projects inside its corners'
/// hull. `None` for no box (nothing drawn).
pub fn caster_rect<'a>(view_proj: Mat4, size: u32, boxes: impl IntoIterator<Item = &'a Aabb>) -> Option<TexelRect> {
    let side = size.max(1) as f32;
    let mut lo = [f32::MAX; 2];
    let mut hi = [f32::MIN; 2];
    let mut any = false;
    for b in boxes.into_iter().filter(|b| !b.is_empty()) {
        any = true;
        for p in b.corners() {
            let c = view_proj * p.extend(1.0);
            let in_front = c.w > 1e-6 && c.w.is_finite() && c.x.is_finite() && c.y.is_finite();
            if !in_front {
                return Some(TexelRect::full(size));
            }
            for axis in 0..2 {
                let t = (c[axis] / c.w * 0.5 + 0.5) * side;
                lo[axis] = lo[axis].min(t);
                hi[axis] = hi[axis].max(t);
            }
        }
    }
    if !any {
        return None;
    }
    let clip = |v: f32| v.clamp(0.0, side) as u32;
    let l = [clip((lo[0] - MARGIN_TEXELS).floor()), clip((lo[1] - MARGIN_TEXELS).floor())];
    let h = [clip((hi[0] + MARGIN_TEXELS).ceil()), clip((hi[1] + MARGIN_TEXELS).ceil())];
    // Wholly off the layer (a box the frustum test kept near a corner): nothing to clear later.
    if l[0] >= h[0] || l[1] >= h[1] {
        return None;
    }
    Some(TexelRect { lo: l, hi: h })
}

/// Per array layer, the rectangle its last render drew into (`None`: it holds only the clear
/// value). Interior mutability: the passes are recorded through `&Shadows`.
pub struct DirtyRects(RefCell<Vec<Option<TexelRect>>>);

impl DirtyRects {
    /// `layers` layers, each cleared in full when made.
    pub fn new(layers: usize) -> Self {
        DirtyRects(RefCell::new(vec![None; layers]))
    }

    /// Layer `layer` is about to be rendered with casters within `drawn`: returns what must be
    /// cleared first (what its last render drew), and remembers `drawn` for the next.
    pub fn replace(&self, layer: usize, drawn: Option<TexelRect>) -> Option<TexelRect> {
        let mut rects = self.0.borrow_mut();
        match rects.get_mut(layer) {
            Some(slot) => std::mem::replace(slot, drawn),
            // Not a layer of this array: clear everything the caller draws into.
            None => drawn,
        }
    }

    /// Add `rect` to layer `layer`'s (as a region that changed, for `take`).
    pub fn add(&self, layer: usize, rect: Option<TexelRect>) {
        if let (Some(slot), Some(r)) = (self.0.borrow_mut().get_mut(layer), rect) {
            *slot = Some(slot.map_or(r, |s| s.union(r)));
        }
    }

    /// Layer `layer`'s region.
    pub fn get(&self, layer: usize) -> Option<TexelRect> {
        self.0.borrow().get(layer).copied().flatten()
    }

    /// Layer `layer`'s region, leaving none.
    pub fn take(&self, layer: usize) -> Option<TexelRect> {
        self.0.borrow_mut().get_mut(layer).and_then(Option::take)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    // If this fails, a caster's texels could lie outside its rectangle and survive the next clear.
    #[test]
    fn a_box_projects_inside_its_rect() {
        let proj = Mat4::perspective_rh(std::f32::consts::FRAC_PI_2, 1.0, 0.1, 50.0);
        let view = Mat4::look_at_rh(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y);
        let vp = proj * view;
        let b = Aabb::new(Vec3::new(-1.0, -0.5, -6.0), Vec3::new(0.5, 0.5, -4.0));
        let r = caster_rect(vp, 256, [&b]).expect("a box in view");
        for k in 0..=20 {
            let t = k as f32 / 20.0;
            let p = b.lo + (b.hi - b.lo) * Vec3::new(t, 1.0 - t, (t * 7.0).fract());
            let c = vp * p.extend(1.0);
            let x = (c.x / c.w * 0.5 + 0.5) * 256.0;
            let y = (c.y / c.w * 0.5 + 0.5) * 256.0;
            assert!(x >= r.lo[0] as f32 && x <= r.hi[0] as f32 && y >= r.lo[1] as f32 && y <= r.hi[1] as f32);
        }
        // And it is a small part of the layer, which is the point.
        assert!((r.hi[0] - r.lo[0]) < 128 && (r.hi[1] - r.lo[1]) < 128, "{r:?}");
    }

    // If this fails, a caster crossing the light's eye plane would be cleared only in part.
    #[test]
    fn a_box_behind_the_eye_takes_the_whole_layer() {
        let proj = Mat4::perspective_rh(std::f32::consts::FRAC_PI_2, 1.0, 0.1, 50.0);
        let vp = proj * Mat4::look_at_rh(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y);
        let b = Aabb::new(Vec3::new(-1.0, -1.0, -3.0), Vec3::new(1.0, 1.0, 2.0));
        assert_eq!(caster_rect(vp, 100, [&b]), Some(TexelRect::full(100)));
        assert_eq!(caster_rect(vp, 100, std::iter::empty()), None);
        assert_eq!(caster_rect(vp, 100, [&Aabb::EMPTY]), None);
    }

    // If this fails, a layer would keep the previous render's casters (never cleared) or clear
    // what it never drew.
    #[test]
    fn each_render_clears_what_the_last_drew() {
        let d = DirtyRects::new(2);
        let a = TexelRect { lo: [1, 2], hi: [5, 6] };
        let b = TexelRect { lo: [0, 0], hi: [3, 3] };
        assert_eq!(d.replace(0, Some(a)), None);
        assert_eq!(d.replace(0, Some(b)), Some(a));
        assert_eq!(d.replace(0, None), Some(b));
        assert_eq!(d.replace(0, Some(a)), None);
        assert_eq!(d.replace(1, None), None);
        assert_eq!(d.replace(7, Some(a)), Some(a));
        assert_eq!(a.union(b), TexelRect { lo: [0, 0], hi: [5, 6] });
        // The changes a hierarchy build has not seen yet add up until it takes them.
        let pending = DirtyRects::new(1);
        pending.add(0, Some(a));
        pending.add(0, None);
        pending.add(0, Some(b));
        assert_eq!(pending.take(0), Some(a.union(b)));
        assert_eq!(pending.take(0), None);
    }
}
