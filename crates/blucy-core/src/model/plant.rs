//! The 6-DOF Fossen plant of Blucy (the paper's eq 3; Fossen 2021, eqs 6.1-6.2 with an ocean current,
//! §10.3; docs/model.md):
//!
//! ```text
//! eta_dot = J(eta) nu                                                              (eq 3a, Fossen eq 2.40)
//! M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau   (eq 3b + current)
//! ```
//!
//! with `nu_r = nu - nu_c`, `nu_c = [R(Theta)^T v_c; 0]` for a current `v_c` constant in NED and irrotational.
//! The state is `x = [eta; nu]` (12 values). Everything that depends only on the parameters (`M`, `M^-1`,
//! the blocks of `M_RB` and `M_A`, `W`, `B`, ...) is computed once in [`Plant::new`]; the per-step path
//! ([`Plant::accelerations`], [`Plant::state_derivative`]) uses cross products (the vector form of the
//! skew-symmetric `C` matrices) and never builds a 6 x 6 matrix except the cached `M^-1`.

use nalgebra::{Matrix3, Matrix6, SVector, Vector3, Vector6};

use crate::control::lanes::Lanes;
use crate::error::{Error, Result};
use crate::integrate::System;
use crate::math::smtrx;
use crate::model::kinematics::{eta_dot_rotated, ned_to_body, EulerTrig};
use crate::model::params::VehicleParams;

/// Input of the plant held over one integration step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantInput {
    /// External generalised force `tau = [X, Y, Z, K, M, N]` in body axes (thrusters plus disturbances) [N, N m].
    pub tau: Vector6<f64>,
    /// Ocean current `v_c` in NED [m/s], constant over the step and irrotational.
    pub current: Vector3<f64>,
}

/// The 6-DOF plant with its parameter-only quantities cached.
#[derive(Clone, Debug)]
pub struct Plant {
    params: VehicleParams,
    /// `M = M_RB + M_A`.
    m: Matrix6<f64>,
    /// `M^-1` (from the Cholesky factorisation, computed once).
    m_inv: Matrix6<f64>,
    /// Which entries of `M^-1` the per-step product visits (decided once from `m_inv`'s zeros, any vehicle).
    m_inv_pattern: InversePattern,
    m_rb: Matrix6<f64>,
    m_a: Matrix6<f64>,
    mass: f64,
    r_g: Vector3<f64>,
    /// Inertia about the body origin, `I_b = I_g - m S(r_g)^2` (parallel-axis theorem, Fossen 2021, §3.3; the (3,3) block of eq 3.44).
    i_b: Matrix3<f64>,
    /// Diagonals of the blocks `A11`, `A22` of `M_A = [[A11, A12], [A21, A22]]`. The vehicle's added mass is
    /// diagonal (`M_A = -diag(added_mass)`, docs/vehicle.md), so `A12 = A21 = 0` and `A11`, `A22` act
    /// element-wise.
    a11: Vector3<f64>,
    a22: Vector3<f64>,
    d_lin: Vector6<f64>,
    d_quad: Vector6<f64>,
    weight: f64,
    buoyancy: f64,
    /// `W r_g - B r_b`, the first moment of the gravity and buoyancy forces (Fossen 2021, eq 4.5).
    restoring_moment_arm: Vector3<f64>,
    /// The per-step coefficients as four-lane rows (`[x, y, z, 0]`) for
    /// [`Plant::accelerations_on`].
    #[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
    rows: LaneRows,
}

/// The plant's coefficients as rows of four lanes, the fourth `+0` (what [`Plant::accelerations_on`]
/// loads).
#[derive(Clone, Copy, Debug, PartialEq)]
struct LaneRows {
    /// `r_g` as `[y, z, x, 0]` and `[z, x, y, 0]` (the permutations of its cross products).
    r_g_yzx: [f64; 4],
    r_g_zxy: [f64; 4],
    /// The columns of `I_b + A22` (the angular momentum of the body and of the added mass).
    i_b_a22: [[f64; 4]; 3],
    a11: [f64; 4],
    d_lin: [[f64; 4]; 2],
    d_quad: [[f64; 4]; 2],
    /// The restoring moment's arm as `[y, z, x, 0]` and `[z, x, y, 0]`.
    arm_yzx: [f64; 4],
    arm_zxy: [f64; 4],
    /// `M^-1`'s diagonal in two rows, and the surge-pitch and sway-roll couplings `[m15, m24, 0]`,
    /// `[m42, m51, 0]` (used with [`InversePattern::SurgePitchSwayRoll`]).
    m_inv_diag: [[f64; 4]; 2],
    m_inv_lin_ang: [f64; 4],
    m_inv_ang_lin: [f64; 4],
    /// `M^-1`'s columns, each as the packs `[m0j, m1j, m2j, m3j]`, `[m4j, m5j, m4j, m5j]` (used with
    /// [`InversePattern::Columns`]; the first pack without an idle lane, which LLVM would load as a
    /// narrower load, a broadcast and a blend).
    m_inv_columns: [[[f64; 4]; 2]; 6],
}

impl LaneRows {
    /// The rows of the plant's cached quantities.
    fn new(
        params: &VehicleParams,
        i_b: &Matrix3<f64>,
        a11: &Vector3<f64>,
        a22: &Vector3<f64>,
        arm: &Vector3<f64>,
        m_inv: &Matrix6<f64>,
    ) -> Self {
        let row = |v: &Vector3<f64>| [v.x, v.y, v.z, 0.0];
        let [g0, g1, g2] = params.r_g;
        // I_b + diag(A22), column by column.
        let ia = |j: usize| {
            let c = |i: usize| {
                i_b.get((i, j)).copied().unwrap_or(0.0) + if i == j { a22.get(j).copied().unwrap_or(0.0) } else { 0.0 }
            };
            [c(0), c(1), c(2), 0.0]
        };
        let [l0, l1, l2, l3, l4, l5] = params.linear_damping;
        let [q0, q1, q2, q3, q4, q5] = params.quadratic_damping;
        let m = m_inv;
        Self {
            r_g_yzx: [g1, g2, g0, 0.0],
            r_g_zxy: [g2, g0, g1, 0.0],
            i_b_a22: [ia(0), ia(1), ia(2)],
            a11: row(a11),
            d_lin: [[l0, l1, l2, 0.0], [l3, l4, l5, 0.0]],
            d_quad: [[q0, q1, q2, 0.0], [q3, q4, q5, 0.0]],
            arm_yzx: [arm.y, arm.z, arm.x, 0.0],
            arm_zxy: [arm.z, arm.x, arm.y, 0.0],
            m_inv_diag: [[m.m11, m.m22, m.m33, 0.0], [m.m44, m.m55, m.m66, 0.0]],
            m_inv_lin_ang: [m.m15, m.m24, 0.0, 0.0],
            m_inv_ang_lin: [m.m42, m.m51, 0.0, 0.0],
            m_inv_columns: core::array::from_fn(|j| {
                let c = |i: usize| m.get((i, j)).copied().unwrap_or(0.0);
                [[c(0), c(1), c(2), c(3)], [c(4), c(5), c(4), c(5)]]
            }),
        }
    }
}

/// The entries of `M^-1` that the per-step products multiply, chosen in [`Plant::new`] from the zeros
/// `M^-1` actually has (any vehicle).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum InversePattern {
    /// The columns' packs ([`LaneRows::m_inv_columns`]) with an entry that is not zero: bit `2 j + q` for
    /// pack `q` of column `j` (every bit, [`InversePattern::FULL`], for a full `M^-1`). The four-lane
    /// product skips the others; the scalar one ([`Plant::m_inv_times`]) takes all 36 entries (the same
    /// bits for a finite right-hand side).
    Columns(u32),
    /// The diagonal and the surge-pitch and sway-roll couplings `(0, 4)`, `(4, 0)`, `(1, 3)`, `(3, 1)`,
    /// every other entry being exactly zero: a centre of gravity on the body's z axis with diagonal
    /// inertia and added mass (Blucy's default, `M_RB` of Fossen 2021, eq 3.44 with `r_g = [0, 0, z_g]`).
    SurgePitchSwayRoll,
}

impl InversePattern {
    /// The entries `(row, column)` off the diagonal this pattern multiplies.
    const SURGE_PITCH_SWAY_ROLL: [(usize, usize); 4] = [(0, 4), (4, 0), (1, 3), (3, 1)];
    /// Every column pack: a full `M^-1`.
    #[cfg(test)]
    const FULL: Self = Self::Columns((1 << 12) - 1);

    /// The pattern of `m_inv`: [`InversePattern::SurgePitchSwayRoll`] when every entry outside it is
    /// zero (either sign), else the columns' packs with a non-zero entry.
    fn of(m_inv: &Matrix6<f64>) -> Self {
        let outside = |i: usize, j: usize| i != j && !Self::SURGE_PITCH_SWAY_ROLL.contains(&(i, j));
        let sparse = (0..6).all(|i| (0..6).all(|j| !outside(i, j) || m_inv.get((i, j)) == Some(&0.0)));
        if sparse {
            return Self::SurgePitchSwayRoll;
        }
        let mut mask = 0;
        for (j, column) in m_inv.column_iter().enumerate() {
            for (i, &m) in column.iter().enumerate() {
                if m != 0.0 {
                    // Rows 0..4 are pack 0, rows 4 and 5 pack 1.
                    mask |= 1 << (2 * j + usize::from(i >= 4));
                }
            }
        }
        Self::Columns(mask)
    }
}

