//! The paper's derivation on the CAS (see issue: derivation).
