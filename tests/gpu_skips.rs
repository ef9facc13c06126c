//! The plan's work skipping (S21) on the GPU: every skip on renders the image every skip off
//! renders, within the stated culling error (a culled light's direct term is below half an 8-bit
//! step, S21's range), and a light out of view renders no shadow pass.

mod common;

use std::path::Path;

use ashlight::render::Features;
use ashlight::render::headless::{Headless, RenderedImage};
use ashlight::render::plan::Skips;
use ashlight::render::specialisation::Specialisation;
use ashlight::scene::description::{default_scene, load_scene_file};
use ashlight::scene::{LightKind, Scene};
use glam::{DVec3, Vec3};

/// Half an 8-bit step: the most one culled light may change a channel (linear).
const HALF_STEP: f32 = 0.5 / 255.0;

fn render(gpu: &common::Gpu, scene: &Scene, skips: Skips) -> (RenderedImage, Features) {
    let mut h = Headless::new(&gpu.device, scene, 96, 54, 1).expect("renderer");
    h.renderer.set_skips(skips).expect("skips");
    let image = h.render(scene, &scene.camera).expect("render");
    let features = h.renderer.features;
    drop(h);
    gpu.assert_clean();
    assert_eq!(image.non_finite_count(), 0);
    (image, features)
}

/// Every skip of the frame plan off but the receiver tiers (checked apart, below: a floor drawn
/// whole rather than in pieces moves its lookups by rounding), the shadow filters' options on:
/// those change the filter
/// (`pcf-taps` its kernel's sampling, `facing-away` a closed surface's own shadow,
/// `footprint-samples` where a pixel is looked up, `transparent-hierarchy` the transparent
/// layer's kernel behind its casters) and are
/// checked apart, each against its own bound below. Back-face culling is checked apart too
/// (tests/gpu_instances.rs): it may change a sample exactly on a silhouette edge, which the
/// horizon scene's hundreds of sub-pixel pillars have; so is culling them in the shadow layers
/// (`caster-back-faces`, tests/gpu_shadows.rs), which moves the depth bias at casters' edges.
const PLAN_SKIPS_OFF: Skips = Skips {
    shadow_hierarchy: true,
    shadowed_transparent: true,
    pcf_taps: true,
    facing_away: true,
    footprint_samples: true,
    transparent_hierarchy: true,
    back_faces: true,
    caster_back_faces: true,
    idle_planes: true,
    receiver_tiers: true,
    ..Skips::NONE
};

fn max_difference(a: &RenderedImage, b: &RenderedImage) -> f32 {
    a.rgba.iter().zip(&b.rgba).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Pixels with a channel differing by more than `bound`.
fn pixels_over(a: &RenderedImage, b: &RenderedImage, bound: f32) -> usize {
    a.rgba
        .chunks_exact(4)
        .zip(b.rgba.chunks_exact(4))
        .filter(|(x, y)| x.iter().zip(*y).any(|(p, q)| (p - q).abs() > bound))
        .count()
}

fn shipped_scenes() -> Vec<(String, Scene)> {
    let mut scenes = vec![("default".to_string(), default_scene().expect("default scene"))];
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    for dir in [root.clone(), root.join("bench")] {
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .expect("scene folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml") && !p.ends_with("default.toml"))
            .collect();
        files.sort();
        for f in files {
            let scene = load_scene_file(&f).expect("shipped scene loads");
            scenes.push((f.file_name().unwrap_or_default().to_string_lossy().into_owned(), scene));
        }
    }
    scenes
}

// If this fails, a skip changes the picture by more than the culling error it is allowed (or a
// renderer's features differ from what the CPU-side plan says it compiles).
#[test]
fn every_skip_on_renders_what_every_skip_off_renders() {
    let gpu = common::gpu();
    for (name, scene) in shipped_scenes() {
        let (on, features) = render(&gpu, &scene, Skips::ALL);
        let (off, _) = render(&gpu, &scene, PLAN_SKIPS_OFF);
        assert_eq!(features, Features::of(&ashlight::render::shadow::plan(&scene)), "{name}: features");
        let diff = max_difference(&on, &off);
        println!("{name}: max |skips on − skips off| = {diff:.6} (bound {:.6})", HALF_STEP * scene.lights.len() as f32);
        // Each light dropped beyond its range changes a channel by under half a step.
        assert!(diff <= HALF_STEP * scene.lights.len() as f32, "{name}: {diff}");
    }
}

