#version 450
// Light markers (S14): unlit, in the light's colour (given as the push constants' diffuse).
#include "interface.glsl"

layout(location = 0) out vec4 out_colour;

void main() {
    out_colour = vec4(pc.diffuse.rgb, 1.0);
}
