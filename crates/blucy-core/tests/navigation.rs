//! Verification of the sensor models and the navigation filter (docs/navigation.md):
//!
//! * consistency over seeded Monte Carlo runs on the survey flown by the closed loop: the normalised
//!   estimation error squared (NEES) of position, velocity and attitude, averaged over the runs at each
//!   sampled time, inside its two-sided 95 % chi-square interval at most times, and the normalised
//!   innovation squared (NIS) of every sensor with the mean its degrees of freedom give (chi-square
//!   interval of the pooled innovations);
//! * bounded error with heavy DVL and USBL dropouts;
//! * position error growth between fixes as the DVL's error model predicts: a scale-factor error `s`
//!   alone gives an along-track error of `s` times the distance flown; white DVL noise alone an error
//!   growing as the square root of time, of the size the filter's covariance says;
//! * frozen sensors detected and reported (and not trusted).
//!
//! The truth is the survey flown by the closed loop on the true state (ideal navigation), recorded once;
//! the sensors and the filter run on it open-loop, each Monte Carlo run with its own seed.

use blucy_core::config::{RunConfig, PAPER_SURVEY};
use blucy_core::math::ssa;
use blucy_core::model::kinematics::rotation;
use blucy_core::model::VehicleParams;
use blucy_core::navigation::{NavConfig, NavFilter, NavOutput, SimulatedNavigation};
use blucy_core::sensors::{SensorSuite, Sensors, SensorsConfig, SuiteKind, Truth};
use blucy_core::sim::Simulation;
use nalgebra::{SMatrix, SVector, Vector3, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The true states of the survey flown for `duration` s (Case 1, ideal navigation), one per plant step.
fn truth(duration: f64, seabed_depth: f64) -> Vec<Truth> {
    let vehicle = VehicleParams::blucy_default();
    let mut config = RunConfig::case1();
    config.sim.duration = Some(duration);
    let mut sim = Simulation::new(&PAPER_SURVEY, &vehicle, &config).expect("valid");
    let dt = config.sim.dt;
    let ratio = config.sim.control_ratio();
    let n = (duration / dt).round() as usize;
    let mut out = Vec::with_capacity(n + 1);
    let v_ned = |s: &Simulation| {
        let e = s.eta();
        let nu = s.nu();
        rotation(e.w, e.a, e.b) * Vector3::new(nu.x, nu.y, nu.z)
    };
    out.push(Truth {
        t: 0.0,
        dt: 0.0,
        eta: sim.eta(),
        nu: sim.nu(),
        accel_ned: Vector3::zeros(),
        seabed_depth,
        gravity: vehicle.gravity,
    });
    sim.control_update();
    for k in 1..=n {
        let v0 = v_ned(&sim);
        sim.plant_step();
        let v1 = v_ned(&sim);
        out.push(Truth {
            t: sim.t,
            dt,
            eta: sim.eta(),
            nu: sim.nu(),
            accel_ned: (v1 - v0) / dt,
            seabed_depth,
            gravity: vehicle.gravity,
        });
        if k % ratio == 0 {
            sim.control_update();
        }
    }
    out
}

/// One run of the sensors and the filter on `truth`, the filter started from the truth plus an error
/// drawn from its initial covariance. Calls `each(truth, sensors, output, filter)` after every step.
fn fly(
    truth: &[Truth],
    suite: &SensorSuite,
    nav: &NavConfig,
    seed: u64,
    mut each: impl FnMut(&Truth, &Sensors, &NavOutput, &NavFilter),
) {
    let t0 = truth.first().expect("truth");
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x1234_5678);
    let mut draw = |s: f64| s * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng);
    let mut eta0 = t0.eta;
    for i in 0..3 {
        eta0[i] += draw(nav.initial_position_sigma);
        eta0[i + 3] += draw(nav.initial_attitude_sigma);
    }
    let mut nu0 = t0.nu;
    // The velocity error is drawn in NED, as the filter's covariance is.
    let r0 = rotation(t0.eta.w, t0.eta.a, t0.eta.b);
    let dv = Vector3::new(
        draw(nav.initial_velocity_sigma),
        draw(nav.initial_velocity_sigma),
        draw(nav.initial_velocity_sigma),
    );
    let dvb = r0.transpose() * dv;
    nu0[0] += dvb.x;
    nu0[1] += dvb.y;
    nu0[2] += dvb.z;
    let mut sensors = Sensors::new(suite, seed, 0.0).expect("valid suite");
    let mut filter = NavFilter::new(suite, nav, 0.0, &eta0, &nu0, t0.gravity).expect("valid filter");
    for tr in &truth[1..] {
        let readings = sensors.sample(tr);
        let out = filter.update(&readings);
        each(tr, &sensors, &out, &filter);
    }
}

