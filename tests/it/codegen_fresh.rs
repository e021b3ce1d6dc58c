//! `generated/` is fresh (regenerating in memory gives the committed bytes) and the
//! generator is deterministic (independent runs, in fresh CAS stores, give identical bytes).

use std::path::Path;

fn generate() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let toml = std::fs::read_to_string(root.join("kernels.toml")).expect("kernels.toml");
    enbeam_codegen::generate_from_toml(&toml)
        .expect("generate")
        .files
}

#[test]
fn generated_is_fresh() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = generate();
    for (rel, contents) in &files {
        let on_disk = std::fs::read_to_string(root.join(rel))
            .unwrap_or_else(|_| panic!("{rel} is missing: run `cargo build`"));
        assert!(
            on_disk == *contents,
            "{rel} is stale: run `cargo build` and commit generated/"
        );
    }
    // No leftover kernels of variants that kernels.toml no longer emits.
    for entry in std::fs::read_dir(root.join("generated/kernels")).expect("generated/kernels") {
        let name = entry
            .expect("dir entry")
            .file_name()
            .into_string()
            .expect("utf-8");
        let rel = format!("generated/kernels/{name}");
        assert!(
            files.iter().any(|(r, _)| *r == rel),
            "{rel} is not emitted by kernels.toml: delete it"
        );
    }
}

#[test]
fn generator_is_deterministic() {
    // Each thread has its own hash-consed store, so handles differ between the runs.
    let a = std::thread::spawn(generate).join().expect("first run");
    let b = std::thread::spawn(generate).join().expect("second run");
    let c = generate();
    assert_eq!(a.len(), b.len());
    for ((ra, ca), (rb, cb)) in a.iter().zip(&b) {
        assert_eq!(ra, rb);
        assert!(ca == cb, "{ra} differs between two runs");
    }
    assert!(
        a == c,
        "a run in a used store differs from one in a fresh store"
    );
}

#[test]
fn kernels_toml_selects_variants() {
    let g = enbeam_codegen::generate_from_toml(
        "[kernels]\ntheories = [\"linear\"]\nfields = [\"planar\"]\ninertia = [\"static\"]\n",
    )
    .expect("generate");
    let names: Vec<&str> = g.files.iter().map(|f| f.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "generated/equations.json",
            "generated/equations.tex",
            "generated/kernels/linear_planar_static.rs",
            "generated/loads.rs",
            "generated/mod.rs"
        ]
    );
    let bad = enbeam_codegen::generate_from_toml(
        "[kernels]\ntheories = [\"bogus\"]\nfields = [\"3d\"]\ninertia = [\"static\"]\n",
    );
    assert!(bad.unwrap_err().to_string().contains("bogus"));
}
