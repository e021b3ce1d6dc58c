//! Galerkin assembly of residuals and tangents from point kernels.
//!
//! Global dof `b * nf + f` is basis function `b` of field `f` (`nf = 4` in 3D: u, v, w,
//! gamma; `nf = 2` planar: u, v). Every element touches a contiguous range of dofs, so each
//! column of the (free x free) matrix holds a contiguous range of rows: the CSC pattern is
//! built once and the position of an entry is `col_ptr[c] + row - first_row[c]`.

use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};

use crate::banded::BandedLu;
use crate::basis::{gauss_legendre, BasisKind, LocalBasis, Space};
use crate::block_tridiagonal::{Block, BlockColumn, BlockLoader, BlockTridiagonalLu, SplitLoader};
use crate::element_data::{admissible, ElementData};
#[doc(no_inline)]
pub use crate::element_data::{rod_chart_regular, InertiaCoeffs, ROD_CHART_LIMIT};
use crate::element_loop::{
    fixed_assembly, fixed_inertia, BasisTables, FixedAssembly, FixedInertiaAssembly,
};
use crate::error::{invalid, Error, Result};
use crate::kernel::PointKernel;
use crate::mesh::Mesh;
use crate::problem::{Field, MomentKind, Problem};
use enbeam_numerics::double_double::{add_at, LowParts};

/// `(field index, derivative order)` of a jet name such as `v2`, `g0` or `u`.
pub fn parse_jet(name: &str) -> Option<(usize, usize)> {
    let mut ch = name.chars();
    let f = match ch.next()? {
        'u' => 0,
        'v' => 1,
        'w' => 2,
        'g' => 3,
        _ => return None,
    };
    let rest: String = ch.collect();
    let d = if rest.is_empty() {
        0
    } else {
        rest.parse().ok()?
    };
    (d <= 2).then_some((f, d))
}

/// The discretised problem: space, dof numbering, constraints, CSC pattern, loads.
///
/// What the element loops read (space, quadrature, dof numbering, CSC pattern, kernel) is
/// its [`ElementData`], which it derefs to: `d.space`, `d.free_of`, `d.point_s(e, iq)`.
pub struct Discretization {
    /// The part the element loops read (crate `enbeam-numerics`).
    data: ElementData,
    /// Fixed dofs and their (full-load) values.
    pub fixed: Vec<(usize, f64)>,
    /// Global external load vector at full load (the configuration-independent loads).
    pub f_ext: Vec<f64>,
    /// Dead moments `(s, M)` at full load that the theory honours as moments about fixed
    /// axes (`rod`, `exact`): configuration-dependent, applied by
    /// [`Discretization::subtract_external`] through the emitted `generated/loads.rs`.
    pub dead_moments: Vec<(f64, [f64; 3])>,
    /// The element loop specialised for the kernel and basis ([`crate::element_loop`]), used
    /// by [`Discretization::assemble`] unless [`force_generic_loop`] is set.
    fixed_loop: Option<FixedAssembly>,
    /// The specialised inertia loop ([`crate::element_loop::fixed_inertia`]).
    fixed_inertia_loop: Option<FixedInertiaAssembly>,
}

impl std::ops::Deref for Discretization {
    type Target = ElementData;
    #[inline]
    fn deref(&self) -> &ElementData {
        &self.data
    }
}

/// How many binary orders [`Discretization::low_part_scale`] puts the low parts' unit below
/// `eps` times the largest linear tangent entry: 60, so a low part (at most a few `eps` of its
/// entry) is at most about 2^61 units, far inside f32's range (2^128), even for entries 2^66
/// times the linear ones.
pub const LOW_PART_HEADROOM: i32 = 60;

