//! Closed-loop checks of the LOS guidance (eqs 8-20) with an ideal inner loop: the vehicle follows the
//! references exactly (`u = u_r`, `w = w_r`, `r = r_r`, `v = 0`) and moves by the kinematics of eq 6,
//! integrated exactly over each guidance period (constant `u`, `w`, `r` give a circular arc).

use blucy_core::guidance::los::{GuidanceConfig, GuidanceMode, GuidanceOutput, LosGuidance};
use blucy_core::guidance::path::Path;
use blucy_core::math::{atan, ssa};

mod common;
use common::Kin;

const DT: f64 = 0.05;

/// Small deterministic generator (xorshift64*) for random initial offsets.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        lo + (hi - lo) * (r as f64 / (1u64 << 53) as f64)
    }
}

fn config(mode: GuidanceMode) -> GuidanceConfig {
    GuidanceConfig { mode, rate_limits: [0.0; 3], ..GuidanceConfig::paper() }
}

/// A vehicle at `along`, `cross` (starboard positive), `dz` below the straight path's profile.
fn place<W: AsRef<[[f64; 3]]>>(path: &Path<W>, along: f64, cross: f64, dz: f64, psi: f64) -> Kin {
    Kin::place(&path.segment(0).unwrap(), along, cross, dz, psi)
}

fn sloped_line() -> Path<[[f64; 3]; 2]> {
    // A long descending straight line, heading about 28 deg.
    Path::new([[0.0, 0.0, 2.0], [300.0, 160.0, 20.0]]).unwrap()
}

#[test]
fn projection_mode_lyapunov_v1_decreases_and_cross_track_converges() {
    let path = sloped_line();
    let psi_p = path.segment(0).unwrap().psi_p;
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    for _ in 0..20 {
        let cross = rng.uniform(-10.0, 10.0);
        let dz = rng.uniform(-3.0, 3.0);
        // Heading already on the LOS (psi = psi_d), the premise of eq 17.
        let psi = psi_p + atan(-cross / 3.0);
        let mut kin = place(&path, rng.uniform(5.0, 20.0), cross, dz, psi);
        kin.u = 0.5;
        let mut g = LosGuidance::new(config(GuidanceMode::Projection), path.clone()).unwrap();
        let mut v1_prev = f64::INFINITY;
        let mut last = GuidanceOutput::default();
        for k in 0..4000 {
            let o = g.update(f64::from(k) * DT, DT, &kin.eta(), &kin.nu());
            assert_eq!(o.x_e, 0.0);
            // Eq 11 with x_e = 0; non-increasing (eq 17) up to the discretisation of the heading loop.
            let v1 = 0.5 * (o.y_e * o.y_e + o.z_e * o.z_e);
            assert!(v1 <= v1_prev + 1e-9, "step {k}: V1 {v1} > {v1_prev} (y_e {}, z_e {})", o.y_e, o.z_e);
            v1_prev = v1;
            kin.follow(&o, DT);
            last = o;
        }
        assert!(last.y_e.abs() < 1e-3, "cross-track error did not converge: {}", last.y_e);
        assert!(last.z_e.abs() < 1e-3, "vertical error did not converge: {}", last.z_e);
        assert!(last.psi_e.abs() < 1e-3);
    }
}

#[test]
fn heading_lyapunov_v2_decreases_from_any_heading() {
    let path = sloped_line();
    let mut rng = Rng(12345);
    for _ in 0..20 {
        let psi = rng.uniform(-3.1, 3.1);
        let mut kin = place(&path, rng.uniform(5.0, 20.0), rng.uniform(-5.0, 5.0), 0.0, psi);
        let mut g = LosGuidance::new(config(GuidanceMode::Projection), path.clone()).unwrap();
        let mut v2_prev = f64::INFINITY;
        let mut last = GuidanceOutput::default();
        for k in 0..3000 {
            let o = g.update(f64::from(k) * DT, DT, &kin.eta(), &kin.nu());
            // Eq 18; eq 20 with |psi_d_dot| < r_max keeps V2_dot <= 0 even with r_r saturated.
            let v2 = 0.5 * o.psi_e * o.psi_e;
            assert!(v2 <= v2_prev + 1e-9, "step {k}: V2 {v2} > {v2_prev}");
            v2_prev = v2;
            kin.follow(&o, DT);
            last = o;
        }
        assert!(last.psi_e.abs() < 1e-3 && last.y_e.abs() < 1e-2, "psi_e {}, y_e {}", last.psi_e, last.y_e);
    }
}

