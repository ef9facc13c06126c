//! Shared helpers for the GPU tests: a validated device on whatever driver is present (lavapipe in
//! CI), hand-built scenes, and image comparison that writes actual/expected/diff images on failure.

#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::Arc;

use ashlight::render::headless::{RenderedImage, render_image};
use ashlight::scene::{
    Camera, ColourSource, Light, LightKind, Material, Mesh, Object, Scene, ShadingModel, ShadowSettings,
};
use ashlight::vk::{Device, DeviceRequest, Instance, InstanceRequest};
use glam::{DVec3, Mat4, Vec2, Vec3};

/// A test's own device (so validation counts are the test's). GPU tests run two at a time, as
/// `--test-threads 2` lets them: on lavapipe most of such a test's time is pipeline compilation,
/// which runs on one core, so one at a time left the other idle (gpu_shadows took 503 s so, 223 s
/// two at a time, on CI's 2 cores).
pub struct Gpu {
    pub device: Arc<Device>,
}

/// A device with the validation layer and synchronisation validation on.
pub fn gpu() -> Gpu {
    let _ = env_logger::builder().is_test(true).try_init();
    let instance = Instance::new(&InstanceRequest { validation: true, extensions: Vec::new() }).expect(
        "a Vulkan instance with VK_LAYER_KHRONOS_validation (install mesa-vulkan-drivers and vulkan-validationlayers)",
    );
    let device = Device::new(instance, &DeviceRequest::default()).expect("a Vulkan device");
    Gpu { device }
}

impl Gpu {
    /// Fails the test on any validation error or warning seen so far.
    pub fn assert_clean(&self) {
        let counts = self.device.instance.validation_counts();
        assert_eq!(
            (counts.errors(), counts.warnings()),
            (0, 0),
            "validation messages; first: {}",
            counts.first_message().unwrap_or_default()
        );
    }

    pub fn render(&self, scene: &Scene, width: u32, height: u32, samples: u32) -> RenderedImage {
        let image = render_image(&self.device, scene, width, height, samples).expect("render");
        self.assert_clean();
        assert_eq!(image.non_finite_count(), 0, "NaN/Inf in the output");
        image
    }
}

/// A unit quad in XZ facing +Y (two CCW triangles seen from above).
pub fn quad() -> Mesh {
    Mesh {
        name: "quad".into(),
        positions: vec![
            Vec3::new(-0.5, 0.0, -0.5),
            Vec3::new(-0.5, 0.0, 0.5),
            Vec3::new(0.5, 0.0, 0.5),
            Vec3::new(0.5, 0.0, -0.5),
        ],
        normals: vec![Vec3::Y; 4],
        uvs: vec![Vec2::new(0.0, 0.0), Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.0)],
        indices: vec![0, 1, 2, 0, 2, 3],
        has_uvs: true,
    }
}

pub fn material(name: &str, colour: Vec3, alpha: f32) -> Material {
    Material {
        name: name.into(),
        diffuse: ColourSource::Constant(colour),
        specular: ColourSource::Constant(Vec3::ONE),
        shininess: 32.0,
        alpha,
        cutout: None,
        model: None,
    }
}

/// S4's light, but with three different colours, so a term that took another's colour (specular
/// lit with the diffuse colour, say) changes the image.
pub fn light(kind: LightKind) -> Light {
    Light {
        ambient: Vec3::new(0.7, 0.85, 1.0),
        diffuse: Vec3::new(1.0, 0.9, 0.8),
        specular: Vec3::new(0.8, 1.0, 0.6),
        ..Light::with_defaults(kind)
    }
}

