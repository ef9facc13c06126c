// Instanced drawing (src/render/instances.rs): a draw's instance index picks its entry in the
// frame's instance buffer, bound as a per-instance vertex buffer: the transform of the entry's
// object (or light marker), and the light view it is drawn into (shadow passes). Attributes, not
// a storage buffer: lavapipe reads a storage buffer lane by lane, an instance's attributes once.
layout(location = LOCATION_INSTANCE_MODEL) in mat4 in_instance_model;
#ifdef SHADOW_PASS_VERTEX
layout(location = LOCATION_INSTANCE_VIEW) in uint in_instance_view;
#endif

// The object-to-world transform of this instance.
mat4 instance_model() {
    return in_instance_model;
}

#ifdef SHADOW_PASS_VERTEX
// The light view this instance is drawn into.
uint instance_view() {
    return in_instance_view;
}
#endif
