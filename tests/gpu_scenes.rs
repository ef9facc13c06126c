//! Whole scenes on the GPU: the embedded default scene has the structure the seed report's
//! scene must have, every shipped scene renders validation-clean, and every model of the external
//! corpus (../shared/testdata/obj) renders clean. ≤ 256×256, validation on.

mod common;

use std::path::PathBuf;

use ashlight::reference::{Options, Reference, primary_ray};
use ashlight::scene::description::{default_scene, load_scene_file};
use ashlight::scene::mesh::{DEFAULT_CREASE_ANGLE_DEG, load_obj};
use ashlight::scene::{LightKind, Object, Scene, ShadingModel};
use common::*;
use glam::{DVec3, Mat4, Vec3};

const W: u32 = 256;
const H: u32 = 144;

/// The pixel that world point `p` projects to.
fn pixel_of(scene: &Scene, p: Vec3) -> Option<(u32, u32)> {
    let c = scene.camera.view_projection(W as f32 / H as f32) * p.extend(1.0);
    if c.w <= 0.0 {
        return None;
    }
    let ndc = c.truncate() / c.w;
    let x = ((ndc.x * 0.5 + 0.5) * W as f32) as i64;
    let y = ((ndc.y * 0.5 + 0.5) * H as f32) as i64;
    (x >= 0 && y >= 0 && x < W as i64 && y < H as i64).then_some((x as u32, y as u32))
}

/// Which object the centre of pixel (x, y) sees first.
fn object_at(r: &Reference, scene: &Scene, x: u32, y: u32) -> Option<u32> {
    let ray = primary_ray(&scene.camera, W, H, x, y, 0.5, 0.5);
    r.tracer.intersect(&ray, f64::INFINITY).map(|h| h.object)
}

fn luminance(c: DVec3) -> f64 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

fn index_of(scene: &Scene, name: &str) -> usize {
    scene.objects.iter().position(|o| o.name == name).unwrap_or_else(|| panic!("object {name}"))
}

// If this fails, the default scene lost the seed report's structure: the ground must be brighter
// under each light than far away (attenuation), the red pane must tint what is behind it red
// (blending), and each light's specular highlight on the ground must peak where the mirror
// reflection of the eye predicts (Phong: r·v = 1 at the mirror point).
#[test]
fn default_scene_has_the_expected_structure() {
    let scene = default_scene().expect("default scene");
    assert_eq!(scene.lights.len(), 2, "two point lights (S4)");
    let gpu = gpu();
    let image = gpu.render(&scene, W, H, 4);
    let reference = Reference::new(&scene, Options { width: W, height: H, spp: 1, ..Options::default() });
    let ground = index_of(&scene, "ground") as u32;

    // Brighter under the lights than far away.
    let far = Vec3::new(-5.5, 0.0, -5.5);
    let (fx, fy) = pixel_of(&scene, far).expect("far corner in view");
    assert_eq!(object_at(&reference, &scene, fx, fy), Some(ground));
    for l in &scene.lights {
        let p = l.position().expect("point light");
        let (x, y) = pixel_of(&scene, Vec3::new(p.x, 0.0, p.z)).expect("ground under the light in view");
        assert_eq!(object_at(&reference, &scene, x, y), Some(ground), "ground visible under {}", l.name);
        let under = luminance(rgb(&image, x, y));
        let away = luminance(rgb(&image, fx, fy));
        assert!(under > 2.0 * away, "{}: under {under:.3} vs far {away:.3}", l.name);
    }

    // The pane tints what is behind it: compare with the scene without the pane.
    let pane = index_of(&scene, "red pane");
    let mut without = scene.clone();
    without.objects.remove(pane);
    let plain = gpu.render(&without, W, H, 4);
    let (mut behind, mut redder) = (0, 0);
    for y in 0..H {
        for x in 0..W {
            if object_at(&reference, &scene, x, y) != Some(pane as u32) {
                continue;
            }
            behind += 1;
            let (a, b) = (rgb(&image, x, y), rgb(&plain, x, y));
            let ratio = |c: DVec3| c.x / (c.y + c.z + 1e-6);
            if ratio(a) > ratio(b) * 1.1 {
                redder += 1;
            }
        }
    }
    assert!(behind > 200, "the pane covers part of the view ({behind} pixels)");
    assert!(redder * 10 >= behind * 9, "only {redder} of {behind} pixels behind the pane are redder");

    // Specular highlights where the mirror geometry predicts.
    let mut no_spec = scene.clone();
    no_spec.lights.iter_mut().for_each(|l| l.k_specular = 0.0);
    let diffuse_only = gpu.render(&no_spec, W, H, 4);
    let eye = scene.camera.position;
    let mut checked = 0;
    for l in &scene.lights {
        let p = l.position().expect("point light");
        let mirror = Vec3::new(eye.x, -eye.y, eye.z);
        let t = eye.y / (p.y + eye.y);
        let predicted = mirror + (p - mirror) * t;
        let Some((px, py)) = pixel_of(&scene, predicted) else { continue };
        if object_at(&reference, &scene, px, py) != Some(ground) {
            continue;
        }
        let mut best = (0.0, px, py);
        for y in py.saturating_sub(20)..(py + 20).min(H) {
            for x in px.saturating_sub(20)..(px + 20).min(W) {
                if object_at(&reference, &scene, x, y) != Some(ground) {
                    continue;
                }
                let s = luminance(rgb(&image, x, y) - rgb(&diffuse_only, x, y));
                if s > best.0 {
                    best = (s, x, y);
                }
            }
        }
        let off = ((best.1 as f64 - px as f64).powi(2) + (best.2 as f64 - py as f64).powi(2)).sqrt();
        assert!(best.0 > 0.05, "{}: a visible highlight ({:.3})", l.name, best.0);
        assert!(off <= 4.0, "{}: highlight peak {off:.1} px from the predicted mirror point", l.name);
        checked += 1;
    }
    assert!(checked >= 1, "at least one highlight is on visible ground");
}

