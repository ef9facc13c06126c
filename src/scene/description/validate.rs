//! From what serde read (`raw`) to a `SceneDescription`: defaults filled in, every range and
//! cross-field rule of docs/SCENE.md checked, directions normalised, transforms composed, names
//! resolved to indices, and each model and texture path resolved against the scene's folder and
//! listed once. A failure carries the byte span of the value at fault; `description` turns it
//! into `file:line:column: field ...`.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::{DVec3, Mat4, Vec3};
use toml::Spanned;

use super::locate::LineIndex;
use super::raw::{
    LightType, Num, Point, PrimitiveKind, RawBias, RawCamera, RawFile, RawFilter, RawLight, RawMaterial, RawObject,
    RawResolutionClass, Surface, Vector,
};
use super::{
    AssetRef, DEFAULT_ATTENUATION, DEFAULT_LIGHT_COLOUR, DEFAULT_MATERIAL_NAME, DEFAULT_RINGS, DEFAULT_SEGMENTS,
    DEFAULT_SHININESS, DEFAULT_SPOT_OUTER_DEG, DEFAULT_STRENGTHS, DEFAULT_SURFACE_COLOUR, MAX_MAGNITUDE,
    MAX_PRIMITIVE_SEGMENTS, MAX_PRIMITIVE_VERTICES, MAX_SPOT_OUTER_DEG, MIN_FOV_Y_DEG, MIN_PRIMITIVE_RINGS,
    MIN_PRIMITIVE_SEGMENTS, MaterialOverride, ModelMaterials, OverrideTarget, SPOT_INNER_FRACTION, SceneDescription,
};
use crate::scene::mesh::DEFAULT_CREASE_ANGLE_DEG;
use crate::scene::primitives::Primitive;
use crate::scene::{
    Camera, ColourSource, DEFAULT_SHADOW_BIAS, Light, LightKind, LightShadow, MAX_CASCADES, Material, MeshSource,
    Object, ShadingModel, ShadowBias, ShadowFilter, ShadowSettings,
};

/// A validation failure: the span of the offending value (or of its table) and what is wrong.
#[derive(Debug)]
pub(super) struct Fail {
    pub span: Option<Range<usize>>,
    pub message: String,
}

fn fail<T>(span: Range<usize>, message: impl Into<String>) -> Result<T, Fail> {
    Err(Fail { span: Some(span), message: message.into() })
}

/// Rejects a key that the light or object kind does not use, rather than silently ignoring it.
fn forbid<T>(value: &Option<Spanned<T>>, message: impl FnOnce() -> String) -> Result<(), Fail> {
    match value {
        Some(v) => fail(v.span(), message()),
        None => Ok(()),
    }
}

fn vec3(v: [f32; 3]) -> Vec3 {
    Vec3::from_array(v)
}

/// The grid, in metres, the scene's origin is snapped to: a scene whose camera is within half of
/// it of the world's origin keeps the world's origin (every shipped scene, whose images stay bit
/// for bit), and the camera is at most 64 m from its scene's origin on each axis, where f32
/// resolves 4 µm (at 10⁶ m from the world's origin it resolves 6 cm).
pub const ORIGIN_GRID: f64 = 128.0;

/// The scene's origin: the grid point nearest the camera (`ORIGIN_GRID`). Every position of the
/// scene is stored relative to it, rebased in f64 (`rebase`), so what reaches the renderer and the
/// reference is relative to (about) the camera whatever the world coordinates: f32 keeps 8 mm at
/// 10⁵ m and 6 cm at 10⁶ m, where shadows would show acne and geometry would wobble.
fn origin_of(camera: Option<&RawCamera>) -> DVec3 {
    let position = camera
        .and_then(|c| c.position.as_ref())
        .map_or(Camera::default().position.as_dvec3(), |p| DVec3::from_array(p.get_ref().0));
    (position / ORIGIN_GRID).round() * ORIGIN_GRID
}

/// A position of the scene file relative to the scene's origin, subtracted in f64.
fn rebase(p: &Point, origin: DVec3) -> Vec3 {
    (DVec3::from_array(p.0) - origin).as_vec3()
}

/// Unit vector in double precision (so tiny but non-zero inputs survive), `None` for zero.
fn unit(v: [f32; 3]) -> Option<Vec3> {
    let d = DVec3::from_array(v.map(f64::from));
    let len = d.length();
    (len > 0.0 && len.is_finite()).then(|| (d / len).as_vec3())
}

