//! Point-kernel benchmarks: ns per quadrature point for every emitted variant (stress, and
//! stress + tangent; inertia for dynamic variants), on 10^3 points (in cache) and 10^6 points
//! (streamed from memory), with two baselines for the enhanced 3D static kernel in the same
//! run: the CAS's tree-walking `eval_f64` of the same expressions, and a hand-written closed
//! form of docs/THEORY.md (Eq. 13) as the practical limit.
//!
//! Run: `cargo bench --features bench --bench kernels` (figures in `docs/BENCHMARKS.md`).
//! Outputs go to one reused buffer per point, black-boxed after every point (so every output
//! is computed and stored, none is dead code), so 10^6 points measure the cost of streaming
//! the jets, not of writing 10^6 tangents.

use criterion::{black_box, criterion_group, BenchmarkId, Criterion, Throughput};
use enbeam::generated::kernels::enhanced_3d_static as ek;
use enbeam::generated::KERNELS;
use enbeam::kernel::SectionConstants;
use enbeam_codegen::beam::{Fields, Theory};
use enbeam_codegen::source::{derive, jet_symbol, KernelSource, Variant};
use enbeam_derive::cas::eval::{eval_f64, SplitMix64};
use enbeam_derive::cas::Symbol;
use std::time::Duration;

const SECTION: SectionConstants = SectionConstants {
    e: 2.1,
    g: 0.8,
    a: 1.3,
    iy: 0.11,
    iz: 0.13,
    rho: 0.9,
};

fn points(n: usize, dim: usize, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix64(seed);
    (0..n * dim).map(|_| 0.6 * rng.next_f64() - 0.3).collect()
}

/// The enhanced 3D static stresses and tangent (Eq. 13, general principal section), written
/// by hand with the obvious sharing; the tangent on the kernel's row-major pattern.
#[inline]
fn closed_form(q: &[f64; 8], c: &SectionConstants, n: &mut [f64; 8], t: &mut [f64; 21]) {
    let (u1, u2, v2, w2, g1) = (q[0], q[1], q[3], q[5], q[7]);
    let r = 1.0 / (1.0 + u1);
    let r2 = r * r;
    let eiz = c.e * c.iz;
    let eiy = c.e * c.iy;
    let emg = c.e - c.g;
    let gj = c.g * (c.iy + c.iz);
    let kw = gj + emg * c.iz; // G (Iy + Iz) + (E - G) Iz
    let ky = emg * c.iy; // (E - G) Iy
    let ed = c.e * (c.iz - c.iy);
    let nv2 = eiz * v2 * r2; // E Iz v2 / p^2
    let nw2 = eiy * w2 * r2; // E Iy w2 / p^2
    let sz = nv2 * r; // E Iz v2 / p^3
    let sy = nw2 * r; // E Iy w2 / p^3
    let gr2 = g1 * r2;
    let kyg = ky * gr2; // (E - G) Iy g1 / p^2
    let kwg = kw * gr2; // K g1 / p^2
    let a1 = sz * u2;
    let b1 = kyg * w2;
    let a2 = sy * u2;
    let b2 = kwg * v2;
    let ng0 = ed * v2 * w2 * r2;
    n[0] = c.e * c.a * u1 - (sz * v2 + sy * w2);
    n[1] = 0.0;
    n[2] = -(a1 + b1);
    n[3] = nv2;
    n[4] = b2 - a2;
    n[5] = nw2;
    n[6] = ng0;
    n[7] = gj * g1;
    let eizr3 = eiz * r2 * r;
    let eiyr3 = eiy * r2 * r;
    let m2r = -2.0 * r;
    t[0] = c.e * c.a + 3.0 * (sz * v2 + sy * w2) * r; // dN_u1/du1
    t[1] = -2.0 * sz; // dN_u1/dv2 = -2 E Iz v2 / p^3
    t[2] = -2.0 * sy; // dN_u1/dw2
    t[3] = (3.0 * a1 + 2.0 * b1) * r; // dN_v1/du1
    t[4] = -sz; // dN_v1/du2
    t[5] = -eizr3 * u2; // dN_v1/dv2
    t[6] = -kyg; // dN_v1/dw2
    t[7] = -ky * w2 * r2; // dN_v1/dg1
    t[8] = t[1]; // dN_v2/du1
    t[9] = eiz * r2; // dN_v2/dv2
    t[10] = (3.0 * a2 - 2.0 * b2) * r; // dN_w1/du1
    t[11] = -sy; // dN_w1/du2
    t[12] = kwg; // dN_w1/dv2
    t[13] = -eiyr3 * u2; // dN_w1/dw2
    t[14] = kw * v2 * r2; // dN_w1/dg1
    t[15] = t[2]; // dN_w2/du1
    t[16] = eiy * r2; // dN_w2/dw2
    t[17] = m2r * ng0; // dN_g0/du1
    t[18] = ed * w2 * r2; // dN_g0/dv2
    t[19] = ed * v2 * r2; // dN_g0/dw2
    t[20] = gj; // dN_g1/dg1
}

