//! Scene-file tests: every S23 error case with its place and field, the defaults of
//! docs/SCENE.md, de-duplication and path resolution, and the shipped scenes.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3, Vec4};

use super::*;
use crate::scene::primitives::Primitive;
use crate::scene::{ColourSource, LightKind, assets, mesh, primitives};

const SOURCE: &str = "scenes/test.toml";

fn parse(text: &str) -> Result<SceneDescription, InputError> {
    parse_scene_str(text, Path::new(SOURCE))
}

fn err(text: &str) -> InputError {
    match parse(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e,
    }
}

/// Asserts file, line, column, field and a fragment of the message.
#[track_caller]
fn check(e: &InputError, line: usize, column: usize, field: &str, fragment: &str) {
    assert_eq!(e.file, Path::new(SOURCE), "{e}");
    assert_eq!((e.line, e.column), (Some(line), Some(column)), "{e}");
    assert_eq!(e.field.as_deref(), Some(field), "{e}");
    assert!(e.message.contains(fragment), "{e}: missing {fragment:?}");
}

/// Files served from memory, keyed by the resolved path a scene asks for (`model_tests.rs` too).
#[derive(Default)]
pub(super) struct MemFiles(HashMap<PathBuf, Vec<u8>>);

impl MemFiles {
    pub(super) fn with(mut self, path: &str, bytes: &[u8]) -> Self {
        self.0.insert(PathBuf::from(path), bytes.to_vec());
        self
    }
}

impl FileSource for MemFiles {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        self.0.get(path).cloned().ok_or_else(|| io::Error::new(io::ErrorKind::NotFound, "no such file"))
    }
}

const POINT: &str = "[[lights]]\ntype = \"point\"\nposition = [0, 3, 0]\n";

// ---- S23 error cases -------------------------------------------------------------------------

/// A misspelt key must not be silently ignored, and the error must point at the key itself.
#[test]
fn unknown_key_is_named_at_its_place() {
    let e = err("[camera]\nposition = [0, 2, 5]\nfov = 45\n");
    check(&e, 3, 1, "camera.fov", "unknown field `fov`");
    assert!(e.message.contains("fov_y_deg"), "lists the known keys: {e}");
    let e = err(&format!("{POINT}colour_ = [1, 1, 1]\n"));
    check(&e, 4, 1, "lights[0].colour_", "unknown field `colour_`");
    let e = err("[scenery]\n");
    check(&e, 1, 2, "scenery", "unknown field `scenery`");
}

/// A value of the wrong type names the field and what was expected.
#[test]
fn wrong_type_is_named() {
    let e = err("[camera]\nnear = \"close\"\n");
    check(&e, 2, 8, "camera.near", "invalid type");
    let e = err("[scene]\nmarkers = 1\n");
    check(&e, 2, 11, "scene.markers", "expected a boolean");
    let e = err("[[lights]]\ntype = \"lamp\"\n");
    check(&e, 2, 8, "lights[0].type", "unknown variant `lamp`");
    let e = err("[[objects]]\nprimitive = \"cube\"\nsegments = 3.5\n");
    check(&e, 3, 12, "objects[0].segments", "invalid type");
    let e = err("[camera]\nposition = [1, 2]\n");
    check(&e, 2, 12, "camera.position", "found 2 numbers");
    let e = err("[camera]\nposition = [1, 2, 3, 4]\n");
    check(&e, 2, 12, "camera.position", "more than 3");
}

/// TOML syntax errors still give line and column (there is no field to name).
#[test]
fn syntax_error_has_a_place() {
    let e = err("[camera]\nposition = [0, 2 5]\n");
    assert_eq!(e.file, Path::new(SOURCE));
    assert_eq!((e.line, e.column), (Some(2), Some(18)), "{e}");
    assert_eq!(e.field, None, "{e}");
    assert!(!e.message.is_empty() && !e.message.contains('\n'), "{e}");
    // A key with no value has no message from the parser; we still say something.
    let e = err("[scene]\nshading =");
    assert_eq!((e.line, e.column), (Some(2), Some(10)), "{e}");
    assert!(e.message.contains("missing or malformed"), "{e}");
    let e = err("[scene]\nmarkers = true\nmarkers = false\n");
    assert_eq!(e.line, Some(3), "{e}");
    assert!(e.message.contains("duplicate key"), "{e}");
}

/// TOML accepts nan and inf; a scene must not (they reach pixels as NaN, S20). Nor may numbers
/// be so large that products overflow f32.
#[test]
fn non_finite_numbers_are_rejected() {
    let e = err("[camera]\nnear = nan\n");
    check(&e, 2, 8, "camera.near", "finite");
    let e = err("[camera]\nfov_y_deg = -inf\n");
    check(&e, 2, 13, "camera.fov_y_deg", "finite");
    let e = err("[[lights]]\ntype = \"point\"\nposition = [0, inf, 0]\n");
    check(&e, 3, 16, "lights[0].position[1]", "finite");
    let e = err("[scene]\nbackground = [0, +nan, 0]\n");
    check(&e, 2, 18, "scene.background[1]", "finite");
    let e = err("[[objects]]\nprimitive = \"cube\"\nscale = inf\n");
    check(&e, 3, 9, "objects[0].scale", "finite");
    let e = err("[camera]\nnear = 1e300\n");
    check(&e, 2, 8, "camera.near", "out of range");
}

