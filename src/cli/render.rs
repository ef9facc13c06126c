//! `ashlight render`: one frame headless to PNG or EXR, or one shadow layer (`--debug-shadow`),
//! or one light's visibility (`--visibility`).

use std::path::{Path, PathBuf};

use anyhow::bail;
use clap::Args;

use super::{GpuArgs, ModelArgs, ShadowArgs, SizeArgs, SkipArgs, check_validation, headless_device, load};
use crate::render::headless::Headless;

#[derive(Args, Debug)]
pub(super) struct RenderArgs {
    /// Scene file (TOML) or a model (OBJ, framed and lit); the embedded default scene when omitted.
    scene: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
    /// Output file: .png or .exr.
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    size: SizeArgs,
    /// Write depth layer N of the shadow-map array instead of the image (white = near the light).
    #[arg(long, value_name = "LAYER")]
    debug_shadow: Option<u32>,
    /// With --debug-shadow: write level LEVEL of that layer's min/max hierarchy instead, the
    /// farthest stored depth of each block on the left, the nearest on the right (white = near).
    #[arg(long, value_name = "LEVEL", requires = "debug_shadow")]
    debug_hierarchy: Option<u32>,
    /// Write light LIGHT's shadow visibility instead of the image: s̃ in red, s̃_t in green,
    /// inside the shadow frustum in blue; one sample per pixel, no markers (for `compare --shadow`).
    #[arg(long, value_name = "LIGHT", conflicts_with = "debug_shadow")]
    visibility: Option<usize>,
    /// Write a heat map of the lights each pixel visits (its light cluster's list: blue 0, green
    /// 8, red 16 or more) instead of the image, and print their mean and maximum.
    #[arg(long, conflicts_with_all = ["debug_shadow", "visibility"])]
    debug_clusters: bool,
    /// Write the shadow cascade each pixel reads of the first cascaded directional light instead
    /// of the image: red, green, blue, yellow, magenta, cyan, white, grey for cascades 0 to 7,
    /// darker in shadow; black where no cascade applies.
    #[arg(long, conflicts_with_all = ["debug_shadow", "visibility", "debug_clusters"])]
    debug_cascades: bool,
    #[command(flatten)]
    shadows: ShadowArgs,
    #[command(flatten)]
    skips: SkipArgs,
}

impl RenderArgs {
    /// What `ashlight` without a subcommand renders where there is no display.
    pub(super) fn of_default_scene(output: PathBuf, size: SizeArgs) -> Self {
        RenderArgs {
            scene: None,
            model: ModelArgs::default(),
            output,
            size,
            debug_shadow: None,
            debug_hierarchy: None,
            visibility: None,
            debug_clusters: false,
            debug_cascades: false,
            shadows: ShadowArgs::default(),
            skips: SkipArgs::default(),
        }
    }
}

pub(super) fn run(gpu: &GpuArgs, args: &RenderArgs) -> anyhow::Result<()> {
    let (output, size) = (args.output.as_path(), &args.size);
    // Fail on a bad output name, or a folder that is not there, before any work is done.
    crate::output::OutputFormat::from_path(output)?;
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        bail!("{}: the output folder `{}` does not exist", output.display(), dir.display());
    }
    let mut scene = load(args.scene.as_deref(), &args.model)?;
    args.shadows.apply(&mut scene);
    if let Some(light) = args.visibility {
        crate::bench::visibility::check_light(&scene, light)?;
        let device = headless_device(gpu)?;
        let rgba = crate::bench::visibility::gpu_visibility(&device, &scene, size.width, size.height, light)?;
        check_validation(&device)?;
        crate::output::write_image(output, size.width, size.height, &rgba)?;
        println!("wrote the GPU visibility of light {light} ({}×{}) to {}", size.width, size.height, output.display());
        return Ok(());
    }
    let device = headless_device(gpu)?;
    let mut headless = Headless::new(&device, &scene, size.width, size.height, size.samples)?;
    headless.renderer.set_skips(args.skips.skips())?;
    headless.renderer.debug_clusters = args.debug_clusters;
    headless.renderer.debug_cascades = args.debug_cascades;
    let mut image = headless.render(&scene, &scene.camera)?;
    if let Some(layer) = args.debug_shadow {
        return match args.debug_hierarchy {
            Some(level) => write_hierarchy_level(&mut headless, layer, level, output, &device),
            None => write_shadow_layer(&mut headless, layer, output, &device),
        };
    }
    let bad = image.non_finite_count();
    if bad > 0 {
        bail!("{bad} non-finite values in the rendered image (a renderer bug); nothing written");
    }
    if args.debug_clusters {
        println!("{}", lights_per_pixel(&mut image.rgba));
    }
    // The error names the output file itself.
    crate::output::write_image(output, image.width, image.height, &image.rgba)?;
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

