//! Gaussian radial-basis-function network over a regular grid of centres (eq 26).
//!
//! The network approximates the model uncertainty of the actuated velocities `X = [u, w, r]` as
//! `Delta_hat = W_hat^T mu(X)` with Gaussian basis functions
//! `mu_j(X) = exp(-sum_a (X_a - c_ja)^2 / b_a^2)` (eq 26; docs/model.md writes `exp(-|X - c_j|^2 / b_j^2)`;
//! because the three axes have different units and ranges, the width is taken per axis, `b_a` = grid
//! spacing of axis `a` times `width_scale`, which is the diagonal-metric form of the same Gaussian).
//!
//! Because the centres form a tensor grid and the metric is diagonal, every basis function factorises into
//! a product of three one-dimensional Gaussians, `mu_(i,j,k) = g_u[i] g_w[j] g_r[k]`, and along each axis
//! the equally spaced centres let every Gaussian follow from its neighbour's by a recurrence
//! ([`RbfBasis::eval_exp`]): one evaluation costs four exponentials (the product of the three axes' nearest
//! Gaussians and one ratio per axis, evaluated side by side) and one multiplication per node, instead of one
//! exponential per node.

use serde::{Deserialize, Serialize};
use wide::f64x4;

use super::lanes::{Lanes, Sse2};
use super::vexp::{exp as exp4, exp_tanh_g};
use crate::error::{each, finite, positive, Error, Result};
use crate::math::exp;

/// Largest number of grid nodes along one axis.
pub const MAX_NODES_PER_AXIS: usize = 9;
/// Largest number of nodes of the network (`MAX_NODES_PER_AXIS^3`).
pub const MAX_NODES: usize = MAX_NODES_PER_AXIS * MAX_NODES_PER_AXIS * MAX_NODES_PER_AXIS;

/// Grid of the RBF network (TOML table `[controller.naismc.rbf]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RbfConfig {
    /// Number of centres along `u`, `w`, `r` (each in `1..=9`).
    pub nodes: [usize; 3],
    /// Lowest centre along `u` [m/s], `w` [m/s], `r` [rad/s].
    pub lower: [f64; 3],
    /// Highest centre along `u`, `w`, `r` (greater than `lower`).
    pub upper: [f64; 3],
    /// Gaussian width as a multiple of the grid spacing (`b_a = spacing_a * width_scale`; with a single
    /// node on an axis the spacing is taken as `upper - lower`).
    pub width_scale: f64,
}

impl Default for RbfConfig {
    /// docs/vehicle.md: 5x5x5 nodes over `u in [-0.2, 1.4]`, `w in [-0.4, 0.4]`, `r in [-0.4, 0.4]`, widths equal
    /// to the spacing.
    fn default() -> Self {
        Self { nodes: [5, 5, 5], lower: [-0.2, -0.4, -0.4], upper: [1.4, 0.4, 0.4], width_scale: 1.0 }
    }
}

impl RbfConfig {
    /// Checks the node counts (`1..=9` per axis), the bounds (finite, `lower < upper`) and the width.
    pub fn validate(&self) -> Result<()> {
        for (i, &n) in self.nodes.iter().enumerate() {
            if n == 0 {
                return Err(Error::param_at("controller.naismc.rbf.nodes", i, "RBF grid has no nodes"));
            }
            if n > MAX_NODES_PER_AXIS {
                return Err(Error::param_at(
                    "controller.naismc.rbf.nodes",
                    i,
                    "at most 9 RBF nodes per axis are supported",
                ));
            }
        }
        each("controller.naismc.rbf.lower", &self.lower, finite)?;
        each("controller.naismc.rbf.upper", &self.upper, finite)?;
        for (i, (lo, hi)) in self.lower.iter().zip(self.upper.iter()).enumerate() {
            if lo >= hi {
                return Err(Error::param_at(
                    "controller.naismc.rbf.upper",
                    i,
                    "must be greater than controller.naismc.rbf.lower",
                ));
            }
        }
        positive("controller.naismc.rbf.width_scale", self.width_scale)
    }
}

/// One axis of the grid: equally spaced centres, the inverse squared width, and what the recurrence of
/// [`Axis::fill`] needs.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Axis {
    n: usize,
    centres: [f64; MAX_NODES_PER_AXIS],
    inv_b2: f64,
    /// Centre spacing `h` (0 for a single node).
    spacing: f64,
    /// `1 / h` (0 for a single node).
    inv_spacing: f64,
    /// `exp(-2 h^2 / b^2)`: the factor by which the ratio of neighbouring Gaussians changes per node.
    q: f64,
}

impl Axis {
    fn new(n: usize, lo: f64, hi: f64, scale: f64) -> Self {
        let mut centres = [0.0; MAX_NODES_PER_AXIS];
        let spacing = if n > 1 { (hi - lo) / (n - 1) as f64 } else { hi - lo };
        for (k, c) in centres.iter_mut().enumerate().take(n) {
            *c = if n > 1 { lo + spacing * k as f64 } else { 0.5 * (lo + hi) };
        }
        let b = spacing * scale;
        let inv_b2 = 1.0 / (b * b);
        let (h, inv_h) = if n > 1 { (spacing, 1.0 / spacing) } else { (0.0, 0.0) };
        Self { n, centres, inv_b2, spacing: h, inv_spacing: inv_h, q: exp(-2.0 * h * h * inv_b2) }
    }

