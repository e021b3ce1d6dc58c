//! Newton's method with a backtracking line search, and static load stepping.
//!
//! Convergence criterion (stated in every output). The relative residual is
//! `rel = |R_free|_2 / max(|R_int|_2, |lambda F_ext|_2, S_0)` (`R_int` includes the reactions at
//! fixed dofs; `S_0` is that scale at the start of the step, so a step driven by prescribed
//! values alone is measured against the imbalance it started from) and the relative increment `inc = |dq|_2 / |q|_2`. A step has converged when
//! - `rel <= tolerance`, or
//! - after at least one iteration, `rel <= max(tolerance, floor)` and `inc <= 1e-8`, where
//!   `floor = 200 eps (L / h_min)^3` is the round-off floor of the residual of a
//!   fourth-order problem (Hermite, measured: 3e-11 at 16 elements, 4e-7 at 256; on fine
//!   meshes the floor exceeds any useful tolerance and the increment decides), or
//! - at the floor, the increment stopped decreasing (no halving in 2 iterations) with
//!   `inc <= 1e-6`, or above it the residual stopped decreasing (no halving in 3
//!   consecutive full Newton steps) within 1000 x of the bound with `inc <= 1e-6`: accepted,
//!   flagged `stagnated`.
//!
//! Elsewhere, stagnation is reported as a failure with the residual it stalled at.
//!
//! At the round-off floor (fine meshes, `floor > tolerance`; statics, whose problem gives
//! the tangent's pattern, [`NewtonProblem::pattern`]) the banded LU's forward error in the
//! smooth modes, `eps cond(K)` with `cond ~ (L/h)^4` (0.1-1 at 10^4 Hermite elements),
//! makes each Newton step inexact and the iteration linear (12 iterations at 10^4 3D
//! elements, none converging at 2*10^4). Two remedies ([`FloorAcceleration`], measured by
//! `examples/newton_floor.rs`):
//! - every linear solve of such a mesh is refined with the residual of the linear system
//!   in double-double (`refine_dd`; an f64 residual does not help), which removes the
//!   LU's error where refinement contracts; where it does not (`eps cond_1(D K D)` is 26 at
//!   10^4 elements, 57 at 2*10^4, so the LU's correction of the smoothest modes is wrong by
//!   more than itself), the correction equation is solved by GMRES preconditioned with the
//!   same factors instead ([`FloorAcceleration::gmres`], `gmres.rs`; session 9: 2*10^4 3D
//!   elements 7 -> 3 iterations), and only if GMRES fails too is the refinement rejected;
//! - once the residual is at the floor and an increment is at most 0.5 (or where plain
//!   Newton would stop for stagnation at the floor), the iteration continues as the chord
//!   iteration (the factors of the tangent at that state, residual-only assemblies)
//!   accelerated by Anderson mixing (type II, Walker & Ni 2011, window 3), until the next
//!   correction is at most `1e-8 |q|`; that correction is taken as the last iteration (so
//!   the criterion above keeps its meaning: the last increment is at most 1e-8). Counted in
//!   `iterations` and in `accelerated`. The chord corrections share one set of factors: once
//!   a refinement with them is rejected (it did not contract, `refine_dd`), the later ones
//!   are not refined (measured, session 7, 10^4 3D elements: in the second load step all five
//!   chord corrections' refinements were rejected, 4.8 ms each in residual and solve; skipping
//!   them left every iterate and tip of `examples/newton_floor.rs` on the block LU's path the
//!   same and the solve 1.3-2x faster). On the block LU's path a load step refines no solve at
//!   all once one of its refinements was rejected
//!   ([`FloorAcceleration::stop_refining_after_rejection`]). Where the floor is at most
//!   [`FloorAcceleration::estimate_floor`] (1e-2) the phase also ends once the corrections
//!   contract by at most 0.1 and the geometric tail estimates the error the next one leaves
//!   below `1e-8 |q|` (`contracted_below`; Newton's quadratic steps: at 5000 3D elements
//!   1.4e-2, 2.7e-8, the last one then taken without a new solve: 3 iterations instead of 4).
//!
//! Coarse meshes (floor below the tolerance) and the dynamics (no pattern) are unchanged.
//!
//! Chord finish ([`set_chord_finish`], on by default; where the floor estimate is at most
//! [`CHORD_FLOOR_TO_TOL`] times the tolerance, before the residual reaches the floor). Once an iteration is in
//! Newton's fast phase (relative residual at most [`CHORD_RESIDUAL`], increment at most
//! [`CHORD_INCREMENT`] of the state), its full step is checked with the residual alone; if
//! that reduced the residual by [`CHORD_CONTRACTION`] or more, the rest of the step reuses
//! the factors of the tangent just used: chord steps `x <- x - K^-1 R(x)` (a residual-only
//! assembly and a back substitution each, no tangent and no factorisation), at most two,
//! while each reduces the residual by [`CHORD_CONTRACTION`] and their predicted rate
//! `2 rel_t / rel` (the quadratic term's share) lets two reach the tolerance. A chord step
//! converges on `rel <= tolerance` only (its increment, converging linearly, is no measure
//! of the error); otherwise (or once it is at the floor above the tolerance) Newton takes over
//! from the last state with a new tangent.
//! Counted in `iterations` and in `chord`. Measured on the default scene: each load step's
//! last Newton iteration (tangent, factorisation, residual check) becomes one chord step
//! (1.5e-6 -> 6e-12), the same 5 iterations, the tip within 3e-11 of Newton's per component.

use std::time::Instant;

use super::dd_residual::{residual_dd, Csc, DdPattern};
use super::{gmres, norm};
use crate::assembly::{Discretization, SparseSystem};
use crate::error::{Error, Result};
use crate::problem::{Problem, TangentPrecision};
use crate::solution::{Solution, StepReport};
use enbeam_numerics::double_double::LowParts;

/// What the Newton loop needs from a problem.
pub trait NewtonProblem {
    /// Free residual `r` at free state `x` (and the tangent into `vals` if given);
    /// returns the scale `|F|` of the relative residual.
    fn eval(&mut self, x: &[f64], r: &mut [f64], vals: Option<&mut [f64]>) -> Result<f64>;
    /// Absolute round-off floor of the residual norm (force units) that the kernels' own
    /// cancellation sets, beyond the relative floor of the settings (default none).
    fn abs_floor(&self) -> f64 {
        0.0
    }
    /// The CSC pattern `(col_ptr, row_idx)` of the free tangent that `eval` writes into
    /// `vals`, for the extra-precise residual of the linear system at the round-off floor
    /// ([`FloorAcceleration`]); `None` (the default) leaves the floor to plain Newton.
    fn pattern(&self) -> Option<(&[usize], &[usize])> {
        None
    }
    /// Where every column of [`NewtonProblem::pattern`] holds one contiguous run of rows, the
    /// first row of each column (the rows of column `c` are then `first_row[c]..first_row[c] +
    /// col_ptr[c + 1] - col_ptr[c]`), so that the double-double residual of the floor phase
    /// never reads `row_idx` (measured at 10^4 3D elements: waiting on its loads was 60 % of
    /// that residual's time); `None` (the default): the residual reads `row_idx`.
    fn contiguous_first_rows(&self) -> Option<&[usize]> {
        None
    }
    /// Where the problem assembles its tangent in double-double, the low parts of the values
    /// of its last tangent (`vals` of [`NewtonProblem::eval`] holds the high parts, which the
    /// LU factorises): the refinement's products by the tangent and GMRES's then use the pair
    /// (`refine_dd`; [`FloorAcceleration::dd_tangent`]), as f32 multiples of the power of
    /// two returned with them (`enbeam_numerics::double_double::LowParts`). `None` (the
    /// default): the f64 tangent.
    fn tangent_lo(&self) -> Option<(&[f32], f64)> {
        None
    }
}

/// Tolerances and iteration limit.
#[derive(Clone, Copy, Debug)]
pub struct NewtonSettings {
    /// Relative residual tolerance.
    pub tol: f64,
    /// Round-off floor of the relative residual.
    pub floor: f64,
    /// Maximum iterations.
    pub max_iter: usize,
}

/// The shortest element of a mesh.
fn h_min(d: &Discretization) -> f64 {
    d.space
        .nodes
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min)
}

/// Round-off floor of the relative residual for a mesh.
pub fn roundoff_floor(d: &Discretization) -> f64 {
    let l = *d.space.nodes.last().expect("nodes");
    200.0 * f64::EPSILON * (l / h_min(d)).powi(3)
}

