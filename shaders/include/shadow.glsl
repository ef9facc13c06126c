// S7-S12: shadow lookups in the one depth-image array, filtered into the shadow fraction s~ (S8),
// and the transparent-shadow fraction s~_t with the transmittance (A, B) of S9 (TRANSMITTANCE).
// Included by lit.frag when SHADOWS is defined. Depth is reversed (1 near the light, 0 at the far
// plane) and the comparison sampler returns 1 where the fragment is at least as near as the
// stored depth: 1 = lit.

#include "shadow_view.glsl"

layout(std430, set = SET_SHADOW, binding = BINDING_SHADOW_VIEWS) readonly buffer ShadowViewData {
    ShadowView shadow_views[];
};
layout(set = SET_SHADOW, binding = BINDING_SHADOW_MAP) uniform sampler2DArrayShadow shadow_map;
layout(set = SET_SHADOW, binding = BINDING_SHADOW_DEPTH) uniform sampler2DArray shadow_depth;
#ifdef TRANSMITTANCE
layout(set = SET_SHADOW, binding = BINDING_TRANSMITTANCE) uniform sampler2DArray transmittance_map;
#endif

// The filter footprint never exceeds this many texels (constants.rs MAX_FILTER_RADIUS_TEXELS:
// the view margin less the bilinear tap and normal offset), so taps stay inside the margin.
const float MAX_FILTER_RADIUS = float(MAX_FILTER_RADIUS_TEXELS);

// Tap i of n on a Vogel (golden-angle) disc of unit radius, rotated by `angle`. Computed rather
// than read from a constant array: a dynamically indexed array becomes per-invocation scratch
// memory on some drivers (lavapipe), which cost more than the taps themselves.
vec2 disc_tap(int i, int n, float angle) {
    float r = sqrt((float(i) + 0.5) / float(n));
    float a = float(i) * 2.39996323 + angle;
    return r * vec2(cos(a), sin(a));
}

// Which view of `light` covers p: the cube face of p's major axis for point lights (compiled out
// when the scene has none).
uint shadow_view_index(Light light, vec3 p) {
    if (is_kind(light, LIGHT_POINT) && light.shadow_view_count == POINT_LIGHT_VIEWS) {
        vec3 d = p - light.position.xyz;
        vec3 a = abs(d);
        uint face;
        if (a.x >= a.y && a.x >= a.z) {
            face = d.x > 0.0 ? 0u : 1u;
        } else if (a.y >= a.z) {
            face = d.y > 0.0 ? 2u : 3u;
        } else {
            face = d.z > 0.0 ? 4u : 5u;
        }
        return light.first_shadow_view + face;
    }
    return light.first_shadow_view;
}

struct ShadowCoord {
    vec2 uv;
    float depth;
    // Distance along the view axis (perspective) and world size of one texel there.
    float distance;
    float texel_world;
    // Receiver plane (see receiver_plane): the receiver's own depth change per unit of uv.
    vec2 dz_duv;
    bool inside;
};

float view_distance(ShadowView sv, float depth) {
    return depth_to_distance(depth, sv.near, sv.far, sv.perspective != 0u);
}

// World-space step `d` at the point with clip coordinates `c` (ndc = c.xyz / c.w), as a step in
// (uv, depth): the projection's Jacobian there.
vec3 shadow_step(ShadowView sv, vec4 c, vec3 ndc, vec3 d) {
    vec4 dc = sv.view_proj * vec4(d, 0.0);
    vec3 dn = (dc.xyz - ndc * dc.w) / c.w;
    return vec3(dn.xy * (0.5 * sv.uv_scale), dn.z);
}