    /// The node `m` nearest to `x` and the arguments of the two exponentials [`Axis::fill`] needs:
    /// `-(x - c_m)^2 / b^2` (of `g_m`) and `(2 h (x - c_m) - h^2) / b^2` (of the ratio `g_(m+1) / g_m`).
    #[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
    #[inline(always)]
    fn nearest(&self, x: f64) -> (usize, [f64; 2]) {
        let c0 = self.centres[0];
        // Nearest node (the cast saturates: below the grid and NaN give 0).
        let top = i32::try_from(self.n.saturating_sub(1)).unwrap_or(0);
        let m = (((x - c0) * self.inv_spacing + 0.5) as i32).clamp(0, top) as usize;
        let cm = self.centres.get(m).copied().unwrap_or(c0);
        let d = x - cm;
        let h = self.spacing;
        (m, [-d * d * self.inv_b2, (2.0 * h * d - h * h) * self.inv_b2])
    }

    /// The 1-D Gaussians of this axis relative to the nearest node's, `g_k / g_m` with
    /// `g_k = exp(-(x - c_k)^2 / b^2)`, into `out[..n]`, from the nearest node `m` and the ratio
    /// `up = g_(m+1) / g_m` of [`Axis::nearest`].
    ///
    /// The centres are equally spaced (`c_k = c_0 + k h`), so neighbouring Gaussians have the ratio
    /// `g_(k+1) / g_k = exp((2 h (x - c_k) - h^2) / b^2)`, which itself changes by the constant factor
    /// `q = exp(-2 h^2 / b^2)` from one node to the next. Starting at the node `m` nearest to `x` with 1 and
    /// `R = up`, the nodes above follow by `g_(k+1) = g_k R q^(k-m)` and those below by
    /// `g_(k-1) = g_k q^(m-k) / R` (since `g_(m-1) / g_m = q / R`): one exponential and one division per axis
    /// instead of one exponential per node, the same values to a few ulps. Starting at the nearest node
    /// keeps every factor at most `exp(h^2 / b^2)` in the grid, and far outside it the factors only shrink
    /// (to 0), so nothing overflows for finite `x`.
    #[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
    #[inline(always)]
    fn fill(&self, m: usize, up: f64, out: &mut [f64; MAX_NODES_PER_AXIS]) {
        let (below, above) = out.split_at_mut(m);
        let Some((om, above)) = above.split_first_mut() else { return };
        *om = 1.0;
        let (mut g, mut r) = (1.0, up);
        for o in above.iter_mut().take(self.n.saturating_sub(m + 1)) {
            g *= r;
            r *= self.q;
            *o = g;
        }
        let (mut g, mut r) = (1.0, self.q / up);
        for o in below.iter_mut().rev() {
            g *= r;
            r *= self.q;
            *o = g;
        }
    }

    /// [`Axis::fill`] for an axis of exactly `N` nodes, with no loop whose length depends on `m`: both
    /// recurrences are run the `N - 1` steps the farthest node needs, side by side (the same products in
    /// the same order, so the same values), into a window `[.., g_(m-1), 1, g_(m+1), ..]` centred on the
    /// nearest node, from which the `N` nodes are copied (`m + 1` of the steps are not needed and are
    /// discarded). `None` when `m` is not below `N` (never for a validated axis of `N` nodes).
    #[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
    #[inline(always)]
    fn fill_fixed<const N: usize>(&self, m: usize, up: f64) -> Option<[f64; N]> {
        const C: usize = MAX_NODES_PER_AXIS - 1;
        let mut window = [0.0; 2 * MAX_NODES_PER_AXIS - 1];
        let (below, above) = window.split_at_mut(C);
        let (centre, above) = above.split_first_mut()?;
        *centre = 1.0;
        let (mut g_up, mut r_up) = (1.0, up);
        let (mut g_dn, mut r_dn) = (1.0, self.q / up);
        for (a, b) in above.iter_mut().zip(below.iter_mut().rev()).take(N.saturating_sub(1)) {
            g_up *= r_up;
            r_up *= self.q;
            *a = g_up;
            g_dn *= r_dn;
            r_dn *= self.q;
            *b = g_dn;
        }
        let start = C.checked_sub(m)?;
        let nodes = window.get(start..start + N)?;
        <[f64; N]>::try_from(nodes).ok()
    }
}

/// The four exponentials the basis needs at one `X` ([`RbfBasis::exp_args`]): their arguments, and the
/// nearest node of each axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpArgs {
    /// `-sum_a (X_a - c_(m_a) a)^2 / b_a^2` (the nearest node's Gaussian), then per axis the argument of
    /// the ratio of the nearest node's neighbours, `(2 h_a (X_a - c_(m_a) a) - h_a^2) / b_a^2`.
    pub args: [f64; 4],
    nearest: [usize; 3],
}

