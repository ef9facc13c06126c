//! Triangle meshes and OBJ loading (S5, errors S23): the `Mesh` type every later stage uploads,
//! `parse_obj`/`load_obj` (validation, triangulation, normals) and `write_obj` (used by the
//! asset generator).
//!
//! Loading works in three passes, so every error names its line and tobj never sees input it
//! could misread:
//! 1. `scan` checks every line (numbers, component counts, index ranges, sizes), records each
//!    face's arity, smoothing group and which corners carry `vt`/`vn`, and writes a sanitised
//!    copy with absolute indices and nothing but `v`/`vt`/`vn`/`f` lines.
//! 2. tobj reads that copy without triangulating, so its corner list lines up one-to-one with
//!    the scan's corners (one model, faces in file order).
//! 3. `assemble` triangulates polygons, computes missing normals (smoothing groups where the file
//!    has `s` lines, else a crease angle) and welds corners into shared vertices.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use glam::{Vec2, Vec3};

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

/// Polygons with more corners than this are fan-triangulated instead of ear-clipped, which keeps
/// the (cubic worst case) ear clipper bounded on hostile input.
const MAX_EAR_CLIP_CORNERS: usize = 64;

/// Sentinel for "this corner has no texture coordinate / normal index".
const NONE: u32 = u32::MAX;

/// Parse OBJ text. `file` is only used in error messages.
///
/// `crease_angle_deg` is used only where normals are missing and the file has no smoothing
/// groups: edges whose dihedral angle exceeds it stay sharp. NaN means the default; other
/// values are clamped to 0..=180.
pub fn parse_obj(bytes: &[u8], file: &Path, crease_angle_deg: f32) -> Result<Mesh, InputError> {
    parse_obj_limited(bytes, file, crease_angle_deg, LIMITS)
}

fn parse_obj_limited(bytes: &[u8], file: &Path, crease_angle_deg: f32, limits: Limits) -> Result<Mesh, InputError> {
    if bytes.len() > MAX_FILE_BYTES {
        return Err(InputError::new(
            file,
            format!("file is {} bytes; OBJ files over {} bytes are refused", bytes.len(), MAX_FILE_BYTES),
        ));
    }
    let text = decode_utf8(bytes, file)?;
    let scan = scan(text, file, limits)?;
    if scan.faces.is_empty() {
        return Err(InputError::new(file, "no faces (`f` lines) found"));
    }
    let geometry = read_with_tobj(&scan, file)?;
    let crease = if crease_angle_deg.is_nan() { DEFAULT_CREASE_ANGLE_DEG } else { crease_angle_deg.clamp(0.0, 180.0) };
    let name = scan
        .name
        .clone()
        .unwrap_or_else(|| file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
    Ok(assemble(&scan, &geometry, crease, name))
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
// Pass 0: text decoding.

/// The file as UTF-8 text without a byte-order mark, or an error at the first bad byte.
fn decode_utf8<'a>(bytes: &'a [u8], file: &Path) -> Result<&'a str, InputError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    match std::str::from_utf8(bytes) {
        Ok(text) => Ok(text),
        Err(e) => {
            let good = bytes.get(..e.valid_up_to()).unwrap_or_default();
            // The prefix is valid UTF-8 by construction, so this cannot fail.
            let good = std::str::from_utf8(good).unwrap_or_default();
            let line_start = good.rfind('\n').map_or(0, |i| i + 1);
            let line_text = good.get(line_start..).unwrap_or_default();
            let line = good.matches('\n').count() + 1;
            let column = line_text.chars().count() + 1;
            let mut err = InputError::new(file, "not valid UTF-8 text (OBJ files are text)").at(line, column);
            if let Some(keyword) = line_text.split_ascii_whitespace().next() {
                err = err.field(keyword);
            }
            Err(err)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Pass 1: validating scan.

/// One polygon of the file, in file order.
#[derive(Clone, Copy, Debug)]
struct FaceInfo {
    arity: u32,
    /// Smoothing group in force (0 = off).
    group: u32,
}

/// Corner flag: the corner named a texture coordinate.
const HAS_VT: u8 = 1;
/// Corner flag: the corner named a normal.
const HAS_VN: u8 = 2;

/// What the scan learned, plus the sanitised text handed to tobj.
struct Scan {
    clean: String,
    faces: Vec<FaceInfo>,
    /// One entry per corner, in file order: `HAS_VT | HAS_VN` bits.
    corner_flags: Vec<u8>,
    /// The file has at least one `s` line, so smoothing groups decide where normals are smooth.
    has_groups: bool,
    name: Option<String>,
}

/// Where a line is, for error messages.
struct At<'a> {
    file: &'a Path,
    number: usize,
    text: &'a str,
}

impl At<'_> {
    /// An error at the token starting `offset` bytes into the line.
    fn err(&self, offset: usize, field: &str, message: impl Into<String>) -> InputError {
        let column = self.text.get(..offset).map_or(0, |s| s.chars().count()) + 1;
        InputError::new(self.file, message).at(self.number, column).field(field)
    }
}

/// A token for an error message, shortened so a hostile megabyte-long token stays readable.
fn show(token: &str) -> String {
    const MAX: usize = 32;
    if token.chars().count() <= MAX {
        token.to_owned()
    } else {
        let short: String = token.chars().take(MAX).collect();
        format!("{short}...")
    }
}

/// The statement's tokens with their byte offsets; a token starting with `#` ends the line. At
/// most `MAX_TOKENS` are kept, so one enormous line cannot make us allocate without bound.
fn tokenize<'a>(line: &'a str, out: &mut Vec<(usize, &'a str)>) {
    const MAX_TOKENS: usize = MAX_FACE_ARITY + 2;
    out.clear();
    let bytes = line.as_bytes();
    let mut i = 0;
    while i < bytes.len() && out.len() < MAX_TOKENS {
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if i >= bytes.len() || bytes[i] == b'#' {
            break;
        }
        let start = i;
        while i < bytes.len() && !bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        // Token boundaries sit on ASCII whitespace, so they are char boundaries.
        if let Some(token) = line.get(start..i) {
            out.push((start, token));
        }
    }
}

