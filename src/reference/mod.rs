//! The CPU ground truth (S18): the scene ray-cast in f64 with exact visibility and exact S9
//! transmittance, with the GPU's conventions (camera, sample positions, two-sided shading,
//! normal transform, blending order), so GPU images can be compared with it pixel by pixel.
//!
//! Rooms: `camera_rays` (primary rays, sample patterns), `tracer` (world-space triangles, BVH,
//! surface attributes), `shading` (S1–S3, S9 and the shadow mix), `visibility` (shadow rays,
//! area lights). This file ties them into `render`.
//!
//! Per sample: the nearest opaque hit is shaded (or the background taken); every transparent
//! crossing in front of it is then composited far to near, c = α·shade + (1 − α)·c, which is
//! what the GPU's back-faces-then-front-faces blending gives for convex transparent objects.
//! A pixel is the box-filtered mean of its samples, and each sample's texture colours are
//! averaged over its share of the pixel (`Footprint`, ray differentials), as a camera's pixel
//! integrates them; cut-out masks, being geometry, are read at level 0.

pub mod camera_rays;
pub mod shading;
pub mod tracer;
pub mod visibility;

use glam::{DVec3, Vec3};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

pub use camera_rays::{primary_ray, sample_offsets};
pub use shading::{
    LightColours, SurfacePoint, Visibility, light_terms, shade_light, surface_colour, surface_colour_over, transmit,
};
pub use tracer::{Hit, Ray, SurfaceGeom, Tracer};
pub use visibility::{ObjectFlags, Occluders, Receiver};

use crate::scene::{ColourSource, Material, Scene};
use shading::Rng;

/// What to render and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel: 1 = pixel centre, 4 = Vulkan MSAA positions, else multi-jittered.
    pub spp: u32,
    /// Cast shadow rays at all (lights with `cast_shadows` false never do).
    pub shadows: bool,
    /// Per light (by index into `Scene::lights`): `Some(r)` makes it a sphere of radius r for
    /// shadows (soft-shadow ground truth); missing entries and `None` are point-like.
    pub light_radius: Vec<Option<f64>>,
    /// Shadow rays per area light per shading point.
    pub light_samples: u32,
    /// Start shadow rays from smooth-shaded triangles at the smooth surface their vertex
    /// normals describe (`SurfaceGeom::shadow_origin`), so tessellated curved objects do not
    /// self-shadow facet by facet at their terminators. Flat geometry is unaffected.
    pub smooth_terminator: bool,
    /// Average each camera sample's texture colours over its share of the pixel (a square of
    /// 1/√spp pixel around it, by ray differentials: `Footprint`), as a camera's pixel
    /// integrates them; off, textures are read at level 0 at the sample, which aliases where
    /// they are minified (the GPU's mipmaps do not). Where a differential ray misses the
    /// surface's plane (a grazing hit near the horizon), that sample reads level 0.
    pub filter_textures: bool,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Seed of the area-light sampling (the pixel sample pattern has its own fixed seed).
    pub seed: u64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            width: 256,
            height: 256,
            spp: 4,
            shadows: true,
            light_radius: Vec::new(),
            light_samples: 64,
            smooth_terminator: true,
            filter_textures: true,
            progress: false,
            seed: 0,
        }
    }
}

/// A camera sample's footprint, by ray differentials: the rays from `origin` through the middles
/// of the left and right (`x`) and top and bottom (`y`) edges of the sample's share of its pixel.
/// Each surface a ray meets maps them onto its triangle's plane for the uv parallelogram its
/// textures are averaged over (`Tracer::uv_on_plane`, `TextureImage::sample_footprint`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub origin: DVec3,
    pub x: [DVec3; 2],
    pub y: [DVec3; 2],
}

/// A reference image: linear RGB per pixel, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct RefImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<DVec3>,
    /// True where every sample of the pixel saw the same surfaces (the same transparent objects
    /// in the same order, then the same opaque object or background): pixels away from
    /// geometric edges, where GPU and reference should agree without edge-coverage error.
    pub pure: Vec<bool>,
    /// The nearest object seen by the pixel's first sample (transparent or opaque).
    pub hit_object: Vec<Option<u32>>,
}

impl RefImage {
    /// RGBA f32, alpha 1, channels clamped to the f32 range (an f64 above f32::MAX would be ∞).
    pub fn to_rgba_f32(&self) -> Vec<f32> {
        let c = |x: f64| x.clamp(-(f32::MAX as f64), f32::MAX as f64) as f32;
        self.pixels.iter().flat_map(|p| [c(p.x), c(p.y), c(p.z), 1.0]).collect()
    }

