//! Cascaded shadow maps for directional lights (issue 17), pure maths: how many cascades a
//! light has, where the camera's view is split in depth (the practical split scheme: a blend
//! of logarithmic and uniform splits, Zhang et al. 2006, "Parallel-split shadow maps"), and the
//! band at the end of each cascade over which the lit shader hands over to the next (dithered,
//! `cascade_of` in shaders/include/shadow.glsl) or, after the last, fades the shadow out.
//!
//! Splits are view depths (along the camera's forward axis) fixed by the scene: from the scene
//! file's camera's near end of the scene (or its near plane, inside the scene) to the shadow
//! distance (by default the scene's far end seen from that camera). A moving camera keeps its
//! splits; `light_views::views_for_camera` fits each cascade's box to the slice it sees.

use super::bounds::Aabb;
use super::light_views::visible_region;
use crate::scene::{Camera, LightKind, Scene};

/// The aspect ratio the splits are planned for (they do not depend on the render's size): a
/// wide view, so the depth range is not underestimated.
pub const PLANNING_ASPECT: f32 = 16.0 / 9.0;

/// The share of each cascade's depth range, at its far end, blended into the next cascade (or,
/// after the last, over which the shadow fades out).
pub const BAND: f32 = 0.1;

/// With the automatic count, one cascade per this factor of depth range (far / near).
pub const AUTO_RANGE_PER_CASCADE: f32 = 8.0;
/// The automatic count's largest value.
pub const AUTO_MAX_CASCADES: u32 = 4;

/// A cascade's slice of the camera's view depth and its hand-over band: `band_start` to `end`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CascadeSlice {
    pub start: f32,
    pub band_start: f32,
    pub end: f32,
}

/// The cascade count of light `index` (a directional light; others have none): its own
/// `cascades`, else the scene's, else `auto_count` of the depth range (`depth_range`).
pub fn count(scene: &Scene, index: usize, (near, far): (f32, f32)) -> u32 {
    let Some(light) = scene.lights.get(index) else { return 1 };
    if !matches!(light.kind, LightKind::Directional { .. }) {
        return 1;
    }
    light.shadow.cascades.or(scene.shadows.cascades).unwrap_or_else(|| auto_count(near, far))
}

/// One cascade per `AUTO_RANGE_PER_CASCADE` of the range far / near, 1 to `AUTO_MAX_CASCADES`: a
/// small scene seen whole (the bench scenes: far / near below 8) keeps one fitted box, at no
/// extra cost; a ground to the horizon (far / near in the thousands) gets four.
pub fn auto_count(near: f32, far: f32) -> u32 {
    let ratio = (far / near.max(1e-30)).max(1.0);
    let n = (ratio.ln() / AUTO_RANGE_PER_CASCADE.ln()).ceil();
    if n.is_finite() { (n as u32).clamp(1, AUTO_MAX_CASCADES) } else { AUTO_MAX_CASCADES }
}

/// The view depths the cascades cover for `camera`: from the nearest point it sees of
/// `scene_box` (at least its near plane: a camera inside the box sees from there) to
/// `shadow_distance`, or the farthest point it sees of the box.
pub fn depth_range(scene: &Scene, camera: &Camera, scene_box: Aabb) -> (f32, f32) {
    let points = visible_region(camera, PLANNING_ASPECT, scene_box);
    let (pos, f) = (camera.position.as_dvec3(), camera.forward().as_dvec3());
    let depths = points.iter().map(|p| (*p - pos).dot(f) as f32);
    let (lo, hi) = depths.fold((f32::MAX, f32::MIN), |(lo, hi), d| (lo.min(d), hi.max(d)));
    let near = if lo <= hi { lo.max(camera.near) } else { camera.near };
    let far = scene.shadows.shadow_distance.unwrap_or(if lo <= hi { hi } else { near }).max(near * 1.001);
    (near, far)
}

