//! Light views for shadow mapping (S12), pure maths testable without a GPU: a perspective
//! frustum for each spot light (its outer cone), six 90°-plus-margin faces for each point light,
//! and a texel-snapped orthographic box for each directional light, either around the whole
//! scene (`views_of`) or fitted to what a camera sees of it (`views_for_camera`). Also each
//! light's range: the distance beyond which its attenuated contribution is below half an 8-bit
//! step.
//!
//! Depth is reversed in every view (1 at the near plane, 0 at the far plane) with a float depth
//! buffer, the scheme that keeps precision at distance; beyond the far plane reads as lit.

use glam::{DVec3, Mat4, Vec3};

use super::bounds::Aabb;
use super::cascades::{self, CascadeSlice};
use super::constants::POINT_LIGHT_VIEWS;
use crate::scene::{Camera, Light, LightKind, Scene};

/// Faces of a point light, in the order the shader picks them by major axis: +X, −X, +Y, −Y, +Z, −Z.
pub const CUBE_FACES: [(Vec3, Vec3); POINT_LIGHT_VIEWS as usize] = [
    (Vec3::X, Vec3::NEG_Y),
    (Vec3::NEG_X, Vec3::NEG_Y),
    (Vec3::Y, Vec3::Z),
    (Vec3::NEG_Y, Vec3::NEG_Z),
    (Vec3::Z, Vec3::NEG_Y),
    (Vec3::NEG_Z, Vec3::NEG_Y),
];

/// The largest filter footprint, in texels from the centre tap, that any filter reads (PCF 7 =
/// 3 texels + 1 for bilinear taps, Poisson and PCSS are clamped to it), plus the normal offset.
pub const MAX_FILTER_TEXELS: f32 = 8.0;
// The widest filter (constants.rs) plus the bilinear tap and the normal offset fits the margin.
const _: () = assert!(super::constants::MAX_FILTER_RADIUS_TEXELS + 2 == MAX_FILTER_TEXELS as u32);

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Perspective with a square field of view of `fov_rad`.
    Perspective { fov_rad: f32 },
    /// Orthographic, `width` world units across.
    Orthographic { width: f32 },
}

/// One layer's view of one light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightView {
    pub light: usize,
    /// Cube face (0..6) for point lights, 0 otherwise.
    pub face: u32,
    pub view: Mat4,
    pub view_proj: Mat4,
    pub projection: Projection,
    pub near: f32,
    pub far: f32,
    /// Light-space position of the view (for sorting transparent casters from the light).
    pub origin: Vec3,
    /// A directional light's cascade: the slice of the camera's view depth this view serves.
    pub cascade: Option<CascadeSlice>,
}

impl LightView {
    /// Distance from the light along the view axis of a depth stored in this view's map
    /// (reversed Z: 1 at `near`, 0 at `far`); `depth_to_distance` in shaders/include/depth.glsl.
    pub fn distance_at_depth(&self, depth: f32) -> f32 {
        let (n, f) = (self.near, self.far);
        match self.projection {
            Projection::Perspective { .. } => n * f / (depth * (f - n) + n).max(1e-30),
            Projection::Orthographic { .. } => f - depth * (f - n),
        }
    }

    /// World size of one texel of a map of `resolution` at world point `p`.
    pub fn texel_world_at(&self, p: Vec3, resolution: u32) -> f32 {
        self.texel_world(-self.view.transform_point3(p).z, resolution)
    }

    /// World size of one texel at distance `d` along the view axis, for a map of `resolution`.
    pub fn texel_world(&self, d: f32, resolution: u32) -> f32 {
        match self.projection {
            Projection::Perspective { fov_rad } => 2.0 * d * (fov_rad * 0.5).tan() / resolution as f32,
            Projection::Orthographic { width } => width / resolution as f32,
        }
    }
}

/// Reversed-Z perspective with a finite far plane: depth 1 at `near`, 0 at `far`.
pub fn perspective_reversed(fov_rad: f32, near: f32, far: f32) -> Mat4 {
    // glam maps its z_near to 0 and z_far to 1; swapping them reverses the range. y is flipped
    // as in the camera's projection, so triangles keep the same winding in every view.
    let mut p = Mat4::perspective_rh(fov_rad, 1.0, far, near);
    p.y_axis.y = -p.y_axis.y;
    p
}

/// Reversed-Z orthographic box: depth 1 at `near`, 0 at `far`.
pub fn orthographic_reversed(half: f32, near: f32, far: f32) -> Mat4 {
    let mut p = Mat4::orthographic_rh(-half, half, -half, half, far, near);
    p.y_axis.y = -p.y_axis.y;
    p
}

