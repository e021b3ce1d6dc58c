//! The `enbeam` command-line interface.
//!
//! - `enbeam` (no arguments): solve the embedded default scene and print a summary.
//! - `enbeam solve [SCENE] [--out DIR]`: solve a scene, write summary.json, fields.csv,
//!   beam.vtk, plot.png and plot.svg.
//! - `enbeam compare SCENE [--theories ..] [--sweep ..] [--out DIR]`: the scene under each
//!   theory, each one's deviation from the geometrically exact `rod`.
//! - `enbeam kernels list`: the emitted kernel variants.
//! - `enbeam eval --theory T [--planar] --input states.json [--tangent]`: evaluate a static
//!   kernel at given states.
//! - `enbeam equations [--theory T] [--planar] [--format latex|json|text]`.
//!
//! Exit codes: 0 success, 1 no convergence or a dynamic run interrupted by Ctrl-C (outputs of
//! the last converged state are written), 2 bad input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{anyhow, bail, Context};
use clap::{Parser, Subcommand, ValueEnum};
use enbeam::kernel::PointKernel;
use enbeam::scene::Scene;
use serde_json::{json, Value};

/// The default scene: a 3D cantilever under a tip force and a tip torque (enhanced theory).
const DEFAULT_SCENE: &str = include_str!("../scenes/default.toml");
const EQUATIONS_JSON: &str = include_str!("../generated/equations.json");
const EQUATIONS_TEX: &str = include_str!("../generated/equations.tex");

#[derive(Parser)]
#[command(
    name = "enbeam",
    version,
    about = "Enhanced nonlinear 3D Euler-Bernoulli beam: Galerkin FE solver"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Solve a scene (default: the embedded 3D cantilever).
    Solve {
        /// Scene file (TOML).
        scene: Option<PathBuf>,
        /// Output directory (default: the scene's [output] dir, else "out").
        #[arg(long)]
        out: Option<PathBuf>,
        /// Solve the scene N more times in this process after the first solve and report
        /// the warm timings (summary.json `timings.repeat`; 1 to 100000). For benchmarks:
        /// the outputs are the first solve's.
        #[arg(long, value_name = "N")]
        repeat: Option<usize>,
    },
    /// Solve a scene under several theories and report each one's deviation from `rod`.
    Compare {
        /// Scene file (TOML), a static analysis.
        scene: PathBuf,
        /// Comma-separated theories (the reference `rod` is always solved).
        #[arg(long, default_value = "linear,naive,enhanced,exact,rod")]
        theories: String,
        /// Comma-separated load factors that multiply every load.
        #[arg(long, default_value = "1")]
        sweep: String,
        /// Output directory (default: the scene's [output] dir + "/compare", else "out/compare").
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Emitted kernels.
    Kernels {
        #[command(subcommand)]
        cmd: KernelsCmd,
    },
    /// Evaluate a compiled static kernel at given states (JSON in, JSON out).
    Eval {
        /// enhanced | naive | linear | exact | rod
        #[arg(long)]
        theory: String,
        /// Use the planar kernel (jets u1, u2, v1, v2).
        #[arg(long)]
        planar: bool,
        /// Input file: {"section": {...}, "states": [...]}.
        #[arg(long)]
        input: PathBuf,
        /// Also print the dense tangent.
        #[arg(long)]
        tangent: bool,
    },
    /// Print the derived equations.
    Equations {
        /// enhanced | naive | linear | exact | rod
        #[arg(long, default_value = "enhanced")]
        theory: String,
        /// The planar equations.
        #[arg(long)]
        planar: bool,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
}

#[derive(Subcommand)]
enum KernelsCmd {
    /// List variants with jets, operation counts, sparsity and aliases.
    List,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Latex,
    Json,
    Text,
}

/// Writes `text` to standard output; a closed pipe (`enbeam equations | head -1`) ends the
/// program quietly with exit code 0, any other write error with exit code 1.
fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: writing to standard output: {e}");
        std::process::exit(1);
    }
}