fn parse_coordinate(at: &At, offset: usize, field: &str, token: &str) -> Result<f32, InputError> {
    if token == "\\" {
        return Err(at.err(offset, field, "line continuation (`\\`) is not supported"));
    }
    match token.parse::<f32>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(at.err(
            offset,
            field,
            format!("`{}` is not a finite number (NaN, infinity and values beyond f32 range are refused)", show(token)),
        )),
        Err(_) => Err(at.err(offset, field, format!("`{}` is not a number", show(token)))),
    }
}

/// Which kind of element a face index points at, for resolving and for messages.
#[derive(Clone, Copy)]
enum IndexKind {
    Position,
    Texcoord,
    Normal,
}

impl IndexKind {
    fn what(self) -> &'static str {
        match self {
            IndexKind::Position => "vertex position (`v`)",
            IndexKind::Texcoord => "texture coordinate (`vt`)",
            IndexKind::Normal => "normal (`vn`)",
        }
    }
}

/// A 1-based or negative (relative) OBJ index resolved against the `count` elements defined so
/// far, as a 0-based index.
fn resolve_index(at: &At, offset: usize, token: &str, count: usize, kind: IndexKind) -> Result<u32, InputError> {
    let out_of_range = || {
        at.err(offset, "f", format!("index {} is out of range: {} {} defined so far", show(token), count, kind.what()))
    };
    let value: i64 = match token.parse() {
        Ok(v) => v,
        Err(_) => {
            let digits = token.strip_prefix(['-', '+']).unwrap_or(token);
            if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
                return Err(out_of_range());
            }
            return Err(at.err(offset, "f", format!("`{}` is not an index (expected an integer)", show(token))));
        }
    };
    let count_i = i64::try_from(count).unwrap_or(i64::MAX);
    let zero_based = if value == 0 {
        return Err(at.err(
            offset,
            "f",
            format!(
                "index 0 is invalid for a {}: OBJ indices start at 1 (negative ones count back from the last)",
                kind.what()
            ),
        ));
    } else if value > 0 {
        if value > count_i {
            return Err(out_of_range());
        }
        value - 1
    } else {
        if value < -count_i {
            return Err(out_of_range());
        }
        count_i + value
    };
    u32::try_from(zero_based).map_err(|_| out_of_range())
}

