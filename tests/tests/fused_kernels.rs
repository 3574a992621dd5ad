//! The fused kernels the simulator runs: the generated code and the interpreter agree to
//! the bit on `f64` and on lanes; the lane path stays within a few units in the last place
//! of the scalar path per evaluation; and the kernels agree with the blocks they fuse.

use aftc_core::program::{Interp, Program};
use aftc_core::rt::{Block, Kernel, LANES, Lanes, Model};
use aftc_core::sim::{Settings, simulate};
use aftc_core::spec::Spec;
use aftc_tests::li2023;
use proptest::prelude::*;

fn interp() -> Interp {
    Interp::new(Program::new(&Spec::default_spec().unwrap()).unwrap())
}

fn params(f: usize) -> Vec<f64> {
    let mut p = vec![0.0; li2023::Params::LEN];
    li2023::PARAMS[f].write(&mut p).unwrap();
    p
}

/// A robot's own inputs and state near the paper's initial formation, perturbed by `seed`.
fn inputs(seed: &[f64], t: f64, regime: usize) -> (Vec<f64>, Vec<f64>) {
    let e = |k: usize| seed[k % seed.len()];
    let mut own = vec![t, 4.0 * e(0), 4.0 * e(1), e(2), 1.2 + e(3), regime as f64];
    own.extend((0..4).map(|k| 0.5 + e(4 + k)));
    let mut state = vec![0.2 * e(8), 0.2 * e(9), e(10), e(11), 0.3 * e(12)];
    state.extend((0..17).map(|k| 0.5 * e(13 + k)));
    (own, state)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn shared(m: &dyn Model, t: f64) -> Vec<f64> {
    let mut s = vec![0.0; li2023::SHARED.len()];
    m.shared(&params(0), t, &mut s).unwrap();
    s
}

fn robot(m: &dyn Model, k: Kernel, f: usize, t: f64, own: &[f64], state: &[f64]) -> Vec<f64> {
    let len = match k {
        Kernel::Rates => li2023::RATES_LEN,
        Kernel::Full => li2023::FULL_LEN,
    };
    let mut out = vec![0.0; len];
    m.robot(k, &params(f), &shared(m, t), own, state, &mut out)
        .unwrap();
    out
}

/// Kernel `k` of followers `fs` (one per lane) on lanes.
fn lanes(
    m: &dyn Model,
    k: Kernel,
    fs: [usize; LANES],
    t: f64,
    io: &[(Vec<f64>, Vec<f64>)],
) -> Vec<[f64; LANES]> {
    let pack = |v: &dyn Fn(usize) -> Vec<f64>| -> Vec<Lanes> {
        let rows: Vec<Vec<f64>> = (0..LANES).map(v).collect();
        (0..rows[0].len())
            .map(|j| Lanes::new(std::array::from_fn(|l| rows[l][j])))
            .collect()
    };
    let p = pack(&|l| params(fs[l]));
    let s = pack(&|_| shared(m, t));
    let own = pack(&|l| io[l].0.clone());
    let state = pack(&|l| io[l].1.clone());
    let len = match k {
        Kernel::Rates => li2023::RATES_LEN,
        Kernel::Full => li2023::FULL_LEN,
    };
    let mut out = vec![Lanes::ZERO; len];
    m.robot_lanes(k, &p, &s, &own, &state, &mut out).unwrap();
    out.iter().map(|x| x.to_array()).collect()
}

#[test]
fn the_fused_program_has_the_fingerprint_of_the_generated_code() {
    assert_eq!(interp().fingerprint(), li2023::FINGERPRINT);
}

proptest! {
    #![proptest_config(aftc_tests::proptest_config(200))]
    #[test]
    fn generated_and_interpreted_kernels_agree_to_the_bit(
        seed in proptest::collection::vec(-1.0f64..1.0, 32),
        f in 0usize..4,
        regime in 0usize..4,
        t in 0.0f64..100.0,
    ) {
        let it = interp();
        prop_assert_eq!(bits(&shared(&it, t)), bits(&shared(&li2023::Model, t)));
        let (own, state) = inputs(&seed, t, regime);
        for k in [Kernel::Rates, Kernel::Full] {
            let a = robot(&it, k, f, t, &own, &state);
            let g = robot(&li2023::Model, k, f, t, &own, &state);
            prop_assert_eq!(bits(&a), bits(&g), "{:?}", k);
        }
    }

    #[test]
    fn generated_and_interpreted_lanes_agree_to_the_bit(
        seed in proptest::collection::vec(-1.0f64..1.0, 40),
        t in 0.0f64..100.0,
    ) {
        let io: Vec<_> = (0..LANES).map(|l| inputs(&seed[l..], t, l % 4)).collect();
        for k in [Kernel::Rates, Kernel::Full] {
            let a = lanes(&interp(), k, [0, 1, 2, 3], t, &io);
            let g = lanes(&li2023::Model, k, [0, 1, 2, 3], t, &io);
            prop_assert_eq!(a, g, "{:?}", k);
        }
    }
}

/// The largest relative difference `|lane − scalar| / max(|scalar|, 1)` of every output of
/// the full kernel, over many inputs: the lane path's per-evaluation agreement.
#[test]
fn lanes_agree_with_the_scalar_path_per_evaluation() {
    let mut worst: f64 = 0.0;
    let mut rng = 0x2023_u64;
    let mut next = || {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..2000 {
        let t = 50.0 * (next() + 1.0);
        let io: Vec<_> = (0..LANES)
            .map(|l| {
                let seed: Vec<f64> = (0..32).map(|_| next()).collect();
                inputs(&seed, t, l % 3)
            })
            .collect();
        let l = lanes(&li2023::Model, Kernel::Full, [0, 1, 2, 3], t, &io);
        for (lane, (own, state)) in io.iter().enumerate() {
            let s = robot(&li2023::Model, Kernel::Full, lane, t, own, state);
            for (k, v) in s.iter().enumerate() {
                if v.is_finite() {
                    worst = worst.max((l[k][lane] - v).abs() / v.abs().max(1.0));
                }
            }
        }
    }
    eprintln!(
        "lanes vs f64, full kernel, 8,000 evaluations: largest relative difference {worst:.2e}"
    );
    assert!(worst < 1e-11, "the lanes differ from f64 by {worst:e}");
}

/// The full kernel computes what the measure, controller, faults and plant blocks compute
/// one after the other.
#[test]
fn the_full_kernel_is_the_blocks_composed() {
    let m = li2023::Model;
    let (own, state) = inputs(&[0.3, -0.2, 0.1, 0.05, 0.4, -0.4, 0.2, 0.1, -0.3], 31.5, 2);
    let (f, t) = (2, own[0]);
    let p = params(f);
    let full = robot(&m, Kernel::Full, f, t, &own, &state);
    let (px, cx) = state.split_at(5);
    let leader = &own[1..5];
    let mut meas = vec![0.0; li2023::MeasureOut::LEN];
    m.eval(Block::Measure, &p, &[&[t], leader, px].concat(), &mut meas)
        .unwrap();
    let mut ctrl = vec![0.0; li2023::ControllerOut::LEN];
    m.eval(
        Block::Controller,
        &p,
        &[&[t], &meas[..], cx].concat(),
        &mut ctrl,
    )
    .unwrap();
    let mut chan = vec![0.0; li2023::FaultsOut::LEN];
    m.eval(Block::Faults, &p, &[t, 2.0], &mut chan).unwrap();
    let mut plant = vec![0.0; li2023::PlantOut::LEN];
    let pin = [&[t], leader, px, &ctrl[..2], &chan[..], &meas[..2]].concat();
    m.eval(Block::Plant, &p, &pin, &mut plant).unwrap();
    assert_eq!(bits(&full), bits(&[ctrl, plant].concat()));
}

/// The paper's reference run with lanes completes like the scalar run, and its trace stays
/// close to the scalar trace over the whole 100 s.
#[test]
fn the_reference_run_in_lanes_stays_close_to_the_scalar_run() {
    let s = Spec::default_spec().unwrap();
    let p = s.param_table(None, &[]).unwrap();
    let scalar = Settings::from_spec(&s);
    let laned = Settings {
        lanes: true,
        ..scalar.clone()
    };
    let a = simulate(&s, &li2023::Model, &p.values, &scalar, &mut |_| {}).unwrap();
    let b = simulate(&s, &li2023::Model, &p.values, &laned, &mut |_| {}).unwrap();
    assert!(
        a.stop.is_none() && b.stop.is_none(),
        "{:?} {:?}",
        a.stop,
        b.stop
    );
    let n = a.trace.columns.len();
    let column = |run: &aftc_core::sim::Run, k: usize| -> Vec<f64> {
        run.trace.data.iter().skip(k).step_by(n).copied().collect()
    };
    let mut worst: Vec<(String, f64)> = Vec::new();
    for (k, c) in a.trace.columns.iter().enumerate().skip(1) {
        let d = column(&a, k)
            .iter()
            .zip(column(&b, k))
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let name = c
            .rsplit_once('_')
            .map_or(c.as_str(), |(n, _)| n)
            .to_string();
        match worst.iter_mut().find(|(w, _)| *w == name) {
            Some((_, w)) => *w = w.max(d),
            None => worst.push((name, d)),
        }
    }
    for (name, d) in &worst {
        eprintln!("lanes vs f64 over the 100-s run: max |difference| of `{name}` = {d:.3e}");
    }
    for (name, d) in &worst {
        let geometry = ["x", "y", "theta", "l", "psi", "z_l", "z_psi"];
        if geometry.contains(&name.as_str()) {
            assert!(*d < 1e-2, "`{name}` differs by {d} between lanes and f64");
        }
    }
}

/// A run whose robots take `wide`'s polynomials outside the domains they are accurate in
/// (one robot's heading starts at 10⁹ rad, where `sin` and `cos` are not, and its group of
/// lanes shares the step) is the scalar run in lanes, bit for bit, as the integrator takes
/// those steps again on the scalar kernel; the same run from a heading of 1 rad is not.
#[test]
fn where_the_lanes_are_not_accurate_the_run_in_lanes_is_the_scalar_run() {
    let s = Spec::default_spec().unwrap();
    let at = s.params.iter().position(|p| p.name == "theta0").unwrap();
    let scalar = Settings {
        t_end: 0.5,
        ..Settings::from_spec(&s)
    };
    let laned = Settings {
        lanes: true,
        ..scalar.clone()
    };
    for (theta0, same) in [(1e9, true), (1.0, false)] {
        let mut p = s.param_table(None, &[]).unwrap().values;
        p[1][at] = theta0;
        let a = simulate(&s, &li2023::Model, &p, &scalar, &mut |_| {}).unwrap();
        let b = simulate(&s, &li2023::Model, &p, &laned, &mut |_| {}).unwrap();
        assert_eq!(format!("{:?}", a.stop), format!("{:?}", b.stop));
        assert_eq!(a.trace.data.len(), b.trace.data.len());
        assert_eq!(
            bits(&a.trace.data) == bits(&b.trace.data),
            same,
            "θ₀ = {theta0}"
        );
    }
}
