//! Scene validation and dynamics.

use enbeam::scene::Scene;
use enbeam::{Analysis, End, Initial, Problem, Section, TangentPrecision, Theory};

const BASE: &str = "[beam]\nlength = 1.0\n[section]\nE = 2.1e11\nG = 8.1e10\nrho = 7850.0\nshape = \"circle\"\nradius = 0.01\n";

fn err(extra: &str) -> String {
    Scene::parse(&format!("{BASE}{extra}"))
        .unwrap_err()
        .to_string()
}

#[test]
fn errors_name_the_key_and_the_allowed_values() {
    let e = err("[mesh]\nbasis = \"lagrange\"\n");
    assert!(
        e.contains("mesh.basis") && e.contains("\"hermite\", \"bspline\""),
        "{e}"
    );
    let e = err("[mesh]\nelemnts = 3\n");
    assert!(e.contains("mesh.elemnts") && e.contains("elements"), "{e}");
    let e = err("[mesh]\nelements = \"ten\"\n");
    assert!(e.contains("mesh.elements") && e.contains("integer"), "{e}");
    let e = err("[[bc]]\nat = \"middle\"\nkind = \"clamped\"\n");
    assert!(e.contains("bc[0].at") && e.contains("\"start\""), "{e}");
    let e = err("[[bc]]\nat = \"start\"\nfix = [\"u\", \"theta\"]\n");
    assert!(
        e.contains("bc[0].fix[1]") && e.contains("\"gamma'\""),
        "{e}"
    );
    let e = err("[[load]]\nat = \"end\"\nforce = [1.0, 2.0]\n");
    assert!(
        e.contains("load[0].force") && e.contains("3 numbers"),
        "{e}"
    );
    let e = err("[analysis]\nkind = \"dynamic\"\nt_end = 1.0\n");
    assert!(e.contains("analysis.dt"), "{e}");
    let e = err("[analysis]\nkind = \"dynamic\"\ndt = 0.1\nt_end = 1.0\nrho_inf = 2.0\n");
    assert!(e.contains("analysis.rho_inf"), "{e}");
    let e = Scene::parse(
        "[beam]\nlength = -1.0\n[section]\nE = 1.0\nG = 1.0\nA = 1.0\nIy = 1.0\nIz = 1.0\n",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("beam.length"), "{e}");
    let e = Scene::parse("[beam]\nlength = 1.0\n[section]\nE = 1.0\nG = 1.0\nA = 1.0\nIy = 1.0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("section.Iz"), "{e}");
}

/// `[analysis] tangent` (static only): "auto" (the default), "f64" or "double-double" sets
/// `Problem::tangent`; another value names the allowed ones, and the key in a dynamic
/// analysis is an unknown key.
#[test]
fn the_tangent_precision_is_a_static_analysis_key() {
    let parse = |extra: &str| {
        Scene::parse(&format!("{BASE}{extra}"))
            .expect("scene")
            .problem
    };
    assert_eq!(parse("").tangent, TangentPrecision::Auto);
    assert_eq!(
        parse("[analysis]\ntangent = \"auto\"\n").tangent,
        TangentPrecision::Auto
    );
    assert_eq!(
        parse("[analysis]\ntangent = \"f64\"\n").tangent,
        TangentPrecision::F64
    );
    assert_eq!(
        parse("[analysis]\nkind = \"static\"\ntangent = \"double-double\"\n").tangent,
        TangentPrecision::DoubleDouble
    );
    let e = err("[analysis]\ntangent = \"quad\"\n");
    assert!(
        e.contains("analysis.tangent") && e.contains("\"auto\", \"f64\", \"double-double\""),
        "{e}"
    );
    let e = err("[analysis]\nkind = \"dynamic\"\ndt = 0.1\nt_end = 1.0\ntangent = \"f64\"\n");
    assert!(e.contains("tangent"), "{e}");
}

#[test]
fn every_shipped_scene_parses_and_solves() {
    for name in [
        "default",
        "cantilever",
        "planar_bending",
        "modal",
        "gravity_sag",
        "large_deflection",
    ] {
        let path = format!("{}/scenes/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let sc = Scene::from_file(std::path::Path::new(&path)).unwrap();
        let sol = sc.problem.solve().unwrap();
        assert!(sol.converged, "{name}: {:?}", sol.message);
        assert!(sol.tip().iter().all(|x| x.is_finite()));
    }
}

#[test]
fn free_vibration_period_matches_the_first_frequency() {
    // Release from a small static tip deflection, rho_inf = 1 (no numerical damping).
    // 64 steps per period: generalized-alpha's period error ~ (omega dt)^2 / 12 = 8e-4;
    // the crossing times are read at dt / 0.069 s = 0.7% resolution, so 1.5% is the bound.
    let sec = Section::circle(2.1e11, 8.1e10, 7850.0, 0.01);
    let base = Problem::new(1.0, sec)
        .elements(8)
        .theory(Theory::Linear)
        .clamp(End::Start)
        .tip_force([0.0, -1.0, 0.0]);
    let modal = base
        .clone()
        .fields(enbeam::FieldsChoice::Planar)
        .analysis(Analysis::modal(1))
        .solve()
        .unwrap();
    let period = 2.0 * std::f64::consts::PI / modal.frequencies()[0];
    let dt = period / 64.0;
    let sol = base
        .analysis(Analysis::Dynamic {
            dt,
            t_end: 2.2 * period,
            rho_inf: 1.0,
            initial: Initial::Static,
            tolerance: 1e-10,
        })
        .solve()
        .unwrap();
    assert!(sol.converged, "{:?}", sol.message);
    assert_eq!(sol.variant, "linear_planar_dynamic");
    let v: Vec<(f64, f64)> = sol.history.iter().map(|h| (h.t, h.tip[1])).collect();
    let ups: Vec<f64> = v
        .windows(2)
        .filter(|w| w[0].1 < 0.0 && w[1].1 >= 0.0)
        .map(|w| w[0].0 + (w[1].0 - w[0].0) * (-w[0].1) / (w[1].1 - w[0].1))
        .collect();
    assert!(ups.len() >= 2, "{ups:?}");
    let measured = ups[1] - ups[0];
    assert!(
        ((measured - period) / period).abs() < 0.015,
        "{measured} vs {period}"
    );
    // amplitude is kept (no numerical damping, energy-conserving for linear problems)
    let a0 = v[0].1.abs();
    let amax = v
        .iter()
        .skip(v.len() / 2)
        .map(|x| x.1.abs())
        .fold(0.0, f64::max);
    assert!((amax - a0).abs() < 0.02 * a0, "{amax} vs {a0}");
}

#[test]
fn prestressed_shaft_under_torque_reports_complex_eigenvalues() {
    // Enhanced theory, tip torque 2000 N m (twist 1.57 rad): the non-symmetric tangent
    // couples the bending planes; the eigenvalues come as complex-conjugate pairs and are
    // reported, not dropped.
    let sec = Section::circle(2.1e11, 8.1e10, 7850.0, 0.01);
    let sol = Problem::new(1.0, sec)
        .elements(16)
        .theory(Theory::Enhanced)
        .clamp(End::Start)
        .tip_moment([2000.0, 0.0, 0.0])
        .analysis(Analysis::Modal {
            modes: 6,
            prestress: true,
            tolerance: 1e-10,
        })
        .solve()
        .unwrap();
    assert_eq!(sol.modes.len(), 6);
    assert!(sol.message.as_deref().unwrap_or("").contains("unstable"));
    let complex: Vec<_> = sol
        .modes
        .iter()
        .filter(|m| m.kind == enbeam::solution::ModeKind::Complex)
        .collect();
    assert!(complex.len() >= 2);
    // conjugate pairs: for each (re, im) there is (re, -im), to 1e-6 relative
    for m in &complex {
        let (re, im) = m.eigenvalue;
        assert!(complex
            .iter()
            .any(|n| ((n.eigenvalue.0 - re).abs() <= 1e-6 * re.abs())
                && ((n.eigenvalue.1 + im).abs() <= 1e-6 * im.abs())));
    }
    // without torque the same beam is stable
    let sol0 = Problem::new(1.0, sec)
        .elements(16)
        .theory(Theory::Enhanced)
        .clamp(End::Start)
        .analysis(Analysis::modal(6))
        .solve()
        .unwrap();
    assert!(sol0
        .modes
        .iter()
        .all(|m| m.kind == enbeam::solution::ModeKind::Stable));
}

#[test]
fn unrestrained_static_beam_is_a_clear_error_and_free_modes_are_rigid() {
    let sec = Section::circle(2.1e11, 8.1e10, 7850.0, 0.01);
    let e = Problem::new(1.0, sec)
        .tip_force([0.0, 1.0, 0.0])
        .solve()
        .unwrap_err()
        .to_string();
    assert!(e.contains("rigid motion") && e.contains("bc"), "{e}");
    // a free-free beam in modal analysis: six rigid modes reported (not dropped), then the
    // first elastic pair at 4.73004074^2 sqrt(E I / (rho A L^4)) (1e-4: 20 Hermite elements).
    let sol = Problem::new(1.0, sec)
        .rotary_inertia(false)
        .analysis(Analysis::modal(8))
        .solve()
        .unwrap();
    let rigid = sol
        .modes
        .iter()
        .filter(|m| m.kind == enbeam::solution::ModeKind::Rigid)
        .count();
    assert_eq!(rigid, 6);
    let w = 4.73004074f64.powi(2) * (sec.e * sec.iz / (sec.rho * sec.a)).sqrt();
    assert!(
        ((sol.modes[6].omega.0 - w) / w).abs() < 1e-4,
        "{} vs {w}",
        sol.modes[6].omega.0
    );
    assert!(sol.message.is_none());
}

#[test]
fn step_load_3d_dynamic_amplification_is_about_two() {
    // The default scene (3D, enhanced, tip force + torque) as a step load from rest: the tip
    // w overshoots to about twice its static value (dynamic amplification 2 of an undamped
    // step response; rho_inf = 0.9 only damps unresolved modes). Bounds 1.8 .. 2.1 leave room
    // for the coupling with torsion and the placeholder's rotary inertia.
    let text = include_str!("../../scenes/default.toml");
    let sc = Scene::parse(text).unwrap();
    let w_static = sc.problem.solve().unwrap().tip()[2];
    let mut p = sc.problem.clone();
    p.analysis = Analysis::Dynamic {
        dt: 5e-4,
        t_end: 0.08,
        rho_inf: 0.9,
        initial: Initial::Rest,
        tolerance: 1e-8,
    };
    let sol = p.solve().unwrap();
    assert!(sol.converged, "{:?}", sol.message);
    assert_eq!(sol.variant, "enhanced_3d_dynamic");
    let wmax =
        sol.history
            .iter()
            .map(|h| h.tip[2])
            .fold(0.0f64, |m, w| if w.abs() > m.abs() { w } else { m });
    let ratio = wmax / w_static;
    assert!((1.8..2.1).contains(&ratio), "amplification {ratio}");
    // The first peak of an undamped step response comes at half the first bending period,
    // t = pi / omega_1, omega_1 = 1.8751^2 sqrt(E I / (rho A L^4)) (Euler-Bernoulli, an
    // independent closed form; rotary inertia lowers it by ~1e-4). A wrong mass or stiffness
    // scales the period by sqrt(ratio) (a 5x mass: 2.2x). Tolerance 5 %: the time grid
    // (dt = 5e-4 s, 1.4 % of the half period), the higher modes and the torsion coupling.
    let (e, i, rho, a) = (
        2.1e11,
        std::f64::consts::PI * 1e-8 / 4.0,
        7850.0,
        std::f64::consts::PI * 1e-4,
    );
    let omega1 = 1.8751f64.powi(2) * (e * i / (rho * a)).sqrt();
    let first_peak = sol
        .history
        .windows(3)
        .find(|h| {
            h[1].tip[2].abs() >= h[0].tip[2].abs()
                && h[1].tip[2].abs() > h[2].tip[2].abs()
                && h[1].tip[2].abs() > 1.5 * w_static.abs()
        })
        .map(|h| h[1].t)
        .expect("a first peak");
    let want = std::f64::consts::PI / omega1;
    assert!(
        (first_peak - want).abs() < 0.05 * want,
        "first peak at {first_peak} s, pi / omega_1 = {want} s"
    );
}
