//! The typed result of a solve.

use crate::assembly::Discretization;

/// Newton history of one load step or time step.
#[derive(Clone, Debug, Default)]
pub struct StepReport {
    /// Load factor (statics) or time (dynamics) at the end of the step.
    pub at: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// Relative residual `|R| / |F|` before each iteration and after the last.
    pub residuals: Vec<f64>,
    /// Relative increments `|dq| / |q|` of each iteration.
    pub increments: Vec<f64>,
    /// Whether the step converged.
    pub converged: bool,
    /// Converged at the round-off floor after the residual stopped decreasing.
    pub stagnated: bool,
    /// Why the step failed, if it did.
    pub failure: Option<String>,
    /// Trial states checked with the residual alone (no tangent) because quadratic
    /// convergence predicted them converged ([`crate::solve::newton::newton`]).
    pub residual_only_checks: usize,
    /// Iterations of the floor phase: at the round-off floor of a fine mesh, the Anderson-
    /// accelerated chord iteration (a residual-only assembly and a solve with the factors of
    /// the tangent where the phase started, no new tangent; [`crate::solve::newton`]);
    /// included in `iterations`.
    pub accelerated: usize,
    /// Iterations of the chord finish: once Newton converges fast, the last iterations of a
    /// step reuse the factors of the last tangent (a residual-only assembly and a solve
    /// each, no new tangent; [`crate::solve::newton`]); included in `iterations`.
    pub chord: usize,
    /// Double-double refinements of the step's linear solves tried on a fine mesh (each a
    /// residual of the linear system and a solve with the same factors,
    /// [`crate::solve::newton`]), the rejected ones included.
    pub refinements: usize,
    /// Of `refinements`, those rejected (the correction did not halve the last one and was
    /// not applied).
    pub refinements_rejected: usize,
    /// Of `refinements`, those whose correction did not halve the last one and which GMRES
    /// solved instead, preconditioned with the same factors (not counted in
    /// `refinements_rejected`; [`crate::solve::newton::FloorAcceleration::gmres`]).
    pub refinements_gmres: usize,
}

/// Kind of an eigenvalue `lambda = omega^2` of the linearised problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeKind {
    /// Real positive: a vibration frequency.
    Stable,
    /// Real negative: divergence (buckling) of a pre-stressed state.
    Negative,
    /// Complex: flutter-type instability (the tangent is not symmetric).
    Complex,
    /// Zero up to round-off (`|lambda| <= 1e-10 max |lambda|`): a rigid-body mode of an
    /// unrestrained beam.
    Rigid,
}

impl ModeKind {
    /// Lower-case name.
    pub fn name(&self) -> &'static str {
        match self {
            ModeKind::Stable => "stable",
            ModeKind::Negative => "negative",
            ModeKind::Complex => "complex",
            ModeKind::Rigid => "rigid",
        }
    }
}

/// One eigenpair of `K phi = omega^2 M phi`.
#[derive(Clone, Debug)]
pub struct Mode {
    /// `omega^2 = (re, im)`.
    pub eigenvalue: (f64, f64),
    /// `omega` (principal square root), rad/s.
    pub omega: (f64, f64),
    /// Classification.
    pub kind: ModeKind,
    /// Real part of the (phase-normalised) mode shape, global coefficients, max-normalised.
    pub shape: Vec<f64>,
}

/// Kind of the first instability on a stability analysis's load path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CriticalKind {
    /// A real eigenvalue of the tangent crossed zero (buckling, or a limit point).
    Divergence,
    /// `K x = omega^2 M x` got a complex-conjugate pair of `omega^2` with `K` still regular.
    Flutter,
    /// No instability up to `max_load_factor`.
    None,
}

impl CriticalKind {
    /// `"divergence"`, `"flutter"` or `"none"` (the strings of summary.json).
    pub fn name(&self) -> &'static str {
        match self {
            CriticalKind::Divergence => "divergence",
            CriticalKind::Flutter => "flutter",
            CriticalKind::None => "none",
        }
    }
}

/// The result of a stability analysis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Critical {
    /// Critical load factor (multiplies the problem's loads); `None` when no instability
    /// was found.
    pub load_factor: Option<f64>,
    /// What happens there.
    pub kind: CriticalKind,
}

/// A sample of a dynamic history.
#[derive(Clone, Copy, Debug)]
pub struct HistoryPoint {
    /// Time.
    pub t: f64,
    /// `[u, v, w, gamma]` at `s = L`.
    pub tip: [f64; 4],
}

/// Wall-clock timings (seconds).
#[derive(Clone, Copy, Debug, Default)]
pub struct Timings {
    /// Setup (discretisation, pattern, symbolic analysis).
    pub setup: f64,
    /// Assembly of residuals and tangents.
    pub assembly: f64,
    /// Linear solves (numeric LU and triangular solves) or eigen solve.
    pub linear: f64,
    /// The part of `linear` spent refining the Newton corrections at the round-off floor
    /// (Newton solves on fine meshes: double-double residuals of the linear system, solves with
    /// the kept factors, GMRES); `linear - refinement` is the factorisations and their
    /// first solves.
    pub refinement: f64,
    /// Everything.
    pub total: f64,
    /// The same solve repeated in the same process (`enbeam solve --repeat N`), if asked.
    pub repeat: Option<RepeatTimings>,
}

