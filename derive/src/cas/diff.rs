//! Partial differentiation, memoised over the DAG (linear in the DAG's size).

use super::func::Func;
use super::number::Rational;
use super::simplify::{add_all, error, mul_all, num, pow};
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
        if with_store(|st| st.diff_memo.contains_key(&(x, s))) {
            continue;
        }
        let n = node(x);
        if !children_done {
            stack.push((x, true));
            for c in children(&n) {
                if !with_store(|st| st.diff_memo.contains_key(&(c, s))) {
                    stack.push((c, false));
                }
            }
            continue;
        }
        let d = diff_node(x, &n, s);
        with_store(|st| st.diff_memo.insert((x, s), d));
    }
    with_store(|st| st.diff_memo[&(e, s)])
}

fn children(n: &Node) -> Vec<Expr> {
    match n {
        Node::Add(_, ts) | Node::Mul(_, ts) => ts.iter().map(|t| t.0).collect(),
        Node::Fun(Func::Ds(_), _) => Vec::new(),
        Node::Fun(_, args) => args.to_vec(),
        Node::Sym(sym) => {
            // A defined symbol without rules differentiates through its definition.
            match (sym.derivative_rules(), sym.definition()) {
                (None, Some(def)) => vec![def],
                _ => Vec::new(),
            }
        }
        _ => Vec::new(),
    }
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
            let parts: Vec<Expr> = ts
                .iter()
                .map(|&(t, c)| mul_all(&[num(c), memo(t, s)]))
                .collect();
            add_all(&parts)
        }
        Node::Mul(_, fs) => {
            // d(c prod b_i^e_i) = sum_i x * e_i * b_i' / b_i
            let mut parts = Vec::new();
            for &(b, ex) in fs.iter() {
                let db = memo(b, s);
                if db.is_zero() {
                    continue;
                }
                parts.push(mul_all(&[x, num(ex), db, pow(b, Rational::MINUS_ONE)]));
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
