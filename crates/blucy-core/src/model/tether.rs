//! The fibre-optic tether: a lumped-mass cable from a surface attachment (fixed, or carried by a support
//! vessel at a set velocity) to an attachment point on the vehicle, with the cable's weight in water, its
//! elasticity (tension only, with Kelvin-Voigt material damping) and its normal and tangential quadratic
//! drag in the current (Morison drag on a cylinder, the cable-dynamics form of Ablow & Schechter 1983 and
//! Buckham, Driscoll & Nahon 2004). The model and its verification are described in `docs/tether.md`.
//!
//! The cable of unstretched length `L` is cut into `n` segments of length `l0 = L / n`; node `0` is the
//! surface attachment, node `n` the vehicle's attachment point, both moved kinematically; the `n - 1`
//! interior nodes carry the mass of one segment (cable plus added mass of the displaced water) and move
//! under
//!
//! ```text
//! m_i p_i'' = T_i e_i - T_{i-1} e_{i-1} + w l0 k + f_drag,i                      (docs/tether.md, eq T1)
//! T_j = max(0, EA eps_j + eta eps_j'),  eps_j = (|p_{j+1} - p_j| - l0) / l0         (eq T2)
//! f_drag,i = -1/2 rho d l0 (Cd_n |v_n| v_n + pi Cd_t |v_t| v_t),  v = p_i' - v_c    (eq T3)
//! ```
//!
//! with `e_j` the unit vector of segment `j`, `k` the NED down axis and `v_t`, `v_n` the tangential and
//! normal parts of the relative velocity at the node. The nodes are integrated with symplectic
//! (semi-implicit) Euler at a sub-step below the axial stability limit; the drag is taken implicitly in
//! the new velocity (each component is a scalar damper), so it dissipates energy at any step. The force on
//! the vehicle is the tension of the last segment plus the half segment of weight and drag lumped at the
//! vehicle's node.
//!
//! Everything is held in fixed arrays of [`MAX_SEGMENTS`]` + 1` nodes: the step allocates nothing and
//! cannot panic.

use nalgebra::{Matrix3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::math::sqrt;

/// Largest number of segments a tether can be cut into (the arrays' fixed capacity).
pub const MAX_SEGMENTS: usize = 64;
const MAX_NODES: usize = MAX_SEGMENTS + 1;
/// Largest number of sub-steps per plant step ([`TetherParams::check_step`] rejects a cable that needs more).
pub const MAX_SUBSTEPS: usize = 2000;
/// Fraction of the axial stability limit `sqrt(m / k)` used as the sub-step.
const SUBSTEP_SAFETY: f64 = 0.4;
/// Added-mass coefficient of the cable, applied in all directions (a cylinder's normal value, 1; see
/// docs/tether.md for this simplification).
const ADDED_MASS_COEFFICIENT: f64 = 1.0;

/// Parameters of the cable. The defaults describe a thin fibre-optic ROV tether; where each number comes
/// from is in `docs/tether.md`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TetherParams {
    /// Unstretched length paid out [m].
    pub length: f64,
    /// Outer diameter [m].
    pub diameter: f64,
    /// Mass per metre in air [kg/m].
    pub mass_per_metre: f64,
    /// Weight in water per metre (weight minus buoyancy, positive when the cable sinks) [N/m].
    pub weight_in_water: f64,
    /// Normal drag coefficient (on the diameter).
    pub cd_normal: f64,
    /// Tangential (skin-friction) drag coefficient (on the wetted surface `pi d`).
    pub cd_tangential: f64,
    /// Axial stiffness `EA` [N].
    pub axial_stiffness: f64,
    /// Damping ratio of one segment's axial mode (Kelvin-Voigt material damping), in `[0, 1)`.
    pub axial_damping_ratio: f64,
    /// Number of segments (at most [`MAX_SEGMENTS`]).
    pub segments: usize,
    /// Density of the water [kg/m^3].
    pub water_density: f64,
}

impl Default for TetherParams {
    fn default() -> Self {
        Self {
            length: 150.0,
            diameter: 0.0035,
            mass_per_metre: 0.0125,
            weight_in_water: 0.026,
            cd_normal: 1.2,
            cd_tangential: 0.01,
            axial_stiffness: 50_000.0,
            axial_damping_ratio: 0.5,
            segments: 20,
            water_density: 1025.0,
        }
    }
}

fn check(field: &'static str, ok: bool, reason: &'static str) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Error::param(field, reason))
    }
}

