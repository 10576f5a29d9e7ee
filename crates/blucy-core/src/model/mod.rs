//! Vehicle models: parameters, the 6-DOF Fossen plant, the 4-DOF design model, disturbances.

pub mod params;

pub use params::{ThrusterParams, ThrusterRole, VehicleParams, DEFAULT_VEHICLE_TOML, N_THRUSTERS};
