//! Solver-level references independent of the solver itself: a rectangular section
//! (Iy != Iz, so an Iy / Iz swap fails) in statics, modal and dynamic analyses; a
//! pinned-pinned beam under a uniform load; the `exact` theory against the linear limit and
//! the leading-order axial shortening; a reported complex eigenvalue verified by an
//! independent dense inverse iteration and by mesh convergence.
// Index loops over matrix rows and columns read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use std::sync::Arc;

use enbeam::assembly::InertiaCoeffs;
use enbeam::basis::BasisKind;
use enbeam::solution::ModeKind;
use enbeam::{Analysis, End, FieldsChoice, Initial, Problem, Section, Theory};

/// Width along y and height along z of the rectangle.
const B: f64 = 0.02;
const H: f64 = 0.01;
/// The expected second moments, computed here (not by `Section::rectangle`, so that a swap
/// there fails the solver-level checks): `Iz = int y^2 dA = h b^3 / 12 = 4 Iy`.
const IZ: f64 = H * B * B * B / 12.0;
const IY: f64 = B * H * H * H / 12.0;

fn rect() -> Section {
    Section::rectangle(2.1e11, 8.1e10, 7850.0, B, H)
}

#[test]
fn rectangle_statics_uses_iz_for_v_and_iy_for_w() {
    // Hermite cubics contain the cubic deflection: the tip is exact to round-off. 1e-10
    // relative leaves a wide margin over eps * cond (~1e-13 at 8 elements); an Iy / Iz swap
    // is off by a factor 4.
    let sec = rect();
    assert!((IZ / IY - 4.0).abs() < 1e-12);
    let (l, p) = (1.3, -40.0);
    for basis in [BasisKind::Hermite, BasisKind::BSpline { degree: 3 }] {
        let sol = Problem::new(l, sec)
            .elements(8)
            .basis(basis)
            .theory(Theory::Linear)
            .clamp(End::Start)
            .tip_force([0.0, p, 0.0])
            .solve()
            .unwrap();
        let v = p * l.powi(3) / (3.0 * sec.e * IZ);
        assert!(
            (sol.tip()[1] / v - 1.0).abs() < 1e-10,
            "{basis:?} v: {:?}",
            sol.tip()
        );
        assert!(sol.tip()[2].abs() < 1e-12 * v.abs());
        let sol = Problem::new(l, sec)
            .elements(8)
            .basis(basis)
            .theory(Theory::Linear)
            .clamp(End::Start)
            .tip_force([0.0, 0.0, p])
            .solve()
            .unwrap();
        let w = p * l.powi(3) / (3.0 * sec.e * IY);
        assert!(
            (sol.tip()[2] / w - 1.0).abs() < 1e-10,
            "{basis:?} w: {:?}",
            sol.tip()
        );
        assert!(sol.tip()[1].abs() < 1e-12 * w.abs());
        // the bending moments: My = -N_w2 at the clamp = -P L... sign: N_w2 = E Iy w'' = P L
        // for a tip force P along z (w'' (0) = P L / (E Iy)); 1e-9 (derivative of the FE
        // field, exact for the cubic)
        let r = sol.resultants_at(0.0);
        assert!((-r.my / (p * l) - 1.0).abs() < 1e-9, "{r:?}");
    }
}

/// Bending family of mode `k`: 1 for v, 2 for w, 0 / 3 for axial / torsion (the largest
/// sampled component, the twist scaled by the half-width 0.01).
fn family(sol: &enbeam::Solution, k: usize, l: f64) -> usize {
    let mut amp = [0.0f64; 4];
    for i in 0..=40 {
        let f = sol.mode_at(k, l * i as f64 / 40.0);
        for j in 0..4 {
            amp[j] = amp[j].max(f[j].abs());
        }
    }
    amp[3] *= 0.01;
    (0..4)
        .max_by(|a, b| amp[*a].partial_cmp(&amp[*b]).unwrap())
        .unwrap()
}

