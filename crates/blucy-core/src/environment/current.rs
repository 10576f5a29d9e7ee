//! Ocean currents: a constant current plus a first-order Gauss–Markov current whose speed and direction
//! drift in time (Fossen 2021, §10.3), scaled with depth by a profile (uniform, power law or table).
//!
//! Fossen 2021, §10.3 models the current speed as `V_dot + mu V = w` with `w` white noise and `V` held in
//! `[V_min, V_max]`, and the direction the same way. blucy writes the process about a mean `V_0`,
//! `x = V - V_0`, `x_dot + x / T = w` (`mu = 1/T`), whose stationary standard deviation `sigma` and
//! correlation time `T` are the configured quantities. It is discretised **exactly** over the plant step
//! `h` (the Ornstein–Uhlenbeck transition):
//!
//! ```text
//! x_{k+1} = phi x_k + sigma sqrt(1 - phi^2) xi_k,   phi = exp(-h / T),   xi_k ~ N(0, 1)
//! ```
//!
//! so that the stationary variance is `sigma^2` and the autocorrelation `exp(-tau / T)` whatever the step
//! (an Euler step with noise not scaled by `sqrt(h)` makes both depend on `h`). The speed is then
//! saturated to `[speed_min, speed_max]` and the direction's deviation from its mean to
//! `±direction_max_deviation_deg`, as Fossen's bounds.
//!
//! The velocity in NED at depth `d` is, with direction `beta_c` (from north towards east, the way the
//! water flows) and vertical angle `alpha_c` (positive down),
//! `v_c = f(d) V [cos alpha_c cos beta_c, cos alpha_c sin beta_c, sin alpha_c] + v_const`, where `f` is the
//! depth profile: `1`, the power law `((h_w - d) / (h_w - d_ref))^p` (`p = 1/7` for tidal currents,
//! DNV-RP-C205 §4.1.3), or a table of `(depth, factor)` interpolated linearly.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::de::{SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{finite, non_negative, positive, Error, Result};
use crate::math::{cos, exp, powf, sat, sin, sqrt};

/// Largest number of `(depth, factor)` points of a tabulated depth profile.
pub const MAX_PROFILE_POINTS: usize = 16;

/// Salt mixed into the simulation seed for the current's random stream (so that it differs from the
/// parameter uncertainty's and the waves').
const CURRENT_SEED_SALT: u64 = 0xC022_E27A_5EED_0001;

/// A first-order Gauss–Markov (Ornstein–Uhlenbeck) process about a mean, exactly discretised for a fixed
/// step and saturated (Fossen 2021, §10.3: `V_dot + mu V = w`, `V_min <= V <= V_max`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussMarkov {
    mean: f64,
    sigma: f64,
    time_constant: f64,
    /// `phi = exp(-h / T)`.
    phi: f64,
    /// `sigma sqrt(1 - phi^2)`: the standard deviation of the noise added per step.
    drive: f64,
    lo: f64,
    hi: f64,
    value: f64,
}

impl GaussMarkov {
    /// A process with mean `mean`, stationary standard deviation `sigma`, correlation time
    /// `time_constant` [s] (`1/mu`), saturated to `[lo, hi]`, stepped every `step` seconds. It starts at
    /// its mean (clamped to the bounds).
    pub fn new(mean: f64, sigma: f64, time_constant: f64, lo: f64, hi: f64, step: f64) -> Self {
        let phi = if time_constant > 0.0 && step > 0.0 { exp(-step / time_constant) } else { 0.0 };
        Self {
            mean,
            sigma,
            time_constant,
            phi,
            drive: sigma * sqrt((1.0 - phi * phi).max(0.0)),
            lo,
            hi,
            value: sat(mean, lo, hi),
        }
    }

    /// Advances one step with the standard normal sample `xi` and returns the new value:
    /// `x_{k+1} = mean + phi (x_k - mean) + sigma sqrt(1 - phi^2) xi`, saturated.
    #[inline]
    pub fn step(&mut self, xi: f64) -> f64 {
        let x = self.mean + self.phi * (self.value - self.mean) + self.drive * xi;
        self.value = sat(x, self.lo, self.hi);
        self.value
    }

