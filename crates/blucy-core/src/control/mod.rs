//! Control: the composite-learning NAISMC (eqs 24-34) and the baselines (ISMC, PID, feedback-error
//! learning).
//!
//! Every controller acts on the actuated velocities `X = [u, w, r]` (indices 0, 2, 5 of `nu`) and returns
//! the generalised forces `[X, Z, N]` (surge force, heave force, yaw moment) for the allocator. They run at
//! a fixed control period `dt` (given in every [`ControlInput`]); their own integrators (integrals of the
//! errors, the state estimator, the network weights, the disturbance bounds) advance by explicit Euler over
//! that period, the standard discretisation of a continuous-time controller on a sampled-data loop.
//!
//! [`AnyController`] wraps the four kinds behind one enum (static dispatch, no heap) for the simulator;
//! onboard code can use the concrete types directly. Nothing here allocates, panics, or needs `std`.

pub mod ismc;
pub(crate) mod lanes;
pub mod naismc;
pub mod pid;
pub mod rbf;
mod vexp;

use nalgebra::{Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::model::design::DesignModel;
use crate::Result;

pub use ismc::{Ismc, IsmcConfig};
pub use naismc::{Naismc, NaismcConfig};
pub use pid::{Pid, PidConfig};
pub use rbf::{RbfBasis, RbfConfig, MAX_NODES, MAX_NODES_PER_AXIS};

/// What a controller receives every control period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlInput {
    /// Body velocities `[u, v, w, p, q, r]` (measured).
    pub nu: Vector6<f64>,
    /// Guidance reference `X_r = [u_r, w_r, r_r]` (eqs 13, 14, 20).
    pub x_r: Vector3<f64>,
    /// Its time derivative `X_r_dot`.
    pub x_r_dot: Vector3<f64>,
    /// Heading error `psi_e = wrap(psi - psi_d)` [rad] (used by the PID autopilot).
    pub psi_e: f64,
    /// Vertical (depth) error `z_e` [m], positive when the vehicle is deeper than the desired point
    /// (used by the PID autopilot).
    pub z_e: f64,
    /// `[X, Z, N]` achieved by the allocator over the control period just ended (after saturation).
    pub tau_applied: Vector3<f64>,
    /// Whether the `X`, `Z`, `N` channel saturated at the previous allocation.
    pub saturated: [bool; 3],
    /// Control period [s].
    pub dt: f64,
}

/// What a controller returns every control period; quantities a controller does not have are zero.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlOutput {
    /// Commanded `[X, Z, N]` [N, N, N m].
    pub tau: Vector3<f64>,
    /// Frobenius norm of the network weights `||W_hat||_F`.
    pub w_norm: f64,
    /// Disturbance-observer bounds `D_hat` (eq 34).
    pub d_hat: Vector3<f64>,
    /// The learned compensation `Delta_hat + D_hat ⊙ tanh(E_x / epsilon)` [m/s^2, m/s^2, rad/s^2].
    pub estimate: Vector3<f64>,
    /// State-estimator output `X_hat` (eq 30).
    pub x_hat: Vector3<f64>,
    /// Sliding surface `S` (eq 24).
    pub s: Vector3<f64>,
    /// Composite error `E_x` (eq 28).
    pub e_x: Vector3<f64>,
}

/// A velocity controller for `X = [u, w, r]`.
pub trait Controller {
    /// One control period: reads the measurements and references, advances the controller's state,
    /// returns the command. Never panics; non-finite input gives non-finite output.
    fn update(&mut self, input: &ControlInput) -> ControlOutput;
    /// [`Controller::update`] written into `out` (whatever it held before), for a caller that keeps the
    /// output in its own state: a controller may build it there instead of returning it to be copied.
    #[inline]
    fn update_into(&mut self, input: &ControlInput, out: &mut ControlOutput) {
        *out = self.update(input);
    }
    /// Returns to the initial state (integrals, estimator, weights and bounds zeroed).
    fn reset(&mut self);
    /// Short name for logs and tables (`"naismc"`, `"fel"`, `"ismc"`, `"pid"`).
    fn name(&self) -> &'static str;
}

/// The actuated velocities `X = [u, w, r]` of `nu` (indices 0, 2, 5).
#[inline]
pub fn actuated(nu: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(nu.x, nu.z, nu.b)
}

/// Per-channel update mask: 0 for a channel whose integrators are frozen (saturated and freezing on), else 1.
#[inline]
pub(crate) fn active_mask(saturated: [bool; 3], freeze: bool) -> Vector3<f64> {
    let [a, b, c] = saturated.map(|s| if freeze && s { 0.0 } else { 1.0 });
    Vector3::new(a, b, c)
}

/// Which controller to run (TOML `controller.kind`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// The paper's composite-learning NAISMC.
    #[default]
    Naismc,
    /// Integral sliding mode control with a fixed switching gain.
    Ismc,
    /// NAISMC without the state estimator (`K_E = 0`): feedback-error learning.
    Fel,
    /// Surge PI, depth and heading PID autopilots.
    Pid,
}

