#version 450
// Depth-only shadow pass (S7) and the transmittance pass: object space to one light view.
layout(location = LOCATION_POSITION) in vec3 in_position;

struct ShadowViewMatrix {
    mat4 view_proj;
    vec4 params;
    vec4 layers;
    vec4 extra;
};
layout(std430, set = 0, binding = 0) readonly buffer ShadowViewData {
    ShadowViewMatrix shadow_views[];
};

layout(push_constant) uniform ShadowPush {
    mat4 model;
    vec4 colour;   // rgb: c_t, a: alpha (transmittance pass only)
    uvec4 view;    // x: index into shadow_views
} sp;

void main() {
    gl_Position = shadow_views[sp.view.x].view_proj * sp.model * vec4(in_position, 1.0);
}
