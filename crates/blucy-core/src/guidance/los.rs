//! Line-of-sight look-ahead guidance (paper eqs 8-20; docs/model.md, docs/pitfalls.md).
//!
//! Each call of [`LosGuidance::update`] turns the measured pose and velocity into the references
//! `X_r = [u_r, w_r, r_r]` of the velocity controller and their derivative `X_r_dot`:
//!
//! * errors against a desired point on the path, in the path frame of the active segment (eq 8):
//!   `x_e` along-track, `y_e` cross-track (positive to starboard of the path direction), `z_e`
//!   vertical (positive: too deep);
//! * speed (eq 13, see [`SpeedLaw`]), depth rate `w_r = w_d - gamma2 z_e` (eq 14), desired heading
//!   `psi_d = psi_p + atan(-y_e / Delta)` (eq 16) and yaw rate `r_r = psi_d_dot - gamma3 psi_e` (eq 20),
//!   each saturated to the vehicle's range.
//!
//! Two ways of placing the desired point ([`GuidanceMode`]): a virtual *target* moving along the path at
//! `U_d` (the paper's reading, eqs 9-10 with `U_d = sqrt(x_d_dot^2 + y_d_dot^2)`), or the vehicle's
//! *projection* on the active segment (`x_e = 0`), which switches on the vehicle's own progress.
//!
//! Per-step cost is O(1) whatever the mission's length: the active segment's geometry and the arclength
//! at its start are kept, computed again only when the segment changes (the active segment only moves
//! forward).

use nalgebra::{Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::{non_negative, positive, Error, Result};
use crate::guidance::atan::atan;
use crate::guidance::drift::{Drift, DriftInput, DriftParams, DriftState};
use crate::guidance::fillet::{ArcLocal, Fillet, WarmStart};
use crate::guidance::path::{Path, Segment};
use crate::guidance::wrap_angle;
use crate::math::{cos, exp, sat, sin, sqrt};

/// The shortest look-ahead distance `Delta` accepted [m] (eqs 16 and 20 divide by `Delta^2 + y_e^2`).
pub const MIN_LOOKAHEAD: f64 = 1e-3;

/// Where the desired point of eq 8 is placed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GuidanceMode {
    /// A virtual target moves along the path at `U_d` (the paper's reading of eqs 8-13); the active
    /// segment is the target's and switches when the target passes the segment's end.
    Target,
    /// The desired point is the vehicle's orthogonal projection on the active segment, so `x_e = 0`;
    /// the segment switches when the vehicle's along-track progress passes the segment's end or the
    /// vehicle enters the circle of acceptance of the end waypoint.
    ///
    /// The default: in target mode `-gamma1 x_e` and `1/cos` of eq 13 speed the vehicle up exactly in
    /// the turns, which widens them, saturates the thrusters and leaves a long cross-track transient
    /// after each corner (docs/pitfalls.md; measured in the README). Projection mode cuts the corner by the
    /// acceptance radius instead.
    #[default]
    Projection,
}

/// Which form of the speed law (eq 13) is used.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpeedLaw {
    /// `U_r = (U_d - gamma1 x_e) / cos(psi_d - psi_p)`: what eq 12 actually gives, since with
    /// `U = U_r` the `x_e` term of eq 12 becomes exactly `-gamma1 x_e^2` (docs/model.md). Default.
    #[default]
    Corrected,
    /// `U_r = U_d / cos(psi_d - psi_p) - gamma1 x_e`, as printed in eq 13.
    Paper,
}

/// How the guidance passes from one leg to the next.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Turns {
    /// Fillet turns tangent to both legs (see [`crate::guidance::fillet`]): an arc of radius
    /// `turn_radius` entered and left through transition spirals of length `turn_transition`; the turn
    /// starts `T` before the waypoint (`R tan(theta / 2)` for a plain arc), the path tangent and curvature
    /// change continuously, and the desired yaw rate carries the curvature. Projection mode only. The
    /// default.
    #[default]
    Fillet,
    /// The paper's straight legs: the active segment switches at the waypoint (or its circle of
    /// acceptance) and the desired heading steps by the course change.
    Switch,
}

/// Parameters of the LOS guidance (TOML table `[guidance]`). Defaults: docs/vehicle.md.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuidanceConfig {
    /// Placement of the desired point: `"projection"` (default) or `"target"` (the paper's reading).
    pub mode: GuidanceMode,
    /// Desired horizontal speed along the path `U_d` [m/s] (eq 10).
    pub u_d: f64,
    /// Look-ahead distance `Delta` [m] (eq 16).
    pub lookahead: f64,
    /// Along-track gain `gamma1` [1/s] (eq 13).
    pub gamma1: f64,
    /// Vertical gain `gamma2` [1/s] (eq 14).
    pub gamma2: f64,
    /// Heading gain `gamma3` [1/s] (eq 20).
    pub gamma3: f64,
    /// Upper limit of the speed reference [m/s]: `U_r` is saturated to `[0, u_max]`.
    pub u_max: f64,
    /// Limit of the heave reference [m/s]: `w_r` is saturated to `[-w_max, w_max]`.
    pub w_max: f64,
    /// Limit of the yaw-rate reference [rad/s]: `r_r` is saturated to `[-r_max, r_max]`.
    pub r_max: f64,
    /// Lower bound on `cos(psi_d - psi_p)` in eq 13 (keeps `1/cos` from blowing up `U_r`), `(0, 1]`.
    pub cos_min: f64,
    /// Radius of the circle of acceptance around each waypoint [m] (projection mode switching, and the
    /// end of the mission in both modes); 0 disables it.
    pub acceptance_radius: f64,
    /// Form of the speed law (eq 13): `"corrected"` (default) or `"paper"`.
    pub speed_law: SpeedLaw,
    /// Surge reference: `false` (default) `u_r = U_r`; `true` `u_r = sqrt(max(U_r^2 - v^2, 0))`, i.e.
    /// the horizontal speed `U = sqrt(u^2 + v^2)` of eq 10 is what reaches `U_r`.
    pub subtract_sway: bool,
    /// Time constant `T_f` [s] of the filtered derivative `s / (T_f s + 1)` that gives `X_r_dot`;
    /// 0 gives a plain backward difference.
    pub derivative_time_constant: f64,
    /// Target mode only: how far [m] the virtual target may run ahead of the vehicle's projection on
    /// the path. The target waits there (it never moves back), so that it does not escape while the
    /// vehicle is slowed down in a turn — without it, `-gamma1 x_e` would speed the vehicle up in the
    /// turn and widen it (docs/pitfalls.md).
    pub max_target_lead: f64,
    /// Reference shaping (a deviation from the paper, which feeds the raw laws of eqs 13, 14 and 20 to
    /// the controller): largest rates of change of `[u_r, w_r, r_r]` [m/s^2, m/s^2, rad/s^2]. The raw
    /// references step at every waypoint switch (eq 16 turns `psi_d` by the course change at once);
    /// a step is infeasible for thrust-limited actuators and shows up as saturated thrusters and large
    /// tracking errors. Rate-limiting them gives references the vehicle can follow, with a bounded
    /// `X_r_dot` and no reset needed at switches. A rate of 0 disables shaping for that channel.
    pub rate_limits: [f64; 3],
    /// Drift compensation (see [`crate::guidance::drift`]): `"sideslip"` (default, the measured crab
    /// angle of the velocity over ground), `"current"` (the crab angle from an earth-frame current
    /// estimate), `"alos"`, `"ilos"`, or `"none"` (the paper's eq 16).
    pub drift: Drift,
    /// ILOS (`drift = "ilos"`; Borhaug, Pavlov and Pettersen 2008; Fossen 2021, §12.4): gain `kappa` of the
    /// cross-track integral, `psi_d = psi_p + atan(-(y_e + kappa y_int) / Delta)` with
    /// `y_int_dot = Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)`.
    pub integral_gain: f64,
    /// ALOS (`drift = "alos"`; Fossen 2023; Fossen and Aguiar 2024): adaptation gain `gamma_beta`
    /// [1/(m s)] of the crab-angle estimate, `psi_d = psi_p - beta_hat + atan(-y_e / Delta)` with
    /// `beta_hat_dot = gamma_beta Delta y_e / sqrt(Delta^2 + y_e^2)`.
    pub crab_adaptation_gain: f64,
    /// Largest crab-angle correction [rad], in `(0, pi/2)`: the ALOS projection bound, the ILOS anti-windup
    /// bound (`|kappa y_int| <= Delta tan(crab_max)`) and the clamp of the measured and estimated ones.
    pub crab_max: f64,
    /// Time constant [s] of the first-order filter on the measured sideslip (`drift = "sideslip"`); 0 uses
    /// the measurement as it is.
    pub sideslip_time_constant: f64,
    /// Gain [1/s] of the earth-frame current observer (`drift = "current"`).
    pub current_observer_gain: f64,
    /// The current observer updates only while `|r|` is below this [rad/s] (straight flight).
    pub current_gate_rate: f64,
    /// Time-varying look-ahead distance (Lekkas and Fossen 2014): the smallest look-ahead `Delta_min` [m].
    /// With `0 < lookahead_min < lookahead`, `Delta(y_e) = (Delta_max - Delta_min) exp(-lookahead_decay y_e^2)
    /// + Delta_min` with `Delta_max = lookahead`: steer hard when far from the path, gently near it. 0 (the
    /// default) keeps `Delta = lookahead` constant (the paper's eq 16).
    pub lookahead_min: f64,
    /// Decay rate `gamma_Delta` [1/m^2] of the time-varying look-ahead distance.
    pub lookahead_decay: f64,
    /// How the legs are joined: `"fillet"` (default, turns of `turn_radius`) or `"switch"` (the paper's
    /// waypoint switching).
    pub turns: Turns,
    /// Radius of the fillet arcs [m] (`turns = "fillet"`); the turn shrinks as a whole where a leg is too
    /// short for it.
    pub turn_radius: f64,
    /// Length of the transition spirals [m] that lead into and out of each fillet arc (`turns =
    /// "fillet"`): the path's curvature ramps from 0 to `1 / turn_radius` over it along a sine ramp
    /// (curvature and curvature rate continuous), so the yaw-rate reference and its derivative ramp
    /// instead of stepping (see [`crate::guidance::fillet`]). 0: circular arcs, the curvature steps at
    /// their ends.
    pub turn_transition: f64,
    /// Depth half of the 3-D acceptance [m]: the path is complete only when the vehicle has reached the last
    /// waypoint horizontally (its circle of acceptance, or past it along-track) *and* is within this of its
    /// depth; until then it hovers there (surge reference 0) and holds the depth. Also the tolerance of
    /// `depth_first`.
    pub depth_acceptance: f64,
    /// Reach a leg's depth before flying it: when a leg starts (the active segment switches) with the
    /// vehicle more than `depth_acceptance` off the leg's depth, the vehicle hovers (surge reference 0,
    /// turning to the leg's heading) until it is within it, then flies the leg. A hybrid ROV can hover,
    /// and a survey line is useful only at its depth. `false`: legs switch on horizontal position alone,
    /// as in the paper.
    pub depth_first: bool,
}

