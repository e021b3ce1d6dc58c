//! Canonical forms at construction (as SymPy and SymEngine do): flattening, deterministic
//! structural ordering, collection of like terms and factors, number folding, and the
//! simplifications that the declared assumptions allow.

use super::func::Func;
use super::number::Rational;
use super::store::{with_store, Expr, Node, Store};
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
    with_store(|s| s.intern(Node::Num(r)))
}

/// [`num`] inside a borrow of the store.
pub(crate) fn num_in(s: &mut Store, r: Rational) -> Expr {
    if r.is_zero() {
        return Expr::ZERO;
    }
    if r.is_one() {
        return Expr::ONE;
    }
    s.intern(Node::Num(r))
}

/// The error node for `e`.
pub fn error(e: CasError) -> Expr {
    with_store(|s| s.intern(Node::Error(e)))
}

/// [`error`] inside a borrow of the store.
pub(crate) fn error_in(s: &mut Store, e: CasError) -> Expr {
    s.intern(Node::Error(e))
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
pub(crate) fn cmp_in(s: &Store, a: Expr, b: Expr) -> Ordering {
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

fn first_error_in(s: &Store, args: &[Expr]) -> Option<Expr> {
    args.iter()
        .copied()
        .find(|e| matches!(s.node(*e), Node::Error(_)))
}

macro_rules! tryr {
    ($s:expr, $e:expr) => {
        match $e {
            Ok(v) => v,
            Err(err) => return error_in($s, err),
        }
    };
}

/// `coef * term` for a term that is not a number (a product gets its coefficient scaled).
fn scale_in(s: &mut Store, term: Expr, coef: Rational) -> Expr {
    if coef.is_zero() {
        return num_in(s, Rational::ZERO);
    }
    if coef.is_one() {
        return term;
    }
    match s.node(term) {
        Node::Mul(c, fs) => {
            let fs = fs.clone();
            let c = tryr!(s, c.mul(coef));
            s.intern_mul(c, &fs)
        }
        Node::Num(r) => {
            let r = *r;
            num_in(s, tryr!(s, r.mul(coef)))
        }
        Node::Error(_) => term,
        _ => s.intern_mul(coef, &[(term, Rational::ONE)]),
    }
}

/// The product of canonical factors with coefficient one (`x` itself for `x^1`).
fn unit_product_in(s: &mut Store, fs: &[(Expr, Rational)]) -> Expr {
    if fs.len() == 1 && fs[0].1.is_one() {
        fs[0].0
    } else {
        s.intern_mul(Rational::ONE, fs)
    }
}

/// Canonical sum of `args`.
pub fn add_all(args: &[Expr]) -> Expr {
    with_store(|s| add_all_in(s, args))
}

/// [`add_all`] inside a borrow of the store.
pub(crate) fn add_all_in(s: &mut Store, args: &[Expr]) -> Expr {
    add_iter_in(s, args.iter().map(|&a| (a, Rational::ONE, false)))
}

/// Operand list of a sum or product.
type Terms = Rc<[(Expr, Rational)]>;

/// Sort `(expr, _)` pairs by the structural order (stable).
fn sort_structural_in(s: &Store, v: &mut [(Expr, Rational)]) {
    // Already sorted (the usual case for operands taken from canonical nodes): one pass.
    if v.windows(2)
        .all(|w| cmp_in(s, w[0].0, w[1].0) != Ordering::Greater)
    {
        return;
    }
    v.sort_by(|x, y| cmp_in(s, x.0, y.0));
}

/// Merge adjacent pairs with equal expressions (summing the rationals) and drop the pairs
/// whose rational is zero, in place.
fn merge_sorted(v: &mut Vec<(Expr, Rational)>) -> Result<(), CasError> {
    let mut w = 0usize;
    for r in 0..v.len() {
        let (t, c) = v[r];
        if w > 0 && v[w - 1].0 == t {
            v[w - 1].1 = v[w - 1].1.add(c)?;
        } else {
            v[w] = (t, c);
            w += 1;
        }
    }
    v.truncate(w);
    v.retain(|(_, c)| !c.is_zero());
    Ok(())
}

/// Canonical sum `sum k_i * a_i` of scaled arguments, without interning the scaled terms.
pub(crate) fn add_scaled(args: &[(Expr, Rational)]) -> Expr {
    with_store(|s| add_scaled_in(s, args))
}

/// [`add_scaled`] inside a borrow of the store.
pub(crate) fn add_scaled_in(s: &mut Store, args: &[(Expr, Rational)]) -> Expr {
    add_iter_in(s, args.iter().map(|&(a, k)| (a, k, false)))
}

/// The sum of terms `(t, k, unit)`: `k * t`, where `unit` marks the unit product `t` of a
/// product `k * t` with a coefficient other than one (as [`mul_term_in`] returns them): it
/// is taken as [`add_scaled_in`] takes such a product, without interning the product.
pub(crate) fn add_terms_in(s: &mut Store, args: &[(Expr, Rational, bool)]) -> Expr {
    add_iter_in(s, args.iter().copied())
}

/// [`add_scaled`] of an iterator of terms as [`add_terms_in`] takes them, inside a borrow
/// of the store.
fn add_iter_in(s: &mut Store, args: impl Iterator<Item = (Expr, Rational, bool)>) -> Expr {
    let mut terms = s.buf();
    let mut units = s.buf();
    let r = add_body(s, args, &mut terms, &mut units);
    s.recycle(terms);
    s.recycle(units);
    r
}

fn add_body(
    s: &mut Store,
    args: impl Iterator<Item = (Expr, Rational, bool)>,
    terms: &mut Vec<(Expr, Rational)>,
    units: &mut Vec<(Expr, Rational)>,
) -> Expr {
    let mut constant = Rational::ZERO;
    // Products with a coefficient other than one contribute their unit product (a single
    // factor `b^1` is `b` itself), taken after the other terms.
    let gathered: Result<Option<Expr>, CasError> = (|| {
        for (a, k, unit) in args {
            if k.is_zero() {
                continue;
            }
            if unit {
                units.push((a, k));
                continue;
            }
            match s.node(a) {
                Node::Error(_) => return Ok(Some(a)),
                Node::Num(r) => constant = constant.add(r.mul(k)?)?,
                Node::Add(c, ts) => {
                    constant = constant.add(c.mul(k)?)?;
                    for &(t, kt) in ts.iter() {
                        terms.push((t, kt.mul(k)?));
                    }
                }
                Node::Mul(c, fs) if !c.is_one() => {
                    let kc = c.mul(k)?;
                    // `c * (sum)` distributes inside a sum: a term is never a sum (else
                    // `(x + 1) - (x + 1)` would not cancel).
                    if let [(b, e)] = &fs[..] {
                        if let (true, Node::Add(c2, ts)) = (e.is_one(), s.node(*b)) {
                            constant = constant.add(c2.mul(kc)?)?;
                            for &(t, kt) in ts.iter() {
                                terms.push((t, kt.mul(kc)?));
                            }
                            continue;
                        }
                        if e.is_one() {
                            units.push((*b, kc));
                            continue;
                        }
                    }
                    let fs: Terms = fs.clone();
                    let u = unit_product_in(s, &fs);
                    units.push((u, kc));
                }
                _ => terms.push((a, k)),
            }
        }
        Ok(None)
    })();
    match gathered {
        Err(err) => return error_in(s, err),
        Ok(Some(e)) => return e,
        Ok(None) => {}
    }
    terms.extend_from_slice(units);
    sort_structural_in(s, terms);
    tryr!(s, merge_sorted(terms));
    match terms.len() {
        0 => num_in(s, constant),
        1 if constant.is_zero() => scale_in(s, terms[0].0, terms[0].1),
        _ => s.intern_add(constant, terms),
    }
}

/// Canonical product of `args`.
pub fn mul_all(args: &[Expr]) -> Expr {
    with_store(|s| mul_all_in(s, args))
}

/// [`mul_all`] inside a borrow of the store.
pub(crate) fn mul_all_in(s: &mut Store, args: &[Expr]) -> Expr {
    let factors = s.buf();
    mul_pairs_in(s, Rational::ONE, factors, args)
}

/// [`mul_pairs_in`] in its own borrow of the store (kept for crate-internal callers).
#[allow(dead_code)]
pub(crate) fn mul_pairs(coef: Rational, factors: Vec<(Expr, Rational)>, extra: &[Expr]) -> Expr {
    with_store(|s| mul_pairs_in(s, coef, factors, extra))
}

/// Canonical product `coef * prod b_i^k_i * prod extra`, where each `(b_i, k_i)` is a
/// canonical factor on its own (as taken from a canonical product, possibly with its
/// exponent changed, base not a number unless the exponent is the original one). Saves
/// interning the factors `b_i^k_i` separately. Inside a borrow of the store.
pub(crate) fn mul_pairs_in(
    s: &mut Store,
    coef: Rational,
    mut factors: Vec<(Expr, Rational)>,
    extra: &[Expr],
) -> Expr {
    let r = mul_body(s, coef, &mut factors, extra, None);
    s.recycle(factors);
    r
}

/// [`mul_pairs_in`] as a term of a sum, for [`add_terms_in`]: the sum of such terms is the
/// sum of the products, and a product with a coefficient other than one is never interned
/// itself (only its unit product, which the sum would make of it anyway).
pub(crate) fn mul_term_in(
    s: &mut Store,
    coef: Rational,
    mut factors: Vec<(Expr, Rational)>,
    extra: &[Expr],
) -> (Expr, Rational, bool) {
    let mut lazy = None;
    let e = mul_body(s, coef, &mut factors, extra, Some(&mut lazy));
    let term = match lazy {
        None => (e, Rational::ONE, false),
        Some(k) if factors.len() == 1 && factors[0].1.is_one() => {
            let b = factors[0].0;
            if matches!(s.node(b), Node::Add(..)) {
                // `k * (sum)` distributes into the sum, in place, as for `Mul(k, [b])`.
                (b, k, false)
            } else {
                (b, k, true)
            }
        }
        Some(k) => (s.intern_mul(Rational::ONE, &factors), k, true),
    };
    s.recycle(factors);
    term
}

/// The product; with `lazy`, a product with a coefficient other than one and at least one
/// factor is not interned: its coefficient goes to `lazy`, its factors stay in `factors`
/// (and the returned handle is meaningless).
fn mul_body(
    s: &mut Store,
    mut coef: Rational,
    factors: &mut Vec<(Expr, Rational)>,
    extra: &[Expr],
    lazy: Option<&mut Option<Rational>>,
) -> Expr {
    let gathered: Result<Option<Expr>, CasError> = (|| {
        for &a in extra {
            match s.node(a) {
                Node::Error(_) => return Ok(Some(a)),
                Node::Num(r) => coef = coef.mul(*r)?,
                Node::Mul(c, fs) => {
                    coef = coef.mul(*c)?;
                    factors.extend(fs.iter().copied());
                }
                _ => factors.push((a, Rational::ONE)),
            }
        }
        Ok(None)
    })();
    match gathered {
        Err(err) => return error_in(s, err),
        Ok(Some(e)) => return e,
        Ok(None) => {}
    }
    if coef.is_zero() {
        return num_in(s, Rational::ZERO);
    }
    sort_structural_in(s, factors);
    // x^a x^b = x^(a+b): valid on the principal branch for every base.
    tryr!(s, merge_sorted(factors));
    // Numeric bases with rational exponents (sqrt(2)) that became integral fold into coef;
    // merged exponents can also re-enable simplifications (e.g. Abs(x)^2 = x^2), so route
    // every factor whose exponent changed through `pow`.
    let mut rebuilt = false;
    let mut w = 0usize;
    let folded: Result<(), CasError> = (|| {
        for r in 0..factors.len() {
            let (b, e) = factors[r];
            match s.node(b) {
                Node::Num(n) if e.is_integer() => coef = coef.mul(n.powi(e.numer())?)?,
                Node::Fun(Func::Abs, x) if e.is_integer() && e.numer() % 2 == 0 => {
                    factors[w] = (x[0], e);
                    w += 1;
                    rebuilt = true;
                }
                _ => {
                    factors[w] = (b, e);
                    w += 1;
                }
            }
        }
        Ok(())
    })();
    tryr!(s, folded);
    factors.truncate(w);
    let out = factors;
    if rebuilt {
        let mut parts: Vec<Expr> = Vec::with_capacity(out.len() + 1);
        for &(b, e) in out.iter() {
            let p = pow_in(s, b, e);
            parts.push(p);
        }
        let c = num_in(s, coef);
        parts.push(c);
        return mul_all_in(s, &parts);
    }
    if coef.is_zero() {
        return num_in(s, Rational::ZERO);
    }
    match out.len() {
        0 => num_in(s, coef),
        1 if coef.is_one() && out[0].1.is_one() => out[0].0,
        _ if !coef.is_one() && lazy.is_some() => {
            if let Some(l) = lazy {
                *l = Some(coef);
            }
            Expr::ZERO
        }
        _ => s.intern_mul(coef, out),
    }
}

/// Canonical power `base ^ exp` for a rational exponent.
pub fn pow(base: Expr, exp: Rational) -> Expr {
    with_store(|s| pow_in(s, base, exp))
}

/// [`pow`] inside a borrow of the store.
pub(crate) fn pow_in(s: &mut Store, base: Expr, exp: Rational) -> Expr {
    if exp.is_zero() {
        return num_in(s, Rational::ONE);
    }
    if exp.is_one() {
        return base;
    }
    match s.node(base) {
        Node::Error(_) => base,
        Node::Num(r) => {
            let r = *r;
            pow_number_in(s, r, exp)
        }
        Node::Mul(c, fs) => {
            let (c, fs) = (*c, fs.clone());
            if exp.is_integer() {
                // (c prod b^e)^n = c^n prod b^(e n) for integer n.
                let mut parts = Vec::with_capacity(fs.len() + 1);
                let cn = tryr!(s, c.powi(exp.numer()));
                parts.push(num_in(s, cn));
                for &(b, e) in fs.iter() {
                    let en = tryr!(s, e.mul(exp));
                    let p = pow_in(s, b, en);
                    parts.push(p);
                }
                return mul_all_in(s, &parts);
            }
            // Non-integer exponent: distribute only over positive bases (and a positive
            // coefficient); the rest stays one opaque base.
            let mut parts = Vec::new();
            let mut rest: Vec<(Expr, Rational)> = Vec::new();
            let mut rest_coef = Rational::ONE;
            if c.is_positive() {
                parts.push(pow_number_in(s, c, exp));
            } else {
                rest_coef = c;
            }
            for &(b, e) in fs.iter() {
                if s.is_positive_in(b) {
                    let en = tryr!(s, e.mul(exp));
                    let p = pow_in(s, b, en);
                    parts.push(p);
                } else if e.is_integer() && e.numer() % 2 == 0 && exp.denom() == 2 {
                    // (b^(2k))^(m/2) = |b|^(k m)
                    let k = tryr!(s, e.mul(exp));
                    let a = fun_in(s, Func::Abs, &[b]);
                    let p = pow_in(s, a, k);
                    parts.push(p);
                } else {
                    rest.push((b, e));
                }
            }
            if rest.is_empty() && rest_coef.is_one() {
                return mul_all_in(s, &parts);
            }
            let inner = if rest.len() == 1 && rest_coef.is_one() && rest[0].1.is_one() {
                rest[0].0
            } else {
                s.intern_mul(rest_coef, &rest)
            };
            if parts.is_empty() {
                return s.intern_mul(Rational::ONE, &[(inner, exp)]);
            }
            let p = s.intern_mul(Rational::ONE, &[(inner, exp)]);
            parts.push(p);
            mul_all_in(s, &parts)
        }
        Node::Fun(Func::Abs, x) if exp.is_integer() && exp.numer() % 2 == 0 => {
            let x0 = x[0];
            pow_in(s, x0, exp)
        }
        _ => s.intern_mul(Rational::ONE, &[(base, exp)]),
    }
}

fn pow_number_in(s: &mut Store, r: Rational, exp: Rational) -> Expr {
    if exp.is_integer() {
        return num_in(s, tryr!(s, r.powi(exp.numer())));
    }
    if r.is_zero() {
        return if exp.is_positive() {
            num_in(s, Rational::ZERO)
        } else {
            error_in(s, CasError::DivisionByZero)
        };
    }
    if r.is_one() {
        return num_in(s, Rational::ONE);
    }
    if r.is_negative() {
        return error_in(s, CasError::NotReal);
    }
    let q = exp.denom();
    let whole = exp.numer().div_euclid(q);
    let frac = tryr!(s, Rational::new(exp.numer().rem_euclid(q), q));
    let coef = tryr!(s, r.powi(whole));
    if let Some(root) = u32::try_from(q).ok().and_then(|q| r.exact_root(q)) {
        let rp = tryr!(s, root.powi(frac.numer()));
        return num_in(s, tryr!(s, coef.mul(rp)));
    }
    let rn = num_in(s, r);
    if coef.is_one() {
        return s.intern_mul(Rational::ONE, &[(rn, frac)]);
    }
    s.intern_mul(coef, &[(rn, frac)])
}

/// `-e` (as `Neg` builds it: the product `(-1) e`).
pub(crate) fn neg_in(s: &mut Store, e: Expr) -> Expr {
    let m = num_in(s, Rational::MINUS_ONE);
    mul_all_in(s, &[m, e])
}

fn neg_coef_in(s: &mut Store, e: Expr) -> Option<Expr> {
    match s.node(e) {
        Node::Mul(c, _) if c.is_negative() => Some(neg_in(s, e)),
        Node::Num(r) if r.is_negative() => Some(neg_in(s, e)),
        _ => None,
    }
}

/// Canonical application of a named function, with the foldings at special values and
/// the assumption-based simplifications.
pub fn fun(f: Func, args: &[Expr]) -> Expr {
    with_store(|s| fun_in(s, f, args))
}

/// [`fun`] inside a borrow of the store.
pub(crate) fn fun_in(s: &mut Store, f: Func, args: &[Expr]) -> Expr {
    if let Some(e) = first_error_in(s, args) {
        return e;
    }
    if args.len() != f.arity() {
        return error_in(s, CasError::Arity(f.name()));
    }
    let x = args[0];
    let xnum = match s.node(x) {
        Node::Num(r) => Some(*r),
        _ => None,
    };
    let is_zero = matches!(xnum, Some(r) if r.is_zero());
    match f {
        Func::Sin | Func::Atan => {
            if is_zero {
                return num_in(s, Rational::ZERO);
            }
            if let Some(m) = neg_coef_in(s, x) {
                let v = fun_in(s, f, &[m]); // odd
                return neg_in(s, v);
            }
        }
        Func::Cos => {
            if is_zero {
                return num_in(s, Rational::ONE);
            }
            if let Some(m) = neg_coef_in(s, x) {
                return fun_in(s, f, &[m]); // even
            }
        }
        Func::Exp => {
            if is_zero {
                return num_in(s, Rational::ONE);
            }
        }
        Func::Ln => {
            if let Some(r) = xnum {
                if r.is_one() {
                    return num_in(s, Rational::ZERO);
                }
                if !r.is_positive() {
                    return error_in(s, CasError::NotReal);
                }
            }
        }
        Func::Abs => {
            if let Some(r) = xnum {
                return num_in(
                    s,
                    if r.is_negative() {
                        tryr!(s, r.neg())
                    } else {
                        r
                    },
                );
            }
            if s.is_nonnegative_in(x) {
                return x;
            }
            if let Some(m) = neg_coef_in(s, x) {
                return fun_in(s, f, &[m]);
            }
        }
        Func::Sign => {
            if let Some(r) = xnum {
                return num_in(
                    s,
                    if r.is_positive() {
                        Rational::ONE
                    } else if r.is_negative() {
                        Rational::MINUS_ONE
                    } else {
                        Rational::ZERO
                    },
                );
            }
            if s.is_positive_in(x) {
                return num_in(s, Rational::ONE);
            }
        }
        Func::Atan2 => {
            let xx = args[1];
            // atan2(y, x) = atan(y / x) for x > 0; atan2(0, x) = 0 then.
            if s.is_positive_in(xx) {
                let r = pow_in(s, xx, Rational::MINUS_ONE);
                let q = mul_all_in(s, &[x, r]);
                return fun_in(s, Func::Atan, &[q]);
            }
        }
        Func::Ds(0) => return x,
        Func::Ds(n) => {
            if xnum.is_some() {
                return num_in(s, Rational::ZERO);
            }
            if let Node::Fun(Func::Ds(m), inner) = s.node(x) {
                let (m, inner) = (*m, inner.clone());
                return match n.checked_add(m) {
                    Some(k) => fun_in(s, Func::Ds(k), &inner),
                    None => error_in(s, CasError::Overflow),
                };
            }
        }
    }
    s.intern_fun(f, args)
}
