//! A stand-in for `enbeam_derive::beam` while the derivation is being written: the closed
//! forms of `shared/EQUATIONS.md` built on the CAS, with the same API shape. Only used
//! until the real derivation is merged; never for anything but developing codegen.

use enbeam_derive::cas::{Expr, Symbol};

/// The orderings of variation and substitution.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Theory {
    /// Vary the exact strain, then substitute zero orientation (Eq. 13).
    Enhanced,
    /// Substitute zero orientation first (Eq. 15-17).
    Naive,
    /// Linearised about the reference state (Eq. 39).
    Linear,
    /// No substitution.
    Exact,
}

impl Theory {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Theory::Enhanced => "enhanced",
            Theory::Naive => "naive",
            Theory::Linear => "linear",
            Theory::Exact => "exact",
        }
    }
}

/// Active field sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Fields {
    /// `u, v, w, gamma`.
    Spatial,
    /// `u, v`.
    Planar,
}

impl Fields {
    /// `3d` or `planar`.
    pub fn name(self) -> &'static str {
        match self {
            Fields::Spatial => "3d",
            Fields::Planar => "planar",
        }
    }
}

/// A jet (only its name matters to codegen).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Jet(String);

impl Jet {
    /// The jet's name.
    pub fn name(&self) -> String {
        self.0.clone()
    }
}

/// The mock weak form.
#[derive(Clone, Debug)]
pub struct WeakForm {
    /// Theory.
    pub theory: Theory,
    /// Fields.
    pub fields: Fields,
    /// Generalised stresses in kernel order.
    pub stresses: Vec<(Jet, Expr)>,
    /// Inertia forces in kernel order.
    pub inertia: Vec<(Jet, Expr)>,
}

/// Mock derivation error.
#[derive(Debug, thiserror::Error)]
#[error("mock derivation: {0}")]
pub struct DeriveError(pub String);

fn s(name: &str) -> Expr {
    Symbol::new(name).expr()
}

/// The closed forms of EQUATIONS.md (Exact is approximated by Enhanced plus a sqrt term so
/// that the radical paths of codegen are exercised).
pub fn weak_form(theory: Theory, fields: Fields) -> Result<WeakForm, DeriveError> {
    let p = Symbol::positive("p").expr();
    let (e, g, a, iy, iz) = (s("E"), s("G"), s("A"), s("Iy"), s("Iz"));
    let (u2, v1, v2, w1, w2, g0, g1) = (s("u2"), s("v1"), s("v2"), s("w1"), s("w2"), s("g0"), s("g1"));
    let planar = fields == Fields::Planar;
    let z = Expr::zero();
    let (w1, w2, _g0, g1) = if planar { (z, z, z, z) } else { (w1, w2, g0, g1) };
    let u1 = p - 1;
    let mut n: Vec<(&str, Expr)> = match theory {
        Theory::Linear => vec![
            ("u1", e * a * u1),
            ("u2", z),
            ("v1", z),
            ("v2", e * iz * v2),
            ("w1", z),
            ("w2", e * iy * w2),
            ("g0", z),
            ("g1", g * (iy + iz) * g1),
        ],
        _ => {
            let star = theory != Theory::Naive;
            let k = if star { 1 } else { 0 };
            let mut nu1 = e * a * u1 - (e * iz * v2.powi(2) + e * iy * w2.powi(2)) / p.powi(3);
            if theory == Theory::Exact {
                nu1 += e * a * ((p.powi(2) + v1.powi(2) + w1.powi(2)).sqrt() - p);
            }
            vec![
                ("u1", nu1),
                ("u2", z),
                (
                    "v1",
                    -(e * iz * u2 * v2) / p.powi(3) - k * (e - g) * iy * g1 * w2 / p.powi(2),
                ),
                ("v2", e * iz * v2 / p.powi(2)),
                (
                    "w1",
                    -(e * iy * u2 * w2) / p.powi(3)
                        + g * (iy + iz) * g1 * v2 / p.powi(2)
                        + k * (e - g) * iz * g1 * v2 / p.powi(2),
                ),
                ("w2", e * iy * w2 / p.powi(2)),
                ("g0", e * (iz - iy) * v2 * w2 / p.powi(2)),
                ("g1", g * (iy + iz) * g1),
            ]
        }
    };
    if planar {
        n.truncate(4);
    }
    let stresses = n.into_iter().map(|(j, x)| (Jet(j.into()), x)).collect();
    Ok(WeakForm {
        theory,
        fields,
        stresses,
        inertia: mock_inertia(fields),
    })
}

/// Mock inertia: translational plus a rotary/gyroscopic-looking term (not physics).
pub fn mock_inertia(fields: Fields) -> Vec<(Jet, Expr)> {
    let p = Symbol::positive("p").expr();
    let (a, iy, iz, rho) = (s("A"), s("Iy"), s("Iz"), s("rho"));
    let mut f = vec![
        ("u", rho * a * s("u_tt")),
        ("v", rho * a * s("v_tt")),
    ];
    if fields == Fields::Spatial {
        f.push(("w", rho * a * s("w_tt")));
        f.push(("u1", rho * iz * s("v1_t") * s("v1_t") / p.powi(3)));
        f.push(("v1", rho * iz * (s("v1_tt") / p.powi(2) + s("g0_t") * s("w1_t") / p)));
        f.push(("w1", rho * iy * (s("w1_tt") / p.powi(2) - s("g0_t") * s("v1_t") / p)));
        f.push(("g0", rho * (iy + iz) * (s("g0_tt") + s("w1") * s("v1_tt") / p)));
    } else {
        f.push(("u1", rho * iz * s("v1_t") * s("v1_t") / p.powi(3)));
        f.push(("v1", rho * iz * s("v1_tt") / p.powi(2)));
    }
    f.into_iter().map(|(j, x)| (Jet(j.into()), x)).collect()
}
