//! Benchmarking and accuracy measurement (S18, S19): image and shadow error metrics against
//! the CPU reference (`metrics`) and the `ashlight compare` runner that reads two image files
//! and reports them (`compare`).

pub mod compare;
pub mod metrics;

pub use compare::run_compare;
pub use metrics::{
    ImageMetrics, MetricsError, PIXELS_PER_DEGREE, ShadowErrors, compare, flip_map, heat_map, mask_from_rgba,
    shadow_errors,
};
