//! Exact numbers of the expression language: every literal is the rational it spells
//! (`0.1` is 1/10, `1 - 1e-17` is less than 1), constants fold exactly, and an f64 is only
//! made where a value is evaluated — rounded to nearest, or enclosed between two f64.
//!
//! ```
//! use aftc_core::expr::num::{Rat, enclose, parse_decimal, to_f64};
//! let a = parse_decimal("0.1").unwrap() + parse_decimal("0.2").unwrap();
//! assert_eq!(a, parse_decimal("0.3").unwrap());      // exactly 3/10
//! assert_eq!(to_f64(&a), 0.3);
//! let (lo, hi) = enclose(&a);                         // 3/10 is not an f64
//! assert!(lo < hi && lo <= 0.3 && 0.3 <= hi);
//! let one = Rat::from_integer(1.into());
//! assert!(parse_decimal("1 - 1e-17").is_err());      // a literal, not a formula
//! assert!(one.clone() - parse_decimal("1e-17").unwrap() < one);
//! ```

pub use num_bigint::BigInt;
pub use num_rational::BigRational as Rat;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// The largest decimal exponent a literal may have (`1e400` would not be a finite f64).
const MAX_EXP: i64 = 308;
/// The smallest decimal exponent a literal may have (below every subnormal f64, so the
/// exact value is still kept; far smaller ones are refused rather than expanded).
const MIN_EXP: i64 = -400;

/// The exact value of a decimal literal `digits[.digits][e[+-]digits]`.
///
/// # Errors
/// A message when the text is not such a literal or its value lies outside the f64 range.
pub fn parse_decimal(text: &str) -> Result<Rat, String> {
    let (mantissa, exp) = match text.find(['e', 'E']) {
        Some(k) => (&text[..k], &text[k + 1..]),
        None => (text, "0"),
    };
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let digits_ok = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
    if int.len() + frac.len() == 0 || !digits_ok(int) || !digits_ok(frac) {
        return Err(format!("`{text}` is not a number"));
    }
    let exp: i64 = exp
        .parse()
        .map_err(|_| format!("`{text}` is not a number"))?;
    let digits = format!("{int}{frac}");
    let mut n: BigInt = digits
        .parse()
        .map_err(|_| format!("`{text}` is not a number"))?;
    let scale = exp - frac.len() as i64;
    if n.is_zero() {
        return Ok(Rat::zero());
    }
    let magnitude = scale + digits.trim_start_matches('0').len() as i64 - 1;
    if !(MIN_EXP..=MAX_EXP).contains(&magnitude) {
        return Err(format!(
            "`{text}` is out of range: literals lie between 1e{MIN_EXP} and 1e{MAX_EXP} in magnitude"
        ));
    }
    let ten = BigInt::from(10);
    let p = num_traits::pow(ten, scale.unsigned_abs() as usize);
    let r = if scale >= 0 {
        n *= p;
        Rat::from_integer(n)
    } else {
        Rat::new(n, p)
    };
    if to_f64(&r).is_infinite() {
        return Err(format!("`{text}` is larger than the largest f64"));
    }
    Ok(r)
}

/// The exact value of a finite f64 (`None` for NaN and infinities).
#[must_use]
pub fn from_f64(v: f64) -> Option<Rat> {
    Rat::from_float(v)
}

/// The two f64 nearest `r` from below and above (equal when `r` is an f64); an end is
/// infinite when `r` lies beyond the largest finite f64.
#[must_use]
pub fn enclose(r: &Rat) -> (f64, f64) {
    let mut v = r.to_f64().unwrap_or(if r.is_negative() {
        f64::NEG_INFINITY
    } else {
        f64::INFINITY
    });
    if v.is_infinite() {
        v = f64::MAX.copysign(v);
    }
    // `to_f64` is close; step to the exact neighbours.
    loop {
        let x = exact(v);
        match x.cmp(r) {
            std::cmp::Ordering::Equal => return (v, v),
            std::cmp::Ordering::Less => {
                let up = next_up(v);
                if up.is_infinite() || exact(up) >= *r {
                    return if up.is_finite() && exact(up) == *r {
                        (up, up)
                    } else {
                        (v, up)
                    };
                }
                v = up;
            }
            std::cmp::Ordering::Greater => {
                let down = next_down(v);
                if down.is_infinite() || exact(down) <= *r {
                    return if down.is_finite() && exact(down) == *r {
                        (down, down)
                    } else {
                        (down, v)
                    };
                }
                v = down;
            }
        }
    }
}

