//! Constants shared by Rust and GLSL. Defined once here; build.rs includes this file and injects
//! each entry of `SHADER_DEFINES` as a `#define`, so both sides agree by construction.
//! This file must stay free of crate imports: build.rs compiles it on its own.

/// Descriptor set 0: per-frame data.
pub const SET_FRAME: u32 = 0;
/// Descriptor set 1: one material's textures.
pub const SET_MATERIAL: u32 = 1;
/// Set 0 bindings.
pub const BINDING_FRAME_UBO: u32 = 0;
pub const BINDING_LIGHTS: u32 = 1;
/// The frame's light clusters (`render/clusters.rs`): per cluster its list and the ambient of the
/// rest, and every list's light indices.
pub const BINDING_CLUSTERS: u32 = 2;
pub const BINDING_CLUSTER_LIGHTS: u32 = 3;
/// Descriptor set 2: shadow maps (bound only when some light casts shadows).
pub const SET_SHADOW: u32 = 2;
/// The light views, a uniform block (`GpuShadowView`) in the lit and shadow-pass shaders: on
/// lavapipe (Mesa 22.3) every storage-buffer read is a loop over the lanes with a branch per lane,
/// a uniform block's a gather, and a cube face's view is chosen per fragment (docs/PERF.md,
/// "Uniform blocks for what every fragment reads"). The block holds `MAX_SHADOW_VIEWS` of them.
pub const BINDING_SHADOW_VIEWS: u32 = 0;
/// The most light views (opaque depth layers) a shadow plan may have: as many `GpuShadowView`s
/// as 64 KiB, the `maxUniformBufferRange` of lavapipe and NVIDIA's drivers, holds (checked beside
/// the struct). The shadow budget keeps the layers under it (`ShadowBudget::of_device`).
pub const MAX_SHADOW_VIEWS: u32 = 372;
pub const BINDING_SHADOW_MAP: u32 = 1;
pub const BINDING_SHADOW_DEPTH: u32 = 2;
pub const BINDING_TRANSMITTANCE: u32 = 3;
/// The min/max depth hierarchy of every depth layer (`shadow/hierarchy.rs`).
pub const BINDING_SHADOW_HIERARCHY: u32 = 4;

/// The hierarchy build's own set: the level below (or the depth array) and the level written.
pub const HIERARCHY_SOURCE: u32 = 0;
pub const HIERARCHY_TARGET: u32 = 1;

/// The shadow passes' own descriptor set: the light views (a uniform block, as
/// `BINDING_SHADOW_VIEWS`), read by the vertex stage.
pub const SET_SHADOW_PASS: u32 = 0;
pub const BINDING_SHADOW_PASS_VIEWS: u32 = 0;

/// The present passes' one image (the resolved colour, or a shadow depth layer in the layer
/// view), sampled by the fragment stage.
pub const SET_PRESENT: u32 = 0;
pub const BINDING_PRESENT_IMAGE: u32 = 0;

/// Shadow filters as stored in `GpuLight::shadow_filter`.
pub const FILTER_HARD: u32 = 0;
pub const FILTER_PCF: u32 = 1;
pub const FILTER_POISSON: u32 = 2;
pub const FILTER_PCSS: u32 = 3;

/// The widest shadow filter radius in texels (PCSS's search and kernel, Poisson's disc): the
/// view margin (`light_views::MAX_FILTER_TEXELS`, 8) less the bilinear tap and the normal offset,
/// so every tap stays inside the margin of a point-light face or spot frustum.
pub const MAX_FILTER_RADIUS_TEXELS: u32 = 6;

/// Debug outputs of the lit shader (`FrameUniforms::debug_mode`): the shaded colour, one light's
/// shadow fractions (s̃, s̃_t, inside its frustum; light in `debug_light`), or white wherever a
/// fragment is drawn (coverage).
pub const DEBUG_OFF: u32 = 0;
pub const DEBUG_SHADOW_FRACTIONS: u32 = 1;
pub const DEBUG_COVERAGE: u32 = 2;
/// The number of lights in the fragment's cluster, in alpha, over a heat-map colour.
pub const DEBUG_CLUSTERS: u32 = 3;
/// The cascade each pixel reads of the first cascaded directional light (`--debug-cascades`):
/// red, green, blue, yellow, magenta, cyan, white, grey for cascades 0 to 7, darker in shadow.
pub const DEBUG_CASCADES: u32 = 4;

