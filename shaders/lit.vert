#version 450
// Object space to world and clip space for every lit draw. The TEXTURED variant
// (lit_textured.vert) passes the texture coordinate on; the plain one reads none, as its
// fragment shaders read none (an output no stage consumes costs its interpolation).
#include "interface.glsl"
#include "instances.glsl"

layout(location = LOCATION_POSITION) in vec3 in_position;
layout(location = LOCATION_NORMAL) in vec3 in_normal;
layout(location = 0) out vec3 out_world;
layout(location = 1) out vec3 out_normal;
#ifdef TEXTURED
layout(location = LOCATION_UV) in vec2 in_uv;
layout(location = 2) out vec2 out_uv;
#endif

void main() {
    mat4 model = instance_model();
    vec4 world = model * vec4(in_position, 1.0);
    // Normals transform by the inverse transpose, so non-uniform scale keeps them perpendicular.
    mat3 normal_matrix = transpose(inverse(mat3(model)));
    out_world = world.xyz;
    out_normal = normal_matrix * in_normal;
#ifdef TEXTURED
    out_uv = in_uv;
#endif
    gl_Position = frame.view_proj * world;
}
