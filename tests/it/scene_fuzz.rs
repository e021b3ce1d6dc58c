//! Bad input never costs a panic, a hang or a silent wrong answer: each bad scene found by
//! hand is a named test below, then property tests throw random scenes (TOML) at the parser
//! and the validator and random inputs (JSON) at `enbeam eval`.
//!
//! The fuzz cases are deterministic (the same on every run, so the figures in
//! docs/RELIABILITY.md reproduce); `ENBEAM_FUZZ_CASES` and `ENBEAM_FUZZ_SEED` change the
//! count and the stream:
//!
//! ```sh
//! cargo test --release --test it scene_fuzz:: -- --nocapture     # prints the counts and timings
//! ENBEAM_FUZZ_CASES=100000 ENBEAM_FUZZ_SEED=7 cargo test --release --test it scene_fuzz::fuzz_scene
//! ```

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::process::Command;
use std::time::Instant;

use enbeam::assembly::{Discretization, InertiaCoeffs, SparseSystem};
use enbeam::basis::BasisKind;
use enbeam::problem::find_kernel;
use enbeam::scene::Scene;
use enbeam::{End, FieldsChoice, Problem, Section, Theory};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use toml::{Table, Value};

const BASE: &str = "[beam]\nlength = 1.0\n[section]\nE = 2.1e11\nG = 8.1e10\nrho = 7850.0\nshape = \"circle\"\nradius = 0.01\n";
const CLAMP: &str = "[[bc]]\nat = \"start\"\nkind = \"clamped\"\n";

fn err(scene: &str) -> String {
    match Scene::parse(scene) {
        Ok(_) => panic!("accepted:\n{scene}"),
        Err(e) => e.to_string(),
    }
}

fn has(e: &str, parts: &[&str]) {
    for p in parts {
        assert!(e.contains(p), "`{p}` not in: {e}");
    }
}

// ---------------------------------------------------------------------------------------
// The bugs, one test each
// ---------------------------------------------------------------------------------------

#[test]
fn shape_dimensions_must_be_positive() {
    // radius = -0.01 gave A = pi r^2 > 0 and ran with exit 0.
    let sec = "[beam]\nlength = 1.0\n[section]\nE = 2.1e11\nG = 8.1e10\n";
    for (shape, bad) in [
        ("shape = \"circle\"\nradius = -0.01\n", "`section.radius`"),
        ("shape = \"circle\"\nradius = 0.0\n", "`section.radius`"),
        (
            "shape = \"rectangle\"\nb = -0.02\nh = 0.01\n",
            "`section.b`",
        ),
        (
            "shape = \"rectangle\"\nb = -0.02\nh = -0.01\n",
            "`section.b`",
        ),
        ("shape = \"rectangle\"\nb = 0.02\nh = 0.0\n", "`section.h`"),
    ] {
        let e = err(&format!("{sec}{shape}"));
        has(&e, &[bad, "must be a positive number"]);
    }
    // so small or large that A or I leave the floating-point range the solver can use
    for (shape, bad) in [
        ("shape = \"circle\"\nradius = 1e-30\n", "`section.radius`"),
        ("shape = \"circle\"\nradius = 1e30\n", "`section.radius`"),
        (
            "shape = \"rectangle\"\nb = 1e-60\nh = 1.0\n",
            "`section.b` and `section.h`",
        ),
    ] {
        let e = err(&format!("{sec}{shape}"));
        has(&e, &[bad, "[1e-100, 1e100]"]);
    }
}

#[test]
fn a_shape_and_explicit_constants_are_not_both_accepted() {
    let sec = "[beam]\nlength = 1.0\n[section]\nE = 2.1e11\nG = 8.1e10\n";
    for (keys, named) in [
        ("shape = \"circle\"\nradius = 0.01\nA = 1.0\n", "section.A"),
        (
            "shape = \"circle\"\nradius = 0.01\nIy = 1.0\n",
            "section.Iy",
        ),
        (
            "shape = \"circle\"\nradius = 0.01\nIz = 1.0\n",
            "section.Iz",
        ),
        ("shape = \"circle\"\nradius = 0.01\nb = 1.0\n", "section.b"),
    ] {
        let e = err(&format!("{sec}{keys}"));
        has(
            &e,
            &[
                "`section.shape`",
                named,
                "give either shape + radius, or A, Iy, Iz",
            ],
        );
    }
    let e = err(&format!(
        "{sec}shape = \"rectangle\"\nb = 0.02\nh = 0.01\nIz = 1.0\n"
    ));
    has(
        &e,
        &[
            "`section.shape`",
            "`section.Iz`",
            "shape + b, h, or A, Iy, Iz",
        ],
    );
    // radius without a shape was ignored too
    let e = err(&format!(
        "{sec}A = 1.0\nIy = 1.0\nIz = 1.0\nradius = 0.01\n"
    ));
    has(&e, &["`section.radius`", "`section.shape`"]);
}

#[test]
fn more_modes_than_free_dofs_is_an_error_naming_the_maximum() {
    // 2 Hermite elements, 3d, clamped: 3 nodes x 2 x 4 fields = 24 dofs, 6 fixed: 18 free.
    let sc = Scene::parse(&format!(
        "{BASE}[mesh]\nelements = 2\n{CLAMP}[analysis]\nkind = \"modal\"\nmodes = 10000\n"
    ))
    .unwrap();
    let e = sc.problem.solve().unwrap_err().to_string();
    has(&e, &["`analysis.modes`", "10000", "at most 18"]);
    assert!(matches!(
        sc.problem.solve().unwrap_err(),
        enbeam::Error::Invalid(_)
    ));
    // exactly the maximum is fine, and every eigenpair is returned
    let mut p = sc.problem.clone();
    p.analysis = enbeam::Analysis::modal(18);
    assert_eq!(p.solve().unwrap().modes.len(), 18);
}

#[test]
fn quadrature_below_the_basis_minimum_is_an_error_naming_the_minimum() {
    // quadrature = 1 failed later with "singular tangent"; 2 with a failed line search.
    let e = err(&format!("{BASE}[mesh]\nquadrature = 1\n{CLAMP}"));
    has(&e, &["`mesh.quadrature`", "3..=20", "hermite", "singular"]);
    let e = err(&format!("{BASE}[mesh]\nquadrature = 2\n{CLAMP}"));
    has(&e, &["`mesh.quadrature`", "3..=20"]);
    assert!(Scene::parse(&format!("{BASE}[mesh]\nquadrature = 3\n{CLAMP}")).is_ok());
    let e = err(&format!(
        "{BASE}[mesh]\nbasis = \"bspline\"\ndegree = 8\nelements = 2\nquadrature = 4\n{CLAMP}"
    ));
    has(
        &e,
        &["`mesh.quadrature`", "5..=20", "degree = 8 on 2 elements"],
    );
    assert!(Scene::parse(&format!(
        "{BASE}[mesh]\nbasis = \"bspline\"\ndegree = 8\nelements = 7\nquadrature = 2\n{CLAMP}"
    ))
    .is_ok());
    let e = err(&format!(
        "{BASE}[mesh]\nbasis = \"bspline\"\ndegree = 2\nquadrature = 1\n{CLAMP}"
    ));
    has(&e, &["`mesh.quadrature`", "2..=20"]);
}

