//! The strong form (Eq. 18, 22-34): the paper's new terms (35)-(38), the paper's A1-A4 and
//! B of Eq. 24-34 (circular section), and that the strong form reproduces the weak form
//! (pointwise as an exact identity, and integrated over [0, 1] for polynomial fields in
//! exact rational arithmetic).

mod beam_common;
use beam_common::*;
use enbeam_derive::beam::jets::{d_s, p};
use enbeam_derive::beam::report::circle;
use enbeam_derive::beam::strong::expand_formal;
use enbeam_derive::beam::{
    strong_form, weak_form, Field, Fields, Jet, StrongForm, Theory, WeakForm,
};
use enbeam_derive::cas::store::Node;
use enbeam_derive::cas::subst::replace_formal;
use enbeam_derive::cas::walk::postorder;
use enbeam_derive::cas::{eval, Expr, Rational, Symbol};

fn derive(theory: Theory, fields: Fields) -> (WeakForm, StrongForm) {
    let wf = weak_form(theory, fields).unwrap();
    let sf = strong_form(&wf).unwrap();
    (wf, sf)
}

fn circ(e: Expr) -> Expr {
    circle().apply(e)
}

/// The coefficient of the formal node `target` in `e` (other formal nodes are frozen).
fn coefficient(e: Expr, target: Expr) -> Expr {
    let t = Symbol::new("__target");
    let frozen = replace_formal(e, &mut |x, n| {
        if x.formal_ds(n) == target {
            t.expr()
        } else {
            Symbol::new(&format!("__D{}_{n}", x.index())).expr()
        }
    });
    frozen.diff(t)
}

#[test]
fn new_terms_35_to_38_with_the_papers_coefficients() {
    let (e, g, i) = (x("E"), x("G"), x("I"));
    let (p, g1, v2, w2) = (x("p"), x("g1"), x("v2"), x("w2"));
    let d_gw = (g1 * w2 / p.powi(2)).formal_ds(1);
    let d_gv = (g1 * v2 / p.powi(2)).formal_ds(1);
    let (_, en) = derive(Theory::Enhanced, Fields::Spatial);
    let (_, na) = derive(Theory::Naive, Fields::Spatial);
    // (35): (G - E) I <gamma' w''/p^2>' in A3; none in the naive A3.
    assert_equiv(
        coefficient(circ(en.a[2]), d_gw),
        (g - e) * i,
        "(35) in enhanced A3",
    );
    assert_equiv(
        coefficient(circ(na.a[2]), d_gw),
        Expr::zero(),
        "(35) absent from naive A3",
    );
    // (36): the A4 coefficient of <gamma' v''/p^2>' is (E + G) I, naive 2 G I.
    assert_equiv(
        coefficient(circ(en.a[3]), d_gv),
        (e + g) * i,
        "enhanced A4: (E + G) I",
    );
    assert_equiv(
        coefficient(circ(na.a[3]), d_gv),
        g * i * Expr::int(2),
        "naive A4: 2 G I",
    );
    assert_equiv(
        coefficient(circ(en.a[3]), d_gv) - coefficient(circ(na.a[3]), d_gv),
        (e - g) * i,
        "(36) = (E - G) I <gamma' v''/p^2>'",
    );
    // (37), (38): the boundary terms.
    let ex = |x: Expr| expand_formal(circ(x));
    assert_equiv(
        ex(en.b[2]) - ex(na.b[2]),
        (e - g) * i * g1 * w2 / p.powi(2),
        "(37) in B3",
    );
    assert_equiv(
        ex(en.b[3]) - ex(na.b[3]),
        (g - e) * i * g1 * v2 / p.powi(2),
        "(38) in B4",
    );
    // The naive B3 has no gamma' at all.
    assert_equiv(
        ex(na.b[2]).diff(Jet::s(Field::Gamma, 1).symbol()),
        Expr::zero(),
        "naive B3",
    );
}

