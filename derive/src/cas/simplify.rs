//! Canonical forms at construction (as SymPy and SymEngine do): flattening, deterministic
//! structural ordering, collection of like terms and factors, number folding, and the
//! simplifications that the declared assumptions allow.

use super::func::Func;
use super::number::Rational;
use super::store::{intern, node, with_store, Expr, Node, Store};
use super::CasError;
use std::cmp::Ordering;
use std::rc::Rc;

/// The number `r`.
pub fn num(r: Rational) -> Expr {
    if r.is_zero() {
        return Expr::ZERO;
    }
    if r.is_one() {
        return Expr::ONE;
    }
    intern(Node::Num(r))
}

/// The error node for `e`.
pub fn error(e: CasError) -> Expr {
    intern(Node::Error(e))
}

fn kind_rank(n: &Node) -> u8 {
    match n {
        Node::Num(_) => 0,
        Node::Sym(_) => 1,
        Node::Mul(..) => 2,
        Node::Add(..) => 3,
        Node::Fun(..) => 4,
        Node::Error(_) => 5,
    }
}

/// A total order on expressions by structure only (never by handle or hash), so canonical
/// forms, and everything printed from them, are the same on every run and machine.
pub fn cmp(a: Expr, b: Expr) -> Ordering {
    if a == b {
        return Ordering::Equal;
    }
    with_store(|s| cmp_in(s, a, b))
}

/// [`cmp`] inside one borrow of the store (no node is cloned).
fn cmp_in(s: &Store, a: Expr, b: Expr) -> Ordering {
    if a == b {
        return Ordering::Equal;
    }
    let (na, nb) = (s.node(a), s.node(b));
    let ka = kind_rank(na);
    let kb = kind_rank(nb);
    if ka != kb {
        return ka.cmp(&kb);
    }
    match (na, nb) {
        (Node::Num(x), Node::Num(y)) => x.cmp(y),
        (Node::Sym(x), Node::Sym(y)) => s.symbol_info(*x).name.cmp(&s.symbol_info(*y).name),
        (Node::Mul(cx, fx), Node::Mul(cy, fy)) | (Node::Add(cx, fx), Node::Add(cy, fy)) => {
            // Compare from the last (largest) element, like graded orders: products of
            // higher symbols sort later.
            for ((ex, px), (ey, py)) in fx.iter().rev().zip(fy.iter().rev()) {
                let o = cmp_in(s, *ex, *ey).then(px.cmp(py));
                if o != Ordering::Equal {
                    return o;
                }
            }
            fx.len().cmp(&fy.len()).then(cx.cmp(cy))
        }
        (Node::Fun(f, xs), Node::Fun(g, ys)) => f.cmp(g).then_with(|| {
            for (x, y) in xs.iter().zip(ys.iter()) {
                let o = cmp_in(s, *x, *y);
                if o != Ordering::Equal {
                    return o;
                }
            }
            xs.len().cmp(&ys.len())
        }),
        (Node::Error(x), Node::Error(y)) => format!("{x:?}").cmp(&format!("{y:?}")),
        _ => Ordering::Equal,
    }
}

fn first_error(args: &[Expr]) -> Option<Expr> {
    args.iter()
        .copied()
        .find(|e| matches!(node(*e), Node::Error(_)))
}

macro_rules! tryr {
    ($e:expr) => {
        match $e {
            Ok(v) => v,
            Err(err) => return error(err),
        }
    };
}

/// `coef * term` for a term that is not a number (a product gets its coefficient scaled).
fn scale(term: Expr, coef: Rational) -> Expr {
    if coef.is_zero() {
        return num(Rational::ZERO);
    }
    if coef.is_one() {
        return term;
    }
    match node(term) {
        Node::Mul(c, fs) => {
            let c = tryr!(c.mul(coef));
            intern(Node::Mul(c, fs))
        }
        Node::Num(r) => num(tryr!(r.mul(coef))),
        Node::Error(_) => term,
        _ => intern(Node::Mul(coef, vec![(term, Rational::ONE)].into())),
    }
}

