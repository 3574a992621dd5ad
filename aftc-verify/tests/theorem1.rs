//! Theorem 1 (60) on the instance: a short reference run, checked independently.

use aftc_core::spec::Spec;
use aftc_verify::claim::Status;
use aftc_verify::theorem::{FollowerReport, Sample, theorem1};

fn report() -> aftc_verify::theorem::Theorem1Report {
    let spec = Spec::default_spec().expect("the embedded spec loads");
    theorem1(&spec, 20.0).expect("the check runs")
}

/// The LP's `(C, D)` re-checked on every row, with the inequality written out here.
fn lp_holds_everywhere(f: &FollowerReport) {
    for s in &f.samples {
        assert!(
            s.vdot <= -f.lp.c * s.v + f.lp.d,
            "robot {}: LP (C, D) = ({}, {}) breaks at t = {}",
            f.robot,
            f.lp.c,
            f.lp.d,
            s.t
        );
    }
    assert!(f.lp.d <= f.lp.d_max + f.lp.d_raised_by.max(0.0) + 1e-9 * f.lp.d_max);
}

/// The worst violation of the printed `(C_i, D_i)`, recomputed from the samples.
fn worst_by_hand(f: &FollowerReport) {
    let breaking: Vec<&Sample> = f
        .samples
        .iter()
        .filter(|s| s.vdot > -f.c * s.v + f.d)
        .collect();
    let worst = breaking
        .iter()
        .max_by(|a, b| (a.vdot + f.c * a.v).total_cmp(&(b.vdot + f.c * b.v)));
    match (worst, f.worst) {
        (None, None) => assert_eq!(f.status, Status::Sampled),
        (Some(s), Some(w)) => {
            assert_eq!(f.status, Status::Falsified);
            assert_eq!((s.t, s.v, s.vdot), (w.t, w.v, w.vdot));
            assert!(w.vdot > -f.c * w.v + f.d);
            assert_eq!(w.bound, -f.c * w.v + f.d);
        }
        (a, b) => panic!("robot {}: by hand {a:?}, reported {b:?}", f.robot),
    }
    let held = f.samples.len() - breaking.len();
    let fraction = held as f64 / f.samples.len() as f64;
    assert_eq!(fraction, f.holds_fraction);
}

/// The central difference at the worst row, from the neighbouring samples when they are
/// checked rows too (rows are 0.01 s apart).
fn worst_rate_by_hand(f: &FollowerReport) {
    let Some(w) = f.worst else { return };
    let k = f.samples.iter().position(|s| s.t == w.t).unwrap();
    if k == 0 || k + 1 == f.samples.len() {
        return;
    }
    let (a, b) = (f.samples[k - 1], f.samples[k + 1]);
    if (b.t - a.t - 0.02).abs() < 1e-9 {
        let rate = (b.v - a.v) / (b.t - a.t);
        assert!((rate - w.vdot).abs() <= 1e-9 * (1.0 + rate.abs()));
    }
}

#[test]
fn theorem1_on_a_short_run() {
    let r = report();
    assert_eq!(r.followers.len(), 4);
    println!("{}", r.table());
    for f in &r.followers {
        assert!(f.c.is_finite() && f.c > 0.0, "C_{} = {}", f.robot, f.c);
        assert!(f.d.is_finite() && f.d > 0.0, "D_{} = {}", f.robot, f.d);
        assert!(f.samples.len() > 1500, "{} rows checked", f.samples.len());
        assert!(
            f.samples.iter().all(|s| s.v.is_finite() && s.v > 0.0),
            "robot {}: V not finite and positive",
            f.robot
        );
        assert!(f.samples.iter().all(|s| s.vdot.is_finite()));
        assert_ne!(f.status, Status::Certified);
        lp_holds_everywhere(f);
        worst_by_hand(f);
        worst_rate_by_hand(f);
    }
    let json = serde_json::to_string(&r).unwrap();
    assert!(json.contains("\"status\""));
}
