#version 450
// One level of the shadow-depth hierarchy (issue 10, src/render/shadow/hierarchy.rs): per texel
// the nearest and the farthest stored depth (reversed Z: the largest and the smallest value) of
// the 2×2 block below it, or of the depth array itself for the first level (FROM_DEPTH). Where a
// level has an odd side, its last texel also takes the source's last row or column, so every
// source texel is under some texel of every level and a lookup that clamps to a level's edge
// still covers what it asks for. Every level lives in one atlas (hierarchy_atlas.glsl): the
// level below is read from it, and this level written into it, at their own origins.
#include "hierarchy_atlas.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = HIERARCHY_SOURCE) uniform sampler2DArray depth_layers;
layout(set = 0, binding = HIERARCHY_TARGET, rg32f) uniform image2DArray atlas;

layout(push_constant) uniform HierarchyPush {
    uint first_layer;  // the first array layer of this dispatch (z counts from it)
    uint level;        // the level built
    uint base;         // level 0's side
    uint offset_x;     // the first texel of this level the dispatch builds (only the texels
    uint offset_y;     // over what the layer's shadow pass changed are rebuilt)
} hp;

// (min, max) of one source texel.
vec2 range_at(ivec2 xy, int layer) {
#ifdef FROM_DEPTH
    float d = texelFetch(depth_layers, ivec3(xy, layer), 0).r;
    return vec2(d, d);
#else
    return imageLoad(atlas, ivec3(hierarchy_level_origin(int(hp.level) - 1, int(hp.base)) + xy, layer)).rg;
#endif
}

void main() {
    int base = int(hp.base);
    int level = int(hp.level);
    ivec2 size = ivec2(hierarchy_level_side(level, base));
    ivec2 xy = ivec2(gl_GlobalInvocationID.xy + uvec2(hp.offset_x, hp.offset_y));
    if (xy.x >= size.x || xy.y >= size.y) {
        return;
    }
    int layer = int(hp.first_layer + gl_GlobalInvocationID.z);
#ifdef FROM_DEPTH
    ivec2 source_size = textureSize(depth_layers, 0).xy;
#else
    ivec2 source_size = ivec2(hierarchy_level_side(level - 1, base));
#endif
    ivec2 lo = 2 * xy;
    // The block is 2×2, 3 wide on the last column or row of an odd source, 1 where the source is
    // a single texel wide.
    ivec2 hi = min(mix(2 * xy + 1, source_size - 1, equal(xy, size - 1)), source_size - 1);
    vec2 r = vec2(1.0, 0.0);
#ifdef FROM_DEPTH
    // The 2×2 block in one gather: the four texels around their shared corner (exactly between
    // their centres, so no rounding picks another). Only a block of a single texel, or the last
    // column or row of an odd source, takes more in the loop below.
    bool full = all(equal(hi - lo, ivec2(1)));
    if (full) {
        vec4 g = textureGather(depth_layers, vec3(vec2(lo + 1) / vec2(source_size), float(layer)), 0);
        r = vec2(min(min(g.x, g.y), min(g.z, g.w)), max(max(g.x, g.y), max(g.z, g.w)));
    }
    ivec2 loop_hi = full ? lo - 1 : hi;
#else
    ivec2 loop_hi = hi;
#endif
    for (int y = lo.y; y <= loop_hi.y; ++y) {
        for (int x = lo.x; x <= loop_hi.x; ++x) {
            vec2 t = range_at(ivec2(x, y), layer);
            r = vec2(min(r.x, t.x), max(r.y, t.y));
        }
    }
    imageStore(atlas, ivec3(hierarchy_level_origin(level, base) + xy, layer), vec4(r, 0.0, 0.0));
}
