//! Kinematics of the deformed beam (Eq. 2-10).
//!
//! The section frame is `R = R1(gamma) R2(beta) R3(alpha)` with the Euler angles
//! `alpha = atan2(v1, p)`, `beta = -atan(w1 / r)`, `gamma = g0` (Eq. 2-4). The sines and
//! cosines of `alpha` and `beta` are built in their algebraic form (`cos alpha = p / r`,
//! `sin alpha = v1 / r`, `cos beta = r / (1 + e)`, `sin beta = -w1 / (1 + e)`), which is
//! what `sin(atan2(v1, p))` etc. equal on the admissible domain `p > 0`; the tests check
//! the identity numerically against the trigonometric form.

use super::jets::{d_s, d_t, p, Field, Jet};
use super::Fields;
use crate::cas::{sum, Expr, Symbol};

/// A 3x3 matrix of expressions, row-major.
pub type Mat = [[Expr; 3]; 3];
/// A 3-vector of expressions.
pub type Vec3 = [Expr; 3];

/// Matrix product.
pub fn matmul(a: &Mat, b: &Mat) -> Mat {
    let mut m = [[Expr::zero(); 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = sum((0..3).map(|k| a[i][k] * b[k][j]));
        }
    }
    m
}

/// Transpose.
pub fn transpose(a: &Mat) -> Mat {
    let mut m = [[Expr::zero(); 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = a[j][i];
        }
    }
    m
}

/// Matrix times vector.
pub fn matvec(a: &Mat, v: &Vec3) -> Vec3 {
    let mut r = [Expr::zero(); 3];
    for (i, x) in r.iter_mut().enumerate() {
        *x = sum((0..3).map(|k| a[i][k] * v[k]));
    }
    r
}

/// Apply `f` to every entry.
pub fn map_mat(a: &Mat, mut f: impl FnMut(Expr) -> Expr) -> Mat {
    let mut m = [[Expr::zero(); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = f(a[i][j]);
        }
    }
    m
}

/// The axial vector `(K23, K31, K12)` of a skew matrix `K`.
pub fn axial(k: &Mat) -> Vec3 {
    [k[1][2], k[2][0], k[0][1]]
}

/// Elementary rotation about x by the angle with cosine `c`, sine `s` (Eq. 2).
pub fn r1(c: Expr, s: Expr) -> Mat {
    let (o, l) = (Expr::zero(), Expr::one());
    [[l, o, o], [o, c, s], [o, -s, c]]
}

/// Elementary rotation about y (Eq. 3).
pub fn r2(c: Expr, s: Expr) -> Mat {
    let (o, l) = (Expr::zero(), Expr::one());
    [[c, o, -s], [o, l, o], [s, o, c]]
}

/// Elementary rotation about z (Eq. 4).
pub fn r3(c: Expr, s: Expr) -> Mat {
    let (o, l) = (Expr::zero(), Expr::one());
    [[c, s, o], [-s, c, o], [o, o, l]]
}

/// The kinematics of one field set, built once from the jets.
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// The active fields (planar: `w = gamma = 0`).
    pub fields: Fields,
    /// `v1, w1, g0` as expressions (zero when inactive).
    pub v1: Expr,
    /// `w1` (zero in the plane).
    pub w1: Expr,
    /// `g0` (zero in the plane).
    pub g0: Expr,
    /// `r = sqrt(p^2 + v1^2)` (Eq. 6).
    pub r: Expr,
    /// `1 + e = sqrt(p^2 + v1^2 + w1^2)` (Eq. 5-6).
    pub one_plus_e: Expr,
    /// `R = R1(gamma) R2(beta) R3(alpha)` (Eq. 2-5).
    pub r_mat: Mat,
    /// `D_s R`.
    pub r_s: Mat,
    /// `D_t R`.
    pub r_t: Mat,
}

