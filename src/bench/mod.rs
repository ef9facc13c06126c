//! Benchmarking and accuracy measurement (S18, S19): image and shadow error metrics against
//! the CPU reference (`metrics`), the `ashlight compare` runner that reads two image files
//! and reports them (`compare`), and the `ashlight bench` quality/time sweep: its `--sweep`
//! grid (`sweep`), the driver (`run`), the Pareto front (`pareto`), the CSV and Markdown
//! outputs (`report`) and the time-against-error plot (`plot`); and per-light shadow visibility
//! images from both renderers with their shadow errors (`visibility`).

pub mod compare;
pub mod metrics;
pub mod pareto;
pub mod plot;
pub mod report;
pub mod results;
pub mod run;
pub mod sweep;
pub mod visibility;

pub use compare::run_compare;
pub use metrics::{
    ImageMetrics, MetricsError, PIXELS_PER_DEGREE, ShadowErrors, compare, flip_map, heat_map, mask_from_rgba,
    shadow_errors,
};
pub use pareto::pareto_front;
pub use results::{BenchOptions, BenchRun, PassTiming, PointResult};
pub use run::{BenchScene, load_bench_scene, run_bench};
pub use sweep::{BiasPreset, SweepPoint, SweepSpec};