/// Splits a 6-vector into its linear and angular parts.
#[inline]
fn split(x: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
    (Vector3::new(x.x, x.y, x.z), Vector3::new(x.w, x.a, x.b))
}

/// Joins linear and angular parts into a 6-vector.
#[inline]
fn join(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// `a x b` of two 3-arrays (the same operations as nalgebra's `cross`).
#[inline]
fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    let [ax, ay, az] = *a;
    let [bx, by, bz] = *b;
    [ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx]
}

/// `a x b` of two four-lane vectors `[x, y, z, _]` as `a_yzx b_zxy - a_zxy b_yzx`: lane by lane the
/// operations of [`cross`] (the fourth lane `a_w b_w - a_w b_w`).
#[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
#[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
#[inline(always)]
fn cross_lanes<L: Lanes>(l: L, a: L::V, b: L::V) -> L::V {
    let [ax, ay, az, aw] = l.store(a);
    let [bx, by, bz, bw] = l.store(b);
    l.sub(
        l.mul(l.load([ay, az, ax, aw]), l.load([bz, bx, by, bw])),
        l.mul(l.load([az, ax, ay, aw]), l.load([by, bz, bx, bw])),
    )
}

/// `a x b` with `b` constant, given as its permutations `b_yzx`, `b_zxy` (lanes `[y, z, x, 0]`,
/// `[z, x, y, 0]`): `a_yzx b_zxy - a_zxy b_yzx`, the operations of [`cross`] lane by lane.
#[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
#[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
#[inline(always)]
fn cross_by_const<L: Lanes>(l: L, a: L::V, b_yzx: [f64; 4], b_zxy: [f64; 4]) -> L::V {
    let [ax, ay, az, aw] = l.store(a);
    l.sub(l.mul(l.load([ay, az, ax, aw]), l.load(b_zxy)), l.mul(l.load([az, ax, ay, aw]), l.load(b_yzx)))
}

/// `a x b` with `a` constant, given as its permutations `a_yzx`, `a_zxy` (as [`cross_by_const`]).
#[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
#[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
#[inline(always)]
fn const_cross<L: Lanes>(l: L, a_yzx: [f64; 4], a_zxy: [f64; 4], b: L::V) -> L::V {
    let [bx, by, bz, bw] = l.store(b);
    l.sub(l.mul(l.load(a_yzx), l.load([bz, bx, by, bw])), l.mul(l.load(a_zxy), l.load([by, bz, bx, bw])))
}

/// `D(nu_r) nu_r` element-wise on four lanes, `(d_lin + d_quad |x|) x` (Fossen 2021, §6.4).
#[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
#[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
#[inline(always)]
fn damping_lanes<L: Lanes>(l: L, d_lin: [f64; 4], d_quad: [f64; 4], x: L::V) -> L::V {
    l.mul(l.add(l.load(d_lin), l.mul(l.load(d_quad), l.abs(x))), x)
}

/// The 3 x 3 block of `m` at `(r, c)`.
fn block(m: &Matrix6<f64>, r: usize, c: usize) -> Matrix3<f64> {
    m.fixed_view::<3, 3>(r, c).into_owned()
}

/// The skew-symmetric Coriolis-centripetal matrix of a symmetric 6 x 6 inertia matrix with blocks
/// `[[M11, M12], [M21, M22]]` (Fossen 2021, eq 6.43 / Theorem 3.2, Kirchhoff form):
/// `C(nu) = [[0, -S(M11 nu1 + M12 nu2)], [-S(M11 nu1 + M12 nu2), -S(M21 nu1 + M22 nu2)]]`.
fn kirchhoff_matrix(m: &Matrix6<f64>, nu: &Vector6<f64>) -> Matrix6<f64> {
    let (v, w) = split(nu);
    let a = block(m, 0, 0) * v + block(m, 0, 3) * w;
    let b = block(m, 3, 0) * v + block(m, 3, 3) * w;
    let sa = -smtrx(&a);
    let mut c = Matrix6::zeros();
    c.fixed_view_mut::<3, 3>(0, 3).copy_from(&sa);
    c.fixed_view_mut::<3, 3>(3, 0).copy_from(&sa);
    c.fixed_view_mut::<3, 3>(3, 3).copy_from(&-smtrx(&b));
    c
}

impl Plant {
    /// Validates `params` and caches the parameter-only quantities (`M`, `M^-1`, blocks, `W`, `B`).
    pub fn new(params: &VehicleParams) -> Result<Self> {
        params.validate()?;
        let m_rb = params.m_rb();
        let m_a = params.m_a();
        let m = m_rb + m_a;
        let m_inv = nalgebra::Cholesky::new(m)
            .ok_or(Error::param("added_mass", "the inertia matrix M = M_RB + M_A is not positive definite"))?
            .inverse();
        if !m_inv.iter().all(|x| x.is_finite()) {
            return Err(Error::param("added_mass", "the inertia matrix M = M_RB + M_A is singular"));
        }
        let r_g = Vector3::from(params.r_g);
        let r_b = Vector3::from(params.r_b);
        let weight = params.weight();
        let buoyancy = params.buoyancy;
        let i_b = block(&m_rb, 3, 3);
        let a11 = block(&m_a, 0, 0).diagonal();
        let a22 = block(&m_a, 3, 3).diagonal();
        let restoring_moment_arm = r_g * weight - r_b * buoyancy;
        let rows = LaneRows::new(params, &i_b, &a11, &a22, &restoring_moment_arm, &m_inv);
        Ok(Self {
            rows,
            params: params.clone(),
            m,
            m_inv_pattern: InversePattern::of(&m_inv),
            m_inv,
            m_rb,
            m_a,
            mass: params.mass,
            r_g,
            i_b,
            a11,
            a22,
            d_lin: Vector6::from(params.linear_damping),
            d_quad: Vector6::from(params.quadratic_damping),
            weight,
            buoyancy,
            restoring_moment_arm,
        })
    }

    /// The parameters the plant was built from.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// The inertia matrix `M = M_RB + M_A` (the paper's eq 3b; Fossen 2021, eq 6.3).
    pub fn mass_matrix(&self) -> &Matrix6<f64> {
        &self.m
    }

    /// The cached inverse `M^-1`.
    pub fn mass_matrix_inverse(&self) -> &Matrix6<f64> {
        &self.m_inv
    }

    /// The rigid-body inertia matrix `M_RB` about the body origin (Fossen 2021, eq 3.44).
    pub fn rigid_body_mass_matrix(&self) -> &Matrix6<f64> {
        &self.m_rb
    }

    /// The added-mass matrix `M_A` (Fossen 2021, eq 6.50).
    pub fn added_mass_matrix(&self) -> &Matrix6<f64> {
        &self.m_a
    }

    /// Weight `W = m g` [N].
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// Buoyancy `B` [N].
    pub fn buoyancy(&self) -> f64 {
        self.buoyancy
    }

    /// Rigid-body Coriolis-centripetal matrix `C_RB(nu)` in the skew-symmetric parametrisation
    /// (Fossen 2021, eq 3.63 / eq 6.43 applied to `M_RB`). For tests and analysis; the per-step path uses
    /// [`Plant::c_rb_times`].
    pub fn c_rb(&self, nu: &Vector6<f64>) -> Matrix6<f64> {
        kirchhoff_matrix(&self.m_rb, nu)
    }

    /// Added-mass Coriolis-centripetal matrix `C_A(nu_r)` in the skew-symmetric form from `M_A`
    /// (Fossen 2021, eq 6.51 / eq 6.43 applied to `M_A`). For tests; the per-step path uses
    /// [`Plant::c_a_times`].
    pub fn c_a(&self, nu_r: &Vector6<f64>) -> Matrix6<f64> {
        kirchhoff_matrix(&self.m_a, nu_r)
    }

    /// `C_RB(nu) nu` in vector form (Fossen 2021, eq 3.63 / 6.43 written with cross products): with the
    /// momenta `p = m (v + omega x r_g)` and `h = m r_g x v + I_b omega` (the rows of `M_RB nu`),
    /// `C_RB(nu) nu = [omega x p; v x p + omega x h]`.
    #[inline]
    pub fn c_rb_times(&self, nu: &Vector6<f64>) -> Vector6<f64> {
        let (v, w) = split(nu);
        let p = (v + w.cross(&self.r_g)) * self.mass;
        let h = self.r_g.cross(&v) * self.mass + self.i_b * w;
        join(&w.cross(&p), &(v.cross(&p) + w.cross(&h)))
    }

