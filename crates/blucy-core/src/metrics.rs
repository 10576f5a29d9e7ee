//! The metrics of a run (docs/metrics.md), computed in one place from a [`Log`](crate::log::Log): the
//! CLI table, the JSON file, the CSV of a Monte Carlo study, the docs and the tests all read these
//! numbers, and [`Metrics::SCHEMA`] gives each one's unit and description.
//!
//! Straight legs and turns: a row belongs to the *turn window* of waypoint `k` (every waypoint but the
//! first) when the vehicle's path coordinate `s` is within `turn_window / 2` of the waypoint's
//! arclength, i.e. `turn_window` metres of path centred on the waypoint ("10 m of path around each
//! waypoint"); every other row is on a straight leg. Tracking errors are measured after `settle_time`.

use serde::{Deserialize, Serialize};
use wide::f64x2;

use crate::error::{non_negative, positive, Result};
use crate::guidance::path::Path;
use crate::leg_metrics::{LegMetrics, LegSums, TurnWindows};
use crate::log::{Log, LogBlock};

/// How metrics are measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// Length of path centred on each waypoint that counts as a turn [m].
    pub turn_window: f64,
    /// Initial transient left out of the tracking-error RMS values [s].
    pub settle_time: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self { turn_window: 10.0, settle_time: 20.0 }
    }
}

impl MetricsConfig {
    /// Validates the settings.
    pub fn validate(&self) -> Result<()> {
        positive("metrics.turn_window", self.turn_window)?;
        non_negative("metrics.settle_time", self.settle_time)
    }
}

/// Name, unit and description of one metric (an entry of [`Metrics::SCHEMA`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MetricInfo {
    /// The metric's name, as in the JSON, the CSV and the table.
    pub name: &'static str,
    /// Its unit (`"1"` for a ratio or a count).
    pub unit: &'static str,
    /// What it measures and how.
    pub description: &'static str,
}

macro_rules! metrics_struct {
    ($( $(#[doc = $doc:literal])+ $name:ident : $unit:literal ),* $(,)?) => {
        /// Scalar results of one run (NaN where a quantity has no samples, e.g. no turns).
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        pub struct Metrics {
            $( $(#[doc = $doc])+ #[doc = concat!("\n\nUnit: ", $unit, ".")] pub $name: f64, )*
        }

        impl Metrics {
            /// Names of the metrics, in order.
            pub const NAMES: &'static [&'static str] = &[$( stringify!($name) ),*];

            /// Name, unit and description of every metric, in order.
            pub const SCHEMA: &'static [MetricInfo] = &[$(
                MetricInfo { name: stringify!($name), unit: $unit, description: concat!($($doc),+).trim_ascii() }
            ),*];

            /// `(name, value)` of every metric, in order.
            pub fn pairs(&self) -> Vec<(&'static str, f64)> {
                vec![$( (stringify!($name), self.$name) ),*]
            }

            fn nan() -> Self {
                Self { $( $name: f64::NAN, )* }
            }
        }
    };
}

// Each metric: its doc comment (the schema's description) and its unit; docs/metrics.md lists them and
// says how each is computed (a Python test checks that the page and this list agree).
metrics_struct! {
    /// Simulated time at the end of the log.
    duration: "s",
    /// Horizontal length of the path.
    path_length: "m",
    /// Fraction of the path's length covered by the vehicle's projection (1 = all).
    progress: "1",
    /// RMS cross-track error `|y_e|` on straight legs.
    xte_rms_straight: "m",
    /// Max cross-track error on straight legs.
    xte_max_straight: "m",
    /// RMS cross-track error in the turn windows.
    xte_rms_turn: "m",
    /// Max cross-track error in the turn windows.
    xte_max_turn: "m",
    // Measured on the segments into and out of each waypoint, and reported apart from the cross-track
    // error, which is measured on the path actually followed (with fillet turns, the arcs; the cut is
    // then about `R (1 / cos(theta / 2) - 1)`, with switching about the circle of acceptance).
    /// Largest corner cut: for each interior waypoint, the smallest horizontal distance at which the
    /// vehicle passed it; the largest over the waypoints.
    corner_cut_max: "m",
    /// RMS depth error `z_e` after the settle time.
    depth_rms: "m",
    /// RMS depth error `z_e` on straight legs after the settle time (each leg's own: `leg_metrics`).
    depth_rms_straight: "m",
    /// Max |depth error| on straight legs after the settle time: how far off its depth a survey line was flown.
    depth_max_straight: "m",
    /// RMS surge-speed error `u - u_r` after the settle time, whole mission.
    u_rms: "m/s",
    /// RMS heave-speed error `w - w_r` after the settle time, whole mission.
    w_rms: "m/s",
    /// RMS yaw-rate error `r - r_r` after the settle time, whole mission.
    r_rms: "rad/s",
    /// RMS surge-speed error on straight legs after the settle time.
    u_rms_straight: "m/s",
    /// RMS heave-speed error on straight legs after the settle time.
    w_rms_straight: "m/s",
    /// RMS yaw-rate error on straight legs after the settle time.
    r_rms_straight: "rad/s",
    /// RMS heading error `psi_e` after the settle time.
    heading_rms: "rad",
    /// Largest |rpm| of any thruster.
    peak_rpm: "rpm",
    /// Largest |thrust| of any thruster.
    peak_thrust: "N",
    /// Fraction of rows with a thruster at its limit.
    saturated_fraction: "1",
    /// Energy used, the integral of total shaft power.
    energy: "J",
    /// Control smoothness: mean |Δ rpm command| per logged row, averaged over thrusters.
    rpm_smoothness: "rpm",
    /// Largest Frobenius norm `||W_hat||` of the RBF weights (entries in their channel's acceleration unit).
    w_norm_max: "mixed",
    /// `||W_hat||` at the end of the run.
    w_norm_final: "mixed",
    /// Largest element of the observer gains `D_hat` (m/s² for u and w, rad/s² for r).
    d_hat_max: "m/s², rad/s²",
    /// Largest |sway speed v|.
    v_max: "m/s",
    /// Largest |roll|.
    roll_max_deg: "deg",
    /// Largest |pitch|.
    pitch_max_deg: "deg",
    /// RMS of the navigation filter's position error `|p_hat - p|` after the settle time (0 when the
    /// controller is fed the truth, `[scenario.sensors] suite = "ideal"`).
    nav_position_rms: "m",
    /// RMS of its body-velocity error `|[u, v, w]_hat - [u, v, w]|` after the settle time.
    nav_velocity_rms: "m/s",
    /// RMS of its heading error after the settle time.
    nav_heading_rms_deg: "deg",
    /// Chattering of the commands: RMS over the thrusters and the logged rows of the second difference of
    /// the rpm commands, divided by 4 (an rpm command alternating by ±a gives a; a ramp gives 0).
    rpm_chatter: "rpm",
}

/// An RMS accumulator with the running maximum of `|x|`.
#[derive(Default, Clone, Copy, Debug)]
struct Acc {
    rms: Rms,
    max: f64,
}

/// The larger of a running maximum `m` (never NaN: every maximum here starts at 0) and `x`, `m` when `x`
/// is NaN: `f64::max` for such an `m`, in one comparison.
#[inline]
fn fmax(m: f64, x: f64) -> f64 {
    if x > m {
        x
    } else {
        m
    }
}

impl Acc {
    fn add(&mut self, x: f64) {
        self.rms.add(x);
        self.max = fmax(self.max, x.abs());
    }
    fn rms(&self) -> f64 {
        self.rms.rms()
    }
    fn max(&self) -> f64 {
        if self.rms.n == 0 {
            f64::NAN
        } else {
            self.max
        }
    }
}

/// An RMS accumulator: the sum of squares and the count (alone for the metrics that report only the RMS,
/// inside [`Acc`] for those that report the maximum too).
#[derive(Default, Clone, Copy, Debug)]
struct Rms {
    sum2: f64,
    n: usize,
}

impl Rms {
    #[inline]
    fn add(&mut self, x: f64) {
        self.sum2 += x * x;
        self.n += 1;
    }
    fn rms(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            (self.sum2 / self.n as f64).sqrt()
        }
    }
}