/// The many-lights bench scene plus `far` copies of a shadowed spot light placed behind the
/// camera, each aimed at a caster of its own beyond its range from the view.
fn with_lights_out_of_view(far: usize) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench/many-lights.toml");
    let mut scene = load_scene_file(&path).expect("bench scene");
    let spot = scene
        .lights
        .iter()
        .find(|l| matches!(l.kind, LightKind::Spot { .. }) && l.cast_shadows)
        .expect("a shadowed spot")
        .clone();
    let back = (scene.camera.position - scene.camera.target).normalize();
    let range = ashlight::render::light_views::light_range(&spot);
    let caster = scene.objects[1].clone();
    for i in 0..far {
        let centre = scene.camera.position + back * (3.0 * range + 10.0) + Vec3::X * (i as f32 * 4.0);
        let mut light = spot.clone();
        light.name = format!("far spot {i}");
        light.kind = LightKind::Spot {
            position: centre + Vec3::Y * 3.0,
            direction: Vec3::NEG_Y,
            inner_deg: 20.0,
            outer_deg: 30.0,
        };
        scene.lights.push(light);
        let mut object = caster.clone();
        object.name = format!("far caster {i}");
        object.transform = glam::Mat4::from_translation(centre);
        scene.objects.push(object);
    }
    scene
}

// If this fails, `facing-away` (a closed surface turned away from a light is in its own shadow)
// does not do what it claims: on the horizon scene (pillars whose dark sides the map read as
// lit) it brings the image closer to the ray cast (FLIP mean down by over 0.001), and on the
// default scene it costs no more than the 0.0005 of FLIP that issue 10 allows (measured 0.0003:
// just past a terminator the reference, which starts shadow rays on the smooth surface, finds
// some facets lit; docs/ACCURACY.md).
#[test]
fn facing_away_brings_the_image_closer_to_the_reference() {
    use ashlight::bench::metrics::compare;
    use ashlight::reference::Options;
    let gpu = common::gpu();
    let horizon = load_scene_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench/horizon.toml"))
        .expect("bench scene");
    let mut default = default_scene().expect("default scene");
    default.markers = false;
    for (name, mut scene) in [("horizon", horizon), ("default", default)] {
        scene.markers = false;
        let (w, h) = (160, 90);
        let flip = |skips: Skips| {
            let mut r = Headless::new(&gpu.device, &scene, w, h, 4).expect("renderer");
            r.renderer.set_skips(skips).expect("skips");
            let image = r.render(&scene, &scene.camera).expect("render");
            drop(r);
            let options = Options { width: w, height: h, spp: 4, ..Options::default() };
            let reference = ashlight::reference::render(&scene, &options).to_rgba_f32();
            compare(&image.rgba, &reference, w, h, None).expect("metrics").flip_mean
        };
        let on = flip(Skips::ALL);
        let off = flip(Skips::ALL.without("facing-away").expect("a skip"));
        gpu.assert_clean();
        println!("{name}: FLIP {on:.5} with facing-away, {off:.5} without");
        assert!(on <= off + 5e-4, "{name}: {on} with facing-away, {off} without");
        if name == "horizon" {
            assert!(on < off - 0.001, "{name}: {on} with facing-away, {off} without: no gain");
        }
    }
}

