//! A LaTeX printer for the derived expressions, with the beam's notation (`u'`, `\gamma'`,
//! `\dot u'`, `I_y`, `\rho`) and the paper's `\left\langle ... \right\rangle'` for the formal
//! total derivatives (Eq. 18, 24-34).
//!
//! Temporary: written against the signature `fn latex(e: Expr) -> String` of the CAS
//! printer `cas::print::latex::latex` that is being completed in parallel; this one maps
//! the jet names to primes and dots, which a generic printer would not.

use super::jets::Jet;
use crate::cas::print::fraction;
use crate::cas::store::Node;
use crate::cas::{Expr, Func, Rational};

#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    Sum = 1,
    Product = 2,
    Power = 3,
    Atom = 4,
}

/// Print `e` in LaTeX (math mode).
pub fn latex(e: Expr) -> String {
    print(e).0
}

/// Primes for `n` derivatives: `'`, `''`, `'''`, `^{(4)}`.
fn primes(n: u8) -> String {
    match n {
        0 => String::new(),
        1..=3 => "'".repeat(n as usize),
        n => format!("^{{({n})}}"),
    }
}

/// The LaTeX name of a symbol.
pub fn symbol_latex(name: &str) -> String {
    if name == "p" {
        return "p".into();
    }
    if let Some(j) = Jet::from_name(name).or(if name == "u1" {
        Some(Jet::s(super::Field::U, 1))
    } else {
        None
    }) {
        let base = match j.field {
            super::Field::U => "u",
            super::Field::V => "v",
            super::Field::W => "w",
            super::Field::Gamma => "\\gamma",
        };
        let dotted = match j.dt {
            0 => base.to_string(),
            1 => format!("\\dot{{{base}}}"),
            2 => format!("\\ddot{{{base}}}"),
            n => format!("\\partial_t^{{{n}}}{base}"),
        };
        return format!("{dotted}{}", primes(j.ds));
    }
    match name {
        "Iy" => "I_y".into(),
        "Iz" => "I_z".into(),
        "rho" => "\\rho".into(),
        "I" => "I".into(),
        n if n.chars().count() == 1 => n.into(),
        n => format!("\\mathrm{{{n}}}"),
    }
}

fn paren(s: (String, Prec), min: Prec) -> String {
    if s.1 < min {
        format!("\\left({}\\right)", s.0)
    } else {
        s.0
    }
}

fn power(b: Expr, k: Rational) -> (String, Prec) {
    if k.is_one() {
        return print(b);
    }
    if k == Rational::HALF {
        return (format!("\\sqrt{{{}}}", latex(b)), Prec::Atom);
    }
    let base = print(b);
    let base = if base.1 < Prec::Atom || base.0.contains('^') {
        format!("\\left({}\\right)", base.0)
    } else if base.0.ends_with('\'') {
        format!("{{{}}}", base.0)
    } else {
        base.0
    };
    let exp = if k.is_integer() {
        k.to_string()
    } else {
        format!("{}/{}", k.numer(), k.denom())
    };
    (format!("{base}^{{{exp}}}"), Prec::Power)
}

fn product_of(fs: &[(Expr, Rational)], coef: i128) -> (String, usize) {
    let mut parts: Vec<String> = Vec::new();
    if coef != 1 {
        parts.push(coef.to_string());
    }
    for &(b, k) in fs {
        parts.push(paren(power(b, k), Prec::Power));
    }
    let n = parts.len();
    if n == 0 {
        return ("1".into(), 0);
    }
    (parts.join("\\,"), n)
}

/// The magnitude of a product and its sign.
fn unsigned_product(e: Expr) -> (String, Prec, bool) {
    let f = fraction(e);
    if f.den.is_empty() && f.coef_den == 1 && f.num.len() == 1 && f.coef_num == 1 {
        let (s, p) = power(f.num[0].0, f.num[0].1);
        return (s, p, f.negative);
    }
    let (num, _) = product_of(&f.num, f.coef_num);
    if f.den.is_empty() && f.coef_den == 1 {
        return (num, Prec::Product, f.negative);
    }
    let (den, _) = product_of(&f.den, f.coef_den);
    (format!("\\frac{{{num}}}{{{den}}}"), Prec::Atom, f.negative)
}

fn print(e: Expr) -> (String, Prec) {
    match e.node() {
        Node::Num(r) => {
            if r.is_integer() {
                let p = if r.is_negative() {
                    Prec::Sum
                } else {
                    Prec::Atom
                };
                (r.to_string(), p)
            } else {
                let s = format!("\\frac{{{}}}{{{}}}", r.numer().abs(), r.denom());
                if r.is_negative() {
                    (format!("-{s}"), Prec::Sum)
                } else {
                    (s, Prec::Atom)
                }
            }
        }
        Node::Sym(s) => (symbol_latex(&s.name()), Prec::Atom),
        Node::Error(err) => (format!("\\mathrm{{error: {err}}}"), Prec::Atom),
        Node::Fun(f, args) => {
            let a: Vec<String> = args.iter().map(|&x| latex(x)).collect();
            let s = match f {
                Func::Ds(n) => format!("\\left\\langle {} \\right\\rangle{}", a[0], primes(n)),
                Func::Sin => format!("\\sin\\left({}\\right)", a[0]),
                Func::Cos => format!("\\cos\\left({}\\right)", a[0]),
                Func::Atan => format!("\\arctan\\left({}\\right)", a[0]),
                Func::Atan2 => format!("\\operatorname{{atan2}}\\left({}, {}\\right)", a[0], a[1]),
                Func::Exp => format!("\\exp\\left({}\\right)", a[0]),
                Func::Ln => format!("\\ln\\left({}\\right)", a[0]),
                Func::Abs => format!("\\left|{}\\right|", a[0]),
                Func::Sign => format!("\\operatorname{{sign}}\\left({}\\right)", a[0]),
            };
            (s, Prec::Atom)
        }
        Node::Mul(..) => {
            let (s, p, neg) = unsigned_product(e);
            if neg {
                (format!("-{}", paren((s, p), Prec::Product)), Prec::Sum)
            } else {
                (s, p)
            }
        }
        Node::Add(..) => (sum_terms(e).join(" "), Prec::Sum),
    }
}

/// The terms of a sum, each with its sign (`+ x`, `- y`; the first without `+`), so that
/// callers can break long sums between terms.
pub fn sum_terms(e: Expr) -> Vec<String> {
    let (c, ts) = match e.node() {
        Node::Add(c, ts) => (c, ts.to_vec()),
        _ => return vec![latex(e)],
    };
    let mut items: Vec<(Expr, Rational)> = ts;
    if !c.is_zero() {
        items.push((Expr::one(), c));
    }
    let mut out = Vec::new();
    for (i, (t, k)) in items.into_iter().enumerate() {
        let term = Expr::num(k) * t;
        let (s, p, neg) = match term.node() {
            Node::Num(r) => (
                latex(Expr::num(if r.is_negative() {
                    r.neg().unwrap_or(r)
                } else {
                    r
                })),
                Prec::Atom,
                r.is_negative(),
            ),
            Node::Mul(..) => unsigned_product(term),
            _ => {
                let (s, p) = print(term);
                (s, p, false)
            }
        };
        let s = paren((s, p), Prec::Product);
        let sign = match (i, neg) {
            (0, false) => "",
            (0, true) => "-",
            (_, false) => "+ ",
            (_, true) => "- ",
        };
        out.push(format!("{sign}{s}"));
    }
    out
}
