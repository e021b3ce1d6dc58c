//! Banded LU with partial pivoting (the LAPACK `dgbtrf` / `dgbtrs` algorithm, unblocked)
//! for the matrices of the 1D mesh.
//!
//! Every element touches a contiguous range of dofs, so the free x free tangent is banded
//! (lower bandwidth `kl`, upper `ku`: 15 and 15 for 3D Hermite cubics) and its LU is a few
//! tens of Mflop even at 10^4 elements, while a general sparse LU spends most of its time in
//! supernode bookkeeping for such narrow fronts. The tangent is unsymmetric (enhanced and
//! naive tangents, dead-moment load stiffness) and can be indefinite (stability analyses
//! past a critical point), so row pivoting is needed: with partial pivoting inside the band
//! the `U` factor has upper bandwidth `kl + ku` (LAPACK's rows 1 to `kl` of the band array
//! hold that fill).
//!
//! # Why our own
//!
//! Checked (2026-12): faer 0.24 (already a dependency) has dense and general sparse LU but
//! no banded factorisation (its sources have no band routine; the feature request
//! faer-rs#234, "Tridiagonal and banded matrix solver", is open). The `lapack` crate (0.20)
//! is an FFI binding that needs a LAPACK provider through `lapack-src` (0.13): OpenBLAS,
//! netlib (a Fortran build with gfortran and cmake), Intel MKL (downloaded at build time) or
//! Accelerate, i.e. a system library or a Fortran toolchain that a fresh machine and CI do not
//! have. nalgebra has dense LU only, nalgebra-sparse no LU with pivoting. The machine's package
//! lists (`/work/.library/env/packages/`) list no crate with a band solver. The algorithm is
//! 150 lines, so it lives here.
//!
//! # Storage and algorithm
//!
//! Column-major band storage as LAPACK's `AB` with `ldab = 2 kl + ku + 1`: `A(i, j)` is
//! `ab[j ldab + kl + ku + i - j]` for `j - kl - ku <= i <= j + kl`. Right-looking elimination
//! column by column (`dgbtf2`): pivot search among the rows below the diagonal, row swap,
//! scaling of the multipliers, rank-1 update of the trailing band (a contiguous axpy per
//! column). Two refinements of `dgbtf2` that change no arithmetic, only skip zeros:
//!
//! - the lower extent of column `j` is the last row of the pattern of columns `0..=j`
//!   ([`BandedLu::from_profile`]), not `j + kl`: rows below it have no entry in any column
//!   `<= j` and are never touched before step `j`;
//! - the right extent of each row (its last non-zero column) is tracked through the swaps and
//!   updates (LAPACK tracks one `ju` for all rows), so the update at step `j` spans exactly the
//!   columns the pivot row reaches.
//!
//! Everything is allocated at construction: [`BandedLu::factor`] and [`BandedLu::solve`]
//! allocate nothing, and the storage is reused across factorisations.
//! A zero or non-finite pivot is an error ([`ZeroPivot`]), never a division by zero.

use std::fmt;

/// A zero or non-finite pivot: the matrix is singular to working precision at `column`
/// (or holds a non-finite value).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ZeroPivot {
    /// Column of the elimination step whose pivot candidates were all zero (or non-finite).
    pub column: usize,
    /// The pivot found (0, infinite or NaN).
    pub value: f64,
}

impl fmt::Display for ZeroPivot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "pivot {} at column {} of the banded LU",
            self.value, self.column
        )
    }
}

impl std::error::Error for ZeroPivot {}

/// A square band matrix and its LU factorisation with partial pivoting, in place.
#[derive(Clone, Debug)]
pub struct BandedLu {
    n: usize,
    kl: usize,
    ku: usize,
    ldab: usize,
    /// Band storage (LAPACK `AB`), `n * ldab`.
    ab: Vec<f64>,
    /// Row interchanged with row `j` at step `j`.
    piv: Vec<usize>,
    /// Last row (inclusive) of the lower part of column `j` (at least `j`).
    lext: Vec<usize>,
    /// Last column (inclusive) of the pattern of row `i` (at least `i`).
    rext0: Vec<usize>,
    /// Working right extents of the rows during the factorisation.
    rext: Vec<usize>,
    /// First row of column `j` of `U` (computed by the factorisation).
    utop: Vec<usize>,
    factored: bool,
}

