//! World-space bounds: the `Aabb` type, each object's box (computed once per renderer, since it
//! walks every vertex) and what is derived from them (the scene's box and sphere). The frame
//! plan culls objects and sorts them by these boxes, the shadow plan and passes cull casters per
//! light view, and the directional light views are fitted to them.

use glam::{Mat4, Vec3, Vec4};

use crate::scene::Scene;

/// An axis-aligned box; empty (`lo > hi`) for an object without vertices, or for no objects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub lo: Vec3,
    pub hi: Vec3,
}

impl Aabb {
    /// The box around nothing: every union with it is the other box.
    pub const EMPTY: Aabb = Aabb { lo: Vec3::splat(f32::MAX), hi: Vec3::splat(f32::MIN) };

    pub fn new(lo: Vec3, hi: Vec3) -> Self {
        Aabb { lo, hi }
    }

    /// The cube of half-side `radius` around `centre` (a light's range, for culling).
    pub fn around(centre: Vec3, radius: f32) -> Self {
        Aabb { lo: centre - Vec3::splat(radius), hi: centre + Vec3::splat(radius) }
    }

    pub fn is_empty(&self) -> bool {
        self.lo.x > self.hi.x
    }

    pub fn union(self, other: Aabb) -> Aabb {
        Aabb { lo: self.lo.min(other.lo), hi: self.hi.max(other.hi) }
    }

    /// The distance from `p` to the nearest point of the box (0 inside; infinite for an empty box).
    pub fn distance_to(&self, p: Vec3) -> f32 {
        if self.is_empty() {
            return f32::INFINITY;
        }
        (self.lo - p).max(p - self.hi).max(Vec3::ZERO).length()
    }

    /// The box around `boxes` (empty for none).
    pub fn union_of(boxes: &[Aabb]) -> Aabb {
        boxes.iter().fold(Aabb::EMPTY, |a, b| a.union(*b))
    }

    pub fn centre(&self) -> Vec3 {
        (self.lo + self.hi) * 0.5
    }

    /// The sphere (centre, radius) around the box; a unit sphere at the origin for an empty box,
    /// so a light view built from it is still valid.
    pub fn sphere(&self) -> (Vec3, f32) {
        if self.is_empty() {
            return (Vec3::ZERO, 1.0);
        }
        (self.centre(), ((self.hi - self.lo) * 0.5).length().max(1e-6))
    }

    /// The eight corners.
    pub fn corners(&self) -> [Vec3; 8] {
        let (lo, hi) = (self.lo, self.hi);
        std::array::from_fn(|i| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
    }

    /// The box around this box's corners through `transform` (an object-space box in world space).
    pub fn transformed(&self, transform: Mat4) -> Aabb {
        if self.is_empty() {
            return *self;
        }
        self.corners().iter().fold(Aabb::EMPTY, |a, &p| {
            let q = transform.transform_point3(p);
            a.union(Aabb::new(q, q))
        })
    }

    /// True when the box lies entirely outside one clip plane of `view_proj` (a conservative
    /// cull: a box near a frustum corner may be kept though it is outside). An empty box is
    /// outside everything.
    pub fn outside(&self, view_proj: Mat4) -> bool {
        if self.is_empty() {
            return true;
        }
        let corners = self.corners().map(|p| view_proj * p.extend(1.0));
        let planes: [fn(Vec4) -> bool; 6] =
            [|c| c.x < -c.w, |c| c.x > c.w, |c| c.y < -c.w, |c| c.y > c.w, |c| c.z < 0.0, |c| c.z > c.w];
        planes.iter().any(|outside| corners.iter().all(|c| outside(*c)))
    }
}

/// World-space box of object `i`: its mesh's vertices through its transform.
pub fn object_aabb(scene: &Scene, i: usize) -> Aabb {
    let o = &scene.objects[i];
    scene.meshes[o.mesh].positions.iter().fold(Aabb::EMPTY, |b, p| {
        let w = o.transform.transform_point3(*p);
        Aabb { lo: b.lo.min(w), hi: b.hi.max(w) }
    })
}

/// Every object's world box, computed once, and what is derived from them.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneBounds {
    /// World-space box of each object, in scene order (empty for an empty mesh).
    pub objects: Vec<Aabb>,
    /// The corners of each object's mesh-space box in the world (`receivers::oriented`): for a
    /// rotated object a far tighter solid than its world box.
    pub oriented: Vec<[Vec3; 8]>,
    /// Each object's mesh's vertices in the world, for meshes of at most `HULL_VERTICES` (empty
    /// for larger ones): the receiver tiers' outline of a caster (`receivers::seen_points`).
    pub points: Vec<Vec<Vec3>>,
}

