//! The per-frame plan: a plain value computed on the CPU from the scene and the camera that says
//! what the frame draws and in which order. Printable, and testable without a GPU.

use std::fmt;

use glam::Vec3;

use crate::scene::{ColourSource, LightKind, Scene};

#[derive(Clone, Debug, PartialEq)]
pub struct FramePlan {
    /// Opaque objects, front to back (early depth rejects what is hidden behind them).
    pub opaque: Vec<usize>,
    /// Transparent objects, back to front (blending needs what is behind drawn first).
    pub transparent: Vec<usize>,
    /// Lights drawn as markers.
    pub markers: Vec<usize>,
    /// Lights shaded per fragment.
    pub shaded_lights: usize,
    /// Whether any drawn material samples a texture (else the textured pipeline is never bound).
    pub textured: bool,
}

/// World-space centre of an object, from its mesh's bounds (translation of its transform when
/// the mesh is empty).
pub fn object_centre(scene: &Scene, object: usize) -> Vec3 {
    let o = &scene.objects[object];
    let mesh = &scene.meshes[o.mesh];
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let local = if mesh.positions.is_empty() { Vec3::ZERO } else { (lo + hi) * 0.5 };
    o.transform.transform_point3(local)
}

impl FramePlan {
    pub fn new(scene: &Scene, eye: Vec3) -> Self {
        let centres: Vec<Vec3> = (0..scene.objects.len()).map(|i| object_centre(scene, i)).collect();
        Self::with_centres(scene, eye, &centres)
    }

    /// The plan from precomputed object centres (the renderer computes them once per scene).
    pub fn with_centres(scene: &Scene, eye: Vec3, centres: &[Vec3]) -> Self {
        let distance = |i: usize| centres[i].distance_squared(eye);
        let mut opaque: Vec<(f32, usize)> = Vec::new();
        let mut transparent: Vec<(f32, usize)> = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            let entry = (distance(i), i);
            if scene.materials[o.material].is_transparent() {
                transparent.push(entry);
            } else {
                opaque.push(entry);
            }
        }
        opaque.sort_by(|a, b| a.0.total_cmp(&b.0));
        transparent.sort_by(|a, b| b.0.total_cmp(&a.0));
        let markers = if scene.markers {
            scene
                .lights
                .iter()
                .enumerate()
                .filter(|(_, l)| l.marker && !matches!(l.kind, LightKind::Directional { .. }))
                .map(|(i, _)| i)
                .collect()
        } else {
            Vec::new()
        };
        let textured = scene.objects.iter().any(|o| {
            let m = &scene.materials[o.material];
            matches!(m.diffuse, ColourSource::Texture(_)) || matches!(m.specular, ColourSource::Texture(_))
        });
        Self {
            opaque: opaque.into_iter().map(|e| e.1).collect(),
            transparent: transparent.into_iter().map(|e| e.1).collect(),
            markers,
            shaded_lights: scene.lights.len(),
            textured,
        }
    }
}

impl fmt::Display for FramePlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "lights shaded:       {}", self.shaded_lights)?;
        writeln!(f, "opaque draws:        {:?} (front to back)", self.opaque)?;
        writeln!(f, "transparent draws:   {:?} (back to front, back faces then front faces)", self.transparent)?;
        writeln!(f, "light markers:       {:?}", self.markers)?;
        write!(f, "textured pipeline:   {}", if self.textured { "used" } else { "not used" })
    }
}
