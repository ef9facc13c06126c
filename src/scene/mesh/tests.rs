//! Tests of OBJ loading. They go through `parse_obj` (or `parse_obj_limited`), because each
//! pass is only observable in the mesh it helps produce: formats and counts, computed normals,
//! syntax, and errors with their line, column and field.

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

// If this fails, a tiny triangle (here an OBJ vertex divided by a huge weight w, so its edges'
// cross product is about 1e-22 and its square subnormal) gets a computed normal that is not unit
// length (0.75, 0.75 was returned: 6 % long), which shading would read as a brighter light. The
// input is the one fuzz_obj_line_soup found.
#[test]
fn a_tiny_triangle_gets_unit_normals() {
    let prelude = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n";
    let mesh = parse(&format!("{prelude}v -9.482879 0 0 -132359500000000000000000\nf 4 -1 5 1\nv 0 0 0\n"))
        .expect("a mesh: the face's corners are in range");
    assert!(!mesh.normals.is_empty());
    for n in &mesh.normals {
        assert!((n.length() - 1.0).abs() < 1e-5, "{n} is not unit length");
    }
    assert_eq!(
        super::normals::unit(glam::Vec3::new(0.0, -3e-22, -3e-22)).map(|v| (v.length() - 1.0).abs() < 1e-6),
        Some(true)
    );
    assert_eq!(super::normals::unit(glam::Vec3::ZERO), None);
    assert_eq!(super::normals::unit(glam::Vec3::new(f32::INFINITY, 0.0, 0.0)), None);
}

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

// --- Materials: `usemtl` parts and `mtllib` --------------------------------------------------

fn model(text: &str) -> ObjModel {
    parse_obj_model(text.as_bytes(), Path::new("m.obj"), DEFAULT_CREASE_ANGLE_DEG).unwrap_or_else(|e| panic!("{e}"))
}

/// If this fails, `usemtl` groups do not become sub-meshes in order of first use (faces before
/// any `usemtl` first, a name used twice one part), names with spaces are cut, a part holds
/// another part's triangles, or `mtllib` lines are lost (several names on a line, or one name
/// with spaces, are the loader's to tell apart, so both forms must be kept).
#[test]
fn usemtl_groups_become_parts_in_order_of_first_use() {
    let text = "mtllib a.mtl b.mtl\nmtllib my lib.mtl # libraries\n\
                v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n\
                f 1 2 3\nusemtl red paint\nf 1 3 4\nf 2 5 6\nusemtl Material #2\nf 2 6 3\nusemtl red paint\nf 1 2 4\n\
                usemtl\nf 4 3 6\n";
    let m = model(text);
    let names: Vec<Option<&str>> = m.parts.iter().map(|p| p.material.as_ref().map(|u| u.name.as_str())).collect();
    assert_eq!(names, [None, Some("red paint"), Some("Material #2")], "names keep spaces and `#`");
    let counts: Vec<usize> = m.parts.iter().map(|p| p.mesh.triangle_count()).collect();
    assert_eq!(counts, [2, 3, 1], "the bare `usemtl` goes back to no material");
    let red = m.parts[1].material.as_ref().expect("red");
    assert_eq!((red.line, red.column), (10, 8));
    for part in &m.parts {
        assert_well_formed(&part.mesh);
        // Only the vertices its triangles use.
        assert!(part.mesh.positions.len() <= 3 * part.mesh.triangle_count());
    }
    let white = &m.parts[2].mesh;
    let mut corners: Vec<[i32; 3]> = white.positions.iter().map(|p| p.to_array().map(|c| c as i32)).collect();
    corners.sort();
    assert_eq!(corners, [[1, 0, 0], [1, 1, 0], [2, 1, 0]]);
    assert_eq!(m.libraries.len(), 2);
    assert_eq!(m.libraries[0].text, "a.mtl b.mtl");
    assert_eq!(m.libraries[0].names, ["a.mtl", "b.mtl"]);
    assert_eq!((m.libraries[1].text.as_str(), m.libraries[1].line, m.libraries[1].column), ("my lib.mtl", 2, 8));
}

/// If this fails, a model with one material (or none) loads differently from `parse_obj`
/// (the shipped scenes' images would change), or normals are computed per part, so a seam
/// between two materials on a smooth surface shows a crease.
#[test]
fn one_part_is_the_whole_mesh_and_seams_stay_smooth() {
    let Some(dir) = testdata() else { return };
    let bytes = std::fs::read(dir.join("teapot.obj")).unwrap();
    let path = Path::new("teapot.obj");
    let whole = parse_obj(&bytes, path, DEFAULT_CREASE_ANGLE_DEG).unwrap();
    let one = parse_obj_model(&bytes, path, DEFAULT_CREASE_ANGLE_DEG).unwrap();
    assert_eq!(one.parts.len(), 1);
    assert_eq!(one.parts[0].mesh, whole);
    // Half the faces in another material: the same vertices keep the same normals.
    let text = String::from_utf8(bytes).unwrap();
    let faces = text.lines().filter(|l| l.starts_with("f ")).count();
    let mut split = String::new();
    let mut seen = 0;
    for line in text.lines() {
        if line.starts_with("f ") {
            seen += 1;
            if seen == faces / 2 {
                split.push_str("usemtl other\n");
            }
        }
        split.push_str(line);
        split.push('\n');
    }
    let two = parse_obj_model(split.as_bytes(), path, DEFAULT_CREASE_ANGLE_DEG).unwrap();
    assert_eq!(two.parts.len(), 2);
    let normal_at: HashMap<[u32; 3], Vec<Vec3>> =
        whole.positions.iter().zip(&whole.normals).fold(HashMap::new(), |mut map, (p, n)| {
            map.entry(p.to_array().map(f32::to_bits)).or_default().push(*n);
            map
        });
    let triangles: usize = two.parts.iter().map(|p| p.mesh.triangle_count()).sum();
    assert_eq!(triangles, whole.triangle_count());
    for part in &two.parts {
        for (p, n) in part.mesh.positions.iter().zip(&part.mesh.normals) {
            let known = &normal_at[&p.to_array().map(f32::to_bits)];
            assert!(known.contains(n), "normal {n} at {p} differs from the whole model's");
        }
    }
}

/// If this fails, a file naming more distinct materials than the limit makes that many
/// sub-meshes (and scene objects) instead of an error at the `usemtl` that crosses it.
#[test]
fn material_groups_are_bounded() {
    let mut text = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for i in 0..=MAX_MATERIAL_GROUPS {
        text.push_str(&format!("usemtl m{i}\nf 1 2 3\n"));
    }
    let e = parse_obj_model(text.as_bytes(), Path::new("m.obj"), 60.0).expect_err("too many materials");
    assert_eq!((e.line, e.column, e.field.as_deref()), (Some(4 + 2 * MAX_MATERIAL_GROUPS), Some(8), Some("usemtl")));
}
