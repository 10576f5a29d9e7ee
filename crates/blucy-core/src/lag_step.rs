//! One plant step of the closed loop with the thruster motors' first-order lag solved exactly.
//!
//! The shaft speeds obey `d rpm / dt = (c - rpm) / T_m` with the command `c` held over the step (zero-order
//! hold). Integrated by RK4 together with the rigid body, that lag is stable only for `dt < 2.79 T_m`
//! (RK4's stability limit on the real axis): a realistic motor with `T_m = 0.015 s` diverges at
//! `dt = 0.05 s`. Here the lag is not integrated at all: over the step it has the closed form
//! `rpm(t0 + h) = c + (rpm(t0) - c) exp(-h / T_m)` ([`Thruster::rpm_after`]), which RK4's stages of the
//! rigid body (eq 3) evaluate at their own times. The rigid body keeps RK4's fourth order; the rpm are
//! exact and bounded by `rpm(t0)` and `c` for every positive `T_m` and every `dt`.
//!
//! RK4's stages sit at `h = 0`, `dt / 2` (twice) and `dt`, so the closed form needs the decay
//! `exp(-h / T_m)` at two step lengths only; it is computed once per run for the simulation's fixed step
//! ([`ThrusterSet::with_lag_step`](crate::actuators::thruster::ThrusterSet::with_lag_step)), or once per step and per distinct time constant (the thrusters usually
//! share one) for any other step, never at every stage.
//!
//! [`Thruster::rpm_after`]: crate::actuators::thruster::Thruster::rpm_after

use nalgebra::SVector;

use crate::actuators::thruster::Thruster;
use crate::model::N_THRUSTERS;
use crate::sim::{ClosedLoopPlant, FirstStage, RpmCommand, STATE_DIM};

/// The shaft speeds after `rpm0` for every thruster, with the decays `exp(-h / T_m)` of the elapsed time
/// given ([`ThrusterSet::step_decays`](crate::actuators::thruster::ThrusterSet::step_decays)).
fn rpm_after(
    thrusters: &[Thruster; N_THRUSTERS],
    rpm0: &[f64; N_THRUSTERS],
    cmd: &RpmCommand,
    decays: &[f64; N_THRUSTERS],
) -> [f64; N_THRUSTERS] {
    let mut out = [0.0; N_THRUSTERS];
    for ((((o, th), &r0), &c), &decay) in out.iter_mut().zip(thrusters).zip(rpm0).zip(cmd).zip(decays) {
        *o = th.rpm_decayed(r0, c, decay);
    }
    out
}

/// One step of length `dt` from `(t, x)`, `x = [eta; nu; rpm]`, with the rpm commands `cmd` held (the
/// failures active at `t` already applied by the caller, [`ClosedLoopPlant::effective_command`]): the
/// classical RK4 scheme of [`crate::integrate::rk4_step`] on the rigid body, each stage with the shaft
/// speeds of the closed form at its time.
pub fn step(
    world: &ClosedLoopPlant,
    t: f64,
    x: &SVector<f64, STATE_DIM>,
    cmd: &RpmCommand,
    dt: f64,
) -> SVector<f64, STATE_DIM> {
    step_kept(world, t, x, cmd, dt, None)
}

/// [`step`] with the first stage's attitude and thrust taken from `kept` when given (evaluated at `x` in
/// the water `world` holds, checked by the caller; the simulator's log row at `x` evaluates them).
pub(crate) fn step_kept(
    world: &ClosedLoopPlant,
    t: f64,
    x: &SVector<f64, STATE_DIM>,
    cmd: &RpmCommand,
    dt: f64,
    kept: Option<&FirstStage>,
) -> SVector<f64, STATE_DIM> {
    let mut rpm0 = [0.0; N_THRUSTERS];
    for (r, &xi) in rpm0.iter_mut().zip(x.fixed_rows::<N_THRUSTERS>(12).iter()) {
        *r = xi;
    }
    let thrusters = world.thrusters.thrusters();
    let h2 = 0.5 * dt;
    let (decay_half, decay_end) = world.thrusters.step_decays(dt);
    let rpm_half = rpm_after(thrusters, &rpm0, cmd, &decay_half);
    let rpm_end = rpm_after(thrusters, &rpm0, cmd, &decay_end);
    let body: SVector<f64, 12> = x.fixed_rows::<12>(0).into_owned();
    // Fossen 2021, Appendix B.2 (as `integrate::rk4_step`), stages at t, t + dt/2, t + dt/2, t + dt.
    // The two middle stages share their time, hence the disturbance.
    let external_mid = world.external_tau(t + h2);
    let k1 = world.body_derivative_kept(&world.external_tau(t), &body, &rpm0, kept);
    let k2 = world.body_derivative_kept(&external_mid, &(body + k1 * h2), &rpm_half, None);
    let k3 = world.body_derivative_kept(&external_mid, &(body + k2 * h2), &rpm_half, None);
    let k4 = world.body_derivative_kept(&world.external_tau(t + dt), &(body + k3 * dt), &rpm_end, None);
    let next = body + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
    let mut out = SVector::<f64, STATE_DIM>::zeros();
    out.fixed_rows_mut::<12>(0).copy_from(&next);
    for (o, r) in out.fixed_rows_mut::<N_THRUSTERS>(12).iter_mut().zip(rpm_end) {
        *o = r;
    }
    out
}