/// How [`newton`] continues once the residual is at its round-off floor (see the module
/// doc): Anderson acceleration (type II, Walker & Ni 2011) of the fixed-point map
/// `g(x) = x + dx(x)`, `dx = -K~^-1 R(x)`, with the factors of the floor's tangent reused
/// (`chord`) or a new tangent at each iterate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorAcceleration {
    /// Anderson window `m` (number of differences kept); 0: no Anderson mixing (the chord or
    /// Newton map alone; with `refine` also 0, plain Newton at the floor as before).
    pub window: usize,
    /// Reuse the factors of the tangent at the first state at the floor (chord map: residual-
    /// only assemblies and back substitutions), else assemble and factorise at each iterate.
    pub chord: bool,
    /// The relative increment `|dq|/|q|` that ends a step at the floor (1e-8; smaller for
    /// reference solutions).
    pub increment_tol: f64,
    /// The phase starts at the floor once a Newton increment is at most this, or where plain
    /// Newton would stop for stagnation. Infinite (the default): at the first iterate at the
    /// floor. Measured (session 6, `examples/newton_floor.rs --sweep`, with `refine` 4)
    /// against 0.5, the earlier default: iterations after the floor 3D 7000 elements 4 -> 2,
    /// 10^4 5 -> 2, 2 10^4 103 -> 6, planar 5000 2 -> 1, 2 10^4 7 -> 5, the rest equal; the
    /// tips as close to the reference or closer (3D 10^4: 5.6e-10 -> 2.4e-11). An earlier
    /// session had measured 0.5 best, before the refinement of every Newton solve on fine
    /// meshes (`refine_all`) made the first floor iterate's chord tangent accurate enough.
    pub start_increment: f64,
    /// Refinements of each linear solve with the residual `b - K~ dx` of the linear system
    /// in double-double (`refine_dd`), in the floor phase; each run stops early once a
    /// refinement no longer halves the previous one or is below `REFINE_NEGLIGIBLE` (1e-13)
    /// times `|q|`. 4 (session 6, with `start_increment`
    /// infinite) against 2, the earlier default, and 3: 3D 7000 and 10^4 elements 3 -> 2
    /// iterations after the floor, tips within 2.4e-11 of the reference.
    pub refine: usize,
    /// `start_increment` where the tangent is factorised by the banded LU or faer's sparse
    /// LU instead of the block-tridiagonal one (0.5, session 5's default). Their forward
    /// error at the floor is larger (measured, session 6, 10^4 3D elements: with the first
    /// floor iterate and 4 refinements 6 iterations after the floor, tips 1.6e-8 (banded)
    /// and 2.0e-8 (sparse) from the reference; with 0.5 and 2 refinements 5, tips 2.3e-10 and
    /// 6.0e-11; 7000 3D: 5 against 4).
    pub other_lu_start_increment: f64,
    /// `refine` with the banded or sparse LU (2, session 5's default; see
    /// `other_lu_start_increment`).
    pub other_lu_refine: usize,
    /// Once a refinement was rejected in a load step (it did not contract), refine no more
    /// solves of that step. On by default; [`FloorAcceleration::for_lu`] turns it off for
    /// the banded and sparse LUs. Measured (session 7, `examples/newton_floor.rs`, 5000-2*10^4
    /// elements, 3D and planar): on the block LU's path every iteration count and tip the
    /// same, the default scene's loads on 2*10^4 elements (every refinement after the first
    /// step rejected) 2.19 -> 1.85 s; on faer's sparse path it cost iterations (3D 7000
    /// elements 4 -> 5 after the floor, 10^4 5 -> 6). The chord corrections of a floor phase
    /// stop refining after a rejection with their factors either way.
    pub stop_refining_after_rejection: bool,
    /// Also refine the Newton solves before the floor phase, from the first iteration, on
    /// meshes whose floor exceeds the tolerance (the first step's LU error of 1e-2 at 10^4
    /// elements otherwise costs 2-3 extra iterations).
    pub refine_all: bool,
    /// The largest round-off floor at which the phase also ends on the contraction estimate
    /// of `contracted_below` (1e-2, about 6000 uniform Hermite elements; 0 turns it off,
    /// for reference solutions). Above it the LU's forward error in the smooth modes (1e-2
    /// at 10^4 elements) breaks the estimate: measured at 10^4 3D elements, it ended the step
    /// after a correction of 6.6e-7 with the tip 1e-6 from the reference.
    pub estimate_floor: f64,
    /// Where a double-double refinement's correction does not contract (`eps cond(K)`
    /// above 1 in the smoothest modes, from ~5000 elements), solve that correction equation
    /// by GMRES preconditioned with the same factors (GMRES-IR, `gmres.rs`) instead of
    /// rejecting it; only on the block and banded paths, whose factors are kept. On by
    /// default (session 9); where no refinement is rejected nothing changes. Measured on the
    /// default scene's loads (`examples/newton_floor.rs`, docs/BENCHMARKS.md, "Session 9"):
    /// 10^4 elements 3 + 7 -> 3 + 4 iterations, the tip 5.2e-10 -> 1.9e-11 from the
    /// reference, 0.11 -> 0.18 s; 2*10^4 elements 10 load steps and 107 iterations (cutbacks)
    /// -> 2 steps and 3 + 6 iterations, 1.8 -> 0.6 s; the one-step 3D cantilever at 2*10^4
    /// elements 7 -> 3 iterations.
    pub gmres: bool,
    /// On meshes whose round-off floor exceeds [`DD_TANGENT_FLOOR`] (and where the problem
    /// leaves the precision to [`TangentPrecision::Auto`]), assemble the statics' tangent
    /// with its scatter compensated ([`Discretization::assemble_compensated`]) and refine
    /// with the low parts ([`NewtonProblem::tangent_lo`]): the LU factorises the same f64
    /// values as without, but the refinement's and GMRES's products see the sum of the
    /// element matrices to about `eps^2`, so Newton's corrections are those of the assembled
    /// tangent beyond f64. With the f64 sum alone its rounding (one ulp of entries of size
    /// `EI/h^3`) limits Newton, from a deformed state, to a linear rate of about the floor
    /// estimate (session 10). On by default since session 11, when the compensated scatter
    /// in the specialised loop replaced session 10's fully double-double generic loop (38 ms
    /// a tangent at 10^4 3D elements, 1.75-3x the solve time): measured
    /// (`examples/newton_floor.rs`, docs/BENCHMARKS.md "Session 11"), the default scene's
    /// loads in two load steps take 3 + 2 iterations instead of 3 + 4 at 10^4 elements and
    /// 3 + 5 at 2*10^4, in 1.01x and 0.77x the time, the tips 3-300x closer to the
    /// reference; the one-step cantilevers keep their iterations and take 0.91-1.15x as long
    /// (best of 5 in one process, the low parts in f32).
    /// `false`: the f64 tangent alone (for comparisons).
    pub dd_tangent: bool,
}

/// `refine_all` refines the Newton solves before the floor phase only on meshes whose floor
/// exceeds this (uniform Hermite: above ~2800 elements). The LU's forward error in the
/// smooth modes grows like `(L/h)^4`: about 1e-2 at 10^4 elements (floor 4.4e-2), 6e-5 at
/// 2800 (floor 1e-3), below which the error left by a step is already under what two Newton
/// iterations remove, and the refinements only cost time: measured with
/// `examples/newton_floor.rs`, 1000 elements (floor 4.4e-5) 0.022 -> 0.027 s, the default
/// scene's 20 (floor 3.6e-10, above its tolerance 1e-10) 87 -> 230 us of linear solves per
/// solve, with the same iterations and tips.
pub const REFINE_ALL_FLOOR: f64 = 1e-3;

/// At most this many refinements of each Newton solve before the floor phase (`refine_all`;
/// the floor phase runs `refine`). Measured (session 6, `examples/newton_floor.rs` and
/// `benches/before_after.py --only 10000`): the same iterations and tips with 2 as with 4;
/// in time, planar 10^4 elements took 0.87x of the session start's speed with 4 and 0.99x
/// with 2 (same-run ratios), 3D 10^4 1.03x and 1.13x.
pub const REFINE_BEFORE_FLOOR: usize = 2;

/// The round-off floor above which the statics assemble their tangent in double-double
/// ([`FloorAcceleration::dd_tangent`]): 1e-3, about 2800 uniform Hermite elements, as
/// [`REFINE_ALL_FLOOR`] (the tangent's low parts only act through the refinement). Measured
/// (`examples/load_steps.rs`, the default scene's loads in two steps): at 5000 elements
/// (floor 5.6e-3) the second step 3 -> 2 iterations; at 1000 (4.4e-5) the same increments
/// with and without, so below the limit the slower assembly would buy nothing.
pub const DD_TANGENT_FLOOR: f64 = 1e-3;

impl FloorAcceleration {
    /// The refinement of one solve: `steps` refinements at most, the last once a correction
    /// is at most `negligible`, GMRES for corrections that do not contract if `self.gmres`.
    fn refinement(self, steps: usize, negligible: f64) -> Refinement {
        Refinement {
            steps,
            negligible,
            gmres: self.gmres,
            extend_above: f64::INFINITY,
        }
    }

    /// [`FloorAcceleration::refinement`] for a correction of the floor phase at the state `x`
    /// (norm `xnorm`): up to [`REFINE_EXTENDED`] times `steps` refinements while the last
    /// one still exceeds [`REFINE_EXTEND`] times the increment tolerance (`|c| >
    /// REFINE_EXTEND increment_tol |x|`): the solve's error would otherwise be the next
    /// increment itself.
    fn floor_refinement(self, steps: usize, xnorm: f64) -> Refinement {
        Refinement {
            extend_above: REFINE_EXTEND * self.increment_tol * xnorm,
            ..self.refinement(steps, REFINE_NEGLIGIBLE * xnorm)
        }
    }

