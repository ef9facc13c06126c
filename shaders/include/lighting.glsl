// S1-S3: one light's ambient and direct (diffuse + specular) terms at a surface point.
// Kept apart so that shadowing can weight them separately (S7, S8): a light's shadow scales only
// that light's terms. Every division and pow is guarded so no input yields NaN or Inf. Kind tests
// go through is_kind (specialisation.glsl), so a kind the scene does not use compiles out.

struct LightTerms {
    vec3 ambient;
    vec3 direct;
    // The diffuse and specular factors before colour (attenuation × cone × n·l, and × the lobe):
    // what light through a transparent object (S9) needs to re-weight the same terms by its
    // colour without shading the light a second time.
    float diffuse_weight;
    float specular_weight;
};

// max(r.v, 0)^sn (Phong) or max(n.h, 0)^sn (Blinn-Phong). pow(0, 0) is undefined in GLSL, so
// shininess 0 is defined here as a constant lobe of 1, and a zero base as 0 otherwise.
float specular_lobe(vec3 n, vec3 l, vec3 v, float shininess, bool blinn) {
    float base;
    if (blinn) {
        vec3 h = l + v;
        float len = length(h);
        // l = -v: the half vector is undefined; the lobe is at its minimum there.
        base = len > 1e-12 ? max(dot(n, h / len), 0.0) : 0.0;
    } else {
        base = max(dot(reflect(-l, n), v), 0.0);
    }
    if (shininess <= 0.0) {
        return 1.0;
    }
    return base > 0.0 ? pow(base, shininess) : 0.0;
}

// The light's ambient, diffuse and specular colours (R·k of S1), optionally after passing
// transparent objects: S9's light_o = A·light_i + B applied to each colour before its strength.
struct LightColours {
    vec3 ambient;
    vec3 diffuse;
    vec3 specular;
};

LightColours light_colours(Light light, float a, vec3 b) {
    LightColours c;
    c.ambient = (a * light.ambient.rgb + b) * light.ambient.w;
    c.diffuse = (a * light.diffuse.rgb + b) * light.diffuse.w;
    c.specular = (a * light.specular.rgb + b) * light.specular.w;
    return c;
}

// An explicit range (the scene's `range` key) windows the direct term to zero there:
// (1 − (d/r)⁴)², clamped (src/scene/light.rs `range_window`, which the reference uses too).
float range_window(Light light, float d) {
    float x = d / light.range;
    float w = clamp(1.0 - x * x * x * x, 0.0, 1.0);
    return light.windowed != 0.0 ? w * w : 1.0;
}

LightTerms shade_light(Light light, LightColours colours, vec3 p, vec3 n, vec3 v, vec3 kd, vec3 ks, float shininess, bool blinn) {
    LightTerms t;
    // Ambient is neither attenuated nor limited by a spot cone (S1).
    t.ambient = colours.ambient * kd;
    t.direct = vec3(0.0);
    t.diffuse_weight = 0.0;
    t.specular_weight = 0.0;
    vec3 l;
    float factor = 1.0;
    if (is_kind(light, LIGHT_DIRECTIONAL)) {
        l = -light.direction.xyz;
    } else {
        vec3 to_light = light.position.xyz - p;
        float d = length(to_light);
        // A fragment exactly at the light: light arrives along the normal.
        l = d > 1e-12 ? to_light / d : n;
        float denominator = light.attenuation.x + (light.attenuation.y + light.attenuation.z * d) * d;
        factor = range_window(light, d) / max(denominator, 1e-12);
        if (is_kind(light, LIGHT_SPOT)) {
            float c = dot(-l, light.direction.xyz);
            float t_cone = clamp((c - light.cos_outer) / max(light.cos_inner - light.cos_outer, 1e-7), 0.0, 1.0);
            factor *= t_cone * t_cone * (3.0 - 2.0 * t_cone);
        }
    }
    float ndl = dot(n, l);
    // Both diffuse and specular vanish where the light is behind the surface (S1).
    if (ndl <= 0.0 || factor <= 0.0) {
        return t;
    }
    float lobe = specular_lobe(n, l, v, shininess, blinn);
    vec3 diffuse = colours.diffuse * kd * ndl;
    vec3 specular = colours.specular * ks * lobe;
    t.direct = factor * (diffuse + specular);
    t.diffuse_weight = factor * ndl;
    t.specular_weight = factor * lobe;
    return t;
}

// The light's terms after it passed transparent objects that transmit light_o = A·light + B
// (S9, applied to each colour before its strength): linear in the colours, so A times the
// unfiltered terms `t` plus B through the same weights.
vec3 terms_through(Light light, LightTerms t, float a, vec3 b, vec3 kd, vec3 ks) {
    vec3 unit = light.ambient.w * kd + t.diffuse_weight * light.diffuse.w * kd + t.specular_weight * light.specular.w * ks;
    return a * (t.ambient + t.direct) + b * unit;
}

// The unit vector from p towards the light.
vec3 light_vector(Light light, vec3 p, vec3 n) {
    if (is_kind(light, LIGHT_DIRECTIONAL)) {
        return -light.direction.xyz;
    }
    vec3 to_light = light.position.xyz - p;
    float d = length(to_light);
    return d > 1e-12 ? to_light / d : n;
}

// A unit vector, or `fallback` where v has no direction.
vec3 safe_normalize(vec3 v, vec3 fallback) {
    float len = length(v);
    return len > 1e-20 ? v / len : fallback;
}
