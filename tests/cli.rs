//! End-to-end tests of the `ashlight` binary (S17, S23) on whatever Vulkan device the machine
//! has (lavapipe in CI): headless renders to PNG and EXR, `--validate`, `info`, `plan`, every
//! shipped scene, a model given instead of a scene (`render MODEL.obj`, `--save-scene`,
//! `--no-ground`, issue 14), and every kind of bad input a user can hand it. A bad input must give a
//! non-zero exit, a message naming the file, the place and the field, no panic, and no output
//! file (neither the target nor a leftover temporary file).
//!
//! Renders are kept at 128×128 or less so the suite stays quick on a CPU driver. Fixtures are
//! written into a fresh temporary folder per test, except tests/data/all-keys.toml.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use tempfile::TempDir;

const MANIFEST: &str = env!("CARGO_MANIFEST_DIR");

/// Runs `ashlight` with `args` in `dir`, with validation forced off unless asked for on the
/// command line (an inherited ASHLIGHT_VALIDATION must not change the outcome).
fn ashlight(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ashlight"))
        .args(args)
        .current_dir(dir)
        .env_remove("ASHLIGHT_VALIDATION")
        .env("RUST_LOG", "warn")
        .output()
        .expect("the ashlight binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Panics with both streams unless the run succeeded.
fn assert_success(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed ({}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        text(&out.stdout),
        text(&out.stderr)
    );
    assert!(!text(&out.stderr).contains("panicked"), "{what} panicked:\n{}", text(&out.stderr));
}

/// Names in `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("the folder can be listed")
        .map(|e| e.expect("a folder entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The run failed cleanly: exit code 1, one `error: ` line containing every `needle`, no panic,
/// no `output` file in `dir` and no temporary `.NAME.tmp-*` left there. Returns stderr.
fn assert_clean_failure(dir: &Path, out: &Output, output: &str, needles: &[&str]) -> String {
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "expected exit code 1:\nstdout:\n{}\nstderr:\n{stderr}", text(&out.stdout));
    assert!(!stderr.contains("panicked"), "panicked:\n{stderr}");
    assert!(stderr.starts_with("error: "), "the message must start with `error: `:\n{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "stderr lacks {needle:?}:\n{stderr}");
    }
    let names = entries(dir);
    assert!(!names.iter().any(|n| n == output), "a failed run wrote {output}: {names:?}");
    assert!(!names.iter().any(|n| n.contains(".tmp-")), "a failed run left a temporary file: {names:?}");
    stderr
}

/// A scratch folder holding `scene.toml` with `scene` as its text.
fn scene_dir(scene: &str) -> TempDir {
    let dir = tempfile::tempdir().expect("a temporary folder");
    std::fs::write(dir.path().join("scene.toml"), scene).expect("the scene is written");
    dir
}

/// A camera and one point light, for fixtures that add one bad thing.
const BASE: &str = r#"[camera]
position = [0.0, 2.0, 6.0]

[[lights]]
type = "point"
position = [1.0, 3.0, 1.0]
"#;

/// Renders `scene.toml` in `dir` to out.png at 32×32 and checks it failed cleanly with `needles`.
fn assert_scene_fails(dir: &TempDir, needles: &[&str]) -> String {
    let out = ashlight(dir.path(), &["render", "scene.toml", "-o", "out.png", "--width", "32", "--height", "32"]);
    assert_clean_failure(dir.path(), &out, "out.png", needles)
}

/// A small valid PNG, made with the `image` crate: a 16×16 RGB gradient.
fn small_png() -> Vec<u8> {
    let img = image::RgbImage::from_fn(16, 16, |x, y| image::Rgb([(x * 16) as u8, (y * 16) as u8, 128]));
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png).expect("PNG encodes");
    bytes.into_inner()
}

/// Renders the default scene to `name` (size `side`) in a new folder, returning the folder.
fn render_default(name: &str, side: u32, extra: &[&str]) -> TempDir {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let side = side.to_string();
    let mut args = vec!["render", "-o", name, "--width", side.as_str(), "--height", side.as_str()];
    args.extend_from_slice(extra);
    let out = ashlight(dir.path(), &args);
    assert_success(&out, &format!("render -o {name}"));
    assert_eq!(entries(dir.path()), [name], "render leaves exactly its output");
    dir
}

// ---------------------------------------------------------------------------------------------
// What works

#[test]
fn render_default_scene_to_png() {
    // Failing means the headless path (S17) does not write a decodable sRGB PNG of the asked
    // size, or writes a blank image (nothing drawn, or everything clipped).
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = ashlight(dir.path(), &["render", "-o", "out.png", "--width", "128", "--height", "96"]);
    assert_success(&out, "render");
    assert!(text(&out.stdout).contains("wrote out.png (128×96"), "{}", text(&out.stdout));
    let img = image::open(dir.path().join("out.png")).expect("the PNG decodes").to_rgb8();
    assert_eq!(img.dimensions(), (128, 96));
    let first = *img.get_pixel(0, 0);
    assert!(img.pixels().any(|p| *p != first), "the image is all one colour {first:?}");
    let distinct: std::collections::HashSet<_> = img.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 50, "only {} distinct colours: nothing lit or textured?", distinct.len());
    assert_eq!(entries(dir.path()), ["out.png"], "no temporary file is left");
}

#[test]
fn render_default_scene_to_exr() {
    // Failing means EXR output (linear float, S17) is unreadable, carries NaN/inf (S20), or is
    // black everywhere.
    let dir = render_default("out.exr", 64, &[]);
    let (w, h, px) = ashlight::output::read_image_linear(&dir.path().join("out.exr")).expect("the EXR reads back");
    assert_eq!((w, h, px.len()), (64, 64, 64 * 64 * 4));
    assert!(px.iter().all(|v| v.is_finite()), "non-finite values in the EXR");
    let lit = px.chunks_exact(4).filter(|p| p[0] + p[1] + p[2] > 0.0).count();
    assert!(lit > 64 * 64 / 2, "only {lit} of {} pixels have any light", 64 * 64);
}

#[test]
fn validated_render_is_clean() {
    // Failing means the Khronos validation layer reported an error or warning on the default
    // scene (the binary exits non-zero then), or the layer is missing.
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = ashlight(dir.path(), &["--validate", "render", "-o", "v.png", "--width", "64", "--height", "64"]);
    assert_success(&out, "--validate render");
    assert!(dir.path().join("v.png").is_file());
}

#[test]
fn info_lists_a_device_with_sample_counts() {
    // Failing means `info` finds no device or stops reporting the MSAA counts users pick from.
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = ashlight(dir.path(), &["info"]);
    assert_success(&out, "info");
    let stdout = text(&out.stdout);
    assert!(stdout.contains("device 0: "), "{stdout}");
    let msaa = stdout.lines().find(|l| l.contains("MSAA")).unwrap_or_else(|| panic!("no MSAA line:\n{stdout}"));
    let counts: Vec<u32> =
        msaa.rsplit(':').next().unwrap_or("").split(',').filter_map(|n| n.trim().parse().ok()).collect();
    assert!(counts.contains(&1), "sample counts {counts:?} in {msaa:?}");
}

#[test]
fn plan_prints_shadow_layers_of_the_default_scene() {
    // Failing means `plan` no longer shows the shadow layers (two point lights: six cube faces
    // each), which `--debug-shadow` users need to pick a layer.
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = ashlight(dir.path(), &["plan"]);
    assert_success(&out, "plan");
    let stdout = text(&out.stdout);
    assert!(stdout.contains("shadow layers:"), "{stdout}");
    let layers = stdout.lines().filter(|l| l.trim_start().starts_with("layer ")).count();
    assert!(layers >= 12, "{layers} layer lines:\n{stdout}");
}

#[test]
fn every_shipped_scene_renders_validated() {
    // Failing means a scene in assets/scenes (or tests/data/all-keys.toml, which sets every
    // key) no longer loads, or renders with validation errors.
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(Path::new(MANIFEST).join("assets/scenes"))
        .expect("assets/scenes exists")
        .map(|e| e.expect("a folder entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 4, "shipped scenes: {scenes:?}");
    scenes.push(Path::new(MANIFEST).join("tests/data/all-keys.toml"));
    let dir = tempfile::tempdir().expect("a temporary folder");
    for scene in &scenes {
        let scene = scene.to_str().expect("a UTF-8 path");
        let out =
            ashlight(dir.path(), &["--validate", "render", scene, "-o", "s.png", "--width", "64", "--height", "64"]);
        assert_success(&out, &format!("--validate render {scene}"));
        let img = image::open(dir.path().join("s.png")).expect("the PNG decodes").to_rgb8();
        let first = *img.get_pixel(0, 0);
        assert!(img.pixels().any(|p| *p != first), "{scene}: all one colour");
    }
}

#[test]
fn unsupported_sample_count_is_clamped() {
    // Failing means `--samples 3` (no device supports 3) fails instead of falling back to a
    // supported count, as the option's help promises.
    let dir = render_default("s3.png", 32, &["--samples", "3"]);
    let img = image::open(dir.path().join("s3.png")).expect("the PNG decodes");
    assert_eq!((img.width(), img.height()), (32, 32));
}

#[test]
fn debug_shadow_layer_zero_renders() {
    // Failing means a valid `--debug-shadow` layer no longer writes its depth image.
    let dir = render_default("d0.png", 32, &["--debug-shadow", "0"]);
    let img = image::open(dir.path().join("d0.png")).expect("the PNG decodes").to_luma8();
    let first = img.get_pixel(0, 0).0[0];
    assert!(img.pixels().any(|p| p.0[0] != first), "the shadow layer is all one value");
}

#[test]
fn debug_hierarchy_level_renders_both_halves() {
    // Failing means `--debug-hierarchy` does not write the level of the layer's min/max chain
    // it names (its side is the default 1024² layer's 512 >> level, farthest | nearest side by
    // side), or writes a blank one (the chain was not built with the layer).
    let dir = render_default("h2.png", 32, &["--debug-shadow", "0", "--debug-hierarchy", "2"]);
    let img = image::open(dir.path().join("h2.png")).expect("the PNG decodes").to_luma8();
    assert_eq!(img.dimensions(), (256, 128));
    let first = img.get_pixel(0, 0).0[0];
    assert!(img.pixels().any(|p| p.0[0] != first), "the hierarchy level is all one value");
    // The nearest depth of a block is never farther than its farthest: right ≥ left everywhere.
    let darker = (0..128)
        .flat_map(|y| (0..128).map(move |x| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x + 128, y).0[0] < img.get_pixel(x, y).0[0]);
    assert_eq!(darker.count(), 0, "a block's nearest depth reads farther than its farthest");
}

#[test]
fn debug_hierarchy_level_out_of_range_is_a_clear_error() {
    // Failing means a level past the chain panics, reads out of bounds or writes a file.
    let dir = tempfile::tempdir().expect("a temporary folder");
    let args =
        ["render", "-o", "h.png", "--width", "32", "--height", "32", "--debug-shadow", "0", "--debug-hierarchy", "10"];
    let out = ashlight(dir.path(), &args);
    assert_clean_failure(dir.path(), &out, "h.png", &["--debug-hierarchy 10", "levels 0 to 9"]);
}

// ---------------------------------------------------------------------------------------------
// Bad scene files (S23)

#[test]
fn unknown_key_is_named_with_its_place() {
    // Failing means a typo in a key is ignored or reported without file:line:column and field.
    let dir = scene_dir(&format!("{BASE}\n[[objects]]\nprimitive = \"cube\"\ncolour = 3\n"));
    assert_scene_fails(&dir, &["scene.toml:10:1: field `objects[0].colour`: unknown field `colour`"]);
}

#[test]
fn wrong_type_is_named_with_its_place() {
    // Failing means a string where a vector belongs is accepted or misplaced.
    let dir = scene_dir(&format!("{BASE}\n[[objects]]\nprimitive = \"cube\"\nposition = \"up\"\n"));
    assert_scene_fails(&dir, &["scene.toml:10:12: field `objects[0].position`: invalid type: string \"up\""]);
}

#[test]
fn nan_is_rejected() {
    // Failing means NaN from a scene file could reach pixels (S20).
    let dir = scene_dir(&format!("{BASE}\n[[objects]]\nprimitive = \"cube\"\nposition = [nan, 0.0, 0.0]\n"));
    assert_scene_fails(&dir, &["scene.toml:10:13: field `objects[0].position[0]`: must be a finite number, found NaN"]);
}

#[test]
fn infinity_is_rejected() {
    // Failing means an infinite scale (or any inf) is accepted.
    let dir = scene_dir(&format!("{BASE}\n[[objects]]\nprimitive = \"cube\"\nscale = inf\n"));
    assert_scene_fails(&dir, &["scene.toml:10:9: field `objects[0].scale`: must be a finite number, found inf"]);
    let dir = scene_dir(&BASE.replace("[0.0, 2.0, 6.0]", "[0.0, -inf, 6.0]"));
    assert_scene_fails(&dir, &["scene.toml:2:18: field `camera.position[1]`", "finite"]);
}

#[test]
fn zero_attenuation_is_rejected() {
    // Failing means 1/(a + b·d + c·d²) = 1/0 could reach the shader.
    let dir = scene_dir("[[lights]]\ntype = \"point\"\nposition = [1.0, 3.0, 1.0]\nattenuation = [0, 0, 0]\n");
    assert_scene_fails(
        &dir,
        &["scene.toml:4:15: field `lights[0].attenuation`: attenuation [a, b, c] must not be all zero"],
    );
}

#[test]
fn negative_strength_is_rejected() {
    // Failing means a light could subtract light (negative k_d).
    let dir = scene_dir("[[lights]]\ntype = \"point\"\nposition = [1.0, 3.0, 1.0]\ndiffuse_strength = -1.0\n");
    assert_scene_fails(&dir, &["scene.toml:4:20: field `lights[0].diffuse_strength`: must be >= 0, found -1"]);
}

#[test]
fn spot_inner_not_below_outer_is_rejected() {
    // Failing means the smooth step between inner and outer could divide by zero or invert.
    for (inner, outer) in [("30", "20"), ("20", "20")] {
        let dir = scene_dir(&format!(
            "[[lights]]\ntype = \"spot\"\nposition = [1.0, 3.0, 1.0]\ndirection = [0, -1, 0]\n\
             inner_deg = {inner}\nouter_deg = {outer}\n"
        ));
        assert_scene_fails(&dir, &["scene.toml:5:13: field `lights[0].inner_deg`", "inner_deg < outer_deg"]);
    }
}

#[test]
fn alpha_above_one_is_rejected() {
    // Failing means an out-of-range opacity is accepted.
    let dir = scene_dir(&format!("{BASE}\n[[materials]]\nname = \"m\"\nalpha = 1.5\n"));
    assert_scene_fails(&dir, &["scene.toml:10:9: field `materials[0].alpha`: must lie in [0, 1]", "found 1.5"]);
}

#[test]
fn toml_syntax_error_has_a_place() {
    // Failing means a syntax error is reported without line and column.
    let dir = scene_dir(&format!("{BASE}\n[[objects]\nprimitive = \"cube\"\n"));
    assert_scene_fails(&dir, &["scene.toml:8:"]);
}

#[test]
fn scene_that_is_not_utf8_is_rejected_with_a_place() {
    // Failing means binary junk in a scene panics the reader or loses the place.
    let dir = tempfile::tempdir().expect("a temporary folder");
    std::fs::write(dir.path().join("scene.toml"), b"[camera]\nfov_y_deg = 4\xff5\n").expect("written");
    assert_scene_fails(&dir, &["scene.toml:2:14: scene files must be UTF-8 text"]);
}

#[test]
fn missing_model_is_named_at_the_scene_field() {
    // Failing means a missing OBJ gives an error without the scene place that names it.
    let dir = scene_dir(&format!("{BASE}\n[[objects]]\nmodel = \"nope.obj\"\n"));
    assert_scene_fails(&dir, &["scene.toml:9:9: field `objects[0].model`: cannot read model `nope.obj`"]);
}

#[test]
fn missing_texture_is_named_at_the_scene_field() {
    // Failing means a missing texture gives an error without the scene place that names it.
    let dir = scene_dir(&format!(
        "{BASE}\n[[materials]]\nname = \"default\"\ndiffuse = \"nope.png\"\n\n[[objects]]\nprimitive = \"cube\"\n"
    ));
    assert_scene_fails(&dir, &["scene.toml:10:11: field `materials[0].diffuse`: cannot read texture `nope.png`"]);
}

/// A scene whose default material's diffuse texture is `tex.png`, holding `bytes`.
fn texture_scene(bytes: &[u8]) -> TempDir {
    let dir = scene_dir(&format!(
        "{BASE}\n[[materials]]\nname = \"default\"\ndiffuse = \"tex.png\"\n\n[[objects]]\nprimitive = \"cube\"\n"
    ));
    std::fs::write(dir.path().join("tex.png"), bytes).expect("the texture is written");
    dir
}

#[test]
fn random_bytes_named_png_are_rejected() {
    // Failing means a file that is not an image at all panics the decoder or is not named.
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let junk: Vec<u8> = (0..4096)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 24) as u8
        })
        .collect();
    assert_scene_fails(&texture_scene(&junk), &["tex.png: unknown image format"]);
    // The same junk behind a PNG signature must fail as a corrupt PNG, not as an unknown format.
    let mut signed = b"\x89PNG\r\n\x1a\n".to_vec();
    signed.extend_from_slice(&junk);
    assert_scene_fails(&texture_scene(&signed), &["tex.png: corrupt PNG"]);
}

