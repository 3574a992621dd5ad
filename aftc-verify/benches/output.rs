//! Benchmark group `output`: what `aftc simulate` writes after the paper's reference run:
//! the trace as CSV (every value in its shortest round-trip form), the summary as JSON, and
//! the run's eight figures (SVG and PNG, rendered in parallel).

use aftc_core::sim::Settings;
use aftc_core::spec::{Spec, Study};
use aftc_verify::report::figures::render_figures;
use aftc_verify::simulate::{run_variants, variants};
use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use std::time::Duration;

fn output(c: &mut Criterion) {
    let spec = Spec::default_spec().expect("the paper's spec loads");
    let study = Study::Mode(None);
    let (mode, vs) = variants(&spec, &study, &[]).expect("the default study");
    let settings = Settings::from_spec(&spec);
    let outcomes = run_variants(&spec, mode.as_deref(), &vs, &settings, &|_, _| {}, None)
        .expect("the reference run starts");
    let run = &outcomes[0].run;
    let dir = std::env::temp_dir().join(format!("aftc-bench-output-{}", std::process::id()));
    let mut group = c.benchmark_group("output");
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    group.bench_function("trace_csv", |b| {
        b.iter(|| run.trace.write_csv(&mut std::io::sink()).expect("writes"));
    });
    group.bench_function("summary_json", |b| {
        b.iter(|| serde_json::to_vec_pretty(&outcomes[0].report).expect("serialises"));
    });
    group.bench_function("figures", |b| {
        b.iter(|| render_figures(&spec, &study, &outcomes, &dir).expect("renders"));
    });
    group.finish();
    eprintln!(
        "trace: {} rows × {} columns",
        run.trace.rows(),
        run.trace.columns.len()
    );
    let _ = std::fs::remove_dir_all(dir);
}

criterion_group!(benches, output);
criterion_main!(benches);