fn unit_at(v: &Spanned<Vector>, what: &str) -> Result<Vec3, Fail> {
    unit(v.get_ref().0).map_or_else(|| fail(v.span(), format!("{what} must not be the zero vector")), Ok)
}

/// Lexical `.`/`..` removal: resolved paths are compared for de-duplication and looked up in
/// embedded tables, where the file system cannot canonicalise for us.
pub(super) fn normalise(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                let last_is_normal = matches!(out.components().next_back(), Some(Component::Normal(_)));
                if last_is_normal {
                    out.pop();
                } else if !matches!(out.components().next_back(), Some(Component::RootDir | Component::Prefix(_))) {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

#[derive(Hash, PartialEq, Eq)]
enum MeshKey {
    Obj(PathBuf, u32),
    Primitive(PrimitiveKind, u32, u32),
}

/// Everything validation needs that outlives one table.
struct Ctx<'a> {
    lines: LineIndex<'a>,
    base: PathBuf,
    meshes: Vec<AssetRef<MeshSource>>,
    mesh_index: HashMap<MeshKey, usize>,
    textures: Vec<AssetRef<PathBuf>>,
    texture_index: HashMap<PathBuf, usize>,
    /// Upper bound on the vertices of the distinct primitives so far (see `MAX_PRIMITIVE_VERTICES`).
    primitive_vertices: u64,
    /// Where positions are measured from (`origin_of`).
    origin: DVec3,
}

impl Ctx<'_> {
    fn place<T>(&self, source: T, span: &Range<usize>, field: String) -> AssetRef<T> {
        let (line, column) = self.lines.line_column(span.start);
        AssetRef { source, line, column, field }
    }

    fn resolve(&self, relative: &str) -> PathBuf {
        normalise(&self.base.join(relative))
    }

    fn mesh(&mut self, key: MeshKey, source: MeshSource, span: &Range<usize>, field: String) -> usize {
        match self.mesh_index.entry(key) {
            Entry::Occupied(e) => *e.get(),
            Entry::Vacant(e) => {
                let (line, column) = self.lines.line_column(span.start);
                self.meshes.push(AssetRef { source, line, column, field });
                *e.insert(self.meshes.len() - 1)
            }
        }
    }

    fn texture(&mut self, relative: &str, span: &Range<usize>, field: String) -> usize {
        let path = self.resolve(relative);
        if let Some(&i) = self.texture_index.get(&path) {
            return i;
        }
        let asset = self.place(path.clone(), span, field);
        self.textures.push(asset);
        self.texture_index.insert(path, self.textures.len() - 1);
        self.textures.len() - 1
    }
}

