//! GPU tests of the forward pass's features beyond the shading equation: MSAA resolve,
//! blending of transparent objects, the Phong/Blinn-Phong switch. Hand-built scenes, ≤ 256×256,
//! validation and synchronisation validation on.

mod common;

use ashlight::scene::{LightKind, Object, ShadingModel};
use common::*;
use glam::{DVec3, Mat4, Vec3};

/// Pixels along a horizontal line through a tilted plane's silhouette edge against black.
fn edge_values(samples: u32) -> Vec<f64> {
    let mut scene =
        plane_scene(vec![light(LightKind::Directional { direction: Vec3::new(0.0, -1.0, 0.0) })], ShadingModel::Phong);
    // A 2×2 plane rotated 17° about Y so its edges cross pixels at many sub-pixel offsets.
    scene.objects[0].transform = Mat4::from_rotation_y(17f32.to_radians()) * Mat4::from_scale(Vec3::new(2.0, 1.0, 2.0));
    let gpu = gpu();
    let image = gpu.render(&scene, 64, 64, samples);
    (0..64 * 64).map(|i| rgb(&image, i % 64, i / 64).x).collect()
}

// If this fails, MSAA is not resolving: with 4 samples the silhouette must contain pixels of
// partial coverage (between background and surface), with 1 sample it must contain none.
#[test]
fn msaa_smooths_an_edge_that_1x_leaves_hard() {
    let hard = edge_values(1);
    let soft = edge_values(4);
    let lit = hard.iter().cloned().fold(0.0, f64::max);
    assert!(lit > 0.1, "the plane is lit");
    // Partial values: clearly above the background, clearly below the darkest lit pixel nearby.
    let lit_min = hard.iter().cloned().filter(|&v| v > 0.0).fold(f64::MAX, f64::min);
    let partial = |v: &[f64]| v.iter().filter(|&&x| x > 1e-4 && x < lit_min * 0.9).count();
    assert_eq!(partial(&hard), 0, "1× has only background or surface pixels");
    assert!(partial(&soft) >= 20, "4× has partially covered edge pixels: {}", partial(&soft));
}

// If this fails, transparent objects are not blended per S9's "drawn with blending": the pixel
// behind a red alpha = 0.2 pane must be 0.2·(pane colour) + 0.8·(what is behind).
#[test]
fn transparent_pane_tints_what_is_behind() {
    // The pane is centred where the ray through the image centre crosses y = 1.
    // A directional light straight down; the pane is horizontal above the ground, so it is lit the
    // same way and both colours are computable in closed form.
    let dir = Vec3::new(0.0, -1.0, 0.0);
    let mut scene = plane_scene(vec![light(LightKind::Directional { direction: dir })], ShadingModel::Phong);
    scene.materials[0] = material("white", Vec3::ONE, 1.0);
    scene.materials[0].specular = ashlight::scene::ColourSource::Constant(Vec3::ZERO);
    let mut red = material("red", Vec3::new(1.0, 0.0, 0.0), 0.2);
    red.specular = ashlight::scene::ColourSource::Constant(Vec3::ZERO);
    scene.materials.push(red);
    scene.objects.push(Object {
        name: "pane".into(),
        mesh: 0,
        transform: Mat4::from_translation(Vec3::new(0.0, 1.0, 1.25)) * Mat4::from_scale(Vec3::new(1.5, 1.0, 1.5)),
        material: 1,
        casts_shadows: true,
    });
    let gpu = gpu();
    let image = gpu.render(&scene, 64, 64, 1);
    let l = &scene.lights[0];
    let shade =
        |kd: DVec3| l.ambient.as_dvec3() * l.k_ambient as f64 * kd + l.diffuse.as_dvec3() * l.k_diffuse as f64 * kd;
    let ground = shade(DVec3::ONE);
    let pane = shade(DVec3::new(1.0, 0.0, 0.0));
    let expected = pane * 0.2 + ground * 0.8;
    let centre = rgb(&image, 32, 32);
    let corner = rgb(&image, 2, 62);
    let close = |a: DVec3, b: DVec3| (a - b).abs().max_element() < 0.01 * b.max_element().max(1.0);
    assert!(close(centre, expected), "behind the pane: {centre} expected {expected}");
    assert!(close(corner, ground), "beside the pane: {corner} expected {ground}");
    assert!(centre.x > centre.y * 1.2, "tinted red");
}

// If this fails, the per-scene shading model switch does nothing: Phong and Blinn-Phong must give
// different highlights (different lobes) on the same plane, and identical diffuse far from it.
#[test]
fn phong_and_blinn_phong_differ_at_the_highlight() {
    let lights = vec![light(LightKind::Point { position: Vec3::new(0.0, 1.0, 0.0) })];
    let gpu = gpu();
    let a = gpu.render(&plane_scene(lights.clone(), ShadingModel::Phong), 64, 48, 1);
    let b = gpu.render(&plane_scene(lights, ShadingModel::BlinnPhong), 64, 48, 1);
    let max_diff = a.rgba.iter().zip(&b.rgba).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    assert!(max_diff > 0.05, "the two models give the same image (max diff {max_diff})");
}