/// `println!` through [`emit`].
macro_rules! say {
    ($($t:tt)*) => {
        emit(&format!("{}\n", format_args!($($t)*)))
    };
}

/// An error with an exit code.
struct Fail(u8, anyhow::Error);

fn bad(e: anyhow::Error) -> Fail {
    Fail(2, e)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let res = match cli.cmd {
        None => solve_default(),
        Some(Cmd::Solve { scene, out, repeat }) => solve(scene.as_deref(), out.as_deref(), repeat),
        Some(Cmd::Compare {
            scene,
            theories,
            sweep,
            out,
        }) => compare(&scene, &theories, &sweep, out.as_deref()),
        Some(Cmd::Kernels {
            cmd: KernelsCmd::List,
        }) => {
            kernels_list();
            Ok(())
        }
        Some(Cmd::Eval {
            theory,
            planar,
            input,
            tangent,
        }) => eval(&theory, planar, &input, tangent).map_err(bad),
        Some(Cmd::Equations {
            theory,
            planar,
            format,
        }) => equations(&theory, planar, format).map_err(bad),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(Fail(code, e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(code)
        }
    }
}

fn print_summary(sol: &enbeam::Solution) {
    say!("variant    {}", sol.variant);
    say!(
        "analysis   {} ({} elements, {} dofs, {:?})",
        sol.analysis,
        sol.disc.space.n_elements(),
        sol.disc.ndof,
        sol.disc.space.kind
    );
    say!("converged  {}", sol.converged);
    if let Some(m) = &sol.message {
        say!("message    {m}");
    }
    let t = sol.tip();
    say!(
        "tip        u = {:.6e}  v = {:.6e}  w = {:.6e}  gamma = {:.6e}",
        t[0],
        t[1],
        t[2],
        t[3]
    );
    if let Some(e) = &sol.error_estimate {
        say!("error est  {}", e.line());
    }
    if !sol.steps.is_empty() {
        let last = sol
            .steps
            .iter()
            .rev()
            .find(|s| s.converged)
            .or(sol.steps.last())
            .expect("nonempty");
        say!(
            "newton     {} steps, {} iterations, last |R|/|F| = {:.3e}",
            sol.steps.len(),
            sol.newton_iterations(),
            last.residuals.last().copied().unwrap_or(f64::NAN)
        );
    }
    if !sol.modes.is_empty() {
        let f: Vec<String> = sol
            .modes
            .iter()
            .map(|m| {
                if m.kind == enbeam::solution::ModeKind::Stable {
                    format!("{:.4}", m.omega.0)
                } else {
                    format!("{}({:.4}{:+.4}i)", m.kind.name(), m.omega.0, m.omega.1)
                }
            })
            .collect();
        say!("omega      {} rad/s", f.join(", "));
    }
    if let Some(c) = &sol.critical {
        match c.load_factor {
            Some(lf) => say!("critical   {} at load factor {lf:.8e}", c.kind.name()),
            None => say!("critical   none (stable along the path computed)"),
        }
    }
    for w in &sol.validity.warnings {
        say!("warning    {w}");
    }
    // The refinement at the round-off floor only runs on fine meshes: shown where it did.
    let refined = |r: f64| {
        if r > 0.0 {
            format!(", of which refinement {r:.3e} s")
        } else {
            String::new()
        }
    };
    say!(
        "time       {:.3} s (assembly {:.3} s, linear {:.3} s{})",
        sol.timings.total,
        sol.timings.assembly,
        sol.timings.linear,
        refined(sol.timings.refinement)
    );
    if let Some(r) = &sol.timings.repeat {
        say!(
            "repeat     {} solves in this process: median {:.3e} s, min {:.3e} s (assembly {:.3e} s, linear {:.3e} s{}); first {:.3e} s",
            r.solves,
            r.total_median,
            r.total_min,
            r.assembly_median,
            r.linear_median,
            refined(r.refinement_median),
            sol.timings.total
        );
    }
}

fn solve_default() -> Result<(), Fail> {
    let scene = Scene::parse(DEFAULT_SCENE)
        .context("embedded default scene")
        .map_err(bad)?;
    say!(
        "enbeam {}: default scene (3D cantilever, tip force and tip torque, enhanced theory)",
        env!("CARGO_PKG_VERSION")
    );
    let sol = enbeam::solve::solve_with(
        &scene.problem,
        enbeam::solve::SolveOptions { progress: true },
    )
    .map_err(|e| Fail(1, e.into()))?;
    print_summary(&sol);
    if !sol.converged {
        return Err(Fail(
            1,
            anyhow!("{}", sol.message.clone().unwrap_or_default()),
        ));
    }
    // The physics beside the paper's answer: the geometrically exact rod, same scene.
    let rod = scene.problem.clone().theory(enbeam::Theory::Rod).solve();
    match rod {
        Ok(r) if r.converged => {
            let (t, tr) = (sol.tip(), r.tip());
            let e = enbeam::compare::errors(t, tr);
            let pct = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{:.1} %", 100.0 * v));
            say!(
                "rod tip    u = {:.6e}  v = {:.6e}  w = {:.6e}  gamma = {:.6e}  (geometrically exact reference; {} deviates by |d - d_rod|/|d_rod| = {}, v {}, gamma {}; `enbeam compare` for more)",
                tr[0], tr[1], tr[2], tr[3], sol.variant, pct(e.disp_vector), pct(e.v), pct(e.gamma)
            );
        }
        Ok(r) => say!(
            "rod tip    (the rod did not converge: {})",
            r.message.unwrap_or_default()
        ),
        Err(e) => say!("rod tip    (the rod could not be solved: {e})"),
    }
    Ok(())
}

fn parse_list<T>(
    text: &str,
    key: &str,
    parse: impl Fn(&str) -> Option<T>,
    allowed: &str,
) -> anyhow::Result<Vec<T>> {
    text.split(',')
        .map(str::trim)
        .filter(|x| !x.is_empty())
        .map(|x| {
            parse(x).ok_or_else(|| anyhow!("`{key}`: `{x}` is not allowed; allowed: {allowed}"))
        })
        .collect()
}

fn compare(scene: &Path, theories: &str, sweep: &str, out: Option<&Path>) -> Result<(), Fail> {
    let sc = Scene::from_file(scene).map_err(|e| bad(e.into()))?;
    let theories = parse_list(
        theories,
        "--theories",
        enbeam::Theory::parse,
        "linear, naive, enhanced, exact, rod",
    )
    .map_err(bad)?;
    let sweep = parse_list(
        sweep,
        "--sweep",
        |x| x.parse::<f64>().ok().filter(|k| k.is_finite() && *k > 0.0),
        "positive numbers, e.g. 0.1,0.3,1,3,10",
    )
    .map_err(bad)?;
    let dir: PathBuf = out.map(Path::to_path_buf).unwrap_or_else(|| {
        sc.output_dir
            .as_ref()
            .map(|d| PathBuf::from(d).join("compare"))
            .unwrap_or_else(|| PathBuf::from("out/compare"))
    });
    ensure_writable(&dir)?;
    let name = scene.display().to_string();
    let c = enbeam::compare::compare(&sc.problem, &theories, &sweep).map_err(|e| bad(e.into()))?;
    enbeam::output::compare::write_compare(&c, &name, &dir).map_err(|e| Fail(1, e.into()))?;
    emit(&enbeam::output::compare::compare_md(&c, &name));
    say!(
        "\noutputs    {}/{{compare.json, compare.csv, compare.md, compare.svg}} ({:.2} s)",
        dir.display(),
        c.seconds
    );
    Ok(())
}

/// Creates `dir` and checks that a file can be written there, before any solve starts
/// (bad input: exit code 2).
fn ensure_writable(dir: &Path) -> Result<(), Fail> {
    let probe = dir.join(".enbeam-write-test");
    std::fs::create_dir_all(dir)
        .and_then(|()| std::fs::write(&probe, b""))
        .and_then(|()| std::fs::remove_file(&probe))
        .with_context(|| {
            format!(
                "the output directory {} cannot be written (give a writable one with --out)",
                dir.display()
            )
        })
        .map_err(bad)
}

fn solve(scene: Option<&Path>, out: Option<&Path>, repeat: Option<usize>) -> Result<(), Fail> {
    if let Some(n) = repeat {
        if !(1..=MAX_REPEAT).contains(&n) {
            return Err(bad(anyhow!(
                "--repeat {n}: the number of repeated solves must be 1 to {MAX_REPEAT}"
            )));
        }
    }
    let sc = match scene {
        Some(p) => Scene::from_file(p).map_err(|e| bad(e.into()))?,
        None => Scene::parse(DEFAULT_SCENE).map_err(|e| bad(e.into()))?,
    };
    let dir: PathBuf = out
        .map(Path::to_path_buf)
        .or_else(|| sc.output_dir.as_ref().map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("out"));
    ensure_writable(&dir)?;
    if matches!(
        sc.problem.analysis,
        enbeam::Analysis::Dynamic { .. } | enbeam::Analysis::Static { .. }
    ) {
        catch_sigint();
    }
    let sol = match enbeam::solve::solve_with(
        &sc.problem,
        enbeam::solve::SolveOptions { progress: true },
    ) {
        Ok(s) => s,
        Err(e @ enbeam::Error::Invalid(_)) | Err(e @ enbeam::Error::UnknownVariant { .. }) => {
            return Err(bad(e.into()))
        }
        Err(e) => return Err(Fail(1, e.into())),
    };
    let mut sol = sol;
    if let Some(n) = repeat {
        if sol.converged {
            sol.timings.repeat = Some(repeat_solves(&sc.problem, &sol, n).map_err(|e| Fail(1, e))?);
        } else {
            say!("repeat     skipped: the first solve did not converge");
        }
    }
    print_summary(&sol);
    enbeam::output::write_all(&sol, &dir).map_err(|e| Fail(1, e.into()))?;
    say!(
        "outputs    {}/{{summary.json, fields.csv, beam.vtk, plot.png, plot.svg}}",
        dir.display()
    );
    if !sol.converged {
        return Err(Fail(
            1,
            anyhow!(
                "{} (written to {})",
                sol.message.clone().unwrap_or_default(),
                dir.display()
            ),
        ));
    }
    Ok(())
}

/// Largest `--repeat`.
const MAX_REPEAT: usize = 100_000;

/// Solves `p` `n` more times in this process and returns the timings of the repeats. Every
/// repeat must reproduce the first solve's state bit for bit (the solver is deterministic);
/// a difference is an error rather than a benchmark of something else.
fn repeat_solves(
    p: &enbeam::Problem,
    first: &enbeam::Solution,
    n: usize,
) -> anyhow::Result<enbeam::solution::RepeatTimings> {
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (mut tot, mut asm, mut lin, mut refi) = (vec![], vec![], vec![], vec![]);
    for i in 0..n {
        if enbeam::solve::dynamics::interrupt_requested() {
            anyhow::bail!("--repeat: interrupted by SIGINT/Ctrl-C after {i} repeats");
        }
        let s = enbeam::solve::solve(p).context("--repeat: a repeated solve failed")?;
        if s.q != first.q {
            anyhow::bail!(
                "--repeat: repeat {} did not reproduce the first solve's state",
                i + 1
            );
        }
        tot.push(s.timings.total);
        asm.push(s.timings.assembly);
        lin.push(s.timings.linear);
        refi.push(s.timings.refinement);
    }
    let total_min = tot.iter().copied().fold(f64::INFINITY, f64::min);
    Ok(enbeam::solution::RepeatTimings {
        solves: n,
        total_median: med(&mut tot),
        total_min,
        assembly_median: med(&mut asm),
        linear_median: med(&mut lin),
        refinement_median: med(&mut refi),
    })
}

/// Ctrl-C during a time integration: the first SIGINT only asks the time loop to stop
/// ([`enbeam::solve::dynamics::request_interrupt`]), so the last converged state is written
/// like any non-converged run (`converged: false`, message "interrupted by SIGINT/Ctrl-C ...",
/// exit code 1). The handler is one-shot (`SA_RESETHAND`): a second Ctrl-C terminates at once.
/// The static load-step loop polls the flag too; modal and stability analyses keep the
/// default action.
#[cfg(unix)]
fn catch_sigint() {
    extern "C" fn on_sigint(_: libc::c_int) {
        // an atomic store only: async-signal-safe
        enbeam::solve::dynamics::request_interrupt();
    }
    let handler: extern "C" fn(libc::c_int) = on_sigint;
    // SAFETY: `sa` is fully initialised (zeroed, then the handler, flags and an empty mask)
    // before `sigaction` reads it; the handler does nothing but an atomic store.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = handler as libc::sighandler_t;
        sa.sa_flags = libc::SA_RESETHAND | libc::SA_RESTART;
        libc::sigemptyset(&mut sa.sa_mask);
        if libc::sigaction(libc::SIGINT, &sa, std::ptr::null_mut()) != 0 {
            eprintln!("warning: no SIGINT handler (Ctrl-C will end the run without output)");
        }
    }
}