pub(super) fn validate(raw: RawFile, text: &str, source: &Path) -> Result<SceneDescription, Fail> {
    let mut ctx = Ctx {
        lines: LineIndex::new(text),
        base: source.parent().map(Path::to_path_buf).unwrap_or_default(),
        meshes: Vec::new(),
        mesh_index: HashMap::new(),
        textures: Vec::new(),
        texture_index: HashMap::new(),
        primitive_vertices: 0,
        origin: origin_of(raw.camera.as_ref()),
    };

    let mut shading = ShadingModel::default();
    let mut background = Vec3::ZERO;
    let mut markers = true;
    let mut shadows = ShadowSettings::default();
    if let Some(scene) = raw.scene {
        shading = scene.shading.unwrap_or(shading);
        background = scene.background.map_or(background, |c| vec3(c.0));
        markers = scene.markers.unwrap_or(markers);
        if let Some(reduce) = scene.shadows.as_ref().and_then(|s| s.reduce.clone()) {
            let r = reduce.get_ref().0;
            if !(r > 0.0 && r <= 1.0) {
                return fail(
                    reduce.span(),
                    format!("must lie in (0, 1] (the ambient scale inside a shadow), found {r}"),
                );
            }
            shadows.reduce = r;
        }
        if let Some(raw) = scene.shadows {
            if let Some(f) = raw.filter {
                shadows.filter = filter(f);
            }
            if let Some(res) = &raw.resolution {
                let r = *res.get_ref();
                if !(MIN_SHADOW_RESOLUTION..=MAX_SHADOW_RESOLUTION).contains(&r) {
                    return fail(
                        res.span(),
                        format!(
                            "shadow map resolution must be {MIN_SHADOW_RESOLUTION}..={MAX_SHADOW_RESOLUTION} texels, found {r}"
                        ),
                    );
                }
                shadows.resolution = r as u32;
            }
            if let Some(b) = &raw.bias {
                shadows.bias = bias(b, shadows.bias)?;
            }
            let limit = |v: &Option<Spanned<i64>>, max: i64, what: &str| match v {
                Some(v) if !(1..=max).contains(v.get_ref()) => {
                    fail(v.span(), format!("{what} must be 1..={max}, found {}", v.get_ref()))
                }
                Some(v) => Ok(Some(*v.get_ref() as u32)),
                None => Ok(None),
            };
            shadows.max_layers = limit(&raw.max_layers, MAX_SHADOW_BUDGET_LAYERS, "the shadow budget's array layers")?;
            shadows.max_memory_mib =
                limit(&raw.max_memory_mib, MAX_SHADOW_BUDGET_MIB, "the shadow budget's memory in MiB")?;
            shadows.cascades = raw.cascades.as_ref().map(cascades).transpose()?;
            if let Some(l) = &raw.cascade_lambda {
                let v = l.get_ref().0;
                if !(0.0..=1.0).contains(&v) {
                    return fail(
                        l.span(),
                        format!("cascade_lambda must lie in [0, 1] (0 uniform, 1 logarithmic splits), found {v}"),
                    );
                }
                shadows.cascade_lambda = v;
            }
            if let Some(d) = &raw.shadow_distance {
                let v = d.get_ref().0;
                if !(v > 0.0 && v <= MAX_MAGNITUDE) {
                    return fail(
                        d.span(),
                        format!("shadow_distance must be > 0 and at most {MAX_MAGNITUDE}, found {v}"),
                    );
                }
                shadows.shadow_distance = Some(v);
            }
        }
    }

    let camera = camera(raw.camera, ctx.origin)?;

    let lights =
        raw.lights.0.into_iter().enumerate().map(|(i, l)| light(i, l, ctx.origin)).collect::<Result<Vec<_>, _>>()?;

    let mut materials = Vec::with_capacity(raw.materials.0.len());
    let mut by_name: HashMap<String, (usize, Range<usize>)> = HashMap::new();
    for (i, m) in raw.materials.0.into_iter().enumerate() {
        let material = material(i, m.into_inner(), &mut ctx, &mut by_name)?;
        materials.push(material);
    }

    let mut objects = Vec::with_capacity(raw.objects.0.len());
    let mut model_materials = Vec::with_capacity(raw.objects.0.len());
    let mut default_material = by_name.get(DEFAULT_MATERIAL_NAME).map(|&(i, _)| i);
    for (i, o) in raw.objects.0.into_iter().enumerate() {
        let span = o.span();
        let o = o.into_inner();
        model_materials.push(materials_from_model(i, &o, &by_name, &ctx)?);
        let material = match &o.material {
            Some(name) => match by_name.get(name.get_ref()) {
                Some(&(m, _)) => m,
                None => return fail(name.span(), unknown_material(name.get_ref(), &materials)),
            },
            None => *default_material.get_or_insert_with(|| {
                materials.push(builtin_default_material());
                materials.len() - 1
            }),
        };
        objects.push(object(i, o, span, material, &mut ctx)?);
    }

    Ok(SceneDescription {
        source: source.display().to_string(),
        file: source.to_path_buf(),
        camera,
        lights,
        materials,
        objects,
        model_materials,
        origin: ctx.origin,
        meshes: ctx.meshes,
        textures: ctx.textures,
        shading,
        shadows,
        background,
        markers,
    })
}

/// For a model object without `material`: its `materials` table (MTL name → scene material, or
/// a material of the model's own libraries, looked up once they are read). `None` for objects
/// whose `material` sets every part, and for primitives.
fn materials_from_model(
    index: usize,
    o: &RawObject,
    by_name: &HashMap<String, (usize, Range<usize>)>,
    ctx: &Ctx,
) -> Result<Option<ModelMaterials>, Fail> {
    if o.model.is_none() {
        forbid(&o.materials, || {
            "only OBJ models have `materials` (a table from the model's MTL material names to scene materials)".into()
        })?;
        return Ok(None);
    }
    if o.material.is_some() {
        forbid(&o.materials, || {
            "`material` already sets every part of the model, and `materials` maps some of its MTL materials: give one or the other".into()
        })?;
        return Ok(None);
    }
    let mut overrides = Vec::new();
    for (mtl_name, target) in o.materials.as_ref().map(|t| t.get_ref().iter()).into_iter().flatten() {
        let (line, column) = ctx.lines.line_column(target.span().start);
        let name = target.get_ref();
        let resolved = match by_name.get(name) {
            Some(&(m, _)) => OverrideTarget::Scene(m),
            None => OverrideTarget::Model(name.clone()),
        };
        let key = if mtl_name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            mtl_name.clone()
        } else {
            format!("{mtl_name:?}")
        };
        overrides.push(MaterialOverride {
            mtl_name: mtl_name.clone(),
            target: resolved,
            line,
            column,
            field: format!("objects[{index}].materials.{key}"),
        });
    }
    Ok(Some(ModelMaterials { overrides }))
}

