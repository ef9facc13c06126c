//! Specialisation constants of the lit fragment shader (S21): bitmasks of the light kinds the
//! scene's lights have and of the shadow filters its shadowed lights use, set per pipeline so the
//! driver removes the code of every kind and filter the scene never runs (no spot light: no cone;
//! no point light: no cube-face selection; only PCF: no Poisson or PCSS). Unlike the `#define`
//! variants (`Features`), these touch no descriptor, so a constant is enough; the shader's
//! defaults (every bit set) keep every path, so an unspecialised pipeline renders the same image.

use std::fmt;

use ash::vk;

use super::constants::*;
use super::gpu_types::LightShadowInfo;
use crate::scene::{LightKind, Scene};

/// The masks one scene's lit pipelines are specialised with (bit `LIGHT_*`, bit `FILTER_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Specialisation {
    /// Kinds of the scene's lights (culled or not: the plan changes per frame, pipelines do not).
    pub light_kinds: u32,
    /// Filters of the lights that have shadow layers (0 without shadows: no filter runs).
    pub shadow_filters: u32,
    /// The shadow skips that are on (bits `SKIP_*` of `ALL_SHADOW_SKIPS`; `Skips::shadow_bits`).
    pub shadow_skips: u32,
    /// Light slots (`light_slots.rs`): how many (the lights with shadow layers, where there are
    /// at most `MAX_LIGHT_SLOTS`; else 0, the cluster loop), and the receiver tier of each
    /// (`SlotTiers::packed`), set per draw's pipeline.
    pub light_slots: u32,
    pub slot_tiers: u32,
}

/// The map entries of `Specialisation::data`, in the shader's constant ids.
const MAP_ENTRIES: [vk::SpecializationMapEntry; 5] = [
    vk::SpecializationMapEntry { constant_id: SPEC_LIGHT_KINDS, offset: 0, size: 4 },
    vk::SpecializationMapEntry { constant_id: SPEC_SHADOW_FILTERS, offset: 4, size: 4 },
    vk::SpecializationMapEntry { constant_id: SPEC_SHADOW_SKIPS, offset: 8, size: 4 },
    vk::SpecializationMapEntry { constant_id: SPEC_LIGHT_SLOTS, offset: 12, size: 4 },
    vk::SpecializationMapEntry { constant_id: SPEC_SLOT_TIERS, offset: 16, size: 4 },
];

impl Specialisation {
    /// Everything enabled: what the shader's default constants mean (no light slots: the
    /// cluster loop shades every light).
    pub const ALL: Self = Self {
        light_kinds: ALL_LIGHT_KINDS,
        shadow_filters: ALL_SHADOW_FILTERS,
        shadow_skips: ALL_SHADOW_SKIPS,
        light_slots: 0,
        slot_tiers: ALL_SLOT_TIERS,
    };

    /// The kinds of `scene`'s lights and the filters of the lights that have shadow views
    /// (`ShadowPlan::light_info`, one entry per light); `scene_box` its objects' box (the light
    /// slots' reach).
    pub fn of(scene: &Scene, scene_box: super::bounds::Aabb, shadow_info: &[LightShadowInfo]) -> Self {
        let light_kinds = scene
            .lights
            .iter()
            .map(|l| match l.kind {
                LightKind::Directional { .. } => LIGHT_DIRECTIONAL,
                LightKind::Point { .. } => LIGHT_POINT,
                LightKind::Spot { .. } => LIGHT_SPOT,
            })
            .fold(0, |mask, kind| mask | 1 << kind);
        let spot_faces = scene
            .lights
            .iter()
            .zip(shadow_info)
            .any(|(l, i)| matches!(l.kind, LightKind::Spot { .. }) && i.view_count == POINT_LIGHT_VIEWS);
        let unshadowed = (0..scene.lights.len()).any(|i| shadow_info.get(i).is_none_or(|info| info.view_count == 0));
        let light_kinds =
            light_kinds | u32::from(spot_faces) << LIGHT_SPOT_FACES | u32::from(unshadowed) << LIGHT_UNSHADOWED;
        let shadow_filters =
            shadow_info.iter().filter(|i| i.view_count > 0).fold(0, |mask, i| mask | 1 << i.filter.min(31));
        Self {
            light_kinds,
            shadow_filters,
            shadow_skips: ALL_SHADOW_SKIPS,
            light_slots: super::light_slots::slot_count(scene, scene_box, shadow_info),
            slot_tiers: ALL_SLOT_TIERS,
        }
    }

