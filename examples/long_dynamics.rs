//! Long free vibration (10^5 generalized-alpha steps) of a cantilever released from a static
//! tip-load state: the energy of the linear theory against the scheme's known dissipation, and
//! the energy and the growth of naive, enhanced, exact and rod under a held pre-twist.
//!
//! `cargo run --release --example long_dynamics` (prints the markdown tables of
//! docs/RELIABILITY.md, section "Long dynamics"; `-- --steps N` for shorter runs;
//! `-- --steps N --probe THETA SCALE`: only the growth of enhanced at one pre-twist, release
//! force scaled by SCALE; `-- --jacobian THETA`: the assembled tangent of enhanced at the
//! twisted equilibrium against central differences of the residual).
//!
//! Setup: 1 m cantilever, 0.02 x 0.01 steel rectangle (first bending modes 52.5 rad/s in w and
//! 105 rad/s in v), 6 Hermite elements, `rotary_inertia = false` (the mass is then constant,
//! so the kinetic energy is exactly `1/2 v.M v`), released from the static state under a
//! transverse tip force (`Initial::Static`: the loads are removed at t = 0).
//!
//! Pre-twist: a prescribed tip rotation `gamma(L) = theta`, i.e. a kinematic boundary condition.
//! It is held during the vibration because `Initial::Static` removes every load but keeps
//! prescribed values (a tip torque would be released with the force), and it adds no load
//! stiffness (a dead torque on `rod` / `exact` is configuration-dependent).
//!
//! Energy: the integrator's states are needed at every step, which `Solution` does not keep,
//! so this program re-runs the library's time step itself: the same residual as
//! `solve::dynamics` (generalized-alpha balance at the alpha-f / alpha-m points, assembled by
//! the public `Discretization`), solved by the library's `solve::newton::newton` with the same
//! settings, from the same static state. The replica's tip history is compared with the
//! library's (`Problem::solve`) and the difference printed. Measured energy, for every theory:
//! `E_n = T_n + W_n`, `T = 1/2 v.M v`, `W_n = sum_k 1/2 (R(q_k) + R(q_{k+1})) . (q_{k+1} - q_k)`
//! the work of the internal forces along the discrete path (trapezoidal in q; for the linear
//! theory exactly `1/2 q.K q - 1/2 q_0.K q_0`). For a theory whose stresses are the gradient of
//! an energy `U`, `W_n = U(q_n) - U(q_0)` up to the trapezoid's O(|dq|^3) error; for naive
//! and enhanced, whose tangent is not symmetric, `W` around a closed path is not zero: the
//! internal forces pump energy in or out. `E_n` is reported relative to the vibration energy
//! `E_ref = T_max` over the first 2 periods of the slowest mode.
// Index loops over dofs read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use enbeam::assembly::{Discretization, InertiaCoeffs, SparseSystem};
use enbeam::solution::ModeKind;
use enbeam::solve::newton::{newton, roundoff_floor, NewtonProblem, NewtonSettings};
use enbeam::{Analysis, End, Field, FieldsChoice, Initial, Problem, Section, Theory};

const L: f64 = 1.0;
const ELEMENTS: usize = 6;
const TOL: f64 = 1e-10;

fn section() -> Section {
    Section::rectangle(2.1e11, 8.1e10, 7850.0, 0.02, 0.01)
}

/// The cantilever: tip force `f` (released at t = 0), tip twist `theta` (held).
fn problem(th: Theory, f: [f64; 3], theta: f64) -> Problem {
    let mut p = Problem::new(L, section())
        .elements(ELEMENTS)
        .theory(th)
        .rotary_inertia(false)
        .fields(FieldsChoice::ThreeD)
        .clamp(End::Start)
        .tip_force(f);
    if theta != 0.0 {
        p = p.prescribe(End::End, Field::Gamma, false, theta);
    }
    p
}

fn dynamic(p: Problem, dt: f64, steps: usize, rho_inf: f64) -> Problem {
    p.analysis(Analysis::Dynamic {
        dt,
        t_end: steps as f64 * dt,
        rho_inf,
        initial: Initial::Static,
        tolerance: TOL,
    })
}

/// Generalized-alpha constants `(alpha_m, alpha_f, gamma, beta)` (Chung-Hulbert).
fn constants(rho: f64) -> (f64, f64, f64, f64) {
    let am = (2.0 * rho - 1.0) / (rho + 1.0);
    let af = rho / (rho + 1.0);
    (am, af, 0.5 - am + af, 0.25 * (1.0 - am + af).powi(2))
}

