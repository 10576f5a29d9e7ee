//! Verification of the lumped-mass tether (docs/tether.md): the static shape and end tensions against
//! the analytic elastic catenary, convergence as segments are added, equilibrium of the discrete
//! catenary in the dynamic model, and dissipation (energy never created, drag power never positive).

use blucy_core::model::tether::{body_wrench, Tether, TetherParams};
use nalgebra::{Matrix3, Vector3};

const DOWN: Vector3<f64> = Vector3::new(0.0, 0.0, 1.0);

/// Analytic elastic catenary (docs/tether.md, eq T5) from `a` with the segment force `s0` at the top:
/// the point at unstretched arc length `s` and the cable force `S(s) = s0 - w s k` there.
fn catenary(p: &TetherParams, a: &Vector3<f64>, s0: &Vector3<f64>, s: f64) -> (Vector3<f64>, Vector3<f64>) {
    let w = p.weight_in_water;
    let ea = p.axial_stiffness;
    let hv = Vector3::new(s0.x, s0.y, 0.0);
    let h = hv.norm();
    let u = hv / h;
    let v0 = s0.z;
    let vz = v0 - w * s;
    let horiz = h * s / ea + (h / w) * ((v0 / h).asinh() - (vz / h).asinh());
    let vert = ((h * h + v0 * v0).sqrt() - (h * h + vz * vz).sqrt()) / w + (v0 * s - w * s * s / 2.0) / ea;
    (a + u * horiz + DOWN * vert, s0 - DOWN * (w * s))
}

/// Discrete (lumped-mass) catenary: segment forces `S_j = s0 - j w l0 k`, each segment along its force
/// and stretched by `|S_j| / EA` (the equilibrium of eqs T1-T2 with no current).
fn discrete(p: &TetherParams, a: &Vector3<f64>, s0: &Vector3<f64>) -> Vec<Vector3<f64>> {
    let l0 = p.segment_length();
    let mut nodes = vec![*a];
    for j in 0..p.segments {
        let s = s0 - DOWN * (p.weight_in_water * l0 * j as f64);
        let d = s / s.norm() * l0 * (1.0 + s.norm() / p.axial_stiffness);
        let last = *nodes.last().unwrap();
        nodes.push(last + d);
    }
    nodes
}

/// Newton's method with a finite-difference Jacobian for the top force that puts the end at `b`.
fn shoot(end: impl Fn(&Vector3<f64>) -> Vector3<f64>, b: &Vector3<f64>, guess: Vector3<f64>) -> Vector3<f64> {
    let mut s0 = guess;
    for _ in 0..100 {
        let r = end(&s0) - b;
        if r.norm() < 1e-11 {
            return s0;
        }
        let mut j = Matrix3::zeros();
        for k in 0..3 {
            let mut d = Vector3::zeros();
            d[k] = 1e-7 * s0.norm().max(1e-3);
            j.set_column(k, &((end(&(s0 + d)) - end(&(s0 - d))) / (2.0 * d[k])));
        }
        let step = j.try_inverse().expect("regular Jacobian") * r;
        // Damped so that the horizontal force stays positive.
        let mut lambda = 1.0;
        while (s0 - step * lambda).xy().norm() <= 0.0 || (end(&(s0 - step * lambda)) - b).norm() > r.norm() {
            lambda /= 2.0;
            if lambda < 1e-6 {
                break;
            }
        }
        s0 -= step * lambda;
    }
    panic!("shooting did not converge");
}

fn setup(segments: usize) -> (TetherParams, Vector3<f64>, Vector3<f64>) {
    let p = TetherParams { segments, ..TetherParams::default() };
    (p, Vector3::new(0.0, 0.0, 0.0), Vector3::new(80.0, 20.0, 5.0))
}

fn guess(p: &TetherParams, a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    let u = (b - a).xy().normalize();
    let wl = p.weight_in_water * p.length;
    Vector3::new(u.x * wl / 4.0, u.y * wl / 4.0, wl / 2.0)
}

fn analytic_top_force(p: &TetherParams, a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    shoot(|s0| catenary(p, a, s0, p.length).0, b, guess(p, a, b))
}

fn discrete_nodes(p: &TetherParams, a: &Vector3<f64>, b: &Vector3<f64>) -> Vec<Vector3<f64>> {
    let s0 = shoot(|s0| *discrete(p, a, s0).last().unwrap(), b, guess(p, a, b));
    discrete(p, a, &s0)
}

