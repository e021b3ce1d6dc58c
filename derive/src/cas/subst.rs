//! Simultaneous substitution and unfolding of defined symbols.

use super::func::Func;
use super::simplify::{add_all, fun, mul_all, num, pow};
use super::store::{node, Expr, FxMap, Node};
use super::walk::children;

/// Replace every occurrence of each `from` by its `to`, simultaneously (a replacement is
/// not substituted again), rebuilding canonical forms on the way up. Keys match
/// structurally (handle equality); typical keys are symbols. Memoised per call, so the
/// cost is linear in the DAG's size.
pub fn subs(e: Expr, map: &[(Expr, Expr)]) -> Expr {
    Subst::new(map).apply(e)
}

/// A fixed simultaneous substitution whose memo persists across calls, so substituting
/// into many expressions of one DAG (e.g. the zero orientation into every derivative of
/// the strain, DESIGN.md "Derivation strategy") visits each shared node once.
pub struct Subst {
    memo: FxMap<Expr, Expr>,
}

impl Subst {
    /// The substitution `from -> to` for each pair (simultaneous, as [`subs`]).
    pub fn new(map: &[(Expr, Expr)]) -> Subst {
        let mut memo = FxMap::default();
        for &(a, b) in map {
            memo.insert(a, b);
        }
        Subst { memo }
    }

    /// Apply the substitution to `e`.
    pub fn apply(&mut self, e: Expr) -> Expr {
        map_bottom_up(e, &mut self.memo, &mut |x, n, memo| rebuild(x, n, memo))
    }
}

/// Maps a node (its handle and contents) to its image, given the memo of its children's images.
type NodeMap<'a> = dyn FnMut(Expr, &Node, &FxMap<Expr, Expr>) -> Expr + 'a;

/// Post-order over the nodes of `e` not yet in `memo`, mapping each through `f` (which sees
/// the node and the memo holding its children's images). Explicit stack: no recursion limit.
fn map_bottom_up(e: Expr, memo: &mut FxMap<Expr, Expr>, f: &mut NodeMap<'_>) -> Expr {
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
            for k in children(&n) {
                if !memo.contains_key(&k) {
                    stack.push((k, false));
                }
            }
            continue;
        }
        let r = f(x, &n, memo);
        memo.insert(x, r);
    }
    memo[&e]
}

/// Rebuild `n` with its children mapped through `memo` (children must be present).
pub(crate) fn rebuild(x: Expr, n: &Node, memo: &FxMap<Expr, Expr>) -> Expr {
    match n {
        Node::Add(c, ts) => {
            let mut parts = Vec::with_capacity(ts.len() + 1);
            parts.push(num(*c));
            for &(t, k) in ts.iter() {
                parts.push(mul_all(&[num(k), memo[&t]]));
            }
            add_all(&parts)
        }
        Node::Mul(c, fs) => {
            let mut parts = Vec::with_capacity(fs.len() + 1);
            parts.push(num(*c));
            for &(b, k) in fs.iter() {
                parts.push(pow(memo[&b], k));
            }
            mul_all(&parts)
        }
        Node::Fun(f, a) => {
            let args: Vec<Expr> = a.iter().map(|k| memo[k]).collect();
            fun(*f, &args)
        }
        _ => x,
    }
}

/// Substitute every defined symbol by its definition, recursively, until none is left.
pub fn unfold(e: Expr) -> Expr {
    let mut cur = e;
    loop {
        let mut map = Vec::new();
        for s in super::walk::symbols(cur) {
            if let Some(d) = s.definition() {
                map.push((s.expr(), d));
            }
        }
        if map.is_empty() {
            return cur;
        }
        cur = subs(cur, &map);
    }
}

/// Replace every formal derivative `D(x, n)` by `f(x, n)` (e.g. the expanded total
/// derivative), bottom-up.
pub fn replace_formal(e: Expr, f: &mut dyn FnMut(Expr, u8) -> Expr) -> Expr {
    let mut memo: FxMap<Expr, Expr> = FxMap::default();
    map_bottom_up(e, &mut memo, &mut |x, n, memo| match n {
        Node::Fun(Func::Ds(k), a) => f(memo[&a[0]], *k),
        _ => rebuild(x, n, memo),
    })
}
