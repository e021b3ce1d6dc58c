//! The specialised element loop (numerics/element_loop.rs) against the generic loop of
//! `Discretization::assemble` (`force_generic_loop`): residual and tangent of every emitted
//! variant, Hermite and cubic B-splines, uniform and graded meshes, at a state that excites
//! every jet; the tabulated basis; the error paths.

use enbeam::assembly::{force_generic_loop, Discretization};
use enbeam::basis::BasisKind;
use enbeam::double_double::LowParts;
use enbeam::element_loop::{force_baseline_simd, BasisTables};
use enbeam::generated::KERNELS;
use enbeam::problem::find_kernel;
use enbeam::{End, Error, FieldsChoice, Problem, Section, Theory};

fn problem(theory: Theory, three_d: bool, basis: BasisKind, grading: f64) -> Problem {
    let sec = Section::rectangle(2.1e11, 8.1e10, 7850.0, 0.02, 0.01);
    Problem::new(1.3, sec)
        .elements(7)
        .basis(basis)
        .grading(grading)
        .theory(theory)
        .fields(if three_d {
            FieldsChoice::ThreeD
        } else {
            FieldsChoice::Planar
        })
        .clamp(End::Start)
}

/// Both loops on the same problem: (fixed, generic).
fn both(p: &Problem, name: &str) -> (Discretization, Discretization) {
    let kernel = find_kernel(name).expect("kernel");
    let fixed = Discretization::new(p, kernel).expect("discretise");
    let old = force_generic_loop(true);
    let generic = Discretization::new(p, kernel);
    force_generic_loop(old);
    (fixed, generic.expect("discretise"))
}

fn state(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 2e-2 * (0.61 * i as f64 + 0.3).sin() * if i % 3 == 0 { 0.3 } else { 1.0 })
        .collect()
}