impl Default for GuidanceConfig {
    fn default() -> Self {
        Self {
            mode: GuidanceMode::Projection,
            u_d: 0.5,
            lookahead: 3.0,
            gamma1: 0.1,
            gamma2: 0.5,
            gamma3: 0.8,
            u_max: 0.7,
            w_max: 0.15,
            r_max: 0.45,
            cos_min: 0.8,
            acceptance_radius: 2.0,
            speed_law: SpeedLaw::Corrected,
            subtract_sway: false,
            derivative_time_constant: 0.2,
            max_target_lead: 5.0,
            rate_limits: [0.05, 0.05, 0.15],
            drift: Drift::Sideslip,
            integral_gain: 1.0,
            crab_adaptation_gain: 0.05,
            crab_max: 0.7,
            sideslip_time_constant: 1.0,
            current_observer_gain: 0.1,
            current_gate_rate: 0.05,
            lookahead_min: 0.0,
            lookahead_decay: 0.5,
            turns: Turns::Fillet,
            turn_radius: 5.0,
            turn_transition: 12.0,
            depth_acceptance: 1.0,
            depth_first: true,
        }
    }
}

/// The named guidance configurations (`blucy simulate --guidance NAME`), for comparing the laws on the
/// same mission: `"default"` (fillet turns and the measured-sideslip crab angle), `"paper"` (the paper's
/// plain LOS, eq 16, switching at the waypoints), and `"los"`, `"ilos"`, `"alos"`, `"current"`: that drift
/// law with the default fillet turns.
pub const PRESETS: &[&str] = &["default", "paper", "los", "ilos", "alos", "current"];

impl GuidanceConfig {
    /// The paper's guidance: plain LOS (eq 16, no drift compensation) on straight legs switching at the
    /// waypoints' circles of acceptance on horizontal position alone (no `depth_first`); the other defaults
    /// unchanged (projection mode, reference shaping, the 3-D acceptance of the last waypoint).
    pub fn paper() -> Self {
        Self { drift: Drift::None, turns: Turns::Switch, depth_first: false, ..Self::default() }
    }

    /// Applies the named configuration `name` (one of [`PRESETS`]) to the laws of `self`, keeping its
    /// gains: the drift law and the turns. Unknown names are an error naming the field `guidance`.
    pub fn with_preset(self, name: &str) -> Result<Self> {
        let (drift, turns) = match name {
            "default" => (Drift::Sideslip, Turns::Fillet),
            "paper" => (Drift::None, Turns::Switch),
            "los" => (Drift::None, Turns::Fillet),
            "ilos" => (Drift::Ilos, Turns::Fillet),
            "alos" => (Drift::Alos, Turns::Fillet),
            "current" => (Drift::Current, Turns::Fillet),
            _ => {
                return Err(Error::param(
                    "guidance",
                    "unknown guidance: expected one of default, paper, los, ilos, alos, current",
                ))
            }
        };
        // The paper switches legs on horizontal position alone; the other laws keep `depth_first` as set.
        let depth_first = self.depth_first && name != "paper";
        Ok(Self { drift, turns, depth_first, ..self })
    }

    /// The drift law's parameters.
    pub fn drift_params(&self) -> DriftParams {
        DriftParams {
            law: self.drift,
            integral_gain: self.integral_gain,
            crab_adaptation_gain: self.crab_adaptation_gain,
            crab_max: self.crab_max,
            sideslip_time_constant: self.sideslip_time_constant,
            current_observer_gain: self.current_observer_gain,
            current_gate_rate: self.current_gate_rate,
        }
    }

    /// Checks every parameter: speeds, look-ahead, gains and limits positive; `u_d <= u_max`;
    /// `0 < cos_min <= 1`; acceptance radius and derivative time constant not negative;
    /// `max_target_lead` positive.
    pub fn validate(&self) -> Result<()> {
        positive("guidance.u_d", self.u_d)?;
        positive("guidance.lookahead", self.lookahead)?;
        // Eqs 16 and 20 divide by Delta^2 + y_e^2: a look-ahead whose square underflows gives NaN at once.
        if self.lookahead < MIN_LOOKAHEAD {
            return Err(Error::param("guidance.lookahead", "must be at least 0.001 m (eq 16 divides by Delta^2)"));
        }
        positive("guidance.gamma1", self.gamma1)?;
        positive("guidance.gamma2", self.gamma2)?;
        positive("guidance.gamma3", self.gamma3)?;
        positive("guidance.u_max", self.u_max)?;
        positive("guidance.w_max", self.w_max)?;
        positive("guidance.r_max", self.r_max)?;
        if self.u_d > self.u_max {
            return Err(Error::param("guidance.u_d", "must not exceed guidance.u_max"));
        }
        positive("guidance.cos_min", self.cos_min)?;
        if self.cos_min > 1.0 {
            return Err(Error::param("guidance.cos_min", "must be at most 1"));
        }
        non_negative("guidance.acceptance_radius", self.acceptance_radius)?;
        non_negative("guidance.derivative_time_constant", self.derivative_time_constant)?;
        positive("guidance.max_target_lead", self.max_target_lead)?;
        crate::error::each("guidance.rate_limits", &self.rate_limits, non_negative)?;
        positive("guidance.integral_gain", self.integral_gain)?;
        positive("guidance.crab_adaptation_gain", self.crab_adaptation_gain)?;
        positive("guidance.crab_max", self.crab_max)?;
        if self.crab_max >= core::f64::consts::FRAC_PI_2 {
            return Err(Error::param("guidance.crab_max", "must be below pi/2 (a crab angle in radians)"));
        }
        non_negative("guidance.sideslip_time_constant", self.sideslip_time_constant)?;
        positive("guidance.current_observer_gain", self.current_observer_gain)?;
        positive("guidance.current_gate_rate", self.current_gate_rate)?;
        non_negative("guidance.lookahead_min", self.lookahead_min)?;
        if self.lookahead_min > 0.0 && self.lookahead_min < MIN_LOOKAHEAD {
            return Err(Error::param("guidance.lookahead_min", "must be 0 (off) or at least 0.001 m"));
        }
        if self.lookahead_min > self.lookahead {
            return Err(Error::param("guidance.lookahead_min", "must not exceed guidance.lookahead"));
        }
        non_negative("guidance.lookahead_decay", self.lookahead_decay)?;
        positive("guidance.turn_radius", self.turn_radius)?;
        non_negative("guidance.turn_transition", self.turn_transition)?;
        positive("guidance.depth_acceptance", self.depth_acceptance)?;
        if self.turns == Turns::Fillet && self.mode == GuidanceMode::Target {
            return Err(Error::param(
                "guidance.turns",
                "fillet turns need mode = \"projection\"; the target mode (the paper's moving desired point) \
                 switches at the waypoints: set turns = \"switch\"",
            ));
        }
        Ok(())
    }
}

