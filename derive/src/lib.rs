//! enbeam-derive: a small exact computer-algebra engine ([`cas`]) and, on top of it, the
//! derivation of the enhanced nonlinear 3D Euler-Bernoulli beam theory (Zohoor &
//! Khorsandijou 2008) under each ordering of variation and substitution ([`beam`]).

pub mod beam;
pub mod cas;