/// Dimension of the null space of a (symmetric) matrix after Jacobi scaling.
fn nullity(m: &faer::Mat<f64>) -> usize {
    let n = m.nrows();
    let dg: Vec<f64> = (0..n)
        .map(|i| {
            let a = m[(i, i)].abs();
            if a > 0.0 {
                1.0 / a.sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let s = faer::Mat::<f64>::from_fn(n, n, |i, j| dg[i] * m[(i, j)] * dg[j]);
    let sv = s.singular_values().expect("svd");
    let mx = sv.iter().cloned().fold(0.0, f64::max);
    sv.iter().filter(|&&x| x <= 1e-11 * mx).count()
}

/// (nullity of the tangent, nullity of the mass) of a 3d linear beam at q = 0, clamped at
/// the start or free.
fn nullities(
    basis: BasisKind,
    elements: usize,
    grading: f64,
    q: usize,
    clamped: bool,
) -> (usize, usize) {
    let sec = Section::rectangle(2.1e11, 8.1e10, 7850.0, 0.02, 0.01);
    let mut p = Problem::new(1.0, sec)
        .elements(elements)
        .basis(basis)
        .grading(grading)
        .quadrature(q)
        .theory(Theory::Linear)
        .fields(FieldsChoice::ThreeD);
    if clamped {
        p = p.clamp(End::Start);
    }
    let d = Discretization::new(&p, find_kernel("linear_3d_dynamic").unwrap()).unwrap();
    let dense = |vals: &[f64]| {
        let n = d.nfree();
        let mut m = faer::Mat::<f64>::zeros(n, n);
        for c in 0..n {
            for k in d.col_ptr[c]..d.col_ptr[c + 1] {
                m[(d.row_idx[k], c)] = vals[k];
            }
        }
        m
    };
    let mut sys = SparseSystem::new(&d).unwrap();
    let z = vec![0.0; d.ndof];
    let mut r = vec![0.0; d.ndof];
    d.assemble(&z, &mut r, Some(&mut sys.vals), 1.0).unwrap();
    let k = nullity(&dense(&sys.vals));
    sys.clear();
    let co = InertiaCoeffs {
        cm: 1.0,
        cg: 0.0,
        ck: 0.0,
    };
    d.assemble_inertia(&z, &z, &z, &mut r, Some(&mut sys.vals), co)
        .unwrap();
    (k, nullity(&dense(&sys.vals)))
}

#[test]
fn quadrature_minimum_is_where_the_tangent_becomes_regular() {
    // The rules of `BasisKind::min_quadrature` (Hermite 3; B-splines 1 + ceil((p - 1) / N))
    // and `min_quadrature_mass` (Hermite 2 + ceil(2 / N); B-splines 1 + ceil(p / N)),
    // checked by rank: at the minimum the stiffness of a clamped beam (the mass of a free
    // one) is regular, one point fewer it is singular. Uniform and graded meshes.
    let mut cases = vec![];
    for n in [1, 2, 3, 5, 8] {
        cases.push((BasisKind::Hermite, n));
    }
    for p in 2..=8 {
        for n in [2, 3, 4, 5, 7, 9] {
            cases.push((BasisKind::BSpline { degree: p }, n));
        }
    }
    for (basis, n) in cases {
        let (min, min_m) = (basis.min_quadrature(n), basis.min_quadrature_mass(n));
        for grading in [1.0, 4.0] {
            let at = nullities(basis, n, grading, min, true).0;
            assert_eq!(at, 0, "{basis:?} N = {n} ({grading}): K singular at {min}");
            let below = nullities(basis, n, grading, min - 1, true).0;
            assert!(below > 0, "{basis:?} N = {n}: K regular at {}", min - 1);
            let at = nullities(basis, n, grading, min_m, false).1;
            assert_eq!(
                at, 0,
                "{basis:?} N = {n} ({grading}): M singular at {min_m}"
            );
            if min_m > min {
                let below = nullities(basis, n, grading, min_m - 1, false).1;
                assert!(below > 0, "{basis:?} N = {n}: M regular at {}", min_m - 1);
            }
        }
    }
    // Hermite's minimum is 3, not 2: u' and gamma' are C0 piecewise quadratics, and
    // c (x^2 - 1/3) on every element vanishes at both Gauss points (u and gamma: nullity 2).
    assert_eq!(nullities(BasisKind::Hermite, 4, 1.0, 2, true).0, 2);
}

#[test]
fn contradictory_boundary_conditions_are_errors_naming_both_entries() {
    let e = err(&format!("{BASE}[[bc]]\nat = \"start\"\nfix = [\"v\"]\nvalues = [0.0]\n[[bc]]\nat = \"start\"\nfix = [\"v\"]\nvalues = [0.1]\n"));
    has(&e, &["`bc[1]`", "`bc[0]`", "v at the start end", "0.1"]);
    let e = err(&format!(
        "{BASE}[[bc]]\nat = \"end\"\nfix = [\"w'\", \"w'\"]\nvalues = [0.0, 1.0]\n"
    ));
    has(&e, &["`bc[0]`", "w' at the end end"]);
    let e = err(&format!(
        "{BASE}{CLAMP}[[bc]]\nat = \"start\"\nkind = \"free\"\n"
    ));
    has(&e, &["`bc[1].kind`", "\"free\"", "`bc[0]`"]);
    let e = err(&format!(
        "{BASE}[[bc]]\nat = \"start\"\nkind = \"free\"\n{CLAMP}"
    ));
    has(&e, &["`bc[1]`", "`bc[0]`", "\"free\""]);
    // consistent repetitions are fine: clamped + pinned at one end, free at the other
    assert!(Scene::parse(&format!("{BASE}{CLAMP}[[bc]]\nat = \"start\"\nkind = \"pinned\"\n[[bc]]\nat = \"end\"\nkind = \"free\"\n")).is_ok());
    // the library API: the same check without scene indices
    let sec = Section::circle(2.1e11, 8.1e10, 7850.0, 0.01);
    let e = Problem::new(1.0, sec)
        .clamp(End::Start)
        .prescribe(End::Start, enbeam::Field::V, false, 1e-3)
        .validate()
        .unwrap_err()
        .to_string();
    has(&e, &["`bc`", "fixed twice"]);
}

#[test]
fn loads_outside_the_beam_and_mixed_loads_are_errors() {
    for at in ["1.5", "-0.1", "nan", "inf"] {
        let e = err(&format!(
            "{BASE}{CLAMP}[[load]]\nat = {at}\nforce = [0.0, 1.0, 0.0]\n"
        ));
        has(&e, &["`load[0].at`"]);
    }
    let e = err(&format!(
        "{BASE}{CLAMP}[[load]]\nat = 2.0\nforce = [0.0, 1.0, 0.0]\n"
    ));
    has(&e, &["outside the beam", "[0, 1]"]);
    let e = err(&format!(
        "{BASE}{CLAMP}[[load]]\ndistributed = [0.0, 1.0, 0.0]\nmoment_kind = \"paper\"\n"
    ));
    has(&e, &["`load[0].moment_kind`", "distributed"]);
}

#[test]
fn non_finite_negative_and_zero_numbers_name_their_key_and_range() {
    let gen = "[beam]\nlength = L\n[section]\nE = EE\nG = 8.1e10\nrho = 7850.0\nA = AA\nIy = II\nIz = 1e-8\n[mesh]\nelements = NE\n[[bc]]\nat = \"start\"\nkind = \"clamped\"\n[analysis]\nkind = \"dynamic\"\ndt = DT\nt_end = TE\ntolerance = TOL\n";
    let ok = [
        ("L", "1.0"),
        ("EE", "2.1e11"),
        ("AA", "1e-4"),
        ("II", "1e-8"),
        ("NE", "4"),
        ("DT", "1e-3"),
        ("TE", "1e-2"),
        ("TOL", "1e-8"),
    ];
    let scene = |key: &str, v: &str| {
        let mut s = gen.to_string();
        for (k, d) in ok {
            s = s.replace(
                &format!("= {k}\n"),
                &format!("= {}\n", if k == key { v } else { d }),
            );
        }
        s
    };
    assert!(Scene::parse(&scene("", "")).is_ok());
    for (key, name) in [
        ("L", "beam.length"),
        ("EE", "section.E"),
        ("AA", "section.A"),
        ("II", "section.Iy"),
        ("DT", "analysis.dt"),
        ("TE", "analysis.t_end"),
        ("TOL", "analysis.tolerance"),
    ] {
        for v in ["nan", "inf", "-inf", "-1.0", "0.0"] {
            let e = err(&scene(key, v));
            assert!(e.contains(&format!("`{name}`")), "{key} = {v}: {e}");
            assert!(
                e.contains("finite") || e.contains("positive") || e.contains("(0, 1)"),
                "{key} = {v}: no range in {e}"
            );
        }
    }
    has(&err(&scene("NE", "0")), &["`mesh.elements`", "at least 1"]);
    has(
        &err(&scene("NE", "-3")),
        &["`mesh.elements`", "non-negative"],
    );
    // t_end < dt ran one step past t_end with exit 0
    has(
        &err(&scene("TE", "1e-4")),
        &["`analysis.t_end`", "`analysis.dt`", "at least"],
    );
    // tolerance >= 1 accepted the unloaded state: tip 0, converged = true
    has(
        &err(&scene("TOL", "10.0")),
        &["`analysis.tolerance`", "(0, 1)"],
    );
    has(
        &err(&scene("TOL", "1.0")),
        &["`analysis.tolerance`", "(0, 1)"],
    );
    // subnormal or huge inputs: A = 5e-324 gave a "singular tangent", length = 1e308 a
    // "singular mass matrix"
    has(
        &err(&scene("AA", "5e-324")),
        &["`section.A`", "[1e-100, 1e100]"],
    );
    has(
        &err(&scene("L", "1e308")),
        &["`beam.length`", "[1e-100, 1e100]"],
    );
    // representable element stiffness: E Iy / h^3 underflowing to 0 on a 1e100-long beam
    let e = err(&scene("L", "1e100")
        .replace("E = 2.1e11", "E = 1e-100")
        .replace("Iy = 1e-8", "Iy = 1e-100"));
    has(
        &e,
        &[
            "`section.E` x `section.Iy` / h^3",
            "`beam.length`",
            "rescale",
        ],
    );
    // loads beyond 1e100 (norms overflow: "non-finite residual")
    let e = err(&format!(
        "{BASE}{CLAMP}[[load]]\nat = \"end\"\nmoment = [0.0, -1.0, 1e308]\n"
    ));
    has(&e, &["`load.moment`", "[-1e100, 1e100]"]);
}

#[test]
fn runaway_counts_are_bounded() {
    let e = err(&format!("{BASE}{CLAMP}[analysis]\nsteps = 1000000000000\n"));
    has(&e, &["`analysis.steps`", "1..=1000000"]);
    let e = err(&format!(
        "{BASE}{CLAMP}[analysis]\nmax_iterations = 1000000000000\n"
    ));
    has(&e, &["`analysis.max_iterations`", "1..=10000"]);
}

#[test]
fn unrestrained_beams_are_refused_where_a_static_state_is_needed() {
    // free-free static
    let sc = Scene::parse(&format!(
        "{BASE}[[load]]\nat = \"end\"\nforce = [0.0, 1.0, 0.0]\n"
    ))
    .unwrap();
    has(
        &sc.problem.solve().unwrap_err().to_string(),
        &["`bc`", "rigid motion"],
    );
    // a dynamic analysis released from the static state said "the static (initial /
    // prestress) state did not converge beyond load factor 0"
    let sc = Scene::parse(&format!("{BASE}[[load]]\nat = \"end\"\nforce = [0.0, 1.0, 0.0]\n[analysis]\nkind = \"dynamic\"\ndt = 1e-3\nt_end = 1e-2\ninitial = \"static\"\n")).unwrap();
    has(
        &sc.problem.solve().unwrap_err().to_string(),
        &["`bc`", "rigid motion"],
    );
    // from rest a free beam is fine (it moves rigidly)
    let sc = Scene::parse(&format!("{BASE}[[load]]\nat = \"end\"\nforce = [0.0, 1.0, 0.0]\n[analysis]\nkind = \"dynamic\"\ndt = 1e-3\nt_end = 1e-2\n")).unwrap();
    assert!(sc.problem.solve().unwrap().converged);
}

// ---------------------------------------------------------------------------------------
// Property tests: random scenes
// ---------------------------------------------------------------------------------------

const TABLES: [&str; 8] = [
    "beam", "section", "mesh", "model", "bc", "load", "analysis", "output",
];

/// Whether a message names a key: a backquoted segment whose root (before `.`, `[`, ` `)
/// is a scene table or a key of the input, or a TOML syntax error.
fn names_a_key(msg: &str, input: &str) -> bool {
    if msg.contains("TOML syntax") {
        return true;
    }
    msg.split('`').skip(1).step_by(2).any(|seg| {
        let root = seg.split(['.', '[', ' ', '=']).next().unwrap_or("");
        !root.is_empty() && (TABLES.contains(&root) || input.contains(root))
    })
}

fn fuzz_config(default_cases: u32) -> (Config, TestRng) {
    let cases = std::env::var("ENBEAM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default_cases);
    let seed: u64 = std::env::var("ENBEAM_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 2000,
        ..Config::default()
    };
    (config, TestRng::from_seed(RngAlgorithm::ChaCha, &bytes))
}

type S = BoxedStrategy<Value>;

fn float(x: f64) -> Value {
    Value::Float(x)
}

/// Numbers of every kind: 0, negative, tiny, huge, nan, inf, integers.
fn any_number() -> S {
    prop_oneof![
        Just(float(0.0)),
        Just(float(-0.0)),
        Just(float(-1.0)),
        Just(float(1e308)),
        Just(float(-1e308)),
        Just(float(5e-324)),
        Just(float(1e-300)),
        Just(float(f64::NAN)),
        Just(float(f64::INFINITY)),
        Just(float(f64::NEG_INFINITY)),
        (-1e6f64..1e6).prop_map(float),
        any::<f64>().prop_map(float),
        any::<i64>().prop_map(Value::Integer),
        (-3i64..30).prop_map(Value::Integer),
    ]
    .boxed()
}

fn word() -> BoxedStrategy<String> {
    prop_oneof![
        prop::sample::select(vec![
            "start",
            "end",
            "clamped",
            "pinned",
            "free",
            "circle",
            "rectangle",
            "none",
            "hermite",
            "bspline",
            "enhanced",
            "naive",
            "linear",
            "exact",
            "rod",
            "auto",
            "3d",
            "planar",
            "static",
            "dynamic",
            "modal",
            "stability",
            "rest",
            "dead",
            "paper",
            "u",
            "v",
            "w",
            "gamma",
            "u'",
            "v'",
            "w'",
            "gamma'",
            "",
            "lagrange",
        ])
        .prop_map(str::to_string),
        "[a-z' \"\\\\é\\n]{0,6}",
    ]
    .boxed()
}

/// A value of any type (mostly the wrong one).
fn garbage() -> S {
    let leaf = prop_oneof![
        any_number(),
        word().prop_map(Value::String),
        any::<bool>().prop_map(Value::Boolean),
    ];
    leaf.prop_recursive(2, 8, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..5).prop_map(Value::Array),
            prop::collection::btree_map("[a-zA-Z_]{1,5}", inner, 0..3)
                .prop_map(|m| Value::Table(m.into_iter().collect())),
        ]
    })
    .boxed()
}

/// A plausible number in `[lo, hi]` most of the time, anything else sometimes.
fn num(lo: f64, hi: f64) -> S {
    prop_oneof![
        40 => (lo..=hi).prop_map(float),
        2 => any_number(),
        1 => garbage(),
    ]
    .boxed()
}

fn int(lo: i64, hi: i64) -> S {
    prop_oneof![
        40 => (lo..=hi).prop_map(Value::Integer),
        2 => any_number(),
        1 => garbage(),
    ]
    .boxed()
}

fn choice(allowed: &'static [&'static str]) -> S {
    prop_oneof![
        40 => prop::sample::select(allowed).prop_map(|s| Value::String(s.to_string())),
        1 => word().prop_map(Value::String),
        1 => garbage(),
    ]
    .boxed()
}

