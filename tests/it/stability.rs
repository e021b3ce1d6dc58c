//! Stability analysis (`[analysis] kind = "stability"`) against classical critical loads.
//!
//! Steel circular section, radius 0.01, L = 1: `EI = 1649.3 N m^2`, `EA / EI = 4 / r^2`.
//! Meshes: 10 Hermite elements, 3D (82 free dofs for the cantilever; the eigenproblem is dense).
//!
//! Discretisation error (measured, `rod`, relative error of the critical load against the
//! closed forms below, n = 4, 5, 8, 10, 16, 20 elements): Euler cantilever 3.3e-5, 1.3e-5,
//! 2.1e-6, 8.5e-7, 1.3e-7, 6.2e-8; Euler pinned 5.1e-4, 2.1e-4, 3.3e-5, 1.4e-5, 2.2e-6,
//! 9.7e-7; torque, quasi-tangential, cantilever as Euler cantilever and pinned as Euler pinned
//! (same equations, see below) to two digits; dead torque, pinned 1.2e-3, 4.9e-4, 7.6e-5,
//! 3.1e-5, 4.8e-6, 2.0e-6. That is the O(h^4) convergence of Hermite cubics for eigenvalues
//! (x16 per halving), always from above for the conservative cases (Ritz: the discrete
//! critical load is an upper bound). The tolerances at 10 elements are about 2x the measured
//! error; from below, only the bisection's 1e-8 is allowed where the Ritz bound holds.

use enbeam::assembly::{Discretization, InertiaCoeffs, SparseSystem};
use enbeam::basis::BasisKind;
use enbeam::solution::{CriticalKind, ModeKind};
use enbeam::solve::stability::{pencil_eigen, real_tolerance};
use enbeam::{Analysis, End, Field, FieldsChoice, MomentKind, Problem, Section, Theory};
use faer::Mat;
use std::f64::consts::PI;

const N: usize = 10;

fn section() -> Section {
    Section::circle(2.1e11, 8.1e10, 7850.0, 0.01)
}

fn ei() -> f64 {
    section().e * section().iz
}

fn ea() -> f64 {
    section().e * section().a
}

#[derive(Clone, Copy, Debug)]
enum Bc {
    /// Clamped at s = 0, free at s = L.
    Cantilever,
    /// Pinned at both ends (u, v, w, gamma fixed at s = 0; v, w fixed at s = L, so that the
    /// axial force or the torque acts on the free u or gamma there).
    Pinned,
}

fn problem(theory: Theory, bc: Bc) -> Problem {
    let p = Problem::new(1.0, section()).elements(N).theory(theory);
    match bc {
        Bc::Cantilever => p.clamp(End::Start),
        Bc::Pinned => p
            .pin(End::Start)
            .fix(End::End, &[(Field::V, false), (Field::W, false)]),
    }
}

/// Stability run up to load factor 1 in 20 steps: (critical load factor, kind).
fn critical(p: Problem) -> (Option<f64>, CriticalKind) {
    let s = p.analysis(Analysis::stability(1.0, 20)).solve().unwrap();
    assert!(s.converged, "{:?}", s.message);
    let c = s.critical.expect("a stability analysis reports `critical`");
    (c.load_factor, c.kind)
}

/// A run whose loads are twice the reference value `x_ref`: returns critical / x_ref.
fn ratio(p: Problem) -> (f64, CriticalKind) {
    let (lf, kind) = critical(p);
    (2.0 * lf.unwrap_or(f64::NAN), kind)
}

/// Dense free tangent and mass of `p` at the undeformed state.
fn pencil_of(p: &Problem) -> (Mat<f64>, Mat<f64>) {
    let kernel = enbeam::problem::find_kernel(&p.variant_name().unwrap()).unwrap();
    let d = Discretization::new(p, kernel).unwrap();
    let n = d.nfree();
    let mut sys = SparseSystem::new(&d).unwrap();
    let q = vec![0.0; d.ndof];
    let mut r = vec![0.0; d.ndof];
    let dense = |vals: &[f64]| {
        let mut m = Mat::<f64>::zeros(n, n);
        for c in 0..n {
            for k in d.col_ptr[c]..d.col_ptr[c + 1] {
                m[(d.row_idx[k], c)] = vals[k];
            }
        }
        m
    };
    d.assemble(&q, &mut r, Some(&mut sys.vals), 1.0).unwrap();
    let k = dense(&sys.vals);
    sys.clear();
    let co = InertiaCoeffs {
        cm: 1.0,
        cg: 0.0,
        ck: 0.0,
    };
    d.assemble_inertia(&q, &q, &q, &mut r, Some(&mut sys.vals), co)
        .unwrap();
    (k, dense(&sys.vals))
}

