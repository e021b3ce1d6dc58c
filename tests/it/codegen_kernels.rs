//! Every emitted kernel against the CAS's own evaluation of the same expressions, its
//! derivatives against central differences, and the naive/enhanced difference (14).
//!
//! Tolerance 1e-13 relative: the kernel evaluates the same expressions with reassociated
//! sums and products (CSE, factored common factors, `1/p` powers by multiplication), while
//! `eval_f64` walks the canonical tree (`powi`, one division per negative power). Each
//! operation rounds to 0.5 ulp (1.1e-16); the kernels are at most a few dozen operations
//! deep, so the two orders differ by a few ulps times the condition number of the sums.
//! The states below keep `|jets| <= 0.3`, `p in [0.7, 1.3]` and O(1) constants, where the
//! sums are well conditioned: a few ulps are ~1e-15, and 1e-13 leaves two orders of margin
//! without admitting any real error (a wrong coefficient or term is O(1e-2) or more).
//! Values below 1% of the largest value of their output array are compared against 1% of
//! it: such values come from cancellation (terms of the size of the others summing to nearly
//! zero, e.g. 1e-18 in the exact inertia), where neither order has relative precision.

use enbeam::generated::KERNELS;
use enbeam::kernel::{PointKernel, SectionConstants};
use enbeam_codegen::beam::{Fields, Theory};
use enbeam_codegen::source::{derive, jet_symbol, KernelSource, Variant};
use enbeam_derive::cas::eval::{eval_f64, SplitMix64};
use enbeam_derive::cas::{Expr, Symbol};
use std::collections::HashMap;

const STATES: usize = 25;

fn variant_of(k: &dyn PointKernel) -> Variant {
    let i = k.info();
    Variant {
        theory: Theory::from_name(i.theory).expect("theory"),
        fields: Fields::from_name(i.fields).expect("fields"),
        dynamic: i.dynamic,
    }
}

fn section(rng: &mut SplitMix64) -> SectionConstants {
    let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
    SectionConstants {
        e: u(1.0, 3.0),
        g: u(0.5, 1.5),
        a: u(0.5, 1.5),
        iy: u(0.05, 0.2),
        iz: u(0.05, 0.2),
        rho: u(0.5, 1.5),
    }
}

fn jets(rng: &mut SplitMix64, n: usize) -> Vec<f64> {
    (0..n).map(|_| 0.6 * rng.next_f64() - 0.3).collect()
}

fn env_for(c: &SectionConstants, bind: &[(Symbol, f64)]) -> impl Fn(Symbol) -> Option<f64> {
    let mut m: HashMap<Symbol, f64> = HashMap::new();
    for (s, v) in [
        ("E", c.e),
        ("G", c.g),
        ("A", c.a),
        ("Iy", c.iy),
        ("Iz", c.iz),
        ("rho", c.rho),
    ] {
        m.insert(Symbol::new(s), v);
    }
    for (s, v) in bind {
        m.insert(*s, *v);
    }
    move |s| m.get(&s).copied()
}

fn stress_binding(names: &[&str], q: &[f64]) -> Vec<(Symbol, f64)> {
    names
        .iter()
        .zip(q)
        .map(|(n, v)| (jet_symbol(n), if *n == "u1" { 1.0 + v } else { *v }))
        .collect()
}

fn inertia_binding(names: &[&str], qd: &[f64], qv: &[f64], qa: &[f64]) -> Vec<(Symbol, f64)> {
    let mut b = stress_binding(names, qd);
    for (k, n) in names.iter().enumerate() {
        b.push((Symbol::new(&format!("{n}_t")), qv[k]));
        b.push((Symbol::new(&format!("{n}_tt")), qa[k]));
    }
    b
}

fn eval_all(exprs: &[Expr], env: &dyn Fn(Symbol) -> Option<f64>) -> Vec<f64> {
    exprs
        .iter()
        .map(|e| eval_f64(*e, env).expect("CAS eval"))
        .collect()
}

fn assert_close(what: &str, got: &[f64], want: &[f64], rel: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let scale = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let tol = rel * w.abs().max(1e-2 * scale).max(1e-300);
        assert!(
            (g - w).abs() <= tol,
            "{what}[{i}]: kernel {g:e}, CAS {w:e}, |diff| {:e} > {tol:e}",
            (g - w).abs()
        );
    }
}

