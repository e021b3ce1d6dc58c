//! Properties of the finite-element bases (`numerics/basis.rs`) checked at many points:
//! reproduction of constants and linears (partition of unity), continuity across knots and
//! at the ends, and derivatives against central finite differences.
// Index loops over matrix rows and columns read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use enbeam::basis::{BasisKind, LocalBasis, Space};
use enbeam::mesh::Mesh;

const KINDS: [BasisKind; 6] = [
    BasisKind::Hermite,
    BasisKind::BSpline { degree: 2 },
    BasisKind::BSpline { degree: 3 },
    BasisKind::BSpline { degree: 4 },
    BasisKind::BSpline { degree: 5 },
    BasisKind::BSpline { degree: 8 },
];

/// A graded mesh (ratio 5) so that the elements differ in length: a bug that uses a wrong
/// element length or knot span shows up.
fn mesh() -> Mesh {
    Mesh::graded(1.7, 9, 5.0).unwrap()
}

/// Deterministic pseudo-random coefficients in [-1, 1].
fn coeffs(n: usize, seed: u64) -> Vec<f64> {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

/// Value, first and second derivative of the global function with coefficients `c` at `s`,
/// evaluated with the local basis of element `e`.
fn eval(sp: &Space, c: &[f64], e: usize, s: f64) -> [f64; 3] {
    let mut lb = LocalBasis::default();
    sp.eval(e, s, &mut lb);
    let f = sp.first(e);
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        *o = (0..sp.local()).map(|a| c[f + a] * lb.d(k)[a]).sum();
    }
    out
}

/// Sample points: 41 per element including both ends.
fn samples(m: &Mesh) -> Vec<(usize, f64)> {
    let mut out = vec![];
    for e in 0..m.elements() {
        for i in 0..=40 {
            let t = i as f64 / 40.0;
            out.push((e, (1.0 - t) * m.nodes[e] + t * m.nodes[e + 1]));
        }
    }
    out
}

/// Coefficients that represent `a + b s` exactly: Hermite nodal values and slopes; B-splines
/// the Greville abscissae (Marsden's identity `s = sum_i t*_i N_i(s)`,
/// `t*_i = (t_{i+1} + ... + t_{i+p}) / p` on the open knot vector).
fn linear_coeffs(sp: &Space, a: f64, b: f64) -> Vec<f64> {
    let nodes = &sp.nodes;
    match sp.kind {
        BasisKind::Hermite => {
            let mut c = vec![0.0; sp.n_basis()];
            for (i, x) in nodes.iter().enumerate() {
                c[2 * i] = a + b * x;
                c[2 * i + 1] = b;
            }
            c
        }
        BasisKind::BSpline { degree: p } => {
            let ne = nodes.len() - 1;
            let mut knots = vec![nodes[0]; p];
            knots.extend_from_slice(nodes);
            knots.extend(std::iter::repeat_n(nodes[ne], p));
            (0..sp.n_basis())
                .map(|i| {
                    let g: f64 = knots[i + 1..=i + p].iter().sum::<f64>() / p as f64;
                    a + b * g
                })
                .collect()
        }
    }
}

