//! Triangle meshes and OBJ loading (S5, errors S23): the `Mesh` type every later stage uploads,
//! `parse_obj`/`load_obj` (validation, triangulation, normals), `parse_obj_model` (the same, split
//! into one sub-mesh per `usemtl` material, with the `mtllib` libraries the file names), MTL
//! libraries (`mtl.rs`) and `write_obj` (used by the asset generator).
//!
//! Loading works in three passes, so every error names its line and tobj never sees input it
//! could misread:
//! 1. `scan` (`scan.rs`) checks every line (numbers, component counts, index ranges, sizes),
//!    records each face's arity, smoothing group and which corners carry `vt`/`vn`, and writes a
//!    sanitised copy with absolute indices and nothing but `v`/`vt`/`vn`/`f` lines.
//! 2. tobj reads that copy without triangulating (`tobj_bridge.rs`), so its corner list lines up
//!    one-to-one with the scan's corners (one model, faces in file order).
//! 3. `assemble` (here) triangulates polygons (`triangulate.rs`), computes missing normals
//!    (`normals.rs`: smoothing groups where the file has `s` lines, else a crease angle) and
//!    welds corners into shared vertices; `parts.rs` then splits the mesh by material. Normals
//!    are computed on the whole model first, so a seam between two materials stays smooth.
//!
//! A file of 32 MiB or more shows a bar over these stages and logs their times (`progress.rs`).
//!
//! This file holds the `Mesh` type, the public entry points, the size limits and `assemble`; the
//! tests (`tests.rs`) go through `parse_obj`, since every pass is only observable through it.

mod closed;
pub mod mtl;
mod normals;
mod parts;
mod progress;
mod scan;
mod tobj_bridge;
mod triangulate;

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use glam::{Vec2, Vec3};

use self::normals::compute_corner_normals;
pub use self::parts::{ObjModel, Part};
pub use self::scan::{LibraryRef, MAX_MATERIAL_GROUPS, MaterialUse};
use self::scan::{Scan, decode_utf8, scan};
use self::tobj_bridge::{Geometry, read_with_tobj};
use self::triangulate::triangulate_polygon;
use super::InputError;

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

impl Mesh {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// A closed, consistently wound, outward-facing surface: its back faces are never seen from
    /// outside it (`closed.rs`).
    pub fn is_closed(&self) -> bool {
        closed::is_closed(self)
    }

    /// Per vertex, the first vertex at its position, bit for bit (a flat-faced mesh repeats each
    /// corner once per face, for the faces' normals), and how many positions there are.
    pub fn first_at_position(&self) -> (Vec<u32>, usize) {
        let mut first: HashMap<[u32; 3], u32> = HashMap::with_capacity(self.positions.len());
        let of = (0..self.positions.len() as u32)
            .map(|i| *first.entry(self.positions[i as usize].to_array().map(f32::to_bits)).or_insert(i))
            .collect();
        (of, first.len())
    }
}

/// Crease angle used where an OBJ file has neither normals nor smoothing groups (S5).
pub const DEFAULT_CREASE_ANGLE_DEG: f32 = 60.0;

/// Largest number of face corners (indices before triangulation) a file may declare. A hostile
/// file cannot make us allocate more than a few GiB.
pub const MAX_FACE_CORNERS: usize = 50_000_000;

/// Largest number of `v`, `vt` or `vn` lines (each) a file may hold.
pub const MAX_ELEMENTS: usize = 50_000_000;

/// Largest OBJ file accepted, in bytes.
pub const MAX_FILE_BYTES: usize = 1 << 30;

/// Most corners one face may have; a longer `f` line is refused (and never fully tokenised).
pub const MAX_FACE_ARITY: usize = 65_536;

/// Size limits of the scan, separate from the constants so tests can exercise them cheaply.
#[derive(Clone, Copy, Debug)]
struct Limits {
    corners: usize,
    elements: usize,
}

const LIMITS: Limits = Limits { corners: MAX_FACE_CORNERS, elements: MAX_ELEMENTS };

/// Sentinel for "this corner has no texture coordinate / normal index".
const NONE: u32 = u32::MAX;

/// Parse OBJ text. `file` is only used in error messages.
///
/// `crease_angle_deg` is used only where normals are missing and the file has no smoothing
/// groups: edges whose dihedral angle exceeds it stay sharp. NaN means the default; other
/// values are clamped to 0..=180.
pub fn parse_obj(bytes: &[u8], file: &Path, crease_angle_deg: f32) -> Result<Mesh, InputError> {
    parse_obj_limited(bytes, file, crease_angle_deg, LIMITS).map(|(mesh, _, _)| mesh)
}