#[test]
fn eq24_to_34_circular_enhanced_strong_form() {
    let (e, g, i, a, rho, grav) = (x("E"), x("G"), x("I"), x("A"), x("rho"), x("g"));
    let (p, u2, v2, w2, g1) = (x("p"), x("u2"), x("v2"), x("w2"), x("g1"));
    let (p2, p3) = (p.powi(2), p.powi(3));
    let d = |f: Expr, n: u8| f.formal_ds(n);
    let want_a = [
        g * i * Expr::int(2) * d(g1, 1),
        e * a * u2 - e * i * d((v2.powi(2) + w2.powi(2)) / p3, 1),
        -(e * i * d(v2 / p2, 2)) - e * i * d(u2 * v2 / p3, 1) + (g - e) * i * d(g1 * w2 / p2, 1),
        -(e * i * d(w2 / p2, 2)) - e * i * d(u2 * w2 / p3, 1) + (e + g) * i * d(g1 * v2 / p2, 1)
            - grav * rho * a,
    ];
    let want_b: [Expr; 4] = [
        -(g * i * Expr::int(2) * g1),
        -(e * a * x("u1")) + e * i * (v2.powi(2) + w2.powi(2)) / p3,
        e * i * d(v2 / p2, 1) + e * i * u2 * v2 / p3 + (e - g) * i * g1 * w2 / p2,
        e * i * d(w2 / p2, 1) + e * i * u2 * w2 / p3 - (e + g) * i * g1 * v2 / p2,
    ];
    let want_bb = [Expr::zero(), -(e * i * v2 / p2), -(e * i * w2 / p2)];
    let (_, sf) = derive(Theory::Enhanced, Fields::Spatial);
    let ex = |x: Expr| expand_formal(circ(x));
    for k in 0..4 {
        assert_equiv(
            ex(sf.a[k]),
            expand_formal(want_a[k]),
            &format!("A{} (Eq. 24-27)", k + 1),
        );
        assert_equiv(
            ex(sf.b[k]),
            expand_formal(want_b[k]),
            &format!("B{} (Eq. 28-31)", k + 1),
        );
    }
    for k in 0..3 {
        assert_equiv(
            ex(sf.b_bar[k]),
            want_bb[k],
            &format!("B{}bar (Eq. 32-34)", k + 2),
        );
    }
}

#[test]
fn eq39_40_linear_strong_form() {
    let (e, g, a, iy, iz, rho, grav) = (x("E"), x("G"), x("A"), x("Iy"), x("Iz"), x("rho"), x("g"));
    let (_, sf) = derive(Theory::Linear, Fields::Spatial);
    let t = sf.expanded().a_total();
    let want = [
        g * (iy + iz) * x("g2") - rho * (iy + iz) * x("g0_tt"),
        e * a * x("u2") - rho * a * x("u_tt"),
        -(e * iz * x("v4")) - rho * a * x("v_tt") + rho * iz * x("v2_tt"),
        -(e * iy * x("w4")) - rho * a * x("w_tt") + rho * iy * x("w2_tt") - grav * rho * a,
    ];
    for k in 0..4 {
        assert_equiv(t[k], want[k], &format!("linear A{} (Eq. 39-40)", k + 1));
    }
}

/// The variation symbol of a static jet: `delta_u`, `delta_u1`, `delta_g0`, ...
fn dsym(f: Field, k: u8) -> Expr {
    let name = if f == Field::U && k == 1 {
        "u1".to_string()
    } else {
        Jet::s(f, k).name()
    };
    Symbol::new(&format!("delta_{name}")).expr()
}

/// Total derivative along the jets and the variation jets.
fn dtot(e: Expr) -> Expr {
    let mut out = d_s(e);
    for f in Field::ALL {
        for k in 0..5u8 {
            let s = dsym(f, k).as_symbol().unwrap();
            let c = e.diff(s);
            if !c.is_zero() {
                out += c * dsym(f, k + 1);
            }
        }
    }
    out
}

/// `sum N delta + F delta + gravity delta` and `-A . delta - D_s(B . delta)`.
fn both_sides(wf: &WeakForm, sf: &StrongForm) -> (Expr, Expr) {
    let mut weak = Expr::zero();
    for (j, c) in wf.stresses.iter().chain(&wf.inertia).chain(&wf.gravity) {
        weak += *c * dsym(j.field, j.ds);
    }
    let ex = sf.expanded();
    let (a, b) = (ex.a_total(), ex.b_total());
    let order = [Field::Gamma, Field::U, Field::V, Field::W];
    let mut lhs = Expr::zero();
    let mut bnd = Expr::zero();
    for (k, f) in order.iter().enumerate() {
        lhs -= a[k] * dsym(*f, 0);
        bnd += b[k] * dsym(*f, 0);
    }
    for (k, f) in order[1..].iter().enumerate() {
        bnd += ex.b_bar[k] * dsym(*f, 1);
    }
    (weak, lhs - dtot(bnd))
}

#[test]
fn strong_form_reproduces_weak_form_pointwise() {
    for theory in [Theory::Enhanced, Theory::Naive, Theory::Linear] {
        for fields in Fields::ALL {
            let (wf, sf) = derive(theory, fields);
            let (w, s) = both_sides(&wf, &sf);
            assert_equiv(
                w,
                s,
                &format!(
                    "{} {}: weak = strong + boundary",
                    theory.name(),
                    fields.name()
                ),
            );
        }
    }
}

