//! MTL material libraries (an OBJ model's own materials: S1, S9; errors S23), read the way
//! `scan.rs` and `tobj_bridge.rs` read OBJ: a validating line scan with located errors writes a
//! sanitised copy that holds only the statements ashlight uses, in canonical form; tobj parses
//! that copy, and its answer is checked against the scan before anything reads it (tobj itself
//! panics on `Kd 1 1` and takes `-s 2 2 wood.png` for a file name).
//!
//! What maps onto S1: `Kd`/`map_Kd` the diffuse colour or texture, `Ks`/`map_Ks` the specular,
//! `Ns` the shininess, `d` (or `Tr` = 1 − d; `d` wins where both are given) the alpha, `map_d`
//! a cut-out mask (alpha testing; a diffuse texture with alpha is one too, decided on loading). `Ka` is
//! checked and dropped: S1's ambient is the light's colour times the diffuse colour. The other
//! MTL keys are reported once per library as not used, unknown keys once as unknown, texture
//! options (`-s`, `-o`, `-clamp`, …) once as ignored; a negative colour component, an `Ns` outside
//! 0..=1000 and a `d`/`Tr` outside 0..=1 are clamped with a warning; a malformed number or a line
//! with the wrong number of values is an error at its line and column. MTL files cannot include
//! other files, so no library can include itself. docs/SCENE.md lists every key.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use glam::Vec3;

use super::scan::{At, decode_utf8, parse_coordinate, show, tokenize};
use crate::scene::InputError;
use crate::scene::warnings::Warnings;

/// Largest MTL file accepted, in bytes (real libraries are kilobytes).
pub const MAX_MTL_BYTES: usize = 64 << 20;
/// Most materials one library may define; only those a model uses become scene materials.
pub const MAX_MTL_MATERIALS: usize = 65_536;
/// `Ns` is clamped to 0..=this (the MTL specification's range).
pub const MAX_MTL_SHININESS: f32 = 1000.0;

/// A texture file a material names, as written (relative to the MTL file's folder), and where.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureRef {
    pub path: String,
    pub line: usize,
    pub column: usize,
}

/// One material of a library: what S1 and S9 take from it, `None` where the file says nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct MtlMaterial {
    pub name: String,
    /// Line of its `newmtl`.
    pub line: usize,
    pub diffuse: Option<Vec3>,
    pub specular: Option<Vec3>,
    pub shininess: Option<f32>,
    /// From `d`, else 1 − `Tr`; in [0, 1].
    pub alpha: Option<f32>,
    pub diffuse_map: Option<TextureRef>,
    pub specular_map: Option<TextureRef>,
    /// `map_d`: a cut-out mask (alpha testing).
    pub cutout_map: Option<TextureRef>,
}

/// A parsed library: its materials in file order, each name once (the first definition).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MtlLibrary {
    materials: Vec<MtlMaterial>,
    index: HashMap<String, usize>,
}

impl MtlLibrary {
    pub fn materials(&self) -> &[MtlMaterial] {
        &self.materials
    }

    pub fn get(&self, name: &str) -> Option<&MtlMaterial> {
        self.index.get(name).and_then(|&i| self.materials.get(i))
    }
}

/// Parse MTL text. `file` names the library in errors and warnings.
pub fn parse_mtl(bytes: &[u8], file: &Path, warnings: &mut Warnings) -> Result<MtlLibrary, InputError> {
    parse_mtl_limited(bytes, file, warnings, MAX_MTL_MATERIALS)
}

