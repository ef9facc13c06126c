//! The command line: parse, dispatch, print errors. Everything else lives in the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::bail;
use clap::{Args, Parser, Subcommand};

use ashlight::render::headless::Headless;
use ashlight::scene::Scene;
use ashlight::scene::description::{default_scene, load_scene_file};
use ashlight::vk::{Device, DeviceRequest, Instance, InstanceRequest};

#[derive(Parser, Debug)]
#[command(
    name = "ashlight",
    version,
    about = "A Vulkan renderer: many lights, shadows for every light, measured against a CPU ground truth"
)]
struct Cli {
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

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a scene without a window to a PNG (sRGB, 8 bit) or OpenEXR (linear float) file.
    Render {
        /// Scene file (TOML); the embedded default scene when omitted.
        scene: Option<PathBuf>,
        /// Output file: .png or .exr.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        size: SizeArgs,
        /// Write depth layer N of the shadow-map array instead of the image (white = near the light).
        #[arg(long, value_name = "LAYER")]
        debug_shadow: Option<u32>,
    },
    /// Open the interactive viewer.
    View {
        scene: Option<PathBuf>,
        #[command(flatten)]
        size: SizeArgs,
        /// Exit after N presented frames.
        #[arg(long, value_name = "N")]
        frames: Option<u64>,
        /// Change the window size every K frames (swapchain recreation stress test).
        #[arg(long, value_name = "K")]
        resize_every: Option<u64>,
    },
    /// List Vulkan devices and the limits the renderer relies on.
    Info,
    /// Print the per-frame plan for a scene (what is drawn, in which order).
    Plan { scene: Option<PathBuf> },
    /// Render frames headless and print frame time and per-pass GPU time (median, p95).
    Profile {
        scene: Option<PathBuf>,
        #[command(flatten)]
        size: SizeArgs,
        #[arg(long, default_value_t = 200)]
        frames: u32,
        #[arg(long, default_value_t = 30)]
        warmup: u32,
    },
}

fn load(scene: Option<&Path>) -> anyhow::Result<Scene> {
    Ok(match scene {
        Some(path) => load_scene_file(path)?,
        None => default_scene()?,
    })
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

fn render(
    args: &GpuArgs,
    scene: Option<&Path>,
    output: &Path,
    size: &SizeArgs,
    debug_shadow: Option<u32>,
) -> anyhow::Result<()> {
    // Fail on a bad output name, or a folder that is not there, before any work is done.
    ashlight::output::OutputFormat::from_path(output)?;
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        bail!("{}: the output folder `{}` does not exist", output.display(), dir.display());
    }
    let scene = load(scene)?;
    let device = headless_device(args)?;
    let mut headless = Headless::new(&device, &scene, size.width, size.height, size.samples)?;
    let image = headless.render(&scene, &scene.camera)?;
    if let Some(layer) = debug_shadow {
        let layers = headless.renderer.shadow_plan().map_or(0, |p| p.depth_layers());
        let Some((side, depth)) = headless.renderer.read_shadow_layer(layer)? else {
            bail!("--debug-shadow {layer}: the scene has {layers} shadow layer(s) (`ashlight plan` lists them)");
        };
        // Reversed depth is tiny far from the light; show linear distance instead:
        // white at the light, black at the far plane (and where nothing was drawn).
        let plan = headless.renderer.shadow_plan().cloned().unwrap_or_default();
        let opaque = plan.layers.len() as u32;
        let view_layer = if layer < opaque {
            layer as usize
        } else {
            plan.layers.iter().position(|l| l.transparent == Some(layer - opaque)).unwrap_or(0)
        };
        let (near, far, perspective) = plan.layers.get(view_layer).map_or((0.0, 1.0, false), |l| {
            (
                l.view.near,
                l.view.far,
                matches!(l.view.projection, ashlight::render::light_views::Projection::Perspective { .. }),
            )
        });
        let rgba: Vec<f32> = depth
            .iter()
            .flat_map(|&z| {
                let distance = if perspective {
                    near * far / (z * (far - near) + near).max(1e-30)
                } else {
                    far - z * (far - near)
                };
                let v = (1.0 - distance / far).clamp(0.0, 1.0);
                [v, v, v, 1.0]
            })
            .collect();
        ashlight::output::write_image(output, side, side, &rgba)?;
        check_validation(&device)?;
        println!("wrote shadow layer {layer} of {layers} ({side}×{side}) to {}", output.display());
        return Ok(());
    }
    let bad = image.non_finite_count();
    if bad > 0 {
        bail!("{bad} non-finite values in the rendered image (a renderer bug); nothing written");
    }
    // The error names the output file itself.
    ashlight::output::write_image(output, image.width, image.height, &image.rgba)?;
    check_validation(&device)?;
    println!(
        "wrote {} ({}×{}, {} from {})",
        output.display(),
        image.width,
        image.height,
        device.info.name,
        scene.source
    );
    Ok(())
}

