//! Modal analysis of a cantilever, with and without bending rotary inertia, against the
//! Euler-Bernoulli frequencies `(beta_n L)^2 sqrt(E I / (rho A L^4))`.
//!
//! `cargo run --release --example modal`

use enbeam::basis::BasisKind;
use enbeam::{Analysis, End, FieldsChoice, Problem, Section, Theory};

fn main() -> enbeam::Result<()> {
    let s = Section::rectangle(2.1e11, 8.1e10, 7850.0, 0.02, 0.01);
    let l = 1.0;
    for rotary in [false, true] {
        let sol = Problem::new(l, s)
            .elements(40)
            .basis(BasisKind::BSpline { degree: 5 })
            .theory(Theory::Enhanced)
            .rotary_inertia(rotary)
            .fields(FieldsChoice::ThreeD)
            .clamp(End::Start)
            .analysis(Analysis::modal(6))
            .solve()?;
        println!("rotary_inertia = {rotary}: variant {}", sol.variant);
        for (k, m) in sol.modes.iter().enumerate() {
            println!(
                "  mode {k}: omega = {:.6} rad/s ({})",
                m.omega.0,
                m.kind.name()
            );
        }
    }
    let bl = [1.87510407, 4.69409113, 7.85475744];
    for (name, i) in [("w (Iy)", s.iy), ("v (Iz)", s.iz)] {
        let f: Vec<String> = bl
            .iter()
            .map(|b| format!("{:.6}", b * b / (l * l) * (s.e * i / (s.rho * s.a)).sqrt()))
            .collect();
        println!("Euler-Bernoulli bending in {name}: {}", f.join(", "));
    }
    Ok(())
}
