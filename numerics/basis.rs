//! Finite-element bases on a 1D mesh: Hermite cubics (C1) and B-splines of degree `p >= 2`
//! (C^(p-1)), and Gauss-Legendre quadrature.
//!
//! Both bases are presented through [`Space`]: element `e` touches the contiguous basis
//! indices `first(e) .. first(e) + local()`, so the global matrix is banded and its sparsity
//! pattern is known without a search.

use crate::mesh::Mesh;

/// Gauss-Legendre points and weights on `[-1, 1]` with `n` points (exact for degree `2n - 1`).
///
/// ```
/// let (x, w) = enbeam_numerics::basis::gauss_legendre(3);
/// let integral: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(4)).sum();
/// assert!((integral - 0.4).abs() < 1e-14);
/// ```
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    // Every discretisation asks for its rule (and the load integration for one 3 points
    // finer); the Newton iteration below runs up to 100 sweeps a point when the correction
    // hovers at round-off, so the rules up to CACHED points are computed once per process
    // (the same function, so the same bits).
    const CACHED: usize = 16;
    static RULES: [std::sync::OnceLock<(Vec<f64>, Vec<f64>)>; CACHED + 1] =
        [const { std::sync::OnceLock::new() }; CACHED + 1];
    match RULES.get(n) {
        Some(rule) => rule.get_or_init(|| compute_gauss_legendre(n)).clone(),
        None => compute_gauss_legendre(n),
    }
}

/// [`gauss_legendre`] computed: Newton on `P_n` from Tricomi's initial guesses.
fn compute_gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut xs = vec![0.0; n];
    let mut ws = vec![0.0; n];
    for i in 0..n {
        // Initial guess (Tricomi), then Newton on P_n.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let k = k as f64;
                let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            if n == 1 {
                p1 = x;
                p0 = 1.0;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        xs[n - 1 - i] = x;
        ws[n - 1 - i] = 2.0 / ((1.0 - x * x) * dp * dp);
    }
    (xs, ws)
}

/// The kind of basis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BasisKind {
    /// Cubic Hermite elements: value and slope at every node.
    Hermite,
    /// Maximally smooth B-splines of the given degree (`>= 2`) on the mesh nodes as knots.
    BSpline {
        /// Polynomial degree.
        degree: usize,
    },
}

impl BasisKind {
    /// Polynomial degree of the basis.
    #[inline]
    pub fn degree(&self) -> usize {
        match self {
            BasisKind::Hermite => 3,
            BasisKind::BSpline { degree } => *degree,
        }
    }

    /// The fewest Gauss points per element for which the stiffness is regular on a mesh of
    /// `elements` elements (once the rigid motions are restrained), whatever the boundary
    /// conditions.
    ///
    /// The stiffness at the undeformed state samples `u'` and `gamma'` (second-order
    /// fields) and `v''`, `w''` (fourth-order fields) at the Gauss points; it is regular iff
    /// the sampling is injective on those derivative spaces. The first-derivative space is
    /// the larger one: for Hermite cubics the C0 piecewise quadratics (dimension `2N + 1`; with
    /// 2 points `c (x^2 - 1/3)` on every element vanishes at every point, so 2 points leave
    /// `u` and `gamma` singular: Hermite needs 3, whatever `N`, although `v''` alone needs
    /// only 2); for B-splines of degree `p` the C^(p-2) splines of degree `p - 1`
    /// (dimension `N + p - 1`, Schoenberg-Whitney: `n N >= N + p - 1` points suffice), so
    /// `n >= 1 + ceil((p - 1) / N)`. `tests/it/scene_fuzz.rs` checks both rules, and that one
    /// point fewer is singular, by the rank of the assembled tangent and mass.
    ///
    /// ```
    /// use enbeam_numerics::basis::BasisKind;
    /// assert_eq!(BasisKind::Hermite.min_quadrature(10), 3);
    /// assert_eq!(BasisKind::BSpline { degree: 3 }.min_quadrature(10), 2);
    /// assert_eq!(BasisKind::BSpline { degree: 8 }.min_quadrature(2), 5);
    /// ```
    pub fn min_quadrature(&self, elements: usize) -> usize {
        match self {
            BasisKind::Hermite => 3,
            BasisKind::BSpline { degree } => {
                let n = elements.max(1);
                1 + degree.saturating_sub(1).div_ceil(n)
            }
        }
    }

    /// The fewest Gauss points per element for which the mass is regular on a mesh of
    /// `elements` elements, whatever the boundary conditions (dynamic, modal and stability
    /// analyses factor or invert it). The mass samples the values `u`, `gamma` (and `v`,
    /// `w`), whose space is larger by one than the first derivatives': `n N >= 2 N + 2`
    /// for Hermite cubics (4 points on one element, else 3), `n N >= N + p` for B-splines
    /// of degree `p`, `n >= 1 + ceil(p / N)`; never below [`BasisKind::min_quadrature`].
    ///
    /// ```
    /// use enbeam_numerics::basis::BasisKind;
    /// assert_eq!(BasisKind::Hermite.min_quadrature_mass(1), 4);
    /// assert_eq!(BasisKind::Hermite.min_quadrature_mass(2), 3);
    /// assert_eq!(BasisKind::BSpline { degree: 8 }.min_quadrature_mass(7), 3);
    /// ```
    pub fn min_quadrature_mass(&self, elements: usize) -> usize {
        let n = elements.max(1);
        let values = match self {
            BasisKind::Hermite => 2 + 2usize.div_ceil(n),
            BasisKind::BSpline { degree } => 1 + degree.div_ceil(n),
        };
        values.max(self.min_quadrature(elements))
    }
}

