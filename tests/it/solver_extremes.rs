//! Solver extremes (docs/RELIABILITY.md, "Solver extremes"; the full tables come from
//! `cargo run --release --example extremes`): the 1-norm condition estimate of the banded
//! LU against exact condition numbers, slenderness and units, the mesh from 1 to 10^4
//! elements, and a run past the breakdown of a zero-orientation theory through the CLI.

use std::path::Path;
use std::process::Command;

use enbeam::banded::BandedLu;
use enbeam::{Analysis, End, FieldsChoice, Problem, Section, Solution, Theory};
use faer::linalg::solvers::Solve;
use faer::Mat;

/// splitmix64: deterministic uniform numbers in [-1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// `|A|_1` (max column sum) of a dense matrix.
fn mat_norm1(a: &Mat<f64>) -> f64 {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Exact `kappa_1` from faer's dense inverse.
fn kappa_exact(a: &Mat<f64>) -> f64 {
    let n = a.nrows();
    let inv = a.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
    mat_norm1(a) * mat_norm1(&inv)
}

/// Loads a dense matrix with the band `kl`, `ku` into a band LU and factorises it.
fn band_of(a: &Mat<f64>, kl: usize, ku: usize) -> BandedLu {
    let n = a.nrows();
    let mut lu = BandedLu::new(n, kl, ku);
    for j in 0..n {
        let r0 = j.saturating_sub(ku);
        let r1 = (j + kl).min(n - 1);
        lu.set_column(j, r0, (r0..=r1).map(|i| a[(i, j)]));
    }
    lu.factor().expect("non-singular test matrix");
    lu
}

/// Checks the estimate against the exact value; returns estimate / exact.
///
/// Bounds. The estimate is `|A^-1 x|_1 / |x|_1` for particular vectors `x`, so it is a lower
/// bound of `|A^-1|_1` up to the round-off of the computed solves, whose relative error is at
/// most `c n eps kappa` (backward stable LU, `tests/it/banded_lu.rs`): asserted `<= exact (1 + 16
/// n eps kappa)`. From below, Hager's ascent with Higham's alternating vector is not
/// guaranteed, but its failures need adversarial matrices (Higham 2002, sec. 15.3: within a
/// factor 3 on random and practical matrices); asserted `>= exact / 3` on these random
/// banded matrices (measured: at least 0.58).
fn check_estimate(a: &Mat<f64>, lu: &BandedLu, what: &str) -> f64 {
    let n = a.nrows() as f64;
    let exact = kappa_exact(a);
    let est = lu.condition_estimate_1norm(mat_norm1(a));
    let upper = exact * (1.0 + 16.0 * n * f64::EPSILON * exact);
    assert!(
        est <= upper && est >= exact / 3.0,
        "{what}: estimate {est:e}, exact {exact:e}"
    );
    est / exact
}

#[test]
fn the_condition_estimate_is_within_a_factor_3_of_the_exact_kappa() {
    let mut rng = Rng(7);
    let mut worst: f64 = 1.0;
    // Orders from 1 (the scalar case) to 40, narrow and wide bands, well and badly
    // conditioned (a diagonal scaled down makes pivoting and large kappa happen).
    for &n in &[1usize, 2, 3, 5, 12, 40] {
        for &(kl, ku) in &[(0usize, 0usize), (1, 1), (2, 5), (7, 3), (39, 39)] {
            let (kl, ku) = (kl.min(n - 1), ku.min(n - 1));
            for &diag in &[4.0, 1.0, 1e-6] {
                let mut a = Mat::<f64>::zeros(n, n);
                for j in 0..n {
                    for i in j.saturating_sub(ku)..=(j + kl).min(n - 1) {
                        a[(i, j)] = rng.next();
                    }
                    a[(j, j)] = diag * (1.0 + rng.next().abs());
                }
                let lu = band_of(&a, kl, ku);
                let what = format!("n {n}, kl {kl}, ku {ku}, diag {diag}");
                worst = worst.min(check_estimate(&a, &lu, &what));
            }
        }
    }
    // A graded upper bidiagonal spanning 12 decades, `a_ii = 10^-i`, `a_i,i+1 = a_i+1,i+1 / 2`
    // (kappa_1 = 1.05e12, numpy.linalg.cond(A, 1)): the estimate must find it.
    let n = 13;
    let a = Mat::<f64>::from_fn(n, n, |i, j| {
        if i == j {
            10f64.powi(-(i as i32))
        } else if i + 1 == j {
            0.5 * 10f64.powi(-(j as i32))
        } else {
            0.0
        }
    });
    // The dense inverse's relative error is at most ~ kappa eps = 2.3e-4: asserted 1e-3.
    assert!((kappa_exact(&a) / 1.052632e12 - 1.0).abs() < 1e-3);
    let lu = band_of(&a, 0, 1);
    worst = worst.min(check_estimate(&a, &lu, "graded bidiagonal"));
    eprintln!("worst estimate / exact: {worst}");
}

/// Tip rotation and twist of the loads, rad (linear estimates).
const ROTATION: f64 = 0.05;

/// The cantilever of the example's part (a): length 1, circle of radius `1 / slenderness`,
/// `G = E / 2.6`, tip force for a tip rotation of 0.05 rad, tip torque for a twist of 0.05
/// rad (3D) or the force in the plane alone (planar); loads proportional to `E`.
fn cantilever(slenderness: f64, e: f64, theory: Theory, elements: usize, three_d: bool) -> Problem {
    let r = 1.0 / slenderness;
    let g = e / 2.6;
    let sec = Section::circle(e, g, 1.0, r);
    let f = 2.0 * ROTATION * e * sec.iz;
    let mx = ROTATION * g * (sec.iy + sec.iz);
    let p = Problem::new(1.0, sec)
        .elements(elements)
        .theory(theory)
        .clamp(End::Start)
        .analysis(Analysis::Static {
            steps: 1,
            tolerance: 1e-10,
            max_iterations: 30,
        });
    if three_d {
        p.fields(FieldsChoice::ThreeD)
            .tip_force([0.0, 0.0, -f])
            .tip_moment([mx, 0.0, 0.0])
    } else {
        p.fields(FieldsChoice::Planar).tip_force([0.0, -f, 0.0])
    }
}

fn rel_diff(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}

fn max_per_step(sol: &Solution) -> usize {
    sol.steps.iter().map(|s| s.iterations).max().unwrap_or(0)
}

#[test]
fn slenderness_and_units_do_not_change_the_iterations_or_the_tip() {
    // Iterations per step, measured (example part (a), 20 elements, one load step): enhanced
    // 3 at every L/r; rod 4 (L/r = 10) and 6 (1e4), 8 at 1e5. Bounds with margin for kernel
    // and round-off changes: enhanced 5, rod 10 (a quadratically converging Newton from
    // 0.05 rad needs ~3 iterations; the rod's extra ones are the secant-free first step
    // meeting the axial stiffness E A, which grows with (L/r)^2).
    for (theory, bound) in [(Theory::Enhanced, 5), (Theory::Rod, 10)] {
        for lr in [10.0, 1e4] {
            let sols: Vec<Solution> = [1e3, 1e12]
                .iter()
                .map(|&e| {
                    cantilever(lr, e, theory, 20, true)
                        .solve()
                        .expect("valid problem")
                })
                .collect();
            for (sol, e) in sols.iter().zip([1e3, 1e12]) {
                let what = format!("{} L/r {lr:e} E {e:e}", theory.name());
                assert!(sol.converged, "{what}: {:?}", sol.message);
                assert_eq!(sol.steps.len(), 1, "{what}: the load step was cut");
                assert!(
                    max_per_step(sol) <= bound,
                    "{what}: {} iterations",
                    max_per_step(sol)
                );
            }
            // The same problem in other units takes the same Newton path...
            assert_eq!(
                sols[0].newton_iterations(),
                sols[1].newton_iterations(),
                "{} L/r {lr:e}",
                theory.name()
            );
            // ... and gives the same tip. Loads and stiffnesses scale with E, so every
            // Newton step is the same up to round-off (a relative 1e-16 per operation,
            // amplified at most by the equilibrated condition, 1.1e9 for the rod at 1e4:
            // 2.4e-7 worst case); measured at most 8e-15. Asserted 1e-10: 4 decades above
            // the measurement, 2 below the discretisation difference of 20 and 40 elements
            // (2e-5 for the rod at 1e4, example part (a')).
            let d = rel_diff(&sols[0].tip(), &sols[1].tip());
            assert!(
                d <= 1e-10,
                "{} L/r {lr:e}: tip differs by {d:e}",
                theory.name()
            );
        }
    }
}

/// `kappa_1` estimates of the free tangent at the solution, as assembled and after the
/// solver's equilibration `D A D`, `D = |diag A|^-1/2` (as `SparseSystem::solve`).
fn kappas(sol: &Solution) -> (f64, f64) {
    let d = &sol.disc;
    let mut r = vec![0.0; d.ndof];
    let mut vals = vec![0.0; d.nnz()];
    d.assemble(&sol.q, &mut r, Some(&mut vals), 1.0)
        .expect("assemble");
    d.subtract_external(&sol.q, sol.load_factor, &mut r, Some(&mut vals), 1.0)
        .expect("loads");
    let n = d.nfree();
    let diag: Vec<f64> = (0..n)
        .map(|c| {
            (d.col_ptr[c]..d.col_ptr[c + 1])
                .find(|&p| d.row_idx[p] == c)
                .map(|p| vals[p].abs())
                .filter(|a| *a > 0.0 && a.is_finite())
                .map_or(1.0, |a| 1.0 / a.sqrt())
        })
        .collect();
    let mut scaled = vals.clone();
    for c in 0..n {
        for p in d.col_ptr[c]..d.col_ptr[c + 1] {
            scaled[p] *= diag[d.row_idx[p]] * diag[c];
        }
    }
    let first: Vec<usize> = (0..n).map(|c| d.row_idx[d.col_ptr[c]]).collect();
    let last: Vec<usize> = (0..n).map(|c| d.row_idx[d.col_ptr[c + 1] - 1]).collect();
    let kappa = |v: &[f64]| {
        let mut lu = BandedLu::from_profile(&first, &last);
        let mut norm: f64 = 0.0;
        for c in 0..n {
            let col = &v[d.col_ptr[c]..d.col_ptr[c + 1]];
            norm = norm.max(col.iter().map(|x| x.abs()).sum());
            lu.set_column(c, first[c], col.iter().copied());
        }
        lu.factor().expect("regular tangent");
        lu.condition_estimate_1norm(norm)
    };
    (kappa(&vals), kappa(&scaled))
}

#[test]
fn the_equilibration_removes_the_slenderness_from_the_enhanced_tangent() {
    // The zero-orientation tangent has blocks E A / h (axial) and E I / h^3 (bending):
    // their ratio 4 (L / r)^2 / N^2 drives kappa_1(A) (measured 1.1e8 at L/r = 10, 1.1e13 at
    // 1e4), while the equilibrated matrix sees the mesh only: measured 1.63e6 at both. The
    // assertions: kappa(A) grows by at least 1e4 of the 1e6 of (L/r)^2 between the two
    // slendernesses; kappa(D A D) changes by less than 1 % (the state-dependent coupling
    // terms are O(rotation^2) = 2.5e-3 relative) and stays below 1e7 (20 Hermite elements).
    let (raw10, eq10) = kappas(
        &cantilever(10.0, 1e9, Theory::Enhanced, 20, true)
            .solve()
            .unwrap(),
    );
    let (raw1e4, eq1e4) = kappas(
        &cantilever(1e4, 1e9, Theory::Enhanced, 20, true)
            .solve()
            .unwrap(),
    );
    assert!(raw1e4 >= 1e4 * raw10, "kappa(A) {raw10:e} -> {raw1e4:e}");
    assert!(
        (eq1e4 / eq10 - 1.0).abs() < 0.01 && eq1e4 < 1e7,
        "kappa(D A D) {eq10:e} -> {eq1e4:e}"
    );
}

#[test]
fn one_element_and_ten_thousand_elements_converge() {
    // Planar cantilever, tip force for 0.05 rad. The linear tip deflection is F L^3 / (3 E I)
    // = 2 * 0.05 / 3; the enhanced theory's geometric corrections are O(rotation^2) = 2.5e-3
    // relative at most, the bound on both meshes.
    let linear = -2.0 * ROTATION / 3.0;
    let one = cantilever(100.0, 2.1e11, Theory::Enhanced, 1, false)
        .solve()
        .unwrap();
    let many = cantilever(100.0, 2.1e11, Theory::Enhanced, 10_000, false)
        .solve()
        .unwrap();
    let mid = cantilever(100.0, 2.1e11, Theory::Enhanced, 100, false)
        .solve()
        .unwrap();
    for (n, sol) in [(1, &one), (10_000, &many), (100, &mid)] {
        assert!(sol.converged, "{n} elements: {:?}", sol.message);
        let v = sol.tip()[1];
        assert!(
            ((v - linear) / linear).abs() < ROTATION * ROTATION,
            "{n} elements: tip {v:e} against the linear {linear:e}"
        );
    }
    // 1e4 against 100 elements: Hermite's tip error is O(h^4) = 1e-8 at h = 0.01 (measured
    // 1e-11 to 3e-10 as the kernels changed: the deflection is nearly cubic); 1e4 elements are solved to the residual floor
    // 4.4e-2 with the increment below 1e-8, i.e. the state is converged in the increment.
    let d = rel_diff(&many.tip(), &mid.tip());
    assert!(d < 1e-8, "1e4 against 100 elements: {d:e}");
}

/// A planar bar under a tip force `fx` (compression when negative), 10 elements.
fn axial_scene(theory: &str, fx: f64, out: &Path) -> String {
    format!(
        "[beam]\nlength = 1.0\n[section]\nE = 2.1e11\nG = 8.1e10\nrho = 7850.0\nshape = \"circle\"\nradius = 0.01\n\
         [mesh]\nelements = 10\n[model]\ntheory = \"{theory}\"\n[[bc]]\nat = \"start\"\nkind = \"clamped\"\n\
         [[load]]\nat = \"end\"\nforce = [{fx:e}, 0.0, 0.0]\n\
         [analysis]\nkind = \"static\"\nsteps = 1\ntolerance = 1e-10\n[output]\ndir = \"{}\"\n",
        out.display()
    )
}

#[test]
fn past_the_breakdown_of_a_zero_orientation_theory_the_cli_stops_and_writes_the_last_step() {
    // Axial compression of twice E A: the naive theory's axial stress is E A u' here, so
    // 1 + u' = 1 - lambda |Fx| / (E A) reaches 0 (the edge of its domain, 1 + u' > 0) at
    // lambda* = E A / |Fx| = 0.5075. The solver must stop there with exit code 1, a message,
    // and the last converged step written.
    let dir = std::env::temp_dir().join(format!("enbeam-extremes-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out_dir = dir.join("out");
    let scene = dir.join("axial.toml");
    let ea = 2.1e11 * std::f64::consts::PI * 1e-4;
    let fx = -1.3e8;
    std::fs::write(&scene, axial_scene("naive", fx, &out_dir)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_enbeam"))
        .arg("solve")
        .arg(&scene)
        .output()
        .expect("run enbeam");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");

    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .expect("summary.json parses");
    assert_eq!(j["converged"], serde_json::Value::Bool(false));
    let msg = j["message"].as_str().expect("a message");
    assert!(
        msg.contains("1 + u'") && msg.contains("last converged state"),
        "{msg}"
    );
    // The reported state is the last converged step: its load factor is that step's, below
    // lambda*, and within the final step size of it (steps are halved until below 1e-4, so
    // the failed trial was at most 2e-4 beyond the last converged one).
    let lam = j["load_factor"].as_f64().expect("load_factor");
    let steps = j["newton"]["steps"].as_array().expect("steps");
    let last_ok = steps
        .iter()
        .filter(|s| s["converged"] == serde_json::Value::Bool(true))
        .filter_map(|s| s["at"].as_f64())
        .fold(0.0, f64::max);
    assert_eq!(lam, last_ok);
    let lam_star = ea / fx.abs();
    assert!(
        lam < lam_star && lam > lam_star - 2e-4,
        "{lam} vs {lam_star}"
    );
    // Its tip is that step's: u(L) = lambda Fx L / (E A) (uniform bar: the cubic Hermite
    // space holds the exact linear u; Newton's residual 1e-10 relative to |F| and the axial
    // block's condition (L/h)^2 = 100 bound the error by 1e-8, asserted 1e-7).
    let tip: Vec<f64> = j["tip"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let u = lam * fx / ea;
    assert!(((tip[0] - u) / u).abs() < 1e-7, "tip u {} vs {u}", tip[0]);

    // fields.csv parses, has the summary's tip in its last row (printed with 10 significant
    // digits: 5e-10 relative rounding, asserted 1e-9).
    let csv = std::fs::read_to_string(out_dir.join("fields.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.trim().parse::<f64>().unwrap())
                .collect()
        })
        .collect();
    assert!(rows.len() > 10 && rows.iter().all(|r| r.len() == header.len()));
    let last = rows.last().unwrap();
    let u_col = header.iter().position(|h| *h == "u").expect("u column");
    assert!((last[u_col] - tip[0]).abs() <= 1e-9 * tip[0].abs());
    for f in ["beam.vtk", "plot.png", "plot.svg"] {
        let len = std::fs::metadata(out_dir.join(f))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(len > 0, "{f} missing or empty");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
