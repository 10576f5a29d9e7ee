//! Actuators: Ka 4-70 / nozzle 19A ducted thrusters (eqs 4-5) and the linear control allocation.

pub mod allocation;
pub mod ka470;
pub mod thruster;
