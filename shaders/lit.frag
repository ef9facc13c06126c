#version 450
// Forward shading of opaque and transparent surfaces: every light of the scene, S1-S3.
// Built twice by build.rs: plain (uniform colour) and with TEXTURED (diffuse/specular textures).
#include "interface.glsl"
#include "lighting.glsl"

layout(location = 0) in vec3 in_world;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;

layout(location = 0) out vec4 out_colour;

#ifdef TEXTURED
layout(set = SET_MATERIAL, binding = BINDING_DIFFUSE_TEXTURE) uniform sampler2D diffuse_texture;
layout(set = SET_MATERIAL, binding = BINDING_SPECULAR_TEXTURE) uniform sampler2D specular_texture;
#endif

void main() {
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
    bool blinn = (pc.flags.x & MATERIAL_BLINN_PHONG) != 0u;
    float shininess = pc.specular.a;
    vec3 colour = vec3(0.0);
    uint count = frame.counts.x;
    for (uint i = 0u; i < count; ++i) {
        LightTerms t = shade_light(lights[i], in_world, n, v, kd, ks, shininess, blinn);
        colour += t.ambient + t.direct;
    }
    out_colour = vec4(colour, pc.diffuse.a);
}
