//! Built-in meshes (S5's self-made primitives): plane, cube, tetrahedron, UV sphere, cone and
//! cylinder, unit-sized and centred at the origin, counter-clockwise seen from outside, with
//! unit normals and texture coordinates in image convention (v = 0 is the top row).
//!
//! Seen from outside, texture u runs to the right and v downwards: on the curved surfaces u
//! follows the angle around +Y (0 at +Z, increasing towards +X) and v runs from the top (+Y) down;
//! caps and cube faces map x/z (or the face's own axes) linearly to 0..1.

use std::f64::consts::TAU;

use glam::{Vec2, Vec3};

use super::Mesh;

/// Fewest segments (around) and rings (top to bottom) a primitive is built with.
pub const MIN_SEGMENTS: u32 = 3;
pub const MIN_RINGS: u32 = 2;
/// Most segments or rings: bounds the vertex count (about a million for a sphere) whatever a
/// scene file asks for.
pub const MAX_SEGMENTS: u32 = 1024;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Primitive {
    /// 1 × 1 in the XZ plane at y = 0, facing +Y: a grid of `PLANE_CELLS`² squares, so the
    /// renderer can draw parts of it with different shaders (`render/chunks.rs`).
    Plane,
    /// Side 1, flat faces.
    Cube,
    /// Regular, circumradius 0.5, flat faces; a face down (base at y = -1/6), apex at y = 0.5.
    Tetrahedron,
    /// Radius 0.5, smooth. Segments and rings are clamped to `MIN_*..=MAX_SEGMENTS`.
    Sphere { segments: u32, rings: u32 },
    /// Base radius 0.5 at y = -0.5, apex at y = 0.5; smooth side, flat base.
    Cone { segments: u32 },
    /// Radius 0.5, y from -0.5 to 0.5; smooth side, flat caps.
    Cylinder { segments: u32 },
}

pub fn build(p: Primitive) -> Mesh {
    let mut b = Builder::new();
    let name = match p {
        Primitive::Plane => {
            plane(&mut b);
            "plane"
        }
        Primitive::Cube => {
            for (n, up) in [
                (Vec3::X, Vec3::Y),
                (Vec3::NEG_X, Vec3::Y),
                (Vec3::Z, Vec3::Y),
                (Vec3::NEG_Z, Vec3::Y),
                (Vec3::Y, Vec3::NEG_Z),
                (Vec3::NEG_Y, Vec3::Z),
            ] {
                b.square(n * 0.5, n, up);
            }
            "cube"
        }
        Primitive::Tetrahedron => {
            tetrahedron(&mut b);
            "tetrahedron"
        }
        Primitive::Sphere { segments, rings } => {
            sphere(&mut b, segments.clamp(MIN_SEGMENTS, MAX_SEGMENTS), rings.clamp(MIN_RINGS, MAX_SEGMENTS));
            "sphere"
        }
        Primitive::Cone { segments } => {
            cone(&mut b, segments.clamp(MIN_SEGMENTS, MAX_SEGMENTS));
            "cone"
        }
        Primitive::Cylinder { segments } => {
            cylinder(&mut b, segments.clamp(MIN_SEGMENTS, MAX_SEGMENTS));
            "cylinder"
        }
    };
    b.mesh.name = name.to_owned();
    b.mesh
}

/// Squares along each side of the plane primitive. A power of two: every vertex position and uv
/// is exact in f32, so the grid interpolates as the single square it replaces.
pub const PLANE_CELLS: u32 = 32;

/// The unit plane as a grid of squares, rows from -Z to +Z, each row from -X to +X.
fn plane(b: &mut Builder) {
    let n = PLANE_CELLS;
    let at = |k: u32| k as f32 / n as f32 - 0.5;
    for j in 0..=n {
        for i in 0..=n {
            let p = Vec3::new(at(i), 0.0, at(j));
            b.vertex(p, Vec3::Y, Vec2::new(p.x + 0.5, p.z + 0.5));
        }
    }
    let v = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            // Counter-clockwise seen from +Y: (-x,+z) → (+x,+z) → (+x,-z).
            let (a, b2, c, d) = (v(i, j + 1), v(i + 1, j + 1), v(i + 1, j), v(i, j));
            b.triangle(a, b2, c);
            b.triangle(a, c, d);
        }
    }
}

struct Builder {
    mesh: Mesh,
}

impl Builder {
    fn new() -> Self {
        Self { mesh: Mesh { has_uvs: true, ..Default::default() } }
    }

