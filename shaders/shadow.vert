#version 450
// Depth-only shadow pass (S7) and the transmittance pass: object space to one light view.
layout(location = LOCATION_POSITION) in vec3 in_position;

#define SHADOW_PASS_VERTEX
#include "shadow_pass.glsl"
#include "instances.glsl"

void main() {
    gl_Position = shadow_views[instance_view()].view_proj * instance_model() * vec4(in_position, 1.0);
}
