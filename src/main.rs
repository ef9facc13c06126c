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

/// Overrides of the scene's shadow settings, for measuring one setting against another.
#[derive(Args, Debug, Clone, Default)]
struct ShadowArgs {
    /// Shadow filter for every light: hard, pcf3, pcf5, pcf7, poisson, pcss.
    #[arg(long, value_name = "NAME", value_parser = str::parse::<ashlight::scene::ShadowFilter>)]
    filter: Option<ashlight::scene::ShadowFilter>,
    /// Side of each shadow-map layer in texels.
    #[arg(long, value_name = "TEXELS", value_parser = clap::value_parser!(u32).range(16..=8192))]
    shadow_resolution: Option<u32>,
    /// Render without shadows (every light's cast_shadows off).
    #[arg(long)]
    no_shadows: bool,
}

/// What `render` may change in the scene's settings before rendering.
#[derive(Args, Debug, Clone, Default)]
struct Overrides {
    #[command(flatten)]
    shadows: ShadowArgs,
    #[command(flatten)]
    skips: SkipArgs,
}

/// Work-skipping decisions of the frame plan to switch off, to measure what each saves or to check
/// that it changes nothing (S21).
#[derive(Args, Debug, Clone, Default)]
struct SkipArgs {
    /// Turn one skip off (repeatable): light-culling, light-range, object-culling, front-to-back, all.
    #[arg(long = "skip-off", value_name = "NAME", value_parser = parse_skip)]
    skip_off: Vec<String>,
}

fn parse_skip(name: &str) -> Result<String, String> {
    match ashlight::render::plan::Skips::ALL.without(name) {
        Some(_) => Ok(name.to_string()),
        None => Err(format!("unknown skip `{name}` ({}, all)", ashlight::render::plan::Skips::NAMES.join(", "))),
    }
}