fn parse_mtl_limited(
    bytes: &[u8],
    file: &Path,
    warnings: &mut Warnings,
    max_materials: usize,
) -> Result<MtlLibrary, InputError> {
    if bytes.len() > MAX_MTL_BYTES {
        return Err(InputError::new(
            file,
            format!("file is {} bytes; MTL files over {MAX_MTL_BYTES} bytes are refused", bytes.len()),
        ));
    }
    let text = decode_utf8(bytes, file, "MTL")?;
    let mut scan = MtlScan::new(file, text.len(), max_materials);
    let mut tokens = Vec::new();
    for (i, raw) in text.split('\n').enumerate() {
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        tokenize(line, &mut tokens);
        let Some(&(kw_off, keyword)) = tokens.first() else { continue };
        let at = At { file, number: i + 1, text: line };
        scan.statement(&at, kw_off, keyword, tokens.get(1..).unwrap_or_default(), warnings)?;
    }
    scan.notes.report(file, warnings);
    read_with_tobj(&scan.clean, scan.found, file)
}

/// What the scan knows of a material it wrote: tobj reads the values, the places stay here.
struct Found {
    name: String,
    line: usize,
    diffuse_map: Option<TextureRef>,
    specular_map: Option<TextureRef>,
    cutout_map: Option<TextureRef>,
}

/// The scan's state between lines.
struct MtlScan<'a> {
    file: &'a Path,
    max_materials: usize,
    clean: String,
    found: Vec<Found>,
    first_line: HashMap<String, usize>,
    /// Statements go to the current material: false before any `newmtl` and in a duplicate.
    in_material: bool,
    /// The current material has a `d`, which wins over `Tr`.
    has_d: bool,
    notes: Notes,
}

impl<'a> MtlScan<'a> {
    fn new(file: &'a Path, len: usize, max_materials: usize) -> Self {
        MtlScan {
            file,
            max_materials,
            clean: String::with_capacity(len.min(1 << 20)),
            found: Vec::new(),
            first_line: HashMap::new(),
            in_material: false,
            has_d: false,
            notes: Notes::default(),
        }
    }

    /// One statement. Keys are matched without regard to case: exporters write `map_kd` too.
    fn statement(
        &mut self,
        at: &At,
        kw_off: usize,
        keyword: &str,
        args: &[(usize, &str)],
        warnings: &mut Warnings,
    ) -> Result<(), InputError> {
        let key = keyword.to_ascii_lowercase();
        if key == "newmtl" {
            return self.newmtl(at, kw_off, warnings);
        }
        let used = matches!(key.as_str(), "ka" | "kd" | "ks" | "ns" | "d" | "tr" | "map_kd" | "map_ks" | "map_d");
        if !used {
            let list =
                if NOT_USED.contains(&key.as_str()) { &mut self.notes.not_used } else { &mut self.notes.unknown };
            list.note(keyword, at.number, at.column(kw_off));
            return Ok(());
        }
        // Checked even where it belongs to no material, so a malformed line is reported wherever
        // it stands; after a duplicate `newmtl` its warning already says why nothing is used.
        if self.found.is_empty() {
            self.notes.outside.note(at, kw_off, keyword);
        }
        self.value(at, kw_off, keyword, &key, args)
    }

    /// A statement whose value ashlight reads: checked, and written to the copy in canonical form.
    fn value(
        &mut self,
        at: &At,
        kw_off: usize,
        keyword: &str,
        key: &str,
        args: &[(usize, &str)],
    ) -> Result<(), InputError> {
        let write = self.in_material;
        match key {
            "ka" => {
                self.colour(at, kw_off, keyword, args)?;
            }
            "kd" | "ks" => {
                if let Some([r, g, b]) = self.colour(at, kw_off, keyword, args)?
                    && write
                {
                    let _ = writeln!(self.clean, "{} {r} {g} {b}", if key == "kd" { "Kd" } else { "Ks" });
                }
            }
            "ns" => {
                let (off, v) = one_number(at, kw_off, keyword, args)?;
                let ns = self.clamped(at, off, keyword, v, 0.0, MAX_MTL_SHININESS);
                if write {
                    let _ = writeln!(self.clean, "Ns {ns}");
                }
            }
            "d" | "tr" => self.dissolve(at, kw_off, keyword, key == "tr", args)?,
            _ => {
                let texture = self.texture(at, kw_off, keyword, args)?;
                if write && let Some(found) = self.found.last_mut() {
                    // `map_d` stays out of the copy: only the scan's value is read.
                    match key {
                        "map_kd" => {
                            let _ = writeln!(self.clean, "map_Kd {}", texture.path);
                            found.diffuse_map = Some(texture);
                        }
                        "map_ks" => {
                            let _ = writeln!(self.clean, "map_Ks {}", texture.path);
                            found.specular_map = Some(texture);
                        }
                        _ => found.cutout_map = Some(texture),
                    }
                }
            }
        }
        Ok(())
    }

