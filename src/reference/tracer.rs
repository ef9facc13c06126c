//! Exact ray casting for the reference: every object's triangles moved to world space in f64,
//! a bounding-volume hierarchy over them, closest-hit / any-hit / all-hits queries, and the
//! surface attributes (normal, uv) at a hit, computed the way the GPU's vertex and fragment
//! stages compute them.
//!
//! The BVH is our own (median split on the longest centroid axis, flattened, at most
//! `LEAF_SIZE` triangles per leaf) rather than a crate: the reference works in f64 end to end,
//! `obvhs` is f32-only (glam `Vec3A`) and `bvh` is built on nalgebra, so either would have
//! brought back the single-precision visibility errors this renderer exists to measure.
//!
//! A `Tracer` owns copies of everything it needs, so it outlives nothing; `surface` reads the
//! scene again for normals and uvs, so pass it the scene the tracer was built from.

use glam::{DMat3, DVec2, DVec3};

use crate::scene::Scene;

/// Hits of one object closer than this (relative to the coordinates' size) are one crossing.
const SAME_POINT_RELATIVE: f64 = 1e-9;

/// Triangles per leaf: small enough that leaves stay tight, large enough that the tree is shallow.
const LEAF_SIZE: usize = 4;

/// A ray `origin + t·dir`, valid for `t > t_min`. `dir` need not be unit length (shadow rays use
/// the segment to the light so that `t = 1` is the light).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: DVec3,
    pub dir: DVec3,
    pub t_min: f64,
}

impl Ray {
    pub fn new(origin: DVec3, dir: DVec3) -> Self {
        Self { origin, dir, t_min: 0.0 }
    }

    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + self.dir * t
    }
}

/// Where a ray met a triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter (in units of `Ray::dir`).
    pub t: f64,
    /// Index into `Scene::objects`.
    pub object: u32,
    /// Index into the tracer's triangle list (unique across the scene).
    pub triangle: u32,
    /// Barycentric weights of vertices 1 and 2 (vertex 0 has `1 - b1 - b2`).
    pub b1: f64,
    pub b2: f64,
}

/// Surface attributes at a hit, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceGeom {
    pub position: DVec3,
    /// Unit normal of the triangle as wound (counter-clockwise front), not flipped.
    pub geometric_normal: DVec3,
    /// Unit interpolated vertex normal, flipped when the face is seen from behind (the GPU's
    /// `gl_FrontFacing` flip); falls back to the geometric normal where the vertex normals are
    /// missing, zero or not finite.
    pub shading_normal: DVec3,
    /// True when the face's front (CCW side) faces the viewer.
    pub front_facing: bool,
    pub uv: DVec2,
    /// Where shadow rays start for smooth-shaded triangles: the point lifted onto the curved
    /// surface the vertex normals describe (Hanika 2021, "Hacking the shadow terminator": the
    /// barycentric blend of the point's projections onto the three vertex tangent planes),
    /// applied only where it moves outwards. Without it a tessellated sphere shadows itself
    /// facet by facet along each terminator, a dotted line that is an artefact of the
    /// tessellation and not of the shape. Equal to `position` on flat-shaded triangles.
    pub shadow_origin: DVec3,
}

#[derive(Clone, Copy, Debug)]
struct Triangle {
    p0: DVec3,
    e1: DVec3,
    e2: DVec3,
    object: u32,
    /// Vertex indices into the object's mesh.
    vertices: [u32; 3],
}

impl Triangle {
    fn bounds(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        b.grow(self.p0);
        b.grow(self.p0 + self.e1);
        b.grow(self.p0 + self.e2);
        b
    }

    fn centroid(&self) -> DVec3 {
        self.p0 + (self.e1 + self.e2) / 3.0
    }

    /// Möller–Trumbore, two-sided (nothing is culled). Returns (t, b1, b2).
    fn intersect(&self, ray: &Ray, t_max: f64) -> Option<(f64, f64, f64)> {
        let p = ray.dir.cross(self.e2);
        let det = self.e1.dot(p);
        // Degenerate triangles and rays in the triangle's plane hit nothing: both have no area
        // seen along the ray, so they cover no pixel and block no light.
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv = 1.0 / det;
        let s = ray.origin - self.p0;
        let b1 = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&b1) {
            return None;
        }
        let q = s.cross(self.e1);
        let b2 = ray.dir.dot(q) * inv;
        if b2 < 0.0 || b1 + b2 > 1.0 {
            return None;
        }
        let t = self.e2.dot(q) * inv;
        (t > ray.t_min && t < t_max).then_some((t, b1, b2))
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: DVec3,
    pub max: DVec3,
}

