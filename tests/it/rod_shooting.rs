//! The FE theory `rod` against an independent geometrically exact reference.
//!
//! The reference (`tests/it/common/shooting.rs`) solves the static extensible Kirchhoff rod
//! cantilever by shooting on the root moment `m(0)`: order-6 Runge-Kutta in arc length,
//! Newton with an exactly propagated (dual-number) Jacobian, load continuation. It shares no
//! code with enbeam; its conventions (directors, curvature, the two tip moment kinds, the
//! recovery of the FE's twist angle `gamma` from the tip frame) are documented there.
//!
//! The `reference_*` and `integrator_*` tests check the reference alone (integrator order,
//! step-halving self-convergence, closed-form solutions, Mattiasson's elastica table); the
//! `fe_*` tests compare the FE tip `[u, v, w, gamma]` of `Theory::Rod` (Hermite cubics) with
//! it. Run with `--nocapture` to see the convergence tables.

#[path = "common/shooting.rs"]
mod shooting;

use std::path::Path;

use enbeam::scene::Scene;
use enbeam::{
    Analysis, End, FieldsChoice, MomentKind, PointLoad, Problem, Section, Solution, Theory,
};
use shooting::{integrate_f64, shoot, Rod, Shot, TipMoment};

/// Integration steps of the reference for `L = 1` problems. With the order-6 method the
/// truncation error is `~ (kappa h)^6` relative: at `h = 1e-3` and the largest curvature
/// used here (`kappa ~ 8 / L`, elastica k = 10) that is below 1e-13, and the step-halving
/// checks below measure it directly.
const STEPS: usize = 1000;

/// Steel, as in `scenes/default.toml`.
const E: f64 = 2.1e11;
const G: f64 = 8.1e10;
const RHO: f64 = 7850.0;

fn rod_of(length: f64, s: &Section) -> Rod {
    Rod::new(length, s.e, s.g, s.a, s.iy, s.iz)
}

/// Per-component relative difference `|a - b| / |b|` (all reference components compared
/// here are far from zero).
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn max_rel(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    (0..4).map(|i| rel(a[i], b[i])).fold(0.0, f64::max)
}

/// Tip of the shooting solution in the FE's unknowns, `[u, v, w, gamma]`.
fn reference(rod: &Rod, force: [f64; 3], moment: TipMoment, steps: usize) -> (Shot, [f64; 4]) {
    let shot = shoot(rod, force, moment, steps).expect("the shooting converges");
    let tip = shot.tip_fields(rod.length);
    (shot, tip)
}

/// Static analysis for the FE runs: the relative residual tolerance 1e-12 (or the
/// round-off floor of the criterion together with `|dq|/|q| <= 1e-8` after a quadratically
/// convergent Newton iteration, which leaves an error ~1e-16) keeps the algebraic error far
/// below the 1e-8 compared.
fn statics(steps: usize) -> Analysis {
    Analysis::Static {
        steps,
        tolerance: 1e-12,
        max_iterations: 40,
    }
}

fn solve(p: Problem) -> Solution {
    let sol = p.solve().expect("the FE problem is valid");
    assert!(sol.converged, "FE did not converge: {:?}", sol.message);
    sol
}

// ---------------------------------------------------------------------------------------
// 1. The reference alone
// ---------------------------------------------------------------------------------------

#[test]
fn integrator_is_sixth_order() {
    // y0'' = -sin y0, y2'' = -2 sin y2 (two pendulums), s in [0, 5]. Halving the step must
    // divide the error by ~2^6 = 64 once asymptotic; 40 (order > 5.3) leaves room for the
    // pre-asymptotic range, an order-4 or order-5 method would give 16 or 32.
    let f = |y: &[f64]| vec![y[1], -y[0].sin(), y[3], -2.0 * y[2].sin()];
    let y0 = [1.0, 0.3, 2.0, 0.0];
    let exact = integrate_f64(&f, &y0, 5.0, 20_000);
    let err = |n: usize| {
        let y = integrate_f64(&f, &y0, 5.0, n);
        (0..4).map(|i| (y[i] - exact[i]).abs()).fold(0.0, f64::max)
    };
    let errs: Vec<f64> = [40, 80, 160].iter().map(|&n| err(n)).collect();
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(ratio > 40.0, "order-6 ratio {ratio} (errors {errs:?})");
    }
}

