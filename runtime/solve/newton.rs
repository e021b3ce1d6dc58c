//! Newton's method with a backtracking line search, and static load stepping.
//!
//! Convergence criterion (stated in every output). The relative residual is
//! `rel = |R_free|_2 / max(|R_int|_2, |lambda F_ext|_2, S_0)` (`R_int` includes the reactions at
//! fixed dofs; `S_0` is that scale at the start of the step, so a step driven by prescribed
//! values alone is measured against the imbalance it started from) and the relative increment `inc = |dq|_2 / |q|_2`. A step has converged when
//! - `rel <= tolerance`, or
//! - after at least one iteration, `rel <= max(tolerance, floor)` and `inc <= 1e-8`, where
//!   `floor = 200 eps (L / h_min)^3` is the round-off floor of the residual of a
//!   fourth-order problem (Hermite, measured: 3e-11 at 16 elements, 4e-7 at 256; on fine
//!   meshes the floor exceeds any useful tolerance and the increment decides), or
//! - at the floor, the increment stopped decreasing (no halving in 2 iterations) with
//!   `inc <= 1e-6`, or above it the residual stopped decreasing (no halving in 3
//!   consecutive full Newton steps) within 1000 x of the bound with `inc <= 1e-6`: accepted,
//!   flagged `stagnated`.
//!
//! Elsewhere, stagnation is reported as a failure with the residual it stalled at.

use std::time::Instant;

use super::norm;
use crate::assembly::{Discretization, SparseSystem};
use crate::error::{Error, Result};
use crate::problem::Problem;
use crate::solution::{Solution, StepReport};

/// What the Newton loop needs from a problem.
pub trait NewtonProblem {
    /// Free residual `r` at free state `x` (and the tangent into `vals` if given);
    /// returns the scale `|F|` of the relative residual.
    fn eval(&mut self, x: &[f64], r: &mut [f64], vals: Option<&mut [f64]>) -> Result<f64>;
    /// Absolute round-off floor of the residual norm (force units) that the kernels' own
    /// cancellation sets, beyond the relative floor of the settings (default none).
    fn abs_floor(&self) -> f64 {
        0.0
    }
}

/// Tolerances and iteration limit.
#[derive(Clone, Copy, Debug)]
pub struct NewtonSettings {
    /// Relative residual tolerance.
    pub tol: f64,
    /// Round-off floor of the relative residual.
    pub floor: f64,
    /// Maximum iterations.
    pub max_iter: usize,
}

/// The shortest element of a mesh.
fn h_min(d: &Discretization) -> f64 {
    d.space
        .nodes
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min)
}

/// Round-off floor of the relative residual for a mesh.
pub fn roundoff_floor(d: &Discretization) -> f64 {
    let l = *d.space.nodes.last().expect("nodes");
    200.0 * f64::EPSILON * (l / h_min(d)).powi(3)
}

