//! Primary rays and pixel sample positions, with the GPU's exact conventions: the camera's own
//! `view_projection` (reversed-Z infinite, Vulkan clip space, y flipped so world up is image up),
//! widened to f64 before it is inverted; pixel (i, j) with j = 0 the top row; NDC
//! x = 2(i + sx)/W − 1, y = 2(j + sy)/H − 1; 4 samples at the standard Vulkan MSAA positions.

use glam::{DMat4, DVec2, DVec3, DVec4};

use super::tracer::Ray;
use crate::scene::Camera;

/// The standard Vulkan sample positions for 4× MSAA (VkPhysicalDeviceLimits::standardSampleLocations).
pub const VULKAN_MSAA4: [DVec2; 4] =
    [DVec2::new(0.375, 0.125), DVec2::new(0.875, 0.375), DVec2::new(0.125, 0.625), DVec2::new(0.625, 0.875)];

/// Fixed seed of the stratified pattern used for sample counts other than 1 and 4, so every
/// run (and every pixel) uses the same positions, as a hardware MSAA pattern would.
pub const PATTERN_SEED: u64 = 0x5eed_a5b1_1e47;

/// Inverse of the camera's view-projection for a `width`×`height` image, in f64.
pub fn inverse_view_projection(camera: &Camera, width: u32, height: u32) -> DMat4 {
    let aspect = width.max(1) as f32 / height.max(1) as f32;
    camera.view_projection(aspect).as_dmat4().inverse()
}

/// The ray from the eye through sample (sx, sy) ∈ [0,1)² of pixel (px, py). `dir` is unit
/// length; `t_min` is the distance to the near plane along it, so geometry the GPU would clip
/// is not seen here either.
pub fn primary_ray(camera: &Camera, width: u32, height: u32, px: u32, py: u32, sx: f64, sy: f64) -> Ray {
    primary_ray_with(
        &inverse_view_projection(camera, width, height),
        camera.position.as_dvec3(),
        width,
        height,
        DVec2::new(px as f64 + sx, py as f64 + sy),
    )
}

/// `primary_ray` with the inverse matrix computed once; `pixel` is the sample position in
/// pixel units (i + sx, j + sy).
pub fn primary_ray_with(inv_view_proj: &DMat4, eye: DVec3, width: u32, height: u32, pixel: DVec2) -> Ray {
    let ndc_x = 2.0 * pixel.x / width.max(1) as f64 - 1.0;
    let ndc_y = 2.0 * pixel.y / height.max(1) as f64 - 1.0;
    let h = *inv_view_proj * DVec4::new(ndc_x, ndc_y, 1.0, 1.0);
    let near_point = h.truncate() / h.w;
    let to_near = near_point - eye;
    let t_near = to_near.length();
    let dir = if t_near > 0.0 && t_near.is_finite() { to_near / t_near } else { DVec3::NEG_Z };
    Ray { origin: eye, dir, t_min: if t_near.is_finite() { t_near } else { 0.0 } }
}

/// Sample offsets within a pixel for `spp` samples: the centre for 1, the Vulkan MSAA pattern
/// for 4, otherwise a multi-jittered grid (Chiu, Shirley & Wang 1994) of a×b cells with
/// a·b = spp, a the largest divisor ≤ √spp, from a fixed seed. 0 is treated as 1.
pub fn sample_offsets(spp: u32) -> Vec<DVec2> {
    match spp {
        0 | 1 => vec![DVec2::splat(0.5)],
        4 => VULKAN_MSAA4.to_vec(),
        n => multi_jitter(n, PATTERN_SEED),
    }
}