#[test]
fn reference_self_convergence() {
    // Step halving N -> 2N for the default scene, a rectangular section with loads about
    // all axes, and the elastica k = 10 (largest curvature). The difference bounds the error
    // of the N-step solution (order 6: err(N) ~ 64/63 |x(N) - x(2N)|). Required: 1e-12
    // relative per component (floor 1e-12 L for positions near zero). Also the coarse-step
    // errors must shrink by > 40 per halving, which shows the asymptotic regime is reached
    // and the difference is an honest estimate.
    let circle = Section::circle(E, G, RHO, 0.01);
    let rect = Section::rectangle(E, G, RHO, 0.02, 0.01);
    let elastica = Rod::new(1.0, 1.0, 0.5, 1e10, 1.0, 1.0);
    let cases: [(Rod, [f64; 3], TipMoment); 4] = [
        (
            rod_of(1.0, &circle),
            [0.0, 0.0, -200.0],
            TipMoment::Dead([100.0, 0.0, 0.0]),
        ),
        (
            rod_of(1.0, &circle),
            [0.0, 0.0, -200.0],
            TipMoment::PaperTorque(100.0),
        ),
        (
            rod_of(1.0, &rect),
            [0.0, 300.0, -100.0],
            TipMoment::Dead([30.0, 20.0, -50.0]),
        ),
        (elastica, [0.0, -10.0, 0.0], TipMoment::Dead([0.0; 3])),
    ];
    for (rod, force, moment) in cases {
        let (s1, t1) = reference(&rod, force, moment, STEPS);
        let (s2, t2) = reference(&rod, force, moment, 2 * STEPS);
        for i in 0..4 {
            let floor = if i < 3 { 1e-12 * rod.length } else { 1e-12 };
            let d = (t1[i] - t2[i]).abs();
            assert!(
                d <= 1e-12 * t2[i].abs() + floor,
                "component {i}: {} vs {} ({moment:?})",
                t1[i],
                t2[i]
            );
        }
        let worst = (0..4)
            .map(|i| (t1[i] - t2[i]).abs() / t2[i].abs().max(1e-3))
            .fold(0.0, f64::max);
        println!(
            "{moment:?}: tip {t2:?}, |x(N) - x(2N)| / max(|x|, 1e-3) <= {worst:.1e}, newton {} + {}, residual {:.1e}",
            s1.newton, s2.newton, s2.residual
        );
        assert!(s1.residual < 1e-13 && s2.residual < 1e-13);
        // the integrated frame stays orthonormal to round-off (truncation ~ (kappa h)^6)
        assert!(s2.frame_defect < 1e-13, "frame defect {}", s2.frame_defect);
        // asymptotic regime: errors at 25, 50, 100 steps against 2N
        let errs: Vec<f64> = [25, 50, 100]
            .iter()
            .map(|&n| {
                let (_, t) = reference(&rod, force, moment, n);
                (0..4).map(|i| (t[i] - t2[i]).abs()).fold(0.0, f64::max)
            })
            .collect();
        println!("  errors at 25, 50, 100 steps: {errs:?}");
        for w in errs.windows(2) {
            // below ~1e-14 the error is round-off and the ratio is meaningless
            if w[1] > 1e-14 {
                assert!(w[0] / w[1] > 40.0, "step halving {errs:?} ({moment:?})");
            }
        }
    }
}

