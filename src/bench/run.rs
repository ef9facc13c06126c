//! The `ashlight bench` driver (S19): for each scene, the CPU reference (rendered once and
//! cached in the output folder), then for each sweep point a GPU render compared with it and a
//! run of timed frames; finally the Pareto front per scene and the CSV, Markdown and plot files
//! (`report`, `plot`).
//!
//! Time is the GPU's, from timestamp queries: per frame, the sum of every timed pass (shadow
//! maps, opaque, markers, transparent, resolve), summarised as median and 95th percentile over
//! the timed frames; per-pass medians and frame wall time are reported beside it.

use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use super::metrics::compare;
use super::pareto::pareto_front;
use super::results::{BenchOptions, BenchRun, PassTiming, PointResult};
use super::sweep::{SweepPoint, SweepSpec};
use super::{plot, report};
use crate::output::{read_image_linear, write_image};
use crate::profile::summarise;
use crate::reference;
use crate::render::headless::Headless;
use crate::render::shadow::is_shadow_pass;
use crate::scene::Scene;
use crate::scene::assets::DEFAULT_SCENE_TOML;
use crate::scene::description::{default_scene, load_scene_file};
use crate::vk::Device;

/// The SCENE name that means the embedded default scene.
pub const DEFAULT_SCENE_NAME: &str = "default";

/// Most timed frames per point: 50 is the minimum; more than this is a typo.
pub const MAX_FRAMES: u32 = 100_000;
/// Most reference samples per pixel.
pub const MAX_SPP: u32 = 65_536;

/// A scene to bench, with the name its output files carry.
#[derive(Clone, Debug)]
pub struct BenchScene {
    /// File stem (or `default`), restricted to `[A-Za-z0-9._-]`.
    pub name: String,
    pub scene: Scene,
    /// FNV-1a of the scene file's text: a changed scene invalidates its cached reference.
    /// (Files the scene names are not hashed; the bench scenes use primitives only.)
    pub fingerprint: u64,
}