/// The light's explicit `range`, or else the distance at which its contribution falls below half
/// an 8-bit step of its brightest channel (an upper bound on diffuse + specular for surface
/// colours ≤ 1); infinite for directional lights and lights without distance falloff.
pub fn light_range(light: &Light) -> f32 {
    if matches!(light.kind, LightKind::Directional { .. }) {
        return f32::INFINITY;
    }
    // An explicit range windows the direct term to exactly zero there.
    if let Some(r) = light.range {
        return r;
    }
    let brightest = (light.diffuse * light.k_diffuse + light.specular * light.k_specular).max_element();
    let [a, b, c] = light.attenuation;
    // Solve a + b·d + c·d² = brightest / (0.5 / 255).
    let target = brightest * 510.0;
    if target <= a {
        return 0.0;
    }
    if c > 0.0 {
        let disc = b * b + 4.0 * c * (target - a);
        (-b + disc.sqrt()) / (2.0 * c)
    } else if b > 0.0 {
        (target - a) / b
    } else {
        f32::INFINITY
    }
}

fn up_for(dir: Vec3) -> Vec3 {
    if dir.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y }
}

/// Field of view of a face that covers 90° plus `margin_texels` on every side, so filter taps
/// near a face edge still land inside that face's map (seamless across faces).
pub fn cube_face_fov(resolution: u32, margin_texels: f32) -> f32 {
    2.0 * (1.0 + 2.0 * margin_texels / resolution as f32).atan()
}

/// The views of light `index` for a map of `resolution` texels; `bounds` is the scene's sphere
/// (`SceneBounds::scene_sphere`, from the object boxes the caller computed once).
/// Spot cones wider than this (outer half-angle, degrees) are rendered as a point light's six
/// cube faces instead of one frustum: one perspective view's texels grow as 1 / cos² of the
/// angle off its axis (×4 at 60°, ×131 at 85°), the faces' at most ×3 at their corners, so the
/// shadows near a wide cone's edge keep their detail (docs/ACCURACY.md, "Wide spot cones").
/// The faces the cone cannot reach see no receiver that looks them up (the shader tests the
/// cone first) and are empty where nothing casts into them.
pub const WIDE_SPOT_DEGREES: f32 = 60.0;

/// A point light's six cube faces at `position` (`CUBE_FACES` order), and a wide spot's.
fn cube_views(index: usize, position: Vec3, far: f32, resolution: u32) -> Vec<LightView> {
    let fov = cube_face_fov(resolution, MAX_FILTER_TEXELS);
    CUBE_FACES
        .iter()
        .enumerate()
        .map(|(face, &(dir, up))| perspective_view((index, face as u32), position, (dir, up), fov, far))
        .collect()
}

/// View `face` of light `index`: from `position` along `dir` (`up` its up), `fov` wide, out to
/// `far` (the near plane at 1e-4 of it).
fn perspective_view(
    (index, face): (usize, u32),
    position: Vec3,
    (dir, up): (Vec3, Vec3),
    fov: f32,
    far: f32,
) -> LightView {
    let near = (far * 1e-4).max(1e-6);
    let view = Mat4::look_to_rh(position, dir, up);
    LightView {
        light: index,
        face,
        view,
        view_proj: perspective_reversed(fov, near, far) * view,
        projection: Projection::Perspective { fov_rad: fov },
        near,
        far,
        origin: position,
        cascade: None,
    }
}

pub fn views_of(scene: &Scene, index: usize, resolution: u32, scene_box: Aabb) -> Vec<LightView> {
    let light = &scene.lights[index];
    let bounds = scene_box.sphere();
    let (centre, radius) = bounds;
    match light.kind {
        LightKind::Spot { position, outer_deg, .. } if outer_deg > WIDE_SPOT_DEGREES => {
            cube_views(index, position, far_plane(light, position, centre, radius), resolution)
        }
        LightKind::Spot { position, direction, outer_deg, .. } => {
            let far = far_plane(light, position, centre, radius);
            // The cone plus the filter margin on each side.
            let half = outer_deg.to_radians().min(89.0f32.to_radians());
            let fov = 2.0 * (half.tan() * (1.0 + 2.0 * MAX_FILTER_TEXELS / resolution as f32)).atan();
            vec![perspective_view((index, 0), position, (direction, up_for(direction)), fov, far)]
        }
        LightKind::Point { position } => {
            cube_views(index, position, far_plane(light, position, centre, radius), resolution)
        }
        LightKind::Directional { direction } => {
            // A box around the whole scene, centred on it: it depends on neither the camera (so
            // shadow edges cannot shimmer as the camera moves) nor where the scene lies in the
            // world (its texel grid is the scene's own, so a scene moved anywhere casts the same
            // shadows: tests/gpu_far_origin.rs).
            let half = radius * (1.0 + 2.0 * MAX_FILTER_TEXELS / resolution as f32);
            let basis = Mat4::look_at_rh(Vec3::ZERO, direction, up_for(direction));
            let eye_light = basis.transform_point3(centre) + Vec3::new(0.0, 0.0, 2.0 * radius);
            let whole = orthographic_view(index, basis.inverse().transform_point3(eye_light), direction, half, radius);
            // Every cascade starts as the whole scene's box, until a camera fits it.
            let slices = cascades::slices_of(scene, index, scene_box);
            if slices.is_empty() {
                return vec![whole];
            }
            slices.into_iter().map(|s| LightView { cascade: Some(s), ..whole }).collect()
        }
    }
}

