//! A shadow budget instead of a refusal. The shadow maps may use at most so many array layers
//! and bytes (the device's `maxImageArrayLayers` and its largest device-local heap, each
//! lowered by the scene's `max_layers` / `max_memory_mib`). A scene whose shadowed lights need
//! more first gets a lower resolution for every layer (halving, down to `MIN_RESOLUTION`), since
//! that keeps every light's shadow; if the layers or bytes still do not fit, the lights that matter least
//! for the scene camera's view lose their maps, one at a time, until the rest fit. A light's
//! score is its brightest colour channel times the share of the view its range sphere covers
//! (the sphere's solid angle over the frustum's, 1 with the camera inside it, 0 when the sphere
//! is out of view); directional lights score above every point and spot light. The refusal
//! (`check_shadow_budget`) stays only where even one light's maps cannot fit.
//!
//! Decided once, when the renderer is made, for the scene's camera: the layer of each light is
//! fixed for the renderer's life (the lights buffer holds it), so the decision is not re-made as
//! the camera moves (what is left of issue 11, item 4).

use std::fmt;

use super::layers::{ShadowPlan, plan_filtered};
use crate::render::bounds::Aabb;
use crate::render::light_views::light_range;
use crate::scene::{Camera, LightKind, Scene, ShadowSettings};
use crate::vk::Device;

/// The lowest resolution the budget lowers the layers to before it drops a light's shadow.
pub const MIN_RESOLUTION: u32 = 256;

/// What the shadow maps may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShadowBudget {
    pub layers: u32,
    pub bytes: u64,
}

impl ShadowBudget {
    /// Without a device (`ashlight plan`): the layers lavapipe and most desktop GPUs allow, and
    /// 4 GiB.
    pub const DEFAULT: ShadowBudget = ShadowBudget { layers: 2048, bytes: 4 << 30 };

    /// The device's array-layer limit and its largest device-local heap: the limits the old
    /// refusal used, so every scene accepted before renders as before.
    pub fn of_device(device: &Device) -> Self {
        Self { layers: device.info.max_image_array_layers, bytes: super::targets::largest_device_local_heap(device) }
    }

    /// This budget lowered by the scene's `max_layers` and `max_memory_mib`.
    pub fn with_scene(self, settings: &ShadowSettings) -> Self {
        Self {
            layers: settings.max_layers.map_or(self.layers, |l| l.min(self.layers)),
            bytes: settings.max_memory_mib.map_or(self.bytes, |m| (u64::from(m) << 20).min(self.bytes)),
        }
    }

    /// Whether `plan`'s shadow images fit this budget.
    pub fn fits(&self, plan: &ShadowPlan) -> bool {
        plan.depth_layers() <= self.layers && plan.bytes() <= self.bytes
    }
}

/// What the budget decided, for `ashlight plan` and the warning.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BudgetDecision {
    /// The budget the plan was made within (`None`: made without one).
    pub budget: Option<ShadowBudget>,
    /// The scene's resolution, where the budget lowered it.
    pub lowered_from: Option<u32>,
    /// Shadowed lights that lost their maps, least important first.
    pub dropped: Vec<usize>,
}

impl BudgetDecision {
    /// Whether the budget changed the plan.
    pub fn changed(&self) -> bool {
        self.lowered_from.is_some() || !self.dropped.is_empty()
    }

    /// The warning to log where it did, naming the lights.
    pub fn warning(&self, scene: &Scene, resolution: u32) -> Option<String> {
        if !self.changed() {
            return None;
        }
        let mut parts = Vec::new();
        if let Some(from) = self.lowered_from {
            parts.push(format!("every shadow map lowered from {from}² to {resolution}²"));
        }
        if !self.dropped.is_empty() {
            // The first ten by name; `ashlight plan` lists every one.
            let names: Vec<String> =
                self.dropped.iter().take(10).map(|&l| format!("{l} \"{}\"", scene.lights[l].name)).collect();
            let more = self.dropped.len().saturating_sub(10);
            let rest = if more > 0 { format!(" and {more} more (`ashlight plan` lists them)") } else { String::new() };
            parts.push(format!("{} light(s) lost their shadow: {}{rest}", self.dropped.len(), names.join(", ")));
        }
        Some(format!(
            "the shadow maps exceed their budget ({}): {}",
            self.budget.map_or(String::new(), |b| b.to_string()),
            parts.join("; ")
        ))
    }
}