/// The Gaussian basis `mu(X)` over a grid of centres (eq 26). The weights live with the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RbfBasis {
    axes: [Axis; 3],
    /// The three axes' constants side by side for [`RbfBasis::eval_on`] (lanes `u, w, r, r`), when
    /// every axis has 5 nodes (the default grid).
    five: Option<Lanes5>,
}

/// Per-axis constants of a grid of 5 nodes on every axis, one lane per axis (`u, w, r` and `r` again):
/// the first centre, the spacing `h` and `1 / h`, `1 / b^2` and the recurrence factor `q` of [`Axis`].
#[derive(Clone, Copy, Debug, PartialEq)]
struct Lanes5 {
    c0: [f64; 4],
    h: [f64; 4],
    inv_h: [f64; 4],
    inv_b2: [f64; 4],
    q: [f64; 4],
}

impl RbfBasis {
    /// Builds the grid from a validated configuration.
    pub fn new(cfg: &RbfConfig) -> Result<Self> {
        cfg.validate()?;
        let ([n_u, n_w, n_r], [lo_u, lo_w, lo_r], [up_u, up_w, up_r]) = (cfg.nodes, cfg.lower, cfg.upper);
        let s = cfg.width_scale;
        let axes = [Axis::new(n_u, lo_u, up_u, s), Axis::new(n_w, lo_w, up_w, s), Axis::new(n_r, lo_r, up_r, s)];
        let lanes = |f: fn(&Axis) -> f64| {
            let [a, b, c] = axes.each_ref().map(f);
            [a, b, c, c]
        };
        let five = axes.iter().all(|a| a.n == 5).then(|| Lanes5 {
            c0: lanes(|a| a.centres[0]),
            h: lanes(|a| a.spacing),
            inv_h: lanes(|a| a.inv_spacing),
            inv_b2: lanes(|a| a.inv_b2),
            q: lanes(|a| a.q),
        });
        Ok(Self { axes, five })
    }

