//! Fillet turns: the turn between two consecutive legs as a curve tangent to both, so that the path
//! the guidance follows has a continuous tangent, curvature *and curvature rate* (a thrust-limited vehicle
//! can fly it; the yaw-rate reference ramps smoothly instead of stepping, and so does its derivative,
//! the yaw acceleration the controller feeds forward), and the turn starts before the waypoint.
//!
//! At corner `k` (waypoint `k`, between segment `k - 1` with tangent `psi_in` and segment `k` with
//! tangent `psi_out`), the signed course change is `theta = ssa(psi_out - psi_in)` (positive: a turn to
//! starboard). The turn is made of three pieces:
//!
//! 1. an entry *transition spiral* of length `L_in` whose curvature rises from 0 to `1 / R` along the
//!    sine ramp `kappa(sigma) = (1 / R) (x - sin(2 pi x) / (2 pi))`, `x = sigma / L` (the railway
//!    engineer's sinusoidal transition; a clothoid, `kappa = sigma / (R L)`, has the same mean rate but
//!    its curvature rate steps at both ends, which a yaw loop with a filtered feed-forward derivative
//!    cannot follow without a transient); the tangent turns by
//!    `phi(sigma) = (L / R) (x^2 / 2 + (cos(2 pi x) - 1) / (4 pi^2))`, by `L / (2 R)` over the spiral;
//! 2. a circular arc of radius `R` over the course change that is left, `|theta| - (L_in + L_out) / (2 R)`;
//! 3. the exit spiral of length `L_out`, traversed the other way.
//!
//! Both spirals have the configured length `L`, except on a leg *shared* with the next or previous turn:
//! two turns the same way whose leg between them is too short for both and limits both (the connector of
//! a lawnmower's U-turn). That leg carries no spiral and each turn is scaled to exactly half of it, so the
//! two arcs meet at its midpoint (at the same curvature when the turns are alike) instead of the curvature
//! dipping to zero between them (`shared_leg`).
//!
//! With `L = 0` it is the circular fillet arc (curvature steps from 0 to `1 / R` at the tangent points).
//! When the course change is less than the spirals make, there is no arc: both spirals shrink by the same
//! factor (the mean curvature rate `1 / (R L)` kept) and meet at a curvature above `1 / R`. The *tangent
//! distances* from the waypoint to where the turn leaves the legs are limited to half of each adjacent
//! segment (two turns on one segment never overlap); where the configured turn is longer, the whole turn is
//! scaled down (`R` and `L` by the same factor, a similar curve), which shrinks `R` on short legs.
//!
//! Spiral coordinates: in a spiral's own frame (origin where it leaves its leg, `x` along the leg towards
//! the corner, `y` towards the inside of the turn) the spiral is `x + i y = int_0^sigma exp(i phi(s)) ds`,
//! tabulated once per corner by 4-point Gauss–Legendre quadrature over 32 intervals; between the table's
//! points the position and the tangent angle are quintic Hermite polynomials (value, first and second
//! derivative match at the points: below 1e-9 m and 1e-9 rad), so the per-step projection costs a few
//! polynomial evaluations per Newton step, no quadrature and no trigonometry. The arc's centre `C` is `R` inside each spiral's end, so it lies
//! `c1_y` inside the incoming line and `c2_y` inside the outgoing one; with the waypoint `W` at `(T_in, 0)`
//! of the entry frame, `C = W + alpha t_in + c1_y n_in` with `alpha = (c1_y cos theta - c2_y) / sin theta`,
//! so `T_in = c1_x - alpha` and `T_out = c2_x + alpha cos theta + c1_y sin theta` (`R tan(theta / 2)` each
//! for the circular arc). The corner cut is `|W - C| - R`.
//!
//! The path frame at the vehicle (the curved-path form of the path-tangential frame, Fossen 2021,
//! §12.4): the vehicle's projection on the turn (on the arc from the angle about `C`; on a spiral by
//! Newton's method on `(q - c(sigma)) . t(sigma) = 0`, the exit spiral in its own frame running back from
//! the turn's end), the tangent angle `psi_p` there and the cross-track error `y_e` (positive to starboard
//! of the path direction, as on a straight segment). Their rates follow from the horizontal velocity with
//! the Serret–Frenet relations: `sigma_dot = (p_dot . t) / (1 - kappa y_in)`, `psi_p_dot = +-kappa
//! sigma_dot`, `y_in_dot = p_dot . n`, with `y_in` the offset towards the inside and `n` the inward
//! normal.

use crate::guidance::atan::atan2;
use crate::guidance::path::Path;
use crate::guidance::wrap_angle;
use crate::math::{cos, sin, sqrt, ssa};

/// Course changes smaller than this [rad] get no fillet (the legs are collinear).
pub const MIN_TURN: f64 = 1e-6;

/// Course changes larger than this [rad] get no fillet either: a reversal has no tangent circle of
/// finite tangent length; the guidance turns on the spot there, as without fillets.
pub const MAX_TURN: f64 = core::f64::consts::PI - 1e-3;

/// Newton iterations of the projection on a spiral at most (from the along-track coordinate, or from the
/// previous step's projection moved on at its rate: converged to round-off in one to three on any turn a
/// vehicle flies).
const NEWTON_STEPS: usize = 6;

/// A Newton step on the spiral shorter than this [m] is the last: the error after it is of the order of
/// the step squared times the curvature, below round-off, and the point is moved to it by its Taylor
/// expansion instead of one more evaluation of the table.
const TAYLOR_STEP: f64 = 1e-8;

/// A Newton step shorter than this [m] from a point evaluated on the table moves the point by its Taylor
/// expansion (position to third order, tangent to second: errors below `1e-16` m times the spiral's
/// fourth derivative) for the next step, which is then below [`TAYLOR_STEP`]: the warm start's first step
/// is of order 1e-7 m, so most projections evaluate the table once.
const EXPANSION_STEP: f64 = 1e-5;

/// Where the projections on a turn's spirals were at the previous step and how fast they moved
/// ([`Fillet::locate_warm`]): each spiral's arclength `sigma` [m] (in its own frame) and its rate
/// [m/s], NaN before the first projection on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarmStart {
    entry: (f64, f64),
    exit: (f64, f64),
}

impl Default for WarmStart {
    fn default() -> Self {
        Self { entry: (f64::NAN, f64::NAN), exit: (f64::NAN, f64::NAN) }
    }
}

impl WarmStart {
    /// The start of the next projection on a spiral projected on at `sigma` with rate `rate` `dt` seconds
    /// ago (NaN: none, the along-track coordinate is taken).
    #[inline]
    fn predict((sigma, rate): (f64, f64), dt: f64) -> f64 {
        sigma + rate * dt
    }
}

/// The turn that rounds one corner of a [`Path`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fillet {
    /// Index of the corner's waypoint.
    pub corner: usize,
    /// Horizontal centre `(x, y)` of the arc's circle [m] (with no arc left, the centre of curvature
    /// where the two spirals meet).
    pub center: (f64, f64),
    /// Smallest radius of curvature of the turn [m]: the arc's radius (the configured one, or less on
    /// short legs), or where the spirals meet when there is no arc.
    pub radius: f64,
    /// Signed course change `theta = ssa(psi_out - psi_in)` [rad] (positive: to starboard).
    pub turn: f64,
    /// Tangent distance `T` from the waypoint back along the incoming leg to where the turn starts [m].
    pub tangent_length: f64,
    /// Tangent distance from the waypoint along the outgoing leg to where the turn ends [m] (equal to
    /// `tangent_length` when both spirals are equal).
    pub exit_tangent_length: f64,
    /// Tangent angle of the incoming segment [rad].
    pub psi_in: f64,
    /// Length of the entry spiral [m] (0: the arc starts on the leg).
    pub transition: f64,
    /// Length of the exit spiral [m].
    pub exit_transition: f64,
    /// First tangent point `(x, y)` [m], the origin of the entry frame.
    origin: (f64, f64),
    /// `(cos psi_in, sin psi_in)`, the entry frame's `x` axis.
    dir_in: (f64, f64),
    /// The arc's centre in the entry frame [m].
    center_local: (f64, f64),
    /// Second tangent point in the entry frame, the exit frame's origin.
    exit_origin: (f64, f64),
    /// The outgoing tangent in the entry frame, `(cos |theta|, sin |theta|)`.
    exit_dir: (f64, f64),
    /// `(cos mid, sin mid)` of the tangent angle `mid` at the middle of the arc (entry frame), and the
    /// cosine of half the arc's angle: which piece a point is on, without its angle about the centre.
    mid_dir: (f64, f64),
    cos_arc_half: f64,
    /// The leg before (after) the turn is shared with a neighbouring turn's arc: beyond the arc on that
    /// side the path continues on the same circle, not on the leg.
    shared: (bool, bool),
    /// The entry spiral, in the entry frame.
    entry: Spiral,
    /// The exit spiral, in the exit frame (origin at the second tangent point, `x` back along the
    /// outgoing leg, `y` towards the inside of the turn): traversed backwards it is an entry spiral.
    exit: Spiral,
}

