//! The stress suite (S20, S23): valid but hostile scenes, each rendered on the GPU and checked for
//! one property, shared by `tests/stress_suite.rs` (one test per case) and `ashlight stress` (all
//! cases, a Markdown report). Every case also requires zero NaN/Inf pixels in every image it
//! renders and no new validation-layer message.
//!
//! A case is a name, the property it targets, a scene builder (the camera is the scene's) and a
//! check on the rendered image that returns the measured figure or what is wrong. A check may
//! render further images (variants, other views) through its [`Probe`], which applies the same
//! NaN and validation checks to each of them.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use glam::{Mat4, Vec2, Vec3};

use crate::render::headless::{Headless, RenderedImage};
use crate::scene::primitives::{self, Primitive};
use crate::scene::{
    Camera, ColourSource, Light, LightKind, Material, Mesh, Object, Scene, ShadingModel, ShadowFilter, ShadowSettings,
};
use crate::vk::{Device, DeviceRequest, Instance, InstanceRequest};

/// One stress case.
pub struct Case {
    pub name: &'static str,
    /// What the case targets, for the report.
    pub property: &'static str,
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    pub scene: fn() -> Result<Scene, String>,
    /// Given the probe (to render more), the scene and its image: the measured figure, or the fault.
    pub check: fn(&mut Probe<'_>, &Scene, &RenderedImage) -> Result<String, String>,
}

/// What one case measured.
#[derive(Clone, Debug)]
pub struct CaseResult {
    pub name: &'static str,
    pub property: &'static str,
    /// Ok(measured figure) or Err(what is wrong).
    pub outcome: Result<String, String>,
    pub seconds: f64,
}

impl CaseResult {
    pub fn passed(&self) -> bool {
        self.outcome.is_ok()
    }
}

/// Renders for a case's check at the case's size, with the NaN and validation checks applied.
pub struct Probe<'a> {
    pub device: &'a Arc<Device>,
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    /// Validation messages seen before the case started.
    messages_before: u32,
}

fn messages(device: &Device) -> u32 {
    let c = device.instance.validation_counts();
    c.errors() + c.warnings()
}

impl Probe<'_> {
    /// `scene` from its own camera at the case's size.
    pub fn render(&mut self, scene: &Scene) -> Result<RenderedImage, String> {
        self.render_with(scene, &scene.camera, self.width, self.height, self.samples)
    }

    pub fn render_with(
        &mut self,
        scene: &Scene,
        camera: &Camera,
        width: u32,
        height: u32,
        samples: u32,
    ) -> Result<RenderedImage, String> {
        let mut headless =
            Headless::new(self.device, scene, width, height, samples).map_err(|e| format!("renderer: {e}"))?;
        let image = headless.render(scene, camera).map_err(|e| format!("render: {e}"))?;
        drop(headless);
        self.clean()?;
        let bad = image.non_finite_count();
        if bad > 0 {
            return Err(format!("{bad} NaN/Inf values in a {width}×{height} image"));
        }
        Ok(image)
    }

    /// Per light in `lights`: (s̃, s̃_t, inside the light's shadow frustum) per pixel, from the
    /// renderer's debug output, at one sample per pixel. One renderer serves every light, so the
    /// shadow maps are rendered once.
    pub fn shadow_fractions(&mut self, scene: &Scene, lights: &[u32]) -> Result<Vec<Vec<[f32; 3]>>, String> {
        let mut headless =
            Headless::new(self.device, scene, self.width, self.height, 1).map_err(|e| format!("renderer: {e}"))?;
        let mut out = Vec::with_capacity(lights.len());
        for &light in lights {
            headless.renderer.debug_shadow_fractions = Some(light);
            let image = headless.render(scene, &scene.camera).map_err(|e| format!("render: {e}"))?;
            if image.non_finite_count() > 0 {
                return Err(format!("NaN/Inf in the shadow fractions of light {light}"));
            }
            out.push(image.rgba.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect());
        }
        drop(headless);
        self.clean()?;
        Ok(out)
    }

    /// Err with the first message if the validation layer reported anything since the case began.
    pub fn clean(&self) -> Result<(), String> {
        let now = messages(self.device);
        if now > self.messages_before {
            let first = self.device.instance.validation_counts().first_message().unwrap_or_default();
            return Err(format!("{} validation message(s); first: {first}", now - self.messages_before));
        }
        Ok(())
    }
}

/// Run one case: build, render, check.
pub fn run_case(device: &Arc<Device>, case: &Case) -> CaseResult {
    let start = Instant::now();
    let mut probe = Probe {
        device,
        width: case.width,
        height: case.height,
        samples: case.samples,
        messages_before: messages(device),
    };
    let outcome = (case.scene)().and_then(|scene| {
        let image = probe.render(&scene)?;
        (case.check)(&mut probe, &scene, &image)
    });
    let outcome = outcome.and_then(|figure| probe.clean().map(|()| figure));
    CaseResult { name: case.name, property: case.property, outcome, seconds: start.elapsed().as_secs_f64() }
}

/// The case named `name`.
pub fn case(name: &str) -> Option<Case> {
    cases().into_iter().find(|c| c.name == name)
}

/// A Markdown table of `results`, with a summary line.
pub fn report(device: &str, results: &[CaseResult]) -> String {
    let failed = results.iter().filter(|r| !r.passed()).count();
    let total: f64 = results.iter().map(|r| r.seconds).sum();
    let mut out = String::from("# ashlight stress report\n\n");
    out.push_str(&format!(
        "Device: {device}. Validation layer on. Every case also requires zero NaN/Inf pixels and no validation message.\n\n"
    ));
    out.push_str("| case | property | measured | result | time |\n|---|---|---|---|---|\n");
    let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
    for r in results {
        let (figure, verdict) = match &r.outcome {
            Ok(f) => (f.as_str(), "pass"),
            Err(e) => (e.as_str(), "**FAIL**"),
        };
        out.push_str(&format!(
            "| {} | {} | {} | {verdict} | {:.2} s |\n",
            r.name,
            cell(r.property),
            cell(figure),
            r.seconds
        ));
    }
    out.push_str(&format!(
        "\n{} of {} cases passed, {failed} failed, {total:.1} s in all.\n",
        results.len() - failed,
        results.len()
    ));
    out
}

