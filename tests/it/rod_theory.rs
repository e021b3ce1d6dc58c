//! The `rod` theory and the dead moment, each against a value computed independently of the
//! code under test: closed forms, rigid-body invariance, finite differences, and the
//! theories' known limits.

use enbeam::assembly::Discretization;
use enbeam::generated::loads::{dead_moment_3d, dead_moment_planar, DEAD_MOMENT_3D_PATTERN};
use enbeam::kernel::SectionConstants;
use enbeam::problem::find_kernel;
use enbeam::{Analysis, End, MomentKind, Problem, Section, Theory};

fn consts() -> SectionConstants {
    // A rectangle-like section (Iy != Iz) with O(1) constants, so no term hides behind
    // another's scale.
    SectionConstants {
        e: 2.0,
        g: 0.8,
        a: 1.3,
        iy: 0.11,
        iz: 0.07,
        rho: 1.0,
    }
}

fn stress(name: &str, q: &[f64]) -> Vec<f64> {
    let k = find_kernel(name).expect("kernel");
    let mut n = vec![0.0; q.len()];
    k.stress(q, &consts(), &mut n);
    n
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Jets `u1, u2, v1, v2, w1, w2, g0, g1` of a straight rod turned rigidly: the tangent is
/// the unit vector `(cos b cos a, cos b sin a, -sin b)` (beta = b, alpha = a), twist `g`,
/// every second derivative and `g1` zero.
fn rigid(a: f64, b: f64, g: f64) -> [f64; 8] {
    [
        b.cos() * a.cos() - 1.0,
        0.0,
        b.cos() * a.sin(),
        0.0,
        -b.sin(),
        0.0,
        g,
        0.0,
    ]
}

#[test]
fn rigid_rotation_leaves_the_rod_unstressed_but_strains_the_exact_theory() {
    for (a, b, g) in [(0.7, 0.0, 0.0), (0.3, -0.5, 0.4), (2.0, 0.9, -1.1)] {
        let q = rigid(a, b, g);
        let n = stress("rod_3d_static", &q);
        // W(e, kappa) with e = |r'| - 1 = 0 and kappa = 0 exactly; the kernel's sqrt and
        // products leave round-off of a few ulps of the O(1) terms (EA e / (1 + e) etc.).
        assert!(norm(&n) < 1e-14, "rod at ({a}, {b}, {g}): {n:?}");
        let ne = stress("exact_3d_static", &q);
        // The exact theory's strain is the linear part of Green-Lagrange: a rigid rotation
        // by theta gives eps_xx = cos(theta) - 1, so N_u1 ~ E A (cos theta - 1), far from 0.
        assert!(norm(&ne) > 1e-2, "exact at ({a}, {b}, {g}): {ne:?}");
    }
    // Planar: alpha = 1.2 rad.
    let a = 1.2f64;
    let n = stress("rod_planar_static", &[a.cos() - 1.0, 0.0, a.sin(), 0.0]);
    assert!(norm(&n) < 1e-14, "planar rod: {n:?}");
}

#[test]
fn at_zero_orientation_rod_and_naive_stresses_coincide() {
    // v1 = w1 = g0 = 0: the rod's exact e, kappa reduce to the naive theory's e = u1,
    // kappa = (g1, -w2/p, v2/p) and their first variations coincide (both vary W_n).
    for q in [
        [0.1, 0.2, 0.0, -0.3, 0.0, 0.25, 0.0, 0.15],
        [-0.2, -0.1, 0.0, 0.4, 0.0, -0.2, 0.0, -0.3],
    ] {
        let r = stress("rod_3d_static", &q);
        let n = stress("naive_3d_static", &q);
        let scale = norm(&n);
        for (a, b) in r.iter().zip(&n) {
            // Two different straight-line programs of the same values: a few ulps of the
            // largest term (<= 1e-15 relative); 1e-13 leaves margin, a wrong term is O(0.1).
            assert!((a - b).abs() <= 1e-13 * scale, "{r:?} vs {n:?}");
        }
    }
}

#[test]
fn dead_moment_at_zero_orientation_is_the_papers_work_and_planar_is_the_angle_rate() {
    let m = [0.3, -0.7, 1.1];
    let (mut f, mut k) = ([0.0; 4], [0.0; 16]);
    // p = 1, v1 = w1 = g0 = 0: delta theta = (delta g0, -delta w1, delta v1), so
    // Q = (0, Mz, -My, Mx) (the paper's Mx dgamma - My dw' + Mz dv').
    dead_moment_3d(&[0.0, 0.0, 0.0, 0.0], &m, &mut f, &mut k);
    let want = [0.0, m[2], -m[1], m[0]];
    for (a, b) in f.iter().zip(&want) {
        assert!((a - b).abs() < 1e-15, "{f:?}");
    }
    // Planar: theta = atan2(v1, p), dtheta/du1 = -v1 / (p^2 + v1^2), dtheta/dv1 = p / (..).
    let (u1, v1) = (-0.2f64, 0.6f64);
    let p = 1.0 + u1;
    let (mut f2, mut k2) = ([0.0; 2], [0.0; 4]);
    dead_moment_planar(&[u1, v1], &m, &mut f2, &mut k2);
    let r2 = p * p + v1 * v1;
    let want = [-m[2] * v1 / r2, m[2] * p / r2];
    for (a, b) in f2.iter().zip(&want) {
        // Closed form against the emitted program: a few ulps of O(1) values.
        assert!((a - b).abs() < 1e-14, "{f2:?} vs {want:?}");
    }
}

#[test]
fn dead_moment_load_stiffness_is_the_derivative_of_its_force() {
    let m = [0.4, 0.9, -0.6];
    let q0 = [0.15, -0.35, 0.25, 0.8];
    let (mut f, mut k) = ([0.0; 4], [0.0; 16]);
    dead_moment_3d(&q0, &m, &mut f, &mut k);
    let h = 1e-6;
    let mut asym: f64 = 0.0;
    for (i, &(j, c)) in DEAD_MOMENT_3D_PATTERN.iter().enumerate() {
        let (mut fp, mut fm, mut kk) = ([0.0; 4], [0.0; 4], [0.0; 16]);
        let (mut qp, mut qm) = (q0, q0);
        qp[c as usize] += h;
        qm[c as usize] -= h;
        dead_moment_3d(&qp, &m, &mut fp, &mut kk);
        dead_moment_3d(&qm, &m, &mut fm, &mut kk);
        let fd = (fp[j as usize] - fm[j as usize]) / (2.0 * h);
        // Central differences: truncation h^2 |f'''| ~ 1e-12, round-off eps / h ~ 1e-10.
        assert!((fd - k[i]).abs() < 1e-8, "({j}, {c}): {fd} vs {}", k[i]);
        let t = DEAD_MOMENT_3D_PATTERN
            .iter()
            .position(|&x| x == (c, j))
            .expect("dense pattern");
        asym = asym.max((k[i] - k[t]).abs());
    }
    // A dead moment is not conservative under finite rotations: its load stiffness is
    // unsymmetric away from zero orientation.
    assert!(asym > 1e-3, "load stiffness symmetric to {asym}");
}

fn cantilever(theory: Theory) -> Problem {
    Problem::new(1.0, Section::circle(2.1e11, 8.1e10, 7850.0, 0.01))
        .elements(16)
        .theory(theory)
        .clamp(End::Start)
}

#[test]
fn moment_kind_matters_only_where_honoured() {
    let m = [0.0, 0.0, 60.0];
    let tip = |t: Theory, kind: MomentKind| {
        let s = cantilever(t)
            .tip_moment_kind(m, kind)
            .analysis(Analysis::statics())
            .solve()
            .expect("solve");
        assert!(s.converged, "{t:?} {kind:?}: {:?}", s.message);
        s.tip()
    };
    // Zero-orientation theories keep the paper's work whatever the key says.
    for t in [Theory::Linear, Theory::Naive, Theory::Enhanced] {
        assert_eq!(tip(t, MomentKind::Dead), tip(t, MomentKind::Paper), "{t:?}");
    }
    // The rod honours it: a dead end moment Mz bends the elastica into a circular arc of
    // curvature M / EI (exact solution of the inextensible rod: tip rotation M L / EI,
    // v = (1 - cos(theta)) / kappa, u = sin(theta) / kappa - L); the extensible rod differs
    // by the axial strain of order M / (EA R) ~ 1e-6 of it.
    let ei = 2.1e11 * std::f64::consts::PI * 1e-8 / 4.0;
    let kappa = 60.0 / ei;
    let theta = kappa;
    let d = tip(Theory::Rod, MomentKind::Dead);
    let v = (1.0 - theta.cos()) / kappa;
    let u = theta.sin() / kappa - 1.0;
    // 16 cubic Hermite elements reproduce the arc to h^4 |v''''| ~ 1e-9 relative; the
    // extensibility (N = 0 under a pure moment) changes nothing at first order.
    assert!((d[1] - v).abs() < 1e-6 * v.abs(), "v {} vs arc {v}", d[1]);
    assert!((d[0] - u).abs() < 1e-4 * u.abs(), "u {} vs arc {u}", d[0]);
    let p = tip(Theory::Rod, MomentKind::Paper);
    assert!(
        (p[1] - d[1]).abs() > 1e-6 * v.abs(),
        "paper and dead coincide: {p:?}"
    );
}

#[test]
fn chart_singularity_is_an_error_naming_s() {
    let p = cantilever(Theory::Rod)
        .tip_force([0.0, 0.0, -1.0])
        .analysis(Analysis::statics());
    let k = find_kernel("rod_3d_static").expect("kernel");
    let d = Discretization::new(&p, k).expect("disc");
    // u' = -1, w' = 1 along the whole beam (a tangent along +z). Hermite dofs: basis
    // 2i is node i's value, 2i + 1 its slope; dof = basis * 4 + field (u 0, w 2).
    let mut q = vec![0.0; d.ndof];
    let nodes = d.space.nodes.clone();
    for (i, s) in nodes.iter().enumerate() {
        q[2 * i * 4] = -s;
        q[(2 * i + 1) * 4] = -1.0;
        q[2 * i * 4 + 2] = *s;
        q[(2 * i + 1) * 4 + 2] = 1.0;
    }
    let mut r = vec![0.0; d.ndof];
    let err = d
        .assemble(&q, &mut r, None, 1.0)
        .expect_err("singular chart");
    let msg = err.to_string();
    assert!(msg.contains("at s = "), "{msg}");
    assert!(msg.contains("chart is singular"), "{msg}");
    assert!(r.iter().all(|x| x.is_finite()));
}

#[test]
fn a_prescribed_slope_without_load_is_a_rigid_rotation() {
    // v'(0) = 0.01 and nothing else: the answer is a rigid rotation with zero internal forces
    // (a step driven by prescribed values alone used to fail with "line search failed").
    let solve = |t: Theory| {
        let s = Problem::new(1.0, Section::circle(2.1e11, 8.1e10, 7850.0, 0.01))
            .elements(8)
            .theory(t)
            .fix(
                End::Start,
                &[
                    (enbeam::Field::U, false),
                    (enbeam::Field::V, false),
                    (enbeam::Field::W, false),
                    (enbeam::Field::Gamma, false),
                    (enbeam::Field::W, true),
                ],
            )
            .prescribe(End::Start, enbeam::Field::V, true, 0.01)
            .analysis(Analysis::statics())
            .solve()
            .expect("solve");
        assert!(s.converged, "{t:?}: {:?}", s.message);
        s.tip()
    };
    // Zero-orientation theories: v = 0.01 s exactly (cubic Hermite: exact), u = 0.
    let e = solve(Theory::Enhanced);
    assert!((e[1] - 0.01).abs() < 1e-12, "{e:?}");
    // The rod keeps |r'| = 1: 1 + u' = sqrt(1 - 0.01^2), so u(L) = sqrt(1 - 1e-4) - 1
    // (= -5.0001e-5); 8 cubic elements represent the straight line exactly.
    let r = solve(Theory::Rod);
    assert!((r[1] - 0.01).abs() < 1e-12, "{r:?}");
    let u = (1.0f64 - 1e-4).sqrt() - 1.0;
    assert!((r[0] - u).abs() < 1e-12, "{r:?} vs u = {u}");
}