    /// The constants' values, laid out as `MAP_ENTRIES` says.
    pub fn data(&self) -> [u32; 5] {
        [self.light_kinds, self.shadow_filters, self.shadow_skips, self.light_slots, self.slot_tiers]
    }

    /// The pipeline's specialisation info over `data` (from `self.data()`, kept alive by the caller).
    pub fn info(data: &[u32; 5]) -> vk::SpecializationInfo<'_> {
        vk::SpecializationInfo::default().map_entries(&MAP_ENTRIES).data(bytemuck::cast_slice(data))
    }
}

/// The shadow skips by bit, as `--skip-off` names them.
const SKIP_NAMES: [(u32, &str); 7] = [
    (SKIP_SHADOW_HIERARCHY.trailing_zeros(), "shadow-hierarchy"),
    (SKIP_SHADOWED_TRANSPARENT.trailing_zeros(), "shadowed-transparent"),
    (SKIP_PCF_TAPS.trailing_zeros(), "pcf-taps"),
    (SKIP_FACING_AWAY.trailing_zeros(), "facing-away"),
    (SKIP_FOOTPRINT_SAMPLES.trailing_zeros(), "footprint-samples"),
    (SKIP_TRANSPARENT_HIERARCHY.trailing_zeros(), "transparent-hierarchy"),
    (SKIP_LIGHT_SLOTS.trailing_zeros(), "light-slots"),
];

/// Names of the set bits of `mask`, from `names` indexed by bit; "none" when empty.
fn names(mask: u32, names: &[(u32, &str)]) -> String {
    let set: Vec<&str> = names.iter().filter(|(bit, _)| mask & (1 << bit) != 0).map(|e| e.1).collect();
    if set.is_empty() { "none".into() } else { set.join("+") }
}