/// Check every line and build the sanitised copy for tobj.
fn scan(text: &str, file: &Path, limits: Limits) -> Result<Scan, InputError> {
    let mut out = Scan {
        clean: String::with_capacity(text.len() + text.len() / 8),
        faces: Vec::new(),
        corner_flags: Vec::new(),
        has_groups: false,
        name: None,
    };
    let mut group_name: Option<String> = None;
    let (mut n_v, mut n_vt, mut n_vn) = (0usize, 0usize, 0usize);
    let mut group = 0u32;
    let mut tokens: Vec<(usize, &str)> = Vec::new();
    let mut resolved: Vec<(u32, u32, u32)> = Vec::new();

    for (i, raw) in text.split('\n').enumerate() {
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        tokenize(line, &mut tokens);
        let Some(&(kw_off, keyword)) = tokens.first() else {
            continue;
        };
        let at = At { file, number: i + 1, text: line };
        let args = tokens.get(1..).unwrap_or_default();
        match keyword {
            "v" => {
                if n_v >= limits.elements {
                    return Err(at.err(kw_off, keyword, format!("more than {} vertex positions", limits.elements)));
                }
                if !matches!(args.len(), 3 | 4 | 6) {
                    return Err(wrong_count(
                        &at,
                        kw_off,
                        keyword,
                        args,
                        "3 coordinates x y z (optionally a weight w, or a colour r g b)",
                    ));
                }
                let mut xyz = [0.0f32; 3];
                for (slot, &(off, tok)) in xyz.iter_mut().zip(args) {
                    *slot = parse_coordinate(&at, off, keyword, tok)?;
                }
                for &(off, tok) in args.get(3..).unwrap_or_default() {
                    parse_coordinate(&at, off, keyword, tok)?;
                }
                out.clean.push('v');
                if let [_, _, _, (w_off, w_tok)] = args {
                    // tobj divides by w; check that the result stays finite first.
                    let w = parse_coordinate(&at, *w_off, keyword, w_tok)?;
                    if w == 0.0 || xyz.iter().any(|c| !(c / w).is_finite()) {
                        return Err(at.err(
                            *w_off,
                            keyword,
                            format!("weight w = {} would make the position non-finite", show(w_tok)),
                        ));
                    }
                    for (_, tok) in args {
                        out.clean.push(' ');
                        out.clean.push_str(tok);
                    }
                } else {
                    // Vertex colours are dropped: materials come from the scene file.
                    for (_, tok) in args.iter().take(3) {
                        out.clean.push(' ');
                        out.clean.push_str(tok);
                    }
                }
                out.clean.push('\n');
                n_v += 1;
            }
            "vt" => {
                if n_vt >= limits.elements {
                    return Err(at.err(kw_off, keyword, format!("more than {} texture coordinates", limits.elements)));
                }
                if !(1..=3).contains(&args.len()) {
                    return Err(wrong_count(&at, kw_off, keyword, args, "1 to 3 coordinates u [v [w]]"));
                }
                for &(off, tok) in args {
                    parse_coordinate(&at, off, keyword, tok)?;
                }
                out.clean.push_str("vt");
                for (_, tok) in args.iter().take(2) {
                    out.clean.push(' ');
                    out.clean.push_str(tok);
                }
                if args.len() == 1 {
                    out.clean.push_str(" 0");
                }
                out.clean.push('\n');
                n_vt += 1;
            }
            "vn" => {
                if n_vn >= limits.elements {
                    return Err(at.err(kw_off, keyword, format!("more than {} normals", limits.elements)));
                }
                if args.len() != 3 {
                    return Err(wrong_count(&at, kw_off, keyword, args, "3 components x y z"));
                }
                out.clean.push_str("vn");
                for &(off, tok) in args {
                    parse_coordinate(&at, off, keyword, tok)?;
                    out.clean.push(' ');
                    out.clean.push_str(tok);
                }
                out.clean.push('\n');
                n_vn += 1;
            }
            "f" | "fo" => {
                if args.len() < 3 {
                    return Err(at.err(
                        kw_off,
                        "f",
                        format!("a face needs at least 3 vertices, this one has {}", args.len()),
                    ));
                }
                if args.len() > MAX_FACE_ARITY {
                    return Err(at.err(kw_off, "f", format!("a face may have at most {MAX_FACE_ARITY} vertices")));
                }
                if out.corner_flags.len() + args.len() > limits.corners {
                    return Err(at.err(
                        kw_off,
                        "f",
                        format!("more than {} face vertices in the file (size limit)", limits.corners),
                    ));
                }
                resolved.clear();
                for &(off, tok) in args {
                    let mut parts = tok.split('/');
                    let mut part_off = off;
                    let mut next_part = || {
                        let part = parts.next()?;
                        let this = part_off;
                        part_off += part.len() + 1;
                        Some((this, part))
                    };
                    let (v_off, v_tok) = next_part().unwrap_or((off, ""));
                    if v_tok.is_empty() {
                        return Err(at.err(v_off, "f", format!("`{}` has no vertex index", show(tok))));
                    }
                    let v = resolve_index(&at, v_off, v_tok, n_v, IndexKind::Position)?;
                    let mut vt = NONE;
                    let mut vn = NONE;
                    if let Some((t_off, t_tok)) = next_part()
                        && !t_tok.is_empty()
                    {
                        vt = resolve_index(&at, t_off, t_tok, n_vt, IndexKind::Texcoord)?;
                    }
                    if let Some((n_off, n_tok)) = next_part()
                        && !n_tok.is_empty()
                    {
                        vn = resolve_index(&at, n_off, n_tok, n_vn, IndexKind::Normal)?;
                    }
                    if let Some((x_off, _)) = next_part() {
                        return Err(at.err(
                            x_off,
                            "f",
                            format!("`{}` has more than 3 `/`-separated indices (v/vt/vn)", show(tok)),
                        ));
                    }
                    resolved.push((v, vt, vn));
                }
                out.clean.push('f');
                for &(v, vt, vn) in &resolved {
                    let flags = u8::from(vt != NONE) * HAS_VT + u8::from(vn != NONE) * HAS_VN;
                    out.corner_flags.push(flags);
                    let (v, vt, vn) = (u64::from(v) + 1, u64::from(vt).wrapping_add(1), u64::from(vn).wrapping_add(1));
                    // Writing to a String cannot fail.
                    let _ = match flags {
                        0 => write!(out.clean, " {v}"),
                        HAS_VT => write!(out.clean, " {v}/{vt}"),
                        HAS_VN => write!(out.clean, " {v}//{vn}"),
                        _ => write!(out.clean, " {v}/{vt}/{vn}"),
                    };
                }
                out.clean.push('\n');
                out.faces.push(FaceInfo { arity: resolved.len() as u32, group });
            }
            "s" => {
                let [(off, tok)] = args else {
                    return Err(wrong_count(&at, kw_off, keyword, args, "one value: a group number or `off`"));
                };
                out.has_groups = true;
                group = if tok.eq_ignore_ascii_case("off") {
                    0
                } else {
                    tok.parse::<u32>().map_err(|_| {
                        at.err(
                            *off,
                            keyword,
                            format!(
                                "`{}` is not a smoothing group (expected a non-negative integer or `off`)",
                                show(tok)
                            ),
                        )
                    })?
                };
            }
            "o" | "g" => {
                let name =
                    line.get(kw_off + keyword.len()..).unwrap_or_default().split('#').next().unwrap_or_default().trim();
                if !name.is_empty() {
                    if keyword == "o" && out.name.is_none() {
                        out.name = Some(name.to_owned());
                    } else if keyword == "g" && group_name.is_none() && name != "default" {
                        group_name = Some(name.to_owned());
                    }
                }
            }
            // Materials come from the scene file; free-form geometry, points and lines are not
            // drawn. All of these are legal OBJ and tolerated.
            "mtllib" | "usemtl" | "l" | "p" | "vp" | "cstype" | "deg" | "bmat" | "step" | "curv" | "curv2" | "surf"
            | "parm" | "trim" | "hole" | "scrv" | "sp" | "end" | "con" | "mg" | "bevel" | "c_interp" | "d_interp"
            | "lod" | "maplib" | "usemap" | "shadow_obj" | "trace_obj" | "ctech" | "stech" | "call" | "csh" => {}
            _ => {
                log::debug!("{}:{}: ignoring unknown OBJ statement `{}`", file.display(), at.number, show(keyword));
            }
        }
    }
    if out.name.is_none() {
        out.name = group_name;
    }
    Ok(out)
}

/// An error for a statement with the wrong number of components: at the first extra token
/// where there are too many, else at the keyword.
fn wrong_count(at: &At, kw_off: usize, keyword: &str, args: &[(usize, &str)], expected: &str) -> InputError {
    let msg = format!("expected {expected}, found {} value(s)", args.len());
    let max = match keyword {
        "v" => 6,
        "vt" => 3,
        "vn" => 3,
        _ => 1,
    };
    match args.get(max) {
        Some(&(off, _)) => at.err(off, keyword, msg),
        None => at.err(kw_off, keyword, msg),
    }
}

// ---------------------------------------------------------------------------------------------
// Pass 2: tobj.

/// One face corner after tobj: indices into `Geometry`'s arrays (`NONE` where absent).
#[derive(Clone, Copy, Debug)]
struct Corner {
    p: u32,
    t: u32,
    n: u32,
}

struct Geometry {
    positions: Vec<Vec3>,
    texcoords: Vec<Vec2>,
    /// Unit normals as given; `Vec3::ZERO` where the file's normal cannot be normalised.
    normals: Vec<Vec3>,
    corners: Vec<Corner>,
}

