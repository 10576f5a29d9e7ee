//! Linear control allocation (paper Section 3.2, "a linear control allocation is used to map the required
//! surge, heave forces, and yaw moment to the required rpm of the motors"; docs/model.md).
//!
//! # Mapping
//! Let `B` be the thrust configuration matrix (`tau = B T`, eqs 4-5 without the shaft-torque reaction;
//! [`VehicleParams::configuration_matrix`]) with the columns of thrusters that have `allocate = false`
//! set to zero. Split its rows into the commanded ones, `B_c = B[X, Z, N]`, and the ones that must stay
//! zero, `B_0 = B[Y, K, M]`. With `P = I - B_0^+ B_0` the projector onto the null space of `B_0`, the
//! allocation matrix is the Moore-Penrose pseudo-inverse
//!
//! `A = (B_c P)^+`, `T = A [X, Z, N]^T`,
//!
//! which is the minimum-norm thrust vector that produces exactly `[X, Z, N]` **and** `Y = K = M = 0`
//! (every column of `A` lies in the range of `P`, so `B_0 T = 0`). Both pseudo-inverses are computed once,
//! in [`Allocator::new`], by nalgebra's fixed-size SVD (no heap). If the allocated thrusters cannot produce
//! `X`, `Z`, `N` without parasitic `Y`, `K`, `M` (`B_c P` rank-deficient), the allocator falls back to the
//! plain `A = B_c^+` and reports it through [`Allocator::is_decoupled`].
//!
//! # Saturation with priority
//! Thruster `i` may deliver `lo_i <= T_i <= hi_i`, with `hi_i = min(max_thrust, bollard thrust at max_rpm)`
//! and `lo_i = -min(max_thrust, astern bollard thrust at max_rpm)` (the astern limit includes the reverse
//! efficiency). The command is split into its per-channel parts `T_X = A_X X`, `T_Z = A_Z Z`, `T_N = A_N N`
//! (columns of `A`; they add up to `A tau` by linearity, and each produces only its own channel), and the
//! thrust is built in priority order, each stage taking the largest fraction in `[0, 1]` of its part
//! that keeps every thruster within its limits on top of the earlier stages:
//!
//! 1. the heave + yaw part `T_Z + T_N`, scaled as a whole (direction-preserving) by `s`;
//! 2. restoring, in order, the yaw part and then the heave part from `s` towards 1 where thrusters still
//!    have room (on the default vehicle heave and yaw use different thrusters, so a saturated yaw moment
//!    does not cut the heave force; where they share thrusters yaw wins);
//! 3. the surge part `T_X`, scaled by the largest `alpha` that fits.
//!
//! So yaw moment and heave are never sacrificed to surge. Deviation from the brief's two-stage scheme
//! ("scale Z + N, drop X"): stages 2 and 3 still run after a saturated stage 1, so that a channel whose
//! thrusters have room keeps its command (e.g. surge while the vertical thrusters saturate in heave).
//! Finally `rpm_i = rpm_for_thrust(T_i)`, the inverse of the bollard characteristic
//! ([`Thruster::rpm_for_thrust`]), or with the inflow [`Thruster::rpm_for_thrust_at`], evaluated for four
//! thrusters at a time with the same operations (`thrust_inverse`); thrusters with `allocate = false` get
//! rpm 0.
//!
//! When the heave + yaw part fits at full scale with some share of surge (the usual case), stage 1
//! keeps it whole and stage 2 does not run, so the stages reduce to one interval test and stage 3: the
//! same operations on the same values as the full stages, without their bisection, on the allocated
//! thrusters' lanes (`thrust_inverse`, which also clamps the thrust and sets the saturation flags).

use nalgebra::{Matrix6, SMatrix, Vector3, Vector6};

use super::thrust_inverse::{ThrustInverse, GROUPS};
use super::thruster::{Thruster, ThrusterSet};
use crate::control::lanes::{Lanes, Sse2};
use crate::error::{each, positive, Error, Result};
use crate::model::params::{VehicleParams, N_THRUSTERS};

/// Relative tolerance for "at the limit" and "command met".
const TOL: f64 = 1e-9;

/// The result of one allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation {
    /// Commanded shaft speed of each thruster [rpm] (0 for non-allocated thrusters).
    pub rpm: [f64; N_THRUSTERS],
    /// Allocated (bollard) thrust of each thruster [N].
    pub thrust: [f64; N_THRUSTERS],
    /// Achieved `[X, Z, N]` = the commanded rows of `B T` [N, N, N m].
    pub tau: Vector3<f64>,
    /// Whether each thruster is at its thrust limit or at `max_rpm`.
    pub saturated: [bool; N_THRUSTERS],
    /// Whether the `X`, `Z`, `N` command could not be met (more than `1e-9` relative off).
    pub channel_saturated: [bool; 3],
}

impl Allocation {
    /// All thrusters idle: zero thrust, zero rpm, nothing achieved, every channel marked unmet.
    fn idle() -> Self {
        Self {
            rpm: [0.0; N_THRUSTERS],
            thrust: [0.0; N_THRUSTERS],
            tau: Vector3::zeros(),
            saturated: [false; N_THRUSTERS],
            channel_saturated: [true; 3],
        }
    }