// If this fails, `footprint-samples` (where a pixel covers more of a shadow layer than a quarter
// of its kernel, the layer is read at the pixel's four sample positions) does not do what it
// claims: at 128×72, where a pillar 100 m away is a pixel, it takes the horizon scene from FLIP
// 0.0228 to 0.0143 against the 4-sample reference (the bound is 0.015, checked here),
// and on the grazing and default scenes it must not be farther from the reference than the
// kernel everywhere (measured 0.0142 → 0.0092 and 0.0118 → 0.0104).
#[test]
fn footprint_samples_bring_the_image_closer_to_the_reference() {
    use ashlight::bench::metrics::compare;
    use ashlight::reference::Options;
    let gpu = common::gpu();
    let bench = |name: &str| {
        load_scene_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/scenes/bench/{name}.toml")))
            .expect("bench scene")
    };
    let default = default_scene().expect("default scene");
    for (name, mut scene) in [("horizon", bench("horizon")), ("grazing", bench("grazing")), ("default", default)] {
        scene.markers = false;
        let (w, h) = (128, 72);
        let options = Options { width: w, height: h, spp: 4, ..Options::default() };
        let reference = ashlight::reference::render(&scene, &options).to_rgba_f32();
        let flip = |skips: Skips| {
            let mut r = Headless::new(&gpu.device, &scene, w, h, 4).expect("renderer");
            r.renderer.set_skips(skips).expect("skips");
            let image = r.render(&scene, &scene.camera).expect("render");
            drop(r);
            compare(&image.rgba, &reference, w, h, None).expect("metrics").flip_mean
        };
        let on = flip(Skips::ALL);
        let off = flip(Skips::ALL.without("footprint-samples").expect("a skip"));
        gpu.assert_clean();
        println!("{name}: FLIP {on:.5} with footprint-samples, {off:.5} without");
        assert!(on <= off, "{name}: {on} with footprint-samples, {off} without");
        if name == "horizon" {
            assert!(on <= 0.015 && on < off - 0.005, "{name}: {on} with footprint-samples, {off} without");
        }
    }
}

// If this fails, the transparent-depth layer's min/max hierarchy decides a fragment's transparent
// shadow where its filter's taps would not all agree: a tint lost where a pane's edge is within
// the kernel, or one read where no pane is before the receiver. Where no transparent caster is
// before the receiver over the footprint it takes no tap; behind them all one tap at the centre
// for their colour, which is what the kernel gives there (behind_at_centre in shadow.glsl). Both
// exact, so on and off differ by rounding only (bound 1e-4 linear, as the opaque hierarchy's),
// for every scene, filter and layer size of shadow_skip_scenes. That the chain it reads holds
// each transparent-depth layer's ranges is tests/gpu_shadows.rs's
// shadow_hierarchy_holds_the_depth_range_of_every_block; that it is taken, the default scene's
// timings with and without it in docs/PERF.md.
#[test]
fn transparent_hierarchy_changes_nothing() {
    assert_exact_skip("transparent-hierarchy");
}

// If this fails, a light whose range misses the view is still shaded or shadowed (wasted work,
// S21), or culling it changes the picture beyond the culling error.
#[test]
fn lights_out_of_view_get_no_shadow_pass_and_change_nothing() {
    let scene = with_lights_out_of_view(3);
    let gpu = common::gpu();
    let mut h = Headless::new(&gpu.device, &scene, 96, 54, 1).expect("renderer");
    let plan = h.renderer.shadow_plan().expect("shadows").clone();
    let far_layers: u32 = plan.layers.iter().filter(|l| l.view.light >= 16).count() as u32;
    assert_eq!(far_layers, 3, "each far spot has a caster, so a layer");
    let on = h.render(&scene, &scene.camera).expect("render");
    assert_eq!(h.renderer.shadow_layers_rendered, plan.depth_layers() - far_layers, "far spots render no layer");
    h.renderer.set_skips(PLAN_SKIPS_OFF).expect("skips");
    h.renderer.invalidate_shadows();
    let off = h.render(&scene, &scene.camera).expect("render");
    assert_eq!(h.renderer.shadow_layers_rendered, plan.depth_layers(), "without culling every layer renders");
    drop(h);
    gpu.assert_clean();
    let diff = max_difference(&on, &off);
    println!("3 lights out of view: max difference {diff:.6}");
    assert!(diff <= HALF_STEP * 3.0, "{diff}");
    let mean = |img: &RenderedImage| {
        img.rgba.chunks_exact(4).map(|p| DVec3::new(p[0].into(), p[1].into(), p[2].into())).sum::<DVec3>()
    };
    assert!((mean(&on) - mean(&off)).length() / f64::from(96 * 54) < 1e-4, "ambient of culled lights kept");
}

