//! Lowering: CAS expressions -> one straight-line SSA program over `f64`.
//!
//! The program is built by a value-numbering builder, so every optimisation happens as the
//! program is built and nothing is ever computed twice:
//!
//! - **CSE across all outputs**: the CAS already shares identical subtrees (hash-consing);
//!   the builder memoises each CAS node, and value-numbers every instruction (commutative
//!   operands normalised), so equal instructions built from different nodes are one value.
//!   Products are multiplied in a global order (section constants first, then by how often
//!   the factor occurs in the kernel), so common sub-products are shared prefixes; sums
//!   whose terms share a factor multiply it once (`p^-3 (a + b)`).
//! - **Strength reduction**: integer powers by multiplication chains memoised per base
//!   (`p^2`, `p^3 = p^2 p`), negative powers through one reciprocal per base, `x^(k/2)` as
//!   `sqrt(x)^k` with one `sqrt` per base; only other rational exponents call `powf`.
//! - **Constant folding** in exact rationals; `x + 0`, `x * 1`, `x * 0`, `x * -1`, `--x`
//!   fold; negations move outwards and are absorbed by sums (`a + -b = a - b`).
//! - **Section block**: [`split_section`] moves the values that depend on section
//!   constants only (`E A`, `E Iz`, `G - E`, ...) into a per-section program, computed
//!   once per section; section constants common to a sum stay in its terms
//!   (`Builder::distribute_section`), where they join those products for free.
//! - **Cancellation-free `p^k - 1`**: `k F p^n - k F` with `p = 1 + u1` is lowered in `u1`
//!   (`p^2 - 1 = u1 (u1 + 2)`, `Builder::cancel_one_plus_power`), so the linear limit keeps
//!   full precision.
//! - **Zero pruning** happens before (structurally zero tangent entries have no output);
//!   **dead code elimination** after ([`Program::dce`]).

use crate::Error;
use enbeam_derive::cas::{Expr, Func, Node, Rational, Symbol};
use std::collections::HashMap;

/// Whether sums distribute small inner sums before factoring (see `Builder::distribute`).
const DISTRIBUTE: bool = true;

/// An SSA value: the index of the instruction that defines it.
pub type V = u32;

/// Where an input value comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Input {
    /// Stress jet `q[i]`.
    Q(u8),
    /// Inertia jet displacement `qd[i]`.
    Qd(u8),
    /// Inertia jet velocity `qv[i]`.
    Qv(u8),
    /// Inertia jet acceleration `qa[i]`.
    Qa(u8),
    /// A section constant, by field name of `SectionConstants` (`e`, `g`, `a`, `iy`, `iz`, `rho`).
    Section(&'static str),
    /// A load component `m[i]` (the moment `Mx, My, Mz` of a load kernel).
    Load(u8),
    /// Slot `b[i]` of the per-section constant block ([`split_section`]).
    Block(u16),
}

/// One instruction.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Op {
    /// An input read.
    Input(Input),
    /// An exact constant.
    Const(Rational),
    /// `a + b`.
    Add(V, V),
    /// `a - b`.
    Sub(V, V),
    /// `a * b`.
    Mul(V, V),
    /// `a / b`.
    Div(V, V),
    /// `-a`.
    Neg(V),
    /// `sqrt(a)`.
    Sqrt(V),
    /// `a ^ k` for a rational `k` that is neither an integer nor a half-integer.
    Powf(V, Rational),
    /// A named function.
    Call(Func, Vec<V>),
    /// `k * prod factors` (`k > 0`, factors sorted, repeats allowed): a pending product.
    /// Only exists while building; [`Builder::finish`] expands every product into
    /// multiplications after extracting the sub-products they share.
    Prod(Rational, Vec<V>),
}

/// Operation counts of a program (mirrors the runtime's `OpCounts`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Additions, subtractions, negations.
    pub adds: u32,
    /// Multiplications.
    pub muls: u32,
    /// Divisions (including reciprocals).
    pub divs: u32,
    /// Square roots.
    pub sqrts: u32,
    /// Transcendental calls (sin, cos, atan, atan2, exp, ln, non-half-integer powers).
    pub transcendental: u32,
}

impl Counts {
    /// Arithmetic operations: adds + muls + divs + sqrts.
    pub fn arithmetic(&self) -> u32 {
        self.adds + self.muls + self.divs + self.sqrts
    }
    /// Everything, transcendental calls included.
    pub fn total(&self) -> u32 {
        self.arithmetic() + self.transcendental
    }
    /// Field-wise sum.
    pub fn plus(self, o: Counts) -> Counts {
        Counts {
            adds: self.adds + o.adds,
            muls: self.muls + o.muls,
            divs: self.divs + o.divs,
            sqrts: self.sqrts + o.sqrts,
            transcendental: self.transcendental + o.transcendental,
        }
    }
}

/// One output array of a program.
#[derive(Clone, Debug)]
pub struct OutArray {
    /// The parameter name it is written through (`n`, `t`, `f`, ...).
    pub name: &'static str,
    /// The value of each slot.
    pub values: Vec<V>,
}

/// A straight-line program: instructions in definition order, and its outputs.
#[derive(Clone, Debug, Default)]
pub struct Program {
    /// Instructions; value `v` is defined by `ops[v]`, operands always precede.
    pub ops: Vec<Op>,
    /// Output arrays.
    pub outputs: Vec<OutArray>,
}

/// The operands of an instruction.
pub fn operands_of(op: &Op) -> Vec<V> {
    operands(op)
}

fn operands(op: &Op) -> Vec<V> {
    match op {
        Op::Input(_) | Op::Const(_) => vec![],
        Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) => vec![*a, *b],
        Op::Neg(a) | Op::Sqrt(a) | Op::Powf(a, _) => vec![*a],
        Op::Call(_, xs) | Op::Prod(_, xs) => xs.clone(),
    }
}

impl Program {
    /// Dead code elimination: keep only instructions the outputs need, renumbered in order.
    pub fn dce(&self) -> Program {
        let mut live = vec![false; self.ops.len()];
        for o in &self.outputs {
            for &v in &o.values {
                live[v as usize] = true;
            }
        }
        for v in (0..self.ops.len()).rev() {
            if live[v] {
                for a in operands(&self.ops[v]) {
                    live[a as usize] = true;
                }
            }
        }
        let mut map = vec![u32::MAX; self.ops.len()];
        let mut ops = Vec::new();
        for (v, op) in self.ops.iter().enumerate() {
            if !live[v] {
                continue;
            }
            let m = |x: &V| map[*x as usize];
            let new = match op {
                Op::Input(i) => Op::Input(*i),
                Op::Const(c) => Op::Const(*c),
                Op::Add(a, b) => Op::Add(m(a), m(b)),
                Op::Sub(a, b) => Op::Sub(m(a), m(b)),
                Op::Mul(a, b) => Op::Mul(m(a), m(b)),
                Op::Div(a, b) => Op::Div(m(a), m(b)),
                Op::Neg(a) => Op::Neg(m(a)),
                Op::Sqrt(a) => Op::Sqrt(m(a)),
                Op::Powf(a, k) => Op::Powf(m(a), *k),
                Op::Call(f, xs) => Op::Call(*f, xs.iter().map(m).collect()),
                Op::Prod(k, xs) => {
                    let mut ys: Vec<V> = xs.iter().map(m).collect();
                    ys.sort_unstable();
                    Op::Prod(*k, ys)
                }
            };
            map[v] = ops.len() as u32;
            ops.push(new);
        }
        let outputs = self
            .outputs
            .iter()
            .map(|o| OutArray {
                name: o.name,
                values: o.values.iter().map(|v| map[*v as usize]).collect(),
            })
            .collect();
        Program { ops, outputs }
    }

