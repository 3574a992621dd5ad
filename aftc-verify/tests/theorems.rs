//! Theorems as data: a chain whose steps hold is certified, a chain with a step that does
//! not hold is not (the step named, with its counterexample), a theorem's consequence is
//! computed along the scenario's run, and li2023's Theorem 1 (its first step) and tee2009's
//! theorem report the statuses their chains have.

use aftc_core::spec::Spec;
use aftc_verify::claim::{Settings, Status};
use aftc_verify::theorem::{TheoremReport, verify_theorem};
use aftc_verify::verify::verify_theorems;

/// One first-order system `x' = −k x` with a theorem whose proof is `proof` (TOML).
fn single(proof: &str, c: &str) -> String {
    format!(
        r#"
[meta]
name = "single"

[params]
k = 2.0

[plant.states]
x = {{ init = "1", rate = "u" }}

[controller]
measures = ["x"]

[controller.outputs]
u = "-k*x"

[simulation]
t_end = 2.0
dt = 0.001
output = 0.01
trace = ["x"]

[[claims]]
eq = "1"
name = "the square is at least zero"
expect = "holds"
lhs = "0"
rhs = "y^2"
domain = {{ y = "[-10, 10]" }}

[[theorems]]
name = "exponential decay"
expect = "holds"
V = {{ x2 = "x^2/2" }}
C = "{c}"
D = "0"
domain = {{ x = "[-5, 5]" }}
proof = [{proof}]
bounds = [{{ signal = "x", level = "x^2/2" }}]
"#
    )
}

fn check(text: &str) -> TheoremReport {
    let spec = Spec::parse(text, "single.toml").unwrap_or_else(|e| panic!("{e}"));
    let mut r = verify_theorem(&spec, 0, &Settings::default());
    assert_eq!(r.len(), 1, "one system: one instance");
    r.remove(0)
}

fn statuses(r: &TheoremReport) -> Vec<Status> {
    r.steps.iter().map(|s| s.status).collect()
}

#[test]
fn a_chain_whose_steps_hold_is_certified() {
    // dV/dt = −k x² <= −k x² + x² (by 0 <= y² at y = x) = −(2k − 2) V.
    let proof = r#"{ rel = "=", rhs = "-k*x^2" }, { rel = "<=", rhs = "-k*x^2 + x^2", by = [{ claim = "1", at = { y = "x" } }] }"#;
    let r = check(&single(proof, "2*k - 2"));
    assert_eq!(r.status, Status::Certified, "{}", r.table());
    assert_eq!(r.first_failing, None);
    // The end `-k*x^2 + x^2 = -C*V + D` is a check of its own, part of the last step.
    let last = r.steps.last().unwrap();
    assert!(
        last.checks.iter().any(|c| c.label == "end"),
        "{}",
        r.table()
    );
}

