// PLACEHOLDER: replaced by codegen
//! Hand-written placeholder of the `enhanced_3d_static` kernel (closed forms of EQUATIONS.md).

use super::super::placeholder as P;
use crate::kernel::{KernelInfo, OpCounts, PointKernel, SectionConstants};

/// Dense tangent pattern.
const PATTERN: [(u8, u8); 64] = P::dense::<64>(8);

/// The variant's description.
pub static INFO: KernelInfo = KernelInfo {
    name: "enhanced_3d_static",
    theory: "enhanced",
    fields: "3d",
    dynamic: false,
    aliases: &[],
    jets: &["u1", "u2", "v1", "v2", "w1", "w2", "g0", "g1"],
    tangent_pattern: &PATTERN,
    inertia_jets: &[],
    mass_pattern: &[],
    gyro_pattern: &[],
    inertia_stiffness_pattern: &[],
    ops_before: OpCounts { adds: 0, muls: 0, divs: 0, sqrts: 0, transcendental: 0 },
    ops_after: OpCounts { adds: 0, muls: 0, divs: 0, sqrts: 0, transcendental: 0 },
    source_hash: "placeholder",
};

/// The kernel.
pub struct Kernel;

impl PointKernel for Kernel {
    fn info(&self) -> &'static KernelInfo {
        &INFO
    }
    fn stress(&self, q: &[f64], c: &SectionConstants, n: &mut [f64]) {
        P::eval(P::Theory::Enhanced, q, c, n, None);
    }
    fn stress_tangent(&self, q: &[f64], c: &SectionConstants, n: &mut [f64], t: &mut [f64]) {
        P::eval(P::Theory::Enhanced, q, c, n, Some(t));
    }
}
