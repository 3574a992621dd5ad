//! Specs that are not formations: one system with or without a leader, a reference whose
//! entries use each other, a controller that measures the reference, and a file of claims
//! alone. Each new rule of the loader, and each error it adds, located down to the column.
//! And the two example specs from the literature (`tee2009.toml`, `kanayama1990.toml`):
//! each loads, generates code that agrees with the interpreter along a whole run, keeps the
//! facts its proof promises along that run, and has its claims verified with the statuses
//! they expect.

use aftc_core::program::{Interp, Program};
use aftc_core::rt::{Block, Model};
use aftc_core::sim::{Run, StopKind};
use aftc_core::sim::{Settings, SimError, simulate};
use aftc_core::spec::{Spec, SpecError};
use aftc_verify::claim::Status;
use aftc_verify::verify::{SpecReport, expectation_met, verify_spec};

aftc_macros::controller!("../aftc-core/specs/tee2009.toml");
aftc_macros::controller!("../aftc-core/specs/kanayama1990.toml");
aftc_macros::controller!("../aftc-core/specs/desai2001.toml");
aftc_macros::controller!("../aftc-core/specs/bechlioulis2008.toml");
aftc_macros::controller!("../aftc-core/specs/bechlioulis2014.toml");
aftc_macros::controller!("../aftc-core/specs/ilchmann2002.toml");
aftc_macros::controller!("../aftc-core/specs/jin2013.toml");
aftc_macros::controller!("../aftc-core/specs/krstic1992.toml");
aftc_macros::controller!("../aftc-core/specs/swaroop2000.toml");
aftc_macros::controller!("../aftc-core/specs/tee2011.toml");
aftc_macros::controller!("../aftc-core/specs/tee2012.toml");
aftc_macros::controller!("specs/unicycle_chain.toml");
aftc_macros::controller!("specs/pendulum.toml");

/// One first-order system with no formation, no reference and no leader.
const SINGLE: &str = r#"
[meta]
name = "single"

[params]
k = 2.0

[plant.states]
x = { init = "1", rate = "u" }

[controller]
measures = ["x"]

[controller.outputs]
u = "-k*x"
"#;

fn load(text: &str) -> Spec {
    Spec::parse(text, "any.toml").unwrap_or_else(|e| panic!("{e}"))
}

fn error(text: &str) -> SpecError {
    match Spec::parse(text, "bad.toml") {
        Ok(_) => panic!("the spec loads, but it is meant to be a bad one:\n{text}"),
        Err(e) => e,
    }
}

/// Checks the error's line, column and field, that its message contains `says`, and that
/// its column points at `at` in the text.
fn assert_at(text: &str, e: &SpecError, field: &str, says: &str, at: &str) {
    let line = text.lines().nth(e.line - 1).unwrap_or_default();
    let pointed: String = line
        .chars()
        .skip(e.col - 1)
        .take(at.chars().count())
        .collect();
    assert_eq!(pointed, at, "{e}");
    assert_eq!(e.field, field, "{e}");
    assert!(e.message.contains(says), "{e}");
    assert!(
        e.to_string()
            .starts_with(&format!("bad.toml:{}:{}: {field}: ", e.line, e.col)),
        "{e}"
    );
}

#[test]
fn a_system_without_a_formation_is_one_follower_of_nobody() {
    let spec = load(SINGLE);
    assert_eq!(
        (spec.followers.as_slice(), spec.leaders.as_slice()),
        (&[1][..], &[0][..])
    );
    assert!(spec.reference.is_empty() && spec.leader_inputs.is_empty());
    let model = Interp::new(Program::new(&spec).unwrap());
    let params = spec.param_table(None, &[]).unwrap();
    let settings = Settings {
        t_end: 1.0,
        ..Settings::from_spec(&spec)
    };
    let run = simulate(&spec, &model, &params.values, &settings, &mut |_| {}).unwrap();
    assert!(run.stop.is_none(), "{:?}", run.stop);
    let x = run.trace.column("x_1").unwrap();
    // ẋ = −2x from x(0) = 1: x(1) = e^−2.
    let end = *x.last().unwrap();
    assert!((end - (-2.0f64).exp()).abs() < 1e-9, "x(1) = {end}");
}

