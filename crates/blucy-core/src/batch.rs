//! Many independent runs in parallel (rayon): the engine of Monte Carlo studies and campaigns.
//!
//! A run is one configuration of the closed loop ([`RunConfig`]): its outcome (status and metrics) depends
//! on that configuration only, so a batch gives the same per-run results whatever the number of threads,
//! the order the runs are scheduled in, or how the runs are split into batches (the campaign engines rely
//! on this to be bit-identical to each other).

use rayon::prelude::*;

use crate::config::RunConfig;
use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::model::VehicleParams;
use crate::sim::{simulate, Simulation, StatusKind};

/// The outcome of one run of a batch.
#[derive(Clone, Debug)]
pub struct BatchRun {
    /// Position of the run's configuration in the batch.
    pub index: usize,
    /// How the run ended.
    pub status: StatusKind,
    /// Its metrics.
    pub metrics: Metrics,
}

/// Maps `run(i)` over `0..count` on a rayon pool of `threads` threads (0 = all cores), calling
/// `progress(done)` as runs finish; once `progress` returns `false` the runs not yet started are skipped
/// (they come back as `None`). The results are in index order.
pub(crate) fn parallel_runs<T: Send>(
    count: usize,
    threads: usize,
    progress: &(dyn Fn(usize) -> bool + Sync),
    run: impl Fn(usize, &dyn Fn() -> bool) -> T + Sync,
) -> Result<Vec<Option<T>>> {
    use core::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let done = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let keep_going = || !stop.load(Ordering::Relaxed);
    let one = |i: usize| -> Option<T> {
        if !keep_going() {
            return None;
        }
        let out = run(i, &keep_going);
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        if !progress(n) {
            stop.store(true, Ordering::Relaxed);
        }
        Some(out)
    };
    if threads == 0 {
        return Ok((0..count).into_par_iter().map(one).collect());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|_| Error::param("threads", "could not start the worker threads"))?;
    Ok(pool.install(|| (0..count).into_par_iter().map(one).collect()))
}

/// Runs every configuration of `configs` on the same mission and vehicle, in parallel.
///
/// Each configuration is validated (with the mission and vehicle) before any run starts, so a bad one is
/// reported with its index and nothing is simulated. `threads = 0` uses all cores. `progress(done)` is
/// called from the workers as runs finish; returning `false` stops the runs not yet started, and the
/// result then holds only the finished ones. Runs come back in index order.
pub fn run_batch(
    waypoints: &[[f64; 3]],
    vehicle: &VehicleParams,
    configs: &[RunConfig],
    threads: usize,
    progress: &(dyn Fn(usize) -> bool + Sync),
) -> Result<Vec<BatchRun>> {
    for (i, cfg) in configs.iter().enumerate() {
        cfg.validate()
            .and_then(|()| Simulation::new(waypoints, vehicle, cfg).map(|_| ()))
            .map_err(|e| Error::Parse { message: format!("configuration {i} of the batch: {e}") })?;
    }
    // Each run keeps only its status and metrics: its log is dropped where the run ends, so a batch's
    // memory does not grow with its size (a Case 2 log is several megabytes).
    let results = parallel_runs(configs.len(), threads, progress, |i, keep_going| {
        configs.get(i).map(|cfg| {
            simulate(waypoints, vehicle, cfg, &mut |_| keep_going()).map(|r| BatchRun {
                index: i,
                status: r.status.kind,
                metrics: r.metrics,
            })
        })
    })?;
    let mut out = Vec::with_capacity(results.len());
    for run in results.into_iter().flatten().flatten() {
        let run = run?;
        if run.status != StatusKind::Interrupted {
            out.push(run);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PAPER_SURVEY;

    fn configs() -> Vec<RunConfig> {
        (0..6)
            .map(|i| {
                let mut c = RunConfig::case2();
                c.sim.seed = 100 + i;
                c.sim.duration = Some(60.0);
                c.scenario.disturbance.phase = 0.3 * i as f64;
                c
            })
            .collect()
    }

    #[test]
    fn a_runs_outcome_depends_on_its_configuration_only() {
        let (wps, v, cfgs) = (&PAPER_SURVEY[..], VehicleParams::blucy_default(), configs());
        let one = run_batch(wps, &v, &cfgs, 1, &|_| true).unwrap();
        let two = run_batch(wps, &v, &cfgs, 2, &|_| true).unwrap();
        // The same configurations in reverse order, in a batch of their own.
        let rev: Vec<RunConfig> = cfgs.iter().rev().cloned().collect();
        let back = run_batch(wps, &v, &rev, 2, &|_| true).unwrap();
        assert_eq!(one.len(), cfgs.len());
        for (i, r) in one.iter().enumerate() {
            assert_eq!(r.index, i);
            let alone = simulate(wps, &v, &cfgs[i], &mut |_| true).unwrap();
            assert_eq!(r.metrics.pairs(), alone.metrics.pairs());
            assert_eq!(r.metrics.pairs(), two[i].metrics.pairs());
            assert_eq!(r.metrics.pairs(), back[cfgs.len() - 1 - i].metrics.pairs());
        }
        // Different seeds and phases give different runs (the batch does not reuse one result).
        assert_ne!(one[0].metrics.pairs(), one[1].metrics.pairs());
    }

    #[test]
    fn a_stopped_batch_returns_only_finished_runs_and_a_bad_configuration_is_named() {
        let (wps, v, cfgs) = (&PAPER_SURVEY[..], VehicleParams::blucy_default(), configs());
        let part = run_batch(wps, &v, &cfgs, 1, &|done| done < 2).unwrap();
        assert!(!part.is_empty() && part.len() < cfgs.len(), "{} runs", part.len());
        let mut bad = configs();
        bad[3].guidance.u_d = -1.0;
        let err = run_batch(wps, &v, &bad, 1, &|_| true).unwrap_err();
        assert!(err.to_string().contains("configuration 3"), "{err}");
    }
}