    /// Sets every field to [`Allocation::idle`]'s, field by field (an assignment of a whole idle value is
    /// built on the stack and copied over).
    #[inline]
    fn set_idle(&mut self) {
        self.rpm = [0.0; N_THRUSTERS];
        self.thrust = [0.0; N_THRUSTERS];
        self.tau = Vector3::zeros();
        self.saturated = [false; N_THRUSTERS];
        self.channel_saturated = [true; 3];
    }

    /// Whether any thruster is saturated.
    pub fn any_saturated(&self) -> bool {
        self.saturated.iter().any(|&s| s)
    }
}

/// Pseudo-inverse allocator from `[X, Z, N]` to thrust and rpm with prioritised saturation.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocator {
    thrusters: [Thruster; N_THRUSTERS],
    allocated: [bool; N_THRUSTERS],
    /// Full 6-DOF configuration matrix of all six thrusters (for reconfiguration).
    b_full: Matrix6<f64>,
    /// Full 6-DOF configuration matrix with non-allocated columns zeroed.
    b: Matrix6<f64>,
    /// Rows `X, Z, N` of `b`.
    b_c: SMatrix<f64, 3, N_THRUSTERS>,
    /// The columns of `b_c` as lanes (the fourth zero).
    b_c_lanes: [[f64; 4]; N_THRUSTERS],
    /// Allocation matrix `A` (columns for `X, Z, N`).
    a: SMatrix<f64, N_THRUSTERS, 3>,
    /// The columns of `a` (the per-channel thrust of a unit `X`, `Z`, `N`) as arrays.
    a_cols: [[f64; N_THRUSTERS]; 3],
    /// The thrust limits, with the tolerances of the stages' feasibility test.
    bounds: Bounds,
    /// The thrust-to-rpm inversion and the saturation flags of the allocated thrusters, laid out by
    /// lane.
    inverse: ThrustInverse,
    decoupled: bool,
}

/// Per-thruster thrust limits `lo <= T <= hi` [N], and `lo - 1e-12 max(|lo|, 1)`, `hi + 1e-12 max(|hi|, 1)`:
/// how far a thruster a stage does not move may be off them and still count as within (computed once).
#[derive(Clone, Debug, PartialEq)]
struct Bounds {
    lo: [f64; N_THRUSTERS],
    hi: [f64; N_THRUSTERS],
    lo_tol: [f64; N_THRUSTERS],
    hi_tol: [f64; N_THRUSTERS],
}

impl Bounds {
    fn new(lo: [f64; N_THRUSTERS], hi: [f64; N_THRUSTERS]) -> Self {
        Self {
            lo,
            hi,
            lo_tol: lo.map(|l| l - 1e-12 * l.abs().max(1.0)),
            hi_tol: hi.map(|h| h + 1e-12 * h.abs().max(1.0)),
        }
    }
}

/// The interval `[a_min, a_max]` of `a` with `lo <= base + a dir <= hi` elementwise, intersected with
/// `[0, 1]`; `None` when it is empty.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn step_interval(base: &[f64; N_THRUSTERS], dir: &[f64; N_THRUSTERS], bounds: &Bounds) -> Option<(f64, f64)> {
    let negligible = 1e-12 * dir.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
    let (mut a_min, mut a_max) = (0.0_f64, 1.0_f64);
    let Bounds { lo, hi, lo_tol, hi_tol } = bounds;
    let tol = lo_tol.iter().zip(hi_tol);
    for ((((&b, &d), &l), &h), (&l_tol, &h_tol)) in base.iter().zip(dir).zip(lo).zip(hi).zip(tol) {
        if d > negligible {
            a_min = a_min.max((l - b) / d);
            a_max = a_max.min((h - b) / d);
        } else if d < -negligible {
            a_min = a_min.max((h - b) / d);
            a_max = a_max.min((l - b) / d);
        } else if b < l_tol || b > h_tol {
            return None;
        }
    }
    (a_min <= a_max).then_some((a_min, a_max))
}

/// Largest `k` in `[0, 1]` such that `base + k dir` fits together with *some* share `a in [0, 1]` of
/// `free`. The feasible `(k, a)` form a convex set that contains `(0, a0)` when `base` fits with some
/// `a0`, so the feasible `k` are an interval `[0, k_max]`, found by bisection (40 halvings: below 1e-12).
fn max_scale_with_free(
    base: &[f64; N_THRUSTERS],
    dir: &[f64; N_THRUSTERS],
    free: &[f64; N_THRUSTERS],
    bounds: &Bounds,
) -> f64 {
    let fits = |k: f64| {
        let mut t = *base;
        add_scaled(&mut t, dir, k);
        step_interval(&t, free, bounds).is_some()
    };
    if fits(1.0) {
        return 1.0;
    }
    let (mut a, mut b) = (0.0_f64, 1.0_f64);
    for _ in 0..40 {
        let m = 0.5 * (a + b);
        if fits(m) {
            a = m;
        } else {
            b = m;
        }
    }
    a
}

/// `base += k dir` elementwise.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn add_scaled(base: &mut [f64; N_THRUSTERS], dir: &[f64; N_THRUSTERS], k: f64) {
    for (b, &d) in base.iter_mut().zip(dir) {
        *b += k * d;
    }
}

/// Column `c` of `a` times `x`, as an array.
fn column_times(a: &SMatrix<f64, N_THRUSTERS, 3>, c: usize, x: f64) -> [f64; N_THRUSTERS] {
    let mut out = [0.0; N_THRUSTERS];
    for (k, o) in out.iter_mut().enumerate() {
        *o = a.get((k, c)).copied().unwrap_or(0.0) * x;
    }
    out
}

