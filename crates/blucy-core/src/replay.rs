//! A recorded window of the Case 1 closed loop, for timing its parts on realistic, deterministic inputs.
//!
//! [`record`] runs the paper's survey (Case 1: no uncertainty, no disturbance, so the recording is the same
//! on every run and machine) for a warm-up, then keeps a window of consecutive control periods: the state
//! at the start of each, what the guidance, the controller, the allocation and the plant step received and
//! returned. The benchmarks (`cargo bench`) and `blucy bench` (through the extension) replay it: the
//! guidance, NAISMC update, allocation, plant derivative and plant step each on the window's inputs, and
//! the whole closed-loop step with the simulation's own calls.

use nalgebra::{SVector, Vector3, Vector6};

use crate::actuators::allocation::{Allocation, Allocator};
use crate::autopilot::control_input;
use crate::config::{RunConfig, PAPER_SURVEY};
use crate::control::{AnyController, ControlInput, Controller};
use crate::error::{Error, Result};
use crate::guidance::los::LosGuidance;
use crate::lag_step;
use crate::model::{VehicleParams, N_THRUSTERS};
use crate::sim::{ClosedLoopPlant, RpmCommand, Simulation, STATE_DIM};

/// Control steps recorded before the window starts (20 s: the dive is under way).
pub const WARMUP_STEPS: usize = 400;
/// The default window (51.2 s at 0.05 s: straight legs, one 90° corner and the next leg).
pub const WINDOW: usize = 1024;

/// One control period of the recorded closed loop.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    /// Time [s].
    pub t: f64,
    /// Full closed-loop state `[eta; nu; rpm]` at the start of the period.
    pub x: SVector<f64, STATE_DIM>,
    /// The rigid body's part `[eta; nu]` of `x`.
    pub body: SVector<f64, 12>,
    /// The shaft speeds, the motors' part of `x` [rpm].
    pub rpm: [f64; N_THRUSTERS],
    /// `eta` as the guidance read it.
    pub eta: Vector6<f64>,
    /// Body velocities `nu`.
    pub nu: Vector6<f64>,
    /// What the controller received.
    pub input: ControlInput,
    /// What it commanded, `[X, Z, N]`.
    pub tau: Vector3<f64>,
    /// The rpm commands held over the period.
    pub rpm_cmd: RpmCommand,
}

/// The Case 1 closed loop built by [`Simulation::new`], the components' state at the start of the window,
/// and the window itself.
pub struct Recording {
    /// The simulation at the start of the window (for the closed-loop step).
    pub sim: Simulation,
    /// Guidance state at the start of the window.
    pub guidance: LosGuidance<Vec<[f64; 3]>>,
    /// Controller state at the start of the window.
    pub controller: AnyController,
    /// The allocator (stateless).
    pub allocator: Allocator,
    /// The truth plant with thrusters.
    pub world: ClosedLoopPlant,
    /// Plant and control step [s].
    pub dt: f64,
    /// `window` consecutive control periods.
    pub samples: Vec<Sample>,
}

/// Runs Case 1 on the paper's survey for `warmup + window` control periods with the calls of
/// `Simulation::control_update` and `Simulation::plant_step` spelled out, and keeps the last `window`.
///
/// The simulation in the result is advanced `warmup` periods with its own calls; its state must be the
/// spelled-out loop's at the start of the window, which is checked (an error otherwise, as for a
/// configuration with more than one plant step per control period, which the window cannot represent).
pub fn record(warmup: usize, window: usize) -> Result<Recording> {
    let vehicle = VehicleParams::blucy_default();
    let config = RunConfig::case1();
    let refused = |reason: &'static str| Error::InvalidParameter { field: "replay", index: None, reason };
    if config.sim.control_ratio() != 1 {
        return Err(refused("the window assumes one plant step per control period"));
    }
    let sim0 = Simulation::new(&PAPER_SURVEY, &vehicle, &config)?;
    let dt = config.sim.dt;
    let mut sim = sim0.clone();
    for _ in 0..warmup {
        sim.control_update();
        sim.plant_step();
    }
    let mut guidance = sim0.autopilot.guidance.clone();
    let mut controller = sim0.autopilot.controller.clone();
    let allocator = sim0.autopilot.allocator.clone();
    let world = sim0.world.clone();
    let mut last: Allocation = allocator.allocate(&Vector3::zeros());
    let mut x = sim0.x;
    let mut samples = Vec::with_capacity(window);
    let (mut g0, mut c0) = (guidance.clone(), controller.clone());
    for k in 0..warmup + window {
        if k == warmup {
            g0 = guidance.clone();
            c0 = controller.clone();
        }
        let t = k as f64 * dt;
        let eta: Vector6<f64> = x.fixed_rows::<6>(0).into_owned();
        let nu: Vector6<f64> = x.fixed_rows::<6>(6).into_owned();
        let g = guidance.update(t, dt, &eta, &nu);
        let input = control_input(&g, &nu, &last, dt);
        let c = controller.update(&input);
        let a = allocator.allocate_with_inflow(&c.tau, &nu);
        if k >= warmup {
            let body = x.fixed_rows::<12>(0).into_owned();
            let mut rpm = [0.0; N_THRUSTERS];
            for (r, &xi) in rpm.iter_mut().zip(x.fixed_rows::<N_THRUSTERS>(12).iter()) {
                *r = xi;
            }
            samples.push(Sample { t, x, body, rpm, eta, nu, input, tau: c.tau, rpm_cmd: a.rpm });
        }
        // The plant step of `Simulation::plant_step`: RK4 on the rigid body, the motor lag exact.
        x = lag_step::step(&world, t, &x, &world.effective_command(t, &a.rpm), dt);
        last = a;
    }
    if !x.iter().all(|v| v.is_finite()) {
        return Err(refused("the recorded run did not stay finite"));
    }
    if let Some(first) = samples.first() {
        if (first.x - sim.x).norm() >= 1e-9 {
            return Err(refused("the spelled-out loop does not reproduce the simulation's"));
        }
    }
    Ok(Recording { sim, guidance: g0, controller: c0, allocator, world, dt, samples })
}