// If this fails, specialising the lit pipelines for the light kinds and shadow filters a scene
// uses (S21) changes its picture: a kind or filter the scene uses was compiled out, or the folded
// code computes something else than the shader with every path kept. Exactly equal, on scenes
// with point lights and transmittance (default), spot lights only, a directional light only,
// point + spot lights with PCSS, and mixed filters (hard, PCF, Poisson) on one scene.
#[test]
fn specialised_pipelines_render_what_the_full_shader_renders() {
    let gpu = common::gpu();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let load = |p: &str| load_scene_file(&root.join(p)).expect("shipped scene loads");
    let mut mixed = load("bench/many-lights.toml");
    let shadowed: Vec<usize> = (0..mixed.lights.len()).filter(|&i| mixed.lights[i].cast_shadows).collect();
    mixed.lights[shadowed[0]].shadow.filter = Some(ashlight::scene::ShadowFilter::Hard);
    mixed.lights[shadowed[1]].shadow.filter = Some(ashlight::scene::ShadowFilter::Pcf { size: 5 });
    let scenes = [
        ("default", default_scene().expect("default scene")),
        ("spot.toml", load("spot.toml")),
        ("directional.toml", load("directional.toml")),
        ("soft-shadow.toml", load("bench/soft-shadow.toml")),
        ("many-lights, mixed filters", mixed),
    ];
    for (name, scene) in scenes {
        let mut h = Headless::new(&gpu.device, &scene, 96, 54, 1).expect("renderer");
        let masks = h.renderer.specialisation;
        assert_ne!(masks, Specialisation::ALL, "{name}: nothing to specialise away");
        let specialised = h.render(&scene, &scene.camera).expect("render");
        h.renderer.set_specialised(false).expect("unspecialised pipelines");
        let full = h.render(&scene, &scene.camera).expect("render");
        drop(h);
        gpu.assert_clean();
        let differing = specialised.rgba.iter().zip(&full.rgba).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
        println!("{name} ({masks}): {differing} components differ");
        assert_eq!(differing, 0, "{name}: max difference {}", max_difference(&specialised, &full));
    }
}

// If this fails, the specialisation constants never reach the driver (the test above would then
// pass whatever the masks say): pipelines specialised as if the default scene's point lights
// were directional must render something else.
#[test]
fn specialisation_constants_reach_the_shader() {
    let gpu = common::gpu();
    let scene = default_scene().expect("default scene");
    let mut h = Headless::new(&gpu.device, &scene, 96, 54, 1).expect("renderer");
    let right = h.render(&scene, &scene.camera).expect("render");
    h.renderer.set_specialised(false).expect("unspecialised pipelines");
    h.renderer.specialisation.light_kinds = 1 << ashlight::render::constants::LIGHT_DIRECTIONAL;
    h.renderer.set_specialised(true).expect("wrongly specialised pipelines");
    let wrong = h.render(&scene, &scene.camera).expect("render");
    drop(h);
    gpu.assert_clean();
    let diff = max_difference(&right, &wrong);
    println!("point lights shaded as directional: max difference {diff:.4}");
    assert!(diff > 0.05, "{diff}");
}

/// A white wall just beyond the near plane, facing a camera at the origin that looks down −Z with
/// a 120° field of view, and one point light on the view axis behind the camera whose range cube
/// stops `k` × its range short of (k < 1: reaches into) the near plane. The wall's centre is the
/// visible point nearest the light, at k × r + 0.015 m from it (r is 2.1 m); the view's corners are
/// about 0.02 r farther.
fn light_behind_the_near_plane(k: f32) -> (Scene, f32) {
    let mut l = common::light(LightKind::Point { position: Vec3::ZERO });
    l.attenuation = [1.0, 0.0, 400.0];
    let r = ashlight::render::light_views::light_range(&l);
    let near = 0.1;
    l.kind = LightKind::Point { position: Vec3::new(0.0, 0.0, -near + k * r) };
    let mut scene = common::plane_scene(vec![l], ashlight::scene::ShadingModel::BlinnPhong);
    scene.materials[0] = common::material("white", Vec3::ONE, 1.0);
    scene.objects[0].transform = glam::Mat4::from_translation(Vec3::new(0.0, 0.0, -near - 0.015))
        * glam::Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2);
    scene.camera.position = Vec3::ZERO;
    scene.camera.target = Vec3::NEG_Z;
    scene.camera.near = near;
    scene.camera.fov_y_deg = 120.0;
    (scene, r)
}

