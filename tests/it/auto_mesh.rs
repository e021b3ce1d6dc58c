//! Accuracy on request (`[mesh] elements = "auto"`, `Problem::elements_auto`): the estimated
//! discretisation error of the tip displacement is checked against known answers.
//!
//! A fact that shapes these tests: for a *linear* cantilever the tip deflection is a nodal
//! value whose dual solution (the deflection under a unit tip load, a cubic polynomial) lies
//! in every space containing cubics, so Hermite cubics and B-splines of degree >= 3 give it
//! exactly on any mesh, for any load (Galerkin orthogonality, Tong 1969), up to the load's
//! quadrature (7 Gauss points per element here) and round-off. Measured: uniform load and
//! q0 sin(pi s / 2L), Hermite and B-splines p = 3, 4, 2..4096 elements: <= 1e-12 after
//! polishing. So the linear tests (1), (2) run twice: with Hermite (the estimator must
//! report the round-off level and stop on the minimum of three meshes) and with quadratic
//! B-splines (p = 2: the space holds neither the quartic nor the cubic dual, the tip
//! converges like h^2: there the estimate is checked against the actual error). The
//! nonlinear case (3) has genuine h^4 (Hermite) convergence.
//!
//! Run with `--nocapture` for the table of every case.

use std::sync::Arc;

use enbeam::basis::BasisKind;
use enbeam::scene::Scene;
use enbeam::solve::refine::{ErrorEstimate, StopReason, MAX_ELEMENTS};
use enbeam::{Analysis, End, Problem, Section, Solution, Theory};

const L: f64 = 1.0;
const Q0: f64 = -100.0;
const PI: f64 = std::f64::consts::PI;

fn sec() -> Section {
    Section::circle(2.1e11, 8.1e10, 7850.0, 0.01)
}

fn ei() -> f64 {
    sec().e * sec().iz
}

/// Solves an auto-mesh problem; it must converge and carry an estimate.
fn run(p: &Problem) -> (Solution, ErrorEstimate) {
    let s = p.solve().expect("solves");
    assert!(s.converged, "{:?}", s.message);
    let e = s.error_estimate.clone().expect("auto run has an estimate");
    assert_eq!(e.elements, s.disc.space.n_elements());
    (s, e)
}

/// `|a - b| / |b|` of the tip displacement vectors.
fn rel_disp(a: [f64; 4], b: [f64; 4]) -> f64 {
    let d: f64 = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt();
    let n: f64 = (0..3).map(|i| b[i].powi(2)).sum::<f64>().sqrt();
    d / n
}

/// Prints the case's row of the results table and every mesh of the sequence.
fn report(case: &str, target: f64, e: &ErrorEstimate, actual: &dyn Fn([f64; 4]) -> f64) {
    println!(
        "| {case} | {target:e} | {} | {} | {:.2e} | {} | {} |",
        e.elements,
        e.discretisation.map_or("-".into(), |x| format!("{x:.2e}")),
        actual(
            e.per_mesh
                .iter()
                .find(|m| m.elements == e.elements)
                .unwrap()
                .tip
        ),
        e.order_observed.map_or("-".into(), |q| format!("{q:.2}")),
        e.stopped_by.name()
    );
    for m in &e.per_mesh {
        println!(
            "|   n = {:5} | diff {:9.2e} | order {:6} | est {:9.2e} | actual {:9.2e} | noise {:9.2e}{} | polish {:8.1e} |",
            m.elements,
            m.difference.unwrap_or(f64::NAN),
            m.order.map_or("-".into(), |q| format!("{q:.3}")),
            m.estimate.unwrap_or(f64::NAN),
            actual(m.tip),
            m.noise,
            if m.at_noise { " (at noise)" } else { "" },
            m.polish_change
        );
    }
}

/// Linear cantilever clamped at s = 0 along y with the given distributed load along y.
fn linear(basis: BasisKind, target: f64, sine: bool) -> Problem {
    let p = Problem::new(L, sec())
        .elements_auto(target)
        .basis(basis)
        .theory(Theory::Linear)
        .clamp(End::Start);
    if sine {
        p.load_fn(Arc::new(|s: f64| {
            [0.0, Q0 * (PI * s / (2.0 * L)).sin(), 0.0, 0.0]
        }))
    } else {
        p.distributed([0.0, Q0, 0.0])
    }
}

/// Tip deflection of the uniform load: `q L^4 / (8 E I)`.
fn exact_uniform() -> f64 {
    Q0 * L.powi(4) / (8.0 * ei())
}