impl Allocator {
    /// Builds the allocator for the nominal thrusters of `params` (validated here).
    pub fn new(params: &VehicleParams) -> Result<Self> {
        Self::with_thrust_factor(params, [1.0; N_THRUSTERS])
    }

    /// As [`Allocator::new`], with thruster `i`'s thrust coefficient scaled by `factor[i]` (when the
    /// allocator is meant to know the thrusters' true characteristics; each factor must be positive).
    pub fn with_thrust_factor(params: &VehicleParams, factor: [f64; N_THRUSTERS]) -> Result<Self> {
        params.validate()?;
        each("thrust_factor", &factor, positive)?;
        let thrusters = ThrusterSet::with_thrust_factor(params, factor).thrusters().clone();
        let allocated = params.thrusters.each_ref().map(|p| p.allocate);
        Self::build(thrusters, allocated, &params.configuration_matrix())
    }

    /// The allocator of `thrusters` (configuration matrix `b_full`, every column) using those with
    /// `allocated[i]`.
    fn build(
        thrusters: [Thruster; N_THRUSTERS],
        allocated: [bool; N_THRUSTERS],
        b_full: &Matrix6<f64>,
    ) -> Result<Self> {
        let b_full = *b_full;
        let mut b = b_full;
        for (i, &on) in allocated.iter().enumerate() {
            if !on {
                b.column_mut(i).fill(0.0);
            }
        }
        let rows = |r: [usize; 3]| {
            let mut m = SMatrix::<f64, 3, N_THRUSTERS>::zeros();
            for (k, &ri) in r.iter().enumerate() {
                m.row_mut(k).copy_from(&b.row(ri));
            }
            m
        };
        let b_c = rows([0, 2, 5]);
        let b_0 = rows([1, 3, 4]);

        let scale = b.norm().max(f64::MIN_POSITIVE);
        let eps = 1e-12 * scale;
        let fail = |_| Error::param("thrusters", "the thrust configuration matrix has no pseudo-inverse");
        // P = I - B_0^+ B_0, projector onto null(B_0) (Moore-Penrose identities).
        let b0_pinv = b_0.pseudo_inverse(eps).map_err(fail)?;
        let p = Matrix6::identity() - b0_pinv * b_0;
        let bcp = b_c * p;
        let sv = bcp.singular_values();
        let (smin, smax) = (sv.min(), sv.max());
        let decoupled = smax > 0.0 && smin / smax > 1e-9;
        // Fallback (documented): plain pseudo-inverse of the commanded rows, parasitic Y, K, M allowed.
        let mut a = if decoupled { bcp.pseudo_inverse(eps) } else { b_c.pseudo_inverse(eps) }.map_err(fail)?;
        // Clean SVD roundoff so that a channel's part has exact zeros on thrusters it does not use.
        for mut col in a.column_iter_mut() {
            let big = col.amax();
            col.iter_mut().filter(|v| v.abs() <= 1e-13 * big).for_each(|v| *v = 0.0);
        }

        // The thrusters the allocation does not use get exactly nothing of any channel.
        for (i, &on) in allocated.iter().enumerate() {
            if !on {
                a.row_mut(i).fill(0.0);
            }
        }

        let mut lo = [0.0; N_THRUSTERS];
        let mut hi = [0.0; N_THRUSTERS];
        for (((l, h), th), &on) in lo.iter_mut().zip(hi.iter_mut()).zip(&thrusters).zip(&allocated) {
            if on {
                (*l, *h) = th.thrust_limits();
            }
        }
        let a_cols = [0, 1, 2].map(|c| column_times(&a, c, 1.0));
        let inverse = ThrustInverse::new(&thrusters, allocated, &a_cols, TOL);
        let b_c_lanes = core::array::from_fn(|c| {
            let at = |r: usize| b_c.get((r, c)).copied().unwrap_or(0.0);
            [at(0), at(1), at(2), 0.0]
        });
        Ok(Self {
            thrusters,
            allocated,
            b_full,
            b,
            b_c,
            b_c_lanes,
            a,
            a_cols,
            bounds: Bounds::new(lo, hi),
            inverse,
            decoupled,
        })
    }

    /// The allocator after a thruster failure: every thruster with `usable[i]` is allocated, including
    /// those the nominal allocation leaves idle (the lateral pair, which can then produce yaw moment by
    /// opposite thrusts), and the failed ones get nothing. Computed once per reconfiguration (a fixed-size
    /// SVD, no heap). Whether the reduced set can still produce each of `X`, `Z`, `N` is
    /// [`Allocator::producible`].
    ///
    /// # Errors
    /// If the pseudo-inverse cannot be computed (not expected for finite parameters).
    pub fn reconfigured(&self, usable: [bool; N_THRUSTERS]) -> Result<Self> {
        Self::build(self.thrusters.clone(), usable, &self.b_full)
    }

    /// Which of the channels `X`, `Z`, `N` the allocated thrusters can produce: channel `k` is producible
    /// when `B_c A e_k = e_k` (to 1e-6), i.e. a unit command in it is met exactly below saturation.
    pub fn producible(&self) -> [bool; 3] {
        let ba = self.b_c * self.a;
        let mut out = [false; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let col = ba.column(k);
            *o = col.iter().enumerate().all(|(r, &v)| (v - if r == k { 1.0 } else { 0.0 }).abs() < 1e-6);
        }
        out
    }