#[test]
fn roundoff_splitting_of_double_roots_is_within_the_bound() {
    // Unloaded circular-section cantilevers: every bending root is double (v and w) and
    // exactly real; the eigensolver's splitting must stay inside `real_tolerance`. Measured:
    // at most 7.4e-8 of the bound (|Im| / |mu| <= 1.1e-10), over all eigenvalues.
    for rotary in [false, true] {
        for (n, basis) in [
            (4, BasisKind::Hermite),
            (10, BasisKind::Hermite),
            (20, BasisKind::Hermite),
            (40, BasisKind::Hermite),
            (20, BasisKind::BSpline { degree: 3 }),
            (20, BasisKind::BSpline { degree: 5 }),
        ] {
            let p = Problem::new(1.0, section())
                .elements(n)
                .basis(basis)
                .theory(Theory::Rod)
                .rotary_inertia(rotary)
                .fields(FieldsChoice::ThreeD)
                .clamp(End::Start)
                .analysis(Analysis::modal(1));
            let (k, m) = pencil_of(&p);
            let pen = pencil_eigen(&k, &m, false).unwrap();
            let worst = pen
                .values
                .iter()
                .map(|&mu| mu.1.abs() / real_tolerance(mu, pen.delta))
                .fold(0.0, f64::max);
            assert!(worst < 1e-3, "rotary {rotary}, {n} {basis:?}: {worst:e}");
        }
    }
}

#[test]
fn unloaded_circular_cantilever_is_stable() {
    for rotary in [false, true] {
        // modal: every mode stable (the double roots are not "complex")
        let m = Problem::new(1.0, section())
            .elements(20)
            .theory(Theory::Enhanced)
            .rotary_inertia(rotary)
            .clamp(End::Start)
            .analysis(Analysis::modal(40))
            .solve()
            .unwrap();
        assert!(
            m.modes.iter().all(|x| x.kind == ModeKind::Stable),
            "{:?}",
            m.message
        );
        // stability: "none" up to max_load_factor
        for theory in [Theory::Rod, Theory::Enhanced] {
            let p = Problem::new(1.0, section())
                .elements(N)
                .theory(theory)
                .rotary_inertia(rotary)
                .clamp(End::Start);
            assert_eq!(critical(p), (None, CriticalKind::None));
        }
    }
}

/// Euler buckling, geometrically exact extensible rod. Linearised moment balance about the
/// compressed straight state (curvature per reference length, stretch `1 + e = 1 - P / EA`):
/// `EI alpha'' + P (1 - P / EA) alpha = 0`, so `P (1 - P / EA) = P_E` with the classical
/// `P_E = pi^2 EI / (4 L^2)` (cantilever) or `pi^2 EI / L^2` (pinned):
/// `P_cr = EA (1 - sqrt(1 - 4 P_E / EA)) / 2 = P_E (1 + P_E / EA + ...)`, 6.2e-5 (cantilever)
/// and 2.5e-4 (pinned) above `P_E` for this section. Force = 2 P_E: critical factor ~ 0.5.
/// Detected without imperfection: the straight path continues past the bifurcation and the
/// (double: circular section) buckling roots turn negative.
#[test]
fn euler_buckling_rod() {
    for (bc, pe, tol) in [
        (Bc::Cantilever, PI * PI * ei() / 4.0, 2e-6),
        (Bc::Pinned, PI * PI * ei(), 3e-5),
    ] {
        let (r, kind) = ratio(problem(Theory::Rod, bc).tip_force([-2.0 * pe, 0.0, 0.0]));
        assert_eq!(kind, CriticalKind::Divergence, "{bc:?}");
        let exact = ea() * (1.0 - (1.0 - 4.0 * pe / ea()).sqrt()) / 2.0 / pe;
        let err = r / exact - 1.0;
        assert!(
            (-1e-8..=tol).contains(&err),
            "{bc:?}: P/P_E = {r}, extensible {exact}"
        );
        // the classical (inextensible) value, up to the stretch correction P_E / EA
        assert!((r - 1.0 - pe / ea()).abs() <= tol + 1e-7, "{bc:?}: {r}");
    }
}

