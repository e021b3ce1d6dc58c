//! The block-tridiagonal LU's kernels alone: factorisation and solve per block row, for
//! `B = 8` (3D) and `B = 4` (planar), on a diagonally dominant random matrix in cache (21
//! block rows, the default scene) and out of it (10^4 block rows). The minimum over rounds
//! of the mean over a batch (the minimum is the figure least disturbed by other load).
//!
//! `cargo run --release --example block_lu_kernel -- [rounds] [only8]` (`only8`: the in-cache
//! `B = 8` case alone, for instruction counts under callgrind).
use std::time::Instant;

use enbeam::block_tridiagonal::BlockTridiagonalLu;

/// A reproducible pseudo-random number in [-1, 1) (xorshift64*).
fn rnd(state: &mut u64) -> f64 {
    *state ^= *state >> 12;
    *state ^= *state << 25;
    *state ^= *state >> 27;
    let v = state.wrapping_mul(0x2545_f491_4f6c_dd1d);
    (v >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// A diagonally dominant block-tridiagonal matrix's stored values.
fn matrix<const B: usize>(nb: usize) -> Vec<f64> {
    let mut lu = BlockTridiagonalLu::<B>::new(nb);
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let n = nb * B;
    for r in 0..n {
        for c in r.saturating_sub(2 * B - 1)..(r + 2 * B).min(n) {
            if lu.index(r, c).is_some() {
                let v = if r == c { 3.0 * B as f64 } else { rnd(&mut s) };
                lu.set(r, c, v);
            }
        }
    }
    lu.values_mut().to_vec()
}

fn run<const B: usize>(nb: usize, rounds: usize) {
    let vals = matrix::<B>(nb);
    let mut lu = BlockTridiagonalLu::<B>::new(nb);
    let mut b = vec![1.0; nb * B];
    let reps = (2_000_000 / (nb * B * B)).max(3);
    let (mut tf, mut ts) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..rounds {
        let t0 = Instant::now();
        for _ in 0..reps {
            lu.values_mut().copy_from_slice(&vals);
            lu.factor().expect("diagonally dominant");
        }
        tf = tf.min(t0.elapsed().as_secs_f64() / reps as f64);
        let t0 = Instant::now();
        for _ in 0..reps {
            lu.solve(&mut b);
        }
        ts = ts.min(t0.elapsed().as_secs_f64() / reps as f64);
    }
    // The copy of the values is part of the factor's figure (as the loader is in a solve).
    println!(
        "B = {B}, {nb:>6} block rows: factor {:6.1} ns, solve {:5.1} ns per block row",
        tf / nb as f64 * 1e9,
        ts / nb as f64 * 1e9
    );
}

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(15);
    // `only8`: the in-cache 3D case alone (for instruction counts).
    let only8 = std::env::args().nth(2).is_some_and(|a| a == "only8");
    run::<8>(21, rounds);
    if only8 {
        return;
    }
    run::<8>(10_000, rounds.min(5));
    run::<4>(21, rounds);
    run::<4>(10_000, rounds.min(5));
}
