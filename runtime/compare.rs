//! `enbeam compare`: one scene under several theories, each answer's distance from the
//! geometrically exact rod.
//!
//! Every theory solves the same mesh, boundary conditions and loads; the loads (point
//! forces and moments, distributed loads, gravity, the load function and prescribed
//! boundary values: everything a static load factor scales) are multiplied by each factor of
//! the sweep. The reference is theory `rod`, solved at every factor. Relative errors are
//! `|x - x_rod| / |x_rod|` per tip quantity and `|d - d_rod| / |d_rod|` for the tip
//! displacement vector `d = [u, v, w]`; undefined (`None`, JSON `null`) where the
//! reference is zero or either solve did not converge. A theory that fails is a row with
//! `converged = false`, never an abort.

use std::sync::Arc;
use std::time::Instant;

use crate::error::{invalid, Result};
use crate::problem::{Analysis, Problem, Theory};

/// The reference theory of every comparison.
pub const REFERENCE: Theory = Theory::Rod;

/// Relative errors of one answer against the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    /// `|u - u_rod| / |u_rod|`.
    pub u: Option<f64>,
    /// `|v - v_rod| / |v_rod|`.
    pub v: Option<f64>,
    /// `|w - w_rod| / |w_rod|`.
    pub w: Option<f64>,
    /// `|gamma - gamma_rod| / |gamma_rod|`.
    pub gamma: Option<f64>,
    /// `|d - d_rod| / |d_rod|`, `d = [u, v, w]`.
    pub disp_vector: Option<f64>,
}

/// One row of a comparison: a theory at a load factor.
#[derive(Clone, Debug)]
pub struct CompareRow {
    /// The theory.
    pub theory: Theory,
    /// The sweep factor the loads were multiplied by.
    pub load_factor: f64,
    /// Whether the solve converged to the full (scaled) load.
    pub converged: bool,
    /// `[u, v, w, gamma]` at `s = L` (of the last converged state when not converged).
    pub tip: [f64; 4],
    /// Relative errors against the rod at the same factor.
    pub error: Errors,
    /// The kernel variant that ran.
    pub variant: String,
    /// Validity warnings of the answer.
    pub warnings: Vec<String>,
    /// Why the solve failed, if it did.
    pub message: Option<String>,
    /// Wall time of the solve (s).
    pub seconds: f64,
}

/// A whole comparison.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// Rows, theory-major in the order asked, then by load factor.
    pub rows: Vec<CompareRow>,
    /// Wall time of everything (s).
    pub seconds: f64,
}

/// The problem with every load multiplied by `k`.
pub fn scaled(p: &Problem, k: f64) -> Problem {
    let mut q = p.clone();
    for l in &mut q.point_loads {
        l.force = l.force.map(|x| k * x);
        l.moment = l.moment.map(|x| k * x);
    }
    q.distributed = q.distributed.map(|x| k * x);
    q.distributed_torque *= k;
    q.gravity *= k;
    for c in &mut q.constraints {
        c.value *= k;
    }
    if let Some(f) = p.load_fn.clone() {
        q.load_fn = Some(Arc::new(move |s| f(s).map(|x| k * x)));
    }
    q
}

fn rel(x: f64, r: f64) -> Option<f64> {
    (r != 0.0 && x.is_finite() && r.is_finite()).then(|| (x - r).abs() / r.abs())
}

/// The relative errors of `tip` against `reference`.
pub fn errors(tip: [f64; 4], reference: [f64; 4]) -> Errors {
    let d: f64 = (0..3).map(|i| (tip[i] - reference[i]).powi(2)).sum::<f64>();
    let n: f64 = (0..3).map(|i| reference[i].powi(2)).sum::<f64>();
    Errors {
        u: rel(tip[0], reference[0]),
        v: rel(tip[1], reference[1]),
        w: rel(tip[2], reference[2]),
        gamma: rel(tip[3], reference[3]),
        disp_vector: (n > 0.0 && d.is_finite()).then(|| (d / n).sqrt()),
    }
}

fn solve_row(p: &Problem, theory: Theory, k: f64) -> CompareRow {
    let t0 = Instant::now();
    let q = scaled(p, k).theory(theory);
    let mut row = CompareRow {
        theory,
        load_factor: k,
        converged: false,
        tip: [f64::NAN; 4],
        error: Errors::default(),
        variant: String::new(),
        warnings: vec![],
        message: None,
        seconds: 0.0,
    };
    match q.solve() {
        Ok(sol) => {
            row.converged = sol.converged;
            row.tip = sol.tip();
            row.variant = sol.variant.clone();
            row.warnings = sol.validity.warnings.clone();
            row.message = if sol.converged { None } else { sol.message };
        }
        Err(e) => row.message = Some(e.to_string()),
    }
    row.seconds = t0.elapsed().as_secs_f64();
    row
}

/// Solves `p` (a static problem) under each theory at each load factor and measures the
/// distance from the rod. The rod is solved at every factor even when not listed.
pub fn compare(p: &Problem, theories: &[Theory], sweep: &[f64]) -> Result<Comparison> {
    let t0 = Instant::now();
    if !matches!(p.analysis, Analysis::Static { .. }) {
        return Err(invalid(format!(
            "`analysis.kind` = \"{}\": compare solves static problems only; use kind = \"static\"",
            p.analysis.name()
        )));
    }
    if theories.is_empty() {
        return Err(invalid("`--theories` lists no theory"));
    }
    if sweep.is_empty() || sweep.iter().any(|k| !(k.is_finite() && *k > 0.0)) {
        return Err(invalid(format!(
            "`--sweep` must list positive finite load factors, got {sweep:?}"
        )));
    }
    p.validate()?;
    let reference: Vec<CompareRow> = sweep.iter().map(|&k| solve_row(p, REFERENCE, k)).collect();
    let mut rows = Vec::new();
    for &t in theories {
        for (i, &k) in sweep.iter().enumerate() {
            let r = &reference[i];
            let mut row = if t == REFERENCE {
                r.clone()
            } else {
                solve_row(p, t, k)
            };
            if row.converged && r.converged {
                row.error = errors(row.tip, r.tip);
            }
            rows.push(row);
        }
    }
    Ok(Comparison {
        rows,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