    /// The thrusters the allocator inverts (with density and thrust factor).
    pub fn thrusters(&self) -> &[Thruster; N_THRUSTERS] {
        &self.thrusters
    }

    /// Which thrusters are allocated.
    pub fn allocated(&self) -> [bool; N_THRUSTERS] {
        self.allocated
    }

    /// The allocation matrix `A` (6 x 3; columns for `X`, `Z`, `N`).
    pub fn allocation_matrix(&self) -> &SMatrix<f64, N_THRUSTERS, 3> {
        &self.a
    }

    /// The full configuration matrix `B` with the columns of non-allocated thrusters zeroed.
    pub fn configuration_matrix(&self) -> &Matrix6<f64> {
        &self.b
    }

    /// Per-thruster thrust limits `(lo, hi)` [N] (zero for non-allocated thrusters).
    pub fn thrust_limits(&self) -> ([f64; N_THRUSTERS], [f64; N_THRUSTERS]) {
        (self.bounds.lo, self.bounds.hi)
    }

    /// Whether the allocation keeps `Y = K = M = 0` exactly (false only for thruster layouts that
    /// cannot produce `X`, `Z`, `N` without them; then the plain pseudo-inverse is used).
    pub fn is_decoupled(&self) -> bool {
        self.decoupled
    }

    /// The 6-DOF wrench `B T` of thrusts `thrust` on the allocated thrusters (no shaft-torque reaction).
    pub fn wrench_of(&self, thrust: &[f64; N_THRUSTERS]) -> Vector6<f64> {
        self.b * Vector6::from(*thrust)
    }

    /// Allocates the command `tau_cmd = [X, Z, N]` [N, N, N m] (module docs for the mapping and the
    /// priorities). A non-finite command (NaN or infinite component) gives all thrusters idle (zero
    /// thrust and rpm, `tau = 0`) with every channel marked saturated; it never panics.
    #[inline]
    pub fn allocate(&self, tau_cmd: &Vector3<f64>) -> Allocation {
        let mut out = Allocation::idle();
        self.allocate_impl(tau_cmd, None, &mut out);
        out
    }

    /// As [`Allocator::allocate`], but each thrust is turned into rpm through the thruster's
    /// characteristic at its current axial inflow (from the body velocity `nu`, relative to the water as
    /// far as the host knows it) instead of the bollard one, so that the thrust delivered in motion
    /// matches the allocation (docs/model.md, "current-J characteristic").
    #[inline]
    pub fn allocate_with_inflow(&self, tau_cmd: &Vector3<f64>, nu: &Vector6<f64>) -> Allocation {
        let mut out = Allocation::idle();
        self.allocate_with_inflow_into(tau_cmd, nu, &mut out);
        out
    }

    /// [`Allocator::allocate_with_inflow`] written into `out` (whatever it held before): for a caller that
    /// keeps the allocation in its own state, so that the result is built where it is kept (the idle
    /// allocation, then the allocated thrusters' entries written in place) instead of built elsewhere and
    /// copied there.
    #[inline]
    pub fn allocate_with_inflow_into(&self, tau_cmd: &Vector3<f64>, nu: &Vector6<f64>, out: &mut Allocation) {
        out.set_idle();
        self.allocate_impl(tau_cmd, Some(nu), out);
    }

