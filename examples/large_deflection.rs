//! Large deflection of a tip-loaded cantilever against the inextensible elastica
//! (Mattiasson 1981; docs/THEORY.md): prints the table of scenes/README.md.
//!
//! `cargo run --release --example large_deflection`

use enbeam::{Analysis, End, Problem, Section, Theory};

fn main() -> enbeam::Result<()> {
    let elastica = [
        (1.0, 0.05643, 0.30172, 0.46135),
        (2.0, 0.16064, 0.49346, 0.78175),
        (5.0, 0.38763, 0.71379, 1.21537),
        (10.0, 0.55500, 0.81061, 1.43029),
    ];
    // E I = 1, L = 1, E A = 1e4 (nearly inextensible)
    let sec = Section {
        e: 1.0e4,
        g: 5.0e3,
        rho: 1.0,
        a: 1.0,
        iy: 1.0e-4,
        iz: 1.0e-4,
        j: None,
    };
    println!("| k | theory | -u/L | elastica | -v/L | elastica | rotation | elastica |");
    println!("|---|---|---|---|---|---|---|---|");
    for (k, ue, ve, re) in elastica {
        for theory in [Theory::Enhanced, Theory::Linear] {
            let sol = Problem::new(1.0, sec)
                .elements(32)
                .theory(theory)
                .clamp(End::Start)
                .tip_force([0.0, -k, 0.0])
                .analysis(Analysis::Static {
                    steps: 10,
                    tolerance: 1e-10,
                    max_iterations: 30,
                })
                .solve()?;
            let d = sol.derivatives_at(1.0);
            let rot = (-d[1][1]).atan2(1.0 + d[0][1]);
            let [u, v, _, _] = sol.tip();
            println!(
                "| {k} | {} | {:.5} | {ue:.5} | {:.5} | {ve:.5} | {rot:.5} | {re:.5} |",
                theory.name(),
                -u,
                -v
            );
        }
    }
    Ok(())
}