    /// `newmtl name` (the name may hold spaces): a new material, unless the name is taken.
    fn newmtl(&mut self, at: &At, kw_off: usize, warnings: &mut Warnings) -> Result<(), InputError> {
        let (offset, name) = at.rest(kw_off, "newmtl");
        if name.is_empty() {
            return Err(at.err(kw_off, "newmtl", "`newmtl` needs a material name"));
        }
        if let Some(&first) = self.first_line.get(name) {
            warnings.push(
                InputError::new(
                    self.file,
                    format!(
                        "material `{}` is defined again (first at line {first}); the first definition is used",
                        show(name)
                    ),
                )
                .at(at.number, at.column(offset))
                .field("newmtl"),
            );
            self.in_material = false;
            return Ok(());
        }
        if self.found.len() >= self.max_materials {
            return Err(at.err(offset, "newmtl", format!("more than {} materials in one library", self.max_materials)));
        }
        self.first_line.insert(name.to_owned(), at.number);
        let _ = writeln!(self.clean, "newmtl {name}");
        self.found.push(Found {
            name: name.to_owned(),
            line: at.number,
            diffuse_map: None,
            specular_map: None,
            cutout_map: None,
        });
        self.in_material = true;
        self.has_d = false;
        Ok(())
    }

    /// `Kd r g b` or `Kd r` (grey). The `spectral` and `xyz` forms are noted and skipped (`None`).
    fn colour(
        &mut self,
        at: &At,
        kw_off: usize,
        keyword: &str,
        args: &[(usize, &str)],
    ) -> Result<Option<[f32; 3]>, InputError> {
        if let Some(&(off, form)) = args.first()
            && (form.eq_ignore_ascii_case("spectral") || form.eq_ignore_ascii_case("xyz"))
        {
            self.notes.colour_form.note(at, off, keyword);
            return Ok(None);
        }
        let expected = "3 numbers r g b (or one, for grey)";
        let found = format!("expected {expected}, found {} value(s)", args.len());
        let values: Vec<f32> = match args.len() {
            1 | 3 => {
                args.iter().map(|&(off, tok)| parse_coordinate(at, off, keyword, tok)).collect::<Result<_, _>>()?
            }
            n if n > 3 => return Err(at.err(args[3].0, keyword, found)),
            _ => return Err(at.err(kw_off, keyword, found)),
        };
        let grey = values[0];
        let rgb = [grey, values.get(1).copied().unwrap_or(grey), values.get(2).copied().unwrap_or(grey)];
        if let Some(k) = values.iter().position(|&c| c < 0.0) {
            self.notes.negative.note(at, args[k].0, keyword);
        }
        Ok(Some(rgb.map(|c| c.max(0.0))))
    }

    /// `d [-halo] alpha` or `Tr transparency` (alpha = 1 − Tr), clamped to [0, 1]; `d` wins.
    fn dissolve(
        &mut self,
        at: &At,
        kw_off: usize,
        keyword: &str,
        tr: bool,
        args: &[(usize, &str)],
    ) -> Result<(), InputError> {
        let mut args = args;
        if let [(off, halo), rest @ ..] = args
            && !tr
            && halo.eq_ignore_ascii_case("-halo")
        {
            self.notes.options.note(at, *off, keyword);
            args = rest;
        }
        let (off, v) = one_number(at, kw_off, keyword, args)?;
        let v = self.clamped(at, off, keyword, v, 0.0, 1.0);
        if !self.in_material || (tr && self.has_d) {
            return Ok(());
        }
        self.has_d |= !tr;
        let alpha = if tr { 1.0 - v } else { v };
        let _ = writeln!(self.clean, "d {alpha}");
        Ok(())
    }

