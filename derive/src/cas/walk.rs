//! Traversals of the DAG: children, post-order, free symbols, size.

use super::store::{node, Expr, FxMap, Node, Symbol};
use std::collections::BTreeMap;

/// The direct children of a node (operands of sums and products, function arguments).
pub fn children(n: &Node) -> Vec<Expr> {
    match n {
        Node::Add(_, ts) | Node::Mul(_, ts) => ts.iter().map(|t| t.0).collect(),
        Node::Fun(_, a) => a.to_vec(),
        _ => Vec::new(),
    }
}

/// Every node reachable from `roots`, each once, children before parents, in a
/// deterministic order (depth-first, children in canonical order).
pub fn postorder(roots: &[Expr]) -> Vec<Expr> {
    let mut seen: FxMap<Expr, ()> = FxMap::default();
    let mut out = Vec::new();
    for &r in roots {
        let mut stack: Vec<(Expr, bool)> = vec![(r, false)];
        while let Some((x, ready)) = stack.pop() {
            if ready {
                out.push(x);
                continue;
            }
            if seen.insert(x, ()).is_some() {
                continue;
            }
            stack.push((x, true));
            let kids = children(&node(x));
            for &k in kids.iter().rev() {
                if !seen.contains_key(&k) {
                    stack.push((k, false));
                }
            }
        }
    }
    out
}

/// Number of distinct DAG nodes reachable from `roots`.
pub fn dag_size(roots: &[Expr]) -> usize {
    postorder(roots).len()
}

/// The free symbols of `e`, sorted by name (defined symbols count as symbols).
pub fn symbols(e: Expr) -> Vec<Symbol> {
    let mut by_name: BTreeMap<String, Symbol> = BTreeMap::new();
    for x in postorder(&[e]) {
        if let Node::Sym(s) = node(x) {
            by_name.insert(s.name(), s);
        }
    }
    by_name.into_values().collect()
}

/// Whether `e` contains the symbol `s`.
pub fn contains(e: Expr, s: Symbol) -> bool {
    postorder(&[e])
        .into_iter()
        .any(|x| matches!(node(x), Node::Sym(t) if t == s))
}
