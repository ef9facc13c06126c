//! Frame timing of a scene rendered headless: wall-clock frame times with frames in flight (the
//! throughput a viewer would see), per-pass GPU times from timestamp queries, shader invocation
//! counts from pipeline-statistics queries and the overdraw factor they give (S22). Printed as a
//! table by `ashlight profile` (and the same table by the viewer's benchmark mode), written as a
//! Chrome trace with `--trace`, recorded in docs/PERF.md.

use std::fmt;
use std::sync::Arc;
use std::time::Instant;

use crate::render::headless::Headless;
use crate::render::plan::Skips;
use crate::render::shadow::is_shadow_pass;
use crate::scene::Scene;
use crate::vk::frame::FRAMES_IN_FLIGHT;
use crate::vk::query::PassTime;
use crate::vk::{Device, Result};

#[derive(Clone, Debug)]
pub struct ProfileOptions {
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    pub warmup: u32,
    pub frames: u32,
    /// Re-render the shadow maps every frame (what a scene with moving lights or casters costs).
    pub rerender_shadows: bool,
    /// Render shadow layers one pass per layer even where the layered pass is supported.
    pub per_layer_shadows: bool,
    /// The plan's work-skipping decisions.
    pub skips: Skips,
    /// Specialise the lit pipelines for the scene's light kinds and shadow filters (the default);
    /// false keeps every shader path, to measure what specialising saves.
    pub specialise: bool,
}

impl Default for ProfileOptions {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            samples: 4,
            warmup: 30,
            frames: 200,
            rerender_shadows: false,
            per_layer_shadows: false,
            skips: Skips::ALL,
            specialise: true,
        }
    }
}

/// A span on the trace's timeline, µs from the start of the measured frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Scope {
    pub name: String,
    pub start_us: f64,
    pub duration_us: f64,
}

/// Median and 95th percentile of a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    pub median: f64,
    pub p95: f64,
}

