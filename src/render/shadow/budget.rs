//! A shadow budget instead of a refusal. The shadow maps may use at most so many array layers
//! and bytes (the device's `maxImageArrayLayers` and its largest device-local heap, each
//! lowered by the scene's `max_layers` / `max_memory_mib`). A scene whose shadowed lights need
//! more first gets a lower resolution for every layer (halving, down to `MIN_RESOLUTION`), since
//! that keeps every light's shadow; if the layers or bytes still do not fit, the lights that matter least
//! for the camera's view lose their maps, one at a time, until the rest fit. A light's
//! score is its brightest colour channel times the share of the view its range sphere covers
//! (the sphere's solid angle over the frustum's, 1 with the camera inside it, 0 when the sphere
//! is out of view); directional lights score above every point and spot light. The refusal
//! (`check_shadow_budget`) stays only where even one light's maps cannot fit.
//!
//! The resolution is decided once, for every shadowed light (it does not depend on the view).
//! Which lights keep their maps is decided for the scene's camera when the renderer is made, and
//! again whenever the camera moves (`Redecider`), with hysteresis: a light that has maps keeps
//! them until one without scores more than `HYSTERESIS` times its score, so lights near the cut
//! do not swap their shadows back and forth as the camera drifts.

use std::fmt;

use glam::Mat4;

use super::layers::{ShadowPlan, plan_filtered};
use crate::render::bounds::Aabb;
use crate::render::constants::MAX_SHADOW_VIEWS;
use crate::render::light_views::light_range;
use crate::scene::{Camera, LightKind, Scene, ShadowSettings};
use crate::vk::Device;

/// The lowest resolution the budget lowers the layers to before it drops a light's shadow.
pub const MIN_RESOLUTION: u32 = 256;

/// A light without maps takes them from a light that has them only when its score is more than
/// this many times that light's: a light crossing the cut as the camera drifts does not flicker,
/// and since every swap builds new shadow resources (`Renderer::redecide_shadows`) swaps stay
/// rare. 1.5 is a brightness step a viewer sees (half again as much light), so the light kept
/// over a better one is never much more important than what it keeps out.
pub const HYSTERESIS: f64 = 1.5;

/// The aspect ratio the scene camera's decision assumes (no window exists yet): the usual 16:9.
const SCENE_ASPECT: f32 = 16.0 / 9.0;

/// What the shadow maps may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShadowBudget {
    pub layers: u32,
    pub bytes: u64,
}

impl ShadowBudget {
    /// Without a device (`ashlight plan`): the layers the shaders' block of light views holds
    /// (`MAX_SHADOW_VIEWS`, under the 2048 array layers of lavapipe and most desktop GPUs), and
    /// 4 GiB.
    pub const DEFAULT: ShadowBudget = ShadowBudget { layers: MAX_SHADOW_VIEWS, bytes: 4 << 30 };

