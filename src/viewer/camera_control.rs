//! Keyboard and mouse to camera (S15): WASD to move, Q/E down/up, drag with the left mouse button
//! to look, the wheel to change speed, R to reset. Pure state, testable without a window.

use glam::Vec3;

use crate::scene::Camera;

#[derive(Clone, Debug)]
pub struct CameraControl {
    pub camera: Camera,
    initial: Camera,
    yaw: f32,
    pitch: f32,
    /// Units per second.
    pub speed: f32,
    initial_speed: f32,
}

/// What is held down this frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct Motion {
    pub forward: f32,
    pub right: f32,
    pub up: f32,
}

impl CameraControl {
    pub fn new(camera: Camera) -> Self {
        let f = camera.forward();
        let speed = (camera.target - camera.position).length().max(1e-3) * 0.5;
        Self {
            camera,
            initial: camera,
            yaw: f.z.atan2(f.x),
            pitch: f.y.clamp(-1.0, 1.0).asin(),
            speed,
            initial_speed: speed,
        }
    }

    fn forward(&self) -> Vec3 {
        Vec3::new(self.pitch.cos() * self.yaw.cos(), self.pitch.sin(), self.pitch.cos() * self.yaw.sin())
    }

    fn apply(&mut self) {
        let distance = (self.camera.target - self.camera.position).length().max(1e-3);
        self.camera.target = self.camera.position + self.forward() * distance;
    }

    /// Move for `dt` seconds.
    pub fn update(&mut self, motion: Motion, dt: f32) {
        let f = self.forward();
        let right = f.cross(self.camera.up).normalize_or(Vec3::X);
        let delta = (f * motion.forward + right * motion.right + self.camera.up * motion.up) * self.speed * dt;
        if delta.is_finite() && delta != Vec3::ZERO {
            self.camera.position += delta;
            self.camera.target += delta;
        }
    }

    /// Mouse drag by (dx, dy) pixels.
    pub fn look(&mut self, dx: f32, dy: f32) {
        const RADIANS_PER_PIXEL: f32 = 0.004;
        self.yaw += dx * RADIANS_PER_PIXEL;
        // Never straight up or down: the view basis would degenerate with up = +Y.
        self.pitch = (self.pitch - dy * RADIANS_PER_PIXEL).clamp(-1.55, 1.55);
        self.apply();
    }

    /// Wheel: each notch scales the speed by 1.2.
    pub fn wheel(&mut self, notches: f32) {
        self.speed = (self.speed * 1.2f32.powf(notches)).clamp(1e-4, 1e6);
    }

    pub fn reset(&mut self) {
        *self = Self { speed: self.initial_speed, ..Self::new(self.initial) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, a drag of zero or a reset would move the view: the camera would drift.
    #[test]
    fn look_keeps_direction_and_reset_restores() {
        let cam = Camera { position: Vec3::new(0.0, 2.0, 6.0), target: Vec3::ZERO, ..Camera::default() };
        let mut c = CameraControl::new(cam);
        c.look(0.0, 0.0);
        assert!((c.camera.forward() - cam.forward()).length() < 1e-5);
        c.look(100.0, -40.0);
        c.update(Motion { forward: 1.0, right: 0.5, up: 0.2 }, 0.5);
        assert!(c.camera.position != cam.position);
        c.reset();
        assert!((c.camera.position - cam.position).length() < 1e-6);
        assert!((c.camera.forward() - cam.forward()).length() < 1e-5);
    }

    // If this fails, W would not move the camera towards what it looks at.
    #[test]
    fn forward_moves_towards_target() {
        let cam = Camera { position: Vec3::new(0.0, 0.0, 5.0), target: Vec3::ZERO, ..Camera::default() };
        let mut c = CameraControl::new(cam);
        c.update(Motion { forward: 1.0, ..Motion::default() }, 1.0);
        assert!(c.camera.position.z < 5.0);
        assert!(c.camera.position.x.abs() < 1e-5);
    }
}
