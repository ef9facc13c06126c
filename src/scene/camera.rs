//! The camera: a pinhole looking from `position` at `target`, and the projection every stage
//! shares. Projection is reversed Z with an infinite far plane (depth 1 at `near`, 0 at
//! infinity), Vulkan clip space (y down, z in [0, 1]).

use glam::{Mat4, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_y_deg: f32,
    /// Distance of the near plane, > 0.
    pub near: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self { position: Vec3::new(0.0, 2.0, 6.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 45.0, near: 0.05 }
    }
}

impl Camera {
    /// World to view (right-handed, the camera looks down -Z).
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.position, self.target, self.up)
    }

    /// View to Vulkan clip space: reversed Z, infinite far plane, y flipped so +Y is up on screen.
    pub fn projection(&self, aspect: f32) -> Mat4 {
        let mut p = Mat4::perspective_infinite_reverse_rh(self.fov_y_deg.to_radians(), aspect, self.near);
        p.y_axis.y = -p.y_axis.y;
        p
    }

    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection(aspect) * self.view()
    }

    /// Unit forward vector.
    pub fn forward(&self) -> Vec3 {
        (self.target - self.position).normalize_or(Vec3::NEG_Z)
    }
}
