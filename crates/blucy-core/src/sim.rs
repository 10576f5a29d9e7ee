//! The closed loop: 6-DOF plant with thruster rpm dynamics integrated by RK4 at `sim.dt`; guidance,
//! controller and allocation at `sim.control_period` with zero-order hold in between; disturbances,
//! seeded parameter uncertainty, a constant current and optional thruster failures; the run's
//! [`Log`](crate::log::Log); and a status that says how and where the run ended.
//!
//! The per-step path (guidance update, controller update, allocation, RK4) allocates nothing; the log
//! grows by `Vec` appends into the room reserved for the mission's own time limit (amortised doubling
//! beyond it, see [`crate::log`]).

use std::sync::mpsc;

use nalgebra::{SVector, Vector3, Vector6};

use crate::actuators::allocation::Allocator;
use crate::actuators::thruster::ThrusterSet;
use crate::actuators::thruster_lanes::Shafts;
use crate::autopilot::Autopilot;
use crate::config::{FailureMode, RunConfig, SimConfig, ThrusterFailure};
use crate::control::lanes::{Lanes, Sse2};
use crate::control::AnyController;
use crate::environment::{Flow, FluidInertia, Sea};
use crate::error::{Error, Result};
use crate::guidance::los::{GuidanceOutput, LosGuidance};
use crate::guidance::path::Path;
use crate::integrate::System;
use crate::lag_step;
use crate::leg_metrics::LegMetrics;
use crate::log::{Log, LogColumnSet};
use crate::log_sink::{self, HereSink, RowSink, ThreadSink};
use crate::metrics::{Metrics, MetricsStream};
use crate::model::design::DesignModel;
use crate::model::kinematics::{eta_dot_rotated as kinematics_eta_dot_rotated, ned_to_body, rotation, EulerTrig};
use crate::model::plant::Plant;
use crate::model::surface::FreeSurface;
use crate::model::uncertainty::{perturbation, Disturbance};
use crate::model::{VehicleParams, N_THRUSTERS};
use crate::navigation::SimulatedNavigation;
use crate::sensors::SuiteKind;
use crate::tether_coupling::{TetherCoupling, TetherSnapshot};

/// Size of the closed-loop state: `[eta (6); nu (6); rpm (6)]`.
pub const STATE_DIM: usize = 12 + N_THRUSTERS;

/// The plant with its thrusters, disturbances and current, as one [`System`] for RK4.
#[derive(Clone, Debug)]
pub struct ClosedLoopPlant {
    /// The 6-DOF rigid-body and hydrodynamic model (possibly perturbed, Case 2).
    pub plant: Plant,
    /// The six thrusters (possibly with perturbed thrust coefficients).
    pub thrusters: ThrusterSet,
    /// External disturbance.
    pub disturbance: Disturbance,
    /// Velocity of the water in NED, held over the step (current plus waves; see [`crate::environment`]) [m/s].
    pub current: Vector3<f64>,
    /// The water's acceleration and the coefficients it acts through (waves); `None` for still or
    /// steadily moving water.
    pub accelerating_water: Option<AcceleratingWater>,
    /// Elevation of the sea surface above the vehicle, held over the step [m] (up; 0 in calm water): the
    /// free surface the hull and the thrusters emerge from is at depth `-surface_elevation`.
    pub surface_elevation: f64,
    /// Injected thruster failures.
    pub failures: Vec<ThrusterFailure>,
    /// The free surface (buoyancy loss as the hull emerges, thrusters out of the water).
    pub surface: FreeSurface,
    /// Wrench of the tether on the vehicle, body axes `[X, Y, Z, K, M, N]`, held over the step (zero
    /// without a tether; [`crate::tether_coupling`]) [N, N m].
    pub tether_tau: Vector6<f64>,
}

/// Accelerating water held over a step: its acceleration and the vehicle's fluid-inertia coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AcceleratingWater {
    /// Acceleration of the water in NED [m/s^2].
    pub acceleration: Vector3<f64>,
    /// The vehicle's displaced mass, centre of buoyancy and added mass.
    pub inertia: FluidInertia,
}

/// What a log row evaluated at a state and the first RK4 stage of the next step from that state share: the
/// attitude's sines and cosines, `R(Theta)` and the thrusters' wrench, with the bits of the water they
/// were evaluated in (a step in other water evaluates them again). Only [`Simulation::run`] keeps one, at
/// its log rows, and its next plant step takes it: the state cannot change in between.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FirstStage {
    water_bits: [u64; 4],
    trig: EulerTrig,
    rot: nalgebra::Matrix3<f64>,
    thrust: [f64; 6],
}

impl FirstStage {
    /// Whether this was evaluated in the water `world` holds now.
    fn holds_for(&self, world: &ClosedLoopPlant) -> bool {
        // Entry by entry: as one comparison of arrays, the water's bits (just written as scalars) were
        // stored and read back as wider vectors, a load that waits for the stores to complete.
        let [a0, a1, a2, a3] = self.water_bits;
        let [b0, b1, b2, b3] = world.water_bits();
        ((a0 ^ b0) | (a1 ^ b1) | (a2 ^ b2) | (a3 ^ b3)) == 0
    }
}

/// The ZOH input of [`ClosedLoopPlant`]: the rpm commands.
pub type RpmCommand = [f64; N_THRUSTERS];

impl ClosedLoopPlant {
    /// The vehicle in still water: its plant and thrusters, no disturbance, no current, no failure
    /// (identification trials, tests). Fails if `vehicle` is invalid.
    pub fn still_water(vehicle: &VehicleParams) -> Result<Self> {
        Ok(Self {
            plant: Plant::new(vehicle)?,
            thrusters: ThrusterSet::new(vehicle),
            disturbance: Disturbance::default(),
            current: Vector3::zeros(),
            accelerating_water: None,
            surface_elevation: 0.0,
            failures: Vec::new(),
            surface: FreeSurface::new(vehicle),
            tether_tau: Vector6::zeros(),
        })
    }

    /// The body-frame current `nu_c = [R^T v_c; 0]` (Fossen 2021, eq 10.4, irrotational).
    pub fn nu_current(&self, eta: &Vector6<f64>) -> Vector6<f64> {
        let r = rotation(eta.w, eta.a, eta.b);
        let vc = r.transpose() * self.current;
        Vector6::new(vc.x, vc.y, vc.z, 0.0, 0.0, 0.0)
    }

    /// Depth [m] below the free surface of a point at depth `z` (NED): `z` plus the wave elevation held
    /// over the step ([`ClosedLoopPlant::surface_elevation`]).
    #[inline]
    pub fn depth_below_surface(&self, z: f64) -> f64 {
        z + self.surface_elevation
    }

    /// Applies the failures active at time `t` to the rpm commands.
    pub fn effective_command(&self, t: f64, cmd: &RpmCommand) -> RpmCommand {
        let mut c = *cmd;
        for f in &self.failures {
            if t >= f.time {
                if let Some(ci) = c.get_mut(f.index()) {
                    *ci = match f.mode {
                        FailureMode::Dead => 0.0,
                        FailureMode::Stuck => f.stuck_rpm,
                    };
                }
            }
        }
        c
    }

    /// The external disturbance `tau_dist(t)` acting on the plant, body axes `[X, Y, Z, K, M, N]` [N, N m]:
    /// the scenario's disturbance plus the tether's wrench held over the step.
    #[inline]
    pub fn external_tau(&self, t: f64) -> Vector6<f64> {
        self.disturbance.tau(t, &self.plant) + self.tether_tau
    }

    /// The external disturbance as the accelerations it alone causes in the controlled channels
    /// `[u, w, r]`: `tau_dist` over the plant's own inertia with added mass, `[X/M_11, Z/M_33, N/M_66]`
    /// [m/s², m/s², rad/s²], the quantity the controller's lumped estimate should follow (docs/model.md).
    pub fn disturbance_accelerations(&self, t: f64) -> Vector3<f64> {
        self.channel_accelerations(&self.external_tau(t))
    }

    /// A body-axes wrench `d` as the accelerations it alone causes in the controlled channels `[u, w, r]`,
    /// `[X/M_11, Z/M_33, N/M_66]` (see [`Self::disturbance_accelerations`]).
    pub fn channel_accelerations(&self, d: &Vector6<f64>) -> Vector3<f64> {
        let m = self.plant.mass_matrix();
        let div = |f: f64, i: usize| match m.get((i, i)) {
            Some(&mi) if mi > 0.0 => f / mi,
            _ => f64::NAN,
        };
        Vector3::new(div(d.x, 0), div(d.z, 2), div(d.b, 5))
    }

    /// Thruster wrench (eqs 4-5) at the state `x`, thrusters out of the water giving nothing.
    pub fn thruster_wrench(&self, x: &SVector<f64, STATE_DIM>) -> crate::actuators::thruster::ThrusterWrench {
        self.first_stage(x).0
    }

    /// The thrusters' wrench at the state `x` (as [`Self::thruster_wrench`]), their shaft power
    /// ([`crate::actuators::thruster::shaft_power`]) and what the first RK4 stage
    /// of a step from `x` in the same water can take from it instead of evaluating it again.
    ///
    /// On x86-64 with AVX2 (detected at run time, with `std`) it is compiled for it, as the plant step is
    /// (`pulp`'s dispatch; no fused multiply-add: the same bits).
    fn first_stage(
        &self,
        x: &SVector<f64, STATE_DIM>,
    ) -> (crate::actuators::thruster::ThrusterWrench, f64, FirstStage) {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if let Some(simd) = pulp::x86::V3::try_new() {
            // The closure consumes the token, so that it is `FnOnce` only (see `Once`).
            let once = crate::control::lanes::Once;
            return simd.vectorize(
                #[inline(always)]
                move || {
                    once.consume();
                    self.first_stage_on(simd, x)
                },
            );
        }
        self.first_stage_on(Sse2, x)
    }