thread_local! {
    static FORCE_GENERIC_LOOP: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Makes every [`Discretization::new`] on the calling thread use the generic element loop
/// (`true`) instead of the specialised one of [`crate::element_loop`] (`false`, the default);
/// returns the previous setting. For tests and benchmarks that compare the two loops.
pub fn force_generic_loop(on: bool) -> bool {
    FORCE_GENERIC_LOOP.with(|f| f.replace(on))
}

/// A sparse kernel output: pattern, values, coefficient.
type Group<'a> = (&'a [(u8, u8)], &'a [f64], f64);

/// Per-call workspace of the element loop.
#[derive(Default)]
struct Work {
    lb: LocalBasis,
    c: Vec<f64>,
    cv: Vec<f64>,
    ca: Vec<f64>,
    r: Vec<f64>,
    k: Vec<f64>,
    q: Vec<f64>,
    n: Vec<f64>,
    t: Vec<f64>,
    qd: Vec<f64>,
    qv: Vec<f64>,
    qa: Vec<f64>,
    fi: Vec<f64>,
    m: Vec<f64>,
    gy: Vec<f64>,
    st: Vec<f64>,
}

impl Discretization {
    /// Discretises a problem with the given kernel (its `fields` decide `nf`).
    pub fn new(p: &Problem, kernel: &'static dyn PointKernel) -> Result<Discretization> {
        let info = kernel.info();
        let nf = if info.fields == "3d" { 4 } else { 2 };
        let mesh = Mesh::graded(p.length, p.elements, p.grading)?;
        let space = Space::new(p.basis, &mesh);
        let nb = space.n_basis();
        let ndof = nb * nf;
        let nq = p.quadrature.unwrap_or(match p.basis {
            BasisKind::Hermite => 4,
            BasisKind::BSpline { degree } => degree + 1,
        });
        let quad = gauss_legendre(nq);
        let jets = info
            .jets
            .iter()
            .map(|j| {
                parse_jet(j)
                    .filter(|(f, _)| *f < nf)
                    .ok_or_else(|| invalid(format!("kernel {}: unknown jet `{j}`", info.name)))
            })
            .collect::<Result<Vec<_>>>()?;
        let ijets = info
            .inertia_jets
            .iter()
            .map(|j| {
                parse_jet(j)
                    .filter(|(f, d)| *f < nf && *d <= 1)
                    .ok_or_else(|| {
                        invalid(format!("kernel {}: unknown inertia jet `{j}`", info.name))
                    })
            })
            .collect::<Result<Vec<_>>>()?;
        // Constraints -> fixed dofs.
        let mut fixed_map: std::collections::BTreeMap<usize, f64> = Default::default();
        for end in [false, true] {
            let at = if end {
                crate::problem::End::End
            } else {
                crate::problem::End::Start
            };
            for f in 0..nf {
                let mut val = None;
                let mut slope = None;
                for c in p
                    .constraints
                    .iter()
                    .filter(|c| c.at == at && c.field as usize == f)
                {
                    if c.slope {
                        slope = Some(c.value);
                    } else {
                        val = Some(c.value);
                    }
                }
                let fx = space
                    .end_fix(end, val, slope)
                    .map_err(|m| invalid(format!("`bc` on {}: {m}", Field::ALL[f].name())))?;
                for (b, v) in fx {
                    fixed_map.insert(b * nf + f, v);
                }
            }
        }
        let fixed: Vec<(usize, f64)> = fixed_map.into_iter().collect();
        let mut free_of = vec![0usize; ndof];
        for &(d, _) in &fixed {
            free_of[d] = usize::MAX;
        }
        let mut global_of = vec![];
        for (d, slot) in free_of.iter_mut().enumerate() {
            if *slot != usize::MAX {
                *slot = global_of.len();
                global_of.push(d);
            }
        }
        // free_before[g] = number of free dofs < g
        let mut free_before = vec![0usize; ndof + 1];
        for g in 0..ndof {
            free_before[g + 1] = free_before[g] + usize::from(free_of[g] != usize::MAX);
        }
        let nl = space.local();
        let mut lo = vec![usize::MAX; ndof];
        let mut hi = vec![0usize; ndof];
        for e in 0..space.n_elements() {
            let a = space.first(e) * nf;
            let b = a + nl * nf;
            for g in a..b {
                lo[g] = lo[g].min(a);
                hi[g] = hi[g].max(b);
            }
        }
        let nfree = global_of.len();
        let mut col_ptr = Vec::with_capacity(nfree + 1);
        let mut first_row = Vec::with_capacity(nfree);
        col_ptr.push(0usize);
        let mut row_idx = Vec::with_capacity(
            global_of
                .iter()
                .map(|&g| free_before[hi[g]] - free_before[lo[g]])
                .sum(),
        );
        for &g in &global_of {
            let (r0, r1) = (free_before[lo[g]], free_before[hi[g]]);
            first_row.push(r0);
            row_idx.extend(r0..r1);
            col_ptr.push(row_idx.len());
        }
        if nfree == 0 {
            return Err(invalid(
                "`bc`: every degree of freedom is fixed, nothing to solve",
            ));
        }
        let mut d = Discretization {
            data: ElementData {
                space,
                nf,
                ndof,
                free_of,
                global_of,
                quad,
                col_ptr,
                row_idx,
                first_row,
                consts: p.section.constants(),
                kernel,
                jets,
                ijets,
                rotary: p.rotary_inertia,
                rod_chart: info.theory == "rod",
                tables: BasisTables::default(),
            },
            fixed,
            f_ext: vec![],
            dead_moments: vec![],
            fixed_loop: None,
            fixed_inertia_loop: None,
        };
        if !FORCE_GENERIC_LOOP.with(|f| f.get()) {
            d.fixed_loop = fixed_assembly(&d.data);
            if d.fixed_loop.is_some() {
                d.data.tables = BasisTables::new(&d.space, &d.quad);
                d.fixed_inertia_loop = fixed_inertia(&d.data);
            }
        }
        if !p.theory.zero_orientation() {
            d.dead_moments = p
                .point_loads
                .iter()
                .filter(|l| l.moment_kind == MomentKind::Dead && l.moment != [0.0; 3])
                .map(|l| (l.s, l.moment))
                .collect();
        }
        d.f_ext = d.external_loads(p);
        Ok(d)
    }

    /// Whether [`Discretization::assemble`] runs the specialised element loop of
    /// [`crate::element_loop`] (else the generic one).
    pub fn uses_fixed_loop(&self) -> bool {
        self.fixed_loop.is_some()
    }

    /// Whether [`Discretization::assemble_inertia`] runs the specialised inertia loop.
    pub fn uses_fixed_inertia_loop(&self) -> bool {
        self.fixed_inertia_loop.is_some()
    }

    /// Number of free dofs.
    pub fn nfree(&self) -> usize {
        self.global_of.len()
    }

    /// Number of structural non-zeros of the free tangent.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// A global state with the fixed dofs set to `lambda` times their values, free from `free`.
    pub fn expand(&self, free: &[f64], lambda: f64, q: &mut [f64]) {
        for (i, &g) in self.global_of.iter().enumerate() {
            q[g] = free[i];
        }
        for &(g, v) in &self.fixed {
            q[g] = lambda * v;
        }
    }

    /// The free part of a global vector.
    pub fn restrict(&self, q: &[f64], out: &mut [f64]) {
        for (i, &g) in self.global_of.iter().enumerate() {
            out[i] = q[g];
        }
    }

    fn quad_points(&self, e: usize) -> impl Iterator<Item = (f64, f64)> + '_ {
        let (a, b) = (self.space.nodes[e], self.space.nodes[e + 1]);
        let h = b - a;
        self.quad
            .0
            .iter()
            .zip(&self.quad.1)
            .map(move |(x, w)| (a + 0.5 * h * (x + 1.0), 0.5 * h * w))
    }

    /// Field values and derivatives `[field][order]` at `s` from global coefficients `q`.
    pub fn fields_at(&self, q: &[f64], s: f64) -> [[f64; 3]; 4] {
        self.fields_at_with(q, s, &mut LocalBasis::default())
    }

    /// [`Discretization::fields_at`] with the caller's basis buffer (no allocation once it
    /// has its size; for loops over many points).
    pub fn fields_at_with(&self, q: &[f64], s: f64, lb: &mut LocalBasis) -> [[f64; 3]; 4] {
        let e = self.space.element_of(s);
        self.space.eval(e, s, lb);
        let first = self.space.first(e);
        let mut out = [[0.0; 3]; 4];
        for (f, o) in out.iter_mut().enumerate().take(self.nf) {
            for (d, x) in o.iter_mut().enumerate() {
                *x = (0..self.space.local())
                    .map(|a| q[(first + a) * self.nf + f] * lb.d(d)[a])
                    .sum();
            }
        }
        out
    }

    /// Stress jets at `s` (in the kernel's order).
    pub fn jets_at(&self, q: &[f64], s: f64) -> Vec<f64> {
        let f = self.fields_at(q, s);
        self.jets.iter().map(|&(fi, d)| f[fi][d]).collect()
    }

    /// Internal residual `r = int B^T N ds` (global, including fixed rows: reactions) and,
    /// if `vals` is given, the tangent `int B^T D B ds` scaled by `kscale`, added into `vals`.
    pub fn assemble(
        &self,
        q: &[f64],
        r: &mut [f64],
        vals: Option<&mut [f64]>,
        kscale: f64,
    ) -> Result<()> {
        self.assemble_compensated(q, r, vals, None, kscale)
    }

    /// [`Discretization::assemble`], and with `lo` the tangent's scatter compensated: each
    /// element matrix is added into `vals` by TwoSums, their rounding errors into `lo` (both
    /// on the free pattern; [`LowParts`], f32 multiples of a power of two such as
    /// [`Discretization::low_part_scale`]). `vals` gets the same bits as without `lo`, and
    /// `vals + lo` holds the sum of the f64 element matrices to about `eps^2 / 10^7`. That sum is what a fine mesh
    /// needs beyond f64: a global entry at a node is the sum of its neighbours' contributions
    /// of size `EI/h^3`, the smooth errors meet forces of size `EI/L^3`, and one ulp of the
    /// rounded sum is a perturbation `|K^-1 dK|` of about 2e-2 at 10^4 Hermite elements, which
    /// Newton's iteration from a deformed state then converges at, linearly; the element
    /// matrices' own rounding does not matter (measured: docs/BENCHMARKS.md, "Session 11").
    /// A `lo` of another length than `vals`, or whose scale is not a positive finite power
    /// of two, is an error naming what was wrong.
    pub fn assemble_compensated(
        &self,
        q: &[f64],
        r: &mut [f64],
        vals: Option<&mut [f64]>,
        lo: Option<LowParts<'_>>,
        kscale: f64,
    ) -> Result<()> {
        if let (Some(v), Some(l)) = (vals.as_deref(), lo.as_ref()) {
            if v.len() != l.values.len() {
                return Err(invalid(format!(
                    "compensated tangent: {} values and {} low parts (the pattern has {})",
                    v.len(),
                    l.values.len(),
                    self.nnz()
                )));
            }
            // A positive normal power of two: no mantissa bits.
            let power_of_two =
                l.scale.is_normal() && l.scale > 0.0 && l.scale.to_bits() & ((1u64 << 52) - 1) == 0;
            if !power_of_two {
                return Err(invalid(format!(
                    "compensated tangent: the low parts' scale {:e} is not a positive power of two",
                    l.scale
                )));
            }
        }
        if let Some(f) = self.fixed_loop {
            return f(&self.data, q, r, vals, lo, kscale);
        }
        let mut lo = lo;
        r.iter_mut().for_each(|x| *x = 0.0);
        let info = self.kernel.info();
        let nf = self.nf;
        let nl = self.space.local();
        let nd = nl * nf;
        let want_k = vals.is_some();
        let mut vals = vals;
        let mut w = Work {
            c: vec![0.0; nd],
            r: vec![0.0; nd],
            k: vec![0.0; nd * nd],
            q: vec![0.0; self.jets.len()],
            n: vec![0.0; self.jets.len()],
            t: vec![0.0; info.tangent_pattern.len()],
            ..Default::default()
        };
        let slopes = self.slope_jets();
        for e in 0..self.space.n_elements() {
            let first = self.space.first(e) * nf;
            w.c.copy_from_slice(&q[first..first + nd]);
            w.r.iter_mut().for_each(|x| *x = 0.0);
            if want_k {
                w.k.iter_mut().for_each(|x| *x = 0.0);
            }
            for (s, wt) in self.quad_points(e) {
                self.point_jets(e, s, slopes, &mut w)?;
                if want_k {
                    self.kernel
                        .stress_tangent(&w.q, &self.consts, &mut w.n, &mut w.t);
                } else {
                    self.kernel.stress(&w.q, &self.consts, &mut w.n);
                }
                if w.n.iter().any(|x| !x.is_finite())
                    || (want_k && w.t.iter().any(|x| !x.is_finite()))
                {
                    return Err(Error::Inadmissible {
                        s,
                        what: "non-finite stress".into(),
                    });
                }
                for (j, &(f, d)) in self.jets.iter().enumerate() {
                    let nj = wt * w.n[j];
                    if nj != 0.0 {
                        let b = w.lb.d(d);
                        for a in 0..nl {
                            w.r[a * nf + f] += nj * b[a];
                        }
                    }
                }
                if want_k {
                    for (i, &(j, k)) in info.tangent_pattern.iter().enumerate() {
                        let tv = wt * w.t[i] * kscale;
                        if tv == 0.0 {
                            continue;
                        }
                        let (fj, dj) = self.jets[j as usize];
                        let (fk, dk) = self.jets[k as usize];
                        let bj = w.lb.d(dj);
                        let bk = w.lb.d(dk);
                        for a in 0..nl {
                            let ta = tv * bj[a];
                            let row = &mut w.k[(a * nf + fj) * nd..(a * nf + fj + 1) * nd];
                            for b in 0..nl {
                                row[b * nf + fk] += ta * bk[b];
                            }
                        }
                    }
                }
            }
            for (i, x) in w.r.iter().enumerate() {
                r[first + i] += x;
            }
            if let Some(v) = vals.as_deref_mut() {
                self.scatter(first, nd, &w.k, v, lo.as_mut());
            }
        }
        Ok(())
    }

    /// The positions of the jets `u'`, `v'`, `w'` (for the rod's chart check of each point).
    fn slope_jets(&self) -> [Option<usize>; 3] {
        [0, 1, 2].map(|f| self.jets.iter().position(|&j| j == (f, 1)))
    }

    /// Evaluates the local basis of element `e` at `s` into `w.lb` and the jets of the
    /// element's dofs `w.c` there into `w.q`; checks the point against the rod's chart
    /// ([`admissible`]) where the kernel has `u'` (`slopes`: [`Self::slope_jets`]).
    fn point_jets(&self, e: usize, s: f64, slopes: [Option<usize>; 3], w: &mut Work) -> Result<()> {
        let (nf, nl) = (self.nf, self.space.local());
        self.space.eval(e, s, &mut w.lb);
        for (qj, &(f, d)) in w.q.iter_mut().zip(&self.jets) {
            let b = w.lb.d(d);
            *qj = (0..nl).map(|a| w.c[a * nf + f] * b[a]).sum();
        }
        if let [Some(i), v1, w1] = slopes {
            let at = |j: Option<usize>| j.map_or(0.0, |j| w.q[j]);
            admissible(self.rod_chart, s, 1.0 + w.q[i], at(v1), at(w1))?;
        }
        Ok(())
    }

    /// Adds the element matrix `k` (`nd x nd`, row-major) at the element's first global dof
    /// `first` into the free pattern's values `vals`; with `lo`, compensated
    /// ([`Discretization::assemble_compensated`]).
    fn scatter(
        &self,
        first: usize,
        nd: usize,
        k: &[f64],
        vals: &mut [f64],
        lo: Option<&mut LowParts<'_>>,
    ) {
        let mut lo = lo;
        // Free indices of the element's dofs (looked up once, not per entry).
        let mut fr = [usize::MAX; 64];
        let mut fr_vec;
        let fr: &mut [usize] = if nd <= 64 {
            &mut fr[..nd]
        } else {
            fr_vec = vec![usize::MAX; nd];
            &mut fr_vec
        };
        for (i, x) in fr.iter_mut().enumerate() {
            *x = self.free_of[first + i];
        }
        for j in 0..nd {
            let c = fr[j];
            if c == usize::MAX {
                continue;
            }
            let base = self.col_ptr[c] - self.first_row[c];
            for i in 0..nd {
                let r = fr[i];
                let x = k[i * nd + j];
                if r == usize::MAX || x == 0.0 {
                    continue;
                }
                add_at(vals, lo.as_deref_mut(), base + r, x);
            }
        }
    }

    /// Adds the inertia residual `int B^T F(qd, qv, qa) ds` to `r` and, if `vals` is given,
    /// `cm M + cg G + ck K_inertia` to `vals`. With rotary inertia switched off, the kernel
    /// is called with `Iy = Iz = 0` and the linear torsional inertia `rho (Iy + Iz) gamma_tt`
    /// is added here, so torsion keeps its polar inertia.
    pub fn assemble_inertia(
        &self,
        qd: &[f64],
        qv: &[f64],
        qa: &[f64],
        r: &mut [f64],
        vals: Option<&mut [f64]>,
        co: InertiaCoeffs,
    ) -> Result<()> {
        let info = self.kernel.info();
        if !info.dynamic {
            return Err(invalid(format!("kernel {} has no inertia", info.name)));
        }
        if let Some(f) = self.fixed_inertia_loop {
            return f(&self.data, qd, qv, qa, r, vals, co);
        }
        let nf = self.nf;
        let nl = self.space.local();
        let nd = nl * nf;
        let nij = self.ijets.len();
        let want_k = vals.is_some();
        let mut vals = vals;
        let (consts, polar) = self.inertia_constants();
        let mut w = Work {
            c: vec![0.0; nd],
            cv: vec![0.0; nd],
            ca: vec![0.0; nd],
            r: vec![0.0; nd],
            k: vec![0.0; nd * nd],
            qd: vec![0.0; nij],
            qv: vec![0.0; nij],
            qa: vec![0.0; nij],
            fi: vec![0.0; nij],
            m: vec![0.0; info.mass_pattern.len()],
            gy: vec![0.0; info.gyro_pattern.len()],
            st: vec![0.0; info.inertia_stiffness_pattern.len()],
            ..Default::default()
        };
        let u1_jet = self.ijets.iter().position(|&j| j == (0, 1));
        let v1_jet = self.ijets.iter().position(|&j| j == (1, 1));
        let w1_jet = self.ijets.iter().position(|&j| j == (2, 1));
        for e in 0..self.space.n_elements() {
            let first = self.space.first(e) * nf;
            w.c.copy_from_slice(&qd[first..first + nd]);
            w.cv.copy_from_slice(&qv[first..first + nd]);
            w.ca.copy_from_slice(&qa[first..first + nd]);
            w.r.iter_mut().for_each(|x| *x = 0.0);
            if want_k {
                w.k.iter_mut().for_each(|x| *x = 0.0);
            }
            for (s, wt) in self.quad_points(e) {
                self.space.eval(e, s, &mut w.lb);
                for (j, &(f, d)) in self.ijets.iter().enumerate() {
                    let b = w.lb.d(d);
                    let (mut x, mut y, mut z) = (0.0, 0.0, 0.0);
                    for a in 0..nl {
                        x += w.c[a * nf + f] * b[a];
                        y += w.cv[a * nf + f] * b[a];
                        z += w.ca[a * nf + f] * b[a];
                    }
                    w.qd[j] = x;
                    w.qv[j] = y;
                    w.qa[j] = z;
                }
                if let Some(i) = u1_jet {
                    let at = |j: Option<usize>| j.map_or(0.0, |j| w.qd[j]);
                    admissible(self.rod_chart, s, 1.0 + w.qd[i], at(v1_jet), at(w1_jet))?;
                }
                w.fi.iter_mut().for_each(|x| *x = 0.0);
                w.m.iter_mut().for_each(|x| *x = 0.0);
                w.gy.iter_mut().for_each(|x| *x = 0.0);
                w.st.iter_mut().for_each(|x| *x = 0.0);
                self.kernel.inertia(
                    &w.qd, &w.qv, &w.qa, &consts, &mut w.fi, &mut w.m, &mut w.gy, &mut w.st,
                );
                if w.fi
                    .iter()
                    .chain(&w.m)
                    .chain(&w.gy)
                    .chain(&w.st)
                    .any(|x| !x.is_finite())
                {
                    return Err(Error::Inadmissible {
                        s,
                        what: "non-finite inertia".into(),
                    });
                }
                for (j, &(f, d)) in self.ijets.iter().enumerate() {
                    let fj = wt * w.fi[j];
                    let b = w.lb.d(d);
                    for a in 0..nl {
                        w.r[a * nf + f] += fj * b[a];
                    }
                }
                let torsion_extra = !self.rotary && nf == 4;
                if torsion_extra {
                    let b = w.lb.d(0);
                    let ga: f64 = (0..nl).map(|a| w.ca[a * nf + 3] * b[a]).sum();
                    for a in 0..nl {
                        w.r[a * nf + 3] += wt * polar * ga * b[a];
                    }
                }
                if want_k {
                    let groups: [Group; 3] = [
                        (info.mass_pattern, &w.m, co.cm),
                        (info.gyro_pattern, &w.gy, co.cg),
                        (info.inertia_stiffness_pattern, &w.st, co.ck),
                    ];
                    for (pat, v, coef) in groups {
                        if coef == 0.0 {
                            continue;
                        }
                        for (i, &(j, k)) in pat.iter().enumerate() {
                            let tv = wt * v[i] * coef;
                            if tv == 0.0 {
                                continue;
                            }
                            let (fj, dj) = self.ijets[j as usize];
                            let (fk, dk) = self.ijets[k as usize];
                            let bj = w.lb.d(dj);
                            let bk = w.lb.d(dk);
                            for a in 0..nl {
                                for b in 0..nl {
                                    w.k[(a * nf + fj) * nd + b * nf + fk] += tv * bj[a] * bk[b];
                                }
                            }
                        }
                    }
                    if torsion_extra && co.cm != 0.0 {
                        let b = w.lb.d(0);
                        for a in 0..nl {
                            for c in 0..nl {
                                w.k[(a * nf + 3) * nd + c * nf + 3] +=
                                    wt * polar * co.cm * b[a] * b[c];
                            }
                        }
                    }
                }
            }
            for (i, x) in w.r.iter().enumerate() {
                r[first + i] += x;
            }
            if let Some(v) = vals.as_deref_mut() {
                self.scatter(first, nd, &w.k, v, None);
            }
        }
        Ok(())
    }

    /// The scale of the compensated tangent's low parts ([`LowParts`],
    /// [`Discretization::assemble_compensated`]): a power of two [`LOW_PART_HEADROOM`]
    /// binary orders below `eps` times the largest entry of the linear tangent (bending
    /// `E I / h_min^3`, axial `E A / h_min`, torsion `G (Iy + Iz) / h_min`). A low part is a
    /// few rounding errors of its entry, at most about `eps` times it, so in these units it
    /// stays below 2^61 (f32 overflows at 2^128) unless an entry exceeds the linear ones by
    /// 2^66, and low parts of entries down to 2^-200 of the largest stay normal f32 numbers.
    pub fn low_part_scale(&self) -> f64 {
        let h = self
            .space
            .nodes
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        let c = &self.consts;
        let i = c.iy.max(c.iz);
        // The largest entries of the linear part of the tangent: bending `E I / h^3`, axial
        // `E A / h`, torsion `G (Iy + Iz) / h`.
        let u = (c.e * i / h.powi(3))
            .max(c.e * c.a / h)
            .max(c.g * (c.iy + c.iz) / h);
        let k = if u.is_finite() && u > 0.0 {
            (f64::EPSILON * u).log2().floor() as i32 - LOW_PART_HEADROOM
        } else {
            0
        };
        2f64.powi(k.clamp(-1000, 1000))
    }

    /// Absolute round-off floor of the residual norm set by the stretch of the `rod` and
    /// `exact` kernels: they evaluate `e = sqrt(p^2 + v'^2 + w'^2) - 1` from `p = 1 + u'`,
    /// which loses `eps` absolutely (cancellation), so every axial force `E A e` carries
    /// noise `~ eps E A` and the residual norm `~ eps E A sqrt(elements)` (measured 0.3 eps E A
    /// at 32 elements; the bound below is 4 x that growth). It matters where `E A` is
    /// large against the load (slender rods: `A L^2 / I = 1e8` puts it at 1e-3 of a tip load
    /// `E I / L^2`); Newton accepts a state there once its increment is negligible.
    /// Zero for the other theories (their `e = u'` is an input, not a difference).
    pub fn axial_roundoff(&self) -> f64 {
        let info = self.kernel.info();
        if matches!(info.theory, "rod" | "exact") {
            4.0 * f64::EPSILON
                * self.consts.e
                * self.consts.a
                * (self.space.n_elements() as f64).sqrt()
        } else {
            0.0
        }
    }

    /// Subtracts the external loads at load factor `lambda` from the global residual `r`:
    /// `lambda F_ext` and the dead moments' generalized forces `Q(q, lambda M)` at the state
    /// `q` (emitted kernels `generated/loads.rs`). With `vals`, adds the load stiffness
    /// `-kscale dQ/dq` (unsymmetric) to the free tangent. Returns `|lambda F_ext + Q|_2`, the
    /// external scale of the relative residual.
    pub fn subtract_external(
        &self,
        q: &[f64],
        lambda: f64,
        r: &mut [f64],
        vals: Option<&mut [f64]>,
        kscale: f64,
    ) -> Result<f64> {
        let mut s2 = 0.0;
        for (ri, f) in r.iter_mut().zip(&self.f_ext) {
            let fl = lambda * f;
            s2 += fl * fl;
            *ri -= fl;
        }
        if self.dead_moments.is_empty() || lambda == 0.0 {
            return Ok(s2.sqrt());
        }
        let nf = self.nf;
        let nl = self.space.local();
        let nd = nl * nf;
        let mut vals = vals;
        let mut lb = LocalBasis::default();
        // The rotation jets of the load kernels: u1, v1 (planar), w1, g0 (3d).
        let rot: &[(usize, usize)] = if nf == 4 {
            &[(0, 1), (1, 1), (2, 1), (3, 0)]
        } else {
            &[(0, 1), (1, 1)]
        };
        for &(s, m0) in &self.dead_moments {
            let e = self.space.element_of(s);
            self.space.eval(e, s, &mut lb);
            let first = self.space.first(e) * nf;
            let fields = self.fields_at(q, s);
            let qj: Vec<f64> = rot.iter().map(|&(f, d)| fields[f][d]).collect();
            let w1 = if nf == 4 { qj[2] } else { 0.0 };
            admissible(self.rod_chart, s, 1.0 + qj[0], qj[1], w1)?;
            let m = [lambda * m0[0], lambda * m0[1], lambda * m0[2]];
            let (fq, kq, pattern): (Vec<f64>, Vec<f64>, &[(u8, u8)]) = if nf == 4 {
                let (mut f, mut k) = ([0.0; 4], [0.0; 16]);
                let qa = [qj[0], qj[1], qj[2], qj[3]];
                crate::generated::loads::dead_moment_3d(&qa, &m, &mut f, &mut k);
                (
                    f.to_vec(),
                    k.to_vec(),
                    &crate::generated::loads::DEAD_MOMENT_3D_PATTERN,
                )
            } else {
                let (mut f, mut k) = ([0.0; 2], [0.0; 4]);
                crate::generated::loads::dead_moment_planar(&[qj[0], qj[1]], &m, &mut f, &mut k);
                (
                    f.to_vec(),
                    k.to_vec(),
                    &crate::generated::loads::DEAD_MOMENT_PLANAR_PATTERN,
                )
            };
            if fq.iter().chain(&kq).any(|x| !x.is_finite()) {
                return Err(Error::Inadmissible {
                    s,
                    what: "non-finite dead-moment load".into(),
                });
            }
            for (j, &(f, d)) in rot.iter().enumerate() {
                for a in 0..nl {
                    let g = first + a * nf + f;
                    let old = lambda * self.f_ext[g];
                    let add = fq[j] * lb.d(d)[a];
                    s2 += (old + add).powi(2) - old * old;
                    r[g] -= add;
                }
            }
            if let Some(v) = vals.as_deref_mut() {
                let mut kl = vec![0.0; nd * nd];
                for (i, &(j, k)) in pattern.iter().enumerate() {
                    let (fj, dj) = rot[j as usize];
                    let (fk, dk) = rot[k as usize];
                    for a in 0..nl {
                        for b in 0..nl {
                            kl[(a * nf + fj) * nd + b * nf + fk] -=
                                kscale * kq[i] * lb.d(dj)[a] * lb.d(dk)[b];
                        }
                    }
                }
                self.scatter(first, nd, &kl, v, None);
            }
        }
        Ok(s2.max(0.0).sqrt())
    }

    /// The external load vector at full load (dead loads: point loads, uniform distributed
    /// loads, gravity `-rho A g` along z, and the load function).
    fn external_loads(&self, p: &Problem) -> Vec<f64> {
        let nf = self.nf;
        let nl = self.space.local();
        let mut f = vec![0.0; self.ndof];
        let mut lb = LocalBasis::default();
        let dist = [
            p.distributed[0],
            p.distributed[1],
            p.distributed[2] - p.section.rho * p.section.a * p.gravity,
            p.distributed_torque,
        ];
        let nq = self.quad.0.len() + 3;
        let (xs, ws) = gauss_legendre(nq);
        // Without a distributed load (the loop adds only non-zero loads) the integration
        // would leave `f` zero: skipped.
        let distributed = p.load_fn.is_some() || dist.iter().take(nf).any(|&l| l != 0.0);
        let loaded_elements = if distributed {
            self.space.n_elements()
        } else {
            0
        };
        for e in 0..loaded_elements {
            let (a, b) = (self.space.nodes[e], self.space.nodes[e + 1]);
            let first = self.space.first(e);
            for (x, wq) in xs.iter().zip(&ws) {
                let s = a + 0.5 * (b - a) * (x + 1.0);
                let wt = 0.5 * (b - a) * wq;
                let mut load = dist;
                if let Some(lf) = &p.load_fn {
                    let extra = lf(s);
                    for i in 0..4 {
                        load[i] += extra[i];
                    }
                }
                self.space.eval(e, s, &mut lb);
                for (fi, l) in load.iter().enumerate().take(nf) {
                    if *l != 0.0 {
                        for k in 0..nl {
                            f[(first + k) * nf + fi] += wt * l * lb.d0[k];
                        }
                    }
                }
            }
        }
        let honours_dead = !p.theory.zero_orientation();
        for pl in &p.point_loads {
            let e = self.space.element_of(pl.s);
            self.space.eval(e, pl.s, &mut lb);
            let first = self.space.first(e);
            for k in 0..nl {
                let base = (first + k) * nf;
                f[base] += pl.force[0] * lb.d0[k];
                // The paper's moment work `Mx dgamma - My dw' + Mz dv'`; dead moments of the
                // theories that honour them are configuration-dependent (`dead_moments`).
                let m = if honours_dead && pl.moment_kind == MomentKind::Dead {
                    [0.0; 3]
                } else {
                    pl.moment
                };
                f[base + 1] += pl.force[1] * lb.d0[k] + m[2] * lb.d1[k];
                if nf == 4 {
                    f[base + 2] += pl.force[2] * lb.d0[k] - m[1] * lb.d1[k];
                    f[base + 3] += m[0] * lb.d0[k];
                }
            }
        }
        f
    }
}

