// S7-S12: shadow lookups in the one depth-image array, filtered into the shadow fraction s~ (S8),
// and the transparent-shadow fraction s~_t with the transmittance (A, B) of S9 it carries (TRANSMITTANCE).
// Included by lit.frag when SHADOWS is defined. Depth is reversed (1 near the light, 0 at the far
// plane) and the comparison sampler returns 1 where the fragment is at least as near as the
// stored depth: 1 = lit.

#include "shadow_view.glsl"
#include "hierarchy_atlas.glsl"

// A uniform block, not a storage buffer: lavapipe reads a storage buffer lane by lane behind a
// branch each, a uniform block with one gather (constants.rs BINDING_SHADOW_VIEWS).
layout(std140, set = SET_SHADOW, binding = BINDING_SHADOW_VIEWS) uniform ShadowViewData {
    ShadowView shadow_views[MAX_SHADOW_VIEWS];
};
layout(set = SET_SHADOW, binding = BINDING_SHADOW_MAP) uniform sampler2DArrayShadow shadow_map;
layout(set = SET_SHADOW, binding = BINDING_SHADOW_DEPTH) uniform sampler2DArray shadow_depth;
layout(set = SET_SHADOW, binding = BINDING_SHADOW_HIERARCHY) uniform sampler2DArray shadow_minmax;
#ifdef TRANSMITTANCE
layout(set = SET_SHADOW, binding = BINDING_TRANSMITTANCE) uniform sampler2DArray transmittance_map;
#endif

// The filter footprint never exceeds this many texels (constants.rs MAX_FILTER_RADIUS_TEXELS:
// the view margin less the bilinear tap and normal offset), so taps stay inside the margin.
const float MAX_FILTER_RADIUS = float(MAX_FILTER_RADIUS_TEXELS);

// Per-pixel noise in [0, 1) (Jimenez 2014, interleaved gradient noise): Poisson's rotation, the
// cascades' dithered hand-over.
float interleaved_gradient_noise(vec2 xy) {
    return fract(52.9829189 * fract(dot(xy, vec2(0.06711056, 0.00583715))));
}

// A fragment's view depth, the depth cascade splits are in (src/render/cascades.rs).
float view_depth(vec3 p) {
    return dot(p - frame.eye.xyz, frame.view_forward.xyz);
}

// A directional light's cascade for p: the one whose slice of the view depth holds p, except
// that across each cascade's band (the last BAND of its slice) a growing share of the pixels
// takes the next, chosen by per-pixel noise so that the hand-over is a dither, not a seam, at
// the cost of one filter per fragment.
uint cascade_of(Light light, vec3 p) {
    float depth = view_depth(p);
    float noise = interleaved_gradient_noise(gl_FragCoord.xy);
    uint index = 0u;
    for (uint k = 0u; k + 1u < light.shadow_view_count; ++k) {
        vec4 c = shadow_views[light.first_shadow_view + k].cascade;
        index += (depth - c.x) / max(c.y - c.x, 1e-30) > noise ? 1u : 0u;
    }
    return light.first_shadow_view + index;
}

// The share of a cascaded light's shadow that remains at p: 1 up to its last cascade's band,
// falling to 0 at the shadow distance (beyond it the light is unshadowed, with no edge).
float cascade_fade(Light light, vec3 p) {
    if (!is_kind(light, LIGHT_DIRECTIONAL) || light.shadow_view_count <= 1u) {
        return 1.0;
    }
    vec4 c = shadow_views[light.first_shadow_view + light.shadow_view_count - 1u].cascade;
    return clamp((c.y - view_depth(p)) / max(c.y - c.x, 1e-30), 0.0, 1.0);
}