/// Load a SCENE argument: `default` is the embedded default scene, anything else a TOML file.
pub fn load_bench_scene(arg: &str) -> anyhow::Result<BenchScene> {
    if arg == DEFAULT_SCENE_NAME {
        return Ok(BenchScene {
            name: DEFAULT_SCENE_NAME.into(),
            scene: default_scene()?,
            fingerprint: fnv1a(DEFAULT_SCENE_TOML.as_bytes()),
        });
    }
    let path = Path::new(arg);
    // Loading first bounds the file's size before it is read again for the fingerprint.
    let scene = load_scene_file(path)?;
    let text = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let name: String =
        stem.chars().map(|c| if c.is_ascii_alphanumeric() || "._-".contains(c) { c } else { '_' }).collect();
    let name = if name.is_empty() { "scene".into() } else { name };
    Ok(BenchScene { name, scene, fingerprint: fnv1a(&text) })
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// Sweep every scene over `spec`, writing the reference cache, `bench.csv`, `bench.md`,
/// `passes.csv` and `plot-<scene>.png` into `options.out_dir`.
pub fn run_bench(
    device: &Arc<Device>,
    scenes: &[BenchScene],
    spec: &SweepSpec,
    options: &BenchOptions,
) -> anyhow::Result<BenchRun> {
    check_options(scenes, spec, options)?;
    let dir = &options.out_dir;
    std::fs::create_dir_all(dir).with_context(|| format!("creating the output folder {}", dir.display()))?;
    let mut files = Vec::new();

    // All references first: a bad scene or a slow reference shows before any GPU work.
    let mut references = Vec::with_capacity(scenes.len());
    for scene in scenes {
        let (rgba, path) = reference_image(scene, options)?;
        files.push(path);
        references.push(rgba);
    }

    let points = spec.points();
    let total = (scenes.len() * points.len()) as u64;
    let bar = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    // indicatif draws nothing when stderr is not a terminal; print one line per point then.
    let lines = !std::io::stderr().is_terminal();
    let mut results = Vec::with_capacity(total as usize);
    let mut done = 0u64;
    for (scene, reference) in scenes.iter().zip(&references) {
        for point in &points {
            bar.set_message(format!("{} {point}", scene.name));
            let (result, image) = measure_point(device, scene, point, options, reference)
                .with_context(|| format!("scene {}, {point}", scene.name))?;
            done += 1;
            let line = format!(
                "[{done}/{total}] {} {point}: GPU {:.3} ms (p95 {:.3}), shadows {:.3} ms, FLIP {:.5}",
                scene.name, result.gpu_ms.median, result.gpu_ms.p95, result.shadow_ms.median, result.metrics.flip_mean
            );
            if lines {
                eprintln!("{line}");
            } else {
                bar.println(line);
            }
            bar.inc(1);
            if options.save_images {
                let path = dir.join(format!("gpu-{}-{}.png", scene.name, point.slug()));
                write_image(&path, options.width, options.height, &image)?;
                files.push(path);
            }
            results.push(result);
        }
    }
    bar.finish_and_clear();
    mark_pareto(&mut results);

    let run = BenchRun {
        device: format!("{} ({})", device.info.name, device.info.driver),
        options: options.clone(),
        scenes: scenes.iter().map(|s| s.name.clone()).collect(),
        results,
        files,
    };
    let mut written = Vec::new();
    for (name, text) in [
        ("bench.csv", report::csv(&run.results)),
        ("passes.csv", report::passes_csv(&run.results)),
        ("bench.md", report::markdown(&run)),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        written.push(path);
    }
    for scene in &run.scenes {
        let path = dir.join(format!("plot-{scene}.png"));
        let points: Vec<plot::PlotPoint> = run
            .results
            .iter()
            .filter(|r| &r.scene == scene)
            .map(|r| plot::PlotPoint {
                time_ms: r.gpu_ms.median,
                error: r.metrics.flip_mean,
                pareto: r.pareto,
                label: format!(
                    "{} {} S{} {}{}",
                    r.point.resolution,
                    super::sweep::filter_name(r.point.filter),
                    r.samples_used,
                    r.point.bias,
                    r.point.cascades.map_or(String::new(), |n| format!(" C{n}"))
                ),
            })
            .collect();
        let title = format!("{scene}: GPU time vs FLIP ({}x{})", options.width, options.height);
        plot::plot_time_vs_error(&path, &title, &points)?;
        written.push(path);
    }
    let mut run = run;
    run.files.extend(written);
    Ok(run)
}

fn check_options(scenes: &[BenchScene], spec: &SweepSpec, options: &BenchOptions) -> anyhow::Result<()> {
    if scenes.is_empty() {
        bail!("no scenes to bench");
    }
    if spec.is_empty() {
        bail!("the sweep has no points");
    }
    if !(1..=MAX_FRAMES).contains(&options.frames) {
        bail!("--frames {}: must be in 1..={MAX_FRAMES}", options.frames);
    }
    if options.warmup > MAX_FRAMES {
        bail!("--warmup {}: must be at most {MAX_FRAMES}", options.warmup);
    }
    if !(1..=MAX_SPP).contains(&options.spp) {
        bail!("--spp {}: must be in 1..={MAX_SPP}", options.spp);
    }
    if options.width == 0 || options.height == 0 || options.width > 16384 || options.height > 16384 {
        bail!("image size {}×{}: each side must be in 1..=16384", options.width, options.height);
    }
    for (i, a) in scenes.iter().enumerate() {
        if scenes[..i].iter().any(|b| b.name == a.name) {
            bail!("two scenes are named `{}`: their output files (ref-{0}.exr, plot-{0}.png) would collide", a.name);
        }
    }
    Ok(())
}

/// What a cached reference was rendered from; a cached image is reused only if every field
/// matches.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct ReferenceKey {
    scene: String,
    fingerprint: String,
    width: u32,
    height: u32,
    spp: u32,
    light_samples: u32,
    smooth_terminator: bool,
    seed: u64,
}

/// The scene's reference image (RGBA linear), from `ref-<scene>.exr` when its key file
/// `ref-<scene>.json` matches, otherwise rendered (with a progress bar) and cached.
fn reference_image(scene: &BenchScene, options: &BenchOptions) -> anyhow::Result<(Vec<f32>, PathBuf)> {
    let ref_options = reference::Options {
        width: options.width,
        height: options.height,
        spp: options.spp,
        shadows: true,
        progress: true,
        ..Default::default()
    };
    let key = ReferenceKey {
        scene: scene.scene.source.clone(),
        fingerprint: format!("{:016x}", scene.fingerprint),
        width: options.width,
        height: options.height,
        spp: options.spp,
        light_samples: ref_options.light_samples,
        smooth_terminator: ref_options.smooth_terminator,
        seed: ref_options.seed,
    };
    let image_path = options.out_dir.join(format!("ref-{}.exr", scene.name));
    let key_path = options.out_dir.join(format!("ref-{}.json", scene.name));
    if let Some(rgba) = cached_reference(&image_path, &key_path, &key) {
        eprintln!("reference for {}: reusing {}", scene.name, image_path.display());
        return Ok((rgba, image_path));
    }
    eprintln!(
        "reference for {}: rendering {}×{} at {} spp on the CPU",
        scene.name, options.width, options.height, options.spp
    );
    let start = Instant::now();
    let image = reference::render(&scene.scene, &ref_options);
    let rgba = image.to_rgba_f32();
    write_image(&image_path, options.width, options.height, &rgba)?;
    let key_text = serde_json::to_string_pretty(&key).context("encoding the reference key")?;
    std::fs::write(&key_path, key_text).with_context(|| format!("writing {}", key_path.display()))?;
    eprintln!(
        "reference for {}: {:.1} s, written to {}",
        scene.name,
        start.elapsed().as_secs_f64(),
        image_path.display()
    );
    Ok((rgba, image_path))
}

