// The CPU <-> GPU interface: the per-frame uniform block, the light storage buffer and the push
// constants. Their Rust twins are in src/render/gpu_types.rs; a unit test checks sizes and offsets.
// Binding numbers and light kinds are #defines injected by build.rs from src/render/constants.rs.

layout(std140, set = SET_FRAME, binding = BINDING_FRAME_UBO) uniform FrameData {
    mat4 view_proj;
    vec4 eye;       // xyz: camera position in world space
    uvec4 counts;   // x: lights shaded (light_indices), y: debug output (DEBUG_*; light z for
                    // DEBUG_SHADOW_FRACTIONS), w: 1 = skip lights beyond their range per fragment
    vec4 shading;   // x: shadow reduce factor for ambient (S7), yzw: ambient of the culled lights
} frame;

struct Light {
    vec4 position;     // xyz: world position (point, spot)
    vec4 direction;    // xyz: unit direction the light travels (directional, spot)
    vec4 ambient;      // rgb: R_a, w: k_a
    vec4 diffuse;      // rgb: R_d, w: k_d
    vec4 specular;     // rgb: R_s, w: k_s
    vec4 attenuation;  // a, b, c, range (distance beyond which the light is negligible)
    vec4 cone;         // x: cos(outer), y: cos(inner), z: shadow filter (FILTER_*), w: filter size
    uvec4 info;        // x: kind (LIGHT_*), y: first shadow view, z: shadow view count (0: none)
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
