//! Expansion (distribute products over sums, multiply out positive integer powers of sums)
//! and collection of coefficients with respect to a set of symbols.

use super::number::Rational;
use super::simplify::{self, add_all, mul_all, num, pow};
use super::store::{node, Expr, FxMap, Node, Symbol};
use super::walk;
use std::collections::BTreeSet;

/// A sum as explicit terms `coef * term`, terms never numbers or sums (the constant is the
/// term `1`).
type Terms = Vec<(Expr, Rational)>;

/// Expand `e`: distribute products over sums and multiply out positive integer powers of
/// sums, everywhere (also inside function arguments and under non-integer or negative
/// powers, whose bases are expanded but not multiplied out: `1/(x+1)^2` stays a power of
/// `x + 1`). Memoised over the DAG: each distinct node is expanded once per call.
///
/// ```
/// use enbeam_derive::cas::{expand::expand, Expr};
/// let (x, y) = (Expr::sym("x"), Expr::sym("y"));
/// assert_eq!(expand((x + y).powi(2)), x.powi(2) + 2 * x * y + y.powi(2));
/// ```
pub fn expand(e: Expr) -> Expr {
    Expander::default().expand(e)
}

#[derive(Default)]
struct Expander {
    memo: FxMap<Expr, Expr>,
}

/// Whether an expanded product still needs distributing (a sum, or a product with a
/// sum raised to a positive integer power).
fn needs_distribution(e: Expr) -> bool {
    match node(e) {
        Node::Add(..) => true,
        Node::Mul(_, fs) => fs
            .iter()
            .any(|&(b, k)| k.is_integer() && k.is_positive() && matches!(node(b), Node::Add(..))),
        _ => false,
    }
}

/// The explicit terms of a sum, flattening the nested form `c * (sum)` that canonical sums
/// keep when a number multiplies a sum.
fn push_terms(e: Expr, scale: Rational, out: &mut Terms) -> Result<(), super::CasError> {
    match node(e) {
        Node::Num(r) => out.push((Expr::one(), r.mul(scale)?)),
        Node::Add(c, ts) => {
            if !c.is_zero() {
                out.push((Expr::one(), c.mul(scale)?));
            }
            for &(t, k) in ts.iter() {
                push_terms(t, k.mul(scale)?, out)?;
            }
        }
        Node::Mul(c, _) if !c.is_one() => {
            let unit = mul_all(&[num(c.recip()?), e]);
            push_terms(unit, c.mul(scale)?, out)?;
        }
        _ => out.push((e, scale)),
    }
    Ok(())
}

fn build(terms: &Terms) -> Expr {
    let parts: Vec<Expr> = terms.iter().map(|&(t, c)| mul_all(&[num(c), t])).collect();
    add_all(&parts)
}

impl Expander {
    fn expand(&mut self, e: Expr) -> Expr {
        if let Some(&r) = self.memo.get(&e) {
            return r;
        }
        // Post-order over the nodes not yet expanded (explicit stack: deep DAGs are fine).
        let mut stack: Vec<(Expr, bool)> = vec![(e, false)];
        while let Some((x, ready)) = stack.pop() {
            if self.memo.contains_key(&x) {
                continue;
            }
            let n = node(x);
            if !ready {
                stack.push((x, true));
                for k in walk::children(&n) {
                    if !self.memo.contains_key(&k) {
                        stack.push((k, false));
                    }
                }
                continue;
            }
            let r = self.expand_node(x, &n);
            self.memo.insert(x, r);
        }
        self.memo[&e]
    }

    /// The expanded terms of an expression whose children may or may not be expanded.
    fn terms(&mut self, e: Expr) -> Result<Terms, super::CasError> {
        let x = self.expand(e);
        let mut out = Vec::new();
        push_terms(x, Rational::ONE, &mut out)?;
        Ok(out)
    }

    /// The product of two expanded sums.
    fn multiply(&mut self, a: &Terms, b: &Terms) -> Result<Terms, super::CasError> {
        let mut out = Vec::with_capacity(a.len() * b.len());
        for &(ta, ca) in a {
            for &(tb, cb) in b {
                let c = ca.mul(cb)?;
                let m = mul_all(&[ta, tb]);
                if needs_distribution(m) {
                    // Factors can merge into a sum again: sqrt(x+1)*sqrt(x+1) = x + 1.
                    for (t, k) in self.terms(m)? {
                        out.push((t, k.mul(c)?));
                    }
                } else {
                    push_terms(m, c, &mut out)?;
                }
            }
        }
        // Collect like terms now, so that long products stay small.
        let mut collected = Vec::new();
        push_terms(build(&out), Rational::ONE, &mut collected)?;
        Ok(collected)
    }

    fn expand_node(&mut self, x: Expr, n: &Node) -> Expr {
        match self.try_expand_node(x, n) {
            Ok(e) => e,
            Err(err) => simplify::error(err),
        }
    }

