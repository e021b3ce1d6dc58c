//! Numeric evaluation: `f64`, exact rational, modular, and the zero test.

use super::func::Func;
use super::number::Rational;
use super::store::{node, Expr, FxMap, Node, Symbol};
use super::walk::postorder;
use super::CasError;

/// Evaluate in `f64`. `env` gives each symbol's value; a symbol without one is
/// [`CasError::Unbound`]. Defined symbols without a value are evaluated through their
/// definitions. Memoised over the DAG.
pub fn eval_f64(e: Expr, env: &dyn Fn(Symbol) -> Option<f64>) -> Result<f64, CasError> {
    let mut val: FxMap<Expr, f64> = FxMap::default();
    for x in postorder(&[e]) {
        let v = match node(x) {
            Node::Num(r) => r.to_f64(),
            Node::Error(err) => return Err(err),
            Node::Sym(s) => match env(s) {
                Some(v) => v,
                None => match s.definition() {
                    Some(d) => eval_f64(d, env)?,
                    None => return Err(CasError::Unbound),
                },
            },
            Node::Add(c, ts) => ts
                .iter()
                .fold(c.to_f64(), |acc, (t, k)| acc + k.to_f64() * val[t]),
            Node::Mul(c, fs) => fs.iter().fold(c.to_f64(), |acc, (b, k)| {
                let bv = val[b];
                let p = if k.is_integer() {
                    bv.powi(k.numer() as i32)
                } else if *k == Rational::HALF {
                    bv.sqrt()
                } else {
                    bv.powf(k.to_f64())
                };
                acc * p
            }),
            Node::Fun(Func::Ds(_), _) => return Err(CasError::Formal),
            Node::Fun(f, a) => {
                let args: Vec<f64> = a.iter().map(|k| val[k]).collect();
                f.eval_f64(&args)
            }
        };
        val.insert(x, v);
    }
    Ok(val[&e])
}

/// Evaluate exactly in rationals. Irrational powers and transcendental functions of
/// non-trivial arguments are [`CasError::NotExact`]; overflow is [`CasError::Overflow`].
pub fn eval_exact(e: Expr, env: &dyn Fn(Symbol) -> Option<Rational>) -> Result<Rational, CasError> {
    let mut val: FxMap<Expr, Rational> = FxMap::default();
    for x in postorder(&[e]) {
        let v = match node(x) {
            Node::Num(r) => r,
            Node::Error(err) => return Err(err),
            Node::Sym(s) => match env(s) {
                Some(v) => v,
                None => match s.definition() {
                    Some(d) => eval_exact(d, env)?,
                    None => return Err(CasError::Unbound),
                },
            },
            Node::Add(c, ts) => {
                let mut acc = c;
                for (t, k) in ts.iter() {
                    acc = acc.add(k.mul(val[t])?)?;
                }
                acc
            }
            Node::Mul(c, fs) => {
                let mut acc = c;
                for (b, k) in fs.iter() {
                    let bv = val[b];
                    let p = if k.is_integer() {
                        bv.powi(k.numer())?
                    } else {
                        let q = u32::try_from(k.denom()).map_err(|_| CasError::NotExact)?;
                        let root = bv.exact_root(q).ok_or(CasError::NotExact)?;
                        root.powi(k.numer())?
                    };
                    acc = acc.mul(p)?;
                }
                acc
            }
            Node::Fun(Func::Abs, a) => {
                let v = val[&a[0]];
                if v.is_negative() {
                    v.neg()?
                } else {
                    v
                }
            }
            Node::Fun(Func::Sign, a) => {
                let v = val[&a[0]];
                Rational::int(if v.is_positive() {
                    1
                } else if v.is_negative() {
                    -1
                } else {
                    0
                })
            }
            Node::Fun(Func::Ds(_), _) => return Err(CasError::Formal),
            Node::Fun(..) => return Err(CasError::NotExact),
        };
        val.insert(x, v);
    }
    Ok(val[&e])
}

/// The Mersenne prime `2^61 - 1`, the modulus of the zero test.
pub const MODULUS: u64 = (1 << 61) - 1;

fn mulmod(a: u64, b: u64) -> u64 {
    ((a as u128 * b as u128) % MODULUS as u128) as u64
}

fn powmod(mut a: u64, mut e: u64) -> u64 {
    let mut r = 1u64;
    while e > 0 {
        if e & 1 == 1 {
            r = mulmod(r, a);
        }
        a = mulmod(a, a);
        e >>= 1;
    }
    r
}

