//! Computed normals for OBJ corners that have none (S5): per-triangle unit normals and corner
//! angles, then either smoothing groups (where the file has `s` lines) or the crease angle,
//! which joins corners into sets with union-find and averages each set angle-weighted.

use std::collections::HashMap;

use glam::Vec3;

use super::scan::Scan;

/// `v` scaled to unit length, or `None` for a zero or non-finite vector. Scaled first so that its
/// largest component is 1: `Vec3::try_normalize` squares the components, and for a vector under
/// about 1e-19 (the cross product of a tiny triangle's edges: an OBJ vertex divided by a huge
/// weight `w`) the squares are subnormal, so it returned a vector 6 % off unit length (found by
/// `fuzz_obj_line_soup`).
pub(super) fn unit(v: Vec3) -> Option<Vec3> {
    let largest = v.abs().max_element();
    if !(largest > 0.0 && largest.is_finite()) {
        return None;
    }
    (v / largest).try_normalize()
}

/// Union-find over triangle corners, for crease-angle smoothing.
struct DisjointSets {
    parent: Vec<u32>,
}

impl DisjointSets {
    fn new(n: usize) -> Self {
        Self { parent: (0..n as u32).collect() }
    }

    fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let grand = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = grand;
            x = grand;
        }
        x
    }

    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        // Smaller root wins, so results do not depend on union order.
        if ra < rb {
            self.parent[rb as usize] = ra;
        } else if rb < ra {
            self.parent[ra as usize] = rb;
        }
    }
}

/// Per-triangle data for normal computation.
struct TriangleNormals {
    /// Unit geometric normal, or `None` for a (near) zero-area triangle, which then takes no part
    /// in weighting.
    unit: Vec<Option<Vec3>>,
    /// Interior angle at each corner (the weight of the triangle's normal at that corner).
    angle: Vec<[f32; 3]>,
    /// Twice the area times the unit normal (for flat polygons).
    area: Vec<Vec3>,
}

fn triangle_normals(tris: &[[Vec3; 3]]) -> TriangleNormals {
    let mut t = TriangleNormals {
        unit: Vec::with_capacity(tris.len()),
        angle: Vec::with_capacity(tris.len()),
        area: Vec::with_capacity(tris.len()),
    };
    for &[a, b, c] in tris {
        let cross = (b - a).cross(c - a);
        let len = cross.length();
        let longest = (b - a).length_squared().max((c - b).length_squared()).max((a - c).length_squared());
        // Relative threshold: a sliver whose height is ~1e-6 of its length has a normal made of
        // rounding noise.
        let direction = unit(cross);
        let degenerate = !(len.is_finite() && len > 1e-6 * longest) || direction.is_none();
        let corner = |p: Vec3, q: Vec3, r: Vec3| {
            let (e1, e2) = (q - p, r - p);
            let angle = e1.cross(e2).length().atan2(e1.dot(e2));
            if angle.is_finite() { angle } else { 0.0 }
        };
        if degenerate {
            t.unit.push(None);
            t.angle.push([0.0; 3]);
            t.area.push(Vec3::ZERO);
        } else {
            t.unit.push(direction);
            t.angle.push([corner(a, b, c), corner(b, c, a), corner(c, a, b)]);
            t.area.push(cross);
        }
    }
    t
}

/// A normal per triangle corner for files without (usable) normals.
pub(super) fn compute_corner_normals(
    scan: &Scan,
    tri_welds: &[[u32; 3]],
    tri_face: &[u32],
    tris_pos: &[[Vec3; 3]],
    weld_count: usize,
    crease_deg: f32,
) -> Vec<Vec3> {
    let tn = triangle_normals(tris_pos);
    let at_position = position_sums(tri_welds, &tn, weld_count);
    // Fallback for corners whose cluster sums to nothing: everything at that position, then +Y.
    let position_normal = |w: u32| unit(at_position[w as usize]).unwrap_or(Vec3::Y);
    if scan.has_groups {
        return group_normals(scan, tri_welds, tri_face, &tn, position_normal);
    }
    // Crease angle: corners of the same position are joined across every edge whose two faces
    // meet at no more than the crease angle, and within each polygon.
    let mut sets = DisjointSets::new(tri_welds.len() * 3);
    join_within_polygons(&mut sets, tri_welds, tri_face);
    join_across_gentle_edges(&mut sets, tri_welds, &tn, crease_deg.to_radians().cos());
    joined_normals(&mut sets, tri_welds, &tn, position_normal)
}

/// The angle-weighted sum of every triangle's normal at each welded position.
fn position_sums(tri_welds: &[[u32; 3]], tn: &TriangleNormals, weld_count: usize) -> Vec<Vec3> {
    let mut at_position = vec![Vec3::ZERO; weld_count];
    for (t, welds) in tri_welds.iter().enumerate() {
        if let Some(n) = tn.unit[t] {
            for j in 0..3 {
                at_position[welds[j] as usize] += n * tn.angle[t][j];
            }
        }
    }
    at_position
}

