//! LaTeX of the derived expressions for the report: the CAS printer
//! ([`crate::cas::print::latex::latex`], the beam's notation `u'`, `\gamma'`, `\dot u'`,
//! `I_{y}` and the paper's `\left\langle ... \right\rangle'` for the formal derivatives of
//! Eq. 18), plus the splitting of a sum into signed terms so that long equations break
//! between terms.

use crate::cas::print::latex as cas_latex;
use crate::cas::store::Node;
use crate::cas::Expr;

/// Print `e` in LaTeX (math mode).
pub fn latex(e: Expr) -> String {
    cas_latex::latex_with(e, &|name| match name {
        "ope" => Some("(1 + e)".into()),
        _ => None,
    })
}

/// The LaTeX of a symbol name (`u2` is `u''`, `g0` is `\gamma`, `v1_t` is `\dot{v}'`).
pub fn symbol_latex(name: &str) -> String {
    cas_latex::symbol_latex(name).0
}

/// The terms of a sum, each with its sign (`+ x`, `- y`; the first without `+`), so that
/// callers can break long sums between terms. A non-sum is one term.
pub fn sum_terms(e: Expr) -> Vec<String> {
    let (c, ts) = match e.node() {
        Node::Add(c, ts) => (c, ts.to_vec()),
        _ => return vec![latex(e)],
    };
    let mut items = ts;
    if !c.is_zero() {
        items.push((Expr::one(), c));
    }
    items
        .into_iter()
        .enumerate()
        .map(|(i, (t, k))| {
            let neg = k.is_negative();
            let mag = if neg {
                -(Expr::num(k) * t)
            } else {
                Expr::num(k) * t
            };
            let s = latex(mag);
            let sign = match (i, neg) {
                (0, false) => "",
                (0, true) => "-",
                (_, false) => "+ ",
                (_, true) => "- ",
            };
            format!("{sign}{s}")
        })
        .collect()
}