/// The fitted box's centre moves in steps of this many texels: a camera move re-renders a
/// directional map at most once per step, for a margin of half a step on each side.
pub const FIT_SNAP_TEXELS: f32 = 4.0;

/// The views of light `index` for a camera with aspect ratio `aspect` (width / height): as
/// `views_of`, except that a directional light's box is fitted to the part of `scene_box` that
/// the camera can see (its infinite frustum cut off by the scene's bounds) when that is smaller
/// than the whole scene. The box keeps the whole-scene depth range, so casters outside the camera's
/// view but between the light and the visible region still cast. It is stable: its half-width is
/// quantised to steps of 2^(1/4) and its centre snapped to `FIT_SNAP_TEXELS` texels in the
/// light's fixed basis, so it changes only when the visible region crosses a step, never by a
/// fraction of a texel (no shimmering edges).
///
/// `previous` (the views in use, one per cascade in order; empty for none) adds hysteresis: a
/// box is kept while it still holds its slice with the filter margin and is at most
/// `KEEP_WIDER` wider than a fresh fit (`keeps`), so a cascade re-renders when its slice leaves
/// the slack its box has, which grows with the box: a far cascade, metres wide per texel,
/// re-renders after tens of metres of camera travel instead of every snap step.
#[allow(clippy::too_many_arguments)]
pub fn views_for_camera(
    scene: &Scene,
    index: usize,
    resolution: u32,
    bounds: (Vec3, f32),
    scene_box: Aabb,
    camera: &Camera,
    aspect: f32,
    previous: &[LightView],
) -> Vec<LightView> {
    let whole = views_of(scene, index, resolution, scene_box);
    let LightKind::Directional { direction } = scene.lights[index].kind else { return whole };
    // Each cascade fitted to its slice of the view; one cascade, to all the camera sees. A
    // cascade's slice starts where the one before it starts handing over (its band): the lit
    // shader sends some of that band's pixels here (`cascade_of`), so they must be inside.
    let band_starts: Vec<Option<f32>> = whole.iter().map(|w| w.cascade.map(|c| c.band_start)).collect();
    whole
        .into_iter()
        .enumerate()
        .map(|(k, w)| {
            let (near, far) = match w.cascade {
                Some(s) => {
                    let start = k.checked_sub(1).and_then(|j| band_starts[j]).map_or(s.start, |b| b.min(s.start));
                    (f64::from(start), Some(f64::from(s.end)))
                }
                None => (f64::from(camera.near), None),
            };
            let points = visible_slice(camera, aspect, scene_box, near, far);
            let fresh = fitted_view(w, direction, &points, resolution, bounds);
            // The whole-scene box a cascade starts as is not kept: the first fit is the fresh one.
            match previous.get(k) {
                Some(old) if *old != w && keeps(old, &fresh, &points, resolution) => *old,
                _ => fresh,
            }
        })
        .collect()
}

/// How much wider than a fresh fit a kept box may be: two of the fit's size steps (2^(1/4) each),
/// so a camera moving towards what a cascade sees gets its finer box back soon.
pub const KEEP_WIDER: f32 = std::f32::consts::SQRT_2;

/// Whether the box `old` may stay in place of `fresh` (the box fitted now) for a slice whose
/// visible points are `points`: the same light, cascade and depth range, every point inside
/// `old` by the filter margin (`MAX_FILTER_TEXELS` texels), and `old` at most `KEEP_WIDER`
/// wider than `fresh`. No points (the slice sees nothing): keep.
pub fn keeps(old: &LightView, fresh: &LightView, points: &[DVec3], resolution: u32) -> bool {
    let (Projection::Orthographic { width: old_width }, Projection::Orthographic { width: fresh_width }) =
        (old.projection, fresh.projection)
    else {
        return false;
    };
    if (old.light, old.cascade, old.near, old.far) != (fresh.light, fresh.cascade, fresh.near, fresh.far)
        || old_width > fresh_width * KEEP_WIDER * (1.0 + 1e-5)
    {
        return false;
    }
    let inner = 0.5 * old_width - MAX_FILTER_TEXELS * old_width / resolution as f32;
    points.iter().all(|p| {
        let l = old.view.transform_point3(p.as_vec3());
        l.x.abs() <= inner && l.y.abs() <= inner
    })
}

