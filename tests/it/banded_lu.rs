//! The banded LU (`enbeam::banded`) against faer's dense LU, and the solver's results with
//! the banded LU against faer's sparse LU (`SparseSystem::with_sparse_lu`,
//! `assembly::force_sparse_lu`).
//!
//! Tolerances. Both LUs are backward stable with partial pivoting: the computed `x` solves
//! `(A + E) x = b` with `|E| <= c n eps g |A|` (`g` the growth factor, small for these
//! matrices). Hence
//! - the backward error `|A x - b|_1 / (|A|_1 |x|_1 + |b|_1)` of each is below `8 (kl + ku + 1)
//!   eps` (the length of the inner products in the band; measured: below 1e-16, i.e. `< 1
//!   eps`), and
//! - the two solutions differ by at most `2 c n eps g kappa_1(A)` relative (forward error
//!   bound `kappa |E| / |A|` of each): asserted as `|x_band - x_dense|_1 / |x_dense|_1 <= 16 n
//!   eps kappa_1(A)` with `kappa_1 = |A|_1 |A^-1|_1` computed exactly (dense inverse). The
//!   measured ratio to that bound is at most 1.3e-2.

use std::path::Path;

use enbeam::assembly::{force_sparse_lu, Discretization, SparseSystem};
use enbeam::banded::BandedLu;
use enbeam::basis::BasisKind;
use enbeam::problem::find_kernel;
use enbeam::scene::Scene;
use enbeam::{Analysis, End, FieldsChoice, Problem, Section, Theory};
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

/// `|A|_1` (max column sum) of a dense matrix.
fn mat_norm1(a: &Mat<f64>) -> f64 {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// A dense matrix with the profile `first[j]..=last[j]`, random entries (the diagonal
/// zeroed where `zero_diag(j)`), its band LU loaded with the same values.
fn random_profile(
    first: &[usize],
    last: &[usize],
    rng: &mut Rng,
    zero_diag: impl Fn(usize) -> bool,
    diag_scale: f64,
) -> (Mat<f64>, BandedLu) {
    let n = first.len();
    let mut a = Mat::<f64>::zeros(n, n);
    let mut lu = BandedLu::from_profile(first, last);
    for j in 0..n {
        for i in first[j]..=last[j] {
            a[(i, j)] = rng.next();
        }
        a[(j, j)] = if zero_diag(j) {
            0.0
        } else {
            a[(j, j)] * diag_scale
        };
        lu.set_column(j, first[j], (first[j]..=last[j]).map(|i| a[(i, j)]));
    }
    (a, lu)
}

/// Solves with both LUs and checks the backward error and the forward difference against
/// the condition number; returns (backward error / eps, difference / bound).
fn check(a: &Mat<f64>, lu: &mut BandedLu, rng: &mut Rng, what: &str) -> (f64, f64) {
    let n = a.nrows();
    let eps = f64::EPSILON;
    let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
    lu.factor()
        .unwrap_or_else(|e| panic!("{what}: unexpected {e}"));
    let mut x = b.clone();
    lu.solve(&mut x);
    let dense = a.partial_piv_lu();
    let bm = Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
    let xd = dense.solve(&bm);
    let xd: Vec<f64> = (0..n).map(|i| xd[(i, 0)]).collect();
    let inv = dense.solve(Mat::<f64>::identity(n, n));
    let kappa = mat_norm1(a) * mat_norm1(&inv);
    // Backward error of the banded solution.
    let r: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| a[(i, j)] * x[j]).sum::<f64>() - b[i])
        .collect();
    let berr = norm1(&r) / (mat_norm1(a) * norm1(&x) + norm1(&b)) / eps;
    let band = (lu.kl() + lu.ku() + 1) as f64;
    assert!(berr <= 8.0 * band, "{what}: backward error {berr} eps");
    let diff: Vec<f64> = x.iter().zip(&xd).map(|(p, q)| p - q).collect();
    let rel = norm1(&diff) / norm1(&xd);
    let bound = 16.0 * n as f64 * eps * kappa;
    assert!(
        rel <= bound,
        "{what}: |x - x_dense| / |x_dense| = {rel:e} > 16 n eps kappa = {bound:e} (kappa {kappa:e})"
    );
    (berr, rel / bound)
}

fn band_profile(n: usize, kl: usize, ku: usize) -> (Vec<usize>, Vec<usize>) {
    (
        (0..n).map(|j| j.saturating_sub(ku)).collect(),
        (0..n).map(|j| (j + kl).min(n - 1)).collect(),
    )
}