fn read_with_tobj(scan: &Scan, file: &Path) -> Result<Geometry, InputError> {
    // tobj's optional features add fields; the struct update keeps this compiling if another
    // crate in the build turns them on.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // Materials come from the scene file: a missing or broken .mtl must not fail the model
    // (the sanitised text has no `mtllib` lines, so this is only a safeguard).
    let (models, _materials) = tobj::load_obj_buf(&mut scan.clean.as_bytes(), &options, |_| Ok(Default::default()))
        .map_err(|e| InputError::new(file, format!("OBJ reader failed after validation: {e}")))?;

    let mismatch = || InputError::new(file, "internal error: the OBJ reader's faces do not match the validated file");
    let mut g = Geometry {
        positions: Vec::new(),
        texcoords: Vec::new(),
        normals: Vec::new(),
        corners: Vec::with_capacity(scan.corner_flags.len()),
    };
    for model in &models {
        let m = &model.mesh;
        let corners = m.indices.len();
        if (!m.texcoord_indices.is_empty() && m.texcoord_indices.len() != corners)
            || (!m.normal_indices.is_empty() && m.normal_indices.len() != corners)
        {
            return Err(mismatch());
        }
        let base = |len: usize| u32::try_from(len).map_err(|_| mismatch());
        let (p0, t0, n0) = (base(g.positions.len())?, base(g.texcoords.len())?, base(g.normals.len())?);
        g.positions.extend(m.positions.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        g.texcoords.extend(m.texcoords.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])));
        g.normals.extend(m.normals.chunks_exact(3).map(|c| {
            // Scaled first, so that huge or tiny (but finite) normals still normalise.
            let v = Vec3::new(c[0], c[1], c[2]);
            (v / v.abs().max_element()).try_normalize().unwrap_or(Vec3::ZERO)
        }));
        for k in 0..corners {
            let flags = *scan.corner_flags.get(g.corners.len()).ok_or_else(mismatch)?;
            let p = m.indices.get(k).ok_or_else(mismatch)?.saturating_add(p0);
            let t = match m.texcoord_indices.get(k) {
                Some(&t) if flags & HAS_VT != 0 => t.saturating_add(t0),
                _ => NONE,
            };
            let n = match m.normal_indices.get(k) {
                Some(&n) if flags & HAS_VN != 0 => n.saturating_add(n0),
                _ => NONE,
            };
            g.corners.push(Corner { p, t, n });
        }
        let arities_ok = if m.face_arities.is_empty() {
            corners % 3 == 0
        } else {
            m.face_arities.iter().map(|&a| a as usize).sum::<usize>() == corners
        };
        if !arities_ok {
            return Err(mismatch());
        }
    }
    let bad_index = g.corners.iter().any(|c| {
        c.p as usize >= g.positions.len()
            || (c.t != NONE && c.t as usize >= g.texcoords.len())
            || (c.n != NONE && c.n as usize >= g.normals.len())
    });
    if g.corners.len() != scan.corner_flags.len() || bad_index {
        return Err(mismatch());
    }
    Ok(g)
}

// ---------------------------------------------------------------------------------------------
// Pass 3: triangulation, normals, welding.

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
fn triangulate_polygon(points: &[Vec3], out: &mut Vec<[usize; 3]>) {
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
        let degenerate = !(len.is_finite() && len > 1e-6 * longest);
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
            t.unit.push(Some(cross / len));
            t.angle.push([corner(a, b, c), corner(b, c, a), corner(c, a, b)]);
            t.area.push(cross);
        }
    }
    t
}

/// A normal per triangle corner for files without (usable) normals.
fn compute_corner_normals(
    scan: &Scan,
    tri_welds: &[[u32; 3]],
    tri_face: &[u32],
    tris_pos: &[[Vec3; 3]],
    weld_count: usize,
    crease_deg: f32,
) -> Vec<Vec3> {
    let tn = triangle_normals(tris_pos);
    let n_tris = tri_welds.len();

    // Fallback for corners whose cluster sums to nothing: everything at that position, then +Y.
    let mut at_position = vec![Vec3::ZERO; weld_count];
    for (t, welds) in tri_welds.iter().enumerate() {
        if let Some(n) = tn.unit[t] {
            for j in 0..3 {
                at_position[welds[j] as usize] += n * tn.angle[t][j];
            }
        }
    }
    let position_normal = |w: u32| at_position[w as usize].try_normalize().unwrap_or(Vec3::Y);

    let mut out = vec![Vec3::Y; n_tris * 3];
    if scan.has_groups {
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
        for (t, &f) in tri_face.iter().enumerate() {
            let group = scan.faces[f as usize].group;
            let face_normal = face_sum[f as usize].try_normalize();
            for j in 0..3 {
                let w = tri_welds[t][j];
                let n = if group == 0 {
                    face_normal
                } else {
                    group_sum.get(&(w, group)).and_then(|s| s.try_normalize()).or(face_normal)
                };
                out[t * 3 + j] = n.unwrap_or_else(|| position_normal(w));
            }
        }
        return out;
    }

    // Crease angle: corners of the same position are joined across every edge whose two faces
    // meet at no more than the crease angle, and within each polygon.
    let mut sets = DisjointSets::new(n_tris * 3);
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

    let cos_crease = crease_deg.to_radians().cos();
    // (edge key, triangle, local corner of the edge's first vertex), sorted so triangles that
    // share an edge sit together: O(n log n) with no hash map.
    let mut edges: Vec<(u64, u32, u8)> = Vec::with_capacity(n_tris * 3);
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

    let mut sums = vec![Vec3::ZERO; n_tris * 3];
    for t in 0..n_tris {
        if let Some(n) = tn.unit[t] {
            for j in 0..3 {
                let root = sets.find((t * 3 + j) as u32);
                sums[root as usize] += n * tn.angle[t][j];
            }
        }
    }
    for t in 0..n_tris {
        for j in 0..3 {
            let root = sets.find((t * 3 + j) as u32);
            out[t * 3 + j] =
                sums[root as usize].try_normalize().or(tn.unit[t]).unwrap_or_else(|| position_normal(tri_welds[t][j]));
        }
    }
    out
}