/// A sum of squares alone, for RMS values whose count is kept once for every accumulator over the same
/// rows ([`MetricsStream`]).
#[derive(Default, Clone, Copy, Debug)]
struct Sum2(f64);

impl Sum2 {
    #[inline]
    fn add(&mut self, x: f64) {
        self.0 += x * x;
    }
    /// The RMS over `n` values (NaN for none): [`Rms::rms`].
    fn rms(self, n: usize) -> f64 {
        Rms { sum2: self.0, n }.rms()
    }
}

/// One logged row, the columns [`Metrics::from_log`] reads.
pub(crate) struct Row<'a> {
    pub(crate) t: f64,
    pub(crate) s: f64,
    pub(crate) segment: f64,
    pub(crate) y_e: f64,
    pub(crate) z_e: f64,
    pub(crate) psi_e: f64,
    pub(crate) saturated: f64,
    pub(crate) power: f64,
    pub(crate) w_norm: f64,
    pub(crate) eta: &'a [f64; 6],
    pub(crate) nu: &'a [f64; 6],
    pub(crate) eta_nav: &'a [f64; 6],
    pub(crate) nu_nav: &'a [f64; 6],
    pub(crate) rpm: &'a [f64; 6],
    pub(crate) thrust: &'a [f64; 6],
    pub(crate) rpm_cmd: &'a [f64; 6],
    pub(crate) x_r: &'a [f64; 3],
    pub(crate) d_hat: &'a [f64; 3],
}

impl<'a> Row<'a> {
    /// Row `i` of `log`, `None` when a column is shorter than that.
    #[inline]
    fn of(log: &'a Log, i: usize) -> Option<Self> {
        fn wide<const W: usize>(c: &[f64], i: usize) -> Option<&[f64; W]> {
            c.get(W * i..W * i + W)?.try_into().ok()
        }
        // The navigation's columns are the truth's when the log does not store them.
        let (eta_nav, nu_nav) = if log.nav_is_truth { (&log.eta, &log.nu) } else { (&log.eta_nav, &log.nu_nav) };
        Some(Self {
            t: *log.t.get(i)?,
            s: *log.s.get(i)?,
            segment: *log.segment.get(i)?,
            y_e: *log.y_e.get(i)?,
            z_e: *log.z_e.get(i)?,
            psi_e: *log.psi_e.get(i)?,
            saturated: *log.saturated.get(i)?,
            power: *log.power.get(i)?,
            w_norm: *log.w_norm.get(i)?,
            eta: wide(&log.eta, i)?,
            nu: wide(&log.nu, i)?,
            eta_nav: wide(eta_nav, i)?,
            nu_nav: wide(nu_nav, i)?,
            rpm: wide(&log.rpm, i)?,
            thrust: wide(&log.thrust, i)?,
            rpm_cmd: wide(&log.rpm_cmd, i)?,
            x_r: wide(&log.x_r, i)?,
            d_hat: wide(&log.d_hat, i)?,
        })
    }