fn rat_mod(r: Rational) -> Option<u64> {
    let m = MODULUS as i128;
    let n = r.numer().rem_euclid(m) as u64;
    let d = r.denom().rem_euclid(m) as u64;
    if d == 0 {
        return None;
    }
    Some(mulmod(n, powmod(d, MODULUS - 2)))
}

/// A deterministic SplitMix64 generator (the zero test must be reproducible).
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A uniform `f64` in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Outcome of one modular evaluation.
enum ModEval {
    Value(u64),
    /// A denominator vanished at this point: draw another point.
    Pole,
}

/// Evaluate modulo [`MODULUS`] with random values for symbols. Nodes that are not
/// rational functions (non-integer powers, named functions) get independent random values:
/// they are treated as algebraically independent "kernels".
fn eval_mod(e: Expr, rng: &mut SplitMix64, opaque: &mut bool) -> Result<ModEval, CasError> {
    let mut val: FxMap<Expr, u64> = FxMap::default();
    let mut sym_vals: FxMap<Symbol, u64> = FxMap::default();
    let draw = |rng: &mut SplitMix64| rng.next_u64() % (MODULUS - 1) + 1;
    for x in postorder(&[e]) {
        let v = match node(x) {
            Node::Num(r) => match rat_mod(r) {
                Some(v) => v,
                None => return Ok(ModEval::Pole),
            },
            Node::Error(err) => return Err(err),
            Node::Sym(s) => *sym_vals.entry(s).or_insert_with(|| draw(rng)),
            Node::Add(c, ts) => {
                let mut acc = match rat_mod(c) {
                    Some(v) => v,
                    None => return Ok(ModEval::Pole),
                };
                for (t, k) in ts.iter() {
                    let kv = match rat_mod(*k) {
                        Some(v) => v,
                        None => return Ok(ModEval::Pole),
                    };
                    acc = (acc + mulmod(kv, val[t])) % MODULUS;
                }
                acc
            }
            Node::Mul(c, fs) => {
                let mut acc = match rat_mod(c) {
                    Some(v) => v,
                    None => return Ok(ModEval::Pole),
                };
                let mut generic = false;
                for (b, k) in fs.iter() {
                    if !k.is_integer() {
                        generic = true;
                        break;
                    }
                    let bv = val[b];
                    let p = if k.is_negative() {
                        if bv == 0 {
                            return Ok(ModEval::Pole);
                        }
                        powmod(powmod(bv, MODULUS - 2), k.numer().unsigned_abs() as u64)
                    } else {
                        powmod(bv, k.numer() as u64)
                    };
                    acc = mulmod(acc, p);
                }
                if generic {
                    *opaque = true;
                    draw(rng)
                } else {
                    acc
                }
            }
            Node::Fun(..) => {
                *opaque = true;
                draw(rng)
            }
        };
        val.insert(x, v);
    }
    Ok(ModEval::Value(val[&e]))
}

/// Verdict of the zero test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ZeroTest {
    /// Identically zero, except with probability at most `(d / 2^61)^trials` for a
    /// rational function of total degree `d` (Schwartz-Zippel).
    Zero,
    /// Certainly not identically zero (a rational function with a non-zero value).
    NonZero,
    /// Non-zero at a point where radicals or functions were treated as independent
    /// values: the identity may still hold through relations among them.
    Undecided,
}

/// The zero test: decides whether `e` is identically zero by exact evaluation modulo the
/// prime `2^61 - 1` at `trials` random points (deterministic seed).
///
/// For a rational function with rational coefficients of numerator degree `d`, a non-zero
/// expression vanishes at a random point with probability at most `d / (2^61 - 1)`
/// (Schwartz-Zippel); `trials` independent points bound a wrong `Zero` verdict by
/// `(d / 2^61)^trials` (for `d = 100` and 3 trials: below `1e-49`). Points that hit a pole
/// are redrawn. Radicals and named functions are evaluated as independent random values,
/// which keeps `Zero` sound but turns a non-zero value into [`ZeroTest::Undecided`].
pub fn zero_test(e: Expr, trials: usize) -> Result<ZeroTest, CasError> {
    e.check()?;
    if e.is_zero() {
        return Ok(ZeroTest::Zero);
    }
    let mut rng = SplitMix64(0x0123_4567_89AB_CDEF);
    let mut done = 0;
    let mut attempts = 0;
    while done < trials.max(1) {
        attempts += 1;
        if attempts > 64 * trials.max(1) {
            return Ok(ZeroTest::Undecided);
        }
        let mut opaque = false;
        match eval_mod(e, &mut rng, &mut opaque)? {
            ModEval::Pole => continue,
            ModEval::Value(0) => done += 1,
            ModEval::Value(_) => {
                return Ok(if opaque {
                    ZeroTest::Undecided
                } else {
                    ZeroTest::NonZero
                })
            }
        }
    }
    Ok(ZeroTest::Zero)
}

