//! Tests of MTL parsing: what maps onto S1 and S9, the located errors of malformed lines, the
//! warnings (clamped values, keys ashlight does not use, texture options), and the bounds.

use super::*;

const FILE: &str = "lib/test.mtl";

fn parse(text: &str) -> (Result<MtlLibrary, InputError>, Vec<String>) {
    let mut warnings = Warnings::new();
    let result = parse_mtl(text.as_bytes(), Path::new(FILE), &mut warnings);
    (result, warnings.lines())
}

fn ok(text: &str) -> (MtlLibrary, Vec<String>) {
    let (result, warnings) = parse(text);
    (result.unwrap_or_else(|e| panic!("{e}\n{text}")), warnings)
}

/// Asserts the error's file, line, column and field, and a fragment of its message.
#[track_caller]
fn check(text: &str, line: usize, column: usize, field: &str, fragment: &str) {
    let e = parse(text).0.expect_err(text);
    assert_eq!(e.file, Path::new(FILE), "{e}");
    assert_eq!((e.line, e.column), (Some(line), Some(column)), "{e}");
    assert_eq!(e.field.as_deref(), Some(field), "{e}");
    assert!(e.message.contains(fragment), "{e}: missing {fragment:?}");
}

// If this fails, an MTL key that maps onto S1 or S9 reads wrong: a colour, the grey form, the
// shininess, the alpha, a texture path (with its spaces and after its options), or a name with
// spaces.
#[test]
fn keys_map_onto_s1_and_s9() {
    let text = "# a comment\nnewmtl red paint\nKa 0.1 0.1 0.1\nKd 0.8 0.1 0.05\nKs 0.5\nNs 64\nd 0.25\n\
                \nnewmtl wood\n\tmap_Kd -s 2 2 1 -o 0.5 -clamp on my wood.png # grain\nmap_ks spec.png\n";
    let (lib, warnings) = ok(text);
    let red = lib.get("red paint").expect("a name with a space");
    assert_eq!(red.line, 2);
    assert_eq!(red.diffuse, Some(Vec3::new(0.8, 0.1, 0.05)));
    assert_eq!(red.specular, Some(Vec3::splat(0.5)), "one value is grey");
    assert_eq!((red.shininess, red.alpha), (Some(64.0), Some(0.25)));
    assert_eq!(red.diffuse_map, None);
    let wood = lib.get("wood").expect("wood");
    let map = wood.diffuse_map.as_ref().expect("map_Kd");
    assert_eq!((map.path.as_str(), map.line, map.column), ("my wood.png", 10, 35));
    assert_eq!(wood.specular_map.as_ref().map(|t| t.path.as_str()), Some("spec.png"), "keys in any case");
    assert_eq!((wood.diffuse, wood.alpha), (None, None));
    assert_eq!(lib.materials().len(), 2);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].starts_with("lib/test.mtl:10:9: field `map_Kd`: texture options"), "{warnings:?}");
}

// If this fails, 3ds Max's material names (`Material #25`) are cut at the `#` and run together,
// or a `#` inside a texture's file name is taken for a comment.
#[test]
fn names_keep_their_hash() {
    let (lib, _) = ok("newmtl Material #25\nKd 1 0 0\nnewmtl Material #26\nKd 0 1 0\nmap_Kd tex#2.png # note\n");
    assert_eq!(lib.get("Material #25").and_then(|m| m.diffuse), Some(Vec3::X));
    let m26 = lib.get("Material #26").expect("a second material");
    assert_eq!(m26.diffuse_map.as_ref().map(|t| t.path.as_str()), Some("tex#2.png"));
}

// If this fails, `Tr` is not read as 1 − d, or it overrides a `d` given in the same material
// (before or after it): `d` must win, as in other loaders.
#[test]
fn tr_is_one_minus_d_and_d_wins() {
    let (lib, _) = ok("newmtl a\nTr 0.25\nnewmtl b\nd 0.5\nTr 0.9\nnewmtl c\nTr 0.9\nd 0.5\nnewmtl e\nd -halo 0.4\n");
    let alpha = |n: &str| lib.get(n).and_then(|m| m.alpha);
    assert_eq!([alpha("a"), alpha("b"), alpha("c"), alpha("e")], [Some(0.75), Some(0.5), Some(0.5), Some(0.4)]);
}

// If this fails, a malformed MTL line is accepted, panics (tobj itself panics on `Kd 1 1`), or
// is reported without the MTL file's line, column and key.
#[test]
fn malformed_lines_are_located_errors() {
    check("newmtl a\nKd 1 1\n", 2, 1, "Kd", "found 2 value(s)");
    check("newmtl a\nKs 1 x 1\n", 2, 6, "Ks", "`x` is not a number");
    check("newmtl a\nKd 1 1 1 1\n", 2, 10, "Kd", "found 4 value(s)");
    check("newmtl a\nKd nan 0 0\n", 2, 4, "Kd", "not a finite number");
    check("newmtl a\nNs\n", 2, 1, "Ns", "found none");
    check("newmtl a\nNs inf\n", 2, 4, "Ns", "not a finite number");
    check("newmtl a\nd 0.5 0.5\n", 2, 7, "d", "expected one number");
    check("newmtl   \n", 1, 1, "newmtl", "needs a material name");
    check("newmtl a\nmap_Kd\n", 2, 1, "map_Kd", "needs a texture file name");
    check("newmtl a\nmap_Kd -s 1 1 1\n", 2, 1, "map_Kd", "needs a texture file name");
    check("newmtl a\nmap_Kd -zoom 2 t.png\n", 2, 8, "map_Kd", "unknown texture option `-zoom`");
    check("newmtl a\nmap_Kd -mm 1 t.png\n", 2, 8, "map_Kd", "needs 2 value(s)");
    // Before any `newmtl`, a malformed value is still an error.
    check("Kd 1 1\n", 1, 1, "Kd", "found 2");
    let e = parse("newmtl a\nKd 1 1 1\n\u{0}\u{ff}").0;
    assert!(e.is_ok(), "a NUL is text; only bad UTF-8 is refused");
    let e = parse_mtl(b"newmtl a\nKd \xff\n", Path::new(FILE), &mut Warnings::new()).expect_err("not UTF-8");
    assert_eq!((e.line, e.column), (Some(2), Some(4)), "{e}");
}

