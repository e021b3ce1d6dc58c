//! Exact rational numbers with checked arithmetic: overflow is an error, never a wrap.

use super::CasError;
use std::cmp::Ordering;
use std::fmt;

/// An exact rational `num / den` in lowest terms with `den > 0`.
///
/// Backed by `i128`; every operation is checked and returns [`CasError::Overflow`]
/// instead of wrapping. The derivation's coefficients are small, so `i128` suffices and
/// keeps arithmetic allocation-free (a big-rational crate would cost a dependency and
/// an allocation per coefficient for no benefit here).
// Packed to 8-byte alignment: 32 bytes like `i128`'s 16-byte alignment would give, but
// operand pairs `(Expr, Rational)` take 40 bytes instead of 48 (less memory per node).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[repr(Rust, packed(8))]
pub struct Rational {
    num: i128,
    den: i128,
}

impl std::hash::Hash for Rational {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        state.write_u64(self.hash_word());
    }
}

/// Whether `x` fits `i64` (then products of two such values cannot overflow `i128`).
#[inline]
fn small(x: i128) -> bool {
    x as i64 as i128 == x
}

fn gcd(mut a: i128, mut b: i128) -> i128 {
    a = a.abs();
    b = b.abs();
    if let (Ok(x), Ok(y)) = (u64::try_from(a), u64::try_from(b)) {
        return gcd64(x, y) as i128;
    }
    while b != 0 {
        let t = a % b;
        a = b;
        b = t;
    }
    a
}

/// Binary gcd on `u64` (the common case; `i128` division is slow).
fn gcd64(mut a: u64, mut b: u64) -> u64 {
    if a == 0 {
        return b;
    }
    if b == 0 {
        return a;
    }
    let shift = (a | b).trailing_zeros();
    a >>= a.trailing_zeros();
    loop {
        b >>= b.trailing_zeros();
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        b -= a;
        if b == 0 {
            return a << shift;
        }
    }
}

// Checked arithmetic returns `Result`, so these cannot be the `std::ops` traits.
#[allow(clippy::should_implement_trait)]
impl Rational {
    /// Zero.
    pub const ZERO: Rational = Rational { num: 0, den: 1 };
    /// One.
    pub const ONE: Rational = Rational { num: 1, den: 1 };
    /// Minus one.
    pub const MINUS_ONE: Rational = Rational { num: -1, den: 1 };
    /// One half.
    pub const HALF: Rational = Rational { num: 1, den: 2 };

    /// The integer `n`.
    pub const fn int(n: i64) -> Rational {
        Rational {
            num: n as i128,
            den: 1,
        }
    }

    /// `num / den` reduced; errors on a zero denominator or overflow.
    pub fn new(num: i128, den: i128) -> Result<Rational, CasError> {
        if den == 0 {
            return Err(CasError::DivisionByZero);
        }
        let g = gcd(num, den);
        let (mut n, mut d) = if g == 1 {
            (num, den)
        } else {
            (num / g, den / g)
        };
        if d < 0 {
            n = n.checked_neg().ok_or(CasError::Overflow)?;
            d = d.checked_neg().ok_or(CasError::Overflow)?;
        }
        Ok(Rational { num: n, den: d })
    }

    /// One word for the usual small values (consistent with `Eq`: equal rationals have
    /// equal reduced fields).
    #[inline]
    pub(crate) fn hash_word(self) -> u64 {
        let fold = |x: i128| (x as u64) ^ ((x >> 64) as u64).rotate_left(29);
        fold(self.num) ^ fold(self.den).rotate_left(32)
    }

    /// Numerator (sign carrier).
    pub fn numer(self) -> i128 {
        self.num
    }

    /// Denominator (always positive).
    pub fn denom(self) -> i128 {
        self.den
    }

    /// Whether this is an integer.
    pub fn is_integer(self) -> bool {
        self.den == 1
    }

    /// Whether this is zero.
    pub fn is_zero(self) -> bool {
        self.num == 0
    }

    /// Whether this is one.
    pub fn is_one(self) -> bool {
        self.num == 1 && self.den == 1
    }

    /// Whether this is strictly negative.
    pub fn is_negative(self) -> bool {
        self.num < 0
    }

    /// Whether this is strictly positive.
    pub fn is_positive(self) -> bool {
        self.num > 0
    }

    /// Checked sum.
    #[inline]
    pub fn add(self, o: Rational) -> Result<Rational, CasError> {
        if self.den == 1 && o.den == 1 {
            return Ok(Rational {
                num: self.num.checked_add(o.num).ok_or(CasError::Overflow)?,
                den: 1,
            });
        }
        let g = gcd(self.den, o.den);
        let a = self.num.checked_mul(o.den / g).ok_or(CasError::Overflow)?;
        let b = o.num.checked_mul(self.den / g).ok_or(CasError::Overflow)?;
        let n = a.checked_add(b).ok_or(CasError::Overflow)?;
        let d = (self.den / g)
            .checked_mul(o.den)
            .ok_or(CasError::Overflow)?;
        Rational::new(n, d)
    }

    /// Checked difference.
    pub fn sub(self, o: Rational) -> Result<Rational, CasError> {
        self.add(o.neg()?)
    }

    /// Checked negation.
    pub fn neg(self) -> Result<Rational, CasError> {
        Ok(Rational {
            num: self.num.checked_neg().ok_or(CasError::Overflow)?,
            den: self.den,
        })
    }