// Which view of `light` covers p: the cube face of p's major axis for point lights and wide spots
// (compiled out when the scene has neither), a directional light's cascade.
uint shadow_view_index(Light light, vec3 p) {
    if (is_kind(light, LIGHT_DIRECTIONAL) && light.shadow_view_count > 1u) {
        return cascade_of(light, p);
    }
    if (has_face_views(light)) {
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

// Whether the shadow skip `skip` is on (SHADOW_SKIPS, a specialisation constant).
bool skip_on(uint skip) {
    return (SHADOW_SKIPS & skip) != 0u;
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
    // The lookup point in the world (the normal offset applied) and the receiver's normal: PCSS
    // taps that leave a point light's face find their own face from them (cube_tap).
    vec3 world;
    vec3 normal;
    // A closed solid's front face: the light's points below its tangent plane are hidden by the
    // solid itself (horizon_c); set by the caller, false from shadow_coord.
    bool horizon;
    // Looked up at the pixel's four sample positions instead of through the kernel (set by
    // shadow_footprint, false from shadow_coord): the pixel's steps to the next pixel as uv
    // steps in the view, and the uv of the view's square's first and last texel centres.
    bool wide;
    vec2 uv_x;
    vec2 uv_y;
    // The lookup point's clip coordinates in the view (shadow_footprint's Jacobian is taken there).
    vec4 clip;
    // The centres of the view's square's first and last texels, which the samples are kept
    // between (a bilinear tap past them would mix in the border, read as lit).
    vec2 uv_limits;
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
// A unit vector across the unit vector `axis` (with cross(axis, it), a basis of the plane across
// it): the receiver plane's tangents, a point light's tap disc (cube_tap, pcss_taps).
vec3 across_axis(vec3 axis) {
    return normalize(cross(axis, abs(axis.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0)));
}

vec2 receiver_plane(ShadowView sv, vec4 c, vec3 ndc, vec3 n) {
    vec3 t1 = across_axis(n);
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
    // A surface turned away from the light gets none: along its normal the lookup would leave
    // the silhouette of the very object that shadows it (the dark side of a pillar read as lit).
    float sin_theta = ndl > 0.0 ? sqrt(max(1.0 - ndl * ndl, 0.0)) : 0.0;
    vec3 lookup = p + n * (sv.normal_offset * texel * sin_theta);
    vec4 c = sv.view_proj * vec4(lookup, 1.0);
    ShadowCoord sc;
    sc.world = lookup;
    sc.normal = n;
    vec3 ndc = c.xyz / max(abs(c.w), 1e-30);
    // Outside the frustum or beyond the far plane: lit (S12).
    sc.inside = c.w > 0.0 && abs(ndc.x) <= 1.0 && abs(ndc.y) <= 1.0 && ndc.z >= 0.0;
    sc.uv = (ndc.xy * 0.5 + 0.5) * sv.uv_scale;
    // Between the light and its near plane nothing can occlude: clamp to the nearest depth.
    sc.depth = min(ndc.z, 1.0);
    sc.distance = sv.perspective != 0u ? max(c.w, 0.0) : view_distance(sv, clamp(ndc.z, 0.0, 1.0));
    sc.texel_world = texel;
    sc.dz_duv = receiver_plane(sv, c, ndc, n);
    sc.horizon = false;
    sc.wide = false;
    sc.uv_x = vec2(0.0);
    sc.uv_y = vec2(0.0);
    sc.clip = c;
    sc.uv_limits = vec2(0.5, sv.uv_scale * sv.resolution - 0.5) / sv.resolution;
    return sc;
}

// A sphere light of `radius` (a directional light's disc, `radius` = tan of its angular radius)
// seen from p on a closed solid whose tangent plane has normal n: the light's points below that
// plane are hidden by the solid itself, as the reference's shadow rays into the solid find. As
// the light's disc (the lateral plane through its centre, across the direction to it) the visible
// points are those q of the unit disc with dot(q, n across the disc) > -c, for the c returned:
// c ≥ 1 sees the whole light, c ≤ -1 none of it (lit.frag's facing-away test for soft lights).
float horizon_c(Light light, vec3 p, vec3 n, float radius) {
    vec3 to = is_kind(light, LIGHT_DIRECTIONAL) ? -light.direction.xyz : light.position.xyz - p;
    float d = length(to);
    float ndl = d > 0.0 ? clamp(dot(n, to) / d, -1.0, 1.0) : 1.0;
    float sin_a = is_kind(light, LIGHT_DIRECTIONAL) ? radius : radius / max(d, 1e-30);
    float across = sqrt(max(1.0 - ndl * ndl, 0.0)) * sin_a;
    return across > 0.0 ? ndl / across : (ndl >= 0.0 ? 1.0 : -1.0);
}

// Where the shadow is looked up in a pixel: through the filter's kernel at its centre or, where
// the pixel's footprint in the layer (its steps to the next pixel on the receiver, dpdx and dpdy,
// through the view's projection: the longer of the two, in texels) is more than a quarter of the
// kernel wide (the kernel spans fewer than four pixels), one tap at each of the main pass's four
// MSAA sample positions (footprint_uv): there a PCF kernel's work, hiding the texels' steps, is
// done by the samples (its texels are under two thirds of a pixel for PCF 5), which also average
// the shadow over the pixel as its coverage is averaged (far ground, a grazing view, a small
// image), where one lookup at the centre aliases and the kernel blurs. A PCF sample is one
// bilinear tap, a hard one a texel centre's comparison (still hard). Hard and PCF filters only:
// PCSS's kernel is the light's penumbra, not a texel filter, and Poisson keeps its disc. One
// sample per pixel (the visibility images of `compare --shadow` sample the pixel's centre) keeps
// the kernel. The samples step from the centre's uv by the pixel's uv steps (the projection's
// Jacobian at the centre: first order, exact for a directional light's orthographic view), in
// the filter's own loop (lavapipe runs a loop of no trips once).
// A quarter of the kernel: measured on the bench scenes at 128×72 (docs/ACCURACY.md, "Shadows
// finer than a pixel").
const float FOOTPRINT_SHARE = 0.25;

void shadow_footprint(inout ShadowCoord sc, Light light, ShadowView sv, vec3 dpdx, vec3 dpdy, uint samples) {
    vec3 ndc = sc.clip.xyz / max(abs(sc.clip.w), 1e-30);
    sc.uv_x = shadow_step(sv, sc.clip, ndc, dpdx).xy;
    sc.uv_y = shadow_step(sv, sc.clip, ndc, dpdy).xy;
    float footprint = max(length(sc.uv_x), length(sc.uv_y)) * sv.resolution;
    uint kind = light.shadow_filter;
    bool hard = is_filter(kind, FILTER_HARD);
    float kernel = hard ? 1.0 : float(int(light.filter_size) / 2 * 2 + 2);
    sc.wide = skip_on(SKIP_FOOTPRINT_SAMPLES) && samples == 4u && (hard || is_filter(kind, FILTER_PCF))
        && footprint > FOOTPRINT_SHARE * kernel;
}

// The uv of sample k of the pixel (the standard 4× pattern, Vulkan's standard sample locations,
// y down: (0.375, 0.125), (0.875, 0.375), (0.125, 0.625), (0.625, 0.875) in the pixel; computed,
// not read from an array: a dynamically indexed array is scratch memory on lavapipe) on the
// receiver, kept between the centres of the view's square's edge texels: a sample past them
// would read another view's texels or, half of its bilinear tap, the border, which reads as lit
// (light leaked along a point light's face seams in the stress suite's closed cube). Its depth is
// the receiver plane's there (receiver_depth), as a kernel tap's.
vec2 footprint_uv(ShadowCoord sc, int k) {
    vec2 o = vec2(((k & 1) != 0 ? 0.375 : -0.125) - ((k & 2) != 0 ? 0.25 : 0.0), -0.375 + 0.25 * float(k));
    return clamp(sc.uv + o.x * sc.uv_x + o.y * sc.uv_y, vec2(sc.uv_limits.x), vec2(sc.uv_limits.y));
}

// The share of the unit disc where dot(q, dir) > -c (dir a unit vector): the light's visible
// share above a closed receiver's horizon (horizon_c).
float horizon_share(float c) {
    float x = clamp(c, -1.0, 1.0);
    return 1.0 - (acos(x) - x * sqrt(max(1.0 - x * x, 0.0))) / 3.14159265;
}

// How the filters below are built for a CPU rasteriser as well as a GPU: lavapipe (llvmpipe)
// runs a fragment shader on eight fragments at once and executes both sides of every `if` for
// all of them, with the inactive ones masked; only a loop stops early, once no fragment of the
// eight needs another iteration (after at least one). So an early-out saves nothing there unless
// it shortens a loop: every tap below is taken in a loop whose bound drops to nothing where the
// result is already known (the hierarchy decided it, or the caller needs none), and the options
// (SHADOW_SKIPS) are specialisation constants, so an option that is off leaves no code behind.

// What a filter returns: the lit fraction of its taps and, for the transparent layer, what S10's
// mix needs of the transmittance (A, B) of S9: s~_t·(B, 1 − A), the kernel's mean over its taps
// of each tap's shadowed share times the (B, 1 − A) of the transparent texels under it (add_tap),
// weighted as the lit fraction is. So at a transparent shadow's penumbra the colour is the
// object's own, in the share of the kernel behind it, with no identity (the array's clear value)
// mixed in, and a receiver nearer the light than the object takes none of it.
// `open`: on the transparent layer, how far the taps are from wholly behind transparent casters:
// the sum over them of weight × (the share of their texels empty + the share not nearer the
// light than the receiver), 0 exactly where every tap is behind them; divided like `lit`.
// `shadowed`, `peak`, `peak_cover` and `peak_uv`: on the transparent layer, the sum of weight ×
// the tap's shadowed share, and the tap where that product is largest, with the share of its
// texels the objects cover: the colour is read there once, after the taps (transmitted_colour).
struct Taps {
    float lit;
    vec4 ab;
    float open;
    float shadowed;
    float peak;
    float peak_cover;
    vec2 peak_uv;
};

Taps no_taps() {
    return Taps(0.0, vec4(0.0), 0.0, 0.0, 0.0, 1.0, vec2(0.0));
}

// The receiver's own depth at `uv` on its plane through the lookup point, kept between the near
// plane (nearer, nothing can occlude) and the far plane (a tap whose plane runs past the far
// plane must still read an empty texel, depth 0, as lit).
float receiver_depth(ShadowCoord sc, vec2 uv) {
    return clamp(sc.depth + dot(sc.dz_duv, uv - sc.uv), 0.0, 1.0);
}

// One bilinear comparison tap of weight `weight`; on the transparent layer (`t_layer`, a
// transmittance colour layer) also its shadowed share, for Taps.ab (transmitted_colour).
// `transparent` is a constant at every call, so the opaque filters carry no transmittance code.
// On the transparent layer both comparisons (with the receiver, and with the far plane for the
// share the objects cover) come from one gather of the tap's four stored depths, weighted as the
// bilinear comparison weighs them: lavapipe renders the same image to the bit with 1 % fewer
// instructions per frame on the default scene (docs/PERF.md, "Instructions per frame").
void add_tap(inout Taps t, ShadowCoord sc, vec2 uv, float layer, float t_layer, bool transparent, float weight) {
#ifdef TRANSMITTANCE
    if (transparent) {
        float ref = receiver_depth(sc, uv);
        // Texels (i0, j1), (i1, j1), (i1, j0), (i0, j0) of the bilinear footprint, in gather order.
        vec4 z = textureGather(shadow_depth, vec3(uv, layer), 0);
        vec2 f = fract(uv * vec2(textureSize(shadow_depth, 0).xy) - 0.5);
        vec4 w = vec4((1.0 - f.x) * f.y, f.x * f.y, f.x * (1.0 - f.y), (1.0 - f.x) * (1.0 - f.y));
        float lit = dot(w, step(z, vec4(ref)));
        // The share of empty texels (depth 0, the far plane), which read as lit.
        float empty = dot(w, step(z, vec4(0.0)));
        float shadowed = weight * (1.0 - lit);
        t.lit += weight * lit;
        t.shadowed += shadowed;
        bool peak = shadowed > t.peak;
        t.peak = peak ? shadowed : t.peak;
        t.peak_cover = peak ? 1.0 - empty : t.peak_cover;
        t.peak_uv = peak ? uv : t.peak_uv;
        t.open += weight * (empty + lit);
        return;
    }
#endif
    t.lit += weight * texture(shadow_map, vec4(uv, layer, receiver_depth(sc, uv)));
}

// The colour the transparent taps transmit, Taps.ab before the filter divides it by its total
// weight: their summed shadowed share times the (B, 1 − A) of the transparent texels under the
// tap that is most shadowed, read once there. The transmittance array is cleared to the identity
// (B, A) = (0, 1), which is 0 as (B, 1 − A), so a bilinear read returns the mean of the
// transparent texels under the tap times the share of them the objects cover; dividing by that
// share leaves their mean. Every object's colour is one constant (transmit.frag), so wherever
// the taps see one composition of casters this is the kernel's mean of each tap's colour in its
// shadowed share, which a read per tap gave, with one read instead of one per tap (nine for PCF
// 5: docs/PERF.md, "One colour read per transparent filter"); where two compositions meet inside
// the kernel the most shadowed tap's is taken rather than their mean.
void transmitted_colour(inout Taps t, float t_layer, bool transparent) {
#ifdef TRANSMITTANCE
    if (transparent) {
        vec4 ba = textureLod(transmittance_map, vec3(t.peak_uv, t_layer), 0.0);
        t.ab = (t.shadowed / max(t.peak_cover, 1e-6)) * vec4(ba.rgb, 1.0 - ba.a);
    }
#endif
}

// Where every tap of a filter that took them (`taken`) is wholly behind the transparent casters,
// the colour they transmit is the bilinear (B, 1 − A) at the filter's centre rather than the
// kernel's mean of it: the kernel is there to soften the comparison's edge, which is not in it,
// and the colour's own edges (panes of two colours) stay as sharp as the layer holds them, as
// the reference's rays see them. It is also what the transparent layer's hierarchy reads in one
// tap where it shows the whole footprint behind its casters (decide), so that early-out is
// exact, and a frame whose chain is stale renders what one with a current chain renders. As the
// taps open (near the casters' outline, where the kernel's mean carries the penumbra's colour),
// the centre's colour gives way to the mean, fully once an eighth of the kernel's weight is open
// (BEHIND_GAIN): continuous, so a lookup moved by rounding moves the colour by as little.
const float BEHIND_GAIN = 8.0;

void behind_at_centre(inout Taps t, ShadowCoord sc, float t_layer, bool transparent, bool taken, float total) {
#ifdef TRANSMITTANCE
    if (transparent && taken) {
        vec4 ba = textureLod(transmittance_map, vec3(sc.uv, t_layer), 0.0);
        float open = t.open / total;
        float centre = clamp(1.0 - BEHIND_GAIN * open, 0.0, 1.0);
        // The centre's colour in the share of the kernel still behind the casters, as the mean
        // carries each tap's in its shadowed share.
        vec4 at_centre = vec4(ba.rgb, 1.0 - ba.a) * max(1.0 - open, 0.0);
        // Selected, not mixed, behind every tap: mix(x, y, 1) may round to other than y, and the
        // one-tap early-out must give exactly what the kernel gives.
        t.ab = centre == 1.0 ? at_centre : mix(t.ab, at_centre, centre);
    }
#endif
}

// --- The min/max hierarchy (src/render/shadow/hierarchy.rs) ---------------------------------

const int FOOTPRINT_MIXED = 0;
const int FOOTPRINT_LIT = 1;
const int FOOTPRINT_SHADOWED = 2;

// The farthest (x) and nearest (y) stored depth over depth texels [lo, hi] of `layer` (reversed
// Z: x is the smallest value, y the largest), from the 2×2 texels of the first level whose
// blocks (2^(k+1) texels) are at least as wide as the range, so that two of them cover it.
vec2 stored_range(float layer, ivec2 lo, ivec2 hi, int res) {
    ivec2 a = max(lo, ivec2(0));
    ivec2 b = min(hi, ivec2(res - 1));
    int w = max(b.x - a.x, b.y - a.y) + 1;
    // The atlas is as tall as level 0 (hierarchy_atlas.glsl).
    int base = textureSize(shadow_minmax, 0).y;
    int k = clamp(findMSB(max(w - 1, 0)), 0, findMSB(base));
    // A level's last texel also covers the remainder of an odd side: clamp onto it.
    ivec2 last = ivec2(hierarchy_level_side(k, base) - 1);
    ivec2 origin = hierarchy_level_origin(k, base);
    ivec2 p = origin + min(a >> (k + 1), last);
    ivec2 q = origin + min(b >> (k + 1), last);
    // q is p or its neighbour on each axis: two gathers (farthest, nearest) of the 2×2 texels from
    // p, the neighbours' values kept only where q is the neighbour (past a level's last texel the
    // gather reads another level's, or the edge, and q is p there).
    vec3 at = vec3((vec2(p) + 1.0) / vec2(textureSize(shadow_minmax, 0).xy), layer);
    // Gather order: (p.x, p.y + 1), (p.x + 1, p.y + 1), (p.x + 1, p.y), p.
    vec4 far4 = textureGather(shadow_minmax, at, 0);
    vec4 near4 = textureGather(shadow_minmax, at, 1);
    bvec2 two = greaterThan(q, p);
    bvec4 keep = bvec4(two.y, two.x && two.y, two.x, true);
    vec4 far_kept = mix(vec4(far4.w), far4, keep);
    vec4 near_kept = mix(vec4(near4.w), near4, keep);
    vec2 r = vec2(min(min(far_kept.x, far_kept.y), min(far_kept.z, far_kept.w)),
                  max(max(near_kept.x, near_kept.y), max(near_kept.z, near_kept.w)));
    // Taps past the array's edge read the border, depth 0: nothing there occludes.
    if (any(lessThan(lo, ivec2(0))) || any(greaterThan(hi, ivec2(res - 1)))) {
        r.x = 0.0;
    }
    return r;
}

// Whether every bilinear tap within `radius` texels of sc (each axis) compares lit, every one
// shadowed, or neither: the receiver's depth range over the footprint (its plane, clamped as
// receiver_depth clamps it) against the stored range there. Exact up to `TIE`: where a stored
// depth is within it of the receiver's, the taps decide.
int footprint_class(ShadowCoord sc, float layer, float radius, float res) {
    const float TIE = 1e-6;
    vec2 c = sc.uv * res;
    ivec2 lo = ivec2(floor(c - radius - 0.5));
    ivec2 hi = ivec2(floor(c + radius - 0.5)) + 1;
    vec2 stored = stored_range(layer, lo, hi, int(res));
    // Taps sit within radius + 1 texels of the centre (a weighted tap may be a texel out).
    float spread = (abs(sc.dz_duv.x) + abs(sc.dz_duv.y)) * (radius + 1.0) / res;
    float farthest = clamp(sc.depth - spread, 0.0, 1.0);
    float nearest = clamp(sc.depth + spread, 0.0, 1.0);
    // An empty footprint (nothing drawn there, depth 0) reads as lit whatever the receiver's depth.
    if (stored.y <= 0.0 || farthest - TIE >= stored.y) {
        return FOOTPRINT_LIT;
    }
    if (nearest + TIE < stored.x) {
        return FOOTPRINT_SHADOWED;
    }
    return FOOTPRINT_MIXED;
}

// What a filter needs to know before its taps: whether they are needed at all, and if not, the
// result. `skip` (the caller needs no result) reads as lit. On the transparent-depth layer
// (SKIP_TRANSPARENT_HIERARCHY, after `sees_transparent`'s box test) a lit footprint, with no
// transparent caster before the receiver, needs no tap either (exact: every tap would add
// nothing); a shadowed one, wholly behind transparent casters, needs the colour they transmit
// but not the comparisons, so it takes one tap at the centre (`one`), which is what the kernel
// gives there too (behind_at_centre): exact as well.
struct Decision {
    bool decided;
    float lit;
    bool one;
};

Decision decide(ShadowCoord sc, float layer, float radius, float res, bool transparent, bool skip) {
    Decision d = Decision(skip, 1.0, false);
    bool on = transparent ? skip_on(SKIP_TRANSPARENT_HIERARCHY) : skip_on(SKIP_SHADOW_HIERARCHY);
    if (on && (frame.skips & SKIP_HIERARCHY_BUILT) != 0u && !skip) {
        int kind = footprint_class(sc, layer, radius, res);
        d.decided = kind == FOOTPRINT_LIT || (!transparent && kind == FOOTPRINT_SHADOWED);
        d.lit = kind == FOOTPRINT_LIT ? 1.0 : 0.0;
        d.one = transparent && kind == FOOTPRINT_SHADOWED;
    }
    return d;
}

// The widest PCSS kernel and blocker search, as a share of the layer's side: a light whose
// penumbra would be wider (a radius larger than its distance to the caster) gets this.
const float PCSS_WIDEST = 0.25;

// The farthest, in texels each way, a filter of `light` reads from its centre: the PCF kernel's
// half side, Poisson's radius or the widest PCSS kernel, plus the bilinear tap.
float filter_reach(Light light, ShadowView sv) {
    if (is_filter(light.shadow_filter, FILTER_HARD)) {
        return 1.0;
    }
    if (is_filter(light.shadow_filter, FILTER_PCF)) {
        return float(int(light.filter_size) / 2) + 1.0;
    }
    if (is_filter(light.shadow_filter, FILTER_PCSS)) {
        return PCSS_WIDEST * sv.resolution + 1.0;
    }
    return min(light.filter_size, MAX_FILTER_RADIUS) + 1.0;
}

// The transmittance layer transparent object `object` reads in view sv (its receiver layer), -1
// where it has none. Selects, no branch: four compares.
float receiver_layer(ShadowView sv, uint object) {
    float layer = -1.0;
    for (int j = 0; j < 4; ++j) {
        layer = sv.receiver_objects[j] == object ? sv.receiver_layers[j] : layer;
    }
    return layer;
}

// Whether a filter reaching `reach` texels from sc can see a transparent caster of this view:
// its footprint overlaps the box around them (ShadowView.transparent_rect, from the CPU) and the
// receiver is not nearer the light than every one of them. Plain arithmetic, no texture read:
// the transparent layer is only filtered where it can matter.
bool sees_transparent(ShadowView sv, ShadowCoord sc, float reach) {
    const float TIE = 1e-6;
    float e = reach / sv.resolution;
    vec4 r = sv.transparent_rect;
    bool overlaps = sc.uv.x + e >= r.x && sc.uv.x - e <= r.z && sc.uv.y + e >= r.y && sc.uv.y - e <= r.w;
    float farthest = clamp(sc.depth - (abs(sc.dz_duv.x) + abs(sc.dz_duv.y)) * e, 0.0, 1.0);
    return overlaps && farthest - TIE < sv.transparent_depth;
}

// --- Filters ----------------------------------------------------------------------------------

// Tap i of n on a Vogel (golden-angle) disc of unit radius, rotated by `angle`. Computed rather
// than read from a constant array: a dynamically indexed array becomes per-invocation scratch
// memory on some drivers (lavapipe), which cost more than the taps themselves.
vec2 disc_tap(int i, int n, float angle) {
    float r = sqrt((float(i) + 0.5) / float(n));
    float a = float(i) * 2.39996323 + angle;
    return r * vec2(cos(a), sin(a));
}

// PCF over (2r+1)² bilinear taps one texel apart, as (r+1)² weighted bilinear taps (Castaño,
// "Shadow mapping summary", 2013). Per axis the (2r+1) taps weigh the 2r+2 texels under them
// 1-f, 1, ..., 1, f (f: the centre's fraction past a texel centre); each pair of neighbouring
// texels becomes one bilinear tap placed where its two weights are in that ratio, weighted by
// their sum: PCF3 in 4 taps, PCF5 in 9, PCF7 in 16. The same kernel over the same texels; only
// the receiver plane is evaluated at (r+1)² points instead of (2r+1)².
Taps pcf_paired_taps(ShadowCoord sc, float layer, int r, float res, float t_layer, bool transparent, Decision d) {
    vec2 c = sc.uv * res - 0.5;
    vec2 i0 = floor(c);
    vec2 f = c - i0;
    Taps t = no_taps();
    // A wide footprint (shadow_footprint) takes its four samples in the same loop, 2 × 2; a
    // footprint wholly behind transparent casters its one tap at the centre (decide).
    int last = d.decided ? -1 : (d.one ? 0 : (sc.wide ? 1 : r));
    // The weights' own sum divides, not the kernel's area (their sum in exact arithmetic): taps
    // that all read lit then give exactly 1, as the hierarchy's early-out does, not 1 − ulp.
    float total = 0.0;
    for (int py = 0; py <= last; ++py) {
        float ay = py == 0 ? 1.0 - f.y : 1.0;
        float by = py == r ? f.y : 1.0;
        float y = i0.y + float(2 * py - r) + 0.5 + by / (ay + by);
        for (int px = 0; px <= last; ++px) {
            float ax = px == 0 ? 1.0 - f.x : 1.0;
            float bx = px == r ? f.x : 1.0;
            float x = i0.x + float(2 * px - r) + 0.5 + bx / (ax + bx);
            vec2 uv = d.one ? sc.uv : (sc.wide ? footprint_uv(sc, 2 * py + px) : vec2(x, y) / res);
            float w = d.one || sc.wide ? 1.0 : (ax + bx) * (ay + by);
            add_tap(t, sc, uv, layer, t_layer, transparent, w);
            total += w;
        }
    }
    total = max(total, 1e-30);
    t.lit = d.decided ? d.lit : t.lit / total;
    transmitted_colour(t, t_layer, transparent);
    t.ab /= total;
    behind_at_centre(t, sc, t_layer, transparent, !d.decided, total);
    return t;
}

// PCF as (2r+1)² bilinear taps one texel apart, the four corners first: when they agree, the
// kernel is taken to (away from edges) and the rest is not sampled (with the `pcf-taps` skip off;
// on the transparent layer without the corners: it is filtered only near its casters, and one
// loop is one iteration where no fragment of the eight needs it).
Taps pcf_grid_taps(ShadowCoord sc, float layer, int r, float res, float t_layer, bool transparent, Decision d) {
    Taps corners = no_taps();
    for (int c = 0; c < (d.decided || transparent || sc.wide ? 0 : 4); ++c) {
        vec2 o = vec2((c & 1) == 0 ? -r : r, (c & 2) == 0 ? -r : r);
        add_tap(corners, sc, sc.uv + o / res, layer, t_layer, transparent, 1.0);
    }
    bool agree = !transparent && !sc.wide && r > 0 && (corners.lit == 0.0 || corners.lit == 4.0);
    // A wide footprint (shadow_footprint) takes its four samples in the same loop, 2 × 2.
    // A footprint wholly behind transparent casters takes one tap at the centre (decide).
    int last = d.decided || agree ? -r - 1 : (d.one ? -r : (sc.wide ? 1 - r : r));
    Taps t = no_taps();
    for (int y = -r; y <= last; ++y) {
        for (int x = -r; x <= last; ++x) {
            vec2 uv = d.one ? sc.uv : (sc.wide ? footprint_uv(sc, 2 * (y + r) + x + r) : sc.uv + vec2(x, y) / res);
            add_tap(t, sc, uv, layer, t_layer, transparent, 1.0);
        }
    }
    float side = float(2 * r + 1);
    float total = d.one ? 1.0 : (sc.wide ? 4.0 : side * side);
    t.lit /= total;
    transmitted_colour(t, t_layer, transparent);
    t.ab /= total;
    behind_at_centre(t, sc, t_layer, transparent, !d.decided, total);
    if (agree) {
        corners.lit /= 4.0;
        t = corners;
    }
    t.lit = d.decided ? d.lit : t.lit;
    return t;
}

// 16 taps on a disc of radius `radius` texels, rotated per pixel. The four outermost taps (at
// golden-angle steps, so in four different directions) go first: when they agree the fragment
// is far from any edge and the other twelve are skipped (early bail-out).
Taps poisson_taps(ShadowCoord sc, float layer, float radius, float res, float t_layer, bool transparent, Decision d) {
    float angle = 6.2831853 * interleaved_gradient_noise(gl_FragCoord.xy);
    Taps t = no_taps();
    // A footprint wholly behind transparent casters takes one tap at the centre (decide).
    for (int i = 12; i < (d.decided ? 12 : (d.one ? 13 : 16)); ++i) {
        add_tap(t, sc, sc.uv + (d.one ? vec2(0.0) : disc_tap(i, 16, angle) * (radius / res)), layer, t_layer, transparent, 1.0);
    }
    bool agree = d.one || t.lit == 0.0 || t.lit == 4.0;
    for (int i = 0; i < (d.decided || agree ? 0 : 12); ++i) {
        add_tap(t, sc, sc.uv + disc_tap(i, 16, angle) * (radius / res), layer, t_layer, transparent, 1.0);
    }
    float count = d.one ? 1.0 : (agree ? 4.0 : 16.0);
    t.lit = d.decided ? d.lit : t.lit / count;
    transmitted_colour(t, t_layer, transparent);
    t.ab /= count;
    behind_at_centre(t, sc, t_layer, transparent, !d.decided, count);
    return t;
}

// PCSS blocker-search taps, and filter taps: about one per texel of the kernel's radius, between
// these two counts.
const int PCSS_SEARCH_TAPS = 16;
const int PCSS_MIN_TAPS = 32;
const int PCSS_MAX_TAPS = 64;
// A directional light's reach rings before its search (pcss_taps): rings, and taps on each.
const int PCSS_REACH_RINGS = 4;
const int PCSS_RING_TAPS = 4;

// One tap of a point light's PCSS that may leave the receiver's cube face: the receiver's face tap
// `o` (in texels from sc) turned into a ray from the light through the receiver's tangent plane
// (lateral texels at the receiver's distance), so the tap lands in whichever face that ray
// crosses (as a cube sampler would) and compares against the receiver plane's depth there.
// Returns (uv, depth) in the face whose view is written to `view`.
vec3 cube_tap(Light light, ShadowCoord sc, vec2 o, out uint view) {
    vec3 to = sc.world - light.position.xyz;
    // A receiver at the light itself has no direction from it: any axis will do (S20: no NaN).
    vec3 axis = length(to) > 0.0 ? normalize(to) : vec3(0.0, -1.0, 0.0);
    vec3 b1 = across_axis(axis);
    vec3 b2 = cross(axis, b1);
    vec3 w = sc.world + (o.x * b1 + o.y * b2) * sc.texel_world;
    vec3 dir = w - light.position.xyz;
    // Where the ray meets the receiver's plane; past it (a plane seen edge-on), the point beside
    // the receiver.
    float along = dot(sc.normal, dir);
    float t = along != 0.0 ? dot(sc.normal, sc.world - light.position.xyz) / along : -1.0;
    vec3 q = t > 0.0 && t < 4.0 ? light.position.xyz + dir * t : w;
    vec3 a = abs(dir);
    uint face = a.x >= a.y && a.x >= a.z ? (dir.x > 0.0 ? 0u : 1u) : (a.y >= a.z ? (dir.y > 0.0 ? 2u : 3u) : (dir.z > 0.0 ? 4u : 5u));
    view = light.first_shadow_view + face;
    ShadowView f = shadow_views[view];
    vec4 c = f.view_proj * vec4(q, 1.0);
    vec3 ndc = c.xyz / max(abs(c.w), 1e-30);
    return vec3((ndc.xy * 0.5 + 0.5) * f.uv_scale, clamp(ndc.z, 0.0, 1.0));
}

// Whether `uv` is in the square of sv's layer that was rendered: past it the array holds other
// layers' texels (uv_scale < 1) or the border, so a wide kernel's tap there reads as lit.
bool in_view(ShadowView sv, vec2 uv) {
    return all(greaterThanEqual(uv, vec2(0.0))) && all(lessThanEqual(uv, vec2(sv.uv_scale)));
}

// Whether taps within `reach` texels of sc stay in the square of sv's layer that was rendered.
bool stays_in_view(ShadowView sv, ShadowCoord sc, float reach, float res) {
    float e = (reach + 1.0) / res;
    return all(greaterThanEqual(sc.uv - e, vec2(0.0))) && all(lessThanEqual(sc.uv + e, vec2(sv.uv_scale)));
}

// PCSS (Fernando 2005): average blocker depth over the light's footprint, then a filter as wide
// as the penumbra that a light of `radius` would cast from there, with no clamp below PCSS_WIDEST
// of the layer: the search and the kernel are Vogel discs of a fixed tap count (the search) and of
// about one tap per texel of radius (the kernel), rotated per pixel. The hierarchy decides each
// over its own footprint: no blocker anywhere in the search region is lit, a receiver behind
// everything under the kernel is shadowed. A point light's taps that leave the receiver's face
// (beyond its margin) are looked up in the face they land in (cube_tap); a spot or directional
// view's taps past its layer read the border (lit). The transparent layer keeps its own face.
Taps pcss_taps(Light light, ShadowView sv, ShadowCoord sc, float layer, float res, float t_layer, bool transparent, bool skip) {
    float radius = sv.light_radius;
    float widest = PCSS_WIDEST * res;
    float search = clamp(radius / max(sc.texel_world, 1e-30), 1.0, widest);
    float angle = 6.2831853 * interleaved_gradient_noise(gl_FragCoord.xy);
    float d_receiver = sc.distance;
    // A directional light's `radius` is tan θ, so the search above reaches what a blocker 1 m
    // above the receiver can shadow; one h metres above (along the light) shadows it from up to
    // tan θ · h away. Rings of taps at 2, 4, 8 and 16 times that reach find the highest blocker
    // whose reach covers the receiver, and the search widens to its height.
    float reach = 1.0;
    // is_kind compiles the rings out of a scene without directional lights (on lavapipe a loop of
    // no trips still costs its body: the point and spot PCSS scene was 11 % slower with it).
    bool rings = is_kind(light, LIGHT_DIRECTIONAL) && sv.perspective == 0u && !skip;
    for (int ring = 0; ring < (rings ? PCSS_REACH_RINGS : 0); ++ring) {
        float r = min(search * float(2 << ring), widest);
        for (int j = 0; j < PCSS_RING_TAPS; ++j) {
            float a = angle + 6.2831853 * (float(j) + 0.5 * float(ring & 1)) / float(PCSS_RING_TAPS);
            vec2 uv = sc.uv + vec2(cos(a), sin(a)) * (r / res);
            float z = textureLod(shadow_depth, vec3(uv, layer), 0.0).r;
            float height = d_receiver - view_distance(sv, z);
            bool blocks = in_view(sv, uv) && z > receiver_depth(sc, uv);
            reach = blocks && radius * height >= r * sc.texel_world ? max(reach, height) : reach;
        }
    }
    search = clamp(radius * reach / max(sc.texel_world, 1e-30), 1.0, widest);
    // A point light's taps are all rays through the receiver's tangent plane (cube_tap): a disc
    // about the light's direction, read in whichever face each lands in. Its footprint on the
    // receiver's face is within twice the radius (the face's uv stretch is at most 2 at its
    // corners), so the hierarchy decides over that where it stays in the face.
    bool across = has_face_views(light) && !transparent;
    float stretch = across ? 2.0 : 1.0;
    Decision d = Decision(skip, 1.0, false);
    if (!across || stays_in_view(sv, sc, stretch * search + 1.0, res)) {
        d = decide(sc, layer, stretch * search + 1.0, res, transparent, skip);
        // Behind everything over the search's footprint is not yet shadowed: the kernel may be wider.
        d.decided = d.decided && (skip || d.lit == 1.0);
    }
    float blockers = 0.0;
    // The blockers' distance from the light over the receiver's, averaged: a ratio, so taps read in
    // another face (whose depth axis differs) add the same measure.
    float nearness = 0.0;
    for (int i = 0; i < (d.decided || across ? 0 : PCSS_SEARCH_TAPS); ++i) {
        vec2 o = disc_tap(i, PCSS_SEARCH_TAPS, angle) * (search / res);
        float z = textureLod(shadow_depth, vec3(sc.uv + o, layer), 0.0).r;
        if (in_view(sv, sc.uv + o) && z > receiver_depth(sc, sc.uv + o)) {
            blockers += 1.0;
            nearness += view_distance(sv, z) / max(d_receiver, 1e-30);
        }
    }
    for (int i = 0; i < (!d.decided && across ? PCSS_SEARCH_TAPS : 0); ++i) {
        uint view;
        vec3 t = cube_tap(light, sc, disc_tap(i, PCSS_SEARCH_TAPS, angle) * search, view);
        ShadowView f = shadow_views[view];
        float z = textureLod(shadow_depth, vec3(t.xy, f.depth_layer), 0.0).r;
        if (z > t.z) {
            blockers += 1.0;
            nearness += view_distance(f, z) / max(view_distance(f, t.z), 1e-30);
        }
    }
    // No blocker in the search region: lit, as the hierarchy would say.
    if (!d.decided && blockers == 0.0) {
        d = Decision(true, 1.0, false);
    }
    float d_blocker = d_receiver * nearness / max(blockers, 1.0);
    float penumbra_world = sv.perspective != 0u
        ? radius * max(d_receiver - d_blocker, 0.0) / max(d_blocker, 1e-30)
        : radius * max(d_receiver - d_blocker, 0.0);
    float filter_radius = clamp(penumbra_world / max(sc.texel_world, 1e-30), 1.0, widest);

    int n = clamp(int(ceil(filter_radius)), PCSS_MIN_TAPS, PCSS_MAX_TAPS);
    // A closed receiver whose horizon cuts the light sees only the share of it above its tangent
    // plane (horizon_c): a filter tap at disc position q stands for the light's point at q (a
    // blocker there, between the receiver and that point, projects onto the receiver's side
    // towards it), so the taps whose points are below the plane are left out and the lit mean of
    // the others is scaled by the visible share. The dark side of the floating cube in the
    // softbox scene read fully shadowed, where a metre-wide light still reaches a fifth of it.
    float c = sc.horizon && !transparent && radius > 0.0 ? horizon_c(light, sc.world, sc.normal, radius) : 1.0;
    bool clipped = c < 1.0;
    // The normal's direction across the disc of the taps: for a point light's rays (cube_tap's
    // basis), else as the view maps a step along it to uv.
    vec3 to = light_vector(light, sc.world, sc.normal);
    vec3 lateral = sc.normal - to * dot(sc.normal, to);
    vec2 dir;
    if (across) {
        vec3 axis = -to;
        vec3 b1 = across_axis(axis);
        dir = vec2(dot(lateral, b1), dot(lateral, cross(axis, b1)));
    } else {
        vec4 q = sv.view_proj * vec4(sc.world + lateral * sc.texel_world, 1.0);
        dir = (q.xy / max(abs(q.w), 1e-30) * 0.5 + 0.5) * sv.uv_scale - sc.uv;
    }
    dir = length(dir) > 0.0 ? normalize(dir) : vec2(0.0);
    float kept = 0.0;
    Taps taps = no_taps();
    for (int i = 0; i < (d.decided || across ? 0 : n); ++i) {
        vec2 q = disc_tap(i, n, angle);
        float w = !clipped || dot(q, dir) > -c ? 1.0 : 0.0;
        vec2 uv = sc.uv + q * (filter_radius / res);
        add_tap(taps, sc, uv, layer, t_layer, transparent, in_view(sv, uv) ? w : 0.0);
        taps.lit += in_view(sv, uv) ? 0.0 : w;
        kept += w;
    }
    for (int i = 0; i < (!d.decided && across ? n : 0); ++i) {
        uint view;
        vec2 q = disc_tap(i, n, angle);
        float w = !clipped || dot(q, dir) > -c ? 1.0 : 0.0;
        vec3 t = cube_tap(light, sc, q * filter_radius, view);
        taps.lit += w * texture(shadow_map, vec4(t.xy, shadow_views[view].depth_layer, t.z));
        kept += w;
    }
    float lit = d.decided ? d.lit : taps.lit / float(n);
    float kept_lit = d.decided ? d.lit : (kept > 0.0 ? taps.lit / kept : 1.0);
    taps.lit = clipped ? horizon_share(c) * kept_lit : lit;
    transmitted_colour(taps, t_layer, transparent);
    taps.ab /= float(n);
    return taps;
}

// The light's filter over `layer` at sc: the lit fraction 1 - s~ and, with `transparent` (the
// transparent-depth layer, `t_layer` its transmittance colour layer), s~_t·(B, 1 − A) (Taps).
// With `skip` no tap is taken and the result reads as lit. Filters
// no shadowed light of the scene uses compile out (is_filter, specialisation.glsl).
Taps filter_taps(Light light, ShadowView sv, ShadowCoord sc, float layer, float t_layer, bool transparent, bool skip) {
    float res = sv.resolution;
    uint filter_kind = light.shadow_filter;
    float size = light.filter_size;
    if (is_filter(filter_kind, FILTER_HARD)) {
        // A texel centre: the bilinear comparison there is exactly one texel's.
        // Or a wide footprint's four samples (shadow_footprint).
        Taps t = no_taps();
        for (int i = 0; i < (skip ? 0 : (sc.wide ? 4 : 1)); ++i) {
            vec2 uv = (floor((sc.wide ? footprint_uv(sc, i) : sc.uv) * res) + 0.5) / res;
            add_tap(t, sc, uv, layer, t_layer, transparent, 1.0);
        }
        t.lit = skip ? 1.0 : t.lit / (sc.wide ? 4.0 : 1.0);
        transmitted_colour(t, t_layer, transparent);
        t.ab /= sc.wide ? 4.0 : 1.0;
        return t;
    }
    if (is_filter(filter_kind, FILTER_PCF)) {
        int r = int(size) / 2;
        // Over the kernel's footprint, or the pixel's samples' (shadow_footprint).
        float reach = sc.wide ? 0.375 * (length(sc.uv_x) + length(sc.uv_y)) * res : float(r);
        Decision d = decide(sc, layer, reach, res, transparent, skip);

        // The transparent layer too: its (B, 1 − A) is 0 outside the objects, so a paired tap
        // that straddles an outline adds the object's value in the share it covers (Taps).
        if (skip_on(SKIP_PCF_TAPS)) {
            return pcf_paired_taps(sc, layer, r, res, t_layer, transparent, d);
        }
        return pcf_grid_taps(sc, layer, r, res, t_layer, transparent, d);
    }
    if (is_filter(filter_kind, FILTER_PCSS)) {
        return pcss_taps(light, sv, sc, layer, res, t_layer, transparent, skip);
    }
    if ((USED_SHADOW_FILTERS & (1u << FILTER_POISSON)) != 0u) {
        float radius = min(size, MAX_FILTER_RADIUS);
        return poisson_taps(sc, layer, radius, res, t_layer, transparent, decide(sc, layer, radius, res, transparent, skip));
    }
    // Only reached by a filter the specialisation says no light uses: never.
    Taps lit = no_taps();
    lit.lit = 1.0;
    return lit;
}
