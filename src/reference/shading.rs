//! Local shading in f64: S1's equation for one light (ambient never attenuated nor limited by the
//! spot cone; diffuse and specular attenuated and cone-limited), S2's Phong / Blinn-Phong lobes,
//! S3's light geometry, S9's transmittance, and the S7/S8/S10 mix of shadowed and lit parts.
//! Also the small deterministic random-number generator the reference uses for its samples.
//!
//! Degenerate cases are defined, not left to NaN: a point exactly at a light takes l = n; a zero
//! attenuation denominator is clamped; `pow(0, 0)` is 1 (shininess 0 gives specular 1 where lit).

use glam::{DVec2, DVec3};

use crate::scene::{ColourSource, Light, LightKind, Scene, ShadingModel};

/// Smallest attenuation denominator used, so a = 0 at d = 0 stays finite.
const MIN_ATTENUATION_DENOMINATOR: f64 = 1e-12;

/// A surface colour at texture coordinate `uv`: the constant, or the texture's bilinear sample
/// (linear RGB). A texture index past the end gives black rather than a panic.
pub fn surface_colour(scene: &Scene, source: &ColourSource, uv: DVec2) -> DVec3 {
    surface_colour_over(scene, source, uv, None)
}

/// `surface_colour`, a texture's averaged over the footprint (`du`, `dv`: the parallelogram's
/// edges in texture coordinates, `TextureImage::sample_footprint`) where one is given.
pub fn surface_colour_over(
    scene: &Scene,
    source: &ColourSource,
    uv: DVec2,
    footprint: Option<(DVec2, DVec2)>,
) -> DVec3 {
    match source {
        ColourSource::Constant(c) => c.as_dvec3(),
        ColourSource::Texture(i) => scene.textures.get(*i).map_or(DVec3::ZERO, |t| match footprint {
            Some((du, dv)) => t.sample_footprint(uv, du, dv),
            None => t.sample_linear(uv),
        }),
    }
}

/// A light's three colours (R_ia, R_id, R_is), as emitted or after transmission (S9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightColours {
    pub ambient: DVec3,
    pub diffuse: DVec3,
    pub specular: DVec3,
}

impl LightColours {
    pub fn of(light: &Light) -> Self {
        Self {
            ambient: light.ambient.as_dvec3(),
            diffuse: light.diffuse.as_dvec3(),
            specular: light.specular.as_dvec3(),
        }
    }

    /// S9 applied to all three colours.
    pub fn through(&self, transparent_colour: DVec3, alpha: f64) -> Self {
        Self {
            ambient: transmit(self.ambient, transparent_colour, alpha),
            diffuse: transmit(self.diffuse, transparent_colour, alpha),
            specular: transmit(self.specular, transparent_colour, alpha),
        }
    }

    fn scaled(&self, s: f64) -> Self {
        Self { ambient: self.ambient * s, diffuse: self.diffuse * s, specular: self.specular * s }
    }

    fn plus(&self, o: &Self) -> Self {
        Self {
            ambient: self.ambient + o.ambient,
            diffuse: self.diffuse + o.diffuse,
            specular: self.specular + o.specular,
        }
    }
}

/// S9: light of colour `light` leaving a surface of colour `c_t` and opacity `alpha`:
/// (1 − α)·(light·(1 − α) + c_t·α).
pub fn transmit(light: DVec3, c_t: DVec3, alpha: f64) -> DVec3 {
    let a = alpha.clamp(0.0, 1.0);
    (1.0 - a) * (light * (1.0 - a) + c_t * a)
}

/// What a shading point sees of one light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Visibility {
    /// s̃: the fraction of the light blocked by opaque casters (0 lit, 1 in full shadow).
    pub blocked: f64,
    /// The light's colours as they arrive through transparent casters, averaged over the
    /// unblocked part (the emitted colours where nothing transparent is in the way).
    pub through: LightColours,
}

impl Visibility {
    /// Nothing in the way.
    pub fn lit(light: &Light) -> Self {
        Self { blocked: 0.0, through: LightColours::of(light) }
    }

    /// Fully blocked by an opaque caster.
    pub fn shadowed(light: &Light) -> Self {
        Self { blocked: 1.0, through: LightColours::of(light) }
    }

