//! Exact shadow rays (S7–S10, S12): what a shading point sees of each light through the scene's
//! opaque and transparent casters, for point-like lights and for spherical area lights (soft
//! shadow ground truth).
//!
//! Rules, chosen to match what the GPU's shadow maps approximate:
//! - only objects with `casts_shadows` block or tint light; only lights with `cast_shadows` are
//!   tested; an opaque hit (material alpha = 1) anywhere on the segment means shadow;
//! - otherwise every transparent surface crossing on the segment is one S9 layer, applied in
//!   order from the light towards the point; a transparent point ignores its own object;
//! - the triangle being shaded never blocks itself, and the segment is shortened at both ends
//!   by a relative epsilon (relative to the segment for point and spot lights, to the scene's
//!   size for directional ones), so uniformly scaling a scene changes nothing (S20);
//! - a spot light shadows nothing outside its outer cone (S12: outside the shadow frustum reads
//!   as lit); there its diffuse and specular are zero anyway, so only its ambient is affected.

use glam::DVec3;

use super::camera_rays::multi_jitter;
use super::shading::{LightColours, Rng, Visibility, light_direction, spot_factor, surface_colour};
use super::tracer::{Hit, Ray, Tracer};
use crate::scene::{CUTOUT_THRESHOLD, Light, LightKind, Scene};

/// Relative shortening of shadow segments at both ends.
pub const SHADOW_EPSILON: f64 = 1e-7;

/// The surface being shaded, so shadow rays can skip it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Receiver {
    /// Where shadow rays start (the hit point, or its smooth-terminator lift).
    pub position: DVec3,
    /// Index into `Scene::objects`.
    pub object: u32,
    /// Tracer triangle index.
    pub triangle: u32,
    /// Whether the receiver is transparent (then its whole object is ignored).
    pub transparent: bool,
}

/// Per-object facts the shadow and primary queries filter on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectFlags {
    pub opaque: bool,
    pub alpha: f64,
    pub casts_shadows: bool,
    /// A cut-out mask: (index into `Scene::textures`, its mask channel).
    pub cutout: Option<(usize, usize)>,
}

impl ObjectFlags {
    /// What an index past the end gets: opaque, casting nothing, no mask.
    pub const FALLBACK: Self = Self { opaque: true, alpha: 1.0, casts_shadows: false, cutout: None };

    /// The flags of every object of `scene`. A mask's channel is found once per texture (it
    /// reads every texel), however many objects cut out with it.
    pub fn of_scene(scene: &Scene) -> Vec<Self> {
        let mut channels: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
        scene
            .objects
            .iter()
            .map(|o| {
                let m = scene.materials.get(o.material);
                let alpha = m.map_or(1.0, |m| f64::from(m.alpha).clamp(0.0, 1.0));
                let cutout = m.and_then(|m| m.cutout).and_then(|t| {
                    let image = scene.textures.get(t)?;
                    Some((t, *channels.entry(t).or_insert_with(|| image.mask_channel())))
                });
                Self { opaque: alpha >= 1.0, alpha, casts_shadows: o.casts_shadows, cutout }
            })
            .collect()
    }

    /// Whether `hit` (on an object with these flags) is on its surface: false where its cut-out
    /// mask, sampled as the GPU's base level is, is below `CUTOUT_THRESHOLD`.
    pub fn solid(&self, scene: &Scene, tracer: &Tracer, hit: &Hit) -> bool {
        let Some((t, channel)) = self.cutout else { return true };
        scene.textures.get(t).is_none_or(|image| image.sample_mask(tracer.uv(scene, hit), channel) >= CUTOUT_THRESHOLD)
    }
}

/// Everything a visibility query needs, borrowed.
pub struct Occluders<'a> {
    pub scene: &'a Scene,
    pub tracer: &'a Tracer,
    pub flags: &'a [ObjectFlags],
}

