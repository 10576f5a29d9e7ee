//! The configuration of a whole run: simulation, guidance, controller, scenario and metrics, as one
//! TOML document with the tables `[sim]`, `[guidance]`, `[controller]`, `[scenario]` and `[metrics]`.
//!
//! Every table and key is optional (missing keys take the defaults of docs/vehicle.md, docs/scenarios.md,
//! docs/metrics.md); unknown keys are
//! rejected, so a typo never silently falls back to a default.

use serde::{Deserialize, Serialize};

use crate::actuators::health::HealthConfig;
use crate::control::ControllerConfig;
use crate::environment::current::{deserialize_current, CurrentConfig, DepthProfile, ProfileKind};
use crate::environment::waves::WavesConfig;
use crate::error::{finite, non_negative, positive, Error, Result};
use crate::guidance::los::GuidanceConfig;
use crate::guidance::path::Path;
use crate::metrics::MetricsConfig;
use crate::model::uncertainty::Disturbance;
use crate::sensors::SensorsConfig;
use crate::tether_coupling::TetherConfig;

/// The paper's multibeam survey (docs/scenarios.md): 15 waypoints WP0..WP14 in local NED metres (depth positive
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

/// Gravity used to check a sea state before the vehicle (and its `gravity`) is known [m/s^2].
const STANDARD_GRAVITY: f64 = 9.81;

/// The safe envelope: a run whose state leaves it stops with status `diverged`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Envelope {
    /// Largest admissible |roll| [deg].
    pub max_roll_deg: f64,
    /// Largest admissible |pitch| [deg] (the Euler kinematics are singular at 90°).
    pub max_pitch_deg: f64,
    /// Smallest admissible depth of the body origin [m] (negative: above the surface). With the free
    /// surface modelled a vehicle cannot climb out of the water, so reaching this means the model or the
    /// input is broken (e.g. an absurd buoyancy).
    pub min_depth: f64,
    /// Largest admissible depth [m].
    pub max_depth: f64,
    /// Largest admissible speed `|nu_linear|` [m/s].
    pub max_speed: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Self { max_roll_deg: 60.0, max_pitch_deg: 60.0, min_depth: -1.0, max_depth: 300.0, max_speed: 5.0 }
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
    /// Time limit [s]; the run ends with status `time_limit` when it is reached. Unset (the default), it is
    /// derived from the mission, [`SimConfig::auto_duration`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    /// Largest log a run may keep [MB] (`8 * (columns) * rows` bytes at the time limit); a run whose log
    /// would be larger is refused before it starts, naming `sim.duration` and `sim.decimation`.
    pub max_log_mb: f64,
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
            duration: None,
            max_log_mb: 4000.0,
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

    /// Safety factor of the derived time limit on the nominal mission time.
    pub const AUTO_DURATION_FACTOR: f64 = 1.5;
    /// Fixed margin of the derived time limit [s] (start-up, the last approach).
    pub const AUTO_DURATION_MARGIN: f64 = 120.0;

    /// The time limit derived from the mission: each leg takes the longer of its horizontal length at
    /// `guidance.u_d` and its depth change at `guidance.w_max`, and the limit is
    /// `1.5 * (sum over the legs) + 120 s`.
    pub fn auto_duration<W: AsRef<[[f64; 3]]>>(path: &Path<W>, guidance: &GuidanceConfig) -> f64 {
        let nominal: f64 = (0..path.num_segments())
            .filter_map(|k| path.segment(k))
            .map(|seg| {
                let horizontal = seg.length_xy / guidance.u_d.max(1e-9);
                let vertical = seg.dz.abs() / guidance.w_max.max(1e-9);
                horizontal.max(vertical)
            })
            .sum();
        Self::AUTO_DURATION_FACTOR * nominal + Self::AUTO_DURATION_MARGIN
    }

    /// The run's time limit: `duration` if set, else [`SimConfig::auto_duration`].
    pub fn time_limit<W: AsRef<[[f64; 3]]>>(&self, path: &Path<W>, guidance: &GuidanceConfig) -> f64 {
        self.duration.unwrap_or_else(|| Self::auto_duration(path, guidance))
    }

    /// Validates the time stepping.
    pub fn validate(&self) -> Result<()> {
        positive("sim.dt", self.dt)?;
        positive("sim.control_period", self.control_period)?;
        if self.dt > self.control_period * (1.0 + 1e-9) {
            return Err(Error::param("sim.dt", "the plant step must not be larger than sim.control_period"));
        }
        let ratio = self.control_period / self.dt;
        if (ratio - ratio.round()).abs() > 1e-6 * ratio {
            return Err(Error::param("sim.control_period", "must be an integer multiple of sim.dt"));
        }
        if let Some(d) = self.duration {
            positive("sim.duration", d)?;
            if d / self.dt > 1e9 {
                return Err(Error::param("sim.duration", "more than 1e9 steps: increase sim.dt or shorten the run"));
            }
        }
        positive("sim.max_log_mb", self.max_log_mb)?;
        if self.decimation == 0 {
            return Err(Error::param("sim.decimation", "must be at least 1"));
        }
        positive("sim.envelope.max_roll_deg", self.envelope.max_roll_deg)?;
        positive("sim.envelope.max_pitch_deg", self.envelope.max_pitch_deg)?;
        if self.envelope.max_pitch_deg >= 90.0 {
            return Err(Error::param("sim.envelope.max_pitch_deg", "must be below 90 (Euler-angle singularity)"));
        }
        positive("sim.envelope.max_depth", self.envelope.max_depth)?;
        finite("sim.envelope.min_depth", self.envelope.min_depth)?;
        if self.envelope.min_depth >= self.envelope.max_depth {
            return Err(Error::param("sim.envelope.min_depth", "must be below sim.envelope.max_depth"));
        }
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
    /// Number of the failing thruster, 1-based (1..=6, the order of `[[thrusters]]` in the vehicle file,
    /// as in the CSV columns `rpm_1`..`rpm_6`, the figures and `blucy params`).
    pub thruster: usize,
    /// Time of the failure [s] (it takes effect at the first plant step that starts at or after it).
    pub time: f64,
    /// What the thruster does after failing.
    pub mode: FailureMode,
    /// The rpm it is stuck at (mode `stuck`).
    #[serde(default)]
    pub stuck_rpm: f64,
}

