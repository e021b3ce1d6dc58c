//! Generalized-alpha time integration (Chung and Hulbert 1993).
//!
//! With `alpha_m = (2 rho_inf - 1) / (rho_inf + 1)`, `alpha_f = rho_inf / (rho_inf + 1)`,
//! `gamma = 1/2 - alpha_m + alpha_f`, `beta = (1 - alpha_m + alpha_f)^2 / 4`, the balance
//! `F_inertia(q_f, v_f, a_m) + R_int(q_f) = F_ext` holds at the intermediate states
//! `q_f = (1 - alpha_f) q_{n+1} + alpha_f q_n` (same for `v`) and
//! `a_m = (1 - alpha_m) a_{n+1} + alpha_m a_n`, with Newmark updates for `q_{n+1}`, `v_{n+1}`.
//! The unknown is `q_{n+1}`; the Jacobian is
//! `(1 - alpha_f) (K + K_inertia) + (1 - alpha_f) gamma / (beta dt) G + (1 - alpha_m) / (beta dt^2) M`.
//! Initial accelerations are consistent: `M a_0 = F_ext - R_int(q_0) - F_inertia(q_0, v_0, 0)`.
//! Newton starts from the previous state (a constant-acceleration predictor overshoots badly
//! for stiff torsion and axial waves under step loads); a step that fails is retried with
//! half the time step, down to `dt / 64`, and the step grows back after each success.
//!
//! Interruption: [`request_interrupt`] (the CLI's SIGINT handler calls it) makes the time loop
//! stop before its next step; the solution then holds the last converged state with
//! `converged = false` and the message [`INTERRUPTED`].

use super::newton::{
    linear_solve, newton, roundoff_floor, static_state, NewtonProblem, NewtonSettings,
};
use super::norm;
use crate::assembly::{Discretization, InertiaCoeffs, SparseSystem};
use crate::error::Result;
use crate::problem::{Initial, Problem};
use crate::solution::{HistoryPoint, Solution};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by [`request_interrupt`], consumed by the time loop.
static INTERRUPT: AtomicBool = AtomicBool::new(false);

/// The start of the message of a run stopped by [`request_interrupt`].
pub const INTERRUPTED: &str = "interrupted by SIGINT/Ctrl-C";

/// Asks a running (or the next) time integration to stop before its next step and report
/// the last converged state. Only an atomic store: safe to call from a signal handler.
pub fn request_interrupt() {
    INTERRUPT.store(true, Ordering::SeqCst);
}

/// Whether an interruption was requested and not yet consumed by a time loop.
pub fn interrupt_requested() -> bool {
    INTERRUPT.load(Ordering::SeqCst)
}

struct Step<'a> {
    d: &'a Discretization,
    qn: Vec<f64>,
    vn: Vec<f64>,
    an: Vec<f64>,
    dt: f64,
    am: f64,
    af: f64,
    gamma: f64,
    beta: f64,
    load: f64,
    // scratch (global)
    q1: Vec<f64>,
    qf: Vec<f64>,
    vf: Vec<f64>,
    amv: Vec<f64>,
    rg: Vec<f64>,
    ri: Vec<f64>,
}

impl Step<'_> {
    /// Newmark velocity and acceleration of a trial `q_{n+1}` (global vectors).
    fn kinematics(&self, q1: &[f64], v1: &mut [f64], a1: &mut [f64]) {
        let (dt, b, g) = (self.dt, self.beta, self.gamma);
        for i in 0..q1.len() {
            let a = (q1[i] - self.qn[i] - dt * self.vn[i] - dt * dt * (0.5 - b) * self.an[i])
                / (b * dt * dt);
            a1[i] = a;
            v1[i] = self.vn[i] + dt * ((1.0 - g) * self.an[i] + g * a);
        }
    }
}

