//! LaTeX printer (in progress).
