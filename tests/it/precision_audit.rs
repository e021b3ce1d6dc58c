//! Precision audit: every generated kernel (and the dead-moment load kernels of
//! `generated/loads.rs`) in `f64` against the same CAS expressions evaluated in ~115-digit
//! binary floating point (`dashu-float`, 384 bits), through
//! [`enbeam_derive::cas::eval::eval_many`].
//!
//! The measure, for one output array `x` (stress, tangent, inertia f, mass, gyro, inertia
//! stiffness, load force, load stiffness) at one state, is
//!
//! `err = max_i |f64_i - exact_i| / max(|exact_i|, 1e-3 * ||exact||_inf)`,
//!
//! i.e. relative to the entry itself, except where the entry is itself near zero (below
//! 1e-3 of the largest entry of its output array), where it is relative to 1e-3 of the
//! output's norm: such entries come from cancellation of terms of the size of the others,
//! and no evaluation order gives them relative precision. Per output and state set the
//! audit reports the maximum and the median of `err` over the states.
//!
//! The exact value is that of the real input: `p = 1 + u1` is formed exactly in high
//! precision, while the kernel forms it in `f64` (`p = u1 + 1.0`). That rounding cost
//! digits wherever `p^k - 1` cancelled (the rod at tiny states) until codegen lowered those
//! differences in `u1` (see the `tiny` bound below).
//!
//! State sets (jets uniform in the ranges, each variant and set its own seed, so the first
//! states of a longer run are those of a shorter one and a bound measured at 10^4 states
//! holds at 300):
//! - `moderate`: `|jets| <= 0.3` (so `p in [0.7, 1.3]`), O(1) section constants, as
//!   `tests/it/codegen_kernels.rs`;
//! - `steel`: the same jets with E 2.1e11, G 8.1e10, A 3e-4, Iy, Iz ~ 8e-9, rho 7850 (EA and
//!   EI 7 orders apart);
//! - `wide` (rod, exact and the dead moment): `|v1|, |w1| <= 1`, `|g0| <= pi`, the others as
//!   `moderate`;
//! - `tiny`: `|jets| <= 1e-8`, O(1) constants: the linear limit.
//!
//! `ENBEAM_AUDIT_STATES=N` sets the number of states per variant and set (default 100, i.e.
//! 300-400 per variant, ~20 s in release); the report in docs/RELIABILITY.md is
//! `ENBEAM_AUDIT_STATES=10000 cargo test --release --test it precision_audit:: -- --nocapture`.
//! Each test prints its table (markdown) with `--nocapture`.

use dashu_float::round::mode::HalfEven;
use dashu_float::FBig;
use dashu_int::IBig;
use enbeam::generated::loads::{dead_moment_3d, dead_moment_planar};
use enbeam::generated::KERNELS;
use enbeam::kernel::{PointKernel, SectionConstants};
use enbeam_codegen::beam::{Fields, Theory};
use enbeam_codegen::source::{derive, jet_symbol, KernelSource, Variant};
use enbeam_derive::cas::eval::{eval_f64, eval_many, EvalScalar, SplitMix64};
use enbeam_derive::cas::{CasError, Expr, Func, Rational, Symbol};
use std::collections::HashMap;

/// Binary digits of the reference: 384 bits ~ 115 decimal digits.
const PREC: usize = 384;
/// The target relative error.
const TARGET: f64 = 1e-12;

type F = FBig<HalfEven, 2>;

/// A 384-bit float for [`eval_many`].
#[derive(Clone, Debug)]
struct Big(F);

fn big_f64(x: f64) -> Big {
    Big(F::try_from(x).expect("finite").with_precision(PREC).value())
}

fn big_int(n: i128) -> F {
    F::from(IBig::from(n)).with_precision(PREC).value()
}