/// The error of the INS part of the state `[dp, dv, db_acc, dTheta, db_ars]` (true minus estimated).
fn core_error(tr: &Truth, sensors: &Sensors, filter: &NavFilter) -> SVector<f64, 15> {
    let x = filter.state();
    let r = rotation(tr.eta.w, tr.eta.a, tr.eta.b);
    let v = r * Vector3::new(tr.nu.x, tr.nu.y, tr.nu.z);
    let mut e = SVector::<f64, 15>::zeros();
    e.fixed_rows_mut::<3>(0).copy_from(&(Vector3::new(tr.eta.x, tr.eta.y, tr.eta.z) - x.position));
    e.fixed_rows_mut::<3>(3).copy_from(&(v - x.velocity));
    e.fixed_rows_mut::<3>(6).copy_from(&(sensors.ahrs.accel_bias() - x.accel_bias));
    let dth = Vector3::new(tr.eta.w, tr.eta.a, tr.eta.b) - x.attitude;
    e.fixed_rows_mut::<3>(9).copy_from(&dth.map(ssa));
    e.fixed_rows_mut::<3>(12).copy_from(&(sensors.ahrs.gyro_bias() - x.gyro_bias));
    e
}

/// NEES of the error blocks `blocks` (offsets of 3-vectors in the core error state).
fn nees(e: &SVector<f64, 15>, p: &SMatrix<f64, 15, 15>, blocks: &[usize]) -> f64 {
    let n = 3 * blocks.len();
    let mut es = nalgebra::DVector::<f64>::zeros(n);
    let mut ps = nalgebra::DMatrix::<f64>::zeros(n, n);
    for (i, &bi) in blocks.iter().enumerate() {
        for a in 0..3 {
            es[3 * i + a] = e[bi + a];
            for (j, &bj) in blocks.iter().enumerate() {
                for b in 0..3 {
                    ps[(3 * i + a, 3 * j + b)] = p[(bi + a, bj + b)];
                }
            }
        }
    }
    let inv = ps.try_inverse().expect("covariance invertible");
    (es.transpose() * inv * es)[(0, 0)]
}