    /// The settings for a tangent factorised by the block-tridiagonal LU (`block`: as they
    /// are) or by the banded or sparse LU (`other_lu_start_increment` and `other_lu_refine`
    /// in place of `start_increment` and `refine`).
    pub fn for_lu(self, block: bool) -> FloorAcceleration {
        if block {
            self
        } else {
            FloorAcceleration {
                start_increment: self.other_lu_start_increment,
                refine: self.other_lu_refine,
                stop_refining_after_rejection: false,
                ..self
            }
        }
    }
}

impl Default for FloorAcceleration {
    fn default() -> Self {
        FloorAcceleration {
            window: 3,
            chord: true,
            increment_tol: 1e-8,
            start_increment: f64::INFINITY,
            refine: 4,
            other_lu_start_increment: 0.5,
            other_lu_refine: 2,
            stop_refining_after_rejection: true,
            refine_all: true,
            estimate_floor: 1e-2,
            gmres: true,
            dd_tangent: true,
        }
    }
}

thread_local! {
    static FLOOR_ACCELERATION: std::cell::Cell<FloorAcceleration> =
        std::cell::Cell::new(FloorAcceleration::default());
}

/// Sets how [`newton`] iterates at the round-off floor on the calling thread (for
/// comparisons and reference solutions; [`Problem::solve`] runs on the calling thread);
/// returns the previous setting.
pub fn set_floor_acceleration(a: FloorAcceleration) -> FloorAcceleration {
    FLOOR_ACCELERATION.with(|f| f.replace(a))
}

/// The calling thread's setting of [`set_floor_acceleration`].
pub fn floor_acceleration() -> FloorAcceleration {
    FLOOR_ACCELERATION.with(|f| f.get())
}

/// How the floor phase ended.
enum FloorEnd {
    /// Converged or failed: the report says which.
    Done,
    /// No progress: plain Newton continues from `x` (residual `r`, its tangent in
    /// `sys.vals`) with this relative residual.
    Plain(f64),
}

/// The Anderson (type II) combination of Walker & Ni (2011), eq. (2.3)-(2.4): with the
/// differences `df_j = f_{j+1} - f_j` of the map's corrections and `dx_j = x_{j+1} - x_j`
/// of the iterates, `gamma = argmin |f - DF gamma|_2` and the step
/// `s = f - (DX + DF) gamma`. The least-squares problem is solved by modified Gram-Schmidt
/// (twice, for orthogonality); the oldest differences are dropped while `R` is ill-
/// conditioned (`cond > 1e8`, Walker & Ni section 4). `None` when no difference is left (the
/// plain step).
fn anderson_step(
    f: &[f64],
    dfs: &mut std::collections::VecDeque<Vec<f64>>,
    dxs: &mut std::collections::VecDeque<Vec<f64>>,
) -> Option<Vec<f64>> {
    while !dfs.is_empty() {
        let m = dfs.len();
        let mut q: Vec<Vec<f64>> = Vec::with_capacity(m);
        let mut rr = vec![vec![0.0; m]; m];
        let mut ok = true;
        for j in 0..m {
            let mut v = dfs[j].clone();
            let vn0 = norm(&v);
            for _pass in 0..2 {
                for (i, qi) in q.iter().enumerate() {
                    let c: f64 = qi.iter().zip(&v).map(|(a, b)| a * b).sum();
                    rr[i][j] += c;
                    v.iter_mut().zip(qi).for_each(|(a, b)| *a -= c * b);
                }
            }
            let vn = norm(&v);
            if vn.is_nan() || vn <= 1e-8 * vn0 || !vn.is_finite() {
                ok = false;
                break;
            }
            rr[j][j] = vn;
            v.iter_mut().for_each(|a| *a /= vn);
            q.push(v);
        }
        let (dmax, dmin) = (0..q.len()).fold((0.0f64, f64::INFINITY), |(a, b), i| {
            (a.max(rr[i][i]), b.min(rr[i][i]))
        });
        if !ok || dmax > 1e8 * dmin {
            dfs.pop_front();
            dxs.pop_front();
            continue;
        }
        // gamma = R^-1 Q^T f.
        let mut g: Vec<f64> = q
            .iter()
            .map(|qi| qi.iter().zip(f).map(|(a, b)| a * b).sum())
            .collect();
        for i in (0..m).rev() {
            for j in i + 1..m {
                g[i] -= rr[i][j] * g[j];
            }
            g[i] /= rr[i][i];
        }
        let mut st = f.to_vec();
        for j in 0..m {
            for ((a, dx), df) in st.iter_mut().zip(&dxs[j]).zip(&dfs[j]) {
                *a -= g[j] * (dx + df);
            }
        }
        if st.iter().all(|v| v.is_finite()) {
            return Some(st);
        }
        dfs.clear();
        dxs.clear();
    }
    None
}

/// The problem's [`DdPattern`], if it exposes its pattern.
fn dd_pattern(prob: &dyn NewtonProblem) -> Option<DdPattern<'_>> {
    let (col_ptr, row_idx) = prob.pattern()?;
    Some(DdPattern {
        col_ptr,
        row_idx,
        first_row: prob.contiguous_first_rows(),
        tangent_lo: prob.tangent_lo(),
    })
}

/// Iterative refinement of `K~ dx = b` (the factors of the last solve of `sys`) with the
/// residual of the linear system in double-double ([`residual_dd`]): at the round-off floor
/// the banded LU's forward error in the smooth modes (`eps cond`, cond ~ (L/h)^4) makes each
/// Newton step inexact, and refinement with an f64 residual cannot remove it (its residual
/// carries the same error); with the extra-precise residual it converges to the solution of
/// the assembled system (mixed-precision refinement, Wilkinson; Higham, Accuracy and
/// Stability, ch. 12). Safeguard: a correction that does not halve (or exceeds half of
/// `dx`) is not applied; with `how.gmres` the correction equation is then solved by GMRES
/// with the same factors ([`gmres_correction`]; [`RefineRun::gmres`]), and only where that
/// fails too the refinement ends rejected ([`RefineRun::rejected`]: it did not contract
/// with these factors and this right-hand side). Either way it ends there.
fn refine_dd(
    sys: &mut SparseSystem,
    pattern: DdPattern<'_>,
    b: &[f64],
    dx: &mut [f64],
    how: Refinement,
    t: &mut (f64, f64),
) -> RefineRun {
    let Refinement {
        steps,
        negligible,
        gmres,
        extend_above,
    } = how;
    let tl = Instant::now();
    let mut last = 0.5 * norm(dx);
    let mut run = RefineRun::default();
    for k in 0..steps * REFINE_EXTENDED {
        if k >= steps && last <= extend_above {
            break;
        }
        run.tried += 1;
        let a = Csc {
            pattern,
            vals: &sys.vals,
        };
        let mut c = residual_dd(a, b, dx);
        if sys.solve_again(&mut c).is_err() {
            run.rejected = true;
            break;
        }
        let cn = norm(&c);
        let halves = cn <= 0.5 * last;
        let with_gmres = gmres && sys.has_factors();
        if !halves || (with_gmres && cn > GMRES_CONTRACTION * last) {
            // The correction does not contract (`eps cond` above 1 in some modes), or too
            // slowly: solve the correction equation by GMRES with these factors instead
            // (gmres.rs), where they are kept (`has_factors`: the block and banded paths; the
            // sparse path would factorise again at each product).
            if with_gmres {
                if let Some(c) = gmres_correction(sys, pattern, &c, negligible) {
                    dx.iter_mut().zip(&c).for_each(|(a, b)| *a += b);
                    run.gmres += 1;
                    break;
                }
            }
            // A correction that halves is applied as before when GMRES fails.
            if !halves || cn.is_nan() {
                run.rejected = true;
                break;
            }
        }
        last = cn;
        dx.iter_mut().zip(&c).for_each(|(a, b)| *a += b);
        if cn <= negligible {
            break;
        }
    }
    let dt = tl.elapsed().as_secs_f64();
    t.1 += dt;
    sys.refinement_seconds += dt;
    run
}

/// How [`refine_dd`] refines: `steps` refinements, the last once a correction is at most
/// `negligible` ([`REFINE_NEGLIGIBLE`] times `|x|`), more (up to [`REFINE_EXTENDED`] times
/// `steps`) while the last correction exceeds `extend_above`
/// ([`FloorAcceleration::floor_refinement`]; infinite: none), and whether a correction that
/// does not contract is solved by GMRES instead ([`FloorAcceleration::gmres`]).
#[derive(Clone, Copy, Debug)]
struct Refinement {
    steps: usize,
    negligible: f64,
    gmres: bool,
    extend_above: f64,
}

/// A floor-phase refinement run continues past its `refine` budget while its last correction
/// exceeds this fraction of the increment tolerance times `|x|`
/// ([`FloorAcceleration::floor_refinement`]). On the finest meshes the refinement with the
/// f64 factors of a double-double tangent contracts by only 0.05-0.1 a refinement (the LU's
/// error in the smoothest modes, `eps cond` ~ 57 at 2*10^4 elements, differs from tangent
/// to tangent), so 4 refinements can leave a correction's error above the tolerance and cost
/// a Newton iteration: measured (session 11, the default scene's loads on 2*10^4 elements,
/// two load steps) 1.9e-3, 1.6e-4, 1.5e-5, 1.3e-6 of a correction of 3.1e-2 at `|x|` = 7.3,
/// and the next increment 1.4e-8, one above 1e-8.
const REFINE_EXTEND: f64 = 0.1;

