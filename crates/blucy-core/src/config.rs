//! The configuration of a whole run: simulation, guidance, controller, scenario and metrics, as one
//! TOML document with the tables `[sim]`, `[guidance]`, `[controller]`, `[scenario]` and `[metrics]`.
//!
//! Every table and key is optional (missing keys take the defaults of DESIGN §4-§6); unknown keys are
//! rejected, so a typo never silently falls back to a default.

use serde::{Deserialize, Serialize};

use crate::control::ControllerConfig;
use crate::error::{finite, non_negative, positive, Error, Result};
use crate::guidance::los::GuidanceConfig;
use crate::metrics::MetricsConfig;
use crate::model::uncertainty::Disturbance;

/// The paper's multibeam survey (DESIGN §5): 15 waypoints WP0..WP14 in local NED metres (depth positive
/// down). WP0 at the surface, a dive to WP1, then a lawnmower at 5 m depth; about 440 m of path.
pub const PAPER_SURVEY: [[f64; 3]; 15] = [
    [0.0, 0.0, 0.0],
    [30.0, 0.0, 5.0],
    [80.0, 0.0, 5.0],
    [80.0, 10.0, 5.0],
    [30.0, 10.0, 5.0],
    [30.0, 20.0, 5.0],
    [80.0, 20.0, 5.0],
    [80.0, 30.0, 5.0],
    [30.0, 30.0, 5.0],
    [30.0, 40.0, 5.0],
    [80.0, 40.0, 5.0],
    [80.0, 50.0, 5.0],
    [30.0, 50.0, 5.0],
    [30.0, 60.0, 5.0],
    [80.0, 60.0, 5.0],
];

/// The safe envelope: a run whose state leaves it stops with status `diverged`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Envelope {
    /// Largest admissible |roll| [deg].
    pub max_roll_deg: f64,
    /// Largest admissible |pitch| [deg] (the Euler kinematics are singular at 90°).
    pub max_pitch_deg: f64,
    /// Largest admissible depth [m].
    pub max_depth: f64,
    /// Largest admissible speed `|nu_linear|` [m/s].
    pub max_speed: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Self { max_roll_deg: 60.0, max_pitch_deg: 60.0, max_depth: 300.0, max_speed: 5.0 }
    }
}

/// Time stepping, logging and stopping of the closed-loop simulation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Plant integration step (RK4) [s].
    pub dt: f64,
    /// Guidance and controller period [s]; an integer multiple of `dt` (zero-order hold in between).
    pub control_period: f64,
    /// Time limit [s]; the run ends with status `time_limit` when it is reached.
    pub duration: f64,
    /// Keep every `decimation`-th plant step in the log (1 keeps all).
    pub decimation: usize,
    /// Seed of the Case 2 parameter uncertainty (and of anything else random).
    pub seed: u64,
    /// Stop when the guidance reports the path complete.
    pub stop_at_end: bool,
    /// The safe envelope.
    pub envelope: Envelope,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt: 0.05,
            control_period: 0.05,
            duration: 1500.0,
            decimation: 1,
            seed: 1,
            stop_at_end: true,
            envelope: Envelope::default(),
        }
    }
}

impl SimConfig {
    /// Number of plant steps per control period.
    pub fn control_ratio(&self) -> usize {
        ((self.control_period / self.dt).round() as usize).max(1)
    }

    /// Validates the time stepping.
    pub fn validate(&self) -> Result<()> {
        positive("sim.dt", self.dt)?;
        positive("sim.control_period", self.control_period)?;
        if self.dt > self.control_period * (1.0 + 1e-9) {
            return Err(Error::param("sim.dt", "the plant step must not be larger than the control period"));
        }
        let ratio = self.control_period / self.dt;
        if (ratio - ratio.round()).abs() > 1e-6 * ratio {
            return Err(Error::param("sim.control_period", "must be an integer multiple of sim.dt"));
        }
        positive("sim.duration", self.duration)?;
        if self.duration / self.dt > 1e9 {
            return Err(Error::param("sim.duration", "more than 1e9 steps: increase sim.dt or shorten the run"));
        }
        if self.decimation == 0 {
            return Err(Error::param("sim.decimation", "must be at least 1"));
        }
        positive("sim.envelope.max_roll_deg", self.envelope.max_roll_deg)?;
        positive("sim.envelope.max_pitch_deg", self.envelope.max_pitch_deg)?;
        if self.envelope.max_pitch_deg >= 90.0 {
            return Err(Error::param("sim.envelope.max_pitch_deg", "must be below 90 (Euler-angle singularity)"));
        }
        positive("sim.envelope.max_depth", self.envelope.max_depth)?;
        positive("sim.envelope.max_speed", self.envelope.max_speed)?;
        Ok(())
    }
}

