//! The solver's shortcuts against the long way: the linear theory without load steps or
//! Newton (against the Hermite-exact cantilever and the naive theory's small-load limit),
//! the residual-only check of a predicted-converged step and the chord finish of a load step
//! (same answers as full Newton steps), and the refusal of a mesh whose residual is round-off
//! through and through.

use enbeam::solve::newton::set_chord_finish;
use enbeam::{Analysis, End, Problem, Section, Theory};

fn sec() -> Section {
    Section::rectangle(2.1e11, 8.1e10, 7850.0, 0.02, 0.01)
}

#[test]
fn linear_theory_is_one_factorisation_and_exact() {
    // Tip force and torque on a cantilever: Hermite cubics hold the exact cubic and the
    // linear twist, so the tip is P L^3 / (3 E I) and T L / (G (Iy + Iz)) to round-off
    // (1e-12 relative: cond ~ (L/h)^4 = 1e5 at 16 elements times eps, with margin).
    let (l, p, t) = (1.7, -35.0, 4.0);
    let s = sec();
    let sol = Problem::new(l, s)
        .elements(16)
        .theory(Theory::Linear)
        .clamp(End::Start)
        .tip_force([0.0, p, 2.0 * p])
        .tip_moment([t, 0.0, 0.0])
        .analysis(Analysis::Static {
            steps: 10,
            tolerance: 1e-12,
            max_iterations: 30,
        })
        .solve()
        .unwrap();
    assert!(sol.converged);
    // One step (the 10 load steps are not taken), one or two solves with one tangent.
    assert_eq!(sol.steps.len(), 1);
    assert!(sol.steps[0].iterations <= 2, "{:?}", sol.steps[0]);
    let tip = sol.tip();
    let v = p * l.powi(3) / (3.0 * s.e * s.iz);
    let w = 2.0 * p * l.powi(3) / (3.0 * s.e * s.iy);
    let g = t * l / (s.g * (s.iy + s.iz));
    for (got, want) in [(tip[1], v), (tip[2], w), (tip[3], g)] {
        assert!((got / want - 1.0).abs() < 1e-12, "{got} vs {want}");
    }
}

/// The default scene solved with the chord finish on or off, and the same scene at a
/// tolerance so tight that every step is a full Newton step with the tangent (1e-14 is below
/// the prediction threshold of any step here, and below what a chord step is allowed to stop
/// at).
fn default_scene_with(chord: bool) -> (enbeam::Solution, enbeam::Solution) {
    let scene =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.toml"))
            .unwrap();
    let p = enbeam::scene::Scene::parse(&scene).unwrap().problem;
    let before = set_chord_finish(chord);
    let sol = p.solve().unwrap();
    set_chord_finish(before);
    let tight = Problem {
        analysis: Analysis::Static {
            steps: 2,
            tolerance: 1e-14,
            max_iterations: 40,
        },
        ..p.clone()
    };
    (sol, tight.solve().unwrap())
}

/// Both meet their tolerance, so the tips agree to the looser one's residual, 1e-10
/// relative, times the tangent's condition in the tip's direction (measured agreement 1e-13).
fn assert_same_tip(sol: &enbeam::Solution, ref_sol: &enbeam::Solution) {
    let (a, b) = (sol.tip(), ref_sol.tip());
    let m = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for k in 0..4 {
        assert!((a[k] - b[k]).abs() <= 1e-9 * m, "{a:?} vs {b:?}");
    }
}

#[test]
fn residual_only_check_gives_the_newton_answer() {
    // Without the chord finish, the default scene's enhanced solve takes its last step with
    // a residual-only check.
    let (sol, ref_sol) = default_scene_with(false);
    assert!(sol.converged);
    let checks: usize = sol.steps.iter().map(|s| s.residual_only_checks).sum();
    assert!(checks >= 1, "no residual-only check: {:?}", sol.steps);
    assert_eq!(sol.steps.iter().map(|s| s.chord).sum::<usize>(), 0);
    assert_same_tip(&sol, &ref_sol);
}

#[test]
fn chord_finish_gives_the_newton_answer() {
    // With it (the default), each load step ends with chord steps (the factors of the last
    // tangent, residual-only assemblies): measured one per step, 1.5e-6 -> 6e-12, with the
    // same iteration count as Newton (5).
    let (sol, ref_sol) = default_scene_with(true);
    assert!(sol.converged);
    for s in &sol.steps {
        assert!(s.chord >= 1, "no chord step: {s:?}");
    }
    assert!(sol.newton_iterations() <= 5, "{:?}", sol.steps);
    assert_same_tip(&sol, &ref_sol);
}

