//! Neuro-adaptive integral sliding mode control with composite learning (NAISMC, eqs 24-34).
//!
//! # The law
//! With `X = [u, w, r]`, the uncertain model `X_dot = f(X) + g tau + Delta(X) + d(t)` (eq 23) and the
//! guidance reference `X_r`:
//!
//! ```text
//! e    = X - X_r,             S   = e  + lambda1 ∫e           (eq 24)
//! e0   = X_hat - X,           S0  = e0 + lambda2 ∫e0          (eq 29)
//! E_x  = S - K_E S0                                           (eq 28)
//! Delta_hat = W_hat^T mu(X)                                   (eq 26)
//! tau  = g^-1 (X_r_dot - lambda1 e - f(X) - Delta_hat - D_hat ⊙ tanh(E_x/eps) - K1 S)          (eq 27)
//! X_hat_dot = f(X) + g tau + Delta_hat + D_hat ⊙ tanh(E_x/eps) - K0 S0 - lambda2 e0             (eq 30)
//! W_hat_dot = Gamma mu(X) E_x^T,     D_hat_dot = K_D |E_x|                                       (eqs 33, 34)
//! ```
//!
//! `sgn` is replaced by `tanh(E_x / epsilon)` (paper §4.2). The paper prints `X_d_dot` in eq 27; it is the
//! derivative of the reference `X_r` (docs/model.md).
//!
//! # Why these signs (eqs 31-32, re-derived)
//! Write `Delta = W*^T mu + eps_N`, `D = d + eps_N` (bounded), `W~ = W_hat - W*`, `D~ = D_hat - |D|`.
//! Substituting eq 27 into eq 25 gives `S_dot = -K1 S - W~^T mu + D - D_hat ⊙ sgn(E_x)`, and eq 30 minus
//! eq 23 gives `S0_dot = e0_dot + lambda2 e0 = -K0 S0 + W~^T mu - D + D_hat ⊙ sgn(E_x)`. For
//! `V3 = S^T S/2 + S0^T K_E S0/2 + tr(W~^T Gamma^-1 W~)/2 + D~^T K_D^-1 D~/2` (eq 31) and diagonal `K_E`:
//!
//! ```text
//! V3_dot = -S^T K1 S - S0^T K_E K0 S0 - E_x^T W~^T mu + E_x^T D - D_hat^T |E_x|
//!          + tr(W~^T Gamma^-1 W_hat_dot) + D~^T K_D^-1 D_hat_dot
//! ```
//!
//! because `S^T(.) - S0^T K_E(.)` collects every shared term into `E_x = S - K_E S0` and
//! `E_x ⊙ sgn(E_x) = |E_x|`. Since `E_x^T W~^T mu = tr(W~^T mu E_x^T)`, the choice
//! `W_hat_dot = + Gamma mu E_x^T` (eq 33) cancels the weight cross term; with `E_x^T D <= |D|^T |E_x|`,
//! `D_hat_dot = + K_D |E_x|` (eq 34) cancels `-D~^T |E_x|`. What remains is
//! `V3_dot <= -S^T K1 S - S0^T K_E K0 S0 <= 0` (the paper's eq 35 prints `S^T K_E K0 S`: it is `S0`).
//! With `tanh` instead of `sgn`, `E_x tanh(E_x/eps) >= |E_x| - 0.2785 eps` per channel, so the bound gains
//! a constant `0.2785 eps |D|`: ultimate boundedness in a layer of width `O(eps)` instead of convergence.
//!
//! # Deviations from the paper (docs/deviations.md), each switchable off
//! That residual means `E_x` never reaches zero, so eq 34 grows `D_hat` without end and eq 33 drifts:
//! * **projection of `D_hat`** onto `[0, d_max]` per channel (`d_max = 0` disables the upper bound);
//! * **sigma-modification** `W_hat_dot = Gamma (mu E_x^T - sigma W_hat)` (`sigma = 0` disables): adds
//!   `-sigma tr(W~^T W_hat) <= -sigma |W~|^2/2 + sigma |W*|^2/2` to `V3_dot` (uniform ultimate boundedness);
//! * **ball projection** `||W_hat||_F <= w_max` (`w_max = 0` disables): does not increase `V3` while
//!   `||W*||_F <= w_max`;
//! * **freezing** (`freeze_on_saturation`): in a channel that saturated at the previous allocation, the
//!   tracking integral `∫e`, that channel's weight column and `D_hat` entry are held (anti-windup). The
//!   state estimator is not frozen: it is fed the force actually applied, so it stays consistent.
//!
//! # Discretisation and update order
//! The controller runs at the control period `dt` (explicit Euler of its own integrators). One update at
//! sample `k`, with `X_k` measured and `tau_applied` the force the allocator achieved over `[t_k-1, t_k]`:
//! 1. estimator step over the interval just ended (eq 30, explicit Euler): `X_hat_k = X_hat_k-1 + dt
//!    (r_k-1 + g ⊙ tau_applied)`, where `r_k-1 = f + Delta_hat + D_hat ⊙ tanh - K0 S0 - lambda2 e0` was
//!    stored at sample `k-1`; at the first update `X_hat = X`;
//! 2. `e`, `∫e += e dt` (held in a frozen channel), `S` (eq 24); `e0`, `∫e0 += e0 dt`, `S0` (eq 29);
//!    `E_x` (eq 28);
//! 3. `mu(X_k)`, `Delta_hat` (eq 26) and `tau_k` (eq 27) with the current `W_hat_k`, `D_hat_k`;
//! 4. store `r_k`; learning step `W_hat_k+1`, `D_hat_k+1` (eqs 33, 34 with the modifications above).
//!
//! (In the code, the weight step of 4 shares one pass over the weights with `Delta_hat` of 3: it needs
//! only `E_x` and `mu`, and `Delta_hat` is taken from the weights before the step, so the result is the
//! same. One update of the default 5x5x5 network costs four exponentials and three tanh, evaluated side by
//! side, and about 1500 flops.)
//!
//! # Discrete-time chattering condition (docs/pitfalls.md)
//! At the control period the loop is a sampled system; keep `(lambda1 + K1) dt`, `(lambda2 + K0) dt` and
//! `(d_max / epsilon) dt` (the slope of the smoothed switching term) well below 2, or the command
//! alternates from sample to sample. The configuration is not rejected when they are not (the condition
//! depends on `dt`, which is the simulator's); [`NaismcConfig::chattering_number`] returns the largest.
//!
//! The feedback-error-learning baseline (FEL) is this controller with `use_composite = false`: no state
//! estimator and `K_E = 0`, so the network and observer learn from `S` alone.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::lanes::{Lanes, Sse2};
use super::rbf::{ExpArgs, RbfBasis, RbfConfig, MAX_NODES};
use super::vexp::exp_tanh;
use super::{active_mask, actuated, ControlInput, ControlOutput, Controller};
use crate::error::{each, non_negative, positive, Result};
use crate::math::sqrt;
use crate::model::design::DesignModel;

