//! Benchmark group `instructions`: instruction counts under Callgrind (through `gungraun`),
//! which do not move with the load of a shared machine. Needs Valgrind and the runner of
//! the same version as the `gungraun` dev-dependency:
//!
//! ```sh
//! cargo install gungraun-runner --version 0.18.2
//! cargo bench -p aftc-verify --bench instructions
//! ```
//!
//! The inputs are made (and dropped) outside the counted function.
//!
//! - `kernel`: 100 evaluations of one follower's closed-loop rates (measure, controller,
//!   faults, plant) through the simulator's interface (`Model::robot`, rates-only kernel),
//!   at states of the reference run; `blocks`: the same 100 evaluations through the four
//!   generated block functions called one after the other; `lanes`: 25 evaluations of
//!   four followers at once in SIMD lanes (100 follower evaluations).
//! - `reference_run`: the paper's formation (4 followers) through `simulate` for 100 and
//!   for 600 RK4 steps of 1 ms (trace, summary and checks included), scalar and in lanes
//!   (the four followers in one group). The cost of one follower evaluation through the
//!   simulator is the difference of the two divided by 500 steps × 4 evaluations × 4
//!   followers = 8,000.
//! - `tree`: a balanced binary tree of 64 followers (in lanes: 16 full groups, since the
//!   spec's exports are plant states) for 20 and for 60 steps, scalar and in lanes: per
//!   follower evaluation, the difference over 40 × 4 × 64 = 10,240.

// The harness macros generate modules and functions without documentation.
#![allow(missing_docs)]

#[path = "common/formation.rs"]
mod formation;

use aftc_core::program::Program;
use aftc_core::rt::{Kernel, LANES, Lanes, Model};
use aftc_core::sim::{Formation, Run, Settings, SpecFaults, simulate, simulate_with};
use aftc_core::spec::Spec;
use aftc_verify::models::li2023;
use gungraun::prelude::*;
use std::hint::black_box;

/// Follower evaluations of a `kernel` benchmark.
const EVALS: usize = 100;

/// One follower evaluation's slices: follower, parameters, shared values, own inputs, state.
struct Eval {
    f: usize,
    params: Vec<f64>,
    shared: Vec<f64>,
    own: Vec<f64>,
    state: Vec<f64>,
}

/// `EVALS` evaluations at states of the reference run (every 0.2 s of its first 20 s,
/// cycling through the followers).
fn evals() -> Vec<Eval> {
    let spec = Spec::default_spec().expect("the paper's spec");
    let table = spec.param_table(None, &[]).expect("parameters").values;
    let settings = Settings {
        t_end: 20.0,
        ..Settings::from_spec(&spec)
    };
    let run = simulate(&spec, &li2023::Model, &table, &settings, &mut |_| {}).expect("runs");
    let col = |name: &str| run.trace.column(name).expect("a traced column");
    (0..EVALS)
        .map(|k| {
            let (f, row) = (k % 4, 20 * k);
            let robot = f + 1;
            let t = col("t")[row];
            let mut shared = vec![0.0; li2023::SHARED.len()];
            let mut first = vec![0.0; li2023::Params::LEN];
            li2023::PARAMS[0].write(&mut first).expect("params");
            li2023::Model
                .shared(&first, t, &mut shared)
                .expect("shared");
            let leader = li2023::LEADERS[f];
            let lead = |n: &str| match leader {
                0 => {
                    shared[["x", "y", "theta", "v"]
                        .iter()
                        .position(|x| *x == n)
                        .unwrap_or(0)]
                }
                j => col(&format!("{n}_{j}"))[row],
            };
            let mut own = vec![t, lead("x"), lead("y"), lead("theta"), lead("v"), 0.0];
            own.extend([0.0; 4]);
            let state = li2023::ROBOT_STATE
                .iter()
                .map(|n| {
                    run.trace
                        .column(&format!("{n}_{robot}"))
                        .map_or(0.0, |c| c[row])
                })
                .collect();
            Eval {
                f,
                params: table[f].clone(),
                shared,
                own,
                state,
            }
        })
        .collect()
}

#[library_benchmark]
#[bench::rates(evals())]
fn kernel(evals: Vec<Eval>) -> (f64, Vec<Eval>) {
    let mut out = [0.0; li2023::RATES_LEN];
    let mut acc = 0.0;
    for e in &evals {
        li2023::Model
            .robot(
                Kernel::Rates,
                &e.params,
                &e.shared,
                &e.own,
                &e.state,
                &mut out,
            )
            .expect("slice lengths");
        acc += black_box(&out)[3];
    }
    (acc, evals)
}

