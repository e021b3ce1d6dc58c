//! The library's error type.

/// Everything that can go wrong before or while solving (non-convergence is not an error:
/// it is reported in `enbeam`'s `Solution` with the last converged state).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene file or problem definition is invalid; the message names the key.
    #[error("{0}")]
    Invalid(String),
    /// No emitted kernel has the requested variant name.
    #[error("no kernel variant `{name}` was emitted (available: {available})")]
    UnknownVariant {
        /// Requested name.
        name: String,
        /// Names and aliases of the emitted kernels.
        available: String,
    },
    /// A state outside the admissible domain (`1 + u' <= 0`, non-finite stresses).
    #[error("inadmissible state at s = {s}: {what}")]
    Inadmissible {
        /// Arc length of the offending quadrature point.
        s: f64,
        /// What is wrong.
        what: String,
    },
    /// The linear solver failed (singular tangent: a missing boundary condition?).
    #[error("linear solver: {0}")]
    Linear(String),
    /// Reading or writing files. The OS error is part of the message (not a separate
    /// `source`), so a chain printer shows it once.
    #[error("{path}: {cause}")]
    Io {
        /// File involved.
        path: String,
        /// Underlying error.
        cause: std::io::Error,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Builds an [`Error::Invalid`].
pub fn invalid(msg: impl Into<String>) -> Error {
    Error::Invalid(msg.into())
}
