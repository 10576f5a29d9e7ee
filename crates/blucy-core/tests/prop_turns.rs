//! Property-based tests of the fillet turns (docs/model.md, "Turns"; `guidance/fillet.rs`) on random
//! corners: any incoming course, course changes from 1° to 175° either way, legs of 2-200 m, radii of
//! 1-50 m and transition spirals of 0-30 m (0: a circular arc).
//!
//! Geometry: walking the turn by its own tangent and curvature (the curvature `locate` reports,
//! integrated with the midpoint rule in steps of at most 1 cm, 0.002 rad and a twentieth of a spiral) from the first tangent point ends on the outgoing
//! leg at `T` past the waypoint with the outgoing course; on the way the walked point stays on the path
//! (`y_e` within the walk's own error), the fraction grows from 0 to 1 and the curvature never exceeds
//! `1 / radius`; the turn fits in half of each leg.
//!
//! U-turns (a line, a connector of 2-40 m, the next line back, both turns the same way): walking the
//! first turn, the connector between the turns (if any is left) and the second turn ends on the second
//! line with the reversed course, the turns never overlap, and with spirals the curvature never steps
//! (a connector too short for both turns' spirals carries none, and their arcs meet on it).
//!
//! Closed loop: a vehicle that follows `U_r` and `r_r` exactly (the premise of eqs 15-20, as in
//! `prop_guidance.rs`) starting on the incoming leg flies the turn within a few centimetres of it and
//! leaves it on the outgoing leg, wherever the turn's smallest radius keeps `U / R` within the yaw-rate
//! limit.
//!
//! Number of cases: `BLUCY_PROPTEST_CASES` (default 64). Shrunk counterexamples are persisted in
//! `proptest-regressions/prop_turns.txt`.

use blucy_core::guidance::fillet::Fillet;
use blucy_core::guidance::los::{GuidanceConfig, LosGuidance, Turns};
use blucy_core::guidance::path::Path;
use blucy_core::math::{cos, sin, ssa};
use nalgebra::Vector6;
use proptest::prelude::*;
use proptest::test_runner::Config as ProptestConfig;

mod common;

/// Guidance period [s].
const DT: f64 = 0.05;

/// A random corner: incoming course, signed course change, leg lengths, radius and spiral length.
#[derive(Clone, Debug)]
struct Corner {
    psi_in: f64,
    turn: f64,
    legs: (f64, f64),
    radius: f64,
    transition: f64,
}

impl Corner {
    fn path(&self) -> Path<Vec<[f64; 3]>> {
        let (a, b) = self.legs;
        let w = [a * cos(self.psi_in), a * sin(self.psi_in), 5.0];
        let psi_out = self.psi_in + self.turn;
        Path::new(vec![[0.0, 0.0, 5.0], w, [w[0] + b * cos(psi_out), w[1] + b * sin(psi_out), 5.0]])
            .unwrap_or_else(|e| panic!("valid corner {self:?}: {e}"))
    }
}

fn corner() -> impl Strategy<Value = Corner> {
    (
        -core::f64::consts::PI..core::f64::consts::PI,
        1.0..175.0_f64,
        any::<bool>(),
        (2.0..200.0_f64, 2.0..200.0_f64),
        1.0..50.0_f64,
        prop_oneof![1 => Just(0.0), 3 => 0.0..30.0_f64],
    )
        .prop_map(|(psi_in, deg, port, legs, radius, transition)| Corner {
            psi_in,
            turn: if port { -deg.to_radians() } else { deg.to_radians() },
            legs,
            radius,
            transition,
        })
}