/// What the guidance hands to the controller and to the log at one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GuidanceOutput {
    /// Surge reference `u_r` [m/s] (from `U_r`, eq 13).
    pub u_r: f64,
    /// Heave reference `w_r` [m/s] (eq 14).
    pub w_r: f64,
    /// Yaw-rate reference `r_r` [rad/s] (eq 20).
    pub r_r: f64,
    /// Filtered derivative of `[u_r, w_r, r_r]`; reset to zero at a segment switch and at the first update.
    pub x_r_dot: Vector3<f64>,
    /// Desired heading `psi_d` [rad] in `(-pi, pi]` (eq 16).
    pub psi_d: f64,
    /// Path tangent angle of the active segment [rad].
    pub psi_p: f64,
    /// Along-track error [m] (eq 8; 0 in projection mode): positive when the vehicle is ahead.
    pub x_e: f64,
    /// Cross-track error [m] (eq 8): positive when the vehicle is to starboard of the path direction.
    pub y_e: f64,
    /// Vertical error `z - z_d` [m] (eq 8): positive when the vehicle is too deep.
    pub z_e: f64,
    /// Heading error `psi_e = ssa(psi - psi_d)` [rad] (below eq 17).
    pub psi_e: f64,
    /// Index of the active segment.
    pub segment: usize,
    /// Vehicle's path coordinate [m]: `arclength(segment)` + along-track position of its projection on
    /// the active segment (negative along-track positions allowed).
    pub s: f64,
    /// The vehicle has reached the final waypoint in 3-D: horizontally (its circle of acceptance, or past
    /// it along-track) and within `depth_acceptance` of its depth (sticky until [`LosGuidance::reset`]).
    pub finished: bool,
    /// The vehicle hovers (surge reference 0) to reach a depth: the depth of a leg before flying it
    /// (`depth_first`), or the last waypoint's depth once it is there horizontally.
    pub holding: bool,
    /// The active segment changed at this update.
    pub switched: bool,
}

/// LOS look-ahead guidance along a [`Path`] on the waypoint storage `W` (eqs 8-20). A plain value: no
/// allocation, no panics.
#[derive(Clone, Debug, PartialEq)]
pub struct LosGuidance<W> {
    config: GuidanceConfig,
    path: Path<W>,
    /// Active segment.
    segment: usize,
    /// Its geometry (`path.segment(segment)`), its tangent and slope.
    seg: Leg,
    /// Horizontal arclength at its start (`path.arclength(segment)`, kept as a running sum).
    seg_s0: f64,
    /// Target mode: horizontal arclength of the virtual target.
    s_d: f64,
    /// Whether `update` has run since construction or `reset`.
    started: bool,
    finished: bool,
    /// The vehicle has reached the final waypoint horizontally (sticky).
    arrived: bool,
    /// Hovering at the start of a leg until the leg's depth is reached (`depth_first`).
    leg_hold: bool,
    /// Previous references, for the filtered derivative.
    x_r_prev: Vector3<f64>,
    /// The drift law's state.
    drift: DriftState,
    /// Filtered derivative state.
    x_r_dot: Vector3<f64>,
    /// The fillet at the end of the active segment (`turns = "fillet"`), if that corner has one.
    fillet: Option<Fillet>,
    /// Whether the vehicle is on that fillet's turn (spirals and arc).
    on_arc: bool,
    /// The slope of the segment after the active one (0 after the last), for the fillet's depth profile
    /// (set with `fillet`).
    slope_out: f64,
    /// The previous step's projections on that fillet's spirals, where the next ones start.
    warm: WarmStart,
}

/// A segment with its unit tangent and slope, computed once when it becomes the active one (the same
/// divisions as [`Segment::tangent`] and [`Segment::slope`], not repeated at every step).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Leg {
    seg: Segment,
    tangent: (f64, f64),
    slope: f64,
}

impl Leg {
    fn new(seg: Segment) -> Self {
        Self { seg, tangent: seg.tangent(), slope: seg.slope() }
    }

    /// [`Segment::tangent`].
    #[inline]
    fn tangent(&self) -> (f64, f64) {
        self.tangent
    }

    /// [`Segment::slope`].
    #[inline]
    fn slope(&self) -> f64 {
        self.slope
    }
}

impl core::ops::Deref for Leg {
    type Target = Segment;
    #[inline]
    fn deref(&self) -> &Segment {
        &self.seg
    }
}

/// Vehicle position relative to one segment, in that segment's path frame.
#[derive(Clone, Copy)]
struct Local {
    /// Along-track coordinate of the vehicle from the segment's start [m].
    along: f64,
    /// Cross-track coordinate [m], positive to starboard.
    cross: f64,
}

/// Horizontal distance from `(x, y)` to the end waypoint of `seg` [m] (for the circle of acceptance: only
/// evaluated where a test needs it).
#[inline]
fn dist_end(seg: &Segment, x: f64, y: f64) -> f64 {
    let (ex, ey) = (x - seg.end.x, y - seg.end.y);
    sqrt(ex * ex + ey * ey)
}

/// The path frame at the desired point, wherever it lies (straight segment or fillet turn).
#[derive(Clone, Copy)]
struct Geometry {
    /// Path tangent angle [rad].
    psi_p: f64,
    /// Its rate along the vehicle's motion [rad/s] (0 on a straight segment).
    psi_p_dot: f64,
    /// Along-track error [m] (eq 8).
    x_e: f64,
    /// Cross-track error [m] (eq 8), positive to starboard.
    y_e: f64,
    /// Its rate along the vehicle's motion [m/s].
    y_e_dot: f64,
    /// Desired depth [m] and its rate [m/s].
    z_d: f64,
    w_d: f64,
    /// The vehicle's path coordinate on the waypoint polyline [m].
    s: f64,
}

impl Geometry {
    /// On segment `seg` (starting at polyline arclength `s0`), with the desired point at horizontal
    /// arclength `along_d` from its start (eq 8).
    fn straight(seg: &Leg, s0: f64, loc: &Local, along_d: f64, w_d: f64, vel: (f64, f64)) -> Self {
        let (x_dot, y_dot) = vel;
        let (c_p, s_p) = seg.tangent();
        Self {
            psi_p: seg.psi_p,
            psi_p_dot: 0.0,
            x_e: loc.along - along_d,
            y_e: loc.cross,
            // Eq 9-10: the desired point moves along the tangent.
            y_e_dot: -x_dot * s_p + y_dot * c_p,
            z_d: seg.start.z + along_d * seg.slope(),
            w_d,
            s: s0 + loc.along,
        }
    }

    /// On the fillet turn `f` at `corner`, where the vehicle is `a`. The path coordinate maps the turn
    /// linearly onto the polyline's `[-T_in, T_out]` about the corner, so that `s` stays the waypoint polyline's
    /// arclength (turn windows and progress are measured on it); the depth follows the incoming segment's
    /// profile before the corner and the outgoing one's after it.
    fn arc(corner: &Corner, f: &Fillet, a: &ArcLocal, u_d: f64) -> Self {
        let frac = a.fraction.clamp(0.0, 1.0);
        let rel = frac * (f.tangent_length + f.exit_tangent_length) - f.tangent_length;
        let slope = if rel < 0.0 { corner.slope_in } else { corner.slope_out };
        Self {
            psi_p: a.psi_p,
            psi_p_dot: a.psi_p_dot,
            x_e: 0.0,
            y_e: a.y_e,
            y_e_dot: a.y_e_dot,
            z_d: corner.z + rel * slope,
            w_d: u_d * slope,
            s: corner.s + rel,
        }
    }
}