    /// Operation counts of the instructions.
    pub fn counts(&self) -> Counts {
        let mut c = Counts::default();
        for op in &self.ops {
            match op {
                Op::Input(_) | Op::Const(_) => {}
                Op::Add(..) | Op::Sub(..) | Op::Neg(_) => c.adds += 1,
                Op::Mul(..) => c.muls += 1,
                Op::Div(..) => c.divs += 1,
                Op::Sqrt(_) => c.sqrts += 1,
                Op::Powf(..) => c.transcendental += 1,
                Op::Call(f, _) => {
                    if f.is_transcendental() {
                        c.transcendental += 1
                    } else {
                        c.adds += 1
                    }
                }
                Op::Prod(k, xs) => c.muls += xs.len() as u32 - 1 + u32::from(!k.is_one()),
            }
        }
        c
    }

    /// Evaluate the program (for tests of the lowering itself).
    pub fn eval(&self, input: &dyn Fn(Input) -> f64) -> Vec<Vec<f64>> {
        let mut x = vec![0.0f64; self.ops.len()];
        for (v, op) in self.ops.iter().enumerate() {
            x[v] = match op {
                Op::Input(i) => input(*i),
                Op::Const(c) => c.to_f64(),
                Op::Add(a, b) => x[*a as usize] + x[*b as usize],
                Op::Sub(a, b) => x[*a as usize] - x[*b as usize],
                Op::Mul(a, b) => x[*a as usize] * x[*b as usize],
                Op::Div(a, b) => x[*a as usize] / x[*b as usize],
                Op::Neg(a) => -x[*a as usize],
                Op::Sqrt(a) => x[*a as usize].sqrt(),
                Op::Powf(a, k) => x[*a as usize].powf(k.to_f64()),
                Op::Call(f, xs) => {
                    let a: Vec<f64> = xs.iter().map(|v| x[*v as usize]).collect();
                    f.eval_f64(&a)
                }
                Op::Prod(k, xs) => xs.iter().fold(k.to_f64(), |acc, v| acc * x[*v as usize]),
            };
        }
        self.outputs
            .iter()
            .map(|o| o.values.iter().map(|v| x[*v as usize]).collect())
            .collect()
    }
}

/// How the program reads each symbol.
#[derive(Clone, Debug)]
pub enum Binding {
    /// The symbol is this input.
    Input(Input),
    /// The symbol is `1 + input` (the positive `p = 1 + u1`).
    OnePlus(Input),
}

/// A program under construction (see the module docs).
pub struct Builder {
    ops: Vec<Op>,
    vn: HashMap<Op, V>,
    memo: HashMap<Expr, V>,
    ipow: HashMap<(V, i128), V>,
    sym: HashMap<Symbol, V>,
    /// Whether a value depends on section constants and numbers only.
    constant: Vec<bool>,
    outputs: Vec<OutArray>,
}

fn cerr(e: impl std::fmt::Display) -> Error {
    Error::Cas(e.to_string())
}

impl Builder {
    /// A builder for the given symbol bindings.
    pub fn new(bindings: &[(Symbol, Binding)]) -> Builder {
        let mut b = Builder {
            ops: Vec::new(),
            vn: HashMap::new(),
            memo: HashMap::new(),
            ipow: HashMap::new(),
            sym: HashMap::new(),
            constant: Vec::new(),
            outputs: Vec::new(),
        };
        for (s, bind) in bindings {
            let v = match bind {
                Binding::Input(i) => b.mk(Op::Input(*i)),
                Binding::OnePlus(i) => {
                    let x = b.mk(Op::Input(*i));
                    let one = b.konst(Rational::ONE);
                    b.mk(Op::Add(one, x))
                }
            };
            b.sym.insert(*s, v);
        }
        b
    }

    fn konst(&mut self, r: Rational) -> V {
        self.mk(Op::Const(r))
    }

    fn as_const(&self, v: V) -> Option<Rational> {
        match self.ops[v as usize] {
            Op::Const(r) => Some(r),
            _ => None,
        }
    }

    fn as_neg(&self, v: V) -> Option<V> {
        match self.ops[v as usize] {
            Op::Neg(x) => Some(x),
            _ => None,
        }
    }

    /// Add an instruction, after peephole rewriting, constant folding and value numbering.
    pub fn mk(&mut self, op: Op) -> V {
        let op = match self.rewrite(op) {
            Ok(op) => op,
            Err(v) => return v,
        };
        if let Some(&v) = self.vn.get(&op) {
            return v;
        }
        let constant = match &op {
            Op::Input(Input::Section(_)) | Op::Const(_) => true,
            Op::Input(_) => false,
            o => operands(o).iter().all(|a| self.constant[*a as usize]),
        };
        let v = self.ops.len() as V;
        self.ops.push(op.clone());
        self.constant.push(constant);
        self.vn.insert(op, v);
        v
    }

    /// `v = y + r` for a constant `r`, if `v` is such a sum.
    fn split_const(&self, v: V) -> Option<(V, Rational)> {
        match self.ops[v as usize] {
            Op::Add(x, y) => match (self.as_const(x), self.as_const(y)) {
                (Some(r), None) => Some((y, r)),
                (None, Some(r)) => Some((x, r)),
                _ => None,
            },
            Op::Sub(x, y) => match (self.as_const(x), self.as_const(y)) {
                (None, Some(r)) => r.neg().ok().map(|r| (x, r)),
                _ => None,
            },
            _ => None,
        }
    }

    /// `(y + r) + k = y + (r + k)`: constants reassociate, so `(1 + u1) - 1` is `u1`.
    fn reassociate(&mut self, x: V, k: Rational) -> Option<V> {
        let (y, r) = self.split_const(x)?;
        let s = r.add(k).ok()?;
        if s.is_zero() {
            return Some(y);
        }
        let c = self.konst(s);
        Some(self.mk(Op::Add(y, c)))
    }