impl SkipArgs {
    fn skips(&self) -> ashlight::render::plan::Skips {
        self.skip_off.iter().fold(ashlight::render::plan::Skips::ALL, |s, n| s.without(n).unwrap_or(s))
    }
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
        /// Write light LIGHT's shadow visibility instead of the image: s̃ in red, s̃_t in green,
        /// inside the shadow frustum in blue; one sample per pixel, no markers (for `compare --shadow`).
        #[arg(long, value_name = "LIGHT", conflicts_with = "debug_shadow")]
        visibility: Option<usize>,
        #[command(flatten)]
        overrides: Overrides,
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
        /// Render continuously instead of only when something changed (for profiling).
        #[arg(long)]
        continuous: bool,
        /// Start showing depth layer N of the shadow-map array (white = near the light), as key M does.
        #[arg(long, value_name = "N")]
        shadow_layer: Option<u32>,
    },
    /// List Vulkan devices and the limits the renderer relies on.
    Info,
    /// Print the per-frame plan for a scene (what is drawn, in which order).
    Plan {
        scene: Option<PathBuf>,
        #[command(flatten)]
        size: SizeArgs,
        #[command(flatten)]
        skips: SkipArgs,
    },
    /// Render frames headless and print frame time and per-pass GPU time (median, p95).
    Profile {
        scene: Option<PathBuf>,
        #[command(flatten)]
        size: SizeArgs,
        #[arg(long, default_value_t = 200)]
        frames: u32,
        #[arg(long, default_value_t = 30)]
        warmup: u32,
        /// Re-render shadow maps every frame instead of once for a static scene.
        #[arg(long)]
        rerender_shadows: bool,
        /// Render shadow layers one pass per layer, not in one layered pass (gl_Layer, the default
        /// where supported when every layer is re-rendered).
        #[arg(long)]
        per_layer_shadows: bool,
        /// Keep every light-kind and filter path of the lit shader instead of specialising it for
        /// the scene's (`ashlight plan` prints the masks), to measure what specialising saves.
        #[arg(long)]
        no_specialise: bool,
        /// Also write a Chrome trace (chrome://tracing, Perfetto) of CPU and GPU scopes.
        #[arg(long, value_name = "FILE")]
        trace: Option<PathBuf>,
        #[command(flatten)]
        shadows: ShadowArgs,
        #[command(flatten)]
        skips: SkipArgs,
    },
    /// Render the CPU ground truth (f64, exact ray-cast shadows) to an OpenEXR (linear float) or PNG file.
    Reference {
        /// Scene file (TOML); the embedded default scene when omitted.
        scene: Option<PathBuf>,
        /// Output file: .exr (linear float, for `compare`) or .png.
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long, default_value_t = 1280)]
        width: u32,
        #[arg(long, default_value_t = 720)]
        height: u32,
        /// Samples per pixel (1 = pixel centre, 4 = the Vulkan MSAA positions, else multi-jittered).
        #[arg(long, default_value_t = 16)]
        spp: u32,
        /// Shadow rays per area light (a light with a `radius`) per shading point.
        #[arg(long, default_value_t = 64)]
        light_samples: u32,
        /// Write light LIGHT's exact visibility at the pixel centres instead of the image: s̃ in
        /// red, tinted by a transparent caster in green, measured (an opaque surface seen
        /// directly) in blue.
        #[arg(long, value_name = "LIGHT")]
        visibility: Option<usize>,
    },
    /// Compare image A with the reference B (PNG or EXR): RMSE, PSNR, FLIP, share over 2/255.
    Compare {
        a: PathBuf,
        /// The reference.
        b: PathBuf,
        /// Write the FLIP heat map here (.png or .exr).
        #[arg(long, value_name = "FILE")]
        diff: Option<PathBuf>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also report the pixels inside and outside this mask (red > 0.5 = inside).
        #[arg(long, value_name = "FILE")]
        mask: Option<PathBuf>,
        /// A is `render --visibility`, B `reference --visibility` output: report the share wrongly
        /// in shadow (acne), wrongly lit (leaking) and the mean penumbra error instead.
        #[arg(long, conflicts_with_all = ["diff", "mask"])]
        shadow: bool,
    },
    /// Sweep shadow quality settings and measure GPU time against error to the CPU reference (S19).
    ///
    /// Writes DIR/bench.csv, DIR/bench.md, DIR/passes.csv, DIR/plot-<scene>.png and caches the
    /// reference as DIR/ref-<scene>.exr. SCENE is a TOML file or `default` (the embedded scene).
    Bench {
        /// Scene files, or `default` for the embedded default scene (the default).
        #[arg(value_name = "SCENE")]
        scenes: Vec<String>,
        /// AXIS=V1,V2,...: resolution (16..=8192), filter (hard, pcf3, pcf5, pcf7, poisson, pcss),
        /// samples (1, 2, 4, ...), bias (none, low, default, high, or SLOPE:CONSTANT:NORMAL_OFFSET).
        /// Repeat for several axes; unnamed axes keep their defaults.
        #[arg(long = "sweep", value_name = "AXIS=VALUES")]
        sweep: Vec<String>,
        /// Small default axes for a CPU Vulkan driver: resolution=512,1024,2048, filter=hard,pcf3,poisson,pcss,
        /// samples=1, bias=default (otherwise 512..4096 × 6 filters × samples 1,4 × biases default,low,high).
        #[arg(long)]
        quick: bool,
        /// Output folder (created if missing).
        #[arg(short, long, value_name = "DIR")]
        output: PathBuf,
        /// Image width [default: 256 on a CPU device such as lavapipe, else 1280].
        #[arg(long)]
        width: Option<u32>,
        /// Image height [default: 256 on a CPU device such as lavapipe, else 720].
        #[arg(long)]
        height: Option<u32>,
        /// Timed frames per point (median and p95 are taken over these).
        #[arg(long, default_value_t = 50)]
        frames: u32,
        /// Untimed frames per point before timing.
        #[arg(long, default_value_t = 10)]
        warmup: u32,
        /// Samples per pixel of the CPU reference.
        #[arg(long, default_value_t = 16)]
        spp: u32,
        /// Also write each point's GPU image as DIR/gpu-<scene>-<point>.png.
        #[arg(long)]
        save_images: bool,
    },
    /// Run the stress suite (S20) with validation on and print a Markdown report; exit 1 if any case fails.
    Stress {
        /// Also write the report to this file.
        #[arg(short, long, value_name = "FILE")]
        output: Option<PathBuf>,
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
    visibility: Option<usize>,
    overrides: &Overrides,
) -> anyhow::Result<()> {
    // Fail on a bad output name, or a folder that is not there, before any work is done.
    ashlight::output::OutputFormat::from_path(output)?;
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        bail!("{}: the output folder `{}` does not exist", output.display(), dir.display());
    }
    let mut scene = load(scene)?;
    overrides.shadows.apply(&mut scene);
    if let Some(light) = visibility {
        ashlight::bench::visibility::check_light(&scene, light)?;
        let device = headless_device(args)?;
        let rgba = ashlight::bench::visibility::gpu_visibility(&device, &scene, size.width, size.height, light)?;
        check_validation(&device)?;
        ashlight::output::write_image(output, size.width, size.height, &rgba)?;
        println!("wrote the GPU visibility of light {light} ({}×{}) to {}", size.width, size.height, output.display());
        return Ok(());
    }
    let device = headless_device(args)?;
    let mut headless = Headless::new(&device, &scene, size.width, size.height, size.samples)?;
    headless.renderer.skips = overrides.skips.skips();
    let image = headless.render(&scene, &scene.camera)?;
    if let Some(layer) = debug_shadow {
        let layers = headless.renderer.shadow_plan().map_or(0, |p| p.depth_layers());
        let Some((side, depth)) = headless.renderer.read_shadow_layer(layer)? else {
            bail!("--debug-shadow {layer}: the scene has {layers} shadow layer(s) (`ashlight plan` lists them)");
        };
        // Reversed depth is tiny far from the light; show linear distance instead:
        // white at the light, black at the far plane (and where nothing was drawn).
        let plan = headless.renderer.shadow_plan().cloned().unwrap_or_default();
        let view = plan.depth_layer_view(layer).map(|l| l.view);
        let rgba: Vec<f32> = depth
            .iter()
            .flat_map(|&z| {
                let v = view.map_or(0.0, |view| (1.0 - view.distance_at_depth(z) / view.far).clamp(0.0, 1.0));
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
    continuous: bool,
    shadow_layer: Option<u32>,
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
            continuous,
            shadow_layer,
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

fn reference(
    scene: Option<&Path>,
    output: &Path,
    width: u32,
    height: u32,
    spp: u32,
    light_samples: u32,
    visibility: Option<usize>,
) -> anyhow::Result<()> {
    // Fail on a bad output name or size before the (long) render.
    ashlight::output::OutputFormat::from_path(output)?;
    // The reference has no device limit, only the renderer's own largest side.
    use ashlight::render::headless::MAX_SIDE;
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        bail!("image size {width}×{height}: each side must be in 1..={MAX_SIDE}");
    }
    if !(1..=ashlight::bench::run::MAX_SPP).contains(&spp) {
        bail!("--spp {spp}: must be in 1..={}", ashlight::bench::run::MAX_SPP);
    }
    if !(1..=4096).contains(&light_samples) {
        bail!("--light-samples {light_samples}: must be in 1..=4096");
    }
    let scene = load(scene)?;
    if let Some(light) = visibility {
        let rgba = ashlight::bench::visibility::reference_visibility(&scene, width, height, light, light_samples)?;
        ashlight::output::write_image(output, width, height, &rgba)?;
        println!("wrote the reference visibility of light {light} ({width}×{height}) to {}", output.display());
        return Ok(());
    }
    let options = ashlight::reference::Options {
        width,
        height,
        spp,
        light_samples,
        shadows: true,
        progress: true,
        ..Default::default()
    };
    let start = std::time::Instant::now();
    let image = ashlight::reference::render(&scene, &options);
    ashlight::output::write_image(output, width, height, &image.to_rgba_f32())?;
    println!(
        "wrote {} ({width}×{height}, {spp} spp, CPU reference of {}, {:.1} s)",
        output.display(),
        scene.source,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let gpu = &cli.gpu;
    match cli.command {
        Some(Command::Render { scene, output, size, debug_shadow, visibility, overrides }) => {
            render(gpu, scene.as_deref(), &output, &size, debug_shadow, visibility, &overrides)
        }
        Some(Command::View { scene, size, frames, resize_every, continuous, shadow_layer }) => {
            view(gpu, scene.as_deref(), &size, frames, resize_every, continuous, shadow_layer)
        }
        Some(Command::Info) => info(gpu),
        Some(Command::Plan { scene, size, skips }) => {
            let scene = load(scene.as_deref())?;
            let aspect = size.width as f32 / size.height.max(1) as f32;
            let bounds = ashlight::render::plan::SceneBounds::new(&scene);
            println!(
                "{}",
                ashlight::render::plan::FramePlan::build(&scene, &scene.camera, aspect, &bounds, skips.skips())
            );
            let shadow_plan = ashlight::render::shadow::plan(&scene);
            println!("{}", ashlight::render::Features::of(&shadow_plan));
            println!("{}", ashlight::render::specialisation::Specialisation::of(&scene, &shadow_plan));
            print!("{shadow_plan}");
            Ok(())
        }
        Some(Command::Profile {
            scene,
            size,
            frames,
            warmup,
            rerender_shadows,
            per_layer_shadows,
            no_specialise,
            trace,
            shadows,
            skips,
        }) => {
            let mut scene = load(scene.as_deref())?;
            shadows.apply(&mut scene);
            let device = headless_device(gpu)?;
            let options = ashlight::profile::ProfileOptions {
                width: size.width,
                height: size.height,
                samples: size.samples,
                warmup,
                frames: frames.max(1),
                rerender_shadows,
                per_layer_shadows,
                skips: skips.skips(),
                specialise: !no_specialise,
            };
            let report = ashlight::profile::profile(&device, &scene, &options)?;
            print!("{report}");
            if let Some(path) = trace {
                ashlight::output::write_atomically(&path, report.chrome_trace().as_bytes())?;
                println!("wrote {}", path.display());
            }
            check_validation(&device)
        }
        Some(Command::Reference { scene, output, width, height, spp, light_samples, visibility }) => {
            reference(scene.as_deref(), &output, width, height, spp, light_samples, visibility)
        }
        Some(Command::Compare { a, b, diff, json, mask, shadow }) => {
            if shadow {
                print!("{}", ashlight::bench::visibility::run_shadow_compare(&a, &b, json)?);
            } else {
                print!("{}", ashlight::bench::run_compare(&a, &b, diff.as_deref(), json, mask.as_deref())?);
            }
            Ok(())
        }
        Some(Command::Bench { scenes, sweep, quick, output, width, height, frames, warmup, spp, save_images }) => {
            let spec = ashlight::bench::SweepSpec::parse(&sweep, quick)?;
            let scenes =
                if scenes.is_empty() { vec![ashlight::bench::run::DEFAULT_SCENE_NAME.to_string()] } else { scenes };
            let scenes =
                scenes.iter().map(|s| ashlight::bench::load_bench_scene(s)).collect::<anyhow::Result<Vec<_>>>()?;
            if frames < 50 {
                eprintln!("note: --frames {frames} is below the 50 timed frames the benchmark is specified with");
            }
            let device = headless_device(gpu)?;
            if validation_wanted(gpu) {
                eprintln!("note: validation is on, so GPU and frame times include its overhead");
            }
            // A CPU driver renders the GPU side on the same cores as the reference: keep it small.
            let cpu = device.info.device_type == ash::vk::PhysicalDeviceType::CPU;
            let options = ashlight::bench::BenchOptions {
                width: width.unwrap_or(if cpu { 256 } else { 1280 }),
                height: height.unwrap_or(if cpu { 256 } else { 720 }),
                frames,
                warmup,
                spp,
                out_dir: output,
                save_images,
            };
            println!(
                "bench: {} scene(s) × {} point(s) at {}×{} on {}",
                scenes.len(),
                spec.len(),
                options.width,
                options.height,
                device.info.name
            );
            let run = ashlight::bench::run_bench(&device, &scenes, &spec, &options)?;
            check_validation(&device)?;
            let pareto = run.results.iter().filter(|r| r.pareto).count();
            println!("{} point(s) measured, {pareto} on a Pareto front; wrote:", run.results.len());
            for file in &run.files {
                println!("  {}", file.display());
            }
            Ok(())
        }
        Some(Command::Stress { output }) => {
            if !ashlight::stress::command(gpu.device, output.as_deref())? {
                bail!("some stress cases failed (see the report)");
            }
            Ok(())
        }
        None => {
            let size = SizeArgs { width: 1280, height: 720, samples: 4 };
            if ashlight::viewer::display_available() {
                view(gpu, None, &size, None, None, false, None)
            } else {
                println!(
                    "no display found (DISPLAY and WAYLAND_DISPLAY are unset): rendering the default scene headless"
                );
                render(gpu, None, Path::new("ashlight.png"), &size, None, None, &Overrides::default())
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