/// `--debug-shadow LAYER --debug-hierarchy LEVEL`: level LEVEL of the layer's min/max hierarchy
/// (`render/shadow/hierarchy.rs`) mapped as the layer is, the farthest depth of each block on the
/// left and the nearest on the right: where the two halves agree a filter there takes no tap.
fn write_hierarchy_level(
    headless: &mut Headless,
    layer: u32,
    level: u32,
    output: &Path,
    device: &crate::vk::Device,
) -> anyhow::Result<()> {
    let Some(plan) = headless.renderer.shadow_plan() else { bail!("--debug-hierarchy: the scene has no shadow layer") };
    let (layers, resolution) = (plan.depth_layers(), plan.resolution);
    if layer >= layers {
        bail!(
            "--debug-shadow {layer}: the hierarchy covers the scene's {layers} depth layer(s), opaque and transparent \
             (`ashlight plan` lists them)"
        );
    }
    let (_, levels) = crate::render::shadow::hierarchy::levels(resolution);
    if level >= levels {
        bail!("--debug-hierarchy {level}: the hierarchy of {resolution}² layers has levels 0 to {}", levels - 1);
    }
    let Some((side, range)) = headless.renderer.read_shadow_hierarchy(layer, level)? else {
        bail!("--debug-hierarchy: the scene has no shadow layer");
    };
    let plan = headless.renderer.shadow_plan().map(|p| {
        (
            p.layer_as_distance(layer, &range.iter().map(|r| r[0]).collect::<Vec<_>>()),
            p.layer_as_distance(layer, &range.iter().map(|r| r[1]).collect::<Vec<_>>()),
        )
    });
    let (farthest, nearest) = plan.unwrap_or_default();
    let row = 4 * side as usize;
    let rgba: Vec<f32> =
        farthest.chunks(row).zip(nearest.chunks(row)).flat_map(|(f, n)| f.iter().chain(n).copied()).collect();
    crate::output::write_image(output, 2 * side, side, &rgba)?;
    check_validation(device)?;
    println!(
        "wrote level {level} of shadow layer {layer}'s hierarchy ({side}×{side}, farthest | nearest) to {}",
        output.display()
    );
    Ok(())
}

/// `--debug-shadow LAYER`: the layer as linear distance from its light (reversed depth is tiny
/// far from the light): white at the light, black at the far plane and where nothing was drawn.
fn write_shadow_layer(
    headless: &mut Headless,
    layer: u32,
    output: &Path,
    device: &crate::vk::Device,
) -> anyhow::Result<()> {
    let layers = headless.renderer.shadow_plan().map_or(0, |p| p.depth_layers());
    let Some((side, depth)) = headless.renderer.read_shadow_layer(layer)? else {
        bail!("--debug-shadow {layer}: the scene has {layers} shadow layer(s) (`ashlight plan` lists them)");
    };
    // A layer was read, so there is a plan.
    let rgba = headless.renderer.shadow_plan().map(|p| p.layer_as_distance(layer, &depth)).unwrap_or_default();
    crate::output::write_image(output, side, side, &rgba)?;
    check_validation(device)?;
    println!("wrote shadow layer {layer} of {layers} ({side}×{side}) to {}", output.display());
    Ok(())
}

/// `--debug-clusters`: the lights visited per covered pixel (the lit shader writes its cluster's
/// count in alpha over a heat-map colour; the background is cleared to black), summarised, and
/// alpha made opaque for the image file.
fn lights_per_pixel(rgba: &mut [f32]) -> String {
    let (mut covered, mut sum, mut max) = (0usize, 0.0f64, 0.0f32);
    for px in rgba.chunks_exact_mut(4) {
        if px[..3].iter().any(|&c| c > 0.0) {
            covered += 1;
            sum += f64::from(px[3]);
            max = max.max(px[3]);
        }
        px[3] = 1.0;
    }
    let mean = sum / covered.max(1) as f64;
    format!("lights visited per pixel: mean {mean:.2}, max {max:.0}, over {covered} covered pixels")
}