/// a = b = c = 0 makes 1/(a + b·d + c·d²) infinite.
#[test]
fn all_zero_attenuation_is_rejected() {
    let e = err(&format!("{POINT}{POINT}attenuation = [0, 0.0, 0]\n"));
    check(&e, 7, 15, "lights[1].attenuation", "all zero");
}

/// A negative coefficient can make the denominator zero or negative at some distance.
#[test]
fn negative_attenuation_is_rejected() {
    for att in ["[-1, 0, 0]", "[1, -0.1, 0]", "[1, 0, -0.5]"] {
        let e = err(&format!("{POINT}attenuation = {att}\n"));
        check(&e, 4, 15, "lights[0].attenuation", ">= 0");
    }
}

/// An explicit range must be a positive distance, and only point and spot lights have one; a
/// NaN or out-of-range number is refused as every number is. If this fails, a bad range reaches
/// the shader as a division by zero, or a directional light silently ignores it.
#[test]
fn light_range_is_checked() {
    for (value, fragment) in [("0", "> 0"), ("-2", "> 0"), ("nan", "finite"), ("1e39", "out of range")] {
        let e = err(&format!("{POINT}range = {value}\n"));
        check(&e, 4, 9, "lights[0].range", fragment);
    }
    let e = err("[[lights]]\ntype = \"directional\"\ndirection = [0, -1, 0]\nrange = 5\n");
    check(&e, 4, 9, "lights[0].range", "no range");
    assert_eq!(parse(&format!("{POINT}range = 4.5\n")).expect("a valid range").lights[0].range, Some(4.5));
    assert_eq!(parse(POINT).expect("no range").lights[0].range, None);
}

/// Negative strengths would subtract light.
#[test]
fn negative_strength_is_rejected() {
    for key in ["ambient_strength", "diffuse_strength", "specular_strength"] {
        let e = err(&format!("{POINT}{key} = -0.5\n"));
        check(&e, 4, key.len() + 4, &format!("lights[0].{key}"), "must be >= 0");
    }
}

/// inner must be below outer (the soft edge needs a range) and outer below 90° (a perspective
/// shadow view needs a field of view under 180°).
#[test]
fn bad_spot_angles_are_rejected() {
    let spot = "[[lights]]\ntype = \"spot\"\nposition = [0, 3, 0]\ndirection = [0, -1, 0]\n";
    let e = err(&format!("{spot}inner_deg = 30\nouter_deg = 30\n"));
    check(&e, 5, 13, "lights[0].inner_deg", "inner_deg < outer_deg");
    let e = err(&format!("{spot}inner_deg = 40\nouter_deg = 20\n"));
    check(&e, 5, 13, "lights[0].inner_deg", "inner_deg < outer_deg");
    let e = err(&format!("{spot}outer_deg = 90\n"));
    check(&e, 5, 13, "lights[0].outer_deg", "between 0 and 90");
    let e = err(&format!("{spot}outer_deg = 0\n"));
    check(&e, 5, 13, "lights[0].outer_deg", "between 0 and 90");
    let e = err(&format!("{spot}inner_deg = -1\n"));
    check(&e, 5, 13, "lights[0].inner_deg", "0 <= inner_deg");
    // An inner angle beyond the default outer one is blamed on the inner angle.
    let e = err(&format!("{spot}inner_deg = 45\n"));
    check(&e, 5, 13, "lights[0].inner_deg", "outer_deg = 30");
}

/// Alpha is a coverage fraction; outside [0, 1] blending extrapolates.
#[test]
fn alpha_out_of_range_is_rejected() {
    for alpha in ["-0.1", "1.5"] {
        let e = err(&format!("[[materials]]\nname = \"m\"\nalpha = {alpha}\n"));
        check(&e, 3, 9, "materials[0].alpha", "[0, 1]");
    }
    assert!(parse("[[materials]]\nname = \"m\"\nalpha = 0\n").is_ok());
}

/// pow(x, negative) is infinite at x = 0.
#[test]
fn negative_shininess_is_rejected() {
    let e = err("[[materials]]\nname = \"m\"\nshininess = -1\n");
    check(&e, 3, 13, "materials[0].shininess", ">= 0");
}

/// fov must be strictly inside (0, 180): tan(fov/2) is zero or infinite at the ends.
#[test]
fn fov_out_of_range_is_rejected() {
    for fov in ["0", "180", "-5", "200.5"] {
        let e = err(&format!("[camera]\nfov_y_deg = {fov}\n"));
        check(&e, 2, 13, "camera.fov_y_deg", "between 0 and 180");
    }
}

/// near = 0 breaks the reversed-Z projection.
#[test]
fn near_not_positive_is_rejected() {
    for near in ["0", "-0.1", "-0.0"] {
        let e = err(&format!("[camera]\nnear = {near}\n"));
        check(&e, 2, 8, "camera.near", "> 0");
    }
}

