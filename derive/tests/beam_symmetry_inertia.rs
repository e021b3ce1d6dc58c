//! The paper's asymmetry claim (after Eq. 12, and its conclusions) and the inertia
//! (Eq. 19-20): trace form vs the paper's Omega form.

#![allow(clippy::needless_range_loop)] // index loops over 3x3 matrices and parallel arrays read like the math

mod beam_common;
use beam_common::*;
use enbeam_derive::beam::jets::d_t;
use enbeam_derive::beam::kinematics::Kinematics;
use enbeam_derive::beam::kinetic::rotation_jets;
use enbeam_derive::beam::ordering::zero_orientation;
use enbeam_derive::beam::report::circle;
use enbeam_derive::beam::{strong_form, weak_form, Field, Fields, Jet, Theory, WeakForm};
use enbeam_derive::cas::subst::Subst;
use enbeam_derive::cas::{Expr, Symbol};

fn dsym(j: Jet) -> Expr {
    Symbol::new(&format!(
        "delta_{}",
        if j == Jet::s(Field::U, 1) {
            "u1".into()
        } else {
            j.name()
        }
    ))
    .expr()
}

/// v -> -w, w -> v on the static jets 1..4 and their variations.
fn swap() -> Vec<(Expr, Expr)> {
    let mut m = Vec::new();
    for k in 0..5u8 {
        let (v, w) = (Jet::s(Field::V, k), Jet::s(Field::W, k));
        m.push((v.expr(), -w.expr()));
        m.push((w.expr(), v.expr()));
        m.push((dsym(v), -dsym(w)));
        m.push((dsym(w), dsym(v)));
    }
    m
}

fn mapped(e: Expr) -> Expr {
    circle().apply(e).subs(&swap())
}

fn virtual_work(wf: &WeakForm) -> Expr {
    wf.stresses
        .iter()
        .fold(Expr::zero(), |acc, (j, n)| acc + *n * dsym(*j))
}

#[test]
fn eq12_quantities_map_as_the_paper_lists_except_delta_kappa_x() {
    let k = Kinematics::new(Fields::Spatial);
    let z = zero_orientation();
    let kap: Vec<Expr> = k.kappa().iter().map(|c| c.subs(&z)).collect();
    let dkap: Vec<Expr> = k
        .kappa()
        .iter()
        .map(|c| {
            Fields::Spatial
                .stress_jets()
                .into_iter()
                .fold(Expr::zero(), |acc, j| {
                    acc + c.diff(j.symbol()).subs(&z) * dsym(j)
                })
        })
        .collect();
    let e = k.one_plus_e.subs(&z);
    assert_equiv(mapped(e), e, "e -> e");
    assert_equiv(mapped(kap[0]), kap[0], "kappa_x -> kappa_x");
    assert_equiv(mapped(kap[1]), -kap[2], "kappa_y -> -kappa_z");
    assert_equiv(mapped(kap[2]), kap[1], "kappa_z -> kappa_y");
    assert_equiv(mapped(dkap[1]), -dkap[2], "delta kappa_y -> -delta kappa_z");
    assert_equiv(mapped(dkap[2]), dkap[1], "delta kappa_z -> delta kappa_y");
    assert!(
        differs(mapped(dkap[0]), dkap[0]),
        "delta kappa_x must not map onto itself"
    );
}

#[test]
fn naive_and_enhanced_virtual_work_are_not_invariant_but_the_terms_14_are() {
    let en = weak_form(Theory::Enhanced, Fields::Spatial).unwrap();
    let na = weak_form(Theory::Naive, Fields::Spatial).unwrap();
    let (we, wn) = (
        circle().apply(virtual_work(&en)),
        circle().apply(virtual_work(&na)),
    );
    assert!(
        differs(mapped(we), we),
        "enhanced virtual work is not invariant"
    );
    assert!(
        differs(mapped(wn), wn),
        "naive virtual work is not invariant"
    );
    let t14 = we - wn;
    assert!(!t14.is_zero());
    assert_equiv(mapped(t14), t14, "the terms (14) alone are invariant");
}

#[test]
fn strong_form_asymmetry_and_the_new_terms_counterparts() {
    // The conclusions: A4, A3, B4, B3 are not converted into A3, -A4, B3, -B4 (elastic
    // parts, gravity excluded), naive or enhanced; the new terms (35)-(38) map onto each
    // other.
    let elastic = |t: Theory| {
        let mut wf = weak_form(t, Fields::Spatial).unwrap();
        wf.inertia.clear();
        wf.gravity.clear();
        strong_form(&wf).unwrap().expanded()
    };
    let swap_high: Vec<(Expr, Expr)> = swap();
    let m = |e: Expr| circle().apply(e).subs(&swap_high);
    let c = |e: Expr| circle().apply(e);
    let (en, na) = (elastic(Theory::Enhanced), elastic(Theory::Naive));
    for sf in [&en, &na] {
        assert!(differs(m(sf.a[3]), c(sf.a[2])), "A4 -> A3 fails");
        assert!(differs(m(sf.b[3]), c(sf.b[2])), "B4 -> B3 fails");
    }
    let (d_a3, d_a4) = (c(en.a[2] - na.a[2]), c(en.a[3] - na.a[3]));
    let (d_b3, d_b4) = (c(en.b[2] - na.b[2]), c(en.b[3] - na.b[3]));
    assert_equiv(m(d_a4), d_a3, "(36) -> (35)");
    assert_equiv(m(d_a3), -d_a4, "(35) -> -(36)");
    assert_equiv(m(d_b4), d_b3, "(38) -> (37)");
    assert_equiv(m(d_b3), -d_b4, "(37) -> -(38)");
}

