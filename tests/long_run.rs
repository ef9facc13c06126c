//! The long run (S20, S23): thousands of headless frames with target recreation at small sizes,
//! through the same `Targets::new` path the viewer takes on resize, checking that gpu-allocator's
//! totals do not grow and nothing is left allocated. Short by default (1,000 frames, 50 size
//! changes); ASHLIGHT_LONG_RUN=1 runs the full 10,000 frames and 500 size changes.

mod common;

use common::gpu;

// If this fails, recreating the render targets leaks GPU memory (the allocator holds more after
// the run than after the first cycle of sizes), a frame at some size has NaN/Inf, something is
// still allocated once the renderer is gone, or the validation layer reported a message.
#[test]
fn frames_with_resizes_do_not_grow_the_allocator() {
    let full = std::env::var("ASHLIGHT_LONG_RUN").is_ok_and(|v| v == "1");
    let (frames, recreations) = if full { (10_000, 500) } else { (1_000, 50) };
    let gpu = gpu();
    let run = ashlight::stress::long_run(&gpu.device, frames, recreations).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "long run: {} frames, {} recreations, {:.1} s; allocated/reserved bytes: start {:?}, first cycle {:?}, peak {:?}, end {:?}, after drop {:?}",
        run.frames, run.recreations, run.seconds, run.start, run.first_cycle, run.peak, run.end, run.after_drop
    );
    assert_eq!(run.recreations, recreations);
    gpu.assert_clean();
}