#[test]
fn reference_small_loads_and_closed_forms() {
    // Rectangle b = 0.02 (y), h = 0.01 (z): EIy = 350, EIz = 1400, GJ = 675 (J = Iy + Iz).
    let sec = Section::rectangle(E, G, RHO, 0.02, 0.01);
    let l = 1.3;
    let rod = rod_of(l, &sec);
    let (eiy, eiz, gj) = (E * sec.iy, E * sec.iz, G * (sec.iy + sec.iz));

    // Linear theory: a tip force with P L^2 / (E I) = 1e-6. The geometric correction is
    // O((P L^2 / EI)^2) = 1e-12 relative; the reference's own error is ~1e-15. 1e-10.
    let (fy, fz) = (1e-6 * eiz / (l * l), -1e-6 * eiy / (l * l));
    let (_, t) = reference(&rod, [0.0, fy, fz], TipMoment::Dead([0.0; 3]), STEPS);
    assert!(rel(t[1], fy * l.powi(3) / (3.0 * eiz)) < 1e-10, "{t:?}");
    assert!(rel(t[2], fz * l.powi(3) / (3.0 * eiy)) < 1e-10, "{t:?}");
    // tip slopes P L^2 / (2 E I): alpha = atan2(v', 1 + u'), beta = -atan(w' / ..)
    let (shot, _) = reference(&rod, [0.0, fy, fz], TipMoment::Dead([0.0; 3]), STEPS);
    let [alpha, beta] = shot.tip_slope_angles();
    assert!(rel(alpha, fy * l * l / (2.0 * eiz)) < 1e-10);
    assert!(rel(beta, -fz * l * l / (2.0 * eiy)) < 1e-10);

    // Pure torque (dead, or paper: the same while the rod is straight): the rod stays
    // straight and gamma = Mx L / (G J) exactly, at any magnitude (here 2.6 rad). Only
    // round-off of the integration: 1e-13.
    let mx = 2.0 * gj;
    for moment in [TipMoment::Dead([mx, 0.0, 0.0]), TipMoment::PaperTorque(mx)] {
        let (_, t) = reference(&rod, [0.0; 3], moment, STEPS);
        assert!(rel(t[3], mx * l / gj) < 1e-13, "{t:?}");
        assert!(t[0].abs() + t[1].abs() + t[2].abs() < 1e-13 * l, "{t:?}");
    }

    // Pure dead moment Mz (resp. My): no axial force, so e = 0, and the rod bends into a
    // circular arc of radius EI / M through theta = M L / EI (here 1.5 rad and 1.2 rad):
    // u = R sin(theta) - L, v = R (1 - cos theta) (My > 0 bends towards -z). 1e-12 relative.
    let mz = 1.5 * eiz / l;
    let (_, t) = reference(&rod, [0.0; 3], TipMoment::Dead([0.0, 0.0, mz]), STEPS);
    let (r, th) = (eiz / mz, 1.5f64);
    assert!(rel(t[0], r * th.sin() - l) < 1e-12, "{t:?}");
    assert!(rel(t[1], r * (1.0 - th.cos())) < 1e-12, "{t:?}");
    assert!(t[2].abs() < 1e-14 && t[3].abs() < 1e-14, "{t:?}");
    let my = 1.2 * eiy / l;
    let (_, t) = reference(&rod, [0.0; 3], TipMoment::Dead([0.0, my, 0.0]), STEPS);
    let (r, th) = (eiy / my, 1.2f64);
    assert!(rel(t[0], r * th.sin() - l) < 1e-12, "{t:?}");
    assert!(rel(t[2], -r * (1.0 - th.cos())) < 1e-12, "{t:?}");
    assert!(t[1].abs() < 1e-14 && t[3].abs() < 1e-14, "{t:?}");
}

/// Mattiasson (1981), tip of the inextensible elastica cantilever under a transverse dead
/// tip load, `k = P L^2 / (E I)`: `(k, u/L shortening, v/L, tip rotation in rad)`.
const MATTIASSON: [(f64, f64, f64, f64); 4] = [
    (1.0, 0.05643, 0.30172, 0.46135),
    (2.0, 0.16064, 0.49346, 0.78175),
    (5.0, 0.38763, 0.71379, 1.21537),
    (10.0, 0.55500, 0.81061, 1.43029),
];

/// Whether `x` agrees with the 5-digit table entry `t`, i.e. rounds to it: `|x - t| <=
/// 5e-6` (plus 1e-12 for the binary representation of the table's decimals).
fn five_digits(x: f64, t: f64) -> bool {
    (x - t).abs() <= 0.5e-5 + 1e-12
}

