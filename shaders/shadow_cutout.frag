#version 450
// Cut-out casters in the depth passes (opaque and transparent-depth layers): no depth where the
// mask removes the surface, so a leaf casts a leaf-shaped shadow. Only pipelines that draw a
// cut-out material have this stage; every other caster is drawn depth-only.
#include "cutout.glsl"

layout(location = 0) in vec2 in_uv;

void main() {
    if (!cutout_keeps(in_uv)) {
        discard;
    }
}
