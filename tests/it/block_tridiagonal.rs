//! The block-tridiagonal LU (`enbeam::block_tridiagonal`) against faer's dense LU, and
//! `SparseSystem`'s block path against the banded LU and faer's sparse LU on real tangents.
//!
//! Tolerances. The block LU without interchanges across block rows is backward stable up to
//! its pivot growth `rho` (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed.,
//! Sec. 13.3: `|A - L~ U~| <= c u (|A| + |L~| |U~|)`), the LUs with partial pivoting with a
//! small growth. Hence
//! - the backward error `|A x - b|_1 / (|A|_1 |x|_1 + |b|_1)` is below `8 (3 B) eps max(1,
//!   rho)` (`3 B` the length of a block row's inner products, 8 a safety factor), and
//! - two solutions differ by at most `kappa_1(A)` times the sum of their backward errors,
//!   asserted as `|x - x_ref|_1 / |x_ref|_1 <= 16 N eps max(1, rho) kappa_1(A)` (`N` the order,
//!   as in tests/it/banded_lu.rs), with `kappa_1` exact (dense inverse) for the random matrices and
//!   3 times `BandedLu::condition_estimate_1norm` (a lower bound, within a factor 3 in
//!   practice) for the FE tangents.

use std::path::Path;

use approx::assert_abs_diff_eq;
use enbeam::assembly::{force_banded_lu, force_sparse_lu, Discretization, SparseSystem};
use enbeam::banded::BandedLu;
use enbeam::block_tridiagonal::{
    force_portable_kernels, force_serial_factorization, BlockColumn, BlockLoader,
    BlockTridiagonalLu, Breakdown, SplitLoader, GROWTH_LIMIT, PARALLEL_MIN_BLOCKS,
};
use enbeam::problem::find_kernel;
use enbeam::scene::Scene;
use enbeam::{Analysis, End, Field, FieldsChoice, Problem, Section, Theory};
use faer::linalg::solvers::Solve;
use faer::Mat;

/// splitmix64: deterministic uniform numbers in [-1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn norm1(x: &[f64]) -> f64 {
    x.iter().map(|v| v.abs()).sum()
}

fn norm_inf(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// `|A|_1` (max column sum) of a dense matrix.
fn mat_norm1(a: &Mat<f64>) -> f64 {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

fn dense_solve(a: &Mat<f64>, b: &[f64]) -> Vec<f64> {
    let n = a.nrows();
    let x = a
        .partial_piv_lu()
        .solve(Mat::<f64>::from_fn(n, 1, |i, _| b[i]));
    (0..n).map(|i| x[(i, 0)]).collect()
}

/// A random block-tridiagonal matrix of `nb` blocks `B x B` (dense copy and loaded LU).
/// `dominant`: the diagonal blocks get `3 B` on their diagonal (block diagonally dominant);
/// else all entries uniform in [-1, 1) (unsymmetric, not dominant).
fn random_block<const B: usize>(
    nb: usize,
    dominant: bool,
    rng: &mut Rng,
) -> (Mat<f64>, BlockTridiagonalLu<B>) {
    let n = nb * B;
    let mut a = Mat::<f64>::zeros(n, n);
    let mut lu = BlockTridiagonalLu::<B>::new(nb);
    for i in 0..n {
        for j in (i / B).saturating_sub(1) * B..((i / B + 2) * B).min(n) {
            let mut v = rng.next();
            if dominant && i == j {
                v += 3.0 * B as f64 * v.signum();
            }
            a[(i, j)] = v;
            lu.set(i, j, v);
        }
    }
    (a, lu)
}

/// Factor + solve against the dense LU; returns (backward error / eps, difference / bound),
/// or `None` on a breakdown (allowed only for the non-dominant matrices).
fn check_random<const B: usize>(
    a: &Mat<f64>,
    lu: &mut BlockTridiagonalLu<B>,
    rng: &mut Rng,
    what: &str,
) -> Option<(f64, f64)> {
    let n = a.nrows();
    let eps = f64::EPSILON;
    let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
    if let Err(e) = lu.factor() {
        eprintln!("{what}: {e}");
        return None;
    }
    let rho = lu.growth().max(1.0);
    let mut x = b.clone();
    lu.solve(&mut x);
    let xd = dense_solve(a, &b);
    let inv = a.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
    let kappa = mat_norm1(a) * mat_norm1(&inv);
    let r: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| a[(i, j)] * x[j]).sum::<f64>() - b[i])
        .collect();
    let berr = norm1(&r) / (mat_norm1(a) * norm1(&x) + norm1(&b)) / eps;
    // Backward error bound 8 (3 B) eps rho (module doc).
    assert!(
        berr <= 8.0 * (3 * B) as f64 * rho,
        "{what}: backward error {berr} eps (growth {rho})"
    );
    let diff: Vec<f64> = x.iter().zip(&xd).map(|(p, q)| p - q).collect();
    let rel = norm1(&diff) / norm1(&xd);
    let bound = 16.0 * n as f64 * eps * rho * kappa;
    assert_abs_diff_eq!(rel, 0.0, epsilon = bound);
    Some((berr, rel / bound))
}