/// Runs Newton from `x`; on success `x` holds the solution. Time spent is added to `t`.
pub fn newton(
    sys: &mut SparseSystem,
    prob: &mut dyn NewtonProblem,
    x: &mut Vec<f64>,
    set: NewtonSettings,
    t: &mut (f64, f64),
) -> StepReport {
    let n = x.len();
    let mut rep = StepReport::default();
    let mut r = vec![0.0; n];
    let ta = Instant::now();
    sys.clear();
    let scale = match prob.eval(x, &mut r, Some(&mut sys.vals)) {
        Ok(s) => s,
        Err(e) => {
            rep.failure = Some(format!("initial state: {e}"));
            return rep;
        }
    };
    t.0 += ta.elapsed().as_secs_f64();
    let abs_floor = prob.abs_floor();
    let mut set = set;
    let relative_floor = set.floor;
    // The force scale never drops below the step's initial one: a step driven only by
    // prescribed values (e.g. a slope imposed without load, whose answer is a rigid rotation
    // with zero internal forces) is measured against the imbalance it started from, not
    // against the round-off of forces that vanish at the solution.
    let scale0 = scale.max(1e-300);
    set.floor = relative_floor.max(abs_floor / scale0);
    let mut rel = norm(&r) / scale0;
    rep.residuals.push(rel);
    let mut xt = vec![0.0; n];
    let mut rt = vec![0.0; n];
    let mut dx = vec![0.0; n];
    let mut full_steps = 0usize;
    let mut next_dx: Option<Vec<f64>> = None;
    for _it in 0..set.max_iter {
        if rel <= set.tol {
            rep.converged = true;
            return rep;
        }
        if !rel.is_finite() {
            rep.failure = Some("non-finite residual".into());
            return rep;
        }
        if let Some(d) = next_dx.take() {
            dx = d;
        } else {
            for i in 0..n {
                dx[i] = -r[i];
            }
            let tl = Instant::now();
            let solved = sys.solve(&mut dx);
            t.1 += tl.elapsed().as_secs_f64();
            if let Err(e) = solved {
                rep.failure = Some(e.to_string());
                return rep;
            }
        }
        let dxnorm = norm(&dx);
        let xnorm = norm(x);
        // Backtracking line search on the residual norm (the tangent is recomputed at each trial
        // point, so the accepted trial leaves it ready for the next iteration).
        let mut alpha = 1.0;
        let mut accepted = None;
        let mut natural = false;
        let mut accepted_scale = None;
        let mut why = String::from("the residual did not decrease along the Newton direction");
        // Quadratic convergence predicts the next residual `rel^3 / rel_prev^2`: when that is
        // well below the tolerance, the full step is first checked with the residual alone
        // (no tangent is needed at a converged state).
        let k = rep.residuals.len();
        let predicted = k >= 2 && {
            let (r1, r0) = (rep.residuals[k - 1], rep.residuals[k - 2]);
            r1 < r0 && r1 * (r1 / r0) * (r1 / r0) <= 0.1 * set.tol
        };
        if predicted {
            for i in 0..n {
                xt[i] = x[i] + dx[i];
            }
            let ta = Instant::now();
            let res = prob.eval(&xt, &mut rt, None);
            t.0 += ta.elapsed().as_secs_f64();
            rep.residual_only_checks += 1;
            if let Ok(s) = res {
                let relt = norm(&rt) / s.max(scale0);
                if relt <= set.tol {
                    std::mem::swap(x, &mut xt);
                    rep.iterations += 1;
                    rep.increments.push(dxnorm / xnorm.max(norm(x)).max(1e-300));
                    rep.residuals.push(relt);
                    rep.converged = true;
                    return rep;
                }
            }
        }
        for _ls in 0..12 {
            for i in 0..n {
                xt[i] = x[i] + alpha * dx[i];
            }
            let ta = Instant::now();
            sys.clear();
            let res = prob.eval(&xt, &mut rt, Some(&mut sys.vals));
            t.0 += ta.elapsed().as_secs_f64();
            if let Err(e) = &res {
                why = e.to_string();
            }
            if let Ok(s) = res {
                accepted_scale = Some(s);
                let relt = norm(&rt) / s.max(scale0);
                if relt.is_finite() && (relt <= (1.0 - 1e-4 * alpha) * rel || relt <= set.tol) {
                    accepted = Some(relt);
                    break;
                }
                // Near the round-off floor the residual cannot decrease: take the full step.
                if relt.is_finite()
                    && rel <= 1e3 * set.tol.max(set.floor)
                    && alpha == 1.0
                    && relt <= 10.0 * rel
                {
                    accepted = Some(relt);
                    break;
                }
                // Natural monotonicity (Deuflhard): accept the trial when the Newton
                // correction there is smaller than this one, `|dx_t| <= (1 - alpha / 4) |dx|`.
                // Affine invariant, so a stiff axial mode (a rod with E A >> E I / L^2, whose
                // residual norm is dominated by round-off and membrane forces) does not veto a
                // step that brings the state closer to equilibrium. The correction is the next
                // iteration's direction (the trial's tangent is factorised for it).
                if relt.is_finite() {
                    let mut dxt: Vec<f64> = rt.iter().map(|v| -v).collect();
                    let tl = Instant::now();
                    let solved = sys.solve(&mut dxt);
                    t.1 += tl.elapsed().as_secs_f64();
                    if solved.is_ok() && norm(&dxt) <= (1.0 - 0.25 * alpha) * dxnorm {
                        accepted = Some(relt);
                        natural = true;
                        next_dx = Some(dxt);
                        break;
                    }
                }
            }
            alpha *= 0.5;
        }
        if let Some(st) = accepted_scale {
            set.floor = relative_floor.max(abs_floor / st.max(scale0));
        }
        let Some(relt) = accepted else {
            rep.failure = Some(format!("line search failed (12 halvings): {why}"));
            return rep;
        };
        // Damped steps are progress of the globalisation (a geometrically exact rod far from
        // equilibrium takes several before Newton's quadratic phase): only full steps that
        // stop reducing the residual count as stagnation.
        full_steps = if alpha == 1.0 && !natural {
            full_steps + 1
        } else {
            0
        };
        std::mem::swap(x, &mut xt);
        std::mem::swap(&mut r, &mut rt);
        let inc = alpha * dxnorm / xnorm.max(norm(x)).max(1e-300);
        rep.iterations += 1;
        rep.increments.push(inc);
        rel = relt;
        rep.residuals.push(rel);
        let bound = set.tol.max(set.floor);
        if rel <= set.tol || (rel <= bound && inc <= 1e-8) {
            rep.converged = true;
            return rep;
        }
        let k = rep.residuals.len();
        let ni = rep.increments.len();
        if rel <= bound {
            // At the round-off floor the residual is noise: the increment decides. If it stops
            // decreasing, accept it when small, flagged.
            if ni >= 3 && inc > 0.5 * rep.increments[ni - 3] {
                if inc <= 1e-6 {
                    rep.converged = true;
                    rep.stagnated = true;
                } else {
                    rep.failure = Some(format!("stagnation at the round-off floor: |R|/|F| = {rel:.3e}, |dq|/|q| = {inc:.3e} stopped decreasing"));
                }
                return rep;
            }
        } else if k >= 4 && rel > 0.5 * rep.residuals[k - 4] && full_steps >= 3 {
            if rel <= 1e3 * bound && inc <= 1e-6 {
                rep.converged = true;
                rep.stagnated = true;
            } else {
                rep.failure = Some(format!(
                    "stagnation: |R|/|F| = {rel:.3e} did not halve in 3 full Newton steps"
                ));
            }
            return rep;
        }
    }
    rep.failure = Some(format!("{} iterations without convergence", set.max_iter));
    rep
}