fn boolean() -> S {
    prop_oneof![10 => any::<bool>().prop_map(Value::Boolean), 1 => garbage()].boxed()
}

fn numbers(len: std::ops::Range<usize>, lo: f64, hi: f64) -> S {
    prop_oneof![
        12 => prop::collection::vec((lo..=hi).prop_map(float), len),
        2 => prop::collection::vec(any_number(), 0..5),
        1 => prop::collection::vec(garbage(), 0..4),
    ]
    .prop_map(Value::Array)
    .boxed()
}

fn vec3(lo: f64, hi: f64) -> S {
    prop_oneof![12 => numbers(3..4, lo, hi), 1 => garbage()].boxed()
}

/// A table: each `(key, probability, value)` present with its probability, plus now and
/// then an unknown key.
fn table(entries: Vec<(&'static str, f64, S)>) -> BoxedStrategy<Table> {
    let parts: Vec<BoxedStrategy<Option<(String, Value)>>> = entries
        .into_iter()
        .map(|(k, p, v)| prop::option::weighted(p, v.prop_map(move |v| (k.to_string(), v))).boxed())
        .collect();
    let unknown = prop::option::weighted(0.02, ("[a-zA-Z_][a-zA-Z0-9_']{0,6}", garbage()));
    (parts, unknown)
        .prop_map(|(parts, unknown)| {
            let mut t = Table::new();
            for (k, v) in parts.into_iter().flatten().chain(unknown) {
                t.insert(k, v);
            }
            t
        })
        .boxed()
}

fn tab(t: BoxedStrategy<Table>) -> S {
    prop_oneof![40 => t.prop_map(Value::Table), 1 => garbage()].boxed()
}

fn array_of(t: BoxedStrategy<Table>, max: usize) -> S {
    prop_oneof![
        40 => prop::collection::vec(t.clone().prop_map(Value::Table), 0..max).prop_map(Value::Array),
        1 => t.prop_map(Value::Table),
        1 => garbage(),
    ]
    .boxed()
}

/// Two tables merged (the second's keys win).
fn merge(parts: Vec<BoxedStrategy<Table>>) -> BoxedStrategy<Table> {
    parts
        .prop_map(|ts| {
            let mut out = Table::new();
            for t in ts {
                out.extend(t);
            }
            out
        })
        .boxed()
}

fn fixed(k: &'static str, v: &'static str) -> (&'static str, f64, S) {
    (k, 0.97, choice_of(v))
}

/// Mostly the given string, now and then another word or value.
fn choice_of(v: &'static str) -> S {
    prop_oneof![
        30 => Just(Value::String(v.to_string())),
        1 => word().prop_map(Value::String),
        1 => garbage(),
    ]
    .boxed()
}

/// Random scenes: each table in one of its consistent forms most of the time (a section
/// by shape or by constants, a bc by kind or by fix, the analysis keys of its kind), and
/// now and then a random mixture of every key of the table.
fn scene_table() -> BoxedStrategy<Table> {
    let beam = table(vec![("length", 0.97, num(0.1, 10.0))]);
    let material = || {
        table(vec![
            ("E", 0.97, num(1e6, 3e11)),
            ("G", 0.97, num(1e6, 1e11)),
            ("rho", 0.7, num(0.0, 1e4)),
        ])
    };
    let section_any = table(vec![
        ("E", 0.97, num(1e6, 3e11)),
        ("G", 0.97, num(1e6, 1e11)),
        ("rho", 0.7, num(0.0, 1e4)),
        ("A", 0.45, num(1e-6, 1e-2)),
        ("Iy", 0.45, num(1e-12, 1e-6)),
        ("Iz", 0.45, num(1e-12, 1e-6)),
        ("J", 0.2, num(1e-13, 2e-6)),
        ("shape", 0.5, choice(&["circle", "rectangle", "none"])),
        ("radius", 0.3, num(1e-3, 0.1)),
        ("b", 0.2, num(1e-3, 0.1)),
        ("h", 0.2, num(1e-3, 0.1)),
    ]);
    let section = prop_oneof![
        5 => merge(vec![material(), table(vec![fixed("shape", "circle"), ("radius", 0.97, num(1e-3, 0.1))])]),
        3 => merge(vec![material(), table(vec![fixed("shape", "rectangle"), ("b", 0.97, num(1e-3, 0.1)), ("h", 0.97, num(1e-3, 0.1))])]),
        5 => merge(vec![material(), table(vec![("A", 0.97, num(1e-6, 1e-2)), ("Iy", 0.97, num(1e-12, 1e-6)), ("Iz", 0.97, num(1e-12, 1e-6))])]),
        1 => section_any,
    ]
    .boxed();
    // `elements = "auto"` refines until `target_error` is met (static analyses only)
    let elements = || prop_oneof![12 => int(1, 40), 1 => choice_of("auto")].boxed();
    let mesh_any = table(vec![
        ("elements", 0.6, elements()),
        ("target_error", 0.1, num(1e-10, 1e-3)),
        ("basis", 0.4, choice(&["hermite", "bspline"])),
        ("degree", 0.3, int(2, 8)),
        ("grading", 0.2, num(0.2, 5.0)),
        ("quadrature", 0.2, int(1, 8)),
    ]);
    let mesh_common = || {
        vec![
            ("elements", 0.6, elements()),
            ("target_error", 0.05, num(1e-10, 1e-3)),
            ("grading", 0.2, num(0.2, 5.0)),
            ("quadrature", 0.2, int(1, 8)),
        ]
    };
    let mut hermite = mesh_common();
    hermite.push(("basis", 0.5, choice_of("hermite")));
    let mut bspline = mesh_common();
    bspline.push(fixed("basis", "bspline"));
    bspline.push(("degree", 0.7, int(2, 8)));
    let mesh = prop_oneof![5 => table(hermite), 3 => table(bspline), 1 => mesh_any].boxed();
    let model = table(vec![
        (
            "theory",
            0.6,
            choice(&["enhanced", "naive", "linear", "exact", "rod"]),
        ),
        ("gravity", 0.2, num(-20.0, 20.0)),
        ("rotary_inertia", 0.2, boolean()),
        ("fields", 0.3, choice(&["auto", "3d", "planar"])),
    ]);
    let field = || {
        prop::sample::select(vec!["u", "v", "w", "gamma", "u'", "v'", "w'", "gamma'"])
            .prop_map(|s| Value::String(s.to_string()))
    };
    let fix_any = prop_oneof![
        12 => prop::collection::vec(field(), 0..5).prop_map(Value::Array),
        1 => garbage(),
    ]
    .boxed();
    let bc_at = || ("at", 0.97, choice(&["start", "end"]));
    let bc_kind = table(vec![
        bc_at(),
        ("kind", 0.97, choice(&["clamped", "pinned", "free"])),
    ]);
    let bc_fix = (
        table(vec![bc_at()]),
        prop::collection::vec(field(), 1..5).prop_flat_map(|f| {
            let n = f.len();
            (
                Just(f),
                prop::option::weighted(
                    0.5,
                    prop::collection::vec((-0.1f64..0.1).prop_map(float), n),
                ),
            )
        }),
    )
        .prop_map(|(mut t, (f, v))| {
            t.insert("fix".into(), Value::Array(f));
            if let Some(v) = v {
                t.insert("values".into(), Value::Array(v));
            }
            t
        })
        .boxed();
    let bc_any = table(vec![
        ("at", 0.95, choice(&["start", "end"])),
        ("kind", 0.7, choice(&["clamped", "pinned", "free"])),
        ("fix", 0.3, fix_any),
        ("values", 0.15, numbers(0..5, -0.1, 0.1)),
    ]);
    let bc = prop_oneof![8 => bc_kind, 3 => bc_fix, 1 => bc_any].boxed();
    // Usually a clamp first (most users' scenes), then anything.
    let clamp = table(vec![fixed("at", "start"), fixed("kind", "clamped")]);
    let bcs = prop_oneof![
        12 => (prop_oneof![3 => clamp, 1 => bc.clone()], prop::collection::vec(bc.clone(), 0..3))
            .prop_map(|(first, rest)| {
                Value::Array(std::iter::once(first).chain(rest).map(Value::Table).collect())
            }),
        2 => array_of(bc, 3),
    ]
    .boxed();
    let at = prop_oneof![
        4 => choice(&["start", "end"]),
        1 => num(-0.5, 12.0),
    ]
    .boxed();
    let point = table(vec![
        ("at", 0.97, at.clone()),
        ("force", 0.7, vec3(-1e3, 1e3)),
        ("moment", 0.3, vec3(-1e2, 1e2)),
        ("moment_kind", 0.15, choice(&["dead", "paper"])),
    ]);
    let distributed = table(vec![
        ("distributed", 0.8, vec3(-1e2, 1e2)),
        ("distributed_torque", 0.3, num(-10.0, 10.0)),
    ]);
    let load_any = table(vec![
        ("at", 0.7, at),
        ("force", 0.6, vec3(-1e3, 1e3)),
        ("moment", 0.3, vec3(-1e2, 1e2)),
        ("moment_kind", 0.15, choice(&["dead", "paper"])),
        ("distributed", 0.2, vec3(-1e2, 1e2)),
        ("distributed_torque", 0.1, num(-10.0, 10.0)),
    ]);
    let load = prop_oneof![8 => point, 3 => distributed, 1 => load_any].boxed();
    let tolerance = || ("tolerance", 0.2, num(1e-12, 1e-6));
    let analysis_any = table(vec![
        (
            "kind",
            0.6,
            choice(&["static", "dynamic", "modal", "stability"]),
        ),
        ("steps", 0.25, int(1, 30)),
        tolerance(),
        ("max_iterations", 0.1, int(1, 50)),
        ("dt", 0.3, num(1e-5, 1e-2)),
        ("t_end", 0.3, num(1e-4, 1.0)),
        ("rho_inf", 0.1, num(0.0, 1.0)),
        ("initial", 0.1, choice(&["rest", "static"])),
        ("modes", 0.2, int(1, 40)),
        ("prestress", 0.1, boolean()),
        ("max_load_factor", 0.1, num(0.1, 10.0)),
    ]);
    let analysis = prop_oneof![
        6 => table(vec![("kind", 0.5, choice_of("static")), ("steps", 0.4, int(1, 10)), tolerance(), ("max_iterations", 0.2, int(1, 50))]),
        3 => table(vec![fixed("kind", "dynamic"), ("dt", 0.97, num(1e-4, 1e-2)), ("t_end", 0.97, num(1e-3, 5e-2)), ("rho_inf", 0.3, num(0.0, 1.0)), ("initial", 0.3, choice(&["rest", "static"])), tolerance()]),
        3 => table(vec![fixed("kind", "modal"), ("modes", 0.7, int(1, 40)), ("prestress", 0.3, boolean()), tolerance()]),
        2 => table(vec![fixed("kind", "stability"), ("max_load_factor", 0.5, num(0.1, 10.0)), ("steps", 0.5, int(1, 30)), tolerance()]),
        1 => analysis_any,
    ]
    .boxed();
    let output = table(vec![("dir", 0.9, choice(&["out", "out/x"]))]);
    table(vec![
        ("beam", 0.97, tab(beam)),
        ("section", 0.97, tab(section)),
        ("mesh", 0.6, tab(mesh)),
        ("model", 0.5, tab(model)),
        ("bc", 0.9, bcs),
        ("load", 0.6, array_of(load, 3)),
        ("analysis", 0.6, tab(analysis)),
        ("output", 0.2, tab(output)),
    ])
}

fn toml_key(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        k.to_string()
    } else {
        serde_json::to_string(k).unwrap()
    }
}