    /// The device's array-layer limit, no more than the shaders' block of light views holds
    /// (`MAX_SHADOW_VIEWS`: each opaque layer is one view, so bounding every layer bounds the
    /// views), and its largest device-local heap.
    pub fn of_device(device: &Device) -> Self {
        let layers = device.info.max_image_array_layers.min(MAX_SHADOW_VIEWS);
        Self { layers, bytes: super::targets::largest_device_local_heap(device) }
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
            parts.push(format!(
                "{} light(s) lost their shadow for the scene's camera (re-decided as the camera moves): {}",
                self.dropped.len(),
                named(scene, &self.dropped)
            ));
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

/// The shadow plan of `scene` within `budget` for the scene's camera (see the module).
pub fn plan_within(scene: &Scene, boxes: &[Aabb], budget: ShadowBudget) -> ShadowPlan {
    plan_and_redecider(scene, boxes, budget).0
}

/// `plan_within`, and where the budget dropped a light, what re-decides the choice as the camera
/// moves.
pub fn plan_and_redecider(scene: &Scene, boxes: &[Aabb], budget: ShadowBudget) -> (ShadowPlan, Option<Redecider>) {
    let resolution = scene.shadows.resolution.max(16);
    let mut plan = plan_filtered(scene, boxes, resolution, &[]);
    let mut decision = BudgetDecision { budget: Some(budget), ..Default::default() };
    if budget.fits(&plan) {
        plan.budget = decision;
        return (plan, None);
    }
    let mut res = resolution;
    while plan.bytes_at(res) > budget.bytes && res / 2 >= MIN_RESOLUTION.min(resolution) {
        res /= 2;
    }
    if res != resolution {
        decision.lowered_from = Some(resolution);
    }
    let mut redecider = Redecider::new(&plan, budget, res);
    redecider.lowered_from = decision.lowered_from;
    let view_proj = scene.camera.view_projection(SCENE_ASPECT);
    let ranked = redecider.ranked(scene, &scene.camera, &view_proj, None);
    let plan = redecider.decide(scene, boxes, &ranked);
    redecider.decided_for = Some(view_proj);
    // Which lights fit depends on their layers alone, not on the view: where none was dropped for
    // this camera, none is for any.
    let decided = (!plan.budget.dropped.is_empty()).then_some(redecider);
    (plan, decided)
}

/// Re-decides which shadowed lights keep their maps as the camera moves (see the module), at the
/// resolution the budget chose once.
#[derive(Clone, Debug)]
pub struct Redecider {
    budget: ShadowBudget,
    resolution: u32,
    lowered_from: Option<u32>,
    /// Per scene light, the depth layers and bytes its maps take at `resolution` (0 layers: it
    /// has none to keep): `ShadowPlan::bytes_at` is a sum over layers, each of one light, so the
    /// sums of these are a plan's, exactly.
    cost: Vec<(u64, u64)>,
    /// Which lights have maps in the plan in use.
    kept: Vec<bool>,
    /// The lights the estimate dropped for the last choice made (applied, or refused as over the
    /// budget): a camera whose estimate drops the same lights makes no new plan.
    estimated: Vec<bool>,
    /// The camera (view-projection) the plan in use was decided for: an unmoved camera decides nothing.
    decided_for: Option<Mat4>,
}

impl Redecider {
    /// From the plan of every shadowed light (`full`) and the resolution the budget chose.
    fn new(full: &ShadowPlan, budget: ShadowBudget, resolution: u32) -> Self {
        let texels = u64::from(resolution).pow(2);
        let mut cost = vec![(0u64, 0u64); full.light_info.len()];
        for l in &full.layers {
            // `bytes_at`'s terms for one layer: its depth (and transparent depth), its
            // transmittance layers (its own and its receivers'), its hierarchy.
            let transparent = u64::from(l.transparent.is_some());
            let c = &mut cost[l.view.light];
            c.0 += 1 + transparent;
            c.1 += texels * 4 * (1 + transparent)
                + texels * 8 * (transparent + l.receivers.len() as u64)
                + super::hierarchy::bytes(resolution, (1 + transparent) as u32);
        }
        Self {
            budget,
            resolution,
            lowered_from: None,
            cost,
            kept: Vec::new(),
            estimated: Vec::new(),
            decided_for: None,
        }
    }

    /// The lights with maps to keep, least important first: by score for `camera`, a kept light's
    /// score raised by `HYSTERESIS` (`kept`: the lights with maps now), ties to the kept light,
    /// then to the lower index.
    fn ranked(&self, scene: &Scene, camera: &Camera, view_proj: &Mat4, kept: Option<&[bool]>) -> Vec<usize> {
        let has = |l: usize| kept.is_some_and(|k| k.get(l).copied().unwrap_or(false));
        let mut ranked: Vec<(f64, bool, usize)> = (0..scene.lights.len())
            .filter(|&l| self.cost[l].0 > 0)
            .map(|l| {
                let s = score(scene, camera, view_proj, l);
                (if has(l) { s * HYSTERESIS } else { s }, has(l), l)
            })
            .collect();
        ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(b.2.cmp(&a.2)));
        ranked.into_iter().map(|(_, _, l)| l).collect()
    }

    /// The lights `ranked` (least important first) drops, from each light's cost without making
    /// a plan (each walks every view): the most important first, every light whose maps still
    /// fit beside those taken, so a light too large for what is left leaves it to smaller, less
    /// important ones. Where none fits alone the most important is kept (`plan_and_redecider`
    /// refuses that scene; `redecide` refuses that choice).
    fn estimate(&self, ranked: &[usize]) -> Vec<bool> {
        let mut excluded = vec![false; self.cost.len()];
        let (mut layers, mut bytes) = (0u64, 0u64);
        for &light in ranked.iter().rev() {
            let (l, b) = self.cost[light];
            if layers + l <= u64::from(self.budget.layers) && bytes + b <= self.budget.bytes {
                (layers, bytes) = (layers + l, bytes + b);
            } else {
                excluded[light] = true;
            }
        }
        if let Some(&top) = ranked.last().filter(|_| layers == 0) {
            excluded[top] = false;
        }
        excluded
    }

    /// The plan without the lights `ranked` drops: the estimate's (exact, so the loop after it is a
    /// guard), then one more at a time until the plan fits, the last shadowed light kept.
    fn decide(&mut self, scene: &Scene, boxes: &[Aabb], ranked: &[usize]) -> ShadowPlan {
        let mut excluded = self.estimate(ranked);
        self.estimated = excluded.clone();
        let mut plan = plan_filtered(scene, boxes, self.resolution, &excluded);
        for &light in &ranked[..ranked.len().saturating_sub(1)] {
            if self.budget.fits(&plan) {
                break;
            }
            if !excluded[light] {
                excluded[light] = true;
                plan = plan_filtered(scene, boxes, self.resolution, &excluded);
            }
        }
        let dropped = ranked.iter().copied().filter(|&l| excluded[l]).collect();
        plan.budget = BudgetDecision { budget: Some(self.budget), lowered_from: self.lowered_from, dropped };
        self.kept = (0..self.cost.len()).map(|l| self.cost[l].0 > 0 && !excluded[l]).collect();
        plan
    }

    /// The plan for `camera` at `aspect` where its choice differs from the plan in use, and the
    /// lights that gained and lost their maps. `None`: the camera has not moved, the same lights
    /// keep their maps, or the choice does not fit the budget (its most important light alone is
    /// too large): the plan in use stays.
    pub fn redecide(
        &mut self,
        scene: &Scene,
        boxes: &[Aabb],
        camera: &Camera,
        aspect: f32,
    ) -> Option<(ShadowPlan, Vec<usize>, Vec<usize>)> {
        let view_proj = camera.view_projection(aspect);
        if self.decided_for == Some(view_proj) {
            return None;
        }
        self.decided_for = Some(view_proj);
        let ranked = self.ranked(scene, camera, &view_proj, Some(&self.kept));
        if self.estimate(&ranked) == self.estimated {
            return None;
        }
        let before = self.kept.clone();
        let plan = self.decide(scene, boxes, &ranked);
        if !self.budget.fits(&plan) {
            self.kept = before;
            return None;
        }
        let changed = |gain: bool| -> Vec<usize> {
            (0..before.len()).filter(|&l| self.kept[l] != before[l] && self.kept[l] == gain).collect()
        };
        let (gained, lost) = (changed(true), changed(false));
        (!gained.is_empty() || !lost.is_empty()).then_some((plan, gained, lost))
    }

    /// Which lights have maps in the plan in use.
    pub fn kept(&self) -> &[bool] {
        &self.kept
    }

    /// The plan in use made again for `scene` (its shadow filters or biases changed, not its
    /// lights or objects): the same lights keep their maps.
    pub fn plan_in_use(&self, scene: &Scene, boxes: &[Aabb]) -> ShadowPlan {
        let excluded: Vec<bool> = self.kept.iter().map(|&k| !k).collect();
        let mut plan = plan_filtered(scene, boxes, self.resolution, &excluded);
        let dropped = (0..self.cost.len()).filter(|&l| self.cost[l].0 > 0 && !self.kept[l]).collect();
        plan.budget = BudgetDecision { budget: Some(self.budget), lowered_from: self.lowered_from, dropped };
        plan
    }

    /// The warning for a re-decision that moved maps from the lights `lost` to the lights `gained`.
    pub fn swap_warning(scene: &Scene, gained: &[usize], lost: &[usize]) -> String {
        format!(
            "the shadow budget was re-decided for the camera: {} light(s) gained their shadow ({}), {} lost it ({})",
            gained.len(),
            named(scene, gained),
            lost.len(),
            named(scene, lost)
        )
    }
}

/// `fresh`'s choice of lights made in the layers of `current` (the plan in use): each light that
/// gained maps takes the layers of one that lost them, where the two have the same shape (as
/// many views, of one size, none seeing a transparent caster or holding receivers), so every
/// other light keeps its layers and its cached maps, and the images, passes and pipelines stay.
/// Returns the plan and the layers that changed; `None` where the lights cannot be paired that
/// way (then the choice needs new shadow resources).
pub fn swapped_in_place(
    current: &ShadowPlan,
    fresh: &ShadowPlan,
    gained: &[usize],
    lost: &[usize],
) -> Option<(ShadowPlan, Vec<usize>)> {
    if gained.len() != lost.len() {
        return None;
    }
    let shape = |plan: &ShadowPlan, l: usize| -> Option<(u32, u32)> {
        let layers = layers_of(plan, l)?;
        let plain = layers.iter().all(|x| x.transparent.is_none() && x.receivers.is_empty());
        let size = layers.first()?.size;
        (plain && layers.iter().all(|x| x.size == size)).then_some((layers.len() as u32, size))
    };
    let mut plan = current.clone();
    let mut free: Vec<usize> = lost.to_vec();
    let mut changed = Vec::new();
    for &g in gained {
        let want = shape(fresh, g)?;
        let k = free.iter().position(|&l| shape(current, l) == Some(want))?;
        let l = free.swap_remove(k);
        let first = current.light_info[l].first_view;
        for (i, layer) in layers_of(fresh, g)?.iter().enumerate() {
            plan.layers[first as usize + i] = layer.clone();
            changed.push(first as usize + i);
        }
        plan.light_info[g] = crate::render::gpu_types::LightShadowInfo { first_view: first, ..fresh.light_info[g] };
        plan.light_info[l] = Default::default();
    }
    plan.budget = fresh.budget.clone();
    Some((plan, changed))
}

/// `fresh`, a plan of the same lights as `current` (the plan in use) made again after their
/// filters or biases changed, with each light's layers at the indices they have in `current`
/// (swaps in place move lights' layers out of light order). `None` where a light has another
/// number of layers in the two.
pub fn in_layout_of(current: &ShadowPlan, fresh: &ShadowPlan) -> Option<ShadowPlan> {
    if current.layers.len() != fresh.layers.len() || current.light_info.len() != fresh.light_info.len() {
        return None;
    }
    let mut plan = fresh.clone();
    for (l, info) in current.light_info.iter().enumerate() {
        if info.view_count != fresh.light_info[l].view_count {
            return None;
        }
        for (i, layer) in layers_of(fresh, l)?.iter().enumerate() {
            plan.layers[info.first_view as usize + i] = layer.clone();
        }
        plan.light_info[l].first_view = info.first_view;
    }
    Some(plan)
}

/// Light `l`'s layers in `plan` (`None` where its views lie past the layers).
fn layers_of(plan: &ShadowPlan, l: usize) -> Option<&[super::layers::ShadowLayer]> {
    let info = plan.light_info.get(l)?;
    let first = info.first_view as usize;
    plan.layers.get(first..first + info.view_count as usize)
}

/// Lights by index and name, the first ten (`ashlight plan` lists every one).
fn named(scene: &Scene, lights: &[usize]) -> String {
    let names: Vec<String> = lights.iter().take(10).map(|&l| format!("{l} \"{}\"", scene.lights[l].name)).collect();
    let more = lights.len().saturating_sub(10);
    let rest = if more > 0 { format!(" and {more} more (`ashlight plan` lists them)") } else { String::new() };
    format!("{}{rest}", names.join(", "))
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
    // layers, 38 GiB) within the default budget (372 layers, the shaders' block of light views,
    // and 4 GiB) get a lower resolution first, then lose the dimmest lights, the fewest that make
    // the rest fit, and the plan says so.
    #[test]
    fn over_budget_lowers_resolution_then_drops_the_least_important() {
        let scene = many_shadowed(400);
        let boxes = SceneBounds::new(&scene).objects;
        let full = plan_filtered(&scene, &boxes, 2048, &[]);
        assert_eq!(full.depth_layers(), 2400);
        let plan = plan_within(&scene, &boxes, ShadowBudget::DEFAULT);
        assert!(
            plan.depth_layers() <= MAX_SHADOW_VIEWS && plan.bytes() <= 4 << 30,
            "{} layers, {} bytes",
            plan.depth_layers(),
            plan.bytes()
        );
        assert!(plan.resolution < 2048 && plan.budget.lowered_from == Some(2048), "{}", plan.resolution);
        let dropped = &plan.budget.dropped;
        assert_eq!(dropped.len(), 400 - MAX_SHADOW_VIEWS as usize / 6, "{dropped:?}");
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

    /// Two shadowed point lights of range about 3.7 m, 20 m apart on the x axis over a floor with
    /// a cube under each, with room for one light's maps: the camera looks down at the floor
    /// from `x`.
    fn two_lamps() -> Scene {
        let mut scene = many_shadowed(2);
        scene.objects.truncate(1);
        let floor = scene.objects[0].clone();
        scene.objects[0].transform = glam::Mat4::from_scale(Vec3::new(40.0, 1.0, 10.0));
        for x in [-10.0, 10.0] {
            let mut cube = floor.clone();
            cube.transform = glam::Mat4::from_translation(Vec3::new(x, 0.5, 0.0)) * glam::Mat4::from_scale(Vec3::ONE);
            scene.objects.push(cube);
        }
        for (l, x) in scene.lights.iter_mut().zip([-10.0, 10.0]) {
            l.kind = LightKind::Point { position: Vec3::new(x, 2.0, 0.0) };
            l.attenuation = [1.0, 0.0, 100.0];
            l.diffuse = Vec3::ONE;
        }
        scene.shadows.resolution = 256;
        scene.shadows.max_layers = Some(6);
        scene.camera = at(-10.0);
        scene
    }

    /// A camera 12 m above the floor at `x`, looking straight down.
    fn at(x: f32) -> Camera {
        Camera {
            position: Vec3::new(x, 12.0, 0.01),
            target: Vec3::new(x, 0.0, 0.0),
            up: Vec3::Y,
            fov_y_deg: 60.0,
            near: 0.1,
        }
    }

    // If this fails, the budget's choice does not follow the camera, or follows it without
    // hysteresis (shadows would flicker on and off as a camera drifts over the cut), or a still
    // camera makes new plans: walking from one lamp to the other and back, the map moves to the
    // lamp ahead only once its score is more than HYSTERESIS times the other's, never back and
    // forth, and back again only past the same margin the other way.
    #[test]
    fn the_choice_follows_the_camera_with_hysteresis() {
        let scene = two_lamps();
        let boxes = SceneBounds::new(&scene).objects;
        let budget = ShadowBudget::DEFAULT.with_scene(&scene.shadows);
        let (plan, redecider) = plan_and_redecider(&scene, &boxes, budget);
        let mut redecider = redecider.expect("a light was dropped");
        assert_eq!(plan.budget.dropped, vec![1], "the lamp under the camera keeps its map");
        assert!(redecider.redecide(&scene, &boxes, &scene.camera, SCENE_ASPECT).is_none(), "unmoved");
        let ratio = |camera: &Camera| {
            let vp = camera.view_projection(SCENE_ASPECT);
            score(&scene, camera, &vp, 1) / score(&scene, camera, &vp, 0)
        };
        let mut swaps = Vec::new();
        let walk: Vec<f32> =
            (0..=80).map(|k| -10.0 + k as f32 * 0.25).chain((0..=80).map(|k| 10.0 - k as f32 * 0.25)).collect();
        for &x in &walk {
            let camera = at(x);
            if let Some((plan, gained, lost)) = redecider.redecide(&scene, &boxes, &camera, SCENE_ASPECT) {
                assert_eq!((gained.len(), lost.len()), (1, 1), "at x = {x}");
                assert!(budget.fits(&plan));
                assert_eq!(plan.light_info[gained[0]].view_count, 6);
                assert_eq!(plan.light_info[lost[0]].view_count, 0);
                let r = ratio(&camera);
                let margin = if gained[0] == 1 { r } else { 1.0 / r };
                assert!(margin > HYSTERESIS, "swapped at x = {x} with a score ratio of {margin}");
                println!("x = {x}: lamp {} took the map, score ratio {margin:.3}", gained[0]);
                swaps.push((x, gained[0]));
            }
            // The kept lamp is never the one with under 1/HYSTERESIS of the other's score.
            let kept = redecider.kept();
            let r = ratio(&camera);
            let a_kept_though_far_worse = kept[0] && r > HYSTERESIS * 1.0001;
            let b_kept_though_far_worse = kept[1] && r < 1.0 / (HYSTERESIS * 1.0001);
            assert!(!a_kept_though_far_worse && !b_kept_though_far_worse, "x = {x}");
        }
        assert_eq!(swaps.len(), 2, "one swap each way: {swaps:?}");
        assert!(swaps[0].1 == 1 && swaps[0].0 > 0.0, "{swaps:?}");
        assert!(swaps[1].1 == 0 && swaps[1].0 < 0.0, "{swaps:?}");
        // The plan in use, made again, is the plan the last swap made.
        let again = redecider.plan_in_use(&scene, &boxes);
        assert_eq!(again.light_info[0].view_count, 6);
        assert_eq!(again.budget.dropped, vec![1]);
    }

    // If this fails, re-deciding for a camera chooses other lights than a renderer made with
    // that camera as the scene's would (away from the cut, where hysteresis does not apply), or
    // exceeds the budget: 400 lamps in a ring, the camera moved to face the far side.
    #[test]
    fn a_re_decision_matches_a_fresh_decision_for_that_camera() {
        let mut scene = many_shadowed(400);
        for l in &mut scene.lights {
            l.attenuation = [1.0, 0.0, 100.0];
            l.diffuse = Vec3::ONE;
            if let LightKind::Point { position } = &mut l.kind {
                *position *= 10.0;
                position.y = 2.0;
            }
        }
        // A floor under every lamp, so each has maps to keep.
        scene.objects[0].transform = glam::Mat4::from_scale(Vec3::new(100.0, 1.0, 100.0));
        scene.camera = Camera { position: Vec3::new(0.0, 6.0, 40.0), target: Vec3::new(0.0, 0.0, 25.0), ..at(0.0) };
        let boxes = SceneBounds::new(&scene).objects;
        let (plan, redecider) = plan_and_redecider(&scene, &boxes, ShadowBudget::DEFAULT);
        let mut redecider = redecider.expect("lights were dropped");
        let far = Camera { position: Vec3::new(0.0, 6.0, -40.0), target: Vec3::new(0.0, 0.0, -25.0), ..scene.camera };
        let (new, gained, lost) = redecider.redecide(&scene, &boxes, &far, SCENE_ASPECT).expect("a new choice");
        assert!(!gained.is_empty() && gained.len() == lost.len(), "{} gained, {} lost", gained.len(), lost.len());
        assert!(ShadowBudget::DEFAULT.fits(&new) && new.resolution == plan.resolution);
        let mut fresh = scene.clone();
        fresh.camera = far;
        let (expected, _) = plan_and_redecider(&fresh, &boxes, ShadowBudget::DEFAULT);
        let with = |p: &ShadowPlan| -> Vec<bool> { p.lights_with_layers() };
        let differ = with(&new).iter().zip(with(&expected)).filter(|(a, b)| **a != *b).count();
        // Only lights within the hysteresis margin of the cut may differ (all out of view: score 0).
        let vp = far.view_projection(SCENE_ASPECT);
        let cut = (0..400).filter(|&l| with(&new)[l] != with(&expected)[l]).all(|l| score(&scene, &far, &vp, l) == 0.0);
        println!("{} lamps gained their maps, {differ} differ from a fresh decision (all out of view)", gained.len());
        assert!(cut, "{differ} lights differ from a fresh decision, some in view");
    }

    // If this fails, a swap is made in place where the layers cannot be shared (a light with
    // another number of views, or more lights gaining maps than losing them), or the in-place plan
    // leaves the gaining light without the lost light's layers: lamp B takes lamp A's six layers;
    // as a spot (one view) it cannot, nor can it take the layers of no lost light.
    #[test]
    fn swaps_in_place_only_between_lights_of_one_shape() {
        let scene = two_lamps();
        let boxes = SceneBounds::new(&scene).objects;
        let current = plan_filtered(&scene, &boxes, 256, &[false, true]);
        let fresh = plan_filtered(&scene, &boxes, 256, &[true, false]);
        let (plan, changed) = swapped_in_place(&current, &fresh, &[1], &[0]).expect("same shape");
        assert_eq!(changed, (0..6).collect::<Vec<_>>());
        assert_eq!(
            (plan.light_info[1].first_view, plan.light_info[1].view_count, plan.light_info[0].view_count),
            (0, 6, 0)
        );
        assert!(plan.layers.iter().all(|l| l.view.light == 1));
        assert_eq!(plan.layers, fresh.layers);
        assert!(swapped_in_place(&current, &fresh, &[1], &[]).is_none(), "nothing lost");
        let mut spot = scene.clone();
        spot.lights[1].kind = LightKind::Spot {
            position: Vec3::new(10.0, 2.0, 0.0),
            direction: -Vec3::Y,
            inner_deg: 20.0,
            outer_deg: 30.0,
        };
        let fresh = plan_filtered(&spot, &boxes, 256, &[true, false]);
        assert_eq!(fresh.light_info[1].view_count, 1);
        assert!(swapped_in_place(&current, &fresh, &[1], &[0]).is_none(), "a spot in a point light's layers");
    }

    // If this fails, changing a filter after swaps in place (the viewer's F key) rebuilds the
    // renderer or scrambles the layers: lamps A, C, B with room for two; B takes A's layers, so
    // B's come before C's, out of light order; the plan made again for the same lights, put in
    // that layout, is the in-place plan with the new filter.
    #[test]
    fn a_plan_made_again_keeps_the_layout_of_swaps_in_place() {
        let mut scene = two_lamps();
        let mut c = scene.lights[0].clone();
        c.kind = LightKind::Point { position: Vec3::new(0.0, 2.0, 0.0) };
        scene.lights.insert(1, c);
        let boxes = SceneBounds::new(&scene).objects;
        let current = plan_filtered(&scene, &boxes, 256, &[false, false, true]);
        let fresh = plan_filtered(&scene, &boxes, 256, &[true, false, false]);
        let (swapped, _) = swapped_in_place(&current, &fresh, &[2], &[0]).expect("same shape");
        assert_eq!((swapped.light_info[2].first_view, swapped.light_info[1].first_view), (0, 6));
        assert_eq!((fresh.light_info[2].first_view, fresh.light_info[1].first_view), (6, 0));
        scene.shadows.filter = crate::scene::ShadowFilter::Hard;
        let again = plan_filtered(&scene, &boxes, 256, &[true, false, false]);
        let laid = in_layout_of(&swapped, &again).expect("same lights");
        assert_eq!(laid.light_info[2].first_view, 0);
        assert!(laid.light_info.iter().all(|i| i.view_count == 0 || i.filter == crate::render::constants::FILTER_HARD));
        let views = |p: &ShadowPlan| p.layers.iter().map(|l| (l.view.light, l.view.face)).collect::<Vec<_>>();
        assert_eq!(views(&laid), views(&swapped));
        assert!(in_layout_of(&current, &again).is_none(), "another choice of lights has other layers");
    }

    // If this fails, a re-decision goes over the budget (nothing checks it after the renderer is
    // made): a spot lamp (one layer) under the scene camera and a point lamp (six) within four
    // layers; turned to the point lamp, whose maps cannot fit at all, the spot keeps its map, and
    // the estimate, which counts each light's layers and bytes exactly, makes no plan for it.
    #[test]
    fn a_light_too_large_for_the_budget_never_takes_the_maps() {
        let mut scene = two_lamps();
        scene.lights[0].kind = LightKind::Spot {
            position: Vec3::new(-10.0, 2.0, 0.0),
            direction: -Vec3::Y,
            inner_deg: 30.0,
            outer_deg: 40.0,
        };
        scene.shadows.max_layers = Some(4);
        let boxes = SceneBounds::new(&scene).objects;
        let budget = ShadowBudget::DEFAULT.with_scene(&scene.shadows);
        let (plan, redecider) = plan_and_redecider(&scene, &boxes, budget);
        let mut redecider = redecider.expect("the point lamp was dropped");
        assert_eq!(plan.lights_with_layers(), [true, false]);
        for x in [0.0, 5.0, 10.0] {
            assert!(redecider.redecide(&scene, &boxes, &at(x), SCENE_ASPECT).is_none(), "at x = {x}");
            assert_eq!(redecider.kept(), [true, false], "at x = {x}");
        }
        // Where the point lamp alone fits, it takes the maps once it matters enough.
        scene.shadows.max_layers = Some(6);
        let budget = ShadowBudget::DEFAULT.with_scene(&scene.shadows);
        let (_, redecider) = plan_and_redecider(&scene, &boxes, budget);
        let mut redecider = redecider.expect("one lamp was dropped");
        let (plan, gained, lost) = redecider.redecide(&scene, &boxes, &at(10.0), SCENE_ASPECT).expect("a swap");
        assert_eq!((gained, lost), (vec![1], vec![0]));
        assert!(budget.fits(&plan));
    }
}