/// The practical split scheme: `count` slices from `near` to `far`, split i at
/// λ·near·(far/near)^(i/count) + (1 − λ)·(near + (far − near)·i/count), each with its band.
pub fn slices(near: f32, far: f32, count: u32, lambda: f32) -> Vec<CascadeSlice> {
    let n = count.max(1);
    let split = |i: u32| {
        let t = i as f32 / n as f32;
        let log = near * (far / near).powf(t);
        let uniform = near + (far - near) * t;
        lambda * log + (1.0 - lambda) * uniform
    };
    (0..n)
        .map(|i| {
            let (start, end) = (if i == 0 { near } else { split(i) }, if i + 1 == n { far } else { split(i + 1) });
            CascadeSlice { start, band_start: end - BAND * (end - start), end }
        })
        .collect()
}

/// The slices of light `index` for the scene's own camera (the splits do not move with the
/// viewer's camera: see the module header). Empty for a light with one cascade.
pub fn slices_of(scene: &Scene, index: usize, scene_box: Aabb) -> Vec<CascadeSlice> {
    let (near, far) = depth_range(scene, &scene.camera, scene_box);
    let n = count(scene, index, (near, far));
    if n <= 1 {
        return Vec::new();
    }
    slices(near, far, n, scene.shadows.cascade_lambda)
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, the split scheme is not the documented blend: λ = 1 must give the
    // logarithmic splits, λ = 0 the uniform ones, and every slice must start where the one
    // before ends, with its band inside it.
    #[test]
    fn splits_blend_logarithmic_and_uniform() {
        let log = slices(1.0, 1000.0, 3, 1.0);
        let ends: Vec<f32> = log.iter().map(|s| s.end).collect();
        assert!((ends[0] - 10.0).abs() < 1e-3 && (ends[1] - 100.0).abs() < 1e-2 && ends[2] == 1000.0, "{ends:?}");
        let uniform = slices(1.0, 1000.0, 3, 0.0);
        assert!((uniform[0].end - 334.0).abs() < 1e-2, "{uniform:?}");
        for s in [log, uniform, slices(0.05, 1131.0, 4, 0.95)] {
            assert_eq!(s[0].start, s.first().map_or(0.0, |x| x.start));
            for w in s.windows(2) {
                assert_eq!(w[0].end, w[1].start);
            }
            assert!(s.iter().all(|c| c.start < c.band_start && c.band_start < c.end), "{s:?}");
        }
    }

    // If this fails, an extreme range (a near plane of 1e-4 and a scene 1e6 across) gives
    // splits that are not finite or not in order, which would select no cascade or a wrong one.
    #[test]
    fn extreme_ranges_split_in_order() {
        for (near, far) in [(1e-4, 1e6), (1e-4, 1e-4 * 1.001), (0.05, 1131.0)] {
            for lambda in [0.0, 0.5, 0.95, 1.0] {
                let s = slices(near, far, 8, lambda);
                assert_eq!(s.len(), 8);
                assert!(s.iter().all(|c| c.start.is_finite() && c.end.is_finite() && c.start <= c.end), "{s:?}");
                assert!(s.windows(2).all(|w| w[0].end <= w[1].end), "{s:?}");
                assert_eq!(s.last().map(|c| c.end), Some(far));
            }
        }
    }

    // If this fails, the automatic count gives a small scene cascades it cannot use (their
    // passes cost time), or a scene to the horizon too few (its shadows vanish at a distance).
    #[test]
    fn the_automatic_count_follows_the_depth_range() {
        assert_eq!(auto_count(3.0, 12.0), 1);
        assert_eq!(auto_count(1.0, 50.0), 2);
        assert_eq!(auto_count(0.05, 1131.0), 4);
        assert_eq!(auto_count(0.0, 10.0), AUTO_MAX_CASCADES);
        assert_eq!(auto_count(5.0, 5.0), 1);
    }
}
