//! Taylor polynomials via memoised differentiation and substitution.

use super::number::Rational;
use super::simplify::{add_all, error, mul_all, num};
use super::store::{node, Expr, FxMap, Symbol};
use super::subst::rebuild;
use super::walk;

/// The Taylor polynomial of `e` in `s` about `s = 0`, up to and including `s^order`:
/// `sum_{k=0}^{order} (d^k e / d s^k)(0) / k! * s^k`.
///
/// The derivatives come from [`super::diff::diff`] (memoised in the store, so each order
/// costs one visit per new node) and the evaluation at `s = 0` shares one substitution memo
/// across all orders. Coefficients are kept as they come out of substitution (not
/// expanded). Where a derivative is singular at zero (`sqrt(s)`, `ln(s)`, `1/s`) the result
/// is the sticky error node of that singularity; orders beyond `33` overflow `k!` in `i128`
/// and give [`super::CasError::Overflow`].
///
/// ```
/// use enbeam_derive::cas::{series::series, Expr, Rational, Symbol};
/// let x = Symbol::new("x");
/// let xe = x.expr();
/// assert_eq!(series(xe.exp(), x, 2), 1 + xe + xe.powi(2) / 2);
/// ```
pub fn series(e: Expr, s: Symbol, order: u32) -> Expr {
    let mut memo: FxMap<Expr, Expr> = FxMap::default();
    memo.insert(s.expr(), Expr::zero());
    let mut terms = Vec::with_capacity(order as usize + 1);
    let mut d = e;
    let mut fact = Rational::ONE;
    for k in 0..=order {
        if k > 0 {
            d = d.diff(s);
            fact = match fact.mul(Rational::int(k as i64)) {
                Ok(f) => f,
                Err(err) => return error(err),
            };
        }
        let c = at_zero(d, &mut memo);
        if c.check().is_err() {
            return c;
        }
        if c.is_zero() {
            continue;
        }
        let inv = match fact.recip() {
            Ok(r) => r,
            Err(err) => return error(err),
        };
        terms.push(mul_all(&[num(inv), c, s.expr().powi(k as i64)]));
    }
    add_all(&terms)
}

/// Substitute with a memo shared across calls (the substitution `s -> 0` is preloaded).
fn at_zero(e: Expr, memo: &mut FxMap<Expr, Expr>) -> Expr {
    if let Some(&r) = memo.get(&e) {
        return r;
    }
    let mut stack: Vec<(Expr, bool)> = vec![(e, false)];
    while let Some((x, ready)) = stack.pop() {
        if memo.contains_key(&x) {
            continue;
        }
        let n = node(x);
        if !ready {
            stack.push((x, true));
            for k in walk::children(&n) {
                if !memo.contains_key(&k) {
                    stack.push((k, false));
                }
            }
            continue;
        }
        let r = rebuild(x, &n, memo);
        memo.insert(x, r);
    }
    memo[&e]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_series() {
        let x = Symbol::new("x");
        let xe = x.expr();
        assert_eq!(
            series(xe.sin(), x, 5),
            xe - xe.powi(3) / 6 + xe.powi(5) / 120
        );
        assert_eq!(
            series((Expr::one() - xe).recip(), x, 3),
            1 + xe + xe.powi(2) + xe.powi(3)
        );
        assert!(series(xe.ln(), x, 2).check().is_err());
    }
}
