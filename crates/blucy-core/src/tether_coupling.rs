//! The fibre-optic tether coupled into the closed loop: the `[scenario.tether]` configuration (where the
//! cable is attached at the surface and on the vehicle, and the cable itself, [`TetherParams`]) and the
//! [`TetherCoupling`] that advances the cable with the vehicle, one plant step at a time, and hands the
//! plant its wrench (docs/tether.md, "Coupled into the simulation").
//!
//! The coupling is explicit and staggered: the wrench of the cable at the start of a plant step
//! (eq T4, from the cable's state and the vehicle's attitude at that moment) is held over the step as an
//! external force, like the current; after the vehicle's RK4 step the cable is advanced over the same
//! `dt` with its vehicle end moved linearly to the new attachment point, in the current the vehicle saw.

use nalgebra::{Matrix3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::kinematics::EulerTrig;
use crate::model::tether::{body_wrench, Tether, TetherParams};

/// How the cable's surface end moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AttachmentKind {
    /// Fixed at `anchor` (a moored buoy, a vessel holding station).
    #[default]
    Fixed,
    /// Carried by a support vessel that starts at `anchor` and moves at `vessel_velocity`.
    Vessel,
}

/// `[scenario.tether]`: the fibre-optic tether (off by default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TetherConfig {
    /// Whether the vehicle flies on the tether.
    pub enabled: bool,
    /// How the surface end moves: `"fixed"` at `anchor` or `"vessel"` (moving at `vessel_velocity`).
    pub attachment: AttachmentKind,
    /// Surface attachment at `t = 0`, NED [m]; unset: at the surface above the mission's first waypoint
    /// (the launch point).
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "anchor_of_three")]
    pub anchor: Option<[f64; 3]>,
    /// Velocity of the support vessel, NED [m/s] (`attachment = "vessel"` only).
    pub vessel_velocity: [f64; 3],
    /// Attachment point of the cable on the vehicle, body axes from the body origin [m] (default: on top
    /// of the hull at the stern).
    pub vehicle_point: [f64; 3],
    /// Interval between the snapshots of the cable's shape kept for the figures [s].
    pub snapshot_interval: f64,
    /// The cable (`[scenario.tether.cable]`; defaults: a thin fibre-optic ROV tether, docs/tether.md).
    pub cable: TetherParams,
}

/// `anchor` as exactly three numbers (a fixed-size array would silently drop a fourth; the defaults,
/// which leave it unset, cannot give `toml_shape` its length).
fn anchor_of_three<'de, D: serde::Deserializer<'de>>(d: D) -> core::result::Result<Option<[f64; 3]>, D::Error> {
    let v: Vec<f64> = Vec::deserialize(d)?;
    match v.as_slice() {
        [n, e, z] => Ok(Some([*n, *e, *z])),
        _ => Err(serde::de::Error::custom(format!(
            "scenario.tether.anchor: expected 3 values [north, east, down], got {}",
            v.len()
        ))),
    }
}

impl Default for TetherConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            attachment: AttachmentKind::Fixed,
            anchor: None,
            vessel_velocity: [0.0; 3],
            vehicle_point: [-0.6, 0.0, -0.35],
            snapshot_interval: 60.0,
            cable: TetherParams::default(),
        }
    }
}

impl TetherConfig {
    /// The documented default cable, switched on (`blucy simulate --tether`).
    pub fn default_cable() -> Self {
        Self { enabled: true, ..Self::default() }
    }

    /// Validates the table; errors name the field as `scenario.tether.<field>`.
    pub fn validate(&self) -> Result<()> {
        if let Some(a) = self.anchor {
            if a.iter().any(|x| !x.is_finite()) {
                return Err(Error::param(
                    "scenario.tether.anchor",
                    "must be three finite numbers [north, east, down] m",
                ));
            }
        }
        if self.vessel_velocity.iter().any(|x| !x.is_finite()) {
            return Err(Error::param("scenario.tether.vessel_velocity", "must be three finite numbers [m/s]"));
        }
        if self.attachment == AttachmentKind::Fixed && self.vessel_velocity.iter().any(|&x| x != 0.0) {
            return Err(Error::param(
                "scenario.tether.vessel_velocity",
                "is only used with attachment = \"vessel\" (a fixed attachment does not move)",
            ));
        }
        if Vector3::from(self.vessel_velocity).norm() > 5.0 {
            return Err(Error::param(
                "scenario.tether.vessel_velocity",
                "must be at most 5 m/s (a support vessel at survey speed)",
            ));
        }
        if self.vehicle_point.iter().any(|x| !x.is_finite() || x.abs() > 10.0) {
            return Err(Error::param(
                "scenario.tether.vehicle_point",
                "must be three finite numbers within 10 m of the body origin [m]",
            ));
        }
        if !(self.snapshot_interval.is_finite() && self.snapshot_interval > 0.0) {
            return Err(Error::param("scenario.tether.snapshot_interval", "must be a positive number of seconds"));
        }
        self.cable.validate()
    }

    /// The surface attachment at `t = 0` for a mission starting at `first_waypoint` (NED [m]).
    pub fn anchor_at_start(&self, first_waypoint: &Vector3<f64>) -> Vector3<f64> {
        self.anchor.map_or_else(|| Vector3::new(first_waypoint.x, first_waypoint.y, 0.0), Vector3::from)
    }