/// A reference whose entries use each other, in any order in the file, and a controller
/// that measures it through what the plant reads of it.
const TRACKING: &str = r#"
[meta]
name = "tracking"

[params]
k = 3.0
r = 2.0

[reference]
theta = "atan2(dy, dx)"
x     = "r*cos(0.5*t)"
y     = "r*sin(0.5*t)"
dx    = "d(x, t)"
dy    = "d(y, t)"
speed = "sqrt(dx^2 + dy^2)"

[plant.leader]
x_r = "x"
speed_r = "speed"

[plant.states]
x = { init = "0", rate = "u" }

[controller]
measures = ["x", "x_r", "speed_r"]

[controller.signals]
e = "x - x_r"

[controller.outputs]
u = "-k*e"
"#;

#[test]
fn reference_entries_use_each_other_in_any_order() {
    let spec = load(TRACKING);
    let names: Vec<&str> = spec.reference.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(
        names,
        ["theta", "x", "y", "dx", "dy", "speed"],
        "file order"
    );
    let prog = Program::new(&spec).unwrap();
    let model = Interp::new(prog.clone());
    let p = spec.param_table(None, &[]).unwrap().values.remove(0);
    let mut out = vec![0.0; prog.block(Block::Reference).outputs.len()];
    let t = 1.3;
    model.eval(Block::Reference, &p, &[t], &mut out).unwrap();
    let outputs = &prog.block(Block::Reference).outputs;
    let at = |name: &str| out[outputs.iter().position(|o| o.name == name).unwrap()];
    let (dx, dy) = (-(0.5 * t).sin(), (0.5 * t).cos());
    assert!((at("dx") - dx).abs() < 1e-15, "dx = {}", at("dx"));
    assert!(
        (at("theta") - dy.atan2(dx)).abs() < 1e-15,
        "θ = {}",
        at("theta")
    );
    assert!((at("speed") - 1.0).abs() < 1e-15, "speed = {}", at("speed"));
}

#[test]
fn the_controller_measures_the_reference_through_plant_leader() {
    let spec = load(TRACKING);
    let measured: Vec<&str> = spec.measures.iter().map(|&s| spec.graph.name(s)).collect();
    assert_eq!(measured, ["x", "x_r", "speed_r"]);
    let model = Interp::new(Program::new(&spec).unwrap());
    let params = spec.param_table(None, &[]).unwrap();
    let settings = Settings {
        t_end: 4.0,
        trace: vec!["e".into()],
        ..Settings::from_spec(&spec)
    };
    let run = simulate(&spec, &model, &params.values, &settings, &mut |_| {}).unwrap();
    let (t, e) = (
        run.trace.column("t").unwrap(),
        run.trace.column("e_1").unwrap(),
    );
    // ẋ = −3(x − 2 cos(t/2)), x(0) = 0: x = (72 cos(t/2) + 12 sin(t/2) − 72 e^(−3t))/37.
    for (&t, &e) in t.iter().zip(&e) {
        let x = (72.0 * (t / 2.0).cos() + 12.0 * (t / 2.0).sin() - 72.0 * (-3.0 * t).exp()) / 37.0;
        let exact = x - 2.0 * (t / 2.0).cos();
        assert!((e - exact).abs() < 1e-9, "e({t}) = {e}, exactly {exact}");
    }
}

#[test]
fn a_file_of_claims_alone_is_a_spec_to_verify() {
    let text = r#"
[meta]
name = "claims_only"

[params]
a = 2.0

[functions]
sq = { args = ["u"], body = "u^2" }

[[claims]]
eq = "1"
name = "a square is nonnegative"
expect = "holds"
lhs = "0"
rhs = "a*sq(x)"
domain = { x = "[-3, 3]" }
"#;
    let spec = load(text);
    assert!(spec.plant.states.is_empty() && spec.controller.outputs.is_empty());
    let report = verify(&spec);
    assert_eq!(statuses(&report), [Status::Certified]);
    // …and there is nothing to simulate.
    let model = Interp::new(Program::new(&spec).unwrap());
    let params = spec.param_table(None, &[]).unwrap();
    let e = simulate(
        &spec,
        &model,
        &params.values,
        &Settings::from_spec(&spec),
        &mut |_| {},
    )
    .unwrap_err();
    assert!(matches!(e, SimError::NoStates(_)), "{e}");
}

