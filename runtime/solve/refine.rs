//! Accuracy on request: `[mesh] elements = "auto"` ([`Problem::elements_auto`]).
//!
//! A static problem is solved on a sequence of uniformly refined meshes `n0, 2 n0, 4 n0, ...`
//! (`n0 = mesh.elements`, 2 by default; the grading ratio is kept) and the discretisation
//! error of the tip displacement `d = [u, v, w](L)` (the tip twist `gamma(L)` when the tip
//! does not move) is estimated from successive meshes, Richardson-style:
//!
//! - `delta_k = |d_k - d_(k-1)| / |d_k|` (relative change on halving `h`);
//! - the observed order from three meshes `q_k = log2(delta_(k-1) / delta_k)`;
//! - the estimated relative error of mesh `k`: `E_k = delta_k / (2^q - 1)`, with `q` the
//!   expected order ([`expected_order`]: Hermite cubics 4, B-splines of degree `p`
//!   `2 (p - 1)`; the tip is a nodal value, which superconverges at twice the energy
//!   order `p - 1`) or, once two successive observed orders agree within 0.5, the smaller of
//!   them (then a measured lower or higher order replaces the assumed one). A single observed
//!   order never makes the estimate more optimistic than the expected order.
//!
//! The refinement stops at the first mesh (of at least three) whose estimate meets the
//! target and whose observed order confirms the assumption (within 1 of the expected order,
//! or stable): a much lower observed order keeps refining and is reported in `message`.
//! When the order stays unconfirmed (irregular convergence, e.g. a point load between
//! nodes), a mesh is accepted only if the pessimistic order-1 estimate
//! `max(delta_k, delta_(k-1))` meets the target.
//!
//! Every mesh's Newton solution is polished by up to 4 extra Newton corrections at full load
//! (iterative refinement for a linear problem): the Newton stopping test, a relative
//! residual, leaves tip errors up to ~1e-7 on moderately conditioned meshes (measured:
//! cubic B-splines on 256 elements, one iteration accepted at `|R|/|F| <= 1e-10`) and a
//! systematic 6e-9 on the rod's default scene (v(L) off by 2.6e-7 relative on every mesh
//! up to 128 elements), invisible in differences between meshes. The size of the last
//! correction of the tip is the mesh's *solver noise* `nu_k`. A difference
//! `delta_k <= 4 (nu_k + nu_(k-1)) + 4 eps` is at the noise level: it carries no order
//! information, and the error of that mesh is bounded by `max(delta_k, nu_k)` instead of
//! the Richardson estimate. When that bound is above the target, round-off stops the
//! refinement (`stopped_by = "roundoff"`) and the mesh with the smallest estimate is
//! returned. The cap is [`MAX_ELEMENTS`] elements (`"cap"`, the finest mesh returned); two
//! successive observed orders below 0.5 above the noise stop it too (`"stalled"`, the
//! finest mesh returned with the scatter of the last three differences as its estimate).
//!
//! Limits: an estimate from differences cannot see an error that does not shrink with `h`.
//! Measured: a point moment *inside* an element of a nonlinear (enhanced) cantilever leaves
//! a mesh-independent tip error of ~4e-10 (5e-9 in `w`) up to 4096 elements (meshes with a
//! node at the load converge, at order 1); targets below that level are not honest there.

use std::time::Instant;

use super::newton::{NewtonProblem, Statics};
use super::{norm, SolveOptions};
use crate::assembly::SparseSystem;
use crate::basis::BasisKind;
use crate::error::{invalid, Result};
use crate::problem::{Analysis, Problem};
use crate::solution::{Solution, Timings};

/// The first mesh of the sequence set by [`Problem::elements_auto`] and scenes.
pub const START_ELEMENTS: usize = 2;
/// The largest mesh of the sequence.
pub const MAX_ELEMENTS: usize = 4096;
/// The target when a scene says `elements = "auto"` without `target_error`.
pub const DEFAULT_TARGET: f64 = 1e-8;
/// Meshes needed before stopping: three give one observed order to check the expected one.
const MIN_MESHES: usize = 3;
/// A difference within this factor of the summed solver noise of its two meshes is noise
/// (`nu` is one sample of the noise, the size of one correction: a factor 4 covers its
/// spread in the measurements of tests/it/auto_mesh.rs).
const NOISE_FACTOR: f64 = 4.0;
/// An observed order more than this below the expected one is "far below".
const ORDER_SLACK: f64 = 1.0;
/// Two observed orders within this of each other are a measured (stable) order.
const STABLE_ORDER: f64 = 0.5;
/// Extra Newton corrections per mesh.
const MAX_POLISH: usize = 4;

