//! Lights (S3): directional, point and spot, each with its own ambient, diffuse and specular
//! colours and strengths (S1) and attenuation 1/(a + b·d + c·d²).

use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// `direction` is the direction the light travels (from the light towards the scene), unit length.
    Directional {
        direction: Vec3,
    },
    Point {
        position: Vec3,
    },
    /// Full intensity inside `inner_deg` of the axis, none outside `outer_deg`, a smoothstep between.
    Spot {
        position: Vec3,
        direction: Vec3,
        inner_deg: f32,
        outer_deg: f32,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    pub name: String,
    pub kind: LightKind,
    /// R_ia, R_id, R_is: linear RGB, may exceed 1 (HDR).
    pub ambient: Vec3,
    pub diffuse: Vec3,
    pub specular: Vec3,
    /// k_ia, k_id, k_is: >= 0.
    pub k_ambient: f32,
    pub k_diffuse: f32,
    pub k_specular: f32,
    /// a, b, c with a, b, c >= 0 and not all zero. Ignored for directional lights.
    pub attenuation: [f32; 3],
    pub cast_shadows: bool,
    /// Draw a small unlit marker in the light's colour (point and spot lights only, S14).
    pub marker: bool,
    /// Per-light shadow overrides of the scene's `ShadowSettings`.
    pub shadow: LightShadow,
}

/// How the shadow fraction s̃ is filtered (S8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadowFilter {
    /// One comparison per fragment at the nearest texel: s ∈ {0, 1}.
    Hard,
    /// size × size bilinear comparisons (size 3, 5 or 7).
    Pcf { size: u32 },
    /// 16 Poisson-disc taps, rotated per pixel.
    Poisson,
    /// Percentage-closer soft shadows: the penumbra widens with the distance from the caster, as
    /// for a light of the given `radius`.
    Pcss,
}

/// The default filter, PCF 5: on the Pareto front of (time, FLIP error) in every bench scene at
/// 1024² and 4× MSAA, and faster than Poisson with no more error in four of six (docs/ACCURACY.md).
impl Default for ShadowFilter {
    fn default() -> Self {
        ShadowFilter::Pcf { size: 5 }
    }
}

/// Shadow bias (S11), in units of the shadow map's texel at the receiver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowBias {
    /// Rasteriser slope-scaled bias factor (vkCmdSetDepthBias slopeFactor).
    pub slope: f32,
    /// Rasteriser constant bias (vkCmdSetDepthBias constantFactor).
    pub constant: f32,
    /// Receiver offset along its normal, in shadow texels.
    pub normal_offset: f32,
}

/// Per-light shadow options; `None` means the scene's setting.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LightShadow {
    pub filter: Option<ShadowFilter>,
    pub bias: Option<ShadowBias>,
    /// Radius of the light's emitting sphere (PCSS and the reference's area light); 0 = a point.
    pub radius: f32,
    /// Shadow map resolution as a fraction of the scene's: 1, 1/2 or 1/4.
    pub resolution_scale: f32,
}

impl Light {
    pub fn position(&self) -> Option<Vec3> {
        match self.kind {
            LightKind::Directional { .. } => None,
            LightKind::Point { position } | LightKind::Spot { position, .. } => Some(position),
        }
    }

    /// Attenuation factor 1/(a + b·d + c·d²) at distance `d` (1 for directional lights).
    pub fn attenuation_at(&self, d: f32) -> f32 {
        match self.kind {
            LightKind::Directional { .. } => 1.0,
            _ => {
                let [a, b, c] = self.attenuation;
                1.0 / (a + b * d + c * d * d)
            }
        }
    }

    /// Spot cone factor for the unit vector `to_fragment` from the light (1 for other kinds):
    /// smoothstep from cos(outer) to cos(inner), so the edge has no hard step (S3).
    pub fn spot_factor(&self, to_fragment: Vec3) -> f32 {
        match self.kind {
            LightKind::Spot { direction, inner_deg, outer_deg, .. } => {
                let cos_t = to_fragment.dot(direction);
                let lo = outer_deg.to_radians().cos();
                let hi = inner_deg.to_radians().cos();
                let t = ((cos_t - lo) / (hi - lo)).clamp(0.0, 1.0);
                t * t * (3.0 - 2.0 * t)
            }
            _ => 1.0,
        }
    }

    /// The marker colour: the diffuse colour, normalised so its brightest channel is 1.
    pub fn marker_colour(&self) -> Vec3 {
        let m = self.diffuse.max_element();
        if m > 0.0 { self.diffuse / m } else { Vec3::ONE }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spot() -> Light {
        Light {
            name: "s".into(),
            kind: LightKind::Spot { position: Vec3::ZERO, direction: Vec3::NEG_Y, inner_deg: 20.0, outer_deg: 30.0 },
            ambient: Vec3::ONE,
            diffuse: Vec3::ONE,
            specular: Vec3::ONE,
            k_ambient: 0.1,
            k_diffuse: 1.0,
            k_specular: 1.0,
            attenuation: [1.0, 0.09, 0.032],
            cast_shadows: false,
            marker: false,
            shadow: LightShadow::default(),
        }
    }

    // If this fails, lights fall off with distance differently from S1's 1/(a + b·d + c·d²).
    #[test]
    fn attenuation_is_the_quadratic_of_s1() {
        let l = spot();
        assert_eq!(l.attenuation_at(0.0), 1.0);
        let d = 3.0f32;
        assert!((l.attenuation_at(d) - 1.0 / (1.0 + 0.09 * d + 0.032 * d * d)).abs() < 1e-7);
        let sun = Light { kind: LightKind::Directional { direction: Vec3::NEG_Y }, ..spot() };
        assert_eq!(sun.attenuation_at(1e6), 1.0, "directional lights are not attenuated");
    }

    // If this fails, the spot cone has a hard edge or the wrong extent (S3): full inside the
    // inner angle, nothing outside the outer angle, a smooth monotonic step between.
    #[test]
    fn spot_falloff_is_smooth_between_inner_and_outer() {
        let l = spot();
        let at = |deg: f32| {
            let a = deg.to_radians();
            l.spot_factor(Vec3::new(a.sin(), -a.cos(), 0.0))
        };
        assert_eq!(at(0.0), 1.0);
        assert_eq!(at(19.9), 1.0);
        assert_eq!(at(30.1), 0.0);
        let mut last = 1.0;
        for tenth in 200..=300 {
            let f = at(tenth as f32 / 10.0);
            assert!(f <= last + 1e-6, "monotonic at {}°", tenth as f32 / 10.0);
            last = f;
        }
        // Smoothstep: zero slope at both ends, half way at the middle of the cosines.
        assert!(at(20.2) > 0.99 && at(29.8) < 0.01);
    }
}