    /// Number of nodes `L = n_u n_w n_r`.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.n).product()
    }

    /// Whether the network has no nodes (never, for a validated grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Centre `c_j` of node `j` (node order: `r` fastest, then `w`, then `u`); `None` if out of range.
    pub fn centre(&self, j: usize) -> Option<[f64; 3]> {
        if j >= self.len() {
            return None;
        }
        let [au, aw, ar] = &self.axes;
        let k = j % ar.n;
        let i2 = (j / ar.n) % aw.n;
        let i1 = j / (ar.n * aw.n);
        Some([*au.centres.get(i1)?, *aw.centres.get(i2)?, *ar.centres.get(k)?])
    }

    /// Inverse squared widths `1 / b_a^2` of the three axes.
    pub fn inv_width2(&self) -> [f64; 3] {
        let [au, aw, ar] = &self.axes;
        [au.inv_b2, aw.inv_b2, ar.inv_b2]
    }

    /// Evaluates `mu(X)` (eq 26) into `mu[..len()]` by the per-axis factorisation and returns `len()`.
    /// Entries beyond `len()` are left untouched. Every value lies in `(0, 1]` for finite `X` (it can
    /// underflow to 0 far outside the grid).
    #[inline]
    pub fn eval(&self, x: &[f64; 3], mu: &mut [f64; MAX_NODES]) -> usize {
        self.eval_norm2(x, mu).0
    }

    /// As [`RbfBasis::eval`], and also returns `|mu|^2 = sum_j mu_j^2`, which factorises like the basis:
    /// `(sum g_u^2) (sum g_w^2) (sum g_r^2)`.
    #[inline]
    pub fn eval_norm2(&self, x: &[f64; 3], mu: &mut [f64; MAX_NODES]) -> (usize, f64) {
        let a = self.exp_args(x);
        let e = exp4(Sse2, f64x4::from(a.args)).to_array();
        self.eval_exp(&a, e, mu)
    }

    /// The arguments of the four exponentials of `mu(X)` (one for the product of the three axes' nearest
    /// Gaussians, one per axis for the recurrence of its neighbours), for [`RbfBasis::eval_exp`].
    #[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
    #[inline(always)]
    pub fn exp_args(&self, x: &[f64; 3]) -> ExpArgs {
        let [au, aw, ar] = &self.axes;
        let [xu, xw, xr] = *x;
        let ((mu_, [gu, uu]), (mw, [gw, uw]), (mr, [gr, ur])) = (au.nearest(xu), aw.nearest(xw), ar.nearest(xr));
        ExpArgs { args: [(gu + gw) + gr, uu, uw, ur], nearest: [mu_, mw, mr] }
    }

    /// [`RbfBasis::eval_norm2`] from the exponentials `exps` of the arguments `a` ([`RbfBasis::exp_args`]):
    /// the nearest node's Gaussian `G = g_u,m g_w,m g_r,m` (eq 26 at the nearest centre) scales the
    /// `u` axis's values relative to its nearest node, which the products then carry to every node.
    #[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
    #[inline(always)]
    pub fn eval_exp(&self, a: &ExpArgs, exps: [f64; 4], mu: &mut [f64; MAX_NODES]) -> (usize, f64) {
        self.eval_exp_on(Sse2, a, exps, mu)
    }

    /// [`RbfBasis::eval_exp`] with the default grid's products on the lanes `l` (the same values on
    /// every instruction set).
    #[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
    #[inline(always)]
    pub(crate) fn eval_exp_on<L: Lanes>(
        &self,
        l: L,
        a: &ExpArgs,
        exps: [f64; 4],
        mu: &mut [f64; MAX_NODES],
    ) -> (usize, f64) {
        if self.axes.iter().all(|ax| ax.n == 5) {
            if let Some(r) = self.eval_exp_5(l, a, exps, mu) {
                return r;
            }
        }
        self.eval_exp_general(a, exps, mu)
    }

    /// [`RbfBasis::eval_norm2`] on the lanes `l`: for the default grid (5 nodes on every axis) the three
    /// axes side by side ([`RbfBasis::eval_5_on`]), otherwise [`RbfBasis::exp_args`], the four
    /// exponentials on the lanes and [`RbfBasis::eval_exp_on`]. The same values to the bit either way and
    /// on every instruction set (tested).
    #[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
    #[inline(always)]
    pub(crate) fn eval_on<L: Lanes>(&self, l: L, x: [f64; 3], mu: &mut [f64; MAX_NODES]) -> (usize, f64) {
        if let Some(k) = &self.five {
            if let Some(r) = eval_5_on(l, k, x, mu) {
                return r;
            }
        }
        let a = self.exp_args(&x);
        let e = l.store(exp4(l, l.load(a.args)));
        self.eval_exp_on(l, &a, e, mu)
    }

    /// For the default grid (5 nodes on every axis), the per-axis values the basis is the products of,
    /// without the products: per node index `j` the lanes `[G g_u[j], g_w[j], g_r[j], g_r[j]]`, so that
    /// `mu_(i,j,k)` is `G g_u[i] (g_w[j] g_r[k])` to the bit of [`RbfBasis::eval_on`], and `|mu|^2`.
    /// With them, `tanh(y)` in every lane: the tanh's evaluation beside the basis's exponentials
    /// ([`exp_tanh_g`], `G`'s exponential in the tanh's spare lane, so that the up-ratios' arguments do
    /// not wait for `G`'s sum) so that the dependency chains overlap, the same bits as
    /// [`tanh`](super::vexp::tanh) alone. `None` for any other grid.
    #[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
    #[inline(always)]
    pub(crate) fn nodes_5_tanh_on<L: Lanes>(&self, l: L, x: [f64; 3], y: L::V) -> Option<([[f64; 4]; 5], f64, L::V)> {
        let k = self.five.as_ref()?;
        let mut th = y;
        let (nodes, mu2) = nodes_5_on(l, k, x, |up, g| {
            let (e, t, eg) = exp_tanh_g(l, up, y, g);
            th = t;
            (e, eg)
        });
        Some((nodes, mu2, th))
    }

    /// Whether the grid has 5 nodes on every axis ([`RbfBasis::nodes_5_tanh_on`] gives its values).
    pub(crate) fn is_five(&self) -> bool {
        self.five.is_some()
    }

    /// [`RbfBasis::eval_exp`] for any grid.
    #[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
    #[inline(always)]
    fn eval_exp_general(&self, a: &ExpArgs, exps: [f64; 4], mu: &mut [f64; MAX_NODES]) -> (usize, f64) {
        let mut gu = [0.0; MAX_NODES_PER_AXIS];
        let mut gw = [0.0; MAX_NODES_PER_AXIS];
        let mut gr = [0.0; MAX_NODES_PER_AXIS];
        let [au, aw, ar] = &self.axes;
        let [g, up_u, up_w, up_r] = exps;
        let [m_u, m_w, m_r] = a.nearest;
        au.fill(m_u, up_u, &mut gu);
        aw.fill(m_w, up_w, &mut gw);
        ar.fill(m_r, up_r, &mut gr);
        for v in gu.iter_mut().take(au.n) {
            *v *= g;
        }
        let n = self.len();
        let (gu, gw, gr) =
            (gu.get(..au.n).unwrap_or(&[]), gw.get(..aw.n).unwrap_or(&[]), gr.get(..ar.n).unwrap_or(&[]));
        let mu = mu.get_mut(..n).unwrap_or(&mut []);
        // The default grid's (w, r) plane with its size known to the compiler (unrolled, vectorised); the
        // same products either way.
        if (aw.n, ar.n) == (5, 5) {
            products::<5, 5>(gu, gw, gr, mu);
        } else {
            products::<0, 0>(gu, gw, gr, mu);
        }
        let sq = |g: &[f64], k: usize| g.iter().take(k).map(|v| v * v).sum::<f64>();
        (n, sq(gu, au.n) * sq(gw, aw.n) * sq(gr, ar.n))
    }
}

