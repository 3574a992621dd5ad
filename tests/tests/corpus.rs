//! The literature corpus (`aftc-core/specs/<author><year>.toml`, li2023 aside): controllers
//! of other papers, each with its main Lyapunov inequality, its lemmas and false variants
//! as claims whose ground truth `aftc-core/specs/truth/<name>.py` establishes without aftc
//! (sympy, mpmath). For each spec:
//!
//! - its generated code builds (`controller!`) and runs its scenario to the end with the
//!   interpreter's trace;
//! - every claim is verified with a budget of steps (the same verdict on any machine and
//!   load: [`STEPS`]), and its verdict is held against the claim's `expect`, which is what
//!   the truth script says. A verdict that contradicts it (a false claim certified, a true
//!   one falsified) fails the test always. A true claim not yet certified, or a false one
//!   not yet falsified, fails it unless [`GAPS`] lists it with the verdict it gets today;
//!   a listed claim that meets its expectation fails the test too, so the list (and
//!   `corpus-status.md` in the notes) shrinks as the verifier learns.

use aftc_core::program::{Interp, Program};
use aftc_core::rt::Model;
use aftc_core::sim::{Run, Settings, simulate};
use aftc_core::spec::Spec;
use aftc_verify::budget::Budget;
use aftc_verify::claim::Status;
use aftc_verify::verify::{ClaimReport, expectation_met, verify_spec};

aftc_macros::controller!("../aftc-core/specs/bechlioulis2008.toml");
aftc_macros::controller!("../aftc-core/specs/bechlioulis2014.toml");
aftc_macros::controller!("../aftc-core/specs/ilchmann2002.toml");
aftc_macros::controller!("../aftc-core/specs/jin2013.toml");
aftc_macros::controller!("../aftc-core/specs/kanayama1990.toml");
aftc_macros::controller!("../aftc-core/specs/krstic1992.toml");
aftc_macros::controller!("../aftc-core/specs/swaroop2000.toml");
aftc_macros::controller!("../aftc-core/specs/tee2009.toml");
aftc_macros::controller!("../aftc-core/specs/tee2011.toml");
aftc_macros::controller!("../aftc-core/specs/tee2012.toml");

/// Each claim's budget in the verifier's steps (its budget checks): about 10 s of one core
/// unloaded (the target of issue 23: no claim over 10 s), but independent of the machine.
const STEPS: u64 = 400_000;

/// The claims whose verdict does not meet their truth today: `(spec, claim name, verdict)`.
/// Each is a true claim the verifier does not certify, or a false one it does not falsify.
const GAPS: &[(&str, &str, &str)] = &[
    ("bechlioulis2008", "lemma: eps^2 >= xi^2", "inconclusive"),
    (
        "bechlioulis2008",
        "lemma: the transformation keeps the error inside the funnel",
        "inconclusive",
    ),
    (
        "ilchmann2002",
        "main inequality: dV/dt <= |w| F_b/(psi (1 - w^2)) - g_lo w^2/(1 - w^2)^2",
        "inconclusive",
    ),
    (
        "bechlioulis2014",
        "main inequality: dV/dt <= 2|eps| (F_bar - k g_lo |eps|)/(rho (1 - xi^2))",
        "inconclusive",
    ),
    (
        "bechlioulis2014",
        "lemma: xi ln((1 + xi)/(1 - xi)) >= 2 xi^2",
        "inconclusive",
    ),
    (
        "bechlioulis2014",
        "lemma: eps^2 >= 4 xi^2 (V >= 2 xi^2)",
        "inconclusive",
    ),
    (
        "jin2013",
        "exponential rate: dV2/dt <= -2 min(kap_1, kap_2) V2",
        "inconclusive",
    ),
    (
        "jin2013",
        "the barrier keeps the output constraint",
        "certified-except",
    ),
    (
        "jin2013",
        "tan-type barrier <= (z^2/2) sec^2(pi z^2/(2k^2))",
        "inconclusive",
    ),
    (
        "swaroop2000",
        "main inequality: dV/dt <= -(K1-1) S1^2 - (K2-1/2) S2^2 - (1/tau - 1/2 - M^2/2) y^2 + 1/2",
        "inconclusive",
    ),
    (
        "tee2011",
        "first step: dV1/dt <= -kap_1 z1^2/(k_q^2 - z1^2) + g1 z1 z2/(k_q^2 - z1^2)",
        "inconclusive",
    ),
    (
        "tee2011",
        "first step with the virtual control met (x2 = alpha1)",
        "inconclusive",
    ),
    (
        "tee2011",
        "second step: dV2/dt <= -kap_1 z1^2/(k_q^2 - z1^2) - kap_2 z2^2",
        "inconclusive",
    ),
    (
        "tee2011",
        "exponential rate: dV2/dt <= -2 min(kap_1, kap_2) V2",
        "inconclusive",
    ),
    ("tee2012", "lemma: V1 >= z1^2/2", "inconclusive"),
];