#[test]
fn reference_mattiasson_elastica() {
    // Inextensible limit: A L^2 / I = 1e10 (stretch ~ k / 1e10 relative, invisible at 5
    // digits). Load along -y: u < 0 is the shortening, v < 0, rotation alpha < 0.
    // Measured: all twelve values round to the table (the largest distance to the table is
    // 4.4e-6, k = 10 u/L = 0.5549956).
    for (k, us, vs, phi) in MATTIASSON {
        let rod = Rod::new(1.0, 1.0, 0.5, 1e10, 1.0, 1.0);
        let (shot, t) = reference(&rod, [0.0, -k, 0.0], TipMoment::Dead([0.0; 3]), STEPS);
        let [alpha, _] = shot.tip_slope_angles();
        assert!(five_digits(-t[0], us), "k {k}: u/L {}", -t[0]);
        assert!(five_digits(-t[1], vs), "k {k}: v/L {}", -t[1]);
        assert!(five_digits(-alpha, phi), "k {k}: rotation {}", -alpha);
        assert!(t[2].abs() < 1e-15 && t[3].abs() < 1e-15);
    }
    // Extensibility at A L^2 / I = 1e6 (the bound named for the FE) moves the 5th digit:
    // k = 5 gives v/L = 0.7137951 (rounds to 0.71380, not 0.71379). The FE comparison with
    // the table therefore uses A L^2 / I = 1e8.
    let rod = Rod::new(1.0, 1.0, 0.5, 1e6, 1.0, 1.0);
    let (_, t) = reference(&rod, [0.0, -5.0, 0.0], TipMoment::Dead([0.0; 3]), STEPS);
    assert!(!five_digits(-t[1], 0.71379), "v/L {}", -t[1]);
}

// ---------------------------------------------------------------------------------------
// 2.-4. FE rod against the reference
// ---------------------------------------------------------------------------------------

/// FE tip errors for a sequence of meshes; returns the per-mesh max relative error.
fn fe_errors(
    build: &dyn Fn(usize) -> Problem,
    meshes: &[usize],
    exact: &[f64; 4],
) -> Vec<(usize, f64, [f64; 4])> {
    meshes
        .iter()
        .map(|&n| {
            let sol = solve(build(n));
            let tip = sol.tip();
            (n, max_rel(&tip, exact), tip)
        })
        .collect()
}

#[test]
fn fe_rod_default_scene_dead_moment() {
    // scenes/default.toml: L = 1, circle r = 0.01, E = 2.1e11, G = 8.1e10, tip force
    // [0, 0, -200] N, tip moment [100, 0, 0] N m (confirmed from the file below).
    let scene =
        Scene::from_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml"))
            .expect("default scene");
    let p0 = &scene.problem;
    let sec = Section::circle(E, G, RHO, 0.01);
    assert_eq!(p0.length, 1.0);
    assert_eq!(p0.section, sec);
    let (mut force, mut moment) = ([0.0; 3], [0.0; 3]);
    for pl in &p0.point_loads {
        assert_eq!(pl.s, 1.0);
        for i in 0..3 {
            force[i] += pl.force[i];
            moment[i] += pl.moment[i];
        }
    }
    assert_eq!(force, [0.0, 0.0, -200.0]);
    assert_eq!(moment, [100.0, 0.0, 0.0]);

    let (_, exact) = reference(&rod_of(1.0, &sec), force, TipMoment::Dead(moment), STEPS);
    // orientation: the rod's v = +9.16e-4 m (twist couples the bending planes)
    assert!((exact[1] - 9.16e-4).abs() < 1e-6, "{exact:?}");
    let build = |n: usize| {
        Problem::new(1.0, sec)
            .elements(n)
            .theory(Theory::Rod)
            .clamp(End::Start)
            .tip_force(force)
            .tip_moment(moment)
            .analysis(statics(2))
    };
    // Measured max relative errors over (u, v, w, gamma): 1.8e-6, 3.1e-8, 5.9e-10, 1.4e-11,
    // 4.9e-13 on 8 .. 128 elements (ratios 57, 53, 40, 29: h^4). 1e-8 from 32 elements on.
    let errs = fe_errors(&build, &[8, 16, 32, 64, 128], &exact);
    report("default scene, dead moment", &errs, &exact);
    check_convergence(&errs, 1e-8, 32);
}

