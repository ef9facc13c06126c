//! The command line: the `clap` types (one argument struct per subcommand, in the subcommand's
//! own file), dispatch, and what every subcommand shares (loading a scene, a headless device,
//! the validation verdict, the error text). `src/main.rs` only parses and prints the error.

mod bench;
mod compare;
mod info;
mod plan;
mod profile;
mod reference;
mod render;
mod stress;
mod view;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::bail;
use clap::{Args, Parser, Subcommand};

use crate::render::plan::Skips;
use crate::scene::description::{default_scene, load_scene_file};
use crate::scene::model_scene::{ModelSceneOptions, is_model_path, load_model_scene};
use crate::scene::{Scene, ShadowFilter};
use crate::vk::{Device, DeviceRequest, Instance, InstanceRequest};

#[derive(Parser, Debug)]
#[command(
    name = "ashlight",
    version,
    about = "A Vulkan renderer: many lights, shadows for every light, measured against a CPU ground truth"
)]
pub struct Cli {
    #[command(flatten)]
    gpu: GpuArgs,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Args, Debug, Clone)]
struct GpuArgs {
    /// Enable the Khronos validation layer (with synchronisation validation); also ASHLIGHT_VALIDATION=1.
    #[arg(long, global = true)]
    validate: bool,
    /// Use physical device N (see `ashlight info`) instead of the best one.
    #[arg(long, global = true, value_name = "N")]
    device: Option<usize>,
}

#[derive(Args, Debug, Clone)]
struct SizeArgs {
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// MSAA samples per pixel (clamped to what the device supports for colour and depth).
    #[arg(long, default_value_t = 4)]
    samples: u32,
}

/// Overrides of the scene's shadow settings, for measuring one setting against another.
#[derive(Args, Debug, Clone, Default)]
struct ShadowArgs {
    /// Shadow filter for every light: hard, pcf3, pcf5, pcf7, poisson, pcss.
    #[arg(long, value_name = "NAME", value_parser = str::parse::<ShadowFilter>)]
    filter: Option<ShadowFilter>,
    /// Side of each shadow-map layer in texels.
    #[arg(long, value_name = "TEXELS", value_parser = clap::value_parser!(u32).range(16..=8192))]
    shadow_resolution: Option<u32>,
    /// Render without shadows (every light's cast_shadows off).
    #[arg(long)]
    no_shadows: bool,
}

impl ShadowArgs {
    fn apply(&self, scene: &mut Scene) {
        if let Some(f) = self.filter {
            scene.shadows.filter = f;
            scene.lights.iter_mut().for_each(|l| l.shadow.filter = None);
        }
        if let Some(r) = self.shadow_resolution {
            scene.shadows.resolution = r;
        }
        if self.no_shadows {
            scene.lights.iter_mut().for_each(|l| l.cast_shadows = false);
        }
    }
}

/// What to do with a model (an OBJ file) given in place of a scene: the scene made for it has a
/// camera framing it, a key and a fill light sized to it, and a ground plane.
#[derive(Args, Debug, Clone, Default)]
struct ModelArgs {
    /// With a model (MODEL.obj): no ground plane under it.
    #[arg(long)]
    no_ground: bool,
    /// With a model: also write the scene made for it to FILE (TOML), to edit from there.
    #[arg(long, value_name = "FILE")]
    save_scene: Option<PathBuf>,
}

/// Work-skipping decisions of the frame plan to switch off, to measure what each saves or to check
/// that it changes nothing (S21).
#[derive(Args, Debug, Clone, Default)]
struct SkipArgs {
    /// Turn one skip off (repeatable): light-culling, light-range, clusters, object-culling,
    /// front-to-back, batching, back-faces, caster-back-faces, idle-planes, shadow-hierarchy, shadowed-transparent,
    /// pcf-taps, facing-away, footprint-samples, transparent-hierarchy, light-slots, receiver-tiers,
    /// layer-clears, welded-casters, all.
    #[arg(long = "skip-off", value_name = "NAME", value_parser = parse_skip)]
    skip_off: Vec<String>,
}

fn parse_skip(name: &str) -> Result<String, String> {
    match Skips::ALL.without(name) {
        Some(_) => Ok(name.to_string()),
        None => Err(format!("unknown skip `{name}` ({}, all)", Skips::NAMES.join(", "))),
    }
}

