//! The residual `b - A x` of a linear system accumulated in double-double, for the iterative
//! refinement and GMRES of the Newton corrections at the round-off floor
//! (`newton::refine_dd`, `newton::gmres_correction`).
//!
//! Per row the products and sums are error-free transformations (TwoProduct by `mul_add`,
//! TwoSum; Ogita, Rump & Oishi 2005), so the residual is that of the assembled matrix to
//! about `eps^2`, and with a compensated tangent (`DdPattern::tangent_lo`) that of the sum
//! of its element matrices beyond f64. The result is rounded to f64 once.
//!
//! One thread: the rows split between two threads at the middle row (each thread every
//! column with rows in its half, clipped to them: the serial bits) was slower, in session 7
//! (1.55 -> 1.80 ms) and again in session 12 (1.9e6 non-zeros with f32 low parts, the size
//! of the 10^4 3D tangent, best of 10: 2.75 -> 2.95 ms); two processes running the one-thread
//! residual at once take 4.4 ms each: the VM's two vCPUs do not add up for it. It is bound by
//! its arithmetic, not by memory (0.7-0.9 ns an entry alike in cache, 2000 columns, and at
//! 2*10^5 columns), and keeping the rows' pairs in registers across a node's columns (which
//! share their rows) gave nothing. The low parts cost little of it (without them 2.3 ms
//! against 2.45 ms on the same band), so storing them only where two elements'
//! contributions meet (a third of the entries) would gain about 4 %.

use enbeam_numerics::double_double::{two_prod, two_sum};

/// A CSC matrix: the pattern ([`DdPattern`]) and the values.
#[derive(Clone, Copy)]
pub(crate) struct Csc<'a> {
    /// The pattern (and the low parts of a compensated tangent).
    pub(crate) pattern: DdPattern<'a>,
    /// The values, in the pattern's order.
    pub(crate) vals: &'a [f64],
}

/// The tangent's CSC pattern as the double-double residual reads it
/// (`NewtonProblem::pattern`, and `first_row` where every column's rows are contiguous,
/// `NewtonProblem::contiguous_first_rows`).
#[derive(Clone, Copy)]
pub(crate) struct DdPattern<'a> {
    /// Column pointers.
    pub(crate) col_ptr: &'a [usize],
    /// Row indices (sorted and distinct per column).
    pub(crate) row_idx: &'a [usize],
    /// The first row of each column, where each column's rows are contiguous.
    pub(crate) first_row: Option<&'a [usize]>,
    /// The low parts of the values and their scale where the tangent is in double-double
    /// (`NewtonProblem::tangent_lo`).
    pub(crate) tangent_lo: Option<(&'a [f32], f64)>,
}

/// `b - A x` for the CSC matrix `a` in double-double, rounded to f64 (the module's doc). The
/// rows of a column must be sorted and distinct (a canonical CSC pattern, as
/// `NewtonProblem::pattern` gives). Where the CPU has AVX2 and FMA, a copy compiled for them: there `mul_add` is one
/// instruction and a column's contiguous rows are vector code; elsewhere it is a call to a
/// software fma per non-zero. Both copies give the same bits (the transformations are
/// error-free, each row's additions are in the same order).
pub(crate) fn residual_dd(a: Csc<'_>, b: &[f64], x: &[f64]) -> Vec<f64> {
    residual_dd_with(a, b, x, use_fma())
}

