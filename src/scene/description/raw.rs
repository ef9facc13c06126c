//! The scene file as serde reads it: every table with `deny_unknown_fields`, every value that is
//! checked later wrapped in `Spanned` so a failure points at it, and small value types whose own
//! `Deserialize` rejects what no field may hold (NaN, infinities, huge numbers, negative colours,
//! lists longer than a scene may have). Nothing here decides defaults or cross-field rules; that
//! is `validate`'s job.

use std::fmt;
use std::marker::PhantomData;

use serde::Deserialize;
use serde::de::{self, SeqAccess, Visitor};
use toml::Spanned;

use super::{MAX_LIGHTS, MAX_MAGNITUDE, MAX_MATERIALS, MAX_OBJECTS, MAX_SCALE, MIN_SCALE};
use crate::scene::ShadingModel;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFile {
    pub scene: Option<RawSceneTable>,
    pub camera: Option<RawCamera>,
    #[serde(default)]
    pub lights: Limited<Spanned<RawLight>, MAX_LIGHTS>,
    #[serde(default)]
    pub materials: Limited<Spanned<RawMaterial>, MAX_MATERIALS>,
    #[serde(default)]
    pub objects: Limited<Spanned<RawObject>, MAX_OBJECTS>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSceneTable {
    pub shading: Option<ShadingModel>,
    pub background: Option<Colour>,
    pub markers: Option<bool>,
    pub shadows: Option<RawShadows>,
}

/// `[scene.shadows]`: ambient reduce factor, filter, map resolution and bias.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawShadows {
    pub reduce: Option<Spanned<Num>>,
    pub filter: Option<RawFilter>,
    pub resolution: Option<Spanned<i64>>,
    pub bias: Option<RawBias>,
    pub max_layers: Option<Spanned<i64>>,
    pub max_memory_mib: Option<Spanned<i64>>,
    pub cascades: Option<Spanned<i64>>,
    pub cascade_lambda: Option<Spanned<Num>>,
    pub shadow_distance: Option<Spanned<Num>>,
}

/// A shadow filter by name (S8).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum RawFilter {
    Hard,
    Pcf3,
    Pcf5,
    Pcf7,
    Poisson,
    Pcss,
}

/// Shadow bias in shadow-map texels (S11); omitted keys keep the default.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBias {
    pub slope: Option<Spanned<Num>>,
    pub constant: Option<Spanned<Num>>,
    pub normal_offset: Option<Spanned<Num>>,
}