    /// `C_A(nu_r) nu_r` in vector form (Fossen 2021, eq 6.51 / 6.43 with cross products): with
    /// `a = A11 v_r + A12 omega` and `b = A21 v_r + A22 omega`, `C_A(nu_r) nu_r = [omega x a; v_r x a + omega x b]`.
    /// Contains the Munk moments, e.g. `(m33 - m11) u w` in pitch once moved to the right-hand side.
    #[inline]
    pub fn c_a_times(&self, nu_r: &Vector6<f64>) -> Vector6<f64> {
        let (v, w) = split(nu_r);
        // A12 = A21 = 0 and A11, A22 diagonal (the field's docs).
        let a = self.a11.component_mul(&v);
        let b = self.a22.component_mul(&w);
        join(&w.cross(&a), &(v.cross(&a) + w.cross(&b)))
    }

    /// Damping matrix `D(nu_r) = diag(d_lin) + diag(d_quad) |nu_r|` (Fossen 2021, §6.4, diagonal linear
    /// plus quadratic; docs/vehicle.md).
    pub fn damping(&self, nu_r: &Vector6<f64>) -> Matrix6<f64> {
        Matrix6::from_diagonal(&(self.d_lin + self.d_quad.component_mul(&nu_r.abs())))
    }

    /// `D(nu_r) nu_r` element-wise, without the 6 x 6 matrix.
    #[inline]
    pub fn damping_times(&self, nu_r: &Vector6<f64>) -> Vector6<f64> {
        (self.d_lin + self.d_quad.component_mul(&nu_r.abs())).component_mul(nu_r)
    }

    /// Restoring forces and moments `g(eta)` (Fossen 2021, eq 4.6) from `W`, `B`, `r_g`, `r_b`.
    pub fn restoring(&self, eta: &Vector6<f64>) -> Vector6<f64> {
        self.restoring_trig(&EulerTrig::from_eta(eta))
    }

    /// `g(eta)` from precomputed trigonometric values. Fossen 2021, eq 4.5 in vector form:
    /// with `k = R^T e_z` (NED down in body axes), `f_g = W k`, `f_b = -B k`,
    /// `g = -[f_g + f_b; r_g x f_g + r_b x f_b] = -[(W - B) k; (W r_g - B r_b) x k]`, which expands to eq 4.6.
    #[inline]
    fn restoring_trig(&self, trig: &EulerTrig) -> Vector6<f64> {
        let k = trig.down_in_body();
        let f = k * (self.weight - self.buoyancy);
        let mom = self.restoring_moment_arm.cross(&k);
        -join(&f, &mom)
    }

    /// The current in body axes, `v_c^b = R(Theta)^T v_c` (Fossen 2021, §10.3).
    pub fn current_in_body(&self, eta: &Vector6<f64>, v_c_ned: &Vector3<f64>) -> Vector3<f64> {
        EulerTrig::from_eta(eta).rotation().transpose() * v_c_ned
    }

    /// Velocity relative to the water, `nu_r = nu - [R^T v_c; 0]` (Fossen 2021, §10.3; docs/model.md).
    pub fn relative_velocity(&self, eta: &Vector6<f64>, nu: &Vector6<f64>, v_c_ned: &Vector3<f64>) -> Vector6<f64> {
        let vc = self.current_in_body(eta, v_c_ned);
        nu - join(&vc, &Vector3::zeros())
    }

    /// Body-frame accelerations `nu_dot` of the 6-DOF plant (docs/model.md form).
    ///
    /// Solves `M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau` with
    /// `nu_r_dot = nu_dot + [omega x v_c^b; 0]`, i.e.
    /// `nu_dot = M^-1 (tau - C_RB(nu) nu - C_A(nu_r) nu_r - D(nu_r) nu_r - g(eta) - M_A [omega x v_c^b; 0])`.
    #[inline]
    pub fn accelerations(
        &self,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        tau: &Vector6<f64>,
        v_c_ned: &Vector3<f64>,
    ) -> Vector6<f64> {
        self.accelerations_trig(&EulerTrig::from_eta(eta), nu, tau, v_c_ned)
    }

    /// As [`Plant::accelerations`], from the attitude's precomputed trigonometric values (so that a
    /// caller that also needs `R(Theta)` or `J(eta)` evaluates the sines and cosines once).
    #[inline]
    pub fn accelerations_trig(
        &self,
        trig: &EulerTrig,
        nu: &Vector6<f64>,
        tau: &Vector6<f64>,
        v_c_ned: &Vector3<f64>,
    ) -> Vector6<f64> {
        let (v, w) = split(nu);
        // Current in body axes, v_c^b = R^T v_c (Fossen 2021, §10.3).
        let vc_b = trig.rotation().transpose() * v_c_ned;
        let nu_r = join(&(v - vc_b), &w);
        // Sign of the current term. v_c is constant in NED, so d/dt (R^T v_c) = R_dot^T v_c. With
        // R_dot = R S(omega) (Fossen 2021, §2.2.1), R_dot^T = S(omega)^T R^T = -S(omega) R^T, hence
        // d/dt v_c^b = -omega x v_c^b, and nu_r = nu - [v_c^b; 0] gives
        // nu_r_dot = nu_dot + [omega x v_c^b; 0] (docs/model.md). Substituting into the M_A term:
        // M_A nu_r_dot = M_A nu_dot + M_A [omega x v_c^b; 0], so the known part moves to the right-hand side
        // with a minus sign.
        let wxc = w.cross(&vc_b);
        // [A11; A21] (omega x v_c^b) with A21 = 0 and A11 diagonal.
        let current_term = join(&self.a11.component_mul(&wxc), &Vector3::zeros());
        let rhs = tau
            - self.c_rb_times(nu)
            - self.c_a_times(&nu_r)
            - self.damping_times(&nu_r)
            - self.restoring_trig(trig)
            - current_term;
        self.m_inv * rhs
    }