// Receiver-plane depth bias (Isidoro, "Receiver plane depth bias", GDC 2006; Microsoft's
// CascadedShadowMaps11 sample): a filter tap `o` away (in uv) from the centre compares against
// the receiver's own depth there, depth + dot(dz_duv, o), instead of the centre's depth, so a
// wide filter on a receiver sloped against the light neither sees its own slope (acne) nor needs
// a rasteriser bias as wide as its footprint (peter-panning). The plane is the receiver's tangent
// plane (normal n) through the lookup point, mapped into this view through the projection's
// Jacobian there: a projective map keeps planes planar, so on a planar receiver the gradient is
// exact over the whole footprint. Isidoro takes the plane from screen-space derivatives instead;
// the normal needs no derivatives (so no uniform control flow, no helper lanes, and no trouble
// where neighbouring pixels pick different cube faces) and follows a smooth surface's tangent.
vec2 receiver_plane(ShadowView sv, vec4 c, vec3 ndc, vec3 n) {
    vec3 t1 = normalize(cross(n, abs(n.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0)));
    vec3 t2 = cross(n, t1);
    vec3 a = shadow_step(sv, c, ndc, t1);
    vec3 b = shadow_step(sv, c, ndc, t2);
    float det = a.x * b.y - a.y * b.x;
    // A receiver seen edge-on by the light projects to a line: no plane to follow (and no
    // light on it either); the rasteriser's slope bias alone applies there.
    if (!(abs(det) > 1e-4 * length(a.xy) * length(b.xy))) {
        return vec2(0.0);
    }
    return vec2(a.z * b.y - b.z * a.y, a.x * b.z - b.x * a.z) / det;
}

ShadowCoord shadow_coord(ShadowView sv, vec3 p, vec3 n, float ndl) {
    vec4 c0 = sv.view_proj * vec4(p, 1.0);
    float dist = sv.perspective != 0u ? max(c0.w, 0.0) : 1.0;
    float texel = sv.texel_size * dist;
    // Normal offset (S11): move the lookup off the surface by a number of shadow texels scaled
    // by sin(angle to the light): nothing where the light is head-on (no acne there, and no shift
    // of the shadow), a full texel count at grazing angles where the depth slope is largest.
    float sin_theta = sqrt(max(1.0 - ndl * ndl, 0.0));
    vec4 c = sv.view_proj * vec4(p + n * (sv.normal_offset * texel * sin_theta), 1.0);
    ShadowCoord sc;
    vec3 ndc = c.xyz / max(abs(c.w), 1e-30);
    // Outside the frustum or beyond the far plane: lit (S12).
    sc.inside = c.w > 0.0 && abs(ndc.x) <= 1.0 && abs(ndc.y) <= 1.0 && ndc.z >= 0.0;
    sc.uv = (ndc.xy * 0.5 + 0.5) * sv.uv_scale;
    // Between the light and its near plane nothing can occlude: clamp to the nearest depth.
    sc.depth = min(ndc.z, 1.0);
    sc.distance = sv.perspective != 0u ? max(c.w, 0.0) : view_distance(sv, clamp(ndc.z, 0.0, 1.0));
    sc.texel_world = texel;
    sc.dz_duv = receiver_plane(sv, c, ndc, n);
    return sc;
}

float interleaved_gradient_noise(vec2 xy) {
    return fract(52.9829189 * fract(dot(xy, vec2(0.06711056, 0.00583715))));
}

// What a filter accumulates: the lit fraction of its taps and, for the transparent layer, the
// transmittance (A, B) of S9 averaged over the taps that are behind a transparent surface,
// weighted by how far behind (so light_o is the colour inside the transparent shadow even at its
// penumbra, where the centre texel alone may already be outside the object).
struct Taps {
    float lit;
    vec4 ab;
    float weight;
};

// The receiver's own depth at `uv` on its plane through the lookup point, kept between the near
// plane (nearer, nothing can occlude) and the far plane (a tap whose plane runs past the far
// plane must still read an empty texel, depth 0, as lit).
float receiver_depth(ShadowCoord sc, vec2 uv) {
    return clamp(sc.depth + dot(sc.dz_duv, uv - sc.uv), 0.0, 1.0);
}

void add_tap(inout Taps t, ShadowCoord sc, vec2 uv, float layer, float t_layer) {
    float lit = texture(shadow_map, vec4(uv, layer, receiver_depth(sc, uv)));
    t.lit += lit;
#ifdef TRANSMITTANCE
    float w = 1.0 - lit;
    if (t_layer >= 0.0 && w > 0.0) {
        t.ab += w * textureLod(transmittance_map, vec3(uv, t_layer), 0.0);
        t.weight += w;
    }
#endif
}