/// Parameters of the NAISMC (TOML table `[controller.naismc]`). Gains are per channel `[u, w, r]`
/// (diagonal matrices of the paper).
///
/// Discrete-time chattering condition (docs/pitfalls.md): at the control period `dt`, keep
/// `(lambda1 + k1) dt`, `(lambda2 + k0) dt` and `(d_max / epsilon) dt` well below 2 (see
/// [`NaismcConfig::chattering_number`]); `validate` does not enforce it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NaismcConfig {
    /// `lambda1` of the sliding surface (eq 24) [1/s], positive.
    pub lambda1: [f64; 3],
    /// `K1` of the control law (eq 27) [1/s], positive.
    pub k1: [f64; 3],
    /// `lambda2` of the estimator surface (eq 29) [1/s], positive.
    pub lambda2: [f64; 3],
    /// `K0` of the state estimator (eq 30) [1/s], positive.
    pub k0: [f64; 3],
    /// `K_E` of the composite error (eq 28), positive (ignored when `use_composite = false`).
    pub k_e: [f64; 3],
    /// Learning rate `Gamma` of the network (eq 33), positive.
    pub gamma: f64,
    /// Learning rate `K_D` of the disturbance observer (eq 34), positive.
    pub k_d: [f64; 3],
    /// Boundary-layer width `epsilon` of `tanh(E_x / epsilon)` replacing `sgn` (paper §4.2), positive.
    pub epsilon: [f64; 3],
    /// RBF grid (eq 26).
    pub rbf: RbfConfig,
    /// Upper bound of the projection of `D_hat` onto `[0, d_max]` [m/s^2, m/s^2, rad/s^2]; 0 disables
    /// the upper bound (paper's exact eq 34). Deviation from the paper (docs/deviations.md).
    pub d_max: [f64; 3],
    /// Leakage (sigma-modification) on `W_hat`; 0 gives the paper's exact eq 33. Deviation (docs/deviations.md).
    pub sigma: f64,
    /// Radius of the ball projection `||W_hat||_F <= w_max`; 0 disables it. Deviation (docs/deviations.md).
    pub w_max: f64,
    /// Hold the tracking integral and the adaptation of a channel that saturated at the previous
    /// allocation (anti-windup). Deviation (docs/deviations.md).
    pub freeze_on_saturation: bool,
    /// Use the RBF network `Delta_hat` (ablation switch).
    pub use_network: bool,
    /// Use the adaptive disturbance observer `D_hat` (ablation switch).
    pub use_observer: bool,
    /// Composite learning: state estimator and `K_E` (false: `K_E = 0`, no estimator = FEL).
    pub use_composite: bool,
}

impl Default for NaismcConfig {
    /// docs/vehicle.md gains and boundedness measures.
    fn default() -> Self {
        Self {
            lambda1: [1.0; 3],
            k1: [3.0; 3],
            lambda2: [2.0; 3],
            k0: [5.0; 3],
            k_e: [0.5; 3],
            gamma: 2.0,
            k_d: [0.5; 3],
            epsilon: [0.02; 3],
            rbf: RbfConfig::default(),
            d_max: [0.05; 3],
            sigma: 0.01,
            w_max: 10.0,
            freeze_on_saturation: true,
            use_network: true,
            use_observer: true,
            use_composite: true,
        }
    }
}

impl NaismcConfig {
    /// The paper's exact laws: no projection, no leakage, no freezing (the boundedness measures of
    /// docs/deviations.md off).
    pub fn paper_exact() -> Self {
        Self { d_max: [0.0; 3], sigma: 0.0, w_max: 0.0, freeze_on_saturation: false, ..Self::default() }
    }

    /// Checks every gain the law needs positive, the boundary layer and the boundedness parameters.
    pub fn validate(&self) -> Result<()> {
        each("controller.naismc.lambda1", &self.lambda1, positive)?;
        each("controller.naismc.k1", &self.k1, positive)?;
        each("controller.naismc.lambda2", &self.lambda2, positive)?;
        each("controller.naismc.k0", &self.k0, positive)?;
        each("controller.naismc.k_e", &self.k_e, positive)?;
        positive("controller.naismc.gamma", self.gamma)?;
        each("controller.naismc.k_d", &self.k_d, positive)?;
        each("controller.naismc.epsilon", &self.epsilon, positive)?;
        self.rbf.validate()?;
        each("controller.naismc.d_max", &self.d_max, non_negative)?;
        non_negative("controller.naismc.sigma", self.sigma)?;
        non_negative("controller.naismc.w_max", self.w_max)
    }

    /// The largest of `(lambda1 + k1) dt`, `(lambda2 + k0) dt` and `(d_max / epsilon) dt` over the
    /// channels (docs/pitfalls.md): it should stay well below 2 at the control period `dt` to avoid
    /// discrete-time chattering. Channels with `d_max = 0` (unbounded `D_hat`) contribute no third term.
    pub fn chattering_number(&self, dt: f64) -> f64 {
        let mut worst = 0.0_f64;
        let gains = self.lambda1.iter().zip(&self.k1).zip(self.lambda2.iter().zip(&self.k0));
        for (((&l1, &k1), (&l2, &k0)), (&d_max, &eps)) in gains.zip(self.d_max.iter().zip(&self.epsilon)) {
            worst = worst.max((l1 + k1) * dt);
            if self.use_composite {
                worst = worst.max((l2 + k0) * dt);
            }
            if self.use_observer {
                worst = worst.max(d_max / eps * dt);
            }
        }
        worst
    }
}