/// `ashlight stress`: every case on a validated device; prints the report and writes it to
/// `output`. Ok(false) when a case failed.
pub fn command(device_index: Option<usize>, output: Option<&Path>) -> anyhow::Result<bool> {
    if let Some(dir) = output.and_then(Path::parent).filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        anyhow::bail!("{}: the output folder `{}` does not exist", output.unwrap_or(dir).display(), dir.display());
    }
    let instance = Instance::new(&InstanceRequest { validation: true, extensions: Vec::new() })?;
    let device = Device::new(instance, &DeviceRequest { index: device_index, ..Default::default() })?;
    let mut results = Vec::new();
    for case in cases() {
        let r = run_case(&device, &case);
        eprintln!(
            "{:<28} {} ({:.2} s)",
            r.name,
            match &r.outcome {
                Ok(f) => format!("ok: {f}"),
                Err(e) => format!("FAILED: {e}"),
            },
            r.seconds
        );
        results.push(r);
    }
    let text = report(&format!("{} ({})", device.info.name, device.info.driver), &results);
    print!("{text}");
    if let Some(path) = output {
        std::fs::write(path, &text).map_err(|e| anyhow::anyhow!("{}: cannot write the report: {e}", path.display()))?;
    }
    Ok(results.iter().all(CaseResult::passed))
}

// ---------------------------------------------------------------------------------------------
// Scene parts

fn material(name: &str, colour: Vec3, alpha: f32) -> Material {
    Material {
        name: name.into(),
        diffuse: ColourSource::Constant(colour),
        specular: ColourSource::Constant(Vec3::ONE),
        shininess: 32.0,
        alpha,
        model: None,
    }
}

/// SPEC S4's light colour and strengths.
fn lamp(kind: LightKind, shadows: bool) -> Light {
    Light {
        name: "light".into(),
        kind,
        ambient: Vec3::new(1.0, 0.9, 0.8),
        diffuse: Vec3::new(1.0, 0.9, 0.8),
        specular: Vec3::new(1.0, 0.9, 0.8),
        k_ambient: 0.125,
        k_diffuse: 1.25,
        k_specular: 2.375,
        attenuation: [1.0, 0.09, 0.032],
        cast_shadows: shadows,
        marker: false,
        shadow: Default::default(),
    }
}

/// Red channel of a light's unshadowed ambient term on a grey 0.4 surface (S1): 1·0.125·0.4.
const AMBIENT_RED: f32 = 0.05;

/// A 20×20 grey (0.4) ground at y = 0 (mesh 0, material 0), seen from (0, 4, 5).
fn ground_scene(lights: Vec<Light>) -> Scene {
    Scene {
        source: "stress".into(),
        camera: Camera {
            position: Vec3::new(0.0, 4.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 50.0,
            near: 0.1,
        },
        lights,
        materials: vec![material("grey", Vec3::splat(0.4), 1.0)],
        meshes: vec![primitives::build(Primitive::Plane)],
        textures: Vec::new(),
        objects: vec![object("ground", 0, Mat4::from_scale(Vec3::new(20.0, 1.0, 20.0)), 0)],
        shading: ShadingModel::BlinnPhong,
        shadows: ShadowSettings::default(),
        background: Vec3::ZERO,
        markers: false,
    }
}

fn object(name: &str, mesh: usize, transform: Mat4, material: usize) -> Object {
    Object { name: name.into(), mesh, transform, material, casts_shadows: true }
}

/// Adds `mesh` to the scene and an object of it; returns the object's index.
fn add(scene: &mut Scene, name: &str, mesh: Mesh, transform: Mat4, material: usize) -> usize {
    scene.meshes.push(mesh);
    scene.objects.push(object(name, scene.meshes.len() - 1, transform, material));
    scene.objects.len() - 1
}

fn red(image: &RenderedImage) -> impl Iterator<Item = f32> + '_ {
    image.rgba.chunks_exact(4).map(|p| p[0])
}