    /// [`Plant::accelerations_trig`] in the per-step form: the current already in body axes, `vc_b = R^T
    /// v_c` (Fossen 2021, §10.3), and every term written out over scalars, the cross products of `C_RB(nu)
    /// nu` and `C_A(nu_r) nu_r` (eqs 3.63, 6.51 / 6.43), `D(nu_r) nu_r` (§6.4), `g(eta)` (eq 4.5) and the
    /// current's `M_A [omega x v_c^b; 0]`, then `M^-1` times their sum. `C_RB(nu) nu + C_A(nu_r) nu_r` is
    /// summed by momenta, `[omega x (p + a); (v x p + v_r x a) + omega x (h + b)]` with `h + b = m r_g x v
    /// + (I_b + A22) omega` (fewer cross products than [`Plant::c_rb_times`] plus [`Plant::c_a_times`]):
    /// the values of [`Plant::accelerations_trig`] up to the round-off of those sums (tested); it also
    /// skips the 6-vector joins and the second evaluation of `R^T v_c`.
    #[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    pub fn accelerations_body_current(
        &self,
        trig: &EulerTrig,
        nu: &[f64; 6],
        vc_b: &[f64; 3],
        tau: &[f64; 6],
    ) -> [f64; 6] {
        let [u, v, w, p, q, r] = *nu;
        let vel = [u, v, w];
        let om = [p, q, r];
        let [cx, cy, cz] = *vc_b;
        let vr = [u - cx, v - cy, w - cz];
        let m = self.mass;
        let rg = [self.r_g.x, self.r_g.y, self.r_g.z];
        // C_RB(nu) nu = [omega x p; v x p + omega x h], p = m (v + omega x r_g), h = m r_g x v + I_b omega.
        let wxrg = cross(&om, &rg);
        let pm = [(u + wxrg[0]) * m, (v + wxrg[1]) * m, (w + wxrg[2]) * m];
        let rgxv = cross(&rg, &vel);
        // C_A(nu_r) nu_r = [omega x a; v_r x a + omega x b], a = A11 v_r, b = A22 omega: with C_RB(nu) nu,
        // [omega x (p + a); v x p + v_r x a + omega x (h + b)], h + b = m r_g x v + (I_b + A22) omega.
        let [i0, i1, i2] = &self.rows.i_b_a22;
        let iw = [
            (i0[0] * p + i1[0] * q) + i2[0] * r,
            (i0[1] * p + i1[1] * q) + i2[1] * r,
            (i0[2] * p + i1[2] * q) + i2[2] * r,
        ];
        let hb = [rgxv[0] * m + iw[0], rgxv[1] * m + iw[1], rgxv[2] * m + iw[2]];
        let a = [self.a11.x * vr[0], self.a11.y * vr[1], self.a11.z * vr[2]];
        let pa = [pm[0] + a[0], pm[1] + a[1], pm[2] + a[2]];
        let lin = cross(&om, &pa);
        let vxp = cross(&vel, &pm);
        let vrxa = cross(&vr, &a);
        let wxhb = cross(&om, &hb);
        let ang = [(vxp[0] + vrxa[0]) + wxhb[0], (vxp[1] + vrxa[1]) + wxhb[1], (vxp[2] + vrxa[2]) + wxhb[2]];
        // D(nu_r) nu_r element-wise.
        let nu_r = [vr[0], vr[1], vr[2], p, q, r];
        let mut damp = [0.0; 6];
        for (((d, &x), &dl), &dq) in damp.iter_mut().zip(&nu_r).zip(self.d_lin.iter()).zip(self.d_quad.iter()) {
            *d = (dl + dq * x.abs()) * x;
        }
        // g(eta) = -[(W - B) k; (W r_g - B r_b) x k], k = R^T e_z.
        let k = [-trig.sth, trig.cth * trig.sphi, trig.cth * trig.cphi];
        let wb = self.weight - self.buoyancy;
        let arm = [self.restoring_moment_arm.x, self.restoring_moment_arm.y, self.restoring_moment_arm.z];
        let mom = cross(&arm, &k);
        // The current's term A11 (omega x v_c^b) (see accelerations_trig).
        let wxc = cross(&om, vc_b);
        let a11 = [self.a11.x, self.a11.y, self.a11.z];
        let [t0, t1, t2, t3, t4, t5] = *tau;
        // tau - C_RB nu - C_A nu_r - D nu_r - g - A11 (omega x v_c^b), with -g = [(W - B) k; arm x k].
        let rhs = [
            (((t0 - lin[0]) - damp[0]) + k[0] * wb) - a11[0] * wxc[0],
            (((t1 - lin[1]) - damp[1]) + k[1] * wb) - a11[1] * wxc[1],
            (((t2 - lin[2]) - damp[2]) + k[2] * wb) - a11[2] * wxc[2],
            ((t3 - ang[0]) - damp[3]) + mom[0],
            ((t4 - ang[1]) - damp[4]) + mom[1],
            ((t5 - ang[2]) - damp[5]) + mom[2],
        ];
        self.m_inv_times(&rhs)
    }

    /// [`Plant::accelerations_body_current`] on four-lane registers `l`: the linear and angular halves of
    /// every term as one vector `[x, y, z, 0]` each, each cross product `a x b` as `a_yzx b_zxy - a_zxy
    /// b_yzx` (the operations of [`cross`] lane by lane), `M^-1` as the two diagonal rows plus the
    /// surge-pitch and sway-roll couplings with [`InversePattern::SurgePitchSwayRoll`], as the sum of its
    /// columns' packs that are not zero otherwise ([`InversePattern::Columns`]). The same operations in
    /// the same order on every lane, so the same bits as [`Plant::accelerations_body_current`] for a
    /// finite state (tested, with Blucy, a vehicle with other couplings and a full `M^-1`). `vc_b`
    /// `None` is still water: `v_r = v`, no current's term and `v x p + v x a` as `v x (p + a)`, the
    /// values of `vc_b = [0, 0, 0]` up to the round-off of that sum.
    #[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
    #[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    pub(crate) fn accelerations_on<L: Lanes>(
        &self,
        l: L,
        trig: &EulerTrig,
        nu: &[f64; 6],
        vc_b: Option<&[f64; 3]>,
        tau: &[f64; 6],
    ) -> [f64; 6] {
        let rows = &self.rows;
        let [u, v, w, p, q, r] = *nu;
        let vel = l.load([u, v, w, w]);
        let om = l.load([p, q, r, r]);
        // In still water (`vc_b` none) v_r = v and the current's term is left out: the terms with
        // v_c^b = 0, whose subtractions change at most the sign of a result that is exactly zero.
        let vc = vc_b.map(|c| l.load([c[0], c[1], c[2], c[2]]));
        let vr = if let Some(vc) = vc { l.sub(vel, vc) } else { vel };
        let m = l.splat(self.mass);
        // C_RB(nu) nu = [omega x p; v x p + omega x h], p = m (v + omega x r_g), h = m r_g x v + I_b omega,
        // and C_A(nu_r) nu_r = [omega x a; v_r x a + omega x b], a = A11 v_r, b = A22 omega, summed as
        // [omega x (p + a); v x p + v_r x a + omega x (h + b)] with h + b = m r_g x v + (I_b + A22) omega
        // (in still water v x (p + a) for the first two); the cross products with the constant r_g take
        // its permutations as stored.
        let pm = l.mul(l.add(vel, cross_by_const(l, om, rows.r_g_yzx, rows.r_g_zxy)), m);
        let [c0, c1, c2] = [l.load(rows.i_b_a22[0]), l.load(rows.i_b_a22[1]), l.load(rows.i_b_a22[2])];
        let iw = l.add(l.add(l.mul(c0, l.splat(p)), l.mul(c1, l.splat(q))), l.mul(c2, l.splat(r)));
        let hb = l.add(l.mul(const_cross(l, rows.r_g_yzx, rows.r_g_zxy, vel), m), iw);
        let a = l.mul(l.load(rows.a11), vr);
        let pa = l.add(pm, a);
        let lin = cross_lanes(l, om, pa);
        let ang = if vc.is_some() {
            l.add(l.add(cross_lanes(l, vel, pm), cross_lanes(l, vr, a)), cross_lanes(l, om, hb))
        } else {
            l.add(cross_lanes(l, vel, pa), cross_lanes(l, om, hb))
        };
        // g(eta) = -[(W - B) k; (W r_g - B r_b) x k], k = R^T e_z.
        let cc = trig.cth * trig.cphi;
        let k = l.load([-trig.sth, trig.cth * trig.sphi, cc, cc]);
        let wb = l.splat(self.weight - self.buoyancy);
        let mom = const_cross(l, rows.arm_yzx, rows.arm_zxy, k);
        let t_lin = l.load([tau[0], tau[1], tau[2], tau[2]]);
        let t_ang = l.load([tau[3], tau[4], tau[5], tau[5]]);
        // D(nu_r) nu_r element-wise in the sums.
        let rhs_lin =
            l.add(l.sub(l.sub(t_lin, lin), damping_lanes(l, rows.d_lin[0], rows.d_quad[0], vr)), l.mul(k, wb));
        // The current's term A11 (omega x v_c^b) (see accelerations_trig).
        let rhs_lin =
            if let Some(vc) = vc { l.sub(rhs_lin, l.mul(l.load(rows.a11), cross_lanes(l, om, vc))) } else { rhs_lin };
        let rhs_ang = l.add(l.sub(l.sub(t_ang, ang), damping_lanes(l, rows.d_lin[1], rows.d_quad[1], om)), mom);
        if let InversePattern::Columns(mask) = self.m_inv_pattern {
            return self.m_inv_columns_on(l, mask, rhs_lin, rhs_ang);
        }
        // M^-1 rhs with the pattern's entries, each sum from +0 in the columns' order (as m_inv_times):
        // [(m11 r0 + m15 r4), (m22 r1 + m24 r3), m33 r2] and [(m42 r1 + m44 r3), (m51 r0 + m55 r4), m66 r5];
        // the padding products +0 * r2 and +0 * r5 are zeros for a finite state, which leave the sums
        // (never -0, from +0) as they are. The fourth lanes carry copies of the third (idle, any value).
        let zero = l.splat(0.0);
        let [r0, r1, r2, _] = l.store(rhs_lin);
        let [r3, r4, r5, _] = l.store(rhs_ang);
        let lin = l.add(
            l.add(zero, l.mul(l.load(rows.m_inv_diag[0]), rhs_lin)),
            l.mul(l.load(rows.m_inv_lin_ang), l.load([r4, r3, r2, r2])),
        );
        let ang = l.add(
            l.add(zero, l.mul(l.load(rows.m_inv_ang_lin), l.load([r1, r0, r5, r5]))),
            l.mul(l.load(rows.m_inv_diag[1]), rhs_ang),
        );
        let [a0, a1, a2, _] = l.store(lin);
        let [a3, a4, a5, _] = l.store(ang);
        [a0, a1, a2, a3, a4, a5]
    }

    /// `M^-1 rhs` on the lanes `l` as the sum over the columns `j` in their order of column `j` times
    /// `rhs[j]`, each entry from `+0` (as [`Plant::m_inv_times`]), with the columns' packs of the bits of
    /// `mask` only ([`InversePattern::Columns`]; the others are zeros, whose products leave the sums as
    /// they are for a finite `rhs`). `rhs` as the halves `[r0, r1, r2, _]`, `[r3, r4, r5, _]`.
    #[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
    #[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    fn m_inv_columns_on<L: Lanes>(&self, l: L, mask: u32, rhs_lin: L::V, rhs_ang: L::V) -> [f64; 6] {
        let [r0, r1, r2, _] = l.store(rhs_lin);
        let [r3, r4, r5, _] = l.store(rhs_ang);
        let mut acc = [l.splat(0.0); 2];
        for (j, (column, &r)) in self.rows.m_inv_columns.iter().zip(&[r0, r1, r2, r3, r4, r5]).enumerate() {
            let r = l.splat(r);
            for (q, (a, &c)) in acc.iter_mut().zip(column).enumerate() {
                if mask >> (2 * j + q) & 1 != 0 {
                    *a = l.add(*a, l.mul(l.load(c), r));
                }
            }
        }
        let [a0, a1, a2, a3] = l.store(acc[0]);
        let [a4, a5, _, _] = l.store(acc[1]);
        [a0, a1, a2, a3, a4, a5]
    }

    /// `M^-1 rhs`, each entry summed from `+0` over the columns in their order (as nalgebra's
    /// matrix-vector product). With [`InversePattern::SurgePitchSwayRoll`] the products with the zero
    /// entries are left out: a sum that starts from `+0` is never `-0`, and adding `±0` to it changes
    /// nothing, so for a finite `rhs` the result is the full product's to the last bit (tested). (A
    /// non-finite `rhs[j]` makes entry `j` non-finite through the diagonal either way.)
    #[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    fn m_inv_times(&self, rhs: &[f64; 6]) -> [f64; 6] {
        let m = &self.m_inv;
        match self.m_inv_pattern {
            InversePattern::SurgePitchSwayRoll => {
                let [r0, r1, r2, r3, r4, r5] = *rhs;
                [
                    (0.0 + m.m11 * r0) + m.m15 * r4,
                    (0.0 + m.m22 * r1) + m.m24 * r3,
                    0.0 + m.m33 * r2,
                    (0.0 + m.m42 * r1) + m.m44 * r3,
                    (0.0 + m.m51 * r0) + m.m55 * r4,
                    0.0 + m.m66 * r5,
                ]
            }
            InversePattern::Columns(_) => {
                let mut out = [0.0; 6];
                for (col, &x) in m.column_iter().zip(rhs) {
                    for (o, &c) in out.iter_mut().zip(col.iter()) {
                        *o += c * x;
                    }
                }
                out
            }
        }
    }

    /// The state derivative `x_dot = [J(eta) nu; nu_dot]` for `x = [eta; nu]` (eq 3; Fossen 2021, eqs 2.40, 6.1-6.2).
    ///
    /// The simulator's per-step arithmetic: the attitude's sines and cosines side by side
    /// ([`crate::math::sincos::sin_cos3`], within one ulp of libm's), `R(Theta)` once for the current and
    /// `J(eta)`, and the accelerations of [`Plant::accelerations_body_current`] on four-lane registers (the
    /// same operations in the same order, so the same bits for a finite state and the same sines and
    /// cosines; those of [`Plant::accelerations_trig`] up to round-off).
    /// On x86-64 with AVX2 (detected at run time, with `std`) the same code is compiled for it (no fused
    /// multiply-add: the same results to the bit).
    #[inline]
    pub fn state_derivative(
        &self,
        x: &SVector<f64, 12>,
        tau: &Vector6<f64>,
        v_c_ned: &Vector3<f64>,
    ) -> SVector<f64, 12> {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if let Some(simd) = pulp::x86::V3::try_new() {
            // The closure consumes the token, so that it is `FnOnce` only (see `Once`).
            let once = crate::control::lanes::Once;
            return simd.vectorize(
                #[inline(always)]
                move || {
                    once.consume();
                    self.state_derivative_on(simd, x, tau, v_c_ned)
                },
            );
        }
        self.state_derivative_on(crate::control::lanes::Sse2, x, tau, v_c_ned)
    }

    /// [`Plant::state_derivative`] on the lanes `l` (whatever instruction set the caller is compiled for).
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    fn state_derivative_on<L: Lanes>(
        &self,
        l: L,
        x: &SVector<f64, 12>,
        tau: &Vector6<f64>,
        v_c_ned: &Vector3<f64>,
    ) -> SVector<f64, 12> {
        let [_, _, _, phi, theta, psi, u, v, w, p, q, r] = x.data.0[0];
        let nu = [u, v, w, p, q, r];
        let trig = EulerTrig::side_by_side_on(l, phi, theta, psi);
        let rot = trig.rotation();
        // v_c^b = R^T v_c (Fossen 2021, eq 10.4).
        let vc_b = ned_to_body(&rot, v_c_ned);
        let tau = [tau.x, tau.y, tau.z, tau.w, tau.a, tau.b];
        let [a0, a1, a2, a3, a4, a5] = self.accelerations_on(l, &trig, &nu, Some(&vc_b), &tau);
        // Fossen 2021, eq 2.40: eta_dot = J_Theta(eta) nu, block-wise.
        let [e0, e1, e2, e3, e4, e5] = eta_dot_rotated(&trig, &rot, &nu);
        SVector::<f64, 12>::from([e0, e1, e2, e3, e4, e5, a0, a1, a2, a3, a4, a5])
    }

    /// Kinetic energy `T = 1/2 nu^T M nu` with `M = M_RB + M_A` (Fossen 2021, §6.1; the rigid body's
    /// plus the fluid's kinetic energy when the water is at rest). Conserved without current, damping,
    /// restoring and input, because `C(nu)` is skew-symmetric.
    pub fn kinetic_energy(&self, nu: &Vector6<f64>) -> f64 {
        0.5 * nu.dot(&(self.m * nu))
    }

    /// Kinetic energy relative to the water, `1/2 nu_r^T M nu_r`: the energy in the frame moving with a
    /// uniform constant current (an inertial frame). It is the conserved quantity when there is a current
    /// but no damping, restoring or input (the dynamics in that frame are `M nu_r_dot + C(nu_r) nu_r = 0`).
    pub fn relative_kinetic_energy(&self, eta: &Vector6<f64>, nu: &Vector6<f64>, v_c_ned: &Vector3<f64>) -> f64 {
        let nu_r = self.relative_velocity(eta, nu, v_c_ned);
        0.5 * nu_r.dot(&(self.m * nu_r))
    }
}