/// The NAISMC controller state (fixed capacity: no heap).
#[derive(Clone, Debug)]
pub struct Naismc {
    cfg: NaismcConfig,
    model: DesignModel,
    basis: RbfBasis,
    /// Number of network nodes in use.
    n: usize,
    /// `g = [1/m11, 1/m33, 1/m66]` and its inverse `[m11, m33, m66]`.
    g: Vector3<f64>,
    g_inv: Vector3<f64>,
    lambda1: Vector3<f64>,
    k1: Vector3<f64>,
    lambda2: Vector3<f64>,
    k0: Vector3<f64>,
    /// `K_E`, zero in FEL mode.
    k_e: Vector3<f64>,
    k_d: Vector3<f64>,
    inv_eps: Vector3<f64>,
    /// Network weights `W_hat` (`L x 3`), stored by column (channel) so that eqs 26 and 33 are
    /// contiguous dot products and scaled additions.
    w: [[f64; MAX_NODES]; 3],
    /// Basis values of the last update.
    mu: [f64; MAX_NODES],
    d_hat: Vector3<f64>,
    int_e: Vector3<f64>,
    x_hat: Vector3<f64>,
    int_e0: Vector3<f64>,
    /// Column scales `s_c` of `W_hat,c = s_c V_c` (`w` holds `V`).
    w_scale: [f64; 3],
    /// Squared column norms of `W_hat`, maintained incrementally (see `network_step`).
    col_norm2: [f64; 3],
    updates_since_resync: u32,
    /// Estimator rate without `g tau`, stored for the next Euler step (see module docs).
    pending: Vector3<f64>,
    started: bool,
}