    /// Checked product.
    #[inline]
    pub fn mul(self, o: Rational) -> Result<Rational, CasError> {
        if self.den == 1 && o.den == 1 {
            if small(self.num) && small(o.num) {
                return Ok(Rational {
                    num: self.num * o.num,
                    den: 1,
                });
            }
            return Ok(Rational {
                num: self.num.checked_mul(o.num).ok_or(CasError::Overflow)?,
                den: 1,
            });
        }
        let g1 = gcd(self.num, o.den).max(1);
        let g2 = gcd(o.num, self.den).max(1);
        let n = (self.num / g1)
            .checked_mul(o.num / g2)
            .ok_or(CasError::Overflow)?;
        let d = (self.den / g2)
            .checked_mul(o.den / g1)
            .ok_or(CasError::Overflow)?;
        Rational::new(n, d)
    }

    /// Checked reciprocal; zero is [`CasError::DivisionByZero`].
    pub fn recip(self) -> Result<Rational, CasError> {
        Rational::new(self.den, self.num)
    }

    /// Checked quotient.
    pub fn div(self, o: Rational) -> Result<Rational, CasError> {
        self.mul(o.recip()?)
    }

    /// `self^n` for an integer `n` (negative allowed unless `self` is zero).
    pub fn powi(self, n: i128) -> Result<Rational, CasError> {
        let mut base = if n < 0 { self.recip()? } else { self };
        let mut e = n.unsigned_abs();
        let mut acc = Rational::ONE;
        while e > 0 {
            if e & 1 == 1 {
                acc = acc.mul(base)?;
            }
            e >>= 1;
            if e > 0 {
                base = base.mul(base)?;
            }
        }
        Ok(acc)
    }

    /// The exact `q`-th root of a non-negative rational if it is rational.
    pub fn exact_root(self, q: u32) -> Option<Rational> {
        if self.num < 0 {
            return None;
        }
        let n = int_root(self.num, q)?;
        let d = int_root(self.den, q)?;
        Some(Rational { num: n, den: d })
    }

    /// Nearest `f64`.
    pub fn to_f64(self) -> f64 {
        self.num as f64 / self.den as f64
    }

    /// The integer value, if this is an integer that fits `i64`.
    pub fn to_i64(self) -> Option<i64> {
        if self.den == 1 {
            i64::try_from(self.num).ok()
        } else {
            None
        }
    }
}

fn int_root(x: i128, q: u32) -> Option<i128> {
    if x < 2 || q == 1 {
        return Some(x);
    }
    let guess = (x as f64).powf(1.0 / q as f64).round() as i128;
    [guess - 1, guess, guess + 1]
        .into_iter()
        .find(|&c| c >= 0 && c.checked_pow(q) == Some(x))
}

impl PartialOrd for Rational {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Rational {
    fn cmp(&self, o: &Self) -> Ordering {
        // Same result as the cross-multiplication below whenever that cannot overflow.
        if self.den == o.den
            && (self.den == 1 || (small(self.num) && small(o.num) && small(self.den)))
        {
            return { self.num }.cmp(&{ o.num });
        }
        // Cross-multiplication can overflow for huge values: compare as f64 first, then
        // exactly via i128 where it fits (it does for every coefficient we produce).
        match (self.num.checked_mul(o.den), o.num.checked_mul(self.den)) {
            (Some(a), Some(b)) => a.cmp(&b),
            _ => self
                .to_f64()
                .partial_cmp(&o.to_f64())
                .unwrap_or(Ordering::Equal),
        }
    }
}

impl fmt::Display for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.den == 1 {
            let n = self.num;
            write!(f, "{n}")
        } else {
            let (n, d) = (self.num, self.den);
            write!(f, "{n}/{d}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_reduces() {
        let a = Rational::new(2, 4).unwrap();
        assert_eq!(a, Rational::HALF);
        assert_eq!(a.add(Rational::HALF).unwrap(), Rational::ONE);
        assert_eq!(Rational::new(3, -6).unwrap(), Rational::new(-1, 2).unwrap());
    }

    #[test]
    fn overflow_is_an_error() {
        let big = Rational::new(i128::MAX, 1).unwrap();
        assert_eq!(big.add(Rational::ONE), Err(CasError::Overflow));
        assert_eq!(big.mul(Rational::int(2)), Err(CasError::Overflow));
        assert_eq!(Rational::ZERO.recip(), Err(CasError::DivisionByZero));
        assert_eq!(Rational::ZERO.powi(-1), Err(CasError::DivisionByZero));
    }

    #[test]
    fn binary_gcd_agrees() {
        fn euclid(mut a: u64, mut b: u64) -> u64 {
            while b != 0 {
                (a, b) = (b, a % b);
            }
            a
        }
        for a in 0..60u64 {
            for b in 0..60u64 {
                assert_eq!(gcd64(a * 7, b * 3), euclid(a * 7, b * 3));
            }
        }
        assert_eq!(gcd(-12, 18), 6);
        assert_eq!(gcd(i128::MAX, 1 << 100), 1);
    }

    #[test]
    fn roots() {
        assert_eq!(
            Rational::new(9, 4).unwrap().exact_root(2),
            Some(Rational::new(3, 2).unwrap())
        );
        assert_eq!(Rational::int(2).exact_root(2), None);
    }
}
