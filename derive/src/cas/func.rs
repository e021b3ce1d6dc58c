//! Named functions: one table of names, arities, derivative rules and numeric values.

use super::store::Store;
use super::{Expr, Rational};

/// A named function. `sqrt` is not here: it is the power `1/2`.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, PartialOrd, Ord)]
pub enum Func {
    /// Sine.
    Sin,
    /// Cosine.
    Cos,
    /// Inverse tangent.
    Atan,
    /// Two-argument inverse tangent `atan2(y, x)`.
    Atan2,
    /// Exponential.
    Exp,
    /// Natural logarithm (printed `log`, as SymPy does; `ln` parses too).
    Ln,
    /// Absolute value (printed `Abs`).
    Abs,
    /// Sign (printed `sign`).
    Sign,
    /// Formal total derivative `d^n/ds^n` of its argument, kept unevaluated so that the
    /// strong form prints the paper's `< ... >'` grouping (Eq. 18). Printed `D(x, n)`.
    Ds(u8),
}

impl Func {
    /// Every function with a fixed name, for the parser.
    pub const NAMED: [Func; 8] = [
        Func::Sin,
        Func::Cos,
        Func::Atan,
        Func::Atan2,
        Func::Exp,
        Func::Ln,
        Func::Abs,
        Func::Sign,
    ];

    /// The printed name (SymPy's spelling).
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Atan => "atan",
            Func::Atan2 => "atan2",
            Func::Exp => "exp",
            Func::Ln => "log",
            Func::Abs => "Abs",
            Func::Sign => "sign",
            Func::Ds(_) => "D",
        }
    }

    /// Number of arguments.
    pub fn arity(self) -> usize {
        match self {
            Func::Atan2 => 2,
            _ => 1,
        }
    }

    /// Whether the function is transcendental (counts as such in operation counts).
    pub fn is_transcendental(self) -> bool {
        matches!(
            self,
            Func::Sin | Func::Cos | Func::Atan | Func::Atan2 | Func::Exp | Func::Ln
        )
    }

    /// Partial derivatives `d f / d arg_i` as expressions of the arguments, or `None`
    /// where there is none (formal derivative; `Abs` and `Sign` at their kinks are taken
    /// as `sign(x)` and `0`).
    pub fn partials(self, args: &[Expr]) -> Option<Vec<Expr>> {
        super::store::with_store(|s| self.partials_in(s, args))
    }

    /// [`Func::partials`] inside a borrow of the store (the same expressions, built the
    /// same way).
    pub(crate) fn partials_in(self, s: &mut Store, args: &[Expr]) -> Option<Vec<Expr>> {
        use super::simplify::{add_all_in, fun_in, mul_all_in, neg_in, pow_in};
        let x = args[0];
        Some(match self {
            Func::Sin => vec![fun_in(s, Func::Cos, &[x])],
            Func::Cos => {
                let v = fun_in(s, Func::Sin, &[x]);
                vec![neg_in(s, v)]
            }
            Func::Atan => {
                let x2 = pow_in(s, x, Rational::int(2));
                let d = add_all_in(s, &[Expr::one(), x2]);
                vec![pow_in(s, d, Rational::MINUS_ONE)]
            }
            Func::Atan2 => {
                // atan2(y, x): d/dy = x / (x^2 + y^2), d/dx = -y / (x^2 + y^2)
                let (y, xx) = (args[0], args[1]);
                let y2 = pow_in(s, y, Rational::int(2));
                let xx2 = pow_in(s, xx, Rational::int(2));
                let d = add_all_in(s, &[y2, xx2]);
                let r2 = pow_in(s, d, Rational::MINUS_ONE);
                let a = mul_all_in(s, &[xx, r2]);
                let b = mul_all_in(s, &[y, r2]);
                vec![a, neg_in(s, b)]
            }
            Func::Exp => vec![fun_in(s, Func::Exp, &[x])],
            Func::Ln => vec![pow_in(s, x, Rational::MINUS_ONE)],
            Func::Abs => vec![fun_in(s, Func::Sign, &[x])],
            Func::Sign => vec![Expr::zero()],
            Func::Ds(_) => return None,
        })
    }

    /// Numeric value in `f64`.
    pub fn eval_f64(self, a: &[f64]) -> f64 {
        match self {
            Func::Sin => a[0].sin(),
            Func::Cos => a[0].cos(),
            Func::Atan => a[0].atan(),
            Func::Atan2 => a[0].atan2(a[1]),
            Func::Exp => a[0].exp(),
            Func::Ln => a[0].ln(),
            Func::Abs => a[0].abs(),
            Func::Sign => {
                if a[0] > 0.0 {
                    1.0
                } else if a[0] < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            Func::Ds(_) => f64::NAN,
        }
    }
}