    /// What a log row takes from [`Self::first_stage`] at `x`: the thrusts, `[X, Z, N]` of the wrench and
    /// the shaft power; the rest kept in `kept` for the next plant step (written where the caller keeps
    /// it, not returned and copied).
    fn first_stage_for_row(
        &self,
        x: &SVector<f64, STATE_DIM>,
        kept: &mut Option<FirstStage>,
    ) -> ([f64; N_THRUSTERS], [f64; 3], f64) {
        #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
        #[inline(always)]
        fn row_part<L: Lanes>(
            world: &ClosedLoopPlant,
            l: L,
            x: &SVector<f64, STATE_DIM>,
            kept: &mut Option<FirstStage>,
        ) -> ([f64; N_THRUSTERS], [f64; 3], f64) {
            let (w, power, k) = world.first_stage_on(l, x);
            *kept = Some(k);
            (w.thrust, [w.tau.x, w.tau.z, w.tau.b], power)
        }
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if let Some(simd) = pulp::x86::V3::try_new() {
            // The closure consumes the token, so that it is `FnOnce` only (see `Once`).
            let once = crate::control::lanes::Once;
            return simd.vectorize(
                #[inline(always)]
                move || {
                    once.consume();
                    row_part(self, simd, x, kept)
                },
            );
        }
        row_part(self, Sse2, x, kept)
    }

    /// [`Self::first_stage`] on the lanes `l`: the operations of the plant's first stage
    /// ([`Self::body_derivative_in`]), the thrusters' fractions under water left out when every disc is
    /// (each exactly 1).
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    fn first_stage_on<L: Lanes>(
        &self,
        l: L,
        x: &SVector<f64, STATE_DIM>,
    ) -> (crate::actuators::thruster::ThrusterWrench, f64, FirstStage) {
        let [_, _, pz, phi, theta, psi, u, v, w, p, q, r, n0, n1, n2, n3, n4, n5] = x.data.0[0];
        // The same sines and cosines as the plant's derivative (side by side).
        let trig = EulerTrig::side_by_side_on(l, phi, theta, psi);
        let rot = trig.rotation();
        // In still water nu_r = nu, as the derivative takes it ([`Self::in_still_water`]).
        let nu_r = if self.in_still_water() {
            [u, v, w, p, q, r]
        } else {
            let vc = self.current_in_body(&rot);
            [u - vc[0], v - vc[1], w - vc[2], p, q, r]
        };
        let z = self.depth_below_surface(pz);
        let wet = if self.surface.every_thruster_wet(z) {
            None
        } else {
            Some(self.surface.thruster_immersion(z, &trig.down_in_body()))
        };
        let rpm = [n0, n1, n2, n3, n4, n5];
        let wrench = self.thrusters.wrench_immersed_on(l, &rpm, &nu_r, wet.as_ref());
        let power = shaft_power_on(l, &rpm, &wrench.torque);
        let kept = FirstStage {
            water_bits: self.water_bits(),
            trig,
            rot,
            thrust: [wrench.tau.x, wrench.tau.y, wrench.tau.z, wrench.tau.w, wrench.tau.a, wrench.tau.b],
        };
        (wrench, power, kept)
    }

    /// Whether the water is still: no current and no waves' velocity over the step (every component of
    /// [`Self::current`] zero, of either sign). Then `v_c^b = R^T v_c` and the current's terms are zeros
    /// (Fossen 2021, eq 10.4), and the derivative takes `nu_r = nu` and leaves them out: subtracting a
    /// zero changes at most the sign of a result that is itself exactly zero, so the values are the
    /// general form's.
    #[inline]
    pub fn in_still_water(&self) -> bool {
        self.current == Vector3::zeros()
    }

    /// The bits of what the thrusters' wrench depends on besides the state: the water's velocity and the
    /// surface's elevation.
    fn water_bits(&self) -> [u64; 4] {
        [self.current.x, self.current.y, self.current.z, self.surface_elevation].map(f64::to_bits)
    }

    /// The water's velocity in body axes, `v_c^b = R^T v_c` with `rot = R(Theta)` (Fossen 2021, eq 10.4),
    /// the sums in the order of the matrix product.
    #[inline]
    fn current_in_body(&self, rot: &nalgebra::Matrix3<f64>) -> [f64; 3] {
        ned_to_body(rot, &self.current)
    }

    /// `[eta_dot; nu_dot]` of the rigid body at time `t`, state `x = [eta; nu]` and shaft speeds `rpm`:
    /// eq 3 with the thrusters' wrench (eqs 4-5, scaled by each thruster's immersion), the disturbance,
    /// the current and waves (the water's velocity, and the force of its acceleration), and the buoyancy
    /// lost at the free surface (`model::surface`, the surface displaced by the waves).
    pub fn body_derivative(&self, t: f64, x: &SVector<f64, 12>, rpm: &[f64; N_THRUSTERS]) -> SVector<f64, 12> {
        self.body_derivative_kept(&self.external_tau(t), x, rpm, None)
    }

    /// [`Self::body_derivative`] with the external disturbance `external` ([`Self::external_tau`] at the
    /// stage's time, which RK4's two middle stages share) and the attitude's trigonometry and the
    /// thrusters' wrench taken from `kept` when given (the caller has checked that it was evaluated at
    /// this state and in this water).
    ///
    /// On x86-64 with AVX2 (detected at run time, with `std`) the same code is compiled for it (`pulp`'s
    /// dispatch; no fused multiply-add, so the same results to the bit) in fewer instructions.
    pub(crate) fn body_derivative_kept(
        &self,
        external: &Vector6<f64>,
        x: &SVector<f64, 12>,
        rpm: &[f64; N_THRUSTERS],
        kept: Option<&FirstStage>,
    ) -> SVector<f64, 12> {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if let Some(simd) = pulp::x86::V3::try_new() {
            // The closure consumes the token, so that it is `FnOnce` only (see `Once`).
            let once = crate::control::lanes::Once;
            return simd.vectorize(
                #[inline(always)]
                move || {
                    once.consume();
                    self.body_derivative_here(simd, external, x, rpm, kept)
                },
            );
        }
        self.body_derivative_here(Sse2, external, x, rpm, kept)
    }

    /// [`Self::body_derivative_kept`] on the lanes `l` (whatever instruction set the caller is compiled
    /// for).
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    pub(crate) fn body_derivative_here<L: Lanes>(
        &self,
        l: L,
        external: &Vector6<f64>,
        x: &SVector<f64, 12>,
        rpm: &[f64; N_THRUSTERS],
        kept: Option<&FirstStage>,
    ) -> SVector<f64, 12> {
        if self.in_still_water() {
            self.body_derivative_in::<L, true>(l, external, x, &self.thrusters.shafts_on(l, rpm), kept)
        } else {
            self.body_derivative_in::<L, false>(l, external, x, &self.thrusters.shafts_on(l, rpm), kept)
        }
    }

    /// [`Self::body_derivative_here`] in still water (`STILL`, [`Self::in_still_water`], checked by the
    /// caller: `nu_r = nu`, no current's terms) or in moving water, with the shaft speeds' part of the
    /// thrusters' evaluation `shafts` ([`ThrusterSet::shafts_on`]).
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    pub(crate) fn body_derivative_in<L: Lanes, const STILL: bool>(
        &self,
        l: L,
        external: &Vector6<f64>,
        x: &SVector<f64, 12>,
        shafts: &Shafts<L>,
        kept: Option<&FirstStage>,
    ) -> SVector<f64, 12> {
        let [_, _, pz, phi, theta, psi, u, v, w, p, q, r] = x.data.0[0];
        let nu = [u, v, w, p, q, r];
        // The attitude's sines and cosines, and R(Theta) (Fossen 2021, eq 2.18), once for the current, the
        // plant and J (kinematics).
        // (`if let`, not `Option::map_or_else`: a closure handed to a function that is not inlined would
        // leave the AVX2 dispatch.)
        let (trig, rot) = if let Some(k) = kept {
            (k.trig, k.rot)
        } else {
            let trig = EulerTrig::side_by_side_on(l, phi, theta, psi);
            (trig, trig.rotation())
        };
        let down = trig.down_in_body();
        // Body-frame current nu_c = [R^T v_c; 0] (Fossen 2021, eq 10.4, irrotational); none in still water.
        let vc = if STILL { None } else { Some(self.current_in_body(&rot)) };
        let nu_r = if let Some(vc) = &vc { [u - vc[0], v - vc[1], w - vc[2], p, q, r] } else { nu };
        // Depth below the (wave-displaced) free surface.
        let z = self.depth_below_surface(pz);
        let thrust = if let Some(k) = kept {
            k.thrust
        } else if self.surface.every_thruster_wet(z) {
            self.thrusters.tau_submerged_on(l, shafts, &nu_r)
        } else {
            self.thrusters.tau_immersed_on(l, shafts, &nu_r, &self.surface.thruster_immersion(z, &down))
        };
        // Buoyancy B (1 - f(z)) in g(eta) (Fossen 2021, eqs 4.5-4.6): the lost part as a generalised force.
        let lost = self.surface.buoyancy_loss(z, &down);
        let mut tau = [0.0; 6];
        for (((o, &th), &e), &l) in tau.iter_mut().zip(&thrust).zip(external.iter()).zip(lost.iter()) {
            *o = (th + e) + l;
        }
        if let Some(water) = &self.accelerating_water {
            // Froude-Krylov plus added-mass force of accelerating water (Morison form, environment::morison),
            // on the submerged part of the hull only.
            let f = water.inertia.force(&trig, &water.acceleration) * (1.0 - self.surface.emerged_fraction(z));
            for (o, &fi) in tau.iter_mut().zip(f.iter()) {
                *o += fi;
            }
        }
        let nu_dot = self.plant.accelerations_on(l, &trig, &nu, vc.as_ref(), &tau);
        // Fossen 2021, eq 2.40: eta_dot = J_Theta(eta) nu, block-wise.
        let eta_dot = kinematics_eta_dot_rotated(&trig, &rot, &nu);
        let [e0, e1, e2, e3, e4, e5] = eta_dot;
        let [a0, a1, a2, a3, a4, a5] = nu_dot;
        SVector::<f64, 12>::from([e0, e1, e2, e3, e4, e5, a0, a1, a2, a3, a4, a5])
    }
}