/// The linear theory's solve from `x` (zero in statics, the previous state in dynamics):
/// `x -= K^-1 R(x)` (one assembly of the tangent and one factorisation, none with
/// `factors_valid`), then iterative refinement with the same factors, `x -=
/// K^-1 R(x)` (residual-only assemblies), until the relative residual meets the tolerance,
/// or the round-off floor with the increment below 1e-8 (as in [`newton`]); at most 4
/// refinements. LU's backward error leaves `eps cond(K)` in the first residual (5e-10 at 64
/// elements), which a refinement removes without a new tangent.
pub(crate) fn linear_solve(
    sys: &mut SparseSystem,
    prob: &mut dyn NewtonProblem,
    x: &mut [f64],
    set: NewtonSettings,
    t: &mut (f64, f64),
    factors_valid: bool,
) -> StepReport {
    let n = x.len();
    let mut rep = StepReport::default();
    let mut r = vec![0.0; n];
    let ta = Instant::now();
    // With valid factors (an unchanged affine problem, e.g. the next time step of the linear
    // theory at the same dt) the start needs the residual only.
    let res = if factors_valid {
        prob.eval(x, &mut r, None)
    } else {
        sys.clear();
        prob.eval(x, &mut r, Some(&mut sys.vals))
    };
    let scale = match res {
        Ok(s) => s.max(1e-300),
        Err(e) => {
            rep.failure = Some(format!("initial state: {e}"));
            return rep;
        }
    };
    t.0 += ta.elapsed().as_secs_f64();
    let floor = set.floor.max(prob.abs_floor() / scale);
    let rel0 = norm(&r) / scale;
    rep.residuals.push(rel0);
    if rel0 <= set.tol {
        rep.converged = true;
        return rep;
    }
    let mut first = !factors_valid;
    for _ in 0..5 {
        let tl = Instant::now();
        let mut dx: Vec<f64> = r.iter().map(|v| -v).collect();
        let solved = if first {
            sys.solve(&mut dx)
        } else {
            sys.solve_again(&mut dx)
        };
        first = false;
        t.1 += tl.elapsed().as_secs_f64();
        if let Err(e) = solved {
            rep.failure = Some(e.to_string());
            return rep;
        }
        for (a, d) in x.iter_mut().zip(&dx) {
            *a += d;
        }
        let ta = Instant::now();
        let res = prob.eval(x, &mut r, None);
        t.0 += ta.elapsed().as_secs_f64();
        let s = match res {
            Ok(s) => s.max(scale),
            Err(e) => {
                rep.failure = Some(e.to_string());
                return rep;
            }
        };
        let rel = norm(&r) / s;
        let inc = norm(&dx) / norm(x).max(1e-300);
        rep.iterations += 1;
        rep.increments.push(inc);
        rep.residuals.push(rel);
        if !rel.is_finite() {
            rep.failure = Some("non-finite residual".into());
            return rep;
        }
        if rel <= set.tol || (rel <= set.tol.max(floor) && inc <= 1e-8) {
            rep.converged = true;
            return rep;
        }
    }
    rep.failure = Some("the linear solve did not reach the tolerance in 4 refinements".into());
    rep
}

