//! # Embedding blucy-core in onboard software: a fixed-rate control loop
//!
//! This example is the pattern a flight computer follows: build the guidance, the NAISMC and the
//! allocator once (everything fallible happens here and returns [`blucy_core::Result`]), then, at a fixed
//! rate of 20 Hz, read a navigation solution, run [`Autopilot::update`] (which runs
//! [`LosGuidance::update`], [`Naismc`]'s `Controller::update` and [`Allocator::allocate_with_inflow`]), and write the rpm commands to the
//! thrusters. Here the navigation solution comes from the simulated plant
//! ([`blucy_core::sim::ClosedLoopPlant`], integrated by RK4) and the "thruster driver" stores the
//! commands for it; on the vehicle both are the host's own.
//!
//! Run it with `cargo run --release -p blucy-core --example onboard_loop` (simulated time, as fast as
//! possible; add `-- --realtime` to pace the loop at the wall-clock rate as a real host would).
//!
//! ## The API used on board
//! Only the `std`-free part of the crate: [`blucy_core::guidance`], [`blucy_core::control`],
//! [`blucy_core::actuators`] and [`blucy_core::model`] (for the vehicle parameters and the design
//! model). Depend on it with `blucy-core = { default-features = false, features = ["libm"] }` on a
//! target without `std`. [`Autopilot`] and everything it holds compile there; the host side (`main`, the
//! simulated vehicle, timing and printing) uses `std`.
//!
//! ## Frames and units
//! * Waypoints: local **NED** metres `[north, east, down]` from the mission origin (depth positive down),
//!   as many as the host stores. The autopilot does not copy them: its [`Path`] wraps the host's
//!   storage, here a borrowed slice (`Autopilot<&[[f64; 3]], _>`, which lives no longer than the
//!   buffer). A host with a long survey keeps it in a buffer of its own (a `static` array in RAM or
//!   flash, a mission uploaded into a fixed-size region) and passes `&buffer[..n]`; one that owns the
//!   mission in the autopilot passes an array `[[f64; 3]; N]` by value (or, with an allocator, a `Vec`).
//! * `eta = [x, y, z, phi, theta, psi]`: NED position [m] and ZYX Euler angles roll, pitch, yaw [rad]
//!   (Fossen 2021, §2.2); yaw from north, positive clockwise seen from above.
//! * `nu = [u, v, w, p, q, r]`: **body-frame** linear [m/s] and angular [rad/s] velocities (x forward,
//!   y starboard, z down), as measured (e.g. DVL bottom lock). The controller acts on `u`, `w` and `r`;
//!   the allocator uses `nu` only for each propeller's axial inflow, so a host that knows the current may
//!   pass the water-relative velocity there (this example passes the same `nu` to all three).
//! * Controller output `tau = [X, Z, N]`: surge force [N], heave force [N], yaw moment [N m] (body).
//! * Thruster commands: signed shaft speeds [**rpm**], one per thruster in the order of the vehicle file,
//!   already clamped to `±max_rpm` (non-allocated thrusters get 0).
//! * The period `dt` [s] is the same fixed value for the guidance and the controller (the gains are
//!   tuned for 0.05 s = 20 Hz).
//!
//! ## What the host must provide
//! 1. The vehicle parameters ([`VehicleParams`], e.g. parsed from its TOML file at start-up) and the
//!    waypoints.
//! 2. Every period: a navigation solution `(eta, nu)` in the frames above (INS/DVL/depth fusion).
//! 3. A fixed-rate tick (timer interrupt or RTOS task) of period `dt`; if a tick is late, pass the
//!    actual elapsed time as `dt` to the guidance, but keep the controller at its nominal period.
//! 4. A thruster interface that accepts the six rpm set-points (ESC / motor controllers; the model
//!    assumes a first-order rpm response, docs/model.md).
//!
//! ## Guarantees
//! * **No heap allocation** after construction: [`Autopilot::update`] only touches fixed-size values
//!   (checked with a counting global allocator over a whole mission in `tests/no_alloc.rs`).
//! * **No panic**: the library is linted with `clippy::{unwrap_used, expect_used, panic, indexing_slicing,
//!   unreachable, todo, unimplemented}` (see `lib.rs`); non-finite inputs give non-finite or idle outputs
//!   (the allocator commands zero rpm for a non-finite `tau`), never a panic.
//! * **Bounded time**: fixed-size work per tick (a fixed-capacity RBF network, at most six Newton steps
//!   per thruster in the inflow-aware allocation); the mean and worst tick times are printed at the end.

