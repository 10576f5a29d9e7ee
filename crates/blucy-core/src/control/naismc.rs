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
//! side, and about 1500 flops. For that grid the basis values are formed inside the pass from the three
//! axes' Gaussians and never stored, the weights kept in the order the pass forms them; `Delta_hat`'s
//! sums take the nodes in that order, so they differ from a sum in node order in the last bits.)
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
use super::rbf::{RbfBasis, RbfConfig, MAX_NODES};
use super::vexp::tanh;
use super::{ControlInput, ControlOutput, Controller};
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

/// Four lanes holding the three channels `[u, w, r]` and, in the fourth, a copy of the third (a real
/// value rather than a zero, which an AVX2 build may load with an instruction valgrind 3.19 cannot decode).
type Quad = [f64; 4];

/// The channels of `v` as a [`Quad`].
#[inline]
fn quad3(v: [f64; 3]) -> Quad {
    let [a, b, c] = v;
    [a, b, c, c]
}

/// The three channels of a [`Quad`].
#[inline]
fn vec3(q: Quad) -> Vector3<f64> {
    let [a, b, c, _] = q;
    Vector3::new(a, b, c)
}

/// The NAISMC controller state (fixed capacity: no heap). Every per-channel quantity is a [`Quad`], so
/// that the per-axis work of one update is a sequence of four-lane operations ([`Lanes`]).
#[derive(Clone, Debug)]
pub struct Naismc {
    cfg: NaismcConfig,
    model: DesignModel,
    basis: RbfBasis,
    /// Number of network nodes in use.
    n: usize,
    /// `g = [1/m11, 1/m33, 1/m66]` and its inverse `[m11, m33, m66]`.
    g: Quad,
    g_inv: Quad,
    lambda1: Quad,
    k1: Quad,
    lambda2: Quad,
    k0: Quad,
    /// `K_E`, zero in FEL mode.
    k_e: Quad,
    k_d: Quad,
    inv_eps: Quad,
    /// The projection's upper bounds `d_max` (0: none).
    d_max: Quad,
    /// `f(X)` of eq 22 per channel: the linear and quadratic damping `[d_u, d_w, d_r]`, the masses
    /// `[m11, m33, m66]`, and the Coriolis factors `m22` (surge) and `m11 - m22` (yaw).
    f_lin: Quad,
    f_quad: Quad,
    m22: f64,
    m11_m22: f64,
    /// Network weights `W_hat` (`L x 3`), stored by column (channel) so that eqs 26 and 33 are
    /// contiguous dot products and scaled additions.
    w: [[f64; MAX_NODES]; 3],
    /// The default grid's last node `(4, 4, 4)` of every channel side by side (lanes `u, w, r` and `r`
    /// again), where [`weight_pass_5_on`] keeps it; unused for any other grid.
    w_tail: Quad,
    /// Basis values of the last update (any grid but the default one).
    mu: [f64; MAX_NODES],
    d_hat: Quad,
    int_e: Quad,
    x_hat: Quad,
    int_e0: Quad,
    /// Column scales `s_c` of `W_hat,c = s_c V_c` (`w` holds `V`).
    w_scale: Quad,
    /// Squared column norms of `W_hat`, maintained incrementally (see `network_step`).
    col_norm2: Quad,
    updates_since_resync: u32,
    /// Estimator rate without `g tau`, stored for the next Euler step (see module docs).
    pending: Quad,
    started: bool,
}

