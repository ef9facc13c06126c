//! Light slots: the scene's shadowed lights (up to `MAX_LIGHT_SLOTS`), each shaded by a copy of
//! the lit shader's per-light code of its own, so that a draw's pipeline can give each light its
//! own receiver tier (`receivers.rs`) as a specialisation constant (`SLOT_TIERS`): where a pane
//! tints the floor in one light's view only, the other light's code there has no transparent
//! layer; where a light's views see no caster over a chunk, its code there has no shadow at all.
//! lavapipe runs both sides of every branch, so only code a constant removes is saved; one loop
//! over the cluster's shadowed lights has one body, and so one tier for all of them. Every
//! shadowed draw takes a slots pipeline (`forward::PipelineKey`), its lights' tiers the same or
//! not: a slot reads its light from the frame's uniform block, where the loop reads it from the
//! lights' storage buffer, which lavapipe reads lane by lane.
//!
//! Slot `j` holds the `j`-th shadowed light in the order every cluster list holds them
//! (`ClusterLists::slot_lights`: the frame's uniforms carry it), and each cluster says which
//! slots' lights it lists (`GpuCluster::slots`), so a fragment adds exactly the lights its
//! cluster's loop would, in the same order: with every slot at its full tier the image is the
//! loop's, bit for bit (`light_slots_change_nothing` in tests/gpu_skips.rs).

use super::bounds::Aabb;
use super::constants::{ALL_SLOT_TIERS, MAX_LIGHT_SLOTS};
use super::gpu_types::{GpuLight, LightShadowInfo};
use super::light_views::light_range;
use super::receivers::{TIER_COST, Tier};
use crate::scene::{LightKind, Scene};

/// Slots per pipeline.
pub const SLOTS: usize = MAX_LIGHT_SLOTS as usize;

/// How many slots the lit pipelines of `scene` (its objects' box `scene_box`), whose lights have
/// shadow `info`, get: one per
/// light with shadow layers where there are at most `MAX_LIGHT_SLOTS` of them and each reaches
/// every object (a directional light, or a point light whose range holds the scene's box), else
/// none (the cluster loop). lavapipe runs a slot's code whether or not the fragment's cluster
/// lists its light, where the loop visits only the lights listed: on the many-lights scene, whose
/// four shadowed lights each reach a part of it, slots made the shadowed frame 15 % slower.
pub fn slot_count(scene: &Scene, scene_box: Aabb, info: &[LightShadowInfo]) -> u32 {
    let shadowed: Vec<usize> = (0..info.len()).filter(|&i| info[i].view_count > 0).collect();
    if shadowed.len() > SLOTS {
        return 0;
    }
    let reaches_all = |i: usize| {
        scene.lights.get(i).is_some_and(|l| match l.kind {
            LightKind::Directional { .. } => true,
            LightKind::Point { position } => {
                scene_box.is_empty() || scene_box.corners().iter().all(|c| c.distance(position) <= light_range(l))
            }
            LightKind::Spot { .. } => false,
        })
    };
    if shadowed.iter().all(|&i| reaches_all(i)) { shadowed.len() as u32 } else { 0 }
}

/// The least shadow code a draw needs for the light in each slot. Without slots (the scene has
/// none, or the pipelines are not specialised) slot 0 carries the draw's one tier for every light.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SlotTiers(pub [Tier; SLOTS]);

impl SlotTiers {
    /// No shadow code for any light.
    pub const UNSHADOWED: Self = Self([Tier::Unshadowed; SLOTS]);
    /// Every shadow feature for every light: the shader's default.
    pub const FULL: Self = Self([Tier::Transmitted; SLOTS]);

    /// The highest tier of any slot: the shader variant the draw needs (`#define`s).
    pub fn top(&self) -> Tier {
        self.0.iter().copied().max().unwrap_or(Tier::Unshadowed)
    }

    /// Each slot's higher tier of the two.
    pub fn max(self, other: Self) -> Self {
        Self(std::array::from_fn(|j| self.0[j].max(other.0[j])))
    }

    /// Each slot's highest tier over `all` (a chunked object drawn whole).
    pub fn highest(all: &[Self]) -> Self {
        all.iter().fold(Self::UNSHADOWED, |a, &b| a.max(b))
    }

    /// The `SLOT_TIERS` constant of a pipeline with `slots` slots: two bits per slot
    /// (`TIER_*`); every slot full (`ALL_SLOT_TIERS`) without slots, so that draws then differ
    /// only in their variant.
    pub fn packed(&self, slots: u32) -> u32 {
        if slots == 0 {
            return ALL_SLOT_TIERS;
        }
        self.0.iter().enumerate().fold(0, |bits, (j, &t)| bits | (t as u32) << (2 * j))
    }

