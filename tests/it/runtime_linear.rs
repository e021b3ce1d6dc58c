//! Linear benchmarks with known answers (docs/THEORY.md, "Benchmarks with known answers").

use approx::assert_relative_eq;
use enbeam::basis::BasisKind;
use enbeam::{Analysis, End, FieldsChoice, Problem, Section, Theory};

fn section() -> Section {
    Section::circle(2.1e11, 8.1e10, 7850.0, 0.01)
}

#[test]
fn cantilever_tip_load_exact_at_nodes() {
    // Hermite cubics contain the exact cubic deflection of a tip-loaded cantilever, so the
    // nodal values are exact up to round-off: 1e-10 relative leaves 1e4 x margin over
    // eps * cond (about 1e-13 at 10 elements).
    let sec = section();
    let (l, p) = (2.0, -50.0);
    for n in [1, 4, 10] {
        let sol = Problem::new(l, sec)
            .elements(n)
            .theory(Theory::Linear)
            .clamp(End::Start)
            .tip_force([0.0, p, p])
            .solve()
            .unwrap();
        assert!(sol.converged);
        let d = p * l.powi(3) / (3.0 * sec.e * sec.iz);
        let tip = sol.tip();
        assert_relative_eq!(tip[1], d, max_relative = 1e-10);
        assert_relative_eq!(tip[2], d, max_relative = 1e-10);
        // tip rotation P L^2 / (2 E I)
        let slope = sol.derivatives_at(l)[1][1];
        assert_relative_eq!(
            slope,
            p * l * l / (2.0 * sec.e * sec.iz),
            max_relative = 1e-10
        );
        // nodal values along the span: v(s) = P s^2 (3L - s) / (6 E I)
        for k in 0..=n {
            let s = l * k as f64 / n as f64;
            let v = p * s * s * (3.0 * l - s) / (6.0 * sec.e * sec.iz);
            assert!((sol.fields_at(s)[1] - v).abs() <= 1e-10 * d.abs());
        }
    }
}

fn modal(theory: Theory, rotary: bool, n: usize, basis: BasisKind) -> enbeam::Solution {
    Problem::new(1.0, section())
        .elements(n)
        .basis(basis)
        .theory(theory)
        .rotary_inertia(rotary)
        .fields(FieldsChoice::ThreeD)
        .clamp(End::Start)
        .analysis(Analysis::modal(40))
        .solve()
        .unwrap()
}

/// Frequencies of mode family `field` (the mode's largest field component).
fn family(sol: &enbeam::Solution, field: usize) -> Vec<f64> {
    let mut out = vec![];
    for (k, m) in sol.modes.iter().enumerate() {
        let mut amp = [0.0f64; 4];
        for i in 0..=40 {
            let f = sol.mode_at(k, i as f64 / 40.0);
            for j in 0..4 {
                amp[j] = amp[j].max(f[j].abs());
            }
        }
        // gamma is an angle: scale by the radius to compare with displacements
        amp[3] *= 0.01;
        // v and w modes of a circular section are degenerate (any mix is a mode): one family.
        amp[1] = amp[1].max(amp[2]);
        amp[2] = 0.0;
        let best = (0..4)
            .max_by(|a, b| amp[*a].partial_cmp(&amp[*b]).unwrap())
            .unwrap();
        if best == field {
            out.push(m.omega.0);
        }
    }
    out
}

#[test]
fn cantilever_frequencies_without_rotary_inertia() {
    let sec = section();
    // Hermite cubics reach 1e-6 only for the first three bending modes at 40 elements
    // (error ~ (beta h)^4: mode 3 is 1.03e-6 off); quintic B-splines (C4) converge as h^8.
    let sol = modal(Theory::Linear, false, 40, BasisKind::BSpline { degree: 5 });
    assert!(sol
        .modes
        .iter()
        .all(|m| m.kind == enbeam::solution::ModeKind::Stable));
    let i = sec.iz;
    let bl = [1.87510407, 4.69409113, 7.85475744, 10.99554073];
    let bend: Vec<f64> = bl
        .iter()
        .map(|b: &f64| b * b * (sec.e * i / (sec.rho * sec.a)).sqrt())
        .collect();
    let vw = family(&sol, 1);
    // Circular section: v and w bending are degenerate, each frequency appears twice.
    // 1e-6 relative: Hermite eigenvalue error ~ (beta h)^4 / 720 is ~1e-7 for mode 4 at 40
    // elements, and beta_n L is given to 9 digits (1e-9).
    for k in 0..4 {
        assert_relative_eq!(vw[2 * k], bend[k], max_relative = 1e-6);
        assert_relative_eq!(vw[2 * k + 1], bend[k], max_relative = 1e-6);
    }
    let ax = family(&sol, 0);
    let tor = family(&sol, 3);
    for k in 0..4 {
        let c = (2.0 * k as f64 + 1.0) * std::f64::consts::PI / 2.0;
        assert_relative_eq!(ax[k], c * (sec.e / sec.rho).sqrt(), max_relative = 1e-6);
        assert_relative_eq!(tor[k], c * (sec.g / sec.rho).sqrt(), max_relative = 1e-6);
    }
}

