//! Nonlinear verification: manufactured solutions, Newton's quadratic convergence, variant
//! selection, enhanced versus naive.

use std::sync::Arc;

use enbeam::basis::{gauss_legendre, BasisKind};
use enbeam::kernel::PointKernel;
use enbeam::problem::find_kernel;
use enbeam::scene::Scene;
use enbeam::{Analysis, End, Field, FieldsChoice, Problem, Section, Theory};

fn section() -> Section {
    Section::circle(2.1e11, 8.1e10, 7850.0, 0.01)
}

/// Manufactured fields `[u, v, w, gamma]` and their first two derivatives, `[field][order]`.
fn exact(s: f64) -> [[f64; 3]; 4] {
    let (sn, cs) = (s.sin(), s.cos());
    let (s2, c2) = ((2.0 * s).sin(), (2.0 * s).cos());
    let (s15, c15) = ((1.5 * s).sin(), (1.5 * s).cos());
    [
        [0.002 * sn, 0.002 * cs, -0.002 * sn],
        [0.05 * (1.0 - c2), 0.1 * s2, 0.2 * c2],
        // w = 0.04 s^2 cos s
        [
            0.04 * s * s * cs,
            0.04 * (2.0 * s * cs - s * s * sn),
            0.04 * (2.0 * cs - 4.0 * s * sn - s * s * cs),
        ],
        [0.3 * s15, 0.45 * c15, -0.675 * s15],
    ]
}

fn jets(s: f64) -> Vec<f64> {
    let e = exact(s);
    vec![
        e[0][1], e[0][2], e[1][1], e[1][2], e[2][1], e[2][2], e[3][0], e[3][1],
    ]
}

/// Strong-form forcing `f_field = sum_j (-1)^d D^d N_j` for the jets of that field, with
/// `N_j(s)` from the compiled kernel at the exact jets and `D` by 5-point differences
/// (h = 1e-3: truncation ~1e-13, round-off ~1e-10 relative, far below the discretisation
/// errors measured, which are >= 1e-8 relative).
fn forcing(
    kernel: &'static dyn PointKernel,
    c: enbeam::kernel::SectionConstants,
) -> impl Fn(f64) -> [f64; 4] {
    move |s: f64| {
        let n = |x: f64| {
            let mut out = vec![0.0; 8];
            kernel.stress(&jets(x), &c, &mut out);
            out
        };
        let h = 1e-3;
        let (m2, m1, z, p1, p2) = (n(s - 2.0 * h), n(s - h), n(s), n(s + h), n(s + 2.0 * h));
        let d1 = |j: usize| (-p2[j] + 8.0 * p1[j] - 8.0 * m1[j] + m2[j]) / (12.0 * h);
        let d2 = |j: usize| {
            (-p2[j] + 16.0 * p1[j] - 30.0 * z[j] + 16.0 * m1[j] - m2[j]) / (12.0 * h * h)
        };
        // jets u1 u2 v1 v2 w1 w2 g0 g1 -> (field, order)
        [-d1(0) + d2(1), -d1(2) + d2(3), -d1(4) + d2(5), z[6] - d1(7)]
    }
}

