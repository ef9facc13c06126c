#version 450
// Light markers (S14): object space to clip space, nothing else (marker.frag reads no input).
#include "interface.glsl"
#include "instances.glsl"

layout(location = LOCATION_POSITION) in vec3 in_position;

void main() {
    gl_Position = frame.view_proj * (instance_model() * vec4(in_position, 1.0));
}
