//! Line-of-sight look-ahead guidance (paper eqs 8-20; DESIGN §3.4, §7).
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
//! Per-step cost is O(1): the path's segment data are precomputed, and the active segment only moves
//! forward.

use nalgebra::{Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::{non_negative, positive, Error, Result};
use crate::guidance::path::{Path, Segment};
use crate::math::{atan, cos, sat, sin, sqrt, ssa};

/// Where the desired point of eq 8 is placed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GuidanceMode {
    /// A virtual target moves along the path at `U_d` (the paper's reading of eqs 8-13); the active
    /// segment is the target's and switches when the target passes the segment's end.
    #[default]
    Target,
    /// The desired point is the vehicle's orthogonal projection on the active segment, so `x_e = 0`;
    /// the segment switches when the vehicle's along-track progress passes the segment's end or the
    /// vehicle enters the circle of acceptance of the end waypoint.
    Projection,
}

/// Which form of the speed law (eq 13) is used.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpeedLaw {
    /// `U_r = (U_d - gamma1 x_e) / cos(psi_d - psi_p)`: what eq 12 actually gives, since with
    /// `U = U_r` the `x_e` term of eq 12 becomes exactly `-gamma1 x_e^2` (DESIGN §3.4). Default.
    #[default]
    Corrected,
    /// `U_r = U_d / cos(psi_d - psi_p) - gamma1 x_e`, as printed in eq 13.
    Paper,
}

/// Parameters of the LOS guidance (TOML table `[guidance]`). Defaults: DESIGN §4.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuidanceConfig {
    /// Placement of the desired point: `"target"` (default, the paper's) or `"projection"`.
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
    /// turn and widen it (DESIGN §7).
    pub max_target_lead: f64,
}

impl Default for GuidanceConfig {
    fn default() -> Self {
        Self {
            mode: GuidanceMode::Target,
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
        }
    }
}

