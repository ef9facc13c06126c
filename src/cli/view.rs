//! `ashlight view`: the interactive viewer (and `ashlight` alone where there is a display).

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;

use super::{GpuArgs, ModelArgs, SizeArgs, load, validation_wanted};

#[derive(Args, Debug)]
pub(super) struct ViewArgs {
    /// Scene file (TOML) or a model (OBJ, framed and lit); the embedded default scene when omitted.
    scene: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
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
}

impl ViewArgs {
    /// What `ashlight` without a subcommand opens where there is a display.
    pub(super) fn of_default_scene(size: SizeArgs) -> Self {
        ViewArgs {
            scene: None,
            model: ModelArgs::default(),
            size,
            frames: None,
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