    /// Checks the mission against the cable's reach: with a fixed attachment every waypoint must lie
    /// closer to the anchor than the cable is long (a taut cable would hold the vehicle back; the
    /// survey needs a longer cable or a vessel that follows).
    pub fn check_reach(&self, waypoints: &[[f64; 3]]) -> Result<()> {
        if !self.enabled || self.attachment != AttachmentKind::Fixed {
            return Ok(());
        }
        let Some(first) = waypoints.first() else { return Ok(()) };
        let anchor = self.anchor_at_start(&Vector3::from(*first));
        if let Some(k) = waypoints.iter().position(|w| (Vector3::from(*w) - anchor).norm() >= self.cable.length) {
            return Err(Error::InvalidPath {
                index: k,
                reason: "farther from the tether's anchor than scenario.tether.cable.length: lengthen the cable or \
                         carry it on a vessel (scenario.tether.attachment = \"vessel\")",
            });
        }
        Ok(())
    }
}

/// The cable's shape at one moment, kept for the figures.
#[derive(Clone, Debug, PartialEq)]
pub struct TetherSnapshot {
    /// Time [s].
    pub t: f64,
    /// Node positions, surface first, NED [m].
    pub nodes: Vec<[f64; 3]>,
}

/// The tether in the closed loop: the cable's state, its ends, and the wrench it applies to the vehicle.
#[derive(Clone, Debug)]
pub struct TetherCoupling {
    cable: Tether,
    anchor0: Vector3<f64>,
    vessel_velocity: Vector3<f64>,
    point: Vector3<f64>,
    force: Vector3<f64>,
}

/// Attachment point on the vehicle in NED and its velocity: `p + R r_a` and `R (v + omega x r_a)`
/// (Fossen 2021, eqs 2.18 and 2.40 for a point fixed in the body).
fn vehicle_point(
    eta: &Vector6<f64>,
    nu: &Vector6<f64>,
    r_a: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>, Matrix3<f64>) {
    let rot = EulerTrig::from_eta(eta).rotation();
    let p = Vector3::new(eta.x, eta.y, eta.z) + rot * r_a;
    let v = Vector3::new(nu.x, nu.y, nu.z) + Vector3::new(nu.w, nu.a, nu.b).cross(r_a);
    (p, rot * v, rot)
}

impl TetherCoupling {
    /// The cable of `config` from its surface attachment to the vehicle at `eta` (at rest, hanging in a
    /// "V" below the chord, [`Tether::new`]), for a mission starting at `first_waypoint`; checks that
    /// the cable can be integrated at the plant step `dt`.
    pub fn new(config: &TetherConfig, first_waypoint: &Vector3<f64>, eta: &Vector6<f64>, dt: f64) -> Result<Self> {
        config.validate()?;
        config.cable.check_step(dt)?;
        let anchor0 = config.anchor_at_start(first_waypoint);
        let point = Vector3::from(config.vehicle_point);
        let (bottom, _, _) = vehicle_point(eta, &Vector6::zeros(), &point);
        let cable = Tether::new(&config.cable, &anchor0, &bottom)?;
        let force = cable.force_on_vehicle(&Vector3::zeros());
        Ok(Self { cable, anchor0, vessel_velocity: Vector3::from(config.vessel_velocity), point, force })
    }

    /// The cable.
    pub fn cable(&self) -> &Tether {
        &self.cable
    }

    /// The surface attachment at time `t` (NED [m]).
    pub fn anchor(&self, t: f64) -> Vector3<f64> {
        self.anchor0 + self.vessel_velocity * t
    }

    /// The force of the cable on the vehicle at the end of the last step (NED [N]).
    pub fn force(&self) -> Vector3<f64> {
        self.force
    }

    /// The cable's wrench `[X, Y, Z, K, M, N]` on the vehicle at attitude `eta` (body axes, about the
    /// body origin; eq T4).
    pub fn wrench(&self, eta: &Vector6<f64>) -> Vector6<f64> {
        let rot = EulerTrig::from_eta(eta).rotation();
        body_wrench(&rot, &self.point, &self.force)
    }

    /// Advances the cable over a plant step of `dt` ending at time `t` with the vehicle at `eta`, `nu`,
    /// in the current `current` (NED [m/s]); returns the cable's wrench on the vehicle at the end of the
    /// step (body axes). Allocates nothing.
    pub fn advance(
        &mut self,
        t: f64,
        dt: f64,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        current: &Vector3<f64>,
    ) -> Vector6<f64> {
        let (bottom, bottom_vel, rot) = vehicle_point(eta, nu, &self.point);
        let top = self.anchor(t);
        self.force = self.cable.step(dt, &top, &self.vessel_velocity, &bottom, &bottom_vel, current);
        body_wrench(&rot, &self.point, &self.force)
    }

    /// The cable's shape now, for a snapshot at time `t`.
    pub fn snapshot(&self, t: f64) -> TetherSnapshot {
        TetherSnapshot { t, nodes: self.cable.nodes().iter().map(|p| [p.x, p.y, p.z]).collect() }
    }
}