/// Whether the CPU has AVX2 and FMA (the vector copy of the residual).
fn use_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`residual_dd`] with the copy chosen by the caller (`fma`: the AVX2 + FMA one; the CPU
/// must have both).
fn residual_dd_with(a: Csc<'_>, b: &[f64], x: &[f64], fma: bool) -> Vec<f64> {
    let mut hi = b.to_vec();
    let mut lo = vec![0.0; b.len()];
    #[cfg(target_arch = "x86_64")]
    if fma {
        // SAFETY: `fma` is only set where the CPU has AVX2 and FMA (`use_fma`).
        unsafe { subtract_product_fma(a, x, &mut hi, &mut lo) };
    } else {
        subtract_product(a, x, &mut hi, &mut lo);
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = fma;
        subtract_product(a, x, &mut hi, &mut lo);
    }
    hi.iter_mut().zip(&lo).for_each(|(h, l)| *h += l);
    hi
}

/// [`subtract_product`] compiled for AVX2 + FMA.
///
/// # Safety
///
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn subtract_product_fma(a: Csc<'_>, x: &[f64], hi: &mut [f64], lo: &mut [f64]) {
    subtract_product(a, x, hi, lo);
}

/// `(hi, lo) -= A x` in double-double: by columns that are one run of rows where the pattern
/// says so (`first_row`, no `row_idx` read), else by `row_idx`; with the low parts of a
/// compensated tangent where they are given.
#[inline(always)]
fn subtract_product(a: Csc<'_>, x: &[f64], hi: &mut [f64], lo: &mut [f64]) {
    let low = a.pattern.tangent_lo.filter(|v| v.0.len() == a.vals.len());
    match (a.pattern.first_row, low) {
        (Some(fr), Some(low)) => contiguous::<true>(a, low, fr, x, hi, lo),
        (Some(fr), None) => contiguous::<false>(a, (&[], 1.0), fr, x, hi, lo),
        (None, Some(low)) => scattered::<true>(a, low, x, hi, lo),
        (None, None) => scattered::<false>(a, (&[], 1.0), x, hi, lo),
    }
}

/// Values ahead of the current column whose cache lines [`contiguous`] prefetches
/// (contiguous columns). The residual streams the tangent's values once (15 MB at 10^4 3D
/// elements) in short columns (24 values), and waiting on their loads was half of its time;
/// measured (session 7, 10^4 3D solve, 10 refinements, three alternating runs each): a
/// residual 2.5-3.1 ms without prefetching, 2.0-2.3 ms 128 values ahead, 1.9-2.2 ms 256.
const DD_PREFETCH_AHEAD: usize = 256;

/// `(h, l) -= v xc` in double-double, with the value's low part `vl` (`LOW`): a low part is
/// at most an ulp of its value, so its product is added to `l` in f64: its own rounding is
/// `eps^2` of the value's product, below what the pair holds anyway (one pass over both
/// arrays instead of a second double-double pass for the low parts: measured in
/// docs/BENCHMARKS.md, "Session 11").
#[inline(always)]
fn update<const LOW: bool>(h: &mut f64, l: &mut f64, v: f64, vl: f64, xc: f64) {
    let (pr, e) = two_prod(-v, xc);
    let (s, t) = two_sum(*h, pr);
    *h = s;
    if LOW {
        *l += (t + e) - vl * xc;
    } else {
        *l += t + e;
    }
}

/// One column's run of rows `hs`, `ls` against its values `vs` (and low parts `vls`, f32
/// multiples of `scale`; not read without `LOW`).
#[inline(always)]
fn run<const LOW: bool>(
    hs: &mut [f64],
    ls: &mut [f64],
    vs: &[f64],
    vls: &[f32],
    scale: f64,
    xc: f64,
) {
    if LOW {
        let vv = vs.iter().zip(vls);
        for ((h, l), (&v, &vl)) in hs.iter_mut().zip(ls.iter_mut()).zip(vv) {
            update::<true>(h, l, v, f64::from(vl) * scale, xc);
        }
    } else {
        for ((h, l), &v) in hs.iter_mut().zip(ls.iter_mut()).zip(vs) {
            update::<false>(h, l, v, 0.0, xc);
        }
    }
}

/// `(hi, lo) -= A x` over contiguous columns (the rows of column `c` are `first_row[c] ..
/// first_row[c] + col_ptr[c + 1] - col_ptr[c]`), with (`LOW`) the low parts `(vlo, scale)`.
#[inline(always)]
fn contiguous<const LOW: bool>(
    a: Csc<'_>,
    (vlo, scale): (&[f32], f64),
    first_row: &[usize],
    x: &[f64],
    hi: &mut [f64],
    lo: &mut [f64],
) {
    let (col_ptr, vals) = (a.pattern.col_ptr, a.vals);
    for (c, &xc) in x.iter().enumerate() {
        let (pa, pb) = (col_ptr[c], col_ptr[c + 1]);
        let (ra, rb) = (first_row[c], first_row[c] + (pb - pa));
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            if let Some(ahead) = vals.get(pa + DD_PREFETCH_AHEAD..pb + DD_PREFETCH_AHEAD) {
                for k in (0..ahead.len()).step_by(8) {
                    // SAFETY: a prefetch has no effect on memory; the address is inside
                    // `vals`.
                    unsafe { _mm_prefetch::<_MM_HINT_T0>(ahead[k..].as_ptr() as *const i8) };
                }
            }
            if LOW {
                if let Some(ahead) = vlo.get(pa + DD_PREFETCH_AHEAD..pb + DD_PREFETCH_AHEAD) {
                    for k in (0..ahead.len()).step_by(16) {
                        // SAFETY: as above, inside `vlo` (16 f32 a cache line).
                        unsafe { _mm_prefetch::<_MM_HINT_T0>(ahead[k..].as_ptr() as *const i8) };
                    }
                }
            }
        }
        let hs = &mut hi[ra..rb];
        let ls = &mut lo[ra..rb];
        let vls = if LOW { &vlo[pa..pb] } else { &[][..] };
        run::<LOW>(hs, ls, &vals[pa..pb], vls, scale, xc);
    }
}

