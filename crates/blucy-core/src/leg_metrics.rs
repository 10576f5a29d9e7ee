//! The tracking errors of each straight leg of a run (docs/metrics.md): a survey line is useful only at its
//! depth and on its track, so the depth and cross-track errors are reported per leg, not only over the
//! whole mission.
//!
//! Leg `k` is the segment `WP_k -> WP_k+1`; its rows are the logged rows whose active segment is `k` and
//! whose path coordinate lies outside every turn window (the straight-leg rows of
//! [`Metrics`](crate::metrics::Metrics): `turn_window` metres of path centred on each interior waypoint
//! count as the turn), after `settle_time`. A leg that the run never flew straight (too short for the turn
//! windows, or not reached) has no samples and reports NaN.

use crate::guidance::path::Path;
use crate::log::Log;
use crate::metrics::MetricsConfig;

/// The turn windows of a path: `turn_window` metres of path centred on each waypoint but the first.
#[derive(Clone, Debug)]
pub struct TurnWindows {
    /// Arclength of every waypoint but the first, non-decreasing.
    corners: Vec<f64>,
    half: f64,
}

impl TurnWindows {
    /// The turn windows of `path` with `config.turn_window`.
    pub fn new<W: AsRef<[[f64; 3]]>>(path: &Path<W>, config: &MetricsConfig) -> Self {
        Self { corners: path.arclengths().skip(1).collect(), half: 0.5 * config.turn_window }
    }

    /// Whether the path coordinate `s` [m] is in a turn window. The nearest corner is found by bisection,
    /// so the cost does not grow with the number of waypoints.
    pub fn contains(&self, s: f64) -> bool {
        let k = self.corners.partition_point(|&c| c < s);
        self.near(s, k)
    }

    /// [`TurnWindows::contains`] for path coordinates taken in order: `cursor` (0 at the first call) is
    /// moved from the previous coordinate's corner to this one's, a step or two along the log instead of a
    /// bisection. The same answer for any `s` and any starting `cursor`.
    #[inline]
    pub fn contains_from(&self, s: f64, cursor: &mut usize) -> bool {
        // The first corner not below s (`partition_point` of the corners, non-decreasing): forward past
        // those below s, back over those not below it. (A NaN s stops both at once: no corner is near it.)
        let mut k = (*cursor).min(self.corners.len());
        while self.corners.get(k).is_some_and(|&c| c < s) {
            k += 1;
        }
        while k > 0 && self.corners.get(k - 1).is_some_and(|&c| c >= s) {
            k -= 1;
        }
        *cursor = k;
        self.near(s, k)
    }

    /// Whether `s` is within the half window of corner `k` or `k - 1`.
    #[inline]
    fn near(&self, s: f64, k: usize) -> bool {
        let near = |i: usize| self.corners.get(i).is_some_and(|&c| (s - c).abs() <= self.half);
        near(k) || (k > 0 && near(k - 1))
    }
}

/// The errors on one straight leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegMetrics {
    /// The leg: segment `WP_leg -> WP_leg+1` (0-based waypoint numbers, as in the mission file).
    pub leg: usize,
    /// Logged rows on its straight part after the settle time.
    pub samples: usize,
    /// RMS depth error `z_e` there [m] (NaN without samples).
    pub depth_rms: f64,
    /// Largest |depth error| there [m] (NaN without samples).
    pub depth_max: f64,
    /// RMS cross-track error `y_e` there [m] (NaN without samples).
    pub xte_rms: f64,
    /// Largest |cross-track error| there [m] (NaN without samples).
    pub xte_max: f64,
}

#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    n: usize,
    z2: f64,
    z_max: f64,
    y2: f64,
    y_max: f64,
}

impl Sums {
    fn leg(&self, leg: usize) -> LegMetrics {
        let nan_if_empty = |x: f64| if self.n == 0 { f64::NAN } else { x };
        let n = self.n.max(1) as f64;
        LegMetrics {
            leg,
            samples: self.n,
            depth_rms: nan_if_empty((self.z2 / n).sqrt()),
            depth_max: nan_if_empty(self.z_max),
            xte_rms: nan_if_empty((self.y2 / n).sqrt()),
            xte_max: nan_if_empty(self.y_max),
        }
    }
}

