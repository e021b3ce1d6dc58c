//! Shared helpers of the beam tests.
#![allow(dead_code)]

use enbeam_derive::beam::{jets::p, Field, Jet};
use enbeam_derive::cas::{eval, Expr, Symbol};

/// The expression of a jet or constant by name (`"u1"` is `p - 1`, `"p"` is `p`).
pub fn x(name: &str) -> Expr {
    match name {
        "p" => p().expr(),
        "u1" => p().expr() - 1,
        n => match Jet::from_name(n) {
            Some(j) => j.expr(),
            None => Symbol::new(n).expr(),
        },
    }
}

/// A static jet.
pub fn jet(f: Field, ds: u8) -> Jet {
    Jet::s(f, ds)
}

/// Exact identity of two rational functions by the zero test (Schwartz-Zippel, 3 points
/// modulo 2^61 - 1: a false "equal" has probability below 1e-49).
pub fn assert_equiv(a: Expr, b: Expr, what: &str) {
    let d = a - b;
    let z = eval::zero_test(d, 3).expect("zero test");
    assert_eq!(
        z,
        eval::ZeroTest::Zero,
        "{what}: not identical\n  got      {a}\n  expected {b}"
    );
}

/// Whether two expressions differ (certainly: the zero test found a non-zero value).
pub fn differs(a: Expr, b: Expr) -> bool {
    eval::zero_test(a - b, 3).expect("zero test") == eval::ZeroTest::NonZero
}

/// A deterministic pseudo-random generator for states.
pub struct Rng(pub eval::SplitMix64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(eval::SplitMix64(seed))
    }
    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.next_f64()
    }
}

/// Evaluate with named values (`p` must be given; constants too).
pub fn eval_named(e: Expr, vals: &[(&str, f64)]) -> f64 {
    let table: Vec<(Symbol, f64)> = vals.iter().map(|(n, v)| (sym_of(n), *v)).collect();
    eval::eval_f64(e, &|s| table.iter().find(|(t, _)| *t == s).map(|(_, v)| *v))
        .unwrap_or_else(|err| panic!("evaluating {e}: {err}"))
}

fn sym_of(n: &str) -> Symbol {
    if n == "p" {
        return p();
    }
    match Jet::from_name(n) {
        Some(j) => j.symbol(),
        None => Symbol::new(n),
    }
}

/// The constants with distinct values (so that coefficient mix-ups show).
pub const CONSTS: [(&str, f64); 7] = [
    ("E", 2.1),
    ("G", 0.8),
    ("A", 1.3),
    ("Iy", 0.7),
    ("Iz", 0.4),
    ("rho", 1.7),
    ("g", 9.81),
];