#[test]
fn exact_strong_form_reproduces_weak_form_numerically() {
    for fields in Fields::ALL {
        let (wf, sf) = derive(Theory::Exact, fields);
        let (w, s) = both_sides(&wf, &sf);
        let mut syms: Vec<Symbol> = enbeam_derive::cas::walk::symbols(w);
        syms.extend(enbeam_derive::cas::walk::symbols(s));
        let mut rng = Rng::new(3);
        for _ in 0..5 {
            let vals: Vec<(Symbol, f64)> = syms
                .iter()
                .map(|&s| {
                    (
                        s,
                        if s == p() {
                            rng.uniform(0.7, 1.4)
                        } else {
                            rng.uniform(-0.6, 0.6)
                        },
                    )
                })
                .collect();
            let env = |s: Symbol| vals.iter().find(|(t, _)| *t == s).map(|(_, v)| *v);
            let a = eval::eval_f64(w, &env).unwrap();
            let b = eval::eval_f64(s, &env).unwrap();
            // Both sides are sums of O(1e3) terms of O(1) magnitude after the
            // cancellations of the total derivative: 1e-9 relative is ~1e4 ulps.
            assert!(
                (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
                "exact {}: {a} vs {b}",
                fields.name()
            );
        }
    }
}

// ---- exact integration over [0, 1] for polynomial fields -----------------------------

type Poly = Vec<Rational>;

fn padd(a: &Poly, b: &Poly) -> Poly {
    let n = a.len().max(b.len());
    (0..n)
        .map(|i| {
            let x = a.get(i).copied().unwrap_or(Rational::ZERO);
            let y = b.get(i).copied().unwrap_or(Rational::ZERO);
            x.add(y).unwrap()
        })
        .collect()
}
fn pmul(a: &Poly, b: &Poly) -> Poly {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut r = vec![Rational::ZERO; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            r[i + j] = r[i + j].add(x.mul(*y).unwrap()).unwrap();
        }
    }
    r
}
fn pscale(a: &Poly, k: Rational) -> Poly {
    a.iter().map(|x| x.mul(k).unwrap()).collect()
}
fn pderiv(a: &Poly) -> Poly {
    a.iter()
        .enumerate()
        .skip(1)
        .map(|(i, x)| x.mul(Rational::int(i as i64)).unwrap())
        .collect()
}
fn pint01(a: &Poly) -> Rational {
    a.iter().enumerate().fold(Rational::ZERO, |acc, (i, x)| {
        acc.add(x.div(Rational::int(i as i64 + 1)).unwrap())
            .unwrap()
    })
}
fn pat(a: &Poly, s: Rational) -> Rational {
    a.iter().rev().fold(Rational::ZERO, |acc, x| {
        acc.mul(s).unwrap().add(*x).unwrap()
    })
}
fn r(n: i64, d: i64) -> Rational {
    Rational::new(n as i128, d as i128).unwrap()
}

/// Evaluate a rational-in-`p` expression with polynomial values (negative powers only of
/// constants).
fn eval_poly(e: Expr, env: &dyn Fn(Symbol) -> Poly) -> Poly {
    let mut val: std::collections::HashMap<Expr, Poly> = Default::default();
    for x in postorder(&[e]) {
        let v = match x.node() {
            Node::Num(q) => vec![q],
            Node::Sym(s) => env(s),
            Node::Add(c, ts) => ts
                .iter()
                .fold(vec![c], |acc, (t, k)| padd(&acc, &pscale(&val[t], *k))),
            Node::Mul(c, fs) => fs.iter().fold(vec![c], |acc, (b, k)| {
                assert!(
                    k.is_integer(),
                    "non-integer power in a polynomial evaluation"
                );
                let base = &val[b];
                let n = k.numer();
                let base = if n < 0 {
                    assert!(
                        base.iter().skip(1).all(|c| c.is_zero()),
                        "negative power of a non-constant"
                    );
                    vec![base[0].recip().unwrap()]
                } else {
                    base.clone()
                };
                (0..n.abs()).fold(acc, |a, _| pmul(&a, &base))
            }),
            other => panic!("unexpected node {other:?}"),
        };
        val.insert(x, v);
    }
    val[&e].clone()
}

