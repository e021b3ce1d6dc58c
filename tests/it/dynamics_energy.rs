//! Energy behaviour and period of generalized-alpha free vibration (linear theory).
//!
//! `Solution` exposes the final displacement coefficients `q` but neither the velocity nor
//! the per-step states, so the state after `n` steps is obtained by solving with
//! `t_end = n dt` (the steps are deterministic: the first `n` steps of a longer run are the
//! same computation), and the velocity is reconstructed from the displacements with the
//! integrator's own Newmark relations. `K q` and `M x` come from the public assembly
//! (`Discretization::assemble`, `assemble_inertia`), so the energy
//! `E = 1/2 v.M v + 1/2 q.K q` is measured independently of the time stepper.
// Index loops over matrix rows and columns read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use enbeam::assembly::{Discretization, InertiaCoeffs, SparseSystem};
use enbeam::{Analysis, End, FieldsChoice, Initial, Problem, Section, Theory};

/// `Iy = b h^3 / 12` of the 0.02 x 0.01 rectangle, computed here (not by the library).
const IY: f64 = 0.02 * 0.01 * 0.01 * 0.01 / 12.0;

fn section() -> Section {
    Section::rectangle(2.1e11, 8.1e10, 7850.0, 0.02, 0.01)
}

/// Cantilever released from the static state under a tip force and torque (every field
/// moves: axial, both bending planes, torsion).
fn problem(dt: f64, steps: usize, rho_inf: f64) -> Problem {
    Problem::new(1.0, section())
        .elements(6)
        .theory(Theory::Linear)
        .rotary_inertia(false)
        .fields(FieldsChoice::ThreeD)
        .clamp(End::Start)
        .tip_force([2.0e4, 30.0, -20.0])
        .tip_moment([15.0, 0.0, 0.0])
        .analysis(Analysis::Dynamic {
            dt,
            t_end: steps as f64 * dt,
            rho_inf,
            initial: Initial::Static,
            tolerance: 1e-12,
        })
}

/// The state `q_n` after `n` steps (n = 0: the static initial state).
fn state(dt: f64, n: usize, rho_inf: f64) -> (Vec<f64>, enbeam::Solution) {
    if n == 0 {
        // one step solved, the initial state read back from a zero-length reference: the
        // static solve of the same loads (Initial::Static starts from it)
        let p = problem(dt, 1, rho_inf).analysis(Analysis::Static {
            steps: 1,
            tolerance: 1e-12,
            max_iterations: 30,
        });
        let s = p.solve().unwrap();
        let sol = problem(dt, 1, rho_inf).solve().unwrap();
        return (s.q.clone(), sol);
    }
    let sol = problem(dt, n, rho_inf).solve().unwrap();
    assert!(sol.converged, "{:?}", sol.message);
    assert_eq!(
        sol.history.len(),
        n + 1,
        "step cutting changed the step sequence"
    );
    (sol.q.clone(), sol)
}

/// Internal force `K q` (global).
fn kq(d: &Discretization, q: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; d.ndof];
    d.assemble(q, &mut r, None, 1.0).unwrap();
    r
}

/// `M x` (global), with the displacement state `q` (irrelevant for the linear kernel).
fn mx(d: &Discretization, x: &[f64]) -> Vec<f64> {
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
    .unwrap();
    r
}