#[test]
fn rectangle_modal_bending_families_use_iz_and_iy() {
    // Clamped-free, no rotary inertia: omega_n = (beta_n L)^2 sqrt(E I / (rho A L^4)).
    // 20 Hermite elements: the frequency error is (beta h)^4 / 1440 (5.4e-8 for the first
    // mode, 2.1e-6 for the second) and positive; beta L to 11 digits (1e-11). Asserted:
    // 0 <= error <= 1.1 (beta h)^4 / 1440 (an Iy / Iz swap: factor 2).
    let sec = rect();
    let l = 1.0;
    let sol = Problem::new(l, sec)
        .elements(20)
        .theory(Theory::Linear)
        .rotary_inertia(false)
        .fields(FieldsChoice::ThreeD)
        .clamp(End::Start)
        .analysis(Analysis::modal(12))
        .solve()
        .unwrap();
    assert!(sol.modes.iter().all(|m| m.kind == ModeKind::Stable));
    let bl = [1.875_104_068_7, 4.694_091_133_0];
    let mut fam: [Vec<f64>; 4] = Default::default();
    for (k, m) in sol.modes.iter().enumerate() {
        fam[family(&sol, k, l)].push(m.omega.0);
    }
    for (f, i) in [(1, IZ), (2, IY)] {
        for (n, b) in bl.iter().enumerate() {
            let w = b * b / (l * l) * (sec.e * i / (sec.rho * sec.a)).sqrt();
            let got = fam[f][n];
            let err = got / w - 1.0;
            // Rayleigh-Ritz with the consistent mass: an upper bound, asymptotically
            // (beta h)^4 / 1440 above (the omega^2 error (beta h)^4 / 720 halved)
            let bound = (b / 20.0f64).powi(4) / 1440.0;
            eprintln!(
                "family {f} mode {n}: {got} vs {w} (rel {err:e}, (beta h)^4/1440 = {bound:e})"
            );
            assert!(
                err > -1e-10 && err < 1.1 * bound,
                "family {f} mode {n}: {got} vs {w}"
            );
        }
    }
}

/// Cantilever mode 1 shape `phi_1(x)` (tip value 2 at beta L = 1.8751...).
fn phi1(x: f64, l: f64) -> f64 {
    let b = 1.875_104_068_711_961 / l;
    let sig = ((b * l).cosh() + (b * l).cos()) / ((b * l).sinh() + (b * l).sin());
    (b * x).cosh() - (b * x).cos() - sig * ((b * x).sinh() - (b * x).sin())
}

/// Period of the tip motion in direction `dir` (1 = v, 2 = w): released (`Initial::Static`)
/// from the static state under `f = rho A omega_1^2 phi_1` (the first mode's inertia load,
/// so that the free vibration is nearly pure mode 1), from the zero crossings, linearly
/// interpolated, over `periods` periods. Returns (measured, predicted continuous period,
/// predicted period of the trapezoidal rule).
fn measured_period(sec: Section, dir: usize, steps_per_period: usize) -> (f64, f64, f64) {
    let l: f64 = 1.0;
    let i = if dir == 1 { IZ } else { IY };
    let omega =
        1.875_104_068_711_961f64.powi(2) * (sec.e * i / (sec.rho * sec.a * l.powi(4))).sqrt();
    let t = 2.0 * std::f64::consts::PI / omega;
    let dt = t / steps_per_period as f64;
    let periods = 6.0;
    let amp = 1e-3 / 2.0; // tip 1 mm
    let scale = sec.rho * sec.a * omega * omega * amp;
    let load: enbeam::problem::LoadFn = Arc::new(move |s: f64| {
        let mut f = [0.0; 4];
        f[dir] = scale * phi1(s, l);
        f
    });
    let sol = Problem::new(l, sec)
        .elements(16)
        .theory(Theory::Linear)
        .rotary_inertia(false)
        .clamp(End::Start)
        .load_fn(load)
        .analysis(Analysis::Dynamic {
            dt,
            t_end: periods * t + 0.5 * dt,
            rho_inf: 1.0,
            initial: Initial::Static,
            tolerance: 1e-12,
        })
        .solve()
        .unwrap();
    assert!(sol.converged, "{:?}", sol.message);
    let h = &sol.history;
    assert!(
        (h[0].tip[dir] / (2.0 * amp) - 1.0).abs() < 1e-5,
        "start {:?}",
        h[0].tip
    );
    let mut crossings = vec![];
    for k in 1..h.len() {
        let (a, b) = (h[k - 1].tip[dir], h[k].tip[dir]);
        if a > 0.0 && b <= 0.0 || a < 0.0 && b >= 0.0 {
            crossings.push(h[k - 1].t + (h[k].t - h[k - 1].t) * a / (a - b));
        }
    }
    let n = crossings.len();
    assert!(n >= 10, "{n} crossings");
    let measured = (crossings[n - 1] - crossings[0]) / ((n - 1) as f64 / 2.0);
    // trapezoidal rule (generalized-alpha with rho_inf = 1): omega_h dt = 2 atan(omega dt / 2)
    let trap = 2.0 * std::f64::consts::PI * dt / (2.0 * (omega * dt / 2.0).atan());
    (measured, t, trap)
}

