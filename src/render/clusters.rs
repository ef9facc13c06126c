//! Clustered light lists: the view split into screen tiles × exponential depth slices and, for
//! each cluster, the lights whose range can reach a point in it. The lit shader finds its
//! fragment's cluster (`shaders/include/clusters.glsl`) and shades that list only, instead of
//! every light in view. Built on the CPU every frame from the frame plan's lights (a plain value:
//! `ashlight plan` prints it and the tests below check it without a GPU); `ClusterBuffers` owns
//! its GPU copy, one per frame in flight.
//!
//! A light missing from a cluster's list is farther than its range from every point of the
//! cluster, which is exactly where the per-fragment range skip already reduces it to its ambient
//! term: so each cluster carries the ambient of the lights it does not list (and of the lights
//! the plan culled), and the image is the one the per-fragment loop over every light gives, up to
//! the order of the sums. With the `clusters` skip off, one cluster lists every light the plan
//! shades, in its order, which is the loop before clusters existed, bit for bit.

use std::fmt;

use glam::{DVec3, Vec3};

mod buffers;
pub use buffers::ClusterBuffers;

use super::bounds::Aabb;
use super::gpu_types::GpuCluster;
use super::light_views::light_range;
use super::plan::{FramePlan, SceneBounds, Skips};
use crate::scene::{Camera, LightKind, Scene};

/// Side of a screen tile in pixels (at most `MAX_TILES` tiles per axis: wider views get wider
/// tiles). Measured on the lights-N bench scenes (docs/PERF.md "Clustered light lists").
pub const TILE_PIXELS: u32 = 16;
/// Most tiles along either axis, so an 8192-wide view costs no more to build and upload than a
/// 2048-wide one.
pub const MAX_TILES: u32 = 64;
/// Exponential depth slices between the nearest and farthest drawn geometry.
pub const DEPTH_SLICES: u32 = 32;
/// Most lights one cluster lists. Beyond it the lights farthest from the cluster's centre are
/// dropped to their ambient term (a warning says how many), never read past the list.
pub const MAX_LIGHTS_PER_CLUSTER: usize = 256;

/// The clusters' layout for one frame: tiles of the view's pixels and depth slices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClusterGrid {
    /// Tiles along x and y, and depth slices.
    pub tiles: [u32; 2],
    pub slices: u32,
    /// Side of a tile in pixels.
    pub tile_pixels: u32,
    /// View depths (distance along the camera's forward axis) of the first slice's near side and
    /// the last slice's far side: the nearest and farthest drawn geometry.
    pub depth: [f64; 2],
    /// The view's size in pixels.
    extent: [u32; 2],
    /// tan of half the field of view along x and y (view x / depth at the view's edge).
    tan_half: [f64; 2],
}

impl ClusterGrid {
    /// One cluster covering the whole view: the clusters switched off.
    pub fn single(extent: [u32; 2]) -> Self {
        Self {
            tiles: [1, 1],
            slices: 1,
            tile_pixels: extent[0].max(extent[1]).max(1),
            depth: [0.0, f64::INFINITY],
            extent,
            tan_half: [f64::INFINITY; 2],
        }
    }

    /// The grid for `camera` over a `width`×`height` view whose drawn geometry lies in `drawn`.
    pub fn new(camera: &Camera, extent: [u32; 2], drawn: Aabb) -> Self {
        let [w, h] = [extent[0].max(1), extent[1].max(1)];
        let tile_pixels = TILE_PIXELS.max(w.div_ceil(MAX_TILES)).max(h.div_ceil(MAX_TILES));
        let tan_y = (f64::from(camera.fov_y_deg).to_radians() * 0.5).tan();
        let tan_half = [tan_y * f64::from(w) / f64::from(h), tan_y];
        let near = f64::from(camera.near);
        let frame = CameraFrame::of(camera);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        if !drawn.is_empty() {
            for c in drawn.corners() {
                let d = frame.to_view(c.as_dvec3()).z;
                lo = lo.min(d);
                hi = hi.max(d);
            }
        }
        // Fragments lie between the near plane and the farthest drawn point; where nothing is
        // drawn in front of the camera any range will do.
        let first = if lo.is_finite() { lo.max(near) } else { near };
        let last = if hi.is_finite() && hi > first * 1.001 { hi } else { first * 2.0 };
        Self {
            tiles: [w.div_ceil(tile_pixels), h.div_ceil(tile_pixels)],
            slices: DEPTH_SLICES,
            tile_pixels,
            depth: [first, last],
            extent: [w, h],
            tan_half,
        }
    }