/// The sums of every leg, row by row: what [`LegMetrics::from_log`] accumulates, for a pass over the log
/// that computes other metrics too ([`crate::metrics::Metrics::with_legs`]).
#[derive(Clone, Debug)]
pub(crate) struct LegSums {
    sums: Vec<Sums>,
}

impl LegSums {
    /// No rows yet on any of the `segments` legs.
    pub(crate) fn new(segments: usize) -> Self {
        Self { sums: vec![Sums::default(); segments] }
    }

    /// A row on the straight part of segment `seg` (as logged) after the settle time, with its depth and
    /// cross-track errors `z` and `y`; a row of no segment (not finite, negative, beyond the last) counts
    /// nowhere.
    #[inline]
    pub(crate) fn add(&mut self, seg: f64, z: f64, y: f64) {
        if !(seg.is_finite() && seg >= 0.0) {
            return;
        }
        self.add_at(Some(seg as usize), z, y);
    }

    /// [`LegSums::add`] for the segment's index `k` (`None`: no segment), converted by the caller.
    #[inline]
    pub(crate) fn add_at(&mut self, k: Option<usize>, z: f64, y: f64) {
        let Some(acc) = k.and_then(|k| self.sums.get_mut(k)) else { return };
        acc.n += 1;
        acc.z2 += z * z;
        acc.z_max = acc.z_max.max(z.abs());
        acc.y2 += y * y;
        acc.y_max = acc.y_max.max(y.abs());
    }

    /// The legs' metrics, one per segment in order.
    pub(crate) fn legs(&self) -> Vec<LegMetrics> {
        self.sums.iter().enumerate().map(|(k, a)| a.leg(k)).collect()
    }
}

impl LegMetrics {
    /// The errors of every leg of `path` (one entry per segment, in order) from `log`.
    pub fn from_log<W: AsRef<[[f64; 3]]>>(log: &Log, path: &Path<W>, config: &MetricsConfig) -> Vec<Self> {
        let turns = TurnWindows::new(path, config);
        let mut sums = LegSums::new(path.num_segments());
        let at = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(f64::NAN);
        let mut cursor = 0;
        for i in 0..log.n {
            let (t, seg, s) = (at(&log.t, i), at(&log.segment, i), at(&log.s, i));
            let settled = t >= config.settle_time; // false for a NaN time too
            if !settled || turns.contains_from(s, &mut cursor) {
                continue;
            }
            sums.add(seg, at(&log.z_e, i), at(&log.y_e, i));
        }
        sums.legs()
    }

    /// The largest of the legs' RMS depth errors [m] (the worst line of a survey; NaN when no leg has
    /// samples).
    pub fn worst_depth_rms(legs: &[Self]) -> f64 {
        legs.iter().map(|l| l.depth_rms).filter(|x| x.is_finite()).fold(f64::NAN, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cursor gives the bisection's answer whatever the order of the coordinates and wherever it
    /// starts: forwards, backwards, jumps, repeated corners, NaN and infinities.
    #[test]
    fn the_cursor_agrees_with_the_bisection() {
        let wps = [[0.0, 0.0, 5.0], [20.0, 0.0, 5.0], [20.0, 3.0, 5.0], [0.0, 3.0, 5.0], [0.0, 40.0, 5.0]];
        let path = Path::new(&wps).unwrap();
        let turns = TurnWindows::new(&path, &MetricsConfig::default());
        let mut coords: Vec<f64> = (-100..1200).map(|k| f64::from(k) * 0.05).collect();
        coords.extend((0..600).map(|k| 60.0 - f64::from(k) * 0.11));
        coords.extend([f64::NAN, 3.0, f64::INFINITY, 17.5, f64::NEG_INFINITY, 43.0, 20.0, 23.0, 25.0, 43.0]);
        for start in [0, 2, 4, 99] {
            let mut cursor = start;
            for &s in &coords {
                assert_eq!(turns.contains_from(s, &mut cursor), turns.contains(s), "s = {s}");
            }
        }
    }
}