fn view(
    args: &GpuArgs,
    scene: Option<&Path>,
    size: &SizeArgs,
    frames: Option<u64>,
    resize_every: Option<u64>,
) -> anyhow::Result<()> {
    if !ashlight::viewer::display_available() {
        bail!("no display: neither DISPLAY nor WAYLAND_DISPLAY is set (use `ashlight render` without a window)");
    }
    let scene = load(scene)?;
    let stats = ashlight::viewer::run(
        scene,
        ashlight::viewer::ViewerOptions {
            width: size.width,
            height: size.height,
            samples: size.samples,
            validation: validation_wanted(args),
            device_index: args.device,
            max_frames: frames,
            resize_every,
        },
    )?;
    println!("viewer: {} frames, {} swapchain recreations", stats.frames, stats.swapchain_recreations);
    if stats.validation_errors + stats.validation_warnings > 0 {
        bail!(
            "the validation layer reported {} error(s) and {} warning(s)",
            stats.validation_errors,
            stats.validation_warnings
        );
    }
    Ok(())
}

fn info(args: &GpuArgs) -> anyhow::Result<()> {
    let instance = Instance::new(&InstanceRequest { validation: validation_wanted(args), extensions: Vec::new() })?;
    let devices = ashlight::vk::device::enumerate(&instance)?;
    if devices.is_empty() {
        bail!("the Vulkan loader lists no devices");
    }
    for (i, (_, d)) in devices.iter().enumerate() {
        let v = d.api_version;
        println!("device {i}: {} ({})", d.name, d.type_name());
        println!("  driver:                 {}", d.driver);
        println!(
            "  Vulkan:                 {}.{}.{}",
            ash::vk::api_version_major(v),
            ash::vk::api_version_minor(v),
            ash::vk::api_version_patch(v)
        );
        let samples: Vec<String> = [1u32, 2, 4, 8, 16, 32, 64]
            .into_iter()
            .filter(|&n| d.sample_counts.contains(ash::vk::SampleCountFlags::from_raw(n)))
            .map(|n| n.to_string())
            .collect();
        println!("  MSAA (colour & depth):  {}", samples.join(", "));
        println!("  max image array layers: {}", d.max_image_array_layers);
        println!("  max 2D image side:      {}", d.max_image_dimension_2d);
        println!("  max push constants:     {} bytes", d.max_push_constants_size);
        println!("  max storage buffer:     {} bytes", d.max_storage_buffer_range);
        println!(
            "  timestamps:             {} valid bits, {} ns per tick",
            d.timestamp_valid_bits, d.timestamp_period_ns
        );
        println!("  pipeline statistics:    {}", d.pipeline_statistics);
        println!("  depth bias clamp:       {}", d.depth_bias_clamp);
    }
    Ok(())
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let gpu = &cli.gpu;
    match cli.command {
        Some(Command::Render { scene, output, size, debug_shadow }) => {
            render(gpu, scene.as_deref(), &output, &size, debug_shadow)
        }
        Some(Command::View { scene, size, frames, resize_every }) => {
            view(gpu, scene.as_deref(), &size, frames, resize_every)
        }
        Some(Command::Info) => info(gpu),
        Some(Command::Plan { scene }) => {
            let scene = load(scene.as_deref())?;
            println!("{}", ashlight::render::plan::FramePlan::new(&scene, scene.camera.position));
            print!("{}", ashlight::render::shadow::plan(&scene));
            Ok(())
        }
        Some(Command::Profile { scene, size, frames, warmup }) => {
            let scene = load(scene.as_deref())?;
            let device = headless_device(gpu)?;
            let options = ashlight::profile::ProfileOptions {
                width: size.width,
                height: size.height,
                samples: size.samples,
                warmup,
                frames: frames.max(1),
            };
            let report = ashlight::profile::profile(&device, &scene, &options)?;
            print!("{report}");
            check_validation(&device)
        }
        None => {
            let size = SizeArgs { width: 1280, height: 720, samples: 4 };
            if ashlight::viewer::display_available() {
                view(gpu, None, &size, None, None)
            } else {
                println!(
                    "no display found (DISPLAY and WAYLAND_DISPLAY are unset): rendering the default scene headless"
                );
                render(gpu, None, Path::new("ashlight.png"), &size, None)
            }
        }
    }
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_message(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by `: `, leaving out a cause whose text the message already
/// ends with: errors such as `OutputError::Io` print their source themselves, and `{:#}` would
/// repeat it.
fn error_message(e: &anyhow::Error) -> String {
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