fn toml_value(v: &Value) -> String {
    match v {
        Value::Float(x) if x.is_nan() => "nan".into(),
        Value::Float(x) if x.is_infinite() => (if *x > 0.0 { "inf" } else { "-inf" }).into(),
        Value::Float(x) => format!("{x:?}"),
        Value::Integer(i) => i.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::String(s) => serde_json::to_string(s).unwrap(),
        Value::Datetime(d) => d.to_string(),
        Value::Array(a) => format!(
            "[{}]",
            a.iter().map(toml_value).collect::<Vec<_>>().join(", ")
        ),
        Value::Table(t) => format!(
            "{{{}}}",
            t.iter()
                .map(|(k, v)| format!("{} = {}", toml_key(k), toml_value(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// TOML text of a root table: plain values first, then `[table]`s and `[[array]]`s of
/// tables (nested values inline).
fn toml_text(root: &Table) -> String {
    let mut head = String::new();
    let mut body = String::new();
    let lines = |t: &Table| -> String {
        t.iter()
            .map(|(k, v)| format!("{} = {}\n", toml_key(k), toml_value(v)))
            .collect()
    };
    for (k, v) in root {
        match v {
            Value::Table(t) => body += &format!("[{}]\n{}", toml_key(k), lines(t)),
            Value::Array(a) if !a.is_empty() && a.iter().all(Value::is_table) => {
                for t in a {
                    body += &format!("[[{}]]\n{}", toml_key(k), lines(t.as_table().unwrap()));
                }
            }
            _ => head += &format!("{} = {}\n", toml_key(k), toml_value(v)),
        }
    }
    head + &body
}

/// Now and then a broken text: cut, a character inserted, a line dropped.
fn scene_text() -> impl Strategy<Value = String> {
    let mutation = prop::option::weighted(
        0.05,
        (
            0..3u8,
            any::<prop::sample::Index>(),
            prop::sample::select(vec![
                '[', ']', '=', '"', '{', '\n', '#', ',', '.', 'x', '\'',
            ]),
        ),
    );
    (scene_table(), mutation).prop_map(|(t, m)| {
        let mut s = toml_text(&t);
        if let Some((kind, at, c)) = m {
            let chars: Vec<char> = s.chars().collect();
            let i = at.index(chars.len() + 1);
            s = match kind {
                0 => chars[..i].iter().collect(),
                1 => chars[..i]
                    .iter()
                    .chain(std::iter::once(&c))
                    .chain(&chars[i..])
                    .collect(),
                _ => {
                    let lines: Vec<&str> = s.lines().collect();
                    let j = at.index(lines.len().max(1));
                    lines
                        .iter()
                        .enumerate()
                        .filter(|(k, _)| *k != j)
                        .map(|(_, l)| format!("{l}\n"))
                        .collect()
                }
            };
        }
        s
    })
}

#[derive(Debug, Default)]
struct Tally {
    syntax: usize,
    invalid: usize,
    parsed: usize,
    restrained: usize,
    discretised: usize,
    /// Messages by their first 48 characters (printed with ENBEAM_FUZZ_HISTOGRAM=1).
    messages: std::collections::BTreeMap<String, usize>,
}

/// What a user's scene goes through before the solve: parse (with validation), validate
/// again, the variant, the restraint check, and (small meshes) the discretisation.
fn through_the_front_end(text: &str, tally: &mut Tally) -> Result<(), String> {
    let sc = match Scene::parse(text) {
        Ok(sc) => sc,
        Err(e) => {
            let m = e.to_string();
            if !matches!(e, enbeam::Error::Invalid(_)) {
                return Err(format!("not an Invalid error: {m}"));
            }
            if m.contains("TOML syntax") {
                tally.syntax += 1;
            } else {
                tally.invalid += 1;
                *tally
                    .messages
                    .entry(m.chars().take(48).collect())
                    .or_default() += 1;
            }
            return if names_a_key(&m, text) {
                Ok(())
            } else {
                Err(format!("the message names no key: {m}"))
            };
        }
    };
    tally.parsed += 1;
    let p = &sc.problem;
    p.validate()
        .map_err(|e| format!("parsed, then invalid: {e}"))?;
    let checked = (|| -> enbeam::Result<()> {
        let variant = p.variant_name()?;
        p.check_restrained(p.is_3d()?)?;
        tally.restrained += 1;
        if p.elements <= 200 {
            Discretization::new(p, find_kernel(&variant)?)?;
            tally.discretised += 1;
        }
        Ok(())
    })();
    match checked {
        Ok(()) => Ok(()),
        Err(e) => {
            let m = e.to_string();
            *tally
                .messages
                .entry(m.chars().take(48).collect())
                .or_default() += 1;
            if names_a_key(&m, text) {
                Ok(())
            } else {
                Err(format!("the message names no key: {m}"))
            }
        }
    }
}

#[test]
fn fuzz_scene_parser_and_validator() {
    let (config, rng) = fuzz_config(10_000);
    let cases = config.cases;
    let mut runner = TestRunner::new_with_rng(config, rng);
    let tally = std::cell::RefCell::new(Tally::default());
    let t0 = Instant::now();
    let result = runner.run(&scene_text(), |text| {
        let mut t = tally.borrow_mut();
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let mut local = Tally::default();
            let r = through_the_front_end(&text, &mut local);
            (r, local)
        }));
        match outcome {
            Err(_) => Err(TestCaseError::fail(format!("panic on:\n{text}"))),
            Ok((Err(m), _)) => Err(TestCaseError::fail(format!("{m}\non:\n{text}"))),
            Ok((Ok(()), l)) => {
                t.syntax += l.syntax;
                t.invalid += l.invalid;
                t.parsed += l.parsed;
                t.restrained += l.restrained;
                t.discretised += l.discretised;
                for (k, v) in l.messages {
                    *t.messages.entry(k).or_default() += v;
                }
                Ok(())
            }
        }
    });
    let secs = t0.elapsed().as_secs_f64();
    if let Err(e) = result {
        panic!("{e}");
    }
    let t = tally.into_inner();
    eprintln!(
        "fuzz_scene: {cases} cases in {secs:.2} s: {} TOML syntax errors, {} invalid, {} parsed ({} restrained, {} discretised)",
        t.syntax, t.invalid, t.parsed, t.restrained, t.discretised
    );
    if std::env::var_os("ENBEAM_FUZZ_HISTOGRAM").is_some() {
        let mut m: Vec<_> = t.messages.iter().collect();
        m.sort_by(|a, b| b.1.cmp(a.1));
        for (k, v) in m.iter().take(40) {
            eprintln!("{v:6}  {k}");
        }
    }
    // The generator must reach the validator's far end, not only produce garbage.
    let n = cases as usize;
    assert!(t.parsed * 20 >= n, "only {} of {n} parsed", t.parsed);
    assert!(t.restrained * 50 >= n, "only {} restrained", t.restrained);
    assert!(t.syntax * 200 >= n, "only {} syntax errors", t.syntax);
}

// ---------------------------------------------------------------------------------------
// Property tests: random `enbeam eval` input through the binary
// ---------------------------------------------------------------------------------------

fn json_number() -> BoxedStrategy<String> {
    prop_oneof![
        8 => (-2.0f64..2.0).prop_map(|x| format!("{x:?}")),
        1 => prop::sample::select(vec![
            "0", "-0", "-1", "1e308", "-1e308", "1e400", "-1e400", "5e-324", "1e-400",
            "18446744073709551616", "-9223372036854775809", "1.7976931348623157e308",
        ])
        .prop_map(str::to_string),
        1 => any::<f64>().prop_map(|x| serde_json::to_string(&x).unwrap()),
        1 => any::<i64>().prop_map(|x| x.to_string()),
    ]
    .boxed()
}

fn json_garbage() -> BoxedStrategy<String> {
    let leaf = prop_oneof![
        json_number(),
        Just("null".to_string()),
        Just("true".to_string()),
        "[a-z0-9 ]{0,5}".prop_map(|s| serde_json::to_string(&s).unwrap()),
    ];
    leaf.prop_recursive(3, 10, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec(("[a-zA-Z0-9_]{1,4}", inner), 0..3).prop_map(|v| {
                let kv: Vec<String> = v
                    .into_iter()
                    .map(|(k, x)| format!("{}: {x}", serde_json::to_string(&k).unwrap()))
                    .collect();
                format!("{{{}}}", kv.join(", "))
            }),
        ]
    })
    .boxed()
}

fn json_object(entries: Vec<(&'static str, f64, BoxedStrategy<String>)>) -> BoxedStrategy<String> {
    let parts: Vec<_> = entries
        .into_iter()
        .map(|(k, p, v)| prop::option::weighted(p, v.prop_map(move |v| format!("\"{k}\": {v}"))))
        .collect();
    let unknown = prop::option::weighted(0.03, ("[a-z0-9]{1,4}", json_garbage()));
    (parts, unknown)
        .prop_map(|(parts, unknown)| {
            let mut kv: Vec<String> = parts.into_iter().flatten().collect();
            if let Some((k, v)) = unknown {
                kv.push(format!("\"x{k}\": {v}"));
            }
            format!("{{{}}}", kv.join(", "))
        })
        .boxed()
}

fn eval_input() -> impl Strategy<Value = (String, bool, bool, String)> {
    let good = |lo: f64, hi: f64| -> BoxedStrategy<String> {
        prop_oneof![
            60 => (lo..hi).prop_map(|x| format!("{x:?}")),
            2 => json_number(),
            1 => json_garbage(),
        ]
        .boxed()
    };
    let section = json_object(vec![
        ("E", 0.98, good(0.1, 3.0)),
        ("G", 0.98, good(0.1, 3.0)),
        ("A", 0.98, good(0.1, 3.0)),
        ("Iy", 0.98, good(0.1, 3.0)),
        ("Iz", 0.98, good(0.1, 3.0)),
        ("J", 0.1, good(0.1, 3.0)),
        ("rho", 0.2, good(0.0, 3.0)),
    ]);
    let jets = ["u1", "u2", "v1", "v2", "w1", "w2", "g0", "g1"];
    let state = json_object(jets.iter().map(|j| (*j, 0.97, good(-0.4, 0.4))).collect());
    let states = prop_oneof![
        20 => prop::collection::vec(state, 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
        1 => json_garbage(),
    ];
    let doc = prop_oneof![
        20 => (prop_oneof![20 => section.boxed(), 1 => json_garbage()], states).prop_map(|(s, st)| format!("{{\"section\": {s}, \"states\": {st}}}")),
        1 => json_garbage(),
        1 => "[{}\\[\\]\",:a-z0-9]{0,12}",
    ];
    let theory = prop_oneof![
        12 => prop::sample::select(vec!["enhanced", "naive", "linear", "exact", "rod"]).prop_map(str::to_string),
        1 => "[a-z]{0,6}",
    ];
    (theory, any::<bool>(), any::<bool>(), doc)
}

#[test]
fn fuzz_eval_input_through_the_cli() {
    let (config, rng) = fuzz_config(300);
    let cases = config.cases;
    let mut runner = TestRunner::new_with_rng(config, rng);
    let dir = std::env::temp_dir().join(format!("enbeam-eval-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("states.json");
    let (ok, bad) = (std::cell::Cell::new(0usize), std::cell::Cell::new(0usize));
    let t0 = Instant::now();
    let result = runner.run(&eval_input(), |(theory, planar, tangent, doc)| {
        std::fs::write(&input, &doc).unwrap();
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_enbeam"));
        cmd.args(["eval", "--theory", &theory, "--input"])
            .arg(&input);
        if planar {
            cmd.arg("--planar");
        }
        if tangent {
            cmd.arg("--tangent");
        }
        let out = cmd.output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let what = format!("theory {theory} planar {planar}: {doc}\nstderr: {stderr}");
        match out.status.code() {
            Some(0) => {
                let v: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| {
                    TestCaseError::fail(format!("exit 0 without JSON ({e}): {what}"))
                })?;
                prop_assert!(v["stress"].is_array(), "{}", what);
                ok.set(ok.get() + 1);
            }
            Some(2) => {
                prop_assert!(
                    stderr.starts_with("error: ")
                        && (stderr.contains('`') || stderr.contains("invalid JSON")),
                    "exit 2 without a message naming the key: {}",
                    what
                );
                bad.set(bad.get() + 1);
            }
            code => prop_assert!(false, "exit code {:?} (101 = panic): {}", code, what),
        }
        Ok(())
    });
    let secs = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = result {
        panic!("{e}");
    }
    eprintln!(
        "fuzz_eval: {cases} cases in {secs:.2} s: {} evaluated (exit 0), {} refused (exit 2)",
        ok.get(),
        bad.get()
    );
    assert!(
        ok.get() * 10 >= cases as usize,
        "only {} evaluated",
        ok.get()
    );
}

#[test]
fn eval_refuses_unknown_keys() {
    // A 3d jet given to the planar kernel, or a typo, was silently ignored.
    let dir = std::env::temp_dir().join(format!("enbeam-eval-keys-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("states.json");
    let sec = r#"{"E": 2.0, "G": 1.0, "A": 3.0, "Iy": 0.5, "Iz": 0.25}"#;
    for (doc, key) in [
        (format!(r#"{{"section": {sec}, "states": [{{"u1": 0.1, "u2": 0.0, "v1": 0.0, "v2": 0.3, "w1": 0.2}}]}}"#), "`states[0].w1`"),
        (r#"{"section": {"E": 2.0, "G": 1.0, "A": 3.0, "Iy": 0.5, "Iz": 0.25, "Ip": 1.0}, "states": []}"#.to_string(), "`section.Ip`"),
        (format!(r#"{{"section": {sec}, "states": [], "state": []}}"#), "`state`"),
    ] {
        std::fs::write(&p, &doc).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_enbeam"))
            .args(["eval", "--theory", "enhanced", "--planar", "--input"])
            .arg(&p)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{doc}: {e}");
        has(&e, &["unknown key", key]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Whether a parsed scene is cheap enough to solve in the fuzz (the bounds are the test's,
/// not the solver's).
fn cheap(p: &Problem) -> bool {
    use enbeam::Analysis::*;
    p.elements <= 24
        && p.auto_mesh.is_none()
        && match p.analysis {
            Static { steps, .. } => steps <= 10,
            Dynamic { dt, t_end, .. } => t_end / dt <= 100.0,
            Modal { .. } => true,
            Stability { steps, .. } => steps <= 30,
        }
}

#[test]
fn fuzz_solve_small_scenes() {
    // The random scenes that pass the front end and are small enough, solved: never a
    // panic; an error is bad input naming a key or a solver failure with its reason; a
    // converged answer is finite.
    let (config, rng) = fuzz_config(10_000);
    let cases = config.cases;
    let mut runner = TestRunner::new_with_rng(config, rng);
    let counts = std::cell::RefCell::new([0usize; 4]); // solved, converged, invalid, failed
    let t0 = Instant::now();
    let result = runner.run(&scene_text(), |text| {
        let Ok(sc) = Scene::parse(&text) else {
            return Ok(());
        };
        if !cheap(&sc.problem) {
            return Ok(());
        }
        let r = catch_unwind(AssertUnwindSafe(|| sc.problem.solve()));
        let mut c = counts.borrow_mut();
        if std::env::var_os("ENBEAM_FUZZ_HISTOGRAM").is_some() {
            match &r {
                Ok(Ok(sol)) if !sol.converged => {
                    eprintln!("not converged: {:?}\n{text}\n---", sol.message)
                }
                Ok(Err(e)) if !matches!(e, enbeam::Error::Invalid(_)) => {
                    eprintln!("error: {e}\n{text}\n---")
                }
                _ => {}
            }
        }
        match r {
            Err(_) => {
                return Err(TestCaseError::fail(format!(
                    "panic in the solve of:\n{text}"
                )))
            }
            Ok(Ok(sol)) => {
                c[0] += 1;
                if sol.converged {
                    c[1] += 1;
                    prop_assert!(
                        sol.q.iter().all(|x| x.is_finite()),
                        "converged to a non-finite state:\n{}",
                        text
                    );
                } else {
                    prop_assert!(
                        sol.message.is_some(),
                        "not converged, no message:\n{}",
                        text
                    );
                }
            }
            Ok(Err(e @ enbeam::Error::Invalid(_))) => {
                c[2] += 1;
                let m = e.to_string();
                prop_assert!(names_a_key(&m, &text), "{}\non:\n{}", m, text);
            }
            Ok(Err(_)) => c[3] += 1,
        }
        Ok(())
    });
    let secs = t0.elapsed().as_secs_f64();
    if let Err(e) = result {
        panic!("{e}");
    }
    let c = counts.into_inner();
    eprintln!(
        "fuzz_solve: {cases} cases in {secs:.2} s: {} solved ({} converged), {} invalid, {} solver errors",
        c[0], c[1], c[2], c[3]
    );
    assert!(c[0] * 40 >= cases as usize, "only {} solved", c[0]);
}

#[test]
fn the_cli_exits_2_on_the_bad_scenes() {
    let dir = std::env::temp_dir().join(format!("enbeam-bad-scenes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("bad.toml");
    let sec = "[beam]\nlength = 1.0\n[section]\nE = 2.1e11\nG = 8.1e10\nrho = 7850.0\n";
    for (text, key) in [
        (
            format!("{sec}shape = \"circle\"\nradius = -0.01\n{CLAMP}"),
            "`section.radius`",
        ),
        (
            format!("{sec}shape = \"circle\"\nradius = 0.01\nA = 1.0\n{CLAMP}"),
            "`section.A`",
        ),
        (
            format!("{BASE}{CLAMP}[analysis]\nkind = \"modal\"\nmodes = 10000\n"),
            "`analysis.modes`",
        ),
        (
            format!("{BASE}[mesh]\nquadrature = 1\n{CLAMP}"),
            "`mesh.quadrature`",
        ),
        (
            format!("{BASE}[[load]]\nat = \"end\"\nforce = [0.0, 1.0, 0.0]\n"),
            "`bc`",
        ),
    ] {
        std::fs::write(&scene, &text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_enbeam"))
            .args(["solve"])
            .arg(&scene)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text}\n{e}");
        has(&e, &[key]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