/// Total shaft power `P = Σ 2 pi |n_i Q_i|` with `n_i = rpm_i / 60` ([`crate::actuators::thruster::shaft_power`])
/// on the lanes `l`: each thruster's term by the scalar form's operations, the sum in the thrusters' order
/// (the same bits).
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn shaft_power_on<L: Lanes>(l: L, rpm: &[f64; N_THRUSTERS], torque: &[f64; N_THRUSTERS]) -> f64 {
    let (two_pi, sixty) = (l.splat(2.0 * core::f64::consts::PI), l.splat(60.0));
    let term = |n: [f64; 4], q: [f64; 4]| l.store(l.mul(two_pi, l.abs(l.mul(l.div(l.load(n), sixty), l.load(q)))));
    let ([n0, n1, n2, n3, n4, n5], [q0, q1, q2, q3, q4, q5]) = (*rpm, *torque);
    let [p0, p1, p2, p3] = term([n0, n1, n2, n3], [q0, q1, q2, q3]);
    // (The idle lanes repeat the last two thrusters: see `thruster_lanes::pack`.)
    let [p4, p5, _, _] = term([n4, n5, n4, n5], [q4, q5, q4, q5]);
    // `Iterator::sum` starts from a zero that leaves the first term (`+0` or positive, or NaN) as it is.
    ((((p0 + p1) + p2) + p3) + p4) + p5
}

fn rpm_of(x: &SVector<f64, STATE_DIM>) -> [f64; N_THRUSTERS] {
    let mut rpm = [0.0; N_THRUSTERS];
    for (r, &xi) in rpm.iter_mut().zip(x.fixed_rows::<N_THRUSTERS>(12).iter()) {
        *r = xi;
    }
    rpm
}

impl System<STATE_DIM> for ClosedLoopPlant {
    type Input = RpmCommand;

    fn derivative(&self, t: f64, x: &SVector<f64, STATE_DIM>, u: &RpmCommand) -> SVector<f64, STATE_DIM> {
        let rpm = rpm_of(x);
        let body: SVector<f64, 12> = x.fixed_rows::<12>(0).into_owned();
        let cmd = self.effective_command(t, u);
        let mut dx = SVector::<f64, STATE_DIM>::zeros();
        dx.fixed_rows_mut::<12>(0).copy_from(&self.body_derivative(t, &body, &rpm));
        for (((d, th), &n), &c) in dx
            .fixed_rows_mut::<N_THRUSTERS>(12)
            .iter_mut()
            .zip(self.thrusters.thrusters().iter())
            .zip(rpm.iter())
            .zip(cmd.iter())
        {
            *d = th.rpm_rate(n, c);
        }
        dx
    }
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatusKind {
    /// The guidance reported the path complete.
    Completed,
    /// The time limit `sim.duration` was reached first.
    TimeLimit,
    /// The state became non-finite or left the safe envelope.
    Diverged,
    /// The caller asked the run to stop (e.g. Ctrl-C).
    Interrupted,
    /// Thruster failures left the healthy thrusters unable to produce `X`, `Z` and `N`: the autopilot
    /// stopped every thruster and the vehicle rose to the surface (the mission was abandoned).
    FailSafe,
}

impl StatusKind {
    /// Lower-case name, as written in files and shown to users.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::TimeLimit => "time_limit",
            Self::Diverged => "diverged",
            Self::Interrupted => "interrupted",
            Self::FailSafe => "failsafe",
        }
    }
}

/// Status of a finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct Status {
    /// How it ended.
    pub kind: StatusKind,
    /// The plant step at which it ended.
    pub step: usize,
    /// The simulated time at which it ended [s].
    pub time: f64,
    /// Human-readable reason.
    pub reason: String,
}

/// One injected thruster failure and what the autopilot made of it.
#[derive(Clone, Debug, PartialEq)]
pub struct FailureReport {
    /// Thruster number, 1-based.
    pub thruster: usize,
    /// What was injected.
    pub mode: FailureMode,
    /// When it was injected [s].
    pub injected_at: f64,
    /// When the autopilot detected it from the rpm feedback [s] (`None`: never, e.g. never commanded).
    pub detected_at: Option<f64>,
}

/// Everything a run returns.
#[derive(Clone, Debug)]
pub struct SimResult {
    /// The log up to the last step simulated.
    pub log: Log,
    /// How the run ended.
    pub status: Status,
    /// Metrics of docs/metrics.md computed from the log.
    pub metrics: Metrics,
    /// The depth and cross-track errors of each straight leg (one entry per segment, docs/metrics.md).
    pub legs: Vec<LegMetrics>,
    /// The injected thruster failures, in the order of the configuration, with their detection.
    pub failures: Vec<FailureReport>,
    /// When the fail-safe was engaged [s], if it was.
    pub failsafe_at: Option<f64>,
    /// Snapshots of the tether's shape (every `scenario.tether.snapshot_interval` and at the end; empty
    /// without a tether).
    pub tether_shapes: Vec<TetherSnapshot>,
}

/// A ready-to-run closed loop: plant, guidance, controller and allocator built from a configuration.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The plant side (truth).
    pub world: ClosedLoopPlant,
    /// Guidance, controller and allocator (built on the nominal vehicle: the control side never sees the
    /// truth), on the simulation's own copy of the waypoints.
    pub autopilot: Autopilot<Vec<[f64; 3]>>,
    /// The configuration.
    pub config: RunConfig,
    /// The state `[eta; nu; rpm]`.
    pub x: SVector<f64, STATE_DIM>,
    /// Simulated time [s].
    pub t: f64,
    /// Plant steps taken.
    pub step: usize,
    /// The time limit of the run [s]: `sim.duration`, or derived from the mission when it is not set
    /// ([`SimConfig::auto_duration`]).
    pub time_limit: f64,
    /// The onboard sensors and navigation filter the controller flies on (`[scenario.sensors] suite =
    /// "typical"`); `None`: the controller is fed the true state.
    pub navigation: Option<SimulatedNavigation>,
    /// Current and waves, with their state.
    pub sea: Sea,
    /// The water's motion at the vehicle over the last step.
    pub flow: Flow,
    /// The tether (`[scenario.tether] enabled`), advanced with the vehicle; `None`: a free vehicle.
    pub tether: Option<TetherCoupling>,
    fluid: FluidInertia,
    /// The first RK4 stage's share of the last log row ([`FirstStage`]), for the next plant step.
    kept: Option<FirstStage>,
}

impl Simulation {
    /// Builds the closed loop. The plant is the (Case 2: perturbed) vehicle; guidance, controller and
    /// allocator use the nominal vehicle. The vehicle starts at rest at the first waypoint, heading
    /// along the first segment.
    pub fn new(waypoints: &[[f64; 3]], vehicle: &VehicleParams, config: &RunConfig) -> Result<Self> {
        vehicle.validate()?;
        config.validate()?;
        let path = Path::new(waypoints.to_vec())?;
        let (truth, thrust_factor) = if config.scenario.uncertainty > 0.0 {
            let p = perturbation(vehicle, config.scenario.uncertainty, config.sim.seed);
            (p.params, p.thrust_factor)
        } else {
            (vehicle.clone(), [1.0; N_THRUSTERS])
        };
        let plant = Plant::new(&truth)?;
        let sc = &config.scenario;
        if !sc.waves.is_calm() || sc.current.has_gauss_markov() {
            if let Some(i) = waypoints.iter().position(|w| w[2] > sc.water_depth) {
                return Err(Error::InvalidPath { index: i, reason: "deeper than scenario.water_depth" });
            }
        }
        let sea = Sea::new(&sc.current, &sc.waves, sc.water_depth, truth.gravity, config.sim.dt, config.sim.seed)?;
        let fluid = FluidInertia::new(&plant);
        let thrusters = ThrusterSet::with_thrust_factor(&truth, thrust_factor).with_lag_step(config.sim.dt);
        let allocator = Allocator::new(vehicle)?;
        let design = DesignModel::from_params(vehicle);
        let controller = AnyController::new(&config.controller, design)?;
        let psi0 = path.segment(0).map_or(0.0, |s| s.psi_p);
        let start = path.waypoint(0).unwrap_or_else(Vector3::zeros);
        let time_limit = config.sim.time_limit(&path, &config.guidance);
        check_against_the_run(waypoints, vehicle, config, time_limit)?;
        check_log_size(&config.sim, time_limit)?;
        let guidance = LosGuidance::new(config.guidance.clone(), path)?;
        let mut x = SVector::<f64, STATE_DIM>::zeros();
        {
            let mut eta0 = x.fixed_rows_mut::<6>(0);
            eta0.x = start.x;
            eta0.y = start.y;
            eta0.z = start.z;
            eta0.b = psi0;
        }
        let world = ClosedLoopPlant {
            plant,
            thrusters,
            disturbance: config.scenario.disturbance.clone(),
            current: Vector3::zeros(),
            accelerating_water: None,
            surface_elevation: 0.0,
            failures: config.scenario.thruster_failures.clone(),
            surface: FreeSurface::new(&truth),
            tether_tau: Vector6::zeros(),
        };
        let tether = if sc.tether.enabled {
            sc.tether.check_reach(waypoints)?;
            let eta0: Vector6<f64> = x.fixed_rows::<6>(0).into_owned();
            Some(TetherCoupling::new(&sc.tether, &start, &eta0, config.sim.dt)?)
        } else {
            None
        };
        let sensors = &config.scenario.sensors;
        let navigation = match sensors.suite {
            SuiteKind::Ideal => None,
            SuiteKind::Typical => {
                let eta0: Vector6<f64> = x.fixed_rows::<6>(0).into_owned();
                let nu0: Vector6<f64> = x.fixed_rows::<6>(6).into_owned();
                // The DVL tracks the scenario's flat seabed.
                let suite = crate::sensors::SensorSuite { seabed_depth: sc.water_depth, ..sensors.sensor_suite() };
                Some(SimulatedNavigation::new(
                    &suite,
                    &sensors.filter,
                    sensors.latency_steps(config.sim.dt),
                    sensors.velocity_smoothing(config.sim.dt),
                    config.sim.seed,
                    &eta0,
                    &nu0,
                    truth.gravity,
                )?)
            }
        };
        Ok(Self {
            world,
            autopilot: Autopilot::with_health(guidance, controller, allocator, config.health),
            config: config.clone(),
            x,
            t: 0.0,
            step: 0,
            time_limit,
            navigation,
            sea,
            flow: Flow::default(),
            tether,
            fluid,
            kept: None,
        }
        .with_flow_at_start())
    }

