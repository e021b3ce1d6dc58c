//! Validity of an answer: how far a solution is from the assumptions of its theory.
//!
//! The zero-orientation theories (linear, naive, enhanced) substitute `v' = w' = gamma = 0`
//! after the variation: they hold for small rotations only, have no geometric stiffness
//! (an axial force does not change their bending stiffness) and miss the shortening of a
//! bent beam. The `exact` theory varies the linear part of the Green-Lagrange strain, which
//! is not invariant under rigid rotations. Each answer carries the measures below and a
//! warning where a bound is exceeded, with the suggestion to run `rod` (geometrically
//! exact) or `enbeam compare`.

use crate::problem::{Problem, Theory};
use crate::solution::Solution;

/// Largest section rotation (rad) up to which a zero-orientation theory is taken as valid:
/// their neglected terms are of relative order `theta^2` (1 % at 0.1 rad); measured against
/// the rod they are 10 % off at 0.46 rad (Mattiasson's k = 1).
pub const ROTATION_BOUND: f64 = 0.1;
/// Largest rotation (rad) for the `exact` theory: a rigid rotation `theta` strains it by
/// `cos(theta) - 1 ~ theta^2 / 2`, which equals the bending strain of typical loads already
/// at a few hundredths of a radian.
pub const EXACT_ROTATION_BOUND: f64 = 0.05;
/// Largest axial force, as a fraction of the cantilever's Euler load `pi^2 E I_min / (4
/// L^2)`, up to which the missing geometric stiffness of the zero-orientation theories
/// changes their bending answers by less than about 10 %.
pub const AXIAL_BOUND: f64 = 0.1;
/// Largest tip displacement as a fraction of the length.
pub const DISPLACEMENT_BOUND: f64 = 0.1;

/// The validity measures of one solution.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Validity {
    /// Largest rotation angle of the section frame `R` over the beam (rad): `acos((tr R -
    /// 1) / 2)` at every node and element midpoint.
    pub max_rotation: f64,
    /// Largest `|N| / (pi^2 E I_min / (4 L^2))` (axial force against the cantilever's Euler
    /// load).
    pub axial_to_euler: f64,
    /// `|d(L)| / L`, the tip displacement against the length.
    pub tip_to_length: f64,
    /// Warnings: a bound of the theory exceeded, with what to run instead.
    pub warnings: Vec<String>,
}

/// The rotation angle of `R = R1(gamma) R2(beta) R3(alpha)` (the section frame of the
/// Euler-angle chart) for the jets `p = 1 + u'`, `v'`, `w'`, `gamma`.
pub fn rotation_angle(p: f64, v1: f64, w1: f64, gamma: f64) -> f64 {
    rotation_cosine(p, v1, w1, gamma).acos()
}

/// `cos` of [`rotation_angle`], `(tr R - 1) / 2` clamped to `[-1, 1]` (NaN where the angle is):
/// the largest angle over many points is the `acos` of their smallest cosine (one `acos`).
fn rotation_cosine(p: f64, v1: f64, w1: f64, gamma: f64) -> f64 {
    let r = (p * p + v1 * v1).sqrt();
    let one_e = (r * r + w1 * w1).sqrt();
    if !(r > 0.0 && one_e > 0.0) {
        return f64::NAN;
    }
    let (ca, sa) = (p / r, v1 / r);
    let cb = r / one_e;
    let (cg, sg) = (gamma.cos(), gamma.sin());
    // tr(R1 R2 R3) = ca cb + (cg ca + sg sb sa) + cg cb, with sb = -w1 / (1 + e).
    let sb = -w1 / one_e;
    let tr = ca * cb + (cg * ca + sg * sb * sa) + cg * cb;
    ((tr - 1.0) / 2.0).clamp(-1.0, 1.0)
}

