//! Solver extremes (docs/RELIABILITY.md, "Solver extremes"): markdown tables of
//!
//! - (a) slenderness `L / r` in {10, ..., 1e5} x modulus `E` in {1e3, ..., 1e12} for a 3D
//!   cantilever (circle, tip force for a 0.05 rad tip rotation, tip torque for 0.05 rad of
//!   twist, both scaled with `E`), theories enhanced and rod: Newton iterations, the tip, its
//!   difference from the same case at `E = 1e9`, the 1-norm condition estimate of the
//!   tangent at the solution before and after the solver's equilibration `D A D`, and the
//!   round-off floor of the convergence test;
//! - (b) meshes of 1 to 1e5 elements, planar and 3D (enhanced);
//! - (c) loads growing by about 3x until each theory fails, through `enbeam solve` on scene
//!   files in a temp dir, and a check that the failing run's files exist and parse.
//!
//! `cargo run --release --example extremes -- [a|b|c ...] [--max3d N]` (default: all parts;
//! `--max3d` caps the 3D meshes of (b), default 1e4). Part (c) runs the `enbeam` binary next
//! to the example's directory (`target/release/enbeam`; build it first) or `$ENBEAM_BIN`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use enbeam::assembly::Discretization;
use enbeam::banded::BandedLu;
use enbeam::solve::newton::roundoff_floor;
use enbeam::{Analysis, End, FieldsChoice, Problem, Section, Solution, Theory};

/// Tip rotation and twist the loads of (a) aim at (linear estimate), rad.
const ROTATION: f64 = 0.05;

/// The cantilever of (a) and (b): length 1, circle of radius `1 / slenderness`, `G = E / 2.6`,
/// tip force `-z` for a tip rotation `F L^2 / (2 E I) = 0.05` and tip torque for a twist
/// `Mx L / (G J) = 0.05` (3D), or the force along `-y` alone (planar).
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

/// What the tangent at a state looks like to the linear solver.
struct Conditioning {
    /// `kappa_1(A)` estimate of the free tangent as assembled.
    raw: f64,
    /// `kappa_1(D A D)`, `D = |diag A|^-1/2` (what `SparseSystem` factorises).
    equilibrated: f64,
    /// `kappa_1(D A D)` from a dense inverse (faer), when `n <= 400`.
    equilibrated_exact: Option<f64>,
    /// `max D / min D`: the spread of the equilibration.
    spread: f64,
    /// `max(|R_int|_2, |lambda F_ext|_2)` at the state (the residual scale).
    scale: f64,
}