/// The order of convergence of the tip displacement assumed for a basis: Hermite cubics 4,
/// B-splines of degree `p` `2 (p - 1)` (energy error `h^(p-1)`, a nodal value converges
/// like its square).
pub fn expected_order(basis: BasisKind) -> f64 {
    match basis {
        BasisKind::Hermite => 4.0,
        BasisKind::BSpline { degree } => 2.0 * (degree as f64 - 1.0),
    }
}

/// Checks the auto-mesh settings of a problem (called by [`Problem::validate`]).
pub fn validate(p: &Problem) -> Result<()> {
    let Some(t) = p.auto_mesh else {
        return Ok(());
    };
    if !(t.is_finite() && t > 0.0 && t < 1.0) {
        return Err(invalid(format!(
            "`mesh.target_error` must be a relative error in (0, 1), got {t:e}"
        )));
    }
    if !matches!(p.analysis, Analysis::Static { .. }) {
        return Err(invalid(format!(
            "`mesh.elements = \"auto\"` is for static analyses (it estimates the error of the static tip displacement); analysis.kind = \"{}\" needs an integer `mesh.elements`",
            p.analysis.name()
        )));
    }
    if p.elements > MAX_ELEMENTS / 4 {
        return Err(invalid(format!(
            "`mesh.elements` = {} is the first mesh of the \"auto\" sequence and must be at most {} (three meshes must fit under the cap of {MAX_ELEMENTS} elements)",
            p.elements,
            MAX_ELEMENTS / 4
        )));
    }
    Ok(())
}

/// Why the refinement stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The estimate of the returned mesh meets the target.
    Target,
    /// The differences reached the solver's noise before the target.
    RoundOff,
    /// Two successive differences did not halve (above the measured noise).
    Stalled,
    /// The next mesh would exceed [`MAX_ELEMENTS`].
    Cap,
    /// The solve of a mesh did not converge (that solution is returned).
    Solver,
}

impl StopReason {
    /// `"target"`, `"roundoff"`, `"stalled"`, `"cap"` or `"solver"` (summary.json).
    pub fn name(&self) -> &'static str {
        match self {
            StopReason::Target => "target",
            StopReason::RoundOff => "roundoff",
            StopReason::Stalled => "stalled",
            StopReason::Cap => "cap",
            StopReason::Solver => "solver",
        }
    }
}

/// One mesh of the sequence.
#[derive(Clone, Debug)]
pub struct MeshResult {
    /// Elements.
    pub elements: usize,
    /// `[u, v, w, gamma]` at `s = L` (after polishing).
    pub tip: [f64; 4],
    /// Whether its solve converged.
    pub converged: bool,
    /// Relative change of the tip quantity from the previous mesh, `delta_k`.
    pub difference: Option<f64>,
    /// Observed order `log2(delta_(k-1) / delta_k)` (both above the noise).
    pub order: Option<f64>,
    /// The order used in this mesh's estimate (`None`: at the noise level, or first mesh).
    pub order_used: Option<f64>,
    /// Estimated relative discretisation error of this mesh.
    pub estimate: Option<f64>,
    /// Relative size of the last Newton correction of the tip (the solver noise).
    pub noise: f64,
    /// `delta_k` is at the noise level of the two meshes.
    pub at_noise: bool,
    /// Extra Newton corrections applied.
    pub polish: usize,
    /// Relative change of the tip quantity by those corrections: the error the Newton
    /// stopping test had left (systematic, so invisible in the differences between meshes).
    pub polish_change: f64,
    /// Wall-clock time of this mesh (solve and polish), seconds.
    pub seconds: f64,
}