pub fn summarise(values: &[f64]) -> Summary {
    if values.is_empty() {
        return Summary { median: f64::NAN, p95: f64::NAN };
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    Summary { median: at(0.5), p95: at(0.95) }
}

#[derive(Clone, Debug)]
pub struct ProfileReport {
    pub device: String,
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    /// Wall-clock time between consecutive frame submissions, ms.
    pub frame_ms: Vec<f64>,
    /// GPU time per pass per frame, ms, in pass order. The shadow passes are timed per group
    /// (`render::shadow::SHADOW_GROUPS`).
    pub passes: Vec<(&'static str, Vec<f64>)>,
    /// Per frame that rendered shadow layers: the sum of its shadow groups, ms.
    pub shadow_total_ms: Vec<f64>,
    /// Fragment-shader invocations per pass per frame (empty without pipeline statistics).
    pub fragment_invocations: Vec<(&'static str, Vec<u64>)>,
    /// Vertex-shader invocations per pass per frame.
    pub vertex_invocations: Vec<(&'static str, Vec<u64>)>,
    /// Pixels covered by opaque surfaces (fractional at MSAA edges), from one coverage frame.
    pub covered_pixels: f64,
    /// CPU scopes (per frame: wait for the slot, plan, record, submit) and GPU scopes (one per pass).
    pub cpu_scopes: Vec<Scope>,
    /// Per CPU phase of a frame (`CpuPhases`: wait, plan, clusters, record, submit), its time per measured
    /// frame, ms.
    pub cpu_phases: Vec<(&'static str, Vec<f64>)>,
    pub gpu_scopes: Vec<Scope>,
    /// The last measured frame's opaque receivers per tier (`render/receivers.rs`, `Tier::ALL`'s
    /// order) and whether they were tested (not each at its lights' highest tier, there being
    /// too many tests); `None` where the tiers were not decided.
    pub tiers: Option<([usize; 3], bool)>,
    pub start_up: StartUp,
}

/// What the renderer cost before and between the measured frames: its creation's wall time and
/// the pipelines built in it and over the frames (the lit shader's lower tiers and light slots
/// are built as draws first need them), with their `vkCreate*Pipelines` time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StartUp {
    pub renderer_ms: f64,
    pub pipelines_at_creation: (u64, f64),
    pub pipelines_in_frames: (u64, f64),
}

/// Append `value` to the series called `name`, creating it in order of first appearance (a cached
/// pass, such as the shadows, is absent from later frames).
fn push_series<T>(series: &mut Vec<(&'static str, Vec<T>)>, name: &'static str, value: T) {
    match series.iter_mut().find(|p| p.0 == name) {
        Some(p) => p.1.push(value),
        None => series.push((name, vec![value])),
    }
}

/// One frame's pass times added to the per-pass series, and its shadow groups' sum (where it
/// rendered shadow layers) to `shadow_total_ms`: the series `write_timing_table` prints.
pub fn add_pass_times(passes: &mut Vec<(&'static str, Vec<f64>)>, shadow_total_ms: &mut Vec<f64>, times: &[PassTime]) {
    for t in times {
        push_series(passes, t.name, t.ms);
    }
    let shadows: Vec<f64> = times.iter().filter(|t| is_shadow_pass(t.name)).map(|t| t.ms).collect();
    if !shadows.is_empty() {
        shadow_total_ms.push(shadows.iter().sum());
    }
}

pub fn profile(device: &Arc<Device>, scene: &Scene, options: &ProfileOptions) -> Result<ProfileReport> {
    let builds = || device.pipeline_builds.total();
    let before = builds();
    let created = Instant::now();
    let mut headless = Headless::new(device, scene, options.width, options.height, options.samples)?;
    let renderer_ms = created.elapsed().as_secs_f64() * 1e3;
    let at_creation = builds();
    headless.renderer.cache_shadows = !options.rerender_shadows;
    headless.renderer.set_skips(options.skips)?;
    if options.per_layer_shadows {
        headless.renderer.set_layered_shadows(false);
    }
    headless.renderer.set_specialised(options.specialise)?;
    for _ in 0..options.warmup {
        headless.frame(scene, &scene.camera)?;
    }
    let mut frame_ms = Vec::with_capacity(options.frames as usize);
    let mut passes: Vec<(&'static str, Vec<f64>)> = Vec::new();
    let mut shadow_total_ms = Vec::new();
    let mut fragment_invocations: Vec<(&'static str, Vec<u64>)> = Vec::new();
    let mut vertex_invocations: Vec<(&'static str, Vec<u64>)> = Vec::new();
    let mut cpu_scopes = Vec::new();
    let mut cpu_phases: Vec<(&'static str, Vec<f64>)> = Vec::new();
    // Per measured frame: when its submission ended on the CPU (µs), and its GPU pass times,
    // which arrive FRAMES_IN_FLIGHT frames later (read without stalling).
    let mut submitted_us: Vec<f64> = Vec::new();
    let mut gpu_frames = Vec::new();
    let origin = Instant::now();
    let mut last = origin;
    for frame in 0..options.frames as usize {
        let (_, times) = headless.frame(scene, &scene.camera)?;
        let now = Instant::now();
        frame_ms.push(now.duration_since(last).as_secs_f64() * 1e3);
        let start_us = last.duration_since(origin).as_secs_f64() * 1e6;
        let end_us = now.duration_since(origin).as_secs_f64() * 1e6;
        // The frame's phases laid end to end from its start (the loop's own time is after them).
        let mut at = start_us;
        for (name, ms) in headless.last_cpu.named() {
            cpu_scopes.push(Scope { name: format!("frame {frame}: {name}"), start_us: at, duration_us: ms * 1e3 });
            at += ms * 1e3;
            push_series(&mut cpu_phases, name, ms);
        }
        submitted_us.push(end_us);
        last = now;
        add_pass_times(&mut passes, &mut shadow_total_ms, &times);
        for s in headless.last_stats() {
            push_series(&mut fragment_invocations, s.name, s.fragment_invocations);
            push_series(&mut vertex_invocations, s.name, s.vertex_invocations);
        }
        // Times read at measured frame `frame` belong to frame `frame - FRAMES_IN_FLIGHT`.
        if let Some(of) = frame.checked_sub(FRAMES_IN_FLIGHT).filter(|_| !times.is_empty()) {
            gpu_frames.push((of, times));
        }
    }
    headless.finish()?;
    let after_frames = builds();
    let start_up = StartUp {
        renderer_ms,
        pipelines_at_creation: (at_creation.0 - before.0, at_creation.1 - before.1),
        pipelines_in_frames: (after_frames.0 - at_creation.0, after_frames.1 - at_creation.1),
    };
    let gpu_scopes = gpu_timeline(&gpu_frames, &submitted_us);
    let tiers = headless.renderer.last_tier_counts();

    // One frame that writes coverage instead of colour: the area the opaque pass must shade once.
    headless.renderer.debug_coverage = true;
    let coverage = headless.render(scene, &scene.camera)?;
    headless.renderer.debug_coverage = false;
    let covered_pixels = coverage.rgba.chunks_exact(4).map(|p| f64::from(p[0])).sum();
    headless.finish()?;
    Ok(ProfileReport {
        device: format!("{} ({})", device.info.name, device.info.driver),
        width: options.width,
        height: options.height,
        samples: headless.renderer.samples(),
        frame_ms,
        passes,
        shadow_total_ms,
        fragment_invocations,
        vertex_invocations,
        covered_pixels,
        cpu_scopes,
        cpu_phases,
        gpu_scopes,
        tiers,
        start_up,
    })
}

/// GPU pass scopes on the CPU's timeline. Both clocks run at the same rate, so one offset maps GPU
/// time to CPU time; it is the smallest that starts no frame's GPU work before that frame was
/// submitted (the GPU may start later, never earlier).
fn gpu_timeline(frames: &[(usize, Vec<PassTime>)], submitted_us: &[f64]) -> Vec<Scope> {
    let offset = frames
        .iter()
        .filter_map(|(of, times)| Some(submitted_us.get(*of)? - times.first()?.start_ms * 1e3))
        .fold(f64::NEG_INFINITY, f64::max);
    if !offset.is_finite() {
        return Vec::new();
    }
    frames
        .iter()
        .flat_map(|(of, times)| {
            times.iter().map(move |t| Scope {
                name: format!("{} (frame {of})", t.name),
                start_us: t.start_ms * 1e3 + offset,
                duration_us: t.ms * 1e3,
            })
        })
        .collect()
}

/// The shadow budget's re-decisions during a run (`Renderer::shadow_swap_ms`): how many, how many
/// of them needed new shadow resources (`rebuilds`), and how long each took on the CPU. Empty where the budget never changed its choice.
pub fn swap_line(swap_ms: &[f64], rebuilds: u32) -> String {
    if swap_ms.is_empty() {
        return String::new();
    }
    let s = summarise(swap_ms);
    let max = swap_ms.iter().copied().fold(0.0, f64::max);
    format!(
        "shadow budget: {} re-decision(s) as the camera moved ({} in place, {rebuilds} with new shadow resources), \
         each median {:.1} ms, max {max:.1} ms\n",
        swap_ms.len(),
        swap_ms.len() as u32 - rebuilds.min(swap_ms.len() as u32),
        s.median
    )
}

/// The frame-time line and the per-pass GPU table (median, p95, and the shadow groups' per-frame
/// sum after the last of them), as `ashlight profile` prints them; the viewer's benchmark mode
/// (`view --frames N`) prints the same.
pub fn write_timing_table(
    f: &mut impl fmt::Write,
    frame_ms: &[f64],
    passes: &[(&'static str, Vec<f64>)],
    shadow_total_ms: &[f64],
) -> fmt::Result {
    let frame = summarise(frame_ms);
    writeln!(
        f,
        "frame time: median {:.3} ms ({:.1} fps), p95 {:.3} ms ({:.1} fps)",
        frame.median,
        1e3 / frame.median,
        frame.p95,
        1e3 / frame.p95
    )?;
    writeln!(f, "| pass | median ms | p95 ms |")?;
    writeln!(f, "|---|---:|---:|")?;
    let mut total_written = false;
    for (i, (name, values)) in passes.iter().enumerate() {
        let s = summarise(values);
        writeln!(f, "| {name} | {:.3} | {:.3} |", s.median, s.p95)?;
        // After the last shadow group: their sum per frame (medians do not add up).
        let next_is_shadow = passes.get(i + 1).is_some_and(|p| is_shadow_pass(p.0));
        if is_shadow_pass(name) && !next_is_shadow && !total_written && !shadow_total_ms.is_empty() {
            let t = summarise(shadow_total_ms);
            writeln!(f, "| shadows (total) | {:.3} | {:.3} |", t.median, t.p95)?;
            total_written = true;
        }
    }
    Ok(())
}

impl fmt::Display for ProfileReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "device: {}", self.device)?;
        writeln!(f, "{}×{}, {} samples, {} frames", self.width, self.height, self.samples, self.frame_ms.len())?;
        write_timing_table(f, &self.frame_ms, &self.passes, &self.shadow_total_ms)?;
        let StartUp { renderer_ms, pipelines_at_creation: (n, n_ms), pipelines_in_frames: (m, m_ms) } = self.start_up;
        writeln!(
            f,
            "start-up: renderer created in {renderer_ms:.1} ms, {n} pipelines built in it ({n_ms:.1} ms); \
             {m} built over the warm-up and measured frames ({m_ms:.1} ms)"
        )?;
        if !self.cpu_phases.is_empty() {
            writeln!(f, "| CPU | median ms | p95 ms |")?;
            writeln!(f, "|---|---:|---:|")?;
            for (name, values) in &self.cpu_phases {
                let s = summarise(values);
                writeln!(f, "| {name} | {:.3} | {:.3} |", s.median, s.p95)?;
            }
        }
        match self.tiers {
            Some(([u, o, t], true)) => writeln!(
                f,
                "receiver tiers (opaque receivers): {u} unshadowed, {o} opaque shadows only, {t} every shadow feature"
            )?,
            Some(([u, o, t], false)) => writeln!(
                f,
                "receiver tiers: not tested (too many tests), each at its lights' highest: {u} unshadowed, {o} opaque shadows only, {t} every shadow feature"
            )?,
            None => writeln!(f, "receiver tiers: not decided (every opaque draw has every shadow feature)")?,
        }
        if self.fragment_invocations.is_empty() {
            return writeln!(f, "shader invocations: no pipeline-statistics queries on this device");
        }
        writeln!(f, "| pass | vertex invocations | fragment invocations |")?;
        writeln!(f, "|---|---:|---:|")?;
        for ((name, fragment), (_, vertex)) in self.fragment_invocations.iter().zip(&self.vertex_invocations) {
            writeln!(f, "| {name} | {} | {} |", median_count(vertex), median_count(fragment))?;
        }
        match self.overdraw() {
            Some(o) => writeln!(
                f,
                "overdraw (opaque): {o:.3} fragment invocations per covered pixel ({:.0} pixels covered, \
                 {:.3} per covered sample)",
                self.covered_pixels,
                o / f64::from(self.samples)
            ),
            None => writeln!(f, "overdraw (opaque): nothing covered"),
        }
    }
}

fn median_count(values: &[u64]) -> u64 {
    let mut v = values.to_vec();
    v.sort_unstable();
    v.get(v.len() / 2).copied().unwrap_or(0)
}

impl ProfileReport {
    /// Median opaque-pass fragment invocations per pixel covered by opaque surfaces: 1 when every
    /// covered pixel is shaded once (MSAA shades per pixel, not per sample).
    pub fn overdraw(&self) -> Option<f64> {
        let opaque = self.fragment_invocations.iter().find(|p| p.0 == "opaque")?;
        (self.covered_pixels > 0.0).then(|| median_count(&opaque.1) as f64 / self.covered_pixels)
    }

    /// The run as a Chrome trace (JSON "Trace Event Format": chrome://tracing, Perfetto): one
    /// track of CPU frame scopes and one of GPU passes.
    pub fn chrome_trace(&self) -> String {
        let event = |s: &Scope, tid: u32| {
            serde_json::json!({
                "name": s.name, "cat": if tid == 1 { "cpu" } else { "gpu" }, "ph": "X",
                "ts": s.start_us, "dur": s.duration_us, "pid": 1, "tid": tid,
            })
        };
        let meta = |tid: u32, name: &str| serde_json::json!({"name": "thread_name", "ph": "M", "pid": 1, "tid": tid, "args": {"name": name}});
        let mut events = vec![
            serde_json::json!({"name": "process_name", "ph": "M", "pid": 1, "args": {"name": format!("ashlight: {}", self.device)}}),
            meta(1, "CPU"),
            meta(2, "GPU"),
        ];
        events.extend(self.cpu_scopes.iter().map(|s| event(s, 1)));
        events.extend(self.gpu_scopes.iter().map(|s| event(s, 2)));
        serde_json::json!({ "traceEvents": events, "displayTimeUnit": "ms" }).to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, the reported median/p95 would not be what the numbers say.
    #[test]
    fn summary_of_known_values() {
        let v: Vec<f64> = (1..=101).map(f64::from).collect();
        let s = summarise(&v);
        assert_eq!(s.median, 51.0);
        assert_eq!(s.p95, 96.0);
        assert!(summarise(&[]).median.is_nan());
    }

    // If this fails, `ashlight profile` hides the shadow groups' sum (or prints it where it is
    // not the last shadow group's neighbour): the per-frame total follows the last group.
    #[test]
    fn shadow_total_follows_the_groups() {
        let report = ProfileReport {
            device: "test".into(),
            width: 2,
            height: 2,
            samples: 1,
            frame_ms: vec![10.0; 3],
            passes: vec![
                ("shadows: point", vec![1.0, 2.0, 3.0]),
                ("shadows: transmittance", vec![1.0, 1.0, 1.0]),
                ("opaque", vec![4.0, 4.0, 4.0]),
            ],
            shadow_total_ms: vec![2.0, 3.0, 4.0],
            fragment_invocations: Vec::new(),
            vertex_invocations: Vec::new(),
            covered_pixels: 0.0,
            cpu_scopes: Vec::new(),
            cpu_phases: Vec::new(),
            gpu_scopes: Vec::new(),
            tiers: None,
            start_up: StartUp::default(),
        };
        let text = report.to_string();
        let rows: Vec<&str> = text.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| pass")).collect();
        assert_eq!(rows.len(), 4, "{text}");
        assert!(rows[1].starts_with("| shadows: transmittance |"), "{text}");
        assert_eq!(rows[2], "| shadows (total) | 3.000 | 4.000 |", "{text}");
        assert!(rows[3].starts_with("| opaque |"), "{text}");
    }
}