impl TetherParams {
    /// Validates the parameters; errors name the field as `scenario.tether.cable.<field>`.
    pub fn validate(&self) -> Result<()> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        check("scenario.tether.cable.length", pos(self.length), "must be a positive number of metres")?;
        check("scenario.tether.cable.diameter", pos(self.diameter), "must be a positive number of metres")?;
        check("scenario.tether.cable.mass_per_metre", pos(self.mass_per_metre), "must be positive [kg/m]")?;
        check(
            "scenario.tether.cable.weight_in_water",
            self.weight_in_water.is_finite(),
            "must be a finite number [N/m]",
        )?;
        check(
            "scenario.tether.cable.cd_normal",
            self.cd_normal.is_finite() && self.cd_normal >= 0.0,
            "must not be negative",
        )?;
        check(
            "scenario.tether.cable.cd_tangential",
            self.cd_tangential.is_finite() && self.cd_tangential >= 0.0,
            "must not be negative",
        )?;
        check("scenario.tether.cable.axial_stiffness", pos(self.axial_stiffness), "must be positive [N]")?;
        check(
            "scenario.tether.cable.axial_damping_ratio",
            self.axial_damping_ratio.is_finite() && (0.0..1.0).contains(&self.axial_damping_ratio),
            "must be in [0, 1)",
        )?;
        check(
            "scenario.tether.cable.segments",
            (2..=MAX_SEGMENTS).contains(&self.segments),
            "must be between 2 and 64",
        )?;
        check("scenario.tether.cable.water_density", pos(self.water_density), "must be positive [kg/m^3]")?;
        Ok(())
    }

    /// Unstretched segment length `l0 = L / n` [m].
    pub fn segment_length(&self) -> f64 {
        self.length / self.segments as f64
    }

    /// Mass of one interior node: one segment of cable plus its added mass [kg].
    pub fn node_mass(&self) -> f64 {
        let area = core::f64::consts::PI * self.diameter * self.diameter / 4.0;
        (self.mass_per_metre + ADDED_MASS_COEFFICIENT * self.water_density * area) * self.segment_length()
    }

    /// Sub-step of the node integration: `SUBSTEP_SAFETY sqrt(m / k)` with `k = EA / l0` the segment's
    /// axial stiffness (the chain's highest mode has `omega = 2 sqrt(k / m)`; symplectic Euler is
    /// stable for `h omega < 2`, less with damping).
    pub fn max_substep(&self) -> f64 {
        SUBSTEP_SAFETY * sqrt(self.node_mass() * self.segment_length() / self.axial_stiffness)
    }

    /// Checks that a plant step `dt` needs at most [`MAX_SUBSTEPS`] sub-steps.
    pub fn check_step(&self, dt: f64) -> Result<()> {
        let q = dt / self.max_substep();
        check(
            "scenario.tether.cable.axial_stiffness",
            q.is_finite() && q <= MAX_SUBSTEPS as f64,
            "too stiff for the plant step: more than 2000 sub-steps per step (lower it, or the segments)",
        )
    }

    /// Number of sub-steps per plant step `dt` (at most [`MAX_SUBSTEPS`]).
    pub fn substeps(&self, dt: f64) -> usize {
        let q = dt / self.max_substep();
        if !(q.is_finite() && q >= 1.0) {
            return 1;
        }
        let q = q.min(MAX_SUBSTEPS as f64);
        let n = q as usize;
        if (n as f64) < q {
            n + 1
        } else {
            n
        }
    }
}

/// The state of a tether: node positions and velocities in NED [m, m/s].
#[derive(Clone, Debug)]
pub struct Tether {
    params: TetherParams,
    n: usize,
    l0: f64,
    m: f64,
    /// Viscous coefficient of one segment's Kelvin-Voigt damper, `eta / l0` [N s/m].
    c_axial: f64,
    pos: [Vector3<f64>; MAX_NODES],
    vel: [Vector3<f64>; MAX_NODES],
}

/// Segment `j`'s unit vector, length and tension (eq T2).
fn segment(
    params: &TetherParams,
    l0: f64,
    c_axial: f64,
    p: &[Vector3<f64>],
    v: &[Vector3<f64>],
    j: usize,
) -> (Vector3<f64>, f64, f64) {
    let (Some(a), Some(b), Some(va), Some(vb)) = (p.get(j), p.get(j + 1), v.get(j), v.get(j + 1)) else {
        return (Vector3::zeros(), 0.0, 0.0);
    };
    let d = b - a;
    let len = d.norm();
    if len <= 0.0 {
        return (Vector3::zeros(), 0.0, 0.0);
    }
    let e = d / len;
    let elastic = params.axial_stiffness * (len - l0) / l0;
    let t = (elastic + c_axial * e.dot(&(vb - va))).max(0.0);
    // A slack segment carries nothing, not even damping (the cable cannot push).
    let t = if len < l0 { 0.0 } else { t };
    (e, len, t)
}

