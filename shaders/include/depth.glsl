// Distance from a light along its view axis for a depth stored in its shadow map (reversed Z:
// 1 at `near`, 0 at `far`). One definition for the lit shader's shadow lookups and the viewer's
// layer view; the Rust side is `LightView::distance_at_depth` (light_views.rs), the same formula.
float depth_to_distance(float depth, float near, float far, bool perspective) {
    if (perspective) {
        return near * far / max(depth * (far - near) + near, 1e-30);
    }
    return far - depth * (far - near);
}
