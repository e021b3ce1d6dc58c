//! enbeam: the Galerkin finite-element runtime for the enhanced nonlinear 3D Euler-Bernoulli beam.

pub mod kernel;

// Emitted by build.rs (prettyplease-formatted, byte-checked by tests/codegen_fresh.rs):
// rustfmt must leave it alone.
#[rustfmt::skip]
#[path = "../generated/mod.rs"]
pub mod generated;