/// The chord finish acts only where the round-off floor estimate is at most 10x the
/// tolerance (`CHORD_FLOOR_TO_TOL`): the default scene on 64 elements (floor estimate 1.2e-8)
/// at its tolerance 1e-10 keeps plain Newton (the chord would end at the actual floor, 5e-10,
/// above the tolerance), and at tolerance 1e-7 takes the chord finish. Either way the answer
/// is Newton's: tips against the chord-off solve within 10x the tolerance times the tip's
/// scale (the tip error of a converged solve is the tolerance times the tangent's condition
/// in the tip's direction; measured: the same bits at 1e-10, where neither takes the chord,
/// and 1.7e-6 of the bound at 1e-7).
#[test]
fn chord_finish_acts_only_where_the_tolerance_is_reachable() {
    let scene =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.toml"))
            .unwrap();
    let base = enbeam::scene::Scene::parse(&scene)
        .unwrap()
        .problem
        .elements(64);
    for (tol, chord_expected) in [(1e-10, false), (1e-7, true)] {
        let p = Problem {
            analysis: Analysis::Static {
                steps: 2,
                tolerance: tol,
                max_iterations: 40,
            },
            ..base.clone()
        };
        let with = p.solve().unwrap();
        let before = set_chord_finish(false);
        let without = p.solve().unwrap();
        set_chord_finish(before);
        assert!(with.converged && without.converged);
        let chord: usize = with.steps.iter().map(|s| s.chord).sum();
        assert_eq!(
            chord > 0,
            chord_expected,
            "tolerance {tol:e}: {:?}",
            with.steps
        );
        assert!(with.newton_iterations() <= without.newton_iterations() + 1);
        let (a, b) = (with.tip(), without.tip());
        let m = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for k in 0..4 {
            assert!(
                (a[k] - b[k]).abs() <= 10.0 * tol * m,
                "tolerance {tol:e}: {a:?} vs {b:?}"
            );
        }
    }
}

#[test]
fn a_mesh_at_the_round_off_floor_is_refused_at_once() {
    // 2e5 Hermite elements: 200 eps (L/h)^3 = 360 > 1, no residual could be judged.
    let sol = Problem::new(1.0, Section::circle(2.1e11, 8.1e10, 7850.0, 0.01))
        .elements(200_000)
        .theory(Theory::Enhanced)
        .clamp(End::Start)
        .tip_force([0.0, -10.0, 0.0])
        .solve()
        .unwrap();
    assert!(!sol.converged);
    assert_eq!(sol.load_factor, 0.0);
    let m = sol.message.unwrap();
    assert!(m.contains("too fine for double precision"), "{m}");
    assert!(sol.steps.is_empty());
}

#[test]
fn long_linear_run_ends_exactly_at_t_end_and_factorises_once() {
    // 2e4 steps of a non-dyadic dt (1/3 ms): time counted in steps, not summed, so the run
    // ends at t_end without a sliver step; the linear theory's iteration matrix is factorised
    // once for the whole run (every step: residual-only assemblies and triangular solves).
    use enbeam::Initial;
    let dt = 1e-3 / 3.0;
    let n = 20_000;
    let sol = Problem::new(1.0, Section::circle(2.1e11, 8.1e10, 7850.0, 0.01))
        .elements(4)
        .theory(Theory::Linear)
        .clamp(End::Start)
        .tip_force([0.0, -10.0, 0.0])
        .analysis(Analysis::Dynamic {
            dt,
            t_end: n as f64 * dt,
            rho_inf: 0.8,
            initial: Initial::Static,
            tolerance: 1e-10,
        })
        .solve()
        .unwrap();
    assert!(sol.converged, "{:?}", sol.message);
    assert_eq!(sol.history.len(), n + 1);
    let last = sol.history.last().unwrap().t;
    // t = 20000 * dt computed as one product: within an ulp of t_end.
    assert!(
        (last - n as f64 * dt).abs() <= 4.0 * f64::EPSILON * last,
        "{last}"
    );
    // One or two solves a step (the first residual check, a refinement now and then).
    let iters: usize = sol.steps.iter().map(|s| s.iterations).sum();
    assert!(iters <= 2 * n, "{iters}");
}

#[test]
fn a_coarse_slender_rod_warns_of_membrane_locking() {
    // L / r = 1e4 (r = 1e-4 for L = 1): the fit 1.2e-5 (L/r)^2 / N^6 gives 1.9e-5 at 20
    // elements (measured tip error 1.8e-5, docs/RELIABILITY.md) and 7e-11 at 160.
    let run = |n: usize| {
        Problem::new(1.0, Section::circle(2.1e11, 8.1e10, 7850.0, 1e-4))
            .elements(n)
            .theory(Theory::Rod)
            .clamp(End::Start)
            .tip_force([0.0, 0.0, -1e-9])
            .solve()
            .unwrap()
    };
    let coarse = run(20);
    assert!(coarse.converged);
    let w = coarse.validity.warnings.join(" | ");
    assert!(
        w.contains("membrane locking") && w.contains("at least 33 elements"),
        "{w}"
    );
    let fine = run(160);
    assert!(
        !fine.validity.warnings.iter().any(|w| w.contains("locking")),
        "{:?}",
        fine.validity.warnings
    );
}
