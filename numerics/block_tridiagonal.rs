//! Block-tridiagonal LU (block Thomas algorithm) for the Hermite tangents of the 1D mesh.
//!
//! With Hermite cubics a node holds `2 nf` consecutive global dofs (`nf` fields, two basis
//! functions per node) and an element couples two adjacent nodes, so the global matrix is
//! exactly block tridiagonal with blocks of `B = 2 nf` (8 in 3D, 4 planar). The banded LU
//! ([`crate::banded`]) sees the same matrix as a band of width `kl + ku + 1 = 31` (3D) with
//! fill up to `2 kl + ku + 1` and element-by-element bookkeeping; here every operation is a
//! fixed-size `B x B` product or solve, which the compiler unrolls and vectorises.
//!
//! # Storage: the padded numbering
//!
//! Block row `i` holds the dofs `i B .. (i + 1) B` of the *full* numbering (free and fixed
//! dofs). The caller makes every fixed dof an identity row and column (zero couplings, 1 on
//! the diagonal, zero right-hand side), so every block is full size and the blocks of a
//! block row are contiguous: `[L_i, D_i, U_i]` (sub-diagonal `A(i, i-1)`, diagonal, super-
//! diagonal `A(i, i+1)`), each a row-major `[[f64; B]; B]`; `L_0` and `U_{n-1}` are unused
//! (zero). [`BlockTridiagonalLu::index`] gives the position of an entry in
//! [`BlockTridiagonalLu::values_mut`].
//!
//! # Algorithm
//!
//! Block LU without interchanges across block rows, factorised from both ends towards the
//! middle block row `m = (nb - 1) / 2` (the "twisted" or burn-at-both-ends factorisation of
//! tridiagonal solvers, here by blocks). The top front is the block LU of the leading rows,
//! the bottom front the block UL of the trailing ones, and the middle row takes both Schur
//! complements:
//!
//! ```text
//! top, i < m:     D'_0 = D_0;        D'_i = D_i - L_i W_{i-1};    W_i = D'_i^-1 U_i
//! bottom, j > m:  D'_{nb-1} = D_{nb-1};  D'_j = D_j - U_j V_{j+1};  V_j = D'_j^-1 L_j
//! middle:         D'_m = D_m - L_m W_{m-1} - U_m V_{m+1}
//! ```
//!
//! The two fronts are independent until the middle, and each step of one is a chain of
//! dependent operations (the in-block LU's pivot, then its eliminations, then the triangular
//! solves) that keeps the core waiting on latencies; the kernels run both fronts' steps
//! interleaved (`N = 2` lanes), so that the core overlaps the two chains. Measured (B = 8, in
//! cache, `examples/block_lu_kernel.rs`, same run): factor 340 -> 280 ns per block row, solve
//! 82 -> 56 ns, against the single front from the top.
//!
//! On large meshes ([`BlockTridiagonalLu::factor_loading_parallel`], at least
//! [`PARALLEL_MIN_BLOCKS`] block rows) the two fronts run on two threads instead, each with
//! its part of the caller's loader ([`SplitLoader`]), up to four block rows before the middle;
//! the last steps and the middle row follow on the calling thread; the solve's sweeps too.
//! Each block row's operations are the same in either order, so the factors and solutions
//! are the same bit for bit (`tests/it/block_tridiagonal.rs`).
//!
//! Each `D'_i` is factorised in place by LU with partial pivoting inside the block (LAPACK
//! `dgetf2`), `W_i` overwrites `U_i` and `V_j` overwrites `L_j` (`B` right-hand sides,
//! row-oriented so that each step is a `B`-long axpy). Solve, from both ends: forward `z_i =
//! D'_i^-1 (b_i - L_i z_{i-1})` (top), `y_j = D'_j^-1 (b_j - U_j y_{j+1})` (bottom), `x_m =
//! D'_m^-1 (b_m - L_m z_{m-1} - U_m y_{m+1})`, then outwards `x_i = z_i - W_i x_{i+1}` and
//! `x_j = y_j - V_j x_{j-1}`. Cost per block row: `2 B^3` (product) `+ 2 B^3` (`W_i`)
//! `+ 2 B^3 / 3` (LU) flops, 2.4 kflop for `B = 8`; 3 `B^2` storage per block row and no fill (the banded LU stores
//! `2 kl + ku + 1 = 46` values per row in 3D, 5.75 `B^2` per block row). Everything is
//! allocated at construction: [`BlockTridiagonalLu::factor`] and
//! [`BlockTridiagonalLu::solve`] allocate nothing.
//!
//! # Fused forward sweep
//!
//! [`BlockTridiagonalLu::factor_solve`] (what a Newton iteration calls: factorise, then
//! solve once) runs, on the two-thread path, each block row's forward step right after its
//! elimination, while `L_i` (or `U_j`) and `D'_i` are in cache, so that only the outward
//! sweep reads the storage again (`W_i`, `V_j`: a third of it). Measured
//! (`examples/linear_solve.rs`, session 7, alternating with the separate solve): 10^4 3D
//! elements 3.7-4.0 -> 3.2-3.9 ms, planar 1.58-1.61 -> 1.34-1.37 ms. On one thread fusing
//! was slower (10^4 3D 5.1-5.3 -> 5.4-5.7 ms, planar 1.3-1.4 -> 1.65 ms; in cache, 21 block
//! rows, 7.9-8.4 -> 8.7-9.2 us): the forward step's dependent chain then sits between the
//! eliminations, where the separate sweeps interleave the two fronts' chains; so one thread
//! factorises and solves separately.
//!
//! # Stability guard
//!
//! Without interchanges across block rows the factorisation is stable for block diagonally
//! dominant and symmetric positive definite matrices (Higham, *Accuracy and Stability of
//! Numerical Algorithms*, 2nd ed., Sec. 13.3: `|A - L~ U~| <= c_B u (|A| + |L~| |U~|)`), i.e.
//! for the tangents of stable equilibria, but it can break down or lose accuracy for
//! indefinite ones (stability analyses past a critical point), where a leading principal
//! block `D'_i` (of the leading or the trailing rows) can be singular or nearly so while the
//! whole matrix is regular. Two checks,
//! both cheap (in-cache, per block row):
//!
//! - a pivot of an in-block LU that is zero or not finite ([`Breakdown::Pivot`]);
//! - pivot growth ([`Breakdown::Growth`]): `rho = max_k f_k / max_k a_k` over the block
//!   rows `k` factorised so far, with `a_k` the largest `|a_rr|` of the diagonal block `D_k`
//!   and `f_k` the largest column sum of `|[D'_k; W_k]|` (`V_k` on
//!   the bottom front, `D'_m` alone in the middle; the factors of `D'_k` packed as LAPACK
//!   stores them, so the unit-lower multipliers, at most 1 each by partial pivoting, count
//!   too), above [`GROWTH_LIMIT`], or not a number (a NaN or an infinity in a factor makes the
//!   sums non-finite).
//!
//! Until session 8 `a_k` was the largest column sum of `|[L_k; D_k; U_k]|` (the three blocks
//! of block row `k` stacked). That sum is never below `|a_rr|`, so the present `rho` is never
//! below that one: the guard trips no later than before, earlier only where the diagonal is
//! small against the couplings (for the equilibrated tangents `|a_rr| = 1`, so `rho` is `max f_k`
//! now, the old value times the old `max a_k`; of the 50 random unsymmetric, not dominant
//! test matrices with B = 8 of `tests/it/block_tridiagonal.rs` one now breaks down, at growth
//! 1.04e4, none before). Measured (B = 8, in
//! cache, 21 block rows, concurrent runs on the two cores, AMD EPYC): 286-293 -> 268-277 ns a
//! block row (the whole growth check, both sides, had cost 284 -> 241 ns).
//!
//! The bound: the backward error of the block LU is of order `B u rho` against `u` times a
//! small constant for the banded LU with partial pivoting (the same order for `rho = O(1)`),
//! so `rho <= 1e4` keeps it below `1e4 * 8 * 1.1e-16 = 9e-12` relative, three to four orders
//! above the measured growth of the equilibrated tangents of stable states (1.5 to 10.5 for
//! 1 to 1000 elements, 3D and planar, three kinds of supports, see
//! `tests/it/block_tridiagonal.rs`; 1.0 to 3.0 with the column sums of `A` before session 8) and still far below what Newton's method needs of a step. On
//! a breakdown the caller (`SparseSystem` of crate `enbeam`) factorises the same matrix with
//! the banded LU with partial pivoting (today's path, same answer); the storage then holds a
//! partial factorisation and must be loaded again (all of it, fixed dofs included).
//!
//! # Kernels
//!
//! The `B x B` kernels are generic `#[inline(always)]` functions instantiated twice: once in
//! a `#[target_feature(enable = "avx2")]` copy of the factor and solve loops, selected at run
//! time with `is_x86_feature_detected!("avx2")`, and once in the portable copy (SSE2 on
//! x86-64, whatever the target offers elsewhere). `fma` is deliberately *not* enabled, and
//! Rust never contracts `a * b + c` into a fused multiply-add by itself: the vectorised code
//! performs the same IEEE multiply and the same add per element, in the same order, as the
//! portable one, so the factors and solutions are bit-identical on every x86-64 machine with
//! or without AVX2 (`tests/it/block_tridiagonal.rs` checks it). Tried (session 5): fused
//! multiply-subtracts in the factorisation's AVX2 copy, 227 -> 201 ns per block row in cache
//! (slower in the solves' dependent chains, 57 -> 63 ns); dropped, because at 10^4 3D
//! elements, where Newton's last iterations run at the LU's round-off floor, the changed
//! round-off took the step from 6 to 8 iterations (`tests/it/newton_floor.rs`). Vectorisation is across the
//! columns of a block row (axpy form); no reduction is reordered. The triangular loops are
//! written with fixed bounds and the triangle as a condition, and their outer loops (the
//! in-block LU's steps, the rows of `W = D^-1 U`) are spelled out step by step with literal
//! indices (`unrolled_steps!`, session 8), so that every condition is a constant: in cache
//! (B = 8, 21 block rows, callgrind) 2638 -> 2021 instructions per block row of the paired
//! factorisation, 3835 -> 3181 for the middle row; time: `SparseSystem::solve` at 20
//! elements 3-6 % less (minimum over batches, AMD EPYC), at 10^4 the same within the noise:
//! the kernels are bound by their dependency chains more than by instruction throughput. And
//! the in-block rank-1 update runs over the whole row with the pivot row's leading entries
//! zeroed (`x - l 0 = x`, the same values). Measured (B = 8, in cache, same run, with the single
//! front from the top that preceded the twisted order): factor 300 ns per block row with AVX2
//! against 345 ns portable, solve 82 against 84 ns; so the AVX2 copy is kept. On that single front
//! an AVX-512 copy (each 8-wide row one register) gave nothing (the kernels are latency-
//! bound), and a tree-shaped pivot search with the reciprocals of all candidates computed
//! alongside was slower (340 -> 490 ns); both were dropped. [`force_portable_kernels`]
//! selects the portable copy (benchmarks).
//!
//! [`BlockTridiagonalLu::factor_loading`] lets the caller load each block column just before
//! the first elimination that needs it (the storage, and through [`BlockLoader::prefetch`] the
//! caller's source, are prefetched a few block rows ahead of each front), so the matrix is
//! read from the caller's format once and the blocks are factorised while in cache.
//!
//! # Why our own
//!
//! Checked (2026-12), as for [`crate::banded`] ("Why our own"): faer 0.24 has dense and general
//! sparse LU but no banded or block-tridiagonal factorisation; nalgebra has dense LU of
//! fixed-size matrices (usable for the blocks, but its `SMatrix` LU allocates nothing and
//! pivots the same way as the 40 lines below, and it is not a dependency of the runtime);
//! the `lapack` crate needs a system LAPACK (`dgbtrf` is banded, LAPACK has no
//! block-tridiagonal LU either); the machine's package lists (`/work/.library/env/packages/`)
//! hold no crate with a block-tridiagonal solver. The algorithm is short, so it lives here.