    /// The relative cost per fragment of a draw's shader (`TIER_COST`, measured with two
    /// shadowed lights of one tier): each slot adds its share of its tier's cost over the
    /// unshadowed shader; without slots, the top tier's.
    pub fn cost(&self, slots: u32) -> f32 {
        if slots == 0 {
            return TIER_COST[self.top() as usize];
        }
        let extra: f32 = self.0.iter().take(slots as usize).map(|&t| TIER_COST[t as usize] - 1.0).sum();
        1.0 + extra / 2.0
    }
}

/// The frame's `slot_lights` uniform: slot `j`'s light index; an unused slot names light 0,
/// which no cluster lists in that slot (its code runs masked, adding nothing).
pub fn slot_uniform(order: &[u32]) -> [u32; SLOTS] {
    std::array::from_fn(|j| order.get(j).copied().unwrap_or(0))
}

/// The frame's `slot_light_data` uniform: a copy of each slot's light (`slots`, the
/// `slot_uniform`) from `lights`, the lights buffer's contents; zeros where there is none (an
/// empty scene).
pub fn slot_light_data(slots: &[u32; SLOTS], lights: &[GpuLight]) -> [GpuLight; SLOTS] {
    std::array::from_fn(|j| lights.get(slots[j] as usize).copied().unwrap_or_else(bytemuck::Zeroable::zeroed))
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, a pipeline's SLOT_TIERS constant gives a slot another tier than the draw
    // asked for (the shader reads two bits per slot, TIER_* values), or draws without slots get
    // pipelines that differ in a constant the shader ignores (needless compiles).
    #[test]
    fn packed_tiers_are_two_bits_per_slot() {
        let t = SlotTiers([Tier::Opaque, Tier::Transmitted, Tier::Unshadowed, Tier::Opaque]);
        assert_eq!(t.packed(4), 0b01_00_10_01);
        assert_eq!(t.packed(0), ALL_SLOT_TIERS);
        assert_eq!(SlotTiers::FULL.packed(4), ALL_SLOT_TIERS);
        assert_eq!(t.top(), Tier::Transmitted);
        assert_eq!(SlotTiers::UNSHADOWED.top(), Tier::Unshadowed);
        assert_eq!(t.max(SlotTiers::UNSHADOWED), t);
    }

    // If this fails, the chunking estimate weighs a draw's shader other than TIER_COST's
    // measurement says: two lights of one tier must cost what TIER_COST gives that tier.
    #[test]
    fn two_slots_of_one_tier_cost_that_tier() {
        for tier in Tier::ALL {
            let t = SlotTiers([tier, tier, Tier::Unshadowed, Tier::Unshadowed]);
            assert_eq!(t.cost(2), TIER_COST[tier as usize]);
            assert_eq!(t.cost(0), TIER_COST[tier as usize]);
        }
        let mixed = SlotTiers([Tier::Transmitted, Tier::Unshadowed, Tier::Unshadowed, Tier::Unshadowed]);
        assert!(mixed.cost(2) < TIER_COST[Tier::Transmitted as usize]);
    }

    // If this fails, a scene gets slots for lights without layers, or more than the shader has,
    // or slots for lights that reach only part of it (whose slot code would run on every
    // fragment, where the cluster loop visits them only where they reach).
    #[test]
    fn one_slot_per_light_with_layers_up_to_the_limit() {
        let scene = crate::scene::description::default_scene().expect("default scene");
        let scene_box = crate::render::bounds::SceneBounds::new(&scene).scene_box();
        let with = |views: u32| LightShadowInfo { view_count: views, ..LightShadowInfo::default() };
        assert_eq!(slot_count(&scene, scene_box, &[with(6), with(6)]), 2, "both lights reach the whole ground");
        assert_eq!(slot_count(&scene, scene_box, &[with(6), with(0)]), 1);
        let mut near = scene.clone();
        near.lights[1].range = Some(2.0);
        assert_eq!(slot_count(&near, scene_box, &[with(6), with(6)]), 0, "a light that reaches part of the scene");
        let mut many = scene.clone();
        many.lights = vec![scene.lights[0].clone(); SLOTS + 1];
        assert_eq!(slot_count(&many, scene_box, &[with(6); SLOTS]), MAX_LIGHT_SLOTS);
        assert_eq!(slot_count(&many, scene_box, &[with(6); SLOTS + 1]), 0);
        assert_eq!(slot_uniform(&[5, 7]), [5, 7, 0, 0]);
    }
}
