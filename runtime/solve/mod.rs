//! Solvers: Newton with line search and adaptive load stepping (statics), generalized-alpha
//! (dynamics), the general eigenproblem of the linearised system (modal), and the stability
//! of the static load path (divergence and flutter, [`stability`]).

pub mod dd_residual;
pub mod dynamics;
pub mod gmres;
pub mod modal;
pub mod newton;
pub mod refine;
pub mod stability;

use std::time::Instant;

use crate::assembly::Discretization;
use crate::error::Result;
use crate::problem::{find_kernel, Analysis, Problem};
use crate::solution::{Solution, Timings};

/// Options that do not change the answer.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolveOptions {
    /// Show progress bars on stderr (only honoured when stderr is a terminal).
    pub progress: bool,
}

/// Solves a problem without progress output.
pub fn solve(p: &Problem) -> Result<Solution> {
    solve_with(p, SolveOptions::default())
}

/// Solves a problem: validates it, selects the variant, discretises and runs the analysis.
/// Non-convergence is reported in the solution (`converged = false`, last converged state).
/// With `p.auto_mesh` (static analyses) the mesh is refined until the estimated error of the
/// tip meets the target ([`refine::solve_auto`]).
pub fn solve_with(p: &Problem, opts: SolveOptions) -> Result<Solution> {
    if let Some(target) = p.auto_mesh {
        return refine::solve_auto(p, target, opts);
    }
    let t0 = Instant::now();
    p.validate()?;
    let variant = p.variant_name()?;
    if matches!(
        p.analysis,
        Analysis::Static { .. }
            | Analysis::Stability { .. }
            | Analysis::Modal {
                prestress: true,
                ..
            }
            | Analysis::Dynamic {
                initial: crate::problem::Initial::Static,
                ..
            }
    ) {
        p.check_restrained(p.is_3d()?)?;
    }
    let kernel = find_kernel(&variant)?;
    let disc = Discretization::new(p, kernel)?;
    let mut sol = Solution {
        variant: kernel.info().name.to_string(),
        analysis: p.analysis.name(),
        converged: false,
        message: None,
        criterion: String::new(),
        q: vec![0.0; disc.ndof],
        disc,
        load_factor: 0.0,
        steps: vec![],
        history: vec![],
        modes: vec![],
        critical: None,
        timings: Timings {
            setup: t0.elapsed().as_secs_f64(),
            ..Default::default()
        },
        validity: Default::default(),
        error_estimate: None,
    };
    let progress = opts.progress && std::io::IsTerminal::is_terminal(&std::io::stderr());
    match p.analysis {
        Analysis::Static {
            steps,
            tolerance,
            max_iterations,
        } => {
            newton::statics(&mut sol, p, steps, tolerance, max_iterations, progress)?;
        }
        Analysis::Dynamic {
            dt,
            t_end,
            rho_inf,
            initial,
            tolerance,
        } => {
            dynamics::run(
                &mut sol, p, dt, t_end, rho_inf, initial, tolerance, progress,
            )?;
        }
        Analysis::Modal {
            modes,
            prestress,
            tolerance,
        } => {
            modal::run(&mut sol, p, modes, prestress, tolerance)?;
        }
        Analysis::Stability {
            max_load_factor,
            steps,
            tolerance,
        } => {
            stability::run(&mut sol, max_load_factor, steps, tolerance, progress)?;
        }
    }
    if !matches!(p.analysis, Analysis::Modal { .. }) {
        sol.validity = crate::validity::assess(&sol, p);
    }
    sol.timings.total = t0.elapsed().as_secs_f64();
    Ok(sol)
}

/// A progress bar that is hidden unless requested.
pub(crate) fn bar(n: u64, on: bool, what: &str) -> indicatif::ProgressBar {
    if on {
        let b = indicatif::ProgressBar::new(n);
        if let Ok(style) = indicatif::ProgressStyle::with_template(&format!(
            "{what} {{bar:40}} {{pos}}/{{len}} {{msg}}"
        )) {
            b.set_style(style);
        }
        b
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// Euclidean norm.
pub(crate) fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}
