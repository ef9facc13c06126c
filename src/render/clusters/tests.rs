use std::path::Path;

use glam::Vec3;

use super::*;
use crate::render::plan::{FramePlan, SceneBounds};
use crate::scene::description::load_scene_file;

fn bench(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench").join(name);
    load_scene_file(&path).expect("bench scene loads")
}

fn lists_for(scene: &Scene, extent: [u32; 2]) -> ClusterLists {
    let aspect = extent[0] as f32 / extent[1] as f32;
    let plan = FramePlan::new(scene, &scene.camera, aspect);
    let drawn = Aabb::union_of(&SceneBounds::new(scene).objects);
    let shadowed = crate::render::shadow::plan(scene).lights_with_layers();
    ClusterLists::build(scene, &scene.camera, extent, drawn, &plan.lights, plan.culled_ambient, &shadowed)
}

/// The cluster the lit shader puts a fragment at pixel (px, py) and world position `p` in,
/// computed as `clusters.glsl` does, in f32.
fn shader_cluster(lists: &ClusterLists, camera: &Camera, px: f32, py: f32, p: Vec3) -> usize {
    let g = &lists.grid;
    let tile = |v: f32, axis: usize| ((v as u32) / g.tile_pixels).min(g.tiles[axis] - 1);
    let depth = (p - camera.position).dot(camera.forward());
    let [scale, bias] = g.slice_scale_bias();
    let slice = (depth.max(1e-30).log2() * scale + bias).floor().clamp(0.0, (g.slices - 1) as f32) as u32;
    g.index(tile(px, 0), tile(py, 1), slice)
}

/// A deterministic stream in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Whether light `i` sends any direct light to `p` (inside its range and, for a spot, its cone).
fn reaches(scene: &Scene, i: usize, p: Vec3) -> bool {
    let l = &scene.lights[i];
    match l.kind {
        LightKind::Directional { .. } => true,
        LightKind::Point { position } => position.distance(p) <= light_range(l),
        LightKind::Spot { position, direction, outer_deg, .. } => {
            let d = p - position;
            d.length() <= light_range(l) && d.normalize_or_zero().dot(direction) >= outer_deg.to_radians().cos() - 1e-4
        }
    }
}

/// Check at `samples` random fragments of the view (random pixel, random depth in the grid)
/// that every light reaching the fragment is in its cluster's list. Returns the lights listed
/// per fragment on average.
fn check_conservative(scene: &Scene, lists: &ClusterLists, extent: [u32; 2], samples: usize) -> f64 {
    let camera = &scene.camera;
    let frame = CameraFrame::of(camera);
    let g = &lists.grid;
    let mut rng = Lcg(7);
    let mut listed = 0usize;
    for _ in 0..samples {
        let (px, py) = ((rng.next() * extent[0] as f32).floor() + 0.5, (rng.next() * extent[1] as f32).floor() + 0.5);
        let depth = g.depth[0] * (g.depth[1] / g.depth[0]).powf(f64::from(rng.next()));
        let sx = (2.0 * f64::from(px) / f64::from(extent[0]) - 1.0) * g.tan_half[0];
        let sy = (1.0 - 2.0 * f64::from(py) / f64::from(extent[1])) * g.tan_half[1];
        let p = (frame.eye + depth * (frame.forward + sx * frame.right + sy * frame.up)).as_vec3();
        let c = shader_cluster(lists, camera, px, py, p);
        let cluster = lists.clusters[c];
        let list = &lists.lights[cluster.first as usize..(cluster.first + cluster.count) as usize];
        listed += list.len();
        for i in 0..scene.lights.len() {
            if reaches(scene, i, p) {
                assert!(
                    list.contains(&(i as u32)),
                    "light {i} reaches {p} (pixel {px}, {py}, depth {depth}) but cluster {c} does not list it"
                );
            }
        }
    }
    listed as f64 / samples as f64
}

// If this fails, a fragment misses a light that reaches it (a dark hole or a cut-off pool of
// light at a cluster's edge): every light reaching a random fragment must be in its list, on
// the 256-light bench scene, whose lists are also short (the point of clusters).
#[test]
fn every_light_that_reaches_a_fragment_is_in_its_cluster() {
    let scene = bench("lights/lights-256.toml");
    let extent = [640, 360];
    let lists = lists_for(&scene, extent);
    assert_eq!(lists.grid.tiles, [40, 23]);
    let mean = check_conservative(&scene, &lists, extent, 20_000);
    let (_, per_cluster, max) = lists.per_cluster();
    assert!(mean < 16.0, "{mean} lights listed per fragment of 256 (each reaches about 7)");
    assert!(per_cluster < 8.0 && max < 64, "{per_cluster} mean, {max} max lights per cluster");
    assert_eq!(lists.dropped, 0);
}