fn hold(t: &mut Tether, seconds: f64, a: &Vector3<f64>, b: &Vector3<f64>, mut each: impl FnMut(&Tether)) {
    let dt = 0.05;
    for _ in 0..(seconds / dt).round() as usize {
        t.step(dt, a, &Vector3::zeros(), b, &Vector3::zeros(), &Vector3::zeros());
        each(t);
    }
}

#[test]
fn the_discrete_catenary_is_an_equilibrium_of_the_dynamic_model_with_constant_horizontal_tension() {
    let (p, a, b) = setup(20);
    let nodes = discrete_nodes(&p, &a, &b);
    let mut t = Tether::with_nodes(&p, &nodes).unwrap();
    hold(&mut t, 20.0, &a, &b, |_| {});
    let moved = t.nodes().iter().zip(&nodes).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
    assert!(moved < 1e-6, "the equilibrium moved by {moved} m in 20 s");
    // T_h constant along the cable and T_v growing by the weight of each segment (w l0).
    let seg: Vec<_> = (0..p.segments).map(|j| t.segment(j)).collect();
    let th: Vec<f64> = seg.iter().map(|(e, _, tj)| (e.xy() * *tj).norm()).collect();
    for (j, h) in th.iter().enumerate() {
        assert!((h - th[0]).abs() < 1e-6 * th[0], "T_h of segment {j}: {h} vs {}", th[0]);
    }
    let w_l0 = p.weight_in_water * p.segment_length();
    for j in 1..p.segments {
        let dv = seg[j - 1].0.z * seg[j - 1].2 - seg[j].0.z * seg[j].2;
        assert!((dv - w_l0).abs() < 1e-6 * w_l0, "vertical tension step {j}: {dv} vs w l0 = {w_l0}");
    }
}

#[test]
fn the_lumped_model_converges_to_the_analytic_catenary_as_segments_are_added() {
    let mut errors = Vec::new();
    for n in [4, 8, 16, 32, 64] {
        let (p, a, b) = setup(n);
        let s0 = analytic_top_force(&p, &a, &b);
        let nodes = discrete_nodes(&p, &a, &b);
        let t = Tether::with_nodes(&p, &nodes).unwrap();
        let shape = nodes
            .iter()
            .enumerate()
            .map(|(i, x)| (x - catenary(&p, &a, &s0, i as f64 * p.segment_length()).0).norm())
            .fold(0.0, f64::max);
        // End tensions: the force on the vehicle is -S(L), on the surface S(0).
        let (_, s_end) = catenary(&p, &a, &s0, p.length);
        let f_vehicle = t.force_on_vehicle(&Vector3::zeros());
        let f_surface = t.force_on_surface(&Vector3::zeros());
        let tension = ((f_vehicle + s_end).norm() / s_end.norm()).max((f_surface - s0).norm() / s0.norm());
        errors.push((n, shape, tension));
    }
    eprintln!("segments, max shape error [m], relative end-tension error: {errors:?}");
    for w in errors.windows(2) {
        let ((n0, s0, t0), (n1, s1, t1)) = (w[0], w[1]);
        // Second order in l0: halving the segments divides the errors by about four (at least three).
        assert!(s1 < s0 / 3.0, "shape error {n0}: {s0} -> {n1}: {s1}");
        assert!(t1 < t0 / 3.0, "tension error {n0}: {t0} -> {n1}: {t1}");
    }
    let (_, shape, tension) = errors[errors.len() - 1];
    assert!(shape < 0.05 && tension < 1e-3, "64 segments: {shape} m, {tension}");
}

#[test]
fn a_released_cable_settles_on_the_catenary_without_creating_energy() {
    let (p, a, b) = setup(20);
    let mut t = Tether::new(&p, &a, &b).unwrap();
    let mut last = t.energy();
    let e0 = last;
    let mut worst_rise: f64 = 0.0;
    hold(&mut t, 900.0, &a, &b, |t| {
        let e = t.energy();
        worst_rise = worst_rise.max(e - last);
        last = e;
        assert!(t.drag_power(&Vector3::zeros()) <= 0.0);
        assert!(t.material_damping_power() <= 1e-12);
    });
    // Symplectic Euler's energy oscillates by O(h) about its shadow; no step may gain more than a
    // millionth of the energy released.
    assert!(worst_rise < 1e-6 * (e0 - last).abs(), "energy rose by {worst_rise} J in one step");
    assert!(last < e0, "{last} !< {e0}");
    let target = discrete_nodes(&p, &a, &b);
    let off = t.nodes().iter().zip(&target).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
    assert!(off < 0.5, "after 900 s the cable is {off} m from its catenary");
}