impl RbfBasis {
    /// [`RbfBasis::eval_exp`] for a grid of 5 nodes on every axis (the default), with every size known
    /// to the compiler ([`Axis::fill_fixed`], [`products_5x5`], unrolled sums of squares): the same
    /// operations on the same values, so the same results to the bit (tested). `None` if an axis's
    /// nearest node is not below 5 or `mu` is too short (never for such a grid).
    #[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
    #[inline(always)]
    fn eval_exp_5<L: Lanes>(
        &self,
        l: L,
        a: &ExpArgs,
        exps: [f64; 4],
        mu: &mut [f64; MAX_NODES],
    ) -> Option<(usize, f64)> {
        let [au, aw, ar] = &self.axes;
        let [g, up_u, up_w, up_r] = exps;
        let [m_u, m_w, m_r] = a.nearest;
        let gu = au.fill_fixed::<5>(m_u, up_u)?.map(|v| v * g);
        let gw = aw.fill_fixed::<5>(m_w, up_w)?;
        let gr = ar.fill_fixed::<5>(m_r, up_r)?;
        let n = 125;
        let mut nodes = [[0.0; 4]; 5];
        for (((node, a), b), c) in nodes.iter_mut().zip(gu).zip(gw).zip(gr) {
            *node = [a, b, c, c];
        }
        products_5x5(l, &nodes, mu.get_mut(..n)?);
        // The sums of squares in node order, as `Iterator::sum` takes them.
        let sq = |g: &[f64; 5]| g.iter().fold(0.0, |acc, v| acc + v * v);
        Some((n, sq(&gu) * sq(&gw) * sq(&gr)))
    }
}

/// [`RbfBasis::eval_exp_5`] with [`RbfBasis::exp_args`] and the exponentials, the three axes side by
/// side on the lanes `l` (lanes `u, w, r, r`): [`Axis::nearest`] with the saturating cast written as a
/// clamp to `[0, 4]` and a floor, the centre `c_m = c_0 + h m` as [`Axis::new`] places it, both
/// recurrences of [`Axis::fill_fixed`] on every axis at once, each node's value picked from them by the
/// nearest node `m`, and the sums of squares in node order: the same operations on the same values, so
/// the same results to the bit (tested). `None` if `mu` is too short (never).
#[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
#[inline(always)]
fn eval_5_on<L: Lanes>(l: L, k: &Lanes5, x: [f64; 3], mu: &mut [f64; MAX_NODES]) -> Option<(usize, f64)> {
    let (nodes, mu2) = nodes_5_on(l, k, x, |up, g| {
        let [uu, uw, ur, _] = l.store(up);
        let [g, up_u, up_w, up_r] = l.store(exp4(l, l.load([g, uu, uw, ur])));
        (l.load([up_u, up_w, up_r, up_r]), g)
    });
    let n = 125;
    products_5x5(l, &nodes, mu.get_mut(..n)?);
    Some((n, mu2))
}

/// The per-axis values of [`eval_5_on`] before the products: per node index `j` the lanes
/// `[G g_u[j], g_w[j], g_r[j], g_r[j]]` (the nearest node's Gaussian `G` scaling the `u` axis), and
/// `|mu|^2` as the product of the three axes' sums of squares.
#[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
#[inline(always)]
fn nodes_5_on<L: Lanes>(
    l: L,
    k: &Lanes5,
    [xu, xw, xr]: [f64; 3],
    exps: impl FnOnce(L::V, f64) -> (L::V, f64),
) -> ([[f64; 4]; 5], f64) {
    let c = |v: f64| l.splat(v);
    let (add, sub, mul) = (|a, b| l.add(a, b), |a, b| l.sub(a, b), |a, b| l.mul(a, b));
    let x = l.load([xu, xw, xr, xr]);
    let (c0, h) = (l.load(k.c0), l.load(k.h));
    // `((x - c_0) / h + 0.5) as i32` clamped to the nodes: NaN and anything below the grid give 0 (the
    // clamp's `max` gives its second operand for NaN), and on `[0, 4]` the truncation is the floor.
    let t = l.min(l.max(add(mul(sub(x, c0), l.load(k.inv_h)), c(0.5)), c(0.0)), c(4.0));
    let m = l.floor_small(t);
    let d = sub(x, add(c0, mul(h, m)));
    let inv_b2 = l.load(k.inv_b2);
    let [gu, gw, gr, _] = l.store(mul(mul(l.neg(d), d), inv_b2));
    // `exps` gives the exponentials of the up-ratios' arguments `[u_u, u_w, u_r, u_r]` (lanes) and of `G`'s.
    let (up, g) = exps(mul(sub(mul(mul(c(2.0), h), d), mul(h, h)), inv_b2), (gu + gw) + gr);
    let q = l.load(k.q);
    // The neighbours' ratios from the nearest node up and down (`1 * r` is `r`).
    let (u1, ru) = (up, mul(up, q));
    let (u2, ru) = (mul(u1, ru), mul(ru, q));
    let (u3, ru) = (mul(u2, ru), mul(ru, q));
    let u4 = mul(u3, ru);
    let rd = l.div(q, up);
    let (d1, rd) = (rd, mul(rd, q));
    let (d2, rd) = (mul(d1, rd), mul(rd, q));
    let (d3, rd) = (mul(d2, rd), mul(rd, q));
    let d4 = mul(d3, rd);
    // Node `k` of an axis is `window[k - m + 4]`.
    let window = [d4, d3, d2, d1, c(1.0), u1, u2, u3, u4];
    let at = [0.0, 1.0, 2.0, 3.0].map(|i| l.eq(m, c(i)));
    let [m0, m1, m2, m3] = at;
    // The nearest node's Gaussian `G` scales the `u` axis (`x * 1 = x` on the others).
    let scale = l.load([g, 1.0, 1.0, 1.0]);
    let mut nodes = [[0.0; 4]; 5];
    let mut sq = c(0.0);
    for (j, node) in nodes.iter_mut().enumerate() {
        let pick = |o: usize| window.get(j + 4 - o).copied().unwrap_or(c(0.0));
        let v = l.select(m0, pick(0), l.select(m1, pick(1), l.select(m2, pick(2), l.select(m3, pick(3), pick(4)))));
        let v = mul(v, scale);
        sq = add(sq, mul(v, v));
        *node = l.store(v);
    }
    let [su, sw, sr, _] = l.store(sq);
    (nodes, su * sw * sr)
}