impl Naismc {
    /// Builds the controller on the design model; validates both.
    #[allow(clippy::large_stack_arrays)] // Fixed-capacity weights (17 kB) by design: no heap, no_std.
    pub fn new(cfg: NaismcConfig, model: DesignModel) -> Result<Self> {
        cfg.validate()?;
        model.validate()?;
        let basis = RbfBasis::new(&cfg.rbf)?;
        let v = Vector3::from;
        let k_e = if cfg.use_composite { v(cfg.k_e) } else { Vector3::zeros() };
        Ok(Self {
            n: basis.len(),
            basis,
            g: model.g(),
            g_inv: Vector3::new(model.m11, model.m33, model.m66),
            lambda1: v(cfg.lambda1),
            k1: v(cfg.k1),
            lambda2: v(cfg.lambda2),
            k0: v(cfg.k0),
            k_e,
            k_d: v(cfg.k_d),
            inv_eps: v(cfg.epsilon).map(|e| 1.0 / e),
            w: [[0.0; MAX_NODES]; 3],
            mu: [0.0; MAX_NODES],
            d_hat: Vector3::zeros(),
            int_e: Vector3::zeros(),
            x_hat: Vector3::zeros(),
            int_e0: Vector3::zeros(),
            w_scale: [1.0; 3],
            col_norm2: [0.0; 3],
            updates_since_resync: 0,
            pending: Vector3::zeros(),
            started: false,
            cfg,
            model,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &NaismcConfig {
        &self.cfg
    }

    /// The design model.
    pub fn model(&self) -> &DesignModel {
        &self.model
    }

    /// Column `channel` (0, 1, 2 for `u, w, r`) of the network weights `W_hat`: one weight per node
    /// (empty for a channel beyond 2).
    pub fn weights(&self, channel: usize) -> impl Iterator<Item = f64> + '_ {
        let s = self.w_scale.get(channel).copied().unwrap_or(0.0);
        self.w.get(channel).and_then(|c| c.get(..self.n)).unwrap_or(&[]).iter().map(move |v| s * v)
    }

    /// `||W_hat||_F`, computed from the weights (the controller's output carries an incrementally
    /// maintained copy).
    pub fn weight_norm(&self) -> f64 {
        sqrt((0..3).flat_map(|c| self.weights(c)).map(|x| x * x).sum())
    }

    /// The disturbance-observer bounds `D_hat`.
    pub fn d_hat(&self) -> Vector3<f64> {
        self.d_hat
    }

    /// The tracking-error integral `∫e`.
    pub fn integral(&self) -> Vector3<f64> {
        self.int_e
    }

    /// The estimator state `X_hat` (zero in FEL mode and before the first update).
    pub fn x_hat(&self) -> Vector3<f64> {
        self.x_hat
    }

    /// The network step, in one pass over the weights: evaluates `Delta_hat = W_hat^T mu(X)` (eq 26) with
    /// the current weights, then takes the explicit Euler step of eq 33 with leakage,
    /// `W_c <- (1 - dt Gamma sigma) W_c + dt Gamma E_x,c mu` in every active channel `c`, and the ball
    /// projection. Returns `(Delta_hat, ||W_hat||_F)` (the norm after the step).
    ///
    /// Each column is stored as `W_c = s_c V_c`: the leakage and the projection only rescale `s_c`, and the
    /// learning step is `V_c += (rate / s_c) mu`. When `s_c` falls below 1/4 it is folded back into `V_c`.
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    fn network_step<L: Lanes>(
        &mut self,
        l: L,
        (args, exps): (&ExpArgs, [f64; 4]),
        e_x: &Vector3<f64>,
        active: &Vector3<f64>,
        dt: f64,
    ) -> (Vector3<f64>, f64) {
        let (n, mu2) = self.basis.eval_exp_on(l, args, exps, &mut self.mu);
        let mu = self.mu.get(..n).unwrap_or(&[]);
        let gamma = self.cfg.gamma;
        let rate = (e_x * (dt * gamma)).component_mul(active);
        let keep = active.map(|a| 1.0 - a * dt * gamma * self.cfg.sigma);
        let act = [active.x, active.y, active.z];
        let (rate, keep) = ([rate.x, rate.y, rate.z], [keep.x, keep.y, keep.z]);
        // Squared column norms by the identity |k W + r mu|^2 = k^2 |W|^2 + 2 k r (W . mu) + r^2 |mu|^2,
        // where W . mu is the column's Delta_hat: no extra pass over the weights. Recomputed exactly
        // every RESYNC updates so that rounding cannot accumulate.
        // Per channel, the weight step as `V_c <- keep_c V_c + add_c mu` and the scale `s_c` it leaves:
        // frozen channels are left as they are (`keep = 1`, `add = 0`).
        let mut keep_v = [1.0; 3];
        let mut add_v = [0.0; 3];
        let mut s_old = self.w_scale;
        for (((((s, so), kv), av), (&r, &k)), &a) in self
            .w_scale
            .iter_mut()
            .zip(s_old.iter_mut())
            .zip(&mut keep_v)
            .zip(&mut add_v)
            .zip(rate.iter().zip(&keep))
            .zip(&act)
        {
            if a > 0.0 {
                *so = *s;
                let s_new = k * *so;
                if s_new >= 0.25 {
                    // s' V' = s' (V + (r / s') mu) = k s V + r mu.
                    *s = s_new;
                    *av = r / s_new;
                } else {
                    // Fold the scale back: V' = k s V + r mu, s' = 1.
                    *s = 1.0;
                    *kv = s_new;
                    *av = r;
                }
            }
        }
        let v_mu = weight_pass_on(l, &mut self.w, n, mu, keep_v, add_v);
        let mut delta = [0.0; 3];
        for (((((d, n2), &vm), &so), (&r, &k)), &a) in
            delta.iter_mut().zip(self.col_norm2.iter_mut()).zip(&v_mu).zip(&s_old).zip(rate.iter().zip(&keep)).zip(&act)
        {
            *d = so * vm;
            if a > 0.0 {
                *n2 = (k * k * *n2 + 2.0 * k * r * *d + r * r * mu2).max(0.0);
            }
        }
        self.updates_since_resync += 1;
        if self.updates_since_resync >= RESYNC {
            self.resync_norms();
        }
        let total: f64 = self.col_norm2.iter().sum();
        let w_max = self.cfg.w_max;
        if w_max > 0.0 && total > w_max * w_max {
            // Ball projection restricted to the active columns: the frozen ones are held, the active ones
            // scaled onto the sphere of radius sqrt(w_max^2 - |W_frozen|^2).
            let frozen: f64 = self.col_norm2.iter().zip(act).map(|(s, a)| if a > 0.0 { 0.0 } else { *s }).sum();
            let moving = total - frozen;
            let room = (w_max * w_max - frozen).max(0.0);
            let scale = if moving > 0.0 { sqrt(room / moving) } else { 1.0 };
            for ((s, a), n2) in self.w_scale.iter_mut().zip(act).zip(self.col_norm2.iter_mut()) {
                if a > 0.0 {
                    *s *= scale;
                    *n2 *= scale * scale;
                }
            }
        }
        (Vector3::from(delta), sqrt(self.col_norm2.iter().sum()))
    }

    /// Recomputes the squared column norms of `W_hat` exactly.
    fn resync_norms(&mut self) {
        let n = self.n;
        for (col, n2) in self.w.iter().zip(self.col_norm2.iter_mut()) {
            let c = col.get(..n).unwrap_or(&[]);
            *n2 = dot(c, c);
        }
        for (n2, s) in self.col_norm2.iter_mut().zip(self.w_scale) {
            *n2 *= s * s;
        }
        self.updates_since_resync = 0;
    }
}

/// Updates between exact recomputations of the weight norms.
const RESYNC: u32 = 256;

/// `sum a_i b_i` over the common length, with four partial sums so that the reduction vectorises.
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(p, q)| p * q).sum();
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for ((s, p), q) in acc.iter_mut().zip(x).zip(y) {
            *s += p * q;
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// One pass over the three weight columns (the first `n` nodes) on the lanes `l`: returns `V_c . mu` for
/// the values on entry and sets `V_c <- keep_c V_c + add_c mu` element-wise, every channel in the same
/// loop so that `mu` is read once. With `keep_c = 1` the update is the plain `V_c + add_c mu` (the
/// multiplication by one is skipped when every channel has it: the usual case).
///
/// On x86-64 with AVX2 the four lanes are one 256-bit register instead of two SSE2 ones: the same
/// operations on the same lanes in the same order, so the same results to the bit, in about half the
/// instructions.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn weight_pass_on<L: Lanes>(
    l: L,
    w: &mut [[f64; MAX_NODES]; 3],
    n: usize,
    mu: &[f64],
    keep: [f64; 3],
    add: [f64; 3],
) -> [f64; 3] {
    let [w0, w1, w2] = w;
    let (Some(w0), Some(w1), Some(w2), Some(mu)) = (w0.get_mut(..n), w1.get_mut(..n), w2.get_mut(..n), mu.get(..n))
    else {
        return [0.0; 3];
    };
    if keep == [1.0; 3] {
        pass::<L, false>(l, [w0, w1, w2], mu, keep, add)
    } else {
        pass::<L, true>(l, [w0, w1, w2], mu, keep, add)
    }
}

/// Four nodes of every channel of [`pass`]: `acc_c += V_c mu` and `V_c <- keep_c V_c + add_c mu` (or
/// `V_c + add_c mu` without `SCALE`) on the lanes.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn quad<L: Lanes, const SCALE: bool>(
    l: L,
    m: &[f64],
    x: [&mut [f64]; 3],
    keep: [L::V; 3],
    add: [L::V; 3],
    acc: &mut [L::V; 3],
) {
    let Ok(m) = <[f64; 4]>::try_from(m) else { return };
    let m = l.load(m);
    for (((v, k), a), s) in x.into_iter().zip(keep).zip(add).zip(acc.iter_mut()) {
        if let Ok(v) = <&mut [f64; 4]>::try_from(v) {
            let old = l.load(*v);
            *s = l.add(*s, l.mul(old, m));
            *v = l.store(if SCALE { l.add(l.mul(old, k), l.mul(a, m)) } else { l.add(old, l.mul(a, m)) });
        }
    }
}