// If this fails, light culling and the per-fragment range cut-off are not doing what S21 says at
// the boundary: a light whose range reaches 1 % into the view must be shaded (the wall's centre,
// within its range, exactly as without the range cut: its red channel is compared; the view's
// corners beyond the range cut per fragment), and one whose range stops 1 % short must be culled. Each skip must change the
// picture by more than nothing (the light did reach those pixels) and by no more than half an
// 8-bit step. The shipped scenes cannot show this: no light is culled there.
#[test]
fn lights_at_the_edge_of_their_range_are_culled_exactly_when_out_of_range() {
    let gpu = common::gpu();
    let aspect = 96.0 / 54.0;
    let (inside, r) = light_behind_the_near_plane(0.99);
    let plan = ashlight::render::plan::FramePlan::new(&inside, &inside.camera, aspect);
    assert_eq!((plan.lights.as_slice(), plan.culled_lights.as_slice()), (&[0][..], &[][..]), "0.99 r: shaded");
    let (on, _) = render(&gpu, &inside, Skips::ALL);
    let (off, _) = render(&gpu, &inside, Skips::ALL.without("light-range").expect("a skip"));
    let centre = |img: &RenderedImage| img.pixel(48, 27)[0];
    assert_eq!(centre(&on), centre(&off), "0.99 r: the wall's centre is within range, shaded the same");
    let diff = max_difference(&on, &off);
    println!("range {r:.3} m; light 0.99 r from the view: max |range cut on − off| = {diff:.6}");
    assert!(diff <= HALF_STEP, "0.99 r: per-fragment range cut changed a channel by {diff}");
    // Measured 0.37 of half a step (the corners are 1.5 % beyond the range, and lit obliquely).
    assert!(diff >= 0.2 * HALF_STEP, "0.99 r: the range cut changed the corners by only {diff}: is it applied?");

    let (outside, _) = light_behind_the_near_plane(1.01);
    let plan = ashlight::render::plan::FramePlan::new(&outside, &outside.camera, aspect);
    assert_eq!((plan.lights.as_slice(), plan.culled_lights.as_slice()), (&[][..], &[0][..]), "1.01 r: culled");
    let (on, _) = render(&gpu, &outside, Skips::ALL);
    let (off, _) = render(&gpu, &outside, PLAN_SKIPS_OFF);
    let diff = max_difference(&on, &off);
    println!("light 1.01 r from the view: max |culled − shaded| = {diff:.6} (half a step {HALF_STEP:.6})");
    // Measured 0.996 of half a step: the wall's centre is just beyond the range.
    assert!(diff <= HALF_STEP, "1.01 r: culling changed a channel by {diff}, over half a step");
    assert!(diff >= 0.5 * HALF_STEP, "1.01 r: culling changed the wall by only {diff}: did the light reach it at all?");
}

/// `Skips::ALL` with one shadow skip turned off.
fn without(name: &str) -> Skips {
    Skips::ALL.without(name).expect("a skip name")
}

/// The largest channel difference between the render with every skip on and with `off` turned
/// off, for `scene`.
fn shadow_skip_difference(gpu: &common::Gpu, scene: &Scene, off: &str) -> f32 {
    let (on, _) = render(gpu, scene, Skips::ALL);
    let (without, _) = render(gpu, scene, without(off));
    max_difference(&on, &without)
}