/// The spec `aftc-core/specs/{name}.toml`.
fn corpus_spec(name: &str) -> Spec {
    let path = format!(
        "{}/../aftc-core/specs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Spec::from_file(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"))
}

/// The spec's scenario run with `model`.
fn scenario(spec: &Spec, model: &(dyn Model + Sync)) -> Run {
    let params = spec.param_table(None, &[]).unwrap();
    let settings = Settings::from_spec(spec);
    simulate(spec, model, &params.values, &settings, &mut |_| {}).unwrap()
}

/// The generated code and the interpreter run the whole scenario with the same trace.
fn simulates(name: &str, generated: &(dyn Model + Sync)) {
    let spec = corpus_spec(name);
    let interp = Interp::new(Program::new(&spec).unwrap());
    assert_eq!(generated.fingerprint(), interp.fingerprint(), "{name}");
    let (g, i) = (scenario(&spec, generated), scenario(&spec, &interp));
    assert!(g.stop.is_none(), "{name}: {:?}", g.stop);
    assert!(
        (g.t - spec.simulation.t_end).abs() < 1e-9,
        "{name}: stopped at {}",
        g.t
    );
    for signal in &spec.simulation.trace {
        let col = format!("{signal}_1");
        let (a, b) = (g.trace.column(&col).unwrap(), i.trace.column(&col).unwrap());
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            let tol = 1e-9 * x.abs().max(1.0);
            assert!(
                (x - y).abs() <= tol,
                "{name} {col}[{k}]: generated {x}, interpreted {y}"
            );
        }
    }
}

/// What a verdict says against the claim's truth (its `expect`): `None` when it meets it.
fn miss(r: &ClaimReport) -> Option<&'static str> {
    let st = r.verdict.status;
    match (r.expect.name(), st) {
        ("holds", Status::Falsified) => Some("wrong-falsified"),
        ("fails", Status::Certified | Status::CertifiedExcept) => Some("unsound"),
        _ if expectation_met(r).is_ok() => None,
        ("holds", _) => Some("weak"),
        _ => Some("missed"),
    }
}

/// Verifies every claim of the corpus spec `name` and holds each verdict against its truth
/// and [`GAPS`]; panics with every disagreement.
fn claims_meet_their_truth(name: &str) {
    let spec = corpus_spec(name);
    let settings = aftc_verify::claim::Settings {
        budget: Budget {
            // A backstop: a budget check after a step on a large polynomial can come late,
            // and a claim the time ends is inconclusive, as it would be on its steps.
            seconds: 60.0,
            steps: STEPS,
            ..Budget::default()
        },
        ..aftc_verify::claim::Settings::default()
    };
    let report = verify_spec(&spec, None, &settings, &|_| {});
    let mut wrong = Vec::new();
    for r in &report.claims {
        let gap = GAPS
            .iter()
            .find(|(s, c, _)| *s == name && *c == r.name)
            .map(|g| g.2);
        let found = r.verdict.status.name();
        // One row of the corpus' status table (`--nocapture` shows them).
        println!(
            "| {name} | {} | {} | {found} | {:.0} |",
            r.name,
            r.expect.name(),
            r.millis
        );
        match (miss(r), gap) {
            (Some(m @ ("unsound" | "wrong-falsified")), _) => {
                wrong.push(format!("{m}: {}\n{}", r.line(), r.details()));
            }
            (Some(m), None) => wrong.push(format!(
                "{m} (not in GAPS): `{}` expects {}, found {found}\n{}",
                r.name,
                r.expect.name(),
                r.details()
            )),
            (Some(_), Some(listed)) if listed != found => wrong.push(format!(
                "`{}`: GAPS says {listed}, found {found} (update GAPS)",
                r.name
            )),
            (None, Some(_)) => wrong.push(format!(
                "`{}` now meets its expectation ({found}): remove it from GAPS",
                r.name
            )),
            _ => {}
        }
    }
    assert!(wrong.is_empty(), "{name}:\n{}", wrong.join("\n"));
}

macro_rules! corpus {
    ($($name:ident),* $(,)?) => {
        mod simulation {
            $(
                #[test]
                fn $name() {
                    super::simulates(stringify!($name), &super::$name::Model);
                }
            )*
        }
        mod claims {
            $(
                #[test]
                fn $name() {
                    super::claims_meet_their_truth(stringify!($name));
                }
            )*
        }
    };
}

corpus!(
    bechlioulis2008,
    bechlioulis2014,
    ilchmann2002,
    jin2013,
    kanayama1990,
    krstic1992,
    swaroop2000,
    tee2009,
    tee2011,
    tee2012,
);