    /// `v` clamped into `lo..=hi`, noting the clamp.
    fn clamped(&mut self, at: &At, off: usize, keyword: &str, v: f32, lo: f32, hi: f32) -> f32 {
        if (lo..=hi).contains(&v) {
            return v;
        }
        self.notes.out_of_range.note(at, off, keyword);
        v.clamp(lo, hi)
    }

    /// `map_Kd [options] file name`: the options are checked and noted as ignored.
    fn texture(
        &mut self,
        at: &At,
        kw_off: usize,
        keyword: &str,
        args: &[(usize, &str)],
    ) -> Result<TextureRef, InputError> {
        let mut i = 0;
        while let Some(&(off, option)) = args.get(i).filter(|(_, t)| t.starts_with('-') && t.len() > 1) {
            let Some((min, max, numeric)) = option_arity(&option.to_ascii_lowercase()) else {
                return Err(at.err(off, keyword, format!("unknown texture option `{}`", show(option))));
            };
            self.notes.options.note(at, off, keyword);
            i += 1;
            let mut taken = 0;
            while taken < max
                && let Some(&(_, value)) = args.get(i)
                && (!numeric || value.parse::<f32>().is_ok_and(f32::is_finite))
            {
                taken += 1;
                i += 1;
            }
            if taken < min {
                return Err(at.err(off, keyword, format!("texture option `{}` needs {min} value(s)", show(option))));
            }
        }
        let Some(&(off, _)) = args.get(i) else {
            return Err(at.err(kw_off, keyword, format!("`{keyword}` needs a texture file name")));
        };
        let path = at.span(args.get(i..).unwrap_or_default());
        Ok(TextureRef { path: path.to_owned(), line: at.number, column: at.column(off) })
    }
}

/// Exactly one number after the keyword.
fn one_number(at: &At, kw_off: usize, keyword: &str, args: &[(usize, &str)]) -> Result<(usize, f32), InputError> {
    match args {
        [(off, tok)] => Ok((*off, parse_coordinate(at, *off, keyword, tok)?)),
        [_, (off, _), ..] => Err(at.err(*off, keyword, format!("expected one number, found {} values", args.len()))),
        [] => Err(at.err(kw_off, keyword, "expected one number, found none")),
    }
}

/// (fewest, most values, numeric) of each texture option of the MTL specification.
fn option_arity(option: &str) -> Option<(usize, usize, bool)> {
    Some(match option {
        "-blendu" | "-blendv" | "-cc" | "-clamp" | "-imfchan" | "-type" => (1, 1, false),
        "-bm" | "-boost" | "-texres" => (1, 1, true),
        "-mm" => (2, 2, true),
        "-o" | "-s" | "-t" => (1, 3, true),
        _ => return None,
    })
}

/// MTL keys ashlight knows and does not use (lower case): reported once per library.
const NOT_USED: &[&str] = &[
    "ke",
    "illum",
    "ni",
    "tf",
    "sharpness",
    "map_ka",
    "map_ns",
    "map_bump",
    "bump",
    "disp",
    "decal",
    "refl",
    "map_refl",
    "norm",
    "map_ke",
    "pr",
    "pm",
    "ps",
    "pc",
    "pcr",
    "aniso",
    "anisor",
    "map_pr",
    "map_pm",
    "map_ps",
];

/// What the scan noticed, reported once per library at its end, each at its first place.
#[derive(Default)]
struct Notes {
    not_used: KeyList,
    unknown: KeyList,
    options: Once,
    negative: Once,
    out_of_range: Once,
    colour_form: Once,
    outside: Once,
}

