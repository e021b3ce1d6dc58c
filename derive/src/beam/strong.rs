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
use super::{DeriveError, Fields, WeakForm};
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
    match e.node() {
        Node::Num(_) => Expr::zero(),
        Node::Add(_, ts) => sum(ts.iter().map(|&(t, k)| Expr::num(k) * formal(t, n))),
        Node::Mul(c, fs) => {
            let (consts, rest): (Vec<_>, Vec<_>) = fs.iter().partition(|(b, _)| is_constant(*b));
            if rest.is_empty() {
                return Expr::zero();
            }
            let k = product(consts.iter().map(|&(b, x)| b.pow(x)));
            let f = product(rest.iter().map(|&(b, x)| b.pow(x)));
            Expr::num(c) * k * f.formal_ds(n)
        }
        _ if is_constant(e) => Expr::zero(),
        _ => e.formal_ds(n),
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
    let _ = Fields::ALL;
    for e in a
        .iter()
        .chain(&a_inertia)
        .chain(&b)
        .chain(&b_inertia)
        .chain(&b_bar)
    {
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
