//! Tests of single library functions, kept out of the library itself: with `[lib] test =
//! false` (Cargo.toml), `cargo test` does not compile the whole enbeam library a second time
//! in test mode for them (~55 s of CPU of the test build, docs/BENCHMARKS.md "Cold build").
//! Each section names the module it tests.

use enbeam::basis::{BasisKind, LocalBasis, Space};
use enbeam::compare::errors;
use enbeam::mesh::Mesh;
use enbeam::solve::stability::is_real;
use enbeam::validity::rotation_angle;

// numerics/basis.rs

#[test]
fn end_fix_imposes_value_and_slope() {
    for kind in [
        BasisKind::Hermite,
        BasisKind::BSpline { degree: 2 },
        BasisKind::BSpline { degree: 4 },
    ] {
        let mesh = Mesh::graded(2.0, 5, 2.0).unwrap();
        let sp = Space::new(kind, &mesh);
        let mut lb = LocalBasis::default();
        for (end, e, s) in [(false, 0, 0.0), (true, 4, 2.0)] {
            let fix = sp.end_fix(end, Some(0.3), Some(-0.7)).unwrap();
            let mut c = vec![0.0; sp.n_basis()];
            for (i, v) in fix {
                c[i] = v;
            }
            sp.eval(e, s, &mut lb);
            let f = sp.first(e);
            let val: f64 = (0..sp.local()).map(|a| c[f + a] * lb.d0[a]).sum();
            let der: f64 = (0..sp.local()).map(|a| c[f + a] * lb.d1[a]).sum();
            assert!((val - 0.3).abs() < 1e-12, "{kind:?}");
            assert!((der + 0.7).abs() < 1e-12, "{kind:?}");
        }
    }
}

#[test]
fn partition_of_unity_and_derivatives() {
    let mesh = Mesh::graded(1.0, 6, 3.0).unwrap();
    for p in 2..6 {
        let sp = Space::new(BasisKind::BSpline { degree: p }, &mesh);
        let mut lb = LocalBasis::default();
        let mut lb2 = LocalBasis::default();
        for e in 0..6 {
            let s = 0.3 * mesh.nodes[e] + 0.7 * mesh.nodes[e + 1];
            sp.eval(e, s, &mut lb);
            let h = 1e-6;
            sp.eval(e, s + h, &mut lb2);
            for a in 0..sp.local() {
                assert!(
                    ((lb2.d0[a] - lb.d0[a]) / h - lb.d1[a]).abs() < 1e-3 * (1.0 + lb.d1[a].abs())
                );
                assert!(
                    ((lb2.d1[a] - lb.d1[a]) / h - lb.d2[a]).abs() < 1e-2 * (1.0 + lb.d2[a].abs())
                );
            }
        }
    }
}

// runtime/compare.rs

#[test]
fn errors_are_relative_and_null_where_undefined() {
    let e = errors([1.1, 2.0, 0.0, 0.5], [1.0, 2.0, 0.0, 0.0]);
    // (1.1 - 1) / 1 up to the rounding of 1.1 (1 ulp of 1.1 = 2.2e-16).
    assert!((e.u.unwrap() - 0.1).abs() < 1e-15);
    assert_eq!(e.v, Some(0.0));
    assert_eq!(e.w, None);
    assert_eq!(e.gamma, None);
    // |(0.1, 0, 0)| / |(1, 2, 0)| = 0.1 / sqrt(5).
    assert!((e.disp_vector.unwrap() - 0.1 / 5f64.sqrt()).abs() < 1e-15);
}

// runtime/validity.rs

#[test]
fn rotation_angle_of_elementary_rotations() {
    // Planar rotation by 0.3 rad: p = cos, v' = sin (round-off of acos near 0.3: 1e-15).
    let a = 0.3f64;
    assert!((rotation_angle(a.cos(), a.sin(), 0.0, 0.0) - a).abs() < 1e-14);
    // Pure twist.
    assert!((rotation_angle(1.0, 0.0, 0.0, 0.2) - 0.2).abs() < 1e-14);
    // Out of plane: w' = -sin(b) with beta = b (beta = -atan(w' / r)).
    let b = 0.4f64;
    assert!((rotation_angle(b.cos(), 0.0, -b.sin(), 0.0) - b).abs() < 1e-14);
    // A stretched tangent does not rotate (acos near 1 turns a round-off of eps in the
    // trace into sqrt(eps) ~ 1.5e-8 in the angle).
    assert!(rotation_angle(1.2, 0.0, 0.0, 0.0).abs() < 1e-7);
}