impl Aabb {
    pub const EMPTY: Self = Self { min: DVec3::splat(f64::INFINITY), max: DVec3::splat(f64::NEG_INFINITY) };

    fn grow(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    fn union(&self, o: &Aabb) -> Aabb {
        Aabb { min: self.min.min(o.min), max: self.max.max(o.max) }
    }

    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// Length of the diagonal (0 for an empty box): the scene's scale, for relative epsilons.
    pub fn diagonal(&self) -> f64 {
        if self.is_empty() { 0.0 } else { (self.max - self.min).length() }
    }

    /// Slab test; returns the entry distance if the ray meets the box within (t_min, t_max).
    fn hit(&self, origin: DVec3, inv_dir: DVec3, t_min: f64, t_max: f64) -> Option<f64> {
        let t0 = (self.min - origin) * inv_dir;
        let t1 = (self.max - origin) * inv_dir;
        let (mut near, mut far) = (t_min, t_max);
        for k in 0..3 {
            let (a, b) = (t0[k], t1[k]);
            // NaN is 0·∞: a ray parallel to this axis' slabs, starting on one of its planes. It
            // lies in the (closed) slab, so the axis does not limit it; dropping the NaN this
            // way keeps rays along box faces, edges and vertices from being lost.
            if a.is_nan() || b.is_nan() {
                continue;
            }
            near = near.max(a.min(b));
            far = far.min(a.max(b));
        }
        (near <= far).then_some(near)
    }
}

#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    /// Leaf: first triangle; inner: index of the right child (the left child is `self + 1`).
    start_or_right: u32,
    /// Triangles in a leaf; 0 for an inner node.
    count: u32,
}

/// Per-object data the queries and `surface` need.
#[derive(Clone, Debug)]
struct ObjectInfo {
    mesh: usize,
    /// inverse-transpose of the upper 3×3 of the object's transform.
    normal_matrix: DMat3,
}

/// The scene's triangles in world space with a BVH over them.
#[derive(Clone, Debug)]
pub struct Tracer {
    triangles: Vec<Triangle>,
    nodes: Vec<Node>,
    objects: Vec<ObjectInfo>,
    bounds: Aabb,
}

impl Tracer {
    /// Moves every object's triangles to world space (f32 data widened to f64 first) and builds
    /// the BVH. Triangles whose indices fall outside their mesh, and objects whose mesh index
    /// is out of range, are skipped rather than trusted.
    pub fn new(scene: &Scene) -> Self {
        let mut triangles = Vec::new();
        let mut objects = Vec::with_capacity(scene.objects.len());
        for (k, obj) in scene.objects.iter().enumerate() {
            let m = obj.transform.as_dmat4();
            let normal_matrix = DMat3::from_mat4(m).inverse().transpose();
            let normal_matrix = if normal_matrix.is_finite() { normal_matrix } else { DMat3::IDENTITY };
            objects.push(ObjectInfo { mesh: obj.mesh, normal_matrix });
            let Some(mesh) = scene.meshes.get(obj.mesh) else {
                continue;
            };
            let world: Vec<DVec3> = mesh.positions.iter().map(|p| m.transform_point3(p.as_dvec3())).collect();
            for tri in mesh.indices.chunks_exact(3) {
                let (Some(&a), Some(&b), Some(&c)) =
                    (world.get(tri[0] as usize), world.get(tri[1] as usize), world.get(tri[2] as usize))
                else {
                    continue;
                };
                if !(a.is_finite() && b.is_finite() && c.is_finite()) {
                    continue;
                }
                triangles.push(Triangle {
                    p0: a,
                    e1: b - a,
                    e2: c - a,
                    object: k as u32,
                    vertices: [tri[0], tri[1], tri[2]],
                });
            }
        }
        let mut tracer = Tracer { triangles, nodes: Vec::new(), objects, bounds: Aabb::EMPTY };
        tracer.build();
        tracer
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// World-space bounds of all triangles.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    fn build(&mut self) {
        let n = self.triangles.len();
        if n == 0 {
            return;
        }
        let bounds: Vec<Aabb> = self.triangles.iter().map(Triangle::bounds).collect();
        let centroids: Vec<DVec3> = self.triangles.iter().map(Triangle::centroid).collect();
        let mut order: Vec<usize> = (0..n).collect();
        self.nodes.reserve(2 * n / LEAF_SIZE + 1);
        self.build_node(&mut order, 0, &bounds, &centroids);
        self.triangles = order.iter().map(|&i| self.triangles[i]).collect();
        self.bounds = self.nodes[0].bounds;
    }