impl SkipArgs {
    fn skips(&self) -> Skips {
        self.skip_off.iter().fold(Skips::ALL, |s, n| s.without(n).unwrap_or(s))
    }
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a scene without a window to a PNG (sRGB, 8 bit) or OpenEXR (linear float) file.
    Render(render::RenderArgs),
    /// Open the interactive viewer.
    View(view::ViewArgs),
    /// List Vulkan devices and the limits the renderer relies on.
    Info,
    /// Print the per-frame plan for a scene (what is drawn, in which order).
    Plan(plan::PlanArgs),
    /// Render frames headless and print frame time and per-pass GPU time (median, p95).
    Profile(profile::ProfileArgs),
    /// Render the CPU ground truth (f64, exact ray-cast shadows) to an OpenEXR (linear float) or PNG file.
    Reference(reference::ReferenceArgs),
    /// Compare image A with the reference B (PNG or EXR): RMSE, PSNR, FLIP, share over 2/255.
    Compare(compare::CompareArgs),
    /// Sweep shadow quality settings and measure GPU time against error to the CPU reference (S19).
    ///
    /// Writes DIR/bench.csv, DIR/bench.md, DIR/passes.csv, DIR/plot-<scene>.png and caches the
    /// reference as DIR/ref-<scene>.exr. SCENE is a TOML file or `default` (the embedded scene).
    Bench(bench::BenchArgs),
    /// Run the stress suite (S20) with validation on and print a Markdown report; exit 1 if any case fails.
    Stress(stress::StressArgs),
}

/// Run what the command line asked for.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    let gpu = &cli.gpu;
    match cli.command {
        Some(Command::Render(args)) => render::run(gpu, &args),
        Some(Command::View(args)) => view::run(gpu, &args),
        Some(Command::Info) => info::run(gpu),
        Some(Command::Plan(args)) => plan::run(&args),
        Some(Command::Profile(args)) => profile::run(gpu, &args),
        Some(Command::Reference(args)) => reference::run(&args),
        Some(Command::Compare(args)) => compare::run(&args),
        Some(Command::Bench(args)) => bench::run(gpu, args),
        Some(Command::Stress(args)) => stress::run(gpu, &args),
        None => {
            let size = SizeArgs { width: 1280, height: 720, samples: 4 };
            if crate::viewer::display_available() {
                view::run(gpu, &view::ViewArgs::of_default_scene(size))
            } else {
                println!(
                    "no display found (DISPLAY and WAYLAND_DISPLAY are unset): rendering the default scene headless"
                );
                render::run(gpu, &render::RenderArgs::of_default_scene(PathBuf::from("ashlight.png"), size))
            }
        }
    }
}

/// The scene to work on: a scene file, a model (`.obj`: the scene made for it) or the embedded
/// default scene. Loading's warnings go to stderr.
fn load(scene: Option<&Path>, model: &ModelArgs) -> anyhow::Result<Scene> {
    Ok(match scene {
        Some(path) if is_model_path(path) => load_model(path, model)?,
        _ if model.no_ground || model.save_scene.is_some() => {
            bail!("--no-ground and --save-scene apply to a model: give an OBJ file in place of the scene")
        }
        Some(path) => load_scene_file(path)?,
        None => default_scene()?,
    })
}

/// The scene made for the model at `path`, written to `--save-scene` first where asked.
fn load_model(path: &Path, model: &ModelArgs) -> anyhow::Result<Scene> {
    let save = model.save_scene.as_deref();
    if let Some(dir) = save.and_then(Path::parent).filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        bail!("--save-scene {}: the folder `{}` does not exist", save.unwrap_or(dir).display(), dir.display());
    }
    let made = load_model_scene(path, save, &ModelSceneOptions { ground: !model.no_ground })?;
    made.warnings.log();
    if let Some(save) = save {
        crate::output::write_atomically(save, made.text.as_bytes())?;
        println!("wrote the scene made for {} to {}", path.display(), save.display());
    }
    Ok(made.scene)
}

fn validation_wanted(args: &GpuArgs) -> bool {
    args.validate || std::env::var("ASHLIGHT_VALIDATION").is_ok_and(|v| v == "1")
}

fn headless_device(args: &GpuArgs) -> anyhow::Result<Arc<Device>> {
    let instance = Instance::new(&InstanceRequest { validation: validation_wanted(args), extensions: Vec::new() })?;
    Ok(Device::new(instance, &DeviceRequest { index: args.device, ..Default::default() })?)
}

/// Fails when validation is on and reported anything.
fn check_validation(device: &Device) -> anyhow::Result<()> {
    let counts = device.instance.validation_counts();
    if counts.errors() + counts.warnings() > 0 {
        bail!(
            "the validation layer reported {} error(s) and {} warning(s); first: {}",
            counts.errors(),
            counts.warnings(),
            counts.first_message().unwrap_or_default()
        );
    }
    Ok(())
}

/// The error and its causes joined by `: `, leaving out a cause whose text the message already
/// ends with: errors such as `OutputError::Io` print their source themselves, and `{:#}` would
/// repeat it.
pub fn error_message(e: &anyhow::Error) -> String {
    let mut message = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !message.ends_with(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
    }
    message
}
