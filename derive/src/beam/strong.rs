//! The strong form by parts (Eq. 18, 22-34).
//!
//! With `∫ N delta f' = [N delta f] - ∫ N' delta f` (Eq. 18) applied to
//! `delta T - delta U^g - delta U^e = 0`, every coefficient `c_k` of `delta f^(k)` in the
//! weak form contributes `(-1)^k D_s^k c_k` to the Euler-Lagrange coefficient of `delta f`
//! and `(-1)^m D_s^m c_k delta f^(k-1-m)` to the boundary terms. The paper's conventions:
//! `A = -(Euler-Lagrange coefficient)`, so `A2 = N_u1' - N_u2'' + inertia`, and
//! `B = -(boundary coefficient)`, so `B2 = N_u2' - N_u1`, `B2bar = -N_u2` (Eq. 28-34).
//! The total derivatives are kept as formal nodes `D(x, n)` (the paper's `< ... >'`), with
//! constant factors pulled out and sums split; [`StrongForm::expanded`] expands them into
//! the jets `u3, u4, ...`.

use super::jets::{d_s_n, jets_of, Field, Jet};
use super::{DeriveError, WeakForm};
use crate::cas::store::Node;
use crate::cas::subst::replace_formal;
use crate::cas::{product, sum, Expr};

/// The strong form of one weak form: the field equations `A = 0` and the boundary terms
/// (Eq. 22-34). Index order `A1..A4` / `B1..B4` = `gamma, u, v, w`; `B2bar..B4bar` =
/// `u, v, w`. Planar: the `gamma` and `w` entries are zero.
#[derive(Clone, Debug)]
pub struct StrongForm {
    /// Elastic and gravity parts of `A1..A4` (Eq. 24-27), with formal derivatives.
    pub a: [Expr; 4],
    /// Inertia parts of `A1..A4` (`-F_f + D_s F_f'`; Eq. 22 with Eq. 20).
    pub a_inertia: [Expr; 4],
    /// Elastic parts of `B1..B4` (Eq. 28-31).
    pub b: [Expr; 4],
    /// Inertia parts of `B1..B4` (`-F` of the rotary inertia on `delta f'`).
    pub b_inertia: [Expr; 4],
    /// `B2bar..B4bar` (Eq. 32-34; no inertia part: no inertia on `delta f''`).
    pub b_bar: [Expr; 3],
}

/// Index of a field in `A1..A4`, `B1..B4`: gamma, u, v, w.
pub fn a_index(f: Field) -> usize {
    match f {
        Field::Gamma => 0,
        Field::U => 1,
        Field::V => 2,
        Field::W => 3,
    }
}

/// Whether `e` contains no jet (a product of constants and numbers).
fn is_constant(e: Expr) -> bool {
    jets_of(e).is_empty()
}

/// The formal total derivative `D_s^n e` with sums split and constant factors pulled out:
/// `D(c f + g, n) = c D(f, n) + D(g, n)` for jet-free `c` (the paper's `< ... >'`).
pub fn formal(e: Expr, n: u8) -> Expr {
    if n == 0 {
        return e;
    }
    if let Some(j) = e.as_symbol().and_then(Jet::from_symbol) {
        // The derivative of a jet is a jet: D(p, 1) = u2.
        return j.plus_s(n).value();
    }
    match e.node() {
        Node::Num(_) => Expr::zero(),
        Node::Add(_, ts) => sum(ts.iter().map(|&(t, k)| Expr::num(k) * formal(t, n))),
        Node::Mul(c, fs) => {
            let (consts, rest): (Vec<_>, Vec<_>) = fs.iter().partition(|(b, _)| is_constant(*b));
            if rest.is_empty() {
                return Expr::zero();
            }
            let k = product(consts.iter().map(|&(b, x)| b.pow(x)));
            if let [(inner, x)] = rest.as_slice() {
                if x.is_one() && matches!(inner.node(), Node::Add(..)) {
                    // c k (a + b) -> c k (D a + D b)
                    return Expr::num(c) * k * formal(*inner, n);
                }
            }
            let f = product(rest.iter().map(|&(b, x)| b.pow(x)));
            Expr::num(c) * k * f.formal_ds(n)
        }
        _ if is_constant(e) => Expr::zero(),
        _ => e.formal_ds(n),
    }
}

/// The terms of `e` as `(constant coefficient, jet-dependent rest)`, distributing jet-free
/// factors over sums (`E (a + b) -> E a + E b`).
pub fn split_terms(e: Expr) -> Vec<(Expr, Expr)> {
    match e.node() {
        Node::Num(_) => vec![(e, Expr::one())],
        Node::Add(c, ts) => {
            let mut out = Vec::new();
            if !c.is_zero() {
                out.push((Expr::num(c), Expr::one()));
            }
            for &(t, k) in ts.iter() {
                for (kc, r) in split_terms(t) {
                    out.push((Expr::num(k) * kc, r));
                }
            }
            out
        }
        Node::Mul(c, fs) => {
            let (consts, rest): (Vec<_>, Vec<_>) = fs.iter().partition(|(b, _)| is_constant(*b));
            let k = Expr::num(c) * product(consts.iter().map(|&(b, x)| b.pow(x)));
            if let [(inner, x)] = rest.as_slice() {
                if x.is_one() && matches!(inner.node(), Node::Add(..)) {
                    return split_terms(*inner)
                        .into_iter()
                        .map(|(kc, r)| (k * kc, r))
                        .collect();
                }
            }
            vec![(k, product(rest.iter().map(|&(b, x)| b.pow(x))))]
        }
        _ if is_constant(e) => vec![(e, Expr::one())],
        _ => vec![(Expr::one(), e)],
    }
}