/// The theory a kernel's info names.
fn theory_of(name: &str) -> Theory {
    Theory::ALL
        .into_iter()
        .find(|t| t.name() == name)
        .expect("theory of the kernel")
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn specialised_loop_equals_the_generic_loop_for_every_variant() {
    let mut checked = 0;
    for k in KERNELS {
        let info = k.info();
        let theory = theory_of(info.theory);
        let three_d = info.fields == "3d";
        for (basis, grading) in [
            (BasisKind::Hermite, 1.0),
            (BasisKind::Hermite, 3.0),
            (BasisKind::BSpline { degree: 3 }, 1.0),
            (BasisKind::BSpline { degree: 3 }, 0.4),
        ] {
            let p = problem(theory, three_d, basis, grading);
            let (fixed, generic) = both(&p, info.name);
            assert!(
                fixed.uses_fixed_loop(),
                "{}: no specialised loop",
                info.name
            );
            assert!(!generic.uses_fixed_loop());
            let q = state(fixed.ndof);
            for kscale in [1.0, 0.25] {
                let mut r1 = vec![0.0; fixed.ndof];
                let mut r2 = vec![0.0; fixed.ndof];
                let mut k1 = vec![0.0; fixed.nnz()];
                let mut k2 = vec![0.0; fixed.nnz()];
                fixed.assemble(&q, &mut r1, Some(&mut k1), kscale).unwrap();
                generic
                    .assemble(&q, &mut r2, Some(&mut k2), kscale)
                    .unwrap();
                let mut r3 = vec![0.0; fixed.ndof];
                fixed.assemble(&q, &mut r3, None, kscale).unwrap();
                // Same terms, except that the specialised loop shares the basis table of
                // elements whose lengths agree to 1e-12, adds the zeros the generic loop
                // skips and sums each tangent entry over the element's points before adding
                // it to the element matrix (the generic loop adds point by point): agreement
                // to a few hundred ulps of the largest entry (1e-13 leaves a wide margin; the
                // sums have 4 x 7 terms of one sign-mixed magnitude).
                let dr = r1
                    .iter()
                    .zip(&r2)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                let dk = k1
                    .iter()
                    .zip(&k2)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(
                    dr <= 1e-13 * max_abs(&r2),
                    "{} {basis:?} grading {grading}: residual differs by {dr:e} of {:e}",
                    info.name,
                    max_abs(&r2)
                );
                assert!(
                    dk <= 1e-13 * max_abs(&k2),
                    "{} {basis:?} grading {grading}: tangent differs by {dk:e} of {:e}",
                    info.name,
                    max_abs(&k2)
                );
                // The residual alone: the kernel's `stress` and `stress_tangent` compute N
                // by different straight-line programs (their own CSE), equal to a few ulps.
                let d3 = r1
                    .iter()
                    .zip(&r3)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(
                    d3 <= 1e-14 * max_abs(&r1),
                    "{}: residual-only call differs by {d3:e}",
                    info.name
                );
                assert!(max_abs(&r2) > 0.0 && max_abs(&k2) > 0.0);
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 4 * KERNELS.len());
}

/// `Discretization::assemble_compensated` (the tangent's scatter by TwoSums, the rounding
/// errors into the low parts, f32 multiples of `Discretization::low_part_scale`) against
/// `assemble`, every variant, Hermite and B-spline, uniform and graded, in both loops
/// (specialised and generic): the residual and the values are the same bits (TwoSum's sum is
/// the rounded sum, in the same order), and the low parts hold one TwoSum error per element
/// contribution after the first: at most `eps / 2` of a partial sum each, and an entry has at
/// most 4 contributions (cubic B-splines), so below `2 eps` of the largest entry (f32's own
/// rounding adds 6e-8 of that: the bound has 1 % to spare). On these states every case has
/// non-zero low parts (the f64 sum drops them) except the linear theory's on a uniform
/// Hermite mesh in the specialised loop, whose sums are exact. The specialised loop's baseline
/// copy gives the same bits. Low parts of the wrong length, or a scale that is not a power of
/// two, are errors naming what was wrong.
#[test]
fn compensated_scatter_keeps_the_f64_tangent_and_records_its_rounding() {
    let mut with_low_parts = 0;
    let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    for k in KERNELS {
        let info = k.info();
        let theory = theory_of(info.theory);
        for (basis, grading) in [
            (BasisKind::Hermite, 1.0),
            (BasisKind::BSpline { degree: 3 }, 0.4),
        ] {
            let p = problem(theory, info.fields == "3d", basis, grading);
            let (fixed, generic) = both(&p, info.name);
            for (which, d) in [("specialised", &fixed), ("generic", &generic)] {
                let q = state(d.ndof);
                let (mut r, mut f) = (vec![0.0; d.ndof], vec![0.0; d.nnz()]);
                d.assemble(&q, &mut r, Some(&mut f), 0.25).unwrap();
                let scale = d.low_part_scale();
                let compensated = |lo: &mut Vec<f32>| {
                    let (mut r2, mut hi) = (vec![0.0; d.ndof], vec![0.0; d.nnz()]);
                    let low = LowParts { values: lo, scale };
                    d.assemble_compensated(&q, &mut r2, Some(&mut hi), Some(low), 0.25)
                        .unwrap();
                    (r2, hi)
                };
                let mut lo32 = vec![0f32; d.nnz()];
                let (r2, hi) = compensated(&mut lo32);
                assert!(
                    same(&r, &r2) && same(&f, &hi),
                    "{} {basis:?} {which}: the compensated assembly changed the f64 values",
                    info.name
                );
                let lo: Vec<f64> = lo32.iter().map(|&x| f64::from(x) * scale).collect();
                let bound = 2.0 * f64::EPSILON * max_abs(&f);
                assert!(
                    max_abs(&lo) <= bound,
                    "{} {basis:?} {which}: low parts up to {:e}, bound {bound:e}",
                    info.name,
                    max_abs(&lo)
                );
                // The linear theory's element matrices on a uniform Hermite mesh are the
                // specialised loop's one table times the same section constants: equal in
                // every element, whose sums at the nodes are exact (no low parts). Every
                // other case is state- or length-dependent and has rounding to record.
                let exact_sums = info.theory == "linear"
                    && basis == BasisKind::Hermite
                    && which == "specialised";
                assert_eq!(
                    max_abs(&lo) == 0.0,
                    exact_sums,
                    "{} {basis:?} {which}: low parts up to {:e}",
                    info.name,
                    max_abs(&lo)
                );
                with_low_parts += usize::from(!exact_sums);
                // The baseline copy of the specialised loop (no AVX2) gives the same bits for
                // the low parts too (the same IEEE operations lane by lane).
                let old = force_baseline_simd(true);
                let mut lo2 = vec![0f32; d.nnz()];
                let (_, hi2) = compensated(&mut lo2);
                force_baseline_simd(old);
                assert!(
                    same(&hi, &hi2)
                        && lo32
                            .iter()
                            .zip(&lo2)
                            .all(|(a, b)| a.to_bits() == b.to_bits()),
                    "{} {basis:?} {which}: the baseline copy's compensated tangent differs",
                    info.name
                );
            }
        }
    }
    let linear = KERNELS
        .iter()
        .filter(|k| k.info().theory == "linear")
        .count();
    assert!(linear >= 2 && with_low_parts == 4 * KERNELS.len() - linear);
    let p = problem(Theory::Enhanced, true, BasisKind::Hermite, 1.0);
    let (fixed, _) = both(&p, "enhanced_3d_static");
    let q = state(fixed.ndof);
    let mut r = vec![0.0; fixed.ndof];
    let mut hi = vec![0.0; fixed.nnz()];
    let mut short = vec![0f32; fixed.nnz() - 1];
    let low = LowParts {
        values: &mut short,
        scale: fixed.low_part_scale(),
    };
    let msg = fixed
        .assemble_compensated(&q, &mut r, Some(&mut hi), Some(low), 1.0)
        .expect_err("short low parts")
        .to_string();
    assert!(
        msg.contains(&format!("{}", fixed.nnz())) && msg.contains(&format!("{}", fixed.nnz() - 1)),
        "{msg}"
    );
    let mut lo = vec![0f32; fixed.nnz()];
    for bad in [3.0, 0.0, -0.5, f64::NAN] {
        let low = LowParts {
            values: &mut lo,
            scale: bad,
        };
        let msg = fixed
            .assemble_compensated(&q, &mut r, Some(&mut hi), Some(low), 1.0)
            .expect_err("bad scale")
            .to_string();
        assert!(msg.contains("power of two"), "{msg}");
    }
}

#[test]
fn tables_are_shared_on_uniform_meshes() {
    use enbeam::basis::{gauss_legendre, Space};
    use enbeam::mesh::Mesh;
    let quad = gauss_legendre(4);
    // A uniform Hermite mesh has one element table (the lengths differ only in their last bits).
    let mesh = Mesh::graded(0.7, 1000, 1.0).unwrap();
    let t = BasisTables::new(&Space::new(BasisKind::Hermite, &mesh), &quad);
    assert_eq!(t.distinct(), 1);
    // Uniform cubic B-splines on an open knot vector: the functions of the first and last
    // p - 1 = 2 elements see the repeated end knots, the interior ones are translates, but
    // only tables equal to 1e-14 are shared (the knots' round-off grows along the beam): 5
    // on a short mesh, more on a long one.
    let short = Mesh::graded(0.7, 12, 1.0).unwrap();
    let t = BasisTables::new(&Space::new(BasisKind::BSpline { degree: 3 }, &short), &quad);
    assert_eq!(t.distinct(), 5);
    let t = BasisTables::new(&Space::new(BasisKind::BSpline { degree: 3 }, &mesh), &quad);
    assert!((5..=1000).contains(&t.distinct()), "{}", t.distinct());
    // A graded mesh: every element differs.
    let mesh = Mesh::graded(0.7, 50, 4.0).unwrap();
    let t = BasisTables::new(&Space::new(BasisKind::Hermite, &mesh), &quad);
    assert_eq!(t.distinct(), 50);
}

#[test]
fn error_paths_match_the_generic_loop() {
    for (theory, name) in [
        (Theory::Enhanced, "enhanced_3d_static"),
        (Theory::Rod, "rod_3d_static"),
    ] {
        let p = problem(theory, true, BasisKind::Hermite, 1.0);
        let (fixed, generic) = both(&p, name);
        // u' = -2 on the element of s in (0.5, 0.7): 1 + u' < 0 (zero-orientation theories)
        // or the tangent (-1, 0, 0) (the rod's chart is regular there: only the enhanced
        // theory refuses it); and a NaN state.
        let mut q = vec![0.0; fixed.ndof];
        for (b, x) in fixed.space.nodes.iter().enumerate() {
            q[2 * b * 4] = -2.0 * x;
            q[(2 * b + 1) * 4] = -2.0;
        }
        let mut r = vec![0.0; fixed.ndof];
        let e1 = fixed.assemble(&q, &mut r, None, 1.0);
        let e2 = generic.assemble(&q, &mut r, None, 1.0);
        match (&e1, &e2) {
            (
                Err(Error::Inadmissible { s: s1, what: w1 }),
                Err(Error::Inadmissible { s: s2, what: w2 }),
            ) => {
                assert_eq!(s1, s2);
                assert_eq!(w1, w2);
            }
            (Ok(()), Ok(())) => assert_eq!(theory, Theory::Rod),
            other => panic!("{name}: {other:?}"),
        }
        let mut q = vec![0.0; fixed.ndof];
        q[9] = f64::NAN;
        let e1 = fixed.assemble(&q, &mut r, None, 1.0).unwrap_err();
        let e2 = generic.assemble(&q, &mut r, None, 1.0).unwrap_err();
        assert_eq!(e1.to_string(), e2.to_string(), "{name}");
        // Finite, admissible jets whose stresses overflow (enhanced): a slope of v of 1e200
        // at node 3 makes v'' ~ 1e200 on elements 2 and 3, whose squares are infinite. The specialised
        // loop probes an element's points together after its point loop (and looks the
        // point up then); the error must still name the generic loop's point.
        let mut q = vec![0.0; fixed.ndof];
        q[(2 * 3 + 1) * 4 + 1] = 1e200;
        for vals in [None, Some(vec![0.0; fixed.nnz()])] {
            let (mut v1, mut v2) = (vals.clone(), vals);
            let e1 = fixed.assemble(&q, &mut r, v1.as_deref_mut(), 1.0);
            let e2 = generic.assemble(&q, &mut r, v2.as_deref_mut(), 1.0);
            match (&e1, &e2) {
                (
                    Err(Error::Inadmissible { s: s1, what: w1 }),
                    Err(Error::Inadmissible { s: s2, what: w2 }),
                ) => {
                    assert_eq!(s1, s2, "{name}");
                    assert_eq!(w1, w2, "{name}");
                    // (The rod's chart refuses the huge slope v' first.)
                    if theory == Theory::Enhanced {
                        assert_eq!(w1, "non-finite stress", "{name}");
                    }
                }
                other => panic!("{name}: {other:?}"),
            }
        }
    }
}

#[test]
fn specialised_inertia_loop_equals_the_generic_loop() {
    use enbeam::assembly::InertiaCoeffs;
    use enbeam::{Analysis, Initial};
    let mut checked = 0;
    for k in KERNELS.iter().filter(|k| k.info().dynamic) {
        let info = k.info();
        let theory = theory_of(info.theory);
        for (basis, rotary) in [
            (BasisKind::Hermite, true),
            (BasisKind::Hermite, false),
            (BasisKind::BSpline { degree: 3 }, true),
        ] {
            let p = problem(theory, info.fields == "3d", basis, 1.0)
                .rotary_inertia(rotary)
                .analysis(Analysis::Dynamic {
                    dt: 1e-3,
                    t_end: 1e-2,
                    rho_inf: 0.9,
                    initial: Initial::Rest,
                    tolerance: 1e-10,
                });
            let (fixed, generic) = both(&p, info.name);
            assert!(fixed.uses_fixed_inertia_loop(), "{}", info.name);
            assert!(!generic.uses_fixed_inertia_loop());
            let n = fixed.ndof;
            let (qd, qv, qa) = (
                state(n),
                state(n + 3)[3..].to_vec(),
                state(n + 7)[7..].to_vec(),
            );
            let co = InertiaCoeffs {
                cm: 3.0,
                cg: 0.7,
                ck: 0.3,
            };
            // Both add into their outputs: start from the same non-zero values.
            let mut r1 = vec![1.0; n];
            let mut r2 = vec![1.0; n];
            let mut k1 = vec![1.0; fixed.nnz()];
            let mut k2 = vec![1.0; fixed.nnz()];
            fixed
                .assemble_inertia(&qd, &qv, &qa, &mut r1, Some(&mut k1), co)
                .unwrap();
            generic
                .assemble_inertia(&qd, &qv, &qa, &mut r2, Some(&mut k2), co)
                .unwrap();
            // Same sums, fused and ordered alike up to the skipped zeros: round-off of the
            // largest entry (1e-13 with a wide margin, as for the stresses).
            for (a, b, what) in [(&r1, &r2, "residual"), (&k1, &k2, "matrix")] {
                let d = a
                    .iter()
                    .zip(b)
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(
                    d <= 1e-13 * max_abs(b),
                    "{} {basis:?} rotary {rotary}: {what} differs by {d:e} of {:e}",
                    info.name,
                    max_abs(b)
                );
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 3 * 9);
}

/// The AVX2 copy of the element loops (used when the CPU has AVX2) and the baseline copy give
/// the same bits: no FMA is enabled and no sum is reassociated (numerics/element_loop.rs,
/// `assemble_avx2`). On a CPU without AVX2 both runs take the baseline copy and the test
/// holds trivially.
#[test]
fn avx2_and_baseline_copies_agree_bit_for_bit() {
    let mut checked = 0;
    for k in KERNELS {
        let info = k.info();
        let theory = theory_of(info.theory);
        let p = problem(theory, info.fields == "3d", BasisKind::Hermite, 3.0);
        let d = Discretization::new(&p, *k).expect("discretise");
        let q = state(d.ndof);
        let run = |baseline: bool| {
            let old = force_baseline_simd(baseline);
            let mut r = vec![0.0; d.ndof];
            let mut vals = vec![0.0; d.nnz()];
            let out = if info.dynamic {
                let qv: Vec<f64> = q.iter().map(|x| 0.7 * x).collect();
                let qa: Vec<f64> = q.iter().map(|x| -1.3 * x).collect();
                d.assemble_inertia(
                    &q,
                    &qv,
                    &qa,
                    &mut r,
                    Some(&mut vals),
                    enbeam::assembly::InertiaCoeffs {
                        cm: 2.0,
                        cg: 0.5,
                        ck: 1.0,
                    },
                )
            } else {
                d.assemble(&q, &mut r, Some(&mut vals), 1.0)
            };
            force_baseline_simd(old);
            out.expect("assemble");
            (r, vals)
        };
        let (a, b) = (run(false), run(true));
        assert!(
            a.0.iter()
                .zip(&b.0)
                .all(|(x, y)| x.to_bits() == y.to_bits())
                && a.1
                    .iter()
                    .zip(&b.1)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
            "{}: the AVX2 and baseline copies differ",
            info.name
        );
        checked += 1;
    }
    assert_eq!(checked, KERNELS.len());
}
