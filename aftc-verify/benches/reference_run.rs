//! Benchmark group `reference_run`: the paper's 100-s reference run (four followers, the
//! spec's fault schedule, trace and summary recorded) on the generated model, with the
//! reference integrator (RK4, 1 ms) and with Dormand–Prince 5(4) at rtol = 1e-8.

use aftc_core::sim::{Integrator, Settings, simulate};
use aftc_core::spec::Spec;
use aftc_verify::models::li2023;
use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

fn reference_run(c: &mut Criterion) {
    let spec = Spec::default_spec().expect("the paper's spec loads");
    let params = spec.param_table(None, &[]).expect("default parameters");
    let mut group = c.benchmark_group("reference_run");
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(30));
    let methods = [
        ("rk4_1ms", Integrator::Rk4 { dt: 1e-3 }),
        (
            "dopri5_rtol1e-8",
            Integrator::Dopri5 {
                rtol: 1e-8,
                atol: 1e-10,
                h_max: 0.01,
            },
        ),
    ];
    for (name, integrator) in methods {
        let settings = Settings {
            integrator,
            ..Settings::from_spec(&spec)
        };
        let run = simulate(
            &spec,
            &li2023::Model,
            &params.values,
            &settings,
            &mut |_| {},
        )
        .expect("the reference run starts");
        match &run.stop {
            None => eprintln!(
                "reference_run/{name}: completed to t = {} s: {} steps, {} rejected, {} evaluations",
                run.t, run.steps, run.rejected, run.evals
            ),
            Some(stop) => eprintln!("reference_run/{name}: STOPPED EARLY: {stop}"),
        }
        group.bench_function(name, |b| {
            b.iter(|| {
                let run = simulate(
                    &spec,
                    &li2023::Model,
                    &params.values,
                    &settings,
                    &mut |_| {},
                )
                .expect("the reference run starts");
                black_box(run.x);
            });
        });
    }
    group.finish();
}

criterion_group!(benches, reference_run);
criterion_main!(benches);