#[test]
fn rectangle_dynamic_period_per_plane() {
    // 200 steps per period: the trapezoidal rule lengthens the period by (omega dt)^2 / 12
    // = 8.2e-5; 16 Hermite elements shift omega_1 by ~1e-10; the mode-1 load excites the
    // higher modes only through the discretisation (their amplitudes ~1e-8); linear
    // interpolation of a sine's zero crossing errs by ~ (omega dt)^2 dt / 12 (5e-7 T),
    // spread over 6 periods. So: measured / trapezoidal within 2e-6, and measured /
    // continuous within 8.2e-5 +- 2e-6 (both fail for an Iy / Iz swap: factor 2).
    let sec = rect();
    for dir in [1, 2] {
        let (m, t, trap) = measured_period(sec, dir, 200);
        eprintln!(
            "dir {dir}: measured {m}, continuous {t} (rel {:e}), trapezoidal {trap} (rel {:e})",
            m / t - 1.0,
            m / trap - 1.0
        );
        assert!((m / trap - 1.0).abs() < 2e-6, "dir {dir}: {m} vs {trap}");
        let elong = (2.0 * std::f64::consts::PI / 200.0f64).powi(2) / 12.0;
        assert!((m / t - 1.0 - elong).abs() < 2e-6, "dir {dir}: {m} vs {t}");
    }
}

#[test]
fn pinned_pinned_uniform_load_midspan_deflection() {
    // v(x) = q x (L^3 - 2 L x^2 + x^3) / (24 E I), v(L/2) = 5 q L^4 / (384 E I).
    // On an even mesh midspan is a node (a knot), where the Galerkin solution of the beam
    // equation is exact for Hermite and for B-splines of degree >= 3 (the Green's function
    // of a point at a knot is a C2 cubic spline with that knot, in the space): 1e-10
    // (round-off ~ eps * cond ~ 1e-13). Quintic B-splines contain the quartic: exact
    // everywhere, also at a midspan inside an element (odd mesh). Hermite and cubic
    // B-splines at a midspan inside an element (9 and 19 elements) converge as h^4: observed
    // order log(e9 / e19) / log(19 / 9) in [3.5, 4.5] and e19 below 1e-4.
    let sec = rect();
    let (l, q) = (2.0, -300.0);
    let solve = |basis: BasisKind, n: usize, dir: usize| {
        let mut f = [0.0; 3];
        f[dir] = q;
        let sol = Problem::new(l, sec)
            .elements(n)
            .basis(basis)
            .theory(Theory::Linear)
            .pin(End::Start)
            .pin(End::End)
            .distributed(f)
            .solve()
            .unwrap();
        assert!(sol.converged);
        sol.fields_at(0.5 * l)[dir]
    };
    let b3 = BasisKind::BSpline { degree: 3 };
    let b5 = BasisKind::BSpline { degree: 5 };
    for (dir, i) in [(1, IZ), (2, IY)] {
        let exact = 5.0 * q * l.powi(4) / (384.0 * sec.e * i);
        for basis in [BasisKind::Hermite, b3, b5] {
            let v = solve(basis, 8, dir);
            eprintln!("{basis:?} dir {dir}, 8 elements: rel {:e}", v / exact - 1.0);
            assert!(
                (v / exact - 1.0).abs() < 1e-10,
                "{basis:?} dir {dir}: {v} vs {exact}"
            );
        }
        let v = solve(b5, 9, dir);
        eprintln!("{b5:?} dir {dir}, 9 elements: rel {:e}", v / exact - 1.0);
        assert!(
            (v / exact - 1.0).abs() < 1e-10,
            "{b5:?} dir {dir}: {v} vs {exact}"
        );
        for basis in [BasisKind::Hermite, b3] {
            let (e9, e19) = (
                (solve(basis, 9, dir) / exact - 1.0).abs(),
                (solve(basis, 19, dir) / exact - 1.0).abs(),
            );
            let order = (e9 / e19).ln() / (19.0f64 / 9.0).ln();
            eprintln!("{basis:?} dir {dir}: {e9:e} -> {e19:e}, order {order}");
            assert!(e19 < 1e-4 && (3.5..=4.5).contains(&order), "{e9:e} {e19:e}");
        }
    }
}