#[test]
fn truncated_png_is_rejected() {
    // Failing means a cut-off download panics the decoder or renders with garbage.
    let png = small_png();
    for cut in [png.len() / 2, png.len() - 13, 30] {
        let stderr = assert_scene_fails(&texture_scene(&png[..cut]), &["tex.png: "]);
        assert!(stderr.to_lowercase().contains("png"), "{stderr}");
    }
}

#[test]
fn huge_png_header_is_rejected_before_decoding() {
    // Failing means a 60-byte file claiming 100000×100000 pixels is allocated for.
    let mut png = small_png();
    png[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    png[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    assert_scene_fails(&texture_scene(&png[..64]), &["tex.png: ", "100000"]);
}

/// A scene with one object whose model is `model.obj`, holding `obj`.
fn obj_scene(obj: &str) -> TempDir {
    let dir = scene_dir(&format!("{BASE}\n[[objects]]\nmodel = \"model.obj\"\n"));
    std::fs::write(dir.path().join("model.obj"), obj).expect("the model is written");
    dir
}

#[test]
fn malformed_obj_line_names_the_obj_file_and_place() {
    // Failing means an OBJ syntax error is blamed on the scene or lacks the OBJ's line:column.
    let dir = obj_scene("v 0 0 0\nv 1 2 x\nv 0 1 0\nf 1 2 3\n");
    assert_scene_fails(&dir, &["error: model.obj:2:7: field `v`: `x` is not a number"]);
}

#[test]
fn huge_obj_face_index_is_rejected() {
    // Failing means an index of 10^12 is truncated, wraps, or makes the loader allocate.
    let dir = obj_scene("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 1000000000000\n");
    assert_scene_fails(&dir, &["model.obj:4:7: field `f`: index 1000000000000 is out of range"]);
}

#[test]
fn obj_without_faces_is_rejected() {
    // Failing means an empty mesh reaches the renderer (zero-sized buffers).
    let dir = obj_scene("# nothing\nv 0 0 0\n");
    assert_scene_fails(&dir, &["model.obj: no faces"]);
}

#[test]
fn scene_file_that_does_not_exist() {
    // Failing means a typo in the scene name panics or does not name the file.
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = ashlight(dir.path(), &["render", "missing.toml", "-o", "out.png"]);
    assert_clean_failure(dir.path(), &out, "out.png", &["missing.toml: cannot read scene file"]);
    let out = ashlight(dir.path(), &["plan", "missing.toml"]);
    assert_clean_failure(dir.path(), &out, "out.png", &["missing.toml: cannot read scene file"]);
}

#[test]
fn scene_path_that_is_a_folder() {
    // Failing means reading a folder as a scene panics or hangs.
    let dir = tempfile::tempdir().expect("a temporary folder");
    std::fs::create_dir(dir.path().join("sub.toml")).expect("a folder");
    let out = ashlight(dir.path(), &["render", "sub.toml", "-o", "out.png"]);
    assert_clean_failure(dir.path(), &out, "out.png", &["sub.toml: cannot read scene file"]);
}

// ---------------------------------------------------------------------------------------------
// Bad command lines and outputs

#[test]
fn unknown_output_extension_is_rejected() {
    // Failing means `-o out.jpg` writes some other format under that name, or nothing is said.
    for name in ["out.jpg", "out"] {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let out = ashlight(dir.path(), &["render", "-o", name, "--width", "32", "--height", "32"]);
        assert_clean_failure(dir.path(), &out, name, &[name, "unsupported image extension", ".png", ".exr"]);
        assert!(entries(dir.path()).is_empty());
    }
}

#[test]
fn output_folder_that_does_not_exist() {
    // Failing means the render runs before the bad output path is noticed, or the message
    // repeats itself or hides the path.
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = ashlight(dir.path(), &["render", "-o", "nodir/out.png", "--width", "32", "--height", "32"]);
    let stderr = assert_clean_failure(
        dir.path(),
        &out,
        "nodir",
        &["error: nodir/out.png: the output folder `nodir` does not exist"],
    );
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn output_that_is_a_folder_keeps_it_and_leaves_no_temporary() {
    // Failing means the temporary file survives a failed rename, or the error is repeated.
    let dir = tempfile::tempdir().expect("a temporary folder");
    std::fs::create_dir(dir.path().join("d.png")).expect("a folder");
    let out = ashlight(dir.path(), &["render", "-o", "d.png", "--width", "32", "--height", "32"]);
    let stderr = assert_clean_failure(dir.path(), &out, "none", &["d.png: cannot replace target"]);
    assert_eq!(stderr.matches("os error").count(), 1, "the cause is printed once: {stderr}");
    assert_eq!(entries(dir.path()), ["d.png"]);
}

#[test]
fn zero_width_is_rejected() {
    // Failing means an empty image reaches Vulkan (a validation error or a crash) or a file.
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = ashlight(dir.path(), &["render", "-o", "w.png", "--width", "0", "--height", "32"]);
    assert_clean_failure(dir.path(), &out, "w.png", &["0×32", "out of range"]);
}

#[test]
fn debug_shadow_layer_out_of_range_is_a_clear_error() {
    // Failing means a layer past the shadow array panics, reads out of bounds or writes a file.
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out =
        ashlight(dir.path(), &["render", "-o", "d.png", "--width", "32", "--height", "32", "--debug-shadow", "999"]);
    assert_clean_failure(dir.path(), &out, "d.png", &["--debug-shadow 999", "shadow layer(s)", "ashlight plan"]);
}

#[test]
fn failed_render_keeps_the_existing_output() {
    // Failing means a render that fails at scene load destroys the previous good image (S23).
    let dir = scene_dir(&format!("{BASE}\n[[objects]]\nprimitive = \"cube\"\ncolour = 3\n"));
    let target = dir.path().join("out.png");
    std::fs::write(&target, b"marker: the previous image").expect("the marker is written");
    let out = ashlight(dir.path(), &["render", "scene.toml", "-o", "out.png", "--width", "32", "--height", "32"]);
    assert_clean_failure(dir.path(), &out, "none", &["scene.toml:10:1"]);
    assert_eq!(std::fs::read(&target).expect("the marker is there"), b"marker: the previous image");
    assert_eq!(entries(dir.path()), ["out.png", "scene.toml"]);
}

// If this fails, a machine without a Vulkan driver gets a confusing failure instead of one clear
// message naming the package to install (and a render would leave a file or panic).
#[test]
fn no_vulkan_driver_says_what_to_install() {
    let dir = tempfile::tempdir().expect("tempdir");
    for args in [&["info"][..], &["render", "-o", "out.png", "--width", "32", "--height", "32"][..]] {
        let out = Command::new(env!("CARGO_BIN_EXE_ashlight"))
            .args(args)
            .current_dir(dir.path())
            // Point the loader at driver manifests that do not exist: no driver at all.
            .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
            .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
            .env_remove("ASHLIGHT_VALIDATION")
            .output()
            .expect("the ashlight binary runs");
        assert_clean_failure(dir.path(), &out, "out.png", &["no Vulkan driver", "mesa-vulkan-drivers"]);
    }
}

// ---- A model instead of a scene (issue 14) -----------------------------------------------------

/// A 2×1 quad pair in a red and a blue material, standing on y = 0, facing +Z.
const OBJ: &str = "mtllib colours.mtl\nv -1 0 0\nv 0 0 0\nv 0 1 0\nv -1 1 0\nv 1 0 0\nv 1 1 0\n\
                   usemtl red\nf 1 2 3 4\nusemtl blue\nf 2 5 6 3\n";
const MTL: &str = "newmtl red\nKd 0.9 0.05 0.05\nKs 0 0 0\nnewmtl blue\nKd 0.05 0.05 0.9\nKs 0 0 0\nillum 1\n";

/// A folder holding `m.obj` and `colours.mtl` (with `mtl` as its text).
fn model_dir(mtl: &str) -> TempDir {
    let dir = tempfile::tempdir().expect("a temporary folder");
    std::fs::write(dir.path().join("m.obj"), OBJ).expect("the model is written");
    std::fs::write(dir.path().join("colours.mtl"), mtl).expect("the library is written");
    dir
}

fn pixels(path: &Path) -> image::RgbaImage {
    image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgba8()
}

// If this fails, `render MODEL.obj` does not render the model with its own materials (red left,
// blue right, from the three-quarter view), is not validation-clean, or the scene `--save-scene`
// writes (into another folder, so the model's path must be relative to it) does not load back to
// the same image, pixel for pixel.
#[test]
fn render_a_model_and_its_saved_scene_renders_the_same() {
    let dir = model_dir(MTL);
    std::fs::create_dir(dir.path().join("saved")).expect("a folder");
    let size = ["--width", "64", "--height", "64"];
    let mut args = vec!["--validate", "render", "m.obj", "-o", "direct.png", "--save-scene", "saved/s.toml"];
    args.extend(size);
    let out = ashlight(dir.path(), &args);
    assert_success(&out, "render m.obj");
    assert!(text(&out.stdout).contains("wrote the scene made for m.obj to saved/s.toml"), "{}", text(&out.stdout));
    let saved = std::fs::read_to_string(dir.path().join("saved/s.toml")).expect("the saved scene");
    assert!(saved.contains("model = \"../m.obj\""), "the model is named relative to the scene:\n{saved}");
    assert!(text(&out.stderr).contains("`illum` (line 7)"), "unused MTL keys are reported: {}", text(&out.stderr));

    let mut args = vec!["--validate", "render", "saved/s.toml", "-o", "saved.png"];
    args.extend(size);
    assert_success(&ashlight(dir.path(), &args), "render saved/s.toml");
    let (direct, again) = (pixels(&dir.path().join("direct.png")), pixels(&dir.path().join("saved.png")));
    assert!(direct == again, "the saved scene renders differently");

    let red = direct.pixels().filter(|p| p[0] > 3 * p[1].max(p[2]).max(8)).count();
    let blue = direct.pixels().filter(|p| p[2] > 3 * p[0].max(p[1]).max(8)).count();
    assert!(red > 100 && blue > 100, "both materials are seen: {red} red and {blue} blue pixels");
    let left_red = direct.enumerate_pixels().filter(|(x, _, p)| *x < 32 && p[0] > 3 * p[2].max(8)).count();
    assert!(left_red * 2 > red, "red is on the left ({left_red} of {red})");
}

// If this fails, `--no-ground` leaves the ground in (or takes the model out), or the scene made
// for a model cannot be planned, profiled or rendered by the reference.
#[test]
fn no_ground_plan_profile_and_reference_take_a_model() {
    let dir = model_dir(MTL);
    let out = ashlight(dir.path(), &["plan", "m.obj", "--no-ground", "--save-scene", "bare.toml"]);
    assert_success(&out, "plan m.obj --no-ground");
    let bare = std::fs::read_to_string(dir.path().join("bare.toml")).expect("the saved scene");
    assert!(!bare.contains("primitive = \"plane\"") && bare.contains("model = \"m.obj\""), "{bare}");
    assert!(text(&out.stdout).contains("opaque draws:        [1, 0]"), "two parts, no ground:\n{}", text(&out.stdout));
    let out = ashlight(dir.path(), &["plan", "m.obj"]);
    assert_success(&out, "plan m.obj");
    assert!(text(&out.stdout).contains("opaque draws:        ["), "{}", text(&out.stdout));
    assert!(!text(&out.stdout).contains("opaque draws:        [1, 0]"), "the ground is drawn:\n{}", text(&out.stdout));

    let profile = ["profile", "m.obj", "--frames", "3", "--warmup", "1", "--width", "32", "--height", "32"];
    let out = ashlight(dir.path(), &profile);
    assert_success(&out, "profile m.obj");
    assert!(text(&out.stdout).contains("| pass | median ms | p95 ms |"), "{}", text(&out.stdout));
    let reference = ["reference", "m.obj", "-o", "r.exr", "--width", "16", "--height", "16", "--spp", "1"];
    assert_success(&ashlight(dir.path(), &reference), "reference m.obj");
    assert!(dir.path().join("r.exr").is_file());
}

// If this fails, the model options are accepted where they mean nothing, or a bad `--save-scene`
// folder is found only after the render (or not at all).
#[test]
fn model_options_need_a_model() {
    let dir = model_dir(MTL);
    std::fs::write(dir.path().join("scene.toml"), "[[objects]]\nprimitive = \"cube\"\n").expect("a scene");
    for args in [
        &["render", "scene.toml", "-o", "x.png", "--save-scene", "s.toml"][..],
        &["render", "-o", "x.png", "--no-ground"][..],
    ] {
        let out = ashlight(dir.path(), args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        assert!(text(&out.stderr).contains("apply to a model"), "{}", text(&out.stderr));
    }
    let out = ashlight(dir.path(), &["render", "m.obj", "-o", "x.png", "--save-scene", "no/such/s.toml"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("the folder `no/such` does not exist"), "{}", text(&out.stderr));
    assert!(!dir.path().join("x.png").exists(), "nothing is rendered");
}

// If this fails, a model whose library is missing does not render (it must, in the default
// material, with a warning naming the library's resolved path), or a malformed MTL line is not
// an error at the MTL file's line and column.
#[test]
fn a_missing_library_warns_and_a_malformed_one_fails_with_its_place() {
    let dir = model_dir(MTL);
    std::fs::remove_file(dir.path().join("colours.mtl")).expect("the library is removed");
    let out = ashlight(dir.path(), &["render", "m.obj", "-o", "x.png", "--width", "32", "--height", "32"]);
    assert_success(&out, "render with a missing library");
    // The working folder as the process sees it (symlinks resolved), where the library was.
    let library = dir.path().canonicalize().expect("the folder").join("colours.mtl");
    let stderr = text(&out.stderr);
    let expected = format!("m.obj:1:8: field `mtllib`: cannot read material library `{}`", library.display());
    assert!(stderr.contains(&expected), "{stderr}");
    assert!(stderr.contains("no material `red` (no material library of this model could be read)"), "{stderr}");

    let dir = model_dir("newmtl red\nKd 0.9 0.05\n");
    let out = ashlight(dir.path(), &["render", "m.obj", "-o", "x.png", "--width", "32", "--height", "32"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("colours.mtl:2:1: field `Kd`: expected 3 numbers r g b"), "{stderr}");
    assert!(!stderr.contains("panicked") && !dir.path().join("x.png").exists(), "{stderr}");
}
