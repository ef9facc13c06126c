//! Numerical stability (S20) on the GPU: depth precision at large view distances and results
//! that do not change when a whole scene is uniformly scaled. Validation on, ≤ 256×256.

mod common;

use ashlight::bench::compare;
use ashlight::scene::description::default_scene;
use ashlight::scene::{LightKind, Object, ShadingModel};
use ashlight::stress::scaled;
use common::*;
use glam::{Mat4, Vec3};

// If this fails, depth precision breaks down with distance (z-fighting): two parallel planes
// 10⁻⁴ of their distance apart must stay correctly ordered out to 10⁶ × the near distance
// (reversed Z with a float depth buffer and an infinite far plane).
#[test]
fn parallel_planes_stay_ordered_far_away() {
    let gpu = gpu();
    let near = 0.1f32;
    for k in 1..=6 {
        let d = near * 10f32.powi(k);
        let mut scene =
            plane_scene(vec![light(LightKind::Directional { direction: Vec3::NEG_Z })], ShadingModel::Phong);
        scene.camera.position = Vec3::ZERO;
        scene.camera.target = Vec3::NEG_Z;
        scene.camera.near = near;
        scene.camera.fov_y_deg = 30.0;
        scene.materials =
            vec![material("front", Vec3::new(1.0, 0.0, 0.0), 1.0), material("back", Vec3::new(0.0, 0.0, 1.0), 1.0)];
        let size = d * 2.0;
        // The quad faces +Y; rotate it to face the camera (+Z), then place it.
        let face = |z: f32| {
            Mat4::from_translation(Vec3::new(0.0, 0.0, -z))
                * Mat4::from_rotation_x(90f32.to_radians())
                * Mat4::from_scale(Vec3::splat(size))
        };
        // The farther plane is drawn first and the nearer second, then the reverse order too.
        for order in [[1usize, 0], [0, 1]] {
            scene.objects = order
                .iter()
                .map(|&m| Object {
                    name: format!("plane {m}"),
                    mesh: 0,
                    transform: face(if m == 0 { d } else { d * (1.0 + 1e-4) }),
                    material: m,
                    casts_shadows: false,
                })
                .collect();
            let image = gpu.render(&scene, 64, 64, 4);
            let wrong = image.rgba.chunks(4).filter(|p| p[2] >= p[0]).count();
            assert_eq!(
                wrong,
                0,
                "at {d} ({}× near), order {order:?}: {wrong} pixels show the far plane",
                10f32.powi(k)
            );
        }
    }
}

// If this fails, the renderer depends on the scene's absolute scale (S20): the default scene
// scaled by 10⁻³ and by 10³ must render within FLIP mean 0.01 of the unscaled image.
#[test]
fn uniform_scale_changes_nothing() {
    let scene = default_scene().expect("default scene");
    let gpu = gpu();
    let (w, h) = (192, 108);
    let base = gpu.render(&scene, w, h, 4);
    for s in [1e-3f32, 1e3] {
        let image = gpu.render(&scaled(&scene, s), w, h, 4);
        let m = compare(&image.rgba, &base.rgba, w, h, None).expect("compare");
        eprintln!(
            "scale {s}: FLIP mean {:.5}, RMSE {:.5}, share > 2/255 {:.4}",
            m.flip_mean, m.rmse, m.share_over_2_255
        );
        assert!(m.flip_mean < 0.01, "scale {s}: FLIP mean {} ≥ 0.01", m.flip_mean);
    }
}