#[test]
fn target_mode_converges_on_a_straight_line() {
    let path = sloped_line();
    let psi_p = path.segment(0).unwrap().psi_p;
    let mut rng = Rng(777);
    for _ in 0..10 {
        let mut kin = place(
            &path,
            rng.uniform(5.0, 20.0),
            rng.uniform(-8.0, 8.0),
            rng.uniform(-3.0, 3.0),
            psi_p + rng.uniform(-1.0, 1.0),
        );
        let mut g = LosGuidance::new(config(GuidanceMode::Target), path.clone()).unwrap();
        // Start behind the target: the first update places it at the projection, then let it run ahead.
        let mut last = GuidanceOutput::default();
        for k in 0..5000 {
            let o = g.update(f64::from(k) * DT, DT, &kin.eta(), &kin.nu());
            assert!(o.x_e >= -5.0 - 1e-9, "target lead exceeded: x_e {}", o.x_e);
            kin.follow(&o, DT);
            last = o;
        }
        assert!(last.x_e.abs() < 0.05 && last.y_e.abs() < 1e-3 && last.z_e.abs() < 1e-3, "{last:?}");
        // On the path and level with the target, the vehicle goes at U_d.
        assert!((last.u_r - 0.5).abs() < 0.01);
    }
}

/// The paper's 15-waypoint multibeam survey (docs/scenarios.md).
fn survey() -> Path<Vec<[f64; 3]>> {
    let mut wps = vec![[0.0, 0.0, 0.0], [30.0, 0.0, 5.0]];
    for (x, y) in [
        (80.0, 0.0),
        (80.0, 10.0),
        (30.0, 10.0),
        (30.0, 20.0),
        (80.0, 20.0),
        (80.0, 30.0),
        (30.0, 30.0),
        (30.0, 40.0),
        (80.0, 40.0),
        (80.0, 50.0),
        (30.0, 50.0),
        (30.0, 60.0),
        (80.0, 60.0),
    ] {
        wps.push([x, y, 5.0]);
    }
    Path::new(wps).unwrap()
}

#[test]
fn survey_is_completed_in_both_modes() {
    let path = survey();
    assert_eq!(path.len(), 15);
    let total = path.total_length();
    assert!((total - 440.0).abs() < 1.0, "about 440 m of path: {total}");
    for mode in [GuidanceMode::Target, GuidanceMode::Projection] {
        let mut g = LosGuidance::new(config(mode), path.clone()).unwrap();
        let mut kin = Kin { x: 0.0, y: 0.0, z: 0.0, psi: 0.0, u: 0.0, w: 0.0, r: 0.0 };
        let (mut max_straight, mut max_r_dot, mut max_u_dot, mut max_w_dot) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
        let mut max_depth_error_deep = 0.0_f64;
        let (mut segment, mut switches) = (0, 0);
        let mut t_finish = None;
        for k in 0..40_000 {
            let t = f64::from(k) * DT;
            let o = g.update(t, DT, &kin.eta(), &kin.nu());
            assert!(o.segment >= segment, "segments only move forward");
            assert_eq!(o.switched, o.segment != segment);
            switches += usize::from(o.switched);
            segment = o.segment;
            // Straight parts: more than 10 m of path from every waypoint (docs/metrics.md).
            let near_wp = (0..path.len()).any(|i| (o.s - path.arclength(i)).abs() < 10.0);
            if !near_wp {
                max_straight = max_straight.max(o.y_e.abs());
            }
            if o.segment >= 2 {
                max_depth_error_deep = max_depth_error_deep.max(o.z_e.abs());
            }
            max_r_dot = max_r_dot.max(o.x_r_dot.z.abs());
            max_u_dot = max_u_dot.max(o.x_r_dot.x.abs());
            max_w_dot = max_w_dot.max(o.x_r_dot.y.abs());
            if o.finished {
                t_finish = Some(t);
                break;
            }
            kin.follow(&o, DT);
        }
        let t_finish = t_finish.unwrap_or_else(|| panic!("{mode:?}: survey not finished"));
        eprintln!(
            "{mode:?}: finished at {t_finish:.1} s, switches {switches}, max |y_e| straight {max_straight:.4} m, \
             max |z_e| on the lawnmower {max_depth_error_deep:.4} m, max |x_r_dot| = ({max_u_dot:.3}, {max_w_dot:.3}, {max_r_dot:.3})"
        );
        assert_eq!(segment, path.num_segments() - 1);
        assert_eq!(switches, path.num_segments() - 1, "every waypoint visited once");
        // About 440 m at 0.5 m/s (turns cut or widened change this by a few tens of seconds).
        assert!(t_finish > 0.85 * total / 0.5 && t_finish < 1.15 * total / 0.5, "{t_finish}");
        // The cross-track error decays as exp(-U s / Delta) after a turn: small on the straight legs.
        assert!(max_straight < 0.3, "{mode:?}: max |y_e| on straight parts {max_straight}");
        // Depth reached during the dive and then held (the lawnmower is level).
        assert!(max_depth_error_deep < 0.5, "{mode:?}: {max_depth_error_deep}");
        // No derivative spike at switches: r_r in [-0.45, 0.45], filter reset at a switch.
        // Away from switches r_r changes at most at about gamma3 |r - psi_d_dot| + |psi_d_ddot| < 1 rad/s^2;
        // a filtered step at a switch would reach |Delta r_r| / (T_f + dt), up to 3.6 rad/s^2.
        assert!(max_r_dot < 1.0, "{mode:?}: r_r_dot spike {max_r_dot}");
        assert!(max_u_dot < 1.0 && max_w_dot < 1.0);
    }
}

