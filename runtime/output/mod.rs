//! Output files: `summary.json`, `fields.csv`, `beam.vtk` (ParaView), `plot.png` and
//! `plot.svg` (the same figure).

pub mod compare;
pub mod modes;
pub mod plot;

use std::path::Path;

use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::solution::Solution;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |cause| Error::Io {
        path: path.display().to_string(),
        cause,
    }
}

/// Writes `text` to `path` through a temporary file in the same directory and a rename, so
/// an interrupted run never leaves a half-written file under the final name.
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    write_atomic_bytes(path, text.as_bytes())
}

/// [`write_atomic`] for bytes (`plot.png`).
///
/// The temporary file is `.<name>.<pid>.tmp` (two processes writing the same directory do not
/// share one) and is removed again when the write or the rename fails, so no error leaves it
/// behind. (A SIGINT does not stop a write: the CLI's handler only sets a flag, see
/// [`crate::solve::dynamics::request_interrupt`]; a second Ctrl-C or SIGKILL during a write
/// can leave the hidden temporary file, never a truncated file under the final name.)
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let done = std::fs::write(&tmp, bytes)
        .map_err(io(&tmp))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(io(path)));
    if done.is_err() {
        // best effort: the error being returned is the one that matters
        let _ = std::fs::remove_file(&tmp);
    }
    done
}

/// Sample points of `fields.csv` and `beam.vtk`: every node and the element midpoints
/// (thinned evenly beyond 20001 points).
pub fn samples(sol: &Solution) -> Vec<f64> {
    let nodes = &sol.disc.space.nodes;
    let mut s = vec![];
    for w in nodes.windows(2) {
        s.push(w[0]);
        s.push(0.5 * (w[0] + w[1]));
    }
    s.push(*nodes.last().expect("nodes"));
    if s.len() > 20001 {
        let step = s.len() / 10000;
        let last = *s.last().expect("nonempty");
        s = s.into_iter().step_by(step).collect();
        if *s.last().expect("nonempty") != last {
            s.push(last);
        }
    }
    s
}

/// The summary as JSON.
pub fn summary(sol: &Solution) -> Value {
    let steps: Vec<Value> = sol
        .steps
        .iter()
        .map(|s| json!({"at": s.at, "iterations": s.iterations, "residuals": s.residuals, "increments": s.increments, "converged": s.converged, "stagnated": s.stagnated, "failure": s.failure, "residual_only_checks": s.residual_only_checks, "accelerated": s.accelerated, "chord": s.chord, "refinements": s.refinements, "refinements_rejected": s.refinements_rejected, "refinements_gmres": s.refinements_gmres}))
        .collect();
    let eig: Vec<Value> = sol
        .modes
        .iter()
        .map(|m| json!({"lambda": [m.eigenvalue.0, m.eigenvalue.1], "omega": [m.omega.0, m.omega.1], "kind": m.kind.name()}))
        .collect();
    let info = sol.disc.kernel.info();
    let tip_hist: Vec<Value> = if sol.history.len() > 2000 {
        let step = sol.history.len() / 1000;
        sol.history
            .iter()
            .step_by(step)
            .map(|h| json!([h.t, h.tip]))
            .collect()
    } else {
        sol.history.iter().map(|h| json!([h.t, h.tip])).collect()
    };
    json!({
        "variant": sol.variant,
        "theory": info.theory,
        "fields": info.fields,
        "analysis": sol.analysis,
        "converged": sol.converged,
        "message": sol.message,
        "tip": sol.tip(),
        "load_factor": sol.load_factor,
        "elements": sol.disc.space.n_elements(),
        "basis": format!("{:?}", sol.disc.space.kind),
        "dofs": sol.disc.ndof,
        "free_dofs": sol.disc.nfree(),
        "criterion": sol.criterion,
        "newton": {"total_iterations": sol.newton_iterations(), "steps": steps},
        "frequencies": sol.frequencies(),
        "critical": sol.critical.map(|c| json!({"load_factor": c.load_factor, "kind": c.kind.name()})),
        "eigenvalues": eig,
        "tip_history": tip_hist,
        "validity": {
            "max_rotation": sol.validity.max_rotation,
            "axial_to_euler": sol.validity.axial_to_euler,
            "tip_to_length": sol.validity.tip_to_length,
            "warnings": sol.validity.warnings,
        },
        "error_estimate": sol.error_estimate.as_ref().map(|e| e.to_json()),
        "timings": timings(&sol.timings),
    })
}

/// The `timings` object of summary.json: `setup_s`, `assembly_s`, `linear_s`, `total_s`,
/// `refinement_s` (the part of `linear_s` spent refining at the round-off floor), and with
/// `enbeam solve --repeat N` also `repeat` = `{solves, total_s_median, total_s_min,
/// assembly_s_median, linear_s_median, refinement_s_median}`.
fn timings(t: &crate::solution::Timings) -> serde_json::Value {
    let mut v = json!({"setup_s": t.setup, "assembly_s": t.assembly, "linear_s": t.linear, "total_s": t.total, "refinement_s": t.refinement});
    if let Some(r) = &t.repeat {
        v["repeat"] = json!({
            "solves": r.solves,
            "total_s_median": r.total_median,
            "total_s_min": r.total_min,
            "assembly_s_median": r.assembly_median,
            "linear_s_median": r.linear_median,
            "refinement_s_median": r.refinement_median,
        });
    }
    v
}