/// A scalar function space on a mesh (shared by every field).
/// Element `e` touches the contiguous basis indices `first(e) .. first(e) + local()`.
#[derive(Clone, Debug)]
pub struct Space {
    /// The basis kind.
    pub kind: BasisKind,
    /// Node coordinates.
    pub nodes: Vec<f64>,
    knots: Vec<f64>,
    n_basis: usize,
}

/// Values and first two physical derivatives of the local basis functions at a point.
#[derive(Clone, Debug, Default)]
pub struct LocalBasis {
    /// `phi_a(s)`.
    pub d0: Vec<f64>,
    /// `phi_a'(s)`.
    pub d1: Vec<f64>,
    /// `phi_a''(s)`.
    pub d2: Vec<f64>,
}

impl LocalBasis {
    /// Derivative of order `k` (0, 1 or 2).
    #[inline]
    pub fn d(&self, k: usize) -> &[f64] {
        match k {
            0 => &self.d0,
            1 => &self.d1,
            _ => &self.d2,
        }
    }
}

impl Space {
    /// Builds the space on a mesh. B-splines need at least two elements.
    pub fn new(kind: BasisKind, mesh: &Mesh) -> Space {
        let nodes = mesh.nodes.clone();
        let ne = nodes.len() - 1;
        match kind {
            BasisKind::Hermite => Space {
                kind,
                n_basis: 2 * (ne + 1),
                nodes,
                knots: vec![],
            },
            BasisKind::BSpline { degree: p } => {
                let mut knots = vec![nodes[0]; p];
                knots.extend_from_slice(&nodes);
                knots.extend(std::iter::repeat_n(nodes[ne], p));
                Space {
                    kind,
                    n_basis: ne + p,
                    nodes,
                    knots,
                }
            }
        }
    }

    /// Number of scalar basis functions.
    #[inline]
    pub fn n_basis(&self) -> usize {
        self.n_basis
    }

    /// Number of elements.
    #[inline]
    pub fn n_elements(&self) -> usize {
        self.nodes.len() - 1
    }

    /// Number of basis functions touching one element.
    #[inline]
    pub fn local(&self) -> usize {
        match self.kind {
            BasisKind::Hermite => 4,
            BasisKind::BSpline { degree } => degree + 1,
        }
    }

    /// First basis index of element `e`.
    #[inline]
    pub fn first(&self, e: usize) -> usize {
        match self.kind {
            BasisKind::Hermite => 2 * e,
            BasisKind::BSpline { .. } => e,
        }
    }

