//! Newton at the residual's round-off floor (`enbeam::solve::newton::FloorAcceleration`):
//! on fine meshes the linear solves are refined with a double-double residual and the
//! iteration at the floor is the Anderson-accelerated chord iteration (Walker & Ni 2011);
//! coarse meshes (floor below the tolerance) are unchanged bit for bit.

use enbeam::assembly::{force_banded_lu, force_sparse_lu};
use enbeam::scene::Scene;
use enbeam::solution::StepReport;
use enbeam::solve::newton::{roundoff_floor, set_floor_acceleration, FloorAcceleration};
use enbeam::{Analysis, End, FieldsChoice, Problem, Section, Solution, TangentPrecision, Theory};

/// The previous behaviour: plain Newton at the floor, no refinement.
fn plain() -> FloorAcceleration {
    FloorAcceleration {
        window: 0,
        refine: 0,
        gmres: false,
        ..FloorAcceleration::default()
    }
}

/// The reference iteration: the defaults run to `|dq|/|q| <= increment_tol` on the increments
/// alone (no contraction estimate).
fn reference_settings(increment_tol: f64) -> FloorAcceleration {
    FloorAcceleration {
        increment_tol,
        estimate_floor: 0.0,
        ..FloorAcceleration::default()
    }
}

fn solve_with(p: &Problem, acc: FloorAcceleration) -> Solution {
    let before = set_floor_acceleration(acc);
    let sol = p.solve();
    set_floor_acceleration(before);
    sol.expect("solves")
}

/// [`solve_with`] with the banded LU instead of the block-tridiagonal one.
fn solve_banded_with(p: &Problem, acc: FloorAcceleration) -> Solution {
    let before = force_banded_lu(true);
    let sol = solve_with(p, acc);
    force_banded_lu(before);
    sol
}

/// The cantilever of `examples/scaling.rs` (one load step, tolerance 1e-8).
fn cantilever(n: usize, three_d: bool) -> Problem {
    let sec = Section::circle(2.1e11, 8.1e10, 7850.0, 0.01);
    let mut p = Problem::new(1.0, sec)
        .elements(n)
        .theory(Theory::Enhanced)
        .clamp(End::Start)
        .tip_force([0.0, -200.0, if three_d { -100.0 } else { 0.0 }])
        .analysis(Analysis::Static {
            steps: 1,
            tolerance: 1e-8,
            max_iterations: 30,
        });
    if three_d {
        p = p.fields(FieldsChoice::ThreeD).tip_moment([50.0, 0.0, 0.0]);
    }
    p
}

fn tip_diff(a: &Solution, b: &Solution) -> f64 {
    let (ta, tb) = (a.tip(), b.tip());
    let d: f64 = ta.iter().zip(&tb).map(|(x, y)| (x - y).powi(2)).sum();
    let s: f64 = tb.iter().map(|y| y * y).sum();
    (d / s).sqrt()
}

/// Iterations after the first whose relative residual is at most `max(tol, floor)`.
fn after_floor(sol: &Solution, tol: f64) -> usize {
    let bound = tol.max(roundoff_floor(&sol.disc));
    sol.steps.iter().map(|s| step_after_floor(s, bound)).sum()
}

/// [`after_floor`] of one step: its iterations after the first whose relative residual is at
/// most `bound` (0 if none is).
fn step_after_floor(s: &StepReport, bound: f64) -> usize {
    (1..s.residuals.len())
        .find(|&i| s.residuals[i] <= bound)
        .map_or(0, |i| s.iterations - i)
}

