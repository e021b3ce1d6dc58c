//! A static 3D cantilever built with the `Problem` builder (no TOML): tip force and tip
//! torque, enhanced versus naive theory.
//!
//! `cargo run --release --example static_cantilever`

use enbeam::{Analysis, End, Problem, Section, Theory};

fn main() -> enbeam::Result<()> {
    let section = Section::circle(2.1e11, 8.1e10, 7850.0, 0.01);
    for theory in [Theory::Enhanced, Theory::Naive] {
        let sol = Problem::new(1.0, section)
            .elements(20)
            .theory(theory)
            .clamp(End::Start)
            .tip_force([0.0, 0.0, -200.0])
            .tip_moment([100.0, 0.0, 0.0])
            .analysis(Analysis::Static {
                steps: 2,
                tolerance: 1e-10,
                max_iterations: 30,
            })
            .solve()?;
        let [u, v, w, g] = sol.tip();
        let r = sol.resultants_at(0.0);
        println!(
            "{:<20} converged={} tip u={u:.4e} v={v:.4e} w={w:.4e} gamma={g:.4e}; root My={:.2} Mx={:.2}; {} Newton iterations",
            sol.variant,
            sol.converged,
            r.my,
            r.torque,
            sol.newton_iterations()
        );
    }
    Ok(())
}
