//! A substitution whose memo persists across calls, so that substituting the zero
//! orientation into many derivatives of one DAG visits every shared node once
//! (DESIGN.md, "Derivation strategy": substitute as early as the ordering allows, memoised).

use crate::cas::simplify::{add_all, fun, mul_all, num, pow};
use crate::cas::store::{node, FxMap, Node};
use crate::cas::walk::children;
use crate::cas::Expr;

/// A fixed simultaneous substitution with a persistent memo.
pub struct Subst {
    memo: FxMap<Expr, Expr>,
}

impl Subst {
    /// The substitution `from -> to` for each pair (simultaneous, as [`crate::cas::subst::subs`]).
    pub fn new(map: &[(Expr, Expr)]) -> Subst {
        let mut memo = FxMap::default();
        for &(a, b) in map {
            memo.insert(a, b);
        }
        Subst { memo }
    }

    /// Apply the substitution to `e`.
    pub fn apply(&mut self, e: Expr) -> Expr {
        if let Some(&r) = self.memo.get(&e) {
            return r;
        }
        let mut stack: Vec<(Expr, bool)> = vec![(e, false)];
        while let Some((x, ready)) = stack.pop() {
            if self.memo.contains_key(&x) {
                continue;
            }
            let n = node(x);
            if !ready {
                stack.push((x, true));
                for k in children(&n) {
                    if !self.memo.contains_key(&k) {
                        stack.push((k, false));
                    }
                }
                continue;
            }
            let m = &self.memo;
            let r = match &n {
                Node::Add(c, ts) => {
                    let mut parts = Vec::with_capacity(ts.len() + 1);
                    parts.push(num(*c));
                    for &(t, k) in ts.iter() {
                        parts.push(mul_all(&[num(k), m[&t]]));
                    }
                    add_all(&parts)
                }
                Node::Mul(c, fs) => {
                    let mut parts = Vec::with_capacity(fs.len() + 1);
                    parts.push(num(*c));
                    for &(b, k) in fs.iter() {
                        parts.push(pow(m[&b], k));
                    }
                    mul_all(&parts)
                }
                Node::Fun(f, a) => {
                    let args: Vec<Expr> = a.iter().map(|k| m[k]).collect();
                    fun(*f, &args)
                }
                _ => x,
            };
            self.memo.insert(x, r);
        }
        self.memo[&e]
    }
}