#[test]
fn strong_form_reproduces_weak_form_integrated_exactly() {
    // Fields on [0, 1]: u = s/2 (so p = 3/2 is constant), v, w, gamma and every time
    // derivative polynomials with small rational coefficients; variations polynomials
    // that do not vanish at the ends (so the boundary terms count).
    let field_poly = |f: Field, dt: u8| -> Poly {
        match (f, dt) {
            (Field::U, 0) => vec![r(0, 1), r(1, 2)],
            (Field::U, 1) => vec![r(1, 3), r(-1, 2), r(1, 1)],
            (Field::U, 2) => vec![r(1, 5), r(1, 1), r(0, 1), r(-1, 3)],
            (Field::V, 0) => vec![r(0, 1), r(1, 3), r(1, 2), r(-1, 4), r(1, 6)],
            (Field::V, 1) => vec![r(1, 2), r(0, 1), r(1, 1), r(1, 3)],
            (Field::V, 2) => vec![r(-1, 2), r(1, 3), r(1, 1), r(0, 1), r(1, 2)],
            (Field::W, 0) => vec![r(1, 7), r(-1, 2), r(1, 3), r(1, 5), r(-1, 8)],
            (Field::W, 1) => vec![r(0, 1), r(1, 1), r(-1, 2), r(1, 4)],
            (Field::W, 2) => vec![r(1, 3), r(0, 1), r(-1, 1), r(1, 2)],
            (Field::Gamma, 0) => vec![r(1, 9), r(1, 4), r(-1, 3), r(1, 2)],
            (Field::Gamma, 1) => vec![r(-1, 3), r(1, 2), r(1, 5)],
            (Field::Gamma, _) => vec![r(1, 4), r(-1, 1), r(0, 1), r(1, 3)],
            (_, _) => vec![r(1, 1)],
        }
    };
    let delta_poly = |f: Field| -> Poly {
        match f {
            Field::U => vec![r(1, 2), r(-1, 1), r(1, 3)],
            Field::V => vec![r(-1, 3), r(1, 2), r(1, 1), r(-1, 2)],
            Field::W => vec![r(1, 4), r(1, 1), r(-1, 3), r(1, 5)],
            Field::Gamma => vec![r(2, 3), r(-1, 2), r(1, 7)],
        }
    };
    let consts = [
        ("E", 3),
        ("G", 2),
        ("A", 5),
        ("Iy", 7),
        ("Iz", 11),
        ("rho", 13),
        ("g", 17),
    ];
    let env = |s: Symbol| -> Poly {
        if s == p() {
            return padd(&vec![r(1, 1)], &pderiv(&field_poly(Field::U, 0)));
        }
        let name = s.name();
        if let Some((_, v)) = consts.iter().find(|(n, _)| *n == name) {
            return vec![Rational::int(*v)];
        }
        if let Some(rest) = name.strip_prefix("delta_") {
            let j = Jet::from_name(rest).unwrap_or(Jet::s(Field::U, 1));
            return (0..j.ds).fold(delta_poly(j.field), |a, _| pderiv(&a));
        }
        let j = Jet::from_name(&name).unwrap_or_else(|| panic!("symbol {name}"));
        (0..j.ds).fold(field_poly(j.field, j.dt), |a, _| pderiv(&a))
    };
    for theory in [Theory::Enhanced, Theory::Naive, Theory::Linear] {
        for fields in Fields::ALL {
            let (wf, sf) = derive(theory, fields);
            let mut weak = Expr::zero();
            for (j, c) in wf.stresses.iter().chain(&wf.inertia).chain(&wf.gravity) {
                weak += *c * dsym(j.field, j.ds);
            }
            let ex = sf.expanded();
            let (a, b) = (ex.a_total(), ex.b_total());
            let order = [Field::Gamma, Field::U, Field::V, Field::W];
            let mut interior = Expr::zero();
            let mut bnd = Expr::zero();
            for (k, f) in order.iter().enumerate() {
                interior -= a[k] * dsym(*f, 0);
                bnd += b[k] * dsym(*f, 0);
            }
            for (k, f) in order[1..].iter().enumerate() {
                bnd += ex.b_bar[k] * dsym(*f, 1);
            }
            let lhs = pint01(&eval_poly(weak, &env));
            let bp = eval_poly(bnd, &env);
            let rhs = pint01(&eval_poly(interior, &env))
                .sub(
                    pat(&bp, Rational::ONE)
                        .sub(pat(&bp, Rational::ZERO))
                        .unwrap(),
                )
                .unwrap();
            assert_eq!(
                lhs,
                rhs,
                "{} {}: ∫ N·δq ≠ ∫ -A·δ - [B·δ]",
                theory.name(),
                fields.name()
            );
            assert!(!lhs.is_zero(), "a non-trivial test");
        }
    }
}
