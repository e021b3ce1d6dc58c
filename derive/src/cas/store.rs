//! The hash-consed expression store: every [`Expr`] is a `u32` handle into one DAG.
//!
//! Structurally equal expressions are the same handle (the store interns every node), so
//! equality is O(1) and common subexpressions are shared by construction. The store is
//! per thread (`thread_local!`): handles must not cross threads.

use super::func::Func;
use super::number::Rational;
use super::CasError;
use std::cell::RefCell;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hash, Hasher};
use std::rc::Rc;

/// A handle to an interned expression. `Copy`, compared in O(1).
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub struct Expr(pub(crate) u32);

impl Expr {
    /// The number zero (always handle 0).
    pub(crate) const ZERO: Expr = Expr(0);
    /// The number one (always handle 1).
    pub(crate) const ONE: Expr = Expr(1);
}

/// A handle to a symbol of the store's symbol table.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, PartialOrd, Ord)]
pub struct Symbol(pub(crate) u32);

/// One DAG node, in canonical form.
///
/// Operand lists are reference-counted slices (`Rc<[...]>`), so cloning a node out of the
/// store ([`Expr::node`]) costs a reference-count increment, not an allocation.
///
/// - `Add(c, terms)`: `c + sum coef_i * term_i`; terms sorted by structure, distinct,
///   never numbers, sums, or products with a coefficient other than one; coefficients
///   non-zero; at least one term, and not a single term with `c = 0`.
/// - `Mul(c, factors)`: `c * prod base_i ^ exp_i`; bases sorted by structure, distinct,
///   never products (unless the power could not be distributed); exponents non-zero;
///   `c != 0`; not a single factor with `c = 1` and exponent one.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub enum Node {
    /// An exact rational number.
    Num(Rational),
    /// A symbol.
    Sym(Symbol),
    /// A canonical sum.
    Add(Rational, Rc<[(Expr, Rational)]>),
    /// A canonical product of rational powers.
    Mul(Rational, Rc<[(Expr, Rational)]>),
    /// A named function applied to arguments.
    Fun(Func, Rc<[Expr]>),
    /// A sticky error (overflow, division by zero, ...): every operation on it yields it.
    Error(CasError),
}

/// What the store knows about a symbol.
#[derive(Clone, Debug)]
pub struct SymbolInfo {
    /// The symbol's name (as printed and parsed).
    pub name: String,
    /// Declared strictly positive (enables `sqrt(x^2) = x`, `|x| = x`, `atan2(0, x) = 0`).
    pub positive: bool,
    /// Optional definition in terms of other symbols.
    pub definition: Option<Expr>,
    /// Optional partial derivative rules `d self / d sym`. When present they are complete:
    /// symbols not listed give zero. When absent, the definition is differentiated.
    pub derivatives: Option<Vec<(Symbol, Expr)>>,
}

/// A fast, deterministic (seedless) hasher for interning. Iteration order of the maps it
/// serves is never observed, so output never depends on it.
#[derive(Default, Clone, Copy)]
pub struct FxHasher {
    hash: u64,
}

impl Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut buf = [0u8; 8];
            buf[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(buf));
        }
    }
    fn write_u64(&mut self, i: u64) {
        self.hash = (self.hash.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_u32(&mut self, i: u32) {
        self.write_u64(i as u64);
    }
    fn write_u128(&mut self, i: u128) {
        self.write_u64(i as u64);
        self.write_u64((i >> 64) as u64);
    }
    fn write_i128(&mut self, i: i128) {
        self.write_u128(i as u128);
    }
    fn write_u8(&mut self, i: u8) {
        self.write_u64(i as u64);
    }
    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }
    fn finish(&self) -> u64 {
        self.hash
    }
}

/// Hash map with [`FxHasher`].
pub type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

const POSITIVE: u8 = 1;
const NONNEGATIVE: u8 = 2;

