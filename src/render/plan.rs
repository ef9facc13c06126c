//! The per-frame plan: a plain value computed on the CPU from the scene and the camera that says
//! what the frame draws, in which order, and which lights it shades (S21). Printable
//! (`ashlight plan`), and testable without a GPU. Every skip is a decision here, and each can be
//! switched off (`Skips`) to measure what it saves and to check that it changes nothing.

use std::fmt;

use glam::{Mat4, Vec3};

use super::bounds::Aabb;
pub use super::bounds::SceneBounds;
use super::light_views::light_range;
use crate::scene::{Camera, ColourSource, LightKind, Scene};

/// The work-skipping decisions of the plan, each of which can be turned off.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Skips {
    /// Lights whose range misses the camera frustum are not shaded per fragment (their ambient,
    /// which S1 does not attenuate, is added as one constant) and get no shadow pass.
    pub light_culling: bool,
    /// Per fragment, a point or spot light farther than its range adds only its ambient term.
    pub light_range: bool,
    /// Each fragment visits only the lights of its cluster (`clusters.rs`): those whose range
    /// can reach it. Needs `light_range` (a light left out adds only its ambient).
    pub clusters: bool,
    /// Objects outside the camera frustum are not drawn in the main pass.
    pub object_culling: bool,
    /// Opaque objects are drawn front to back, so early depth testing rejects hidden fragments.
    pub front_to_back: bool,
    /// Objects sharing a mesh (and, in the lit passes, a material) are one instanced draw
    /// (`instances.rs`); off, every object is a draw of its own.
    pub batching: bool,
    /// Closed meshes seen from outside are drawn with their back faces culled (hidden behind
    /// their front faces anyway).
    pub back_faces: bool,
    /// In the opaque shadow layers, closed casters the light sees from outside are drawn with
    /// their back faces culled (`shadow::Shadows::front_faces_cast`).
    pub caster_back_faces: bool,
    /// A planar caster is left out of a light's opaque shadow layers where no other object
    /// reaches past its far side from the light (`shadow::Shadows::casts_into`).
    pub idle_planes: bool,
    /// Shadow filters first read the min/max depth hierarchy and take no tap where it shows the
    /// receiver in front of, or behind, every depth under the footprint (`shadow/hierarchy.rs`).
    pub shadow_hierarchy: bool,
    /// The transparent-depth layer is not filtered where the opaque layer is fully shadowed.
    pub shadowed_transparent: bool,
    /// PCF k×k in ((k+1)/2)² weighted bilinear taps instead of k² (the same kernel).
    pub pcf_taps: bool,
    /// A closed opaque surface facing away from a light is fully in its own shadow, with no
    /// regard to its map (`SKIP_FACING_AWAY`).
    pub facing_away: bool,
    /// Where a pixel covers more of a shadow layer than a quarter of its hard or PCF kernel, the
    /// layer is read at the pixel's four sample positions instead (`SKIP_FOOTPRINT_SAMPLES`).
    pub footprint_samples: bool,
    /// The transparent-depth layer's filter reads the min/max hierarchy first: no tap where no
    /// transparent caster is before the receiver, one for the colour where it is behind them
    /// all (`SKIP_TRANSPARENT_HIERARCHY`).
    pub transparent_hierarchy: bool,
    /// The shadowed lights (up to `MAX_LIGHT_SLOTS`) are shaded in slots of their own, each with
    /// its own receiver tier per draw (`light_slots.rs`), instead of one tier for all of them.
    pub light_slots: bool,
    /// Each opaque draw (a planar object's chunks each) is drawn with the least shadow code its
    /// fragments can need (`receivers.rs`): none where no caster can reach it, no transparent
    /// layer where no transparent caster can.
    pub receiver_tiers: bool,
    /// A shadow layer's render clears only the texels its last render drew, and its min/max
    /// chain is rebuilt only over what changed (`shadow/dirty.rs`); off, every render clears and
    /// rebuilds the whole layer.
    pub layer_clears: bool,
    /// Non-cut-out casters are drawn into the shadow layers from their welded triangles (each
    /// vertex the first at its position: a cube's 8 vertices, not its 24; `upload::welded`).
    pub welded_casters: bool,
}