impl System<12> for Plant {
    type Input = PlantInput;

    #[inline]
    fn derivative(&self, _t: f64, x: &SVector<f64, 12>, u: &PlantInput) -> SVector<f64, 12> {
        self.state_derivative(x, &u.tau, &u.current)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::rk4_step;
    use crate::model::kinematics::rotation;

    fn plant() -> Plant {
        Plant::new(&VehicleParams::blucy_default()).unwrap()
    }

    /// A few "random-ish" velocity vectors covering all components and both signs.
    fn velocities() -> [Vector6<f64>; 5] {
        [
            Vector6::new(0.5, 0.0, 0.0, 0.0, 0.0, 0.0),
            Vector6::new(0.3, -0.2, 0.1, 0.05, -0.04, 0.3),
            Vector6::new(-1.1, 0.7, -0.4, 0.6, 0.9, -0.8),
            Vector6::new(0.01, 2.0, 0.3, -1.3, 0.2, 0.05),
            Vector6::new(-0.2, -0.3, 1.5, 0.1, -0.7, 1.2),
        ]
    }

    /// Parameters with a richer coupling than the default (CG off every axis: a full `M^-1`).
    fn coupled_params() -> VehicleParams {
        let mut p = VehicleParams::blucy_default();
        p.r_g = [0.03, -0.02, 0.05];
        p
    }

    /// Parameters with couplings other than the default's and a sparse `M^-1` (CG off the y axis too).
    fn sway_coupled_params() -> VehicleParams {
        let mut p = VehicleParams::blucy_default();
        p.r_g = [0.0, 0.02, 0.05];
        p
    }

    fn state(eta: &Vector6<f64>, nu: &Vector6<f64>) -> SVector<f64, 12> {
        let mut x = SVector::<f64, 12>::zeros();
        x.fixed_rows_mut::<6>(0).copy_from(eta);
        x.fixed_rows_mut::<6>(6).copy_from(nu);
        x
    }

    fn eta_nu(x: &SVector<f64, 12>) -> (Vector6<f64>, Vector6<f64>) {
        (x.fixed_rows::<6>(0).into_owned(), x.fixed_rows::<6>(6).into_owned())
    }

    fn simulate(plant: &Plant, x0: SVector<f64, 12>, u: &PlantInput, dt: f64, t_end: f64) -> SVector<f64, 12> {
        let n = (t_end / dt).round() as usize;
        let mut x = x0;
        for k in 0..n {
            x = rk4_step(plant, k as f64 * dt, &x, u, dt);
        }
        x
    }

    #[test]
    fn coriolis_matrices_are_skew_symmetric_and_match_the_vector_path() {
        let plant = Plant::new(&coupled_params()).unwrap();
        for nu in velocities() {
            let c_rb = plant.c_rb(&nu);
            let c_a = plant.c_a(&nu);
            assert!((c_rb + c_rb.transpose()).norm() < 1e-12, "C_RB not skew at {nu}");
            assert!((c_a + c_a.transpose()).norm() < 1e-12, "C_A not skew at {nu}");
            // Skew symmetry means the Coriolis forces do no work: nu^T C(nu) nu = 0.
            assert!(nu.dot(&(c_rb * nu)).abs() < 1e-12);
            assert!((c_rb * nu - plant.c_rb_times(&nu)).norm() < 1e-12);
            assert!((c_a * nu - plant.c_a_times(&nu)).norm() < 1e-12);
            let d = plant.damping(&nu);
            assert!((d * nu - plant.damping_times(&nu)).norm() < 1e-12);
        }
    }

    /// The per-step form sums `C_RB(nu) nu + C_A(nu_r) nu_r` by momenta (`omega x (p + a)`, `omega x (h +
    /// b)`), the vector form term by term: the same values up to the round-off of those sums.
    #[test]
    fn the_scalar_accelerations_equal_the_vector_form_to_round_off() {
        let v_c = Vector3::new(0.3, -0.25, 0.05);
        let tau = Vector6::new(20.0, -5.0, 10.0, 1.0, -2.0, 3.0);
        for plant in [Plant::new(&coupled_params()).unwrap(), plant()] {
            for (k, nu) in velocities().iter().enumerate() {
                let eta = Vector6::new(0.0, 0.0, 3.0, 0.2 - 0.1 * k as f64, -0.15 + 0.05 * k as f64, 0.5 * k as f64);
                let trig = EulerTrig::from_eta(&eta);
                let vc = trig.rotation().transpose() * v_c;
                let fast = plant.accelerations_body_current(
                    &trig,
                    &[nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]],
                    &[vc.x, vc.y, vc.z],
                    &[tau[0], tau[1], tau[2], tau[3], tau[4], tau[5]],
                );
                let slow = plant.accelerations_trig(&trig, nu, &tau, &v_c);
                // The sums' terms are at most ~1e4 (forces on a 1 m/s, 1 rad/s vehicle); each rounds at
                // 1.1e-16 of that, and M^-1 is ~1e-2.
                let scale = 1e-11 * (1.0 + slow.norm());
                for i in 0..6 {
                    assert!((fast[i] - slow[i]).abs() <= scale, "nu_dot[{i}] at {nu}: {} vs {}", fast[i], slow[i]);
                }
            }
        }
    }