    /// The average of per-sample visibilities (area lights): each sample is either blocked
    /// or arrives with its own transmitted colours. Exact because shading is linear in them.
    pub fn average(light: &Light, samples: &[Option<LightColours>]) -> Self {
        if samples.is_empty() {
            return Self::lit(light);
        }
        let open: Vec<&LightColours> = samples.iter().flatten().collect();
        let blocked = 1.0 - open.len() as f64 / samples.len() as f64;
        let through = if open.is_empty() {
            LightColours::of(light)
        } else {
            let zero = LightColours { ambient: DVec3::ZERO, diffuse: DVec3::ZERO, specular: DVec3::ZERO };
            open.iter().fold(zero, |acc, c| acc.plus(c)).scaled(1.0 / open.len() as f64)
        };
        Self { blocked, through }
    }
}

/// The surface side of S1 at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    pub position: DVec3,
    /// Unit shading normal (already flipped towards the viewer for back faces).
    pub normal: DVec3,
    /// Unit vector to the eye.
    pub view: DVec3,
    /// R_xd, R_xs (linear RGB).
    pub diffuse: DVec3,
    pub specular: DVec3,
    /// sn.
    pub shininess: f64,
    pub model: ShadingModel,
}

/// Unit vector from `position` to the light and the distance (∞ for directional lights).
/// At the light's own position, `l` is taken to be `normal` (d = 0).
pub fn light_direction(light: &Light, position: DVec3, normal: DVec3) -> (DVec3, f64) {
    match light.kind {
        LightKind::Directional { direction } => {
            let l = -direction.as_dvec3().normalize_or_zero();
            (if l == DVec3::ZERO { normal } else { l }, f64::INFINITY)
        }
        LightKind::Point { position: lp } | LightKind::Spot { position: lp, .. } => {
            let to = lp.as_dvec3() - position;
            let d = to.length();
            if d > 0.0 && d.is_finite() { (to / d, d) } else { (normal, 0.0) }
        }
    }
}

/// 1/(a + b·d + c·d²) in f64 (1 for directional lights), with the denominator kept positive,
/// times the window of an explicit range (`range_window`).
pub fn attenuation(light: &Light, d: f64) -> f64 {
    match light.kind {
        LightKind::Directional { .. } => 1.0,
        _ => {
            let [a, b, c] = light.attenuation.map(f64::from);
            let den = a + b * d + c * d * d;
            let window = light.range.map_or(1.0, |r| crate::scene::light::range_window(d, f64::from(r)));
            if den.is_finite() { window / den.max(MIN_ATTENUATION_DENOMINATOR) } else { 0.0 }
        }
    }
}

/// S3's spot cone factor in f64: smoothstep from cos(outer) to cos(inner) of the angle between
/// the spot axis and `to_fragment` (unit, from the light). Equal angles give a hard step
/// rather than 0/0.
pub fn spot_factor(light: &Light, to_fragment: DVec3) -> f64 {
    match light.kind {
        LightKind::Spot { direction, inner_deg, outer_deg, .. } => {
            let axis = direction.as_dvec3().normalize_or_zero();
            let cos_t = to_fragment.dot(axis);
            let lo = f64::from(outer_deg).to_radians().cos();
            let hi = f64::from(inner_deg).to_radians().cos();
            if hi - lo <= 0.0 {
                return if cos_t >= hi { 1.0 } else { 0.0 };
            }
            let t = ((cos_t - lo) / (hi - lo)).clamp(0.0, 1.0);
            t * t * (3.0 - 2.0 * t)
        }
        _ => 1.0,
    }
}

/// The specular lobe value (S1, S2): 0 where l·n ≤ 0, else max(r·v, 0)^sn (Phong, r =
/// reflect(−l, n)) or max(n·h, 0)^sn (Blinn-Phong, h = normalize(l + v)); 0^0 = 1.
pub fn specular_lobe(model: ShadingModel, l: DVec3, n: DVec3, v: DVec3, shininess: f64) -> f64 {
    if l.dot(n) <= 0.0 {
        return 0.0;
    }
    let base = match model {
        ShadingModel::Phong => {
            let r = 2.0 * l.dot(n) * n - l;
            r.dot(v).max(0.0)
        }
        ShadingModel::BlinnPhong => {
            // l + v = 0 only when the eye looks straight from the light's opposite side; take
            // h = n there (any unit vector gives a finite value; n keeps it continuous in sn = 0).
            let h = (l + v).normalize_or(n);
            n.dot(h).max(0.0)
        }
    };
    let sn = shininess.max(0.0);
    if sn == 0.0 { 1.0 } else { base.powf(sn) }
}

