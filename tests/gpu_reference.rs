//! The GPU renderer against the CPU reference (S18) on the shipped scenes: the embedded default
//! scene and every scene in assets/scenes/bench/. Small renders (128×72) so each case takes a few
//! seconds on lavapipe; validation on, and any message fails the test.
//!
//! - at default settings, FLIP mean of the whole image under a per-scene threshold measured and
//!   justified in docs/ACCURACY.md (RMSE, FLIP p99 and the share over 2/255 are printed too);
//! - with shadows off, every interior pixel (away from geometric edges and textures) within
//!   2/255 of the reference;
//! - with `hard` shadows and point-like lights, no pixel more than one shadow-map texel from a
//!   true shadow edge classified differently from the exact ray cast (`metrics::shadow_errors`).
//!
//! Run with `-- --nocapture` to see the figures; ASHLIGHT_TEST_IMAGES=1 writes the images of
//! every case to target/test-output/ (they are always written for a failing case).

mod common;

use ashlight::bench::metrics::{ImageMetrics, compare};
use ashlight::bench::visibility::{gpu_visibility, reference_visibility, visibility_errors};
use ashlight::bench::{load_bench_scene, shadow_errors};
use ashlight::reference::{Hit, Options, Receiver, Reference, primary_ray};
use ashlight::render::shadow::ShadowPlan;
use ashlight::scene::{Light, LightKind, Scene, ShadowFilter};
use common::*;
use glam::DVec3;

const W: u32 = 128;
const H: u32 = 72;
/// Reference samples per pixel: the four Vulkan MSAA positions, the GPU's default sample count,
/// so edge coverage is sampled at the same places in both.
const SPP: u32 = 4;

/// Per scene: the FLIP-mean threshold at default settings, the value measured on lavapipe when it
/// was set plus 25 % (rounded up), room for another driver's rasterisation and filtering; see
/// docs/ACCURACY.md for each measured value and where its error comes from.
const FLIP_THRESHOLDS: [(&str, f64); 9] = [
    ("default", 0.013),         // measured 0.0104 (0.0118 before shadows at the pixel's samples)
    ("coloured-shadow", 0.013), // measured 0.0099 (0.0197 before transparent receivers)
    ("cutout", 0.009),          // measured 0.0067 (0.0152 with alpha to coverage)
    ("grazing", 0.012),         // measured 0.0092 (0.0142 before shadows at the pixel's samples)
    ("horizon", 0.018),         // measured 0.0143 (0.0228 before; issue 13's 0.015: tests/gpu_skips.rs)
    ("large-scale", 0.006),     // measured 0.0044
    ("many-lights", 0.010),     // measured 0.0080
    ("soft-shadow", 0.014),     // measured 0.0110 (0.0269 before PCSS's clamp was lifted)
    ("softbox", 0.010),         // measured 0.0078 (0.0084 before the horizon of a closed receiver)
];

/// The default scene and every bench scene, by name, as `ashlight bench` loads them. Light
/// markers are off: the reference does not draw them (S14 is a display aid, not lighting).
fn scenes() -> Vec<(String, Scene)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .expect("assets/scenes/bench")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    files.sort();
    std::iter::once("default".to_string())
        .chain(files)
        .map(|arg| {
            let mut bench = load_bench_scene(&arg).unwrap_or_else(|e| panic!("{arg}: {e}"));
            bench.scene.markers = false;
            (bench.name, bench.scene)
        })
        .collect()
}

fn to_dvec3(rgba: &[f32]) -> Vec<DVec3> {
    rgba.chunks_exact(4).map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))).collect()
}

fn images_wanted() -> bool {
    std::env::var_os("ASHLIGHT_TEST_IMAGES").is_some()
}