/// Largest component difference between two images of one size.
fn max_difference(a: &RenderedImage, b: &RenderedImage) -> f32 {
    a.rgba.iter().zip(&b.rgba).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Pixel (x, y) of world point `p` seen by `camera` in a `width`×`height` image, if in front.
fn project(camera: &Camera, width: u32, height: u32, p: Vec3) -> Option<Vec2> {
    let clip = camera.view_projection(width as f32 / height as f32) * p.extend(1.0);
    (clip.w > 0.0)
        .then(|| Vec2::new((clip.x / clip.w * 0.5 + 0.5) * width as f32, (clip.y / clip.w * 0.5 + 0.5) * height as f32))
}

/// `scene` with every length multiplied by `s`, attenuation rescaled so that light falls off the
/// same way relative to the scene (b/s, c/s²), light radii scaled; bias is in texels already.
pub fn scaled(scene: &Scene, s: f32) -> Scene {
    let mut out = scene.clone();
    out.camera.position *= s;
    out.camera.target *= s;
    out.camera.near *= s;
    for o in &mut out.objects {
        o.transform = Mat4::from_scale(Vec3::splat(s)) * o.transform;
    }
    for l in &mut out.lights {
        match &mut l.kind {
            LightKind::Point { position } | LightKind::Spot { position, .. } => *position *= s,
            LightKind::Directional { .. } => {}
        }
        l.attenuation[1] /= s;
        l.attenuation[2] /= s * s;
        l.shadow.radius *= s;
    }
    out
}

// ---------------------------------------------------------------------------------------------
// The cases

/// Every case, in report order.
pub fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "grazing-light-89deg",
            property: "no shadow acne on a plane lit at 89° incidence (directional and spot)",
            width: 128,
            height: 96,
            samples: 4,
            scene: grazing_scene,
            check: grazing_check,
        },
        Case {
            name: "light-inside-closed-cube",
            property: "outside of a closed cube around a point light gets no direct light (ambient only, ground shadowed); inside faces lit",
            width: 128,
            height: 96,
            samples: 4,
            scene: inside_cube_scene,
            check: inside_cube_check,
        },
        Case {
            name: "light-on-surface",
            property: "a point light exactly on the ground (d → 0), 10⁻⁴ and 0.05 above it: finite, bounded by the d = 0 term, brightest pixel under the light",
            width: 128,
            height: 96,
            samples: 4,
            scene: on_surface_scene,
            check: on_surface_check,
        },
        Case {
            name: "camera-inside-object",
            property: "camera inside a closed sphere lit from outside: inner surface covers every pixel, in shadow (no direct light but a thin grazing band)",
            width: 96,
            height: 96,
            samples: 4,
            scene: camera_inside_scene,
            check: camera_inside_check,
        },
        Case {
            name: "degenerate-triangles",
            property: "zero-area, collinear and repeated-index triangles and duplicated vertices in a mesh change nothing",
            width: 128,
            height: 96,
            samples: 4,
            scene: degenerate_scene,
            check: degenerate_check,
        },
        Case {
            name: "scale-1e6-and-1e-6",
            property: "the default scene scaled by 10⁶ and 10⁻⁶ renders as at unit scale (FLIP mean < 0.01)",
            width: 128,
            height: 72,
            samples: 4,
            scene: scale_scene,
            check: scale_check,
        },
        Case {
            name: "million-triangles",
            property: "a 1 046 528-triangle sphere renders with the analytic silhouette's coverage (±3%)",
            width: 128,
            height: 128,
            samples: 4,
            scene: million_scene,
            check: million_check,
        },
        Case {
            name: "64-shadowed-lights",
            property: "64 spot lights, each casting a shadow: every light's shadow where CPU ray casts put it",
            width: 96,
            height: 96,
            samples: 1,
            scene: many_lights_scene,
            check: many_lights_check,
        },
        Case {
            name: "shininess-0-1-1e4",
            property: "shininess 0, 1 and 10⁴: finite, highlight area (specular > 0.9) strictly shrinking",
            width: 128,
            height: 96,
            samples: 4,
            scene: shininess_scene,
            check: shininess_check,
        },
        Case {
            name: "alpha-0-and-1",
            property: "an alpha-0 sphere (casting shadows) leaves the image unchanged; alpha 1 equals opaque",
            width: 128,
            height: 96,
            samples: 4,
            scene: alpha_scene,
            check: alpha_check,
        },
        Case {
            name: "hdr-light-colours",
            property: "light colours of 50 and 10⁶ (HDR): finite after the MSAA resolve, > 1 in linear output, clamped to 255 in PNG",
            width: 128,
            height: 96,
            samples: 4,
            scene: hdr_scene,
            check: hdr_check,
        },
    ]
}

// --- grazing light

fn grazing_scene() -> Result<Scene, String> {
    let theta = 89f32.to_radians();
    let dir = Vec3::new(-theta.sin(), -theta.cos(), 0.0);
    Ok(ground_scene(vec![
        lamp(LightKind::Directional { direction: dir }, true),
        lamp(LightKind::Spot { position: -dir * 4.0, direction: dir, inner_deg: 50.0, outer_deg: 60.0 }, true),
    ]))
}

fn grazing_check(probe: &mut Probe<'_>, scene: &Scene, _: &RenderedImage) -> Result<String, String> {
    let fractions = probe.shadow_fractions(scene, &[0, 1])?;
    let mut figures = Vec::new();
    for (name, fr) in ["directional", "spot"].iter().zip(&fractions) {
        let inside = fr.iter().filter(|s| s[2] > 0.5).count();
        let acne = fr.iter().filter(|s| s[2] > 0.5 && s[0] > 0.02).count();
        let max = fr.iter().filter(|s| s[2] > 0.5).map(|s| s[0]).fold(0.0f32, f32::max);
        if inside == 0 {
            return Err(format!("{name}: no pixel inside the light's shadow frustum"));
        }
        if acne > 0 {
            return Err(format!("{name}: {acne} of {inside} pixels with acne (s̃ > 0.02, max {max:.3})"));
        }
        figures.push(format!("{name}: 0 acne px of {inside}, max s̃ {max:.3}"));
    }
    Ok(figures.join("; "))
}

// --- light inside a closed cube

const CUBE_CENTRE: Vec3 = Vec3::new(0.0, 1.5, 0.0);

fn inside_cube_scene() -> Result<Scene, String> {
    let mut scene = ground_scene(vec![lamp(LightKind::Point { position: CUBE_CENTRE }, true)]);
    scene.camera.position = Vec3::new(0.0, 4.0, 6.0);
    scene.camera.target = Vec3::new(0.0, 1.0, 0.0);
    let transform = Mat4::from_translation(CUBE_CENTRE) * Mat4::from_scale(Vec3::splat(2.0));
    add(&mut scene, "cube", primitives::build(Primitive::Cube), transform, 0);
    Ok(scene)
}

fn inside_cube_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
    // Outside: every surface sees the light only through the cube's walls, so nothing may be
    // brighter than the unshadowed ambient term (f16 rounding allowed).
    let bound = AMBIENT_RED * 1.01 + 1e-3;
    let max_out = red(image).fold(0.0f32, f32::max);
    if max_out > bound {
        let n = red(image).filter(|&r| r > bound).count();
        return Err(format!("outside: {n} px get direct light (max red {max_out:.4} > ambient {AMBIENT_RED})"));
    }
    // The ground below the cube is in its shadow: reduce · ambient. Bottom image row centre.
    let ground = image.pixel(image.width / 2, image.height - 2)[0];
    let shadowed = scene.shadows.reduce * AMBIENT_RED;
    if (ground - shadowed).abs() > 2e-3 {
        return Err(format!("ground in front of the cube: red {ground:.4}, expected reduce·ambient {shadowed:.4}"));
    }
    // Inside, looking at the -Z wall from near the +Z wall with a wide view: every pixel is an
    // inner face, and every inner face sees the light (red at least ambient + a direct term).
    let camera = Camera {
        position: CUBE_CENTRE + Vec3::new(0.0, 0.0, 0.9),
        target: CUBE_CENTRE + Vec3::new(0.0, 0.0, -1.0),
        up: Vec3::Y,
        fov_y_deg: 90.0,
        near: 0.01,
    };
    let inside = probe.render_with(scene, &camera, 96, 96, 4)?;
    let min_in = red(&inside).fold(f32::INFINITY, f32::min);
    if min_in < 2.0 * AMBIENT_RED {
        let n = red(&inside).filter(|&r| r < 2.0 * AMBIENT_RED).count();
        return Err(format!("inside: {n} px unlit (min red {min_in:.4}, ambient alone is {AMBIENT_RED})"));
    }
    Ok(format!(
        "outside max red {max_out:.4} (ambient {AMBIENT_RED}), ground {ground:.4} (reduce·ambient {shadowed:.4}); inside min red {min_in:.3}"
    ))
}