    /// Peephole rules: `Err(v)` when the instruction reduces to an existing value.
    fn rewrite(&mut self, op: Op) -> Result<Op, V> {
        let c = |s: &Self, v: V| s.as_const(v);
        if let Op::Add(a, b) = op {
            for (x, y) in [(a, b), (b, a)] {
                if let Some(k) = c(self, y) {
                    if let Some(v) = self.reassociate(x, k) {
                        return Err(v);
                    }
                }
            }
        }
        if let Op::Sub(a, b) = op {
            if let Some(k) = c(self, b).and_then(|k| k.neg().ok()) {
                if let Some(v) = self.reassociate(a, k) {
                    return Err(v);
                }
            }
        }
        match op {
            Op::Add(a, b) => {
                match (c(self, a), c(self, b)) {
                    (Some(x), Some(y)) => {
                        if let Ok(r) = x.add(y) {
                            return Err(self.konst(r));
                        }
                    }
                    (Some(x), _) if x.is_zero() => return Err(b),
                    (_, Some(y)) if y.is_zero() => return Err(a),
                    (Some(x), _) if x.is_negative() => {
                        if let Ok(m) = x.neg() {
                            let k = self.konst(m);
                            return Err(self.mk(Op::Sub(b, k)));
                        }
                    }
                    (_, Some(y)) if y.is_negative() => {
                        if let Ok(m) = y.neg() {
                            let k = self.konst(m);
                            return Err(self.mk(Op::Sub(a, k)));
                        }
                    }
                    _ => {}
                }
                if let Some(x) = self.as_neg(b) {
                    return Err(self.mk(Op::Sub(a, x)));
                }
                if let Some(x) = self.as_neg(a) {
                    return Err(self.mk(Op::Sub(b, x)));
                }
                Ok(Op::Add(a.min(b), a.max(b)))
            }
            Op::Sub(a, b) => {
                if a == b {
                    return Err(self.konst(Rational::ZERO));
                }
                match (c(self, a), c(self, b)) {
                    (Some(x), Some(y)) => {
                        if let Ok(r) = x.sub(y) {
                            return Err(self.konst(r));
                        }
                    }
                    (Some(x), _) if x.is_zero() => return Err(self.mk(Op::Neg(b))),
                    (_, Some(y)) if y.is_zero() => return Err(a),
                    _ => {}
                }
                if let Some(x) = self.as_neg(b) {
                    return Err(self.mk(Op::Add(a, x)));
                }
                if let Some(x) = self.as_neg(a) {
                    let s = self.mk(Op::Add(x, b));
                    return Err(self.mk(Op::Neg(s)));
                }
                Ok(Op::Sub(a, b))
            }
            Op::Mul(a, b) => {
                if matches!(self.ops[a as usize], Op::Prod(..) | Op::Neg(_))
                    || matches!(self.ops[b as usize], Op::Prod(..) | Op::Neg(_))
                {
                    return Err(self.prod_of(Rational::ONE, vec![a, b]));
                }
                match (c(self, a), c(self, b)) {
                    (Some(x), Some(y)) => {
                        if let Ok(r) = x.mul(y) {
                            return Err(self.konst(r));
                        }
                    }
                    (Some(x), _) | (_, Some(x)) if x.is_zero() => {
                        return Err(self.konst(Rational::ZERO))
                    }
                    (Some(x), _) if x.is_one() => return Err(b),
                    (_, Some(y)) if y.is_one() => return Err(a),
                    (Some(x), _) if x.is_negative() => {
                        let k = self.konst(x.neg().map_err(|_| ()).unwrap_or(x));
                        let m = self.mk(Op::Mul(k, b));
                        return Err(self.mk(Op::Neg(m)));
                    }
                    (_, Some(y)) if y.is_negative() => {
                        let k = self.konst(y.neg().map_err(|_| ()).unwrap_or(y));
                        let m = self.mk(Op::Mul(a, k));
                        return Err(self.mk(Op::Neg(m)));
                    }
                    _ => {}
                }
                if let Some(x) = self.as_neg(a) {
                    let m = self.mk(Op::Mul(x, b));
                    return Err(self.mk(Op::Neg(m)));
                }
                if let Some(x) = self.as_neg(b) {
                    let m = self.mk(Op::Mul(a, x));
                    return Err(self.mk(Op::Neg(m)));
                }
                Ok(Op::Mul(a.min(b), a.max(b)))
            }
            Op::Div(a, b) => {
                if let Some(y) = c(self, b) {
                    if let Ok(r) = y.recip() {
                        let k = self.konst(r);
                        return Err(self.mk(Op::Mul(a, k)));
                    }
                }
                Ok(Op::Div(a, b))
            }
            Op::Neg(a) => {
                if let Some(x) = c(self, a) {
                    if let Ok(r) = x.neg() {
                        return Err(self.konst(r));
                    }
                }
                if let Some(x) = self.as_neg(a) {
                    return Err(x);
                }
                Ok(Op::Neg(a))
            }
            Op::Sqrt(a) => {
                if let Some(x) = c(self, a) {
                    if let Some(r) = x.exact_root(2) {
                        return Err(self.konst(r));
                    }
                }
                Ok(Op::Sqrt(a))
            }
            op => Ok(op),
        }
    }

    /// Lower a CAS expression (memoised per node).
    pub fn lower(&mut self, e: Expr) -> Result<V, Error> {
        if let Some(&v) = self.memo.get(&e) {
            return Ok(v);
        }
        let v = match e.node() {
            Node::Num(r) => self.konst(r),
            Node::Error(err) => return Err(cerr(err)),
            Node::Sym(s) => match self.sym.get(&s) {
                Some(&v) => v,
                None => match s.definition() {
                    Some(d) => self.lower(d)?,
                    None => {
                        return Err(Error::Convention(format!(
                            "symbol `{}` is not a kernel input",
                            s.name()
                        )))
                    }
                },
            },
            Node::Add(c, ts) => {
                let mut terms = Vec::with_capacity(ts.len());
                for &(t, k) in ts.iter() {
                    match t.node() {
                        Node::Mul(c1, fs) => terms.push((k.mul(c1).map_err(cerr)?, fs.to_vec())),
                        _ => terms.push((k, vec![(t, Rational::ONE)])),
                    }
                }
                self.sum(c, terms)?
            }
            Node::Mul(c, fs) => match self.distribute_section(c, &fs)? {
                Some(v) => v,
                None => self.product(c, &fs)?,
            },
            Node::Fun(Func::Ds(_), _) => {
                return Err(Error::Convention("formal derivative in a kernel".into()))
            }
            Node::Fun(f, args) => {
                let mut xs = Vec::with_capacity(args.len());
                for &a in args.iter() {
                    xs.push(self.lower(a)?);
                }
                self.mk(Op::Call(f, xs))
            }
        };
        self.memo.insert(e, v);
        Ok(v)
    }

    fn int_pow(&mut self, b: V, n: i128) -> V {
        if n == 1 {
            return b;
        }
        if let Some(&v) = self.ipow.get(&(b, n)) {
            return v;
        }
        let h = self.int_pow(b, n / 2);
        let mut v = self.prod_of(Rational::ONE, vec![h, h]);
        if n % 2 == 1 {
            v = self.prod_of(Rational::ONE, vec![v, b]);
        }
        self.ipow.insert((b, n), v);
        v
    }

    /// Push the primitive factors of `b ^ k` onto `out` (strength reduction): integer powers
    /// as repeated factors (the pair extraction of [`Builder::finish`] turns them into
    /// shared multiplication chains), negative powers through one reciprocal of the base,
    /// half-integer powers through one `sqrt`; other exponents call `powf`.
    fn power_factors(&mut self, b: V, k: Rational, out: &mut Vec<V>) {
        const MAX_REPEAT: i128 = 8;
        if k.is_integer() {
            let n = k.numer();
            let base = if n > 0 {
                b
            } else {
                let one = self.konst(Rational::ONE);
                self.mk(Op::Div(one, b))
            };
            let n = n.abs();
            if n <= MAX_REPEAT {
                out.extend(std::iter::repeat_n(base, n as usize));
            } else {
                let v = self.int_pow(base, n);
                out.push(v);
            }
        } else if k.denom() == 2 {
            let s = self.mk(Op::Sqrt(b));
            self.power_factors(s, Rational::int(k.numer() as i64), out);
        } else {
            out.push(self.mk(Op::Powf(b, k)));
        }
    }