// If this fails, the GPU image of a shipped scene at default settings (the scene's own filter
// and shadow resolution, 4× MSAA) is farther from the ground truth than measured when the
// threshold was set: a regression in shading, shadows, transparency or the camera.
#[test]
fn every_scene_is_near_the_reference_at_default_settings() {
    let gpu = gpu();
    let mut failures = Vec::new();
    eprintln!("scene            FLIP mean  FLIP p99     RMSE   >2/255  (threshold)");
    for (name, scene) in scenes() {
        let image = gpu.render(&scene, W, H, 4);
        let options = Options { width: W, height: H, spp: SPP, shadows: true, ..Options::default() };
        let reference = ashlight::reference::render(&scene, &options).to_rgba_f32();
        let m: ImageMetrics = compare(&image.rgba, &reference, W, H, None).expect("metrics");
        let threshold = FLIP_THRESHOLDS.iter().find(|(n, _)| *n == name).map(|t| t.1).expect("a threshold");
        eprintln!(
            "{name:<16} {:>9.5} {:>9.5} {:>8.5} {:>7.2}%  ({threshold})",
            m.flip_mean,
            m.flip_p99,
            m.rmse,
            100.0 * m.share_over_2_255
        );
        // The same comparison with shadows off in both says how much of the error is shadows.
        let mut unshadowed = scene.clone();
        unshadowed.lights.iter_mut().for_each(|l| l.cast_shadows = false);
        let off_gpu = gpu.render(&unshadowed, W, H, 4);
        let off_ref = ashlight::reference::render(&unshadowed, &Options { shadows: false, ..options }).to_rgba_f32();
        let off = compare(&off_gpu.rgba, &off_ref, W, H, None).expect("metrics");
        eprintln!(
            "{:<16} {:>9.5} {:>9.5} {:>8.5} {:>7.2}%  (shadows off in both)",
            "",
            off.flip_mean,
            off.flip_p99,
            off.rmse,
            100.0 * off.share_over_2_255
        );
        // Control: a render with a known defect (no shadows on the GPU, the reference's shadows
        // kept) must fail this scene's threshold, or the threshold could not catch a renderer
        // that lost its shadows.
        let defect = compare(&off_gpu.rgba, &reference, W, H, None).expect("metrics");
        eprintln!("{:<16} {:>9.5}  (control: GPU without shadows against the reference)", "", defect.flip_mean);
        if defect.flip_mean <= threshold {
            failures.push(format!(
                "{name}: control without shadows has FLIP mean {:.5} <= threshold {threshold}: the threshold cannot fail",
                defect.flip_mean
            ));
        }
        // Shadow-specific errors of each shadowed light at these settings, for docs/ACCURACY.md.
        for light in (0..scene.lights.len()).filter(|&l| scene.lights[l].cast_shadows) {
            let g = gpu_visibility(&gpu.device, &scene, W, H, light).expect("GPU visibility");
            let v = reference_visibility(&scene, W, H, light, 64).expect("reference visibility");
            let e = visibility_errors(&g, &v).expect("shadow errors");
            eprintln!(
                "{:<16} light {light:>2}: acne {:.3}%, leaking {:.3}%, penumbra error {:.4} over {} pixels",
                "",
                100.0 * e.wrongly_shadowed_share,
                100.0 * e.wrongly_lit_share,
                e.penumbra_mean_error,
                e.penumbra_pixels
            );
        }
        gpu.assert_clean();
        if m.flip_mean > threshold || images_wanted() {
            write_failure_images(&format!("reference-{name}"), W, H, &to_dvec3(&image.rgba), &to_dvec3(&reference));
        }
        if m.flip_mean > threshold {
            failures.push(format!("{name}: FLIP mean {:.5} > {threshold}", m.flip_mean));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

// If this fails, drawing less into the opaque shadow layers takes a shipped scene farther from
// the ground truth: closed casters' front faces only (`caster-back-faces`; the two differ only
// where a caster's back face, biased less than its steep front face at a silhouette, was the
// nearer biased depth of a texel) or planes left out where they can shadow nothing
// (`idle-planes`; their depth only occluded what a plane cannot shadow). On every scene, FLIP
// against the reference with each skip on must be within 0.0005 of the image with it off
// (issue 10: error does not grow).
#[test]
fn shadow_pass_skips_keep_every_scene_near_the_reference() {
    use ashlight::render::headless::Headless;
    use ashlight::render::plan::Skips;
    let gpu = gpu();
    let mut failures = Vec::new();
    for (name, scene) in scenes() {
        let options = Options { width: W, height: H, spp: SPP, shadows: true, ..Options::default() };
        let reference = ashlight::reference::render(&scene, &options).to_rgba_f32();
        let render = |skips: Skips| {
            let mut h = Headless::new(&gpu.device, &scene, W, H, 4).expect("renderer");
            h.renderer.set_skips(skips).expect("skips");
            h.render(&scene, &scene.camera).expect("render")
        };
        let on = render(Skips::ALL);
        let on_flip = compare(&on.rgba, &reference, W, H, None).expect("metrics").flip_mean;
        for skip in ["caster-back-faces", "idle-planes"] {
            let off = render(Skips::ALL.without(skip).expect("a skip"));
            let off_flip = compare(&off.rgba, &reference, W, H, None).expect("metrics").flip_mean;
            let changed = on.rgba.chunks_exact(4).zip(off.rgba.chunks_exact(4)).filter(|(a, b)| a != b).count();
            eprintln!("{name:<16} {skip:<18} FLIP on {on_flip:.5}, off {off_flip:.5}; {changed} pixels differ");
            if on_flip > off_flip + 0.0005 {
                failures.push(format!("{name}: FLIP {on_flip:.5} with {skip}, {off_flip:.5} without"));
            }
        }
        gpu.assert_clean();
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// A sphere scaled (2, 0.6, 1) and turned, over the test plane, under the test light (whose
/// ambient, diffuse and specular colours all differ): its normals are right only through the
/// inverse-transpose normal matrix (`mat3(model)` tilts them towards the long axis), and a
/// light term that took another term's colour shows.
fn stretched_sphere() -> Scene {
    let mut scene = plane_scene(
        vec![light(LightKind::Point { position: glam::Vec3::new(1.5, 3.0, 2.0) })],
        ashlight::scene::ShadingModel::BlinnPhong,
    );
    scene.meshes.push(ashlight::scene::primitives::build(ashlight::scene::primitives::Primitive::Sphere {
        segments: 64,
        rings: 32,
    }));
    scene.materials.push(material("stretched", glam::Vec3::new(0.3, 0.6, 0.9), 1.0));
    scene.objects.push(ashlight::scene::Object {
        name: "stretched sphere".into(),
        mesh: 1,
        transform: glam::Mat4::from_translation(glam::Vec3::new(0.0, 0.8, 0.0))
            * glam::Mat4::from_rotation_y(0.5)
            * glam::Mat4::from_rotation_z(0.3)
            * glam::Mat4::from_scale(glam::Vec3::new(2.0, 0.6, 1.0)),
        material: 1,
        casts_shadows: true,
    });
    scene.camera.position = glam::Vec3::new(0.0, 2.5, 4.0);
    scene.camera.target = glam::Vec3::new(0.0, 0.6, 0.0);
    scene
}

// If this fails, the GPU's S1–S3 shading of a shipped scene differs from the reference's by more
// than 2/255 somewhere away from geometric edges: a wrong light term, attenuation, cone, normal
// transform or blending order. Shadows are off in both; pixels whose 3×3 neighbourhood is not
// all pure coverage of one object (the reference's `pure`) are left out, and so are textured
// objects (the GPU samples mipmaps, the reference the base level: a known difference).
#[test]
fn unshadowed_shading_matches_the_reference_within_2_255() {
    let gpu = gpu();
    let mut failures = Vec::new();
    for (name, mut scene) in scenes().into_iter().chain([("stretched-sphere".to_string(), stretched_sphere())]) {
        scene.lights.iter_mut().for_each(|l| l.cast_shadows = false);
        // One sample per pixel in both, at the pixel centre: with MSAA the GPU shades each
        // triangle once per pixel at the centre and mixes faces by coverage, which a
        // four-sample reference (shading each sample) does not model on curved highlights. The
        // four-sample reference only says which pixels are pure coverage of one object.
        let image = gpu.render(&scene, W, H, 1);
        let options = Options { width: W, height: H, spp: 1, shadows: false, ..Options::default() };
        let reference = ashlight::reference::render(&scene, &options);
        let coverage = ashlight::reference::render(&scene, &Options { spp: SPP, ..options.clone() });
        // Textured anywhere along the pixel-centre ray: in front, or seen through a pane.
        let tracer = Reference::new(&scene, options.clone());
        let textured = |x: u32, y: u32| {
            let ray = primary_ray(&scene.camera, W, H, x, y, 0.5, 0.5);
            tracer.tracer.all_hits_filtered(&ray, f64::INFINITY, |_| true).iter().any(|h| {
                scene.objects.get(h.object as usize).and_then(|o| scene.materials.get(o.material)).is_some_and(|m| {
                    !matches!(m.diffuse, ashlight::scene::ColourSource::Constant(_))
                        || !matches!(m.specular, ashlight::scene::ColourSource::Constant(_))
                })
            })
        };
        let idx = |x: u32, y: u32| (y * W + x) as usize;
        let (mut checked, mut bad, mut worst) = (0usize, 0usize, 0.0f64);
        let mut marked = to_dvec3(&image.rgba);
        // The pixels this test compares, kept for the control below.
        let mut compared = Vec::new();
        for y in 1..H - 1 {
            for x in 1..W - 1 {
                let i = idx(x, y);
                let object = coverage.hit_object[i];
                let interior = (y - 1..=y + 1).all(|ny| {
                    (x - 1..=x + 1).all(|nx| coverage.pure[idx(nx, ny)] && coverage.hit_object[idx(nx, ny)] == object)
                });
                if !interior || textured(x, y) {
                    continue;
                }
                checked += 1;
                compared.push((x, y));
                let a = rgb(&image, x, y);
                let e = reference.pixels[i];
                let diff = (0..3).map(|k| (to_srgb8(a[k]) - to_srgb8(e[k])).abs()).fold(0.0, f64::max);
                worst = worst.max(diff);
                if diff > 2.0 {
                    bad += 1;
                    marked[i] = DVec3::new(0.0, 0.0, 1.0);
                    if bad <= 8 {
                        let on = object.and_then(|o| scene.objects.get(o as usize)).map_or("background", |o| &o.name);
                        let srgb = |c: DVec3| [to_srgb8(c.x), to_srgb8(c.y), to_srgb8(c.z)];
                        eprintln!("  ({x}, {y}) on {on}: GPU {:?} reference {:?}", srgb(a), srgb(e));
                    }
                }
            }
        }
        eprintln!("{name:<16} {bad} of {checked} interior pixels over 2/255 (worst {worst}/255)");
        assert!(checked > (W * H / 4) as usize, "{name}: too few interior pixels ({checked})");
        // Control: the same render with a known defect must exceed 2/255 at some checked pixel:
        // every light's specular colour replaced by its diffuse colour (a swapped term) where the
        // scene's lights tell them apart, else every diffuse strength 10 % low.
        let swapped = scene.lights.iter().any(|l| l.specular != l.diffuse);
        let what = if swapped { "specular ← diffuse" } else { "k_diffuse × 0.9" };
        let mut defect = scene.clone();
        for l in &mut defect.lights {
            if swapped {
                l.specular = l.diffuse;
            } else {
                l.k_diffuse *= 0.9;
            }
        }
        let defect_image = gpu.render(&defect, W, H, 1);
        let defect_bad = compared
            .iter()
            .filter(|&&(x, y)| {
                let (a, e) = (rgb(&defect_image, x, y), reference.pixels[idx(x, y)]);
                (0..3).any(|k| (to_srgb8(a[k]) - to_srgb8(e[k])).abs() > 2.0)
            })
            .count();
        eprintln!("{:<16} control ({what}): {defect_bad} pixels over 2/255", "");
        if defect_bad == 0 {
            failures.push(format!("{name}: the control ({what}) passes the 2/255 check: it cannot fail"));
        }
        if bad > 0 || images_wanted() {
            write_failure_images(&format!("unshadowed-{name}"), W, H, &marked, &reference.pixels);
        }
        if bad > 0 {
            failures.push(format!("{name}: {bad} of {checked} over 2/255 (worst {worst}/255)"));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// Per pixel centre, the nearest opaque surface the reference's `shadow_image` sees: its hit and
/// the ray direction.
fn opaque_hits(r: &Reference, scene: &Scene) -> Vec<Option<(Hit, DVec3)>> {
    (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .map(|(x, y)| {
            let ray = primary_ray(&scene.camera, W, H, x, y, 0.5, 0.5);
            // Opaque, and not where a cut-out mask removes the surface.
            r.tracer.intersect_filtered(&ray, f64::INFINITY, |h| r.is_opaque_surface(h)).map(|h| (h, ray.dir))
        })
        .collect()
}

/// Unit vector from `p` towards `light`.
fn to_light(light: &Light, p: DVec3) -> DVec3 {
    match light.kind {
        LightKind::Directional { direction } => -direction.as_dvec3().normalize(),
        LightKind::Point { position } | LightKind::Spot { position, .. } => (position.as_dvec3() - p).normalize(),
    }
}

/// Whether the exact ray cast gives the answer `shadowed` somewhere on the receiver's tangent
/// plane within one shadow-map texel of `p` (the finest of light `light`'s layers that contain
/// it): points one texel or less across the light's view, moved along the light direction onto
/// the plane, so each stays in the texel column it was picked from.
fn within_a_texel_of(r: &Reference, plan: &ShadowPlan, light: usize, hit: &Hit, dir: DVec3, shadowed: bool) -> bool {
    let scene = r.scene;
    let l = &scene.lights[light];
    let (sp, _) = r.surface_point(hit, dir);
    let receiver = r.receiver(hit, dir);
    let (p, n) = (sp.position, sp.normal);
    let texel = plan
        .layers
        .iter()
        .filter(|layer| layer.view.light == light)
        .filter(|layer| {
            let c = layer.view.view_proj * p.as_vec3().extend(1.0);
            c.w > 0.0 && c.x.abs() <= c.w && c.y.abs() <= c.w
        })
        .map(|layer| f64::from(layer.view.texel_world_at(p.as_vec3(), layer.size)))
        .fold(f64::INFINITY, f64::min);
    if !texel.is_finite() {
        return false;
    }
    let ldir = to_light(l, p);
    let u = ldir.any_orthonormal_vector();
    let v = ldir.cross(u);
    let occ = r.occluders();
    (1..=4).any(|k| {
        let radius = texel * k as f64 / 4.0;
        (0..32).any(|a| {
            let phi = a as f64 * std::f64::consts::TAU / 32.0;
            let x = p + (u * phi.cos() + v * phi.sin()) * radius;
            let along = -(x - p).dot(n) / ldir.dot(n);
            let q = x + ldir * along;
            let at = Receiver { position: q + (receiver.position - p), ..receiver };
            (occ.point_visibility(l, &at).blocked > 0.5) == shadowed
        })
    })
}

// If this fails, a `hard` shadow is in the wrong place in a shipped scene: with every light
// point-like (radius 0) and the hard filter, a pixel the exact ray cast calls fully lit must not
// read as shadowed on the GPU (acne), nor the reverse (leaking, peter-panning), unless the ray
// cast gives the GPU's answer somewhere within one shadow-map texel of it. Only surfaces facing
// the light count (elsewhere the light adds nothing, so its shadow cannot be seen).
#[test]
fn hard_shadows_are_exact_beyond_one_texel_from_the_edge() {
    let gpu = gpu();
    let mut failures = Vec::new();
    for (name, mut scene) in scenes() {
        scene.shadows.filter = ShadowFilter::Hard;
        for l in &mut scene.lights {
            l.shadow.filter = None;
            l.shadow.radius = 0.0;
        }
        let plan = ashlight::render::shadow::plan(&scene);
        let r = Reference::new(&scene, Options { width: W, height: H, spp: 1, ..Options::default() });
        // The "one texel" below is the plan's texel, pinned here against the scene.
        pin_shadow_plan(&scene, &plan, r.tracer.bounds().diagonal());
        let hits = opaque_hits(&r, &scene);
        for light in (0..scene.lights.len()).filter(|&l| scene.lights[l].cast_shadows) {
            let g = gpu_visibility(&gpu.device, &scene, W, H, light).expect("GPU visibility");
            gpu.assert_clean();
            let v = reference_visibility(&scene, W, H, light, 1).expect("reference visibility");
            let s: Vec<f32> = g.chunks_exact(4).map(|p| p[0]).collect();
            let vis: Vec<f32> = v.chunks_exact(4).map(|p| 1.0 - p[0]).collect();
            let mut mask = vec![false; (W * H) as usize];
            let mut at_edge = 0;
            for (i, hit) in hits.iter().enumerate() {
                let Some((hit, dir)) = hit else { continue };
                let (sp, _) = r.surface_point(hit, *dir);
                if v[4 * i + 2] < 0.5 || sp.normal.dot(to_light(&scene.lights[light], sp.position)) <= 0.0 {
                    continue;
                }
                let gpu_shadowed = s[i] > 0.5;
                let disagree = if gpu_shadowed { vis[i] >= 0.999 } else { s[i] < 0.5 && vis[i] <= 0.001 };
                if disagree && within_a_texel_of(&r, &plan, light, hit, *dir, gpu_shadowed) {
                    at_edge += 1;
                    continue;
                }
                mask[i] = true;
            }
            let e = shadow_errors(&s, &vis, Some(&mask)).expect("shadow errors");
            eprintln!(
                "{name:<16} light {light:>2}: {} acne, {} leaking of {} pixels ({} lit, {} shadowed); {at_edge} within a texel of the edge",
                e.wrongly_shadowed, e.wrongly_lit, e.pixels, e.lit_pixels, e.shadowed_pixels
            );
            let wrong = e.wrongly_shadowed + e.wrongly_lit;
            for i in (0..(W * H) as usize).filter(|&i| mask[i] && ((s[i] > 0.5) != (vis[i] < 0.5))).take(8) {
                let (x, y) = (i as u32 % W, i as u32 / W);
                let p = hits[i].map(|(h, d)| r.surface_point(&h, d).0.position).unwrap_or_default();
                eprintln!("  ({x}, {y}) at {p:.3}: GPU s {:.3}, reference s {:.3}", s[i], 1.0 - vis[i]);
            }
            if wrong > 0 || images_wanted() {
                // actual: GPU s̃ in red, reference s̃ in green, wrong pixels blue; expected: the reference.
                let picture: Vec<DVec3> = (0..(W * H) as usize)
                    .map(|i| {
                        let wrong_here = mask[i] && ((s[i] > 0.5) != (vis[i] < 0.5));
                        if wrong_here { DVec3::Z } else { DVec3::new(f64::from(s[i]), 1.0 - f64::from(vis[i]), 0.0) }
                    })
                    .collect();
                let expected: Vec<DVec3> = vis.iter().map(|&x| DVec3::splat(1.0 - f64::from(x))).collect();
                write_failure_images(&format!("hard-{name}-light{light}"), W, H, &picture, &expected);
            }
            if wrong > 0 {
                failures.push(format!(
                    "{name} light {light}: {} wrongly shadowed, {} wrongly lit",
                    e.wrongly_shadowed, e.wrongly_lit
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
