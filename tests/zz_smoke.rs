mod common;
use ashlight::scene::{LightKind, Object, ShadingModel, ShadowFilter, primitives};
use common::*;
use glam::{Mat4, Vec3};

#[test]
fn smoke() {
    let filter = match std::env::var("F").as_deref() {
        Ok("hard") => ShadowFilter::Hard,
        Ok("pcf") => ShadowFilter::Pcf { size: 5 },
        Ok("pcss") => ShadowFilter::Pcss,
        _ => ShadowFilter::Poisson,
    };
    let touch = std::env::var_os("TOUCH").is_some();
    let mut l = light(LightKind::Point { position: Vec3::new(0.8, 3.5, 0.6) });
    l.cast_shadows = true;
    let mut scene = plane_scene(vec![l], ShadingModel::BlinnPhong);
    scene.meshes.push(primitives::build(primitives::Primitive::Cube));
    scene.materials.push(material("c", Vec3::new(0.8, 0.6, 0.2), 1.0));
    let y = if touch { 0.5 } else { 1.0 };
    scene.objects.push(Object {
        name: "cube".into(),
        mesh: 1,
        transform: Mat4::from_translation(Vec3::new(0.0, y, 0.0)),
        material: 1,
        casts_shadows: true,
    });
    scene.shadows.filter = filter;
    scene.shadows.resolution = 512;
    let gpu = gpu();
    let (w, h, s): (u32, u32, u32) = (
        std::env::var("W").ok().and_then(|v| v.parse().ok()).unwrap_or(192),
        std::env::var("H").ok().and_then(|v| v.parse().ok()).unwrap_or(144),
        std::env::var("S").ok().and_then(|v| v.parse().ok()).unwrap_or(1),
    );
    let img = gpu.render(&scene, w, h, s);
    let data: Vec<u8> = img
        .rgba
        .chunks(4)
        .flat_map(|p| [to_srgb8(p[0] as f64) as u8, to_srgb8(p[1] as f64) as u8, to_srgb8(p[2] as f64) as u8])
        .collect();
    image::RgbImage::from_raw(w, h, data).unwrap().save("/tmp/smoke.png").unwrap();
}