/// The most vertices a mesh may have for its caster outline to be taken from its vertices: each
/// light view projects them all every frame.
pub const HULL_VERTICES: usize = 4096;

impl SceneBounds {
    pub fn new(scene: &Scene) -> Self {
        let oriented = scene
            .objects
            .iter()
            .map(|o| {
                let mesh = scene.meshes[o.mesh]
                    .positions
                    .iter()
                    .fold(Aabb::EMPTY, |b, p| Aabb { lo: b.lo.min(*p), hi: b.hi.max(*p) });
                crate::render::receivers::oriented(&mesh, o.transform)
            })
            .collect();
        let points = scene
            .objects
            .iter()
            .map(|o| {
                let positions = &scene.meshes[o.mesh].positions;
                if positions.len() > HULL_VERTICES {
                    return Vec::new();
                }
                positions.iter().map(|p| o.transform.transform_point3(*p)).collect()
            })
            .collect();
        Self { objects: (0..scene.objects.len()).map(|i| object_aabb(scene, i)).collect(), oriented, points }
    }

    /// Centre of object `i`'s box (its transform's translation when the mesh is empty).
    pub fn centre(&self, scene: &Scene, i: usize) -> Vec3 {
        let b = self.objects[i];
        if b.is_empty() { scene.objects[i].transform.transform_point3(Vec3::ZERO) } else { b.centre() }
    }

    /// The box around every object.
    pub fn scene_box(&self) -> Aabb {
        Aabb::union_of(&self.objects)
    }

    /// The sphere around every object (a unit sphere at the origin for an empty scene).
    pub fn scene_sphere(&self) -> (Vec3, f32) {
        self.scene_box().sphere()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, culling drops what is in view or keeps what is not: a box inside the
    // frustum, one behind the camera, one beside it, an empty one.
    #[test]
    fn outside_is_conservative_and_empty_boxes_are_outside() {
        let view_proj = Mat4::perspective_rh(1.0, 1.0, 10.0, 0.1) * Mat4::look_at_rh(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y);
        assert!(!Aabb::around(Vec3::new(0.0, 0.0, -5.0), 0.5).outside(view_proj), "in front");
        assert!(Aabb::around(Vec3::new(0.0, 0.0, 5.0), 0.5).outside(view_proj), "behind");
        assert!(Aabb::around(Vec3::new(50.0, 0.0, -5.0), 0.5).outside(view_proj), "beside");
        assert!(!Aabb::around(Vec3::ZERO, 20.0).outside(view_proj), "around the camera");
        assert!(Aabb::EMPTY.outside(view_proj));
    }

    // If this fails, the scene's box or sphere (which size the light views) is wrong.
    #[test]
    fn union_and_sphere() {
        let a = Aabb::new(Vec3::ZERO, Vec3::ONE);
        let b = Aabb::new(Vec3::splat(-1.0), Vec3::ZERO);
        let u = Aabb::union_of(&[a, b]);
        assert_eq!(u, Aabb::new(Vec3::splat(-1.0), Vec3::ONE));
        assert_eq!(Aabb::union_of(&[]), Aabb::EMPTY);
        let (c, r) = u.sphere();
        assert_eq!(c, Vec3::ZERO);
        assert!((r - 3f32.sqrt()).abs() < 1e-6);
        assert_eq!(Aabb::EMPTY.sphere(), (Vec3::ZERO, 1.0));
    }
}