// --- light on a surface

/// Diffuse only (no ambient or specular), so the brightest pixel is where n·l/att peaks.
fn on_surface_scene() -> Result<Scene, String> {
    let mut l = lamp(LightKind::Point { position: Vec3::ZERO }, true);
    (l.k_ambient, l.k_specular) = (0.0, 0.0);
    Ok(ground_scene(vec![l]))
}

fn on_surface_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
    let (w, h) = (image.width, image.height);
    let brightest = |img: &RenderedImage| {
        let (i, v) = red(img).enumerate().fold((0, f32::MIN), |best, (i, r)| if r > best.1 { (i, r) } else { best });
        (Vec2::new((i as u32 % w) as f32 + 0.5, (i as u32 / w) as f32 + 0.5), v)
    };
    // Nothing can exceed the diffuse term at d = 0 facing the light: R_id·k_id·R_xd / a.
    let bound = 1.25 * 0.4 * 1.001 + 1e-3;
    let mut figures = Vec::new();
    for height in [0.0f32, 1e-4, 0.05] {
        let img = if height == 0.0 {
            image.clone()
        } else {
            let mut lifted = scene.clone();
            lifted.lights[0].kind = LightKind::Point { position: Vec3::new(0.0, height, 0.0) };
            probe.render(&lifted)?
        };
        let (peak, max) = brightest(&img);
        if max > bound {
            return Err(format!("light {height} above the ground: red {max} exceeds the d = 0 bound {bound}"));
        }
        // A light one pixel's footprint above the ground lights a spot a few pixels wide: the
        // brightest pixel must be the one under it. (Closer, the spot is narrower than a pixel
        // and no sample need hit it; exactly on the ground l lies in the plane.)
        if height == 0.05 {
            let light = project(&scene.camera, w, h, Vec3::new(0.0, height, 0.0)).ok_or("light behind the camera")?;
            let below = project(&scene.camera, w, h, Vec3::ZERO).ok_or("light behind the camera")?;
            let off = peak.distance(below).min(peak.distance(light));
            if off > 1.5 {
                return Err(format!("light 0.05 above the ground: brightest pixel {peak} is {off:.1} px from {below}"));
            }
            figures.push(format!("0.05 above: brightest {max:.3} at {off:.2} px from the light"));
        } else {
            figures.push(format!("{height} above: max {max:.3}"));
        }
    }
    Ok(figures.join("; "))
}

// --- camera inside an object

fn camera_inside_scene() -> Result<Scene, String> {
    let mut scene = ground_scene(vec![lamp(LightKind::Point { position: Vec3::new(3.0, 0.0, 0.0) }, true)]);
    scene.objects.clear();
    scene.meshes = vec![primitives::build(Primitive::Sphere { segments: 64, rings: 32 })];
    scene.objects.push(object("sphere", 0, Mat4::from_scale(Vec3::splat(2.0)), 0));
    scene.camera = Camera { position: Vec3::ZERO, target: Vec3::NEG_Z, up: Vec3::Y, fov_y_deg: 90.0, near: 0.05 };
    Ok(scene)
}

fn camera_inside_check(_: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
    // The background is black; the inner surface shows at least reduce · ambient.
    let shadowed = scene.shadows.reduce * AMBIENT_RED;
    let total = (image.width * image.height) as usize;
    let covered = red(image).filter(|&r| r > 0.5 * shadowed).count();
    if covered < total {
        return Err(format!("{} of {total} px show the background: the inner surface is missing", total - covered));
    }
    // The wall facing the light is lit from behind (ambient only); the far wall is in the near
    // wall's shadow (reduce · ambient). Only along the circle where the light's rays graze the
    // sphere (n·l → 0) does the shadow bias let a little direct light through (S11's trade-off):
    // bounded here to a thin band and a quarter of the ambient term.
    let (lo, hi) = red(image).fold((f32::INFINITY, 0.0f32), |(lo, hi), r| (lo.min(r), hi.max(r)));
    let leaks = red(image).filter(|&r| r > AMBIENT_RED * 1.01 + 1e-3).count();
    if hi > AMBIENT_RED * 1.25 || lo < shadowed - 2e-3 || leaks * 100 > total * 3 {
        return Err(format!(
            "red in [{lo:.4}, {hi:.4}] with {leaks} px above ambient; expected within [{shadowed}, {AMBIENT_RED}] \
             (a grazing band of at most 3% up to 1.25 × ambient): direct light leaks in"
        ));
    }
    Ok(format!(
        "coverage {covered}/{total} px, red in [{lo:.4}, {hi:.4}]; {leaks} px above ambient at the grazing circle"
    ))
}

// --- degenerate triangles