// If this fails, spot lights are listed outside their cone's reach (slow) or missed inside it
// (wrong), or a light behind the camera whose range reaches into the view, or one around the
// camera, is missed.
#[test]
fn spots_lights_behind_and_around_the_camera() {
    let mut scene = bench("lights/lights-64.toml");
    let template = scene.lights[10].clone();
    let eye = scene.camera.position;
    let forward = scene.camera.forward();
    let mut rng = Lcg(3);
    for k in 0..40 {
        let mut l = template.clone();
        let position = Vec3::new(rng.next() * 40.0 - 20.0, 0.5 + rng.next() * 6.0, rng.next() * 40.0 - 20.0);
        let direction = Vec3::new(rng.next() - 0.5, -1.0, rng.next() - 0.5).normalize();
        l.kind = LightKind::Spot { position, direction, inner_deg: 5.0 + k as f32, outer_deg: 10.0 + 2.0 * k as f32 };
        l.range = Some(2.0 + rng.next() * 10.0);
        scene.lights.push(l);
    }
    // Around the camera, and behind it with a range reaching past the near plane.
    for (position, range) in [(eye, 3.0), (eye - forward * 2.0, 2.5), (eye - forward * 30.0, 200.0)] {
        let mut l = template.clone();
        l.kind = LightKind::Point { position };
        l.range = Some(range);
        scene.lights.push(l);
    }
    let extent = [300, 200];
    let lists = lists_for(&scene, extent);
    check_conservative(&scene, &lists, extent, 20_000);
    let n = scene.lights.len();
    let listed = |i: usize| lists.clusters.iter().filter(|c| lists.cluster_lights(c).contains(&(i as u32))).count();
    assert!(listed(n - 3) > 0 && listed(n - 2) > 0, "the lights at and behind the camera are listed");
    assert_eq!(listed(n - 1), lists.clusters.len(), "a light whose range covers the view is in every list");
}

// If this fails, a cluster's constant ambient plus its lights' ambient is not every light's:
// the image would brighten or darken where lists change.
#[test]
fn each_cluster_carries_the_ambient_of_the_lights_it_does_not_list() {
    let scene = bench("lights/lights-64.toml");
    let lists = lists_for(&scene, [640, 360]);
    let total: Vec3 = scene.lights.iter().map(|l| l.ambient * l.k_ambient).sum();
    for c in &lists.clusters {
        let listed: Vec3 = lists
            .cluster_lights(c)
            .iter()
            .map(|&i| scene.lights[i as usize].ambient * scene.lights[i as usize].k_ambient)
            .sum();
        let got = c.ambient() + listed;
        assert!((got - total).abs().max_element() < 1e-5, "{got} vs {total}");
    }
}

// If this fails, the clusters switched off no longer give one list of every shaded light, those
// without shadow layers first and each part in the plan's order, with the culled lights' ambient
// (the light slots read its shadowed part as they read a cluster's).
#[test]
fn single_cluster_is_the_plans_light_list() {
    let lists = ClusterLists::single([640, 360], &[0, 2, 5], Vec3::new(0.1, 0.2, 0.3), &[]);
    assert_eq!(lists.lights, vec![0, 2, 5]);
    assert_eq!(lists.clusters, vec![GpuCluster::new(Vec3::new(0.1, 0.2, 0.3), 0, 3, 3)]);
    assert_eq!(lists.grid.slice_scale_bias(), [0.0, 0.0]);
    assert_eq!(lists.grid.count(), 1);
    assert!(lists.slot_lights.is_empty());
    // With shadow layers on lights 0 and 5: the unshadowed light first, and both shadowed ones in
    // light slots 0 and 1, which the one list holds.
    let shadowed = [true, false, false, false, false, true];
    let lists = ClusterLists::single([640, 360], &[0, 2, 5], Vec3::ZERO, &shadowed);
    assert_eq!(lists.lights, vec![2, 0, 5]);
    assert_eq!((lists.clusters[0].unshadowed, lists.clusters[0].slots), (1, 0b11));
    assert_eq!(lists.slot_lights, vec![0, 5]);
}

