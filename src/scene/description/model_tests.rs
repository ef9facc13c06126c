//! Scene-loading tests of models with their own materials (MTL): sub-meshes become objects, the
//! object's `material` and `materials` keys, and each bad input of issue 14 (a missing library or
//! texture, a texture that is not an image, upward and absolute paths, a library naming the
//! model, a `usemtl` no library defines, a malformed MTL line, 10,000 materials).

use std::path::Path;

use glam::{Mat4, Vec3};

use super::tests::MemFiles;
use super::*;
use crate::scene::ColourSource;

const SCENE: &str = "/data/scenes/test.toml";

/// Two triangles in `red`, one in `wood`, one before any `usemtl`.
const OBJ: &str = "mtllib my lib.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n\
                   f 1 2 3\nusemtl red\nf 1/1 3/3 4/2\nf 2 3 4\nusemtl wood\nf 1/1 2/2 3/3\n";

const MTL: &str = "newmtl red\nKd 0.8 0.1 0.1\nKs 0.2 0.2 0.2\nNs 50\n\nnewmtl wood\nKd 0.5 0.4 0.3\n\
                   map_Kd ../textures/wood grain.png\nd 0.5\n";

fn png() -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let image = image::RgbImage::from_pixel(2, 2, image::Rgb([200, 100, 50]));
    image.write_to(&mut out, image::ImageFormat::Png).expect("a PNG");
    out.into_inner()
}

/// The model at /data/scenes/m.obj with its library and texture.
fn files() -> MemFiles {
    MemFiles::default()
        .with("/data/scenes/m.obj", OBJ.as_bytes())
        .with("/data/scenes/my lib.mtl", MTL.as_bytes())
        .with("/data/textures/wood grain.png", &png())
}

fn load(text: &str, files: &MemFiles) -> (Scene, Vec<String>) {
    let (scene, warnings) =
        load_scene_str_reporting(text, Path::new(SCENE), files).unwrap_or_else(|e| panic!("{e}\n{text}"));
    (scene, warnings.lines())
}

fn load_err(text: &str, files: &MemFiles) -> InputError {
    match load_scene_str_reporting(text, Path::new(SCENE), files) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e,
    }
}

/// The material of each object, by the objects' names.
fn materials_by_object(scene: &Scene) -> Vec<(String, String)> {
    scene.objects.iter().map(|o| (o.name.clone(), scene.materials[o.material].name.clone())).collect()
}

const MODEL: &str = "[[objects]]\nname = \"m\"\nmodel = \"m.obj\"\n";

// If this fails, a model's MTL materials are not used (the issue's "every wall in the default
// gold"), a sub-mesh is not its own object with the model's transform, or the MTL values do not
// reach S1/S9 (Kd, Ks, Ns, d, map_Kd through a library name with a space and an upward path).
#[test]
fn a_model_uses_its_mtl_materials_one_object_per_part() {
    let text = format!("{MODEL}position = [1, 2, 3]\n");
    let (scene, warnings) = load(&text, &files());
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(
        materials_by_object(&scene),
        [("m [part 0]", "default"), ("m [red]", "red"), ("m [wood]", "wood")].map(|(a, b)| (a.into(), b.into()))
    );
    assert_eq!(scene.meshes.len(), 3);
    assert!(scene.objects.iter().all(|o| o.transform == Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0))));
    let red = &scene.materials[scene.objects[1].material];
    assert_eq!(red.diffuse, ColourSource::Constant(Vec3::new(0.8, 0.1, 0.1)));
    assert_eq!(red.specular, ColourSource::Constant(Vec3::splat(0.2)));
    assert_eq!((red.shininess, red.alpha), (50.0, 1.0));
    let wood = &scene.materials[scene.objects[2].material];
    assert_eq!(wood.diffuse, ColourSource::Texture(0));
    assert_eq!(wood.specular, ColourSource::Constant(Vec3::ZERO), "no Ks: no highlight");
    assert_eq!(wood.alpha, 0.5);
    assert_eq!(scene.textures.len(), 1);
}

// If this fails, `material` does not override every part, or the libraries are read (and
// warned about) although no part uses them.
#[test]
fn material_overrides_every_part() {
    let text = format!("[[materials]]\nname = \"chalk\"\n{MODEL}material = \"chalk\"\n");
    let files = MemFiles::default().with("/data/scenes/m.obj", OBJ.as_bytes());
    let (scene, warnings) = load(&text, &files);
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(scene.objects.len(), 3);
    assert!(scene.objects.iter().all(|o| scene.materials[o.material].name == "chalk"));
}

