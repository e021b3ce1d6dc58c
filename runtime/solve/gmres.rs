//! GMRES for the correction equation of the double-double refinement at the round-off floor
//! (GMRES-IR: Carson & Higham, "Accelerating the solution of linear systems by iterative
//! refinement in three precisions", SIAM J. Sci. Comput. 40, 2018).
//!
//! The refinement of [`crate::solve::newton`] solves `K c = r` (`r` the residual of the
//! linear system in double-double) with the LU factors `M` of `K`: `c = M^-1 r`. That
//! converges where `eps cond(K) < 1`. On a fine Hermite mesh `cond_1(D K D)` grows like
//! `(L/h)^4`: 1.0e13 at 1000 elements, 8.1e14 at 3000, 1.2e17 at 10^4, 2.6e17 at 2*10^4 (the
//! default scene's loads, docs/BENCHMARKS.md, "Session 9"). So from about 5000 elements
//! the correction of the smoothest modes is wrong by more than itself, and the refinement is
//! rejected. GMRES on the preconditioned system `M^-1 K c = M^-1 r` converges even so:
//! `M^-1 K = I + E` with `E` large only in the few smoothest modes, and GMRES removes a few
//! outlying eigenvalues in a few iterations (measured: 4-5 iterations to a relative residual of
//! 1e-10 at 10^4 and 2*10^4 elements). The products `K v` are formed in double-double (as the
//! refinement's residual): in f64 a smooth `v` would lose them to cancellation.
//!
//! Here GMRES is the plain restarted-free form (one Arnoldi cycle of at most `m` vectors,
//! modified Gram-Schmidt, Givens rotations; Saad, *Iterative Methods for Sparse Linear
//! Systems*, 2nd ed., Alg. 6.9). Written here: a few dozen lines over the caller's two
//! operators (`K v` in double-double, `M^-1` by the existing factors), which no crate of the
//! dependency tree offers in that form (faer's iterative solvers take f64 operators).

use super::norm;

/// Solves `K c = r` by GMRES on `M^-1 K c = z`, `z = M^-1 r` (the caller's: the refinement
/// has just computed it), from `c = 0`, to `|z - M^-1 K c| <= tol |z|` within `m`
/// iterations. `k(v)` returns `K v`; `precond(v)` applies `M^-1` in place (`false`: it
/// failed). Each iteration is one product by `K` and one by `M^-1`. `None` if the tolerance
/// is not met in `m` iterations, a preconditioner solve fails or a value is not finite: the
/// caller keeps what it had.
pub fn gmres(
    z: &[f64],
    m: usize,
    tol: f64,
    mut k: impl FnMut(&[f64]) -> Vec<f64>,
    mut precond: impl FnMut(&mut [f64]) -> bool,
) -> Option<Vec<f64>> {
    let n = z.len();
    let beta = norm(z);
    if !beta.is_finite() {
        return None;
    }
    if beta == 0.0 {
        return Some(vec![0.0; n]);
    }
    let mut basis: Vec<Vec<f64>> = vec![z.iter().map(|x| x / beta).collect()];
    // h[j]: column j of the Hessenberg matrix, rotated to upper triangular as it is built.
    let mut h: Vec<Vec<f64>> = Vec::with_capacity(m);
    let mut rotations: Vec<(f64, f64)> = Vec::with_capacity(m);
    // g: the rotated right-hand side beta e_1; |g[j + 1]| is the preconditioned residual.
    let mut g = vec![beta];
    for j in 0..m {
        let mut w = k(&basis[j]);
        if !precond(&mut w) {
            return None;
        }
        let mut col = Vec::with_capacity(j + 2);
        for v in &basis {
            let hij: f64 = w.iter().zip(v).map(|(a, b)| a * b).sum();
            w.iter_mut().zip(v).for_each(|(a, b)| *a -= hij * b);
            col.push(hij);
        }
        let hnext = norm(&w);
        col.push(hnext);
        for (i, &(cs, sn)) in rotations.iter().enumerate() {
            let (a, b) = (col[i], col[i + 1]);
            col[i] = cs * a + sn * b;
            col[i + 1] = -sn * a + cs * b;
        }
        let d = col[j].hypot(col[j + 1]);
        if !(d.is_finite() && d > 0.0) {
            return None;
        }
        let (cs, sn) = (col[j] / d, col[j + 1] / d);
        col[j] = d;
        col.truncate(j + 1);
        rotations.push((cs, sn));
        h.push(col);
        g.push(-sn * g[j]);
        g[j] *= cs;
        let converged = g[j + 1].abs() <= tol * beta;
        if converged || hnext == 0.0 {
            return Some(combine(&h, &g, &basis));
        }
        basis.push(w.iter().map(|x| x / hnext).collect());
    }
    None
}

/// `c = V y` with `y` from the triangular system `H y = g` (`h[j]` is column `j`).
fn combine(h: &[Vec<f64>], g: &[f64], basis: &[Vec<f64>]) -> Vec<f64> {
    let k = h.len();
    let mut y = g[..k].to_vec();
    for i in (0..k).rev() {
        for (jj, col) in h.iter().enumerate().skip(i + 1) {
            y[i] -= col[i] * y[jj];
        }
        y[i] /= h[i][i];
    }
    let mut c = vec![0.0; basis[0].len()];
    for (yi, v) in y.iter().zip(basis) {
        c.iter_mut().zip(v).for_each(|(a, b)| *a += yi * b);
    }
    c
}
