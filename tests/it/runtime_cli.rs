//! The command-line interface: default run, solve with outputs, eval, kernels list, errors.

use std::process::Command;

fn enbeam() -> Command {
    Command::new(env!("CARGO_BIN_EXE_enbeam"))
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("enbeam-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn default_run_solves_and_exits_zero() {
    let out = enbeam().output().unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("enhanced_3d_static"), "{s}");
    assert!(s.contains("converged  true"), "{s}");
}

#[test]
fn solve_writes_outputs() {
    let d = tmp("solve");
    let out = enbeam()
        .args(["solve", "scenes/modal.toml", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "summary.json",
        "fields.csv",
        "beam.vtk",
        "plot.png",
        "plot.svg",
    ] {
        assert!(d.join(f).exists(), "{f}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["variant"], "enhanced_3d_dynamic");
    assert_eq!(v["converged"], true);
    assert_eq!(v["tip"].as_array().unwrap().len(), 4);
    let f: Vec<f64> = v["frequencies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(f.len(), 8);
    assert!(f.windows(2).all(|w| w[0] <= w[1]));
}

#[test]
fn bad_scene_names_the_key_and_exits_2() {
    let d = tmp("bad");
    let p = d.join("bad.toml");
    std::fs::write(&p, "[beam]\nlength = 1.0\n[section]\nE = 1.0\nG = 1.0\nshape = \"circle\"\nradius = 0.1\n[model]\ntheory = \"fancy\"\n").unwrap();
    let out = enbeam().arg("solve").arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("model.theory") && e.contains("\"naive\""), "{e}");
}

#[test]
fn non_convergence_exits_nonzero_and_writes_last_state() {
    let d = tmp("fail");
    let p = d.join("fail.toml");
    // a huge axial compression drives 1 + u' <= 0: inadmissible, no convergence
    std::fs::write(&p, "[beam]\nlength = 1.0\n[section]\nE = 1.0\nG = 1.0\nA = 1.0\nIy = 1.0\nIz = 1.0\n[[bc]]\nat = \"start\"\nkind = \"clamped\"\n[[load]]\nat = \"end\"\nforce = [-5.0, 0.0, 0.0]\n[analysis]\nmax_iterations = 8\n").unwrap();
    let out = enbeam()
        .arg("solve")
        .arg(&p)
        .arg("--out")
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["converged"], false);
    assert!(v["load_factor"].as_f64().unwrap() < 1.0);
    assert!(v["message"].as_str().unwrap().contains("no convergence"));
}

#[test]
fn eval_prints_stress_and_tangent() {
    let d = tmp("eval");
    let p = d.join("states.json");
    std::fs::write(&p, r#"{"section": {"E": 2.0, "G": 1.0, "A": 3.0, "Iy": 0.5, "Iz": 0.25}, "states": [{"u1": 0.1, "u2": 0.2, "v1": 0.0, "v2": 0.3, "w1": 0.0, "w2": -0.4, "g0": 0.0, "g1": 0.5}]}"#).unwrap();
    let out = enbeam()
        .args(["eval", "--theory", "linear", "--tangent", "--input"])
        .arg(&p)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["theory"], "linear");
    assert_eq!(v["jets"].as_array().unwrap().len(), 8);
    // linear: N_u1 = E A u1 = 0.6 (exact in binary to 1 ulp), N_g1 = G (Iy + Iz) g1 = 0.375
    let n = v["stress"][0].as_array().unwrap();
    assert!((n[0].as_f64().unwrap() - 0.6).abs() < 1e-15);
    assert!((n[7].as_f64().unwrap() - 0.375).abs() < 1e-15);
    assert!((v["tangent"][0][0][0].as_f64().unwrap() - 6.0).abs() < 1e-15);
    // a missing key is named, exit code 2
    std::fs::write(
        &p,
        r#"{"section": {"E": 2.0, "G": 1.0, "A": 3.0, "Iy": 0.5}, "states": []}"#,
    )
    .unwrap();
    let out = enbeam()
        .args(["eval", "--theory", "linear", "--input"])
        .arg(&p)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("section.Iz"));
    let out = enbeam()
        .args(["eval", "--theory", "bogus", "--input"])
        .arg(&p)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn kernels_list_shows_every_variant() {
    let out = enbeam().args(["kernels", "list"]).output().unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    for k in enbeam::generated::KERNELS {
        assert!(s.contains(k.info().name));
    }
}

#[test]
fn equations_prints_latex_and_rejects_unknown_theory() {
    let out = enbeam()
        .args(["equations", "--format", "latex"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("\\documentclass")
            || String::from_utf8_lossy(&out.stdout).contains("%% begin")
    );
    let out = enbeam()
        .args(["equations", "--theory", "bogus"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("allowed values"));
}

/// `enbeam solve --repeat N`: the scene solved N more times in the process, the warm timings
/// in summary.json `timings.repeat` (an extension of the schema: the other keys unchanged),
/// the outputs those of the first solve; out-of-range N is a usage error naming the range.
#[test]
fn solve_repeat_reports_warm_timings() {
    let d = tmp("repeat");
    let out = enbeam()
        .args(["solve", "scenes/default.toml", "--repeat", "5", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let t = &v["timings"];
    for k in ["setup_s", "assembly_s", "linear_s", "total_s"] {
        assert!(t[k].as_f64().is_some_and(|x| x > 0.0), "{k}: {t}");
    }
    let r = &t["repeat"];
    assert_eq!(r["solves"], 5);
    let med = r["total_s_median"].as_f64().unwrap();
    let min = r["total_s_min"].as_f64().unwrap();
    assert!(min > 0.0 && min <= med, "{r}");
    for k in ["assembly_s_median", "linear_s_median"] {
        assert!(
            r[k].as_f64().is_some_and(|x| x > 0.0 && x <= med),
            "{k}: {r}"
        );
    }
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("repeat     5 solves in this process"), "{s}");
    // Without the flag there is no `repeat` key.
    let d2 = tmp("norepeat");
    let out = enbeam()
        .args(["solve", "scenes/default.toml", "--out"])
        .arg(&d2)
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d2.join("summary.json")).unwrap()).unwrap();
    assert!(v["timings"].get("repeat").is_none(), "{}", v["timings"]);
    for bad in ["0", "100001"] {
        let out = enbeam()
            .args(["solve", "scenes/default.toml", "--repeat", bad, "--out"])
            .arg(&d2)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "--repeat {bad}");
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains("--repeat") && e.contains("1 to 100000"), "{e}");
    }
}
