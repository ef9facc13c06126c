//! Closed-form checks of the whole reference: scenes built by hand (quads, boxes, a tessellated
//! sphere), compared with S1 evaluated by hand, analytic shadow outlines, S9 compositions and
//! the exact penumbra of a spherical light behind a straight edge.

use glam::{DVec2, DVec3, Mat4, Vec2, Vec3};

use super::*;
use crate::scene::{Camera, Light, LightKind, Mesh, Object, ShadingModel, ShadowSettings};

/// One quad face: centre `c`, half-axes `u`, `v` with u × v along the front normal (CCW).
fn push_face(m: &mut Mesh, c: Vec3, u: Vec3, v: Vec3) {
    let n = u.cross(v).normalize();
    let base = m.positions.len() as u32;
    for (p, t) in [
        (c - u - v, Vec2::new(0.0, 1.0)),
        (c + u - v, Vec2::new(1.0, 1.0)),
        (c + u + v, Vec2::new(1.0, 0.0)),
        (c - u + v, Vec2::new(0.0, 0.0)),
    ] {
        m.positions.push(p);
        m.normals.push(n);
        m.uvs.push(t);
    }
    m.indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
}

/// A horizontal quad at height `y`, facing +Y, half-size `s` (x and z in [-s, s]).
fn floor(y: f32, s: f32) -> Mesh {
    let mut m = Mesh::default();
    push_face(&mut m, Vec3::new(0.0, y, 0.0), Vec3::Z * s, Vec3::X * s);
    m
}

/// An axis-aligned box with outward faces.
fn cuboid(min: Vec3, max: Vec3) -> Mesh {
    let c = (min + max) / 2.0;
    let h = (max - min) / 2.0;
    let (x, y, z) = (Vec3::X * h.x, Vec3::Y * h.y, Vec3::Z * h.z);
    let mut m = Mesh::default();
    push_face(&mut m, c + x, y, z);
    push_face(&mut m, c - x, z, y);
    push_face(&mut m, c + y, z, x);
    push_face(&mut m, c - y, x, z);
    push_face(&mut m, c + z, x, y);
    push_face(&mut m, c - z, y, x);
    m
}

/// A UV sphere with smooth normals, 2·segments·(rings − 1) triangles.
fn sphere(centre: Vec3, r: f32, segments: u32, rings: u32) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..=rings {
        let theta = std::f32::consts::PI * j as f32 / rings as f32;
        for i in 0..=segments {
            let phi = std::f32::consts::TAU * i as f32 / segments as f32;
            let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
            m.positions.push(centre + n * r);
            m.normals.push(n);
            m.uvs.push(Vec2::new(i as f32 / segments as f32, j as f32 / rings as f32));
        }
    }
    let row = segments + 1;
    for j in 0..rings {
        for i in 0..segments {
            let (a, b, c, d) = (j * row + i, j * row + i + 1, (j + 1) * row + i, (j + 1) * row + i + 1);
            if j > 0 {
                m.indices.extend([a, c, b]);
            }
            if j + 1 < rings {
                m.indices.extend([b, c, d]);
            }
        }
    }
    m
}

fn material(colour: Vec3, alpha: f32, model: ShadingModel) -> Material {
    Material {
        name: "m".into(),
        diffuse: ColourSource::Constant(colour),
        specular: ColourSource::Constant(Vec3::ONE),
        shininess: 32.0,
        alpha,
        cutout: None,
        model: Some(model),
    }
}

fn point_light(position: Vec3) -> Light {
    Light { cast_shadows: true, ..Light::with_defaults(LightKind::Point { position }) }
}

/// A scene of (mesh, material) pairs, identity transforms, everything casting shadows.
fn scene(parts: Vec<(Mesh, Material)>, lights: Vec<Light>, camera: Camera) -> Scene {
    let mut meshes = Vec::new();
    let mut materials = Vec::new();
    let mut objects = Vec::new();
    for (i, (mesh, mat)) in parts.into_iter().enumerate() {
        meshes.push(mesh);
        materials.push(mat);
        objects.push(Object {
            name: format!("o{i}"),
            mesh: i,
            transform: Mat4::IDENTITY,
            material: i,
            casts_shadows: true,
        });
    }
    Scene {
        origin: glam::DVec3::ZERO,
        source: "test".into(),
        camera,
        lights,
        materials,
        meshes,
        textures: vec![],
        objects,
        shading: ShadingModel::BlinnPhong,
        shadows: ShadowSettings::default(),
        background: Vec3::new(0.1, 0.2, 0.3),
        markers: false,
    }
}

