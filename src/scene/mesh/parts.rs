//! Sub-meshes by material: an OBJ model's triangles grouped by the `usemtl` in force where each
//! was written, each group a `Mesh` of its own with only the vertices it uses. The scene loader
//! turns each part into a scene object, so every later stage (culling, shadows, the reference)
//! sees sub-meshes as ordinary objects and nothing in the renderer had to change.

use glam::Vec2;

use super::scan::{LibraryRef, MaterialUse};
use super::{Mesh, NONE};

/// A parsed OBJ file: its sub-meshes and the material libraries it names.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjModel {
    /// The `mtllib` statements in file order (not yet read).
    pub libraries: Vec<LibraryRef>,
    /// One per material the faces use, in order of first use; at least one.
    pub parts: Vec<Part>,
}

/// The triangles of one material.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// The `usemtl` name and where it was first used; `None` for faces before any `usemtl` (or
    /// after a `usemtl` without a name).
    pub material: Option<MaterialUse>,
    pub mesh: Mesh,
}

/// Split `mesh` by `triangle_materials` (one entry per triangle: an index into `uses`, or `NONE`).
/// One group gives the mesh back unchanged, so a model without materials loads exactly as before.
pub(super) fn split(mesh: Mesh, triangle_materials: &[u32], uses: &[MaterialUse]) -> Vec<Part> {
    let mut order: Vec<u32> = Vec::new();
    let mut slot_of = std::collections::HashMap::new();
    for &m in triangle_materials {
        slot_of.entry(m).or_insert_with(|| {
            order.push(m);
            order.len() - 1
        });
    }
    let material_of = |m: u32| if m == NONE { None } else { uses.get(m as usize).cloned() };
    if order.len() <= 1 {
        let material = order.first().and_then(|&m| material_of(m));
        return vec![Part { material, mesh }];
    }
    let mut parts: Vec<Part> = order
        .iter()
        .map(|&m| {
            let material = material_of(m);
            let suffix = material.as_ref().map_or("(no material)", |u| u.name.as_str());
            let empty = Mesh { name: format!("{}/{suffix}", mesh.name), has_uvs: mesh.has_uvs, ..Default::default() };
            Part { material, mesh: empty }
        })
        .collect();
    // Per part, the new index of each vertex of the whole mesh it uses (`NONE`: not yet used).
    let mut remap: Vec<Vec<u32>> = vec![Vec::new(); parts.len()];
    for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
        let Some(&slot) = triangle_materials.get(t).and_then(|m| slot_of.get(m)) else { continue };
        let (part, map) = (&mut parts[slot].mesh, &mut remap[slot]);
        if map.is_empty() {
            map.resize(mesh.positions.len(), NONE);
        }
        for &v in tri {
            let v = v as usize;
            if map[v] == NONE {
                map[v] = part.positions.len() as u32;
                part.positions.push(mesh.positions[v]);
                part.normals.push(mesh.normals[v]);
                part.uvs.push(mesh.uvs.get(v).copied().unwrap_or(Vec2::ZERO));
            }
            part.indices.push(map[v]);
        }
    }
    parts
}
