//! The CPU ground truth (S18). STUB: owned by the reference helper.