/// Prints the convergence table (visible with `--nocapture`).
fn report(name: &str, errs: &[(usize, f64, [f64; 4])], exact: &[f64; 4]) {
    println!("{name}: reference [u, v, w, gamma] = {exact:?}");
    for (n, e, tip) in errs {
        println!("  {n:4} elements: max rel error {e:.3e}  tip {tip:?}");
    }
}

/// Every mesh of `from` elements or more meets `tol`; every halving of `h` reduces the
/// error (by > 8, i.e. order > 3: the Hermite-cubic tip converges at h^4) until it reaches
/// `tol / 10`, below which round-off (eps * cond, ~1e-13 .. 1e-11 relative for these
/// meshes) may take over.
fn check_convergence(errs: &[(usize, f64, [f64; 4])], tol: f64, from: usize) {
    for &(n, e, _) in errs.iter().filter(|x| x.0 >= from) {
        assert!(e <= tol, "{n} elements: {e:e} > {tol:e}");
    }
    for w in errs.windows(2) {
        if w[1].1 > tol / 10.0 {
            assert!(
                w[0].1 / w[1].1 > 8.0,
                "{} -> {} elements: {:e} -> {:e}",
                w[0].0,
                w[1].0,
                w[0].1,
                w[1].1
            );
        }
    }
}

#[test]
fn fe_rod_default_scene_paper_torque() {
    // The paper kind with a pure torque (My = Mz = 0), the case where it is well posed in the
    // continuum: m(L) = Mx (d1x, d1y, 0) / (d1x^2 + d1y^2) (derived in shooting.rs). It
    // differs from the dead torque by 1.8e-3 .. 3.8e-3 relative in u, v, w, gamma here, far
    // above the tolerance, so the test tells the kinds apart. Measured FE errors: 1.8e-6,
    // 3.1e-8, 5.9e-10, 1.4e-11, 4.2e-13 on 8 .. 128 elements.
    let sec = Section::circle(E, G, RHO, 0.01);
    let rod = rod_of(1.0, &sec);
    let force = [0.0, 0.0, -200.0];
    let (_, exact) = reference(&rod, force, TipMoment::PaperTorque(100.0), STEPS);
    let (_, dead) = reference(&rod, force, TipMoment::Dead([100.0, 0.0, 0.0]), STEPS);
    assert!(max_rel(&dead, &exact) > 1e-3);
    let build = |n: usize| {
        Problem::new(1.0, sec)
            .elements(n)
            .theory(Theory::Rod)
            .clamp(End::Start)
            .tip_force(force)
            .point_load(PointLoad {
                s: 1.0,
                force: [0.0; 3],
                moment: [100.0, 0.0, 0.0],
                moment_kind: MomentKind::Paper,
            })
            .analysis(statics(2))
    };
    let errs = fe_errors(&build, &[8, 16, 32, 64, 128], &exact);
    report("default scene, paper torque", &errs, &exact);
    check_convergence(&errs, 1e-8, 32);
}

#[test]
fn fe_rod_rectangle_dead_loads_about_all_axes() {
    // Rectangle b = 0.02 (y), h = 0.01 (z): Iy = b h^3 / 12 (EIy = 350), Iz = h b^3 / 12
    // (EIz = 1400), GJ = 675. Tip force [0, 300, -100] N, dead moment [30, 20, -50] N m:
    // rotations ~0.1 rad, all four tip unknowns of comparable relative size. Measured FE
    // errors: 3.9e-5, 6.9e-7, 1.4e-8, 3.8e-10, 1.6e-11 on 8 .. 128 elements (ratios 56, 50,
    // 36, 23): 1e-8 from 64 elements on.
    let sec = Section::rectangle(E, G, RHO, 0.02, 0.01);
    let (force, moment) = ([0.0, 300.0, -100.0], [30.0, 20.0, -50.0]);
    let (_, exact) = reference(&rod_of(1.0, &sec), force, TipMoment::Dead(moment), STEPS);
    let build = |n: usize| {
        Problem::new(1.0, sec)
            .elements(n)
            .theory(Theory::Rod)
            .clamp(End::Start)
            .tip_force(force)
            .tip_moment(moment)
            .analysis(statics(4))
    };
    let errs = fe_errors(&build, &[8, 16, 32, 64, 128], &exact);
    report("rectangle, dead loads", &errs, &exact);
    check_convergence(&errs, 1e-8, 64);
}