#[test]
fn exact_and_rod_small_loads_approach_linear_theory() {
    // A tip force P along y on a cantilever: by the reflection symmetry y -> -y, v(P) is odd
    // (a P + c P^3 + ..) and u(P) even, so r(P) = v / v_lin - 1 = (c / a) P^2 (1 + O(P^2))
    // and u(P) = b P^2 (1 + O(P^2)): halving the load divides r and u by 4 up to a relative
    // O(P^2) correction, which itself drops by 4 per halving. v_lin = P L^3 / (3 E Iz) is
    // exact on the Hermite mesh; the 16-element mesh changes r by < 1e-9 relative (16 vs 32
    // elements measured), the Newton residual 1e-12 moves r by < 1e-5 relative.
    //   exact: f = 1/8, 1/4, 1/2 of the load giving v_lin = 0.005 L; asserted
    //   |r(1/4)/r(1/8) - 4| < 0.03 (measured 0.0196) and the deviation ratio
    //   (4 - r(1/2)/r(1/4)) / (4 - r(1/4)/r(1/8)) in [3.6, 4.4] (measured ~4.0; the next
    //   order is a ~2 % correction); the same for u.
    //   rod (elastica): |r(2P)/r(P) - 4| < 0.01 at f = 1/2, 1, and the leading-order
    //   shortening u(L) = -1/2 int v'^2 = -(3/5) v(L)^2 / L (cubic deflection) to 1e-3
    //   (O((v/L)^2) = 1e-4 and the axial strain P v' / (E A) ~ 1e-4 of it).
    // (The `exact` theory's strain is the linear part of Green-Lagrange, not rotation
    // invariant: it does not shorten like the elastica, so it gets the scaling checks only.)
    let sec = rect();
    let l: f64 = 1.0;
    let p1 = 0.005 * 3.0 * sec.e * IZ / l.powi(3);
    let run = |theory: Theory, f: f64| {
        let p = f * p1;
        let sol = Problem::new(l, sec)
            .elements(16)
            .theory(theory)
            .fields(FieldsChoice::ThreeD)
            .clamp(End::Start)
            .tip_force([0.0, p, 0.0])
            .analysis(Analysis::Static {
                steps: 1,
                tolerance: 1e-13,
                max_iterations: 50,
            })
            .solve()
            .unwrap();
        assert!(sol.converged, "{:?}", sol.message);
        let t = sol.tip();
        let v_lin = p * l.powi(3) / (3.0 * sec.e * IZ);
        (t[1] / v_lin - 1.0, t[0], t[1])
    };
    let ex: Vec<_> = [0.125, 0.25, 0.5]
        .iter()
        .map(|&f| run(Theory::Exact, f))
        .collect();
    // floors that a vanishing effect would not reach: r to 1e-8, u to 1e-13 m (its
    // round-off, eps times the tip deflection 6e-4 m, is ~1e-19 m)
    for (name, x, floor) in [
        ("r", [ex[0].0, ex[1].0, ex[2].0], 1e-8),
        ("u", [ex[0].1, ex[1].1, ex[2].1], 1e-13),
    ] {
        let (d1, d2) = (4.0 - x[1] / x[0], 4.0 - x[2] / x[1]);
        eprintln!(
            "exact {name}: {x:?}, 4 - ratios {d1:e}, {d2:e}, deviation ratio {}",
            d2 / d1
        );
        assert!(
            x[0].abs() > floor,
            "exact {name}: no nonlinear effect {x:?}"
        );
        assert!(d1.abs() < 0.03, "exact {name}: {x:?}");
        assert!((3.6..=4.4).contains(&(d2 / d1)), "exact {name}: {x:?}");
    }
    let rod: Vec<_> = [0.5, 1.0].iter().map(|&f| run(Theory::Rod, f)).collect();
    let scaling = rod[1].0 / rod[0].0;
    eprintln!("rod: r {} -> {}, ratio {scaling}", rod[0].0, rod[1].0);
    assert!((scaling - 4.0).abs() < 0.01, "rod: {rod:?}");
    for (r, u, v) in &rod {
        let short = u / (-0.6 * v * v / l);
        eprintln!("rod: r = {r:e}, u / (-3/5 v^2 / L) = {short}");
        assert!((short - 1.0).abs() < 1e-3, "rod shortening {short}");
    }
}