/// An n×n grid of quads over [-0.5, 0.5]² in XY facing +Z, exact in f32 (k/n with n a power of 2).
fn grid(n: u32) -> Mesh {
    let mut mesh = Mesh { name: "grid".into(), has_uvs: true, ..Default::default() };
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
            mesh.positions.push(Vec3::new(u - 0.5, v - 0.5, 0.0));
            mesh.normals.push(Vec3::Z);
            mesh.uvs.push(Vec2::new(u, 1.0 - v));
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            mesh.indices.extend([at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    mesh
}

/// `grid(8)` plus zero-area triangles (one index three times, two equal indices, three collinear
/// vertices, two duplicated vertices at one position) and every other quad drawn from
/// duplicated vertices instead of the originals.
fn degenerate_grid() -> Mesh {
    let n = 8;
    let mut mesh = grid(n);
    let count = mesh.positions.len() as u32;
    // Duplicate every vertex; re-point every other triangle at the copies (same shape).
    mesh.positions.extend_from_within(..);
    mesh.normals.extend_from_within(..);
    mesh.uvs.extend_from_within(..);
    for (t, tri) in mesh.indices.chunks_exact_mut(3).enumerate() {
        if t % 2 == 0 {
            tri.iter_mut().for_each(|i| *i += count);
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..=n {
        for i in 0..n - 1 {
            mesh.indices.extend([at(i, j); 3]);
            mesh.indices.extend([at(i, j), at(i, j), at(i + 1, j)]);
            // Collinear along a row, both windings.
            mesh.indices.extend([at(i, j), at(i + 1, j), at(i + 2, j)]);
            mesh.indices.extend([at(i + 2, j), at(i + 1, j), at(i, j)]);
            // A vertex and its duplicate (same position, different index) with a third one.
            mesh.indices.extend([at(i, j), at(i, j) + count, at(i + 1, j)]);
        }
    }
    mesh
}

fn degenerate_scene() -> Result<Scene, String> {
    let mut scene = ground_scene(vec![lamp(LightKind::Point { position: Vec3::new(1.5, 3.0, 2.5) }, true)]);
    let transform = Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)) * Mat4::from_scale(Vec3::splat(2.0));
    scene.materials.push(material("wall", Vec3::new(0.9, 0.5, 0.2), 1.0));
    add(&mut scene, "wall", degenerate_grid(), transform, 1);
    Ok(scene)
}

fn degenerate_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
    let mut clean = scene.clone();
    let mesh = &mut clean.meshes[1];
    let degenerate = mesh.triangle_count() - grid(8).triangle_count();
    *mesh = grid(8);
    let reference = probe.render(&clean)?;
    let diff = max_difference(image, &reference);
    if diff > 1e-3 {
        return Err(format!("the image differs from the clean mesh's by up to {diff:.4}"));
    }
    Ok(format!("{degenerate} zero-area triangles, 81 duplicated vertices in use: max |Δ| {diff:.1e} vs the clean mesh"))
}

// --- uniform scale

fn scale_scene() -> Result<Scene, String> {
    let scene = crate::scene::description::default_scene().map_err(|e| e.to_string())?;
    Ok(scaled(&scene, 1e6))
}

fn scale_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
    let base_scene = scaled(scene, 1e-6);
    let base = probe.render(&base_scene)?;
    let small = probe.render(&scaled(&base_scene, 1e-6))?;
    let flip = |img: &RenderedImage| {
        crate::bench::compare(&img.rgba, &base.rgba, img.width, img.height, None)
            .map(|m| m.flip_mean)
            .map_err(|e| e.to_string())
    };
    let (big, tiny) = (flip(image)?, flip(&small)?);
    if big >= 0.01 || tiny >= 0.01 {
        return Err(format!("FLIP mean against unit scale: 10⁶ {big:.4}, 10⁻⁶ {tiny:.4} (limit 0.01)"));
    }
    Ok(format!("FLIP mean vs unit scale: 10⁶ {big:.4}, 10⁻⁶ {tiny:.4}"))
}

// --- a million triangles

const MILLION_DISTANCE: f32 = 4.0;

fn million_scene() -> Result<Scene, String> {
    let mut scene =
        ground_scene(vec![lamp(LightKind::Directional { direction: Vec3::new(-0.3, -0.4, -1.0).normalize() }, false)]);
    scene.objects.clear();
    scene.meshes = vec![primitives::build(Primitive::Sphere { segments: 1024, rings: 512 })];
    // Radius 1 at the origin.
    scene.objects.push(object("sphere", 0, Mat4::from_scale(Vec3::splat(2.0)), 0));
    scene.camera = Camera {
        position: Vec3::new(0.0, 0.0, MILLION_DISTANCE),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y_deg: 40.0,
        near: 0.1,
    };
    Ok(scene)
}

fn million_check(_: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
    let triangles = scene.meshes[0].triangle_count();
    if triangles < 1_000_000 {
        return Err(format!("the mesh has {triangles} triangles, fewer than 10⁶"));
    }
    // The silhouette of a unit sphere at distance D is a cone of half-angle asin(1/D): a disc of
    // radius tan(asin(1/D)) / tan(fov/2) · h/2 pixels. Every covered pixel shows at least the
    // ambient term, the background is black; a pixel counts at half the ambient.
    let half_fov = (scene.camera.fov_y_deg.to_radians() * 0.5).tan();
    let radius = (1.0 / MILLION_DISTANCE).asin().tan() / half_fov * image.height as f32 * 0.5;
    let expected = std::f32::consts::PI * radius * radius;
    let covered = red(image).filter(|&r| r > 0.5 * AMBIENT_RED).count() as f32;
    let error = covered / expected - 1.0;
    if error.abs() > 0.03 {
        return Err(format!("coverage {covered} px, analytic {expected:.0} px ({:+.1}%)", error * 100.0));
    }
    Ok(format!("{triangles} triangles: coverage {covered} px vs analytic {expected:.0} px ({:+.2}%)", error * 100.0))
}

// --- 64 shadowed lights

const LIGHTS: usize = 64;