/// At most this many times the `refine` budget of refinements in one run
/// ([`REFINE_EXTEND`]).
const REFINE_EXTENDED: usize = 2;

/// A refinement whose correction shrinks by less than this factor against the previous one
/// (`|c| > GMRES_CONTRACTION |c_prev|`, the first against `|dx| / 2`) hands the correction to
/// GMRES ([`refine_dd`], where the factors are kept): Richardson refinement at that rate
/// would need many more steps than GMRES's 4-5. Measured (session 11, the default scene's
/// loads on 10^4 elements in mm, N and MPa instead of SI): the first step's second correction
/// contracted by 0.49 a refinement, so 8 refinements left it 8e-5 inexact and the step took 4
/// iterations instead of 3 (0.24 -> 0.19 s); with 0.25 the SI runs keep their bits at 10^4
/// and their tips at 2*10^4, every scene its `fields.csv`. (0.1 also handed the SI run at
/// 2*10^4 to GMRES, for nothing.)
const GMRES_CONTRACTION: f64 = 0.25;

/// The relative residual (preconditioned) to which [`gmres_correction`] solves the correction
/// equation. The correction is then exact to about `cond(M^-1 K)` times this (the preconditioned
/// matrix is `I + E` with `|E|` ~ `eps cond(K)` ~ 30 at 2*10^4 elements), far below the
/// tip's precision at the floor. Looser where that is already below the refinement's own
/// end (`GMRES_NEGLIGIBLE` times [`REFINE_NEGLIGIBLE`] `|x|`, [`gmres_correction`]).
const GMRES_TOL: f64 = 1e-10;

/// [`gmres_correction`] stops once its preconditioned residual is at most this fraction of
/// the refinement's `negligible` correction (the correction's error is about `cond(M^-1 K)`
/// times that residual, a few against this 1/100). It only loosens [`GMRES_TOL`] for small
/// corrections: the last of a load step (about `1e-9 |x|`), which needs to be exact only to
/// `REFINE_NEGLIGIBLE |x|`, not to `GMRES_TOL` of itself. Measured (session 12, the default
/// scene's loads on 10^4 elements, docs/BENCHMARKS.md "Session 12"): that correction's GMRES
/// 5 -> 3 iterations, the same tip bits.
const GMRES_NEGLIGIBLE: f64 = 0.01;

/// The most GMRES iterations of one correction (each a double-double product by `K` and a
/// solve with the factors). Measured at 10^4 and 2*10^4 elements: 4-5 to [`GMRES_TOL`].
const GMRES_MAX_ITER: usize = 20;

/// The correction `c` of `dx` from `K c = r` (`r = b - K dx`, the residual in
/// double-double), by GMRES preconditioned with the last factors of `sys`
/// ([`gmres::gmres`]), from `z = M^-1 r`: the refinement's own correction, which did not
/// contract, to the relative residual [`GMRES_TOL`] (or, for a small `z`,
/// [`GMRES_NEGLIGIBLE`] times `negligible` over `|z|`, the refinement's end). `None` if GMRES
/// did not converge. `sys.vals` is moved out for the products and back afterwards: the
/// solves with kept factors (`solve_again` on the block and banded paths) do not read it.
fn gmres_correction(
    sys: &mut SparseSystem,
    pattern: DdPattern<'_>,
    z: &[f64],
    negligible: f64,
) -> Option<Vec<f64>> {
    let vals = std::mem::take(&mut sys.vals);
    let a = Csc {
        pattern,
        vals: &vals,
    };
    let zero = vec![0.0; z.len()];
    // The relative tolerance: GMRES_TOL, or the residual that leaves an error below the
    // refinement's negligible correction (`GMRES_NEGLIGIBLE`), whichever is larger.
    let tol = GMRES_TOL.max(GMRES_NEGLIGIBLE * negligible / norm(z));
    let sol = gmres::gmres(
        z,
        GMRES_MAX_ITER,
        tol,
        // K v = -(0 - K v).
        |v| residual_dd(a, &zero, v).iter().map(|x| -x).collect(),
        |v| sys.solve_again(v).is_ok(),
    );
    sys.vals = vals;
    sol
}

/// What one [`refine_dd`] did: refinements tried (each a double-double residual and a solve
/// with the same factors), whether the last was rejected, and how many corrections GMRES
/// solved instead of a rejection.
#[derive(Clone, Copy, Debug, Default)]
struct RefineRun {
    tried: usize,
    rejected: bool,
    gmres: usize,
}

impl RefineRun {
    /// Adds this run to the step's counts (`StepReport::refinements`, `refinements_rejected`,
    /// `refinements_gmres`).
    fn record(self, rep: &mut StepReport) -> RefineRun {
        rep.refinements += self.tried;
        rep.refinements_rejected += usize::from(self.rejected);
        rep.refinements_gmres += self.gmres;
        self
    }
}

/// A refinement `c` of a correction with `|c| <= REFINE_NEGLIGIBLE |x|` is the last one
/// ([`refine_dd`]): the next would change the state by about `|c|` times the LU's forward
/// error (<= 1e-2 up to 10^4 elements), far below the tip's precision at the floor (1e-11
/// relative, measured) and the increment tolerance (1e-8). It saves the refinements of the
/// small corrections late in a step, which `refine` (sized for the first corrections at the
/// floor, ~1e-2 |x|) would otherwise all run.
const REFINE_NEGLIGIBLE: f64 = 1e-13;

/// The correction `-K^-1 r` of the floor phase: a new factorisation (`solve`) or the last
/// factors (`solve_again`, the chord map), timed into `t.1`, then refined with the
/// double-double residual ([`refine_dd`]) where the problem exposes its pattern; with what
/// the refinement did.
fn floor_correction(
    sys: &mut SparseSystem,
    prob: &dyn NewtonProblem,
    r: &[f64],
    again: bool,
    how: Refinement,
    t: &mut (f64, f64),
) -> std::result::Result<(Vec<f64>, RefineRun), String> {
    let mut d: Vec<f64> = r.iter().map(|v| -v).collect();
    let tl = Instant::now();
    let solved = if again {
        sys.solve_again(&mut d)
    } else {
        sys.solve(&mut d)
    };
    t.1 += tl.elapsed().as_secs_f64();
    solved.map_err(|e| e.to_string())?;
    let mut run = RefineRun::default();
    if let Some(pat) = dd_pattern(prob) {
        let b: Vec<f64> = r.iter().map(|v| -v).collect();
        run = refine_dd(sys, pat, &b, &mut d, how, t);
    }
    Ok((d, run))
}

/// Contraction at most this: the corrections converge fast enough (Newton's quadratic
/// phase: 1.4e-2 -> 2.7e-8 at 5000 3D elements, a contraction of 2e-6) for the a-posteriori
/// estimate of [`contracted_below`] to hold.
const ESTIMATE_CONTRACTION: f64 = 0.1;

/// Whether taking a correction of relative size `inc`, the last of a sequence contracting by
/// `theta = inc / previous` (`None`: no previous correction), leaves an error below `tol`:
/// with the corrections contracting at least by `theta` from here on, the error left after
/// this one is at most `theta / (1 - theta) inc` (the geometric tail; Deuflhard, *Newton
/// Methods for Nonlinear Problems*, 2004, Sec. 2.1, the a-posteriori error estimate of the
/// increments). Only for `theta <= ESTIMATE_CONTRACTION`, where the estimate is reliable.
fn contracted_below(inc: f64, theta: Option<f64>, tol: f64) -> bool {
    match theta {
        Some(th) if th.is_finite() && th <= ESTIMATE_CONTRACTION => th / (1.0 - th) * inc <= tol,
        _ => false,
    }
}