fn check_closed_form() {
    let pts = points(100, 8, 7);
    for q in pts.chunks_exact(8) {
        let q: &[f64; 8] = q.try_into().expect("8 jets");
        let (mut n1, mut t1, mut n2, mut t2) = ([0.0; 8], [0.0; 21], [0.0; 8], [0.0; 21]);
        ek::stress_tangent(q, &SECTION, &mut n1, &mut t1);
        closed_form(q, &SECTION, &mut n2, &mut t2);
        for (i, (a, b)) in n1.iter().chain(&t1).zip(n2.iter().chain(&t2)).enumerate() {
            assert!(
                (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
                "closed form disagrees with the generated kernel at output {i} (n 0-7, t 8-28): {a} vs {b}"
            );
        }
    }
}

fn bench_variants(c: &mut Criterion) {
    check_closed_form();
    for &(npts, label) in &[(1_000usize, "1e3"), (1_000_000usize, "1e6")] {
        let mut group = c.benchmark_group(format!("kernels/{label}"));
        group
            .sample_size(10)
            .warm_up_time(Duration::from_millis(300))
            .measurement_time(Duration::from_secs(if npts > 1000 { 3 } else { 1 }))
            .throughput(Throughput::Elements(npts as u64));
        for k in KERNELS {
            let info = k.info();
            let nj = info.jets.len();
            // The exact 3D kernels are thousands of operations: in-cache figures only.
            if npts > 1000 && info.theory == "exact" && info.fields == "3d" {
                continue;
            }
            let pts = points(npts, nj, 1);
            let nt = info.tangent_pattern.len();
            group.bench_function(BenchmarkId::new("stress", info.name), |b| {
                let mut n = vec![0.0; nj];
                b.iter(|| {
                    let mut acc = 0.0;
                    for q in pts.chunks_exact(nj) {
                        k.stress(q, &SECTION, &mut n);
                        acc += n[0];
                        black_box(&mut n);
                        black_box(&mut n);
                    }
                    black_box(acc)
                })
            });
            group.bench_function(BenchmarkId::new("stress_tangent", info.name), |b| {
                let (mut n, mut t) = (vec![0.0; nj], vec![0.0; nt]);
                b.iter(|| {
                    let mut acc = 0.0;
                    for q in pts.chunks_exact(nj) {
                        k.stress_tangent(q, &SECTION, &mut n, &mut t);
                        acc += n[0] + t[0];
                        black_box((&mut n, &mut t));
                    }
                    black_box(acc)
                })
            });
            if info.dynamic && npts == 1000 {
                let ni = info.inertia_jets.len();
                let (qd, qv, qa) = (
                    points(npts, ni, 2),
                    points(npts, ni, 3),
                    points(npts, ni, 4),
                );
                group.bench_function(BenchmarkId::new("inertia", info.name), |b| {
                    let mut f = vec![0.0; ni];
                    let mut m = vec![0.0; info.mass_pattern.len()];
                    let mut g = vec![0.0; info.gyro_pattern.len()];
                    let mut s = vec![0.0; info.inertia_stiffness_pattern.len()];
                    b.iter(|| {
                        let mut acc = 0.0;
                        for i in 0..npts {
                            let r = i * ni..(i + 1) * ni;
                            k.inertia(
                                &qd[r.clone()],
                                &qv[r.clone()],
                                &qa[r],
                                &SECTION,
                                &mut f,
                                &mut m,
                                &mut g,
                                &mut s,
                            );
                            acc += f[0];
                            black_box((&mut f, &mut m, &mut g, &mut s));
                        }
                        black_box(acc)
                    })
                });
            }
        }
        // Baselines for enhanced_3d_static: the direct (non-virtual) generated function and
        // the hand-written closed form.
        let pts = points(npts, 8, 1);
        group.bench_function(
            BenchmarkId::new("stress_tangent_direct", "enhanced_3d_static"),
            |b| {
                let (mut n, mut t) = ([0.0; 8], [0.0; 21]);
                b.iter(|| {
                    let mut acc = 0.0;
                    for q in pts.chunks_exact(8) {
                        ek::stress_tangent(q.try_into().expect("8"), &SECTION, &mut n, &mut t);
                        acc += n[0] + t[0];
                        black_box((&mut n, &mut t));
                    }
                    black_box(acc)
                })
            },
        );
        group.bench_function(
            BenchmarkId::new("stress_direct", "enhanced_3d_static"),
            |b| {
                let mut n = [0.0; 8];
                b.iter(|| {
                    let mut acc = 0.0;
                    for q in pts.chunks_exact(8) {
                        ek::stress(q.try_into().expect("8"), &SECTION, &mut n);
                        acc += n[0];
                        black_box(&mut n);
                        black_box(&mut n);
                    }
                    black_box(acc)
                })
            },
        );
        group.bench_function(
            BenchmarkId::new("stress_tangent_closed_form", "enhanced_3d_static"),
            |b| {
                let (mut n, mut t) = ([0.0; 8], [0.0; 21]);
                b.iter(|| {
                    let mut acc = 0.0;
                    for q in pts.chunks_exact(8) {
                        closed_form(q.try_into().expect("8"), &SECTION, &mut n, &mut t);
                        acc += n[0] + t[0];
                        black_box((&mut n, &mut t));
                    }
                    black_box(acc)
                })
            },
        );
        group.finish();
    }
}

fn bench_cas_eval(c: &mut Criterion) {
    let v = Variant {
        theory: Theory::Enhanced,
        fields: Fields::Spatial,
        dynamic: false,
    };
    let src = KernelSource::new(v, &derive(v.theory, v.fields).expect("derive")).expect("source");
    let npts = 1_000;
    let pts = points(npts, 8, 1);
    let syms: Vec<Symbol> = src.jets.iter().map(|n| jet_symbol(n)).collect();
    let consts: Vec<(Symbol, f64)> = [
        ("E", SECTION.e),
        ("G", SECTION.g),
        ("A", SECTION.a),
        ("Iy", SECTION.iy),
        ("Iz", SECTION.iz),
    ]
    .iter()
    .map(|(s, x)| (Symbol::new(s), *x))
    .collect();
    let mut group = c.benchmark_group("kernels/1e3");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
        .throughput(Throughput::Elements(npts as u64));
    let mut run = |name: &str, exprs: Vec<enbeam_derive::cas::Expr>| {
        group.bench_function(BenchmarkId::new(name, "enhanced_3d_static"), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for q in pts.chunks_exact(8) {
                    let env = |s: Symbol| {
                        if let Some(k) = syms.iter().position(|x| *x == s) {
                            return Some(if k == 0 { 1.0 + q[0] } else { q[k] });
                        }
                        consts.iter().find(|c| c.0 == s).map(|c| c.1)
                    };
                    for &e in &exprs {
                        acc += eval_f64(e, &env).expect("eval");
                    }
                }
                black_box(acc)
            })
        });
    };
    run("stress_cas_eval", src.stress.clone());
    let mut all = src.stress.clone();
    all.extend(&src.tangent.exprs);
    run("stress_tangent_cas_eval", all);
    group.finish();
}