    pub fn count(&self) -> usize {
        (self.tiles[0] * self.tiles[1] * self.slices) as usize
    }

    /// The index of cluster (x, y, slice), as the shader computes it.
    pub fn index(&self, x: u32, y: u32, slice: u32) -> usize {
        ((slice * self.tiles[1] + y) * self.tiles[0] + x) as usize
    }

    /// (scale, bias) of the shader's slice = floor(log2(depth)·scale + bias).
    pub fn slice_scale_bias(&self) -> [f32; 2] {
        if self.slices == 1 {
            return [0.0, 0.0];
        }
        let scale = f64::from(self.slices) / (self.depth[1] / self.depth[0]).log2();
        [scale as f32, (-self.depth[0].log2() * scale) as f32]
    }

    /// View depths a fragment assigned to `slice` can have, widened for the shader's f32
    /// logarithm; the first slice starts at the camera and the last goes on forever, since the
    /// shader clamps every depth into the grid.
    fn slice_depths(&self, slice: u32) -> [f64; 2] {
        let at = |k: u32| self.depth[0] * (self.depth[1] / self.depth[0]).powf(f64::from(k) / f64::from(self.slices));
        let lo = if slice == 0 { 0.0 } else { at(slice) * (1.0 - 1e-4) };
        let hi = if slice + 1 == self.slices { f64::INFINITY } else { at(slice + 1) * (1.0 + 1e-4) };
        [lo, hi]
    }

    /// The range of view slopes (x / depth or y / depth, y up) that tile `t` along `axis` covers.
    fn tile_slopes(&self, axis: usize, t: u32) -> [f64; 2] {
        let size = f64::from(self.extent[axis]);
        let p0 = f64::from(t * self.tile_pixels) / size;
        let p1 = (f64::from((t + 1) * self.tile_pixels) / size).min(1.0);
        let tan = self.tan_half[axis];
        if axis == 0 {
            [(2.0 * p0 - 1.0) * tan, (2.0 * p1 - 1.0) * tan]
        } else {
            // Pixel rows count down from the top of the view.
            [(1.0 - 2.0 * p1) * tan, (1.0 - 2.0 * p0) * tan]
        }
    }

    /// The tiles along `axis` whose slopes meet [lo, hi].
    fn tiles_between(&self, axis: usize, [lo, hi]: [f64; 2]) -> [u32; 2] {
        let n = self.tiles[axis];
        let tan = self.tan_half[axis];
        let size = f64::from(self.extent[axis]);
        let tile = |slope: f64| {
            let p = if axis == 0 { (slope / tan + 1.0) * 0.5 } else { (1.0 - slope / tan) * 0.5 };
            (p * size / f64::from(self.tile_pixels)).floor().clamp(0.0, f64::from(n - 1)) as u32
        };
        if axis == 0 { [tile(lo), tile(hi)] } else { [tile(hi), tile(lo)] }
    }

    /// The box, in view space (x right, y up, z = depth), around every point of the frustum
    /// piece of cluster (x, y, slice); the last slice's box is cut at the farthest geometry.
    fn cluster_box(&self, x: u32, y: u32, slice: u32) -> (DVec3, DVec3) {
        let [z0, z1] = self.slice_depths(slice);
        let z1 = z1.min(self.depth[1] * 1.001);
        let sx = self.tile_slopes(0, x);
        let sy = self.tile_slopes(1, y);
        let span = |[a, b]: [f64; 2]| {
            let v = [a * z0, a * z1, b * z0, b * z1];
            (v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(f64::NEG_INFINITY, f64::max))
        };
        let (x0, x1) = span(sx);
        let (y0, y1) = span(sy);
        (DVec3::new(x0, y0, z0), DVec3::new(x1, y1, z1))
    }

