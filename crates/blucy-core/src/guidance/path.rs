//! The waypoint path: straight segments `WP_k -> WP_k+1` in local NED (DESIGN §3.4).
//!
//! Storage is fixed-capacity (no heap): up to [`MAX_WAYPOINTS`] waypoints, with the tangent angle, the
//! horizontal length and the cumulative horizontal arclength of every segment computed once in
//! [`Path::new`], so that guidance never loops over the waypoints per step.
//!
//! The path coordinate is the *horizontal* arclength: the vertical profile is `z` interpolated linearly
//! in horizontal arclength along each segment, so a segment is parametrised by its horizontal length
//! `length_xy` and its depth change `dz`. The path tangent angle of a segment is
//! `psi_p = atan2(dy, dx)` (paper, below eq 8: `psi_p = atan2(y_d_dot, x_d_dot)`).

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::math::{atan2, sqrt};

/// Maximum number of waypoints a [`Path`] holds.
pub const MAX_WAYPOINTS: usize = 256;

/// Segments shorter than this horizontally [m] have no defined tangent and are rejected.
pub const MIN_HORIZONTAL_LENGTH: f64 = 1e-6;

/// One straight segment `start -> end` of a [`Path`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// First waypoint (NED, m).
    pub start: Vector3<f64>,
    /// Second waypoint (NED, m).
    pub end: Vector3<f64>,
    /// Path tangent angle `psi_p = atan2(dy, dx)` [rad] in `(-pi, pi]` (paper, below eq 8).
    pub psi_p: f64,
    /// Horizontal length `sqrt(dx^2 + dy^2)` [m], at least [`MIN_HORIZONTAL_LENGTH`].
    pub length_xy: f64,
    /// Depth change `z_end - z_start` [m] (positive: the segment descends).
    pub dz: f64,
}

impl Segment {
    /// Unit horizontal tangent `(cos psi_p, sin psi_p)`, computed without trigonometry as
    /// `(dx, dy) / length_xy`.
    #[inline]
    pub fn tangent(&self) -> (f64, f64) {
        ((self.end.x - self.start.x) / self.length_xy, (self.end.y - self.start.y) / self.length_xy)
    }

    /// Slope `dz / length_xy` of the vertical profile (depth per metre of horizontal arclength).
    #[inline]
    pub fn slope(&self) -> f64 {
        self.dz / self.length_xy
    }

    /// Point at horizontal arclength `sigma` from `start` (not clamped: outside `[0, length_xy]` it
    /// extrapolates the straight line, depth included).
    #[inline]
    pub fn point_at(&self, sigma: f64) -> Vector3<f64> {
        let (c, s) = self.tangent();
        Vector3::new(self.start.x + sigma * c, self.start.y + sigma * s, self.start.z + sigma * self.slope())
    }
}

/// A validated waypoint path in local NED coordinates (x north, y east, z down; metres).
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    waypoints: [[f64; 3]; MAX_WAYPOINTS],
    /// Cumulative horizontal arclength at each waypoint.
    arclength: [f64; MAX_WAYPOINTS],
    /// Tangent angle of segment k (index k; unused past `len - 1`).
    psi_p: [f64; MAX_WAYPOINTS],
    /// Horizontal length of segment k.
    length_xy: [f64; MAX_WAYPOINTS],
    len: usize,
}