// If this fails, the `materials` table does not map an MTL name to a scene material or to
// another material of the model's libraries, an unknown target is accepted, an entry the model
// does not use passes silently, or the table is accepted where it means nothing.
#[test]
fn the_materials_table_maps_mtl_names() {
    let text = format!("[[materials]]\nname = \"chalk\"\n{MODEL}materials = {{ red = \"chalk\", wood = \"red\" }}\n");
    let (scene, _) = load(&text, &files());
    let by: Vec<String> = materials_by_object(&scene).into_iter().map(|(_, m)| m).collect();
    assert_eq!(by, ["default", "chalk", "red"]);

    let text = format!("{MODEL}materials = {{ red = \"nothing\" }}\n");
    let e = load_err(&text, &files());
    assert_eq!((e.line, e.column, e.field.as_deref()), (Some(4), Some(21), Some("objects[0].materials.red")), "{e}");
    assert!(e.message.contains("no scene material and no material of `/data/scenes/m.obj`'s libraries"), "{e}");

    let text = format!("[[materials]]\nname = \"chalk\"\n{MODEL}materials = {{ blue = \"chalk\" }}\n");
    let (_, warnings) = load(&text, &files());
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("field `objects[0].materials.blue`: `/data/scenes/m.obj` uses no material `blue`"));

    let e = parse_scene_str("[[objects]]\nprimitive = \"cube\"\nmaterials = { a = \"b\" }\n", Path::new(SCENE))
        .expect_err("a primitive has no MTL materials");
    assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("objects[0].materials")), "{e}");
    let text = format!("[[materials]]\nname = \"c\"\n{MODEL}material = \"c\"\nmaterials = {{ red = \"c\" }}\n");
    let e = parse_scene_str(&text, Path::new(SCENE)).expect_err("material and materials");
    assert!(e.message.contains("give one or the other"), "{e}");
}

// If this fails, a missing library fails the load (other loaders warn and go on), the warning
// does not name the resolved path, or the parts do not fall back to the default material.
#[test]
fn a_missing_library_is_a_warning_and_the_default_material() {
    let files = MemFiles::default().with("/data/scenes/m.obj", OBJ.as_bytes());
    let (scene, warnings) = load(MODEL, &files);
    assert!(scene.objects.iter().all(|o| scene.materials[o.material].name == "default"));
    assert!(
        warnings[0].starts_with(
            "/data/scenes/m.obj:1:8: field `mtllib`: cannot read material library `/data/scenes/my lib.mtl`: no such \
             file (nor `my`, `lib.mtl` apart); its materials are replaced by the default material"
        ),
        "{warnings:?}"
    );
    assert!(warnings[1].contains("no material library of this model could be read"), "{warnings:?}");
}

// If this fails, a texture that is missing or is not an image fails the load, the warning does
// not name its resolved path (upward or absolute) and the MTL place, or the material loses its
// colour instead of keeping `Kd`.
#[test]
fn a_missing_or_broken_texture_is_a_warning_and_the_colour() {
    let unreadable = "cannot read texture `/abs/t.png`";
    for (bytes, fragment) in
        [(None, unreadable), (Some(b"not an image".to_vec()), "texture `/abs/t.png` is not usable")]
    {
        let mut files = MemFiles::default()
            .with("/data/scenes/m.obj", OBJ.as_bytes())
            .with("/data/scenes/my lib.mtl", MTL.replace("../textures/wood grain.png", "/abs/t.png").as_bytes());
        if let Some(bytes) = &bytes {
            files = files.with("/abs/t.png", bytes);
        }
        let (scene, warnings) = load(MODEL, &files);
        let wood = &scene.materials[scene.objects[2].material];
        assert_eq!(wood.diffuse, ColourSource::Constant(Vec3::new(0.5, 0.4, 0.3)));
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        let expected = format!("/data/scenes/my lib.mtl:8:8: field `map_Kd`: {fragment}");
        assert!(warnings[0].starts_with(&expected), "{warnings:?}");
    }
    // An upward path is allowed, and a missing one is named resolved.
    let files = MemFiles::default()
        .with("/data/scenes/m.obj", OBJ.as_bytes())
        .with("/data/scenes/my lib.mtl", MTL.replace("../textures/", "../../up/").as_bytes());
    let (_, warnings) = load(MODEL, &files);
    assert!(warnings[0].contains("cannot read texture `/up/wood grain.png`"), "{warnings:?}");
}