fn many_lights_scene() -> Result<Scene, String> {
    let caster = Vec3::new(0.0, 0.75, 0.0);
    let lights = (0..LIGHTS)
        .map(|i| {
            let a = std::f32::consts::TAU * i as f32 / LIGHTS as f32;
            let position = Vec3::new(6.0 * a.cos(), 3.0 + (i % 4) as f32, 6.0 * a.sin());
            let mut l = lamp(
                LightKind::Spot {
                    position,
                    direction: (caster - position).normalize(),
                    inner_deg: 30.0,
                    outer_deg: 40.0,
                },
                true,
            );
            l.name = format!("spot {i}");
            l
        })
        .collect();
    let mut scene = ground_scene(lights);
    scene.shadows.filter = ShadowFilter::Hard;
    scene.shadows.resolution = 512;
    scene.camera.position = Vec3::new(0.0, 10.0, 4.0);
    scene.camera.fov_y_deg = 45.0;
    let transform = Mat4::from_translation(caster) * Mat4::from_scale(Vec3::splat(1.0));
    add(&mut scene, "cube", primitives::build(Primitive::Cube), transform, 0);
    Ok(scene)
}

fn many_lights_check(probe: &mut Probe<'_>, scene: &Scene, _: &RenderedImage) -> Result<String, String> {
    let (w, h) = (probe.width, probe.height);
    let lights: Vec<u32> = (0..LIGHTS as u32).collect();
    let gpu = probe.shadow_fractions(scene, &lights)?;
    let options = crate::reference::Options { width: w, height: h, spp: 1, ..Default::default() };
    let reference = crate::reference::Reference::new(scene, options);
    let (mut worst, mut worst_light, mut smallest) = (0usize, 0usize, usize::MAX);
    for (i, fr) in gpu.iter().enumerate() {
        let truth: Vec<bool> = reference.shadow_image(i).iter().map(|v| v.is_some_and(|(b, _)| b > 0.5)).collect();
        let at = |x: i64, y: i64| truth[(y.clamp(0, h as i64 - 1) * w as i64 + x.clamp(0, w as i64 - 1)) as usize];
        // Pixels next to a reference shadow edge may go either way at this resolution.
        let mut wrong = 0;
        let mut shadowed = 0;
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let t = at(x, y);
                let edge = (-1..=1).any(|dy| (-1..=1).any(|dx| at(x + dx, y + dy) != t));
                let s = fr[(y * w as i64 + x) as usize];
                let g = s[2] > 0.5 && s[0] > 0.5;
                shadowed += usize::from(t && g);
                wrong += usize::from(!edge && g != t);
            }
        }
        if shadowed == 0 {
            return Err(format!("light {i}: no shadow where the ray casts put one"));
        }
        if wrong > worst {
            (worst, worst_light) = (wrong, i);
        }
        smallest = smallest.min(shadowed);
    }
    let limit = (w * h) as usize / 200;
    if worst > limit {
        return Err(format!(
            "light {worst_light}: {worst} px away from an edge disagree with the ray casts (limit {limit})"
        ));
    }
    Ok(format!(
        "{LIGHTS}/{LIGHTS} shadows present (smallest {smallest} px); worst light {worst_light}: {worst} px off-edge disagree"
    ))
}

// --- shininess

fn shininess_scene() -> Result<Scene, String> {
    let mut l = lamp(LightKind::Point { position: Vec3::new(0.0, 2.0, -2.0) }, false);
    l.specular = Vec3::ONE;
    (l.k_ambient, l.k_diffuse, l.k_specular) = (0.0, 0.0, 1.0);
    l.attenuation = [1.0, 0.0, 0.0];
    let mut scene = ground_scene(vec![l]);
    scene.camera.position = Vec3::new(0.0, 2.0, 2.0);
    scene.camera.fov_y_deg = 60.0;
    scene.materials[0].diffuse = ColourSource::Constant(Vec3::ZERO);
    scene.materials[0].shininess = 1.0;
    Ok(scene)
}

fn shininess_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
    let mut areas = Vec::new();
    for sn in [0.0f32, 1.0, 1e4] {
        let img = if sn == 1.0 {
            image.clone()
        } else {
            let mut s = scene.clone();
            s.materials[0].shininess = sn;
            probe.render(&s)?
        };
        let max = red(&img).fold(0.0f32, f32::max);
        if max > 1.0 + 2e-3 {
            return Err(format!("shininess {sn}: specular {max} above its bound 1"));
        }
        areas.push((sn, red(&img).filter(|&r| r > 0.9).count()));
    }
    let text = areas.iter().map(|(sn, a)| format!("sn {sn}: {a} px")).collect::<Vec<_>>().join(", ");
    if !(areas[0].1 > areas[1].1 && areas[1].1 > areas[2].1) {
        return Err(format!("highlight areas not strictly shrinking: {text}"));
    }
    Ok(format!("specular > 0.9: {text}"))
}

// --- alpha 0 and 1

fn alpha_scene() -> Result<Scene, String> {
    let mut scene = ground_scene(vec![lamp(LightKind::Point { position: Vec3::new(1.0, 4.0, 1.0) }, true)]);
    scene.materials.push(material("glass", Vec3::new(1.0, 0.0, 0.0), 0.0));
    let transform = Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)) * Mat4::from_scale(Vec3::splat(1.5));
    add(&mut scene, "sphere", primitives::build(Primitive::Sphere { segments: 48, rings: 24 }), transform, 1);
    Ok(scene)
}

fn alpha_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
    let mut without = scene.clone();
    without.objects.pop();
    let empty = probe.render(&without)?;
    let d0 = max_difference(image, &empty);
    if d0 > 1e-3 {
        return Err(format!("alpha 0: the image differs from the scene without the sphere by up to {d0:.4}"));
    }
    // Alpha 1 is opaque: the same material as an explicit opaque one must give the same image.
    let mut one = scene.clone();
    one.materials[1].alpha = 1.0;
    let opaque_one = probe.render(&one)?;
    let mut opaque = one.clone();
    opaque.materials.push(material("red", Vec3::new(1.0, 0.0, 0.0), 1.0));
    opaque.objects[1].material = 2;
    let reference = probe.render(&opaque)?;
    let d1 = max_difference(&opaque_one, &reference);
    if d1 > 1e-3 {
        return Err(format!("alpha 1 differs from an opaque material by up to {d1:.4}"));
    }
    if max_difference(&opaque_one, &empty) < 0.05 {
        return Err("alpha 1: the sphere is not visible".into());
    }
    // Just below 1 the blended path is taken; S10 shades its shadow with the transmitted light
    // (almost none), not with reduce · ambient, so the shadow is darker than an opaque one's.
    let mut almost = scene.clone();
    almost.materials[1].alpha = 0.999;
    let blended = probe.render(&almost)?;
    let d_almost = max_difference(&blended, &reference);
    Ok(format!(
        "alpha 0 vs no sphere: max |Δ| {d0:.1e}; alpha 1 vs opaque: {d1:.1e}; (alpha 0.999 vs opaque: {d_almost:.3}, S10's shadow)"
    ))
}

