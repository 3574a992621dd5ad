//! The number types generated kernels run on: [`f64`], the reference, and [`Lanes`], four
//! `f64` lanes in SIMD registers that evaluate four robots (or runs) at once.
//!
//! Both implement [`Scalar`]: the arithmetic operators and the runtime's elementary
//! functions. On `f64` every method is the runtime function of the same name (`rt::sin`,
//! …), so a kernel generic over `S: Scalar` computes the same bits as plain `f64` code. On
//! [`Lanes`], `sqrt` and the arithmetic are IEEE-exact lane by lane; `exp`, `sin`, `cos`
//! and `atan2` are the vectorised polynomials of the `wide` crate where those are accurate
//! (`|x| < 708.39` for `exp`, `|x| ≤ 10⁸` for `sin` and `cos`: within 2ε of the scalar
//! runtime) and NaN outside, which sends the simulator to the scalar kernel for those
//! robots; `tanh` is built on that `exp` (an odd series below |x| = 0.1; within 4ε);
//! `ln`, `abs`, `sign`, `tan` and `powf` (as [`super::pow`]) are the scalar runtime's on
//! each lane, and `min`, `max` and `select` are comparisons and blends that give the bits
//! of [`super::min`], [`super::max`] and [`super::select_index`] lane by lane.

use core::ops::{Add, Div, Mul, Neg, Sub};
use wide::{CmpGe, CmpGt, CmpLe, CmpLt};

/// A number type generated kernels are generic over: `f64` or [`Lanes`].
pub trait Scalar:
    Copy
    + From<f64>
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Sine (radians).
    fn sin(self) -> Self;
    /// Cosine (radians).
    fn cos(self) -> Self;
    /// Tangent (radians).
    fn tan(self) -> Self;
    /// `e^x`.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Four-quadrant arctangent of `self / x` (radians).
    fn atan2(self, x: Self) -> Self;
    /// `self^y` ([`super::pow`]: by squaring when `y` is an integer).
    fn powf(self, y: Self) -> Self;
    /// Absolute value ([`super::abs`]).
    fn abs(self) -> Self;
    /// Sign ([`super::sign`]).
    fn sign(self) -> Self;
    /// The smaller value, NaN if either is ([`super::min`]).
    fn min(self, b: Self) -> Self;
    /// The larger value, NaN if either is ([`super::max`]).
    fn max(self, b: Self) -> Self;
    /// `branches[select_index(k, branches.len())]`, per lane ([`super::select_index`]).
    fn select(k: Self, branches: &[Self]) -> Self;
}

impl Scalar for f64 {
    #[inline]
    fn sin(self) -> f64 {
        super::sin(self)
    }
    #[inline]
    fn cos(self) -> f64 {
        super::cos(self)
    }
    #[inline]
    fn tan(self) -> f64 {
        super::tan(self)
    }
    #[inline]
    fn exp(self) -> f64 {
        super::exp(self)
    }
    #[inline]
    fn ln(self) -> f64 {
        super::ln(self)
    }
    #[inline]
    fn sqrt(self) -> f64 {
        super::sqrt(self)
    }
    #[inline]
    fn tanh(self) -> f64 {
        super::tanh(self)
    }
    #[inline]
    fn atan2(self, x: f64) -> f64 {
        super::atan2(self, x)
    }
    #[inline]
    fn powf(self, y: f64) -> f64 {
        super::pow(self, y)
    }
    #[inline]
    fn abs(self) -> f64 {
        super::abs(self)
    }
    #[inline]
    fn sign(self) -> f64 {
        super::sign(self)
    }
    #[inline]
    fn min(self, b: f64) -> f64 {
        super::min(self, b)
    }
    #[inline]
    fn max(self, b: f64) -> f64 {
        super::max(self, b)
    }
    #[inline]
    fn select(k: f64, branches: &[f64]) -> f64 {
        branches
            .get(super::select_index(k, branches.len()))
            .copied()
            .unwrap_or(f64::NAN)
    }
}

/// Four `f64` lanes in SIMD registers (`wide::f64x4`): lane `k` is one robot or one run.
pub type Lanes = wide::f64x4;