/// The spirals' common shortening factor `lambda` and the smallest radius `R / lambda` of a turn by
/// `abs_turn` with arc radius `radius` and spirals of `l_in`, `l_out` (mean curvature rate `1 / (R L)`:
/// with less course change than the spirals make, both shorten by `lambda < 1` and meet without an arc).
fn spiral_scale(abs_turn: f64, radius: f64, l_in: f64, l_out: f64) -> (f64, f64) {
    let sum = l_in + l_out;
    let lambda = if sum > 0.0 { sqrt(2.0 * radius * abs_turn / sum).min(1.0) } else { 1.0 };
    (lambda, radius / lambda)
}

/// Places the arc of radius `r_min` between the spirals ending at `end_in` and `end_out` (end point and
/// tangent angle in each spiral's frame): the arc's centre in the entry frame and the tangent lengths
/// `(T_in, T_out)` (module documentation).
fn place(abs_turn: f64, r_min: f64, end_in: ((f64, f64), f64), end_out: ((f64, f64), f64)) -> ((f64, f64), f64, f64) {
    // Each spiral's end, and the arc's centre R inside it, in the spiral's own frame.
    let centre = |((x, y), phi): ((f64, f64), f64)| (x - r_min * sin(phi), y + r_min * cos(phi));
    let (c1, c2) = (centre(end_in), centre(end_out));
    // The centre lies c1.y inside the incoming line and c2.y inside the outgoing one. With the waypoint W
    // at the entry frame's (T_in, 0) and the outgoing tangent (cos theta, sin theta):
    // C = W + alpha t_in + c1.y n_in with -alpha sin theta + c1.y cos theta = c2.y.
    let (ct, st) = (cos(abs_turn), sin(abs_turn));
    let alpha = (c1.1 * ct - c2.1) / st;
    (c1, c1.0 - alpha, c2.0 + alpha * ct + c1.1 * st)
}

/// Where the vehicle is with respect to a fillet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArcLocal {
    /// Progress along the turn, its arclength from the first tangent point over its length: 0 there and 1
    /// at the second (outside `[0, 1]` before and after the turn).
    pub fraction: f64,
    /// Tangent angle `psi_p` at the vehicle's projection on the turn [rad].
    pub psi_p: f64,
    /// Cross-track error `y_e` [m], positive to starboard of the path direction.
    pub y_e: f64,
    /// `d psi_p / dt` [rad/s] for the given horizontal velocity.
    pub psi_p_dot: f64,
    /// `d y_e / dt` [m/s] for the given horizontal velocity.
    pub y_e_dot: f64,
    /// Signed curvature of the path at the projection [1/m] (positive: turning to starboard).
    pub curvature: f64,
}

/// Tangent angle and curvature of the entry spiral of length `length` ending at curvature `kappa_end`
/// at arclength `sigma` in `[0, length]` (module documentation).
fn spiral_heading(kappa_end: f64, length: f64, sigma: f64) -> (f64, f64) {
    use core::f64::consts::TAU;
    let x = sigma / length;
    let (s2, c2) = (sin(TAU * x), cos(TAU * x));
    let phi = kappa_end * length * (0.5 * x * x + (c2 - 1.0) / (TAU * TAU));
    (phi, kappa_end * (x - s2 / TAU))
}

/// Intervals of the entry spiral's position table.
const TABLE_INTERVALS: usize = 32;

/// Gauss–Legendre nodes on `[-1, 1]` (positive half) and weights, 4 points: the integral over one table
/// interval (at most `L / 32` long, the tangent turning by at most `pi / 64` over it) to round-off.
const GAUSS4: [(f64, f64); 2] =
    [(0.339_981_043_584_856_3, 0.652_145_154_862_546_1), (0.861_136_311_594_052_6, 0.347_854_845_137_453_9)];

/// 10-point Gauss–Legendre nodes (positive half) and weights (a quarter of a spiral to round-off).
const GAUSS10: [(f64, f64); 5] = [
    (0.148_874_338_981_631_2, 0.295_524_224_714_752_9),
    (0.433_395_394_129_247_2, 0.269_266_719_309_996_3),
    (0.679_409_568_299_024_4, 0.219_086_362_515_982),
    (0.865_063_366_688_984_5, 0.149_451_349_150_580_6),
    (0.973_906_528_517_171_7, 0.066_671_344_308_688_1),
];

/// `int_a^b exp(i phi(s)) ds` along the spiral of length `length` ending at curvature `kappa_end`, by the
/// symmetric Gauss–Legendre rule `rule` (positive nodes and their weights).
fn spiral_integral(kappa_end: f64, length: f64, a: f64, b: f64, rule: &[(f64, f64)]) -> (f64, f64) {
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    let (mut x, mut y) = (0.0, 0.0);
    for &(xi, w) in rule {
        for s in [mid - half * xi, mid + half * xi] {
            let (phi, _) = spiral_heading(kappa_end, length, s);
            x += half * w * cos(phi);
            y += half * w * sin(phi);
        }
    }
    (x, y)
}

/// The entry spiral of one turn: length, end curvature and, per table interval, the quintic Hermite
/// interpolants of its position and tangent angle between `TABLE_INTERVALS + 1` equally spaced
/// arclengths (value, first and second derivative match the spiral's at both ends of the interval: error
/// of order `h^6`, below 1e-9 m and 1e-9 rad on any turn of this module), each held as the coefficients of
/// its polynomial in the offset `t = sigma - sigma_j` from the interval's start, so that a point, its
/// derivatives, its tangent angle and its curvature cost a few Horner steps and no trigonometry. Built once
/// per corner.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Spiral {
    /// Length `L` [m] (0: no spiral).
    length: f64,
    /// Curvature at the end [1/m].
    kappa_end: f64,
    /// The table's interval `h = L / TABLE_INTERVALS` [m] and its inverse.
    step: f64,
    inv_step: f64,
    /// Per interval `j`, the coefficients `b_0 .. b_5` of `x(t)`, then of `y(t)`, then of `phi(t)`
    /// (`sum_k b_k t^k`, spiral's frame).
    coefs: [[f64; 18]; TABLE_INTERVALS],
}

/// A point of a [`Spiral`]: position and its first three derivatives in arclength (the tangent, the
/// curvature vector and its rate).
#[derive(Clone, Copy, Debug)]
struct SpiralPoint {
    p: (f64, f64),
    d1: (f64, f64),
    d2: (f64, f64),
    d3: (f64, f64),
}

impl SpiralPoint {
    /// The point `delta` further along by its Taylor expansion to the order the table's third derivative
    /// gives: position to third order, tangent to second, curvature vector to first (errors of order
    /// `delta^4`, `delta^3` and `delta^2` times the fourth derivative, well below 1e-9 per metre: round-off
    /// for the steps below [`EXPANSION_STEP`] it is taken for).
    #[inline]
    fn moved(&self, delta: f64) -> Self {
        let (d1, d2, d3) = (self.d1, self.d2, self.d3);
        let (h2, h3) = (0.5 * delta, delta / 6.0);
        Self {
            p: (
                self.p.0 + delta * (d1.0 + delta * (0.5 * d2.0 + h3 * d3.0)),
                self.p.1 + delta * (d1.1 + delta * (0.5 * d2.1 + h3 * d3.1)),
            ),
            d1: (d1.0 + delta * (d2.0 + h2 * d3.0), d1.1 + delta * (d2.1 + h2 * d3.1)),
            d2: (d2.0 + delta * d3.0, d2.1 + delta * d3.1),
            d3,
        }
    }
}