fn random_matrices<const B: usize>() {
    let mut rng = Rng(11 + B as u64);
    let (mut worst, mut breakdowns, mut general) = ((0.0f64, 0.0f64), 0, 0);
    for nb in 1..=50 {
        for dominant in [true, false] {
            let (a, mut lu) = random_block::<B>(nb, dominant, &mut rng);
            let what = format!("B {B}, {nb} blocks, dominant {dominant}");
            match check_random(&a, &mut lu, &mut rng, &what) {
                Some((b, r)) => worst = (worst.0.max(b), worst.1.max(r)),
                None => {
                    assert!(
                        !dominant,
                        "{what}: block-dominant matrices never break down"
                    );
                    breakdowns += 1;
                }
            }
            general += usize::from(!dominant);
        }
    }
    // Random unsymmetric blocks: the block LU succeeds for the large majority.
    assert!(
        breakdowns * 5 <= general,
        "{breakdowns} of {general} broke down"
    );
    eprintln!(
        "B {B}: worst backward error {:.2} eps, difference / bound {:.2e}, {breakdowns} of {general} general matrices broke down",
        worst.0, worst.1
    );
}

#[test]
fn random_block_tridiagonal_matrices_match_the_dense_lu_b4() {
    random_matrices::<4>();
}

#[test]
fn random_block_tridiagonal_matrices_match_the_dense_lu_b8() {
    random_matrices::<8>();
}

/// `B > 8`: the kernels' loops instead of the steps spelled out for `B <= 8`
/// (`unrolled_steps!` in the module).
#[test]
fn random_block_tridiagonal_matrices_match_the_dense_lu_b12() {
    random_matrices::<12>();
}

#[test]
fn avx2_and_portable_kernels_are_bit_identical() {
    let mut rng = Rng(5);
    let (_, lu0) = random_block::<8>(30, false, &mut rng);
    let b: Vec<f64> = (0..lu0.order()).map(|_| rng.next()).collect();
    let run = |portable: bool| {
        let before = force_portable_kernels(portable);
        let mut lu = lu0.clone();
        let f = lu.factor().map(|_| {
            let mut x = b.clone();
            lu.solve(&mut x);
            x
        });
        force_portable_kernels(before);
        (f, lu.growth())
    };
    let (fast, slow) = (run(false), run(true));
    assert_eq!(fast.1.to_bits(), slow.1.to_bits());
    match (fast.0, slow.0) {
        (Ok(x), Ok(y)) => assert!(x.iter().zip(&y).all(|(p, q)| p.to_bits() == q.to_bits())),
        (f, s) => assert_eq!(f.is_err(), s.is_err()),
    }
}

