#version 450
// Layered depth-only shadow pass: one draw per mesh and light renders every caster of that mesh
// into every view of the light that sees it (six cube faces for a point light), each instance
// entry one (caster, view) and gl_Layer the view's layer.
#extension GL_ARB_shader_viewport_layer_array : require
layout(location = LOCATION_POSITION) in vec3 in_position;
#ifdef CUTOUT
// Cut-out casters: the mask's coordinate for shadow_cutout.frag or transmit.frag's CUTOUT variant.
layout(location = LOCATION_UV) in vec2 in_uv;
layout(location = 0) out vec2 out_uv;
#endif

#define SHADOW_PASS_VERTEX
#include "shadow_pass.glsl"
#include "instances.glsl"

void main() {
#ifdef CUTOUT
    out_uv = in_uv;
#endif
    ShadowView v = shadow_views[instance_view()];
    gl_Position = v.view_proj * instance_model() * vec4(in_position, 1.0);
    gl_Layer = int(v.depth_layer);
}
