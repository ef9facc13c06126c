// The interface of the shadow passes (depth, layered depth and transmittance): the light views
// in a uniform block (the pass's own set 0, binding 0, vertex stage; the casters and views each
// instance draws are in instances.glsl) and the push constants of one draw. Rust twins:
// `GpuShadowView`, `ShadowPush` (src/render/gpu_types.rs).
#include "shadow_view.glsl"

#ifdef SHADOW_PASS_VERTEX
layout(std140, set = SET_SHADOW_PASS, binding = BINDING_SHADOW_PASS_VIEWS) uniform ShadowPassViews {
    ShadowView shadow_views[MAX_SHADOW_VIEWS];
};
#endif

layout(push_constant) uniform ShadowPush {
    vec4 colour;   // rgb: c_t, a: alpha (transmittance pass only)
} sp;