#[test]
fn fe_planar_rod_mattiasson() {
    // Planar rod (fields u, v only), E = I = L = 1, A L^2 / I = 1e8, load along -y.
    // A L^2 / I = 1e8 rather than 1e6: at 1e6 the extensible continuum itself misses the
    // table's 5th digit (k = 5, v/L = 0.7137951, see reference_mattiasson_elastica); at 1e8
    // the stretch is k * 1e-8 and every value rounds to the table.
    //
    // Requirements: (a) on 128 elements every k rounds to Mattiasson's 5 digits (distance to
    // the table <= 5e-6, the table's own rounding) and agrees with the shooting solution of
    // the same extensible rod to 1e-6 relative (measured <= 2.6e-7: the FE discretisation
    // error, Hermite cubics in the asymptotic h^4 range there); (b) the error drops by > 8
    // (order > 3) from 64 to 128 elements; (c) the coarsest of 16, 32, 64, 128 elements that
    // meets the 5 digits is printed. Measured: 64 elements for k = 1, 2, 5 and 128 for k = 10.
    // Membrane locking (the stiff axial strain coupled to the rotation through the cubic
    // interpolation) shows as an error growing with A L^2 / I at a fixed mesh: k = 10 on 32
    // elements errs 9.8e-6 at A L^2 / I = 1e6, 6.4e-5 at 1e7 and 1.6e-4 at 1e8.
    let (e, i, a) = (1.0, 1.0, 1e8);
    let sec = Section {
        e,
        g: 0.5,
        rho: 1.0,
        a,
        iy: i,
        iz: i,
        j: None,
    };
    let rod = Rod::new(1.0, e, 0.5, a, i, i);
    let meshes = [16, 32, 64, 128];
    for (k, us, vs, phi) in MATTIASSON {
        let (shot, exact) = reference(&rod, [0.0, -k, 0.0], TipMoment::Dead([0.0; 3]), STEPS);
        let alpha_ref = shot.tip_slope_angles()[0];
        println!(
            "Mattiasson k = {k}: reference u/L {:.8} v/L {:.8} rotation {:.8} (table {us} {vs} {phi})",
            -exact[0], -exact[1], -alpha_ref
        );
        let mut coarsest = None;
        let mut errs = vec![];
        let mut table_ok = vec![];
        for n in meshes {
            let sol = solve(
                Problem::new(1.0, sec)
                    .elements(n)
                    .theory(Theory::Rod)
                    .fields(FieldsChoice::Planar)
                    .clamp(End::Start)
                    .tip_force([0.0, -k, 0.0])
                    .analysis(statics(10)),
            );
            assert!(sol.variant.contains("planar"), "{}", sol.variant);
            let tip = sol.tip();
            let d = sol.derivatives_at(1.0);
            // tip rotation alpha = atan2(v', 1 + u')
            let alpha = d[1][1].atan2(1.0 + d[0][1]);
            let err = rel(tip[0], exact[0])
                .max(rel(tip[1], exact[1]))
                .max(rel(alpha, alpha_ref));
            let table =
                five_digits(-tip[0], us) && five_digits(-tip[1], vs) && five_digits(-alpha, phi);
            println!(
                "  {n:4} elements: u/L {:.7} v/L {:.7} rotation {:.7}  rel error vs shooting {err:.2e}  5 digits {table}",
                -tip[0], -tip[1], -alpha
            );
            if coarsest.is_none() && table {
                coarsest = Some(n);
            }
            errs.push(err);
            table_ok.push(table);
        }
        println!("  coarsest mesh meeting the table: {coarsest:?}");
        let last = errs.len() - 1;
        assert!(
            table_ok[last],
            "k = {k}: 128 elements miss the table's 5 digits"
        );
        assert!(
            errs[last] <= 1e-6,
            "k = {k}: 128 elements err {:e}",
            errs[last]
        );
        assert!(
            errs[last - 1] / errs[last] > 8.0,
            "k = {k}: 64 -> 128 elements {:e} -> {:e}",
            errs[last - 1],
            errs[last]
        );
    }
}