fn unknown_material(name: &str, materials: &[Material]) -> String {
    const LISTED: usize = 8;
    let mut known: Vec<String> = materials.iter().take(LISTED).map(|m| format!("`{}`", m.name)).collect();
    if materials.len() > LISTED {
        known.push(format!("and {} more", materials.len() - LISTED));
    }
    if known.is_empty() {
        format!("no material named `{name}`: the scene defines no [[materials]]")
    } else {
        format!("no material named `{name}`; the scene defines {}", known.join(", "))
    }
}

/// The material objects get when they name none and the scene defines no `default`: S4's
/// untextured colour.
fn builtin_default_material() -> Material {
    let c = Vec3::from_array(DEFAULT_SURFACE_COLOUR);
    Material {
        name: DEFAULT_MATERIAL_NAME.to_owned(),
        diffuse: ColourSource::Constant(c),
        specular: ColourSource::Constant(c),
        shininess: DEFAULT_SHININESS,
        alpha: 1.0,
        cutout: None,
        model: None,
    }
}

fn camera(raw: Option<RawCamera>, origin: DVec3) -> Result<Camera, Fail> {
    let d = Camera::default();
    let Some(raw) = raw else {
        return Ok(Camera {
            position: (d.position.as_dvec3() - origin).as_vec3(),
            target: (d.target.as_dvec3() - origin).as_vec3(),
            ..d
        });
    };
    let get = |v: &Option<Spanned<Point>>, default: Vec3| {
        v.as_ref().map_or((default.as_dvec3() - origin).as_vec3(), |v| rebase(v.get_ref(), origin))
    };
    let position = get(&raw.position, d.position);
    let target = get(&raw.target, d.target);
    let mut up = d.up;

    let mut fov_y_deg = d.fov_y_deg;
    if let Some(f) = &raw.fov_y_deg {
        fov_y_deg = f.get_ref().0;
        // A tiny positive angle is not enough: below MIN_FOV_Y_DEG, 1/tan(fov/2) overflows f32
        // (1e-45 degrees is 0 radians in f32) and the projection turns infinite (S20).
        if !(MIN_FOV_Y_DEG..180.0).contains(&fov_y_deg) {
            return fail(
                f.span(),
                format!(
                    "must lie strictly between 0 and 180 degrees (and be at least {MIN_FOV_Y_DEG}), found {fov_y_deg}"
                ),
            );
        }
    }
    let mut near = d.near;
    if let Some(n) = &raw.near {
        near = n.get_ref().0;
        if near <= 0.0 {
            return fail(n.span(), format!("must be > 0, found {near}"));
        }
    }

    // Blame the key the user wrote; the defaults alone never coincide.
    let view_span = raw.target.as_ref().or(raw.position.as_ref()).map(Spanned::span).unwrap_or(0..0);
    let Some(forward) = unit((target - position).to_array()) else {
        return fail(view_span, "camera position and target are the same point, so there is no view direction");
    };
    if let Some(u) = &raw.up {
        up = unit_at(u, "up")?;
    }
    if forward.cross(up).length() < 1.0e-3 {
        let span = raw.up.as_ref().map(Spanned::span).unwrap_or(view_span);
        return fail(
            span,
            "camera up is parallel to the view direction (target - position), so the view has no roll defined; choose another `up`",
        );
    }
    Ok(Camera { position, target, up, fov_y_deg, near })
}

fn non_negative(v: &Option<Spanned<super::raw::Num>>, default: f32) -> Result<f32, Fail> {
    match v {
        None => Ok(default),
        Some(s) if s.get_ref().0 < 0.0 => fail(s.span(), format!("must be >= 0, found {}", s.get_ref().0)),
        Some(s) => Ok(s.get_ref().0),
    }
}