    /// The slices whose depths meet [lo, hi].
    fn slices_between(&self, lo: f64, hi: f64) -> Option<[u32; 2]> {
        if hi < 0.0 {
            return None;
        }
        let [scale, bias] = self.slice_scale_bias().map(f64::from);
        let slice = |d: f64| (d.max(1e-30).log2() * scale + bias).floor().clamp(0.0, f64::from(self.slices - 1)) as u32;
        // Widened by one slice each way for the f32 rounding of the shader's logarithm.
        Some([slice(lo).saturating_sub(1), (slice(hi) + 1).min(self.slices - 1)])
    }
}

/// The camera's orthonormal frame, in f64: view space is x right, y up, z the depth ahead.
#[derive(Clone, Copy, Debug)]
struct CameraFrame {
    eye: DVec3,
    right: DVec3,
    up: DVec3,
    forward: DVec3,
}

impl CameraFrame {
    /// The frame `Camera::view` uses (look-at, right-handed).
    fn of(camera: &Camera) -> Self {
        let eye = camera.position.as_dvec3();
        let forward = camera.forward().as_dvec3().normalize();
        let right = forward.cross(camera.up.as_dvec3()).normalize();
        Self { eye, right, up: right.cross(forward), forward }
    }

    fn to_view(self, p: DVec3) -> DVec3 {
        let d = p - self.eye;
        DVec3::new(d.dot(self.right), d.dot(self.up), d.dot(self.forward))
    }
}

/// What one light can reach, in view space.
#[derive(Clone, Copy, Debug)]
enum Reach {
    /// Everywhere: a directional light, or one without attenuation.
    All,
    Sphere {
        centre: DVec3,
        radius: f64,
    },
    /// A spot light: its range sphere cut to the cone of half-angle acos(cos_outer) about `axis`.
    Cone {
        centre: DVec3,
        radius: f64,
        axis: DVec3,
        cos_outer: f64,
    },
}

impl Reach {
    fn of(scene: &Scene, light: usize, frame: &CameraFrame) -> Self {
        let l = &scene.lights[light];
        let r = f64::from(light_range(l));
        // Widened a little: the shader tests the range in f32.
        let radius = r * (1.0 + 1e-5) + 1e-6;
        match l.kind {
            LightKind::Directional { .. } => Reach::All,
            _ if !r.is_finite() => Reach::All,
            LightKind::Point { position } => Reach::Sphere { centre: frame.to_view(position.as_dvec3()), radius },
            LightKind::Spot { position, direction, outer_deg, .. } => {
                let centre = frame.to_view(position.as_dvec3());
                let axis = frame.to_view(frame.eye + direction.as_dvec3()).normalize();
                Reach::Cone { centre, radius, axis, cos_outer: f64::from(outer_deg).to_radians().cos() }
            }
        }
    }

    /// Whether the light may reach a point of the box [lo, hi] (conservative).
    fn meets(&self, lo: DVec3, hi: DVec3) -> bool {
        match *self {
            Reach::All => true,
            Reach::Sphere { centre, radius } => centre.clamp(lo, hi).distance_squared(centre) <= radius * radius,
            Reach::Cone { centre, radius, axis, cos_outer } => {
                if centre.clamp(lo, hi).distance_squared(centre) > radius * radius {
                    return false;
                }
                // The box's bounding sphere against the cone: the signed distance of its centre
                // from the cone's side is at most its distance from the solid cone (nearer the
                // apex the apex is nearer still), so a sphere farther than its radius outside
                // the side misses the cone.
                let (c, rho) = ((lo + hi) * 0.5, (hi - lo).length() * 0.5);
                let v = c - centre;
                let along = v.dot(axis);
                let across = (v.length_squared() - along * along).max(0.0).sqrt();
                let sin_outer = (1.0 - cos_outer * cos_outer).max(0.0).sqrt();
                across * cos_outer - along * sin_outer <= rho
            }
        }
    }