#[test]
fn kernels_agree_with_cas_eval() {
    let mut rng = SplitMix64(0x5eed_0001);
    for k in KERNELS {
        let info = k.info();
        let v = variant_of(*k);
        let d = derive(v.theory, v.fields).expect("derive");
        let src = KernelSource::new(v, &d).expect("source");
        assert_eq!(
            src.tangent.pattern, info.tangent_pattern,
            "{}: tangent pattern",
            info.name
        );
        assert_eq!(
            src.source_hash, info.source_hash,
            "{}: source hash",
            info.name
        );
        for _ in 0..STATES {
            let c = section(&mut rng);
            let q = jets(&mut rng, info.jets.len());
            let env = env_for(&c, &stress_binding(info.jets, &q));
            let want_n = eval_all(&src.stress, &env);
            let want_t = eval_all(&src.tangent.exprs, &env);
            let mut n = vec![0.0; info.jets.len()];
            k.stress(&q, &c, &mut n);
            assert_close(&format!("{} stress", info.name), &n, &want_n, 1e-13);
            let mut n2 = vec![0.0; info.jets.len()];
            let mut t = vec![0.0; info.tangent_pattern.len()];
            k.stress_tangent(&q, &c, &mut n2, &mut t);
            assert_close(
                &format!("{} stress_tangent n", info.name),
                &n2,
                &want_n,
                1e-13,
            );
            assert_close(&format!("{} tangent", info.name), &t, &want_t, 1e-13);
            if info.dynamic {
                let ni = info.inertia_jets.len();
                let (qd, qv, qa) = (jets(&mut rng, ni), jets(&mut rng, ni), jets(&mut rng, ni));
                let env = env_for(&c, &inertia_binding(info.inertia_jets, &qd, &qv, &qa));
                let mut f = vec![0.0; ni];
                let mut m = vec![0.0; info.mass_pattern.len()];
                let mut g = vec![0.0; info.gyro_pattern.len()];
                let mut s = vec![0.0; info.inertia_stiffness_pattern.len()];
                k.inertia(&qd, &qv, &qa, &c, &mut f, &mut m, &mut g, &mut s);
                assert_close(
                    &format!("{} f", info.name),
                    &f,
                    &eval_all(&src.inertia, &env),
                    1e-13,
                );
                assert_close(
                    &format!("{} mass", info.name),
                    &m,
                    &eval_all(&src.mass.exprs, &env),
                    1e-13,
                );
                assert_close(
                    &format!("{} gyro", info.name),
                    &g,
                    &eval_all(&src.gyro.exprs, &env),
                    1e-13,
                );
                assert_close(
                    &format!("{} stiffness", info.name),
                    &s,
                    &eval_all(&src.stiffness.exprs, &env),
                    1e-13,
                );
            }
        }
    }
}

/// Central differences of `f` (n inputs -> m outputs) against a sparse Jacobian.
fn check_fd(
    what: &str,
    x: &[f64],
    m: usize,
    pattern: &[(u8, u8)],
    jac: &[f64],
    f: &dyn Fn(&[f64]) -> Vec<f64>,
) {
    let mut dense = vec![vec![0.0; x.len()]; m];
    for (i, &(j, k)) in pattern.iter().enumerate() {
        dense[j as usize][k as usize] = jac[i];
    }
    let scale = jac.iter().fold(1.0f64, |a, b| a.max(b.abs()));
    for k in 0..x.len() {
        let h = 1e-6 * (1.0 + x[k].abs());
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[k] += h;
        xm[k] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        for j in 0..m {
            let fd = (fp[j] - fm[j]) / (2.0 * h);
            let d = dense[j][k];
            assert!(
                (fd - d).abs() <= 1e-6 * scale,
                "{what}: d[{j}]/d[{k}] kernel {d:e}, central difference {fd:e}"
            );
        }
    }
}