    /// The current value.
    pub fn value(&self) -> f64 {
        self.value
    }

    /// The mean the process relaxes to.
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// The stationary standard deviation (without saturation).
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The correlation time `T = 1/mu` [s].
    pub fn time_constant(&self) -> f64 {
        self.time_constant
    }

    /// Whether the process moves at all (`sigma > 0`).
    pub fn is_random(&self) -> bool {
        self.drive > 0.0
    }
}

/// How the Gauss–Markov current's speed varies with depth.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ProfileKind {
    /// The same speed at every depth.
    #[default]
    Uniform,
    /// `f(d) = ((h_w - d) / (h_w - d_ref))^p`: zero at the seabed, one at the reference depth.
    Power,
    /// Linear interpolation in a table of `(depth [m], factor)` points, held beyond its ends.
    Table,
}

/// Up to [`MAX_PROFILE_POINTS`] `(depth [m], factor)` points, written in TOML as
/// `table = [[0.0, 1.0], [5.0, 0.8]]`. Fixed capacity: no heap.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProfileTable {
    len: usize,
    points: [[f64; 2]; MAX_PROFILE_POINTS],
}

impl ProfileTable {
    /// A table from `points` (at most [`MAX_PROFILE_POINTS`]).
    pub fn new(points: &[[f64; 2]]) -> Result<Self> {
        if points.len() > MAX_PROFILE_POINTS {
            return Err(Error::param("scenario.current.profile.table", "at most 16 (depth, factor) points"));
        }
        let mut t = Self::default();
        for (dst, src) in t.points.iter_mut().zip(points) {
            *dst = *src;
        }
        t.len = points.len();
        Ok(t)
    }

    /// The points.
    pub fn points(&self) -> &[[f64; 2]] {
        self.points.get(..self.len).unwrap_or(&[])
    }

    /// The factor at `depth`: linear interpolation, the end values beyond the ends, 1 for an empty table.
    pub fn factor(&self, depth: f64) -> f64 {
        let p = self.points();
        let (Some(first), Some(last)) = (p.first(), p.last()) else { return 1.0 };
        if depth <= first[0] {
            return first[1];
        }
        for w in p.windows(2) {
            if let [a, b] = w {
                if depth <= b[0] {
                    let s = (depth - a[0]) / (b[0] - a[0]);
                    return a[1] + s * (b[1] - a[1]);
                }
            }
        }
        last[1]
    }
}