/// Two robots following the reference and reading its `v`, which their plant does not
/// have: nobody follows a robot, so nothing needs exporting.
const EXPORTS: &str = r#"
[meta]
name = "exports"

[formation]
followers = [1, 2]
follows = { 1 = 0, 2 = 0 }

[reference]
v = "1"

[plant.leader]
v_j = "v"

[plant.states]
x = { init = "0", rate = "v_j" }
"#;

#[test]
fn exports_are_checked_only_where_a_robot_follows_a_robot() {
    load(EXPORTS);
    let chain = EXPORTS.replace("2 = 0", "2 = 1");
    let e = error(&chain);
    assert!(
        e.message
            .contains("followers export `v` to their own followers"),
        "{e}"
    );
    assert_eq!(e.field, "plant", "{e}");
}

/// A chain of kinematic followers (1 follows the reference, 2 follows 1) whose plant is
/// driven by the controller's outputs, as a paper writes it: a follower exports its
/// commanded speed `u` (an output), and the output uses another output (`u_ff`).
const CHAIN: &str = r#"
[meta]
name = "chain"

[formation]
followers = [1, 2]
follows = { 1 = 0, 2 = 1 }

[params]
k = 2.0
gap = 1.0
x0 = [-0.5, -3.0]

[reference]
x = "sin(t)"
u = "cos(t)"

[plant.leader]
x_j = "x"
u_j = "u"

[plant.states]
x = { init = "x0", rate = "u" }

[controller]
measures = ["x", "x_j", "u_j"]

[controller.signals]
e = "x_j - gap - x"
lead_u = "u_j"

[controller.outputs]
u = "u_ff + k*e"
u_ff = "u_j"
"#;

#[test]
fn a_follower_exports_its_commanded_speed_to_its_own_follower() {
    let spec = load(CHAIN);
    let outputs: Vec<&str> = spec
        .controller
        .outputs
        .iter()
        .map(|d| d.name.as_str())
        .collect();
    assert_eq!(outputs, ["u_ff", "u"], "outputs in dependency order");
    let model = Interp::new(Program::new(&spec).unwrap());
    let params = spec.param_table(None, &[]).unwrap();
    let settings = Settings {
        t_end: 5.0,
        trace: vec!["x".into(), "u".into(), "lead_u".into(), "e".into()],
        ..Settings::from_spec(&spec)
    };
    let run = simulate(&spec, &model, &params.values, &settings, &mut |_| {}).unwrap();
    assert!(run.stop.is_none(), "{:?}", run.stop);
    let col = |c: &str| run.trace.column(c).unwrap();
    // Robot 2 reads robot 1's commanded speed, not a state or signal of its plant.
    assert_eq!(col("lead_u_2"), col("u_1"));
    // ė = −k e for both: each keeps its gap to its leader.
    let (t, e1, e2) = (col("t"), col("e_1"), col("e_2"));
    let last = t.len() - 1;
    let decay = (-2.0 * t[last]).exp();
    assert!(
        (e1[last] - e1[0] * decay).abs() < 1e-6,
        "{} {}",
        e1[0],
        e1[last]
    );
    assert!((e2[last]).abs() < 1e-2, "e_2 = {}", e2[last]);
}

#[test]
fn outputs_that_use_each_other_in_a_cycle_are_located() {
    let text = CHAIN.replace("u_ff = \"u_j\"", "u_ff = \"u - k*e\"");
    let e = error(&text);
    assert_at(
        &text,
        &e,
        "controller.outputs.u",
        "outputs depend on each other in a cycle: u → u_ff → u",
        "u",
    );
}

