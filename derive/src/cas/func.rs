//! Named functions: one table of names, arities, derivative rules and numeric values.

use super::Expr;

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
        let x = args[0];
        Some(match self {
            Func::Sin => vec![x.cos()],
            Func::Cos => vec![-x.sin()],
            Func::Atan => vec![(Expr::one() + x.powi(2)).powi(-1)],
            Func::Atan2 => {
                // atan2(y, x): d/dy = x / (x^2 + y^2), d/dx = -y / (x^2 + y^2)
                let (y, xx) = (args[0], args[1]);
                let r2 = (y.powi(2) + xx.powi(2)).powi(-1);
                vec![xx * r2, -(y * r2)]
            }
            Func::Exp => vec![x.exp()],
            Func::Ln => vec![x.powi(-1)],
            Func::Abs => vec![x.sign()],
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