impl Skips {
    pub const ALL: Skips = Skips {
        light_culling: true,
        light_range: true,
        clusters: true,
        object_culling: true,
        front_to_back: true,
        batching: true,
        back_faces: true,
        caster_back_faces: true,
        idle_planes: true,
        shadow_hierarchy: true,
        shadowed_transparent: true,
        pcf_taps: true,
        facing_away: true,
        footprint_samples: true,
        transparent_hierarchy: true,
        light_slots: true,
        receiver_tiers: true,
        layer_clears: true,
        welded_casters: true,
    };
    pub const NONE: Skips = Skips {
        light_culling: false,
        light_range: false,
        clusters: false,
        object_culling: false,
        front_to_back: false,
        batching: false,
        back_faces: false,
        caster_back_faces: false,
        idle_planes: false,
        shadow_hierarchy: false,
        shadowed_transparent: false,
        pcf_taps: false,
        facing_away: false,
        footprint_samples: false,
        transparent_hierarchy: false,
        light_slots: false,
        receiver_tiers: false,
        layer_clears: false,
        welded_casters: false,
    };

    /// The names accepted by `--skip-off`.
    pub const NAMES: [&'static str; 19] = [
        "light-culling",
        "light-range",
        "clusters",
        "object-culling",
        "front-to-back",
        "batching",
        "back-faces",
        "caster-back-faces",
        "idle-planes",
        "shadow-hierarchy",
        "shadowed-transparent",
        "pcf-taps",
        "facing-away",
        "footprint-samples",
        "transparent-hierarchy",
        "light-slots",
        "receiver-tiers",
        "layer-clears",
        "welded-casters",
    ];

    /// The shadow skips that are on, as the lit shader's `SHADOW_SKIPS` specialisation constant.
    pub fn shadow_bits(&self) -> u32 {
        use super::constants::*;
        let on = [
            (self.shadow_hierarchy, SKIP_SHADOW_HIERARCHY),
            (self.shadowed_transparent, SKIP_SHADOWED_TRANSPARENT),
            (self.pcf_taps, SKIP_PCF_TAPS),
            (self.facing_away, SKIP_FACING_AWAY),
            (self.footprint_samples, SKIP_FOOTPRINT_SAMPLES),
            (self.transparent_hierarchy, SKIP_TRANSPARENT_HIERARCHY),
            (self.light_slots, SKIP_LIGHT_SLOTS),
        ];
        on.iter().filter(|s| s.0).fold(0, |bits, s| bits | s.1)
    }

    /// These skips with the one called `name` turned off; `None` for an unknown name.
    pub fn without(mut self, name: &str) -> Option<Self> {
        match name {
            "light-culling" => self.light_culling = false,
            "light-range" => self.light_range = false,
            "clusters" => self.clusters = false,
            "object-culling" => self.object_culling = false,
            "front-to-back" => self.front_to_back = false,
            "batching" => self.batching = false,
            "back-faces" => self.back_faces = false,
            "caster-back-faces" => self.caster_back_faces = false,
            "idle-planes" => self.idle_planes = false,
            "shadow-hierarchy" => self.shadow_hierarchy = false,
            "shadowed-transparent" => self.shadowed_transparent = false,
            "pcf-taps" => self.pcf_taps = false,
            "facing-away" => self.facing_away = false,
            "footprint-samples" => self.footprint_samples = false,
            "transparent-hierarchy" => self.transparent_hierarchy = false,
            "light-slots" => self.light_slots = false,
            "receiver-tiers" => self.receiver_tiers = false,
            "layer-clears" => self.layer_clears = false,
            "welded-casters" => self.welded_casters = false,
            "all" => self = Skips::NONE,
            _ => return None,
        }
        Some(self)
    }
}