fn mms_error(basis: BasisKind, n: usize) -> f64 {
    let sec = section();
    let kernel = find_kernel("enhanced_3d_static").unwrap();
    let f = forcing(kernel, sec.constants());
    let e1 = exact(1.0);
    let mut p = Problem::new(1.0, sec)
        .elements(n)
        .basis(basis)
        .theory(Theory::Enhanced)
        .fields(FieldsChoice::ThreeD)
        .clamp(End::Start)
        .load_fn(Arc::new(f));
    for (k, field) in Field::ALL.iter().enumerate() {
        p = p.prescribe(End::End, *field, false, e1[k][0]).prescribe(
            End::End,
            *field,
            true,
            e1[k][1],
        );
    }
    let sol = p
        .analysis(Analysis::Static {
            steps: 1,
            tolerance: 1e-12,
            max_iterations: 30,
        })
        .solve()
        .unwrap();
    assert!(sol.converged, "{:?}", sol.message);
    assert_eq!(sol.variant, "enhanced_3d_static");
    // Sum over fields of the relative L2 errors, 8-point Gauss on every element.
    let (xs, ws) = gauss_legendre(8);
    let mut err = [0.0; 4];
    let mut nrm = [0.0; 4];
    for k in 0..n {
        let (a, b) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
        for (x, w) in xs.iter().zip(&ws) {
            let s = a + 0.5 * (b - a) * (x + 1.0);
            let wt = 0.5 * (b - a) * w;
            let fh = sol.fields_at(s);
            let fe = exact(s);
            for i in 0..4 {
                err[i] += wt * (fh[i] - fe[i][0]).powi(2);
                nrm[i] += wt * fe[i][0].powi(2);
            }
        }
    }
    (0..4).map(|i| (err[i] / nrm[i]).sqrt()).sum()
}

#[test]
fn mms_enhanced_3d_l2_rates() {
    // Theory: L2 error O(h^(p+1)) for p >= 3 (Hermite: p = 3). The rate is measured between
    // 8 and 16 elements (asymptotic already; finer meshes approach the round-off floor of the
    // B-spline p = 4 case). Tolerance 0.1 on the rate, as the issue states.
    for (basis, rate) in [
        (BasisKind::Hermite, 4.0),
        (BasisKind::BSpline { degree: 3 }, 4.0),
        (BasisKind::BSpline { degree: 4 }, 5.0),
    ] {
        let e1 = mms_error(basis, 8);
        let e2 = mms_error(basis, 16);
        let r = (e1 / e2).log2();
        eprintln!("MMS {basis:?}: L2 errors {e1:.3e} (8) {e2:.3e} (16), rate {r:.3}");
        assert!(
            (r - rate).abs() < 0.1,
            "{basis:?}: errors {e1:e} {e2:e}, rate {r}"
        );
    }
}

fn default_scene(theory: &str) -> Problem {
    let text = include_str!("../../scenes/default.toml")
        .replace("theory = \"enhanced\"", &format!("theory = \"{theory}\""));
    Scene::parse(&text).unwrap().problem
}

#[test]
fn newton_converges_quadratically() {
    // One load step of five times the default load: the enhanced tangent (not symmetric) is
    // exact, so in the asymptotic range log r_{k+1} / log r_k approaches 2 (or more). Accept
    // >= 1.8 for pairs with r_k in (1e-10, 1e-1) (pre-asymptotic above, round-off floor
    // ~3.5e-10 below) and r_{k+1} above 1e-12.
    let mut p = default_scene("enhanced");
    for l in &mut p.point_loads {
        l.force = l.force.map(|x| 5.0 * x);
        l.moment = l.moment.map(|x| 5.0 * x);
    }
    p.analysis = Analysis::Static {
        steps: 1,
        tolerance: 1e-13,
        max_iterations: 30,
    };
    let sol = p.solve().unwrap();
    assert!(sol.converged);
    let r = &sol.steps[0].residuals;
    let mut checked = 0;
    for k in 0..r.len() - 1 {
        if r[k] < 1e-1 && r[k] > 1e-10 && r[k + 1] > 1e-12 {
            let ratio = r[k + 1].ln() / r[k].ln();
            assert!(ratio >= 1.8, "residuals {r:?}");
            checked += 1;
        }
    }
    assert!(checked >= 1, "no iteration in the asymptotic range: {r:?}");
}

#[test]
fn planar_scene_picks_planar_static_kernel() {
    let sc = Scene::parse(include_str!("../../scenes/planar_bending.toml")).unwrap();
    let sol = sc.problem.solve().unwrap();
    assert!(
        sol.variant == "naive_planar_static" || sol.variant == "enhanced_planar_static",
        "{}",
        sol.variant
    );
    assert_eq!(sol.disc.nf, 2);
    // a tip force along z makes it 3D, a torque too
    let p = sc.problem.clone().tip_force([0.0, 0.0, 1.0]);
    assert!(p.variant_name().unwrap().contains("_3d_"));
    let p = sc.problem.clone().tip_moment([1.0, 0.0, 0.0]);
    assert!(p.variant_name().unwrap().contains("_3d_"));
    // forcing planar on an out-of-plane problem is an error naming the key
    let err = p
        .fields(FieldsChoice::Planar)
        .variant_name()
        .unwrap_err()
        .to_string();
    assert!(err.contains("model.fields"), "{err}");
}