    /// Row `k` of `block`, `None` beyond [`LogBlock::ROWS`] (the caller reads the rows gathered,
    /// [`LogBlock::len`]). The navigation's columns are the truth's where the block does not gather them
    /// (a run on the true state, [`LogBlock::skip`]).
    #[inline]
    fn of_block(block: &'a LogBlock, k: usize) -> Option<Self> {
        let skip = block.skip();
        let eta = block.eta.get(k)?;
        let nu = block.nu.get(k)?;
        Some(Self {
            t: block.t.get(k)?[0],
            s: block.s.get(k)?[0],
            segment: block.segment.get(k)?[0],
            y_e: block.y_e.get(k)?[0],
            z_e: block.z_e.get(k)?[0],
            psi_e: block.psi_e.get(k)?[0],
            saturated: block.saturated.get(k)?[0],
            power: block.power.get(k)?[0],
            w_norm: block.w_norm.get(k)?[0],
            eta,
            nu,
            eta_nav: if skip.eta_nav { eta } else { block.eta_nav.get(k)? },
            nu_nav: if skip.nu_nav { nu } else { block.nu_nav.get(k)? },
            rpm: block.rpm.get(k)?,
            thrust: block.thrust.get(k)?,
            rpm_cmd: block.rpm_cmd.get(k)?,
            x_r: block.x_r.get(k)?,
            d_hat: block.d_hat.get(k)?,
        })
    }
}

/// Each thruster's `|c - c_1| / 6` (its term of the rpm smoothness) and `(c - 2 c_1 + c_2) / 4` (its
/// second difference, the rpm chatter's term) from the commands of a row and the two before, two
/// thrusters to a register: per lane the operations of the scalar forms, in their order.
#[inline]
fn rpm_terms(c: &[f64; 6], c1: &[f64; 6], c2: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    let pairs = |a: &[f64; 6]| [f64x2::new([a[0], a[1]]), f64x2::new([a[2], a[3]]), f64x2::new([a[4], a[5]])];
    let (c, c1, c2) = (pairs(c), pairs(c1), pairs(c2));
    let (six, two, quarter) = (f64x2::splat(6.0), f64x2::splat(2.0), f64x2::splat(0.25));
    let (mut d, mut ch) = ([0.0; 6], [0.0; 6]);
    for (k, ((&c, &c1), &c2)) in c.iter().zip(&c1).zip(&c2).enumerate() {
        let [d0, d1] = ((c - c1).abs() / six).to_array();
        let [h0, h1] = (quarter * (c - two * c1 + c2)).to_array();
        if let (Some(d), Some(ch)) = (d.get_mut(2 * k..2 * k + 2), ch.get_mut(2 * k..2 * k + 2)) {
            d.copy_from_slice(&[d0, d1]);
            ch.copy_from_slice(&[h0, h1]);
        }
    }
    (d, ch)
}

/// `a - b` element by element.
#[inline]
fn difference(a: &[f64; 6], b: &[f64; 6]) -> [f64; 6] {
    let mut d = [0.0; 6];
    for ((d, &a), &b) in d.iter_mut().zip(a).zip(b) {
        *d = a - b;
    }
    d
}

/// `|(a, b, c)|` as `hypot(hypot(a, b), c)`, 0 without evaluating it when all three are 0 (what it gives
/// then): the navigation errors of a run on the true state.
#[inline]
fn norm3(a: f64, b: f64, c: f64) -> f64 {
    if a == 0.0 && b == 0.0 && c == 0.0 {
        0.0
    } else {
        a.hypot(b).hypot(c)
    }
}

/// The smallest horizontal distance `hypot(dx, dy)` over a sequence of offsets, with `hypot` evaluated
/// only where it could decide the minimum. The offset with the smallest square so far is kept pending;
/// a new one whose square is above the pending one's by a relative margin far beyond the round-off of
/// both (`1e-9`) cannot be the minimum and is dropped, one below it by that margin replaces it (the
/// pending one cannot be the minimum then), and only a close call evaluates the pending distance. Squares
/// that could overflow or lose their relative precision (above `1e300`, below `1e-200`, NaN) are
/// evaluated at once. The minimum is that of every distance, to the bit: the vehicle's distance to a
/// waypoint falls or rises by far more than the margin from row to row, so `hypot` runs about once per
/// waypoint instead of at every row of the approach.
#[derive(Clone, Copy, Debug)]
struct Closest {
    /// The minimum of the distances evaluated.
    min: f64,
    /// The pending offset and its square (NaN square: none).
    pending: (f64, f64, f64),
}

impl Default for Closest {
    fn default() -> Self {
        Self { min: f64::INFINITY, pending: (0.0, 0.0, f64::NAN) }
    }
}

impl Closest {
    /// Relative margin between two squares beyond which their distances compare the same way.
    const MARGIN: f64 = 1e-9;

    #[inline]
    fn add(&mut self, dx: f64, dy: f64) {
        let d2 = dx * dx + dy * dy;
        if d2.is_nan() || d2 <= 1e-200 || d2 >= 1e300 {
            self.min = self.min.min(dx.hypot(dy));
            return;
        }
        let (px, py, p2) = self.pending;
        if d2 > p2 * (1.0 + Self::MARGIN) {
            return;
        }
        if !p2.is_nan() && d2 >= p2 * (1.0 - Self::MARGIN) {
            // A close call (or a tie): the pending distance is evaluated.
            self.min = self.min.min(px.hypot(py));
        }
        self.pending = (dx, dy, d2);
    }

    /// The minimum of every distance added (infinite without any finite one).
    fn get(&self) -> f64 {
        let (px, py, p2) = self.pending;
        if p2.is_nan() {
            self.min
        } else {
            self.min.min(px.hypot(py))
        }
    }
}