    fn try_expand_node(&mut self, x: Expr, n: &Node) -> Result<Expr, super::CasError> {
        Ok(match n {
            Node::Add(c, ts) => {
                let mut out: Terms = vec![(Expr::one(), *c)];
                for &(t, k) in ts.iter() {
                    push_terms(self.memo[&t], k, &mut out)?;
                }
                build(&out)
            }
            Node::Mul(c, fs) => {
                let mut acc: Terms = vec![(Expr::one(), *c)];
                let mut monomial: Vec<Expr> = Vec::new();
                for &(b, k) in fs.iter() {
                    let eb = self.memo[&b];
                    if k.is_integer() && k.is_positive() && matches!(node(eb), Node::Add(..)) {
                        let base = self.terms(eb)?;
                        let mut p = base.clone();
                        for _ in 1..k.numer() {
                            p = self.multiply(&p, &base)?;
                        }
                        acc = self.multiply(&acc, &p)?;
                    } else {
                        monomial.push(pow(eb, k));
                    }
                }
                let m = mul_all(&monomial);
                let mt = if needs_distribution(m) {
                    self.terms(m)?
                } else {
                    let mut v = Vec::new();
                    push_terms(m, Rational::ONE, &mut v)?;
                    v
                };
                build(&self.multiply(&acc, &mt)?)
            }
            Node::Fun(f, args) => {
                let a: Vec<Expr> = args.iter().map(|k| self.memo[k]).collect();
                simplify::fun(*f, &a)
            }
            _ => x,
        })
    }
}

/// Collect `e` with respect to `symbols`: expand it, then group its terms by their
/// *monomial*, the product of the factors that contain any of `symbols` (for polynomial
/// dependence, a product of powers of them; the constant monomial is `1`). Returns
/// `(monomial, coefficient)` pairs, coefficients free of `symbols` and non-zero, sorted by
/// the structural order of the monomials (the constant first).
///
/// ```
/// use enbeam_derive::cas::{expand::collect, Expr, Symbol};
/// let (a, b, x) = (Expr::sym("a"), Expr::sym("b"), Symbol::new("x"));
/// let e = (a + x.expr()) * (b + x.expr());
/// assert_eq!(
///     collect(e, &[x]),
///     vec![(Expr::one(), a * b), (x.expr(), a + b), (x.expr().powi(2), Expr::one())]
/// );
/// ```
pub fn collect(e: Expr, symbols: &[Symbol]) -> Vec<(Expr, Expr)> {
    let x = expand(e);
    let mut terms = Vec::new();
    if let Err(err) = push_terms(x, Rational::ONE, &mut terms) {
        return vec![(Expr::one(), simplify::error(err))];
    }
    let wanted: BTreeSet<Symbol> = symbols.iter().copied().collect();
    let mut depends: FxMap<Expr, bool> = FxMap::default();
    let mut contains = |f: Expr| -> bool {
        if let Some(&d) = depends.get(&f) {
            return d;
        }
        let d = walk::postorder(&[f])
            .into_iter()
            .any(|y| matches!(node(y), Node::Sym(s) if wanted.contains(&s)));
        depends.insert(f, d);
        d
    };
    let mut groups: Vec<(Expr, Vec<Expr>)> = Vec::new();
    let mut index: FxMap<Expr, usize> = FxMap::default();
    for (t, c) in terms {
        let factors: Vec<(Expr, Rational)> = match node(t) {
            Node::Mul(k, fs) if k.is_one() => fs.to_vec(),
            _ => vec![(t, Rational::ONE)],
        };
        let mut mono = Vec::new();
        let mut coef = vec![num(c)];
        for (b, k) in factors {
            if contains(b) {
                mono.push(pow(b, k));
            } else {
                coef.push(pow(b, k));
            }
        }
        let m = mul_all(&mono);
        let c = mul_all(&coef);
        match index.get(&m) {
            Some(&i) => groups[i].1.push(c),
            None => {
                index.insert(m, groups.len());
                groups.push((m, vec![c]));
            }
        }
    }
    let mut out: Vec<(Expr, Expr)> = groups
        .into_iter()
        .map(|(m, cs)| (m, add_all(&cs)))
        .filter(|(_, c)| !c.is_zero())
        .collect();
    out.sort_by(|a, b| simplify::cmp(a.0, b.0));
    out
}

/// The coefficient of `s` (to the first power) in the expansion of `e`: for `e` linear in
/// `s`, `e = coefficient(e, s) * s + (terms free of s)`. Zero when `s` occurs only in
/// other powers or inside functions.
pub fn coefficient(e: Expr, s: Symbol) -> Expr {
    let target = s.expr();
    collect(e, &[s])
        .into_iter()
        .find(|(m, _)| *m == target)
        .map_or_else(Expr::zero, |(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distributes() {
        let (x, y) = (Expr::sym("x"), Expr::sym("y"));
        let e = (x + 1) * (x - 1) - x.powi(2);
        assert_eq!(expand(e), Expr::int(-1));
        assert_eq!(expand(2 * (x + y) - 2 * x), 2 * y);
        let s = (x + Expr::one()).sqrt();
        assert_eq!(expand(s * (s + y)), x + 1 + s * y);
        let cube: Expr = x.powi(3) + 3 * x.powi(2) * y + 3 * x * y.powi(2) + y.powi(3);
        assert_eq!(expand((x + y).powi(3).sin()), cube.sin());
    }

    #[test]
    fn coefficients() {
        let (a, x, y) = (Expr::sym("a"), Symbol::new("x"), Symbol::new("y"));
        let (xe, ye) = (x.expr(), y.expr());
        let e = (a * xe + ye) * (1 + a) + xe.powi(2);
        assert_eq!(coefficient(e, x), a + a.powi(2));
        assert_eq!(coefficient(e, y), 1 + a);
        let c = collect(e, &[x, y]);
        assert_eq!(c.len(), 3);
        assert!(collect(Expr::zero(), &[x]).is_empty());
    }
}