    /// [`Allocator::allocate_here`], on x86-64 with AVX2 (detected at run time, with `std`; `pulp`'s
    /// dispatch) compiled for it: the same operations in the same order (no fused multiply-add), so the
    /// same results to the bit (tested), in fewer instructions. `out` is idle on entry.
    fn allocate_impl(&self, tau_cmd: &Vector3<f64>, nu: Option<&Vector6<f64>>, out: &mut Allocation) {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if let Some(simd) = pulp::x86::V3::try_new() {
            // A shared reference is `Copy`, so the allocator goes in by a wrapper that is not: moving the
            // wrapper (not just copying its field out) makes the closure `FnOnce` only, so that its body
            // is the `call_once` the dispatch inlines (an `Fn` closure's `call_once` is a shim that the
            // optimiser may keep out of line, outside the AVX2 context, with every intrinsic a call).
            struct Moved<'a>(&'a Allocator);
            let moved = Moved(self);
            return simd.vectorize(
                #[inline(always)]
                move || {
                    let moved = moved;
                    let Moved(this) = moved;
                    this.allocate_here(simd, tau_cmd, nu, out);
                },
            );
        }
        self.allocate_baseline(tau_cmd, nu, out);
    }

    /// [`Allocator::allocate_here`] on the baseline lanes. Where the allocation dispatches to AVX2 it is
    /// kept out of line, so that the dispatching function is a test and a jump rather than the frame of a
    /// whole allocation.
    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(never))]
    fn allocate_baseline(&self, tau_cmd: &Vector3<f64>, nu: Option<&Vector6<f64>>, out: &mut Allocation) {
        self.allocate_here(Sse2, tau_cmd, nu, out);
    }

    /// The priority stages in full (module docs) for a command whose heave and yaw part does not fit at full
    /// scale with any share of surge: the thrust of every thruster, before the clamp to its limits.
    fn stages(&self, tau_cmd: &Vector3<f64>) -> [f64; N_THRUSTERS] {
        let [a_x, a_z, a_n] = &self.a_cols;
        let times = |col: &[f64; N_THRUSTERS], v: f64| col.map(|a| a * v);
        let (t_x, t_z, t_n) = (times(a_x, tau_cmd.x), times(a_z, tau_cmd.y), times(a_n, tau_cmd.z));
        let bounds = &self.bounds;
        // Stage 1: heave + yaw together, direction-preserving, as much as fits with surge free to take any
        // share of its command (surge may be reduced to make room for yaw, never the other way round).
        let mut t_zn = t_z;
        add_scaled(&mut t_zn, &t_n, 1.0);
        let mut t = [0.0; N_THRUSTERS];
        let s = max_scale_with_free(&t, &t_zn, &t_x, bounds);
        add_scaled(&mut t, &t_zn, s);
        // Stage 2: where stage 1 had to scale, restore yaw, then heave, towards their full command, each as far
        // as it fits with surge still free.
        if s < 1.0 {
            for part in [&t_n, &t_z] {
                let mut rest = *part;
                for v in &mut rest {
                    *v *= 1.0 - s;
                }
                let k = max_scale_with_free(&t, &rest, &t_x, bounds);
                add_scaled(&mut t, &rest, k);
            }
        }
        // Stage 3: the largest share of the surge command that fits on top.
        let alpha = step_interval(&t, &t_x, bounds).map_or(0.0, |(_, a_max)| a_max);
        add_scaled(&mut t, &t_x, alpha);
        t
    }

    /// The allocation (module docs) for whatever instruction set the caller is compiled for, the thrust
    /// inversion on the lanes `l`, into `out` (idle on entry; left idle for a non-finite command).
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    fn allocate_here<L: Lanes>(&self, l: L, tau_cmd: &Vector3<f64>, nu: Option<&Vector6<f64>>, out: &mut Allocation) {
        // Any of `X`, `Z`, `N` infinite or NaN, the three tested side by side.
        if l.bits(l.not_finite(l.load([tau_cmd.x, tau_cmd.y, tau_cmd.z, 0.0]))) != 0 {
            return;
        }
        // The number of lane groups known to the compiler: one for up to four allocated thrusters.
        if self.inverse.used() <= 1 {
            self.allocate_groups::<L, 1>(l, tau_cmd, nu, out);
        } else {
            self.allocate_groups::<L, GROUPS>(l, tau_cmd, nu, out);
        }
    }

    /// [`Allocator::allocate_here`] for a finite command, on the first `U` lane groups of the allocated
    /// thrusters (those that hold all of them), into `out` (idle on entry).
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    fn allocate_groups<L: Lanes, const U: usize>(
        &self,
        l: L,
        tau_cmd: &Vector3<f64>,
        nu: Option<&Vector6<f64>>,
        out: &mut Allocation,
    ) {
        // When the heave + yaw part fits at full scale with some share of surge (the usual command), stage 1
        // keeps it whole (`s = 1`, no stage 2) and stage 3 takes the largest share of surge on top of it: the
        // stages reduce to one interval test, done on the lanes.
        let t = match self.inverse.full_scale_here::<L, U>(l, tau_cmd.x, tau_cmd.y, tau_cmd.z) {
            Some(t) => t,
            None => self.inverse.to_lanes(&self.stages(tau_cmd)),
        };
        // The allocated thrusters' thrust clamped to the limits (against the last-ulp overshoot of the
        // stages), their rpm and saturation flags; the others stay idle.
        let parts = (&mut out.thrust, &mut out.rpm, &mut out.saturated);
        self.inverse.finish_here::<L, U>(l, &self.thrusters, &t, nu, parts);
        // The achieved `[X, Z, N] = B_c T`, the rows side by side (lanes 0 to 2), summed over the thrusters
        // in order as nalgebra's product sums them, and which channel is more than `TOL` off its command.
        // (Loops, not closures: a closure the optimiser leaves out of line loses the AVX2 context.)
        let ([t0, t1, rest @ ..], [c0, c1, cols @ ..]) = (&out.thrust, &self.b_c_lanes);
        let mut tau = l.add(l.mul(l.load(*c0), l.splat(*t0)), l.mul(l.load(*c1), l.splat(*t1)));
        for (&t, &c) in rest.iter().zip(cols) {
            tau = l.add(tau, l.mul(l.load(c), l.splat(t)));
        }
        let cmd = l.load([tau_cmd.x, tau_cmd.y, tau_cmd.z, 0.0]);
        let cmd_abs = l.abs(cmd);
        // `max(|X|, |Z|, |N|)` of a finite command.
        let [ax, az, an] = [tau_cmd.x.abs(), tau_cmd.y.abs(), tau_cmd.z.abs()];
        let xz = if az > ax { az } else { ax };
        let cmd_scale = if an > xz { an } else { xz };
        let allowed = l.add(l.mul(l.splat(TOL), cmd_abs), l.splat(1e-12 * cmd_scale));
        let off = l.bits(l.gt(l.abs(l.sub(tau, cmd)), allowed));
        let [x, z, n, _] = l.store(tau);
        out.tau = Vector3::new(x, z, n);
        out.channel_saturated = [off & 1 != 0, off & 2 != 0, off & 4 != 0];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::sat;

    fn alloc() -> Allocator {
        Allocator::new(&VehicleParams::blucy_default()).unwrap()
    }

    fn assert_within_limits(al: &Allocator, out: &Allocation) {
        let (lo, hi) = al.thrust_limits();
        for (i, th) in al.thrusters().iter().enumerate() {
            assert!(
                out.thrust[i] >= lo[i] - 1e-12 && out.thrust[i] <= hi[i] + 1e-12,
                "thruster {i}: {}",
                out.thrust[i]
            );
            assert!(out.thrust[i].abs() <= th.max_thrust() + 1e-12);
            assert!(out.rpm[i].abs() <= th.max_rpm() + 1e-9, "thruster {i}: {} rpm", out.rpm[i]);
            if !al.allocated()[i] {
                assert_eq!(out.rpm[i], 0.0);
                assert_eq!(out.thrust[i], 0.0);
            }
        }
    }

    #[test]
    fn default_vehicle_is_decoupled() {
        let al = alloc();
        assert!(al.is_decoupled());
        // Limits: forward limited by max_thrust, astern by the reverse efficiency at max rpm.
        let (lo, hi) = al.thrust_limits();
        assert_eq!(hi[0], 40.0);
        assert!(lo[0] > -40.0 && lo[0] < 0.0);
        assert_eq!((lo[4], hi[4]), (0.0, 0.0));
    }

    #[test]
    fn reproduces_unsaturated_commands_with_no_parasitic_wrench() {
        let al = alloc();
        for cmd in [
            Vector3::new(10.0, 0.0, 0.0),
            Vector3::new(0.0, -8.0, 0.0),
            Vector3::new(0.0, 0.0, 2.0),
            Vector3::new(15.0, 12.0, -3.0),
            Vector3::new(-5.0, -3.0, 1.5),
            Vector3::zeros(),
        ] {
            let out = al.allocate(&cmd);
            assert!((out.tau - cmd).norm() < 1e-9 * (1.0 + cmd.norm()), "{cmd:?} -> {:?}", out.tau);
            assert_eq!(out.channel_saturated, [false; 3], "{cmd:?}");
            assert!(!out.any_saturated());
            let w = al.wrench_of(&out.thrust);
            assert!((Vector3::new(w[0], w[2], w[5]) - cmd).norm() < 1e-9 * (1.0 + cmd.norm()));
            assert!(w[1].abs() < 1e-12 && w[3].abs() < 1e-12 && w[4].abs() < 1e-12, "{w:?}");
            // The rpm deliver the allocated thrust at bollard.
            for (th, (&rpm, &t)) in al.thrusters().iter().zip(out.rpm.iter().zip(&out.thrust)) {
                assert!((th.thrust_torque(rpm, 0.0).0 - t).abs() < 1e-9 * (1.0 + t.abs()));
            }
        }
    }

    #[test]
    fn huge_commands_never_exceed_limits() {
        let al = alloc();
        for k in 0..27 {
            let sgn = |d: i32| f64::from(d - 1);
            let cmd = Vector3::new(1e4 * sgn(k % 3), 1e4 * sgn((k / 3) % 3), 1e3 * sgn(k / 9));
            let out = al.allocate(&cmd);
            assert_within_limits(&al, &out);
            if cmd.norm() > 0.0 {
                assert!(out.any_saturated(), "{cmd:?}");
            }
            // Whatever is achieved points the same way as the command, channel by channel.
            for c in 0..3 {
                assert!(out.tau[c] * cmd[c] >= -1e-9, "{cmd:?} -> {:?}", out.tau);
            }
        }
    }

    #[test]
    fn yaw_has_priority_over_surge() {
        let al = alloc();
        // X = 200 N is far beyond 2 x 40 N; N = 3 N m fits.
        let cmd = Vector3::new(200.0, 0.0, 3.0);
        let out = al.allocate(&cmd);
        assert!((out.tau[2] - 3.0).abs() < 1e-9, "N = {}", out.tau[2]);
        assert!(out.tau[0] < 200.0 && out.tau[0] > 0.0);
        assert_eq!(out.channel_saturated, [true, false, false]);
        // The surge thrusters are used to the limit: one of them is saturated.
        assert!(out.saturated[0] || out.saturated[1]);
        assert_within_limits(&al, &out);
        // Achieved X is the most possible with that yaw moment: one surge thruster at 40 N.
        let max_t = out.thrust[0].max(out.thrust[1]);
        assert!((max_t - 40.0).abs() < 1e-9);
    }

    #[test]
    fn heave_is_kept_when_yaw_saturates_and_surge_when_heave_saturates() {
        let al = alloc();
        // Yaw beyond reach: the surge thrusters saturate, heave (vertical thrusters) is untouched.
        let out = al.allocate(&Vector3::new(0.0, 10.0, 100.0));
        assert!((out.tau[1] - 10.0).abs() < 1e-9);
        assert_eq!(out.channel_saturated, [false, false, true]);
        // Heave beyond reach: surge and yaw still delivered.
        let out = al.allocate(&Vector3::new(20.0, 500.0, 1.0));
        assert!((out.tau[0] - 20.0).abs() < 1e-9 && (out.tau[2] - 1.0).abs() < 1e-9, "{out:?}");
        assert_eq!(out.channel_saturated, [false, true, false]);
        assert!(out.saturated[2] && out.saturated[3]);
        assert_within_limits(&al, &out);
    }

    /// The three stages run in full, always (the allocation without its shortcut), as the reference.
    fn staged_thrust(al: &Allocator, cmd: &Vector3<f64>) -> [f64; N_THRUSTERS] {
        let (t_x, t_z, t_n) =
            (column_times(&al.a, 0, cmd.x), column_times(&al.a, 1, cmd.y), column_times(&al.a, 2, cmd.z));
        let bounds = &al.bounds;
        let (lo, hi) = (&bounds.lo, &bounds.hi);
        let mut t_zn = t_z;
        add_scaled(&mut t_zn, &t_n, 1.0);
        let mut t = [0.0; N_THRUSTERS];
        let s = max_scale_with_free(&t, &t_zn, &t_x, bounds);
        add_scaled(&mut t, &t_zn, s);
        if s < 1.0 {
            for part in [&t_n, &t_z] {
                let rest = part.map(|v| v * (1.0 - s));
                let k = max_scale_with_free(&t, &rest, &t_x, bounds);
                add_scaled(&mut t, &rest, k);
            }
        }
        let alpha = step_interval(&t, &t_x, bounds).map_or(0.0, |(_, a_max)| a_max);
        add_scaled(&mut t, &t_x, alpha);
        core::array::from_fn(|i| if al.allocated[i] { sat(t[i], lo[i], hi[i]) } else { 0.0 })
    }

    /// The shortcut for a command whose heave and yaw fit at full scale gives the thrust of the full
    /// stages to the last bit, within the limits and beyond them, on the nominal and a reconfigured set.
    #[test]
    fn shortcut_equals_the_full_stages_bit_for_bit() {
        let nominal = alloc();
        let failed = nominal.reconfigured([false, true, true, true, true, true]).unwrap();
        let mut saturating = 0;
        for al in [&nominal, &failed] {
            for i in -6..=6 {
                for j in -6..=6 {
                    for k in -6..=6 {
                        let cmd = Vector3::new(15.0 * f64::from(i), 9.0 * f64::from(j), 2.5 * f64::from(k));
                        let out = al.allocate(&cmd);
                        let expect = staged_thrust(al, &cmd);
                        assert_eq!(out.thrust.map(f64::to_bits), expect.map(f64::to_bits), "{cmd:?}");
                        saturating += usize::from(out.channel_saturated.iter().any(|&c| c));
                    }
                }
            }
        }
        // Both paths were taken: commands within reach and beyond it.
        assert!(saturating > 100 && saturating < 2 * 13 * 13 * 13 - 100, "{saturating}");
    }

    /// The allocation compiled for AVX2 (where the machine has it) gives every field of the baseline one to
    /// the bit, with and without the inflow, saturating or not, on the nominal and a reconfigured set; so
    /// does the allocation written over the previous command's (`allocate_with_inflow_into`: nothing of
    /// the old value, e.g. a failed thruster's entries or a saturation flag, survives).
    #[test]
    fn allocation_is_the_same_on_every_instruction_set() {
        let nominal = alloc();
        let failed = nominal.reconfigured([true, false, true, true, true, true]).unwrap();
        let nus = [
            Vector6::zeros(),
            Vector6::new(0.6, 0.02, 0.1, 0.0, 0.01, 0.05),
            Vector6::new(-0.3, 0.0, -0.4, 0.0, 0.0, -0.2),
        ];
        let bits = |a: &Allocation| {
            (
                a.rpm.map(f64::to_bits),
                a.thrust.map(f64::to_bits),
                [a.tau.x, a.tau.y, a.tau.z].map(f64::to_bits),
                a.saturated,
                a.channel_saturated,
            )
        };
        let baseline = |al: &Allocator, cmd: &Vector3<f64>, nu: Option<&Vector6<f64>>| {
            let mut out = Allocation::idle();
            al.allocate_here(Sse2, cmd, nu, &mut out);
            out
        };
        // Starts as the nominal set's saturated allocation, so that the reconfigured set writes over a
        // failed thruster's nonzero entries.
        let mut reused = nominal.allocate(&Vector3::new(500.0, -300.0, 80.0));
        assert!(reused.any_saturated() && reused.rpm[1] != 0.0);
        for al in [&nominal, &failed] {
            for i in -4..=4 {
                for j in -4..=4 {
                    for k in -4..=4 {
                        let cmd = Vector3::new(21.0 * f64::from(i), 13.0 * f64::from(j), 3.5 * f64::from(k));
                        for nu in &nus {
                            let expected = bits(&baseline(al, &cmd, Some(nu)));
                            assert_eq!(bits(&al.allocate_with_inflow(&cmd, nu)), expected, "{cmd:?}, {nu:?}");
                            al.allocate_with_inflow_into(&cmd, nu, &mut reused);
                            assert_eq!(bits(&reused), expected, "in place: {cmd:?}, {nu:?}");
                        }
                        assert_eq!(bits(&al.allocate(&cmd)), bits(&baseline(al, &cmd, None)), "{cmd:?}");
                    }
                }
            }
        }
    }

    /// Every allocated thruster's rpm is its scalar inverse of the allocated thrust to the last bit (at the
    /// inflow and at bollard), its saturation flag the scalar test of thrust and rpm against the limits, and
    /// the others stay idle; the achieved wrench and the channel flags are those of the scalar code; on the
    /// nominal and reconfigured sets, saturating or not.
    #[test]
    fn rpm_and_flags_equal_the_scalar_ones() {
        let nominal = alloc();
        let sets = [
            nominal.clone(),
            nominal.reconfigured([true, false, true, true, true, true]).unwrap(),
            nominal.reconfigured([true; 6]).unwrap(),
        ];
        let nus = [
            Vector6::zeros(),
            Vector6::new(0.6, 0.02, 0.1, 0.0, 0.01, 0.05),
            Vector6::new(-0.3, 0.0, -0.4, 0.0, 0.0, -0.2),
        ];
        let mut flagged = 0;
        for al in &sets {
            let (lo, hi) = al.thrust_limits();
            for i in -4..=4 {
                for j in -4..=4 {
                    for k in -4..=4 {
                        let cmd = Vector3::new(21.0 * f64::from(i), 13.0 * f64::from(j), 3.5 * f64::from(k));
                        for nu in nus.iter().map(Some).chain([None]) {
                            let out = nu.map_or_else(|| al.allocate(&cmd), |nu| al.allocate_with_inflow(&cmd, nu));
                            // The achieved wrench is nalgebra's product to the bit, the channel flags the
                            // scalar test.
                            let tau = al.b_c * nalgebra::SVector::<f64, N_THRUSTERS>::from(out.thrust);
                            assert_eq!(out.tau.map(f64::to_bits), tau.map(f64::to_bits), "{cmd:?}");
                            for c in 0..3 {
                                let off = (tau[c] - cmd[c]).abs() > TOL * cmd[c].abs() + 1e-12 * cmd.amax();
                                assert_eq!(out.channel_saturated[c], off, "{cmd:?}, channel {c}");
                            }
                            for (n, th) in al.thrusters().iter().enumerate() {
                                let t = out.thrust[n];
                                if !al.allocated()[n] {
                                    assert_eq!((t, out.rpm[n], out.saturated[n]), (0.0, 0.0, false));
                                    continue;
                                }
                                let rpm = nu
                                    .map_or_else(|| th.rpm_for_thrust(t), |nu| th.rpm_for_thrust_at(t, th.inflow(nu)));
                                assert_eq!(out.rpm[n].to_bits(), rpm.to_bits(), "{cmd:?}, {nu:?}, thruster {n}");
                                let r = th.max_rpm() * (1.0 - TOL);
                                let sat = t >= hi[n] * (1.0 - TOL) || t <= lo[n] * (1.0 - TOL) || rpm.abs() >= r;
                                assert_eq!(out.saturated[n], sat, "{cmd:?}, {nu:?}, thruster {n}");
                                flagged += usize::from(sat);
                            }
                        }
                    }
                }
            }
        }
        assert!(flagged > 100, "{flagged}");
    }

    #[test]
    fn non_finite_command_idles_without_panic() {
        let al = alloc();
        for cmd in [Vector3::new(f64::NAN, 0.0, 0.0), Vector3::new(0.0, f64::INFINITY, 1.0)] {
            let out = al.allocate(&cmd);
            assert_eq!(out.rpm, [0.0; 6]);
            assert_eq!(out.thrust, [0.0; 6]);
            assert_eq!(out.channel_saturated, [true; 3]);
        }
    }

    #[test]
    fn thrust_factor_changes_rpm_not_thrust() {
        let p = VehicleParams::blucy_default();
        let weak = Allocator::with_thrust_factor(&p, [0.9; 6]).unwrap();
        let cmd = Vector3::new(10.0, 5.0, 1.0);
        let (a, b) = (alloc().allocate(&cmd), weak.allocate(&cmd));
        for i in 0..4 {
            assert!((a.thrust[i] - b.thrust[i]).abs() < 1e-12);
            assert!(b.rpm[i].abs() > a.rpm[i].abs());
        }
        assert!(Allocator::with_thrust_factor(&p, [1.0, 1.0, 0.0, 1.0, 1.0, 1.0]).is_err());
    }

    #[test]
    fn coupled_layout_falls_back_and_still_meets_commands() {
        // Vertical thrusters at x = +0.30 and -0.45: heave without pitch needs an unequal split.
        let mut p = VehicleParams::blucy_default();
        p.thrusters[2].position = [0.30, 0.0, 0.0];
        let al = Allocator::new(&p).unwrap();
        assert!(al.is_decoupled());
        let cmd = Vector3::new(5.0, 10.0, 0.5);
        let out = al.allocate(&cmd);
        let w = al.wrench_of(&out.thrust);
        assert!((out.tau - cmd).norm() < 1e-9);
        // Pitch moment cancelled by an unequal split: 0.30 T3 = 0.45 T4.
        assert!(w[4].abs() < 1e-12, "M = {}", w[4]);
        assert!((out.thrust[2] * 0.30 - out.thrust[3] * 0.45).abs() < 1e-9);

        // A single vertical thruster off the CG cannot give Z without M: plain pseudo-inverse.
        let mut p = VehicleParams::blucy_default();
        p.thrusters[3].allocate = false;
        let al = Allocator::new(&p).unwrap();
        assert!(!al.is_decoupled());
        let out = al.allocate(&Vector3::new(0.0, 5.0, 0.0));
        assert!((out.tau[1] - 5.0).abs() < 1e-9);
        assert_eq!(out.rpm[3], 0.0);
    }

    #[test]
    fn invalid_vehicle_is_rejected() {
        let mut p = VehicleParams::blucy_default();
        p.thrusters[0].max_thrust = -1.0;
        assert!(Allocator::new(&p).is_err());
    }
}
