//! The element loop of the static assembly, specialised per kernel variant.
//!
//! `Discretization::assemble` (crate `enbeam`, module `assembly`) is the generic loop: it
//! evaluates the basis at every quadrature point, holds jets and stresses in `Vec`s and calls
//! the kernel through `&dyn PointKernel`. That costs 250-700 ns a quadrature point around a 2-11 ns kernel. This
//! module is the same sum with everything the variant fixes known at compile time:
//! - the kernel's free functions (`generated/kernels/*::stress_tangent_block`) called
//!   directly, one monomorphised loop per variant (no `dyn` per point, the kernel can be
//!   inlined), with the section-constant block (`section_block`) computed once per assembly;
//! - jets, stresses and tangent values in arrays of the variant's sizes (`NJ` jets, `NT`
//!   tangent non-zeros), the element in `NF` fields x `NL` local functions;
//! - the basis values and quadrature weights tabulated once per distinct element
//!   ([`BasisTables`]: one table for a uniform Hermite mesh, a few for uniform B-splines);
//! - the element matrix in field blocks `[fj][fk][a][b]`, so each tangent entry updates one
//!   contiguous `NL x NL` block, and a scatter that walks the element's contiguous band.
//!
//! The sum is term by term the generic loop's, so the results agree to round-off
//! (tests/it/element_loop.rs compares both paths on every variant).

use crate::basis::{BasisKind, LocalBasis, Space};
use crate::double_double::{add_at, two_sum, LowParts};
use crate::element_data::{admissible, ElementData, InertiaCoeffs};
use crate::error::{Error, Result};
use crate::generated::kernels as k;
use crate::kernel::SectionConstants;

/// Basis values and weights at the quadrature points of the distinct elements of a mesh.
///
/// A table holds, per quadrature point, the weight `h / 2 w_q` and the values, first and
/// second physical derivatives of the `nl` local functions: `1 + 3 nl` numbers. Consecutive
/// elements whose tables agree to the round-off of the node coordinates (Hermite, `max(1e-12,
/// 16 eps s / h)` of each row's largest entry; B-splines 1e-14) share one: a uniform Hermite
/// mesh has a single table, the uniform element's, no less exact than per-element ones.
#[derive(Clone, Debug, Default)]
pub struct BasisTables {
    nl: usize,
    nq: usize,
    data: Vec<f64>,
    of_element: Vec<u32>,
}

impl BasisTables {
    /// Tabulates the basis of `space` at the Gauss points `quad` of every element.
    pub fn new(space: &Space, quad: &(Vec<f64>, Vec<f64>)) -> BasisTables {
        let nl = space.local();
        let nq = quad.0.len();
        let stride = nq * (1 + 3 * nl);
        let mut t = BasisTables {
            nl,
            nq,
            data: Vec::new(),
            of_element: Vec::with_capacity(space.n_elements()),
        };
        let mut lb = LocalBasis::default();
        let mut cur = vec![0.0; stride];
        for e in 0..space.n_elements() {
            let (a, b) = (space.nodes[e], space.nodes[e + 1]);
            let h = b - a;
            for (i, (x, w)) in quad.0.iter().zip(&quad.1).enumerate() {
                space.eval_reference(e, 0.5 * (x + 1.0), &mut lb);
                let row = &mut cur[i * (1 + 3 * nl)..(i + 1) * (1 + 3 * nl)];
                row[0] = 0.5 * h * w;
                for d in 0..3 {
                    row[1 + d * nl..1 + (d + 1) * nl].copy_from_slice(lb.d(d));
                }
            }
            let n_tables = t.data.len() / stride;
            // Hermite: the nodes carry round-off of `eps s`, so an element length is known to
            // `eps s / h` of itself, and each element's functions are its own: tables that
            // differ by less are the same element. B-splines: a function spans p + 1
            // elements, whose tables must stay consistent with each other and with the end
            // elements' (computed from the actual knots), so only tables equal to 1e-14 are
            // shared (the interior of a uniform mesh up to a few hundred elements).
            let tol = match space.kind {
                BasisKind::Hermite => (16.0 * f64::EPSILON * b.abs().max(a.abs()) / h).max(1e-12),
                BasisKind::BSpline { .. } => 1e-14,
            };
            let same = n_tables > 0 && close(&t.data[(n_tables - 1) * stride..], &cur, nl, tol);
            if !same {
                t.data.extend_from_slice(&cur);
            }
            t.of_element.push((t.data.len() / stride - 1) as u32);
        }
        t
    }

    /// Number of distinct tables.
    pub fn distinct(&self) -> usize {
        let stride = self.nq * (1 + 3 * self.nl);
        self.data.len() / stride.max(1)
    }

    /// The table of element `e`: `nq` rows of `[w, phi (nl), phi' (nl), phi'' (nl)]`.
    #[inline]
    fn of(&self, e: usize) -> &[f64] {
        let stride = self.nq * (1 + 3 * self.nl);
        let i = self.of_element[e] as usize;
        &self.data[i * stride..(i + 1) * stride]
    }
}

/// Whether two element tables agree row by row to `tol` of the row's largest entry.
fn close(a: &[f64], b: &[f64], nl: usize, tol: f64) -> bool {
    a.chunks(1 + 3 * nl)
        .zip(b.chunks(1 + 3 * nl))
        .all(|(ra, rb)| {
            let near = |x: &[f64], y: &[f64]| {
                let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                x.iter().zip(y).all(|(p, q)| (p - q).abs() <= tol * scale)
            };
            near(&ra[..1], &rb[..1])
                && (0..3).all(|d| {
                    near(
                        &ra[1 + d * nl..1 + (d + 1) * nl],
                        &rb[1 + d * nl..1 + (d + 1) * nl],
                    )
                })
        })
}

/// A kernel variant's point functions at fixed sizes: `NJ` jets, `NT` tangent non-zeros.
pub trait FixedKernel<const NJ: usize, const NT: usize> {
    /// `(field, derivative order)` of each jet (the calling convention of `numerics/kernel.rs`).
    const JETS: [(usize, usize); NJ];
    /// The tangent's structural non-zeros `(j, k)`.
    const PATTERN: [(u8, u8); NT];
    /// The section-constant products the point code reads (`section_block` of the module),
    /// computed once per assembly.
    type Block;
    /// The block of a section.
    fn block(c: &SectionConstants) -> Self::Block;
    /// `n = N(q)`.
    fn stress(q: &[f64; NJ], b: &Self::Block, n: &mut [f64; NJ]);
    /// `n = N(q)`, `t` = the tangent's non-zeros.
    fn stress_tangent(q: &[f64; NJ], b: &Self::Block, n: &mut [f64; NJ], t: &mut [f64; NT]);
}

/// The specialised assembly: same contract as `Discretization::assemble_compensated` (the
/// residual, and the tangent into the values and, if given, its scatter's rounding errors
/// into the low parts).
pub type FixedAssembly = fn(
    &ElementData,
    &[f64],
    &mut [f64],
    Option<&mut [f64]>,
    Option<LowParts<'_>>,
    f64,
) -> Result<()>;

