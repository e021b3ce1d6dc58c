//! Partial differentiation, memoised over the DAG (linear in the DAG's size).

use super::func::Func;
use super::number::Rational;
use super::simplify::{add_all_in, add_scaled_in, add_terms_in, error_in, mul_all_in, mul_term_in};
use super::store::{with_store, Expr, Node, Store, Symbol, NO_MEMO};
use super::CasError;

/// `d e / d s`, treating every other symbol as independent except defined symbols, which
/// differentiate by their rules (or through their definitions).
///
/// Memoised in the store: the derivative of every visited node is kept, so repeated and
/// nested calls cost one visit per node. The traversal uses an explicit stack, so deep
/// expressions do not overflow the call stack.
pub fn diff(e: Expr, s: Symbol) -> Expr {
    with_store(|st| {
        // The memo table of `s` (dense, by handle) is taken out of the store while the
        // store is extended, and given back at the end.
        let mut memo = st.diff_memo.take(s);
        let d = diff_in(st, &mut memo, e, s);
        st.diff_memo.put(s, memo);
        d
    })
}

#[inline]
fn get(memo: &[u32], x: Expr) -> Option<Expr> {
    match memo.get(x.0 as usize) {
        Some(&d) if d != NO_MEMO => Some(Expr(d)),
        _ => None,
    }
}

#[inline]
fn known(memo: &[u32], x: Expr) -> Expr {
    get(memo, x).expect("derivative of a child is memoised")
}

fn diff_in(st: &mut Store, memo: &mut Vec<u32>, e: Expr, s: Symbol) -> Expr {
    if let Some(d) = get(memo, e) {
        return d;
    }
    // Post-order over the nodes not yet memoised.
    let mut stack: Vec<(Expr, bool)> = vec![(e, false)];
    while let Some((x, children_done)) = stack.pop() {
        if get(memo, x).is_some() {
            continue;
        }
        if children_done {
            let d = diff_node(st, memo, x, s);
            let i = x.0 as usize;
            if memo.len() <= i {
                // Amortised doubling, never beyond the store's size.
                memo.resize((memo.len() * 2).min(st.len()).max(i + 1), NO_MEMO);
            }
            memo[i] = d.0;
            continue;
        }
        stack.push((x, true));
        let mut push = |c: Expr| {
            if get(memo, c).is_none() {
                stack.push((c, false));
            }
        };
        match st.node(x) {
            Node::Add(_, ts) | Node::Mul(_, ts) => ts.iter().for_each(|t| push(t.0)),
            Node::Fun(Func::Ds(_), _) => {}
            Node::Fun(_, args) => args.iter().for_each(|&a| push(a)),
            Node::Sym(sym) => {
                // A defined symbol without rules differentiates through its definition.
                let info = st.symbol_info(*sym);
                if let (None, Some(def)) = (&info.derivatives, info.definition) {
                    push(def);
                }
            }
            _ => {}
        }
    }
    known(memo, e)
}

fn diff_node(st: &mut Store, memo: &[u32], x: Expr, s: Symbol) -> Expr {
    match st.node(x) {
        Node::Num(_) => Expr::zero(),
        Node::Error(_) => x,
        Node::Sym(sym) => {
            if *sym == s {
                return Expr::one();
            }
            let info = st.symbol_info(*sym);
            match (&info.derivatives, info.definition) {
                (Some(rules), _) => rules
                    .iter()
                    .find(|(t, _)| *t == s)
                    .map(|(_, d)| *d)
                    .unwrap_or_else(Expr::zero),
                (None, Some(def)) => known(memo, def),
                (None, None) => Expr::zero(),
            }
        }
        Node::Add(_, ts) => {
            let parts: Vec<(Expr, Rational)> =
                ts.iter().map(|&(t, c)| (known(memo, t), c)).collect();
            add_scaled_in(st, &parts)
        }
        Node::Mul(c, fs) => {
            // d(c prod b_i^e_i) = sum_i c e_i b_i^(e_i - 1) b_i' prod_{j != i} b_j^e_j
            let (c, fs) = (*c, fs.clone());
            let mut parts = Vec::with_capacity(fs.len());
            for (i, &(b, ex)) in fs.iter().enumerate() {
                let db = known(memo, b);
                if db.is_zero() {
                    continue;
                }
                let (coef, lowered) = match (c.mul(ex), ex.sub(Rational::ONE)) {
                    (Ok(k), Ok(l)) => (k, l),
                    (Err(err), _) | (_, Err(err)) => return error_in(st, err),
                };
                let mut pairs = st.buf();
                pairs.extend_from_slice(&fs);
                pairs[i].1 = lowered;
                parts.push(mul_term_in(st, coef, pairs, &[db]));
            }
            add_terms_in(st, &parts)
        }
        Node::Fun(f, args) => {
            let (f, args) = (*f, args.clone());
            match f.partials_in(st, &args) {
                None => error_in(st, CasError::Formal),
                Some(ps) => {
                    let mut parts: Vec<Expr> = Vec::with_capacity(ps.len());
                    for (&a, p) in args.iter().zip(ps) {
                        let da = known(memo, a);
                        parts.push(mul_all_in(st, &[p, da]));
                    }
                    add_all_in(st, &parts)
                }
            }
        }
    }
}
