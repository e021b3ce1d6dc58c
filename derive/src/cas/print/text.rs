//! The `text` printer: infix that SymPy's `sympify` parses (`**` powers, `sqrt(...)`,
//! `log`, `Abs`, `sign`, `atan2`), minimal parentheses, deterministic.

use super::fraction;
use crate::cas::number::Rational;
use crate::cas::store::{node, Expr, Node};

/// Binding strength of a printed form.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    Sum = 1,
    Product = 2,
    Power = 3,
    Atom = 4,
}

/// Print `e` in the text form.
pub fn text(e: Expr) -> String {
    print(e).0
}

fn paren(s: (String, Prec), min: Prec) -> String {
    if s.1 < min {
        format!("({})", s.0)
    } else {
        s.0
    }
}

fn number(r: Rational) -> (String, Prec) {
    if r.is_integer() {
        let p = if r.is_negative() {
            Prec::Sum
        } else {
            Prec::Atom
        };
        (r.to_string(), p)
    } else {
        (r.to_string(), Prec::Product)
    }
}

fn power(b: Expr, k: Rational) -> (String, Prec) {
    if k.is_one() {
        return print(b);
    }
    if k == Rational::HALF {
        return (format!("sqrt({})", text(b)), Prec::Atom);
    }
    let base = paren(print(b), Prec::Atom);
    let exp = if k.is_integer() && !k.is_negative() {
        k.to_string()
    } else {
        format!("({k})")
    };
    (format!("{base}**{exp}"), Prec::Power)
}

fn product_of(fs: &[(Expr, Rational)], coef: i128) -> (String, Prec, usize) {
    let mut parts: Vec<String> = Vec::new();
    if coef != 1 {
        parts.push(coef.to_string());
    }
    for &(b, k) in fs {
        parts.push(paren(power(b, k), Prec::Power));
    }
    let n = parts.len();
    if n == 0 {
        return ("1".into(), Prec::Atom, 0);
    }
    let prec = if n == 1 && coef == 1 && fs.len() == 1 {
        power(fs[0].0, fs[0].1).1
    } else {
        Prec::Product
    };
    (parts.join("*"), prec, n)
}

/// Print a product without its sign; returns the magnitude text and whether it is negative.
fn unsigned_product(e: Expr) -> (String, Prec, bool) {
    let f = fraction(e);
    let (num, nprec, _) = product_of(&f.num, f.coef_num);
    if f.den.is_empty() && f.coef_den == 1 {
        return (num, nprec, f.negative);
    }
    let (den, _, dn) = product_of(&f.den, f.coef_den);
    let num = if nprec < Prec::Product {
        format!("({num})")
    } else {
        num
    };
    let den = if dn > 1 { format!("({den})") } else { den };
    (format!("{num}/{den}"), Prec::Product, f.negative)
}

fn print(e: Expr) -> (String, Prec) {
    match node(e) {
        Node::Num(r) => number(r),
        Node::Sym(s) => (s.name(), Prec::Atom),
        Node::Error(err) => (format!("nan /* {err} */"), Prec::Atom),
        Node::Fun(f, args) => {
            let a: Vec<String> = args.iter().map(|&x| text(x)).collect();
            match f {
                crate::cas::Func::Ds(n) => (format!("D({}, {n})", a[0]), Prec::Atom),
                _ => (format!("{}({})", f.name(), a.join(", ")), Prec::Atom),
            }
        }
        Node::Mul(..) => {
            let (s, p, neg) = unsigned_product(e);
            if neg {
                (format!("-{}", paren((s, p), Prec::Product)), Prec::Sum)
            } else {
                (s, p)
            }
        }
        Node::Add(c, ts) => {
            let mut out = String::new();
            let mut items: Vec<(Expr, Rational)> = ts.to_vec();
            if !c.is_zero() {
                items.push((Expr::one(), c));
            }
            for (i, (t, k)) in items.into_iter().enumerate() {
                let term = crate::cas::simplify::mul_all(&[Expr::num(k), t]);
                let (s, p, neg) = match node(term) {
                    Node::Num(r) => (
                        r.to_string().trim_start_matches('-').to_string(),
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
                if i == 0 {
                    out.push_str(if neg { "-" } else { "" });
                } else {
                    out.push_str(if neg { " - " } else { " + " });
                }
                out.push_str(&s);
            }
            (out, Prec::Sum)
        }
    }
}