/// The banded LU is used when its storage `n (2 kl + ku + 1)` is at most this many times the
/// pattern's non-zeros (the 1D meshes: 1.6 to 2 times); otherwise faer's sparse LU.
pub const BAND_STORAGE_RATIO: usize = 4;

thread_local! {
    static FORCE_SPARSE_LU: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    static FORCE_BANDED_LU: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Makes every [`SparseSystem::new`] on the calling thread use faer's sparse LU (`true`) or
/// choose by bandwidth (`false`, the default); returns the previous setting. For tests and
/// benchmarks that compare the two paths through the whole solver (`Problem::solve` builds
/// its systems on the calling thread).
pub fn force_sparse_lu(on: bool) -> bool {
    FORCE_SPARSE_LU.with(|f| f.replace(on))
}

/// Makes every [`SparseSystem::new`] on the calling thread use the plain banded LU (`true`)
/// where it would use the block-tridiagonal LU (`false`, the default); returns the previous
/// setting. [`force_sparse_lu`] takes precedence. For tests and benchmarks that compare the
/// two paths.
pub fn force_banded_lu(on: bool) -> bool {
    FORCE_BANDED_LU.with(|f| f.replace(on))
}

/// The block-tridiagonal LU of one block size.
enum BlockLu {
    /// Planar Hermite (`nf = 2`).
    B4(BlockTridiagonalLu<4>),
    /// 3D Hermite (`nf = 4`).
    B8(BlockTridiagonalLu<8>),
}

/// The block-tridiagonal path of [`SparseSystem`]: the LU in the padded numbering (block
/// row `i` = global dofs `i B .. (i + 1) B`, fixed dofs identity rows and columns).
struct BlockPath {
    lu: BlockLu,
    /// Global (= padded) index of each free index.
    global_of: Vec<usize>,
    /// First free index of each block row (`nb + 3` entries, the last three `nfree`): the free
    /// indices of block row `i` are `free_start[i]..free_start[i + 1]`.
    free_start: Vec<usize>,
    /// Positions of the fixed dofs' diagonal entries (set to 1 on a reset).
    fixed_diag: Vec<usize>,
    /// Positions of free x free entries of the block pattern outside the CSC pattern (zeroed
    /// at every load; none for Hermite meshes).
    uncovered: Vec<usize>,
    /// Per block column `bj`: all its columns are free, and each holds exactly the rows of
    /// block rows `bj - 1 ..= bj + 1` (those within the matrix), all free, in order (the
    /// interior of a Hermite mesh); the loader copies such columns segment by segment.
    regular: Vec<bool>,
    /// Whether `D` of each block column has been read in the current factorisation.
    d_done: Vec<bool>,
    /// Right-hand side / solution in the padded numbering.
    padded: Vec<f64>,
    /// `D` in the padded numbering (1 at the fixed dofs).
    pdiag: Vec<f64>,
    /// The storage must be reset (zero, identity at the fixed dofs) before the next load: a
    /// failed factorisation leaves values at positions that loads do not overwrite.
    reset: bool,
}

impl BlockPath {
    /// The block path for `d`, or `None` if `d` is not Hermite with `nf` 2 or 4 or its free
    /// pattern leaves the block-tridiagonal pattern of blocks `2 nf`.
    fn new(d: &Discretization) -> Option<BlockPath> {
        if d.space.kind != BasisKind::Hermite || !(d.nf == 2 || d.nf == 4) {
            return None;
        }
        let b = 2 * d.nf;
        if d.ndof % b != 0 || d.global_of.iter().any(|&g| g >= d.ndof) {
            return None;
        }
        let nb = d.ndof / b;
        let lu = if b == 4 {
            BlockLu::B4(BlockTridiagonalLu::new(nb))
        } else {
            BlockLu::B8(BlockTridiagonalLu::new(nb))
        };
        let n = d.nfree();
        let free = |g: usize| d.free_of[g] != usize::MAX;
        // free_start[i] = number of free dofs of global index < i b: the free dofs of block
        // rows i..j are the free indices free_start[i]..free_start[j] (global_of ascends).
        let mut free_start = vec![0usize; nb + 3];
        for (i, f) in free_start.iter_mut().enumerate() {
            *f = d.global_of.partition_point(|&g| g < i * b);
        }
        // Column c (global g, block column bc) may hold rows of block rows bc - 1..=bc + 1
        // only, i.e. the free rows lo..hi; the pattern's rows of c are contiguous (r0..r1), so
        // the check is O(1) a column, and the free rows of that band outside the pattern (none
        // on a Hermite mesh, where the two nodes of an element couple fully) are listed to be
        // zeroed at every load.
        let mut uncovered = vec![];
        for c in 0..n {
            let g = d.global_of[c];
            let bc = g / b;
            let (lo, hi) = (
                free_start[bc.saturating_sub(1)],
                free_start[(bc + 2).min(nb)],
            );
            let r0 = d.first_row[c];
            let r1 = r0 + (d.col_ptr[c + 1] - d.col_ptr[c]);
            if r0 < lo || r1 > hi {
                return None;
            }
            for r in (lo..r0).chain(r1..hi) {
                uncovered.push(lu.index(d.global_of[r], g)?);
            }
        }
        let full = |k: usize| free_start[k + 1] - free_start[k] == b;
        let regular = (0..nb)
            .map(|bj| {
                let (lo, hi) = (bj.saturating_sub(1), (bj + 1).min(nb - 1));
                (lo..=hi).all(full)
                    && (free_start[bj]..free_start[bj + 1]).all(|c| {
                        d.first_row[c] == free_start[lo]
                            && d.col_ptr[c + 1] - d.col_ptr[c] == (hi - lo + 1) * b
                    })
            })
            .collect();
        let fixed_diag = (0..d.ndof)
            .filter(|&g| !free(g))
            .filter_map(|g| lu.index(g, g))
            .collect();
        let mut bp = BlockPath {
            lu,
            global_of: d.global_of.clone(),
            free_start,
            fixed_diag,
            uncovered,
            regular,
            d_done: vec![false; nb],
            padded: vec![0.0; d.ndof],
            pdiag: vec![1.0; d.ndof],
            reset: false,
        };
        // The storage is fresh (zero): only the fixed dofs' diagonal is set.
        bp.set_fixed_diagonal();
        Some(bp)
    }

    /// 1 on the fixed dofs' diagonal.
    fn set_fixed_diagonal(&mut self) {
        let v = self.lu.values_mut();
        for &k in &self.fixed_diag {
            v[k] = 1.0;
        }
    }

    /// Zero everywhere, 1 on the fixed dofs' diagonal.
    fn reset_storage(&mut self) {
        self.lu.values_mut().iter_mut().for_each(|x| *x = 0.0);
        self.set_fixed_diagonal();
        self.reset = false;
    }
}

impl BlockLu {
    fn index(&self, row: usize, col: usize) -> Option<usize> {
        match self {
            BlockLu::B4(lu) => lu.index(row, col),
            BlockLu::B8(lu) => lu.index(row, col),
        }
    }

    fn values_mut(&mut self) -> &mut [f64] {
        match self {
            BlockLu::B4(lu) => lu.values_mut(),
            BlockLu::B8(lu) => lu.values_mut(),
        }
    }

    fn solve(&self, b: &mut [f64]) {
        match self {
            BlockLu::B4(lu) => lu.solve(b),
            BlockLu::B8(lu) => lu.solve(b),
        }
    }

    fn growth(&self) -> f64 {
        match self {
            BlockLu::B4(lu) => lu.growth(),
            BlockLu::B8(lu) => lu.growth(),
        }
    }
}

/// The equilibration factor `|a|^-1/2` of a diagonal entry `a` (1 for a zero or non-finite
/// one).
#[inline(always)]
fn diag_scale(a: f64) -> f64 {
    let a = a.abs();
    if a > 0.0 && a.is_finite() {
        1.0 / a.sqrt()
    } else {
        1.0
    }
}

/// Position in the values of each column's diagonal entry (`usize::MAX` if the pattern lacks
/// it; rows of a column are contiguous from `first_row`).
fn diagonal_positions(col_ptr: &[usize], row_idx: &[usize], first_row: &[usize]) -> Vec<usize> {
    (0..first_row.len())
        .map(|c| {
            let p = col_ptr[c] + c.wrapping_sub(first_row[c]);
            if c >= first_row[c] && p < col_ptr[c + 1] && row_idx[p] == c {
                p
            } else {
                usize::MAX
            }
        })
        .collect()
}

/// The equilibration factor of column `c` from the values and the diagonal positions.
#[inline(always)]
fn column_scale(vals: &[f64], diag_pos: &[usize], c: usize) -> f64 {
    vals.get(diag_pos[c]).map_or(1.0, |&a| diag_scale(a))
}

/// What the block path's loader reads: the CSC pattern and values, the block numbering.
struct LoadContext<'a> {
    col_ptr: &'a [usize],
    first_row: &'a [usize],
    global_of: &'a [usize],
    free_start: &'a [usize],
    /// Position of each column's diagonal entry in `vals` (`usize::MAX` if absent).
    diag_pos: &'a [usize],
    /// Whether each block column is regular ([`BlockPath::regular`]).
    regular: &'a [bool],
    vals: &'a [f64],
}

