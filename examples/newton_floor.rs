//! Newton at the residual's round-off floor: iterations after the floor, total iterations,
//! wall time of the solve and the tip's difference from a reference, for the plain Newton
//! iteration (the previous behaviour) and the Anderson-accelerated chord iteration at the
//! floor (Walker & Ni 2011, `enbeam::solve::newton::FloorAcceleration`).
//!
//! `cargo run --release --example newton_floor -- [--sweep] [elements ...]`
//!
//! Problems as in `examples/scaling.rs` (steel cantilever, enhanced theory, one load step,
//! tolerance 1e-8), 3D and planar, default 1000, 5000, 10000 and 20000 elements, then the
//! default scene (20 elements, tolerance 1e-10, 2 load steps) and its loads on 10^4 and 2*10^4
//! elements, with and without GMRES for the refinements that do not contract
//! (`FloorAcceleration::gmres`) and with the tangent in double-double (the default on
//! meshes above `DD_TANGENT_FLOOR`) or in f64 alone (`FloorAcceleration::dd_tangent`). The reference tip is the
//! default iteration run to `|dq|/|q| <= 1e-11` on the increments alone (no contraction
//! estimate); the floor's precision is the tip's difference between the block and faer's
//! sparse LU (both accelerated; the sparse LU with its own start and refinements,
//! `FloorAcceleration::for_lu`). `--sweep` adds the windows m = 1..5 of the chord map, the
//! Newton map (a new tangent at each iterate), session 5's start and refinements, and 1, 3, 8
//! and 16 refinements.

use std::time::Instant;

use enbeam::assembly::force_sparse_lu;
use enbeam::scene::Scene;
use enbeam::solve::newton::{roundoff_floor, set_floor_acceleration, FloorAcceleration};
use enbeam::{Analysis, End, FieldsChoice, Problem, Section, Solution, Theory};

/// One run: the solution and its wall time.
fn run(p: &Problem, acc: FloorAcceleration, sparse: bool) -> enbeam::Result<(Solution, f64)> {
    let before = set_floor_acceleration(acc);
    let lu_before = force_sparse_lu(sparse);
    let t0 = Instant::now();
    let sol = p.solve();
    let dt = t0.elapsed().as_secs_f64();
    force_sparse_lu(lu_before);
    set_floor_acceleration(before);
    Ok((sol?, dt))
}

/// `|tip_a - tip_b| / |tip_b|` over `[u, v, w, gamma]`.
fn tip_diff(a: &Solution, b: &Solution) -> f64 {
    let (ta, tb) = (a.tip(), b.tip());
    let d: f64 = ta.iter().zip(&tb).map(|(x, y)| (x - y).powi(2)).sum();
    let s: f64 = tb.iter().map(|y| y * y).sum();
    (d / s.max(1e-300)).sqrt()
}

/// Iterations after the first one whose relative residual is at most `max(tol, floor)`
/// (summed over the load steps; steps that never reach it count 0).
fn after_floor(sol: &Solution, tol: f64) -> usize {
    let bound = tol.max(roundoff_floor(&sol.disc));
    sol.steps
        .iter()
        .filter(|s| s.converged)
        .map(
            |s| match (1..s.residuals.len()).find(|&i| s.residuals[i] <= bound) {
                Some(i) => s.iterations - i,
                None => 0,
            },
        )
        .sum()
}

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
            max_iterations: 60,
        });
    if three_d {
        p = p.fields(FieldsChoice::ThreeD).tip_moment([50.0, 0.0, 0.0]);
    }
    p
}