/// Timings of a solve repeated in one process after its first run (`enbeam solve --repeat
/// N`): caches, branch predictors and the allocator are warm, as in a library that solves
/// many problems; the first run of a process also pays page faults and cold code.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RepeatTimings {
    /// Number of repeated solves (after the first).
    pub solves: usize,
    /// Median `total` of the repeats (seconds).
    pub total_median: f64,
    /// Smallest `total` of the repeats (seconds).
    pub total_min: f64,
    /// Median `assembly` of the repeats (seconds).
    pub assembly_median: f64,
    /// Median `linear` of the repeats (seconds).
    pub linear_median: f64,
    /// Median `refinement` of the repeats (seconds).
    pub refinement_median: f64,
}

/// Generalized stress resultants at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resultants {
    /// Axial force `N_u1`.
    pub axial: f64,
    /// Torque `N_g1`.
    pub torque: f64,
    /// Bending moment about y, `-N_w2`.
    pub my: f64,
    /// Bending moment about z, `N_v2`.
    pub mz: f64,
}

/// The result of solving a [`crate::Problem`].
pub struct Solution {
    /// The kernel variant that ran.
    pub variant: String,
    /// `static`, `dynamic`, `modal` or `stability`.
    pub analysis: &'static str,
    /// Whether the analysis completed (all steps converged).
    pub converged: bool,
    /// Failure or warning message.
    pub message: Option<String>,
    /// Statement of the convergence criterion used.
    pub criterion: String,
    /// The discretisation (space, dofs, kernel).
    pub disc: Discretization,
    /// Global coefficients of the final (or last converged) state.
    pub q: Vec<f64>,
    /// Load factor reached (statics: 1 when converged).
    pub load_factor: f64,
    /// Newton history per step.
    pub steps: Vec<StepReport>,
    /// Dynamic tip history.
    pub history: Vec<HistoryPoint>,
    /// Eigenpairs, ascending by the real part of `omega^2` (none dropped).
    pub modes: Vec<Mode>,
    /// Stability analyses: the first instability on the load path (`None` otherwise).
    pub critical: Option<Critical>,
    /// Timings.
    pub timings: Timings,
    /// How far the answer is from its theory's assumptions (rotations, axial force, tip
    /// displacement), with warnings.
    pub validity: crate::validity::Validity,
    /// `[mesh] elements = "auto"`: the meshes solved and the estimated discretisation error
    /// of the tip (`None` for a fixed mesh).
    pub error_estimate: Option<crate::solve::refine::ErrorEstimate>,
}

impl Solution {
    /// `[u, v, w, gamma]` at `s` (zeros for fields a planar variant does not carry).
    pub fn fields_at(&self, s: f64) -> [f64; 4] {
        let f = self.disc.fields_at(&self.q, s);
        [f[0][0], f[1][0], f[2][0], f[3][0]]
    }

    /// Values, first and second derivatives `[field][order]` at `s`.
    pub fn derivatives_at(&self, s: f64) -> [[f64; 3]; 4] {
        self.disc.fields_at(&self.q, s)
    }

    /// `[u, v, w, gamma]` at `s = L`.
    pub fn tip(&self) -> [f64; 4] {
        self.fields_at(self.length())
    }

    /// Beam length.
    pub fn length(&self) -> f64 {
        *self.disc.space.nodes.last().expect("mesh has nodes")
    }

    /// Generalized stresses `N_j` at `s` in the kernel's jet order.
    pub fn stresses_at(&self, s: f64) -> Vec<f64> {
        let q = self.disc.jets_at(&self.q, s);
        let mut n = vec![0.0; q.len()];
        self.disc.kernel.stress(&q, &self.disc.consts, &mut n);
        n
    }

    /// Stress resultants at `s`.
    pub fn resultants_at(&self, s: f64) -> Resultants {
        let n = self.stresses_at(s);
        let info = self.disc.kernel.info();
        let get = |name: &str| {
            info.jets
                .iter()
                .position(|j| *j == name)
                .map(|i| n[i])
                .unwrap_or(0.0)
        };
        Resultants {
            axial: get("u1"),
            torque: get("g1"),
            my: -get("w2"),
            mz: get("v2"),
        }
    }

    /// Frequencies `Re(omega)` in rad/s of the computed modes, ascending.
    pub fn frequencies(&self) -> Vec<f64> {
        self.modes.iter().map(|m| m.omega.0).collect()
    }

    /// `[u, v, w, gamma]` of mode `k` at `s`.
    pub fn mode_at(&self, k: usize, s: f64) -> [f64; 4] {
        let f = self.disc.fields_at(&self.modes[k].shape, s);
        [f[0][0], f[1][0], f[2][0], f[3][0]]
    }

    /// Total Newton iterations.
    pub fn newton_iterations(&self) -> usize {
        self.steps.iter().map(|s| s.iterations).sum()
    }
}

impl std::fmt::Debug for Solution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solution")
            .field("variant", &self.variant)
            .field("analysis", &self.analysis)
            .field("converged", &self.converged)
            .field("message", &self.message)
            .field("tip", &self.tip())
            .field("load_factor", &self.load_factor)
            .field("steps", &self.steps.len())
            .field("modes", &self.modes.len())
            .field("history", &self.history.len())
            .field("critical", &self.critical)
            .finish_non_exhaustive()
    }
}