    /// Sets the flow the plant sees to the sea's at the start (`t = 0`).
    fn with_flow_at_start(mut self) -> Self {
        let flow = self.sea.flow(0.0, &self.eta().fixed_rows::<3>(0).into_owned());
        self.hold_flow(flow);
        let eta = self.eta();
        if let Some(tether) = &self.tether {
            self.world.tether_tau = tether.wrench(&eta);
        }
        self
    }

    /// Holds `flow` in the plant for the next step.
    fn hold_flow(&mut self, flow: Flow) {
        self.flow = flow;
        self.world.current = flow.velocity();
        self.world.surface_elevation = flow.elevation;
        if !self.sea.waves().is_calm() {
            self.world.accelerating_water =
                Some(AcceleratingWater { acceleration: flow.wave_acceleration, inertia: self.fluid });
        } else if self.world.accelerating_water.is_some() {
            // (Calm water holds none: written only when it did, not at every step.)
            self.world.accelerating_water = None;
        }
    }

    /// `eta` of the current state.
    pub fn eta(&self) -> Vector6<f64> {
        self.x.fixed_rows::<6>(0).into_owned()
    }

    /// `nu` of the current state.
    pub fn nu(&self) -> Vector6<f64> {
        self.x.fixed_rows::<6>(6).into_owned()
    }

    /// One control update: thruster health from the measured rpm, guidance, controller, allocation (no
    /// allocation on the heap).
    pub fn control_update(&mut self) -> GuidanceOutput {
        // The navigation solution: the truth, or the filter's estimate as it reaches the controller.
        let (eta, nu) = self.navigation.as_ref().map_or_else(|| (self.eta(), self.nu()), SimulatedNavigation::estimate);
        let rpm = rpm_of(&self.x);
        self.autopilot.update_in_place(self.t, self.config.sim.control_period, &eta, &nu, &rpm)
    }

    /// One plant step: RK4 on the rigid body with the rpm commands of the last control update held
    /// (zero-order hold) and the motor lag solved exactly ([`crate::lag_step`]).
    pub fn plant_step(&mut self) {
        let rpm_cmd = self.autopilot.last_allocation().rpm;
        self.plant_step_with(&rpm_cmd);
    }

    /// One plant step with the commands `rpm_cmd` held: the plant side alone, for a host that runs its own
    /// autopilot (the C ABI's simulated vehicle steps the simulator's plant through this).
    pub fn plant_step_with(&mut self, rpm_cmd: &RpmCommand) {
        let dt = self.config.sim.dt;
        // The commands as the failed thrusters execute them.
        let rpm_cmd = self.world.effective_command(self.t, rpm_cmd);
        // The sea over the step: the Gauss-Markov current stepped, the waves at the midpoint (environment).
        let position = self.eta().fixed_rows::<3>(0).into_owned();
        let flow = self.sea.advance(self.t, dt, &position);
        self.hold_flow(flow);
        // The last log row's attitude and thrust (taken at this state: only `run` records and keeps them),
        // if it was taken in this water.
        let kept = self.kept.as_ref().filter(|k| k.holds_for(&self.world));
        lag_step::step_kept_in_place(&self.world, self.t, &mut self.x, &rpm_cmd, dt, kept);
        self.kept = None;
        self.step += 1;
        self.t = self.step as f64 * dt;
        let (eta, nu, t) = (self.eta(), self.nu(), self.t);
        if let Some(tether) = &mut self.tether {
            // The cable follows the vehicle over the same step, in the current the vehicle saw; its wrench
            // at the end of the step is held over the next one (tether_coupling).
            self.world.tether_tau = tether.advance(t, dt, &eta, &nu, &self.flow.current);
        }
        if let Some(nav) = &mut self.navigation {
            nav.step(t, dt, &eta, &nu);
        }
    }

    /// Checks the state and the controller's command against finiteness, and the state against the
    /// envelope; returns the reason if it left it.
    #[inline]
    pub fn divergence(&self) -> Option<String> {
        // The common case, every check passed, tested first; the reason is worked out only when one fails.
        let env = &self.config.sim.envelope;
        let x = &self.x.data.0[0];
        // The sum of the values is not finite if one of them is not (a NaN stays NaN, an infinity stays
        // infinite or meets the other sign's and gives NaN), and may be for finite values only if it
        // overflows, which the reason's own checks (one by one) then clear: one addition per value.
        let sum = x.iter().chain(self.autopilot.last_control().tau.iter()).fold(0.0, |s, &v| s + v);
        let finite = sum.is_finite();
        let [_, _, depth, roll, pitch, ..] = *x;
        let inside = roll.to_degrees().abs() <= env.max_roll_deg
            && pitch.to_degrees().abs() <= env.max_pitch_deg
            && depth >= env.min_depth
            && depth <= env.max_depth
            && speed_within(self.x.fixed_rows::<3>(6).norm_squared(), env.max_speed);
        if finite && inside {
            None
        } else {
            self.divergence_reason()
        }
    }

    /// The reason of [`Simulation::divergence`], checked in order (`None` if every check passes).
    #[cold]
    #[inline(never)]
    fn divergence_reason(&self) -> Option<String> {
        // Every element checked (no early exit: the common case is a finite state, checked without branches).
        if !self.x.iter().fold(true, |ok, v| ok & v.is_finite()) {
            return Some("the state became non-finite".into());
        }
        if !self.autopilot.last_control().tau.iter().fold(true, |ok, v| ok & v.is_finite()) {
            return Some("the controller's command [X, Z, N] became non-finite (gains too large?)".into());
        }
        let env = &self.config.sim.envelope;
        let eta = self.eta();
        let nu = self.nu();
        let (roll, pitch) = (eta.w.to_degrees(), eta.a.to_degrees());
        if roll.abs() > env.max_roll_deg {
            return Some(format!("roll {roll:.1} deg exceeds the envelope's {:.1} deg", env.max_roll_deg));
        }
        if pitch.abs() > env.max_pitch_deg {
            return Some(format!("pitch {pitch:.1} deg exceeds the envelope's {:.1} deg", env.max_pitch_deg));
        }
        if eta.z < env.min_depth {
            return Some(format!(
                "depth {:.2} m is above the envelope's minimum {:.2} m (sim.envelope.min_depth)",
                eta.z, env.min_depth
            ));
        }
        if eta.z > env.max_depth {
            return Some(format!("depth {:.1} m exceeds the envelope's {:.1} m", eta.z, env.max_depth));
        }
        let speed = nu.fixed_rows::<3>(0).norm();
        if speed > env.max_speed {
            return Some(format!("speed {speed:.2} m/s exceeds the envelope's {:.2} m/s", env.max_speed));
        }
        None
    }

    /// Appends one row to `log` through `block` (the row waits there until the block is full or appended,
    /// [`LogBlock::append_to`]): the state, the guidance's and the controller's outputs, the thrusters'
    /// wrench at the state (evaluated once, its thrusts and torques giving the power), the disturbance
    /// (evaluated once for its wrench and its accelerations), the sea, the navigation and the tether, into
    /// the block `sink` hands out (whose rows the sink adds to the metrics and appends to the log).
    fn record<S: RowSink>(&mut self, sink: &mut S, g: &GuidanceOutput) {
        let state: [f64; STATE_DIM] = self.x.data.0[0];
        let [x, y, depth, phi, theta, psi, u, v, w, p, q, r, n0, n1, n2, n3, n4, n5] = state;
        let eta = [x, y, depth, phi, theta, psi];
        let nu = [u, v, w, p, q, r];
        let rpm = [n0, n1, n2, n3, n4, n5];
        let (thrust, tau_achieved, power) = self.world.first_stage_for_row(&self.x, &mut self.kept);
        let c = self.autopilot.last_control();
        let a = self.autopilot.last_allocation();
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let v3 = |v: &Vector3<f64>| [v.x, v.y, v.z];
        let v6 = |v: &Vector6<f64>| [v.x, v.y, v.z, v.w, v.a, v.b];
        let x_r = [g.u_r, g.w_r, g.r_r];
        let segment = g.segment as f64;
        let rpm_cmd = a.rpm;
        let d_hat = v3(&c.d_hat);
        let saturated = flag(a.saturated.iter().any(|&s| s));
        let (eta_nav, nu_nav) =
            if let Some(n) = &self.navigation { (v6(&n.output().eta), v6(&n.output().nu)) } else { (eta, nu) };
        // The columns the log does not store are not gathered (`LogBlock::set_skip`).
        let block = sink.block();
        let z = block.skip();
        let Some(k) = block.push_row() else {
            return; // unreachable: the sink's block has room for a row
        };
        let Some(b) = block.row_mut(k) else {
            return; // unreachable: `push_row` is within the block
        };
        *b.t = [self.t];
        *b.eta = eta;
        *b.nu = nu;
        *b.x_r = x_r;
        *b.x_r_dot = v3(&g.x_r_dot);
        *b.psi_d = [g.psi_d];
        *b.psi_p = [g.psi_p];
        *b.x_e = [g.x_e];
        *b.y_e = [g.y_e];
        *b.z_e = [g.z_e];
        *b.psi_e = [g.psi_e];
        *b.s = [g.s];
        *b.segment = [segment];
        *b.tau_cmd = v3(&c.tau);
        *b.tau_achieved = tau_achieved;
        *b.rpm = rpm;
        *b.rpm_cmd = rpm_cmd;
        *b.thrust = thrust;
        *b.w_norm = [c.w_norm];
        *b.d_hat = d_hat;
        *b.estimate = v3(&c.estimate);
        *b.x_hat = v3(&c.x_hat);
        if !(z.tau_dist && z.d_true) {
            let ext = self.world.external_tau(self.t);
            *b.tau_dist = v6(&ext);
            *b.d_true = v3(&self.world.channel_accelerations(&ext));
        }
        *b.saturated = [saturated];
        *b.power = [power];
        *b.thruster_ok = self.autopilot.monitor().healthy().map(flag);
        *b.failsafe = [flag(self.autopilot.failsafe_since().is_some())];
        *b.emerged = [self.world.surface.emerged_fraction(self.world.depth_below_surface(depth))];
        if !(z.eta_nav && z.nu_nav) {
            *b.eta_nav = eta_nav;
            *b.nu_nav = nu_nav;
        }
        if !z.current {
            *b.current = v3(&self.flow.current);
        }
        if !z.wave_velocity {
            *b.wave_velocity = v3(&self.flow.wave_velocity);
        }
        if !(z.tether_force && z.tether_tau && z.d_tether) {
            *b.tether_force = self.tether.as_ref().map_or([0.0; 3], |t| v3(&t.force()));
            *b.tether_tau = v6(&self.world.tether_tau);
            *b.d_tether = v3(&self.world.channel_accelerations(&self.world.tether_tau));
        }
    }

