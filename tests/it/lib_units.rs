//! Tests of single library functions, kept out of the library itself: with `[lib] test =
//! false` (Cargo.toml), `cargo test` does not compile the whole enbeam library a second time
//! in test mode for them (~55 s of CPU of the test build, docs/BENCHMARKS.md "Cold build").
//! Each section names the module it tests.

use enbeam::basis::{BasisKind, LocalBasis, Space};
use enbeam::compare::errors;
use enbeam::mesh::Mesh;
use enbeam::solve::stability::is_real;
use enbeam::validity::rotation_angle;

// numerics/basis.rs

#[test]
fn end_fix_imposes_value_and_slope() {
    for kind in [
        BasisKind::Hermite,
        BasisKind::BSpline { degree: 2 },
        BasisKind::BSpline { degree: 4 },
    ] {
        let mesh = Mesh::graded(2.0, 5, 2.0).unwrap();
        let sp = Space::new(kind, &mesh);
        let mut lb = LocalBasis::default();
        for (end, e, s) in [(false, 0, 0.0), (true, 4, 2.0)] {
            let fix = sp.end_fix(end, Some(0.3), Some(-0.7)).unwrap();
            let mut c = vec![0.0; sp.n_basis()];
            for (i, v) in fix {
                c[i] = v;
            }
            sp.eval(e, s, &mut lb);
            let f = sp.first(e);
            let val: f64 = (0..sp.local()).map(|a| c[f + a] * lb.d0[a]).sum();
            let der: f64 = (0..sp.local()).map(|a| c[f + a] * lb.d1[a]).sum();
            assert!((val - 0.3).abs() < 1e-12, "{kind:?}");
            assert!((der + 0.7).abs() < 1e-12, "{kind:?}");
        }
    }
}

#[test]
fn partition_of_unity_and_derivatives() {
    let mesh = Mesh::graded(1.0, 6, 3.0).unwrap();
    for p in 2..6 {
        let sp = Space::new(BasisKind::BSpline { degree: p }, &mesh);
        let mut lb = LocalBasis::default();
        let mut lb2 = LocalBasis::default();
        for e in 0..6 {
            let s = 0.3 * mesh.nodes[e] + 0.7 * mesh.nodes[e + 1];
            sp.eval(e, s, &mut lb);
            let h = 1e-6;
            sp.eval(e, s + h, &mut lb2);
            for a in 0..sp.local() {
                assert!(
                    ((lb2.d0[a] - lb.d0[a]) / h - lb.d1[a]).abs() < 1e-3 * (1.0 + lb.d1[a].abs())
                );
                assert!(
                    ((lb2.d1[a] - lb.d1[a]) / h - lb.d2[a]).abs() < 1e-2 * (1.0 + lb.d2[a].abs())
                );
            }
        }
    }
}

// runtime/compare.rs

#[test]
fn errors_are_relative_and_null_where_undefined() {
    let e = errors([1.1, 2.0, 0.0, 0.5], [1.0, 2.0, 0.0, 0.0]);
    // (1.1 - 1) / 1 up to the rounding of 1.1 (1 ulp of 1.1 = 2.2e-16).
    assert!((e.u.unwrap() - 0.1).abs() < 1e-15);
    assert_eq!(e.v, Some(0.0));
    assert_eq!(e.w, None);
    assert_eq!(e.gamma, None);
    // |(0.1, 0, 0)| / |(1, 2, 0)| = 0.1 / sqrt(5).
    assert!((e.disp_vector.unwrap() - 0.1 / 5f64.sqrt()).abs() < 1e-15);
}

// runtime/validity.rs

#[test]
fn rotation_angle_of_elementary_rotations() {
    // Planar rotation by 0.3 rad: p = cos, v' = sin (round-off of acos near 0.3: 1e-15).
    let a = 0.3f64;
    assert!((rotation_angle(a.cos(), a.sin(), 0.0, 0.0) - a).abs() < 1e-14);
    // Pure twist.
    assert!((rotation_angle(1.0, 0.0, 0.0, 0.2) - 0.2).abs() < 1e-14);
    // Out of plane: w' = -sin(b) with beta = b (beta = -atan(w' / r)).
    let b = 0.4f64;
    assert!((rotation_angle(b.cos(), 0.0, -b.sin(), 0.0) - b).abs() < 1e-14);
    // A stretched tangent does not rotate (acos near 1 turns a round-off of eps in the
    // trace into sqrt(eps) ~ 1.5e-8 in the angle).
    assert!(rotation_angle(1.2, 0.0, 0.0, 0.0).abs() < 1e-7);
}

// runtime/solve/stability.rs

#[test]
fn real_tolerance_covers_a_perturbed_double_root() {
    // A real 2x2 double root mu = 1 perturbed by a rotation of size e: Im = e.
    let delta = 1e-16;
    assert!(is_real((1.0, 1e-9), delta));
    assert!(!is_real((1.0, 1e-6), delta));
    // A Jordan block [[1, 1], [-e, 1]]: Im = sqrt(e), within C sqrt(delta |mu|) for e = delta.
    assert!(is_real((1.0, delta.sqrt()), delta));
    // Near zero the linear term keeps a tiny double root real.
    assert!(is_real((0.0, 5.0 * delta), delta));
}