/// The product of canonical factors with coefficient one (`x` itself for `x^1`).
fn unit_product(fs: Rc<[(Expr, Rational)]>) -> Expr {
    if fs.len() == 1 && fs[0].1.is_one() {
        fs[0].0
    } else {
        intern(Node::Mul(Rational::ONE, fs))
    }
}

/// Canonical sum of `args`.
pub fn add_all(args: &[Expr]) -> Expr {
    if let Some(e) = first_error(args) {
        return e;
    }
    let scaled: Vec<(Expr, Rational)> = args.iter().map(|&a| (a, Rational::ONE)).collect();
    add_scaled(&scaled)
}

/// The sum behind a product's factors if they are exactly one sum to the power one.
fn single_sum(fs: &[(Expr, Rational)]) -> Option<(Rational, Rc<[(Expr, Rational)]>)> {
    match fs {
        [(b, k)] if k.is_one() => match node(*b) {
            Node::Add(c, ts) => Some((c, ts)),
            _ => None,
        },
        _ => None,
    }
}

/// Sort `(expr, _)` pairs by the structural order, in one borrow of the store.
fn sort_structural(v: &mut [(Expr, Rational)]) {
    if v.len() > 1 {
        with_store(|s| v.sort_by(|x, y| cmp_in(s, x.0, y.0)));
    }
}

/// Canonical sum `sum k_i * a_i` of scaled arguments, without interning the scaled terms.
pub(crate) fn add_scaled(args: &[(Expr, Rational)]) -> Expr {
    let mut constant = Rational::ZERO;
    let mut terms: Vec<(Expr, Rational)> = Vec::with_capacity(args.len());
    for &(a, k) in args {
        if k.is_zero() {
            continue;
        }
        match node(a) {
            Node::Error(_) => return a,
            Node::Num(r) => constant = tryr!(constant.add(tryr!(r.mul(k)))),
            Node::Add(c, ts) => {
                constant = tryr!(constant.add(tryr!(c.mul(k))));
                for &(t, kt) in ts.iter() {
                    terms.push((t, tryr!(kt.mul(k))));
                }
            }
            Node::Mul(c, fs) if !c.is_one() => {
                let kc = tryr!(c.mul(k));
                match single_sum(&fs) {
                    // `c * (sum)` distributes inside a sum: a term is never a sum (else
                    // `(x + 1) - (x + 1)` would not cancel).
                    Some((c2, ts)) => {
                        constant = tryr!(constant.add(tryr!(c2.mul(kc))));
                        for &(t, kt) in ts.iter() {
                            terms.push((t, tryr!(kt.mul(kc))));
                        }
                    }
                    None => terms.push((unit_product(fs), kc)),
                }
            }
            _ => terms.push((a, k)),
        }
    }
    sort_structural(&mut terms);
    let mut merged: Vec<(Expr, Rational)> = Vec::with_capacity(terms.len());
    for (t, c) in terms {
        match merged.last_mut() {
            Some(last) if last.0 == t => last.1 = tryr!(last.1.add(c)),
            _ => merged.push((t, c)),
        }
    }
    merged.retain(|(_, c)| !c.is_zero());
    match merged.len() {
        0 => num(constant),
        1 if constant.is_zero() => scale(merged[0].0, merged[0].1),
        _ => intern(Node::Add(constant, merged.into())),
    }
}

/// Canonical product of `args`.
pub fn mul_all(args: &[Expr]) -> Expr {
    mul_pairs(Rational::ONE, Vec::with_capacity(args.len()), args)
}

