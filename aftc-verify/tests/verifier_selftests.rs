//! Self-tests of the claim verifier: false claims come out `falsified` with a point that
//! breaks them when re-evaluated by hand, true ones `certified`, a corrupted certificate is
//! rejected by the a-posteriori check, and ill-posed claims are `inconclusive` with the reason.

use aftc_core::spec::Spec;
use aftc_verify::check;
use aftc_verify::claim::{Problem, Proof, Settings, Status};
use aftc_verify::sos::{CertBody, Method};
use aftc_verify::verify::{
    ClaimReport, check_claim, expectation_met, selects, verify_claim, verify_spec,
};

/// A minimal spec (parameters and a function, no system) to which claims are appended.
const HEAD: &str = r#"
[meta]
name = "selftest"
title = "verifier self-tests"
source = "aftc-verify tests"

[params]
k = 2.0
kappa = 0.25

[functions]
barrier = { args = ["s", "s_hi", "s_lo"], body = "s*s_hi*s_lo/((s_hi - s)*(s + s_lo))" }
"#;

fn text(claims: &str) -> String {
    format!("{HEAD}\n{claims}")
}

fn spec(claims: &str) -> Spec {
    Spec::parse(&text(claims), "selftest.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// The report of the spec's only claim (one instance).
fn report_with(claims: &str, s: &Settings) -> (Spec, ClaimReport) {
    let sp = spec(claims);
    let mut r = verify_claim(&sp, 0, s);
    assert_eq!(r.len(), 1);
    (sp, r.remove(0))
}

fn report(claims: &str) -> (Spec, ClaimReport) {
    report_with(claims, &Settings::default())
}

/// Re-evaluates both sides at the counterexample with `Graph::eval` of the claim as written
/// (parameters at the instance's follower) and checks that the relation fails there.
fn assert_breaks(sp: &Spec, r: &ClaimReport) {
    assert_eq!(r.verdict.status, Status::Falsified, "{}", r.details());
    let c = r.verdict.counterexample.as_ref().unwrap();
    let claim = &sp.claims[r.index];
    let follower = r
        .followers
        .first()
        .and_then(|&f| sp.follower_index(f))
        .unwrap_or(0);
    // The claim as derived from the spec (signals inlined, `dot()` taken), evaluated in
    // plain f64 at the reported point, apart from the verifier's exact confirmation.
    let table = sp.param_table(claim.mode.as_deref(), &[]).unwrap();
    let p = Problem::new(sp, claim, follower, &table.values[follower]).unwrap();
    assert_eq!(p.domain.names(), r.variables);
    let (lhs, rhs) = p.eval_sides(&c.point);
    assert!(lhs.is_finite() && rhs.is_finite(), "{lhs} {rhs}");
    assert!(
        !claim.rel.holds(lhs, rhs),
        "the point does not break the claim: {lhs} vs {rhs}"
    );
    // A point of a linked problem is lifted (its eliminated variable computed in f64).
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0);
    assert!(
        near(lhs, c.lhs) && near(rhs, c.rhs),
        "{:?}",
        (lhs, rhs, c.lhs, c.rhs)
    );
}

const FORTY_FOUR: &str = r#"
lhs = "-lam*s^2*sh*sl*(sh*sl + s^2)/((sh - s)^2*(s + sl)^2)"
rhs = "-lam*barrier(s, sh, sl)^2"
domain = { lam = "(0, 10]", sh = "(0, 10]", sl = "(0, 10]", s = "(-sl, sh)" }
"#;

#[test]
fn reversed_44_is_falsified() {
    let (sp, r) = report(&format!(
        "[[claims]]\neq = \"44r\"\nrel = \">=\"\n{FORTY_FOUR}"
    ));
    assert_breaks(&sp, &r);
}

#[test]
fn tanh_fact_with_a_quarter_is_falsified() {
    for domain in [
        r#"{ b = "[-10, 10]", chi = "[0.1, 10]" }"#,
        r#"{ b = "(-inf, inf)", chi = "(0, inf)" }"#,
    ] {
        let (sp, r) = report(&format!(
            "[[claims]]\neq = \"tanh\"\nlhs = \"abs(b) - b*tanh(b/chi)\"\nrhs = \"kappa*chi\"\ndomain = {domain}\n"
        ));
        assert_breaks(&sp, &r);
        let c = r.verdict.counterexample.as_ref().unwrap();
        let y = c.point[0] / c.point[1];
        assert!(
            (0.2..1.5).contains(&y),
            "y(1 − tanh y) > 1/4 only near y = 0.64: {y}"
        );
    }
}

#[test]
fn polynomial_negative_inside_its_box_is_falsified() {
    let (sp, r) = report(
        "[[claims]]\neq = \"p\"\nlhs = \"x^4 - 2*x^2 + 0.9\"\nrel = \">=\"\nrhs = \"0\"\ndomain = { x = \"[-2, 2]\" }\n",
    );
    assert_breaks(&sp, &r);
    let x = r.verdict.counterexample.as_ref().unwrap().point[0];
    assert!((0.7..1.3).contains(&x.abs()), "{x}");
}

#[test]
fn true_claims_are_certified() {
    let claims = [
        ("x^4 - 2*x^2 + 1", "0", r#"{ x = "[-2, 2]" }"#, "bernstein"),
        (
            "(x + y)^2/4",
            "x*y",
            r#"{ x = "[0, 4]", y = "[0, 4]" }"#,
            "quadratic form",
        ),
    ];
    for (lhs, rhs, domain, method) in claims {
        let (_, r) = report(&format!(
            "[[claims]]\neq = \"t\"\nlhs = \"{lhs}\"\nrel = \">=\"\nrhs = \"{rhs}\"\ndomain = {domain}\n"
        ));
        assert_eq!(r.verdict.status, Status::Certified, "{}", r.details());
        assert!(r.method.contains(method), "{}", r.details());
    }
    let (_, r) = report(&format!("[[claims]]\neq = \"44\"\n{FORTY_FOUR}"));
    assert_eq!(r.verdict.status, Status::Certified, "{}", r.details());
    assert!(r.method.contains("sign analysis"), "{}", r.method);
    assert!(
        r.verdict.uncovered.is_empty(),
        "open ends are handled exactly"
    );
}

/// Settings that skip the exact analysis and try only `method`.
fn only(method: Method) -> Settings {
    Settings {
        structural: false,
        methods: vec![method],
        ..Settings::default()
    }
}

#[test]
fn solver_certificates_are_found_and_checked() {
    let am_gm = "[[claims]]\neq = \"amgm\"\nlhs = \"(x + y)^2/4\"\nrel = \">=\"\nrhs = \"x*y\"\ndomain = { x = \"[0, 4]\", y = \"[0, 4]\" }\n";
    let (_, r) = report_with(am_gm, &only(Method::Sdsos));
    assert_eq!(r.verdict.status, Status::Certified, "{}", r.details());
    assert!(
        matches!(&r.verdict.proofs[..], [Proof::Certificate { method, .. }] if method == "sdsos")
    );
    let (_, r) = report_with(am_gm, &only(Method::Bernstein));
    assert_eq!(
        r.verdict.status,
        Status::Inconclusive,
        "zeros on the diagonal: {}",
        r.details()
    );
    let positive = "[[claims]]\neq = \"q\"\nlhs = \"x^2 + x*y + y^2 - x + 1\"\nrel = \">\"\nrhs = \"0\"\ndomain = { x = \"[-1, 2]\", y = \"[-1.5, 0.5]\" }\n";
    let lp = Settings {
        degree: 8,
        ..only(Method::Handelman)
    };
    let (_, r) = report_with(positive, &lp);
    assert_eq!(r.verdict.status, Status::Certified, "{}", r.details());
    assert!(
        matches!(&r.verdict.proofs[..], [Proof::Certificate { method, margin, .. }] if method == "handelman" && *margin > 0.0)
    );
}

#[cfg(feature = "sdp")]
#[test]
fn full_sos_certifies_am_gm_on_a_non_square_box() {
    let am_gm = "[[claims]]\neq = \"amgm\"\nlhs = \"(x + y)^2/4\"\nrel = \">=\"\nrhs = \"x*y\"\ndomain = { x = \"[0, 2]\", y = \"[0, 3]\" }\n";
    let (_, r) = report_with(am_gm, &only(Method::Sos));
    assert_eq!(r.verdict.status, Status::Certified, "{}", r.details());
    let (_, r) = report_with(am_gm, &only(Method::Sdsos));
    assert_eq!(r.verdict.status, Status::Inconclusive, "{}", r.details());
}

#[test]
fn a_corrupted_certificate_is_rejected() {
    let well = "[[claims]]\neq = \"w\"\nlhs = \"x^4 - 2*x^2 + 1\"\nrel = \">=\"\nrhs = \"0\"\ndomain = { x = \"[-2, 2]\" }\n";
    let (_, r) = report_with(well, &only(Method::Bernstein));
    assert_eq!(r.verdict.status, Status::Certified, "{}", r.details());
    let cert = &r.verdict.certificates[0];
    assert!(check::check(&cert.poly, &cert.bx, cert, false).is_ok());
    let mut bad = cert.clone();
    let CertBody::Bernstein { patches } = &mut bad.body else {
        panic!("{:?}", bad.body)
    };
    patches[0].coeffs[1] += aftc_verify::poly::exact(0.5);
    assert!(check::check(&bad.poly, &bad.bx, &bad, false).is_err());
}

#[test]
fn an_unbounded_domain_is_inconclusive_with_the_reason() {
    let (_, r) = report(
        "[[claims]]\neq = \"u\"\nlhs = \"x^4 - 2*x^2 + 1\"\nrel = \">=\"\nrhs = \"0\"\ndomain = { x = \"(-inf, inf)\" }\n",
    );
    assert_eq!(r.verdict.status, Status::Inconclusive, "{}", r.details());
    let reason = r.verdict.reason.as_deref().unwrap_or("");
    assert!(reason.contains("unbounded domain"), "{reason}");
}

#[test]
fn open_ends_are_covered_or_the_strip_is_reported() {
    let (_, r) = report(
        "[[claims]]\neq = \"o\"\nlhs = \"x\"\nrel = \"<\"\nrhs = \"1\"\ndomain = { x = \"(0, 1)\" }\n",
    );
    assert_eq!(r.verdict.status, Status::Certified, "{}", r.details());
    assert!(r.verdict.uncovered.is_empty());
    // The interval search covers the closed box where the claim is defined there.
    let (_, r) = report(
        "[[claims]]\neq = \"e\"\nlhs = \"exp(x)\"\nrel = \">\"\nrhs = \"x\"\ndomain = { x = \"(0, 1)\" }\n",
    );
    assert_eq!(r.verdict.status, Status::Certified, "{}", r.details());
    assert!(r.verdict.uncovered.is_empty(), "{}", r.details());
    // 1/x is undefined at the excluded end 0 and sin(1/x) oscillates toward it: the
    // search closes in on it and leaves a strip, which is a weaker status than `certified`.
    let (sp, r) = report(
        "[[claims]]\neq = \"s\"\nexpect = \"holds\"\nlhs = \"tanh(1/x) + sin(1/x)/4\"\nrel = \">\"\nrhs = \"0\"\ndomain = { x = \"(0, 1]\" }\n",
    );
    assert_eq!(r.verdict.status, Status::CertifiedExcept, "{}", r.details());
    assert!(
        r.verdict
            .uncovered
            .iter()
            .any(|u| u.contains("excluded lower end"))
    );
    assert!(
        expectation_met(&r).is_err(),
        "`holds` needs the whole domain"
    );
    let _ = sp;
}

#[test]
fn assumptions_bound_the_domain() {
    let young = r#"[[claims]]
eq = "y"
lhs = "-za*adot"
rhs = "gam*za^2/2 + abar^2/(2*gam)"
domain = { za = "[-10, 10]", adot = "[-10, 10]", abar = "[0, 10]", gam = "(0, 10]" }
"#;
    let (sp, r) = report(young);
    assert_breaks(&sp, &r);
    let (_, r) = report(&format!("{young}assume = [\"abs(adot) <= abar\"]\n"));
    assert_eq!(r.verdict.status, Status::Certified, "{}", r.details());
}

#[test]
fn check_claim_fails_with_the_breaking_point() {
    let claims = format!(
        "[[claims]]\neq = \"44\"\nexpect = \"holds\"\n{FORTY_FOUR}\n[[claims]]\neq = \"44r\"\nexpect = \"holds\"\nrel = \">=\"\n{FORTY_FOUR}\n[[claims]]\neq = \"44f\"\nexpect = \"fails\"\nrel = \">=\"\n{FORTY_FOUR}"
    );
    let t = text(&claims);
    assert!(check_claim(&t, "selftest.toml", 0).is_ok());
    let e = check_claim(&t, "selftest.toml", 1).unwrap_err();
    assert!(
        e.contains("expected `holds`, found `falsified`") && e.contains("breaks at: lam = "),
        "{e}"
    );
    assert!(check_claim(&t, "selftest.toml", 2).is_ok());
    assert!(check_claim(&t, "selftest.toml", 3).is_err());
}

/// A claim without an expectation (`expect` left out, or `"unknown"`) is reported, never
/// counted as met: the CLI's run still meets its expectations, but a test of it fails
/// instead of passing whatever the verdict.
#[test]
fn a_claim_without_an_expectation_passes_no_test() {
    let claims = format!("[[claims]]\neq = \"44\"\n{FORTY_FOUR}");
    let e = check_claim(&text(&claims), "selftest.toml", 0).unwrap_err();
    assert!(
        e.contains("gives nothing to check (found `certified`)"),
        "{e}"
    );
    let r = verify_spec(&spec(&claims), None, &Settings::default(), &|_| {});
    assert!(r.all_met());
    assert!(expectation_met(&r.claims[0]).is_err());
    let table = r.table();
    assert!(
        table.contains("0/1 claims meet their expectation (1 without one"),
        "{table}"
    );
    let json = serde_json::to_string(&r).unwrap();
    assert!(
        json.contains(r#""expect":"unknown","enough":"certified""#),
        "{json}"
    );
}

/// `--claim`'s forms: an equation number, a part of a name, or `=NAME`, a whole name.
#[test]
fn a_claim_filter_selects_by_number_part_or_whole_name() {
    let sp = spec(&format!(
        "[[claims]]\neq = \"44\"\nname = \"kbar1 + kbar2\"\n{FORTY_FOUR}\n[[claims]]\neq = \"44b\"\nname = \"Kbar1 + kbar2, squared\"\n{FORTY_FOUR}"
    ));
    let chosen = |f: &str| -> Vec<&str> {
        sp.claims
            .iter()
            .filter(|c| selects(c, f))
            .filter_map(|c| c.eq.as_deref())
            .collect()
    };
    assert_eq!(chosen("kbar1 +"), ["44", "44b"]);
    assert_eq!(chosen("=kbar1 + kbar2"), ["44"]);
    assert_eq!(chosen("= KBAR1 + kbar2, squared"), ["44b"]);
    assert_eq!(chosen("44"), ["44"]);
    assert!(chosen("=kbar1 +").is_empty());
}

#[test]
fn reports_serialize_and_tabulate() {
    let sp = spec(&format!(
        "[[claims]]\neq = \"44\"\nexpect = \"fails\"\n{FORTY_FOUR}"
    ));
    let r = verify_spec(&sp, None, &Settings::default(), &|_| {});
    assert!(!r.all_met() && expectation_met(&r.claims[0]).is_err());
    let json = serde_json::to_string(&r).unwrap();
    assert!(
        json.contains(r#""status":"certified""#) && json.contains(r#""kind":"sign""#),
        "{json}"
    );
    assert!(r.table().contains("certified (!)"), "{}", r.table());
}

/// An interrupt raised as the first claim starts: the claims that started end
/// `inconclusive` naming the interruption (or `falsified`: a counterexample found before
/// the first check stands), the others are listed as not run, and the run does not meet
/// its expectations.
#[test]
fn an_interrupted_run_says_what_it_did_not_verify() {
    let sp = Spec::default_spec().unwrap();
    let s = Settings::default();
    let r = verify_spec(&sp, None, &s, &|_| s.interrupt.raise());
    assert!(r.interrupted && !r.all_met());
    assert!(
        !r.not_run.is_empty() && !r.claims.is_empty(),
        "{}",
        r.table()
    );
    let cut = |c: &&ClaimReport| {
        c.verdict.status == Status::Inconclusive && c.details().contains("interrupted in ")
    };
    for c in &r.claims {
        assert!(
            cut(&c) || c.verdict.status == Status::Falsified,
            "{}",
            c.details()
        );
    }
    assert!(r.claims.iter().any(|c| cut(&c)), "{}", r.table());
    let started: std::collections::BTreeSet<usize> = r.claims.iter().map(|c| c.index).collect();
    assert_eq!(started.len() + r.not_run.len(), sp.claims.len());
    assert!(r.table().contains("INTERRUPTED"), "{}", r.table());
}

#[test]
fn the_paper_claims_expected_to_fail_break_at_their_points() {
    let sp = Spec::default_spec().unwrap();
    let fails: Vec<usize> = (0..sp.claims.len())
        .filter(|&i| sp.claims[i].expect == aftc_core::spec::Expect::Fails)
        .collect();
    assert!(fails.len() >= 4, "{fails:?}");
    for i in fails {
        for r in verify_claim(&sp, i, &Settings::default()) {
            assert_breaks(&sp, &r);
        }
    }
}

/// A claim over linked variables (`z1` is defined from `x1` and `t`): points of the
/// independent box that the link excludes must never be reported as counterexamples, and
/// a claim false on the linked points is falsified at a point that satisfies the link.
#[test]
fn points_of_linked_claims_satisfy_the_links() {
    let base = include_str!("../../aftc-core/specs/tee2009.toml");
    let claim = |name: &str, rhs: &str| {
        format!(
            "\n[[claims]]\neq = \"link\"\nname = \"{name}\"\nlhs = \"abs(y)\"\nrel = \"<\"\nrhs = \"{rhs}\"\n\
             domain = {{ t = \"[0, 12]\", x1 = \"[-k_c, k_c]\", z1 = \"(-k_b, k_b)\" }}\n"
        )
    };
    let text = format!(
        "{base}{}{}",
        claim("true", "k_c"),
        claim("false", "0.9*k_c")
    );
    let sp = Spec::parse(&text, "linked.toml").unwrap_or_else(|e| panic!("{e}"));
    let n = sp.claims.len();
    let holds = verify_claim(&sp, n - 2, &Settings::default()).remove(0);
    // |x1| = |z1 + y_d| < k_b + A_0 = k_c on every linked point; the corner x1 = -k_c of
    // the independent box breaks it but is not reachable.
    assert_ne!(
        holds.verdict.status,
        Status::Falsified,
        "{}",
        holds.details()
    );
    let fails = verify_claim(&sp, n - 1, &Settings::default()).remove(0);
    assert_breaks(&sp, &fails);
    let c = fails.verdict.counterexample.as_ref().unwrap();
    let at = |v: &str| c.point[fails.variables.iter().position(|n| n == v).unwrap()];
    let link = at("z1") + 0.5 * at("t").sin();
    assert!((at("x1") - link).abs() < 1e-12, "{:?}", c.point);
}

/// A plant `ẋ = eps − (3x − 1)²` (one state, a signal `e = 2x + 1`), with `claims`.
fn plant_spec(eps: &str, claims: &str) -> Spec {
    let text = format!(
        r#"
[meta]
name = "rising"
title = "a state that rises by eps at x = 1/3"
source = "aftc-verify tests"

[params]
eps = "{eps}"
x_0 = 0.5

[plant.states]
x = {{ init = "x_0", rate = "eps - (3*x - 1)^2 + u" }}

[controller]
measures = ["x"]

[controller.signals]
e = {{ body = "2*x + 1" }}
q = {{ body = "1/x" }}

[controller.outputs]
u = {{ body = "0" }}
{claims}"#
    );
    Spec::parse(&text, "rising.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// A claim that names a signal or a `let` is undefined wherever that definition is, even
/// where its sides, as lowered, no longer hold it (`0*q` is the constant 0): such claims are
/// falsified at the point, never certified; where the definition is defined they hold.
#[test]
fn cancelled_definitions_keep_their_domain() {
    let claim = |lhs: &str, x: &str, lets: &str, expect: &str| {
        format!(
            "[[claims]]\neq = \"c\"\nexpect = \"{expect}\"\nlhs = \"{lhs}\"\nrhs = \"1\"\n{lets}domain = {{ x = \"{x}\" }}\n"
        )
    };
    let lets = "let = { r = \"ln(x)\", a = \"0*r + 1\" }\n";
    let cases = [
        ("0*q", ""),
        ("q - q", ""),
        ("q^0", ""),
        ("0*r", lets),
        ("a - a", lets),
        ("0*dot(q)", ""),
    ];
    for (lhs, l) in cases {
        for (x, expect, status) in [
            ("[-1, 1]", "fails", Status::Falsified),
            ("[1, 2]", "holds", Status::Certified),
        ] {
            let sp = plant_spec("1", &claim(lhs, x, l, expect));
            let r = &verify_claim(&sp, 0, &Settings::default())[0];
            assert_eq!(r.verdict.status, status, "{lhs} on {x}:\n{}", r.details());
        }
    }
}

/// Claims on `e = 2x + 1 > 0` whose time derivative `2ẋ` is in the claim, next to an `|X|`
/// of the same `X`: written out, as a `let`, as a signal, inside and outside the `dot()`.
const DOT_NEXT_TO_ABS: [(&str, &str); 7] = [
    ("dot(abs(2*x + 1))", "0"),
    ("dot(abs(e))", "0"),
    ("dot(V)", "1e-60*abs(V)"),
    ("dot(e)", "1e-60*abs(e)"),
    ("dot(2*x + 1)", "1e-60*abs(2*x + 1)"),
    ("abs(e)*dot(e)", "0"),
    ("dot(e^2) + abs(e^2)", "abs(e^2)"),
];

/// Each claim of [`DOT_NEXT_TO_ABS`] over `x ∈ [0, 1]` with `eps`, verified.
fn dot_next_to_abs(eps: &str) -> Vec<(String, Status)> {
    DOT_NEXT_TO_ABS
        .iter()
        .map(|(lhs, rhs)| {
            let claim = format!(
                "[[claims]]\neq = \"d\"\nname = \"d\"\nlet = {{ V = \"(2*x + 1)^2\" }}\n\
                 lhs = \"{lhs}\"\nrhs = \"{rhs}\"\ndomain = {{ t = \"[0, 1]\", x = \"[0, 1]\" }}\n"
            );
            let sp = plant_spec(eps, &claim);
            let r = verify_claim(&sp, 0, &Settings::default());
            (format!("{lhs} <= {rhs}"), r[0].verdict.status)
        })
        .collect()
}

/// The generalization of `|X|` (a fresh variable for `X`) is sound point by point only: it
/// must leave what is inside a `dot()` alone, where `dot(w)` of a fresh `w` would be 0. With
/// `ẋ = 1e-40 > 0` at `x = 1/3` (no f64 is there, so only a proof can decide) every claim is
/// false; with `ẋ < 0` everywhere every claim is true and certified, so the family tells.
#[test]
fn time_derivatives_are_not_generalized_away() {
    for (claim, status) in dot_next_to_abs("1e-40") {
        let certified = matches!(status, Status::Certified | Status::CertifiedExcept);
        assert!(!certified, "{claim} is false at x = 1/3 but {status:?}");
    }
    for (claim, status) in dot_next_to_abs("-1") {
        assert_eq!(status, Status::Certified, "{claim} with ẋ < 0");
    }
}

/// A `with` whose values lead back to a name they replace (here through the signal `e`)
/// cannot be substituted to an end: the claim is refused, naming it, where an acyclic
/// `with` over the same names is derived.
#[test]
fn a_cyclic_with_is_refused() {
    let reason = |with: &str| {
        let claim = format!(
            "[[claims]]\neq = \"w\"\nname = \"w\"\nlhs = \"dot(x)\"\nrhs = \"1\"\n\
             with = {with}\ndomain = {{ t = \"[0, 1]\", x = \"[0, 1]\" }}\n"
        );
        let r = verify_claim(&plant_spec("1", &claim), 0, &Settings::default());
        r[0].verdict.reason.clone().unwrap_or_default()
    };
    for cyclic in [r#"{ u = "e", e = "u + 1" }"#, r#"{ u = "u + 1" }"#] {
        let why = reason(cyclic);
        assert!(why.contains("`with` does not end"), "{cyclic}: {why}");
    }
    let why = reason(r#"{ u = "e", e = "x + 1" }"#);
    assert!(!why.contains("does not end"), "{why}");
}

/// A plant `ẋ = u − (3x − 1)²` whose law `u = s`, `s = eps2 − eps`, is `eps` while the
/// parameter `eps2 = 2 eps` follows `eps`; with `claims`.
fn with_spec(claims: &str) -> Spec {
    let text = format!(
        r#"
[meta]
name = "fixed"

[params]
eps = 1.0
eps2 = "2*eps"

[plant.states]
x = {{ init = "0.5", rate = "u - (3*x - 1)^2" }}

[controller]
measures = ["x"]

[controller.signals]
s = "eps2 - eps"

[controller.outputs]
u = "s"
{claims}"#
    );
    Spec::parse(&text, "fixed.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// `with` on a parameter reaches every place the parameter occurs: the law `u`, through
/// the signal `s` and the parameter `eps2` defined from it, hence the plant's rate that
/// `dot(x)` reads, and the claim's sides. With the spec's `eps = 1`, `ẋ <= −1` is false at
/// `x = 1/3`; with `eps = −1` substituted everywhere it holds (`u = −1`). A `with` that
/// left the spec's value in the law (`u = 1`), or missed `eps2` (`u = 3`), falsifies it.
#[test]
fn with_on_a_parameter_reaches_the_laws_the_rates_and_other_parameters() {
    let with = "with = { eps = \"-1\" }\n";
    let cases = [
        ("dot(x)", "-1", with, Status::Certified),
        ("dot(x)", "-1", "", Status::Falsified),
        ("dot(x)", "-1.5", with, Status::Falsified),
        ("dot(x) - eps", "0", with, Status::Certified),
        ("u", "-1", with, Status::Certified),
        ("-1", "u", with, Status::Certified),
    ];
    for (lhs, rhs, with, want) in cases {
        let claim = format!(
            "[[claims]]\neq = \"w\"\nlhs = \"{lhs}\"\nrhs = \"{rhs}\"\n{with}domain = {{ x = \"[0, 1]\" }}\n"
        );
        let sp = with_spec(&claim);
        let r = verify_claim(&sp, 0, &Settings::default());
        assert_eq!(r[0].verdict.status, want, "{claim}{}", r[0].details());
    }
}

/// `rel = "="` claims an identity: certified when both `<=` and `>=` are, falsified (with a
/// point that breaks it) where either half fails. `eq` may be left out, and a one-point
/// domain `[a, a]` fixes its variable at `a` exactly, where no f64 interval holds `0.3`.
#[test]
fn identities_one_point_domains_and_claims_without_eq() {
    let claim = |lhs: &str, rhs: &str, domain: &str| {
        format!("[[claims]]\nlhs = \"{lhs}\"\nrel = \"=\"\nrhs = \"{rhs}\"\ndomain = {domain}\n")
    };
    let cases = [
        (
            "(x + 1)^2",
            "x^2 + 2*x + 1",
            "{ x = \"[-3, 3]\" }",
            Status::Certified,
        ),
        (
            "(x + 1)^2",
            "x^2 + 2*x",
            "{ x = \"[-3, 3]\" }",
            Status::Falsified,
        ),
        ("k*x", "2*x", "{ x = \"[-3, 3]\" }", Status::Certified),
        (
            "x*a",
            "x*3/10",
            "{ x = \"[-3, 3]\", a = \"[0.3, 0.3]\" }",
            Status::Certified,
        ),
        (
            "x*a",
            "x*0.3000001",
            "{ x = \"[-3, 3]\", a = \"[0.3, 0.3]\" }",
            Status::Falsified,
        ),
    ];
    for (lhs, rhs, domain, want) in cases {
        let text = claim(lhs, rhs, domain);
        let (sp, r) = report(&text);
        assert_eq!(r.verdict.status, want, "{text}{}", r.details());
        assert_eq!(sp.claims[0].eq, None);
        if want == Status::Falsified {
            assert_breaks(&sp, &r);
        }
    }
}