/// The error estimate of an auto-mesh solve (`Solution::error_estimate`).
#[derive(Clone, Debug)]
pub struct ErrorEstimate {
    /// The requested relative error.
    pub target: f64,
    /// Estimated relative discretisation error of the returned mesh (`None` when it is the
    /// only converged mesh).
    pub discretisation: Option<f64>,
    /// Observed order at the returned mesh (`None` below three meshes or at the noise).
    pub order_observed: Option<f64>,
    /// The order assumed for the basis ([`expected_order`]).
    pub order_expected: f64,
    /// Elements of the returned mesh.
    pub elements: usize,
    /// `"tip displacement |[u, v, w](L)|"` or `"tip twist |gamma(L)|"`.
    pub quantity: &'static str,
    /// Why the refinement stopped.
    pub stopped_by: StopReason,
    /// Every mesh solved, in order.
    pub per_mesh: Vec<MeshResult>,
}

impl ErrorEstimate {
    /// The element counts of the meshes solved.
    pub fn meshes(&self) -> Vec<usize> {
        self.per_mesh.iter().map(|m| m.elements).collect()
    }

    /// The `error_estimate` object of summary.json: `discretisation`, `meshes`,
    /// `order_observed` (null where undefined), and `target`, `elements`, `quantity`,
    /// `order_expected`, `stopped_by`, `tip_per_mesh` ([u, v, w, gamma] per mesh) and
    /// `per_mesh` (difference, order, order used, estimate, solver noise, at_noise, polish
    /// corrections and the change they made, seconds).
    pub fn to_json(&self) -> serde_json::Value {
        let fin = |x: Option<f64>| x.filter(|v| v.is_finite());
        let per: Vec<serde_json::Value> = self
            .per_mesh
            .iter()
            .map(|m| {
                serde_json::json!({
                    "elements": m.elements,
                    "converged": m.converged,
                    "difference": fin(m.difference),
                    "order": fin(m.order),
                    "order_used": fin(m.order_used),
                    "estimate": fin(m.estimate),
                    "solver_noise": fin(Some(m.noise)),
                    "at_noise": m.at_noise,
                    "polish_corrections": m.polish,
                    "polish_change": fin(Some(m.polish_change)),
                    "seconds": m.seconds,
                })
            })
            .collect();
        let tips: Vec<[f64; 4]> = self.per_mesh.iter().map(|m| m.tip).collect();
        serde_json::json!({
            "discretisation": fin(self.discretisation),
            "meshes": self.meshes(),
            "order_observed": fin(self.order_observed),
            "target": self.target,
            "elements": self.elements,
            "quantity": self.quantity,
            "order_expected": self.order_expected,
            "stopped_by": self.stopped_by.name(),
            "tip_per_mesh": tips,
            "per_mesh": per,
        })
    }

    /// One line for the terminal summary.
    pub fn line(&self) -> String {
        let meshes: Vec<String> = self.meshes().iter().map(|n| n.to_string()).collect();
        format!(
            "{} relative ({}; target {:e}; meshes {}; observed order {}, expected {}; stopped by {})",
            self.discretisation
                .map(|e| format!("{e:.2e}"))
                .unwrap_or_else(|| "unknown".into()),
            self.quantity,
            self.target,
            meshes.join(" "),
            self.order_observed
                .map(|q| format!("{q:.2}"))
                .unwrap_or_else(|| "n/a".into()),
            self.order_expected,
            self.stopped_by.name()
        )
    }
}

/// The quantity whose error is estimated.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Quantity {
    Displacement,
    Twist,
}

impl Quantity {
    fn of(self, tip: [f64; 4]) -> Vec<f64> {
        match self {
            Quantity::Displacement => tip[..3].to_vec(),
            Quantity::Twist => vec![tip[3]],
        }
    }
    fn name(self) -> &'static str {
        match self {
            Quantity::Displacement => "tip displacement |[u, v, w](L)|",
            Quantity::Twist => "tip twist |gamma(L)|",
        }
    }
    /// `|a - b| / |a|` (`|b|` if `a` vanishes; 0 if both do).
    fn rel(self, a: [f64; 4], b: [f64; 4]) -> f64 {
        let (a, b) = (self.of(a), self.of(b));
        let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
        let s = norm(&a).max(if norm(&a) > 0.0 { 0.0 } else { norm(&b) });
        if s > 0.0 {
            norm(&d) / s
        } else {
            0.0
        }
    }
}