/// `M^-1 f` on the free dofs (fixed dofs zero).
fn minv(d: &Discretization, f: &[f64]) -> Vec<f64> {
    let mut sys = SparseSystem::new(d).unwrap();
    let z = vec![0.0; d.ndof];
    let mut r = vec![0.0; d.ndof];
    d.assemble_inertia(
        &z,
        &z,
        &z,
        &mut r,
        Some(&mut sys.vals),
        InertiaCoeffs {
            cm: 1.0,
            cg: 0.0,
            ck: 0.0,
        },
    )
    .unwrap();
    let mut rf = vec![0.0; d.nfree()];
    d.restrict(f, &mut rf);
    sys.solve(&mut rf).unwrap();
    let mut out = vec![0.0; d.ndof];
    for (i, &g) in d.global_of.iter().enumerate() {
        out[g] = rf[i];
    }
    out
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `(strain, kinetic)` energy of the state `(q, v)`.
fn energy(d: &Discretization, q: &[f64], v: &[f64]) -> (f64, f64) {
    (0.5 * dot(q, &kq(d, q)), 0.5 * dot(v, &mx(d, v)))
}

/// Generalized-alpha constants `(alpha_m, alpha_f, gamma, beta)` (Chung-Hulbert).
fn constants(rho: f64) -> (f64, f64, f64, f64) {
    let am = (2.0 * rho - 1.0) / (rho + 1.0);
    let af = rho / (rho + 1.0);
    (am, af, 0.5 - am + af, 0.25 * (1.0 - am + af).powi(2))
}

fn first_omega(i: f64) -> f64 {
    let s = section();
    1.875_104_068_711_961f64.powi(2) * (s.e * i / (s.rho * s.a)).sqrt()
}

#[test]
fn rho_inf_one_conserves_energy_over_1000_steps() {
    // rho_inf = 1: alpha_m = alpha_f = 1/2, gamma = 1/2, beta = 1/4: the trapezoidal rule,
    // which conserves E = 1/2 v.M v + 1/2 q.K q of a linear system exactly; with the
    // consistent start M a_0 = -K q_0 the balance M a_n + K q_n = 0 holds at every step, so
    // v_n = (q_n - q_{n-1}) / dt + dt / 4 (a_{n-1} + a_n), a = -M^-1 K q. Round-off: each
    // step solves to a relative residual <= 1e-12 (linear: one Newton step to ~1e-15), the
    // reconstruction divides a difference of displacements by dt (relative cancellation
    // |q| / (|v| dt) ~ 1 / (omega_1 dt) ~ 30), so E drifts by <= ~1e-12 per 1000 steps;
    // asserted |E_n / E_0 - 1| < 1e-10 for n up to 1000 (measured 7e-12), while a period elongation error in
    // gamma or beta (e.g. gamma = 0.51) changes E by ~1e-2 over 1000 steps.
    let t1 = 2.0 * std::f64::consts::PI / first_omega(IY);
    let dt = t1 / 200.0; // 1000 steps = 5 periods of the slowest mode
    let (q0, sol) = state(dt, 0, 1.0);
    let d = &sol.disc;
    let e0 = energy(d, &q0, &vec![0.0; d.ndof]);
    assert!(e0.0 > 0.0 && e0.1 == 0.0);
    let accel = |q: &[f64]| -> Vec<f64> { minv(d, &kq(d, q)).iter().map(|x| -x).collect() };
    let mut worst = 0.0f64;
    let mut kinetic_seen = 0.0f64;
    for n in [1, 2, 3, 10, 37, 100, 250, 333, 500, 777, 999, 1000] {
        let (qa, _) = state(dt, n - 1, 1.0);
        let (qb, _) = state(dt, n, 1.0);
        let (aa, ab) = (accel(&qa), accel(&qb));
        let v: Vec<f64> = (0..d.ndof)
            .map(|i| (qb[i] - qa[i]) / dt + 0.25 * dt * (aa[i] + ab[i]))
            .collect();
        let (u, k) = energy(d, &qb, &v);
        let rel = (u + k) / e0.0 - 1.0;
        kinetic_seen = kinetic_seen.max(k / e0.0);
        eprintln!("n = {n}: strain {u:e}, kinetic {k:e}, (E_n - E_0) / E_0 = {rel:e}");
        worst = worst.max(rel.abs());
    }
    // the test sees real exchange between strain and kinetic energy
    assert!(kinetic_seen > 0.3, "kinetic share {kinetic_seen}");
    assert!(worst < 1e-10, "energy drift {worst:e}");
}

/// Dense free x free matrix of a CSC pattern's values.
fn dense(d: &Discretization, vals: &[f64]) -> Vec<Vec<f64>> {
    let n = d.nfree();
    let mut a = vec![vec![0.0; n]; n];
    for c in 0..n {
        for k in d.col_ptr[c]..d.col_ptr[c + 1] {
            a[d.row_idx[k]][c] += vals[k];
        }
    }
    a
}

/// Solves `A x = b` (dense) by Gaussian elimination with partial pivoting.
fn solve_dense(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i][k].abs().partial_cmp(&a[j][k].abs()).unwrap())
            .unwrap();
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..n {
            let f = a[i][k] / a[k][k];
            for j in k..n {
                a[i][j] -= f * a[k][j];
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = vec![0.0; n];
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[k][j] * x[j]).sum();
        x[k] = (b[k] - s) / a[k][k];
    }
    x
}