#[test]
fn a_formula_that_may_not_use_a_name_says_which_rule_keeps_it_out() {
    let cases = [
        (
            CHAIN.replace("lead_u = \"u_j\"", "lead_u = \"rho\""),
            "[faults.channels]\nrho = { healthy = \"1\" }\n",
            "controller.signals.lead_u",
            "`rho` is a fault channel, which the controller cannot use: the faults are unknown to the controller",
            "rho",
        ),
        (
            CHAIN.replace(
                "measures = [\"x\", \"x_j\", \"u_j\"]",
                "measures = [\"x_j\", \"u_j\"]",
            ),
            "",
            "controller.signals.e",
            "`x` is a plant state, which the controller cannot use: it sees the plant only through what it measures (`u_j`, `x_j`); add `x` to `controller.measures`",
            "x",
        ),
        (
            CHAIN.replace("rate = \"u\"", "rate = \"e\""),
            "",
            "plant.states.x.rate",
            "`e` is a controller signal, which the plant cannot use: the plant sees the controller only through its outputs",
            "e",
        ),
    ];
    for (text, extra, field, says, at) in cases {
        let text = format!("{text}{extra}");
        let e = error(&text);
        assert_at(&text, &e, field, says, at);
    }
}

#[test]
fn an_export_that_is_nothing_a_robot_has_names_what_it_may_be() {
    let text = CHAIN
        .replace("u_j = \"u\"", "u_j = \"w\"")
        .replace("u = \"cos(t)\"", "u = \"cos(t)\"\nw = \"1\"");
    let e = error(&text);
    assert!(
        e.message
            .contains("the plant has no state or signal `w` and the controller no output `w`"),
        "{e}"
    );
}

#[test]
fn a_cycle_of_reference_entries_is_located_at_its_first_entry() {
    let text = SINGLE.replace(
        "[plant.states]",
        "[reference]\na = \"b + t\"\nb = \"2*a\"\n\n[plant.states]",
    );
    let e = error(&text);
    assert_at(
        &text,
        &e,
        "reference.a",
        "signals depend on each other in a cycle: a → b → a",
        "a",
    );
}

#[test]
fn an_unknown_name_in_the_reference_is_located_in_its_formula() {
    let text = TRACKING.replace("atan2(dy, dx)", "atan2(dy, dz)");
    let e = error(&text);
    assert_at(
        &text,
        &e,
        "reference.theta",
        "unknown name `dz` (did you mean `dx`?)",
        "dz",
    );
}

#[test]
fn a_reference_entry_may_not_hide_a_parameter_or_time() {
    for (name, says) in [
        ("r", "it is already a parameter"),
        ("t", "it is already time"),
    ] {
        let text = TRACKING.replace("speed = \"sqrt", &format!("{name} = \"sqrt"));
        let e = error(&text);
        assert_at(
            &text,
            &e,
            &format!("reference.{name}"),
            &format!("`{name}` cannot name a reference signal: {says}"),
            name,
        );
    }
}

#[test]
fn a_measure_that_is_nothing_measurable_is_located() {
    let text = TRACKING.replace("\"speed_r\"]", "\"sped_r\"]");
    let e = error(&text);
    assert_at(
        &text,
        &e,
        "controller.measures[2]",
        "`sped_r` is none of them (did you mean `speed_r`?)",
        "\"sped_r\"",
    );
    let twice = TRACKING.replace("\"speed_r\"]", "\"x_r\"]");
    let e = error(&twice);
    assert_at(
        &twice,
        &e,
        "controller.measures[2]",
        "`x_r` is measured twice",
        "\"x_r\"",
    );
}

#[test]
fn a_trace_of_what_is_not_recorded_says_what_the_name_is() {
    let text = format!("{TRACKING}\n[simulation]\ntrace = [\"e\", \"x_r\"]\n");
    let e = error(&text);
    assert_at(
        &text,
        &e,
        "simulation.trace[1]",
        "`x_r` is a leader input of the plant, not a state, signal or output of a robot",
        "\"x_r\"",
    );
}

#[test]
fn a_plant_that_reads_a_leader_without_a_reference_is_located() {
    let text = SINGLE.replace(
        "[plant.states]",
        "[plant.leader]\nx_j = \"x\"\n\n[plant.states]",
    );
    let e = error(&text);
    assert_eq!(e.field, "plant.leader.x_j", "{e}");
    assert!(e.message.contains("`x`"), "{e}");
}