// If this fails, a negative colour, an `Ns` outside 0..=1000 or a `d` outside 0..=1 is kept (a
// negative colour or alpha would reach the shader), refused instead of clamped, or warned about
// once per line instead of once per library.
#[test]
fn out_of_range_values_are_clamped_with_one_warning_each_kind() {
    let text = "newmtl a\nKd -0.5 0.2 0.3\nKs 1 -1 1\nNs 5000\nd 1.5\nnewmtl b\nNs -3\nTr -0.5\n";
    let (lib, warnings) = ok(text);
    let (a, b) = (lib.get("a").expect("a"), lib.get("b").expect("b"));
    assert_eq!(a.diffuse, Some(Vec3::new(0.0, 0.2, 0.3)));
    assert_eq!(a.specular, Some(Vec3::new(1.0, 0.0, 1.0)));
    assert_eq!((a.shininess, a.alpha), (Some(MAX_MTL_SHININESS), Some(1.0)));
    assert_eq!((b.shininess, b.alpha), (Some(0.0), Some(1.0)));
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    assert!(
        warnings[0].starts_with("lib/test.mtl:2:4: field `Kd`: negative colour components are clamped to 0 (2 times")
    );
    assert!(warnings[1].starts_with("lib/test.mtl:4:4: field `Ns`: values out of range"), "{warnings:?}");
    assert!(warnings[1].contains("(4 times in this file)"), "{warnings:?}");
}

// If this fails, keys ashlight does not use (or does not know) are refused, silently dropped, or
// reported once per line: each list is one warning naming every key and its first line.
#[test]
fn unused_and_unknown_keys_are_reported_once() {
    let mut text = String::from("newmtl a\n");
    for _ in 0..50 {
        text.push_str("Ni 1.5\nillum 2\nKe 20 20 20\nmap_Bump -bm 2 n.png\nfoo bar\nmtllib self.mtl\n");
    }
    let (lib, warnings) = ok(&text);
    assert_eq!(lib.materials().len(), 1);
    assert_eq!(
        warnings,
        [
            "lib/test.mtl:2:1: field `Ni`: MTL keys ashlight does not use (docs/SCENE.md), ignored: `Ni` (line 2), \
             `illum` (line 3), `Ke` (line 4), `map_Bump` (line 5)",
            "lib/test.mtl:6:1: field `foo`: unknown MTL keys, ignored: `foo` (line 6), `mtllib` (line 7)",
        ]
    );
}

// If this fails, a second definition of a name replaces the first, statements outside any
// material are applied to one, or a spectral colour is refused or misread as numbers.
#[test]
fn duplicates_strays_and_spectral_colours_are_warnings() {
    let text = "Kd 1 0 0\nnewmtl a\nKd 0 1 0\nKd spectral green.rfl 1.0\nnewmtl a\nKd 0 0 1\n";
    let (lib, warnings) = ok(text);
    assert_eq!(lib.materials().len(), 1);
    assert_eq!(lib.get("a").and_then(|m| m.diffuse), Some(Vec3::Y), "the first definition wins");
    assert_eq!(warnings.len(), 3, "{warnings:?}");
    assert!(
        warnings[0].starts_with("lib/test.mtl:5:8: field `newmtl`: material `a` is defined again (first at line 2)")
    );
    assert!(warnings[1].contains(":4:4: field `Kd`: `spectral` and `xyz` colours are not supported"), "{warnings:?}");
    assert!(warnings[2].contains(":1:1: field `Kd`: statements before the first `newmtl`"), "{warnings:?}");
}

// If this fails, a library of 10,000 materials does not load, or its size is not bounded: one
// more material than the limit is refused at the `newmtl` that crosses it.
#[test]
fn ten_thousand_materials_load_and_the_count_is_bounded() {
    let text: String = (0..10_000).map(|i| format!("newmtl m{i}\nKd 0.5 0.5 0.5\nNs {}\n", i % 1000)).collect();
    let (lib, warnings) = ok(&text);
    assert_eq!(lib.materials().len(), 10_000);
    assert_eq!(lib.get("m9999").and_then(|m| m.shininess), Some(999.0));
    assert!(warnings.is_empty(), "{warnings:?}");
    let e = parse_mtl_limited(text.as_bytes(), Path::new(FILE), &mut Warnings::new(), 100).expect_err("over the limit");
    assert_eq!((e.line, e.column, e.field.as_deref()), (Some(301), Some(8), Some("newmtl")), "{e}");
}