/// The loop of [`weight_pass_on`]: four nodes at a time as 4-lane vectors (two such steps per iteration),
/// lane `j` of each channel's accumulator summing the nodes `i = j mod 4` (the same order as a scalar loop
/// with four partial sums), then the remainder.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn pass<L: Lanes, const SCALE: bool>(
    l: L,
    [w0, w1, w2]: [&mut [f64]; 3],
    mu: &[f64],
    keep: [f64; 3],
    add: [f64; 3],
) -> [f64; 3] {
    let [k0, k1, k2] = keep;
    let [a0, a1, a2] = add;
    let (kv, av) = (keep.map(|k| l.splat(k)), add.map(|a| l.splat(a)));
    let mut acc = [l.splat(0.0); 3];
    // Eight nodes per iteration (two quads in order: the accumulators see the same sequence), then a
    // last quad, then the nodes one by one.
    let (mut c0, mut c1, mut c2) = (w0.chunks_exact_mut(8), w1.chunks_exact_mut(8), w2.chunks_exact_mut(8));
    let cm = mu.chunks_exact(8);
    let rest_mu = cm.remainder();
    for (((m, x0), x1), x2) in cm.zip(c0.by_ref()).zip(c1.by_ref()).zip(c2.by_ref()) {
        let (m, x0, x1, x2) = (m.split_at(4), x0.split_at_mut(4), x1.split_at_mut(4), x2.split_at_mut(4));
        quad::<L, SCALE>(l, m.0, [x0.0, x1.0, x2.0], kv, av, &mut acc);
        quad::<L, SCALE>(l, m.1, [x0.1, x1.1, x2.1], kv, av, &mut acc);
    }
    let (mut c0, mut c1, mut c2) = (
        c0.into_remainder().chunks_exact_mut(4),
        c1.into_remainder().chunks_exact_mut(4),
        c2.into_remainder().chunks_exact_mut(4),
    );
    let cm = rest_mu.chunks_exact(4);
    let tail_mu = cm.remainder();
    for (((m, x0), x1), x2) in cm.zip(c0.by_ref()).zip(c1.by_ref()).zip(c2.by_ref()) {
        quad::<L, SCALE>(l, m, [x0, x1, x2], kv, av, &mut acc);
    }
    let step = |v: &mut f64, m: f64, k: f64, a: f64| -> f64 {
        let old = *v;
        *v = if SCALE { old * k + a * m } else { old + a * m };
        old * m
    };
    let mut tail = [0.0; 3];
    let rems = c0.into_remainder().iter_mut().zip(c1.into_remainder().iter_mut()).zip(c2.into_remainder().iter_mut());
    for (((v0, v1), v2), &mi) in rems.zip(tail_mu) {
        tail[0] += step(v0, mi, k0, a0);
        tail[1] += step(v1, mi, k1, a1);
        tail[2] += step(v2, mi, k2, a2);
    }
    let sum = |a: L::V, t: f64| {
        let [p0, p1, p2, p3] = l.store(a);
        (p0 + p1) + (p2 + p3) + t
    };
    let [s0, s1, s2] = acc;
    [sum(s0, tail[0]), sum(s1, tail[1]), sum(s2, tail[2])]
}

impl Naismc {
    /// One update ([`Controller::update`]) with the weight pass on the lanes `l`.
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    fn update_on<L: Lanes>(&mut self, l: L, input: &ControlInput) -> ControlOutput {
        let dt = input.dt;
        let nu = &input.nu;
        let (u, v, w, r) = (nu.x, nu.y, nu.z, nu.b);
        let x = actuated(nu);
        let composite = self.cfg.use_composite;
        let active = active_mask(input.saturated, self.cfg.freeze_on_saturation);

        // 1. State estimator (eq 30), explicit Euler over the interval just ended, with the applied force.
        if composite {
            if self.started {
                self.x_hat += (self.pending + self.g.component_mul(&input.tau_applied)) * dt;
            } else {
                self.x_hat = x;
            }
        }

        // 2. Surfaces. Tracking: e = X - X_r, S = e + lambda1 ∫e (eq 24), integral held when frozen.
        let e = x - input.x_r;
        self.int_e += (e * dt).component_mul(&active);
        let s = e + self.lambda1.component_mul(&self.int_e);
        // Estimator: e0 = X_hat - X, S0 = e0 + lambda2 ∫e0 (eq 29); zero without the estimator (FEL).
        let (e0, s0) = if composite {
            let e0 = self.x_hat - x;
            self.int_e0 += e0 * dt;
            (e0, e0 + self.lambda2.component_mul(&self.int_e0))
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        // Composite error E_x = S - K_E S0 (eq 28).
        let e_x = s - self.k_e.component_mul(&s0);

        // The basis's four exponentials (eq 26) and the switching term's three tanh (paper §4.2) side by side.
        let args = self.basis.exp_args(&[u, w, r]);
        let y = e_x.component_mul(&self.inv_eps);
        let (exps, th) = exp_tanh(l, args.args, [y.x, y.y, y.z]);

        // 3. Network Delta_hat = W_hat^T mu(X) (eq 26) with the current weights; the same pass takes the
        // learning step of eq 33 (it needs E_x only, so the order within the update is unchanged).
        let (delta_hat, w_norm) = if self.cfg.use_network {
            self.network_step(l, (&args, exps), &e_x, &active, dt)
        } else {
            (Vector3::zeros(), 0.0)
        };
        // Smoothed switching term D_hat ⊙ tanh(E_x / epsilon) (paper §4.2 replaces sgn).
        let switching = self.d_hat.component_mul(&Vector3::from(th));
        let fx = self.model.f(u, v, w, r);
        let estimate = delta_hat + switching;

        // Control law (eq 27), with X_r_dot where the paper prints X_d_dot.
        let accel = input.x_r_dot - self.lambda1.component_mul(&e) - fx - estimate - self.k1.component_mul(&s);
        let tau = self.g_inv.component_mul(&accel);

        // 4. Estimator rate without g tau (eq 30), used at the next update with the applied force.
        if composite {
            self.pending = fx + estimate - self.k0.component_mul(&s0) - self.lambda2.component_mul(&e0);
        }

        // Learning (eqs 33, 34 with the boundedness measures of docs/deviations.md), explicit Euler.
        if self.cfg.use_observer {
            let step = self.k_d.component_mul(&e_x.abs()).component_mul(&active) * dt;
            let d_hat = self.d_hat + step;
            let [m0, m1, m2] = self.cfg.d_max;
            let cap = |d: f64, m: f64| if m > 0.0 { d.min(m) } else { d };
            // Projection onto [0, d_max] (eq 34 alone never decreases D_hat; the lower clamp is inert).
            self.d_hat = Vector3::new(cap(d_hat.x, m0).max(0.0), cap(d_hat.y, m1).max(0.0), cap(d_hat.z, m2).max(0.0));
        }
        self.started = true;

        ControlOutput { tau, w_norm, d_hat: self.d_hat, estimate, x_hat: self.x_hat, s, e_x }
    }
}

impl Controller for Naismc {
    /// One update (module docs). On x86-64 with AVX2 (detected at run time, with `std`; `pulp`'s dispatch)
    /// the whole update is compiled for it: the same operations in the same order (no fused
    /// multiply-add), so the same results to the bit as on the baseline instruction set (tested).
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if let Some(simd) = pulp::x86::V3::try_new() {
            // Moving the reference out makes the closure `FnOnce` only, so that its body is the
            // `call_once` the dispatch inlines (an `FnMut` closure's `call_once` is a shim that the
            // optimiser may keep out of line, outside the AVX2 context).
            return simd.vectorize(
                #[inline(always)]
                move || {
                    let this = self;
                    this.update_on(simd, input)
                },
            );
        }
        self.update_on(Sse2, input)
    }

