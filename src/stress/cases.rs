//! The stress cases themselves: for each, the scene it builds and the check on what the GPU
//! rendered (the list is `cases()`).

use glam::{Mat4, Vec2, Vec3};

use crate::render::headless::RenderedImage;
use crate::scene::primitives::{self, Primitive};
use crate::scene::{Camera, ColourSource, LightKind, Mesh, Scene, ShadowFilter};

use super::builders::*;
use super::{Case, Probe};

/// Every case, in report order.
pub fn cases() -> Vec<Case> {
    [extreme_placement_cases(), geometry_cases(), range_cases()].into_iter().flatten().collect()
}

/// Lights and the camera where the lighting formulas degenerate: grazing incidence, a light
/// enclosed or on a surface, the camera inside an object.
fn extreme_placement_cases() -> Vec<Case> {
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
    ]
}

/// Geometry at its extremes: degenerate triangles, very large and very small scales, a scene far
/// from the world's origin, a million triangles.
fn geometry_cases() -> Vec<Case> {
    vec![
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
            name: "translation-1e4-to-1e6",
            property: "the default scene moved 10⁴, 10⁵ and 10⁶ m along x and z renders as at the origin (FLIP mean ≤ 0.002)",
            width: 128,
            height: 72,
            samples: 4,
            scene: translation_scene,
            check: translation_check,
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
    ]
}

