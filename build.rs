//! Derives the beam equations and emits the point kernels into `generated/`.
//!
//! The build script of `enbeam-numerics` (numerics/Cargo.toml, `build = "../build.rs"`),
//! the crate that compiles the kernels; it lives at the workspace root beside
//! `kernels.toml` and `generated/`, and paths below are relative to that root.
//!
//! Reads `kernels.toml`, runs `enbeam-derive` -> `enbeam-codegen`, and writes each file of
//! `generated/` only when its bytes change (so an unchanged derivation touches nothing and
//! nothing downstream rebuilds). The output is deterministic. Timings go to
//! `$OUT_DIR/build_report.json` (never into `generated/`, which must stay byte-identical).

use std::path::{Path, PathBuf};
use std::time::Instant;

fn write_if_changed(path: &Path, contents: &str) -> std::io::Result<bool> {
    if std::fs::read(path).ok().as_deref() == Some(contents.as_bytes()) {
        return Ok(false);
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, contents)?;
    Ok(true)
}

fn main() {
    let t0 = Instant::now();
    // CARGO_MANIFEST_DIR is numerics/; the workspace root is its parent.
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("CARGO_MANIFEST_DIR"));
    let root = manifest
        .parent()
        .expect("numerics/ has a parent")
        .to_path_buf();
    // `generated` too: a hand edit (or rustfmt) of an emitted file is repaired by the next
    // build. Files are written only when their bytes change, so after a change there is one
    // extra re-run that writes nothing, then builds are no-ops again.
    // (rerun-if-changed paths are relative to the package, numerics/.)
    for p in ["build.rs", "kernels.toml", "derive", "codegen", "generated"] {
        println!("cargo:rerun-if-changed=../{p}");
    }
    let toml = std::fs::read_to_string(root.join("kernels.toml")).expect("read kernels.toml");
    let generated = match enbeam_codegen::generate_from_toml(&toml) {
        Ok(g) => g,
        Err(e) => panic!("kernel generation failed: {e}"),
    };
    let t_generate = t0.elapsed().as_secs_f64();
    let mut written = Vec::new();
    for (rel, contents) in &generated.files {
        if write_if_changed(&root.join(rel), contents).expect("write generated file") {
            written.push(rel.clone());
        }
    }
    let total = t0.elapsed().as_secs_f64();
    let written_json: Vec<String> = written.iter().map(|w| format!("\"{w}\"")).collect();
    let report = generated.report_json(&[
        ("build_seconds", format!("{total:.6}")),
        ("files_written", format!("[{}]", written_json.join(", "))),
    ]);
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR"));
    write_if_changed(&out.join("build_report.json"), &report).expect("write build report");
    println!(
        "enbeam kernels: {} emitted in {:.3} s (generate {:.3} s), {} file(s) rewritten (see OUT_DIR/build_report.json)",
        generated.kernels.len(),
        total,
        t_generate,
        written.len()
    );
}