impl Tether {
    /// A tether from `top` to `bottom` (NED [m]), at rest. The interior nodes start on the two straight
    /// legs of a "V" hanging below the chord (each leg half the length, so that no segment is stretched,
    /// whatever the chord's slope) when the cable is longer than the chord, or evenly along the chord
    /// (stretched) when it is not.
    pub fn new(params: &TetherParams, top: &Vector3<f64>, bottom: &Vector3<f64>) -> Result<Self> {
        params.validate()?;
        let n = params.segments;
        let l0 = params.segment_length();
        let m = params.node_mass();
        let k = params.axial_stiffness / l0;
        let c_axial = 2.0 * params.axial_damping_ratio * sqrt(k * m);
        let mut pos = [Vector3::zeros(); MAX_NODES];
        let chord = bottom - top;
        let dist = chord.norm();
        let half = params.length / 2.0;
        // The V's apex lies on the chord's perpendicular bisector, `sag` from the midpoint so that each leg
        // is L/2 long, in the direction of the down axis with its component along the chord removed (north
        // for a vertical chord).
        let sag = if half > dist / 2.0 { sqrt(half * half - dist * dist / 4.0) } else { 0.0 };
        let down = Vector3::new(0.0, 0.0, 1.0);
        let across = if dist > 0.0 { down - chord * (chord.dot(&down) / (dist * dist)) } else { down };
        let across = if across.norm() > 1e-9 { across / across.norm() } else { Vector3::new(1.0, 0.0, 0.0) };
        let apex = top + chord / 2.0 + across * sag;
        for (i, p) in pos.iter_mut().enumerate().take(n + 1) {
            let s = i as f64 / n as f64;
            *p = if s <= 0.5 { top + (apex - top) * (2.0 * s) } else { apex + (bottom - apex) * (2.0 * s - 1.0) };
        }
        Ok(Self { params: params.clone(), n, l0, m, c_axial, pos, vel: [Vector3::zeros(); MAX_NODES] })
    }

    /// A tether whose nodes are placed at `nodes` (NED [m], `segments + 1` of them), at rest.
    pub fn with_nodes(params: &TetherParams, nodes: &[Vector3<f64>]) -> Result<Self> {
        let first = nodes.first().copied().unwrap_or_else(Vector3::zeros);
        let mut t = Self::new(params, &first, &first)?;
        if nodes.len() != t.n + 1 {
            return Err(Error::Dimension { field: "tether nodes", expected: t.n + 1, got: nodes.len() });
        }
        for (p, q) in t.pos.iter_mut().zip(nodes) {
            *p = *q;
        }
        Ok(t)
    }

    /// The parameters.
    pub fn params(&self) -> &TetherParams {
        &self.params
    }

    /// Node positions, surface attachment first, vehicle attachment last (NED [m]).
    pub fn nodes(&self) -> &[Vector3<f64>] {
        self.pos.get(..=self.n).unwrap_or(&[])
    }

    /// Node velocities (NED [m/s]).
    pub fn velocities(&self) -> &[Vector3<f64>] {
        self.vel.get(..=self.n).unwrap_or(&[])
    }

    /// Unit vector, stretched length and tension of segment `j` (0 at the surface) [-, m, N].
    pub fn segment(&self, j: usize) -> (Vector3<f64>, f64, f64) {
        segment(&self.params, self.l0, self.c_axial, &self.pos, &self.vel, j)
    }

    /// Drag on node `i` in the current `v_c` (eq T3), with the node's share `share * l0` of the cable.
    fn drag(&self, i: usize, v_c: &Vector3<f64>, share: f64) -> (Vector3<f64>, f64, f64) {
        let v = self.vel.get(i).copied().unwrap_or_else(Vector3::zeros);
        self.drag_at(i, &v, v_c, share)
    }

    /// Drag on node `i`'s share `share * l0` of the cable moving at `v` (eq T3): the force, and the
    /// scalar damping coefficients of its normal and tangential parts.
    fn drag_at(&self, i: usize, v: &Vector3<f64>, v_c: &Vector3<f64>, share: f64) -> (Vector3<f64>, f64, f64) {
        self.drag_along(&self.tangent(i), v, v_c, share)
    }

