//! The linear solve of one Newton iteration, block-tridiagonal LU and banded LU against
//! faer's sparse LU (same run, interleaved), and the default scene end to end with each.
//!
//! `cargo run --release --example linear_solve -- [rounds] [large]`
//!
//! With `large`, also one full static solve of 10^4 3D elements with each LU (tip force +
//! torque, one load step, tolerance 1e-8, as `examples/scaling.rs`; seconds each).
//!
//! "solve" = `SparseSystem::solve`: equilibration `D A D`, numeric factorisation, solve (the
//! sparse path's symbolic LU is computed once before timing, as in a Newton loop); "one
//! thread" = the block LU with `force_serial_factorization` (from 1024 block rows the default
//! runs the two fronts on two threads; same bits). The
//! tangent is assembled at the uniform state `q = 1e-3` (as `examples/scaling.rs`). Each
//! figure is the median over `rounds` (default 7) of the mean over a batch of about 0.2 s;
//! the paths alternate batch by batch, so machine load hits all alike.

use std::path::Path;
use std::time::Instant;

use enbeam::assembly::{force_banded_lu, force_sparse_lu, Discretization, SparseSystem};
use enbeam::banded::BandedLu;
use enbeam::block_tridiagonal::{
    force_portable_kernels, force_serial_factorization, BlockTridiagonalLu,
};
use enbeam::problem::find_kernel;
use enbeam::scene::Scene;
use enbeam::{Analysis, End, FieldsChoice, Problem, Section, Theory};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Mean seconds per call of `f` over a batch of about `budget` seconds.
fn batch(budget: f64, mut f: impl FnMut()) -> f64 {
    let t0 = Instant::now();
    f();
    let one = t0.elapsed().as_secs_f64().max(1e-7);
    let reps = ((budget / one) as usize).clamp(1, 100_000);
    let t0 = Instant::now();
    for _ in 0..reps {
        f();
    }
    t0.elapsed().as_secs_f64() / reps as f64
}

/// Position of `A(row, col)` in the storage of a `BlockTridiagonalLu<8>` (block pattern).
fn blk_index(row: usize, col: usize) -> usize {
    BlockTridiagonalLu::<8>::position(row, col).expect("block-tridiagonal pattern")
}

fn problem(n: usize, three_d: bool) -> Problem {
    let mut p = Problem::new(1.0, Section::circle(2.1e11, 8.1e10, 7850.0, 0.01))
        .elements(n)
        .theory(Theory::Enhanced)
        .clamp(End::Start)
        .tip_force([0.0, -200.0, if three_d { -100.0 } else { 0.0 }])
        .analysis(Analysis::statics());
    if three_d {
        p = p.fields(FieldsChoice::ThreeD).tip_moment([50.0, 0.0, 0.0]);
    }
    p
}