#[test]
fn a_wrong_identity_is_falsified_and_named() {
    let r = check(&single(r#"{ rel = "=", rhs = "-2*k*x^2" }"#, "4*k"));
    assert_eq!(r.status, Status::Falsified, "{}", r.table());
    assert_eq!(r.first_failing, Some(1));
    let failing = &r.steps[0].checks[0];
    let ce = failing.verdict.counterexample.as_ref().expect("a point");
    assert!(ce.margin < 0.0);
    assert!(r.table().contains("first failing step 1"), "{}", r.table());
}

#[test]
fn a_rate_the_chain_does_not_give_breaks_the_end() {
    // dV/dt = −k x² = −2k V: the chain's end `-k*x^2 = -C*V + D` fails for C = 3k.
    let r = check(&single(r#"{ rel = "=", rhs = "-k*x^2" }"#, "3*k"));
    assert_eq!(r.status, Status::Falsified, "{}", r.table());
    let end = r.steps[0].checks.iter().find(|c| c.label == "end").unwrap();
    assert_eq!(end.verdict.status, Status::Falsified);
}

#[test]
fn an_inline_step_that_does_not_hold_is_falsified() {
    let proof = r#"{ rel = "=", rhs = "-k*x^2" }, { rel = "<=", rhs = "-3*k*x^2" }"#;
    let r = check(&single(proof, "6*k"));
    assert_eq!(statuses(&r)[0], Status::Certified);
    assert_eq!(statuses(&r)[1], Status::Falsified, "{}", r.table());
    assert_eq!(r.first_failing, Some(2));
}

#[test]
fn the_consequence_is_the_comparison_bound_on_the_run() {
    let proof = r#"{ rel = "=", rhs = "-k*x^2" }, { rel = "<=", rhs = "-k*x^2 + x^2", by = [{ claim = "1", at = { y = "x" } }] }"#;
    let spec = Spec::parse(&single(proof, "2*k - 2"), "single.toml").unwrap();
    let r = verify_theorems(&spec, None, &Settings::default(), &|_| {});
    assert_eq!(r[0].status, Status::Certified, "{}", r[0].table());
    let c = r[0].consequence.as_ref().expect("a run");
    let robot = &c.robots[0];
    // V(0) = x0²/2, C = 2k − 2 = 2, D = 0, while x(t) = e^(−kt) gives V = e^(−4t)/2.
    assert_eq!((robot.v0, robot.c, robot.d), (0.5, 2.0, 0.0));
    let (excess, at) = robot.envelope.worst_excess;
    assert!(excess <= 0.0 && at == 0.0, "{excess} at t = {at}");
    let b = &robot.bounds[0];
    // |x| <= sqrt(2 V̄(t)) = e^(−t) at t = 2, where the run has e^(−4).
    let at_end = (-2.0_f64).exp();
    assert!((b.at_end.1 - at_end).abs() < 1e-9 && (b.at_end.0 + at_end).abs() < 1e-9);
    assert_eq!((b.outside_rows, b.vacuous_rows), (0, 0));
}

#[test]
fn a_step_may_use_only_claims_of_the_spec() {
    let proof = r#"{ rel = "<=", rhs = "0", by = ["no such claim"] }"#;
    let e = Spec::parse(&single(proof, "0"), "single.toml").unwrap_err();
    assert!(
        e.to_string().contains("no claim named `no such claim`"),
        "{e}"
    );
}

#[test]
fn tee2009s_theorem_is_certified_and_keeps_z1_inside_its_barrier() {
    let text = include_str!("../../aftc-core/specs/tee2009.toml");
    let spec = Spec::parse(text, "tee2009.toml").unwrap();
    let r = verify_theorems(&spec, None, &Settings::default(), &|_| {});
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].status, Status::Certified, "{}", r[0].table());
    let robot = &r[0].consequence.as_ref().unwrap().robots[0];
    assert!(robot.envelope.worst_excess.0 <= 1e-9, "{}", r[0].table());
    let z1 = &robot.bounds[0];
    // V(0) = V1(0) + z2(0)²/2 bounds |z1| strictly inside k_b = 0.5 on every row.
    assert!(z1.at_end.1 < 0.5 && z1.at_end.0 > -0.5, "{:?}", z1.at_end);
    assert_eq!((z1.outside_rows, z1.vacuous_rows), (0, 0));
    assert!(
        robot
            .assumptions
            .iter()
            .all(|a| a.failing == 0 && a.rows > 0)
    );
}

/// li2023's Theorem 1 (its first step) for the laws as printed and for the corrected laws,
/// per set of followers' parameters.
#[test]
fn li2023s_first_step_fails_for_the_printed_laws_and_rests_on_the_tanh_fact_when_corrected() {
    let spec = Spec::default_spec().unwrap();
    let r = verify_theorems(&spec, Some("Theorem 1"), &Settings::default(), &|_| {});
    use Status::{Certified, Falsified, Sampled};
    let (paper, corrected): (Vec<_>, Vec<_>) = r.iter().partition(|t| t.mode.is_none());
    assert_eq!((paper.len(), corrected.len()), (3, 3));
    for t in paper {
        assert_eq!(t.status, Falsified, "{}", t.table());
        // (45) along the loop and (57)–(58) with the signed Δ; the rest holds.
        let s = statuses(t);
        assert_eq!(&s[..3], [Falsified, Falsified, Certified], "{}", t.table());
        assert_eq!(&s[4..], [Certified, Certified], "{}", t.table());
    }
    for t in corrected {
        assert_eq!(t.status, Sampled, "{}", t.table());
        let s = statuses(t);
        let expected = [
            Certified, Certified, Certified, Sampled, Certified, Certified,
        ];
        assert_eq!(s, expected, "{}", t.table());
        // What is left: the tanh fact over all b, which only sampling covers.
        assert_eq!(t.first_failing, Some(4));
    }
    // C = min(2 λ_l1, 2 λ_ψ1, λ_vj2) and D = 2 κ ε + λ_vj2 v̄²/(2 λ_vj1) for follower 1.
    let robot1 = r[0].consequence.as_ref().unwrap().robots[0].clone();
    let p = |n: &str| spec.param_table(None, &[]).unwrap().values[0][spec.param_index(n).unwrap()];
    let c = (2.0 * p("lam_l1"))
        .min(2.0 * p("lam_psi1"))
        .min(p("lam_vj2"));
    let d = 2.0 * 0.2785 * p("eps") + p("lam_vj2") * 1.2_f64.powi(2) / (2.0 * p("lam_vj1"));
    assert!((robot1.c - c).abs() < 1e-12 && (robot1.d - d).abs() < 1e-12);
}
