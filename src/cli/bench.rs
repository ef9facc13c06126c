//! `ashlight bench`: the quality sweep (S19), GPU time against error to the CPU reference.

use std::path::PathBuf;

use clap::Args;

use super::{GpuArgs, check_validation, headless_device, validation_wanted};
use crate::bench::{BenchOptions, SweepSpec};

#[derive(Args, Debug)]
pub(super) struct BenchArgs {
    /// Scene files, or `default` for the embedded default scene (the default).
    #[arg(value_name = "SCENE")]
    scenes: Vec<String>,
    /// AXIS=V1,V2,...: resolution (16..=8192), filter (hard, pcf3, pcf5, pcf7, poisson, pcss),
    /// samples (1, 2, 4, ...), bias (none, low, default, high, or SLOPE:CONSTANT:NORMAL_OFFSET),
    /// cascades (scene, or 1..=8: every directional light's cascade count).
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
}

pub(super) fn run(gpu: &GpuArgs, args: BenchArgs) -> anyhow::Result<()> {
    let spec = SweepSpec::parse(&args.sweep, args.quick)?;
    let names =
        if args.scenes.is_empty() { vec![crate::bench::run::DEFAULT_SCENE_NAME.to_string()] } else { args.scenes };
    let scenes = names.iter().map(|s| crate::bench::load_bench_scene(s)).collect::<anyhow::Result<Vec<_>>>()?;
    if args.frames < 50 {
        eprintln!("note: --frames {} is below the 50 timed frames the benchmark is specified with", args.frames);
    }
    let device = headless_device(gpu)?;
    if validation_wanted(gpu) {
        eprintln!("note: validation is on, so GPU and frame times include its overhead");
    }
    let (width, height) = BenchOptions::default_size(&device);
    let options = BenchOptions {
        width: args.width.unwrap_or(width),
        height: args.height.unwrap_or(height),
        frames: args.frames,
        warmup: args.warmup,
        spp: args.spp,
        out_dir: args.output,
        save_images: args.save_images,
    };
    println!(
        "bench: {} scene(s) × {} point(s) at {}×{} on {}",
        scenes.len(),
        spec.len(),
        options.width,
        options.height,
        device.info.name
    );
    let run = crate::bench::run_bench(&device, &scenes, &spec, &options)?;
    check_validation(&device)?;
    let pareto = run.results.iter().filter(|r| r.pareto).count();
    println!("{} point(s) measured, {pareto} on a Pareto front; wrote:", run.results.len());
    for file in &run.files {
        println!("  {}", file.display());
    }
    Ok(())
}
