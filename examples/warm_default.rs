//! The default scene solved repeatedly in one process: the first (cold) solve and the median
//! of the warm repeats, from `Solution::timings` (the same figures as summary.json).
//!
//! `cargo run --release --example warm_default -- [repeats] [scene.toml]`
use enbeam::scene::Scene;

/// Minor page faults of this process so far (field 10 of `/proc/self/stat`; 0 where there
/// is no procfs).
fn minor_faults() -> i64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0;
    };
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let Some(rest) = stat.rfind(')').map(|i| &stat[i + 1..]) else {
        return 0;
    };
    rest.split_whitespace()
        .nth(7)
        .and_then(|x| x.parse().ok())
        .unwrap_or(0)
}

fn main() -> enbeam::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let reps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(200);
    let text = match args.get(2) {
        Some(p) => std::fs::read_to_string(p).expect("scene file"),
        None => include_str!("../scenes/default.toml").to_string(),
    };
    let scene = Scene::parse(&text)?;
    let mut tot = vec![];
    let mut parts = vec![];
    let mut first = None;
    let mut faults = vec![];
    for i in 0..=reps {
        let f0 = minor_faults();
        let sol = enbeam::solve::solve(&scene.problem)?;
        faults.push(minor_faults() - f0);
        let t = &sol.timings;
        if i == 0 {
            first = Some((t.total, t.setup, t.assembly, t.linear));
        } else {
            tot.push(t.total);
            parts.push((t.total, t.setup, t.assembly, t.linear));
        }
    }
    parts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let m = parts[parts.len() / 2];
    let f = first.expect("one solve");
    println!(
        "first  total {:.1} us (setup {:.1}, assembly {:.1}, linear {:.1}), {} minor page faults",
        f.0 * 1e6,
        f.1 * 1e6,
        f.2 * 1e6,
        f.3 * 1e6,
        faults[0]
    );
    println!("median total {:.1} us (setup {:.1}, assembly {:.1}, linear {:.1}) over {reps} warm repeats, {} page faults in all of them", m.0 * 1e6, m.1 * 1e6, m.2 * 1e6, m.3 * 1e6, faults[1..].iter().sum::<i64>());
    Ok(())
}
