//! Long free vibration (CI-sized: 10^4 - 2 10^4 generalized-alpha steps) of a cantilever
//! released from a static tip-load state; `examples/long_dynamics.rs` runs the 10^5-step study
//! (docs/RELIABILITY.md, "Long dynamics").
//!
//! - linear theory, `rho_inf = 1`: the energy `1/2 v.M v + 1/2 q.K q` after 2 10^4 steps equals
//!   the initial one to a round-off bound;
//! - linear theory, `rho_inf = 0.5`: the decay of the first mode matches the spectral radius
//!   of the scheme's amplification matrix at the mode's `omega dt`;
//! - pre-twist (tip rotation held): enhanced does not grow below its measured flutter threshold
//!   (2.570 rad at this mesh) and grows above it; naive does not.
//!
//! tests/it/dynamics_energy.rs holds the short (1000-step, 3D) energy and period tests.
// Index loops over dofs read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use enbeam::assembly::{Discretization, InertiaCoeffs, SparseSystem};
use enbeam::solution::ModeKind;
use enbeam::{Analysis, End, Field, FieldsChoice, Initial, Problem, Section, Theory};

fn section() -> Section {
    Section::rectangle(2.1e11, 8.1e10, 7850.0, 0.02, 0.01)
}

/// Planar linear cantilever released from a static tip force along y (bending with Iz).
fn planar(steps: usize, dt: f64, rho_inf: f64) -> Problem {
    Problem::new(1.0, section())
        .elements(4)
        .theory(Theory::Linear)
        .rotary_inertia(false)
        .fields(FieldsChoice::Planar)
        .clamp(End::Start)
        .tip_force([0.0, -20.0, 0.0])
        .analysis(Analysis::Dynamic {
            dt,
            t_end: steps as f64 * dt,
            rho_inf,
            initial: Initial::Static,
            tolerance: 1e-10,
        })
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn kq(d: &Discretization, q: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; d.ndof];
    d.assemble(q, &mut r, None, 1.0).unwrap();
    r
}

fn mass(d: &Discretization, x: &[f64], sys: Option<&mut SparseSystem>) -> Vec<f64> {
    let z = vec![0.0; d.ndof];
    let mut r = vec![0.0; d.ndof];
    d.assemble_inertia(
        &z,
        &z,
        x,
        &mut r,
        sys.map(|s| &mut s.vals[..]),
        InertiaCoeffs {
            cm: 1.0,
            cg: 0.0,
            ck: 0.0,
        },
    )
    .unwrap();
    r
}

/// `-M^-1 K q` on the free dofs (the acceleration of the trapezoidal rule, below).
fn accel(d: &Discretization, q: &[f64]) -> Vec<f64> {
    let mut sys = SparseSystem::new(d).unwrap();
    mass(d, &vec![0.0; d.ndof], Some(&mut sys));
    let mut rf = vec![0.0; d.nfree()];
    d.restrict(&kq(d, q), &mut rf);
    sys.solve(&mut rf).unwrap();
    let mut out = vec![0.0; d.ndof];
    for (i, &g) in d.global_of.iter().enumerate() {
        out[g] = -rf[i];
    }
    out
}