    /// The log columns that hold `+0.0` in every row of this run, which its log need not store
    /// ([`Log::zeros`]) nor [`Simulation::record`] gather: the tether's without a tether (its wrench zero),
    /// the disturbance's without a disturbance or tether, the current's in water without a current (no
    /// Gauss–Markov part, a zero constant), the waves' velocity in calm water. Each holds for the whole run:
    /// nothing the run does changes the tether, the disturbance, the current's model or the waves.
    fn zero_columns(&self) -> LogColumnSet {
        let zero = |v: &[f64]| v.iter().all(|x| x.to_bits() == 0);
        let tether = &self.world.tether_tau;
        let no_tether = self.tether.is_none()
            && zero(tether.as_slice())
            && zero(self.world.channel_accelerations(tether).as_slice());
        let no_disturbance = no_tether && !self.world.disturbance.enabled;
        let no_current = self.sea.current().is_constant()
            && zero(self.sea.current().velocity(0.0).as_slice())
            && zero(self.flow.current.as_slice());
        let calm = self.sea.waves().is_calm() && zero(self.flow.wave_velocity.as_slice());
        LogColumnSet {
            tau_dist: no_disturbance,
            d_true: no_disturbance,
            current: no_current,
            wave_velocity: calm,
            tether_force: no_tether,
            tether_tau: no_tether,
            d_tether: no_tether,
            ..LogColumnSet::default()
        }
    }

    /// Runs to the end (path complete, time limit, divergence, fail-safe at the surface or interruption)
    /// and returns the log.
    ///
    /// `progress` is called with the fraction of the time limit done every `chunk` steps; when it
    /// returns `false` the run stops with status `interrupted`.
    pub fn run(self, progress: &mut dyn FnMut(f64) -> bool) -> SimResult {
        self.run_logging(progress, true)
    }

    /// [`Simulation::run`] with the log's share of the work (the metrics over every row, the log's columns
    /// written) on a thread of its own beside this one, which goes on with the closed loop meanwhile: the
    /// same result to the bit, sooner where a second core is free (a single run; a batch of runs already
    /// keeps every core busy, [`crate::batch`]). `progress` is called on this thread. Runs on this thread
    /// alone if the other cannot be started.
    pub fn run_with_log_thread(self, progress: &mut dyn FnMut(f64) -> bool) -> SimResult {
        // Groups of blocks in circulation: the run fills one while the other thread takes another (it takes
        // a tenth of the time the run takes to fill one), the third covers that thread's sleep between its
        // looks (`log_sink::POLL`) and its being woken late.
        const GROUPS: usize = 3;
        let (log, metrics) = self.new_log(true);
        let skip = log.unstored();
        let (full_tx, full_rx) = mpsc::sync_channel(GROUPS);
        let (empty_tx, empty_rx) = mpsc::sync_channel(GROUPS);
        for _ in 1..GROUPS {
            let _ = empty_tx.try_send(log_sink::take_group(skip));
        }
        std::thread::scope(|scope| {
            let taker = std::thread::Builder::new()
                .name("blucy-log".into())
                .spawn_scoped(scope, move || log_sink::take_blocks(&full_rx, &empty_tx, log, metrics));
            let Ok(taker) = taker else {
                return self.run_logging(progress, true);
            };
            let mut this = self;
            let mut sink = ThreadSink::new(log_sink::take_group(skip), full_tx, empty_rx);
            let (status, shapes) = this.fly(&mut sink, progress);
            sink.finish();
            // The other thread sleeps between its looks for rows: the last ones are there now.
            taker.thread().unpark();
            match taker.join() {
                Ok((log, metrics)) => this.result(status, shapes, log, metrics),
                // A panic there is a bug: handed on as it is (the bindings report it).
                Err(panic) => std::panic::resume_unwind(panic),
            }
        })
    }

    /// The empty log of this run, with room for the rows of its time limit, and its metrics' stream; with
    /// `unstored`, without the columns the run knows in advance (its zero columns,
    /// [`Simulation::zero_columns`], and the navigation's when it flies on the true state,
    /// [`Log::nav_is_truth`]).
    fn new_log(&self, unstored: bool) -> (Log, MetricsStream) {
        let sim = &self.config.sim;
        let n_max = (self.time_limit / sim.dt).ceil() as usize;
        // Room for the rows of the mission's own time limit (its legs at the guidance's speeds with the
        // derived margin, `SimConfig::auto_duration`), or of `sim.duration` if that is shorter: a run that
        // ends within it never moves its log (a doubling copy of every column, and the pages of both
        // copies faulted in, cost about a fifth of a Case 1 run when it crossed a fixed reservation). The
        // reservation is address space only, pages are touched as rows are written; a longer explicit
        // `sim.duration` is not reserved, the log grows by doubling beyond the mission's own limit.
        let reserve_time =
            self.time_limit.min(SimConfig::auto_duration(self.autopilot.guidance.path(), &self.config.guidance));
        let rows = ((reserve_time / sim.dt).ceil() as usize / sim.decimation + 2).min(n_max / sim.decimation + 2);
        let log = if unstored {
            Log::with_unstored(rows, self.zero_columns(), self.navigation.is_none())
        } else {
            Log::with_capacity(rows)
        };
        (log, MetricsStream::new(self.autopilot.guidance.path(), &self.config.metrics))
    }

    /// [`Simulation::run`] on this thread; with `unstored`, the columns the run knows in advance are neither
    /// gathered nor stored ([`Simulation::new_log`]), gathered row by row and stored as the others
    /// otherwise (the same values).
    fn run_logging(mut self, progress: &mut dyn FnMut(f64) -> bool, unstored: bool) -> SimResult {
        let (log, metrics) = self.new_log(unstored);
        let mut sink = HereSink::new(log, metrics);
        let (status, shapes) = self.fly(&mut sink, progress);
        let (log, metrics) = sink.finish();
        self.result(status, shapes, log, metrics)
    }

    /// The closed loop from here to the end of the run, its rows into `sink`: how it ended, and the
    /// tether's shapes.
    fn fly<S: RowSink>(
        &mut self,
        sink: &mut S,
        progress: &mut dyn FnMut(f64) -> bool,
    ) -> ((StatusKind, String), Vec<TetherSnapshot>) {
        const CHUNK: usize = 2000;
        let sim = self.config.sim.clone();
        let n_max = (self.time_limit / sim.dt).ceil() as usize;
        let ratio = sim.control_ratio();
        let mut g = self.control_update();
        self.record(sink, &g);
        let mut shapes = Vec::new();
        let mut next_shape = 0.0;
        self.keep_shape(&mut shapes, &mut next_shape);
        let mut floating_since: Option<f64> = None;
        // Plant steps to the next control update and the next log row (`step % ratio == 0`,
        // `step % decimation == 0`), counted down instead of divided.
        let mut to_control = ratio - self.step % ratio;
        let mut to_record = sim.decimation - self.step % sim.decimation;
        let status = loop {
            if sim.stop_at_end && g.finished && self.autopilot.failsafe_since().is_none() {
                break (StatusKind::Completed, "the path is complete".to_string());
            }
            if let Some(since) = floating_since {
                if self.t - since >= SURFACED_SETTLE_TIME {
                    break (StatusKind::FailSafe, self.failsafe_message(Some(since)));
                }
            }
            if self.step >= n_max {
                if self.autopilot.failsafe_since().is_some() {
                    break (StatusKind::FailSafe, self.failsafe_message(None));
                }
                break (StatusKind::TimeLimit, self.time_limit_message(&g));
            }
            if self.step % CHUNK == 0 && self.step > 0 && !progress(self.step as f64 / n_max as f64) {
                break (StatusKind::Interrupted, "interrupted by the caller".to_string());
            }
            self.plant_step();
            if let Some(reason) = self.divergence() {
                // Keep the diverged row: it shows where the state left the envelope.
                self.record(sink, &g);
                break (StatusKind::Diverged, reason);
            }
            to_control -= 1;
            if to_control == 0 {
                to_control = ratio;
                g = self.control_update();
            }
            if self.autopilot.failsafe_since().is_some()
                && floating_since.is_none()
                && self.world.surface.emerged_fraction(self.world.depth_below_surface(self.eta().z)) > 0.0
            {
                floating_since = Some(self.t);
            }
            to_record -= 1;
            if to_record == 0 {
                to_record = sim.decimation;
                self.record(sink, &g);
            }
            self.keep_shape(&mut shapes, &mut next_shape);
        };
        if let Some(tether) = &self.tether {
            if shapes.last().map_or(true, |s| s.t < self.t) {
                shapes.push(tether.snapshot(self.t));
            }
        }
        (status, shapes)
    }

