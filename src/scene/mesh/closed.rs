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
    let mut ids: HashMap<[u32; 3], u32> = HashMap::with_capacity(mesh.positions.len());
    let welded: Vec<u32> = mesh
        .positions
        .iter()
        .map(|p| {
            let next = ids.len() as u32;
            *ids.entry(p.to_array().map(f32::to_bits)).or_insert(next)
        })
        .collect();
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(mesh.indices.len());
    let mut volume = 0.0f64;
    for t in mesh.indices.chunks_exact(3) {
        let Some(&[a, b, c]) = t.iter().map(|&i| welded.get(i as usize)).collect::<Option<Vec<_>>>().as_deref() else {
            return false;
        };
        if a == b || b == c || c == a {
            return false;
        }
        edges.extend([(*a, *b), (*b, *c), (*c, *a)]);
        let [p, q, r] = [t[0], t[1], t[2]].map(|i| mesh.positions[i as usize].as_dvec3());
        volume += p.dot(q.cross(r));
    }
    edges.sort_unstable();
    // Every directed edge once, and its reverse present.
    let unique = edges.windows(2).all(|w| w[0] != w[1]);
    unique && volume > 0.0 && edges.iter().all(|&(a, b)| edges.binary_search(&(b, a)).is_ok())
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
        let mut doubled = build(Primitive::Cube);
        let first: Vec<u32> = doubled.indices[..3].to_vec();
        doubled.indices.extend(first);
        assert!(!is_closed(&doubled), "a triangle drawn twice");
    }
}
