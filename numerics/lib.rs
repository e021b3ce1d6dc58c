//! The faer-free numerical core of enbeam: the generated point kernels ([`generated`],
//! [`kernel`]), the specialised element loops ([`element_loop`]) and what they read
//! ([`element_data`], [`basis`], [`mesh`]), and the banded and block-tridiagonal LU
//! ([`banded`], [`block_tridiagonal`]).
//!
//! A crate of its own so that cargo compiles it while it compiles faer (whose front end
//! alone takes ~37 s of one core on a cold build): the `enbeam` runtime depends on both and
//! re-exports every module here under its old path (`enbeam::element_loop`, ...).
//! docs/ARCHITECTURE.md, "Crates", and docs/BENCHMARKS.md, "Cold build", give the figures.
#![warn(missing_docs)]
// Index loops over local basis functions read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod banded;
pub mod basis;
pub mod block_tridiagonal;
pub mod double_double;
pub mod element_data;
pub mod element_loop;
pub mod error;
pub mod kernel;
pub mod mesh;

/// The emitted point kernels (`generated/`, written by the code generator).
#[path = "../generated/mod.rs"]
#[allow(missing_docs, clippy::all, clippy::pedantic, unused)]
#[rustfmt::skip]
pub mod generated;

pub use error::{Error, Result};

/// The build script's report (`$OUT_DIR/build_report.json`: timings, kernels, operation
/// counts), shown by `enbeam kernels`.
pub const BUILD_REPORT: &str = include_str!(concat!(env!("OUT_DIR"), "/build_report.json"));
