// One light view of one shadow layer, as the frame's shadow-view storage buffer holds it: read by
// the lit shader's lookups (shadow.glsl) and by the shadow passes (shadow.vert,
// shadow_layered.vert). Its Rust twin is `GpuShadowView` (src/render/gpu_types.rs), whose test
// checks every compiled shader's copy of this layout.
struct ShadowView {
    mat4 view_proj;
    float texel_size;         // world size of one texel at distance 1 (perspective), or of one texel (orthographic)
    uint perspective;         // 1: perspective, 0: orthographic
    float near;
    float far;
    float depth_layer;        // the opaque depth layer
    float transparent_layer;  // the transparent-depth layer, -1: none
    float uv_scale;           // the layer's rendered square over the array's side
    float normal_offset;      // S11's normal offset, in texels
    float light_radius;       // world units; directional: tan of the angular radius
    float resolution;         // the array's side in texels
    float transmittance_layer;  // the transmittance colour layer
    float transparent_depth;    // the nearest depth a transparent caster reaches (reversed Z)
    vec4 transparent_rect;      // the box around the transparent casters in uv: min xy, max xy
    vec4 cascade;               // a directional cascade: x its band's start, y its end (view depths); else FLT_MAX
    uvec4 receiver_objects;     // transparent receivers: object indices, 0xffffffff none
    vec4 receiver_layers;       // the transmittance layer composing what lies before each, -1 none
};