/// The shipped scenes and the variants the shadow skips have edge cases in: every filter on the
/// default scene, and layers of a resolution that is not a power of two, of the smallest allowed
/// resolution (a PCF 7 footprint is then almost half the layer), and of an odd one.
fn shadow_skip_scenes() -> Vec<(String, Scene)> {
    use ashlight::scene::ShadowFilter;
    let mut scenes = shipped_scenes();
    let default = default_scene().expect("default scene");
    for filter in
        [ShadowFilter::Hard, ShadowFilter::Pcf { size: 3 }, ShadowFilter::Pcf { size: 7 }, ShadowFilter::Poisson]
    {
        let mut s = default.clone();
        s.lights.iter_mut().for_each(|l| l.shadow.filter = Some(filter));
        scenes.push((format!("default, {filter}"), s));
    }
    for resolution in [16, 17, 100] {
        let mut s = default.clone();
        s.shadows.resolution = resolution;
        s.lights.iter_mut().for_each(|l| l.shadow.filter = Some(ShadowFilter::Pcf { size: 7 }));
        scenes.push((format!("default, {resolution}² pcf7"), s));
    }
    // A wide sun's PCSS in cascades: searches a dozen texels wide and more, whose hierarchy lookups
    // read its fifth level and beyond (where lavapipe's mip levels read wrong: wrongly lit specks
    // in the umbra, until the chain moved into one atlas level).
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sun-wall.toml");
    let mut sun = ashlight::bench::load_bench_scene(path).expect("tests/data/sun-wall.toml").scene;
    sun.markers = false;
    scenes.push(("sun over a wall, pcss in cascades".to_string(), sun));
    scenes
}

// If this fails, the min/max hierarchy decides a fragment's shadow where its filter's taps would
// not all agree (a wrong early-out: a shadow edge moved or lost), for some scene, filter or layer
// size (non-powers of two, the smallest layers, footprints near the layer's size). The hierarchy
// is exact: with it the image may differ only by rounding (bound 1e-4 linear; the grid's and
// Poisson's kernels divide by their tap count, the pairs by their weights' sum, so a fully lit
// kernel is 1 as the early-out's is).
#[test]
fn shadow_hierarchy_changes_nothing() {
    assert_exact_skip("shadow-hierarchy");
}

/// Every scene of `shadow_skip_scenes` with the skip `name` on and off: within 1e-4 linear.
fn assert_exact_skip(name: &str) {
    let gpu = common::gpu();
    for (scene_name, scene) in shadow_skip_scenes() {
        let diff = shadow_skip_difference(&gpu, &scene, name);
        println!("{scene_name}: max |{name} on − off| = {diff:.7}");
        assert!(diff <= 1e-4, "{scene_name}: {diff}");
    }
}

// If this fails, a draw got a receiver tier below what its fragments need (`receivers.rs`): a
// shadow, or a transparent caster's tint, is lost where a chunk of the floor or an object was
// judged out of every caster's reach; for some scene, filter or layer size (the smallest layers
// make the reach widest). The tiers only drop code whose result is "fully lit", so the same draws
// with the full shader give the same image bit for bit (bound 1e-6). Against the tiers off, where
// a chunked floor is drawn as its outline (two triangles for the grid), the interpolation's
// rounding may move a lookup by an ulp: bound 1e-3 linear, a quarter of an 8-bit step, but for
// at most 0.05 % of the pixels within 0.05, where the receiver's depth equals a caster's (the
// foot of a box on the floor: an ulp there flips one tap of a PCF kernel; coloured-shadow has
// one such pixel at 96×54, 0.029). A lost shadow is tens of steps over a whole chunk.
#[test]
fn receiver_tiers_change_nothing() {
    let gpu = common::gpu();
    // The test compares something: the default scene's floor is partly out of every shadow,
    // partly in one, and its pane's tint reaches some of it.
    let scene = default_scene().expect("default scene");
    let mut h = Headless::new(&gpu.device, &scene, 96, 54, 1).expect("renderer");
    h.render(&scene, &scene.camera).expect("render");
    let tiers = h.renderer.last_tiers().expect("tiers decided");
    drop(h);
    println!("default: receivers per tier (unshadowed, opaque shadows, every feature) {tiers:?}");
    assert!(tiers.iter().all(|&n| n > 0), "{tiers:?}");
    // And its lights' tiers differ on some draws (the pane tints the floor in one light's views
    // only): once their pipelines are built (from the second frame on), each light's own tier
    // renders what the full shader does too.
    let (slotted, mixed) = render_frames(&gpu, &scene, Skips::ALL, SLOTTED_FRAMES);
    let mut h = Headless::new(&gpu.device, &scene, 96, 54, 1).expect("renderer");
    h.renderer.full_shader_everywhere = true;
    let full = h.render(&scene, &scene.camera).expect("render");
    drop(h);
    let exact = max_difference(&slotted, &full);
    println!("default: {mixed} draws of mixed tiers, max |their pipelines − full shader| = {exact:.7}");
    assert!(mixed > 0, "no draw with lights of different tiers");
    assert!(exact <= 1e-6, "default: {exact}");
    for (name, scene) in shadow_skip_scenes() {
        let (tiered, _) = render(&gpu, &scene, Skips::ALL);
        let mut h = Headless::new(&gpu.device, &scene, 96, 54, 1).expect("renderer");
        h.renderer.full_shader_everywhere = true;
        let full = h.render(&scene, &scene.camera).expect("render");
        drop(h);
        gpu.assert_clean();
        let exact = max_difference(&tiered, &full);
        let (without, _) = render(&gpu, &scene, without("receiver-tiers"));
        let off = max_difference(&tiered, &without);
        let flipped = pixels_over(&tiered, &without, 1e-3);
        let pixels = (tiered.rgba.len() / 4) as f32;
        println!(
            "{name}: max |tiers − full shader| = {exact:.7}, |tiers on − off| = {off:.7} ({flipped} pixels over 1e-3)"
        );
        assert!(exact <= 1e-6, "{name}: {exact}");
        assert!(off <= 0.05 && flipped as f32 <= 5e-4 * pixels, "{name}: {off}, {flipped} pixels over 1e-3");
    }
}

