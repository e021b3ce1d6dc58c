//! Newton's history in each load step of the default scene's loads on fine meshes: the
//! increments `|dq|/|q|`, the double-double refinements and the GMRES corrections of each
//! step, with the default floor iteration (`enbeam::solve::newton::FloorAcceleration`).
//!
//! `cargo run --release --example load_steps -- [--f64] [steps] [elements ...]`
//!
//! `--f64`: with the f64 tangent alone (`FloorAcceleration::dd_tangent` off; session 10's
//! default): without the low parts of the compensated scatter the later steps converge
//! linearly.
//!
//! Default: 1, 2 and 4 load steps on 20, 1000, 5000, 10^4 and 2*10^4 elements. It shows
//! where the iterations after the round-off floor go (docs/BENCHMARKS.md, "Session 10" and
//! "Session 11"): with the f64 tangent alone the first load step converges quadratically to
//! the floor on every mesh and the later ones (from the secant predictor) from about 1000
//! elements only linearly; with the default (the low parts on meshes above
//! `DD_TANGENT_FLOOR`) every step converges quadratically.

use std::time::Instant;

use enbeam::scene::Scene;
use enbeam::solve::newton::{roundoff_floor, set_floor_acceleration, FloorAcceleration};

fn main() -> enbeam::Result<()> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let (steps, ns): (Vec<usize>, Vec<usize>) = match args.split_first() {
        Some((&s, rest)) if !rest.is_empty() => (vec![s], rest.to_vec()),
        Some((&s, _)) => (vec![s], vec![20, 1000, 5000, 10_000, 20_000]),
        None => (vec![1, 2, 4], vec![20, 1000, 5000, 10_000, 20_000]),
    };
    if std::env::args().any(|a| a == "--f64") {
        set_floor_acceleration(FloorAcceleration {
            dd_tangent: false,
            ..FloorAcceleration::default()
        });
    }
    let text = include_str!("../scenes/default.toml");
    println!("| elements | floor | load steps (scene / taken) | solve [s] | step | iterations | after the floor | refinements | GMRES | increments |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for &n in &ns {
        for &s in &steps {
            let scene = text
                .replace("elements = 20", &format!("elements = {n}"))
                .replace("steps = 2", &format!("steps = {s}"));
            let p = Scene::parse(&scene)?.problem;
            let t0 = Instant::now();
            let sol = p.solve()?;
            let dt = t0.elapsed().as_secs_f64();
            let floor = roundoff_floor(&sol.disc);
            // Iterations after the first whose relative residual is at most max(tol, floor),
            // as in examples/newton_floor.rs (the scene's tolerance is 1e-10).
            let bound = floor.max(1e-10);
            for (k, st) in sol.steps.iter().enumerate() {
                let after = (1..st.residuals.len())
                    .find(|&i| st.residuals[i] <= bound)
                    .map_or(0, |i| st.iterations - i);
                let incs: Vec<String> = st.increments.iter().map(|v| format!("{v:.1e}")).collect();
                println!(
                    "| {n} | {floor:.1e} | {s} / {} | {dt:.3} | {} | {} | {after} | {} | {} | {} |",
                    sol.steps.len(),
                    k + 1,
                    st.iterations,
                    st.refinements,
                    st.refinements_gmres,
                    incs.join(" ")
                );
            }
        }
    }
    Ok(())
}