proptest! {
    #![proptest_config(common::config(64, "proptest-regressions/prop_turns.txt"))]

    #[test]
    fn the_turn_joins_the_legs_tangentially_within_its_bounds(c in corner()) {
        let p = c.path();
        let f = Fillet::at(&p, 1, c.radius, c.transition).expect("a turn between 1 and 175 degrees");
        let (inc, out) = (p.segment(0).unwrap(), p.segment(1).unwrap());
        prop_assert!(f.tangent_length <= 0.5 * inc.length_xy.min(out.length_xy) + 1e-9, "{f:?}");
        prop_assert!(f.radius > 0.0 && f.corner_cut() >= -1e-9, "{f:?}");
        let total = f.arc_length();
        // Steps of at most 1 cm, 0.002 rad of the tightest curvature and a twentieth of a spiral.
        let h = step_for(&f);
        let n = (total / h).ceil() as usize;
        let h = total / n as f64;
        let start = inc.point_at(inc.length_xy - f.tangent_length);
        let (mut x, mut y, mut psi) = (start.x, start.y, inc.psi_p);
        let mut prev_fraction = -1e-9;
        let tol = 1e-4 * (1.0 + total);
        for _ in 0..n {
            let a = f.locate(x, y, 0.0, 0.0);
            prop_assert!(a.curvature.abs() <= 1.0 / f.radius + 1e-9, "{a:?} beyond 1/R = {}", 1.0 / f.radius);
            prop_assert!(a.y_e.abs() < tol, "off the path while walking it: {a:?}");
            prop_assert!(a.fraction >= prev_fraction - 1e-9, "fraction went back: {a:?} after {prev_fraction}");
            prev_fraction = a.fraction;
            // Midpoint rule on the heading, position along the mean heading.
            let mid = psi + 0.5 * h * a.curvature;
            let am = f.locate(x + 0.5 * h * cos(psi), y + 0.5 * h * sin(psi), 0.0, 0.0);
            psi += h * am.curvature;
            x += h * cos(mid);
            y += h * sin(mid);
        }
        let end = out.point_at(f.tangent_length);
        let miss = (x - end.x).hypot(y - end.y);
        prop_assert!(miss < tol, "the walk ends {miss} m from the second tangent point: {f:?}");
        prop_assert!(ssa(psi - out.psi_p).abs() < 1e-3, "course {psi} against {}", out.psi_p);
        let last = f.locate(end.x, end.y, 0.0, 0.0);
        prop_assert!((last.fraction - 1.0).abs() < 1e-6, "{last:?}");
        // With spirals the curvature is back to 0 where the turn meets the leg (a circular arc steps there).
        if f.transition > 0.0 {
            prop_assert!(last.curvature.abs() < 1e-9, "{last:?}");
        }
    }

}

proptest! {
    // A quarter of the random corners are too tight to fly at U_d within the yaw-rate limit, or leave no
    // room to settle, and are skipped: room for that many rejections at any case count.
    #![proptest_config(ProptestConfig {
        max_global_rejects: u32::MAX,
        ..common::config(64, "proptest-regressions/prop_turns.txt")
    })]

    #[test]
    fn an_ideal_inner_loop_flies_the_turn_and_leaves_it_on_the_next_leg(c in corner()) {
        let cfg = GuidanceConfig {
            turns: Turns::Fillet,
            turn_radius: c.radius,
            turn_transition: c.transition,
            rate_limits: [0.0; 3],
            ..GuidanceConfig::default()
        };
        let p = c.path();
        let f = Fillet::at(&p, 1, c.radius, c.transition).expect("a turn between 1 and 175 degrees");
        // Only turns the vehicle can fly at U_d within the yaw-rate limit, with room to settle.
        prop_assume!(cfg.u_d / f.radius < 0.5 * cfg.r_max && c.legs.1 > f.tangent_length + 20.0);
        prop_assume!(c.legs.0 > f.tangent_length + 5.0);
        let inc = p.segment(0).unwrap();
        let mut k = common::Kin::place(&inc, inc.length_xy - f.tangent_length - 5.0, 0.0, 0.0, inc.psi_p);
        k.u = cfg.u_d;
        let mut g = LosGuidance::new(cfg, p.clone()).unwrap();
        let mut worst: f64 = 0.0;
        let mut after = None;
        let steps = ((c.legs.0 + c.legs.1) / 0.3 / DT) as usize;
        for step in 0..steps {
            let eta: Vector6<f64> = k.eta();
            let o = g.update(step as f64 * DT, DT, &eta, &k.nu());
            prop_assert!(o.y_e.is_finite() && o.r_r.is_finite());
            worst = worst.max(o.y_e.abs());
            if o.segment == 1 && !g.on_arc() {
                // 15 m past the turn the vehicle is back on the line.
                let out = p.segment(1).unwrap();
                let along = (k.x - out.start.x) * cos(out.psi_p) + (k.y - out.start.y) * sin(out.psi_p);
                if along > f.tangent_length + 15.0 {
                    after = Some(o.y_e);
                    break;
                }
            }
            k.follow(&o, DT);
        }
        prop_assert!(worst < 0.05 + 0.02 * cfg_speed_over_radius(f.radius), "|y_e| reached {worst} m: {f:?}");
        let tail = after.expect("the vehicle reaches 15 m past the turn");
        prop_assert!(tail.abs() < 0.01, "{tail} m off the outgoing leg 15 m past the turn");
    }
}

