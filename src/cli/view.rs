//! `ashlight view`: the interactive viewer (and `ashlight` alone where there is a display).

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;

use super::{GpuArgs, ModelArgs, SizeArgs, load, validation_wanted};
use crate::viewer::bench::CameraPath;

#[derive(Args, Debug)]
pub(super) struct ViewArgs {
    /// Scene file (TOML) or a model (OBJ, framed and lit); the embedded default scene when omitted.
    scene: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    size: SizeArgs,
    /// Benchmark: render N frames back to back, print frame time and per-pass GPU times (median,
    /// p95) in `ashlight profile`'s table, and exit.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    frames: Option<u64>,
    /// With --frames: move the camera along a path instead of by input. `orbit`: once round the
    /// scene box's centre over the N frames, at the scene camera's height and distance.
    #[arg(long, value_name = "PATH", requires = "frames", value_parser = parse_camera_path)]
    camera_path: Option<CameraPath>,
    /// Write the last frame to this PNG on exit (rendered again headless, at the window's size).
    #[arg(long, value_name = "FILE")]
    screenshot: Option<PathBuf>,
    /// Change the window size every K frames (swapchain recreation stress test).
    #[arg(long, value_name = "K")]
    resize_every: Option<u64>,
    /// Render continuously instead of only when something changed (for profiling).
    #[arg(long)]
    continuous: bool,
    /// Start showing depth layer N of the shadow-map array (white = near the light), as key M does.
    #[arg(long, value_name = "N")]
    shadow_layer: Option<u32>,
}

impl ViewArgs {
    /// What `ashlight` without a subcommand opens where there is a display.
    pub(super) fn of_default_scene(size: SizeArgs) -> Self {
        ViewArgs {
            scene: None,
            model: ModelArgs::default(),
            size,
            frames: None,
            camera_path: None,
            screenshot: None,
            resize_every: None,
            continuous: false,
            shadow_layer: None,
        }
    }
}

pub(super) fn run(gpu: &GpuArgs, args: &ViewArgs) -> anyhow::Result<()> {
    if !crate::viewer::display_available() {
        bail!("no display: neither DISPLAY nor WAYLAND_DISPLAY is set (use `ashlight render` without a window)");
    }
    if let Some(path) = &args.screenshot {
        // Fail on a bad name or a missing folder before a window opens.
        crate::output::OutputFormat::from_path(path)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
            && !dir.is_dir()
        {
            bail!("--screenshot {}: the folder `{}` does not exist", path.display(), dir.display());
        }
    }
    let scene = load(args.scene.as_deref(), &args.model)?;
    let stats = crate::viewer::run(
        scene,
        crate::viewer::ViewerOptions {
            width: args.size.width,
            height: args.size.height,
            samples: args.size.samples,
            validation: validation_wanted(gpu),
            device_index: gpu.device,
            max_frames: args.frames,
            resize_every: args.resize_every,
            continuous: args.continuous,
            shadow_layer: args.shadow_layer,
            camera_path: args.camera_path,
            screenshot: args.screenshot.clone(),
        },
    )?;
    if let Some(report) = &stats.benchmark {
        print!("{report}");
    }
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

fn parse_camera_path(name: &str) -> Result<CameraPath, String> {
    match name {
        "orbit" => Ok(CameraPath::Orbit),
        _ => Err(format!("unknown camera path `{name}` (orbit)")),
    }
}