/// No signal handling outside unix: Ctrl-C keeps its default action.
#[cfg(not(unix))]
fn catch_sigint() {}

/// The build script's report of its last regeneration (timings; see codegen/README.md).
const BUILD_REPORT: &str = enbeam::BUILD_REPORT;

/// The timing lines of the build report; a report that does not parse is said so, not hidden.
fn build_report_summary() -> String {
    let report: serde_json::Value = match serde_json::from_str(BUILD_REPORT) {
        Ok(v) => v,
        Err(e) => return format!("build report unreadable ({e})"),
    };
    let secs = |k: &str| report.get(k).and_then(|v| v.as_f64());
    match (secs("generate_seconds"), secs("build_seconds")) {
        (Some(g), Some(b)) => format!(
            "derive + emit of every variant in kernels.toml: {g:.3} s (whole build script {b:.3} s), measured by the last build that regenerated generated/"
        ),
        _ => "build report has no timings".to_string(),
    }
}

fn kernels_list() {
    say!("{}", build_report_summary());
    say!("{:<24} {:<8} {:<7} {:<7} {:>10} {:>10} {:>6} {:>5} {:>5} {:>5}  jets / inertia jets / aliases", "variant", "theory", "fields", "inertia", "ops before", "ops after", "nnz_t", "nnz_m", "nnz_g", "nnz_k");
    for k in enbeam::generated::KERNELS {
        let i = k.info();
        let ops =
            |o: &enbeam::kernel::OpCounts| o.adds + o.muls + o.divs + o.sqrts + o.transcendental;
        say!(
            "{:<24} {:<8} {:<7} {:<7} {:>10} {:>10} {:>6} {:>5} {:>5} {:>5}  [{}] / [{}] / [{}]",
            i.name,
            i.theory,
            i.fields,
            if i.dynamic { "dynamic" } else { "static" },
            ops(&i.ops_before),
            ops(&i.ops_after),
            i.tangent_pattern.len(),
            i.mass_pattern.len(),
            i.gyro_pattern.len(),
            i.inertia_stiffness_pattern.len(),
            i.jets.join(", "),
            i.inertia_jets.join(", "),
            i.aliases.join(", ")
        );
        say!(
            "{:<24} ops before: {} add {} mul {} div {} sqrt {} transc; after: {} add {} mul {} div {} sqrt {} transc; source {}",
            "",
            i.ops_before.adds,
            i.ops_before.muls,
            i.ops_before.divs,
            i.ops_before.sqrts,
            i.ops_before.transcendental,
            i.ops_after.adds,
            i.ops_after.muls,
            i.ops_after.divs,
            i.ops_after.sqrts,
            i.ops_after.transcendental,
            i.source_hash
        );
    }
}