/// Writes `summary.json`, `fields.csv`, `beam.vtk`, `plot.png` and `plot.svg` into `dir`
/// (created).
pub fn write_all(sol: &Solution, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let text = serde_json::to_string_pretty(&summary(sol))
        .map_err(|e| Error::Invalid(format!("summary: {e}")))?;
    write_atomic(&dir.join("summary.json"), &(text + "\n"))?;
    write_atomic(&dir.join("fields.csv"), &fields_csv(sol))?;
    write_atomic(&dir.join("beam.vtk"), &vtk(sol))?;
    let p = dir.join("plot.png");
    plot::plot_solution(sol, &p)?;
    Ok(())
}

/// `s, u, v, w, gamma, e, kappa_x, kappa_y, kappa_z, N, Mx, My, Mz` (zero orientation:
/// `e = u'`, `kappa = (gamma', -w''/p, v''/p)`).
///
/// Modal runs append four columns per computed mode `k = 1, 2, ..`: `modek_u, modek_v,
/// modek_w, modek_gamma`, the mode shape normalised so that its largest displacement
/// component over these sample points is `+1` (a pure torsion mode: its largest twist; see
/// [`modes`]), written with round-trip precision. Other analyses: the 13 columns only.
pub fn fields_csv(sol: &Solution) -> String {
    let ss = samples(sol);
    let shapes = mode_shapes(sol, &ss);
    let mut out = String::from("s,u,v,w,gamma,e,kappa_x,kappa_y,kappa_z,N,Mx,My,Mz");
    for k in 1..=shapes.len() {
        out.push_str(&format!(",mode{k}_u,mode{k}_v,mode{k}_w,mode{k}_gamma"));
    }
    out.push('\n');
    for (i, &s) in ss.iter().enumerate() {
        let d = sol.derivatives_at(s);
        let p = 1.0 + d[0][1];
        let r = sol.resultants_at(s);
        out.push_str(&format!(
            "{s:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
            d[0][0],
            d[1][0],
            d[2][0],
            d[3][0],
            d[0][1],
            d[3][1],
            -d[2][2] / p,
            d[1][2] / p,
            r.axial,
            r.torque,
            r.my,
            r.mz
        ));
        for m in &shapes {
            let [u, v, w, g] = m[i];
            out.push_str(&format!(",{u:e},{v:e},{w:e},{g:e}"));
        }
        out.push('\n');
    }
    out
}

/// The normalised shapes ([`modes::normalised`]) of every computed mode at `ss`, for modal
/// runs; empty for the other analyses.
fn mode_shapes(sol: &Solution, ss: &[f64]) -> Vec<Vec<[f64; 4]>> {
    if sol.analysis != "modal" {
        return vec![];
    }
    (0..sol.modes.len())
        .map(|k| modes::normalised(sol, k, ss))
        .collect()
}

/// Legacy VTK polyline of the deformed centre line with point data. Modal runs add, per
/// computed mode, the vector array `mode_<k>_omega_<omega in rad/s>` (its `u, v, w`) and the
/// scalar `mode_<k>_twist`, normalised as in `fields.csv`.
pub fn vtk(sol: &Solution) -> String {
    let ss = samples(sol);
    let n = ss.len();
    let mut out = format!("# vtk DataFile Version 3.0\nenbeam {} deformed centre line\nASCII\nDATASET POLYDATA\nPOINTS {n} double\n", sol.variant);
    let mut disp = String::new();
    let mut twist = String::new();
    for &s in &ss {
        let f = sol.fields_at(s);
        out.push_str(&format!("{:.9e} {:.9e} {:.9e}\n", s + f[0], f[1], f[2]));
        disp.push_str(&format!("{:.9e} {:.9e} {:.9e}\n", f[0], f[1], f[2]));
        twist.push_str(&format!("{:.9e}\n", f[3]));
    }
    out.push_str(&format!("LINES 1 {}\n{n}", n + 1));
    for i in 0..n {
        out.push_str(&format!(" {i}"));
    }
    out.push_str(&format!("\nPOINT_DATA {n}\nVECTORS displacement double\n{disp}SCALARS twist double 1\nLOOKUP_TABLE default\n{twist}"));
    for (k, m) in mode_shapes(sol, &ss).iter().enumerate() {
        out.push_str(&format!("VECTORS {} double\n", modes::vtk_name(sol, k)));
        for [u, v, w, _] in m {
            out.push_str(&format!("{u:.9e} {v:.9e} {w:.9e}\n"));
        }
        out.push_str(&format!(
            "SCALARS mode_{}_twist double 1\nLOOKUP_TABLE default\n",
            k + 1
        ));
        for [.., g] in m {
            out.push_str(&format!("{g:.9e}\n"));
        }
    }
    out
}