impl Occluders<'_> {
    fn flag(&self, object: u32) -> ObjectFlags {
        self.flags.get(object as usize).copied().unwrap_or(ObjectFlags::FALLBACK)
    }

    /// c_t of S9: the diffuse colour of the hit object's material at the hit.
    fn transparent_colour(&self, hit: &Hit, dir: DVec3) -> DVec3 {
        let uv = self.tracer.surface(self.scene, hit, dir).uv;
        let material = self.scene.objects.get(hit.object as usize).and_then(|o| self.scene.materials.get(o.material));
        material.map_or(DVec3::ZERO, |m| surface_colour(self.scene, &m.diffuse, uv))
    }

    /// Light colours arriving at the receiver along `ray` within (t_min, t_max), or `None` if an
    /// opaque caster is in the way. `ray` points from the receiver towards the light.
    pub fn transmission(
        &self,
        colours: LightColours,
        ray: &Ray,
        t_max: f64,
        receiver: &Receiver,
    ) -> Option<LightColours> {
        let not_self = |h: &Hit| h.triangle != receiver.triangle;
        let solid = |f: ObjectFlags, h: &Hit| f.solid(self.scene, self.tracer, h);
        let opaque_hit = self.tracer.any_hit(ray, t_max, |h| {
            let f = self.flag(h.object);
            not_self(h) && f.casts_shadows && f.opaque && solid(f, h)
        });
        if opaque_hit {
            return None;
        }
        let layers = self.tracer.all_hits_filtered(ray, t_max, |h| {
            let f = self.flag(h.object);
            not_self(h)
                && f.casts_shadows
                && !f.opaque
                && !(receiver.transparent && h.object == receiver.object)
                && solid(f, h)
        });
        // Nearest the light first: the largest t along the ray from the receiver.
        Some(layers.iter().rev().fold(colours, |c, h| {
            let alpha = self.flag(h.object).alpha;
            c.through(self.transparent_colour(h, ray.dir), alpha)
        }))
    }

    /// Visibility of a point-like light (its position, or its direction for directional lights).
    pub fn point_visibility(&self, light: &Light, receiver: &Receiver) -> Visibility {
        let colours = LightColours::of(light);
        let p = receiver.position;
        let (ray, t_max) = match light.kind {
            LightKind::Directional { .. } => {
                let (l, _) = light_direction(light, p, DVec3::Y);
                let scale = self.tracer.bounds().diagonal().max(p.length()).max(1e-30);
                (Ray { origin: p, dir: l, t_min: SHADOW_EPSILON * scale }, f64::INFINITY)
            }
            LightKind::Point { position } | LightKind::Spot { position, .. } => {
                let ray = Ray { origin: p, dir: position.as_dvec3() - p, t_min: SHADOW_EPSILON };
                (ray, 1.0 - SHADOW_EPSILON)
            }
        };
        match self.transmission(colours, &ray, t_max, receiver) {
            Some(through) => Visibility { blocked: 0.0, through },
            None => Visibility::shadowed(light),
        }
    }

    /// Visibility of a spherical light of `radius` around the light's position: the average over
    /// `samples` stratified directions uniform in the solid angle the sphere subtends (what a
    /// sphere of uniform radiance shows the point), each traced to the sphere's near surface.
    /// A directional light's `radius` is its angular radius in degrees (a disc like the sun's):
    /// the directions uniform in that cone, each traced to infinity. Radius ≤ 0 and points
    /// inside the sphere fall back to the centre.
    pub fn sphere_visibility(
        &self,
        light: &Light,
        receiver: &Receiver,
        radius: f64,
        samples: u32,
        rng: &mut Rng,
    ) -> Visibility {
        let Some(centre) = light.position().map(|c| c.as_dvec3()) else {
            return self.disc_visibility(light, receiver, radius, samples, rng);
        };
        let p = receiver.position;
        let to = centre - p;
        let dist = to.length();
        let usable = radius > 0.0 && dist > radius && dist.is_finite();
        if !usable || samples == 0 {
            return self.point_visibility(light, receiver);
        }
        let sin_max = radius / dist;
        let cone = Cone::new(to / dist, (1.0 - sin_max * sin_max).max(0.0).sqrt());
        let colours = LightColours::of(light);
        let per: Vec<Option<LightColours>> = multi_jitter(samples, rng.next_u64())
            .into_iter()
            .map(|s| {
                let (dir, cos_t, sin_t) = cone.direction(s);
                // Near intersection with the sphere; the discriminant is ≥ 0 inside the cone.
                let b = dist * cos_t;
                let disc = (radius * radius - dist * dist * sin_t * sin_t).max(0.0);
                let s_hit = b - disc.sqrt();
                let ray = Ray { origin: p, dir: dir * s_hit, t_min: SHADOW_EPSILON };
                self.transmission(colours, &ray, 1.0 - SHADOW_EPSILON, receiver)
            })
            .collect();
        Visibility::average(light, &per)
    }

    /// A directional light of angular radius `radius_deg`: the average over `samples` stratified
    /// directions uniform in the cone of that half-angle about the direction to the light.
    fn disc_visibility(
        &self,
        light: &Light,
        receiver: &Receiver,
        radius_deg: f64,
        samples: u32,
        rng: &mut Rng,
    ) -> Visibility {
        if radius_deg.is_nan() || radius_deg <= 0.0 || samples == 0 {
            return self.point_visibility(light, receiver);
        }
        let p = receiver.position;
        let (w, _) = light_direction(light, p, DVec3::Y);
        let cone = Cone::new(w, radius_deg.min(90.0).to_radians().cos());
        let scale = self.tracer.bounds().diagonal().max(p.length()).max(1e-30);
        let colours = LightColours::of(light);
        let per: Vec<Option<LightColours>> = multi_jitter(samples, rng.next_u64())
            .into_iter()
            .map(|s| {
                let (dir, _, _) = cone.direction(s);
                let ray = Ray { origin: p, dir, t_min: SHADOW_EPSILON * scale };
                self.transmission(colours, &ray, f64::INFINITY, receiver)
            })
            .collect();
        Visibility::average(light, &per)
    }

    /// The visibility used for shading: lit when shadows are off for this light, S12's rule for
    /// spot lights, otherwise a point or sphere query.
    pub fn visibility(
        &self,
        light: &Light,
        receiver: &Receiver,
        radius: Option<f64>,
        samples: u32,
        rng: &mut Rng,
    ) -> Visibility {
        if !light.cast_shadows {
            return Visibility::lit(light);
        }
        if let LightKind::Spot { .. } = light.kind {
            let (l, _) = light_direction(light, receiver.position, DVec3::Y);
            if spot_factor(light, -l) <= 0.0 {
                return Visibility::lit(light);
            }
        }
        match radius {
            Some(r) if r > 0.0 => self.sphere_visibility(light, receiver, r, samples, rng),
            _ => self.point_visibility(light, receiver),
        }
    }
}