impl Serialize for ProfileTable {
    fn serialize<S: Serializer>(&self, serializer: S) -> core::result::Result<S::Ok, S::Error> {
        let mut seq = serializer.serialize_seq(Some(self.len))?;
        for p in self.points() {
            seq.serialize_element(p)?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for ProfileTable {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> core::result::Result<Self, D::Error> {
        struct TableVisitor;
        impl<'de> Visitor<'de> for TableVisitor {
            type Value = ProfileTable;
            fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str("at most 16 [depth, factor] pairs")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> core::result::Result<ProfileTable, A::Error> {
                let mut t = ProfileTable::default();
                while let Some(p) = seq.next_element::<[f64; 2]>()? {
                    let Some(slot) = t.points.get_mut(t.len) else {
                        return Err(serde::de::Error::invalid_length(t.len + 1, &self));
                    };
                    *slot = p;
                    t.len += 1;
                }
                Ok(t)
            }
        }
        deserializer.deserialize_seq(TableVisitor)
    }
}

/// The depth profile of the Gauss–Markov current (`[scenario.current.profile]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthProfile {
    /// `uniform`, `power` or `table`.
    pub kind: ProfileKind,
    /// Depth at which the configured speed holds (`power`) [m].
    pub reference_depth: f64,
    /// Exponent `p` of the power law (1/7 for a tidal current).
    pub exponent: f64,
    /// `(depth [m], factor)` points, depths increasing (`table`).
    pub table: ProfileTable,
}

impl Default for DepthProfile {
    fn default() -> Self {
        Self { kind: ProfileKind::Uniform, reference_depth: 0.0, exponent: 1.0 / 7.0, table: ProfileTable::default() }
    }
}

impl DepthProfile {
    /// The factor `f(d)` multiplying the Gauss–Markov speed at depth `depth` in water `water_depth` deep.
    #[inline]
    pub fn factor(&self, depth: f64, water_depth: f64) -> f64 {
        match self.kind {
            ProfileKind::Uniform => 1.0,
            ProfileKind::Power => {
                let above_bed = (water_depth - depth.max(0.0)).max(0.0);
                let r = above_bed / (water_depth - self.reference_depth);
                if r <= 0.0 {
                    0.0
                } else {
                    powf(r, self.exponent)
                }
            }
            ProfileKind::Table => self.table.factor(depth),
        }
    }

    /// Validates the profile for water `water_depth` deep.
    pub fn validate(&self, water_depth: f64) -> Result<()> {
        non_negative("scenario.current.profile.reference_depth", self.reference_depth)?;
        positive("scenario.current.profile.exponent", self.exponent)?;
        if self.kind == ProfileKind::Power && self.reference_depth >= water_depth {
            return Err(Error::param(
                "scenario.current.profile.reference_depth",
                "must be shallower than scenario.water_depth (the power law is zero at the seabed)",
            ));
        }
        let p = self.table.points();
        if self.kind == ProfileKind::Table && p.is_empty() {
            return Err(Error::param("scenario.current.profile.table", "kind = \"table\" needs at least one point"));
        }
        for (i, pt) in p.iter().enumerate() {
            if !pt[0].is_finite() || pt[0] < 0.0 {
                return Err(Error::param_at("scenario.current.profile.table", i, "depth must be finite and >= 0"));
            }
            if !pt[1].is_finite() || pt[1] < 0.0 {
                return Err(Error::param_at("scenario.current.profile.table", i, "factor must be finite and >= 0"));
            }
        }
        for (i, w) in p.windows(2).enumerate() {
            if let [a, b] = w {
                if b[0] <= a[0] {
                    return Err(Error::param_at(
                        "scenario.current.profile.table",
                        i + 1,
                        "depths must increase strictly",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The ocean current of a scenario (`[scenario.current]`): a constant part plus a Gauss–Markov part.
///
/// In TOML either a table or, as before, an array `current = [north, east, down]` (the constant part only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurrentConfig {
    /// Constant, uniform current in NED [m/s], added to the Gauss–Markov part.
    pub constant: [f64; 3],
    /// Mean speed `V_0` of the Gauss–Markov current at the profile's reference depth [m/s].
    pub speed: f64,
    /// Mean direction `beta_c`: degrees the current flows towards, clockwise from north.
    pub direction_deg: f64,
    /// Stationary standard deviation of the speed [m/s] (0: steady speed).
    pub speed_sigma: f64,
    /// Correlation time `1/mu` of the speed [s].
    pub speed_time_constant: f64,
    /// Lower bound of the speed [m/s].
    pub speed_min: f64,
    /// Upper bound of the speed [m/s].
    pub speed_max: f64,
    /// Stationary standard deviation of the direction [deg] (0: steady direction).
    pub direction_sigma_deg: f64,
    /// Correlation time `1/mu` of the direction [s].
    pub direction_time_constant: f64,
    /// Largest deviation of the direction from its mean [deg].
    pub direction_max_deviation_deg: f64,
    /// Vertical angle `alpha_c` of the Gauss–Markov current, positive down [deg].
    pub vertical_angle_deg: f64,
    /// How the speed varies with depth.
    pub profile: DepthProfile,
}

impl Default for CurrentConfig {
    fn default() -> Self {
        Self {
            constant: [0.0; 3],
            speed: 0.0,
            direction_deg: 0.0,
            speed_sigma: 0.0,
            speed_time_constant: 300.0,
            speed_min: 0.0,
            speed_max: 3.0,
            direction_sigma_deg: 0.0,
            direction_time_constant: 600.0,
            direction_max_deviation_deg: 180.0,
            vertical_angle_deg: 0.0,
            profile: DepthProfile::default(),
        }
    }
}

impl From<[f64; 3]> for CurrentConfig {
    /// A constant current in NED [m/s].
    fn from(constant: [f64; 3]) -> Self {
        Self { constant, ..Self::default() }
    }
}

impl CurrentConfig {
    /// A steady horizontal Gauss–Markov current of `speed` [m/s] flowing towards `direction_deg`.
    pub fn steady(speed: f64, direction_deg: f64) -> Self {
        Self { speed, direction_deg, ..Self::default() }
    }

    /// Whether the Gauss–Markov part contributes anything.
    pub fn has_gauss_markov(&self) -> bool {
        self.speed != 0.0 || self.speed_sigma != 0.0
    }

    /// Validates the current for water `water_depth` deep.
    pub fn validate(&self, water_depth: f64) -> Result<()> {
        for (i, &c) in self.constant.iter().enumerate() {
            if !c.is_finite() {
                return Err(Error::param_at("scenario.current.constant", i, "must be a finite number"));
            }
        }
        non_negative("scenario.current.speed_min", self.speed_min)?;
        finite("scenario.current.speed_max", self.speed_max)?;
        if self.speed_max < self.speed_min {
            return Err(Error::param("scenario.current.speed_max", "must not be below speed_min"));
        }
        non_negative("scenario.current.speed", self.speed)?;
        if self.speed < self.speed_min || self.speed > self.speed_max {
            return Err(Error::param("scenario.current.speed", "must lie in [speed_min, speed_max]"));
        }
        finite("scenario.current.direction_deg", self.direction_deg)?;
        non_negative("scenario.current.speed_sigma", self.speed_sigma)?;
        positive("scenario.current.speed_time_constant", self.speed_time_constant)?;
        non_negative("scenario.current.direction_sigma_deg", self.direction_sigma_deg)?;
        positive("scenario.current.direction_time_constant", self.direction_time_constant)?;
        non_negative("scenario.current.direction_max_deviation_deg", self.direction_max_deviation_deg)?;
        finite("scenario.current.vertical_angle_deg", self.vertical_angle_deg)?;
        if self.vertical_angle_deg.abs() > 90.0 {
            return Err(Error::param("scenario.current.vertical_angle_deg", "must lie in [-90, 90]"));
        }
        self.profile.validate(water_depth)
    }
}

/// `serde(deserialize_with)` helper: reads `[scenario.current]` as a table, or the older array form
/// `current = [north, east, down]` as a constant current.
pub fn deserialize_current<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> core::result::Result<CurrentConfig, D::Error> {
    struct CurrentVisitor;
    impl<'de> Visitor<'de> for CurrentVisitor {
        type Value = CurrentConfig;
        fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            f.write_str("a [scenario.current] table or an array [north, east, down] in m/s")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> core::result::Result<CurrentConfig, A::Error> {
            let c = <[f64; 3]>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq))?;
            Ok(CurrentConfig::from(c))
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> core::result::Result<CurrentConfig, A::Error> {
            CurrentConfig::deserialize(serde::de::value::MapAccessDeserializer::new(map))
        }
    }
    deserializer.deserialize_any(CurrentVisitor)
}

/// The current as the plant sees it: the constant part and the two Gauss–Markov processes with their
/// random stream. Stepping draws two normal samples and allocates nothing.
#[derive(Clone, Debug)]
pub struct Current {
    constant: Vector3<f64>,
    speed: GaussMarkov,
    /// Direction [rad].
    direction: GaussMarkov,
    cos_alpha: f64,
    sin_alpha: f64,
    profile: DepthProfile,
    water_depth: f64,
    active: bool,
    rng: ChaCha8Rng,
}

impl Current {
    /// Builds the current of `config` in water `water_depth` deep, stepped every `step` seconds, its random
    /// stream seeded by `seed`.
    pub fn new(config: &CurrentConfig, water_depth: f64, step: f64, seed: u64) -> Result<Self> {
        config.validate(water_depth)?;
        positive("sim.dt", step)?;
        let beta = config.direction_deg.to_radians();
        let dev = config.direction_max_deviation_deg.to_radians();
        let alpha = config.vertical_angle_deg.to_radians();
        Ok(Self {
            constant: Vector3::from(config.constant),
            speed: GaussMarkov::new(
                config.speed,
                config.speed_sigma,
                config.speed_time_constant,
                config.speed_min,
                config.speed_max,
                step,
            ),
            direction: GaussMarkov::new(
                beta,
                config.direction_sigma_deg.to_radians(),
                config.direction_time_constant,
                beta - dev,
                beta + dev,
                step,
            ),
            cos_alpha: cos(alpha),
            sin_alpha: sin(alpha),
            profile: config.profile,
            water_depth,
            active: config.has_gauss_markov(),
            rng: ChaCha8Rng::seed_from_u64(seed ^ CURRENT_SEED_SALT),
        })
    }

    /// Advances the Gauss–Markov processes by one step (two normal samples when they are random).
    #[inline]
    pub fn advance(&mut self) {
        if self.speed.is_random() {
            let xi: f64 = self.rng.sample(StandardNormal);
            self.speed.step(xi);
        }
        if self.direction.is_random() {
            let xi: f64 = self.rng.sample(StandardNormal);
            self.direction.step(xi);
        }
    }

    /// Replaces the constant part by `constant` (NED) [m/s]: for a host that prescribes the current over
    /// time between steps (the Gauss–Markov part, if any, is added to it as before).
    pub fn set_constant(&mut self, constant: Vector3<f64>) {
        self.constant = constant;
    }

    /// The Gauss–Markov speed at the reference depth [m/s].
    pub fn speed(&self) -> f64 {
        self.speed.value()
    }

    /// The Gauss–Markov direction [rad] (towards which the water flows, clockwise from north).
    pub fn direction(&self) -> f64 {
        self.direction.value()
    }

    /// Whether the current is its constant part alone, the same at every depth and time (no Gauss–Markov
    /// part; [`Current::set_constant`] can still replace it between steps).
    pub fn is_constant(&self) -> bool {
        !self.active
    }

    /// The current's velocity in NED at depth `depth` [m/s].
    #[inline]
    pub fn velocity(&self, depth: f64) -> Vector3<f64> {
        if !self.active {
            return self.constant;
        }
        let v = self.speed.value() * self.profile.factor(depth, self.water_depth);
        let b = self.direction.value();
        let h = v * self.cos_alpha;
        self.constant + Vector3::new(h * cos(b), h * sin(b), v * self.sin_alpha)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles() {
        let p = DepthProfile { kind: ProfileKind::Power, reference_depth: 5.0, ..DepthProfile::default() };
        p.validate(10.0).unwrap();
        assert!((p.factor(5.0, 10.0) - 1.0).abs() < 1e-12);
        assert_eq!(p.factor(10.0, 10.0), 0.0);
        assert_eq!(p.factor(12.0, 10.0), 0.0);
        assert!((p.factor(0.0, 10.0) - 2f64.powf(1.0 / 7.0)).abs() < 1e-12);
        let t = DepthProfile {
            kind: ProfileKind::Table,
            table: ProfileTable::new(&[[0.0, 1.0], [10.0, 0.5]]).unwrap(),
            ..DepthProfile::default()
        };
        t.validate(20.0).unwrap();
        assert!((t.factor(5.0, 20.0) - 0.75).abs() < 1e-12);
        assert_eq!(t.factor(30.0, 20.0), 0.5);
        let bad = DepthProfile { table: ProfileTable::new(&[[5.0, 1.0], [5.0, 0.5]]).unwrap(), ..t };
        assert_eq!(bad.validate(20.0).unwrap_err().field(), Some("scenario.current.profile.table"));
    }

    #[test]
    fn steady_current_points_where_it_flows() {
        let c = Current::new(&CurrentConfig::steady(0.2, 90.0), 30.0, 0.05, 1).unwrap();
        let v = c.velocity(5.0);
        assert!((v - Vector3::new(0.0, 0.2, 0.0)).norm() < 1e-12, "{v}");
    }
}