#[test]
fn partition_of_unity_and_linear_reproduction() {
    // Reproducing a constant and a linear is exact in exact arithmetic; the evaluation is
    // a sum of p + 1 <= 9 terms of size O(1) (Cox-de Boor is a convex combination), so the
    // round-off is a few eps: 1e-13 absolute (values) and 1e-11 (first derivatives, which
    // carry the factor 1 / h ~ 20 and the cancellation of terms of size p / h).
    let m = mesh();
    for kind in KINDS {
        let sp = Space::new(kind, &m);
        let mut lb = LocalBasis::default();
        let (mut e_pu, mut e_lin) = (0.0f64, 0.0f64);
        for (e, s) in samples(&m) {
            sp.eval(e, s, &mut lb);
            // the value functions of a constant: all B-splines; Hermite's nodal-value ones
            // (local 0 and 2) sum to 1 and the slope functions (1, 3) carry coefficient 0
            let sum: f64 = match kind {
                BasisKind::Hermite => lb.d0[0] + lb.d0[2],
                _ => lb.d0.iter().sum(),
            };
            e_pu = e_pu.max((sum - 1.0).abs());
            // derivatives of a constant vanish
            let (d1, d2): (f64, f64) = match kind {
                BasisKind::Hermite => (lb.d1[0] + lb.d1[2], lb.d2[0] + lb.d2[2]),
                _ => (lb.d1.iter().sum(), lb.d2.iter().sum()),
            };
            assert!(d1.abs() < 1e-11, "{kind:?} s = {s}: sum phi' = {d1}");
            assert!(d2.abs() < 1e-8, "{kind:?} s = {s}: sum phi'' = {d2}"); // 1/h^2 ~ 400
            if kind != BasisKind::Hermite {
                assert!(
                    lb.d0.iter().all(|&x| x >= -1e-15),
                    "{kind:?} negative B-spline"
                );
            }
            // a + b s with its derivatives b and 0
            let c = linear_coeffs(&sp, 0.3, -1.9);
            let f = eval(&sp, &c, e, s);
            e_lin = e_lin.max((f[0] - (0.3 - 1.9 * s)).abs());
            assert!((f[1] + 1.9).abs() < 1e-11, "{kind:?} s = {s}: {}", f[1]);
            assert!(f[2].abs() < 1e-8, "{kind:?} s = {s}: {}", f[2]);
        }
        eprintln!("{kind:?}: partition of unity {e_pu:e}, linear reproduction {e_lin:e}");
        assert!(e_pu < 1e-13, "{kind:?}: partition of unity off by {e_pu:e}");
        assert!(
            e_lin < 1e-13,
            "{kind:?}: linear reproduction off by {e_lin:e}"
        );
    }
}

#[test]
fn hermite_reproduces_cubics_and_its_dofs_are_nodal_values_and_slopes() {
    // A cubic lies in the Hermite space with nodal values f(x_i) and slopes f'(x_i): the
    // evaluation is exact to round-off (1e-12 on values of size ~5; 1e-10 on f'' ~ 1/h^2
    // amplified terms).
    let m = mesh();
    let sp = Space::new(BasisKind::Hermite, &m);
    let f = |s: f64| {
        [
            1.0 - 2.0 * s + 0.5 * s * s + 0.7 * s.powi(3),
            -2.0 + s + 2.1 * s * s,
            1.0 + 4.2 * s,
        ]
    };
    let mut c = vec![0.0; sp.n_basis()];
    for (i, &x) in m.nodes.iter().enumerate() {
        c[2 * i] = f(x)[0];
        c[2 * i + 1] = f(x)[1];
    }
    for (e, s) in samples(&m) {
        let g = eval(&sp, &c, e, s);
        let r = f(s);
        assert!((g[0] - r[0]).abs() < 1e-12, "s = {s}: {} vs {}", g[0], r[0]);
        assert!((g[1] - r[1]).abs() < 1e-11, "s = {s}: {} vs {}", g[1], r[1]);
        assert!((g[2] - r[2]).abs() < 1e-10, "s = {s}: {} vs {}", g[2], r[2]);
    }
}