/// `n` points in [0,1)², one in each cell of an a×b grid and one in each of n rows and n columns.
pub fn multi_jitter(n: u32, seed: u64) -> Vec<DVec2> {
    let n = n.max(1) as usize;
    let a = (1..=n.isqrt()).rev().find(|&d| n.is_multiple_of(d)).unwrap_or(1);
    let (m, rows) = (n / a, a); // m columns, `rows` rows
    let mut rng = super::shading::Rng::new(seed);
    let mut p = vec![DVec2::ZERO; n];
    for j in 0..rows {
        for i in 0..m {
            p[j * m + i] = DVec2::new(
                (i as f64 + (j as f64 + rng.next_f64()) / rows as f64) / m as f64,
                (j as f64 + (i as f64 + rng.next_f64()) / m as f64) / rows as f64,
            );
        }
    }
    // Shuffle x among cells of the same column and y among cells of the same row: keeps both
    // stratifications, removes the canonical pattern's correlation.
    for j in 0..rows {
        for i in 0..m {
            let k = j + rng.below(rows - j);
            let (x1, x2) = (p[j * m + i].x, p[k * m + i].x);
            p[j * m + i].x = x2;
            p[k * m + i].x = x1;
        }
    }
    for i in 0..m {
        for j in 0..rows {
            let k = i + rng.below(m - i);
            let (y1, y2) = (p[j * m + i].y, p[j * m + k].y);
            p[j * m + i].y = y2;
            p[j * m + k].y = y1;
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn centre_ray_is_forward_and_top_row_is_up() {
        // If this fails, the image is flipped (j = 0 must be the top row, world up image up),
        // or the unprojection uses the wrong depth convention.
        let cam = Camera {
            position: Vec3::new(1.0, 2.0, 5.0),
            target: Vec3::new(1.0, 2.0, 0.0),
            up: Vec3::Y,
            fov_y_deg: 60.0,
            near: 0.1,
        };
        let (w, h) = (64, 32);
        let centre = primary_ray_with(
            &inverse_view_projection(&cam, w, h),
            cam.position.as_dvec3(),
            w,
            h,
            DVec2::new(32.0, 16.0),
        );
        assert!((centre.dir - DVec3::NEG_Z).length() < 1e-6, "{:?}", centre.dir);
        assert!((centre.t_min - 0.1).abs() < 1e-6);
        // Top edge of the image (pixel y = 0): 30° above the axis.
        let top = primary_ray_with(
            &inverse_view_projection(&cam, w, h),
            cam.position.as_dvec3(),
            w,
            h,
            DVec2::new(32.0, 0.0),
        );
        assert!(top.dir.y > 0.0);
        assert!((top.dir.y.atan2(-top.dir.z) - 30f64.to_radians()).abs() < 1e-6);
        // Right edge: x positive (camera looks down -Z with +X to the right), aspect 2.
        let right = primary_ray(&cam, w, h, w - 1, 16, 1.0, 0.0);
        let expect = 2.0 * 30f64.to_radians().tan();
        assert!((right.dir.x / -right.dir.z - expect).abs() < 1e-6);
    }

    #[test]
    fn sample_patterns() {
        // If this fails, spp 1 is not the pixel centre, spp 4 is not the Vulkan pattern, or the
        // stratified pattern leaves a row, column or cell empty (a biased box filter).
        assert_eq!(sample_offsets(1), vec![DVec2::splat(0.5)]);
        assert_eq!(sample_offsets(4)[1], DVec2::new(0.875, 0.375));
        for n in [2u32, 6, 9, 16, 7] {
            let p = sample_offsets(n);
            assert_eq!(p.len(), n as usize);
            let mut rows = vec![0; n as usize];
            let mut cols = vec![0; n as usize];
            for s in &p {
                assert!((0.0..1.0).contains(&s.x) && (0.0..1.0).contains(&s.y));
                cols[(s.x * n as f64) as usize] += 1;
                rows[(s.y * n as f64) as usize] += 1;
            }
            assert!(rows.iter().all(|&c| c == 1), "n={n} rows {rows:?}");
            assert!(cols.iter().all(|&c| c == 1), "n={n} cols {cols:?}");
        }
        let p = sample_offsets(9);
        let mut cells = [0; 9];
        for s in &p {
            cells[(s.y * 3.0) as usize * 3 + (s.x * 3.0) as usize] += 1;
        }
        assert_eq!(cells, [1; 9]);
        assert_eq!(sample_offsets(9), p, "fixed seed: same pattern every call");
    }
}
