//! The St-Venant torsion constant `J` (`[section] J`, `Section::with_torsion_constant`):
//! the twist of a rectangular cantilever under a tip torque against `T L / (G J)` with
//! St-Venant's series for the rectangle (computed here, independently of the solver), the
//! default `J = Iy + Iz` (the paper's), and the scene / `eval` validation of the key.

use std::process::Command;

use enbeam::scene::Scene;
use enbeam::{End, Problem, Section, Theory};

const B: f64 = 0.02;
const H: f64 = 0.01;

/// St-Venant's torsion constant of a `b x h` rectangle (`b >= h`):
/// `J = b h^3 / 3 (1 - 192 h / (pi^5 b) sum_{n odd} tanh(n pi b / (2 h)) / n^5)`.
/// 50 odd terms: the tail is below 1e-12 relative (terms fall as n^-5).
fn saint_venant_rectangle(b: f64, h: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let s: f64 = (0..50)
        .map(|k| {
            let n = (2 * k + 1) as f64;
            (n * pi * b / (2.0 * h)).tanh() / n.powi(5)
        })
        .sum();
    b * h.powi(3) / 3.0 * (1.0 - 192.0 * h / (pi.powi(5) * b) * s)
}

fn twist(sec: Section, theory: Theory, torque: f64) -> f64 {
    Problem::new(1.0, sec)
        .elements(4)
        .theory(theory)
        .clamp(End::Start)
        .tip_moment([torque, 0.0, 0.0])
        .solve()
        .expect("torsion solve")
        .tip()[3]
}

#[test]
fn rectangle_twist_follows_saint_venant_j() {
    let sec = Section::rectangle(2.1e11, 8.1e10, 7850.0, B, H);
    let ip = sec.iy + sec.iz;
    let j = saint_venant_rectangle(B, H);
    // The 2:1 rectangle: St-Venant's tables give beta = 0.2287 for b/h = 2, J = beta b h^3
    // = 4.574e-9 against Ip = b h (b^2 + h^2) / 12 = 8.333e-9: J = 0.5489 Ip (the tables'
    // 4 digits bound the tolerance).
    assert!((j / ip - 0.5489).abs() < 2e-4, "J / Ip = {}", j / ip);
    let torque = 1.0;
    // Linear torsion: gamma' = T / (G J) is constant, reproduced exactly by the C0 quadratic
    // twist of the Hermite element; 1e-10 is round-off with a wide margin (cond ~ 1e3).
    let expected_default = torque / (sec.g * ip);
    let expected_sv = torque / (sec.g * j);
    let got_default = twist(sec, Theory::Linear, torque);
    let got_sv = twist(sec.with_torsion_constant(j), Theory::Linear, torque);
    assert!(
        (got_default / expected_default - 1.0).abs() < 1e-10,
        "{got_default} vs {expected_default}"
    );
    assert!(
        (got_sv / expected_sv - 1.0).abs() < 1e-10,
        "{got_sv} vs {expected_sv}"
    );
    // The default is 1 / 0.549 = 1.8x too stiff for this rectangle.
    assert!((got_sv / got_default - ip / j).abs() < 1e-9 * ip / j);
    // Nonlinear theories at a small twist (T L / (G J) = 1.5e-9 rad): the linear limit to
    // the second order of the twist (relative 1e-8 covers the axial coupling ~ gamma^2).
    for theory in [Theory::Enhanced, Theory::Naive, Theory::Exact, Theory::Rod] {
        let got = twist(sec.with_torsion_constant(j), theory, torque);
        assert!(
            (got / expected_sv - 1.0).abs() < 1e-8,
            "{theory:?}: {got} vs {expected_sv}"
        );
    }
}

#[test]
fn circle_default_j_is_bit_identical_to_no_j() {
    // For a circle J = Iy + Iz: giving it explicitly must not change a single bit of the
    // kernel constants (the ratio J / (Iy + Iz) is exactly 1).
    let sec = Section::circle(2.1e11, 8.1e10, 7850.0, 0.01);
    let with_j = sec.with_torsion_constant(sec.iy + sec.iz);
    assert_eq!(sec.constants(), with_j.constants());
    assert_eq!(sec.torsion_constant(), sec.iy + sec.iz);
}

fn scene(extra: &str) -> String {
    format!(
        r#"
[beam]
length = 1.0
[section]
E = 2.1e11
G = 8.1e10
shape = "rectangle"
b = 0.02
h = 0.01
{extra}
[mesh]
elements = 4
[[bc]]
at = "start"
kind = "clamped"
[[load]]
at = "end"
moment = [1.0, 0.0, 0.0]
"#
    )
}

#[test]
fn scene_key_j_sets_the_torsion_constant_and_is_validated() {
    let j = saint_venant_rectangle(B, H);
    let s = Scene::parse(&scene(&format!("J = {j:e}"))).expect("scene with J");
    assert_eq!(s.problem.section.j, Some(j));
    let s = Scene::parse(&scene("")).expect("scene without J");
    assert_eq!(s.problem.section.j, None);
    for (bad, needle) in [
        ("J = -1.0", "section.J"),
        ("J = 0.0", "section.J"),
        ("J = 1.0", "at most the polar moment"),
        ("J = \"big\"", "section.J"),
    ] {
        let err = Scene::parse(&scene(bad))
            .err()
            .unwrap_or_else(|| panic!("`{bad}` accepted"))
            .to_string();
        assert!(err.contains(needle), "`{bad}`: {err}");
    }
}

#[test]
fn eval_accepts_j_and_scales_the_torsion_stress() {
    // eval of the linear theory: N_g1 = G J g1 with J given, G (Iy + Iz) g1 without.
    let run = |j: &str| -> serde_json::Value {
        let input = format!(
            r#"{{"section": {{"E": 1.0, "G": 2.0, "A": 1.0, "Iy": 0.25, "Iz": 0.75{j}}},
                "states": [{{"u1": 0, "u2": 0, "v1": 0, "v2": 0, "w1": 0, "w2": 0, "g0": 0, "g1": 0.5}}]}}"#
        );
        let dir = std::env::temp_dir().join(format!("enbeam-j-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join(format!("in{}.json", j.len()));
        std::fs::write(&path, input).expect("write input");
        let out = Command::new(env!("CARGO_BIN_EXE_enbeam"))
            .args(["eval", "--theory", "linear", "--input"])
            .arg(&path)
            .output()
            .expect("run enbeam eval");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).expect("eval JSON")
    };
    let stress = |v: &serde_json::Value| v["stress"][0][7].as_f64();
    let without = run("");
    let with = run(r#", "J": 0.5"#);
    // Exact binary fractions: 2 * 1.0 * 0.5 = 1 and 2 * 0.5 * 0.5 = 0.5 without rounding.
    assert_eq!(stress(&without), Some(1.0), "{without}");
    assert_eq!(stress(&with), Some(0.5), "{with}");
}