// --- HDR light colours

fn hdr_scene() -> Result<Scene, String> {
    let mut l = lamp(LightKind::Point { position: Vec3::new(1.0, 3.0, 1.0) }, true);
    (l.ambient, l.diffuse, l.specular) = (Vec3::splat(5.0), Vec3::splat(50.0), Vec3::splat(50.0));
    let mut scene = ground_scene(vec![l]);
    scene.materials.push(material("white", Vec3::ONE, 1.0));
    let transform = Mat4::from_translation(Vec3::new(0.0, 0.75, 0.0)) * Mat4::from_scale(Vec3::splat(1.5));
    add(&mut scene, "sphere", primitives::build(Primitive::Sphere { segments: 48, rings: 24 }), transform, 1);
    Ok(scene)
}

fn hdr_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
    let max = image.rgba.iter().fold(0.0f32, |m, &v| m.max(v));
    if max <= 1.0 {
        return Err(format!("linear output peaks at {max}: HDR values were clamped before the output"));
    }
    let srgb = crate::output::linear_to_srgb8(&image.rgba);
    let over: Vec<usize> = (0..image.rgba.len()).filter(|&i| i % 4 != 3 && image.rgba[i] >= 1.0).collect();
    if let Some(&i) = over.iter().find(|&&i| srgb[i] != 255) {
        return Err(format!("linear {} encodes to {} in PNG, not 255", image.rgba[i], srgb[i]));
    }
    let pixels = over.len();
    // Colours of 10⁶ (scene files allow up to 10⁷) shade to about 10⁶, past the 65504 an RGBA16F
    // target holds: the conversion must not produce Inf (the probe fails on any).
    let mut extreme = scene.clone();
    let l = &mut extreme.lights[0];
    (l.ambient, l.diffuse, l.specular) = (Vec3::splat(1e6), Vec3::splat(1e6), Vec3::splat(1e6));
    let huge = probe.render(&extreme)?;
    let huge_max = huge.rgba.iter().fold(0.0f32, |m, &v| m.max(v));
    Ok(format!(
        "colours 50: linear max {max:.1}, {pixels} channels ≥ 1 all 255 in PNG; colours 10⁶: finite, max {huge_max}"
    ))
}

// ---------------------------------------------------------------------------------------------
// The long run

/// Allocator totals at one moment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AllocatorBytes {
    /// Bytes in live allocations.
    pub allocated: u64,
    /// Bytes in memory blocks gpu-allocator holds from the driver (used or not).
    pub reserved: u64,
}

impl AllocatorBytes {
    pub fn now(device: &Device) -> Self {
        let report = device.allocator().generate_report();
        Self { allocated: report.total_allocated_bytes, reserved: report.total_reserved_bytes }
    }

    fn max(self, other: Self) -> Self {
        Self { allocated: self.allocated.max(other.allocated), reserved: self.reserved.max(other.reserved) }
    }
}

/// What a long run measured.
#[derive(Clone, Debug)]
pub struct LongRun {
    pub frames: u64,
    pub recreations: u64,
    pub seconds: f64,
    /// After the renderer was created, before the first frame.
    pub start: AllocatorBytes,
    /// At the end of the first full cycle of sizes (the same size as `end`).
    pub first_cycle: AllocatorBytes,
    /// Largest values seen after any recreation.
    pub peak: AllocatorBytes,
    /// After the last frame, renderer still alive.
    pub end: AllocatorBytes,
    /// After the renderer was dropped: what is left is held by nobody but the allocator.
    pub after_drop: AllocatorBytes,
}

/// The sizes the long run cycles through (small, so a CPU driver keeps up). It starts at the
/// first; after each full cycle it is back there, so with a multiple of 10 recreations the first
/// cycle's end and the run's end are at the same size.
pub const LONG_RUN_SIZES: [(u32, u32); 10] =
    [(64, 48), (96, 32), (33, 77), (128, 96), (17, 9), (80, 80), (47, 113), (120, 24), (1, 1), (100, 60)];

/// A light scene with every pass: a shadowing point light and spot light, an opaque cube and a
/// transparent sphere (transmittance layers), MSAA. (The default scene's 70k-triangle models cost
/// a CPU driver 45 ms a frame, too slow for 10,000 frames in CI.)
pub fn long_run_scene() -> Scene {
    let mut scene = ground_scene(vec![
        lamp(LightKind::Point { position: Vec3::new(1.0, 3.0, 1.0) }, true),
        lamp(
            LightKind::Spot {
                position: Vec3::new(-2.0, 3.0, 1.0),
                direction: Vec3::new(0.5, -1.0, -0.3).normalize(),
                inner_deg: 20.0,
                outer_deg: 35.0,
            },
            true,
        ),
    ]);
    scene.shadows.resolution = 512;
    scene.materials.push(material("glass", Vec3::new(1.0, 0.2, 0.1), 0.4));
    let cube = Mat4::from_translation(Vec3::new(-0.8, 0.5, 0.0));
    add(&mut scene, "cube", primitives::build(Primitive::Cube), cube, 0);
    let ball = Mat4::from_translation(Vec3::new(0.8, 0.6, 0.3)) * Mat4::from_scale(Vec3::splat(1.2));
    add(&mut scene, "ball", primitives::build(Primitive::Sphere { segments: 32, rings: 16 }), ball, 1);
    scene
}

