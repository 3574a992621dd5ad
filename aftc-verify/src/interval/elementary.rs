//! Elementary functions on [`Interval`]s.

use super::round::{self, widen};
use super::{Interval, IntervalError};
use std::f64::consts::{FRAC_PI_2, PI};

/// The accuracy, in ulps, assumed of the platform libm's `exp`, `ln`, `tanh`, `sin`, `cos`
/// and `atan` (glibc documents at most 1–2 ulps for these on x86-64). Results are widened by
/// this many ulps each way before rounding outward.
pub const LIBM_ULPS: u32 = 4;

/// Encloses a libm value `f(x)`, keeping the exactly known values listed in `exact`.
fn libm_enclosure(f: fn(f64) -> f64, x: f64, exact: &[(f64, f64)]) -> (f64, f64) {
    match exact.iter().find(|(at, _)| *at == x) {
        Some(&(_, v)) => (v, v),
        None => widen(f(x), LIBM_ULPS),
    }
}

/// Applies a nondecreasing libm function, clipping to its range `[min, max]`.
fn monotone(x: Interval, f: fn(f64) -> f64, exact: &[(f64, f64)], range: (f64, f64)) -> Interval {
    let lo = libm_enclosure(f, x.lo, exact).0.max(range.0);
    let hi = libm_enclosure(f, x.hi, exact).1.min(range.1);
    Interval::from_ends(lo, hi)
}

/// `x^n` for `x >= 0` rounded down (`up = false`) or up, by repeated squaring.
fn pow_nonneg(x: f64, n: u32, up: bool) -> f64 {
    let step = |a: f64, b: f64| {
        let p = round::mul(a, b);
        if up { p.up() } else { p.down() }
    };
    let (mut acc, mut base, mut n) = (1.0, x, n);
    while n > 0 {
        if n & 1 == 1 {
            acc = step(acc, base);
        }
        base = step(base, base);
        n >>= 1;
    }
    acc
}

/// Whether `t` contains an even integer, and whether it contains an odd one.
fn contains_integers(t: Interval) -> (bool, bool) {
    let (first, last) = (t.lo.ceil(), t.hi.floor());
    if first > last {
        return (false, false);
    }
    if last - first >= 1.0 {
        return (true, true);
    }
    let even = first.rem_euclid(2.0) == 0.0;
    (even, !even)
}

impl Interval {
    /// `x^2` (tighter than `x * x` when `x` contains 0).
    pub fn sqr(self) -> Self {
        self.powu(2)
    }

    /// `1 / x`; an error when `x` contains 0.
    pub fn recip(self) -> Result<Self, IntervalError> {
        Self::ONE.checked_div(self)
    }

    /// `x^n` for an integer `n`; negative `n` is an error when `x` contains 0.
    pub fn powi(self, n: i32) -> Result<Self, IntervalError> {
        if n < 0 {
            return self
                .recip()?
                .powi(n.checked_neg().ok_or(IntervalError::Domain {
                    function: "powi",
                    lo: self.lo,
                    hi: self.hi,
                })?);
        }
        Ok(self.powu(n.unsigned_abs()))
    }

    /// `x^n` for `n >= 0` (`x^0 = 1`).
    pub fn powu(self, n: u32) -> Self {
        if n == 0 {
            return Self::ONE;
        }
        if n % 2 == 0 {
            let a = self.abs();
            return Self::from_ends(pow_nonneg(a.lo, n, false), pow_nonneg(a.hi, n, true));
        }
        let signed = |x: f64, up: bool| {
            if x >= 0.0 {
                pow_nonneg(x, n, up)
            } else {
                -pow_nonneg(-x, n, !up)
            }
        };
        Self::from_ends(signed(self.lo, false), signed(self.hi, true))
    }

    /// `sqrt(x)`; an error when `x` has negative points.
    pub fn sqrt(self) -> Result<Self, IntervalError> {
        if self.lo < 0.0 {
            return Err(IntervalError::Domain {
                function: "sqrt",
                lo: self.lo,
                hi: self.hi,
            });
        }
        Ok(Self::from_ends(
            round::sqrt(self.lo).down(),
            round::sqrt(self.hi).up(),
        ))
    }

    /// `exp(x)`.
    pub fn exp(self) -> Self {
        monotone(self, f64::exp, &[(0.0, 1.0)], (0.0, f64::INFINITY))
    }

    /// `ln(x)`; an error when `x` has points `<= 0`.
    pub fn ln(self) -> Result<Self, IntervalError> {
        if self.lo <= 0.0 {
            return Err(IntervalError::Domain {
                function: "ln",
                lo: self.lo,
                hi: self.hi,
            });
        }
        Ok(monotone(
            self,
            f64::ln,
            &[(1.0, 0.0)],
            (f64::NEG_INFINITY, f64::INFINITY),
        ))
    }