impl Metrics {
    /// Computes the metrics of `log` on `path`, in one pass over the rows.
    ///
    /// A log built by `Simulation` has every column at its full length; a hand-made, inconsistent log
    /// reads NaN where a value is missing instead of panicking (it is evaluated on a copy padded with NaN,
    /// [`Log::padded`]).
    pub fn from_log<W: AsRef<[[f64; 3]]>>(log: &Log, path: &Path<W>, config: &MetricsConfig) -> Self {
        Self::with_legs(log, path, config).0
    }

    /// [`Metrics::from_log`] and [`LegMetrics::from_log`] in the same pass over the log (the same values).
    pub fn with_legs<W: AsRef<[[f64; 3]]>>(
        log: &Log,
        path: &Path<W>,
        config: &MetricsConfig,
    ) -> (Self, Vec<LegMetrics>) {
        let mut legs = LegSums::new(path.num_segments());
        let m = if log.is_complete() {
            Self::from_complete_log(log, path, config, &mut legs)
        } else {
            Self::from_complete_log(&log.padded(), path, config, &mut legs)
        };
        (m, legs.legs())
    }

    fn from_complete_log<W: AsRef<[[f64; 3]]>>(
        log: &Log,
        path: &Path<W>,
        config: &MetricsConfig,
        legs: &mut LegSums,
    ) -> Self {
        let mut stream = MetricsStream::new(path, config);
        for i in 0..log.n {
            let Some(r) = Row::of(log, i) else { break };
            stream.add(&r);
        }
        let (m, sums) = stream.finish_sums(log.n);
        *legs = sums;
        m
    }
}

/// The metrics of a run accumulated row by row as the rows are logged ([`Metrics::with_legs`] of the
/// finished log, the same sums in the same order, without reading the log back).
#[derive(Clone, Debug)]
pub(crate) struct MetricsStream {
    turns: TurnWindows,
    waypoints: Vec<[f64; 3]>,
    path_length: f64,
    settle_time: f64,
    legs: LegSums,
    /// Closest approach to each waypoint, from the rows on the segments that start or end there.
    closest: Vec<Closest>,
    /// Rows added.
    rows: usize,
    xs: Acc,
    xt: Acc,
    /// Rows after the settle time: the count of `depth`, `head`, `err` and the navigation errors.
    settled: usize,
    /// Of those, the rows on straight legs: the count of `depth_straight` and `err_straight`.
    settled_straight: usize,
    depth: Sum2,
    head: Sum2,
    depth_straight: Sum2,
    depth_straight_max: f64,
    err: [Sum2; 3],
    err_straight: [Sum2; 3],
    peak_rpm: f64,
    peak_thrust: f64,
    sat: usize,
    energy: f64,
    drpm: f64,
    wmax: f64,
    dmax: f64,
    vmax: f64,
    rollmax: f64,
    pitchmax: f64,
    smax: f64,
    nav_p: Sum2,
    nav_v: Sum2,
    nav_psi: Sum2,
    /// Its count is six per row from the third.
    chatter: Sum2,
    /// The previous two rows' commands, and the previous row's time, power and `||W_hat||`.
    cmd_1: [f64; 6],
    cmd_2: [f64; 6],
    t_1: f64,
    power_1: f64,
    w_norm_1: f64,
    cursor: usize,
    /// The row's segment as an index (`None`: no segment), converted again only where the column changes
    /// (once per leg).
    seg_bits: u64,
    seg_index: Option<usize>,
}

impl MetricsStream {
    /// No rows yet, on `path` with `config`.
    pub(crate) fn new<W: AsRef<[[f64; 3]]>>(path: &Path<W>, config: &MetricsConfig) -> Self {
        let waypoints = path.waypoints().to_vec();
        Self {
            turns: TurnWindows::new(path, config),
            closest: vec![Closest::default(); waypoints.len()],
            waypoints,
            path_length: path.total_length(),
            settle_time: config.settle_time,
            legs: LegSums::new(path.num_segments()),
            rows: 0,
            xs: Acc::default(),
            xt: Acc::default(),
            settled: 0,
            settled_straight: 0,
            depth: Sum2::default(),
            head: Sum2::default(),
            depth_straight: Sum2::default(),
            depth_straight_max: 0.0,
            err: [Sum2::default(); 3],
            err_straight: [Sum2::default(); 3],
            peak_rpm: 0.0,
            peak_thrust: 0.0,
            sat: 0,
            energy: 0.0,
            drpm: 0.0,
            wmax: 0.0,
            dmax: 0.0,
            vmax: 0.0,
            rollmax: 0.0,
            pitchmax: 0.0,
            smax: 0.0,
            nav_p: Sum2::default(),
            nav_v: Sum2::default(),
            nav_psi: Sum2::default(),
            chatter: Sum2::default(),
            cmd_1: [f64::NAN; 6],
            cmd_2: [f64::NAN; 6],
            t_1: f64::NAN,
            power_1: f64::NAN,
            w_norm_1: f64::NAN,
            cursor: 0,
            seg_bits: f64::NAN.to_bits(),
            seg_index: None,
        }
    }