use std::fmt;

/// Pivot growth above which [`BlockTridiagonalLu::factor`] reports [`Breakdown::Growth`]
/// (the module doc, "Stability guard", justifies the value).
pub const GROWTH_LIMIT: f64 = 1e4;

/// A `B x B` block, row-major: `blk[r][c]`.
pub type Block<const B: usize> = [[f64; B]; B];

/// The three blocks of block column `bj` that a [`BlockLoader`] writes: `[U_{bj-1}, D_bj,
/// L_{bj+1}]` (block rows `bj - 1`, `bj`, `bj + 1`; `None` outside the matrix).
pub type BlockColumn<'a, const B: usize> = [Option<&'a mut Block<B>>; 3];

/// What [`BlockTridiagonalLu::factor_loading`] calls to load each block column. A
/// type of the caller's whose `load` is `#[inline(always)]` is compiled into the kernels'
/// AVX2 copy (a closure also works, through the blanket implementation, but stays a call).
pub trait BlockLoader<const B: usize> {
    /// Loads block column `bj` into its three blocks ([`BlockColumn`]; they hold what was
    /// stored there, the factors of the previous factorisation included).
    fn load(&mut self, bj: usize, column: BlockColumn<'_, B>);

    /// A hint that block column `bj` will be loaded soon (e.g. prefetch its source); the
    /// default does nothing.
    #[inline(always)]
    fn prefetch(&self, _bj: usize) {}

    /// Scales the right-hand side `b` of block row `bi` in place just before the forward
    /// step of [`BlockTridiagonalLu::factor_solve`] reads it (called after block column `bi`
    /// is loaded, e.g. to apply an equilibration computed while loading); the default does
    /// nothing.
    #[inline(always)]
    fn scale_rhs(&self, _bi: usize, _b: &mut [f64; B]) {}
}

impl<const B: usize, F: FnMut(usize, BlockColumn<'_, B>)> BlockLoader<B> for F {
    #[inline(always)]
    fn load(&mut self, bj: usize, column: BlockColumn<'_, B>) {
        self(bj, column)
    }
}

/// A [`BlockLoader`] that [`BlockTridiagonalLu::factor_loading_parallel`] can split into two,
/// one per front, each running on its own thread.
pub trait SplitLoader<const B: usize>: BlockLoader<B> {
    /// The loader of one front.
    type Part<'a>: BlockLoader<B> + Send
    where
        Self: 'a;

    /// Two loaders over disjoint state: the first is called only for block columns below
    /// `mid - 1` (which read the caller's per-column data, such as scale factors, of block
    /// columns below `mid`), the second only for those above `mid + 1` (data above `mid`);
    /// block columns `mid - 1 ..= mid + 1` are loaded through `self` after both are dropped.
    fn split(&mut self, mid: usize) -> (Self::Part<'_>, Self::Part<'_>);
}

/// Why the block LU without interchanges across block rows stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Breakdown {
    /// Every pivot candidate of a column of an in-block LU was zero, or the pivot is not
    /// finite.
    Pivot {
        /// Row (and column) of the padded numbering of the elimination step.
        index: usize,
        /// The pivot found (0, infinite or NaN).
        value: f64,
    },
    /// The pivot growth exceeded [`GROWTH_LIMIT`] (or is not a number) at a block row.
    Growth {
        /// The block row.
        block: usize,
        /// The growth measured there.
        growth: f64,
    },
}

impl fmt::Display for Breakdown {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Breakdown::Pivot { index, value } => {
                write!(f, "pivot {value} at row {index} of the block-tridiagonal LU")
            }
            Breakdown::Growth { block, growth } => write!(
                f,
                "pivot growth {growth:e} at block row {block} of the block-tridiagonal LU (limit {GROWTH_LIMIT:e})"
            ),
        }
    }
}

impl std::error::Error for Breakdown {}