/// The cached image, or `None` when it is missing, stale or unreadable (then it is rendered
/// again and overwritten).
fn cached_reference(image_path: &Path, key_path: &Path, key: &ReferenceKey) -> Option<Vec<f32>> {
    let text = std::fs::read_to_string(key_path).ok()?;
    let cached: ReferenceKey = serde_json::from_str(&text).ok()?;
    if &cached != key {
        return None;
    }
    let (width, height, rgba) = read_image_linear(image_path).ok()?;
    ((width, height) == (key.width, key.height)).then_some(rgba)
}

/// Render one point, compare it with the reference, then time it. Returns the result and the
/// GPU image.
fn measure_point(
    device: &Arc<Device>,
    base: &BenchScene,
    point: &SweepPoint,
    options: &BenchOptions,
    reference: &[f32],
) -> anyhow::Result<(PointResult, Vec<f32>)> {
    let mut scene = base.scene.clone();
    point.apply(&mut scene);
    let mut headless = Headless::new(device, &scene, options.width, options.height, point.samples)?;
    // The sweep measures what each setting costs, shadow passes included: no caching.
    headless.renderer.cache_shadows = false;
    let samples_used = headless.renderer.samples();
    let image = headless.render(&scene, &scene.camera)?;
    let metrics = compare(&image.rgba, reference, image.width, image.height, None)?;

    for _ in 0..options.warmup {
        headless.frame(&scene, &scene.camera)?;
    }
    // Timestamps come back a frame slot later, so a frame may return none; keep submitting until
    // `frames` frames were timed, with a bound for devices that have no timestamps at all.
    let wanted = options.frames as usize;
    let max_submits = wanted * 2 + 8;
    let mut frame_ms = Vec::with_capacity(wanted);
    let mut totals = Vec::with_capacity(wanted);
    let mut shadow_totals = Vec::with_capacity(wanted);
    let mut per_pass: Vec<(&'static str, Vec<f64>)> = Vec::new();
    let mut last = Instant::now();
    let mut submits = 0;
    while totals.len() < wanted && submits < max_submits {
        let (_, times) = headless.frame(&scene, &scene.camera)?;
        submits += 1;
        let now = Instant::now();
        frame_ms.push(now.duration_since(last).as_secs_f64() * 1e3);
        last = now;
        if times.is_empty() {
            continue;
        }
        totals.push(times.iter().map(|t| t.ms).sum::<f64>());
        // The shadow passes are timed per group of layers; a frame without any counts 0 ms.
        shadow_totals.push(times.iter().filter(|t| is_shadow_pass(t.name)).map(|t| t.ms).sum::<f64>());
        for t in &times {
            match per_pass.iter_mut().find(|(name, _)| *name == t.name) {
                Some((_, v)) => v.push(t.ms),
                None => per_pass.push((t.name, vec![t.ms])),
            }
        }
    }
    headless.finish()?;
    if totals.is_empty() {
        log::warn!("{}: no GPU timestamps were read (the device may not support them)", device.info.name);
    }
    let shadow_ms = summarise(&shadow_totals);
    let result = PointResult {
        scene: base.name.clone(),
        point: *point,
        samples_used,
        gpu_ms: summarise(&totals),
        shadow_ms,
        frame_ms: summarise(&frame_ms),
        passes: per_pass.iter().map(|(name, v)| PassTiming { name, ms: summarise(v) }).collect(),
        timed_frames: totals.len(),
        metrics,
        pareto: false,
    };
    Ok((result, image.rgba))
}

/// Mark each scene's Pareto front over (median GPU ms, FLIP mean).
fn mark_pareto(results: &mut [PointResult]) {
    let mut names: Vec<String> = Vec::new();
    for r in results.iter() {
        if !names.contains(&r.scene) {
            names.push(r.scene.clone());
        }
    }
    for name in names {
        let indices: Vec<usize> = (0..results.len()).filter(|&i| results[i].scene == name).collect();
        let coords: Vec<(f64, f64)> =
            indices.iter().map(|&i| (results[i].gpu_ms.median, results[i].metrics.flip_mean)).collect();
        for (&i, on) in indices.iter().zip(pareto_front(&coords)) {
            results[i].pareto = on;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    fn bench_scene_files() -> Vec<PathBuf> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench");
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        files
    }

    fn shadowed_lights(scene: &Scene) -> usize {
        scene.lights.iter().filter(|l| l.cast_shadows).count()
    }

    // Every bench scene must parse and validate, use primitives only (no OBJ files), and stay
    // cheap enough for lavapipe: at most 8 shadowed lights (many-lights: 16 lights, at most 4
    // shadowed). A scene that fails here would stop `ashlight bench` before any work.
    #[test]
    fn bench_scenes_parse_and_validate() {
        let files = bench_scene_files();
        let names: Vec<String> = files.iter().map(|p| p.file_stem().unwrap().to_string_lossy().into_owned()).collect();
        for wanted in ["grazing", "many-lights", "coloured-shadow", "soft-shadow", "large-scale"] {
            assert!(names.iter().any(|n| n == wanted), "assets/scenes/bench/{wanted}.toml is missing: {names:?}");
        }
        for file in &files {
            let bench = load_bench_scene(file.to_str().unwrap()).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            let scene = &bench.scene;
            let text = std::fs::read_to_string(file).unwrap();
            let doc: toml::Table = text.parse().unwrap();
            let objects = doc.get("objects").and_then(|o| o.as_array()).unwrap();
            assert!(objects.iter().all(|o| o.get("model").is_none()), "{}: uses a model file", file.display());
            assert!(!scene.objects.is_empty() && !scene.lights.is_empty(), "{}", file.display());
            assert!(shadowed_lights(scene) >= 1, "{}: no light casts a shadow", file.display());
            if bench.name == "many-lights" {
                assert_eq!(scene.lights.len(), 16, "{}", file.display());
                assert!(shadowed_lights(scene) <= 4, "{}", file.display());
            } else {
                assert!(shadowed_lights(scene) <= 8, "{}", file.display());
            }
        }
        let by_name = |n: &str| {
            load_bench_scene(files.iter().find(|p| p.ends_with(format!("{n}.toml"))).unwrap().to_str().unwrap())
                .unwrap()
                .scene
        };
        // The soft-shadow scene needs area-sized lights; the coloured one two transparent objects.
        assert!(by_name("soft-shadow").lights.iter().any(|l| l.shadow.radius > 0.0));
        let coloured = by_name("coloured-shadow");
        let transparent = coloured.objects.iter().filter(|o| coloured.materials[o.material].is_transparent()).count();
        assert!(transparent >= 2, "coloured-shadow has {transparent} transparent objects");
        assert_eq!(load_bench_scene("default").unwrap().name, "default");
    }

    // The cache must reuse a reference only when everything it was rendered from matches; a
    // stale key (another spp) must force a new render, or the bench would compare against the
    // wrong ground truth.
    #[test]
    fn reference_cache_key() {
        let dir = std::env::temp_dir().join(format!("ashlight-refcache-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut scene = load_bench_scene("default").unwrap();
        // Keep the test cheap: a tiny image of a scene cut down to its ground and one object.
        scene.scene.objects.truncate(2);
        let options = BenchOptions {
            width: 8,
            height: 6,
            frames: 1,
            warmup: 0,
            spp: 1,
            out_dir: dir.clone(),
            save_images: false,
        };
        let (first, path) = reference_image(&scene, &options).unwrap();
        assert_eq!(first.len(), 8 * 6 * 4);
        assert!(path.exists());
        // Overwrite the cached image with black; a reuse returns the black image.
        write_image(&path, 8, 6, &[0.0; 8 * 6 * 4]).unwrap();
        let (reused, _) = reference_image(&scene, &options).unwrap();
        assert!(reused.chunks(4).all(|p| p[..3] == [0.0; 3]), "cached image was not reused");
        let (rerendered, _) = reference_image(&scene, &BenchOptions { spp: 2, ..options.clone() }).unwrap();
        assert!(rerendered.iter().any(|&v| v > 0.0), "a stale cache was reused");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