/// The static residual `R_int(q) - lambda F_ext - Q(q, lambda M)` on the free dofs at load
/// factor `lambda`, with its tangent (including the dead moments' load stiffness).
pub(crate) struct Statics<'a> {
    pub(crate) d: &'a Discretization,
    pub(crate) lambda: f64,
    pub(crate) q: Vec<f64>,
    pub(crate) rg: Vec<f64>,
}

impl<'a> Statics<'a> {
    /// At load factor 0.
    pub(crate) fn new(d: &'a Discretization) -> Statics<'a> {
        Statics {
            d,
            lambda: 0.0,
            q: vec![0.0; d.ndof],
            rg: vec![0.0; d.ndof],
        }
    }
}

impl NewtonProblem for Statics<'_> {
    fn eval(&mut self, x: &[f64], r: &mut [f64], vals: Option<&mut [f64]>) -> Result<f64> {
        self.d.expand(x, self.lambda, &mut self.q);
        let mut vals = vals;
        self.d
            .assemble(&self.q, &mut self.rg, vals.as_deref_mut(), 1.0)?;
        let s_int = norm(&self.rg);
        let s_ext = self
            .d
            .subtract_external(&self.q, self.lambda, &mut self.rg, vals, 1.0)?;
        self.d.restrict(&self.rg, r);
        Ok(s_int.max(s_ext))
    }
    fn abs_floor(&self) -> f64 {
        self.d.axial_roundoff()
    }
}

/// The start of Newton's iteration at load factor `target` from the converged state `x` at
/// `lam`: the secant extrapolation of the path through the previous converged state `prev`
/// (the first step starts from `x`). Along a geometrically exact rod's path the axial and
/// transverse displacements change together; a Newton step from `x` alone moves them apart
/// and meets the axial stiffness `E A` (membrane strain of order `w'^2`), which the
/// backtracking then has to damp over many iterations.
pub fn secant_predictor(
    x: &[f64],
    lam: f64,
    prev: Option<&(f64, Vec<f64>)>,
    target: f64,
) -> Vec<f64> {
    match prev {
        Some((lp, xp)) if lam > *lp => {
            let f = (target - lam) / (lam - lp);
            x.iter().zip(xp).map(|(a, b)| a + f * (a - b)).collect()
        }
        _ => x.to_vec(),
    }
}