    pub fn pixel(&self, x: u32, y: u32) -> Option<DVec3> {
        self.pixels.get(y as usize * self.width as usize + x as usize).copied()
    }
}

/// What one camera sample saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleResult {
    pub colour: DVec3,
    /// Nearest object (transparent or opaque), `None` for background.
    pub nearest: Option<u32>,
    /// A hash of the ordered list of objects the ray crossed, for coverage purity.
    pub coverage_key: u64,
}

/// The renderer: a scene, its tracer and the options, built once and shared by all threads.
pub struct Reference<'a> {
    pub scene: &'a Scene,
    pub tracer: Tracer,
    pub options: Options,
    flags: Vec<ObjectFlags>,
}

/// Stand-in for a material index past the end (a validated scene has none): mid grey, opaque.
static FALLBACK_MATERIAL: Material = Material {
    name: String::new(),
    diffuse: ColourSource::Constant(Vec3::splat(0.5)),
    specular: ColourSource::Constant(Vec3::ZERO),
    shininess: 1.0,
    alpha: 1.0,
    cutout: None,
    model: None,
};

impl<'a> Reference<'a> {
    pub fn new(scene: &'a Scene, options: Options) -> Self {
        let tracer = Tracer::new(scene);
        let flags = ObjectFlags::of_scene(scene);
        Self { scene, tracer, options, flags }
    }