/// The paper's Omega form of the rotary inertia (Eq. 20) at zero orientation:
/// `rho ([I] Omega_t + Omega x [I] Omega) . (e1 delta gamma + C delta d')`,
/// `[I] = diag(Iy + Iz, Iy, Iz)`; `omega_t_exact` chooses the derivative of the exact
/// Omega (right) or of the substituted one (wrong).
fn omega_form(omega_t_exact: bool) -> Vec<(Jet, Expr)> {
    let k = Kinematics::new(Fields::Spatial);
    let mut z = Subst::new(&zero_orientation());
    let om = k.omega();
    let om0: Vec<Expr> = om.iter().map(|&o| z.apply(o)).collect();
    let omt: Vec<Expr> = if omega_t_exact {
        om.iter().map(|&o| z.apply(d_t(o))).collect()
    } else {
        om0.iter().map(|&o| d_t(o)).collect()
    };
    let (iy, iz, rho) = (x("Iy"), x("Iz"), x("rho"));
    let inertia = [iy + iz, iy, iz];
    let io: Vec<Expr> = (0..3).map(|i| inertia[i] * om0[i]).collect();
    let cross = [
        om0[1] * io[2] - om0[2] * io[1],
        om0[2] * io[0] - om0[0] * io[2],
        om0[0] * io[1] - om0[1] * io[0],
    ];
    let moment: Vec<Expr> = (0..3).map(|i| inertia[i] * omt[i] + cross[i]).collect();
    let c = k.c_mat();
    rotation_jets(Fields::Spatial)
        .into_iter()
        .map(|j| {
            let col: Vec<Expr> = match j.field {
                Field::Gamma => vec![Expr::one(), Expr::zero(), Expr::zero()],
                f => {
                    let idx = match f {
                        Field::U => 0,
                        Field::V => 1,
                        _ => 2,
                    };
                    (0..3).map(|i| z.apply(c[i][idx])).collect()
                }
            };
            let f = (0..3).fold(Expr::zero(), |acc, i| acc + moment[i] * col[i]);
            (j, rho * f)
        })
        .collect()
}

#[test]
fn inertia_trace_form_equals_the_omega_form_at_zero_orientation() {
    let wf = weak_form(Theory::Enhanced, Fields::Spatial).unwrap();
    for (j, f) in omega_form(true) {
        assert_equiv(
            wf.inertia_of(j),
            f,
            &format!("rotary inertia F_{}", j.name()),
        );
    }
    // (For the circle [I] Omega_t + Omega x [I] Omega is the paper's
    // I [2 Omega_x,t, Omega_y,t + Omega_x Omega_z, Omega_z,t - Omega_x Omega_y].)
}

#[test]
fn differentiating_the_substituted_omega_gives_a_wrong_term() {
    let wf = weak_form(Theory::Enhanced, Fields::Spatial).unwrap();
    let wrong = omega_form(false);
    let any_differs = wrong.iter().any(|(j, f)| differs(wf.inertia_of(*j), *f));
    assert!(any_differs, "Omega_t after substitution must differ");
    // In particular the torsion entry: the exact Omega_x has a v1 w1_t-type term whose
    // time derivative survives the substitution.
    let g0 = Jet::s(Field::Gamma, 0);
    let right = wf.inertia_of(g0);
    let bad = wrong.iter().find(|(j, _)| *j == g0).unwrap().1;
    assert!(differs(right, bad), "F_g0 differs");
}

#[test]
fn planar_inertia_is_the_3d_one_at_w_gamma_zero() {
    let a = weak_form(Theory::Enhanced, Fields::Planar).unwrap();
    let b = weak_form(Theory::Enhanced, Fields::Spatial).unwrap();
    let wz: Vec<(Expr, Expr)> = ["w1_t", "g0_t", "w1_tt", "g0_tt", "w_tt"]
        .iter()
        .map(|s| (x(s), Expr::zero()))
        .collect();
    for (j, f) in &a.inertia {
        assert_equiv(
            *f,
            b.inertia_of(*j).subs(&wz),
            &format!("planar F_{}", j.name()),
        );
    }
    let v1 = Jet::s(Field::V, 1);
    let (iz, rho, p) = (x("Iz"), x("rho"), x("p"));
    let want =
        rho * iz * (x("v1_tt") / p.powi(2) - Expr::int(2) * x("u1_t") * x("v1_t") / p.powi(3));
    assert_equiv(a.inertia_of(v1), want, "planar rotary inertia of v1");
}