impl ThrusterFailure {
    /// The 0-based index of the thruster (`thruster - 1`; `thruster` is validated to be 1..=6).
    pub fn index(&self) -> usize {
        self.thruster.saturating_sub(1)
    }
}

/// What the world does to the vehicle: parameter uncertainty, disturbances, current, failures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// Name shown in tables and file names (`case1`, `case2`, or your own).
    pub name: String,
    /// Relative parameter uncertainty of the plant (0.05 = uniform ±5 %, seeded by `sim.seed`; docs/scenarios.md).
    pub uncertainty: f64,
    /// External disturbance (docs/scenarios.md).
    pub disturbance: Disturbance,
    /// Ocean current (`[scenario.current]`: constant plus Gauss–Markov; or an array `[north, east, down]`
    /// [m/s] for a constant current), see docs/sea.md.
    #[serde(deserialize_with = "deserialize_current")]
    pub current: CurrentConfig,
    /// Waves (`[scenario.waves]`; `hs = 0`: calm), see docs/sea.md.
    pub waves: WavesConfig,
    /// Water depth at the site [m] (finite-depth wave dispersion, the current's power-law profile).
    pub water_depth: f64,
    /// Injected thruster failures, any number, in any order (`[[scenario.thruster_failures]]`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub thruster_failures: Vec<ThrusterFailure>,
    /// What the controller is fed: the truth (`suite = "ideal"`, default) or the navigation filter's
    /// estimate from the onboard sensors (`"typical"`; docs/navigation.md).
    pub sensors: SensorsConfig,
    /// The fibre-optic tether (`[scenario.tether]`, off by default; docs/tether.md).
    pub tether: TetherConfig,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        Self {
            name: "case1".into(),
            uncertainty: 0.0,
            disturbance: Disturbance { enabled: false, ..Disturbance::default() },
            current: CurrentConfig::default(),
            waves: WavesConfig::default(),
            water_depth: 30.0,
            thruster_failures: Vec::new(),
            sensors: SensorsConfig::default(),
            tether: TetherConfig::default(),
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

    /// Case 3, "at sea": the Case 2 parameter uncertainty (without the sinusoidal disturbance) in 10 m of
    /// water, a Gauss–Markov current of 0.2 m/s at the survey depth (5 m) flowing towards 60° (speed
    /// sigma 0.05 m/s over 300 s, within 0.1-0.3 m/s; direction sigma 15° over 600 s; power-law profile)
    /// and a JONSWAP sea of `H_s` 0.5 m, `T_p` 5 s from 30° with `cos^2` spreading.
    pub fn case3() -> Self {
        Self {
            name: "case3".into(),
            uncertainty: 0.05,
            current: CurrentConfig {
                speed: 0.2,
                direction_deg: 60.0,
                speed_sigma: 0.05,
                speed_time_constant: 300.0,
                speed_min: 0.1,
                speed_max: 0.3,
                direction_sigma_deg: 15.0,
                direction_time_constant: 600.0,
                direction_max_deviation_deg: 45.0,
                profile: DepthProfile { kind: ProfileKind::Power, reference_depth: 5.0, ..DepthProfile::default() },
                ..CurrentConfig::default()
            },
            waves: WavesConfig { spreading: 2.0, ..WavesConfig::sea(0.5, 5.0, 30.0) },
            water_depth: 10.0,
            // At sea the autopilot flies on its sensors (docs/navigation.md).
            sensors: SensorsConfig::typical(),
            ..Self::default()
        }
    }

    /// Validates the scenario.
    pub fn validate(&self) -> Result<()> {
        non_negative("scenario.uncertainty", self.uncertainty)?;
        if self.uncertainty >= 0.5 {
            return Err(Error::param("scenario.uncertainty", "must be below 0.5 (a relative spread)"));
        }
        positive("scenario.water_depth", self.water_depth)?;
        self.current.validate(self.water_depth)?;
        self.waves.validate(self.water_depth, STANDARD_GRAVITY)?;
        self.disturbance.validate()?;
        self.tether.validate()?;
        for (i, f) in self.thruster_failures.iter().enumerate() {
            if !(1..=crate::model::N_THRUSTERS).contains(&f.thruster) {
                return Err(Error::param_at(
                    "scenario.thruster_failures.thruster",
                    i,
                    "must be a thruster number 1..=6 (1-based, the order in the vehicle file)",
                ));
            }
            let at = |e: Error, field| match e {
                Error::InvalidParameter { reason, .. } => Error::param_at(field, i, reason),
                other => other,
            };
            non_negative("scenario.thruster_failures.time", f.time)
                .map_err(|e| at(e, "scenario.thruster_failures.time"))?;
            finite("scenario.thruster_failures.stuck_rpm", f.stuck_rpm)
                .map_err(|e| at(e, "scenario.thruster_failures.stuck_rpm"))?;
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
    /// When the autopilot declares a thruster failed (rpm feedback against the commands).
    pub health: HealthConfig,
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

    /// Case 3 ("at sea", [`ScenarioConfig::case3`]) with the default guidance and NAISMC.
    pub fn case3() -> Self {
        Self { scenario: ScenarioConfig::case3(), ..Self::default() }
    }

    /// Parses and validates a TOML document.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        crate::toml_shape::check_against(text, &Self::default())?;
        let c: Self = toml::from_str(text).map_err(|e| Error::Parse { message: e.to_string() })?;
        c.validate()?;
        Ok(c)
    }

    /// This configuration with the keys of the TOML document `overlay` replaced, validated again: what
    /// [`RunConfig::from_toml_str`] gives for this configuration's document ([`RunConfig::to_toml_string`])
    /// with those keys set, the overlay's tables merged key by key into the document's and any other value
    /// (an array among them) replacing the one under its key. Neither document is written out as text: for
    /// a few keys this is a fraction of that round trip.
    pub fn with_toml_overlay(&self, overlay: &str) -> Result<Self> {
        let parse = |message: String| Error::Parse { message };
        crate::toml_shape::check_against(overlay, &Self::default())?;
        let overlay: toml::Table = overlay.parse().map_err(|e: toml::de::Error| parse(e.to_string()))?;
        let toml::Value::Table(mut doc) = toml::Value::try_from(self).map_err(|e| parse(e.to_string()))? else {
            return Err(parse("the configuration is not a table".into()));
        };
        merge_tables(&mut doc, overlay);
        let c: Self = toml::Value::Table(doc).try_into().map_err(|e: toml::de::Error| parse(e.to_string()))?;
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
        self.scenario.sensors.validate(self.sim.dt)?;
        if self.scenario.tether.enabled {
            self.scenario.tether.cable.check_step(self.sim.dt)?;
        }
        self.metrics.validate()?;
        self.health.validate()?;
        Ok(())
    }
}

/// Merges `from` into `into`: a table into the table under the same key, key by key; any other value
/// replaces what is under its key ([`RunConfig::with_toml_overlay`]).
fn merge_tables(into: &mut toml::Table, from: toml::Table) {
    for (key, value) in from {
        match (into.get_mut(&key), value) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => merge_tables(a, b),
            (_, value) => {
                into.insert(key, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An overlay gives what the whole document with the same keys set gives: a value replaced, a table
    /// merged key by key, an array of tables replaced; and it is refused as the document would be.
    #[test]
    fn an_overlay_gives_the_documents_configuration() {
        let base = RunConfig::case2();
        let overlay = "[sim]\nduration = 120.0\nseed = 9\n[scenario.waves]\nhs = 0.5\ntp = 6.0\n\
                       [[scenario.thruster_failures]]\nthruster = 2\ntime = 30.0\nmode = \"stuck\"\nstuck_rpm = 900.0\n";
        let quick = base.with_toml_overlay(overlay).unwrap();
        let mut doc: toml::Table = base.to_toml_string().parse().unwrap();
        let mut edit = |path: &[&str], value: toml::Value| {
            let (last, tables) = path.split_last().unwrap();
            let mut t = &mut doc;
            for k in tables {
                t = t.get_mut(*k).and_then(toml::Value::as_table_mut).unwrap();
            }
            t.insert((*last).to_string(), value);
        };
        edit(&["sim", "duration"], toml::Value::Float(120.0));
        edit(&["sim", "seed"], toml::Value::Integer(9));
        edit(&["scenario", "waves", "hs"], toml::Value::Float(0.5));
        edit(&["scenario", "waves", "tp"], toml::Value::Float(6.0));
        let failure: toml::Table = "thruster = 2\ntime = 30.0\nmode = \"stuck\"\nstuck_rpm = 900.0\n".parse().unwrap();
        edit(&["scenario", "thruster_failures"], toml::Value::Array(vec![toml::Value::Table(failure)]));
        let slow = RunConfig::from_toml_str(&toml::to_string(&doc).unwrap()).unwrap();
        assert_eq!(quick, slow);
        assert_ne!(quick, base);
        assert_eq!(quick.scenario.waves.direction_deg, base.scenario.waves.direction_deg);
        assert!(base.with_toml_overlay("[sim]\ndt = -1.0\n").is_err());
        assert!(base.with_toml_overlay("[sim]\ndt = \"fast\"\n").is_err());
        assert!(base.with_toml_overlay("[scenario.current]\nconstant = [0.1, 0.2]\n").is_err());
    }
}
