//! Printers: [`text`] (SymPy-parsable infix) and [`latex`].

pub mod latex;
pub mod text;

use super::number::Rational;
use super::store::{node, Expr, Node};

/// A product split for printing: sign, numerator and denominator factors with positive
/// exponents, and the coefficient's absolute numerator and denominator.
pub struct Fraction {
    /// Whether the product is negative (its coefficient is).
    pub negative: bool,
    /// `|numerator|` of the coefficient.
    pub coef_num: i128,
    /// Denominator of the coefficient.
    pub coef_den: i128,
    /// Factors with positive exponents.
    pub num: Vec<(Expr, Rational)>,
    /// Factors with negative exponents, exponents negated.
    pub den: Vec<(Expr, Rational)>,
}

/// Split `e` (any node) into a [`Fraction`]; a non-product is one numerator factor.
pub fn fraction(e: Expr) -> Fraction {
    match node(e) {
        Node::Mul(c, fs) => {
            let mut num = Vec::new();
            let mut den = Vec::new();
            for &(b, k) in fs.iter() {
                if k.is_negative() {
                    den.push((b, k.neg().unwrap_or(k)));
                } else {
                    num.push((b, k));
                }
            }
            Fraction {
                negative: c.is_negative(),
                coef_num: c.numer().abs(),
                coef_den: c.denom(),
                num,
                den,
            }
        }
        Node::Num(r) => Fraction {
            negative: r.is_negative(),
            coef_num: r.numer().abs(),
            coef_den: r.denom(),
            num: Vec::new(),
            den: Vec::new(),
        },
        _ => Fraction {
            negative: false,
            coef_num: 1,
            coef_den: 1,
            num: vec![(e, Rational::ONE)],
            den: Vec::new(),
        },
    }
}
