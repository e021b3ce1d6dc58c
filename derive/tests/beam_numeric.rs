//! An independent numeric check of the derivation: the exact strain energy density W is
//! evaluated in f64 straight from the definitions (Euler angles with trigonometry, Eq. 2-5;
//! the displacement field of Eq. 10 on a local Taylor patch of the jets; the symmetric
//! gradient of Eq. 11 by finite differences in s, y, z), and its central differences in
//! each jet are compared with the CAS stresses: the Exact theory at random states, the
//! Enhanced theory at zero orientation.

#![allow(clippy::needless_range_loop)] // index loops over 3x3 matrices and parallel arrays read like the math

mod beam_common;
use beam_common::*;
use enbeam_derive::beam::{weak_form, Fields, Theory};

type M3 = [[f64; 3]; 3];

fn mm(a: &M3, b: &M3) -> M3 {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// R = R1(gamma) R2(beta) R3(alpha), alpha = atan2(v', 1 + u'), beta = -atan(w'/r).
fn frame(p: f64, v1: f64, w1: f64, g: f64) -> M3 {
    let a = v1.atan2(p);
    let b = -(w1 / (p * p + v1 * v1).sqrt()).atan();
    let (ca, sa, cb, sb, cg, sg) = (a.cos(), a.sin(), b.cos(), b.sin(), g.cos(), g.sin());
    let r3 = [[ca, sa, 0.0], [-sa, ca, 0.0], [0.0, 0.0, 1.0]];
    let r2 = [[cb, 0.0, -sb], [0.0, 1.0, 0.0], [sb, 0.0, cb]];
    let r1 = [[1.0, 0.0, 0.0], [0.0, cg, sg], [0.0, -sg, cg]];
    mm(&r1, &mm(&r2, &r3))
}

/// The jets in kernel order: u1, u2, v1, v2, w1, w2, g0, g1.
type Q = [f64; 8];

/// Displacement field (Eq. 10) at (s, y, z) of the local patch
/// u(s) = u1 s + u2 s^2/2, v, w likewise, gamma(s) = g0 + g1 s (about s = 0).
fn delta(q: &Q, s: f64, y: f64, z: f64) -> [f64; 3] {
    let d = [
        q[0] * s + q[1] * s * s / 2.0,
        q[2] * s + q[3] * s * s / 2.0,
        q[4] * s + q[5] * s * s / 2.0,
    ];
    let r = frame(
        1.0 + q[0] + q[1] * s,
        q[2] + q[3] * s,
        q[4] + q[5] * s,
        q[6] + q[7] * s,
    );
    // (R^T - I) [0, y, z]
    let off = [
        r[1][0] * y + r[2][0] * z,
        r[1][1] * y + r[2][1] * z - y,
        r[1][2] * y + r[2][2] * z - z,
    ];
    [d[0] + off[0], d[1] + off[1], d[2] + off[2]]
}

/// Fourth-order central difference of `f` at 0 with step `h`.
fn d4(f: impl Fn(f64) -> f64, h: f64) -> f64 {
    (-f(2.0 * h) + 8.0 * f(h) - 8.0 * f(-h) + f(-2.0 * h)) / (12.0 * h)
}

/// (eps_xx, eps_xy, eps_xz) at (y, z), full symmetric gradient (Eq. 11).
fn strains(q: &Q, y: f64, z: f64) -> [f64; 3] {
    let hs = 1e-3;
    let ds = |i: usize| d4(|s| delta(q, s, y, z)[i], hs);
    // Delta is affine in y and z, so the differences in y, z are exact up to rounding.
    let dy = delta(q, 0.0, y + 0.5, z)[0] - delta(q, 0.0, y - 0.5, z)[0];
    let dz = delta(q, 0.0, y, z + 0.5)[0] - delta(q, 0.0, y, z - 0.5)[0];
    [ds(0), (dy + ds(1)) / 2.0, (dz + ds(2)) / 2.0]
}

fn constant(name: &str) -> f64 {
    CONSTS.iter().find(|(n, _)| *n == name).unwrap().1
}

/// W = ∫_A (E eps_xx^2 + 4 G (eps_xy^2 + eps_xz^2)) / 2 dA with the moments A, Iz, Iy
/// (eps is linear in y, z: its coefficients from three points).
fn energy(q: &Q) -> f64 {
    let (e, g, a, iy, iz) = (
        constant("E"),
        constant("G"),
        constant("A"),
        constant("Iy"),
        constant("Iz"),
    );
    let e0 = strains(q, 0.0, 0.0);
    let ey = strains(q, 1.0, 0.0);
    let ez = strains(q, 0.0, 1.0);
    let mut w = 0.0;
    for c in 0..3 {
        let (c0, cy, cz) = (e0[c], ey[c] - e0[c], ez[c] - e0[c]);
        let k = if c == 0 { e } else { 4.0 * g };
        w += k * (a * c0 * c0 + iz * cy * cy + iy * cz * cz) / 2.0;
    }
    w
}

const NAMES: [&str; 8] = ["u1", "u2", "v1", "v2", "w1", "w2", "g0", "g1"];

fn check(theory: Theory, q: &Q) {
    let wf = weak_form(theory, Fields::Spatial).unwrap();
    let mut vals: Vec<(&str, f64)> = CONSTS.to_vec();
    vals.push(("p", 1.0 + q[0]));
    for (i, n) in NAMES.iter().enumerate().skip(1) {
        vals.push((n, q[i]));
    }
    for (i, (jet, n)) in wf.stresses.iter().enumerate() {
        let cas = eval_named(*n, &vals);
        let fd = d4(
            |h| {
                let mut qq = *q;
                qq[i] += h;
                energy(&qq)
            },
            1e-3,
        );
        // Error budget: both nested fourth-order differences with h = 1e-3 truncate at
        // ~h^4 = 1e-12 (times O(1) derivatives); rounding: 1e-16 / 1e-3 in the strains,
        // then / 1e-3 again in W's difference: ~1e-10 at worst. Observed: below 3e-11.
        // 1e-9 keeps a margin of 30 over that and is far below any missing or wrong term
        // (O(0.01) and up at these states).
        assert!(
            (cas - fd).abs() <= 1e-9 * (1.0 + cas.abs()),
            "{} N_{}: CAS {cas} vs finite differences {fd} at {q:?}",
            theory.name(),
            jet.name()
        );
    }
}

#[test]
fn exact_stresses_match_finite_differences_of_the_energy() {
    let mut rng = Rng::new(2024);
    for _ in 0..6 {
        let mut q = [0.0; 8];
        for (i, x) in q.iter_mut().enumerate() {
            *x = if i == 0 {
                rng.uniform(-0.3, 0.4)
            } else {
                rng.uniform(-0.5, 0.5)
            };
        }
        check(Theory::Exact, &q);
    }
}

#[test]
fn enhanced_stresses_match_finite_differences_at_zero_orientation() {
    let mut rng = Rng::new(77);
    for _ in 0..6 {
        let mut q = [0.0; 8];
        for (i, x) in q.iter_mut().enumerate() {
            *x = match i {
                2 | 4 | 6 => 0.0, // v1 = w1 = g0 = 0
                0 => rng.uniform(-0.3, 0.4),
                _ => rng.uniform(-0.5, 0.5),
            };
        }
        check(Theory::Enhanced, &q);
    }
}

#[test]
fn naive_stresses_do_not_match_the_energy_gradient() {
    // The terms (14) are exactly what the naive theory misses: at zero orientation with
    // g1 and v2 (or w2) non-zero its N_w1 (or N_v1) is off the gradient of the exact W.
    let q: Q = [0.1, 0.2, 0.0, 0.3, 0.0, -0.2, 0.0, 0.4];
    let wf = weak_form(Theory::Naive, Fields::Spatial).unwrap();
    let mut vals: Vec<(&str, f64)> = CONSTS.to_vec();
    vals.push(("p", 1.0 + q[0]));
    for (i, n) in NAMES.iter().enumerate().skip(1) {
        vals.push((n, q[i]));
    }
    let nw1 = eval_named(wf.stresses[4].1, &vals);
    let fd = d4(
        |h| {
            let mut qq = q;
            qq[4] += h;
            energy(&qq)
        },
        1e-3,
    );
    assert!((nw1 - fd).abs() > 1e-3, "naive N_w1 {nw1} vs gradient {fd}");
}