/// Parse OBJ text into one sub-mesh per material its `usemtl` lines name (in order of first use;
/// faces before any `usemtl` form a part without a material), with the `mtllib` statements. A
/// file with one material (or none) gives one part whose mesh is what `parse_obj` returns.
pub fn parse_obj_model(bytes: &[u8], file: &Path, crease_angle_deg: f32) -> Result<ObjModel, InputError> {
    let (mesh, triangle_materials, scan) = parse_obj_limited(bytes, file, crease_angle_deg, LIMITS)?;
    Ok(ObjModel { libraries: scan.libraries, parts: parts::split(mesh, &triangle_materials, &scan.materials) })
}

/// The whole mesh, the `usemtl` group of each of its triangles, and the scan.
fn parse_obj_limited(
    bytes: &[u8],
    file: &Path,
    crease_angle_deg: f32,
    limits: Limits,
) -> Result<(Mesh, Vec<u32>, Scan), InputError> {
    if bytes.len() > MAX_FILE_BYTES {
        return Err(InputError::new(
            file,
            format!("file is {} bytes; OBJ files over {} bytes are refused", bytes.len(), MAX_FILE_BYTES),
        ));
    }
    let mut progress = progress::LoadProgress::new(file, bytes.len());
    progress.stage(0);
    let text = decode_utf8(bytes, file, "OBJ")?;
    let mut scan = scan(text, file, limits)?;
    if scan.faces.is_empty() {
        return Err(InputError::new(file, "no faces (`f` lines) found"));
    }
    progress.stage(1);
    let geometry = read_with_tobj(&scan, file)?;
    // tobj has read the sanitised copy (as large as the file): free it before the largest arrays.
    scan.clean = String::new();
    let crease = if crease_angle_deg.is_nan() { DEFAULT_CREASE_ANGLE_DEG } else { crease_angle_deg.clamp(0.0, 180.0) };
    let name = scan
        .name
        .clone()
        .unwrap_or_else(|| file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
    let (mesh, triangle_materials) = assemble(&scan, &geometry, crease, name, &mut progress);
    progress.finish();
    Ok((mesh, triangle_materials, scan))
}

/// Read and parse an OBJ file from disk.
pub fn load_obj(path: &Path, crease_angle_deg: f32) -> Result<Mesh, InputError> {
    let bytes = std::fs::read(path).map_err(|e| InputError::new(path, format!("cannot read: {e}")))?;
    parse_obj(&bytes, path, crease_angle_deg)
}

/// Write a mesh as OBJ text (v, vt, vn, f v/vt/vn), used by the asset generator.
///
/// `vt` is written (with v flipped back to the OBJ convention, v = 0 at the bottom) only where
/// `has_uvs` and there is one uv per position; `vn` only where there is one normal per
/// position. Floats use Rust's shortest round-trip form, so the output is deterministic and
/// reads back to the same values.
pub fn write_obj(mesh: &Mesh) -> String {
    let n = mesh.positions.len();
    let with_uvs = mesh.has_uvs && mesh.uvs.len() == n;
    let with_normals = mesh.normals.len() == n;
    let mut out = String::with_capacity(n * 96 + mesh.indices.len() * 12);
    // Writing to a String cannot fail, so the fmt::Results below are ignored on purpose.
    let _ = writeln!(out, "# written by ashlight write_obj");
    if !mesh.name.is_empty() {
        let _ = writeln!(out, "o {}", mesh.name);
    }
    for p in &mesh.positions {
        let _ = writeln!(out, "v {} {} {}", p.x, p.y, p.z);
    }
    if with_uvs {
        for t in &mesh.uvs {
            let _ = writeln!(out, "vt {} {}", t.x, 1.0 - t.y);
        }
    }
    if with_normals {
        for v in &mesh.normals {
            let _ = writeln!(out, "vn {} {} {}", v.x, v.y, v.z);
        }
    }
    for tri in mesh.indices.chunks_exact(3) {
        out.push('f');
        for &i in tri {
            let i = u64::from(i) + 1;
            let _ = match (with_uvs, with_normals) {
                (true, true) => write!(out, " {i}/{i}/{i}"),
                (true, false) => write!(out, " {i}/{i}"),
                (false, true) => write!(out, " {i}//{i}"),
                (false, false) => write!(out, " {i}"),
            };
        }
        out.push('\n');
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Pass 3: triangulation, normals, welding.

/// Triangles of the mesh: for each, its three corners (indices into `g.corners`) and its face.
fn triangulate_faces(scan: &Scan, g: &Geometry) -> (Vec<[u32; 3]>, Vec<u32>) {
    let mut tri_corners: Vec<[u32; 3]> = Vec::with_capacity(g.corners.len());
    let mut tri_face: Vec<u32> = Vec::with_capacity(g.corners.len());
    let mut local: Vec<[usize; 3]> = Vec::new();
    let mut points: Vec<Vec3> = Vec::new();
    let mut first = 0usize;
    for (f, face) in scan.faces.iter().enumerate() {
        let arity = face.arity as usize;
        // `read_with_tobj` checked that the corners add up to the faces' arities.
        let Some(corners) = g.corners.get(first..first + arity) else {
            break;
        };
        points.clear();
        points.extend(corners.iter().map(|c| g.positions[c.p as usize]));
        local.clear();
        triangulate_polygon(&points, &mut local);
        for tri in &local {
            tri_corners.push(tri.map(|k| (first + k) as u32));
            tri_face.push(f as u32);
        }
        first += arity;
    }
    (tri_corners, tri_face)
}

/// Build the final mesh: triangles, normals (given or computed) and shared vertices; and each
/// triangle's `usemtl` group (an index into `scan.materials`, `NONE` for none).
fn assemble(
    scan: &Scan,
    g: &Geometry,
    crease_deg: f32,
    name: String,
    progress: &mut progress::LoadProgress,
) -> (Mesh, Vec<u32>) {
    progress.stage(2);
    // Weld corners by exact position, so smoothing sees through duplicated vertices (the teapot
    // repeats positions along its patch seams) and across objects/groups.
    let mut weld_of_position = Vec::with_capacity(g.positions.len());
    let mut weld_positions: Vec<Vec3> = Vec::new();
    let mut weld_map: HashMap<[u32; 3], u32> = HashMap::with_capacity(g.positions.len());
    for p in &g.positions {
        // + 0.0 turns -0.0 into +0.0 so both weld together.
        let key = (*p + Vec3::ZERO).to_array().map(f32::to_bits);
        let id = *weld_map.entry(key).or_insert_with(|| {
            weld_positions.push(*p);
            (weld_positions.len() - 1) as u32
        });
        weld_of_position.push(id);
    }

    progress.stage(3);
    let (tri_corners, tri_face) = triangulate_faces(scan, g);
    let tri_welds: Vec<[u32; 3]> =
        tri_corners.iter().map(|t| t.map(|c| weld_of_position[g.corners[c as usize].p as usize])).collect();
    let given_normal = |c: u32| {
        let n = g.corners[c as usize].n;
        if n == NONE { None } else { Some(g.normals[n as usize]).filter(|v| *v != Vec3::ZERO) }
    };
    let need_computed = tri_corners.iter().flatten().any(|&c| given_normal(c).is_none());
    let computed = if need_computed {
        let tris_pos: Vec<[Vec3; 3]> = tri_welds.iter().map(|w| w.map(|i| weld_positions[i as usize])).collect();
        compute_corner_normals(scan, &tri_welds, &tri_face, &tris_pos, weld_positions.len(), crease_deg)
    } else {
        Vec::new()
    };

    progress.stage(4);
    let has_uvs = g.corners.iter().any(|c| c.t != NONE);
    let mut mesh = Mesh { name, has_uvs, indices: Vec::with_capacity(tri_corners.len() * 3), ..Default::default() };
    // At least one vertex per welded position: sized once, not grown by doubling (a 10M-triangle
    // model's map would be rehashed some twenty times).
    let mut vertex_map: HashMap<(u32, u32, [u32; 3]), u32> = HashMap::with_capacity(weld_positions.len());
    for (t, tri) in tri_corners.iter().enumerate() {
        for (j, &c) in tri.iter().enumerate() {
            let corner = g.corners[c as usize];
            let weld = tri_welds[t][j];
            let normal = given_normal(c).or_else(|| computed.get(t * 3 + j).copied()).unwrap_or(Vec3::Y);
            let key = (weld, corner.t, normal.to_array().map(f32::to_bits));
            let index = *vertex_map.entry(key).or_insert_with(|| {
                mesh.positions.push(weld_positions[weld as usize]);
                mesh.normals.push(normal);
                mesh.uvs.push(if corner.t == NONE {
                    Vec2::ZERO
                } else {
                    let t = g.texcoords[corner.t as usize];
                    Vec2::new(t.x, 1.0 - t.y)
                });
                (mesh.positions.len() - 1) as u32
            });
            mesh.indices.push(index);
        }
    }
    let triangle_materials =
        tri_face.iter().map(|&f| scan.faces.get(f as usize).map_or(NONE, |f| f.material)).collect();
    (mesh, triangle_materials)
}

#[cfg(test)]
mod tests;