/// One light's S1 terms at `surface` for light colours `colours`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightTerms {
    /// R_a·k_a·R_d: never attenuated, never cone-limited.
    pub ambient: DVec3,
    /// Diffuse and specular, already attenuated and cone-limited.
    pub diffuse: DVec3,
    pub specular: DVec3,
}

pub fn light_terms(light: &Light, colours: &LightColours, surface: &SurfacePoint) -> LightTerms {
    let n = surface.normal;
    let (l, d) = light_direction(light, surface.position, n);
    let ambient = colours.ambient * f64::from(light.k_ambient) * surface.diffuse;
    let scale = attenuation(light, d) * spot_factor(light, -l);
    let diffuse = colours.diffuse * f64::from(light.k_diffuse) * surface.diffuse * l.dot(n).max(0.0) * scale;
    let specular = colours.specular
        * f64::from(light.k_specular)
        * surface.specular
        * specular_lobe(surface.model, l, n, surface.view, surface.shininess)
        * scale;
    LightTerms { ambient, diffuse, specular }
}

/// One light's contribution (S1 with S7–S10): the blocked fraction gets `reduce`·ambient (with the
/// emitted colours: transparency is ignored in opaque shadow), the rest ambient + diffuse +
/// specular with the transmitted colours.
pub fn shade_light(light: &Light, surface: &SurfacePoint, vis: &Visibility, reduce: f64) -> DVec3 {
    let s = vis.blocked.clamp(0.0, 1.0);
    let mut out = DVec3::ZERO;
    if s > 0.0 {
        let emitted = light_terms(light, &LightColours::of(light), surface);
        out += s * reduce * emitted.ambient;
    }
    if s < 1.0 {
        let t = light_terms(light, &vis.through, surface);
        out += (1.0 - s) * (t.ambient + t.diffuse + t.specular);
    }
    out
}

