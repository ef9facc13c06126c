#version 450
// Forward shading of opaque and transparent surfaces: the lights of the fragment's cluster, S1-S3, and with
// SHADOWS each light's shadow (S7, S8) and, with TRANSMITTANCE, light through transparent
// objects (S9, S10), and with CUTOUT (always TEXTURED: the mask is in the material set) a cut-out
// mask. build.rs compiles the variants; a scene only gets the ones it needs (S21).
#include "interface.glsl"
#include "specialisation.glsl"
#include "lighting.glsl"
#include "clusters.glsl"
#ifdef SHADOWS
#include "depth.glsl"
#include "shadow.glsl"
#endif
#ifdef CUTOUT
#include "cutout.glsl"
#endif

layout(location = 0) in vec3 in_world;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;

layout(location = 0) out vec4 out_colour;

#ifdef TEXTURED
layout(set = SET_MATERIAL, binding = BINDING_DIFFUSE_TEXTURE) uniform sampler2D diffuse_texture;
layout(set = SET_MATERIAL, binding = BINDING_SPECULAR_TEXTURE) uniform sampler2D specular_texture;
#endif

// Beyond its range a light is also beyond its shadow view's far plane (unshadowed), so only the
// direct term, below half an 8-bit step there, is dropped: it adds its ambient only.
bool beyond_range(Light light, vec3 p) {
    return (frame.skips & SKIP_LIGHT_RANGE) != 0u && !is_kind(light, LIGHT_DIRECTIONAL)
        && distance(light.position.xyz, p) > light.range;
}

// The debug view's colour of cascade k (DEBUG_CASCADES).
vec3 cascade_colour(uint k) {
    const vec3 colours[8] = vec3[8](vec3(1, 0.2, 0.2), vec3(0.2, 1, 0.2), vec3(0.3, 0.4, 1), vec3(1, 1, 0.2),
                                    vec3(1, 0.2, 1), vec3(0.2, 1, 1), vec3(1), vec3(0.5));
    return colours[min(k, 7u)];
}

// n·l at and below which a closed surface is in its own shadow (measured against the reference
// on every bench scene: docs/ACCURACY.md, "Surfaces facing away from the light").
const float FACING_AWAY_NDL = -0.06;