/// A loader for `factor_solve` on a matrix already stored: loads nothing, scales each
/// block row of the right-hand side by `d` (as the runtime's equilibration does).
#[derive(Clone, Copy)]
struct ScaleOnly<'a> {
    d: &'a [f64],
}

impl<const B: usize> BlockLoader<B> for ScaleOnly<'_> {
    fn load(&mut self, _bj: usize, _column: BlockColumn<'_, B>) {}
    fn scale_rhs(&self, bi: usize, b: &mut [f64; B]) {
        for (k, x) in b.iter_mut().enumerate() {
            *x *= self.d[bi * B + k];
        }
    }
}

impl<const B: usize> SplitLoader<B> for ScaleOnly<'_> {
    type Part<'p>
        = ScaleOnly<'p>
    where
        Self: 'p;
    fn split(&mut self, _mid: usize) -> (ScaleOnly<'_>, ScaleOnly<'_>) {
        (*self, *self)
    }
}

/// `factor_solve` (forward steps fused into the factorisation, the right-hand side scaled
/// by the loader) gives `factor` then `solve` of the pre-scaled right-hand side bit for bit,
/// and leaves the same factors for later solves: on one thread (factor, then solve) and
/// fused on two threads, odd and even block counts, both kernel copies.
fn fused_forward_matches<const B: usize>() {
    let mut rng = Rng(23 + B as u64);
    for nb in [
        1,
        2,
        3,
        8,
        9,
        PARALLEL_MIN_BLOCKS + 6,
        PARALLEL_MIN_BLOCKS + 7,
    ] {
        let n = nb * B;
        let mut lu0 = BlockTridiagonalLu::<B>::new(nb);
        for i in 0..n {
            for j in (i / B).saturating_sub(1) * B..((i / B + 2) * B).min(n) {
                let v = rng.next();
                lu0.set(
                    i,
                    j,
                    if i == j {
                        v + 3.0 * B as f64 * v.signum()
                    } else {
                        v
                    },
                );
            }
        }
        let d: Vec<f64> = (0..n).map(|_| 1.0 + 0.5 * rng.next()).collect();
        let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let b2: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        for portable in [false, true] {
            for serial in [false, true] {
                let (p0, s0) = (
                    force_portable_kernels(portable),
                    force_serial_factorization(serial),
                );
                let mut sep = lu0.clone();
                sep.factor_loading_parallel(&mut ScaleOnly { d: &d })
                    .unwrap();
                let mut x_sep: Vec<f64> = b.iter().zip(&d).map(|(r, s)| r * s).collect();
                sep.solve(&mut x_sep);
                let mut fused = lu0.clone();
                let mut x_fused = b.clone();
                fused
                    .factor_solve(&mut ScaleOnly { d: &d }, &mut x_fused)
                    .unwrap();
                let (mut y_sep, mut y_fused) = (b2.clone(), b2.clone());
                sep.solve(&mut y_sep);
                fused.solve(&mut y_fused);
                force_portable_kernels(p0);
                force_serial_factorization(s0);
                let what = format!("B {B}, nb {nb}, portable {portable}, serial {serial}");
                assert_eq!(sep.growth().to_bits(), fused.growth().to_bits(), "{what}");
                for (k, (x, y)) in x_sep.iter().zip(&x_fused).enumerate() {
                    assert_eq!(x.to_bits(), y.to_bits(), "{what}: x[{k}] {x} vs {y}");
                }
                for (k, (x, y)) in y_sep.iter().zip(&y_fused).enumerate() {
                    assert_eq!(x.to_bits(), y.to_bits(), "{what}: later solve, x[{k}]");
                }
            }
        }
    }
}

#[test]
fn fused_forward_sweep_matches_factor_then_solve_bit_for_bit() {
    fused_forward_matches::<4>();
    fused_forward_matches::<8>();
}