/// The waypoint a fillet rounds: its polyline arclength [m], depth [m] and the slopes of the segments
/// before and after it.
#[derive(Clone, Copy)]
struct Corner {
    s: f64,
    z: f64,
    slope_in: f64,
    slope_out: f64,
}

fn local(seg: &Leg, x: f64, y: f64) -> Local {
    let (c, s) = seg.tangent();
    let (dx, dy) = (x - seg.start.x, y - seg.start.y);
    Local {
        // Eq 8 with (x_d, y_d) = segment start.
        along: dx * c + dy * s,
        cross: -dx * s + dy * c,
    }
}

impl<W: AsRef<[[f64; 3]]>> LosGuidance<W> {
    /// Validates `config` and builds the guidance for `path`.
    pub fn new(config: GuidanceConfig, path: Path<W>) -> Result<Self> {
        config.validate()?;
        let seg =
            path.segment(0).ok_or(Error::InvalidPath { index: 0, reason: "a path needs at least two waypoints" })?;
        Ok(Self {
            config,
            path,
            segment: 0,
            seg: Leg::new(seg),
            seg_s0: 0.0,
            s_d: 0.0,
            started: false,
            finished: false,
            arrived: false,
            leg_hold: false,
            x_r_prev: Vector3::zeros(),
            drift: DriftState::default(),
            x_r_dot: Vector3::zeros(),
            fillet: None,
            on_arc: false,
            slope_out: 0.0,
            warm: WarmStart::default(),
        })
    }

    /// Back to the start of the path: first segment, target re-placed at the next update, derivative
    /// filter cleared, not finished.
    pub fn reset(&mut self) {
        self.segment = 0;
        if let Some(seg) = self.path.segment(0) {
            self.seg = Leg::new(seg);
        }
        self.seg_s0 = 0.0;
        self.s_d = 0.0;
        self.started = false;
        self.finished = false;
        self.arrived = false;
        self.leg_hold = false;
        self.x_r_prev = Vector3::zeros();
        self.drift.reset();
        self.x_r_dot = Vector3::zeros();
        self.fillet = None;
        self.on_arc = false;
        self.slope_out = 0.0;
        self.warm = WarmStart::default();
    }

    /// The fillet at the end of the active segment, when the legs are joined by fillet turns, written over
    /// the previous one (its tables built in place), and the next segment's slope (0 after the last): at the
    /// first update and at every switch.
    fn ahead(fillet: &mut Option<Fillet>, slope_out: &mut f64, path: &Path<W>, cfg: &GuidanceConfig, corner: usize) {
        *slope_out = path.segment(corner).map_or(0.0, |n| n.slope());
        let (radius, transition) = (cfg.turn_radius, cfg.turn_transition);
        match (cfg.turns, fillet.as_mut()) {
            (Turns::Switch, _) => *fillet = None,
            (Turns::Fillet, Some(f)) => {
                if !f.rebuild(path, corner, radius, transition) {
                    *fillet = None;
                }
            }
            (Turns::Fillet, None) => *fillet = Fillet::at(path, corner, radius, transition),
        }
    }

    /// The drift law's state (crab-angle estimate, ILOS integral, current estimate).
    pub fn drift_state(&self) -> &DriftState {
        &self.drift
    }

    /// Whether the desired point is on a fillet turn (between two legs).
    pub fn on_arc(&self) -> bool {
        self.on_arc
    }

    /// The path being followed.
    pub fn path(&self) -> &Path<W> {
        &self.path
    }

    /// The configuration.
    pub fn config(&self) -> &GuidanceConfig {
        &self.config
    }

    /// Target mode: horizontal arclength of the virtual target [m] (meaningless in projection mode).
    pub fn target_arclength(&self) -> f64 {
        self.s_d
    }

    /// The active segment's index.
    pub fn active_segment(&self) -> usize {
        self.segment
    }

    /// Whether the vehicle has reached the last waypoint horizontally (it may still be off its depth, and
    /// the path then not complete).
    pub fn arrived(&self) -> bool {
        self.arrived
    }