impl Kinematics {
    /// Build `R`, `D_s R`, `D_t R` for `fields`.
    pub fn new(fields: Fields) -> Kinematics {
        let pe = p().expr();
        let v1 = Jet::s(Field::V, 1).expr();
        let (w1, g0) = match fields {
            Fields::Spatial => (Jet::s(Field::W, 1).expr(), Jet::s(Field::Gamma, 0).expr()),
            Fields::Planar => (Expr::zero(), Expr::zero()),
        };
        let r = (pe.powi(2) + v1.powi(2)).sqrt();
        let one_plus_e = (pe.powi(2) + v1.powi(2) + w1.powi(2)).sqrt();
        let (ca, sa) = (pe / r, v1 / r);
        let (cb, sb) = (r / one_plus_e, -(w1 / one_plus_e));
        let (cg, sg) = (g0.cos(), g0.sin());
        let r_mat = matmul(&r1(cg, sg), &matmul(&r2(cb, sb), &r3(ca, sa)));
        let r_s = map_mat(&r_mat, d_s);
        let r_t = map_mat(&r_mat, d_t);
        Kinematics {
            fields,
            v1,
            w1,
            g0,
            r,
            one_plus_e,
            r_mat,
            r_s,
            r_t,
        }
    }

    /// The Euler angle `alpha = atan2(v1, p)` (Eq. 4), in its trigonometric form.
    pub fn alpha(&self) -> Expr {
        self.v1.atan2(p().expr())
    }

    /// The Euler angle `beta = -atan(w1 / r)` (Eq. 3).
    pub fn beta(&self) -> Expr {
        -(self.w1 / self.r).atan()
    }

    /// The curvatures `kappa = axial(D_s R R^T)` in the section frame (Eq. 7); exactly
    /// `kappa_x = g1 + w1 (p v2 - v1 u2) / (r^2 (1 + e))`, and at zero orientation
    /// `kappa = (g1, -w2 / p, v2 / p)` (Eq. 12).
    pub fn kappa(&self) -> Vec3 {
        axial(&matmul(&self.r_s, &transpose(&self.r_mat)))
    }

    /// The angular velocity `Omega = axial(D_t R R^T)` in the section frame (Eq. 8).
    pub fn omega(&self) -> Vec3 {
        axial(&matmul(&self.r_t, &transpose(&self.r_mat)))
    }

    /// `C` of Eq. 9: `Omega = e1 gamma_t + C d'_t`, i.e. `C_ij = d Omega_i / d(d'_j)_t`
    /// with `d' = (u1, v1, w1)` (Omega is linear in the rates).
    pub fn c_mat(&self) -> Mat {
        let om = self.omega();
        let rates = [
            Jet::new(Field::U, 1, 1),
            Jet::new(Field::V, 1, 1),
            Jet::new(Field::W, 1, 1),
        ];
        let mut c = [[Expr::zero(); 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                c[i][j] = om[i].diff(rates[j].symbol());
            }
        }
        c
    }

    /// The position of the material point `(s, y, z)`: `xi = [s + u, v, w] + R^T [0, y, z]`
    /// (Eq. 10), in the symbols `s, y, z`.
    pub fn position(&self) -> Vec3 {
        let s = Symbol::new("s").expr();
        let d = self.centroid();
        let off = matvec(&transpose(&self.r_mat), &section_point());
        [s + d[0] + off[0], d[1] + off[1], d[2] + off[2]]
    }

    /// The displacement field `Delta = [u, v, w] + (R^T - I) [0, y, z]` (Eq. 10).
    pub fn displacement(&self) -> Vec3 {
        let d = self.centroid();
        let y = section_point();
        let off = matvec(&transpose(&self.r_mat), &y);
        [
            d[0] + off[0] - y[0],
            d[1] + off[1] - y[1],
            d[2] + off[2] - y[2],
        ]
    }

    /// The centroid displacement `d = [u, v, w]` (`w = 0` in the plane).
    pub fn centroid(&self) -> Vec3 {
        let w = match self.fields {
            Fields::Spatial => Jet::s(Field::W, 0).expr(),
            Fields::Planar => Expr::zero(),
        };
        [Jet::s(Field::U, 0).expr(), Jet::s(Field::V, 0).expr(), w]
    }
}

/// The section point `[0, y, z]` in the symbols `y, z`.
pub fn section_point() -> Vec3 {
    [
        Expr::zero(),
        Symbol::new("y").expr(),
        Symbol::new("z").expr(),
    ]
}