/// The per-fragment skips of the lit shader, as bits, each from the renderer's `Skips` so that
/// `--skip-off` can show what it saves and that it changes nothing beyond its stated bound. Two
/// are per frame (`FrameUniforms::skips`): SKIP_LIGHT_RANGE and SKIP_HIERARCHY_BUILT; the
/// others (`ALL_SHADOW_SKIPS`) are the specialisation constant `SHADOW_SKIPS`, so that turning
/// one off removes its code (lavapipe runs both sides of every branch).
/// A point or spot light farther than its range adds only its ambient term.
pub const SKIP_LIGHT_RANGE: u32 = 1;
/// A shadow filter first reads the min/max hierarchy over its footprint and runs no tap where
/// the receiver is nearer than every stored depth (lit) or farther than all (shadowed).
pub const SKIP_SHADOW_HIERARCHY: u32 = 2;
/// The hierarchy is current (rebuilt over every texel the layers' renders changed), so the
/// filters may read it.
pub const SKIP_HIERARCHY_BUILT: u32 = 16;
/// The transparent-depth layer is not filtered where the opaque layer is fully shadowed (S10:
/// opaque wins, so its result cannot change the colour).
pub const SKIP_SHADOWED_TRANSPARENT: u32 = 4;
/// PCF's k×k bilinear taps replaced by ((k+1)/2)² bilinear taps with weights (Castaño 2013),
/// the same kernel over the same texels.
pub const SKIP_PCF_TAPS: u32 = 8;
/// A closed, opaque surface seen from outside and facing away from a light (n·l ≤ 0) is in its
/// own shadow, s̃ = 1, as the reference's ray cast (which enters the solid) says, instead of
/// whatever its map reads through the slope bias.
pub const SKIP_FACING_AWAY: u32 = 32;
/// Where a pixel's footprint in a shadow layer is wider than a quarter of a hard or PCF kernel
/// (the kernel spans fewer than four pixels), the layer is read by one tap at each of the pixel's
/// four sample positions instead of through the kernel at its centre (`shadow_footprint` in
/// shadow.glsl): 4 taps instead of ((k+1)/2)², and the shadow averaged over the pixel as its
/// coverage is.
pub const SKIP_FOOTPRINT_SAMPLES: u32 = 64;
/// The transparent-depth layer's filter first reads its min/max hierarchy too: no tap where no
/// transparent caster is before the receiver over the footprint (exact), one tap at the centre
/// for the colour where the receiver is behind them all (instead of the kernel's taps).
pub const SKIP_TRANSPARENT_HIERARCHY: u32 = 128;
/// The shadowed lights are shaded in light slots (`light_slots.rs`): one copy of the per-light
/// code each, so that a draw's specialisation can give each light its own receiver tier.
pub const SKIP_LIGHT_SLOTS: u32 = 256;

/// The most shadowed lights the lit shader gives slots of their own (`light_slots.rs`); a scene
/// with more shades them in the cluster loop, one receiver tier for all of them.
pub const MAX_LIGHT_SLOTS: u32 = 4;
/// A light slot's receiver tier (`receivers::Tier`) in the `SLOT_TIERS` constant, two bits per
/// slot: no shadow code, the opaque layer only, every shadow feature.
pub const TIER_UNSHADOWED: u32 = 0;
pub const TIER_OPAQUE: u32 = 1;
pub const TIER_TRANSMITTED: u32 = 2;
/// Every slot with every shadow feature: the `SLOT_TIERS` default.
pub const ALL_SLOT_TIERS: u32 = 0xAA;

/// Shadow views of a point light: one per cube face (`light_views::CUBE_FACES`).
pub const POINT_LIGHT_VIEWS: u32 = 6;

/// Set 1 bindings.
pub const BINDING_DIFFUSE_TEXTURE: u32 = 0;
pub const BINDING_SPECULAR_TEXTURE: u32 = 1;
/// A cut-out material's mask (`R8_UNORM`), read by the cut-out variants only.
pub const BINDING_CUTOUT_MASK: u32 = 2;

/// Lights are in a storage buffer, so the count is a run-time value; this is the documented
/// maximum a scene may have (the scene loader rejects more).
pub const MAX_LIGHTS: u32 = 4096;

/// Light kinds as stored in `GpuLight::kind`.
pub const LIGHT_DIRECTIONAL: u32 = 0;
pub const LIGHT_POINT: u32 = 1;
pub const LIGHT_SPOT: u32 = 2;
/// Not a kind stored in `GpuLight::kind`: the light-kinds mask's bit for "some spot is rendered
/// as cube faces" (wider than `light_views::WIDE_SPOT_DEGREES`), so the spot face path is
/// compiled only into scenes that have one.
pub const LIGHT_SPOT_FACES: u32 = 3;
/// Not a kind either: the mask's bit for "some light has no shadow layer", so the lit shader's
/// loop over a cluster's unshadowed lights is compiled into the shadow variants only where a
/// light can be in it (a loop that runs zero times still costs its body once on lavapipe).
pub const LIGHT_UNSHADOWED: u32 = 4;
/// The bits of the light-kinds mask that are kinds.
pub const LIGHT_KIND_BITS: u32 = (1 << LIGHT_DIRECTIONAL) | (1 << LIGHT_POINT) | (1 << LIGHT_SPOT);

