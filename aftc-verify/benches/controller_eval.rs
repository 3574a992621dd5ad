//! Benchmark group `controller_eval`: one evaluation of one follower's controller, the
//! macro-generated `li2023::controller` against the hand-written implementation of the same
//! equations (`common/handwritten.rs`). Both are fed the same inputs (drawn inside the
//! barrier domains, cycling through the four followers) and both deliver the same values:
//! τ_v, τ_ω, the 17 state rates and the 4 performance bounds. The generated code is also
//! timed through the slice interface (`Model::eval`) the simulator drives.

#[path = "common/handwritten.rs"]
mod handwritten;

use aftc_core::rt::{Block, Model};
use aftc_verify::models::li2023;
use criterion::{Criterion, criterion_group, criterion_main};
use handwritten::{Gains, Input, Rng};
use std::hint::black_box;

/// Distinct inputs the benchmarks cycle through.
const INPUTS: usize = 256;

/// `INPUTS` inputs, input `k` for follower `k % 4`.
fn inputs() -> Vec<(usize, Input)> {
    let mut rng = Rng::new(2023);
    (0..INPUTS)
        .map(|k| {
            let f = k % 4;
            (f, Input::sample(&Gains::follower(f + 1), &mut rng))
        })
        .collect()
}

fn controller_eval(c: &mut Criterion) {
    let inputs = inputs();
    let gains: Vec<Gains> = (1..=4).map(Gains::follower).collect();
    let mut group = c.benchmark_group("controller_eval");

    group.bench_function("generated", |b| {
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % INPUTS;
            let (f, i) = black_box(&inputs[k]);
            let o = li2023::controller(
                &li2023::PARAMS[*f],
                &li2023::ControllerIn::new(i.t, i.m, i.x),
            );
            black_box(o.actuators());
            black_box(o.rates());
            black_box([
                o.z_l_bound_lo,
                o.z_l_bound_hi,
                o.z_psi_bound_lo,
                o.z_psi_bound_hi,
            ]);
        });
    });

    group.bench_function("handwritten", |b| {
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % INPUTS;
            let (f, i) = black_box(&inputs[k]);
            let o = handwritten::controller(&gains[*f], i.t, i.m, &i.x);
            black_box(o.tau);
            black_box(o.rates);
            black_box(o.bounds);
        });
    });

    // The simulator's path: parameters and inputs as slices, all 63 outputs written.
    let params: Vec<Vec<f64>> = li2023::PARAMS
        .iter()
        .map(|p| {
            let mut v = vec![0.0; li2023::Params::LEN];
            p.write(&mut v).expect("parameter slice");
            v
        })
        .collect();
    let slices: Vec<(usize, Vec<f64>)> = inputs
        .iter()
        .map(|(f, i)| {
            let mut v = vec![0.0; li2023::ControllerIn::LEN];
            li2023::ControllerIn::new(i.t, i.m, i.x)
                .write(&mut v)
                .expect("input slice");
            (*f, v)
        })
        .collect();
    group.bench_function("generated_model_eval", |b| {
        let mut out = vec![0.0; li2023::ControllerOut::LEN];
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % INPUTS;
            let (f, i) = black_box(&slices[k]);
            li2023::Model
                .eval(Block::Controller, &params[*f], i, &mut out)
                .expect("slice lengths");
            black_box(&out);
        });
    });
    group.finish();
}

criterion_group!(benches, controller_eval);
criterion_main!(benches);
