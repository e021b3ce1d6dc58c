//! What the element loops read of a discretisation: the space, the quadrature, the dof
//! numbering and CSC pattern, the kernel and its jets ([`ElementData`]), and the admissible
//! domain of a point's jets ([`admissible`]).
//!
//! The runtime's `Discretization` (crate `enbeam`, module `assembly`) owns one and derefs to
//! it: this part lives here, in the faer-free crate, so that the specialised element loops
//! ([`crate::element_loop`]) are compiled while faer is (docs/ARCHITECTURE.md, "Crates").

use crate::basis::Space;
use crate::element_loop::BasisTables;
use crate::error::{Error, Result};
use crate::kernel::{PointKernel, SectionConstants};

/// The discretisation as the element loops see it: space, quadrature, dof numbering, CSC
/// pattern, kernel. Built once by `Discretization::new`; every field is read-only after.
pub struct ElementData {
    /// The scalar space shared by all fields.
    pub space: Space,
    /// Number of fields (2 or 4).
    pub nf: usize,
    /// Total number of dofs.
    pub ndof: usize,
    /// Free index of each global dof (`usize::MAX` if fixed).
    pub free_of: Vec<usize>,
    /// Global dof of each free index.
    pub global_of: Vec<usize>,
    /// Quadrature points and weights on [-1, 1].
    pub quad: (Vec<f64>, Vec<f64>),
    /// CSC column pointers of the free x free pattern.
    pub col_ptr: Vec<usize>,
    /// CSC row indices.
    pub row_idx: Vec<usize>,
    /// First stored free row of each free column (the column's rows are contiguous).
    pub first_row: Vec<usize>,
    /// Section constants for the stress kernel.
    pub consts: SectionConstants,
    /// The stress kernel (also the inertia kernel when dynamic).
    pub kernel: &'static dyn PointKernel,
    /// `(field, derivative order)` of each stress jet, in the kernel's order.
    pub jets: Vec<(usize, usize)>,
    /// `(field, derivative order)` of each inertia jet, in the kernel's order.
    pub ijets: Vec<(usize, usize)>,
    /// Whether rotary inertia is on.
    pub rotary: bool,
    /// Whether the kernel is the `rod`'s, whose Euler-angle chart is singular where the
    /// tangent turns to +-z (checked at every point instead of `1 + u' > 0`).
    pub rod_chart: bool,
    /// Basis values at the quadrature points of the distinct elements (for the specialised
    /// loops; empty when they are not used).
    pub tables: BasisTables,
}

/// The rod's Euler-angle chart is declared singular where `cos(beta)^2 = (p^2 + v'^2) /
/// (1 + e)^2` falls below this (the tangent within 1e-4 rad of +-z): `R`'s first two angles
/// are undefined there and the kernels' `1 / (p^2 + v'^2)` loses every digit.
pub const ROD_CHART_LIMIT: f64 = 1e-8;

/// Whether the rod's Euler-angle chart is regular at the tangent `(p, v', w')`:
/// `p^2 + v'^2 > ROD_CHART_LIMIT (1 + e)^2` (false for non-finite values).
#[inline]
pub fn rod_chart_regular(p: f64, v1: f64, w1: f64) -> bool {
    let r2 = p * p + v1 * v1;
    let e2 = r2 + w1 * w1;
    r2.is_finite() && e2.is_finite() && r2 > ROD_CHART_LIMIT * e2 && r2 > 0.0
}

/// The admissibility of the jets `(p, v', w')` at `s`: `1 + u' > 0` for the
/// zero-orientation and exact theories (their admissible domain), the rod's chart otherwise.
#[inline]
pub fn admissible(rod_chart: bool, s: f64, p: f64, v1: f64, w1: f64) -> Result<()> {
    if rod_chart {
        if rod_chart_regular(p, v1, w1) {
            return Ok(());
        }
        let r2 = p * p + v1 * v1;
        let e2 = r2 + w1 * w1;
        return Err(Error::Inadmissible {
            s,
            what: format!(
                "the rod's Euler-angle chart is singular: the tangent (1 + u', v', w') = ({p:.6e}, {v1:.6e}, {w1:.6e}) points along +-z (p^2 + v'^2 = {r2:.3e} of |tangent|^2 = {e2:.3e}; at most {ROD_CHART_LIMIT:e} is refused); the Euler angles alpha = atan2(v', 1 + u'), beta = -atan(w' / sqrt((1 + u')^2 + v'^2)) are undefined there"
            ),
        });
    }
    if p.is_nan() || p <= 0.0 {
        return Err(Error::Inadmissible {
            s,
            what: format!("1 + u' = {p} <= 0"),
        });
    }
    Ok(())
}

/// Coefficients of the inertia contributions to the matrix: `cm M + cg G + ck K_inertia`.
#[derive(Clone, Copy, Debug)]
pub struct InertiaCoeffs {
    /// Mass coefficient.
    pub cm: f64,
    /// Gyroscopic coefficient.
    pub cg: f64,
    /// Inertia-stiffness coefficient.
    pub ck: f64,
}

impl ElementData {
    /// The constants the inertia kernel is called with and the polar inertia `rho (Iy +
    /// Iz)` the runtime adds itself: with rotary inertia off the kernel sees `Iy = Iz = 0`
    /// (every bending rotary term vanishes) and torsion keeps its polar inertia.
    #[inline]
    pub fn inertia_constants(&self) -> (SectionConstants, f64) {
        let mut consts = self.consts;
        let polar = self.consts.rho * (self.consts.iy + self.consts.iz);
        if !self.rotary {
            consts.iy = 0.0;
            consts.iz = 0.0;
        }
        (consts, polar)
    }

    /// The coordinate of quadrature point `iq` of element `e`.
    #[inline]
    pub fn point_s(&self, e: usize, iq: usize) -> f64 {
        let (a, b) = (self.space.nodes[e], self.space.nodes[e + 1]);
        a + 0.5 * (b - a) * (self.quad.0[iq] + 1.0)
    }

    /// The position of free row 0 of free column `col` in the CSC values (entry `(row, col)`
    /// is at `column_base(col) + row`; rows outside the column's range are not stored).
    #[inline]
    pub fn column_base(&self, col: usize) -> usize {
        self.col_ptr[col] - self.first_row[col]
    }
}