/// The specialised loop of the discretisation's kernel and basis, if there is one (Hermite
/// or any basis with 4 local functions, i.e. cubic B-splines, for every emitted variant).
pub fn fixed_assembly(d: &ElementData) -> Option<FixedAssembly> {
    if d.space.local() != 4 {
        return None;
    }
    let info = d.kernel.info();
    // Dynamic variants re-export their static sibling's stress functions.
    let base = format!("{}_{}", info.theory, info.fields);
    macro_rules! pick {
        ($($name:literal => $m:ident, $nf:literal;)*) => {
            match base.as_str() {
                $($name => {
                    struct K;
                    impl FixedKernel<{ k::$m::N_JETS }, { k::$m::TANGENT_PATTERN.len() }> for K {
                        const JETS: [(usize, usize); k::$m::N_JETS] = jets_of::<{ k::$m::N_JETS }>();
                        const PATTERN: [(u8, u8); k::$m::TANGENT_PATTERN.len()] = k::$m::TANGENT_PATTERN;
                        type Block = [f64; k::$m::N_SECTION];
                        #[inline(always)]
                        fn block(c: &SectionConstants) -> Self::Block {
                            k::$m::section_block(c)
                        }
                        #[inline(always)]
                        fn stress(
                            q: &[f64; k::$m::N_JETS],
                            b: &Self::Block,
                            n: &mut [f64; k::$m::N_JETS],
                        ) {
                            k::$m::stress_block(q, b, n)
                        }
                        #[inline(always)]
                        fn stress_tangent(
                            q: &[f64; k::$m::N_JETS],
                            b: &Self::Block,
                            n: &mut [f64; k::$m::N_JETS],
                            t: &mut [f64; k::$m::TANGENT_PATTERN.len()],
                        ) {
                            k::$m::stress_tangent_block(q, b, n, t)
                        }
                    }
                    // The kernel's pattern must be the one the runtime reads from its info.
                    if k::$m::TANGENT_PATTERN[..] != info.tangent_pattern[..]
                        || K::JETS[..] != d.jets[..]
                    {
                        return None;
                    }
                    Some(assemble::<
                        { k::$m::N_JETS },
                        { k::$m::TANGENT_PATTERN.len() },
                        4,
                        $nf,
                        { $nf * $nf },
                        K,
                    > as FixedAssembly)
                })*
                _ => None,
            }
        };
    }
    pick! {
        "enhanced_3d" => enhanced_3d_static, 4;
        "naive_3d" => naive_3d_static, 4;
        "linear_3d" => linear_3d_static, 4;
        "exact_3d" => exact_3d_static, 4;
        "rod_3d" => rod_3d_static, 4;
        "enhanced_planar" => enhanced_planar_static, 2;
        "naive_planar" => enhanced_planar_static, 2;
        "linear_planar" => linear_planar_static, 2;
        "exact_planar" => exact_planar_static, 2;
        "rod_planar" => rod_planar_static, 2;
    }
}

/// The stress jets of the calling convention: 3d `u1, u2, v1, v2, w1, w2, g0, g1`, planar
/// `u1, u2, v1, v2` (checked against the kernel's info before use).
const fn jets_of<const NJ: usize>() -> [(usize, usize); NJ] {
    const ALL: [(usize, usize); 8] = [
        (0, 1),
        (0, 2),
        (1, 1),
        (1, 2),
        (2, 1),
        (2, 2),
        (3, 0),
        (3, 1),
    ];
    let mut out = [(0, 0); NJ];
    let mut i = 0;
    while i < NJ {
        out[i] = ALL[i];
        i += 1;
    }
    out
}

/// Whether the AVX2 copies of the element loops run: the CPU has AVX2 and
/// [`force_baseline_simd`] is off on this thread.
#[cfg(target_arch = "x86_64")]
fn use_avx2() -> bool {
    !FORCE_BASELINE.with(|f| f.get()) && std::arch::is_x86_feature_detected!("avx2")
}

/// The operations of the element loops that each copy ([`multiversioned`]) implements its
/// own way: the `4 x 4` transpose of the scatter, and the multiply-add of the sums.
///
/// The multiply-add is `a * b + c` rounded twice in both copies. A fused one (`f64::mul_add`
/// under `#[target_feature(enable = "avx2,fma")]`, one `vfmadd` each) was tried in the AVX2
/// copy: 2,991 against 3,318 instructions an element (enhanced 3D), but it moved the
/// tangent's round-off, and with it where Newton stops at the round-off floor of 10^4
/// planar elements: tests/it/newton_floor.rs `fine_meshes_converge_in_few_iterations_at_the_floor`
/// saw the accelerated iteration's tip 1.4e-8 from its reference (bound 1e-8; 3e-11 without
/// FMA), whether the residual's multiply-adds were fused too or only the tangent's. This is
/// the one place to switch it back on (the copies then agree to round-off, not bit for bit).
trait Mac {
    /// `a * b + c`.
    fn mac(a: f64, b: f64, c: f64) -> f64;

    /// `y = a x + y`, entry by entry ([`Mac::mac`]).
    #[inline(always)]
    fn axpy<const N: usize>(a: f64, x: &[f64; N], y: &mut [f64; N]) {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi = Self::mac(a, *xi, *yi);
        }
    }

    /// The columns of the `4 x 4` matrix whose rows are `rows`: `out[b][a] = rows[a][b]`.
    ///
    /// # Safety
    ///
    /// The CPU must support the instructions of the implementation ([`Avx2`]: AVX).
    unsafe fn transpose4(rows: [&[f64; 4]; 4]) -> [[f64; 4]; 4];
}

/// The baseline copy: `a * b + c` rounded twice (multiply, then add; the x86-64 baseline has
/// no FMA instruction, and `f64::mul_add` would be a libm call there), the transpose entry
/// by entry.
struct Plain;

impl Mac for Plain {
    #[inline(always)]
    fn mac(a: f64, b: f64, c: f64) -> f64 {
        a * b + c
    }

    #[inline(always)]
    unsafe fn transpose4(rows: [&[f64; 4]; 4]) -> [[f64; 4]; 4] {
        std::array::from_fn(|b| std::array::from_fn(|a| rows[a][b]))
    }
}

/// The AVX2 copy: `a * b + c` rounded twice as in the baseline (see [`Mac`] for the fused
/// one), the transpose in four 128-bit inserts and four unpacks (the compiler's own code for
/// the scatter gathered each 4-vector from four scalar loads).
#[cfg(target_arch = "x86_64")]
struct Avx2;

#[cfg(target_arch = "x86_64")]
impl Mac for Avx2 {
    #[inline(always)]
    fn mac(a: f64, b: f64, c: f64) -> f64 {
        a * b + c
    }

    #[inline(always)]
    unsafe fn transpose4(rows: [&[f64; 4]; 4]) -> [[f64; 4]; 4] {
        use std::arch::x86_64::{
            __m256d, _mm256_castpd128_pd256, _mm256_insertf128_pd, _mm256_unpackhi_pd,
            _mm256_unpacklo_pd, _mm_loadu_pd,
        };
        // SAFETY: the caller guarantees AVX; every load reads 2 of a row's 4 values.
        unsafe {
            let [r0, r1, r2, r3] = rows.map(|r| r.as_ptr());
            // t0 = [r0[0], r0[1], r2[0], r2[1]], t1 the same of rows 1 and 3, t2 and t3 of
            // their last two entries; the unpacks interleave them into columns.
            let t0 = _mm256_insertf128_pd::<1>(
                _mm256_castpd128_pd256(_mm_loadu_pd(r0)),
                _mm_loadu_pd(r2),
            );
            let t1 = _mm256_insertf128_pd::<1>(
                _mm256_castpd128_pd256(_mm_loadu_pd(r1)),
                _mm_loadu_pd(r3),
            );
            let t2 = _mm256_insertf128_pd::<1>(
                _mm256_castpd128_pd256(_mm_loadu_pd(r0.add(2))),
                _mm_loadu_pd(r2.add(2)),
            );
            let t3 = _mm256_insertf128_pd::<1>(
                _mm256_castpd128_pd256(_mm_loadu_pd(r1.add(2))),
                _mm_loadu_pd(r3.add(2)),
            );
            let cols: [__m256d; 4] = [
                _mm256_unpacklo_pd(t0, t1),
                _mm256_unpackhi_pd(t0, t1),
                _mm256_unpacklo_pd(t2, t3),
                _mm256_unpackhi_pd(t2, t3),
            ];
            std::mem::transmute::<[__m256d; 4], [[f64; 4]; 4]>(cols)
        }
    }
}