// If this fails, a light slot (`light_slots.rs`) shades other lights than its cluster's loop
// would, or adds them in another order, or with other code, or a light's own tier drops code
// its fragments need: every shadowed draw in its slots' pipeline (its lights' tiers the same or
// not) and the same draws in their top tier's pipeline (the skip off) must render the same image
// bit for bit (bound 1e-6), for every shipped scene, filter and layer size (the default scene's
// lights take different tiers on parts of its floor). What they save: docs/PERF.md, "Light slots".
#[test]
fn light_slots_change_nothing() {
    let gpu = common::gpu();
    let mut slotted_somewhere = false;
    for (name, scene) in shadow_skip_scenes() {
        let (on, mixed) = render_frames(&gpu, &scene, Skips::ALL, SLOTTED_FRAMES);
        let (off, _) = render(&gpu, &scene, without("light-slots"));
        let diff = max_difference(&on, &off);
        println!("{name}: {mixed} draws in light slots, max |slots − cluster loop| = {diff:.7}");
        assert!(diff <= 1e-6, "{name}: {diff}");
        slotted_somewhere |= mixed > 0;
    }
    assert!(slotted_somewhere, "no scene drew in light slots: the test compares nothing");
}

// If this fails, the opaque pass builds a full lit pipeline (every shadow feature) for a kind of
// draw the scene does not have, a shader compile wasted at start-up (S21), or builds none for one
// it draws. The many-lights bench scene has no textured material, the default scene has.
#[test]
fn full_pipelines_only_for_the_kinds_drawn() {
    let gpu = common::gpu();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    for (file, textured) in [("bench/many-lights.toml", false), ("default.toml", true)] {
        let scene = load_scene_file(&dir.join(file)).expect("shipped scene");
        let mut h = Headless::new(&gpu.device, &scene, 96, 54, 1).expect("renderer");
        let before = h.renderer.full_pipelines_built();
        h.render(&scene, &scene.camera).expect("render");
        let after = h.renderer.full_pipelines_built();
        drop(h);
        gpu.assert_clean();
        println!("{file}: full pipelines (plain, textured, closed plain, closed textured) {before:?} -> {after:?}");
        assert_eq!(before, [true, false, false, false], "{file}: built before any draw needed them");
        assert_eq!(after[1] || after[3], textured, "{file}: textured full pipelines {after:?}");
    }
}

/// Frames enough for a renderer to build every pipeline of mixed light tiers the default scene's
/// draws need (none in the first frame, a few per frame after it).
const SLOTTED_FRAMES: usize = 8;