    /// Builds the subtree over `order` (which starts at triangle `offset`) and returns its index.
    fn build_node(&mut self, order: &mut [usize], offset: usize, bounds: &[Aabb], centroids: &[DVec3]) -> usize {
        let b = order.iter().fold(Aabb::EMPTY, |acc, &i| acc.union(&bounds[i]));
        let index = self.nodes.len();
        self.nodes.push(Node { bounds: b, start_or_right: offset as u32, count: order.len() as u32 });
        if order.len() <= LEAF_SIZE {
            return index;
        }
        let mut cb = Aabb::EMPTY;
        for &i in order.iter() {
            cb.grow(centroids[i]);
        }
        let extent = cb.max - cb.min;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let mid = order.len() / 2;
        order.select_nth_unstable_by(mid, |&a, &b| centroids[a][axis].total_cmp(&centroids[b][axis]));
        let (left, right) = order.split_at_mut(mid);
        self.build_node(left, offset, bounds, centroids);
        let r = self.build_node(right, offset + mid, bounds, centroids);
        self.nodes[index].start_or_right = r as u32;
        self.nodes[index].count = 0;
        index
    }

    /// Visits every triangle whose leaf the ray reaches within (t_min, t_max); `visit` returns
    /// the new t_max (to shrink the search) or `None` to stop.
    fn traverse(&self, ray: &Ray, t_max: f64, mut visit: impl FnMut(u32, f64) -> Option<f64>) {
        if self.nodes.is_empty() {
            return;
        }
        let inv_dir = ray.dir.recip();
        let mut t_max = t_max;
        let mut stack: Vec<usize> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(ni) = stack.pop() {
            let node = self.nodes[ni];
            if node.bounds.hit(ray.origin, inv_dir, ray.t_min, t_max).is_none() {
                continue;
            }
            if node.count > 0 {
                let start = node.start_or_right;
                for ti in start..start + node.count {
                    match visit(ti, t_max) {
                        Some(t) => t_max = t,
                        None => return,
                    }
                }
            } else {
                let l = ni + 1;
                let r = node.start_or_right as usize;
                let tl = self.nodes[l].bounds.hit(ray.origin, inv_dir, ray.t_min, t_max);
                let tr = self.nodes[r].bounds.hit(ray.origin, inv_dir, ray.t_min, t_max);
                // Nearer child on top of the stack so closest-hit searches shrink t_max early.
                match (tl, tr) {
                    (Some(a), Some(b)) if a <= b => {
                        stack.push(r);
                        stack.push(l);
                    }
                    (Some(_), Some(_)) => {
                        stack.push(l);
                        stack.push(r);
                    }
                    (Some(_), None) => stack.push(l),
                    (None, Some(_)) => stack.push(r),
                    (None, None) => {}
                }
            }
        }
    }

    fn hit_of(&self, ti: u32, ray: &Ray, t_max: f64) -> Option<Hit> {
        let tri = &self.triangles[ti as usize];
        tri.intersect(ray, t_max).map(|(t, b1, b2)| Hit { t, object: tri.object, triangle: ti, b1, b2 })
    }

    /// How many triangles a nearest-hit search along `ray` tests: the work the BVH saves, which
    /// the tests bound instead of timing the render.
    #[cfg(test)]
    pub(crate) fn triangles_tested(&self, ray: &Ray, t_max: f64) -> usize {
        let mut tested = 0;
        self.traverse(ray, t_max, |ti, t_max| {
            tested += 1;
            Some(self.hit_of(ti, ray, t_max).map_or(t_max, |h| h.t))
        });
        tested
    }