impl Path {
    /// Builds a path from waypoints `[x, y, z]` (NED, m).
    ///
    /// Rejected, with [`Error::InvalidPath`] naming the offending waypoint: fewer than two or more than
    /// [`MAX_WAYPOINTS`] waypoints, non-finite coordinates, a repeated waypoint (zero-length segment,
    /// `index` = its first waypoint) and a purely vertical segment (horizontal length below
    /// [`MIN_HORIZONTAL_LENGTH`]: the tangent `psi_p` is undefined).
    pub fn new(waypoints: &[[f64; 3]]) -> Result<Self> {
        let n = waypoints.len();
        if n < 2 {
            return Err(Error::InvalidPath { index: n, reason: "a path needs at least two waypoints" });
        }
        if n > MAX_WAYPOINTS {
            return Err(Error::InvalidPath { index: MAX_WAYPOINTS, reason: "too many waypoints (at most 256)" });
        }
        let mut path = Self {
            waypoints: [[0.0; 3]; MAX_WAYPOINTS],
            arclength: [0.0; MAX_WAYPOINTS],
            psi_p: [0.0; MAX_WAYPOINTS],
            length_xy: [0.0; MAX_WAYPOINTS],
            len: n,
        };
        for (k, (wp, slot)) in waypoints.iter().zip(path.waypoints.iter_mut()).enumerate() {
            if !wp.iter().all(|c| c.is_finite()) {
                return Err(Error::InvalidPath { index: k, reason: "waypoint coordinates must be finite numbers" });
            }
            *slot = *wp;
        }
        let mut s = 0.0;
        for (k, pair) in waypoints.windows(2).enumerate() {
            let [a, b] = pair else { continue };
            let (dx, dy, dz) = (b[0] - a[0], b[1] - a[1], b[2] - a[2]);
            let l_xy = sqrt(dx * dx + dy * dy);
            if sqrt(dx * dx + dy * dy + dz * dz) < MIN_HORIZONTAL_LENGTH {
                return Err(Error::InvalidPath {
                    index: k,
                    reason: "zero-length segment: waypoint repeated by the next one",
                });
            }
            if l_xy < MIN_HORIZONTAL_LENGTH {
                return Err(Error::InvalidPath {
                    index: k,
                    reason: "purely vertical segment: its horizontal direction (path tangent) is undefined",
                });
            }
            if let (Some(p), Some(l)) = (path.psi_p.get_mut(k), path.length_xy.get_mut(k)) {
                *p = atan2(dy, dx);
                *l = l_xy;
            }
            s += l_xy;
            if let Some(a) = path.arclength.get_mut(k + 1) {
                *a = s;
            }
        }
        Ok(path)
    }

    /// Number of waypoints (at least 2).
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always `false`: a valid path has at least two waypoints (provided for API completeness).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of segments, `len() - 1`.
    #[inline]
    pub fn num_segments(&self) -> usize {
        self.len.saturating_sub(1)
    }

    /// The waypoints as given.
    #[inline]
    pub fn waypoints(&self) -> &[[f64; 3]] {
        self.waypoints.get(..self.len).unwrap_or(&[])
    }

    /// Waypoint `k`, or `None` past the end.
    #[inline]
    pub fn waypoint(&self, k: usize) -> Option<Vector3<f64>> {
        self.waypoints().get(k).map(|w| Vector3::new(w[0], w[1], w[2]))
    }

    /// Segment `k` (`WP_k -> WP_k+1`), or `None` if `k >= num_segments()`.
    #[inline]
    pub fn segment(&self, k: usize) -> Option<Segment> {
        if k >= self.num_segments() {
            return None;
        }
        let start = self.waypoint(k)?;
        let end = self.waypoint(k + 1)?;
        Some(Segment {
            start,
            end,
            psi_p: *self.psi_p.get(k)?,
            length_xy: *self.length_xy.get(k)?,
            dz: end.z - start.z,
        })
    }

    /// Cumulative horizontal arclength at waypoint `k` [m] (0 at the first waypoint); past the last
    /// waypoint, the total length.
    #[inline]
    pub fn arclength(&self, k: usize) -> f64 {
        let k = k.min(self.len.saturating_sub(1));
        self.arclength.get(k).copied().unwrap_or(0.0)
    }