#[test]
fn random_band_matrices_match_the_dense_lu() {
    let mut rng = Rng(7);
    let mut worst = (0.0f64, 0.0f64);
    for &(n, kl, ku) in &[
        (1, 0, 0),
        (2, 1, 0),
        (2, 0, 1),
        (5, 1, 1),
        (10, 2, 3),
        (10, 9, 9),
        (30, 3, 1),
        (30, 1, 4),
        (50, 0, 4),
        (50, 4, 0),
        (64, 15, 8),
        (64, 8, 15),
        (100, 7, 7),
        (200, 15, 15),
    ] {
        let (first, last) = band_profile(n, kl, ku);
        // Plain random (pivoting where |a_jj| is not the largest), dominant diagonal (no
        // interchange), every third diagonal entry zero (interchanges forced), and a tiny
        // diagonal (no-pivoting LU would have growth 1e12).
        type Case = (&'static str, fn(usize) -> bool, f64);
        let cases: [Case; 4] = [
            ("random", |_| false, 1.0),
            ("dominant", |_| false, 1e3),
            ("zero diagonal", |j| j % 3 == 0, 1.0),
            ("tiny diagonal", |_| false, 1e-12),
        ];
        for (name, zd, scale) in cases {
            if (kl == 0 || ku == 0) && name != "random" && name != "dominant" {
                // Triangular: a zero diagonal is singular, and a tiny one makes det A =
                // prod a_jj ~ 1e-12^n (kappa ~ 1e60 measured): nothing left to compare.
                continue;
            }
            let (a, mut lu) = random_profile(&first, &last, &mut rng, zd, scale);
            assert_eq!((lu.kl(), lu.ku()), (kl, ku));
            let what = format!("n {n}, kl {kl}, ku {ku}, {name}");
            let (b, f) = check(&a, &mut lu, &mut rng, &what);
            worst = (worst.0.max(b), worst.1.max(f));
            // Refactorising reloaded values reuses the storage and gives the same result.
            let (a2, mut lu2) = random_profile(&first, &last, &mut Rng(99), zd, scale);
            for j in 0..n {
                lu.set_column(j, first[j], (first[j]..=last[j]).map(|i| a2[(i, j)]));
            }
            let mut r1 = Rng(5);
            let mut r2 = Rng(5);
            check(&a2, &mut lu, &mut r1, &what);
            check(&a2, &mut lu2, &mut r2, &what);
        }
    }
    eprintln!(
        "worst backward error {:.2} eps, worst difference / bound {:.2e}",
        worst.0, worst.1
    );
}

#[test]
fn stair_profiles_like_the_fe_pattern_match_the_dense_lu() {
    // Blocks of m dofs coupled to the neighbouring blocks (3D Hermite: m = 8, kl = ku = 15),
    // with block 0 shortened as by a clamp, and an unequal block size (planar: m = 4).
    let mut rng = Rng(11);
    for &(blocks, m, cut) in &[(12usize, 8usize, 3usize), (20, 4, 2), (6, 8, 0), (40, 2, 1)] {
        let n = blocks * m - cut;
        let blk = |i: usize| (i + cut) / m;
        let first: Vec<usize> = (0..n)
            .map(|j| (blk(j).saturating_sub(1) * m).saturating_sub(cut))
            .collect();
        let last: Vec<usize> = (0..n)
            .map(|j| ((blk(j) + 2) * m - cut).min(n) - 1)
            .collect();
        for (name, zd) in [
            ("random", (|_| false) as fn(usize) -> bool),
            ("zero diagonal", |j| j % 3 != 1),
        ] {
            let (a, mut lu) = random_profile(&first, &last, &mut rng, zd, 1.0);
            assert!(lu.kl() < 2 * m && lu.ku() < 2 * m);
            check(
                &a,
                &mut lu,
                &mut rng,
                &format!("stair {blocks} x {m} - {cut}, {name}"),
            );
        }
    }
}

#[test]
fn zero_and_non_finite_pivots_are_errors() {
    let (first, last) = band_profile(6, 2, 1);
    let mut lu = BandedLu::from_profile(&first, &last);
    // All zero: column 0.
    let e = lu.factor().unwrap_err();
    assert_eq!((e.column, e.value), (0, 0.0));
    // Column 3 zero (an unrestrained dof): the elimination keeps it exactly zero.
    let mut rng = Rng(3);
    for j in 0..6 {
        let vals: Vec<f64> = (first[j]..=last[j])
            .map(|_| if j == 3 { 0.0 } else { rng.next() })
            .collect();
        lu.set_column(j, first[j], vals);
    }
    let e = lu.factor().unwrap_err();
    assert_eq!(e.column, 3, "{e}");
    // A NaN.
    for j in 0..6 {
        lu.set_column(
            j,
            first[j],
            (first[j]..=last[j]).map(|i| 1.0 + (i * j) as f64),
        );
    }
    lu.add(0, 0, f64::NAN);
    let e = lu.factor().unwrap_err();
    assert!(e.value.is_nan(), "{e}");
}

fn beam(n: usize, three_d: bool, basis: BasisKind) -> Problem {
    let mut p = Problem::new(1.0, Section::circle(2.1e11, 8.1e10, 7850.0, 0.01))
        .elements(n)
        .basis(basis)
        .theory(Theory::Enhanced)
        .clamp(End::Start)
        .tip_force([0.0, -200.0, if three_d { -100.0 } else { 0.0 }])
        .analysis(Analysis::statics());
    if three_d {
        p = p.fields(FieldsChoice::ThreeD).tip_moment([50.0, 0.0, 0.0]);
    }
    p
}

#[test]
fn fe_tangents_banded_and_sparse_agree() {
    // Both paths factor the equilibrated `S = D A D` (`D = |diag A|^-1/2`): compared in its
    // coordinates `y = D^-1 x` against `16 n eps kappa_1(S)` as above (kappa from the dense
    // inverse; measured 1.6e6 at 20 Hermite elements to 1e9 at 100; the differences are
    // 1e-6 to 3e-4 of the bound).
    for (n, three_d, basis) in [
        (20, true, BasisKind::Hermite),
        (20, false, BasisKind::Hermite),
        (100, true, BasisKind::Hermite),
        (30, true, BasisKind::BSpline { degree: 3 }),
        (30, false, BasisKind::BSpline { degree: 8 }),
    ] {
        let p = beam(n, three_d, basis);
        let d = Discretization::new(&p, find_kernel(&p.variant_name().unwrap()).unwrap()).unwrap();
        let mut band = SparseSystem::new(&d).unwrap();
        let mut sparse = SparseSystem::with_sparse_lu(&d).unwrap();
        assert!(band.is_banded() && !sparse.is_banded());
        let q: Vec<f64> = (0..d.ndof)
            .map(|i| 1e-3 + 1e-6 * ((i % 7) as f64 - 3.0))
            .collect();
        let mut r = vec![0.0; d.ndof];
        d.assemble(&q, &mut r, Some(&mut band.vals), 1.0).unwrap();
        sparse.vals.copy_from_slice(&band.vals);
        let nf = d.nfree();
        let mut s = Mat::<f64>::zeros(nf, nf);
        for j in 0..nf {
            for k in d.col_ptr[j]..d.col_ptr[j + 1] {
                s[(d.row_idx[k], j)] = band.vals[k];
            }
        }
        let dg: Vec<f64> = (0..nf).map(|i| 1.0 / s[(i, i)].abs().sqrt()).collect();
        let s = Mat::<f64>::from_fn(nf, nf, |i, j| dg[i] * s[(i, j)] * dg[j]);
        let inv = s.partial_piv_lu().solve(Mat::<f64>::identity(nf, nf));
        let kappa = mat_norm1(&s) * mat_norm1(&inv);
        let rhs: Vec<f64> = (0..nf).map(|i| ((i % 5) as f64) - 2.0).collect();
        let (mut x1, mut x2) = (rhs.clone(), rhs.clone());
        band.solve(&mut x1).unwrap();
        sparse.solve(&mut x2).unwrap();
        let y2: Vec<f64> = x2.iter().zip(&dg).map(|(x, d)| x / d).collect();
        let dy: Vec<f64> = (0..nf).map(|i| (x1[i] - x2[i]) / dg[i]).collect();
        let rel = norm1(&dy) / norm1(&y2);
        let bound = 16.0 * nf as f64 * f64::EPSILON * kappa;
        assert!(
            rel <= bound,
            "{n} elements, 3d {three_d}, {basis:?}: difference {rel:e} > {bound:e} (kappa {kappa:e})"
        );
        assert_eq!((band.factorizations, sparse.factorizations), (1, 1));
        eprintln!(
            "{n} elements, 3d {three_d}, {basis:?}: banded vs sparse {rel:.2e}, kappa {kappa:.2e}, bound {bound:.2e}"
        );
    }
}

#[test]
fn default_scene_tip_is_unchanged_by_the_banded_lu() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let scene = Scene::from_file(&path).unwrap();
    let band = scene.problem.solve().unwrap();
    let before = force_sparse_lu(true);
    let sparse = scene.problem.solve();
    force_sparse_lu(before);
    let sparse = sparse.unwrap();
    assert!(band.converged && sparse.converged);
    assert_eq!(band.newton_iterations(), sparse.newton_iterations());
    let (a, b) = (band.tip(), sparse.tip());
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for k in 0..4 {
        assert!(
            (a[k] - b[k]).abs() <= 1e-12 * scale,
            "tip[{k}]: banded {} vs sparse {}",
            a[k],
            b[k]
        );
    }
    eprintln!("default scene tip banded {a:?}\n                 sparse {b:?}");
}

#[test]
fn singular_systems_are_linear_errors_on_both_paths() {
    let p = beam(10, true, BasisKind::Hermite);
    let d = Discretization::new(&p, find_kernel(&p.variant_name().unwrap()).unwrap()).unwrap();
    for mut sys in [
        SparseSystem::new(&d).unwrap(),
        SparseSystem::with_sparse_lu(&d).unwrap(),
    ] {
        // The tangent with one dof's row and column removed (a missing restraint of that
        // dof), then an all-zero matrix, then a NaN.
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
                "banded {}: {msg}",
                sys.is_banded()
            );
        }
    }
}
