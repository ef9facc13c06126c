//! Passes 0 and 1 of OBJ loading: the bytes decoded as UTF-8, then the validating line scan.
//! It owns the tokenising, coordinate and index parsing (relative indices resolved against
//! what is defined so far), the size limits per line, and every error that names a line,
//! column and statement. What it learns goes to `Scan`, with the sanitised copy tobj reads:
//! also the `mtllib` statements and which `usemtl` group each face is in. The tokeniser, the
//! number parser and `At` are shared with the MTL scan (`mtl.rs`).

use std::fmt::Write as _;
use std::path::Path;

use super::{Limits, MAX_FACE_ARITY, NONE};
use crate::scene::InputError;

// ---------------------------------------------------------------------------------------------
// Pass 0: text decoding.

/// The file as UTF-8 text without a byte-order mark, or an error at the first bad byte.
pub(super) fn decode_utf8<'a>(bytes: &'a [u8], file: &Path, format: &str) -> Result<&'a str, InputError> {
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
            let mut err =
                InputError::new(file, format!("not valid UTF-8 text ({format} files are text)")).at(line, column);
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
pub(super) struct FaceInfo {
    pub(super) arity: u32,
    /// Smoothing group in force (0 = off).
    pub(super) group: u32,
    /// Index into `Scan::materials` of the `usemtl` in force, `NONE` before any.
    pub(super) material: u32,
}

/// Corner flag: the corner named a texture coordinate.
pub(super) const HAS_VT: u8 = 1;
/// Corner flag: the corner named a normal.
pub(super) const HAS_VN: u8 = 2;

/// What the scan learned, plus the sanitised text handed to tobj.
#[derive(Debug)]
pub(super) struct Scan {
    pub(super) clean: String,
    pub(super) faces: Vec<FaceInfo>,
    /// One entry per corner, in file order: `HAS_VT | HAS_VN` bits.
    pub(super) corner_flags: Vec<u8>,
    /// The file has at least one `s` line, so smoothing groups decide where normals are smooth.
    pub(super) has_groups: bool,
    pub(super) name: Option<String>,
    /// The `mtllib` statements, in file order.
    pub(super) libraries: Vec<LibraryRef>,
    /// The distinct names `usemtl` gives, in order of first use.
    pub(super) materials: Vec<MaterialUse>,
}

/// Where a line is, for error messages.
pub(super) struct At<'a> {
    pub(super) file: &'a Path,
    pub(super) number: usize,
    pub(super) text: &'a str,
}

impl At<'_> {
    /// The 1-based column of the byte `offset` into the line.
    pub(super) fn column(&self, offset: usize) -> usize {
        self.text.get(..offset).map_or(0, |s| s.chars().count()) + 1
    }

    /// An error at the token starting `offset` bytes into the line.
    pub(super) fn err(&self, offset: usize, field: &str, message: impl Into<String>) -> InputError {
        InputError::new(self.file, message).at(self.number, self.column(offset)).field(field)
    }

    /// The rest of the line after the keyword at `kw_off`, trimmed, and its byte offset: a
    /// material name (`usemtl`, `newmtl`), which may hold spaces and `#` (3ds Max names its
    /// materials `Material #25`), as tobj, tinyobjloader and Blender read it.
    pub(super) fn rest(&self, kw_off: usize, keyword: &str) -> (usize, &str) {
        let after = kw_off + keyword.len();
        let tail = self.text.get(after..).unwrap_or_default();
        let trimmed = tail.trim_start();
        (after + tail.len() - trimmed.len(), trimmed.trim_end())
    }

    /// The text from the first to the end of the last of `args` (tokens of this line, which stop
    /// at a comment): a file name that may hold spaces (`mtllib`, texture maps).
    pub(super) fn span(&self, args: &[(usize, &str)]) -> &str {
        match (args.first(), args.last()) {
            (Some(&(start, _)), Some(&(last, token))) => self.text.get(start..last + token.len()).unwrap_or_default(),
            _ => "",
        }
    }
}

/// The most distinct `usemtl` names one OBJ file may use: each becomes its own sub-mesh and
/// scene object, so the count is bounded like the scene's objects.
pub const MAX_MATERIAL_GROUPS: usize = 16_384;

/// An `mtllib` statement: the text after the keyword (one file name that may hold spaces, or
/// several names separated by spaces; the loader tries the whole text first), and its place.
#[derive(Clone, Debug, PartialEq)]
pub struct LibraryRef {
    pub text: String,
    pub names: Vec<String>,
    pub line: usize,
    pub column: usize,
}

/// A material name a `usemtl` gives, with the place of its first use.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialUse {
    pub name: String,
    pub line: usize,
    pub column: usize,
}