#[test]
fn a_controller_without_measures_says_so() {
    let text = SINGLE.replace("measures = [\"x\"]\n", "");
    let e = error(&text);
    assert!(e.message.contains("measures"), "{e}");
    assert_eq!(e.field, "controller", "{e}");
}

/// Every claim of `spec`, verified with the default settings.
fn verify(spec: &Spec) -> SpecReport {
    verify_spec(
        spec,
        None,
        &aftc_verify::claim::Settings::default(),
        &|_| {},
    )
}

/// The status of each claim instance, after checking that each meets its `expect`.
fn statuses(report: &SpecReport) -> Vec<Status> {
    for r in &report.claims {
        expectation_met(r).unwrap_or_else(|e| panic!("{e}"));
    }
    report.claims.iter().map(|r| r.verdict.status).collect()
}

/// The example spec `aftc-core/specs/{name}.toml`.
fn example(name: &str) -> Spec {
    let path = format!(
        "{}/../aftc-core/specs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Spec::from_file(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"))
}

/// The value of parameter `name` of the spec's one system.
fn param(spec: &Spec, name: &str) -> f64 {
    let k = spec.params.iter().position(|p| p.name == name).unwrap();
    spec.param_table(None, &[]).unwrap().values[0][k]
}

/// The spec's own scenario, run with `model`.
fn scenario(spec: &Spec, model: &(dyn Model + Sync)) -> Run {
    let params = spec.param_table(None, &[]).unwrap();
    let settings = Settings::from_spec(spec);
    simulate(spec, model, &params.values, &settings, &mut |_| {}).unwrap()
}

/// Runs the spec's scenario with the generated code and with the interpreter, checks that
/// both reach the end with the same trace, and returns the generated run.
fn generated_run(spec: &Spec, generated: &(dyn Model + Sync)) -> Run {
    let interp = Interp::new(Program::new(spec).unwrap());
    assert_eq!(generated.fingerprint(), interp.fingerprint());
    let (g, i) = (scenario(spec, generated), scenario(spec, &interp));
    assert!(g.stop.is_none(), "{}: {:?}", spec.name, g.stop);
    assert!(
        (g.t - spec.simulation.t_end).abs() < 1e-9,
        "stopped at {}",
        g.t
    );
    for name in &spec.simulation.trace {
        let col = format!("{name}_1");
        let (a, b) = (g.trace.column(&col).unwrap(), i.trace.column(&col).unwrap());
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            let tol = 1e-9 * x.abs().max(1.0);
            assert!(
                (x - y).abs() <= tol,
                "{col}[{k}]: generated {x}, interpreted {y}"
            );
        }
    }
    g
}

/// Checks that `v` never rises by more than `tol` from one trace row to the next.
fn non_increasing(name: &str, v: &[f64], tol: f64) {
    for (k, w) in v.windows(2).enumerate() {
        assert!(
            w[1] <= w[0] + tol,
            "{name} rises at row {k}: {} -> {}",
            w[0],
            w[1]
        );
    }
}

