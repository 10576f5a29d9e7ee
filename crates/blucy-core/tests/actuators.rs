//! Allocator and thruster model together: the rpm the allocator commands, fed to the thruster model at
//! bollard (no inflow), give back the commanded `[X, Z, N]` with no sway force and no pitch moment.

use blucy_core::actuators::allocation::Allocator;
use blucy_core::actuators::thruster::ThrusterSet;
use blucy_core::model::params::VehicleParams;
use nalgebra::{Vector3, Vector6};

#[test]
fn allocated_rpm_reproduce_the_command_through_the_thruster_model() {
    let p = VehicleParams::blucy_default();
    let alloc = Allocator::new(&p).unwrap();
    let set = ThrusterSet::new(&p);
    for cmd in [Vector3::new(20.0, 0.0, 0.0), Vector3::new(12.0, -6.0, 1.0), Vector3::new(-8.0, 10.0, -2.0)] {
        let out = alloc.allocate(&cmd);
        assert_eq!(out.channel_saturated, [false; 3]);
        let w = set.wrench(&out.rpm, &Vector6::zeros());
        for (a, b) in w.thrust.iter().zip(&out.thrust) {
            assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()), "{a} vs {b}");
        }
        // X and Z exactly; N too, because the vertical pair gets equal thrust (counter-rotating: their
        // shaft-torque reactions about z cancel) and surge shaft torques act about x only.
        assert!(
            (w.tau[0] - cmd.x).abs() < 1e-9 && (w.tau[2] - cmd.y).abs() < 1e-9 && (w.tau[5] - cmd.z).abs() < 1e-9,
            "{w:?}"
        );
        assert!(w.tau[1].abs() < 1e-12 && w.tau[4].abs() < 1e-9);
        // Roll: only the surge pair's shaft-torque reactions, which cancel unless they differ in rpm.
        let roll_expected = -(w.torque[0] - w.torque[1]);
        assert!((w.tau[3] - roll_expected).abs() < 1e-12);
    }
}

#[test]
fn saturated_allocation_is_what_the_thrusters_deliver() {
    let p = VehicleParams::blucy_default();
    let alloc = Allocator::new(&p).unwrap();
    let set = ThrusterSet::new(&p);
    let out = alloc.allocate(&Vector3::new(500.0, -300.0, 50.0));
    let w = set.wrench(&out.rpm, &Vector6::zeros());
    assert!((w.tau[0] - out.tau.x).abs() < 1e-9 && (w.tau[2] - out.tau.y).abs() < 1e-9);
    for (th, t) in set.thrusters().iter().zip(&w.thrust) {
        assert!(t.abs() <= th.max_thrust() + 1e-9);
    }
}

#[test]
fn bollard_coefficients_and_thrust_follow_the_ka470_regression() {
    use blucy_core::actuators::ka470::{k_q, k_t};
    let p = VehicleParams::blucy_default();
    let set = ThrusterSet::new(&p);
    for t in set.thrusters() {
        let pd = t.pitch_ratio();
        assert!((t.bollard_kt() - k_t(0.0, pd)).abs() <= 1e-12, "{} vs {}", t.bollard_kt(), k_t(0.0, pd));
        assert!((t.bollard_kq() - k_q(0.0, pd)).abs() <= 1e-12, "{} vs {}", t.bollard_kq(), k_q(0.0, pd));
        // Eq 4 at bollard: T = rho D^4 K_T(0) n |n| and Q = rho D^5 K_Q(0) n |n|, n in rev/s.
        let n = 0.5 * t.max_rpm() / 60.0;
        let (thrust, torque) = t.thrust_torque(0.5 * t.max_rpm(), 0.0);
        let expect = t.rho() * t.diameter().powi(4) * k_t(0.0, pd) * t.thrust_factor() * n * n;
        assert!((thrust - expect).abs() <= 1e-9 * expect, "thrust {thrust} vs {expect}");
        let expect_q = t.rho() * t.diameter().powi(5) * k_q(0.0, pd) * n * n;
        assert!((torque.abs() - expect_q).abs() <= 1e-9 * expect_q, "torque {torque} vs {expect_q}");
    }
}

#[test]
fn a_thruster_at_its_rpm_limit_is_saturated_even_below_its_bollard_thrust() {
    // At speed the inflow lowers K_T(J) (eq 5): a thrust below the bollard limit can need more than the
    // largest rpm, and the allocation must say that thruster is saturated although its thrust is in range.
    let p = VehicleParams::blucy_default();
    let alloc = Allocator::new(&p).unwrap();
    let set = ThrusterSet::new(&p);
    let bollard_x = alloc.allocate(&Vector3::new(1e4, 0.0, 0.0)).tau.x;
    // 1 m/s ahead: the surge thrusters see an advance ratio J = V_a / (n D) > 0.
    let nu = Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let out = alloc.allocate_with_inflow(&Vector3::new(0.98 * bollard_x, 0.0, 0.0), &nu);
    let mut at_rpm_limit_only = 0;
    for (i, th) in set.thrusters().iter().enumerate() {
        let (lo, hi) = th.thrust_limits();
        let at_rpm_limit = out.rpm[i].abs() >= th.max_rpm() * (1.0 - 1e-9);
        if at_rpm_limit {
            assert!(out.saturated[i], "thruster {i} at {} rpm not flagged", out.rpm[i]);
            if out.thrust[i] < 0.99 * hi && out.thrust[i] > 0.99 * lo {
                at_rpm_limit_only += 1;
            }
        }
    }
    assert!(at_rpm_limit_only > 0, "no thruster reached its rpm limit below its thrust limit: {out:?}");
}