/// How a failed thruster behaves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FailureMode {
    /// The thruster stops (rpm decays to zero).
    Dead,
    /// The thruster stays at `stuck_rpm` whatever it is commanded.
    Stuck,
}

/// A thruster failure injected at a given time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrusterFailure {
    /// Index of the failing thruster (0-based, as in the vehicle file).
    pub thruster: usize,
    /// Time of the failure [s].
    pub time: f64,
    /// What the thruster does after failing.
    pub mode: FailureMode,
    /// The rpm it is stuck at (mode `stuck`).
    #[serde(default)]
    pub stuck_rpm: f64,
}

/// What the world does to the vehicle: parameter uncertainty, disturbances, current, failures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// Name shown in tables and file names (`case1`, `case2`, or your own).
    pub name: String,
    /// Relative parameter uncertainty of the plant (0.05 = uniform ±5 %, seeded by `sim.seed`; DESIGN §5).
    pub uncertainty: f64,
    /// External disturbance (DESIGN §5).
    pub disturbance: Disturbance,
    /// Constant, irrotational ocean current in NED [m/s].
    pub current: [f64; 3],
    /// Optional thruster failure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thruster_failure: Option<ThrusterFailure>,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        Self {
            name: "case1".into(),
            uncertainty: 0.0,
            disturbance: Disturbance { enabled: false, ..Disturbance::default() },
            current: [0.0; 3],
            thruster_failure: None,
        }
    }
}

impl ScenarioConfig {
    /// Case 1 of the paper: nominal plant, no disturbance, no current.
    pub fn case1() -> Self {
        Self::default()
    }

    /// Case 2 of the paper: ±5 % parameter uncertainty and the sinusoidal disturbance.
    pub fn case2() -> Self {
        Self {
            name: "case2".into(),
            uncertainty: 0.05,
            disturbance: Disturbance { enabled: true, ..Disturbance::default() },
            ..Self::default()
        }
    }

    /// Validates the scenario.
    pub fn validate(&self) -> Result<()> {
        non_negative("scenario.uncertainty", self.uncertainty)?;
        if self.uncertainty >= 0.5 {
            return Err(Error::param("scenario.uncertainty", "must be below 0.5 (a relative spread)"));
        }
        for (i, &c) in self.current.iter().enumerate() {
            if !c.is_finite() {
                return Err(Error::param_at("scenario.current", i, "must be a finite number"));
            }
        }
        self.disturbance.validate()?;
        if let Some(f) = &self.thruster_failure {
            if f.thruster >= crate::model::N_THRUSTERS {
                return Err(Error::param("scenario.thruster_failure.thruster", "must be a thruster index 0..=5"));
            }
            non_negative("scenario.thruster_failure.time", f.time)?;
            finite("scenario.thruster_failure.stuck_rpm", f.stuck_rpm)?;
        }
        Ok(())
    }
}

/// The whole configuration of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Time stepping, logging, stopping.
    pub sim: SimConfig,
    /// LOS guidance.
    pub guidance: GuidanceConfig,
    /// The controller and its gains.
    pub controller: ControllerConfig,
    /// Uncertainty, disturbances, current, failures.
    pub scenario: ScenarioConfig,
    /// How metrics are measured.
    pub metrics: MetricsConfig,
}

impl RunConfig {
    /// Case 1 with the default guidance and NAISMC.
    pub fn case1() -> Self {
        Self::default()
    }

    /// Case 2 with the default guidance and NAISMC.
    pub fn case2() -> Self {
        Self { scenario: ScenarioConfig::case2(), ..Self::default() }
    }

    /// Parses and validates a TOML document.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let c: Self = toml::from_str(text).map_err(|e| Error::Parse { message: e.to_string() })?;
        c.validate()?;
        Ok(c)
    }

    /// Serialises to TOML (every key written, so the file records exactly what ran).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Validates every part.
    pub fn validate(&self) -> Result<()> {
        self.sim.validate()?;
        self.guidance.validate()?;
        self.controller.validate()?;
        self.scenario.validate()?;
        self.metrics.validate()?;
        Ok(())
    }
}