/// `|A|_1` of CSC values.
fn csc_norm1(col_ptr: &[usize], vals: &[f64]) -> f64 {
    col_ptr
        .windows(2)
        .map(|w| vals[w[0]..w[1]].iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Loads CSC values (rows of a column contiguous) into a band LU, factorises and estimates
/// `kappa_1`.
fn kappa1(d: &Discretization, vals: &[f64]) -> Option<f64> {
    let n = d.nfree();
    let first: Vec<usize> = (0..n).map(|c| d.row_idx[d.col_ptr[c]]).collect();
    let last: Vec<usize> = (0..n).map(|c| d.row_idx[d.col_ptr[c + 1] - 1]).collect();
    let mut lu = BandedLu::from_profile(&first, &last);
    for c in 0..n {
        lu.set_column(
            c,
            first[c],
            vals[d.col_ptr[c]..d.col_ptr[c + 1]].iter().copied(),
        );
    }
    lu.factor().ok()?;
    Some(lu.condition_estimate_1norm(csc_norm1(&d.col_ptr, vals)))
}

/// The tangent at the solution (internal + load stiffness), its condition before and after
/// the diagonal equilibration the solver applies.
fn conditioning(sol: &Solution) -> enbeam::Result<Conditioning> {
    let d = &sol.disc;
    let mut r = vec![0.0; d.ndof];
    let mut vals = vec![0.0; d.nnz()];
    d.assemble(&sol.q, &mut r, Some(&mut vals), 1.0)?;
    let s_int = r.iter().map(|x| x * x).sum::<f64>().sqrt();
    let s_ext = d.subtract_external(&sol.q, sol.load_factor, &mut r, Some(&mut vals), 1.0)?;
    let n = d.nfree();
    // D exactly as SparseSystem::solve computes it.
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
    let (lo, hi) = diag.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    });
    let equilibrated_exact = (n <= 400).then(|| {
        let mut m = faer::Mat::<f64>::zeros(n, n);
        for c in 0..n {
            for p in d.col_ptr[c]..d.col_ptr[c + 1] {
                m[(d.row_idx[p], c)] = scaled[p];
            }
        }
        use faer::linalg::solvers::Solve;
        let inv = m.partial_piv_lu().solve(faer::Mat::<f64>::identity(n, n));
        let inv_norm = (0..n)
            .map(|j| (0..n).map(|i| inv[(i, j)].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        csc_norm1(&d.col_ptr, &scaled) * inv_norm
    });
    Ok(Conditioning {
        equilibrated_exact,
        raw: kappa1(d, &vals).unwrap_or(f64::INFINITY),
        equilibrated: kappa1(d, &scaled).unwrap_or(f64::INFINITY),
        spread: hi / lo,
        scale: s_int.max(s_ext),
    })
}

/// `[u, v, w, gamma L]` (L = 1 here).
fn tip_vec(sol: &Solution) -> [f64; 4] {
    sol.tip()
}

/// `|a - b|_2 / |b|_2`.
fn rel_diff(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}

fn max_iters(sol: &Solution) -> usize {
    sol.steps.iter().map(|s| s.iterations).max().unwrap_or(0)
}

fn short(msg: &Option<String>, n: usize) -> String {
    match msg {
        None => String::new(),
        Some(m) => {
            let m = m.replace('|', "\\|");
            if m.chars().count() > n {
                format!("{}...", m.chars().take(n).collect::<String>())
            } else {
                m
            }
        }
    }
}

/// (a): slenderness x modulus.
fn part_a() -> enbeam::Result<()> {
    let slender = [10.0, 100.0, 1e3, 1e4, 1e5];
    let moduli = [1e3, 1e6, 1e9, 1e12];
    let elements = 20;
    println!("\n### (a) Slenderness and units (3D cantilever, {elements} Hermite elements, tolerance 1e-10, 1 initial load step)\n");
    println!("| theory | L/r | E | load steps | Newton iterations | max per step | converged | tip w | tip gamma | rel. diff. from E = 1e9 | kappa_1(A) | kappa_1(D A D) | estimate / exact | max D / min D | floor (relative) | final rel. residual |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for theory in [Theory::Enhanced, Theory::Rod] {
        for &lr in &slender {
            let sols = moduli
                .iter()
                .map(|&e| cantilever(lr, e, theory, elements, true).solve())
                .collect::<enbeam::Result<Vec<Solution>>>()?;
            let tref = tip_vec(&sols[2]);
            for (&e, sol) in moduli.iter().zip(&sols) {
                let c = conditioning(sol)?;
                let floor = roundoff_floor(&sol.disc).max(sol.disc.axial_roundoff() / c.scale);
                let t = tip_vec(sol);
                let last_res = sol
                    .steps
                    .last()
                    .and_then(|s| s.residuals.last().copied())
                    .unwrap_or(f64::NAN);
                println!(
                    "| {} | {lr:.0e} | {e:.0e} | {} | {} | {} | {} | {:.6e} | {:.6e} | {:.1e} | {:.2e} | {:.2e} | {:.3} | {:.1e} | {:.1e} | {:.1e} |",
                    theory.name(),
                    sol.steps.len(),
                    sol.newton_iterations(),
                    max_iters(sol),
                    sol.converged,
                    t[2],
                    t[3],
                    rel_diff(&t, &tref),
                    c.raw,
                    c.equilibrated,
                    c.equilibrated_exact.map_or(f64::NAN, |x| c.equilibrated / x),
                    c.spread,
                    floor,
                    last_res
                );
            }
        }
    }
    Ok(())
}

/// (a'): the rod's tip against the mesh at high slenderness (membrane locking).
fn part_locking() -> enbeam::Result<()> {
    println!("\n### (a') The rod's tip against the mesh (E = 1e9, loads of (a))\n");
    println!("| L/r | elements | converged | load steps | Newton iterations | max per step | tip w | rel. diff. of [u, v, w, gamma] from 320 elements |");
    println!("|---|---|---|---|---|---|---|---|");
    for lr in [1e3, 1e4, 1e5] {
        let sols = [20usize, 40, 80, 160, 320]
            .iter()
            .map(|&n| Ok((n, cantilever(lr, 1e9, Theory::Rod, n, true).solve()?)))
            .collect::<enbeam::Result<Vec<_>>>()?;
        let fine = tip_vec(&sols[sols.len() - 1].1);
        for (n, sol) in &sols {
            let t = tip_vec(sol);
            println!(
                "| {lr:.0e} | {n} | {} | {} | {} | {} | {:.9e} | {:.1e} |",
                sol.converged,
                sol.steps.len(),
                sol.newton_iterations(),
                max_iters(sol),
                t[2],
                rel_diff(&t, &fine)
            );
        }
    }
    Ok(())
}

/// (b): mesh sizes.
fn part_b(max3d: usize) -> enbeam::Result<()> {
    println!("\n### (b) Mesh size (enhanced, E = 2.1e11, L/r = 100, tip rotation 0.05 rad, tolerance 1e-10)\n");
    println!("| fields | elements | free dofs | converged | load steps | Newton iterations | max per step | time [s] | tip (v or w) | rel. diff. from finest converged | floor | message |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for three_d in [false, true] {
        let mut rows = vec![];
        for &n in &[1usize, 10, 100, 1000, 10_000, 100_000] {
            if three_d && n > max3d {
                continue;
            }
            let p = cantilever(100.0, 2.1e11, Theory::Enhanced, n, three_d);
            let t0 = Instant::now();
            let sol = p.solve()?;
            let dt = t0.elapsed().as_secs_f64();
            rows.push((n, sol, dt));
        }
        let finest = rows
            .iter()
            .rev()
            .find(|r| r.1.converged)
            .map(|r| tip_vec(&r.1));
        for (n, sol, dt) in &rows {
            let t = tip_vec(sol);
            let k = if three_d { 2 } else { 1 };
            let diff = finest.map_or(f64::NAN, |f| rel_diff(&t, &f));
            println!(
                "| {} | {n} | {} | {} | {} | {} | {} | {dt:.3} | {:.9e} | {diff:.1e} | {:.1e} | {} |",
                if three_d { "3d" } else { "planar" },
                sol.disc.nfree(),
                sol.converged,
                sol.steps.len(),
                sol.newton_iterations(),
                max_iters(sol),
                t[k],
                roundoff_floor(&sol.disc),
                short(&sol.message, 400)
            );
        }
    }
    Ok(())
}

/// A 3D scene (the default scene's beam and loads times `factor`) for `theory`.
fn scene(theory: Theory, factor: f64, out: &Path) -> String {
    format!(
        "[beam]\nlength = 1.0\n[section]\nE = 2.1e11\nG = 8.1e10\nrho = 7850.0\nshape = \"circle\"\nradius = 0.01\n\
         [mesh]\nelements = 20\n[model]\ntheory = \"{}\"\n[[bc]]\nat = \"start\"\nkind = \"clamped\"\n\
         [[load]]\nat = \"end\"\nforce = [0.0, 0.0, {:e}]\nmoment = [{:e}, 0.0, 0.0]\n\
         [analysis]\nkind = \"static\"\nsteps = 1\ntolerance = 1e-10\n[output]\ndir = \"{}\"\n",
        theory.name(),
        -200.0 * factor,
        100.0 * factor,
        out.display()
    )
}

fn enbeam_bin() -> PathBuf {
    if let Some(p) = std::env::var_os("ENBEAM_BIN") {
        return PathBuf::from(p);
    }
    let exe = std::env::current_exe().unwrap_or_default();
    // target/release/examples/extremes -> target/release/enbeam
    exe.parent()
        .and_then(|d| d.parent())
        .map(|d| d.join("enbeam"))
        .unwrap_or_else(|| PathBuf::from("enbeam"))
}

/// What `enbeam solve` left in `dir`, checked: summary.json parses, `converged` false with a
/// message, `load_factor` that of the last converged step, `fields.csv` parses with the
/// summary's tip in its last row, `beam.vtk`, `plot.png` and `plot.svg` non-empty.
fn check_failed_run(dir: &Path) -> Result<String, String> {
    let text = std::fs::read_to_string(dir.join("summary.json")).map_err(|e| e.to_string())?;
    let j: serde_json::Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    if j["converged"] != serde_json::Value::Bool(false) {
        return Err("converged is not false".into());
    }
    let msg = j["message"].as_str().ok_or("no message")?;
    if msg.is_empty() {
        return Err("empty message".into());
    }
    let lf = j["load_factor"].as_f64().ok_or("no load_factor")?;
    let last_ok = j["newton"]["steps"]
        .as_array()
        .ok_or("no steps")?
        .iter()
        .filter(|s| s["converged"] == serde_json::Value::Bool(true))
        .filter_map(|s| s["at"].as_f64())
        .fold(0.0, f64::max);
    if lf != last_ok {
        return Err(format!(
            "load_factor {lf} is not the last converged step {last_ok}"
        ));
    }
    let tip: Vec<f64> = j["tip"]
        .as_array()
        .ok_or("no tip")?
        .iter()
        .filter_map(|x| x.as_f64())
        .collect();
    let csv = std::fs::read_to_string(dir.join("fields.csv")).map_err(|e| e.to_string())?;
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().ok_or("empty fields.csv")?.split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.trim().parse::<f64>()).collect())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("fields.csv: {e}"))?;
    if rows.is_empty() || rows.iter().any(|r| r.len() != header.len()) {
        return Err("fields.csv rows do not match its header".into());
    }
    let col = |name: &str| header.iter().position(|h| h.trim() == name);
    let lastrow = rows.last().ok_or("no rows")?;
    for (k, name) in ["u", "v", "w", "gamma"].iter().enumerate() {
        let c = col(name).ok_or(format!("no column {name}"))?;
        let (a, b) = (lastrow[c], tip[k]);
        // fields.csv prints 10 significant digits: a rounding error of at most 5e-10 relative.
        if (a - b).abs() > 1e-9 * b.abs() {
            return Err(format!("fields.csv {name}(L) = {a} but summary tip {b}"));
        }
    }
    for f in ["beam.vtk", "plot.png", "plot.svg"] {
        let m = std::fs::metadata(dir.join(f)).map_err(|e| format!("{f}: {e}"))?;
        if m.len() == 0 {
            return Err(format!("{f} is empty"));
        }
    }
    Ok(format!(
        "files ok (load factor {lf:.4}, {} rows)",
        rows.len()
    ))
}