/// The quintic Hermite interpolant on `[0, h]` with values `v`, first derivatives `m` and second
/// derivatives `a` at its ends, as its coefficients in `t` (`sum_k b_k t^k`).
fn hermite_coefs(h: f64, v: (f64, f64), m: (f64, f64), a: (f64, f64)) -> [f64; 6] {
    // In u = t / h with the derivatives scaled to u: c_0 .. c_5, then b_k = c_k / h^k.
    let (m0, m1) = (h * m.0, h * m.1);
    let (a0, a1) = (h * h * a.0, h * h * a.1);
    let dv = v.1 - v.0;
    let c = [
        v.0,
        m0,
        0.5 * a0,
        10.0 * dv - 6.0 * m0 - 4.0 * m1 - 1.5 * a0 + 0.5 * a1,
        -15.0 * dv + 8.0 * m0 + 7.0 * m1 + 1.5 * a0 - a1,
        6.0 * dv - 3.0 * m0 - 3.0 * m1 - 0.5 * a0 + 0.5 * a1,
    ];
    let mut b = [0.0; 6];
    let mut scale = 1.0;
    for (bk, ck) in b.iter_mut().zip(c) {
        *bk = ck * scale;
        scale /= h;
    }
    b
}

/// A quintic `sum_k b_k t^k` and its first three derivatives at `t`, by Horner's scheme.
#[inline]
fn quintic3(b: &[f64], t: f64) -> (f64, f64, f64, f64) {
    let &[b0, b1, b2, b3, b4, b5] = b else {
        return (0.0, 0.0, 0.0, 0.0);
    };
    (
        b0 + t * (b1 + t * (b2 + t * (b3 + t * (b4 + t * b5)))),
        b1 + t * (2.0 * b2 + t * (3.0 * b3 + t * (4.0 * b4 + t * (5.0 * b5)))),
        2.0 * b2 + t * (6.0 * b3 + t * (12.0 * b4 + t * (20.0 * b5))),
        6.0 * b3 + t * (24.0 * b4 + t * (60.0 * b5)),
    )
}

impl Spiral {
    /// The spiral of length `length` ending at curvature `kappa_end`; both not positive: none.
    fn new(kappa_end: f64, length: f64) -> Self {
        use core::f64::consts::TAU;
        let h = length / TABLE_INTERVALS as f64;
        let inv_step = if h > 0.0 { 1.0 / h } else { 0.0 };
        if !(kappa_end > 0.0 && length > 0.0) {
            return Self { length, kappa_end, step: h, inv_step, coefs: [[0.0; 18]; TABLE_INTERVALS] };
        }
        // The sine ramp's angle 2 pi sigma / L at the Gauss–Legendre points of an interval is the node's
        // plus one of four fixed offsets: its cosine and sine by the angle-addition formulas.
        let offsets = GAUSS4.map(|(xi, w)| {
            let at = |u: f64| (cos(TAU * u / TABLE_INTERVALS as f64), sin(TAU * u / TABLE_INTERVALS as f64));
            (xi, w, at(0.5 * (1.0 - xi)), at(0.5 * (1.0 + xi)))
        });
        let scale = kappa_end * length;
        // Node j: (x, y, cos phi, sin phi, kappa, phi, kappa') at sigma_j = j h, and (sin, cos) of the ramp's
        // angle there; each node's position is the previous one's plus the interval's integral.
        let node = |j: usize, (x, y): (f64, f64)| {
            let s0 = h * j as f64;
            let u0 = s0 / length;
            let (s2, c2) = (sin(TAU * u0), cos(TAU * u0));
            let phi = scale * (0.5 * u0 * u0 + (c2 - 1.0) / (TAU * TAU));
            let kappa = kappa_end * (u0 - s2 / TAU);
            let rate = kappa_end / length * (1.0 - c2);
            ([x, y, cos(phi), sin(phi), kappa, phi, rate], (s2, c2))
        };
        // int_{s0}^{s0 + h} exp(i phi(s)) ds by Gauss–Legendre (phi of the module documentation).
        let integral = |j: usize, (s2, c2): (f64, f64)| {
            let s0 = h * j as f64;
            let half = 0.5 * h;
            let (mut dx, mut dy) = (0.0, 0.0);
            for &(xi, w, lo, hi) in &offsets {
                for (sg, (co, so)) in [(s0 + half * (1.0 - xi), lo), (s0 + half * (1.0 + xi), hi)] {
                    let ug = sg / length;
                    let cg = c2 * co - s2 * so;
                    let phi_g = scale * (0.5 * ug * ug + (cg - 1.0) / (TAU * TAU));
                    dx += half * w * cos(phi_g);
                    dy += half * w * sin(phi_g);
                }
            }
            (dx, dy)
        };
        let (mut a, mut ramp) = node(0, (0.0, 0.0));
        let coefs = core::array::from_fn(|j| {
            let (dx, dy) = integral(j, ramp);
            let (b, next_ramp) = node(j + 1, (a[0] + dx, a[1] + dy));
            // p' = t = (cos phi, sin phi), p'' = kappa n = kappa (-sin phi, cos phi); phi' = kappa.
            let xs = hermite_coefs(h, (a[0], b[0]), (a[2], b[2]), (-a[4] * a[3], -b[4] * b[3]));
            let ys = hermite_coefs(h, (a[1], b[1]), (a[3], b[3]), (a[4] * a[2], b[4] * b[2]));
            let ps = hermite_coefs(h, (a[5], b[5]), (a[4], b[4]), (a[6], b[6]));
            (a, ramp) = (b, next_ramp);
            let mut c = [0.0; 18];
            for (dst, src) in c.iter_mut().zip(xs.iter().chain(&ys).chain(&ps)) {
                *dst = *src;
            }
            c
        });
        Self { length, kappa_end, step: h, inv_step, coefs }
    }

    /// Whether there is a spiral at all.
    fn exists(&self) -> bool {
        self.kappa_end > 0.0 && self.length > 0.0
    }

    /// The table interval holding `sigma` (clamped to `[0, L]`) and the offset into it.
    #[inline]
    fn interval(&self, sigma: f64) -> (&[f64; 18], f64) {
        let sigma = sigma.clamp(0.0, self.length);
        let j = ((sigma * self.inv_step) as usize).min(TABLE_INTERVALS - 1);
        let t = sigma - j as f64 * self.step;
        match self.coefs.get(j) {
            Some(c) => (c, t),
            // Unreachable: j < TABLE_INTERVALS.
            None => (&self.coefs[0], 0.0),
        }
    }

    /// The point at arclength `sigma`, clamped to `[0, L]` (callers handle the line before the spiral).
    fn eval(&self, sigma: f64) -> SpiralPoint {
        let (c, t) = self.interval(sigma);
        let (x, x1, x2, x3) = quintic3(&c[0..6], t);
        let (y, y1, y2, y3) = quintic3(&c[6..12], t);
        SpiralPoint { p: (x, y), d1: (x1, y1), d2: (x2, y2), d3: (x3, y3) }
    }

    /// Tangent angle and curvature at arclength `sigma`, clamped to `[0, L]`.
    fn heading(&self, sigma: f64) -> (f64, f64) {
        let (c, t) = self.interval(sigma);
        let &[_, _, _, _, _, _, _, _, _, _, _, _, b0, b1, b2, b3, b4, b5] = c;
        (
            b0 + t * (b1 + t * (b2 + t * (b3 + t * (b4 + t * b5)))),
            b1 + t * (2.0 * b2 + t * (3.0 * b3 + t * (4.0 * b4 + t * (5.0 * b5)))),
        )
    }

    /// Position, tangent angle and curvature at arclength `sigma` (clamped to the spiral's end); before
    /// the spiral (`sigma <= 0`) or without one, the line `(sigma, 0)`.
    fn at(&self, sigma: f64) -> ((f64, f64), f64, f64) {
        if !self.exists() || sigma <= 0.0 {
            return ((sigma, 0.0), 0.0, 0.0);
        }
        let (phi, kappa) = self.heading(sigma);
        (self.eval(sigma).p, phi, kappa)
    }
}

/// Where a point is with respect to a spiral and the line before it: arclength `sigma` from where the
/// spiral leaves its leg (negative before it), tangent angle, curvature, the point's offset towards the
/// inside of the turn, and the unit tangent, all in the spiral's frame.
struct Projection {
    sigma: f64,
    phi: f64,
    kappa: f64,
    y_in: f64,
    tangent: (f64, f64),
}