/// position == target has no view direction; the error blames what the user wrote.
#[test]
fn camera_position_equal_to_target_is_rejected() {
    let e = err("[camera]\nposition = [1, 2, 3]\ntarget = [1, 2, 3]\n");
    check(&e, 3, 10, "camera.target", "same point");
    // Only the position given, equal to the default target.
    let e = err("[camera]\nposition = [0, 0, 0]\n");
    check(&e, 2, 12, "camera.position", "same point");
    // An up vector along the view direction leaves the roll undefined.
    let e = err("[camera]\nposition = [0, 5, 0]\ntarget = [0, 0, 0]\n");
    check(&e, 3, 10, "camera.target", "parallel");
    let e = err("[camera]\nup = [0, 0, 0]\n");
    check(&e, 2, 6, "camera.up", "zero vector");
}

/// A zero direction cannot be normalised.
#[test]
fn zero_direction_is_rejected() {
    let e = err("[[lights]]\ntype = \"directional\"\ndirection = [0, 0, 0]\n");
    check(&e, 3, 13, "lights[0].direction", "zero vector");
    let e = err("[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\ndirection = [0.0, -0.0, 0.0]\n");
    check(&e, 4, 13, "lights[0].direction", "zero vector");
}

/// An object naming a material that does not exist is an error at its `material` value, and
/// the message lists what exists.
#[test]
fn unknown_material_is_rejected() {
    let text = "[[materials]]\nname = \"stone\"\n\n[[objects]]\nprimitive = \"cube\"\nmaterial = \"stones\"\n";
    let e = err(text);
    check(&e, 6, 12, "objects[0].material", "no material named `stones`");
    assert!(e.message.contains("`stone`"), "{e}");
    let e = err("[[objects]]\nprimitive = \"cube\"\nmaterial = \"x\"\n");
    check(&e, 3, 12, "objects[0].material", "defines no [[materials]]");
}

/// Two materials of one name would make `material = "name"` ambiguous.
#[test]
fn duplicate_material_names_are_rejected() {
    let text = "[[materials]]\nname = \"a\"\n[[materials]]\nname = \"b\"\n[[materials]]\nname = \"a\"\n";
    let e = err(text);
    check(&e, 6, 8, "materials[2].name", "already defined (line 2)");
}

/// A model file that is not there: the error names the scene field's place and the path.
#[test]
fn missing_model_names_field_and_path() {
    let text = "[[objects]]\nname = \"pot\"\nmodel = \"../models/teapot.obj\"\n";
    let e = match load_scene_str(text, Path::new(SOURCE), &MemFiles::default()) {
        Ok(_) => panic!("a missing model must fail"),
        Err(e) => e,
    };
    check(&e, 3, 9, "objects[0].model", "cannot read model `models/teapot.obj`");
    assert!(e.message.contains("no such file"), "{e}");
}

/// A texture file that is not there: same, at the material's field.
#[test]
fn missing_texture_names_field_and_path() {
    let text = "[[materials]]\nname = \"m\"\ndiffuse = [1, 1, 1]\nspecular = \"tex/mask.png\"\n";
    let e = match load_scene_str(text, Path::new(SOURCE), &MemFiles::default()) {
        Ok(_) => panic!("a missing texture must fail"),
        Err(e) => e,
    };
    check(&e, 4, 12, "materials[0].specular", "cannot read texture `scenes/tex/mask.png`");
}

/// A cut-out mask is a texture like the others: resolved against the scene's folder, shared with
/// a diffuse texture of the same file, and a missing file is an error at the `cutout` field.
#[test]
fn a_cutout_is_a_texture_at_its_field() {
    let text = "[[materials]]\nname = \"leaf\"\ndiffuse = \"../textures/leaf.png\"\ncutout = \"../textures/leaf.png\"\n\
                [[materials]]\nname = \"plain\"\n";
    let d = parse_scene_str(text, Path::new("/data/scenes/s.toml")).map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    assert_eq!(d.textures.len(), 1);
    assert_eq!((d.materials[0].cutout, d.materials[1].cutout), (Some(0), None));
    let text = "[[materials]]\nname = \"m\"\ncutout = \"tex/leaf.png\"\n";
    let e = match load_scene_str(text, Path::new(SOURCE), &MemFiles::default()) {
        Ok(_) => panic!("a missing mask must fail"),
        Err(e) => e,
    };
    check(&e, 3, 10, "materials[0].cutout", "cannot read texture `scenes/tex/leaf.png`");
}

/// A model or texture that is there but broken reports its own file (the OBJ or image
/// loader's error, passed through), not the scene.
#[test]
fn broken_model_and_texture_report_their_own_file() {
    let files = MemFiles::default().with("scenes/bad.obj", b"v 0 0 0\nf 1 2 9\n").with("scenes/bad.png", b"not a png");
    let model = "[[objects]]\nmodel = \"bad.obj\"\n";
    let e = match load_scene_str(model, Path::new(SOURCE), &files) {
        Ok(_) => panic!("a broken model must fail"),
        Err(e) => e,
    };
    assert_eq!(e.file, Path::new("scenes/bad.obj"), "{e}");
    let texture = "[[materials]]\nname = \"m\"\ndiffuse = \"bad.png\"\n";
    let e = match load_scene_str(texture, Path::new(SOURCE), &files) {
        Ok(_) => panic!("a broken texture must fail"),
        Err(e) => e,
    };
    assert_eq!(e.file, Path::new("scenes/bad.png"), "{e}");
}

