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

// Vulkan's standard sample positions (VkPhysicalDeviceLimits::standardSampleLocations, the
// same as Direct3D's) for 2, 4, 8 and 16 samples, in pixels from the pixel's top-left corner.
const vec2 SAMPLES_2[2] = vec2[](vec2(0.75, 0.75), vec2(0.25, 0.25));
const vec2 SAMPLES_4[4] = vec2[](vec2(0.375, 0.125), vec2(0.875, 0.375), vec2(0.125, 0.625), vec2(0.625, 0.875));
const vec2 SAMPLES_8[8] = vec2[](vec2(0.5625, 0.3125), vec2(0.4375, 0.6875), vec2(0.8125, 0.5625),
    vec2(0.3125, 0.1875), vec2(0.1875, 0.8125), vec2(0.0625, 0.4375), vec2(0.6875, 0.9375), vec2(0.9375, 0.0625));
const vec2 SAMPLES_16[16] = vec2[](vec2(0.5625, 0.5625), vec2(0.4375, 0.3125), vec2(0.3125, 0.625),
    vec2(0.75, 0.4375), vec2(0.1875, 0.375), vec2(0.625, 0.8125), vec2(0.8125, 0.6875), vec2(0.6875, 0.1875),
    vec2(0.375, 0.875), vec2(0.5, 0.0625), vec2(0.25, 0.125), vec2(0.125, 0.75), vec2(0.0, 0.5),
    vec2(0.9375, 0.25), vec2(0.875, 0.9375), vec2(0.0625, 0.0));

vec2 sample_position(uint samples, int i) {
    if (samples == 2u) return SAMPLES_2[i];
    if (samples == 8u) return SAMPLES_8[i];
    if (samples == 16u) return SAMPLES_16[i];
    return SAMPLES_4[i];
}

// The samples of this pixel (`samples` of them, 2 to 16) where the mask keeps the surface, as a
// sample mask: the mask at each sample's own position, as the CPU reference's camera samples
// test it, so a multisampled cut-out edge is as exact as a geometric one. `uv` is interpolated at
// the pixel's centre and moved to each sample along its screen derivatives (linear within a
// pixel). Alpha to coverage, used before, turned a mask sharpened to a pixel into a sample count
// in the driver's own pattern: an edge a few samples off the true outline (docs/ACCURACY.md).
int cutout_sample_mask(vec2 uv, uint samples) {
    vec2 dx = dFdx(uv);
    vec2 dy = dFdy(uv);
    int covered = 0;
    uint n = clamp(samples, 2u, 16u);
    for (int i = 0; i < int(n); ++i) {
        vec2 offset = sample_position(n, i) - 0.5;
        if (textureLod(cutout_mask, uv + dx * offset.x + dy * offset.y, 0.0).r >= CUTOUT_THRESHOLD) {
            covered |= 1 << i;
        }
    }
    return covered;
}

// Whether a shadow pass keeps the caster's point at `uv`: a shadow map holds point samples, so
// no ramp (and a filtered level would move the edge most where the light grazes the surface).
bool cutout_keeps(vec2 uv) {
    return textureLod(cutout_mask, uv, 0.0).r >= CUTOUT_THRESHOLD;
}