/// Specialisation constants of the lit fragment shader (`specialisation.glsl`): bitmasks of the
/// light kinds (bit `LIGHT_*`) and shadow filters (bit `FILTER_*`) the scene uses. The defaults,
/// every bit set, keep every path: the shader is valid and complete without specialisation.
pub const SPEC_LIGHT_KINDS: u32 = 0;
pub const SPEC_SHADOW_FILTERS: u32 = 1;
pub const SPEC_SHADOW_SKIPS: u32 = 2;
/// How many light slots the lit shader has (0: the shadowed lights in the cluster loop), and the
/// receiver tier of each (`ALL_SLOT_TIERS` by default), per pipeline (`light_slots.rs`).
pub const SPEC_LIGHT_SLOTS: u32 = 3;
pub const SPEC_SLOT_TIERS: u32 = 4;
pub const ALL_LIGHT_KINDS: u32 = LIGHT_KIND_BITS | (1 << LIGHT_SPOT_FACES) | (1 << LIGHT_UNSHADOWED);
/// The shadow skips a specialisation can turn off (the others are per-frame uniform bits).
pub const ALL_SHADOW_SKIPS: u32 = SKIP_SHADOW_HIERARCHY
    | SKIP_SHADOWED_TRANSPARENT
    | SKIP_PCF_TAPS
    | SKIP_FACING_AWAY
    | SKIP_FOOTPRINT_SAMPLES
    | SKIP_TRANSPARENT_HIERARCHY
    | SKIP_LIGHT_SLOTS;
pub const ALL_SHADOW_FILTERS: u32 = (1 << FILTER_HARD) | (1 << FILTER_PCF) | (1 << FILTER_POISSON) | (1 << FILTER_PCSS);

/// Bits of `PushConstants::flags.x`.
pub const MATERIAL_DIFFUSE_TEXTURE: u32 = 1;
pub const MATERIAL_SPECULAR_TEXTURE: u32 = 2;
pub const MATERIAL_BLINN_PHONG: u32 = 4;
/// An opaque cut-out in a multisampled pass: the shader keeps each sample where the mask keeps
/// it (`gl_SampleMask`, `cutout_sample_mask`) and discards only where it covers none.
pub const MATERIAL_CUTOUT_COVERAGE: u32 = 8;
/// The object is a closed mesh, opaque and not mirrored (`SceneGpu::closed`): a front face
/// turned away from a light is in its own shadow (`SKIP_FACING_AWAY`).
pub const MATERIAL_CLOSED: u32 = 16;

/// Vertex input locations.
pub const LOCATION_POSITION: u32 = 0;
pub const LOCATION_NORMAL: u32 = 1;
pub const LOCATION_UV: u32 = 2;
/// Per-instance vertex input (`render/instances.rs`): the object's transform, a `mat4` over four
/// locations from this one, and the light view the instance is drawn into (shadow passes).
pub const LOCATION_INSTANCE_MODEL: u32 = 3;
pub const LOCATION_INSTANCE_VIEW: u32 = 7;