    /// Total horizontal length of the path [m].
    #[inline]
    pub fn total_length(&self) -> f64 {
        self.arclength(self.len.saturating_sub(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI};

    fn err_index(r: Result<Path>) -> (usize, &'static str) {
        match r {
            Err(Error::InvalidPath { index, reason }) => (index, reason),
            other => panic!("expected InvalidPath, got {other:?}"),
        }
    }

    #[test]
    fn rejects_too_few_and_too_many_waypoints() {
        assert_eq!(err_index(Path::new(&[])).0, 0);
        assert_eq!(err_index(Path::new(&[[1.0, 2.0, 3.0]])).0, 1);
        let mut many = [[0.0; 3]; MAX_WAYPOINTS + 1];
        for (k, w) in many.iter_mut().enumerate() {
            w[0] = k as f64;
        }
        assert_eq!(err_index(Path::new(&many)).0, MAX_WAYPOINTS);
        // Exactly the capacity is fine.
        let p = Path::new(&many[..MAX_WAYPOINTS]).unwrap();
        assert_eq!(p.len(), MAX_WAYPOINTS);
        assert!((p.total_length() - (MAX_WAYPOINTS - 1) as f64).abs() < 1e-9);
    }

    #[test]
    fn rejects_non_finite_coordinates() {
        let (i, _) = err_index(Path::new(&[[0.0, 0.0, 0.0], [1.0, f64::NAN, 0.0], [2.0, 0.0, 0.0]]));
        assert_eq!(i, 1);
        let (i, _) = err_index(Path::new(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, f64::INFINITY]]));
        assert_eq!(i, 2);
    }

    #[test]
    fn rejects_repeated_waypoint_and_vertical_segment() {
        let (i, reason) = err_index(Path::new(&[[0.0, 0.0, 0.0], [5.0, 1.0, 2.0], [5.0, 1.0, 2.0]]));
        assert_eq!(i, 1);
        assert!(reason.contains("zero-length"));
        let (i, reason) = err_index(Path::new(&[[0.0, 0.0, 0.0], [0.0, 0.0, 5.0], [10.0, 0.0, 5.0]]));
        assert_eq!(i, 0);
        assert!(reason.contains("vertical"));
        // A steep but not vertical segment is fine.
        assert!(Path::new(&[[0.0, 0.0, 0.0], [0.01, 0.0, 5.0]]).is_ok());
    }

    #[test]
    fn geometry_of_segments() {
        let p = Path::new(&[[0.0, 0.0, 0.0], [3.0, 4.0, 1.0], [3.0, -6.0, 1.0], [-7.0, -6.0, 0.0]]).unwrap();
        assert_eq!(p.len(), 4);
        assert_eq!(p.num_segments(), 3);
        assert!(!p.is_empty());
        assert_eq!(p.waypoints().len(), 4);
        assert_eq!(p.waypoint(1), Some(Vector3::new(3.0, 4.0, 1.0)));
        assert_eq!(p.waypoint(4), None);
        assert!(p.segment(3).is_none());
        let s0 = p.segment(0).unwrap();
        assert!((s0.length_xy - 5.0).abs() < 1e-12);
        assert!((s0.dz - 1.0).abs() < 1e-12);
        assert!((s0.psi_p - atan2(4.0, 3.0)).abs() < 1e-12);
        let (c, s) = s0.tangent();
        assert!((c * c + s * s - 1.0).abs() < 1e-12);
        assert!((s0.point_at(s0.length_xy) - s0.end).norm() < 1e-12);
        assert!((p.segment(1).unwrap().psi_p + FRAC_PI_2).abs() < 1e-12); // heading west (-y)
        assert!((p.segment(2).unwrap().psi_p - PI).abs() < 1e-12); // heading south (-x)
                                                                   // Cumulative horizontal arclength: 5, 10, 10.
        assert_eq!(p.arclength(0), 0.0);
        assert!((p.arclength(1) - 5.0).abs() < 1e-12);
        assert!((p.arclength(2) - 15.0).abs() < 1e-12);
        assert!((p.arclength(3) - 25.0).abs() < 1e-12);
        assert_eq!(p.total_length(), p.arclength(3));
        assert_eq!(p.arclength(99), p.total_length());
    }
}