/// The projection of `q` (the spiral's frame) on the spiral and the line before it (the entry spiral in
/// the entry frame, the exit spiral in the exit frame), Newton's method started at `start` (clamped to the
/// spiral; NaN: at the along-track coordinate).
fn project_on_spiral(spiral: &Spiral, q: (f64, f64), start: f64) -> Projection {
    let length = spiral.length;
    if !spiral.exists() || q.0 <= 0.0 {
        return Projection { sigma: q.0, phi: 0.0, kappa: 0.0, y_in: q.1, tangent: (1.0, 0.0) };
    }
    // Newton on g(sigma) = (q - p) . p' = 0, g' = -|p'|^2 + (q - p) . p'' (the nearest point of the
    // interpolated curve), from the start or the along-track coordinate; clamped to the spiral (the arc
    // and the line continue it with the same tangent). A step from a point of the table shorter than
    // EXPANSION_STEP moves the point by its Taylor expansion instead of evaluating the table again; the
    // step after it is then below round-off.
    let mut sigma = if start.is_nan() { q.0.min(length) } else { start.clamp(0.0, length) };
    let mut at = spiral.eval(sigma);
    let mut fresh = true;
    for _ in 0..NEWTON_STEPS {
        let (dx, dy) = (q.0 - at.p.0, q.1 - at.p.1);
        let g = dx * at.d1.0 + dy * at.d1.1;
        let slope = -(at.d1.0 * at.d1.0 + at.d1.1 * at.d1.1) + dx * at.d2.0 + dy * at.d2.1;
        if slope >= -1e-9 {
            break; // beyond the spiral's centre of curvature: no better projection
        }
        let next = (sigma - g / slope).clamp(0.0, length);
        let step = next - sigma;
        sigma = next;
        if step.abs() < TAYLOR_STEP {
            at = at.moved(step);
            break;
        }
        if fresh && step.abs() < EXPANSION_STEP {
            at = at.moved(step);
            fresh = false;
        } else {
            at = spiral.eval(sigma);
            fresh = true;
        }
    }
    let (phi, kappa) = spiral.heading(sigma);
    let norm = sqrt(at.d1.0 * at.d1.0 + at.d1.1 * at.d1.1);
    let t = (at.d1.0 / norm, at.d1.1 / norm);
    let y_in = -(q.0 - at.p.0) * t.1 + (q.1 - at.p.1) * t.0;
    Projection { sigma, phi, kappa, y_in, tangent: t }
}

/// The end point and tangent angle of a spiral of length `length` ending at curvature `kappa_end`, by
/// Gauss–Legendre quadrature (for deciding a turn's shape and scale before its tables are built).
fn spiral_end(kappa_end: f64, length: f64) -> ((f64, f64), f64) {
    if kappa_end <= 0.0 || length <= 0.0 {
        return ((0.0, 0.0), 0.0);
    }
    // Four pieces of 10-point Gauss–Legendre: within 1e-13 of the table's end on any spiral here.
    let q = 0.25 * length;
    let (mut x, mut y) = (0.0, 0.0);
    for k in 0..4 {
        let (dx, dy) = spiral_integral(kappa_end, length, q * f64::from(k), q * f64::from(k + 1), &GAUSS10);
        x += dx;
        y += dy;
    }
    ((x, y), 0.5 * kappa_end * length)
}

/// Tangent lengths `(T_in, T_out)` of a turn by `abs_turn` with arc radius `radius` and spirals of `l_in`
/// and `l_out` (the geometry of [`Shape::new`] from the spirals' end points alone).
fn tangent_lengths(abs_turn: f64, radius: f64, l_in: f64, l_out: f64) -> (f64, f64) {
    let (lambda, r_min) = spiral_scale(abs_turn, radius, l_in, l_out);
    let end = |l: f64| spiral_end(1.0 / r_min, lambda * l);
    let (_, t_in, t_out) = place(abs_turn, r_min, end(l_in), end(l_out));
    (t_in, t_out)
}

/// The signed course change at waypoint `k` of `path`, and the lengths of its legs in and out, when it
/// gets a fillet turn.
fn corner_of<W: AsRef<[[f64; 3]]>>(path: &Path<W>, k: usize) -> Option<(f64, f64, f64)> {
    let (a, b) = (path.segment(k.checked_sub(1)?)?, path.segment(k)?);
    let t = ssa(b.psi_p - a.psi_p);
    (MIN_TURN..=MAX_TURN).contains(&t.abs()).then_some((t, a.length_xy, b.length_xy))
}

/// Whether segment `k` (from waypoint `k` to `k + 1`) is shared by the fillet turns at both its ends:
/// they turn the same way, and for each of them, without a spiral on this leg and with one on its
/// other leg, this leg is the one that limits the turn (it needs more than half of it, and relatively
/// more than of the other leg). Then both turns are scaled to exactly half of the leg and their arcs
/// meet at its midpoint.
fn shared_leg<W: AsRef<[[f64; 3]]>>(path: &Path<W>, k: usize, radius: f64, transition: f64) -> bool {
    let (Some((t1, in1, leg)), Some((t2, _, out2))) = (corner_of(path, k), corner_of(path, k + 1)) else {
        return false;
    };
    if transition <= 0.0 || t1.signum() != t2.signum() {
        return false;
    }
    // Turn k: spiral on its incoming leg, none on this (its outgoing) one; turn k + 1 the mirror.
    let (other1, here1) = tangent_lengths(t1.abs(), radius, transition, 0.0);
    let (here2, other2) = tangent_lengths(t2.abs(), radius, 0.0, transition);
    let limits = |here: f64, other: f64, other_leg: f64| 0.5 * leg <= here && leg / here <= other_leg / other;
    limits(here1, other1, in1) && limits(here2, other2, out2)
}

impl Fillet {
    /// The fillet of radius `radius` with transition spirals of length `transition` (0: a circular arc) at
    /// waypoint `corner` of `path`, or `None` at the first and last waypoints, where the legs are
    /// collinear or reverse (see [`MIN_TURN`], [`MAX_TURN`]), or when `radius` is not positive or
    /// `transition` negative.
    ///
    /// A leg between two turns in the same direction that is too short for both of them, and the leg that
    /// limits both, carries no spiral: each turn's arc ends at the leg's midpoint, where the two arcs
    /// meet (at the same curvature when the two turns are alike), as in the U-turn at the end of a survey
    /// line. Otherwise a leg that is too short scales the whole turn down (`R` and `L` by the same
    /// factor) to half its length.
    pub fn at<W: AsRef<[[f64; 3]]>>(path: &Path<W>, corner: usize, radius: f64, transition: f64) -> Option<Self> {
        let none = Spiral::new(0.0, 0.0);
        let mut f = Self {
            corner,
            center: (0.0, 0.0),
            radius,
            turn: 0.0,
            tangent_length: 0.0,
            exit_tangent_length: 0.0,
            psi_in: 0.0,
            transition: 0.0,
            exit_transition: 0.0,
            origin: (0.0, 0.0),
            dir_in: (1.0, 0.0),
            center_local: (0.0, 0.0),
            exit_origin: (0.0, 0.0),
            exit_dir: (1.0, 0.0),
            mid_dir: (1.0, 0.0),
            cos_arc_half: 1.0,
            shared: (false, false),
            entry: none,
            exit: none,
        };
        f.rebuild(path, corner, radius, transition).then_some(f)
    }