// 16 taps on a disc of radius `radius` texels, rotated per pixel. The four outermost taps (at
// golden-angle steps, so in four different directions) go first: when they agree the fragment
// is far from any edge and the other twelve are skipped (early bail-out).
Taps poisson_taps(ShadowCoord sc, float layer, float radius, float res, float t_layer) {
    float angle = 6.2831853 * interleaved_gradient_noise(gl_FragCoord.xy);
    Taps t = Taps(0.0, vec4(0.0), 0.0);
    for (int i = 12; i < 16; ++i) {
        add_tap(t, sc, sc.uv + disc_tap(i, 16, angle) * (radius / res), layer, t_layer);
    }
    if (t.lit == 0.0 || t.lit == 4.0) {
        t.lit /= 4.0;
        return t;
    }
    for (int i = 0; i < 12; ++i) {
        add_tap(t, sc, sc.uv + disc_tap(i, 16, angle) * (radius / res), layer, t_layer);
    }
    t.lit /= 16.0;
    return t;
}

// PCSS (Fernando 2005): average blocker depth over the light's footprint, then a Poisson filter
// as wide as the penumbra that a light of `radius` would cast from there.
Taps pcss_taps(ShadowView sv, ShadowCoord sc, float layer, float res, float t_layer) {
    float radius = sv.light_radius;
    float search = clamp(radius / max(sc.texel_world, 1e-30), 1.0, MAX_FILTER_RADIUS);
    float angle = 6.2831853 * interleaved_gradient_noise(gl_FragCoord.xy);
    float blockers = 0.0;
    float blocker_depth = 0.0;
    for (int i = 0; i < 16; ++i) {
        vec2 o = disc_tap(i, 16, angle) * (search / res);
        float d = textureLod(shadow_depth, vec3(sc.uv + o, layer), 0.0).r;
        if (d > receiver_depth(sc, sc.uv + o)) {
            blockers += 1.0;
            blocker_depth += d;
        }
    }
    if (blockers == 0.0) {
        return Taps(1.0, vec4(0.0), 0.0);
    }
    float d_blocker = view_distance(sv, blocker_depth / blockers);
    float d_receiver = sc.distance;
    float penumbra_world = sv.perspective != 0u
        ? radius * max(d_receiver - d_blocker, 0.0) / max(d_blocker, 1e-30)
        : radius * max(d_receiver - d_blocker, 0.0);
    float filter_radius = clamp(penumbra_world / max(sc.texel_world, 1e-30), 1.0, MAX_FILTER_RADIUS);
    return poisson_taps(sc, layer, filter_radius, res, t_layer);
}

// The light's filter over `layer` at sc: the lit fraction 1 - s~ and, when `t_layer` >= 0 (a
// transmittance colour layer), the (A, B) accumulated over the transparent-shadow taps. Filters
// no shadowed light of the scene uses compile out (is_filter, specialisation.glsl).
Taps filter_taps(Light light, ShadowView sv, ShadowCoord sc, float layer, float t_layer) {
    float res = sv.resolution;
    uint filter_kind = light.shadow_filter;
    float size = light.filter_size;
    if (is_filter(filter_kind, FILTER_HARD)) {
        // A texel centre: the bilinear comparison there is exactly one texel's.
        Taps t = Taps(0.0, vec4(0.0), 0.0);
        add_tap(t, sc, (floor(sc.uv * res) + 0.5) / res, layer, t_layer);
        return t;
    }
    if (is_filter(filter_kind, FILTER_PCF)) {
        int r = int(size) / 2;
        // The four corners first: when they agree, the whole kernel does (away from edges).
        Taps corners = Taps(0.0, vec4(0.0), 0.0);
        for (int c = 0; c < 4; ++c) {
            vec2 o = vec2((c & 1) == 0 ? -r : r, (c & 2) == 0 ? -r : r);
            add_tap(corners, sc, sc.uv + o / res, layer, t_layer);
        }
        if (r > 0 && (corners.lit == 0.0 || corners.lit == 4.0)) {
            corners.lit /= 4.0;
            return corners;
        }
        Taps t = Taps(0.0, vec4(0.0), 0.0);
        for (int y = -r; y <= r; ++y) {
            for (int x = -r; x <= r; ++x) {
                add_tap(t, sc, sc.uv + vec2(x, y) / res, layer, t_layer);
            }
        }
        float side = float(2 * r + 1);
        t.lit /= side * side;
        return t;
    }
    if (is_filter(filter_kind, FILTER_PCSS)) {
        return pcss_taps(sv, sc, layer, res, t_layer);
    }
    if ((USED_SHADOW_FILTERS & (1u << FILTER_POISSON)) != 0u) {
        return poisson_taps(sc, layer, min(size, MAX_FILTER_RADIUS), res, t_layer);
    }
    // Only reached by a filter the specialisation says no light uses: never.
    return Taps(1.0, vec4(0.0), 0.0);
}
