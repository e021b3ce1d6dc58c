//! Stability of the static load path: divergence and flutter.
//!
//! Scene: `[analysis] kind = "stability"`, `max_load_factor = 1.0` (the loads of the scene
//! times this at the end of the path), `steps = 20` (load increments), `tolerance = 1e-10`
//! (relative residual of the static solves). Needs mass (`section.rho > 0`); like modal
//! analyses, it uses the 3D fields unless `fields = "planar"` (a planar load can make the
//! beam buckle or flutter out of its plane) and the `_dynamic` kernel variant (the mass).
//!
//! The path is followed from load factor 0 to `max_load_factor` in `steps` increments
//! (Newton with the secant predictor of [`super::newton::secant_predictor`]; a failed
//! increment is halved, down to `1e-4` of the nominal one, and grows back by 1.5 after fast
//! convergence, never beyond the nominal increment). At each converged point the pencil
//! `(K, M)` of the free dofs is assessed: `K` is the tangent of the static residual
//! (internal tangent and the dead moments' unsymmetric load stiffness), `M` the mass at that
//! state, and all eigenvalues `mu = omega^2` of `K x = mu M x` are computed (dense, faer):
//!
//! - divergence: the number of real negative `mu` changes (a real eigenvalue of `K` crossed
//!   zero: `det K = det M prod mu` changed sign, or two crossed together, as a circular
//!   section's double buckling root does, which the sign of `det K` alone would miss);
//! - flutter: the number of complex `mu` (see [`real_tolerance`]) changes while no real
//!   eigenvalue has crossed zero.
//!
//! Between the last stable and the first unstable point the load factor is bisected
//! (static solve at each midpoint from the interpolated bracket states) until the bracket is
//! `1e-8` relative; the critical load factor is its midpoint, the kind that of its unstable
//! end. The solution holds the state at the stable end of the bracket (`q`, `load_factor`)
//! and the 6 lowest eigenpairs at its unstable end (`modes`: the buckling or flutter mode;
//! no "rigid" class there, a divergence root is ~0 and "negative").
//!
//! If the path stops converging before an instability is found, the analysis reports it
//! (`converged = false`, the message says where). A limit point is a divergence (the tangent
//! is singular there) that load control cannot pass: when the lowest real eigenvalue of the
//! last two converged points extrapolates to zero (`mu^2` linear in the load factor, as at a
//! fold) before the first load factor that failed, the critical point is reported as a
//! divergence at the last converged load factor (a lower bound, within the last cut
//! increment of the fold); otherwise `kind = "none"`, `load_factor = null`.
//!
//! Limits: an instability that appears and disappears between two converged points (a
//! flutter window narrower than an increment) is not seen; use more `steps`.

use faer::linalg::solvers::Solve;
use faer::{c64, Mat};

use super::newton::{newton, roundoff_floor, secant_predictor, NewtonSettings, Statics};
use crate::assembly::{Discretization, SparseSystem};
use crate::error::{Error, Result};
use crate::solution::{Critical, CriticalKind, Solution};

/// Safety factor `C` of [`real_tolerance`].
pub const REAL_SAFETY: f64 = 10.0;

/// Relative width of the final bisection bracket of the critical load factor.
pub const BISECTION_TOLERANCE: f64 = 1e-8;

/// Eigenvalues (and optionally eigenvectors) of the pencil `K x = mu M x`.
pub struct Pencil {
    /// `mu = omega^2` as `(re, im)`, in the eigensolver's order.
    pub values: Vec<(f64, f64)>,
    /// Right eigenvectors in the free dofs (column `i` belongs to `values[i]`), if requested.
    pub vectors: Option<Mat<c64>>,
    /// The round-off scale `delta = eps ||M~^-1 K~||` of the computed eigenvalues (see
    /// [`real_tolerance`]).
    pub delta: f64,
}

