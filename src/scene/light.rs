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
    /// An explicit range (point and spot lights, > 0): the direct term is windowed smoothly to
    /// zero there by `range_window`, and culling and the shadow view's far plane use it. `None`:
    /// the computed range (`light_views::light_range`), with no window.
    pub range: Option<f32>,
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

impl ShadowFilter {
    /// Every filter, in the order the viewer's F key cycles them, each with its one name (the
    /// command line's, the reports' and the scene format's).
    pub const ALL: [(ShadowFilter, &'static str); 6] = [
        (ShadowFilter::Hard, "hard"),
        (ShadowFilter::Pcf { size: 3 }, "pcf3"),
        (ShadowFilter::Pcf { size: 5 }, "pcf5"),
        (ShadowFilter::Pcf { size: 7 }, "pcf7"),
        (ShadowFilter::Poisson, "poisson"),
        (ShadowFilter::Pcss, "pcss"),
    ];

    /// The next filter in `ALL`, after the last the first.
    pub fn next(self) -> ShadowFilter {
        let i = Self::ALL.iter().position(|(f, _)| *f == self).map_or(0, |i| i + 1);
        Self::ALL[i % Self::ALL.len()].0
    }
}

impl std::fmt::Display for ShadowFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match Self::ALL.iter().find(|(filter, _)| filter == self) {
            Some((_, name)) => f.write_str(name),
            // A PCF size the scene format does not offer (only built in code).
            None => write!(f, "{self:?}"),
        }
    }
}

impl std::str::FromStr for ShadowFilter {
    type Err = String;

    /// A filter by name, ignoring ASCII case.
    fn from_str(text: &str) -> Result<Self, String> {
        Self::ALL.iter().find(|(_, name)| name.eq_ignore_ascii_case(text)).map(|(f, _)| *f).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|(_, n)| *n).collect();
            format!("unknown filter `{text}` (expected one of {})", names.join(", "))
        })
    }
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
    /// A directional light's cascades, overriding the scene's `ShadowSettings::cascades`.
    pub cascades: Option<u32>,
}

/// The window an explicit range puts on the direct term at distance `d`: (1 − (d/r)⁴)², clamped
/// to [0, 1] (the window of Karis's "Real Shading in Unreal Engine 4", 2013, without its 1/d²,
/// which S1's attenuation already has). 1 at the light, 0 from `r` on, smooth at both ends; it
/// dims the unwindowed term by 1 − w ≈ 2(d/r)⁴ near the light: 0.3 % at r/5, 12 % at r/2. Shared by
/// the shader (`lighting.glsl`) and the reference.
pub fn range_window(d: f64, range: f64) -> f64 {
    let x = d / range;
    let w = (1.0 - x * x * x * x).clamp(0.0, 1.0);
    w * w
}

impl Light {
    /// A light of `kind` with S4's defaults (the seed's warm white (1.0, 0.9, 0.8) for every
    /// colour, strengths 0.125 / 1.25 / 2.375, attenuation (1, 0.09, 0.032)), no shadow and no
    /// marker: the tests' and the stress suite's light (a scene file's lights take the same
    /// defaults in description/validate.rs, with their own shadow and marker rules).
    pub fn with_defaults(kind: LightKind) -> Light {
        use super::description::{DEFAULT_ATTENUATION, DEFAULT_LIGHT_COLOUR, DEFAULT_STRENGTHS};
        let colour = Vec3::from_array(DEFAULT_LIGHT_COLOUR);
        let [k_ambient, k_diffuse, k_specular] = DEFAULT_STRENGTHS;
        Light {
            name: "light".into(),
            kind,
            ambient: colour,
            diffuse: colour,
            specular: colour,
            k_ambient,
            k_diffuse,
            k_specular,
            attenuation: DEFAULT_ATTENUATION,
            range: None,
            cast_shadows: false,
            marker: false,
            shadow: LightShadow::default(),
        }
    }

    pub fn position(&self) -> Option<Vec3> {
        match self.kind {
            LightKind::Directional { .. } => None,
            LightKind::Point { position } | LightKind::Spot { position, .. } => Some(position),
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

    // If this fails, a light's marker (S14) is not drawn in the light's hue at full brightness:
    // the renderer draws markers in `marker_colour` (the CPU reference draws no markers).
    #[test]
    fn marker_colour_is_the_diffuse_hue_at_full_brightness() {
        let light = |diffuse| Light {
            name: "l".into(),
            kind: LightKind::Point { position: Vec3::ZERO },
            ambient: Vec3::ONE,
            diffuse,
            specular: Vec3::ONE,
            k_ambient: 0.1,
            k_diffuse: 1.0,
            k_specular: 1.0,
            attenuation: [1.0, 0.09, 0.032],
            range: None,
            cast_shadows: false,
            marker: true,
            shadow: LightShadow::default(),
        };
        assert_eq!(light(Vec3::new(4.0, 2.0, 1.0)).marker_colour(), Vec3::new(1.0, 0.5, 0.25));
        assert_eq!(light(Vec3::new(0.2, 0.1, 0.0)).marker_colour(), Vec3::new(1.0, 0.5, 0.0));
        assert_eq!(light(Vec3::ZERO).marker_colour(), Vec3::ONE, "a black light's marker is white, not NaN");
    }

    // If this fails, a filter's name does not round-trip (the command line, the bench reports and
    // the viewer would disagree), or the F key skips a filter.
    #[test]
    fn filter_names_round_trip_and_next_cycles_every_filter() {
        for (filter, name) in ShadowFilter::ALL {
            assert_eq!(filter.to_string(), name);
            assert_eq!(name.parse::<ShadowFilter>(), Ok(filter));
            assert_eq!(name.to_ascii_uppercase().parse::<ShadowFilter>(), Ok(filter));
        }
        let e = "pcf4".parse::<ShadowFilter>().expect_err("unknown");
        assert!(e.contains("pcf4") && e.contains("hard, pcf3, pcf5, pcf7, poisson, pcss"), "{e}");
        let mut f = ShadowFilter::Hard;
        let mut seen = Vec::new();
        for _ in 0..ShadowFilter::ALL.len() {
            seen.push(f);
            f = f.next();
        }
        assert_eq!(f, ShadowFilter::Hard, "back to the first after the last");
        assert_eq!(seen, ShadowFilter::ALL.map(|(f, _)| f));
    }
}
