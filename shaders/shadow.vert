#version 450
// Depth-only shadow pass (S7) and the transmittance pass: object space to one light view.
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
    gl_Position = shadow_views[instance_view()].view_proj * instance_model() * vec4(in_position, 1.0);
}