    /// Fixed basis coefficients `(index, value)` that impose an end value and/or an end slope
    /// at the start (`end = false`) or the end of the beam.
    ///
    /// Hermite: the nodal value and slope are degrees of freedom. B-splines (open knot
    /// vector): the end value is the end coefficient and the slope is `p / dx` times the
    /// difference of the last two coefficients, so a slope can only be prescribed together
    /// with the value (a slope alone would be a two-coefficient constraint; refused).
    pub fn end_fix(
        &self,
        end: bool,
        value: Option<f64>,
        slope: Option<f64>,
    ) -> Result<Vec<(usize, f64)>, &'static str> {
        let n = self.n_basis;
        match self.kind {
            BasisKind::Hermite => {
                let (iv, is) = if end { (n - 2, n - 1) } else { (0, 1) };
                let mut out = vec![];
                if let Some(v) = value {
                    out.push((iv, v));
                }
                if let Some(d) = slope {
                    out.push((is, d));
                }
                Ok(out)
            }
            BasisKind::BSpline { degree: p } => {
                let (iv, is, dx, sign) = if end {
                    (
                        n - 1,
                        n - 2,
                        self.knots[n + p - 1] - self.knots[n - 1],
                        -1.0,
                    )
                } else {
                    (0, 1, self.knots[p + 1] - self.knots[1], 1.0)
                };
                match (value, slope) {
                    (None, None) => Ok(vec![]),
                    (Some(v), None) => Ok(vec![(iv, v)]),
                    (Some(v), Some(d)) => Ok(vec![(iv, v), (is, v + sign * d * dx / p as f64)]),
                    (None, Some(_)) => Err("with basis = \"bspline\" a slope can only be fixed together with the field value at the same end"),
                }
            }
        }
    }

    /// Element containing `s` (clamped to the mesh).
    #[inline]
    pub fn element_of(&self, s: f64) -> usize {
        let ne = self.n_elements();
        match self
            .nodes
            .binary_search_by(|x| x.partial_cmp(&s).unwrap_or(std::cmp::Ordering::Less))
        {
            Ok(i) => i.min(ne - 1),
            Err(i) => i.saturating_sub(1).min(ne - 1),
        }
    }

    /// Local basis (values and physical derivatives) at `s` inside element `e`.
    #[inline]
    pub fn eval(&self, e: usize, s: f64, out: &mut LocalBasis) {
        let nl = self.local();
        for v in [&mut out.d0, &mut out.d1, &mut out.d2] {
            v.clear();
            v.resize(nl, 0.0);
        }
        let (a, b) = (self.nodes[e], self.nodes[e + 1]);
        match self.kind {
            BasisKind::Hermite => hermite(b - a, (s - a) / (b - a), out),
            BasisKind::BSpline { .. } => {
                self.bspline_ders(e, s, out);
            }
        }
    }

    /// Like [`Space::eval`] at the point `a + x h` of element `e = [a, a + h]`, `x` in [0, 1]
    /// given directly: the Hermite functions are evaluated at `x` itself (no round trip
    /// `(s - a) / h`, which costs `eps a / h` of `x`), B-splines at `s = a + x h`.
    #[inline]
    pub fn eval_reference(&self, e: usize, x: f64, out: &mut LocalBasis) {
        let (a, b) = (self.nodes[e], self.nodes[e + 1]);
        match self.kind {
            BasisKind::Hermite => {
                for v in [&mut out.d0, &mut out.d1, &mut out.d2] {
                    v.clear();
                    v.resize(4, 0.0);
                }
                hermite(b - a, x, out);
            }
            BasisKind::BSpline { .. } => self.eval(e, a + x * (b - a), out),
        }
    }

    /// Cox-de Boor values and derivatives (Piegl-Tiller A2.3) of the `p + 1` B-splines of element `e`.
    #[inline]
    fn bspline_ders(&self, e: usize, s: f64, out: &mut LocalBasis) {
        let p = self.kind.degree();
        let t = &self.knots;
        let span = e + p; // knots[span] <= s < knots[span + 1]
        let mut ndu = vec![vec![0.0; p + 1]; p + 1];
        let mut left = vec![0.0; p + 1];
        let mut right = vec![0.0; p + 1];
        ndu[0][0] = 1.0;
        for j in 1..=p {
            left[j] = s - t[span + 1 - j];
            right[j] = t[span + j] - s;
            let mut saved = 0.0;
            for r in 0..j {
                ndu[j][r] = right[r + 1] + left[j - r];
                let temp = ndu[r][j - 1] / ndu[j][r];
                ndu[r][j] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            ndu[j][j] = saved;
        }
        let nd = 2.min(p);
        let mut ders = vec![vec![0.0; p + 1]; nd + 1];
        for j in 0..=p {
            ders[0][j] = ndu[j][p];
        }
        let mut a = vec![vec![0.0; p + 1]; 2];
        for r in 0..=p {
            let (mut s1, mut s2) = (0usize, 1usize);
            a[0][0] = 1.0;
            for k in 1..=nd {
                let mut d = 0.0;
                let rk = r as isize - k as isize;
                let pk = p - k;
                if r >= k {
                    a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                    d = a[s2][0] * ndu[rk as usize][pk];
                }
                let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
                let j2 = if (r as isize - 1) <= pk as isize {
                    k - 1
                } else {
                    p - r
                };
                for j in j1..=j2 {
                    let idx = (rk + j as isize) as usize;
                    a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                    d += a[s2][j] * ndu[idx][pk];
                }
                if r <= pk {
                    a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                    d += a[s2][k] * ndu[r][pk];
                }
                ders[k][r] = d;
                std::mem::swap(&mut s1, &mut s2);
            }
        }
        let mut fac = p as f64;
        for (k, row) in ders.iter_mut().enumerate().skip(1) {
            for x in row.iter_mut() {
                *x *= fac;
            }
            fac *= (p - k) as f64;
        }
        out.d0.copy_from_slice(&ders[0]);
        out.d1.copy_from_slice(&ders[1]);
        out.d2.copy_from_slice(&ders[2]);
    }
}

/// The Hermite cubics of an element of length `h` at the reference coordinate `x` in [0, 1]:
/// values, first and second physical derivatives (`out`'s rows already hold 4 entries).
#[inline]
fn hermite(h: f64, x: f64, out: &mut LocalBasis) {
    let (x2, x3) = (x * x, x * x * x);
    out.d0.copy_from_slice(&[
        1.0 - 3.0 * x2 + 2.0 * x3,
        h * (x - 2.0 * x2 + x3),
        3.0 * x2 - 2.0 * x3,
        h * (x3 - x2),
    ]);
    out.d1.copy_from_slice(&[
        (-6.0 * x + 6.0 * x2) / h,
        1.0 - 4.0 * x + 3.0 * x2,
        (6.0 * x - 6.0 * x2) / h,
        3.0 * x2 - 2.0 * x,
    ]);
    out.d2.copy_from_slice(&[
        (-6.0 + 12.0 * x) / (h * h),
        (-4.0 + 6.0 * x) / h,
        (6.0 - 12.0 * x) / (h * h),
        (6.0 * x - 2.0) / h,
    ]);
}