// If this fails, a shipped scene does not render validation-clean or produces NaN/Inf.
#[test]
fn every_shipped_scene_renders_clean() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let gpu = gpu();
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).expect("assets/scenes") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let scene = load_scene_file(&path).unwrap_or_else(|e| panic!("{e}"));
            let image = gpu.render(&scene, 128, 72, 4);
            // Colour only (the cleared alpha is 1 everywhere): a tenth of the pixels must differ
            // from the background, and lit surfaces must show more than one shade.
            let bg = scene.background;
            let lit = image.rgba.chunks_exact(4).filter(|p| (0..3).any(|k| (p[k] - bg[k]).abs() > 0.01)).count();
            let shades: std::collections::BTreeSet<[u32; 3]> =
                image.rgba.chunks_exact(4).map(|p| [0, 1, 2].map(|k| (p[k].clamp(0.0, 1.0) * 255.0) as u32)).collect();
            assert!(
                lit * 10 >= image.rgba.len() / 4,
                "{}: only {lit} pixels differ from the background",
                path.display()
            );
            assert!(shades.len() >= 16, "{}: only {} distinct colours", path.display(), shades.len());
            count += 1;
        }
    }
    assert!(count >= 4, "default, spot, directional and many-lights scenes ({count})");
}

// If this fails, a real-world model (computed normals, quads, texture coordinates, 70k
// triangles) does not render clean: NaN/Inf, validation messages, or nothing drawn.
#[test]
fn every_corpus_model_renders_clean() {
    let Some(dir) = ashlight::testing::corpus("obj") else { return };
    let gpu = gpu();
    let mut names: Vec<PathBuf> =
        std::fs::read_dir(&dir).expect("corpus").filter_map(|e| e.ok().map(|e| e.path())).collect();
    names.sort();
    let mut count = 0;
    for path in names.into_iter().filter(|p| p.extension().is_some_and(|e| e == "obj")) {
        let mesh = load_obj(&path, DEFAULT_CREASE_ANGLE_DEG).unwrap_or_else(|e| panic!("{e}"));
        let (lo, hi) = mesh
            .positions
            .iter()
            .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(a, b), p| (a.min(*p), b.max(*p)));
        let size = (hi - lo).max_element().max(1e-6);
        let fit = Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0))
            * Mat4::from_scale(Vec3::splat(2.0 / size))
            * Mat4::from_translation(-(lo + hi) * 0.5);
        let mut l = light(LightKind::Point { position: Vec3::new(2.0, 4.0, 3.0) });
        l.cast_shadows = true;
        let mut scene = plane_scene(vec![l], ShadingModel::BlinnPhong);
        scene.shadows.resolution = 512;
        let empty = gpu.render(&scene, 128, 128, 4);
        scene.meshes.push(mesh);
        scene.materials.push(material("model", Vec3::new(0.8, 0.7, 0.5), 1.0));
        scene.objects.push(Object { name: "model".into(), mesh: 1, transform: fit, material: 1, casts_shadows: true });
        let image = gpu.render(&scene, 128, 128, 4);
        let changed =
            image.rgba.chunks(4).zip(empty.rgba.chunks(4)).filter(|(a, b)| (a[0] - b[0]).abs() > 0.01).count();
        assert!(changed > 128 * 128 / 50, "{}: the model is visible ({changed} pixels)", path.display());
        count += 1;
    }
    assert!(count >= 7, "all seven corpus models ({count})");
}