/// A 20×20 grey plane at y = 0 seen from above at an angle, lit by `lights`.
pub fn plane_scene(lights: Vec<Light>, model: ShadingModel) -> Scene {
    Scene {
        origin: glam::DVec3::ZERO,
        source: "test plane".into(),
        camera: Camera {
            position: Vec3::new(0.0, 4.0, 5.0),
            target: Vec3::new(0.0, 0.0, 0.0),
            up: Vec3::Y,
            fov_y_deg: 50.0,
            near: 0.1,
        },
        lights,
        materials: vec![material("grey", Vec3::splat(0.4), 1.0)],
        meshes: vec![quad()],
        textures: Vec::new(),
        objects: vec![Object {
            name: "ground".into(),
            mesh: 0,
            transform: Mat4::from_scale(Vec3::new(20.0, 1.0, 20.0)),
            material: 0,
            casts_shadows: true,
        }],
        shading: model,
        shadows: ShadowSettings::default(),
        background: Vec3::ZERO,
        markers: false,
    }
}

/// Where test images go: target/test-output/<name>.
pub fn output_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/test-output");
    let _ = std::fs::create_dir_all(&dir);
    dir
}

/// sRGB 8-bit encoding of a linear value, as the PNG writer does.
pub fn to_srgb8(linear: f64) -> f64 {
    let c = linear.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0).round()
}

/// Write `actual`, `expected` and a difference image (×8) as PNG for a failing test.
pub fn write_failure_images(name: &str, width: u32, height: u32, actual: &[DVec3], expected: &[DVec3]) {
    let dir = output_dir();
    let save = |suffix: &str, data: Vec<u8>| {
        let path = dir.join(format!("{name}-{suffix}.png"));
        if let Some(img) = image::RgbImage::from_raw(width, height, data) {
            let _ = img.save(&path);
            eprintln!("wrote {}", path.display());
        }
    };
    let enc =
        |v: &[DVec3]| v.iter().flat_map(|c| [to_srgb8(c.x) as u8, to_srgb8(c.y) as u8, to_srgb8(c.z) as u8]).collect();
    save("actual", enc(actual));
    save("expected", enc(expected));
    let diff: Vec<DVec3> = actual.iter().zip(expected).map(|(a, e)| (*a - *e).abs() * 8.0).collect();
    save("diff", enc(&diff));
}