    /// The view-space box around what the light reaches (`None`: everything).
    fn bounds(&self) -> Option<(DVec3, f64)> {
        match *self {
            Reach::All => None,
            Reach::Sphere { centre, radius } | Reach::Cone { centre, radius, .. } => Some((centre, radius)),
        }
    }
}

/// The slopes (x / depth along `axis`) a sphere covers, seen from the eye: the tangents from the
/// origin to its circle in that axis's plane. `None` where the sphere reaches the camera plane
/// (its projection is unbounded there).
fn sphere_slopes(c: DVec3, r: f64, axis: usize) -> Option<[f64; 2]> {
    let (x, z) = (if axis == 0 { c.x } else { c.y }, c.z);
    let denominator = z * z - r * r;
    if z <= r || denominator <= 0.0 {
        return None;
    }
    let root = r * (x * x + denominator).sqrt();
    Some([(x * z - root) / denominator, (x * z + root) / denominator])
}

/// The frame's light lists: a grid of clusters, each with its lights and the ambient of the rest.
#[derive(Clone, Debug, PartialEq)]
pub struct ClusterLists {
    pub grid: ClusterGrid,
    /// Per cluster: its list in `lights` and the ambient of the lights it does not list.
    pub clusters: Vec<GpuCluster>,
    /// Every cluster's lights, one list after another (indices into the scene's lights).
    pub lights: Vec<u32>,
    /// The lights with shadow layers in the order every list holds them (lights that reach
    /// everywhere first, then the others, each in the plan's order): light slot j's light is the
    /// j-th (`light_slots.rs`), and `GpuCluster::slots` says which a cluster lists.
    pub slot_lights: Vec<u32>,
    /// Clusters whose list went over `MAX_LIGHTS_PER_CLUSTER`, and the lights dropped from them.
    pub overflowed: usize,
    pub dropped: usize,
}

impl ClusterLists {
    /// One cluster listing every light the plan shades, the lights without a shadow layer
    /// (`shadowed[i]` false) first, each in the plan's order, with the culled lights' ambient:
    /// the clusters switched off.
    pub fn single(extent: [u32; 2], lights: &[usize], culled_ambient: Vec3, shadowed: &[bool]) -> Self {
        let has_layers = |i: usize| shadowed.get(i).copied().unwrap_or(false);
        let (plain, with_shadow): (Vec<u32>, Vec<u32>) =
            lights.iter().map(|&i| i as u32).partition(|&i| !has_layers(i as usize));
        let mut cluster = GpuCluster::new(culled_ambient, 0, lights.len() as u32, plain.len() as u32);
        cluster.slots = slot_bits(&with_shadow, &with_shadow);
        Self {
            grid: ClusterGrid::single(extent),
            clusters: vec![cluster],
            lights: plain.into_iter().chain(with_shadow.iter().copied()).collect(),
            slot_lights: with_shadow,
            overflowed: 0,
            dropped: 0,
        }
    }