    /// The four-lane accelerations (baseline lanes and, where the machine has it, AVX2) give the bits of
    /// the scalar per-step form, with Blucy's sparse `M^-1`, one with other couplings (its columns' zero
    /// packs skipped, and with every pack taken) and a full one, over velocities, attitudes, currents and
    /// forces with zeros of either sign.
    #[test]
    fn the_four_lane_accelerations_equal_the_scalar_form_to_the_last_bit() {
        use crate::control::lanes::Sse2;
        let values = [0.0, -0.0, 0.31, -1.7, 2.5e3, -3.7e-9, 1e-300, 0.05];
        let mut case = 0usize;
        let mut pick = move || {
            case = case.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            values[(case >> 33) % values.len()]
        };
        let sway = Plant::new(&sway_coupled_params()).unwrap();
        let sway_full = Plant { m_inv_pattern: InversePattern::FULL, ..sway.clone() };
        let blucy_columns = Plant { m_inv_pattern: InversePattern::FULL, ..plant() };
        // On the heap: five plants are more than clippy's limit for an array on the stack.
        #[allow(clippy::useless_vec)]
        let plants = vec![plant(), Plant::new(&coupled_params()).unwrap(), sway, sway_full, blucy_columns];
        for plant in &plants {
            for k in 0..2000 {
                let nu: [f64; 6] = core::array::from_fn(|_| pick());
                let vc = [pick(), pick(), pick()];
                let tau: [f64; 6] = core::array::from_fn(|_| pick() * 40.0);
                let f = f64::from(k);
                let trig = EulerTrig::new(0.3 * (f * 0.7).sin(), 0.2 * (f * 1.3).cos(), 0.1 * f - 3.0);
                let scalar = plant.accelerations_body_current(&trig, &nu, &vc, &tau).map(f64::to_bits);
                assert_eq!(plant.accelerations_on(Sse2, &trig, &nu, Some(&vc), &tau).map(f64::to_bits), scalar);
                // Still water: the current's terms with v_c^b = 0 left out and v x p + v x a as
                // v x (p + a): the values of v_c^b = 0 up to the round-off of that sum.
                let with_zero = plant.accelerations_body_current(&trig, &nu, &[0.0; 3], &tau);
                let still = plant.accelerations_on(Sse2, &trig, &nu, None, &tau);
                let size = with_zero.iter().chain(&nu).chain(&tau).fold(1.0_f64, |m, x| m.max(x.abs()));
                for (a, b) in still.iter().zip(&with_zero) {
                    assert!((a - b).abs() <= 1e-9 * size * size, "{nu:?} {tau:?}: {a} vs {b}");
                }
                #[cfg(all(feature = "std", target_arch = "x86_64"))]
                if let Some(v3) = pulp::x86::V3::try_new() {
                    let lanes = v3.vectorize(|| plant.accelerations_on(v3, &trig, &nu, Some(&vc), &tau));
                    assert_eq!(lanes.map(f64::to_bits), scalar, "{nu:?} {vc:?} {tau:?}");
                    let lanes = v3.vectorize(|| plant.accelerations_on(v3, &trig, &nu, None, &tau));
                    assert_eq!(lanes.map(f64::to_bits), still.map(f64::to_bits), "{nu:?} {tau:?}");
                }
            }
        }
    }