/// Collect the terms of `e` by their jet-dependent part: `G Iy X + E (-Iy X + Y)` becomes
/// `(G Iy - E Iy) X + E Y`, so each formal derivative `< ... >'` appears once with its
/// constant coefficient (the paper's grouping, e.g. `(G - E) I <gamma' w''/p^2>'`).
pub fn collect_constants(e: Expr) -> Expr {
    let mut groups: Vec<(Expr, Vec<Expr>)> = Vec::new();
    for (k, r) in split_terms(e) {
        match groups.iter_mut().find(|(g, _)| *g == r) {
            Some((_, ks)) => ks.push(k),
            None => groups.push((r, vec![k])),
        }
    }
    sum(groups
        .into_iter()
        .map(|(r, ks)| sum(ks.into_iter().flat_map(flatten_numeric)) * r))
}

/// The terms of a sum with numeric coefficients distributed (`-(a + b) -> -a - b`).
fn flatten_numeric(e: Expr) -> Vec<Expr> {
    match e.node() {
        Node::Add(c, ts) => {
            let mut v = vec![Expr::num(c)];
            for &(t, k) in ts.iter() {
                v.extend(flatten_numeric(t).into_iter().map(|x| Expr::num(k) * x));
            }
            v
        }
        Node::Mul(c, fs) if fs.len() == 1 && fs[0].1.is_one() => flatten_numeric(fs[0].0)
            .into_iter()
            .map(|x| Expr::num(c) * x)
            .collect(),
        _ => vec![e],
    }
}

/// Expand every formal derivative `D(x, n)` into the total derivative along the jets.
pub fn expand_formal(e: Expr) -> Expr {
    replace_formal(e, &mut |x, n| d_s_n(x, n))
}

/// Euler-Lagrange and boundary contributions of coefficients on `delta f^(k)`.
fn by_parts(coefs: &[(Jet, Expr)], a: &mut [Expr; 4], b: &mut [Expr; 4], b_bar: &mut [Expr; 3]) {
    for &(j, c) in coefs {
        let i = a_index(j.field);
        let k = j.ds;
        // A = -EL: -(-1)^k D^k c.
        let sign = if k % 2 == 0 { -1 } else { 1 };
        a[i] += formal(c, k) * sign;
        // Boundary: sum_m (-1)^m D^m c delta f^(k-1-m); B = -(coefficient).
        for m in 0..k {
            let l = k - 1 - m;
            let sgn = if m % 2 == 0 { -1 } else { 1 };
            let t = formal(c, m) * sgn;
            match l {
                0 => b[i] += t,
                1 => b_bar[i - 1] += t,
                _ => unreachable!("no weak-form coefficient on a third derivative"),
            }
        }
    }
}

/// The strong form of `wf` by parts (Eq. 18, 22-34).
pub fn strong_form(wf: &WeakForm) -> Result<StrongForm, DeriveError> {
    let z = Expr::zero();
    let mut a = [z; 4];
    let mut b = [z; 4];
    let mut b_bar = [z; 3];
    by_parts(&wf.stresses, &mut a, &mut b, &mut b_bar);
    by_parts(&wf.gravity, &mut a, &mut b, &mut b_bar);
    let mut a_inertia = [z; 4];
    let mut b_inertia = [z; 4];
    let mut bb_inertia = [z; 3];
    by_parts(&wf.inertia, &mut a_inertia, &mut b_inertia, &mut bb_inertia);
    debug_assert!(bb_inertia.iter().all(|e| e.is_zero()));
    for e in a
        .iter_mut()
        .chain(&mut a_inertia)
        .chain(&mut b)
        .chain(&mut b_inertia)
        .chain(&mut b_bar)
    {
        *e = collect_constants(*e);
        e.check()?;
    }
    Ok(StrongForm {
        a,
        a_inertia,
        b,
        b_inertia,
        b_bar,
    })
}

impl StrongForm {
    /// `A1..A4` with inertia, formal derivatives kept.
    pub fn a_total(&self) -> [Expr; 4] {
        std::array::from_fn(|i| self.a[i] + self.a_inertia[i])
    }

    /// `B1..B4` with inertia, formal derivatives kept.
    pub fn b_total(&self) -> [Expr; 4] {
        std::array::from_fn(|i| self.b[i] + self.b_inertia[i])
    }

    /// The same strong form with every formal derivative expanded into the jets
    /// (`u3, u4, v3, ..., g2`, time jets such as `v2_tt`).
    pub fn expanded(&self) -> StrongForm {
        let f = |v: &[Expr; 4]| -> [Expr; 4] { std::array::from_fn(|i| expand_formal(v[i])) };
        StrongForm {
            a: f(&self.a),
            a_inertia: f(&self.a_inertia),
            b: f(&self.b),
            b_inertia: f(&self.b_inertia),
            b_bar: std::array::from_fn(|i| expand_formal(self.b_bar[i])),
        }
    }

    /// Named entries `A1..A4, B1..B4, B2bar..B4bar` (totals, inertia included), in that order.
    pub fn named(&self) -> Vec<(&'static str, Expr)> {
        let a = self.a_total();
        let b = self.b_total();
        vec![
            ("A1", a[0]),
            ("A2", a[1]),
            ("A3", a[2]),
            ("A4", a[3]),
            ("B1", b[0]),
            ("B2", b[1]),
            ("B3", b[2]),
            ("B4", b[3]),
            ("B2bar", self.b_bar[0]),
            ("B3bar", self.b_bar[1]),
            ("B4bar", self.b_bar[2]),
        ]
    }
}