#[library_benchmark]
#[bench::measure_controller_faults_plant(evals())]
fn blocks(evals: Vec<Eval>) -> (f64, Vec<Eval>) {
    let mut acc = 0.0;
    for e in &evals {
        let p = &li2023::PARAMS[e.f];
        let (t, x) = (e.own[0], &e.state);
        let m = li2023::measure(
            p,
            &li2023::MeasureIn {
                t,
                x_j: e.own[1],
                y_j: e.own[2],
                theta_j: e.own[3],
                v_j: e.own[4],
                x: x[0],
                y: x[1],
                theta: x[2],
                v: x[3],
                omega: x[4],
            },
        );
        let mut cx = [0.0; 17];
        cx.copy_from_slice(&x[5..]);
        let c = li2023::controller_rates(
            p,
            &li2023::ControllerIn::new(t, [m.l, m.psi, m.v, m.omega], cx),
        );
        let f = li2023::faults(p, &li2023::FaultsIn { t, regime: 0.0 });
        let o = li2023::plant(
            p,
            &li2023::PlantIn {
                t,
                x_j: e.own[1],
                y_j: e.own[2],
                theta_j: e.own[3],
                v_j: e.own[4],
                x: x[0],
                y: x[1],
                theta: x[2],
                v: x[3],
                omega: x[4],
                tau_v: c.tau_v,
                tau_omega: c.tau_omega,
                rho_v: f.rho_v,
                zeta_v: f.zeta_v,
                rho_w: f.rho_w,
                zeta_w: f.zeta_w,
                l: m.l,
                psi: m.psi,
            },
        );
        acc += black_box(&o).d_v + black_box(&c).d_vhat;
    }
    (acc, evals)
}

/// Packs `EVALS` evaluations four at a time into lanes.
fn lane_evals() -> Vec<[Vec<Lanes>; 4]> {
    let e = evals();
    e.chunks(LANES)
        .map(|c| {
            let pack = |v: &dyn Fn(&Eval) -> &Vec<f64>| -> Vec<Lanes> {
                (0..v(&c[0]).len())
                    .map(|j| Lanes::new(std::array::from_fn(|l| v(&c[l])[j])))
                    .collect()
            };
            [
                pack(&|e| &e.params),
                pack(&|e| &e.shared),
                pack(&|e| &e.own),
                pack(&|e| &e.state),
            ]
        })
        .collect()
}

#[library_benchmark]
#[bench::rates_four_followers(lane_evals())]
fn lanes(groups: Vec<[Vec<Lanes>; 4]>) -> (f64, Vec<[Vec<Lanes>; 4]>) {
    let mut out = [Lanes::ZERO; li2023::RATES_LEN];
    let mut acc = 0.0;
    for [p, s, i, x] in &groups {
        li2023::Model
            .robot_lanes(Kernel::Rates, p, s, i, x, &mut out)
            .expect("slice lengths");
        acc += black_box(&out)[3].to_array()[0];
    }
    (acc, groups)
}

/// The spec, its parameters and the settings of `steps` RK4 steps.
fn setup_run(steps: u32, lanes: bool) -> (Spec, Vec<Vec<f64>>, Settings) {
    let spec = Spec::default_spec().expect("the paper's spec");
    let params = spec.param_table(None, &[]).expect("parameters").values;
    let settings = Settings {
        t_end: f64::from(steps) * 1e-3,
        lanes,
        ..Settings::from_spec(&spec)
    };
    (spec, params, settings)
}

#[library_benchmark]
#[bench::steps_100(setup_run(100, false))]
#[bench::steps_600(setup_run(600, false))]
#[bench::lanes_steps_100(setup_run(100, true))]
#[bench::lanes_steps_600(setup_run(600, true))]
fn reference_run((spec, params, settings): (Spec, Vec<Vec<f64>>, Settings)) -> Run {
    black_box(simulate(&spec, &li2023::Model, &params, &settings, &mut |_| {}).expect("runs"))
}

/// The spec, its program, a tree of 64 followers on their places, and `steps` RK4 steps.
fn setup_tree(steps: u32, lanes: bool) -> (Spec, Program, Formation, Vec<Vec<f64>>, Settings) {
    let (spec, _, settings) = setup_run(steps, lanes);
    let formation = Formation::tree(64);
    let params = formation::params_for(&spec, &formation);
    let prog = Program::new(&spec).expect("the paper's spec lowers");
    (spec, prog, formation, params, settings)
}

#[library_benchmark]
#[bench::steps_20(setup_tree(20, false))]
#[bench::steps_60(setup_tree(60, false))]
#[bench::lanes_steps_20(setup_tree(20, true))]
#[bench::lanes_steps_60(setup_tree(60, true))]
fn tree(
    (spec, prog, formation, params, settings): (Spec, Program, Formation, Vec<Vec<f64>>, Settings),
) -> Run {
    let faults = SpecFaults {
        faults: &spec.faults,
        model: &li2023::Model,
    };
    black_box(
        simulate_with(
            &spec,
            &prog,
            &li2023::Model,
            &formation,
            &params,
            &faults,
            &settings,
            &mut |_| {},
        )
        .expect("runs"),
    )
}

library_benchmark_group!(name = follower, benchmarks = [kernel, blocks, lanes]);
library_benchmark_group!(name = simulator, benchmarks = [reference_run, tree]);
main!(library_benchmark_groups = follower, simulator);