    /// The next row of the log.
    #[inline]
    pub(crate) fn add(&mut self, r: &Row<'_>) {
        let i = self.rows;
        self.rows += 1;
        let seg = r.segment;
        if seg.to_bits() != self.seg_bits {
            self.seg_bits = seg.to_bits();
            self.seg_index = (seg.is_finite() && seg >= 0.0).then_some(seg as usize);
        }
        let seg_index = self.seg_index;
        if let Some(k) = seg_index {
            let (x, y) = (r.eta[0], r.eta[1]);
            for j in [k, k + 1] {
                if let (Some(w), Some(c)) = (self.waypoints.get(j), self.closest.get_mut(j)) {
                    c.add(x - w[0], y - w[1]);
                }
            }
        }
        let t = r.t;
        let s = r.s;
        self.smax = fmax(self.smax, s);
        let turn = self.turns.contains_from(s, &mut self.cursor);
        let y = r.y_e;
        if turn {
            self.xt.add(y);
        } else {
            self.xs.add(y);
        }
        if t >= self.settle_time {
            self.settled += 1;
            let [dx, dy, dz, _, _, dpsi] = difference(r.eta_nav, r.eta);
            let [du, dv, dw, ..] = difference(r.nu_nav, r.nu);
            // Navigation errors all zero (a run on the true state) add +0 to each sum (`norm3` gives 0,
            // `wrap_angle` and the degrees keep the zero, its square is +0): only the count moves.
            if !(dx == 0.0 && dy == 0.0 && dz == 0.0 && du == 0.0 && dv == 0.0 && dw == 0.0 && dpsi == 0.0) {
                self.nav_p.add(norm3(dx, dy, dz));
                self.nav_v.add(norm3(du, dv, dw));
                self.nav_psi.add(crate::guidance::wrap_angle(dpsi).to_degrees());
            }
            self.depth.add(r.z_e);
            if !turn {
                self.settled_straight += 1;
                self.depth_straight.add(r.z_e);
                self.depth_straight_max = fmax(self.depth_straight_max, r.z_e.abs());
                self.legs.add_at(seg_index, r.z_e, y);
            }
            self.head.add(r.psi_e);
            let measured = [r.nu[0], r.nu[2], r.nu[5]];
            for (((a, a_straight), &x), &x_r) in
                self.err.iter_mut().zip(&mut self.err_straight).zip(&measured).zip(r.x_r)
            {
                let e = x - x_r;
                a.add(e);
                if !turn {
                    a_straight.add(e);
                }
            }
        }
        for (&n, &f) in r.rpm.iter().zip(r.thrust) {
            self.peak_rpm = fmax(self.peak_rpm, n.abs());
            self.peak_thrust = fmax(self.peak_thrust, f.abs());
        }
        if i > 1 {
            // Each thruster's terms side by side (two to a register: the same operations on each lane as
            // on the scalars), then the two sums in the thrusters' order.
            let (d, ch) = rpm_terms(r.rpm_cmd, &self.cmd_1, &self.cmd_2);
            for (&d, &ch) in d.iter().zip(&ch) {
                self.drpm += d;
                self.chatter.add(ch);
            }
        } else if i == 1 {
            for (&c, &c1) in r.rpm_cmd.iter().zip(&self.cmd_1) {
                self.drpm += (c - c1).abs() / 6.0;
            }
        }
        self.cmd_2 = self.cmd_1;
        self.cmd_1 = *r.rpm_cmd;
        if r.saturated > 0.5 {
            self.sat += 1;
        }
        if i > 0 {
            self.energy += 0.5 * (r.power + self.power_1) * (t - self.t_1);
        }
        (self.t_1, self.power_1, self.w_norm_1) = (t, r.power, r.w_norm);
        self.wmax = fmax(self.wmax, r.w_norm);
        for &dk in r.d_hat {
            self.dmax = fmax(self.dmax, dk);
        }
        self.vmax = fmax(self.vmax, r.nu[1].abs());
        self.rollmax = fmax(self.rollmax, r.eta[3].abs().to_degrees());
        self.pitchmax = fmax(self.pitchmax, r.eta[4].abs().to_degrees());
    }

    /// The rows of `block`, in order ([`MetricsStream::add`]).
    pub(crate) fn add_block(&mut self, block: &LogBlock) {
        for k in 0..block.len() {
            if let Some(r) = Row::of_block(block, k) {
                self.add(&r);
            }
        }
    }

    /// The metrics and the per-leg metrics of the rows added.
    pub(crate) fn finish(self) -> (Metrics, Vec<LegMetrics>) {
        let rows = self.rows;
        let (m, legs) = self.finish_sums(rows);
        (m, legs.legs())
    }