    /// `tanh(x)`, clipped to `[-1, 1]`.
    pub fn tanh(self) -> Self {
        monotone(self, f64::tanh, &[(0.0, 0.0)], (-1.0, 1.0))
    }

    /// `atan(x)`, clipped to `[-π/2, π/2]` (outward).
    pub fn atan(self) -> Self {
        let half_pi = round::next_up(FRAC_PI_2);
        monotone(self, f64::atan, &[(0.0, 0.0)], (-half_pi, half_pi))
    }

    /// `atan2(y, x)` with `self` as `y`: the angle of `(x, y)` in `(-π, π]` (`π` on the
    /// negative `x` axis, `y = 0`), from `atan` of a quotient on each half-plane the box
    /// lies in (the intersection where it lies in two); `[-π, π]` for a box that meets the
    /// negative `x` axis from both sides or holds the origin.
    pub fn atan2(self, x: Self) -> Self {
        let y = self;
        let pi = Interval {
            lo: PI,
            hi: round::next_up(PI),
        };
        let half_pi = Interval {
            lo: FRAC_PI_2,
            hi: round::next_up(FRAC_PI_2),
        };
        let quotient = |a: Self, b: Self| a.checked_div(b).map(Self::atan).ok();
        let halves = [
            (x.lo > 0.0).then(|| quotient(y, x)).flatten(),
            (y.lo > 0.0)
                .then(|| quotient(x, y).map(|q| half_pi - q))
                .flatten(),
            (y.hi < 0.0)
                .then(|| quotient(x, y).map(|q| -half_pi - q))
                .flatten(),
            (x.hi < 0.0 && y.lo >= 0.0)
                .then(|| quotient(y, x).map(|q| pi + q))
                .flatten(),
        ];
        let whole = Interval {
            lo: -pi.hi,
            hi: pi.hi,
        };
        halves
            .into_iter()
            .flatten()
            .try_fold(whole, Self::intersect)
            .unwrap_or(whole)
    }

    /// `cos(x)`.
    pub fn cos(self) -> Self {
        self.trig(f64::cos, Self::ZERO, &[(0.0, 1.0)])
    }

    /// `sin(x)`.
    pub fn sin(self) -> Self {
        let half = Interval { lo: 0.5, hi: 0.5 };
        self.trig(f64::sin, half, &[(0.0, 0.0)])
    }

    /// `sin`/`cos`: `f` has maxima where `x/π − shift` is even and minima where it is odd.
    fn trig(self, f: fn(f64) -> f64, shift: Self, exact: &[(f64, f64)]) -> Self {
        if !self.is_bounded() || self.width() >= 2.0 * PI {
            return Self { lo: -1.0, hi: 1.0 };
        }
        let pi = Interval {
            lo: PI,
            hi: round::next_up(PI),
        };
        let t = self.checked_div(pi).map(|t| t - shift);
        let (has_max, has_min) = t.map(contains_integers).unwrap_or((true, true));
        let (a, b) = (
            libm_enclosure(f, self.lo, exact),
            libm_enclosure(f, self.hi, exact),
        );
        let lo = if has_min {
            -1.0
        } else {
            a.0.min(b.0).max(-1.0)
        };
        let hi = if has_max { 1.0 } else { a.1.max(b.1).min(1.0) };
        Self::from_ends(lo, hi)
    }

