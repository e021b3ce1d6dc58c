// PLACEHOLDER: replaced by codegen
//! Hand-written placeholder of the `naive_planar_dynamic` kernel (closed forms of EQUATIONS.md).

use super::super::placeholder as P;
use crate::kernel::{KernelInfo, OpCounts, PointKernel, SectionConstants};

/// Dense tangent pattern.
const PATTERN: [(u8, u8); 16] = P::dense::<16>(4);

/// The variant's description.
pub static INFO: KernelInfo = KernelInfo {
    name: "naive_planar_dynamic",
    theory: "naive",
    fields: "planar",
    dynamic: true,
    aliases: &["enhanced_planar_dynamic"],
    jets: &["u1", "u2", "v1", "v2"],
    tangent_pattern: &PATTERN,
    inertia_jets: &["u", "v", "u1", "v1"],
    mass_pattern: &[(0, 0), (1, 1), (3, 3)],
    gyro_pattern: &[],
    inertia_stiffness_pattern: &[(3, 2)],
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
        P::eval(P::Theory::Naive, q, c, n, None);
    }
    fn stress_tangent(&self, q: &[f64], c: &SectionConstants, n: &mut [f64], t: &mut [f64]) {
        P::eval(P::Theory::Naive, q, c, n, Some(t));
    }
    fn inertia(
        &self,
        qd: &[f64],
        _qv: &[f64],
        qa: &[f64],
        c: &SectionConstants,
        f: &mut [f64],
        mass: &mut [f64],
        _gyro: &mut [f64],
        stiffness: &mut [f64],
    ) {
        P::inertia(true, qd, qa, c, f, mass, stiffness);
    }
}