/// A light's shadow-map size relative to the scene's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum RawResolutionClass {
    Full,
    Half,
    Quarter,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCamera {
    pub position: Option<Spanned<Point>>,
    pub target: Option<Spanned<Point>>,
    pub up: Option<Spanned<Vector>>,
    pub fov_y_deg: Option<Spanned<Num>>,
    pub near: Option<Spanned<Num>>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum LightType {
    Directional,
    Point,
    Spot,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLight {
    #[serde(rename = "type")]
    pub kind: LightType,
    pub name: Option<String>,
    pub position: Option<Spanned<Point>>,
    pub direction: Option<Spanned<Vector>>,
    pub colour: Option<Colour>,
    pub ambient: Option<Colour>,
    pub diffuse: Option<Colour>,
    pub specular: Option<Colour>,
    pub ambient_strength: Option<Spanned<Num>>,
    pub diffuse_strength: Option<Spanned<Num>>,
    pub specular_strength: Option<Spanned<Num>>,
    pub attenuation: Option<Spanned<Vector>>,
    pub range: Option<Spanned<Num>>,
    pub inner_deg: Option<Spanned<Num>>,
    pub outer_deg: Option<Spanned<Num>>,
    pub cast_shadows: Option<bool>,
    pub marker: Option<Spanned<bool>>,
    pub shadow_filter: Option<RawFilter>,
    pub shadow_bias: Option<RawBias>,
    pub shadow_resolution: Option<RawResolutionClass>,
    pub radius: Option<Spanned<Num>>,
    pub cascades: Option<Spanned<i64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMaterial {
    pub name: Spanned<String>,
    pub diffuse: Option<Spanned<Surface>>,
    pub specular: Option<Spanned<Surface>>,
    pub shininess: Option<Spanned<Num>>,
    pub alpha: Option<Spanned<Num>>,
    /// A cut-out mask image (its alpha channel, or its first channel where it has no alpha).
    pub cutout: Option<Spanned<String>>,
    pub model: Option<ShadingModel>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum PrimitiveKind {
    Plane,
    Cube,
    Tetrahedron,
    Sphere,
    Cone,
    Cylinder,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObject {
    pub name: Option<String>,
    pub model: Option<Spanned<String>>,
    pub crease_angle_deg: Option<Spanned<Num>>,
    pub primitive: Option<Spanned<PrimitiveKind>>,
    pub segments: Option<Spanned<i64>>,
    pub rings: Option<Spanned<i64>>,
    pub position: Option<Point>,
    pub rotation_deg: Option<Vector>,
    pub scale: Option<Scale>,
    pub material: Option<Spanned<String>>,
    /// MTL material name → scene material (or another material of the model's libraries).
    pub materials: Option<Spanned<std::collections::BTreeMap<String, Spanned<String>>>>,
    pub cast_shadows: Option<bool>,
}

/// A finite number no larger in magnitude than `MAX_MAGNITUDE`, read from a TOML integer or
/// float. TOML accepts `nan` and `inf`; a scene never may, since they reach pixels as NaN (S20).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Num(pub f32);

fn check_number<E: de::Error>(v: f64) -> Result<f32, E> {
    // In range, so the conversion neither overflows nor loses more than rounding.
    check_coordinate(v).map(|v| v as f32)
}

/// `check_number` without the rounding to f32: positions keep double precision until they are
/// rebased onto the scene's origin (`validate::origin_of`).
fn check_coordinate<E: de::Error>(v: f64) -> Result<f64, E> {
    if !v.is_finite() {
        return Err(E::custom(format!("must be a finite number, found {v}")));
    }
    if v.abs() > f64::from(MAX_MAGNITUDE) {
        return Err(E::custom(format!("{v} is out of range: numbers in a scene must lie within ±{MAX_MAGNITUDE:e}")));
    }
    Ok(v)
}

/// Reads one number and applies a field-specific check inside the visitor, where a failure
/// still gets the number's own span (an error raised after `deserialize_any` returns would get
/// only the enclosing array's).
#[derive(Clone, Copy)]
struct NumVisitor(fn(f32) -> Result<(), String>);

impl NumVisitor {
    fn accept<E: de::Error>(self, v: f64) -> Result<f32, E> {
        let v = check_number(v)?;
        (self.0)(v).map_err(E::custom)?;
        Ok(v)
    }
}

impl Visitor<'_> for NumVisitor {
    type Value = f32;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number")
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f32, E> {
        self.accept(v as f64)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f32, E> {
        self.accept(v as f64)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f32, E> {
        self.accept(v)
    }
}

impl<'de> de::DeserializeSeed<'de> for NumVisitor {
    type Value = f32;

    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<f32, D::Error> {
        d.deserialize_any(self)
    }
}

fn any_number(_: f32) -> Result<(), String> {
    Ok(())
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(NumVisitor(any_number)).map(Num)
    }
}

/// Reads exactly three numbers, each read (and checked, naming what is wrong) by `seed`.
fn visit_three<'de, A: SeqAccess<'de>, S>(
    mut seq: A,
    what: &dyn fmt::Display,
    seed: S,
) -> Result<[S::Value; 3], A::Error>
where
    S: de::DeserializeSeed<'de> + Copy,
    S::Value: Default + Copy,
{
    let mut out = [S::Value::default(); 3];
    for (i, slot) in out.iter_mut().enumerate() {
        let Some(v) = seq.next_element_seed(seed)? else {
            return Err(de::Error::custom(format!(
                "expected {what}, found {i} number{}",
                if i == 1 { "" } else { "s" }
            )));
        };
        *slot = v;
    }
    if seq.next_element::<de::IgnoredAny>()?.is_some() {
        return Err(de::Error::custom(format!("expected {what}, found more than 3 values")));
    }
    Ok(out)
}

/// Three finite numbers `[x, y, z]`: positions, directions, attenuation coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Vector(pub [f32; 3]);

impl<'de> Deserialize<'de> for Vector {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Vector;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an array of 3 numbers [x, y, z]")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Vector, A::Error> {
                visit_three(seq, &"3 numbers [x, y, z]", NumVisitor(any_number)).map(Vector)
            }
        }
        d.deserialize_any(V)
    }
}

/// A point `[x, y, z]` in double precision: camera, light and object positions. Each is rebased
/// onto the scene's origin before it is rounded to f32 (`validate::rebase`), so a scene placed
/// 10⁶ m from the world's origin keeps the detail it has at the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Point(pub [f64; 3]);

/// Reads one coordinate of a `Point` (its own span on failure, as `NumVisitor`).
#[derive(Clone, Copy)]
struct CoordinateSeed;

impl Visitor<'_> for CoordinateSeed {
    type Value = f64;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number")
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        check_coordinate(v as f64)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        check_coordinate(v as f64)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        check_coordinate(v)
    }
}