/// The exact value of a finite f64.
fn exact(v: f64) -> Rat {
    Rat::from_float(v).unwrap_or_else(Rat::zero)
}

/// `r` rounded to the nearest f64 (ties to even), `±inf` beyond the f64 range.
#[must_use]
pub fn to_f64(r: &Rat) -> f64 {
    small_quotient(r).unwrap_or_else(|| nearest(r))
}

/// The largest integer magnitude below which every integer is an f64.
const EXACT_INTEGERS: u64 = 1 << 53;

/// `r` rounded to the nearest f64 when its numerator and denominator are both f64s: then
/// one IEEE division rounds their exact quotient, as [`nearest`] does, without big
/// integers.
fn small_quotient(r: &Rat) -> Option<f64> {
    let n = r.numer().to_i64()?;
    let d = r.denom().to_i64()?;
    let exact = |k: i64| k.unsigned_abs() <= EXACT_INTEGERS;
    #[allow(clippy::cast_precision_loss)] // both are exact f64s (checked)
    (exact(n) && exact(d)).then(|| n as f64 / d as f64)
}

/// `r` rounded to the nearest f64 from its enclosure: ties to even, `±inf` beyond the f64
/// range.
fn nearest(r: &Rat) -> f64 {
    let (lo, hi) = enclose(r);
    if lo == hi {
        return lo;
    }
    if lo.is_infinite() || hi.is_infinite() {
        // Beyond the largest f64: IEEE rounding overflows from MAX + half an ulp on.
        let max = exact(f64::MAX);
        let half_ulp = Rat::new(BigInt::one() << 970, BigInt::one());
        return if r.abs() < max + half_ulp {
            f64::MAX.copysign(lo + hi)
        } else {
            f64::INFINITY.copysign(lo + hi)
        };
    }
    let (dl, dh) = (r.clone() - exact(lo), exact(hi) - r.clone());
    match dl.cmp(&dh) {
        std::cmp::Ordering::Less => lo,
        std::cmp::Ordering::Greater => hi,
        std::cmp::Ordering::Equal if lo.to_bits() % 2 == 0 => lo,
        std::cmp::Ordering::Equal => hi,
    }
}

/// The smallest f64 greater than `x` (`+inf` stays `+inf`, NaN stays NaN).
#[must_use]
pub fn next_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        return x;
    }
    if x == 0.0 {
        return f64::from_bits(1);
    }
    let bits = x.to_bits();
    f64::from_bits(if x > 0.0 { bits + 1 } else { bits - 1 })
}

/// The largest f64 smaller than `x` (`-inf` stays `-inf`, NaN stays NaN).
#[must_use]
pub fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

/// Whether `r` is an integer.
#[must_use]
pub fn is_integer(r: &Rat) -> bool {
    r.denom().is_one()
}

/// `r` as an `i64` when it is an integer that fits.
#[must_use]
pub fn as_i64(r: &Rat) -> Option<i64> {
    is_integer(r).then(|| r.numer().to_i64()).flatten()
}

/// The rational as the expression language writes it: a decimal when its expansion ends
/// within 30 significant digits, else `p/q`; both parse back to the same value.
#[must_use]
pub fn format_rat(r: &Rat) -> String {
    if let Some(d) = terminating_decimal(r) {
        return d;
    }
    format!("{}/{}", r.numer(), r.denom())
}