/// Amplification matrix of the scheme on `x'' + omega^2 x = 0`, `Omega = omega dt`, acting on
/// `(x, dt v, dt^2 a)`: from `(1 - am) a1 + am a0 + omega^2 ((1 - af) x1 + af x0) = 0`,
/// `x1 = x0 + dt v0 + dt^2 ((1/2 - beta) a0 + beta a1)`, `v1 = v0 + dt ((1 - gamma) a0 + gamma a1)`.
fn amplification(rho: f64, om: f64) -> [[f64; 3]; 3] {
    let (am, af, g, b) = constants(rho);
    let w2 = om * om;
    let mut a = [[0.0; 3]; 3];
    for (j, e) in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        .iter()
        .enumerate()
    {
        let (x0, v0, a0) = (e[0], e[1], e[2]);
        // scaled: v = dt v, a = dt^2 a, so dt drops out and omega^2 -> Omega^2
        let a1 = (-am * a0 - w2 * af * x0 - w2 * (1.0 - af) * (x0 + v0 + (0.5 - b) * a0))
            / ((1.0 - am) + w2 * (1.0 - af) * b);
        let x1 = x0 + v0 + (0.5 - b) * a0 + b * a1;
        let v1 = v0 + (1.0 - g) * a0 + g * a1;
        a[0][j] = x1;
        a[1][j] = v1;
        a[2][j] = a1;
    }
    a
}

/// Spectral radius `max |lambda|` of [`amplification`]: the cubic `det(A - lambda I)` has a
/// real root (bisection), the quotient quadratic the other two.
fn spectral_radius(rho: f64, om: f64) -> f64 {
    let a = amplification(rho, om);
    let tr = a[0][0] + a[1][1] + a[2][2];
    let m2 = a[0][0] * a[1][1] - a[0][1] * a[1][0] + a[0][0] * a[2][2] - a[0][2] * a[2][0]
        + a[1][1] * a[2][2]
        - a[1][2] * a[2][1];
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    // lambda^3 + p2 lambda^2 + p1 lambda + p0
    let (p2, p1, p0) = (-tr, m2, -det);
    let f = |l: f64| ((l + p2) * l + p1) * l + p0;
    let bound = 1.0 + p2.abs().max(p1.abs()).max(p0.abs());
    let (mut lo, mut hi) = (-bound, bound);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (f(lo) < 0.0) == (f(mid) < 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let r = 0.5 * (lo + hi);
    let (b, c) = (p2 + r, p1 + r * (p2 + r));
    let disc = b * b - 4.0 * c;
    let quad = if disc < 0.0 {
        c.sqrt()
    } else {
        let s = disc.sqrt();
        (0.5 * (-b + s)).abs().max((0.5 * (-b - s)).abs())
    };
    quad.max(r.abs())
}

/// One generalized-alpha step of `solve::dynamics`, rebuilt on the public assembly (free
/// vibration: load factor 0).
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
    q1: Vec<f64>,
    qf: Vec<f64>,
    vf: Vec<f64>,
    amv: Vec<f64>,
    rg: Vec<f64>,
    ri: Vec<f64>,
}

impl Step<'_> {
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
    fn eval(&mut self, x: &[f64], r: &mut [f64], vals: Option<&mut [f64]>) -> enbeam::Result<f64> {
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
        let s_ext = d.subtract_external(&self.qf, 0.0, &mut self.rg, vals, 1.0 - self.af)?;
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

/// Dense Gaussian elimination with partial pivoting.
fn gauss(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap_or(c);
        a.swap(c, p);
        b.swap(c, p);
        for i in c + 1..n {
            let f = a[i][c] / a[c][c];
            for j in c..n {
                a[i][j] -= f * a[c][j];
            }
            b[i] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|j| a[c][j] * x[j]).sum();
        x[c] = (b[c] - s) / a[c][c];
    }
    x
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `M x` (global); the mass is constant with `rotary_inertia = false`.
fn mass_times(d: &Discretization, x: &[f64]) -> Vec<f64> {
    let z = vec![0.0; d.ndof];
    let mut r = vec![0.0; d.ndof];
    d.assemble_inertia(
        &z,
        &z,
        x,
        &mut r,
        None,
        InertiaCoeffs {
            cm: 1.0,
            cg: 0.0,
            ck: 0.0,
        },
    )
    .expect("mass");
    r
}

fn internal(d: &Discretization, q: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; d.ndof];
    d.assemble(q, &mut r, None, 1.0).expect("internal forces");
    r
}

