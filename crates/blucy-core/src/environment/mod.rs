//! The sea around the vehicle: ocean currents (constant plus Gauss–Markov, with a depth profile) and
//! linear irregular waves, and the force of accelerating water on the vehicle (see docs/sea.md).
//!
//! [`Sea::advance`] is called once per plant step: it steps the Gauss–Markov current and evaluates the
//! waves at the step's midpoint time and the vehicle's position, giving the [`Flow`] that the plant holds
//! over the step (as it holds the rpm commands). It allocates nothing.

pub mod current;
pub mod morison;
pub mod waves;

use nalgebra::Vector3;

use crate::error::{positive, Result};
pub use current::{Current, CurrentConfig, DepthProfile, GaussMarkov, ProfileKind, ProfileTable};
pub use morison::FluidInertia;
pub use waves::{Spectrum, WaveComponent, WaveKinematics, Waves, WavesConfig};

/// The motion of the water at the vehicle, in NED, held over one plant step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Flow {
    /// Velocity of the current (constant plus Gauss–Markov, at the vehicle's depth) [m/s].
    pub current: Vector3<f64>,
    /// Velocity of the wave particles [m/s].
    pub wave_velocity: Vector3<f64>,
    /// Acceleration of the wave particles [m/s^2].
    pub wave_acceleration: Vector3<f64>,
    /// Elevation of the sea surface above the vehicle's horizontal position [m] (up; 0 in calm water).
    pub elevation: f64,
}

impl Flow {
    /// The water velocity the vehicle moves relative to: current plus waves [m/s].
    #[inline]
    pub fn velocity(&self) -> Vector3<f64> {
        self.current + self.wave_velocity
    }
}

/// Current and waves of a scenario, with their state.
#[derive(Clone, Debug)]
pub struct Sea {
    current: Current,
    waves: Waves,
}

impl Sea {
    /// The sea of a scenario in water `water_depth` deep, with gravity `gravity`, stepped every `step`
    /// seconds; its random streams seeded by `seed`.
    pub fn new(
        current: &CurrentConfig,
        waves: &WavesConfig,
        water_depth: f64,
        gravity: f64,
        step: f64,
        seed: u64,
    ) -> Result<Self> {
        positive("scenario.water_depth", water_depth)?;
        Ok(Self {
            current: Current::new(current, water_depth, step, seed)?,
            waves: Waves::new(waves, water_depth, gravity, seed)?,
        })
    }

    /// The current model.
    pub fn current(&self) -> &Current {
        &self.current
    }

    /// The current model, to change its constant part between steps ([`Current::set_constant`]).
    pub fn current_mut(&mut self) -> &mut Current {
        &mut self.current
    }

    /// The wave model.
    pub fn waves(&self) -> &Waves {
        &self.waves
    }

    /// The water's motion at `position` (NED) and time `t`, without advancing anything.
    // Inlined where the plant step holds the flow: returned from a call, its fields were written to the
    // stack as scalars and read back as vectors, a load that waits for the stores to complete.
    #[allow(clippy::inline_always)]
    #[inline(always)]
    pub fn flow(&self, t: f64, position: &Vector3<f64>) -> Flow {
        let current = self.current.velocity(position.z);
        if self.waves.is_calm() {
            return Flow { current, ..Flow::default() };
        }
        let k = self.waves.kinematics(t, position);
        Flow { current, wave_velocity: k.velocity, wave_acceleration: k.acceleration, elevation: k.elevation }
    }

    /// Advances the Gauss–Markov current by one step and returns the flow to hold over the step from `t`
    /// to `t + step`: the current after the step, the waves at the midpoint `t + step / 2` (second-order
    /// accurate in the step for the waves' time variation), both at `position`.
    #[inline]
    pub fn advance(&mut self, t: f64, step: f64, position: &Vector3<f64>) -> Flow {
        self.current.advance();
        self.flow(t + 0.5 * step, position)
    }
}
