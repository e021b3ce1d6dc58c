//! Criterion benches: residual + tangent assembly and one Newton iteration (assembly plus
//! equilibrated LU, block-tridiagonal for these meshes, and solve) against the number of
//! elements (planar enhanced, Hermite), and the linear solve alone, block-tridiagonal LU
//! against the banded LU and faer's sparse LU (3D). `cargo bench --features bench --bench solver`;
//! `examples/scaling.rs` runs the same to 10^6 elements and prints the log-log slope;
//! `examples/linear_solve.rs` prints the block / banded / sparse table of docs/BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use enbeam::assembly::{force_banded_lu, Discretization, SparseSystem};
use enbeam::problem::find_kernel;
use enbeam::{Analysis, End, FieldsChoice, Problem, Section, Theory};

fn problem(n: usize) -> Problem {
    Problem::new(1.0, Section::circle(2.1e11, 8.1e10, 7850.0, 0.01))
        .elements(n)
        .theory(Theory::Enhanced)
        .clamp(End::Start)
        .tip_force([0.0, -200.0, 0.0])
        .analysis(Analysis::Static {
            steps: 1,
            tolerance: 1e-8,
            max_iterations: 30,
        })
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("assembly");
    g.sample_size(10);
    for n in [10usize, 100, 1_000, 10_000, 100_000] {
        let p = problem(n);
        let d = Discretization::new(&p, find_kernel(&p.variant_name().unwrap()).unwrap()).unwrap();
        let q = vec![1e-3; d.ndof];
        let mut r = vec![0.0; d.ndof];
        let mut vals = vec![0.0; d.nnz()];
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| d.assemble(&q, &mut r, Some(&mut vals), 1.0).unwrap())
        });
    }
    g.finish();
    let mut g = c.benchmark_group("newton_iteration");
    g.sample_size(10);
    for n in [10usize, 100, 1_000, 10_000, 100_000] {
        let p = problem(n);
        let d = Discretization::new(&p, find_kernel(&p.variant_name().unwrap()).unwrap()).unwrap();
        let q = vec![1e-3; d.ndof];
        let mut r = vec![0.0; d.ndof];
        let mut sys = SparseSystem::new(&d).unwrap();
        let mut rhs = vec![1.0; d.nfree()];
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                sys.clear();
                d.assemble(&q, &mut r, Some(&mut sys.vals), 1.0).unwrap();
                rhs.iter_mut().for_each(|x| *x = 1.0);
                sys.solve(&mut rhs).unwrap();
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("linear_solve_3d");
    g.sample_size(10);
    for n in [20usize, 10_000] {
        let p = problem(n)
            .fields(FieldsChoice::ThreeD)
            .tip_moment([50.0, 0.0, 0.0]);
        let d = Discretization::new(&p, find_kernel(&p.variant_name().unwrap()).unwrap()).unwrap();
        let q = vec![1e-3; d.ndof];
        let mut r = vec![0.0; d.ndof];
        let banded = {
            let old = force_banded_lu(true);
            let s = SparseSystem::new(&d).unwrap();
            force_banded_lu(old);
            s
        };
        for (name, mut sys) in [
            ("block", SparseSystem::new(&d).unwrap()),
            ("banded", banded),
            ("sparse", SparseSystem::with_sparse_lu(&d).unwrap()),
        ] {
            d.assemble(&q, &mut r, Some(&mut sys.vals), 1.0).unwrap();
            let mut rhs = vec![1.0; d.nfree()];
            sys.solve(&mut rhs).unwrap(); // the sparse path's symbolic LU, once
            g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| {
                    rhs.iter_mut().for_each(|x| *x = 1.0);
                    sys.solve(&mut rhs).unwrap();
                })
            });
        }
    }
    g.finish();
    let mut g = c.benchmark_group("full_solve");
    g.sample_size(10);
    for n in [10usize, 100, 1_000, 10_000] {
        let p = problem(n);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| p.solve().unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