/// Chi-square quantile of probability `p` for `k` degrees of freedom (Wilson–Hilferty, accurate to a
/// fraction of a per cent for `k >= 10`).
fn chi2_quantile(p: f64, k: f64) -> f64 {
    let z = normal_quantile(p);
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

fn normal_quantile(p: f64) -> f64 {
    let cdf = |x: f64| 0.5 * (1.0 + erf(x / std::f64::consts::SQRT_2));
    let (mut lo, mut hi) = (-10.0, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// erf by its series / continued fraction (Abramowitz & Stegun 7.1.26 is too coarse for quantiles).
fn erf(x: f64) -> f64 {
    if x.abs() > 6.0 {
        return x.signum();
    }
    // Series: erf x = 2/sqrt(pi) sum (-1)^n x^(2n+1) / (n! (2n+1)).
    let mut sum: f64 = 0.0;
    let mut term = x;
    let mut n: f64 = 0.0;
    while term.abs() > 1e-17 * sum.abs().max(1e-300) || n < 3.0 {
        sum += term / (2.0 * n + 1.0);
        n += 1.0;
        term *= -x * x / n;
        if n > 400.0 {
            break;
        }
    }
    2.0 / std::f64::consts::PI.sqrt() * sum
}

#[test]
fn chi2_quantiles_match_tables() {
    // Tables: chi2_0.975(30) = 46.979, chi2_0.025(30) = 16.791, chi2_0.95(100) = 124.342.
    assert!((chi2_quantile(0.975, 30.0) - 46.979).abs() < 0.05);
    assert!((chi2_quantile(0.025, 30.0) - 16.791).abs() < 0.05);
    assert!((chi2_quantile(0.95, 100.0) - 124.342).abs() < 0.05);
}

const RUNS: u64 = 24;

#[test]
fn nees_and_nis_inside_chi_square_bounds() {
    let truth = truth(400.0, 30.0);
    let suite = SensorSuite::typical().without_unmodelled_errors();
    let nav = NavConfig::default();
    let sample_every = 100; // plant steps (5 s)
    let n_samples = truth.len() / sample_every;
    let blocks: &[usize] = &[0, 3, 9];
    let mut nees_sum = vec![0.0; n_samples + 1];
    let mut nis = [(0.0, 0usize, 3.0), (0.0, 0, 3.0), (0.0, 0, 1.0), (0.0, 0, 3.0), (0.0, 0, 2.0)];
    for seed in 0..RUNS {
        let mut k = 0usize;
        fly(&truth, &suite, &nav, 100 + seed, |tr, sensors, out, filter| {
            k += 1;
            if k % sample_every == 0 {
                let e = core_error(tr, sensors, filter);
                nees_sum[k / sample_every] += nees(&e, &filter.core_covariance(), blocks);
            }
            for (slot, v) in nis.iter_mut().zip([out.nis.ahrs, out.nis.dvl, out.nis.depth, out.nis.usbl, out.nis.gnss])
            {
                if let Some(v) = v {
                    slot.0 += v;
                    slot.1 += 1;
                }
            }
        });
    }
    let dof = 3.0 * blocks.len() as f64;
    let n = RUNS as f64;
    let (lo, hi) = (chi2_quantile(0.025, n * dof) / n, chi2_quantile(0.975, n * dof) / n);
    let means: Vec<f64> = nees_sum.iter().skip(1).map(|s| s / n).collect();
    let inside = means.iter().filter(|&&m| m >= lo && m <= hi).count();
    let overall = means.iter().sum::<f64>() / means.len() as f64;
    println!(
        "NEES (position, velocity, attitude; {dof} dof, {RUNS} runs): 95 % interval [{lo:.2}, {hi:.2}], inside at \
         {inside}/{} times, mean {overall:.2}",
        means.len()
    );
    // The sampled times are correlated, so a few outside the 95 % interval are expected; a filter whose
    // covariance is too small or too large by a quarter falls outside at most of them.
    assert!(inside as f64 >= 0.85 * means.len() as f64, "NEES inside its interval at {inside}/{} times", means.len());
    assert!((overall / dof - 1.0).abs() < 0.1, "mean NEES {overall:.2} for {dof} degrees of freedom");
    for (name, (s, c, m)) in ["ahrs", "dvl", "depth", "usbl", "gnss"].iter().zip(nis) {
        let cn = c as f64;
        // Innovations of a consistent filter are white: the pooled sum is chi-square with c * m dof.
        let (l, h) = (chi2_quantile(0.0005, cn * m) / cn, chi2_quantile(0.9995, cn * m) / cn);
        let mean = s / cn;
        println!("NIS {name}: {c} innovations, mean {mean:.3} ({m} dof), 99.9 % interval [{l:.3}, {h:.3}]");
        assert!(c >= 20, "{name}: only {c} innovations");
        assert!(mean >= l && mean <= h, "NIS {name}: mean {mean:.3} outside [{l:.3}, {h:.3}]");
    }
}

/// Largest and RMS horizontal position error after `after` s, and the largest ratio of the error to
/// the filter's own 1-sigma.
fn horizontal_errors(truth: &[Truth], suite: &SensorSuite, seed: u64, after: f64) -> (f64, f64, f64, NavOutput) {
    let (mut max, mut sum, mut n, mut ratio) = (0.0f64, 0.0, 0.0, 0.0f64);
    let mut last = None;
    fly(truth, suite, &NavConfig::default(), seed, |tr, _s, out, _f| {
        if tr.t >= after {
            let e = ((tr.eta.x - out.eta.x).powi(2) + (tr.eta.y - out.eta.y).powi(2)).sqrt();
            let sigma = (out.position_sigma.x.powi(2) + out.position_sigma.y.powi(2)).sqrt();
            max = max.max(e);
            ratio = ratio.max(e / sigma);
            sum += e * e;
            n += 1.0;
        }
        last = Some(*out);
    });
    (max, (sum / n).sqrt(), ratio, last.expect("steps"))
}

#[test]
fn error_stays_bounded_with_dropouts() {
    let truth = truth(500.0, 30.0);
    let mut suite = SensorSuite::typical();
    suite.dvl.dropout_probability = 0.3;
    suite.usbl.dropout_probability = 0.5;
    let (max, rms, ratio, last) = horizontal_errors(&truth, &suite, 7, 20.0);
    println!(
        "dropouts (DVL 30 %, USBL 50 %): horizontal error max {max:.3} m, RMS {rms:.3} m, max error/sigma {ratio:.2}"
    );
    assert!(last.status.dvl.accepted > 1000 && last.status.usbl.accepted > 100, "{:?}", last.status);
    assert!(max < 2.0 && rms < 0.8, "horizontal error max {max:.3} m, RMS {rms:.3} m");
    assert!(ratio < 5.0, "error reached {ratio:.2} of the filter's sigma");

    // Out of the DVL's range (seabed 120 m below): no bottom lock at all, the fixes alone bound the error.
    let deep = truth_with_seabed(&truth, 120.0);
    let (max_deep, rms_deep, ratio_deep, last_deep) = horizontal_errors(&deep, &SensorSuite::typical(), 7, 20.0);
    println!(
        "no bottom lock: horizontal error max {max_deep:.3} m, RMS {rms_deep:.3} m, max error/sigma {ratio_deep:.2}"
    );
    assert_eq!(last_deep.status.dvl.accepted, 0);
    assert!(max_deep < 4.0 && ratio_deep < 5.0, "max {max_deep:.3} m, ratio {ratio_deep:.2}");
    assert!(rms_deep > rms, "without the DVL the error must be larger ({rms_deep:.3} against {rms:.3} m)");
}

fn truth_with_seabed(truth: &[Truth], depth: f64) -> Vec<Truth> {
    truth.iter().map(|t| Truth { seabed_depth: depth, ..*t }).collect()
}

/// A suite without fixes after the start (GNSS off, USBL off): dead reckoning on the DVL and the AHRS.
fn dead_reckoning(mut suite: SensorSuite) -> SensorSuite {
    suite.usbl.enabled = false;
    suite.gnss.enabled = false;
    suite
}

#[test]
fn a_dvl_scale_factor_error_gives_that_fraction_of_the_distance_flown() {
    let truth = truth(300.0, 30.0);
    let mut suite = dead_reckoning(SensorSuite::typical().without_unmodelled_errors());
    // The DVL's scale factor dominates its error: 1 % drawn per run, white noise negligible.
    suite.dvl.scale_error = 0.01;
    suite.dvl.noise = 1e-4;
    suite.dvl.noise_fraction = 0.0;
    suite.dvl.dropout_probability = 0.0;
    let nav = NavConfig { initial_position_sigma: 0.01, ..NavConfig::default() };
    let start = truth[0].eta;
    // Three seeds whose drawn scale error is large enough to dominate the heading's share (about 0.1 %).
    let seeds: Vec<u64> = (0..100)
        .filter(|&seed| Sensors::new(&suite, seed, 0.0).expect("valid").dvl.scale_error().abs() > 0.008)
        .take(3)
        .collect();
    assert_eq!(seeds.len(), 3);
    for seed in seeds {
        let mut worst = 0.0f64;
        let mut s_drawn = 0.0;
        fly(&truth, &suite, &nav, seed, |tr, sensors, out, _f| {
            s_drawn = sensors.dvl.scale_error();
            let d = Vector3::new(tr.eta.x - start.x, tr.eta.y - start.y, 0.0);
            if tr.t > 60.0 && d.norm() > 20.0 {
                // Velocity over ground measured (1 + s) too large: the position estimate runs ahead by
                // s times the displacement.
                let e = Vector3::new(out.eta.x - tr.eta.x, out.eta.y - tr.eta.y, 0.0);
                let predicted = d * s_drawn;
                worst = worst.max((e - predicted).norm() / predicted.norm());
            }
        });
        println!("seed {seed}: scale error {s_drawn:+.4}, worst relative departure from s * displacement {worst:.3}");
        assert!(worst < 0.25, "seed {seed}: the position error departs from s * displacement by {worst:.3}");
    }
}

#[test]
fn dead_reckoning_error_grows_as_the_filter_predicts() {
    let truth = truth(400.0, 30.0);
    let suite = dead_reckoning(SensorSuite::typical().without_unmodelled_errors());
    // A surveyed launch point, so that the growth is not hidden under the initial uncertainty.
    let nav = NavConfig { initial_position_sigma: 0.01, ..NavConfig::default() };
    let times = [100.0, 200.0, 400.0];
    let mut sq = [0.0; 3];
    let mut var = [0.0; 3];
    for seed in 0..RUNS {
        fly(&truth, &suite, &nav, 300 + seed, |tr, _s, out, _f| {
            for (i, &t) in times.iter().enumerate() {
                if (tr.t - t).abs() < 1e-6 {
                    sq[i] += (tr.eta.x - out.eta.x).powi(2) + (tr.eta.y - out.eta.y).powi(2);
                    var[i] += out.position_sigma.x.powi(2) + out.position_sigma.y.powi(2);
                }
            }
        });
    }
    let n = RUNS as f64;
    let rms: Vec<f64> = sq.iter().map(|s| (s / n).sqrt()).collect();
    let sigma: Vec<f64> = var.iter().map(|s| (s / n).sqrt()).collect();
    // The DVL alone (white noise at 5 Hz, sigma_v per axis at the survey speed) would give a random walk
    // of sqrt(2 sigma_v^2 t / f) horizontally; the heading error adds to it.
    let sigma_v = suite.dvl.sigma(0.5);
    let dvl_only: Vec<f64> = times.iter().map(|t| (2.0 * sigma_v * sigma_v * t / suite.dvl.rate).sqrt()).collect();
    println!("dead reckoning: RMS horizontal error {rms:?} m at {times:?} s; filter sigma {sigma:?}; DVL-only random walk {dvl_only:?}");
    for i in 0..3 {
        let r = rms[i] / sigma[i];
        assert!((0.7..1.4).contains(&r), "at {} s the error is {r:.2} times the filter's sigma", times[i]);
        assert!(rms[i] >= 0.8 * dvl_only[i], "at {} s the error is below the DVL's own random walk", times[i]);
    }
    assert!(rms[2] > 1.5 * rms[0], "the error must grow between fixes: {rms:?}");
}

#[test]
fn a_frozen_dvl_is_detected_reported_and_not_trusted() {
    let truth = truth(300.0, 30.0);
    let freeze_at = 150.0;
    let mut suite = SensorSuite::typical();
    suite.dvl.freeze_at = Some(freeze_at);
    let mut worst_p = 0.0f64;
    let mut detection = None;
    let mut last = None;
    fly(&truth, &suite, &NavConfig::default(), 5, |tr, _s, out, _f| {
        if tr.t > freeze_at {
            worst_p = worst_p.max(((tr.eta.x - out.eta.x).powi(2) + (tr.eta.y - out.eta.y).powi(2)).sqrt());
        }
        if out.status.dvl.frozen_since.is_some() && detection.is_none() {
            detection = Some((tr.t, out.status.dvl.accepted));
        }
        last = Some(*out);
    });
    let (detected_t, accepted) = detection.expect("the frozen DVL must be reported");
    let last = last.expect("steps");
    let since = last.status.dvl.frozen_since.expect("still frozen at the end");
    println!(
        "frozen DVL at {freeze_at} s: reported at {detected_t:.2} s (frozen since {since:.2} s); worst horizontal \
         error afterwards {worst_p:.3} m"
    );
    assert!(since >= freeze_at && since < freeze_at + 0.5, "frozen since {since}");
    // Five identical pings at 5 Hz, plus the telemetry latency.
    assert!(detected_t < freeze_at + 1.5, "detected at {detected_t}");
    assert_eq!(last.status.dvl.accepted, accepted, "no frozen reading may be fused after the detection");
    assert!(last.status.any_frozen());
    // Without the DVL, the INS between USBL fixes carries the estimate.
    assert!(worst_p < 3.0, "horizontal error {worst_p:.3} m after the freeze");
}

#[test]
fn frozen_pressure_and_usbl_are_reported() {
    let truth = truth(200.0, 30.0);
    let mut suite = SensorSuite::typical();
    suite.pressure.freeze_at = Some(100.0);
    suite.usbl.freeze_at = Some(120.0);
    let mut last = None;
    fly(&truth, &suite, &NavConfig::default(), 9, |_tr, _s, out, _f| last = Some(*out));
    let status = last.expect("steps").status;
    let depth_since = status.depth.frozen_since.expect("frozen pressure reported");
    let usbl_since = status.usbl.frozen_since.expect("frozen USBL reported");
    assert!((100.0..100.5).contains(&depth_since), "pressure frozen since {depth_since}");
    // USBL fixes arrive at 1 Hz, some are lost: the first repeated fix is at or after the freeze.
    assert!((120.0..130.0).contains(&usbl_since), "USBL frozen since {usbl_since}");
    assert!(status.ahrs.frozen_since.is_none() && status.dvl.frozen_since.is_none());
}

#[test]
fn sensors_are_seeded_and_deterministic() {
    let truth = truth(30.0, 30.0);
    let suite = SensorSuite::typical();
    let collect = |seed| {
        let mut out = Vec::new();
        fly(&truth, &suite, &NavConfig::default(), seed, |_t, _s, o, _f| out.push(o.eta));
        out
    };
    assert_eq!(collect(4), collect(4));
    assert_ne!(collect(4), collect(5));
}

/// The survey flown by the closed loop on the navigation filter's estimate.
#[test]
fn the_closed_loop_flies_the_survey_on_its_estimate() {
    let vehicle = VehicleParams::blucy_default();
    let mut config = RunConfig::case1();
    config.scenario.sensors = SensorsConfig::typical();
    let res = blucy_core::sim::simulate(&PAPER_SURVEY, &vehicle, &config, &mut |_| true).expect("valid");
    let m = &res.metrics;
    println!(
        "Case 1 on typical sensors: {:?}, xte RMS straight {:.3} m, nav position RMS {:.3} m, velocity RMS {:.4} m/s, \
         heading RMS {:.3} deg, rpm chatter {:.2}",
        res.status.kind,
        m.xte_rms_straight,
        m.nav_position_rms,
        m.nav_velocity_rms,
        m.nav_heading_rms_deg,
        m.rpm_chatter
    );
    assert_eq!(res.status.kind, blucy_core::sim::StatusKind::Completed);
    // The metrics are measured on the truth; the navigation errors are those of the filter's estimate.
    assert!(m.nav_position_rms > 0.0 && m.nav_position_rms < 0.3, "{}", m.nav_position_rms);
    assert!(m.nav_velocity_rms > 0.0 && m.nav_velocity_rms < 0.01, "{}", m.nav_velocity_rms);
    assert!(m.xte_rms_straight < 0.1, "{}", m.xte_rms_straight);
    assert_ne!(res.log.eta_nav, res.log.eta);
    // The same run with ideal navigation: the estimate is the truth, the navigation errors are zero.
    let ideal = blucy_core::sim::simulate(&PAPER_SURVEY, &vehicle, &RunConfig::case1(), &mut |_| true).expect("valid");
    assert!(ideal.log.nav_is_truth && ideal.log.eta_nav.is_empty() && !res.log.nav_is_truth);
    assert_eq!(ideal.log.column("eta_nav"), ideal.log.column("eta"));
    assert_eq!(ideal.log.column("nu_nav"), ideal.log.column("nu"));
    assert_eq!(ideal.metrics.nav_position_rms, 0.0);
    assert!(ideal.metrics.rpm_chatter < m.rpm_chatter, "noise must show in the commands");
}

#[test]
fn sensors_configuration_from_toml() {
    let c = RunConfig::from_toml_str(
        "[scenario.sensors]\nsuite = \"typical\"\nlatency = 0.1\n[scenario.sensors.dvl]\nrate = 2.0\n",
    )
    .expect("valid");
    assert_eq!(c.scenario.sensors.suite, SuiteKind::Typical);
    assert_eq!(c.scenario.sensors.dvl.rate, 2.0);
    assert_eq!(c.scenario.sensors.latency_steps(c.sim.dt), 2);
    assert_eq!(c.scenario.sensors.ahrs, SensorSuite::typical().ahrs, "the other tables keep their defaults");
    // Written back, it reads the same.
    assert_eq!(RunConfig::from_toml_str(&c.to_toml_string()).expect("round trip"), c);
    // The default is today's behaviour: the controller is fed the truth.
    assert_eq!(RunConfig::case1().scenario.sensors.suite, SuiteKind::Ideal);
    assert_eq!(RunConfig::case2().scenario.sensors.suite, SuiteKind::Ideal);
    // At sea the autopilot flies on its sensors.
    assert_eq!(RunConfig::case3().scenario.sensors.suite, SuiteKind::Typical);
    for (text, field) in [
        ("[scenario.sensors]\nlatency = 10.0\n", "scenario.sensors.latency"),
        ("[scenario.sensors.dvl]\nrate = 0.0\n", "scenario.sensors.dvl.rate"),
        ("[scenario.sensors.usbl]\nlatency = 5.0\n", "scenario.sensors.usbl.latency"),
        ("[scenario.sensors.filter]\nfreeze_repeats = 1\n", "scenario.sensors.filter.freeze_repeats"),
    ] {
        let err = RunConfig::from_toml_str(text).expect_err(text);
        assert_eq!(err.field(), Some(field), "{text}: {err}");
    }
    let err = RunConfig::from_toml_str("[scenario.sensors]\nsuite = \"perfect\"\n").expect_err("unknown suite");
    assert!(err.to_string().contains("ideal") && err.to_string().contains("line"), "{err}");
}

/// One step of the controller's input: `(eta_hat, nu_hat)` as received, and the filter's own `nu_hat`.
type Step = ((Vector6<f64>, Vector6<f64>), Vector6<f64>);

/// What the controller receives: the estimate `latency` steps old, and with the optional low-pass on
/// `nu_hat`, smoother from step to step.
#[test]
fn the_controller_gets_the_estimate_late_and_optionally_smoothed() {
    let truth = truth(60.0, 30.0);
    let suite = SensorSuite::typical();
    let fly_nav = |latency: usize, smoothing: f64| {
        let t0 = &truth[0];
        let mut nav =
            SimulatedNavigation::new(&suite, &NavConfig::default(), latency, smoothing, 1, &t0.eta, &t0.nu, t0.gravity)
                .expect("valid");
        let mut out = Vec::new();
        for tr in &truth[1..] {
            nav.step(tr.t, tr.dt, &tr.eta, &tr.nu);
            out.push((nav.estimate(), nav.output().nu));
        }
        out
    };
    let now = fly_nav(0, 0.0);
    let late = fly_nav(4, 0.0);
    for k in 4..now.len() {
        assert_eq!(late[k].0, now[k - 4].0, "step {k}: the estimate four steps old");
    }
    let roughness = |run: &[Step]| run.windows(2).map(|w| (w[1].0 .1 - w[0].0 .1).norm_squared()).sum::<f64>();
    let smoothed = fly_nav(0, (-0.05_f64 / 0.5).exp());
    let (raw, smooth) = (roughness(&now), roughness(&smoothed));
    println!("step-to-step roughness of nu_hat: {raw:.3e} raw, {smooth:.3e} with a 0.5 s low-pass");
    assert!(smooth < 0.5 * raw, "{smooth:.3e} against {raw:.3e}");
    // The filter itself is the same: only what the controller gets is filtered.
    assert!(smoothed.iter().zip(&now).all(|(a, b)| a.1 == b.1));
}

/// A filter that is wrong and sure of itself rejects every DVL reading at the gate; after `gate_recovery`
/// rejections in a row it fuses the next one without the gate and recovers. Without the recovery it stays
/// locked out while the INS drifts (what happened to PID in the sea state, pitching 33° and saturated).
#[test]
fn the_gate_does_not_lock_a_sensor_out() {
    let truth = truth(60.0, 30.0);
    let mut suite = SensorSuite::typical();
    suite.usbl.enabled = false;
    let run = |gate_recovery: u32| {
        let nav = NavConfig { initial_velocity_sigma: 0.005, gate_recovery, ..NavConfig::default() };
        let t0 = &truth[0];
        // 0.3 m/s of surge error, with 5 mm/s of claimed uncertainty.
        let mut nu0 = t0.nu;
        nu0[0] += 0.3;
        let mut sensors = Sensors::new(&suite, 8, 0.0).expect("valid");
        let mut filter = NavFilter::new(&suite, &nav, 0.0, &t0.eta, &nu0, t0.gravity).expect("valid");
        let mut last = None;
        let mut worst_late = 0.0f64;
        for tr in &truth[1..] {
            let out = filter.update(&sensors.sample(tr));
            if tr.t > 10.0 {
                worst_late =
                    worst_late.max((Vector3::new(tr.nu.x, tr.nu.y, tr.nu.z) - out.nu.fixed_rows::<3>(0)).norm());
            }
            last = Some(out);
        }
        (worst_late, last.expect("steps").status.dvl)
    };
    let (with, status) = run(5);
    let (without, locked) = run(0);
    println!(
        "velocity error after 10 s: {with:.4} m/s with the recovery ({} recovered), {without:.4} m/s without",
        status.recovered
    );
    assert!(status.recovered >= 1 && with < 0.02, "{with:.4} m/s, {status:?}");
    // Without it the DVL stays rejected until the INS has drifted far enough for its covariance to let
    // the readings through again.
    assert!(locked.recovered == 0 && locked.rejected >= 50 && without > 10.0 * with, "{without:.4} m/s, {locked:?}");
}