/// `D` in the padded numbering for the block columns `first..first + done.len()` (a window:
/// the whole matrix, or one front's part, [`SplitLoader`]).
struct DiagWindow<'a> {
    /// First block column of the window.
    first: usize,
    /// `D` of the window's padded dofs (1 at the fixed dofs, which keeps their identity rows).
    d: &'a mut [f64],
    /// Whether `D` of each block column of the window has been read in this factorisation.
    done: &'a mut [bool],
}

impl LoadContext<'_> {
    /// `D` of the columns of block column `bj` into the window (the fixed dofs keep their 1),
    /// from the CSC diagonal entries, as [`column_scale`]: the same factors as the banded path.
    #[inline(always)]
    fn scale_block_column<const B: usize>(&self, bj: usize, w: &mut DiagWindow<'_>) {
        let fs = self.free_start;
        let base = w.first * B;
        for c in fs[bj]..fs[bj + 1] {
            w.d[self.global_of[c] - base] = column_scale(self.vals, self.diag_pos, c);
        }
    }

    /// Loads block column `bj` ([`BlockTridiagonalLu::factor_loading`]: `U_{bj-1}`,
    /// `D_bj`, `L_{bj+1}`, free positions only) into `column`, scaled on the way: `(d_r a)
    /// d_c`, the order of the banded path, so both factor the same `D A D` bit for bit. `D`
    /// of block columns `bj - 1 ..= bj + 1` (the rows and columns involved, all inside the
    /// window `w`) is read from the CSC diagonal entries first, once per factorisation. A
    /// regular block column ([`BlockPath::regular`]) is copied block by block
    /// ([`transpose_scaled`]), with no index arithmetic per value. The factorisation calls
    /// this for the block columns in two streams, ascending from the top and descending from
    /// the bottom, each in the CSC's memory order within a column, so that the hardware
    /// prefetcher streams them.
    #[inline(always)]
    fn load_block_column<const B: usize>(
        &self,
        bj: usize,
        mut column: BlockColumn<'_, B>,
        w: &mut DiagWindow<'_>,
    ) {
        let fs = self.free_start;
        let nb = fs.len() - 3;
        let (lo, hi) = (bj.saturating_sub(1), (bj + 1).min(nb - 1));
        for k in lo..=hi {
            if !w.done[k - w.first] {
                self.scale_block_column::<B>(k, w);
                w.done[k - w.first] = true;
            }
        }
        let base = w.first * B;
        let dc: [f64; B] = std::array::from_fn(|k| w.d[bj * B - base + k]);
        if self.regular[bj] {
            // Block rows lo..=hi, all rows free and in order: the block column's values are a
            // dense column-major ((hi - lo + 1) B) x B matrix, each block a column-major
            // B x B submatrix of it.
            let len = (hi - lo + 1) * B;
            let start = self.col_ptr[fs[bj]];
            let Some(col) = self.vals.get(start..start + len * B) else {
                unreachable!("a regular block column holds (hi - lo + 1) B^2 values")
            };
            for bi in lo..=hi {
                let dr: [f64; B] = std::array::from_fn(|k| w.d[bi * B - base + k]);
                let off = (bi - lo) * B;
                let Some(blk) = column[bi + 1 - bj].as_deref_mut() else {
                    unreachable!("block rows bj - 1 ..= bj + 1 within the matrix have a block")
                };
                let seg = Segments { col, len, off };
                #[cfg(target_arch = "x86_64")]
                if transpose_scaled_avx(seg, &dr, &dc, blk) {
                    continue;
                }
                transpose_scaled(seg, &dr, &dc, blk);
            }
            return;
        }
        for c in fs[bj]..fs[bj + 1] {
            let (p0, p1) = (self.col_ptr[c], self.col_ptr[c + 1]);
            let r0 = self.first_row[c];
            let jc = self.global_of[c] % B;
            let dcj = dc[jc];
            let vals = &self.vals[p0..p1];
            let grows = &self.global_of[r0..r0 + (p1 - p0)];
            for (&v, &gr) in vals.iter().zip(grows) {
                // gr / B is bj - 1, bj or bj + 1 (checked at construction).
                if let Some(blk) = column[gr / B + 1 - bj].as_deref_mut() {
                    blk[gr % B][jc] = w.d[gr - base] * v * dcj;
                }
            }
        }
    }
}

