//! The generated Δ of the paper's spec, `aftc_tests::li2023::delta(s, s̄, s̲)` (made by the
//! engine as `B · ∂B/∂s`, with `∂B/∂s` differentiated symbolically), equals the closed form
//! of equations.md §4,
//!
//! ```text
//! Δ = s s̄² s̲² (s² + s̄ s̲) / ((s̄ − s)³ (s + s̲)³),
//! ```
//!
//! at 10,000 seeded random points at least 1e-3 inside the barrier's domain
//! `−s̲ < s < s̄` (s̄, s̲ drawn from [0.1, 5]) to a relative error of 1e-11, and at points
//! 1e-6 from either end to a documented bound (see [`NEAR_END_TOL`]).

use aftc_tests::li2023;

/// A small deterministic generator (splitmix64), so that every run checks the same points.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// The closed form of equations.md §4, written independently of the engine.
fn closed_form(s: f64, sh: f64, sl: f64) -> f64 {
    let a = sh - s;
    let b = s + sl;
    s * sh * sh * sl * sl * (s * s + sh * sl) / (a * a * a * (b * b * b))
}

/// Relative error of the generated Δ against the closed form (absolute at Δ = 0).
fn rel_err(s: f64, sh: f64, sl: f64) -> f64 {
    let want = closed_form(s, sh, sl);
    let got = li2023::delta(s, sh, sl);
    assert!(
        want.is_finite() && got.is_finite(),
        "Δ({s}, {sh}, {sl}): generated {got}, closed form {want}"
    );
    if want == 0.0 {
        got.abs()
    } else {
        ((got - want) / want).abs()
    }
}

const POINTS: usize = 10_000;
/// Required agreement 1e-3 or more inside the domain.
const INSIDE_TOL: f64 = 1e-11;
/// Required agreement 1e-6 from an end (and uniformly up to 1e-6 inside). Both formulas
/// compute `s̄ − s` and `s + s̲` from the same `s`, exactly where they are small (Sterbenz's
/// lemma), so nearness to a pole does not amplify rounding: each side is a product and
/// quotient of exactly computed small factors, good to about ten ulps. What remains is the
/// subtraction inside `∂B/∂s` as the engine writes it (see the `barrier` snapshot),
/// `s̄s̲/((s̄−s)(s+s̲)) − s s̄ s̲ (s̄ − 2s − s̲)/((s̄−s)²(s+s̲)²)`; near both ends the
/// subtracted term is negative (the subtraction adds magnitudes), and elsewhere the two
/// terms' magnitudes sum to at most `1 + (s̄ − s̲)²/(4 s̄ s̲)` ≤ 13 times their difference for s̄, s̲ in
/// [0.1, 5]. That gives ≈ 13 · 10 · 1.1e-16 ≈ 1.5e-14; the bound leaves a factor ~7 on top.
/// (Measured: ≈ 1e-15.)
const NEAR_END_TOL: f64 = 1e-13;

/// Worst relative error over `POINTS` points with s in `[−s̲ + margin, s̄ − margin]`, and the
/// point where it occurs. With `ends`, `s` is placed exactly `margin` from an end.
fn worst(seed: u64, margin: f64, ends: bool) -> (f64, (f64, f64, f64)) {
    let mut rng = SplitMix(seed);
    let mut worst = (0.0, (0.0, 0.0, 0.0));
    for k in 0..POINTS {
        let sh = rng.uniform(0.1, 5.0);
        let sl = rng.uniform(0.1, 5.0);
        let s = if ends {
            if k % 2 == 0 {
                sh - margin
            } else {
                -sl + margin
            }
        } else {
            rng.uniform(-sl + margin, sh - margin)
        };
        assert!(
            -sl + margin <= s + 1e-15 && s <= sh - margin + 1e-15,
            "the sampler left the domain at s = {s}"
        );
        let e = rel_err(s, sh, sl);
        if e > worst.0 {
            worst = (e, (s, sh, sl));
        }
    }
    worst
}

#[test]
fn delta_matches_the_closed_form_inside_the_domain() {
    let (e, (s, sh, sl)) = worst(0x0005_eede_017a, 1e-3, false);
    eprintln!(
        "Δ vs closed form, ≥ 1e-3 inside: worst relative error {e:.3e} at s = {s}, s̄ = {sh}, s̲ = {sl}"
    );
    assert!(
        e <= INSIDE_TOL,
        "relative error {e:e} > {INSIDE_TOL:e} at s = {s}, s̄ = {sh}, s̲ = {sl}"
    );
}

#[test]
fn delta_matches_the_closed_form_near_the_ends() {
    let (e, (s, sh, sl)) = worst(0x00e4_d50f_d0a1, 1e-6, true);
    eprintln!(
        "Δ vs closed form, 1e-6 from an end: worst relative error {e:.3e} at s = {s}, s̄ = {sh}, s̲ = {sl}"
    );
    assert!(
        e <= NEAR_END_TOL,
        "relative error {e:e} > {NEAR_END_TOL:e} at s = {s}, s̄ = {sh}, s̲ = {sl}"
    );
    // Also uniformly over the whole domain up to 1e-6 from the ends.
    let (e, (s, sh, sl)) = worst(0x0bad_cafe, 1e-6, false);
    eprintln!(
        "Δ vs closed form, ≥ 1e-6 inside (uniform): worst relative error {e:.3e} at s = {s}, s̄ = {sh}, s̲ = {sl}"
    );
    assert!(
        e <= NEAR_END_TOL,
        "relative error {e:e} > {NEAR_END_TOL:e} at s = {s}, s̄ = {sh}, s̲ = {sl}"
    );
}

#[test]
fn delta_is_zero_only_at_zero_and_has_the_sign_of_s() {
    let mut rng = SplitMix(7);
    assert_eq!(li2023::delta(0.0, 1.0, 1.0), 0.0);
    for _ in 0..1000 {
        let (sh, sl) = (rng.uniform(0.1, 5.0), rng.uniform(0.1, 5.0));
        let s = rng.uniform(-sl + 1e-3, sh - 1e-3);
        let d = li2023::delta(s, sh, sl);
        assert_eq!(d.signum(), s.signum(), "Δ({s}, {sh}, {sl}) = {d}");
    }
}
