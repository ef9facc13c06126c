//! Whether a mesh is a closed, outward-facing surface: every edge shared by exactly two
//! triangles that run it in opposite directions (so the surface has no hole, no fold and a
//! consistent winding) and a positive signed volume (counter-clockwise seen from outside). Such a
//! mesh's back faces are never seen from outside it, so the opaque pass may cull them
//! (`render/forward.rs`). Vertices split by normals or texture coordinates are welded by their
//! exact position first.

use std::collections::HashMap;

use super::Mesh;

/// True for a closed, consistently wound mesh with positive signed volume (see the module).
pub fn is_closed(mesh: &Mesh) -> bool {
    if mesh.indices.is_empty() || !mesh.indices.len().is_multiple_of(3) {
        return false;
    }
    let (welded, _) = mesh.first_at_position();
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(mesh.indices.len());
    let mut triangles: Vec<([u32; 3], f64)> = Vec::with_capacity(mesh.indices.len() / 3);
    for t in mesh.indices.chunks_exact(3) {
        let Some(&[a, b, c]) = t.iter().map(|&i| welded.get(i as usize)).collect::<Option<Vec<_>>>().as_deref() else {
            return false;
        };
        if a == b || b == c || c == a {
            return false;
        }
        edges.extend([(*a, *b), (*b, *c), (*c, *a)]);
        let [p, q, r] = [t[0], t[1], t[2]].map(|i| mesh.positions[i as usize].as_dvec3());
        triangles.push(([*a, *b, *c], p.dot(q.cross(r))));
    }
    edges.sort_unstable();
    // Every directed edge once, and its reverse present.
    let manifold =
        edges.windows(2).all(|w| w[0] != w[1]) && edges.iter().all(|&(a, b)| edges.binary_search(&(b, a)).is_ok());
    // Each connected shell must enclose positive volume: one shell inside out among others would
    // otherwise pass on the total.
    manifold && shell_volumes(mesh.positions.len(), &triangles).iter().all(|&v| v > 0.0)
}

/// The signed volume (×6) of each connected piece of a mesh of `vertices` welded vertices, from
/// its triangles' vertices and signed volumes.
fn shell_volumes(vertices: usize, triangles: &[([u32; 3], f64)]) -> Vec<f64> {
    let mut parent: Vec<u32> = (0..vertices as u32).collect();
    fn root(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            parent[v as usize] = parent[parent[v as usize] as usize];
            v = parent[v as usize];
        }
        v
    }
    for ([a, b, c], _) in triangles {
        for (x, y) in [(*a, *b), (*b, *c)] {
            let (rx, ry) = (root(&mut parent, x), root(&mut parent, y));
            parent[rx as usize] = ry;
        }
    }
    let mut volume: HashMap<u32, f64> = HashMap::new();
    for ([a, _, _], v) in triangles {
        *volume.entry(root(&mut parent, *a)).or_default() += v;
    }
    volume.into_values().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::primitives::{Primitive, build};

    // If this fails, the opaque pass culls faces a viewer can see (an open or inward mesh called
    // closed) or keeps work it could skip (a closed primitive not recognised).
    #[test]
    fn closed_primitives_and_open_or_inverted_meshes() {
        for p in [
            Primitive::Cube,
            Primitive::Sphere { segments: 32, rings: 16 },
            Primitive::Tetrahedron,
            Primitive::Cone { segments: 24 },
            Primitive::Cylinder { segments: 24 },
        ] {
            assert!(is_closed(&build(p)), "{p:?} is closed");
        }
        assert!(!is_closed(&build(Primitive::Plane)), "a plane is open");
        let mut inverted = build(Primitive::Cube);
        for t in inverted.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        assert!(!is_closed(&inverted), "an inside-out cube");
        let mut holed = build(Primitive::Cube);
        holed.indices.truncate(holed.indices.len() - 3);
        assert!(!is_closed(&holed), "a cube missing a triangle");
        // Two shells, the smaller inside out: the total volume is positive, the small shell's not.
        let mut two = build(Primitive::Cube);
        let mut small = build(Primitive::Cube);
        for p in &mut small.positions {
            *p = *p * 0.5 + glam::Vec3::splat(3.0);
        }
        for t in small.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        let base = two.positions.len() as u32;
        two.positions.extend(&small.positions);
        two.normals.extend(&small.normals);
        two.uvs.extend(&small.uvs);
        two.indices.extend(small.indices.iter().map(|i| i + base));
        assert!(!is_closed(&two), "a second shell inside out");
        let mut doubled = build(Primitive::Cube);
        let first: Vec<u32> = doubled.indices[..3].to_vec();
        doubled.indices.extend(first);
        assert!(!is_closed(&doubled), "a triangle drawn twice");
    }
}