/// The directions within `acos(cos_max)` of the unit axis `w`, sampled uniformly in solid angle.
struct Cone {
    w: DVec3,
    u: DVec3,
    v: DVec3,
    cos_max: f64,
}

impl Cone {
    fn new(w: DVec3, cos_max: f64) -> Self {
        let (u, v) = orthonormal_basis(w);
        Self { w, u, v, cos_max }
    }

    /// The direction for the stratified sample `s` in [0, 1)², with its angle's cosine and sine.
    fn direction(&self, s: glam::DVec2) -> (DVec3, f64, f64) {
        let cos_t = 1.0 - s.x * (1.0 - self.cos_max);
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let phi = std::f64::consts::TAU * s.y;
        ((self.u * phi.cos() + self.v * phi.sin()) * sin_t + self.w * cos_t, cos_t, sin_t)
    }
}

/// Two unit vectors completing `w` (unit) to an orthonormal basis (Duff et al. 2017).
fn orthonormal_basis(w: DVec3) -> (DVec3, DVec3) {
    let sign = 1f64.copysign(w.z);
    let a = -1.0 / (sign + w.z);
    let b = w.x * w.y * a;
    (DVec3::new(1.0 + sign * w.x * w.x * a, sign * b, -sign * w.x), DVec3::new(b, sign + w.y * w.y * a, -w.y))
}