impl Naismc {
    /// Builds the controller on the design model; validates both.
    #[allow(clippy::large_stack_arrays)] // Fixed-capacity weights (17 kB) by design: no heap, no_std.
    pub fn new(cfg: NaismcConfig, model: DesignModel) -> Result<Self> {
        cfg.validate()?;
        model.validate()?;
        let basis = RbfBasis::new(&cfg.rbf)?;
        let k_e = if cfg.use_composite { quad3(cfg.k_e) } else { [0.0; 4] };
        let g = model.g();
        let ([dlu, _, dlw, dlr], [dqu, _, dqw, dqr]) = (model.d_lin, model.d_quad);
        Ok(Self {
            n: basis.len(),
            basis,
            g: quad3([g.x, g.y, g.z]),
            g_inv: quad3([model.m11, model.m33, model.m66]),
            lambda1: quad3(cfg.lambda1),
            k1: quad3(cfg.k1),
            lambda2: quad3(cfg.lambda2),
            k0: quad3(cfg.k0),
            k_e,
            k_d: quad3(cfg.k_d),
            inv_eps: quad3(cfg.epsilon.map(|e| 1.0 / e)),
            d_max: quad3(cfg.d_max),
            f_lin: quad3([dlu, dlw, dlr]),
            f_quad: quad3([dqu, dqw, dqr]),
            m22: model.m22,
            m11_m22: model.m11 - model.m22,
            w: [[0.0; MAX_NODES]; 3],
            w_tail: [0.0; 4],
            mu: [0.0; MAX_NODES],
            d_hat: [0.0; 4],
            int_e: [0.0; 4],
            x_hat: [0.0; 4],
            int_e0: [0.0; 4],
            w_scale: [1.0; 4],
            col_norm2: [0.0; 4],
            updates_since_resync: 0,
            pending: [0.0; 4],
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

    /// Column `channel` (0, 1, 2 for `u, w, r`) of the network weights `W_hat`: one weight per node, in
    /// node order (`r` fastest, then `w`, then `u`; empty for a channel beyond 2).
    pub fn weights(&self, channel: usize) -> impl Iterator<Item = f64> + '_ {
        let s = self.w_scale.get(channel).copied().unwrap_or(0.0);
        let col = self.w.get(channel).and_then(|c| c.get(..self.n)).unwrap_or(&[]);
        let (five, tail) = (self.basis.is_five(), self.w_tail.get(channel).copied().unwrap_or(0.0));
        (0..col.len()).map(move |j| {
            let slot = if five { block_slot(j).unwrap_or(j) } else { j };
            s * if five && slot == TAIL_SLOT { tail } else { col.get(slot).copied().unwrap_or(0.0) }
        })
    }

    /// `||W_hat||_F`, computed from the weights (the controller's output carries an incrementally
    /// maintained copy).
    pub fn weight_norm(&self) -> f64 {
        sqrt((0..3).flat_map(|c| self.weights(c)).map(|x| x * x).sum())
    }

    /// The disturbance-observer bounds `D_hat`.
    pub fn d_hat(&self) -> Vector3<f64> {
        vec3(self.d_hat)
    }

    /// The tracking-error integral `∫e`.
    pub fn integral(&self) -> Vector3<f64> {
        vec3(self.int_e)
    }

    /// The estimator state `X_hat` (zero in FEL mode and before the first update).
    pub fn x_hat(&self) -> Vector3<f64> {
        vec3(self.x_hat)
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
        x: [f64; 3],
        (e_x, th_arg): (L::V, L::V),
        active: L::V,
        dt: f64,
    ) -> (L::V, f64, L::V) {
        let c = |x: f64| l.splat(x);
        let gamma = self.cfg.gamma;
        let rate = l.mul(l.mul(e_x, c(dt * gamma)), active);
        let keep = l.sub(c(1.0), l.mul(l.mul(l.mul(active, c(dt)), c(gamma)), c(self.cfg.sigma)));
        // Per channel, the weight step as `V_c <- keep_c V_c + add_c mu` and the scale `s_c` it leaves:
        // frozen channels are left as they are (`keep = 1`, `add = 0`). In an active channel with
        // `s' = keep s >= 1/4`, `s' V' = s' (V + (rate / s') mu) = keep s V + rate mu`; below, the scale is
        // folded back: `V' = keep s V + rate mu`, `s' = 1`.
        let on = l.gt(active, c(0.0));
        let s_old = l.load(self.w_scale);
        let s_new = l.mul(keep, s_old);
        let big = l.le(c(0.25), s_new);
        let (one, zero) = (c(1.0), c(0.0));
        self.w_scale = l.store(l.select(on, l.select(big, s_new, one), s_old));
        let (keep_v, add_v) =
            (l.select(on, l.select(big, one, s_new), one), l.select(on, l.select(big, l.div(rate, s_new), rate), zero));
        let [k0, k1, k2, _] = l.store(keep_v);
        let [a0, a1, a2, _] = l.store(add_v);
        let (keep_c, add_c) = ([k0, k1, k2], [a0, a1, a2]);
        // The default grid's basis is formed inside the pass ([`weight_pass_5_on`]); any other grid's is
        // evaluated into `mu` first.
        // The switching term's tanh is evaluated beside the default grid's exponentials (the two chains
        // overlap ahead of the pass).
        let (dots, mu2, th) = if let Some((nodes, mu2, th)) = self.basis.nodes_5_tanh_on(l, x, th_arg) {
            let tail = &mut self.w_tail;
            (weight_pass_5_on(l, &mut self.w, tail, &nodes, (keep_c, keep_v), (add_c, add_v)), mu2, th)
        } else {
            let th = tanh(l, th_arg);
            let (n, mu2) = self.basis.eval_on(l, x, &mut self.mu);
            let mu = self.mu.get(..n).unwrap_or(&[]);
            let [v0, v1, v2] = weight_pass_on(l, &mut self.w, n, mu, keep_c, add_c);
            (l.load([v0, v1, v2, v2]), mu2, th)
        };
        let delta = l.mul(s_old, dots);
        // Squared column norms by the identity |k W + r mu|^2 = k^2 |W|^2 + 2 k r (W . mu) + r^2 |mu|^2,
        // where W . mu is the column's Delta_hat: no extra pass over the weights. Recomputed exactly
        // every RESYNC updates so that rounding cannot accumulate.
        let n2 = l.load(self.col_norm2);
        let kk = l.mul(l.mul(keep, keep), n2);
        let kr = l.mul(l.mul(l.mul(c(2.0), keep), rate), delta);
        let rr = l.mul(l.mul(rate, rate), c(mu2));
        self.col_norm2 = l.store(l.select(on, l.max(l.add(l.add(kk, kr), rr), zero), n2));
        self.updates_since_resync += 1;
        if self.updates_since_resync >= RESYNC {
            self.resync_norms();
        }
        let norms = |n2: &Quad| -> f64 { n2.iter().take(3).sum() };
        let total = norms(&self.col_norm2);
        let w_max = self.cfg.w_max;
        if w_max > 0.0 && total > w_max * w_max {
            // Ball projection restricted to the active columns: the frozen ones are held, the active ones
            // scaled onto the sphere of radius sqrt(w_max^2 - |W_frozen|^2).
            let act = l.store(active);
            let frozen: f64 = self.col_norm2.iter().zip(act).take(3).map(|(s, a)| if a > 0.0 { 0.0 } else { *s }).sum();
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
        (delta, sqrt(norms(&self.col_norm2)), th)
    }

    /// Recomputes the squared column norms of `W_hat` exactly.
    fn resync_norms(&mut self) {
        let n = self.n;
        let five = self.basis.is_five();
        for ((col, n2), &tail) in self.w.iter().zip(self.col_norm2.iter_mut()).zip(&self.w_tail) {
            let c = col.get(..n).unwrap_or(&[]);
            *n2 = if five {
                // The column in slot order, its last node from `w_tail`.
                let mut full = [0.0; 125];
                full.iter_mut().zip(c).for_each(|(f, v)| *f = *v);
                if let Some(last) = full.get_mut(TAIL_SLOT) {
                    *last = tail;
                }
                dot(&full, &full)
            } else {
                dot(c, c)
            };
        }
        for (n2, s) in self.col_norm2.iter_mut().zip(self.w_scale).take(3) {
            *n2 *= s * s;
        }
        let [_, _, n2_r, last] = &mut self.col_norm2;
        *last = *n2_r;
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
    quad_of::<L, SCALE>(l, l.load(m), x, keep, add, acc);
}

/// [`quad`] with the four basis values `m` in a register.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn quad_of<L: Lanes, const SCALE: bool>(
    l: L,
    m: L::V,
    x: [&mut [f64]; 3],
    keep: [L::V; 3],
    add: [L::V; 3],
    acc: &mut [L::V; 3],
) {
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
    let (mut d0, mut d1, mut d2) = (w0.chunks_exact_mut(16), w1.chunks_exact_mut(16), w2.chunks_exact_mut(16));
    let dm = mu.chunks_exact(16);
    let rest16 = dm.remainder();
    for (((m, x0), x1), x2) in dm.zip(d0.by_ref()).zip(d1.by_ref()).zip(d2.by_ref()) {
        let (m, x0, x1, x2) = (m.split_at(8), x0.split_at_mut(8), x1.split_at_mut(8), x2.split_at_mut(8));
        for (m, x0, x1, x2) in [(m.0, x0.0, x1.0, x2.0), (m.1, x0.1, x1.1, x2.1)] {
            let (m, x0, x1, x2) = (m.split_at(4), x0.split_at_mut(4), x1.split_at_mut(4), x2.split_at_mut(4));
            quad::<L, SCALE>(l, m.0, [x0.0, x1.0, x2.0], kv, av, &mut acc);
            quad::<L, SCALE>(l, m.1, [x0.1, x1.1, x2.1], kv, av, &mut acc);
        }
    }
    let (mut c0, mut c1, mut c2) = (
        d0.into_remainder().chunks_exact_mut(8),
        d1.into_remainder().chunks_exact_mut(8),
        d2.into_remainder().chunks_exact_mut(8),
    );
    let cm = rest16.chunks_exact(8);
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

/// The slot of the default grid's last node `(4, 4, 4)` in [`block_slot`]'s order; [`weight_pass_5_on`]
/// keeps that node's weights in `Naismc::w_tail`, the three channels side by side.
const TAIL_SLOT: usize = 124;

/// Storage slot of node `j` (node order: `r` fastest, then `w`, then `u`) in the weight columns of the
/// default 5 x 5 x 5 grid, laid out in the order [`weight_pass_5_on`] forms the basis: per `u` node `i`
/// a block of 24, the `(w, r)` plane's rows `j < 5` without their last node (`k < 4`, four quads) and
/// then those last nodes of the rows `j < 4` (one quad); after the five blocks the nodes `(i, 4, 4)`,
/// `i < 4`, and last ([`TAIL_SLOT`]) the node `(4, 4, 4)`. `None` past the grid.
fn block_slot(j: usize) -> Option<usize> {
    let (i, p) = (j / 25, j % 25);
    let (jw, k) = (p / 5, p % 5);
    (i < 5).then_some(if k < 4 {
        24 * i + 4 * jw + k
    } else if jw < 4 {
        24 * i + 20 + jw
    } else {
        120 + i
    })
}

/// [`weight_pass_on`] for the default 5 x 5 x 5 grid with the basis formed in the pass, from the
/// per-axis values `nodes` of [`RbfBasis::nodes_5_tanh_on`] (per index `j` the lanes
/// `[G g_u[j], g_w[j], g_r[j], _]`), the weights in the slots of [`block_slot`] (the last one in `tail`,
/// the channels side by side), `keep` and `add` as arrays and as lanes (`u, w, r, r`): the plane's six
/// quads `g_w[j] g_r[..4]` and `g_w[..4] g_r[4]` stay in registers, each block's quads are `g_u[i]` times
/// them, then `g_u[..4] (g_w[4] g_r[4])` and `g_u[4] (g_w[4] g_r[4])`: every `mu_(i,j,k)` the same product
/// `g_u[i] (g_w[j] g_r[k])` as [`RbfBasis::eval`] (so every weight takes the same step), never stored.
/// Returns the lanes `V_c . mu` (`u, w, r, r`): lane `q` of each channel's sum takes the slots
/// `s = q mod 4` below [`TAIL_SLOT`], and the last slot is added after the lanes' sum (the order of
/// [`pass`] over the slots).
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn weight_pass_5_on<L: Lanes>(
    l: L,
    w: &mut [[f64; MAX_NODES]; 3],
    tail: &mut Quad,
    nodes: &[[f64; 4]; 5],
    keep: ([f64; 3], L::V),
    add: ([f64; 3], L::V),
) -> L::V {
    // `keep == [1, 1, 1]` as one lane mask (NaN is not equal, as with the array).
    if l.bits(l.eq(keep.1, l.splat(1.0))) == 0b1111 {
        pass_5::<L, false>(l, w, tail, nodes, keep, add)
    } else {
        pass_5::<L, true>(l, w, tail, nodes, keep, add)
    }
}

/// The body of [`weight_pass_5_on`].
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn pass_5<L: Lanes, const SCALE: bool>(
    l: L,
    [w0, w1, w2]: &mut [[f64; MAX_NODES]; 3],
    tail: &mut Quad,
    nodes: &[[f64; 4]; 5],
    (keep, keep_v): ([f64; 3], L::V),
    (add, add_v): ([f64; 3], L::V),
) -> L::V {
    let (Some(w0), Some(w1), Some(w2)) = (w0.get_mut(..124), w1.get_mut(..124), w2.get_mut(..124)) else {
        return l.splat(0.0);
    };
    let [n0, n1, n2, n3, n4] = nodes;
    let gu4 = l.load([n0[0], n1[0], n2[0], n3[0]]);
    let gw4 = l.load([n0[1], n1[1], n2[1], n3[1]]);
    let gr4 = l.load([n0[2], n1[2], n2[2], n3[2]]);
    let row = |b: f64| l.mul(l.splat(b), gr4);
    let plane = [row(n0[1]), row(n1[1]), row(n2[1]), row(n3[1]), row(n4[1]), l.mul(gw4, l.splat(n4[2]))];
    let p44 = n4[1] * n4[2];
    let (kv, av) = (keep.map(|k| l.splat(k)), add.map(|a| l.splat(a)));
    let mut acc = [l.splat(0.0); 3];
    let (b0, t0) = w0.split_at_mut(120);
    let (b1, t1) = w1.split_at_mut(120);
    let (b2, t2) = w2.split_at_mut(120);
    let blocks = b0.chunks_exact_mut(24).zip(b1.chunks_exact_mut(24)).zip(b2.chunks_exact_mut(24));
    for (node, ((x0, x1), x2)) in nodes.iter().zip(blocks) {
        let a = l.splat(node[0]);
        let quads = x0.chunks_exact_mut(4).zip(x1.chunks_exact_mut(4)).zip(x2.chunks_exact_mut(4));
        for (p, ((q0, q1), q2)) in plane.iter().zip(quads) {
            quad_of::<L, SCALE>(l, l.mul(a, *p), [q0, q1, q2], kv, av, &mut acc);
        }
    }
    quad_of::<L, SCALE>(l, l.mul(gu4, l.splat(p44)), [t0, t1, t2], kv, av, &mut acc);
    // The last node, every channel at once: `0 + V mu` (the scalar remainder's sum) and its step.
    let m = l.splat(n4[0] * p44);
    let old = l.load(*tail);
    let last = l.add(l.splat(0.0), l.mul(old, m));
    *tail = l.store(if SCALE { l.add(l.mul(old, keep_v), l.mul(add_v, m)) } else { l.add(old, l.mul(add_v, m)) });
    let sum = |a: L::V| {
        let [p0, p1, p2, p3] = l.store(a);
        (p0 + p1) + (p2 + p3)
    };
    let [s0, s1, s2] = acc.map(sum);
    l.add(l.load([s0, s1, s2, s2]), last)
}

impl Naismc {
    /// One update ([`Controller::update`]) on the lanes `l`: the three channels side by side, the same
    /// operations in the same order per channel as the equations read (module docs).
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    fn update_on<L: Lanes>(&mut self, l: L, input: &ControlInput) -> ControlOutput {
        let (add, sub, mul) = (|a, b| l.add(a, b), |a, b| l.sub(a, b), |a, b| l.mul(a, b));
        let c = |x: f64| l.splat(x);
        let v = |q: Quad| l.load(q);
        let v3 = |a: &Vector3<f64>| l.load([a.x, a.y, a.z, a.z]);
        let dt = c(input.dt);
        let nu = &input.nu;
        let (u, w, r) = (nu.x, nu.z, nu.b);
        let x = l.load([u, w, r, r]);
        let composite = self.cfg.use_composite;
        let freeze = self.cfg.freeze_on_saturation;
        let active = v(quad3(input.saturated.map(|s| if freeze && s { 0.0 } else { 1.0 })));

        // 1. State estimator (eq 30), explicit Euler over the interval just ended, with the applied force.
        let x_hat = if self.started {
            add(v(self.x_hat), mul(add(v(self.pending), mul(v(self.g), v3(&input.tau_applied))), dt))
        } else {
            x
        };
        if composite {
            self.x_hat = l.store(x_hat);
        }

        // 2. Surfaces. Tracking: e = X - X_r, S = e + lambda1 ∫e (eq 24), integral held when frozen.
        let e = sub(x, v3(&input.x_r));
        let int_e = add(v(self.int_e), mul(mul(e, dt), active));
        self.int_e = l.store(int_e);
        let s = add(e, mul(v(self.lambda1), int_e));
        // Estimator: e0 = X_hat - X, S0 = e0 + lambda2 ∫e0 (eq 29); zero without the estimator (FEL).
        let (e0, s0) = if composite {
            let e0 = sub(x_hat, x);
            let int_e0 = add(v(self.int_e0), mul(e0, dt));
            self.int_e0 = l.store(int_e0);
            (e0, add(e0, mul(v(self.lambda2), int_e0)))
        } else {
            (c(0.0), c(0.0))
        };
        // Composite error E_x = S - K_E S0 (eq 28).
        let e_x = sub(s, mul(v(self.k_e), s0));

        // The switching term's three tanh (paper §4.2), evaluated with the network's basis when it runs.
        let th_arg = mul(e_x, v(self.inv_eps));

        // 3. Network Delta_hat = W_hat^T mu(X) (eq 26) with the current weights; the same pass takes the
        // learning step of eq 33 (it needs E_x only, so the order within the update is unchanged).
        let (delta_hat, w_norm, th) = if self.cfg.use_network {
            self.network_step(l, [u, w, r], (e_x, th_arg), active, input.dt)
        } else {
            (c(0.0), 0.0, tanh(l, th_arg))
        };
        // Smoothed switching term D_hat ⊙ tanh(E_x / epsilon) (paper §4.2 replaces sgn).
        let d_hat = v(self.d_hat);
        let switching = mul(d_hat, th);
        // f(X) of eq 22: (Coriolis - d(X) X) / m, with d(X) = d_lin + d_quad |X|; heave has no Coriolis
        // term (-0, so that `-0 - d w` is `(-d) w` to the bit).
        let damping = add(v(self.f_lin), mul(v(self.f_quad), l.abs(x)));
        let (f_u, f_r) = (self.m22 * nu.y * r, self.m11_m22 * u * nu.y);
        let fx = l.div(sub(l.load([f_u, -0.0, f_r, f_r]), mul(damping, x)), v(self.g_inv));
        let estimate = add(delta_hat, switching);

        // Control law (eq 27), with X_r_dot where the paper prints X_d_dot.
        let accel = sub(sub(sub(sub(v3(&input.x_r_dot), mul(v(self.lambda1), e)), fx), estimate), mul(v(self.k1), s));
        let tau = mul(v(self.g_inv), accel);

        // 4. Estimator rate without g tau (eq 30), used at the next update with the applied force.
        if composite {
            self.pending = l.store(sub(sub(add(fx, estimate), mul(v(self.k0), s0)), mul(v(self.lambda2), e0)));
        }

        // Learning (eqs 33, 34 with the boundedness measures of docs/deviations.md), explicit Euler.
        if self.cfg.use_observer {
            let d = add(d_hat, mul(mul(mul(v(self.k_d), l.abs(e_x)), active), dt));
            // Projection onto [0, d_max] (eq 34 alone never decreases D_hat; the lower clamp is inert);
            // `min` and `max` give the bound for NaN, as `f64::min` and `f64::max` do.
            let d_max = v(self.d_max);
            let capped = l.select(l.gt(d_max, c(0.0)), l.min(d, d_max), d);
            self.d_hat = l.store(l.max(capped, c(0.0)));
        }
        self.started = true;

        let out = |q: L::V| vec3(l.store(q));
        ControlOutput {
            tau: out(tau),
            w_norm,
            d_hat: vec3(self.d_hat),
            estimate: out(estimate),
            x_hat: vec3(self.x_hat),
            s: out(s),
            e_x: out(e_x),
        }
    }
}

impl Naismc {
    /// [`Naismc::update_on`] on the baseline lanes. Where the update dispatches to AVX2 it is kept out of
    /// line, so that the dispatching function is a test and a jump rather than the frame of a whole
    /// update.
    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(never))]
    fn update_baseline(&mut self, input: &ControlInput, out: &mut ControlOutput) {
        *out = self.update_on(Sse2, input);
    }
}

impl Controller for Naismc {
    /// One update (module docs). On x86-64 with AVX2 (detected at run time, with `std`; `pulp`'s dispatch)
    /// the whole update is compiled for it: the same operations in the same order (no fused
    /// multiply-add), so the same results to the bit as on the baseline instruction set (tested).
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let mut out = ControlOutput::default();
        self.update_into(input, &mut out);
        out
    }

    /// [`Naismc::update`] with the output written straight into `out` by the dispatched update (a
    /// returned output would be built on its stack and copied out).
    fn update_into(&mut self, input: &ControlInput, out: &mut ControlOutput) {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if let Some(simd) = pulp::x86::V3::try_new() {
            // Moving the references out makes the closure `FnOnce` only, so that its body is the
            // `call_once` the dispatch inlines (an `FnMut` closure's `call_once` is a shim that the
            // optimiser may keep out of line, outside the AVX2 context).
            return simd.vectorize(
                #[inline(always)]
                move || {
                    let (this, out) = (self, out);
                    *out = this.update_on(simd, input);
                },
            );
        }
        self.update_baseline(input, out);
    }

    fn reset(&mut self) {
        self.w.iter_mut().flatten().for_each(|x| *x = 0.0);
        self.w_tail = [0.0; 4];
        self.mu.iter_mut().for_each(|m| *m = 0.0);
        self.d_hat = [0.0; 4];
        self.int_e = [0.0; 4];
        self.x_hat = [0.0; 4];
        self.int_e0 = [0.0; 4];
        self.pending = [0.0; 4];
        self.w_scale = [1.0; 4];
        self.col_norm2 = [0.0; 4];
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
    use super::super::vexp::exp;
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
        c.d_hat = quad3([0.03, 0.01, 0.04]);
        c.int_e = quad3([0.1, -0.05, 0.02]);
        c.int_e0 = quad3([-0.01, 0.02, 0.005]);
        c.x_hat = quad3([0.55, 0.04, 0.08]);
        c.pending = quad3([0.02, -0.01, 0.03]);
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
        let mut mu = [0.0; MAX_NODES];
        let n = c.basis.eval(&[0.3, 0.0, 0.0], &mut mu);
        let mu_sum: f64 = mu.iter().take(n).sum();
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
            assert_eq!(c.int_e0, [0.0; 4]);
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

    /// The pass equals four scalar partial sums (node `j` in sum `j mod 4`, the nodes past the last
    /// multiple of four one by one in a fifth) and the scalar weight step, to the bit, for every length
    /// up to the capacity's last nodes.
    #[test]
    #[allow(clippy::large_stack_arrays)] // The controller's own fixed-capacity columns.
    fn weight_pass_equals_the_scalar_sums() {
        let mut w: Box<[[f64; MAX_NODES]; 3]> = Box::new([[0.0; MAX_NODES]; 3]);
        for (c, col) in w.iter_mut().enumerate() {
            for (j, v) in col.iter_mut().enumerate() {
                *v = (0.11 * (j * (c + 2)) as f64).cos() * 0.3;
            }
        }
        let lengths = (1..=13).chain([75, 124, 125, 126, 127, 725, 726, 727, 728, 729]);
        for n in lengths {
            let mut mu = Box::new([0.0; MAX_NODES]);
            for (j, m) in mu.iter_mut().enumerate().take(n) {
                *m = 0.1 + (0.37 * j as f64).sin().abs();
            }
            for keep in [[1.0; 3], [0.999, 1.0, 0.97]] {
                let add = [0.013, -0.021, 0.0];
                let mut lanes = w.clone();
                let got = weight_pass_on(Sse2, &mut lanes, n, &mu[..], keep, add);
                let plain = keep == [1.0; 3];
                for c in 0..3 {
                    let (mut part, mut tail) = ([0.0; 4], 0.0);
                    for j in 0..n {
                        let (old, m) = (w[c][j], mu[j]);
                        if j < n / 4 * 4 {
                            part[j % 4] += old * m;
                        } else {
                            tail += old * m;
                        }
                        let new = if plain { old + add[c] * m } else { old * keep[c] + add[c] * m };
                        assert_eq!(lanes[c][j].to_bits(), new.to_bits(), "n = {n}, channel {c}, node {j}");
                    }
                    let want = (part[0] + part[1]) + (part[2] + part[3]) + tail;
                    assert_eq!(got[c].to_bits(), want.to_bits(), "n = {n}, channel {c}");
                }
            }
        }
    }

    /// The update compiled for AVX2 (where the machine has it) gives the bits of the baseline one, over a
    /// recorded-like sequence of inputs that saturates, freezes and projects; so does the update written
    /// over the previous output (`update_into`).
    #[test]
    fn update_is_the_same_on_every_instruction_set() {
        let cfg = NaismcConfig { w_max: 0.05, gamma: 20.0, ..NaismcConfig::default() };
        let (mut a, mut b) = (Naismc::new(cfg.clone(), model()).unwrap(), Naismc::new(cfg, model()).unwrap());
        // A third one writes each output over the previous (`update_into`), starting from NaNs.
        let mut c = a.clone();
        let nan = Vector3::repeat(f64::NAN);
        let mut oc =
            ControlOutput { tau: nan, w_norm: f64::NAN, d_hat: nan, estimate: nan, x_hat: nan, s: nan, e_x: nan };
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
            c.update_into(&inp, &mut oc);
            assert_eq!(bits(&oc), bits(&oa), "update_into {k}");
        }
        assert!(a.w.iter().flatten().zip(b.w.iter().flatten()).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_eq!(a.w_tail.map(f64::to_bits), b.w_tail.map(f64::to_bits));
        assert!(a.weight_norm() > 0.04, "the projection must have been active");
    }

    /// A plain scalar transcription of eqs 24-34 in the update order of the module docs, channel by
    /// channel, with the network's pass as four partial sums over the nodes in the controller's storage
    /// order (the node in slot `s` in sum `s mod 4`, the slots past the last multiple of four in a
    /// fifth; for the default grid the slots of [`block_slot`], otherwise node order) and the same
    /// kernels for `exp` and `tanh`.
    struct Reference {
        cfg: NaismcConfig,
        model: DesignModel,
        basis: RbfBasis,
        /// The node in each storage slot.
        order: Vec<usize>,
        w: Vec<[f64; 3]>,
        mu: Box<[f64; MAX_NODES]>,
        w_scale: [f64; 3],
        col_norm2: [f64; 3],
        since_resync: u32,
        d_hat: [f64; 3],
        int_e: [f64; 3],
        x_hat: [f64; 3],
        int_e0: [f64; 3],
        pending: [f64; 3],
        started: bool,
    }

    impl Reference {
        fn new(cfg: &NaismcConfig) -> Self {
            let basis = RbfBasis::new(&cfg.rbf).unwrap();
            let mut order: Vec<usize> = (0..basis.len()).collect();
            if basis.is_five() {
                for j in 0..basis.len() {
                    order[block_slot(j).unwrap()] = j;
                }
            }
            Self {
                order,
                cfg: cfg.clone(),
                model: model(),
                w: vec![[0.0; 3]; basis.len()],
                basis,
                mu: Box::new([0.0; MAX_NODES]),
                w_scale: [1.0; 3],
                col_norm2: [0.0; 3],
                since_resync: 0,
                d_hat: [0.0; 3],
                int_e: [0.0; 3],
                x_hat: [0.0; 3],
                int_e0: [0.0; 3],
                pending: [0.0; 3],
                started: false,
            }
        }

        /// `(Delta_hat, ||W_hat||_F)` and the weight step of eq 33 with its modifications.
        #[allow(clippy::needless_range_loop)] // Channel by channel, as the equations read.
        fn network(&mut self, x: [f64; 3], e_x: [f64; 3], act: [f64; 3], dt: f64) -> ([f64; 3], f64) {
            let args = self.basis.exp_args(&x);
            let exps = Sse2.store(exp(Sse2, Sse2.load(args.args)));
            let (n, mu2) = self.basis.eval_exp(&args, exps, &mut self.mu);
            let (gamma, sigma) = (self.cfg.gamma, self.cfg.sigma);
            let (mut keep_v, mut add_v, s_old) = ([1.0; 3], [0.0; 3], self.w_scale);
            let (mut rate, mut keep) = ([0.0; 3], [0.0; 3]);
            for c in 0..3 {
                rate[c] = e_x[c] * (dt * gamma) * act[c];
                keep[c] = 1.0 - act[c] * dt * gamma * sigma;
                if act[c] > 0.0 {
                    let s_new = keep[c] * s_old[c];
                    if s_new >= 0.25 {
                        self.w_scale[c] = s_new;
                        add_v[c] = rate[c] / s_new;
                    } else {
                        self.w_scale[c] = 1.0;
                        keep_v[c] = s_new;
                        add_v[c] = rate[c];
                    }
                }
            }
            let plain = keep_v == [1.0; 3];
            let quads = n / 4 * 4;
            let mut delta = [0.0; 3];
            for c in 0..3 {
                let (mut part, mut tail) = ([0.0; 4], 0.0);
                for (slot, &j) in self.order.iter().enumerate().take(n) {
                    let (old, m) = (self.w[j][c], self.mu[j]);
                    if slot < quads {
                        part[slot % 4] += old * m;
                    } else {
                        tail += old * m;
                    }
                    self.w[j][c] = if plain { old + add_v[c] * m } else { old * keep_v[c] + add_v[c] * m };
                }
                delta[c] = s_old[c] * ((part[0] + part[1]) + (part[2] + part[3]) + tail);
                if act[c] > 0.0 {
                    let (k, r) = (keep[c], rate[c]);
                    self.col_norm2[c] = (k * k * self.col_norm2[c] + 2.0 * k * r * delta[c] + r * r * mu2).max(0.0);
                }
            }
            self.since_resync += 1;
            if self.since_resync >= RESYNC {
                for c in 0..3 {
                    let col: Vec<f64> = self.order.iter().map(|&j| self.w[j][c]).collect();
                    self.col_norm2[c] = dot(&col, &col) * (self.w_scale[c] * self.w_scale[c]);
                }
                self.since_resync = 0;
            }
            let total: f64 = self.col_norm2.iter().sum();
            let w_max = self.cfg.w_max;
            if w_max > 0.0 && total > w_max * w_max {
                let frozen: f64 = (0..3).map(|c| if act[c] > 0.0 { 0.0 } else { self.col_norm2[c] }).sum();
                let room = (w_max * w_max - frozen).max(0.0);
                let scale = if total - frozen > 0.0 { (room / (total - frozen)).sqrt() } else { 1.0 };
                for c in 0..3 {
                    if act[c] > 0.0 {
                        self.w_scale[c] *= scale;
                        self.col_norm2[c] *= scale * scale;
                    }
                }
            }
            (delta, self.col_norm2.iter().sum::<f64>().sqrt())
        }

        #[allow(clippy::needless_range_loop)] // Channel by channel, as the equations read.
        fn update(&mut self, input: &ControlInput) -> ControlOutput {
            let (cfg, m, dt, nu) = (self.cfg.clone(), self.model, input.dt, input.nu);
            let (u, v, w, r) = (nu.x, nu.y, nu.z, nu.b);
            let x = [u, w, r];
            let act = input.saturated.map(|s| if cfg.freeze_on_saturation && s { 0.0 } else { 1.0 });
            let (mass, g) = ([m.m11, m.m33, m.m66], m.g());
            let g = [g.x, g.y, g.z];
            let k_e = if cfg.use_composite { cfg.k_e } else { [0.0; 3] };
            let (mut e, mut s, mut e0, mut s0, mut e_x, mut y) =
                ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
            for i in 0..3 {
                if cfg.use_composite {
                    self.x_hat[i] = if self.started {
                        self.x_hat[i] + (self.pending[i] + g[i] * input.tau_applied[i]) * dt
                    } else {
                        x[i]
                    };
                }
                e[i] = x[i] - input.x_r[i];
                self.int_e[i] += e[i] * dt * act[i];
                s[i] = e[i] + cfg.lambda1[i] * self.int_e[i];
                if cfg.use_composite {
                    e0[i] = self.x_hat[i] - x[i];
                    self.int_e0[i] += e0[i] * dt;
                    s0[i] = e0[i] + cfg.lambda2[i] * self.int_e0[i];
                }
                e_x[i] = s[i] - k_e[i] * s0[i];
                y[i] = e_x[i] * (1.0 / cfg.epsilon[i]);
            }
            let [t0, t1, t2, _] = Sse2.store(tanh(Sse2, Sse2.load([y[0], y[1], y[2], y[2]])));
            let th = [t0, t1, t2];
            let (delta, w_norm) = if cfg.use_network { self.network(x, e_x, act, dt) } else { ([0.0; 3], 0.0) };
            let fx = m.f(u, v, w, r);
            let (mut tau, mut estimate) = ([0.0; 3], [0.0; 3]);
            for i in 0..3 {
                estimate[i] = delta[i] + self.d_hat[i] * th[i];
                let accel = input.x_r_dot[i] - cfg.lambda1[i] * e[i] - fx[i] - estimate[i] - cfg.k1[i] * s[i];
                tau[i] = mass[i] * accel;
                if cfg.use_composite {
                    self.pending[i] = fx[i] + estimate[i] - cfg.k0[i] * s0[i] - cfg.lambda2[i] * e0[i];
                }
                if cfg.use_observer {
                    let d = self.d_hat[i] + cfg.k_d[i] * e_x[i].abs() * act[i] * dt;
                    let d_max = cfg.d_max[i];
                    self.d_hat[i] = if d_max > 0.0 { d.min(d_max) } else { d }.max(0.0);
                }
            }
            self.started = true;
            let v3 = |a: [f64; 3]| Vector3::from(a);
            ControlOutput {
                tau: v3(tau),
                w_norm,
                d_hat: v3(self.d_hat),
                estimate: v3(estimate),
                x_hat: v3(self.x_hat),
                s: v3(s),
                e_x: v3(e_x),
            }
        }
    }

    /// The update on the lanes (the baseline instruction set and, where the machine has it, AVX2) equals
    /// the scalar transcription of eqs 24-34 to the bit (NaN where it gives NaN), over long random
    /// sequences that leave and re-enter the grid, saturate and freeze, project onto the ball and onto
    /// `[0, d_max]`, with the composite learning, FEL, the network or the observer off, `d_max = 0`, and
    /// NaN and infinite inputs.
    #[test]
    fn update_equals_the_scalar_equations() {
        use crate::test_util::{unit, xorshift};
        let configs = [
            NaismcConfig::default(),
            NaismcConfig { w_max: 0.05, gamma: 20.0, ..NaismcConfig::default() },
            NaismcConfig { use_composite: false, ..NaismcConfig::default() },
            NaismcConfig { use_network: false, ..NaismcConfig::default() },
            NaismcConfig { use_observer: false, ..NaismcConfig::default() },
            NaismcConfig { sigma: 0.2, gamma: 10.0, ..NaismcConfig::paper_exact() },
            NaismcConfig { d_max: [0.0, 0.05, 0.0], freeze_on_saturation: false, ..NaismcConfig::default() },
            NaismcConfig { rbf: RbfConfig { nodes: [5, 3, 5], ..RbfConfig::default() }, ..NaismcConfig::default() },
        ];
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        let fields = |o: &ControlOutput| {
            let v = [o.tau, o.d_hat, o.estimate, o.x_hat, o.s, o.e_x];
            let mut f: Vec<f64> = v.iter().flat_map(|x| [x.x, x.y, x.z]).collect();
            f.push(o.w_norm);
            f
        };
        for (k, cfg) in configs.iter().enumerate() {
            let mut next = xorshift(0x9e37_79b9_7f4a_7c15 ^ (k as u64 + 1));
            let mut rnd = |lo: f64, hi: f64| lo + (hi - lo) * unit(next());
            let mut reference = Reference::new(cfg);
            let mut lanes = Naismc::new(cfg.clone(), model()).unwrap();
            let mut base = Naismc::new(cfg.clone(), model()).unwrap();
            for step in 0..1500 {
                let mut nu = [rnd(-0.5, 1.8), rnd(-0.2, 0.2), rnd(-0.6, 0.6), 0.0, 0.0, rnd(-0.6, 0.6)];
                let mut x_r = [rnd(0.0, 1.2), rnd(-0.3, 0.3), rnd(-0.3, 0.3)];
                let poison = step % 97 == 13 || step % 211 == 7;
                if step % 97 == 13 {
                    nu[(step / 97) % 6] = [f64::NAN, f64::INFINITY, -f64::INFINITY][step % 3];
                }
                if step % 211 == 7 {
                    x_r[step % 3] = f64::NAN;
                }
                if step % 101 == 50 {
                    nu = [0.0; 6]; // signed zeros through f(X)
                    x_r = [0.0, -0.0, 0.0];
                }
                let inp = ControlInput {
                    nu: Vector6::from(nu),
                    x_r: Vector3::from(x_r),
                    x_r_dot: Vector3::new(rnd(-0.1, 0.1), rnd(-0.1, 0.1), rnd(-0.1, 0.1)),
                    tau_applied: Vector3::new(rnd(-40.0, 40.0), rnd(-40.0, 40.0), rnd(-5.0, 5.0)),
                    saturated: [rnd(0.0, 1.0) < 0.2, rnd(0.0, 1.0) < 0.15, rnd(0.0, 1.0) < 0.3],
                    dt: [0.05, 0.02, 0.1][step % 3],
                    ..ControlInput::default()
                };
                let want = fields(&reference.update(&inp));
                let got = [fields(&lanes.update(&inp)), fields(&base.update_on(Sse2, &inp))];
                for g in got {
                    assert!(
                        want.iter().zip(&g).all(|(a, b)| same(*a, *b)),
                        "config {k}, step {step}: {want:?} vs {g:?}"
                    );
                }
                if step % 50 == 0 {
                    // The weights in node order, whatever the storage.
                    for c in [&lanes, &base] {
                        for ch in 0..3 {
                            let want: Vec<f64> = reference.w.iter().map(|w| reference.w_scale[ch] * w[ch]).collect();
                            let got: Vec<f64> = c.weights(ch).collect();
                            assert!(
                                want.len() == got.len() && want.iter().zip(&got).all(|(a, b)| same(*a, *b)),
                                "config {k}, step {step}, channel {ch}"
                            );
                        }
                    }
                }
                if poison {
                    // After NaN the state stays NaN: start over from the initial state.
                    reference = Reference::new(cfg);
                    lanes.reset();
                    base.reset();
                }
            }
        }
    }

    /// The default grid's storage slots are a permutation of its 125 nodes.
    #[test]
    fn block_slots_are_a_permutation() {
        let mut seen = [false; 125];
        for j in 0..125 {
            let s = block_slot(j).unwrap();
            assert!(!seen[s], "slot {s} twice");
            seen[s] = true;
        }
        assert!(seen.iter().all(|&b| b));
        assert_eq!(block_slot(125), None);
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