/// Controller choice and the parameters of every kind (TOML table `[controller]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Which controller runs.
    pub kind: ControllerKind,
    /// `[controller.naismc]`, also used by `fel` (with `use_composite = false` forced).
    pub naismc: NaismcConfig,
    /// `[controller.ismc]`.
    pub ismc: IsmcConfig,
    /// `[controller.pid]`.
    pub pid: PidConfig,
}

impl ControllerConfig {
    /// Validates all three parameter tables (so that switching `kind` never exposes a bad table).
    pub fn validate(&self) -> Result<()> {
        self.naismc.validate()?;
        self.ismc.validate()?;
        self.pid.validate()
    }
}

/// Any of the controllers, by value (static dispatch, no heap).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // The NAISMC's fixed-capacity weights are the point: no heap, one allocation-free value.
pub enum AnyController {
    /// NAISMC or FEL.
    Naismc(Naismc),
    /// ISMC baseline.
    Ismc(Ismc),
    /// PID baseline.
    Pid(Pid),
}

impl AnyController {
    /// Builds the controller `config.kind` on the design model `model`; validates its parameters.
    pub fn new(config: &ControllerConfig, model: DesignModel) -> Result<Self> {
        config.validate()?;
        Ok(match config.kind {
            ControllerKind::Naismc => Self::Naismc(Naismc::new(config.naismc.clone(), model)?),
            ControllerKind::Fel => {
                let cfg = NaismcConfig { use_composite: false, ..config.naismc.clone() };
                Self::Naismc(Naismc::new(cfg, model)?)
            }
            ControllerKind::Ismc => Self::Ismc(Ismc::new(config.ismc.clone(), model)?),
            ControllerKind::Pid => Self::Pid(Pid::new(config.pid.clone(), model)?),
        })
    }
}

impl Controller for AnyController {
    #[inline]
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        match self {
            Self::Naismc(c) => c.update(input),
            Self::Ismc(c) => c.update(input),
            Self::Pid(c) => c.update(input),
        }
    }

    #[inline]
    fn update_into(&mut self, input: &ControlInput, out: &mut ControlOutput) {
        match self {
            Self::Naismc(c) => c.update_into(input, out),
            Self::Ismc(c) => c.update_into(input, out),
            Self::Pid(c) => c.update_into(input, out),
        }
    }

    fn reset(&mut self) {
        match self {
            Self::Naismc(c) => c.reset(),
            Self::Ismc(c) => c.reset(),
            Self::Pid(c) => c.reset(),
        }
    }

    fn name(&self) -> &'static str {
        match self {
            Self::Naismc(c) => c.name(),
            Self::Ismc(c) => c.name(),
            Self::Pid(c) => c.name(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::VehicleParams;

    #[test]
    fn any_controller_builds_every_kind_with_its_name() {
        let model = DesignModel::from_params(&VehicleParams::blucy_default());
        for (kind, name) in [
            (ControllerKind::Naismc, "naismc"),
            (ControllerKind::Fel, "fel"),
            (ControllerKind::Ismc, "ismc"),
            (ControllerKind::Pid, "pid"),
        ] {
            let cfg = ControllerConfig { kind, ..ControllerConfig::default() };
            let mut c = AnyController::new(&cfg, model).unwrap();
            assert_eq!(c.name(), name);
            let input = ControlInput {
                nu: Vector6::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.0),
                x_r: Vector3::new(0.5, 0.0, 0.0),
                dt: 0.05,
                ..ControlInput::default()
            };
            let out = c.update(&input);
            // Too slow in surge: every controller pushes forward.
            assert!(out.tau.x > 0.0, "{name}: {}", out.tau);
            c.reset();
            assert_eq!(c.update(&input), out, "{name}: reset must restore the initial state");
        }
    }

    #[test]
    fn invalid_table_is_rejected_whatever_the_kind() {
        let model = DesignModel::from_params(&VehicleParams::blucy_default());
        let mut cfg = ControllerConfig { kind: ControllerKind::Pid, ..ControllerConfig::default() };
        cfg.naismc.k1[2] = -1.0;
        assert_eq!(AnyController::new(&cfg, model).unwrap_err().field(), Some("controller.naismc.k1"));
    }

    #[cfg(feature = "std")]
    #[test]
    fn kind_serialises_lowercase() {
        // Through the serde data model: the variant names as TOML/JSON see them.
        #[derive(Serialize, Deserialize, PartialEq, Debug)]
        struct T {
            kind: ControllerKind,
        }
        let text = toml::to_string(&T { kind: ControllerKind::Fel }).unwrap();
        assert_eq!(text.trim(), "kind = \"fel\"");
        let t: T = toml::from_str("kind = \"ismc\"").unwrap();
        assert_eq!(t.kind, ControllerKind::Ismc);
        let c: ControllerConfig = toml::from_str("kind = \"pid\"\n[naismc]\ngamma = 3.0\n").unwrap();
        assert_eq!(c.kind, ControllerKind::Pid);
        assert_eq!(c.naismc.gamma, 3.0);
        assert!(toml::from_str::<ControllerConfig>("kynd = \"pid\"").is_err());
    }
}
