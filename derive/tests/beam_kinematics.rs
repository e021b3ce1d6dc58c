//! Kinematics: Eq. 5 (first row of R), Eq. 7/12 (kappa and its variation at zero
//! orientation), Eq. 8-9 (Omega and C), Euler angles against their trigonometric form.

mod beam_common;
use beam_common::*;
use enbeam_derive::beam::kinematics::{matmul, r1, r2, r3, Kinematics};
use enbeam_derive::beam::ordering::zero_orientation;
use enbeam_derive::beam::{Field, Fields, Jet};
use enbeam_derive::cas::{eval, Expr};

#[test]
fn eq5_first_row_of_r_is_the_unit_tangent() {
    let k = Kinematics::new(Fields::Spatial);
    let ope = k.one_plus_e;
    let row = [x("p") / ope, x("v1") / ope, x("w1") / ope];
    for (i, t) in row.iter().enumerate() {
        // Exact: the canonical forms cancel r against r; the zero test confirms.
        assert_equiv(k.r_mat[0][i], *t, "first row of R (Eq. 5)");
    }
}

#[test]
fn algebraic_angles_equal_the_trigonometric_euler_angles() {
    let k = Kinematics::new(Fields::Spatial);
    let (a, b, g) = (k.alpha(), k.beta(), x("g0"));
    let rt = matmul(
        &r1(g.cos(), g.sin()),
        &matmul(&r2(b.cos(), b.sin()), &r3(a.cos(), a.sin())),
    );
    let mut rng = Rng::new(5);
    for _ in 0..20 {
        let vals = [
            ("p", rng.uniform(0.3, 2.0)),
            ("v1", rng.uniform(-1.5, 1.5)),
            ("w1", rng.uniform(-1.5, 1.5)),
            ("g0", rng.uniform(-3.0, 3.0)),
        ];
        for i in 0..3 {
            for j in 0..3 {
                let x1 = eval_named(k.r_mat[i][j], &vals);
                let x2 = eval_named(rt[i][j], &vals);
                // Entries are O(1) products of a few rounded trig/sqrt values: 1e-13 is
                // a few hundred ulps, far below any real discrepancy.
                assert!((x1 - x2).abs() < 1e-13, "R[{i}][{j}]: {x1} vs {x2}");
            }
        }
        // R is orthogonal: R R^T = I.
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3)
                    .map(|m| eval_named(k.r_mat[i][m], &vals) * eval_named(k.r_mat[j][m], &vals))
                    .sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((d - want).abs() < 1e-13, "R R^T [{i}][{j}] = {d}");
            }
        }
    }
}