thread_local! {
    static FORCE_BASELINE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Makes the element loops on the calling thread run their baseline (SSE2) copy even on a CPU
/// with AVX2 (`true`); returns the previous setting. For tests and benchmarks that compare the
/// two copies.
pub fn force_baseline_simd(on: bool) -> bool {
    FORCE_BASELINE.with(|f| f.replace(on))
}

/// Defines `$name`, which runs `$body` in its AVX2 copy `$avx` when the CPU has AVX2
/// ([`use_avx2`]) and in the baseline copy otherwise, and `$avx` itself: `$body` (an
/// `#[inline(always)]` function, generic over its operations [`Mac`]) inlined into a
/// function compiled with AVX2 enabled, with [`Avx2`]; the baseline copy gets [`Plain`].
///
/// Why: the contractions of the element loops are `4 x 4` block updates (`NL = 4`): one
/// 256-bit register a row with AVX2 against two 128-bit ones with the x86-64 baseline (SSE2)
/// the crate is compiled for; the rest of the program stays baseline, so the binary runs on
/// any x86-64 CPU. `fma` is not enabled ([`Mac`] says why): without it every vector lane
/// does the same IEEE multiply and add as the scalar code (Rust never contracts `a * b + c`
/// and does not reassociate the sums), so both copies give bit-identical results
/// (tests/it/element_loop.rs checks it).
macro_rules! multiversioned {
    (
        $(#[$meta:meta])*
        fn $name:ident / $avx:ident => $body:ident
        [$($generics:tt)*] [$($targs:tt)*]
        ($($arg:ident: $aty:ty),* $(,)?) -> $ret:ty
    ) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        fn $name<$($generics)*>($($arg: $aty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            if use_avx2() {
                // SAFETY: `use_avx2` checked that the CPU supports AVX2.
                return unsafe { $avx::<$($targs)*>($($arg),*) };
            }
            $body::<$($targs)*, Plain>($($arg),*)
        }

        /// The body compiled with AVX2 enabled ([`multiversioned`]).
        ///
        /// # Safety
        ///
        /// The CPU must support AVX2 ([`use_avx2`]).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $avx<$($generics)*>($($arg: $aty),*) -> $ret {
            $body::<$($targs)*, Avx2>($($arg),*)
        }
    };
}

multiversioned! {
    /// The monomorphised element loop (see the module doc), in its AVX2 copy when the CPU
    /// has AVX2.
    fn assemble / assemble_avx2 => assemble_body
    [const NJ: usize, const NT: usize, const NL: usize, const NF: usize, const NB: usize, K: FixedKernel<NJ, NT>]
    [NJ, NT, NL, NF, NB, K]
    (d: &ElementData, q: &[f64], r: &mut [f64], vals: Option<&mut [f64]>, lo: Option<LowParts<'_>>, kscale: f64) -> Result<()>
}

/// The element loop's body. `NB = NF * NF` field blocks. With `lo` (and `vals`), the
/// scatter is compensated ([`scatter`]).
#[inline(always)]
fn assemble_body<
    const NJ: usize,
    const NT: usize,
    const NL: usize,
    const NF: usize,
    const NB: usize,
    K: FixedKernel<NJ, NT>,
    M: Mac,
>(
    d: &ElementData,
    q: &[f64],
    r: &mut [f64],
    vals: Option<&mut [f64]>,
    lo: Option<LowParts<'_>>,
    kscale: f64,
) -> Result<()> {
    debug_assert_eq!(NB, NF * NF);
    r.iter_mut().for_each(|x| *x = 0.0);
    let tables = &d.tables;
    let c = K::block(&d.consts);
    let row_len = 1 + 3 * NL;
    let pos = |want: (usize, usize)| K::JETS.iter().position(|&j| j == want);
    let (u1_jet, v1_jet, w1_jet) = (pos((0, 1)), pos((1, 1)), pos((2, 1)));
    let rod_chart = d.rod_chart;
    let want_k = vals.is_some();
    let mut vals = vals;
    let mut lo = lo;
    // The element's coefficients by local function: `cft[a][f]`.
    let mut cft = [[0.0; NF]; NL];
    let mut kb = [[[0.0; NL]; NL]; NB];
    let mut bas = [[0.0; NL]; 3];
    let mut qj = [0.0; NJ];
    let mut n = [0.0; NJ];
    let mut t = [0.0; NT];
    // Deferred contraction (see `contract_element`): the weighted tangent values of the
    // element's points and the basis products of its table, recomputed when the table changes.
    let nq = tables.of(0).len() / row_len;
    let deferred = nq <= NQ_MAX;
    let mut tq = [[0.0; NT]; NQ_MAX];
    let mut products = [[[[0.0; NL]; NL]; NQ_MAX]; 9];
    let mut products_of: Option<*const f64> = None;
    // Deferred residual (see `contract_residual`): the stresses of the element's points and
    // the weighted basis rows of its table.
    let mut nv = [[0.0; NJ]; NQ_MAX];
    let mut wbas = [[[0.0; NL]; 3]; NQ_MAX];
    let mut wbas_of: Option<*const f64> = None;
    for e in 0..d.space.n_elements() {
        let first = d.space.first(e) * NF;
        for a in 0..NL {
            for f in 0..NF {
                cft[a][f] = q[first + a * NF + f];
            }
        }
        let mut re = [[0.0; NL]; NF];
        // Deferred, every block of the pattern is stored by its first non-zero
        // (`contract_element`) and the others stay at their initial zero: nothing to clear.
        if want_k && !deferred {
            kb = [[[0.0; NL]; NL]; NB];
        }
        let table = tables.of(e);
        if want_k && deferred && products_of != Some(table.as_ptr()) {
            basis_products::<NL>(table, &mut products);
            products_of = Some(table.as_ptr());
        }
        if deferred && wbas_of != Some(table.as_ptr()) {
            weighted_basis::<NL>(table, &mut wbas);
            wbas_of = Some(table.as_ptr());
        }
        for (iq, row) in table.chunks_exact(row_len).enumerate() {
            let wt = row[0];
            for (dd, b) in bas.iter_mut().enumerate() {
                b.copy_from_slice(&row[1 + dd * NL..1 + (dd + 1) * NL]);
            }
            // Every field's value and derivatives at the point, `fd[dd][f]`, one vector
            // multiply-add a local function (the jets are among them).
            let mut fd = [[0.0; NF]; 3];
            for (dd, v) in fd.iter_mut().enumerate() {
                for f in 0..NF {
                    v[f] = bas[dd][0] * cft[0][f];
                }
                for a in 1..NL {
                    M::axpy(bas[dd][a], &cft[a], v);
                }
            }
            for (x, &(f, dd)) in qj.iter_mut().zip(&K::JETS) {
                *x = fd[dd][f];
            }
            if let Some(i) = u1_jet {
                let at = |j: Option<usize>| j.map_or(0.0, |j| qj[j]);
                let p = 1.0 + qj[i];
                if p.is_nan() || p <= 0.0 || rod_chart {
                    if let Err(err) =
                        admissible(rod_chart, d.point_s(e, iq), p, at(v1_jet), at(w1_jet))
                    {
                        // Deferred, the earlier points' outputs are not probed yet: their
                        // error comes first, as point by point.
                        if deferred {
                            non_finite_point(d, e, &nv[..iq], want_k.then_some(&tq[..iq]))?;
                        }
                        return Err(err);
                    }
                }
            }
            // Deferred, the kernel writes the point's tangent straight into `tq` (the
            // weight is in the table's products, `kscale` applied once per block).
            // The same for the stresses (the weight in the table's weighted basis rows).
            let tp: &mut [f64; NT] = if deferred { &mut tq[iq] } else { &mut t };
            let np: &mut [f64; NJ] = if deferred { &mut nv[iq] } else { &mut n };
            if want_k {
                K::stress_tangent(&qj, &c, np, tp);
            } else {
                K::stress(&qj, &c, np);
            }
            // Any NaN or infinity among the outputs makes this sum NaN. Deferred, the
            // element's points are probed together after the loop.
            if !deferred {
                let mut probe = np.iter().fold(0.0, |acc, x| acc + x * 0.0);
                if want_k {
                    probe += tp.iter().fold(0.0, |acc, x| acc + x * 0.0);
                }
                if probe.is_nan() {
                    return Err(Error::Inadmissible {
                        s: d.point_s(e, iq),
                        what: "non-finite stress".into(),
                    });
                }
            }
            if !deferred {
                for (j, &(f, dd)) in K::JETS.iter().enumerate() {
                    M::axpy(wt * n[j], &bas[dd], &mut re[f]);
                }
            }
            if want_k && !deferred {
                add_pattern::<NL, NF, NB, NJ, NT, M>(
                    &mut kb,
                    &bas,
                    &K::JETS,
                    &K::PATTERN,
                    &t,
                    wt * kscale,
                );
            }
        }
        if deferred {
            // The probe of the element's stresses (and tangent values): four independent
            // running sums (vector code), the point looked up only if one is NaN.
            let mut probe = probe4::<M>(nv[..nq].as_flattened());
            if want_k {
                probe += probe4::<M>(tq[..nq].as_flattened());
            }
            if probe.is_nan() {
                non_finite_point(d, e, &nv[..nq], want_k.then_some(&tq[..nq]))?;
            }
            contract_residual::<NL, NF, NJ, M>(&mut re, &wbas, nq, &K::JETS, &nv);
        }
        if want_k && deferred {
            contract_element::<NL, NF, NB, NJ, NT, M>(
                &mut kb,
                &products,
                nq,
                &K::JETS,
                &K::PATTERN,
                const { &first_in_block::<NJ, NT, NF>(&K::JETS, &K::PATTERN) },
                &tq,
                kscale,
            );
        }
        for a in 0..NL {
            for f in 0..NF {
                r[first + a * NF + f] += re[f][a];
            }
        }
        if let Some(v) = vals.as_deref_mut() {
            scatter::<NL, NF, NB, M>(d, first, &kb, v, lo.as_mut());
        }
    }
    Ok(())
}

/// `sum x * 0` over `x` in four interleaved running sums: NaN exactly when some `x` is NaN or
/// infinite (`inf * 0` is NaN), and a vector multiply-add per four values.
#[inline(always)]
fn probe4<M: Mac>(x: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let chunks = x.chunks_exact(4);
    let rest = chunks.remainder();
    for ch in chunks {
        for (s, v) in acc.iter_mut().zip(ch) {
            *s = M::mac(*v, 0.0, *s);
        }
    }
    for (s, v) in acc.iter_mut().zip(rest) {
        *s = M::mac(*v, 0.0, *s);
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// The error of the first of an element's points (`nv[iq]` its stresses, `tq[iq]` its
/// tangent values, if given) with a NaN or infinite output, if any: the error of the
/// point-by-point probe.
#[cold]
fn non_finite_point<const NJ: usize, const NT: usize>(
    d: &ElementData,
    e: usize,
    nv: &[[f64; NJ]],
    tq: Option<&[[f64; NT]]>,
) -> Result<()> {
    for (iq, n) in nv.iter().enumerate() {
        let bad = |v: &[f64]| v.iter().any(|x| !x.is_finite());
        if bad(n) || tq.is_some_and(|t| bad(&t[iq])) {
            return Err(Error::Inadmissible {
                s: d.point_s(e, iq),
                what: "non-finite stress".into(),
            });
        }
    }
    Ok(())
}

/// Adds the element matrix `kb` (field blocks `[fj * NF + fk][a][b]`) at the element's first
/// global dof `first` into the free pattern's values. An element without fixed dofs (all but
/// the ends) has contiguous free rows, written without lookups (with `NL = NF = 4`, four
/// columns at a time, [`scatter_columns`]).
///
/// With `lo`, compensated: every sum into `vals` is a TwoSum, its rounding error added to
/// `lo` ([`LowParts`]), so `vals` gets the same bits as without and `vals + lo` holds the sum
/// of the element matrices far beyond f64 (the element matrices themselves stay f64). An entry at a node
/// is the sum of its neighbours' contributions, and rounding that sum to f64 is what limits
/// Newton from a deformed state on a fine mesh (docs/BENCHMARKS.md, "Session 11"): one ulp of
/// an entry of size `EI/h^3` against forces of size `EI/L^3` in the smooth modes.
#[inline(always)]
fn scatter<const NL: usize, const NF: usize, const NB: usize, M: Mac>(
    d: &ElementData,
    first: usize,
    kb: &[[[f64; NL]; NL]; NB],
    vals: &mut [f64],
    lo: Option<&mut LowParts<'_>>,
) {
    let mut lo = lo.filter(|l| l.values.len() == vals.len());
    let nd = NL * NF;
    let fr0 = d.free_of[first];
    // The free dofs are numbered in increasing global order (`Discretization::new`), so the
    // element's dofs are all free, with contiguous numbers, exactly when its first and last
    // are free and `nd - 1` apart.
    let contiguous = fr0 != usize::MAX && d.free_of[first + nd - 1] == fr0 + nd - 1;
    debug_assert_eq!(
        contiguous,
        fr0 != usize::MAX && (1..nd).all(|i| d.free_of[first + i] == fr0 + i)
    );
    if contiguous {
        if let Ok(flat) = <&[f64; 256]>::try_from(kb.as_flattened().as_flattened()) {
            if scatter_columns::<M>(d, fr0, flat, vals, lo.as_deref_mut()) {
                return;
            }
        }
    }
    for b in 0..NL {
        for fk in 0..NF {
            let col = d.free_of[first + b * NF + fk];
            if col == usize::MAX {
                continue;
            }
            let base = d.column_base(col);
            if contiguous && lo.is_none() {
                let out = &mut vals[base + fr0..base + fr0 + nd];
                for a in 0..NL {
                    for fj in 0..NF {
                        out[a * NF + fj] += kb[fj * NF + fk][a][b];
                    }
                }
                continue;
            }
            for a in 0..NL {
                for fj in 0..NF {
                    let row = d.free_of[first + a * NF + fj];
                    if row == usize::MAX {
                        continue;
                    }
                    add_at(vals, lo.as_deref_mut(), base + row, kb[fj * NF + fk][a][b]);
                }
            }
        }
    }
}

/// [`scatter`] of an interior element with `NL = NF = 4` (`kb` flattened, 16 field blocks of
/// `4 x 4`), whose 16 free dofs `fr0..fr0 + 16` are contiguous: for each field `fk`, the
/// element's columns `(b, fk)` (`b = 0..4`) at once, each 4-vector `(a, fj = 0..4)` of them a
/// column of the `4 x 4` matrix of rows `kb[fj * 4 + fk][a]` ([`Mac::transpose4`]), added
/// with one vector add. Returns `false`, having written nothing, unless the 16 columns'
/// entries of rows `fr0..fr0 + 16` lie in `vals` in increasing order without overlap (always
/// the case in the banded CSC pattern).
#[inline(always)]
fn scatter_columns<M: Mac>(
    d: &ElementData,
    fr0: usize,
    kb: &[f64; 256],
    vals: &mut [f64],
    lo: Option<&mut LowParts<'_>>,
) -> bool {
    // pos[c]: the entry of row fr0 in the element's column c (free column fr0 + c).
    let mut pos = [0usize; 16];
    for (c, p) in pos.iter_mut().enumerate() {
        *p = d.column_base(fr0 + c) + fr0;
    }
    if (0..15).any(|c| pos[c] + 16 > pos[c + 1]) || pos[15] + 16 > vals.len() {
        return false;
    }
    let row = |blk: usize, a: usize| -> &[f64; 4] {
        let start = (blk * 4 + a) * 4;
        kb[start..start + 4].try_into().expect("4 entries")
    };
    let mut lo = lo;
    for fk in 0..4 {
        // The element's columns (b, fk), b = 0..4, are free columns fr0 + 4 b + fk.
        let mut cols = four_columns(vals, &pos, fk);
        let mut lcols = lo
            .as_deref_mut()
            .map(|l| (four_columns(l.values, &pos, fk), 1.0 / l.scale));
        for a in 0..4 {
            // SAFETY: `M` is `Avx2` only in the AVX2 copy, which runs after `use_avx2`.
            let t = unsafe {
                M::transpose4([row(fk, a), row(4 + fk, a), row(8 + fk, a), row(12 + fk, a)])
            };
            for (k, (col, tb)) in cols.iter_mut().zip(&t).enumerate() {
                let out = &mut col[a * 4..a * 4 + 4];
                match lcols.as_mut() {
                    None => {
                        for fj in 0..4 {
                            out[fj] += tb[fj];
                        }
                    }
                    Some((lc, inv)) => {
                        // Compensated ([`scatter`]): four independent TwoSums (vector code),
                        // then their scaled errors into the f32 low parts.
                        let mut e4 = [0.0f64; 4];
                        for fj in 0..4 {
                            let (s, e) = two_sum(out[fj], tb[fj]);
                            out[fj] = s;
                            e4[fj] = e * *inv;
                        }
                        let lout: &mut [f32; 4] = (&mut lc[k][a * 4..a * 4 + 4])
                            .try_into()
                            .expect("4 entries");
                        for fj in 0..4 {
                            lout[fj] += e4[fj] as f32;
                        }
                    }
                }
            }
        }
    }
    true
}

/// The 16-entry runs of rows `fr0..fr0 + 16` of the element's columns `(b, fk)`, `b = 0..4`
/// (free columns `fr0 + 4 b + fk`), in `vals` (or its low parts) at the positions `pos`
/// ([`scatter_columns`], which has checked that they increase by at least 16).
#[inline(always)]
fn four_columns<'v, T>(vals: &'v mut [T], pos: &[usize; 16], fk: usize) -> [&'v mut [T]; 4] {
    let (c0, rest) = vals[pos[fk]..].split_at_mut(pos[4 + fk] - pos[fk]);
    let (c1, rest) = rest.split_at_mut(pos[8 + fk] - pos[4 + fk]);
    let (c2, c3) = rest.split_at_mut(pos[12 + fk] - pos[8 + fk]);
    [&mut c0[..16], &mut c1[..16], &mut c2[..16], &mut c3[..16]]
}

/// A dynamic variant's inertia function at fixed sizes: `NI` inertia jets and the mass,
/// gyroscopic and inertia-stiffness patterns' `NM`, `NG`, `NS` non-zeros.
pub trait FixedInertia<const NI: usize, const NM: usize, const NG: usize, const NS: usize> {
    /// `(field, derivative order)` of each inertia jet (`numerics/kernel.rs`).
    const IJETS: [(usize, usize); NI];
    /// `dF_j / d qa_k` non-zeros.
    const MASS: [(u8, u8); NM];
    /// `dF_j / d qv_k` non-zeros.
    const GYRO: [(u8, u8); NG];
    /// `dF_j / d qd_k` non-zeros.
    const STIFF: [(u8, u8); NS];
    /// The inertia forces and their derivatives on the three patterns.
    #[allow(clippy::too_many_arguments)]
    fn inertia(
        qd: &[f64; NI],
        qv: &[f64; NI],
        qa: &[f64; NI],
        c: &SectionConstants,
        f: &mut [f64; NI],
        m: &mut [f64; NM],
        g: &mut [f64; NG],
        s: &mut [f64; NS],
    );
}

/// The specialised inertia assembly: same contract as
/// `Discretization::assemble_inertia` (adds into `r` and `vals`).
pub type FixedInertiaAssembly = fn(
    &ElementData,
    &[f64],
    &[f64],
    &[f64],
    &mut [f64],
    Option<&mut [f64]>,
    InertiaCoeffs,
) -> Result<()>;

/// The inertia jets of the calling convention: 3d `u, v, w, u1, v1, w1, g0`, planar `u, v,
/// u1, v1` (checked against the kernel's info before use).
const fn ijets_of<const NI: usize>() -> [(usize, usize); NI] {
    const ALL3: [(usize, usize); 7] = [(0, 0), (1, 0), (2, 0), (0, 1), (1, 1), (2, 1), (3, 0)];
    const ALL2: [(usize, usize); 4] = [(0, 0), (1, 0), (0, 1), (1, 1)];
    let mut out = [(0, 0); NI];
    let mut i = 0;
    while i < NI {
        out[i] = if NI == 7 { ALL3[i] } else { ALL2[i] };
        i += 1;
    }
    out
}

/// The specialised inertia loop of the discretisation's dynamic kernel, if there is one (4
/// local functions, every emitted dynamic variant).
pub fn fixed_inertia(d: &ElementData) -> Option<FixedInertiaAssembly> {
    if d.space.local() != 4 {
        return None;
    }
    let info = d.kernel.info();
    if !info.dynamic {
        return None;
    }
    macro_rules! pick {
        ($($m:ident, $nf:literal;)*) => {
            match info.name {
                $(stringify!($m) => {
                    struct K;
                    impl FixedInertia<
                        { k::$m::N_INERTIA_JETS },
                        { k::$m::MASS_PATTERN.len() },
                        { k::$m::GYRO_PATTERN.len() },
                        { k::$m::STIFFNESS_PATTERN.len() },
                    > for K {
                        const IJETS: [(usize, usize); k::$m::N_INERTIA_JETS] =
                            ijets_of::<{ k::$m::N_INERTIA_JETS }>();
                        const MASS: [(u8, u8); k::$m::MASS_PATTERN.len()] = k::$m::MASS_PATTERN;
                        const GYRO: [(u8, u8); k::$m::GYRO_PATTERN.len()] = k::$m::GYRO_PATTERN;
                        const STIFF: [(u8, u8); k::$m::STIFFNESS_PATTERN.len()] =
                            k::$m::STIFFNESS_PATTERN;
                        #[inline(always)]
                        fn inertia(
                            qd: &[f64; k::$m::N_INERTIA_JETS],
                            qv: &[f64; k::$m::N_INERTIA_JETS],
                            qa: &[f64; k::$m::N_INERTIA_JETS],
                            c: &SectionConstants,
                            f: &mut [f64; k::$m::N_INERTIA_JETS],
                            m: &mut [f64; k::$m::MASS_PATTERN.len()],
                            g: &mut [f64; k::$m::GYRO_PATTERN.len()],
                            s: &mut [f64; k::$m::STIFFNESS_PATTERN.len()],
                        ) {
                            k::$m::inertia(qd, qv, qa, c, f, m, g, s)
                        }
                    }
                    if K::IJETS[..] != d.ijets[..]
                        || K::MASS[..] != info.mass_pattern[..]
                        || K::GYRO[..] != info.gyro_pattern[..]
                        || K::STIFF[..] != info.inertia_stiffness_pattern[..]
                    {
                        return None;
                    }
                    Some(assemble_inertia::<
                        { k::$m::N_INERTIA_JETS },
                        { k::$m::MASS_PATTERN.len() },
                        { k::$m::GYRO_PATTERN.len() },
                        { k::$m::STIFFNESS_PATTERN.len() },
                        4,
                        $nf,
                        { $nf * $nf },
                        K,
                    > as FixedInertiaAssembly)
                })*
                _ => None,
            }
        };
    }
    pick! {
        enhanced_3d_dynamic, 4;
        naive_3d_dynamic, 4;
        linear_3d_dynamic, 4;
        exact_3d_dynamic, 4;
        rod_3d_dynamic, 4;
        enhanced_planar_dynamic, 2;
        linear_planar_dynamic, 2;
        exact_planar_dynamic, 2;
        rod_planar_dynamic, 2;
    }
}

/// Patterns up to this many non-zeros have their loop unrolled ([`unroll_32`]); the longer
/// ones (`exact` and `rod` in 3D: 64, a dense 8 x 8) keep the loop, whose index arithmetic is
/// small against their kernels (0.3-1 us a point), and would only lengthen the build.
const UNROLL_MAX: usize = 32;

/// Expands `$nz!(i)` for `i = 0, 1, ..., 31` ([`UNROLL_MAX`]).
macro_rules! unroll_32 {
    ($nz:ident) => {
        unroll_32!(@ $nz 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26
            27 28 29 30 31)
    };
    (@ $nz:ident $($i:literal)*) => {
        $($nz!($i);)*
    };
}

/// Runs `$one(i)` for every non-zero `i < $np`: unrolled ([`unroll_32`]) when the pattern has
/// at most [`UNROLL_MAX`] entries, else a loop. Unrolled, `i` is a literal and the pattern
/// and jets are the variant's constants, so after monomorphisation every block address and
/// basis row is a constant and only the multiply-adds remain: as a loop, the index arithmetic
/// of each non-zero (two jet lookups, the block offset) cost as many instructions as its 16
/// multiply-adds (callgrind, enhanced 3D).
macro_rules! for_each_nonzero {
    ($np:expr, $one:expr) => {
        if $np <= UNROLL_MAX {
            macro_rules! nz {
                ($i:literal) => {
                    if $i < $np {
                        $one($i);
                    }
                };
            }
            unroll_32!(nz);
        } else {
            for i in 0..$np {
                $one(i);
            }
        }
    };
}

/// Quadrature points per element up to which the static loop defers the tangent's
/// contraction to the end of the element ([`contract_element`]); more points (a `quadrature`
/// key above it) contract point by point ([`add_pattern`]). A multiple of 4 (the contraction
/// takes the points four at a time).
const NQ_MAX: usize = 8;
const _: () = assert!(NQ_MAX % 4 == 0);

/// `products[3 dj + dk][q][a][b] = w_q b_dj,a(x_q) b_dk,b(x_q)`: the weighted basis products
/// of a table (rows `[w, values, first, second derivatives]` of `NL` functions each) at each
/// point.
#[inline(always)]
fn basis_products<const NL: usize>(table: &[f64], products: &mut [[[[f64; NL]; NL]; NQ_MAX]; 9]) {
    for (iq, row) in table.chunks_exact(1 + 3 * NL).take(NQ_MAX).enumerate() {
        for dj in 0..3 {
            for dk in 0..3 {
                let p = &mut products[3 * dj + dk][iq];
                for a in 0..NL {
                    for b in 0..NL {
                        p[a][b] = row[0] * row[1 + dj * NL + a] * row[1 + dk * NL + b];
                    }
                }
            }
        }
    }
}

/// `wbas[q][d][a] = w_q b_d,a(x_q)`: the weighted basis rows of a table (rows `[w, values,
/// first, second derivatives]` of `NL` functions each) at each point.
#[inline(always)]
fn weighted_basis<const NL: usize>(table: &[f64], wbas: &mut [[[f64; NL]; 3]; NQ_MAX]) {
    for (row, w) in table.chunks_exact(1 + 3 * NL).zip(wbas.iter_mut()) {
        for (dd, wd) in w.iter_mut().enumerate() {
            for (a, x) in wd.iter_mut().enumerate() {
                *x = row[0] * row[1 + dd * NL + a];
            }
        }
    }
}

/// Adds `sum_q nv[q][j] w_q b_dj(x_q)` for each jet `j` = `(f, dj)` of `jets` to the residual
/// `re[f]`: the element's residual after its point loop, with `nv` the stresses of its `nq`
/// points and `wbas` its table's weighted basis rows ([`weighted_basis`]). Point by point,
/// each jet's update of its `NL` entries was scalar code around the kernel; here it is one
/// vector multiply and add per point and jet, the points four at a time as in
/// [`contract_element`] (rows beyond `nq` are zero in both arrays). The sum is the same, in
/// another order and with the weight multiplied into the basis first (round-off).
#[inline(always)]
fn contract_residual<const NL: usize, const NF: usize, const NJ: usize, M: Mac>(
    re: &mut [[f64; NL]; NF],
    wbas: &[[[f64; NL]; 3]; NQ_MAX],
    nq: usize,
    jets: &[(usize, usize); NJ],
    nv: &[[f64; NJ]; NQ_MAX],
) {
    #[inline(always)]
    fn one<const NL: usize, const NF: usize, const NJ: usize, M: Mac>(
        j: usize,
        re: &mut [[f64; NL]; NF],
        wbas: &[[[f64; NL]; 3]; NQ_MAX],
        nq: usize,
        jets: &[(usize, usize); NJ],
        nv: &[[f64; NJ]; NQ_MAX],
    ) {
        let (f, dd) = jets[j];
        let mut acc = [0.0; NL];
        for (a, x) in acc.iter_mut().enumerate() {
            *x = nv[0][j] * wbas[0][dd][a];
        }
        for iq in 1..4 {
            M::axpy(nv[iq][j], &wbas[iq][dd], &mut acc);
        }
        for c in 1..nq.div_ceil(4).min(NQ_MAX / 4) {
            for iq in 4 * c..4 * c + 4 {
                M::axpy(nv[iq][j], &wbas[iq][dd], &mut acc);
            }
        }
        for (x, y) in re[f].iter_mut().zip(&acc) {
            *x += y;
        }
    }
    // Unrolled (at most 8 jets), so that every jet's field and derivative are constants.
    macro_rules! jet {
        ($($j:literal)*) => {
            $(if $j < NJ {
                one::<NL, NF, NJ, M>($j, re, wbas, nq, jets, nv);
            })*
        };
    }
    const { assert!(NJ <= 8) };
    jet!(0 1 2 3 4 5 6 7);
}

/// Adds `scale sum_q tq[q][i] w_q (b_dj (x) b_dk)(x_q)` for each non-zero `(j, k)` of `pat`
/// into the blocks `kb` (jet `j` = `(fj, dj)` of `jets`, block `fj * NF + fk`), or stores it
/// there for the non-zeros flagged in `first` (the first of the pattern in their block,
/// [`first_in_block`], when nothing else was added to the element's blocks): the element's
/// tangent contraction after its point loop, with `tq` the tangent values of its `nq` points
/// and `products` its table's weighted basis products ([`basis_products`]). (A copy for the
/// usual `nq = 4` with the point loop unrolled saved 2.6 % of the assembly's instructions and
/// cost 14 s of CPU of the library's build: not kept.)
///
/// Point by point ([`add_pattern`]) each non-zero forms its `NL x NL` outer product at every
/// point and adds it to its block. Here the outer products are the table's, shared by every
/// element of a uniform mesh, and each non-zero's block is updated once per element: per
/// point and non-zero 16 multiply-adds against a loaded table, no outer products, a quarter
/// of the block loads and stores. The sum is the same, in another order (round-off).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn contract_element<
    const NL: usize,
    const NF: usize,
    const NB: usize,
    const NJ: usize,
    const NP: usize,
    M: Mac,
>(
    kb: &mut [[[f64; NL]; NL]; NB],
    products: &[[[[f64; NL]; NL]; NQ_MAX]; 9],
    nq: usize,
    jets: &[(usize, usize); NJ],
    pat: &[(u8, u8); NP],
    first: &[bool; NP],
    tq: &[[f64; NP]; NQ_MAX],
    scale: f64,
) {
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn one<
        const NL: usize,
        const NF: usize,
        const NB: usize,
        const NJ: usize,
        const NP: usize,
        M: Mac,
    >(
        i: usize,
        kb: &mut [[[f64; NL]; NL]; NB],
        products: &[[[[f64; NL]; NL]; NQ_MAX]; 9],
        nq: usize,
        jets: &[(usize, usize); NJ],
        pat: &[(u8, u8); NP],
        first: &[bool; NP],
        tq: &[[f64; NP]; NQ_MAX],
        scale: f64,
    ) {
        let (j, k) = pat[i];
        let (fj, dj) = jets[j as usize];
        let (fk, dk) = jets[k as usize];
        let pp = &products[3 * dj + dk];
        // The points four at a time, the last four padded with the zero rows of `tq` and
        // `products` beyond `nq` (`0 * 0` added changes no sum): straight-line code for the
        // usual 4-point rule, without a loop counter per point. The first point's products
        // start the sum (`0 + x` would only cost an add).
        let tv0 = tq[0][i];
        let mut acc = [[0.0; NL]; NL];
        for a in 0..NL {
            for b in 0..NL {
                acc[a][b] = tv0 * pp[0][a][b];
            }
        }
        // (A function, not a closure: a closure that is not inlined is compiled without the
        // AVX2 copy's target features; with the fused multiply-add of [`Mac`], `f64::mul_add`
        // there was a libm call, 9x slower.)
        #[inline(always)]
        fn add<const NL: usize, M: Mac>(acc: &mut [[f64; NL]; NL], tv: f64, p: &[[f64; NL]; NL]) {
            for a in 0..NL {
                for b in 0..NL {
                    acc[a][b] = M::mac(tv, p[a][b], acc[a][b]);
                }
            }
        }
        for iq in 1..4 {
            add::<NL, M>(&mut acc, tq[iq][i], &pp[iq]);
        }
        for c in 1..nq.div_ceil(4).min(NQ_MAX / 4) {
            for iq in 4 * c..4 * c + 4 {
                add::<NL, M>(&mut acc, tq[iq][i], &pp[iq]);
            }
        }
        let blk = &mut kb[fj * NF + fk];
        if first[i] {
            for a in 0..NL {
                for b in 0..NL {
                    blk[a][b] = scale * acc[a][b];
                }
            }
        } else {
            for a in 0..NL {
                for b in 0..NL {
                    blk[a][b] = M::mac(scale, acc[a][b], blk[a][b]);
                }
            }
        }
    }
    debug_assert!(nq >= 1);
    for_each_nonzero!(NP, |i| one::<NL, NF, NB, NJ, NP, M>(
        i, kb, products, nq, jets, pat, first, tq, scale
    ));
}

/// For each non-zero `(j, k)` of `pat`, whether it is the first of the pattern in its field
/// block (`fj * NF + fk`, jet `j` = `(fj, dj)` of `jets`): [`contract_element`] stores those
/// blocks instead of adding to them, so the element matrix needs no clearing between elements
/// (the blocks no non-zero reaches keep their initial zeros).
const fn first_in_block<const NJ: usize, const NP: usize, const NF: usize>(
    jets: &[(usize, usize); NJ],
    pat: &[(u8, u8); NP],
) -> [bool; NP] {
    let mut out = [true; NP];
    let mut i = 0;
    while i < NP {
        let blk = jets[pat[i].0 as usize].0 * NF + jets[pat[i].1 as usize].0;
        let mut m = 0;
        while m < i {
            if jets[pat[m].0 as usize].0 * NF + jets[pat[m].1 as usize].0 == blk {
                out[i] = false;
            }
            m += 1;
        }
        i += 1;
    }
    out
}

/// Adds `w v_i (b_dj (x) b_dk)` for the non-zeros `(j, k)` of `pat` into the blocks `kb`
/// (jet `j` is `(field fj, derivative dj)` of `jets`, block `fj * NF + fk`), point by point;
/// the loop over the non-zeros is unrolled ([`for_each_nonzero`]).
#[inline(always)]
fn add_pattern<
    const NL: usize,
    const NF: usize,
    const NB: usize,
    const NI: usize,
    const NP: usize,
    M: Mac,
>(
    kb: &mut [[[f64; NL]; NL]; NB],
    bas: &[[f64; NL]; 3],
    ijets: &[(usize, usize); NI],
    pat: &[(u8, u8); NP],
    v: &[f64; NP],
    w: f64,
) {
    #[inline(always)]
    fn one<
        const NL: usize,
        const NF: usize,
        const NB: usize,
        const NI: usize,
        const NP: usize,
        M: Mac,
    >(
        i: usize,
        kb: &mut [[[f64; NL]; NL]; NB],
        bas: &[[f64; NL]; 3],
        ijets: &[(usize, usize); NI],
        pat: &[(u8, u8); NP],
        v: &[f64; NP],
        w: f64,
    ) {
        let (j, k) = pat[i];
        let (fj, dj) = ijets[j as usize];
        let (fk, dk) = ijets[k as usize];
        let tv = w * v[i];
        let (bj, bk) = (&bas[dj], &bas[dk]);
        let blk = &mut kb[fj * NF + fk];
        for a in 0..NL {
            let ta = tv * bj[a];
            for b in 0..NL {
                blk[a][b] = M::mac(ta, bk[b], blk[a][b]);
            }
        }
    }
    for_each_nonzero!(NP, |i| one::<NL, NF, NB, NI, NP, M>(
        i, kb, bas, ijets, pat, v, w
    ));
}

multiversioned! {
    /// The monomorphised inertia loop, in its AVX2 copy when the CPU has AVX2.
    fn assemble_inertia / assemble_inertia_avx2 => assemble_inertia_body
    [const NI: usize, const NM: usize, const NG: usize, const NS: usize, const NL: usize, const NF: usize, const NB: usize, K: FixedInertia<NI, NM, NG, NS>]
    [NI, NM, NG, NS, NL, NF, NB, K]
    (d: &ElementData, qd: &[f64], qv: &[f64], qa: &[f64], r: &mut [f64], vals: Option<&mut [f64]>, co: InertiaCoeffs) -> Result<()>
}

/// The inertia loop's body: the generic one of `Discretization::assemble_inertia` with
/// fixed sizes and the tabulated basis.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn assemble_inertia_body<
    const NI: usize,
    const NM: usize,
    const NG: usize,
    const NS: usize,
    const NL: usize,
    const NF: usize,
    const NB: usize,
    K: FixedInertia<NI, NM, NG, NS>,
    M: Mac,
>(
    d: &ElementData,
    qd: &[f64],
    qv: &[f64],
    qa: &[f64],
    r: &mut [f64],
    vals: Option<&mut [f64]>,
    co: InertiaCoeffs,
) -> Result<()> {
    let tables = &d.tables;
    let row_len = 1 + 3 * NL;
    let (consts, polar) = d.inertia_constants();
    let torsion_extra = !d.rotary && NF == 4;
    let pos = |want: (usize, usize)| K::IJETS.iter().position(|&j| j == want);
    let (u1_jet, v1_jet, w1_jet) = (pos((0, 1)), pos((1, 1)), pos((2, 1)));
    let rod_chart = d.rod_chart;
    let want_k = vals.is_some();
    let mut vals = vals;
    let (mut cd, mut cv, mut ca) = ([[0.0; NL]; NF], [[0.0; NL]; NF], [[0.0; NL]; NF]);
    let mut kb = [[[0.0; NL]; NL]; NB];
    let mut bas = [[0.0; NL]; 3];
    let (mut xd, mut xv, mut xa) = ([0.0; NI], [0.0; NI], [0.0; NI]);
    // Deferred contraction as in the static loop (`contract_element`): the weighted pattern
    // values of the element's points, the polar-inertia mass weights, the table's products.
    let nq = tables.of(0).len() / row_len;
    let deferred = nq <= NQ_MAX;
    let (mut mq, mut gq, mut sq) = (
        [[0.0; NM]; NQ_MAX],
        [[0.0; NG]; NQ_MAX],
        [[0.0; NS]; NQ_MAX],
    );
    let mut pq = [[0.0; 1]; NQ_MAX];
    let mut products = [[[[0.0; NL]; NL]; NQ_MAX]; 9];
    let mut products_of: Option<*const f64> = None;
    for e in 0..d.space.n_elements() {
        let first = d.space.first(e) * NF;
        for a in 0..NL {
            for f in 0..NF {
                cd[f][a] = qd[first + a * NF + f];
                cv[f][a] = qv[first + a * NF + f];
                ca[f][a] = qa[first + a * NF + f];
            }
        }
        let mut re = [[0.0; NL]; NF];
        if want_k {
            kb = [[[0.0; NL]; NL]; NB];
        }
        let table = tables.of(e);
        if want_k && deferred && products_of != Some(table.as_ptr()) {
            basis_products::<NL>(table, &mut products);
            products_of = Some(table.as_ptr());
        }
        for (iq, row) in table.chunks_exact(row_len).enumerate() {
            let wt = row[0];
            for (dd, b) in bas.iter_mut().enumerate() {
                b.copy_from_slice(&row[1 + dd * NL..1 + (dd + 1) * NL]);
            }
            for (j, &(f, dd)) in K::IJETS.iter().enumerate() {
                let (mut x, mut y, mut z) = (0.0, 0.0, 0.0);
                for a in 0..NL {
                    x += cd[f][a] * bas[dd][a];
                    y += cv[f][a] * bas[dd][a];
                    z += ca[f][a] * bas[dd][a];
                }
                xd[j] = x;
                xv[j] = y;
                xa[j] = z;
            }
            if let Some(i) = u1_jet {
                let at = |j: Option<usize>| j.map_or(0.0, |j| xd[j]);
                admissible(
                    rod_chart,
                    d.point_s(e, iq),
                    1.0 + xd[i],
                    at(v1_jet),
                    at(w1_jet),
                )?;
            }
            // The kernels leave entries outside their patterns untouched: start from zero.
            let mut fi = [0.0; NI];
            let (mut m, mut g, mut st) = ([0.0; NM], [0.0; NG], [0.0; NS]);
            K::inertia(&xd, &xv, &xa, &consts, &mut fi, &mut m, &mut g, &mut st);
            let probe = fi
                .iter()
                .chain(&m)
                .chain(&g)
                .chain(&st)
                .fold(0.0, |acc, x| acc + x * 0.0);
            if probe.is_nan() {
                return Err(Error::Inadmissible {
                    s: d.point_s(e, iq),
                    what: "non-finite inertia".into(),
                });
            }
            for (j, &(f, dd)) in K::IJETS.iter().enumerate() {
                let fj = wt * fi[j];
                for a in 0..NL {
                    re[f][a] += fj * bas[dd][a];
                }
            }
            if torsion_extra {
                let mut ga = 0.0;
                for a in 0..NL {
                    ga += ca[3][a] * bas[0][a];
                }
                for a in 0..NL {
                    re[3][a] += wt * polar * ga * bas[0][a];
                }
            }
            if want_k && deferred {
                // The weight is in the products, the coefficients applied per block.
                mq[iq] = m;
                gq[iq] = g;
                sq[iq] = st;
                pq[iq][0] = polar;
            } else if want_k {
                if co.cm != 0.0 {
                    add_pattern::<NL, NF, NB, NI, NM, M>(
                        &mut kb,
                        &bas,
                        &K::IJETS,
                        &K::MASS,
                        &m,
                        wt * co.cm,
                    );
                }
                if co.cg != 0.0 {
                    add_pattern::<NL, NF, NB, NI, NG, M>(
                        &mut kb,
                        &bas,
                        &K::IJETS,
                        &K::GYRO,
                        &g,
                        wt * co.cg,
                    );
                }
                if co.ck != 0.0 {
                    add_pattern::<NL, NF, NB, NI, NS, M>(
                        &mut kb,
                        &bas,
                        &K::IJETS,
                        &K::STIFF,
                        &st,
                        wt * co.ck,
                    );
                }
                if torsion_extra && co.cm != 0.0 {
                    let blk = &mut kb[3 * NF + 3];
                    let w = wt * polar * co.cm;
                    for a in 0..NL {
                        for c in 0..NL {
                            blk[a][c] += w * bas[0][a] * bas[0][c];
                        }
                    }
                }
            }
        }
        if want_k && deferred {
            if co.cm != 0.0 {
                contract_element::<NL, NF, NB, NI, NM, M>(
                    &mut kb,
                    &products,
                    nq,
                    &K::IJETS,
                    &K::MASS,
                    &[false; NM],
                    &mq,
                    co.cm,
                );
            }
            if co.cg != 0.0 {
                contract_element::<NL, NF, NB, NI, NG, M>(
                    &mut kb,
                    &products,
                    nq,
                    &K::IJETS,
                    &K::GYRO,
                    &[false; NG],
                    &gq,
                    co.cg,
                );
            }
            if co.ck != 0.0 {
                contract_element::<NL, NF, NB, NI, NS, M>(
                    &mut kb,
                    &products,
                    nq,
                    &K::IJETS,
                    &K::STIFF,
                    &[false; NS],
                    &sq,
                    co.ck,
                );
            }
            if torsion_extra && co.cm != 0.0 {
                // The polar inertia of a section without rotary inertia: gamma's mass term
                // `rho (Iy + Iz) gamma_tt` on the values (jet g0, derivative 0).
                contract_element::<NL, NF, NB, 1, 1, M>(
                    &mut kb,
                    &products,
                    nq,
                    &[(3, 0)],
                    &[(0, 0)],
                    &[false],
                    &pq,
                    co.cm,
                );
            }
        }
        for a in 0..NL {
            for f in 0..NF {
                r[first + a * NF + f] += re[f][a];
            }
        }
        if let Some(v) = vals.as_deref_mut() {
            scatter::<NL, NF, NB, M>(d, first, &kb, v, None);
        }
    }
    Ok(())
}
