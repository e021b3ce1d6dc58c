// PLACEHOLDER: replaced by codegen
//! Hand-written placeholder of the `linear_3d_dynamic` kernel (closed forms of EQUATIONS.md).

use super::super::placeholder as P;
use crate::kernel::{KernelInfo, OpCounts, PointKernel, SectionConstants};

/// Dense tangent pattern.
const PATTERN: [(u8, u8); 64] = P::dense::<64>(8);

/// The variant's description.
pub static INFO: KernelInfo = KernelInfo {
    name: "linear_3d_dynamic",
    theory: "linear",
    fields: "3d",
    dynamic: true,
    aliases: &[],
    jets: &["u1", "u2", "v1", "v2", "w1", "w2", "g0", "g1"],
    tangent_pattern: &PATTERN,
    inertia_jets: &["u", "v", "w", "u1", "v1", "w1", "g0"],
    mass_pattern: &[(0, 0), (1, 1), (2, 2), (4, 4), (5, 5), (6, 6)],
    gyro_pattern: &[],
    inertia_stiffness_pattern: &[(4, 3), (5, 3)],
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
        P::eval(P::Theory::Linear, q, c, n, None);
    }
    fn stress_tangent(&self, q: &[f64], c: &SectionConstants, n: &mut [f64], t: &mut [f64]) {
        P::eval(P::Theory::Linear, q, c, n, Some(t));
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
        P::inertia(false, qd, qa, c, f, mass, stiffness);
    }
}