/// A replica run: per step `(T, W)`, the tip `[u, v, w, gamma]`, and whether every step
/// converged.
struct Run {
    kinetic: Vec<f64>,
    work: Vec<f64>,
    tip: Vec<[f64; 4]>,
    converged: bool,
}

fn replica(p: &Problem, dt: f64, steps: usize, rho_inf: f64) -> Run {
    // the static initial state, as `Initial::Static` computes it (same loads, same tolerance)
    let st = p
        .clone()
        .analysis(Analysis::Static {
            steps: 1,
            tolerance: TOL,
            max_iterations: 30,
        })
        .solve()
        .expect("static state");
    let q0 = st.q.clone();
    // a one-step library run supplies the discretization (same problem, same variant)
    let sol = dynamic(p.clone(), dt, 1, rho_inf).solve().expect("setup");
    let d = &sol.disc;
    let ndof = d.ndof;
    let (am, af, gamma, beta) = constants(rho_inf);
    // consistent initial acceleration, M a_0 = -R(q_0) (no loads after the release)
    let mut sys = SparseSystem::new(d).expect("system");
    let mut rg = internal(d, &q0);
    let mut ri = vec![0.0; ndof];
    sys.clear();
    let z = vec![0.0; ndof];
    d.assemble_inertia(
        &q0,
        &z,
        &z,
        &mut ri,
        Some(&mut sys.vals),
        InertiaCoeffs {
            cm: 1.0,
            cg: 0.0,
            ck: 0.0,
        },
    )
    .expect("mass");
    d.subtract_external(&q0, 0.0, &mut rg, None, 1.0)
        .expect("loads");
    let rhs: Vec<f64> = (0..ndof).map(|i| -rg[i] - ri[i]).collect();
    let mut rf = vec![0.0; d.nfree()];
    d.restrict(&rhs, &mut rf);
    sys.solve(&mut rf).expect("initial acceleration");
    let mut a0 = vec![0.0; ndof];
    for (i, &g) in d.global_of.iter().enumerate() {
        a0[g] = rf[i];
    }
    let mut s = Step {
        d,
        qn: q0.clone(),
        vn: z.clone(),
        an: a0,
        dt,
        am,
        af,
        gamma,
        beta,
        q1: z.clone(),
        qf: z.clone(),
        vf: z.clone(),
        amv: z.clone(),
        rg: z.clone(),
        ri: z.clone(),
    };
    let set = NewtonSettings {
        tol: TOL,
        floor: roundoff_floor(d),
        max_iter: 25,
    };
    let tip = |q: &[f64]| {
        let f = d.fields_at(q, L);
        [f[0][0], f[1][0], f[2][0], f[3][0]]
    };
    let mut run = Run {
        kinetic: vec![0.0],
        work: vec![0.0],
        tip: vec![tip(&q0)],
        converged: true,
    };
    let mut x = vec![0.0; d.nfree()];
    let mut times = (0.0, 0.0);
    let mut r_old = internal(d, &q0);
    let mut w = 0.0;
    for _ in 0..steps {
        d.restrict(&s.qn, &mut x);
        let rep = newton(&mut sys, &mut s, &mut x, set, &mut times);
        if !rep.converged {
            run.converged = false;
            break;
        }
        let mut q1 = vec![0.0; ndof];
        d.expand(&x, 1.0, &mut q1);
        let mut v1 = vec![0.0; ndof];
        let mut a1 = vec![0.0; ndof];
        s.kinematics(&q1, &mut v1, &mut a1);
        let r_new = internal(d, &q1);
        let dw: f64 = (0..ndof)
            .map(|i| 0.5 * (r_old[i] + r_new[i]) * (q1[i] - s.qn[i]))
            .sum();
        w += dw;
        run.work.push(w);
        run.kinetic.push(0.5 * dot(&v1, &mass_times(d, &v1)));
        run.tip.push(tip(&q1));
        r_old = r_new;
        s.qn = q1;
        s.vn = v1;
        s.an = a1;
    }
    run
}

