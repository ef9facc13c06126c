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
    let o = scene.origin;
    println!("scene origin:        ({}, {}, {}) (positions below are relative to it: Scene::origin)", o.x, o.y, o.z);
    println!("{plan}");
    let extent = [args.size.width, args.size.height];
    // Without a device: the default budget (the device's own limits apply when rendering).
    let budget = crate::render::shadow::budget::ShadowBudget::DEFAULT.with_scene(&scene.shadows);
    let shadow_plan = crate::render::shadow::budget::plan_within(&scene, &bounds.objects, budget);
    let shadowed = shadow_plan.lights_with_layers();
    println!("{}", ClusterLists::for_plan(&scene, &scene.camera, extent, &plan, &bounds, skips, &shadowed));
    println!("{}", crate::render::Features::of(&shadow_plan));
    println!(
        "{}",
        crate::render::specialisation::Specialisation::of(&scene, bounds.scene_box(), &shadow_plan.light_info)
    );
    print!("{shadow_plan}");
    print_cascades(&scene, &shadow_plan, &bounds, aspect);
    Ok(())
}

/// Each cascaded light's splits and its cascades fitted to the scene's camera: the slice of view
/// depth, the box and its texel size. Later frames re-render a cascade only when its snapped box
/// changes (`Shadows::fit_to_camera`).
fn print_cascades(
    scene: &crate::scene::Scene,
    plan: &crate::render::shadow::ShadowPlan,
    bounds: &SceneBounds,
    aspect: f32,
) {
    use crate::render::bounds::Aabb;
    use crate::render::light_views::{Projection, views_for_camera};
    let scene_box = Aabb::union_of(&bounds.objects);
    for (li, info) in plan.light_info.iter().enumerate() {
        let first = plan.layers.get(info.first_view as usize);
        if info.view_count < 2 || first.is_none_or(|l| l.view.cascade.is_none()) {
            continue;
        }
        let views =
            views_for_camera(scene, li, plan.resolution, scene_box.sphere(), scene_box, &scene.camera, aspect, &[]);
        println!("cascades of light {li}: {} (split λ {})", views.len(), scene.shadows.cascade_lambda);
        for (k, v) in views.iter().enumerate() {
            let (Some(c), Projection::Orthographic { width }) = (v.cascade, v.projection) else { continue };
            let size = plan.layers.get(info.first_view as usize + k).map_or(plan.resolution, |l| l.size);
            println!(
                "  cascade {k}: view depth {:.3} to {:.3} m (hand-over from {:.3}), box {width:.3} m wide, texel {:.4} m",
                c.start,
                c.end,
                c.band_start,
                width / size as f32
            );
        }
    }
}
