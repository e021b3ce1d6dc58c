//! enbeam-codegen: lowers derived weak forms to straight-line Rust kernels.