    /// `c * prod factors` as one pending product: nested products and negations are
    /// flattened into it, constants folded into its coefficient.
    pub fn prod_of(&mut self, c: Rational, factors: Vec<V>) -> V {
        let mut coef = c;
        let mut flat = Vec::with_capacity(factors.len());
        let mut stack = factors;
        while let Some(v) = stack.pop() {
            match &self.ops[v as usize] {
                Op::Const(r) => match coef.mul(*r) {
                    Ok(x) => coef = x,
                    Err(_) => flat.push(v),
                },
                Op::Neg(x) => {
                    coef = coef.neg().unwrap_or(coef);
                    stack.push(*x);
                }
                Op::Prod(k, xs) => match coef.mul(*k) {
                    Ok(x) => {
                        coef = x;
                        stack.extend(xs.iter().copied());
                    }
                    Err(_) => flat.push(v),
                },
                _ => flat.push(v),
            }
        }
        if coef.is_zero() {
            return self.konst(Rational::ZERO);
        }
        flat.sort_unstable();
        let negative = coef.is_negative();
        let mag = if negative {
            coef.neg().unwrap_or(coef)
        } else {
            coef
        };
        let v = match flat.len() {
            0 => self.konst(mag),
            1 if mag.is_one() => flat[0],
            _ => self.mk(Op::Prod(mag, flat)),
        };
        if negative {
            self.mk(Op::Neg(v))
        } else {
            v
        }
    }

    /// `c * prod base^k`.
    fn product(&mut self, c: Rational, fs: &[(Expr, Rational)]) -> Result<V, Error> {
        let mut factors = Vec::with_capacity(fs.len());
        for &(base, k) in fs {
            let vb = self.lower(base)?;
            self.power_factors(vb, k, &mut factors);
        }
        Ok(self.prod_of(c, factors))
    }

    /// `c + sum coef_i prod(factors_i)`: common factors of all terms are multiplied once.
    /// Whether `e` is a section constant (a symbol bound to `SectionConstants`).
    fn is_section(&self, e: Expr) -> bool {
        match e.node() {
            Node::Sym(s) => self
                .sym
                .get(&s)
                .is_some_and(|v| matches!(self.ops[*v as usize], Op::Input(Input::Section(_)))),
            _ => false,
        }
    }

    /// `E (A u1 - Iz v2^2 / p^3) -> E A u1 - E Iz v2^2 / p^3`: the section constants of a
    /// product with one sum factor move into the sum when every term of the sum holds a
    /// section constant itself. There they join products of section constants (hoisted
    /// into the section block, free per point) instead of costing a multiplication per
    /// point outside, and the terms' products (`E Iz v2`) are those other outputs share.
    fn distribute_section(
        &mut self,
        c: Rational,
        fs: &[(Expr, Rational)],
    ) -> Result<Option<V>, Error> {
        let sums: Vec<usize> = (0..fs.len())
            .filter(|&i| fs[i].1.is_one() && matches!(fs[i].0.node(), Node::Add(..)))
            .collect();
        let [si] = sums[..] else { return Ok(None) };
        let section: Vec<(Expr, Rational)> = fs
            .iter()
            .filter(|f| self.is_section(f.0) && f.1.is_integer() && !f.1.is_negative())
            .copied()
            .collect();
        if section.is_empty() {
            return Ok(None);
        }
        let Node::Add(c2, ts) = fs[si].0.node() else {
            return Ok(None);
        };
        let has_section = |t: Expr| match t.node() {
            Node::Mul(_, f3) => f3.iter().any(|f| self.is_section(f.0)),
            _ => self.is_section(t),
        };
        if !c2.is_zero() || !ts.iter().all(|(t, _)| has_section(*t)) {
            return Ok(None);
        }
        let mut terms = Vec::with_capacity(ts.len());
        for &(t, k) in ts.iter() {
            let (k3, mut tf) = match t.node() {
                Node::Mul(c3, f3) => (c3, f3.to_vec()),
                _ => (Rational::ONE, vec![(t, Rational::ONE)]),
            };
            tf.extend(section.iter().copied());
            terms.push((k.mul(k3).map_err(cerr)?, tf));
        }
        let inner = self.sum(Rational::ZERO, terms)?;
        let rest: Vec<(Expr, Rational)> = fs
            .iter()
            .enumerate()
            .filter(|(i, f)| *i != si && !section.contains(f))
            .map(|(_, f)| *f)
            .collect();
        let outer = self.product(c, &rest)?;
        Ok(Some(self.prod_of(Rational::ONE, vec![outer, inner])))
    }