/// The library's own run: its tip history and whether it converged.
fn library(p: &Problem, dt: f64, steps: usize, rho_inf: f64) -> (Vec<[f64; 4]>, bool) {
    let sol = dynamic(p.clone(), dt, steps, rho_inf)
        .solve()
        .expect("dynamic solve");
    (sol.history.iter().map(|h| h.tip).collect(), sol.converged)
}

/// Transverse tip amplitude about the equilibrium `eq` (v, w).
fn amplitude(tip: &[f64; 4], eq: &[f64; 4]) -> f64 {
    ((tip[1] - eq[1]).powi(2) + (tip[2] - eq[2]).powi(2)).sqrt()
}

/// Growth of a tip history: max amplitude over the last 10 % / over the first 10 %
/// (infinite if the run stopped early: the state ran away until Newton failed).
fn growth(tips: &[[f64; 4]], eq: &[f64; 4], steps: usize) -> f64 {
    if tips.len() < steps + 1 {
        return f64::INFINITY;
    }
    let k = steps / 10;
    let first = tips[..k]
        .iter()
        .map(|t| amplitude(t, eq))
        .fold(0.0, f64::max);
    let last = tips[steps + 1 - k..]
        .iter()
        .map(|t| amplitude(t, eq))
        .fold(0.0, f64::max);
    last / first
}

/// Largest transverse tip amplitude over the run / the amplitude at the release (infinite
/// if the run stopped early). Below a flutter threshold the motion is linear in the release
/// (this ratio does not depend on it: it is the non-normal transient amplification of two
/// nearly coalescing modes, ~12 at theta = 2.5 for enhanced); above it the amplitude grows
/// until the nonlinear terms stop it (a limit cycle of ~1 m tip amplitude at theta = 2.6,
/// whatever the release), which a ratio of window maxima misses once the growth is done
/// within the first window.
fn amplification_ratio(tips: &[[f64; 4]], eq: &[f64; 4], steps: usize) -> f64 {
    if tips.len() < steps + 1 {
        return f64::INFINITY;
    }
    let a0 = amplitude(&tips[0], eq);
    tips.iter().map(|t| amplitude(t, eq)).fold(0.0, f64::max) / a0
}

/// The tip of the static twisted equilibrium (no force).
fn equilibrium(th: Theory, theta: f64) -> [f64; 4] {
    problem(th, [0.0; 3], theta)
        .analysis(Analysis::Static {
            steps: 1,
            tolerance: TOL,
            max_iterations: 30,
        })
        .solve()
        .map(|s| s.tip())
        .unwrap_or([f64::NAN; 4])
}

/// Whether the modal analysis linearised at the twisted equilibrium has a complex (flutter)
/// or negative (divergence) eigenvalue among the lowest 8.
fn modal_unstable(th: Theory, theta: f64) -> Option<&'static str> {
    let sol = problem(th, [0.0; 3], theta)
        .analysis(Analysis::Modal {
            modes: 8,
            prestress: true,
            tolerance: TOL,
        })
        .solve()
        .ok()?;
    sol.modes.iter().find_map(|m| match m.kind {
        ModeKind::Complex => Some("flutter"),
        ModeKind::Negative => Some("divergence"),
        _ => None,
    })
}