#[test]
fn linear_rho_inf_one_keeps_the_energy_over_2e4_steps() {
    // rho_inf = 1 is the trapezoidal rule (alpha_m = alpha_f = gamma = 1/2, beta = 1/4),
    // which conserves E = 1/2 v.M v + 1/2 q.K q of a linear system exactly; from the
    // consistent start M a_n = -K q_n at every step, so v_N = (q_N - q_{N-1}) / dt +
    // dt / 4 (a_{N-1} + a_N) (the Newmark relations) is reconstructed from two runs of N - 1 and
    // N steps (deterministic: the same first N - 1 steps).
    // Bound: each step is solved to a relative residual <= 1e-12 (linear: one Newton step,
    // measured ~1e-15); a residual error r changes E by at most |r| |dq| ~ 1e-12 |F| |q|
    // (omega dt) per step, i.e. 1e-12 * 0.2 relative, at most 4e-9 if every one of the
    // 2 10^4 errors added up; round-off alone drifts ~1e-15 per step
    // (examples/long_dynamics.rs: 1.4e-15 per step, 2.7e-12 after 2000 steps). Asserted
    // |E_N / E_0 - 1| < 1e-8. A scheme off the trapezoidal rule by 1e-3 in gamma would damp
    // the mode by (gamma - 1/2) Omega^2 ~ 1e-4 per step: E_N / E_0 ~ e^-2.
    let n = 20_008; // not at a turning point: kinetic and strain energy both present
                    // A power of 2 (Omega_1 = 0.205, 30.6 steps a period, 650 periods), so that the
                    // library's time sum is exact and the last step lands on t_end (docs/RELIABILITY.md).
    let dt = 1.0 / 512.0;
    let a = planar(n - 1, dt, 1.0).solve().unwrap();
    let b = planar(n, dt, 1.0).solve().unwrap();
    assert!(a.converged && b.converged, "{:?}", b.message);
    assert_eq!(b.history.len(), n + 1, "step cutting changed the steps");
    let d = &b.disc;
    let q0 = planar(1, dt, 1.0)
        .analysis(Analysis::Static {
            steps: 1,
            tolerance: 1e-12,
            max_iterations: 30,
        })
        .solve()
        .unwrap()
        .q;
    let e0 = 0.5 * dot(&q0, &kq(d, &q0));
    let (qa, qb) = (&a.q, &b.q);
    let (aa, ab) = (accel(d, qa), accel(d, qb));
    let v: Vec<f64> = (0..d.ndof)
        .map(|i| (qb[i] - qa[i]) / dt + 0.25 * dt * (aa[i] + ab[i]))
        .collect();
    let kinetic = 0.5 * dot(&v, &mass(d, &v, None));
    let e = 0.5 * dot(qb, &kq(d, qb)) + kinetic;
    let rel = e / e0 - 1.0;
    eprintln!(
        "E_N / E_0 - 1 = {rel:e} after {n} steps (kinetic share {:.3})",
        kinetic / e
    );
    // the end state is not a turning point: the energy test sees both parts
    assert!(kinetic / e > 0.05, "kinetic share {}", kinetic / e);
    assert!(rel.abs() < 1e-8, "energy drift {rel:e}");
}

/// Spectral radius of generalized-alpha on `x'' + omega^2 x = 0` at `Omega = omega dt`: the
/// largest `|lambda|` of the amplification matrix of `(x, dt v, dt^2 a)` (cubic: one real root
/// by bisection, the quadratic quotient for the other two).
fn spectral_radius(rho: f64, om: f64) -> f64 {
    let am = (2.0 * rho - 1.0) / (rho + 1.0);
    let af = rho / (rho + 1.0);
    let (g, b) = (0.5 - am + af, 0.25 * (1.0 - am + af).powi(2));
    let w2 = om * om;
    let mut a = [[0.0; 3]; 3];
    for j in 0..3 {
        let mut e = [0.0; 3];
        e[j] = 1.0;
        let (x0, v0, a0) = (e[0], e[1], e[2]);
        let a1 = (-am * a0 - w2 * af * x0 - w2 * (1.0 - af) * (x0 + v0 + (0.5 - b) * a0))
            / ((1.0 - am) + w2 * (1.0 - af) * b);
        a[0][j] = x0 + v0 + (0.5 - b) * a0 + b * a1;
        a[1][j] = v0 + (1.0 - g) * a0 + g * a1;
        a[2][j] = a1;
    }
    let tr = a[0][0] + a[1][1] + a[2][2];
    let m2 = a[0][0] * a[1][1] - a[0][1] * a[1][0] + a[0][0] * a[2][2] - a[0][2] * a[2][0]
        + a[1][1] * a[2][2]
        - a[1][2] * a[2][1];
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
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
    let (bq, cq) = (p2 + r, p1 + r * (p2 + r));
    let disc = bq * bq - 4.0 * cq;
    let quad = if disc < 0.0 {
        cq.sqrt()
    } else {
        let s = disc.sqrt();
        (0.5 * (-bq + s)).abs().max((0.5 * (-bq - s)).abs())
    };
    quad.max(r.abs())
}