/// A million lights is refused before a million `Light`s are built (by the size cap), and
/// one more light than the documented maximum is refused by count.
#[test]
fn too_many_lights_are_rejected() {
    let one = "[[lights]]\ntype = \"point\"\nposition = [0, 3, 0]\n";
    let million = one.repeat(1_000_000);
    let e = err(&million);
    assert!(e.message.contains("refused"), "{e}");
    assert!(e.message.contains(&MAX_SCENE_FILE_BYTES.to_string()), "{e}");

    let e = err(&one.repeat(MAX_LIGHTS + 1));
    assert_eq!(e.field.as_deref(), Some("lights"), "{e}");
    assert!(e.message.contains("at most 4096"), "{e}");
    assert_eq!(e.line, Some(1), "{e}");

    let ok = parse(&one.repeat(MAX_LIGHTS)).map(|d| d.lights.len());
    assert_eq!(ok.ok(), Some(MAX_LIGHTS));
}

/// Files over the cap are refused before parsing, from disk too, and without reading them.
#[test]
fn oversized_and_non_utf8_scene_files_are_rejected() {
    let dir = std::env::temp_dir().join(format!("ashlight-scene-test-{}", std::process::id()));
    assert!(std::fs::create_dir_all(&dir).is_ok());
    let big = dir.join("big.toml");
    let file = std::fs::File::create(&big).map(|f| f.set_len(MAX_SCENE_FILE_BYTES + 1));
    assert!(matches!(file, Ok(Ok(()))));
    let e = load_scene_file(&big).err();
    assert!(e.as_ref().is_some_and(|e| e.message.contains("refused")), "{e:?}");

    let latin1 = dir.join("latin1.toml");
    assert!(std::fs::write(&latin1, b"[scene]\n# caf\xe9\n").is_ok());
    let e = load_scene_file(&latin1).err();
    assert!(
        e.as_ref().is_some_and(|e| e.message.contains("UTF-8") && e.line == Some(2) && e.column == Some(6)),
        "{e:?}"
    );

    let e = load_scene_file(&dir.join("absent.toml")).err();
    assert!(e.as_ref().is_some_and(|e| e.message.contains("cannot read")), "{e:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The message format users see: `file:line:column: field `name`: what is wrong`.
#[test]
fn message_format_names_file_place_and_field() {
    let e = err(&format!("{POINT}{POINT}attenuation = [0, 0, 0]\n"));
    assert_eq!(
        e.to_string(),
        "scenes/test.toml:7:15: field `lights[1].attenuation`: attenuation [a, b, c] must not be all zero: 1/(a + b·d + c·d²) would be infinite"
    );
}

/// Keys a light or object kind does not use are errors, not silently ignored.
#[test]
fn keys_of_the_wrong_kind_are_rejected() {
    let e = err("[[lights]]\ntype = \"directional\"\ndirection = [0, -1, 0]\nposition = [0, 1, 0]\n");
    check(&e, 4, 12, "lights[0].position", "no position");
    let e = err("[[lights]]\ntype = \"directional\"\ndirection = [0, -1, 0]\nattenuation = [1, 0, 0]\n");
    check(&e, 4, 15, "lights[0].attenuation", "not attenuated");
    let e = err("[[lights]]\ntype = \"directional\"\ndirection = [0, -1, 0]\nmarker = true\n");
    check(&e, 4, 10, "lights[0].marker", "no marker");
    let e = err(&format!("{POINT}direction = [0, -1, 0]\n"));
    check(&e, 4, 13, "lights[0].direction", "no `direction`");
    let e = err(&format!("{POINT}inner_deg = 5\n"));
    check(&e, 4, 13, "lights[0].inner_deg", "only spot");
    let e = err("[[lights]]\ntype = \"point\"\n");
    check(&e, 1, 1, "lights[0]", "needs `position");
    let e = err("\n[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\n");
    check(&e, 2, 1, "lights[0]", "needs `direction");
    let e = err("[[lights]]\ntype = \"directional\"\n");
    check(&e, 1, 1, "lights[0]", "needs `direction");
    let e = err("[[lights]]\nposition = [0, 1, 0]\n");
    check(&e, 1, 1, "lights[0]", "missing field `type`");

    let e = err("[[objects]]\nprimitive = \"cube\"\nmodel = \"a.obj\"\n");
    check(&e, 2, 13, "objects[0].primitive", "not both");
    let e = err("[[objects]]\nname = \"nothing\"\n");
    check(&e, 1, 1, "objects[0]", "needs `model");
    let e = err("[[objects]]\nprimitive = \"cube\"\nsegments = 8\n");
    check(&e, 3, 12, "objects[0].segments", "only sphere, cone and cylinder");
    let e = err("[[objects]]\nprimitive = \"cone\"\nrings = 8\n");
    check(&e, 3, 9, "objects[0].rings", "only sphere");
    let e = err("[[objects]]\nprimitive = \"cube\"\ncrease_angle_deg = 30\n");
    check(&e, 3, 20, "objects[0].crease_angle_deg", "only OBJ");
    let e = err("[[objects]]\nmodel = \"a.obj\"\nsegments = 8\n");
    check(&e, 3, 12, "objects[0].segments", "only primitives");
}

/// Sizes a file asks for are bounded (a sphere of 10^9 segments would exhaust memory).
#[test]
fn primitive_resolution_is_bounded() {
    let e = err("[[objects]]\nprimitive = \"sphere\"\nsegments = 1000000000\n");
    check(&e, 3, 12, "objects[0].segments", "[3, 1024]");
    let e = err("[[objects]]\nprimitive = \"sphere\"\nrings = 1\n");
    check(&e, 3, 9, "objects[0].rings", "[2, 1024]");
    let e = err("[[objects]]\nprimitive = \"cylinder\"\nsegments = -3\n");
    check(&e, 3, 12, "objects[0].segments", "[3, 1024]");
    let e = err("[[objects]]\nmodel = \"a.obj\"\ncrease_angle_deg = 181\n");
    check(&e, 3, 20, "objects[0].crease_angle_deg", "[0, 180]");
}

/// Negative colours subtract light; zero or negative scale collapses or mirrors a mesh.
#[test]
fn negative_colours_and_bad_scales_are_rejected() {
    let e = err(&format!("{POINT}colour = [1, -0.5, 1]\n"));
    check(&e, 4, 14, "lights[0].colour[1]", ">= 0");
    let e = err("[[materials]]\nname = \"m\"\ndiffuse = [0.1, 0.2, -3]\n");
    check(&e, 3, 22, "materials[0].diffuse[2]", ">= 0");
    let e = err("[[materials]]\nname = \"m\"\ndiffuse = \"\"\n");
    check(&e, 3, 11, "materials[0].diffuse", "must not be empty");
    let e = err("[[objects]]\nprimitive = \"cube\"\nscale = 0\n");
    check(&e, 3, 9, "objects[0].scale", "scale factors");
    let e = err("[[objects]]\nprimitive = \"cube\"\nscale = [1, -1, 1]\n");
    check(&e, 3, 13, "objects[0].scale[1]", "scale factors");
    let e = err("[scene.shadows]\nreduce = 0\n");
    check(&e, 2, 10, "scene.shadows.reduce", "(0, 1]");
    let e = err("[scene.shadows]\nreduce = 1.01\n");
    check(&e, 2, 10, "scene.shadows.reduce", "(0, 1]");
    let e = err("[scene.shadows]\nresolution = 8\n");
    check(&e, 2, 14, "scene.shadows.resolution", "shadow map resolution");
    let e = err("[scene.shadows]\nmax_layers = 0\n");
    check(&e, 2, 14, "scene.shadows.max_layers", "1..=65536");
    let e = err("[scene.shadows]\nmax_memory_mib = 2000000\n");
    check(&e, 2, 18, "scene.shadows.max_memory_mib", "1..=1048576");
    let e = err("[scene.shadows]\nmax_layers = 1.5\n");
    check(&e, 2, 14, "scene.shadows.max_layers", "");
    let e = err("[scene.shadows]\nfilter = \"blurry\"\n");
    check(&e, 2, 10, "scene.shadows.filter", "unknown variant");
    let e = err("[scene.shadows]\nbias = { slope = -1 }\n");
    check(&e, 2, 18, "scene.shadows.bias.slope", "[0, 64]");
}

// ---- what a valid file gives -----------------------------------------------------------------

/// An empty file is a valid, empty scene with the documented defaults.
#[test]
fn empty_file_gives_documented_defaults() {
    let d = parse("").map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    assert_eq!(d.camera, Camera::default());
    assert_eq!(d.shading, ShadingModel::BlinnPhong);
    assert_eq!(d.shadows, ShadowSettings::default());
    assert_eq!(d.background, Vec3::ZERO);
    assert!(d.markers);
    assert!(d.lights.is_empty() && d.objects.is_empty() && d.materials.is_empty());
}

/// A light that says only its type and position gets S4's colour, strengths and attenuation;
/// markers default on for point/spot lights and off for directional ones.
#[test]
fn light_defaults_are_s4() {
    let text = format!(
        "{POINT}[[lights]]\ntype = \"directional\"\ndirection = [0, -2, 0]\n\
         [[lights]]\ntype = \"spot\"\nposition = [0, 2, 0]\ndirection = [3, 0, 4]\n"
    );
    let d = parse(&text).map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    let [p, dl, s] = d.lights.as_slice() else { panic!("three lights expected") };
    let colour = Vec3::new(1.0, 0.9, 0.8);
    assert_eq!((p.ambient, p.diffuse, p.specular), (colour, colour, colour));
    assert_eq!((p.k_ambient, p.k_diffuse, p.k_specular), (0.125, 1.25, 2.375));
    assert_eq!(p.attenuation, [1.0, 0.09, 0.032]);
    assert!(p.cast_shadows && p.marker && !dl.marker && s.marker);
    assert_eq!(p.name, "light 0");
    // Directions come out unit length.
    assert_eq!(dl.kind, LightKind::Directional { direction: Vec3::NEG_Y });
    let LightKind::Spot { direction, inner_deg, outer_deg, .. } = s.kind else { panic!("spot expected") };
    assert!((direction - Vec3::new(0.6, 0.0, 0.8)).length() < 1e-6);
    assert_eq!((inner_deg, outer_deg), (22.5, 30.0));
}

/// `colour` sets all three light colours, and each named colour overrides it; HDR is allowed.
#[test]
fn colour_shorthand_and_overrides() {
    let text = format!("{POINT}colour = [2, 3, 4]\nspecular = [0.5, 0.5, 0.5]\nmarker = false\ncast_shadows = false\n");
    let d = parse(&text).map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    let l = &d.lights[0];
    assert_eq!(l.ambient, Vec3::new(2.0, 3.0, 4.0));
    assert_eq!(l.diffuse, Vec3::new(2.0, 3.0, 4.0));
    assert_eq!(l.specular, Vec3::splat(0.5));
    assert!(!l.marker && !l.cast_shadows);
}

/// Materials default to S4's untextured colour and shininess 32; specular follows diffuse;
/// objects without a material share one built-in `default`.
#[test]
fn material_defaults_and_builtin_default_material() {
    let text = "[[materials]]\nname = \"red\"\ndiffuse = [1, 0, 0]\nmodel = \"phong\"\n\
                [[objects]]\nprimitive = \"cube\"\n[[objects]]\nprimitive = \"plane\"\nmaterial = \"red\"\n\
                [[objects]]\nprimitive = \"tetrahedron\"\n";
    let d = parse(text).map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    assert_eq!(d.materials.len(), 2);
    let red = &d.materials[0];
    assert_eq!(red.specular, ColourSource::Constant(Vec3::X));
    assert_eq!((red.shininess, red.alpha), (32.0, 1.0));
    assert_eq!(red.model, Some(ShadingModel::Phong));
    let default = &d.materials[1];
    assert_eq!(default.name, "default");
    assert_eq!(default.diffuse, ColourSource::Constant(Vec3::new(1.0, 227.0 / 255.0, 132.0 / 255.0)));
    let mats: Vec<usize> = d.objects.iter().map(|o| o.material).collect();
    assert_eq!(mats, [1, 0, 1]);

    // A user-defined `default` is used instead of the built-in one.
    let text = "[[materials]]\nname = \"default\"\ndiffuse = [0, 1, 0]\n[[objects]]\nprimitive = \"cube\"\n";
    let d = parse(text).map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    assert_eq!(d.materials.len(), 1);
    assert_eq!(d.objects[0].material, 0);
}

/// Transform = T·R·S with rotations applied about X, then Y, then Z: a wrong order moves
/// every object somewhere else.
#[test]
fn transform_is_translate_rotate_scale() {
    let text = "[[objects]]\nprimitive = \"cube\"\nposition = [10, 0, 0]\nrotation_deg = [90, 90, 0]\nscale = [2, 3, 4]\n\
                [[objects]]\nprimitive = \"cube\"\nscale = 2\n";
    let d = parse(text).map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    let m = d.objects[0].transform;
    // +Y scaled to (0, 3, 0); about X by 90° to (0, 0, 3); about Y by 90° to (3, 0, 0); moved.
    let p = m * Vec4::new(0.0, 1.0, 0.0, 1.0);
    assert!((p.truncate() - Vec3::new(13.0, 0.0, 0.0)).length() < 1e-5, "{p}");
    // +X scaled to (2, 0, 0); X rotation keeps it; Y by 90° takes +X to -Z.
    let p = m * Vec4::new(1.0, 0.0, 0.0, 1.0);
    assert!((p.truncate() - Vec3::new(10.0, 0.0, -2.0)).length() < 1e-5, "{p}");
    assert_eq!(d.objects[1].transform, Mat4::from_scale(Vec3::splat(2.0)));
    assert_eq!(d.objects[1].name, "object 1");
}

/// A model or texture used several times is read once (same resolved path and crease angle),
/// and so is a primitive with the same parameters; paths resolve against the scene's folder.
#[test]
fn assets_are_resolved_and_deduplicated() {
    let text = "[[materials]]\nname = \"a\"\ndiffuse = \"../textures/t.png\"\nspecular = \"../textures/./t.png\"\n\
                [[materials]]\nname = \"b\"\ndiffuse = \"../textures/u.png\"\nspecular = \"../textures/t.png\"\n\
                [[objects]]\nmodel = \"../models/m.obj\"\n\
                [[objects]]\nmodel = \"../models/../models/m.obj\"\nmaterial = \"b\"\n\
                [[objects]]\nmodel = \"../models/m.obj\"\ncrease_angle_deg = 10\n\
                [[objects]]\nprimitive = \"sphere\"\n\
                [[objects]]\nprimitive = \"sphere\"\nsegments = 32\nrings = 16\n\
                [[objects]]\nprimitive = \"sphere\"\nsegments = 8\n";
    let d = parse_scene_str(text, Path::new("/data/scenes/s.toml")).map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    let textures: Vec<&Path> = d.textures.iter().map(|t| t.source.as_path()).collect();
    assert_eq!(textures, [Path::new("/data/textures/t.png"), Path::new("/data/textures/u.png")]);
    assert_eq!(d.materials[0].specular, ColourSource::Texture(0));
    assert_eq!(d.materials[1].diffuse, ColourSource::Texture(1));
    assert_eq!(d.materials[1].specular, ColourSource::Texture(0));
    let meshes: Vec<&MeshSource> = d.meshes.iter().map(|m| &m.source).collect();
    let obj = |c: f32| MeshSource::Obj { path: PathBuf::from("/data/models/m.obj"), crease_angle_deg: c };
    assert_eq!(
        meshes,
        [
            &obj(mesh::DEFAULT_CREASE_ANGLE_DEG),
            &obj(10.0),
            &MeshSource::Primitive(Primitive::Sphere { segments: 32, rings: 16 }),
            &MeshSource::Primitive(Primitive::Sphere { segments: 8, rings: 16 }),
        ]
    );
    let used: Vec<usize> = d.objects.iter().map(|o| o.mesh).collect();
    assert_eq!(used, [0, 0, 1, 2, 2, 3]);
    // The first mention is where a read error will point.
    assert_eq!((d.meshes[0].line, d.meshes[0].field.as_str()), (10, "objects[0].model"));
}

/// The order of stages: loading keeps the description's indices, and primitives come from
/// `primitives::build`.
#[test]
fn load_keeps_indices() {
    let text =
        "[[objects]]\nprimitive = \"cube\"\n[[objects]]\nprimitive = \"plane\"\n[[objects]]\nprimitive = \"cube\"\n";
    let scene = load_scene_str(text, Path::new(SOURCE), &MemFiles::default()).map_err(|e| e.to_string());
    let Ok(scene) = scene else { panic!("{scene:?}") };
    assert_eq!(scene.meshes.len(), 2);
    assert_eq!(scene.meshes[0], primitives::build(Primitive::Cube));
    assert_eq!(scene.meshes[1], primitives::build(Primitive::Plane));
    assert_eq!(scene.source, SOURCE);
}

/// No input panics: every prefix of the default scene, and the default scene with junk
/// written over each line, gives Ok or an InputError with a message.
#[test]
fn no_panics_on_truncated_or_corrupted_files() {
    let text = assets::DEFAULT_SCENE_TOML;
    for (i, _) in text.char_indices() {
        if let Err(e) = parse(&text[..i]) {
            assert!(!e.message.is_empty());
        }
    }
    let junk = ["= [", "nan", "[[lights]]", "\"", "x = {", "1e999", "[a.b]\nc = [[[1]]]", "é = -inf"];
    for (n, line) in text.lines().enumerate() {
        for j in junk {
            let corrupted: String = text
                .lines()
                .enumerate()
                .map(|(k, l)| if k == n { format!("{l}{j}\n") } else { format!("{l}\n") })
                .collect();
            if let Err(e) = parse(&corrupted) {
                assert!(!e.message.is_empty(), "{line}");
            }
        }
    }
}

// ---- shipped scenes --------------------------------------------------------------------------

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes")
}

/// Every scene under assets/scenes parses and has the lights and objects it was written with;
/// a new scene must be added to this table.
#[test]
fn shipped_scenes_parse_with_expected_counts() {
    // (file, lights, objects, meshes, textures)
    let expected: &[(&str, usize, usize, usize, usize)] = &[
        ("default.toml", 2, 8, 6, 2),
        ("spot.toml", 2, 6, 6, 0),
        ("directional.toml", 1, 7, 6, 0),
        ("many-lights.toml", 24, 26, 6, 0),
    ];
    let mut seen = Vec::new();
    let entries = std::fs::read_dir(scenes_dir()).map(|d| d.flatten().collect::<Vec<_>>());
    let Ok(entries) = entries else { panic!("assets/scenes is missing") };
    for entry in entries {
        let path = entry.path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let name = entry.file_name().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        let d = parse_scene_str(&text, &path).map_err(|e| e.to_string());
        let Ok(d) = d else { panic!("{name}: {d:?}") };
        let Some(&(_, lights, objects, meshes, textures)) = expected.iter().find(|(n, ..)| *n == name) else {
            panic!("{name} is not listed in this test")
        };
        assert_eq!(
            (d.lights.len(), d.objects.len(), d.meshes.len(), d.textures.len()),
            (lights, objects, meshes, textures),
            "{name}"
        );
        seen.push(name);
    }
    assert_eq!(seen.len(), expected.len(), "scenes found: {seen:?}");
}

/// The embedded default scene is S4's: two point lights with S4's parameters, ground colour,
/// untextured colour, the red transparent object, shininess 32, textured polyhedra.
#[test]
fn default_scene_has_s4_values() {
    let d =
        parse_scene_str(assets::DEFAULT_SCENE_TOML, Path::new(assets::DEFAULT_SCENE_SOURCE)).map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    assert_eq!(d.lights.len(), 2);
    for l in &d.lights {
        assert!(matches!(l.kind, LightKind::Point { .. }) && l.marker);
        assert_eq!(l.diffuse, Vec3::new(1.0, 0.9, 0.8));
        assert_eq!((l.k_ambient, l.k_diffuse, l.k_specular), (0.125, 1.25, 2.375));
        assert_eq!(l.attenuation, [1.0, 0.09, 0.032]);
    }
    let by_name = |n: &str| d.materials.iter().find(|m| m.name == n);
    assert_eq!(by_name("ground").map(|m| m.diffuse.clone()), Some(ColourSource::Constant(Vec3::splat(0.4))));
    let glass = by_name("red glass");
    assert_eq!(glass.map(|m| (m.diffuse.clone(), m.alpha)), Some((ColourSource::Constant(Vec3::X), 0.2)));
    let untextured = by_name("untextured").map(|m| m.diffuse.clone());
    let Some(ColourSource::Constant(c)) = untextured else { panic!("untextured colour") };
    assert!((c - Vec3::from_array(DEFAULT_SURFACE_COLOUR)).length() < 1e-5);
    let painted = by_name("painted");
    assert_eq!(
        painted.map(|m| (m.diffuse.clone(), m.specular.clone())),
        Some((ColourSource::Texture(0), ColourSource::Texture(1)))
    );
    assert!(d.materials.iter().all(|m| m.shininess == 32.0));
    let textures: Vec<PathBuf> = d.textures.iter().map(|t| t.source.clone()).collect();
    assert_eq!(
        textures,
        [
            PathBuf::from("<embedded default>/textures/painted_diffuse.png"),
            PathBuf::from("<embedded default>/textures/specular_mask.png"),
        ]
    );
    // Every file the scene names is embedded.
    let files = assets::EmbeddedFiles::default_assets();
    for m in &d.meshes {
        if let MeshSource::Obj { path, .. } = &m.source {
            assert!(files.read(path).is_ok(), "{}", path.display());
        }
    }
    for t in &d.textures {
        assert!(files.read(&t.source).is_ok(), "{}", t.source.display());
    }
}

/// With the real models and textures in place (they are generated by other parts of the
/// build), the embedded default scene loads completely. Skipped while they are placeholders.
#[test]
fn default_scene_loads_when_assets_are_real() {
    let files = assets::EmbeddedFiles::default_assets();
    if files.files().iter().any(|(_, bytes)| bytes.is_empty()) {
        crate::testing::skip("embedded models/textures are still empty placeholders");
        return;
    }
    let scene = default_scene().map_err(|e| e.to_string());
    let Ok(scene) = scene else { panic!("{scene:?}") };
    assert_eq!(scene.objects.len(), 8);
    assert_eq!(scene.textures.len(), 2);
    assert!(scene.meshes.iter().all(|m| !m.indices.is_empty()));
}

/// Deep nesting must give an error, not overflow the stack (in the parser or in our walk that
/// names the field).
#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    for depth in [50, 100, 100_000] {
        let arrays = format!("[camera]\nposition = {}{}\n", "[".repeat(depth), "]".repeat(depth));
        let e = err(&arrays);
        assert!(!e.message.is_empty(), "{e}");
        let tables = format!("[camera]\nposition = {}{}\n", "{a = ".repeat(depth), "}".repeat(depth));
        let e = err(&tables);
        assert!(!e.message.is_empty(), "{e}");
        let keys = format!("{} = 1\n", vec!["k"; depth].join("."));
        let e = err(&keys);
        assert!(!e.message.is_empty(), "{e}");
    }
}