/// One block of a regular block column's CSC values ([`LoadContext::load_block_column`]):
/// column `c` of the block is `col[c len + off..][..B]` (`len` values a column).
#[derive(Clone, Copy)]
struct Segments<'a> {
    col: &'a [f64],
    len: usize,
    off: usize,
}

/// `blk[r][c] = (dr[r] col[c len + off + r]) dc[c]`: the block of `seg`, transposed from the
/// CSC's column-major segments into the row-major block and scaled, `(d_r a) d_c` as the
/// banded path.
#[inline(always)]
fn transpose_scaled<const B: usize>(
    seg: Segments<'_>,
    dr: &[f64; B],
    dc: &[f64; B],
    blk: &mut Block<B>,
) {
    let Segments { col, len, off } = seg;
    for (jc, &dcj) in dc.iter().enumerate() {
        let seg = &col[jc * len + off..jc * len + off + B];
        for (r, row) in blk.iter_mut().enumerate() {
            row[jc] = dr[r] * seg[r] * dcj;
        }
    }
}

/// [`transpose_scaled`] with AVX 4 x 4 transposes, for `B` 4 and 8 where the CPU has AVX2;
/// `false` (nothing written) otherwise. The scalar loop writes each value
/// with a strided store (a column of a row-major block): measured, 36 of the 90 thousand
/// instructions of a 20-element 3D factorisation. Same products in the same order as the
/// scalar loop, so the same bits.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn transpose_scaled_avx<const B: usize>(
    seg: Segments<'_>,
    dr: &[f64; B],
    dc: &[f64; B],
    blk: &mut Block<B>,
) -> bool {
    let Segments { col, len, off } = seg;
    if !(B == 4 || B == 8) || !std::arch::is_x86_feature_detected!("avx2") {
        return false;
    }
    // The last value read is col[(B - 1) len + off + B - 1].
    let Some(last) = (B - 1).checked_mul(len).map(|k| k + off + B) else {
        return false;
    };
    if last > col.len() {
        return false;
    }
    // SAFETY: AVX2 is present (checked above); every read is inside `col` (the last one at
    // `(B - 1) len + off + B - 1 < col.len()`, checked above) and every write inside `blk`
    // (`B` rows of `B` values, `B` a multiple of 4).
    unsafe {
        transpose_scaled_4x4_blocks(
            col.as_ptr(),
            len,
            off,
            dr.as_ptr(),
            dc.as_ptr(),
            blk.as_mut_ptr() as *mut f64,
            B,
        )
    };
    true
}

