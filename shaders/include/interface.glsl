// The CPU <-> GPU interface: the per-frame uniform block, the light storage buffer and the push
// constants. Their Rust twins are in src/render/gpu_types.rs; a unit test checks sizes and offsets.
// Binding numbers and light kinds are #defines injected by build.rs from src/render/constants.rs.

layout(std140, set = SET_FRAME, binding = BINDING_FRAME_UBO) uniform FrameData {
    mat4 view_proj;
    vec4 eye;                     // xyz: camera position in world space
    uint light_count;             // lights shaded (the first entries of light_indices)
    uint debug_mode;              // DEBUG_*
    uint debug_light;             // the light DEBUG_SHADOW_FRACTIONS shows
    uint skips;                   // SKIP_* bits: the per-fragment skips that are on
    vec3 culled_ambient;          // the ambient of the lights the plan culled (S1 does not attenuate it)
    float shadow_ambient_reduce;  // S7's reduce factor for the ambient term in shadow
} frame;

struct Light {
    vec4 position;     // xyz: world position (point, spot)
    vec4 direction;    // xyz: unit direction the light travels (directional, spot)
    vec4 ambient;      // rgb: R_a, w: k_a
    vec4 diffuse;      // rgb: R_d, w: k_d
    vec4 specular;     // rgb: R_s, w: k_s
    vec3 attenuation;  // a, b, c of 1 / (a + b d + c d^2)
    float range;       // the distance beyond which the direct term is negligible
    float cos_outer;   // spot cone: cos of the outer and inner half-angles
    float cos_inner;
    float filter_size; // PCF kernel side, or Poisson radius in texels
    float windowed;    // 1: `range` is explicit and windows the direct term (range_window)
    uint kind;               // LIGHT_*
    uint first_shadow_view;  // index into shadow_views
    uint shadow_view_count;  // 0: unshadowed, 1: spot or directional, POINT_LIGHT_VIEWS: point
    uint shadow_filter;      // FILTER_*
};

layout(std430, set = SET_FRAME, binding = BINDING_LIGHTS) readonly buffer LightData {
    Light lights[];
};

// The lights the frame's plan shades, as indices into `lights` (the others are out of view).
layout(std430, set = SET_FRAME, binding = BINDING_LIGHT_INDICES) readonly buffer LightIndexData {
    uint light_indices[];
};

layout(push_constant) uniform Push {
    mat4 model;      // object to world
    vec4 diffuse;    // rgb: R_xd when untextured, a: alpha
    vec4 specular;   // rgb: R_xs when untextured, a: shininess
    uvec4 flags;     // x: MATERIAL_* bits
} pc;