/// Static equilibrium by adaptive load stepping (cut the step on failure, grow it after
/// fast convergence). Fills `sol` (state, steps, convergence).
pub fn statics(
    sol: &mut Solution,
    _p: &Problem,
    steps: usize,
    tol: f64,
    max_iter: usize,
    progress: bool,
) -> Result<()> {
    let d = &sol.disc;
    let floor = roundoff_floor(d);
    let set = NewtonSettings {
        tol,
        floor,
        max_iter,
    };
    sol.criterion = format!(
        "rel = |R_free|_2 / max(|R_int|_2, |lambda F_ext|_2, the step's initial scale) <= {tol:e}, or (after >= 1 iteration) rel <= max({tol:e}, round-off floor 200 eps (L/h_min)^3 = {floor:.3e}) and |dq|/|q| <= 1e-8; stagnation within 1e3 x of that bound with |dq|/|q| <= 1e-6 is accepted and flagged"
    );
    let mut sys = SparseSystem::new(d)?;
    let nfree = d.nfree();
    let mut x = vec![0.0; nfree];
    let mut st = Statics {
        d,
        lambda: 0.0,
        q: vec![0.0; d.ndof],
        rg: vec![0.0; d.ndof],
    };
    if floor >= 1.0 {
        // The residual is round-off through and through: no step could be judged converged.
        sol.converged = false;
        sol.load_factor = 0.0;
        d.expand(&x, 0.0, &mut sol.q);
        sol.message = Some(format!(
            "no convergence: the mesh is too fine for double precision: the residual's round-off floor 200 eps (L/h_min)^3 = {floor:.3e} exceeds 1 (h_min = {:.3e}); use fewer elements (Hermite: up to about 2e4 for a floor below 1e-2) or a coarser grading; the unloaded state is reported",
            h_min(d)
        ));
        return Ok(());
    }
    let mut times = (0.0, 0.0);
    if d.kernel.info().theory == "linear" {
        // The linear theory's residual is affine in the state and in the load factor: one
        // factorisation at the full load solves it, refined with residual-only assemblies
        // (no load steps, no second tangent). Newton with load steps if that fails.
        st.lambda = 1.0;
        let rep = linear_solve(&mut sys, &mut st, &mut x, set, &mut times, false);
        if rep.converged {
            let mut rep = rep;
            rep.at = 1.0;
            sol.steps.push(rep);
            d.expand(&x, 1.0, &mut sol.q);
            sol.load_factor = 1.0;
            sol.converged = true;
            sol.timings.assembly = times.0;
            sol.timings.linear = times.1;
            return Ok(());
        }
        x.iter_mut().for_each(|v| *v = 0.0);
        times = (0.0, 0.0);
    }
    let mut lam = 0.0;
    let mut dlam = 1.0 / steps as f64;
    let min_dlam = 1e-4 / steps as f64;
    let pb = super::bar(1000, progress, "load");
    let mut last_err: Option<String> = None;
    let mut prev: Option<(f64, Vec<f64>)> = None;
    let mut interrupted = false;
    while lam < 1.0 {
        // Ctrl-C (the CLI's SIGINT handler): stop before the next step, report what converged.
        if super::dynamics::interrupt_requested() {
            interrupted = true;
            break;
        }
        let target = (lam + dlam).min(1.0);
        st.lambda = target;
        let mut xt = secant_predictor(&x, lam, prev.as_ref(), target);
        let rep = newton(&mut sys, &mut st, &mut xt, set, &mut times);
        if rep.converged {
            prev = Some((lam, std::mem::replace(&mut x, xt)));
            lam = target;
            let fast = rep.iterations <= 4;
            let mut rep = rep;
            rep.at = lam;
            sol.steps.push(rep);
            if fast {
                dlam *= 1.5;
            }
            pb.set_position((lam * 1000.0) as u64);
        } else {
            let mut rep = rep;
            rep.at = target;
            let last = rep.residuals.last().copied().unwrap_or(f64::NAN);
            last_err = Some(format!(
                "Newton failed at load factor {target:.6} after {} iterations (|R|/|F| = {last:.3e}, tolerance {:.3e}): {}",
                rep.iterations,
                set.tol.max(set.floor),
                rep.failure.clone().unwrap_or_default()
            ));
            sol.steps.push(rep);
            dlam *= 0.5;
            if dlam < min_dlam {
                break;
            }
        }
    }
    pb.finish_and_clear();
    st.lambda = lam;
    d.expand(&x, lam, &mut sol.q);
    sol.load_factor = lam;
    sol.converged = lam >= 1.0;
    sol.timings.assembly = times.0;
    sol.timings.linear = times.1;
    if interrupted {
        sol.message = Some(format!(
            "{} at load factor {lam:.6}; the last converged state (load factor {lam:.6}) is reported",
            super::dynamics::INTERRUPTED
        ));
    } else if !sol.converged {
        sol.message = Some(format!(
            "no convergence: {}; load step cut below {min_dlam:e}; the last converged state (load factor {lam:.6}) is reported",
            last_err.unwrap_or_default()
        ));
    } else if sol.steps.iter().any(|s| s.stagnated) {
        sol.message =
            Some("converged; some steps stagnated at the round-off floor (see `stagnated`)".into());
    }
    Ok(())
}

/// Helper for the dynamics and modal modules: a static solve of `d` at full load from zero.
pub(crate) fn static_state(
    d: &Discretization,
    tol: f64,
    max_iter: usize,
) -> Result<(Vec<f64>, Vec<StepReport>)> {
    let floor = roundoff_floor(d);
    let set = NewtonSettings {
        tol,
        floor,
        max_iter,
    };
    let mut sys = SparseSystem::new(d)?;
    let mut st = Statics {
        d,
        lambda: 0.0,
        q: vec![0.0; d.ndof],
        rg: vec![0.0; d.ndof],
    };
    let mut x = vec![0.0; d.nfree()];
    let mut lam: f64 = 0.0;
    let mut dlam: f64 = 0.25;
    let mut times = (0.0, 0.0);
    let mut reps = vec![];
    let mut prev: Option<(f64, Vec<f64>)> = None;
    while lam < 1.0 {
        let target = (lam + dlam).min(1.0);
        st.lambda = target;
        let mut xt = secant_predictor(&x, lam, prev.as_ref(), target);
        let mut rep = newton(&mut sys, &mut st, &mut xt, set, &mut times);
        rep.at = target;
        if rep.converged {
            prev = Some((lam, std::mem::replace(&mut x, xt)));
            lam = target;
            if rep.iterations <= 4 {
                dlam *= 1.5;
            }
        } else {
            dlam *= 0.5;
            if dlam < 1e-5 {
                return Err(Error::Invalid(format!("the static (initial / prestress) state did not converge beyond load factor {lam}")));
            }
        }
        reps.push(rep);
    }
    let mut q = vec![0.0; d.ndof];
    d.expand(&x, 1.0, &mut q);
    Ok((q, reps))
}