/// The other theories have no geometric stiffness of the axial force: their axial strain is
/// `u'` (linear, naive and enhanced at zero orientation; exact: the symmetric gradient of the
/// exact displacement, `E A u1` in its stress), without the membrane `v'^2 / 2`. No
/// buckling is found, even at 100 P_E (asserted at 2 P_E and 100 P_E).
#[test]
fn euler_buckling_other_theories_none() {
    for theory in [
        Theory::Linear,
        Theory::Naive,
        Theory::Enhanced,
        Theory::Exact,
    ] {
        for (bc, pe) in [
            (Bc::Cantilever, PI * PI * ei() / 4.0),
            (Bc::Pinned, PI * PI * ei()),
        ] {
            for f in [2.0, 100.0] {
                let p = problem(theory, bc).tip_force([-f * pe, 0.0, 0.0]);
                assert_eq!(
                    critical(p),
                    (None, CriticalKind::None),
                    "{theory:?} {bc:?} {f}"
                );
            }
        }
    }
}

/// The first positive root of `tan x = -x` (Newton on `sin x + x cos x`).
fn tan_root() -> f64 {
    let mut x: f64 = 2.0;
    for _ in 0..50 {
        let f = x.sin() + x * x.cos();
        let df = 2.0 * x.cos() - x * x.sin();
        x -= f / df;
    }
    x
}

/// Greenhill's shaft under an end torque T, rod theory, both moment kinds.
///
/// Identification. `moment_kind = "paper"` does the work `T delta gamma` on the twist angle
/// of the chart `R = R1(gamma) R2(beta) R3(alpha)`; requiring `m . delta theta = T
/// delta gamma` for all chart variations gives the moment vector `T (cos alpha, sin alpha, 0)
/// / cos beta ~ T (1, v', 0)`: it follows the tip tangent in the x-y plane and not out of it,
/// which is Ziegler's quasi-tangential torque (a conservative load: potential `-T gamma(L)`).
/// `"dead"` is the axial torque (fixed vector `(T, 0, 0)`, not conservative). A fixed
/// `gamma(0) = 0` (pinned start) reacts with a torque conjugate to `delta gamma`: always
/// quasi-tangential.
///
/// Linearised about the straight twisted state (internal moment `EI t x t' + T t`, `t = (1,
/// v', w')`, end force F, `zeta = v + i w`, `k = T / EI`):
/// - quasi-tangential cantilever: `v'' = -k w'`, `w'' = k (v' - v'(L))`, clamped: nontrivial
///   iff `cos kL = 0`: `T_cr = pi EI / (2 L)` (Ziegler);
/// - quasi-tangential at both ends, pinned: `T_cr = pi EI / L` (Ziegler);
/// - dead (axial) torque, cantilever: `EI zeta'' = i T zeta'` with `zeta'(0) = 0` has no
///   nontrivial solution at any T (no divergence), and the cantilever flutters at any torque
///   (Ziegler, Nikolai);
/// - dead torque at s = L, quasi-tangential reaction at s = 0, pinned (what `pin(Start)`
///   realises; Greenhill's `2 pi EI / L` needs axial torques at both ends): with
///   `phi = zeta'`, `phi' = i k phi - i k (1 - s / L) v'(0)` and `zeta(L) = 0` give
///   `cos kL - 1 = (kL / 2) sin kL`, i.e. `tan(kL / 2) = -kL / 2`: `T_cr = 2 x1 EI / L`,
///   `x1 = 2.0288` (`T_cr = 1.29155 pi EI / L`).
#[test]
fn greenhill_rod() {
    let x1 = tan_root();
    let t_cant = PI * ei() / 2.0;
    let t_pin = PI * ei();
    // quasi-tangential (paper): divergence at Ziegler's values (Ritz upper bounds)
    for (bc, tref, tol) in [(Bc::Cantilever, t_cant, 2e-6), (Bc::Pinned, t_pin, 3e-5)] {
        let p = problem(Theory::Rod, bc).tip_moment_kind([2.0 * tref, 0.0, 0.0], MomentKind::Paper);
        let (r, kind) = ratio(p);
        assert_eq!(kind, CriticalKind::Divergence, "{bc:?}");
        assert!(
            (-1e-8..=tol).contains(&(r - 1.0)),
            "{bc:?} paper: T/T_cr = {r}"
        );
    }
    // dead torque, pinned: divergence at 2 x1 EI / L (not conservative: no one-sided bound)
    let t_dead = 2.0 * x1 * ei();
    let (r, kind) = ratio(
        problem(Theory::Rod, Bc::Pinned)
            .tip_moment_kind([2.0 * t_dead, 0.0, 0.0], MomentKind::Dead),
    );
    assert_eq!(kind, CriticalKind::Divergence);
    assert!((r - 1.0).abs() <= 6e-5, "pinned dead: T/T_cr = {r}");
    // dead torque, cantilever: flutter "at any torque". The split of the double bending
    // roots grows from zero with T; it is detected where it exceeds the round-off bound,
    // at a critical factor far below any divergence value (measured 2.7e-5 of 2 T_cant).
    let p = problem(Theory::Rod, Bc::Cantilever)
        .tip_moment_kind([2.0 * t_cant, 0.0, 0.0], MomentKind::Dead);
    let (lf, kind) = critical(p.clone());
    assert_eq!(kind, CriticalKind::Flutter);
    assert!(lf.unwrap() < 1e-3, "{lf:?}");
    // ... and it is genuine: linearised at the full torque, complex pairs far above the
    // round-off bound, no real negative root (not a divergence)
    let m = p
        .analysis(Analysis::Modal {
            modes: 20,
            prestress: true,
            tolerance: 1e-10,
        })
        .solve()
        .unwrap();
    let worst = m
        .modes
        .iter()
        .map(|x| x.eigenvalue.1.abs() / x.eigenvalue.0.hypot(x.eigenvalue.1))
        .fold(0.0, f64::max);
    assert!(worst > 1e-2, "{worst}");
    assert!(m.modes.iter().all(|x| x.kind != ModeKind::Negative));
}