impl Default for Skips {
    fn default() -> Self {
        Skips::ALL
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct FramePlan {
    /// Opaque objects in view, front to back (early depth rejects what is hidden behind them).
    pub opaque: Vec<usize>,
    /// Transparent objects in view, back to front (blending needs what is behind drawn first).
    pub transparent: Vec<usize>,
    /// Objects outside the camera frustum: not drawn in the main pass (they may still cast shadows).
    pub culled_objects: Vec<usize>,
    /// Lights drawn as markers.
    pub markers: Vec<usize>,
    /// Lights shaded per fragment, in scene order.
    pub lights: Vec<usize>,
    /// Lights whose range misses the view: only their ambient is added, no shadow pass.
    pub culled_lights: Vec<usize>,
    /// Sum of the culled lights' ambient colours (R_a·k_a), added once per fragment times k_d.
    pub culled_ambient: Vec3,
    /// Whether the fragment shader skips lights farther than their range.
    pub per_fragment_range: bool,
    /// Whether any drawn material samples a texture (else the textured pipeline is never bound).
    pub textured: bool,
    /// The drawn objects with a cut-out material, ascending (drawn with the cut-out variants).
    pub cutouts: Vec<usize>,
}

impl FramePlan {
    /// The plan for `camera` at `aspect` (width / height) with every skip on.
    pub fn new(scene: &Scene, camera: &Camera, aspect: f32) -> Self {
        Self::build(scene, camera, aspect, &SceneBounds::new(scene), Skips::ALL)
    }

    pub fn build(scene: &Scene, camera: &Camera, aspect: f32, bounds: &SceneBounds, skips: Skips) -> Self {
        let view_proj: Mat4 = camera.view_projection(aspect);
        let eye = camera.position;
        let mut opaque: Vec<(f32, usize)> = Vec::new();
        let mut transparent: Vec<(f32, usize)> = Vec::new();
        let mut culled_objects = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            if skips.object_culling && bounds.objects[i].outside(view_proj) {
                culled_objects.push(i);
                continue;
            }
            let entry = (bounds.centre(scene, i).distance_squared(eye), i);
            if scene.materials[o.material].is_transparent() {
                transparent.push(entry);
            } else {
                opaque.push(entry);
            }
        }
        if skips.front_to_back {
            opaque.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        transparent.sort_by(|a, b| b.0.total_cmp(&a.0));

        let mut lights = Vec::new();
        let mut culled_lights = Vec::new();
        let mut culled_ambient = Vec3::ZERO;
        for (i, light) in scene.lights.iter().enumerate() {
            let reach = match light.kind {
                LightKind::Directional { .. } => None,
                LightKind::Point { position } | LightKind::Spot { position, .. } => {
                    Some((position, light_range(light)))
                }
            };
            let out_of_view = match reach {
                Some((p, r)) if r.is_finite() => Aabb::around(p, r).outside(view_proj),
                _ => false,
            };
            if skips.light_culling && out_of_view {
                culled_lights.push(i);
                culled_ambient += light.ambient * light.k_ambient;
            } else {
                lights.push(i);
            }
        }

        let markers = if scene.markers {
            scene
                .lights
                .iter()
                .enumerate()
                .filter(|(_, l)| l.marker && !matches!(l.kind, LightKind::Directional { .. }))
                .map(|(i, _)| i)
                .collect()
        } else {
            Vec::new()
        };
        let drawn = opaque.iter().chain(&transparent).map(|e| e.1);
        let textured = drawn.clone().any(|i| {
            let m = &scene.materials[scene.objects[i].material];
            matches!(m.diffuse, ColourSource::Texture(_)) || matches!(m.specular, ColourSource::Texture(_))
        });
        let mut cutouts: Vec<usize> =
            drawn.clone().filter(|&i| scene.materials[scene.objects[i].material].is_cutout()).collect();
        cutouts.sort_unstable();
        Self {
            opaque: opaque.into_iter().map(|e| e.1).collect(),
            transparent: transparent.into_iter().map(|e| e.1).collect(),
            culled_objects,
            markers,
            lights,
            culled_lights,
            culled_ambient,
            per_fragment_range: skips.light_range,
            textured,
            cutouts,
        }
    }

    /// Whether light `i` is shaded per fragment (and so needs its shadow layers).
    pub fn shades(&self, light: usize) -> bool {
        self.lights.binary_search(&light).is_ok()
    }
}

impl fmt::Display for FramePlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "lights shaded:       {:?}", self.lights)?;
        writeln!(
            f,
            "lights culled:       {:?} (range misses the view: ambient only, no shadow pass)",
            self.culled_lights
        )?;
        writeln!(
            f,
            "per-fragment range:  {}",
            if self.per_fragment_range { "lights beyond their range add ambient only" } else { "off" }
        )?;
        writeln!(f, "opaque draws:        {:?} (front to back)", self.opaque)?;
        writeln!(f, "transparent draws:   {:?} (back to front, back faces then front faces)", self.transparent)?;
        writeln!(f, "objects culled:      {:?} (outside the camera frustum)", self.culled_objects)?;
        writeln!(f, "light markers:       {:?}", self.markers)?;
        writeln!(f, "textured pipeline:   {}", if self.textured { "used" } else { "not used" })?;
        if self.cutouts.is_empty() {
            write!(f, "cut-out pipelines:   not used")
        } else {
            write!(
                f,
                "cut-out pipelines:   {:?} (mask at its base level; coverage per sample with MSAA; shadow passes discard too)",
                self.cutouts
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::render::Features;
    use crate::render::shadow;
    use crate::scene::description::load_scene_file;

    fn bench(name: &str) -> Scene {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/bench").join(name);
        load_scene_file(&path).expect("bench scene loads")
    }

    fn plan_of(scene: &Scene) -> FramePlan {
        FramePlan::new(scene, &scene.camera, 16.0 / 9.0)
    }

    /// True when the objects are sorted by distance from the eye, nearest first.
    fn front_to_back(scene: &Scene, objects: &[usize]) -> bool {
        let b = SceneBounds::new(scene);
        let d: Vec<f32> = objects.iter().map(|&i| b.centre(scene, i).distance(scene.camera.position)).collect();
        d.windows(2).all(|w| w[0] <= w[1])
    }

    // If this fails, the default scene's plan draws, shades or compiles something it should not
    // (or misses something it needs): two lights, one transparent pane drawn after the opaques,
    // textures, and coloured shadows (the transmittance variant).
    #[test]
    fn default_scene_plan() {
        let scene = crate::scene::description::default_scene().expect("default scene");
        let plan = plan_of(&scene);
        assert_eq!(plan.lights, vec![0, 1]);
        assert!(plan.culled_lights.is_empty() && plan.culled_objects.is_empty());
        assert_eq!(plan.transparent.len(), 1);
        assert_eq!(plan.opaque.len() + plan.transparent.len(), scene.objects.len());
        assert!(front_to_back(&scene, &plan.opaque));
        assert!(plan.textured);
        let shadows = shadow::plan(&scene);
        // One pane: nothing transparent lies behind another, so no receiver layers.
        assert_eq!(Features::of(&shadows), Features { shadows: true, transmittance: true, receivers: false });
        assert_eq!(Features::of(&shadows).opaque_variants().1, "lit_textured_shadow_transmit.frag");
    }

    // If this fails, a bench scene's plan is not what the scene asks for: the lights each one
    // shades, the objects it culls, its shadow layers and the shader variant it compiles.
    #[test]
    fn bench_scene_plans() {
        let many = bench("many-lights.toml");
        let plan = plan_of(&many);
        assert_eq!(plan.lights, (0..16).collect::<Vec<_>>(), "16 lights, all in view");
        assert!(front_to_back(&many, &plan.opaque));
        assert!(!plan.textured);
        let layers = shadow::plan(&many);
        // 2 shadowed point lights × 6 faces + 2 spots; the 12 ring lights cast no shadows.
        assert_eq!((layers.layers.len(), layers.transparent_layers), (14, 0));
        assert_eq!(Features::of(&layers).opaque_variants().0, "lit_shadow.frag");

        let coloured = bench("coloured-shadow.toml");
        let plan = plan_of(&coloured);
        assert_eq!(plan.transparent.len(), 2, "two panes in a row");
        let layers = shadow::plan(&coloured);
        assert!(layers.transparent_layers > 0, "the panes tint the light: transmittance layers");
        // The cyan pane lies behind the yellow one from the spot: it receives the yellow's tint
        // through a layer that composes the yellow pane alone.
        let cyan = coloured.objects.iter().position(|o| o.name == "cyan pane").expect("cyan pane");
        let yellow = coloured.objects.iter().position(|o| o.name == "yellow pane").expect("yellow pane");
        let spot = layers.layers.iter().find(|l| l.view.light == 0).expect("the spot's layer");
        assert_eq!(spot.receivers.iter().map(|r| r.0).collect::<Vec<_>>(), vec![cyan]);
        assert!(!spot.receivers.iter().any(|r| r.0 == yellow), "the nearest pane receives nothing transparent");
        assert!(Features::of(&layers).receivers);
        assert_eq!(Features::of(&layers).opaque_variants().0, "lit_shadow_transmit.frag");

        let large = bench("large-scale.toml");
        let plan = plan_of(&large);
        let culled: Vec<&str> = plan.culled_objects.iter().map(|&i| large.objects[i].name.as_str()).collect();
        // Two of the three far crates are behind or beside the camera; the third is in view.
        assert_eq!(culled, vec!["far crate 2", "far crate 3"]);
        assert!(!plan.opaque.iter().any(|i| plan.culled_objects.contains(i)));

        for name in ["grazing.toml", "soft-shadow.toml"] {
            let scene = bench(name);
            let plan = plan_of(&scene);
            assert_eq!(plan.lights.len(), scene.lights.len(), "{name}: every light is in view");
            assert!(plan.transparent.is_empty());
            assert_eq!(Features::of(&shadow::plan(&scene)).opaque_variants().0, "lit_shadow.frag", "{name}");
        }
    }

    // If this fails, light culling drops a light whose range reaches the view, keeps one whose
    // range cannot, or loses the culled light's ambient (which S1 does not attenuate).
    #[test]
    fn lights_out_of_range_are_culled_with_their_ambient_kept() {
        let mut scene = bench("many-lights.toml");
        let template = scene.lights[0].clone();
        let range = light_range(&template);
        assert!(range.is_finite() && range > 0.0);
        // Behind the camera, farther than the light's range from it.
        let behind = scene.camera.position + (scene.camera.position - scene.camera.target).normalize() * (range * 1.5);
        let mut far = template.clone();
        far.kind = LightKind::Point { position: behind };
        scene.lights.push(far);
        // Beside the view, at the same distance: in reach of nothing visible.
        let mut side = template;
        side.kind = LightKind::Point { position: Vec3::new(range * 3.0 + 50.0, 1.0, 0.0) };
        scene.lights.push(side);
        let plan = plan_of(&scene);
        assert_eq!(plan.culled_lights, vec![16, 17]);
        assert_eq!(plan.lights.len(), 16);
        let expected = scene.lights[16].ambient * scene.lights[16].k_ambient * 2.0;
        assert!((plan.culled_ambient - expected).length() < 1e-6);
        assert!(!plan.shades(16) && plan.shades(3));
        let all = FramePlan::build(&scene, &scene.camera, 16.0 / 9.0, &SceneBounds::new(&scene), Skips::NONE);
        assert!(all.culled_lights.is_empty() && all.lights.len() == 18 && !all.per_fragment_range);
    }

    // If this fails, an object behind the camera is drawn, or switching the skip off still culls.
    #[test]
    fn objects_outside_the_view_are_not_drawn() {
        let mut scene = bench("many-lights.toml");
        let mut behind = scene.objects[1].clone();
        behind.transform =
            Mat4::from_translation(scene.camera.position + (scene.camera.position - scene.camera.target) * 2.0);
        scene.objects.push(behind);
        let last = scene.objects.len() - 1;
        let plan = plan_of(&scene);
        assert_eq!(plan.culled_objects, vec![last]);
        let none = FramePlan::build(&scene, &scene.camera, 16.0 / 9.0, &SceneBounds::new(&scene), Skips::NONE);
        assert!(none.culled_objects.is_empty());
        assert_eq!(none.opaque, (0..scene.objects.len()).collect::<Vec<_>>(), "scene order without sorting");
    }

    // If this fails, `--skip-off` names do not map to the skips they say.
    #[test]
    fn skip_names() {
        for name in Skips::NAMES {
            assert_ne!(Skips::ALL.without(name), Some(Skips::ALL), "{name}");
        }
        assert_eq!(Skips::ALL.without("all"), Some(Skips::NONE));
        assert_eq!(Skips::ALL.without("nonsense"), None);
    }
}