    fn vertex(&mut self, p: Vec3, n: Vec3, uv: Vec2) -> u32 {
        self.mesh.positions.push(p);
        self.mesh.normals.push(n.normalize());
        self.mesh.uvs.push(uv);
        (self.mesh.positions.len() - 1) as u32
    }

    fn triangle(&mut self, a: u32, b: u32, c: u32) {
        self.mesh.indices.extend([a, b, c]);
    }

    /// A flat unit square centred at `centre`, facing `n`, whose image top is towards `up`
    /// (so right = up × n, and texture u runs right, v down, seen from the front).
    fn square(&mut self, centre: Vec3, n: Vec3, up: Vec3) {
        let right = up.cross(n);
        let corners = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)];
        let [a, b, c, d] =
            corners.map(|(s, t): (f32, f32)| self.vertex(centre + right * s + up * t, n, Vec2::new(s + 0.5, 0.5 - t)));
        // (-,-) → (+,-) → (+,+) winds counter-clockwise seen from n, since right × up = n.
        self.triangle(a, b, c);
        self.triangle(a, c, d);
    }

    /// A flat disc cap of radius 0.5 at height `y`, facing +Y (`y > 0`) or -Y.
    fn cap(&mut self, y: f32, segments: u32) {
        let up_face = y > 0.0;
        let n = if up_face { Vec3::Y } else { Vec3::NEG_Y };
        // Image top towards -Z on the top cap and +Z on the bottom cap (as the cube's faces),
        // so the texture is not mirrored seen from outside.
        let uv = |p: Vec3| {
            if up_face { Vec2::new(p.x + 0.5, p.z + 0.5) } else { Vec2::new(p.x + 0.5, 0.5 - p.z) }
        };
        let centre = self.vertex(Vec3::new(0.0, y, 0.0), n, Vec2::splat(0.5));
        let ring: Vec<u32> = (0..segments)
            .map(|j| {
                let (s, c) = angle(j, segments);
                let p = Vec3::new(0.5 * s, y, 0.5 * c);
                self.vertex(p, n, uv(p))
            })
            .collect();
        for j in 0..ring.len() {
            let (a, b) = (ring[j], ring[(j + 1) % ring.len()]);
            // Increasing angle runs counter-clockwise seen from +Y.
            if up_face {
                self.triangle(centre, a, b);
            } else {
                self.triangle(centre, b, a);
            }
        }
    }
}

/// (sin φ, cos φ) for φ = 2π·j/segments, computed in f64 so the seam closes exactly.
fn angle(j: u32, segments: u32) -> (f32, f32) {
    angle_at(f64::from(j), segments)
}

fn angle_at(j: f64, segments: u32) -> (f32, f32) {
    // The seam column (j = segments) must reproduce column 0 bit for bit, or the surface would
    // have a crack (sin 2π is not exactly 0).
    let segs = f64::from(segments);
    let j = if j >= segs { j - segs } else { j };
    let (s, c) = (TAU * j / segs).sin_cos();
    (s as f32, c as f32)
}

fn tetrahedron(b: &mut Builder) {
    let apex = Vec3::new(0.0, 0.5, 0.0);
    // Circumradius 0.5: the base's circumcircle has radius √(0.25 − (1/6)²) = √2/3.
    let radius = std::f32::consts::SQRT_2 / 3.0;
    let base = [0u32, 1, 2].map(|j| {
        let (s, c) = angle(j, 3);
        Vec3::new(radius * s, -1.0 / 6.0, radius * c)
    });
    let faces =
        [[apex, base[0], base[1]], [apex, base[1], base[2]], [apex, base[2], base[0]], [base[0], base[2], base[1]]];
    for [p, q, r] in faces {
        let n = (q - p).cross(r - p);
        // Outward means away from the centroid (the origin).
        let (q, r) = if n.dot(p + q + r) > 0.0 { (q, r) } else { (r, q) };
        let n = (q - p).cross(r - p).normalize();
        let a = b.vertex(p, n, Vec2::new(0.5, 0.0));
        let c = b.vertex(q, n, Vec2::new(0.0, 1.0));
        let d = b.vertex(r, n, Vec2::new(1.0, 1.0));
        b.triangle(a, c, d);
    }
}

