//! Shadows (S7-S12) on the GPU against exact ray-cast visibility from the CPU reference, in
//! double precision. The GPU's per-pixel shadow fraction s~ comes from the renderer's debug
//! output (light `i`'s s~, s~_t instead of colour). ≤ 256×256, validation on.

mod common;

use ashlight::reference::visibility::Receiver;
use ashlight::reference::{Options, Ray, Reference, primary_ray};
use ashlight::render::headless::{Headless, RenderedImage};
use ashlight::render::plan::Skips;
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
    gpu_fractions_with(gpu, scene, light, Skips::ALL)
}

fn gpu_fractions_with(gpu: &Gpu, scene: &Scene, light: u32, skips: Skips) -> Fractions {
    let fractions = if std::env::var_os("NODEBUG").is_some() { None } else { Some(light) };
    let (image, plan) = render_with(gpu, scene, skips, fractions);
    Fractions { s: image.rgba.chunks(4).map(|p| [p[0], p[1], p[2]]).collect(), plan }
}

/// One frame of `scene` at W×H, one sample, with `skips`: the image or, with `fractions`, that
/// light's shadow fractions (the debug output), and the shadow plan. Fails the test on any
/// validation message.
fn render_with(gpu: &Gpu, scene: &Scene, skips: Skips, fractions: Option<u32>) -> (RenderedImage, Option<ShadowPlan>) {
    let mut headless = Headless::new(&gpu.device, scene, W, H, 1).expect("renderer");
    headless.renderer.set_skips(skips).expect("skips");
    headless.renderer.debug_shadow_fractions = fractions;
    let image = headless.render(scene, &scene.camera).expect("render");
    let plan = headless.renderer.shadow_plan().cloned();
    drop(headless);
    gpu.assert_clean();
    (image, plan)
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
    /// Peter-panning: the largest distance (texels) from the true edge of a pixel the GPU calls
    /// lit and the ray cast shadowed, within 4 texels of the cube's footprint on the ground.
    gap_texels: f64,
    checked: usize,
}

/// Where the cube of `cube_scene` stands on the ground: the point of its footprint (a unit
/// square rotated by 0.4 about y) nearest `p`.
fn footprint_nearest(p: DVec3) -> DVec3 {
    let (s, c) = 0.4f64.sin_cos();
    // Into the cube's frame (rotation by -0.4 about y), clamp to the square, and back.
    let local = DVec3::new(c * p.x - s * p.z, 0.0, s * p.x + c * p.z);
    let q = DVec3::new(local.x.clamp(-0.5, 0.5), 0.0, local.z.clamp(-0.5, 0.5));
    DVec3::new(c * q.x + s * q.z, 0.0, -s * q.x + c * q.z)
}