/// The number of lanes of [`Lanes`].
pub const LANES: usize = 4;

/// `f` applied to each lane.
#[inline]
fn per_lane(x: Lanes, f: impl Fn(f64) -> f64) -> Lanes {
    Lanes::new(x.to_array().map(f))
}

/// `f` applied to each pair of lanes.
#[inline]
fn per_lane2(x: Lanes, y: Lanes, f: impl Fn(f64, f64) -> f64) -> Lanes {
    let (a, b) = (x.to_array(), y.to_array());
    Lanes::new(core::array::from_fn(|k| f(a[k], b[k])))
}

/// `y` where `trusted` holds, NaN in the other lanes. `wide`'s polynomials are used only
/// where they are accurate: outside that domain they give 0 for NaN, say, or lose every
/// digit. The NaN makes the kernel's result non-finite, and the simulator then evaluates
/// those robots with the scalar kernel instead (`sim::lanes`).
#[inline]
fn trusted_or_nan(trusted: Lanes, y: Lanes) -> Lanes {
    trusted.blend(y, Lanes::splat(f64::NAN))
}

/// Where `wide`'s `exp` is accurate (2.2e-16 relative, measured): `|x| < 708.39`, its own
/// range. Beyond it gives 0, for NaN too.
const EXP_TRUSTED: f64 = 708.39;

/// Where `wide`'s `sin_cos` is accurate (1.1e-16 absolute, measured): `|x| ≤ 10⁸`; its
/// argument reduction loses digits beyond (2.4e-7 at 10⁹, nothing left at 10¹⁶).
const SIN_COS_TRUSTED: f64 = 1e8;

/// `wide`'s `sin_cos` of `x`, NaN in the lanes beyond [`SIN_COS_TRUSTED`].
#[inline]
fn trusted_sin_cos(x: Lanes) -> (Lanes, Lanes) {
    let trusted = x.abs().cmp_le(Lanes::splat(SIN_COS_TRUSTED));
    let (sin, cos) = x.sin_cos();
    (trusted_or_nan(trusted, sin), trusted_or_nan(trusted, cos))
}

/// `tanh x = x (1 + c₃x² + c₅x⁴ + … + c₁₃x¹²)`, to below an ulp for `|x| < 0.1`.
#[inline]
fn tanh_series(x: Lanes) -> Lanes {
    let c = [
        -1.0 / 3.0,
        2.0 / 15.0,
        -17.0 / 315.0,
        62.0 / 2835.0,
        -1382.0 / 155_925.0,
        21844.0 / 6_081_075.0,
    ];
    let x2 = x * x;
    let poly = c
        .iter()
        .rev()
        .fold(Lanes::ZERO, |acc, &k| (acc + Lanes::splat(k)) * x2);
    x + x * poly
}

/// `tanh x = (1 − e)/(1 + e)`, `e = e^(−2|x|)`, with the sign of `x` (for `|x| ≥ 0.1`);
/// `e` is taken at −708 at most (`exp`'s trusted range), where the quotient is 1 already.
#[inline]
fn tanh_large(x: Lanes) -> Lanes {
    let e = Scalar::exp(Scalar::max(
        x.abs() * Lanes::splat(-2.0),
        Lanes::splat(-708.0),
    ));
    ((Lanes::ONE - e) / (Lanes::ONE + e)).copysign(x)
}