    /// The result of a run flown to its end ([`Simulation::fly`]) with its log and metrics.
    fn result(
        self,
        status: (StatusKind, String),
        tether_shapes: Vec<TetherSnapshot>,
        log: Log,
        metrics: MetricsStream,
    ) -> SimResult {
        let (metrics, legs) = metrics.finish();
        SimResult {
            legs,
            status: Status { kind: status.0, step: self.step, time: self.t, reason: status.1 },
            log,
            metrics,
            failures: self.failure_reports(),
            failsafe_at: self.autopilot.failsafe_since(),
            tether_shapes,
        }
    }

    /// Keeps a snapshot of the tether's shape when its time has come (every
    /// `scenario.tether.snapshot_interval`); nothing without a tether.
    #[inline]
    fn keep_shape(&self, shapes: &mut Vec<TetherSnapshot>, next: &mut f64) {
        if let Some(tether) = &self.tether {
            if self.t + 1e-9 >= *next {
                shapes.push(tether.snapshot(self.t));
                *next += self.config.scenario.tether.snapshot_interval;
            }
        }
    }

    /// The injected failures with the autopilot's detection times.
    pub fn failure_reports(&self) -> Vec<FailureReport> {
        let detected = self.autopilot.monitor().failed_at();
        self.world
            .failures
            .iter()
            .map(|f| FailureReport {
                thruster: f.thruster,
                mode: f.mode,
                injected_at: f.time,
                detected_at: detected.get(f.index()).copied().flatten().filter(|&t| t >= f.time),
            })
            .collect()
    }

    fn failed_list(&self) -> String {
        let names: Vec<String> = self
            .autopilot
            .monitor()
            .failed_at()
            .iter()
            .enumerate()
            .filter_map(|(i, t)| t.map(|t| format!("{} at {t:.1} s", i + 1)))
            .collect();
        names.join(", ")
    }

    fn failsafe_message(&self, surfaced: Option<f64>) -> String {
        let since = self.autopilot.failsafe_since().unwrap_or(self.t);
        let what = format!(
            "fail-safe at {since:.1} s: thruster failures detected (thruster {}) left X, Z, N unproducible; \
             all thrusters stopped",
            self.failed_list()
        );
        if let Some(at) = surfaced {
            format!(
                "{what}, the vehicle surfaced at {at:.1} s and floats (depth of the body origin {:.2} m at {:.1} s)",
                self.eta().z,
                self.t
            )
        } else {
            format!("{what}; at the time limit the vehicle was at depth {:.2} m, still rising", self.eta().z)
        }
    }

    fn time_limit_message(&self, g: &GuidanceOutput) -> String {
        let total = self.autopilot.guidance.path().total_length();
        let done = if total > 0.0 { 100.0 * (g.s / total).clamp(0.0, 1.0) } else { 0.0 };
        let msg = format!(
            "the time limit of {:.1} s was reached with {done:.0} % of the path done; raise sim.duration \
             (or leave it unset to derive it from the mission)",
            self.time_limit
        );
        // At the last waypoint but not at its depth: the path is complete only in 3-D.
        let msg = if self.autopilot.guidance.arrived() {
            let end = self.autopilot.guidance.path().waypoints().last().map_or(f64::NAN, |w| w[2]);
            format!(
                "{msg}; the vehicle reached the last waypoint horizontally but is {:.2} m off its depth of {end:.2} m                  (more than guidance.depth_acceptance = {} m): is the depth reachable?",
                (self.eta().z - end).abs(),
                self.config.guidance.depth_acceptance
            )
        } else {
            msg
        };
        let failed = self.failed_list();
        if failed.is_empty() {
            msg
        } else {
            format!("{msg}; failed thrusters: {failed}")
        }
    }
}

/// After the fail-safe, how long the run goes on once the hull has broken the surface [s] (long enough to
/// see it settle in the log).
const SURFACED_SETTLE_TIME: f64 = 10.0;

/// What each part of the configuration is only wrong about together with the others: a waypoint deeper than
/// the envelope allows (the run would stop `diverged` there, after flying all the way), a control period
/// longer than the run (the controller would never update), a thruster stuck beyond its own rpm limit.
fn check_against_the_run(
    waypoints: &[[f64; 3]],
    vehicle: &VehicleParams,
    config: &RunConfig,
    time_limit: f64,
) -> Result<()> {
    let env = &config.sim.envelope;
    if let Some(k) = waypoints.iter().position(|w| w[2] > env.max_depth) {
        return Err(Error::InvalidPath {
            index: k,
            reason: "deeper than sim.envelope.max_depth: the run would leave its safe envelope there",
        });
    }
    if config.sim.control_period > time_limit {
        return Err(Error::param(
            "sim.control_period",
            "must not exceed the run's time limit (the controller would never update)",
        ));
    }
    for (i, f) in config.scenario.thruster_failures.iter().enumerate() {
        let max = vehicle.thrusters.get(f.index()).map_or(f64::INFINITY, |t| t.max_rpm);
        if f.mode == FailureMode::Stuck && f.stuck_rpm.abs() > max {
            return Err(Error::param_at(
                "scenario.thruster_failures.stuck_rpm",
                i,
                "must be within the thruster's +-max_rpm (a motor cannot turn faster than its limit)",
            ));
        }
    }
    Ok(())
}

/// Bytes of one log row.
pub fn log_row_bytes() -> usize {
    Log::COLUMNS.iter().map(|(_, w)| w * core::mem::size_of::<f64>()).sum()
}

/// Refuses a run whose log, at its time limit, would exceed `sim.max_log_mb`, with the smallest
/// decimation that would fit.
fn check_log_size(sim: &SimConfig, time_limit: f64) -> Result<()> {
    let rows = (time_limit / sim.dt).ceil() / sim.decimation as f64 + 2.0;
    let bytes = rows * log_row_bytes() as f64;
    let limit = sim.max_log_mb * 1e6;
    if bytes > limit {
        let need = (sim.decimation as f64 * bytes / limit).ceil();
        if sim.duration.is_none() {
            // The limit was derived from the mission: its length or guidance.u_d is what is extreme.
            return Err(Error::Resource {
                field: "sim.duration",
                message: format!(
                    "the time limit derived from the mission (its legs at guidance.u_d and guidance.w_max) is \
                     {time_limit:.4e} s, and its log at sim.dt = {} s would take {:.3e} MB, more than \
                     sim.max_log_mb = {}: check the mission's size and guidance.u_d, set a shorter \
                     sim.duration, or keep fewer rows with sim.decimation >= {need:.0}",
                    sim.dt,
                    bytes / 1e6,
                    sim.max_log_mb
                ),
            });
        }
        return Err(Error::Resource {
            field: "sim.duration",
            message: format!(
                "the log of a run of {time_limit:.4e} s at sim.dt = {} s would take {:.3e} MB, more than \
                 sim.max_log_mb = {}: shorten sim.duration, or keep fewer rows with sim.decimation >= {need:.0}",
                sim.dt,
                bytes / 1e6,
                sim.max_log_mb
            ),
        });
    }
    Ok(())
}

/// Whether the speed `sqrt(speed2)` (`speed2` a sum of squares) is at most `max_speed`: decided on the
/// squares without the square root when `speed2` is below `max_speed^2` by a relative margin far beyond
/// the round-off of both (`1e-12`: then `sqrt(speed2)` rounds below `max_speed`), by the square root
/// otherwise (a close call, NaN, infinities, or a limit whose square overflows or is subnormal and
/// loses its relative precision). The same answer as `speed2.sqrt() <= max_speed` for any `speed2 >= 0` or NaN.
#[inline]
fn speed_within(speed2: f64, max_speed: f64) -> bool {
    let max2 = max_speed * max_speed;
    ((f64::MIN_POSITIVE..f64::INFINITY).contains(&max2) && speed2 <= max2 * (1.0 - 1e-12)) || speed2.sqrt() <= max_speed
}

/// Runs one closed-loop simulation of `waypoints` with `vehicle` and `config` (see [`Simulation`]).
pub fn simulate(
    waypoints: &[[f64; 3]],
    vehicle: &VehicleParams,
    config: &RunConfig,
    progress: &mut dyn FnMut(f64) -> bool,
) -> Result<SimResult> {
    Ok(Simulation::new(waypoints, vehicle, config)?.run(progress))
}

