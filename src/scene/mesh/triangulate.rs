//! Polygons to triangles for OBJ loading: Newell's normal of a polygon, and the triangulation
//! itself (a fan where the polygon is convex, too large or degenerate, else ear clipping in the
//! polygon's plane), keeping the file's winding.

use glam::{Vec2, Vec3};

/// Polygons with more corners than this are fan-triangulated instead of ear-clipped, which keeps
/// the (cubic worst case) ear clipper bounded on hostile input.
const MAX_EAR_CLIP_CORNERS: usize = 64;

/// The (unnormalised) normal of a polygon by Newell's method: robust for non-planar and
/// concave polygons, its length is twice the area.
fn newell_normal(points: &[Vec3]) -> Vec3 {
    let mut n = Vec3::ZERO;
    for (i, a) in points.iter().enumerate() {
        let b = points[(i + 1) % points.len()];
        n += Vec3::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
    }
    n
}

/// Triangulate one polygon (local corner indices 0..n), appending triangles in the polygon's
/// winding. Convex polygons become a fan; concave ones are ear-clipped in the polygon's plane.
pub(super) fn triangulate_polygon(points: &[Vec3], out: &mut Vec<[usize; 3]>) {
    let n = points.len();
    let fan = |out: &mut Vec<[usize; 3]>, order: &[usize]| {
        for i in 1..order.len().saturating_sub(1) {
            out.push([order[0], order[i], order[i + 1]]);
        }
    };
    let all: Vec<usize> = (0..n).collect();
    if n <= 3 {
        fan(out, &all);
        return;
    }
    let Some(normal) = newell_normal(points).try_normalize() else {
        fan(out, &all);
        return;
    };
    // 2D coordinates in the polygon's plane, oriented so the polygon winds counter-clockwise.
    let u = normal.any_orthonormal_vector();
    let v = normal.cross(u);
    let p2: Vec<Vec2> = points.iter().map(|p| Vec2::new(p.dot(u), p.dot(v))).collect();
    let turn = |a: usize, b: usize, c: usize| (p2[b] - p2[a]).perp_dot(p2[c] - p2[b]);
    let convex = (0..n).all(|i| turn(i, (i + 1) % n, (i + 2) % n) >= 0.0);
    if convex || n > MAX_EAR_CLIP_CORNERS {
        fan(out, &all);
        return;
    }
    let inside = |p: Vec2, a: Vec2, b: Vec2, c: Vec2| {
        (b - a).perp_dot(p - a) >= 0.0 && (c - b).perp_dot(p - b) >= 0.0 && (a - c).perp_dot(p - c) >= 0.0
    };
    let mut ring = all;
    while ring.len() > 3 {
        let m = ring.len();
        let ear = (0..m).find(|&i| {
            let (a, b, c) = (ring[(i + m - 1) % m], ring[i], ring[(i + 1) % m]);
            turn(a, b, c) > 0.0
                && ring.iter().filter(|&&q| q != a && q != b && q != c).all(|&q| !inside(p2[q], p2[a], p2[b], p2[c]))
        });
        match ear {
            Some(i) => {
                out.push([ring[(i + m - 1) % m], ring[i], ring[(i + 1) % m]]);
                ring.remove(i);
            }
            // Self-intersecting or numerically awkward: fan what is left rather than fail.
            None => break,
        }
    }
    fan(out, &ring);
}