impl<'de> de::DeserializeSeed<'de> for CoordinateSeed {
    type Value = f64;

    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<f64, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Deserialize<'de> for Point {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Point;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an array of 3 numbers [x, y, z]")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Point, A::Error> {
                visit_three(seq, &"3 numbers [x, y, z]", CoordinateSeed).map(Point)
            }
        }
        d.deserialize_any(V)
    }
}

fn check_colour_component(v: f32) -> Result<(), String> {
    if v < 0.0 {
        Err(format!("colour components must be >= 0 (linear RGB; values above 1 are allowed), found {v}"))
    } else {
        Ok(())
    }
}

/// Linear RGB `[r, g, b]`, each >= 0 (above 1 is fine: HDR).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Colour(pub [f32; 3]);

impl<'de> Deserialize<'de> for Colour {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Colour;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a linear RGB colour [r, g, b]")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Colour, A::Error> {
                visit_three(seq, &"a colour [r, g, b]", NumVisitor(check_colour_component)).map(Colour)
            }
        }
        d.deserialize_any(V)
    }
}

/// A material's diffuse or specular layer: a colour, or a texture file (S6).
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Surface {
    Colour([f32; 3]),
    Texture(String),
}

impl<'de> Deserialize<'de> for Surface {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Surface;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a colour [r, g, b] or a texture path string")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Surface, E> {
                if v.trim().is_empty() {
                    return Err(E::custom("a texture path must not be empty"));
                }
                Ok(Surface::Texture(v.to_owned()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Surface, A::Error> {
                visit_three(seq, &"a colour [r, g, b] or a texture path string", NumVisitor(check_colour_component))
                    .map(Surface::Colour)
            }
        }
        d.deserialize_any(V)
    }
}

fn check_scale_component(v: f32) -> Result<(), String> {
    if (MIN_SCALE..=MAX_SCALE).contains(&v) {
        Ok(())
    } else {
        Err(format!(
            "scale factors must lie in [{MIN_SCALE:e}, {MAX_SCALE:e}] (zero or negative scale \
             would collapse or mirror the mesh), found {v}"
        ))
    }
}

/// `scale = 2` or `scale = [x, y, z]`, every factor positive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Scale(pub [f32; 3]);

impl<'de> Deserialize<'de> for Scale {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl V {
            fn uniform<E: de::Error>(v: f64) -> Result<Scale, E> {
                NumVisitor(check_scale_component).accept(v).map(|v| Scale([v; 3]))
            }
        }
        impl<'de> Visitor<'de> for V {
            type Value = Scale;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or an array of 3 numbers [x, y, z]")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Scale, E> {
                Self::uniform(v as f64)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Scale, E> {
                Self::uniform(v as f64)
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Scale, E> {
                Self::uniform(v)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Scale, A::Error> {
                visit_three(seq, &"3 scale factors [x, y, z]", NumVisitor(check_scale_component)).map(Scale)
            }
        }
        d.deserialize_any(V)
    }
}

/// A list that refuses its `N + 1`-th entry, so a hostile file cannot make us build a million
/// lights (each entry is checked before the next is read).
#[derive(Debug)]
pub(super) struct Limited<T, const N: usize>(pub Vec<T>);

impl<T, const N: usize> Default for Limited<T, N> {
    fn default() -> Self {
        Self(Vec::new())
    }
}

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Limited<T, N> {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T, const N: usize>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for V<T, N> {
            type Value = Limited<T, N>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "an array of at most {N} tables")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(N).min(256));
                while let Some(item) = seq.next_element()? {
                    if out.len() == N {
                        return Err(de::Error::custom(format!("too many entries: a scene may have at most {N}")));
                    }
                    out.push(item);
                }
                Ok(Limited(out))
            }
        }
        d.deserialize_seq(V::<T, N>(PhantomData))
    }
}