// runtime/solve/stability.rs

#[test]
fn real_tolerance_covers_a_perturbed_double_root() {
    // A real 2x2 double root mu = 1 perturbed by a rotation of size e: Im = e.
    let delta = 1e-16;
    assert!(is_real((1.0, 1e-9), delta));
    assert!(!is_real((1.0, 1e-6), delta));
    // A Jordan block [[1, 1], [-e, 1]]: Im = sqrt(e), within C sqrt(delta |mu|) for e = delta.
    assert!(is_real((1.0, delta.sqrt()), delta));
    // Near zero the linear term keeps a tiny double root real.
    assert!(is_real((0.0, 5.0 * delta), delta));
}

// runtime/assembly.rs

/// The AVX transposition of the block loader gives the scalar loop's bits (same products in
/// the same order), for both block sizes and every block of a regular block column.
#[test]
fn loader_avx_transpose_matches_the_scalar_loop_bit_for_bit() {
    fn check<const B: usize>() {
        let len = 3 * B;
        let mut x = 0.377f64;
        let mut next = || {
            x = (x * 3.7 + 0.1).fract();
            x - 0.5
        };
        let col: Vec<f64> = (0..len * B).map(|_| next()).collect();
        let dr: [f64; B] = std::array::from_fn(|_| next() + 1.0);
        let dc: [f64; B] = std::array::from_fn(|_| next() + 1.0);
        for off in [0, B, 2 * B] {
            let (a, b) = enbeam::assembly::transpose_copies::<B>(&col, len, off, &dr, &dc);
            let Some(b) = b else {
                // No AVX2 on this CPU: the loader takes the scalar loop alone.
                #[cfg(target_arch = "x86_64")]
                assert!(!std::arch::is_x86_feature_detected!("avx2"));
                return;
            };
            for r in 0..B {
                for c in 0..B {
                    assert_eq!(a[r][c].to_bits(), b[r][c].to_bits(), "B {B}, ({r}, {c})");
                    // The definition, evaluated in the same order: exact equality.
                    assert_eq!(a[r][c], dr[r] * col[c * len + off + r] * dc[c]);
                }
            }
        }
    }
    check::<4>();
    check::<8>();
}

// runtime/solve/dd_residual.rs

/// The AVX2 + FMA copy of the double-double residual gives the portable copy's bits (the
/// error-free transformations are exact either way, the additions in the same order), on a
/// banded pattern with contiguous columns and one with a gap in a column.
#[test]
fn residual_dd_copies_agree_bit_for_bit() {
    let n: usize = 40;
    let mut x = 0.3141f64;
    let mut next = || {
        x = (x * 7.3 + 0.17).fract();
        x - 0.5
    };
    for gap in [false, true] {
        let (mut col_ptr, mut row_idx, mut vals) = (vec![0], vec![], vec![]);
        for c in 0..n {
            for r in c.saturating_sub(3)..(c + 4).min(n) {
                if gap && c % 5 == 0 && r == c + 1 {
                    continue;
                }
                row_idx.push(r);
                vals.push(next() * 1e3);
            }
            col_ptr.push(row_idx.len());
        }
        let b: Vec<f64> = (0..n).map(|_| next()).collect();
        let xs: Vec<f64> = (0..n).map(|_| next()).collect();
        let (fast, plain) = enbeam::solve::dd_residual::residual_dd_copies(
            &col_ptr,
            &row_idx,
            None,
            (&vals, None),
            &b,
            &xs,
        );
        for (i, (a, p)) in fast.iter().zip(&plain).enumerate() {
            assert_eq!(a.to_bits(), p.to_bits(), "gap {gap}, row {i}");
        }
        if !gap {
            // Every column one run of rows: the path that reads first_row instead of row_idx
            // gives the same bits (same operations in the same order), in both copies.
            let first_row: Vec<usize> = (0..n).map(|c| row_idx[col_ptr[c]]).collect();
            let (fast_c, plain_c) = enbeam::solve::dd_residual::residual_dd_copies(
                &col_ptr,
                &row_idx,
                Some(&first_row),
                (&vals, None),
                &b,
                &xs,
            );
            for (i, ((a, p), f)) in fast_c.iter().zip(&plain_c).zip(&fast).enumerate() {
                assert_eq!(a.to_bits(), p.to_bits(), "contiguous, row {i}");
                assert_eq!(a.to_bits(), f.to_bits(), "contiguous vs row_idx, row {i}");
            }
        }
        // And against a direct f64 evaluation, whose own error is at most 7 terms of ~5e2
        // times eps, ~1e-12: 1e-9 leaves a wide margin.
        for (i, a) in fast.iter().enumerate() {
            let mut r = b[i];
            for c in 0..n {
                for p in col_ptr[c]..col_ptr[c + 1] {
                    if row_idx[p] == i {
                        r -= vals[p] * xs[c];
                    }
                }
            }
            assert!((a - r).abs() <= 1e-9, "gap {gap}, row {i}: {a} vs {r}");
        }
    }
}

