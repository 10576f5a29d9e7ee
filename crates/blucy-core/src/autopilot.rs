//! The onboard control path as one value: LOS guidance, the controller and the allocator, updated
//! together at the control period.
//!
//! This is what a host links against (see `examples/onboard_loop.rs`) and what the simulator runs:
//! [`Autopilot::update`] takes the navigation solution `eta` (NED position [m], Euler angles [rad]) and
//! `nu` (body velocities [m/s, rad/s]) and returns the guidance references, the controller's output and
//! the six rpm commands. It allocates nothing and cannot panic; everything fallible happens when its
//! parts are built.

use nalgebra::{Vector3, Vector6};

use crate::actuators::allocation::{Allocation, Allocator};
use crate::actuators::health::{HealthConfig, ThrusterMonitor};
use crate::control::{AnyController, ControlInput, ControlOutput, Controller};
use crate::guidance::los::{GuidanceOutput, LosGuidance};
#[cfg(doc)]
use crate::guidance::path::Path;
use crate::model::N_THRUSTERS;

/// What one [`Autopilot::update`] produced.
#[derive(Clone, Copy, Debug)]
pub struct AutopilotOutput {
    /// Guidance references and path errors (eqs 8-20).
    pub guidance: GuidanceOutput,
    /// The controller's output: `[X, Z, N]` and its internal estimates.
    pub control: ControlOutput,
    /// The rpm commands and the thrust the allocator expects them to give.
    pub allocation: Allocation,
}

/// The controller's input for one period: the references `X_r = [u_r, w_r, r_r]` and `X_r_dot` of the
/// guidance, the measured `nu`, and the force applied over the previous period with its saturation flags
/// (`last`, the previous allocation).
pub fn control_input(guidance: &GuidanceOutput, nu: &Vector6<f64>, last: &Allocation, dt: f64) -> ControlInput {
    ControlInput {
        nu: *nu,
        x_r: Vector3::new(guidance.u_r, guidance.w_r, guidance.r_r),
        x_r_dot: guidance.x_r_dot,
        psi_e: guidance.psi_e,
        z_e: guidance.z_e,
        tau_applied: last.tau,
        saturated: last.channel_saturated,
        dt,
    }
}

/// Guidance, controller and allocator, with the allocation of the previous period fed back to the
/// controller (the force it actually applied, and which channels saturated).
///
/// `W` is the storage of the mission's waypoints that the guidance's [`Path`] reads (any
/// `AsRef<[[f64; 3]]>`): a host with a long mission keeps the waypoints in its own buffer and passes
/// `&buffer[..]` (the autopilot then borrows it), or moves an owned array or vector in. There is no limit
/// on their number and nothing is copied or allocated.
#[derive(Clone, Debug)]
pub struct Autopilot<W, C: Controller = AnyController> {
    /// LOS guidance on the mission's path.
    pub guidance: LosGuidance<W>,
    /// The velocity controller (NAISMC or a baseline).
    pub controller: C,
    /// The thrust allocator (on the nominal vehicle).
    pub allocator: Allocator,
    nominal_allocator: Allocator,
    monitor: ThrusterMonitor,
    failsafe: Option<f64>,
    last: Allocation,
    last_control: ControlOutput,
}

/// What the autopilot knows about its thrusters after an update with rpm feedback.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrusterStatus {
    /// Thrusters declared failed by this update (the allocator was reconfigured).
    pub newly_failed: [bool; N_THRUSTERS],
    /// Which thrusters are healthy.
    pub healthy: [bool; N_THRUSTERS],
    /// Whether the fail-safe is active: the healthy thrusters cannot produce all of `X`, `Z`, `N`, so every
    /// thruster is stopped and the (positively buoyant) vehicle surfaces.
    pub failsafe: bool,
}

impl<W: AsRef<[[f64; 3]]>, C: Controller> Autopilot<W, C> {
    /// Joins the three parts; nothing is allocated and the thrusters start idle. Thruster health is
    /// monitored with the default [`HealthConfig`] when rpm feedback is given
    /// ([`Autopilot::update_with_rpm`]).
    pub fn new(guidance: LosGuidance<W>, controller: C, allocator: Allocator) -> Self {
        Self::with_health(guidance, controller, allocator, HealthConfig::default())
    }

    /// As [`Autopilot::new`], with the failure-detection settings `health` (validated by the caller,
    /// [`HealthConfig::validate`]).
    pub fn with_health(guidance: LosGuidance<W>, controller: C, allocator: Allocator, health: HealthConfig) -> Self {
        let last = allocator.allocate(&Vector3::zeros());
        Self {
            guidance,
            controller,
            nominal_allocator: allocator.clone(),
            allocator,
            monitor: ThrusterMonitor::new(health),
            failsafe: None,
            last,
            last_control: ControlOutput::default(),
        }
    }

