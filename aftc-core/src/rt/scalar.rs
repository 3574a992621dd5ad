//! The number types generated kernels run on: [`f64`], the reference, and [`Lanes`], four
//! `f64` lanes in SIMD registers that evaluate four robots (or runs) at once.
//!
//! Both implement [`Scalar`]: the arithmetic operators and the runtime's elementary
//! functions. On `f64` every method is the runtime function of the same name (`rt::sin`,
//! …), so a kernel generic over `S: Scalar` computes the same bits as plain `f64` code. On
//! [`Lanes`], `sqrt` and the arithmetic are IEEE-exact lane by lane; `exp`, `ln`, `sin`,
//! `cos` and `atan2` are the vectorised polynomial approximations of the `wide` crate, and
//! `tanh` is built on its `exp` (an odd series below |x| = 0.1): a few units in the last
//! place from `libm`; `min`, `max` and `select` are comparisons and blends that give the
//! bits of [`super::min`], [`super::max`] and [`super::select_index`] lane by lane; `abs`,
//! `sign`, `tan` and `powf` (as [`super::pow`]) run the scalar runtime on each lane.

use core::ops::{Add, Div, Mul, Neg, Sub};
use wide::{CmpGe, CmpGt, CmpLt};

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

/// `tanh x = (1 − e)/(1 + e)`, `e = e^(−2|x|)`, with the sign of `x` (for `|x| ≥ 0.1`).
#[inline]
fn tanh_large(x: Lanes) -> Lanes {
    let e = wide::f64x4::exp(x.abs() * Lanes::splat(-2.0));
    ((Lanes::ONE - e) / (Lanes::ONE + e)).copysign(x)
}

impl Scalar for Lanes {
    #[inline]
    fn sin(self) -> Lanes {
        self.sin_cos().0
    }
    #[inline]
    fn cos(self) -> Lanes {
        self.sin_cos().1
    }
    #[inline]
    fn tan(self) -> Lanes {
        per_lane(self, super::tan)
    }
    #[inline]
    fn exp(self) -> Lanes {
        wide::f64x4::exp(self)
    }
    #[inline]
    fn ln(self) -> Lanes {
        wide::f64x4::ln(self)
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
    /// below 0.1, exponential above) or the other one, and is within 2ε relative of glibc's.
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
                let (got, want) = (mixed[i], x[i].tanh());
                let close = (got - want).abs() <= 2.0 * f64::EPSILON * want.abs();
                assert!(
                    x[i].is_nan() || close,
                    "tanh {}: {got} against {want}",
                    x[i]
                );
            }
        }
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