    /// The metrics of the rows added, over a log of `n` rows (the rows added, but for a log that is cut
    /// short), and the legs' sums.
    fn finish_sums(self, n: usize) -> (Metrics, LegSums) {
        let mut m = Metrics::nan();
        m.path_length = self.path_length;
        if n == 0 {
            return (m, self.legs);
        }
        m.duration = self.t_1;
        m.progress = if m.path_length > 0.0 { (self.smax / m.path_length).min(1.0) } else { f64::NAN };
        m.xte_rms_straight = self.xs.rms();
        m.xte_max_straight = self.xs.max();
        m.xte_rms_turn = self.xt.rms();
        m.xte_max_turn = self.xt.max();
        let interior = self.closest.get(1..self.waypoints.len().saturating_sub(1)).unwrap_or(&[]);
        m.corner_cut_max = interior.iter().map(Closest::get).filter(|c| c.is_finite()).fold(f64::NAN, f64::max);
        let (settled, straight) = (self.settled, self.settled_straight);
        m.depth_rms = self.depth.rms(settled);
        m.depth_rms_straight = self.depth_straight.rms(straight);
        m.depth_max_straight = if straight == 0 { f64::NAN } else { self.depth_straight_max };
        m.u_rms = self.err[0].rms(settled);
        m.w_rms = self.err[1].rms(settled);
        m.r_rms = self.err[2].rms(settled);
        m.u_rms_straight = self.err_straight[0].rms(straight);
        m.w_rms_straight = self.err_straight[1].rms(straight);
        m.r_rms_straight = self.err_straight[2].rms(straight);
        m.heading_rms = self.head.rms(settled);
        m.peak_rpm = self.peak_rpm;
        m.peak_thrust = self.peak_thrust;
        m.saturated_fraction = self.sat as f64 / n as f64;
        m.energy = self.energy;
        m.rpm_smoothness = if n > 1 { self.drpm / (n - 1) as f64 } else { 0.0 };
        m.w_norm_max = self.wmax;
        m.w_norm_final = if self.rows == n { self.w_norm_1 } else { f64::NAN };
        m.d_hat_max = self.dmax;
        m.v_max = self.vmax;
        m.roll_max_deg = self.rollmax;
        m.pitch_max_deg = self.pitchmax;
        m.nav_position_rms = self.nav_p.rms(settled);
        m.nav_velocity_rms = self.nav_v.rms(settled);
        m.nav_heading_rms_deg = self.nav_psi.rms(settled);
        m.rpm_chatter = self.chatter.rms(6 * self.rows.saturating_sub(2));
        (m, self.legs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{RunConfig, PAPER_SURVEY};
    use crate::model::VehicleParams;
    use crate::sim::{simulate, SimResult};

    /// The accumulator as it was, with `f64::max`.
    #[derive(Default, Clone, Copy)]
    struct OldAcc {
        sum2: f64,
        max: f64,
        n: usize,
    }

    impl OldAcc {
        fn add(&mut self, x: f64) {
            self.sum2 += x * x;
            self.max = self.max.max(x.abs());
            self.n += 1;
        }
        fn rms(&self) -> f64 {
            if self.n == 0 {
                f64::NAN
            } else {
                (self.sum2 / self.n as f64).sqrt()
            }
        }
        fn max(&self) -> f64 {
            if self.n == 0 {
                f64::NAN
            } else {
                self.max
            }
        }
    }

    /// The metrics as they were evaluated before the one-pass form: every value read by index with NaN
    /// for a missing one, every distance evaluated.
    fn reference<W: AsRef<[[f64; 3]]>>(log: &Log, path: &Path<W>, config: &MetricsConfig) -> Metrics {
        let mut full = log.clone();
        full.store_all();
        let log = &full;
        let n = log.n;
        let mut m = Metrics::nan();
        m.path_length = path.total_length();
        if n == 0 {
            return m;
        }
        let turns = TurnWindows::new(path, config);

        let (mut xs, mut xt, mut depth, mut head) =
            (OldAcc::default(), OldAcc::default(), OldAcc::default(), OldAcc::default());
        let mut depth_straight = OldAcc::default();
        let mut err = [OldAcc::default(); 3];
        let mut err_straight = [OldAcc::default(); 3];
        let (mut peak_rpm, mut peak_thrust, mut sat, mut energy, mut drpm) = (0.0f64, 0.0f64, 0usize, 0.0, 0.0);
        let (mut wmax, mut dmax, mut vmax, mut rollmax, mut pitchmax, mut smax) =
            (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
        // A log built by `Simulation` has every column at its full length; a hand-made, inconsistent log
        // reads NaN where a value is missing instead of panicking.
        let at = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(f64::NAN);
        let nu_idx = [0usize, 2, 5];
        // Closest approach to each waypoint, from the rows on the segments that start or end there.
        let wps = path.waypoints();
        let mut closest = vec![f64::INFINITY; wps.len()];
        let (mut nav_p, mut nav_v, mut nav_psi, mut chatter) =
            (OldAcc::default(), OldAcc::default(), OldAcc::default(), OldAcc::default());
        for i in 0..n {
            let seg = at(&log.segment, i);
            if seg.is_finite() && seg >= 0.0 {
                let k = seg as usize;
                let (x, y) = (at(&log.eta, 6 * i), at(&log.eta, 6 * i + 1));
                for j in [k, k + 1] {
                    if let (Some(w), Some(c)) = (wps.get(j), closest.get_mut(j)) {
                        *c = c.min((x - w[0]).hypot(y - w[1]));
                    }
                }
            }
            let t = at(&log.t, i);
            let s = at(&log.s, i);
            smax = smax.max(s);
            let turn = turns.contains(s);
            let y = at(&log.y_e, i);
            if turn {
                xt.add(y);
            } else {
                xs.add(y);
            }
            if t >= config.settle_time {
                let d = |c: &[f64], j: usize| at(c, 6 * i + j) - at(&log.eta, 6 * i + j);
                nav_p.add(d(&log.eta_nav, 0).hypot(d(&log.eta_nav, 1)).hypot(d(&log.eta_nav, 2)));
                let dv = |j: usize| at(&log.nu_nav, 6 * i + j) - at(&log.nu, 6 * i + j);
                nav_v.add(dv(0).hypot(dv(1)).hypot(dv(2)));
                nav_psi.add(crate::math::ssa(d(&log.eta_nav, 5)).to_degrees());
                depth.add(at(&log.z_e, i));
                if !turn {
                    depth_straight.add(at(&log.z_e, i));
                }
                head.add(at(&log.psi_e, i));
                for (k, &j) in nu_idx.iter().enumerate() {
                    let e = at(&log.nu, 6 * i + j) - at(&log.x_r, 3 * i + k);
                    if let Some(a) = err.get_mut(k) {
                        a.add(e);
                    }
                    if !turn {
                        if let Some(a) = err_straight.get_mut(k) {
                            a.add(e);
                        }
                    }
                }
            }
            for j in 0..6 {
                peak_rpm = peak_rpm.max(at(&log.rpm, 6 * i + j).abs());
                peak_thrust = peak_thrust.max(at(&log.thrust, 6 * i + j).abs());
                if i > 0 {
                    drpm += (at(&log.rpm_cmd, 6 * i + j) - at(&log.rpm_cmd, 6 * (i - 1) + j)).abs() / 6.0;
                }
                if i > 1 {
                    let c = |k: usize| at(&log.rpm_cmd, 6 * k + j);
                    chatter.add(0.25 * (c(i) - 2.0 * c(i - 1) + c(i - 2)));
                }
            }
            if at(&log.saturated, i) > 0.5 {
                sat += 1;
            }
            if i > 0 {
                energy += 0.5 * (at(&log.power, i) + at(&log.power, i - 1)) * (at(&log.t, i) - at(&log.t, i - 1));
            }
            wmax = wmax.max(at(&log.w_norm, i));
            for k in 0..3 {
                dmax = dmax.max(at(&log.d_hat, 3 * i + k));
            }
            vmax = vmax.max(at(&log.nu, 6 * i + 1).abs());
            rollmax = rollmax.max(at(&log.eta, 6 * i + 3).abs().to_degrees());
            pitchmax = pitchmax.max(at(&log.eta, 6 * i + 4).abs().to_degrees());
        }
        m.duration = at(&log.t, n - 1);
        m.progress = if m.path_length > 0.0 { (smax / m.path_length).min(1.0) } else { f64::NAN };
        m.xte_rms_straight = xs.rms();
        m.xte_max_straight = xs.max();
        m.xte_rms_turn = xt.rms();
        m.xte_max_turn = xt.max();
        let interior = closest.get(1..wps.len().saturating_sub(1)).unwrap_or(&[]);
        m.corner_cut_max = interior.iter().copied().filter(|c| c.is_finite()).fold(f64::NAN, f64::max);
        m.depth_rms = depth.rms();
        m.depth_rms_straight = depth_straight.rms();
        m.depth_max_straight = depth_straight.max();
        m.u_rms = err[0].rms();
        m.w_rms = err[1].rms();
        m.r_rms = err[2].rms();
        m.u_rms_straight = err_straight[0].rms();
        m.w_rms_straight = err_straight[1].rms();
        m.r_rms_straight = err_straight[2].rms();
        m.heading_rms = head.rms();
        m.peak_rpm = peak_rpm;
        m.peak_thrust = peak_thrust;
        m.saturated_fraction = sat as f64 / n as f64;
        m.energy = energy;
        m.rpm_smoothness = if n > 1 { drpm / (n - 1) as f64 } else { 0.0 };
        m.w_norm_max = wmax;
        m.w_norm_final = at(&log.w_norm, n - 1);
        m.d_hat_max = dmax;
        m.v_max = vmax;
        m.roll_max_deg = rollmax;
        m.pitch_max_deg = pitchmax;
        m.nav_position_rms = nav_p.rms();
        m.nav_velocity_rms = nav_v.rms();
        m.nav_heading_rms_deg = nav_psi.rms();
        m.rpm_chatter = chatter.rms();
        m
    }

    /// Every metric equal to the bit (NaN to NaN).
    fn assert_same(a: &Metrics, b: &Metrics) {
        for ((name, x), (_, y)) in a.pairs().into_iter().zip(b.pairs()) {
            assert!(x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()), "{name}: {x:e} vs {y:e}");
        }
    }

    /// Every leg's figures equal to the bit.
    fn assert_same_legs(a: &[LegMetrics], b: &[LegMetrics]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert_eq!(x.samples, y.samples, "leg {}", x.leg);
            for (p, q) in
                [(x.depth_rms, y.depth_rms), (x.depth_max, y.depth_max), (x.xte_rms, y.xte_rms), (x.xte_max, y.xte_max)]
            {
                assert!(p.to_bits() == q.to_bits() || (p.is_nan() && q.is_nan()), "leg {}: {p:e} vs {q:e}", x.leg);
            }
        }
    }

    fn run(config: &RunConfig, duration: f64) -> SimResult {
        let mut config = config.clone();
        config.sim.duration = Some(duration);
        simulate(&PAPER_SURVEY, &VehicleParams::blucy_default(), &config, &mut |_| true).expect("a valid run")
    }

    /// The deferred minimum of [`Closest`] is the minimum of every `hypot`, to the bit: approaches and
    /// departures, exact and one-ulp ties, offsets that are zero, tiny, huge, infinite or NaN.
    #[test]
    fn the_closest_distance_is_the_minimum_of_every_distance() {
        let mut cases: Vec<Vec<(f64, f64)>> = Vec::new();
        // A pass by a waypoint at various offsets and speeds, sampled finely.
        for (off, step) in [(2.0, 0.025), (0.0, 0.025), (1e-3, 1e-4), (7.5, 0.3), (3e-101, 1e-101), (1e150, 1e148)] {
            cases.push((-400..400).map(|k| (f64::from(k) * step, off)).collect());
        }
        // Ties: the same offset again, one ulp apart, the two axes swapped.
        let a = 1.234_567_f64;
        let up = f64::from_bits(a.to_bits() + 1);
        cases.push(vec![(a, 0.5), (a, 0.5), (up, 0.5), (0.5, a), (a, 0.5)]);
        cases.push(vec![(up, 0.5), (a, 0.5), (0.5, up), (a, 0.5 + 1e-17)]);
        // Specials among ordinary ones.
        cases.push(vec![(3.0, 4.0), (f64::NAN, 1.0), (f64::INFINITY, 0.0), (2.9, 4.0), (1e-160, 0.0), (0.0, 0.0)]);
        cases.push(vec![(f64::NAN, f64::NAN), (1e200, 1e200), (-1e-190, 1e-190), (5.0, -12.0)]);
        cases.push(vec![(f64::NAN, 0.0)]);
        cases.push(Vec::new());
        // A pseudo-random walk.
        let mut v = Vec::new();
        let (mut x, mut y) = (30.0f64, -2.0f64);
        for k in 0..5000 {
            let f = f64::from(k);
            x -= 0.02 * (1.0 + 0.5 * (0.37 * f).sin());
            y += 0.01 * (0.11 * f).cos();
            v.push((x, y));
        }
        cases.push(v);
        for c in &cases {
            let mut acc = Closest::default();
            let mut reference = f64::INFINITY;
            for &(dx, dy) in c {
                acc.add(dx, dy);
                reference = reference.min(dx.hypot(dy));
            }
            assert_eq!(acc.get().to_bits(), reference.to_bits(), "{c:?}");
        }
    }

    #[test]
    fn one_pass_gives_the_indexed_evaluation_to_the_bit() {
        // Case 1 on the true state (the navigation errors exactly 0) past the first corner; Case 3 on the
        // typical sensors at sea (non-zero navigation errors); a short settle time and a wide window too.
        let runs = [(RunConfig::case1(), 260.0), (RunConfig::case3(), 120.0)];
        for (config, duration) in &runs {
            let r = run(config, *duration);
            assert!(r.log.is_complete());
            let path = Path::new(PAPER_SURVEY.to_vec()).expect("the survey is a valid path");
            for mc in [config.metrics.clone(), MetricsConfig { turn_window: 40.0, settle_time: 0.0 }] {
                let (m, legs) = Metrics::with_legs(&r.log, &path, &mc);
                assert_same(&m, &reference(&r.log, &path, &mc));
                assert_same_legs(&legs, &LegMetrics::from_log(&r.log, &path, &mc));
                assert!(legs.iter().any(|l| l.samples > 0));
            }
        }
    }

    /// The rpm terms two to a register are the scalar forms' to the bit, for finite commands of every
    /// size and sign, signed zeros, subnormals, infinities and NaN.
    #[test]
    fn the_rpm_terms_side_by_side_are_the_scalar_ones() {
        let values = [0.0, -0.0, 1.0, -3.5, 1e-310, -1e-310, 3000.0, -2999.75, 1e308, -1e308, f64::INFINITY, f64::NAN];
        let mut state = 1u64;
        let mut pick = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            values[(state >> 33) as usize % values.len()]
        };
        for _ in 0..400 {
            let (c, c1, c2): ([f64; 6], [f64; 6], [f64; 6]) =
                (std::array::from_fn(|_| pick()), std::array::from_fn(|_| pick()), std::array::from_fn(|_| pick()));
            let (d, ch) = rpm_terms(&c, &c1, &c2);
            for j in 0..6 {
                assert_eq!(d[j].to_bits(), ((c[j] - c1[j]).abs() / 6.0).to_bits());
                assert_eq!(ch[j].to_bits(), (0.25 * (c[j] - 2.0 * c1[j] + c2[j])).to_bits());
            }
        }
    }