    /// The shadow-ray queries over this renderer's scene.
    pub fn occluders(&self) -> Occluders<'_> {
        Occluders { scene: self.scene, tracer: &self.tracer, flags: &self.flags }
    }

    fn flag(&self, object: u32) -> ObjectFlags {
        self.flags.get(object as usize).copied().unwrap_or(ObjectFlags::FALLBACK)
    }

    /// Whether `hit` is on an opaque surface that its cut-out mask (if any) keeps.
    pub fn is_opaque_surface(&self, hit: &Hit) -> bool {
        let f = self.flag(hit.object);
        f.opaque && f.solid(self.scene, &self.tracer, hit)
    }

    /// Whether `hit` is on a surface at all: false where a cut-out mask removes it.
    pub fn is_solid(&self, hit: &Hit) -> bool {
        self.flag(hit.object).solid(self.scene, &self.tracer, hit)
    }

    fn material(&self, object: u32) -> &Material {
        self.scene
            .objects
            .get(object as usize)
            .and_then(|o| self.scene.materials.get(o.material))
            .unwrap_or(&FALLBACK_MATERIAL)
    }

    /// The S1 surface description at a hit seen along `ray_dir`.
    pub fn surface_point(&self, hit: &Hit, ray_dir: DVec3) -> (SurfacePoint, SurfaceGeom) {
        self.surface_point_over(hit, ray_dir, None)
    }

    /// `surface_point`, its textures averaged over `footprint` where one is given.
    pub fn surface_point_over(
        &self,
        hit: &Hit,
        ray_dir: DVec3,
        footprint: Option<&Footprint>,
    ) -> (SurfacePoint, SurfaceGeom) {
        let geom = self.tracer.surface(self.scene, hit, ray_dir);
        let m = self.material(hit.object);
        let textured = |c: &ColourSource| matches!(c, ColourSource::Texture(_));
        let uv_box = footprint.filter(|_| textured(&m.diffuse) || textured(&m.specular)).and_then(|f| {
            let uv = |dir: DVec3| self.tracer.uv_on_plane(self.scene, hit, f.origin, dir);
            Some((uv(f.x[1])? - uv(f.x[0])?, uv(f.y[1])? - uv(f.y[0])?))
        });
        let sp = SurfacePoint {
            position: geom.position,
            normal: geom.shading_normal,
            view: (-ray_dir).normalize_or(geom.shading_normal),
            diffuse: surface_colour_over(self.scene, &m.diffuse, geom.uv, uv_box),
            specular: surface_colour_over(self.scene, &m.specular, geom.uv, uv_box),
            shininess: f64::from(m.shininess),
            model: self.scene.model_of(m),
        };
        (sp, geom)
    }

    /// The receiver description of a hit, for `Occluders` queries.
    pub fn receiver(&self, hit: &Hit, ray_dir: DVec3) -> Receiver {
        let geom = self.tracer.surface(self.scene, hit, ray_dir);
        self.receiver_of(hit, &geom)
    }

    fn receiver_of(&self, hit: &Hit, geom: &SurfaceGeom) -> Receiver {
        Receiver {
            position: if self.options.smooth_terminator { geom.shadow_origin } else { geom.position },
            object: hit.object,
            triangle: hit.triangle,
            transparent: !self.flag(hit.object).opaque,
        }
    }

    /// Sum over lights of S1 with shadows at `hit`. `rng_key` decorrelates area-light samples
    /// between pixels, samples and layers.
    pub fn shade(&self, hit: &Hit, ray_dir: DVec3, rng_key: (u64, u64, u64)) -> DVec3 {
        self.shade_over(hit, ray_dir, None, rng_key)
    }

    /// `shade`, textures averaged over `footprint` where one is given.
    pub fn shade_over(
        &self,
        hit: &Hit,
        ray_dir: DVec3,
        footprint: Option<&Footprint>,
        rng_key: (u64, u64, u64),
    ) -> DVec3 {
        let (sp, geom) = self.surface_point_over(hit, ray_dir, footprint);
        let receiver = self.receiver_of(hit, &geom);
        let occ = self.occluders();
        let reduce = f64::from(self.scene.shadows.reduce);
        let mut sum = DVec3::ZERO;
        for (i, light) in self.scene.lights.iter().enumerate() {
            let vis = if self.options.shadows {
                // An explicit option wins; otherwise the scene's light radius (positional lights:
                // a sphere of that radius; directional lights: a disc of that angular radius).
                let radius = self
                    .options
                    .light_radius
                    .get(i)
                    .copied()
                    .flatten()
                    .or_else(|| (light.shadow.radius > 0.0).then_some(f64::from(light.shadow.radius)));
                let mut rng = Rng::for_key(
                    self.options.seed,
                    rng_key.0,
                    rng_key.1,
                    rng_key.2.wrapping_mul(65_537).wrapping_add(i as u64),
                );
                occ.visibility(light, &receiver, radius, self.options.light_samples, &mut rng)
            } else {
                Visibility::lit(light)
            };
            sum += shade_light(light, &sp, &vis, reduce);
        }
        sum
    }

    /// Trace one camera ray: opaque base, then transparent layers composited far to near.
    /// `key` = (pixel index, sample index) seeds area-light sampling.
    pub fn trace(&self, ray: &Ray, key: (u64, u64)) -> SampleResult {
        self.trace_over(ray, None, key)
    }

    /// `trace`, every surface's textures averaged over `footprint` where one is given.
    pub fn trace_over(&self, ray: &Ray, footprint: Option<&Footprint>, key: (u64, u64)) -> SampleResult {
        let opaque = self.tracer.intersect_filtered(ray, f64::INFINITY, |h| self.is_opaque_surface(h));
        let t_opaque = opaque.map_or(f64::INFINITY, |h| h.t);
        let mut colour = match &opaque {
            Some(h) => self.shade_over(h, ray.dir, footprint, (key.0, key.1, 0)),
            None => self.scene.background.as_dvec3(),
        };
        let layers = self.tracer.all_hits_filtered(ray, t_opaque, |h| {
            let f = self.flag(h.object);
            !f.opaque && f.solid(self.scene, &self.tracer, h)
        });
        for (i, h) in layers.iter().enumerate().rev() {
            let a = self.flag(h.object).alpha;
            let c = self.shade_over(h, ray.dir, footprint, (key.0, key.1, i as u64 + 1));
            colour = a * c + (1.0 - a) * colour;
        }
        // FNV-1a over the objects crossed, in order.
        let mut hash = 0xcbf2_9ce4_8422_2325u64;
        let ids = layers
            .iter()
            .map(|h| u64::from(h.object))
            .chain(std::iter::once(opaque.map_or(u64::MAX, |h| u64::from(h.object))));
        for id in ids {
            hash = (hash ^ id).wrapping_mul(0x0000_0100_0000_01b3);
        }
        SampleResult { colour, nearest: layers.first().or(opaque.as_ref()).map(|h| h.object), coverage_key: hash }
    }

    /// Per pixel centre: the visibility of light `light` at the nearest opaque surface, as
    /// (s̃ blocked by opaque casters, share of the unblocked light that crossed a transparent
    /// caster); `None` where the pixel sees no opaque surface. For shadow tests and metrics.
    pub fn shadow_image(&self, light: usize) -> Vec<Option<(f64, bool)>> {
        let (w, h) = (self.options.width, self.options.height);
        let Some(l) = self.scene.lights.get(light) else { return vec![None; (w * h) as usize] };
        let occ = self.occluders();
        (0..h)
            .into_par_iter()
            .flat_map_iter(|py| {
                let occ = &occ;
                (0..w).map(move |px| {
                    let ray = primary_ray(&self.scene.camera, w, h, px, py, 0.5, 0.5);
                    let hit = self.tracer.intersect_filtered(&ray, f64::INFINITY, |h| self.is_opaque_surface(h))?;
                    let receiver = self.receiver(&hit, ray.dir);
                    let radius = self.options.light_radius.get(light).copied().flatten();
                    let mut rng = Rng::for_key(self.options.seed, u64::from(py * w + px), 0, light as u64);
                    let vis = occ.visibility(l, &receiver, radius, self.options.light_samples, &mut rng);
                    let lit = LightColours::of(l);
                    let tinted = vis.through.diffuse.distance(lit.diffuse) > 1e-9;
                    Some((vis.blocked, tinted))
                })
            })
            .collect()
    }

    /// Render the whole image (rows in parallel). A zero width or height gives an empty image.
    pub fn render(&self) -> RefImage {
        let (w, h) = (self.options.width, self.options.height);
        if w == 0 || h == 0 {
            return RefImage { width: w, height: h, pixels: Vec::new(), pure: Vec::new(), hit_object: Vec::new() };
        }
        let offsets = sample_offsets(self.options.spp);
        // A sample's share of its pixel: a square of 1/√n pixel around it (n such squares have the
        // pixel's area; around the rotated MSAA positions they overlap a little and reach past
        // its edges, which blurs by a fraction of a pixel).
        let share = 1.0 / (offsets.len().max(1) as f64).sqrt();
        let inv = camera_rays::inverse_view_projection(&self.scene.camera, w, h);
        let eye = self.scene.camera.position.as_dvec3();
        let bar = if self.options.progress {
            let b = ProgressBar::new(u64::from(h));
            if let Ok(style) = ProgressStyle::with_template("reference {bar:40} {pos}/{len} rows, eta {eta}") {
                b.set_style(style);
            }
            Some(b)
        } else {
            None
        };
        let rows: Vec<Vec<(DVec3, bool, Option<u32>)>> = (0..h)
            .into_par_iter()
            .map(|j| {
                let row = (0..w)
                    .map(|i| {
                        let pixel_index = u64::from(j) * u64::from(w) + u64::from(i);
                        let mut sum = DVec3::ZERO;
                        let mut first: Option<SampleResult> = None;
                        let mut pure = true;
                        for (s, o) in offsets.iter().enumerate() {
                            let pos = glam::DVec2::new(f64::from(i) + o.x, f64::from(j) + o.y);
                            let ray = camera_rays::primary_ray_with(&inv, eye, w, h, pos);
                            let footprint = self.options.filter_textures.then(|| {
                                let dir = |dx: f64, dy: f64| {
                                    camera_rays::primary_ray_with(&inv, eye, w, h, pos + glam::DVec2::new(dx, dy)).dir
                                };
                                let half = 0.5 * share;
                                Footprint {
                                    origin: eye,
                                    x: [dir(-half, 0.0), dir(half, 0.0)],
                                    y: [dir(0.0, -half), dir(0.0, half)],
                                }
                            });
                            let r = self.trace_over(&ray, footprint.as_ref(), (pixel_index, s as u64));
                            sum += r.colour;
                            match &first {
                                None => first = Some(r),
                                Some(f) => pure &= f.coverage_key == r.coverage_key,
                            }
                        }
                        let n = offsets.len().max(1) as f64;
                        (sum / n, pure, first.and_then(|f| f.nearest))
                    })
                    .collect();
                if let Some(b) = &bar {
                    b.inc(1);
                }
                row
            })
            .collect();
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        let n = w as usize * h as usize;
        let mut img = RefImage {
            width: w,
            height: h,
            pixels: Vec::with_capacity(n),
            pure: Vec::with_capacity(n),
            hit_object: Vec::with_capacity(n),
        };
        for (c, p, o) in rows.into_iter().flatten() {
            img.pixels.push(c);
            img.pure.push(p);
            img.hit_object.push(o);
        }
        img
    }
}

/// Render `scene` with `opts`: the one-call entry point.
pub fn render(scene: &Scene, opts: &Options) -> RefImage {
    Reference::new(scene, opts.clone()).render()
}

#[cfg(test)]
mod tests;