thread_local! {
    static PORTABLE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    static SERIAL: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Block rows from which [`BlockTridiagonalLu::factor_loading_parallel`] and
/// [`BlockTridiagonalLu::solve`] run the two fronts on two threads (below, starting a thread
/// costs more than it saves).
pub const PARALLEL_MIN_BLOCKS: usize = 1024;

/// Makes [`BlockTridiagonalLu::factor_loading_parallel`] and [`BlockTridiagonalLu::solve`] on
/// the calling thread run serially (`true`) whatever the size; returns the previous setting.
/// Same factors and solutions either way; for benchmarks and tests.
pub fn force_serial_factorization(on: bool) -> bool {
    SERIAL.with(|f| f.replace(on))
}

/// Makes [`BlockTridiagonalLu::factor`] and [`BlockTridiagonalLu::solve`] on the calling
/// thread use the portable kernels (`true`) instead of the AVX2 copy where the CPU has AVX2
/// (`false`, the default); returns the previous setting. The answers are bit-identical
/// either way (module doc, "Kernels"); for benchmarks.
pub fn force_portable_kernels(on: bool) -> bool {
    PORTABLE.with(|f| f.replace(on))
}

/// Whether the AVX2 copy of the kernels runs on this thread.
fn use_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !PORTABLE.with(|f| f.get()) && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// A block-tridiagonal matrix with `B x B` blocks and its block LU, in place.
#[derive(Clone, Debug)]
pub struct BlockTridiagonalLu<const B: usize> {
    nb: usize,
    /// `[L_i, D_i, U_i]` for every block row `i`, `3 nb` blocks.
    blocks: Vec<Block<B>>,
    /// Row interchanged with row `k` at step `k` of the LU of `D'_i`.
    piv: Vec<[u8; B]>,
    growth: f64,
    factored: bool,
}

impl<const B: usize> BlockTridiagonalLu<B> {
    /// A zero matrix of `n_blocks` block rows (order `n_blocks * B`).
    ///
    /// # Panics
    ///
    /// If `B` is 0 or above 255 (pivot indices are stored as bytes).
    pub fn new(n_blocks: usize) -> BlockTridiagonalLu<B> {
        assert!(B > 0 && B <= 255, "block size {B}");
        BlockTridiagonalLu {
            nb: n_blocks,
            blocks: vec![[[0.0; B]; B]; 3 * n_blocks],
            piv: vec![[0; B]; n_blocks],
            growth: 0.0,
            factored: false,
        }
    }

    /// Number of block rows.
    pub fn n_blocks(&self) -> usize {
        self.nb
    }

    /// Order of the matrix, `n_blocks * B`.
    pub fn order(&self) -> usize {
        self.nb * B
    }

    /// Position of `A(row, col)` in [`BlockTridiagonalLu::values_mut`], `None` outside the
    /// block-tridiagonal pattern (or the matrix).
    #[inline]
    pub fn index(&self, row: usize, col: usize) -> Option<usize> {
        if row / B >= self.nb || col / B >= self.nb {
            return None;
        }
        Self::position(row, col)
    }

    /// [`BlockTridiagonalLu::index`] without the check against the order: `None` only if the
    /// block column is not within one of the block row (for loops that know their indices are
    /// in the matrix; a position past the end fails the slice's bounds check).
    #[inline(always)]
    pub fn position(row: usize, col: usize) -> Option<usize> {
        let (bi, bj) = (row / B, col / B);
        if bj + 1 < bi || bj > bi + 1 {
            return None;
        }
        Some(((2 * bi + bj + 1) * B + row % B) * B + col % B)
    }

    /// `(row, col)` of the stored value at `position` (the inverse of
    /// [`BlockTridiagonalLu::index`]; `None` for the unused `L_0`, `U_{n-1}` and past the end).
    pub fn entry_of(&self, position: usize) -> Option<(usize, usize)> {
        let blk = position / (B * B);
        let (i, slot) = (blk / 3, blk % 3);
        let (r, c) = ((position / B) % B, position % B);
        if i >= self.nb || (slot == 0 && i == 0) || (slot == 2 && i + 1 == self.nb) {
            return None;
        }
        Some((i * B + r, (i + slot - 1) * B + c))
    }

    /// All stored values, block row by block row `[L_i, D_i, U_i]`, each block row-major
    /// (`3 n_blocks B^2` values). Writing them loads a new matrix (the previous factorisation
    /// is discarded).
    pub fn values_mut(&mut self) -> &mut [f64] {
        self.factored = false;
        self.blocks.as_flattened_mut().as_flattened_mut()
    }

    /// Sets every stored value to zero.
    pub fn clear(&mut self) {
        self.values_mut().iter_mut().for_each(|x| *x = 0.0);
    }

    /// Sets `A(row, col) = v`.
    ///
    /// # Panics
    ///
    /// If `(row, col)` is outside the block-tridiagonal pattern.
    pub fn set(&mut self, row: usize, col: usize, v: f64) {
        let k = self
            .index(row, col)
            .unwrap_or_else(|| panic!("({row}, {col}) outside the block-tridiagonal pattern"));
        self.values_mut()[k] = v;
    }

    /// The pivot growth of the last factorisation (module doc, "Stability guard"), up to
    /// the block row where it stopped.
    pub fn growth(&self) -> f64 {
        self.growth
    }

    /// Factorises the loaded matrix in place (no allocation).
    ///
    /// # Errors
    ///
    /// [`Breakdown`] if a pivot of an in-block LU is zero or not finite, or the pivot growth
    /// exceeds [`GROWTH_LIMIT`]; the storage then holds a partial factorisation (load the
    /// whole matrix again before retrying).
    pub fn factor(&mut self) -> Result<(), Breakdown> {
        self.factor_loading(&mut |_: usize, _: BlockColumn<'_, B>| {})
    }

    /// [`BlockTridiagonalLu::factor`] that calls `load.load(bj, column)` once for every block
    /// column `bj`, with `column` its three blocks ([`BlockColumn`]), just before the first
    /// elimination that needs it. The columns come in two streams,
    /// `0, 1, ...` and `nb - 1, nb - 2, ...`, interleaved as the two fronts of the
    /// factorisation advance (module doc, "Algorithm"). Loading while the blocks are in
    /// cache saves a pass over the storage.
    pub fn factor_loading(&mut self, load: &mut impl BlockLoader<B>) -> Result<(), Breakdown> {
        self.factored = false;
        let r = self.factor_dispatch(load);
        self.factored = r.is_ok();
        r
    }

    /// The serial factorisation, AVX2 or portable kernels.
    fn factor_dispatch(&mut self, load: &mut impl BlockLoader<B>) -> Result<(), Breakdown> {
        #[cfg(target_arch = "x86_64")]
        if use_avx2() {
            // SAFETY: the CPU has AVX2 (checked at run time just above).
            return unsafe { self.factor_avx2(load) };
        }
        self.factor_portable(load)
    }

    /// [`BlockTridiagonalLu::factor_loading`] with the two fronts on two threads where the
    /// matrix has at least [`PARALLEL_MIN_BLOCKS`] block rows (and [`force_serial_factorization`]
    /// is off on the calling thread), serially otherwise. The fronts run to four block rows
    /// before the middle on their threads, each with its part of the loader
    /// ([`SplitLoader::split`]); the last steps and the middle row follow on the calling
    /// thread. Same factors, bit for bit, as the serial order (the same operations per block
    /// row; module doc, "Kernels"); the growth guard checks each front against its own rows.
    pub fn factor_loading_parallel<S: SplitLoader<B>>(
        &mut self,
        load: &mut S,
    ) -> Result<(), Breakdown> {
        if self.nb < PARALLEL_MIN_BLOCKS || SERIAL.with(|f| f.get()) {
            return self.factor_loading(load);
        }
        self.factored = false;
        let r = self.factor_threads(load, None);
        self.factored = r.is_ok();
        r
    }

    /// [`BlockTridiagonalLu::factor_loading_parallel`] that also solves `A x = b` in place
    /// (padded numbering, length [`BlockTridiagonalLu::order`]). Where the fronts run on two
    /// threads ([`BlockTridiagonalLu::factor_loading_parallel`]), each block row's forward
    /// step (module doc, "Algorithm": `z_i`, `y_j`, then `x_m` in the middle) runs right
    /// after its elimination, while its blocks are in cache, on its right-hand side as
    /// [`BlockLoader::scale_rhs`] leaves it, and the outward sweep follows on two threads;
    /// on one thread it factorises, scales the right-hand side and solves separately (fused
    /// on one thread was slower, measured: module doc, "Fused forward sweep"). The same
    /// operations per block row as `factor_loading_parallel` then `solve`, so the same factors
    /// and solution bit for bit (`tests/it/block_tridiagonal.rs`); what it saves is the
    /// separate forward sweep's pass over `L_i` and `D'_i` (two thirds of the storage, which
    /// on a large mesh come from memory again). The factors stay for later
    /// [`BlockTridiagonalLu::solve`]s. On an error `b` holds a partial result.
    ///
    /// # Panics
    ///
    /// If `b` has the wrong length.
    pub fn factor_solve<S: SplitLoader<B>>(
        &mut self,
        load: &mut S,
        b: &mut [f64],
    ) -> Result<(), Breakdown> {
        assert_eq!(b.len(), self.order(), "right-hand side length");
        self.factored = false;
        if self.nb < PARALLEL_MIN_BLOCKS || SERIAL.with(|f| f.get()) {
            // One thread: factor, then the separate solve, whose sweeps interleave the two
            // fronts' dependent chains.
            let r = self.factor_dispatch(load);
            self.factored = r.is_ok();
            r?;
            for (i, row) in b.chunks_exact_mut(B).enumerate() {
                let mut y: [f64; B] = std::array::from_fn(|k| row[k]);
                load.scale_rhs(i, &mut y);
                row.copy_from_slice(&y);
            }
            self.solve(b);
            return Ok(());
        }
        let r = self.factor_threads(load, Some(&mut *b));
        self.factored = r.is_ok();
        r?;
        self.backward_threads(b);
        Ok(())
    }

    /// Solves `A x = b` in place with the last factorisation (padded numbering, length
    /// [`BlockTridiagonalLu::order`]; no allocation).
    ///
    /// # Panics
    ///
    /// If the matrix was not (successfully) factorised since it was last loaded, or `b` has
    /// the wrong length.
    pub fn solve(&self, b: &mut [f64]) {
        assert!(
            self.factored,
            "BlockTridiagonalLu::solve before a successful factor"
        );
        assert_eq!(b.len(), self.order(), "right-hand side length");
        if self.nb >= PARALLEL_MIN_BLOCKS && !SERIAL.with(|f| f.get()) {
            self.solve_threads(b);
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if use_avx2() {
            // SAFETY: the CPU has AVX2 (checked at run time just above).
            unsafe { self.solve_avx2(b) };
            return;
        }
        self.solve_portable(b);
    }

    /// [`BlockTridiagonalLu::solve`] with the two fronts on two threads (at least
    /// [`PARALLEL_MIN_BLOCKS`] block rows): the bottom front's sweeps on a spawned thread,
    /// the top front's and the middle row here; the two meet through `y_{mid+1}` (bottom to
    /// top) and `x_mid` (top to bottom). The same operations per block row as the serial
    /// sweeps, so the same bits. Memory-bound (the sweeps read the whole storage), so the
    /// portable kernels serve (the AVX2 copy gains 2 % in cache, module doc "Kernels").
    fn solve_threads(&self, b: &mut [f64]) {
        let nb = self.nb;
        let mid = (nb - 1) / 2;
        let blk = &self.blocks;
        let piv = &self.piv;
        let get = |b: &[f64], i: usize| -> [f64; B] { std::array::from_fn(|k| b[i * B + k]) };
        let (b_top, rest) = b.split_at_mut(mid * B);
        let (b_mid, b_bot) = rest.split_at_mut(B);
        let first = mid + 1;
        std::thread::scope(|sc| {
            let (to_top, from_bottom) = std::sync::mpsc::channel::<[f64; B]>();
            let (to_bottom, from_top) = std::sync::mpsc::channel::<[f64; B]>();
            sc.spawn(move || {
                // Forward: y_j = D''_j^-1 (b_j - U_j y_{j+1}), j = nb - 1 down to mid + 1.
                let mut yb = [0.0; B];
                for j in (first..nb).rev() {
                    // The sweep reads U_j and D''_j.
                    if let Some(r) = j.checked_sub(SOLVE_PREFETCH_AHEAD) {
                        prefetch_block(blk.get(3 * r + 1));
                        prefetch_block(blk.get(3 * r + 2));
                    }
                    let mut y = get(b_bot, j - first);
                    if j + 1 < nb {
                        mat_vec_sub(&mut y, &blk[3 * j + 2], &yb);
                    }
                    lu_solve_vec(&blk[3 * j + 1], &piv[j], &mut y);
                    b_bot[(j - first) * B..(j - first + 1) * B].copy_from_slice(&y);
                    yb = y;
                }
                if to_top.send(yb).is_err() {
                    return; // the top front panicked: the scope propagates it
                }
                let Ok(mut xb) = from_top.recv() else {
                    return; // the top front panicked: the scope propagates it
                };
                // Backward: x_j = y_j - V_j x_{j-1}, j = mid + 1 up to nb - 1.
                for j in first..nb {
                    prefetch_block(blk.get(3 * (j + SOLVE_PREFETCH_AHEAD)));
                    let mut y = get(b_bot, j - first);
                    mat_vec_sub(&mut y, &blk[3 * j], &xb);
                    b_bot[(j - first) * B..(j - first + 1) * B].copy_from_slice(&y);
                    xb = y;
                }
            });
            // Forward: z_t = D'_t^-1 (b_t - L_t z_{t-1}), t = 0 up to mid - 1.
            let mut zt = [0.0; B];
            for t in 0..mid {
                // The sweep reads L_t and D'_t.
                prefetch_block(blk.get(3 * (t + SOLVE_PREFETCH_AHEAD)));
                prefetch_block(blk.get(3 * (t + SOLVE_PREFETCH_AHEAD) + 1));
                let mut y = get(b_top, t);
                if t > 0 {
                    mat_vec_sub(&mut y, &blk[3 * t], &zt);
                }
                lu_solve_vec(&blk[3 * t + 1], &piv[t], &mut y);
                b_top[t * B..(t + 1) * B].copy_from_slice(&y);
                zt = y;
            }
            // The middle: x_mid = D*_mid^-1 (b_mid - L_mid z_{mid-1} - U_mid y_{mid+1}).
            let Ok(yb) = from_bottom.recv() else {
                return; // the bottom front panicked: the scope propagates it
            };
            let mut xm = get(b_mid, 0);
            middle_step(
                &mut xm,
                Some((&blk[3 * mid], &zt)),
                Some((&blk[3 * mid + 2], &yb)),
                &blk[3 * mid + 1],
                &piv[mid],
            );
            b_mid.copy_from_slice(&xm);
            // The bottom thread waits for x_mid; if it is gone, the scope propagates its panic.
            let _ = to_bottom.send(xm);
            // Backward: x_t = z_t - W_t x_{t+1}, t = mid - 1 down to 0.
            let mut xt = xm;
            for t in (0..mid).rev() {
                if let Some(r) = t.checked_sub(SOLVE_PREFETCH_AHEAD) {
                    prefetch_block(blk.get(3 * r + 2));
                }
                let mut y = get(b_top, t);
                mat_vec_sub(&mut y, &blk[3 * t + 2], &xt);
                b_top[t * B..(t + 1) * B].copy_from_slice(&y);
                xt = y;
            }
        });
    }

    /// The outward sweep of the solve (`x_t = z_t - W_t x_{t+1}`, `x_j = y_j - V_j x_{j-1}`,
    /// from `x_mid`, on `b` holding `z`, `x_mid` and `y`) on two threads (the bottom one
    /// spawned): they only share `x_mid`. Memory-bound like
    /// [`BlockTridiagonalLu::solve_threads`], so the portable kernels serve; the same bits.
    fn backward_threads(&self, b: &mut [f64]) {
        let nb = self.nb;
        let mid = (nb - 1) / 2;
        let blk = &self.blocks;
        let get = |b: &[f64], i: usize| -> [f64; B] { std::array::from_fn(|k| b[i * B + k]) };
        let (b_top, rest) = b.split_at_mut(mid * B);
        let (b_mid, b_bot) = rest.split_at_mut(B);
        let xm = get(b_mid, 0);
        let first = mid + 1;
        std::thread::scope(|sc| {
            sc.spawn(move || {
                // x_j = y_j - V_j x_{j-1}, j = mid + 1 up to nb - 1.
                let mut xb = xm;
                for j in first..nb {
                    let mut y = get(b_bot, j - first);
                    mat_vec_sub(&mut y, &blk[3 * j], &xb);
                    b_bot[(j - first) * B..(j - first + 1) * B].copy_from_slice(&y);
                    xb = y;
                }
            });
            // x_t = z_t - W_t x_{t+1}, t = mid - 1 down to 0.
            let mut xt = xm;
            for t in (0..mid).rev() {
                let mut y = get(b_top, t);
                mat_vec_sub(&mut y, &blk[3 * t + 2], &xt);
                b_top[t * B..(t + 1) * B].copy_from_slice(&y);
                xt = y;
            }
        });
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn factor_avx2(&mut self, load: &mut impl BlockLoader<B>) -> Result<(), Breakdown> {
        self.factor_body(load)
    }

    fn factor_portable(&mut self, load: &mut impl BlockLoader<B>) -> Result<(), Breakdown> {
        self.factor_body(load)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn solve_avx2(&self, b: &mut [f64]) {
        self.solve_body(b)
    }

    fn solve_portable(&self, b: &mut [f64]) {
        self.solve_body(b)
    }

    #[inline(always)]
    fn factor_body(&mut self, load: &mut impl BlockLoader<B>) -> Result<(), Breakdown> {
        let nb = self.nb;
        self.growth = 0.0;
        if nb == 0 {
            return Ok(());
        }
        let mut g = GrowthMonitor::default();
        let mut f = Fronts { lo: 0, hi: nb };
        self.steps_and_middle(0, load, &mut f, &mut g, None)
    }

    /// The paired steps from `t0` ([`BlockTridiagonalLu::paired_steps`]), the growth so far,
    /// then the middle row: the serial factorisation (`t0 = 0`) and the two-thread one's tail;
    /// with `rhs`, each row's forward step too ([`BlockTridiagonalLu::factor_solve`]).
    #[inline(always)]
    fn steps_and_middle(
        &mut self,
        t0: usize,
        load: &mut impl BlockLoader<B>,
        f: &mut Fronts,
        g: &mut GrowthMonitor,
        mut rhs: Option<&mut [f64]>,
    ) -> Result<(), Breakdown> {
        let r = self.paired_steps(t0, load, f, g, rhs.as_deref_mut());
        self.growth = g.growth();
        r?;
        self.middle_row(load, f, g, rhs)
    }

    /// Steps `t0..` of the paired fronts (module doc, "Algorithm"): step `t` factorises top
    /// block row `t` (while `t < mid`) and bottom block row `nb - 1 - t` (`> mid`), loading
    /// the block columns they need (`f`: those loaded so far from each end).
    #[inline(always)]
    fn paired_steps(
        &mut self,
        t0: usize,
        load: &mut impl BlockLoader<B>,
        f: &mut Fronts,
        g: &mut GrowthMonitor,
        mut rhs: Option<&mut [f64]>,
    ) -> Result<(), Breakdown> {
        let nb = self.nb;
        let mid = (nb - 1) / 2;
        // Prefetch only where the storage leaves the caches (below, the hints are wasted
        // instructions).
        let stream = nb >= PREFETCH_MIN_BLOCKS;
        let blocks = &mut self.blocks[..];
        for t in t0..nb - 1 - mid {
            let top = t < mid;
            let j = nb - 1 - t;
            if stream {
                prefetch(blocks.get(3 * (t + PREFETCH_AHEAD)));
                prefetch(
                    j.checked_sub(PREFETCH_AHEAD)
                        .and_then(|r| blocks.get(3 * r)),
                );
                load.prefetch(t + PREFETCH_AHEAD);
                if let Some(c) = j.checked_sub(PREFETCH_AHEAD) {
                    load.prefetch(c);
                }
            }
            // Top row t needs block columns ..= t + 1, bottom row j those >= j - 1.
            while top && f.lo <= t + 1 && f.lo < f.hi {
                load.load(f.lo, column(blocks, 0, f.lo, nb));
                f.lo += 1;
            }
            while f.hi > j - 1 && f.hi > f.lo {
                f.hi -= 1;
                load.load(f.hi, column(blocks, 0, f.hi, nb));
            }
            // Top rows are below j - 1 >= mid: split at row j.
            let (upper, lower) = blocks.split_at_mut(3 * j);
            let (brow, bnext) = lower.split_at_mut(3);
            let [bl, bd, bu] = brow else {
                unreachable!("three blocks per block row")
            };
            let (ptop, pbot) = self.piv.split_at_mut(j);
            g.row_of_a(bd);
            if top {
                let (done, rest) = upper.split_at_mut(3 * t);
                let [tl, td, tu] = &mut rest[..3] else {
                    unreachable!("three blocks per block row")
                };
                g.row_of_a(td);
                if t > 0 {
                    // D'_t = D_t - L_t W_{t-1}; D''_j = D_j - U_j V_{j+1}.
                    mul_sub(
                        [&mut *td, &mut *bd],
                        [tl, bu],
                        [&done[3 * t - 1], &bnext[0]],
                    );
                }
                let pt = &mut ptop[t];
                let pb = &mut pbot[0];
                lu_in_place([&mut *td, &mut *bd], [&mut *pt, &mut *pb]).map_err(
                    |(lane, k, value)| Breakdown::Pivot {
                        index: [t, j][lane] * B + k,
                        value,
                    },
                )?;
                // W_t = D'_t^-1 U_t; V_j = D''_j^-1 L_j.
                solve_rhs_block([&*td, &*bd], [&*pt, &*pb], [&mut *tu, &mut *bl]);
                g.factors(td, tu, t)?;
                g.factors(bd, bl, j)?;
                if let Some(b) = rhs.as_deref_mut() {
                    // z_t = D'_t^-1 (b_t - L_t z_{t-1}); y_j = D''_j^-1 (b_j - U_j y_{j+1}).
                    forward_row(
                        &*load,
                        b,
                        0,
                        t,
                        (t > 0).then_some((&*tl, t.wrapping_sub(1))),
                        td,
                        pt,
                    );
                    forward_row(&*load, b, 0, j, (t > 0).then_some((&*bu, j + 1)), bd, pb);
                }
            } else {
                let sub = (t > 0).then(|| (&*bu, &bnext[0]));
                eliminate_one(bd, [sub, None], &mut pbot[0], Some(&mut *bl)).map_err(
                    |(k, value)| Breakdown::Pivot {
                        index: j * B + k,
                        value,
                    },
                )?;
                g.factors(bd, bl, j)?;
                if let Some(b) = rhs.as_deref_mut() {
                    forward_row(
                        &*load,
                        b,
                        0,
                        j,
                        (t > 0).then_some((&*bu, j + 1)),
                        bd,
                        &pbot[0],
                    );
                }
            }
            self.growth = g.growth();
        }
        Ok(())
    }

    /// The middle block row: `D*_mid = D_mid - L_mid W_{mid-1} - U_mid V_{mid+1}`, after the
    /// block columns not loaded yet.
    #[inline(always)]
    fn middle_row(
        &mut self,
        load: &mut impl BlockLoader<B>,
        f: &mut Fronts,
        g: &mut GrowthMonitor,
        rhs: Option<&mut [f64]>,
    ) -> Result<(), Breakdown> {
        let nb = self.nb;
        let mid = (nb - 1) / 2;
        let blocks = &mut self.blocks[..];
        while f.lo < f.hi {
            load.load(f.lo, column(blocks, 0, f.lo, nb));
            f.lo += 1;
        }
        let (upper, lower) = blocks.split_at_mut(3 * mid);
        let (mrow, mnext) = lower.split_at_mut(3);
        let [ml, md, mu] = mrow else {
            unreachable!("three blocks per block row")
        };
        g.row_of_a(md);
        let from_top = (mid > 0).then(|| (&*ml, &upper[3 * mid - 1]));
        let from_bottom = (mid + 1 < nb).then(|| (&*mu, &mnext[0]));
        eliminate_one(md, [from_top, from_bottom], &mut self.piv[mid], None).map_err(
            |(k, value)| Breakdown::Pivot {
                index: mid * B + k,
                value,
            },
        )?;
        let r = g.factors(md, &[[0.0; B]; B], mid);
        self.growth = g.growth();
        r?;
        if let Some(b) = rhs {
            // x_mid = D*_mid^-1 (b_mid - L_mid z_{mid-1} - U_mid y_{mid+1}).
            let k = mid * B;
            let get = |i: usize| -> [f64; B] { std::array::from_fn(|r| b[i * B + r]) };
            let (zt, zb) = (
                (mid > 0).then(|| get(mid - 1)),
                (mid + 1 < nb).then(|| get(mid + 1)),
            );
            let mut y = get(mid);
            load.scale_rhs(mid, &mut y);
            middle_step(
                &mut y,
                zt.as_ref().map(|z| (&*ml, z)),
                zb.as_ref().map(|z| (&*mu, z)),
                md,
                &self.piv[mid],
            );
            b[k..k + B].copy_from_slice(&y);
        }
        Ok(())
    }

    /// [`BlockTridiagonalLu::factor_loading_parallel`]'s factorisation: steps `0..t1` of each
    /// front on its own thread (`t1 = mid - 2`, so that the top front loads block columns up
    /// to `mid - 2` and the bottom one down to `nb - t1 - 1 >= mid + 2`), then the paired
    /// steps from `t1` and the middle row here.
    fn factor_threads<S: SplitLoader<B>>(
        &mut self,
        load: &mut S,
        mut rhs: Option<&mut [f64]>,
    ) -> Result<(), Breakdown> {
        let nb = self.nb;
        let mid = (nb - 1) / 2;
        let t1 = mid - 2;
        self.growth = 0.0;
        let (gt, gb) = {
            let (top_load, bottom_load) = load.split(mid);
            // The right-hand side of each front's block rows (0..mid and mid + 1..nb).
            let (top_rhs, bottom_rhs) = match rhs.as_deref_mut() {
                Some(b) => {
                    let (top, rest) = b.split_at_mut(mid * B);
                    (Some(top), Some(&mut rest[B..]))
                }
                None => (None, None),
            };
            // Top front: block rows 0..mid (it loads block columns 0..=t1, whose lower blocks
            // reach row t1 + 1 < mid); bottom front: block rows mid + 1..nb.
            let (top_blocks, rest) = self.blocks.split_at_mut(3 * mid);
            let bottom_blocks = &mut rest[3..];
            let (top_piv, rest) = self.piv.split_at_mut(mid);
            let bottom_piv = &mut rest[1..];
            // The kernels' choice is per thread (force_portable_kernels): the spawned thread
            // takes the caller's.
            let avx2 = use_avx2();
            std::thread::scope(|sc| {
                let bottom = sc.spawn(move || {
                    let f = Front {
                        blocks: bottom_blocks,
                        piv: bottom_piv,
                        rhs: bottom_rhs,
                        nb,
                        first: mid + 1,
                        t1,
                        top: false,
                    };
                    front(f, avx2, bottom_load)
                });
                let f = Front {
                    blocks: top_blocks,
                    piv: top_piv,
                    rhs: top_rhs,
                    nb,
                    first: 0,
                    t1,
                    top: true,
                };
                let top = front(f, avx2, top_load);
                // A panic of the bottom thread is a bug of ours: propagate it.
                let bottom = bottom
                    .join()
                    .unwrap_or_else(|e| std::panic::resume_unwind(e));
                (top, bottom)
            })
        };
        let mut g = GrowthMonitor::default();
        for part in [gt, gb] {
            let m = part?;
            g.amax = nan_max(g.amax, m.amax);
            g.fmax = nan_max(g.fmax, m.fmax);
        }
        let mut f = Fronts {
            lo: t1 + 1,
            hi: nb - t1 - 1,
        };
        self.steps_and_middle(t1, load, &mut f, &mut g, rhs)
    }

    #[inline(always)]
    fn solve_body(&self, b: &mut [f64]) {
        let nb = self.nb;
        if nb == 0 {
            return;
        }
        let mid = (nb - 1) / 2;
        let blk = &self.blocks;
        let get = |b: &[f64], i: usize| -> [f64; B] { std::array::from_fn(|k| b[i * B + k]) };
        // Forward, from both ends: z_t = D'_t^-1 (b_t - L_t z_{t-1}) for t < mid,
        // y_j = D''_j^-1 (b_j - U_j y_{j+1}) for j > mid.
        let (mut zt, mut zb) = ([0.0; B], [0.0; B]);
        for t in 0..nb - 1 - mid {
            let j = nb - 1 - t;
            let mut yb = get(b, j);
            if t > 0 {
                mat_vec_sub(&mut yb, &blk[3 * j + 2], &zb);
            }
            if t < mid {
                let mut yt = get(b, t);
                if t > 0 {
                    mat_vec_sub(&mut yt, &blk[3 * t], &zt);
                }
                lu_solve_vec(&blk[3 * t + 1], &self.piv[t], &mut yt);
                b[t * B..(t + 1) * B].copy_from_slice(&yt);
                zt = yt;
            }
            lu_solve_vec(&blk[3 * j + 1], &self.piv[j], &mut yb);
            b[j * B..(j + 1) * B].copy_from_slice(&yb);
            zb = yb;
        }
        // The middle: x_mid = D*_mid^-1 (b_mid - L_mid z_{mid-1} - U_mid y_{mid+1}).
        let mut xm = get(b, mid);
        middle_step(
            &mut xm,
            (mid > 0).then_some((&blk[3 * mid], &zt)),
            (mid + 1 < nb).then_some((&blk[3 * mid + 2], &zb)),
            &blk[3 * mid + 1],
            &self.piv[mid],
        );
        b[mid * B..(mid + 1) * B].copy_from_slice(&xm);
        // Backward, outwards: x_t = z_t - W_t x_{t+1}, x_j = y_j - V_j x_{j-1}.
        let (mut xt, mut xb) = (xm, xm);
        for s in 1..nb - mid {
            let j = mid + s;
            let mut y = get(b, j);
            mat_vec_sub(&mut y, &blk[3 * j], &xb);
            b[j * B..(j + 1) * B].copy_from_slice(&y);
            xb = y;
            if s <= mid {
                let t = mid - s;
                let mut y = get(b, t);
                mat_vec_sub(&mut y, &blk[3 * t + 2], &xt);
                b[t * B..(t + 1) * B].copy_from_slice(&y);
                xt = y;
            }
        }
    }
}

/// The block columns loaded so far by the paired fronts: `0..lo` from the top, `hi..nb`
/// from the bottom.
struct Fronts {
    lo: usize,
    hi: usize,
}

/// The [`BlockColumn`] of block column `bj` in `blocks`, a window of the storage that starts
/// at block row `first` and holds block rows `bj - 1 ..= bj + 1` (those within the matrix
/// of `nb` block rows).
#[inline(always)]
fn column<const B: usize>(
    blocks: &mut [Block<B>],
    first: usize,
    bj: usize,
    nb: usize,
) -> BlockColumn<'_, B> {
    // U_{bj-1} (row bj - 1, slot 2), D_bj (row bj, slot 1), L_{bj+1} (row bj + 1, slot 0):
    // the window positions 3 (bj - 1 - first) + 2, 3 (bj - first) + 1, 3 (bj + 1 - first),
    // three apart.
    let d = 3 * (bj - first) + 1;
    let (before, rest) = blocks.split_at_mut(d);
    let (diag, after) = rest.split_at_mut(1);
    let upper = if bj > 0 { before.get_mut(d - 2) } else { None };
    let lower = if bj + 1 < nb { after.get_mut(1) } else { None };
    [upper, diag.first_mut(), lower]
}

/// One front alone, steps `0..t1`, on its thread: the top front (block rows `0..t1`, on
/// `blocks` = block rows `0..` of the storage) or the bottom one (block rows `nb - 1` down to
/// `nb - t1`, on `blocks` = block rows `first..nb`).
struct Front<'a, const B: usize> {
    blocks: &'a mut [Block<B>],
    piv: &'a mut [[u8; B]],
    /// The right-hand side of the front's block rows (from block row `first`) for the fused
    /// forward steps ([`BlockTridiagonalLu::factor_solve`]), if any.
    rhs: Option<&'a mut [f64]>,
    nb: usize,
    first: usize,
    t1: usize,
    top: bool,
}

/// [`Front`]'s factorisation; its growth monitor. Each row's elimination is one call of
/// [`eliminate_one_avx2`] (`avx2`) or [`eliminate_one`] (single-lane kernels inlined into
/// the front would cost compile time, module doc "Kernels"). The loop itself (loading,
/// growth sums, the fused forward steps of [`BlockTridiagonalLu::factor_solve`]) has an
/// AVX2 copy too ([`front_avx2`], where `avx2`): session 5 had measured it worth little (the
/// eliminations were the work); with the forward steps in the loop, measured (session 7,
/// 10^4 3D elements, `SparseSystem::solve`, five alternating runs): 3.63-4.26 ms (median
/// 4.08) portable, 3.38-3.87 ms (median 3.66) with the copy. Same bits (module doc,
/// "Kernels").
fn front<const B: usize>(
    f: Front<'_, B>,
    avx2: bool,
    load: impl BlockLoader<B>,
) -> Result<GrowthMonitor, Breakdown> {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` comes from `use_avx2()`, which checked the CPU.
        return unsafe { front_avx2(f, load) };
    }
    front_body(f, avx2, load)
}

/// [`front`] compiled for AVX2.
///
/// # Safety
///
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn front_avx2<const B: usize>(
    f: Front<'_, B>,
    load: impl BlockLoader<B>,
) -> Result<GrowthMonitor, Breakdown> {
    front_body(f, true, load)
}

/// The body of [`front`].
#[inline(always)]
fn front_body<const B: usize>(
    f: Front<'_, B>,
    avx2: bool,
    mut load: impl BlockLoader<B>,
) -> Result<GrowthMonitor, Breakdown> {
    let Front {
        blocks,
        piv,
        mut rhs,
        nb,
        first,
        t1,
        top,
    } = f;
    let mut g = GrowthMonitor::default();
    // Loaded so far: block columns 0..lo (top) or hi..nb (bottom).
    let (mut lo, mut hi) = (0, nb);
    for t in 0..t1 {
        let j = if top { t } else { nb - 1 - t };
        if top {
            prefetch(blocks.get(3 * (t + PREFETCH_AHEAD)));
            load.prefetch(t + PREFETCH_AHEAD);
            while lo <= t + 1 {
                load.load(lo, column(blocks, first, lo, nb));
                lo += 1;
            }
        } else {
            if let Some(r) = j.checked_sub(PREFETCH_AHEAD + first) {
                prefetch(blocks.get(3 * r));
            }
            if let Some(c) = j.checked_sub(PREFETCH_AHEAD) {
                load.prefetch(c);
            }
            while hi > j - 1 {
                hi -= 1;
                load.load(hi, column(blocks, first, hi, nb));
            }
        }
        // Block row j (window row j - first) and the factor of the row before it in this
        // front: W_{j-1} (U of row j - 1) on the top, V_{j+1} (L of row j + 1) on the bottom.
        let (before, rest) = blocks.split_at_mut(3 * (j - first));
        let (row, after) = rest.split_at_mut(3);
        let [l, d, u] = row else {
            unreachable!("three blocks per block row")
        };
        g.row_of_a(d);
        let (sub, out) = if top {
            (
                (t > 0).then(|| (&*l, &before[3 * (j - first) - 1])),
                &mut *u,
            )
        } else {
            ((t > 0).then(|| (&*u, &after[0])), &mut *l)
        };
        let p = &mut piv[j - first];
        let r = if avx2 {
            // SAFETY: `avx2` comes from `use_avx2()`, which checked the CPU.
            #[cfg(target_arch = "x86_64")]
            unsafe {
                eliminate_one_avx2(d, [sub, None], p, Some(&mut *out))
            }
            #[cfg(not(target_arch = "x86_64"))]
            eliminate_one(d, [sub, None], p, Some(&mut *out))
        } else {
            eliminate_one(d, [sub, None], p, Some(&mut *out))
        };
        r.map_err(|(k, value)| Breakdown::Pivot {
            index: j * B + k,
            value,
        })?;
        g.factors(d, out, j)?;
        if let Some(b) = rhs.as_deref_mut() {
            // Top: z_j = D'_j^-1 (b_j - L_j z_{j-1}); bottom: y_j = D''_j^-1 (b_j - U_j y_{j+1}).
            let coupling = match (t > 0, top) {
                (false, _) => None,
                (true, true) => Some((&*l, j - 1)),
                (true, false) => Some((&*u, j + 1)),
            };
            forward_row(&load, b, first, j, coupling, d, p);
        }
    }
    Ok(g)
}

/// The forward step of block row `i` of [`BlockTridiagonalLu::factor_solve`], its diagonal
/// block just factorised (`lu`, `piv`): `b_i <- lu^-1 (s_i - C b_k)` with `s_i` the row's
/// right-hand side after [`BlockLoader::scale_rhs`] and `coupling = (C, k)` the coupling
/// to the block row `k` solved before it (`L_i` and `i - 1` on the top front, `U_i` and `i +
/// 1` on the bottom one; none at the ends). `b` holds block rows from `first`. The same
/// operations as the forward sweep of [`BlockTridiagonalLu::solve`].
#[inline(always)]
fn forward_row<const B: usize>(
    load: &impl BlockLoader<B>,
    b: &mut [f64],
    first: usize,
    i: usize,
    coupling: Option<(&Block<B>, usize)>,
    lu: &Block<B>,
    piv: &[u8; B],
) {
    let k = (i - first) * B;
    let mut y: [f64; B] = std::array::from_fn(|r| b[k + r]);
    load.scale_rhs(i, &mut y);
    if let Some((c, prev)) = coupling {
        let p = (prev - first) * B;
        let x: [f64; B] = std::array::from_fn(|r| b[p + r]);
        mat_vec_sub(&mut y, c, &x);
    }
    lu_solve_vec(lu, piv, &mut y);
    b[k..k + B].copy_from_slice(&y);
}

/// The pivot growth of a factorisation so far (module doc, "Stability guard"): the largest
/// `|a_rr|` of the diagonal blocks of `A` and the largest column sum of the factors, over the
/// block rows processed.
#[derive(Default)]
struct GrowthMonitor {
    amax: f64,
    fmax: f64,
}

impl GrowthMonitor {
    /// The scale of a block row of `A`: the largest `|a_rr|` of its diagonal block `D`
    /// (module doc, "Stability guard": 8 scalars a block row instead of the 3 `B^2` of the
    /// column sums of `|[L; D; U]|`, which were 15 % of the factorisation's time in cache).
    #[inline(always)]
    fn row_of_a<const B: usize>(&mut self, d: &Block<B>) {
        let diag: [f64; B] = std::array::from_fn(|r| d[r][r].abs());
        self.amax = nan_max(self.amax, lane_max(&diag));
    }

    /// Column sums of `|[D'; W]|` (the packed LU of the diagonal block and its off-diagonal
    /// factor) of block row `block`; the growth breakdown if the growth exceeds the limit.
    #[inline(always)]
    fn factors<const B: usize>(
        &mut self,
        d: &Block<B>,
        w: &Block<B>,
        block: usize,
    ) -> Result<(), Breakdown> {
        let mut sf = [0.0; B];
        add_col_abs_sums(&mut sf, [d, w]);
        self.fmax = nan_max(self.fmax, lane_max(&sf));
        let growth = self.growth();
        if growth.is_nan() || growth > GROWTH_LIMIT {
            return Err(Breakdown::Growth { block, growth });
        }
        Ok(())
    }

    /// `fmax / amax` (`amax = 1` for an equilibrated matrix; `amax = 0`, every diagonal entry
    /// so far zero, gives an infinite or NaN growth, a breakdown).
    #[inline(always)]
    fn growth(&self) -> f64 {
        self.fmax / self.amax
    }
}

/// Block rows ahead of the elimination whose storage is prefetched (the loader's stores
/// then find their lines in cache instead of waiting for them).
const PREFETCH_AHEAD: usize = 4;

/// Block rows from which the factorisation prefetches: 3 `B^2` doubles a block row, 1.5 KB
/// for `B = 8`, so 512 block rows (768 KB) stay within the 1-2 MB of L2 of a current core
/// together with the caller's copy of the matrix.
const PREFETCH_MIN_BLOCKS: usize = 512;

/// Block rows ahead whose blocks the sweeps of [`BlockTridiagonalLu::solve`] on two threads
/// prefetch (only the blocks each sweep reads: `L_i`, `D_i` forward, `U_i` or `L_i`
/// backward). Measured (session 7, 10^4 3D solve, the refinements' solves, three
/// alternating runs): 1.39-1.61 ms a solve without, 1.28-1.45 ms with 8, 1.30-1.51 ms with
/// 16.
const SOLVE_PREFETCH_AHEAD: usize = 8;

/// Prefetches the cache lines of one block into all levels.
#[inline(always)]
fn prefetch_block<const B: usize>(blk: Option<&Block<B>>) {
    #[cfg(target_arch = "x86_64")]
    if let Some(blk) = blk {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = blk as *const Block<B> as *const i8;
        for k in (0..B * B * 8).step_by(64) {
            // SAFETY: a prefetch has no effect on memory; `p + k` is inside the block.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(k)) };
        }
    }
}

/// Prefetches the cache lines of a block row (`[L, D, U]` from `first`) into all levels.
#[inline(always)]
fn prefetch<const B: usize>(first: Option<&Block<B>>) {
    #[cfg(target_arch = "x86_64")]
    if let Some(first) = first {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = first as *const Block<B> as *const i8;
        for k in (0..3 * B * B * 8).step_by(64) {
            // SAFETY: a prefetch has no effect on memory; `p + k` is inside the storage's
            // allocation (the block row starting at `first`, which `get` found).
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(k)) };
        }
    }
}

/// `max(a, b)` that keeps a NaN of either (so a NaN growth fails the guard).
#[inline(always)]
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b > a || b.is_nan() {
        b
    } else {
        a
    }
}

/// Adds the column sums `sum_r |a[r][j]|` of each block to `s` (NaN propagates): row by
/// row, so that each row is one vector load, mask and add (written with two partial sums per
/// column, the compiler had turned it into a scalar chain per column, 100 of the 290 ns of a
/// block row's factorisation, measured).
#[inline(always)]
fn add_col_abs_sums<const B: usize, const K: usize>(s: &mut [f64; B], blocks: [&Block<B>; K]) {
    let mut acc = *s;
    for a in blocks {
        for row in a {
            acc = std::array::from_fn(|j| acc[j] + row[j].abs());
        }
    }
    *s = acc;
}

/// The largest lane (NaN if any lane is NaN), as a tree of lane-wise maxima (vector
/// operations, not a chain of scalar compares).
#[inline(always)]
fn lane_max<const B: usize>(s: &[f64; B]) -> f64 {
    let mut v = *s;
    let mut w = B;
    while w > 1 {
        let h = w / 2;
        for j in 0..h {
            v[j] = nan_max(v[j], v[j + h]);
        }
        if w % 2 == 1 {
            v[0] = nan_max(v[0], v[w - 1]);
        }
        w = h;
    }
    v[0]
}

/// The elimination of one block row outside the paired fronts (the middle row, and the
/// unpaired bottom row of an even number of block rows): `d -= a w` for each given pair, the
/// in-block LU of `d`, and `w_out = d^-1 w_out` if given; `Err((k, pivot))` for a zero or
/// non-finite pivot. Once per factorisation, so not inlined: one portable copy per `B`
/// instead of a single-lane copy of every kernel in each of the factorisation's bodies (the
/// AVX2 and portable kernels give the same bits, module doc "Kernels"); measured, the
/// rebuild of the library and the binary went from 87 to 59 s of CPU (50 to 34 s wall).
#[inline(never)]
fn eliminate_one<const B: usize>(
    d: &mut Block<B>,
    subs: [Option<(&Block<B>, &Block<B>)>; 2],
    piv: &mut [u8; B],
    w_out: Option<&mut Block<B>>,
) -> Result<(), (usize, f64)> {
    eliminate_body(d, subs, piv, w_out)
}

/// [`eliminate_one`], AVX2 copy (for the fronts of [`front`] on their threads; same
/// bits).
///
/// # Safety
///
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn eliminate_one_avx2<const B: usize>(
    d: &mut Block<B>,
    subs: [Option<(&Block<B>, &Block<B>)>; 2],
    piv: &mut [u8; B],
    w_out: Option<&mut Block<B>>,
) -> Result<(), (usize, f64)> {
    eliminate_body(d, subs, piv, w_out)
}

/// The body of [`eliminate_one`] and [`eliminate_one_avx2`].
#[inline(always)]
fn eliminate_body<const B: usize>(
    d: &mut Block<B>,
    subs: [Option<(&Block<B>, &Block<B>)>; 2],
    piv: &mut [u8; B],
    w_out: Option<&mut Block<B>>,
) -> Result<(), (usize, f64)> {
    for (a, w) in subs.into_iter().flatten() {
        mul_sub([&mut *d], [a], [w]);
    }
    lu_in_place([&mut *d], [&mut *piv]).map_err(|(_, k, value)| (k, value))?;
    if let Some(w) = w_out {
        solve_rhs_block([&*d], [&*piv], [w]);
    }
    Ok(())
}

/// `c_l -= a_l w_l` for each lane `l` (axpy form: row `r` of `c_l` gets `a_l[r][k] w_l[k]`
/// for `k = 0, 1, ...`). The lanes are independent; they are interleaved row by row so that
/// the core overlaps their latency chains.
#[inline(always)]
fn mul_sub<const B: usize, const N: usize>(
    c: [&mut Block<B>; N],
    a: [&Block<B>; N],
    w: [&Block<B>; N],
) {
    for r in 0..B {
        for l in 0..N {
            let mut row = c[l][r];
            for k in 0..B {
                let x = a[l][r][k];
                for j in 0..B {
                    row[j] -= x * w[l][k][j];
                }
            }
            c[l][r] = row;
        }
    }
}

/// `unrolled_steps!(B, up, k => { .. })` runs the block for `k = 0, 1, ..., 7` (`down`: `7,
/// 6, ..., 0`), each time with `k` bound to a literal (the block skips `k >= B`; for `B > 8`
/// it is a loop over `0..B`): straight-line code, every `k` a constant, so that the triangle
/// conditions of the steps fold away and their row loops unroll. Written as loops over `k`, the compiler kept the outer loops (with runtime tests
/// of the triangle conditions, 250 of the 2640 instructions of a block row, callgrind).
macro_rules! unrolled_steps {
    ($b:expr, up, $k:ident => $body:block) => {{
        if $b <= 8 {
            unrolled_steps!(@each $k $body; 0 1 2 3 4 5 6 7);
        } else {
            for $k in 0..$b $body
        }
    }};
    ($b:expr, down, $k:ident => $body:block) => {{
        if $b <= 8 {
            unrolled_steps!(@each $k $body; 7 6 5 4 3 2 1 0);
        } else {
            for $k in (0..$b).rev() $body
        }
    }};
    (@each $k:ident $body:block; $($n:literal)*) => {
        $({
            let $k: usize = $n;
            $body
        })*
    };
}

/// In-place LU with partial pivoting of each lane's block (`dgetf2`: whole rows interchanged,
/// unit lower multipliers below the diagonal), the lanes interleaved step by step (two
/// independent latency chains); `Err((lane, k, pivot))` for a zero or non-finite pivot.
#[inline(always)]
fn lu_in_place<const B: usize, const N: usize>(
    mut c: [&mut Block<B>; N],
    mut piv: [&mut [u8; B]; N],
) -> Result<(), (usize, usize, f64)> {
    let mut r = Ok(());
    // Steps after a failed one are skipped (`r` is an error from then on).
    unrolled_steps!(B, up, k => {
        if k < B && r.is_ok() {
            r = lu_step(&mut c, &mut piv, k);
        }
    });
    r
}

/// Step `k` of [`lu_in_place`].
#[inline(always)]
fn lu_step<const B: usize, const N: usize>(
    c: &mut [&mut Block<B>; N],
    piv: &mut [&mut [u8; B]; N],
    k: usize,
) -> Result<(), (usize, usize, f64)> {
    // Fixed loop bounds with the triangle as a condition (constants once `k` is), the same
    // arithmetic as the loops `k + 1..B`.
    for l in 0..N {
        let c = &mut *c[l];
        let mut p = k;
        let mut best = c[k][k].abs();
        for r in 0..B {
            if r > k {
                let a = c[r][k].abs();
                if a > best {
                    best = a;
                    p = r;
                }
            }
        }
        piv[l][k] = p as u8;
        let pv = c[p][k];
        if pv == 0.0 || !pv.is_finite() {
            return Err((l, k, pv));
        }
        if p != k {
            c.swap(p, k);
        }
        // Row k with zeros at columns <= k: the update of the whole row then leaves the
        // multipliers (columns < k) and column k unchanged (x - l 0 = x) and runs at the
        // full, fixed width.
        let mut u = c[k];
        for j in 0..B {
            if j <= k {
                u[j] = 0.0;
            }
        }
        let inv = 1.0 / pv;
        let small = pv.abs() < f64::MIN_POSITIVE;
        for r in 0..B {
            if r > k {
                // The row in registers and stored once (with `k` a constant, `m` goes in by
                // a blend): a scalar store of `m` after the row's vector store would leave the
                // next step's vector loads of the row to wait for both stores to reach the
                // cache (no store-to-load forwarding from two stores).
                let mut row = c[r];
                let m = if small { row[k] / pv } else { row[k] * inv };
                for j in 0..B {
                    row[j] -= m * u[j];
                }
                row[k] = m;
                c[r] = row;
            }
        }
    }
    Ok(())
}

/// `w_l = D_l^-1 w_l` for the packed LU of each lane's `D_l` (`B` right-hand sides, the rows
/// of `w_l`), the lanes interleaved row by row.
#[inline(always)]
fn solve_rhs_block<const B: usize, const N: usize>(
    lu: [&Block<B>; N],
    piv: [&[u8; B]; N],
    w: [&mut Block<B>; N],
) {
    for l in 0..N {
        for k in 0..B {
            let p = piv[l][k] as usize;
            if p != k {
                w[l].swap(k, p);
            }
        }
    }
    // Row by row with each row index a constant ([`unrolled_steps`]): the conditions are
    // constants (straight-line code); the arithmetic is that of the triangular loops.
    unrolled_steps!(B, up, r => {
        if r < B {
            for l in 0..N {
                let w = &mut *w[l];
                let mut row = w[r];
                for k in 0..B {
                    if k < r {
                        let x = lu[l][r][k];
                        for j in 0..B {
                            row[j] -= x * w[k][j];
                        }
                    }
                }
                w[r] = row;
            }
        }
    });
    unrolled_steps!(B, down, r => {
        if r < B {
            for l in 0..N {
                let w = &mut *w[l];
                let mut row = w[r];
                for k in 0..B {
                    if k > r {
                        let u = lu[l][r][k];
                        for j in 0..B {
                            row[j] -= u * w[k][j];
                        }
                    }
                }
                let inv = 1.0 / lu[l][r][r];
                for x in &mut row {
                    *x *= inv;
                }
                w[r] = row;
            }
        }
    });
}

/// `y -= a x`.
#[inline(always)]
fn mat_vec_sub<const B: usize>(y: &mut [f64; B], a: &Block<B>, x: &[f64; B]) {
    for r in 0..B {
        let mut s = y[r];
        for k in 0..B {
            s -= a[r][k] * x[k];
        }
        y[r] = s;
    }
}

/// The middle row's step of the solve (module doc, "Algorithm"): `y <- D*^-1 (y - L z - U
/// w)` with `(L, z)` the coupling to the top front's last row and `(U, w)` to the bottom
/// front's (absent at the ends of the matrix); `lu`, `piv` the packed LU of `D*`.
#[inline(always)]
fn middle_step<const B: usize>(
    y: &mut [f64; B],
    from_top: Option<(&Block<B>, &[f64; B])>,
    from_bottom: Option<(&Block<B>, &[f64; B])>,
    lu: &Block<B>,
    piv: &[u8; B],
) {
    if let Some((l, z)) = from_top {
        mat_vec_sub(y, l, z);
    }
    if let Some((u, w)) = from_bottom {
        mat_vec_sub(y, u, w);
    }
    lu_solve_vec(lu, piv, y);
}

/// `x = D^-1 x` for the packed LU of `D`.
#[inline(always)]
fn lu_solve_vec<const B: usize>(lu: &Block<B>, piv: &[u8; B], x: &mut [f64; B]) {
    for k in 0..B {
        let p = piv[k] as usize;
        if p != k {
            x.swap(k, p);
        }
    }
    for r in 1..B {
        let mut s = x[r];
        for k in 0..r {
            s -= lu[r][k] * x[k];
        }
        x[r] = s;
    }
    for r in (0..B).rev() {
        let mut s = x[r];
        for k in r + 1..B {
            s -= lu[r][k] * x[k];
        }
        x[r] = s / lu[r][r];
    }
}