fn sphere(b: &mut Builder, segments: u32, rings: u32) {
    let point = |i: u32, j: f64| {
        let (st, ct) = (std::f64::consts::PI * f64::from(i) / f64::from(rings)).sin_cos();
        let (sp, cp) = angle_at(j, segments);
        Vec3::new(st as f32 * sp, ct as f32, st as f32 * cp)
    };
    let segs = f64::from(segments);
    // Poles get one vertex per segment (u at the segment's middle), so no triangle is
    // degenerate and the texture does not twist around the pole.
    let north: Vec<u32> = (0..segments)
        .map(|j| {
            let u = (f64::from(j) + 0.5) / segs;
            b.vertex(Vec3::new(0.0, 0.5, 0.0), Vec3::Y, Vec2::new(u as f32, 0.0))
        })
        .collect();
    // Rows 1..rings-1, segments + 1 columns each (the seam column is duplicated for u = 1).
    let row_len = segments + 1;
    let first_row = b.mesh.positions.len() as u32;
    for i in 1..rings {
        for j in 0..=segments {
            let n = point(i, f64::from(j));
            let uv = Vec2::new((f64::from(j) / segs) as f32, (f64::from(i) / f64::from(rings)) as f32);
            b.vertex(n * 0.5, n, uv);
        }
    }
    let south: Vec<u32> = (0..segments)
        .map(|j| {
            let u = (f64::from(j) + 0.5) / segs;
            b.vertex(Vec3::new(0.0, -0.5, 0.0), Vec3::NEG_Y, Vec2::new(u as f32, 1.0))
        })
        .collect();
    let at = |i: u32, j: u32| first_row + (i - 1) * row_len + j;
    for j in 0..segments {
        b.triangle(north[j as usize], at(1, j), at(1, j + 1));
        for i in 1..rings - 1 {
            // Row i is above row i + 1 and column j + 1 is to the right (east), seen from outside.
            let (a, bl, br, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            b.triangle(a, bl, br);
            b.triangle(a, br, d);
        }
        b.triangle(at(rings - 1, j), south[j as usize], at(rings - 1, j + 1));
    }
}

fn cone(b: &mut Builder, segments: u32) {
    let segs = f64::from(segments);
    // The side's outward normal is (h·radial, r) for height h = 1 and radius r = 0.5.
    let slant = |s: f32, c: f32| Vec3::new(s, 0.5, c).normalize();
    let base: Vec<u32> = (0..=segments)
        .map(|j| {
            let (s, c) = angle(j, segments);
            let u = (f64::from(j) / segs) as f32;
            b.vertex(Vec3::new(0.5 * s, -0.5, 0.5 * c), slant(s, c), Vec2::new(u, 1.0))
        })
        .collect();
    for j in 0..segments as usize {
        // One apex vertex per segment, with the normal of the segment's middle: a single apex
        // vertex would have no well-defined normal.
        let mid = j as f64 + 0.5;
        let (s, c) = angle_at(mid, segments);
        let apex = b.vertex(Vec3::new(0.0, 0.5, 0.0), slant(s, c), Vec2::new((mid / segs) as f32, 0.0));
        b.triangle(apex, base[j], base[j + 1]);
    }
    b.cap(-0.5, segments);
}

fn cylinder(b: &mut Builder, segments: u32) {
    let segs = f64::from(segments);
    let mut ring = |y: f32, v: f32| -> Vec<u32> {
        (0..=segments)
            .map(|j| {
                let (s, c) = angle(j, segments);
                let u = (f64::from(j) / segs) as f32;
                b.vertex(Vec3::new(0.5 * s, y, 0.5 * c), Vec3::new(s, 0.0, c), Vec2::new(u, v))
            })
            .collect()
    };
    let top = ring(0.5, 0.0);
    let bottom = ring(-0.5, 1.0);
    for j in 0..segments as usize {
        b.triangle(top[j], bottom[j], bottom[j + 1]);
        b.triangle(top[j], bottom[j + 1], top[j + 1]);
    }
    b.cap(0.5, segments);
    b.cap(-0.5, segments);
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    const CLOSED: [Primitive; 5] = [
        Primitive::Cube,
        Primitive::Tetrahedron,
        Primitive::Sphere { segments: 48, rings: 24 },
        Primitive::Cone { segments: 48 },
        Primitive::Cylinder { segments: 48 },
    ];

    fn corners(mesh: &Mesh, t: usize) -> [usize; 3] {
        [0, 1, 2].map(|k| mesh.indices[3 * t + k] as usize)
    }

    /// Signed volume by the divergence theorem: positive only if triangles wind outward.
    fn volume(mesh: &Mesh) -> f32 {
        (0..mesh.indices.len() / 3)
            .map(|t| {
                let [a, b, c] = corners(mesh, t).map(|i| mesh.positions[i]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// Basic invariants: if any fails, the GPU would read garbage or shading would be off.
    fn assert_well_formed(mesh: &Mesh) {
        let n = mesh.positions.len();
        assert_eq!(mesh.normals.len(), n);
        assert_eq!(mesh.uvs.len(), n);
        assert!(mesh.has_uvs);
        assert_eq!(mesh.indices.len() % 3, 0);
        assert!(mesh.indices.iter().all(|&i| (i as usize) < n));
        for v in &mesh.normals {
            assert!(v.is_finite() && (v.length() - 1.0).abs() < 1e-5, "{v}");
        }
        for uv in &mesh.uvs {
            assert!(uv.cmpge(Vec2::ZERO).all() && uv.cmple(Vec2::ONE).all(), "{uv}");
        }
        // Everything fits in the unit cube around the origin.
        for p in &mesh.positions {
            assert!(p.abs().max_element() <= 0.5 + 1e-6, "{p}");
        }
    }

    /// Outward normals and winding that agrees with them: a flipped normal would light the
    /// inside, a flipped triangle would be culled from outside.
    #[test]
    fn closed_primitives_face_outward() {
        for p in CLOSED {
            let mesh = build(p);
            assert_well_formed(&mesh);
            for (pos, n) in mesh.positions.iter().zip(&mesh.normals) {
                assert!(n.dot(*pos) > 0.0, "{p:?}: normal {n} at {pos} points inward");
            }
            for t in 0..mesh.indices.len() / 3 {
                let [a, b, c] = corners(&mesh, t);
                let g = (mesh.positions[b] - mesh.positions[a]).cross(mesh.positions[c] - mesh.positions[a]);
                assert!(g.length() > 1e-7, "{p:?}: degenerate triangle {t}");
                for i in [a, b, c] {
                    assert!(g.dot(mesh.normals[i]) > 0.0, "{p:?}: triangle {t} winds against its normals");
                }
            }
        }
    }

    /// Watertight and consistently oriented: every edge (by position) is used exactly once in
    /// each direction. A gap at the seam, pole or cap rim would leave an unmatched edge.
    #[test]
    fn closed_primitives_are_watertight() {
        for p in CLOSED {
            let mesh = build(p);
            let key = |i: usize| mesh.positions[i].to_array().map(f32::to_bits);
            let mut directed: HashMap<([u32; 3], [u32; 3]), i32> = HashMap::new();
            for t in 0..mesh.indices.len() / 3 {
                let c = corners(&mesh, t);
                for j in 0..3 {
                    *directed.entry((key(c[j]), key(c[(j + 1) % 3]))).or_default() += 1;
                }
            }
            for (&(a, b), &count) in &directed {
                assert_eq!(count, 1, "{p:?}: edge used {count} times one way");
                assert_eq!(directed.get(&(b, a)), Some(&1), "{p:?}: open edge");
            }
        }
    }

    /// Volumes against the analytic shapes: wrong radius, height or missing triangles would
    /// show here (polygonal approximations are slightly smaller).
    #[test]
    fn volumes_match_the_analytic_shapes() {
        use std::f32::consts::PI;
        let tet_edge = 0.5 * 4.0 / 6f32.sqrt();
        for (p, expected, tolerance) in [
            (Primitive::Cube, 1.0, 1e-6),
            (Primitive::Tetrahedron, tet_edge.powi(3) / (6.0 * 2f32.sqrt()), 1e-4),
            (CLOSED[2], 4.0 / 3.0 * PI * 0.125, 0.01),
            (CLOSED[3], PI * 0.25 / 3.0, 0.01),
            (CLOSED[4], PI * 0.25, 0.01),
        ] {
            let v = volume(&build(p));
            assert!((v / expected - 1.0).abs() < tolerance, "{p:?}: volume {v}, expected {expected}");
        }
    }

    /// Shapes as specified: plane facing +Y with area 1 and corner uvs, cube with 24 flat
    /// vertices, tetrahedron regular with circumradius 0.5, sphere radius 0.5 with radial
    /// normals, cone slant normals, cylinder radial side normals.
    #[test]
    fn shapes_have_the_specified_geometry() {
        let plane = build(Primitive::Plane);
        assert_well_formed(&plane);
        assert_eq!(plane.indices.len() as u32, 6 * PLANE_CELLS * PLANE_CELLS);
        assert!(plane.normals.iter().all(|n| *n == Vec3::Y));
        assert!(plane.positions.iter().all(|p| p.y == 0.0));
        let area: f32 = (0..plane.triangle_count())
            .map(|t| {
                let [a, b, c] = corners(&plane, t).map(|i| plane.positions[i]);
                (b - a).cross(c - a).y / 2.0
            })
            .sum();
        assert!((area - 1.0).abs() < 1e-6, "plane area {area} or winding");
        for (p, uv) in plane.positions.iter().zip(&plane.uvs) {
            assert_eq!(*uv, Vec2::new(p.x + 0.5, p.z + 0.5));
        }

        let cube = build(Primitive::Cube);
        assert_eq!((cube.positions.len(), cube.indices.len()), (24, 36));
        for (p, n) in cube.positions.iter().zip(&cube.normals) {
            assert!((n.abs().max_element() - 1.0).abs() < 1e-6 && p.dot(*n) == 0.5);
        }

        let tet = build(Primitive::Tetrahedron);
        assert_well_formed(&tet);
        assert_eq!(tet.indices.len(), 12);
        for p in &tet.positions {
            assert!((p.length() - 0.5).abs() < 1e-6);
        }
        let edges: Vec<f32> = (0..4)
            .flat_map(|t| {
                let [a, b, c] = corners(&tet, t).map(|i| tet.positions[i]);
                [a.distance(b), b.distance(c), c.distance(a)]
            })
            .collect();
        assert!(edges.iter().all(|e| (e - edges[0]).abs() < 1e-6), "not regular");

        let sphere = build(CLOSED[2]);
        for (p, n) in sphere.positions.iter().zip(&sphere.normals) {
            assert!((p.length() - 0.5).abs() < 1e-6);
            assert!((*n - *p * 2.0).length() < 1e-5);
        }
        // Image convention: the north pole is the top row of the texture.
        // Elsewhere v = θ/π (polar angle) and u = φ/2π, φ = 0 at +Z increasing towards +X.
        for (p, uv) in sphere.positions.iter().zip(&sphere.uvs) {
            let v = (2.0 * p.y).clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
            assert!((uv.y - v).abs() < 1e-5, "uv {uv} at {p}");
            if p.y == 0.5 {
                assert_eq!(uv.y, 0.0);
            }
            if p.y.abs() < 0.499 {
                let u = p.x.atan2(p.z).rem_euclid(std::f32::consts::TAU) / std::f32::consts::TAU;
                let du = (uv.x - u).abs();
                assert!(du < 1e-5 || (du - 1.0).abs() < 1e-5, "uv {uv} at {p}");
            }
        }

        let cone = build(CLOSED[3]);
        let expected_ny = 0.5 / 1.25f32.sqrt();
        for (p, n) in cone.positions.iter().zip(&cone.normals) {
            if n.y.abs() < 0.999 {
                assert!((n.y - expected_ny).abs() < 1e-6, "slant normal {n}");
                let radial = Vec3::new(p.x, 0.0, p.z);
                if radial.length() > 0.0 {
                    assert!(radial.normalize().dot(Vec3::new(n.x, 0.0, n.z).normalize()) > 0.9999);
                }
            }
        }

        let cylinder = build(CLOSED[4]);
        for (p, n) in cylinder.positions.iter().zip(&cylinder.normals) {
            if n.y == 0.0 {
                assert!((*n - Vec3::new(p.x, 0.0, p.z) * 2.0).length() < 1e-5);
            }
        }
    }

    /// The committed assets/models/*.obj must be exactly what examples/gen_models writes now;
    /// if a primitive changed without regenerating them, the default scene would draw stale
    /// shapes. (Regenerate with `cargo run --example gen_models`.)
    #[test]
    fn committed_models_are_up_to_date() {
        let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/models"));
        for (file, p) in [("sphere.obj", CLOSED[2]), ("cone.obj", CLOSED[3]), ("cylinder.obj", CLOSED[4])] {
            let committed = std::fs::read_to_string(dir.join(file)).unwrap();
            assert!(
                committed == super::super::mesh::write_obj(&build(p)),
                "{file} is stale: run `cargo run --example gen_models`"
            );
            assert!(committed.len() < 1 << 20);
        }
    }

    /// Hostile segment counts are clamped: zero would divide by zero, a huge value would
    /// allocate gigabytes.
    #[test]
    fn segment_counts_are_clamped() {
        let tiny = build(Primitive::Sphere { segments: 0, rings: 0 });
        assert_well_formed(&tiny);
        assert!(!tiny.indices.is_empty());
        let huge = build(Primitive::Cylinder { segments: u32::MAX });
        assert!(huge.positions.len() < 8 * MAX_SEGMENTS as usize);
        assert_well_formed(&build(Primitive::Cone { segments: 1 }));
    }
}