    /// Unit tangent at node `i`: the chord of its neighbours (one-sided at the ends; zero if they meet).
    fn tangent(&self, i: usize) -> Vector3<f64> {
        let prev = self.pos.get(i.saturating_sub(1)).copied().unwrap_or_else(Vector3::zeros);
        let next = self.pos.get((i + 1).min(self.n)).copied().unwrap_or_else(Vector3::zeros);
        let d = next - prev;
        let len = d.norm();
        if len > 0.0 {
            d / len
        } else {
            Vector3::zeros()
        }
    }

    /// Eq T3 for a share `share * l0` of cable with unit tangent `t` moving at `v`.
    fn drag_along(
        &self,
        t: &Vector3<f64>,
        v: &Vector3<f64>,
        v_c: &Vector3<f64>,
        share: f64,
    ) -> (Vector3<f64>, f64, f64) {
        let vr = v - v_c;
        let vt = t * t.dot(&vr);
        let vn = vr - vt;
        let q = 0.5 * self.params.water_density * self.params.diameter * self.l0 * share;
        // Scalar damping coefficients of the normal and tangential components [N s/m].
        let cn = q * self.params.cd_normal * vn.norm();
        let ct = q * core::f64::consts::PI * self.params.cd_tangential * vt.norm();
        (-(vn * cn + vt * ct), cn, ct)
    }

    /// Drag on the half segment lumped at end node `end` (0 or `n`), next to node `inner`: evaluated at
    /// the velocity of the half segment's midpoint, `3/4 v_end + 1/4 v_inner` (the midpoint rule, as for
    /// the interior nodes' full segments; the end node's own velocity would overstate it by O(l0) when
    /// the vehicle tows the cable).
    fn end_drag(&self, end: usize, inner: usize, v_c: &Vector3<f64>) -> Vector3<f64> {
        let ve = self.vel.get(end).copied().unwrap_or_else(Vector3::zeros);
        let vi = self.vel.get(inner).copied().unwrap_or_else(Vector3::zeros);
        self.drag_at(end, &(ve * 0.75 + vi * 0.25), v_c, 0.5).0
    }

    /// Force of the cable on the vehicle at its attachment point in the current `v_c` (NED [N]): the
    /// tension of the last segment plus the weight and drag of the half segment lumped at that node.
    pub fn force_on_vehicle(&self, v_c: &Vector3<f64>) -> Vector3<f64> {
        let (e, _, t) = self.segment(self.n - 1);
        let weight = Vector3::new(0.0, 0.0, self.params.weight_in_water * self.l0 / 2.0);
        -e * t + weight + self.end_drag(self.n, self.n - 1, v_c)
    }

    /// Force of the cable on the surface attachment (NED [N]), analogous to [`Self::force_on_vehicle`].
    pub fn force_on_surface(&self, v_c: &Vector3<f64>) -> Vector3<f64> {
        let (e, _, t) = self.segment(0);
        let weight = Vector3::new(0.0, 0.0, self.params.weight_in_water * self.l0 / 2.0);
        e * t + weight + self.end_drag(0, 1, v_c)
    }

    /// Mechanical energy of the interior nodes: kinetic (with added mass), potential of the weight in
    /// water (depth positive down) and elastic energy of the stretched segments [J].
    pub fn energy(&self) -> f64 {
        let mut e = 0.0;
        let g_eff = self.params.weight_in_water * self.l0;
        for i in 1..self.n {
            let v = self.vel.get(i).copied().unwrap_or_else(Vector3::zeros);
            let p = self.pos.get(i).copied().unwrap_or_else(Vector3::zeros);
            e += 0.5 * self.m * v.norm_squared() - g_eff * p.z;
        }
        let k = self.params.axial_stiffness / self.l0;
        for j in 0..self.n {
            let (_, len, _) = self.segment(j);
            let ext = (len - self.l0).max(0.0);
            e += 0.5 * k * ext * ext;
        }
        e
    }

    /// Power of the drag forces on the interior nodes relative to the water, `sum f_drag . (v - v_c)`
    /// [W]; never positive.
    pub fn drag_power(&self, v_c: &Vector3<f64>) -> f64 {
        (1..self.n)
            .map(|i| {
                let (f, _, _) = self.drag(i, v_c, 1.0);
                f.dot(&(self.vel.get(i).copied().unwrap_or_else(Vector3::zeros) - v_c))
            })
            .sum()
    }