fn light(index: usize, raw: Spanned<RawLight>, origin: DVec3) -> Result<Light, Fail> {
    let span = raw.span();
    let l = raw.into_inner();
    let name = l.name.clone().unwrap_or_else(|| format!("light {index}"));

    let kind = match l.kind {
        LightType::Directional => directional(&l, span)?,
        LightType::Point => point(&l, span, origin)?,
        LightType::Spot => spot(&l, span, origin)?,
    };
    let attenuation = attenuation(&l.attenuation)?;

    let base = l.colour.map_or(DEFAULT_LIGHT_COLOUR, |c| c.0);
    let [ka, kd, ks] = DEFAULT_STRENGTHS;
    Ok(Light {
        name,
        kind,
        ambient: vec3(l.ambient.map_or(base, |c| c.0)),
        diffuse: vec3(l.diffuse.map_or(base, |c| c.0)),
        specular: vec3(l.specular.map_or(base, |c| c.0)),
        k_ambient: non_negative(&l.ambient_strength, ka)?,
        k_diffuse: non_negative(&l.diffuse_strength, kd)?,
        k_specular: non_negative(&l.specular_strength, ks)?,
        attenuation,
        range: range(&l)?,
        cast_shadows: l.cast_shadows.unwrap_or(true),
        marker: l.marker.as_ref().map_or(l.kind != LightType::Directional, |m| *m.get_ref()),
        shadow: light_shadow(&l)?,
    })
}

/// The optional `range` of a point or spot light: where its direct term is windowed to zero.
fn range(l: &RawLight) -> Result<Option<f32>, Fail> {
    let Some(r) = &l.range else { return Ok(None) };
    if l.kind == LightType::Directional {
        return fail(r.span(), "directional lights have no range (they have no distance)");
    }
    let v = r.get_ref().0;
    if v <= 0.0 {
        return fail(
            r.span(),
            format!("range must be > 0 (the distance at which the light's direct term ends), found {v}"),
        );
    }
    Ok(Some(v))
}

/// A directional light's direction; the keys only positioned lights take are refused.
fn directional(l: &RawLight, span: Range<usize>) -> Result<LightKind, Fail> {
    forbid(&l.position, || {
        "directional lights have no position: they shine along `direction` from infinitely far away".into()
    })?;
    forbid(&l.attenuation, || "directional lights are not attenuated (they have no distance)".into())?;
    forbid_cone(l)?;
    if let Some(m) = &l.marker
        && *m.get_ref()
    {
        return fail(m.span(), "directional lights have no marker (markers are drawn at a light's position)");
    }
    let Some(direction) = &l.direction else {
        return fail(span, "a directional light needs `direction = [x, y, z]` (the way its light travels)");
    };
    Ok(LightKind::Directional { direction: unit_at(direction, "direction")? })
}

/// A point light's position; a direction or cone angles are refused.
fn point(l: &RawLight, span: Range<usize>, origin: DVec3) -> Result<LightKind, Fail> {
    forbid(&l.direction, || {
        "point lights shine in every direction and take no `direction` (use type = \"spot\")".into()
    })?;
    forbid_cone(l)?;
    let Some(position) = &l.position else {
        return fail(span, "a point light needs `position = [x, y, z]`");
    };
    Ok(LightKind::Point { position: rebase(position.get_ref(), origin) })
}

/// Cone angles belong to spot lights alone; other kinds refuse them rather than ignore them.
fn forbid_cone(l: &RawLight) -> Result<(), Fail> {
    forbid(&l.inner_deg, || "only spot lights have `inner_deg`".into())?;
    forbid(&l.outer_deg, || "only spot lights have `outer_deg`".into())
}

/// A spot light's position, axis and cone: 0 <= inner < outer < `MAX_SPOT_OUTER_DEG`.
fn spot(l: &RawLight, span: Range<usize>, origin: DVec3) -> Result<LightKind, Fail> {
    let Some(position) = &l.position else {
        return fail(span, "a spot light needs `position = [x, y, z]`");
    };
    let Some(direction) = &l.direction else {
        return fail(span, "a spot light needs `direction = [x, y, z]` (its cone's axis)");
    };
    let direction = unit_at(direction, "direction")?;
    let outer_deg = l.outer_deg.as_ref().map_or(DEFAULT_SPOT_OUTER_DEG, |o| o.get_ref().0);
    if let Some(o) = &l.outer_deg
        && !(outer_deg > 0.0 && outer_deg < MAX_SPOT_OUTER_DEG)
    {
        return fail(
            o.span(),
            format!(
                "must lie strictly between 0 and {MAX_SPOT_OUTER_DEG} degrees (the cone's half-angle), found {outer_deg}"
            ),
        );
    }
    let inner_deg = l.inner_deg.as_ref().map_or(outer_deg * SPOT_INNER_FRACTION, |i| i.get_ref().0);
    if inner_deg < 0.0 || inner_deg >= outer_deg {
        let span = l.inner_deg.as_ref().or(l.outer_deg.as_ref()).map(Spanned::span).unwrap_or(span);
        return fail(
            span,
            format!(
                "spot angles need 0 <= inner_deg < outer_deg (a soft edge between them), found inner_deg = {inner_deg}, outer_deg = {outer_deg}"
            ),
        );
    }
    Ok(LightKind::Spot { position: rebase(position.get_ref(), origin), direction, inner_deg, outer_deg })
}

