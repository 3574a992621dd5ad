//! Bad input to a simulation is a clear error before the run starts: located spec errors
//! for the formation and the fault schedule, and typed errors for the initial state, the
//! settings and `--set` overrides.

use aftc_core::sim::{Integrator, Settings, SimError, simulate};
use aftc_core::spec::{LI2023, OverrideError, Spec, SpecError};
use aftc_tests::li2023;

fn edited(from: &str, to: &str) -> String {
    assert!(
        LI2023.contains(from),
        "the paper spec no longer contains `{from}`"
    );
    LI2023.replacen(from, to, 1)
}

fn spec_error(text: &str) -> SpecError {
    Spec::parse(text, "edited.toml").expect_err("the edited spec must not load")
}

#[test]
fn a_leader_that_does_not_exist() {
    let e = spec_error(&edited(
        "follows   = { 1 = 0, 2 = 0, 3 = 1, 4 = 2 }",
        "follows   = { 1 = 0, 2 = 0, 3 = 7, 4 = 2 }",
    ));
    assert_eq!(e.field, "formation.follows.3");
    assert!(e.message.contains("robot 7, which does not exist"), "{e}");
}

#[test]
fn a_cycle_in_the_formation() {
    let e = spec_error(&edited(
        "follows   = { 1 = 0, 2 = 0, 3 = 1, 4 = 2 }",
        "follows   = { 1 = 3, 2 = 0, 3 = 1, 4 = 2 }",
    ));
    assert!(e.message.contains("cycle: 1 follows 3 follows 1"), "{e}");
}

#[test]
fn a_non_positive_effectiveness() {
    let e = spec_error(&edited(
        r#"set  = { rho_v = "0.6""#,
        r#"set  = { rho_v = "-0.1""#,
    ));
    assert!(
        e.message.contains("`rho_v` = -0.1") && e.message.contains("outside (0, 1]"),
        "{e}"
    );
    let line = LI2023
        .lines()
        .position(|l| l.contains(r#"set  = { rho_v = "0.6""#))
        .unwrap();
    let col = LI2023.lines().nth(line).unwrap().find(r#""0.6""#).unwrap() + 1;
    assert_eq!(
        (e.line, e.col, e.field.as_str()),
        (line + 1, col, "faults.windows[0].set.rho_v"),
        "{e}"
    );
}

#[test]
fn an_initial_pose_outside_the_constraints() {
    let text = edited(
        "x0     = [-4.0, -2.0, -8.2, -6.0]",
        "x0     = [-6.0, -2.0, -8.2, -6.0]",
    );
    let s = Spec::parse(&text, "edited.toml").unwrap();
    let model = aftc_core::program::Interp::new(aftc_core::program::Program::new(&s).unwrap());
    let p = s.param_table(None, &[]).unwrap();
    let e = simulate(&s, &model, &p.values, &Settings::from_spec(&s), &mut |_| {}).unwrap_err();
    let SimError::Initial(msg) = e else {
        panic!("expected an initial-state error, got {e}")
    };
    assert!(msg.contains("robot 1") && msg.contains("`s_l`"), "{msg}");
}

#[test]
fn a_non_positive_step() {
    let s = Spec::default_spec().unwrap();
    let p = s.param_table(None, &[]).unwrap();
    let st = Settings {
        integrator: Integrator::Rk4 { dt: 0.0 },
        ..Settings::from_spec(&s)
    };
    let e = simulate(&s, &li2023::Model, &p.values, &st, &mut |_| {}).unwrap_err();
    assert!(
        matches!(e, SimError::Setting(ref m) if m.contains("dt must be positive")),
        "{e}"
    );
}

/// RK4 steps that do not divide the output interval (the run would cut them to land on
/// each output instant, and not be the fixed-step method it reports) are refused, with
/// steps that fit; steps that fit, down to rounding, run.
#[test]
fn a_step_that_does_not_divide_the_output_interval() {
    let s = Spec::default_spec().unwrap();
    let p = s.param_table(None, &[]).unwrap();
    let run = |dt: f64| {
        let st = Settings {
            integrator: Integrator::Rk4 { dt },
            t_end: 0.02,
            ..Settings::from_spec(&s)
        };
        simulate(&s, &li2023::Model, &p.values, &st, &mut |_| {})
    };
    for (dt, hint) in [(0.003, "e.g. 0.0025 or 0.002"), (0.015, "e.g. 0.01")] {
        let e = run(dt).unwrap_err();
        assert!(
            matches!(e, SimError::Setting(ref m) if m.contains("not a whole number") && m.contains(hint)),
            "{dt}: {e}"
        );
    }
    for dt in [0.01, 0.0025, 0.01 / 3.0, 1e-3] {
        assert!(run(dt).is_ok(), "{dt}");
    }
}

#[test]
fn a_set_of_an_unknown_name() {
    let s = Spec::default_spec().unwrap();
    let e = s.param_table(None, &[("lam_l2".into(), 1.0)]).unwrap_err();
    assert!(
        matches!(e, OverrideError::UnknownParam { ref hint, .. } if hint.contains("did you mean")),
        "{e}"
    );
    let e = s.param_table(None, &[("l_min".into(), 6.0)]).unwrap_err();
    assert!(
        matches!(e, OverrideError::Requirement(ref m) if m.contains("distance_range")
            && m.contains("with the values set (the requirement is at li2023.toml:74)")),
        "{e}"
    );
    let e = s.param_table(Some("fast"), &[]).unwrap_err();
    assert!(matches!(e, OverrideError::UnknownMode { .. }), "{e}");
}

#[test]
fn a_model_of_another_spec_is_refused() {
    let text = edited(
        "lam_l1   = { value = 0.2, eq = \"27\" }",
        "lam_l1   = { value = 0.2, eq = \"27\" }\nextra = 1.0",
    );
    let s = Spec::parse(&text, "edited.toml").unwrap();
    let p = s.param_table(None, &[]).unwrap();
    let e = simulate(
        &s,
        &li2023::Model,
        &p.values,
        &Settings::from_spec(&s),
        &mut |_| {},
    )
    .unwrap_err();
    assert!(matches!(e, SimError::Fingerprint { .. }), "{e}");
}

/// A `domain` or `bound` on a state is refused where it is written (the simulator checks
/// signals: a state's constraint would go unchecked), with the signal to write instead.
#[test]
fn a_constraint_on_a_state_is_refused_with_the_signal_to_write() {
    let rate = r#"rate = "lam_vj1*(signed(Delta_l, absd)/Phi_l + signed(Delta_psi, absd)/(Phi_psi*l)) - lam_vj2*vhat" }"#;
    for key in ["domain", "bound"] {
        let with = rate.replace(" }", &format!(", {key} = \"(-5, 5)\" }}"));
        let e = spec_error(&edited(rate, &with));
        assert_eq!(e.field, format!("controller.states.vhat.{key}"), "{e}");
        assert!(
            e.message.contains(&format!(
                "`vhat_{key} = {{ body = \"vhat\", {key} = \"(-5, 5)\" }}`"
            )),
            "{e}"
        );
    }
}