/// The iteration at the round-off floor ([`FloorAcceleration`]): from `x` at the floor
/// (residual `r`, its tangent in `sys.vals`; `first`: its correction already solved with
/// those factors), Anderson-accelerated chord (or Newton) steps until the next correction
/// `|f|/|x| <= increment_tol`, or until the error the next correction leaves is estimated
/// below it from the corrections' contraction ([`contracted_below`]); that correction is then
/// taken (one more iteration, residual-only).
/// Safeguards: the plain step when the least-squares problem is ill-conditioned; the
/// history is restarted when a step does not decrease the correction; after 3 iterations
/// without halving the smallest correction, plain Newton takes over.
#[allow(clippy::too_many_arguments)]
fn floor_phase(
    sys: &mut SparseSystem,
    prob: &mut dyn NewtonProblem,
    x: &mut Vec<f64>,
    r: &mut Vec<f64>,
    first: Option<Vec<f64>>,
    scale0: f64,
    bound: f64,
    max_iter: usize,
    acc: FloorAcceleration,
    t: &mut (f64, f64),
    rep: &mut StepReport,
) -> FloorEnd {
    let n = x.len();
    let xn = norm(x);
    // `FloorAcceleration::stop_refining_after_rejection`.
    let stopped =
        |rep: &StepReport| acc.stop_refining_after_rejection && rep.refinements_rejected > 0;
    let first_refine = if stopped(rep) { 0 } else { acc.refine };
    let (mut f, run) = match first {
        Some(mut d) => {
            let mut run = RefineRun::default();
            if let Some(pat) = dd_pattern(prob) {
                let b: Vec<f64> = r.iter().map(|v| -v).collect();
                run = refine_dd(
                    sys,
                    pat,
                    &b,
                    &mut d,
                    acc.floor_refinement(first_refine, xn),
                    t,
                );
            }
            (d, run)
        }
        None => match floor_correction(
            sys,
            prob,
            r,
            false,
            acc.floor_refinement(first_refine, xn),
            t,
        ) {
            Ok(d) => d,
            Err(e) => {
                rep.failure = Some(e);
                return FloorEnd::Done;
            }
        },
    };
    // Refinements of the chord corrections: none once one with these factors was rejected
    // (module doc, the floor phase's refinements).
    let mut chord_refine = if acc.chord && run.record(rep).rejected {
        0
    } else {
        acc.refine
    };
    let mut dfs: std::collections::VecDeque<Vec<f64>> = Default::default();
    let mut dxs: std::collections::VecDeque<Vec<f64>> = Default::default();
    let mut xt = vec![0.0; n];
    let mut rt = vec![0.0; n];
    let mut best = f64::INFINITY;
    let mut since_best = 0usize;
    // `last`: the final correction is taken without a new solve.
    let mut last = false;
    // The previous relative correction (at first the Newton step that reached the phase),
    // for the contraction estimate below.
    let mut prev_inc = rep.increments.last().copied();
    while rep.iterations < max_iter {
        let xnorm = norm(x).max(1e-300);
        let fnorm = norm(&f);
        let inc = fnorm / xnorm;
        if inc <= acc.increment_tol
            || (bound <= acc.estimate_floor
                && contracted_below(inc, prev_inc.map(|p| inc / p), acc.increment_tol))
        {
            last = true;
        }
        prev_inc = Some(inc);
        let step = if last || acc.window == 0 {
            None
        } else {
            anderson_step(&f, &mut dfs, &mut dxs)
        };
        let combined = step.is_some();
        let s = step.unwrap_or_else(|| f.clone());
        for i in 0..n {
            xt[i] = x[i] + s[i];
        }
        let ta = Instant::now();
        let tangent = !acc.chord && !last;
        if tangent {
            sys.clear();
        }
        let res = if tangent {
            prob.eval(&xt, &mut rt, Some(&mut sys.vals))
        } else {
            prob.eval(&xt, &mut rt, None)
        };
        t.0 += ta.elapsed().as_secs_f64();
        let sc = match res {
            Ok(sc) => sc,
            Err(e) => {
                rep.failure = Some(format!("at the round-off floor: {e}"));
                return FloorEnd::Done;
            }
        };
        let rel = norm(&rt) / sc.max(scale0);
        if !rel.is_finite() {
            rep.failure = Some("non-finite residual at the round-off floor".into());
            return FloorEnd::Done;
        }
        std::mem::swap(x, &mut xt);
        std::mem::swap(r, &mut rt);
        rep.iterations += 1;
        rep.accelerated += 1;
        rep.increments
            .push(norm(&s) / xnorm.max(norm(x)).max(1e-300));
        rep.residuals.push(rel);
        if last {
            if rel <= bound {
                rep.converged = true;
                return FloorEnd::Done;
            }
            break;
        }
        if rel > 10.0 * bound {
            break;
        }
        let refine = if stopped(rep) {
            0
        } else if acc.chord {
            chord_refine
        } else {
            acc.refine
        };
        let how = acc.floor_refinement(refine, norm(x));
        let fnew = match floor_correction(sys, prob, r, acc.chord, how, t) {
            Ok((d, run)) => {
                if acc.chord && run.record(rep).rejected {
                    chord_refine = 0;
                }
                d
            }
            Err(e) => {
                rep.failure = Some(e);
                return FloorEnd::Done;
            }
        };
        let fnew_norm = norm(&fnew);
        if fnew_norm >= fnorm && combined {
            // The combined step did not decrease the correction: restart the history.
            dfs.clear();
            dxs.clear();
        } else {
            dfs.push_back(fnew.iter().zip(&f).map(|(a, b)| a - b).collect());
            dxs.push_back(s);
            while dfs.len() > acc.window {
                dfs.pop_front();
                dxs.pop_front();
            }
        }
        if fnew_norm <= 0.5 * best {
            best = fnew_norm;
            since_best = 0;
        } else {
            since_best += 1;
            if since_best >= 3 {
                break;
            }
        }
        f = fnew;
    }
    if rep.iterations >= max_iter {
        rep.failure = Some(format!("{max_iter} iterations without convergence"));
        return FloorEnd::Done;
    }
    // Plain Newton from here: the tangent at the current state.
    let ta = Instant::now();
    sys.clear();
    let res = prob.eval(x, r, Some(&mut sys.vals));
    t.0 += ta.elapsed().as_secs_f64();
    match res {
        Ok(sc) => FloorEnd::Plain(norm(r) / sc.max(scale0)),
        Err(e) => {
            rep.failure = Some(format!("at the round-off floor: {e}"));
            FloorEnd::Done
        }
    }
}

thread_local! {
    static CHORD_FINISH: std::cell::Cell<bool> = const { std::cell::Cell::new(true) };
}

/// Turns the chord finish of [`newton`] on (the default) or off on the calling thread (for
/// comparisons); returns the previous setting.
pub fn set_chord_finish(on: bool) -> bool {
    CHORD_FINISH.with(|f| f.replace(on))
}

/// The chord finish is tried from an iteration whose relative residual is at most this ...
pub const CHORD_RESIDUAL: f64 = 1e-2;
/// ... and whose Newton increment `|dx| / |x|` is at most this (the tangent then changes by
/// about as little over the rest of the step).
pub const CHORD_INCREMENT: f64 = 1e-2;
/// The chord finish runs only where the round-off floor estimate ([`roundoff_floor`]) is at
/// most this times the tolerance: the estimate is conservative (measured 6x above the actual
/// floor at 16 elements, 2x at 256), and where the actual floor is above the tolerance the
/// chord steps end at the floor, from which Newton's own criterion must finish the step
/// anyway (measured at 64 elements, tolerance 1e-10, floor estimate 1.2e-8: one chord step
/// to 5e-10, then a tangent, a factorisation and a residual check, two residual-only
/// assemblies and a back substitution more than plain Newton).
pub const CHORD_FLOOR_TO_TOL: f64 = 10.0;
/// A chord step must reduce the relative residual at least by this factor, else Newton
/// takes over (a new tangent at the last state).
pub const CHORD_CONTRACTION: f64 = 0.1;

/// How the chord finish ended.
enum ChordEnd {
    /// Not taken: the trial state (residual only) did not decrease the residual by
    /// [`CHORD_CONTRACTION`]; nothing changed but the time spent.
    Declined,
    /// Converged: the report says so.
    Converged,
    /// Accepted states but no convergence: Newton continues from `x` (residual `r`, relative
    /// `rel`), whose tangent is not assembled.
    Newton(f64),
}

/// The chord finish of a Newton step (module doc): the full step `x + dx` (`dx` from the
/// factors of the tangent at `x`, relative residual `rel`) checked with the residual alone;
/// if it reduced the residual by [`CHORD_CONTRACTION`] (else nothing is taken) and the chord
/// iteration with those factors is predicted to reach the tolerance in at most two more
/// steps (contraction `2 rel_t / rel`, the chord's rate when the quadratic term dominates),
/// `x <- x - K(x_0)^-1 R(x)` with residual-only assemblies while each reduces the residual
/// by [`CHORD_CONTRACTION`].
#[allow(clippy::too_many_arguments)]
fn chord_finish(
    sys: &mut SparseSystem,
    prob: &mut dyn NewtonProblem,
    x: &mut Vec<f64>,
    r: &mut Vec<f64>,
    dx: &[f64],
    rel: f64,
    scale0: f64,
    (tol, bound): (f64, f64),
    t: &mut (f64, f64),
    rep: &mut StepReport,
) -> ChordEnd {
    let n = x.len();
    let mut xt: Vec<f64> = x.iter().zip(dx).map(|(a, b)| a + b).collect();
    let mut rt = vec![0.0; n];
    let ta = Instant::now();
    let res = prob.eval(&xt, &mut rt, None);
    t.0 += ta.elapsed().as_secs_f64();
    let Ok(sc) = res else {
        return ChordEnd::Declined;
    };
    let relt = norm(&rt) / sc.max(scale0);
    // Only a step of the fast phase (a residual at least CHORD_CONTRACTION times smaller):
    // elsewhere (damped or stagnating iterations) the line search decides.
    if !(relt.is_finite() && (relt <= CHORD_CONTRACTION * rel || relt <= tol)) {
        return ChordEnd::Declined;
    }
    // Accepts the trial; whether it meets [`newton`]'s criterion. `newton_step`: the step is
    // Newton's own (the factors of the tangent at its start), whose increment criterion at
    // the floor (`inc <= 1e-8` after quadratic convergence) leaves an error of order eps;
    // after a chord step, converging linearly, the same increment can leave `rate / (1 -
    // rate)` of itself (1e-9 at rate 0.1), so chord steps end on the tolerance alone.
    let accept = |x: &mut Vec<f64>,
                  xt: &mut Vec<f64>,
                  r: &mut Vec<f64>,
                  rt: &mut Vec<f64>,
                  step: f64,
                  rel: f64,
                  newton_step: bool,
                  rep: &mut StepReport| {
        let inc = step / norm(x).max(norm(xt)).max(1e-300);
        std::mem::swap(x, xt);
        std::mem::swap(r, rt);
        rep.iterations += 1;
        rep.increments.push(inc);
        rep.residuals.push(rel);
        rel <= tol || (newton_step && rel <= bound && inc <= 1e-8)
    };
    if accept(x, &mut xt, r, &mut rt, norm(dx), relt, true, rep) {
        rep.converged = true;
        return ChordEnd::Converged;
    }
    let rate = 2.0 * relt / rel;
    if relt * rate * rate > tol {
        return ChordEnd::Newton(relt);
    }
    let mut cur = relt;
    for _ in 0..2 {
        let mut d: Vec<f64> = r.iter().map(|v| -v).collect();
        let tl = Instant::now();
        let solved = sys.solve_again(&mut d);
        t.1 += tl.elapsed().as_secs_f64();
        if solved.is_err() {
            return ChordEnd::Newton(cur);
        }
        for i in 0..n {
            xt[i] = x[i] + d[i];
        }
        let ta = Instant::now();
        let res = prob.eval(&xt, &mut rt, None);
        t.0 += ta.elapsed().as_secs_f64();
        let Ok(sc) = res else {
            return ChordEnd::Newton(cur);
        };
        let relc = norm(&rt) / sc.max(scale0);
        if !(relc.is_finite() && relc <= CHORD_CONTRACTION * cur) && relc > tol {
            return ChordEnd::Newton(cur);
        }
        // At the floor but above the tolerance: the chord cannot end there (its increment is
        // no measure of the error), Newton's criterion can.
        let floor_only = relc > tol && relc <= bound;
        rep.chord += 1;
        if accept(x, &mut xt, r, &mut rt, norm(&d), relc, false, rep) {
            rep.converged = true;
            return ChordEnd::Converged;
        }
        cur = relc;
        if floor_only {
            return ChordEnd::Newton(cur);
        }
    }
    ChordEnd::Newton(cur)
}