/// `whole` (a directional light's view of the whole scene) fitted to `points` (what a camera, or
/// one cascade's slice of it, sees): `whole` itself where the points are none or the fit would
/// not be smaller.
fn fitted_view(whole: LightView, direction: Vec3, points: &[DVec3], resolution: u32, bounds: (Vec3, f32)) -> LightView {
    let (centre, radius) = bounds;
    let res = resolution as f32;
    let factor = 1.0 - (2.0 * MAX_FILTER_TEXELS + FIT_SNAP_TEXELS) / res;
    if points.is_empty() || factor < 0.5 {
        return whole;
    }
    let basis = Mat4::look_at_rh(Vec3::ZERO, direction, up_for(direction));
    let mut lo = Vec3::splat(f32::MAX);
    let mut hi = Vec3::splat(f32::MIN);
    for p in points {
        let l = basis.transform_point3(p.as_vec3());
        lo = lo.min(l);
        hi = hi.max(l);
    }
    let needed = 0.5 * (hi.x - lo.x).max(hi.y - lo.y);
    // Room for the filter margin and half a snap step on each side of the visible region.
    let half = (needed / factor).max(radius * 1e-4);
    let half = ((4.0 * half.log2()).ceil() * 0.25).exp2();
    let whole_half = radius * (1.0 + 2.0 * MAX_FILTER_TEXELS / res);
    if !half.is_finite() || half >= whole_half {
        return whole;
    }
    // Snapped on a grid anchored at the scene's centre, which moves with the scene: anchored at the
    // world's origin, the same scene placed elsewhere would see its texel grid shifted by a
    // fraction of a texel against its objects, and its shadow edges with it.
    let step = FIT_SNAP_TEXELS * 2.0 * half / res;
    let c = basis.transform_point3(centre);
    let mid = (lo + hi) * 0.5 - c;
    let eye_light =
        Vec3::new(c.x + (mid.x / step).round() * step, c.y + (mid.y / step).round() * step, c.z + 2.0 * radius);
    let eye = basis.inverse().transform_point3(eye_light);
    LightView { cascade: whole.cascade, ..orthographic_view(whole.light, eye, direction, half, radius) }
}

/// A directional light's view from `eye` along `direction`: a box `2·half` wide whose depth range
/// (from `radius`·1e-3 to 4·`radius`) holds a scene of bounding radius `radius` seen from
/// 2·`radius` away.
fn orthographic_view(light: usize, eye: Vec3, direction: Vec3, half: f32, radius: f32) -> LightView {
    // Along `direction` itself: `look_at_rh(eye, eye + direction)` would take the direction back
    // from a difference of two points ~1000 m out, tilting the box by 1e-4 rad (0.1 m here).
    let view = Mat4::look_to_rh(eye, direction, up_for(direction));
    let (near, far) = (radius * 1e-3, 4.0 * radius);
    LightView {
        light,
        face: 0,
        view,
        view_proj: orthographic_reversed(half, near, far) * view,
        projection: Projection::Orthographic { width: 2.0 * half },
        near,
        far,
        origin: eye,
        cascade: None,
    }
}

/// The corners of the camera's view inside `scene_box`: the convex polytope bounded by the
/// frustum's near and side planes, a far plane at the box's farthest corner (the camera's own far
/// plane is at infinity) and the box's six faces, as the points where three of its planes meet.
/// Empty when the camera sees nothing of the box.
pub fn visible_region(camera: &Camera, aspect: f32, scene_box: Aabb) -> Vec<DVec3> {
    visible_slice(camera, aspect, scene_box, f64::from(camera.near), None)
}

