//! The stress suite (S20, S23): valid but hostile scenes, each rendered on the GPU and checked for
//! one property, shared by `tests/stress_suite.rs` (one test per case) and `ashlight stress` (all
//! cases, a Markdown report). Every case also requires zero NaN/Inf pixels in every image it
//! renders and no new validation-layer message.
//!
//! A case is a name, the property it targets, a scene builder (the camera is the scene's) and a
//! check on the rendered image that returns the measured figure or what is wrong. A check may
//! render further images (variants, other views) through its [`Probe`], which applies the same
//! NaN and validation checks to each of them.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use crate::render::headless::{Headless, RenderedImage};
use crate::scene::{Camera, Scene};
use crate::vk::{Device, DeviceRequest, Instance, InstanceRequest};

mod builders;
mod cases;
mod long_run;

pub use builders::scaled;
pub use cases::cases;
pub use long_run::{AllocatorBytes, LONG_RUN_SIZES, LongRun, long_run, long_run_scene};

/// One stress case.
pub struct Case {
    pub name: &'static str,
    /// What the case targets, for the report.
    pub property: &'static str,
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    pub scene: fn() -> Result<Scene, String>,
    /// Given the probe (to render more), the scene and its image: the measured figure, or the fault.
    pub check: fn(&mut Probe<'_>, &Scene, &RenderedImage) -> Result<String, String>,
}

/// What one case measured.
#[derive(Clone, Debug)]
pub struct CaseResult {
    pub name: &'static str,
    pub property: &'static str,
    /// Ok(measured figure) or Err(what is wrong).
    pub outcome: Result<String, String>,
    pub seconds: f64,
}

impl CaseResult {
    pub fn passed(&self) -> bool {
        self.outcome.is_ok()
    }
}

/// Renders for a case's check at the case's size, with the NaN and validation checks applied.
pub struct Probe<'a> {
    pub device: &'a Arc<Device>,
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    /// Validation messages seen before the case started.
    messages_before: u32,
}

fn messages(device: &Device) -> u32 {
    let c = device.instance.validation_counts();
    c.errors() + c.warnings()
}

impl Probe<'_> {
    /// `scene` from its own camera at the case's size.
    pub fn render(&mut self, scene: &Scene) -> Result<RenderedImage, String> {
        self.render_with(scene, &scene.camera, self.width, self.height, self.samples)
    }

    pub fn render_with(
        &mut self,
        scene: &Scene,
        camera: &Camera,
        width: u32,
        height: u32,
        samples: u32,
    ) -> Result<RenderedImage, String> {
        let mut headless =
            Headless::new(self.device, scene, width, height, samples).map_err(|e| format!("renderer: {e}"))?;
        let image = headless.render(scene, camera).map_err(|e| format!("render: {e}"))?;
        drop(headless);
        self.clean()?;
        let bad = image.non_finite_count();
        if bad > 0 {
            return Err(format!("{bad} NaN/Inf values in a {width}×{height} image"));
        }
        Ok(image)
    }

    /// Per light in `lights`: (s̃, s̃_t, inside the light's shadow frustum) per pixel, from the
    /// renderer's debug output, at one sample per pixel. One renderer serves every light, so the
    /// shadow maps are rendered once.
    pub fn shadow_fractions(&mut self, scene: &Scene, lights: &[u32]) -> Result<Vec<Vec<[f32; 3]>>, String> {
        self.shadow_fractions_with(scene, lights, crate::render::plan::Skips::ALL)
    }

    /// `shadow_fractions` with the frame plan's `skips`.
    pub fn shadow_fractions_with(
        &mut self,
        scene: &Scene,
        lights: &[u32],
        skips: crate::render::plan::Skips,
    ) -> Result<Vec<Vec<[f32; 3]>>, String> {
        let mut headless =
            Headless::new(self.device, scene, self.width, self.height, 1).map_err(|e| format!("renderer: {e}"))?;
        headless.renderer.set_skips(skips).map_err(|e| format!("skips: {e}"))?;
        let mut out = Vec::with_capacity(lights.len());
        for &light in lights {
            headless.renderer.debug_shadow_fractions = Some(light);
            let image = headless.render(scene, &scene.camera).map_err(|e| format!("render: {e}"))?;
            if image.non_finite_count() > 0 {
                return Err(format!("NaN/Inf in the shadow fractions of light {light}"));
            }
            out.push(image.rgba.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect());
        }
        drop(headless);
        self.clean()?;
        Ok(out)
    }

    /// Err with the first message if the validation layer reported anything since the case began.
    pub fn clean(&self) -> Result<(), String> {
        let now = messages(self.device);
        if now > self.messages_before {
            let first = self.device.instance.validation_counts().first_message().unwrap_or_default();
            return Err(format!("{} validation message(s); first: {first}", now - self.messages_before));
        }
        Ok(())
    }
}