impl GuidanceConfig {
    /// Checks every parameter: speeds, look-ahead, gains and limits positive; `u_d <= u_max`;
    /// `0 < cos_min <= 1`; acceptance radius and derivative time constant not negative;
    /// `max_target_lead` positive.
    pub fn validate(&self) -> Result<()> {
        positive("guidance.u_d", self.u_d)?;
        positive("guidance.lookahead", self.lookahead)?;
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
        positive("guidance.max_target_lead", self.max_target_lead)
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
    /// The vehicle has reached the final waypoint (sticky until [`LosGuidance::reset`]).
    pub finished: bool,
    /// The active segment changed at this update.
    pub switched: bool,
}

/// LOS look-ahead guidance along a [`Path`] (eqs 8-20). A plain value: no allocation, no panics.
#[derive(Clone, Debug, PartialEq)]
pub struct LosGuidance {
    config: GuidanceConfig,
    path: Path,
    /// Active segment.
    segment: usize,
    /// Target mode: horizontal arclength of the virtual target.
    s_d: f64,
    /// Whether `update` has run since construction or `reset`.
    started: bool,
    finished: bool,
    /// Previous references, for the filtered derivative.
    x_r_prev: Vector3<f64>,
    /// Filtered derivative state.
    x_r_dot: Vector3<f64>,
}

/// Vehicle position relative to one segment, in that segment's path frame.
#[derive(Clone, Copy)]
struct Local {
    /// Along-track coordinate of the vehicle from the segment's start [m].
    along: f64,
    /// Cross-track coordinate [m], positive to starboard.
    cross: f64,
    /// Horizontal distance to the segment's end waypoint [m].
    dist_end: f64,
}

fn local(seg: &Segment, x: f64, y: f64) -> Local {
    let (c, s) = seg.tangent();
    let (dx, dy) = (x - seg.start.x, y - seg.start.y);
    let (ex, ey) = (x - seg.end.x, y - seg.end.y);
    Local {
        // Eq 8 with (x_d, y_d) = segment start.
        along: dx * c + dy * s,
        cross: -dx * s + dy * c,
        dist_end: sqrt(ex * ex + ey * ey),
    }
}

impl LosGuidance {
    /// Validates `config` and builds the guidance for `path`.
    pub fn new(config: GuidanceConfig, path: Path) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            path,
            segment: 0,
            s_d: 0.0,
            started: false,
            finished: false,
            x_r_prev: Vector3::zeros(),
            x_r_dot: Vector3::zeros(),
        })
    }

    /// Back to the start of the path: first segment, target re-placed at the next update, derivative
    /// filter cleared, not finished.
    pub fn reset(&mut self) {
        self.segment = 0;
        self.s_d = 0.0;
        self.started = false;
        self.finished = false;
        self.x_r_prev = Vector3::zeros();
        self.x_r_dot = Vector3::zeros();
    }

    /// The path being followed.
    pub fn path(&self) -> &Path {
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
        let dt_ok = dt.is_finite() && dt > 0.0;
        let last = self.path.num_segments().saturating_sub(1);
        let first = !self.started;
        let mut switched = false;

        let Some(mut seg) = self.path.segment(self.segment) else {
            return GuidanceOutput::default(); // unreachable: the active segment is always valid
        };
        let mut loc = local(&seg, x, y);

        // --- Desired point and segment switching.
        let (along_d, w_d) = match cfg.mode {
            GuidanceMode::Target => {
                if first {
                    // The target starts at the vehicle's projection on the first segment, clamped to it.
                    self.s_d = self.path.arclength(self.segment) + loc.along.clamp(0.0, seg.length_xy);
                } else if dt_ok {
                    // The target moves at U_d (eq 10: U_d = sqrt(x_d_dot^2 + y_d_dot^2)), but waits when it
                    // is `max_target_lead` ahead of the vehicle's projection (never moving back).
                    let s_vehicle = self.path.arclength(self.segment) + loc.along;
                    let advanced = (self.s_d + cfg.u_d * dt).min(s_vehicle + cfg.max_target_lead);
                    self.s_d = advanced.max(self.s_d).min(self.path.total_length());
                }
                // Switch when the target passes the end of its segment (bounded: at most all segments once).
                while self.segment < last && self.s_d >= self.path.arclength(self.segment + 1) {
                    let Some(next) = self.path.segment(self.segment + 1) else { break };
                    self.segment += 1;
                    seg = next;
                    switched = true;
                }
                if switched {
                    loc = local(&seg, x, y);
                }
                let sigma = (self.s_d - self.path.arclength(self.segment)).clamp(0.0, seg.length_xy);
                // w_d = z_d_dot = U_d dz / length_xy along the segment; 0 once the target is parked at
                // the final waypoint.
                let parked = self.s_d >= self.path.total_length();
                (sigma, if parked { 0.0 } else { cfg.u_d * seg.slope() })
            }
            GuidanceMode::Projection => {
                // Switch on the vehicle's along-track progress or its entering the circle of acceptance.
                while self.segment < last
                    && (loc.along >= seg.length_xy || loc.dist_end < cfg.acceptance_radius)
                {
                    let Some(next) = self.path.segment(self.segment + 1) else { break };
                    self.segment += 1;
                    seg = next;
                    loc = local(&seg, x, y);
                    switched = true;
                }
                // The desired point is the projection: x_e = 0. Its depth is clamped to the segment; it
                // moves with the vehicle's along-track speed, nominally U_d, so w_d = U_d dz / length_xy
                // inside the segment (0 where the clamped depth does not change).
                let inside = loc.along >= 0.0 && loc.along <= seg.length_xy;
                (loc.along.clamp(0.0, seg.length_xy), if inside { cfg.u_d * seg.slope() } else { 0.0 })
            }
        };

        // --- Errors in the path frame (eq 8). x_d, y_d on the segment's line; z_d interpolated in
        // horizontal arclength.
        let (c_p, s_p) = seg.tangent();
        let psi_p = seg.psi_p;
        let x_e = match cfg.mode {
            GuidanceMode::Target => loc.along - along_d,
            GuidanceMode::Projection => 0.0,
        };
        let y_e = loc.cross;
        let z_d = seg.start.z + along_d * seg.slope();
        let z_e = z - z_d;

        // --- End of the mission: the vehicle passes the final waypoint on the last segment or enters its
        // circle of acceptance. Afterwards the last segment's line keeps being followed.
        if self.segment == last && (loc.along >= seg.length_xy || loc.dist_end < cfg.acceptance_radius) {
            self.finished = true;
        }

        // --- Heading (eq 16) and its exact derivative. psi_p is constant on a segment, so
        // psi_d_dot = d/dt atan(-y_e/Delta) = -Delta y_e_dot / (Delta^2 + y_e^2), with y_e_dot from eq 9-10:
        // the desired point moves along the tangent, so y_e_dot = -x_dot sin(psi_p) + y_dot cos(psi_p) with
        // the horizontal kinematics of eq 6.
        let delta = cfg.lookahead;
        let chi_rel = atan(-y_e / delta); // psi_d - psi_p, in (-pi/2, pi/2)
        let psi_d = ssa(psi_p + chi_rel);
        let psi_e = ssa(psi - psi_d);
        let (cpsi, spsi) = (cos(psi), sin(psi));
        let x_dot = u * cpsi - v * spsi; // eq 6
        let y_dot = u * spsi + v * cpsi; // eq 6
        let y_e_dot = -x_dot * s_p + y_dot * c_p;
        let psi_d_dot = -delta * y_e_dot / (delta * delta + y_e * y_e);

        // --- Speed (eq 13). cos(atan(a)) = 1/sqrt(1 + a^2) exactly, clamped to >= cos_min.
        let cos_rel = (delta / sqrt(delta * delta + y_e * y_e)).max(cfg.cos_min);
        let u_big_r = match cfg.speed_law {
            SpeedLaw::Corrected => (cfg.u_d - cfg.gamma1 * x_e) / cos_rel,
            SpeedLaw::Paper => cfg.u_d / cos_rel - cfg.gamma1 * x_e,
        };
        let u_big_r = sat(u_big_r, 0.0, cfg.u_max);
        let u_r = if cfg.subtract_sway { sqrt((u_big_r * u_big_r - v * v).max(0.0)) } else { u_big_r };

        // --- Depth rate (eq 14) and yaw rate (eq 20), saturated.
        let w_r = sat(w_d - cfg.gamma2 * z_e, -cfg.w_max, cfg.w_max);
        let r_r = sat(psi_d_dot - cfg.gamma3 * psi_e, -cfg.r_max, cfg.r_max);

        // --- Filtered derivative of X_r: s/(T_f s + 1) by backward Euler,
        // d_k = (T_f d_{k-1} + X_k - X_{k-1}) / (T_f + dt). Reset at the first update and at a switch,
        // where X_r steps: a step is not differentiated.
        let x_r = Vector3::new(u_r, w_r, r_r);
        if first || switched {
            self.x_r_dot = Vector3::zeros();
        } else if dt_ok {
            let tf = cfg.derivative_time_constant;
            self.x_r_dot = (self.x_r_dot * tf + (x_r - self.x_r_prev)) / (tf + dt);
        }
        self.x_r_prev = x_r;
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
            s: self.path.arclength(self.segment) + loc.along,
            finished: self.finished,
            switched,
        }
    }
}