    /// [`Fillet::at`] written over `self`, its spiral tables built where they are kept instead of copied
    /// there: whether that corner has a fillet (when not, `self` is left in an unspecified state and must
    /// not be used).
    pub(crate) fn rebuild<W: AsRef<[[f64; 3]]>>(
        &mut self,
        path: &Path<W>,
        corner: usize,
        radius: f64,
        transition: f64,
    ) -> bool {
        if corner == 0 || !radius.is_finite() || radius <= 0.0 || !transition.is_finite() || transition < 0.0 {
            return false;
        }
        let (Some(inc), Some(out)) = (path.segment(corner - 1), path.segment(corner)) else {
            return false;
        };
        let turn = ssa(out.psi_p - inc.psi_p);
        let abs_turn = turn.abs();
        if !(MIN_TURN..=MAX_TURN).contains(&abs_turn) {
            return false;
        }
        // Whether the leg between corners `k` and `k + 1` is shared (see above), decided from the path alone
        // so that both turns decide alike.
        let sharing = (shared_leg(path, corner - 1, radius, transition), shared_leg(path, corner, radius, transition));
        let l_in = if sharing.0 { 0.0 } else { transition };
        let l_out = if sharing.1 { 0.0 } else { transition };
        // The configured shape, then scaled down to fit half of each leg.
        // (The scale from the spirals' end points alone, so that the tables are built once.)
        let (t_in, t_out) = tangent_lengths(abs_turn, radius, l_in, l_out);
        let k = (0.5 * inc.length_xy / t_in).min(0.5 * out.length_xy / t_out).min(1.0);
        // The turn's shape: spirals with the mean curvature rate 1 / (R L) (with less course change than
        // they make, both shortened by the same factor, meeting without an arc at a curvature above 1 / R),
        // the arc's centre and the tangent lengths.
        let (radius, l_in, l_out) = (radius * k, l_in * k, l_out * k);
        let (lambda, r_min) = spiral_scale(abs_turn, radius, l_in, l_out);
        let kappa = 1.0 / r_min;
        let spiral = |l: f64| if l > 0.0 { Spiral::new(kappa, lambda * l) } else { Spiral::new(0.0, 0.0) };
        self.entry = spiral(l_in);
        self.exit = spiral(l_out);
        let end_of = |sp: &Spiral| {
            let (end, phi, _) = sp.at(sp.length);
            (end, phi)
        };
        let (c, t_in, t_out) = place(abs_turn, r_min, end_of(&self.entry), end_of(&self.exit));
        let (ct, st) = inc.tangent();
        let side = turn.signum();
        let origin = (inc.end.x - t_in * ct, inc.end.y - t_in * st);
        // Entry frame -> NED: x along (ct, st), y = side * starboard normal (-st, ct).
        let center = (origin.0 + c.0 * ct - side * c.1 * st, origin.1 + c.0 * st + side * c.1 * ct);
        let exit_dir = (cos(abs_turn), sin(abs_turn));
        let (p1, p2) = self.phi_ends();
        let mid = 0.5 * (p1 + abs_turn - p2);
        let arc_half = 0.5 * (abs_turn - p1 - p2).max(0.0);
        self.corner = corner;
        self.center = center;
        self.radius = r_min;
        self.turn = turn;
        self.tangent_length = t_in;
        self.exit_tangent_length = t_out;
        self.psi_in = inc.psi_p;
        self.transition = self.entry.length;
        self.exit_transition = self.exit.length;
        self.origin = origin;
        self.dir_in = (ct, st);
        self.center_local = c;
        self.exit_origin = (t_in + t_out * exit_dir.0, t_out * exit_dir.1);
        self.exit_dir = exit_dir;
        self.mid_dir = (cos(mid), sin(mid));
        self.cos_arc_half = cos(arc_half);
        self.shared = sharing;
        true
    }

    /// Distance from the corner's waypoint to the arc's circle, `|W - C| - R` [m]: the corner cut
    /// (`R (1 / cos(theta / 2) - 1)` for a circular arc; `C_y / cos(theta / 2) - R` with equal spirals).
    pub fn corner_cut(&self) -> f64 {
        let (wx, wy) = (self.tangent_length - self.center_local.0, -self.center_local.1);
        sqrt(wx * wx + wy * wy) - self.radius
    }

    /// Tangent angles at the ends of the entry and exit spirals, `L / (2 R)` [rad] (0 without).
    fn phi_ends(&self) -> (f64, f64) {
        (0.5 * self.entry.kappa_end * self.entry.length, 0.5 * self.exit.kappa_end * self.exit.length)
    }

    /// Length of the turn [m]: the two spirals and the arc, `L_in + L_out + R (|theta| - (L_in + L_out) /
    /// (2 R))`; `R |theta|` for a circular arc.
    pub fn arc_length(&self) -> f64 {
        let (p1, p2) = self.phi_ends();
        self.transition + self.exit_transition + self.radius * (self.turn.abs() - p1 - p2).max(0.0)
    }

    /// The vehicle at horizontal position `(x, y)` moving at `(x_dot, y_dot)` (NED) with respect to the
    /// turn (see the module documentation). At the centre itself (no defined projection) the tangent is
    /// the incoming one.
    pub fn locate(&self, x: f64, y: f64, x_dot: f64, y_dot: f64) -> ArcLocal {
        self.locate_warm(x, y, x_dot, y_dot, &mut WarmStart::default(), 0.0)
    }