/// Attenuation coefficients [a, b, c]: none negative and not all zero, so 1/(a + b·d + c·d²)
/// stays finite.
fn attenuation(raw: &Option<Spanned<Vector>>) -> Result<[f32; 3], Fail> {
    let Some(a) = raw else {
        return Ok(DEFAULT_ATTENUATION);
    };
    let v = a.get_ref().0;
    if v.iter().any(|&c| c < 0.0) {
        return fail(a.span(), format!("attenuation coefficients [a, b, c] must be >= 0, found {v:?}"));
    }
    if v.iter().all(|&c| c == 0.0) {
        return fail(a.span(), "attenuation [a, b, c] must not be all zero: 1/(a + b·d + c·d²) would be infinite");
    }
    Ok(v)
}

/// A light's own shadow settings: filter and bias (`None` where the scene's apply), the
/// emitter's radius and the shadow map's resolution class.
fn light_shadow(l: &RawLight) -> Result<LightShadow, Fail> {
    Ok(LightShadow {
        filter: l.shadow_filter.map(filter),
        bias: match &l.shadow_bias {
            Some(b) => Some(bias(b, DEFAULT_SHADOW_BIAS)?),
            None => None,
        },
        radius: match &l.radius {
            Some(r) => {
                let v = r.get_ref().0;
                let limit = if l.kind == LightType::Directional { 45.0 } else { MAX_MAGNITUDE };
                if !(0.0..=limit).contains(&v) {
                    return fail(
                        r.span(),
                        format!(
                            "radius must be >= 0 (world units; for a directional light, its angular radius in degrees, at most 45), found {v}"
                        ),
                    );
                }
                v
            }
            None => 0.0,
        },
        resolution_scale: match l.shadow_resolution {
            Some(RawResolutionClass::Full) | None => 1.0,
            Some(RawResolutionClass::Half) => 0.5,
            Some(RawResolutionClass::Quarter) => 0.25,
        },
        cascades: match &l.cascades {
            Some(c) if l.kind != LightType::Directional => {
                return fail(c.span(), "cascades are for directional lights only");
            }
            Some(c) => Some(cascades(c)?),
            None => None,
        },
    })
}

/// A cascade count: 1 (one box fitted to the view) to `MAX_CASCADES`.
fn cascades(v: &Spanned<i64>) -> Result<u32, Fail> {
    count(v, 1, MAX_CASCADES, "cascades")
}

/// Shadow map resolution limits: below 16 texels nothing is recognisable; 8192² × 4 bytes per
/// layer is the most any device here should be asked for.
pub const MIN_SHADOW_RESOLUTION: i64 = 16;
/// The largest shadow budget a scene may set: more layers than any device has, and 1 TiB.
pub const MAX_SHADOW_BUDGET_LAYERS: i64 = 65_536;
pub const MAX_SHADOW_BUDGET_MIB: i64 = 1 << 20;
pub const MAX_SHADOW_RESOLUTION: i64 = 8192;

fn filter(f: RawFilter) -> ShadowFilter {
    match f {
        RawFilter::Hard => ShadowFilter::Hard,
        RawFilter::Pcf3 => ShadowFilter::Pcf { size: 3 },
        RawFilter::Pcf5 => ShadowFilter::Pcf { size: 5 },
        RawFilter::Pcf7 => ShadowFilter::Pcf { size: 7 },
        RawFilter::Poisson => ShadowFilter::Poisson,
        RawFilter::Pcss => ShadowFilter::Pcss,
    }
}

