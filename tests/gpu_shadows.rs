//! Shadows (S7-S12) on the GPU against exact ray-cast visibility from the CPU reference, in
//! double precision. The GPU's per-pixel shadow fraction s~ comes from the renderer's debug
//! output (light `i`'s s~, s~_t instead of colour). ≤ 256×256, validation on.

mod common;

use ashlight::reference::visibility::Receiver;
use ashlight::reference::{Options, Reference, primary_ray};
use ashlight::render::headless::Headless;
use ashlight::render::shadow::ShadowPlan;
use ashlight::scene::{LightKind, Object, Scene, ShadingModel, ShadowFilter, primitives};
use common::*;
use glam::{DVec3, Mat4, Vec3};

const W: u32 = 192;
const H: u32 = 144;

struct Fractions {
    /// (s~, s~_t, inside the light's shadow frustum) per pixel.
    s: Vec<[f32; 3]>,
    plan: Option<ShadowPlan>,
}

fn gpu_fractions(gpu: &Gpu, scene: &Scene, light: u32) -> Fractions {
    let mut headless = Headless::new(&gpu.device, scene, W, H, 1).expect("renderer");
    headless.renderer.debug_shadow_fractions = if std::env::var_os("NODEBUG").is_some() { None } else { Some(light) };
    let image = headless.render(scene, &scene.camera).expect("render");
    let plan = headless.renderer.shadow_plan().cloned();
    drop(headless);
    gpu.assert_clean();
    Fractions { s: image.rgba.chunks(4).map(|p| [p[0], p[1], p[2]]).collect(), plan }
}

/// The reference's hit point and opaque-blocked fraction per pixel centre.
fn reference_fractions(r: &Reference, scene: &Scene, light: usize) -> (Vec<Option<DVec3>>, Vec<Option<f64>>) {
    let vis = r.shadow_image(light);
    let points = (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .map(|(x, y)| {
            let ray = primary_ray(&scene.camera, W, H, x, y, 0.5, 0.5);
            r.tracer.intersect(&ray, f64::INFINITY).map(|h| ray.origin + ray.dir * h.t)
        })
        .collect();
    (points, vis.into_iter().map(|v| v.map(|v| v.0)).collect())
}

/// Exact distance from `p` to the reference shadow edge along the segment to `q` (which has the
/// other classification), by bisection with exact ray-cast visibility on the ground.
fn edge_distance(r: &Reference, scene: &Scene, p: DVec3, q: DVec3) -> f64 {
    let occ = r.occluders();
    let light = &scene.lights[0];
    let shadowed = |x: DVec3| {
        let receiver = Receiver { position: x, object: 0, triangle: u32::MAX, transparent: false };
        occ.point_visibility(light, &receiver).blocked > 0.5
    };
    let class = shadowed(p);
    if shadowed(q) == class {
        return p.distance(q);
    }
    let (mut a, mut b) = (0.0f64, 1.0f64);
    for _ in 0..30 {
        let m = 0.5 * (a + b);
        if shadowed(p.lerp(q, m)) == class {
            a = m;
        } else {
            b = m;
        }
    }
    p.distance(q) * 0.5 * (a + b)
}

/// A ground plane and a unit cube standing on it (touching: the peter-panning case) or floating.
fn cube_scene(kind: LightKind, filter: ShadowFilter, floating: bool) -> Scene {
    let mut l = light(kind);
    l.cast_shadows = true;
    let mut scene = plane_scene(vec![l], ShadingModel::BlinnPhong);
    scene.meshes.push(primitives::build(primitives::Primitive::Cube));
    scene.materials.push(material("cube", Vec3::new(0.8, 0.6, 0.2), 1.0));
    let y = if floating { 1.0 } else { 0.5 };
    scene.objects.push(Object {
        name: "cube".into(),
        mesh: 1,
        transform: Mat4::from_translation(Vec3::new(0.0, y, 0.0)) * Mat4::from_rotation_y(0.4),
        material: 1,
        casts_shadows: true,
    });
    scene.shadows.filter = filter;
    scene.shadows.resolution = std::env::var("RES").ok().and_then(|r| r.parse().ok()).unwrap_or(1024);
    scene
}

/// Distance between two world points in shadow-map texels of the layer that covers `p` (for a
/// point light, the finest of the faces that contain it).
fn texel_distance(plan: &ShadowPlan, p: DVec3, q: DVec3) -> f64 {
    let texel = |layer: &ashlight::render::shadow::ShadowLayer, x: DVec3| {
        let c = layer.view.view_proj.as_dmat4() * x.extend(1.0);
        (c.truncate().truncate() / c.w * 0.5 + 0.5) * layer.size as f64
    };
    plan.layers
        .iter()
        .filter(|l| {
            let c = l.view.view_proj * p.as_vec3().extend(1.0);
            c.w > 0.0 && c.x.abs() <= c.w && c.y.abs() <= c.w
        })
        .map(|l| texel(l, p).distance(texel(l, q)))
        .fold(f64::INFINITY, f64::min)
}

struct EdgeReport {
    /// Misclassified pixels farther than `margin` texels from the true edge.
    wrong_far: usize,
    /// Largest distance (in texels) of a misclassified pixel from the true edge.
    worst_texels: f64,
    checked: usize,
}

/// Compare GPU classification (s~ > 0.5) with the reference on the plane's pixels.
fn classify(name: &str, scene: &Scene, fr: &Fractions, margin_texels: f64) -> EdgeReport {
    let plan = fr.plan.as_ref().expect("a shadow plan");
    let r = Reference::new(scene, Options { width: W, height: H, spp: 1, shadows: true, ..Options::default() });
    let (points, vis) = reference_fractions(&r, scene, 0);
    let idx = |x: i32, y: i32| (y as u32 * W + x as u32) as usize;
    let mut report = EdgeReport { wrong_far: 0, worst_texels: 0.0, checked: 0 };
    let mut picture = vec![DVec3::ZERO; (W * H) as usize];
    for y in 0..H as i32 {
        for x in 0..W as i32 {
            let i = idx(x, y);
            let (Some(p), Some(v)) = (points[i], vis[i]) else { continue };
            // Only the ground (y = 0): the cube's own faces are shadowed by the cube itself.
            if p.y.abs() > 1e-6 {
                continue;
            }
            report.checked += 1;
            let reference_shadowed = v > 0.5;
            let gpu_shadowed = fr.s[i][0] > 0.5;
            picture[i] = DVec3::new(fr.s[i][0] as f64, v, 0.2);
            if reference_shadowed == gpu_shadowed {
                continue;
            }
            // Distance to the nearest pixel on the ground with the other reference class.
            let mut nearest = f64::INFINITY;
            let mut nearest_q = p;
            for dy in -24..=24 {
                for dx in -24..=24 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= W as i32 || ny >= H as i32 {
                        continue;
                    }
                    let j = idx(nx, ny);
                    if let (Some(q), Some(w)) = (points[j], vis[j])
                        && q.y.abs() < 1e-6
                        && (w > 0.5) != reference_shadowed
                    {
                        if p.distance(q) < nearest {
                            nearest = p.distance(q);
                            nearest_q = q;
                        }
                    }
                }
            }
            // The true edge may be nearer in another direction (at a corner of the shadow):
            // search 64 directions on the ground within the pixel's distance to `nearest_q`.
            let mut texels = f64::INFINITY;
            if nearest.is_finite() {
                for k in 0..64 {
                    let a = k as f64 * std::f64::consts::TAU / 64.0;
                    let q = p + DVec3::new(a.cos(), 0.0, a.sin()) * nearest;
                    let t = edge_distance(&r, scene, p, q) / nearest;
                    if t < 0.999 {
                        texels = texels.min(texel_distance(plan, p, p.lerp(q, t)));
                    }
                }
                let t = edge_distance(&r, scene, p, nearest_q) / nearest;
                texels = texels.min(texel_distance(plan, p, p.lerp(nearest_q, t)));
            }
            report.worst_texels = report.worst_texels.max(texels);
            if texels > margin_texels {
                report.wrong_far += 1;
                picture[i] = DVec3::new(0.0, 0.0, 1.0);
                eprintln!(
                    "wrong at ({x}, {y}) p = {p:.3} gpu s = {:.3} ref = {v:.3} dist = {texels:.2} texels",
                    fr.s[i][0]
                );
            }
        }
    }
    if report.wrong_far > 0 {
        // actual: GPU s~ in red, reference in green, wrong pixels blue.
        write_failure_images(name, W, H, &picture, &vec![DVec3::ZERO; picture.len()]);
    }
    report
}

