//! The quality settings `ashlight bench` sweeps (S19): the `--sweep AXIS=V1,V2,...` syntax, the
//! grid of points it spans, and how one point is applied to a scene.
//!
//! Axes and values:
//!
//! - `resolution`: shadow-map side in texels, integers in 16..=8192 (e.g. `512,1024,2048,4096`);
//! - `filter`: `hard`, `pcf3`, `pcf5`, `pcf7`, `poisson`, `pcss`;
//! - `samples`: MSAA samples per pixel, `1`, `2`, `4`, `8`, `16`, `32`, `64`;
//! - `bias`: a preset (`none`, `low`, `default`, `high`, see [`BiasPreset`]) or a custom
//!   `SLOPE:CONSTANT:NORMAL_OFFSET` triple in shadow texels, each in [0, 64];
//! - `cascades`: directional lights' cascade counts, `scene` (the scene's own setting, the
//!   default) or integers in 1..=8 (e.g. `1,2,4`).
//!
//! Each `--sweep` names one axis; an axis that is not named keeps its default list (the full
//! grid, or the small `--quick` one meant for lavapipe). The grid is the cross product, ordered
//! resolution-major so neighbouring points share a shadow-map size.

use std::fmt;

use crate::scene::{DEFAULT_SHADOW_BIAS, MAX_CASCADES, Scene, ShadowBias, ShadowFilter};

/// Shadow-map sides the sweep accepts: the scene file's own bounds.
pub const MIN_RESOLUTION: u32 = 16;
pub const MAX_RESOLUTION: u32 = 8192;

/// Bias factors are shadow texels; the scene file accepts [0, 64] too.
const MAX_BIAS: f32 = 64.0;

/// The axes, as named on the command line.
pub const AXES: [&str; 5] = ["resolution", "filter", "samples", "bias", "cascades"];

/// A named or custom shadow bias (S11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BiasPreset {
    /// No bias at all: shows acne.
    None,
    /// Half the default in every factor.
    Low,
    /// `DEFAULT_SHADOW_BIAS`, the measured default.
    Default,
    /// Four times the default: shows peter-panning.
    High,
    /// Given on the command line as `slope:constant:normal_offset`.
    Custom(ShadowBias),
}

impl BiasPreset {
    pub fn bias(self) -> ShadowBias {
        let scaled = |k: f32| ShadowBias {
            slope: DEFAULT_SHADOW_BIAS.slope * k,
            constant: DEFAULT_SHADOW_BIAS.constant * k,
            normal_offset: DEFAULT_SHADOW_BIAS.normal_offset * k,
        };
        match self {
            Self::None => scaled(0.0),
            Self::Low => scaled(0.5),
            Self::Default => DEFAULT_SHADOW_BIAS,
            Self::High => scaled(4.0),
            Self::Custom(b) => b,
        }
    }
}

impl fmt::Display for BiasPreset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::None => f.write_str("none"),
            Self::Low => f.write_str("low"),
            Self::Default => f.write_str("default"),
            Self::High => f.write_str("high"),
            Self::Custom(b) => write!(f, "{}:{}:{}", b.slope, b.constant, b.normal_offset),
        }
    }
}

/// The filter's name on the command line and in the reports.
pub fn filter_name(filter: ShadowFilter) -> String {
    filter.to_string()
}

/// One point of the grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepPoint {
    pub resolution: u32,
    pub filter: ShadowFilter,
    pub samples: u32,
    pub bias: BiasPreset,
    /// Directional lights' cascades; `None`: the scene's own setting.
    pub cascades: Option<u32>,
}

/// A cascade setting as the reports write it: `scene` or the count.
pub fn cascades_name(cascades: Option<u32>) -> String {
    cascades.map_or_else(|| "scene".into(), |n| n.to_string())
}