/// [`products`] of a 5x5x5 grid on the lanes `l`, from the nodes' values `[g_u, g_w, g_r, _]`: each row
/// `g_w[j] g_r[..4]` of the plane as one vector (and `g_w[j] g_r[4]`), then each block `g_u[i] plane` as
/// six vectors and the last node, the same products as the scalar loops.
#[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
#[inline(always)]
fn products_5x5<L: Lanes>(l: L, nodes: &[[f64; 4]; 5], mu: &mut [f64]) {
    let mut plane = [0.0; 25];
    let [n0, n1, n2, n3, n4] = nodes;
    let gr4 = l.load([n0[2], n1[2], n2[2], n3[2]]);
    let r4 = n4[2];
    for (node, row) in nodes.iter().zip(plane.chunks_exact_mut(5)) {
        let b = node[1];
        let (head, last) = row.split_at_mut(4);
        if let Ok(head) = <&mut [f64; 4]>::try_from(head) {
            *head = l.store(l.mul(l.splat(b), gr4));
        }
        if let Some(p) = last.first_mut() {
            *p = b * r4;
        }
    }
    let chunk =
        |c: usize| l.load(plane.get(4 * c..4 * c + 4).and_then(|s| <[f64; 4]>::try_from(s).ok()).unwrap_or([0.0; 4]));
    let quads: [L::V; 6] = core::array::from_fn(chunk);
    let [.., p24] = plane;
    for (node, block) in nodes.iter().zip(mu.chunks_exact_mut(25)) {
        let a = node[0];
        let av = l.splat(a);
        let (head, last) = block.split_at_mut(24);
        for (dst, &q) in head.chunks_exact_mut(4).zip(&quads) {
            if let Ok(dst) = <&mut [f64; 4]>::try_from(dst) {
                *dst = l.store(l.mul(av, q));
            }
        }
        if let Some(m) = last.first_mut() {
            *m = a * p24;
        }
    }
}