#ifdef SHADOWS
// Light i's (`light`'s) terms with its shadow, added to `colour`, with the shadow code its
// receiver tier `tier` (TIER_*) needs: a constant at every call, so the code of a tier above it
// is removed.
void shade_shadowed(Light light, uint i, uint tier, vec3 n, vec3 v, vec3 kd, vec3 ks, float shininess, bool blinn,
                    vec3 dpdx, vec3 dpdy, inout vec3 colour, inout vec4 debug) {
    vec3 add = light.ambient.rgb * light.ambient.w * kd;
    if (!beyond_range(light, in_world)) {
        LightTerms t = shade_light(light, light_colours(light, 1.0, vec3(0.0)), in_world, n, v, kd, ks, shininess, blinn);
        add = t.ambient + t.direct;
        // No caster can shadow this draw in any of the light's views (its receiver tier).
        if (tier != TIER_UNSHADOWED) {
            // Outside a spot's outer cone the light sends nothing, so nothing can shadow it (S12);
            // its frustum is a little wider than the cone for the filter's margin.
            vec3 l = light_vector(light, in_world, n);
            bool in_cone = !is_kind(light, LIGHT_SPOT) || dot(-l, light.direction.xyz) > light.cos_outer;
            if (light.shadow_view_count != 0u && in_cone) {
                uint view_index = shadow_view_index(light, in_world);
                ShadowView sv = shadow_views[view_index];
                // A closed opaque surface seen from outside and turned away from the light is in its
                // own shadow: the ray cast towards the light enters the solid. By its shading normal,
                // past FACING_AWAY_NDL: just beyond the terminator the reference, which starts its
                // shadow rays on the smooth surface the normals describe, still finds the facet lit,
                // so there (n.l in (FACING_AWAY_NDL, 0]) the lookup keeps the normal offset of a lit
                // surface, which moves it off the facet as the smooth surface would.
                // A soft light (PCSS of a radius) is hidden from such a surface only where all of it is
                // below the surface's horizon; short of that its filter sees the share above (pcss_taps).
                bool closed_front = skip_on(SKIP_FACING_AWAY) && (pc.flags.x & MATERIAL_CLOSED) != 0u && gl_FrontFacing;
                float ndl = clamp(dot(n, l), -1.0, 1.0);
                bool soft = is_filter(light.shadow_filter, FILTER_PCSS) && sv.light_radius > 0.0;
                bool facing_away = closed_front && (soft ? horizon_c(light, in_world, n, sv.light_radius) <= -1.0 : ndl <= FACING_AWAY_NDL);
                ShadowCoord sc = shadow_coord(sv, in_world, n, closed_front ? abs(ndl) : ndl);
                sc.horizon = closed_front;
                if (sc.inside || facing_away) {
                    // The opaque layer through the kernel or, where the kernel spans fewer than four
                    // pixels, at the pixel's sample positions (shadow_footprint); the transparent
                    // layer through its kernel.
                    shadow_footprint(sc, light, sv, dpdx, dpdy, frame.samples);
                    float s = facing_away ? 1.0 : 1.0 - filter_taps(light, sv, sc, sv.depth_layer, -1.0, false, false).lit;
                    sc.wide = false;
                    float st = 0.0;
                    // s~_t·(B, 1 − A), the transmittance the transparent shadow carries (Taps, shadow.glsl).
                    vec4 share = vec4(0.0);
#ifdef TRANSMITTANCE
                    // Only where a transparent caster can reach the draw in one of the light's views.
                    if (tier == TIER_TRANSMITTED) {
                        // A transparent surface reads its receiver layer, which composes only the
                        // casters before it from the light (so no object tints itself); one without a
                        // layer (the nearest, or past MAX_RECEIVERS) receives no transparent shadow.
                        // Where the opaque layer shadows fully, opaque wins (S10): the transparent layer
                        // cannot change the colour, so it takes no tap.
                        float t_layer = pc.diffuse.a < 1.0 ? receiver_layer(sv, pc.flags.y) : sv.transmittance_layer;
                        bool opaque_wins = (skip_on(SKIP_SHADOWED_TRANSPARENT) || facing_away) && s >= 1.0;
                        bool none = sv.transparent_layer < 0.0 || t_layer < 0.0 || opaque_wins
                            || !sees_transparent(sv, sc, filter_reach(light, sv));
                        float layer = max(sv.transparent_layer, 0.0);
                        Taps tt = filter_taps(light, sv, sc, layer, max(t_layer, 0.0), true, none);
                        st = none ? 0.0 : 1.0 - tt.lit;
                        share = none ? vec4(0.0) : tt.ab;
                    }
#endif
                    // Past a directional light's last cascade its shadow fades out.
                    float fade = cascade_fade(light, in_world);
                    s *= fade;
                    st *= fade;
                    share *= fade;
                    if (frame.debug_mode == DEBUG_CASCADES && is_kind(light, LIGHT_DIRECTIONAL)
                        && light.shadow_view_count > 1u && debug.a == 1.0) {
                        debug = vec4(cascade_colour(view_index - light.first_shadow_view) * (1.0 - 0.6 * s), 0.5);
                    }
                    if (frame.debug_mode == DEBUG_SHADOW_FRACTIONS && i == frame.debug_light) {
                        debug = vec4(s, st, 1.0, 1.0);
                    }
                    // S10 with the corrected weights, (1 − s~_t)·full + s~_t·light_o written with the
                    // share: (1 − s~_t·(1 − A))·full + s~_t·B·unit; with no transparent shadow it is
                    // S8's mix.
                    vec3 unshadowed = t.ambient + t.direct;
#ifdef TRANSMITTANCE
                    if (tier == TIER_TRANSMITTED) {
                        unshadowed = terms_through(light, t, 1.0 - share.a, share.rgb, kd, ks);
                    }
#endif
                    add = s * frame.shadow_ambient_reduce * t.ambient + (1.0 - s) * unshadowed;
                }
            }
        }
    }
    colour += add;
}
#endif

