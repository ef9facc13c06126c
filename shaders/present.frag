#version 450
// Copies the resolved linear HDR image to the sRGB swapchain; the hardware encodes to sRGB once
// (S13). Values are clamped to [0, 1] here, as the PNG writer does on the CPU.
layout(set = SET_PRESENT, binding = BINDING_PRESENT_IMAGE) uniform sampler2D resolved;
layout(location = 0) out vec4 out_colour;

void main() {
    vec3 c = texelFetch(resolved, ivec2(gl_FragCoord.xy), 0).rgb;
    out_colour = vec4(clamp(c, vec3(0.0), vec3(1.0)), 1.0);
}
