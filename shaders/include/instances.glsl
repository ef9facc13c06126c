// Instanced drawing (src/render/instances.rs): every object's transform (then every light
// marker's), and the frame's instance entries, (object, light view) each; a draw's instance
// index picks its entry.
layout(std430, set = SET_INSTANCES, binding = BINDING_OBJECTS) readonly buffer ObjectData {
    mat4 object_transforms[];
};

layout(std430, set = SET_INSTANCES, binding = BINDING_INSTANCES) readonly buffer InstanceData {
    uvec2 instances[];
};

// The object-to-world transform of this instance.
mat4 instance_model() {
    return object_transforms[instances[gl_InstanceIndex].x];
}

// The light view this instance is drawn into (shadow passes).
uint instance_view() {
    return instances[gl_InstanceIndex].y;
}
