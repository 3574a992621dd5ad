//! Benchmark group `reference_run`: the paper's 100-s reference run (four followers, the
//! spec's fault schedule, trace and summary recorded) on the generated model, with the
//! reference integrator (RK4, 1 ms), the same with the robots in SIMD lanes, and with
//! Dormand–Prince 5(4) at rtol = 1e-8.
//!
//! After the group, each method's median time per run is printed with its step and
//! evaluation counts and whether the run completed.

#[path = "common/timing.rs"]
mod timing;

use aftc_core::sim::{Integrator, Run, Settings, simulate};
use aftc_core::spec::Spec;
use aftc_verify::models::li2023;
use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use std::time::Duration;

/// Samples per method.
const SAMPLES: usize = 10;

fn reference_run(c: &mut Criterion) {
    let spec = Spec::default_spec().expect("the paper's spec loads");
    let params = spec.param_table(None, &[]).expect("default parameters");
    let mut group = c.benchmark_group("reference_run");
    group
        .sample_size(SAMPLES)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(30));
    let rk4 = Integrator::Rk4 { dt: 1e-3 };
    let methods = [
        ("rk4_1ms", rk4, false),
        ("rk4_1ms_lanes", rk4, true),
        (
            "dopri5_rtol1e-8",
            Integrator::Dopri5 {
                rtol: 1e-8,
                atol: 1e-10,
                h_max: 0.01,
            },
            false,
        ),
    ];
    let mut summary = Vec::new();
    for (name, integrator, lanes) in methods {
        let settings = Settings {
            integrator,
            lanes,
            ..Settings::from_spec(&spec)
        };
        let mut per_run = Vec::new();
        let mut last: Option<Run> = None;
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                timing::time_runs(iters, &mut per_run, || {
                    let run = simulate(
                        &spec,
                        &li2023::Model,
                        &params.values,
                        &settings,
                        &mut |_| {},
                    )
                    .expect("the reference run starts");
                    last = Some(run);
                })
            });
        });
        if let (Some(t), Some(run)) = (timing::sample_median(&per_run, SAMPLES), last) {
            summary.push((name, t, run));
        }
    }
    group.finish();
    let followers = params.values.len();
    eprintln!(
        "\nreference_run: {} s, {followers} followers, medians of {SAMPLES} samples",
        spec.simulation.t_end
    );
    for (name, t, run) in summary {
        let status = match &run.stop {
            None => format!("completed to t = {} s", run.t),
            Some(stop) => format!("STOPPED EARLY: {stop}"),
        };
        eprintln!(
            "{name}: {t:.3} s per run; {} steps, {} rejected, {} evaluations of the closed loop \
             ({:.0} ns each, {:.0} ns per follower); {status}",
            run.steps,
            run.rejected,
            run.evals,
            t / run.evals as f64 * 1e9,
            t / (followers * run.evals) as f64 * 1e9
        );
    }
}

criterion_group!(benches, reference_run);
criterion_main!(benches);