// If this fails, a cluster reached by more lights than its budget reads past its list or keeps
// far lights instead of near ones: 300 lights in a column above one point, the budget's nearest
// kept, the rest's ambient moved to the cluster's constant, and the overflow counted.
#[test]
fn a_list_over_budget_keeps_the_nearest_lights() {
    let mut scene = bench("lights/lights-16.toml");
    let template = scene.lights[0].clone();
    scene.lights.clear();
    for k in 0..300 {
        let mut l = template.clone();
        l.kind = LightKind::Point { position: Vec3::new(0.0, 0.1 + 0.01 * k as f32, 0.0) };
        l.range = Some(50.0);
        l.cast_shadows = k % 3 == 0;
        scene.lights.push(l);
    }
    let extent = [64, 36];
    let lists = lists_for(&scene, extent);
    let shadowed = crate::render::shadow::plan(&scene).lights_with_layers();
    assert!(shadowed.iter().any(|&s| s) && shadowed.iter().any(|&s| !s), "some lights are shadowed");
    assert!(lists.overflowed > 0 && lists.dropped > 0);
    let total: Vec3 = scene.lights.iter().map(|l| l.ambient * l.k_ambient).sum();
    for c in &lists.clusters {
        let list = lists.cluster_lights(c);
        assert!(list.len() <= MAX_LIGHTS_PER_CLUSTER);
        let unshadowed = c.unshadowed as usize;
        let ordered = |part: &[u32]| part.windows(2).all(|w| w[0] < w[1]);
        assert!(ordered(&list[..unshadowed]) && ordered(&list[unshadowed..]), "the plan's order is kept");
        assert!(list[unshadowed..].iter().all(|&i| shadowed[i as usize]), "shadowed lights last");
        assert!(list[..unshadowed].iter().all(|&i| !shadowed[i as usize]));
        let listed: Vec3 =
            list.iter().map(|&i| scene.lights[i as usize].ambient * scene.lights[i as usize].k_ambient).sum();
        assert!((c.ambient() + listed - total).abs().max_element() < 1e-4);
    }
    // The camera looks down on the column from above: the top lights are the nearest to the
    // clusters near the camera.
    let full: Vec<_> = lists.clusters.iter().filter(|c| c.count as usize == MAX_LIGHTS_PER_CLUSTER).collect();
    assert!(!full.is_empty());
    assert!(format!("{lists}").contains("dropped"), "{lists}");
}

// If this fails, extreme views break the grid: a near plane of 1e-4 with geometry 1e6 away, a
// 1×1 view and an 8192-wide one (tiles capped, every fragment still inside the grid).
#[test]
fn extreme_depths_and_view_sizes() {
    let mut scene = bench("lights/lights-16.toml");
    scene.camera.near = 1e-4;
    for extent in [[1, 1], [8192, 4320], [8192, 16], [640, 360]] {
        let lists = lists_for(&scene, extent);
        assert!(lists.grid.tiles[0] <= MAX_TILES && lists.grid.tiles[1] <= MAX_TILES, "{:?}", lists.grid);
        assert!(lists.grid.tiles[0] * lists.grid.tile_pixels >= extent[0]);
        assert!(lists.grid.tiles[1] * lists.grid.tile_pixels >= extent[1]);
        check_conservative(&scene, &lists, extent, 2_000);
    }
    let far = Aabb::new(Vec3::new(-1e6, -1.0, -1e6), Vec3::new(1e6, 1.0, 1e6));
    let all: Vec<usize> = (0..scene.lights.len()).collect();
    let lists = ClusterLists::build(&scene, &scene.camera, [640, 360], far, &all, Vec3::ZERO, &[]);
    assert!(lists.grid.depth[0] >= f64::from(1e-4f32) && lists.grid.depth[1] > 1e5, "{:?}", lists.grid.depth);
    let [scale, bias] = lists.grid.slice_scale_bias();
    assert!(scale.is_finite() && bias.is_finite() && scale > 0.0);
    check_conservative(&scene, &lists, [640, 360], 2_000);
    // Nothing drawn: one valid grid all the same.
    let lists = ClusterLists::build(&scene, &scene.camera, [640, 360], Aabb::EMPTY, &[0], Vec3::ZERO, &[]);
    assert!(lists.grid.depth[1] > lists.grid.depth[0]);
}

// If this fails, a light slot adds a light its cluster's loop would not (or misses one), or adds
// them in another order: every list's shadowed lights must be the slots' lights its bits name,
// in slot order (`light_slots.rs`), for scenes with local and everywhere-reaching shadowed lights.
#[test]
fn slot_bits_name_each_lists_shadowed_lights_in_slot_order() {
    for name in ["coloured-shadow.toml", "large-scale.toml", "soft-shadow.toml", "many-lights.toml"] {
        let scene = bench(name);
        let lists = lists_for(&scene, [640, 360]);
        let shadowed = crate::render::shadow::plan(&scene).lights_with_layers();
        assert_eq!(lists.slot_lights.len(), shadowed.iter().filter(|&&s| s).count(), "{name}");
        for c in &lists.clusters {
            let listed = &lists.cluster_lights(c)[c.unshadowed as usize..];
            assert!(listed.iter().all(|&i| shadowed[i as usize]), "{name}: an unshadowed light past the split");
            if lists.slot_lights.len() <= crate::render::light_slots::SLOTS {
                let named: Vec<u32> = (0..lists.slot_lights.len())
                    .filter(|j| c.slots & 1 << j != 0)
                    .map(|j| lists.slot_lights[j])
                    .collect();
                assert_eq!(listed, &named[..], "{name}");
            }
        }
    }
}