impl Notes {
    fn report(&self, file: &Path, warnings: &mut Warnings) {
        self.not_used.report(file, warnings, "MTL keys ashlight does not use (docs/SCENE.md), ignored");
        self.unknown.report(file, warnings, "unknown MTL keys, ignored");
        let once = [
            (&self.options, "texture options (`-s`, `-o`, `-clamp`, `-halo`, ...) are ignored"),
            (&self.negative, "negative colour components are clamped to 0"),
            (&self.out_of_range, "values out of range (`Ns` 0..=1000, `d` and `Tr` 0..=1) are clamped"),
            (&self.colour_form, "`spectral` and `xyz` colours are not supported; the statement is ignored"),
            (&self.outside, "statements before the first `newmtl` belong to no material and are ignored"),
        ];
        for (note, message) in once {
            note.report(file, warnings, message);
        }
    }
}

/// One kind of remark: its first place and how many times it was made.
#[derive(Default)]
struct Once {
    first: Option<(usize, usize, String)>,
    count: usize,
}

impl Once {
    fn note(&mut self, at: &At, offset: usize, keyword: &str) {
        self.count += 1;
        self.first.get_or_insert_with(|| (at.number, at.column(offset), keyword.to_owned()));
    }

    fn report(&self, file: &Path, warnings: &mut Warnings, message: &str) {
        if let Some((line, column, field)) = &self.first {
            let times = if self.count > 1 { format!(" ({} times in this file)", self.count) } else { String::new() };
            warnings.push(InputError::new(file, format!("{message}{times}")).at(*line, *column).field(field.clone()));
        }
    }
}

/// Distinct keys with the line of each one's first use (at most `SHOWN` listed).
#[derive(Default)]
struct KeyList {
    keys: Vec<(String, usize, usize)>,
    seen: std::collections::HashSet<String>,
}

impl KeyList {
    const SHOWN: usize = 12;

    fn note(&mut self, keyword: &str, line: usize, column: usize) {
        if self.seen.len() < 4096 && self.seen.insert(keyword.to_owned()) {
            self.keys.push((show(keyword), line, column));
        }
    }

    fn report(&self, file: &Path, warnings: &mut Warnings, message: &str) {
        let Some((field, line, column)) = self.keys.first() else { return };
        let mut listed: Vec<String> =
            self.keys.iter().take(Self::SHOWN).map(|(k, l, _)| format!("`{k}` (line {l})")).collect();
        if self.keys.len() > Self::SHOWN {
            listed.push(format!("and {} more", self.keys.len() - Self::SHOWN));
        }
        warnings.push(
            InputError::new(file, format!("{message}: {}", listed.join(", "))).at(*line, *column).field(field.clone()),
        );
    }
}

/// tobj parses the sanitised copy; its materials must be the scan's, in the same order.
fn read_with_tobj(clean: &str, found: Vec<Found>, file: &Path) -> Result<MtlLibrary, InputError> {
    let (materials, _) = tobj::load_mtl_buf(&mut clean.as_bytes())
        .map_err(|e| InputError::new(file, format!("MTL reader failed after validation: {e}")))?;
    let mismatch =
        || InputError::new(file, "internal error: the MTL reader's materials do not match the validated file");
    if materials.len() != found.len() {
        return Err(mismatch());
    }
    let mut library = MtlLibrary::default();
    for (m, f) in materials.into_iter().zip(found) {
        if m.name != f.name {
            return Err(mismatch());
        }
        library.index.insert(f.name.clone(), library.materials.len());
        library.materials.push(MtlMaterial {
            name: f.name,
            line: f.line,
            diffuse: m.diffuse.map(Vec3::from_array),
            specular: m.specular.map(Vec3::from_array),
            shininess: m.shininess,
            alpha: m.dissolve,
            diffuse_map: f.diffuse_map,
            specular_map: f.specular_map,
            cutout_map: f.cutout_map,
        });
    }
    Ok(library)
}

#[cfg(test)]
mod tests;