/// Runs Newton from `x`; on success `x` holds the solution. Time spent is added to `t`.
pub fn newton(
    sys: &mut SparseSystem,
    prob: &mut dyn NewtonProblem,
    x: &mut Vec<f64>,
    set: NewtonSettings,
    t: &mut (f64, f64),
) -> StepReport {
    let n = x.len();
    let mut rep = StepReport::default();
    let mut r = vec![0.0; n];
    let ta = Instant::now();
    sys.clear();
    let scale = match prob.eval(x, &mut r, Some(&mut sys.vals)) {
        Ok(s) => s,
        Err(e) => {
            rep.failure = Some(format!("initial state: {e}"));
            return rep;
        }
    };
    t.0 += ta.elapsed().as_secs_f64();
    let abs_floor = prob.abs_floor();
    let mut set = set;
    let relative_floor = set.floor;
    // The force scale never drops below the step's initial one: a step driven only by
    // prescribed values (e.g. a slope imposed without load, whose answer is a rigid rotation
    // with zero internal forces) is measured against the imbalance it started from, not
    // against the round-off of forces that vanish at the solution.
    let scale0 = scale.max(1e-300);
    set.floor = relative_floor.max(abs_floor / scale0);
    let mut rel = norm(&r) / scale0;
    rep.residuals.push(rel);
    let mut xt = vec![0.0; n];
    let mut rt = vec![0.0; n];
    let mut dx = vec![0.0; n];
    let mut full_steps = 0usize;
    let mut next_dx: Option<Vec<f64>> = None;
    // The system's LU is chosen at construction (`SparseSystem::new`) and kept.
    let accel = floor_acceleration().for_lu(sys.is_block_tridiagonal());
    let chord = CHORD_FINISH.with(|f| f.get());
    let mut phases = 0usize;
    while rep.iterations < set.max_iter {
        if rel <= set.tol {
            rep.converged = true;
            return rep;
        }
        if !rel.is_finite() {
            rep.failure = Some("non-finite residual".into());
            return rep;
        }
        let xnorm = norm(x);
        if let Some(d) = next_dx.take() {
            dx = d;
        } else {
            for i in 0..n {
                dx[i] = -r[i];
            }
            let tl = Instant::now();
            let solved = sys.solve(&mut dx);
            t.1 += tl.elapsed().as_secs_f64();
            if let Err(e) = solved {
                rep.failure = Some(e.to_string());
                return rep;
            }
            let stopped = accel.stop_refining_after_rejection && rep.refinements_rejected > 0;
            if accel.refine_all
                && set.floor > set.tol.max(REFINE_ALL_FLOOR)
                && accel.refine > 0
                && !stopped
            {
                if let Some(pat) = dd_pattern(prob) {
                    let b: Vec<f64> = r.iter().map(|v| -v).collect();
                    refine_dd(
                        sys,
                        pat,
                        &b,
                        &mut dx,
                        accel.refinement(
                            accel.refine.min(REFINE_BEFORE_FLOOR),
                            REFINE_NEGLIGIBLE * xnorm,
                        ),
                        t,
                    )
                    .record(&mut rep);
                }
            }
        }
        let dxnorm = norm(&dx);
        // Backtracking line search on the residual norm (the tangent is recomputed at each trial
        // point, so the accepted trial leaves it ready for the next iteration).
        let mut alpha = 1.0;
        let mut accepted = None;
        let mut natural = false;
        let mut accepted_scale = None;
        let mut why = String::from("the residual did not decrease along the Newton direction");
        // Quadratic convergence predicts the next residual `rel^3 / rel_prev^2`: when that is
        // well below the tolerance, the full step is first checked with the residual alone
        // (no tangent is needed at a converged state).
        let k = rep.residuals.len();
        let predicted = k >= 2 && {
            let (r1, r0) = (rep.residuals[k - 1], rep.residuals[k - 2]);
            r1 < r0 && r1 * (r1 / r0) * (r1 / r0) <= 0.1 * set.tol
        };
        if predicted {
            for i in 0..n {
                xt[i] = x[i] + dx[i];
            }
            let ta = Instant::now();
            let res = prob.eval(&xt, &mut rt, None);
            t.0 += ta.elapsed().as_secs_f64();
            rep.residual_only_checks += 1;
            if let Ok(s) = res {
                let relt = norm(&rt) / s.max(scale0);
                if relt <= set.tol {
                    std::mem::swap(x, &mut xt);
                    rep.iterations += 1;
                    rep.increments.push(dxnorm / xnorm.max(norm(x)).max(1e-300));
                    rep.residuals.push(relt);
                    rep.converged = true;
                    return rep;
                }
            }
        }
        if !predicted
            && chord
            && set.floor <= CHORD_FLOOR_TO_TOL * set.tol
            && rel > set.tol.max(set.floor)
            && rel <= CHORD_RESIDUAL
            && dxnorm <= CHORD_INCREMENT * xnorm
            && sys.has_factors()
        {
            let bounds = (set.tol, set.tol.max(set.floor));
            match chord_finish(sys, prob, x, &mut r, &dx, rel, scale0, bounds, t, &mut rep) {
                ChordEnd::Converged => return rep,
                ChordEnd::Declined => {}
                ChordEnd::Newton(relc) => {
                    // Newton from the last accepted state: its tangent.
                    let ta = Instant::now();
                    sys.clear();
                    let res = prob.eval(x, &mut r, Some(&mut sys.vals));
                    t.0 += ta.elapsed().as_secs_f64();
                    if let Err(e) = res {
                        rep.failure = Some(format!("after the chord finish: {e}"));
                        return rep;
                    }
                    rel = relc;
                    full_steps = 0;
                    continue;
                }
            }
        }
        for _ls in 0..12 {
            for i in 0..n {
                xt[i] = x[i] + alpha * dx[i];
            }
            let ta = Instant::now();
            sys.clear();
            let res = prob.eval(&xt, &mut rt, Some(&mut sys.vals));
            t.0 += ta.elapsed().as_secs_f64();
            if let Err(e) = &res {
                why = e.to_string();
            }
            if let Ok(s) = res {
                accepted_scale = Some(s);
                let relt = norm(&rt) / s.max(scale0);
                if relt.is_finite() && (relt <= (1.0 - 1e-4 * alpha) * rel || relt <= set.tol) {
                    accepted = Some(relt);
                    break;
                }
                // Near the round-off floor the residual cannot decrease: take the full step.
                if relt.is_finite()
                    && rel <= 1e3 * set.tol.max(set.floor)
                    && alpha == 1.0
                    && relt <= 10.0 * rel
                {
                    accepted = Some(relt);
                    break;
                }
                // Natural monotonicity (Deuflhard): accept the trial when the Newton
                // correction there is smaller than this one, `|dx_t| <= (1 - alpha / 4) |dx|`.
                // Affine invariant, so a stiff axial mode (a rod with E A >> E I / L^2, whose
                // residual norm is dominated by round-off and membrane forces) does not veto a
                // step that brings the state closer to equilibrium. The correction is the next
                // iteration's direction (the trial's tangent is factorised for it).
                if relt.is_finite() {
                    let mut dxt: Vec<f64> = rt.iter().map(|v| -v).collect();
                    let tl = Instant::now();
                    let solved = sys.solve(&mut dxt);
                    t.1 += tl.elapsed().as_secs_f64();
                    if solved.is_ok() && norm(&dxt) <= (1.0 - 0.25 * alpha) * dxnorm {
                        accepted = Some(relt);
                        natural = true;
                        next_dx = Some(dxt);
                        break;
                    }
                }
            }
            alpha *= 0.5;
        }
        if let Some(st) = accepted_scale {
            set.floor = relative_floor.max(abs_floor / st.max(scale0));
        }
        let Some(relt) = accepted else {
            rep.failure = Some(format!("line search failed (12 halvings): {why}"));
            return rep;
        };
        // Damped steps are progress of the globalisation (a geometrically exact rod far from
        // equilibrium takes several before Newton's quadratic phase): only full steps that
        // stop reducing the residual count as stagnation.
        full_steps = if alpha == 1.0 && !natural {
            full_steps + 1
        } else {
            0
        };
        std::mem::swap(x, &mut xt);
        std::mem::swap(&mut r, &mut rt);
        let inc = alpha * dxnorm / xnorm.max(norm(x)).max(1e-300);
        rep.iterations += 1;
        rep.increments.push(inc);
        rel = relt;
        rep.residuals.push(rel);
        let bound = set.tol.max(set.floor);
        if rel <= set.tol || (rel <= bound && inc <= 1e-8) {
            rep.converged = true;
            return rep;
        }
        // The floor phase starts once the increment is small enough for the chord's tangent,
        // or where plain Newton would stop for stagnation at the floor (2e4 elements).
        let ni = rep.increments.len();
        let stalled = ni >= 3 && inc > 0.5 * rep.increments[ni - 3] && inc > 1e-6;
        if rel <= bound
            && set.floor > set.tol
            && (accel.window > 0 || accel.refine > 0)
            && prob.pattern().is_some()
            && phases < 2
            && (inc <= accel.start_increment || stalled)
        {
            phases += 1;
            match floor_phase(
                sys,
                prob,
                x,
                &mut r,
                next_dx.take(),
                scale0,
                bound,
                set.max_iter,
                accel,
                t,
                &mut rep,
            ) {
                FloorEnd::Done => return rep,
                FloorEnd::Plain(relf) => {
                    // Back to plain Newton from the phase's last state (its tangent assembled).
                    rel = relf;
                    full_steps = 0;
                    continue;
                }
            }
        }
        let k = rep.residuals.len();
        let ni = rep.increments.len();
        if rel <= bound {
            // At the round-off floor the residual is noise: the increment decides. If it stops
            // decreasing, accept it when small, flagged.
            if ni >= 3 && inc > 0.5 * rep.increments[ni - 3] {
                if inc <= 1e-6 {
                    rep.converged = true;
                    rep.stagnated = true;
                } else {
                    rep.failure = Some(format!("stagnation at the round-off floor: |R|/|F| = {rel:.3e}, |dq|/|q| = {inc:.3e} stopped decreasing"));
                }
                return rep;
            }
        } else if k >= 4 && rel > 0.5 * rep.residuals[k - 4] && full_steps >= 3 {
            if rel <= 1e3 * bound && inc <= 1e-6 {
                rep.converged = true;
                rep.stagnated = true;
            } else {
                rep.failure = Some(format!(
                    "stagnation: |R|/|F| = {rel:.3e} did not halve in 3 full Newton steps"
                ));
            }
            return rep;
        }
    }
    rep.failure = Some(format!("{} iterations without convergence", set.max_iter));
    rep
}

