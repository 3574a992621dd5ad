//! Campaigns are deterministic: shards merge into the report one machine gives, a report
//! survives its JSON round trip exactly, and a run replayed from its seed alone gives the
//! same result to the last bit.

use aftc_core::program::Program;
use aftc_core::rt::SizeError;
use aftc_core::sim::{FaultSource, Formation, Interrupt, simulate_with};
use aftc_core::spec::Spec;
use aftc_verify::campaign::{self, CampaignSettings, DrawnFaults, Report};

fn settings() -> CampaignSettings {
    CampaignSettings {
        runs: 6,
        seed: 99,
        t_end: 12.0,
        rho_min: 0.3,
        zeta_max: 5.0,
        dwell: 2.0,
        pose_jitter: 0.5,
        initial_margin: 0.1,
        mode: None,
        lanes: false,
    }
}

#[test]
fn shards_merge_into_the_whole_campaign_and_runs_replay_bit_for_bit() {
    let spec = Spec::default_spec().unwrap();
    let lowered = campaign::Lowered::new(&spec).unwrap();
    let s = settings();
    let whole = campaign::run(&spec, &s, (1, 1), &|| {}, &Interrupt::default()).unwrap();
    assert_eq!(whole.runs.len(), 6);
    let shards: Vec<Report> = (1..=3)
        .map(|k| campaign::run(&spec, &s, (k, 3), &|| {}, &Interrupt::default()).unwrap())
        .collect();
    assert_eq!(
        shards[1].runs.iter().map(|r| r.index).collect::<Vec<_>>(),
        vec![1, 4]
    );
    let merged = campaign::merge(shards.clone()).unwrap();
    assert_eq!(merged, whole);
    let text = serde_json::to_string(&whole).unwrap();
    assert_eq!(serde_json::from_str::<Report>(&text).unwrap(), whole);
    assert!(
        campaign::merge(shards[..2].to_vec()).is_err(),
        "a missing shard must be refused"
    );

    let chosen = &whole.runs[4];
    let d = campaign::draw_seed(&lowered, &s, chosen.seed).unwrap();
    let replayed = campaign::summarise(
        chosen.index,
        chosen.seed,
        &campaign::run_draw(&lowered, None, &campaign::run_settings(&spec, &s, true), &d).unwrap(),
    );
    assert_eq!(&replayed, chosen);
    assert_eq!(
        replayed.worst_relative_margin.map(f64::to_bits),
        chosen.worst_relative_margin.map(f64::to_bits)
    );
}

#[test]
fn drawn_schedules_respect_their_settings() {
    let spec = Spec::default_spec().unwrap();
    let lowered = campaign::Lowered::new(&spec).unwrap();
    let s = settings();
    for i in 0..20 {
        let d = campaign::draw_seed(&lowered, &s, campaign::run_seed(s.seed, i)).unwrap();
        for w in d.windows.iter().flatten() {
            assert!(
                w.to - w.from >= s.dwell - 1e-9 || w.to == s.t_end,
                "dwell {} < {}",
                w.to - w.from,
                s.dwell
            );
            assert!(
                (w.from * 1000.0).fract() == 0.0,
                "switch off the 1-ms grid: {}",
                w.from
            );
            let [rho_v, zeta_v, rho_w, zeta_w] = w.values[..] else {
                panic!("four channels")
            };
            assert!((s.rho_min..=1.0).contains(&rho_v) && (s.rho_min..=1.0).contains(&rho_w));
            assert!(zeta_v.abs() <= s.zeta_max && zeta_w.abs() <= s.zeta_max);
        }
    }
}

/// A campaign's mode reaches every run: the same draw in mode `corrected` (feed-forward
/// and |Δ| in the laws) gives another closed loop than the paper's laws, and the report
/// keeps the mode.
#[test]
fn a_campaign_runs_its_mode() {
    let spec = Spec::default_spec().unwrap();
    let lowered = campaign::Lowered::new(&spec).unwrap();
    let s = CampaignSettings {
        runs: 1,
        t_end: 2.0,
        mode: Some("corrected".into()),
        ..settings()
    };
    s.check(&spec).unwrap();
    let d = campaign::draw_seed(&lowered, &s, 7).unwrap();
    let run = |mode| {
        let r = campaign::run_draw(&lowered, mode, &campaign::run_settings(&spec, &s, true), &d);
        let mut csv = Vec::new();
        r.unwrap().trace.write_csv(&mut csv).unwrap();
        csv
    };
    assert_ne!(run(Some("corrected")), run(None));
    let report = campaign::run(&spec, &s, (1, 1), &|| {}, &Interrupt::default()).unwrap();
    let text = serde_json::to_string(&report).unwrap();
    assert!(text.contains("\"mode\":\"corrected\""), "{text}");
}

