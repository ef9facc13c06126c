//! Light views for shadow mapping (S12), pure maths testable without a GPU: a perspective
//! frustum for each spot light (its outer cone), six 90°-plus-margin faces for each point light,
//! and a texel-snapped orthographic box for each directional light. Also each light's range: the
//! distance beyond which its attenuated contribution is below half an 8-bit step.
//!
//! Depth is reversed in every view (1 at the near plane, 0 at the far plane) with a float depth
//! buffer, the scheme that keeps precision at distance; beyond the far plane reads as lit.

use glam::{Mat4, Vec3};

use crate::scene::{Light, LightKind, Scene};

/// Faces of a point light, in the order the shader picks them by major axis: +X, −X, +Y, −Y, +Z, −Z.
pub const CUBE_FACES: [(Vec3, Vec3); 6] = [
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
}

impl LightView {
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

/// Distance at which the light's contribution falls below half an 8-bit step of its brightest
/// channel (an upper bound on diffuse + specular for surface colours ≤ 1); infinite for
/// directional lights and lights without distance falloff.
pub fn light_range(light: &Light) -> f32 {
    if matches!(light.kind, LightKind::Directional { .. }) {
        return f32::INFINITY;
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

/// Bounding sphere (centre, radius) of every object in world space.
pub fn scene_bounds(scene: &Scene) -> (Vec3, f32) {
    let mut lo = Vec3::splat(f32::MAX);
    let mut hi = Vec3::splat(f32::MIN);
    for o in &scene.objects {
        for p in &scene.meshes[o.mesh].positions {
            let w = o.transform.transform_point3(*p);
            lo = lo.min(w);
            hi = hi.max(w);
        }
    }
    if lo.x > hi.x {
        return (Vec3::ZERO, 1.0);
    }
    let centre = (lo + hi) * 0.5;
    (centre, ((hi - lo) * 0.5).length().max(1e-6))
}

fn up_for(dir: Vec3) -> Vec3 {
    if dir.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y }
}

/// Field of view of a face that covers 90° plus `margin_texels` on every side, so filter taps
/// near a face edge still land inside that face's map (seamless across faces).
pub fn cube_face_fov(resolution: u32, margin_texels: f32) -> f32 {
    2.0 * (1.0 + 2.0 * margin_texels / resolution as f32).atan()
}

/// The views of light `index` for a map of `resolution` texels; `bounds` is `scene_bounds(scene)`
/// (computed once by the caller for all lights: it walks every vertex).
pub fn views_of(scene: &Scene, index: usize, resolution: u32, bounds: (Vec3, f32)) -> Vec<LightView> {
    let light = &scene.lights[index];
    let (centre, radius) = bounds;
    match light.kind {
        LightKind::Spot { position, direction, outer_deg, .. } => {
            let far = far_plane(light, position, centre, radius);
            let near = (far * 1e-4).max(1e-6);
            // The cone plus the filter margin on each side.
            let half = outer_deg.to_radians().min(89.0f32.to_radians());
            let fov = 2.0 * (half.tan() * (1.0 + 2.0 * MAX_FILTER_TEXELS / resolution as f32)).atan();
            let view = Mat4::look_at_rh(position, position + direction, up_for(direction));
            let proj = perspective_reversed(fov, near, far);
            vec![LightView {
                light: index,
                face: 0,
                view,
                view_proj: proj * view,
                projection: Projection::Perspective { fov_rad: fov },
                near,
                far,
                origin: position,
            }]
        }
        LightKind::Point { position } => {
            let far = far_plane(light, position, centre, radius);
            let near = (far * 1e-4).max(1e-6);
            let fov = cube_face_fov(resolution, MAX_FILTER_TEXELS);
            let proj = perspective_reversed(fov, near, far);
            CUBE_FACES
                .iter()
                .enumerate()
                .map(|(face, (dir, up))| {
                    let view = Mat4::look_at_rh(position, position + *dir, *up);
                    LightView {
                        light: index,
                        face: face as u32,
                        view,
                        view_proj: proj * view,
                        projection: Projection::Perspective { fov_rad: fov },
                        near,
                        far,
                        origin: position,
                    }
                })
                .collect()
        }
        LightKind::Directional { direction } => {
            // A box around the whole scene: it does not depend on the camera, so shadow edges
            // cannot shimmer as the camera moves; its origin is snapped to whole texels anyway so
            // that moving objects (which change the bounds) move the grid by whole texels only.
            let half = radius * (1.0 + 2.0 * MAX_FILTER_TEXELS / resolution as f32);
            let texel = 2.0 * half / resolution as f32;
            let basis = Mat4::look_at_rh(Vec3::ZERO, direction, up_for(direction));
            let c = basis.transform_point3(centre);
            let snapped = Vec3::new((c.x / texel).round() * texel, (c.y / texel).round() * texel, c.z);
            let eye_light = snapped + Vec3::new(0.0, 0.0, 2.0 * radius);
            let eye = basis.inverse().transform_point3(eye_light);
            let view = Mat4::look_at_rh(eye, eye + direction, up_for(direction));
            let near = radius * 1e-3;
            let far = 4.0 * radius;
            let proj = orthographic_reversed(half, near, far);
            vec![LightView {
                light: index,
                face: 0,
                view,
                view_proj: proj * view,
                projection: Projection::Orthographic { width: 2.0 * half },
                near,
                far,
                origin: eye,
            }]
        }
    }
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
}