/// The linear theory's solve from `x` (zero in statics, the previous state in dynamics):
/// `x -= K^-1 R(x)` (one assembly of the tangent and one factorisation, none with
/// `factors_valid`), then iterative refinement with the same factors, `x -=
/// K^-1 R(x)` (residual-only assemblies), until the relative residual meets the tolerance,
/// or the round-off floor with the increment below 1e-8 (as in [`newton`]); at most 4
/// refinements. LU's backward error leaves `eps cond(K)` in the first residual (5e-10 at 64
/// elements), which a refinement removes without a new tangent.
pub(crate) fn linear_solve(
    sys: &mut SparseSystem,
    prob: &mut dyn NewtonProblem,
    x: &mut [f64],
    set: NewtonSettings,
    t: &mut (f64, f64),
    factors_valid: bool,
) -> StepReport {
    let n = x.len();
    let mut rep = StepReport::default();
    let mut r = vec![0.0; n];
    let ta = Instant::now();
    // With valid factors (an unchanged affine problem, e.g. the next time step of the linear
    // theory at the same dt) the start needs the residual only.
    let res = if factors_valid {
        prob.eval(x, &mut r, None)
    } else {
        sys.clear();
        prob.eval(x, &mut r, Some(&mut sys.vals))
    };
    let scale = match res {
        Ok(s) => s.max(1e-300),
        Err(e) => {
            rep.failure = Some(format!("initial state: {e}"));
            return rep;
        }
    };
    t.0 += ta.elapsed().as_secs_f64();
    let floor = set.floor.max(prob.abs_floor() / scale);
    let rel0 = norm(&r) / scale;
    rep.residuals.push(rel0);
    if rel0 <= set.tol {
        rep.converged = true;
        return rep;
    }
    let mut first = !factors_valid;
    for _ in 0..5 {
        let tl = Instant::now();
        let mut dx: Vec<f64> = r.iter().map(|v| -v).collect();
        let solved = if first {
            sys.solve(&mut dx)
        } else {
            sys.solve_again(&mut dx)
        };
        first = false;
        t.1 += tl.elapsed().as_secs_f64();
        if let Err(e) = solved {
            rep.failure = Some(e.to_string());
            return rep;
        }
        for (a, d) in x.iter_mut().zip(&dx) {
            *a += d;
        }
        let ta = Instant::now();
        let res = prob.eval(x, &mut r, None);
        t.0 += ta.elapsed().as_secs_f64();
        let s = match res {
            Ok(s) => s.max(scale),
            Err(e) => {
                rep.failure = Some(e.to_string());
                return rep;
            }
        };
        let rel = norm(&r) / s;
        let inc = norm(&dx) / norm(x).max(1e-300);
        rep.iterations += 1;
        rep.increments.push(inc);
        rep.residuals.push(rel);
        if !rel.is_finite() {
            rep.failure = Some("non-finite residual".into());
            return rep;
        }
        if rel <= set.tol || (rel <= set.tol.max(floor) && inc <= 1e-8) {
            rep.converged = true;
            return rep;
        }
    }
    rep.failure = Some("the linear solve did not reach the tolerance in 4 refinements".into());
    rep
}

/// The static residual `R_int(q) - lambda F_ext - Q(q, lambda M)` on the free dofs at load
/// factor `lambda`, with its tangent (including the dead moments' load stiffness).
pub(crate) struct Statics<'a> {
    pub(crate) d: &'a Discretization,
    pub(crate) lambda: f64,
    pub(crate) q: Vec<f64>,
    pub(crate) rg: Vec<f64>,
    /// The low parts of the last tangent where it is assembled in double-double
    /// ([`Statics::with_tangent`]), f32 multiples of `lo_scale`; `None`: an f64 tangent.
    pub(crate) tangent_lo: Option<Vec<f32>>,
    /// Their scale ([`Discretization::low_part_scale`]).
    pub(crate) lo_scale: f64,
}

impl<'a> Statics<'a> {
    /// At load factor 0, with an f64 tangent.
    pub(crate) fn new(d: &'a Discretization) -> Statics<'a> {
        Statics {
            d,
            lambda: 0.0,
            q: vec![0.0; d.ndof],
            rg: vec![0.0; d.ndof],
            tangent_lo: None,
            lo_scale: 1.0,
        }
    }

    /// [`Statics::new`], with the tangent in double-double as `precision` (the problem's
    /// [`Problem::tangent`]) says: always for [`TangentPrecision::DoubleDouble`], never for
    /// [`TangentPrecision::F64`], and for [`TangentPrecision::Auto`] where `floor` (the
    /// mesh's [`roundoff_floor`]) exceeds [`DD_TANGENT_FLOOR`] and
    /// [`FloorAcceleration::dd_tangent`] is on (the default).
    pub(crate) fn with_tangent(
        d: &'a Discretization,
        floor: f64,
        precision: TangentPrecision,
    ) -> Statics<'a> {
        let mut st = Statics::new(d);
        let dd = match precision {
            TangentPrecision::DoubleDouble => true,
            TangentPrecision::F64 => false,
            TangentPrecision::Auto => floor > DD_TANGENT_FLOOR && floor_acceleration().dd_tangent,
        };
        if dd {
            st.tangent_lo = Some(vec![0.0; d.nnz()]);
            st.lo_scale = d.low_part_scale();
        }
        st
    }
}