    /// `k F p^n - k F` (`F` any factors, possibly none: then `-k` is the sum's constant)
    /// lowered without cancellation. With `p = 1 + u1` rounded in `f64`, `p^2 - 1` loses
    /// the digits of `u1` that `p` dropped (relative error `eps / |u1|`); instead
    /// `p^2 - 1 = u1 (u1 + 2)`, `p^n - 1 = u1 (1 + p + ... + p^(n-1))` (`n > 2`, a sum of
    /// positive terms) and `p^-n - 1 = -(p^n - 1) / p^n` are exact to a few ulps of the result.
    /// `Ok(v)`: the whole sum; `Err((c, terms))`: nothing to cancel, the input back.
    #[allow(clippy::type_complexity)]
    fn cancel_one_plus_power(
        &mut self,
        c: Rational,
        terms: Vec<(Rational, Vec<(Expr, Rational)>)>,
    ) -> Result<Result<V, (Rational, Vec<(Rational, Vec<(Expr, Rational)>)>)>, Error> {
        let mut found = None;
        'outer: for (i, (k, fs)) in terms.iter().enumerate() {
            for (fi, &(b, e)) in fs.iter().enumerate() {
                if !e.is_integer() || e.is_zero() || !self.is_one_plus(b) {
                    continue;
                }
                let rest: Vec<(Expr, Rational)> = fs
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != fi)
                    .map(|(_, f)| *f)
                    .collect();
                let mk = k.neg().map_err(cerr)?;
                let partner = if rest.is_empty() {
                    (c == mk).then_some(None)
                } else {
                    terms
                        .iter()
                        .position(|(k2, f2)| *k2 == mk && *f2 == rest)
                        .map(Some)
                };
                if let Some(j) = partner {
                    found = Some((i, j, b, e.numer(), rest));
                    break 'outer;
                }
            }
        }
        let Some((i, j, pb, n, rest)) = found else {
            return Ok(Err((c, terms)));
        };
        let k = terms[i].0;
        let u1 = self.one_plus_input(pb).expect("checked by is_one_plus");
        let p = self.lower(pb)?;
        let m = n.unsigned_abs();
        // p^m - 1 = u1 * s, s = 1 + p + ... + p^(m-1) (u1 + 2 for m = 2).
        let s = match m {
            1 => None,
            2 => {
                let two = self.konst(Rational::int(2));
                Some(self.mk(Op::Add(u1, two)))
            }
            _ => {
                let one = self.konst(Rational::ONE);
                let mut acc = self.mk(Op::Add(one, p));
                for d in 2..m {
                    let pd = self.int_pow(p, d as i128);
                    acc = self.mk(Op::Add(acc, pd));
                }
                Some(acc)
            }
        };
        let mut factors = vec![u1];
        factors.extend(s);
        let mut coef = k;
        if n < 0 {
            // p^-m - 1 = -(p^m - 1) p^-m.
            coef = coef.neg().map_err(cerr)?;
            self.power_factors(p, Rational::int(n as i64), &mut factors);
        }
        for &(b, e) in &rest {
            let vb = self.lower(b)?;
            self.power_factors(vb, e, &mut factors);
        }
        let v = self.prod_of(coef, factors);
        let (c2, others): (Rational, Vec<_>) = match j {
            None => (
                Rational::ZERO,
                terms
                    .into_iter()
                    .enumerate()
                    .filter(|(x, _)| *x != i)
                    .map(|(_, t)| t)
                    .collect(),
            ),
            Some(j) => (
                c,
                terms
                    .into_iter()
                    .enumerate()
                    .filter(|(x, _)| *x != i && *x != j)
                    .map(|(_, t)| t)
                    .collect(),
            ),
        };
        if others.is_empty() && c2.is_zero() {
            return Ok(Ok(v));
        }
        let r = self.sum(c2, others)?;
        Ok(Ok(self.mk(Op::Add(r, v))))
    }

    /// Whether `e` is a symbol bound to `1 + input` (`p = 1 + u1`).
    fn is_one_plus(&self, e: Expr) -> bool {
        self.one_plus_input(e).is_some()
    }

    /// The input `x` of a symbol bound to `1 + x`.
    fn one_plus_input(&self, e: Expr) -> Option<V> {
        let Node::Sym(s) = e.node() else { return None };
        let v = *self.sym.get(&s)?;
        match self.ops[v as usize] {
            Op::Add(a, b) => match (self.as_const(a), self.as_const(b)) {
                (Some(r), None) if r.is_one() => Some(b),
                (None, Some(r)) if r.is_one() => Some(a),
                _ => None,
            },
            _ => None,
        }
    }

    /// Distribute small inner sums into the term list (`E (a - b) + G c` becomes
    /// `E a - E b + G c`), merge powers of equal bases and collect like terms, so that the
    /// factoring in [`Builder::sum`] sees every term: `G Iy g1 w2 - E Iy g1 w2` becomes
    /// `(G - E) Iy g1 w2`.
    #[allow(clippy::type_complexity)]
    fn distribute(
        &self,
        c: Rational,
        terms: Vec<(Rational, Vec<(Expr, Rational)>)>,
    ) -> Result<(Rational, Vec<(Rational, Vec<(Expr, Rational)>)>), Error> {
        const MAX_TERMS: usize = 12;
        let mut c = c;
        let mut out: Vec<(Rational, Vec<(Expr, Rational)>)> = Vec::new();
        fn push(
            k: Rational,
            mut fs: Vec<(Expr, Rational)>,
            out: &mut Vec<(Rational, Vec<(Expr, Rational)>)>,
            c: &mut Rational,
        ) -> Result<(), Error> {
            fs.sort_by(|a, b| enbeam_derive::cas::simplify::cmp(a.0, b.0));
            let mut merged: Vec<(Expr, Rational)> = Vec::new();
            for (b, e) in fs {
                match merged.last_mut() {
                    Some(last) if last.0 == b => last.1 = last.1.add(e).map_err(cerr)?,
                    _ => merged.push((b, e)),
                }
            }
            merged.retain(|f| !f.1.is_zero());
            if merged.is_empty() {
                *c = c.add(k).map_err(cerr)?;
                return Ok(());
            }
            if let Some(t) = out.iter_mut().find(|t| t.1 == merged) {
                t.0 = t.0.add(k).map_err(cerr)?;
            } else {
                out.push((k, merged));
            }
            Ok(())
        }
        let n_in = terms.len();
        for (k, fs) in terms {
            // Only sums of monomials (products of powers of symbols): distributing sums of
            // shared subexpressions (the exact theory's radicals) would break their sharing.
            let monomial = |t: Expr| match t.node() {
                Node::Sym(_) => true,
                Node::Mul(_, f3) => f3.iter().all(|(x, _)| matches!(x.node(), Node::Sym(_))),
                _ => false,
            };
            // `p - 1` stays whole: it lowers to the input `u1` itself, while distributing it
            // would cost an operation and cancel (`A p - A`).
            let one_plus = |c2: Rational, ts: &[(Expr, Rational)]| {
                !c2.is_zero() && ts.len() == 1 && self.is_one_plus(ts[0].0)
            };
            let sum_at = fs.iter().position(|(b, e)| {
                e.is_one()
                    && matches!(b.node(), Node::Add(c2, ts)
                        if ts.len() <= 4 && ts.iter().all(|(t, _)| monomial(*t))
                            && !one_plus(c2, &ts))
            });
            match sum_at {
                Some(i) if n_in + 4 <= MAX_TERMS => {
                    let Node::Add(c2, ts) = fs[i].0.node() else {
                        unreachable!("matched above")
                    };
                    let rest: Vec<(Expr, Rational)> = fs
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| *j != i)
                        .map(|(_, f)| *f)
                        .collect();
                    if !c2.is_zero() {
                        push(k.mul(c2).map_err(cerr)?, rest.clone(), &mut out, &mut c)?;
                    }
                    for &(t, k2) in ts.iter() {
                        let (k3, mut tf) = match t.node() {
                            Node::Mul(c3, f3) => (c3, f3.to_vec()),
                            _ => (Rational::ONE, vec![(t, Rational::ONE)]),
                        };
                        tf.extend(rest.iter().copied());
                        let kk = k.mul(k2).map_err(cerr)?.mul(k3).map_err(cerr)?;
                        push(kk, tf, &mut out, &mut c)?;
                    }
                }
                _ => push(k, fs, &mut out, &mut c)?,
            }
        }
        out.retain(|t| !t.0.is_zero());
        Ok((c, out))
    }

    fn sum(
        &mut self,
        c: Rational,
        terms: Vec<(Rational, Vec<(Expr, Rational)>)>,
    ) -> Result<V, Error> {
        let (c, terms) = if DISTRIBUTE {
            self.distribute(c, terms)?
        } else {
            (c, terms)
        };
        if terms.is_empty() {
            return Ok(self.konst(c));
        }
        let (c, terms) = match self.cancel_one_plus_power(c, terms)? {
            Ok(v) => return Ok(v),
            Err(ct) => ct,
        };
        if c.is_zero() && terms.len() >= 2 {
            let common: Vec<(Expr, Rational)> = terms[0]
                .1
                .iter()
                .filter_map(|&(b, k)| {
                    if !k.is_integer() {
                        return None;
                    }
                    let mut m = k.numer().abs();
                    for (_, fs) in &terms[1..] {
                        let e = fs.iter().find(|f| f.0 == b)?.1;
                        if !e.is_integer() || (e.numer() > 0) != (k.numer() > 0) {
                            return None;
                        }
                        m = m.min(e.numer().abs());
                    }
                    Some((b, Rational::int((m * k.numer().signum()) as i64)))
                })
                .collect();
            // A common section constant stays in the terms when each of them holds another
            // section constant: there it joins a product of section constants (hoisted into
            // the section block, free per point) instead of costing one multiplication per
            // point outside the sum, and the per-point products `E Iz v2` it forms are those
            // the other outputs need.
            let hoistable = |b: Expr| {
                self.is_section(b)
                    && terms
                        .iter()
                        .all(|(_, fs)| fs.iter().any(|f| f.0 != b && self.is_section(f.0)))
            };
            let common: Vec<(Expr, Rational)> =
                common.into_iter().filter(|f| !hoistable(f.0)).collect();
            // A common rational coefficient (other than +-1) factors out as well.
            let k0 = terms[0].0;
            let common_coef = if terms
                .iter()
                .all(|t| t.0 == k0 || t.0 == k0.neg().unwrap_or(k0))
                && !(k0 == Rational::ONE || k0 == Rational::MINUS_ONE)
            {
                Some(if k0.is_negative() {
                    k0.neg().map_err(cerr)?
                } else {
                    k0
                })
            } else {
                None
            };
            if !common.is_empty() || common_coef.is_some() {
                let kc = common_coef.unwrap_or(Rational::ONE);
                let mut c2 = Rational::ZERO;
                let mut reduced = Vec::new();
                for (k, fs) in terms {
                    let k = k.div(kc).map_err(cerr)?;
                    let mut rest = Vec::new();
                    for (b, e) in fs {
                        let e2 = match common.iter().find(|f| f.0 == b) {
                            Some(&(_, ce)) => e.sub(ce).map_err(cerr)?,
                            None => e,
                        };
                        if !e2.is_zero() {
                            rest.push((b, e2));
                        }
                    }
                    if rest.is_empty() {
                        c2 = c2.add(k).map_err(cerr)?;
                    } else {
                        reduced.push((k, rest));
                    }
                }
                let inner = self.sum(c2, reduced)?;
                let outer = self.product(kc, &common)?;
                return Ok(self.prod_of(Rational::ONE, vec![outer, inner]));
            }
        }
        // Partial factoring: the factor shared by the most terms (at least two, not all)
        // groups them, `f a + f b + c = f (a + b) + c`, and the rest recurses.
        if terms.len() >= 3 {
            let mut best: Option<(usize, Expr, bool)> = None;
            let mut candidates: Vec<(Expr, bool)> = Vec::new();
            for (_, fs) in &terms {
                for &(b, k) in fs {
                    if k.is_integer() && !candidates.contains(&(b, k.is_negative())) {
                        candidates.push((b, k.is_negative()));
                    }
                }
            }
            for (b, neg) in candidates {
                let cnt = terms
                    .iter()
                    .filter(|(_, fs)| {
                        fs.iter()
                            .any(|&(x, k)| x == b && k.is_integer() && k.is_negative() == neg)
                    })
                    .count();
                if cnt >= 2 && cnt < terms.len() {
                    // Per-point factors first: grouping by them leaves sums of section
                    // constants, which cost nothing per point once hoisted.
                    let score = |b: Expr, cnt: usize| (!self.is_section(b), cnt);
                    let better = match best {
                        None => true,
                        Some((bc, bb, _)) => {
                            score(b, cnt) > score(bb, bc)
                                || (score(b, cnt) == score(bb, bc)
                                    && enbeam_derive::cas::simplify::cmp(b, bb)
                                        == std::cmp::Ordering::Less)
                        }
                    };
                    if better {
                        best = Some((cnt, b, neg));
                    }
                }
            }
            if let Some((_, b, neg)) = best {
                let (group, rest): (Vec<_>, Vec<_>) = terms.into_iter().partition(|(_, fs)| {
                    fs.iter()
                        .any(|&(x, k)| x == b && k.is_integer() && k.is_negative() == neg)
                });
                let gv = self.sum(Rational::ZERO, group)?;
                let rv = self.sum(c, rest)?;
                return Ok(self.mk(Op::Add(rv, gv)));
            }
        }
        // Positive terms first, so that negative ones become subtractions.
        let mut order: Vec<usize> = (0..terms.len()).collect();
        order.sort_by_key(|&i| terms[i].0.is_negative());
        let mut acc = if c.is_zero() {
            None
        } else {
            Some(self.konst(c))
        };
        for i in order {
            let (k, fs) = &terms[i];
            let mag = if k.is_negative() {
                k.neg().map_err(cerr)?
            } else {
                *k
            };
            let t = self.product(mag, fs)?;
            acc = Some(match (acc, k.is_negative()) {
                (None, false) => t,
                (None, true) => self.mk(Op::Neg(t)),
                (Some(a), false) => self.mk(Op::Add(a, t)),
                (Some(a), true) => self.mk(Op::Sub(a, t)),
            });
        }
        Ok(acc.unwrap_or_else(|| self.konst(c)))
    }

    /// Lower `exprs` into a new output array called `name`.
    pub fn output(&mut self, name: &'static str, exprs: &[Expr]) -> Result<(), Error> {
        let mut values = Vec::with_capacity(exprs.len());
        for &e in exprs {
            values.push(self.lower(e)?);
        }
        self.outputs.push(OutArray { name, values });
        Ok(())
    }

    /// The finished program: dead code removed, products expanded ([`expand_products`]).
    pub fn finish(self) -> Program {
        let prog = Program {
            ops: self.ops,
            outputs: self.outputs,
        }
        .dce();
        expand_products(&prog).dce()
    }
}