/// `mu[i (n_w n_r) + j n_r + k] = g_u[i] (g_w[j] g_r[k])` (node order: `r` fastest, then `w`, then `u`): the
/// `(w, r)` plane once, then `n_u` scaled copies of it. `NW`, `NR` are the plane's sizes when the caller
/// knows them (so that the compiler does too), or 0 for sizes taken from the slices.
#[allow(clippy::inline_always)] // The NAISMC's AVX2 dispatch compiles for it only what is inlined.
#[inline(always)]
fn products<const NW: usize, const NR: usize>(gu: &[f64], gw: &[f64], gr: &[f64], mu: &mut [f64]) {
    let (nw, nr) = if NW * NR > 0 { (NW, NR) } else { (gw.len(), gr.len()) };
    let plane_len = nw * nr;
    let mut plane = [0.0; MAX_NODES_PER_AXIS * MAX_NODES_PER_AXIS];
    for (&b, row) in gw.iter().take(nw).zip(plane.chunks_exact_mut(nr.max(1))) {
        for (p, &c) in row.iter_mut().zip(gr.iter().take(nr)) {
            *p = b * c;
        }
    }
    let plane = plane.get(..plane_len).unwrap_or(&[]);
    for (&a, block) in gu.iter().zip(mu.chunks_exact_mut(plane_len.max(1))) {
        for (m, &p) in block.iter_mut().zip(plane) {
            *m = a * p;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn basis(cfg: &RbfConfig) -> RbfBasis {
        RbfBasis::new(cfg).unwrap()
    }

    #[test]
    fn factorised_equals_direct_gaussian() {
        let cfg = RbfConfig { nodes: [5, 4, 3], ..RbfConfig::default() };
        let b = basis(&cfg);
        assert_eq!(b.len(), 60);
        let inv = b.inv_width2();
        let mut mu = [0.0; MAX_NODES];
        for x in [[0.5, 0.1, -0.2], [-0.3, 0.5, 0.45], [1.0, -0.05, 0.0], [2.0, 0.0, 1.0]] {
            let n = b.eval(&x, &mut mu);
            for (j, &m) in mu.iter().enumerate().take(n) {
                let c = b.centre(j).unwrap();
                let d2: f64 = (0..3).map(|a| (x[a] - c[a]).powi(2) * inv[a]).sum();
                let direct = (-d2).exp();
                // exp(-d2) has condition number d2: both forms are exact to a few ulps of the exponent.
                let tol = 1e-15 * (1.0 + d2) * direct.max(1e-300) + 1e-300;
                assert!((m - direct).abs() <= tol, "node {j}: {m} vs {direct}");
            }
        }
    }

    #[test]
    fn factorised_norm_equals_sum_of_squares() {
        let b = basis(&RbfConfig { nodes: [4, 5, 3], ..RbfConfig::default() });
        let mut mu = [0.0; MAX_NODES];
        for x in [[0.5, 0.1, -0.2], [1.6, -0.5, 0.45]] {
            let (n, norm2) = b.eval_norm2(&x, &mut mu);
            let direct: f64 = mu.iter().take(n).map(|m| m * m).sum();
            assert!((norm2 - direct).abs() <= 1e-13 * direct, "{norm2} vs {direct}");
        }
    }

    #[test]
    fn widths_equal_spacing_and_centres_span_range() {
        let cfg = RbfConfig::default();
        let b = basis(&cfg);
        assert_eq!(b.len(), 125);
        // Spacings 0.4, 0.2, 0.2 -> 1/b^2 = 6.25, 25, 25.
        let inv = b.inv_width2();
        assert!(
            (inv[0] - 6.25).abs() < 1e-12 && (inv[1] - 25.0).abs() < 1e-9 && (inv[2] - 25.0).abs() < 1e-9,
            "{inv:?}"
        );
        assert_eq!(b.centre(0).unwrap(), [-0.2, -0.4, -0.4]);
        let last = b.centre(124).unwrap();
        assert!((last[0] - 1.4).abs() < 1e-12 && (last[1] - 0.4).abs() < 1e-12 && (last[2] - 0.4).abs() < 1e-12);
        assert!(b.centre(125).is_none());
    }

    #[test]
    fn mu_in_unit_interval_and_peaks_at_centre() {
        let b = basis(&RbfConfig::default());
        let mut mu = [0.0; MAX_NODES];
        for x in [[0.1, 0.03, -0.3], [1.3, -0.39, 0.2], [0.0, 0.0, 0.0]] {
            let n = b.eval(&x, &mut mu);
            assert!(mu.iter().take(n).all(|&m| m > 0.0 && m <= 1.0));
        }
        // At a centre, that node is exactly 1 and is the largest.
        let j = 37;
        let c = b.centre(j).unwrap();
        let n = b.eval(&c, &mut mu);
        assert!((mu[j] - 1.0).abs() < 1e-15);
        let argmax = mu.iter().take(n).enumerate().fold(0, |best, (k, &m)| if m > mu[best] { k } else { best });
        assert_eq!(argmax, j);
        // Moving away from the centre decreases the node's activation.
        b.eval(&[c[0] + 0.05, c[1], c[2]], &mut mu);
        assert!(mu[j] < 1.0);
    }

    #[test]
    fn single_node_axis_and_invalid_grids() {
        let cfg = RbfConfig { nodes: [1, 1, 1], ..RbfConfig::default() };
        let b = basis(&cfg);
        assert_eq!(b.len(), 1);
        let c = b.centre(0).unwrap();
        assert!((c[0] - 0.6).abs() < 1e-12 && c[1] == 0.0 && c[2] == 0.0, "{c:?}");

        let cfg = RbfConfig { nodes: [5, 0, 5], ..RbfConfig::default() };
        assert_eq!(
            cfg.validate().unwrap_err(),
            Error::param_at("controller.naismc.rbf.nodes", 1, "RBF grid has no nodes")
        );
        let cfg = RbfConfig { nodes: [10, 5, 5], ..RbfConfig::default() };
        assert_eq!(cfg.validate().unwrap_err().field(), Some("controller.naismc.rbf.nodes"));
        let cfg = RbfConfig { lower: [0.0, 0.5, 0.0], ..RbfConfig::default() };
        assert_eq!(cfg.validate().unwrap_err().field(), Some("controller.naismc.rbf.upper"));
        let cfg = RbfConfig { width_scale: 0.0, ..RbfConfig::default() };
        assert_eq!(cfg.validate().unwrap_err().field(), Some("controller.naismc.rbf.width_scale"));
        let cfg = RbfConfig { lower: [f64::NAN, 0.0, 0.0], ..RbfConfig::default() };
        assert_eq!(cfg.validate().unwrap_err().field(), Some("controller.naismc.rbf.lower"));
    }

    /// The products with the plane's size known to the compiler are those of the general loop, to the bit.
    #[test]
    fn fixed_size_products_equal_the_general_ones() {
        let g = |s: f64| core::array::from_fn::<f64, 5, _>(|k| (s * (k as f64 + 1.0)).sin().abs() + 0.01);
        for n_u in [1, 3, 5, 9] {
            let gu: Vec<f64> = (0..n_u).map(|k| 0.3 + 0.07 * k as f64).collect();
            let (gw, gr) = (g(0.7), g(1.9));
            let (mut fixed, mut general) = ([0.0; MAX_NODES], [0.0; MAX_NODES]);
            let n = n_u * 25;
            products::<5, 5>(&gu, &gw, &gr, &mut fixed[..n]);
            products::<0, 0>(&gu, &gw, &gr, &mut general[..n]);
            assert!(fixed[..n].iter().all(|&m| m > 0.0));
            assert_eq!(fixed.map(f64::to_bits), general.map(f64::to_bits), "n_u = {n_u}");
        }
    }

    /// The default grid's fixed-size evaluation (on the baseline lanes and on AVX2) gives the general one's
    /// values and norm to the bit, inside the grid, at its edges, far outside it and for non-finite input.
    #[test]
    fn fixed_size_grid_equals_the_general_one() {
        let b = basis(&RbfConfig::default());
        let mut xs = vec![
            [f64::NAN, 0.0, 0.1],
            [0.3, f64::INFINITY, -0.2],
            [-1e3, 1e3, 0.0],
            [1.4, 0.4, -0.4],
            [-f64::INFINITY, 0.1, f64::NAN],
            [-0.0, -0.0, -0.0],
            [0.0, -0.3, 0.3],
            [1e300, -1e300, 5e-324],
        ];
        // Every node's centre and the midpoints between neighbours (where the nearest node changes), and
        // the doubles just beside them.
        for j in 0..5 {
            for off in [0.0, 0.5] {
                let at = |lo: f64, h: f64| lo + h * (f64::from(j) + off);
                let p = [at(-0.2, 0.4), at(-0.4, 0.2), at(-0.4, 0.2)];
                for step in [-1.0, 0.0, 1.0] {
                    xs.push(p.map(|v: f64| v + step * v.abs().max(1e-300) * f64::EPSILON));
                }
            }
        }
        for i in 0..2000 {
            let t = f64::from(i) * 0.618_033_988_749_894_9;
            xs.push([-0.6 + 2.4 * t.fract(), -0.7 + 1.4 * (1.7 * t).fract(), -0.7 + 1.4 * (2.3 * t).fract()]);
        }
        for x in xs {
            let a = b.exp_args(&x);
            let e = exp4(Sse2, f64x4::from(a.args)).to_array();
            let (mut fixed, mut general) = ([0.0; MAX_NODES], [0.0; MAX_NODES]);
            let (n, norm2) = b.eval_exp_5(Sse2, &a, e, &mut fixed).unwrap();
            let (n_g, norm2_g) = b.eval_exp_general(&a, e, &mut general);
            // The three axes side by side from `x` alone.
            let mut side = [0.0; MAX_NODES];
            let (n_s, norm2_s) = b.eval_on(Sse2, x, &mut side);
            // The same bits, or NaN in both (which NaN a product of NaNs gives depends on operand order).
            let same = |p: &f64, q: &f64| p.to_bits() == q.to_bits() || (p.is_nan() && q.is_nan());
            assert!(n == n_g && same(&norm2, &norm2_g), "{x:?}");
            assert!(fixed.iter().zip(&general).all(|(p, q)| same(p, q)), "{x:?}");
            assert!(n_s == n_g && same(&norm2_s, &norm2_g), "{x:?}");
            assert!(side.iter().zip(&general).all(|(p, q)| same(p, q)), "{x:?}");
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            if let Some(v3) = pulp::x86::V3::try_new() {
                let mut side = [0.0; MAX_NODES];
                let (n_s, norm2_s) = v3.vectorize(|| b.eval_on(v3, x, &mut side));
                assert!(n_s == n_g && same(&norm2_s, &norm2_g), "{x:?}");
                assert!(side.iter().zip(&general).all(|(p, q)| same(p, q)), "{x:?}");
                let mut lanes = [0.0; MAX_NODES];
                let (n_v, norm2_v) = v3.vectorize(|| b.eval_exp_5(v3, &a, e, &mut lanes)).unwrap();
                assert!(n_v == n_g && same(&norm2_v, &norm2_g), "{x:?}");
                assert!(lanes.iter().zip(&general).all(|(p, q)| same(p, q)), "{x:?}");
            }
        }
    }

    #[test]
    fn max_grid_fits_capacity() {
        let cfg = RbfConfig { nodes: [9, 9, 9], ..RbfConfig::default() };
        let b = basis(&cfg);
        let mut mu = [-1.0; MAX_NODES];
        assert_eq!(b.eval(&[0.3, 0.0, 0.1], &mut mu), MAX_NODES);
        assert!(mu.iter().all(|&m| m > 0.0));
    }
}