/// Whether `a - b` is identically zero by [`zero_test`] with 3 trials.
pub fn equivalent(a: Expr, b: Expr) -> Result<bool, CasError> {
    Ok(zero_test(a - b, 3)? == ZeroTest::Zero)
}

/// A number type the CAS evaluates in through [`eval_many`]: `f64`, or an
/// arbitrary-precision float (the precision audit, `tests/it/precision_audit.rs`, uses one of
/// ~400 bits to check the `f64` kernels).
pub trait EvalScalar: Clone {
    /// The rational `r`, rounded to the type's precision.
    fn from_rational(r: Rational) -> Self;
    /// `self + o`.
    fn add(&self, o: &Self) -> Self;
    /// `self * o`.
    fn mul(&self, o: &Self) -> Self;
    /// `self^k` for a rational exponent `k` (an integer, or `n / d` with `d > 1`: a root).
    fn pow(&self, k: Rational) -> Result<Self, CasError>;
    /// The named function `f` of `args`; [`CasError::NotExact`] where the type has none.
    fn func(f: Func, args: &[Self]) -> Result<Self, CasError>;
}

impl EvalScalar for f64 {
    fn from_rational(r: Rational) -> f64 {
        r.to_f64()
    }
    fn add(&self, o: &f64) -> f64 {
        self + o
    }
    fn mul(&self, o: &f64) -> f64 {
        self * o
    }
    fn pow(&self, k: Rational) -> Result<f64, CasError> {
        Ok(if k.is_integer() {
            self.powi(k.numer() as i32)
        } else if k == Rational::HALF {
            self.sqrt()
        } else {
            self.powf(k.to_f64())
        })
    }
    fn func(f: Func, args: &[f64]) -> Result<f64, CasError> {
        match f {
            Func::Ds(_) => Err(CasError::Formal),
            _ => Ok(f.eval_f64(args)),
        }
    }
}

/// Evaluate several expressions in any [`EvalScalar`], memoised over their shared DAG
/// (one walk for all roots). Symbols without a value in `env` are evaluated through their
/// definitions, else [`CasError::Unbound`]. The tree is walked as stored: sums left to right
/// from the constant, products likewise, each power through [`EvalScalar::pow`].
pub fn eval_many<T: EvalScalar>(
    roots: &[Expr],
    env: &dyn Fn(Symbol) -> Option<T>,
) -> Result<Vec<T>, CasError> {
    let mut val: FxMap<Expr, T> = FxMap::default();
    let mut defs: FxMap<Symbol, T> = FxMap::default();
    for x in postorder(roots) {
        let v = match node(x) {
            Node::Num(r) => T::from_rational(r),
            Node::Error(err) => return Err(err),
            Node::Sym(s) => match env(s) {
                Some(v) => v,
                None => match defs.get(&s) {
                    Some(v) => v.clone(),
                    None => {
                        let d = s.definition().ok_or(CasError::Unbound)?;
                        let v = eval_many(&[d], env)?.pop().ok_or(CasError::Unbound)?;
                        defs.insert(s, v.clone());
                        v
                    }
                },
            },
            Node::Add(c, ts) => {
                let mut acc = T::from_rational(c);
                for (t, k) in ts.iter() {
                    let term = if k.is_one() {
                        val[t].clone()
                    } else {
                        T::from_rational(*k).mul(&val[t])
                    };
                    acc = acc.add(&term);
                }
                acc
            }
            Node::Mul(c, fs) => {
                let mut acc = T::from_rational(c);
                for (b, k) in fs.iter() {
                    let p = if k.is_one() {
                        val[b].clone()
                    } else {
                        val[b].pow(*k)?
                    };
                    acc = acc.mul(&p);
                }
                acc
            }
            Node::Fun(f, a) => {
                let args: Vec<T> = a.iter().map(|k| val[k].clone()).collect();
                T::func(f, &args)?
            }
        };
        val.insert(x, v);
    }
    Ok(roots.iter().map(|r| val[r].clone()).collect())
}
