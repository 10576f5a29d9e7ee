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
#[cfg(doc)]
use crate::actuators::thruster::ThrusterSet;
use crate::actuators::thruster_lanes::Shafts;
use crate::control::lanes::{Lanes, Sse2};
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
///
/// On x86-64 with AVX2 (detected at run time, with `std`) the whole step, its four stages a loop around
/// one copy of the derivative, is compiled for it (`pulp`'s dispatch, once per step; no fused
/// multiply-add, so the same results to the bit, tested).
pub(crate) fn step_kept(
    world: &ClosedLoopPlant,
    t: f64,
    x: &SVector<f64, STATE_DIM>,
    cmd: &RpmCommand,
    dt: f64,
    kept: Option<&FirstStage>,
) -> SVector<f64, STATE_DIM> {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if let Some(simd) = pulp::x86::V3::try_new() {
        // The closure consumes the token, so that it is `FnOnce` only (see `Once`).
        let once = crate::control::lanes::Once;
        return simd.vectorize(
            #[inline(always)]
            move || {
                once.consume();
                step_on(simd, world, t, x, cmd, dt, kept)
            },
        );
    }
    step_on(Sse2, world, t, x, cmd, dt, kept)
}

/// [`step_kept`] written over `x` itself: the step's result stored where the state is kept, not
/// returned through the dispatch and copied in (a 144-byte `memcpy` per step).
pub(crate) fn step_kept_in_place(
    world: &ClosedLoopPlant,
    t: f64,
    x: &mut SVector<f64, STATE_DIM>,
    cmd: &RpmCommand,
    dt: f64,
    kept: Option<&FirstStage>,
) {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if let Some(simd) = pulp::x86::V3::try_new() {
        // The closure consumes the token, so that it is `FnOnce` only (see `Once`).
        let once = crate::control::lanes::Once;
        simd.vectorize(
            #[inline(always)]
            move || {
                once.consume();
                let next = step_on(simd, world, t, x, cmd, dt, kept);
                *x = next;
            },
        );
        return;
    }
    let next = step_on(Sse2, world, t, x, cmd, dt, kept);
    *x = next;
}

/// [`step_kept`] on the lanes `l` (whatever instruction set the caller is compiled for).
///
/// The stages' states and the step's sum are formed entry by entry on arrays, with the operations of
/// [`crate::integrate::rk4_step`] in its order (`x + k h` per stage, `x + ((k1 + (k2 + k3) 2) + k4) dt / 6`
/// at the end): the same bits as the matrix expressions, without their views and copies.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
pub(crate) fn step_on<L: Lanes>(
    l: L,
    world: &ClosedLoopPlant,
    t: f64,
    x: &SVector<f64, STATE_DIM>,
    cmd: &RpmCommand,
    dt: f64,
    kept: Option<&FirstStage>,
) -> SVector<f64, STATE_DIM> {
    let [b0, b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11, n0, n1, n2, n3, n4, n5] = x.data.0[0];
    let body = [b0, b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11];
    let rpm0 = [n0, n1, n2, n3, n4, n5];
    let thrusters = world.thrusters.thrusters();
    let h2 = 0.5 * dt;
    let (decay_half, decay_end) = world.thrusters.step_decays(dt);
    let rpm_half = rpm_after(thrusters, &rpm0, cmd, &decay_half);
    let rpm_end = rpm_after(thrusters, &rpm0, cmd, &decay_end);
    // Fossen 2021, Appendix B.2 (as `integrate::rk4_step`), stages at t, t + dt/2, t + dt/2, t + dt.
    // The two middle stages share their time, hence the disturbance.
    let external_mid = world.external_tau(t + h2);
    let external = [world.external_tau(t), external_mid, external_mid, world.external_tau(t + dt)];
    // What the thrusters take from the shaft speeds alone, once per distinct speeds (the two middle
    // stages share theirs).
    let shafts_half = world.thrusters.shafts_on(l, &rpm_half);
    let shafts_end = world.thrusters.shafts_on(l, &rpm_end);
    // A kept first stage brings its thrust: its shafts are not read then.
    let shafts0 = if kept.is_some() { shafts_half } else { world.thrusters.shafts_on(l, &rpm0) };
    let stages = [(h2, &shafts0), (h2, &shafts_half), (dt, &shafts_half), (0.0, &shafts_end)];
    // Still water or not, decided once for the four stages (the water is held over the step).
    let ks = if world.in_still_water() {
        stages_in::<L, true>(l, world, &body, &external, &stages, kept)
    } else {
        stages_in::<L, false>(l, world, &body, &external, &stages, kept)
    };
    let [k1, k2, k3, k4] = &ks;
    let sixth = dt / 6.0;
    let mut out = [0.0; STATE_DIM];
    let (next, rpm) = out.split_at_mut(12);
    for (((((o, &b), &a), &c), &d), &e) in next.iter_mut().zip(&body).zip(k1).zip(k2).zip(k3).zip(k4) {
        *o = b + ((a + (c + d) * 2.0) + e) * sixth;
    }
    for (o, &r) in rpm.iter_mut().zip(&rpm_end) {
        *o = r;
    }
    SVector::from(out)
}

/// RK4's four stages from the rigid body's state `body`: each stage's derivative with its disturbance, the
/// shaft speeds' part of the thrusters' evaluation ([`ThrusterSet::shafts_on`]) and the first stage's kept
/// attitude and thrust, at the stage's state `body + k h` with the previous stage's `k` and `h`; in still
/// water (`STILL`, [`ClosedLoopPlant::in_still_water`]) or not.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn stages_in<L: Lanes, const STILL: bool>(
    l: L,
    world: &ClosedLoopPlant,
    body: &[f64; 12],
    external: &[nalgebra::Vector6<f64>; 4],
    stages: &[(f64, &Shafts<L>); 4],
    kept: Option<&FirstStage>,
) -> [[f64; 12]; 4] {
    let mut ks = [[0.0; 12]; 4];
    // The state of the stage, `x + k h` entry by entry with the previous stage's `k` (`x` itself first).
    let mut state = *body;
    let mut first = kept;
    for ((k_out, ext), &(h, shafts)) in ks.iter_mut().zip(external).zip(stages) {
        let k = world.body_derivative_in::<L, STILL>(l, ext, &SVector::from(state), shafts, first.take()).data.0[0];
        *k_out = k;
        for ((s, &b), &k) in state.iter_mut().zip(body).zip(&k) {
            *s = b + k * h;
        }
    }
    ks
}