fn main() -> enbeam::Result<()> {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(7);
    println!("| mesh | free dofs | kl, ku | band storage / nnz | assembly R + K [s] | solve, sparse LU [s] | solve, banded LU [s] | solve, block LU [s] | block LU, one thread [s] | block vs banded | block / assembly | Newton iteration banded -> block [s] | max rel. difference block vs banded, vs sparse | backward error sparse, banded, block |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (n, three_d) in [(20, true), (20, false), (10_000, true), (10_000, false)] {
        let p = problem(n, three_d);
        let d = Discretization::new(&p, find_kernel(&p.variant_name()?)?)?;
        let q = vec![1e-3; d.ndof];
        let mut r = vec![0.0; d.ndof];
        let mut vals = vec![0.0; d.nnz()];
        d.assemble(&q, &mut r, Some(&mut vals), 1.0)?;
        let mut block = SparseSystem::new(&d)?;
        let before = force_banded_lu(true);
        let band = SparseSystem::new(&d);
        force_banded_lu(before);
        let mut band = band?;
        let mut sparse = SparseSystem::with_sparse_lu(&d)?;
        assert!(block.is_block_tridiagonal() && band.is_banded() && !band.is_block_tridiagonal());
        block.vals.copy_from_slice(&vals);
        band.vals.copy_from_slice(&vals);
        sparse.vals.copy_from_slice(&vals);
        let rhs: Vec<f64> = r.iter().take(d.nfree()).map(|x| -x).collect();
        let rhs: Vec<f64> = if rhs.iter().all(|&x| x == 0.0) {
            vec![1.0; d.nfree()]
        } else {
            rhs
        };
        let (mut xb, mut xs, mut xk) = (rhs.clone(), rhs.clone(), rhs.clone());
        band.solve(&mut xb)?;
        block.solve(&mut xk)?;
        sparse.solve(&mut xs)?; // symbolic LU once, outside the timing
        let rel = |x: &[f64], y: &[f64]| {
            let scale = y.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            x.iter()
                .zip(y)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
                / scale
        };
        let (diff_b, diff_s) = (rel(&xk, &xb), rel(&xk, &xs));
        // Backward error |A x - b|_inf / (|A|_inf |x|_inf + |b|_inf) of each solution.
        let berr = |x: &[f64]| {
            let nf = d.nfree();
            let (mut ax, mut rowsum) = (vec![0.0; nf], vec![0.0; nf]);
            for (c, xc) in x.iter().enumerate() {
                for k in d.col_ptr[c]..d.col_ptr[c + 1] {
                    ax[d.row_idx[k]] += vals[k] * xc;
                    rowsum[d.row_idx[k]] += vals[k].abs();
                }
            }
            let inf = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let res: Vec<f64> = ax.iter().zip(&rhs).map(|(a, b)| a - b).collect();
            inf(&res) / (inf(&rowsum) * inf(x) + inf(&rhs))
        };
        let (bb, bs, bk) = (berr(&xb), berr(&xs), berr(&xk));
        let budget = 0.2;
        let (mut ta, mut ts, mut tb, mut tk, mut t1) = (vec![], vec![], vec![], vec![], vec![]);
        let mut x = rhs.clone();
        for _ in 0..rounds {
            ts.push(batch(budget, || {
                x.copy_from_slice(&rhs);
                sparse.solve(&mut x).unwrap();
            }));
            tb.push(batch(budget, || {
                x.copy_from_slice(&rhs);
                band.solve(&mut x).unwrap();
            }));
            tk.push(batch(budget, || {
                x.copy_from_slice(&rhs);
                block.solve(&mut x).unwrap();
            }));
            let before = force_serial_factorization(true);
            t1.push(batch(budget, || {
                x.copy_from_slice(&rhs);
                block.solve(&mut x).unwrap();
            }));
            force_serial_factorization(before);
            ta.push(batch(budget, || {
                d.assemble(&q, &mut r, Some(&mut vals), 1.0).unwrap();
            }));
        }
        assert_eq!(block.block_fallbacks, 0);
        let (ta, ts, tb, tk, t1) = (median(ta), median(ts), median(tb), median(tk), median(t1));
        // Storage of the band as SparseSystem::new sized it.
        let nfree = d.nfree();
        let (kl, ku) = {
            let mut kl = 0usize;
            let mut ku = 0usize;
            for c in 0..nfree {
                let rows = &d.row_idx[d.col_ptr[c]..d.col_ptr[c + 1]];
                ku = ku.max(c - rows[0]);
                kl = kl.max(rows[rows.len() - 1] - c);
            }
            (kl, ku)
        };
        let ratio = (nfree * (2 * kl + ku + 1)) as f64 / d.nnz() as f64;
        println!(
            "| {n} {} Hermite | {nfree} | {kl}, {ku} | {ratio:.2} | {ta:.3e} | {ts:.3e} | {tb:.3e} | {tk:.3e} | {t1:.3e} | {:.2}x | {:.2} | {:.3e} -> {:.3e} | {diff_b:.1e}, {diff_s:.1e} | {bs:.1e}, {bb:.1e}, {bk:.1e} |",
            if three_d { "3D" } else { "planar" },
            tb / tk,
            tk / ta,
            ta + tb,
            ta + tk
        );
    }

    // Where the banded solve's time goes: the same LU on the equilibrated 10^4 3D tangent.
    {
        let p = problem(10_000, true);
        let d = Discretization::new(&p, find_kernel(&p.variant_name()?)?)?;
        let q = vec![1e-3; d.ndof];
        let mut r = vec![0.0; d.ndof];
        let mut vals = vec![0.0; d.nnz()];
        d.assemble(&q, &mut r, Some(&mut vals), 1.0)?;
        let nf = d.nfree();
        let first: Vec<usize> = (0..nf).map(|c| d.row_idx[d.col_ptr[c]]).collect();
        let last: Vec<usize> = (0..nf).map(|c| d.row_idx[d.col_ptr[c + 1] - 1]).collect();
        let dg: Vec<f64> = (0..nf)
            .map(|c| 1.0 / vals[d.col_ptr[c] + c - first[c]].abs().sqrt())
            .collect();
        let scaled: Vec<f64> = (0..nf)
            .flat_map(|c| (d.col_ptr[c]..d.col_ptr[c + 1]).map(move |k| (c, k)))
            .map(|(c, k)| dg[d.row_idx[k]] * vals[k] * dg[c])
            .collect();
        let mut lu = BandedLu::from_profile(&first, &last);
        let mut b = vec![1.0; nf];
        let (mut tl, mut tf, mut ts) = (vec![], vec![], vec![]);
        for _ in 0..rounds.max(5) {
            let t0 = Instant::now();
            for c in 0..nf {
                let col = &scaled[d.col_ptr[c]..d.col_ptr[c + 1]];
                lu.set_column(c, first[c], col.iter().copied());
            }
            let t1 = Instant::now();
            lu.factor().expect("regular");
            let t2 = Instant::now();
            lu.solve(&mut b);
            tl.push((t1 - t0).as_secs_f64());
            tf.push((t2 - t1).as_secs_f64());
            ts.push(t2.elapsed().as_secs_f64());
        }
        println!();
        println!(
            "banded LU alone, 10^4 3D ({nf} dofs, storage {:.1} MB), median: load {:.3e} s, factor {:.3e} s, solve {:.3e} s",
            lu.storage_len() as f64 * 8e-6,
            median(tl),
            median(tf),
            median(ts)
        );

        // The block LU alone on the same matrix (padded numbering, fixed dofs identity):
        // load + scale from the CSC values in a separate pass (SparseSystem fuses it into the
        // factorisation, `factor_loading`), factor, solve, with the AVX2 kernels and the
        // portable ones.
        let nb = d.ndof / 8;
        let mut blk = BlockTridiagonalLu::<8>::new(nb);
        let mut bp = vec![0.0; d.ndof];
        println!();
        println!("| block LU alone, 10^4 3D ({nf} free dofs, {nb} blocks, storage {:.1} MB), median | load + scale, separate pass [s] | factor [s] | solve [s] | total [s] |", (3 * nb * 64) as f64 * 8e-6);
        println!("|---|---|---|---|---|");
        for portable in [false, true] {
            let before = force_portable_kernels(portable);
            let (mut tl, mut tf, mut ts) = (vec![], vec![], vec![]);
            for _ in 0..rounds.max(5) {
                let t0 = Instant::now();
                {
                    let v = blk.values_mut();
                    for g in 0..d.ndof {
                        if d.free_of[g] == usize::MAX {
                            v[blk_index(g, g)] = 1.0;
                        }
                    }
                    let mut dgv = vec![0.0; nf];
                    for c in 0..nf {
                        dgv[c] = 1.0 / vals[d.col_ptr[c] + c - first[c]].abs().sqrt();
                    }
                    for c in 0..nf {
                        let gc = d.global_of[c];
                        let (p0, p1) = (d.col_ptr[c], d.col_ptr[c + 1]);
                        for (&r, &a) in d.row_idx[p0..p1].iter().zip(&vals[p0..p1]) {
                            v[blk_index(d.global_of[r], gc)] = dgv[r] * a * dgv[c];
                        }
                    }
                }
                let t1 = Instant::now();
                blk.factor().expect("no breakdown");
                let t2 = Instant::now();
                bp.iter_mut().for_each(|x| *x = 0.0);
                for c in 0..nf {
                    bp[d.global_of[c]] = 1.0;
                }
                let t3 = Instant::now();
                blk.solve(&mut bp);
                tl.push((t1 - t0).as_secs_f64());
                tf.push((t2 - t1).as_secs_f64());
                ts.push(t3.elapsed().as_secs_f64());
            }
            force_portable_kernels(before);
            let (l, f, s) = (median(tl), median(tf), median(ts));
            println!(
                "| {} kernels | {l:.3e} | {f:.3e} | {s:.3e} | {:.3e} |",
                if portable { "portable (SSE2)" } else { "AVX2" },
                l + f + s
            );
        }
    }

    // The default scene end to end (scene parse excluded), each path on its own.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let scene = Scene::from_file(&path)?;
    // 0: sparse LU, 1: banded LU, 2: block LU.
    let run = |path: usize| -> enbeam::Result<(f64, f64, f64, usize, [f64; 4])> {
        let before = force_sparse_lu(path == 0);
        let before_b = force_banded_lu(path == 1);
        let mut out = None;
        let t = batch(0.2, || out = Some(scene.problem.solve()));
        force_sparse_lu(before);
        force_banded_lu(before_b);
        let sol = out.expect("ran")?;
        Ok((
            t,
            sol.timings.linear,
            sol.timings.assembly,
            sol.newton_iterations(),
            sol.tip(),
        ))
    };
    let (mut es, mut eb, mut ek) = (vec![], vec![], vec![]);
    let (mut ls, mut lb, mut lk) = (vec![], vec![], vec![]);
    let mut info = None;
    for _ in 0..rounds {
        let s = run(0)?;
        let b = run(1)?;
        let k = run(2)?;
        es.push(s.0);
        ls.push(s.1);
        eb.push(b.0);
        lb.push(b.1);
        ek.push(k.0);
        lk.push(k.1);
        info = Some((s, b, k));
    }
    let (s, b, k) = info.expect("rounds >= 1");
    let large = std::env::args().any(|a| a == "large");
    println!();
    println!("| default scene (scenes/default.toml) | end to end [s] | of which linear solves [s] | assembly [s] | Newton iterations | tip w |");
    println!("|---|---|---|---|---|---|");
    println!(
        "| sparse LU | {:.3e} | {:.3e} | {:.3e} | {} | {:.15e} |",
        median(es),
        median(ls),
        s.2,
        s.3,
        s.4[2]
    );
    println!(
        "| banded LU | {:.3e} | {:.3e} | {:.3e} | {} | {:.15e} |",
        median(eb),
        median(lb),
        b.2,
        b.3,
        b.4[2]
    );
    println!(
        "| block LU | {:.3e} | {:.3e} | {:.3e} | {} | {:.15e} |",
        median(ek),
        median(lk),
        k.2,
        k.3,
        k.4[2]
    );
    let tipdiff = |x: &[f64; 4], y: &[f64; 4]| {
        (0..4).fold(0.0f64, |m, i| m.max((x[i] - y[i]).abs()))
            / y.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    };
    println!(
        "max tip difference / max |tip|: banded vs sparse {:.1e}, block vs banded {:.1e}",
        tipdiff(&b.4, &s.4),
        tipdiff(&k.4, &b.4)
    );
    if large {
        let p = problem(10_000, true).analysis(Analysis::Static {
            steps: 1,
            tolerance: 1e-8,
            max_iterations: 30,
        });
        println!();
        println!("| 10^4 3D elements, one load step | end to end [s] | linear solves [s] | assembly [s] | Newton iterations | converged | tip w |");
        println!("|---|---|---|---|---|---|---|");
        for path in 0..3 {
            let before = force_sparse_lu(path == 0);
            let before_b = force_banded_lu(path == 1);
            let t0 = Instant::now();
            let sol = p.solve();
            let t = t0.elapsed().as_secs_f64();
            force_sparse_lu(before);
            force_banded_lu(before_b);
            let sol = sol?;
            println!(
                "| {} | {t:.3e} | {:.3e} | {:.3e} | {} | {} | {:.15e} |",
                ["sparse LU", "banded LU", "block LU"][path],
                sol.timings.linear,
                sol.timings.assembly,
                sol.newton_iterations(),
                sol.converged,
                sol.tip()[2]
            );
        }
    }
    Ok(())
}
