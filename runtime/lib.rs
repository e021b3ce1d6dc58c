//! enbeam: the Galerkin finite-element runtime for the enhanced nonlinear 3D Euler-Bernoulli beam.

pub mod kernel;

#[path = "../generated/mod.rs"]
pub mod generated;
