//! Benchmark group `verify`: `aftc verify` on the paper's spec, per claim and in total
//! (default settings; claims run in parallel in the total).

use aftc_core::spec::Spec;
use aftc_verify::claim::Settings;
use aftc_verify::verify::{verify_claim, verify_spec};
use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use std::time::Duration;

fn verify(c: &mut Criterion) {
    let spec = Spec::default_spec().expect("the paper's spec loads");
    let s = Settings::default();
    let mut group = c.benchmark_group("verify");
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1));
    group.bench_function("total", |b| {
        b.iter(|| verify_spec(&spec, None, &s, &|_| {}))
    });
    for (k, claim) in spec.claims.iter().enumerate() {
        let id = BenchmarkId::new(
            format!("({})", claim.eq.as_deref().unwrap_or("")),
            format!("{k}_{}", claim.name.replace(' ', "_")),
        );
        group.bench_function(id, |b| b.iter(|| verify_claim(&spec, k, &s)));
    }
    group.finish();
}

criterion_group!(benches, verify);
criterion_main!(benches);