/// The rank of a pair in [`expand_products`] (compared lexicographically, highest first):
/// two section constants, occurring at least twice, two constants of any kind (numbers
/// included), the count, no number in the pair.
type PairScore = (bool, bool, bool, u32, bool);

/// A factor of a pending product during pair extraction: a value, or an extracted pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum Atom {
    /// The sign of a negated output product.
    Minus,
    /// A product's rational coefficient (pairs with the factor it most often meets).
    Coef(Rational),
    Old(V),
    Pair(u32),
}

/// Expand every pending product into multiplications, sharing sub-products.
///
/// Greedy pair extraction over the multisets of all products of the program: repeatedly
/// take the best pair of factors (`PairScore`: a pair of section constants first, even
/// if it occurs once, since [`split_section`] hoists it into the section block so that
/// every product ends up with at most one block value; then pairs occurring in at least
/// two products, most frequent first, a number pairing last on ties, so that `3 x y`
/// reuses `x y`; ties then the smallest pair, so the result is deterministic), compute it
/// once, and replace it in every product that contains it. Powers enter as
/// repeated factors, so `1/p^2`, `1/p^3` and `v2 / p^2` end up as `r2 = r * r`,
/// `r3 = r2 * r`, `v2 * r2` with every piece computed once. A product `-k x` that is an
/// output multiplies by `-k` instead of negating.
pub fn expand_products(prog: &Program) -> Program {
    use std::collections::{BTreeMap, BTreeSet};
    let n = prog.ops.len();
    let mut constant = vec![false; n];
    for (v, op) in prog.ops.iter().enumerate() {
        constant[v] = match op {
            Op::Input(Input::Section(_)) | Op::Const(_) => true,
            Op::Input(_) => false,
            o => operands(o).iter().all(|a| constant[*a as usize]),
        };
    }
    let mut prods: Vec<(usize, Vec<Atom>)> = prog
        .ops
        .iter()
        .enumerate()
        .filter_map(|(v, op)| match op {
            Op::Prod(k, xs) => {
                let mut m: Vec<Atom> = xs.iter().map(|x| Atom::Old(*x)).collect();
                if !k.is_one() {
                    m.push(Atom::Coef(*k));
                }
                m.sort_unstable();
                Some((v, m))
            }
            _ => None,
        })
        .collect();
    // Outputs `-(x y ...)`: the sign joins the multiset, so one negation can be shared by
    // several outputs (`-(E r3)` once) instead of negating each.
    for o in &prog.outputs {
        for &v in &o.values {
            if let Op::Neg(x) = prog.ops[v as usize] {
                if let Op::Prod(k, xs) = &prog.ops[x as usize] {
                    let key = n + x as usize;
                    if !prods.iter().any(|p| p.0 == key) {
                        let mut m: Vec<Atom> = xs.iter().map(|x| Atom::Old(*x)).collect();
                        m.push(if k.is_one() {
                            Atom::Minus
                        } else {
                            Atom::Coef(k.neg().unwrap_or(*k))
                        });
                        m.sort_unstable();
                        prods.push((key, m));
                    }
                }
            }
        }
    }
    let mut pairs: Vec<(Atom, Atom)> = Vec::new();
    let mut pair_const: Vec<bool> = Vec::new();
    let is_const = |a: Atom, pc: &Vec<bool>| match a {
        Atom::Minus | Atom::Coef(_) => true,
        Atom::Old(v) => constant[v as usize],
        Atom::Pair(i) => pc[i as usize],
    };
    loop {
        let mut counts: BTreeMap<(Atom, Atom), u32> = BTreeMap::new();
        for (_, m) in &prods {
            let mut seen = BTreeSet::new();
            for i in 0..m.len() {
                for j in i + 1..m.len() {
                    if seen.insert((m[i], m[j])) {
                        *counts.entry((m[i], m[j])).or_insert(0) += 1;
                    }
                }
            }
        }
        let mut best: Option<((Atom, Atom), PairScore)> = None;
        for (&key, &cnt) in &counts {
            let both_const = is_const(key.0, &pair_const) && is_const(key.1, &pair_const);
            if cnt < 2 && !both_const {
                continue;
            }
            // Pairs of section constants first, whatever their count: they are hoisted
            // into the section block, so every product then holds one block value at most.
            // Products of section constants before numbers join them (`2 E Iz`, not
            // `(2 E) Iz`), so the block holds the section products the others share.
            let number = |a: Atom| matches!(a, Atom::Coef(_) | Atom::Minus);
            let score = (
                both_const && !number(key.0) && !number(key.1),
                cnt >= 2,
                both_const,
                cnt,
                !number(key.0) && !number(key.1),
            );
            if best.is_none_or(|b| score > b.1) {
                best = Some((key, score));
            }
        }
        let Some(((x, y), _)) = best else { break };
        let id = Atom::Pair(pairs.len() as u32);
        pair_const.push(is_const(x, &pair_const) && is_const(y, &pair_const));
        pairs.push((x, y));
        for (_, m) in prods.iter_mut() {
            let Some(ix) = m.iter().position(|a| *a == x) else {
                continue;
            };
            let iy = m.iter().enumerate().position(|(i, a)| *a == y && i != ix);
            if let Some(iy) = iy {
                let (lo, hi) = (ix.min(iy), ix.max(iy));
                m.remove(hi);
                m.remove(lo);
                m.push(id);
                m.sort_unstable();
            }
        }
    }
    let reduced: HashMap<usize, Vec<Atom>> = prods.into_iter().collect();

    // Rebuild.
    let mut ops: Vec<Op> = Vec::new();
    let mut vn: HashMap<Op, V> = HashMap::new();
    let mut push = |op: Op, ops: &mut Vec<Op>| -> V {
        let op = match op {
            Op::Add(a, b) => Op::Add(a.min(b), a.max(b)),
            Op::Mul(a, b) => Op::Mul(a.min(b), a.max(b)),
            o => o,
        };
        if let Some(&v) = vn.get(&op) {
            return v;
        }
        let v = ops.len() as V;
        ops.push(op.clone());
        vn.insert(op, v);
        v
    };
    let mut map = vec![0 as V; n];
    let mut pair_val: Vec<Option<V>> = vec![None; pairs.len()];
    fn atom_val(
        a: Atom,
        map: &[V],
        pairs: &[(Atom, Atom)],
        pair_val: &mut Vec<Option<V>>,
        ops: &mut Vec<Op>,
        push: &mut dyn FnMut(Op, &mut Vec<Op>) -> V,
    ) -> V {
        match a {
            Atom::Minus => unreachable!("the sign is applied, never multiplied"),
            Atom::Coef(k) => push(Op::Const(k), ops),
            Atom::Old(v) => map[v as usize],
            Atom::Pair(i) => {
                if let Some(v) = pair_val[i as usize] {
                    return v;
                }
                let (x, y) = pairs[i as usize];
                let v = if x == Atom::Minus {
                    let vy = atom_val(y, map, pairs, pair_val, ops, push);
                    push(Op::Neg(vy), ops)
                } else {
                    let vx = atom_val(x, map, pairs, pair_val, ops, push);
                    let vy = atom_val(y, map, pairs, pair_val, ops, push);
                    push(Op::Mul(vx, vy), ops)
                };
                pair_val[i as usize] = Some(v);
                v
            }
        }
    }
    for (v, op) in prog.ops.iter().enumerate() {
        let m = |x: &V| map[*x as usize];
        let new = match op {
            Op::Prod(..) => {
                let atoms = &reduced[&v];
                let mut acc = atom_val(atoms[0], &map, &pairs, &mut pair_val, &mut ops, &mut push);
                for &a in &atoms[1..] {
                    let av = atom_val(a, &map, &pairs, &mut pair_val, &mut ops, &mut push);
                    acc = push(Op::Mul(acc, av), &mut ops);
                }
                map[v] = acc;
                continue;
            }
            Op::Input(i) => Op::Input(*i),
            Op::Const(c) => Op::Const(*c),
            Op::Add(a, b) => Op::Add(m(a), m(b)),
            Op::Sub(a, b) => Op::Sub(m(a), m(b)),
            Op::Mul(a, b) => Op::Mul(m(a), m(b)),
            Op::Div(a, b) => Op::Div(m(a), m(b)),
            Op::Neg(a) => Op::Neg(m(a)),
            Op::Sqrt(a) => Op::Sqrt(m(a)),
            Op::Powf(a, k) => Op::Powf(m(a), *k),
            Op::Call(f, xs) => Op::Call(*f, xs.iter().map(m).collect()),
        };
        map[v] = push(new, &mut ops);
    }
    let mut outputs = Vec::new();
    for o in &prog.outputs {
        let mut values = Vec::new();
        for &v in &o.values {
            let mut nv = map[v as usize];
            if let Op::Neg(x) = prog.ops[v as usize] {
                if let Op::Prod(..) = &prog.ops[x as usize] {
                    let atoms = &reduced[&(n + x as usize)];
                    let mut acc: Option<V> = None;
                    let mut minus = false;
                    for &a in atoms {
                        if a == Atom::Minus {
                            minus = true;
                            continue;
                        }
                        let av = atom_val(a, &map, &pairs, &mut pair_val, &mut ops, &mut push);
                        acc = Some(match acc {
                            None => av,
                            Some(y) => push(Op::Mul(y, av), &mut ops),
                        });
                    }
                    let acc = acc.expect("a product has factors");
                    nv = if minus {
                        push(Op::Neg(acc), &mut ops)
                    } else {
                        acc
                    };
                }
            }
            values.push(nv);
        }
        outputs.push(OutArray {
            name: o.name,
            values,
        });
    }
    Program { ops, outputs }
}

