//! Benchmark group `controller_eval`: one evaluation of one follower's controller, the
//! macro-generated `li2023::controller` against the hand-written implementation of the same
//! equations (`common/handwritten.rs`). Both are fed the same inputs (drawn inside the
//! barrier domains, cycling through the four followers) and both deliver the same values:
//! τ_v, τ_ω, the 17 state rates and the 4 performance bounds. The generated code is also
//! timed through the slice interface (`Model::eval`, all 63 outputs) the simulator drives.
//!
//! After the criterion group, the three variants are timed once more, interleaved round by
//! round, so that the load of a shared machine falls on all of them alike; the medians and
//! the median of the per-round ratios generated/hand-written are printed.

#[path = "common/handwritten.rs"]
mod handwritten;

use aftc_core::rt::{Block, Model};
use aftc_verify::models::li2023;
use criterion::{Criterion, criterion_group, criterion_main};
use handwritten::{Gains, Input, Rng};
use std::hint::black_box;
use std::time::Instant;

/// Distinct inputs the benchmarks cycle through.
const INPUTS: usize = 256;
/// Rounds of the interleaved comparison.
const ROUNDS: usize = 200;
/// Evaluations per variant and round.
const PER_ROUND: usize = 2048;

/// The inputs, in the forms each variant takes; input `k` is for follower `k % 4`.
struct Fixture {
    inputs: Vec<(usize, Input)>,
    gains: Vec<Gains>,
    /// Parameter slices of the four followers.
    params: Vec<Vec<f64>>,
    /// The inputs as controller-block input slices.
    slices: Vec<Vec<f64>>,
}

impl Fixture {
    fn new() -> Fixture {
        let mut rng = Rng::new(2023);
        let inputs: Vec<(usize, Input)> = (0..INPUTS)
            .map(|k| (k % 4, Input::sample(&Gains::follower(k % 4 + 1), &mut rng)))
            .collect();
        let params = li2023::PARAMS
            .iter()
            .map(|p| {
                let mut v = vec![0.0; li2023::Params::LEN];
                p.write(&mut v).expect("parameter slice");
                v
            })
            .collect();
        let slices = inputs
            .iter()
            .map(|(_, i)| {
                let mut v = vec![0.0; li2023::ControllerIn::LEN];
                li2023::ControllerIn::new(i.t, i.m, i.x)
                    .write(&mut v)
                    .expect("input slice");
                v
            })
            .collect();
        Fixture {
            inputs,
            gains: (1..=4).map(Gains::follower).collect(),
            params,
            slices,
        }
    }

    /// The generated controller on input `k`: τ, rates and bounds.
    #[inline]
    fn generated(&self, k: usize) {
        let (f, i) = black_box(&self.inputs[k]);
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
    }

    /// The hand-written controller on input `k`: τ, rates and bounds.
    #[inline]
    fn handwritten(&self, k: usize) {
        let (f, i) = black_box(&self.inputs[k]);
        let o = handwritten::controller(&self.gains[*f], i.t, i.m, &i.x);
        black_box(o.tau);
        black_box(o.rates);
        black_box(o.bounds);
    }

    /// The generated model's controller block on input `k`, through slices.
    #[inline]
    fn model_eval(&self, k: usize, out: &mut [f64]) {
        let f = black_box(self.inputs[k].0);
        li2023::Model
            .eval(Block::Controller, &self.params[f], &self.slices[k], out)
            .expect("slice lengths");
        black_box(out);
    }
}

/// Median of `v`.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// The interleaved comparison: per-evaluation times [ns] of every round, per variant.
fn interleaved(fx: &Fixture) -> [Vec<f64>; 3] {
    let mut out = vec![0.0; li2023::ControllerOut::LEN];
    let mut times: [Vec<f64>; 3] = Default::default();
    for _ in 0..ROUNDS {
        for (v, t) in times.iter_mut().enumerate() {
            let start = Instant::now();
            for k in 0..PER_ROUND {
                match v {
                    0 => fx.generated(k % INPUTS),
                    1 => fx.handwritten(k % INPUTS),
                    _ => fx.model_eval(k % INPUTS, &mut out),
                }
            }
            t.push(start.elapsed().as_secs_f64() * 1e9 / PER_ROUND as f64);
        }
    }
    times
}

fn controller_eval(c: &mut Criterion) {
    let fx = Fixture::new();
    let mut group = c.benchmark_group("controller_eval");
    group.bench_function("generated", |b| {
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % INPUTS;
            fx.generated(k);
        });
    });
    group.bench_function("handwritten", |b| {
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % INPUTS;
            fx.handwritten(k);
        });
    });
    group.bench_function("generated_model_eval", |b| {
        let mut out = vec![0.0; li2023::ControllerOut::LEN];
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % INPUTS;
            fx.model_eval(k, &mut out);
        });
    });
    group.finish();

    let [generated, hand, model] = interleaved(&fx);
    let ratios: Vec<f64> = generated.iter().zip(&hand).map(|(g, h)| g / h).collect();
    eprintln!(
        "\ncontroller_eval, interleaved ({ROUNDS} rounds of {PER_ROUND} evaluations per variant), \
         median per evaluation: generated {:.1} ns, handwritten {:.1} ns, generated_model_eval \
         {:.1} ns; generated/handwritten = {:.3} (median of per-round ratios)",
        median(generated),
        median(hand),
        median(model),
        median(ratios)
    );
}

criterion_group!(benches, controller_eval);
criterion_main!(benches);