impl fmt::Display for ShadowBudget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} layers, {} MiB", self.layers, self.bytes >> 20)
    }
}

/// The shadow plan of `scene` within `budget` (see the module).
pub fn plan_within(scene: &Scene, boxes: &[Aabb], budget: ShadowBudget) -> ShadowPlan {
    let resolution = scene.shadows.resolution.max(16);
    let mut plan = plan_filtered(scene, boxes, resolution, &[]);
    let mut decision = BudgetDecision { budget: Some(budget), ..Default::default() };
    if !budget.fits(&plan) {
        let mut res = resolution;
        while plan.bytes_at(res) > budget.bytes && res / 2 >= MIN_RESOLUTION.min(resolution) {
            res /= 2;
        }
        if res != resolution {
            decision.lowered_from = Some(resolution);
        }
        // Least important first; each dropped light frees its layers.
        let view_proj = scene.camera.view_projection(16.0 / 9.0);
        let mut ranked: Vec<(f64, usize)> = (0..scene.lights.len())
            .filter(|&l| plan.light_info[l].view_count > 0)
            .map(|l| (score(scene, &scene.camera, &view_proj, l), l))
            .collect();
        ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
        let mut excluded = vec![false; scene.lights.len()];
        let mut trial = plan_filtered(scene, boxes, res, &excluded);
        // Each plan walks every view, so a new one is made only once an estimate from the full
        // plan (its layers less the dropped lights', bytes in proportion) fits.
        let (layers, bytes) = (u64::from(plan.depth_layers().max(1)), plan.bytes_at(res));
        let mut stale = false;
        for &(_, light) in &ranked {
            // The last shadowed light is kept: if it cannot fit, the scene is refused.
            if budget.fits(&trial) || decision.dropped.len() + 1 >= ranked.len() {
                break;
            }
            excluded[light] = true;
            decision.dropped.push(light);
            stale = true;
            let left = layers - u64::from(plan.layers_of(&excluded));
            if left <= u64::from(budget.layers) && bytes / layers * left <= budget.bytes {
                trial = plan_filtered(scene, boxes, res, &excluded);
                stale = false;
            }
        }
        if stale {
            trial = plan_filtered(scene, boxes, res, &excluded);
        }
        plan = trial;
    }
    plan.budget = decision;
    plan
}