const THEORIES: [&str; 5] = ["enhanced", "naive", "linear", "exact", "rod"];

fn check_theory(t: &str) -> anyhow::Result<()> {
    if !THEORIES.contains(&t) {
        bail!(
            "`--theory {t}` is not allowed; allowed values: {}",
            THEORIES.join(", ")
        );
    }
    Ok(())
}

fn num(v: Option<&Value>, key: &str) -> anyhow::Result<f64> {
    let v = v.ok_or_else(|| anyhow!("missing key `{key}`"))?;
    let x = v
        .as_f64()
        .ok_or_else(|| anyhow!("`{key}` must be a number, found {v}"))?;
    if !x.is_finite() {
        bail!("`{key}` must be a finite number, found {x}");
    }
    Ok(x)
}

/// An unknown key (a typo, or a 3d jet given to the planar kernel) is an error, not ignored.
fn only_keys(
    obj: &serde_json::Map<String, Value>,
    prefix: &str,
    allowed: &[&str],
) -> anyhow::Result<()> {
    match obj.keys().find(|k| !allowed.contains(&k.as_str())) {
        Some(k) => bail!(
            "unknown key `{prefix}{k}`; allowed keys here: {}",
            allowed.join(", ")
        ),
        None => Ok(()),
    }
}

fn eval(theory: &str, planar: bool, input: &Path, want_tangent: bool) -> anyhow::Result<()> {
    check_theory(theory)?;
    let name = format!("{theory}_{}_static", if planar { "planar" } else { "3d" });
    let kernel: &dyn PointKernel = enbeam::problem::find_kernel(&name)?;
    let text =
        std::fs::read_to_string(input).with_context(|| format!("reading {}", input.display()))?;
    let v: Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: invalid JSON", input.display()))?;
    let obj = v.as_object().ok_or_else(|| {
        anyhow!("the input must be a JSON object with keys `section` and `states`")
    })?;
    only_keys(obj, "", &["section", "states"])?;
    let sec = obj
        .get("section")
        .ok_or_else(|| anyhow!("missing key `section`"))?;
    let sec = sec
        .as_object()
        .ok_or_else(|| anyhow!("`section` must be an object"))?;
    only_keys(sec, "section.", &["E", "G", "A", "Iy", "Iz", "J", "rho"])?;
    let positive = |v: Option<&Value>, key: &str| -> anyhow::Result<f64> {
        let x = num(v, key)?;
        if x <= 0.0 {
            bail!("`{key}` must be a positive number, found {x}");
        }
        Ok(x)
    };
    let c = enbeam::kernel::SectionConstants {
        e: positive(sec.get("E"), "section.E")?,
        g: positive(sec.get("G"), "section.G")?,
        a: positive(sec.get("A"), "section.A")?,
        iy: positive(sec.get("Iy"), "section.Iy")?,
        iz: positive(sec.get("Iz"), "section.Iz")?,
        rho: match sec.get("rho") {
            Some(x) => num(Some(x), "section.rho")?,
            None => 0.0,
        },
    };
    // `J` (optional, as in a scene): the kernels see `G J / (Iy + Iz)` (`Section::constants`).
    let c = match sec.get("J") {
        Some(j) => {
            let j = positive(Some(j), "section.J")?;
            if j > (c.iy + c.iz) * (1.0 + 1e-12) {
                bail!(
                    "`section.J` = {j:e} exceeds `section.Iy` + `section.Iz` = {:e}: the St-Venant torsion constant is at most the polar moment",
                    c.iy + c.iz
                );
            }
            enbeam::Section {
                e: c.e,
                g: c.g,
                rho: c.rho,
                a: c.a,
                iy: c.iy,
                iz: c.iz,
                j: Some(j),
            }
            .constants()
        }
        None => c,
    };
    let states = obj
        .get("states")
        .ok_or_else(|| anyhow!("missing key `states`"))?;
    let states = states
        .as_array()
        .ok_or_else(|| anyhow!("`states` must be an array"))?;
    let info = kernel.info();
    let nj = info.jets.len();
    let mut stress = vec![];
    let mut tangent = vec![];
    for (i, s) in states.iter().enumerate() {
        let so = s
            .as_object()
            .ok_or_else(|| anyhow!("`states[{i}]` must be an object"))?;
        only_keys(so, &format!("states[{i}]."), info.jets)?;
        let q = info
            .jets
            .iter()
            .map(|j| num(so.get(*j), &format!("states[{i}].{j}")))
            .collect::<anyhow::Result<Vec<f64>>>()?;
        if theory == "rod" {
            // The rod's admissible domain is its Euler-angle chart, not 1 + u1 > 0.
            let (p, v1) = (1.0 + q[0], q[2]);
            let w1 = if planar { 0.0 } else { q[4] };
            let r2 = p * p + v1 * v1;
            if !enbeam::assembly::rod_chart_regular(p, v1, w1) {
                bail!("`states[{i}]` is inadmissible for the rod: (1 + u1)^2 + v1^2 = {r2:e} must exceed {:e} (1 + e)^2 (the Euler-angle chart is singular where the tangent points along +-z)", enbeam::assembly::ROD_CHART_LIMIT);
            }
        } else if q[0] <= -1.0 {
            bail!(
                "`states[{i}].u1` = {} is inadmissible: 1 + u1 must be > 0",
                q[0]
            );
        }
        let mut n = vec![0.0; nj];
        let mut t = vec![0.0; info.tangent_pattern.len()];
        kernel.stress_tangent(&q, &c, &mut n, &mut t);
        if n.iter().chain(&t).any(|x| !x.is_finite()) {
            bail!("`states[{i}]`: the kernel returned a non-finite value (the `section` constants and the state overflow; rescale the units)");
        }
        let mut dense = vec![vec![0.0; nj]; nj];
        for (k, &(r, cc)) in info.tangent_pattern.iter().enumerate() {
            dense[r as usize][cc as usize] = t[k];
        }
        stress.push(n);
        tangent.push(dense);
    }
    let mut out = json!({"theory": theory, "jets": info.jets, "stress": stress});
    if want_tangent {
        out["tangent"] = json!(tangent);
    }
    say!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

fn equations(theory: &str, planar: bool, format: Format) -> anyhow::Result<()> {
    check_theory(theory)?;
    let fields = if planar { "planar" } else { "3d" };
    let select = || -> anyhow::Result<Value> {
        let all: Value = serde_json::from_str(EQUATIONS_JSON)
            .context("generated/equations.json is not valid JSON")?;
        let arr = all
            .as_array()
            .ok_or_else(|| anyhow!("generated/equations.json must be an array"))?;
        let planar_alias = |t: &str| {
            if planar && t == "naive" {
                "enhanced"
            } else {
                t
            }
            .to_string()
        };
        arr.iter()
            .find(|o| o["fields"] == fields && (o["theory"] == theory || (planar && planar_alias(o["theory"].as_str().unwrap_or("")) == planar_alias(theory))))
            .cloned()
            .ok_or_else(|| anyhow!("generated/equations.json has no entry for theory = {theory}, fields = {fields} (it is a placeholder until the derivation writes it)"))
    };
    match format {
        Format::Json => say!("{}", serde_json::to_string_pretty(&select()?)?),
        Format::Text => {
            let o = select()?;
            say!("# {theory} ({fields})");
            for group in ["stress", "inertia", "strong"] {
                if let Some(m) = o[group].as_object() {
                    say!("## {group}");
                    for (k, v) in m {
                        say!(
                            "{k} = {}",
                            v.as_str()
                                .map(str::to_string)
                                .unwrap_or_else(|| v.to_string())
                        );
                    }
                }
            }
        }
        Format::Latex => {
            let begin = format!("%% begin: {theory}_{fields}");
            let end = format!("%% end: {theory}_{fields}");
            match (EQUATIONS_TEX.find(&begin), EQUATIONS_TEX.find(&end)) {
                (Some(a), Some(b)) if b > a => say!("{}", &EQUATIONS_TEX[a..b + end.len()]),
                _ => emit(EQUATIONS_TEX),
            }
        }
    }
    Ok(())
}