impl NewtonProblem for Step<'_> {
    fn eval(&mut self, x: &[f64], r: &mut [f64], vals: Option<&mut [f64]>) -> Result<f64> {
        let d = self.d;
        let mut q1 = std::mem::take(&mut self.q1);
        d.expand(x, 1.0, &mut q1);
        let n = q1.len();
        let mut v1 = vec![0.0; n];
        let mut a1 = vec![0.0; n];
        self.kinematics(&q1, &mut v1, &mut a1);
        for i in 0..n {
            self.qf[i] = (1.0 - self.af) * q1[i] + self.af * self.qn[i];
            self.vf[i] = (1.0 - self.af) * v1[i] + self.af * self.vn[i];
            self.amv[i] = (1.0 - self.am) * a1[i] + self.am * self.an[i];
        }
        self.q1 = q1;
        let co = InertiaCoeffs {
            cm: (1.0 - self.am) / (self.beta * self.dt * self.dt),
            cg: (1.0 - self.af) * self.gamma / (self.beta * self.dt),
            ck: 1.0 - self.af,
        };
        let mut vals = vals;
        d.assemble(&self.qf, &mut self.rg, vals.as_deref_mut(), 1.0 - self.af)?;
        let s_int = norm(&self.rg);
        self.ri.iter_mut().for_each(|x| *x = 0.0);
        d.assemble_inertia(
            &self.qf,
            &self.vf,
            &self.amv,
            &mut self.ri,
            vals.as_deref_mut(),
            co,
        )?;
        let s_in = norm(&self.ri);
        // External loads at the alpha-f point, like the internal forces.
        let s_ext = d.subtract_external(&self.qf, self.load, &mut self.rg, vals, 1.0 - self.af)?;
        for i in 0..n {
            self.rg[i] += self.ri[i];
        }
        d.restrict(&self.rg, r);
        Ok(s_int.max(s_in).max(s_ext))
    }
    fn abs_floor(&self) -> f64 {
        self.d.axial_roundoff()
    }
}

