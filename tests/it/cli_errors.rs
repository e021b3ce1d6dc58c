//! Bad input and closed pipes at the CLI: clear messages, the documented exit codes, no panic.

use std::io::Read;
use std::process::{Command, Stdio};

fn enbeam() -> Command {
    Command::new(env!("CARGO_BIN_EXE_enbeam"))
}

#[test]
fn a_closed_pipe_ends_quietly_with_exit_0() {
    // The exact 3d equations print megabytes: far more than a pipe buffer, so the writer
    // meets the closed pipe (`enbeam equations ... | head -c 16`).
    let mut child = enbeam()
        .args(["equations", "--theory", "exact", "--format", "json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut first = [0u8; 16];
    child
        .stdout
        .take()
        .expect("stdout")
        .read_exact(&mut first)
        .expect("read");
    let out = child.wait_with_output().expect("wait");
    assert_eq!(out.status.code(), Some(0));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

#[test]
fn a_missing_scene_names_the_file_and_its_os_error_once() {
    let out = enbeam()
        .args(["solve", "no/such/scene.toml"])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no/such/scene.toml"), "{err}");
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
}

#[test]
fn an_unwritable_output_directory_is_refused_before_the_solve() {
    // A path under a regular file cannot be a directory, whoever runs the test.
    let file = std::env::temp_dir().join(format!("enbeam-cli-file-{}", std::process::id()));
    std::fs::write(&file, b"x").expect("write");
    let out = enbeam()
        .args(["solve", "scenes/default.toml", "--out"])
        .arg(file.join("out"))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot be written"), "{err}");
    // Refused before solving: nothing of the solve was printed.
    assert!(!String::from_utf8_lossy(&out.stdout).contains("converged"));
    let _ = std::fs::remove_file(&file);
}

#[test]
fn eval_refuses_non_positive_constants() {
    let dir = std::env::temp_dir().join(format!("enbeam-cli-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let input = dir.join("states.json");
    std::fs::write(
        &input,
        r#"{"section": {"E": -2.1e11, "G": 8e10, "A": 1e-4, "Iy": 1e-9, "Iz": 1e-9}, "states": [{"u1": 0, "u2": 0, "v1": 0, "v2": 0}]}"#,
    )
    .expect("write");
    let out = enbeam()
        .args(["eval", "--theory", "rod", "--planar", "--input"])
        .arg(&input)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("section.E"));
}

#[test]
fn eval_rod_refuses_the_chart_singularity() {
    let dir = std::env::temp_dir().join(format!("enbeam-cli-chart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let input = dir.join("states.json");
    // Tangent (1 + u1, v1, w1) = (0, 0, 1): along +z.
    std::fs::write(
        &input,
        r#"{"section": {"E": 2.1e11, "G": 8e10, "A": 1e-4, "Iy": 1e-9, "Iz": 1e-9}, "states": [{"u1": -1, "u2": 0, "v1": 0, "v2": 0, "w1": 1, "w2": 0, "g0": 0, "g1": 0}]}"#,
    )
    .expect("write");
    let out = enbeam()
        .args(["eval", "--theory", "rod", "--input"])
        .arg(&input)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("chart is singular"));
}