/// `visible_region` between the view depths `near` and `far` (`None`: the box's farthest
/// corner): what one cascade's slice of the view holds of the scene.
pub fn visible_slice(camera: &Camera, aspect: f32, scene_box: Aabb, near: f64, far: Option<f64>) -> Vec<DVec3> {
    let (lo, hi) = (scene_box.lo.as_dvec3(), scene_box.hi.as_dvec3());
    if lo.x > hi.x || aspect.is_nan() || aspect <= 0.0 {
        return Vec::new();
    }
    let pos = camera.position.as_dvec3();
    let f = camera.forward().as_dvec3();
    let r = f.cross(camera.up.as_dvec3()).normalize_or(DVec3::X);
    let u = r.cross(f);
    let tan_y = (f64::from(camera.fov_y_deg).to_radians() * 0.5).tan();
    let tan_x = tan_y * f64::from(aspect);
    let corners = (0..8).map(|k| {
        DVec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    });
    let box_far = corners.map(|c| (c - pos).dot(f)).fold(f64::MIN, f64::max);
    let far = far.map_or(box_far, |d| d.min(box_far));
    if far <= near {
        return Vec::new();
    }
    // Planes n·x + d >= 0 inside, unit normals.
    let through = |n: DVec3| {
        let n = n.normalize();
        (n, -n.dot(pos))
    };
    let planes = [
        (f, -(f.dot(pos) + near)),
        (-f, f.dot(pos) + far),
        through(f * tan_x - r),
        through(f * tan_x + r),
        through(f * tan_y - u),
        through(f * tan_y + u),
        (DVec3::X, -lo.x),
        (DVec3::NEG_X, hi.x),
        (DVec3::Y, -lo.y),
        (DVec3::NEG_Y, hi.y),
        (DVec3::Z, -lo.z),
        (DVec3::NEG_Z, hi.z),
    ];
    let eps = 1e-9 * ((hi - lo).length() + far + pos.length());
    let mut points = Vec::new();
    for i in 0..planes.len() {
        for j in i + 1..planes.len() {
            for k in j + 1..planes.len() {
                let ((a, da), (b, db), (c, dc)) = (planes[i], planes[j], planes[k]);
                let det = a.dot(b.cross(c));
                if det.abs() < 1e-12 {
                    continue;
                }
                let x = -(b.cross(c) * da + c.cross(a) * db + a.cross(b) * dc) / det;
                if planes.iter().all(|(n, d)| n.dot(x) + d >= -eps) {
                    points.push(x);
                }
            }
        }
    }
    points
}