/// Runs the time integration and fills `sol` (final state, tip history, Newton steps).
#[allow(clippy::too_many_arguments)]
pub fn run(
    sol: &mut Solution,
    _p: &Problem,
    dt: f64,
    t_end: f64,
    rho_inf: f64,
    initial: Initial,
    tol: f64,
    progress: bool,
) -> Result<()> {
    let d = &sol.disc;
    let ndof = d.ndof;
    let am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
    let af = rho_inf / (rho_inf + 1.0);
    let gamma = 0.5 - am + af;
    let beta = 0.25 * (1.0 - am + af).powi(2);
    let (q0, load) = match initial {
        Initial::Rest => (vec![0.0; ndof], 1.0),
        Initial::Static => (static_state(d, tol, 30)?.0, 0.0),
    };
    let floor = roundoff_floor(d);
    let set = NewtonSettings {
        tol,
        floor,
        max_iter: 25,
    };
    sol.criterion = format!(
        "generalized-alpha (rho_inf = {rho_inf}, alpha_m = {am:.4}, alpha_f = {af:.4}); per step rel = |R_free|_2 / max(|R_int|, |F_inertia|, |F_ext|) <= {tol:e}, or rel <= max({tol:e}, floor {floor:.3e}) and |dq|/|q| <= 1e-8"
    );
    let mut sys = SparseSystem::new(d)?;
    // Consistent initial acceleration.
    let v0 = vec![0.0; ndof];
    let mut rg = vec![0.0; ndof];
    d.assemble(&q0, &mut rg, None, 1.0)?;
    let mut ri = vec![0.0; ndof];
    sys.clear();
    d.assemble_inertia(
        &q0,
        &v0,
        &vec![0.0; ndof],
        &mut ri,
        Some(&mut sys.vals),
        InertiaCoeffs {
            cm: 1.0,
            cg: 0.0,
            ck: 0.0,
        },
    )?;
    d.subtract_external(&q0, load, &mut rg, None, 1.0)?;
    let mut rhs: Vec<f64> = (0..ndof).map(|i| -rg[i] - ri[i]).collect();
    let mut rf = vec![0.0; d.nfree()];
    d.restrict(&rhs, &mut rf);
    sys.solve(&mut rf)?;
    rhs.iter_mut().for_each(|x| *x = 0.0);
    let mut a0 = vec![0.0; ndof];
    for (i, &g) in d.global_of.iter().enumerate() {
        a0[g] = rf[i];
    }
    let mut st = Step {
        d,
        qn: q0.clone(),
        vn: v0,
        an: a0,
        dt,
        am,
        af,
        gamma,
        beta,
        load,
        q1: vec![0.0; ndof],
        qf: vec![0.0; ndof],
        vf: vec![0.0; ndof],
        amv: vec![0.0; ndof],
        rg: vec![0.0; ndof],
        ri: vec![0.0; ndof],
    };
    let nsteps = (t_end / dt).round().max(1.0) as usize;
    let tip = |q: &[f64]| {
        let f = d.fields_at(q, *d.space.nodes.last().expect("nodes"));
        [f[0][0], f[1][0], f[2][0], f[3][0]]
    };
    sol.history.push(HistoryPoint {
        t: 0.0,
        tip: tip(&q0),
    });
    let mut times = (0.0, 0.0);
    let pb = super::bar(nsteps as u64, progress, "time");
    let mut x = vec![0.0; d.nfree()];
    sol.converged = true;
    let linear = d.kernel.info().theory == "linear";
    // The step size whose iteration matrix `sys` holds factorised (linear theory).
    let mut factored_h: Option<f64> = None;
    // Time loop with step cutting: a step that fails is retried with half the time step (down
    // to dt / 64), and the step grows back to dt after each success.
    // Time is counted in full steps plus the progress `sub` inside a cut one, never summed
    // step by step: a running sum of 10^4 steps leaves a sliver step of ~1e-11 s at the end
    // that Newton cannot resolve.
    let t_final = nsteps as f64 * dt;
    let mut done = 0usize;
    let mut sub = 0.0;
    let mut t = 0.0;
    let mut h = dt;
    let mut k = 0usize;
    while done < nsteps {
        if INTERRUPT.swap(false, Ordering::SeqCst) {
            sol.converged = false;
            sol.message = Some(format!(
                "{INTERRUPTED} at t = {t:.6e} of t_end = {t_final:.6e}; the last converged state (t = {t:.6e}) is reported"
            ));
            break;
        }
        h = h.min(dt - sub);
        st.dt = h;
        // Predictor: the previous state (the Newmark relations supply velocity and acceleration).
        d.restrict(&st.qn, &mut x);
        let mut rep = if linear {
            // The linear theory's step is affine with a matrix that depends on the step size
            // only: factorised once per step size, each step is residual-only assemblies and
            // triangular solves (Newton below only if that fails).
            let valid = factored_h == Some(h);
            let before = sys.factorizations;
            let rep = linear_solve(&mut sys, &mut st, &mut x, set, &mut times, valid);
            if sys.factorizations > before || valid {
                factored_h = Some(h);
            }
            if rep.converged {
                rep
            } else {
                factored_h = None;
                d.restrict(&st.qn, &mut x);
                newton(&mut sys, &mut st, &mut x, set, &mut times)
            }
        } else {
            newton(&mut sys, &mut st, &mut x, set, &mut times)
        };
        rep.at = t + h;
        let ok = rep.converged;
        sol.steps.push(rep);
        if !ok {
            if h > dt / 64.0 {
                h *= 0.5;
                continue;
            }
            sol.converged = false;
            let why = sol
                .steps
                .last()
                .and_then(|s| s.failure.clone())
                .unwrap_or_default();
            sol.message = Some(format!(
                "no convergence at t = {:.6e} even with the time step cut to dt / 64: {why}; the last converged state (t = {t:.6e}) is reported",
                t + h
            ));
            break;
        }
        let mut q1 = vec![0.0; ndof];
        d.expand(&x, 1.0, &mut q1);
        let mut v1 = vec![0.0; ndof];
        let mut a1 = vec![0.0; ndof];
        st.kinematics(&q1, &mut v1, &mut a1);
        st.qn = q1;
        st.vn = v1;
        st.an = a1;
        sub += h;
        // A cut step is complete when its pieces reach dt to round-off.
        if sub >= dt * (1.0 - 1e-9) {
            done += 1;
            sub = 0.0;
        }
        t = done as f64 * dt + sub;
        sol.history.push(HistoryPoint {
            t,
            tip: tip(&st.qn),
        });
        let k_new = (t / dt + 1e-9).floor() as usize;
        if k_new > k {
            pb.inc((k_new - k) as u64);
            k = k_new;
        }
        h = (2.0 * h).min(dt);
    }
    pb.finish_and_clear();
    sol.q = st.qn.clone();
    sol.load_factor = load;
    sol.timings.assembly = times.0;
    sol.timings.linear = times.1;
    sol.timings.refinement = sys.refinement_seconds;
    Ok(())
}
