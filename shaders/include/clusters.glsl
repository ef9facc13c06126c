// The light cluster of a fragment (src/render/clusters.rs builds the grid and its lists): its
// screen tile from the pixel, its depth slice from the view depth, clamped into the grid, as
// ClusterGrid::index numbers them. With the clusters off the grid is one cluster.
uint cluster_of(vec3 world) {
    uvec2 tile = min(uvec2(gl_FragCoord.xy) / frame.cluster_grid.w, frame.cluster_grid.xy - 1u);
    float depth = dot(world - frame.eye.xyz, frame.view_forward.xyz);
    float s = floor(log2(max(depth, 1e-30)) * frame.slice_scale + frame.slice_bias);
    uint slice = uint(clamp(s, 0.0, float(frame.cluster_grid.z - 1u)));
    return (slice * frame.cluster_grid.y + tile.y) * frame.cluster_grid.x + tile.x;
}