// ---------------------------------------------------------------------------------------
// complex eigenvalue verification

#[derive(Clone, Copy, Debug)]
struct C(f64, f64);
impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
}

/// Dense free x free matrices of a CSC pattern's values.
fn dense(d: &enbeam::assembly::Discretization, vals: &[f64]) -> Vec<Vec<f64>> {
    let n = d.nfree();
    let mut a = vec![vec![0.0; n]; n];
    for c in 0..n {
        for k in d.col_ptr[c]..d.col_ptr[c + 1] {
            a[d.row_idx[k]][c] += vals[k];
        }
    }
    a
}

/// Solves `A x = b` (complex, dense) by Gaussian elimination with partial pivoting.
fn csolve(mut a: Vec<Vec<C>>, mut b: Vec<C>) -> Vec<C> {
    let n = b.len();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i][k].abs().partial_cmp(&a[j][k].abs()).unwrap())
            .unwrap();
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..n {
            let f = a[i][k].div(a[k][k]);
            if f.abs() == 0.0 {
                continue;
            }
            for j in k..n {
                let x = f.mul(a[k][j]);
                a[i][j] = a[i][j].sub(x);
            }
            b[i] = b[i].sub(f.mul(b[k]));
        }
    }
    let mut x = vec![C(0.0, 0.0); n];
    for k in (0..n).rev() {
        let mut s = b[k];
        for j in k + 1..n {
            s = s.sub(a[k][j].mul(x[j]));
        }
        x[k] = s.div(a[k][k]);
    }
    x
}

/// Relative residual `|(K - lambda M) x| / (|K - lambda M|_F |x|)` after three steps of
/// inverse iteration at the shift `lambda`: round-off (~1e-16 .. 1e-13) when `lambda` is an
/// eigenvalue of the pencil, about `dist(lambda, spectrum) |M| / |K - lambda M|` otherwise.
fn inverse_iteration_residual(k: &[Vec<f64>], m: &[Vec<f64>], lam: C) -> f64 {
    let n = k.len();
    let a: Vec<Vec<C>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| C(k[i][j], 0.0).sub(lam.mul(C(m[i][j], 0.0))))
                .collect()
        })
        .collect();
    let fro = a
        .iter()
        .flatten()
        .map(|z| z.abs() * z.abs())
        .sum::<f64>()
        .sqrt();
    let mut x: Vec<C> = (0..n)
        .map(|i| C(1.0 + (i as f64 * 0.37).sin(), (i as f64 * 1.3).cos()))
        .collect();
    for _ in 0..3 {
        x = csolve(a.clone(), x);
        let nx = x.iter().map(|z| z.abs() * z.abs()).sum::<f64>().sqrt();
        x.iter_mut().for_each(|z| *z = C(z.0 / nx, z.1 / nx));
    }
    let mut res = 0.0;
    for i in 0..n {
        let mut s = C(0.0, 0.0);
        for j in 0..n {
            s = s.add(a[i][j].mul(x[j]));
        }
        res += s.abs() * s.abs();
    }
    res.sqrt() / fro
}

