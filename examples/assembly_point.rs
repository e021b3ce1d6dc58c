//! Assembly time per quadrature point against the kernel call itself, same run: the
//! specialised element loop (`numerics/element_loop.rs`) and the generic one
//! (`assembly::force_generic_loop`), residual + tangent and residual only, for every static
//! variant on a uniform Hermite mesh (4 Gauss points an element).
//!
//! `cargo run --release --example assembly_point -- [elements] [repeats] [variant] [calls]`
//!
//! `variant` (a substring of the variant's name) runs only the variants that contain it;
//! `calls` then skips the timing and only runs that many residual + tangent assemblies of the
//! specialised loop, for instruction counts (`valgrind --tool=callgrind`).
//!
//! "kernel" is `stress_tangent` (or `stress`) called through the variant's free function on
//! the jets of the same points, in cache (the first 64 points, cycled), so the ratio
//! assembly / kernel is the overhead of the loop: basis contraction, tangent contraction,
//! scatter. "baseline copy" is the same specialised loop forced to its SSE2 copy
//! (`element_loop::force_baseline_simd`) on a CPU where the AVX2 copy runs, "copies' diff."
//! the largest difference between the two copies' residual and tangent over the largest
//! entry (0: no FMA, the copies give the same bits). "compensated R+K" is the specialised
//! loop with its tangent's scatter compensated (`Discretization::assemble_compensated`: the
//! low parts of `[analysis] tangent = "double-double"`). Median of `repeats` batches of
//! about 50 ms.

use std::time::Instant;

use enbeam::assembly::{force_generic_loop, Discretization};
use enbeam::element_loop::force_baseline_simd;
use enbeam::problem::find_kernel;
use enbeam::{End, FieldsChoice, Problem, Section, Theory};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds per call of `f`, median of `repeats` batches sized to ~50 ms.
fn time(repeats: usize, mut f: impl FnMut()) -> f64 {
    let t0 = Instant::now();
    let mut calls = 0usize;
    while t0.elapsed().as_secs_f64() < 0.02 {
        f();
        calls += 1;
    }
    let per = t0.elapsed().as_secs_f64() / calls as f64;
    let batch = ((0.05 / per) as usize).max(1);
    median(
        (0..repeats)
            .map(|_| {
                let t = Instant::now();
                for _ in 0..batch {
                    f();
                }
                t.elapsed().as_secs_f64() / batch as f64
            })
            .collect(),
    )
}