/// Run one case: build, render, check.
pub fn run_case(device: &Arc<Device>, case: &Case) -> CaseResult {
    let start = Instant::now();
    let mut probe = Probe {
        device,
        width: case.width,
        height: case.height,
        samples: case.samples,
        messages_before: messages(device),
    };
    let outcome = (case.scene)().and_then(|scene| {
        let image = probe.render(&scene)?;
        (case.check)(&mut probe, &scene, &image)
    });
    let outcome = outcome.and_then(|figure| probe.clean().map(|()| figure));
    CaseResult { name: case.name, property: case.property, outcome, seconds: start.elapsed().as_secs_f64() }
}

/// The case named `name`.
pub fn case(name: &str) -> Option<Case> {
    cases().into_iter().find(|c| c.name == name)
}

/// A Markdown table of `results`, with a summary line.
pub fn report(device: &str, results: &[CaseResult]) -> String {
    let failed = results.iter().filter(|r| !r.passed()).count();
    let total: f64 = results.iter().map(|r| r.seconds).sum();
    let mut out = String::from("# ashlight stress report\n\n");
    out.push_str(&format!(
        "Device: {device}. Validation layer on. Every case also requires zero NaN/Inf pixels and no validation message.\n\n"
    ));
    out.push_str("| case | property | measured | result | time |\n|---|---|---|---|---|\n");
    let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
    for r in results {
        let (figure, verdict) = match &r.outcome {
            Ok(f) => (f.as_str(), "pass"),
            Err(e) => (e.as_str(), "**FAIL**"),
        };
        out.push_str(&format!(
            "| {} | {} | {} | {verdict} | {:.2} s |\n",
            r.name,
            cell(r.property),
            cell(figure),
            r.seconds
        ));
    }
    out.push_str(&format!(
        "\n{} of {} cases passed, {failed} failed, {total:.1} s in all.\n",
        results.len() - failed,
        results.len()
    ));
    out
}

/// `ashlight stress`: every case on a validated device; prints the report and writes it to
/// `output`. Ok(false) when a case failed.
pub fn command(device_index: Option<usize>, output: Option<&Path>) -> anyhow::Result<bool> {
    if let Some(dir) = output.and_then(Path::parent).filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        anyhow::bail!("{}: the output folder `{}` does not exist", output.unwrap_or(dir).display(), dir.display());
    }
    let instance = Instance::new(&InstanceRequest { validation: true, extensions: Vec::new() })?;
    let device = Device::new(instance, &DeviceRequest { index: device_index, ..Default::default() })?;
    let mut results = Vec::new();
    for case in cases() {
        let r = run_case(&device, &case);
        eprintln!(
            "{:<28} {} ({:.2} s)",
            r.name,
            match &r.outcome {
                Ok(f) => format!("ok: {f}"),
                Err(e) => format!("FAILED: {e}"),
            },
            r.seconds
        );
        results.push(r);
    }
    let text = report(&format!("{} ({})", device.info.name, device.info.driver), &results);
    print!("{text}");
    if let Some(path) = output {
        std::fs::write(path, &text).map_err(|e| anyhow::anyhow!("{}: cannot write the report: {e}", path.display()))?;
    }
    Ok(results.iter().all(CaseResult::passed))
}