/// Render `frames` frames of [`long_run_scene`] headless, changing the target size `recreations`
/// times through [`Headless::resize`] (the viewer's target recreation), cycling through
/// [`LONG_RUN_SIZES`]. Every resize is followed by a read-back frame checked for NaN/Inf. Fails
/// if the allocator holds more after the run than after the first cycle of sizes, or anything is
/// still allocated after the renderer is dropped.
pub fn long_run(device: &Arc<Device>, frames: u64, recreations: u64) -> Result<LongRun, String> {
    let scene = long_run_scene();
    let start_time = Instant::now();
    let cycle = LONG_RUN_SIZES.len() as u64;
    let every = (frames / recreations.max(1)).max(1);
    let (w0, h0) = LONG_RUN_SIZES[0];
    let mut headless = Headless::new(device, &scene, w0, h0, 4).map_err(|e| e.to_string())?;
    let start = AllocatorBytes::now(device);
    let (mut first_cycle, mut peak) = (start, start);
    let mut done = 0u64;
    for frame in 1..=frames {
        if frame.is_multiple_of(every) && done < recreations {
            done += 1;
            let (w, h) = LONG_RUN_SIZES[(done % cycle) as usize];
            headless.resize(w, h).map_err(|e| format!("resize {done} to {w}×{h}: {e}"))?;
            let image = headless.render(&scene, &scene.camera).map_err(|e| format!("frame {frame}: {e}"))?;
            if image.non_finite_count() > 0 {
                return Err(format!("frame {frame} at {w}×{h}: {} NaN/Inf values", image.non_finite_count()));
            }
            let now = AllocatorBytes::now(device);
            peak = peak.max(now);
            if done == cycle {
                first_cycle = now;
            }
        } else {
            headless.frame(&scene, &scene.camera).map_err(|e| format!("frame {frame}: {e}"))?;
        }
    }
    headless.finish().map_err(|e| e.to_string())?;
    let end = AllocatorBytes::now(device);
    drop(headless);
    let after_drop = AllocatorBytes::now(device);
    let run = LongRun {
        frames,
        recreations: done,
        seconds: start_time.elapsed().as_secs_f64(),
        start,
        first_cycle,
        peak,
        end,
        after_drop,
    };
    if done >= cycle
        && done.is_multiple_of(cycle)
        && (end.allocated > first_cycle.allocated || end.reserved > first_cycle.reserved)
    {
        return Err(format!("the allocator grew between the first cycle of sizes and the end: {run:?}"));
    }
    if after_drop.allocated > 0 {
        return Err(format!("{} bytes still allocated after the renderer was dropped: {run:?}", after_drop.allocated));
    }
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, the report loses a case, marks a failure as a pass, breaks its table on a `|`
    // in a message, or miscounts.
    #[test]
    fn report_lists_every_case_and_counts_failures() {
        let results = [
            CaseResult { name: "a", property: "p", outcome: Ok("1 px".into()), seconds: 0.5 },
            CaseResult { name: "b", property: "q", outcome: Err("max |Δ| 2".into()), seconds: 1.0 },
        ];
        let text = report("dev", &results);
        assert!(text.contains("| a | p | 1 px | pass | 0.50 s |"), "{text}");
        assert!(text.contains("| b | q | max \\|Δ\\| 2 | **FAIL** | 1.00 s |"), "{text}");
        assert!(text.contains("1 of 2 cases passed, 1 failed"), "{text}");
    }

    // If this fails, the degenerate-triangles case no longer adds what it claims: triangles of zero
    // area, or indices into the duplicated vertices, or it indexes out of range.
    #[test]
    fn degenerate_grid_adds_only_zero_area_triangles() {
        let clean = grid(8);
        let mesh = degenerate_grid();
        assert!(mesh.indices.iter().all(|&i| (i as usize) < mesh.positions.len()));
        let area = |t: &[u32]| {
            let [a, b, c] = [0, 1, 2].map(|k| mesh.positions[t[k] as usize]);
            (b - a).cross(c - a).length()
        };
        let tris: Vec<&[u32]> = mesh.indices.chunks_exact(3).collect();
        let (grid_part, extra) = tris.split_at(clean.triangle_count());
        assert!(extra.iter().all(|t| area(t) == 0.0), "an added triangle has area");
        assert!(grid_part.iter().all(|t| area(t) > 0.0));
        assert!(grid_part.iter().step_by(2).all(|t| t.iter().all(|&i| i as usize >= clean.positions.len())));
        assert_eq!(extra.len(), 315);
    }

    // If this fails, uniform scaling no longer keeps the light falloff relative to the scene, so the
    // scale case compares different scenes.
    #[test]
    fn scaled_keeps_attenuation_relative() {
        let scene = ground_scene(vec![lamp(LightKind::Point { position: Vec3::new(1.0, 2.0, 3.0) }, true)]);
        let s = 1e3;
        let big = scaled(&scene, s);
        let [a, b, c] = scene.lights[0].attenuation;
        let [a2, b2, c2] = big.lights[0].attenuation;
        let d = 2.5;
        let rel = |x: f32, y: f32| ((x - y) / y).abs();
        assert!(rel(a2 + b2 * d * s + c2 * (d * s).powi(2), a + b * d + c * d * d) < 1e-5);
        assert_eq!(big.camera.position, scene.camera.position * s);
    }

    // If this fails, `project` disagrees with the camera's convention (y down), and the
    // light-on-surface case looks for the brightest pixel in the wrong place.
    #[test]
    fn project_puts_the_target_at_the_centre_and_up_at_the_top() {
        let camera = Camera::default();
        let centre = project(&camera, 100, 50, camera.target).expect("in front");
        assert!(centre.distance(Vec2::new(50.0, 25.0)) < 1e-3, "{centre}");
        let above = project(&camera, 100, 50, camera.target + Vec3::Y * 0.1).expect("in front");
        assert!(above.y < centre.y);
    }

    // If this fails, a case was renamed to a name the tests cannot find, or two share one.
    #[test]
    fn case_names_are_unique_and_found() {
        let all = cases();
        for c in &all {
            assert!(case(c.name).is_some());
            assert_eq!(all.iter().filter(|d| d.name == c.name).count(), 1, "{}", c.name);
            assert!(c.width <= 128 && c.height <= 128, "{} is larger than 128×128", c.name);
        }
    }
}
