//! Timing shared by the simulation benchmarks (`reference_run`, `scaling`): the time of
//! every run recorded through criterion's `iter_custom`, and the median of criterion's
//! samples among them, so that a benchmark can print its own summary after its group.

use std::time::{Duration, Instant};

/// Runs `run` `iters` times (one criterion sample, or a warm-up call), appends the time per
/// run [s] to `per_run` and returns the total for criterion.
pub fn time_runs(iters: u64, per_run: &mut Vec<f64>, mut run: impl FnMut()) -> Duration {
    let start = Instant::now();
    for _ in 0..iters {
        run();
    }
    let elapsed = start.elapsed();
    per_run.push(elapsed.as_secs_f64() / iters.max(1) as f64);
    elapsed
}

/// The median time per run [s] of criterion's samples: the last `samples` entries of
/// `per_run` (criterion warms up first, then takes its samples); `None` when nothing ran.
pub fn sample_median(per_run: &[f64], samples: usize) -> Option<f64> {
    let mut v = per_run[per_run.len().saturating_sub(samples)..].to_vec();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    })
}
