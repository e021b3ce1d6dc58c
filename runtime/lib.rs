//! enbeam: the Galerkin finite-element runtime for the enhanced nonlinear 3D Euler-Bernoulli beam.
//!
//! Point kernels (generated from the symbolic derivation, see [`kernel`]) map the jets of
//! the fields at a quadrature point to generalized stresses; this crate discretises the
//! beam ([`basis`], [`mesh`]), assembles residuals and tangents ([`assembly`]) and solves
//! static, dynamic and modal problems ([`solve`]). Problems come from TOML scenes
//! ([`scene`]) or the [`Problem`] builder; results are a typed [`Solution`] and files
//! ([`output`]).
#![warn(missing_docs)]
// Index loops over local basis functions read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod assembly;
pub mod banded;
pub mod basis;
pub mod block_tridiagonal;
pub mod compare;
pub mod element_loop;
pub mod error;
pub mod kernel;
pub mod mesh;
pub mod output;
pub mod problem;
pub mod scene;
pub mod solution;
pub mod solve;
pub mod validity;

/// The emitted point kernels (`generated/`, written by the code generator).
#[path = "../generated/mod.rs"]
#[allow(missing_docs, clippy::all, clippy::pedantic, unused)]
#[rustfmt::skip]
pub mod generated;

pub use error::{Error, Result};
pub use problem::{
    Analysis, End, Field, FieldsChoice, Initial, MomentKind, PointLoad, Problem, Section, Theory,
};
pub use solution::Solution;
