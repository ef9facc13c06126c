#version 450
// The viewer's shadow-layer view (key M, `view --shadow-layer N`): one depth layer of the shadow-map
// array, fitted to the window, shown as linear distance from the light: white at the light, black
// at the far plane and where nothing was drawn (the mapping of `ashlight render --debug-shadow`).
// Reversed depth is tiny far from the light, so raw depth would look black almost everywhere.
#include "depth.glsl"

layout(set = SET_PRESENT, binding = BINDING_PRESENT_IMAGE) uniform sampler2DArray layer_depth;
layout(push_constant) uniform LayerPush {
    // The layer's rectangle on screen in pixels: x, y, width, height.
    vec4 rect;
    // near, far, 1 = perspective (0 = orthographic), unused.
    vec4 range;
    // Array layer, side of the rendered square in texels, unused, unused.
    ivec4 layer;
} pc;
layout(location = 0) out vec4 out_colour;

void main() {
    vec2 uv = (gl_FragCoord.xy - pc.rect.xy) / pc.rect.zw;
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThanEqual(uv, vec2(1.0)))) {
        // Outside the layer: a dark blue, so the layer's edge is visible against its black far plane.
        out_colour = vec4(0.01, 0.01, 0.04, 1.0);
        return;
    }
    int side = max(pc.layer.y, 1);
    // Nearest texel: every texel's depth is shown as stored, with no filtering across edges.
    ivec2 texel = clamp(ivec2(uv * float(side)), ivec2(0), ivec2(side - 1));
    float z = texelFetch(layer_depth, ivec3(texel, pc.layer.x), 0).r;
    float near = pc.range.x;
    float far = pc.range.y;
    float distance = depth_to_distance(z, near, far, pc.range.z > 0.5);
    float v = clamp(1.0 - distance / far, 0.0, 1.0);
    out_colour = vec4(vec3(v), 1.0);
}