/// The far plane of a positional light: its range, or the far side of the scene if nearer.
fn far_plane(light: &Light, position: Vec3, centre: Vec3, radius: f32) -> f32 {
    let scene_far = position.distance(centre) + radius;
    light_range(light).min(scene_far).max(1e-4)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;

    // If this fails, shadow depth is not reversed: precision and the lit-beyond-far rule break.
    #[test]
    fn reversed_depth_maps_near_to_one_and_far_to_zero() {
        let p = perspective_reversed(1.0, 0.5, 20.0);
        let depth = |d: f32| {
            let c = p * Vec4::new(0.0, 0.0, -d, 1.0);
            c.z / c.w
        };
        assert!((depth(0.5) - 1.0).abs() < 1e-5);
        assert!(depth(20.0).abs() < 1e-5);
        assert!(depth(5.0) > depth(6.0));
        let o = orthographic_reversed(3.0, 1.0, 11.0);
        let od = |d: f32| (o * Vec4::new(0.0, 0.0, -d, 1.0)).z;
        assert!((od(1.0) - 1.0).abs() < 1e-5 && od(11.0).abs() < 1e-5);
    }

    // If this fails, the debug images and the layer view show the wrong distance for a stored
    // depth: distance_at_depth must invert each reversed projection.
    #[test]
    fn distance_at_depth_inverts_the_projections() {
        let view = |projection, proj: Mat4| LightView {
            light: 0,
            face: 0,
            view: Mat4::IDENTITY,
            view_proj: proj,
            projection,
            near: 0.5,
            far: 20.0,
            origin: Vec3::ZERO,
            cascade: None,
        };
        let p = view(Projection::Perspective { fov_rad: 1.0 }, perspective_reversed(1.0, 0.5, 20.0));
        let o = view(Projection::Orthographic { width: 6.0 }, orthographic_reversed(3.0, 0.5, 20.0));
        for d in [0.5f32, 0.7, 2.0, 5.0, 19.0, 20.0] {
            for v in [p, o] {
                let c = v.view_proj * Vec4::new(0.0, 0.0, -d, 1.0);
                let back = v.distance_at_depth(c.z / c.w);
                assert!((back - d).abs() < 1e-3 * d, "{:?}: {d} -> {back}", v.projection);
            }
        }
    }

    // If this fails, the culling range is wrong: at the range the contribution must be half an
    // 8-bit step, the quantity the issue defines.
    #[test]
    fn range_is_where_contribution_is_half_a_step() {
        let light = Light {
            name: "l".into(),
            kind: LightKind::Point { position: Vec3::ZERO },
            ambient: Vec3::ONE,
            diffuse: Vec3::new(1.0, 0.9, 0.8),
            specular: Vec3::new(1.0, 0.9, 0.8),
            k_ambient: 0.1,
            k_diffuse: 1.25,
            k_specular: 2.375,
            attenuation: [1.0, 0.09, 0.032],
            range: None,
            cast_shadows: true,
            marker: true,
            shadow: Default::default(),
        };
        let r = light_range(&light);
        let contribution = (1.25 + 2.375) / (1.0 + 0.09 * r + 0.032 * r * r);
        assert!((contribution - 0.5 / 255.0).abs() < 1e-6, "r = {r}, c = {contribution}");
    }

    // If this fails, a point light's faces leave gaps: every direction must fall inside the face
    // chosen by its major axis, with the filter margin to spare.
    #[test]
    fn cube_faces_cover_every_direction_with_margin() {
        let fov = cube_face_fov(512, MAX_FILTER_TEXELS);
        let proj = perspective_reversed(fov, 0.01, 10.0);
        for i in 0..2000 {
            let a = i as f32 * 2.399_963;
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / 2000.0;
            let r = (1.0 - z * z).sqrt();
            let d = Vec3::new(r * a.cos(), z, r * a.sin());
            let ad = d.abs();
            let face = if ad.x >= ad.y && ad.x >= ad.z {
                if d.x > 0.0 { 0 } else { 1 }
            } else if ad.y >= ad.z {
                if d.y > 0.0 { 2 } else { 3 }
            } else if d.z > 0.0 {
                4
            } else {
                5
            };
            let (dir, up) = CUBE_FACES[face];
            let view = Mat4::look_at_rh(Vec3::ZERO, dir, up);
            let c = proj * view * Vec4::from((d * 3.0, 1.0));
            let uv = (c.truncate() / c.w).truncate().abs();
            // At least 95% of the margin left between the face's own 90° and the map's edge.
            let limit = 1.0 - 2.0 * (MAX_FILTER_TEXELS * 0.95) / 512.0;
            assert!(uv.max_element() <= limit, "direction {d} face {face} at {uv}");
        }
    }

    /// The large-scale bench scene with one cascade: these tests are about the one fitted box
    /// (the cascades' boxes are each fitted the same way to their slice: tests/gpu_cascades.rs).
    fn large_scale() -> Scene {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/bench/large-scale.toml");
        let mut scene =
            crate::scene::description::load_scene_file(std::path::Path::new(path)).expect("the bench scene loads");
        scene.shadows.cascades = Some(1);
        scene
    }

    fn sun_views(scene: &Scene, camera: &Camera) -> (LightView, LightView) {
        let sun = scene.lights.iter().position(|l| matches!(l.kind, LightKind::Directional { .. })).expect("a sun");
        let bounds = crate::render::bounds::SceneBounds::new(scene);
        let whole = views_of(scene, sun, 1024, Aabb::union_of(&bounds.objects))[0];
        let fitted =
            views_for_camera(scene, sun, 1024, bounds.scene_sphere(), bounds.scene_box(), camera, 16.0 / 9.0, &[])[0];
        (whole, fitted)
    }

    fn width(v: &LightView) -> f32 {
        match v.projection {
            Projection::Orthographic { width } => width,
            Projection::Perspective { .. } => f32::NAN,
        }
    }

    // If this fails, the directional box is not fitted to the camera: on the large-scale bench
    // scene (a 120 m block seen from its corner) the fitted box must be smaller than the box
    // around the whole scene, so each texel covers less ground.
    #[test]
    fn fitted_box_is_smaller_than_the_whole_scene_box() {
        let scene = large_scale();
        let (whole, fitted) = sun_views(&scene, &scene.camera);
        let ratio = width(&fitted) / width(&whole);
        eprintln!(
            "large-scale: whole-scene texel {:.4} m, fitted texel {:.4} m, ratio {ratio:.3}",
            width(&whole) / 1024.0,
            width(&fitted) / 1024.0
        );
        assert!(ratio < 0.9, "fitted box {} vs whole {}", width(&fitted), width(&whole));
    }

    // If this fails, the fitted box moves with sub-texel camera motion (shadow edges shimmer and
    // the map re-renders every frame): a camera move smaller than a texel must give the
    // identical view matrix. The box changes only when the visible region crosses a snap step
    // (every FIT_SNAP_TEXELS texels), so of 40 moves of 0.05 to 0.95 texel in different
    // directions at most a few may land on a step; each of those must move by whole texels.
    #[test]
    fn sub_texel_camera_moves_keep_the_view() {
        let scene = large_scale();
        let (_, fitted) = sun_views(&scene, &scene.camera);
        let texel = width(&fitted) / 1024.0;
        let mut changed = 0;
        for k in 0..40 {
            let a = k as f32 * 2.399_963;
            let d = Vec3::new(a.cos(), 0.3 * (k as f32).sin(), a.sin()) * texel * (0.05 + 0.9 * (k as f32 / 39.0));
            let mut camera = scene.camera;
            camera.position += d;
            camera.target += d;
            let (_, moved) = sun_views(&scene, &camera);
            if moved.view != fitted.view || moved.projection != fitted.projection {
                changed += 1;
                assert_eq!(moved.projection, fitted.projection, "a sub-texel move changed the box size");
                let shift = moved.view.transform_point3(Vec3::ZERO) - fitted.view.transform_point3(Vec3::ZERO);
                for s in [shift.x, shift.y] {
                    let steps = s / texel;
                    assert!((steps - steps.round()).abs() < 1e-2, "shifted by {steps} texels");
                }
            }
        }
        eprintln!("sub-texel moves that changed the view: {changed} of 40");
        assert!(changed <= 4, "{changed} of 40 sub-texel moves changed the view");
    }

    // If this fails, something the camera sees is outside the directional light's map (it would
    // read as lit, S12): points on a barycentric grid over every triangle of the scene (vertices
    // included) inside the camera's frustum must project inside the fitted box, depth in [0, 1].
    #[test]
    fn every_visible_receiver_is_inside_the_fitted_box() {
        let scene = large_scale();
        for camera in [
            scene.camera,
            Camera { position: Vec3::new(30.0, 1.8, -20.0), target: Vec3::new(25.0, 1.0, -30.0), ..scene.camera },
            Camera { position: Vec3::new(0.0, 60.0, 0.1), target: Vec3::ZERO, ..scene.camera },
        ] {
            let (_, fitted) = sun_views(&scene, &camera);
            let vp = camera.view_projection(16.0 / 9.0);
            let mut seen = 0;
            for o in &scene.objects {
                let m = &scene.meshes[o.mesh];
                let w: Vec<Vec3> = m.positions.iter().map(|p| o.transform.transform_point3(*p)).collect();
                for t in m.indices.chunks(3) {
                    let [a, b, c] = [w[t[0] as usize], w[t[1] as usize], w[t[2] as usize]];
                    let grid = (0..=12u32).flat_map(|i| (0..=12 - i).map(move |j| (i as f32 / 12.0, j as f32 / 12.0)));
                    for p in grid.map(|(i, j)| a + (b - a) * i + (c - a) * j) {
                        let q = vp * p.extend(1.0);
                        if q.w <= 0.0 || q.x.abs() > q.w || q.y.abs() > q.w || q.z > q.w {
                            continue;
                        }
                        seen += 1;
                        let l = fitted.view_proj * p.extend(1.0);
                        assert!(
                            l.x.abs() <= 1.0 && l.y.abs() <= 1.0 && (0.0..=1.0).contains(&l.z),
                            "visible point {p} outside the box at {l}"
                        );
                    }
                }
            }
            assert!(seen > 100, "the camera must see part of the scene ({seen} points)");
        }
    }

    // If this fails, a camera looking straight along the sun's direction (down it or up it)
    // gives a cascade a degenerate or non-finite box: every cascade's view must stay finite
    // and the slices ordered.
    #[test]
    fn a_camera_along_the_light_direction_keeps_finite_cascades() {
        let mut scene = large_scale();
        scene.shadows.cascades = Some(4);
        let bounds = crate::render::plan::SceneBounds::new(&scene);
        let sun = scene.lights.iter().position(|l| matches!(l.kind, LightKind::Directional { .. })).expect("a sun");
        let LightKind::Directional { direction } = scene.lights[sun].kind else { unreachable!() };
        let scene_box = Aabb::union_of(&bounds.objects);
        let centre = scene_box.sphere().0;
        for along in [direction, -direction] {
            let camera = Camera {
                position: centre - along * 30.0,
                target: centre,
                up: if along.y.abs() > 0.9 { Vec3::Z } else { Vec3::Y },
                ..scene.camera
            };
            let views = views_for_camera(&scene, sun, 1024, scene_box.sphere(), scene_box, &camera, 16.0 / 9.0, &[]);
            assert_eq!(views.len(), 4);
            for v in &views {
                assert!(v.view_proj.is_finite() && v.view.is_finite(), "{v:?}");
                let Projection::Orthographic { width } = v.projection else { panic!("not orthographic") };
                assert!(width.is_finite() && width > 0.0, "{v:?}");
            }
        }
    }

    // If this fails, a cascade's box misses part of its slice of the view (a receiver there would
    // read as lit): with four cascades, every point the camera sees of the scene's triangles
    // projects inside the box of the cascade whose depth slice holds it.
    #[test]
    fn every_visible_receiver_is_inside_its_cascade() {
        let mut scene = large_scale();
        scene.shadows.cascades = Some(4);
        let bounds = crate::render::plan::SceneBounds::new(&scene);
        let sun = scene.lights.iter().position(|l| matches!(l.kind, LightKind::Directional { .. })).expect("a sun");
        let scene_box = Aabb::union_of(&bounds.objects);
        let camera = scene.camera;
        let views = views_for_camera(&scene, sun, 1024, scene_box.sphere(), scene_box, &camera, 16.0 / 9.0, &[]);
        assert_eq!(views.len(), 4);
        let vp = camera.view_projection(16.0 / 9.0);
        let mut seen = 0;
        for o in &scene.objects {
            let m = &scene.meshes[o.mesh];
            for p in m.positions.iter().map(|p| o.transform.transform_point3(*p)) {
                let q = vp * p.extend(1.0);
                if q.w <= 0.0 || q.x.abs() > q.w || q.y.abs() > q.w || q.z > q.w {
                    continue;
                }
                let depth = (p - camera.position).dot(camera.forward());
                let Some(v) = views.iter().find(|v| v.cascade.is_some_and(|c| c.start <= depth && depth < c.end))
                else {
                    continue;
                };
                seen += 1;
                let l = v.view_proj * p.extend(1.0);
                assert!(l.x.abs() <= 1.0 && l.y.abs() <= 1.0 && (0.0..=1.0).contains(&l.z), "{p} outside its cascade");
            }
        }
        assert!(seen > 100, "the camera must see part of the scene ({seen} points)");
    }

    // If this fails, the cascades' hysteresis does not save what it claims or loses coverage: on
    // the horizon scene, a camera walking 100 m along its view in 0.5 m steps re-fits its far
    // cascade at least 4× less often with hysteresis than without (measured: see
    // docs/ARCHITECTURE.md), every cascade no more often than without, and after every step every
    // point the camera sees of the pillars and ground lies inside the box of its cascade, and,
    // in a cascade's hand-over band, inside the next one's too (the shader may pick either).
    #[test]
    fn hysteresis_keeps_far_cascades_and_their_coverage() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/bench/horizon.toml");
        let scene = crate::scene::description::load_scene_file(std::path::Path::new(path)).expect("horizon");
        let sun = scene.lights.iter().position(|l| matches!(l.kind, LightKind::Directional { .. })).expect("a sun");
        let bounds = crate::render::bounds::SceneBounds::new(&scene);
        let (scene_box, sphere) = (bounds.scene_box(), bounds.scene_sphere());
        let aspect = 16.0 / 9.0;
        let mut camera = scene.camera;
        let step = camera.forward() * 0.5;
        let fit = |camera: &Camera, previous: &[LightView]| {
            views_for_camera(&scene, sun, 1024, sphere, scene_box, camera, aspect, previous)
        };
        let mut stateless = fit(&camera, &[]);
        let mut kept = stateless.clone();
        let n = stateless.len();
        assert_eq!(n, 4, "the horizon scene has four cascades");
        let (mut refits, mut refits_kept) = (vec![0; n], vec![0; n]);
        for _ in 0..200 {
            camera.position += step;
            camera.target += step;
            let fresh = fit(&camera, &[]);
            let next = fit(&camera, &kept);
            for k in 0..n {
                refits[k] += usize::from(fresh[k] != stateless[k]);
                refits_kept[k] += usize::from(next[k] != kept[k]);
            }
            (stateless, kept) = (fresh, next);
            let vp = camera.view_projection(aspect);
            for o in scene.objects.iter().step_by(7) {
                for p in scene.meshes[o.mesh].positions.iter().map(|p| o.transform.transform_point3(*p)) {
                    let q = vp * p.extend(1.0);
                    if q.w <= 0.0 || q.x.abs() > q.w || q.y.abs() > q.w {
                        continue;
                    }
                    let depth = (p - camera.position).dot(camera.forward());
                    let Some(k) =
                        kept.iter().position(|v| v.cascade.is_some_and(|c| c.start <= depth && depth < c.end))
                    else {
                        continue;
                    };
                    // In cascade k's hand-over band the shader may pick k + 1 too.
                    let band = kept[k].cascade.is_some_and(|c| depth >= c.band_start);
                    for v in kept.iter().skip(k).take(if band { 2 } else { 1 }) {
                        let l = v.view_proj * p.extend(1.0);
                        assert!(l.x.abs() <= 1.0 && l.y.abs() <= 1.0, "{p} at depth {depth} outside a kept cascade");
                    }
                }
            }
        }
        eprintln!("refits per cascade over 200 steps: without hysteresis {refits:?}, with {refits_kept:?}");
        for k in 0..n {
            assert!(refits_kept[k] <= refits[k], "cascade {k}: {refits_kept:?} vs {refits:?}");
        }
        assert!(refits_kept[n - 1] * 4 <= refits[n - 1], "far cascade: {refits_kept:?} vs {refits:?}");
    }
}