#[test]
fn derivatives_match_central_differences() {
    let mut rng = SplitMix64(0x5eed_0002);
    for k in KERNELS {
        let info = k.info();
        let nj = info.jets.len();
        for _ in 0..5 {
            let c = section(&mut rng);
            let q = jets(&mut rng, nj);
            let mut n = vec![0.0; nj];
            let mut t = vec![0.0; info.tangent_pattern.len()];
            k.stress_tangent(&q, &c, &mut n, &mut t);
            let stress = |x: &[f64]| {
                let mut n = vec![0.0; nj];
                k.stress(x, &c, &mut n);
                n
            };
            check_fd(info.name, &q, nj, info.tangent_pattern, &t, &stress);
            if info.dynamic {
                let ni = info.inertia_jets.len();
                let (qd, qv, qa) = (jets(&mut rng, ni), jets(&mut rng, ni), jets(&mut rng, ni));
                let run = |qd: &[f64], qv: &[f64], qa: &[f64]| {
                    let mut f = vec![0.0; ni];
                    let mut m = vec![0.0; info.mass_pattern.len()];
                    let mut g = vec![0.0; info.gyro_pattern.len()];
                    let mut s = vec![0.0; info.inertia_stiffness_pattern.len()];
                    k.inertia(qd, qv, qa, &c, &mut f, &mut m, &mut g, &mut s);
                    (f, m, g, s)
                };
                let (_, m, g, s) = run(&qd, &qv, &qa);
                check_fd(
                    &format!("{} mass", info.name),
                    &qa,
                    ni,
                    info.mass_pattern,
                    &m,
                    &|x| run(&qd, &qv, x).0,
                );
                check_fd(
                    &format!("{} gyro", info.name),
                    &qv,
                    ni,
                    info.gyro_pattern,
                    &g,
                    &|x| run(&qd, x, &qa).0,
                );
                check_fd(
                    &format!("{} stiffness", info.name),
                    &qd,
                    ni,
                    info.inertia_stiffness_pattern,
                    &s,
                    &|x| run(x, &qv, &qa).0,
                );
            }
        }
    }
}

fn kernel(name: &str) -> &'static dyn PointKernel {
    *KERNELS
        .iter()
        .find(|k| k.info().name == name || k.info().aliases.contains(&name))
        .unwrap_or_else(|| panic!("no kernel {name}"))
}

#[test]
fn naive_and_enhanced_differ_exactly_in_terms_14() {
    // Symbolically: the same expressions except N_v1 and N_w1 (jets 2 and 4).
    let en = derive(Theory::Enhanced, Fields::Spatial).expect("enhanced");
    let na = derive(Theory::Naive, Fields::Spatial).expect("naive");
    for j in 0..8 {
        assert_eq!(en.stress[j] == na.stress[j], j != 2 && j != 4, "N_{j}");
    }
    // Numerically: the kernels differ by the starred terms of (13) and nothing else.
    let (ke, kn) = (kernel("enhanced_3d_static"), kernel("naive_3d_static"));
    let mut rng = SplitMix64(0x5eed_0003);
    for _ in 0..STATES {
        let c = section(&mut rng);
        let q = jets(&mut rng, 8);
        let (mut a, mut b) = (vec![0.0; 8], vec![0.0; 8]);
        ke.stress(&q, &c, &mut a);
        kn.stress(&q, &c, &mut b);
        let (p, w2, v2, g1) = (1.0 + q[0], q[5], q[3], q[7]);
        let star_v1 = -(c.e - c.g) * c.iy * g1 * w2 / (p * p);
        let star_w1 = (c.e - c.g) * c.iz * g1 * v2 / (p * p);
        for j in 0..8 {
            let want = match j {
                2 => star_v1,
                4 => star_w1,
                _ => 0.0,
            };
            let diff = a[j] - b[j];
            let tol = 1e-13 * a[j].abs().max(b[j].abs()).max(1e-300);
            if j == 2 || j == 4 {
                assert!(
                    (diff - want).abs() <= 1e-12 * want.abs().max(a[j].abs()),
                    "N_{j}: {diff:e} vs {want:e}"
                );
            } else {
                assert!(diff.abs() <= tol, "N_{j} differs: {diff:e}");
            }
        }
    }
}

#[test]
fn enhanced_3d_static_targets() {
    let i = kernel("enhanced_3d_static").info();
    assert_eq!(i.ops_after.transcendental, 0);
    assert_eq!(i.ops_after.sqrts, 0);
    assert_eq!(
        i.tangent_pattern.len(),
        21,
        "structural non-zeros of the tangent"
    );
    let ops = i.ops_after.adds + i.ops_after.muls + i.ops_after.divs;
    assert!(ops < i.ops_before.adds + i.ops_before.muls + i.ops_before.divs);
    // The speed issue's goal for the point call (`stress_tangent_block`, the section block
    // computed once per section): at most 62 operations (hand-written closed form: 56).
    assert!(ops <= 62, "enhanced 3d static stress+tangent: {ops} ops");
    // The aliases resolve.
    assert_eq!(
        kernel("naive_planar_static").info().name,
        "enhanced_planar_static"
    );
}