    /// The lists for `camera` over an `extent` view whose drawn geometry lies in `drawn`: each of
    /// `lights` (the plan's, in its order) in the clusters its reach meets, `culled_ambient` (the
    /// culled lights') and the unlisted lights' ambient in each cluster's constant. Each list
    /// holds the lights without a shadow layer (`shadowed[i]` false) first.
    pub fn build(
        scene: &Scene,
        camera: &Camera,
        extent: [u32; 2],
        drawn: Aabb,
        lights: &[usize],
        culled_ambient: Vec3,
        shadowed: &[bool],
    ) -> Self {
        let grid = ClusterGrid::new(camera, extent, drawn);
        let frame = CameraFrame::of(camera);
        let ambient = |i: usize| (scene.lights[i].ambient * scene.lights[i].k_ambient).as_dvec3();
        let total = lights.iter().fold(culled_ambient.as_dvec3(), |sum, &i| sum + ambient(i));
        let has_layers = |i: usize| shadowed.get(i).copied().unwrap_or(false);
        let (plain, with_shadow): (Vec<usize>, Vec<usize>) = lights.iter().partition(|&&i| !has_layers(i));
        // Lights that reach everywhere are kept once, not copied into every cluster's list before
        // it is cut to its budget: (unshadowed, shadowed), each in the plan's order.
        let mut global: [Vec<u32>; 2] = [Vec::new(), Vec::new()];
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); grid.count()];
        // Each light's centre in view space, for the overflow's nearest-first cut.
        let mut centres: Vec<Option<DVec3>> = vec![None; scene.lights.len()];
        for &i in plain.iter().chain(&with_shadow) {
            let reach = Reach::of(scene, i, &frame);
            match reach.bounds() {
                None => global[usize::from(has_layers(i))].push(i as u32),
                Some((centre, _)) => {
                    centres[i] = Some(centre);
                    for c in clusters_met(&grid, &reach) {
                        lists[c].push(i as u32);
                    }
                }
            }
        }
        // Every list holds its shadowed lights in this order (global ones first, as below).
        let slot_lights: Vec<u32> = global[1]
            .iter()
            .copied()
            .chain(with_shadow.iter().filter(|&&i| centres[i].is_some()).map(|&i| i as u32))
            .collect();
        let (mut overflowed, mut dropped) = (0, 0);
        let mut clusters = Vec::with_capacity(lists.len());
        let mut flat = Vec::new();
        for (c, local) in lists.iter().enumerate() {
            // Unshadowed lights first (everywhere, then local), then the shadowed ones, written
            // straight into the flat list (no allocation per cluster).
            let first = flat.len();
            let split = local.partition_point(|&i| !has_layers(i as usize));
            for part in [&global[0][..], &local[..split], &global[1][..], &local[split..]] {
                flat.extend_from_slice(part);
            }
            if flat.len() - first > MAX_LIGHTS_PER_CLUSTER {
                overflowed += 1;
                dropped += flat.len() - first - MAX_LIGHTS_PER_CLUSTER;
                let mut list = flat.split_off(first);
                keep_nearest(&grid, c, &centres, &mut list);
                flat.extend_from_slice(&list);
            }
            let list = &flat[first..];
            let listed = list.iter().fold(DVec3::ZERO, |sum, &i| sum + ambient(i as usize));
            let rest = (total - listed).max(DVec3::ZERO).as_vec3();
            let unshadowed = list.iter().take_while(|&&i| !has_layers(i as usize)).count() as u32;
            let mut cluster = GpuCluster::new(rest, first as u32, list.len() as u32, unshadowed);
            cluster.slots = slot_bits(&list[unshadowed as usize..], &slot_lights);
            clusters.push(cluster);
        }
        Self { grid, clusters, lights: flat, slot_lights, overflowed, dropped }
    }

    /// The lists of a frame that `plan` draws from `camera` over an `extent` view: clustered with
    /// the `clusters` skip on (which needs `light_range`: a light left out of a list must add
    /// only its ambient), else one list of every light the plan shades.
    pub fn for_plan(
        scene: &Scene,
        camera: &Camera,
        extent: [u32; 2],
        plan: &FramePlan,
        bounds: &SceneBounds,
        skips: Skips,
        shadowed: &[bool],
    ) -> Self {
        if !(skips.clusters && skips.light_range) {
            return Self::single(extent, &plan.lights, plan.culled_ambient, shadowed);
        }
        let drawn = plan.opaque.iter().chain(&plan.transparent).fold(Aabb::EMPTY, |b, &i| b.union(bounds.objects[i]));
        Self::build(scene, camera, extent, drawn, &plan.lights, plan.culled_ambient, shadowed)
    }

    /// The lights cluster `c` lists.
    pub fn cluster_lights(&self, c: &GpuCluster) -> &[u32] {
        &self.lights[c.first as usize..(c.first + c.count) as usize]
    }

    /// (min, mean, max) lights per cluster.
    pub fn per_cluster(&self) -> (u32, f64, u32) {
        let counts = self.clusters.iter().map(|c| c.count);
        let min = counts.clone().min().unwrap_or(0);
        let max = counts.clone().max().unwrap_or(0);
        let mean = counts.map(f64::from).sum::<f64>() / self.clusters.len().max(1) as f64;
        (min, mean, max)
    }
}