/// 10^4 Hermite elements (floor 4.4e-2): measured (examples/newton_floor.rs, session 6
/// defaults) 3D 3 iterations (2 after the floor) against 12 (11) before the floor phase
/// existed and 6 (5) in session 5, planar 3 (2) against 9 (8); the bounds leave one
/// iteration of margin. The tips: the plain iteration's and the new one's differ from the
/// reference (the new iteration to |dq|/|q| <= 1e-11) by ~2e-9 / 2.4e-11 in 3D and ~4e-10 /
/// 5e-12 planar, at the floor's precision (the plain iteration's tip with the banded against
/// faer's sparse LU: 2e-9 in 3D); the bound 1e-8 is a few times that. The plain iteration
/// runs with the banded LU: with the block-tridiagonal LU (factorised from both ends) it
/// stagnates at 10^4 3D elements and cuts its load step until it gives up (the plain
/// iteration at the floor depends on the LU's round-off, see `examples/newton_floor.rs`).
#[test]
fn fine_meshes_converge_in_few_iterations_at_the_floor() {
    for (three_d, max_total, max_after) in [(true, 4, 3), (false, 4, 3)] {
        let p = cantilever(10_000, three_d);
        let new = solve_with(&p, FloorAcceleration::default());
        let old = solve_banded_with(&p, plain());
        let reference = solve_with(&p, reference_settings(1e-11));
        assert!(new.converged && old.converged && reference.converged);
        let (its, after) = (new.newton_iterations(), after_floor(&new, 1e-8));
        assert!(
            its <= max_total && after <= max_after,
            "3D {three_d}: {its} iterations, {after} after the floor: {:?}",
            new.steps[0].increments
        );
        assert!(its < old.newton_iterations());
        assert!(new.steps[0].accelerated >= 1);
        let (dn, dp) = (tip_diff(&new, &reference), tip_diff(&old, &reference));
        assert!(
            dn <= 1e-8 && dp <= 1e-8,
            "3D {three_d}: tips {dn:e}, {dp:e}"
        );
    }
}

/// Below the floor (20 elements, tolerance 1e-8 above the floor 3.5e-10) nothing changes:
/// the same iterations and the same tip bit for bit.
/// The contraction estimate (`FloorAcceleration::estimate_floor`) at 5000 3D elements
/// (floor 5.6e-3), with the floor phase of session 5 (`start_increment` 0.5, `refine` 2,
/// where the estimate acts; with the defaults of session 6 the step already ends on its
/// increment 6.5e-9 after 2 iterations at the floor, with or without it): measured 2
/// iterations after the floor (increments 1.4e-2, 2.7e-8: a contraction of 2e-6 estimates the
/// error left at 5e-14) against 3 without it, the tip 1e-11 from the reference iterated to
/// |dq|/|q| <= 1e-11 on the increments alone; the bound 1e-9 is the floor's precision at this
/// mesh (the tips of two LUs differ by 1.4e-10, measured).
#[test]
fn the_contraction_estimate_ends_quadratic_steps_at_the_floor() {
    let p = cantilever(5000, true);
    let session5 = FloorAcceleration {
        start_increment: 0.5,
        refine: 2,
        ..FloorAcceleration::default()
    };
    let off = FloorAcceleration {
        estimate_floor: 0.0,
        ..session5
    };
    let new = solve_with(&p, session5);
    let without = solve_with(&p, off);
    let reference = solve_with(
        &p,
        FloorAcceleration {
            increment_tol: 1e-11,
            ..off
        },
    );
    assert!(new.converged && without.converged && reference.converged);
    let (after, after_without) = (after_floor(&new, 1e-8), after_floor(&without, 1e-8));
    assert!(
        after <= 2 && after < after_without,
        "{after} iterations after the floor with the estimate, {after_without} without: {:?}",
        new.steps[0].increments
    );
    let d = tip_diff(&new, &reference);
    assert!(d <= 1e-9, "tip {d:e} from the reference");
}

/// Solves the 3D cantilever of `n` elements with the default floor settings and with the
/// reference's (increments to 1e-11, no contraction estimate), and checks at most
/// `max_after` iterations after the floor and the tip within `tip_tol` of the reference.
fn check_floor_phase(n: usize, max_after: usize, tip_tol: f64) {
    let p = cantilever(n, true);
    let new = solve_with(&p, FloorAcceleration::default());
    let reference = solve_with(&p, reference_settings(1e-11));
    assert!(new.converged && reference.converged);
    let after = after_floor(&new, 1e-8);
    assert!(
        after <= max_after,
        "{after} iterations after the floor: {:?}",
        new.steps[0].increments
    );
    let d = tip_diff(&new, &reference);
    assert!(d <= tip_tol, "tip {d:e} from the reference");
}