#[test]
fn kappa_x_exact_closed_form() {
    let k = Kinematics::new(Fields::Spatial);
    let kap = k.kappa();
    let (pp, v1, w1, u2, v2, g1) = (x("p"), x("v1"), x("w1"), x("u2"), x("v2"), x("g1"));
    let closed = g1 + w1 * (pp * v2 - v1 * u2) / (k.r.powi(2) * k.one_plus_e);
    let mut rng = Rng::new(7);
    for _ in 0..30 {
        let mut vals = vec![("p", rng.uniform(0.3, 2.0))];
        for n in ["u2", "v1", "v2", "w1", "w2", "g0", "g1"] {
            vals.push((n, rng.uniform(-1.5, 1.5)));
        }
        let a = eval_named(kap[0], &vals);
        let b = eval_named(closed, &vals);
        // Both are O(10) rational-radical expressions of O(1) inputs: 1e-12 relative.
        assert!(
            (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
            "kappa_x {a} vs {b}"
        );
    }
}

#[test]
fn eq12_kappa_and_delta_kappa_at_zero_orientation() {
    let k = Kinematics::new(Fields::Spatial);
    let kap = k.kappa();
    let z = zero_orientation();
    let (pp, u2, v2, w2, g1) = (x("p"), x("u2"), x("v2"), x("w2"), x("g1"));
    let want = [g1, -(w2 / pp), v2 / pp];
    for i in 0..3 {
        assert_equiv(
            kap[i].subs(&z),
            want[i],
            "kappa at zero orientation (Eq. 12)",
        );
    }
    // e = u1, delta e = delta u1.
    assert_equiv(k.one_plus_e.subs(&z), pp, "1 + e at zero orientation");
    assert_equiv(
        k.one_plus_e.diff(Jet::s(Field::U, 1).symbol()).subs(&z),
        Expr::one(),
        "de/du1",
    );
    for n in ["v1", "w1", "g0"] {
        let j = Jet::from_name(n).unwrap();
        assert_equiv(
            k.one_plus_e.diff(j.symbol()).subs(&z),
            Expr::zero(),
            "de/d(v1,w1,g0)",
        );
    }
    // Eq. 12: delta kappa_x = delta g1 + (v2/p^2) delta w1,
    // delta kappa_y = (1/p)[v2 dg0 - dw2 + (w2 du1 + u2 dw1)/p],
    // delta kappa_z = (1/p)[w2 dg0 + dv2 - (v2 du1 + u2 dv1)/p].
    let p2 = pp.powi(2);
    let coef = |i: usize, n: &str| -> Expr {
        match (i, n) {
            (0, "g1") => Expr::one(),
            (0, "w1") => v2 / p2,
            (1, "g0") => v2 / pp,
            (1, "w2") => -(pp.recip()),
            (1, "u1") => w2 / p2,
            (1, "w1") => u2 / p2,
            (2, "g0") => w2 / pp,
            (2, "v2") => pp.recip(),
            (2, "u1") => -(v2 / p2),
            (2, "v1") => -(u2 / p2),
            _ => Expr::zero(),
        }
    };
    for i in 0..3 {
        for j in Fields::Spatial.stress_jets() {
            let got = kap[i].diff(j.symbol()).subs(&z);
            assert_equiv(
                got,
                coef(i, &j.name()),
                &format!("d kappa_{i} / d {}", j.name()),
            );
        }
    }
}

#[test]
fn eq9_omega_is_linear_in_the_rates_and_its_zero_orientation_value() {
    let k = Kinematics::new(Fields::Spatial);
    let om = k.omega();
    let c = k.c_mat();
    let rates = [x("u1_t"), x("v1_t"), x("w1_t")];
    let g0t = x("g0_t");
    // Omega = e1 g0_t + C d'_t, checked numerically (the g0_t coefficient is 1 through
    // cos^2 + sin^2 = 1, which the zero test treats as independent values).
    let mut rng = Rng::new(11);
    for _ in 0..20 {
        let mut vals = vec![("p", rng.uniform(0.3, 2.0))];
        for n in ["v1", "w1", "g0", "u1_t", "v1_t", "w1_t", "g0_t"] {
            vals.push((n, rng.uniform(-1.5, 1.5)));
        }
        for i in 0..3 {
            let e1 = if i == 0 { g0t } else { Expr::zero() };
            let lin = e1 + (0..3).fold(Expr::zero(), |acc, j| acc + c[i][j] * rates[j]);
            let a = eval_named(om[i], &vals);
            let b = eval_named(lin, &vals);
            // O(1) values, O(50) operations: 1e-12 absolute.
            assert!((a - b).abs() < 1e-12, "Omega_{i}: {a} vs {b}");
        }
    }
    let z = zero_orientation();
    let pp = x("p");
    let want = [g0t, -(x("w1_t") / pp), x("v1_t") / pp];
    for i in 0..3 {
        assert_equiv(om[i].subs(&z), want[i], "Omega at zero orientation");
    }
}

#[test]
fn displacement_is_position_minus_reference() {
    let k = Kinematics::new(Fields::Spatial);
    let xi = k.position();
    let d = k.displacement();
    let reference = [x("s"), x("y"), x("z")];
    for i in 0..3 {
        assert_equiv(xi[i] - reference[i], d[i], "Eq. 10");
    }
    let _ = eval::MODULUS;
}
