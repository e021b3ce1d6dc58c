//! Ctrl-C (SIGINT) during a dynamic `enbeam solve`: the run stops at the next time step, writes
//! the last converged state completely (every file parses, `converged: false`, the message
//! says it was interrupted), exits with code 1 (README's "no convergence" code) and leaves no
//! temporary file.
#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A dynamic scene of 10^6 steps (minutes of work): it cannot finish before the signal.
const SCENE: &str = r#"
[beam]
length = 1.0
[section]
E = 2.1e11
G = 8.1e10
rho = 7850.0
shape = "circle"
radius = 0.01
[mesh]
elements = 8
[model]
theory = "enhanced"
[[bc]]
at = "start"
kind = "clamped"
[[load]]
at = "end"
force = [0.0, -20.0, 0.0]
[analysis]
kind = "dynamic"
dt = 1e-6
t_end = 1.0
rho_inf = 0.9
initial = "rest"
"#;

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("enbeam_interrupt_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Whether process `pid` has a handler installed for SIGINT (Linux: the `SigCgt` mask of
/// /proc/PID/status, bit SIGINT - 1). `None` where /proc does not say.
fn catches_sigint(pid: u32) -> Option<bool> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let mask = status.lines().find_map(|l| l.strip_prefix("SigCgt:"))?;
    let bits = u64::from_str_radix(mask.trim(), 16).ok()?;
    Some(bits & (1 << (libc::SIGINT - 1)) != 0)
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn sigint_stops_a_dynamic_run_and_writes_complete_outputs() {
    let dir = scratch();
    let scene = dir.join("long.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_enbeam"))
        .arg("solve")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    // Wait until the handler is installed (it is, right before the solve starts); a signal
    // before that would take the default action, which is not what is tested. Then let the
    // time loop run a little. Where /proc is unavailable, a fixed wait stands in.
    let start = Instant::now();
    loop {
        match catches_sigint(pid) {
            Some(true) => break,
            Some(false) => {}
            None => {
                std::thread::sleep(Duration::from_secs(2));
                break;
            }
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "enbeam ended before the signal"
        );
        // a hang guard, not a timed assertion: the handler is installed within milliseconds
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no SIGINT handler after 120 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(300));
    // SAFETY: plain kill(2) of our own child, which has not been reaped yet.
    let rc = unsafe { libc::kill(pid as libc::pid_t, libc::SIGINT) };
    assert_eq!(rc, 0, "kill failed");
    // The loop stops at its next step (microseconds); writing the outputs takes well under a
    // second. If the signal were ignored the run would take minutes: kill it after 120 s so
    // that the test fails instead of hanging.
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("enbeam did not stop within 120 s of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(
        status.code(),
        Some(1),
        "exit status {status:?}, stderr: {stderr}"
    );
    assert!(
        stderr.contains("interrupted by SIGINT/Ctrl-C"),
        "stderr: {stderr}"
    );

    // Every file is complete, and nothing else (no temporary file) is there.
    let names = files(&out);
    assert_eq!(
        names,
        [
            "beam.vtk",
            "fields.csv",
            "plot.png",
            "plot.svg",
            "summary.json"
        ],
        "files in the output directory"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
            .expect("summary.json parses");
    assert_eq!(summary["converged"], serde_json::Value::Bool(false));
    let message = summary["message"].as_str().expect("message");
    assert!(
        message.starts_with("interrupted by SIGINT/Ctrl-C"),
        "{message}"
    );
    let hist = summary["tip_history"].as_array().expect("tip_history");
    assert!(!hist.is_empty());
    let t_last = hist.last().unwrap()[0].as_f64().unwrap();
    assert!(t_last < 1.0, "the run was not cut short: t = {t_last}");
    let csv = std::fs::read_to_string(out.join("fields.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    let width = rows[0].split(',').count();
    assert_eq!(width, 13, "{}", rows[0]);
    assert!(rows.len() > 2);
    for r in &rows[1..] {
        assert_eq!(r.split(',').count(), width, "row {r}");
        for x in r.split(',') {
            x.parse::<f64>().expect("a number");
        }
    }
    let vtk = std::fs::read_to_string(out.join("beam.vtk")).unwrap();
    assert!(vtk.starts_with("# vtk DataFile") && vtk.contains("SCALARS twist double 1"));
    let png = std::fs::read(out.join("plot.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.ends_with(b"IEND\xaeB`\x82"));
    let svg = std::fs::read_to_string(out.join("plot.svg")).unwrap();
    assert!(svg.trim_end().ends_with("</svg>"));
    let _ = std::fs::remove_dir_all(&dir);
}
