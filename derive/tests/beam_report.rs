//! The generated equations: JSON schema, symbols, determinism (byte-identical, also from a
//! fresh store in another thread), and the LaTeX document compiles with pdflatex (if
//! installed). SymPy's reading of the JSON is checked by checks/test_equations_sympy.py (run by
//! CI with `checks/run.sh --require`, where sympy is always present).

#![allow(clippy::needless_range_loop)] // index loops over 3x3 matrices and parallel arrays read like the math

use enbeam_derive::beam::{equations_json, equations_latex};
use std::process::Command;

const ALLOWED: [&str; 45] = [
    "u1", "u2", "u3", "u4", "v1", "v2", "v3", "v4", "w1", "w2", "w3", "w4", "g0", "g1", "g2",
    "u_tt", "v_tt", "w_tt", "u1_t", "u1_tt", "v1_t", "v1_tt", "w1_t", "w1_tt", "g0_t", "g0_tt",
    "u2_t", "u2_tt", "v2_t", "v2_tt", "w2_t", "w2_tt", "g1_t", "g1_tt", "E", "G", "A", "Iy", "Iz",
    "rho", "g", "sqrt", "sin", "cos", "D",
];

fn identifiers(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for ch in s.chars() {
        if ch.is_ascii_alphanumeric() || ch == '_' {
            cur.push(ch);
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out.into_iter()
        .filter(|t| !t.chars().next().unwrap().is_ascii_digit())
        .collect()
}

#[test]
fn json_schema_symbols_and_determinism() {
    let a = equations_json();
    let b = equations_json();
    assert_eq!(a, b, "byte-identical on re-derivation");
    let c = std::thread::spawn(equations_json).join().unwrap();
    assert_eq!(a, c, "byte-identical from a fresh store");
    assert!(a.starts_with("[\n") && a.ends_with("]\n"));
    assert_eq!(a.matches("\"theory\"").count(), 10);
    for t in ["enhanced", "naive", "linear", "exact", "rod"] {
        for f in ["3d", "planar"] {
            assert!(
                a.contains(&format!("\"theory\": \"{t}\",\n    \"fields\": \"{f}\"")),
                "{t} {f}"
            );
        }
    }
    // Every value is an expression in the allowed jets and constants: no `p`, no stray
    // symbol.
    for line in a.lines() {
        let line = line.trim();
        if let Some((k, v)) = line.split_once("\": \"") {
            let key = k.trim_start_matches('"');
            if ["theory", "fields"].contains(&key) {
                continue;
            }
            let v = v.trim_end_matches(',').trim_end_matches('"');
            for id in identifiers(v) {
                assert!(
                    ALLOWED.contains(&id.as_str()),
                    "symbol `{id}` in {key}: {v:.200}"
                );
            }
        }
    }
}

#[test]
fn latex_document_is_deterministic_labelled_and_compiles() {
    let tex = equations_latex();
    assert_eq!(tex, equations_latex(), "byte-identical");
    assert!(tex.starts_with("\\documentclass"));
    for tag in [
        "\\tag{14}",
        "\\tag{35}",
        "\\tag{36}",
        "\\tag{37}",
        "\\tag{38}",
    ] {
        assert!(tex.contains(tag), "{tag}");
    }
    assert!(
        tex.contains("\\left\\langle"),
        "the paper's < ... >' grouping"
    );
    let have = Command::new("pdflatex").arg("--version").output().is_ok();
    if !have {
        eprintln!("pdflatex not installed: compilation skipped");
        return;
    }
    let dir = std::env::temp_dir().join(format!("enbeam_tex_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("equations.tex"), &tex).unwrap();
    let out = Command::new("pdflatex")
        .args([
            "-halt-on-error",
            "-interaction=nonstopmode",
            "equations.tex",
        ])
        .current_dir(&dir)
        .output()
        .unwrap();
    let ok = out.status.success() && dir.join("equations.pdf").exists();
    let log = String::from_utf8_lossy(&out.stdout).to_string();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        ok,
        "pdflatex failed:\n{}",
        &log[log.len().saturating_sub(3000)..]
    );
}
