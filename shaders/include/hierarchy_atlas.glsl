// Where each level of the shadow-depth hierarchy lies in its atlas (src/render/shadow/hierarchy.rs):
// one image level per layer holds the whole chain, level 0 (side `base`, half the depth layer's)
// at the origin and level k ≥ 1 (side max(base >> k, 1)) in the column to its right, each below
// the one before. Mip levels would be the obvious home, but lavapipe (Mesa 22.3) returned other
// texels than the ones stored for every level from the fifth on when a fragment shader read them,
// at every resolution, with texelFetch and textureLod alike, while copies and compute reads
// found the stored values; level 0 of an image reads back right everywhere.

int hierarchy_level_side(int level, int base) {
    return max(base >> level, 1);
}

ivec2 hierarchy_level_origin(int level, int base) {
    return level == 0 ? ivec2(0) : ivec2(base, base - (base >> (level - 1)));
}
