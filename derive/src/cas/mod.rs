//! The computer-algebra engine: a hash-consed DAG of exact expressions.
//!
//! - [`store`]: the interning store, [`Expr`] handles, symbols and their assumptions.
//! - [`number`]: exact checked rationals.
//! - [`simplify`]: canonical forms at construction.
//! - [`func`]: the named-function table (derivatives, numeric values).
//! - [`diff`], [`subst`], [`expand`], [`series`]: the operations.
//! - [`parse`]: reads the `text` form back.
//! - [`eval`]: numeric evaluation (f64, exact rational, modular) and the zero test.
//! - [`print`](mod@print): the `text` and `latex` printers.

pub mod diff;
pub mod eval;
pub mod expand;
pub mod func;
pub mod number;
pub mod parse;
pub mod print;
pub mod series;
pub mod simplify;
pub mod store;
pub mod subst;
pub mod walk;

pub use func::Func;
pub use number::Rational;
pub use store::{Expr, Node, Symbol};

use std::ops;

/// Errors of the engine. Also carried by sticky error nodes ([`Node::Error`]).
#[derive(thiserror::Error, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CasError {
    /// A rational coefficient left the `i128` range.
    #[error("rational arithmetic overflowed i128")]
    Overflow,
    /// Division by zero, including `0^(-1)`.
    #[error("division by zero")]
    DivisionByZero,
    /// The expression has no real value (`sqrt(-1)`, `log(0)`).
    #[error("expression has no real value")]
    NotReal,
    /// A function was applied to the wrong number of arguments.
    #[error("function {0} applied to the wrong number of arguments")]
    Arity(&'static str),
    /// Exact evaluation met an irrational or transcendental value.
    #[error(
        "expression has no exact rational value (irrational power or transcendental function)"
    )]
    NotExact,
    /// Evaluation met a symbol without a value.
    #[error("symbol without a value in evaluation")]
    Unbound,
    /// An operation is not defined on a formal node (e.g. partial derivative of `D(x, n)`).
    #[error("operation not defined on a formal derivative node")]
    Formal,
}

impl Expr {
    /// The number zero.
    pub fn zero() -> Expr {
        Expr::ZERO
    }
    /// The number one.
    pub fn one() -> Expr {
        Expr::ONE
    }
    /// The integer `n`.
    pub fn int(n: i64) -> Expr {
        simplify::num(Rational::int(n))
    }
    /// The rational `n / d` (an error node if `d = 0`).
    pub fn rational(n: i64, d: i64) -> Expr {
        match Rational::new(n as i128, d as i128) {
            Ok(r) => simplify::num(r),
            Err(e) => simplify::error(e),
        }
    }
    /// The number `r`.
    pub fn num(r: Rational) -> Expr {
        simplify::num(r)
    }
    /// The symbol `name` (created if new, without assumptions).
    pub fn sym(name: &str) -> Expr {
        Symbol::new(name).expr()
    }
    /// `self ^ e` for a rational exponent.
    pub fn pow(self, e: Rational) -> Expr {
        simplify::pow(self, e)
    }
    /// `self ^ n`.
    pub fn powi(self, n: i64) -> Expr {
        simplify::pow(self, Rational::int(n))
    }
    /// `sqrt(self)` = `self ^ (1/2)`.
    pub fn sqrt(self) -> Expr {
        simplify::pow(self, Rational::HALF)
    }
    /// `1 / self`.
    pub fn recip(self) -> Expr {
        simplify::pow(self, Rational::MINUS_ONE)
    }
    /// `sin(self)`.
    pub fn sin(self) -> Expr {
        simplify::fun(Func::Sin, &[self])
    }
    /// `cos(self)`.
    pub fn cos(self) -> Expr {
        simplify::fun(Func::Cos, &[self])
    }
    /// `atan(self)`.
    pub fn atan(self) -> Expr {
        simplify::fun(Func::Atan, &[self])
    }
    /// `atan2(self, x)`.
    pub fn atan2(self, x: Expr) -> Expr {
        simplify::fun(Func::Atan2, &[self, x])
    }
    /// `exp(self)`.
    pub fn exp(self) -> Expr {
        simplify::fun(Func::Exp, &[self])
    }
    /// `ln(self)`.
    pub fn ln(self) -> Expr {
        simplify::fun(Func::Ln, &[self])
    }
    /// `|self|`.
    pub fn abs(self) -> Expr {
        simplify::fun(Func::Abs, &[self])
    }
    /// `sign(self)`.
    pub fn sign(self) -> Expr {
        simplify::fun(Func::Sign, &[self])
    }
    /// The formal derivative `d^n/ds^n self`, kept unevaluated.
    pub fn formal_ds(self, n: u8) -> Expr {
        simplify::fun(Func::Ds(n), &[self])
    }
    /// `Ok(self)`, or the error this node carries.
    pub fn check(self) -> Result<Expr, CasError> {
        store::with_store(|s| match s.node(self) {
            Node::Error(e) => Err(*e),
            _ => Ok(self),
        })
    }
    /// The rational value if this is a number.
    pub fn as_number(self) -> Option<Rational> {
        store::with_store(|s| match s.node(self) {
            Node::Num(r) => Some(*r),
            _ => None,
        })
    }
    /// The symbol if this is one.
    pub fn as_symbol(self) -> Option<Symbol> {
        store::with_store(|s| match s.node(self) {
            Node::Sym(sym) => Some(*sym),
            _ => None,
        })
    }
    /// Whether this is the number zero.
    pub fn is_zero(self) -> bool {
        self == Expr::zero()
    }
    /// Partial derivative with respect to `s` (see [`diff::diff`]).
    pub fn diff(self, s: Symbol) -> Expr {
        diff::diff(self, s)
    }
    /// Simultaneous substitution (see [`subst::subs`]).
    pub fn subs(self, map: &[(Expr, Expr)]) -> Expr {
        subst::subs(self, map)
    }
}