/// Clamped-free Rayleigh beam (bending with rotary inertia `rho I w'_tt`): the determinant
/// of the end conditions `w'' = 0`, `E I w''' + rho I omega^2 w' = 0` after imposing the clamp.
fn rayleigh_det(omega: f64, sec: &Section, l: f64) -> f64 {
    let (ei, ri, ra) = (sec.e * sec.iz, sec.rho * sec.iz, sec.rho * sec.a);
    let w2 = omega * omega;
    let disc = ((ri * w2).powi(2) + 4.0 * ei * ra * w2).sqrt();
    let a = ((-ri * w2 + disc) / (2.0 * ei)).sqrt();
    let b = ((ri * w2 + disc) / (2.0 * ei)).sqrt();
    let (ch, sh, c, s) = ((a * l).cosh(), (a * l).sinh(), (b * l).cos(), (b * l).sin());
    // w = C1 (cosh as - cos bs) + C2 (sinh as - (a/b) sin bs)
    let m1 = a * a * ch + b * b * c;
    let m2 = a * a * sh + a * b * s;
    let v = |d3c: f64, d3s: f64, d1c: f64, d1s: f64| ei * (d3c - d3s) + ri * w2 * (d1c - d1s);
    let s1 = v(a.powi(3) * sh, b.powi(3) * s, a * sh, -b * s);
    let s2 = v(
        a.powi(3) * ch,
        -(a / b) * b.powi(3) * c,
        a * ch,
        (a / b) * b * c,
    );
    m1 * s2 - m2 * s1
}

#[test]
fn cantilever_frequencies_with_rotary_inertia_match_rayleigh_beam() {
    // A stocky beam (L/r = 20) so that rotary inertia shifts the frequencies well beyond
    // the tolerance; reference roots by bisection of the exact determinant to 1e-13.
    let sec = section();
    let l = 0.2;
    let sol = Problem::new(l, sec)
        .elements(40)
        .basis(BasisKind::BSpline { degree: 5 })
        .theory(Theory::Linear)
        .fields(FieldsChoice::ThreeD)
        .clamp(End::Start)
        .analysis(Analysis::modal(40))
        .solve()
        .unwrap();
    let bl = [1.87510407, 4.69409113, 7.85475744, 10.99554073];
    let vw: Vec<f64> = {
        let mut out = vec![];
        for (k, m) in sol.modes.iter().enumerate() {
            let mut amp = [0.0f64; 4];
            for i in 0..=40 {
                let f = sol.mode_at(k, l * i as f64 / 40.0);
                for j in 0..4 {
                    amp[j] = amp[j].max(f[j].abs());
                }
            }
            if amp[1].max(amp[2]) > amp[0].max(0.01 * amp[3]) {
                out.push(m.omega.0);
            }
        }
        out
    };
    for k in 0..4 {
        let eb = bl[k] * bl[k] / (l * l) * (sec.e * sec.iz / (sec.rho * sec.a)).sqrt();
        let (mut lo, mut hi) = (0.8 * eb, 1.0 * eb);
        let flo = rayleigh_det(lo, &sec, l);
        assert!(flo * rayleigh_det(hi, &sec, l) < 0.0, "bracket mode {k}");
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if rayleigh_det(mid, &sec, l) * flo > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let rayleigh = 0.5 * (lo + hi);
        // rotary inertia lowers the frequency by a measurable amount...
        assert!((eb - rayleigh) / eb > 1e-4, "mode {k}: {eb} vs {rayleigh}");
        // ...and the FE matches the Rayleigh beam to 1e-6 (quintic B-splines, see above).
        assert_relative_eq!(vw[2 * k], rayleigh, max_relative = 1e-6);
        assert_relative_eq!(vw[2 * k + 1], rayleigh, max_relative = 1e-6);
    }
}

#[test]
fn tip_load_exact_on_graded_meshes_and_bsplines() {
    // The cubic deflection lies in every space used here (Hermite, B-splines p >= 3) and on
    // any mesh, so the Galerkin solution is exact: 1e-9 relative (round-off of a graded mesh
    // with ratio 8 and degree-5 splines is below 1e-11).
    let sec = section();
    let d = -50.0 / (3.0 * sec.e * sec.iz);
    for basis in [
        BasisKind::Hermite,
        BasisKind::BSpline { degree: 3 },
        BasisKind::BSpline { degree: 5 },
    ] {
        let sol = Problem::new(1.0, sec)
            .elements(7)
            .grading(8.0)
            .basis(basis)
            .theory(Theory::Linear)
            .clamp(End::Start)
            .tip_force([0.0, -50.0, 0.0])
            .solve()
            .unwrap();
        assert_relative_eq!(sol.tip()[1], d, max_relative = 1e-9);
        assert_relative_eq!(
            sol.fields_at(0.5)[1],
            -50.0 * 0.25 * 2.5 / (6.0 * sec.e * sec.iz),
            max_relative = 1e-9
        );
    }
}