fn main() -> enbeam::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let repeats: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(7);
    let only = args.get(3).map_or("", String::as_str);
    let calls: Option<usize> = args.get(4).and_then(|s| s.parse().ok());
    let sec = Section::circle(2.1e11, 8.1e10, 7850.0, 0.01);
    println!(
        "machine: {} cpus; {n} Hermite elements, 4 Gauss points each; median of {repeats} batches",
        std::thread::available_parallelism().map_or(0, |x| x.get())
    );
    println!();
    println!("| variant | kernel R+K [ns] | specialised R+K [ns/point] | ratio | baseline copy R+K [ns/point] | ratio | copies' diff. | generic R+K [ns/point] | ratio | speed-up | kernel R [ns] | specialised R [ns/point] | generic R [ns/point] | max rel. diff. | compensated R+K [ns/point] | ratio to specialised R+K |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for three_d in [true, false] {
        for theory in Theory::ALL {
            let mut p = Problem::new(1.0, sec)
                .elements(n)
                .theory(theory)
                .clamp(End::Start);
            if three_d {
                p = p.fields(FieldsChoice::ThreeD);
            } else {
                p = p.fields(FieldsChoice::Planar);
            }
            let name = p.variant_name()?;
            if !name.contains(only) {
                continue;
            }
            let kernel = find_kernel(&name)?;
            let fixed = Discretization::new(&p, kernel)?;
            let old = force_generic_loop(true);
            let generic = Discretization::new(&p, kernel)?;
            force_generic_loop(old);
            // A smooth, moderate state with every jet non-zero: field f = A_f s^2 (Hermite
            // dofs: value and slope at each node), A = (1e-3, 0.05, 0.03, 0.1).
            let nf = fixed.nf;
            let amp = [1e-3, 0.05, 0.03, 0.1];
            let q: Vec<f64> = (0..fixed.ndof)
                .map(|i| {
                    let (b, f) = (i / nf, i % nf);
                    let x = fixed.space.nodes[b / 2];
                    if b % 2 == 0 {
                        amp[f] * x * x
                    } else {
                        2.0 * amp[f] * x
                    }
                })
                .collect();
            let mut r = vec![0.0; fixed.ndof];
            let mut vals = vec![0.0; fixed.nnz()];
            let mut r2 = vec![0.0; fixed.ndof];
            let mut vals2 = vec![0.0; fixed.nnz()];
            fixed.assemble(&q, &mut r, Some(&mut vals), 1.0)?;
            generic.assemble(&q, &mut r2, Some(&mut vals2), 1.0)?;
            // max |a - b| / max |b|: the two loops sum the same terms in the same order up to
            // the skipped zeros, so this is round-off.
            let rel = |a: &[f64], b: &[f64]| {
                let m = b.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
                a.iter()
                    .zip(b)
                    .fold(0.0f64, |acc, (x, y)| acc.max((x - y).abs()))
                    / m
            };
            let diff = rel(&r, &r2).max(rel(&vals, &vals2));
            if let Some(calls) = calls {
                for _ in 0..calls {
                    vals.iter_mut().for_each(|x| *x = 0.0);
                    fixed.assemble(&q, &mut r, Some(&mut vals), 1.0)?;
                }
                println!("{name}: {calls} assemblies of the specialised loop");
                continue;
            }
            let points = (4 * n) as f64;
            let t_fixed = time(repeats, || {
                vals.iter_mut().for_each(|x| *x = 0.0);
                fixed.assemble(&q, &mut r, Some(&mut vals), 1.0).ok();
            }) / points;
            // The baseline (SSE2) copy of the specialised loop, for the AVX2 one's speed-up;
            // both must give the same bits (no FMA, no reassociation).
            let (mut r3, mut vals3) = (vec![0.0; fixed.ndof], vec![0.0; fixed.nnz()]);
            let old_simd = force_baseline_simd(true);
            fixed.assemble(&q, &mut r3, Some(&mut vals3), 1.0)?;
            let t_base = time(repeats, || {
                vals3.iter_mut().for_each(|x| *x = 0.0);
                fixed.assemble(&q, &mut r3, Some(&mut vals3), 1.0).ok();
            }) / points;
            force_baseline_simd(old_simd);
            let copies = rel(&r, &r3).max(rel(&vals, &vals3));
            let t_generic = time(repeats, || {
                vals2.iter_mut().for_each(|x| *x = 0.0);
                generic.assemble(&q, &mut r2, Some(&mut vals2), 1.0).ok();
            }) / points;
            let t_fixed_r = time(repeats, || {
                fixed.assemble(&q, &mut r, None, 1.0).ok();
            }) / points;
            let t_generic_r = time(repeats, || {
                generic.assemble(&q, &mut r2, None, 1.0).ok();
            }) / points;
            let (mut hi, mut lo) = (vec![0.0; fixed.nnz()], vec![0f32; fixed.nnz()]);
            let scale = fixed.low_part_scale();
            let t_dd = time(repeats, || {
                hi.iter_mut().for_each(|x| *x = 0.0);
                lo.iter_mut().for_each(|x| *x = 0.0);
                let low = enbeam::double_double::LowParts {
                    values: &mut lo,
                    scale,
                };
                fixed
                    .assemble_compensated(&q, &mut r, Some(&mut hi), Some(low), 1.0)
                    .ok();
            }) / points;
            // The kernel alone at the jets of the first 64 points (in cache).
            let info = kernel.info();
            let jets: Vec<Vec<f64>> = (0..64)
                .map(|i| {
                    let s = (i as f64 + 0.5) / (4.0 * n as f64);
                    fixed.jets_at(&q, s.min(1.0))
                })
                .collect();
            let mut nn = vec![0.0; info.jets.len()];
            let mut tt = vec![0.0; info.tangent_pattern.len()];
            let c = fixed.consts;
            let t_kernel = time(repeats, || {
                for j in &jets {
                    kernel.stress_tangent(std::hint::black_box(j), &c, &mut nn, &mut tt);
                }
                std::hint::black_box(&tt);
            }) / 64.0;
            let t_kernel_r = time(repeats, || {
                for j in &jets {
                    kernel.stress(std::hint::black_box(j), &c, &mut nn);
                }
                std::hint::black_box(&nn);
            }) / 64.0;
            if name == "enhanced_3d_static" {
                // The headline variant's kernel through its free function (no `dyn`).
                use enbeam::generated::kernels::enhanced_3d_static as k;
                let arr: Vec<[f64; 8]> =
                    jets.iter().map(|j| std::array::from_fn(|i| j[i])).collect();
                let (mut n8, mut t21) = ([0.0; 8], [0.0; 21]);
                let t_direct = time(repeats, || {
                    for j in &arr {
                        k::stress_tangent(std::hint::black_box(j), &c, &mut n8, &mut t21);
                    }
                    std::hint::black_box(&t21);
                }) / 64.0;
                eprintln!(
                    "enhanced_3d_static: kernel through its free function {:.1} ns (through dyn {:.1} ns); specialised assembly / direct kernel = {:.1}",
                    t_direct * 1e9,
                    t_kernel * 1e9,
                    t_fixed / t_direct
                );
            }
            println!(
                "| {name} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {copies:.1e} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {diff:.1e} | {:.1} | {:.1} |",
                t_kernel * 1e9,
                t_fixed * 1e9,
                t_fixed / t_kernel,
                t_base * 1e9,
                t_base / t_kernel,
                t_generic * 1e9,
                t_generic / t_kernel,
                t_generic / t_fixed,
                t_kernel_r * 1e9,
                t_fixed_r * 1e9,
                t_generic_r * 1e9,
                t_dd * 1e9,
                t_dd / t_fixed,
            );
        }
    }
    Ok(())
}