/// Minimum over repeated batches, in ns per point: robust to other load on a shared machine
/// (`ENBEAM_BENCH_MIN=1 cargo bench --features bench --bench kernels` prints this table and exits).
fn min_ns(npts: usize, reps: usize, mut batch: impl FnMut() -> f64) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t = std::time::Instant::now();
        black_box(batch());
        best = best.min(t.elapsed().as_secs_f64());
    }
    best * 1e9 / npts as f64
}

fn min_table() {
    check_closed_form();
    println!("| variant | function | 1e3 pts ns/pt | 1e6 pts ns/pt |");
    println!("|---|---|---|---|");
    let sizes = [(1_000usize, 3000usize), (1_000_000usize, 7usize)];
    let row = |label: &str, f: &dyn Fn(&[f64]) -> f64, dim: usize, skip_big: bool| {
        let mut cells = Vec::new();
        for &(npts, reps) in &sizes {
            if skip_big && npts > 1000 {
                cells.push("-".to_string());
                continue;
            }
            let pts = points(npts, dim, 1);
            cells.push(format!("{:.2}", min_ns(npts, reps, || f(&pts))));
        }
        println!("| {label} | {} | {} |", cells[0], cells[1]);
    };
    row(
        "enhanced_3d_static | stress_tangent (direct fn)",
        &|pts| {
            let (mut n, mut t) = ([0.0; 8], [0.0; 21]);
            let mut acc = 0.0;
            for q in pts.chunks_exact(8) {
                ek::stress_tangent(q.try_into().expect("8"), &SECTION, &mut n, &mut t);
                acc += n[0] + t[0];
                black_box((&mut n, &mut t));
            }
            acc
        },
        8,
        false,
    );
    row(
        "enhanced_3d_static | stress_tangent_block (direct fn, section block once)",
        &|pts| {
            let (mut n, mut t) = ([0.0; 8], [0.0; 21]);
            let b = black_box(ek::section_block(&SECTION));
            let mut acc = 0.0;
            for q in pts.chunks_exact(8) {
                ek::stress_tangent_block(q.try_into().expect("8"), &b, &mut n, &mut t);
                acc += n[0] + t[0];
                black_box((&mut n, &mut t));
            }
            acc
        },
        8,
        false,
    );
    row(
        "closed form (hand-written) | stress_tangent",
        &|pts| {
            let (mut n, mut t) = ([0.0; 8], [0.0; 21]);
            let mut acc = 0.0;
            for q in pts.chunks_exact(8) {
                closed_form(q.try_into().expect("8"), &SECTION, &mut n, &mut t);
                acc += n[0] + t[0];
                black_box((&mut n, &mut t));
            }
            acc
        },
        8,
        false,
    );
    row(
        "enhanced_3d_static | stress (direct fn)",
        &|pts| {
            let mut n = [0.0; 8];
            let mut acc = 0.0;
            for q in pts.chunks_exact(8) {
                ek::stress(q.try_into().expect("8"), &SECTION, &mut n);
                acc += n[0];
            }
            acc
        },
        8,
        false,
    );
    {
        // The CAS's tree-walking evaluation of the same expressions (100 points).
        let v = Variant {
            theory: Theory::Enhanced,
            fields: Fields::Spatial,
            dynamic: false,
        };
        let src =
            KernelSource::new(v, &derive(v.theory, v.fields).expect("derive")).expect("source");
        let syms: Vec<Symbol> = src.jets.iter().map(|n| jet_symbol(n)).collect();
        let consts: Vec<(Symbol, f64)> = [
            ("E", SECTION.e),
            ("G", SECTION.g),
            ("A", SECTION.a),
            ("Iy", SECTION.iy),
            ("Iz", SECTION.iz),
        ]
        .iter()
        .map(|(s, x)| (Symbol::new(s), *x))
        .collect();
        let pts = points(100, 8, 1);
        for (label, exprs) in [
            ("stress", src.stress.clone()),
            (
                "stress_tangent",
                src.stress
                    .iter()
                    .chain(&src.tangent.exprs)
                    .copied()
                    .collect::<Vec<_>>(),
            ),
        ] {
            let ns = min_ns(100, 5, || {
                let mut acc = 0.0;
                for q in pts.chunks_exact(8) {
                    let env = |s: Symbol| {
                        if let Some(k) = syms.iter().position(|x| *x == s) {
                            return Some(if k == 0 { 1.0 + q[0] } else { q[k] });
                        }
                        consts.iter().find(|c| c.0 == s).map(|c| c.1)
                    };
                    for &e in &exprs {
                        acc += eval_f64(e, &env).expect("eval");
                    }
                }
                acc
            });
            println!("| CAS eval_f64 (enhanced_3d_static) | {label} | {ns:.0} | - |");
        }
    }
    for k in KERNELS {
        let info = k.info();
        let nj = info.jets.len();
        let nt = info.tangent_pattern.len();
        let big = info.theory == "exact" && info.fields == "3d";
        row(
            &format!("{} | stress (dyn)", info.name),
            &|pts| {
                let mut n = vec![0.0; nj];
                let mut acc = 0.0;
                for q in pts.chunks_exact(nj) {
                    k.stress(q, &SECTION, &mut n);
                    acc += n[0];
                    black_box(&mut n);
                }
                acc
            },
            nj,
            big,
        );
        row(
            &format!("{} | stress_tangent (dyn)", info.name),
            &|pts| {
                let (mut n, mut t) = (vec![0.0; nj], vec![0.0; nt]);
                let mut acc = 0.0;
                for q in pts.chunks_exact(nj) {
                    k.stress_tangent(q, &SECTION, &mut n, &mut t);
                    acc += n[0] + t[0];
                    black_box((&mut n, &mut t));
                }
                acc
            },
            nj,
            big,
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default();
    targets = bench_variants, bench_cas_eval
}
fn main() {
    if std::env::var_os("ENBEAM_BENCH_MIN").is_some() {
        min_table();
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