/// `GpuCluster::slots` of a list whose shadowed lights are `listed`: bit j where it holds
/// `slot_lights[j]`, for the slots the shader has.
fn slot_bits(listed: &[u32], slot_lights: &[u32]) -> u32 {
    slot_lights
        .iter()
        .take(super::light_slots::SLOTS)
        .enumerate()
        .filter(|(_, l)| listed.contains(l))
        .fold(0, |bits, (j, _)| bits | 1 << j)
}

/// Every cluster a light's reach meets, in index order.
fn clusters_met(grid: &ClusterGrid, reach: &Reach) -> Vec<usize> {
    let Some((centre, radius)) = reach.bounds() else { return (0..grid.count()).collect() };
    if grid.slices == 1 && grid.tiles == [1, 1] {
        return vec![0];
    }
    let Some([s0, s1]) = grid.slices_between(centre.z - radius, centre.z + radius) else { return Vec::new() };
    let span = |axis: usize| match sphere_slopes(centre, radius, axis) {
        Some(slopes) => grid.tiles_between(axis, slopes),
        None => [0, grid.tiles[axis] - 1],
    };
    let ([x0, x1], [y0, y1]) = (span(0), span(1));
    let mut met = Vec::new();
    for slice in s0..=s1 {
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (lo, hi) = grid.cluster_box(x, y, slice);
                if reach.meets(lo, hi) {
                    met.push(grid.index(x, y, slice));
                }
            }
        }
    }
    met
}

/// Cut cluster `c`'s list to the `MAX_LIGHTS_PER_CLUSTER` lights nearest its centre (lights that
/// reach everywhere first), keeping their order (unshadowed lights first).
fn keep_nearest(grid: &ClusterGrid, c: usize, centres: &[Option<DVec3>], list: &mut Vec<u32>) {
    let (x, rest) = (c as u32 % grid.tiles[0], c as u32 / grid.tiles[0]);
    let (y, slice) = (rest % grid.tiles[1], rest / grid.tiles[1]);
    let (lo, hi) = grid.cluster_box(x, y, slice);
    let centre = (lo + hi.min(DVec3::splat(1e300))) * 0.5;
    let distance = |i: u32| centres[i as usize].map_or(f64::NEG_INFINITY, |p| p.distance(centre));
    let mut ranked: Vec<(f64, usize, u32)> = list.iter().enumerate().map(|(k, &i)| (distance(i), k, i)).collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    ranked.truncate(MAX_LIGHTS_PER_CLUSTER);
    ranked.sort_by_key(|r| r.1);
    *list = ranked.into_iter().map(|r| r.2).collect();
}

impl fmt::Display for ClusterLists {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let g = &self.grid;
        let (min, mean, max) = self.per_cluster();
        if g.count() == 1 {
            return write!(f, "light clusters:      off (one list of {max} lights)");
        }
        write!(
            f,
            "light clusters:      {}×{} tiles of {} px × {} depth slices ({:.4} to {:.4}) = {} clusters; \
             lights per cluster min {min}, mean {mean:.2}, max {max}",
            g.tiles[0],
            g.tiles[1],
            g.tile_pixels,
            g.slices,
            g.depth[0],
            g.depth[1],
            g.count()
        )?;
        if self.dropped > 0 {
            write!(
                f,
                "; {} cluster(s) over the {MAX_LIGHTS_PER_CLUSTER}-light budget dropped {} light(s) to ambient",
                self.overflowed, self.dropped
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