/// Least-squares slope of `y` against the index over `range`.
fn slope(y: &[f64], range: std::ops::Range<usize>) -> f64 {
    let n = range.len() as f64;
    let xm = range.clone().map(|i| i as f64).sum::<f64>() / n;
    let ym = range.clone().map(|i| y[i]).sum::<f64>() / n;
    let sxy: f64 = range.clone().map(|i| (i as f64 - xm) * (y[i] - ym)).sum();
    let sxx: f64 = range.map(|i| (i as f64 - xm).powi(2)).sum();
    sxy / sxx
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps: usize = args
        .iter()
        .position(|a| a == "--steps")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(100_000);
    if let Some(i) = args.iter().position(|a| a == "--probe") {
        // `--probe THETA SCALE`: the growth of enhanced at one pre-twist with the release force
        // scaled (the amplitude dependence of the dynamic threshold)
        let theta: f64 = args.get(i + 1).and_then(|s| s.parse().ok()).unwrap_or(2.6);
        let scale: f64 = args.get(i + 2).and_then(|s| s.parse().ok()).unwrap_or(1.0);
        let dt = 1.0 / 256.0;
        let eq = equilibrium(Theory::Enhanced, theta);
        let p = problem(Theory::Enhanced, [0.0, scale, scale], theta);
        let (tips, ok) = library(&p, dt, steps, 1.0);
        let a: Vec<f64> = tips.iter().map(|t| amplitude(t, &eq)).collect();
        let k = a.len() / 10;
        println!(
            "amplitude at release {:.3e}, max over the first 10 % {:.3e}, over the last 10 % {:.3e}",
            a[0],
            a[..k].iter().fold(0.0f64, |x, &y| x.max(y)),
            a[a.len() - k..].iter().fold(0.0f64, |x, &y| x.max(y))
        );
        println!(
            "enhanced theta = {theta}, force x {scale}: converged {ok}, growth {:.4}, max / release {:.4}",
            growth(&tips, &eq, steps),
            amplification_ratio(&tips, &eq, steps)
        );
        return;
    }
    if let Some(i) = args.iter().position(|a| a == "--jacobian") {
        // `--jacobian THETA`: the assembled tangent of enhanced at the twisted equilibrium
        // against central differences of the residual (free dofs)
        let theta: f64 = args.get(i + 1).and_then(|s| s.parse().ok()).unwrap_or(2.6);
        let st = problem(Theory::Enhanced, [0.0; 3], theta)
            .analysis(Analysis::Static {
                steps: 1,
                tolerance: TOL,
                max_iterations: 30,
            })
            .solve()
            .expect("static");
        let q = st.q.clone();
        // the dynamic variant's discretization (what the modal analysis and the time
        // integration assemble), or the static one with `--static-kernel`
        let dynsol = dynamic(
            problem(Theory::Enhanced, [0.0; 3], theta),
            1.0 / 256.0,
            1,
            1.0,
        )
        .solve()
        .expect("dynamic setup");
        let d = if args.iter().any(|a| a == "--static-kernel") {
            &st.disc
        } else {
            &dynsol.disc
        };
        println!("variant {}", d.kernel.info().name);
        let mut sys = SparseSystem::new(d).expect("system");
        let mut r = vec![0.0; d.ndof];
        d.assemble(&q, &mut r, Some(&mut sys.vals), 1.0)
            .expect("tangent");
        let n = d.nfree();
        let mut k = vec![vec![0.0; n]; n];
        for c in 0..n {
            for p in d.col_ptr[c]..d.col_ptr[c + 1] {
                k[d.row_idx[p]][c] += sys.vals[p];
            }
        }
        let (mut worst, mut kmax) = (0.0f64, 0.0f64);
        for c in 0..n {
            let g = d.global_of[c];
            let h = 1e-6 * (1.0 + q[g].abs());
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[g] += h;
            qm[g] -= h;
            let (rp, rm) = (internal(d, &qp), internal(d, &qm));
            for row in 0..n {
                let gr = d.global_of[row];
                let fd = (rp[gr] - rm[gr]) / (2.0 * h);
                worst = worst.max((fd - k[row][c]).abs());
                kmax = kmax.max(k[row][c].abs());
            }
        }
        println!(
            "enhanced theta = {theta}: max |K_fd - K| / max |K| = {:.3e}",
            worst / kmax
        );
        // the trapezoidal rule on the linearisation M x'' + K x = 0 (dense, this tangent),
        // from the released force's displacement: (2 M / h^2 + K / 2) q1 =
        // 2 M / h^2 (q0 + h v0) - K q0 / 2, v1 = 2 (q1 - q0) / h - v0
        let mut ms = SparseSystem::new(d).expect("system");
        let z = vec![0.0; d.ndof];
        let mut rr = vec![0.0; d.ndof];
        d.assemble_inertia(
            &q,
            &z,
            &z,
            &mut rr,
            Some(&mut ms.vals),
            InertiaCoeffs {
                cm: 1.0,
                cg: 0.0,
                ck: 0.0,
            },
        )
        .expect("mass");
        let mut m = vec![vec![0.0; n]; n];
        for c in 0..n {
            for p in d.col_ptr[c]..d.col_ptr[c + 1] {
                m[d.row_idx[p]][c] += ms.vals[p];
            }
        }
        let h = 1.0 / 256.0;
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| 2.0 * m[i][j] / (h * h) + 0.5 * k[i][j])
                    .collect()
            })
            .collect();
        let forced = problem(Theory::Enhanced, [0.0, 1.0, 1.0], theta)
            .analysis(Analysis::Static {
                steps: 1,
                tolerance: TOL,
                max_iterations: 30,
            })
            .solve()
            .expect("static");
        let mut qf = vec![0.0; n];
        d.restrict(&forced.q, &mut qf);
        let mut qe = vec![0.0; n];
        d.restrict(&q, &mut qe);
        let mut x0: Vec<f64> = (0..n).map(|i| qf[i] - qe[i]).collect();
        let mut v0 = vec![0.0; n];
        let nsteps = 20_000;
        let mut amp = vec![];
        for _ in 0..nsteps {
            let rhs: Vec<f64> = (0..n)
                .map(|i| {
                    (0..n)
                        .map(|j| {
                            2.0 * m[i][j] / (h * h) * (x0[j] + h * v0[j]) - 0.5 * k[i][j] * x0[j]
                        })
                        .sum()
                })
                .collect();
            let x1 = gauss(a.clone(), rhs);
            for i in 0..n {
                v0[i] = 2.0 * (x1[i] - x0[i]) / h - v0[i];
            }
            x0 = x1;
            amp.push(norm(&x0));
        }
        let kk = nsteps / 10;
        let first = amp[..kk].iter().fold(0.0f64, |p, &b| p.max(b));
        let last = amp[nsteps - kk..].iter().fold(0.0f64, |p, &b| p.max(b));
        println!(
            "linearised trapezoidal, {nsteps} steps: growth {:.4e}",
            last / first
        );
        return;
    }
    let s = section();
    let omega1 = 1.875_104_068_711_961f64.powi(2) * (s.e * s.iy / (s.rho * s.a)).sqrt();
    let t1 = 2.0 * std::f64::consts::PI / omega1;
    // A power of 2 (T_1 / 30.6): the library's time t = sum of the steps is then exact, and
    // the last step lands on t_end (docs/RELIABILITY.md: with a dt that is not, the sum's
    // round-off can leave a sliver of a final step that Newton cannot solve).
    let dt = 1.0 / 256.0;
    let ref_steps = (2.0 * t1 / dt).ceil() as usize; // 2 periods of the slowest mode
    println!(
        "cantilever L = {L} m, 0.02 x 0.01 steel, {ELEMENTS} Hermite elements, 3D, rotary_inertia = false; omega_1 = {omega1:.4} rad/s (Euler-Bernoulli, w plane), dt = 2^-8 s = T_1 / {:.2}, {steps} steps ({:.0} periods)\n",
        t1 / dt,
        steps as f64 * dt / t1
    );

    let tables = !args.iter().any(|a| a == "--threshold-only");
    // --- linear theory: rho_inf = 1, 0.9, 0.5 --------------------------------------------
    // released from a tip force along z: the w plane only, ~97 % of the energy in mode 1
    println!("## Linear theory, free vibration from a static tip force (0, 0, -20 N)\n");
    println!("| rho_inf | Omega_1 = omega_1 dt | rho(Omega_1) | predicted d ln E / step = 2 ln rho | measured (fit, 2nd half) | ratio | max abs(E_n / E_0 - 1) | drift / step (fit) | tip vs library |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let lin = problem(Theory::Linear, [0.0, 0.0, -20.0], 0.0);
    // the discrete first frequency of this mesh (modal analysis), for Omega_1
    let om_fe = lin
        .clone()
        .analysis(Analysis::modal(1))
        .solve()
        .expect("modal")
        .modes[0]
        .omega
        .0;
    for rho in [1.0, 0.9, 0.5] {
        if !tables {
            break;
        }
        let run = replica(&lin, dt, steps, rho);
        let (lib, _) = library(&lin, dt, steps, rho);
        let dtip = lib
            .iter()
            .zip(&run.tip)
            .map(|(a, b)| (a[2] - b[2]).abs())
            .fold(0.0, f64::max)
            / run.tip[0][2].abs();
        // E_0 = U(q_0) = 1/2 q_0.K q_0: from the work identity, the strain energy released is
        // the static work 1/2 F . q_0 = 1/2 |F| |w_tip|
        let e0 = 0.5 * 20.0 * run.tip[0][2].abs();
        let e: Vec<f64> = (0..run.work.len())
            .map(|i| (run.kinetic[i] + run.work[i] + e0) / e0)
            .collect();
        let ln_e: Vec<f64> = e.iter().map(|x| x.ln()).collect();
        let n = e.len();
        let measured = slope(&ln_e, n / 2..n);
        let om = om_fe * dt;
        let rr = spectral_radius(rho, om);
        let predicted = 2.0 * rr.ln();
        let worst = e.iter().map(|x| (x - 1.0).abs()).fold(0.0, f64::max);
        let drift = slope(&e, 0..n);
        let ratio = if predicted != 0.0 {
            format!("{:.4}", measured / predicted)
        } else {
            "-".into()
        };
        println!(
            "| {rho} | {om:.5} | {rr:.12} | {predicted:.4e} | {measured:.4e} | {ratio} | {worst:.2e} | {drift:.2e} | {dtip:.1e} |"
        );
    }
    println!(
        "\nspectral radius check: rho(Omega -> 1e6) = {:.6} / {:.6} / {:.6} for rho_inf = 1 / 0.9 / 0.5\n",
        spectral_radius(1.0, 1e6),
        spectral_radius(0.9, 1e6),
        spectral_radius(0.5, 1e6)
    );

    // --- twisted: the modal threshold, then the dynamic one (bisection) -------------------
    let force = [0.0, 1.0, 1.0];
    let theories = [Theory::Naive, Theory::Enhanced, Theory::Exact, Theory::Rod];
    println!("## Pre-twist theta (tip rotation held), release from a tip force (0, 1, 1) N, rho_inf = 1\n");
    println!("| theory | theta | growth (last / first 10 % max amplitude) | max abs(E_n) / E_ref | drift / step of E / E_ref (fit) | tip vs library |");
    println!("|---|---|---|---|---|---|");
    for th in theories {
        for theta in [0.0, 2.0, 3.0] {
            if !tables {
                break;
            }
            let p = problem(th, force, theta);
            let eq = equilibrium(th, theta);
            let run = replica(&p, dt, steps, 1.0);
            let (lib, _) = library(&p, dt, steps, 1.0);
            let dtip = lib
                .iter()
                .zip(&run.tip)
                .map(|(a, b)| amplitude(a, b))
                .fold(0.0, f64::max)
                / amplitude(&run.tip[0], &eq);
            let n = run.work.len();
            let eref = run.kinetic[..ref_steps.min(n)]
                .iter()
                .fold(0.0f64, |a, &b| a.max(b));
            let e: Vec<f64> = (0..n)
                .map(|i| (run.kinetic[i] + run.work[i]) / eref)
                .collect();
            let worst = e.iter().map(|x| x.abs()).fold(0.0, f64::max);
            let drift = slope(&e, 0..n);
            let g = growth(&run.tip, &eq, steps);
            let g = if run.converged {
                format!("{g:.3}")
            } else {
                format!("ran away (Newton failed at step {n})")
            };
            println!(
                "| {} | {theta} | {g} | {worst:.3e} | {drift:.2e} | {dtip:.1e} |",
                th.name()
            );
        }
    }

    println!(
        "\n## Smallest pre-twist at which the free vibration grows (bisection, rho_inf = 1)\n"
    );
    println!("| theory | modal (prestressed) threshold | kind | dynamic threshold (max amplitude > 100 x the release within {steps} steps) |");
    println!("|---|---|---|---|");
    let theta_max = 5.0;
    for th in theories {
        let unstable = |t: f64| modal_unstable(th, t).is_some();
        let (modal, kind) = if unstable(theta_max) {
            let (mut lo, mut hi) = (0.0, theta_max);
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if unstable(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            (format!("{hi:.6}"), modal_unstable(th, hi).unwrap_or("-"))
        } else {
            (format!("none up to {theta_max}"), "-")
        };
        let grows = |t: f64| {
            let eq = equilibrium(th, t);
            let (tips, ok) = library(&problem(th, force, t), dt, steps, 1.0);
            !ok || amplification_ratio(&tips, &eq, steps) > 100.0
        };
        // bisection on [0, theta_max], or from the modal threshold up when there is one (the
        // linearised motion is bounded below it; that the start does not grow is checked)
        let lo0 = modal.parse::<f64>().map(|m| 0.98 * m).unwrap_or(0.0);
        let dynamic = if grows(lo0) {
            format!("grows already at {lo0:.4}")
        } else if grows(theta_max) {
            let (mut lo, mut hi) = (lo0, theta_max);
            for _ in 0..8 {
                let mid = 0.5 * (lo + hi);
                if grows(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            format!("in ({lo:.4}, {hi:.4}]")
        } else {
            format!("none up to {theta_max}")
        };
        println!("| {} | {modal} | {kind} | {dynamic} |", th.name());
    }
}