/// `r` as a decimal of at most 30 significant digits, when it has one.
fn terminating_decimal(r: &Rat) -> Option<String> {
    let mut d = r.denom().clone();
    let (two, five) = (BigInt::from(2), BigInt::from(5));
    let (mut twos, mut fives) = (0usize, 0usize);
    while (&d % &two).is_zero() {
        d /= &two;
        twos += 1;
    }
    while (&d % &five).is_zero() {
        d /= &five;
        fives += 1;
    }
    if !d.is_one() {
        return None;
    }
    let k = twos.max(fives);
    let scaled = r.numer() * num_traits::pow(BigInt::from(10), k) / r.denom();
    let digits = scaled.abs().to_string();
    if digits.trim_end_matches('0').trim_start_matches('0').len() > 30 {
        return None;
    }
    let sign = if scaled.is_negative() { "-" } else { "" };
    if k == 0 {
        return Some(format!("{sign}{digits}"));
    }
    let padded = format!("{digits:0>width$}", width = k + 1);
    let (int, frac) = padded.split_at(padded.len() - k);
    let frac = frac.trim_end_matches('0');
    Some(if frac.is_empty() {
        format!("{sign}{int}")
    } else {
        format!("{sign}{int}.{frac}")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(s: &str) -> Rat {
        parse_decimal(s).unwrap()
    }

    #[test]
    fn literals_are_exact() {
        assert_eq!(r("0.1") + r("0.2"), r("0.3"));
        assert_eq!(r("1e-3"), Rat::new(1.into(), 1000.into()));
        assert_eq!(r("2.50"), Rat::new(5.into(), 2.into()));
        assert_eq!(r("007"), Rat::from_integer(7.into()));
        assert!(r("1") - r("1e-17") < r("1"));
        assert!(parse_decimal("1e400").is_err());
        assert!(parse_decimal("1e-999999999").is_err());
        assert!(parse_decimal("1.2.3").is_err());
        assert_eq!(r("0e999999"), Rat::zero());
    }

    #[test]
    fn rounding_matches_the_standard_library() {
        for s in [
            "0.1",
            "0.3",
            "1e-300",
            "123456789.123456789",
            "2.5e-320",
            "1.7976931348623157e308",
            "9007199254740993",
        ] {
            let v: f64 = s.parse().unwrap();
            assert_eq!(to_f64(&r(s)), v, "{s}");
            let (lo, hi) = enclose(&r(s));
            assert!(lo <= v && v <= hi && (lo == hi || next_up(lo) == hi), "{s}");
        }
        let third = Rat::new(1.into(), 3.into());
        let (lo, hi) = enclose(&third);
        assert!(exact(lo) < third && third < exact(hi) && next_up(lo) == hi);
    }

    proptest::proptest! {
        #[test]
        fn small_quotients_round_as_the_enclosure_does(
            n in -(1i64 << 53)..=(1i64 << 53),
            d in 1i64..=(1i64 << 53),
            shift in 0u32..12,
        ) {
            // Small denominators too, where quotients are often exact or ties.
            let d = (d >> (4 * shift)).max(1);
            let q = Rat::new(n.into(), d.into());
            proptest::prop_assert_eq!(small_quotient(&q).map(f64::to_bits), Some(nearest(&q).to_bits()));
        }
    }

    #[test]
    fn big_quotients_take_the_enclosure() {
        let big = Rat::new((BigInt::one() << 53) + 1, 2.into());
        assert_eq!(small_quotient(&big), None);
        assert_eq!(to_f64(&big), nearest(&big));
        assert_eq!(to_f64(&r("9007199254740993")), 9007199254740992.0);
    }

    #[test]
    fn formats_read_back() {
        for s in ["0.1", "2.5", "1000", "1e-20"] {
            assert_eq!(r(&format_rat(&r(s))), r(s), "{s}");
        }
        assert_eq!(format_rat(&-r("2.5")), "-2.5");
        assert_eq!(format_rat(&Rat::new(1.into(), 3.into())), "1/3");
        assert_eq!(format_rat(&r("0.25")), "0.25");
        assert_eq!(format_rat(&r("1e-20")), "0.00000000000000000001");
    }
}