#[test]
fn drag_power_is_never_positive_in_a_current_with_a_moving_vessel() {
    let (p, a, b) = setup(16);
    let mut t = Tether::new(&p, &a, &b).unwrap();
    let vc = Vector3::new(0.3, -0.2, 0.05);
    let vessel = Vector3::new(0.5, 0.0, 0.0);
    let dt = 0.05;
    for k in 1..=12_000 {
        let top = a + vessel * (f64::from(k) * dt);
        let f = t.step(dt, &top, &vessel, &b, &Vector3::zeros(), &vc);
        assert!(f.iter().all(|x| x.is_finite()));
        assert!(t.drag_power(&vc) <= 0.0);
    }
    // The vessel ends 220 m from the vehicle, beyond the cable's 150 m: the cable is taut and pulls
    // the vehicle towards the vessel.
    let f = t.force_on_vehicle(&vc);
    let to_vessel = (t.nodes()[0] - b).normalize();
    assert!(f.normalize().dot(&to_vessel) > 0.8, "force {f:?} not towards the vessel {to_vessel:?}");
}

#[test]
fn body_wrench_is_the_force_in_body_axes_and_its_moment() {
    let rot = nalgebra::Rotation3::from_euler_angles(0.1, -0.2, 0.7).into_inner();
    let r = Vector3::new(-0.4, 0.0, -0.2);
    let f = Vector3::new(1.0, -2.0, 3.0);
    let w = body_wrench(&rot, &r, &f);
    let fb = rot.transpose() * f;
    assert!((w.fixed_rows::<3>(0) - fb).norm() < 1e-12);
    assert!((w.fixed_rows::<3>(3) - r.cross(&fb)).norm() < 1e-12);
    // A force through the origin has no moment.
    assert!(body_wrench(&rot, &Vector3::zeros(), &f).fixed_rows::<3>(3).norm() == 0.0);
}

#[test]
fn bad_parameters_are_rejected_by_field_name() {
    let bad = [
        (TetherParams { length: -1.0, ..TetherParams::default() }, "scenario.tether.cable.length"),
        (TetherParams { segments: 1, ..TetherParams::default() }, "scenario.tether.cable.segments"),
        (TetherParams { segments: 65, ..TetherParams::default() }, "scenario.tether.cable.segments"),
        (TetherParams { diameter: f64::NAN, ..TetherParams::default() }, "scenario.tether.cable.diameter"),
        (
            TetherParams { axial_damping_ratio: 1.0, ..TetherParams::default() },
            "scenario.tether.cable.axial_damping_ratio",
        ),
    ];
    for (p, field) in bad {
        let e = Tether::new(&p, &Vector3::zeros(), &Vector3::zeros()).unwrap_err();
        assert_eq!(e.field(), Some(field));
    }
}

#[test]
fn a_new_cable_starts_unstretched_whatever_the_chords_slope() {
    // The "V" start puts each leg at half the length, so no segment is stretched and the cable starts
    // without an elastic jerk on the vehicle, for horizontal, sloped and vertical chords alike.
    let p = TetherParams::default();
    let top = Vector3::zeros();
    for bottom in [
        Vector3::new(60.0, 0.0, 0.0),
        Vector3::new(-0.6, 0.0, -0.35),
        Vector3::new(3.0, 4.0, 40.0),
        Vector3::new(0.0, 0.0, 20.0),
    ] {
        let t = Tether::new(&p, &top, &bottom).unwrap();
        for j in 0..p.segments {
            let (_, len, tension) = t.segment(j);
            assert!(
                (len - p.segment_length()).abs() < 1e-9 && tension < 1e-6,
                "{bottom:?} segment {j}: {len} m, {tension} N"
            );
        }
        assert!((t.nodes()[p.segments] - bottom).norm() < 1e-12);
    }
}

#[test]
fn a_cable_too_stiff_for_the_plant_step_is_refused_by_name() {
    // The sub-step is bounded by the axial mode (h < 0.4 sqrt(m / k)); a plant step that needs more
    // than the cap of sub-steps is refused, not silently integrated unstably.
    let p = TetherParams::default();
    assert!(p.check_step(0.05).is_ok());
    let needed = 0.05 / p.max_substep();
    assert!(needed > 1.0 && needed < 2000.0, "{needed}");
    let stiff = TetherParams { axial_stiffness: p.axial_stiffness * 1e5, ..p };
    let err = stiff.check_step(0.05).unwrap_err().to_string();
    assert!(err.contains("scenario.tether.cable.axial_stiffness"), "{err}");
    // The same cable at a small enough plant step is fine again: the bound is on dt / h, not on k alone.
    assert!(stiff.check_step(0.05 * 1e-3).is_ok());
}