/// The per-section block form is the same computation: `stress` / `stress_tangent` are
/// `*_block(q, &section_block(c), ..)`, so the outputs agree bit for bit (no tolerance:
/// the same instructions in the same order), for a static kernel and for a dynamic one that
/// re-exports its static sibling's functions; the block has `N_SECTION` slots.
#[test]
fn section_block_form_is_the_point_call() {
    use enbeam::generated::kernels::{enhanced_3d_dynamic as ed, enhanced_3d_static as es};
    use enbeam::generated::kernels::{naive_3d_static as ns, rod_planar_static as rp};
    let mut rng = SplitMix64(5);
    for _ in 0..STATES {
        let c = section(&mut rng);
        let q8: [f64; 8] = jets(&mut rng, 8).try_into().expect("8 jets");
        let q4: [f64; 4] = jets(&mut rng, 4).try_into().expect("4 jets");
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
        macro_rules! same {
            ($m:ident, $q:expr) => {{
                let b: [f64; $m::N_SECTION] = $m::section_block(&c);
                let (mut n1, mut n2, mut n3) =
                    ([0.0; $m::N_JETS], [0.0; $m::N_JETS], [0.0; $m::N_JETS]);
                let (mut t1, mut t2) = (
                    [0.0; $m::TANGENT_PATTERN.len()],
                    [0.0; $m::TANGENT_PATTERN.len()],
                );
                $m::stress(&$q, &c, &mut n1);
                $m::stress_block(&$q, &b, &mut n2);
                assert_eq!(bits(&n1), bits(&n2), "{} stress", $m::INFO.name);
                $m::stress_tangent(&$q, &c, &mut n1, &mut t1);
                $m::stress_tangent_block(&$q, &b, &mut n3, &mut t2);
                assert_eq!(bits(&n1), bits(&n3), "{} stress_tangent n", $m::INFO.name);
                assert_eq!(bits(&t1), bits(&t2), "{} stress_tangent t", $m::INFO.name);
                bits(&t2)
            }};
        }
        let a = same!(es, q8);
        let d = same!(ed, q8);
        assert_eq!(a, d, "the dynamic variant re-exports the static one");
        same!(ns, q8);
        same!(rp, q4);
    }
}

/// `p^k - 1` (`p = 1 + u1`) lowered in `u1`: at `u1 = 1e-12`, where `p = u1 + 1.0`
/// rounded leaves ~4 digits of `p^2 - 1`, the program keeps full precision. The reference
/// values are the closed forms in `u1` (`p^2 - 1 = u1 (2 + u1)`, `p^3 - 1 = u1 (3 + 3 u1 +
/// u1^2)`, `p^-2 - 1 = -u1 (2 + u1) / p^2`), each a few roundings from exact: the bound 8
/// eps relative allows those and the program's own few roundings, and is ~10^8 below the
/// cancelling form's error. (The one unit test `enbeam-codegen` had, in `lower.rs`: here,
/// `cargo test --workspace` need not compile that crate a second time in test mode.)
#[test]
fn one_plus_powers_minus_one_do_not_cancel() {
    use enbeam_codegen::lower::{Binding, Builder, Input};
    let p = Symbol::positive("p");
    let a = Symbol::new("A");
    let v = Symbol::new("v");
    let (pe, ae, ve) = (p.expr(), a.expr(), v.expr());
    let exprs = [
        pe.powi(2) - 1,
        pe.powi(3) - 1,
        pe.powi(-2) - 1,
        ae * pe.powi(2) - ae + ve,
    ];
    let mut b = Builder::new(&[
        (p, Binding::OnePlus(Input::Q(0))),
        (a, Binding::Input(Input::Section("a"))),
        (v, Binding::Input(Input::Q(1))),
    ]);
    b.output("n", &exprs).expect("lowers");
    let prog = b.finish();
    let u1 = 1e-12;
    let (av, vv) = (0.75, 3e-13);
    let got = &prog.eval(&|i| match i {
        Input::Q(0) => u1,
        Input::Q(_) => vv,
        _ => av,
    })[0];
    let pf = 1.0 + u1;
    let want = [
        u1 * (2.0 + u1),
        u1 * (3.0 + 3.0 * u1 + u1 * u1),
        -u1 * (2.0 + u1) / (pf * pf),
        av * u1 * (2.0 + u1) + vv,
    ];
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= 8.0 * f64::EPSILON * w.abs(),
            "{g:e} vs {w:e}"
        );
    }
    // The cancelling form is far off at this state: the test can tell them apart.
    assert!(((pf * pf - 1.0) - want[0]).abs() > 1e-6 * want[0].abs());
}
