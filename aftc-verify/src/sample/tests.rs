use super::*;
use crate::poly::Poly;
use crate::sos::examples::{double_well, negative_cap};

/// A polynomial claim `p >= 0` as an objective.
fn poly_objective(p: Poly) -> FnObjective<impl Fn(&[f64]) -> f64> {
    FnObjective {
        n_vars: p.n_vars(),
        f: move |x: &[f64]| p.eval(x).unwrap_or(f64::NAN),
    }
}

#[test]
fn negative_polynomial_is_falsified_at_its_worst_points() {
    let out = falsify(
        &poly_objective(negative_cap()),
        &[Bound::closed(0.0, 1.0)],
        &SampleSettings::default(),
    )
    .unwrap();
    let SampleOutcome::Falsified { point, margin } = out else {
        panic!("{out:?}")
    };
    // The worst points are the ends, where x(1 − x) − 0.3 = −0.3.
    assert!(
        (margin + 0.3).abs() < 1e-12 && (point[0] - 0.5).abs() == 0.5,
        "{point:?} {margin}"
    );
}

#[test]
fn double_well_is_sampled_with_worst_margin_near_zero() {
    let out = falsify(
        &poly_objective(double_well()),
        &[Bound::closed(-2.0, 2.0)],
        &SampleSettings::default(),
    )
    .unwrap();
    let SampleOutcome::Sampled {
        n,
        worst_point,
        worst_margin,
    } = out
    else {
        panic!("{out:?}")
    };
    assert!((0.0..1e-12).contains(&worst_margin), "{worst_margin}");
    assert!(
        (worst_point[0].abs() - 1.0).abs() < 1e-5 && n > 4096,
        "{worst_point:?} {n}"
    );
}

#[test]
fn failures_next_to_an_open_end_are_found_without_touching_it() {
    // Fails only within 1e-7 of the excluded end 0; evaluating at 0 would panic.
    let f = FnObjective {
        n_vars: 2,
        f: |x: &[f64]| {
            assert!(x[0] > 0.0 && x[0] <= 1.0, "evaluated outside (0, 1]: {x:?}");
            x[0] - 1e-7 + 0.0 * x[1]
        },
    };
    let domain = [
        Bound {
            lo: 0.0,
            hi: 1.0,
            lo_open: true,
            hi_open: false,
        },
        Bound::closed(-1.0, 1.0),
    ];
    let out = falsify(
        &f,
        &domain,
        &SampleSettings {
            n_samples: 500,
            ..SampleSettings::default()
        },
    )
    .unwrap();
    assert!(
        matches!(out, SampleOutcome::Falsified { margin, .. } if margin < 0.0),
        "{out:?}"
    );
}

#[test]
fn infinite_ends_are_explored() {
    let f = FnObjective {
        n_vars: 1,
        f: |x: &[f64]| 1e6 - x[0],
    };
    let domain = [Bound {
        lo: 0.0,
        hi: f64::INFINITY,
        lo_open: false,
        hi_open: true,
    }];
    let out = falsify(
        &f,
        &domain,
        &SampleSettings {
            n_samples: 200,
            ..SampleSettings::default()
        },
    )
    .unwrap();
    assert!(
        matches!(out, SampleOutcome::Falsified { ref point, .. } if point[0] > 1e6),
        "{out:?}"
    );
}

#[test]
fn non_finite_margins_are_reported() {
    let f = FnObjective {
        n_vars: 1,
        f: |x: &[f64]| x[0].ln() + 10.0,
    };
    let out = falsify(&f, &[Bound::closed(-1.0, 1.0)], &SampleSettings::default()).unwrap();
    assert!(
        matches!(out, SampleOutcome::NonFinite { ref point, value } if point[0] <= 0.0 && !value.is_finite()),
        "{out:?}"
    );
}

#[test]
fn runs_are_deterministic_per_seed() {
    let f = FnObjective {
        n_vars: 2,
        f: |x: &[f64]| (x[0] * 3.0).sin() + x[1] * x[1],
    };
    let domain = [Bound::closed(-2.0, 2.0), Bound::open(-1.0, 1.0)];
    let s = SampleSettings {
        n_samples: 300,
        ..SampleSettings::default()
    };
    let a = falsify(&f, &domain, &s).unwrap();
    assert_eq!(a, falsify(&f, &domain, &s).unwrap());
    let other = falsify(&f, &domain, &SampleSettings { seed: 7, ..s }).unwrap();
    assert_ne!(a, other);
}

#[test]
fn invalid_domains_are_errors() {
    let f = FnObjective {
        n_vars: 1,
        f: |x: &[f64]| x[0],
    };
    let s = SampleSettings::default();
    assert!(matches!(
        falsify(&f, &[], &s),
        Err(DomainError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        falsify(&f, &[Bound::open(0.0, 0.0)], &s),
        Err(DomainError::Empty { dim: 0, .. })
    ));
}