/// Counts and values at the ends of their ranges: many shadowed lights, shininess, alpha and
/// HDR light colours.
fn range_cases() -> Vec<Case> {
    vec![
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

pub(super) fn grazing_scene() -> Result<Scene, String> {
    let theta = 89f32.to_radians();
    let dir = Vec3::new(-theta.sin(), -theta.cos(), 0.0);
    Ok(ground_scene(vec![
        lamp(LightKind::Directional { direction: dir }, true),
        lamp(LightKind::Spot { position: -dir * 4.0, direction: dir, inner_deg: 50.0, outer_deg: 60.0 }, true),
    ]))
}

pub(super) fn grazing_check(probe: &mut Probe<'_>, scene: &Scene, _: &RenderedImage) -> Result<String, String> {
    // The ground drawn into its own layers (`idle-planes` off: it shadows nothing, so it would be
    // left out and could show no acne whatever the bias): this case is of the bias.
    let skips = crate::render::plan::Skips::ALL.without("idle-planes").ok_or("no idle-planes skip")?;
    let fractions = probe.shadow_fractions_with(scene, &[0, 1], skips)?;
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

pub(super) const CUBE_CENTRE: Vec3 = Vec3::new(0.0, 1.5, 0.0);

pub(super) fn inside_cube_scene() -> Result<Scene, String> {
    let mut scene = ground_scene(vec![lamp(LightKind::Point { position: CUBE_CENTRE }, true)]);
    scene.camera.position = Vec3::new(0.0, 4.0, 6.0);
    scene.camera.target = Vec3::new(0.0, 1.0, 0.0);
    let transform = Mat4::from_translation(CUBE_CENTRE) * Mat4::from_scale(Vec3::splat(2.0));
    add(&mut scene, "cube", primitives::build(Primitive::Cube), transform, 0);
    Ok(scene)
}

pub(super) fn inside_cube_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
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
pub(super) fn on_surface_scene() -> Result<Scene, String> {
    let mut l = lamp(LightKind::Point { position: Vec3::ZERO }, true);
    (l.k_ambient, l.k_specular) = (0.0, 0.0);
    Ok(ground_scene(vec![l]))
}

pub(super) fn on_surface_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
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

pub(super) fn camera_inside_scene() -> Result<Scene, String> {
    let mut scene = ground_scene(vec![lamp(LightKind::Point { position: Vec3::new(3.0, 0.0, 0.0) }, true)]);
    scene.objects.clear();
    scene.meshes = vec![primitives::build(Primitive::Sphere { segments: 64, rings: 32 })];
    scene.objects.push(object("sphere", 0, Mat4::from_scale(Vec3::splat(2.0)), 0));
    scene.camera = Camera { position: Vec3::ZERO, target: Vec3::NEG_Z, up: Vec3::Y, fov_y_deg: 90.0, near: 0.05 };
    Ok(scene)
}

pub(super) fn camera_inside_check(_: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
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
pub(super) fn grid(n: u32) -> Mesh {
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
pub(super) fn degenerate_grid() -> Mesh {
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

pub(super) fn degenerate_scene() -> Result<Scene, String> {
    let mut scene = ground_scene(vec![lamp(LightKind::Point { position: Vec3::new(1.5, 3.0, 2.5) }, true)]);
    let transform = Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)) * Mat4::from_scale(Vec3::splat(2.0));
    scene.materials.push(material("wall", Vec3::new(0.9, 0.5, 0.2), 1.0));
    add(&mut scene, "wall", degenerate_grid(), transform, 1);
    Ok(scene)
}

pub(super) fn degenerate_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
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

pub(super) fn scale_scene() -> Result<Scene, String> {
    let scene = crate::scene::description::default_scene().map_err(|e| e.to_string())?;
    Ok(scaled(&scene, 1e6))
}

pub(super) fn scale_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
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

// --- translation

/// The default scene with every position moved by `d` along x and z (in f64, in its file).
fn default_scene_moved(d: f64) -> Result<Scene, String> {
    use crate::scene::assets::{DEFAULT_SCENE_SOURCE, DEFAULT_SCENE_TOML, EmbeddedFiles};
    let text = crate::scene::description::translate::translated(DEFAULT_SCENE_TOML, glam::DVec3::new(d, 0.0, d))?;
    crate::scene::description::load_scene_str(
        &text,
        std::path::Path::new(DEFAULT_SCENE_SOURCE),
        &EmbeddedFiles::default_assets(),
    )
    .map_err(|e| e.to_string())
}

pub(super) fn translation_scene() -> Result<Scene, String> {
    default_scene_moved(1e6)
}

pub(super) fn translation_check(probe: &mut Probe<'_>, _: &Scene, image: &RenderedImage) -> Result<String, String> {
    let base = probe.render(&default_scene_moved(0.0)?)?;
    let flip = |img: &RenderedImage| {
        crate::bench::compare(&img.rgba, &base.rgba, img.width, img.height, None)
            .map(|m| m.flip_mean)
            .map_err(|e| e.to_string())
    };
    let near = flip(&probe.render(&default_scene_moved(1e4)?)?)?;
    let mid = flip(&probe.render(&default_scene_moved(1e5)?)?)?;
    let far = flip(image)?;
    let text = format!("FLIP mean vs the origin: 10⁴ {near:.5}, 10⁵ {mid:.5}, 10⁶ {far:.5}");
    if near.max(mid).max(far) > 0.002 {
        return Err(format!("{text} (limit 0.002)"));
    }
    Ok(text)
}

// --- a million triangles

pub(super) const MILLION_DISTANCE: f32 = 4.0;

pub(super) fn million_scene() -> Result<Scene, String> {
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

pub(super) fn million_check(_: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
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

pub(super) const LIGHTS: usize = 64;

pub(super) fn many_lights_scene() -> Result<Scene, String> {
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

pub(super) fn many_lights_check(probe: &mut Probe<'_>, scene: &Scene, _: &RenderedImage) -> Result<String, String> {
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

pub(super) fn shininess_scene() -> Result<Scene, String> {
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

pub(super) fn shininess_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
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

pub(super) fn alpha_scene() -> Result<Scene, String> {
    let mut scene = ground_scene(vec![lamp(LightKind::Point { position: Vec3::new(1.0, 4.0, 1.0) }, true)]);
    scene.materials.push(material("glass", Vec3::new(1.0, 0.0, 0.0), 0.0));
    let transform = Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)) * Mat4::from_scale(Vec3::splat(1.5));
    add(&mut scene, "sphere", primitives::build(Primitive::Sphere { segments: 48, rings: 24 }), transform, 1);
    Ok(scene)
}

/// The smallest difference between the opaque and the blended path's image of the alpha scene:
/// the opaque shadow keeps half the ambient term (S10's reduce), the blended one transmits almost
/// nothing at alpha 0.999, so the shadowed ground differs by about half the ambient term there.
const ALPHA_PATH_DIFFERENCE: f32 = 0.01;

pub(super) fn alpha_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
    let mut without = scene.clone();
    without.objects.pop();
    let empty = probe.render(&without)?;
    let d0 = max_difference(image, &empty);
    if d0 > 1e-3 {
        return Err(format!("alpha 0: the image differs from the scene without the sphere by up to {d0:.4}"));
    }
    // Alpha 1 is opaque. Comparing it with another alpha-1 material proves nothing on its own (if
    // alpha 1 were taken as transparent, both would be), so the blended path's own mark, S10's
    // darker shadow just below alpha 1, must be absent from it (checked below).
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
    if d_almost < ALPHA_PATH_DIFFERENCE {
        return Err(format!(
            "alpha 1 renders like alpha 0.999 (max |Δ| {d_almost:.4} < {ALPHA_PATH_DIFFERENCE}): it took the blended path"
        ));
    }
    Ok(format!(
        "alpha 0 vs no sphere: max |Δ| {d0:.1e}; alpha 1 vs opaque: {d1:.1e}; (alpha 0.999 vs opaque: {d_almost:.3}, S10's shadow)"
    ))
}

// --- HDR light colours

pub(super) fn hdr_scene() -> Result<Scene, String> {
    let mut l = lamp(LightKind::Point { position: Vec3::new(1.0, 3.0, 1.0) }, true);
    (l.ambient, l.diffuse, l.specular) = (Vec3::splat(5.0), Vec3::splat(50.0), Vec3::splat(50.0));
    let mut scene = ground_scene(vec![l]);
    scene.materials.push(material("white", Vec3::ONE, 1.0));
    let transform = Mat4::from_translation(Vec3::new(0.0, 0.75, 0.0)) * Mat4::from_scale(Vec3::splat(1.5));
    add(&mut scene, "sphere", primitives::build(Primitive::Sphere { segments: 48, rings: 24 }), transform, 1);
    Ok(scene)
}

pub(super) fn hdr_check(probe: &mut Probe<'_>, scene: &Scene, image: &RenderedImage) -> Result<String, String> {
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