/// Linear RGB of pixel (x, y).
pub fn rgb(image: &RenderedImage, x: u32, y: u32) -> DVec3 {
    let p = image.pixel(x, y);
    DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// S1 for one light at a point on the plane (normal +Y), in f64, written from the spec.
pub fn s1(light: &Light, p: DVec3, eye: DVec3, kd: DVec3, ks: DVec3, sn: f64, blinn: bool) -> DVec3 {
    s1_through(light, 1.0, DVec3::ZERO, p, eye, kd, ks, sn, blinn)
}

/// S1 with the light's colours transformed by S9 (light_o = A·light + B) before the strengths.
#[allow(clippy::too_many_arguments)]
pub fn s1_through(
    light: &Light,
    a: f64,
    b: DVec3,
    p: DVec3,
    eye: DVec3,
    kd: DVec3,
    ks: DVec3,
    sn: f64,
    blinn: bool,
) -> DVec3 {
    let n = DVec3::Y;
    let v = (eye - p).normalize();
    let ambient = (a * light.ambient.as_dvec3() + b) * light.k_ambient as f64 * kd;
    let (l, factor) = match light.kind {
        LightKind::Directional { direction } => (-direction.as_dvec3(), 1.0),
        LightKind::Point { position } | LightKind::Spot { position, .. } => {
            let to = position.as_dvec3() - p;
            let d = to.length();
            let [a, b, c] = light.attenuation.map(f64::from);
            let mut f = 1.0 / (a + b * d + c * d * d);
            // An explicit range's window, as docs/SCENE.md states it: (1 − (d/r)⁴)², clamped.
            if let Some(r) = light.range {
                f *= (1.0 - (d / r as f64).powi(4)).clamp(0.0, 1.0).powi(2);
            }
            if let LightKind::Spot { direction, inner_deg, outer_deg, .. } = light.kind {
                let cos_t = (-to / d).dot(direction.as_dvec3());
                let lo = (outer_deg as f64).to_radians().cos();
                let hi = (inner_deg as f64).to_radians().cos();
                let t = ((cos_t - lo) / (hi - lo)).clamp(0.0, 1.0);
                f *= t * t * (3.0 - 2.0 * t);
            }
            (to / d, f)
        }
    };
    let ndl = n.dot(l);
    if ndl <= 0.0 {
        return ambient;
    }
    let spec =
        if blinn { n.dot((l + v).normalize()).max(0.0).powf(sn) } else { (2.0 * ndl * n - l).dot(v).max(0.0).powf(sn) };
    let diffuse = (a * light.diffuse.as_dvec3() + b) * light.k_diffuse as f64 * kd * ndl;
    let specular = (a * light.specular.as_dvec3() + b) * light.k_specular as f64 * ks * spec;
    ambient + factor * (diffuse + specular)
}

/// Shadow tolerances are in texels of the renderer's own plan, so the plan is pinned against
/// values computed from the scene alone: a coarser map or a wider light view fails here instead
/// of widening every tolerance with it. Each layer has the scene's resolution times the light's
/// scale (at least 16); its texel, read off the view matrix (the length of its clip-x row:
/// 1 / tan(fov/2) for a perspective view, 2 / width for an orthographic one), is at most what the
/// light needs: a point face 90° plus an 8-texel margin a side, a spot its outer cone plus the
/// same margin, a directional box no wider than `scene_diagonal` (from the reference's own BVH)
/// plus the margin.
pub fn pin_shadow_plan(scene: &Scene, plan: &ashlight::render::shadow::ShadowPlan, scene_diagonal: f64) {
    for layer in &plan.layers {
        let light = &scene.lights[layer.view.light];
        let scale = if light.shadow.resolution_scale > 0.0 { f64::from(light.shadow.resolution_scale) } else { 1.0 };
        let size = ((f64::from(scene.shadows.resolution) * scale.clamp(0.0625, 1.0)) as u32).max(16);
        assert_eq!(layer.size, size, "{}: layer size", light.name);
        let margin = 1.0 + 2.0 * 8.0 / f64::from(scene.shadows.resolution);
        let m = layer.view.view_proj.as_dmat4();
        let x_scale = DVec3::new(m.col(0)[0], m.col(1)[0], m.col(2)[0]).length();
        match light.kind {
            LightKind::Point { .. } => {
                let tan_half = 1.0 / x_scale;
                assert!((1.0..=margin + 1e-6).contains(&tan_half), "{}: point face tan(fov/2) {tan_half}", light.name);
            }
            LightKind::Spot { outer_deg, .. } => {
                let cone = f64::from(outer_deg).to_radians().tan();
                let tan_half = 1.0 / x_scale;
                assert!(
                    (cone..=cone * margin + 1e-6).contains(&tan_half),
                    "{}: spot tan(fov/2) {tan_half}, cone {cone}",
                    light.name
                );
            }
            LightKind::Directional { .. } => {
                let width = 2.0 / x_scale;
                assert!(
                    width <= scene_diagonal * margin * 1.01,
                    "{}: directional box {width} m wide, the scene {scene_diagonal} m across",
                    light.name
                );
            }
        }
    }
}

/// The default scene and every scene file in `dirs` (relative to the crate), by file name
/// relative to its folder, sorted; files named in `except` are left out.
pub fn scenes_in(dirs: &[&str], except: &[&str]) -> Vec<(String, Scene)> {
    let mut scenes =
        vec![("default".to_string(), ashlight::scene::description::default_scene().expect("default scene"))];
    for dir in dirs {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
        let mut files: Vec<_> = std::fs::read_dir(&root)
            .expect("scene folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .filter(|p| !except.iter().any(|e| p.ends_with(e)))
            .collect();
        files.sort();
        for f in files {
            let name = f.strip_prefix(&root).unwrap_or(&f).to_string_lossy().into_owned();
            let scene = ashlight::scene::description::load_scene_file(&f).expect("shipped scene loads");
            scenes.push((name, scene));
        }
    }
    scenes
}