fn light_kinds() -> Vec<(&'static str, LightKind)> {
    vec![
        ("point", LightKind::Point { position: Vec3::new(0.8, 3.5, 0.6) }),
        (
            "spot",
            LightKind::Spot {
                position: Vec3::new(0.8, 3.5, 0.6),
                direction: Vec3::new(-0.25, -1.0, -0.2).normalize(),
                inner_deg: 35.0,
                outer_deg: 50.0,
            },
        ),
        ("directional", LightKind::Directional { direction: Vec3::new(-0.35, -1.0, -0.25).normalize() }),
    ]
}

// If this fails, shadows are in the wrong place for some light type (wrong light view, wrong
// lookup, wrong face): every pixel farther than the filter radius + 1 texels from the true edge
// must be classified as the ray cast says. With `hard`, every mismatch lies within 1 texel
// of the true edge, including at the contact
// line of a cube standing on the ground (no peter-panning).
#[test]
fn cube_shadow_matches_ray_cast_for_every_light_type() {
    let gpu = gpu();
    for (name, kind) in light_kinds() {
        for (filter, radius) in
            [(ShadowFilter::Hard, 0.0), (ShadowFilter::Pcf { size: 5 }, 2.0), (ShadowFilter::Poisson, 2.5)]
        {
            for floating in [false, true] {
                let scene = cube_scene(kind, filter, floating);
                let fr = gpu_fractions(&gpu, &scene, 0);
                let margin = radius + 1.0;
                let r = classify(&format!("shadow-{name}-{filter:?}-{floating}"), &scene, &fr, margin);
                eprintln!(
                    "  {name} {filter:?} floating={floating}: worst mismatch {:.2} texels from the edge, {} checked",
                    r.worst_texels, r.checked
                );
                assert!(r.checked > 5000, "{name}: too few ground pixels ({})", r.checked);
                assert_eq!(
                    r.wrong_far, 0,
                    "{name} {filter:?} floating={floating}: {} misclassified pixels beyond {margin} texels (worst {:.2})",
                    r.wrong_far, r.worst_texels
                );
                if filter == ShadowFilter::Hard {
                    assert!(
                        r.worst_texels <= 1.0,
                        "{name} hard floating={floating}: edge off by {:.2} texels",
                        r.worst_texels
                    );
                }
            }
        }
    }
}