impl BandedLu {
    /// A band matrix of order `n` with lower bandwidth `kl` and upper bandwidth `ku`, zero.
    pub fn new(n: usize, kl: usize, ku: usize) -> BandedLu {
        let first: Vec<usize> = (0..n).map(|j| j.saturating_sub(ku)).collect();
        let last: Vec<usize> = (0..n).map(|j| (j + kl).min(n.max(1) - 1)).collect();
        BandedLu::from_profile(&first, &last)
    }

    /// A matrix whose column `j` holds the rows `first[j]..=last[j]` (a contiguous range
    /// containing `j`; entries outside are zero), zero. `kl` and `ku` are derived: `ku =
    /// max(j - first[j])`, `kl = max(lext[j] - j)` with `lext[j] = max(last[0..=j])`.
    ///
    /// # Panics
    ///
    /// If [`BandedLu::bandwidths`] is `None` (a range without its diagonal).
    pub fn from_profile(first: &[usize], last: &[usize]) -> BandedLu {
        let (kl, ku) = BandedLu::bandwidths(first, last)
            .expect("every column's row range must contain its diagonal");
        let n = first.len();
        let mut lext = Vec::with_capacity(n);
        let mut run = 0;
        for &l in last {
            run = run.max(l);
            lext.push(run);
        }
        // Last column of each row: the largest j whose range holds it.
        let mut rext0: Vec<usize> = (0..n).collect();
        for j in 0..n {
            for r in first[j]..=last[j] {
                rext0[r] = rext0[r].max(j);
            }
        }
        let ldab = 2 * kl + ku + 1;
        BandedLu {
            n,
            kl,
            ku,
            ldab,
            ab: vec![0.0; n * ldab],
            piv: (0..n).collect(),
            lext,
            rext: rext0.clone(),
            rext0,
            utop: (0..n).collect(),
            factored: false,
        }
    }

    /// `(kl, ku)` of the profile `first[j]..=last[j]` as [`BandedLu::from_profile`] derives
    /// them (no allocation), or `None` if the slices differ in length or a range does not
    /// contain its diagonal (or leaves the matrix). The band storage is `n (2 kl + ku + 1)`.
    pub fn bandwidths(first: &[usize], last: &[usize]) -> Option<(usize, usize)> {
        if first.len() != last.len() {
            return None;
        }
        let n = first.len();
        let (mut kl, mut ku, mut run) = (0, 0, 0);
        for j in 0..n {
            if !(first[j] <= j && j <= last[j] && last[j] < n) {
                return None;
            }
            ku = ku.max(j - first[j]);
            run = run.max(last[j]);
            kl = kl.max(run - j);
        }
        Some((kl, ku))
    }

    /// Order of the matrix.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Lower bandwidth.
    pub fn kl(&self) -> usize {
        self.kl
    }

    /// Upper bandwidth of `A` (that of `U` is `kl + ku`).
    pub fn ku(&self) -> usize {
        self.ku
    }

    /// Number of stored values, `n (2 kl + ku + 1)`.
    pub fn storage_len(&self) -> usize {
        self.ab.len()
    }

    /// Index of `A(i, j)` in the band storage.
    #[inline]
    fn at(&self, i: usize, j: usize) -> usize {
        j * self.ldab + self.kl + self.ku + i - j
    }

    /// Sets column `j` to `values` at rows `first_row..first_row + values.len()` and zero
    /// elsewhere in the band (the fill rows included). Setting every column loads a new
    /// matrix (the previous factorisation is discarded).
    ///
    /// # Panics
    ///
    /// If the rows leave the band of the profile given at construction.
    pub fn set_column(
        &mut self,
        j: usize,
        first_row: usize,
        values: impl IntoIterator<Item = f64>,
    ) {
        let kv = self.kl + self.ku;
        let col = &mut self.ab[j * self.ldab..(j + 1) * self.ldab];
        assert!(
            first_row + kv >= j,
            "column {j}: row {first_row} is above the band"
        );
        let start = kv + first_row - j;
        let mut end = start;
        col[..start].iter_mut().for_each(|x| *x = 0.0);
        for v in values {
            assert!(end < col.len(), "column {j}: a row is below the band");
            col[end] = v;
            end += 1;
        }
        col[end..].iter_mut().for_each(|x| *x = 0.0);
        self.factored = false;
    }

    /// Sets every stored value to zero.
    pub fn clear(&mut self) {
        self.ab.iter_mut().for_each(|x| *x = 0.0);
        self.factored = false;
    }