    /// `|x|`.
    pub fn abs(self) -> Self {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            -self
        } else {
            Self {
                lo: 0.0,
                hi: self.hi.max(-self.lo),
            }
        }
    }

    /// The pointwise minimum `min(x, y)`.
    pub fn min(self, other: Self) -> Self {
        Self {
            lo: self.lo.min(other.lo),
            hi: self.hi.min(other.hi),
        }
    }

    /// The pointwise maximum `max(x, y)`.
    pub fn max(self, other: Self) -> Self {
        Self {
            lo: self.lo.max(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// The sign function (`-1`, `0` or `1`) of the points of `x`.
    pub fn sign(self) -> Self {
        let sgn = |v: f64| {
            if v > 0.0 {
                1.0
            } else if v < 0.0 {
                -1.0
            } else {
                0.0
            }
        };
        Self {
            lo: sgn(self.lo),
            hi: sgn(self.hi),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(lo: f64, hi: f64) -> Interval {
        Interval::new(lo, hi).unwrap()
    }

    /// Over boxes in every quadrant, on the axes and across them, each enclosure holds
    /// libm's `atan2` at points of the box (the real angle, π at `y = 0`, `x < 0`), and
    /// boxes inside one half-plane get tight enclosures.
    #[test]
    fn atan2_encloses_every_point_of_its_box() {
        let ends = [-7.0, -1.5, -1e-3, 0.0, 2e-3, 0.75, 3.0, 1e6];
        let mut tight = 0;
        for (i, &ylo) in ends.iter().enumerate() {
            for &yhi in &ends[i..] {
                for (j, &xlo) in ends.iter().enumerate() {
                    for &xhi in &ends[j..] {
                        let (y, x) = (iv(ylo, yhi), iv(xlo, xhi));
                        let e = y.atan2(x);
                        for k in 0..=8 {
                            let (py, px) = (at(y, k), at(x, (k * 5) % 9));
                            if py == 0.0 && px == 0.0 {
                                continue;
                            }
                            let v = (py + 0.0).atan2(px);
                            assert!(
                                e.contains(v),
                                "atan2({py}, {px}) = {v} outside {e} for {y}, {x}"
                            );
                        }
                        tight += usize::from(e.width() < 3.0);
                    }
                }
            }
        }
        assert!(tight > 500, "{tight}");
        let first = iv(0.5, 1.0).atan2(iv(0.5, 1.0));
        assert!(first.lo() > 0.46 && first.hi() < 1.11, "{first}");
        let axis = Interval::ZERO.atan2(iv(-3.0, -2.0));
        assert!(axis.contains(PI) && axis.width() < 1e-14, "{axis}");
        let cut = iv(-1.0, 1.0).atan2(iv(-3.0, -2.0));
        assert!(cut.contains(PI) && cut.contains(-PI + 1e-9), "{cut}");
    }

    /// The point `k/8` of the way through `x` (inside it whatever the rounding).
    fn at(x: Interval, k: usize) -> f64 {
        (x.lo() + (x.hi() - x.lo()) * k as f64 / 8.0).clamp(x.lo(), x.hi())
    }

    #[test]
    fn powers_handle_signs_and_zero() {
        assert_eq!(iv(-2.0, 1.0).powi(2).unwrap(), iv(0.0, 4.0));
        assert_eq!(iv(-2.0, 1.0).powi(3).unwrap(), iv(-8.0, 1.0));
        assert_eq!(iv(2.0, 4.0).powi(-1).unwrap(), iv(0.25, 0.5));
        assert!(iv(-1.0, 1.0).powi(-2).is_err());
        assert_eq!(iv(-3.0, 3.0).powi(0).unwrap(), Interval::ONE);
    }

    #[test]
    fn partial_functions_report_domain_errors() {
        assert!(iv(-1.0, 4.0).sqrt().is_err());
        assert!(iv(0.0, 1.0).ln().is_err());
        assert_eq!(iv(0.0, 4.0).sqrt().unwrap(), iv(0.0, 2.0));
        assert_eq!(iv(1.0, 1.0).ln().unwrap(), Interval::ZERO);
    }

    #[test]
    fn transcendental_enclosures_contain_the_values_and_respect_ranges() {
        let x = iv(-0.5, 2.0);
        for v in [-0.5f64, 0.3, 2.0] {
            assert!(x.exp().contains(v.exp()));
            assert!(x.tanh().contains(v.tanh()));
            assert!(x.atan().contains(v.atan()));
        }
        assert_eq!(iv(0.0, 0.0).tanh(), Interval::ZERO);
        assert_eq!(iv(30.0, 40.0).tanh().hi(), 1.0);
        assert_eq!(iv(0.0, 0.0).exp(), Interval::ONE);
    }

    #[test]
    fn trig_finds_interior_extrema() {
        let c = iv(-0.1, 3.5).cos();
        assert_eq!((c.lo(), c.hi()), (-1.0, 1.0));
        let c = iv(0.5, 1.0).cos();
        assert!(c.contains(0.5f64.cos()) && c.contains(1.0f64.cos()) && c.hi() < 0.9);
        let s = iv(1.0, 2.0).sin();
        assert_eq!(s.hi(), 1.0);
        assert!(s.lo() < 1.0f64.sin() && s.lo() > 0.8);
        assert_eq!(iv(0.0, 0.0).sin(), Interval::ZERO);
        assert_eq!(iv(0.0, 100.0).sin(), iv(-1.0, 1.0));
    }

    #[test]
    fn abs_min_max_sign() {
        assert_eq!(iv(-3.0, 1.0).abs(), iv(0.0, 3.0));
        assert_eq!(iv(-3.0, -1.0).abs(), iv(1.0, 3.0));
        assert_eq!(iv(0.0, 2.0).min(iv(1.0, 3.0)), iv(0.0, 2.0));
        assert_eq!(iv(0.0, 2.0).max(iv(1.0, 3.0)), iv(1.0, 3.0));
        assert_eq!(iv(-1.0, 0.0).sign(), iv(-1.0, 0.0));
    }
}