#[test]
fn segment_heading_near_180_degrees_keeps_psi_e_continuous() {
    // Heading south (psi_p = pi); the vehicle starts to starboard (west of the track) heading just past
    // -pi, so its wrapped heading crosses the +-pi cut while it converges.
    let path = Path::new(&[[0.0, 0.0, 0.0], [-200.0, 0.0, 0.0]]).unwrap();
    for mode in [GuidanceMode::Projection, GuidanceMode::Target] {
        let mut g = LosGuidance::new(config(mode), path.clone()).unwrap();
        let mut kin = Kin { x: -5.0, y: -1.5, z: 0.0, psi: -core::f64::consts::PI + 0.05, u: 0.5, w: 0.0, r: 0.0 };
        let mut prev: Option<GuidanceOutput> = None;
        let (mut crossed_cut, mut psi_prev) = (false, kin.psi);
        for k in 0..3000 {
            let o = g.update(f64::from(k) * DT, DT, &kin.eta(), &kin.nu());
            assert!(o.psi_d > -core::f64::consts::PI && o.psi_d <= core::f64::consts::PI);
            if let Some(p) = prev {
                assert!((o.psi_e - p.psi_e).abs() < 0.05, "psi_e jumped: {} -> {}", p.psi_e, o.psi_e);
                assert!(ssa(o.psi_d - p.psi_d).abs() < 0.05);
                assert!((o.r_r - p.r_r).abs() < 0.05);
            }
            assert!(o.x_r_dot.z.abs() < 1.0);
            kin.follow(&o, DT);
            kin.psi = ssa(kin.psi); // the heading sensor reports a wrapped angle
            crossed_cut |= (kin.psi - psi_prev).abs() > 3.0;
            psi_prev = kin.psi;
            prev = Some(o);
        }
        assert!(crossed_cut, "the test must cross the +-pi cut");
        let last = prev.unwrap();
        assert!(last.y_e.abs() < 1e-3 && last.psi_e.abs() < 1e-3, "{last:?}");
    }
}

#[test]
fn the_current_observer_converges_to_a_constant_current_from_legs_in_two_directions() {
    use blucy_core::guidance::drift::{Drift, DriftInput, DriftParams, DriftState};
    // The default observer gain (0.1 1/s) and gate. A vehicle that crabs through the water without sideslip sees the current's lateral component as its
    // sway over ground, v = n(psi) . V_c. One heading observes one component; legs north, east, south and
    // west observe both, and the observer (x_hat += g dt n (v - n . x_hat)) converges to the current.
    let p = DriftParams { law: Drift::Current, ..GuidanceConfig::default().drift_params() };
    let (cn, ce) = (0.12, -0.07);
    let mut s = DriftState::default();
    let dt = 0.05;
    for (leg, psi) in [0.0, 0.5, 1.0, -0.5].map(|q: f64| q * core::f64::consts::PI).into_iter().enumerate() {
        for k in 0..4000 {
            let (c, sn) = (psi.cos(), psi.sin());
            let i = DriftInput {
                y_e: 0.0,
                delta: 3.0,
                psi,
                psi_p: psi,
                psi_p_dot: 0.0,
                u: 0.5 + c * cn + sn * ce,
                v: -sn * cn + c * ce,
                r: 0.0,
                on_arc: false,
                first: leg == 0 && k == 0,
                restart: k == 0,
                dt,
            };
            s.step(&p, &i);
        }
    }
    assert!((s.current.0 - cn).abs() < 1e-3 && (s.current.1 - ce).abs() < 1e-3, "{:?}", s.current);
}
