//! `ashlight plan`: what a frame draws and culls, the lights shaded and their clusters, the shadow layers and the
//! shader variants, computed on the CPU without a device.

use std::path::PathBuf;

use clap::Args;

use super::{ModelArgs, SizeArgs, SkipArgs, load};
use crate::render::clusters::ClusterLists;
use crate::render::plan::{FramePlan, SceneBounds};

#[derive(Args, Debug)]
pub(super) struct PlanArgs {
    /// Scene file (TOML) or a model (OBJ, framed and lit); the embedded default scene when omitted.
    scene: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    size: SizeArgs,
    #[command(flatten)]
    skips: SkipArgs,
}

pub(super) fn run(args: &PlanArgs) -> anyhow::Result<()> {
    let scene = load(args.scene.as_deref(), &args.model)?;
    let aspect = args.size.width as f32 / args.size.height.max(1) as f32;
    let bounds = SceneBounds::new(&scene);
    let skips = args.skips.skips();
    let plan = FramePlan::build(&scene, &scene.camera, aspect, &bounds, skips);
    println!("{plan}");
    let extent = [args.size.width, args.size.height];
    // Without a device: the default budget (the device's own limits apply when rendering).
    let budget = crate::render::shadow::budget::ShadowBudget::DEFAULT.with_scene(&scene.shadows);
    let shadow_plan = crate::render::shadow::budget::plan_within(&scene, &bounds.objects, budget);
    let shadowed = shadow_plan.lights_with_layers();
    println!("{}", ClusterLists::for_plan(&scene, &scene.camera, extent, &plan, &bounds, skips, &shadowed));
    println!("{}", crate::render::Features::of(&shadow_plan));
    println!("{}", crate::render::specialisation::Specialisation::of(&scene, &shadow_plan.light_info));
    print!("{shadow_plan}");
    Ok(())
}
