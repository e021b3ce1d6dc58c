//! The integration tests of the runtime, compiled as one test binary (`cargo test --test it`):
//! one module per former `tests/*.rs` file. One binary links the enbeam library and its
//! dependencies once instead of once per file (docs/ARCHITECTURE.md, "Tests"). Run one group
//! with its module path, e.g. `cargo test --release --test it scene_fuzz::`.

mod auto_mesh;
mod banded_lu;
mod basis_props;
mod block_tridiagonal;
mod cli_errors;
mod codegen_fresh;
mod codegen_kernels;
mod compare_cli;
mod dynamics_energy;
mod dynamics_long;
mod element_loop;
mod interrupt;
mod lib_units;
mod newton_floor;
mod plots;
mod precision_audit;
mod rod_shooting;
mod rod_theory;
mod runtime_cli;
mod runtime_linear;
mod runtime_nonlinear;
mod runtime_scene;
mod scene_fuzz;
mod solver_extremes;
mod solver_paths;
mod solver_references;
mod stability;
mod torsion_constant;
