//! local stub (untracked)