/// Canonical product `coef * prod b_i^k_i * prod extra`, where each `(b_i, k_i)` is a
/// canonical factor on its own (as taken from a canonical product, possibly with its
/// exponent changed, base not a number unless the exponent is the original one). Saves
/// interning the factors `b_i^k_i` separately.
pub(crate) fn mul_pairs(
    mut coef: Rational,
    mut factors: Vec<(Expr, Rational)>,
    extra: &[Expr],
) -> Expr {
    if let Some(e) = first_error(extra) {
        return e;
    }
    for &a in extra {
        match node(a) {
            Node::Num(r) => coef = tryr!(coef.mul(r)),
            Node::Mul(c, fs) => {
                coef = tryr!(coef.mul(c));
                factors.extend(fs.iter().copied());
            }
            _ => factors.push((a, Rational::ONE)),
        }
    }
    if coef.is_zero() {
        return num(Rational::ZERO);
    }
    sort_structural(&mut factors);
    let mut merged: Vec<(Expr, Rational)> = Vec::with_capacity(factors.len());
    for (b, e) in factors {
        match merged.last_mut() {
            // x^a x^b = x^(a+b): valid on the principal branch for every base.
            Some(last) if last.0 == b => last.1 = tryr!(last.1.add(e)),
            _ => merged.push((b, e)),
        }
    }
    merged.retain(|(_, e)| !e.is_zero());
    // Numeric bases with rational exponents (sqrt(2)) that became integral fold into coef;
    // merged exponents can also re-enable simplifications (e.g. Abs(x)^2 = x^2), so route
    // every factor whose exponent changed through `pow`.
    let mut out: Vec<(Expr, Rational)> = Vec::with_capacity(merged.len());
    let mut rebuilt = false;
    for (b, e) in merged {
        if matches!(node(b), Node::Num(_)) && e.is_integer() {
            let v = match node(b) {
                Node::Num(r) => tryr!(r.powi(e.numer())),
                _ => unreachable!(),
            };
            coef = tryr!(coef.mul(v));
            continue;
        }
        if let Node::Fun(Func::Abs, x) = node(b) {
            if e.is_integer() && e.numer() % 2 == 0 {
                out.push((x[0], e));
                rebuilt = true;
                continue;
            }
        }
        out.push((b, e));
    }
    if rebuilt {
        let mut parts: Vec<Expr> = out.iter().map(|&(b, e)| pow(b, e)).collect();
        parts.push(num(coef));
        return mul_all(&parts);
    }
    if coef.is_zero() {
        return num(Rational::ZERO);
    }
    match out.len() {
        0 => num(coef),
        1 if coef.is_one() && out[0].1.is_one() => out[0].0,
        _ => intern(Node::Mul(coef, out.into())),
    }
}

/// Canonical power `base ^ exp` for a rational exponent.
pub fn pow(base: Expr, exp: Rational) -> Expr {
    if exp.is_zero() {
        return num(Rational::ONE);
    }
    if exp.is_one() {
        return base;
    }
    match node(base) {
        Node::Error(_) => base,
        Node::Num(r) => pow_number(r, exp),
        Node::Mul(c, fs) => {
            if exp.is_integer() {
                // (c prod b^e)^n = c^n prod b^(e n) for integer n.
                let mut parts = Vec::with_capacity(fs.len() + 1);
                parts.push(num(tryr!(c.powi(exp.numer()))));
                for &(b, e) in fs.iter() {
                    parts.push(pow(b, tryr!(e.mul(exp))));
                }
                return mul_all(&parts);
            }
            // Non-integer exponent: distribute only over positive bases (and a positive
            // coefficient); the rest stays one opaque base.
            let mut parts = Vec::new();
            let mut rest: Vec<(Expr, Rational)> = Vec::new();
            let mut rest_coef = Rational::ONE;
            if c.is_positive() {
                parts.push(pow_number(c, exp));
            } else {
                rest_coef = c;
            }
            for &(b, e) in fs.iter() {
                if b.is_positive() {
                    parts.push(pow(b, tryr!(e.mul(exp))));
                } else if e.is_integer() && e.numer() % 2 == 0 && exp.denom() == 2 {
                    // (b^(2k))^(m/2) = |b|^(k m)
                    let k = tryr!(e.mul(exp));
                    parts.push(pow(abs(b), k));
                } else {
                    rest.push((b, e));
                }
            }
            if rest.is_empty() && rest_coef.is_one() {
                return mul_all(&parts);
            }
            let inner = if rest.len() == 1 && rest_coef.is_one() && rest[0].1.is_one() {
                rest[0].0
            } else {
                intern(Node::Mul(rest_coef, rest.into()))
            };
            if parts.is_empty() {
                return intern(Node::Mul(Rational::ONE, vec![(inner, exp)].into()));
            }
            parts.push(intern(Node::Mul(Rational::ONE, vec![(inner, exp)].into())));
            mul_all(&parts)
        }
        Node::Fun(Func::Abs, x) if exp.is_integer() && exp.numer() % 2 == 0 => pow(x[0], exp),
        _ => intern(Node::Mul(Rational::ONE, vec![(base, exp)].into())),
    }
}

