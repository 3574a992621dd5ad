fn main() {
    let spec = aftc_core::spec::Spec::default_spec().unwrap();
    let mode = std::env::args().nth(1);
    let params = spec.param_table(mode.as_deref(), &[]).unwrap();
    let settings = aftc_core::sim::Settings::from_spec(&spec);
    let t0 = std::time::Instant::now();
    let run = aftc_core::sim::simulate(
        &spec,
        &aftc_tests::li2023::Model,
        &params.values,
        &settings,
        &mut |_| {},
    )
    .unwrap();
    println!(
        "{:?} steps {} evals {} t {}",
        t0.elapsed(),
        run.steps,
        run.evals,
        run.t
    );
    println!("stop {:?}", run.stop.as_ref().map(|s| s.to_string()));
    for m in &run.summary.margins {
        println!(
            "{} {} r{} kept {} tight {:.4} at {:.2} max_after {:.4}",
            m.kind,
            m.signal,
            m.robot,
            m.kept,
            m.tightest.value,
            m.tightest.t,
            m.max_abs_after_transient
        );
    }
    for r in &run.summary.outputs {
        println!("{} r{} [{:.3}, {:.3}]", r.name, r.robot, r.min, r.max);
    }
    for r in run
        .summary
        .states
        .iter()
        .filter(|r| !r.name.starts_with("w_"))
    {
        println!("{} r{} [{:.3}, {:.3}]", r.name, r.robot, r.min, r.max);
    }
}