/// `(hi, lo) -= A x` by `row_idx` (per column, its rows as one contiguous range where they
/// are, else one by one), with (`LOW`) the low parts `(vlo, scale)`.
#[inline(always)]
fn scattered<const LOW: bool>(
    a: Csc<'_>,
    (vlo, scale): (&[f32], f64),
    x: &[f64],
    hi: &mut [f64],
    lo: &mut [f64],
) {
    let (col_ptr, row_idx, vals) = (a.pattern.col_ptr, a.pattern.row_idx, a.vals);
    let low = |p0: usize, p1: usize| if LOW { &vlo[p0..p1] } else { &[][..] };
    for (c, &xc) in x.iter().enumerate() {
        let (p0, p1) = (col_ptr[c], col_ptr[c + 1]);
        if p1 == p0 {
            continue;
        }
        let (r0, r1) = (row_idx[p0], row_idx[p1 - 1]);
        if r1 >= r0 && r1 - r0 == p1 - p0 - 1 && r1 < hi.len() {
            // Sorted, distinct rows spanning exactly p1 - p0 indices: contiguous r0..=r1.
            let hs = &mut hi[r0..=r1];
            let ls = &mut lo[r0..=r1];
            run::<LOW>(hs, ls, &vals[p0..p1], low(p0, p1), scale, xc);
        } else {
            for (k, (&i, &v)) in row_idx[p0..p1].iter().zip(&vals[p0..p1]).enumerate() {
                let vl = if LOW {
                    f64::from(vlo[p0 + k]) * scale
                } else {
                    0.0
                };
                update::<LOW>(&mut hi[i], &mut lo[i], v, vl, xc);
            }
        }
    }
}

/// Both copies of the double-double residual `b - A x` (the dispatching one, AVX2 + FMA
/// where the CPU has them, and the portable body), for tests/it/lib_units.rs (the library
/// has no unit-test build, `[lib] test = false`). `A` is CSC: `col_ptr`, `row_idx`, `vals`,
/// and `first_row` for the contiguous-column path (`NewtonProblem::contiguous_first_rows`);
/// `vlo` the values' low parts of a double-double tangent and their scale
/// (`NewtonProblem::tangent_lo`).
#[doc(hidden)]
pub fn residual_dd_copies(
    col_ptr: &[usize],
    row_idx: &[usize],
    first_row: Option<&[usize]>,
    (vals, vlo): (&[f64], Option<(&[f32], f64)>),
    b: &[f64],
    x: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let a = Csc {
        pattern: DdPattern {
            col_ptr,
            row_idx,
            first_row,
            tangent_lo: vlo,
        },
        vals,
    };
    (residual_dd(a, b, x), residual_dd_with(a, b, x, false))
}