#[test]
fn continuity_at_knots_and_end_values() {
    // Hermite cubics and B-splines of degree p >= 2 are C1 (B-splines C^(p-1)): the value
    // and first derivative of a random function evaluated from the two elements sharing a
    // node agree to round-off (1e-12 relative to the coefficient size, derivatives scaled by
    // the element length). Second derivatives are continuous for p >= 3 and must jump for
    // Hermite and p = 2 (the check that the comparison can see a discontinuity).
    let m = mesh();
    for kind in KINDS {
        let sp = Space::new(kind, &m);
        let c = coeffs(sp.n_basis(), 7);
        let mut max_jump2 = 0.0f64;
        for k in 1..m.elements() {
            let s = m.nodes[k];
            let h = (m.nodes[k + 1] - m.nodes[k]).min(m.nodes[k] - m.nodes[k - 1]);
            let l = eval(&sp, &c, k - 1, s);
            let r = eval(&sp, &c, k, s);
            assert!((l[0] - r[0]).abs() < 1e-12, "{kind:?} value jump at {s}");
            assert!(
                (l[1] - r[1]).abs() * h < 1e-12,
                "{kind:?} slope jump at {s}: {} vs {}",
                l[1],
                r[1]
            );
            let j2 = (l[2] - r[2]).abs() * h * h / (1.0 + l[2].abs() * h * h);
            max_jump2 = max_jump2.max(j2);
            if kind.degree() >= 3 && kind != BasisKind::Hermite {
                assert!(j2 < 1e-11, "{kind:?} curvature jump at {s}: {j2:e}");
            }
        }
        eprintln!("{kind:?}: largest scaled curvature jump at a knot {max_jump2:e}");
        if kind == BasisKind::Hermite || kind.degree() == 2 {
            assert!(
                max_jump2 > 1e-3,
                "{kind:?}: no curvature jump seen ({max_jump2:e})"
            );
        }
        // ends: the open knot vector interpolates the end coefficients, Hermite's first and
        // last value dofs are the end values (exact up to round-off, 1e-14)
        let n = sp.n_basis();
        let last = m.elements() - 1;
        let (i0, i1) = match kind {
            BasisKind::Hermite => (0, n - 2),
            _ => (0, n - 1),
        };
        let a = eval(&sp, &c, 0, m.nodes[0]);
        let b = eval(&sp, &c, last, m.nodes[last + 1]);
        assert!((a[0] - c[i0]).abs() < 1e-14, "{kind:?} start value");
        assert!((b[0] - c[i1]).abs() < 1e-14, "{kind:?} end value");
        // end slopes: Hermite slope dof; B-spline p (c1 - c0) / (t_{p+1} - t_1) = p (c1 - c0) / h0
        let (h0, h1) = (m.nodes[1] - m.nodes[0], m.nodes[last + 1] - m.nodes[last]);
        let (s0, s1) = match kind {
            BasisKind::Hermite => (c[1], c[n - 1]),
            BasisKind::BSpline { degree: p } => (
                p as f64 * (c[1] - c[0]) / h0,
                p as f64 * (c[n - 1] - c[n - 2]) / h1,
            ),
        };
        assert!(
            (a[1] - s0).abs() < 1e-11 * (1.0 + s0.abs()),
            "{kind:?} start slope"
        );
        assert!(
            (b[1] - s1).abs() < 1e-11 * (1.0 + s1.abs()),
            "{kind:?} end slope"
        );
        // element_of picks an element that contains s (ends and nodes included)
        for (e, s) in samples(&m) {
            let k = sp.element_of(s);
            assert!(
                m.nodes[k] <= s && s <= m.nodes[k + 1],
                "{kind:?} element_of({s}) = {k}, in {e}"
            );
        }
    }
}

#[test]
fn derivatives_match_central_differences() {
    // Central differences with step d = 1e-4 h inside one element: truncation error
    // d^2 / 6 |f'''| with |f'''| <= ~ 1e3 / h^3 for coefficients of size 1 and degree-8
    // splines on h >= 0.06 (|f'''| h^3 ~ p^3), i.e. ~ 2e-6 relative to f' ~ p / h; round-off
    // eps / d ~ 1e-11 / h. Tolerance 1e-6 (relative to the derivative scale p / h, resp.
    // p^2 / h^2; measured 1.3e-12 (p = 2) to 6.3e-8 (p = 8)). A wrong factor (a missing 1/h, a p instead of p - 1) is off by O(1).
    let m = mesh();
    for kind in KINDS {
        let sp = Space::new(kind, &m);
        let p = kind.degree() as f64;
        let c = coeffs(sp.n_basis(), 11);
        let mut worst = 0.0f64;
        for (e, s) in samples(&m) {
            let (a, b) = (m.nodes[e], m.nodes[e + 1]);
            let h = b - a;
            let d = 1e-4 * h;
            if s - d < a || s + d > b {
                continue;
            }
            let f = eval(&sp, &c, e, s);
            let fp = eval(&sp, &c, e, s + d);
            let fm = eval(&sp, &c, e, s - d);
            let e1 = ((fp[0] - fm[0]) / (2.0 * d) - f[1]).abs() / (p / h);
            let e2 = ((fp[1] - fm[1]) / (2.0 * d) - f[2]).abs() / (p * p / (h * h));
            worst = worst.max(e1).max(e2);
        }
        eprintln!("{kind:?}: finite differences (scaled) {worst:e}");
        assert!(
            worst < 1e-6,
            "{kind:?}: finite differences off by {worst:e}"
        );
    }
}
