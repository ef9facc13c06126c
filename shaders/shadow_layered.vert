#version 450
// Layered depth-only shadow pass: one draw per caster and light renders every view of that light
// (six cube faces for a point light), the instance picking the view and gl_Layer its layer.
#extension GL_ARB_shader_viewport_layer_array : require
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
    vec4 colour;
    uvec4 view;
} sp;

void main() {
    // firstInstance is the light's first view.
    ShadowViewMatrix v = shadow_views[gl_InstanceIndex];
    gl_Position = v.view_proj * sp.model * vec4(in_position, 1.0);
    gl_Layer = int(v.layers.x);
}
