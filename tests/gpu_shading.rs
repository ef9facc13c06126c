//! The forward pass against S1-S3 evaluated independently on the CPU in double precision.
//! Each test renders a plane under one light and compares every interior pixel after 8-bit sRGB
//! encoding within 2/255 (the tolerance; half-float targets and f32 shading stay well
//! inside it). A failure means the GPU's shading equation, light type, attenuation, cone or
//! camera convention differs from the specification.

mod common;

use ashlight::scene::{LightKind, Scene, ShadingModel};
use common::*;
use glam::{DMat4, DVec3, DVec4, Vec3};

/// The expected image of `plane_scene`: ray through each pixel centre, hit with y = 0.
fn expected_plane(scene: &Scene, w: u32, h: u32) -> Vec<Option<DVec3>> {
    let cam = &scene.camera;
    let inv: DMat4 = cam.view_projection(w as f32 / h as f32).as_dmat4().inverse();
    let eye = cam.position.as_dvec3();
    let blinn = scene.shading == ShadingModel::BlinnPhong;
    let mut out = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let ndc =
                DVec4::new(2.0 * (x as f64 + 0.5) / w as f64 - 1.0, 2.0 * (y as f64 + 0.5) / h as f64 - 1.0, 1.0, 1.0);
            let near = inv * ndc;
            let dir = (near.truncate() / near.w - eye).normalize();
            let t = -eye.y / dir.y;
            let p = eye + dir * t;
            if !(t > 0.0 && p.x.abs() < 10.0 && p.z.abs() < 10.0) {
                out.push(None);
                continue;
            }
            let kd = DVec3::splat(0.4f32 as f64);
            let c = scene.lights.iter().map(|l| s1(l, p, eye, kd, DVec3::ONE, 32.0, blinn)).sum();
            out.push(Some(c));
        }
    }
    out
}

/// Compare every pixel whose 3×3 neighbourhood lies on the plane (interior pixels).
fn compare_plane(name: &str, scene: &Scene) {
    let (w, h) = (96, 72);
    let gpu = gpu();
    let image = gpu.render(scene, w, h, 1);
    let expected = expected_plane(scene, w, h);
    let mut worst = 0.0f64;
    let mut bad = 0;
    let mut checked = 0;
    let actual: Vec<DVec3> = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).map(|(x, y)| rgb(&image, x, y)).collect();
    let exp: Vec<DVec3> = expected.iter().map(|e| e.unwrap_or(DVec3::ZERO)).collect();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let interior = (-1i32..=1).all(|dy| {
                (-1i32..=1).all(|dx| expected[((y as i32 + dy) as u32 * w + (x as i32 + dx) as u32) as usize].is_some())
            });
            if !interior {
                continue;
            }
            checked += 1;
            let i = (y * w + x) as usize;
            let a = actual[i];
            let e = exp[i];
            let diff = [(a.x, e.x), (a.y, e.y), (a.z, e.z)]
                .iter()
                .map(|(a, e)| (to_srgb8(*a) - to_srgb8(*e)).abs())
                .fold(0.0, f64::max);
            worst = worst.max(diff);
            if diff > 2.0 {
                bad += 1;
            }
        }
    }
    assert!(checked > (w * h / 3) as usize, "too few interior pixels checked: {checked}");
    if bad > 0 || std::env::var_os("ASHLIGHT_TEST_IMAGES").is_some() {
        write_failure_images(name, w, h, &actual, &exp);
    }
    assert_eq!(bad, 0, "{bad} of {checked} interior pixels differ by more than 2/255 (worst {worst}/255)");
}

#[test]
fn point_light_matches_s1() {
    let scene =
        plane_scene(vec![light(LightKind::Point { position: Vec3::new(0.5, 2.0, 0.5) })], ShadingModel::BlinnPhong);
    compare_plane("point_light", &scene);
}

// If this fails, a light's explicit `range` does not window its direct term as documented
// ((1 − (d/r)⁴)², zero from r on) on the GPU: the disc inside 2.5 m is lit less towards its rim
// and the plane beyond it has the ambient term only. A spot light's range too.
#[test]
fn explicit_range_windows_the_direct_term() {
    let mut point = light(LightKind::Point { position: Vec3::new(0.5, 1.5, 0.5) });
    point.range = Some(2.5);
    compare_plane("range_point", &plane_scene(vec![point], ShadingModel::BlinnPhong));
    let mut spot = light(LightKind::Spot {
        position: Vec3::new(-1.0, 2.0, 0.0),
        direction: Vec3::new(0.3, -1.0, 0.0).normalize(),
        inner_deg: 25.0,
        outer_deg: 40.0,
    });
    spot.range = Some(3.0);
    compare_plane("range_spot", &plane_scene(vec![spot], ShadingModel::Phong));
}

#[test]
fn point_light_phong_matches_s1() {
    let scene = plane_scene(vec![light(LightKind::Point { position: Vec3::new(-0.5, 1.5, 1.0) })], ShadingModel::Phong);
    compare_plane("point_light_phong", &scene);
}

#[test]
fn directional_light_matches_s1() {
    let dir = Vec3::new(0.3, -1.0, -0.4).normalize();
    let scene = plane_scene(vec![light(LightKind::Directional { direction: dir })], ShadingModel::BlinnPhong);
    compare_plane("directional_light", &scene);
}

#[test]
fn spot_light_matches_s1() {
    let spot = LightKind::Spot {
        position: Vec3::new(0.0, 3.0, 0.0),
        direction: Vec3::new(0.2, -1.0, 0.1).normalize(),
        inner_deg: 20.0,
        outer_deg: 35.0,
    };
    let scene = plane_scene(vec![light(spot)], ShadingModel::BlinnPhong);
    compare_plane("spot_light", &scene);
}

#[test]
fn many_lights_of_every_type_sum() {
    let mut lights = Vec::new();
    for i in 0..20 {
        let a = i as f32 * 0.7;
        lights
            .push(light(LightKind::Point { position: Vec3::new(3.0 * a.cos(), 1.0 + 0.1 * i as f32, 3.0 * a.sin()) }));
    }
    lights.push(light(LightKind::Directional { direction: Vec3::new(0.0, -1.0, 0.2).normalize() }));
    for l in &mut lights {
        l.k_diffuse *= 0.05;
        l.k_specular *= 0.05;
        l.k_ambient *= 0.05;
    }
    let scene = plane_scene(lights, ShadingModel::Phong);
    compare_plane("many_lights", &scene);
}