/// `[u, v, w, gamma]` at `s = L` of the global coefficients `q`.
fn tip_of(sol: &Solution, q: &[f64]) -> [f64; 4] {
    let f = sol.disc.fields_at(q, sol.length());
    [f[0][0], f[1][0], f[2][0], f[3][0]]
}

/// Up to [`MAX_POLISH`] Newton corrections at the converged state (its load factor),
/// applied while the residual does not grow tenfold; stops when the tip correction no
/// longer halves. Returns the relative size of the last tip correction computed and the
/// number applied.
fn polish(sol: &mut Solution, qty: Quantity) -> Result<(f64, usize)> {
    let d = &sol.disc;
    let mut sys = SparseSystem::new(d)?;
    let mut st = Statics::new(d);
    st.lambda = sol.load_factor;
    let nfree = d.nfree();
    let mut x = vec![0.0; nfree];
    d.restrict(&sol.q, &mut x);
    let mut q = sol.q.clone();
    let mut qt = vec![0.0; d.ndof];
    let mut r = vec![0.0; nfree];
    let mut rt = vec![0.0; nfree];
    let mut last = f64::INFINITY;
    let mut applied = 0;
    for _ in 0..MAX_POLISH {
        sys.clear();
        if st.eval(&x, &mut r, Some(&mut sys.vals)).is_err() {
            break;
        }
        let r0 = norm(&r);
        let mut dx: Vec<f64> = r.iter().map(|v| -v).collect();
        if sys.solve(&mut dx).is_err() {
            break;
        }
        let xt: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a + b).collect();
        d.expand(&xt, st.lambda, &mut qt);
        let c = qty.rel(tip_of(sol, &q), tip_of(sol, &qt));
        let halved = c <= 0.5 * last;
        last = c;
        match st.eval(&xt, &mut rt, None) {
            Ok(_) if norm(&rt) <= 10.0 * r0 => {
                x = xt;
                std::mem::swap(&mut q, &mut qt);
                applied += 1;
            }
            _ => break,
        }
        if !halved || c <= 4.0 * f64::EPSILON {
            break;
        }
    }
    sol.q = q;
    Ok((last, applied))
}

fn add(t: &mut Timings, s: &Timings) {
    t.setup += s.setup;
    t.assembly += s.assembly;
    t.linear += s.linear;
    t.refinement += s.refinement;
}