/// The node store and symbol table of one thread. Handles `0` and `1` are the numbers
/// zero and one (interned first, so [`Expr::zero`] and [`Expr::one`] need no lookup).
pub struct Store {
    nodes: Vec<Node>,
    flags: Vec<u8>,
    /// Open-addressing (linear probing) interning index, a power of two long: each slot is
    /// `tag << 32 | (handle + 1)` with `tag` the hash's high word, or 0 when empty. A node's
    /// home slot is its tag modulo the length, so growing needs no rehashing. Equality is
    /// checked on the stored node, so equal tags (collisions) just probe on.
    slots: Vec<u64>,
    symbols: Vec<SymbolInfo>,
    symbol_index: HashMap<String, u32>,
    pub(crate) diff_memo: DiffMemo,
    /// Spare operand buffers (cleared), reused by the canonicalisers instead of allocating.
    bufs: Vec<Vec<(Expr, Rational)>>,
}

/// The `diff` memo: for each symbol (by index), a dense table of derivative handles indexed
/// by the handle of the differentiated node (`u32::MAX` = not yet known).
#[derive(Default)]
pub(crate) struct DiffMemo {
    tables: Vec<Vec<u32>>,
}

/// "No derivative memoised" in a [`DiffMemo`] table.
pub(crate) const NO_MEMO: u32 = u32::MAX;

impl DiffMemo {
    /// Forget every memoised derivative.
    pub(crate) fn clear(&mut self) {
        self.tables.clear();
    }