/// The kernel of [`transpose_scaled_avx`]: the `b x b` block (`b` a multiple of 4) as
/// `(b / 4)^2` transposes of 4 x 4 tiles (unpack, then swap 128-bit halves).
///
/// # Safety
///
/// AVX must be available; `col` must be readable at `c len + off + r` and `out` writable at
/// `r b + c` for `r, c < b`; `dr`, `dc` readable at `0..b`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn transpose_scaled_4x4_blocks(
    col: *const f64,
    len: usize,
    off: usize,
    dr: *const f64,
    dc: *const f64,
    out: *mut f64,
    b: usize,
) {
    use std::arch::x86_64::*;
    for r0 in (0..b).step_by(4) {
        for c0 in (0..b).step_by(4) {
            // a_k = rows r0..r0 + 4 of column c0 + k.
            let a0 = _mm256_loadu_pd(col.add(c0 * len + off + r0));
            let a1 = _mm256_loadu_pd(col.add((c0 + 1) * len + off + r0));
            let a2 = _mm256_loadu_pd(col.add((c0 + 2) * len + off + r0));
            let a3 = _mm256_loadu_pd(col.add((c0 + 3) * len + off + r0));
            let t0 = _mm256_unpacklo_pd(a0, a1);
            let t1 = _mm256_unpackhi_pd(a0, a1);
            let t2 = _mm256_unpacklo_pd(a2, a3);
            let t3 = _mm256_unpackhi_pd(a2, a3);
            // Row r0 + i of the tile: [a0[i], a1[i], a2[i], a3[i]].
            let rows = [
                _mm256_permute2f128_pd::<0x20>(t0, t2),
                _mm256_permute2f128_pd::<0x20>(t1, t3),
                _mm256_permute2f128_pd::<0x31>(t0, t2),
                _mm256_permute2f128_pd::<0x31>(t1, t3),
            ];
            let dcv = _mm256_loadu_pd(dc.add(c0));
            for (i, row) in rows.into_iter().enumerate() {
                let v = _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(*dr.add(r0 + i)), row), dcv);
                _mm256_storeu_pd(out.add((r0 + i) * b + c0), v);
            }
        }
    }
}

/// The block path's [`BlockLoader`]: [`LoadContext::load_block_column`] inlined into the
/// factorisation's kernels.
struct Loader<'a, 'b> {
    ctx: &'a LoadContext<'b>,
    /// `D` of the block columns this loader may read.
    diag: DiagWindow<'a>,
}

impl<const B: usize> SplitLoader<B> for Loader<'_, '_> {
    type Part<'p>
        = Loader<'p, 'p>
    where
        Self: 'p;

    /// The windows `0..mid` and `mid + 1..` of `D` (this loader's window is the whole
    /// matrix: [`SparseSystem::solve`] splits only that one).
    fn split(&mut self, mid: usize) -> (Loader<'_, '_>, Loader<'_, '_>) {
        let first = self.diag.first;
        let (d_top, d_rest) = self.diag.d.split_at_mut((mid - first) * B);
        let (done_top, done_rest) = self.diag.done.split_at_mut(mid - first);
        let top = Loader {
            ctx: self.ctx,
            diag: DiagWindow {
                first,
                d: d_top,
                done: done_top,
            },
        };
        let bottom = Loader {
            ctx: self.ctx,
            diag: DiagWindow {
                first: mid + 1,
                d: &mut d_rest[B..],
                done: &mut done_rest[1..],
            },
        };
        (top, bottom)
    }
}