/// Tip deflection of `q(s) = q0 sin(k s)`, `k = pi / (2L)`: `E I v'''' = q` with
/// `v(0) = v'(0) = 0`, `v''(L) = v'''(L) = 0`. The general solution is
/// `v = q0 / (E I k^4) sin(k s) + c0 + c1 s + c2 s^2 + c3 s^3`, and
///
/// - `v(0) = 0`: `c0 = 0`; `v'(0) = 0`: `c1 = -q0 / (E I k^3)`;
/// - `v'''(L) = -q0 cos(k L) / (E I k) + 6 c3 = 6 c3` (`cos(pi/2) = 0`): `c3 = 0`;
/// - `v''(L) = -q0 sin(k L) / (E I k^2) + 2 c2 = 0`: `c2 = q0 / (2 E I k^2)`.
///
/// So `v(L) = q0 / (E I) (1/k^4 - L/k^3 + L^2/(2 k^2))
/// = q0 L^4 / (E I) (16/pi^4 - 8/pi^3 + 2/pi^2)`.
fn exact_sine() -> f64 {
    Q0 * L.powi(4) / ei() * (16.0 / PI.powi(4) - 8.0 / PI.powi(3) + 2.0 / PI.powi(2))
}

/// The same tip deflection by the unit-load (Maxwell-Mohr) integral `v(L) = int_0^L q(s)
/// s^2 (3L - s) / (6 E I) ds`, composite Simpson on `n` intervals: an independent route.
fn unit_load_integral(q: &dyn Fn(f64) -> f64, n: usize) -> f64 {
    let h = L / n as f64;
    let f = |s: f64| q(s) * s * s * (3.0 * L - s) / (6.0 * ei());
    let mut sum = f(0.0) + f(L);
    for i in 1..n {
        sum += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

#[test]
fn closed_forms_check_numerically() {
    // Simpson on 2000 intervals: error h^4 max|f''''| L / 180 ~ (5e-4)^4 * O(10) ~ 1e-13
    // relative; 1e-11 leaves a margin of 100.
    let u = unit_load_integral(&|_| Q0, 2000);
    assert!(((u - exact_uniform()) / exact_uniform()).abs() < 1e-11);
    let s = unit_load_integral(&|x| Q0 * (PI * x / (2.0 * L)).sin(), 2000);
    assert!(
        ((s - exact_sine()) / exact_sine()).abs() < 1e-11,
        "{s} vs {}",
        exact_sine()
    );
    // A fine fixed Hermite mesh (64 elements, the ordinary solver): exact at the nodes up to
    // the load quadrature (7 points, error ~ h^14) and the linear solve's round-off, measured
    // 1e-14; 1e-10 is well below any discretisation error the auto tests compare against.
    let fine = linear(BasisKind::Hermite, 1e-8, true);
    let fine = Problem {
        auto_mesh: None,
        elements: 64,
        ..fine
    };
    let v = fine.solve().unwrap().tip()[1];
    assert!(((v - exact_sine()) / exact_sine()).abs() < 1e-10, "{v}");
}

/// Checks of an auto run against the exact tip `exact` of `comp`.
fn check_honest(case: &str, p: &Problem, target: f64, exact: [f64; 4]) -> ErrorEstimate {
    let (_, e) = run(p);
    let actual = |t: [f64; 4]| rel_disp(t, exact);
    report(case, target, &e, &actual);
    let chosen = e.per_mesh.last().unwrap();
    let est = e.discretisation.unwrap();
    let act = actual(chosen.tip);
    assert_eq!(e.stopped_by, StopReason::Target);
    assert!(act <= target, "{case}: actual {act:e} > target {target:e}");
    // Honest within a factor 3 either way (the brief's bound; measured ratio 1.00 in the
    // asymptotic range of these cases).
    assert!(
        est <= 3.0 * act && act <= 3.0 * est,
        "{case}: estimate {est:e}, actual {act:e}"
    );
    // The cheapest mesh of the sequence: the previous one misses the target.
    let prev = &e.per_mesh[e.per_mesh.len() - 2];
    assert!(
        actual(prev.tip) > target,
        "{case}: {} would do",
        prev.elements
    );
    e
}

#[test]
fn uniform_load_quadratic_bsplines_estimate_is_honest() {
    // p = 2 converges like h^2 (observed 2.000): 1e-8 would need ~6000 elements, above the
    // cap, so the target is 1e-6 (1024 elements).
    let target = 1e-6;
    let e = check_honest(
        "linear, uniform load, B-spline p=2",
        &linear(BasisKind::BSpline { degree: 2 }, target, false),
        target,
        [0.0, exact_uniform(), 0.0, 0.0],
    );
    // Expected order 2 (p = 2), observed 2.000 from 16 elements on; 0.05 covers the
    // pre-asymptotic 2.02 at 8 elements.
    assert_eq!(e.order_expected, 2.0);
    assert!((e.order_observed.unwrap() - 2.0).abs() < 0.05);
}

#[test]
fn sine_load_quadratic_bsplines_estimate_is_honest() {
    let target = 1e-6;
    let e = check_honest(
        "linear, sine load, B-spline p=2",
        &linear(BasisKind::BSpline { degree: 2 }, target, true),
        target,
        [0.0, exact_sine(), 0.0, 0.0],
    );
    assert!((e.order_observed.unwrap() - 2.0).abs() < 0.05);
}

#[test]
fn linear_hermite_is_exact_and_stops_at_the_noise() {
    for (sine, exact) in [(false, exact_uniform()), (true, exact_sine())] {
        let target = 1e-8;
        let (s, e) = run(&linear(BasisKind::Hermite, target, sine));
        let case = if sine {
            "linear, sine load, Hermite"
        } else {
            "linear, uniform load, Hermite"
        };
        let actual = |t: [f64; 4]| rel_disp(t, [0.0, exact, 0.0, 0.0]);
        report(case, target, &e, &actual);
        assert_eq!(e.stopped_by, StopReason::Target);
        // Three meshes (the minimum), every difference at the solver's noise.
        assert_eq!(e.meshes(), vec![2, 4, 8]);
        assert!(e.per_mesh[1..].iter().all(|m| m.at_noise));
        assert!(s.message.as_deref().unwrap_or("").contains("noise"));
        // Nodally exact: the error is round-off (measured <= 3e-16 on 8 elements); 1e-13
        // allows for a different LU's rounding.
        let act = actual(s.tip());
        assert!(act < 1e-13, "{act:e}");
        // The bound reported is the change and the noise, also at round-off.
        assert!(e.discretisation.unwrap() < 1e-13);
    }
}

#[test]
fn cap_reached_with_an_honest_estimate() {
    // p = 2 and 1e-8: ~6000 elements would be needed, the cap is 4096.
    let target = 1e-8;
    let (s, e) = run(&linear(BasisKind::BSpline { degree: 2 }, target, false));
    let actual = |t: [f64; 4]| rel_disp(t, [0.0, exact_uniform(), 0.0, 0.0]);
    report("linear, uniform load, B-spline p=2", target, &e, &actual);
    assert_eq!(e.stopped_by, StopReason::Cap);
    assert_eq!(e.elements, MAX_ELEMENTS);
    assert!(s.message.as_deref().unwrap().contains("cap of 4096"));
    let (est, act) = (e.discretisation.unwrap(), actual(s.tip()));
    // Measured 1.987e-8 both; factor 3 as above.
    assert!(est <= 3.0 * act && act <= 3.0 * est, "{est:e} {act:e}");
}

/// The default scene's cantilever: tip force along -z and a tip torque, two load steps.
fn nonlinear(theory: Theory, basis: BasisKind, target: f64) -> Problem {
    Problem::new(L, sec())
        .elements_auto(target)
        .basis(basis)
        .theory(theory)
        .clamp(End::Start)
        .tip_force([0.0, 0.0, -200.0])
        .tip_moment([100.0, 0.0, 0.0])
        .analysis(Analysis::Static {
            steps: 2,
            tolerance: 1e-10,
            max_iterations: 30,
        })
}

/// The reference tip of the nonlinear case: another basis (B-splines of degree 4, tip
/// order 6 or more), refined by the auto mesh to 1e-13 (estimate checked: the reference's own
/// error is at least 1000 x below the errors it is compared with, >= 1e-10).
fn reference(theory: Theory) -> [f64; 4] {
    let (s, e) = run(&nonlinear(theory, BasisKind::BSpline { degree: 4 }, 1e-13));
    assert_eq!(e.stopped_by, StopReason::Target);
    assert!(e.discretisation.unwrap() <= 1e-13);
    s.tip()
}

#[test]
fn nonlinear_enhanced_converges_at_order_four() {
    let exact = reference(Theory::Enhanced);
    let target = 1e-8;
    let e = check_honest(
        "enhanced (default scene), Hermite",
        &nonlinear(Theory::Enhanced, BasisKind::Hermite, target),
        target,
        exact,
    );
    // Observed 4.000 (0.05: the difference from the asymptotic value at 8 elements is 1e-4).
    assert!((e.order_observed.unwrap() - 4.0).abs() < 0.05);

    // The whole sequence to a tighter target: the estimate falls by 2^4 per halving, and
    // every estimate (from the 2nd mesh on) is within a factor 3 of the actual error.
    let target = 1e-12;
    let (_, e) = run(&nonlinear(Theory::Enhanced, BasisKind::Hermite, target));
    let actual = |t: [f64; 4]| rel_disp(t, exact);
    report("enhanced (default scene), Hermite", target, &e, &actual);
    assert_eq!(e.stopped_by, StopReason::Target);
    for m in &e.per_mesh[2..] {
        // 0.1: the observed order from three meshes is 4.000 +- 0.004 down to 1e-12.
        assert!((m.order.unwrap() - 4.0).abs() < 0.1, "{m:?}");
    }
    for w in e.per_mesh[1..].windows(2) {
        let ratio = w[0].estimate.unwrap() / w[1].estimate.unwrap();
        // 2^4 = 16 per halving; [2^3.5, 2^4.5] brackets the observed orders.
        assert!((11.3..=22.7).contains(&ratio), "{ratio}");
    }
    for m in &e.per_mesh[1..] {
        let (est, act) = (m.estimate.unwrap(), actual(m.tip));
        assert!(
            est <= 3.0 * act && act <= 3.0 * est,
            "{m:?}: actual {act:e}"
        );
    }
}

#[test]
fn nonlinear_rod_uses_its_measured_order() {
    // The rod's tip converges faster than the assumed h^4 (observed 5.4 .. 5.9 with Hermite):
    // once two observed orders agree within 0.5 the estimate uses the smaller.
    let exact = reference(Theory::Rod);
    let target = 1e-8;
    let e = check_honest(
        "rod (default scene), Hermite",
        &nonlinear(Theory::Rod, BasisKind::Hermite, target),
        target,
        exact,
    );
    let q = e.order_observed.unwrap();
    assert!(q > 4.5, "{q}");
}

#[test]
fn roundoff_stops_a_target_of_1e_15() {
    for (theory, basis) in [
        (Theory::Enhanced, BasisKind::Hermite),
        (Theory::Rod, BasisKind::Hermite),
        (Theory::Enhanced, BasisKind::BSpline { degree: 3 }),
    ] {
        let exact = reference(theory);
        let target = 1e-15;
        let t0 = std::time::Instant::now();
        let (s, e) = run(&nonlinear(theory, basis, target));
        let actual = |t: [f64; 4]| rel_disp(t, exact);
        report(
            &format!("{} (default scene), {basis:?}", theory.name()),
            target,
            &e,
            &actual,
        );
        println!("|   time {:.3} s |", t0.elapsed().as_secs_f64());
        assert_eq!(e.stopped_by, StopReason::RoundOff);
        let m = s.message.as_deref().unwrap();
        assert!(m.contains("round-off stopped"), "{m}");
        // Stopped well below the cap (measured: 256 elements).
        assert!(*e.meshes().last().unwrap() <= 1024);
        // The best mesh is returned, accurate to round-off: measured estimates and actual
        // errors 1e-14 .. 1e-13; 1e-12 is 10 x that.
        let est = e.discretisation.unwrap();
        assert!(est < 1e-12 && actual(s.tip()) < 1e-12, "{est:e}");
    }
}

#[test]
fn scene_keys_and_summary() {
    let base = "[beam]\nlength = 1.0\n[section]\nE = 2.1e11\nG = 8.1e10\nrho = 7850.0\nshape = \"circle\"\nradius = 0.01\n[[bc]]\nat = \"start\"\nkind = \"clamped\"\n[[load]]\nat = \"end\"\nforce = [0.0, 0.0, -200.0]\nmoment = [100.0, 0.0, 0.0]\n";
    let scene = |mesh: &str, analysis: &str| format!("{base}[mesh]\n{mesh}\n{analysis}");
    // "auto" without target_error: 1e-8.
    let s = Scene::parse(&scene("elements = \"auto\"", "")).unwrap();
    assert_eq!(s.problem.auto_mesh, Some(1e-8));
    let s = Scene::parse(&scene("elements = \"auto\"\ntarget_error = 1e-6", "")).unwrap();
    assert_eq!(s.problem.auto_mesh, Some(1e-6));
    // Errors name the key.
    for (mesh, analysis, key) in [
        (
            "elements = 20\ntarget_error = 1e-6",
            "",
            "mesh.target_error",
        ),
        ("target_error = 1e-6", "", "mesh.target_error"),
        ("elements = \"fine\"", "", "mesh.elements"),
        (
            "elements = \"auto\"\ntarget_error = 0.0",
            "",
            "mesh.target_error",
        ),
        (
            "elements = \"auto\"\ntarget_error = 2.0",
            "",
            "mesh.target_error",
        ),
        (
            "elements = \"auto\"",
            "[analysis]\nkind = \"modal\"",
            "static analyses",
        ),
    ] {
        let err = Scene::parse(&scene(mesh, analysis))
            .unwrap_err()
            .to_string();
        assert!(err.contains(key), "{mesh}: {err}");
    }
    let dynamic =
        nonlinear(Theory::Enhanced, BasisKind::Hermite, 1e-8).analysis(Analysis::Dynamic {
            dt: 1e-4,
            t_end: 1e-3,
            rho_inf: 0.9,
            initial: enbeam::Initial::Rest,
            tolerance: 1e-8,
        });
    assert!(dynamic
        .solve()
        .unwrap_err()
        .to_string()
        .contains("static analyses"));
    let big = nonlinear(Theory::Enhanced, BasisKind::Hermite, 1e-8).elements(2000);
    assert!(big
        .solve()
        .unwrap_err()
        .to_string()
        .contains("mesh.elements"));

    // summary.json: the object with the three keys; null for a fixed mesh.
    let sol = Scene::parse(&scene("elements = \"auto\"", ""))
        .unwrap()
        .problem
        .solve()
        .unwrap();
    let j = enbeam::output::summary(&sol);
    let e = &j["error_estimate"];
    assert!(e["discretisation"].as_f64().unwrap() <= 1e-8);
    assert_eq!(e["meshes"], serde_json::json!([2, 4, 8]));
    assert!((e["order_observed"].as_f64().unwrap() - 4.0).abs() < 0.05);
    assert_eq!(e["stopped_by"], "target");
    assert_eq!(j["elements"], 8);
    let fixed = Scene::parse(&scene("elements = 8", ""))
        .unwrap()
        .problem
        .solve()
        .unwrap();
    assert!(enbeam::output::summary(&fixed)["error_estimate"].is_null());
}

/// The enhanced cantilever with a point moment `My = 50` at `s = 0.3` and a tip force.
fn interior_moment(start: usize, target: f64) -> Problem {
    Problem::new(L, sec())
        .elements_auto(target)
        .elements(start)
        .theory(Theory::Enhanced)
        .clamp(End::Start)
        .point_load(enbeam::PointLoad {
            s: 0.3,
            force: [0.0; 3],
            moment: [0.0, 50.0, 0.0],
            moment_kind: enbeam::MomentKind::Paper,
        })
        .tip_force([0.0, -500.0, 0.0])
}

#[test]
fn interior_point_moment_order_one_is_measured_and_used() {
    // A point moment makes the nonlinear solution's slope jump inside the beam: the tip
    // converges like h (measured 1.00 on meshes with a node at the load). Reference: 1280
    // elements (node at 0.3), whose error, extrapolated at order 1 from the measured
    // 3.5e-12 at 80 elements, is 2.2e-13: <= 7 % of the 3.4e-12 compared below.
    let reference = Problem {
        auto_mesh: None,
        elements: 1280,
        ..interior_moment(2, 1e-8)
    }
    .solve()
    .unwrap()
    .tip();
    let actual = |t: [f64; 4]| rel_disp(t, reference);

    // Starting at 10 elements (0.3 a node of every mesh): a stable order 1 replaces 4.
    let target = 1e-11;
    let (s, e) = run(&interior_moment(10, target));
    report("enhanced, point moment at a node", target, &e, &actual);
    assert_eq!(e.stopped_by, StopReason::Target);
    // 0.05: the observed orders are 1.002, 1.000.
    assert!((e.order_observed.unwrap() - 1.0).abs() < 0.05);
    assert!(s
        .message
        .as_deref()
        .unwrap()
        .contains("stable but below the expected 4"));
    let (est, act) = (e.discretisation.unwrap(), actual(s.tip()));
    assert!(
        act <= target && est <= 3.0 * act && act <= 3.0 * est,
        "{est:e} {act:e}"
    );

    // From 2 elements the load falls inside elements and the order is irregular (1.13,
    // 2.03, 0.07, ...): the pessimistic order-1 estimate must bound the actual error.
    for target in [1e-8, 1e-9] {
        let (s, e) = run(&interior_moment(2, target));
        report("enhanced, point moment between nodes", target, &e, &actual);
        assert_eq!(e.stopped_by, StopReason::Target);
        assert!(s
            .message
            .as_deref()
            .unwrap()
            .contains("order 1, pessimistic"));
        let (est, act) = (e.discretisation.unwrap(), actual(s.tip()));
        assert!(act <= est && est <= target, "{est:e} {act:e}");
    }
}
