//! Criterion bench of the CAS: build and differentiate a nested expression of more than
//! 10^5 DAG nodes.
//!
//! The store is hash-consed and thread-local, and `diff` is memoised in it: a second build
//! of the same expression in the same thread would cost one hash lookup per node and a
//! second `diff` one memo lookup. So every measured iteration runs on a *fresh thread*,
//! whose store starts empty (as it does for the real derivation): the iteration really
//! interns every node and differentiates every node. Only the work inside the thread is
//! timed (`iter_custom`); spawning the thread and freeing its store afterwards are not. A
//! second bench (`diff only`) builds the expression untimed in the fresh thread and times
//! `diff` alone.

use criterion::{criterion_group, criterion_main, Criterion};
use enbeam_derive::cas::{walk, Expr, Symbol};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Levels of the nested family (6 DAG nodes a level); `CAS_BENCH_LEVELS` overrides it.
const LEVELS: usize = 17_000;

fn levels() -> usize {
    std::env::var("CAS_BENCH_LEVELS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(LEVELS)
}

/// The nested family: `e_0 = x`, `e_k = y sin(e_{k-1}) + e_{k-1}^2 / (1 + z e_{k-1}) + k x`
/// (the `k x` keeps the levels distinct). Every level refers to the previous one three
/// times, so the tree is exponentially large while the DAG stays linear.
fn build(levels: usize) -> (Expr, Symbol) {
    let x = Symbol::new("x");
    let (xe, y, z) = (x.expr(), Expr::sym("y"), Expr::sym("z"));
    let mut e = xe;
    for k in 1..=levels {
        e = y * e.sin() + e.powi(2) / (Expr::one() + z * e) + Expr::int(k as i64) * xe;
    }
    (e, x)
}

/// On-CPU time of the calling thread (`CLOCK_THREAD_CPUTIME_ID`), if available. The
/// machine is shared (other builds run beside the bench), so wall time overstates the work
/// by the load factor; the thread's own CPU time does not.
fn thread_cpu() -> Option<Duration> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the call only writes it.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then(|| Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32))
}

/// A stopwatch of thread CPU time (wall time where CPU time is unavailable).
struct Watch {
    cpu: Option<Duration>,
    wall: Instant,
}

impl Watch {
    fn start() -> Watch {
        Watch {
            cpu: thread_cpu(),
            wall: Instant::now(),
        }
    }
    fn elapsed(&self) -> Duration {
        match (self.cpu, thread_cpu()) {
            (Some(a), Some(b)) => b - a,
            _ => self.wall.elapsed(),
        }
    }
    fn wall(&self) -> Duration {
        self.wall.elapsed()
    }
}

/// Time `f` on a fresh thread (empty store), returning the measured duration.
fn on_fresh_thread<F: FnOnce() -> Duration + Send + 'static>(f: F) -> Duration {
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(f)
        .expect("spawn bench thread")
        .join()
        .expect("bench thread panicked")
}

fn report_sizes() {
    let sizes = on_fresh_thread(|| {
        let t = Watch::start();
        let (e, x) = build(levels());
        let (tb, wb) = (t.elapsed(), t.wall());
        let d = e.diff(x);
        let (td, wd) = (t.elapsed() - tb, t.wall() - wb);
        eprintln!(
            "cas bench: one cold run: build {tb:?} CPU ({wb:?} wall), diff {td:?} CPU ({wd:?} wall)"
        );
        eprintln!(
            "cas bench: {} levels, expression {} DAG nodes, derivative {} DAG nodes, \
             both {} DAG nodes, store {} nodes",
            levels(),
            walk::dag_size(&[e]),
            walk::dag_size(&[d]),
            walk::dag_size(&[e, d]),
            enbeam_derive::cas::store::store_len()
        );
        Duration::ZERO
    });
    black_box(sizes);
}

fn bench(c: &mut Criterion) {
    report_sizes();
    let mut g = c.benchmark_group("cas");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(8));
    g.bench_function("build+diff nested 1e5-node DAG", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                total += on_fresh_thread(|| {
                    let t = Watch::start();
                    let (e, x) = build(levels());
                    black_box(e.diff(x));
                    t.elapsed()
                });
            }
            total
        })
    });
    g.bench_function("build nested 1e5-node DAG", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                total += on_fresh_thread(|| {
                    let t = Watch::start();
                    black_box(build(levels()));
                    t.elapsed()
                });
            }
            total
        })
    });
    g.bench_function("diff only nested 1e5-node DAG", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                total += on_fresh_thread(|| {
                    let (e, x) = build(levels());
                    let t = Watch::start();
                    black_box(e.diff(x));
                    t.elapsed()
                });
            }
            total
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