fn shaft(elements: usize) -> enbeam::Solution {
    let sec = Section::circle(2.1e11, 8.1e10, 7850.0, 0.01);
    Problem::new(1.0, sec)
        .elements(elements)
        .theory(Theory::Enhanced)
        .clamp(End::Start)
        .tip_moment([2000.0, 0.0, 0.0])
        .analysis(Analysis::Modal {
            modes: 6,
            prestress: true,
            tolerance: 1e-10,
        })
        .solve()
        .unwrap()
}

#[test]
fn prestressed_shaft_complex_eigenvalue_is_an_eigenvalue_and_converges() {
    // The scene of runtime_scene.rs's complex-eigenvalue test. (1) Every reported complex
    // lambda makes K - lambda M singular: K (the tangent at the prestressed state sol.q,
    // with the load stiffness) and M re-assembled here, the pencil solved by an independent
    // complex dense elimination: the inverse-iteration residual is at round-off (< 1e-15;
    // measured ~1e-18), while moving lambda by 1e-6 |lambda| raises it to ~2e-14 .. 4e-13
    // (> 1e3 x the residual at lambda; so a lambda wrong by 1e-6 fails both). (2) The same eigenvalue on 16 and 32 elements agrees to the discretisation
    // error (Hermite, eigenvalues ~ h^4: < 1e-4 relative), i.e. it is a property of the
    // continuum, not of one mesh.
    let sol = shaft(16);
    let d = &sol.disc;
    let mut vals = vec![0.0; d.nnz()];
    let mut r = vec![0.0; d.ndof];
    d.assemble(&sol.q, &mut r, Some(&mut vals), 1.0).unwrap();
    d.subtract_external(&sol.q, 1.0, &mut r, Some(&mut vals), 1.0)
        .unwrap();
    let kd = dense(d, &vals);
    let mut mvals = vec![0.0; d.nnz()];
    let z = vec![0.0; d.ndof];
    d.assemble_inertia(
        &sol.q,
        &z,
        &z,
        &mut r,
        Some(&mut mvals),
        InertiaCoeffs {
            cm: 1.0,
            cg: 0.0,
            ck: 0.0,
        },
    )
    .unwrap();
    let md = dense(d, &mvals);
    // the tangent is unsymmetric (otherwise no complex eigenvalues could exist)
    let asym = (0..kd.len())
        .flat_map(|i| (0..kd.len()).map(move |j| (i, j)))
        .map(|(i, j)| (kd[i][j] - kd[j][i]).abs())
        .fold(0.0, f64::max);
    assert!(asym > 0.0);
    let complex: Vec<_> = sol
        .modes
        .iter()
        .filter(|m| m.kind == ModeKind::Complex)
        .collect();
    assert!(complex.len() >= 2);
    for m in &complex {
        let lam = C(m.eigenvalue.0, m.eigenvalue.1);
        let at = inverse_iteration_residual(&kd, &md, lam);
        let off = inverse_iteration_residual(&kd, &md, lam.add(C(1e-6 * lam.abs(), 0.0)));
        eprintln!("lambda {lam:?}: residual {at:e}, shifted by 1e-6: {off:e}");
        assert!(at < 1e-15, "{lam:?}: residual {at:e}");
        assert!(off > 1e3 * at, "{lam:?}: {at:e} vs {off:e}");
    }
    let fine = shaft(32);
    for m in &complex {
        let (re, im) = m.eigenvalue;
        let best = fine
            .modes
            .iter()
            .filter(|n| n.kind == ModeKind::Complex)
            .map(|n| C(n.eigenvalue.0 - re, n.eigenvalue.1 - im).abs() / C(re, im).abs())
            .fold(f64::INFINITY, f64::min);
        eprintln!("lambda ({re}, {im}): 16 vs 32 elements rel {best:e}");
        assert!(best < 1e-4, "({re}, {im}): nearest on 32 elements {best:e}");
    }
}