/// `scene` rendered `frames` times by one renderer: the last image, and how many of its draws
/// took a pipeline for mixed light tiers.
fn render_frames(gpu: &common::Gpu, scene: &Scene, skips: Skips, frames: usize) -> (RenderedImage, usize) {
    let mut h = Headless::new(&gpu.device, scene, 96, 54, 1).expect("renderer");
    h.renderer.set_skips(skips).expect("skips");
    for _ in 1..frames {
        h.render(scene, &scene.camera).expect("render");
    }
    let image = h.render(scene, &scene.camera).expect("render");
    let mixed = h.renderer.last_mixed_draws();
    drop(h);
    gpu.assert_clean();
    (image, mixed)
}

// If this fails, skipping the transparent layer where the opaque layer is fully shadowed changes
// the colour, which S10 says it cannot (opaque wins): bound 1e-5, rounding only.
#[test]
fn skipping_the_transparent_layer_under_opaque_shadow_changes_nothing() {
    let gpu = common::gpu();
    for (name, scene) in shipped_scenes() {
        let diff = shadow_skip_difference(&gpu, &scene, "shadowed-transparent");
        println!("{name}: max |transparent skip on − off| = {diff:.7}");
        assert!(diff <= 1e-5, "{name}: {diff}");
    }
}

// If this fails, PCF from weighted bilinear pairs is not the kernel the per-texel grid takes, or
// is less accurate than the grid. The two may differ only where the grid's corner early-out
// guessed (its four corners agreed while texels inside did not, at the rim of a penumbra): on
// every layer of 100² or more, few pixels and a small FLIP (measured on lavapipe: at most 0.42 %
// of pixels over 2/255 and FLIP mean 0.0013, the horizon scene; bounds 1 % and 0.003). On the
// smallest layers the grid's guess fails often (a PCF 7 corner is 3 of 16 texels out) and both
// are far from the reference (FLIP ≈ 0.10 at 16²), so there the pairs must be as close to the
// CPU reference as the grid, within 1 % (FLIP mean, 4 samples per pixel). The transparent layer
// is filtered either way too.
#[test]
fn paired_pcf_taps_render_the_grid_kernel() {
    use ashlight::bench::metrics::flip_map;
    let gpu = common::gpu();
    let mean = |a: &[f32], b: &[f32], w, h| {
        let flip = flip_map(a, b, w, h).expect("flip");
        flip.iter().sum::<f32>() / flip.len() as f32
    };
    for (name, scene) in shadow_skip_scenes() {
        let (paired, _) = render(&gpu, &scene, Skips::ALL);
        let (grid, _) = render(&gpu, &scene, without("pcf-taps"));
        let (w, h) = (paired.width, paired.height);
        let flip = mean(&paired.rgba, &grid.rgba, w, h);
        let over = paired
            .rgba
            .chunks(4)
            .zip(grid.rgba.chunks(4))
            .filter(|(a, b)| {
                (0..3).any(|k| (common::to_srgb8(a[k] as f64) - common::to_srgb8(b[k] as f64)).abs() > 2.0)
            })
            .count();
        let share = over as f32 / (w * h) as f32;
        println!("{name}: paired vs grid PCF: FLIP mean {flip:.5}, {:.2} % over 2/255", 100.0 * share);
        if scene.shadows.resolution >= 100 {
            assert!(share <= 0.01 && flip <= 0.003, "{name}: FLIP {flip}, {share} over 2/255");
            continue;
        }
        let options = ashlight::reference::Options { width: w, height: h, spp: 4, ..Default::default() };
        let mut unmarked = scene.clone();
        unmarked.markers = false;
        let reference = ashlight::reference::render(&unmarked, &options).to_rgba_f32();
        let (paired, _) = render(&gpu, &unmarked, Skips::ALL);
        let (grid, _) = render(&gpu, &unmarked, without("pcf-taps"));
        let (to_paired, to_grid) = (mean(&paired.rgba, &reference, w, h), mean(&grid.rgba, &reference, w, h));
        println!("{name}: against the reference: paired {to_paired:.5}, grid {to_grid:.5}");
        assert!(to_paired <= to_grid * 1.01, "{name}: paired {to_paired} vs grid {to_grid}");
    }
}
