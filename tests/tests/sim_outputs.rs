//! What a run records is true and complete: the evaluation that breaks a domain is in the
//! margins, the trace is on the exact output grid and ends at the horizon, every value
//! reads back to the same bits, the fuzzy weights are traced, the envelope holds every
//! step's extremes, an interrupted run keeps a complete partial trace, and a horizon that
//! is never reached costs no memory up front.

use aftc_core::program::Program;
use aftc_core::sim::{
    Formation, Integrator, Interrupt, Run, Settings, SpecFaults, StopKind, Watch, simulate,
    simulate_with,
};
use aftc_core::spec::Spec;
use aftc_tests::li2023;

fn run(mode: Option<&str>, settings: &Settings, progress: &mut dyn Watch) -> Run {
    let s = Spec::default_spec().unwrap();
    let p = s.param_table(mode, &[]).unwrap();
    simulate(&s, &li2023::Model, &p.values, settings, progress).unwrap()
}

fn settings(t_end: f64) -> Settings {
    Settings {
        t_end,
        ..Settings::from_spec(&Spec::default_spec().unwrap())
    }
}

#[test]
fn the_evaluation_that_leaves_a_domain_breaks_its_margin() {
    let r = run(Some("traditional"), &settings(20.0), &mut |_| {});
    let stop = r
        .stop
        .clone()
        .expect("the baseline stops in the first fault window");
    let StopKind::LeftDomain { value, lo, hi, .. } = stop.kind else {
        panic!("expected a domain violation, got {stop}");
    };
    let m = r
        .summary
        .margins
        .iter()
        .find(|m| m.robot == stop.robot && m.signal == stop.signal && m.kind == "domain")
        .expect("the stopped signal has a margin");
    assert!(!m.kept, "{stop}: the margin table says kept: {m:?}");
    assert_eq!(m.tightest.value, (value - lo).min(hi - value));
    assert!(m.tightest.value < 0.0 && m.relative < 0.0, "{m:?}");
    assert_eq!(m.tightest.t, stop.t);
    assert!(!r.summary.margins.iter().all(|m| m.kept));
}

#[test]
fn trace_rows_are_the_output_instants_and_the_last_is_the_horizon() {
    let rk4 = run(None, &settings(100.0), &mut |_| {});
    let t = rk4.trace.column("t").unwrap();
    assert_eq!(t.len(), 10_001);
    for (k, &tk) in t.iter().enumerate() {
        assert_eq!(tk, k as f64 / 100.0, "row {k}");
    }
    let dopri = Settings {
        integrator: Integrator::Dopri5 {
            rtol: 1e-6,
            atol: 1e-8,
            h_max: 0.05,
        },
        ..settings(2.055)
    };
    let t = run(None, &dopri, &mut |_| {}).trace.column("t").unwrap();
    assert_eq!(t.len(), 207);
    assert!(
        t[..206]
            .iter()
            .enumerate()
            .all(|(k, &tk)| tk == k as f64 / 100.0)
    );
    assert_eq!(t[206], 2.055, "the last row is the horizon");
}

#[test]
fn the_trace_reads_back_to_the_same_bits_and_has_the_fuzzy_weights() {
    let r = run(None, &settings(1.0), &mut |_| {});
    let mut csv = Vec::new();
    r.trace.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header, r.trace.columns);
    let back: Vec<f64> = lines
        .flat_map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()))
        .collect();
    assert_eq!(back.len(), r.trace.data.len());
    assert!(
        back.iter()
            .zip(&r.trace.data)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
    for robot in 1..=4 {
        for w in ["w_v", "w_w"] {
            let col = r
                .trace
                .column(&format!("{w}_3_{robot}"))
                .expect("the weights are traced");
            assert!(
                col.last().unwrap().abs() > 0.0,
                "{w}_3 of robot {robot} never moved"
            );
        }
    }
}

#[test]
fn the_envelope_holds_the_extremes_of_every_step() {
    let r = run(None, &settings(31.0), &mut |_| {});
    for robot in 1..=4 {
        for name in ["tau_v", "tau_omega"] {
            let (lo, hi) = r.envelope.column(&format!("{name}_{robot}")).unwrap();
            assert_eq!(lo.len(), r.trace.rows());
            let range = r
                .summary
                .outputs
                .iter()
                .find(|o| o.robot == robot && o.name == name)
                .unwrap();
            let top = hi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let bottom = lo.iter().copied().fold(f64::INFINITY, f64::min);
            assert_eq!(
                (bottom, top),
                (range.min, range.max),
                "{name} of robot {robot}"
            );
            let sampled = r.trace.column(&format!("{name}_{robot}")).unwrap();
            let peak = sampled.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert!(peak <= top);
        }
    }
}