    /// One guidance step at time `t` [s] (unused by the LOS law itself), `dt` [s] the guidance period
    /// (the time since the previous update), `eta = [x, y, z, phi, theta, psi]` and
    /// `nu = [u, v, w, p, q, r]` as measured.
    ///
    /// A non-positive or non-finite `dt` is treated as no time elapsed (the target does not move and
    /// the derivative filter holds).
    pub fn update(&mut self, t: f64, dt: f64, eta: &Vector6<f64>, nu: &Vector6<f64>) -> GuidanceOutput {
        let _ = t;
        let cfg = &self.config;
        // eta = [x, y, z, phi, theta, psi], nu = [u, v, w, p, q, r] (nalgebra names the 6th element `b`).
        let (x, y, z, psi) = (eta.x, eta.y, eta.z, eta.b);
        let (u, v) = (nu.x, nu.y);
        let dt_ok = dt > 0.0 && dt < f64::INFINITY; // finite and positive
        let last = self.path.num_segments().saturating_sub(1);
        let first = !self.started;
        let mut switched = false;

        let mut loc = local(&self.seg, x, y);

        // Horizontal velocity in NED (eq 6).
        let (cpsi, spsi) = (cos(psi), sin(psi));
        let x_dot = u * cpsi - v * spsi;
        let y_dot = u * spsi + v * cpsi;

        // --- Desired point and segment switching.
        let geo = match cfg.mode {
            GuidanceMode::Target => {
                if first {
                    // The target starts at the vehicle's projection on the first segment, clamped to it.
                    self.s_d = self.seg_s0 + loc.along.clamp(0.0, self.seg.length_xy);
                } else if dt_ok && !self.leg_hold {
                    // The target moves at U_d (it waits while the vehicle hovers to reach a leg's depth) (eq 10: U_d = sqrt(x_d_dot^2 + y_d_dot^2)), but waits when it
                    // is `max_target_lead` ahead of the vehicle's projection (never moving back).
                    let s_vehicle = self.seg_s0 + loc.along;
                    let advanced = (self.s_d + cfg.u_d * dt).min(s_vehicle + cfg.max_target_lead);
                    self.s_d = advanced.max(self.s_d).min(self.path.total_length());
                }
                // Switch when the target passes the end of its segment (bounded: at most all segments once).
                while self.segment < last && self.s_d >= self.seg_s0 + self.seg.length_xy {
                    let Some(next) = self.path.segment(self.segment + 1) else {
                        break;
                    };
                    self.seg_s0 += self.seg.length_xy;
                    self.segment += 1;
                    self.seg = Leg::new(next);
                    switched = true;
                }
                if switched {
                    loc = local(&self.seg, x, y);
                }
                let sigma = (self.s_d - self.seg_s0).clamp(0.0, self.seg.length_xy);
                // w_d = z_d_dot = U_d dz / length_xy along the segment; 0 once the target is parked at
                // the final waypoint.
                let parked = self.s_d >= self.path.total_length();
                let w_d = if parked { 0.0 } else { cfg.u_d * self.seg.slope() };
                Geometry::straight(&self.seg, self.seg_s0, &loc, sigma, w_d, (x_dot, y_dot))
            }
            GuidanceMode::Projection => {
                if first {
                    self.on_arc = false;
                    Self::ahead(&mut self.fillet, &mut self.slope_out, &self.path, cfg, self.segment + 1);
                    self.warm = WarmStart::default();
                }
                // Switch on the vehicle's along-track progress or its entering the circle of acceptance; with
                // a fillet at the segment's end, enter the arc at its first tangent point and leave it for
                // the next segment at the second. Bounded: each pass moves forward by one arc or segment.
                let mut arc = None;
                for _ in 0..2 * self.path.num_segments() + 2 {
                    if self.on_arc {
                        let Some(f) = self.fillet.as_ref() else {
                            self.on_arc = false;
                            continue;
                        };
                        let a = f.locate_warm(x, y, x_dot, y_dot, &mut self.warm, if dt_ok { dt } else { 0.0 });
                        if a.fraction < 1.0 {
                            arc = Some(a);
                            break;
                        }
                        self.on_arc = false;
                    } else if let Some(f) = self.fillet.as_ref() {
                        if loc.along >= self.seg.length_xy - f.tangent_length {
                            self.on_arc = true;
                            continue;
                        }
                        break;
                    } else if !(loc.along >= self.seg.length_xy || dist_end(&self.seg, x, y) < cfg.acceptance_radius) {
                        break;
                    }
                    // Leave the segment (or the arc at its end) for the next segment.
                    if self.segment >= last {
                        break;
                    }
                    let Some(next) = self.path.segment(self.segment + 1) else {
                        break;
                    };
                    self.seg_s0 += self.seg.length_xy;
                    self.segment += 1;
                    self.seg = Leg::new(next);
                    loc = local(&self.seg, x, y);
                    Self::ahead(&mut self.fillet, &mut self.slope_out, &self.path, cfg, self.segment + 1);
                    self.warm = WarmStart::default();
                    switched = true;
                }
                if let (Some(a), Some(f)) = (arc, self.fillet.as_ref()) {
                    let corner = Corner {
                        s: self.seg_s0 + self.seg.length_xy,
                        z: self.seg.end.z,
                        slope_in: self.seg.slope(),
                        slope_out: self.slope_out,
                    };
                    Geometry::arc(&corner, f, &a, cfg.u_d)
                } else {
                    // The desired point is the projection: x_e = 0. Its depth is clamped to the segment;
                    // it moves with the vehicle's along-track speed, nominally U_d, so
                    // w_d = U_d dz / length_xy inside the segment (0 where the clamped depth does not
                    // change).
                    let inside = loc.along >= 0.0 && loc.along <= self.seg.length_xy;
                    let w_d = if inside { cfg.u_d * self.seg.slope() } else { 0.0 };
                    let s0 = self.seg_s0;
                    let along_d = loc.along.clamp(0.0, self.seg.length_xy);
                    let mut g = Geometry::straight(&self.seg, s0, &loc, along_d, w_d, (x_dot, y_dot));
                    g.x_e = 0.0;
                    g
                }
            }
        };
        let psi_p = geo.psi_p;
        let (x_e, y_e) = (geo.x_e, geo.y_e);
        let (mut z_e, mut w_d) = (z - geo.z_d, geo.w_d);

        // --- End of the mission, in 3-D: the vehicle passes the final waypoint on the last segment or enters
        // its circle of acceptance (arrived), then is within `depth_acceptance` of its depth; in between it
        // hovers there holding that depth. Afterwards the last segment's line keeps being followed.
        if self.segment == last
            && (loc.along >= self.seg.length_xy || dist_end(&self.seg, x, y) < cfg.acceptance_radius)
        {
            self.arrived = true;
        }
        let mut hold = false;
        if self.arrived && !self.finished {
            z_e = z - self.seg.end.z;
            w_d = 0.0;
            if z_e.abs() <= cfg.depth_acceptance {
                self.finished = true;
            } else {
                hold = true;
            }
        }
        // --- Depth first: a leg that starts with the vehicle off its depth is flown once the depth is reached;
        // until then the vehicle hovers, the desired point waits (w_d = 0) and the depth loop (eq 14) closes
        // the error.
        if cfg.depth_first && !self.arrived && (first || switched) && z_e.abs() > cfg.depth_acceptance {
            self.leg_hold = true;
        }
        if self.leg_hold {
            if z_e.abs() <= cfg.depth_acceptance || self.arrived {
                self.leg_hold = false;
            } else {
                hold = true;
                w_d = 0.0;
            }
        }

        // --- Heading (eq 16) and its exact derivative. On a straight segment psi_p is constant, so
        // psi_d_dot = d/dt atan(-y_e/Delta) = -Delta y_e_dot / (Delta^2 + y_e^2), with y_e_dot from eq 9-10:
        // the desired point moves along the tangent, so y_e_dot = -x_dot sin(psi_p) + y_dot cos(psi_p) with
        // the horizontal kinematics of eq 6. On a fillet turn psi_p turns with the projection, and its rate
        // psi_p_dot is added (curved-path LOS; see `fillet`).
        // Look-ahead distance: constant (eq 16), or time-varying in y_e (`lookahead_min` > 0) with its rate.
        let (delta, delta_rate_per_y_e) = if cfg.lookahead_min > 0.0 && cfg.lookahead_min < cfg.lookahead {
            let span = cfg.lookahead - cfg.lookahead_min;
            let decay = exp(-cfg.lookahead_decay * y_e * y_e);
            (span * decay + cfg.lookahead_min, -2.0 * cfg.lookahead_decay * y_e * span * decay)
        } else {
            (cfg.lookahead, 0.0)
        };
        // Drift compensation: psi_d = psi_p - beta + atan(-y_s / Delta) (see `drift`).
        let y_e_dot = geo.y_e_dot;
        let drift = self.drift.step(
            &cfg.drift_params(),
            &DriftInput {
                y_e,
                delta,
                psi,
                psi_p,
                psi_p_dot: geo.psi_p_dot,
                u,
                v,
                r: nu.b,
                on_arc: self.on_arc,
                first,
                restart: first || switched,
                dt,
            },
        );
        let y_s = drift.y_s;
        let chi_rel = atan(-y_s / delta); // psi_d - psi_p + beta, in (-pi/2, pi/2)
        let psi_d = wrap_angle(psi_p - drift.beta + chi_rel);
        let psi_e = wrap_angle(psi - psi_d);
        // d/dt atan(-y_s / Delta) = -(Delta y_s_dot - y_s Delta_dot) / (Delta^2 + y_s^2), Delta_dot = dDelta/dy_e y_e_dot.
        let delta_dot = delta_rate_per_y_e * y_e_dot;
        let psi_d_dot = geo.psi_p_dot
            - drift.beta_dot
            - (delta * (y_e_dot + drift.y_s_rate_extra) - y_s * delta_dot) / (delta * delta + y_s * y_s);

        // --- Speed (eq 13). cos(atan(a)) = 1/sqrt(1 + a^2) exactly, clamped to >= cos_min.
        let cos_rel = (delta / sqrt(delta * delta + y_s * y_s)).max(cfg.cos_min);
        let u_big_r = match cfg.speed_law {
            SpeedLaw::Corrected => (cfg.u_d - cfg.gamma1 * x_e) / cos_rel,
            SpeedLaw::Paper => cfg.u_d / cos_rel - cfg.gamma1 * x_e,
        };
        // Hovering to reach a depth: no horizontal speed.
        let u_big_r = if hold { 0.0 } else { sat(u_big_r, 0.0, cfg.u_max) };
        let u_r = if cfg.subtract_sway { sqrt((u_big_r * u_big_r - v * v).max(0.0)) } else { u_big_r };

        // --- Depth rate (eq 14) and yaw rate (eq 20), saturated.
        let w_r = sat(w_d - cfg.gamma2 * z_e, -cfg.w_max, cfg.w_max);
        let r_r = sat(psi_d_dot - cfg.gamma3 * psi_e, -cfg.r_max, cfg.r_max);

        // --- Reference shaping: rate limits on [u_r, w_r, r_r] (see `rate_limits`). At the first update the
        // shaped reference starts from the measured [u, w, r] (bumpless start).
        let raw = Vector3::new(u_r, w_r, r_r);
        let measured = Vector3::new(u, nu.z, nu.b);
        let mut x_r = raw;
        let shaping = cfg.rate_limits.iter().any(|&l| l > 0.0);
        for ((((xk, &limit), &rk), &mk), &pk) in
            x_r.iter_mut().zip(cfg.rate_limits.iter()).zip(raw.iter()).zip(measured.iter()).zip(self.x_r_prev.iter())
        {
            if limit > 0.0 {
                let prev = if first { mk } else { pk };
                let step = if dt_ok { limit * dt } else { 0.0 };
                *xk = sat(rk, prev - step, prev + step);
            }
        }
        // --- Filtered derivative of X_r: s/(T_f s + 1) by backward Euler,
        // d_k = (T_f d_{k-1} + X_k - X_{k-1}) / (T_f + dt). Reset at the first update; without shaping also at
        // a switch, where X_r steps: a step is not differentiated. Shaped references are continuous with a
        // bounded slope, so their derivative needs no reset.
        if first || (switched && !shaping) {
            self.x_r_dot = Vector3::zeros();
        } else if dt_ok {
            let tf = cfg.derivative_time_constant;
            self.x_r_dot = (self.x_r_dot * tf + (x_r - self.x_r_prev)) / (tf + dt);
        }
        self.x_r_prev = x_r;
        let (u_r, w_r, r_r) = (x_r.x, x_r.y, x_r.z);
        self.started = true;

        GuidanceOutput {
            u_r,
            w_r,
            r_r,
            x_r_dot: self.x_r_dot,
            psi_d,
            psi_p,
            x_e,
            y_e,
            z_e,
            psi_e,
            segment: self.segment,
            s: geo.s,
            finished: self.finished,
            holding: hold,
            switched,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::ssa;
    use core::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    /// The paper's laws without reference shaping: what eqs 13-20 say, for the tests of those equations.
    fn raw() -> GuidanceConfig {
        GuidanceConfig { rate_limits: [0.0; 3], ..GuidanceConfig::paper() }
    }

    /// A path owning its two waypoints (fixed capacity).
    type Line = [[f64; 3]; 2];

    fn straight(psi_p: f64) -> Path<Line> {
        let (c, s) = (cos(psi_p), sin(psi_p));
        Path::new([[0.0, 0.0, 5.0], [100.0 * c, 100.0 * s, 5.0]]).unwrap()
    }

    fn guidance<W: AsRef<[[f64; 3]]>>(mode: GuidanceMode, path: Path<W>) -> LosGuidance<W> {
        LosGuidance::new(GuidanceConfig { mode, ..raw() }, path).unwrap()
    }

    fn eta(x: f64, y: f64, z: f64, psi: f64) -> Vector6<f64> {
        Vector6::new(x, y, z, 0.0, 0.0, psi)
    }

    fn field_of(r: Result<()>) -> &'static str {
        match r {
            Err(Error::InvalidParameter { field, .. }) => field,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    #[test]
    fn config_validation_names_the_field() {
        assert!(GuidanceConfig::default().validate().is_ok());
        let d = GuidanceConfig::default;
        assert_eq!(field_of(GuidanceConfig { u_d: 0.0, ..d() }.validate()), "guidance.u_d");
        assert_eq!(field_of(GuidanceConfig { u_d: 0.9, ..d() }.validate()), "guidance.u_d");
        assert_eq!(field_of(GuidanceConfig { lookahead: -1.0, ..d() }.validate()), "guidance.lookahead");
        assert_eq!(field_of(GuidanceConfig { gamma1: 0.0, ..d() }.validate()), "guidance.gamma1");
        assert_eq!(field_of(GuidanceConfig { gamma2: f64::NAN, ..d() }.validate()), "guidance.gamma2");
        assert_eq!(field_of(GuidanceConfig { gamma3: -0.1, ..d() }.validate()), "guidance.gamma3");
        assert_eq!(field_of(GuidanceConfig { r_max: 0.0, ..d() }.validate()), "guidance.r_max");
        assert_eq!(field_of(GuidanceConfig { w_max: f64::INFINITY, ..d() }.validate()), "guidance.w_max");
        assert_eq!(field_of(GuidanceConfig { cos_min: 0.0, ..d() }.validate()), "guidance.cos_min");
        assert_eq!(field_of(GuidanceConfig { cos_min: 1.01, ..d() }.validate()), "guidance.cos_min");
        assert!(GuidanceConfig { cos_min: 1.0, ..d() }.validate().is_ok());
        assert_eq!(
            field_of(GuidanceConfig { acceptance_radius: -1.0, ..d() }.validate()),
            "guidance.acceptance_radius"
        );
        assert!(GuidanceConfig { acceptance_radius: 0.0, derivative_time_constant: 0.0, ..d() }.validate().is_ok());
        assert_eq!(
            field_of(GuidanceConfig { derivative_time_constant: -0.1, ..d() }.validate()),
            "guidance.derivative_time_constant"
        );
        assert_eq!(field_of(GuidanceConfig { max_target_lead: 0.0, ..d() }.validate()), "guidance.max_target_lead");
        let bad = GuidanceConfig { lookahead: 0.0, ..d() };
        assert!(LosGuidance::new(bad, straight(0.0)).is_err());
    }

    #[cfg(feature = "std")]
    #[test]
    fn config_toml_lowercase_enums_and_unknown_keys() {
        let c: GuidanceConfig = toml::from_str("mode = \"projection\"\nspeed_law = \"paper\"\nu_d = 0.4\n").unwrap();
        assert_eq!(c.mode, GuidanceMode::Projection);
        assert_eq!(c.speed_law, SpeedLaw::Paper);
        assert_eq!(c.u_d, 0.4);
        assert_eq!(c.lookahead, GuidanceConfig::default().lookahead);
        assert!(toml::from_str::<GuidanceConfig>("lookahed = 3.0\n").is_err());
        assert!(toml::from_str::<GuidanceConfig>("mode = \"Target\"\n").is_err());
        let back: GuidanceConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn eq8_errors_projection_mode_on_a_diagonal() {
        // Path heading north-east (psi_p = 45 deg). Starboard normal is (-sin, cos) = south-east.
        let path = Path::new(&[[0.0, 0.0, 2.0], [100.0, 100.0, 12.0]]).unwrap();
        let mut g = guidance(GuidanceMode::Projection, path);
        let h = 1.0 / 2.0_f64.sqrt();
        // 20 m along, 3 m to starboard, 1 m too deep with respect to the profile.
        let (along, cross) = (20.0, 3.0);
        let (x, y) = (along * h - cross * h, along * h + cross * h);
        let z_path = 2.0 + along * 10.0 / (100.0 * 2.0_f64.sqrt());
        let o = g.update(0.0, 0.05, &eta(x, y, z_path + 1.0, FRAC_PI_4), &Vector6::zeros());
        assert!((o.psi_p - FRAC_PI_4).abs() < 1e-12);
        assert_eq!(o.x_e, 0.0);
        assert!((o.y_e - cross).abs() < 1e-9);
        assert!((o.z_e - 1.0).abs() < 1e-9);
        assert!((o.s - along).abs() < 1e-9);
        assert_eq!(o.segment, 0);
        assert!(!o.finished && !o.switched);
    }

    #[test]
    fn eq8_errors_target_mode_and_target_lead() {
        let path = Path::new(&[[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0]]).unwrap();
        let mut g = guidance(GuidanceMode::Target, path);
        let e = eta(3.0, 1.0, 0.5, 0.0);
        let nu = Vector6::zeros();
        // First update: the target starts at the vehicle's projection.
        let o = g.update(0.0, 1.0, &e, &nu);
        assert!((g.target_arclength() - 3.0).abs() < 1e-12);
        assert!(o.x_e.abs() < 1e-12 && (o.y_e - 1.0).abs() < 1e-12 && (o.z_e - 0.5).abs() < 1e-12);
        // The target moves at U_d: a stationary vehicle falls behind (x_e < 0).
        let o = g.update(1.0, 1.0, &e, &nu);
        assert!((o.x_e + 0.5).abs() < 1e-12, "{}", o.x_e);
        // ...but never more than max_target_lead behind, and the target never crosses to the next
        // segment before the vehicle is within the lead.
        for k in 2..100 {
            let o = g.update(f64::from(k), 1.0, &e, &nu);
            assert!(o.x_e >= -5.0 - 1e-12);
            assert_eq!(o.segment, 0);
        }
        assert!((g.target_arclength() - 8.0).abs() < 1e-12);
        // Behind the target the speed law asks for more than U_d.
        let o = g.update(100.0, 1.0, &e, &nu);
        assert!(o.u_r > 0.5);
    }

    #[test]
    fn sign_conventions() {
        for &psi_p in &[0.0, 1.0, -2.5, PI] {
            let path = straight(psi_p);
            let (c, s) = (cos(psi_p), sin(psi_p));
            for &side in &[1.0, -1.0] {
                let mut g = guidance(GuidanceMode::Projection, path.clone());
                // 30 m along, 2 m to starboard (side = 1) or port (side = -1), 1 m too deep; heading on path.
                let (x, y) = (30.0 * c - side * 2.0 * s, 30.0 * s + side * 2.0 * c);
                let o = g.update(0.0, 0.05, &eta(x, y, 6.0, psi_p), &Vector6::zeros());
                assert!(o.y_e * side > 0.0, "psi_p {psi_p}, side {side}: y_e {}", o.y_e);
                // Starboard: desired heading turns to port, so the yaw-rate reference is negative.
                assert!(ssa(o.psi_d - psi_p) * side < 0.0);
                assert!(o.psi_e * side > 0.0);
                assert!(o.r_r * side < 0.0);
                assert!(o.z_e > 0.0 && o.w_r < 0.0);
            }
        }
    }

    #[test]
    fn desired_heading_stays_within_90_degrees_of_the_path() {
        let mut g = guidance(GuidanceMode::Projection, straight(0.3));
        for k in -200..=200 {
            let cross = f64::from(k) * f64::from(k).abs() * 0.05; // up to 2 km either side
            let (c, s) = (cos(0.3), sin(0.3));
            let o = g.update(0.0, 0.05, &eta(50.0 * c - cross * s, 50.0 * s + cross * c, 5.0, 0.0), &Vector6::zeros());
            let rel = ssa(o.psi_d - 0.3);
            assert!(rel.abs() < FRAC_PI_2);
            // Eq 16 exactly.
            assert!((rel - atan(-o.y_e / 3.0)).abs() < 1e-12);
            // Speed reference in range, cosine clamped: never above U_d / cos_min in projection mode.
            assert!(o.u_r >= 0.0 && o.u_r <= 0.5 / 0.8 + 1e-12);
        }
    }

    #[test]
    fn speed_laws_eq13() {
        let path = straight(0.0);
        for law in [SpeedLaw::Corrected, SpeedLaw::Paper] {
            let cfg = GuidanceConfig { mode: GuidanceMode::Target, speed_law: law, u_max: 2.0, ..raw() };
            // y_e = 1 m: cos(psi_d - psi_p) = 3 / sqrt(10) ~ 0.949 (above cos_min).
            let mut g = LosGuidance::new(cfg.clone(), path.clone()).unwrap();
            let e = eta(20.0, 1.0, 5.0, 0.0);
            let o = g.update(0.0, 1.0, &e, &Vector6::zeros());
            let c = 3.0 / sqrt(10.0);
            assert!((o.u_r - 0.5 / c).abs() < 1e-12, "x_e = 0: both laws give U_d / cos");
            let o = g.update(1.0, 1.0, &e, &Vector6::zeros()); // target 0.5 m ahead: x_e = -0.5
            let expected = match law {
                SpeedLaw::Corrected => (0.5 + 0.1 * 0.5) / c,
                SpeedLaw::Paper => 0.5 / c + 0.1 * 0.5,
            };
            assert!((o.u_r - expected).abs() < 1e-12, "{law:?}: {} vs {expected}", o.u_r);
        }
        // Far off the path the cosine is clamped at cos_min; far behind the target U_r saturates at u_max.
        let mut g = guidance(GuidanceMode::Projection, path.clone());
        let o = g.update(0.0, 0.05, &eta(20.0, 40.0, 5.0, 0.0), &Vector6::zeros());
        assert!((o.u_r - 0.5 / 0.8).abs() < 1e-12);
        let cfg = GuidanceConfig { mode: GuidanceMode::Target, max_target_lead: 50.0, ..raw() };
        let mut g = LosGuidance::new(cfg, path).unwrap();
        let e = eta(1.0, 0.0, 5.0, 0.0);
        let mut o = g.update(0.0, 1.0, &e, &Vector6::zeros());
        for k in 1..60 {
            o = g.update(f64::from(k), 1.0, &e, &Vector6::zeros());
        }
        assert!(o.x_e < -20.0);
        assert_eq!(o.u_r, 0.7);
    }

    #[test]
    fn subtract_sway_keeps_horizontal_speed() {
        let cfg = GuidanceConfig { subtract_sway: true, mode: GuidanceMode::Projection, ..raw() };
        let mut g = LosGuidance::new(cfg, straight(0.0)).unwrap();
        let nu = Vector6::new(0.4, 0.3, 0.0, 0.0, 0.0, 0.0);
        let o = g.update(0.0, 0.05, &eta(10.0, 0.0, 5.0, 0.0), &nu);
        // U_r = U_d on the path; u_r^2 + v^2 = U_r^2.
        assert!((o.u_r * o.u_r + 0.09 - 0.25).abs() < 1e-12);
        let nu = Vector6::new(0.4, 0.9, 0.0, 0.0, 0.0, 0.0);
        assert_eq!(g.update(0.05, 0.05, &eta(10.0, 0.0, 5.0, 0.0), &nu).u_r, 0.0);
    }

    #[test]
    fn psi_d_dot_is_the_exact_derivative_of_eq16() {
        check_psi_d_dot(GuidanceConfig { mode: GuidanceMode::Projection, ..raw() });
    }

    /// Vehicle crossing the path obliquely (heading 0.4 rad off it, with sway): the feed-forward part of
    /// r_r (eq 20) must equal the numerical derivative of psi_d along the motion.
    fn check_psi_d_dot(cfg: GuidanceConfig) {
        let psi_p = -0.7;
        let mut g = LosGuidance::new(cfg, straight(psi_p)).unwrap();
        let (u, v, psi) = (0.5, 0.1, psi_p + 0.4);
        let nu = Vector6::new(u, v, 0.0, 0.0, 0.0, 0.0);
        let (x0, y0) = (30.0 * cos(psi_p) + 2.0 * sin(psi_p), 30.0 * sin(psi_p) - 2.0 * cos(psi_p));
        let h = 1e-5;
        let (xd, yd) = (u * cos(psi) - v * sin(psi), u * sin(psi) + v * cos(psi));
        let o0 = g.update(0.0, h, &eta(x0 - xd * h, y0 - yd * h, 5.0, psi), &nu);
        let o2 = g.update(2.0 * h, 2.0 * h, &eta(x0 + xd * h, y0 + yd * h, 5.0, psi), &nu);
        let o1 = g.update(h, h, &eta(x0, y0, 5.0, psi), &nu);
        let numeric = ssa(o2.psi_d - o0.psi_d) / (2.0 * h);
        assert!(o1.r_r.abs() < 0.45, "not saturated");
        let feed_forward = o1.r_r + 0.8 * o1.psi_e;
        assert!((feed_forward - numeric).abs() < 1e-6, "{feed_forward} vs {numeric}");
        assert!(numeric.abs() > 1e-3, "the test geometry must make psi_d move");
    }

    #[test]
    fn projection_switching_finish_and_reset() {
        let path = Path::new(&[[0.0, 0.0, 0.0], [20.0, 0.0, 0.0], [20.0, 20.0, 0.0]]).unwrap();
        let cfg = GuidanceConfig { mode: GuidanceMode::Projection, acceptance_radius: 0.0, ..raw() };
        let mut g = LosGuidance::new(cfg, path.clone()).unwrap();
        let nu = Vector6::new(0.5, 0.0, 0.0, 0.0, 0.0, 0.0);
        let o = g.update(0.0, 0.05, &eta(19.9, -1.0, 0.0, 0.0), &nu);
        assert_eq!((o.segment, o.switched), (0, false));
        assert_eq!(o.x_r_dot, Vector3::zeros(), "first update resets the derivative");
        // Passing the end of segment 0 along-track switches, resetting the derivative.
        let o = g.update(0.05, 0.05, &eta(20.1, -1.0, 0.0, 0.0), &nu);
        assert_eq!((o.segment, o.switched), (1, true));
        assert!((o.psi_p - FRAC_PI_2).abs() < 1e-12);
        assert_eq!(o.x_r_dot, Vector3::zeros());
        assert!((o.s - (20.0 - 1.0)).abs() < 1e-12, "s = arclength(1) + along on segment 1");
        assert!(!o.finished);
        // The vehicle never goes back to segment 0.
        let o = g.update(0.1, 0.05, &eta(10.0, -1.0, 0.0, 0.0), &nu);
        assert_eq!((o.segment, o.switched), (1, false));
        // Past the last waypoint: finished, and it stays so; the last segment's heading is held.
        let o = g.update(0.15, 0.05, &eta(20.5, 20.2, 0.0, FRAC_PI_2), &nu);
        assert!(o.finished && o.segment == 1);
        let o = g.update(0.2, 0.05, &eta(20.5, 25.0, 0.0, FRAC_PI_2), &nu);
        assert!(o.finished && (o.psi_p - FRAC_PI_2).abs() < 1e-12);
        g.reset();
        let o = g.update(0.0, 0.05, &eta(5.0, 0.0, 0.0, 0.0), &nu);
        assert!(!o.finished && o.segment == 0);

        // With a circle of acceptance, entering it switches before the end is passed.
        let cfg = GuidanceConfig { mode: GuidanceMode::Projection, acceptance_radius: 2.0, ..raw() };
        let mut g = LosGuidance::new(cfg, path).unwrap();
        assert_eq!(g.update(0.0, 0.05, &eta(17.5, 0.0, 0.0, 0.0), &nu).segment, 0);
        let o = g.update(0.05, 0.05, &eta(18.5, 0.5, 0.0, 0.0), &nu);
        assert_eq!((o.segment, o.switched), (1, true));
        // ...and the final circle finishes the mission.
        let o = g.update(0.1, 0.05, &eta(20.0, 18.5, 0.0, FRAC_PI_2), &nu);
        assert!(o.finished);
    }

    #[test]
    fn target_mode_switches_when_the_target_passes_the_waypoint() {
        let path = Path::new(&[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 10.0, 0.0]]).unwrap();
        let mut g = guidance(GuidanceMode::Target, path);
        let nu = Vector6::zeros();
        let e = eta(1.0, 0.0, 0.0, 0.0);
        let o = g.update(0.0, 1.0, &e, &nu);
        assert_eq!(o.segment, 0);
        let o = g.update(1.0, 1.0, &e, &nu); // s_d = 1.5
        assert_eq!((o.segment, o.switched), (0, false));
        let o = g.update(2.0, 1.0, &e, &nu); // s_d = 2.0: at the waypoint
        assert_eq!((o.segment, o.switched), (1, true));
        assert_eq!(o.x_r_dot, Vector3::zeros());
        // Errors now in segment 1's frame (heading east): the vehicle 1 m south of the corner is level
        // with the target and to starboard.
        assert!(o.x_e.abs() < 1e-12 && (o.y_e - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_dt_does_not_move_the_target_or_produce_nan() {
        let mut g = guidance(GuidanceMode::Target, straight(0.0));
        let e = eta(10.0, 1.0, 5.0, 0.0);
        g.update(0.0, 0.05, &e, &Vector6::zeros());
        let s0 = g.target_arclength();
        for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let o = g.update(0.0, dt, &e, &Vector6::zeros());
            assert_eq!(g.target_arclength(), s0);
            assert!(o.x_r_dot.iter().all(|d| d.is_finite()));
            assert!(o.u_r.is_finite() && o.r_r.is_finite() && o.w_r.is_finite());
        }
    }

    #[test]
    fn shaped_references_are_continuous_with_bounded_slope_across_switches() {
        // A 90-degree corner: the raw r_r steps to r_max at the switch; the shaped one ramps.
        let path = Path::new(&[[0.0, 0.0, 5.0], [20.0, 0.0, 5.0], [20.0, 20.0, 5.0]]).unwrap();
        let cfg = GuidanceConfig::default();
        let limits = cfg.rate_limits;
        let mut g = LosGuidance::new(cfg, path).unwrap();
        let dt = 0.05;
        let (mut x, mut y, mut psi) = (0.0f64, 0.0f64, 0.0f64);
        let mut prev: Option<Vector3<f64>> = None;
        let mut switched = false;
        for k in 0..2000 {
            let nu = Vector6::new(0.5, 0.0, 0.0, 0.0, 0.0, 0.0);
            let out = g.update(f64::from(k) * dt, dt, &eta(x, y, 5.0, psi), &nu);
            switched |= out.switched;
            let xr = Vector3::new(out.u_r, out.w_r, out.r_r);
            if let Some(p) = prev {
                for c in 0..3 {
                    assert!((xr[c] - p[c]).abs() <= limits[c] * dt * (1.0 + 1e-12), "channel {c} jumps at step {k}");
                    assert!(out.x_r_dot[c].abs() <= limits[c] * (1.0 + 1e-9), "X_r_dot[{c}] beyond its rate limit");
                }
            }
            prev = Some(xr);
            // Ideal inner loop on the shaped references.
            psi += out.r_r * dt;
            x += 0.5 * cos(psi) * dt;
            y += 0.5 * sin(psi) * dt;
        }
        assert!(switched, "the corner was never reached");
    }

    /// Ideal inner loop (the vehicle follows `U_r` and `r_r` exactly) with a constant sideslip `v`: plain
    /// LOS (eq 16) settles at the cross-track offset where `U sin(psi_d - psi_p) + v cos(...) = 0`, i.e.
    /// `y_e = Delta v / U` to first order; ILOS drives it to zero (docs/pitfalls.md, sideslip).
    fn settle_with_sideslip(drift: Drift, v: f64) -> f64 {
        let path = Path::new(&[[0.0, 0.0, 5.0], [2000.0, 0.0, 5.0]]).unwrap();
        let cfg = GuidanceConfig { drift, integral_gain: 1.0, ..raw() };
        let mut g = LosGuidance::new(cfg, path).unwrap();
        let dt = 0.05;
        let (mut x, mut y, mut psi, mut u) = (0.0f64, 0.0f64, 0.0f64, 0.5f64);
        let mut y_e = 0.0;
        for k in 0..12_000 {
            let nu = Vector6::new(u, v, 0.0, 0.0, 0.0, 0.0);
            let out = g.update(f64::from(k) * dt, dt, &eta(x, y, 5.0, psi), &nu);
            y_e = out.y_e;
            u = out.u_r;
            psi += out.r_r * dt;
            x += (u * cos(psi) - v * sin(psi)) * dt;
            y += (u * sin(psi) + v * cos(psi)) * dt;
        }
        y_e
    }

    #[test]
    fn ilos_removes_the_sideslip_offset_that_los_leaves() {
        let v = 0.05; // a steady sway of 0.05 m/s to starboard, 10 % of U_d
        let los = settle_with_sideslip(Drift::None, v);
        let ilos = settle_with_sideslip(Drift::Ilos, v);
        // LOS: the offset of y_e = Delta tan(asin(v / U)) ~ 3 * 0.1 = 0.3 m to starboard.
        let expected = 3.0 * (v / 0.5) / (1.0 - (v / 0.5) * (v / 0.5)).sqrt();
        assert!((los - expected).abs() < 0.05 * expected, "LOS offset {los}, expected {expected}");
        assert!(ilos.abs() < 1e-3, "ILOS should remove the offset, left {ilos}");
    }

    #[test]
    fn alos_removes_the_sideslip_offset_and_estimates_the_crab_angle() {
        let v = 0.05;
        let path = Path::new(&[[0.0, 0.0, 5.0], [2000.0, 0.0, 5.0]]).unwrap();
        let cfg = GuidanceConfig { drift: Drift::Alos, crab_adaptation_gain: 0.05, ..raw() };
        let mut g = LosGuidance::new(cfg, path).unwrap();
        let dt = 0.05;
        let (mut x, mut y, mut psi, mut u) = (0.0f64, 0.0f64, 0.0f64, 0.5f64);
        let mut out = GuidanceOutput::default();
        for k in 0..12_000 {
            let nu = Vector6::new(u, v, 0.0, 0.0, 0.0, 0.0);
            out = g.update(f64::from(k) * dt, dt, &eta(x, y, 5.0, psi), &nu);
            u = out.u_r;
            psi += out.r_r * dt;
            x += (u * cos(psi) - v * sin(psi)) * dt;
            y += (u * sin(psi) + v * cos(psi)) * dt;
        }
        assert!(out.y_e.abs() < 1e-3, "ALOS should remove the offset, left {}", out.y_e);
        // On the path the course is the path's: psi + beta = psi_p, with the sideslip beta = atan(v / u).
        let beta = crate::math::atan2(v, u);
        assert!((g.drift.beta_hat - beta).abs() < 1e-3, "beta_hat {} vs the crab angle {beta}", g.drift.beta_hat);
        assert!((ssa(psi + beta)).abs() < 1e-3, "heading {psi} does not cancel the crab angle");
    }

    #[test]
    fn psi_d_dot_is_exact_with_a_time_varying_lookahead() {
        // As psi_d_dot_is_the_exact_derivative_of_eq16, with Delta(y_e) varying (Lekkas and Fossen 2014).
        let cfg = GuidanceConfig { mode: GuidanceMode::Projection, lookahead_min: 1.0, lookahead_decay: 0.3, ..raw() };
        check_psi_d_dot(cfg.clone());
        let nu = Vector6::new(0.5, 0.1, 0.0, 0.0, 0.0, 0.0);
        // Far from the path the look-ahead shrinks towards Delta_min: steeper than with a constant Delta.
        let mut fixed = guidance(GuidanceMode::Projection, straight(0.0));
        let mut varying = LosGuidance::new(cfg, straight(0.0)).unwrap();
        let e = eta(30.0, 4.0, 5.0, 0.0);
        let (a, b) = (fixed.update(0.0, 0.05, &e, &nu), varying.update(0.0, 0.05, &e, &nu));
        assert!(b.psi_d < a.psi_d && a.psi_d < 0.0, "varying {} vs fixed {}", b.psi_d, a.psi_d);
        // And psi_d stays within ±90° of the tangent (eq 16's property holds for any Delta > 0).
        assert!(b.psi_d > -FRAC_PI_2);
    }
}