#[test]
fn breakdowns_and_singular_blocks_are_errors_not_panics() {
    // The factorisation runs from both ends towards the middle block row (here: block row 1
    // first, then block row 0). A zero last diagonal block with a regular whole matrix
    // [[I, I], [I, 0]]: the bottom front meets the zero pivot first.
    let mut lu = BlockTridiagonalLu::<4>::new(2);
    for k in 0..4 {
        lu.set(k, k, 1.0);
        lu.set(k, 4 + k, 1.0);
        lu.set(4 + k, k, 1.0);
    }
    assert!(matches!(
        lu.factor(),
        Err(Breakdown::Pivot {
            index: 4,
            value: 0.0
        })
    ));
    // A tiny last block: the growth guard (V_1 = D_1^-1 L_1 of order 1e9).
    for k in 0..4 {
        lu.set(4 + k, 4 + k, 1e-9);
        for j in 0..4 {
            lu.set(4 + k, j, 1.0);
            lu.set(k, 4 + j, 1.0);
            lu.set(k, j, if j == k { 1.0 } else { 0.0 });
        }
    }
    match lu.factor() {
        Err(Breakdown::Growth { block: 1, growth }) => assert!(growth > GROWTH_LIMIT),
        other => panic!("expected a growth breakdown, got {other:?}"),
    }
    // All zero, and a NaN.
    let mut lu = BlockTridiagonalLu::<8>::new(3);
    assert!(lu.factor().is_err());
    for i in 0..24 {
        lu.set(i, i, 1.0);
    }
    lu.set(10, 11, f64::NAN);
    assert!(lu.factor().is_err());
}

/// The beam of tests/it/banded_lu.rs with three kinds of boundary conditions.
fn beam(n: usize, three_d: bool, bc: usize) -> Problem {
    let mut p = Problem::new(1.0, Section::circle(2.1e11, 8.1e10, 7850.0, 0.01))
        .elements(n)
        .theory(Theory::Enhanced)
        .analysis(Analysis::statics());
    p = match bc {
        0 => p.clamp(End::Start),
        1 => p.pin(End::Start).pin(End::End),
        _ => p
            .clamp(End::Start)
            .prescribe(End::End, Field::V, true, 0.05),
    };
    p = p.tip_force([0.0, -200.0, if three_d { -100.0 } else { 0.0 }]);
    if three_d {
        p = p.fields(FieldsChoice::ThreeD).tip_moment([50.0, 0.0, 0.0]);
    }
    p
}