/// Solves `p` (static, `p.auto_mesh = Some(target)`) on doubling meshes until the estimated
/// relative discretisation error of the tip meets `target` (see the module documentation).
/// Returns the chosen mesh's solution with `error_estimate` set; `message` says when the
/// target was not met (round-off, cap, stall, solver failure) or the observed order was far
/// below the expected one. Timings: setup, assembly and linear summed over every mesh,
/// total the whole sequence.
pub fn solve_auto(p: &Problem, target: f64, opts: SolveOptions) -> Result<Solution> {
    let t0 = Instant::now();
    p.validate()?;
    let q_exp = expected_order(p.basis);
    let mut sols: Vec<Solution> = vec![];
    let mut rows: Vec<MeshResult> = vec![];
    let mut notes: Vec<String> = vec![];
    // Observed orders far below the expected one ("q on n"), reported in `message`.
    let mut low: Vec<String> = vec![];
    // The last accepted estimate assumed order 1 (the observed order was not confirmed).
    let mut conservative = false;
    let mut timings = Timings::default();
    let mut qty: Option<Quantity> = None;
    let mut n = p.elements;
    let stop = loop {
        let ts = Instant::now();
        let mut pk = p.clone();
        pk.auto_mesh = None;
        pk.elements = n;
        let mut sol = super::solve_with(&pk, opts)?;
        add(&mut timings, &sol.timings);
        if !sol.converged {
            rows.push(MeshResult {
                elements: n,
                tip: sol.tip(),
                converged: false,
                difference: None,
                order: None,
                order_used: None,
                estimate: None,
                noise: f64::NAN,
                at_noise: false,
                polish: 0,
                polish_change: 0.0,
                seconds: ts.elapsed().as_secs_f64(),
            });
            notes.push(format!(
                "auto mesh: the solve on {n} elements did not converge ({})",
                sol.message.clone().unwrap_or_default()
            ));
            sol.message = None;
            sols.push(sol);
            break StopReason::Solver;
        }
        let q = *qty.get_or_insert_with(|| {
            let t = sol.tip();
            if norm(&t[..3]) > 0.0 {
                Quantity::Displacement
            } else {
                Quantity::Twist
            }
        });
        let tp = Instant::now();
        let unpolished = sol.tip();
        let (noise, applied) = polish(&mut sol, q)?;
        timings.linear += tp.elapsed().as_secs_f64();
        sol.validity = crate::validity::assess(&sol, &pk);
        let tip = sol.tip();
        let mut row = MeshResult {
            elements: n,
            tip,
            converged: true,
            difference: None,
            order: None,
            order_used: None,
            estimate: None,
            noise,
            at_noise: false,
            polish: applied,
            polish_change: q.rel(tip, unpolished),
            seconds: ts.elapsed().as_secs_f64(),
        };
        let k = rows.len();
        let mut accept = false;
        conservative = false;
        let mut stop = None;
        if let Some(prev) = rows.last() {
            let delta = q.rel(tip, prev.tip);
            let level = NOISE_FACTOR * (noise + prev.noise) + 4.0 * f64::EPSILON;
            row.difference = Some(delta);
            row.at_noise = delta <= level;
            if row.at_noise {
                // No order information: the error is bounded by the change and the noise.
                row.estimate = Some(delta.max(noise));
            } else {
                row.order = match prev.difference {
                    Some(dp) if !prev.at_noise && dp > 0.0 => Some((dp / delta).log2()),
                    _ => None,
                };
                let stable = match (row.order, prev.order) {
                    (Some(a), Some(b)) => (a - b).abs() <= STABLE_ORDER,
                    _ => false,
                };
                let q_used = match (row.order, prev.order) {
                    (Some(a), Some(b)) if stable => a.min(b),
                    (Some(a), _) => a.min(q_exp),
                    _ => q_exp,
                }
                .max(1.0);
                row.order_used = Some(q_used);
                row.estimate = Some(delta / (2f64.powf(q_used) - 1.0));
                let order_ok = stable || row.order.is_some_and(|a| a >= q_exp - ORDER_SLACK);
                if let Some(a) = row.order {
                    if !order_ok {
                        low.push(format!("{a:.2} on {n}"));
                    }
                }
                accept = order_ok;
                // An unconfirmed order (irregular convergence, e.g. a point load between
                // nodes): accept only what the pessimistic order 1 bounds on two successive
                // meshes, `E = max(delta_k, delta_(k-1))`.
                if let Some(dp) = prev
                    .difference
                    .filter(|d| !order_ok && k + 1 >= MIN_MESHES && delta <= target && *d <= target)
                {
                    row.order_used = Some(1.0);
                    row.estimate = Some(delta.max(dp));
                    accept = true;
                    conservative = true;
                }
                // Two successive differences that shrink by less than 2^0.5 above the noise
                // (a genuine order 1, an interior point moment in the nonlinear theories,
                // measured 1.00, is not a stall).
                let grew = |r: &MeshResult| r.order.is_some_and(|a| a < 0.5);
                if k >= 2 && grew(&row) && grew(prev) {
                    stop = Some(StopReason::Stalled);
                }
            }
            let est = row.estimate.expect("set above");
            if k + 1 >= MIN_MESHES && est <= target && (accept || row.at_noise) {
                stop = Some(StopReason::Target);
            } else if row.at_noise && est > target && k + 1 >= MIN_MESHES {
                stop = Some(StopReason::RoundOff);
            }
        }
        rows.push(row);
        sols.push(sol);
        if let Some(s) = stop {
            break s;
        }
        if 2 * n > MAX_ELEMENTS {
            break StopReason::Cap;
        }
        n *= 2;
    };
    // The returned mesh: the smallest estimate (the coarser on ties) when round-off
    // stopped the refinement; the last one otherwise. A stall's estimate is the scatter of
    // the last three differences (the sequence does not converge below it).
    if stop == StopReason::Stalled {
        let scatter = rows[rows.len().saturating_sub(3)..]
            .iter()
            .filter_map(|r| r.difference)
            .fold(0.0, f64::max);
        let last = rows.last_mut().expect("a mesh");
        last.estimate = Some(scatter);
        last.order_used = None;
    }
    let chosen = match stop {
        StopReason::Target | StopReason::Solver | StopReason::Cap | StopReason::Stalled => {
            rows.len() - 1
        }
        StopReason::RoundOff => {
            let mut best = rows.len() - 1;
            for (i, r) in rows.iter().enumerate() {
                if let (Some(e), Some(b)) = (r.estimate, rows[best].estimate) {
                    if e < b || (e == b && i < best) {
                        best = i;
                    }
                }
            }
            best
        }
    };
    let c = &rows[chosen];
    if !low.is_empty() {
        let skip = low.len().saturating_sub(4);
        notes.push(format!(
            "auto mesh: observed order far below the expected {q_exp} ({}{} elements): kept refining",
            if skip > 0 { "..., " } else { "" },
            low[skip..].join(", ")
        ));
    }
    if conservative && stop == StopReason::Target {
        notes.push(
            "auto mesh: the order was not confirmed; the estimate is the larger of the last two differences (order 1, pessimistic), both at most the target".to_string(),
        );
    }
    if let (Some(a), Some(u), false) = (c.order, c.order_used, conservative) {
        if u < q_exp - ORDER_SLACK {
            notes.push(format!(
                "auto mesh: the observed order {a:.2} is stable but below the expected {q_exp}: the estimate uses {u:.2}"
            ));
        }
    }
    let est_text = c
        .estimate
        .map(|e| format!("{e:.2e}"))
        .unwrap_or_else(|| "unknown".into());
    match stop {
        StopReason::Target if c.at_noise => notes.push(format!(
            "auto mesh: on {} elements the tip changes by {:.1e} relative, at the solver's noise level: the discretisation error is below it",
            c.elements,
            c.difference.unwrap_or(0.0)
        )),
        StopReason::RoundOff => {
            let last = rows.last().expect("a mesh");
            notes.push(format!(
                "auto mesh: round-off stopped the refinement before the target {target:e}: on {} elements the tip changes by {:.1e} relative, at the level of the solver's noise ({:.1e}, the last Newton correction); returning {} elements (estimated error {est_text})",
                last.elements,
                last.difference.unwrap_or(0.0),
                last.noise,
                c.elements
            ))
        }
        StopReason::Stalled => {
            let last = rows.last().expect("a mesh");
            notes.push(format!(
                "auto mesh: the tip differences stopped decreasing above the measured solver noise (observed orders below 0.5 on {} and {} elements): irregular convergence (e.g. a point load between nodes), round-off beyond the measured noise, or meshes approaching different equilibria; returning the finest mesh, {} elements, with the scatter of the last differences as its estimate ({est_text})",
                rows[rows.len() - 2].elements,
                last.elements,
                c.elements
            ))
        }
        StopReason::Cap => notes.push(format!(
            "auto mesh: reached the cap of {MAX_ELEMENTS} elements before the target {target:e}; returning the finest mesh, {} elements (estimated error {est_text})",
            c.elements
        )),
        _ => {}
    }
    let mut sol = sols.swap_remove(chosen);
    let estimate = ErrorEstimate {
        target,
        discretisation: c.estimate,
        order_observed: c.order,
        order_expected: q_exp,
        elements: c.elements,
        quantity: qty.unwrap_or(Quantity::Displacement).name(),
        stopped_by: stop,
        per_mesh: rows,
    };
    if !notes.is_empty() {
        let mut m: Vec<String> = sol.message.take().into_iter().collect();
        m.extend(notes);
        sol.message = Some(m.join("; "));
    }
    sol.error_estimate = Some(estimate);
    timings.total = t0.elapsed().as_secs_f64();
    sol.timings = timings;
    Ok(sol)
}