/// (c): loads up to breakdown, through the CLI.
fn part_c() -> Result<(), String> {
    let bin = enbeam_bin();
    let tmp = std::env::temp_dir().join(format!("enbeam-extremes-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).map_err(|e| e.to_string())?;
    let factors = [
        1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1e3, 3e3, 1e4, 3e4, 1e5, 3e5, 1e6,
    ];
    println!("\n### (c) Loads up to breakdown (`enbeam solve`, the default scene's loads x factor: 3D cantilever, 20 elements, tip force (0, 0, -200 f), torque (100 f, 0, 0), tolerance 1e-10)\n");
    println!("| theory | first factor with a validity warning | largest converged factor | its tip w | its max rotation [rad] | first failing factor | exit code | reached load factor | files of the failing run | message |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for theory in Theory::ALL {
        let mut best: Option<(f64, f64, f64)> = None;
        let mut fail: Option<(f64, i32, f64, String, String)> = None;
        let mut first_warn: Option<f64> = None;
        for &f in &factors {
            let dir = tmp.join(format!("{}-{f:e}", theory.name()));
            let path = tmp.join(format!("{}-{f:e}.toml", theory.name()));
            std::fs::write(&path, scene(theory, f, &dir)).map_err(|e| e.to_string())?;
            let out = Command::new(&bin)
                .arg("solve")
                .arg(&path)
                .output()
                .map_err(|e| format!("{}: {e}", bin.display()))?;
            let code = out.status.code().unwrap_or(-1);
            let summary: Option<serde_json::Value> =
                std::fs::read_to_string(dir.join("summary.json"))
                    .ok()
                    .and_then(|t| serde_json::from_str(&t).ok());
            match (code, summary) {
                (0, Some(j)) => {
                    let w = j["tip"][2].as_f64().unwrap_or(f64::NAN);
                    let rot = j["validity"]["max_rotation"].as_f64().unwrap_or(f64::NAN);
                    best = Some((f, w, rot));
                    let warned = j["validity"]["warnings"]
                        .as_array()
                        .is_some_and(|w| !w.is_empty());
                    if warned && first_warn.is_none() {
                        first_warn = Some(f);
                    }
                }
                (code, j) => {
                    let reached = j
                        .as_ref()
                        .and_then(|j| j["load_factor"].as_f64())
                        .unwrap_or(f64::NAN);
                    let msg = j
                        .as_ref()
                        .and_then(|j| j["message"].as_str().map(String::from))
                        .unwrap_or_else(|| String::from_utf8_lossy(&out.stderr).into_owned());
                    let files = check_failed_run(&dir).unwrap_or_else(|e| format!("BAD: {e}"));
                    fail = Some((f, code, reached, files, msg));
                    break;
                }
            }
        }
        let (bf, bw, br) = best.map_or(("none".to_string(), String::new(), String::new()), |b| {
            (
                format!("{:e}", b.0),
                format!("{:.4e}", b.1),
                format!("{:.3}", b.2),
            )
        });
        let fw = first_warn.map_or("none".to_string(), |f| format!("{f:e}"));
        match fail {
            Some((f, code, reached, files, msg)) => println!(
                "| {} | {fw} | {bf} | {bw} | {br} | {f:e} | {code} | {reached:.4} | {files} | {} |",
                theory.name(),
                short(&Some(msg), 220)
            ),
            None => println!(
                "| {} | {fw} | {bf} | {bw} | {br} | none up to {:e} | 0 | | | |",
                theory.name(),
                factors[factors.len() - 1]
            ),
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut parts: Vec<&str> = vec![];
    let mut max3d = 10_000;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--max3d" => {
                max3d = it
                    .next()
                    .and_then(|s| s.parse::<f64>().ok())
                    .ok_or("--max3d needs a number")? as usize
            }
            "a" | "b" | "c" => parts.push(a.as_str()),
            other => return Err(format!("unknown argument {other} (a, b, c, --max3d N)").into()),
        }
    }
    if parts.is_empty() {
        parts = vec!["a", "b", "c"];
    }
    for p in parts {
        match p {
            "a" => {
                part_a()?;
                part_locking()?
            }
            "b" => part_b(max3d)?,

            _ => part_c()?,
        }
    }
    Ok(())
}