/// A token for an error message, shortened so a hostile megabyte-long token stays readable.
pub(super) fn show(token: &str) -> String {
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
pub(super) fn tokenize<'a>(line: &'a str, out: &mut Vec<(usize, &'a str)>) {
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

pub(super) fn parse_coordinate(at: &At, offset: usize, field: &str, token: &str) -> Result<f32, InputError> {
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
pub(super) fn scan(text: &str, file: &Path, limits: Limits) -> Result<Scan, InputError> {
    let mut scanner = Scanner::new(text.len(), limits);
    let mut tokens: Vec<(usize, &str)> = Vec::new();
    for (i, raw) in text.split('\n').enumerate() {
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        tokenize(line, &mut tokens);
        let Some(&(kw_off, keyword)) = tokens.first() else {
            continue;
        };
        let at = At { file, number: i + 1, text: line };
        let args = tokens.get(1..).unwrap_or_default();
        match keyword {
            "v" => scanner.element(&at, kw_off, args, IndexKind::Position)?,
            "vt" => scanner.element(&at, kw_off, args, IndexKind::Texcoord)?,
            "vn" => scanner.element(&at, kw_off, args, IndexKind::Normal)?,
            "f" | "fo" => scanner.face(&at, kw_off, args)?,
            "s" => scanner.smoothing_group(&at, kw_off, args)?,
            "o" | "g" => scanner.name(line, kw_off, keyword),
            "mtllib" => scanner.mtllib(&at, args),
            "usemtl" => scanner.usemtl(&at, kw_off)?,
            // Free-form geometry, points and lines are not drawn. All of these are legal OBJ and
            // tolerated.
            "l" | "p" | "vp" | "cstype" | "deg" | "bmat" | "step" | "curv" | "curv2" | "surf" | "parm" | "trim"
            | "hole" | "scrv" | "sp" | "end" | "con" | "mg" | "bevel" | "c_interp" | "d_interp" | "lod" | "maplib"
            | "usemap" | "shadow_obj" | "trace_obj" | "ctech" | "stech" | "call" | "csh" => {}
            _ => {
                log::debug!("{}:{}: ignoring unknown OBJ statement `{}`", file.display(), at.number, show(keyword));
            }
        }
    }
    Ok(scanner.finish())
}

/// The scan's state between lines: what it has written so far and how many elements of each
/// kind are defined, which is what relative indices and the size limits are checked against.
struct Scanner {
    out: Scan,
    limits: Limits,
    /// The first `g` name other than `default`: the mesh's name where the file has no `o`.
    group_name: Option<String>,
    n_v: usize,
    n_vt: usize,
    n_vn: usize,
    /// Smoothing group in force (0 = off).
    group: u32,
    /// The `usemtl` group in force (an index into `Scan::materials`, `NONE` before any).
    material: u32,
    material_index: std::collections::HashMap<String, u32>,
    /// The current face's corners, kept between faces so each `f` line does not allocate.
    resolved: Vec<(u32, u32, u32)>,
}

impl Scanner {
    fn new(text_len: usize, limits: Limits) -> Self {
        Scanner {
            out: Scan {
                clean: String::with_capacity(text_len + text_len / 8),
                faces: Vec::new(),
                corner_flags: Vec::new(),
                has_groups: false,
                name: None,
                libraries: Vec::new(),
                materials: Vec::new(),
            },
            limits,
            group_name: None,
            n_v: 0,
            n_vt: 0,
            n_vn: 0,
            group: 0,
            material: NONE,
            material_index: std::collections::HashMap::new(),
            resolved: Vec::new(),
        }
    }

    fn finish(mut self) -> Scan {
        if self.out.name.is_none() {
            self.out.name = self.group_name;
        }
        self.out
    }

    /// A `v`, `vt` or `vn` line: refused once that kind has reached the size limit (so a hostile
    /// file is stopped at the line that crosses it), then checked and copied, then counted for
    /// the indices that follow.
    fn element(&mut self, at: &At, kw_off: usize, args: &[(usize, &str)], kind: IndexKind) -> Result<(), InputError> {
        let (keyword, plural) = match kind {
            IndexKind::Position => ("v", "vertex positions"),
            IndexKind::Texcoord => ("vt", "texture coordinates"),
            IndexKind::Normal => ("vn", "normals"),
        };
        if *self.defined(kind) >= self.limits.elements {
            return Err(at.err(kw_off, keyword, format!("more than {} {plural}", self.limits.elements)));
        }
        match kind {
            IndexKind::Position => self.position(at, kw_off, args)?,
            IndexKind::Texcoord => self.texcoord(at, kw_off, args)?,
            IndexKind::Normal => self.normal(at, kw_off, args)?,
        }
        self.out.clean.push('\n');
        *self.defined(kind) += 1;
        Ok(())
    }

    /// How many elements of `kind` the file has defined so far.
    fn defined(&mut self, kind: IndexKind) -> &mut usize {
        match kind {
            IndexKind::Position => &mut self.n_v,
            IndexKind::Texcoord => &mut self.n_vt,
            IndexKind::Normal => &mut self.n_vn,
        }
    }

    /// Appends ` token` for each token to the sanitised copy.
    fn copy_tokens<'t, 's: 't>(&mut self, tokens: impl IntoIterator<Item = &'t (usize, &'s str)>) {
        for (_, tok) in tokens {
            self.out.clean.push(' ');
            self.out.clean.push_str(tok);
        }
    }

    /// `v x y z [w]` or `v x y z r g b`.
    fn position(&mut self, at: &At, kw_off: usize, args: &[(usize, &str)]) -> Result<(), InputError> {
        let keyword = "v";
        if !matches!(args.len(), 3 | 4 | 6) {
            return Err(wrong_count(
                at,
                kw_off,
                keyword,
                args,
                "3 coordinates x y z (optionally a weight w, or a colour r g b)",
            ));
        }
        let mut xyz = [0.0f32; 3];
        for (slot, &(off, tok)) in xyz.iter_mut().zip(args) {
            *slot = parse_coordinate(at, off, keyword, tok)?;
        }
        for &(off, tok) in args.get(3..).unwrap_or_default() {
            parse_coordinate(at, off, keyword, tok)?;
        }
        self.out.clean.push('v');
        if let [_, _, _, (w_off, w_tok)] = args {
            // tobj divides by w; check that the result stays finite first.
            let w = parse_coordinate(at, *w_off, keyword, w_tok)?;
            if w == 0.0 || xyz.iter().any(|c| !(c / w).is_finite()) {
                return Err(at.err(
                    *w_off,
                    keyword,
                    format!("weight w = {} would make the position non-finite", show(w_tok)),
                ));
            }
            self.copy_tokens(args);
        } else {
            // Vertex colours are dropped: materials come from the scene file.
            self.copy_tokens(args.iter().take(3));
        }
        Ok(())
    }

    /// `vt u [v [w]]`; tobj is given exactly `u v`.
    fn texcoord(&mut self, at: &At, kw_off: usize, args: &[(usize, &str)]) -> Result<(), InputError> {
        let keyword = "vt";
        if !(1..=3).contains(&args.len()) {
            return Err(wrong_count(at, kw_off, keyword, args, "1 to 3 coordinates u [v [w]]"));
        }
        for &(off, tok) in args {
            parse_coordinate(at, off, keyword, tok)?;
        }
        self.out.clean.push_str("vt");
        self.copy_tokens(args.iter().take(2));
        if args.len() == 1 {
            self.out.clean.push_str(" 0");
        }
        Ok(())
    }

    /// `vn x y z`.
    fn normal(&mut self, at: &At, kw_off: usize, args: &[(usize, &str)]) -> Result<(), InputError> {
        let keyword = "vn";
        if args.len() != 3 {
            return Err(wrong_count(at, kw_off, keyword, args, "3 components x y z"));
        }
        self.out.clean.push_str("vn");
        for &(off, tok) in args {
            parse_coordinate(at, off, keyword, tok)?;
            self.out.clean.push(' ');
            self.out.clean.push_str(tok);
        }
        Ok(())
    }

    /// `f` (or the old `fo`) with corners `v`, `v/vt`, `v//vn` or `v/vt/vn`, written back with
    /// absolute indices.
    fn face(&mut self, at: &At, kw_off: usize, args: &[(usize, &str)]) -> Result<(), InputError> {
        if args.len() < 3 {
            return Err(at.err(kw_off, "f", format!("a face needs at least 3 vertices, this one has {}", args.len())));
        }
        if args.len() > MAX_FACE_ARITY {
            return Err(at.err(kw_off, "f", format!("a face may have at most {MAX_FACE_ARITY} vertices")));
        }
        if self.out.corner_flags.len() + args.len() > self.limits.corners {
            return Err(at.err(
                kw_off,
                "f",
                format!("more than {} face vertices in the file (size limit)", self.limits.corners),
            ));
        }
        self.resolved.clear();
        for &(off, tok) in args {
            let corner = self.corner(at, off, tok)?;
            self.resolved.push(corner);
        }
        self.out.clean.push('f');
        for &(v, vt, vn) in &self.resolved {
            let flags = u8::from(vt != NONE) * HAS_VT + u8::from(vn != NONE) * HAS_VN;
            self.out.corner_flags.push(flags);
            let (v, vt, vn) = (u64::from(v) + 1, u64::from(vt).wrapping_add(1), u64::from(vn).wrapping_add(1));
            // Writing to a String cannot fail.
            let _ = match flags {
                0 => write!(self.out.clean, " {v}"),
                HAS_VT => write!(self.out.clean, " {v}/{vt}"),
                HAS_VN => write!(self.out.clean, " {v}//{vn}"),
                _ => write!(self.out.clean, " {v}/{vt}/{vn}"),
            };
        }
        self.out.clean.push('\n');
        self.out.faces.push(FaceInfo { arity: self.resolved.len() as u32, group: self.group, material: self.material });
        Ok(())
    }

    /// One face corner `v[/[vt][/vn]]` at byte `off`, resolved to 0-based indices (`NONE` where
    /// absent); errors point at the `/`-separated part at fault.
    fn corner(&self, at: &At, off: usize, tok: &str) -> Result<(u32, u32, u32), InputError> {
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
        let v = resolve_index(at, v_off, v_tok, self.n_v, IndexKind::Position)?;
        let mut vt = NONE;
        let mut vn = NONE;
        if let Some((t_off, t_tok)) = next_part()
            && !t_tok.is_empty()
        {
            vt = resolve_index(at, t_off, t_tok, self.n_vt, IndexKind::Texcoord)?;
        }
        if let Some((n_off, n_tok)) = next_part()
            && !n_tok.is_empty()
        {
            vn = resolve_index(at, n_off, n_tok, self.n_vn, IndexKind::Normal)?;
        }
        if let Some((x_off, _)) = next_part() {
            return Err(at.err(x_off, "f", format!("`{}` has more than 3 `/`-separated indices (v/vt/vn)", show(tok))));
        }
        Ok((v, vt, vn))
    }

    /// `s N` or `s off`: the group every following face belongs to.
    fn smoothing_group(&mut self, at: &At, kw_off: usize, args: &[(usize, &str)]) -> Result<(), InputError> {
        let keyword = "s";
        let [(off, tok)] = args else {
            return Err(wrong_count(at, kw_off, keyword, args, "one value: a group number or `off`"));
        };
        self.out.has_groups = true;
        self.group = if tok.eq_ignore_ascii_case("off") {
            0
        } else {
            tok.parse::<u32>().map_err(|_| {
                at.err(
                    *off,
                    keyword,
                    format!("`{}` is not a smoothing group (expected a non-negative integer or `off`)", show(tok)),
                )
            })?
        };
        Ok(())
    }

    /// `mtllib a.mtl [b.mtl ...]`, or one name with spaces: recorded for the loader, which reads
    /// the libraries relative to the OBJ file. Without a name there is nothing to read.
    fn mtllib(&mut self, at: &At, args: &[(usize, &str)]) {
        let Some(&(offset, _)) = args.first() else {
            return;
        };
        self.out.libraries.push(LibraryRef {
            text: at.span(args).to_owned(),
            names: args.iter().map(|(_, t)| (*t).to_owned()).collect(),
            line: at.number,
            column: at.column(offset),
        });
    }

    /// `usemtl name` (the name may hold spaces): the faces that follow form that material's group.
    /// Without a name, they go back to the default material, as before any `usemtl`.
    fn usemtl(&mut self, at: &At, kw_off: usize) -> Result<(), InputError> {
        let (offset, name) = at.rest(kw_off, "usemtl");
        if name.is_empty() {
            self.material = NONE;
            return Ok(());
        }
        if let Some(&index) = self.material_index.get(name) {
            self.material = index;
            return Ok(());
        }
        if self.out.materials.len() >= MAX_MATERIAL_GROUPS {
            return Err(at.err(
                offset,
                "usemtl",
                format!("more than {MAX_MATERIAL_GROUPS} different materials (each is its own sub-mesh)"),
            ));
        }
        let index = self.out.materials.len() as u32;
        self.out.materials.push(MaterialUse { name: name.to_owned(), line: at.number, column: at.column(offset) });
        self.material_index.insert(name.to_owned(), index);
        self.material = index;
        Ok(())
    }

    /// `o name` or `g name`: the first object name names the mesh, else the first group name.
    fn name(&mut self, line: &str, kw_off: usize, keyword: &str) {
        let name = line.get(kw_off + keyword.len()..).unwrap_or_default().split('#').next().unwrap_or_default().trim();
        if !name.is_empty() {
            if keyword == "o" && self.out.name.is_none() {
                self.out.name = Some(name.to_owned());
            } else if keyword == "g" && self.group_name.is_none() && name != "default" {
                self.group_name = Some(name.to_owned());
            }
        }
    }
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
