//! Jet names (the kernel calling convention), `p = 1 + u1`, and the total derivatives.

mod beam_common;
use beam_common::*;
use enbeam_derive::beam::jets::{d_s, d_t, p};
use enbeam_derive::beam::{section_constants, Field, Fields, Jet, Theory};
use enbeam_derive::cas::Expr;

#[test]
fn names_round_trip_and_follow_the_convention() {
    let cases = [
        (Jet::s(Field::U, 0), "u"),
        (Jet::s(Field::U, 1), "u1"),
        (Jet::s(Field::V, 2), "v2"),
        (Jet::s(Field::W, 4), "w4"),
        (Jet::s(Field::Gamma, 0), "g0"),
        (Jet::s(Field::Gamma, 1), "g1"),
        (Jet::new(Field::U, 0, 2), "u_tt"),
        (Jet::new(Field::V, 1, 1), "v1_t"),
        (Jet::new(Field::Gamma, 0, 2), "g0_tt"),
        (Jet::new(Field::U, 1, 1), "u1_t"),
    ];
    for (j, n) in cases {
        assert_eq!(j.name(), n);
        if j != Jet::s(Field::U, 1) {
            assert_eq!(Jet::from_name(n), Some(j), "{n}");
            assert_eq!(j.symbol().name(), n);
        }
        assert_eq!(Jet::from_symbol(j.symbol()), Some(j));
    }
    // The static u1 is carried by p (d/du1 = d/dp); its value is p - 1.
    assert_eq!(Jet::s(Field::U, 1).symbol(), p());
    assert!(p().is_positive());
    assert_eq!(Jet::s(Field::U, 1).value(), x("p") - 1);
    assert_eq!(Jet::from_name("u1"), None);
    assert_eq!(Jet::from_name("g"), None);
    assert_eq!(Jet::from_name("x1"), None);
    let names: Vec<String> = Fields::Spatial
        .stress_jets()
        .iter()
        .map(|j| j.name())
        .collect();
    assert_eq!(names, ["u1", "u2", "v1", "v2", "w1", "w2", "g0", "g1"]);
    let names: Vec<String> = Fields::Planar
        .inertia_jets()
        .iter()
        .map(|j| j.name())
        .collect();
    assert_eq!(names, ["u", "v", "u1", "v1"]);
    let c: Vec<String> = section_constants().iter().map(|s| s.name()).collect();
    assert_eq!(c, ["E", "G", "A", "Iy", "Iz", "rho", "g"]);
    for t in Theory::ALL {
        assert_eq!(Theory::from_name(t.name()), Some(t));
    }
}

#[test]
fn total_derivatives_follow_the_jets() {
    // D_s u = u1 = p - 1, D_s p = u2, D_s (v2 / p^2) = v3/p^2 - 2 v2 u2 / p^3.
    assert_eq!(d_s(x("u")), x("p") - 1);
    assert_eq!(d_s(x("p")), x("u2"));
    let (p, u2, v2, v3) = (x("p"), x("u2"), x("v2"), x("v3"));
    assert_equiv(
        d_s(v2 / p.powi(2)),
        v3 / p.powi(2) - Expr::int(2) * v2 * u2 / p.powi(3),
        "D_s",
    );
    // D_t p = u1_t, D_t g0 = g0_t, D_t v1_t = v1_tt.
    assert_eq!(d_t(x("p")), x("u1_t"));
    assert_eq!(d_t(x("g0").sin()), x("g0").cos() * x("g0_t"));
    assert_eq!(d_t(x("v1_t")), x("v1_tt"));
}
