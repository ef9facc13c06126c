// One light view of one shadow layer, as the frame's shadow-view storage buffer holds it: read by
// the lit shader's lookups (shadow.glsl) and by the shadow passes (shadow.vert,
// shadow_layered.vert). Its Rust twin is `GpuShadowView` (src/render/gpu_types.rs), whose test
// checks every compiled shader's copy of this layout.
struct ShadowView {
    mat4 view_proj;
    vec4 params;  // x: texel world size at distance 1 (perspective) or texel size (orthographic),
                  // y: 1 perspective / 0 orthographic, z: near, w: far
    vec4 layers;  // x: depth layer, y: transparent depth layer (-1: none), z: uv scale, w: normal offset (texels)
    vec4 extra;   // x: light radius (world; directional: tan of the angular radius), y: resolution,
                  // z: transmittance colour layer
};