fn main() -> enbeam::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sweep = args.iter().any(|a| a == "--sweep");
    let mut ns: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    if ns.is_empty() {
        ns = vec![1000, 5000, 10_000, 20_000];
    }
    // The previous behaviour: plain Newton at the floor, no refinement.
    let plain = FloorAcceleration {
        window: 0,
        refine: 0,
        gmres: false,
        ..FloorAcceleration::default()
    };
    let d = FloorAcceleration::default();
    let reference = FloorAcceleration {
        increment_tol: 1e-11,
        estimate_floor: 0.0,
        ..d
    };
    let v = |name: &str, acc: FloorAcceleration, sparse: bool| (name.to_string(), acc, sparse);
    let mut variants = vec![
        v("new (default)", d, false),
        v(
            "new with the f64 tangent alone (session 10)",
            FloorAcceleration {
                dd_tangent: false,
                ..d
            },
            false,
        ),
        v(
            "new without GMRES (session 8)",
            FloorAcceleration {
                gmres: false,
                dd_tangent: false,
                ..d
            },
            false,
        ),
        v("new, sparse LU", d, true),
        v("plain, sparse LU", plain, true),
    ];
    if sweep {
        variants.extend([
            v(
                "dd refinement only (no Anderson)",
                FloorAcceleration { window: 0, ..d },
                false,
            ),
            v(
                "dd refinement, Newton map + Anderson m=3",
                FloorAcceleration { chord: false, ..d },
                false,
            ),
            v(
                "dd refinement, Newton map, no Anderson",
                FloorAcceleration {
                    window: 0,
                    chord: false,
                    ..d
                },
                false,
            ),
            v(
                "dd refinement, chord + Anderson m=1",
                FloorAcceleration { window: 1, ..d },
                false,
            ),
            v(
                "dd refinement, chord + Anderson m=5",
                FloorAcceleration { window: 5, ..d },
                false,
            ),
            v(
                "new, start at the first floor iterate (refine 2)",
                FloorAcceleration {
                    start_increment: f64::INFINITY,
                    refine: 2,
                    ..d
                },
                false,
            ),
            v(
                "session 5: start at inc <= 0.5, refine 2",
                FloorAcceleration {
                    start_increment: 0.5,
                    refine: 2,
                    ..d
                },
                false,
            ),
            v("new, refine 8", FloorAcceleration { refine: 8, ..d }, false),
            v(
                "new, refine 16",
                FloorAcceleration { refine: 16, ..d },
                false,
            ),
            v(
                "dd refinement x1",
                FloorAcceleration { refine: 1, ..d },
                false,
            ),
            v(
                "dd refinement x3",
                FloorAcceleration { refine: 3, ..d },
                false,
            ),
            v(
                "dd refinement at the floor phase only",
                FloorAcceleration {
                    refine_all: false,
                    ..d
                },
                false,
            ),
            v(
                "Anderson m=3 chord only (no refinement)",
                FloorAcceleration { refine: 0, ..d },
                false,
            ),
            v(
                "Anderson m=3 Newton map only (no refinement)",
                FloorAcceleration {
                    refine: 0,
                    chord: false,
                    ..d
                },
                false,
            ),
        ]);
    }
    println!("| case | elements | floor | variant | converged | iterations after floor | total iterations | accelerated | solve [s] | tip vs reference | tip vs plain | increments |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for three_d in [true, false] {
        for &n in &ns {
            let p = cantilever(n, three_d);
            let case = if three_d { "3D" } else { "planar" };
            let (rsol, rt) = run(&p, reference, false)?;
            let (psol, pt) = run(&p, plain, false)?;
            let fl = roundoff_floor(&rsol.disc);
            let row = |name: &str, sol: &Solution, dt: f64| {
                let case = Case {
                    case,
                    n,
                    floor: fl,
                    tol: 1e-8,
                };
                print_row(&case, name, sol, dt, Some(&rsol), &psol);
            };
            row("reference: new to |dq|/|q| <= 1e-11", &rsol, rt);
            row("plain (previous)", &psol, pt);
            for (name, acc, sparse) in &variants {
                let (sol, dt) = run(&p, *acc, *sparse)?;
                row(name, &sol, dt);
            }
        }
    }
    // The default scene (20 elements): unchanged.
    let text = include_str!("../scenes/default.toml");
    let p = Scene::parse(text)?.problem;
    let (a, at) = run(&p, plain, false)?;
    let (b, bt) = run(&p, d, false)?;
    let fl = roundoff_floor(&b.disc);
    let case = Case {
        case: "default scene",
        n: 20,
        floor: fl,
        tol: 1e-10,
    };
    for (name, sol, dt) in [("plain (previous)", &a, at), ("new (default)", &b, bt)] {
        print_row(&case, name, sol, dt, None, &a);
    }
    // The default scene's loads on 10^4 and 2*10^4 elements (two load steps, the second
    // starting at the floor): the case of `FloorAcceleration::gmres`. "vs plain" is against
    // the default without GMRES here.
    for n in [10_000, 20_000] {
        let text = text.replace("elements = 20", &format!("elements = {n}"));
        let p = Scene::parse(&text)?.problem;
        let no_gmres = FloorAcceleration {
            gmres: false,
            dd_tangent: false,
            ..d
        };
        let f64_tangent = FloorAcceleration {
            dd_tangent: false,
            ..d
        };
        let (rsol, rt) = run(&p, reference, false)?;
        let (a, at) = run(&p, no_gmres, false)?;
        let (b, bt) = run(&p, d, false)?;
        let (c, ct) = run(&p, f64_tangent, false)?;
        let fl = roundoff_floor(&b.disc);
        let case = Case {
            case: "default scene's loads",
            n,
            floor: fl,
            tol: 1e-10,
        };
        for (name, sol, dt) in [
            ("reference: new to |dq|/|q| <= 1e-11", &rsol, rt),
            ("new without GMRES (session 8)", &a, at),
            ("new (default)", &b, bt),
            ("new with the f64 tangent alone (session 10)", &c, ct),
        ] {
            let name = format!("{name} ({} load steps)", sol.steps.len());
            print_row(&case, &name, sol, dt, Some(&rsol), &a);
        }
    }
    Ok(())
}

/// What a row of the table is about: its problem, mesh, round-off floor, and the tolerance
/// that `after_floor` counts from.
struct Case<'a> {
    case: &'a str,
    n: usize,
    floor: f64,
    tol: f64,
}

/// One row of the table: `sol` (variant `name`, `dt` seconds) against `reference` (`-` where
/// there is none) and `base` (the "tip vs plain" column).
fn print_row(
    c: &Case<'_>,
    name: &str,
    sol: &Solution,
    dt: f64,
    reference: Option<&Solution>,
    base: &Solution,
) {
    let vs_ref = reference.map_or("-".to_string(), |r| format!("{:.1e}", tip_diff(sol, r)));
    println!(
        "| {} | {} | {:.1e} | {name} | {} | {} | {} | {} | {dt:.4} | {vs_ref} | {:.1e} | {} |",
        c.case,
        c.n,
        c.floor,
        sol.converged,
        after_floor(sol, c.tol),
        sol.newton_iterations(),
        sol.steps.iter().map(|s| s.accelerated).sum::<usize>(),
        tip_diff(sol, base),
        incs(sol)
    );
}

/// The increments of all steps, `;` between steps.
fn incs(sol: &Solution) -> String {
    sol.steps
        .iter()
        .map(|s| {
            s.increments
                .iter()
                .map(|v| format!("{v:.1e}"))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect::<Vec<_>>()
        .join("; ")
}