    /// One control period of length `dt` [s] at time `t` [s]: guidance (eqs 8-20), the controller
    /// (eqs 24-34 for NAISMC) on `X = [u, w, r]`, and the allocation of `[X, Z, N]` to rpm at the
    /// thrusters' current inflow. No thruster monitoring (see [`Autopilot::update_with_rpm`]).
    pub fn update(&mut self, t: f64, dt: f64, eta: &Vector6<f64>, nu: &Vector6<f64>) -> AutopilotOutput {
        let g = self.step(t, dt, eta, nu);
        AutopilotOutput { guidance: g, control: self.last_control, allocation: self.last }
    }

    /// [`Autopilot::update`], its controller output and allocation kept in place only
    /// ([`Autopilot::last_control`], [`Autopilot::last_allocation`]); returns the guidance's output.
    fn step(&mut self, t: f64, dt: f64, eta: &Vector6<f64>, nu: &Vector6<f64>) -> GuidanceOutput {
        let g = self.guidance.update(t, dt, eta, nu);
        if self.failsafe.is_some() {
            self.stop();
            return g;
        }
        // The controller's output and the allocation built where they are kept (not returned and copied).
        self.controller.update_into(&control_input(&g, nu, &self.last, dt), &mut self.last_control);
        self.allocator.allocate_with_inflow_into(&self.last_control.tau, nu, &mut self.last);
        g
    }

    /// As [`Autopilot::update`], with the shaft speeds `rpm` the motor controllers report. First the
    /// thrusters' health is checked against the commands of the last period
    /// ([`crate::actuators::health`]); a thruster declared failed is taken out of the allocation, which is
    /// recomputed over the healthy ones ([`Allocator::reconfigured`]; the lateral pair then helps with yaw).
    /// When the healthy thrusters can no longer produce all of `X`, `Z` and `N`, the fail-safe stops every
    /// thruster for good and the positively buoyant vehicle rises to the surface.
    pub fn update_with_rpm(
        &mut self,
        t: f64,
        dt: f64,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        rpm: &[f64; N_THRUSTERS],
    ) -> (AutopilotOutput, ThrusterStatus) {
        let newly = self.check_health(t, dt, rpm);
        let out = self.update(t, dt, eta, nu);
        let status =
            ThrusterStatus { newly_failed: newly, healthy: self.monitor.healthy(), failsafe: self.failsafe.is_some() };
        (out, status)
    }

    /// [`Autopilot::update_with_rpm`] for a caller that reads the controller's output and the allocation
    /// where the autopilot keeps them ([`Autopilot::last_control`], [`Autopilot::last_allocation`]) and the
    /// thrusters' health from [`Autopilot::monitor`]: the same update, returning the guidance's output only.
    pub fn update_in_place(
        &mut self,
        t: f64,
        dt: f64,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        rpm: &[f64; N_THRUSTERS],
    ) -> GuidanceOutput {
        self.check_health(t, dt, rpm);
        self.step(t, dt, eta, nu)
    }

    /// The health check of [`Autopilot::update_with_rpm`]: the monitor updated with the reported `rpm`,
    /// the allocation reconfigured (or the fail-safe engaged) when a thruster is declared failed; returns
    /// the thrusters declared failed by this check.
    fn check_health(&mut self, t: f64, dt: f64, rpm: &[f64; N_THRUSTERS]) -> [bool; N_THRUSTERS] {
        let newly = self.monitor.update(t, dt, self.allocator.thrusters(), &self.last.rpm, rpm);
        if newly.iter().any(|&n| n) && self.failsafe.is_none() {
            match self.nominal_allocator.reconfigured(self.monitor.healthy()) {
                Ok(a) if a.producible() == [true; 3] => self.allocator = a,
                _ => self.failsafe = Some(t),
            }
        }
        newly
    }

    /// Every thruster stopped (the fail-safe): zero rpm, thrust and force, the controller's output cleared.
    fn stop(&mut self) {
        let mut a = self.allocator.allocate(&Vector3::zeros());
        a.rpm = [0.0; N_THRUSTERS];
        a.thrust = [0.0; N_THRUSTERS];
        a.tau = Vector3::zeros();
        self.last = a;
        self.last_control = ControlOutput::default();
    }

    /// When the fail-safe was engaged [s], if it was.
    pub fn failsafe_since(&self) -> Option<f64> {
        self.failsafe
    }

    /// The thruster monitor (health and failure times).
    pub fn monitor(&self) -> &ThrusterMonitor {
        &self.monitor
    }

    /// The allocation of the last update (rpm commands, expected thrust, saturation flags).
    pub fn last_allocation(&self) -> &Allocation {
        &self.last
    }

    /// The controller's output of the last update (zero before the first).
    pub fn last_control(&self) -> &ControlOutput {
        &self.last_control
    }

    /// The same, to be written over by a test.
    #[cfg(test)]
    pub(crate) fn last_control_mut(&mut self) -> &mut ControlOutput {
        &mut self.last_control
    }

    /// Back to the start: guidance to the first segment, controller states cleared, thrusters idle, all
    /// healthy, the nominal allocation.
    pub fn reset(&mut self) {
        self.guidance.reset();
        self.controller.reset();
        self.allocator = self.nominal_allocator.clone();
        self.monitor.reset();
        self.failsafe = None;
        self.last = self.allocator.allocate(&Vector3::zeros());
        self.last_control = ControlOutput::default();
    }
}
