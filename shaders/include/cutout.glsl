// Cut-out materials (alpha testing: MTL `map_d`, a diffuse texture's alpha, a scene material's
// `cutout`): the material's mask, one linear channel (`R8_UNORM`), removes the surface wherever it
// is below CUTOUT_THRESHOLD, in the main pass and in every shadow pass; the CPU reference removes
// the same points from camera and shadow rays (`ObjectFlags::solid`).
layout(set = SET_MATERIAL, binding = BINDING_CUTOUT_MASK) uniform sampler2D cutout_mask;

// `scene::CUTOUT_THRESHOLD`.
const float CUTOUT_THRESHOLD = 0.5;

// The mask is geometry, not colour: it is read at its base level everywhere, as the CPU
// reference reads it, so a shape keeps its outline at every distance (a filtered level would
// erode holes and thin stems, and move the surface the camera and the lights see); like any
// geometry, a mask much finer than a pixel aliases.
//
// The mask at `uv` sharpened to about one pixel's width around the threshold (the mask's screen
// derivative sets the ramp; B. Golus, "Anti-aliased Alpha Test", 2017): below 0.5 exactly where
// the mask is below the threshold, and a coverage for alpha to coverage at the edge, so a
// multisampled cut-out edge is as smooth as a geometric one instead of one step per pixel.
float cutout_coverage(vec2 uv) {
    float mask = textureLod(cutout_mask, uv, 0.0).r;
    return clamp((mask - CUTOUT_THRESHOLD) / max(fwidth(mask), 1e-4) + 0.5, 0.0, 1.0);
}

// Whether a shadow pass keeps the caster's point at `uv`: a shadow map holds point samples, so
// no ramp (and a filtered level would move the edge most where the light grazes the surface).
bool cutout_keeps(vec2 uv) {
    return textureLod(cutout_mask, uv, 0.0).r >= CUTOUT_THRESHOLD;
}