use std::time::{Duration, Instant};

use blucy_core::actuators::allocation::Allocator;
use blucy_core::actuators::thruster::ThrusterSet;
use blucy_core::autopilot::Autopilot;
use blucy_core::config::PAPER_SURVEY;
use blucy_core::control::{Naismc, NaismcConfig};
use blucy_core::guidance::los::{GuidanceConfig, GuidanceOutput, LosGuidance};
use blucy_core::guidance::path::Path;
use blucy_core::integrate::rk4_step;
use blucy_core::model::design::DesignModel;
use blucy_core::model::plant::Plant;
use blucy_core::model::surface::FreeSurface;
use blucy_core::model::uncertainty::Disturbance;
use blucy_core::model::{VehicleParams, N_THRUSTERS};
use blucy_core::sim::{ClosedLoopPlant, STATE_DIM};
use nalgebra::{SVector, Vector3, Vector6};

/// Control period [s] (20 Hz).
const PERIOD: f64 = 0.05;

/// A navigation solution as the host's navigation filter delivers it.
#[derive(Clone, Copy, Debug)]
struct NavSolution {
    /// `[x, y, z, phi, theta, psi]`, NED [m] and Euler angles [rad].
    eta: Vector6<f64>,
    /// `[u, v, w, p, q, r]`, body frame [m/s, rad/s].
    nu: Vector6<f64>,
}

/// Builds the onboard part, [`Autopilot`] (guidance, NAISMC and allocator with the feedback they share;
/// `no_std`-ready): the only place that can fail (invalid path, parameters or gains). The autopilot
/// borrows the host's waypoints.
fn build_autopilot<'a>(
    waypoints: &'a [[f64; 3]],
    vehicle: &VehicleParams,
) -> blucy_core::Result<Autopilot<&'a [[f64; 3]], Naismc>> {
    vehicle.validate()?;
    let guidance = LosGuidance::new(GuidanceConfig::default(), Path::new(waypoints)?)?;
    let controller = Naismc::new(NaismcConfig::default(), DesignModel::from_params(vehicle))?;
    let allocator = Allocator::new(vehicle)?;
    Ok(Autopilot::new(guidance, controller, allocator))
}

/// One period: navigation solution in, rpm commands out. No allocation, no panic. Inside
/// [`Autopilot::update`]: LOS guidance (eqs 8-20) gives `X_r = [u_r, w_r, r_r]` and `X_r_dot`; NAISMC
/// (eqs 24-34) gives `tau = [X, Z, N]`; the allocator turns it into six rpm through the current-J
/// characteristic, and its result is fed back to the controller at the next period (anti-windup).
fn tick(
    autopilot: &mut Autopilot<&[[f64; 3]], Naismc>,
    t: f64,
    nav: &NavSolution,
) -> ([f64; N_THRUSTERS], GuidanceOutput) {
    let out = autopilot.update(t, PERIOD, &nav.eta, &nav.nu);
    (out.allocation.rpm, out.guidance)
}

/// Host side: the simulated vehicle standing in for the real one (navigation sensors and thrusters).
struct SimulatedVehicle {
    world: ClosedLoopPlant,
    x: SVector<f64, STATE_DIM>,
    rpm_cmd: [f64; N_THRUSTERS],
}

impl SimulatedVehicle {
    fn new(vehicle: &VehicleParams, start: [f64; 3], heading: f64) -> blucy_core::Result<Self> {
        let world = ClosedLoopPlant {
            plant: Plant::new(vehicle)?,
            thrusters: ThrusterSet::new(vehicle),
            // The paper's Case 2 disturbance, so that the controller has something to learn.
            disturbance: Disturbance::case2(),
            current: Vector3::zeros(),
            accelerating_water: None,
            surface_elevation: 0.0,
            failures: Vec::new(),
            surface: FreeSurface::new(vehicle),
            tether_tau: nalgebra::Vector6::zeros(),
        };
        let mut x = SVector::<f64, STATE_DIM>::zeros();
        for (xi, s) in x.iter_mut().zip(start) {
            *xi = s;
        }
        if let Some(psi) = x.get_mut(5) {
            *psi = heading;
        }
        Ok(Self { world, x, rpm_cmd: [0.0; N_THRUSTERS] })
    }

