#version 450
// Layered depth-only shadow pass: one draw per caster and light renders every view of that light
// (six cube faces for a point light), the instance picking the view and gl_Layer its layer.
#extension GL_ARB_shader_viewport_layer_array : require
layout(location = LOCATION_POSITION) in vec3 in_position;

#define SHADOW_PASS_VERTEX
#include "shadow_pass.glsl"

void main() {
    // firstInstance is the light's first view.
    ShadowView v = shadow_views[gl_InstanceIndex];
    gl_Position = v.view_proj * sp.model * vec4(in_position, 1.0);
    gl_Layer = int(v.depth_layer);
}
