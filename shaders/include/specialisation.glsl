// Specialisation constants (S21): which light kinds and shadow filters the scene uses, as bitmasks
// (bit LIGHT_* and bit FILTER_*), set per pipeline from the scene (src/render/specialisation.rs).
// The driver folds them before compiling, so the code of a kind or filter no light uses is
// removed. The defaults enable everything, so the shader is complete without specialisation.
// They touch no descriptor, which is why they can be constants rather than #define variants.

layout(constant_id = SPEC_LIGHT_KINDS) const uint USED_LIGHT_KINDS = ALL_LIGHT_KINDS;
layout(constant_id = SPEC_SHADOW_FILTERS) const uint USED_SHADOW_FILTERS = ALL_SHADOW_FILTERS;
// The shadow skips that are on (bits SKIP_*, from `--skip-off`): a constant, so an option that is
// off leaves no code in the shader (lavapipe runs both sides of every branch).
layout(constant_id = SPEC_SHADOW_SKIPS) const uint SHADOW_SKIPS = ALL_SHADOW_SKIPS;
// Light slots (src/render/light_slots.rs): how many shadowed lights have a copy of the per-light
// code of their own, and each slot's receiver tier for this pipeline's draws, two bits per slot
// (TIER_*); read by the SLOTS variants only (lit.frag), the pipelines of draws of mixed tiers.
layout(constant_id = SPEC_LIGHT_SLOTS) const uint LIGHT_SLOTS = 0u;
layout(constant_id = SPEC_SLOT_TIERS) const uint SLOT_TIERS = ALL_SLOT_TIERS;

uint slot_tier(uint j) {
    return (SLOT_TIERS >> (2u * j)) & 3u;
}

// Whether `light` is of kind `kind`: a constant true when it is the scene's only kind, a constant
// false when no light of the scene has it, a run-time test otherwise.
bool is_kind(Light light, uint kind) {
    uint bit = 1u << kind;
    uint kinds = USED_LIGHT_KINDS & LIGHT_KIND_BITS;
    return kinds == bit || ((kinds & bit) != 0u && light.kind == kind);
}

// Whether `light`'s shadow views are six cube faces: a point light's, or a wide spot's (a
// constant false for spots where the scene has no wide spot, LIGHT_SPOT_FACES).
bool has_face_views(Light light) {
    bool spot_faces = (USED_LIGHT_KINDS & (1u << LIGHT_SPOT_FACES)) != 0u && is_kind(light, LIGHT_SPOT);
    return (is_kind(light, LIGHT_POINT) || spot_faces) && light.shadow_view_count == POINT_LIGHT_VIEWS;
}

// Whether some light of the scene has no shadow layer (LIGHT_UNSHADOWED): a constant, true in the
// variants without shadows, where every light is shaded unshadowed.
bool has_unshadowed_lights() {
#ifdef SHADOWS
    return (USED_LIGHT_KINDS & (1u << LIGHT_UNSHADOWED)) != 0u;
#else
    return true;
#endif
}

// Whether filter kind `used` (a light's FILTER_*) is `filter_kind`, folded in the same way.
bool is_filter(uint used, uint filter_kind) {
    uint bit = 1u << filter_kind;
    return USED_SHADOW_FILTERS == bit || ((USED_SHADOW_FILTERS & bit) != 0u && used == filter_kind);
}