    /// Take the table of `s` out (to be given back with [`DiffMemo::put`]).
    pub(crate) fn take(&mut self, s: Symbol) -> Vec<u32> {
        self.tables
            .get_mut(s.0 as usize)
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// Give back the table of `s`.
    pub(crate) fn put(&mut self, s: Symbol, table: Vec<u32>) {
        let i = s.0 as usize;
        if self.tables.len() <= i {
            self.tables.resize_with(i + 1, Vec::new);
        }
        self.tables[i] = table;
    }
}

const K: u64 = 0x51_7c_c1_b7_27_22_0a_95;

#[inline(always)]
fn mix(h: u64, x: u64) -> u64 {
    (h.rotate_left(5) ^ x).wrapping_mul(K)
}

/// Final avalanche, so that both the low bits (slot) and the high word (tag) are good.
#[inline(always)]
fn finish(mut h: u64) -> u64 {
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    h
}

#[inline]
fn hash_terms(kind: u64, c: Rational, ts: &[(Expr, Rational)]) -> u64 {
    let mut h = mix(mix(kind, c.hash_word()), ts.len() as u64);
    for &(e, k) in ts {
        h = mix(mix(h, e.0 as u64), k.hash_word());
    }
    finish(h)
}

#[inline]
fn hash_fun(f: Func, args: &[Expr]) -> u64 {
    let mut fh = FxHasher::default();
    f.hash(&mut fh);
    let mut h = mix(mix(4, fh.finish()), args.len() as u64);
    for &a in args {
        h = mix(h, a.0 as u64);
    }
    finish(h)
}

fn hash_node(n: &Node) -> u64 {
    match n {
        Node::Num(r) => finish(mix(0, r.hash_word())),
        Node::Sym(s) => finish(mix(1, s.0 as u64)),
        Node::Add(c, ts) => hash_terms(2, *c, ts),
        Node::Mul(c, fs) => hash_terms(3, *c, fs),
        Node::Fun(f, args) => hash_fun(*f, args),
        Node::Error(e) => {
            let mut h = FxHasher::default();
            e.hash(&mut h);
            finish(mix(5, h.finish()))
        }
    }
}

impl Default for Store {
    fn default() -> Store {
        let mut s = Store {
            nodes: Vec::new(),
            flags: Vec::new(),
            slots: vec![0; 1 << 10],
            symbols: Vec::new(),
            symbol_index: HashMap::new(),
            diff_memo: DiffMemo::default(),
            bufs: Vec::new(),
        };
        let zero = s.intern(Node::Num(Rational::ZERO));
        let one = s.intern(Node::Num(Rational::ONE));
        debug_assert_eq!((zero, one), (Expr::ZERO, Expr::ONE));
        s
    }
}

#[cfg(test)]
thread_local! {
    /// Tests: fold every hash into four values, so that the collision path is exercised.
    static FORCE_COLLISIONS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

thread_local! {
    static STORE: RefCell<Store> = RefCell::new(Store::default());
}

/// Run `f` with the thread's store. Never call back into the store from inside `f`.
pub(crate) fn with_store<R>(f: impl FnOnce(&mut Store) -> R) -> R {
    STORE.with(|s| f(&mut s.borrow_mut()))
}

impl Store {
    /// Intern `node` as it is (the caller guarantees canonical form).
    pub(crate) fn intern(&mut self, node: Node) -> Expr {
        let hash = hash_node(&node);
        match self.find(hash, |n| *n == node) {
            Ok(e) => e,
            Err((i, hash)) => self.insert_at(i, hash, node),
        }
    }

    /// Intern the sum `Add(c, ts)` (canonical), allocating its operand list only if new.
    pub(crate) fn intern_add(&mut self, c: Rational, ts: &[(Expr, Rational)]) -> Expr {
        let hash = hash_terms(2, c, ts);
        self.intern_by(
            hash,
            |n| matches!(n, Node::Add(c2, t2) if *c2 == c && **t2 == *ts),
            || Node::Add(c, ts.into()),
        )
    }

    /// Intern the product `Mul(c, fs)` (canonical), allocating its factor list only if new.
    pub(crate) fn intern_mul(&mut self, c: Rational, fs: &[(Expr, Rational)]) -> Expr {
        let hash = hash_terms(3, c, fs);
        self.intern_by(
            hash,
            |n| matches!(n, Node::Mul(c2, f2) if *c2 == c && **f2 == *fs),
            || Node::Mul(c, fs.into()),
        )
    }

    /// Intern the application `Fun(f, args)` (canonical), allocating only if new.
    pub(crate) fn intern_fun(&mut self, f: Func, args: &[Expr]) -> Expr {
        let hash = hash_fun(f, args);
        self.intern_by(
            hash,
            |n| matches!(n, Node::Fun(g, a2) if *g == f && **a2 == *args),
            || Node::Fun(f, args.into()),
        )
    }

    /// The handle of the node with hash `hash` for which `eq` holds, or a new one for the
    /// node `make` builds.
    #[inline]
    fn intern_by(
        &mut self,
        hash: u64,
        eq: impl Fn(&Node) -> bool,
        make: impl FnOnce() -> Node,
    ) -> Expr {
        match self.find(hash, eq) {
            Ok(e) => e,
            Err((i, hash)) => {
                let node = make();
                self.insert_at(i, hash, node)
            }
        }
    }

    /// The handle of the node with hash `hash` for which `eq` holds, or the empty slot
    /// where it goes (and the hash as used by the index).
    #[inline]
    fn find(&mut self, hash: u64, eq: impl Fn(&Node) -> bool) -> Result<Expr, (usize, u64)> {
        #[cfg(test)]
        let hash = if FORCE_COLLISIONS.with(|c| c.get()) {
            hash & (3 << 32)
        } else {
            hash
        };
        // Keep the load factor at most 3/4 (checked before probing: the probe's empty slot
        // is where a new node goes).
        if (self.nodes.len() + 1) * 4 > self.slots.len() * 3 {
            self.grow();
        }
        let mask = self.slots.len() - 1;
        let tag = hash >> 32;
        let mut i = tag as usize & mask;
        loop {
            let slot = self.slots[i];
            if slot == 0 {
                break;
            }
            if slot >> 32 == tag {
                let id = (slot as u32) - 1;
                if eq(&self.nodes[id as usize]) {
                    return Ok(Expr(id));
                }
            }
            i = (i + 1) & mask;
        }
        Err((i, hash))
    }

    /// Store the new `node` with index slot `i` (from [`Store::find`]).
    #[inline]
    fn insert_at(&mut self, i: usize, hash: u64, node: Node) -> Expr {
        let tag = hash >> 32;
        let id = u32::try_from(self.nodes.len())
            .ok()
            .filter(|&id| id < u32::MAX)
            .expect("expression store exceeds u32 handles");
        let flags = compute_flags(&self.flags, &self.symbols, &node);
        self.nodes.push(node);
        self.flags.push(flags);
        self.slots[i] = (tag << 32) | (id as u64 + 1);
        Expr(id)
    }

    /// Double the index.
    #[cold]
    fn grow(&mut self) {
        let len = self.slots.len() * 2;
        let mask = len - 1;
        let mut slots = vec![0u64; len];
        for &slot in self.slots.iter().filter(|&&slot| slot != 0) {
            let mut i = (slot >> 32) as usize & mask;
            while slots[i] != 0 {
                i = (i + 1) & mask;
            }
            slots[i] = slot;
        }
        self.slots = slots;
    }
}

fn compute_flags(flags: &[u8], symbols: &[SymbolInfo], node: &Node) -> u8 {
    let pos = |e: &Expr| flags[e.0 as usize] & POSITIVE != 0;
    let nonneg = |e: &Expr| flags[e.0 as usize] & (POSITIVE | NONNEGATIVE) != 0;
    match node {
        Node::Num(r) if r.is_positive() => POSITIVE,
        Node::Num(r) if r.is_zero() => NONNEGATIVE,
        Node::Sym(s) if symbols[s.0 as usize].positive => POSITIVE,
        Node::Mul(c, fs) => {
            if c.is_positive() && fs.iter().all(|(b, _)| pos(b)) {
                POSITIVE
            } else if !c.is_negative()
                && fs
                    .iter()
                    .all(|(b, e)| nonneg(b) || (e.is_integer() && e.numer() % 2 == 0))
            {
                NONNEGATIVE
            } else {
                0
            }
        }
        Node::Add(c, ts) => {
            let all = ts.iter().all(|(t, k)| k.is_positive() && nonneg(t));
            let any_pos = c.is_positive() || ts.iter().any(|(t, _)| pos(t));
            if all && !c.is_negative() {
                if any_pos {
                    POSITIVE
                } else {
                    NONNEGATIVE
                }
            } else {
                0
            }
        }
        Node::Fun(Func::Exp, _) => POSITIVE,
        Node::Fun(Func::Abs, _) => NONNEGATIVE,
        _ => 0,
    }
}

impl Store {
    /// The node behind a handle.
    pub fn node(&self, e: Expr) -> &Node {
        &self.nodes[e.0 as usize]
    }

    /// Number of interned nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the store is empty.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Symbol information.
    pub fn symbol_info(&self, s: Symbol) -> &SymbolInfo {
        &self.symbols[s.0 as usize]
    }

    /// An empty operand buffer (a recycled one if any).
    #[inline]
    pub(crate) fn buf(&mut self) -> Vec<(Expr, Rational)> {
        self.bufs.pop().unwrap_or_else(|| Vec::with_capacity(8))
    }

    /// Give an operand buffer back for reuse.
    #[inline]
    pub(crate) fn recycle(&mut self, mut v: Vec<(Expr, Rational)>) {
        if self.bufs.len() < 64 && v.capacity() <= 1024 {
            v.clear();
            self.bufs.push(v);
        }
    }

    /// [`Expr::is_positive`] inside a borrow of the store.
    pub(crate) fn is_positive_in(&self, e: Expr) -> bool {
        self.flags[e.0 as usize] & POSITIVE != 0
    }

    /// [`Expr::is_nonnegative`] inside a borrow of the store.
    pub(crate) fn is_nonnegative_in(&self, e: Expr) -> bool {
        self.flags[e.0 as usize] & (POSITIVE | NONNEGATIVE) != 0
    }
}

/// Intern a node as it is (the caller guarantees canonical form).
pub(crate) fn intern(node: Node) -> Expr {
    with_store(|s| s.intern(node))
}

/// A clone of the node behind `e`.
pub fn node(e: Expr) -> Node {
    with_store(|s| s.node(e).clone())
}

/// Number of nodes interned in this thread's store.
pub fn store_len() -> usize {
    with_store(|s| s.len())
}

impl Expr {
    /// The node behind this handle (cloned out of the store).
    pub fn node(self) -> Node {
        node(self)
    }

    /// The raw handle index (for dense side tables; never for ordering output).
    pub fn index(self) -> u32 {
        self.0
    }

    /// Known to be strictly positive under the declared assumptions.
    pub fn is_positive(self) -> bool {
        with_store(|s| s.flags[self.0 as usize] & POSITIVE != 0)
    }

    /// Known to be non-negative under the declared assumptions.
    pub fn is_nonnegative(self) -> bool {
        with_store(|s| s.flags[self.0 as usize] & (POSITIVE | NONNEGATIVE) != 0)
    }
}

impl Symbol {
    /// The symbol named `name`, created (without assumptions) if new.
    pub fn new(name: &str) -> Symbol {
        Self::get_or_create(name, false)
    }

    /// The symbol named `name`, declared strictly positive. Declare before first use:
    /// expressions built earlier keep the forms they were built with.
    pub fn positive(name: &str) -> Symbol {
        Self::get_or_create(name, true)
    }

    fn get_or_create(name: &str, positive: bool) -> Symbol {
        with_store(|s| {
            if let Some(&id) = s.symbol_index.get(name) {
                if positive {
                    s.symbols[id as usize].positive = true;
                }
                return Symbol(id);
            }
            let id = s.symbols.len() as u32;
            s.symbols.push(SymbolInfo {
                name: name.to_string(),
                positive,
                definition: None,
                derivatives: None,
            });
            s.symbol_index.insert(name.to_string(), id);
            Symbol(id)
        })
    }

    /// Look up an existing symbol by name.
    pub fn lookup(name: &str) -> Option<Symbol> {
        with_store(|s| s.symbol_index.get(name).map(|&id| Symbol(id)))
    }

    /// The symbol as an expression.
    pub fn expr(self) -> Expr {
        intern(Node::Sym(self))
    }

    /// The symbol's name.
    pub fn name(self) -> String {
        with_store(|s| s.symbols[self.0 as usize].name.clone())
    }

    /// Whether the symbol was declared positive.
    pub fn is_positive(self) -> bool {
        with_store(|s| s.symbols[self.0 as usize].positive)
    }

    /// Attach a definition (and optionally complete derivative rules) to this symbol, making
    /// it a *defined symbol*: it stays opaque in expressions, differentiates by its rules
    /// (or through its definition), and [`super::subst::unfold`] substitutes it.
    pub fn define(self, definition: Expr, derivatives: Option<Vec<(Symbol, Expr)>>) {
        with_store(|s| {
            let info = &mut s.symbols[self.0 as usize];
            info.definition = Some(definition);
            info.derivatives = derivatives;
            // Derivatives memoised before the definition would be stale.
            s.diff_memo.clear();
        });
    }

    /// The definition, if this is a defined symbol.
    pub fn definition(self) -> Option<Expr> {
        with_store(|s| s.symbols[self.0 as usize].definition)
    }

    /// The derivative rules, if given.
    pub fn derivative_rules(self) -> Option<Vec<(Symbol, Expr)>> {
        with_store(|s| s.symbols[self.0 as usize].derivatives.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_collisions_still_intern_structurally() {
        std::thread::spawn(|| {
            FORCE_COLLISIONS.with(|c| c.set(true));
            let x = Expr::sym("x");
            let y = Expr::sym("y");
            let a = (x + y).powi(2) * x.sin() - y / (x + Expr::one());
            let b = (y + x).powi(2) * x.sin() - y / (Expr::one() + x);
            assert_eq!(a, b);
            assert_ne!(a, a + Expr::one());
            assert_eq!(x - x, Expr::zero());
            assert_eq!(Expr::int(1) + Expr::int(1), Expr::int(2));
            assert_eq!(x * x.recip(), Expr::one());
            let n = store_len();
            let _ = (y + x).powi(2) * x.sin() - y / (Expr::one() + x);
            assert_eq!(store_len(), n, "rebuilding interned nothing new");
        })
        .join()
        .unwrap();
    }
}