impl EvalScalar for Big {
    fn from_rational(r: Rational) -> Big {
        if r.denom() == 1 {
            Big(big_int(r.numer()))
        } else {
            Big(big_int(r.numer()) / big_int(r.denom()))
        }
    }
    fn add(&self, o: &Big) -> Big {
        Big(&self.0 + &o.0)
    }
    fn mul(&self, o: &Big) -> Big {
        Big(&self.0 * &o.0)
    }
    fn pow(&self, k: Rational) -> Result<Big, CasError> {
        let d = k.denom();
        let base = match d {
            1 => self.0.clone(),
            2 => self.0.sqrt(),
            _ => self
                .0
                .nth_root(usize::try_from(d).map_err(|_| CasError::NotExact)?),
        };
        let n = k.numer();
        Ok(Big(match n {
            1 => base,
            -1 => big_int(1) / base,
            _ if n > 0 => base.powi(IBig::from(n)),
            _ => big_int(1) / base.powi(IBig::from(-n)),
        }))
    }
    fn func(f: Func, a: &[Big]) -> Result<Big, CasError> {
        Ok(Big(match f {
            Func::Sin => a[0].0.sin(),
            Func::Cos => a[0].0.cos(),
            Func::Atan => a[0].0.atan(),
            Func::Atan2 => a[0].0.atan2(&a[1].0),
            Func::Exp => a[0].0.exp(),
            Func::Ln => a[0].0.ln(),
            Func::Abs => {
                if a[0].0 < F::ZERO {
                    -a[0].0.clone()
                } else {
                    a[0].0.clone()
                }
            }
            Func::Sign | Func::Ds(_) => return Err(CasError::NotExact),
        }))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Set {
    Moderate,
    Steel,
    Wide,
    Tiny,
}

impl Set {
    fn name(self) -> &'static str {
        match self {
            Set::Moderate => "moderate",
            Set::Steel => "steel",
            Set::Wide => "wide",
            Set::Tiny => "tiny",
        }
    }
}

fn states() -> usize {
    std::env::var("ENBEAM_AUDIT_STATES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100)
}

fn uniform(rng: &mut SplitMix64, h: f64) -> f64 {
    h * (2.0 * rng.next_f64() - 1.0)
}

fn section(rng: &mut SplitMix64, set: Set) -> SectionConstants {
    let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
    if set == Set::Steel {
        SectionConstants {
            e: 2.1e11 * u(0.9, 1.1),
            g: 8.1e10 * u(0.9, 1.1),
            a: 3e-4 * u(0.9, 1.1),
            iy: 8e-9 * u(0.5, 1.5),
            iz: 8e-9 * u(0.5, 1.5),
            rho: 7850.0 * u(0.9, 1.1),
        }
    } else {
        SectionConstants {
            e: u(1.0, 3.0),
            g: u(0.5, 1.5),
            a: u(0.5, 1.5),
            iy: u(0.05, 0.2),
            iz: u(0.05, 0.2),
            rho: u(0.5, 1.5),
        }
    }
}

/// Jet values for `names` in the set's ranges.
fn jets(rng: &mut SplitMix64, names: &[&str], set: Set) -> Vec<f64> {
    names
        .iter()
        .map(|n| match set {
            Set::Tiny => uniform(rng, 1e-8),
            Set::Wide if matches!(*n, "v1" | "w1") => uniform(rng, 1.0),
            Set::Wide if *n == "g0" => uniform(rng, std::f64::consts::PI),
            _ => uniform(rng, 0.3),
        })
        .collect()
}

/// The exact input of jet `n`: `p = 1 + u1` formed in high precision.
fn exact_jet(n: &str, v: f64) -> Big {
    if n == "u1" {
        Big(&big_f64(v).0 + &big_int(1))
    } else {
        big_f64(v)
    }
}

fn constants_env(c: &SectionConstants) -> HashMap<Symbol, Big> {
    let mut m = HashMap::new();
    for (s, v) in [
        ("E", c.e),
        ("G", c.g),
        ("A", c.a),
        ("Iy", c.iy),
        ("Iz", c.iz),
        ("rho", c.rho),
    ] {
        m.insert(Symbol::new(s), big_f64(v));
    }
    m
}

fn bind_jets(m: &mut HashMap<Symbol, Big>, names: &[&str], q: &[f64], suffix: &str) {
    for (n, v) in names.iter().zip(q) {
        let s = if suffix.is_empty() {
            jet_symbol(n)
        } else {
            Symbol::new(&format!("{n}{suffix}"))
        };
        let x = if suffix.is_empty() {
            exact_jet(n, *v)
        } else {
            big_f64(*v)
        };
        m.insert(s, x);
    }
}

/// Evaluate all `exprs` exactly and convert to `f64` differences on the fly.
fn exact(exprs: &[Expr], m: &HashMap<Symbol, Big>) -> Vec<Big> {
    eval_many(exprs, &|s| m.get(&s).cloned()).expect("exact eval")
}

/// The audit measure of one output array at one state (see the module doc), with the
/// index of the worst entry.
fn measure(got: &[f64], want: &[Big]) -> (f64, usize) {
    assert_eq!(got.len(), want.len());
    if got.is_empty() {
        return (0.0, 0);
    }
    let w: Vec<f64> = want.iter().map(|x| x.0.to_f64().value()).collect();
    let norm = w.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (mut worst, mut at) = (0.0f64, 0);
    for (i, ((g, wb), wf)) in got.iter().zip(want).zip(&w).enumerate() {
        if !g.is_finite() {
            return (f64::INFINITY, i);
        }
        let diff = (&big_f64(*g).0 - &wb.0).to_f64().value().abs();
        let den = wf.abs().max(1e-3 * norm);
        let e = if diff == 0.0 {
            0.0
        } else if den == 0.0 {
            f64::INFINITY
        } else {
            diff / den
        };
        if e > worst {
            (worst, at) = (e, i);
        }
    }
    (worst, at)
}

/// Errors of one output over the states, with the worst state.
#[derive(Default)]
struct Stat {
    errs: Vec<f64>,
    worst: f64,
    worst_state: String,
}

impl Stat {
    fn push(&mut self, (e, at): (f64, usize), state: impl FnOnce() -> String) {
        if e > self.worst || self.errs.is_empty() {
            self.worst = e;
            self.worst_state = format!("entry {at} at {}", state());
        }
        self.errs.push(e);
    }
    fn median(&self) -> f64 {
        let mut v = self.errs.clone();
        v.sort_by(|a, b| a.total_cmp(b));
        if v.is_empty() {
            0.0
        } else {
            v[v.len() / 2]
        }
    }
}

/// One row of the report: `(kernel, set, output) -> Stat`.
type Rows = Vec<(String, Set, &'static str, Stat)>;

fn variant_of(k: &dyn PointKernel) -> Variant {
    let i = k.info();
    Variant {
        theory: Theory::from_name(i.theory).expect("theory"),
        fields: Fields::from_name(i.fields).expect("fields"),
        dynamic: i.dynamic,
    }
}

fn sets_for(theory: &str) -> Vec<Set> {
    let mut s = vec![Set::Moderate, Set::Steel, Set::Tiny];
    if matches!(theory, "rod" | "exact") {
        s.insert(2, Set::Wide);
    }
    s
}

fn seed(name: &str, set: Set) -> u64 {
    name.bytes()
        .chain(set.name().bytes())
        .fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
        })
}

fn fmt_state(q: &[f64], names: &[&str]) -> String {
    names
        .iter()
        .zip(q)
        .map(|(n, v)| format!("{n}={v:.3e}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn audit_kernel(k: &dyn PointKernel, rows: &mut Rows) {
    let info = k.info();
    let v = variant_of(k);
    let d = derive(v.theory, v.fields).expect("derive");
    let src = KernelSource::new(v, &d).expect("source");
    assert_eq!(src.source_hash, info.source_hash, "{}: stale", info.name);
    let n_states = states();
    for set in sets_for(info.theory) {
        let mut rng = SplitMix64(seed(info.name, set));
        let outputs: &[&str] = if info.dynamic {
            &["stress", "tangent", "f", "mass", "gyro", "stiffness"]
        } else {
            &["stress", "tangent"]
        };
        let mut stats: Vec<Stat> = outputs.iter().map(|_| Stat::default()).collect();
        let mut stress_roots = src.stress.clone();
        stress_roots.extend(&src.tangent.exprs);
        let mut inertia_roots = src.inertia.clone();
        for o in [&src.mass, &src.gyro, &src.stiffness] {
            inertia_roots.extend(&o.exprs);
        }
        let nj = info.jets.len();
        for _ in 0..n_states {
            let c = section(&mut rng, set);
            let q = jets(&mut rng, info.jets, set);
            let mut env = constants_env(&c);
            bind_jets(&mut env, info.jets, &q, "");
            let want = exact(&stress_roots, &env);
            let mut n = vec![0.0; nj];
            let mut t = vec![0.0; info.tangent_pattern.len()];
            k.stress_tangent(&q, &c, &mut n, &mut t);
            let mut n1 = vec![0.0; nj];
            k.stress(&q, &c, &mut n1);
            let st = || format!("{} {c:?}", fmt_state(&q, info.jets));
            let (e_n, e_n1) = (measure(&n, &want[..nj]), measure(&n1, &want[..nj]));
            stats[0].push(if e_n1.0 > e_n.0 { e_n1 } else { e_n }, st);
            stats[1].push(measure(&t, &want[nj..]), st);
            if info.dynamic {
                let ij = info.inertia_jets;
                let ni = ij.len();
                let (qd, qv, qa) = (
                    jets(&mut rng, ij, set),
                    jets(&mut rng, ij, set),
                    jets(&mut rng, ij, set),
                );
                let mut env = constants_env(&c);
                bind_jets(&mut env, ij, &qd, "");
                bind_jets(&mut env, ij, &qv, "_t");
                bind_jets(&mut env, ij, &qa, "_tt");
                let want = exact(&inertia_roots, &env);
                let mut f = vec![0.0; ni];
                let mut m = vec![0.0; info.mass_pattern.len()];
                let mut g = vec![0.0; info.gyro_pattern.len()];
                let mut s = vec![0.0; info.inertia_stiffness_pattern.len()];
                k.inertia(&qd, &qv, &qa, &c, &mut f, &mut m, &mut g, &mut s);
                let st = || {
                    format!(
                        "qd: {}; qv: {}; qa: {}",
                        fmt_state(&qd, ij),
                        fmt_state(&qv, ij),
                        fmt_state(&qa, ij)
                    )
                };
                let mut at = 0;
                for (i, out) in [&f, &m, &g, &s].into_iter().enumerate() {
                    stats[2 + i].push(measure(out, &want[at..at + out.len()]), st);
                    at += out.len();
                }
            }
        }
        for (o, s) in outputs.iter().zip(stats) {
            rows.push((info.name.to_string(), set, o, s));
        }
    }
}

fn audit_loads(rows: &mut Rows) {
    for fields in [Fields::Spatial, Fields::Planar] {
        let lk = enbeam_codegen::loads::dead_moment(fields).expect("dead moment");
        let name = lk.name();
        let mut roots = lk.force.clone();
        roots.extend(&lk.stiffness.exprs);
        let nj = lk.jets.len();
        for set in [Set::Moderate, Set::Wide, Set::Tiny] {
            let mut rng = SplitMix64(seed(&name, set));
            let (mut sf, mut sk) = (Stat::default(), Stat::default());
            for _ in 0..states() {
                let q = jets(&mut rng, &lk.jets, set);
                let m: Vec<f64> = (0..3).map(|_| uniform(&mut rng, 1.0)).collect();
                let mut env: HashMap<Symbol, Big> = HashMap::new();
                bind_jets(&mut env, &lk.jets, &q, "");
                for (s, v) in ["Mx", "My", "Mz"].iter().zip(&m) {
                    env.insert(Symbol::new(s), big_f64(*v));
                }
                let want = exact(&roots, &env);
                let mm = [m[0], m[1], m[2]];
                let (f, kk): (Vec<f64>, Vec<f64>) = if nj == 4 {
                    let (mut f, mut k) = ([0.0; 4], [0.0; 16]);
                    dead_moment_3d(&[q[0], q[1], q[2], q[3]], &mm, &mut f, &mut k);
                    (f.to_vec(), k.to_vec())
                } else {
                    let (mut f, mut k) = ([0.0; 2], [0.0; 4]);
                    dead_moment_planar(&[q[0], q[1]], &mm, &mut f, &mut k);
                    (f.to_vec(), k.to_vec())
                };
                assert_eq!(kk.len(), lk.stiffness.exprs.len(), "{name}: pattern");
                let st = || format!("{} M={m:.3?}", fmt_state(&q, &lk.jets));
                sf.push(measure(&f, &want[..nj]), st);
                sk.push(measure(&kk, &want[nj..]), st);
            }
            rows.push((name.clone(), set, "force", sf));
            rows.push((name.clone(), set, "stiffness", sk));
        }
    }
}

/// The bound asserted for `(kernel, set, output)`: [`TARGET`] where the 10^4-state audit
/// meets it, else the 10^4-state maximum (docs/RELIABILITY.md) rounded up with a margin of
/// 2-10, and why. The first states of each set are those of the 10^4-state run, so a shorter
/// run's maximum never exceeds the one measured.
fn bound(kernel: &str, set: Set, output: &str) -> f64 {
    let theory = kernel.split('_').next().unwrap_or("");
    match (theory, output, set) {
        // The linear limit, stresses and tangents of every theory: full precision. The rod's
        // axial strain `e = ((p - 1)(p + 1) + v1^2 + w1^2) / (1 + sqrt(...))` (derive's
        // `Strain::rod`) reaches codegen as `p^2 - 1 + ...` (the CAS's canonical form
        // expands the product), and `p^2 - 1` from `p = u1 + 1.0` rounded lost ~6 digits
        // here (max 1.5e-6, median 8e-9 at 100 states; 1.3e-4 with `sqrt(...) - 1` before
        // `Strain::rod`). The lowering rule `p^k - 1 -> u1 (...)` (codegen
        // `Builder::cancel_one_plus_power`, `p^2 - 1 = u1 (u1 + 2)`) removed it: max 1.3e-15
        // over all kernels (rod stress), median 4.4e-16. Bound: with no cancellation left in
        // the linear limit each output is a well-conditioned expression, whose error is a
        // few roundings of 0.5 ulp (1.1e-16) along its evaluation path; 1e-14 allows ~90
        // of them, 8x the measured maximum.
        (_, "stress" | "tangent", Set::Tiny) => 1e-14,
        // Exact-rotation inertia (the rod re-exports it): the rotary inertia enters through
        // derivatives of the rotation, emitted as differences like 1/r - p^2/r^3 (= v1^2/r^3,
        // r = sqrt(p^2 + v1^2 + w1^2)) of O(1) terms. Entries that are small because v1 or w1
        // is small (v1 ~ 1e-3: the entry ~ 1e-6 of the others) are computed by cancellation
        // of O(1) terms; the measure floors them at 1e-3 of the output norm, leaving
        // 1e-16 * 1e3 * the terms' spread: 10^4-state maximum 2.9e-12 (rod_3d_dynamic
        // stiffness, wide; exact_3d_dynamic gyro 2.0e-12), medians <= 1e-13. At the worst
        // exact_planar_dynamic state (v1 = 9e-4) the CAS tree evaluated in f64 (`eval_f64`)
        // differs from the kernel by as much: it is the form, not the kernel's
        // reassociation. (The 3d gyro's median 8e-14 says the 3d forms lose ~2 digits at
        // every state; not analysed term by term.)
        ("exact" | "rod", "f" | "gyro" | "stiffness", _) => 1e-11,
        _ => TARGET,
    }
}

fn report_and_check(title: &str, rows: &Rows) {
    let mut out = format!(
        "\n### {title} ({} states per set)\n\n| kernel | set | output | max | median | worst state |\n| --- | --- | --- | --- | --- | --- |\n",
        states()
    );
    let mut failures = Vec::new();
    for (k, set, o, s) in rows {
        out.push_str(&format!(
            "| {k} | {} | {o} | {:.1e} | {:.1e} | {} |\n",
            set.name(),
            s.worst,
            s.median(),
            s.worst_state
        ));
        let b = bound(k, *set, o);
        if s.worst > b || s.worst.is_nan() {
            failures.push(format!(
                "{k} {} {o}: max {:.2e} > bound {b:.0e} at {}",
                set.name(),
                s.worst,
                s.worst_state
            ));
        }
    }
    println!("{out}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn audit_theories(theories: &[&str], fields: &[&str], title: &str) {
    let mut rows = Rows::new();
    for k in KERNELS
        .iter()
        .filter(|k| theories.contains(&k.info().theory) && fields.contains(&k.info().fields))
    {
        audit_kernel(*k, &mut rows);
    }
    report_and_check(title, &rows);
}

#[test]
fn precision_enhanced_naive_linear() {
    let f = ["3d", "planar"];
    audit_theories(
        &["enhanced", "naive", "linear"],
        &f,
        "enhanced, naive, linear",
    );
}

#[test]
fn precision_exact_3d() {
    audit_theories(&["exact"], &["3d"], "exact 3d");
}

#[test]
fn precision_exact_planar() {
    audit_theories(&["exact"], &["planar"], "exact planar");
}

#[test]
fn precision_rod_3d() {
    audit_theories(&["rod"], &["3d"], "rod 3d");
}

#[test]
fn precision_rod_planar() {
    audit_theories(&["rod"], &["planar"], "rod planar");
}

#[test]
fn precision_dead_moment() {
    let mut rows = Rows::new();
    audit_loads(&mut rows);
    report_and_check("dead moment loads", &rows);
}

/// The generic evaluator in `f64` is `eval_f64` (same walk), and the 384-bit one agrees
/// with `eval_f64` to rounding on a benign expression: the reference is itself checked.
#[test]
fn generic_evaluator_agrees_with_eval_f64() {
    let k = KERNELS
        .iter()
        .find(|k| k.info().theory == "rod" && k.info().fields == "3d")
        .expect("rod 3d");
    let v = variant_of(*k);
    let d = derive(v.theory, v.fields).expect("derive");
    let mut rng = SplitMix64(7);
    for _ in 0..5 {
        let c = section(&mut rng, Set::Moderate);
        let q = jets(&mut rng, k.info().jets, Set::Wide);
        let mut m = constants_env(&c);
        bind_jets(&mut m, k.info().jets, &q, "");
        let mf: HashMap<Symbol, f64> = m.iter().map(|(s, b)| (*s, b.0.to_f64().value())).collect();
        let envf = |s: Symbol| mf.get(&s).copied();
        let gen: Vec<f64> = eval_many(&d.stress, &envf).expect("f64");
        let big = exact(&d.stress, &m);
        for (i, e) in d.stress.iter().enumerate() {
            let want = eval_f64(*e, &envf).expect("eval_f64");
            assert_eq!(
                gen[i].to_bits(),
                want.to_bits(),
                "eval_many::<f64> = eval_f64"
            );
            let b = big[i].0.to_f64().value();
            assert!(
                (b - want).abs() <= 1e-10 * want.abs().max(1.0),
                "{b} vs {want}"
            );
        }
    }
}

/// The rod's strain as first emitted (`sqrt(p^2 + v1^2 + w1^2) - 1`, `p = u1 + 1.0`)
/// against the form the kernels now compute, `(u1 (2 + u1) + v1^2 + w1^2) / (1 + sqrt(...))`
/// (derive's `Strain::rod` and codegen's `p^2 - 1 -> u1 (u1 + 2)`), at tiny states: the
/// first loses ~8 digits, the second keeps the target.
#[test]
fn rod_strain_cancellation_and_its_fix() {
    let mut rng = SplitMix64(11);
    let (mut worst_emitted, mut worst_fixed) = (0.0f64, 0.0f64);
    for _ in 0..1000 {
        let (u1, v1, w1) = (
            uniform(&mut rng, 1e-8),
            uniform(&mut rng, 1e-8),
            uniform(&mut rng, 1e-8),
        );
        let p = u1 + 1.0;
        let emitted = (p * p + v1 * v1 + w1 * w1).sqrt() - 1.0;
        let fixed =
            (u1 * (2.0 + u1) + v1 * v1 + w1 * w1) / (1.0 + (p * p + v1 * v1 + w1 * w1).sqrt());
        let one = big_int(1);
        let pb = &big_f64(u1).0 + &one;
        let (vb, wb) = (big_f64(v1).0, big_f64(w1).0);
        let exact = (&(&(&pb * &pb) + &(&vb * &vb)) + &(&wb * &wb)).sqrt() - one;
        let ex = exact.to_f64().value();
        let rel = |x: f64| (&big_f64(x).0 - &exact).to_f64().value().abs() / ex.abs();
        worst_emitted = worst_emitted.max(rel(emitted));
        worst_fixed = worst_fixed.max(rel(fixed));
    }
    assert!(worst_emitted > 1e-9, "emitted form: {worst_emitted:e}");
    assert!(worst_fixed <= TARGET, "proposed form: {worst_fixed:e}");
    println!(
        "rod strain at |jets| <= 1e-8: emitted {worst_emitted:.1e}, proposed {worst_fixed:.1e}"
    );
}