    /// Power of the Kelvin-Voigt material damping (never positive) [W].
    pub fn material_damping_power(&self) -> f64 {
        (0..self.n)
            .map(|j| {
                let (e, len, t) = self.segment(j);
                if t <= 0.0 {
                    return 0.0;
                }
                let va = self.vel.get(j).copied().unwrap_or_else(Vector3::zeros);
                let vb = self.vel.get(j + 1).copied().unwrap_or_else(Vector3::zeros);
                let rate = e.dot(&(vb - va));
                let elastic = self.params.axial_stiffness * (len - self.l0) / self.l0;
                -(t - elastic) * rate
            })
            .sum()
    }

    /// Advances the cable by `dt` while the surface attachment moves to `top` with velocity `top_vel` and
    /// the vehicle's attachment to `bottom` with `bottom_vel` (both linearly over the step), in the
    /// current `v_c` (NED). Returns the force on the vehicle at the end of the step (NED [N]).
    pub fn step(
        &mut self,
        dt: f64,
        top: &Vector3<f64>,
        top_vel: &Vector3<f64>,
        bottom: &Vector3<f64>,
        bottom_vel: &Vector3<f64>,
        v_c: &Vector3<f64>,
    ) -> Vector3<f64> {
        let subs = self.params.substeps(dt).min(MAX_SUBSTEPS);
        let h = dt / subs as f64;
        let n = self.n;
        let (top0, bottom0) = (self.pos.first().copied(), self.pos.get(n).copied());
        let (top0, bottom0) = (top0.unwrap_or(*top), bottom0.unwrap_or(*bottom));
        let weight = Vector3::new(0.0, 0.0, self.params.weight_in_water * self.l0);
        let mut tension = [(Vector3::zeros(), 0.0); MAX_SEGMENTS];
        for k in 1..=subs {
            let f = k as f64 / subs as f64;
            // Eq T2 for every segment at the start of the sub-step.
            for (j, slot) in tension.iter_mut().enumerate().take(n) {
                let (e, _, t) = self.segment(j);
                *slot = (e, t);
            }
            for i in 1..n {
                let (e_in, t_in) = tension.get(i - 1).copied().unwrap_or((Vector3::zeros(), 0.0));
                let (e_out, t_out) = tension.get(i).copied().unwrap_or((Vector3::zeros(), 0.0));
                // Eq T1 without drag; the drag is implicit below.
                let f_other = e_out * t_out - e_in * t_in + weight;
                // One tangent for the drag coefficients and the implicit split (eq T3).
                let tang = self.tangent(i);
                let v_now = self.vel.get(i).copied().unwrap_or_else(Vector3::zeros);
                let (_, cn, ct) = self.drag_along(&tang, &v_now, v_c, 1.0);
                let Some(v) = self.vel.get_mut(i) else { continue };
                // Relative velocity after the explicit forces, then the drag as an implicit damper on its
                // tangential and normal components: v_r+ = v_r* / (1 + h c / m).
                let vr = *v + f_other * (h / self.m) - v_c;
                let vrt = tang * tang.dot(&vr);
                let vrn = vr - vrt;
                *v = v_c + vrn / (1.0 + h * cn / self.m) + vrt / (1.0 + h * ct / self.m);
            }
            for i in 1..n {
                let vi = self.vel.get(i).copied().unwrap_or_else(Vector3::zeros);
                if let Some(p) = self.pos.get_mut(i) {
                    *p += vi * h;
                }
            }
            // The ends follow their prescribed motion.
            if let Some(p) = self.pos.first_mut() {
                *p = top0 + (top - top0) * f;
            }
            if let Some(v) = self.vel.first_mut() {
                *v = *top_vel;
            }
            if let Some(p) = self.pos.get_mut(n) {
                *p = bottom0 + (bottom - bottom0) * f;
            }
            if let Some(v) = self.vel.get_mut(n) {
                *v = *bottom_vel;
            }
        }
        self.force_on_vehicle(v_c)
    }
}

/// The generalised force `[X, Y, Z, K, M, N]` in body axes of a force `f_ned` (NED [N]) applied at the
/// body-frame point `r` [m], for the body-to-NED rotation `rot` (Fossen 2021, eq 2.18 and the moment
/// `r x f`).
pub fn body_wrench(rot: &Matrix3<f64>, r: &Vector3<f64>, f_ned: &Vector3<f64>) -> Vector6<f64> {
    let f = rot.transpose() * f_ned;
    let m = r.cross(&f);
    Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
}