#[test]
fn enhanced_and_naive_differ_out_of_plane_and_agree_in_plane() {
    let e = default_scene("enhanced").solve().unwrap();
    let n = default_scene("naive").solve().unwrap();
    assert!(e.converged && n.converged);
    let (te, tn) = (e.tip(), n.tip());
    // The new terms (E - G) I gamma' w'' / p^2 move the tip: differences far above the
    // solver tolerance (1e-10 relative), here about 2% of |w| in v.
    assert!(
        (te[1] - tn[1]).abs() > 1e-3 * te[2].abs(),
        "v: {} vs {}",
        te[1],
        tn[1]
    );
    assert!(
        (te[2] - tn[2]).abs() > 1e-6 * te[2].abs(),
        "w: {} vs {}",
        te[2],
        tn[2]
    );
    // Circular section: N_g0 = 0 and N_g1 = 2 G I g1 in both, so the twist is the same
    // (up to the solver tolerance).
    assert!(
        (te[3] - tn[3]).abs() <= 1e-8 * te[3].abs(),
        "gamma: {} vs {}",
        te[3],
        tn[3]
    );
    // In the plane the theories coincide exactly (same kernel: planar enhanced = naive).
    let pl = |t: Theory| {
        Problem::new(1.0, section())
            .theory(t)
            .clamp(End::Start)
            .tip_force([0.0, -300.0, 0.0])
            .tip_moment([0.0, 0.0, 20.0])
            .solve()
            .unwrap()
    };
    let (a, b) = (pl(Theory::Enhanced), pl(Theory::Naive));
    assert_eq!(a.tip(), b.tip());
    // and the 3D kernels agree in the plane too (the new terms vanish for w = gamma = 0)
    let pl3 = |t: Theory| {
        Problem::new(1.0, section())
            .theory(t)
            .fields(FieldsChoice::ThreeD)
            .clamp(End::Start)
            .tip_force([0.0, -300.0, 0.0])
            .solve()
            .unwrap()
    };
    let (a, b) = (pl3(Theory::Enhanced), pl3(Theory::Naive));
    // Different kernels (the enhanced one has more tangent non-zeros, zero in the plane), so
    // the element loop adds the same non-zero terms in another order: agreement to round-off
    // (a few ulps of each component; 1e-13 of the largest tip component leaves a wide margin,
    // the solve itself converges to 1e-10 in both from the same start).
    let (ta, tb) = (a.tip(), b.tip());
    let scale = ta.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for i in 0..4 {
        assert!(
            (ta[i] - tb[i]).abs() <= 1e-13 * scale,
            "component {i}: {} vs {}",
            ta[i],
            tb[i]
        );
    }
    assert_eq!(ta[2], 0.0);
    assert_eq!(ta[3], 0.0);
}

#[test]
fn rotary_inertia_off_keeps_torsion() {
    // rotary_inertia = false still gives the torsion frequencies (polar inertia kept).
    let sec = section();
    let sol = Problem::new(1.0, sec)
        .elements(10)
        .rotary_inertia(false)
        .fields(FieldsChoice::ThreeD)
        .clamp(End::Start)
        .analysis(Analysis::modal(12))
        .solve()
        .unwrap();
    let tor = std::f64::consts::FRAC_PI_2 * (sec.g / sec.rho).sqrt();
    // 1e-6: the first torsion mode is resolved to ~1e-9 with 10 cubic elements.
    assert!(
        sol.frequencies()
            .iter()
            .any(|w| ((w - tor) / tor).abs() < 1e-6),
        "{:?}",
        sol.frequencies()
    );
}