impl NewtonProblem for Statics<'_> {
    fn eval(&mut self, x: &[f64], r: &mut [f64], vals: Option<&mut [f64]>) -> Result<f64> {
        self.d.expand(x, self.lambda, &mut self.q);
        let mut vals = vals;
        match (vals.as_deref_mut(), self.tangent_lo.as_mut()) {
            (Some(v), Some(lo)) => {
                // The residual and the tangent's values as without (the same bits), the
                // scatter's rounding errors into the low parts (`v` arrives cleared, as for
                // `assemble`).
                lo.iter_mut().for_each(|x| *x = 0.0);
                let low = LowParts {
                    values: lo,
                    scale: self.lo_scale,
                };
                self.d
                    .assemble_compensated(&self.q, &mut self.rg, Some(v), Some(low), 1.0)?;
            }
            _ => self
                .d
                .assemble(&self.q, &mut self.rg, vals.as_deref_mut(), 1.0)?,
        }
        let s_int = norm(&self.rg);
        let s_ext = self
            .d
            .subtract_external(&self.q, self.lambda, &mut self.rg, vals, 1.0)?;
        self.d.restrict(&self.rg, r);
        Ok(s_int.max(s_ext))
    }
    fn abs_floor(&self) -> f64 {
        self.d.axial_roundoff()
    }
    fn pattern(&self) -> Option<(&[usize], &[usize])> {
        Some((&self.d.col_ptr, &self.d.row_idx))
    }
    fn contiguous_first_rows(&self) -> Option<&[usize]> {
        // Every column of a discretisation's pattern is one run of rows from `first_row`
        // (the element couplings of a 1D mesh; `SparseSystem` relies on it as well).
        Some(&self.d.first_row)
    }
    fn tangent_lo(&self) -> Option<(&[f32], f64)> {
        self.tangent_lo.as_deref().map(|v| (v, self.lo_scale))
    }
}

/// The start of Newton's iteration at load factor `target` from the converged state `x` at
/// `lam`: the secant extrapolation of the path through the previous converged state `prev`
/// (the first step starts from `x`). Along a geometrically exact rod's path the axial and
/// transverse displacements change together; a Newton step from `x` alone moves them apart
/// and meets the axial stiffness `E A` (membrane strain of order `w'^2`), which the
/// backtracking then has to damp over many iterations.
pub fn secant_predictor(
    x: &[f64],
    lam: f64,
    prev: Option<&(f64, Vec<f64>)>,
    target: f64,
) -> Vec<f64> {
    match prev {
        Some((lp, xp)) if lam > *lp => {
            let f = (target - lam) / (lam - lp);
            x.iter().zip(xp).map(|(a, b)| a + f * (a - b)).collect()
        }
        _ => x.to_vec(),
    }
}

/// Static equilibrium by adaptive load stepping (cut the step on failure, grow it after
/// fast convergence). Fills `sol` (state, steps, convergence).
pub fn statics(
    sol: &mut Solution,
    p: &Problem,
    steps: usize,
    tol: f64,
    max_iter: usize,
    progress: bool,
) -> Result<()> {
    let d = &sol.disc;
    let floor = roundoff_floor(d);
    let set = NewtonSettings {
        tol,
        floor,
        max_iter,
    };
    sol.criterion = format!(
        "rel = |R_free|_2 / max(|R_int|_2, |lambda F_ext|_2, the step's initial scale) <= {tol:e}, or (after >= 1 iteration) rel <= max({tol:e}, round-off floor 200 eps (L/h_min)^3 = {floor:.3e}) and |dq|/|q| <= 1e-8; stagnation within 1e3 x of that bound with |dq|/|q| <= 1e-6 is accepted and flagged"
    );
    let mut sys = SparseSystem::new(d)?;
    let nfree = d.nfree();
    let mut x = vec![0.0; nfree];
    let mut st = Statics::with_tangent(d, floor, p.tangent);
    if st.tangent_lo.is_some() {
        sol.criterion.push_str(
            "; the tangent's scatter compensated (double-double: its low parts in the refinement's products)",
        );
    }
    if floor >= 1.0 {
        // The residual is round-off through and through: no step could be judged converged.
        sol.converged = false;
        sol.load_factor = 0.0;
        d.expand(&x, 0.0, &mut sol.q);
        sol.message = Some(format!(
            "no convergence: the mesh is too fine for double precision: the residual's round-off floor 200 eps (L/h_min)^3 = {floor:.3e} exceeds 1 (h_min = {:.3e}); use fewer elements (Hermite: up to about 2e4 for a floor below 1e-2) or a coarser grading; the unloaded state is reported",
            h_min(d)
        ));
        return Ok(());
    }
    let mut times = (0.0, 0.0);
    if d.kernel.info().theory == "linear" {
        // The linear theory's residual is affine in the state and in the load factor: one
        // factorisation at the full load solves it, refined with residual-only assemblies
        // (no load steps, no second tangent). Newton with load steps if that fails.
        st.lambda = 1.0;
        let rep = linear_solve(&mut sys, &mut st, &mut x, set, &mut times, false);
        if rep.converged {
            let mut rep = rep;
            rep.at = 1.0;
            sol.steps.push(rep);
            d.expand(&x, 1.0, &mut sol.q);
            sol.load_factor = 1.0;
            sol.converged = true;
            sol.timings.assembly = times.0;
            sol.timings.linear = times.1;
            sol.timings.refinement = sys.refinement_seconds;
            return Ok(());
        }
        x.iter_mut().for_each(|v| *v = 0.0);
        times = (0.0, 0.0);
        sys.refinement_seconds = 0.0;
    }
    let mut lam = 0.0;
    let mut dlam = 1.0 / steps as f64;
    let min_dlam = 1e-4 / steps as f64;
    let pb = super::bar(1000, progress, "load");
    let mut last_err: Option<String> = None;
    let mut prev: Option<(f64, Vec<f64>)> = None;
    let mut interrupted = false;
    while lam < 1.0 {
        // Ctrl-C (the CLI's SIGINT handler): stop before the next step, report what converged.
        if super::dynamics::interrupt_requested() {
            interrupted = true;
            break;
        }
        let target = (lam + dlam).min(1.0);
        st.lambda = target;
        let mut xt = secant_predictor(&x, lam, prev.as_ref(), target);
        let rep = newton(&mut sys, &mut st, &mut xt, set, &mut times);
        if rep.converged {
            prev = Some((lam, std::mem::replace(&mut x, xt)));
            lam = target;
            let fast = rep.iterations <= 4;
            let mut rep = rep;
            rep.at = lam;
            sol.steps.push(rep);
            if fast {
                dlam *= 1.5;
            }
            pb.set_position((lam * 1000.0) as u64);
        } else {
            let mut rep = rep;
            rep.at = target;
            let last = rep.residuals.last().copied().unwrap_or(f64::NAN);
            last_err = Some(format!(
                "Newton failed at load factor {target:.6} after {} iterations (|R|/|F| = {last:.3e}, tolerance {:.3e}): {}",
                rep.iterations,
                set.tol.max(set.floor),
                rep.failure.clone().unwrap_or_default()
            ));
            sol.steps.push(rep);
            dlam *= 0.5;
            if dlam < min_dlam {
                break;
            }
        }
    }
    pb.finish_and_clear();
    st.lambda = lam;
    d.expand(&x, lam, &mut sol.q);
    sol.load_factor = lam;
    sol.converged = lam >= 1.0;
    sol.timings.assembly = times.0;
    sol.timings.linear = times.1;
    sol.timings.refinement = sys.refinement_seconds;
    if interrupted {
        sol.message = Some(format!(
            "{} at load factor {lam:.6}; the last converged state (load factor {lam:.6}) is reported",
            super::dynamics::INTERRUPTED
        ));
    } else if !sol.converged {
        sol.message = Some(format!(
            "no convergence: {}; load step cut below {min_dlam:e}; the last converged state (load factor {lam:.6}) is reported",
            last_err.unwrap_or_default()
        ));
    } else if sol.steps.iter().any(|s| s.stagnated) {
        sol.message =
            Some("converged; some steps stagnated at the round-off floor (see `stagnated`)".into());
    }
    Ok(())
}

/// Helper for the dynamics and modal modules: a static solve of `d` at full load from zero.
pub(crate) fn static_state(
    d: &Discretization,
    tol: f64,
    max_iter: usize,
) -> Result<(Vec<f64>, Vec<StepReport>)> {
    let floor = roundoff_floor(d);
    let set = NewtonSettings {
        tol,
        floor,
        max_iter,
    };
    let mut sys = SparseSystem::new(d)?;
    let mut st = Statics::new(d);
    let mut x = vec![0.0; d.nfree()];
    let mut lam: f64 = 0.0;
    let mut dlam: f64 = 0.25;
    let mut times = (0.0, 0.0);
    let mut reps = vec![];
    let mut prev: Option<(f64, Vec<f64>)> = None;
    while lam < 1.0 {
        let target = (lam + dlam).min(1.0);
        st.lambda = target;
        let mut xt = secant_predictor(&x, lam, prev.as_ref(), target);
        let mut rep = newton(&mut sys, &mut st, &mut xt, set, &mut times);
        rep.at = target;
        if rep.converged {
            prev = Some((lam, std::mem::replace(&mut x, xt)));
            lam = target;
            if rep.iterations <= 4 {
                dlam *= 1.5;
            }
        } else {
            dlam *= 0.5;
            if dlam < 1e-5 {
                return Err(Error::Invalid(format!("the static (initial / prestress) state did not converge beyond load factor {lam}")));
            }
        }
        reps.push(rep);
    }
    let mut q = vec![0.0; d.ndof];
    d.expand(&x, 1.0, &mut q);
    Ok((q, reps))
}