    /// The "navigation filter": here the true state.
    fn navigation(&self) -> NavSolution {
        NavSolution { eta: self.x.fixed_rows::<6>(0).into_owned(), nu: self.x.fixed_rows::<6>(6).into_owned() }
    }

    /// The "thruster driver".
    fn write_rpm(&mut self, rpm: &[f64; N_THRUSTERS]) {
        self.rpm_cmd = *rpm;
    }

    /// The world moves on by one period (RK4, rpm commands held).
    fn advance(&mut self, t: f64, dt: f64) {
        self.x = rk4_step(&self.world, t, &self.x, &self.rpm_cmd, dt);
    }
}

fn main() -> blucy_core::Result<()> {
    let realtime = std::env::args().any(|a| a == "--realtime");
    let vehicle = VehicleParams::blucy_default();
    let waypoints = PAPER_SURVEY;
    let path = Path::new(&waypoints)?;
    let heading = path.segment(0).map_or(0.0, |s| s.psi_p);

    let mut autopilot = build_autopilot(&waypoints, &vehicle)?;
    let mut vehicle_sim = SimulatedVehicle::new(&vehicle, waypoints[0], heading)?;
    println!(
        "onboard loop at {:.0} Hz: {} waypoints, {:.0} m of path, {} thrusters",
        1.0 / PERIOD,
        path.len(),
        path.total_length(),
        N_THRUSTERS
    );

    let max_ticks = (1500.0 / PERIOD) as usize;
    // Host-side bookkeeping (allocated up front; the autopilot itself never allocates).
    let mut busy: Vec<Duration> = Vec::with_capacity(max_ticks);
    let wall_start = Instant::now();
    let mut deadline = wall_start;
    for k in 0..max_ticks {
        let t = k as f64 * PERIOD;
        let nav = vehicle_sim.navigation();
        let t0 = Instant::now();
        let (rpm, g) = tick(&mut autopilot, t, &nav);
        busy.push(t0.elapsed());
        vehicle_sim.write_rpm(&rpm);

        if k % (150.0 / PERIOD) as usize == 0 {
            println!(
                "t = {t:6.1} s  segment {:2}  pos = ({:5.1}, {:5.1}, {:4.1}) m  y_e = {:+.3} m  u = {:.2} m/s  rpm = [{}]",
                g.segment,
                nav.eta.x,
                nav.eta.y,
                nav.eta.z,
                g.y_e,
                nav.nu.x,
                rpm.iter().map(|r| format!("{r:+5.0}")).collect::<Vec<_>>().join(" ")
            );
        }
        if g.finished {
            println!("t = {t:6.1} s  survey complete at ({:.1}, {:.1}, {:.1}) m", nav.eta.x, nav.eta.y, nav.eta.z);
            break;
        }

        vehicle_sim.advance(t, PERIOD);
        if realtime {
            // A real host waits for its timer here.
            deadline += Duration::from_secs_f64(PERIOD);
            std::thread::sleep(deadline.saturating_duration_since(Instant::now()));
        }
    }
    let ticks = busy.len();
    let mean = busy.iter().sum::<Duration>().as_secs_f64() / ticks.max(1) as f64;
    busy.sort_unstable();
    let quantile = |q: f64| busy.get(((ticks as f64 - 1.0) * q) as usize).map_or(0.0, Duration::as_secs_f64);
    println!(
        "{ticks} ticks; autopilot time per tick: mean {:.2} µs, median {:.2} µs, 99.9% {:.2} µs, max {:.2} µs \
         (max includes OS preemption; period {:.0} ms); wall time {:.2} s",
        mean * 1e6,
        quantile(0.5) * 1e6,
        quantile(0.999) * 1e6,
        quantile(1.0) * 1e6,
        PERIOD * 1e3,
        wall_start.elapsed().as_secs_f64()
    );
    Ok(())
}