fn opts(w: u32, h: u32, spp: u32) -> Options {
    Options { width: w, height: h, spp, ..Options::default() }
}

fn grey() -> Vec3 {
    Vec3::splat(0.4)
}

/// S1 by hand for one point light, ambient + attenuated diffuse + Phong or Blinn specular, for
/// the test materials' white specular colour and shininess 32.
fn s1_by_hand(light: &Light, p: DVec3, n: DVec3, eye: DVec3, rd: DVec3, phong: bool) -> DVec3 {
    let (rs, sn) = (DVec3::ONE, 32.0);
    let lp = light.position().expect("point light").as_dvec3();
    let d = (lp - p).length();
    let l = (lp - p) / d;
    let v = (eye - p).normalize();
    let [a, b, c] = light.attenuation.map(f64::from);
    let att = 1.0 / (a + b * d + c * d * d);
    let ln = l.dot(n);
    let spec = if ln <= 0.0 {
        0.0
    } else if phong {
        let r = 2.0 * ln * n - l;
        r.dot(v).max(0.0).powf(sn)
    } else {
        n.dot((l + v).normalize()).max(0.0).powf(sn)
    };
    let col = light.diffuse.as_dvec3();
    col * f64::from(light.k_ambient) * rd
        + (col * f64::from(light.k_diffuse) * rd * ln.max(0.0) + col * f64::from(light.k_specular) * rs * spec) * att
}

fn look(position: Vec3, target: Vec3) -> Camera {
    Camera { position, target, up: Vec3::Y, fov_y_deg: 50.0, near: 0.05 }
}

#[test]
fn plane_under_point_light_matches_s1_by_hand() {
    // Pixel colours of a lit plane against S1 computed from the ray-plane intersection.
    // If this fails, the image layout, the primary rays or some S1 factor is wrong.
    for (model, phong) in [(ShadingModel::Phong, true), (ShadingModel::BlinnPhong, false)] {
        let light = point_light(Vec3::new(0.7, 1.5, 0.4));
        let cam = look(Vec3::new(0.0, 3.0, 5.0), Vec3::ZERO);
        let s = scene(vec![(floor(0.0, 20.0), material(grey(), 1.0, model))], vec![light.clone()], cam);
        let (w, h) = (40, 30);
        let img = render(&s, &opts(w, h, 1));
        let eye = cam.position.as_dvec3();
        let mut checked = 0;
        for (i, j) in [(20, 15), (3, 27), (35, 20), (20, 29), (10, 12)] {
            let ray = primary_ray(&cam, w, h, i, j, 0.5, 0.5);
            assert!(ray.dir.y < 0.0, "test pixel must look at the floor");
            let t = -ray.origin.y / ray.dir.y;
            let p = ray.at(t);
            let expect = s1_by_hand(&light, p, DVec3::Y, eye, DVec3::splat(0.4), phong);
            let got = img.pixel(i, j).expect("in image");
            assert!((got - expect).length() < 1e-5, "{model:?} ({i},{j}): {got:?} vs {expect:?}");
            assert_eq!(img.hit_object[(j * w + i) as usize], Some(0));
            checked += 1;
        }
        assert_eq!(checked, 5);
        // Top rows see the sky: the camera looks down at 31° with a 50° field of view.
        assert_eq!(img.pixel(20, 0), Some(s.background.as_dvec3()));
    }
}

#[test]
fn phong_and_blinn_images_differ_at_the_highlight() {
    // Same scene, two models: the highlight must differ (Blinn's lobe is wider for the same sn).
    // If this fails, the material's model is ignored.
    let light = point_light(Vec3::new(0.0, 1.0, 0.0));
    let cam = look(Vec3::new(0.0, 1.0, 2.0), Vec3::new(0.0, 0.0, 0.0));
    let mk = |m| scene(vec![(floor(0.0, 20.0), material(grey(), 1.0, m))], vec![light.clone()], cam);
    let a = render(&mk(ShadingModel::Phong), &opts(32, 32, 1));
    let b = render(&mk(ShadingModel::BlinnPhong), &opts(32, 32, 1));
    let max_diff = a.pixels.iter().zip(&b.pixels).map(|(x, y)| (*x - *y).abs().max_element()).fold(0.0, f64::max);
    assert!(max_diff > 0.1, "max difference {max_diff}");
}