#[test]
fn spectral_radius_limits() {
    // Omega -> infinity: rho_inf (Chung-Hulbert's design). The three roots meet at -rho_inf
    // there (a defective triple root), so the approach is slow, ~Omega^(-2/3): measured
    // rho - rho_inf = 1.0e-4 (rho_inf = 0), 7.8e-5 (0.5), 6.8e-5 (0.9) at Omega = 1e6;
    // asserted < 2e-4. Omega -> 0: second-order accuracy with a dissipation of order
    // Omega^4 (1 - rho = 7.3e-9 at Omega = 0.1, rho_inf = 0.9): the ratio
    // (1 - rho(0.1)) / (1 - rho(0.05)) is 2^4 = 16 up to the next order, a relative
    // O(Omega^2) = 1 % correction: asserted within 5 %. rho_inf = 1 dissipates nothing.
    for rho in [0.9, 0.5, 0.0] {
        assert!((spectral_radius(rho, 1e6) - rho).abs() < 2e-4, "{rho}");
        let ratio = (1.0 - spectral_radius(rho, 0.1)) / (1.0 - spectral_radius(rho, 0.05));
        assert!((ratio / 16.0 - 1.0).abs() < 0.05, "{rho}: {ratio}");
    }
    for om in [1e-3, 0.157, 1.0, 10.0] {
        // the trapezoidal rule's roots are on the unit circle: round-off only
        assert!((spectral_radius(1.0, om) - 1.0).abs() < 1e-12, "{om}");
    }
}

#[test]
fn rho_inf_half_decays_like_the_spectral_radius_of_the_first_mode() {
    // A single mode of the scheme is x_n = Re(c lambda^n) (+ the spurious root, |lambda_3| <=
    // rho_inf, gone after a few steps), lambda = rho e^{i phi}, so
    // Q_n = x_n^2 - x_{n-1} x_{n+1} = |c|^2 rho^{2n} sin^2 phi exactly, whatever the phase:
    // ln(Q_n2 / Q_n1) = 2 (n2 - n1) ln rho(Omega_1). Measured on the library's tip history
    // (v at s = L) between n1 = 5000 and n2 = 20000. Mode 2 (Omega_2 = 6.27 Omega_1 = 1.29:
    // rho = 0.978 at rho_inf = 0.5) is down by 0.978^5000 ~ 1e-48 at n1 (and the spurious
    // root, 0.0015, after 10 steps). Omega_1 is the mesh's
    // own first frequency (modal analysis of the same discretisation): the recursion is exactly
    // that of the discrete mode. Tolerance 1 % of the predicted decay (-0.956): the remaining
    // errors are the modal frequency's eigen-solver round-off (~1e-12, 1 - rho ~ Omega^4: 4e-12)
    // and the per-step solve (1e-12 relative residual, a relative change of Q ~1e-12 per step:
    // <= 2e-8 over the run); 1 % is far above both and far below the signal of another
    // rho_inf (rho_inf = 0.6 predicts -0.406).
    let rho = 0.5;
    let (n1, n2) = (5000usize, 20_000usize);
    let dt = 1.0 / 512.0; // Omega_1 = 0.205; a power of 2, as above
    let sol = planar(n2 + 1, dt, rho).solve().unwrap();
    assert!(sol.converged, "{:?}", sol.message);
    assert_eq!(sol.history.len(), n2 + 2);
    let om = planar(1, dt, rho)
        .analysis(Analysis::modal(1))
        .solve()
        .unwrap()
        .modes[0]
        .omega
        .0;
    let x: Vec<f64> = sol.history.iter().map(|h| h.tip[1]).collect();
    let q = |n: usize| x[n] * x[n] - x[n - 1] * x[n + 1];
    let measured = (q(n2) / q(n1)).ln();
    let predicted = 2.0 * (n2 - n1) as f64 * spectral_radius(rho, om * dt).ln();
    eprintln!(
        "Omega_1 = {:.5}, ln(Q_n2 / Q_n1) = {measured:.6}, predicted {predicted:.6}",
        om * dt
    );
    assert!(predicted < -0.1, "a decay to measure: {predicted}");
    assert!(
        (measured / predicted - 1.0).abs() < 0.01,
        "{measured} vs {predicted}"
    );
}