/// [`simulate`] with the log's share of the work on a thread beside this one
/// ([`Simulation::run_with_log_thread`]): the same result, sooner for a single run on a machine with a
/// second core free.
pub fn simulate_with_log_thread(
    waypoints: &[[f64; 3]],
    vehicle: &VehicleParams,
    config: &RunConfig,
    progress: &mut dyn FnMut(f64) -> bool,
) -> Result<SimResult> {
    Ok(Simulation::new(waypoints, vehicle, config)?.run_with_log_thread(progress))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PAPER_SURVEY;
    use crate::log::LogBlock;

    /// A simulation some way into Case 3 (current and waves: the water changes every step), its log row
    /// just recorded.
    fn at_sea_after(steps: usize) -> (Simulation, Log) {
        let mut sim = Simulation::new(&PAPER_SURVEY, &VehicleParams::blucy_default(), &RunConfig::case3()).unwrap();
        let metrics = MetricsStream::new(sim.autopilot.guidance.path(), &sim.config.metrics);
        let mut sink = HereSink::new(Log::with_capacity(4), metrics);
        let mut g = sim.control_update();
        for _ in 0..steps {
            sim.plant_step();
            g = sim.control_update();
        }
        sim.record(&mut sink, &g);
        (sim, sink.finish().0)
    }

    #[test]
    fn the_first_stage_kept_from_a_log_row_gives_the_same_step_to_the_bit() {
        let (sim, log) = at_sea_after(200);
        let kept = sim.kept.expect("a log row keeps the first stage");
        assert!(kept.holds_for(&sim.world));
        let (wrench, _, again) = sim.world.first_stage(&sim.x);
        assert_eq!(kept, again);
        assert_eq!(log.tau_achieved, [wrench.tau.x, wrench.tau.z, wrench.tau.b]);
        let cmd = sim.world.effective_command(sim.t, &sim.autopilot.last_allocation().rpm);
        let dt = sim.config.sim.dt;
        let with = lag_step::step_kept(&sim.world, sim.t, &sim.x, &cmd, dt, Some(&kept));
        let without = lag_step::step(&sim.world, sim.t, &sim.x, &cmd, dt);
        assert!(with.iter().zip(without.iter()).all(|(a, b)| a.to_bits() == b.to_bits()), "{with} vs {without}");
        assert!(with != sim.x, "the step moved the vehicle");
    }

    /// The first stage of a log row, compiled for AVX2 where the machine has it and on the baseline lanes,
    /// gives the bits of the scalar forms it replaces (the sines and cosines, the thrusters' wrench with
    /// every disc's submerged fraction, `shaft_power`): at sea, in still water, deep and across the
    /// surface (discs partly out of the water), with zeros of either sign, NaN and infinite shaft speeds
    /// (NaN for NaN) and shafts astern.
    #[test]
    fn the_first_stage_gives_the_scalar_forms_bits() {
        let (sea, _) = at_sea_after(150);
        let still = Simulation::new(&PAPER_SURVEY, &VehicleParams::blucy_default(), &RunConfig::case1()).unwrap();
        // The same bits, or NaN for NaN (whose sign and payload the compiler does not keep: a commuted sum
        // takes the other operand's).
        let bits =
            |v: &[f64]| v.iter().map(|x| if x.is_nan() { f64::NAN.to_bits() } else { x.to_bits() }).collect::<Vec<_>>();
        for world in [&sea.world, &still.world] {
            let check = |x: &SVector<f64, STATE_DIM>| {
                let [_, _, pz, phi, theta, psi, u, v, w, p, q, r, n0, n1, n2, n3, n4, n5] = x.data.0[0];
                let trig = EulerTrig::side_by_side(phi, theta, psi);
                let rot = trig.rotation();
                let vc = if world.in_still_water() { [0.0; 3] } else { world.current_in_body(&rot) };
                let nu_r = if world.in_still_water() {
                    Vector6::new(u, v, w, p, q, r)
                } else {
                    Vector6::new(u - vc[0], v - vc[1], w - vc[2], p, q, r)
                };
                let wet = world.surface.thruster_immersion(world.depth_below_surface(pz), &trig.down_in_body());
                let rpm = [n0, n1, n2, n3, n4, n5];
                let want = world.thrusters.wrench_immersed(&rpm, &nu_r, &wet);
                let power = crate::actuators::thruster::shaft_power(&rpm, &want.torque);
                for (got, got_power, kept) in [world.first_stage(x), world.first_stage_on(Sse2, x)] {
                    assert_eq!(bits(got.tau.as_slice()), bits(want.tau.as_slice()), "at {x}");
                    assert_eq!(bits(&got.thrust), bits(&want.thrust), "at {x}");
                    assert_eq!(bits(&got.torque), bits(&want.torque), "at {x}");
                    assert_eq!(bits(&[got_power]), bits(&[power]), "at {x}");
                    assert_eq!(kept.trig, trig, "at {x}");
                    assert_eq!(kept.rot.map(f64::to_bits), rot.map(f64::to_bits), "at {x}");
                }
                let mut kept = None;
                let (thrust, xzn, row_power) = world.first_stage_for_row(x, &mut kept);
                assert_eq!(bits(&thrust), bits(&want.thrust), "at {x}");
                assert_eq!(bits(&xzn), bits(&[want.tau.x, want.tau.z, want.tau.b]), "at {x}");
                assert_eq!(bits(&[row_power]), bits(&[power]), "at {x}");
                assert_eq!(kept.map(|k| k.trig), Some(trig), "at {x}");
            };
            check(&sea.x);
            for k in 0..60 {
                let f = f64::from(k);
                let mut x = sea.x;
                x[3] = 0.3 * (f * 0.7).sin();
                x[4] = if k % 7 == 0 { -0.0 } else { 0.2 * (f * 1.3).cos() };
                x[5] = 0.5 * f - 7.0;
                x[2] = if k % 3 == 0 { 3.0 + f } else { 0.6 - 0.03 * f };
                for i in 6..12 {
                    x[i] = if k % 5 == 0 { -0.0 } else { 1.5 * (f * (1.0 + i as f64)).sin() };
                }
                for i in 12..STATE_DIM {
                    x[i] = match (k as usize + i) % 11 {
                        0 => 0.0,
                        1 => -0.0,
                        2 if k > 50 => f64::NAN,
                        3 if k > 50 => f64::INFINITY,
                        _ => 2900.0 * (f * 0.37 + i as f64).sin(),
                    };
                }
                check(&x);
            }
        }
    }

    /// The derivative compiled for AVX2 (where the machine has it) gives the baseline build's bits: at
    /// sea (waves, a current, the surface), with and without the kept first stage, at states along a run
    /// and at states with zeros, large rates and shafts astern.
    #[test]
    fn the_dispatched_derivative_gives_the_baseline_bits() {
        let (sim, _) = at_sea_after(120);
        let kept = sim.kept.expect("a log row keeps the first stage");
        let body: SVector<f64, 12> = sim.x.fixed_rows::<12>(0).into_owned();
        let rpm = rpm_of(&sim.x);
        let bits = |v: SVector<f64, 12>| v.map(f64::to_bits);
        let same = |t: f64, x: &SVector<f64, 12>, rpm: &[f64; N_THRUSTERS], kept: Option<&FirstStage>| {
            let external = sim.world.external_tau(t);
            let a = sim.world.body_derivative_kept(&external, x, rpm, kept);
            let b = sim.world.body_derivative_here(Sse2, &external, x, rpm, kept);
            assert_eq!(bits(a), bits(sim.world.body_derivative(t, x, rpm)), "at {x} with rpm {rpm:?}");
            assert_eq!(bits(a), bits(b), "at {x} with rpm {rpm:?}");
        };
        same(sim.t, &body, &rpm, Some(&kept));
        same(sim.t, &body, &rpm, None);
        for k in 0..40 {
            let f = f64::from(k);
            let mut x = body;
            x[3] = 0.3 * (f * 0.7).sin();
            x[4] = 0.2 * (f * 1.3).cos();
            x[5] = 0.5 * f - 7.0;
            x[2] = 0.5 - 0.05 * f;
            for i in 6..12 {
                x[i] = if k % 5 == 0 { 0.0 } else { 1.5 * (f * (1.0 + i as f64)).sin() };
            }
            let r = [1500.0, -1500.0, 800.0 * (f * 0.3).sin(), -20.0, 0.0, 2900.0 - 100.0 * f];
            same(sim.t + 0.01 * f, &x, &r, None);
        }
    }

    /// The plant step compiled for AVX2 (where the machine has it) gives the baseline build's bits: at sea,
    /// with and without the kept first stage, and from states with zeros of either sign, large rates and
    /// shafts astern.
    #[test]
    fn the_dispatched_step_gives_the_baseline_bits() {
        let (sim, _) = at_sea_after(150);
        let kept = sim.kept.expect("a log row keeps the first stage");
        let cmd = sim.world.effective_command(sim.t, &sim.autopilot.last_allocation().rpm);
        let dt = sim.config.sim.dt;
        let bits = |v: SVector<f64, STATE_DIM>| v.map(f64::to_bits);
        let same = |x: &SVector<f64, STATE_DIM>, cmd: &RpmCommand, kept: Option<&FirstStage>| {
            let a = lag_step::step_kept(&sim.world, sim.t, x, cmd, dt, kept);
            let b = lag_step::step_on(Sse2, &sim.world, sim.t, x, cmd, dt, kept);
            assert_eq!(bits(a), bits(b), "from {x} with {cmd:?}");
            // The step written over the state itself (what the simulator runs).
            let mut c = *x;
            lag_step::step_kept_in_place(&sim.world, sim.t, &mut c, cmd, dt, kept);
            assert_eq!(bits(c), bits(b), "in place from {x} with {cmd:?}");
        };
        same(&sim.x, &cmd, Some(&kept));
        same(&sim.x, &cmd, None);
        for k in 0..40 {
            let f = f64::from(k);
            let mut x = sim.x;
            x[3] = 0.3 * (f * 0.7).sin();
            x[4] = if k % 7 == 0 { -0.0 } else { 0.2 * (f * 1.3).cos() };
            x[5] = 0.5 * f - 7.0;
            x[2] = 0.5 - 0.05 * f;
            for i in 6..12 {
                x[i] = if k % 5 == 0 { -0.0 } else { 1.5 * (f * (1.0 + i as f64)).sin() };
            }
            for i in 12..STATE_DIM {
                x[i] = 2500.0 * (f * 0.37 + i as f64).sin();
            }
            let c = [1500.0, -1500.0, 800.0 * (f * 0.3).sin(), -20.0, 0.0, 2900.0 - 100.0 * f];
            same(&x, &c, None);
        }
    }

    /// The columns a run does not store (its zero columns, the navigation's on the true state) give the
    /// log gathered and stored row by row, byte for byte, in runs with and without a tether, a
    /// disturbance, a current, waves and the navigation filter; the columns left out are empty and the
    /// others hold every row.
    #[test]
    fn the_columns_a_run_does_not_store_give_the_same_log() {
        use crate::log::LogColumn;
        let bits = |log: Log| -> Vec<(&'static str, Vec<u64>)> {
            log.into_columns().into_iter().map(|(name, _, c)| (name, c.iter().map(|v| v.to_bits()).collect())).collect()
        };
        let mut tethered = RunConfig::case1();
        tethered.scenario.tether.enabled = true;
        let mut steady = RunConfig::case1();
        steady.scenario.current.constant = [0.1, -0.05, 0.0];
        let mut decimated = RunConfig::case1();
        decimated.sim.decimation = 3;
        let configs = [
            (RunConfig::case1(), 7, true),
            (RunConfig::case2(), 5, true),
            (RunConfig::case3(), 5, false),
            (tethered, 2, true),
            (steady, 6, true),
            (decimated, 7, true),
        ];
        for (mut config, zeros, on_truth) in configs {
            config.sim.duration = Some(30.0);
            let sim = Simulation::new(&PAPER_SURVEY, &VehicleParams::blucy_default(), &config).unwrap();
            let z = sim.zero_columns();
            let count = [z.tau_dist, z.d_true, z.current, z.wave_velocity, z.tether_force, z.tether_tau, z.d_tether]
                .iter()
                .filter(|&&b| b)
                .count();
            assert_eq!(count, zeros, "{z:?}");
            let filled = sim.clone().run_logging(&mut |_| true, true);
            let gathered = sim.run_logging(&mut |_| true, false);
            let log = &filled.log;
            assert!(log.n > LogBlock::ROWS && log.is_complete() && gathered.log.is_complete());
            assert_eq!((log.zeros, log.nav_is_truth), (z, on_truth));
            assert_eq!(gathered.log.unstored(), LogColumnSet::default());
            for (name, width) in Log::columns() {
                assert_eq!(log.column(name).map(|c| c.len()), Some(log.n * width), "{name}");
            }
            assert_eq!(log.eta_nav.is_empty(), on_truth);
            assert_eq!(log.tau_dist.is_empty(), z.tau_dist);
            assert_eq!(log.current.is_empty(), z.current);
            assert_eq!(filled.log.n, gathered.log.n);
            // What each column holds, as handed out without building it, is its values.
            let full = gathered.log.clone().into_columns();
            for ((name, width, column), (_, _, values)) in
                filled.log.clone().into_stored_columns().into_iter().zip(&full)
            {
                let expect = match column {
                    LogColumn::Values(v) => v,
                    LogColumn::Zeros => vec![0.0; filled.log.n * width],
                    LogColumn::SameAs(source) => filled.log.column(source).unwrap().into_owned(),
                };
                assert!(expect.iter().map(|v| v.to_bits()).eq(values.iter().map(|v| v.to_bits())), "{name}");
            }
            assert!(bits(filled.log) == bits(gathered.log));
        }
    }

    /// A run with its log's share on a second thread gives the run on one thread to the bit: the log's
    /// columns, the metrics, the legs, the status and what the run reports, in runs that complete, that
    /// reach their time limit, that are interrupted part way, that diverge, and with sensors, sea, tether,
    /// failures and a decimated log.
    #[test]
    fn a_run_with_a_log_thread_gives_the_same_result() {
        let bits = |log: &Log| -> Vec<(&'static str, Vec<u64>)> {
            log.clone()
                .into_columns()
                .into_iter()
                .map(|(name, _, c)| (name, c.iter().map(|v| v.to_bits()).collect()))
                .collect()
        };
        let metric_bits = |r: &SimResult| -> Vec<u64> { r.metrics.pairs().iter().map(|(_, v)| v.to_bits()).collect() };
        let mut tethered = RunConfig::case1();
        tethered.scenario.tether.enabled = true;
        tethered.sim.duration = Some(250.0);
        let mut decimated = RunConfig::case2();
        decimated.sim.decimation = 3;
        let mut failing = RunConfig::case1();
        failing.scenario.thruster_failures =
            vec![ThrusterFailure { thruster: 2, time: 20.0, mode: FailureMode::Stuck, stuck_rpm: 900.0 }];
        failing.sim.duration = Some(250.0);
        let mut diverging = RunConfig::case1();
        diverging.sim.envelope.max_roll_deg = 0.15;
        let mut short = RunConfig::case3();
        short.sim.duration = Some(250.0);
        let configs = [
            (RunConfig::case1(), StatusKind::Completed),
            (decimated, StatusKind::Completed),
            (short, StatusKind::TimeLimit),
            (tethered, StatusKind::TimeLimit),
            (failing, StatusKind::TimeLimit),
            (diverging, StatusKind::Diverged),
        ];
        for (config, ending) in configs {
            let sim = Simulation::new(&PAPER_SURVEY, &VehicleParams::blucy_default(), &config).unwrap();
            for stop_at in [usize::MAX, 2] {
                let progress = |calls: &mut usize| {
                    *calls += 1;
                    *calls < stop_at
                };
                let (mut a, mut b) = (0, 0);
                let here = sim.clone().run(&mut |_| progress(&mut a));
                let there = sim.clone().run_with_log_thread(&mut |_| progress(&mut b));
                assert_eq!(a, b, "the progress calls");
                assert_eq!(here.status, there.status);
                assert!(here.log.n > LogBlock::ROWS && there.log.is_complete(), "{:?}", there.status);
                if stop_at == usize::MAX {
                    assert_eq!(here.status.kind, ending, "{:?}", here.status);
                } else if here.status.kind != ending {
                    assert_eq!(here.status.kind, StatusKind::Interrupted);
                }
                assert!(bits(&here.log) == bits(&there.log), "{:?}", here.status);
                assert_eq!((here.log.zeros, here.log.nav_is_truth), (there.log.zeros, there.log.nav_is_truth));
                assert_eq!(metric_bits(&here), metric_bits(&there));
                assert_eq!(format!("{:?}", here.legs), format!("{:?}", there.legs));
                assert_eq!(format!("{:?}", here.failures), format!("{:?}", there.failures));
                assert_eq!(here.failsafe_at, there.failsafe_at);
                assert_eq!(here.tether_shapes.len(), there.tether_shapes.len());
            }
        }
    }

    /// The divergence check's test of finiteness finds any non-finite entry of the state (NaN of either
    /// sign, either infinity) and of the controller's command, and passes finite extremes (the largest, the
    /// smallest subnormal, signed zeros), also where their sum overflows.
    #[test]
    fn the_divergence_check_finds_every_non_finite_entry() {
        let sim = Simulation::new(&PAPER_SURVEY, &VehicleParams::blucy_default(), &RunConfig::case1()).unwrap();
        assert!(sim.divergence().is_none());
        for k in 0..STATE_DIM {
            for bad in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut s = sim.clone();
                s.x[k] = bad;
                assert_eq!(s.divergence().as_deref(), Some("the state became non-finite"), "x[{k}] = {bad}");
            }
        }
        for k in [0, 1, 12, 17] {
            for fine in [f64::MAX, -f64::MAX, f64::MIN_POSITIVE, 5e-324, -5e-324, -0.0, 0.0] {
                let mut s = sim.clone();
                s.x[k] = fine;
                assert!(s.divergence().is_none(), "x[{k}] = {fine:e}");
            }
        }
        // Finite values whose sum overflows to either infinity, or cancels.
        for (a, b) in [(0, 1), (12, 17), (1, 13)] {
            for (va, vb) in [(f64::MAX, f64::MAX), (-f64::MAX, -f64::MAX), (f64::MAX, -f64::MAX)] {
                let mut s = sim.clone();
                s.x[a] = va;
                s.x[b] = vb;
                assert!(s.divergence().is_none(), "x[{a}] = {va:e}, x[{b}] = {vb:e}");
            }
        }
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut s = sim.clone();
            s.autopilot.last_control_mut().tau[1] = bad;
            assert!(s.divergence().is_some_and(|r| r.contains("command")), "tau = {bad}");
        }
    }

    /// The speed test on the squares gives the square root's answer, at the margin and beyond it, for
    /// small, large, subnormal and non-finite speeds and limits.
    #[test]
    fn the_speed_test_on_squares_is_the_square_roots() {
        // The neighbours of a finite positive value (itself otherwise).
        let up = |x: f64| if x.is_finite() && x >= 0.0 { f64::from_bits(x.to_bits() + 1) } else { x };
        let down = |x: f64| if x.is_finite() && x > 0.0 { f64::from_bits(x.to_bits() - 1) } else { x };
        let limits = [5.0, 1.0, 0.1, 1e-160, 1e-170, 1e-300, 5e-324, 1e150, 1e160, f64::MAX, f64::INFINITY];
        for &max in &limits {
            let mut speeds = vec![0.0, 5e-324, f64::MIN_POSITIVE, 1.0, 1e300, f64::MAX, f64::INFINITY, f64::NAN];
            for k in -40i32..=40 {
                let near = max * (1.0 + f64::from(k) * 1e-14);
                speeds.extend([near, up(near), down(near), up(max), down(max)]);
            }
            for speed in speeds {
                let sq = speed * speed;
                for speed2 in [sq, up(sq), down(sq)] {
                    assert_eq!(speed_within(speed2, max), speed2.sqrt() <= max, "{speed2:e} against {max:e}");
                }
            }
        }
    }

    #[test]
    fn a_first_stage_kept_in_other_water_is_not_taken() {
        let (mut sim, _) = at_sea_after(50);
        let kept = sim.kept.expect("a log row keeps the first stage");
        sim.world.current.x += 1e-3;
        assert!(!kept.holds_for(&sim.world));
        sim.world.current.x -= 1e-3;
        sim.world.surface_elevation += 0.01;
        assert!(!kept.holds_for(&sim.world));
        // The next plant step takes it (or drops it): it is never used twice.
        sim.plant_step();
        assert!(sim.kept.is_none());
    }
}