impl<const B: usize> BlockLoader<B> for Loader<'_, '_> {
    #[inline(always)]
    fn load(&mut self, bj: usize, column: BlockColumn<'_, B>) {
        self.ctx.load_block_column::<B>(bj, column, &mut self.diag);
    }

    /// `b <- D b` for block row `bi` (its `D` was read when block column `bi` was loaded; 1
    /// at the fixed dofs, whose entries are zero): the product `r d` of the separate solve,
    /// so the same bits.
    #[inline(always)]
    fn scale_rhs(&self, bi: usize, b: &mut [f64; B]) {
        let base = (bi - self.diag.first) * B;
        for (x, &d) in b.iter_mut().zip(&self.diag.d[base..base + B]) {
            *x *= d;
        }
    }

    /// Prefetches the CSC values of block column `bj` (one block column per front and step:
    /// the two fronts read four streams, more than the hardware prefetcher follows well).
    #[inline(always)]
    fn prefetch(&self, bj: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            let fs = self.ctx.free_start;
            if bj + 1 >= fs.len() {
                return;
            }
            let (p0, p1) = (self.ctx.col_ptr[fs[bj]], self.ctx.col_ptr[fs[bj + 1]]);
            let vals = &self.ctx.vals[p0..p1];
            for k in (0..vals.len()).step_by(8) {
                use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
                // SAFETY: a prefetch has no effect on memory; the address is inside `vals`.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(vals[k..].as_ptr() as *const i8) };
            }
        }
    }
}

/// Which factors [`SparseSystem::solve_again`] can reuse.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Factors {
    /// None (not factorised yet, or the last factorisation failed).
    None,
    /// The block-tridiagonal LU's.
    Block,
    /// The banded LU's.
    Banded,
}

/// The free x free sparse matrix and its LU, equilibrated. Three paths, chosen at
/// construction: the block-tridiagonal LU ([`crate::block_tridiagonal`]) for Hermite meshes
/// (`nf` 2 or 4, free pattern inside the block-tridiagonal pattern of blocks `2 nf`), with the
/// banded LU as fallback when the block LU breaks down (indefinite tangents); the banded LU
/// with partial pivoting ([`crate::banded`]) when the pattern's band is narrow (the other 1D
/// meshes); else faer's sparse LU with its `SymbolicLu` computed once and reused. Storage is
/// reused across factorisations.
pub struct SparseSystem {
    /// faer's symbolic pattern, built at the first solve of the sparse path (the band paths
    /// never need it: building it and its copies of the pattern cost 5 % of a default-scene
    /// solve, most of it first-touch page faults).
    sym: Option<SymbolicSparseColMat<usize>>,
    col_ptr: Vec<usize>,
    first_row: Vec<usize>,
    /// Position of each column's diagonal entry in `vals` (`usize::MAX` if absent).
    diag_pos: Vec<usize>,
    /// Last row of each column (the banded LU's profile with `first_row`).
    last_row: Vec<usize>,
    scaled: Vec<f64>,
    diag: Vec<f64>,
    lu_sym: Option<SymbolicLu<usize>>,
    band: Option<BandedLu>,
    block: Option<BlockPath>,
    factors: Factors,
    /// Values on the pattern.
    pub vals: Vec<f64>,
    /// Number of numeric factorisations so far (a block LU that broke down and the banded LU
    /// that replaced it count once).
    pub factorizations: usize,
    /// Number of block-tridiagonal factorisations that broke down (or gave a non-finite
    /// solution) and were replaced by the banded LU.
    pub block_fallbacks: usize,
    /// Seconds spent refining solves at the round-off floor (the Newton corrections'
    /// double-double refinement and GMRES in `solve::newton`: residuals of the linear system
    /// in double-double and solves with the kept factors) since construction.
    pub refinement_seconds: f64,
}

impl SparseSystem {
    /// The system for a discretisation's pattern (values zero): faer's sparse LU if
    /// [`force_sparse_lu`] is on on this thread; else the block-tridiagonal LU if the
    /// discretisation qualifies (Hermite, `nf` 2 or 4, free pattern block tridiagonal) and
    /// [`force_banded_lu`] is off; else the banded LU if its storage is at most
    /// [`BAND_STORAGE_RATIO`] times the non-zeros; faer's sparse LU otherwise.
    pub fn new(d: &Discretization) -> Result<SparseSystem> {
        let mut s = SparseSystem::with_sparse_lu(d)?;
        if FORCE_SPARSE_LU.with(|f| f.get()) {
            return Ok(s);
        }
        let Some((kl, ku)) = BandedLu::bandwidths(&s.first_row, &s.last_row) else {
            return Ok(s);
        };
        if !FORCE_BANDED_LU.with(|f| f.get()) {
            if let Some(bp) = BlockPath::new(d) {
                // The banded LU (the fallback) is allocated at the first breakdown.
                s.block = Some(bp);
                return Ok(s);
            }
        }
        if d.nfree() * (2 * kl + ku + 1) <= BAND_STORAGE_RATIO * d.nnz().max(1) {
            s.band = Some(BandedLu::from_profile(&s.first_row, &s.last_row));
        }
        Ok(s)
    }

    /// The system with faer's sparse LU whatever the bandwidth (the fallback path of
    /// [`SparseSystem::new`]; for comparisons and tests).
    pub fn with_sparse_lu(d: &Discretization) -> Result<SparseSystem> {
        let n = d.nfree();
        let last_row = (0..n)
            .map(|c| (d.first_row[c] + (d.col_ptr[c + 1] - d.col_ptr[c])).saturating_sub(1))
            .collect();
        Ok(SparseSystem {
            sym: None,
            col_ptr: d.col_ptr.clone(),
            first_row: d.first_row.clone(),
            diag_pos: diagonal_positions(&d.col_ptr, &d.row_idx, &d.first_row),
            last_row,
            scaled: vec![],
            diag: vec![1.0; n],
            lu_sym: None,
            band: None,
            block: None,
            factors: Factors::None,
            vals: vec![0.0; d.nnz()],
            factorizations: 0,
            block_fallbacks: 0,
            refinement_seconds: 0.0,
        })
    }

    /// Whether a band solver is used: the block-tridiagonal LU (with the banded LU as its
    /// fallback) or the banded LU (else faer's sparse LU).
    pub fn is_banded(&self) -> bool {
        self.band.is_some() || self.block.is_some()
    }

    /// Whether the block-tridiagonal LU is used (with the banded LU as fallback).
    pub fn is_block_tridiagonal(&self) -> bool {
        self.block.is_some()
    }

    /// Pivot growth of the last block-tridiagonal factorisation (`None` off that path), see
    /// [`crate::block_tridiagonal`] "Stability guard".
    pub fn block_growth(&self) -> Option<f64> {
        self.block.as_ref().map(|b| b.lu.growth())
    }

    /// Whether [`SparseSystem::solve_again`] has factors to reuse (the block-tridiagonal or
    /// the banded LU's, from a successful [`SparseSystem::solve`] since the last failure;
    /// the sparse path keeps none).
    pub fn has_factors(&self) -> bool {
        self.factors != Factors::None
    }

    /// Sets all values to zero.
    pub fn clear(&mut self) {
        self.vals.iter_mut().for_each(|x| *x = 0.0);
    }

    /// Solves `A x = rhs` in place (factorises the current values). The matrix is
    /// equilibrated first, `D A D` with `D = |diag A|^(-1/2)`: the dofs mix units (forces,
    /// moments, Hermite slopes scaled by h), and the scaling keeps LU's round-off at the
    /// level of the conditioning of the problem rather than of its units.
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<()> {
        self.factors = Factors::None;
        if self.band.is_none() && self.block.is_none() && self.lu_sym.is_none() {
            let n = self.diag.len();
            // The rows of column c are first_row[c].. (contiguous).
            let row_idx: Vec<usize> = (0..n)
                .flat_map(|c| {
                    self.first_row[c]..self.first_row[c] + (self.col_ptr[c + 1] - self.col_ptr[c])
                })
                .collect();
            let sym = SymbolicSparseColMat::new_checked(n, n, self.col_ptr.clone(), None, row_idx);
            self.lu_sym = Some(
                SymbolicLu::try_new(sym.as_ref())
                    .map_err(|e| Error::Linear(format!("symbolic LU: {e:?}")))?,
            );
            self.sym = Some(sym);
            self.scaled = vec![0.0; self.vals.len()];
        }
        // The block path computes D while it loads the blocks, and solves as it factorises.
        if self.block.is_some() {
            match self.factor_solve_block(rhs) {
                Some(true) => {
                    self.factorizations += 1;
                    self.factors = Factors::Block;
                    return Ok(());
                }
                Some(false) => return Err(Error::Linear("singular tangent (non-finite solution): is the beam restrained against rigid motion?".into())),
                None => {} // rhs untouched: the banded LU below
            }
        }
        for c in 0..self.diag.len() {
            self.diag[c] = column_scale(&self.vals, &self.diag_pos, c);
        }
        for (r, d) in rhs.iter_mut().zip(&self.diag) {
            *r *= d;
        }
        if self.block.is_some() || self.band.is_some() {
            if self.block.is_some() {
                self.block_fallbacks += 1;
            }
            self.factor_banded()?;
            self.solve_banded(rhs);
        } else {
            self.solve_sparse(rhs)?;
        }
        for (r, d) in rhs.iter_mut().zip(&self.diag) {
            *r *= d;
        }
        if rhs.iter().any(|x| !x.is_finite()) {
            return Err(Error::Linear("singular tangent (non-finite solution): is the beam restrained against rigid motion?".into()));
        }
        Ok(())
    }

