//! # blucy-core
//!
//! The numerical core of **blucy**: a simulator and flight-ready controller library for Blucy, an
//! underactuated hybrid ROV/AUV. It implements
//!
//! * the 6-DOF Fossen plant (Fossen 2021, eqs 6.1-6.2 with currents, §10.3) and the 4-DOF design model of
//!   the paper (eqs 6-7, 21-23), in [`model`];
//! * the Kaplan Ka 4-70 / nozzle 19A ducted thrusters (eqs 4-5) and the linear control allocation, in
//!   [`actuators`];
//! * line-of-sight look-ahead guidance (eqs 8-20), in [`guidance`];
//! * the neuro-adaptive integral sliding mode controller with composite learning (eqs 24-34) and the
//!   baselines (PID, ISMC, feedback-error learning), in [`control`];
//! * the sea: Gauss–Markov currents with a depth profile and linear JONSWAP / Pierson–Moskowitz waves
//!   acting on the vehicle (Fossen 2021, ch. 10), in [`environment`];
//! * onboard sensors (DVL, AHRS/IMU, pressure, USBL, GNSS) and the aided-INS navigation filter that
//!   fuses them, in [`sensors`] and [`navigation`];
//! * fixed-step RK4 ([`integrate`]) and, with the `std` feature, the closed-loop simulation, logs and
//!   metrics (`sim`, `log`, `metrics`, `montecarlo`).
//!
//! The guidance, controller and allocator are plain values with `update` methods: they never allocate,
//! never panic and need no `std`, so onboard software can link them directly
//! (`default-features = false, features = ["libm"]`).
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// No panic on the control path: everything fallible happens at construction and returns
// `Result`; per-step code uses `.get()`, iterators and fixed-size types. Tests are exempt.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented
    )
)]

#[cfg(not(any(feature = "std", feature = "libm")))]
compile_error!("blucy-core needs either the `std` feature or the `libm` feature for floating-point maths");

pub mod actuators;
pub mod autopilot;
pub mod control;
pub mod environment;
pub mod error;
pub mod guidance;
pub mod integrate;
pub mod math;
pub mod model;
pub mod navigation;
pub mod sensors;

#[cfg(feature = "std")]
pub mod batch;
#[cfg(feature = "std")]
pub mod config;
#[cfg(feature = "std")]
pub mod lag_step;
#[cfg(feature = "std")]
pub mod leg_metrics;
#[cfg(feature = "std")]
pub mod log;
#[cfg(feature = "std")]
mod log_sink;
#[cfg(feature = "std")]
pub mod metrics;
#[cfg(feature = "std")]
pub mod montecarlo;
#[cfg(feature = "std")]
pub mod replay;
#[cfg(feature = "std")]
pub mod sim;
#[cfg(feature = "std")]
pub mod tether_coupling;
#[cfg(feature = "std")]
pub mod toml_shape;
#[cfg(feature = "std")]
pub mod trials;

#[cfg(test)]
mod test_util;

pub use error::{Error, Result};