    /// Adds `v` to `A(i, j)` (within the band of the profile).
    ///
    /// # Panics
    ///
    /// If `(i, j)` is outside the band.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        assert!(
            i + self.ku >= j && i <= j + self.kl && i < self.n,
            "({i}, {j}) outside the band"
        );
        let k = self.at(i, j);
        self.ab[k] += v;
        self.factored = false;
    }

    /// Factorises the loaded matrix in place, `P A = L U` (no allocation).
    ///
    /// # Errors
    ///
    /// [`ZeroPivot`] if every pivot candidate of a column is zero, or the pivot is not
    /// finite; the storage then holds a partial factorisation (reload before retrying).
    pub fn factor(&mut self) -> Result<(), ZeroPivot> {
        let n = self.n;
        let ldab = self.ldab;
        let kv = self.kl + self.ku;
        self.factored = false;
        self.rext.copy_from_slice(&self.rext0);
        for j in 0..n {
            let km = self.lext[j] - j;
            let diag = j * ldab + kv;
            // Pivot: the first entry of largest modulus (NaN never wins, so a NaN diagonal
            // with no larger candidate is caught below).
            let mut p = 0;
            let mut best = self.ab[diag].abs();
            for t in 1..=km {
                let a = self.ab[diag + t].abs();
                if a > best {
                    best = a;
                    p = t;
                }
            }
            self.piv[j] = j + p;
            let pv = self.ab[diag + p];
            if pv == 0.0 || !pv.is_finite() {
                return Err(ZeroPivot {
                    column: j,
                    value: pv,
                });
            }
            if p != 0 {
                let re = self.rext[j].max(self.rext[j + p]);
                for c in j..=re {
                    let base = c * ldab + kv - c;
                    self.ab.swap(base + j, base + j + p);
                }
                self.rext.swap(j, j + p);
            }
            if km == 0 {
                continue;
            }
            let re = self.rext[j];
            let (left, right) = self.ab.split_at_mut((j + 1) * ldab);
            let mult = &mut left[diag + 1..=diag + km];
            if pv.abs() >= f64::MIN_POSITIVE {
                let inv = 1.0 / pv;
                mult.iter_mut().for_each(|x| *x *= inv);
            } else {
                mult.iter_mut().for_each(|x| *x /= pv);
            }
            let mult = &*mult;
            for c in j + 1..=re {
                // Column c holds row j at offset kv + j - c; rows j+1..=j+km follow it.
                let off = (c - j - 1) * ldab + kv + j - c;
                let col = &mut right[off..=off + km];
                let u = col[0];
                if u != 0.0 {
                    for (a, &l) in col[1..].iter_mut().zip(mult) {
                        *a -= l * u;
                    }
                }
            }
            for r in &mut self.rext[j + 1..=j + km] {
                *r = (*r).max(re);
            }
        }
        // First row of each column of U: min { i : rext[i] >= c } (via the prefix maximum
        // of the final row extents, which is non-decreasing).
        let mut i = 0;
        let mut reach = 0;
        for c in 0..n {
            while i < c && reach.max(self.rext[i]) < c {
                reach = reach.max(self.rext[i]);
                i += 1;
            }
            self.utop[c] = i;
        }
        self.factored = true;
        Ok(())
    }

    /// Solves `A x = b` in place with the last factorisation (no allocation).
    ///
    /// # Panics
    ///
    /// If the matrix was not (successfully) factorised since it was last loaded, or `b` has
    /// the wrong length.
    pub fn solve(&self, b: &mut [f64]) {
        assert!(self.factored, "BandedLu::solve before a successful factor");
        assert_eq!(b.len(), self.n, "right-hand side length");
        let ldab = self.ldab;
        let kv = self.kl + self.ku;
        // L: forward, with the interchanges in the order they were made.
        for j in 0..self.n {
            let p = self.piv[j];
            if p != j {
                b.swap(j, p);
            }
            let km = self.lext[j] - j;
            let bj = b[j];
            if km > 0 && bj != 0.0 {
                let diag = j * ldab + kv;
                let mult = &self.ab[diag + 1..=diag + km];
                for (x, &l) in b[j + 1..=j + km].iter_mut().zip(mult) {
                    *x -= l * bj;
                }
            }
        }
        // U: backward, column by column.
        for j in (0..self.n).rev() {
            let diag = j * ldab + kv;
            let bj = b[j] / self.ab[diag];
            b[j] = bj;
            let top = self.utop[j];
            if top < j && bj != 0.0 {
                let col = &self.ab[diag - (j - top)..diag];
                for (x, &u) in b[top..j].iter_mut().zip(col) {
                    *x -= u * bj;
                }
            }
        }
    }

    /// Solves `A^T x = b` in place with the last factorisation (`dgbtrs` with `'T'`:
    /// `U^T` forward, then `L^T` backward undoing the interchanges in reverse order).
    fn solve_transpose(&self, b: &mut [f64]) {
        let ldab = self.ldab;
        let kv = self.kl + self.ku;
        for j in 0..self.n {
            let diag = j * ldab + kv;
            let top = self.utop[j];
            let mut s = b[j];
            if top < j {
                let col = &self.ab[diag - (j - top)..diag];
                for (x, &u) in b[top..j].iter().zip(col) {
                    s -= u * x;
                }
            }
            b[j] = s / self.ab[diag];
        }
        for j in (0..self.n).rev() {
            let km = self.lext[j] - j;
            if km > 0 {
                let diag = j * ldab + kv;
                let mult = &self.ab[diag + 1..=diag + km];
                let s: f64 = b[j + 1..=j + km].iter().zip(mult).map(|(x, l)| x * l).sum();
                b[j] -= s;
            }
            let p = self.piv[j];
            if p != j {
                b.swap(j, p);
            }
        }
    }

    /// Estimate of the 1-norm condition number `kappa_1(A) = |A|_1 |A^-1|_1` from the last
    /// factorisation, given `a_norm1 = |A|_1` of the matrix that was factorised (the band
    /// storage holds the factors, not `A`, so the caller supplies it: the largest column sum
    /// of absolute values).
    ///
    /// `|A^-1|_1` is estimated by Hager's method with Higham's refinements (LAPACK `dlacn2`,
    /// Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., Alg. 15.4): a
    /// gradient ascent of `|A^-1 x|_1` over the unit 1-norm ball using solves with `A` and
    /// `A^T` (at most 5 iterations, i.e. at most 11 solves), and the alternating vector
    /// `x_i = (-1)^i (1 + i / (n - 1))`, which catches the matrices the ascent misses. The
    /// result is a lower bound of `kappa_1`, in practice within a factor 3 of it (usually
    /// exact). It allocates three vectors of length `n` (not meant for the Newton loop).
    ///
    /// # Panics
    ///
    /// If the matrix was not (successfully) factorised since it was last loaded.
    pub fn condition_estimate_1norm(&self, a_norm1: f64) -> f64 {
        assert!(
            self.factored,
            "BandedLu::condition_estimate_1norm before a successful factor"
        );
        let n = self.n;
        if n == 0 {
            return 0.0;
        }
        let norm1 = |v: &[f64]| v.iter().map(|x| x.abs()).sum::<f64>();
        // sign(0) = +1, as LAPACK's SIGN(1, x).
        let sign = |x: f64| if x >= 0.0 { 1.0 } else { -1.0 };
        let argmax = |v: &[f64]| {
            let mut j = 0;
            for (i, x) in v.iter().enumerate() {
                if x.abs() > v[j].abs() {
                    j = i;
                }
            }
            j
        };
        let mut x = vec![1.0 / n as f64; n];
        self.solve(&mut x);
        if n == 1 {
            return a_norm1 * x[0].abs();
        }
        let mut est = norm1(&x);
        let mut xi: Vec<f64> = x.iter().map(|&v| sign(v)).collect();
        let mut z = xi.clone();
        self.solve_transpose(&mut z);
        let mut j = argmax(&z);
        for iter in 2..=5 {
            x.iter_mut().for_each(|v| *v = 0.0);
            x[j] = 1.0;
            self.solve(&mut x);
            let old = est;
            est = norm1(&x);
            let same = x.iter().zip(&xi).all(|(&v, &s)| sign(v) == s);
            if same || est <= old {
                est = est.max(old);
                break;
            }
            xi.iter_mut().zip(&x).for_each(|(s, &v)| *s = sign(v));
            z.copy_from_slice(&xi);
            self.solve_transpose(&mut z);
            let jlast = j;
            j = argmax(&z);
            if z[jlast].abs() == z[j].abs() || iter == 5 {
                break;
            }
        }
        // Higham's alternating-sign test vector.
        for (i, v) in x.iter_mut().enumerate() {
            let s = if i % 2 == 0 { 1.0 } else { -1.0 };
            *v = s * (1.0 + i as f64 / (n - 1) as f64);
        }
        self.solve(&mut x);
        let alt = 2.0 * norm1(&x) / (3.0 * n as f64);
        a_norm1 * est.max(alt)
    }
}