#[test]
fn two_sided_back_face_is_lit_from_behind() {
    // Camera and light below a plane whose normals point up: the GPU flips the normal for back
    // faces, so diffuse light must appear. If this fails, back faces are shaded with n·l < 0.
    let light = point_light(Vec3::new(0.0, -1.0, 0.0));
    let cam = look(Vec3::new(0.0, -2.0, 0.01), Vec3::ZERO);
    let s = scene(vec![(floor(0.0, 5.0), material(grey(), 1.0, ShadingModel::Phong))], vec![light.clone()], cam);
    let img = render(&s, &opts(9, 9, 1));
    let c = img.pixel(4, 4).expect("centre");
    let ambient = 0.125 * 0.4 * light.ambient.as_dvec3();
    assert!(c.x > 3.0 * ambient.x, "{c:?}");
}

/// Convex hull (counter-clockwise) of 2D points, Andrew's monotone chain.
fn hull(mut p: Vec<DVec2>) -> Vec<DVec2> {
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut lower: Vec<DVec2> = Vec::new();
    for &q in &p {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], q) <= 0.0 {
            lower.pop();
        }
        lower.push(q);
    }
    let mut upper: Vec<DVec2> = Vec::new();
    for &q in p.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], q) <= 0.0 {
            upper.pop();
        }
        upper.push(q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Signed distance from `q` to a CCW convex polygon's boundary (negative inside).
fn polygon_distance(poly: &[DVec2], q: DVec2) -> f64 {
    let mut inside = true;
    let mut best = f64::INFINITY;
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        if (b - a).perp_dot(q - a) < 0.0 {
            inside = false;
        }
        let t = ((q - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
        best = best.min((a + (b - a) * t - q).length());
    }
    if inside { -best } else { best }
}

/// The floor hit straight below (x, z), found from underneath so casters above cannot get in
/// the way.
fn floor_receiver(r: &Reference, x: f64, z: f64) -> Receiver {
    let ray = Ray::new(DVec3::new(x, -1.0, z), DVec3::Y);
    let hit = r.tracer.intersect_filtered(&ray, 1.5, |h| h.object == 0).expect("floor below");
    r.receiver(&hit, ray.dir)
}

#[test]
fn box_shadow_matches_projected_outline() {
    // A floating box's shadow from a point light is the convex hull of its corners projected
    // onto the floor. If this fails, shadow rays miss casters, hit the receiver itself, or
    // stop at the wrong end of the segment.
    let lp = Vec3::new(0.7, 5.0, 0.3);
    let (bmin, bmax) = (Vec3::new(-0.5, 1.0, -0.4), Vec3::new(0.6, 1.8, 0.5));
    let s = scene(
        vec![
            (floor(0.0, 20.0), material(grey(), 1.0, ShadingModel::Phong)),
            (cuboid(bmin, bmax), material(grey(), 1.0, ShadingModel::Phong)),
        ],
        vec![point_light(lp)],
        Camera::default(),
    );
    let r = Reference::new(&s, Options::default());
    let l = lp.as_dvec3();
    let mut corners = Vec::new();
    for k in 0..8 {
        let c = DVec3::new(
            if k & 1 == 0 { bmin.x } else { bmax.x } as f64,
            if k & 2 == 0 { bmin.y } else { bmax.y } as f64,
            if k & 4 == 0 { bmin.z } else { bmax.z } as f64,
        );
        let t = l.y / (l.y - c.y);
        let f = l + (c - l) * t;
        corners.push(DVec2::new(f.x, f.z));
    }
    let poly = hull(corners);
    let occ = r.occluders();
    let (mut inside, mut outside) = (0, 0);
    for a in 0..60 {
        for b in 0..60 {
            let (x, z) = (-2.0 + a as f64 * 0.0671, -2.0 + b as f64 * 0.0671);
            let d = polygon_distance(&poly, DVec2::new(x, z));
            if d.abs() < 1e-3 {
                continue;
            }
            let vis = occ.point_visibility(&s.lights[0], &floor_receiver(&r, x, z));
            assert_eq!(vis.blocked == 1.0, d < 0.0, "({x}, {z}) distance {d}");
            if d < 0.0 { inside += 1 } else { outside += 1 }
        }
    }
    assert!(inside > 100 && outside > 100, "{inside} {outside}");
}

#[test]
fn shadowed_pixel_gets_reduced_ambient_only() {
    // A floor point under an opaque box: exactly reduce·R_a·k_a·R_d. If this fails, shadowed
    // lights still add diffuse/specular or reduce is applied wrongly (S7).
    let lp = Vec3::new(0.0, 4.0, 0.0);
    let cam = look(Vec3::new(0.0, 6.0, 0.001), Vec3::ZERO);
    let mut s = scene(
        vec![
            (floor(0.0, 20.0), material(grey(), 1.0, ShadingModel::Phong)),
            (cuboid(Vec3::new(-0.5, 1.0, -0.5), Vec3::new(0.5, 1.2, 0.5)), material(grey(), 1.0, ShadingModel::Phong)),
        ],
        vec![point_light(lp)],
        cam,
    );
    s.shadows.reduce = 0.3;
    // The box hides its own shadow from above, so shade a floor point under it directly.
    let r = Reference::new(&s, Options::default());
    let ray = Ray::new(DVec3::new(0.05, 3.0, 0.02), DVec3::new(0.03, -1.0, 0.01).normalize());
    let hit = r.tracer.intersect_filtered(&ray, 10.0, |h| h.object == 0).expect("floor");
    let p = ray.at(hit.t);
    assert!(p.x.abs() < 0.45 && p.z.abs() < 0.45, "under the umbra: {p:?}");
    let c = r.shade(&hit, ray.dir, (0, 0, 0));
    let expect = 0.3 * 0.125 * 0.4 * s.lights[0].ambient.as_dvec3();
    assert!((c - expect).length() < 1e-6, "{c:?} vs {expect:?}");
    // With shadows off, the same point is fully lit.
    let r = Reference::new(&s, Options { shadows: false, ..Options::default() });
    let lit = r.shade(&hit, ray.dir, (0, 0, 0));
    assert!(lit.x > 10.0 * expect.x);
}

#[test]
fn s9_through_one_and_two_slabs() {
    // Light through thin transparent boxes: each face crossed is one S9 layer, applied from the
    // light down. If this fails, layers are missed, double counted, or composed out of order.
    let lp = Vec3::new(0.0, 5.0, 0.0);
    let red = Vec3::new(1.0, 0.1, 0.0);
    let green = Vec3::new(0.0, 1.0, 0.2);
    let (a1, a2) = (0.3, 0.6);
    let s = scene(
        vec![
            (floor(0.0, 20.0), material(grey(), 1.0, ShadingModel::Phong)),
            (cuboid(Vec3::new(-1.0, 1.0, -1.0), Vec3::new(1.0, 1.1, 1.0)), material(red, a1, ShadingModel::Phong)),
            (cuboid(Vec3::new(-1.0, 2.0, -1.0), Vec3::new(1.0, 2.1, 1.0)), material(green, a2, ShadingModel::Phong)),
        ],
        vec![point_light(lp)],
        Camera::default(),
    );
    let light = &s.lights[0];
    let c0 = LightColours::of(light);
    let (red, green) = (red.as_dvec3(), green.as_dvec3());
    let (a1, a2) = (f64::from(a1), f64::from(a2));
    let r = Reference::new(&s, Options::default());
    let rec = floor_receiver(&r, 0.1, -0.2);
    let got = r.occluders().point_visibility(light, &rec);
    let expect = c0.through(green, a2).through(green, a2).through(red, a1).through(red, a1);
    assert_eq!(got.blocked, 0.0);
    assert!((got.through.diffuse - expect.diffuse).length() < 1e-12, "{:?} vs {:?}", got.through, expect);
    assert!((got.through.ambient - expect.ambient).length() < 1e-12);
    // Composition order matters here, so the check above can see an order mistake.
    let wrong = c0.through(red, a1).through(red, a1).through(green, a2).through(green, a2);
    assert!((wrong.diffuse - expect.diffuse).length() > 1e-3);
    // Hand-expanded S9 for one layer, to pin `through` to the formula itself.
    let one = (1.0 - a2) * (c0.diffuse * (1.0 - a2) + green * a2);
    assert!((c0.through(green, a2).diffuse - one).length() < 1e-15);

    // One slab: take the green one out of the shadow casters.
    let mut s1 = s.clone();
    s1.objects[2].casts_shadows = false;
    let r1 = Reference::new(&s1, Options::default());
    let got = r1.occluders().point_visibility(light, &floor_receiver(&r1, 0.1, -0.2));
    let expect = c0.through(red, a1).through(red, a1);
    assert!((got.through.specular - expect.specular).length() < 1e-12);

    // The floor's shaded colour uses the transmitted colours for all three terms.
    let ray = Ray::new(DVec3::new(0.1, -1.0, -0.2), DVec3::Y);
    let hit = r1.tracer.intersect_filtered(&ray, 1.5, |h| h.object == 0).expect("floor");
    let (sp, _) = r1.surface_point(&hit, DVec3::new(0.0, -1.0, 0.0));
    let shaded = r1.shade(&hit, DVec3::new(0.0, -1.0, 0.0), (0, 0, 0));
    let by_hand = shade_light(light, &sp, &Visibility { blocked: 0.0, through: expect }, 0.5);
    assert!((shaded - by_hand).length() < 1e-12);

    // A point on the red slab's underside ignores its own object: only green's two faces count.
    let up = Ray::new(DVec3::new(0.3, 0.5, 0.3), DVec3::Y);
    let hit = r.tracer.intersect(&up, 10.0).expect("red underside");
    assert_eq!(hit.object, 1);
    let got = r.occluders().point_visibility(light, &r.receiver(&hit, up.dir));
    let expect = c0.through(green, a2).through(green, a2);
    assert!((got.through.diffuse - expect.diffuse).length() < 1e-12, "{:?} vs {:?}", got.through, expect);
}

#[test]
fn opaque_shadow_ignores_transparency() {
    // S9: under an opaque caster, a transparent layer above it changes nothing.
    let s = scene(
        vec![
            (floor(0.0, 20.0), material(grey(), 1.0, ShadingModel::Phong)),
            (cuboid(Vec3::new(-1.0, 1.0, -1.0), Vec3::new(1.0, 1.1, 1.0)), material(grey(), 1.0, ShadingModel::Phong)),
            (cuboid(Vec3::new(-1.0, 2.0, -1.0), Vec3::new(1.0, 2.1, 1.0)), material(Vec3::X, 0.5, ShadingModel::Phong)),
        ],
        vec![point_light(Vec3::new(0.0, 5.0, 0.0))],
        Camera::default(),
    );
    let r = Reference::new(&s, Options::default());
    let v = r.occluders().point_visibility(&s.lights[0], &floor_receiver(&r, 0.0, 0.0));
    assert_eq!(v, Visibility::shadowed(&s.lights[0]));
}

/// Fraction of a disk cut off by a chord at `o` radii from the centre (o ∈ [0, 1]).
fn segment_fraction(o: f64) -> f64 {
    let o = o.clamp(0.0, 1.0);
    (o.acos() - o * (1.0 - o * o).sqrt()) / std::f64::consts::PI
}

#[test]
fn penumbra_of_a_spherical_light_behind_an_edge() {
    // A sphere light of radius r at height H over a straight edge at height h: the penumbra on
    // the floor spans |x| ≤ r·h/√((H−h)² − r²) (similar triangles, exactly for tangent planes),
    // and inside it the blocked fraction is the disk segment beyond the edge's plane. If this
    // fails, area-light samples are not spread over the sphere's solid angle or are biased.
    let (big_h, h, r) = (3.0f64, 1.0f64, 0.2f64);
    let mut occluder = Mesh::default();
    push_face(&mut occluder, Vec3::new(-5.0, h as f32, 0.0), Vec3::Z * 5.0, Vec3::X * 5.0);
    let s = scene(
        vec![
            (floor(0.0, 20.0), material(grey(), 1.0, ShadingModel::Phong)),
            (occluder, material(grey(), 1.0, ShadingModel::Phong)),
        ],
        vec![point_light(Vec3::new(0.0, big_h as f32, 0.0))],
        Camera::default(),
    );
    let rf = Reference::new(&s, Options::default());
    let occ = rf.occluders();
    let edge = r * h / ((big_h - h).powi(2) - r * r).sqrt();
    assert!((edge - 2.0 * r * h / (big_h - h) / 2.0).abs() < 0.002, "near the similar-triangles width");
    let frac = |x: f64, n: u32, seed: u64| {
        let mut rng = Rng::new(seed);
        occ.sphere_visibility(&s.lights[0], &floor_receiver(&rf, x, 0.3), r, n, &mut rng).blocked
    };
    // Outside the penumbra: all or nothing.
    assert_eq!(frac(1.05 * edge, 256, 1), 0.0);
    assert_eq!(frac(-1.05 * edge, 256, 2), 1.0);
    assert_eq!(frac(0.5, 64, 3), 0.0);
    assert_eq!(frac(-0.5, 64, 4), 1.0);
    // Just inside: partial.
    let f = frac(0.9 * edge, 1024, 5);
    assert!(f > 0.0 && f < 0.1, "{f}");
    let f = frac(-0.9 * edge, 1024, 6);
    assert!(f < 1.0 && f > 0.9, "{f}");
    // The profile: distance of the light centre from the plane through the edge and the point.
    for (k, x) in [-0.5, -0.25, 0.0, 0.25, 0.5].map(|t| t * edge).into_iter().enumerate() {
        let dist = x.abs() * (big_h - h) / (h * h + x * x).sqrt();
        let d = (x * x + big_h * big_h).sqrt();
        let o = (dist / d).asin() / (r / d).asin();
        let lit_side = segment_fraction(o);
        let expect = if x >= 0.0 { lit_side } else { 1.0 - lit_side };
        let got = frac(x, 1024, 10 + k as u64);
        assert!((got - expect).abs() < 0.03, "x = {x}: {got} vs {expect}");
    }
}

#[test]
fn transparent_layers_composite_far_to_near() {
    // A transparent box in front of an opaque floor, seen through both its faces:
    // c = α·front + (1 − α)·(α·back + (1 − α)·floor). If this fails, layers are blended in the
    // wrong order, or a face is dropped.
    let cam = look(Vec3::new(0.0, 4.0, 0.01), Vec3::ZERO);
    let alpha = 0.4f32;
    let s = scene(
        vec![
            (floor(0.0, 20.0), material(grey(), 1.0, ShadingModel::Phong)),
            (
                cuboid(Vec3::new(-1.0, 1.0, -1.0), Vec3::new(1.0, 2.0, 1.0)),
                material(Vec3::new(0.9, 0.1, 0.1), alpha, ShadingModel::Phong),
            ),
        ],
        vec![point_light(Vec3::new(2.0, 5.0, 1.0))],
        cam,
    );
    let img = render(&s, &opts(16, 16, 1));
    let r = Reference::new(&s, opts(16, 16, 1));
    let ray = primary_ray(&cam, 16, 16, 8, 8, 0.5, 0.5);
    let hits = r.tracer.all_hits(&ray, f64::INFINITY);
    assert_eq!(hits.iter().map(|h| h.object).collect::<Vec<_>>(), vec![1, 1, 0]);
    let sh = |h: &Hit| r.shade(h, ray.dir, (0, 0, 0));
    let a = f64::from(alpha);
    let expect = a * sh(&hits[0]) + (1.0 - a) * (a * sh(&hits[1]) + (1.0 - a) * sh(&hits[2]));
    let got = img.pixel(8, 8).expect("centre");
    assert!((got - expect).length() < 1e-12, "{got:?} vs {expect:?}");
    assert_eq!(img.hit_object[8 * 16 + 8], Some(1));
    // The floor under the transparent box is tinted, not black: transparency casts no opaque shadow.
    let v = r.occluders().point_visibility(&s.lights[0], &r.receiver(&hits[2], ray.dir));
    assert_eq!(v.blocked, 0.0);
}

#[test]
fn coverage_purity_marks_edges() {
    // A quad on the background covering the left half of the image exactly up to pixel column
    // 8's middle: column 8 is impure at spp 4, the others pure. If this fails, edge masks
    // would hide the wrong pixels in GPU comparisons.
    let cam =
        Camera { position: Vec3::new(0.0, 0.0, 1.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 90.0, near: 0.01 };
    // At z = 0 the view spans x ∈ [-1, 1] over 16 pixels; pixel 8 spans [0, 0.125].
    let mut quad = Mesh::default();
    push_face(&mut quad, Vec3::new(-0.9375, 0.0, 0.0), Vec3::X, Vec3::Y * 5.0);
    let s = scene(vec![(quad, material(grey(), 1.0, ShadingModel::Phong))], vec![], cam);
    let img = render(&s, &opts(16, 16, 4));
    for i in 0..16u32 {
        let k = (8 * 16 + i) as usize;
        assert_eq!(img.pure[k], i != 8, "column {i}");
        assert_eq!(img.hit_object[k], if i <= 8 { Some(0) } else { None }, "column {i}");
    }
    // spp 4, column 8: samples at x offsets 0.375, 0.875, 0.125, 0.625 of [0, 0.125]; the edge at
    // 0.0625 (offset 0.5) splits them 2/2: colour halfway between background and ambient-only
    // black quad (no lights: the quad is black).
    let c = img.pixel(8, 8).expect("edge pixel");
    assert!((c - 0.5 * s.background.as_dvec3()).length() < 1e-9, "{c:?}");
}

#[test]
fn no_nan_at_a_light_or_with_zero_normals() {
    // A light lying on the floor and a mesh with zero normals: every pixel finite (S20).
    let mut zero = floor(0.5, 0.5);
    zero.normals.iter_mut().for_each(|n| *n = Vec3::ZERO);
    let mut light = point_light(Vec3::new(0.0, 0.0, 0.0));
    light.attenuation = [0.0, 0.0, 1.0];
    let cam = look(Vec3::new(0.0, 3.0, 0.001), Vec3::ZERO);
    let s = scene(
        vec![
            (floor(0.0, 5.0), material(grey(), 1.0, ShadingModel::BlinnPhong)),
            (zero, material(grey(), 0.5, ShadingModel::Phong)),
        ],
        vec![light],
        cam,
    );
    let img = render(&s, &opts(17, 17, 4));
    assert!(img.pixels.iter().all(|p| p.is_finite()));
    // The exact point under the light.
    let r = Reference::new(&s, Options::default());
    let ray = Ray::new(DVec3::new(0.0, 1.0, 0.0), DVec3::NEG_Y);
    let hit = r.tracer.intersect_filtered(&ray, 2.0, |h| h.object == 0).expect("floor");
    assert!(r.shade(&hit, ray.dir, (0, 0, 0)).is_finite());
    assert!(img.to_rgba_f32().iter().all(|v| v.is_finite()));
}

#[test]
fn spot_cone_limits_light_and_outside_is_unshadowed() {
    // Inside the inner cone the spot acts as a point light; outside the outer cone only its
    // ambient remains, and no shadow is cast there (S12). If this fails, the cone or its
    // shadow rule is wrong.
    let pos = Vec3::new(0.0, 3.0, 0.0);
    let mut spot = point_light(pos);
    spot.kind = LightKind::Spot { position: pos, direction: Vec3::NEG_Y, inner_deg: 10.0, outer_deg: 20.0 };
    let s = scene(
        vec![
            (floor(0.0, 20.0), material(grey(), 1.0, ShadingModel::Phong)),
            (cuboid(Vec3::new(2.0, 0.5, -0.5), Vec3::new(2.5, 5.0, 0.5)), material(grey(), 1.0, ShadingModel::Phong)),
        ],
        vec![spot.clone()],
        Camera::default(),
    );
    let r = Reference::new(&s, Options::default());
    let shade_at = |x: f64| {
        let ray = Ray::new(DVec3::new(x, -1.0, 0.0), DVec3::Y);
        let hit = r.tracer.intersect_filtered(&ray, 1.5, |h| h.object == 0).expect("floor");
        // Shade as if seen from above, so the normal faces the light.
        r.shade(&hit, DVec3::NEG_Y, (0, 0, 0))
    };
    let mut as_point = spot.clone();
    as_point.kind = LightKind::Point { position: pos };
    let sp = SurfacePoint {
        position: DVec3::new(0.2, 0.0, 0.0),
        normal: DVec3::Y,
        view: DVec3::Y,
        diffuse: DVec3::splat(0.4),
        specular: DVec3::ONE,
        shininess: 32.0,
        model: ShadingModel::Phong,
    };
    let inside = shade_at(0.2);
    let point = shade_light(&as_point, &sp, &Visibility::lit(&as_point), 0.5);
    assert!((inside - point).length() < 1e-6, "{inside:?} vs {point:?}");
    // x = 4: 53° off axis, outside the cone, behind the pillar: full ambient, not reduced.
    let outside = shade_at(4.0);
    let amb = 0.125 * 0.4 * spot.ambient.as_dvec3();
    assert!((outside - amb).length() < 1e-6, "{outside:?} vs {amb:?}");
}

#[test]
fn render_is_deterministic_with_area_lights() {
    // Same options, same image, whatever rayon's scheduling. If this fails, sampling depends
    // on thread order.
    let s = scene(
        vec![
            (floor(0.0, 20.0), material(grey(), 1.0, ShadingModel::Phong)),
            (cuboid(Vec3::new(-0.5, 0.5, -0.5), Vec3::new(0.5, 1.0, 0.5)), material(grey(), 1.0, ShadingModel::Phong)),
        ],
        vec![point_light(Vec3::new(0.5, 3.0, 0.5))],
        look(Vec3::new(0.0, 4.0, 3.0), Vec3::ZERO),
    );
    let o = Options { light_radius: vec![Some(0.3)], light_samples: 16, ..opts(24, 24, 2) };
    let a = render(&s, &o);
    let b = render(&s, &o);
    assert_eq!(a, b);
    assert_eq!(a.to_rgba_f32().len(), 24 * 24 * 4);
}

/// A ~10k-triangle scene: a floor, a finely tessellated sphere and a transparent box, two lights.
fn ten_k_triangle_scene() -> Scene {
    scene(
        vec![
            (floor(0.0, 20.0), material(grey(), 1.0, ShadingModel::BlinnPhong)),
            (
                sphere(Vec3::new(0.0, 1.0, 0.0), 1.0, 72, 70),
                material(Vec3::new(1.0, 0.89, 0.52), 1.0, ShadingModel::BlinnPhong),
            ),
            (
                cuboid(Vec3::new(1.2, 0.0, 0.5), Vec3::new(2.0, 1.5, 1.3)),
                material(Vec3::X, 0.2, ShadingModel::BlinnPhong),
            ),
        ],
        vec![point_light(Vec3::new(2.0, 4.0, 2.0)), point_light(Vec3::new(-2.0, 3.0, 1.0))],
        look(Vec3::new(0.0, 2.0, 6.0), Vec3::new(0.0, 0.7, 0.0)),
    )
}

// If this fails, the BVH prunes too little (a broken split, bounds or traversal order): the
// reference would still be right, only as slow as brute force. Its work is bounded, not timed: a
// nearest-hit search over the primary rays tests on average under 2 % of the triangles.
#[test]
fn bvh_tests_a_small_share_of_the_triangles() {
    let s = ten_k_triangle_scene();
    let r = Reference::new(&s, opts(64, 64, 1));
    assert!(r.tracer.triangle_count() > 9_000);
    let (w, h) = (64u32, 64u32);
    let tested: usize = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| r.tracer.triangles_tested(&primary_ray(&s.camera, w, h, x, y, 0.5, 0.5), f64::INFINITY))
        .sum();
    let mean = tested as f64 / f64::from(w * h);
    println!("mean triangles tested per primary ray: {mean:.1} of {}", r.tracer.triangle_count());
    assert!(mean < 0.02 * r.tracer.triangle_count() as f64, "{mean:.1} triangles per ray: the BVH prunes too little");
}

/// A timing report, not a test of speed: run with `--release -- --ignored --nocapture`.
#[test]
#[ignore = "a timing report: run with --release -- --ignored --nocapture"]
fn speed_256_spp4_10k_triangles() {
    let s = ten_k_triangle_scene();
    let start = std::time::Instant::now();
    let r = Reference::new(&s, opts(256, 256, 4));
    let built = start.elapsed();
    let img = r.render();
    let total = start.elapsed();
    println!(
        "{} triangles: BVH {:?}, render 256x256 spp4 {:?} on {} threads",
        r.tracer.triangle_count(),
        built,
        total - built,
        rayon::current_num_threads()
    );
    assert!(img.pixels.iter().all(|p| p.is_finite()));
}

#[test]
fn smooth_terminator_removes_facet_self_shadowing() {
    // A tessellated sphere under a point light: with exact polygon visibility, points whose
    // shading normal faces the light (n·l > 0.1) but whose facet tilts away are shadowed by
    // neighbouring facets (the dotted terminator); with the smooth-terminator origin none are.
    // If this fails, the lift is missing, points the wrong way, or the option is ignored.
    let light = point_light(Vec3::new(3.0, 1.0, 0.5));
    let s = scene(
        vec![(sphere(Vec3::ZERO, 1.0, 16, 8), material(grey(), 1.0, ShadingModel::Phong))],
        vec![light.clone()],
        look(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO),
    );
    let count = |smooth: bool| {
        let r = Reference::new(&s, Options { smooth_terminator: smooth, ..Options::default() });
        let occ = r.occluders();
        let mut bad = 0;
        let mut lit = 0;
        for a in 0..80 {
            for b in 0..80 {
                let ray = primary_ray(&s.camera, 80, 80, a, b, 0.5, 0.5);
                let Some(hit) = r.tracer.intersect(&ray, f64::INFINITY) else {
                    continue;
                };
                let geom = r.tracer.surface(&s, &hit, ray.dir);
                let l = (light.position().expect("point").as_dvec3() - geom.position).normalize();
                if geom.shading_normal.dot(l) > 0.1 {
                    lit += 1;
                    if occ.point_visibility(&light, &r.receiver(&hit, ray.dir)).blocked > 0.0 {
                        bad += 1;
                    }
                }
            }
        }
        assert!(lit > 200, "{lit}");
        bad
    };
    assert!(count(false) > 0, "exact polygon visibility should show the artefact here");
    assert_eq!(count(true), 0);
}