/// Whether each value of `prog` depends on section constants and numbers only.
pub fn constant_flags(prog: &Program) -> Vec<bool> {
    let mut constant = vec![false; prog.ops.len()];
    for (v, op) in prog.ops.iter().enumerate() {
        constant[v] = match op {
            Op::Input(Input::Section(_)) | Op::Const(_) => true,
            Op::Input(_) => false,
            o => operands(o).iter().all(|a| constant[*a as usize]),
        };
    }
    constant
}

fn remap(op: &Op, map: &[V]) -> Op {
    let m = |x: &V| map[*x as usize];
    match op {
        Op::Input(i) => Op::Input(*i),
        Op::Const(c) => Op::Const(*c),
        Op::Add(a, b) => {
            let (a, b) = (m(a), m(b));
            Op::Add(a.min(b), a.max(b))
        }
        Op::Sub(a, b) => Op::Sub(m(a), m(b)),
        Op::Mul(a, b) => {
            let (a, b) = (m(a), m(b));
            Op::Mul(a.min(b), a.max(b))
        }
        Op::Div(a, b) => Op::Div(m(a), m(b)),
        Op::Neg(a) => Op::Neg(m(a)),
        Op::Sqrt(a) => Op::Sqrt(m(a)),
        Op::Powf(a, k) => Op::Powf(m(a), *k),
        Op::Call(f, xs) => Op::Call(*f, xs.iter().map(m).collect()),
        Op::Prod(k, xs) => {
            let mut ys: Vec<V> = xs.iter().map(m).collect();
            ys.sort_unstable();
            Op::Prod(*k, ys)
        }
    }
}

