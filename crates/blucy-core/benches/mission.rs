//! Whole-mission benchmark: `blucy_core::sim::simulate` of Case 1 on the 15-waypoint survey of
//! docs/scenarios.md at a 0.05 s step, end to end (set-up, every step, the full log and the metrics).
//!
//! Run with `cargo bench -p blucy-core --bench mission` (add `-- --warm-up-time 1 --measurement-time 3` for
//! a short run). Floor on the 2-core CI machine: <= 40 ms per mission. `mission/case1_log_thread` is the
//! same mission with the log's share of the work on a second thread (`Simulation::run_with_log_thread`).

mod common;

use std::hint::black_box;

use blucy_core::config::RunConfig;
use blucy_core::model::VehicleParams;
use blucy_core::sim::{simulate, simulate_with_log_thread, StatusKind};
use criterion::{criterion_group, criterion_main, Criterion};

use common::SURVEY;

/// The Python extension's allocator (blucy-py): it keeps the memory of a freed log for the next run. With
/// glibc's allocator every run of this benchmark gave its ~15 MB of log columns back to the system and
/// faulted them in again (about 3 400 page faults per mission, a third or more of its time), which neither
/// `blucy.simulate` nor a plain loop of runs pays.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn mission(c: &mut Criterion) {
    let vehicle = VehicleParams::blucy_default();
    let config = RunConfig::case1();
    // Check once, outside the timing, that the benchmark measures a completed mission.
    let r = simulate(&SURVEY, &vehicle, &config, &mut |_| true).expect("Case 1 is valid");
    assert_eq!(r.status.kind, StatusKind::Completed, "{:?}", r.status);
    println!("mission/case1: {} plant steps, {:.1} s simulated", r.status.step, r.status.time);

    let mut group = c.benchmark_group("mission");
    // A mission takes tens of milliseconds: ten samples are plenty and keep the run short.
    group.sample_size(10);
    group.bench_function("case1", |b| {
        b.iter(|| {
            let r = simulate(black_box(&SURVEY), black_box(&vehicle), black_box(&config), &mut |_| true);
            black_box(r.map(|r| r.status.step))
        });
    });
    // The same with the log's share on a second thread (`blucy.simulate`'s single run).
    group.bench_function("case1_log_thread", |b| {
        b.iter(|| {
            let r =
                simulate_with_log_thread(black_box(&SURVEY), black_box(&vehicle), black_box(&config), &mut |_| true);
            black_box(r.map(|r| r.status.step))
        });
    });
    group.finish();
}

criterion_group!(benches, mission);
criterion_main!(benches);