// ---------------------------------------------------------------------------------------------
// Scene parts

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};

    use super::builders::*;
    use super::cases::*;
    use super::*;
    use crate::scene::LightKind;

    // If this fails, the report loses a case, marks a failure as a pass, breaks its table on a `|`
    // in a message, or miscounts.
    #[test]
    fn report_lists_every_case_and_counts_failures() {
        let results = [
            CaseResult { name: "a", property: "p", outcome: Ok("1 px".into()), seconds: 0.5 },
            CaseResult { name: "b", property: "q", outcome: Err("max |Δ| 2".into()), seconds: 1.0 },
        ];
        let text = report("dev", &results);
        assert!(text.contains("| a | p | 1 px | pass | 0.50 s |"), "{text}");
        assert!(text.contains("| b | q | max \\|Δ\\| 2 | **FAIL** | 1.00 s |"), "{text}");
        assert!(text.contains("1 of 2 cases passed, 1 failed"), "{text}");
    }

    // If this fails, the degenerate-triangles case no longer adds what it claims: triangles of zero
    // area, or indices into the duplicated vertices, or it indexes out of range.
    #[test]
    fn degenerate_grid_adds_only_zero_area_triangles() {
        let clean = grid(8);
        let mesh = degenerate_grid();
        assert!(mesh.indices.iter().all(|&i| (i as usize) < mesh.positions.len()));
        let area = |t: &[u32]| {
            let [a, b, c] = [0, 1, 2].map(|k| mesh.positions[t[k] as usize]);
            (b - a).cross(c - a).length()
        };
        let tris: Vec<&[u32]> = mesh.indices.chunks_exact(3).collect();
        let (grid_part, extra) = tris.split_at(clean.triangle_count());
        assert!(extra.iter().all(|t| area(t) == 0.0), "an added triangle has area");
        assert!(grid_part.iter().all(|t| area(t) > 0.0));
        assert!(grid_part.iter().step_by(2).all(|t| t.iter().all(|&i| i as usize >= clean.positions.len())));
        assert_eq!(extra.len(), 315);
    }

    // If this fails, uniform scaling no longer keeps the light falloff relative to the scene, so the
    // scale case compares different scenes.
    #[test]
    fn scaled_keeps_attenuation_relative() {
        let scene = ground_scene(vec![lamp(LightKind::Point { position: Vec3::new(1.0, 2.0, 3.0) }, true)]);
        let s = 1e3;
        let big = scaled(&scene, s);
        let [a, b, c] = scene.lights[0].attenuation;
        let [a2, b2, c2] = big.lights[0].attenuation;
        let d = 2.5;
        let rel = |x: f32, y: f32| ((x - y) / y).abs();
        assert!(rel(a2 + b2 * d * s + c2 * (d * s).powi(2), a + b * d + c * d * d) < 1e-5);
        assert_eq!(big.camera.position, scene.camera.position * s);
    }

    // If this fails, `project` disagrees with the camera's convention (y down), and the
    // light-on-surface case looks for the brightest pixel in the wrong place.
    #[test]
    fn project_puts_the_target_at_the_centre_and_up_at_the_top() {
        let camera = Camera::default();
        let centre = project(&camera, 100, 50, camera.target).expect("in front");
        assert!(centre.distance(Vec2::new(50.0, 25.0)) < 1e-3, "{centre}");
        let above = project(&camera, 100, 50, camera.target + Vec3::Y * 0.1).expect("in front");
        assert!(above.y < centre.y);
    }

    // If this fails, a case was renamed to a name the tests cannot find, or two share one.
    #[test]
    fn case_names_are_unique_and_found() {
        let all = cases();
        for c in &all {
            assert!(case(c.name).is_some());
            assert_eq!(all.iter().filter(|d| d.name == c.name).count(), 1, "{}", c.name);
            assert!(c.width <= 128 && c.height <= 128, "{} is larger than 128×128", c.name);
        }
    }
}