    /// The nearest hit with `ray.t_min < t < t_max`.
    pub fn intersect(&self, ray: &Ray, t_max: f64) -> Option<Hit> {
        self.intersect_filtered(ray, t_max, |_| true)
    }

    /// The nearest hit accepted by `accept`.
    pub fn intersect_filtered(&self, ray: &Ray, t_max: f64, accept: impl Fn(&Hit) -> bool) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        self.traverse(ray, t_max, |ti, tm| {
            if let Some(h) = self.hit_of(ti, ray, tm).filter(|h| accept(h)) {
                best = Some(h);
                return Some(h.t);
            }
            Some(tm)
        });
        best
    }

    /// Whether any hit accepted by `accept` lies within (t_min, t_max); stops at the first.
    pub fn any_hit(&self, ray: &Ray, t_max: f64, accept: impl Fn(&Hit) -> bool) -> bool {
        let mut found = false;
        self.traverse(ray, t_max, |ti, tm| {
            if self.hit_of(ti, ray, tm).is_some_and(|h| accept(&h)) {
                found = true;
                return None;
            }
            Some(tm)
        });
        found
    }

    /// Every surface crossing within (t_min, t_max), nearest first.
    pub fn all_hits(&self, ray: &Ray, t_max: f64) -> Vec<Hit> {
        self.all_hits_filtered(ray, t_max, |_| true)
    }

    /// Every crossing accepted by `accept`, nearest first.
    pub fn all_hits_filtered(&self, ray: &Ray, t_max: f64, accept: impl Fn(&Hit) -> bool) -> Vec<Hit> {
        let mut hits = Vec::new();
        self.traverse(ray, t_max, |ti, tm| {
            if let Some(h) = self.hit_of(ti, ray, tm).filter(|h| accept(h)) {
                hits.push(h);
            }
            Some(tm)
        });
        hits.sort_by(|a, b| a.t.total_cmp(&b.t));
        // A ray through an edge or vertex shared by triangles of one object meets each of them
        // (the edge test is inclusive so that no ray slips between triangles); those are one
        // surface crossing, not several, or transparent layers would count twice.
        let scale = ray.origin.length();
        let len = ray.dir.length();
        hits.dedup_by(|b, a| a.object == b.object && (b.t - a.t) * len <= SAME_POINT_RELATIVE * (scale + b.t * len));
        hits
    }

    /// The texture coordinate at `hit` (0 where the mesh has none).
    pub fn uv(&self, scene: &Scene, hit: &Hit) -> DVec2 {
        self.uv_at(scene, hit.triangle, hit.b1, hit.b2).unwrap_or(DVec2::ZERO)
    }

    /// The texture coordinate at barycentrics (b1, b2) of `triangle`; `None` where its mesh has no
    /// uv there.
    fn uv_at(&self, scene: &Scene, triangle: u32, b1: f64, b2: f64) -> Option<DVec2> {
        let tri = &self.triangles[triangle as usize];
        let mesh = self.objects.get(tri.object as usize).and_then(|i| scene.meshes.get(i.mesh))?;
        let [i0, i1, i2] = tri.vertices.map(|i| i as usize);
        let (a, b, c) = (mesh.uvs.get(i0)?, mesh.uvs.get(i1)?, mesh.uvs.get(i2)?);
        Some(a.as_dvec2() * (1.0 - b1 - b2) + b.as_dvec2() * b1 + c.as_dvec2() * b2)
    }

    /// The texture coordinate where the ray from `origin` along `dir` meets the plane of `hit`'s
    /// triangle, interpolated as on the triangle (extended past its edges, as a GPU's derivatives
    /// are): a ray differential's uv. `None` where the ray runs parallel to the plane or meets it
    /// behind the origin, or the triangle is degenerate.
    pub fn uv_on_plane(&self, scene: &Scene, hit: &Hit, origin: DVec3, dir: DVec3) -> Option<DVec2> {
        let tri = &self.triangles[hit.triangle as usize];
        let n = tri.e1.cross(tri.e2);
        let denom = n.dot(dir);
        let t = n.dot(tri.p0 - origin) / denom;
        if !(t.is_finite() && t > 0.0) {
            return None;
        }
        // Barycentrics of the point from the 2×2 normal equations of e1, e2.
        let d = origin + dir * t - tri.p0;
        let (a, b, c) = (tri.e1.dot(tri.e1), tri.e1.dot(tri.e2), tri.e2.dot(tri.e2));
        let det = a * c - b * b;
        let (d1, d2) = (d.dot(tri.e1), d.dot(tri.e2));
        let (b1, b2) = ((c * d1 - b * d2) / det, (a * d2 - b * d1) / det);
        if !(b1.is_finite() && b2.is_finite()) {
            return None;
        }
        self.uv_at(scene, hit.triangle, b1, b2)
    }

    /// Position, normals and uv at `hit` seen along `ray_dir` (from the viewer towards the
    /// surface). `scene` must be the one this tracer was built from.
    pub fn surface(&self, scene: &Scene, hit: &Hit, ray_dir: DVec3) -> SurfaceGeom {
        let tri = &self.triangles[hit.triangle as usize];
        let position = tri.p0 + tri.e1 * hit.b1 + tri.e2 * hit.b2;
        let b0 = 1.0 - hit.b1 - hit.b2;
        let ng = tri.e1.cross(tri.e2).normalize_or_zero();
        let front_facing = ng.dot(ray_dir) < 0.0;
        let info = self.objects.get(tri.object as usize);
        let mesh = info.and_then(|i| scene.meshes.get(i.mesh));
        let [i0, i1, i2] = tri.vertices.map(|i| i as usize);
        let n_obj = mesh.and_then(|m| {
            let (a, b, c) = (m.normals.get(i0)?, m.normals.get(i1)?, m.normals.get(i2)?);
            Some(a.as_dvec3() * b0 + b.as_dvec3() * hit.b1 + c.as_dvec3() * hit.b2)
        });
        let uv = self.uv(scene, hit);
        let n = n_obj
            .zip(info)
            .map(|(n, i)| (i.normal_matrix * n).normalize_or_zero())
            .filter(|n| *n != DVec3::ZERO)
            .unwrap_or(ng);
        // The GPU flips the shading normal for back faces (gl_FrontFacing); do the same.
        let side = if front_facing { 1.0 } else { -1.0 };
        let shading_normal = n * side;
        let vertex_normals = mesh.zip(info).and_then(|(m, info)| {
            let world =
                |i: usize| m.normals.get(i).map(|n| (info.normal_matrix * n.as_dvec3()).normalize_or_zero() * side);
            Some([world(i0)?, world(i1)?, world(i2)?])
        });
        let shadow_origin = vertex_normals
            .map(|ns| {
                let verts = [tri.p0, tri.p0 + tri.e1, tri.p0 + tri.e2];
                let lifted = [b0, hit.b1, hit.b2]
                    .iter()
                    .zip(verts.iter().zip(ns.iter()))
                    .fold(DVec3::ZERO, |acc, (&b, (&v, &nv))| acc + b * (position - (position - v).dot(nv) * nv));
                if (lifted - position).dot(ng * side) > 0.0 && lifted.is_finite() { lifted } else { position }
            })
            .unwrap_or(position);
        SurfaceGeom { position, geometric_normal: ng, shading_normal, front_facing, uv, shadow_origin }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::scene::{Camera, ColourSource, Material, Mesh, Object, ShadingModel, ShadowSettings};
    use glam::{Mat4, Vec2, Vec3};

    /// A scene with the given meshes, one object per mesh with the identity transform.
    pub(crate) fn scene_of(meshes: Vec<Mesh>) -> Scene {
        let objects = (0..meshes.len())
            .map(|i| Object {
                name: format!("o{i}"),
                mesh: i,
                transform: Mat4::IDENTITY,
                material: 0,
                casts_shadows: true,
            })
            .collect();
        Scene {
            origin: glam::DVec3::ZERO,
            source: "test".into(),
            camera: Camera::default(),
            lights: vec![],
            materials: vec![Material {
                name: "m".into(),
                diffuse: ColourSource::Constant(Vec3::ONE),
                specular: ColourSource::Constant(Vec3::ONE),
                shininess: 32.0,
                alpha: 1.0,
                cutout: None,
                model: None,
            }],
            meshes,
            textures: vec![],
            objects,
            shading: ShadingModel::BlinnPhong,
            shadows: ShadowSettings::default(),
            background: Vec3::ZERO,
            markers: false,
        }
    }

    /// Deterministic pseudo-random numbers for test data.
    fn lcg(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    fn random_soup(n: usize, seed: u64) -> Mesh {
        let mut s = seed;
        let mut m = Mesh::default();
        for i in 0..n {
            let c = Vec3::new(lcg(&mut s) as f32, lcg(&mut s) as f32, lcg(&mut s) as f32) * 10.0;
            for _ in 0..3 {
                let d = Vec3::new(lcg(&mut s) as f32, lcg(&mut s) as f32, lcg(&mut s) as f32) - Vec3::splat(0.5);
                m.positions.push(c + d);
                m.normals.push(Vec3::Y);
                m.uvs.push(Vec2::ZERO);
            }
            m.indices.extend([3 * i as u32, 3 * i as u32 + 1, 3 * i as u32 + 2]);
        }
        m
    }

    fn brute(tracer: &Tracer, ray: &Ray, t_max: f64) -> Vec<Hit> {
        let mut v: Vec<Hit> =
            (0..tracer.triangles.len() as u32).filter_map(|ti| tracer.hit_of(ti, ray, t_max)).collect();
        v.sort_by(|a, b| a.t.total_cmp(&b.t));
        v
    }

    #[test]
    fn bvh_matches_brute_force() {
        // If this fails, the BVH loses or invents hits (bad bounds, bad traversal order, or a
        // t_max that shrinks before the nearest leaf is visited).
        let scene = scene_of(vec![random_soup(2000, 7)]);
        let tracer = Tracer::new(&scene);
        assert_eq!(tracer.triangle_count(), 2000);
        let mut s = 99u64;
        let mut hits_seen = 0;
        for _ in 0..500 {
            let o = DVec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 14.0 - 2.0;
            let d = (DVec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) - 0.5).normalize();
            let ray = Ray::new(o, d);
            let b = brute(&tracer, &ray, f64::INFINITY);
            let near = tracer.intersect(&ray, f64::INFINITY);
            assert_eq!(near.map(|h| h.triangle), b.first().map(|h| h.triangle));
            let all = tracer.all_hits(&ray, 8.0);
            let b8: Vec<u32> = b.iter().filter(|h| h.t < 8.0).map(|h| h.triangle).collect();
            assert_eq!(all.iter().map(|h| h.triangle).collect::<Vec<_>>(), b8);
            assert_eq!(tracer.any_hit(&ray, 8.0, |_| true), !b8.is_empty());
            hits_seen += b.len();
        }
        assert!(hits_seen > 100, "test rays should hit something");
    }

    #[test]
    fn shared_edge_is_one_crossing() {
        // A ray exactly through the diagonal of a two-triangle quad crosses the surface once.
        // If this fails, transparent layers are counted twice wherever a ray meets an edge.
        let quad = Mesh {
            name: "q".into(),
            positions: vec![
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(-1.0, 0.0, 1.0),
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(1.0, 0.0, -1.0),
            ],
            normals: vec![Vec3::Y; 4],
            uvs: vec![Vec2::ZERO; 4],
            indices: vec![0, 1, 2, 0, 2, 3],
            has_uvs: false,
        };
        let mut scene = scene_of(vec![quad.clone(), quad]);
        scene.objects[1].transform = Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0));
        let tracer = Tracer::new(&scene);
        let ray = Ray::new(DVec3::new(0.3, -1.0, 0.3), DVec3::new(-0.1, 1.0, -0.1));
        let hits = tracer.all_hits(&ray, f64::INFINITY);
        assert_eq!(hits.iter().map(|h| h.object).collect::<Vec<_>>(), vec![0, 1]);
        // Through the shared corner vertex as well.
        let ray = Ray::new(DVec3::new(-1.0, -1.0, -1.0), DVec3::Y);
        assert_eq!(tracer.all_hits(&ray, f64::INFINITY).len(), 2);
        // Flat shading (vertex normals = face normal): shadow rays start at the hit itself.
        let h = tracer.intersect(&ray, f64::INFINITY).expect("hit");
        let g = tracer.surface(&scene, &h, ray.dir);
        assert!((g.shadow_origin - g.position).length() < 1e-12);
    }

    #[test]
    fn transform_and_normal_matrix() {
        // A quad scaled non-uniformly and moved: the hit must land on the moved quad and the
        // normal must use the inverse transpose (a plain transform would tilt a sheared normal).
        let quad = Mesh {
            name: "q".into(),
            positions: vec![
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(-1.0, 0.0, 1.0),
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(1.0, 0.0, -1.0),
            ],
            normals: vec![Vec3::new(1.0, 1.0, 0.0).normalize(); 4],
            uvs: vec![Vec2::ZERO, Vec2::Y, Vec2::ONE, Vec2::X],
            indices: vec![0, 1, 2, 0, 2, 3],
            has_uvs: true,
        };
        let mut scene = scene_of(vec![quad]);
        scene.objects[0].transform =
            Mat4::from_translation(Vec3::new(0.0, 2.0, 0.0)) * Mat4::from_scale(Vec3::new(4.0, 1.0, 1.0));
        let tracer = Tracer::new(&scene);
        let ray = Ray::new(DVec3::new(3.0, 5.0, 0.5), DVec3::NEG_Y);
        let hit = tracer.intersect(&ray, f64::INFINITY).expect("hits the quad");
        assert!((hit.t - 3.0).abs() < 1e-12);
        let s = tracer.surface(&scene, &hit, ray.dir);
        assert!(s.front_facing);
        // inverse-transpose of diag(4,1,1) is diag(1/4,1,1): (1,1,0) -> (1/4,1,0).
        let expect = DVec3::new(0.25, 1.0, 0.0).normalize();
        assert!((s.shading_normal - expect).length() < 1e-7);
        // Tilted vertex normals lift the smooth-terminator origin off the plane, outwards only.
        assert!((s.shadow_origin - s.position).dot(s.geometric_normal) >= 0.0);
        // uv at x = 3/4 of the way, z = 0.75 of the way: u = 0.875, v = 0.75.
        assert!((s.uv - DVec2::new(0.875, 0.75)).length() < 1e-7, "{:?}", s.uv);
        // A ray differential meets the triangle's plane past the quad's edge: the uv mapping
        // extends linearly (u = (x / 4 + 1) / 2, v = (z + 1) / 2), as a GPU's derivatives do.
        let off = tracer.uv_on_plane(&scene, &hit, ray.origin, DVec3::new(6.0, 2.0, 0.5) - ray.origin);
        assert!(off.is_some_and(|uv| (uv - DVec2::new(1.25, 0.75)).length() < 1e-9), "{off:?}");
        assert_eq!(
            tracer.uv_on_plane(&scene, &hit, ray.origin, ray.dir).map(|uv| (uv - s.uv).length() < 1e-9),
            Some(true)
        );
        // Parallel to the plane, or away from it: no uv.
        assert_eq!(tracer.uv_on_plane(&scene, &hit, ray.origin, DVec3::X), None);
        assert_eq!(tracer.uv_on_plane(&scene, &hit, ray.origin, DVec3::Y), None);
        // Seen from below, the face is a back face and the shading normal flips.
        let up = Ray::new(DVec3::new(3.0, -5.0, 0.5), DVec3::Y);
        let h = tracer.intersect(&up, f64::INFINITY).expect("two-sided");
        let s = tracer.surface(&scene, &h, up.dir);
        assert!(!s.front_facing);
        assert!((s.shading_normal + expect).length() < 1e-7);
    }

    #[test]
    fn bad_indices_and_zero_normals_do_not_panic() {
        // If this fails, a hostile mesh (indices past the end, zero normals) panics or gives NaN.
        let mesh = Mesh {
            name: "bad".into(),
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Z],
            normals: vec![Vec3::ZERO; 3],
            uvs: vec![],
            indices: vec![0, 2, 1, 0, 1, 99],
            has_uvs: false,
        };
        let mut scene = scene_of(vec![mesh]);
        scene.objects.push(Object { mesh: 42, ..scene.objects[0].clone() });
        let tracer = Tracer::new(&scene);
        assert_eq!(tracer.triangle_count(), 1);
        let ray = Ray::new(DVec3::new(0.2, 1.0, 0.2), DVec3::NEG_Y);
        let hit = tracer.intersect(&ray, f64::INFINITY).expect("hit");
        let s = tracer.surface(&scene, &hit, ray.dir);
        assert!(s.shading_normal.is_finite());
        assert!(s.shadow_origin.is_finite());
        assert!((s.shading_normal.length() - 1.0).abs() < 1e-12);
        assert_eq!(s.uv, DVec2::ZERO);
    }
}