impl SweepPoint {
    /// Set the scene's shadow settings to this point. Per-light filter and bias overrides are
    /// cleared so that every light uses the point's settings (otherwise a light's own `filter`
    /// would silently ignore the axis); per-light resolution classes and radii are kept, since
    /// they describe the scene rather than a quality setting. Light markers are turned off: the
    /// reference does not draw them, and they are not part of what is being measured.
    pub fn apply(&self, scene: &mut Scene) {
        scene.shadows.resolution = self.resolution;
        scene.shadows.filter = self.filter;
        scene.shadows.bias = self.bias.bias();
        if let Some(n) = self.cascades {
            scene.shadows.cascades = Some(n);
            scene.lights.iter_mut().for_each(|l| l.shadow.cascades = None);
        }
        for light in &mut scene.lights {
            light.shadow.filter = None;
            light.shadow.bias = None;
        }
        scene.markers = false;
    }

    /// A short name for files and progress lines, e.g. `r1024-pcf3-s4-default` (and `-c4` where
    /// the point sets the cascades).
    pub fn slug(&self) -> String {
        let bias = self.bias.to_string().replace(':', "_");
        let cascades = self.cascades.map_or(String::new(), |n| format!("-c{n}"));
        format!("r{}-{}-s{}-{bias}{cascades}", self.resolution, filter_name(self.filter), self.samples)
    }
}

impl fmt::Display for SweepPoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "resolution {} filter {} samples {} bias {} cascades {}",
            self.resolution,
            filter_name(self.filter),
            self.samples,
            self.bias,
            cascades_name(self.cascades)
        )
    }
}