    /// The metrics a run accumulates as it logs its rows are those of its finished log, to the bit: Case 1
    /// and 2, Case 3 on the sensors at sea, every third row logged, a thruster that fails, the tether, a
    /// run that diverges.
    #[test]
    fn the_metrics_streamed_by_a_run_are_those_of_its_log() {
        use crate::config::{FailureMode, ThrusterFailure};
        let mut decimated = RunConfig::case1();
        decimated.sim.decimation = 3;
        let mut failing = RunConfig::case1();
        failing.scenario.thruster_failures =
            vec![ThrusterFailure { thruster: 2, time: 30.0, mode: FailureMode::Dead, stuck_rpm: 0.0 }];
        let mut tethered = RunConfig::case1();
        tethered.scenario.tether.enabled = true;
        let mut shallow = RunConfig::case1();
        shallow.sim.envelope.max_depth = 5.2;
        let runs = [
            (RunConfig::case1(), 150.0),
            (RunConfig::case2(), 90.0),
            (RunConfig::case3(), 90.0),
            (decimated, 100.0),
            (failing, 80.0),
            (tethered, 40.0),
            (shallow, 200.0),
        ];
        for (config, duration) in &runs {
            let r = run(config, *duration);
            let path = Path::new(PAPER_SURVEY.to_vec()).expect("the survey is a valid path");
            let (m, legs) = Metrics::with_legs(&r.log, &path, &config.metrics);
            assert_same(&r.metrics, &m);
            assert_same_legs(&r.legs, &legs);
        }
    }

    #[test]
    fn an_inconsistent_log_reads_nan_where_a_value_is_missing_as_before() {
        let r = run(&RunConfig::case1(), 60.0);
        let path = Path::new(PAPER_SURVEY.to_vec()).expect("the survey is a valid path");
        let mc = MetricsConfig::default();
        let mut log = r.log.clone();
        log.eta.truncate(log.eta.len() - 7);
        log.power.truncate(10);
        log.rpm_cmd.push(1.0);
        assert!(!log.is_complete());
        assert_same(&Metrics::from_log(&log, &path, &mc), &reference(&log, &path, &mc));
        assert_same_legs(&Metrics::with_legs(&log, &path, &mc).1, &LegMetrics::from_log(&log, &path, &mc));
        let mut short = r.log;
        short.t.clear();
        assert_same(&Metrics::from_log(&short, &path, &mc), &reference(&short, &path, &mc));
    }
}
