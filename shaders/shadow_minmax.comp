#version 450
// One level of the shadow-depth hierarchy (issue 10, src/render/shadow/hierarchy.rs): per texel
// the nearest and the farthest stored depth (reversed Z: the largest and the smallest value) of
// the 2×2 block below it, or of the depth array itself for the first level (FROM_DEPTH). Where a
// level has an odd side, its last texel also takes the source's last row or column, so every
// source texel is under some texel of every level and a lookup that clamps to a level's edge
// still covers what it asks for.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = HIERARCHY_SOURCE) uniform sampler2DArray source;
layout(set = 0, binding = HIERARCHY_TARGET, rg32f) uniform writeonly image2DArray target;

layout(push_constant) uniform HierarchyPush {
    uint first_layer;  // the first array layer of this dispatch (z counts from it)
} hp;

// (min, max) of one source texel.
vec2 range_at(ivec2 xy, int layer) {
#ifdef FROM_DEPTH
    float d = texelFetch(source, ivec3(xy, layer), 0).r;
    return vec2(d, d);
#else
    return texelFetch(source, ivec3(xy, layer), 0).rg;
#endif
}

void main() {
    ivec2 size = imageSize(target).xy;
    ivec2 xy = ivec2(gl_GlobalInvocationID.xy);
    if (xy.x >= size.x || xy.y >= size.y) {
        return;
    }
    int layer = int(hp.first_layer + gl_GlobalInvocationID.z);
    ivec2 source_size = textureSize(source, 0).xy;
    ivec2 lo = 2 * xy;
    // The block is 2×2, 3 wide on the last column or row of an odd source, 1 where the source is
    // a single texel wide.
    ivec2 hi = min(mix(2 * xy + 1, source_size - 1, equal(xy, size - 1)), source_size - 1);
    vec2 r = vec2(1.0, 0.0);
    for (int y = lo.y; y <= hi.y; ++y) {
        for (int x = lo.x; x <= hi.x; ++x) {
            vec2 t = range_at(ivec2(x, y), layer);
            r = vec2(min(r.x, t.x), max(r.y, t.y));
        }
    }
    imageStore(target, ivec3(xy, layer), vec4(r, 0.0, 0.0));
}