pub const SHADER_DEFINES: &[(&str, u32)] = &[
    ("SET_FRAME", SET_FRAME),
    ("SET_MATERIAL", SET_MATERIAL),
    ("BINDING_FRAME_UBO", BINDING_FRAME_UBO),
    ("BINDING_LIGHTS", BINDING_LIGHTS),
    ("BINDING_CLUSTERS", BINDING_CLUSTERS),
    ("BINDING_CLUSTER_LIGHTS", BINDING_CLUSTER_LIGHTS),
    ("BINDING_DIFFUSE_TEXTURE", BINDING_DIFFUSE_TEXTURE),
    ("SET_SHADOW", SET_SHADOW),
    ("BINDING_SHADOW_VIEWS", BINDING_SHADOW_VIEWS),
    ("MAX_SHADOW_VIEWS", MAX_SHADOW_VIEWS),
    ("BINDING_SHADOW_MAP", BINDING_SHADOW_MAP),
    ("BINDING_SHADOW_DEPTH", BINDING_SHADOW_DEPTH),
    ("BINDING_TRANSMITTANCE", BINDING_TRANSMITTANCE),
    ("SET_PRESENT", SET_PRESENT),
    ("BINDING_PRESENT_IMAGE", BINDING_PRESENT_IMAGE),
    ("SET_SHADOW_PASS", SET_SHADOW_PASS),
    ("BINDING_SHADOW_PASS_VIEWS", BINDING_SHADOW_PASS_VIEWS),
    ("FILTER_HARD", FILTER_HARD),
    ("FILTER_PCF", FILTER_PCF),
    ("FILTER_POISSON", FILTER_POISSON),
    ("FILTER_PCSS", FILTER_PCSS),
    ("MAX_FILTER_RADIUS_TEXELS", MAX_FILTER_RADIUS_TEXELS),
    ("DEBUG_OFF", DEBUG_OFF),
    ("DEBUG_SHADOW_FRACTIONS", DEBUG_SHADOW_FRACTIONS),
    ("DEBUG_COVERAGE", DEBUG_COVERAGE),
    ("DEBUG_CLUSTERS", DEBUG_CLUSTERS),
    ("DEBUG_CASCADES", DEBUG_CASCADES),
    ("POINT_LIGHT_VIEWS", POINT_LIGHT_VIEWS),
    ("SKIP_LIGHT_RANGE", SKIP_LIGHT_RANGE),
    ("SKIP_SHADOW_HIERARCHY", SKIP_SHADOW_HIERARCHY),
    ("SKIP_SHADOWED_TRANSPARENT", SKIP_SHADOWED_TRANSPARENT),
    ("SKIP_PCF_TAPS", SKIP_PCF_TAPS),
    ("SKIP_FACING_AWAY", SKIP_FACING_AWAY),
    ("SKIP_FOOTPRINT_SAMPLES", SKIP_FOOTPRINT_SAMPLES),
    ("SKIP_TRANSPARENT_HIERARCHY", SKIP_TRANSPARENT_HIERARCHY),
    ("SKIP_LIGHT_SLOTS", SKIP_LIGHT_SLOTS),
    ("MAX_LIGHT_SLOTS", MAX_LIGHT_SLOTS),
    ("TIER_UNSHADOWED", TIER_UNSHADOWED),
    ("TIER_OPAQUE", TIER_OPAQUE),
    ("TIER_TRANSMITTED", TIER_TRANSMITTED),
    ("ALL_SLOT_TIERS", ALL_SLOT_TIERS),
    ("SPEC_LIGHT_SLOTS", SPEC_LIGHT_SLOTS),
    ("SPEC_SLOT_TIERS", SPEC_SLOT_TIERS),
    ("MATERIAL_CLOSED", MATERIAL_CLOSED),
    ("SKIP_HIERARCHY_BUILT", SKIP_HIERARCHY_BUILT),
    ("BINDING_SHADOW_HIERARCHY", BINDING_SHADOW_HIERARCHY),
    ("HIERARCHY_SOURCE", HIERARCHY_SOURCE),
    ("HIERARCHY_TARGET", HIERARCHY_TARGET),
    ("BINDING_SPECULAR_TEXTURE", BINDING_SPECULAR_TEXTURE),
    ("BINDING_CUTOUT_MASK", BINDING_CUTOUT_MASK),
    ("MATERIAL_CUTOUT_COVERAGE", MATERIAL_CUTOUT_COVERAGE),
    ("MAX_LIGHTS", MAX_LIGHTS),
    ("LIGHT_DIRECTIONAL", LIGHT_DIRECTIONAL),
    ("LIGHT_POINT", LIGHT_POINT),
    ("LIGHT_SPOT", LIGHT_SPOT),
    ("LIGHT_SPOT_FACES", LIGHT_SPOT_FACES),
    ("LIGHT_UNSHADOWED", LIGHT_UNSHADOWED),
    ("LIGHT_KIND_BITS", LIGHT_KIND_BITS),
    ("SPEC_LIGHT_KINDS", SPEC_LIGHT_KINDS),
    ("SPEC_SHADOW_FILTERS", SPEC_SHADOW_FILTERS),
    ("SPEC_SHADOW_SKIPS", SPEC_SHADOW_SKIPS),
    ("ALL_SHADOW_SKIPS", ALL_SHADOW_SKIPS),
    ("ALL_LIGHT_KINDS", ALL_LIGHT_KINDS),
    ("ALL_SHADOW_FILTERS", ALL_SHADOW_FILTERS),
    ("MATERIAL_DIFFUSE_TEXTURE", MATERIAL_DIFFUSE_TEXTURE),
    ("MATERIAL_SPECULAR_TEXTURE", MATERIAL_SPECULAR_TEXTURE),
    ("MATERIAL_BLINN_PHONG", MATERIAL_BLINN_PHONG),
    ("LOCATION_POSITION", LOCATION_POSITION),
    ("LOCATION_NORMAL", LOCATION_NORMAL),
    ("LOCATION_UV", LOCATION_UV),
    ("LOCATION_INSTANCE_MODEL", LOCATION_INSTANCE_MODEL),
    ("LOCATION_INSTANCE_VIEW", LOCATION_INSTANCE_VIEW),
];