impl Scalar for Lanes {
    #[inline]
    fn sin(self) -> Lanes {
        trusted_sin_cos(self).0
    }
    #[inline]
    fn cos(self) -> Lanes {
        trusted_sin_cos(self).1
    }
    #[inline]
    fn tan(self) -> Lanes {
        per_lane(self, super::tan)
    }
    #[inline]
    fn exp(self) -> Lanes {
        let trusted = self.abs().cmp_lt(Lanes::splat(EXP_TRUSTED)) & self.is_finite();
        trusted_or_nan(trusted, wide::f64x4::exp(self))
    }
    #[inline]
    fn ln(self) -> Lanes {
        // `wide`'s `ln` is 8e-14 off wherever the exponent is not 0 (a short ln 2) and NaN
        // below about 1e-100: the scalar runtime serves every lane.
        per_lane(self, super::ln)
    }
    #[inline]
    fn sqrt(self) -> Lanes {
        wide::f64x4::sqrt(self)
    }
    #[inline]
    fn tanh(self) -> Lanes {
        // Each lane takes one of two forms; a form that no lane takes is not computed.
        let small = self.abs().cmp_lt(Lanes::splat(0.1));
        match small.move_mask() {
            0 => tanh_large(self),
            0b1111 => tanh_series(self),
            _ => small.blend(tanh_series(self), tanh_large(self)),
        }
    }
    #[inline]
    fn atan2(self, x: Lanes) -> Lanes {
        wide::f64x4::atan2(self, x)
    }
    #[inline]
    fn powf(self, y: Lanes) -> Lanes {
        per_lane2(self, y, super::pow)
    }
    #[inline]
    fn abs(self) -> Lanes {
        // `rt::abs` lane by lane: `−x` below 0, `x` for NaN, `x + 0` else (`−0` → `+0`).
        let kept = self.is_nan().blend(self, self + Lanes::ZERO);
        self.cmp_lt(Lanes::ZERO).blend(-self, kept)
    }
    #[inline]
    fn sign(self) -> Lanes {
        // `rt::sign` lane by lane: 1 above 0, −1 below, `x` else (±0, NaN).
        let below = self.cmp_lt(Lanes::ZERO).blend(-Lanes::ONE, self);
        self.cmp_gt(Lanes::ZERO).blend(Lanes::ONE, below)
    }
    #[inline]
    fn min(self, b: Lanes) -> Lanes {
        // `rt::min` lane by lane: `a < b ? a : b`, NaN where either is NaN.
        let m = self.cmp_lt(b).blend(self, b);
        (self.is_nan() | b.is_nan()).blend(Lanes::splat(f64::NAN), m)
    }
    #[inline]
    fn max(self, b: Lanes) -> Lanes {
        // `rt::max` lane by lane: `a > b ? a : b`, NaN where either is NaN.
        let m = self.cmp_gt(b).blend(self, b);
        (self.is_nan() | b.is_nan()).blend(Lanes::splat(f64::NAN), m)
    }
    #[inline]
    fn select(k: Lanes, branches: &[Lanes]) -> Lanes {
        // `rt::select_index` lane by lane: branch `i` where `k ≥ i` (so `⌊k⌋ ≥ i`; never
        // for NaN), the last for every larger `k`.
        let first = branches.first().copied().unwrap_or(Lanes::splat(f64::NAN));
        (1..branches.len()).fold(first, |acc, i| {
            k.cmp_ge(Lanes::splat(i as f64)).blend(branches[i], acc)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::{LANES, Lanes, Scalar};

    /// Values where `min`, `max` and selections are easy to get wrong.
    const EDGES: [f64; 12] = [
        f64::NAN,
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.5,
        2.999_999,
        3.0,
        7.0,
        f64::INFINITY,
        f64::NEG_INFINITY,
        -f64::NAN,
    ];

    /// Every pair of edge values, four pairs at a time in lanes.
    fn pairs() -> Vec<([f64; LANES], [f64; LANES])> {
        let all: Vec<(f64, f64)> = EDGES
            .iter()
            .flat_map(|&a| EDGES.iter().map(move |&b| (a, b)))
            .collect();
        all.chunks(LANES)
            .map(|c| {
                let pick = |f: fn(&(f64, f64)) -> f64| std::array::from_fn(|i| f(&c[i % c.len()]));
                (pick(|p| p.0), pick(|p| p.1))
            })
            .collect()
    }

    /// The edge values, a signalling NaN and the smallest subnormals, four at a time.
    fn singles() -> Vec<[f64; LANES]> {
        let signalling = f64::from_bits(0x7ff0_0000_0000_0001);
        let mut all = EDGES.to_vec();
        all.extend([signalling, -signalling, 5e-324, -5e-324]);
        all.chunks(LANES)
            .map(|c| std::array::from_fn(|i| c[i % c.len()]))
            .collect()
    }

    #[test]
    fn lane_abs_sign_give_the_bits_of_the_scalar_runtime() {
        for x in singles() {
            let (abs, sign) = (
                Scalar::abs(Lanes::new(x)).to_array(),
                Scalar::sign(Lanes::new(x)).to_array(),
            );
            for i in 0..LANES {
                let want = (super::super::abs(x[i]), super::super::sign(x[i]));
                let bits = |(a, s): (f64, f64)| (a.to_bits(), s.to_bits());
                assert_eq!(bits((abs[i], sign[i])), bits(want), "{}", x[i]);
            }
        }
    }

    /// A lane's `tanh` has the same bits whether its neighbours take the same form (series
    /// below 0.1, exponential above) or the other one.
    #[test]
    fn lane_tanh_of_a_lane_does_not_depend_on_its_neighbours() {
        let xs = [
            0.0, -0.0, 0.05, -0.099_999, 0.1, -0.1, 0.3, -2.5, 19.0, -40.0, 1e-8,
        ];
        for x in singles().into_iter().chain(
            xs.chunks(LANES)
                .map(|c| std::array::from_fn(|i| c[i % c.len()])),
        ) {
            let mixed = Scalar::tanh(Lanes::new(x)).to_array();
            for i in 0..LANES {
                let alone = Scalar::tanh(Lanes::splat(x[i])).to_array()[0];
                assert_eq!(mixed[i].to_bits(), alone.to_bits(), "tanh {}", x[i]);
            }
        }
    }

    /// A lane function against the scalar runtime's: its name, both functions, where the
    /// lane function is trusted, and `tol(want)`, the largest distance allowed between
    /// finite results.
    type Unary = (
        &'static str,
        fn(Lanes) -> Lanes,
        fn(f64) -> f64,
        fn(f64) -> bool,
        fn(f64) -> f64,
    );

    /// `k·ε` relative to `want`, and to the smallest normal number for subnormal results.
    fn rel(k: f64, want: f64) -> f64 {
        k * f64::EPSILON * want.abs().max(f64::MIN_POSITIVE)
    }

    const UNARY: [Unary; 5] = [
        (
            "exp",
            Scalar::exp,
            super::super::exp,
            |x| x.abs() < 708.39,
            |w| rel(2.0, w),
        ),
        ("ln", Scalar::ln, super::super::ln, |_| true, |_| 0.0),
        (
            "sin",
            Scalar::sin,
            super::super::sin,
            |x| x.abs() <= 1e8,
            |_| 2.0 * f64::EPSILON,
        ),
        (
            "cos",
            Scalar::cos,
            super::super::cos,
            |x| x.abs() <= 1e8,
            |_| 2.0 * f64::EPSILON,
        ),
        (
            "tanh",
            Scalar::tanh,
            super::super::tanh,
            |_| true,
            |w| rel(4.0, w),
        ),
    ];

    /// Whether lane result `got` stands for the scalar runtime's `want`: NaN where
    /// `want` is NaN, or where the argument is outside the lane function's `trusted` domain (the
    /// simulator then takes the scalar kernel's values), else the same infinity or within
    /// `tol(want)`. Never a finite value where the scalar runtime's is not.
    fn stands_for(got: f64, want: f64, trusted: bool, tol: fn(f64) -> f64) -> bool {
        match (got.is_nan(), want.is_finite()) {
            (true, _) => want.is_nan() || !trusted,
            (false, true) => got.is_finite() && (got - want).abs() <= tol(want),
            (false, false) => got.to_bits() == want.to_bits(),
        }
    }

    /// Every unary function on the lanes `x`, and `atan2` on `x` and `x` rotated by a lane.
    fn check_lanes(x: [f64; LANES]) -> Result<(), String> {
        for (name, lanes, scalar, trusted, tol) in UNARY {
            let got = lanes(Lanes::new(x)).to_array();
            for i in 0..LANES {
                let want = scalar(x[i]);
                if !stands_for(got[i], want, trusted(x[i]), tol) {
                    let (x, got) = (x[i], got[i]);
                    return Err(format!("{name}({x:e}) = {got:e} in lanes, {want:e} in f64"));
                }
            }
        }
        let xs: [f64; LANES] = std::array::from_fn(|i| x[(i + 1) % LANES]);
        let got = Scalar::atan2(Lanes::new(x), Lanes::new(xs)).to_array();
        for i in 0..LANES {
            let want = super::super::atan2(x[i], xs[i]);
            if !stands_for(got[i], want, true, |w| rel(2.0, w)) {
                let (y, x, got) = (x[i], xs[i], got[i]);
                return Err(format!(
                    "atan2({y:e}, {x:e}) = {got:e} in lanes, {want:e} in f64"
                ));
            }
        }
        Ok(())
    }

    /// The edges of every function's domain and of `wide`'s trusted ranges.
    fn domain_edges() -> Vec<f64> {
        let mut v = EDGES.to_vec();
        v.extend([
            5e-324,
            -5e-324,
            1e-310,
            2.2250738585072014e-308,
            1e-300,
            1e-100,
            0.5,
            2.0,
            1e10,
            1e300,
            f64::MAX,
            -f64::MAX,
            707.9,
            708.0,
            708.39,
            709.78,
            709.79,
            -708.0,
            -708.39,
            -720.0,
            -745.0,
            -745.2,
            1e8,
            1e8 + 1.0,
            1e9,
            -1e12,
            1e16,
            354.0,
            0.1,
            -0.1,
            0.0999,
            f64::from_bits(0x7ff0_0000_0000_0001),
        ]);
        v
    }

    /// The lane path's elementary functions stand for the scalar runtime's everywhere
    /// (close to it where trusted, NaN where not): at the edges of their domains (NaN, ±∞,
    /// ±0, subnormals, overflow and underflow, huge arguments of `sin` and `cos`) and on
    /// every f64, whatever the other lanes hold.
    #[test]
    fn lane_elementary_functions_stand_for_the_scalar_runtime() {
        let edges = domain_edges();
        for (k, &x) in edges.iter().enumerate() {
            let others = [
                edges[(k + 7) % edges.len()],
                1.0,
                edges[(k + 3) % edges.len()],
            ];
            check_lanes([x, others[0], others[1], others[2]]).unwrap();
            check_lanes([x; LANES]).unwrap();
        }
        let sweep = (0..20_000).map(|k| (-745.0 + 0.0745 * f64::from(k)).exp());
        for x in sweep.collect::<Vec<_>>().chunks_exact(LANES) {
            check_lanes(std::array::from_fn(|i| x[i])).unwrap();
            check_lanes(std::array::from_fn(|i| -x[i].ln())).unwrap();
        }
        let any = proptest::array::uniform4(proptest::num::f64::ANY);
        proptest::proptest!(proptest::prelude::ProptestConfig::with_cases(2000), |(x in any)| {
            check_lanes(x).map_err(proptest::test_runner::TestCaseError::fail)?;
        });
    }

    #[test]
    fn lane_min_max_give_the_bits_of_the_scalar_runtime() {
        for (a, b) in pairs() {
            let (la, lb) = (Lanes::new(a), Lanes::new(b));
            let (min, max) = (
                Scalar::min(la, lb).to_array(),
                Scalar::max(la, lb).to_array(),
            );
            for i in 0..LANES {
                assert_eq!(min[i].to_bits(), super::super::min(a[i], b[i]).to_bits());
                assert_eq!(max[i].to_bits(), super::super::max(a[i], b[i]).to_bits());
            }
        }
    }

    #[test]
    fn lane_selections_take_the_branch_of_the_scalar_runtime() {
        for n in 1..=5 {
            let branches: Vec<Lanes> = (0..n).map(|i| Lanes::splat(10.0 + i as f64)).collect();
            let scalar: Vec<f64> = (0..n).map(|i| 10.0 + i as f64).collect();
            for k in EDGES.chunks(LANES) {
                let k: [f64; LANES] = std::array::from_fn(|i| k[i % k.len()]);
                let got = <Lanes as Scalar>::select(Lanes::new(k), &branches).to_array();
                for i in 0..LANES {
                    assert_eq!(
                        got[i],
                        <f64 as Scalar>::select(k[i], &scalar),
                        "k = {}",
                        k[i]
                    );
                }
            }
        }
    }
}