#[test]
fn a_run_shorter_than_the_transient_has_no_error_after_it() {
    let r = run(None, &settings(1.0), &mut |_| {});
    assert!(
        r.summary
            .margins
            .iter()
            .all(|m| m.max_abs_after_transient.is_none())
    );
    let r = run(None, &settings(21.0), &mut |_| {});
    assert!(
        r.summary
            .margins
            .iter()
            .all(|m| m.max_abs_after_transient.is_some_and(|v| v > 0.0))
    );
}

/// A horizon of 10⁹ s: the switch times come one at a time, so the run starts at once;
/// interrupted after half a second of simulated time it ends with a complete trace.
#[test]
fn an_interrupted_run_keeps_whole_rows_and_a_far_horizon_costs_nothing_up_front() {
    let st = settings(1e9);
    let flag: Interrupt = st.interrupt.clone();
    let r = run(None, &st, &mut |t| {
        if t >= 0.5 {
            flag.raise();
        }
    });
    let stop = r.stop.expect("interrupted");
    assert_eq!(stop.kind, StopKind::Interrupted);
    assert_eq!(r.trace.rows(), 51);
    assert_eq!(r.trace.data.len(), 51 * r.trace.columns.len());
    assert_eq!(r.trace.column("t").unwrap().last(), Some(&0.5));
    assert_eq!(
        (stop.t, r.t),
        (0.5, 0.5),
        "the time reached is where it stopped"
    );
}

/// A run in lanes that records no trace, envelope or ranges keeps its full outputs in lanes
/// only (the robots' rows are written where a check stops the run); its margins and stop
/// are those of the same run recording ranges, which keeps the rows: the same bits in every
/// field, for the paper's four followers in one group and three in a partial one, through
/// the transient, for a controller that breaks its bounds and one that leaves a domain and
/// stops, and for one whose steps are taken again on the rows (robot 2's heading starts at
/// 10⁹ rad, outside `wide`'s accurate domain). The state reached is the same too: without
/// rows kept, the rows follow the state in lanes only where a step is taken again on them
/// and at the end. (That the margins taken in lanes are those taken robot by robot is a
/// unit test of `sim::lane_margins`.)
#[test]
fn a_run_that_keeps_no_rows_has_the_margins_of_one_that_does() {
    let spec = Spec::default_spec().unwrap();
    let prog = Program::new(&spec).unwrap();
    let faults = SpecFaults {
        faults: &spec.faults,
        model: &li2023::Model,
    };
    let all = Formation::from_spec(&spec);
    let three = Formation {
        robots: all.robots[..3].to_vec(),
        leader: all.leader[..3].to_vec(),
    };
    let far = [("theta0@2".to_string(), 1e9)];
    for (mode, sets, t_end) in [
        (None, &[][..], 100.0),
        (Some("traditional"), &[], 40.0),
        (Some("corrected"), &[], 40.0),
        (None, &far, 2.0),
    ] {
        let params = spec.param_table(mode, sets).unwrap().values;
        for formation in [&all, &three] {
            let run = |ranges: bool| {
                let settings = Settings {
                    t_end,
                    lanes: true,
                    trace: Vec::new(),
                    envelope: Vec::new(),
                    ranges,
                    ..Settings::from_spec(&spec)
                };
                let params = &params[..formation.robots.len()];
                simulate_with(
                    &spec,
                    &prog,
                    &li2023::Model,
                    formation,
                    params,
                    &faults,
                    &settings,
                    &mut |_| {},
                )
                .unwrap()
            };
            let (lanes, rows) = (run(false), run(true));
            let at = format!("mode {mode:?}, {sets:?}, robots {:?}", formation.robots);
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&lanes.x), bits(&rows.x), "{at}");
            let steps = |r: &Run| (r.t.to_bits(), r.steps, r.steps_retaken);
            assert_eq!(steps(&lanes), steps(&rows), "{at}");
            assert!(sets.is_empty() || lanes.steps_retaken > 0, "{at}");
            assert_eq!(
                format!("{:?}", lanes.stop),
                format!("{:?}", rows.stop),
                "{at}"
            );
            assert_eq!(
                format!("{:?}", lanes.summary.margins),
                format!("{:?}", rows.summary.margins),
                "{at}"
            );
            assert!(lanes.summary.outputs.is_empty() && !rows.summary.outputs.is_empty());
        }
    }
}