// If this fails, a `usemtl` no library defines fails the load or is silent; the warning must be
// at the OBJ's line and column and list what the libraries do define.
#[test]
fn an_undefined_usemtl_is_a_warning_and_the_default_material() {
    let files = files().with("/data/scenes/m.obj", OBJ.replace("usemtl wood", "usemtl Texture1").as_bytes());
    let (scene, warnings) = load(MODEL, &files);
    assert_eq!(scene.materials[scene.objects[2].material].name, "default");
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].starts_with(
            "/data/scenes/m.obj:13:8: field `usemtl`: no material `Texture1` (`/data/scenes/my lib.mtl` defines \
             `red`, `wood`); the default material is used"
        ),
        "{warnings:?}"
    );
}

// If this fails, a model whose library defines a single material, but whose `usemtl` names
// another (the Vulkan tutorial's viking room: `usemtl Texture1`, only `room` defined), is drawn
// in the default material instead of the one it was made with; the warning must say so.
#[test]
fn an_undefined_usemtl_takes_a_library_s_only_material() {
    let one = "newmtl red\nKd 0.8 0.1 0.1\n";
    let files = files()
        .with("/data/scenes/m.obj", OBJ.replace("usemtl wood", "usemtl Texture1").as_bytes())
        .with("/data/scenes/my lib.mtl", one.as_bytes());
    let (scene, warnings) = load(MODEL, &files);
    assert_eq!(scene.materials[scene.objects[2].material].name, "red", "{warnings:?}");
    assert!(warnings.iter().any(|w| w.contains("its only material `red` is used")), "{warnings:?}");
}

// If this fails, a malformed MTL line does not fail the load with the MTL file's own line and
// column (it would be silently dropped, or blamed on the scene).
#[test]
fn a_malformed_mtl_line_is_an_error_in_the_mtl_file() {
    let files = files().with("/data/scenes/my lib.mtl", b"newmtl red\nKd 0.8 0.1\n");
    let e = load_err(MODEL, &files);
    assert_eq!(e.file, Path::new("/data/scenes/my lib.mtl"), "{e}");
    assert_eq!((e.line, e.column, e.field.as_deref()), (Some(2), Some(1), Some("Kd")), "{e}");
}

// If this fails, a library naming the model itself (or itself, through an `mtllib` inside the
// MTL, which MTL does not have) is followed, loops, or fails the load.
#[test]
fn libraries_naming_themselves_are_not_followed() {
    let naming_itself = files().with("/data/scenes/m.obj", OBJ.replace("mtllib my lib.mtl", "mtllib m.obj").as_bytes());
    let (scene, warnings) = load(MODEL, &naming_itself);
    assert_eq!(scene.objects.len(), 3);
    assert!(warnings[0].contains("`/data/scenes/m.obj` names the model itself"), "{warnings:?}");
    let with_mtllib = files().with("/data/scenes/my lib.mtl", format!("mtllib my lib.mtl\n{MTL}").as_bytes());
    let (scene, warnings) = load(MODEL, &with_mtllib);
    assert_eq!(materials_by_object(&scene)[1].1, "red");
    assert!(warnings[0].contains("unknown MTL keys, ignored: `mtllib` (line 1)"), "{warnings:?}");
}

// If this fails, a library of 10,000 materials does not load, or every material in it becomes a
// scene material (only the ones a part uses should), or several libraries on one `mtllib` line
// are not all read.
#[test]
fn ten_thousand_materials_and_several_libraries() {
    let big: String = (0..10_000).map(|i| format!("newmtl m{i}\nKd {} 0 0\n", i as f32 / 10_000.0)).collect();
    let obj = OBJ.replace("mtllib my lib.mtl", "mtllib big.mtl lib2.mtl").replace("usemtl wood", "usemtl m9999");
    let files = MemFiles::default()
        .with("/data/scenes/m.obj", obj.as_bytes())
        .with("/data/scenes/big.mtl", big.as_bytes())
        .with("/data/scenes/lib2.mtl", MTL.as_bytes());
    let (scene, warnings) = load(MODEL, &files);
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(
        materials_by_object(&scene)[1..],
        [("m [red]".into(), "red".into()), ("m [m9999]".into(), "m9999".into())]
    );
    assert_eq!(scene.materials.len(), 3, "default, red and m9999");
}