/// The double-double residual with the low parts of a double-double tangent
/// (`NewtonProblem::tangent_lo`: f32 multiples of a power of two, one pass over both arrays),
/// exactly: integer values `v` up to 2^20, low parts `k 2^-40` (`|k| <= 2^10`, below an ulp of
/// `v`; stored as `k` with the scale 2^-40), integer `x` up to 100 and `b = V x` (exact in
/// f64: each row's sum is below 2^30), so `b - (V + V_lo) x = -V_lo x`, a sum of multiples of
/// 2^-40 below 2^53 of them, which the residual must give bit for bit (the f64 product by `V`
/// alone would give 0), in both copies, on both paths.
#[test]
fn residual_dd_reads_the_low_parts_of_a_double_double_tangent() {
    let n: usize = 40;
    let mut seed = 12345u64;
    let mut next = |m: i64| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) as i64 % (2 * m + 1)) - m
    };
    let (mut col_ptr, mut row_idx, mut vals, mut vlo) = (vec![0], vec![], vec![], vec![]);
    for c in 0..n {
        for r in c.saturating_sub(3)..(c + 4).min(n) {
            row_idx.push(r);
            vals.push(next(1 << 20) as f64);
            vlo.push(next(1 << 10) as f32);
        }
        col_ptr.push(row_idx.len());
    }
    let scale = 2f64.powi(-40);
    let xs: Vec<f64> = (0..n).map(|_| next(100) as f64).collect();
    let (mut b, mut want) = (vec![0.0; n], vec![0i64; n]);
    for c in 0..n {
        for p in col_ptr[c]..col_ptr[c + 1] {
            b[row_idx[p]] += vals[p] * xs[c];
            want[row_idx[p]] -= vlo[p] as i64 * xs[c] as i64;
        }
    }
    let first_row: Vec<usize> = (0..n).map(|c| row_idx[col_ptr[c]]).collect();
    for fr in [None, Some(&first_row[..])] {
        let (fast, plain) = enbeam::solve::dd_residual::residual_dd_copies(
            &col_ptr,
            &row_idx,
            fr,
            (&vals, Some((&vlo, scale))),
            &b,
            &xs,
        );
        for i in 0..n {
            let w = want[i] as f64 * scale;
            assert_eq!(
                fast[i].to_bits(),
                w.to_bits(),
                "row {i}: {} vs {w}",
                fast[i]
            );
            assert_eq!(plain[i].to_bits(), w.to_bits(), "row {i} (portable copy)");
        }
        assert!(want.iter().any(|&w| w != 0));
    }
}

// runtime/solve/gmres.rs

/// `K x = r` for the tridiagonal `K` of [`gmres_test_matrix`] (Thomas algorithm; `K` is
/// diagonally dominant, so no pivoting is needed).
fn thomas(sub: f64, diag: &[f64], sup: f64, r: &[f64]) -> Vec<f64> {
    let n = r.len();
    let (mut c, mut d) = (vec![0.0; n], vec![0.0; n]);
    c[0] = sup / diag[0];
    d[0] = r[0] / diag[0];
    for i in 1..n {
        let m = diag[i] - sub * c[i - 1];
        c[i] = sup / m;
        d[i] = (r[i] - sub * d[i - 1]) / m;
    }
    for i in (0..n - 1).rev() {
        d[i] -= c[i] * d[i + 1];
    }
    d
}

