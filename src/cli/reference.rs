//! `ashlight reference`: the CPU ground truth (f64, exact ray-cast shadows) of a scene, or one
//! light's exact visibility (`--visibility`).

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;

use super::{ModelArgs, load};
use crate::bench::run::MAX_SPP;
use crate::render::headless::MAX_SIDE;

#[derive(Args, Debug)]
pub(super) struct ReferenceArgs {
    /// Scene file (TOML) or a model (OBJ, framed and lit); the embedded default scene when omitted.
    scene: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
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
    /// Read textures at their base level at each sample instead of averaging them over the
    /// sample's share of the pixel (the reference before it filtered textures; aliases where a
    /// texture is minified).
    #[arg(long)]
    unfiltered_textures: bool,
}

pub(super) fn run(args: &ReferenceArgs) -> anyhow::Result<()> {
    let ReferenceArgs { output, width, height, spp, light_samples, .. } = args;
    let (width, height, spp, light_samples) = (*width, *height, *spp, *light_samples);
    // Fail on a bad output name or size before the (long) render.
    crate::output::OutputFormat::from_path(output)?;
    // The reference has no device limit, only the renderer's own largest side.
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        bail!("image size {width}×{height}: each side must be in 1..={MAX_SIDE}");
    }
    if !(1..=MAX_SPP).contains(&spp) {
        bail!("--spp {spp}: must be in 1..={MAX_SPP}");
    }
    if !(1..=4096).contains(&light_samples) {
        bail!("--light-samples {light_samples}: must be in 1..=4096");
    }
    let scene = load(args.scene.as_deref(), &args.model)?;
    if let Some(light) = args.visibility {
        let rgba = crate::bench::visibility::reference_visibility(&scene, width, height, light, light_samples)?;
        crate::output::write_image(output, width, height, &rgba)?;
        println!("wrote the reference visibility of light {light} ({width}×{height}) to {}", output.display());
        return Ok(());
    }
    let options = crate::reference::Options {
        width,
        height,
        spp,
        light_samples,
        shadows: true,
        progress: true,
        filter_textures: !args.unfiltered_textures,
        ..Default::default()
    };
    let start = std::time::Instant::now();
    let image = crate::reference::render(&scene, &options);
    crate::output::write_image(output, width, height, &image.to_rgba_f32())?;
    println!(
        "wrote {} ({width}×{height}, {spp} spp, CPU reference of {}, {:.1} s)",
        output.display(),
        scene.source,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
