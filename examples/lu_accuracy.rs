//! The forward error of the tangent's LU (the block-tridiagonal LU of `SparseSystem::solve`,
//! in f64) against the state the tangent is assembled at: the default scene's loads in one
//! load step, the tangent at `s q*` (`q*` the converged state, `s` = 0, 0.25, 0.5, 1) and at
//! the linear state (one Newton step from 0 at full load).
//!
//! `cargo run --release --example lu_accuracy -- [--banded | --sparse] [elements ...]`
//! (default 1000 3000 10000; `--banded`, `--sparse`: the banded LU with partial pivoting or
//! faer's sparse LU instead of the block-tridiagonal LU)
//!
//! For each test vector `v` (all ones; the ramp `i / n`; the converged state) the right-hand
//! side `K v` is formed in double-double (`residual_dd_copies`), so the relative error of
//! the solution `|K~^-1 (K v) - v| / |v|` is the LU's alone. It shows why the later load steps
//! of a fine mesh need GMRES (docs/BENCHMARKS.md, "Session 12"): at 10^4 elements
//! `eps cond(K)` is of order 10 (session 9: `cond_1(D K D)` = 1.2e17), so every LU's error is
//! of order 1 in the smoothest modes; the block LU of the undeformed tangent (decoupled
//! fields, identical element matrices, so alike roundings) is the exception, 1e-3, which is
//! why the first load step's refinements contract and the later steps' do not.

use enbeam::assembly::SparseSystem;
use enbeam::scene::Scene;
use enbeam::solve::dd_residual::residual_dd_copies;

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn main() -> enbeam::Result<()> {
    let mut ns: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    if ns.is_empty() {
        ns = vec![1000, 3000, 10_000];
    }
    if std::env::args().any(|a| a == "--banded") {
        enbeam::assembly::force_banded_lu(true);
    }
    if std::env::args().any(|a| a == "--sparse") {
        enbeam::assembly::force_sparse_lu(true);
    }
    println!("| elements | tangent at | LU | error, ones | error, ramp | error, converged state |");
    println!("|---|---|---|---|---|---|");
    for n in ns {
        let text = include_str!("../scenes/default.toml")
            .replace("elements = 20", &format!("elements = {n}"))
            .replace("steps = 2", "steps = 1");
        let p = Scene::parse(&text)?.problem;
        let sol = p.solve()?;
        let d = &sol.disc;
        let (nd, nfree) = (sol.q.len(), d.nfree());
        // The free tangent at the global state q (full load: the dead moment's load
        // stiffness included) and the free residual.
        let tangent = |q: &[f64]| -> enbeam::Result<(SparseSystem, Vec<f64>)> {
            let mut sys = SparseSystem::new(d)?;
            let mut r = vec![0.0; nd];
            d.assemble(q, &mut r, Some(&mut sys.vals), 1.0)?;
            d.subtract_external(q, 1.0, &mut r, Some(&mut sys.vals), 1.0)?;
            let mut rf = vec![0.0; nfree];
            d.restrict(&r, &mut rf);
            Ok((sys, rf))
        };
        let mut conv = vec![0.0; nfree];
        d.restrict(&sol.q, &mut conv);
        let state = |s: f64| {
            let x: Vec<f64> = conv.iter().map(|v| s * v).collect();
            let mut q = vec![0.0; nd];
            d.expand(&x, 1.0, &mut q);
            q
        };
        let (mut k0, r0) = tangent(&state(0.0))?;
        let mut xlin: Vec<f64> = r0.iter().map(|v| -v).collect();
        k0.solve(&mut xlin)?;
        let mut qlin = vec![0.0; nd];
        d.expand(&xlin, 1.0, &mut qlin);
        let tests = [
            vec![1.0; nfree],
            (0..nfree).map(|i| i as f64 / nfree as f64).collect(),
            conv.clone(),
        ];
        let zero = vec![0.0; nfree];
        let states = [
            ("0".to_string(), state(0.0)),
            ("the linear state".to_string(), qlin),
            ("0.25 q*".to_string(), state(0.25)),
            ("0.5 q*".to_string(), state(0.5)),
            ("q* (converged)".to_string(), state(1.0)),
        ];
        for (name, q) in &states {
            let (mut sys, _) = tangent(q)?;
            let mut errs = vec![];
            let lu = if sys.is_block_tridiagonal() {
                "block"
            } else if sys.is_banded() {
                "banded"
            } else {
                "sparse"
            };
            for v in &tests {
                // -(0 - K v) in double-double.
                let (neg, _) = residual_dd_copies(
                    &d.col_ptr,
                    &d.row_idx,
                    Some(&d.first_row),
                    (&sys.vals, None),
                    &zero,
                    v,
                );
                let mut w: Vec<f64> = neg.iter().map(|a| -a).collect();
                sys.solve(&mut w)?;
                let e = w
                    .iter()
                    .zip(v)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt();
                errs.push(format!("{:.2e}", e / norm(v)));
            }
            println!("| {n} | {name} | {lu} | {} |", errs.join(" | "));
        }
    }
    Ok(())
}