/// `D A D` of the system's values in a `BandedLu` (factorised) and `D`.
fn equilibrated_band(d: &Discretization, vals: &[f64]) -> (BandedLu, Vec<f64>, f64) {
    let n = d.nfree();
    let first: Vec<usize> = (0..n).map(|c| d.row_idx[d.col_ptr[c]]).collect();
    let last: Vec<usize> = (0..n).map(|c| d.row_idx[d.col_ptr[c + 1] - 1]).collect();
    let dg: Vec<f64> = (0..n)
        .map(|c| {
            let a = vals[d.col_ptr[c] + c - first[c]].abs();
            if a > 0.0 {
                1.0 / a.sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let mut lu = BandedLu::from_profile(&first, &last);
    let mut norm = 0.0f64;
    for c in 0..n {
        let col: Vec<f64> = (d.col_ptr[c]..d.col_ptr[c + 1])
            .map(|k| dg[d.row_idx[k]] * vals[k] * dg[c])
            .collect();
        norm = norm.max(norm1(&col));
        lu.set_column(c, first[c], col);
    }
    lu.factor().expect("regular tangent");
    (lu, dg, norm)
}

/// The two fronts on two threads (`factor_loading_parallel`, meshes of at least
/// `PARALLEL_MIN_BLOCKS` block rows) give the serial factorisation's solution and growth bit
/// for bit: the same operations per block row, only the order of the rows differs.
#[test]
fn two_threads_give_the_serial_factors_bit_for_bit() {
    for three_d in [true, false] {
        // nb = n + 1 block rows, odd and even (the bottom front has one more row when even).
        for n in [PARALLEL_MIN_BLOCKS + 10, PARALLEL_MIN_BLOCKS + 11] {
            for bc in 0..3 {
                let p = beam(n, three_d, bc);
                let d = Discretization::new(&p, find_kernel(&p.variant_name().unwrap()).unwrap())
                    .unwrap();
                let q: Vec<f64> = (0..d.ndof)
                    .map(|i| 1e-3 + 1e-6 * ((i % 7) as f64 - 3.0))
                    .collect();
                let rhs: Vec<f64> = (0..d.nfree()).map(|i| ((i % 5) as f64) - 2.0).collect();
                let run = |serial: bool| {
                    let mut sys = SparseSystem::new(&d).unwrap();
                    assert!(sys.is_block_tridiagonal());
                    let mut r = vec![0.0; d.ndof];
                    d.assemble(&q, &mut r, Some(&mut sys.vals), 1.0).unwrap();
                    let before = force_serial_factorization(serial);
                    let mut x = rhs.clone();
                    let done = sys.solve(&mut x);
                    force_serial_factorization(before);
                    done.unwrap();
                    assert_eq!(sys.block_fallbacks, 0);
                    (x, sys.block_growth().expect("block path"))
                };
                let ((xp, gp), (xs, gs)) = (run(false), run(true));
                let what = format!("{n} el, 3d {three_d}, bc {bc}");
                assert_eq!(gp.to_bits(), gs.to_bits(), "{what}: growth {gp} vs {gs}");
                let same = xp.iter().zip(&xs).all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "{what}: solutions differ");
            }
        }
    }
}

#[test]
fn fe_tangents_block_banded_and_sparse_agree() {
    let eps = f64::EPSILON;
    let mut worst = 0.0f64;
    for three_d in [true, false] {
        for n in [1, 2, 20, 1000] {
            for bc in 0..3 {
                let p = beam(n, three_d, bc);
                let d = Discretization::new(&p, find_kernel(&p.variant_name().unwrap()).unwrap())
                    .unwrap();
                let mut block = SparseSystem::new(&d).unwrap();
                let before = force_banded_lu(true);
                let band = SparseSystem::new(&d);
                force_banded_lu(before);
                let mut band = band.unwrap();
                let mut sparse = SparseSystem::with_sparse_lu(&d).unwrap();
                assert!(block.is_block_tridiagonal() && block.is_banded());
                assert!(!band.is_block_tridiagonal() && band.is_banded());
                let q: Vec<f64> = (0..d.ndof)
                    .map(|i| 1e-3 + 1e-6 * ((i % 7) as f64 - 3.0))
                    .collect();
                let mut r = vec![0.0; d.ndof];
                d.assemble(&q, &mut r, Some(&mut block.vals), 1.0).unwrap();
                band.vals.copy_from_slice(&block.vals);
                sparse.vals.copy_from_slice(&block.vals);
                let nf = d.nfree();
                let rhs: Vec<f64> = (0..nf).map(|i| ((i % 5) as f64) - 2.0).collect();
                let (mut x1, mut x2, mut x3) = (rhs.clone(), rhs.clone(), rhs.clone());
                block.solve(&mut x1).unwrap();
                band.solve(&mut x2).unwrap();
                sparse.solve(&mut x3).unwrap();
                assert_eq!(block.block_fallbacks, 0);
                let rho = block.block_growth().expect("block path").max(1.0);
                let (lu, dg, snorm) = equilibrated_band(&d, &block.vals);
                let kappa = 3.0 * lu.condition_estimate_1norm(snorm);
                // Compared in the equilibrated coordinates y = D^-1 x (both paths factor D A D).
                let y = |x: &[f64]| -> Vec<f64> { x.iter().zip(&dg).map(|(x, d)| x / d).collect() };
                let (y1, y2, y3) = (y(&x1), y(&x2), y(&x3));
                let bound = 16.0 * nf as f64 * eps * rho * kappa;
                for (yr, name) in [(&y2, "banded"), (&y3, "sparse")] {
                    let dy: Vec<f64> = y1.iter().zip(yr.iter()).map(|(a, b)| a - b).collect();
                    let rel = norm1(&dy) / norm1(yr);
                    let rel_inf = norm_inf(&dy) / norm_inf(yr);
                    assert_abs_diff_eq!(rel, 0.0, epsilon = bound);
                    worst = worst.max(rel / bound);
                    eprintln!(
                        "{n} el, 3d {three_d}, bc {bc}: block vs {name} {rel:.2e} (inf {rel_inf:.2e}), kappa <= {kappa:.2e}, growth {rho:.2}, bound {bound:.2e}"
                    );
                }
                // solve_again reuses the block factors: same answer bit for bit.
                let mut x4 = rhs.clone();
                block.solve_again(&mut x4).unwrap();
                assert_eq!(block.factorizations, 1);
                assert!(x4.iter().zip(&x1).all(|(a, b)| a.to_bits() == b.to_bits()));
            }
        }
    }
    eprintln!("worst difference / bound {worst:.2e}");
}

#[test]
fn default_scene_tip_matches_the_banded_lu() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let scene = Scene::parse(&text).unwrap();
    let block = scene.problem.solve().unwrap();
    let before = force_banded_lu(true);
    let band = scene.problem.solve();
    force_banded_lu(before);
    let band = band.unwrap();
    let before = force_sparse_lu(true);
    let sparse = scene.problem.solve();
    force_sparse_lu(before);
    let sparse = sparse.unwrap();
    assert!(block.converged && band.converged && sparse.converged);
    assert_eq!(block.newton_iterations(), band.newton_iterations());
    let (a, b, c) = (block.tip(), band.tip(), sparse.tip());
    let scale = norm_inf(&b);
    for k in 0..4 {
        // Newton converges to the same discrete solution; the linear solvers differ in
        // round-off only (1e-12 of the tip, the criterion).
        assert_abs_diff_eq!(a[k], b[k], epsilon = 1e-12 * scale);
        assert_abs_diff_eq!(a[k], c[k], epsilon = 1e-12 * scale);
    }
    eprintln!("default scene tip block {a:?}\n                 banded {b:?}");
}

/// A system on a real pattern (3D clamped, 4 elements) with synthetic values: the identity,
/// except that the first two free dofs (u' and gamma' of the clamped node, the free dofs of
/// block row 0) have diagonal `diag` and are coupled to the free dofs 2 and 3 (block row 1)
/// with 1: `[[diag, 1], [1, 1]]` per pair, regular for `diag != 1`.
fn indefinite_system(diag: f64) -> (Discretization, SparseSystem, Mat<f64>) {
    let p = beam(4, true, 0);
    let d = Discretization::new(&p, find_kernel(&p.variant_name().unwrap()).unwrap()).unwrap();
    let mut sys = SparseSystem::new(&d).unwrap();
    assert!(sys.is_block_tridiagonal());
    assert_eq!(d.global_of[..2], [4, 7], "u' and gamma' of node 0 are free");
    let nf = d.nfree();
    let mut a = Mat::<f64>::zeros(nf, nf);
    for i in 0..nf {
        a[(i, i)] = 1.0;
    }
    for k in 0..2 {
        a[(k, k)] = diag;
        a[(k, k + 2)] = 1.0;
        a[(k + 2, k)] = 1.0;
    }
    for c in 0..nf {
        for k in d.col_ptr[c]..d.col_ptr[c + 1] {
            sys.vals[k] = a[(d.row_idx[k], c)];
        }
    }
    (d, sys, a)
}

#[test]
fn block_breakdown_falls_back_to_the_banded_lu() {
    // diag 0: zero pivot in D_0; diag 1e-9: growth ~1e9 > GROWTH_LIMIT; diag -0.5: an
    // indefinite matrix the block LU handles (no fallback).
    for (diag, fallback) in [(0.0, true), (1e-9, true), (-0.5, false)] {
        let (d, mut sys, a) = indefinite_system(diag);
        let nf = d.nfree();
        let b: Vec<f64> = (0..nf).map(|i| 1.0 + (i % 3) as f64).collect();
        let xd = dense_solve(&a, &b);
        for round in 0..2 {
            let mut x = b.clone();
            sys.solve(&mut x).unwrap();
            assert_eq!(sys.block_fallbacks, usize::from(fallback) * (round + 1));
            // kappa_1 of this matrix <= 1e10 (1 / diag): 16 N eps kappa-level agreement.
            for (p, q) in x.iter().zip(&xd) {
                assert_abs_diff_eq!(p, q, epsilon = 16.0 * nf as f64 * f64::EPSILON * 1e10);
            }
            // The fallback's factors are reused by solve_again.
            let mut x2 = b.clone();
            sys.solve_again(&mut x2).unwrap();
            assert!(x2.iter().zip(&x).all(|(p, q)| p.to_bits() == q.to_bits()));
        }
    }
    // A breakdown, then a well-behaved matrix on the same system: the block path again.
    let (d, mut sys, _) = indefinite_system(0.0);
    let mut x = vec![1.0; d.nfree()];
    sys.solve(&mut x).unwrap();
    assert_eq!(sys.block_fallbacks, 1);
    let q = vec![1e-3; d.ndof];
    let mut r = vec![0.0; d.ndof];
    d.assemble(&q, &mut r, Some(&mut sys.vals), 1.0).unwrap();
    let mut x = vec![1.0; d.nfree()];
    sys.solve(&mut x).unwrap();
    assert_eq!(
        sys.block_fallbacks, 1,
        "a regular tangent takes the block path"
    );
    let before = force_banded_lu(true);
    let mut band = SparseSystem::new(&d).unwrap();
    force_banded_lu(before);
    band.vals.copy_from_slice(&sys.vals);
    let mut xb = vec![1.0; d.nfree()];
    band.solve(&mut xb).unwrap();
    let scale = norm_inf(&xb);
    for (p, q) in x.iter().zip(&xb) {
        // kappa of the 4-element clamped tangent is below 1e6 (tests/it/banded_lu.rs measures
        // 1.6e6 at 20 elements).
        assert_abs_diff_eq!(p, q, epsilon = 1e-6 * scale);
    }
}

/// Breakdowns on the two-thread path, where `SparseSystem::solve` fuses the forward sweep
/// into the factorisation (`factor_solve`): a zero pivot in the top front's first block row
/// and in the bottom front's first (the last block row). The matrix is the identity with two
/// rows swapped into couplings, `A(k, k) = 0`, `A(k, m) = A(m, k) = 1` (`k` in one block row,
/// `m` in the neighbouring one), whose solution is exact: `x_m = b_k`, `x_k = b_m - b_k`. The
/// banded LU takes over with the caller's right-hand side untouched (same answer to a few
/// eps, the matrix being a permutation-like one of condition ~4), its factors serve
/// `solve_again`, and a regular tangent afterwards takes the block path again, agreeing with
/// the banded LU (the padded right-hand side and the storage reset after the breakdown).
#[test]
fn breakdowns_on_the_fused_two_thread_path_fall_back() {
    let n = PARALLEL_MIN_BLOCKS + 10;
    let p = beam(n, true, 0);
    let d = Discretization::new(&p, find_kernel(&p.variant_name().unwrap()).unwrap()).unwrap();
    let nf = d.nfree();
    // Top: free 0 (global 4, block row 0) with free 9 (global 13, block row 1); bottom: the
    // last free dof (block row nb - 1) with the one 9 before it (block row nb - 2).
    for (k, m) in [(0, 9), (nf - 1, nf - 10)] {
        assert_ne!(
            d.global_of[k] / 8,
            d.global_of[m] / 8,
            "different block rows"
        );
        let a = |r: usize, c: usize| -> f64 {
            let coupling = (r, c) == (k, m) || (r, c) == (m, k);
            f64::from(u8::from(coupling || (r == c && r != k)))
        };
        let mut sys = SparseSystem::new(&d).unwrap();
        assert!(sys.is_block_tridiagonal());
        for c in 0..nf {
            for q in d.col_ptr[c]..d.col_ptr[c + 1] {
                sys.vals[q] = a(d.row_idx[q], c);
            }
        }
        let b: Vec<f64> = (0..nf).map(|i| 1.0 + (i % 7) as f64).collect();
        let mut want = b.clone();
        want[m] = b[k];
        want[k] = b[m] - b[k];
        let mut x = b.clone();
        sys.solve(&mut x).unwrap();
        assert_eq!(sys.block_fallbacks, 1, "pivot breakdown at free {k}");
        for (p, q) in x.iter().zip(&want) {
            // Entries up to 8 in size, a few operations each: 1e-13 is some 100 eps.
            assert_abs_diff_eq!(p, q, epsilon = 1e-13);
        }
        let mut x2 = b.clone();
        sys.solve_again(&mut x2).unwrap();
        assert!(x2.iter().zip(&x).all(|(p, q)| p.to_bits() == q.to_bits()));
        // A regular tangent next: the block path again, as the banded LU.
        let q = vec![1e-3; d.ndof];
        let mut r = vec![0.0; d.ndof];
        d.assemble(&q, &mut r, Some(&mut sys.vals), 1.0).unwrap();
        let before = force_banded_lu(true);
        let mut band = SparseSystem::new(&d).unwrap();
        force_banded_lu(before);
        band.vals.copy_from_slice(&sys.vals);
        let (mut xk, mut xb) = (b.clone(), b.clone());
        sys.solve(&mut xk).unwrap();
        band.solve(&mut xb).unwrap();
        assert_eq!(
            sys.block_fallbacks, 1,
            "a regular tangent takes the block path"
        );
        let scale = norm_inf(&xb);
        // Two LUs' forward errors on the equilibrated tangent: eps cond with cond ~ (L/h)^4
        // = n^4 (1.1e12 here), 2.5e-4 of the largest entry; measured 1.0e-5 and 1.8e-5.
        let bound = f64::EPSILON * (n as f64).powi(4) * scale;
        for (p, q) in xk.iter().zip(&xb) {
            assert_abs_diff_eq!(p, q, epsilon = bound);
        }
    }
}

#[test]
fn singular_systems_are_linear_errors_on_the_block_path() {
    let p = beam(10, true, 0);
    let d = Discretization::new(&p, find_kernel(&p.variant_name().unwrap()).unwrap()).unwrap();
    let mut sys = SparseSystem::new(&d).unwrap();
    assert!(sys.is_block_tridiagonal());
    let q = vec![0.0; d.ndof];
    let mut r = vec![0.0; d.ndof];
    d.assemble(&q, &mut r, Some(&mut sys.vals), 1.0).unwrap();
    let c = 5;
    for j in 0..d.nfree() {
        for k in d.col_ptr[j]..d.col_ptr[j + 1] {
            if j == c || d.row_idx[k] == c {
                sys.vals[k] = 0.0;
            }
        }
    }
    for vals in [None, Some(0.0), Some(f64::NAN)] {
        if let Some(v) = vals {
            sys.clear();
            sys.vals[0] = v;
        }
        let mut rhs = vec![1.0; d.nfree()];
        let e = sys.solve(&mut rhs).unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(e, enbeam::Error::Linear(_))
                && msg.contains("singular tangent")
                && msg.contains("is the beam restrained against rigid motion?"),
            "{msg}"
        );
        // solve_again after a failure factorises again (and fails again), no panic.
        let mut rhs = vec![1.0; d.nfree()];
        assert!(sys.solve_again(&mut rhs).is_err());
    }
}