impl fmt::Display for Specialisation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kinds = [
            (LIGHT_DIRECTIONAL, "directional"),
            (LIGHT_POINT, "point"),
            (LIGHT_SPOT, "spot"),
            (LIGHT_SPOT_FACES, "spot-faces"),
            (LIGHT_UNSHADOWED, "unshadowed"),
        ];
        let filters = [(FILTER_HARD, "hard"), (FILTER_PCF, "pcf"), (FILTER_POISSON, "poisson"), (FILTER_PCSS, "pcss")];
        write!(
            f,
            "specialised for:     light kinds {} (mask {:#06b}), shadow filters {} (mask {:#06b}), shadow skips {}, \
             light slots {}",
            names(self.light_kinds, &kinds),
            self.light_kinds,
            names(self.shadow_filters, &filters),
            self.shadow_filters,
            names(self.shadow_skips, &SKIP_NAMES),
            self.light_slots
        )
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::render::shadow;
    use crate::scene::ShadowFilter;
    use crate::scene::description::{default_scene, load_scene_file};

    fn scene(path: &str) -> Scene {
        load_scene_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes").join(path)).expect("scene loads")
    }

    fn of(scene: &Scene) -> Specialisation {
        Specialisation::of(
            scene,
            crate::render::bounds::SceneBounds::new(scene).scene_box(),
            &shadow::plan(scene).light_info,
        )
    }

    const D: u32 = 1 << LIGHT_DIRECTIONAL;
    /// Some light without a shadow layer.
    const U: u32 = 1 << LIGHT_UNSHADOWED;
    const P: u32 = 1 << LIGHT_POINT;
    const S: u32 = 1 << LIGHT_SPOT;
    const POISSON: u32 = 1 << FILTER_POISSON;
    /// The scene-wide default filter, PCF 5.
    const PCF: u32 = 1 << FILTER_PCF;

    // If this fails, a scene's pipelines are specialised without a light kind or filter it uses
    // (its lights would be shaded as another kind: wrong images) or keep code it never runs.
    #[test]
    fn masks_of_every_bench_scene() {
        // The light slots: as many as the lights with shadow layers where each reaches the whole scene
        // (a spot never does; many-lights' point lights reach a part each), else none.
        let cases = [
            ("bench/many-lights.toml", P | S | U, PCF, 0),
            ("bench/coloured-shadow.toml", P | S | U, PCF, 0),
            ("bench/grazing.toml", D | S, PCF, 0),
            ("bench/large-scale.toml", D | S, PCF, 0),
            ("bench/soft-shadow.toml", P | S, 1 << FILTER_PCSS, 0),
            ("directional.toml", D, PCF, 1),
            ("spot.toml", S, PCF, 0),
        ];
        for (path, kinds, filters, slots) in cases {
            let s = of(&scene(path));
            assert_eq!(
                s,
                Specialisation {
                    light_kinds: kinds,
                    shadow_filters: filters,
                    light_slots: slots,
                    ..Specialisation::ALL
                },
                "{path}: {s}"
            );
        }
        // A spot wider than WIDE_SPOT_DEGREES has cube faces: the spot-faces bit.
        let wide = load_scene_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/wide-spot.toml"))
            .expect("wide spot scene");
        assert_eq!(of(&wide).light_kinds, S | 1 << LIGHT_SPOT_FACES);
        let default = default_scene().expect("default scene");
        assert_eq!(
            of(&default),
            Specialisation { light_kinds: P, shadow_filters: PCF, light_slots: 2, ..Specialisation::ALL }
        );
    }

    // If this fails, the filter mask follows something other than the shadowed lights' filters:
    // a per-light filter is missed, or an unshadowed light's filter (never run) is kept.
    #[test]
    fn filters_follow_the_shadowed_lights() {
        let mut s = scene("bench/many-lights.toml");
        let shadowed: Vec<usize> = (0..s.lights.len()).filter(|&i| s.lights[i].cast_shadows).collect();
        s.lights[shadowed[0]].shadow.filter = Some(ShadowFilter::Poisson);
        s.lights[shadowed[1]].shadow.filter = Some(ShadowFilter::Hard);
        let unshadowed = (0..s.lights.len()).find(|&i| !s.lights[i].cast_shadows).expect("an unshadowed light");
        s.lights[unshadowed].shadow.filter = Some(ShadowFilter::Pcss);
        let filters = of(&s).shadow_filters;
        assert_eq!(filters, POISSON | (1 << FILTER_HARD) | PCF, "{filters:#b}");
        // No light casts: no filter and no shadow variant, but the kinds stay.
        s.lights.iter_mut().for_each(|l| l.cast_shadows = false);
        assert_eq!(of(&s), Specialisation { light_kinds: P | S | U, shadow_filters: 0, ..Specialisation::ALL });
        assert_eq!(
            format!("{}", of(&s)),
            "specialised for:     light kinds point+spot+unshadowed (mask 0b10110), shadow filters none (mask 0b0000), \
             shadow skips shadow-hierarchy+shadowed-transparent+pcf-taps+facing-away+footprint-samples+\
             transparent-hierarchy+light-slots, light slots 0"
        );
    }

    // If this fails, the constants reach the shader under other ids or at other offsets than the
    // GLSL declares, and the pipeline is specialised with the wrong masks.
    #[test]
    fn info_matches_the_data_layout() {
        let data =
            Specialisation { light_kinds: 5, shadow_filters: 9, shadow_skips: 2, light_slots: 3, slot_tiers: 6 }.data();
        let info = Specialisation::info(&data);
        assert_eq!(info.map_entry_count, 5);
        assert_eq!(info.data_size, 20);
        assert_eq!(MAP_ENTRIES[0].constant_id, SPEC_LIGHT_KINDS);
        assert_eq!(MAP_ENTRIES[1].offset as usize, std::mem::size_of::<u32>());
        assert_eq!(MAP_ENTRIES[2].constant_id, SPEC_SHADOW_SKIPS);
        assert_eq!((MAP_ENTRIES[3].constant_id, MAP_ENTRIES[3].offset), (SPEC_LIGHT_SLOTS, 12));
        assert_eq!((MAP_ENTRIES[4].constant_id, MAP_ENTRIES[4].offset), (SPEC_SLOT_TIERS, 16));
        assert_eq!(Specialisation::ALL.data(), [0b1_1111, 0b1111, 0b1_1110_1110, 0, 0xAA]);
    }
}
