// The CPU <-> GPU interface: the per-frame uniform block, the light and cluster storage buffers and the push
// constants. Their Rust twins are in src/render/gpu_types.rs; a unit test checks sizes and offsets.
// Binding numbers and light kinds are #defines injected by build.rs from src/render/constants.rs.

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
    uint shadow_view_count;  // 0: unshadowed, 1: spot or directional, POINT_LIGHT_VIEWS: point or wide spot, more: cascades
    uint shadow_filter;      // FILTER_*
};

layout(std140, set = SET_FRAME, binding = BINDING_FRAME_UBO) uniform FrameData {
    mat4 view_proj;
    vec4 eye;                     // xyz: camera position in world space
    vec4 view_forward;            // xyz: the camera's unit forward vector (view depth is along it)
    uvec4 cluster_grid;           // tiles along x and y, depth slices, tile side in pixels
    float slice_scale;            // a fragment's depth slice is floor(log2(depth) * scale + bias)
    float slice_bias;
    uint debug_mode;              // DEBUG_*
    uint debug_light;             // the light DEBUG_SHADOW_FRACTIONS shows
    uint skips;                   // SKIP_* bits: the per-fragment skips that are on
    float shadow_ambient_reduce;  // S7's reduce factor for the ambient term in shadow
    uint samples;                 // the main pass's samples per pixel (cut-out coverage per sample)
    uvec4 slot_lights;            // each light slot's light (src/render/light_slots.rs)
    Light slot_light_data[MAX_LIGHT_SLOTS];  // a copy of each slot's light: read here, every lane the same
} frame;

layout(std430, set = SET_FRAME, binding = BINDING_LIGHTS) readonly buffer LightData {
    Light lights[];
};

// The frame's light clusters (src/render/clusters.rs): each lists the lights that can reach it
// and carries the ambient of the others (S1 does not attenuate it), which S1 adds unshadowed.
struct Cluster {
    vec4 ambient_rest;  // rgb: the ambient of the lights not in the list
    uint first;         // the list: cluster_lights[first .. first + count]
    uint count;
    uint unshadowed;    // the list's first `unshadowed` lights have no shadow layer
    uint slots;         // bit j: the list holds light slot j's light (src/render/light_slots.rs)
};

layout(std430, set = SET_FRAME, binding = BINDING_CLUSTERS) readonly buffer ClusterData {
    Cluster clusters[];
};

// Every cluster's list, as indices into `lights`.
layout(std430, set = SET_FRAME, binding = BINDING_CLUSTER_LIGHTS) readonly buffer ClusterLightData {
    uint cluster_lights[];
};

layout(push_constant) uniform Push {
    vec4 diffuse;    // rgb: R_xd when untextured, a: alpha
    vec4 specular;   // rgb: R_xs when untextured, a: shininess
    uvec4 flags;     // x: MATERIAL_* bits
} pc;