/// `lanes` reaches every run and its replay: the runs evaluate their robots in SIMD lanes,
/// which round differently from `f64` (the traces differ) but give the same verdicts and
/// worst margins to 1e-6 over 12 s; the report keeps the setting.
#[test]
fn a_campaign_runs_in_lanes() {
    let spec = Spec::default_spec().unwrap();
    let lowered = campaign::Lowered::new(&spec).unwrap();
    let lanes = CampaignSettings {
        lanes: true,
        ..settings()
    };
    assert!(campaign::run_settings(&spec, &lanes, false).lanes);
    let a = campaign::run(&spec, &settings(), (1, 1), &|| {}, &Interrupt::default()).unwrap();
    let b = campaign::run(&spec, &lanes, (1, 1), &|| {}, &Interrupt::default()).unwrap();
    for (x, y) in a.runs.iter().zip(&b.runs) {
        assert_eq!((x.seed, x.kept, &x.worst_at), (y.seed, y.kept, &y.worst_at));
        let (mx, my) = (
            x.worst_relative_margin.unwrap(),
            y.worst_relative_margin.unwrap(),
        );
        assert!((mx - my).abs() < 1e-6, "run {}: {mx} vs {my}", x.index);
    }
    let d = campaign::draw_seed(&lowered, &lanes, campaign::run_seed(lanes.seed, 0)).unwrap();
    let trace = |s: &CampaignSettings| {
        let r = campaign::run_draw(&lowered, None, &campaign::run_settings(&spec, s, true), &d);
        r.unwrap().trace.data
    };
    assert_ne!(trace(&lanes), trace(&settings()));
    let text = serde_json::to_string(&b).unwrap();
    assert!(text.contains("\"lanes\":true"), "{text}");
    let text = serde_json::to_string(&a).unwrap();
    assert!(!text.contains("lanes"), "{text}");
}

/// A drawn schedule's channels are constant over each window, as `DrawnFaults` says
/// (`FaultSource::channels_vary_in_time`, which lets the lanes keep a group's fault inputs
/// until a regime changes): the same draws run through a source that asks for the channels
/// at every stage time give the same bits, in lanes and in `f64`, for runs that keep every
/// bound and runs that stop; and a run in lanes replayed with its trace (rows kept) is the
/// campaign's run to the last bit.
#[test]
fn drawn_channels_held_over_a_window_give_the_runs_asked_at_every_stage() {
    struct EveryStage<'a>(DrawnFaults<'a>);
    impl FaultSource for EveryStage<'_> {
        fn next_switch(&self, t: f64) -> Option<f64> {
            self.0.next_switch(t)
        }
        fn regime(&self, robot: usize, t: f64) -> usize {
            self.0.regime(robot, t)
        }
        fn spec_regime(&self, robot: usize, regime: usize) -> Option<usize> {
            self.0.spec_regime(robot, regime)
        }
        fn channels(
            &self,
            robot: usize,
            t: f64,
            regime: usize,
            params: &[f64],
            out: &mut [f64],
        ) -> Result<(), SizeError> {
            self.0.channels(robot, t, regime, params, out)
        }
    }
    let spec = Spec::default_spec().unwrap();
    let lowered = campaign::Lowered::new(&spec).unwrap();
    let prog = Program::new(&spec).unwrap();
    let (model, _) = aftc_verify::models::model_for(&spec).unwrap();
    let formation = Formation::from_spec(&spec);
    let mild = CampaignSettings {
        t_end: 40.0,
        ..settings()
    };
    let harsh = CampaignSettings {
        rho_min: 0.1,
        dwell: 1.0,
        ..mild.clone()
    };
    let mut stopped = 0;
    for (i, lanes) in (0..6).flat_map(|i| [(i, true), (i, false)]) {
        let s = if i % 2 == 0 { &mild } else { &harsh };
        let s = CampaignSettings { lanes, ..s.clone() };
        let d = campaign::draw_seed(&lowered, &s, campaign::run_seed(s.seed, i)).unwrap();
        let params = spec.param_table(None, &d.sets).unwrap().values;
        let held = DrawnFaults {
            windows: &d.windows,
            model: model.as_ref(),
        };
        let every = EveryStage(DrawnFaults { ..held });
        let settings = campaign::run_settings(&spec, &s, false);
        let run = |faults: &dyn FaultSource| {
            let r = simulate_with(
                &spec,
                &prog,
                model.as_ref(),
                &formation,
                &params,
                faults,
                &settings,
                &mut |_| {},
            );
            let r = r.unwrap();
            let x: Vec<u64> = r.x.iter().map(|v| v.to_bits()).collect();
            (format!("{:?} {:?}", r.stop, r.summary.margins), x, r.steps)
        };
        let (a, b) = (run(&held), run(&every));
        assert_eq!(a, b, "draw {i}, lanes {lanes}");
        stopped += usize::from(a.0.starts_with("Some"));
        let kept = campaign::summarise(
            i,
            d.seed,
            &campaign::run_draw(&lowered, None, &settings, &d).unwrap(),
        );
        let replay = campaign::run_settings(&spec, &s, true);
        let replayed = campaign::summarise(
            i,
            d.seed,
            &campaign::run_draw(&lowered, None, &replay, &d).unwrap(),
        );
        assert_eq!(replayed, kept, "draw {i}, lanes {lanes}");
    }
    assert!(stopped > 0 && stopped < 12, "{stopped} of 12 runs stopped");
}