void main() {
    // The pixel's steps on the surface, for shadows finer than a pixel (shadow_footprint); taken
    // here, in uniform control flow and before any discard.
    vec3 dpdx = dFdx(in_world);
    vec3 dpdy = dFdy(in_world);
    vec3 v = safe_normalize(frame.eye.xyz - in_world, vec3(0.0, 0.0, 1.0));
    vec3 n = safe_normalize(in_normal, v);
    // Two-sided surfaces: a back face is lit as seen from the side the camera is on.
    if (!gl_FrontFacing) {
        n = -n;
    }
    vec3 kd = pc.diffuse.rgb;
    vec3 ks = pc.specular.rgb;
#ifdef TEXTURED
    if ((pc.flags.x & MATERIAL_DIFFUSE_TEXTURE) != 0u) {
        kd = texture(diffuse_texture, in_uv).rgb;
    }
    if ((pc.flags.x & MATERIAL_SPECULAR_TEXTURE) != 0u) {
        ks = texture(specular_texture, in_uv).rgb;
    }
#endif
    float alpha = pc.diffuse.a;
#ifdef CUTOUT
    // After the texture lookups, whose implicit derivatives need every lane of the quad. Opaque
    // and multisampled: each sample is kept where the mask keeps it (its coverage bit), and only
    // a fragment covering no sample is discarded; otherwise the test is the threshold itself.
    // Every path writes the sample mask (a path that did not would leave it undefined).
    bool per_sample = (pc.flags.x & MATERIAL_CUTOUT_COVERAGE) != 0u;
    int covered = per_sample ? cutout_sample_mask(in_uv, frame.samples) : -1;
    if (per_sample ? covered == 0 : textureLod(cutout_mask, in_uv, 0.0).r < CUTOUT_THRESHOLD) {
        discard;
    }
    gl_SampleMask[0] = covered;
#endif
    bool blinn = (pc.flags.x & MATERIAL_BLINN_PHONG) != 0u;
    float shininess = pc.specular.a;
    // Only the lights of the fragment's cluster are visited; the others (and the lights the plan
    // culled) are beyond their range here, where a light adds only its ambient, which S1 does
    // not attenuate: the cluster carries their sum. The list holds its unshadowed lights first,
    // visited by a loop without any shadow code (lavapipe would run the filter for every light
    // otherwise: it executes both sides of a branch), then the shadowed ones.
    Cluster cluster = clusters[cluster_of(in_world)];
    vec3 colour = cluster.ambient_rest.rgb * kd;
    vec4 debug = vec4(0.0, 0.0, 0.0, 1.0);
#ifdef SHADOWS
    uint split = cluster.first + cluster.unshadowed;
#else
    uint split = cluster.first + cluster.count;
#endif
    // Where every light has shadow layers no list holds an unshadowed light, and this loop is
    // compiled out (the constant is the scene's, specialisation.glsl).
    for (uint k = cluster.first; has_unshadowed_lights() && k < split; ++k) {
        Light light = lights[cluster_lights[k]];
        if (beyond_range(light, in_world)) {
            colour += light.ambient.rgb * light.ambient.w * kd;
            continue;
        }
        LightTerms t = shade_light(light, light_colours(light, 1.0, vec3(0.0)), in_world, n, v, kd, ks, shininess, blinn);
        colour += t.ambient + t.direct;
    }
#ifdef SHADOWS
    // The shadowed lights: in the SLOTS variants (the pipelines of shadowed draws where the scene
    // has slots and the `light-slots` skip is on, from a renderer's second frame), in light slots
    // (src/render/light_slots.rs), a copy of their code each with its own tier, for the lights
    // the cluster lists, in the list's order, each read from the frame's uniform block; else in
    // the cluster's loop, every one with every shadow feature the variant has. Only those
    // variants hold the slots' code: lavapipe took 2.5 times as long to build every lit pipeline
    // with it behind a branch that the constants make dead.
#ifdef SLOTS
    if ((cluster.slots & 1u) != 0u) {
        shade_shadowed(frame.slot_light_data[0], frame.slot_lights.x, slot_tier(0u), n, v, kd, ks, shininess, blinn, dpdx, dpdy, colour, debug);
    }
    if (LIGHT_SLOTS > 1u && (cluster.slots & 2u) != 0u) {
        shade_shadowed(frame.slot_light_data[1], frame.slot_lights.y, slot_tier(1u), n, v, kd, ks, shininess, blinn, dpdx, dpdy, colour, debug);
    }
    if (LIGHT_SLOTS > 2u && (cluster.slots & 4u) != 0u) {
        shade_shadowed(frame.slot_light_data[2], frame.slot_lights.z, slot_tier(2u), n, v, kd, ks, shininess, blinn, dpdx, dpdy, colour, debug);
    }
    if (LIGHT_SLOTS > 3u && (cluster.slots & 8u) != 0u) {
        shade_shadowed(frame.slot_light_data[3], frame.slot_lights.w, slot_tier(3u), n, v, kd, ks, shininess, blinn, dpdx, dpdy, colour, debug);
    }
#else
    for (uint k = split; k < cluster.first + cluster.count; ++k) {
        uint i = cluster_lights[k];
        shade_shadowed(lights[i], i, TIER_TRANSMITTED, n, v, kd, ks, shininess, blinn, dpdx, dpdy, colour, debug);
    }
#endif
#endif
    if (frame.debug_mode == DEBUG_CASCADES) {
        debug.a = 1.0;
    }
    if (frame.debug_mode == DEBUG_COVERAGE) {
        debug = vec4(1.0);
    }
    if (frame.debug_mode == DEBUG_CLUSTERS) {
        // A heat map of the lights visited (blue 0, green 8, red 16 and more), the count in alpha.
        float t = min(float(cluster.count) / 16.0, 1.0);
        debug = vec4(clamp(2.0 * t - 1.0, 0.0, 1.0), 1.0 - abs(2.0 * t - 1.0), clamp(1.0 - 2.0 * t, 0.0, 1.0), float(cluster.count));
    }
    // The largest half float: a brighter HDR value would round to infinity in the RGBA16F target
    // on some GPUs (lavapipe clamps), and the MSAA resolve would spread it.
    colour = min(colour, vec3(65504.0));
    out_colour = frame.debug_mode != DEBUG_OFF ? debug : vec4(colour, alpha);
}