/// Greenhill's shaft with the other theories (what they give; no classical counterpart
/// unless stated). Linear, naive, enhanced use the paper's moment work whatever
/// `moment_kind` says, so both kinds give the same answer there.
/// - linear, naive: no twist-bending coupling at zero orientation (`kappa = (g1, -w2/p,
///   v2/p)`) and no load stiffness: "none".
/// - enhanced: its tangent is not symmetric (the terms (14), (35)-(38)): the cantilever's
///   double roots split into complex pairs at once ("flutter" at the detection floor,
///   measured 4.6e-5 of 2 T_cant at 10 elements, 7.1e-5 at 20: the floor, not a physical
///   value), and the pinned shaft diverges at 1.6726 (10 elements; 1.6723 at 20) times
///   Ziegler's `pi EI / L` instead of 1.
/// - exact: honours `moment_kind`. Paper: no twist-bending geometric stiffness: "none".
///   Dead: the unsymmetric load stiffness of the axial torque alone: flutter at the
///   detection floor in both cases (cantilever 5.5e-5, pinned 3.6e-3 at 10 elements,
///   5.2e-3 at 20), i.e. at any torque.
#[test]
fn greenhill_other_theories() {
    let t_cant = PI * ei() / 2.0;
    let t_pin = PI * ei();
    for theory in [
        Theory::Linear,
        Theory::Naive,
        Theory::Enhanced,
        Theory::Exact,
    ] {
        for (bc, tref) in [(Bc::Cantilever, t_cant), (Bc::Pinned, t_pin)] {
            for mk in [MomentKind::Dead, MomentKind::Paper] {
                let p = problem(theory, bc).tip_moment_kind([2.0 * tref, 0.0, 0.0], mk);
                let (lf, kind) = critical(p);
                let what = format!("{theory:?} {bc:?} {mk:?}: {lf:?} {kind:?}");
                match (theory, bc, mk) {
                    (Theory::Linear | Theory::Naive, _, _)
                    | (Theory::Exact, _, MomentKind::Paper) => {
                        assert_eq!((lf, kind), (None, CriticalKind::None), "{what}")
                    }
                    (Theory::Enhanced, Bc::Pinned, _) => {
                        assert_eq!(kind, CriticalKind::Divergence, "{what}");
                        assert!((2.0 * lf.unwrap() - 1.6726).abs() < 1e-3, "{what}");
                    }
                    _ => {
                        assert_eq!(kind, CriticalKind::Flutter, "{what}");
                        assert!(lf.unwrap() < 1e-2, "{what}");
                    }
                }
            }
        }
    }
}