/// A bias table over `base`: each factor must lie in [0, 64] texels.
fn bias(raw: &RawBias, base: ShadowBias) -> Result<ShadowBias, Fail> {
    let get = |v: &Option<Spanned<Num>>, default: f32| -> Result<f32, Fail> {
        match v {
            Some(n) => {
                let x = n.get_ref().0;
                if !(0.0..=64.0).contains(&x) {
                    return fail(
                        n.span(),
                        format!("bias factors are in shadow texels and must lie in [0, 64], found {x}"),
                    );
                }
                Ok(x)
            }
            None => Ok(default),
        }
    };
    Ok(ShadowBias {
        slope: get(&raw.slope, base.slope)?,
        constant: get(&raw.constant, base.constant)?,
        normal_offset: get(&raw.normal_offset, base.normal_offset)?,
    })
}

fn material(
    index: usize,
    m: RawMaterial,
    ctx: &mut Ctx,
    by_name: &mut HashMap<String, (usize, Range<usize>)>,
) -> Result<Material, Fail> {
    let name_span = m.name.span();
    let name = m.name.into_inner();
    if name.trim().is_empty() {
        return fail(name_span, "a material name must not be empty");
    }
    if let Some((_, first)) = by_name.get(&name) {
        let (line, _) = ctx.lines.line_column(first.start);
        return fail(name_span, format!("material `{name}` is already defined (line {line}); names must be unique"));
    }
    by_name.insert(name.clone(), (index, name_span));

    let mut surface = |s: &Spanned<Surface>, key: &str| match s.get_ref() {
        Surface::Colour(c) => ColourSource::Constant(vec3(*c)),
        Surface::Texture(path) => {
            ColourSource::Texture(ctx.texture(path, &s.span(), format!("materials[{index}].{key}")))
        }
    };
    let diffuse = m
        .diffuse
        .as_ref()
        .map_or(ColourSource::Constant(Vec3::from_array(DEFAULT_SURFACE_COLOUR)), |s| surface(s, "diffuse"));
    let specular = m.specular.as_ref().map_or_else(|| diffuse.clone(), |s| surface(s, "specular"));

    let shininess = non_negative(&m.shininess, DEFAULT_SHININESS)?;
    let mut alpha = 1.0;
    if let Some(a) = &m.alpha {
        alpha = a.get_ref().0;
        if !(0.0..=1.0).contains(&alpha) {
            return fail(a.span(), format!("must lie in [0, 1] (0 = fully transparent, 1 = opaque), found {alpha}"));
        }
    }
    let cutout = m.cutout.as_ref().map(|c| ctx.texture(c.get_ref(), &c.span(), format!("materials[{index}].cutout")));
    Ok(Material { name, diffuse, specular, shininess, alpha, cutout, model: m.model })
}

fn count(v: &Spanned<i64>, min: u32, max: u32, what: &str) -> Result<u32, Fail> {
    let n = *v.get_ref();
    match u32::try_from(n) {
        Ok(n) if (min..=max).contains(&n) => Ok(n),
        _ => fail(v.span(), format!("{what} must be an integer in [{min}, {max}], found {n}")),
    }
}

/// At least as many vertices as `primitives::build(p)` makes (tests/fuzz_inputs.rs checks it).
pub fn primitive_vertex_bound(p: Primitive) -> u64 {
    match p {
        Primitive::Sphere { segments, rings } => (u64::from(segments) + 1) * (u64::from(rings) + 1),
        Primitive::Cone { segments } | Primitive::Cylinder { segments } => 6 * (u64::from(segments) + 1) + 2,
        Primitive::Plane => (u64::from(crate::scene::primitives::PLANE_CELLS) + 1).pow(2),
        Primitive::Cube | Primitive::Tetrahedron => 64,
    }
}

fn object(index: usize, o: RawObject, span: Range<usize>, material: usize, ctx: &mut Ctx) -> Result<Object, Fail> {
    let mesh = match (&o.model, &o.primitive) {
        (Some(_), Some(p)) => {
            return fail(p.span(), "an object takes either `model` or `primitive`, not both");
        }
        (None, None) => {
            return fail(
                span,
                "an object needs `model = \"file.obj\"` or `primitive = \"cube\"` (or plane, tetrahedron, sphere, cone, cylinder)",
            );
        }
        (Some(model), None) => model_mesh(index, &o, model, ctx)?,
        (None, Some(p)) => primitive_mesh(index, &o, p, ctx)?,
    };

    let position = rebase(&o.position.unwrap_or(Point([0.0; 3])), ctx.origin);
    let [rx, ry, rz] = o.rotation_deg.map_or([0.0; 3], |v| v.0).map(f32::to_radians);
    let scale = vec3(o.scale.map_or([1.0; 3], |s| s.0));
    let transform = Mat4::from_translation(position)
        * Mat4::from_rotation_z(rz)
        * Mat4::from_rotation_y(ry)
        * Mat4::from_rotation_x(rx)
        * Mat4::from_scale(scale);

    Ok(Object {
        name: o.name.unwrap_or_else(|| format!("object {index}")),
        mesh,
        transform,
        material,
        casts_shadows: o.cast_shadows.unwrap_or(true),
    })
}

