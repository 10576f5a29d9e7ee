//! Shared set-up of the benchmarks: the docs/scenarios.md survey and a recorded, deterministic Case 1 trajectory
//! whose per-step inputs the component benchmarks replay.
//!
//! Nothing here is random: Case 1 has no uncertainty and no disturbance, so the recording is the same on
//! every run and every machine (up to floating-point reassociation by the compiler, which does not change
//! the work done per step).

// Each bench binary uses a different subset of the helpers.
#![allow(dead_code)]

use blucy_core::actuators::allocation::{Allocation, Allocator};
use blucy_core::autopilot::control_input;
use blucy_core::config::RunConfig;
use blucy_core::control::{AnyController, ControlInput, Controller};
use blucy_core::guidance::los::LosGuidance;
use blucy_core::lag_step;
use blucy_core::model::{VehicleParams, N_THRUSTERS};
use blucy_core::sim::{ClosedLoopPlant, RpmCommand, Simulation, STATE_DIM};
use nalgebra::{SVector, Vector3, Vector6};

/// docs/scenarios.md: the paper's survey.
pub use blucy_core::config::PAPER_SURVEY as SURVEY;

/// Control steps recorded before the replay window starts (20 s: the dive is under way).
pub const WARMUP_STEPS: usize = 400;
/// Length of the replay window (51.2 s at 0.05 s: straight legs, one 90° corner and the next leg).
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
    /// `eta` and `nu` as the guidance read them.
    pub eta: Vector6<f64>,
    /// Body velocities.
    pub nu: Vector6<f64>,
    /// What the controller received.
    pub input: ControlInput,
    /// What it commanded `[X, Z, N]`.
    pub tau: Vector3<f64>,
    /// The rpm commands held over the period.
    pub rpm_cmd: RpmCommand,
}

/// The Case 1 closed loop built by [`Simulation::new`], plus the components' state at the start of the
/// replay window and the recorded window itself.
pub struct Recording {
    /// The simulation at the start of the window (for the closed-loop step benchmark).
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
    /// The window: `WINDOW` consecutive control periods.
    pub samples: Vec<Sample>,
}

/// Runs Case 1 on the survey for `WARMUP_STEPS + WINDOW` control periods with the same calls as
/// `Simulation::control_update` + `Simulation::plant_step`, and keeps the window.
pub fn record() -> Recording {
    let vehicle = VehicleParams::blucy_default();
    let config = RunConfig::case1();
    let sim0 = Simulation::new(&SURVEY, &vehicle, &config).expect("Case 1 is valid");
    assert_eq!(config.sim.control_ratio(), 1, "the benches assume one plant step per control period");
    let dt = config.sim.dt;
    // The simulation itself, warmed up with its own calls (for the closed-loop step benchmark).
    let mut sim = sim0.clone();
    for _ in 0..WARMUP_STEPS {
        sim.control_update();
        sim.plant_step();
    }
    // The same loop spelled out, so that every component's inputs can be recorded.
    let mut guidance = sim0.autopilot.guidance.clone();
    let mut controller = sim0.autopilot.controller.clone();
    let allocator = sim0.autopilot.allocator.clone();
    let world = sim0.world.clone();
    let mut last: Allocation = allocator.allocate(&Vector3::zeros());
    let mut x = sim0.x;
    let mut samples = Vec::with_capacity(WINDOW);
    let (mut g0, mut c0) = (guidance.clone(), controller.clone());
    for k in 0..WARMUP_STEPS + WINDOW {
        if k == WARMUP_STEPS {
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
        if k >= WARMUP_STEPS {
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
    assert!(x.iter().all(|v| v.is_finite()), "the recorded run must stay finite");
    let first = samples.first().expect("the window is not empty");
    assert!((first.x - sim.x).norm() < 1e-9, "the spelled-out loop must reproduce Simulation's");
    Recording { sim, guidance: g0, controller: c0, allocator, world, dt, samples }
}

/// [`record`] on the heap: the instruction benchmarks take and return it by value, and a box moves as a
/// pointer where the recording itself would be copied in and out of the measured function.
pub fn record_boxed() -> Box<Recording> {
    Box::new(record())
}
