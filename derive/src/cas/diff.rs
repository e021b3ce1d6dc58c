//! Partial differentiation, memoised over the DAG (linear in the DAG's size).

use super::func::Func;
use super::number::Rational;
use super::simplify::{add_all, add_scaled, error, mul_all, mul_pairs};
use super::store::{node, with_store, Expr, Node, Symbol};
use super::CasError;

/// `d e / d s`, treating every other symbol as independent except defined symbols, which
/// differentiate by their rules (or through their definitions).
///
/// Memoised in the store: the derivative of every visited node is kept, so repeated and
/// nested calls cost one visit per node. The traversal uses an explicit stack, so deep
/// expressions do not overflow the call stack.
pub fn diff(e: Expr, s: Symbol) -> Expr {
    if let Some(d) = with_store(|st| st.diff_memo.get(&(e, s)).copied()) {
        return d;
    }
    // Post-order over the nodes not yet memoised.
    let mut stack: Vec<(Expr, bool)> = vec![(e, false)];
    while let Some((x, children_done)) = stack.pop() {
        if children_done {
            if with_store(|st| st.diff_memo.contains_key(&(x, s))) {
                continue;
            }
            let n = node(x);
            let d = diff_node(x, &n, s);
            with_store(|st| st.diff_memo.insert((x, s), d));
            continue;
        }
        // One borrow of the store: memo check, and the children still to differentiate.
        with_store(|st| {
            if st.diff_memo.contains_key(&(x, s)) {
                return;
            }
            stack.push((x, true));
            let mut push = |c: Expr| {
                if !st.diff_memo.contains_key(&(c, s)) {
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
        });
    }
    with_store(|st| st.diff_memo[&(e, s)])
}

fn memo(x: Expr, s: Symbol) -> Expr {
    with_store(|st| st.diff_memo[&(x, s)])
}

fn diff_node(x: Expr, n: &Node, s: Symbol) -> Expr {
    match n {
        Node::Num(_) => Expr::zero(),
        Node::Error(_) => x,
        Node::Sym(sym) => {
            if *sym == s {
                return Expr::one();
            }
            match (sym.derivative_rules(), sym.definition()) {
                (Some(rules), _) => rules
                    .iter()
                    .find(|(t, _)| *t == s)
                    .map(|(_, d)| *d)
                    .unwrap_or_else(Expr::zero),
                (None, Some(def)) => memo(def, s),
                (None, None) => Expr::zero(),
            }
        }
        Node::Add(_, ts) => {
            let parts: Vec<(Expr, Rational)> = ts.iter().map(|&(t, c)| (memo(t, s), c)).collect();
            add_scaled(&parts)
        }
        Node::Mul(c, fs) => {
            // d(c prod b_i^e_i) = sum_i c e_i b_i^(e_i - 1) b_i' prod_{j != i} b_j^e_j
            let mut parts = Vec::new();
            for (i, &(b, ex)) in fs.iter().enumerate() {
                let db = memo(b, s);
                if db.is_zero() {
                    continue;
                }
                let (coef, lowered) = match (c.mul(ex), ex.sub(Rational::ONE)) {
                    (Ok(k), Ok(l)) => (k, l),
                    (Err(err), _) | (_, Err(err)) => return error(err),
                };
                let mut pairs = fs.to_vec();
                pairs[i].1 = lowered;
                parts.push(mul_pairs(coef, pairs, &[db]));
            }
            add_all(&parts)
        }
        Node::Fun(f, args) => match f.partials(args) {
            None => error(CasError::Formal),
            Some(ps) => {
                let parts: Vec<Expr> = args
                    .iter()
                    .zip(ps)
                    .map(|(&a, p)| mul_all(&[p, memo(a, s)]))
                    .collect();
                add_all(&parts)
            }
        },
    }
}