/// The mesh index of an OBJ model object: its path resolved and listed once per crease angle.
fn model_mesh(index: usize, o: &RawObject, model: &Spanned<String>, ctx: &mut Ctx) -> Result<usize, Fail> {
    forbid(&o.segments, || "only primitives have `segments`".into())?;
    forbid(&o.rings, || "only primitives have `rings`".into())?;
    let mut crease = DEFAULT_CREASE_ANGLE_DEG;
    if let Some(c) = &o.crease_angle_deg {
        crease = c.get_ref().0;
        if !(0.0..=180.0).contains(&crease) {
            return fail(c.span(), format!("must lie in [0, 180] degrees, found {crease}"));
        }
    }
    if model.get_ref().trim().is_empty() {
        return fail(model.span(), "a model path must not be empty");
    }
    let path = ctx.resolve(model.get_ref());
    // `+ 0.0` folds -0 into 0 so the two share one mesh.
    let key = MeshKey::Obj(path.clone(), (crease + 0.0).to_bits());
    Ok(ctx.mesh(
        key,
        MeshSource::Obj { path, crease_angle_deg: crease },
        &model.span(),
        format!("objects[{index}].model"),
    ))
}

/// The mesh index of a primitive object, with its `segments`/`rings` checked against the kind
/// and the scene's budget of distinct primitive vertices.
fn primitive_mesh(index: usize, o: &RawObject, p: &Spanned<PrimitiveKind>, ctx: &mut Ctx) -> Result<usize, Fail> {
    forbid(&o.crease_angle_deg, || {
        "only OBJ models have `crease_angle_deg` (primitives have their own normals)".into()
    })?;
    let kind = *p.get_ref();
    let round = matches!(kind, PrimitiveKind::Sphere | PrimitiveKind::Cone | PrimitiveKind::Cylinder);
    if !round {
        forbid(&o.segments, || "only sphere, cone and cylinder primitives have `segments`".into())?;
    }
    if kind != PrimitiveKind::Sphere {
        forbid(&o.rings, || "only sphere primitives have `rings`".into())?;
    }
    let segments = match &o.segments {
        Some(s) => count(s, MIN_PRIMITIVE_SEGMENTS, MAX_PRIMITIVE_SEGMENTS, "segments")?,
        None => DEFAULT_SEGMENTS,
    };
    let rings = match &o.rings {
        Some(r) => count(r, MIN_PRIMITIVE_RINGS, MAX_PRIMITIVE_SEGMENTS, "rings")?,
        None => DEFAULT_RINGS,
    };
    let primitive = match kind {
        PrimitiveKind::Plane => Primitive::Plane,
        PrimitiveKind::Cube => Primitive::Cube,
        PrimitiveKind::Tetrahedron => Primitive::Tetrahedron,
        PrimitiveKind::Sphere => Primitive::Sphere { segments, rings },
        PrimitiveKind::Cone => Primitive::Cone { segments },
        PrimitiveKind::Cylinder => Primitive::Cylinder { segments },
    };
    // Parameters a primitive does not use are fixed so equal shapes share a key.
    let key = match primitive {
        Primitive::Sphere { .. } => MeshKey::Primitive(kind, segments, rings),
        Primitive::Cone { .. } | Primitive::Cylinder { .. } => MeshKey::Primitive(kind, segments, 0),
        _ => MeshKey::Primitive(kind, 0, 0),
    };
    let distinct = ctx.meshes.len();
    let mesh = ctx.mesh(key, MeshSource::Primitive(primitive), &p.span(), format!("objects[{index}].primitive"));
    // Each distinct segments/rings pair is its own mesh: without a budget, a few kilobytes
    // of spheres with different `rings` would ask for gigabytes.
    if ctx.meshes.len() > distinct {
        ctx.primitive_vertices += primitive_vertex_bound(primitive);
        if ctx.primitive_vertices > MAX_PRIMITIVE_VERTICES {
            return fail(
                p.span(),
                format!(
                    "the scene's distinct primitives would have over {MAX_PRIMITIVE_VERTICES} vertices together; \
                     use fewer different `segments`/`rings` values (objects with equal values share one mesh)"
                ),
            );
        }
    }
    Ok(mesh)
}