/// Normals from smoothing groups: faces in group 0 are flat, the others are smooth over all
/// corners of the same group at the same position.
fn group_normals(
    scan: &Scan,
    tri_welds: &[[u32; 3]],
    tri_face: &[u32],
    tn: &TriangleNormals,
    position_normal: impl Fn(u32) -> Vec3,
) -> Vec<Vec3> {
    // Flat faces: the whole polygon's area-weighted normal.
    let mut face_sum = vec![Vec3::ZERO; scan.faces.len()];
    for (t, &f) in tri_face.iter().enumerate() {
        face_sum[f as usize] += tn.area[t];
    }
    // Smooth faces: everything in the same group at the same position.
    let mut group_sum: HashMap<(u32, u32), Vec3> = HashMap::new();
    for (t, &f) in tri_face.iter().enumerate() {
        let group = scan.faces[f as usize].group;
        if group == 0 {
            continue;
        }
        for (j, &weld) in tri_welds[t].iter().enumerate() {
            let e = group_sum.entry((weld, group)).or_default();
            if let Some(n) = tn.unit[t] {
                *e += n * tn.angle[t][j];
            }
        }
    }
    let mut out = vec![Vec3::Y; tri_welds.len() * 3];
    for (t, &f) in tri_face.iter().enumerate() {
        let group = scan.faces[f as usize].group;
        let face_normal = unit(face_sum[f as usize]);
        for j in 0..3 {
            let w = tri_welds[t][j];
            let n = if group == 0 {
                face_normal
            } else {
                group_sum.get(&(w, group)).and_then(|&s| unit(s)).or(face_normal)
            };
            out[t * 3 + j] = n.unwrap_or_else(|| position_normal(w));
        }
    }
    out
}

/// Joins the corners at one position within each polygon, so a polygon's triangles stay smooth
/// across their shared (invented) edges whatever the crease angle.
fn join_within_polygons(sets: &mut DisjointSets, tri_welds: &[[u32; 3]], tri_face: &[u32]) {
    let n_tris = tri_welds.len();
    let mut t = 0;
    while t < n_tris {
        let face = tri_face[t];
        let mut end = t + 1;
        while end < n_tris && tri_face[end] == face {
            end += 1;
        }
        if end - t > 1 {
            let mut by_weld: Vec<(u32, u32)> =
                (t..end).flat_map(|tt| (0..3).map(move |j| (tri_welds[tt][j], (tt * 3 + j) as u32))).collect();
            by_weld.sort_unstable();
            for pair in by_weld.windows(2) {
                if pair[0].0 == pair[1].0 {
                    sets.union(pair[0].1, pair[1].1);
                }
            }
        }
        t = end;
    }
}

/// Every edge of a non-degenerate triangle as (edge key, triangle, local corner of the edge's
/// first vertex), sorted so triangles that share an edge sit together: O(n log n) with no hash
/// map.
fn sorted_edges(tri_welds: &[[u32; 3]], tn: &TriangleNormals) -> Vec<(u64, u32, u8)> {
    let mut edges: Vec<(u64, u32, u8)> = Vec::with_capacity(tri_welds.len() * 3);
    for (t, w) in tri_welds.iter().enumerate() {
        if tn.unit[t].is_none() {
            continue;
        }
        for j in 0..3 {
            let (a, b) = (w[j], w[(j + 1) % 3]);
            if a == b {
                continue;
            }
            let key = (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
            edges.push((key, t as u32, j as u8));
        }
    }
    edges.sort_unstable();
    edges
}

/// Joins the corners at both ends of every edge whose two triangles meet at no more than the
/// crease angle (`cos_crease` is its cosine).
fn join_across_gentle_edges(sets: &mut DisjointSets, tri_welds: &[[u32; 3]], tn: &TriangleNormals, cos_crease: f32) {
    let edges = sorted_edges(tri_welds, tn);
    let corner_of = |t: u32, weld: u32| {
        let w = tri_welds[t as usize];
        (0..3).find(|&j| w[j] == weld).map(|j| t * 3 + j as u32)
    };
    let mut start = 0;
    while start < edges.len() {
        let key = edges[start].0;
        let mut end = start + 1;
        while end < edges.len() && edges[end].0 == key {
            end += 1;
        }
        let run = &edges[start..end];
        // Manifold edges have two faces; bound the pairing on non-manifold fans.
        let pairs: Vec<(usize, usize)> = if run.len() <= 8 {
            (0..run.len()).flat_map(|i| (i + 1..run.len()).map(move |k| (i, k))).collect()
        } else {
            (1..run.len()).map(|i| (i - 1, i)).collect()
        };
        for (i, k) in pairs {
            let (t1, t2) = (run[i].1, run[k].1);
            if t1 == t2 {
                continue;
            }
            let (Some(n1), Some(n2)) = (tn.unit[t1 as usize], tn.unit[t2 as usize]) else {
                continue;
            };
            if n1.dot(n2) < cos_crease {
                continue;
            }
            for weld in [(key >> 32) as u32, key as u32] {
                if let (Some(c1), Some(c2)) = (corner_of(t1, weld), corner_of(t2, weld)) {
                    sets.union(c1, c2);
                }
            }
        }
        start = end;
    }
}

/// Each corner's normal: the angle-weighted average over its joined set, else its own
/// triangle's normal, else the position's.
fn joined_normals(
    sets: &mut DisjointSets,
    tri_welds: &[[u32; 3]],
    tn: &TriangleNormals,
    position_normal: impl Fn(u32) -> Vec3,
) -> Vec<Vec3> {
    let n_tris = tri_welds.len();
    let mut sums = vec![Vec3::ZERO; n_tris * 3];
    for t in 0..n_tris {
        if let Some(n) = tn.unit[t] {
            for j in 0..3 {
                let root = sets.find((t * 3 + j) as u32);
                sums[root as usize] += n * tn.angle[t][j];
            }
        }
    }
    let mut out = vec![Vec3::Y; n_tris * 3];
    for t in 0..n_tris {
        for j in 0..3 {
            let root = sets.find((t * 3 + j) as u32);
            out[t * 3 + j] =
                unit(sums[root as usize]).or(tn.unit[t]).unwrap_or_else(|| position_normal(tri_welds[t][j]));
        }
    }
    out
}
