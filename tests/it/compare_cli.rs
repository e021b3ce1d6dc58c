//! `enbeam compare`, the rod line of the default run, and the validity warnings, through
//! the CLI as a user meets them.

use std::process::Command;

use serde_json::Value;

fn enbeam() -> Command {
    Command::new(env!("CARGO_BIN_EXE_enbeam"))
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("enbeam-cmp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("tmp dir");
    d
}

fn read_json(p: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).expect("read")).expect("json")
}

#[test]
fn compare_writes_the_schema_and_errors_scale_with_the_neglected_terms() {
    let d = tmp("default");
    let out = enbeam()
        .args([
            "compare",
            "scenes/default.toml",
            "--theories",
            "linear,enhanced,rod",
            "--sweep",
            "0.01,0.1",
            "--out",
        ])
        .arg(&d)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["compare.json", "compare.csv", "compare.md", "compare.svg"] {
        assert!(d.join(f).exists(), "{f}");
    }
    let j = read_json(&d.join("compare.json"));
    assert_eq!(j["reference"], "rod");
    let rows = j["results"].as_array().expect("results");
    assert_eq!(rows.len(), 6);
    let row = |t: &str, k: f64| {
        rows.iter()
            .find(|r| r["theory"] == t && r["load_factor"].as_f64() == Some(k))
            .unwrap_or_else(|| panic!("row {t} {k}"))
    };
    for r in rows {
        assert_eq!(r["converged"], true, "{r}");
        assert_eq!(r["tip"].as_array().expect("tip").len(), 4);
        for q in ["u", "v", "w", "gamma", "disp_vector"] {
            assert!(r["error"].get(q).is_some(), "error.{q} missing in {r}");
        }
    }
    for k in [0.01, 0.1] {
        // The reference against itself: exactly zero.
        assert_eq!(row("rod", k)["error"]["disp_vector"].as_f64(), Some(0.0));
    }
    let e = |t: &str, k: f64, q: &str| row(t, k)["error"][q].as_f64().expect("defined");
    // The linear theory neglects the rod's shortening u ~ k^2 against w ~ k: its
    // displacement-vector error grows like k (ratio 10 for a tenfold load, up to O(k) of
    // the next order: within 5 %), its w error like k^2 (ratio 100, within 10 %).
    let r1 = e("linear", 0.1, "disp_vector") / e("linear", 0.01, "disp_vector");
    assert!((r1 - 10.0).abs() < 0.5, "disp ratio {r1}");
    let r2 = e("linear", 0.1, "w") / e("linear", 0.01, "w");
    assert!((r2 - 100.0).abs() < 10.0, "w ratio {r2}");
    // The linear theory has no v at all here: its v error is exactly 1.
    assert_eq!(e("linear", 0.1, "v"), 1.0);
    // The enhanced theory's v has the wrong sign against the rod: error above 1.
    assert!(e("enhanced", 0.1, "v") > 1.0);
    let csv = std::fs::read_to_string(d.join("compare.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 7);
    let svg = std::fs::read_to_string(d.join("compare.svg")).expect("svg");
    assert!(
        svg.contains("relative error against rod"),
        "axis label missing"
    );
    assert!(svg.contains("load factor"), "axis label missing");
}

#[test]
fn compare_rejects_bad_arguments_with_exit_2() {
    let d = tmp("bad");
    for args in [["--theories", "linear,bogus"], ["--sweep", "1,-3"]] {
        let out = enbeam()
            .args(["compare", "scenes/default.toml"])
            .args(args)
            .arg("--out")
            .arg(&d)
            .output()
            .expect("run");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(args[0]), "{err}");
    }
    let out = enbeam()
        .args(["compare", "scenes/modal.toml", "--out"])
        .arg(&d)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("analysis.kind"));
}

#[test]
fn default_run_prints_the_rod_tip() {
    let out = enbeam().output().expect("run");
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    let line = s
        .lines()
        .find(|l| l.starts_with("rod tip"))
        .expect("rod line");
    // The geometrically exact rod bends the default scene's tip to v = +9.2e-4 m (an
    // independent shooting solution and OpenSees agree); 20 elements give 5 digits.
    assert!(line.contains("v = 9.16"), "{line}");
}

#[test]
fn a_zero_orientation_answer_at_large_rotation_carries_a_warning() {
    let d = tmp("validity");
    let out = enbeam()
        .args(["solve", "scenes/large_deflection.toml", "--out"])
        .arg(&d)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("warning"));
    let j = read_json(&d.join("summary.json"));
    let v = &j["validity"];
    // k = P L^2 / EI = 2: the zero-orientation theory's tip slope is about the linear
    // P L^2 / (2 EI) = 1, a rotation of atan(1) (the enhanced terms change it by 1e-3).
    let rot = v["max_rotation"].as_f64().expect("max_rotation");
    assert!((rot - 1f64.atan()).abs() < 5e-3, "max_rotation {rot}");
    let w = v["warnings"].as_array().expect("warnings");
    assert!(!w.is_empty());
    assert!(w[0].as_str().expect("text").contains("rod"));
    // The rod answer of the same scene has no warning.
    let text = std::fs::read_to_string("scenes/large_deflection.toml").expect("scene");
    let scene = d.join("rod.toml");
    std::fs::write(
        &scene,
        text.replace("theory = \"enhanced\"", "theory = \"rod\""),
    )
    .expect("write");
    let out = enbeam()
        .arg("solve")
        .arg(&scene)
        .arg("--out")
        .arg(d.join("rod"))
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j = read_json(&d.join("rod").join("summary.json"));
    assert_eq!(j["validity"]["warnings"].as_array().map(Vec::len), Some(0));
}
