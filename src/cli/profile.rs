//! `ashlight profile`: frames headless with frame time, per-pass GPU time, invocation counts and
//! an optional Chrome trace.

use std::path::PathBuf;

use clap::Args;

use super::{GpuArgs, ModelArgs, ShadowArgs, SizeArgs, SkipArgs, check_validation, headless_device, load};

#[derive(Args, Debug)]
pub(super) struct ProfileArgs {
    /// Scene file (TOML) or a model (OBJ, framed and lit); the embedded default scene when omitted.
    scene: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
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
}

pub(super) fn run(gpu: &GpuArgs, args: &ProfileArgs) -> anyhow::Result<()> {
    let mut scene = load(args.scene.as_deref(), &args.model)?;
    args.shadows.apply(&mut scene);
    let device = headless_device(gpu)?;
    let options = crate::profile::ProfileOptions {
        width: args.size.width,
        height: args.size.height,
        samples: args.size.samples,
        warmup: args.warmup,
        frames: args.frames.max(1),
        rerender_shadows: args.rerender_shadows,
        per_layer_shadows: args.per_layer_shadows,
        skips: args.skips.skips(),
        specialise: !args.no_specialise,
    };
    let report = crate::profile::profile(&device, &scene, &options)?;
    print!("{report}");
    if let Some(path) = &args.trace {
        crate::output::write_atomically(path, report.chrome_trace().as_bytes())?;
        println!("wrote {}", path.display());
    }
    check_validation(&device)
}
