//! Shared set-up of the benchmarks: the docs/scenarios.md survey and the recorded, deterministic Case 1
//! window (`blucy_core::replay`) whose per-step inputs the component benchmarks replay.
//!
//! Nothing here is random: Case 1 has no uncertainty and no disturbance, so the recording is the same on
//! every run and every machine.

// Each bench binary uses a different subset of the helpers.
#![allow(dead_code, unused_imports)]

/// docs/scenarios.md: the paper's survey.
pub use blucy_core::config::PAPER_SURVEY as SURVEY;

pub use blucy_core::replay::{Recording, WARMUP_STEPS, WINDOW};

/// [`blucy_core::replay::record`] of the default window; the benchmarks cannot run without it.
pub fn record() -> Recording {
    blucy_core::replay::record(WARMUP_STEPS, WINDOW).expect("the Case 1 window records")
}

/// [`record`] on the heap: the instruction benchmarks take and return it by value, and a box moves as a
/// pointer where the recording itself would be copied in and out of the measured function.
pub fn record_boxed() -> Box<Recording> {
    Box::new(record())
}