/// splitmix64: small, fast and good enough for stratified jitter; deterministic by seed.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// A generator for one (pixel, sample, purpose) triple, independent of evaluation order,
    /// so parallel renders are reproducible.
    pub fn for_key(seed: u64, a: u64, b: u64, c: u64) -> Self {
        let mut r = Rng(seed ^ 0x9e37_79b9_7f4a_7c15);
        for k in [a, b, c] {
            r.0 ^= k.wrapping_mul(0xbf58_476d_1ce4_e5b9);
            r.next_u64();
        }
        r
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform integer in [0, n) (0 for n = 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { ((self.next_f64() * n as f64) as usize).min(n - 1) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    pub(crate) fn point_light(position: Vec3) -> Light {
        Light { cast_shadows: true, ..Light::with_defaults(LightKind::Point { position }) }
    }

    fn surface(position: DVec3, normal: DVec3, view: DVec3, model: ShadingModel) -> SurfacePoint {
        SurfacePoint {
            position,
            normal,
            view,
            diffuse: DVec3::new(1.0, 227.0 / 255.0, 132.0 / 255.0),
            specular: DVec3::ONE,
            shininess: 32.0,
            model,
        }
    }

    #[test]
    fn phong_and_blinn_differ_at_a_highlight() {
        // Light at 45° from the normal, eye along the normal: Phong's r·v = cos 45°,
        // Blinn's n·h = cos 22.5°. If this fails, a lobe uses the wrong vector or model.
        let n = DVec3::Y;
        let l = DVec3::new(1.0, 1.0, 0.0).normalize();
        let v = DVec3::Y;
        let phong = specular_lobe(ShadingModel::Phong, l, n, v, 32.0);
        let blinn = specular_lobe(ShadingModel::BlinnPhong, l, n, v, 32.0);
        assert!((phong - 45f64.to_radians().cos().powi(32)).abs() < 1e-12);
        assert!((blinn - 22.5f64.to_radians().cos().powi(32)).abs() < 1e-12);
        assert!(blinn > 100.0 * phong);
        // Mirror direction: both are 1.
        let vm = DVec3::new(-1.0, 1.0, 0.0).normalize();
        assert!((specular_lobe(ShadingModel::Phong, l, n, vm, 32.0) - 1.0).abs() < 1e-12);
        // Light below the surface: no specular even for an eye in the lobe.
        assert_eq!(specular_lobe(ShadingModel::BlinnPhong, -l, n, v, 32.0), 0.0);
        // Shininess 0: 1 where lit, even where r·v < 0 (0^0 = 1).
        assert_eq!(specular_lobe(ShadingModel::Phong, l, n, -vm, 0.0), 1.0);
    }

    #[test]
    fn spot_factor_inside_outside_and_between() {
        // If this fails, the cone is inverted, hard-edged, or not S3's smoothstep.
        let mut light = point_light(Vec3::ZERO);
        light.kind = LightKind::Spot { position: Vec3::ZERO, direction: Vec3::NEG_Y, inner_deg: 20.0, outer_deg: 30.0 };
        let at = |deg: f64| {
            let r = deg.to_radians();
            DVec3::new(r.sin(), -r.cos(), 0.0)
        };
        assert_eq!(spot_factor(&light, at(0.0)), 1.0);
        assert_eq!(spot_factor(&light, at(19.9)), 1.0);
        assert_eq!(spot_factor(&light, at(30.1)), 0.0);
        assert_eq!(spot_factor(&light, at(120.0)), 0.0);
        let mid = spot_factor(&light, at(25.0));
        assert!(mid > 0.0 && mid < 1.0);
        // S3's smoothstep between the cosines, written out.
        let t = (25f64.to_radians().cos() - 30f64.to_radians().cos())
            / (20f64.to_radians().cos() - 30f64.to_radians().cos());
        assert!((mid - t * t * (3.0 - 2.0 * t)).abs() < 1e-12, "{mid}");
        // Equal angles: a step, not NaN.
        light.kind = LightKind::Spot { position: Vec3::ZERO, direction: Vec3::NEG_Y, inner_deg: 25.0, outer_deg: 25.0 };
        assert_eq!(spot_factor(&light, at(24.0)), 1.0);
        assert_eq!(spot_factor(&light, at(26.0)), 0.0);
    }

    // If this fails, the reference's lights fall off with distance differently from S1's
    // 1/(a + b·d + c·d²), or a directional light is attenuated.
    // If this fails, an explicit range does not window the direct term as documented: 1 at the
    // light, (1 − (d/r)⁴)² between, exactly 0 from r on; and a light without one is unwindowed.
    #[test]
    fn an_explicit_range_windows_the_attenuation() {
        let mut light = point_light(Vec3::ZERO);
        let plain = attenuation(&light, 2.0);
        light.range = Some(4.0);
        assert_eq!(attenuation(&light, 0.0), 1.0);
        let w = (1.0 - 0.5f64.powi(4)).powi(2);
        assert!((attenuation(&light, 2.0) - plain * w).abs() < 1e-12);
        assert_eq!(attenuation(&light, 4.0), 0.0);
        assert_eq!(attenuation(&light, 9.0), 0.0);
        assert!((crate::scene::light::range_window(0.8, 4.0) - (1.0 - 0.2f64.powi(4)).powi(2)).abs() < 1e-15);
        assert_eq!(crate::render::light_views::light_range(&light), 4.0);
    }

    #[test]
    fn attenuation_is_the_quadratic_of_s1() {
        let mut light = point_light(Vec3::ZERO);
        light.attenuation = [1.0, 0.09, 0.032];
        assert_eq!(attenuation(&light, 0.0), 1.0);
        let d = 3.0f64;
        let expected = 1.0 / (1.0 + 0.09f32 as f64 * d + 0.032f32 as f64 * d * d);
        assert!((attenuation(&light, d) - expected).abs() < 1e-15);
        light.kind = LightKind::Directional { direction: Vec3::NEG_Y };
        assert_eq!(attenuation(&light, 1e6), 1.0, "directional lights are not attenuated");
    }

    #[test]
    fn ambient_is_never_attenuated_nor_cone_limited() {
        // A spot far away pointing elsewhere: only ambient is left, exactly R_a·k_a·R_d, and
        // in shadow exactly reduce times that. If this fails, ambient got attenuated or coned.
        let mut light = point_light(Vec3::new(0.0, 50.0, 0.0));
        light.kind = LightKind::Spot {
            position: Vec3::new(0.0, 50.0, 0.0),
            direction: Vec3::Y,
            inner_deg: 10.0,
            outer_deg: 20.0,
        };
        light.attenuation = [1.0, 5.0, 5.0];
        let s = surface(DVec3::ZERO, DVec3::Y, DVec3::Y, ShadingModel::Phong);
        let amb = light.ambient.as_dvec3() * 0.125 * s.diffuse;
        let lit = shade_light(&light, &s, &Visibility::lit(&light), 0.5);
        assert!((lit - amb).length() < 1e-15, "{lit:?} vs {amb:?}");
        let dark = shade_light(&light, &s, &Visibility::shadowed(&light), 0.5);
        assert!((dark - 0.5 * amb).length() < 1e-15);
        // Point light far away with strong attenuation: ambient unchanged, diffuse tiny.
        let far = point_light(Vec3::new(0.0, 1000.0, 0.0));
        let t = light_terms(&far, &LightColours::of(&far), &s);
        assert!((t.ambient - amb).length() < 1e-15);
        assert!(t.diffuse.max_element() < 1e-4);
    }

    #[test]
    fn s1_closed_form_one_point() {
        // Every factor of S1 by hand for one light. If this fails, a factor is missing,
        // squared, or applied to the wrong term.
        let light = point_light(Vec3::new(3.0, 4.0, 0.0));
        let p = DVec3::ZERO;
        let n = DVec3::Y;
        let v = DVec3::new(-3.0, 4.0, 0.0) / 5.0;
        let s = surface(p, n, v, ShadingModel::Phong);
        let c = light.ambient.as_dvec3();
        let d = 5.0f64;
        // The f32 constants widened, as the renderer reads them (0.09 is not exact in f32).
        let [a, b, c2] = light.attenuation.map(f64::from);
        let att = 1.0 / (a + b * d + c2 * d * d);
        let ln = 0.8;
        // v is the mirror of l: r·v = 1.
        let expect = c * 0.125 * s.diffuse + (c * 1.25 * s.diffuse * ln + c * 2.375) * att;
        let got = shade_light(&light, &s, &Visibility::lit(&light), 0.5);
        assert!((got - expect).length() < 1e-12, "{got:?} vs {expect:?}");
    }

    #[test]
    fn transmit_closed_form() {
        // If this fails, S9's formula is wrong at its ends or in between.
        let l = DVec3::new(1.0, 0.9, 0.8);
        let c = DVec3::new(1.0, 0.0, 0.0);
        assert_eq!(transmit(l, c, 0.0), l);
        assert_eq!(transmit(l, c, 1.0), DVec3::ZERO);
        let a = 0.2;
        let e = (1.0 - a) * (l * (1.0 - a) + c * a);
        assert!((transmit(l, c, a) - e).length() < 1e-15);
    }

    #[test]
    fn no_nan_at_the_light_or_for_zero_normals() {
        // d = 0 (a = 0 too) and a zero normal must give finite colour (S20).
        let mut light = point_light(Vec3::new(1.0, 2.0, 3.0));
        light.attenuation = [0.0, 0.0, 1.0];
        for n in [DVec3::Y, DVec3::ZERO] {
            for model in [ShadingModel::Phong, ShadingModel::BlinnPhong] {
                let s = surface(DVec3::new(1.0, 2.0, 3.0), n, DVec3::Y, model);
                let c = shade_light(&light, &s, &Visibility::lit(&light), 0.5);
                assert!(c.is_finite(), "{c:?}");
                let s = SurfacePoint { view: DVec3::ZERO, ..surface(DVec3::ZERO, n, DVec3::ZERO, model) };
                assert!(shade_light(&light, &s, &Visibility::lit(&light), 0.5).is_finite());
            }
        }
    }
}