/// The defaults (session 6: the floor phase from the first iterate at the floor, 4
/// double-double refinements a solve) at 7000 3D elements (floor 1.5e-2), where session 5's
/// took 4 iterations after the floor: measured 2 (increments 1.4e-2, then below 1e-8), the
/// tip 3.5e-12 from the reference; the bounds leave one iteration of margin, and 1e-9 is the
/// floor's precision here (the tips of the block and faer's sparse LU differ by ~1e-10).
#[test]
fn the_floor_phase_from_the_first_floor_iterate_takes_two_iterations() {
    check_floor_phase(7000, 3, 1e-9);
}

/// With faer's sparse LU (the path of non-banded patterns) the floor phase keeps session 5's
/// start and refinements (`FloorAcceleration::for_lu`): at 7000 3D elements measured 4
/// iterations after the floor and the tip 8.2e-12 from the reference (with the block LU's
/// settings 5, and 2e-8 off at 10^4); the bounds: one iteration of margin, and 1e-9 the
/// floor's precision here.
#[test]
fn the_sparse_lu_keeps_its_own_floor_settings() {
    let before = force_sparse_lu(true);
    check_floor_phase(7000, 5, 1e-9);
    force_sparse_lu(before);
}

#[test]
fn coarse_meshes_are_unchanged() {
    for three_d in [true, false] {
        let p = cantilever(20, three_d);
        let new = solve_with(&p, FloorAcceleration::default());
        let old = solve_with(&p, plain());
        assert_eq!(new.newton_iterations(), old.newton_iterations());
        assert_eq!(new.tip(), old.tip());
        assert_eq!(new.steps[0].accelerated, 0);
        // Nothing refined, so no refinement time (`Timings::refinement` is exactly zero).
        assert_eq!(new.steps.iter().map(|s| s.refinements).sum::<usize>(), 0);
        assert_eq!(new.timings.refinement, 0.0);
    }
}

/// The default scene (20 elements, tolerance 1e-10 below the floor 3.5e-10, so the
/// refinement is active): the same iterations, the tip to 1e-14 (measured 8e-17).
#[test]
fn default_scene_is_unchanged() {
    let text = include_str!("../../scenes/default.toml");
    let p = Scene::parse(text).expect("default scene").problem;
    let new = solve_with(&p, FloorAcceleration::default());
    let old = solve_with(&p, plain());
    assert!(new.converged);
    assert_eq!(new.newton_iterations(), old.newton_iterations());
    let d = tip_diff(&new, &old);
    assert!(d <= 1e-14, "{d:e}");
}

/// The default scene's loads on 10^4 elements without GMRES for the rejected corrections
/// (`FloorAcceleration::gmres` off): two load steps, the second starting at the
/// floor, where `eps cond` is near 1 for a right-hand side of round-off and the refinements do
/// not contract. Measured (session 7): 8 refinements in the first step, none rejected; in the
/// second 2, both rejected (the Newton solve's and the floor phase's first), before the step
/// stopped refining after a rejection (`FloorAcceleration::stop_refining_after_rejection`), 1
/// since. Once a refinement with the chord's factors is rejected no chord correction is
/// refined again, so even without the step's rule a step rejects at most one refinement per
/// factorisation: its Newton solves (`iterations - accelerated`) and at most two floor phases
/// (checked with the rule off). Without either rule the second step rejected 7, one per
/// iteration (3 is the bound here).
#[test]
fn rejected_refinements_are_not_repeated_with_the_chord_factors() {
    let text =
        include_str!("../../scenes/default.toml").replace("elements = 20", "elements = 10000");
    let p = Scene::parse(&text).expect("scene").problem;
    // Without GMRES for the corrections that do not contract (since session 9 they are
    // solved, not rejected: the next test).
    let no_gmres = FloorAcceleration {
        gmres: false,
        ..FloorAcceleration::default()
    };
    let sol = solve_with(&p, no_gmres);
    assert!(sol.converged);
    for s in &sol.steps {
        assert!(
            s.refinements_rejected <= 1,
            "the step stops refining after a rejection"
        );
    }
    let sol = solve_with(
        &p,
        FloorAcceleration {
            stop_refining_after_rejection: false,
            ..no_gmres
        },
    );
    assert!(sol.converged);
    assert!(sol.steps.iter().map(|s| s.refinements).sum::<usize>() > 0);
    for (k, s) in sol.steps.iter().enumerate() {
        let factorisations = s.iterations - s.accelerated + 2;
        assert!(
            s.refinements_rejected <= factorisations.min(s.refinements),
            "step {k}: {} of {} refinements rejected, {} iterations, {} accelerated",
            s.refinements_rejected,
            s.refinements,
            s.iterations,
            s.accelerated
        );
    }
    // The scene exercises the rule: its second step meets rejections.
    assert!(sol.steps.len() == 2 && sol.steps[1].refinements_rejected >= 1);
}