/// How much light `l` matters for `camera`'s view (see the module).
fn score(scene: &Scene, camera: &Camera, view_proj: &glam::Mat4, l: usize) -> f64 {
    let light = &scene.lights[l];
    let brightest = f64::from((light.diffuse * light.k_diffuse + light.specular * light.k_specular).max_element());
    let position = match light.kind {
        LightKind::Directional { .. } => return f64::MAX,
        LightKind::Point { position } | LightKind::Spot { position, .. } => position,
    };
    let range = f64::from(light_range(light));
    if range.is_finite() && Aabb::around(position, range as f32).outside(*view_proj) {
        return 0.0;
    }
    let d = f64::from(position.distance(camera.position));
    let cover = if d <= range || !range.is_finite() {
        1.0
    } else {
        // The sphere's solid angle, 2π(1 − cos θ), over the frustum's (about 4 tan(x) tan(y)).
        let cos = (1.0 - (range / d).powi(2)).max(0.0).sqrt();
        let tan_y = (f64::from(camera.fov_y_deg).to_radians() * 0.5).tan();
        (2.0 * std::f64::consts::PI * (1.0 - cos) / (4.0 * tan_y * tan_y * 16.0 / 9.0)).min(1.0)
    };
    brightest * cover
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::render::bounds::SceneBounds;
    use crate::scene::description::default_scene;

    /// The default scene with `n` shadowed point lights spread over its ground, the first
    /// brightest and each next dimmer.
    fn many_shadowed(n: usize) -> Scene {
        let mut scene = default_scene().expect("default scene");
        let template = scene.lights.iter().find(|l| l.cast_shadows).expect("a shadowed light").clone();
        scene.lights.clear();
        // No transparent caster, so every light has exactly its six layers.
        let materials = scene.materials.clone();
        scene.objects.retain(|o| !materials[o.material].is_transparent());
        for k in 0..n {
            let mut l = template.clone();
            l.name = format!("lamp {k}");
            let a = k as f32 * 0.61;
            l.kind = LightKind::Point { position: Vec3::new(3.0 * a.cos(), 2.5, 3.0 * a.sin()) };
            l.diffuse = Vec3::splat(1.0 - k as f32 / (2 * n) as f32);
            scene.lights.push(l);
        }
        scene.shadows.resolution = 2048;
        scene
    }

    // If this fails, a scene over its shadow budget is refused or rendered with more than the
    // budget, or the wrong lights lose their maps: 400 shadowed point lights at 2048² (2,400
    // layers, 38 GiB) within 2,048 layers and 4 GiB get a lower resolution first, then lose the
    // dimmest lights, the fewest that make the rest fit, and the plan says so.
    #[test]
    fn over_budget_lowers_resolution_then_drops_the_least_important() {
        let scene = many_shadowed(400);
        let boxes = SceneBounds::new(&scene).objects;
        let full = plan_filtered(&scene, &boxes, 2048, &[]);
        assert_eq!(full.depth_layers(), 2400);
        let plan = plan_within(&scene, &boxes, ShadowBudget::DEFAULT);
        assert!(
            plan.depth_layers() <= 2048 && plan.bytes() <= 4 << 30,
            "{} layers, {} bytes",
            plan.depth_layers(),
            plan.bytes()
        );
        assert!(plan.resolution < 2048 && plan.budget.lowered_from == Some(2048), "{}", plan.resolution);
        let dropped = &plan.budget.dropped;
        assert_eq!(dropped.len(), 400 - 2048 / 6, "{dropped:?}");
        // Equal coverage, so the dimmest go: the last lights.
        assert!(dropped.iter().all(|&l| l >= 400 - dropped.len()), "{dropped:?}");
        assert!(dropped.iter().all(|&l| plan.light_info[l].view_count == 0));
        let warning = plan.budget.warning(&scene, plan.resolution).expect("a warning");
        assert!(warning.contains("\"lamp 399\"") && warning.contains("lowered from 2048²"), "{warning}");
        assert!(format!("{plan}").contains("budget"), "{plan}");
    }

    // If this fails, the last shadowed light is dropped to fit (the scene would render without
    // any shadow instead of being refused), counting a light that casts none as a survivor:
    // one shadowed and one unshadowed light within 1 MiB keep their plan, which is over budget.
    #[test]
    fn the_last_shadowed_light_is_kept() {
        let mut scene = many_shadowed(2);
        scene.lights[1].cast_shadows = false;
        scene.shadows.max_memory_mib = Some(1);
        let boxes = SceneBounds::new(&scene).objects;
        let budget = ShadowBudget::DEFAULT.with_scene(&scene.shadows);
        let plan = plan_within(&scene, &boxes, budget);
        assert!(plan.budget.dropped.is_empty(), "{:?}", plan.budget.dropped);
        assert_eq!(plan.light_info[0].view_count, 6);
        assert!(!budget.fits(&plan));
    }

    // If this fails, the budget changes a scene that fits it, or a scene override is ignored:
    // the default scene is unchanged; with `max_layers` one below its layer count it loses one
    // light's maps; a memory cap lowers the resolution without dropping a light.
    #[test]
    fn scenes_within_budget_are_unchanged_and_overrides_apply() {
        let mut scene = default_scene().expect("default scene");
        let boxes = SceneBounds::new(&scene).objects;
        let plan = plan_within(&scene, &boxes, ShadowBudget::DEFAULT);
        let mut unbudgeted = plan_filtered(&scene, &boxes, scene.shadows.resolution, &[]);
        assert!(!plan.budget.changed());
        unbudgeted.budget = plan.budget.clone();
        assert_eq!(plan, unbudgeted);
        let layers = plan.depth_layers();
        scene.shadows.max_layers = Some(layers - 1);
        let cut = plan_within(&scene, &boxes, ShadowBudget::DEFAULT.with_scene(&scene.shadows));
        assert_eq!(cut.budget.dropped.len(), 1);
        assert!(cut.depth_layers() < layers);
        scene.shadows.max_layers = None;
        scene.shadows.max_memory_mib = Some(((plan.bytes() >> 20) / 3).max(1) as u32);
        let small = plan_within(&scene, &boxes, ShadowBudget::DEFAULT.with_scene(&scene.shadows));
        assert!(small.budget.dropped.is_empty() && small.resolution < plan.resolution, "{}", small.resolution);
        assert_eq!(small.depth_layers(), layers);
    }
}
