use enbeam::scene::Scene;
use enbeam::solve::newton::{set_floor_acceleration, FloorAcceleration};
use std::time::Instant;

fn main() -> enbeam::Result<()> {
    let text = include_str!("../scenes/default.toml");
    let d = FloorAcceleration::default();
    for n in [5000usize, 10_000, 20_000] {
        for steps in [1usize, 2] {
            let scene = text
                .replace("elements = 20", &format!("elements = {n}"))
                .replace("steps = 2", &format!("steps = {steps}"));
            let p = Scene::parse(&scene)?.problem;
            set_floor_acceleration(FloorAcceleration {
                increment_tol: 1e-12,
                estimate_floor: 0.0,
                ..d
            });
            let r = p.solve()?;
            let tip = |q: &[f64]| q[q.len() - 8 + 4];
            for (name, acc) in [
                ("default", d),
                ("refine 2", FloorAcceleration { refine: 2, ..d }),
                ("refine 1", FloorAcceleration { refine: 1, ..d }),
                (
                    "no refine_all",
                    FloorAcceleration {
                        refine_all: false,
                        ..d
                    },
                ),
                (
                    "no refine_all, refine 2",
                    FloorAcceleration {
                        refine_all: false,
                        refine: 2,
                        ..d
                    },
                ),
            ] {
                set_floor_acceleration(acc);
                let mut best = f64::INFINITY;
                let mut sol = None;
                for _ in 0..3 {
                    let t0 = Instant::now();
                    let s = p.solve()?;
                    best = best.min(t0.elapsed().as_secs_f64());
                    sol = Some(s);
                }
                let s = sol.unwrap();
                let its: Vec<String> = s
                    .steps
                    .iter()
                    .map(|st| {
                        format!(
                            "{}({}r,{}g)",
                            st.iterations, st.refinements, st.refinements_gmres
                        )
                    })
                    .collect();
                println!("{n} {steps} | {name:24} | {:.3} s | {} | asm {:.3} lin {:.3} | tip {:.1e} | conv {}", best, its.join(" + "), s.timings.assembly, s.timings.linear, (tip(&s.q) - tip(&r.q)).abs() / tip(&r.q).abs(), s.converged);
            }
        }
    }
    Ok(())
}