/// Build the final mesh: triangles, normals (given or computed) and shared vertices.
fn assemble(scan: &Scan, g: &Geometry, crease_deg: f32, name: String) -> Mesh {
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

    // Triangulate, keeping each triangle's face.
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

    let has_uvs = g.corners.iter().any(|c| c.t != NONE);
    let mut mesh = Mesh { name, has_uvs, indices: Vec::with_capacity(tri_corners.len() * 3), ..Default::default() };
    let mut vertex_map: HashMap<(u32, u32, [u32; 3]), u32> = HashMap::new();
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
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn testdata() -> Option<PathBuf> {
        crate::testing::corpus("obj")
    }

    fn parse(text: &str) -> Result<Mesh, InputError> {
        parse_obj(text.as_bytes(), Path::new("test.obj"), DEFAULT_CREASE_ANGLE_DEG)
    }

    fn tri(mesh: &Mesh, t: usize) -> [usize; 3] {
        [mesh.indices[3 * t] as usize, mesh.indices[3 * t + 1] as usize, mesh.indices[3 * t + 2] as usize]
    }

    /// Structural invariants every loaded mesh must have.
    fn assert_well_formed(mesh: &Mesh) {
        let n = mesh.positions.len();
        assert_eq!(mesh.normals.len(), n);
        assert_eq!(mesh.uvs.len(), n);
        assert_eq!(mesh.indices.len() % 3, 0);
        assert!(mesh.indices.iter().all(|&i| (i as usize) < n));
        for v in &mesh.normals {
            assert!(v.is_finite(), "non-finite normal {v}");
            assert!((v.length() - 1.0).abs() < 1e-4, "normal {v} not unit");
        }
        assert!(mesh.positions.iter().all(|p| p.is_finite()));
        assert!(mesh.uvs.iter().all(|t| t.is_finite()));
    }

    // --- File formats and counts -------------------------------------------------------------

    /// Suzanne: if quads were not split into two triangles each, the count would be off; if the
    /// file's normals were replaced by computed ones, some vertex would not match its `vn`.
    #[test]
    fn suzanne_uses_given_normals_and_splits_quads() {
        let Some(dir) = testdata() else { return };
        let path = dir.join("suzanne.obj");
        let text = std::fs::read_to_string(&path).unwrap();
        let mesh = load_obj(&path, DEFAULT_CREASE_ANGLE_DEG).unwrap();
        assert_well_formed(&mesh);
        let (mut tris, mut quads) = (0, 0);
        let mut v = Vec::new();
        let mut vn = Vec::new();
        for line in text.lines() {
            let mut w = line.split_whitespace();
            match w.next() {
                Some("v") => v.push(Vec3::from_array([0, 1, 2].map(|_| w.next().unwrap().parse().unwrap()))),
                Some("vn") => vn.push(Vec3::from_array([0, 1, 2].map(|_| w.next().unwrap().parse::<f32>().unwrap()))),
                Some("f") => match w.count() {
                    3 => tris += 1,
                    4 => quads += 1,
                    n => panic!("unexpected {n}-gon"),
                },
                _ => {}
            }
        }
        assert_eq!((tris, quads), (32, 468));
        assert_eq!(mesh.triangle_count(), tris + 2 * quads);
        // In this file vertex i uses normal i.
        let mut normal_at: HashMap<[u32; 3], Vec<Vec3>> = HashMap::new();
        for (p, n) in v.iter().zip(&vn) {
            normal_at.entry(p.to_array().map(f32::to_bits)).or_default().push(n.normalize());
        }
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            let file_normals = &normal_at[&p.to_array().map(f32::to_bits)];
            assert!(file_normals.iter().any(|f| f.dot(*n) > 1.0 - 1e-6), "normal {n} at {p} is not one of the file's");
        }
        assert!(mesh.positions.len() <= v.len());
    }

    /// Files without normals: if any normal were NaN, zero or unnormalised, or faces were lost,
    /// these would fail. Counts come from the files' own `f` lines.
    #[test]
    fn corpus_models_load_with_unit_normals() {
        let Some(dir) = testdata() else { return };
        for (file, triangles, has_uvs) in [
            ("teapot.obj", 6320, false),
            ("cow.obj", 5804, false),
            ("stanford-bunny.obj", 69_451, false),
            ("spot.obj", 5856, true),
            ("woody.obj", 1267, false),
            ("fandisk.obj", 12_946, false),
        ] {
            let start = std::time::Instant::now();
            let mesh = load_obj(&dir.join(file), DEFAULT_CREASE_ANGLE_DEG).unwrap_or_else(|e| panic!("{e}"));
            println!("{file}: {:?}", start.elapsed());
            assert_well_formed(&mesh);
            assert_eq!(mesh.triangle_count(), triangles, "{file}");
            assert_eq!(mesh.has_uvs, has_uvs, "{file}");
        }
    }

    /// Spot has texture coordinates: if v were not flipped to image convention or uvs were lost,
    /// the vertex uvs would not match 1 - v of the file.
    #[test]
    fn spot_uvs_are_flipped_to_image_convention() {
        let Some(dir) = testdata() else { return };
        let path = dir.join("spot.obj");
        let text = std::fs::read_to_string(&path).unwrap();
        let file_uvs: Vec<Vec2> = text
            .lines()
            .filter_map(|l| l.strip_prefix("vt "))
            .map(|l| {
                let mut w = l.split_whitespace().map(|x| x.parse::<f32>().unwrap());
                Vec2::new(w.next().unwrap(), 1.0 - w.next().unwrap())
            })
            .collect();
        let mesh = load_obj(&path, DEFAULT_CREASE_ANGLE_DEG).unwrap();
        for uv in &mesh.uvs {
            assert!(file_uvs.iter().any(|f| (*f - *uv).abs().max_element() < 1e-6), "uv {uv} not from the file");
        }
    }

    /// The bunny's 70k triangles: a quadratic step anywhere would blow this budget even in a
    /// debug build (release is far faster still).
    #[test]
    fn bunny_loads_fast() {
        let Some(dir) = testdata() else { return };
        let bytes = std::fs::read(dir.join("stanford-bunny.obj")).unwrap();
        let start = std::time::Instant::now();
        let mesh = parse_obj(&bytes, Path::new("bunny.obj"), DEFAULT_CREASE_ANGLE_DEG).unwrap();
        let elapsed = start.elapsed();
        println!("bunny: {elapsed:?}, {} vertices", mesh.positions.len());
        assert_eq!(mesh.triangle_count(), 69_451);
        let budget = if cfg!(debug_assertions) { 10.0 } else { 1.0 };
        assert!(elapsed.as_secs_f64() < budget, "bunny took {elapsed:?}");
    }

    // --- Computed normals ----------------------------------------------------------------------

    fn geometric_normal(mesh: &Mesh, t: usize) -> Vec3 {
        let [a, b, c] = tri(mesh, t).map(|i| mesh.positions[i]);
        (b - a).cross(c - a).normalize_or_zero()
    }

    /// Fandisk is a CAD part: if creases were smoothed over, the corners of two faces meeting at
    /// more than 60° would share one averaged normal; if nothing were smoothed, every vertex
    /// would be split. Also, every vertex normal should be close to its own face's normal.
    #[test]
    fn fandisk_keeps_sharp_edges() {
        let Some(dir) = testdata() else { return };
        let path = dir.join("fandisk.obj");
        let mesh = load_obj(&path, DEFAULT_CREASE_ANGLE_DEG).unwrap();
        let smooth = load_obj(&path, 180.0).unwrap();
        assert_well_formed(&mesh);
        // Map each position-edge to its triangles.
        let key = |p: Vec3| p.to_array().map(f32::to_bits);
        let mut edge_tris: HashMap<([u32; 3], [u32; 3]), Vec<usize>> = HashMap::new();
        for t in 0..mesh.triangle_count() {
            let v = tri(&mesh, t);
            for j in 0..3 {
                let (a, b) = (key(mesh.positions[v[j]]), key(mesh.positions[v[(j + 1) % 3]]));
                edge_tris.entry((a.min(b), a.max(b))).or_default().push(t);
            }
        }
        let (mut sharp, mut smooth_edges) = (0, 0);
        for ((a, _), tris) in &edge_tris {
            let &[t1, t2] = tris.as_slice() else { continue };
            let (n1, n2) = (geometric_normal(&mesh, t1), geometric_normal(&mesh, t2));
            let corner = |t: usize| tri(&mesh, t).into_iter().find(|&i| key(mesh.positions[i]) == *a).unwrap();
            let (c1, c2) = (corner(t1), corner(t2));
            if n1.dot(n2) < 60f32.to_radians().cos() - 0.05 {
                sharp += 1;
                assert_ne!(c1, c2, "corners across a sharp edge share a vertex");
                assert!(mesh.normals[c1].dot(n1) > mesh.normals[c1].dot(n2));
                assert!(mesh.normals[c2].dot(n2) > mesh.normals[c2].dot(n1));
            } else if n1.dot(n2) > 20f32.to_radians().cos() {
                smooth_edges += 1;
                assert_eq!(c1, c2, "corners across a gentle edge are not smoothed");
            }
        }
        assert!(sharp > 100, "only {sharp} sharp edges found");
        assert!(smooth_edges > 10_000, "only {smooth_edges} smooth edges found");
        assert!(mesh.positions.len() > smooth.positions.len() + 100);
    }

    /// A UV sphere written without normals: computed normals must be the radial direction; if
    /// the weighting, the welding across the uv seam or the crease test were wrong, some would
    /// be off by more than a degree.
    #[test]
    fn computed_sphere_normals_are_radial() {
        let mut sphere =
            super::super::primitives::build(super::super::primitives::Primitive::Sphere { segments: 48, rings: 24 });
        sphere.normals.clear();
        let text = write_obj(&sphere);
        assert!(!text.contains("vn "));
        let mesh = parse(&text).unwrap();
        assert_well_formed(&mesh);
        let cos_1deg = 1f32.to_radians().cos();
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            assert!(n.dot(p.normalize()) > cos_1deg, "normal {n} at {p} is not radial");
        }
    }

    const CUBE_POSITIONS: &str = "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\n\
                                  v -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n";
    const CUBE_FACES: &str = "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

    /// `s off`: every face is flat, so each normal is an axis; smoothing across faces would give
    /// diagonal corner normals. Also checks that the crease default alone keeps a cube flat.
    #[test]
    fn smoothing_group_off_is_flat() {
        for header in ["s off\n", "s 0\n", ""] {
            let mesh = parse(&format!("{CUBE_POSITIONS}{header}{CUBE_FACES}")).unwrap();
            assert_well_formed(&mesh);
            assert_eq!(mesh.triangle_count(), 12);
            assert_eq!(mesh.positions.len(), 24, "header {header:?}");
            for n in &mesh.normals {
                assert!((n.abs().max_element() - 1.0).abs() < 1e-6, "{n} not an axis");
            }
            for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
                assert!(p.dot(*n) > 0.0, "inward normal {n} at {p}");
            }
        }
    }

    /// `s 1` on all faces: corners are smoothed over the three faces meeting there (the corner
    /// direction), even though the dihedral angle is 90° (groups override the crease angle).
    #[test]
    fn smoothing_group_one_smooths_corners() {
        let mesh = parse(&format!("{CUBE_POSITIONS}s 1\n{CUBE_FACES}")).unwrap();
        assert_well_formed(&mesh);
        assert_eq!(mesh.positions.len(), 8);
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            assert!(n.dot(p.normalize()) > 1.0 - 1e-5, "normal {n} at {p}");
        }
        // Two groups: the top face in its own group stays separate from the sides.
        let faces: Vec<&str> = CUBE_FACES.lines().collect();
        let text = format!(
            "{CUBE_POSITIONS}s 1\n{}\n{}\n{}\n{}\n{}\ns 2\n{}\n",
            faces[0], faces[1], faces[2], faces[3], faces[5], faces[4]
        );
        let mesh = parse(&text).unwrap();
        assert_eq!(mesh.positions.len(), 12);
    }

    /// Degenerate input: a zero-area triangle and repeated corners must never yield NaN; the
    /// degenerate face takes its neighbour's normal.
    #[test]
    fn degenerate_triangles_get_finite_normals() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 3 3 3\n";
        let mesh = parse(text).unwrap();
        assert_well_formed(&mesh);
        assert_eq!(mesh.triangle_count(), 3);
        // Only degenerate triangles: +Y fallback.
        let mesh = parse("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap();
        assert_well_formed(&mesh);
        assert!(mesh.normals.iter().all(|n| *n == Vec3::Y));
        // A zero normal in the file is replaced by a computed one; huge and tiny ones are
        // normalised without overflow.
        let mesh = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3//1\n").unwrap();
        assert_well_formed(&mesh);
        assert!(mesh.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
        let mesh = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 3e38 3e38\nvn 1e-40 0 0\nf 1//1 2//1 3//2\n").unwrap();
        assert_well_formed(&mesh);
    }

    // --- Syntax --------------------------------------------------------------------------------

    /// All face forms, negative indices, polygons, several objects and mtllib/usemtl: if any
    /// were misread, positions/uvs/normals or counts would differ.
    #[test]
    fn face_forms_groups_and_materials() {
        let text = "\u{feff}# comment\nmtllib missing.mtl\no first\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
                    vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n\
                    usemtl nowhere\nf 1 2 3\nf 1/1 3/3 4/4\ng second\nf 1//1 2//1 3//1 # inline\n\
                    f -4/-4/-1 -3/-3/-1 -2/-2/-1 -1/-1/-1\nusemtl\nl 1 2 3\np 1\n\
                    v 0 0 1\nv 1 0 1 2\nv 0 1 1 0.5 0.5 0.5\nf 5 6 7\n";
        let mesh = parse(text).unwrap();
        assert_well_formed(&mesh);
        assert_eq!(mesh.name, "first");
        assert_eq!(mesh.triangle_count(), 1 + 1 + 1 + 2 + 1);
        assert!(mesh.has_uvs);
        // Corners without `vt` get (0, 0), not a neighbour's coordinate.
        assert!(tri(&mesh, 0).iter().all(|&i| mesh.uvs[i] == Vec2::ZERO));
        // Weighted v: (1, 0, 1) / 2.
        assert!(mesh.positions.contains(&Vec3::new(0.5, 0.0, 0.5)));
        // Image convention: file (1, 1) becomes (1, 0).
        let top_right = (0..mesh.positions.len())
            .find(|&i| mesh.positions[i] == Vec3::new(1.0, 1.0, 0.0) && mesh.uvs[i] != Vec2::ZERO)
            .unwrap();
        assert_eq!(mesh.uvs[top_right], Vec2::new(1.0, 0.0));
        // Counter-clockwise order as in the file: the first triangle faces +Z.
        let [a, b, c] = tri(&mesh, 0).map(|i| mesh.positions[i]);
        assert!((b - a).cross(c - a).z > 0.0);
        // No crash on a file that has only objects, or on CRLF line ends.
        let crlf = parse("v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n").unwrap();
        assert_eq!(crlf.triangle_count(), 1);
    }

    /// A concave polygon (an L shape): a fan from the reflex corner's neighbour would create
    /// triangles outside the polygon and flipped normals; ear clipping keeps all +Z and the
    /// total area equal to the polygon's.
    #[test]
    fn concave_polygons_are_ear_clipped() {
        let text = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nf 3 4 5 6 1 2\n";
        let mesh = parse(text).unwrap();
        assert_eq!(mesh.triangle_count(), 4);
        let mut area = 0.0;
        for t in 0..4 {
            let [a, b, c] = tri(&mesh, t).map(|i| mesh.positions[i]);
            let n = (b - a).cross(c - a);
            assert!(n.z > 0.0, "triangle {t} flipped");
            area += n.z / 2.0;
        }
        assert!((area - 3.0).abs() < 1e-6);
    }

    /// write_obj then parse_obj: if indices were off by one, vt not flipped back or normals
    /// dropped, the triangles would not match.
    #[test]
    fn write_obj_round_trips() {
        use super::super::primitives::{Primitive, build};
        for p in [Primitive::Cube, Primitive::Sphere { segments: 16, rings: 8 }, Primitive::Cone { segments: 12 }] {
            let mesh = build(p);
            let back = parse(&write_obj(&mesh)).unwrap();
            assert_eq!(back.triangle_count(), mesh.triangle_count());
            assert_eq!(back.has_uvs, mesh.has_uvs);
            assert_eq!(back.name, mesh.name);
            for t in 0..mesh.triangle_count() {
                for (i, k) in tri(&mesh, t).into_iter().zip(tri(&back, t)) {
                    assert_eq!(mesh.positions[i], back.positions[k]);
                    assert!((mesh.normals[i] - back.normals[k]).length() < 1e-6);
                    assert!((mesh.uvs[i] - back.uvs[k]).length() < 1e-6);
                }
            }
        }
    }

    // --- Errors (S23) --------------------------------------------------------------------------

    fn err(text: &[u8]) -> InputError {
        match parse_obj(text, Path::new("bad.obj"), DEFAULT_CREASE_ANGLE_DEG) {
            Ok(_) => panic!("accepted bad input {:?}", String::from_utf8_lossy(text)),
            Err(e) => e,
        }
    }

    /// Each malformed line must be reported at its line and the offending token's column with
    /// the statement as field; a wrong place or a panic fails the case.
    #[test]
    fn errors_name_line_column_and_field() {
        let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        let cases: Vec<(String, usize, usize, &str, &str)> = vec![
            ("v 0 0 0\nv 1 x 0\n".into(), 2, 5, "v", "not a number"),
            ("v 0 0\n".into(), 1, 1, "v", "expected 3 coordinates"),
            ("v 0 0 0 1 2 3 4\n".into(), 1, 15, "v", "expected 3 coordinates"),
            ("v 0 nan 0\n".into(), 1, 5, "v", "not a finite number"),
            ("v inf 0 0\n".into(), 1, 3, "v", "not a finite number"),
            ("v 1e39 0 0\n".into(), 1, 3, "v", "not a finite number"),
            ("v 1 0 0 0\n".into(), 1, 9, "v", "weight"),
            ("vt 0.5 zz\n".into(), 1, 8, "vt", "not a number"),
            ("vt\n".into(), 1, 1, "vt", "expected 1 to 3"),
            ("vn 0 1\n".into(), 1, 1, "vn", "expected 3 components"),
            ("  vn 0 1 -inf\n".into(), 1, 10, "vn", "not a finite number"),
            (format!("{tri}f 1 2 0\n"), 4, 7, "f", "index 0"),
            (format!("{tri}f 1 2 4\n"), 4, 7, "f", "out of range"),
            (format!("{tri}f 1 2 -4\n"), 4, 7, "f", "out of range"),
            (format!("{tri}f 1 2 1000000000000\n"), 4, 7, "f", "out of range"),
            (format!("{tri}f 1 2 99999999999999999999999999\n"), 4, 7, "f", "out of range"),
            (format!("{tri}f 1 2\n"), 4, 1, "f", "at least 3"),
            (format!("{tri}f\n"), 4, 1, "f", "at least 3"),
            (format!("{tri}f 1 2 3/1\n"), 4, 9, "f", "texture coordinate"),
            (format!("{tri}vn 0 0 1\nf 1 2 3//2\n"), 5, 10, "f", "normal"),
            (format!("{tri}f 1 2 x\n"), 4, 7, "f", "not an index"),
            (format!("{tri}f 1 2 /1\n"), 4, 7, "f", "no vertex index"),
            (format!("{tri}vt 0 0\nvn 0 0 1\nf 1 2 3/1/1/1\n"), 6, 13, "f", "more than 3"),
            (format!("{tri}s maybe\nf 1 2 3\n"), 4, 3, "s", "smoothing group"),
            (format!("{tri}s\n"), 4, 1, "s", "one value"),
            ("v 0 0 0 \\\n".into(), 1, 9, "v", "line continuation"),
            // Columns count characters, not bytes.
            ("v é 0 0\n".into(), 1, 3, "v", "not a number"),
            ("v 0 0 0\nv 0 0 0 é\n".into(), 2, 9, "v", "not a number"),
        ];
        for (text, line, column, field, message) in cases {
            let e = err(text.as_bytes());
            assert_eq!(
                (e.line, e.column, e.field.as_deref()),
                (Some(line), Some(column), Some(field)),
                "{text:?} gave {e}"
            );
            assert!(e.message.contains(message), "{text:?} gave {e}");
            assert_eq!(e.file, Path::new("bad.obj"));
        }
    }

    /// Non-UTF-8 bytes: reported at the bad byte's line and column, never a panic or a lossy
    /// read.
    #[test]
    fn non_utf8_is_reported_at_the_byte() {
        let e = err(b"v 0 0 0\nv 1 \xff 0\n");
        assert_eq!((e.line, e.column), (Some(2), Some(5)));
        assert_eq!(e.field.as_deref(), Some("v"));
        assert!(e.message.contains("UTF-8"));
    }

    /// No faces at all is an error without a line (nothing to draw); so is an empty file.
    #[test]
    fn empty_files_are_refused() {
        for text in ["", "# nothing\n", "v 0 0 0\n"] {
            let e = err(text.as_bytes());
            assert!(e.message.contains("no faces"), "{e}");
        }
    }

    /// Hostile sizes: if the limits were not enforced at the offending line, a file could make
    /// us allocate without bound. The limits are lowered here so the test stays cheap.
    #[test]
    fn hostile_sizes_are_bounded() {
        let limits = Limits { corners: 10, elements: 4 };
        let run = |text: &str| parse_obj_limited(text.as_bytes(), Path::new("big.obj"), 60.0, limits).unwrap_err();
        let e = run("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 3\nf 1 2 3\nf 1 2 3\n");
        assert_eq!((e.line, e.column, e.field.as_deref()), (Some(7), Some(1), Some("f")));
        assert!(e.message.contains("more than 10"), "{e}");
        let e = run("v 0 0 0\nv 0 0 0\nv 0 0 0\nv 0 0 0\n  v 0 0 0\n");
        assert_eq!((e.line, e.column, e.field.as_deref()), (Some(5), Some(3), Some("v")));
        let e = run("vn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n");
        assert_eq!((e.line, e.field.as_deref()), (Some(5), Some("vn")));
        // One face line longer than any real polygon, with the real limits.
        let mut text = String::from("v 0 0 0\nf");
        for _ in 0..MAX_FACE_ARITY + 10 {
            text.push_str(" 1");
        }
        let e = err(text.as_bytes());
        assert_eq!((e.line, e.column), (Some(2), Some(1)));
        assert!(e.message.contains("at most"), "{e}");
    }

    /// The crease angle parameter: 180° smooths everything, 0° splits every non-coplanar edge,
    /// NaN means the default, so results differ in vertex count as expected.
    #[test]
    fn crease_angle_parameter() {
        let text = format!("{CUBE_POSITIONS}{CUBE_FACES}");
        let at = |deg: f32| parse_obj(text.as_bytes(), Path::new("c.obj"), deg).unwrap().positions.len();
        assert_eq!(at(180.0), 8);
        assert_eq!(at(95.0), 8);
        assert_eq!(at(60.0), 24);
        assert_eq!(at(f32::NAN), 24);
        assert_eq!(at(-5.0), 24);
    }
}
