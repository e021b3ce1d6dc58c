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
pub mod compare;
pub mod output;
pub mod problem;
pub mod scene;
pub mod solution;
pub mod solve;
pub mod validity;

// The faer-free numerical core (crate `enbeam-numerics`, compiled in parallel with faer on
// a cold build), re-exported under the paths it has always had here.
pub use enbeam_numerics::{
    banded, basis, block_tridiagonal, double_double, element_data, element_loop, error, generated,
    kernel, mesh, BUILD_REPORT,
};

pub use error::{Error, Result};
pub use problem::{
    Analysis, End, Field, FieldsChoice, Initial, MomentKind, PointLoad, Problem, Section,
    TangentPrecision, Theory,
};
pub use solution::Solution;