    fn reset(&mut self) {
        self.w.iter_mut().flatten().for_each(|x| *x = 0.0);
        self.mu.iter_mut().for_each(|m| *m = 0.0);
        self.d_hat = Vector3::zeros();
        self.int_e = Vector3::zeros();
        self.x_hat = Vector3::zeros();
        self.int_e0 = Vector3::zeros();
        self.pending = Vector3::zeros();
        self.w_scale = [1.0; 3];
        self.col_norm2 = [0.0; 3];
        self.updates_since_resync = 0;
        self.started = false;
    }

    fn name(&self) -> &'static str {
        if self.cfg.use_composite {
            "naismc"
        } else {
            "fel"
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::VehicleParams;
    use crate::Error;
    use nalgebra::Vector6;

    fn model() -> DesignModel {
        DesignModel::from_params(&VehicleParams::blucy_default())
    }

    fn cols(c: &Naismc) -> [Vec<f64>; 3] {
        [0, 1, 2].map(|ch| c.weights(ch).collect())
    }

    fn input(nu: [f64; 6], x_r: [f64; 3]) -> ControlInput {
        ControlInput { nu: Vector6::from(nu), x_r: Vector3::from(x_r), dt: 0.05, ..ControlInput::default() }
    }

    #[test]
    fn defaults_are_valid_and_below_chattering_limit() {
        let c = NaismcConfig::default();
        c.validate().unwrap();
        // docs/pitfalls.md at the default 0.05 s period: (1 + 3) 0.05 = 0.2, (2 + 5) 0.05 = 0.35, 0.05/0.02 0.05.
        assert!((c.chattering_number(0.05) - 0.35).abs() < 1e-12);
        assert!(NaismcConfig::paper_exact().validate().is_ok());
    }

    #[test]
    fn validate_rejects_nonpositive_gains() {
        let bad = |f: fn(&mut NaismcConfig)| {
            let mut c = NaismcConfig::default();
            f(&mut c);
            c.validate().unwrap_err()
        };
        assert_eq!(bad(|c| c.lambda1[1] = 0.0), Error::param_at("controller.naismc.lambda1", 1, "must be positive"));
        assert_eq!(bad(|c| c.k1[0] = -3.0).field(), Some("controller.naismc.k1"));
        assert_eq!(bad(|c| c.k0[2] = 0.0).field(), Some("controller.naismc.k0"));
        assert_eq!(bad(|c| c.lambda2[2] = f64::NAN).field(), Some("controller.naismc.lambda2"));
        assert_eq!(bad(|c| c.k_e[0] = 0.0).field(), Some("controller.naismc.k_e"));
        assert_eq!(bad(|c| c.gamma = 0.0).field(), Some("controller.naismc.gamma"));
        assert_eq!(bad(|c| c.k_d[0] = 0.0).field(), Some("controller.naismc.k_d"));
        assert_eq!(bad(|c| c.epsilon[1] = 0.0).field(), Some("controller.naismc.epsilon"));
        assert_eq!(bad(|c| c.sigma = -0.1).field(), Some("controller.naismc.sigma"));
        assert_eq!(bad(|c| c.w_max = f64::INFINITY).field(), Some("controller.naismc.w_max"));
        assert_eq!(bad(|c| c.d_max[1] = -0.1).field(), Some("controller.naismc.d_max"));
        assert_eq!(bad(|c| c.rbf.nodes[2] = 0).field(), Some("controller.naismc.rbf.nodes"));
        let mut m = model();
        m.m66 = -1.0;
        assert_eq!(Naismc::new(NaismcConfig::default(), m).unwrap_err().field(), Some("m66"));
    }

    /// Eq 27 (and eqs 28-30) computed independently of the implementation, from a hand-set state.
    #[test]
    fn control_law_reproduces_eq27() {
        let m = model();
        let cfg = NaismcConfig {
            lambda1: [1.0, 1.5, 0.8],
            k1: [3.0, 2.0, 4.0],
            lambda2: [2.0, 1.0, 3.0],
            k0: [5.0, 4.0, 6.0],
            k_e: [0.5, 0.3, 0.7],
            epsilon: [0.02, 0.05, 0.1],
            ..NaismcConfig::default()
        };
        let mut c = Naismc::new(cfg.clone(), m).unwrap();
        // Hand-set internal state.
        for j in 0..c.n {
            c.w[0][j] = 0.01 * (j as f64).sin();
            c.w[1][j] = -0.02 * (j as f64 * 0.3).cos();
            c.w[2][j] = 0.005 * (j % 7) as f64;
        }
        c.resync_norms();
        c.d_hat = Vector3::new(0.03, 0.01, 0.04);
        c.int_e = Vector3::new(0.1, -0.05, 0.02);
        c.int_e0 = Vector3::new(-0.01, 0.02, 0.005);
        c.x_hat = Vector3::new(0.55, 0.04, 0.08);
        c.pending = Vector3::new(0.02, -0.01, 0.03);
        c.started = true;

        let (u, v, w, r) = (0.52, 0.03, 0.05, 0.1);
        let dt = 0.05;
        let inp = ControlInput {
            nu: Vector6::new(u, v, w, 0.01, -0.02, r),
            x_r: Vector3::new(0.5, 0.1, 0.05),
            x_r_dot: Vector3::new(0.01, -0.02, 0.03),
            tau_applied: Vector3::new(12.0, -3.0, 1.5),
            dt,
            ..ControlInput::default()
        };
        let [w0, w1, w2] = cols(&c); // the update learns after using them
        let w_before: Vec<[f64; 3]> = (0..c.n).map(|j| [w0[j], w1[j], w2[j]]).collect();
        let out = c.update(&inp);

        // Independent computation, component by component.
        let xs = [u, w, r];
        let mass = [m.m11, m.m33, m.m66];
        let dam = [
            m.d_lin[0] + m.d_quad[0] * u.abs(),
            m.d_lin[2] + m.d_quad[2] * w.abs(),
            m.d_lin[3] + m.d_quad[3] * r.abs(),
        ];
        let f =
            [(m.m22 * v * r - dam[0] * u) / m.m11, -dam[1] * w / m.m33, ((m.m11 - m.m22) * u * v - dam[2] * r) / m.m66];
        let basis = RbfBasis::new(&cfg.rbf).unwrap();
        let inv = basis.inv_width2();
        let mut delta = [0.0; 3];
        for (j, wj) in w_before.iter().enumerate() {
            let cj = basis.centre(j).unwrap();
            let mu: f64 = (-(0..3).map(|a| (xs[a] - cj[a]).powi(2) * inv[a]).sum::<f64>()).exp();
            for ch in 0..3 {
                delta[ch] += wj[ch] * mu;
            }
        }
        let x_hat0 = [0.55, 0.04, 0.08];
        let pend = [0.02, -0.01, 0.03];
        let tau_ap = [12.0, -3.0, 1.5];
        let int_track = [0.1, -0.05, 0.02];
        let int_est = [-0.01, 0.02, 0.005];
        let dh = [0.03, 0.01, 0.04];
        for i in 0..3 {
            let x_hat = x_hat0[i] + dt * (pend[i] + tau_ap[i] / mass[i]);
            let e = xs[i] - inp.x_r[i];
            let s = e + cfg.lambda1[i] * (int_track[i] + e * dt);
            let e0 = x_hat - xs[i];
            let s0 = e0 + cfg.lambda2[i] * (int_est[i] + e0 * dt);
            let ex = s - cfg.k_e[i] * s0;
            let tau = mass[i]
                * (inp.x_r_dot[i]
                    - cfg.lambda1[i] * e
                    - f[i]
                    - delta[i]
                    - dh[i] * (ex / cfg.epsilon[i]).tanh()
                    - cfg.k1[i] * s);
            assert!((out.tau[i] - tau).abs() <= 1e-12 * tau.abs().max(1.0), "channel {i}: {} vs {tau}", out.tau[i]);
            assert!((out.x_hat[i] - x_hat).abs() < 1e-15);
            assert!((out.s[i] - s).abs() < 1e-15);
            assert!((out.e_x[i] - ex).abs() < 1e-15);
            assert!((out.estimate[i] - delta[i] - dh[i] * (ex / cfg.epsilon[i]).tanh()).abs() < 1e-14);
        }
    }

    #[test]
    fn learning_signs_follow_composite_error() {
        // Too slow in surge (E_x,u < 0): eq 33 moves the active weights along mu E_x (negative: the
        // network learns a negative uncertainty, which eq 27 then compensates with more thrust), and eq 34
        // raises D_hat by K_D |E_x| dt.
        let mut c = Naismc::new(NaismcConfig { sigma: 0.0, ..NaismcConfig::default() }, model()).unwrap();
        let out = c.update(&input([0.3, 0.0, 0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0]));
        assert!(out.e_x.x < 0.0);
        let sum_u: f64 = c.weights(0).sum();
        let mu_sum: f64 = c.mu.iter().take(c.n).sum();
        let expect = 0.05 * 2.0 * out.e_x.x * mu_sum;
        assert!(sum_u < 0.0 && (sum_u - expect).abs() < 1e-12 * expect.abs(), "{sum_u} vs {expect}");
        assert!((c.d_hat().x - 0.05 * 0.5 * out.e_x.x.abs()).abs() < 1e-15);
        // Channels without error do not learn.
        assert!(c.weights(1).chain(c.weights(2)).all(|w| w == 0.0));
        assert_eq!(c.weights(3).count(), 0);
    }

    #[test]
    fn fel_has_no_estimator() {
        let mut c = Naismc::new(NaismcConfig { use_composite: false, ..NaismcConfig::default() }, model()).unwrap();
        assert_eq!(c.name(), "fel");
        let mut inp = input([0.3, 0.05, 0.1, 0.0, 0.0, 0.05], [0.5, 0.0, 0.1]);
        for k in 0..50 {
            inp.tau_applied = Vector3::new(10.0, 2.0 * f64::from(k), -1.0);
            let out = c.update(&inp);
            // K_E = 0: E_x = S, and the estimator is unused.
            assert_eq!(out.e_x, out.s);
            assert_eq!(out.x_hat, Vector3::zeros());
            assert_eq!(c.int_e0, Vector3::zeros());
        }
    }

    #[test]
    fn saturated_channel_freezes_integral_and_adaptation() {
        let mut c = Naismc::new(NaismcConfig::default(), model()).unwrap();
        let mut inp = input([0.3, 0.0, 0.05, 0.0, 0.0, 0.05], [0.5, 0.0, 0.1]);
        for _ in 0..20 {
            c.update(&inp);
        }
        let (int0, w0, d0) = (c.integral(), cols(&c), c.d_hat());
        inp.saturated = [false, true, false];
        for _ in 0..20 {
            c.update(&inp);
        }
        assert_eq!(c.integral().y, int0.y, "heave integral must be held");
        assert_eq!(c.d_hat().y, d0.y);
        assert_eq!(cols(&c)[1], w0[1], "heave weights must be held");
        // The others keep adapting.
        assert_ne!(c.integral().x, int0.x);
        assert_ne!(c.integral().z, int0.z);
        assert_ne!(cols(&c)[0], w0[0]);

        // With freezing off, the saturated channel adapts.
        let mut c =
            Naismc::new(NaismcConfig { freeze_on_saturation: false, ..NaismcConfig::default() }, model()).unwrap();
        inp.saturated = [true; 3];
        c.update(&inp);
        let i1 = c.integral();
        c.update(&inp);
        assert_ne!(c.integral().y, i1.y);
    }

    #[test]
    fn ball_projection_holds_frozen_columns() {
        let cfg = NaismcConfig { w_max: 0.02, sigma: 0.0, gamma: 50.0, ..NaismcConfig::default() };
        let mut c = Naismc::new(cfg, model()).unwrap();
        let mut inp = input([0.2, 0.0, 0.1, 0.0, 0.0, 0.1], [0.5, 0.0, 0.0]);
        for k in 0..100 {
            inp.saturated = [k % 3 == 0, false, k % 5 == 0];
            let before = cols(&c);
            let out = c.update(&inp);
            assert!(out.w_norm <= 0.02 * (1.0 + 1e-12), "{}", out.w_norm);
            assert!((out.w_norm - c.weight_norm()).abs() < 1e-12);
            for (ch, sat) in inp.saturated.iter().enumerate() {
                if *sat {
                    assert_eq!(cols(&c)[ch], before[ch]);
                }
            }
        }
        // The bound was active (the test exercised the projection).
        assert!(c.weight_norm() > 0.019);
    }

    /// The AVX2 weight pass (where the machine has it) leaves the same weights and returns the same dot
    /// products as the SSE2 one, to the bit, with and without the leakage's rescaling, for any length.
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    #[test]
    #[allow(clippy::large_stack_arrays)] // The controller's own fixed-capacity columns.
    fn weight_pass_is_the_same_on_every_instruction_set() {
        let Some(v3) = pulp::x86::V3::try_new() else { return };
        let mut w: [[f64; MAX_NODES]; 3] = [[0.0; MAX_NODES]; 3];
        let mut mu = [0.0; MAX_NODES];
        for (j, m) in mu.iter_mut().enumerate() {
            *m = 0.1 + (0.37 * j as f64).sin().abs();
            for (c, col) in w.iter_mut().enumerate() {
                col[j] = (0.11 * (j * (c + 2)) as f64).cos() * 0.3;
            }
        }
        for n in [1, 3, 4, 7, 125, 126, 729] {
            for keep in [[1.0; 3], [0.999, 1.0, 0.97]] {
                let add = [0.013, -0.021, 0.0];
                let (mut a, mut b) = (w, w);
                let da = weight_pass_on(Sse2, &mut a, n, &mu, keep, add);
                let db = v3.vectorize(|| weight_pass_on(v3, &mut b, n, &mu, keep, add));
                assert_eq!(da.map(f64::to_bits), db.map(f64::to_bits), "n = {n}");
                assert!(a.iter().flatten().zip(b.iter().flatten()).all(|(x, y)| x.to_bits() == y.to_bits()), "n = {n}");
                assert!(a != w, "n = {n}: the pass must change the weights");
            }
        }
    }

    /// The update compiled for AVX2 (where the machine has it) gives the bits of the baseline one, over a
    /// recorded-like sequence of inputs that saturates, freezes and projects.
    #[test]
    fn update_is_the_same_on_every_instruction_set() {
        let cfg = NaismcConfig { w_max: 0.05, gamma: 20.0, ..NaismcConfig::default() };
        let (mut a, mut b) = (Naismc::new(cfg.clone(), model()).unwrap(), Naismc::new(cfg, model()).unwrap());
        for k in 0..600 {
            let t = f64::from(k) * 0.05;
            let inp = ControlInput {
                nu: Vector6::new(
                    0.5 + 0.4 * (0.3 * t).sin(),
                    0.02,
                    0.1 * (0.7 * t).cos(),
                    0.0,
                    0.0,
                    0.2 * (0.2 * t).sin(),
                ),
                x_r: Vector3::new(0.6, 0.05 * (0.1 * t).sin(), 0.1),
                x_r_dot: Vector3::new(0.0, 0.005 * (0.1 * t).cos(), 0.0),
                tau_applied: Vector3::new(10.0 * (0.4 * t).sin(), -3.0, 1.0),
                saturated: [k % 7 == 0, k % 11 == 0, false],
                dt: 0.05,
                ..ControlInput::default()
            };
            let (oa, ob) = (a.update(&inp), b.update_on(Sse2, &inp));
            let bits = |o: &ControlOutput| {
                let v = [o.tau, o.d_hat, o.estimate, o.x_hat, o.s, o.e_x];
                (v.map(|x| [x.x, x.y, x.z].map(f64::to_bits)), o.w_norm.to_bits())
            };
            assert_eq!(bits(&oa), bits(&ob), "update {k}");
        }
        assert!(a.w.iter().flatten().zip(b.w.iter().flatten()).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert!(a.weight_norm() > 0.04, "the projection must have been active");
    }

    #[test]
    fn non_finite_input_does_not_panic_and_reset_recovers() {
        let mut c = Naismc::new(NaismcConfig::default(), model()).unwrap();
        let good = input([0.3, 0.0, 0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0]);
        let first = c.update(&good);
        let out = c.update(&input([f64::NAN, 0.0, f64::INFINITY, 0.0, 0.0, 0.0], [0.5, f64::NAN, 0.0]));
        assert!(!out.tau.x.is_finite());
        let nan_dt = ControlInput { dt: f64::NAN, ..good };
        let _ = c.update(&nan_dt);
        c.reset();
        assert_eq!(c.update(&good), first);
    }
}