    /// Loads `D A D` into the block LU block column by block column (computing `D` on the
    /// way), factorises it and solves `A x = rhs` in place with the forward steps fused into
    /// the factorisation ([`BlockTridiagonalLu::factor_solve`]; the loader scales each block
    /// row of the right-hand side by `D` once it has read it): `Some(true)` done; `None`
    /// (`rhs` untouched, `self.diag` not set on a breakdown) on a breakdown or a padded
    /// solution that is not finite (cases for the banded LU); `Some(false)` if only the
    /// unscaled solution is not finite (overflow).
    fn factor_solve_block(&mut self, rhs: &mut [f64]) -> Option<bool> {
        let bp = self.block.as_mut()?;
        if bp.reset {
            bp.reset_storage();
        }
        if !bp.uncovered.is_empty() {
            let v = bp.lu.values_mut();
            for &k in &bp.uncovered {
                v[k] = 0.0;
            }
        }
        let ctx = LoadContext {
            col_ptr: &self.col_ptr,
            first_row: &self.first_row,
            global_of: &bp.global_of,
            free_start: &bp.free_start,
            diag_pos: &self.diag_pos,
            regular: &bp.regular,
            vals: &self.vals,
        };
        bp.d_done.iter_mut().for_each(|x| *x = false);
        // The free entries unscaled (`Loader::scale_rhs` applies D per block row); the fixed
        // ones stay zero.
        for (&g, &r) in bp.global_of.iter().zip(rhs.iter()) {
            bp.padded[g] = r;
        }
        let mut loader = Loader {
            ctx: &ctx,
            diag: DiagWindow {
                first: 0,
                d: &mut bp.pdiag,
                done: &mut bp.d_done,
            },
        };
        let r = match &mut bp.lu {
            BlockLu::B4(lu) => lu.factor_solve(&mut loader, &mut bp.padded),
            BlockLu::B8(lu) => lu.factor_solve(&mut loader, &mut bp.padded),
        };
        if r.is_err() {
            // The padded right-hand side must be zero at the fixed entries again.
            bp.padded.iter_mut().for_each(|x| *x = 0.0);
            bp.reset = true;
            return None;
        }
        for (d, &g) in self.diag.iter_mut().zip(&bp.global_of) {
            *d = bp.pdiag[g];
        }
        self.unscale_block(rhs)
    }

    /// Solves `A x = rhs` in place with the block factors (`D` applied on the way into and
    /// out of the padded numbering): `Some(true)` done; `None` (`rhs` untouched) if the
    /// padded solution is not finite (a case for the banded LU); `Some(false)` if only the
    /// unscaled one is not (overflow).
    fn solve_block(&mut self, rhs: &mut [f64]) -> Option<bool> {
        let bp = self.block.as_mut()?;
        for ((&g, &r), &d) in bp.global_of.iter().zip(rhs.iter()).zip(&self.diag) {
            bp.padded[g] = r * d;
        }
        bp.lu.solve(&mut bp.padded);
        self.unscale_block(rhs)
    }

    /// `rhs = D x` from the padded solution `x` of the block path ([`SparseSystem::solve_block`]'s
    /// outcomes).
    fn unscale_block(&mut self, rhs: &mut [f64]) -> Option<bool> {
        let bp = self.block.as_mut()?;
        if bp.padded.iter().any(|x| !x.is_finite()) {
            // Zero the fixed entries again (the padded right-hand side must be zero there).
            bp.padded.iter_mut().for_each(|x| *x = 0.0);
            bp.reset = true;
            return None;
        }
        let mut finite = true;
        for ((&g, r), &d) in bp.global_of.iter().zip(rhs.iter_mut()).zip(&self.diag) {
            *r = bp.padded[g] * d;
            finite &= r.is_finite();
        }
        Some(finite)
    }

    /// Loads `D A D` into the banded LU (allocated here on the block path's first fallback)
    /// and factorises it.
    fn factor_banded(&mut self) -> Result<()> {
        let band = self
            .band
            .get_or_insert_with(|| BandedLu::from_profile(&self.first_row, &self.last_row));
        let n = self.diag.len();
        // The pattern's rows of column c are first_row[c].. (contiguous).
        for c in 0..n {
            let (p0, p1) = (self.col_ptr[c], self.col_ptr[c + 1]);
            let (r0, dc) = (self.first_row[c], self.diag[c]);
            let rows = &self.diag[r0..r0 + (p1 - p0)];
            let col = self.vals[p0..p1]
                .iter()
                .zip(rows)
                .map(|(v, dr)| dr * v * dc);
            band.set_column(c, r0, col);
        }
        band.factor().map_err(|e| {
            Error::Linear(format!(
                "singular tangent ({e}): is the beam restrained against rigid motion?"
            ))
        })?;
        self.factorizations += 1;
        self.factors = Factors::Banded;
        Ok(())
    }

    /// Solves with the banded factors (scaled right-hand side, in place).
    fn solve_banded(&self, rhs: &mut [f64]) {
        if let Some(band) = &self.band {
            band.solve(rhs);
        }
    }

    /// Solves `A x = rhs` in place with the factors of the last [`SparseSystem::solve`]
    /// (block-tridiagonal and banded paths; the sparse path, which keeps no factors, and a
    /// system whose last factorisation failed factorise again). For iterative refinement
    /// with an unchanged matrix.
    pub fn solve_again(&mut self, rhs: &mut [f64]) -> Result<()> {
        match self.factors {
            Factors::None => return self.solve(rhs),
            Factors::Block => {
                return match self.solve_block(rhs) {
                    Some(true) => Ok(()),
                    _ => Err(Error::Linear(
                        "singular tangent (non-finite solution)".into(),
                    )),
                };
            }
            Factors::Banded => {}
        }
        for (r, d) in rhs.iter_mut().zip(&self.diag) {
            *r *= d;
        }
        self.solve_banded(rhs);
        for (r, d) in rhs.iter_mut().zip(&self.diag) {
            *r *= d;
        }
        if rhs.iter().any(|x| !x.is_finite()) {
            return Err(Error::Linear(
                "singular tangent (non-finite solution)".into(),
            ));
        }
        Ok(())
    }

    /// faer's sparse LU of the equilibrated values, solve in place (scaled right-hand side).
    fn solve_sparse(&mut self, rhs: &mut [f64]) -> Result<()> {
        let n = self.diag.len();
        for c in 0..n {
            let (p0, r0) = (self.col_ptr[c], self.first_row[c]);
            for p in p0..self.col_ptr[c + 1] {
                self.scaled[p] = self.diag[r0 + p - p0] * self.vals[p] * self.diag[c];
            }
        }
        let (Some(sym), Some(lu_sym)) = (&self.sym, &self.lu_sym) else {
            return Err(Error::Linear(
                "sparse LU used before its symbolic analysis".into(),
            ));
        };
        let mat = SparseColMatRef::new(sym.as_ref(), &self.scaled);
        let lu = Lu::try_new_with_symbolic(lu_sym.clone(), mat).map_err(|e| {
            Error::Linear(format!(
                "singular tangent ({e:?}): is the beam restrained against rigid motion?"
            ))
        })?;
        self.factorizations += 1;
        use faer::linalg::solvers::SolveCore;
        let n = rhs.len();
        let m = faer::MatMut::from_column_major_slice_mut(rhs, n, 1);
        lu.solve_in_place_with_conj(faer::Conj::No, m);
        Ok(())
    }
}

/// Both copies of the block loader's transposition of one block, for
/// tests/it/lib_units.rs (the library has no unit-test build, `[lib] test = false`): block
/// `off / B` of a regular block column whose CSC segments are `len` values a column, scaled
/// by `dr` and `dc`; the AVX copy's result is `None` on a CPU without AVX2.
#[doc(hidden)]
pub fn transpose_copies<const B: usize>(
    col: &[f64],
    len: usize,
    off: usize,
    dr: &[f64; B],
    dc: &[f64; B],
) -> (Block<B>, Option<Block<B>>) {
    let seg = Segments { col, len, off };
    let mut scalar = [[f64::NAN; B]; B];
    let mut avx = [[f64::NAN; B]; B];
    transpose_scaled(seg, dr, dc, &mut scalar);
    let avx = transpose_scaled_avx(seg, dr, dc, &mut avx).then_some(avx);
    (scalar, avx)
}