/// The largest |value| of `v` from row `from` on.
fn max_abs(v: &[f64], from: usize) -> f64 {
    v[from..].iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn tee2009_keeps_its_output_constraint_along_its_scenario() {
    let spec = example("tee2009");
    let run = generated_run(&spec, &tee2009::Model);
    let col = |n: &str| run.trace.column(&format!("{n}_1")).unwrap();
    let (k_c, k_b) = (param(&spec, "k_c"), param(&spec, "k_b"));
    let (y, z1, v2) = (col("y"), col("z1"), col("V2"));
    // The barrier keeps |z1| < k_b, hence |x1| < k_c: z1 starts at 0.8 k_b and is driven
    // towards the barrier first.
    let (peak_z1, peak_y) = (max_abs(&z1, 0), max_abs(&y, 0));
    assert!(
        peak_z1 > z1[0].abs() && peak_z1 < k_b,
        "max |z1| = {peak_z1}, k_b = {k_b}"
    );
    assert!(peak_y < k_c, "max |x1| = {peak_y}, k_c = {k_c}");
    // dV2/dt = −κ1 z1² − κ2 z2² <= 0 along the closed loop.
    non_increasing("V2", &v2, 1e-9);
    let t = run.trace.column("t").unwrap();
    let after = t
        .iter()
        .position(|&t| t >= spec.simulation.transient)
        .unwrap();
    let late = max_abs(&z1, after);
    assert!(late < 0.01 * k_b, "max |z1| after the transient = {late}");
}

#[test]
fn tee2009_with_a_destabilising_law_stops_where_z1_leaves_the_barrier() {
    let text = std::fs::read_to_string(format!(
        "{}/../aftc-core/specs/tee2009.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let flipped = text.replace("dalpha1 - kap_2*z2", "dalpha1 + kap_2*z2");
    assert_ne!(flipped, text);
    let spec = Spec::parse(&flipped, "tee2009_flipped.toml").unwrap();
    let model = Interp::new(Program::new(&spec).unwrap());
    let params = spec.param_table(None, &[]).unwrap();
    let settings = Settings::from_spec(&spec);
    let run = simulate(&spec, &model, &params.values, &settings, &mut |_| {}).unwrap();
    let stop = run
        .stop
        .expect("the flipped law keeps z1 inside the barrier");
    assert_eq!((stop.robot, stop.signal.as_str()), (1, "z1"), "{stop}");
    assert!(matches!(stop.kind, StopKind::LeftDomain { .. }), "{stop}");
    // The claims over the spec's closed loop see the change: the second step (through u)
    // breaks, the first (through x2 only) does not.
    use Status::{Certified, Falsified};
    assert_eq!(
        claim_statuses(&spec, 0..3),
        [Certified, Certified, Falsified]
    );
}

/// The statuses of the spec's claims `which`.
fn claim_statuses(spec: &Spec, which: std::ops::Range<usize>) -> Vec<Status> {
    let s = aftc_verify::claim::Settings::default();
    which
        .flat_map(|i| aftc_verify::verify::verify_claim(spec, i, &s))
        .map(|r| r.verdict.status)
        .collect()
}

#[test]
fn kanayama1990_with_a_wrong_gain_sign_fails_its_closed_loop_claim_only() {
    let text = std::fs::read_to_string(format!(
        "{}/../aftc-core/specs/kanayama1990.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let flipped = text.replace("v_r*cos(theta_e) + K_x*x_e", "v_r*cos(theta_e) - K_x*x_e");
    assert_ne!(flipped, text);
    let spec = Spec::parse(&flipped, "kanayama1990_flipped.toml").unwrap();
    use Status::{Certified, Falsified};
    let expected = [Falsified, Certified, Falsified, Certified];
    assert_eq!(claim_statuses(&spec, 0..4), expected);
}

#[test]
fn kanayama1990_converges_to_the_moving_reference() {
    let spec = example("kanayama1990");
    let run = generated_run(&spec, &kanayama1990::Model);
    let col = |n: &str| run.trace.column(&format!("{n}_1")).unwrap();
    // dV/dt = −K_x x_e² − v_r K_θ sin² θ_e / K_y <= 0, the reference's v_r being positive.
    let v = col("V");
    non_increasing("V", &v, 1e-9);
    let t = run.trace.column("t").unwrap();
    let after = t
        .iter()
        .position(|&t| t >= spec.simulation.transient)
        .unwrap();
    assert!(
        v[after] < 0.01 * v[0],
        "V = {} at the transient, {} at 0",
        v[after],
        v[0]
    );
    // From a heading error of π/2 the errors fall below a tenth of a unit by the end of
    // the transient and converge exponentially along the rest of the run.
    for e in ["x_e", "y_e", "theta_w"] {
        let c = col(e);
        let (late, end) = (max_abs(&c, after), c.last().unwrap().abs());
        assert!(
            late < 0.1 && end < 1e-5,
            "|{e}|: {late} after the transient, {end} at the end"
        );
    }
}

#[test]
fn tee2009_claims_are_verified() {
    let report = verify(&example("tee2009"));
    use Status::{Certified, CertifiedExcept, Sampled};
    let expected = [
        Certified,
        Certified,
        Certified,
        CertifiedExcept,
        Certified,
        Sampled,
    ];
    assert_eq!(statuses(&report), expected);
}

#[test]
fn kanayama1990_claims_are_verified_and_a_reversing_reference_is_not_covered() {
    let report = verify(&example("kanayama1990"));
    use Status::{Certified, Falsified};
    assert_eq!(
        statuses(&report),
        [Certified, Certified, Falsified, Certified]
    );
    let r = &report.claims[2];
    let ce = r.verdict.counterexample.as_ref().unwrap();
    let vr = ce.point[r.variables.iter().position(|v| v == "v_r").unwrap()];
    assert!(
        vr < 0.0 && ce.margin < 0.0,
        "v_r = {vr}, margin {}",
        ce.margin
    );
}

/// The l–ψ formation of Desai, Ostrowski and Kumar (2001) on its generated code: robot 2
/// follows robot 1 through robot 1's commanded speeds (outputs it exports), and the law
/// linearises both robots' shape errors exactly, `l̇ = a1 (l_d − l)`, `ψ̇ = a2 (ψ_d − ψ)`, so
/// that each error is its initial value times `e^{−a t}` and V never rises.
#[test]
fn desai2001_shape_errors_decay_exponentially_on_generated_code() {
    let spec = example("desai2001");
    let run = generated_run(&spec, &desai2001::Model);
    let (a1, a2) = (param(&spec, "a1"), param(&spec, "a2"));
    let t = run.trace.column("t").unwrap();
    let col = |n: &str| run.trace.column(n).unwrap();
    for robot in [1, 2] {
        let (zl, zp) = (col(&format!("z_l_{robot}")), col(&format!("z_psi_{robot}")));
        assert!(
            zl[0].abs() > 0.1 && zp[0].abs() > 0.1,
            "robot {robot} starts in shape: z_l = {}, z_psi = {}",
            zl[0],
            zp[0]
        );
        for k in 0..t.len() {
            let (el, ep) = (zl[0] * (-a1 * t[k]).exp(), zp[0] * (-a2 * t[k]).exp());
            assert!(
                (zl[k] - el).abs() < 1e-8 && (zp[k] - ep).abs() < 1e-8,
                "robot {robot} at t = {}: z_l = {} (closed form {el}), z_psi = {} ({ep})",
                t[k],
                zl[k],
                zp[k]
            );
        }
        non_increasing(&format!("V_{robot}"), &col(&format!("V_{robot}")), 1e-12);
    }
    // Robot 2's leader is robot 1, which moves with its commanded speeds, not with the
    // reference's: they differ along the run.
    let (v1, v_ref) = (col("v_1"), 0.5);
    assert!(
        v1.iter().any(|v| (v - v_ref).abs() > 0.1),
        "robot 1 drives at the reference's speed"
    );
}

/// The same formation with the speeds as plant signals of the outputs (`v = u_v`), which
/// the followers export: its generated code builds (each exported signal is one field of
/// the plant block) and runs the formation of `desai2001.toml` to the last digits.
#[test]
fn exported_plant_signals_of_outputs_generate_code_that_runs_the_same_formation() {
    let path = format!("{}/specs/unicycle_chain.toml", env!("CARGO_MANIFEST_DIR"));
    let spec = Spec::from_file(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
    let chain = generated_run(&spec, &unicycle_chain::Model);
    let paper = generated_run(&example("desai2001"), &desai2001::Model);
    for name in ["x_2", "y_2", "theta_2", "v_1", "omega_2"] {
        let (a, b) = (
            chain.trace.column(name).unwrap(),
            paper.trace.column(name).unwrap(),
        );
        let worst = a
            .iter()
            .zip(&b)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(worst < 1e-12, "{name}: the two writings differ by {worst}");
    }
}

/// A domain's ends are read as written by the simulator, as by the verifier: `[0, 1]`
/// holds 0 and 1, `(0, 1)` neither. A signal that starts at 0 and stays there runs to the
/// end in `[0, 1]` and in `[0, 1)`, and stops at t = 0 in `(0, 1]`, the message printing
/// the interval as written, with the ends in full.
#[test]
fn closed_domain_ends_are_closed_in_the_simulator() {
    let run = |domain: &str| {
        let text = SINGLE
            .replace("init = \"1\"", "init = \"0\"")
            .replace(
                "[controller.outputs]",
                &format!("[controller.signals]\ne = {{ body = \"x\", domain = \"{domain}\" }}\n\n[controller.outputs]"),
            );
        let spec = load(&text);
        let model = Interp::new(Program::new(&spec).unwrap());
        let params = spec.param_table(None, &[]).unwrap();
        let settings = Settings {
            t_end: 1.0,
            ..Settings::from_spec(&spec)
        };
        simulate(&spec, &model, &params.values, &settings, &mut |_| {})
    };
    for kept in ["[0, 1]", "[0, 1)", "[0, 0.1]"] {
        let r = run(kept).unwrap_or_else(|e| panic!("{kept}: {e}"));
        assert!(r.stop.is_none(), "{kept}: {:?}", r.stop);
        assert!(
            r.summary.margins.iter().all(|m| m.kept),
            "{kept}: {:?}",
            r.summary.margins
        );
    }
    let refused = match run("(0, 0.1]") {
        Err(e) => e.to_string(),
        Ok(r) => r.stop.map(|s| s.to_string()).unwrap_or_default(),
    };
    assert!(
        refused.contains("`e` = 0 left its domain (0, 0.1]"),
        "{refused}"
    );
}

/// Every spec file of the repository (`aftc-core/specs`, `tests/specs`) has its generated
/// code compiled by the real compiler in this crate: its program's fingerprint is that of
/// one of the modules `controller!` generated above.
#[test]
fn every_spec_file_of_the_repository_has_its_generated_code_compiled_here() {
    let compiled = [
        aftc_tests::li2023::FINGERPRINT,
        tee2009::FINGERPRINT,
        kanayama1990::FINGERPRINT,
        desai2001::FINGERPRINT,
        unicycle_chain::FINGERPRINT,
        pendulum::FINGERPRINT,
        bechlioulis2008::FINGERPRINT,
        bechlioulis2014::FINGERPRINT,
        ilchmann2002::FINGERPRINT,
        jin2013::FINGERPRINT,
        krstic1992::FINGERPRINT,
        swaroop2000::FINGERPRINT,
        tee2011::FINGERPRINT,
        tee2012::FINGERPRINT,
    ];
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut seen = 0;
    for dir in [root.join("../aftc-core/specs"), root.join("specs")] {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let spec = Spec::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
            let fingerprint = Program::new(&spec).unwrap().fingerprint();
            assert!(
                compiled.contains(&fingerprint),
                "{}: no generated module of this spec is compiled in this test crate: add `controller!` for it",
                path.display()
            );
            seen += 1;
        }
    }
    assert_eq!(seen, compiled.len());
}

/// The claims of `desai2001.toml`, verified: the false variant (a doubled gain) is
/// falsified, and no true claim is (their expectation is `holds`; which of them the
/// verifier certifies is printed).
#[test]
fn desai2001_claims_are_verified_soundly() {
    let spec = example("desai2001");
    let report = verify(&spec);
    for r in &report.claims {
        eprintln!("{}", r.line());
        let claim = &spec.claims[r.index];
        let certified = matches!(
            r.verdict.status,
            Status::Certified | Status::CertifiedExcept
        );
        match claim.expect {
            aftc_core::spec::Expect::Holds => {
                assert_ne!(r.verdict.status, Status::Falsified, "{}", r.details());
            }
            _ => {
                assert!(!certified, "{}", r.details());
            }
        }
    }
    let wrong = report
        .claims
        .iter()
        .find(|r| r.name.starts_with("a wrong gain"))
        .unwrap();
    assert_eq!(
        wrong.verdict.status,
        Status::Falsified,
        "{}",
        wrong.details()
    );
}