/// The default scene's loads on 10^4 elements, where `eps cond_1(D K D)` is 26 (1.15e17,
/// docs/BENCHMARKS.md, "Session 9") and the refinements of the second step's corrections do
/// not contract: GMRES preconditioned with the same factors solves those corrections
/// (`FloorAcceleration::gmres`, on by default). Measured (session 9): without it the second
/// step rejects its first refinement and takes 7 iterations; with it no refinement is
/// rejected, 4 GMRES corrections, 4 iterations. The tips against the reference (iterated to
/// `|dq|/|q| <= 1e-12`, with GMRES): 2.2e-11 with GMRES, 5e-10 without. The bounds: at most 5
/// iterations in the step (one of margin), fewer than without GMRES, and the tip within 1e-10
/// of the reference (5x the measured 2.2e-11, the floor's precision here) and closer to it
/// than without GMRES.
#[test]
fn gmres_solves_the_corrections_the_refinement_rejects() {
    let text =
        include_str!("../../scenes/default.toml").replace("elements = 20", "elements = 10000");
    let p = Scene::parse(&text).expect("scene").problem;
    let with = solve_with(&p, FloorAcceleration::default());
    let without = solve_with(
        &p,
        FloorAcceleration {
            gmres: false,
            ..FloorAcceleration::default()
        },
    );
    let reference = solve_with(&p, reference_settings(1e-12));
    assert!(with.converged && without.converged && reference.converged);
    assert_eq!(with.steps.len(), 2);
    let (s, s0) = (&with.steps[1], &without.steps[1]);
    assert!(s0.refinements_rejected >= 1, "the scene needs GMRES");
    assert_eq!(s.refinements_rejected, 0);
    assert!(s.refinements_gmres >= 1);
    assert!(
        s.iterations <= 5 && s.iterations < s0.iterations,
        "{} iterations with GMRES, {} without",
        s.iterations,
        s0.iterations
    );
    let (d, d0) = (tip_diff(&with, &reference), tip_diff(&without, &reference));
    assert!(
        d <= 1e-10 && d < d0,
        "tips {d:e} (GMRES), {d0:e} from the reference"
    );
    // The refinement's time is reported as a part of the linear time (`Timings::refinement`,
    // summary.json `refinement_s`): positive where refinements ran, never above the whole.
    for sol in [&with, &without] {
        let t = sol.timings;
        assert!(
            t.refinement > 0.0 && t.refinement <= t.linear,
            "refinement {} s of linear {} s",
            t.refinement,
            t.linear
        );
    }
}