/// Hoist the section-constant part of finished programs into one shared section program.
///
/// A value of a program is *constant* when it depends on section constants and numbers
/// only. The constant values that a non-constant instruction or an output reads (the
/// *boundary*: `E A`, `E Iz`, `G - E`, ... and plain section constants read directly) become
/// slots of a block `b`: the returned section program computes them (output `b`, slots in
/// definition order, values shared between the programs by value numbering), and each
/// returned point program reads `Input::Block(slot)` instead and contains no constant
/// instruction other than numbers. Every instruction is kept as it was (same operands,
/// same order of operations), so the point programs fed with the section program's block
/// compute bit for bit what `progs` compute.
pub fn split_section(progs: &[&Program]) -> (Program, Vec<Program>) {
    let mut sec = Program::default();
    let mut vn: HashMap<Op, V> = HashMap::new();
    let mut maps: Vec<(Vec<bool>, Vec<V>)> = Vec::new();
    let mut boundary: Vec<V> = Vec::new();
    for prog in progs {
        let constant = constant_flags(prog);
        let mut map = vec![V::MAX; prog.ops.len()];
        for (v, op) in prog.ops.iter().enumerate() {
            if !constant[v] {
                continue;
            }
            let new = remap(op, &map);
            map[v] = match vn.get(&new) {
                Some(&x) => x,
                None => {
                    let x = sec.ops.len() as V;
                    sec.ops.push(new.clone());
                    vn.insert(new, x);
                    x
                }
            };
        }
        let mut mark = |v: V| {
            if constant[v as usize] && !matches!(prog.ops[v as usize], Op::Const(_)) {
                boundary.push(map[v as usize]);
            }
        };
        for (v, op) in prog.ops.iter().enumerate() {
            if !constant[v] {
                operands(op).into_iter().for_each(&mut mark);
            }
        }
        for o in &prog.outputs {
            o.values.iter().copied().for_each(&mut mark);
        }
        maps.push((constant, map));
    }
    boundary.sort_unstable();
    boundary.dedup();
    let slot: HashMap<V, u16> = boundary
        .iter()
        .enumerate()
        .map(|(i, &v)| (v, i as u16))
        .collect();
    sec.outputs.push(OutArray {
        name: "b",
        values: boundary.clone(),
    });
    let sec = sec.dce();
    let mut points = Vec::with_capacity(progs.len());
    for (prog, (constant, map)) in progs.iter().zip(&maps) {
        let ops = prog
            .ops
            .iter()
            .enumerate()
            .map(|(v, op)| match op {
                Op::Const(c) => Op::Const(*c),
                _ if constant[v] => match slot.get(&map[v]) {
                    Some(&k) => Op::Input(Input::Block(k)),
                    // Read by constant instructions only: dead once those are hoisted.
                    None => Op::Const(Rational::ZERO),
                },
                o => o.clone(),
            })
            .collect();
        points.push(
            Program {
                ops,
                outputs: prog.outputs.clone(),
            }
            .dce(),
        );
    }
    (sec, points)
}

/// Operation count of evaluating each expression on its own as `eval_f64` does (sharing only
/// within one expression, powers by repeated multiplication, one division per negative
/// power): the "before optimisation" figure.
pub fn naive_counts(exprs: &[Expr]) -> Counts {
    let mut c = Counts::default();
    for &e in exprs {
        for x in enbeam_derive::cas::walk::postorder(&[e]) {
            match x.node() {
                Node::Add(k, ts) => {
                    c.adds += ts.len() as u32 - u32::from(k.is_zero());
                    c.muls += ts
                        .iter()
                        .filter(|t| !(t.1.is_one() || t.1 == Rational::MINUS_ONE))
                        .count() as u32;
                }
                Node::Mul(k, fs) => {
                    c.muls += fs.len() as u32 - 1;
                    if !k.is_one() {
                        c.muls += 1;
                    }
                    for (_, p) in fs.iter() {
                        if p.is_integer() {
                            let n = p.numer().unsigned_abs() as u32;
                            c.muls += n - 1;
                            if p.is_negative() {
                                c.divs += 1;
                            }
                        } else if p.denom() == 2 {
                            c.sqrts += 1;
                            let n = p.numer().unsigned_abs() as u32;
                            c.muls += n - 1;
                            if p.is_negative() {
                                c.divs += 1;
                            }
                        } else {
                            c.transcendental += 1;
                        }
                    }
                }
                Node::Fun(f, _) => {
                    if f.is_transcendental() {
                        c.transcendental += 1
                    } else {
                        c.adds += 1
                    }
                }
                _ => {}
            }
        }
    }
    c
}