/// A walking step that resolves the turn `f`: at most 1 cm, 0.002 rad of its tightest curvature and a
/// twentieth of its shorter spiral (spirals scaled down to millimetres on short legs are as sharp as that).
fn step_for(f: &Fillet) -> f64 {
    let spiral = [f.transition, f.exit_transition].into_iter().filter(|&l| l > 0.0).fold(f64::INFINITY, f64::min);
    0.01f64.min(0.002 * f.radius).min(spiral / 20.0)
}

/// Walks the turn `f` from the point `(x, y)` with course `psi` by its own tangent and curvature in
/// steps of at most `h_max` (midpoint rule); returns the end point and course, the largest curvature step
/// between samples (including from `prev` to the first sample), the last curvature, and the largest
/// `|y_e|` on the way.
fn walk(f: &Fillet, start: (f64, f64, f64), prev: f64, h_max: f64) -> ((f64, f64, f64), f64, f64, f64) {
    let (mut x, mut y, mut psi) = start;
    let n = (f.arc_length() / h_max).ceil().max(1.0);
    let h = f.arc_length() / n;
    let (mut last, mut jump, mut off) = (prev, 0.0f64, 0.0f64);
    for _ in 0..n as usize {
        let a = f.locate(x, y, 0.0, 0.0);
        jump = jump.max((a.curvature - last).abs());
        off = off.max(a.y_e.abs());
        last = a.curvature;
        let m = f.locate(x + 0.5 * h * cos(psi), y + 0.5 * h * sin(psi), 0.0, 0.0);
        let mid = psi + 0.5 * h * a.curvature;
        psi += h * m.curvature;
        x += h * cos(mid);
        y += h * sin(mid);
    }
    ((x, y, psi), jump, last, off)
}

proptest! {
    #![proptest_config(common::config(64, "proptest-regressions/prop_turns.txt"))]

    #[test]
    fn a_u_turn_is_flown_without_overlap_or_curvature_steps(
        line in 20.0..200.0_f64,
        connector in 2.0..40.0_f64,
        port in any::<bool>(),
        radius in 2.0..20.0_f64,
        transition in prop_oneof![1 => Just(0.0), 3 => 0.5..20.0_f64],
    ) {
        let side = if port { -1.0 } else { 1.0 };
        let p = Path::new(vec![
            [0.0, 0.0, 5.0],
            [line, 0.0, 5.0],
            [line, side * connector, 5.0],
            [0.0, side * connector, 5.0],
        ])
        .unwrap();
        let a = Fillet::at(&p, 1, radius, transition).unwrap();
        let b = Fillet::at(&p, 2, radius, transition).unwrap();
        let gap = connector - a.exit_tangent_length - b.tangent_length;
        prop_assert!(gap >= -1e-9, "the turns overlap on the connector by {}: {a:?} {b:?}", -gap);
        let h = step_for(&a).min(step_for(&b));
        let ((x, y, psi), jump_a, last, off_a) = walk(&a, (line - a.tangent_length, 0.0, 0.0), 0.0, h);
        // Along the connector between the turns (curvature 0 there), then the second turn.
        let (x, y) = (x + gap.max(0.0) * cos(psi), y + gap.max(0.0) * sin(psi));
        let before_b = if gap > 1e-6 { 0.0 } else { last };
        let ((x, y, psi), jump_b, _, off_b) = walk(&b, (x, y, psi), before_b, h);
        let tol = 1e-4 * (1.0 + a.arc_length() + b.arc_length());
        prop_assert!(off_a.max(off_b) < tol, "off the path by {} while walking it", off_a.max(off_b));
        let end = (line - b.exit_tangent_length, side * connector);
        prop_assert!((x - end.0).hypot(y - end.1) < 10.0 * tol, "ends at ({x}, {y}), not {end:?}");
        prop_assert!(ssa(psi - core::f64::consts::PI).abs() < 1e-3, "course {psi}");
        if transition > 0.0 {
            // The sine ramp's largest curvature rate is twice its mean 1 / (R L), R and L scaled alike.
            let rate = |f: &Fillet| if f.transition.max(f.exit_transition) > 0.0 {
                2.0 / (f.radius * f.transition.max(f.exit_transition))
            } else {
                0.0
            };
            let bound = 1.05 * h * rate(&a).max(rate(&b)) + 1e-6;
            prop_assert!(jump_a.max(jump_b) <= bound, "the curvature steps by {} (bound {bound}): {a:?} {b:?}", jump_a.max(jump_b));
        }
    }
}

/// `U_d / R` with the default speed, in rad/s (scales the turn's allowed cross-track error).
fn cfg_speed_over_radius(radius: f64) -> f64 {
    GuidanceConfig::default().u_d / radius
}
