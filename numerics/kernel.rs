//! The point-kernel calling convention shared by `generated/` and the runtime.
//!
//! A point kernel is evaluated once per quadrature point. It knows nothing of elements:
//! it maps the *jets* (the field derivatives at the point) to the generalized stresses
//! `N_j` (the coefficient of `delta jet_j` in the virtual work density) and their
//! derivatives. The runtime contracts them with basis values (`B^T N`, `B^T D B`).
//!
//! Stress jets, in this order:
//! - `3d`:     `u1, u2, v1, v2, w1, w2, g0, g1`
//! - `planar`: `u1, u2, v1, v2`
//!
//! Inertia jets (dynamic variants only), in this order:
//! - `3d`:     `u, v, w, u1, v1, w1, g0`
//! - `planar`: `u, v, u1, v1`
//!
//! The inertia virtual work density is `sum_k F_k delta(inertia jet_k)` with
//! `F = F(qd, qv, qa)` (displacement, velocity and acceleration values of the inertia jets).
//!
//! Sparse outputs (tangent, mass, gyroscopic, inertia-stiffness) are stored as the values
//! of their structural non-zeros, in the order of the `(row, col)` pattern in [`KernelInfo`].

/// Material and section constants read by every kernel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionConstants {
    /// Young's modulus `E`.
    pub e: f64,
    /// Shear modulus `G`.
    pub g: f64,
    /// Area `A`.
    pub a: f64,
    /// Second moment `Iy = int z^2 dA`.
    pub iy: f64,
    /// Second moment `Iz = int y^2 dA`.
    pub iz: f64,
    /// Density `rho`.
    pub rho: f64,
}

/// Operation counts of a straight-line program.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCounts {
    /// Additions and subtractions.
    pub adds: u32,
    /// Multiplications.
    pub muls: u32,
    /// Divisions (including reciprocals).
    pub divs: u32,
    /// Square roots.
    pub sqrts: u32,
    /// Transcendental calls (sin, cos, atan, exp, ln, non-integer powers).
    pub transcendental: u32,
}

/// Static description of one emitted kernel variant.
#[derive(Clone, Copy, Debug)]
pub struct KernelInfo {
    /// Variant name `theory_fields_inertia`, e.g. `enhanced_3d_static`.
    pub name: &'static str,
    /// `enhanced`, `naive`, `linear` or `exact`.
    pub theory: &'static str,
    /// `3d` or `planar`.
    pub fields: &'static str,
    /// Whether the kernel provides inertia.
    pub dynamic: bool,
    /// Other variant names that are identical to this one and resolve to it.
    pub aliases: &'static [&'static str],
    /// Stress jet names, in input order.
    pub jets: &'static [&'static str],
    /// Structural non-zeros `(j, k)` of `dN_j / d jet_k`.
    pub tangent_pattern: &'static [(u8, u8)],
    /// Inertia jet names (empty for static variants).
    pub inertia_jets: &'static [&'static str],
    /// Structural non-zeros of `dF_j / d qa_k` (mass).
    pub mass_pattern: &'static [(u8, u8)],
    /// Structural non-zeros of `dF_j / d qv_k` (gyroscopic).
    pub gyro_pattern: &'static [(u8, u8)],
    /// Structural non-zeros of `dF_j / d qd_k` (inertia stiffness).
    pub inertia_stiffness_pattern: &'static [(u8, u8)],
    /// Operation counts of stress + tangent before optimisation.
    pub ops_before: OpCounts,
    /// Operation counts of stress + tangent after optimisation.
    pub ops_after: OpCounts,
    /// Hash of the derivation source that produced this kernel.
    pub source_hash: &'static str,
}

/// One emitted kernel. Implemented by unit structs in `generated/kernels/*.rs`.
///
/// Slices must have the lengths given by [`KernelInfo`]; kernels may panic otherwise
/// (the runtime sizes every buffer from the info, never from user data).
pub trait PointKernel: Sync {
    /// The variant's static description.
    fn info(&self) -> &'static KernelInfo;
    /// `n[j] = N_j(q)`.
    fn stress(&self, q: &[f64], c: &SectionConstants, n: &mut [f64]);
    /// `n[j] = N_j(q)` and `t[i] = dN_j/dq_k` at `tangent_pattern[i] = (j, k)`.
    fn stress_tangent(&self, q: &[f64], c: &SectionConstants, n: &mut [f64], t: &mut [f64]);
    /// Inertia forces `f` and their derivatives (values on the mass, gyro and inertia-stiffness
    /// patterns). Static variants leave the outputs untouched.
    #[allow(clippy::too_many_arguments)]
    fn inertia(
        &self,
        qd: &[f64],
        qv: &[f64],
        qa: &[f64],
        c: &SectionConstants,
        f: &mut [f64],
        mass: &mut [f64],
        gyro: &mut [f64],
        stiffness: &mut [f64],
    ) {
        let _ = (qd, qv, qa, c, f, mass, gyro, stiffness);
    }
}