/// The tridiagonal `K` (sub-diagonal -1, diagonal 2.5 + i / n, super-diagonal -1.2) and two
/// orthonormal vectors `u`, `w`.
fn gmres_test_matrix(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let diag: Vec<f64> = (0..n).map(|i| 2.5 + i as f64 / n as f64).collect();
    let s = (2.0 / n as f64).sqrt();
    let u: Vec<f64> = (0..n)
        .map(|i| s * (std::f64::consts::PI * (i as f64 + 0.5) / n as f64).cos())
        .collect();
    let w: Vec<f64> = (0..n)
        .map(|i| s * (2.0 * std::f64::consts::PI * (i as f64 + 0.5) / n as f64).cos())
        .collect();
    (diag, u, w)
}

/// GMRES with a preconditioner whose refinement diverges: `M^-1 = (I + 29 u u^T - 2.5 w w^T)
/// K^-1`, so `M^-1 K` has the eigenvalues 30, -1.5 and 1 (`u`, `w` orthonormal): the
/// Richardson iteration `c += M^-1 (r - K c)` has the iteration matrix `I - M^-1 K` of
/// spectral radius 29, while GMRES needs 3 iterations (3 distinct eigenvalues), as the
/// refinement at `eps cond > 1` in `refine_dd` (a few outlying modes). Tolerance: GMRES runs
/// to a preconditioned residual `|z - M^-1 K c| <= 1e-12 |z|`. `M^-1 K` is symmetric with
/// eigenvalues of modulus >= 1, so the error `|c - x| <= 1e-12 |z|`, and `|z| = |M^-1 K x| <=
/// 30 |x|`: at most 3e-11 relative, plus the round-off of the Thomas solves and products
/// (`eps cond(K)`, cond < 10 here, times a few dozen operations): 1e-10 bounds both. With 2
/// iterations allowed it cannot converge and returns `None`.
#[test]
fn gmres_converges_where_the_refinement_diverges() {
    let n = 64;
    let (diag, u, w) = gmres_test_matrix(n);
    let (sub, sup) = (-1.0, -1.2);
    let k = |v: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|i| {
                let mut s = diag[i] * v[i];
                if i > 0 {
                    s += sub * v[i - 1];
                }
                if i + 1 < n {
                    s += sup * v[i + 1];
                }
                s
            })
            .collect()
    };
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let precond = |v: &mut [f64]| {
        let y = thomas(sub, &diag, sup, v);
        let (au, aw) = (dot(&u, &y), dot(&w, &y));
        for i in 0..v.len() {
            v[i] = y[i] + 29.0 * au * u[i] - 2.5 * aw * w[i];
        }
        true
    };
    let exact: Vec<f64> = (0..n).map(|i| (0.3 * i as f64).sin() + 0.1).collect();
    let r = k(&exact);
    let mut z = r.clone();
    precond(&mut z);
    let err = |c: &[f64]| {
        let d: f64 = c.iter().zip(&exact).map(|(a, b)| (a - b).powi(2)).sum();
        (d / dot(&exact, &exact)).sqrt()
    };
    // The refinement from 0: its first correction is z, the second moves away.
    let mut c1 = z.clone();
    let res: Vec<f64> = r.iter().zip(k(&c1)).map(|(a, b)| a - b).collect();
    let mut dz = res;
    precond(&mut dz);
    c1.iter_mut().zip(&dz).for_each(|(a, b)| *a += b);
    assert!(
        err(&z) > 0.1 && err(&c1) > err(&z),
        "{} {}",
        err(&z),
        err(&c1)
    );
    let c = enbeam::solve::gmres::gmres(&z, 10, 1e-12, k, precond).expect("converges");
    assert!(err(&c) <= 1e-10, "{:e}", err(&c));
    assert!(enbeam::solve::gmres::gmres(&z, 2, 1e-12, k, precond).is_none());
}
