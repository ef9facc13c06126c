#version 450
// One transparent layer of S9 as an affine map of the light: light_o = A·light_i + B with
// A = (1 - α)² and B = c_t·α·(1 - α). Blending (src·1 + dst·src.a for rgb, dst·src.a for alpha)
// composes the layers in the order they are drawn, nearest the light first:
// (A, B) <- (a·A, a·B + b).
// The CUTOUT variant draws cut-out casters: nothing where the mask removes the surface.
#include "shadow_pass.glsl"
#ifdef CUTOUT
#include "cutout.glsl"
layout(location = 0) in vec2 in_uv;
#endif

layout(location = 0) out vec4 out_transmittance;

void main() {
#ifdef CUTOUT
    if (!cutout_keeps(in_uv)) {
        discard;
    }
#endif
    float alpha = clamp(sp.colour.a, 0.0, 1.0);
    float keep = 1.0 - alpha;
    out_transmittance = vec4(sp.colour.rgb * alpha * keep, keep * keep);
}