    /// The state derivative is `[J(eta) nu; nu_dot]` of [`eta_dot`] and the per-step scalar form
    /// [`Plant::accelerations_body_current`] evaluated with the side-by-side sines and cosines, to the bit;
    /// within round-off of the reference form [`Plant::accelerations_trig`] with them, and within a few
    /// ulps of both with libm's sines and cosines.
    #[test]
    fn the_state_derivative_is_the_per_step_form_to_the_last_bit() {
        use crate::model::kinematics::eta_dot;
        let currents = [Vector3::zeros(), Vector3::new(0.3, -0.25, 0.05), Vector3::new(-1.1, 0.0, -0.2)];
        let tau = Vector6::new(20.0, -5.0, 10.0, 1.0, -2.0, 3.0);
        for plant in [plant(), Plant::new(&coupled_params()).unwrap(), Plant::new(&sway_coupled_params()).unwrap()] {
            for (k, nu) in velocities().iter().enumerate() {
                for (j, v_c) in currents.iter().enumerate() {
                    let f = (3 * k + j) as f64;
                    let eta = Vector6::new(1.0, -2.0, 3.0, 0.4 * (f * 0.7).sin(), 0.3 * (f * 1.3).cos(), 0.9 * f - 3.0);
                    let x = state(&eta, nu);
                    let xd = plant.state_derivative(&x, &tau, v_c);
                    let trig = EulerTrig::side_by_side(eta.w, eta.a, eta.b);
                    let e = eta_dot(&trig, nu);
                    let rot = trig.rotation();
                    let vc_b = [
                        (rot.m11 * v_c.x + rot.m21 * v_c.y) + rot.m31 * v_c.z,
                        (rot.m12 * v_c.x + rot.m22 * v_c.y) + rot.m32 * v_c.z,
                        (rot.m13 * v_c.x + rot.m23 * v_c.y) + rot.m33 * v_c.z,
                    ];
                    let nu_a = [nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]];
                    let tau_a = [tau[0], tau[1], tau[2], tau[3], tau[4], tau[5]];
                    let a = plant.accelerations_body_current(&trig, &nu_a, &vc_b, &tau_a);
                    for i in 0..6 {
                        assert_eq!(xd[i].to_bits(), e[i].to_bits(), "eta_dot[{i}] at {eta} {nu}");
                        assert_eq!(xd[6 + i].to_bits(), a[i].to_bits(), "nu_dot[{i}] at {eta} {nu}");
                    }
                    let scale = 1.0 + nu.norm() + tau.norm();
                    let reference = plant.accelerations_trig(&trig, nu, &tau, v_c);
                    for i in 0..6 {
                        assert!((xd[6 + i] - reference[i]).abs() <= 1e-14 * scale, "nu_dot[{i}] vs the reference form");
                    }
                    let libm = EulerTrig::from_eta(&eta);
                    let (e, a) = (eta_dot(&libm, nu), plant.accelerations_trig(&libm, nu, &tau, v_c));
                    for i in 0..6 {
                        assert!((xd[i] - e[i]).abs() <= 1e-14 * scale, "eta_dot[{i}] {} vs {}", xd[i], e[i]);
                        assert!((xd[6 + i] - a[i]).abs() <= 1e-14 * scale, "nu_dot[{i}] {} vs {}", xd[6 + i], a[i]);
                    }
                }
            }
        }
    }

    #[test]
    fn the_inverse_inertia_pattern_is_taken_where_it_holds_and_gives_the_full_product() {
        // Blucy's default (centre of gravity on the z axis) has M^-1's surge-pitch and sway-roll pattern;
        // a centre of gravity off the axis couples more and takes the full product.
        assert_eq!(plant().m_inv_pattern, InversePattern::SurgePitchSwayRoll);
        assert_eq!(Plant::new(&coupled_params()).unwrap().m_inv_pattern, InversePattern::FULL);
        // A centre of gravity off the y axis couples surge-yaw and heave-roll too: some columns' packs
        // stay zero, and the pattern says which.
        let sway = Plant::new(&sway_coupled_params()).unwrap();
        let InversePattern::Columns(mask) = sway.m_inv_pattern else { panic!("{:?}", sway.m_inv_pattern) };
        assert_ne!(InversePattern::Columns(mask), InversePattern::FULL);
        for (j, column) in sway.mass_matrix_inverse().column_iter().enumerate() {
            for (q, rows) in [0..4, 4..6].into_iter().enumerate() {
                let zero = rows.clone().all(|i| column[i] == 0.0);
                assert_eq!(mask >> (2 * j + q) & 1 == 0, zero, "column {j}, rows {rows:?}");
            }
        }
        let mut full = plant();
        full.m_inv_pattern = InversePattern::FULL;
        let sparse = plant();
        let values = [0.0, -0.0, 1.0, -2.5e3, 3.7e-9, -1e-300, 4.2e7, 0.31, -7.0];
        for k in 0..values.len().pow(3) {
            let pick = |i: usize| values[(k / values.len().pow(u32::try_from(i % 3).unwrap())) % values.len()];
            let rhs = [pick(0), pick(1), pick(2), pick(0) * 0.7, -pick(1), pick(2) + 1.0];
            let (a, b) = (sparse.m_inv_times(&rhs), full.m_inv_times(&rhs));
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{rhs:?}");
        }
        assert_eq!(full.m_inv_times(&[1.0; 6]), {
            let v = full.mass_matrix_inverse() * Vector6::repeat(1.0);
            [v[0], v[1], v[2], v[3], v[4], v[5]]
        });
    }

    #[test]
    fn rigid_body_terms_equal_newton_euler() {
        // Newton-Euler about the body origin CO (Fossen 2021, eqs 3.27-3.28), written out independently:
        //   m [v_dot + omega_dot x r_g + omega x v + omega x (omega x r_g)] = f
        //   I_b omega_dot + omega x (I_b omega) + m r_g x (v_dot + omega x v) = m_o
        // with I_b = I_g + m (|r_g|^2 I - r_g r_g^T) (parallel-axis theorem).
        let p = coupled_params();
        let plant = Plant::new(&p).unwrap();
        let m = p.mass;
        let r_g = Vector3::from(p.r_g);
        let i_b = Matrix3::from_diagonal(&Vector3::from(p.inertia))
            + (Matrix3::identity() * r_g.norm_squared() - r_g * r_g.transpose()) * m;
        let nu_dot = Vector6::new(0.2, -0.5, 0.3, 0.7, -0.1, 0.4);
        for nu in velocities() {
            let (v, w) = split(&nu);
            let (v_dot, w_dot) = split(&nu_dot);
            let f = (v_dot + w_dot.cross(&r_g) + w.cross(&v) + w.cross(&w.cross(&r_g))) * m;
            let mo = i_b * w_dot + w.cross(&(i_b * w)) + r_g.cross(&(v_dot + w.cross(&v))) * m;
            let expected = join(&f, &mo);
            let got = plant.rigid_body_mass_matrix() * nu_dot + plant.c_rb(&nu) * nu;
            assert!((got - expected).norm() < 1e-12 * (1.0 + expected.norm()), "{got} vs {expected}");
            // The Coriolis part alone (nu_dot = 0).
            let f0 = (w.cross(&v) + w.cross(&w.cross(&r_g))) * m;
            let mo0 = w.cross(&(i_b * w)) + r_g.cross(&w.cross(&v)) * m;
            assert!((plant.c_rb_times(&nu) - join(&f0, &mo0)).norm() < 1e-12);
        }
    }

    #[test]
    fn rigid_body_terms_are_galilean_invariant() {
        // For a current constant in NED, M_RB nu_dot + C_RB(nu) nu = M_RB nu_r_dot + C_RB(nu_r) nu_r with
        // nu_r_dot = nu_dot + [omega x v_c^b; 0] (Fossen 2011, Property 8.1). The *vector* C_RB(nu) nu is the
        // same for every parametrisation, so this holds for the skew form too; the plant still uses the
        // docs/model.md form, which needs no such property.
        let plant = Plant::new(&coupled_params()).unwrap();
        let nu_dot = Vector6::new(-0.3, 0.1, 0.6, 0.2, 0.5, -0.4);
        let vc_b = Vector3::new(0.4, -0.3, 0.1);
        for nu in velocities() {
            let (v, w) = split(&nu);
            let nu_r = join(&(v - vc_b), &w);
            let (vd, wd) = split(&nu_dot);
            let nu_r_dot = join(&(vd + w.cross(&vc_b)), &wd);
            let lhs = plant.rigid_body_mass_matrix() * nu_dot + plant.c_rb_times(&nu);
            let rhs = plant.rigid_body_mass_matrix() * nu_r_dot + plant.c_rb_times(&nu_r);
            assert!((lhs - rhs).norm() < 1e-12 * (1.0 + lhs.norm()));
        }
    }

    #[test]
    fn accelerations_satisfy_the_equation_of_motion_with_current() {
        // Check the docs/model.md equation residual with nu_r_dot obtained by a central finite difference of
        // nu_r(t) = nu(t) - [R(Theta(t))^T v_c; 0] along the trajectory: this tests the sign of the current term
        // independently of its derivation.
        let plant = Plant::new(&coupled_params()).unwrap();
        let v_c = Vector3::new(0.3, -0.25, 0.05);
        let tau = Vector6::new(20.0, -5.0, 10.0, 1.0, -2.0, 3.0);
        for (k, nu) in velocities().iter().enumerate() {
            let eta = Vector6::new(1.0, -2.0, 3.0, 0.2 - 0.1 * k as f64, -0.15 + 0.05 * k as f64, 0.5 * k as f64);
            let x = state(&eta, nu);
            let xd = plant.state_derivative(&x, &tau, &v_c);
            let h = 1e-6;
            let (ep, np) = eta_nu(&(x + xd * h));
            let (em, nm) = eta_nu(&(x - xd * h));
            let nu_r_dot =
                (plant.relative_velocity(&ep, &np, &v_c) - plant.relative_velocity(&em, &nm, &v_c)) / (2.0 * h);
            let nu_dot = xd.fixed_rows::<6>(6).into_owned();
            let nu_r = plant.relative_velocity(&eta, nu, &v_c);
            let residual = plant.rigid_body_mass_matrix() * nu_dot
                + plant.c_rb(nu) * nu
                + plant.added_mass_matrix() * nu_r_dot
                + plant.c_a(&nu_r) * nu_r
                + plant.damping(&nu_r) * nu_r
                + plant.restoring(&eta)
                - tau;
            assert!(residual.norm() < 1e-6, "residual {residual}");
            let reference = plant.accelerations(&eta, nu, &tau, &v_c);
            assert!((reference - nu_dot).norm() <= 1e-13 * (1.0 + reference.norm()), "{reference} vs {nu_dot}");
        }
    }

    /// Damping off and restoring off (B = W, r_b = r_g so that W r_g - B r_b = 0), the CG kept off-centre so
    /// that M_RB stays coupled.
    fn conservative_params() -> VehicleParams {
        let mut p = coupled_params();
        p.linear_damping = [0.0; 6];
        p.quadratic_damping = [0.0; 6];
        p.buoyancy = p.weight();
        p.r_b = p.r_g;
        p
    }

    #[test]
    fn rk4_conserves_kinetic_energy_without_damping_and_restoring() {
        // With D = 0, g = 0 and tau = 0: M nu_dot = -C(nu) nu, so dT/dt = nu^T M nu_dot = -nu^T C nu = 0
        // because C is skew-symmetric. RK4 is not symplectic: its energy error grows like dt^4 (global order).
        // For these rates (|omega| up to ~0.9 rad/s, omega dt ~ 1e-2 at dt = 0.01) the drift over 20 s is about
        // 1e-11 relative, two orders inside 1e-9 (measured once: 9e-13 at dt = 0.005, 1e-10 at 0.02, and 7e-9
        // at 0.05, where the bound would fail).
        let plant = Plant::new(&conservative_params()).unwrap();
        assert!(plant.restoring(&Vector6::new(0.0, 0.0, 0.0, 0.4, -0.3, 1.0)).norm() < 1e-12);
        let nu0 = Vector6::new(0.5, 0.2, -0.1, 0.3, -0.2, 0.4);
        let x0 = state(&Vector6::new(0.0, 0.0, 0.0, 0.1, 0.2, 0.3), &nu0);
        let e0 = plant.kinetic_energy(&nu0);
        let u = PlantInput::default();
        let x = simulate(&plant, x0, &u, 0.01, 20.0);
        let (_, nu) = eta_nu(&x);
        let e = plant.kinetic_energy(&nu);
        assert!(((e - e0) / e0).abs() < 1e-9, "relative energy error {}", (e - e0) / e0);
        // The motion must actually have exchanged energy between the degrees of freedom.
        assert!((nu - nu0).norm() > 0.1, "{nu}");
    }

    #[test]
    fn rk4_conserves_relative_kinetic_energy_with_a_current() {
        // In the frame moving with a uniform constant current (inertial) the same argument applies to nu_r.
        // The relative rates are higher here (|omega| up to ~1.1 rad/s) and the error is ~4e-10 at dt = 0.01,
        // too close to the bound; at dt = 0.005 it is ~3e-11.
        let plant = Plant::new(&conservative_params()).unwrap();
        let v_c = Vector3::new(0.4, -0.3, 0.1);
        let nu0 = Vector6::new(0.5, 0.2, -0.1, 0.3, -0.2, 0.4);
        let eta0 = Vector6::new(0.0, 0.0, 0.0, 0.1, 0.2, 0.3);
        let e0 = plant.relative_kinetic_energy(&eta0, &nu0, &v_c);
        let u = PlantInput { tau: Vector6::zeros(), current: v_c };
        let x = simulate(&plant, state(&eta0, &nu0), &u, 0.005, 20.0);
        let (eta, nu) = eta_nu(&x);
        let e = plant.relative_kinetic_energy(&eta, &nu, &v_c);
        assert!(((e - e0) / e0).abs() < 1e-9, "relative energy error {}", (e - e0) / e0);
        // The absolute kinetic energy is not conserved here (the current does work in the NED frame).
        assert!(((plant.kinetic_energy(&nu) - plant.kinetic_energy(&nu0)) / e0).abs() > 1e-4);
    }

    fn neutral_params() -> VehicleParams {
        let mut p = VehicleParams::blucy_default();
        p.buoyancy = p.weight();
        p
    }

    #[test]
    fn moving_with_the_current_is_an_equilibrium() {
        let plant = Plant::new(&neutral_params()).unwrap();
        let v_c = Vector3::new(0.3, -0.2, 0.05);
        for psi in [0.0, 0.8, -2.5] {
            let eta = Vector6::new(5.0, -3.0, 10.0, 0.0, 0.0, psi);
            let vc_b = rotation(0.0, 0.0, psi).transpose() * v_c;
            let nu = join(&vc_b, &Vector3::zeros());
            let xd = plant.state_derivative(&state(&eta, &nu), &Vector6::zeros(), &v_c);
            assert!(xd.fixed_rows::<6>(6).norm() < 1e-12, "nu_dot {}", xd.fixed_rows::<6>(6));
            // ... and it drifts with the current in NED.
            assert!((xd.fixed_rows::<3>(0) - v_c).norm() < 1e-12);
            assert!(xd.fixed_rows::<3>(3).norm() < 1e-15);
        }
    }

    #[test]
    fn without_thrust_the_vehicle_drifts_with_the_current() {
        let plant = Plant::new(&neutral_params()).unwrap();
        let v_c = Vector3::new(0.3, -0.2, 0.0);
        let u = PlantInput { tau: Vector6::zeros(), current: v_c };
        // Start at rest in NED, i.e. with the full current as relative velocity.
        let eta0 = Vector6::new(0.0, 0.0, 5.0, 0.0, 0.0, 0.5);
        let nu0 = Vector6::zeros();
        let x = simulate(&plant, state(&eta0, &nu0), &u, 0.05, 200.0);
        let (eta, nu) = eta_nu(&x);
        let nu_r = plant.relative_velocity(&eta, &nu, &v_c);
        assert!(plant.relative_velocity(&eta0, &nu0, &v_c).norm() > 0.3);
        assert!(nu_r.norm() < 1e-3, "nu_r {nu_r}");
        // Ground velocity equals the current.
        let p_dot = plant.state_derivative(&x, &Vector6::zeros(), &v_c).fixed_rows::<3>(0).into_owned();
        assert!((p_dot - v_c).norm() < 1e-3, "{p_dot}");
    }

    #[test]
    fn horizontal_plane_reduces_to_the_4dof_model_of_eq_7() {
        // Eq 7 with r_g = 0 (and no disturbance):
        //   m11 u_dot = m22 v r - d11 u + tau_u
        //   m22 v_dot = -m11 u r - d22 v
        //   m66 r_dot = (m11 - m22) u v - d66 r + tau_r
        // m11 = m - X_udot, m22 = m - Y_vdot, m66 = I_z - N_rdot, d_ii = d_lin + d_quad |.|.
        let mut p = VehicleParams::blucy_default();
        p.r_g = [0.0; 3];
        let plant = Plant::new(&p).unwrap();
        let m11 = p.mass - p.added_mass[0];
        let m22 = p.mass - p.added_mass[1];
        let m66 = p.inertia[2] - p.added_mass[5];
        let d = |i: usize, x: f64| p.linear_damping[i] + p.quadratic_damping[i] * x.abs();
        for (u, v, r) in [(0.6, 0.1, 0.2), (-0.3, 0.4, -0.5), (1.2, -0.2, 0.05)] {
            let eta = Vector6::new(1.0, 2.0, 3.0, 0.0, 0.0, 0.7);
            let nu = Vector6::new(u, v, 0.0, 0.0, 0.0, r);
            let (tau_u, tau_r) = (15.0, 3.0);
            let tau = Vector6::new(tau_u, 0.0, 5.0, 0.0, 0.0, tau_r);
            let a = plant.accelerations(&eta, &nu, &tau, &Vector3::zeros());
            let u_dot = (m22 * v * r - d(0, u) * u + tau_u) / m11;
            let v_dot = (-m11 * u * r - d(1, v) * v) / m22;
            let r_dot = ((m11 - m22) * u * v - d(5, r) * r + tau_r) / m66;
            assert!((a[0] - u_dot).abs() < 1e-12, "{} vs {u_dot}", a[0]);
            assert!((a[1] - v_dot).abs() < 1e-12, "{} vs {v_dot}", a[1]);
            assert!((a[5] - r_dot).abs() < 1e-12, "{} vs {r_dot}", a[5]);
            // With diagonal M, r_g = 0 and w = p = q = 0 no roll or pitch moment arises (the Munk pitch moment
            // needs w, omega x I omega vanishes for omega along z): the horizontal plane is invariant.
            assert!(a[3].abs() < 1e-12 && a[4].abs() < 1e-12, "{a}");
        }
    }

    #[test]
    fn roll_and_pitch_return_to_level() {
        // CG 5 cm below CB: W BG = 49 N m/rad of stiffness; damped by d_lin,p and d_lin,q.
        let plant = Plant::new(&neutral_params()).unwrap();
        let a0 = 20f64.to_radians();
        let x0 = state(&Vector6::new(0.0, 0.0, 5.0, a0, a0, 0.3), &Vector6::zeros());
        let x = simulate(&plant, x0, &PlantInput::default(), 0.05, 60.0);
        let lim = 0.5f64.to_radians();
        assert!(x[3].abs() < lim && x[4].abs() < lim, "phi {} theta {}", x[3].to_degrees(), x[4].to_degrees());
        // The restoring moment opposes a tilt: positive roll gives positive g_K (on the left-hand side).
        let g = plant.restoring(&Vector6::new(0.0, 0.0, 0.0, 0.1, 0.0, 0.0));
        assert!(g[3] > 0.0 && (g[3] - plant.weight() * 0.05 * crate::math::sin(0.1)).abs() < 1e-12);
    }

    #[test]
    fn terminal_ascent_speed_balances_net_buoyancy() {
        // Level, no thrust, B - W = 4.9 N: the steady heave speed w < 0 (upwards) satisfies
        // B - W = d_lin,w |w| + d_quad,w w^2, i.e. |w| = (-d_l + sqrt(d_l^2 + 4 d_q (B - W))) / (2 d_q).
        let p = VehicleParams::blucy_default();
        let plant = Plant::new(&p).unwrap();
        let net = p.buoyancy - p.weight();
        assert!(net > 4.0);
        let (dl, dq) = (p.linear_damping[2], p.quadratic_damping[2]);
        let w_t = (-dl + crate::math::sqrt(dl * dl + 4.0 * dq * net)) / (2.0 * dq);
        let x0 = state(&Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0), &Vector6::zeros());
        let x = simulate(&plant, x0, &PlantInput::default(), 0.05, 60.0);
        let w = x[8];
        assert!(w < 0.0, "must rise, w = {w}");
        assert!(((-w) - w_t).abs() / w_t < 0.01, "w = {w}, expected {}", -w_t);
        assert!(x[2] < 20.0 - 3.0, "depth {}", x[2]);
    }

    #[test]
    fn kinetic_energy_is_positive_definite() {
        let plant = plant();
        assert_eq!(plant.kinetic_energy(&Vector6::zeros()), 0.0);
        for nu in velocities() {
            assert!(plant.kinetic_energy(&nu) > 0.0);
            let m = plant.mass_matrix();
            assert!((m * plant.mass_matrix_inverse() - Matrix6::identity()).norm() < 1e-12);
        }
        // Without current the relative kinetic energy is the kinetic energy.
        let nu = velocities()[2];
        let eta = Vector6::new(0.0, 0.0, 0.0, 0.3, 0.2, 0.1);
        assert!(
            (plant.relative_kinetic_energy(&eta, &nu, &Vector3::zeros()) - plant.kinetic_energy(&nu)).abs() < 1e-12
        );
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        let mut p = VehicleParams::blucy_default();
        p.mass = 0.0;
        assert_eq!(Plant::new(&p).unwrap_err().field(), Some("mass"));
        let mut p = VehicleParams::blucy_default();
        p.added_mass[5] = 100.0;
        assert_eq!(Plant::new(&p).unwrap_err().field(), Some("added_mass"));
        assert_eq!(plant().params(), &VehicleParams::blucy_default());
    }
}