fn matvec(a: &[Vec<f64>], x: &[f64]) -> Vec<f64> {
    a.iter().map(|r| dot(r, x)).collect()
}

#[test]
fn rho_inf_below_one_matches_an_independent_generalized_alpha_and_dissipates() {
    // Monotone decay of E = 1/2 v.M v + 1/2 q.K q between steps is NOT a property of
    // generalized-alpha with rho_inf < 1: on a single mode (same recursion) the energy
    // rises in some steps by ~1e-5 relative at omega dt = 0.1 and, through the velocity
    // overshoot of the first steps, by a factor 1.5 at omega dt = 20 (rho_inf = 0.6). This
    // cantilever's torsion and axial modes have omega dt = 3.0 and 4.9 (first modes) and far
    // more for the higher ones, and the energy doubles in the first step (measured: E_1 / E_0
    // = 2.10, E_2 / E_0 = 2.47, then 57 of 400 steps rise), so the test checks instead:
    //   (1) the solver's q_n equal those of an independent dense generalized-alpha
    //       (Chung-Hulbert, written here on the assembled K and M: balance
    //       (1 - am) M a_{n+1} + am M a_n + K ((1 - af) q_{n+1} + af q_n) = 0 with the
    //       Newmark updates) at sampled steps up to 400: relative difference < 1e-9
    //       (measured <= 9.3e-13; both solve each step to round-off, ~1e-14; the recursion
    //       does not amplify errors, its spectral radius is <= 1);
    //   (2) over 400 steps (2 periods of the slowest mode) the energy decreases by > 5 %
    //       (measured: 94 %, most of the initial energy is axial, in stiff modes)
    //       with rho_inf = 0.6 (the stiff modes are damped towards rho_inf^n), while
    //       rho_inf = 1 conserves it (the test above).
    let rho = 0.6;
    let (am, af, g, b) = constants(rho);
    let t1 = 2.0 * std::f64::consts::PI / first_omega(IY);
    let dt = t1 / 200.0;
    let (q0, sol) = state(dt, 0, rho);
    let d = &sol.disc;
    let mut sys = SparseSystem::new(d).unwrap();
    let mut r = vec![0.0; d.ndof];
    d.assemble(&q0, &mut r, Some(&mut sys.vals), 1.0).unwrap();
    let k = dense(d, &sys.vals);
    sys.clear();
    let z = vec![0.0; d.ndof];
    d.assemble_inertia(
        &z,
        &z,
        &z,
        &mut r,
        Some(&mut sys.vals),
        InertiaCoeffs {
            cm: 1.0,
            cg: 0.0,
            ck: 0.0,
        },
    )
    .unwrap();
    let m = dense(d, &sys.vals);
    let nf = d.nfree();
    let mut q = vec![0.0; nf];
    d.restrict(&q0, &mut q);
    let mut v = vec![0.0; nf];
    let mut a = solve_dense(m.clone(), matvec(&k, &q).iter().map(|x| -x).collect());
    let lhs: Vec<Vec<f64>> = (0..nf)
        .map(|i| {
            (0..nf)
                .map(|j| (1.0 - am) * m[i][j] + (1.0 - af) * b * dt * dt * k[i][j])
                .collect()
        })
        .collect();
    let e = |q: &[f64], v: &[f64]| 0.5 * dot(q, &matvec(&k, q)) + 0.5 * dot(v, &matvec(&m, v));
    let e0 = e(&q, &v);
    let qscale = q.iter().fold(0.0f64, |x, y| x.max(y.abs()));
    let samples = [1, 2, 7, 50, 151, 400];
    let mut energies = vec![e0];
    let mut worst = 0.0f64;
    for n in 1..=400 {
        let pred: Vec<f64> = (0..nf)
            .map(|i| q[i] + dt * v[i] + dt * dt * (0.5 - b) * a[i])
            .collect();
        let kp = matvec(
            &k,
            &(0..nf)
                .map(|i| (1.0 - af) * pred[i] + af * q[i])
                .collect::<Vec<_>>(),
        );
        let ma = matvec(&m, &a);
        let rhs: Vec<f64> = (0..nf).map(|i| -am * ma[i] - kp[i]).collect();
        let a1 = solve_dense(lhs.clone(), rhs);
        for i in 0..nf {
            let q1 = pred[i] + dt * dt * b * a1[i];
            v[i] += dt * ((1.0 - g) * a[i] + g * a1[i]);
            q[i] = q1;
        }
        a = a1;
        energies.push(e(&q, &v));
        if samples.contains(&n) {
            let (qs, _) = state(dt, n, rho);
            let mut qf = vec![0.0; nf];
            d.restrict(&qs, &mut qf);
            let diff = (0..nf).fold(0.0f64, |x, i| x.max((qf[i] - q[i]).abs())) / qscale;
            eprintln!(
                "n = {n}: solver vs independent generalized-alpha {diff:e}, E / E0 = {}",
                energies[n] / e0
            );
            worst = worst.max(diff);
        }
    }
    let rise = energies
        .windows(2)
        .map(|w| (w[1] - w[0]) / w[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let steps_up = energies.windows(2).filter(|w| w[1] > w[0]).count();
    let loss = 1.0 - energies[400] / e0;
    eprintln!(
        "rho_inf {rho}: E_400 / E_0 = {}, loss {loss:e}; largest one-step rise {rise:e}, {steps_up} of 400 steps rise",
        energies[400] / e0
    );
    assert!(
        worst < 1e-9,
        "solver differs from generalized-alpha by {worst:e}"
    );
    assert!(loss > 0.05, "no dissipation: {loss:e}");
}

#[test]
fn free_vibration_period_from_a_static_tip_deflection() {
    // Released from the static deflection under a tip force along z (the weaker plane, Iy):
    // the tip moves mostly in mode 1 (about 97 % of the tip deflection), period
    // T = 2 pi / (1.8751^2 sqrt(E Iy / (rho A L^4))). Errors, stated:
    //   time step: the trapezoidal rule (rho_inf = 1) lengthens it to
    //     T_h = 2 pi dt / (2 atan(omega dt / 2)), i.e. by (omega dt)^2 / 12 = 3.3e-4 at
    //     dt = T / 100;
    //   space: 8 Hermite elements, omega too high by (beta h)^4 / 1440 = 3.3e-7;
    //   measurement: the higher modes (~3 % of the tip) shift each zero crossing by up to
    //     ~0.03 / (2 pi) T; the period is the first-to-last crossing time over 40 periods
    //     divided by 40: <= 2 x 5e-3 / 40 = 2.5e-4.
    // Asserted: |T_measured / T_h - 1| < 3e-4 and, against the continuum formula,
    // |T_measured / T - 1 - (omega dt)^2 / 12| < 3e-4 (an Iy / Iz swap is a factor 2, a
    // missing rotary-inertia switch or a mass error of 1 % moves it by > 5e-3).
    let s = section();
    let omega = first_omega(IY);
    let t = 2.0 * std::f64::consts::PI / omega;
    let dt = t / 100.0;
    let periods = 40.0;
    let sol = Problem::new(1.0, s)
        .elements(8)
        .theory(Theory::Linear)
        .rotary_inertia(false)
        .clamp(End::Start)
        .tip_force([0.0, 0.0, -50.0])
        .analysis(Analysis::Dynamic {
            dt,
            t_end: (periods + 0.5) * t,
            rho_inf: 1.0,
            initial: Initial::Static,
            tolerance: 1e-12,
        })
        .solve()
        .unwrap();
    assert!(sol.converged);
    let h = &sol.history;
    let mut cross = vec![];
    for k in 1..h.len() {
        let (a, b) = (h[k - 1].tip[2], h[k].tip[2]);
        if (a > 0.0) != (b > 0.0) {
            cross.push(h[k - 1].t + (h[k].t - h[k - 1].t) * a / (a - b));
        }
    }
    let n = cross.len();
    assert!(n >= 78, "{n} crossings");
    let measured = (cross[n - 1] - cross[0]) / ((n - 1) as f64 / 2.0);
    let th = 2.0 * std::f64::consts::PI * dt / (2.0 * (omega * dt / 2.0).atan());
    let elong = (omega * dt).powi(2) / 12.0;
    eprintln!(
        "period: measured {measured}, continuum {t} (rel {:e}, time-step elongation {elong:e}), trapezoidal {th} (rel {:e})",
        measured / t - 1.0,
        measured / th - 1.0
    );
    assert!((measured / th - 1.0).abs() < 3e-4);
    assert!((measured / t - 1.0 - elong).abs() < 3e-4);
}
