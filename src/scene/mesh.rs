//! Triangle meshes and OBJ loading (S5). STUB: owned by the mesh helper.

use glam::{Vec2, Vec3};

/// An indexed triangle mesh in object space. Every vertex has a position, a unit normal and a
/// texture coordinate (image convention: v = 0 is the top row; (0, 0) where the source has none).
/// Triangles are counter-clockwise seen from the front.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub name: String,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub indices: Vec<u32>,
    /// True where the source had texture coordinates.
    pub has_uvs: bool,
}

use std::path::Path;

use super::InputError;

/// Crease angle used where an OBJ file has neither normals nor smoothing groups (S5).
pub const DEFAULT_CREASE_ANGLE_DEG: f32 = 60.0;

/// Parse OBJ text. `file` is only used in error messages.
pub fn parse_obj(_bytes: &[u8], file: &Path, _crease_angle_deg: f32) -> Result<Mesh, InputError> {
    Err(InputError::new(file, "OBJ loading not implemented yet"))
}

/// Read and parse an OBJ file from disk.
pub fn load_obj(path: &Path, crease_angle_deg: f32) -> Result<Mesh, InputError> {
    let bytes =
        std::fs::read(path).map_err(|e| InputError::new(path, format!("cannot read: {e}")))?;
    parse_obj(&bytes, path, crease_angle_deg)
}

/// Write a mesh as OBJ text (v, vt, vn, f v/vt/vn), used by the asset generator.
pub fn write_obj(_mesh: &Mesh) -> String {
    String::new()
}