/// The double-double tangent (the compensated scatter's low parts, `FloorAcceleration::
/// dd_tangent`, on by default on this mesh) on the default scene's loads at 10^4 elements (two
/// load steps): measured (session 11, `examples/load_steps.rs`) 3 + 2 iterations, increments
/// 1.0, 4.2e-3, 3.2e-10 and 4.2e-3, 6.7e-10 (as the 20-element scene's), so 2 and 1 after the
/// floor; with the f64 tangent alone 3 + 4 (the second step linear: 4.0e-3, 2.5e-4, 3.0e-6,
/// 1.5e-9). The bounds: the 2 iterations after the floor in each step, and the f64
/// run's second step above them (so the test fails if the low parts stop acting). The tips:
/// 2e-11 apart measured; 1e-9 is the floor's precision at 10^4 elements (the tips of the
/// block and faer's sparse LU differ by up to ~2e-9 there). `[analysis] tangent = "f64"`
/// gives the f64 run's bits, and "double-double" the default's.
#[test]
fn the_double_double_tangent_keeps_later_load_steps_quadratic() {
    let text =
        include_str!("../../scenes/default.toml").replace("elements = 20", "elements = 10000");
    let p = Scene::parse(&text).expect("scene").problem;
    let dd = solve_with(&p, FloorAcceleration::default());
    let f64_tangent = solve_with(
        &p,
        FloorAcceleration {
            dd_tangent: false,
            ..FloorAcceleration::default()
        },
    );
    let by_key =
        |t: TangentPrecision| solve_with(&p.clone().tangent(t), FloorAcceleration::default()).q;
    assert!(by_key(TangentPrecision::F64) == f64_tangent.q);
    assert!(by_key(TangentPrecision::DoubleDouble) == dd.q);
    assert!(dd.converged && f64_tangent.converged);
    assert_eq!(dd.steps.len(), 2);
    let bound = 1e-10f64.max(roundoff_floor(&dd.disc));
    let after = |s: &StepReport| step_after_floor(s, bound);
    for (k, s) in dd.steps.iter().enumerate() {
        assert!(
            after(s) <= 2,
            "step {k}: {} after the floor: {:?}",
            after(s),
            s.increments
        );
    }
    assert!(
        after(&f64_tangent.steps[1]) > 2,
        "the f64 tangent's second step: {:?}",
        f64_tangent.steps[1].increments
    );
    let d = tip_diff(&dd, &f64_tangent);
    assert!(d <= 1e-9, "tips {d:e} apart");
}

/// The default scene's loads on 10^4 elements in mm, N and MPa instead of SI (lengths x 1000,
/// moduli x 1e-6, the moment in N mm): the same physics, other magnitudes of the dofs. Measured
/// (session 11): before `GMRES_CONTRACTION` the first step's second correction contracted by
/// only 0.49 a refinement, was left 8e-5 inexact, and the step took 4 iterations (3 after the
/// floor) where SI takes 3; now 3 + 2 in both, the tips 2e-11 apart (relative, after the
/// unit change). The bounds: the 2 iterations after the floor in each step, and the
/// tips within 1e-9 (the floor's precision at 10^4 elements, as above).
#[test]
fn the_floor_iteration_does_not_depend_on_the_units() {
    let si_text =
        include_str!("../../scenes/default.toml").replace("elements = 20", "elements = 10000");
    let mm_text = si_text
        .replace("length = 1.0", "length = 1000.0")
        .replace("E = 2.1e11", "E = 2.1e5")
        .replace("G = 8.1e10", "G = 8.1e4")
        .replace("rho = 7850.0", "rho = 7.85e-9")
        .replace("radius = 0.01", "radius = 10.0")
        .replace(
            "moment = [100.0, 0.0, 0.0]",
            "moment = [100000.0, 0.0, 0.0]",
        );
    assert_ne!(si_text, mm_text);
    let si = solve_with(
        &Scene::parse(&si_text).expect("scene").problem,
        FloorAcceleration::default(),
    );
    let mm = solve_with(
        &Scene::parse(&mm_text).expect("scene").problem,
        FloorAcceleration::default(),
    );
    assert!(si.converged && mm.converged);
    let bound = 1e-10f64.max(roundoff_floor(&mm.disc));
    for (k, s) in mm.steps.iter().enumerate() {
        let after = step_after_floor(s, bound);
        assert!(
            after <= 2,
            "mm, step {k}: {after} after the floor: {:?}",
            s.increments
        );
    }
    let (a, b) = (si.tip(), mm.tip());
    let d = (b[2] / 1000.0 - a[2]).abs() / a[2].abs();
    assert!(d <= 1e-9, "tips {} m and {} mm: {d:e} apart", a[2], b[2]);
}