/// 3D cantilever (6 elements, the mesh of examples/long_dynamics.rs) with the tip rotation
/// held at `theta`, released from a tip force (0, 1, 1) N; `rho_inf = 1`.
fn twisted(th: Theory, theta: f64, force: [f64; 3], a: Analysis) -> Problem {
    Problem::new(1.0, section())
        .elements(6)
        .theory(th)
        .rotary_inertia(false)
        .fields(FieldsChoice::ThreeD)
        .clamp(End::Start)
        .tip_force(force)
        .prescribe(End::End, Field::Gamma, false, theta)
        .analysis(a)
}

/// Largest transverse tip amplitude (about the twisted equilibrium) over `steps` / the
/// amplitude at the release; infinite when the run stopped (the motion ran away until Newton
/// failed). Below a flutter threshold the motion is linear in the release and this ratio is
/// the bounded transient amplification of two nearly coalescing modes; above it the amplitude
/// grows until the nonlinear terms stop it (a limit cycle near 1 m) or the run fails.
fn growth(th: Theory, theta: f64, steps: usize) -> f64 {
    let dt = 1.0 / 256.0; // T_1 / 30.6, a power of 2 (see above)
    let eq = twisted(th, theta, [0.0; 3], Analysis::statics())
        .solve()
        .unwrap()
        .tip();
    let sol = twisted(
        th,
        theta,
        [0.0, 1.0, 1.0],
        Analysis::Dynamic {
            dt,
            t_end: steps as f64 * dt,
            rho_inf: 1.0,
            initial: Initial::Static,
            tolerance: 1e-10,
        },
    )
    .solve()
    .unwrap();
    if !sol.converged {
        eprintln!("{} theta = {theta}: {:?}", th.name(), sol.message);
        return f64::INFINITY;
    }
    let amp = |t: &[f64; 4]| ((t[1] - eq[1]).powi(2) + (t[2] - eq[2]).powi(2)).sqrt();
    let a0 = amp(&sol.history[0].tip);
    sol.history.iter().map(|p| amp(&p.tip)).fold(0.0, f64::max) / a0
}

fn modal_complex(th: Theory, theta: f64) -> bool {
    let sol = twisted(
        th,
        theta,
        [0.0; 3],
        Analysis::Modal {
            modes: 8,
            prestress: true,
            tolerance: 1e-10,
        },
    )
    .solve()
    .unwrap();
    sol.modes.iter().any(|m| m.kind == ModeKind::Complex)
}

#[test]
fn enhanced_free_vibration_grows_above_its_pre_twist_threshold_naive_does_not() {
    // Measured (examples/long_dynamics.rs, this mesh, docs/RELIABILITY.md "Long dynamics"):
    // the enhanced tangent linearised at the twisted state gets a complex pair (flutter) at
    // theta_c = 2.570 rad, and the free vibration grows from there on (bisection of the time
    // integration, docs/RELIABILITY.md); naive has no complex eigenvalue up to theta = 5 (its
    // circulatory term couples w to v one way only) and does not grow. Margins: theta = 2.3
    // (10 % below) and 2.9 (13 % above; modal Im omega ~ 10 rad/s, e-folding in ~30 steps).
    // Bounds on max amplitude / release amplitude: below, the motion is linear in the release
    // and only the transient amplification of the two nearly coalescing bending modes shows
    // (measured 5.9 at 2.3, 12 at 2.5, 1.0 for naive): asserted < 30; above, the amplitude
    // grows to the nonlinear regime, a limit cycle of ~1 m from a 3e-4 m release (3000x), or
    // runs away until Newton fails (infinite; measured at 2.9): asserted > 100.
    assert!(!modal_complex(Theory::Enhanced, 2.3));
    assert!(modal_complex(Theory::Enhanced, 2.9));
    assert!(!modal_complex(Theory::Naive, 2.9));
    let below = growth(Theory::Enhanced, 2.3, 10_000);
    let above = growth(Theory::Enhanced, 2.9, 10_000);
    let naive = growth(Theory::Naive, 2.9, 10_000);
    eprintln!("growth: enhanced 2.3: {below}, enhanced 2.9: {above}, naive 2.9: {naive}");
    assert!(below < 30.0, "enhanced below the threshold grew: {below}");
    assert!(
        above > 100.0,
        "enhanced above the threshold did not grow: {above}"
    );
    assert!(naive < 30.0, "naive grew: {naive}");
}