fn pow_number(r: Rational, exp: Rational) -> Expr {
    if exp.is_integer() {
        return num(tryr!(r.powi(exp.numer())));
    }
    if r.is_zero() {
        return if exp.is_positive() {
            num(Rational::ZERO)
        } else {
            error(CasError::DivisionByZero)
        };
    }
    if r.is_one() {
        return num(Rational::ONE);
    }
    if r.is_negative() {
        return error(CasError::NotReal);
    }
    let q = exp.denom();
    let whole = exp.numer().div_euclid(q);
    let frac = tryr!(Rational::new(exp.numer().rem_euclid(q), q));
    let coef = tryr!(r.powi(whole));
    if let Some(root) = u32::try_from(q).ok().and_then(|q| r.exact_root(q)) {
        return num(tryr!(coef.mul(tryr!(root.powi(frac.numer())))));
    }
    if coef.is_one() {
        return intern(Node::Mul(Rational::ONE, vec![(num(r), frac)].into()));
    }
    intern(Node::Mul(coef, vec![(num(r), frac)].into()))
}

fn neg_coef(e: Expr) -> Option<Expr> {
    match node(e) {
        Node::Mul(c, _) if c.is_negative() => Some(-e),
        Node::Num(r) if r.is_negative() => Some(-e),
        _ => None,
    }
}

fn abs(x: Expr) -> Expr {
    fun(Func::Abs, &[x])
}

/// Canonical application of a named function, with the foldings at special values and
/// the assumption-based simplifications.
pub fn fun(f: Func, args: &[Expr]) -> Expr {
    if let Some(e) = first_error(args) {
        return e;
    }
    if args.len() != f.arity() {
        return error(CasError::Arity(f.name()));
    }
    let x = args[0];
    let xn = node(x);
    let zero = || num(Rational::ZERO);
    let is_zero = matches!(xn, Node::Num(r) if r.is_zero());
    match f {
        Func::Sin | Func::Atan => {
            if is_zero {
                return zero();
            }
            if let Some(m) = neg_coef(x) {
                return -fun(f, &[m]); // odd
            }
        }
        Func::Cos => {
            if is_zero {
                return num(Rational::ONE);
            }
            if let Some(m) = neg_coef(x) {
                return fun(f, &[m]); // even
            }
        }
        Func::Exp => {
            if is_zero {
                return num(Rational::ONE);
            }
        }
        Func::Ln => {
            if let Node::Num(r) = xn {
                if r.is_one() {
                    return zero();
                }
                if !r.is_positive() {
                    return error(CasError::NotReal);
                }
            }
        }
        Func::Abs => {
            if let Node::Num(r) = xn {
                return num(if r.is_negative() { tryr!(r.neg()) } else { r });
            }
            if x.is_nonnegative() {
                return x;
            }
            if let Some(m) = neg_coef(x) {
                return fun(f, &[m]);
            }
        }
        Func::Sign => {
            if let Node::Num(r) = xn {
                return num(if r.is_positive() {
                    Rational::ONE
                } else if r.is_negative() {
                    Rational::MINUS_ONE
                } else {
                    Rational::ZERO
                });
            }
            if x.is_positive() {
                return num(Rational::ONE);
            }
        }
        Func::Atan2 => {
            let xx = args[1];
            // atan2(y, x) = atan(y / x) for x > 0; atan2(0, x) = 0 then.
            if xx.is_positive() {
                return fun(Func::Atan, &[x * pow(xx, Rational::MINUS_ONE)]);
            }
        }
        Func::Ds(0) => return x,
        Func::Ds(n) => {
            if matches!(xn, Node::Num(_)) {
                return zero();
            }
            if let Node::Fun(Func::Ds(m), inner) = xn {
                return match n.checked_add(m) {
                    Some(k) => fun(Func::Ds(k), &inner),
                    None => error(CasError::Overflow),
                };
            }
        }
    }
    intern(Node::Fun(f, args.to_vec().into()))
}