/// A bad `--sweep` argument; every message names the axis (and the value) at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    #[error("--sweep `{text}`: expected AXIS=VALUE[,VALUE...] with AXIS one of {}", AXES.join(", "))]
    Syntax { text: String },
    #[error("--sweep: unknown axis `{axis}` (expected one of {})", AXES.join(", "))]
    UnknownAxis { axis: String },
    #[error("--sweep {axis}: the axis is given twice (list every value in one --sweep {axis}=...)")]
    RepeatedAxis { axis: &'static str },
    #[error("--sweep {axis}: empty value in `{text}`")]
    EmptyValue { axis: &'static str, text: String },
    #[error("--sweep {axis}: invalid value `{value}`: {reason}")]
    Value { axis: &'static str, value: String, reason: String },
    #[error("--sweep {axis}: value `{value}` is listed twice")]
    RepeatedValue { axis: &'static str, value: String },
}

/// The values of each axis; the grid is their cross product.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSpec {
    pub resolutions: Vec<u32>,
    pub filters: Vec<ShadowFilter>,
    pub samples: Vec<u32>,
    pub biases: Vec<BiasPreset>,
    pub cascades: Vec<Option<u32>>,
}

impl SweepSpec {
    /// The full grid: 4 resolutions × 6 filters × 2 sample counts × 3 biases = 144.
    pub fn full() -> Self {
        Self {
            resolutions: vec![512, 1024, 2048, 4096],
            filters: vec![
                ShadowFilter::Hard,
                ShadowFilter::Pcf { size: 3 },
                ShadowFilter::Pcf { size: 5 },
                ShadowFilter::Pcf { size: 7 },
                ShadowFilter::Poisson,
                ShadowFilter::Pcss,
            ],
            samples: vec![1, 4],
            biases: vec![BiasPreset::Default, BiasPreset::Low, BiasPreset::High],
            cascades: vec![None],
        }
    }

    /// A small grid for a CPU Vulkan driver: 3 resolutions × 4 filters, 1 sample, default bias.
    pub fn quick() -> Self {
        Self {
            resolutions: vec![512, 1024, 2048],
            filters: vec![ShadowFilter::Hard, ShadowFilter::Pcf { size: 3 }, ShadowFilter::Poisson, ShadowFilter::Pcss],
            samples: vec![1],
            biases: vec![BiasPreset::Default],
            cascades: vec![None],
        }
    }

    /// Parse `--sweep` arguments over the defaults (`quick` or `full`).
    pub fn parse<S: AsRef<str>>(args: &[S], quick: bool) -> Result<Self, SpecError> {
        let mut spec = if quick { Self::quick() } else { Self::full() };
        let mut seen: Vec<&'static str> = Vec::new();
        for arg in args {
            let text = arg.as_ref().trim();
            let Some((name, values)) = text.split_once('=') else {
                return Err(SpecError::Syntax { text: text.to_string() });
            };
            let name = name.trim().to_ascii_lowercase();
            let axis: &'static str = match name.as_str() {
                "resolution" | "res" => "resolution",
                "filter" => "filter",
                "samples" | "msaa" => "samples",
                "bias" => "bias",
                "cascades" => "cascades",
                "" => return Err(SpecError::Syntax { text: text.to_string() }),
                _ => return Err(SpecError::UnknownAxis { axis: name }),
            };
            if seen.contains(&axis) {
                return Err(SpecError::RepeatedAxis { axis });
            }
            seen.push(axis);
            let items = split_values(axis, values)?;
            match axis {
                "resolution" => spec.resolutions = parse_list(axis, &items, parse_resolution)?,
                "filter" => spec.filters = parse_list(axis, &items, str::parse::<ShadowFilter>)?,
                "samples" => spec.samples = parse_list(axis, &items, parse_samples)?,
                "cascades" => spec.cascades = parse_list(axis, &items, parse_cascades)?,
                _ => spec.biases = parse_list(axis, &items, parse_bias)?,
            }
        }
        Ok(spec)
    }

    /// Number of points in the grid.
    pub fn len(&self) -> usize {
        self.resolutions.len() * self.filters.len() * self.samples.len() * self.biases.len() * self.cascades.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every point, resolution-major, then filter, samples, bias and cascades.
    pub fn points(&self) -> Vec<SweepPoint> {
        let mut points = Vec::with_capacity(self.len());
        for &resolution in &self.resolutions {
            for &filter in &self.filters {
                for &samples in &self.samples {
                    for &bias in &self.biases {
                        for &cascades in &self.cascades {
                            points.push(SweepPoint { resolution, filter, samples, bias, cascades });
                        }
                    }
                }
            }
        }
        points
    }
}

fn split_values<'a>(axis: &'static str, values: &'a str) -> Result<Vec<&'a str>, SpecError> {
    let items: Vec<&str> = values.split(',').map(str::trim).collect();
    if items.iter().any(|v| v.is_empty()) {
        return Err(SpecError::EmptyValue { axis, text: format!("{axis}={values}") });
    }
    Ok(items)
}

/// Parse each value, rejecting repeats (a repeated point would be measured twice and shown as
/// two points on the plot).
fn parse_list<T: PartialEq>(
    axis: &'static str,
    items: &[&str],
    parse: fn(&str) -> Result<T, String>,
) -> Result<Vec<T>, SpecError> {
    let mut out: Vec<T> = Vec::with_capacity(items.len());
    for &item in items {
        let value = parse(item).map_err(|reason| SpecError::Value { axis, value: item.to_string(), reason })?;
        if out.contains(&value) {
            return Err(SpecError::RepeatedValue { axis, value: item.to_string() });
        }
        out.push(value);
    }
    Ok(out)
}

fn parse_resolution(text: &str) -> Result<u32, String> {
    let range = || format!("a shadow-map side must be an integer in {MIN_RESOLUTION}..={MAX_RESOLUTION}");
    let value: u32 = text.parse().map_err(|_| range())?;
    if !(MIN_RESOLUTION..=MAX_RESOLUTION).contains(&value) {
        return Err(range());
    }
    Ok(value)
}

fn parse_cascades(text: &str) -> Result<Option<u32>, String> {
    if text.eq_ignore_ascii_case("scene") {
        return Ok(None);
    }
    match text.parse::<u32>() {
        Ok(n) if (1..=MAX_CASCADES).contains(&n) => Ok(Some(n)),
        _ => Err(format!("expected `scene` or a cascade count in 1..={MAX_CASCADES}")),
    }
}

fn parse_samples(text: &str) -> Result<u32, String> {
    const ALLOWED: [u32; 7] = [1, 2, 4, 8, 16, 32, 64];
    match text.parse::<u32>() {
        Ok(n) if ALLOWED.contains(&n) => Ok(n),
        _ => Err("expected a sample count of 1, 2, 4, 8, 16, 32 or 64".into()),
    }
}

fn parse_bias(text: &str) -> Result<BiasPreset, String> {
    Ok(match text.to_ascii_lowercase().as_str() {
        "none" => BiasPreset::None,
        "low" => BiasPreset::Low,
        "default" => BiasPreset::Default,
        "high" => BiasPreset::High,
        custom => {
            let usage =
                "expected none, low, default, high or SLOPE:CONSTANT:NORMAL_OFFSET (shadow texels, each in [0, 64])";
            let parts: Vec<&str> = custom.split(':').collect();
            let [slope, constant, normal_offset] = parts.as_slice() else {
                return Err(usage.into());
            };
            let factor = |s: &str| -> Result<f32, String> {
                match s.trim().parse::<f32>() {
                    Ok(v) if v.is_finite() && (0.0..=MAX_BIAS).contains(&v) => Ok(v),
                    _ => Err(usage.to_string()),
                }
            };
            BiasPreset::Custom(ShadowBias {
                slope: factor(slope)?,
                constant: factor(constant)?,
                normal_offset: factor(normal_offset)?,
            })
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    // A valid spec must give exactly the cross product in resolution-major order, with the
    // unnamed axis (bias) at its default; a wrong order or a dropped value fails.
    #[test]
    fn valid_spec_gives_the_expected_grid() {
        let spec = SweepSpec::parse(&["resolution=512,2048", "filter=hard,pcf3", "samples=1,4"], true).unwrap();
        assert_eq!(spec.biases, vec![BiasPreset::Default]);
        let points = spec.points();
        assert_eq!(points.len(), 8);
        assert_eq!(spec.len(), 8);
        let expected_first = SweepPoint {
            resolution: 512,
            filter: ShadowFilter::Hard,
            samples: 1,
            bias: BiasPreset::Default,
            cascades: None,
        };
        assert_eq!(points[0], expected_first);
        assert_eq!(points[1], SweepPoint { samples: 4, ..expected_first });
        assert_eq!(points[2], SweepPoint { filter: ShadowFilter::Pcf { size: 3 }, ..expected_first });
        assert_eq!(
            points[7],
            SweepPoint { resolution: 2048, filter: ShadowFilter::Pcf { size: 3 }, samples: 4, ..expected_first }
        );
        // Without --sweep: the full grid and the quick grid.
        assert_eq!(SweepSpec::parse::<&str>(&[], false).unwrap().len(), 144);
        assert_eq!(SweepSpec::parse::<&str>(&[], true).unwrap(), SweepSpec::quick());
    }

    // Presets and custom biases must parse to the documented values and print back the way
    // they were given (the CSV's bias column).
    #[test]
    fn bias_values() {
        let spec = SweepSpec::parse(&["bias=none, HIGH ,1.5:0:2", "res=4096"], false).unwrap();
        assert_eq!(spec.resolutions, vec![4096]);
        assert_eq!(spec.biases[0].bias(), ShadowBias { slope: 0.0, constant: 0.0, normal_offset: 0.0 });
        assert_eq!(spec.biases[1].bias().slope, DEFAULT_SHADOW_BIAS.slope * 4.0);
        assert_eq!(spec.biases[2], BiasPreset::Custom(ShadowBias { slope: 1.5, constant: 0.0, normal_offset: 2.0 }));
        assert_eq!(spec.biases[2].to_string(), "1.5:0:2");
        assert_eq!(spec.biases[1].to_string(), "high");
    }

    // Every bad argument must be an error that names the axis and the offending value, so the
    // user knows which of several --sweep arguments to fix.
    #[test]
    fn invalid_specs_name_axis_and_value() {
        let err = |args: &[&str]| SweepSpec::parse(args, false).unwrap_err().to_string();
        let e = err(&["filter=hard,pcf4"]);
        assert!(e.contains("filter") && e.contains("`pcf4`"), "{e}");
        let e = err(&["resolution=512,9000"]);
        assert!(e.contains("resolution") && e.contains("`9000`") && e.contains("8192"), "{e}");
        let e = err(&["resolution=big"]);
        assert!(e.contains("resolution") && e.contains("`big`"), "{e}");
        let e = err(&["samples=3"]);
        assert!(e.contains("samples") && e.contains("`3`"), "{e}");
        let e = err(&["bias=medium"]);
        assert!(e.contains("bias") && e.contains("`medium`"), "{e}");
        let e = err(&["bias=1:2"]);
        assert!(e.contains("bias") && e.contains("`1:2`"), "{e}");
        let e = err(&["bias=1:2:65"]);
        assert!(e.contains("bias") && e.contains("`1:2:65`"), "{e}");
        let e = err(&["colour=red"]);
        assert!(e.contains("unknown axis `colour`"), "{e}");
        let e = err(&["filter"]);
        assert!(e.contains("`filter`") && e.contains("AXIS=VALUE"), "{e}");
        let e = err(&["filter=hard,"]);
        assert!(e.contains("filter") && e.contains("empty value"), "{e}");
        let e = err(&["filter=hard", "filter=pcss"]);
        assert!(e.contains("filter") && e.contains("twice"), "{e}");
        let e = err(&["samples=4,4"]);
        assert!(e.contains("samples") && e.contains("`4`") && e.contains("twice"), "{e}");
        let e = err(&["cascades=0"]);
        assert!(e.contains("cascades") && e.contains("`0`") && e.contains("1..=8"), "{e}");
        let e = err(&["cascades=2,9"]);
        assert!(e.contains("cascades") && e.contains("`9`"), "{e}");
    }

    // The cascades axis: `scene` keeps the scene's own count, a number sets it for every light
    // (a light's own count cleared), and the points carry it in their names.
    #[test]
    fn the_cascades_axis_sets_every_directional_light() {
        let spec = SweepSpec::parse(&["cascades=scene,1,4"], true).unwrap();
        assert_eq!(spec.cascades, vec![None, Some(1), Some(4)]);
        assert_eq!(spec.len(), SweepSpec::quick().len() * 3);
        let mut scene = crate::scene::description::default_scene().unwrap();
        scene.lights[0].shadow.cascades = Some(2);
        let point = SweepPoint { cascades: Some(4), ..spec.points()[0] };
        point.apply(&mut scene);
        assert_eq!(scene.shadows.cascades, Some(4));
        assert!(scene.lights.iter().all(|l| l.shadow.cascades.is_none()));
        assert!(point.slug().ends_with("-c4"), "{}", point.slug());
        assert!(!spec.points()[0].slug().contains("-c"));
    }

    // Applying a point must set the scene-wide settings and clear per-light overrides; if a
    // light's own filter survived, the filter axis would not change what that light renders.
    #[test]
    fn apply_sets_scene_and_clears_light_overrides() {
        let mut scene = crate::scene::description::default_scene().unwrap();
        scene.lights[0].shadow.filter = Some(ShadowFilter::Pcss);
        scene.lights[0].shadow.bias = Some(DEFAULT_SHADOW_BIAS);
        let point = SweepPoint {
            resolution: 2048,
            filter: ShadowFilter::Pcf { size: 5 },
            samples: 4,
            bias: BiasPreset::Low,
            cascades: None,
        };
        point.apply(&mut scene);
        assert_eq!(scene.shadows.resolution, 2048);
        assert_eq!(scene.shadows.filter, ShadowFilter::Pcf { size: 5 });
        assert_eq!(scene.shadows.bias, BiasPreset::Low.bias());
        assert!(scene.lights.iter().all(|l| l.shadow.filter.is_none() && l.shadow.bias.is_none()));
        assert!(!scene.markers);
        assert_eq!(point.slug(), "r2048-pcf5-s4-low");
    }
}
