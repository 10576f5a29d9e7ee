//! Cost of the tether per plant step: one cable step (`Tether::step` over `dt = 0.05 s`, its sub-steps
//! below the axial stability limit) for the default cable and coarser and finer ones. The whole
//! closed-loop step of Case 1 with the tether is `closed_loop_step/case1_tether` of `benches/sea.rs`.
//!
//! Run with `cargo bench -p blucy-core --bench tether` (add `-- --warm-up-time 1 --measurement-time 3`
//! for a short run).

use std::hint::black_box;

use blucy_core::model::tether::{Tether, TetherParams};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;

fn tether(c: &mut Criterion) {
    let mut group = c.benchmark_group("tether");
    let dt = 0.05;
    for segments in [8, 10, 20, 40] {
        let params = TetherParams { segments, ..TetherParams::default() };
        // A vehicle 60 m out at 5 m, towing the cable at 0.5 m/s across a 0.2 m/s current.
        let (top, bottom0) = (Vector3::zeros(), Vector3::new(60.0, 0.0, 5.0));
        let start = Tether::new(&params, &top, &bottom0).expect("valid cable");
        let (v, current) = (Vector3::new(0.0, 0.5, 0.0), Vector3::new(0.0, 0.2, 0.0));
        let mut cable = start.clone();
        let mut k = 0usize;
        group.bench_function(format!("cable_step_{segments}_segments"), |b| {
            b.iter(|| {
                if k == 2000 {
                    cable.clone_from(&start);
                    k = 0;
                }
                k += 1;
                let bottom = bottom0 + v * (k as f64 * dt);
                cable.step(black_box(dt), &top, &Vector3::zeros(), black_box(&bottom), &v, &current)
            });
        });
    }
    group.finish();
}

criterion_group!(benches, tether);
criterion_main!(benches);