    /// [`Fillet::locate`] for a vehicle followed step by step: the projection on a spiral starts where the
    /// previous one, `dt` seconds earlier and kept in `warm`, has moved at its rate (one or two Newton
    /// steps instead of three or four), and `warm` is updated. The same projection to round-off.
    pub fn locate_warm(&self, x: f64, y: f64, x_dot: f64, y_dot: f64, warm: &mut WarmStart, dt: f64) -> ArcLocal {
        let side = self.turn.signum();
        let abs_turn = self.turn.abs();
        let (ci, si) = self.dir_in;
        // NED -> entry frame.
        let (dx, dy) = (x - self.origin.0, y - self.origin.1);
        let q = (dx * ci + dy * si, side * (-dx * si + dy * ci));
        let q_dot = (x_dot * ci + y_dot * si, side * (-x_dot * si + y_dot * ci));
        let (cx, cy) = self.center_local;
        let (p1, p2) = self.phi_ends();
        let total = self.arc_length();
        // Where q is about the centre, from the middle of the arc: with `phi` its angle from there (positive:
        // towards the exit), the radial direction `(sin(mid + phi), -cos(mid + phi))` times the distance
        // `d` has the components `d sin phi` along `(cos mid, sin mid)` and `d cos phi` along `(sin mid,
        // -cos mid)`.
        let (rx, ry) = (q.0 - cx, q.1 - cy);
        let d = sqrt(rx * rx + ry * ry);
        let (cm, sm) = self.mid_dir;
        let ahead = rx * cm + ry * sm;
        let on_arc = rx * sm - ry * cm >= d * self.cos_arc_half;
        // (arclength from the first tangent point, tangent angle, curvature, inward offset, unit tangent
        // (cos, sin) of the tangent angle), entry frame.
        // (Which spiral the projection is on, if one: for the warm start.)
        let mut spiral = None;
        let (s, heading, kappa, y_in, (ct, st)) = if d <= 0.0 {
            (0.0, 0.0, 0.0, 0.0, (1.0, 0.0))
        } else if on_arc || (ahead < 0.0 && self.shared.0) || (ahead > 0.0 && self.shared.1) {
            // On the arc, or on its circle beyond a shared leg's end (the neighbour's arc continues it).
            // The radial direction (sin heading, -cos heading) gives the tangent without trigonometry.
            let mid = 0.5 * (p1 + abs_turn - p2);
            let heading = mid + wrap_angle(atan2(rx, -ry) - mid);
            let s = self.transition + self.radius * (heading - p1);
            (s, heading, 1.0 / self.radius, self.radius - d, (-ry / d, rx / d))
        } else if ahead < 0.0 {
            let e = project_on_spiral(&self.entry, q, WarmStart::predict(warm.entry, dt));
            spiral = Some((false, e.sigma));
            (e.sigma, e.phi, e.kappa, e.y_in, e.tangent)
        } else {
            // The exit frame: x back along the outgoing leg, y towards the inside of the turn.
            let (ex, ey) = (q.0 - self.exit_origin.0, q.1 - self.exit_origin.1);
            let (ox, oy) = self.exit_dir;
            let back = (-(ex * ox + ey * oy), -ex * oy + ey * ox);
            let e = project_on_spiral(&self.exit, back, WarmStart::predict(warm.exit, dt));
            spiral = Some((true, e.sigma));
            // The forward tangent is minus the backward one mapped back: t_b.x t_out - t_b.y n_out.
            let (tx, ty) = e.tangent;
            let t = (tx * ox + ty * oy, tx * oy - ty * ox);
            (total - e.sigma, abs_turn - e.phi, e.kappa, e.y_in, t)
        };
        // Serret–Frenet rates in the entry frame, then back to NED signs.
        let along = q_dot.0 * ct + q_dot.1 * st;
        let y_in_dot = -q_dot.0 * st + q_dot.1 * ct;
        let den = 1.0 - kappa * y_in;
        let heading_dot = if den > 0.0 { kappa * along / den } else { 0.0 };
        // The projection's own rate along the spiral it is on (the exit spiral's arclength runs back).
        match spiral {
            Some((false, sigma)) => warm.entry = (sigma, if den > 0.0 { along / den } else { 0.0 }),
            Some((true, sigma)) => warm.exit = (sigma, if den > 0.0 { -along / den } else { 0.0 }),
            None => {}
        }
        ArcLocal {
            fraction: if total > 0.0 { s / total } else { 0.0 },
            psi_p: wrap_angle(self.psi_in + side * heading),
            y_e: side * y_in,
            psi_p_dot: side * heading_dot,
            y_e_dot: side * y_in_dot,
            curvature: side * kappa,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::tan;
    use core::f64::consts::{FRAC_PI_2, FRAC_PI_4, TAU};

    /// `int_0^sigma exp(i phi(s)) ds` by composite 10-point Gauss–Legendre over 64 pieces: the
    /// reference the table is checked against.
    fn spiral_by_quadrature(kappa_end: f64, length: f64, sigma: f64) -> (f64, f64) {
        let h = sigma / 64.0;
        (0..64)
            .map(|k| spiral_integral(kappa_end, length, h * f64::from(k), h * f64::from(k + 1), &GAUSS10))
            .fold((0.0, 0.0), |(x, y), (dx, dy)| (x + dx, y + dy))
    }

    #[test]
    fn the_spiral_table_interpolates_the_spirals_integral() {
        // Spirals that turn by up to pi/2 (the most a turn's spiral can), short and long: the interpolated
        // points within 1e-9 m of the quadrature, the tangent angle within 1e-9 rad and the curvature
        // within 1e-7 / m of the analytic ones.
        for (kappa_end, length) in [(0.2, 8.0), (1.0 / 3.0, 3.0 * core::f64::consts::PI), (2.0, 0.5), (0.05, 30.0)] {
            let sp = Spiral::new(kappa_end, length);
            for k in 0..=200 {
                let sigma = length * f64::from(k) / 200.0;
                let ((x, y), phi, kappa) = sp.at(sigma);
                let (xr, yr) = spiral_by_quadrature(kappa_end, length, sigma);
                assert!(
                    (x - xr).abs() < 1e-9 && (y - yr).abs() < 1e-9,
                    "{kappa_end} {length} at {sigma}: {x} {y} vs {xr} {yr}"
                );
                let (phir, kappar) = spiral_heading(kappa_end, length, sigma);
                assert!((phi - phir).abs() < 1e-9 && (kappa - kappar).abs() < 1e-7, "{phi} {phir} {kappa} {kappar}");
            }
            // The end: tangent turned by L / (2 R), curvature 1 / R.
            let (_, phi, kappa) = sp.at(length);
            assert!((phi - 0.5 * kappa_end * length).abs() < 1e-12 && (kappa - kappa_end).abs() < 1e-12);
        }
    }

    #[test]
    fn a_fillet_rebuilt_over_another_is_the_one_built_afresh() {
        // A lawnmower's U-turns (shared connectors), an S-bend, a reversal and collinear legs: rebuilding
        // any corner's fillet over any other's gives Fillet::at's, or reports that there is none.
        let p = Path::new(vec![
            [0.0, 0.0, 5.0],
            [50.0, 0.0, 5.0],
            [50.0, 10.0, 5.0],
            [0.0, 10.0, 5.0],
            [0.0, 20.0, 5.0],
            [30.0, 25.0, 6.0],
            [30.0, 35.0, 6.0],
            [0.0, 35.0, 6.0],
            [60.0, 35.0, 6.0],
            [90.0, 35.0, 6.0],
        ])
        .unwrap();
        for (radius, transition) in [(5.0, 8.0), (4.0, 0.0), (3.0, 2.0)] {
            for from in 1..9 {
                for to in 0..11 {
                    let Some(mut f) = Fillet::at(&p, from, radius, transition) else { continue };
                    let fresh = Fillet::at(&p, to, radius, transition);
                    if f.rebuild(&p, to, radius, transition) {
                        assert_eq!(Some(f), fresh, "{from} -> {to}, {radius} {transition}");
                    } else {
                        assert!(fresh.is_none(), "{from} -> {to}");
                    }
                }
            }
        }
    }

    #[test]
    fn projections_from_nearby_starts_agree_to_round_off() {
        // Points on the normals of spirals, inside and outside: the projection started at the foot of the
        // normal and from starts 1e-9 to 1e-4 m away (a warm start's first step is of order 1e-7 m: the
        // Taylor expansions of the table's point) gives the same arclength, angle and offset to
        // round-off, and the foot of the normal within the table's accuracy.
        for (kappa_end, length) in [(0.2, 8.0), (2.0, 0.5), (0.05, 30.0), (1.0 / 3.0, 3.0)] {
            let sp = Spiral::new(kappa_end, length);
            let tol = 1e-13 * length.max(1.0);
            for k in 1..40 {
                let sigma = length * f64::from(k) / 40.0;
                let ((x, y), phi, _) = sp.at(sigma);
                for off in [-0.5, -0.1, 0.0, 0.1, 0.5] {
                    let off = off / kappa_end;
                    let q = (x - off * sin(phi), y + off * cos(phi));
                    let foot = project_on_spiral(&sp, q, sigma);
                    let ctx = format!("{kappa_end} {length} {sigma} {off}: {}", foot.sigma);
                    // (The table's tangent angle is good to 1e-9 rad: the foot of the normal to that times the
                    // offset over 1 - kappa off, at least 0.5 here.)
                    let near = 2e-9 * (1.0 + off.abs());
                    assert!((foot.sigma - sigma).abs() < near && (foot.y_in - off).abs() < near, "{ctx}");
                    for delta in [1e-9, -1e-8, 1e-7, -3e-6, 9e-6, 2e-5, -1e-4] {
                        let p = project_on_spiral(&sp, q, sigma + delta);
                        let ctx = format!("{ctx} from {delta}: {} {} {}", p.sigma, p.phi, p.y_in);
                        assert!((p.sigma - foot.sigma).abs() < tol, "{ctx}");
                        assert!((p.phi - foot.phi).abs() < 1e-13 && (p.y_in - foot.y_in).abs() < tol, "{ctx}");
                        assert!((p.kappa - foot.kappa).abs() < 1e-12, "{ctx}");
                    }
                }
            }
        }
    }

    fn corner(turn_deg: f64) -> Path<Vec<[f64; 3]>> {
        let a = turn_deg.to_radians();
        Path::new(vec![[0.0, 0.0, 5.0], [20.0, 0.0, 5.0], [20.0 + 20.0 * cos(a), 20.0 * sin(a), 5.0]]).unwrap()
    }

    #[test]
    fn tangent_points_centre_and_corner_cut_of_a_right_angle() {
        // A 90° turn to starboard (north, then east) with R = 3: T = 3, centre 3 m east of the first
        // tangent point (17, 0), i.e. at (17, 3); the cut is R (sqrt 2 - 1).
        let f = Fillet::at(&corner(90.0), 1, 3.0, 0.0).unwrap();
        assert!((f.turn - FRAC_PI_2).abs() < 1e-12);
        assert!((f.tangent_length - 3.0).abs() < 1e-12);
        assert!((f.center.0 - 17.0).abs() < 1e-12 && (f.center.1 - 3.0).abs() < 1e-12);
        assert!((f.corner_cut() - 3.0 * (2.0f64.sqrt() - 1.0)).abs() < 1e-12);
        // The waypoint's distance to the centre minus R is the cut.
        let d = sqrt((20.0 - f.center.0).powi(2) + (0.0 - f.center.1).powi(2));
        assert!((d - f.radius - f.corner_cut()).abs() < 1e-12);
        // A port turn mirrors it.
        let g = Fillet::at(&corner(-90.0), 1, 3.0, 0.0).unwrap();
        assert!((g.center.0 - 17.0).abs() < 1e-12 && (g.center.1 + 3.0).abs() < 1e-12);
    }

    #[test]
    fn short_legs_shrink_the_radius() {
        // 20 m legs: T is at most 10 m, so a 45° turn with R = 100 gets R = 10 / tan(22.5°).
        let f = Fillet::at(&corner(45.0), 1, 100.0, 0.0).unwrap();
        assert!((f.tangent_length - 10.0).abs() < 1e-12);
        assert!((f.radius - 10.0 / tan(FRAC_PI_4 / 2.0)).abs() < 1e-9);
    }

    #[test]
    fn no_fillet_at_the_ends_collinear_legs_reversals_or_zero_radius() {
        let p = corner(90.0);
        assert!(Fillet::at(&p, 0, 3.0, 1.0).is_none());
        assert!(Fillet::at(&p, 2, 3.0, 1.0).is_none());
        assert!(Fillet::at(&p, 1, 0.0, 1.0).is_none());
        assert!(Fillet::at(&p, 1, f64::NAN, 1.0).is_none());
        assert!(Fillet::at(&p, 1, 3.0, -1.0).is_none());
        assert!(Fillet::at(&p, 1, 3.0, f64::INFINITY).is_none());
        assert!(Fillet::at(&corner(0.0), 1, 3.0, 1.0).is_none());
        assert!(Fillet::at(&corner(180.0), 1, 3.0, 1.0).is_none());
    }

    #[test]
    fn on_the_arc_the_frame_matches_the_legs_at_both_ends() {
        for turn in [90.0, -90.0, 30.0, -135.0] {
            let p = corner(turn);
            let f = Fillet::at(&p, 1, 4.0, 0.0).unwrap();
            let (inc, out) = (p.segment(0).unwrap(), p.segment(1).unwrap());
            // First tangent point: fraction 0, the incoming tangent, on the path.
            let a = inc.point_at(inc.length_xy - f.tangent_length);
            let la = f.locate(a.x, a.y, 0.0, 0.0);
            assert!(la.fraction.abs() < 1e-9 && la.y_e.abs() < 1e-9, "{turn}: {la:?}");
            assert!(ssa(la.psi_p - inc.psi_p).abs() < 1e-9);
            // Second tangent point: fraction 1, the outgoing tangent.
            let b = out.point_at(f.tangent_length);
            let lb = f.locate(b.x, b.y, 0.0, 0.0);
            assert!((lb.fraction - 1.0).abs() < 1e-9 && lb.y_e.abs() < 1e-9, "{turn}: {lb:?}");
            assert!(ssa(lb.psi_p - out.psi_p).abs() < 1e-9);
            // 1 m to starboard of the arc's midpoint: y_e = +1.
            let mid = f.locate(
                f.center.0 + (20.0 - f.center.0) * f.radius / (f.radius + f.corner_cut()),
                f.center.1 + (0.0 - f.center.1) * f.radius / (f.radius + f.corner_cut()),
                0.0,
                0.0,
            );
            assert!((mid.fraction - 0.5).abs() < 1e-9, "{turn}: {mid:?}");
            let psi = mid.psi_p;
            let (sx, sy) = (-sin(psi), cos(psi)); // starboard normal
            let (mx, my) =
                (f.center.0 + (f.radius) * (-f.turn.signum()) * sx, f.center.1 - f.turn.signum() * f.radius * sy);
            let off = f.locate(mx + sx, my + sy, 0.0, 0.0);
            assert!((off.y_e - 1.0).abs() < 1e-9, "{turn}: {off:?}");
        }
    }

    #[test]
    fn rates_are_the_derivatives_along_the_motion() {
        let f = Fillet::at(&corner(70.0), 1, 5.0, 0.0).unwrap();
        let (x, y, xd, yd) = (18.0, 1.0, 0.4, 0.3);
        let h = 1e-6;
        let a = f.locate(x - xd * h, y - yd * h, xd, yd);
        let b = f.locate(x + xd * h, y + yd * h, xd, yd);
        let m = f.locate(x, y, xd, yd);
        assert!((m.psi_p_dot - ssa(b.psi_p - a.psi_p) / (2.0 * h)).abs() < 1e-6);
        assert!((m.y_e_dot - (b.y_e - a.y_e) / (2.0 * h)).abs() < 1e-6);
        assert!(m.psi_p_dot > 0.0, "moving forward through a starboard turn turns the tangent to starboard");
    }

    /// Curvature profile of a turn with spirals of length `l` ending at curvature `k_end` and length
    /// `total`: the sine ramp `k_end (x - sin(2 pi x) / (2 pi))` with `x = min(s, total - s) / l`, and
    /// `k_end` on the arc in the middle.
    fn profile(k_end: f64, l: f64, total: f64, s: f64) -> f64 {
        use core::f64::consts::TAU;
        if l <= 0.0 {
            return if s > 0.0 && s < total { k_end } else { 0.0 };
        }
        let x = (s.min(total - s) / l).clamp(0.0, 1.0);
        k_end * (x - sin(TAU * x) / TAU)
    }

    #[test]
    fn transition_turns_are_the_integral_of_their_curvature_profile() {
        // Integrate x' = cos psi, y' = sin psi, psi' = kappa(s) (RK4, the profile of the module
        // documentation, set up from R and L alone) from the first tangent point: the curve must end on
        // the outgoing leg at T past the waypoint with its tangent, and every point on the way must be
        // on the path (y_e = 0), with the integrated tangent and curvature, and at the right fraction.
        for turn in [90.0, -90.0, 30.0, -135.0, 8.0] {
            for (radius, transition) in [(4.0, 1.5), (3.0, 4.0), (2.0, 6.0)] {
                let a_rad = f64::to_radians(turn);
                let p = Path::new(vec![
                    [0.0, 0.0, 5.0],
                    [40.0, 0.0, 5.0],
                    [40.0 + 40.0 * cos(a_rad), 40.0 * sin(a_rad), 5.0],
                ])
                .unwrap();
                let f = Fillet::at(&p, 1, radius, transition).unwrap();
                let abs_turn = f64::to_radians(turn).abs();
                let l = transition.min(sqrt(abs_turn * radius * transition));
                let k_end = l / (radius * transition);
                let total = if l < transition { 2.0 * l } else { transition + radius * abs_turn };
                assert!(f.tangent_length < 20.0, "{turn} {radius} {transition}: not scaled");
                assert!((f.arc_length() - total).abs() < 1e-9, "{turn} {radius} {transition}");
                assert!((f.transition - l).abs() < 1e-12 && (f.radius - 1.0 / k_end).abs() < 1e-9);
                let side = f.turn.signum();
                let inc = p.segment(0).unwrap();
                let start = inc.point_at(inc.length_xy - f.tangent_length);
                let (mut x, mut y, mut psi) = (start.x, start.y, inc.psi_p);
                let n = 20_000;
                let h = total / f64::from(n);
                let deriv = |s: f64, psi: f64| (cos(psi), sin(psi), side * profile(k_end, l, total, s));
                let mut mid = (f64::NAN, f64::NAN);
                for i in 0..n {
                    let s0 = f64::from(i) * h;
                    let k1 = deriv(s0, psi);
                    let k2 = deriv(s0 + 0.5 * h, psi + 0.5 * h * k1.2);
                    let k3 = deriv(s0 + 0.5 * h, psi + 0.5 * h * k2.2);
                    let k4 = deriv(s0 + h, psi + h * k3.2);
                    x += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                    y += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
                    psi += h / 6.0 * (k1.2 + 2.0 * k2.2 + 2.0 * k3.2 + k4.2);
                    if i + 1 == n / 2 {
                        mid = (x, y);
                    }
                    if (i + 1) % 1250 == 0 {
                        let s1 = s0 + h;
                        let at = f.locate(x, y, 0.0, 0.0);
                        let ctx = format!("{turn} {radius} {transition} s = {s1}: {at:?}");
                        assert!(at.y_e.abs() < 1e-7, "{ctx}");
                        assert!(ssa(at.psi_p - psi).abs() < 1e-7, "{ctx}");
                        assert!((at.fraction - s1 / total).abs() < 1e-7, "{ctx}");
                        assert!((at.curvature - side * profile(k_end, l, total, s1)).abs() < 1e-6, "{ctx}");
                        // Half a metre to starboard of the path: y_e = +0.5, whichever side the turn.
                        let off = f.locate(x - 0.5 * sin(psi), y + 0.5 * cos(psi), 0.0, 0.0);
                        assert!((off.y_e - 0.5).abs() < 1e-7, "{ctx}: {off:?}");
                    }
                }
                let out = p.segment(1).unwrap();
                let end = out.point_at(f.tangent_length);
                let ctx = format!("{turn} {radius} {transition}");
                assert!((x - end.x).abs() < 1e-7 && (y - end.y).abs() < 1e-7, "{ctx}: ({x}, {y}) vs {end:?}");
                assert!(ssa(psi - out.psi_p).abs() < 1e-7, "{ctx}: {}", ssa(psi - out.psi_p));
                // The turn's midpoint is the corner cut away from the waypoint.
                let cut = sqrt((mid.0 - 40.0).powi(2) + mid.1.powi(2));
                assert!((cut - f.corner_cut()).abs() < 1e-7, "{ctx}: {cut} vs {}", f.corner_cut());
            }
        }
    }

    #[test]
    fn curvature_and_its_rate_are_continuous_along_a_transition_turn() {
        // Walking along the turn, the curvature changes by at most its largest rate (twice the mean
        // rate 1 / (R L) of the sine ramp) times the step, and its rate by at most the largest second
        // derivative (2 pi / (R L^2)) times the step: no step of either at the tangent points or where the
        // spirals meet the arc. A circular arc (L = 0) fails the first, a clothoid the second.
        let (radius, transition) = (4.0, 2.0);
        let f = Fillet::at(&corner(90.0), 1, radius, transition).unwrap();
        let (rate_max, second_max) = (2.0 / (radius * transition), TAU / (radius * transition * transition));
        let inc = corner(90.0).segment(0).unwrap();
        let (c, s) = inc.tangent();
        let h = 0.01;
        let mut p = (inc.end.x - (f.tangent_length + 0.5) * c, inc.end.y - (f.tangent_length + 0.5) * s);
        let mut psi = inc.psi_p;
        let mut kappas = Vec::new();
        for _ in 0..((f.arc_length() + 1.0) / h) as usize {
            let at = f.locate(p.0, p.1, 0.0, 0.0);
            kappas.push(at.curvature);
            psi += 0.5 * h * at.curvature;
            p = (p.0 + h * cos(psi), p.1 + h * sin(psi));
            psi += 0.5 * h * at.curvature;
        }
        let peak = kappas.iter().copied().fold(0.0, f64::max);
        assert!((peak - 1.0 / radius).abs() < 1e-6, "the arc's curvature is reached: {peak}");
        for w in kappas.windows(3) {
            let (d1, d2) = (w[1] - w[0], w[2] - w[1]);
            assert!(d1.abs() <= rate_max * h * 1.01 + 1e-9, "{w:?}");
            assert!((d2 - d1).abs() <= second_max * h * h * 1.05 + 1e-9, "{w:?}");
        }
        assert!(kappas.last().unwrap().abs() < 1e-9, "past the turn the curvature is 0 again");
    }

    #[test]
    fn short_legs_scale_the_transition_turn_as_a_whole() {
        // 6 m legs: T at most 3 m; R and L shrink by the same factor (a similar curve).
        let p = Path::new(vec![[0.0, 0.0, 5.0], [6.0, 0.0, 5.0], [6.0, 6.0, 5.0]]).unwrap();
        let f = Fillet::at(&p, 1, 5.0, 2.0).unwrap();
        assert!((f.tangent_length - 3.0).abs() < 1e-12);
        assert!((f.radius / f.transition - 2.5).abs() < 1e-9);
        assert!(f.radius < 5.0 && f.radius > 2.0);
        // The unscaled turn on long legs is the same shape, larger: its T over the scaled T is the factor.
        let g = Fillet::at(&corner(90.0), 1, 5.0, 2.0).unwrap();
        assert!((g.tangent_length / f.tangent_length - 5.0 / f.radius).abs() < 1e-9);
        assert!((g.corner_cut() / f.corner_cut() - 5.0 / f.radius).abs() < 1e-9);
    }

    #[test]
    fn rates_are_the_derivatives_along_the_motion_on_every_piece() {
        // On the entry spiral, the arc and the exit spiral, off the path and moving across it.
        let f = Fillet::at(&corner(100.0), 1, 4.0, 3.0).unwrap();
        let h = 1e-6;
        for frac in [0.05, 0.2, 0.5, 0.8, 0.95] {
            let inc = corner(100.0).segment(0).unwrap();
            // A point near the turn at roughly that fraction: walk the turn by its own tangent.
            let mut p = inc.point_at(inc.length_xy - f.tangent_length);
            let mut psi = inc.psi_p;
            let steps = (frac * f.arc_length() / 0.01) as usize;
            for _ in 0..steps {
                let at = f.locate(p.x, p.y, 0.0, 0.0);
                psi += 0.005 * at.curvature;
                p.x += 0.01 * cos(psi);
                p.y += 0.01 * sin(psi);
                psi += 0.005 * at.curvature;
            }
            let (x, y, xd, yd) = (p.x + 0.3, p.y - 0.2, 0.4, 0.3);
            let a = f.locate(x - xd * h, y - yd * h, xd, yd);
            let b = f.locate(x + xd * h, y + yd * h, xd, yd);
            let m = f.locate(x, y, xd, yd);
            assert!((m.fraction - frac).abs() < 0.1, "{frac}: {m:?}");
            assert!((m.psi_p_dot - ssa(b.psi_p - a.psi_p) / (2.0 * h)).abs() < 1e-6, "{frac}: {m:?}");
            assert!((m.y_e_dot - (b.y_e - a.y_e) / (2.0 * h)).abs() < 1e-6, "{frac}: {m:?}");
        }
    }

    #[test]
    fn a_u_turn_shares_its_short_connector_without_spirals() {
        // A survey line north, a 10 m connector east, the next line south: both corners turn to
        // starboard, and with 8 m spirals the two turns would need more than the connector. The
        // connector then carries no spiral: each turn is a spiral on its line and an arc that ends (starts)
        // at the connector's midpoint, where the two arcs meet at the same curvature.
        let p = Path::new(vec![[0.0, 0.0, 5.0], [50.0, 0.0, 5.0], [50.0, 10.0, 5.0], [0.0, 10.0, 5.0]]).unwrap();
        let (a, b) = (Fillet::at(&p, 1, 5.0, 8.0).unwrap(), Fillet::at(&p, 2, 5.0, 8.0).unwrap());
        assert!(a.transition > 0.0 && a.exit_transition == 0.0, "{a:?}");
        assert!(b.transition == 0.0 && b.exit_transition > 0.0, "{b:?}");
        assert!((a.exit_tangent_length - 5.0).abs() < 1e-9 && (b.tangent_length - 5.0).abs() < 1e-9);
        assert!((a.radius - b.radius).abs() < 1e-12 && a.radius < 5.0, "scaled to fit: {}", a.radius);
        // Just before the midpoint on the first turn, just after it on the second.
        let (ea, eb) = (a.locate(50.0, 5.0 - 1e-7, 0.0, 0.0), b.locate(50.0, 5.0 + 1e-7, 0.0, 0.0));
        assert!((ea.fraction - 1.0).abs() < 1e-7 && eb.fraction.abs() < 1e-7, "{ea:?} {eb:?}");
        assert!(ea.y_e.abs() < 1e-9 && eb.y_e.abs() < 1e-9);
        assert!((ea.curvature - 1.0 / a.radius).abs() < 1e-9 && (eb.curvature - ea.curvature).abs() < 1e-9);
        // Walking the whole U-turn, through the first turn and on into the second at the midpoint: the
        // curvature changes by at most its largest rate times the step, and the walk ends on the second
        // line with its course.
        let rate_max = 2.0 / (a.radius * a.transition);
        let (mut x, mut y, mut psi) = (50.0 - a.tangent_length, 0.0, 0.0);
        let mut prev = 0.0;
        for f in [&a, &b] {
            let n = (f.arc_length() / 0.005).ceil();
            let h = f.arc_length() / n;
            for _ in 0..n as usize {
                let at = f.locate(x, y, 0.0, 0.0);
                assert!((at.curvature - prev).abs() <= rate_max * 0.005 * 1.01 + 1e-9, "{at:?} after {prev}");
                assert!(at.y_e.abs() < 1e-4, "{at:?}");
                prev = at.curvature;
                let m = f.locate(x + 0.5 * h * cos(psi), y + 0.5 * h * sin(psi), 0.0, 0.0);
                let mid_psi = psi + 0.5 * h * at.curvature;
                psi += h * m.curvature;
                x += h * cos(mid_psi);
                y += h * sin(mid_psi);
            }
        }
        assert!((x - (50.0 - b.exit_tangent_length)).abs() < 1e-3 && (y - 10.0).abs() < 1e-3, "({x}, {y})");
        assert!(ssa(psi - core::f64::consts::PI).abs() < 1e-3, "{psi}");
        // Opposite turns at the ends of a short leg (an S-bend) keep their spirals: the curvature must
        // pass through zero between them.
        let s = Path::new(vec![[0.0, 0.0, 5.0], [50.0, 0.0, 5.0], [50.0, 10.0, 5.0], [100.0, 10.0, 5.0]]).unwrap();
        let (c, d) = (Fillet::at(&s, 1, 5.0, 8.0).unwrap(), Fillet::at(&s, 2, 5.0, 8.0).unwrap());
        assert!(c.exit_transition > 0.0 && d.transition > 0.0, "{c:?} {d:?}");
    }
}