/// Compare GPU classification (s~ > 0.5) with the reference on the plane's pixels.
fn classify(name: &str, scene: &Scene, fr: &Fractions, margin_texels: f64) -> EdgeReport {
    let plan = fr.plan.as_ref().expect("a shadow plan");
    let r = Reference::new(scene, Options { width: W, height: H, spp: 1, shadows: true, ..Options::default() });
    pin_shadow_plan(scene, plan, r.tracer.bounds().diagonal());
    let (points, vis) = reference_fractions(&r, scene, 0);
    let idx = |x: i32, y: i32| (y as u32 * W + x as u32) as usize;
    let mut report = EdgeReport { wrong_far: 0, worst_texels: 0.0, gap_texels: 0.0, checked: 0 };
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
                        && p.distance(q) < nearest
                    {
                        nearest = p.distance(q);
                        nearest_q = q;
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
            if reference_shadowed && texel_distance(plan, p, footprint_nearest(p)) <= 4.0 {
                report.gap_texels = report.gap_texels.max(texels);
            }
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
// must be classified as the ray cast says. With `hard`, every mismatch lies within 1 texel of
// the true edge. Standing on the ground, with every filter, the gap between the cube's base and
// its shadow (peter-panning) is at most 1.5 shadow texels, the limit.
#[test]
fn cube_shadow_matches_ray_cast_for_every_light_type() {
    let gpu = gpu();
    let filters = [
        (ShadowFilter::Hard, 0.0, true),
        (ShadowFilter::Pcf { size: 3 }, 1.0, false),
        (ShadowFilter::Pcf { size: 5 }, 2.0, true),
        (ShadowFilter::Pcf { size: 7 }, 3.0, false),
        (ShadowFilter::Poisson, 2.5, true),
        // The test light has radius 0: PCSS's kernel is then its minimum, about one texel.
        (ShadowFilter::Pcss, 1.0, false),
    ];
    for (name, kind) in light_kinds() {
        for (filter, radius, with_floating) in filters {
            for floating in [false, true] {
                if floating && !with_floating {
                    continue;
                }
                let scene = cube_scene(kind, filter, floating);
                let fr = gpu_fractions(&gpu, &scene, 0);
                let margin = radius + 1.0;
                if filter == ShadowFilter::Hard
                    && !floating
                    && let Some(plan) = &fr.plan
                {
                    let clamps: Vec<f32> = plan.layers.iter().map(|l| l.bias_clamp).collect();
                    eprintln!("  {name}: depth-bias clamp per layer {clamps:?}");
                }
                let r = classify(&format!("shadow-{name}-{filter:?}-{floating}"), &scene, &fr, margin);
                eprintln!(
                    "  {name} {filter:?} floating={floating}: worst mismatch {:.2} texels from the edge, \
                     contact gap {:.2} texels, {} checked",
                    r.worst_texels, r.gap_texels, r.checked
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
                if !floating {
                    assert!(
                        r.gap_texels <= 1.5,
                        "{name} {filter:?}: peter-panning, the shadow starts {:.2} texels from the cube's base",
                        r.gap_texels
                    );
                }
            }
        }
    }
}

// If these fail, the default bias leaves acne: a lone plane that shadows nothing but itself
// (drawn into its layer although it can shadow nothing: the `idle-planes` skip off),
// lit from 0° to 85° incidence in 5° steps, must have no pixel with any shadow (s~ > 0.02), with
// every filter, for a spot light and a directional light with one box and with four cascades
// (each cascade's bias is in its own texels). Three tests of two filters each, so that the
// sweep's 324 renders run on more than one test thread.
#[test]
fn no_acne_from_0_to_85_degrees_at_default_bias_hard_and_pcf3() {
    no_acne_with(&[ShadowFilter::Hard, ShadowFilter::Pcf { size: 3 }]);
}

#[test]
fn no_acne_from_0_to_85_degrees_at_default_bias_pcf5_and_pcf7() {
    no_acne_with(&[ShadowFilter::Pcf { size: 5 }, ShadowFilter::Pcf { size: 7 }]);
}

#[test]
fn no_acne_from_0_to_85_degrees_at_default_bias_poisson_and_pcss() {
    no_acne_with(&[ShadowFilter::Poisson, ShadowFilter::Pcss]);
}

fn no_acne_with(filters: &[ShadowFilter]) {
    let gpu = gpu();
    for &filter in filters {
        let worst = acne_sweep(&gpu, filter);
        let acne: usize = worst.iter().map(|w| w.1).sum();
        let max = worst.iter().map(|w| w.2).fold(0.0f32, f32::max);
        eprintln!("{filter:?}: {acne} acne pixels over every angle, max s~ {max}");
        eprintln!("  incidence°, acne pixels, max s~: {worst:?}");
        for (deg, n, m) in worst {
            assert_eq!(n, 0, "{filter:?} at {deg}°: {n} pixels with acne (max s~ {m})");
        }
    }
}

/// The acne sweep for one filter: (incidence°, acne pixels, max s~) per angle and light kind.
fn acne_sweep(gpu: &Gpu, filter: ShadowFilter) -> Vec<(u32, usize, f32)> {
    let mut worst = Vec::new();
    for step in 0..=17u32 {
        let theta = (step as f32 * 5.0).to_radians();
        let sun = LightKind::Directional { direction: Vec3::new(-theta.sin(), -theta.cos(), 0.0) };
        for (kind, cascades) in [
            (sun, 1),
            (sun, 4),
            (
                LightKind::Spot {
                    position: Vec3::new(4.0 * theta.sin(), 4.0 * theta.cos(), 0.0),
                    direction: Vec3::new(-theta.sin(), -theta.cos(), 0.0),
                    inner_deg: 50.0,
                    outer_deg: 60.0,
                },
                1,
            ),
        ] {
            let mut l = light(kind);
            l.cast_shadows = true;
            let mut scene = plane_scene(vec![l], ShadingModel::BlinnPhong);
            scene.shadows.filter = filter;
            scene.shadows.cascades = Some(cascades);
            // The plane drawn into its own layer: left out (nothing lies past it, `idle-planes`),
            // it could not show acne whatever the bias, and this test is of the bias.
            let fr = gpu_fractions_with(gpu, &scene, 0, Skips::ALL.without("idle-planes").expect("a skip"));
            assert!(fr.plan.is_some(), "the plane casts onto itself, so it has a shadow layer");
            // Positive control: "no acne" means nothing unless the lookup ran, inside the light's
            // frustum, on most of the plane in view.
            let inside = fr.s.iter().filter(|s| s[2] > 0.5).count();
            assert!(
                inside * 4 > fr.s.len(),
                "{filter:?} at {}°: only {inside} of {} pixels inside the light's frustum",
                step * 5,
                fr.s.len()
            );
            // A NaN s~ compares false with everything: count it as acne, not as lit.
            let acne = fr.s.iter().filter(|s| s[2] > 0.5 && (s[0] > 0.02 || s[0].is_nan())).count();
            let nan = fr.s.iter().filter(|s| s.iter().any(|v| v.is_nan())).count();
            assert_eq!(nan, 0, "{filter:?} at {}°: NaN shadow fractions", step * 5);
            let max = fr.s.iter().map(|s| s[0]).fold(0.0f32, f32::max);
            worst.push((step * 5, acne, max));
        }
    }
    worst
}

// If this fails, a point light's cube faces leave a seam, gap or double shadow: a ring of
// casters around the light, straddling the face boundaries, must shadow the ground exactly as
// the ray cast says away from the true edges.
#[test]
fn point_light_faces_have_no_seams() {
    let gpu = gpu();
    let mut l = light(LightKind::Point { position: Vec3::new(0.0, 1.2, 0.0) });
    l.cast_shadows = true;
    let mut scene = plane_scene(vec![l], ShadingModel::BlinnPhong);
    scene.camera.position = Vec3::new(0.3, 9.0, 4.0);
    scene.meshes.push(primitives::build(primitives::Primitive::Cube));
    scene.materials.push(material("caster", Vec3::splat(0.7), 1.0));
    for k in 0..12 {
        // Every 30°: on the ±X/±Z face boundaries (45°) and across them.
        let a = (k as f32 * 30.0 + 15.0).to_radians();
        scene.objects.push(Object {
            name: format!("ring {k}"),
            mesh: 1,
            transform: Mat4::from_translation(Vec3::new(1.3 * a.cos(), 0.9, 1.3 * a.sin()))
                * Mat4::from_rotation_y(-a)
                * Mat4::from_scale(Vec3::new(0.15, 0.5, 0.35)),
            material: 1,
            casts_shadows: true,
        });
    }
    for filter in [ShadowFilter::Hard, ShadowFilter::Pcf { size: 3 }] {
        scene.shadows.filter = filter;
        let fr = gpu_fractions(&gpu, &scene, 0);
        let margin = if filter == ShadowFilter::Hard { 1.0 } else { 2.0 };
        let r = classify(&format!("ring-{filter:?}"), &scene, &fr, margin);
        assert!(r.checked > 5000);
        assert_eq!(
            r.wrong_far, 0,
            "{filter:?}: {} misclassified pixels (worst {:.2} texels)",
            r.wrong_far, r.worst_texels
        );
    }
}

// If this fails, something outside a light's shadow frustum is shadowed (S12): a receiver outside
// a spot light's cone, or beyond a point light's far plane (its range), must read as lit.
#[test]
fn outside_the_frustum_and_beyond_far_is_lit() {
    let gpu = gpu();
    // A narrow spot pointing straight down; an occluder beside the cone, between the light and
    // ground that the cone does not reach.
    let mut spot = light(LightKind::Spot {
        position: Vec3::new(0.0, 3.0, 0.0),
        direction: Vec3::NEG_Y,
        inner_deg: 10.0,
        outer_deg: 15.0,
    });
    spot.cast_shadows = true;
    let mut scene = cube_scene(spot.kind, ShadowFilter::Poisson, true);
    scene.lights = vec![spot];
    scene.objects[1].transform = Mat4::from_translation(Vec3::new(1.2, 2.0, 0.0)) * Mat4::from_scale(Vec3::splat(0.5));
    let fr = gpu_fractions(&gpu, &scene, 0);
    let shadowed = fr.s.iter().filter(|s| s[0] > 0.0).count();
    assert_eq!(shadowed, 0, "{shadowed} pixels shadowed by a caster outside the spot's cone");
    // Positive control: the same caster inside the cone shadows the ground.
    let mut inside = scene.clone();
    inside.objects[1].transform = Mat4::from_translation(Vec3::new(0.0, 2.0, 0.0)) * Mat4::from_scale(Vec3::splat(0.3));
    let fr = gpu_fractions(&gpu, &inside, 0);
    let shadowed = fr.s.iter().filter(|s| s[0] > 0.5).count();
    assert!(shadowed > 200, "control: a caster inside the cone must shadow the ground ({shadowed} pixels)");

    // A point light with a short range: ground beyond it is outside the far plane.
    let mut point = light(LightKind::Point { position: Vec3::new(0.0, 0.6, 0.0) });
    point.attenuation = [1.0, 0.0, 2000.0];
    point.cast_shadows = true;
    let range = ashlight::render::light_views::light_range(&point);
    let mut scene = cube_scene(point.kind, ShadowFilter::Hard, true);
    scene.lights = vec![point];
    scene.objects[1].transform = Mat4::from_translation(Vec3::new(0.3, 0.35, 0.0)) * Mat4::from_scale(Vec3::splat(0.2));
    let fr = gpu_fractions(&gpu, &scene, 0);
    let r = Reference::new(&scene, Options { width: W, height: H, spp: 1, shadows: true, ..Options::default() });
    let (points, vis) = reference_fractions(&r, &scene, 0);
    let (mut beyond, mut within_shadowed, mut within_agree) = (0, 0, 0);
    for (i, p) in points.iter().enumerate() {
        let Some(p) = p else { continue };
        // The far plane of a cube face is perpendicular to its axis: the major component.
        let axis = (*p - DVec3::new(0.0, 0.6, 0.0)).abs().max_element();
        if axis > range as f64 * 1.01 {
            beyond += 1;
            assert_eq!(fr.s[i][0], 0.0, "shadowed beyond the far plane at {p}");
        } else if (*p - DVec3::new(0.0, 0.6, 0.0)).length() < range as f64 * 0.9
            && p.y.abs() < 1e-6
            && vis[i].is_some_and(|v| v > 0.5)
        {
            // Within the range as the shader measures it (the distance: beyond it the light adds
            // only ambient, and no lookup is made).
            within_shadowed += 1;
            within_agree += usize::from(fr.s[i][0] > 0.5);
        }
    }
    assert!(beyond > 1000, "the test must see ground beyond the range ({beyond} pixels, range {range})");
    // Positive control: inside the range the caster's shadow is there, where the ray cast puts it
    // (edge pixels aside: 90 %; measured: 42 pixels at 192×144, all agreeing).
    eprintln!(
        "beyond the range: {beyond} pixels; within: {within_agree} of {within_shadowed} ray-cast shadowed pixels shadowed"
    );
    assert!(within_shadowed > 30, "control: the caster must shadow ground within range ({within_shadowed} pixels)");
    assert!(
        within_agree * 10 >= within_shadowed * 9,
        "control: only {within_agree} of {within_shadowed} shadowed ground pixels within range are shadowed on the GPU"
    );
}

/// A white ground under one light, with transparent quads (colour, alpha, height) above it.
fn coloured_scene(panes: &[(Vec3, f32, f32)], filter: ShadowFilter) -> Scene {
    let mut l = light(LightKind::Point { position: Vec3::new(-1.5, 4.0, -0.5) });
    l.cast_shadows = true;
    let mut scene = plane_scene(vec![l], ShadingModel::BlinnPhong);
    scene.materials[0] = material("white", Vec3::ONE, 1.0);
    scene.camera.position = Vec3::new(0.5, 5.0, 5.5);
    scene.camera.target = Vec3::new(0.8, 0.0, 0.4);
    for (k, &(colour, alpha, height)) in panes.iter().enumerate() {
        scene.materials.push(material(&format!("pane {k}"), colour, alpha));
        scene.objects.push(Object {
            name: format!("pane {k}"),
            mesh: 0,
            transform: Mat4::from_translation(Vec3::new(-0.6, height, -0.2))
                * Mat4::from_rotation_y(0.3 + 0.4 * k as f32)
                * Mat4::from_scale(Vec3::new(1.2, 1.0, 1.2)),
            material: k + 1,
            casts_shadows: true,
        });
    }
    scene.shadows.filter = filter;
    scene.shadows.resolution = 512;
    scene
}

// If this fails, light through transparent objects is not S9's: on a white plane in the shadow
// of one red α = 0.2 pane, and of a red and a green pane in a row, the GPU colour must match the
// reference (which composes S9 along each shadow ray in double precision) within 2/255 at every
// ground pixel away from the shadow's edge and not seen through a pane.
#[test]
fn coloured_shadows_match_s9() {
    let gpu = gpu();
    for (name, panes) in [
        ("one red pane", vec![(Vec3::new(1.0, 0.0, 0.0), 0.2, 1.0)]),
        ("red then green", vec![(Vec3::new(1.0, 0.0, 0.0), 0.2, 1.6), (Vec3::new(0.0, 1.0, 0.0), 0.5, 1.0)]),
    ] {
        let scene = coloured_scene(&panes, ShadowFilter::Hard);
        let image = gpu.render(&scene, W, H, 1);
        let fr = gpu_fractions(&gpu, &scene, 0);
        let reference = ashlight::reference::render(
            &scene,
            &Options { width: W, height: H, spp: 1, shadows: true, ..Options::default() },
        );
        let r = Reference::new(&scene, Options { width: W, height: H, spp: 1, shadows: true, ..Options::default() });
        let shadow = r.shadow_image(0);
        let mut tinted = 0;
        let mut checked = 0;
        let mut bad = 0;
        let mut worst = 0.0f64;
        for y in 2..H - 2 {
            for x in 2..W - 2 {
                let i = (y * W + x) as usize;
                // Ground seen directly (the reference's nearest object is the ground, object 0).
                if reference.hit_object[i] != Some(0) {
                    continue;
                }
                // Away from the transparent shadow's edge: the whole 5×5 neighbourhood agrees.
                let class = |j: usize| shadow[j].map(|v| v.1);
                let c = class(i);
                let uniform = (-2i32..=2).all(|dy| {
                    (-2i32..=2).all(|dx| class(((y as i32 + dy) as u32 * W + (x as i32 + dx) as u32) as usize) == c)
                });
                if !uniform || fr.s[i][0] != 0.0 {
                    continue;
                }
                if c == Some(true) {
                    tinted += 1;
                }
                checked += 1;
                let a = rgb(&image, x, y);
                let e = reference.pixels[i];
                let diff = (0..3).map(|k| (to_srgb8(a[k]) - to_srgb8(e[k])).abs()).fold(0.0, f64::max);
                worst = worst.max(diff);
                if diff > 2.0 {
                    bad += 1;
                }
            }
        }
        assert!(tinted > 300, "{name}: the pane's shadow must be in view ({tinted} pixels)");
        // One pane: none (docs/ACCURACY.md's 0 of 25,372). Two panes: isolated pixels whose
        // shadow ray runs exactly along a pane's shared triangle edge (where rasteriser and
        // ray-cast tie-breaking differ) are allowed, at most 1 in 500.
        let allowed = if panes.len() == 1 { 0 } else { checked / 500 };
        assert!(bad <= allowed, "{name}: {bad} of {checked} pixels off by more than 2/255 (worst {worst}/255)");
        eprintln!("{name}: {bad} of {checked} pixels off by more than 2/255 ({tinted} in coloured shadow)");
    }
}

// If this fails, a transparent surface does not receive the transparent shadows of what lies
// between it and the light (S9), or tints itself: a green pane under a red one, over a black
// floor (so a pane pixel is the pane's own shading), must match the reference (which composes
// every other transparent object along the shadow ray and ignores the receiver's own) within
// 2/255 on the green pane away from the red shadow's edge, both inside that shadow and out. The
// control shows the check can fail: the reference with the red pane casting nothing differs
// by more than 2/255 on most of the pane's pixels inside the red shadow.
#[test]
fn transparent_receivers_take_the_tint_of_panes_before_them() {
    let gpu = gpu();
    let panes = [(Vec3::new(1.0, 0.0, 0.0), 0.4, 1.6), (Vec3::new(0.0, 1.0, 0.0), 0.5, 1.0)];
    let mut scene = coloured_scene(&panes, ShadowFilter::Hard);
    scene.materials[0] = ashlight::scene::Material {
        specular: ashlight::scene::ColourSource::Constant(Vec3::ZERO),
        ..material("black", Vec3::ZERO, 1.0)
    };
    let (red, green) = (1u32, 2u32);
    // Both panes larger than coloured_scene's, and part of the green one outside the red one's shadow.
    for k in [red, green] {
        let o = &mut scene.objects[k as usize];
        o.transform *= Mat4::from_scale(Vec3::splat(1.6));
    }
    scene.objects[red as usize].transform =
        Mat4::from_translation(Vec3::new(0.45, 0.0, 0.0)) * scene.objects[red as usize].transform;
    let image = gpu.render(&scene, W, H, 1);
    let options = Options { width: W, height: H, spp: 1, shadows: true, ..Options::default() };
    let reference = ashlight::reference::render(&scene, &options);
    let mut untinted = scene.clone();
    untinted.objects[red as usize].casts_shadows = false;
    let control = ashlight::reference::render(&untinted, &options);
    let r = Reference::new(&scene, options);
    let light = match scene.lights[0].kind {
        LightKind::Point { position } => position.as_dvec3(),
        _ => unreachable!("coloured_scene has a point light"),
    };
    // Per pixel: None where the camera's first hit is not the green pane, else whether the
    // shadow ray from that point to the light crosses the red pane.
    let class: Vec<Option<bool>> = (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .map(|(x, y)| {
            let ray = primary_ray(&scene.camera, W, H, x, y, 0.5, 0.5);
            let hit = r.tracer.intersect(&ray, f64::INFINITY).filter(|h| h.object == green)?;
            let p = ray.at(hit.t);
            let to_light = Ray::new(p, light - p);
            Some(r.tracer.intersect_filtered(&to_light, 1.0, |h| h.object == red).is_some())
        })
        .collect();
    let (mut tinted, mut clear, mut bad, mut discriminated, mut worst) = (0, 0, 0, 0, 0.0f64);
    for y in 2..H - 2 {
        for x in 2..W - 2 {
            let i = (y * W + x) as usize;
            let Some(c) = class[i] else { continue };
            let uniform = (-2i32..=2).all(|dy| {
                (-2i32..=2).all(|dx| class[((y as i32 + dy) as u32 * W + (x as i32 + dx) as u32) as usize] == Some(c))
            });
            if !uniform {
                continue;
            }
            let a = rgb(&image, x, y);
            let srgb_diff = |e: DVec3| (0..3).map(|k| (to_srgb8(a[k]) - to_srgb8(e[k])).abs()).fold(0.0, f64::max);
            let diff = srgb_diff(reference.pixels[i]);
            worst = worst.max(diff);
            bad += usize::from(diff > 2.0);
            if c {
                tinted += 1;
                discriminated += usize::from(srgb_diff(control.pixels[i]) > 2.0);
            } else {
                clear += 1;
            }
        }
    }
    gpu.assert_clean();
    eprintln!(
        "green pane: {tinted} pixels under the red pane, {clear} not; {bad} off by more than 2/255 (worst {worst}/255); control differs on {discriminated}"
    );
    assert!(tinted > 60 && clear > 60, "both parts of the green pane must be in view ({tinted}, {clear})");
    assert!(
        discriminated * 10 >= tinted * 9,
        "control: the red tint must show on the pane ({discriminated} of {tinted})"
    );
    // As coloured_shadows_match_s9 with two panes: rasteriser and ray-cast ties along a
    // triangle edge, at most 1 in 500.
    assert!(
        bad <= (tinted + clear) / 500,
        "{bad} of {} pane pixels off by more than 2/255 (worst {worst}/255)",
        tinted + clear
    );
}

// If this fails, transparent receivers break on the edge cases: two panes crossing
// through each other, a pane touching another edge to edge, and a pane edge-on to the light (its
// plane through the light). Each must render finite, validation-clean and near the reference
// (FLIP mean at most 0.03 at 192×144; measured 0.0193 crossing, the approximate case: ordered by
// centres, where the pair crosses the first misses the other's tint; 0.0070 touching; 0.0055
// edge-on), the crossing and touching pairs with a receiver layer.
#[test]
fn transparent_receivers_edge_cases() {
    use ashlight::bench::metrics::compare;
    let gpu = gpu();
    let red = (Vec3::new(1.0, 0.0, 0.0), 0.4, 1.2);
    let green = (Vec3::new(0.0, 1.0, 0.0), 0.5, 1.2);
    let quad = |t: Vec3, r: Mat4| Mat4::from_translation(t) * r * Mat4::from_scale(Vec3::new(1.2, 1.0, 1.2));
    let cases: [(&str, [Mat4; 2], bool); 3] = [
        (
            "crossing",
            [
                quad(Vec3::new(-0.6, 1.2, -0.2), Mat4::IDENTITY),
                quad(Vec3::new(-0.6, 1.2, -0.2), Mat4::from_rotation_x(0.6)),
            ],
            true,
        ),
        (
            "touching",
            [quad(Vec3::new(-0.6, 1.2, -0.2), Mat4::IDENTITY), quad(Vec3::new(0.6, 1.0, -0.2), Mat4::IDENTITY)],
            true,
        ),
        // The light is at (-1.5, 4, -0.5): the plane x = -1.5 holds it.
        (
            "edge-on",
            [
                quad(Vec3::new(-1.5, 1.5, -0.5), Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2)),
                quad(Vec3::new(0.4, 0.8, 0.3), Mat4::IDENTITY),
            ],
            false,
        ),
    ];
    for (name, transforms, receivers) in cases {
        let mut scene = coloured_scene(&[red, green], ShadowFilter::Pcf { size: 3 });
        for (k, t) in transforms.into_iter().enumerate() {
            scene.objects[k + 1].transform = t;
        }
        let plan = ashlight::render::shadow::plan(&scene);
        let has = plan.layers.iter().any(|l| !l.receivers.is_empty());
        if receivers {
            assert!(has, "{name}: one pane lies behind the other from the light: a receiver layer");
        }
        let image = gpu.render(&scene, W, H, 4);
        gpu.assert_clean();
        assert!(image.rgba.iter().all(|v| v.is_finite()), "{name}: non-finite pixels");
        let options = Options { width: W, height: H, spp: 4, shadows: true, ..Options::default() };
        let reference = ashlight::reference::render(&scene, &options).to_rgba_f32();
        let m = compare(&image.rgba, &reference, W, H, None).expect("metrics");
        eprintln!("{name}: FLIP mean {:.5}, receiver layers {has}", m.flip_mean);
        assert!(m.flip_mean <= 0.03, "{name}: FLIP mean {:.5}", m.flip_mean);
    }
}

// If this fails, a wide spot cone loses its shadows towards the cone's edge: a spot 3 m above a
// floor with an 85° outer cone (tests/data/wide-spot.toml, 32 posts out to 12 m, the default
// PCF 5 at 1024²) must be rendered as six cube faces, and leave at most 4 % of the reference's
// fully shadowed floor pixels lit (measured 2.2 % at 256×144; the one 170° frustum it had before
// left 8.5 %, its texels 131× wider at the cone's edge than on its axis), with no more acne.
#[test]
fn wide_spot_cones_keep_their_shadows_to_the_edge() {
    use ashlight::bench::visibility::{gpu_visibility, reference_visibility, visibility_errors};
    let gpu = gpu();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/wide-spot.toml");
    let scene = ashlight::scene::description::load_scene_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let plan = ashlight::render::shadow::plan(&scene);
    assert_eq!(plan.layers.len(), 6, "an 85° spot is rendered as six cube faces");
    let (w, h) = (256, 144);
    let reference = reference_visibility(&scene, w, h, 0, 64).expect("reference visibility");
    let image = gpu_visibility(&gpu.device, &scene, w, h, 0).expect("GPU visibility");
    gpu.assert_clean();
    let e = visibility_errors(&image, &reference).expect("errors");
    let leak = e.wrongly_lit as f64 / e.shadowed_pixels.max(1) as f64;
    let acne = e.wrongly_shadowed as f64 / e.lit_pixels.max(1) as f64;
    eprintln!(
        "wide spot: leaking {:.2} % of {} fully shadowed, acne {:.3} % of {} fully lit",
        100.0 * leak,
        e.shadowed_pixels,
        100.0 * acne,
        e.lit_pixels
    );
    assert!(e.shadowed_pixels > 1000, "the posts' shadows must be in view ({})", e.shadowed_pixels);
    assert!(leak <= 0.04, "{:.2} % of the fully shadowed pixels are lit", 100.0 * leak);
    assert!(acne <= 0.001, "{:.3} % of the fully lit pixels are shadowed", 100.0 * acne);
}

/// S10's mix checked pixel by pixel against the GPU's own s~ and s~_t: at every pixel of the
/// ground (object 0, white) where the GPU has s~_t in (0.02, 0.98) and, with `opaque`, s~ too,
/// the colour against s~·reduce·amb + (1−s~)(1−s~_t)·full + (1−s~)·s~_t·full|light_o for light 0
/// through one pane of opacity `alpha` and colour `c_t`. Returns (pixels checked, pixels over
/// 2/255, the largest difference in 8-bit steps).
fn s10_mix_errors(gpu: &Gpu, scene: &Scene, (alpha, c_t): (f64, DVec3), opaque: bool) -> (usize, usize, f64) {
    let image = gpu.render(scene, W, H, 1);
    let fr = gpu_fractions(gpu, scene, 0);
    let reference = ashlight::reference::render(
        scene,
        &Options { width: W, height: H, spp: 1, shadows: false, ..Options::default() },
    );
    let r = Reference::new(scene, Options { width: W, height: H, spp: 1, ..Options::default() });
    let l = &scene.lights[0];
    let eye = scene.camera.position.as_dvec3();
    let (a, b) = ((1.0 - alpha) * (1.0 - alpha), c_t * alpha * (1.0 - alpha));
    let (mut mixed, mut bad, mut worst) = (0, 0, 0.0f64);
    for y in 0..H {
        for x in 0..W {
            let i = (y * W + x) as usize;
            if reference.hit_object[i] != Some(0) {
                continue;
            }
            let [s, st, inside] = fr.s[i];
            let partial = |v: f32| v > 0.02 && v < 0.98;
            if inside < 0.5 || !partial(st) || (opaque && !partial(s)) {
                continue;
            }
            mixed += 1;
            let ray = primary_ray(&scene.camera, W, H, x, y, 0.5, 0.5);
            let Some(hit) = r.tracer.intersect(&ray, f64::INFINITY) else { continue };
            let p = ray.origin + ray.dir * hit.t;
            let (kd, ks) = (DVec3::ONE, DVec3::ONE);
            let full = s1(l, p, eye, kd, ks, 32.0, true);
            let through = s1_through(l, a, b, p, eye, kd, ks, 32.0, true);
            let amb = l.ambient.as_dvec3() * l.k_ambient as f64 * kd;
            let (s, st) = (s as f64, st as f64);
            let expected = s * 0.5 * amb + (1.0 - s) * (1.0 - st) * full + (1.0 - s) * st * through;
            let got = rgb(&image, x, y);
            let diff = (0..3).map(|k| (to_srgb8(got[k]) - to_srgb8(expected[k])).abs()).fold(0.0, f64::max);
            worst = worst.max(diff);
            if diff > 2.0 {
                bad += 1;
            }
        }
    }
    (mixed, bad, worst)
}

// If this fails, S10's three-region mix is wrong: where an opaque shadow's penumbra crosses a
// transparent shadow's penumbra, the colour must be s~·reduce·amb + (1−s~)(1−s~_t)·full +
// (1−s~)·s~_t·full|light_o, computed on the CPU from the GPU's own s~ and s~_t, within 2/255.
#[test]
fn three_region_mix_matches_s10() {
    let gpu = gpu();
    let mut scene = coloured_scene(&[(Vec3::new(1.0, 0.0, 0.0), 0.2, 1.0)], ShadowFilter::Pcf { size: 7 });
    // An opaque bar whose shadow crosses the pane's shadow.
    scene.meshes.push(primitives::build(primitives::Primitive::Cube));
    scene.materials.push(material("bar", Vec3::splat(0.6), 1.0));
    scene.objects.push(Object {
        name: "bar".into(),
        mesh: 1,
        transform: Mat4::from_translation(Vec3::new(-0.2, 1.3, -0.2)) * Mat4::from_scale(Vec3::new(0.2, 0.05, 2.0)),
        material: 2,
        casts_shadows: true,
    });
    scene.shadows.resolution = 128;
    let (mixed, bad, worst) = s10_mix_errors(&gpu, &scene, (0.2, DVec3::new(1.0, 0.0, 0.0)), true);
    assert!(mixed > 20, "the two penumbrae must cross in view ({mixed} pixels)");
    assert_eq!(bad, 0, "{bad} of {mixed} mixed pixels off by more than 2/255 (worst {worst}/255)");
}

// If this fails, a transparent shadow's penumbra loses S10 where the receiver crosses the
// caster: a pane tilted through the floor, PCF 7 on a 128² map (so the kernel spans the line
// where the floor passes from in front of the pane to behind it, and taps there have texels on
// both sides), must give (1−s~_t)·full + s~_t·full|light_o from the GPU's own s~_t within 2/255 at
// every floor pixel of its penumbra. A sum that counted a tap's whole transmittance wherever some
// texel of it compared shadowed was off there by up to 1/s~_t.
#[test]
fn transparent_penumbra_follows_s10_where_a_pane_meets_the_floor() {
    let gpu = gpu();
    let mut scene = coloured_scene(&[(Vec3::new(1.0, 0.0, 0.0), 0.2, 1.0)], ShadowFilter::Pcf { size: 7 });
    // Edges at heights -0.38 and 0.98: the floor crosses the pane 0.28 m from its low edge.
    scene.objects[1].transform = Mat4::from_translation(Vec3::new(-0.6, 0.3, -0.2))
        * Mat4::from_rotation_z(0.5)
        * Mat4::from_scale(Vec3::new(1.6, 1.0, 1.6));
    scene.shadows.resolution = 128;
    let (mixed, bad, worst) = s10_mix_errors(&gpu, &scene, (0.2, DVec3::new(1.0, 0.0, 0.0)), false);
    eprintln!("{mixed} penumbra pixels, {bad} over 2/255, worst {worst}/255");
    assert!(mixed > 20, "the pane's penumbra must be in view ({mixed} pixels)");
    assert_eq!(bad, 0, "{bad} of {mixed} penumbra pixels off by more than 2/255 (worst {worst}/255)");
}

// If this fails, a transparent caster tints what lies between it and the light: an opaque cube
// floating above the low side of a tilted red pane, under the light, must render as it does
// with the pane casting nothing (within 1/255 at every inner pixel of the cube: its 3×3
// neighbourhood all cube), although the pane's high side is nearer the light than the cube's top
// (so the cube's lookups read the transparent layer) and the pane's texels lie under the whole
// of the cube's filter footprint there. Paired
// PCF taps (the default) and the grid alike. The control shows the pane's shadow is in view: the
// floor under it is darker by more than 2/255 at 500 or more pixels.
#[test]
fn a_receiver_nearer_the_light_than_a_pane_takes_no_tint() {
    let gpu = gpu();
    let mut scene = coloured_scene(&[(Vec3::new(1.0, 0.0, 0.0), 0.2, 1.0)], ShadowFilter::Pcf { size: 5 });
    // Edges at heights 0.28 and 1.72: the light (at 4 m) is 2.3 m above the high one.
    scene.objects[1].transform = Mat4::from_translation(Vec3::new(-0.6, 1.0, -0.2))
        * Mat4::from_rotation_z(0.8)
        * Mat4::from_scale(Vec3::new(2.0, 1.0, 2.0));
    scene.meshes.push(primitives::build(primitives::Primitive::Cube));
    scene.materials.push(material("cube", Vec3::splat(0.6), 1.0));
    let cube = scene.objects.len() as u32;
    // 2.8 m below the light at its top (the point light's face towards -y measures depth along
    // y), 0.3 m above the pane under it.
    scene.objects.push(Object {
        name: "cube".into(),
        mesh: 1,
        transform: Mat4::from_translation(Vec3::new(-1.1, 1.0, -0.2)) * Mat4::from_scale(Vec3::splat(0.45)),
        material: 2,
        casts_shadows: true,
    });
    // The premise: the cube's bottom corners all above the pane's plane, and the pane's high
    // edge above the cube's top.
    let (pane, box_) = (scene.objects[1].transform, scene.objects[cube as usize].transform);
    let corners = [(-0.5f32, -0.5f32), (-0.5, 0.5), (0.5, -0.5), (0.5, 0.5)];
    let above = corners
        .iter()
        .all(|&(x, z)| pane.inverse().transform_point3(box_.transform_point3(Vec3::new(x, -0.5, z))).y > 0.0);
    let (pane_top, cube_top) = (pane.transform_point3(Vec3::X * 0.5).y, box_.transform_point3(Vec3::Y * 0.5).y);
    assert!(
        above && pane_top > cube_top + 0.3,
        "cube above the pane: {above}; pane top {pane_top}, cube top {cube_top}"
    );
    let mut untinted = scene.clone();
    untinted.objects[1].casts_shadows = false;
    let options = Options { width: W, height: H, spp: 1, shadows: false, ..Options::default() };
    let hits = ashlight::reference::render(&scene, &options).hit_object;
    // Pixels whose 3×3 neighbourhood is the cube, away from its outline.
    let inner = |x: u32, y: u32| {
        (x.max(1) - 1..=(x + 1).min(W - 1))
            .all(|i| (y.max(1) - 1..=(y + 1).min(H - 1)).all(|j| hits[(j * W + i) as usize] == Some(cube)))
    };
    for (name, skips) in [("paired", Skips::ALL), ("grid", Skips::ALL.without("pcf-taps").expect("a skip"))] {
        let (tinted, plain) = (render_with(&gpu, &scene, skips, None).0, render_with(&gpu, &untinted, skips, None).0);
        let (mut cube_pixels, mut worst, mut darker) = (0, 0.0f64, 0);
        for y in 0..H {
            for x in 0..W {
                let (a, b) = (rgb(&tinted, x, y), rgb(&plain, x, y));
                let diff = (0..3).map(|k| (to_srgb8(a[k]) - to_srgb8(b[k])).abs()).fold(0.0, f64::max);
                if hits[(y * W + x) as usize] == Some(0) && to_srgb8(b[1]) - to_srgb8(a[1]) > 2.0 {
                    darker += 1;
                }
                if inner(x, y) {
                    cube_pixels += 1;
                    worst = worst.max(diff);
                }
            }
        }
        eprintln!("{name}: {cube_pixels} cube pixels, worst {worst}/255; {darker} floor pixels in the pane's shadow");
        assert!(darker >= 500, "{name}: control: the pane's shadow must be in view ({darker} pixels)");
        assert!(cube_pixels > 100, "{name}: the cube must be in view ({cube_pixels} pixels)");
        assert!(worst <= 1.0, "{name}: the cube is tinted by the pane below it ({worst}/255)");
    }
}

// If this fails, shadow machinery changes a scene that casts no shadow (S21): with every light's
// cast_shadows off, or with no object casting, no shadow array exists and the image equals the
// render with both off. Each route is checked against the other's switch, and the render with
// both off must differ from the shadowed one, so a switch that is ignored cannot pass.
#[test]
fn no_shadow_work_changes_nothing() {
    let gpu = gpu();
    let shadowed = cube_scene(LightKind::Point { position: Vec3::new(0.8, 3.5, 0.6) }, ShadowFilter::Poisson, true);
    let mut off = shadowed.clone();
    off.lights[0].cast_shadows = false;
    let mut no_casters = shadowed.clone();
    no_casters.objects.iter_mut().for_each(|o| o.casts_shadows = false);
    let mut baseline = off.clone();
    baseline.objects.iter_mut().for_each(|o| o.casts_shadows = false);
    let base = gpu.render(&baseline, W, H, 4);
    let with_shadow = gpu.render(&shadowed, W, H, 4);
    let darker = base.rgba.chunks(4).zip(with_shadow.rgba.chunks(4)).filter(|(b, s)| b[0] - s[0] > 0.02).count();
    assert!(darker > 500, "control: the shadowed render must darken the ground ({darker} pixels)");
    for (name, scene) in [("cast_shadows = false", &off), ("no casters", &no_casters)] {
        let mut h = Headless::new(&gpu.device, scene, W, H, 4).expect("renderer");
        assert!(h.renderer.shadow_plan().is_none(), "{name}: a shadow array exists");
        assert!(!h.renderer.features.shadows, "{name}: the shadow shader variant is used");
        let a = h.render(scene, &scene.camera).expect("render");
        drop(h);
        gpu.assert_clean();
        assert!(a.rgba == base.rgba, "{name}: the image differs from the render with no shadow anywhere");
    }
}

/// Light 0's shadow fractions (rgba per pixel) with every skip on and with `skip` off, and how
/// many values differ between the two.
fn fractions_with_and_without(gpu: &Gpu, scene: &Scene, skip: &str) -> ([Vec<f32>; 2], usize) {
    let render = |skips: Skips| render_with(gpu, scene, skips, Some(0)).0.rgba;
    let fractions = [render(Skips::ALL), render(Skips::ALL.without(skip).expect("a skip"))];
    let differ = fractions[0].iter().zip(&fractions[1]).filter(|(a, b)| (*a - *b).abs() > 1e-6).count();
    (fractions, differ)
}

// If this fails, a closed caster drawn into the opaque shadow layers with its front faces only
// (the `caster-back-faces` skip) loses its shadow where the light sees its inside: a point light
// inside a closed box sees only back faces, so culled they would leave the floor lit. With the
// culling on and off the shadow fractions must be the same, and the floor in the box's shadow.
#[test]
fn a_light_inside_a_closed_caster_keeps_its_shadow() {
    let gpu = gpu();
    let centre = Vec3::new(0.0, 1.5, 0.0);
    let mut scene = cube_scene(LightKind::Point { position: centre }, ShadowFilter::Pcf { size: 3 }, true);
    scene.objects[1].transform = Mat4::from_translation(centre) * Mat4::from_scale(Vec3::splat(1.2));
    let (fractions, differ) = fractions_with_and_without(&gpu, &scene, "caster-back-faces");
    let shadowed = fractions[0].chunks_exact(4).filter(|p| p[0] > 0.5).count() as f64 / f64::from(W * H);
    println!("light inside a closed box: {:.1} % of pixels shadowed, {differ} values differ", 100.0 * shadowed);
    assert_eq!(differ, 0, "{differ} values differ with the casters' back faces culled");
    assert!(shadowed > 0.8, "only {:.1} % of the image in the box's shadow", 100.0 * shadowed);
}

// If this fails, a plane left out of a light's shadow layers (the `idle-planes` skip) no longer
// shadows what lies past it: a point light over a raised plane (a table top) must leave the
// cube under it in shadow, with the skip on and off alike.
#[test]
fn a_plane_still_shadows_what_lies_past_it() {
    let gpu = gpu();
    let mut scene =
        cube_scene(LightKind::Point { position: Vec3::new(0.0, 4.0, 0.0) }, ShadowFilter::Pcf { size: 3 }, false);
    scene.meshes.push(quad());
    scene.objects.push(Object {
        name: "table top".into(),
        mesh: 2,
        transform: Mat4::from_translation(Vec3::new(0.0, 1.5, 0.0)) * Mat4::from_scale(Vec3::splat(3.0)),
        material: 0,
        casts_shadows: true,
    });
    let (fractions, differ) = fractions_with_and_without(&gpu, &scene, "idle-planes");
    // The cube under the table top: the reference's hits on it, all of them in shadow.
    let r = Reference::new(&scene, Options { width: W, height: H, spp: 1, ..Options::default() });
    let (mut on_cube, mut shadowed) = (0, 0);
    for y in 0..H {
        for x in 0..W {
            let ray = primary_ray(&scene.camera, W, H, x, y, 0.5, 0.5);
            if r.tracer.intersect(&ray, f64::INFINITY).is_some_and(|h| h.object == 1) {
                on_cube += 1;
                shadowed += usize::from(fractions[0][((y * W + x) * 4) as usize] > 0.5);
            }
        }
    }
    println!("plane over a cube: {shadowed} of {on_cube} cube pixels shadowed, {differ} values differ");
    assert_eq!(differ, 0, "{differ} values differ with idle planes left out");
    assert!(on_cube > 50 && shadowed == on_cube, "{shadowed} of {on_cube} cube pixels in the table top's shadow");
}

// If this fails, the layered shadow pass (one instanced draw per caster and light, gl_Layer per
// view) renders different shadow maps from the pass-per-layer path it is measured against. With
// both faces of every caster drawn the two must agree exactly. With a closed caster's front faces
// only (`caster-back-faces`), a steep front face at the cube's silhouette reaches its layer's
// bias clamp, which the layered pass takes loosest over the light's faces (`record_layered`):
// there, and only there, a value may differ (2 of 36,864 measured; at most 0.1 % allowed).
#[test]
fn layered_pass_matches_per_layer_pass() {
    let gpu = gpu();
    let scene =
        cube_scene(LightKind::Point { position: Vec3::new(0.8, 3.5, 0.6) }, ShadowFilter::Pcf { size: 3 }, true);
    let both_faces = Skips::ALL.without("caster-back-faces").expect("a skip");
    for (skips, allowed) in [(both_faces, 0), (Skips::ALL, (W * H * 4) as usize / 1000)] {
        let mut images = Vec::new();
        for layered in [false, true] {
            let mut h = Headless::new(&gpu.device, &scene, W, H, 1).expect("renderer");
            h.renderer.set_skips(skips).expect("skips");
            if !h.renderer.set_layered_shadows(layered) {
                ashlight::testing::skip("this device has no shaderOutputLayer");
                return;
            }
            h.renderer.debug_shadow_fractions = Some(0);
            images.push(h.render(&scene, &scene.camera).expect("render").rgba);
        }
        gpu.assert_clean();
        let differ = images[0].iter().zip(&images[1]).filter(|(a, b)| (*a - *b).abs() > 1e-6).count();
        println!("caster back faces culled {}: {differ} values differ", skips.caster_back_faces);
        assert!(differ <= allowed, "{differ} values differ between the layered and per-layer shadow passes");
    }
}

// If this fails, the viewer's F, B and N keys (filter and slope bias changed in place, without a
// new renderer) show something other than what a renderer built for the new settings shows: a
// stale bias, a light still filtered the old way, pipelines specialised for the old filters, or a
// directional view reset from its camera fit. Bit-identical, on the default scene (point lights,
// a transparent pane) and the directional scene, through every filter and two biases.
#[test]
fn retuned_filter_and_bias_render_what_a_new_renderer_renders() {
    let gpu = gpu();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let scenes = [
        ashlight::scene::description::default_scene().expect("default scene"),
        ashlight::scene::description::load_scene_file(&dir.join("directional.toml")).expect("directional scene"),
    ];
    for mut scene in scenes {
        scene.lights.iter_mut().for_each(|l| l.shadow.filter = None);
        let mut h = Headless::new(&gpu.device, &scene, 96, 54, 1).expect("renderer");
        h.render(&scene, &scene.camera).expect("render");
        let mut images: Vec<Vec<f32>> = Vec::new();
        for (filter, _) in ShadowFilter::ALL {
            for slope in [scene.shadows.bias.slope, scene.shadows.bias.slope + 1.0] {
                scene.shadows.filter = filter;
                scene.shadows.bias.slope = slope;
                assert!(h.renderer.retune_shadows(&scene).expect("retune"), "{filter}: retuned in place");
                let retuned = h.render(&scene, &scene.camera).expect("render");
                let fresh = gpu.render(&scene, 96, 54, 1);
                let differ = retuned.rgba.iter().zip(&fresh.rgba).filter(|(a, b)| a != b).count();
                assert_eq!(differ, 0, "{}: {filter}, slope {slope}: {differ} values differ", scene.source);
                if !images.contains(&fresh.rgba) {
                    images.push(fresh.rgba);
                }
            }
        }
        drop(h);
        gpu.assert_clean();
        // Control: the settings do change the picture, so a retune that changed nothing would fail.
        assert!(images.len() >= 6, "{}: only {} distinct images over 12 settings", scene.source, images.len());
    }
}

/// Compares every level of every depth layer's min/max chain (opaque and transparent-depth),
/// read back, with the CPU reduction of the layer read back (`what` names the case); returns how
/// many layers hold depth.
fn assert_chains_match_layers(h: &Headless, what: &str) -> usize {
    use ashlight::render::shadow::hierarchy::reduce;
    let layers = h.renderer.shadow_plan().expect("shadows").depth_layers();
    let mut occupied = 0;
    for layer in 0..layers {
        let (side, depth) = h.renderer.read_shadow_layer(layer).expect("read").expect("a layer");
        let mut below: Vec<[f32; 2]> = depth.iter().map(|&d| [d, d]).collect();
        let (mut below_side, mut level) = (side, 0);
        loop {
            let (expected_side, expected) = reduce(&below, below_side);
            let (got_side, got) = h.renderer.read_shadow_hierarchy(layer, level).expect("read").expect("a chain");
            assert_eq!(got_side, expected_side, "{what}, layer {layer}, level {level}");
            assert!(got == expected, "{what}, layer {layer}, level {level}: texels differ");
            if expected_side == 1 {
                occupied += usize::from(expected[0][1] > 0.0);
                break;
            }
            (below, below_side, level) = (expected, expected_side, level + 1);
        }
    }
    occupied
}

// If this fails, the min/max hierarchy that the filters early-out on does not hold the farthest
// and nearest stored depth under each of its texels (a lookup would decide a fragment against
// depths that are not there): every level of every opaque layer, read back and compared with the CPU
// reduction of the layer read back, at a power of two and at odd and even non-powers of two
// (where a level's last texel also takes the remainder).
#[test]
fn shadow_hierarchy_holds_the_depth_range_of_every_block() {
    let gpu = gpu();
    for resolution in [64, 17, 100] {
        let mut scene = ashlight::scene::description::default_scene().expect("default scene");
        scene.shadows.resolution = resolution;
        let mut h = Headless::new(&gpu.device, &scene, 64, 36, 1).expect("renderer");
        // The floor drawn into the layers too (`idle-planes` off), so most layers hold depth.
        h.renderer.set_skips(Skips::ALL.without("idle-planes").expect("a skip")).expect("skips");
        h.render(&scene, &scene.camera).expect("render");
        h.finish().expect("finish");
        let layers = h.renderer.shadow_plan().expect("shadows").layers.len();
        let occupied = assert_chains_match_layers(&h, &format!("resolution {resolution}"));
        // Something was drawn into the layers, so the comparison was not of empty chains.
        assert!(occupied > layers / 2, "resolution {resolution}: {occupied} of {layers} layers hold depth");
        drop(h);
        gpu.assert_clean();
    }
}

// If this fails, re-rendering the shadow layers every frame leaves them other than a first render
// makes them: each render clears only what the layer's last render drew (src/render/shadow/
// dirty.rs), so on every shipped scene the fifth of five re-rendered frames must equal the cached
// frame bit for bit, in the layered pass and one pass per layer. At this size a re-rendered frame's
// changes at the scenes' own resolutions are over the chain's budget (`CHAIN_TEXELS_PER_PIXEL`):
// the chain is not built, the lit shader must not read it (after three such frames its pipelines
// drop the reads: the last two of five frames), and the image must still be the cached one's
// (which read its chain). With 32² layers they are within it: then the chain is
// rebuilt every frame and must hold its layers' depth ranges. Both paths must be taken.
#[test]
fn re_rendered_layers_match_a_first_render() {
    let gpu = gpu();
    let (mut built, mut unbuilt) = (0, 0);
    let scenes = scenes_in(&["assets/scenes", "assets/scenes/bench"], &[]);
    let small: Vec<(String, Scene)> = scenes
        .iter()
        .filter(|(name, _)| name.contains("default") || name.contains("coloured"))
        .map(|(name, scene)| {
            let mut s = scene.clone();
            s.shadows.resolution = 32;
            (format!("{name} at 32²"), s)
        })
        .collect();
    for (name, scene) in scenes.into_iter().chain(small) {
        let (w, h) = (96, 54);
        let mut cached = Headless::new(&gpu.device, &scene, w, h, 1).expect("renderer");
        let expected = cached.render(&scene, &scene.camera).expect("render");
        drop(cached);
        for layered in [true, false] {
            let mut again = Headless::new(&gpu.device, &scene, w, h, 1).expect("renderer");
            again.renderer.cache_shadows = false;
            again.renderer.set_layered_shadows(layered);
            let mut image = again.render(&scene, &scene.camera).expect("render");
            for _ in 0..4 {
                image = again.render(&scene, &scene.camera).expect("render");
            }
            again.finish().expect("finish");
            if again.renderer.shadow_plan().is_some() {
                assert!(again.renderer.shadow_layers_rendered > 0, "{name}: the frame rendered no layer");
                // After three stale frames the lit pipelines drop the chain's reads (the last two
                // frames rendered without them); a current chain keeps them.
                let current = again.renderer.shadow_chain_current();
                assert_eq!(again.renderer.lit_reads_chain(), current, "{name}: lit pipelines and chain disagree");
                if current {
                    assert_chains_match_layers(&again, &format!("{name}, layered {layered}"));
                    built += 1;
                } else {
                    unbuilt += 1;
                    // Cached again: the layers render once more, their chain is built with them, and
                    // the lit pipelines take its reads back, with the image unchanged.
                    again.renderer.cache_shadows = true;
                    let back = again.render(&scene, &scene.camera).expect("render");
                    assert!(again.renderer.shadow_chain_current(), "{name}: cached again, the chain stays stale");
                    assert!(again.renderer.lit_reads_chain(), "{name}: cached again, the reads stay out");
                    assert_eq!(largest_difference(&back, &expected), 0.0, "{name}: cached again, layered {layered}");
                }
            }
            drop(again);
            let diff = largest_difference(&image, &expected);
            println!("{name} (layered {layered}): |re-rendered − cached| = {diff}");
            assert_eq!(diff, 0.0, "{name}, layered {layered}");
        }
        gpu.assert_clean();
    }
    assert!(built > 0 && unbuilt > 0, "{built} renderers built their chains, {unbuilt} did not: a path went untested");
}

/// The largest |a − b| over every channel of two renders of one size.
fn largest_difference(
    a: &ashlight::render::headless::RenderedImage,
    b: &ashlight::render::headless::RenderedImage,
) -> f32 {
    a.rgba.iter().zip(&b.rgba).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Write two renders and their difference (×8) for a failing comparison.
fn write_pair(
    name: &str,
    actual: &ashlight::render::headless::RenderedImage,
    expected: &ashlight::render::headless::RenderedImage,
) {
    let rgb = |i: &ashlight::render::headless::RenderedImage| -> Vec<DVec3> {
        i.rgba.chunks(4).map(|p| DVec3::new(p[0].into(), p[1].into(), p[2].into())).collect()
    };
    write_failure_images(name, actual.width, actual.height, &rgb(actual), &rgb(expected));
}

/// tests/data/budget-walk.toml and a camera over its lamp B (the scene's camera is over lamp A).
fn budget_walk() -> (Scene, ashlight::scene::Camera) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/budget-walk.toml");
    let scene = ashlight::scene::description::load_scene_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let over_b = ashlight::scene::Camera {
        position: Vec3::new(10.0, 9.0, 0.01),
        target: Vec3::new(10.0, 0.0, 0.0),
        ..scene.camera
    };
    (scene, over_b)
}

/// Per scene light, whether it has shadow maps in the renderer's plan.
fn kept(h: &Headless) -> Vec<bool> {
    h.renderer.shadow_plan().expect("shadows").lights_with_layers()
}

// If this fails, the shadow budget's choice does not follow the camera (issue 11 item 4), or the
// new choice's resources are incomplete: tests/data/budget-walk.toml has room for one of its two
// lamps' maps. Seen from over lamp A, A has them; moved over lamp B, one frame must move the maps
// to B (one swap), and that frame must equal, within rounding (1e-6), a renderer made with that
// camera as the scene's — whose shader variants differ (B's views see a transparent pane), so
// the lights buffer, the shadow set's layout and the lit pipelines must all be new. A control
// shows the comparison can fail: B without its shadow differs. Moving back must restore the first
// image, and the camera staying put must decide nothing. Validation clean throughout.
#[test]
fn the_shadow_budget_follows_the_camera() {
    let gpu = gpu();
    let (scene, over_b) = budget_walk();
    let (w, h) = (96, 54);
    let mut walk = Headless::new(&gpu.device, &scene, w, h, 1).expect("renderer");
    let first = walk.render(&scene, &scene.camera).expect("render");
    assert_eq!(kept(&walk), [true, false], "lamp A under the scene camera keeps the maps");
    assert!(!walk.renderer.features.transmittance);
    walk.render(&scene, &scene.camera).expect("render");
    assert_eq!(walk.renderer.shadow_swap_ms.len(), 0, "an unmoved camera decided again");
    let moved = walk.render(&scene, &over_b).expect("render");
    assert_eq!(walk.renderer.shadow_swap_ms.len(), 1);
    assert_eq!(walk.renderer.shadow_rebuilds, 1, "new shader variants need new resources");
    assert_eq!(kept(&walk), [false, true], "the maps moved to lamp B");
    assert!(walk.renderer.features.transmittance, "lamp B's views see the pane");
    let mut at_b = scene.clone();
    at_b.camera = over_b;
    let mut fresh = Headless::new(&gpu.device, &at_b, w, h, 1).expect("renderer");
    let expected = fresh.render(&at_b, &over_b).expect("render");
    assert_eq!(kept(&fresh), [false, true]);
    drop(fresh);
    let mut unshadowed = at_b.clone();
    unshadowed.lights[1].cast_shadows = false;
    let mut control = Headless::new(&gpu.device, &unshadowed, w, h, 1).expect("renderer");
    let without = control.render(&unshadowed, &over_b).expect("render");
    drop(control);
    let diff = largest_difference(&moved, &expected);
    let control_diff = largest_difference(&without, &expected);
    println!("over lamp B: |moved − fresh| = {diff:.7}; the control (B unshadowed) differs by {control_diff:.4}");
    if diff > 1e-6 {
        write_pair("budget-walk", &moved, &expected);
    }
    assert!(diff <= 1e-6, "{diff}");
    assert!(control_diff > 0.05, "the control shows no shadow of lamp B: {control_diff}");
    let back = walk.render(&scene, &scene.camera).expect("render");
    assert_eq!(walk.renderer.shadow_swap_ms.len(), 2);
    assert_eq!(kept(&walk), [true, false]);
    let diff_back = largest_difference(&back, &first);
    assert!(diff_back <= 1e-6, "back over lamp A: {diff_back}");
    drop(walk);
    gpu.assert_clean();
}

// If this fails, a swap of maps between two lights of the same shape is not made in place (it
// waits for the GPU and re-renders every light's maps), or making it in place leaves a stale
// view or light behind: budget-walk without its pane, and a third, brighter lamp C that keeps
// its maps from both cameras (listed between A and B, so the in-place layers are ordered
// otherwise than a fresh plan's). Moving over lamp B must re-render only B's six layers, build
// nothing, and give the image of a renderer made with that camera (1e-6); moving back likewise.
#[test]
fn a_shadow_swap_of_like_lights_is_made_in_place() {
    let gpu = gpu();
    let (mut scene, over_b) = budget_walk();
    scene.objects.retain(|o| o.name != "pane B");
    let mut c = scene.lights[0].clone();
    c.name = "lamp C".into();
    c.kind = LightKind::Point { position: Vec3::new(0.0, 2.0, 0.0) };
    c.range = Some(30.0);
    scene.lights.insert(1, c);
    let mut cube = scene.objects.iter().find(|o| o.name == "cube A").expect("cube A").clone();
    cube.transform = Mat4::from_translation(Vec3::new(0.5, 0.5, 0.5));
    scene.objects.push(cube);
    scene.shadows.max_layers = Some(12);
    let (w, h) = (96, 54);
    let mut walk = Headless::new(&gpu.device, &scene, w, h, 1).expect("renderer");
    let first = walk.render(&scene, &scene.camera).expect("render");
    assert_eq!(kept(&walk), [true, true, false], "A and C keep their maps");
    let moved = walk.render(&scene, &over_b).expect("render");
    assert_eq!(kept(&walk), [false, true, true], "the maps moved from A to B, C kept its own");
    assert_eq!((walk.renderer.shadow_swap_ms.len(), walk.renderer.shadow_rebuilds), (1, 0), "made in place");
    assert_eq!(walk.renderer.shadow_layers_rendered, 6, "only lamp B's layers are rendered");
    let plan = walk.renderer.shadow_plan().expect("shadows");
    assert_eq!((plan.light_info[2].first_view, plan.light_info[1].first_view), (0, 6), "B took A's layers");
    let mut at_b = scene.clone();
    at_b.camera = over_b;
    let mut fresh = Headless::new(&gpu.device, &at_b, w, h, 1).expect("renderer");
    let expected = fresh.render(&at_b, &over_b).expect("render");
    assert_eq!(
        fresh.renderer.shadow_plan().expect("shadows").light_info[2].first_view,
        6,
        "a fresh plan orders by light"
    );
    drop(fresh);
    let diff = largest_difference(&moved, &expected);
    println!("over lamp B, swapped in place: |moved − fresh| = {diff:.7}");
    if diff > 1e-6 {
        write_pair("budget-walk-in-place", &moved, &expected);
    }
    assert!(diff <= 1e-6, "{diff}");
    // B's layers held A's casters: their chains must have been rebuilt over both (dirty.rs).
    walk.finish().expect("finish");
    assert_chains_match_layers(&walk, "swapped in place");
    let back = walk.render(&scene, &scene.camera).expect("render");
    assert_eq!((walk.renderer.shadow_swap_ms.len(), walk.renderer.shadow_rebuilds), (2, 0));
    assert_eq!(walk.renderer.shadow_layers_rendered, 6);
    let diff_back = largest_difference(&back, &first);
    assert!(diff_back <= 1e-6, "back over lamp A: {diff_back}");
    drop(walk);
    gpu.assert_clean();
}