/// The eigenvalues of `K x = mu M x` (dense, general: `K` need not be symmetric), computed
/// as those of `A~ = M~^-1 K~` with the Jacobi scaling `M~ = D M D`, `K~ = D K D`,
/// `D = diag(M)^-1/2`: a congruence (same eigenvalues; eigenvectors `x = D x~`) after which
/// a finite-element mass matrix is `O(1)`-conditioned whatever the dofs' units (values,
/// slopes, twist), so that `||A~||` is the size of the spectrum rather than of the units.
pub fn pencil_eigen(k: &Mat<f64>, m: &Mat<f64>, vectors: bool) -> Result<Pencil> {
    let n = k.nrows();
    let dsc: Vec<f64> = (0..n)
        .map(|i| {
            let mii = m[(i, i)];
            if mii.is_finite() && mii > 0.0 {
                1.0 / mii.sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let ms = Mat::<f64>::from_fn(n, n, |i, j| dsc[i] * m[(i, j)] * dsc[j]);
    let ks = Mat::<f64>::from_fn(n, n, |i, j| dsc[i] * k[(i, j)] * dsc[j]);
    let a = ms.partial_piv_lu().solve(&ks);
    if (0..n).any(|j| (0..n).any(|i| !a[(i, j)].is_finite())) {
        return Err(Error::Linear("singular mass matrix".into()));
    }
    // ||A~||_2 <= sqrt(||A~||_1 ||A~||_inf)
    let n1 = (0..n)
        .map(|j| (0..n).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let ninf = (0..n)
        .map(|i| (0..n).map(|j| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let delta = f64::EPSILON * (n1 * ninf).sqrt();
    if vectors {
        let eig = a
            .eigen()
            .map_err(|e| Error::Linear(format!("eigen solver: {e:?}")))?;
        let s = eig.S();
        let u = eig.U();
        let values = (0..n).map(|i| (s[i].re, s[i].im)).collect();
        let x = Mat::<c64>::from_fn(n, n, |i, j| {
            let c = u[(i, j)];
            c64::new(dsc[i] * c.re, dsc[i] * c.im)
        });
        Ok(Pencil {
            values,
            vectors: Some(x),
            delta,
        })
    } else {
        let s = a
            .eigenvalues()
            .map_err(|e| Error::Linear(format!("eigen solver: {e:?}")))?;
        Ok(Pencil {
            values: s.iter().map(|c| (c.re, c.im)).collect(),
            vectors: None,
            delta,
        })
    }
}

/// The largest imaginary part that round-off can give an eigenvalue `mu` whose exact value
/// is real: `C (delta + sqrt(delta |mu|))`, `C =` [`REAL_SAFETY`], `delta` from
/// [`pencil_eigen`]. Both modal (stable / complex) and stability (flutter) use it.
///
/// Derivation. The computed eigenvalues of `A~ = M~^-1 K~` are the exact eigenvalues of
/// `A~ + E` with `||E||_2 <= c delta`, `delta = eps ||A~||_2` (backward stability of the LU
/// solve with the `O(1)`-conditioned scaled mass and of the Hessenberg QR algorithm; `c` is
/// a small constant in practice). A simple real eigenvalue of a real matrix stays real under
/// a real perturbation; a spurious imaginary part needs two eigenvalues at (or near) the
/// same `mu`: a double root, semisimple (the v- and w-modes of a circular section) or
/// defective (a pair at coalescence). On their invariant subspace (basis condition `kappa`)
/// `A~` is a real 2x2 block `B = [[a, b], [c, d]]` of norm about `|mu|` with real
/// eigenvalues, i.e. discriminant `((a - d)/2)^2 + b c >= 0`. A perturbation `F`,
/// `||F|| <= e := kappa c delta`, moves the discriminant by at most
/// `(|a - d| + |b| + |c|) e + 2 e^2 <= 4 |mu| e + 2 e^2`, so the perturbed pair has
/// `|Im| <= sqrt(4 |mu| e + 2 e^2) <= 2 sqrt(e |mu|) + sqrt(2) e`, without any assumption of
/// diagonalisability. Hence `|Im mu| <= C (delta + sqrt(delta |mu|))` with `C = 10`
/// (covering `kappa c` up to 25 in the square-root term, which dominates whenever
/// `delta < |mu|`). Measured on unloaded circular-section cantilevers (4 to 40 elements,
/// Hermite and B-splines, with and without rotary inertia, tests/it/stability.rs) the round-off
/// splitting of the (semisimple) double roots is at most 7.4e-8 of this bound
/// (`|Im| / |mu| <= 1.1e-10`; without the Jacobi scaling it was 1.5e-8). The bound is
/// `O(sqrt(eps))` relative for a low mode (about 1e-3 for the lowest mode at 10 elements),
/// which is what a defective double root allows. Its cost is the resolution of a flutter
/// onset: a pair that separates like `|mu| sqrt(lambda - lambda_f)` is located to
/// `O(C^2 delta / |mu|)` relative, the round-off level of `mu` itself; one that separates
/// linearly from `lambda = 0` ("flutter at any load", a dead axial torque on a cantilever) is
/// reported at the load factor where the split reaches the bound (about 1e-5 to 1e-4 of the
/// loads at 10 to 20 elements), a detection floor, not a physical value.
pub fn real_tolerance(mu: (f64, f64), delta: f64) -> f64 {
    let mag = (mu.0 * mu.0 + mu.1 * mu.1).sqrt();
    REAL_SAFETY * (delta + (delta * mag).sqrt())
}

/// Whether `mu` counts as real (see [`real_tolerance`]).
pub fn is_real(mu: (f64, f64), delta: f64) -> bool {
    mu.1.abs() <= real_tolerance(mu, delta)
}

/// Counts of a pencil's eigenvalues at one point of the path.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Assessment {
    /// Real eigenvalues `mu < 0`.
    negative: usize,
    /// Complex eigenvalues (both members of each pair).
    complex: usize,
    /// The smallest real `mu > 0` (the fold evidence), `inf` if none.
    min_positive: f64,
}

impl Assessment {
    fn of(p: &Pencil) -> Assessment {
        let mut a = Assessment {
            negative: 0,
            complex: 0,
            min_positive: f64::INFINITY,
        };
        for &mu in &p.values {
            if !is_real(mu, p.delta) {
                a.complex += 1;
            } else if mu.0 < 0.0 {
                a.negative += 1;
            } else {
                a.min_positive = a.min_positive.min(mu.0);
            }
        }
        a
    }

    /// The instability relative to the reference `base` (load factor 0), if any.
    fn instability(&self, base: &Assessment) -> Option<CriticalKind> {
        if self.negative != base.negative {
            Some(CriticalKind::Divergence)
        } else if self.complex != base.complex {
            Some(CriticalKind::Flutter)
        } else {
            None
        }
    }
}

/// Dense free tangent `K` and mass `M` at the global state `q` and load factor `lambda`.
fn pencil_at(
    d: &Discretization,
    sys: &mut SparseSystem,
    q: &[f64],
    lambda: f64,
    vectors: bool,
) -> Result<Pencil> {
    let (kd, md) = super::modal::dense_tangent_and_mass(d, sys, q, lambda)?;
    pencil_eigen(&kd, &md, vectors)
}

/// A converged, assessed point of the path.
struct Point {
    lam: f64,
    x: Vec<f64>,
    a: Assessment,
}

/// Runs the stability analysis on `sol.disc` and fills `sol` (see the module docs).
pub fn run(
    sol: &mut Solution,
    max_load_factor: f64,
    steps: usize,
    tol: f64,
    progress: bool,
) -> Result<()> {
    let d = &sol.disc;
    let n = d.nfree();
    if n > 3000 {
        return Err(Error::Invalid(format!("a stability analysis solves a dense eigenproblem at every point of the path: {n} free dofs is too many (at most 3000); use fewer `mesh.elements`")));
    }
    let floor = roundoff_floor(d);
    let set = NewtonSettings {
        tol,
        floor,
        max_iter: 30,
    };
    sol.criterion = format!(
        "static path: rel = |R_free|_2 / max(|R_int|_2, |lambda F_ext|_2) <= {tol:e} (or at the round-off floor {floor:.3e} with |dq|/|q| <= 1e-8); stability: eigenvalues mu of K x = mu M x ({n} free dofs, dense), mu real when |Im mu| <= {REAL_SAFETY} (delta + sqrt(delta |mu|)), delta = eps ||M~^-1 K~||; divergence when the count of real mu < 0 changes, flutter when the count of complex mu changes; critical load factor bisected to {BISECTION_TOLERANCE:e} relative"
    );
    let mut sys = SparseSystem::new(d)?;
    let mut st = Statics::new(d);
    let mut times = (0.0, 0.0);
    let mut t_eig = 0.0;
    let mut q = vec![0.0; d.ndof];
    let mut assess = |x: &[f64], lam: f64, sys: &mut SparseSystem, vectors: bool| {
        let t = std::time::Instant::now();
        d.expand(x, lam, &mut q);
        let p = pencil_at(d, sys, &q, lam, vectors);
        t_eig += t.elapsed().as_secs_f64();
        p
    };

    let p0 = assess(&vec![0.0; n], 0.0, &mut sys, false)?;
    let base = Assessment::of(&p0);
    let mut stable = Point {
        lam: 0.0,
        x: vec![0.0; n],
        a: base,
    };
    let mut message: Option<String> = None;
    let mut converged = true;
    let mut critical = Critical {
        load_factor: None,
        kind: CriticalKind::None,
    };
    // The first unstable point found (and its kind).
    let mut unstable: Option<(Point, CriticalKind)> = None;
    if base.negative > 0 || base.complex > 0 {
        message = Some(format!(
            "the unloaded state is already unstable ({} real negative and {} complex eigenvalues of K x = omega^2 M x)",
            base.negative, base.complex
        ));
        critical = Critical {
            load_factor: Some(0.0),
            kind: if base.negative > 0 {
                CriticalKind::Divergence
            } else {
                CriticalKind::Flutter
            },
        };
    } else {
        // Follow the path.
        let dlam0 = max_load_factor / steps as f64;
        let min_dlam = 1e-4 * dlam0;
        let mut dlam = dlam0;
        let mut prev: Option<(f64, Vec<f64>)> = None;
        let mut failed_at: Option<(f64, String)> = None;
        let mut prev_min: Option<(f64, f64)> = None;
        let pb = super::bar(1000, progress, "load");
        while stable.lam < max_load_factor {
            let target = (stable.lam + dlam).min(max_load_factor);
            st.lambda = target;
            let mut xt = secant_predictor(&stable.x, stable.lam, prev.as_ref(), target);
            let mut rep = newton(&mut sys, &mut st, &mut xt, set, &mut times);
            rep.at = target;
            if !rep.converged {
                let last = rep.residuals.last().copied().unwrap_or(f64::NAN);
                failed_at = Some((
                    target,
                    format!(
                        "Newton failed at load factor {target:.8e} after {} iterations (|R|/|F| = {last:.3e}): {}",
                        rep.iterations,
                        rep.failure.clone().unwrap_or_default()
                    ),
                ));
                sol.steps.push(rep);
                dlam *= 0.5;
                if dlam < min_dlam {
                    break;
                }
                continue;
            }
            let fast = rep.iterations <= 4;
            sol.steps.push(rep);
            let a = Assessment::of(&assess(&xt, target, &mut sys, false)?);
            let point = Point {
                lam: target,
                x: xt,
                a,
            };
            if let Some(kind) = a.instability(&base) {
                unstable = Some((point, kind));
                break;
            }
            prev_min = Some((stable.lam, stable.a.min_positive));
            prev = Some((stable.lam, std::mem::replace(&mut stable, point).x));
            failed_at = None;
            if fast {
                dlam = (dlam * 1.5).min(dlam0);
            }
            pb.set_position((stable.lam / max_load_factor * 1000.0) as u64);
        }
        pb.finish_and_clear();
        if unstable.is_none() && stable.lam < max_load_factor {
            converged = false;
            let (lf, why) = failed_at.unwrap_or((f64::NAN, String::new()));
            // Fold evidence: mu_min^2 linear in the load factor through the last two points.
            let (l2, m2) = (stable.lam, stable.a.min_positive);
            let fold = prev_min.and_then(|(l1, m1)| {
                (m1.is_finite() && m2.is_finite() && m1 > m2 && l2 > l1)
                    .then(|| l2 + m2 * m2 * (l2 - l1) / (m1 * m1 - m2 * m2))
            });
            let step = lf - l2;
            match fold {
                Some(lf_fold) if lf_fold <= lf + step => {
                    critical = Critical {
                        load_factor: Some(l2),
                        kind: CriticalKind::Divergence,
                    };
                    message = Some(format!(
                        "the path stops converging beyond load factor {l2:.8e} ({why}); the lowest real eigenvalue of K x = omega^2 M x falls towards zero (from {:.6e} at 0 to {m2:.6e}; fold extrapolation: zero at {lf_fold:.8e}): a limit point, i.e. a divergence, reported at the last converged load factor (a lower bound within {step:.3e})",
                        base.min_positive
                    ));
                }
                _ => {
                    message = Some(format!(
                        "no instability found up to load factor {l2:.8e}, where the path stops converging ({why}); the lowest real eigenvalue of K x = omega^2 M x went from {:.6e} at 0 to {m2:.6e} (no sign of a limit point); the last converged state is reported",
                        base.min_positive
                    ));
                }
            }
        }
    }

    // Bisection between the last stable and the first unstable point.
    let mut modes_at: (Vec<f64>, f64) = (stable.x.clone(), stable.lam);
    if let Some((mut hi, mut kind)) = unstable {
        let mut hi_x = Some(std::mem::take(&mut hi.x));
        let mut hi_lam = hi.lam;
        let mut note = String::new();
        let mut iters = 0;
        while hi_lam - stable.lam > BISECTION_TOLERANCE * hi_lam && iters < 200 {
            iters += 1;
            let mid = 0.5 * (stable.lam + hi_lam);
            st.lambda = mid;
            let mut xt = match &hi_x {
                Some(xh) => {
                    let f = (mid - stable.lam) / (hi_lam - stable.lam);
                    stable
                        .x
                        .iter()
                        .zip(xh)
                        .map(|(a, b)| a + f * (b - a))
                        .collect()
                }
                None => stable.x.clone(),
            };
            let mut rep = newton(&mut sys, &mut st, &mut xt, set, &mut times);
            if !rep.converged {
                xt = stable.x.clone();
                rep = newton(&mut sys, &mut st, &mut xt, set, &mut times);
            }
            rep.at = mid;
            let ok = rep.converged;
            let why = rep.failure.clone().unwrap_or_default();
            sol.steps.push(rep);
            if !ok {
                note = format!("; the bisection stopped at a bracket of {:.3e} relative: Newton failed at load factor {mid:.8e} ({why})", (hi_lam - stable.lam) / hi_lam);
                break;
            }
            let a = Assessment::of(&assess(&xt, mid, &mut sys, false)?);
            match a.instability(&base) {
                Some(k) => {
                    kind = k;
                    hi_lam = mid;
                    hi_x = Some(xt);
                }
                None => {
                    stable = Point { lam: mid, x: xt, a };
                }
            }
        }
        let lc = 0.5 * (stable.lam + hi_lam);
        critical = Critical {
            load_factor: Some(lc),
            kind,
        };
        message = Some(format!(
            "{} at load factor {lc:.10e} (bracket [{:.10e}, {hi_lam:.10e}], {iters} bisections){note}",
            kind.name(),
            stable.lam
        ));
        if let Some(xh) = hi_x {
            modes_at = (xh, hi_lam);
        }
    }

    // The 6 lowest eigenpairs at the unstable end of the bracket (or at the last state).
    let pen = assess(&modes_at.0, modes_at.1, &mut sys, true)?;
    // (a restrained beam has no rigid modes: the critical root, ~0 here, is "negative")
    let modes = super::modal::modes_of(d, &pen, 6, false);
    sol.modes = modes;
    d.expand(&stable.x, stable.lam, &mut sol.q);
    sol.load_factor = stable.lam;
    sol.converged = converged;
    sol.message = message;
    sol.critical = Some(critical);
    sol.timings.assembly = times.0;
    sol.timings.linear = times.1 + t_eig;
    sol.timings.refinement = sys.refinement_seconds;
    Ok(())
}