// If this fails, a model used by two objects is read twice, or its materials are converted once
// per object instead of shared.
#[test]
fn a_model_used_twice_shares_meshes_and_materials() {
    let (scene, _) = load(&format!("{MODEL}{MODEL}"), &files());
    assert_eq!(scene.objects.len(), 6);
    assert_eq!(scene.meshes.len(), 3);
    assert_eq!(scene.materials.len(), 3);
    assert_eq!(scene.objects[1].material, scene.objects[4].material);
}

/// A 2×2 RGBA PNG whose texels have alpha `alpha`.
fn png_with_alpha(alpha: [u8; 4]) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let mut image = image::RgbaImage::new(2, 2);
    for (i, p) in image.pixels_mut().enumerate() {
        *p = image::Rgba([40, 160, 30, alpha[i]]);
    }
    image.write_to(&mut out, image::ImageFormat::Png).expect("a PNG");
    out.into_inner()
}

const LEAF_OBJ: &str = "mtllib leaf.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n\
                        usemtl masked\nf 1/1 2/2 3/3\nusemtl alpha\nf 1/1 3/3 2/2\nusemtl opaque\nf 3/3 2/2 1/1\n";

const LEAF_MTL: &str = "newmtl masked\nKd 0.2 0.6 0.1\nmap_d -clamp on mask.png\n\
                        newmtl alpha\nmap_Kd leaf.png\n\
                        newmtl opaque\nmap_Kd solid.png\n";

// If this fails, an OBJ's cut-outs are lost (foliage renders as solid quads): `map_d` (with a
// texture option, reported as ignored) is the mask, a diffuse texture with an alpha channel that
// is not opaque everywhere is one too, and a fully opaque diffuse texture is not (so it costs
// no cut-out pipeline).
#[test]
fn map_d_and_a_diffuse_alpha_channel_are_cut_outs() {
    let files = MemFiles::default()
        .with("/data/scenes/m.obj", LEAF_OBJ.as_bytes())
        .with("/data/scenes/leaf.mtl", LEAF_MTL.as_bytes())
        .with("/data/scenes/mask.png", &png())
        .with("/data/scenes/leaf.png", &png_with_alpha([255, 0, 255, 0]))
        .with("/data/scenes/solid.png", &png_with_alpha([255; 4]));
    let (scene, warnings) = load(MODEL, &files);
    assert!(warnings.iter().all(|w| !w.contains("map_d` (line")), "map_d is used, not listed as ignored: {warnings:?}");
    let cutout = |name: &str| {
        let o = scene.objects.iter().find(|o| o.name == format!("m [{name}]")).expect("the part");
        scene.materials[o.material].cutout.map(|t| scene.textures[t].name.clone())
    };
    assert_eq!(cutout("masked").as_deref(), Some("mask"));
    assert_eq!(cutout("alpha").as_deref(), Some("leaf"));
    assert_eq!(cutout("opaque"), None);
    let mask = scene.textures.iter().find(|t| t.name == "mask").expect("mask");
    assert_eq!(mask.mask_channel(), 0, "a mask without alpha is read from its first channel");
    let leaf = scene.textures.iter().find(|t| t.name == "leaf").expect("leaf");
    assert_eq!((leaf.mask_channel(), leaf.mask_texels()), (3, vec![255, 0, 255, 0]));
}

// If this fails, a missing `map_d` file fails the load (other loaders warn and go on) or its
// warning does not name the file and line.
#[test]
fn a_missing_map_d_is_a_warning_and_no_cut_out() {
    let files = MemFiles::default()
        .with("/data/scenes/m.obj", LEAF_OBJ.as_bytes())
        .with("/data/scenes/leaf.mtl", LEAF_MTL.as_bytes())
        .with("/data/scenes/leaf.png", &png_with_alpha([255; 4]))
        .with("/data/scenes/solid.png", &png_with_alpha([255; 4]));
    let (scene, warnings) = load(MODEL, &files);
    assert!(
        warnings.iter().any(|w| w.contains("leaf.mtl:3:17") && w.contains("mask.png") && w.contains("no cut-out")),
        "{warnings:?}"
    );
    assert!(scene.materials.iter().all(|m| m.cutout.is_none()));
}
