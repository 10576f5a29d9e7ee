//! Actuators: Ka 4-70 / nozzle 19A ducted thrusters (eqs 4-5) the linear control allocation and its reconfiguration, and thruster health from rpm feedback.

pub mod allocation;
pub mod health;
pub mod ka470;
mod thrust_inverse;
pub mod thruster;
pub mod thruster_lanes;