#[test]
fn scene_keys_summary_and_cli() {
    let base = "[beam]\nlength = 1.0\n[section]\nE = 2.1e11\nG = 8.1e10\nrho = 7850.0\nshape = \"circle\"\nradius = 0.01\n[mesh]\nelements = 10\n[model]\ntheory = \"rod\"\n[[bc]]\nat = \"start\"\nkind = \"clamped\"\n[[load]]\nat = \"end\"\nforce = [-8139.2, 0.0, 0.0]\n";
    let parse = |an: &str| {
        enbeam::scene::Scene::parse(&format!("{base}[analysis]\nkind = \"stability\"\n{an}"))
    };
    let sc = parse("").unwrap();
    assert_eq!(
        sc.problem.analysis,
        Analysis::Stability {
            max_load_factor: 1.0,
            steps: 20,
            tolerance: 1e-10
        }
    );
    assert_eq!(sc.problem.variant_name().unwrap(), "rod_3d_dynamic");
    for (bad, key) in [
        ("max_load_factor = -1.0", "analysis.max_load_factor"),
        ("steps = 0", "analysis.steps"),
        ("tolerance = 0.0", "analysis.tolerance"),
        ("modes = 3", "analysis.modes"),
    ] {
        let e = parse(bad).unwrap_err().to_string();
        assert!(e.contains(key), "{bad}: {e}");
    }
    let e = enbeam::scene::Scene::parse(&format!(
        "{}[analysis]\nkind = \"stability\"\n",
        base.replace("rho = 7850.0", "rho = 0.0")
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("section.rho"), "{e}");
    // summary.json contract
    let sol = sc.problem.solve().unwrap();
    let v = enbeam::output::summary(&sol);
    let c = v["critical"].as_object().unwrap();
    assert_eq!(c.len(), 2);
    assert_eq!(c["kind"], "divergence");
    assert!((c["load_factor"].as_f64().unwrap() - 0.5).abs() < 1e-4);
    let none = enbeam::output::summary(
        &Problem::new(1.0, section())
            .elements(4)
            .clamp(End::Start)
            .analysis(Analysis::stability(1.0, 2))
            .solve()
            .unwrap(),
    );
    assert_eq!(
        none["critical"],
        serde_json::json!({"load_factor": null, "kind": "none"})
    );
    // the CLI on the example scene
    let dir = std::env::temp_dir().join(format!("enbeam-stability-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_enbeam"))
        .args(["solve", "scenes/stability.toml", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("critical   divergence at load factor 5.000"),
        "{text}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["critical"]["kind"], "divergence");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A path that stops converging is reported, not hidden: a compressive force of 2 EA drives
/// the naive theory's `1 + u'` to zero at load factor 0.5 (inadmissible beyond), with the
/// bending stiffness `EI / p^2` growing, so no limit point either.
#[test]
fn path_that_stops_converging_is_reported() {
    let p = problem(Theory::Naive, Bc::Cantilever).tip_force([-2.0 * ea(), 0.0, 0.0]);
    let s = p.analysis(Analysis::stability(1.0, 20)).solve().unwrap();
    assert!(!s.converged);
    let c = s.critical.unwrap();
    assert_eq!((c.load_factor, c.kind), (None, CriticalKind::None));
    let m = s.message.unwrap();
    assert!(
        m.contains("path stops converging") && m.contains("no sign of a limit point"),
        "{m}"
    );
    assert!((s.load_factor - 0.5).abs() < 1e-4, "{}", s.load_factor);
}
