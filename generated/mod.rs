// PLACEHOLDER: replaced by codegen
//! Generated point kernels (hand-written placeholders until the code generator lands).
#![allow(missing_docs)]

/// The emitted kernel variants.
pub mod kernels {
    pub mod enhanced_3d_static;
    pub mod enhanced_3d_dynamic;
    pub mod naive_3d_static;
    pub mod naive_3d_dynamic;
    pub mod naive_planar_static;
    pub mod naive_planar_dynamic;
    pub mod linear_3d_static;
    pub mod linear_3d_dynamic;
    pub mod linear_planar_static;
    pub mod linear_planar_dynamic;
}
mod placeholder;

/// Every emitted kernel.
pub static KERNELS: &[&dyn crate::kernel::PointKernel] = &[
    &kernels::enhanced_3d_static::Kernel,
    &kernels::enhanced_3d_dynamic::Kernel,
    &kernels::naive_3d_static::Kernel,
    &kernels::naive_3d_dynamic::Kernel,
    &kernels::naive_planar_static::Kernel,
    &kernels::naive_planar_dynamic::Kernel,
    &kernels::linear_3d_static::Kernel,
    &kernels::linear_3d_dynamic::Kernel,
    &kernels::linear_planar_static::Kernel,
    &kernels::linear_planar_dynamic::Kernel,
];