/// The validity measures and warnings of `sol`, a solution of `p`.
pub fn assess(sol: &Solution, p: &Problem) -> Validity {
    let l = p.length;
    let nodes = &sol.disc.space.nodes;
    let mut max_rot: f64 = 0.0;
    let mut max_axial: f64 = 0.0;
    let imin = p.section.iy.min(p.section.iz);
    let euler = std::f64::consts::PI.powi(2) * p.section.e * imin / (4.0 * l * l);
    let mut pts: Vec<f64> = nodes.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    pts.extend(nodes.iter().copied());
    if pts.len() > 20_000 {
        let step = pts.len() / 10_000;
        pts = pts.into_iter().step_by(step).collect();
    }
    // The axial force as `Solution::resultants_at(s).axial` computes it (the stress of the
    // jet `u1`, 0 for a kernel without it), from the derivatives already at hand and with the
    // buffers and the jet's index found once (this runs after every solve).
    let disc = &sol.disc;
    let info = disc.kernel.info();
    let axial_jet = info.jets.iter().position(|j| *j == "u1");
    let mut jets = vec![0.0; disc.jets.len()];
    let mut stress = vec![0.0; jets.len()];
    // acos decreases: the largest angle is that of the smallest cosine.
    let mut min_cos = f64::INFINITY;
    let mut lb = crate::basis::LocalBasis::default();
    for s in pts {
        let d = disc.fields_at_with(&sol.q, s, &mut lb);
        let c = rotation_cosine(1.0 + d[0][1], d[1][1], d[2][1], d[3][0]);
        if c.is_finite() {
            min_cos = min_cos.min(c);
        }
        let n = match axial_jet {
            Some(i) => {
                for (q, &(f, k)) in jets.iter_mut().zip(&disc.jets) {
                    *q = d[f][k];
                }
                disc.kernel.stress(&jets, &disc.consts, &mut stress);
                stress[i]
            }
            None => 0.0,
        };
        if n.is_finite() {
            max_axial = max_axial.max(n.abs());
        }
    }
    if min_cos.is_finite() {
        max_rot = min_cos.acos();
    }
    let tip = sol.tip();
    let mut disp = crate::solve::norm(&tip[..3]);
    for h in &sol.history {
        disp = disp.max(crate::solve::norm(&h.tip[..3]));
    }
    let mut v = Validity {
        max_rotation: max_rot,
        axial_to_euler: if euler > 0.0 { max_axial / euler } else { 0.0 },
        tip_to_length: disp / l,
        warnings: vec![],
    };
    let theory = p.theory.name();
    if p.theory.zero_orientation() {
        if v.max_rotation > ROTATION_BOUND {
            v.warnings.push(format!(
                "the {theory} theory assumes negligible rotations, but the section rotates by up to {:.3} rad (bound {ROTATION_BOUND} rad)",
                v.max_rotation
            ));
        }
        if v.axial_to_euler > AXIAL_BOUND {
            v.warnings.push(format!(
                "the axial force reaches {:.3} of the Euler load pi^2 E I_min / (4 L^2) = {euler:.4e} (bound {AXIAL_BOUND}); the {theory} theory has no geometric stiffness (an axial force does not change its bending stiffness)",
                v.axial_to_euler
            ));
        }
        if v.tip_to_length > DISPLACEMENT_BOUND {
            v.warnings.push(format!(
                "the tip moves by {:.3} of the length (bound {DISPLACEMENT_BOUND}); the {theory} theory misses the shortening and the change of load direction of large deflections",
                v.tip_to_length
            ));
        }
    } else if p.theory == Theory::Exact && v.max_rotation > EXACT_ROTATION_BOUND {
        v.warnings.push(format!(
            "the exact theory's strain (the linear part of Green-Lagrange) is not invariant under rigid rotations, and the section rotates by up to {:.3} rad (bound {EXACT_ROTATION_BOUND} rad): its answer departs from every other theory there",
            v.max_rotation
        ));
    }
    if let Some(first) = v.warnings.first_mut() {
        first.push_str(ADVICE);
    }
    if p.theory == Theory::Rod && matches!(p.basis, crate::basis::BasisKind::Hermite) {
        // Membrane locking of the cubic rod element: the axial strain `u' + w'^2 / 2` cannot
        // vanish on a coarse mesh of a slender rod, which stiffens it. Fitted on cantilevers
        // under tip force and torque (docs/RELIABILITY.md, "Solver extremes" (a')): relative
        // tip error ~ 1.2e-5 (L / r)^2 / N^6, `r` the radius of a circle of the same
        // `I_min / A` (2 sqrt(I_min / A)), N = L / h_max.
        let a = p.section.a;
        let r = 2.0 * (imin / a).sqrt();
        let h_max = nodes.windows(2).map(|w| w[1] - w[0]).fold(0.0f64, f64::max);
        let n_eff = l / h_max;
        let est = LOCKING_FIT * (l / r).powi(2) / n_eff.powi(6);
        if est > LOCKING_BOUND {
            let need = (LOCKING_FIT * (l / r).powi(2) / LOCKING_BOUND)
                .powf(1.0 / 6.0)
                .ceil();
            v.warnings.push(format!(
                "membrane locking: this slender rod (L / r = {:.3e}) on {:.0} elements is too stiff by about {est:.1e} of its tip displacement (fit 1.2e-5 (L/r)^2 / N^6; bound {LOCKING_BOUND:e}); use at least {need:.0} elements or `elements = \"auto\"`",
                l / r,
                n_eff
            ));
        }
    }
    v
}

/// The rod's membrane-locking fit: relative tip error `LOCKING_FIT (L / r)^2 / N^6`.
pub const LOCKING_FIT: f64 = 1.2e-5;

/// The rod warns of membrane locking above this estimated relative tip error.
pub const LOCKING_BOUND: f64 = 1e-6;

/// Appended to the first warning of an answer.
const ADVICE: &str =
    "; run `theory = \"rod\"` (geometrically exact) or `enbeam compare` to measure the deviation";