/// Dotted keys and inline tables are ordinary TOML; they must parse the same, and errors in
/// them must still be placed (tables written with dotted keys carry no span of their own).
#[test]
fn dotted_keys_and_inline_tables_work() {
    let text = "camera.position = [0, 3, 6]\nscene.shadows.reduce = 0.25\n\
                lights = [{ type = \"point\", position = [0, 2, 0] }, { type = \"directional\", direction = [0, -1, 0] }]\n";
    let d = parse(text).map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    assert_eq!(d.camera.position, Vec3::new(0.0, 3.0, 6.0));
    assert_eq!(d.shadows.reduce, 0.25);
    assert_eq!(d.lights.len(), 2);
    let e = err("camera.fov_y_deg = 0\n");
    check(&e, 1, 20, "camera.fov_y_deg", "between 0 and 180");
    let e = err("lights = [{ type = \"point\" }]\n");
    check(&e, 1, 11, "lights[0]", "needs `position");
}

/// Cascades (issue 17): counts outside 1..=MAX_CASCADES, on a light that is not directional, a
/// split λ outside [0, 1] and a shadow distance that is not positive are errors at their key;
/// good values reach the scene.
#[test]
fn cascade_settings_are_checked_where_they_are_written() {
    let sun = "[[lights]]\ntype = \"directional\"\ndirection = [0, -1, 0]\n";
    let e = err("[scene.shadows]\ncascades = 0\n");
    check(&e, 2, 12, "scene.shadows.cascades", "cascades must be an integer in [1, 8]");
    let e = err("[scene.shadows]\ncascades = 9\n");
    check(&e, 2, 12, "scene.shadows.cascades", "found 9");
    let e = err("[scene.shadows]\ncascade_lambda = 1.5\n");
    check(&e, 2, 18, "scene.shadows.cascade_lambda", "[0, 1]");
    let e = err("[scene.shadows]\nshadow_distance = -1\n");
    check(&e, 2, 19, "scene.shadows.shadow_distance", "must be > 0");
    let e = err("[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\ncascades = 2\n");
    check(&e, 4, 12, "lights[0].cascades", "directional lights only");
    let e = err(&format!("{sun}cascades = 12\n"));
    check(&e, 4, 12, "lights[0].cascades", "found 12");
    let text =
        format!("[scene.shadows]\ncascades = 3\ncascade_lambda = 0.5\nshadow_distance = 250\n{sun}cascades = 2\n");
    let d = parse(&text).map_err(|e| e.to_string());
    let Ok(d) = d else { panic!("{d:?}") };
    assert_eq!((d.shadows.cascades, d.shadows.cascade_lambda, d.shadows.shadow_distance), (Some(3), 0.5, Some(250.0)));
    assert_eq!(d.lights[0].shadow.cascades, Some(2));
}