/// Canonical sum of an iterator of expressions.
pub fn sum<I: IntoIterator<Item = Expr>>(it: I) -> Expr {
    let v: Vec<Expr> = it.into_iter().collect();
    simplify::add_all(&v)
}

/// Canonical product of an iterator of expressions.
pub fn product<I: IntoIterator<Item = Expr>>(it: I) -> Expr {
    let v: Vec<Expr> = it.into_iter().collect();
    simplify::mul_all(&v)
}

impl ops::Add for Expr {
    type Output = Expr;
    fn add(self, o: Expr) -> Expr {
        simplify::add_all(&[self, o])
    }
}
impl ops::Sub for Expr {
    type Output = Expr;
    fn sub(self, o: Expr) -> Expr {
        simplify::add_scaled(&[(self, Rational::ONE), (o, Rational::MINUS_ONE)])
    }
}
impl ops::Mul for Expr {
    type Output = Expr;
    fn mul(self, o: Expr) -> Expr {
        simplify::mul_all(&[self, o])
    }
}
impl ops::Div for Expr {
    type Output = Expr;
    fn div(self, o: Expr) -> Expr {
        // `o^-1` is the single factor `(o, -1)` unless `o` is a number, a product (whose
        // power distributes) or an error: then go through `pow`.
        store::with_store(|s| match s.node(o) {
            Node::Sym(_) | Node::Add(..) | Node::Fun(..) => {
                let mut factors = s.buf();
                factors.push((o, Rational::MINUS_ONE));
                simplify::mul_pairs_in(s, Rational::ONE, factors, &[self])
            }
            _ => {
                let r = simplify::pow_in(s, o, Rational::MINUS_ONE);
                simplify::mul_all_in(s, &[self, r])
            }
        })
    }
}
impl ops::Neg for Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        store::with_store(|s| simplify::neg_in(s, self))
    }
}
macro_rules! scalar_ops {
    ($($t:ty),*) => {$(
        impl ops::Add<$t> for Expr { type Output = Expr; fn add(self, o: $t) -> Expr { self + Expr::int(o as i64) } }
        impl ops::Sub<$t> for Expr { type Output = Expr; fn sub(self, o: $t) -> Expr { self - Expr::int(o as i64) } }
        impl ops::Mul<$t> for Expr { type Output = Expr; fn mul(self, o: $t) -> Expr { self * Expr::int(o as i64) } }
        impl ops::Div<$t> for Expr { type Output = Expr; fn div(self, o: $t) -> Expr { self / Expr::int(o as i64) } }
        impl ops::Add<Expr> for $t { type Output = Expr; fn add(self, o: Expr) -> Expr { Expr::int(self as i64) + o } }
        impl ops::Sub<Expr> for $t { type Output = Expr; fn sub(self, o: Expr) -> Expr { Expr::int(self as i64) - o } }
        impl ops::Mul<Expr> for $t { type Output = Expr; fn mul(self, o: Expr) -> Expr { Expr::int(self as i64) * o } }
        impl ops::Div<Expr> for $t { type Output = Expr; fn div(self, o: Expr) -> Expr { Expr::int(self as i64) / o } }
    )*};
}
scalar_ops!(i32, i64);

impl ops::AddAssign for Expr {
    fn add_assign(&mut self, o: Expr) {
        *self = *self + o;
    }
}
impl ops::SubAssign for Expr {
    fn sub_assign(&mut self, o: Expr) {
        *self = *self - o;
    }
}
impl ops::MulAssign for Expr {
    fn mul_assign(&mut self, o: Expr) {
        *self = *self * o;
    }
}

impl std::fmt::Display for Expr {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&print::text::text(*self))
    }
}
