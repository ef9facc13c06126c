//! Built-in meshes (S5's self-made primitives). STUB: owned by the mesh helper.

use super::Mesh;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Primitive {
    Plane,
    Cube,
    Tetrahedron,
    Sphere { segments: u32, rings: u32 },
    Cone { segments: u32 },
    Cylinder { segments: u32 },
}

pub fn build(_p: Primitive) -> Mesh {
    Mesh::default()
}
