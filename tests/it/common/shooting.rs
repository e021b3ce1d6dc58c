//! An independent reference for the static, extensible, geometrically exact Kirchhoff rod
//! cantilever, solved by shooting. Nothing here uses enbeam: it is a second implementation
//! of the continuum problem the FE theory `rod` discretises, written from the equilibrium
//! equations.
//!
//! # Conventions
//!
//! * The rod is straight along the reference x axis, arc length `s` in `[0, L]`, clamped at
//!   `s = 0` (`r(0) = 0`, frame = identity) and free at `s = L`.
//! * The section frame is the orthonormal triad of directors `d1` (tangent), `d2` (body y),
//!   `d3` (body z), which starts as the reference x, y, z axes. It is stored as the 3x3
//!   matrix `R` whose *rows* are `d1, d2, d3` in reference components, so `R` maps
//!   reference components to section components (`a_section = R a_reference`).
//! * Curvature `kappa = (kx, ky, kz)` are the section components of the Darboux vector
//!   `omega = kx d1 + ky d2 + kz d3`, with `d_i' = omega x d_i`; in matrix form
//!   `R' = -skew(kappa) R`. `kx` is the twist rate, `ky` bending about `d2`, `kz` bending
//!   about `d3`.
//! * Stretch `e = |r'| - 1`, `r' = (1 + e) d1` (no shear: Kirchhoff).
//! * Energy per unit length `W = (EA e^2 + EIz kz^2 + EIy ky^2 + GJ kx^2) / 2` with
//!   `J = Iy + Iz`.
//! * Internal force `n` and moment `m` (spatial components) act on the part `[0, s)` from the
//!   part `(s, L]`. With no distributed load: `n' = 0` (so `n = F`, the tip force, everywhere:
//!   it is a dead load) and `m' + r' x n = 0`. Constitutive law: `m = GJ kx d1 + EIy ky d2 +
//!   EIz kz d3` and `n . d1 = EA e`.
//! * Tip moment, two kinds:
//!   - dead ([`TipMoment::Dead`]): a moment about fixed axes, virtual work `M . dtheta` with
//!     `skew(dtheta) = d(R^T) R`; the boundary condition is `m(L) = M`.
//!   - "paper" torque ([`TipMoment::PaperTorque`]): virtual work `Mx dgamma` on the twist
//!     Euler angle `gamma` of the chart `R = R1(gamma) R2(beta) R3(alpha)` (see
//!     [`Shot::tip_fields`]). The rotation variation of the chart is `dtheta = e3 dalpha +
//!     (-sin a, cos a, 0) dbeta + d1 dgamma`; requiring `m(L) . dtheta = Mx dgamma` for all
//!     `dalpha, dbeta, dgamma` gives `m(L) . e3 = 0`, `m(L) . (-sin a, cos a, 0) = 0` and
//!     `m(L) . d1 = Mx`, i.e. `m(L) = Mx / cos(beta) (cos a, sin a, 0) = Mx (d1x, d1y, 0) /
//!     (d1x^2 + d1y^2)`: a moment about the horizontal projection of the tip tangent. The
//!     paper kind's `-My dw' + Mz dv'` terms are not representable in the continuum in
//!     general: the chart direction `d(u', v', w') ~ (1 + u', v', w')` (pure stretch of the
//!     tip tangent) produces no rotation, so the internal moment does no work on it, while
//!     `Mz dv' - My dw'` does unless `Mz v' = My w'` at the tip. The reference therefore
//!     offers the paper kind for a pure torque only.
//!
//! # Method
//!
//! Unknown `m(0)` (3 numbers). The state `y = (r, R, m)` (15 numbers) is integrated from
//! `s = 0` to `L` with Butcher's explicit 7-stage Runge-Kutta method of order 6, fixed step,
//! compensated (Kahan) summation of the increments. `R` is integrated as a general matrix
//! (no re-orthonormalisation: the drift of `R^T R` from `I` is a truncation error of the same
//! order as the others and vanishes with the step). The state carries forward-mode dual
//! numbers seeded with `d m(0)`, so the Jacobian of the discrete tip residual is exact and
//! Newton converges quadratically to round-off. Large loads are reached by load continuation
//! (increments halved when Newton fails).

#![allow(dead_code)]
// Index loops read like the formulas (as in the crate itself).
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A forward-mode dual number: value and derivatives with respect to the three
/// components of `m(0)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dual {
    /// Value.
    pub v: f64,
    /// Derivatives.
    pub d: [f64; 3],
}

impl Dual {
    /// A constant.
    pub fn c(v: f64) -> Dual {
        Dual { v, d: [0.0; 3] }
    }
    /// The independent variable number `i` with value `v`.
    pub fn var(v: f64, i: usize) -> Dual {
        let mut d = [0.0; 3];
        d[i] = 1.0;
        Dual { v, d }
    }
    fn scale(self, k: f64) -> Dual {
        Dual {
            v: self.v * k,
            d: [self.d[0] * k, self.d[1] * k, self.d[2] * k],
        }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual {
            v: self.v + o.v,
            d: [self.d[0] + o.d[0], self.d[1] + o.d[1], self.d[2] + o.d[2]],
        }
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual {
            v: self.v - o.v,
            d: [self.d[0] - o.d[0], self.d[1] - o.d[1], self.d[2] - o.d[2]],
        }
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        self.scale(-1.0)
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual {
            v: self.v * o.v,
            d: [
                self.d[0] * o.v + self.v * o.d[0],
                self.d[1] * o.v + self.v * o.d[1],
                self.d[2] * o.v + self.v * o.d[2],
            ],
        }
    }
}
impl Mul<f64> for Dual {
    type Output = Dual;
    fn mul(self, k: f64) -> Dual {
        self.scale(k)
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        Dual {
            v: q,
            d: [
                (self.d[0] - q * o.d[0]) / o.v,
                (self.d[1] - q * o.d[1]) / o.v,
                (self.d[2] - q * o.d[2]) / o.v,
            ],
        }
    }
}

/// Length and stiffnesses of the rod.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rod {
    /// Length `L`.
    pub length: f64,
    /// Axial stiffness `EA`.
    pub ea: f64,
    /// Bending stiffness about `d2` (body y), `E Iy`.
    pub eiy: f64,
    /// Bending stiffness about `d3` (body z), `E Iz`.
    pub eiz: f64,
    /// Torsional stiffness `G J`, `J = Iy + Iz`.
    pub gj: f64,
}

impl Rod {
    /// From material and section constants (`J = Iy + Iz`).
    pub fn new(length: f64, e: f64, g: f64, a: f64, iy: f64, iz: f64) -> Rod {
        Rod {
            length,
            ea: e * a,
            eiy: e * iy,
            eiz: e * iz,
            gj: g * (iy + iz),
        }
    }
}

/// The tip moment and its kind (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TipMoment {
    /// A moment about fixed axes: `m(L) = M`.
    Dead([f64; 3]),
    /// The paper kind with `My = Mz = 0`: virtual work `Mx dgamma`.
    PaperTorque(f64),
}

impl TipMoment {
    fn scaled(self, k: f64) -> TipMoment {
        match self {
            TipMoment::Dead(m) => TipMoment::Dead([m[0] * k, m[1] * k, m[2] * k]),
            TipMoment::PaperTorque(t) => TipMoment::PaperTorque(t * k),
        }
    }
    fn norm(self) -> f64 {
        match self {
            TipMoment::Dead(m) => norm(m),
            TipMoment::PaperTorque(t) => t.abs(),
        }
    }
}

/// A converged shooting solution.
#[derive(Clone, Debug)]
pub struct Shot {
    /// Tip position `r(L)`.
    pub r: [f64; 3],
    /// Tip frame: rows `d1, d2, d3` at `s = L` in reference components.
    pub frame: [[f64; 3]; 3],
    /// Tip internal moment `m(L)`.
    pub m_tip: [f64; 3],
    /// The root moment `m(0)` (the unknown of the shooting).
    pub m0: [f64; 3],
    /// Integration steps.
    pub steps: usize,
    /// Total Newton iterations over all load increments.
    pub newton: usize,
    /// Final `|m(L) - target| / scale`, `scale = |M| + L |F|`.
    pub residual: f64,
    /// Orthonormality defect `max |R R^T - I|` at the tip.
    pub frame_defect: f64,
}

impl Shot {
    /// The FE's tip unknowns `[u, v, w, gamma]`: `u, v, w` = `r(L) - (L, 0, 0)`, and the
    /// twist Euler angle `gamma` of `R = R1(gamma) R2(beta) R3(alpha)` (passive elementary
    /// rotations `R3(a) = [[c, s, 0], [-s, c, 0], [0, 0, 1]]`, `R2(b) = [[c, 0, -s], [0, 1, 0],
    /// [s, 0, c]]`, `R1(g) = [[1, 0, 0], [0, c, s], [0, -s, c]]`), recovered from the tip
    /// frame: `d1 = (cos b cos a, cos b sin a, -sin b)` gives `alpha, beta`; the rows of
    /// `R2(b) R3(a)` are `p1 = d1`, `p2 = (-sin a, cos a, 0)`, `p3 = (sin b cos a, sin b
    /// sin a, cos b)`, and `d2 = cos g p2 + sin g p3`, so `gamma = atan2(d2 . p3, d2 . p2)`.
    pub fn tip_fields(&self, length: f64) -> [f64; 4] {
        let [alpha, beta] = self.tip_slope_angles();
        let (sa, ca) = alpha.sin_cos();
        let (sb, cb) = beta.sin_cos();
        let p2 = [-sa, ca, 0.0];
        let p3 = [sb * ca, sb * sa, cb];
        let d2 = self.frame[1];
        let gamma = dot(d2, p3).atan2(dot(d2, p2));
        [self.r[0] - length, self.r[1], self.r[2], gamma]
    }

    /// `[alpha, beta]` of the tip tangent: `alpha = atan2(d1y, d1x)`, `beta =
    /// -atan(d1z / sqrt(d1x^2 + d1y^2))` (the FE's `atan2(v', 1 + u')` and `-atan(w' /
    /// sqrt((1 + u')^2 + v'^2))`).
    pub fn tip_slope_angles(&self) -> [f64; 2] {
        let d1 = self.frame[0];
        let alpha = d1[1].atan2(d1[0]);
        let beta = -(d1[2] / d1[0].hypot(d1[1])).atan();
        [alpha, beta]
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// State layout: `r` (0..3), rows of `R` (3..12), `m` (12..15).
const NY: usize = 15;
type State = [Dual; NY];

/// `dy/ds` of the rod equations under the dead tip force `f` (= `n` everywhere).
fn rhs(rod: &Rod, f: [f64; 3], y: &State) -> State {
    let d = |i: usize| [y[3 + 3 * i], y[4 + 3 * i], y[5 + 3 * i]];
    let (d1, d2, d3) = (d(0), d(1), d(2));
    let m = [y[12], y[13], y[14]];
    let dotd = |a: [Dual; 3], b: [Dual; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    // section components of m, then the constitutive law
    let kx = dotd(d1, m) * (1.0 / rod.gj);
    let ky = dotd(d2, m) * (1.0 / rod.eiy);
    let kz = dotd(d3, m) * (1.0 / rod.eiz);
    let fd = [Dual::c(f[0]), Dual::c(f[1]), Dual::c(f[2])];
    let stretch = Dual::c(1.0) + dotd(fd, d1) * (1.0 / rod.ea);
    let mut out = [Dual::c(0.0); NY];
    for k in 0..3 {
        // r' = (1 + e) d1
        out[k] = stretch * d1[k];
        // d1' = kz d2 - ky d3, d2' = kx d3 - kz d1, d3' = ky d1 - kx d2  (= omega x d_i)
        out[3 + k] = kz * d2[k] - ky * d3[k];
        out[6 + k] = kx * d3[k] - kz * d1[k];
        out[9 + k] = ky * d1[k] - kx * d2[k];
    }
    // m' = -r' x n = -(1 + e) d1 x f
    let t = [out[0], out[1], out[2]];
    out[12] = -(t[1] * fd[2] - t[2] * fd[1]);
    out[13] = -(t[2] * fd[0] - t[0] * fd[2]);
    out[14] = -(t[0] * fd[1] - t[1] * fd[0]);
    out
}

/// Butcher's 7-stage explicit Runge-Kutta method of order 6 (Butcher 1964; J. C. Butcher,
/// Numerical Methods for Ordinary Differential Equations, 2008, Sec. 325). Row sums of `A`
/// equal `C`; the order is checked numerically by `integrator_is_sixth_order`.
pub const RK_C: [f64; 7] = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0 / 3.0, 0.5, 0.5, 1.0];
/// Runge-Kutta matrix (strictly lower triangular rows).
pub const RK_A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 2.0 / 3.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 12.0, 1.0 / 3.0, -1.0 / 12.0, 0.0, 0.0, 0.0],
    [-1.0 / 16.0, 9.0 / 8.0, -3.0 / 16.0, -3.0 / 8.0, 0.0, 0.0],
    [0.0, 9.0 / 8.0, -3.0 / 8.0, -3.0 / 4.0, 0.5, 0.0],
    [
        9.0 / 44.0,
        -9.0 / 11.0,
        63.0 / 44.0,
        18.0 / 11.0,
        0.0,
        -16.0 / 11.0,
    ],
];
/// Weights.
pub const RK_B: [f64; 7] = [
    11.0 / 120.0,
    0.0,
    27.0 / 40.0,
    27.0 / 40.0,
    -4.0 / 15.0,
    -4.0 / 15.0,
    11.0 / 120.0,
];

/// Integrates the autonomous system `y' = f(y)` of `n` components (values only) over
/// `[0, length]` with `steps` steps of the order-6 method, Kahan-compensated. Used for the
/// integrator's own order check; the rod uses the dual-number twin [`integrate_rod`].
pub fn integrate_f64(
    f: &dyn Fn(&[f64]) -> Vec<f64>,
    y0: &[f64],
    length: f64,
    steps: usize,
) -> Vec<f64> {
    let n = y0.len();
    let h = length / steps as f64;
    let mut y = y0.to_vec();
    let mut comp = vec![0.0; n];
    let mut k: Vec<Vec<f64>> = vec![vec![0.0; n]; 7];
    let mut yi = vec![0.0; n];
    for _ in 0..steps {
        for i in 0..7 {
            for c in 0..n {
                let mut acc = 0.0;
                for j in 0..i {
                    acc += RK_A[i][j] * k[j][c];
                }
                yi[c] = y[c] + h * acc;
            }
            k[i] = f(&yi);
        }
        for c in 0..n {
            let mut inc = 0.0;
            for i in 0..7 {
                inc += RK_B[i] * k[i][c];
            }
            let dy = h * inc - comp[c];
            let t = y[c] + dy;
            comp[c] = (t - y[c]) - dy;
            y[c] = t;
        }
    }
    y
}

/// Integrates the rod from `s = 0` (`r = 0`, `R = I`, `m = m0`, seeded as the independent
/// variables) to `s = L` in `steps` steps.
pub fn integrate_rod(rod: &Rod, f: [f64; 3], m0: [f64; 3], steps: usize) -> State {
    let h = rod.length / steps as f64;
    let mut y = [Dual::c(0.0); NY];
    y[3] = Dual::c(1.0);
    y[7] = Dual::c(1.0);
    y[11] = Dual::c(1.0);
    for i in 0..3 {
        y[12 + i] = Dual::var(m0[i], i);
    }
    let mut comp = [Dual::c(0.0); NY];
    let mut k = [[Dual::c(0.0); NY]; 7];
    for _ in 0..steps {
        for i in 0..7 {
            let mut yi = y;
            for c in 0..NY {
                let mut acc = Dual::c(0.0);
                for j in 0..i {
                    if RK_A[i][j] != 0.0 {
                        acc = acc + k[j][c] * RK_A[i][j];
                    }
                }
                yi[c] = y[c] + acc * h;
            }
            k[i] = rhs(rod, f, &yi);
        }
        for c in 0..NY {
            let mut inc = Dual::c(0.0);
            for i in 0..7 {
                if RK_B[i] != 0.0 {
                    inc = inc + k[i][c] * RK_B[i];
                }
            }
            let dy = inc * h - comp[c];
            let t = y[c] + dy;
            comp[c] = (t - y[c]) - dy;
            y[c] = t;
        }
    }
    y
}

/// Tip residual `m(L) - target(tip state)` (dual: exact Jacobian with respect to `m(0)`).
fn residual(y: &State, moment: TipMoment) -> [Dual; 3] {
    let m = [y[12], y[13], y[14]];
    match moment {
        TipMoment::Dead(mm) => [
            m[0] - Dual::c(mm[0]),
            m[1] - Dual::c(mm[1]),
            m[2] - Dual::c(mm[2]),
        ],
        TipMoment::PaperTorque(t) => {
            // m(L) = Mx (d1x, d1y, 0) / (d1x^2 + d1y^2)
            let (d1x, d1y) = (y[3], y[4]);
            let q = d1x * d1x + d1y * d1y;
            [
                m[0] - d1x * Dual::c(t) / q,
                m[1] - d1y * Dual::c(t) / q,
                m[2],
            ]
        }
    }
}

fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = dot(a[0], cross(a[1], a[2]));
    if !det.is_finite() || det == 0.0 {
        return None;
    }
    // Gaussian elimination with partial pivoting
    let mut m = [
        [a[0][0], a[0][1], a[0][2], b[0]],
        [a[1][0], a[1][1], a[1][2], b[1]],
        [a[2][0], a[2][1], a[2][2], b[2]],
    ];
    for col in 0..3 {
        let p = (col..3)
            .max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))
            .unwrap();
        m.swap(col, p);
        for row in col + 1..3 {
            let f = m[row][col] / m[col][col];
            for c in col..4 {
                m[row][c] -= f * m[col][c];
            }
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let mut s = m[row][3];
        for c in row + 1..3 {
            s -= m[row][c] * x[c];
        }
        x[row] = s / m[row][row];
    }
    Some(x)
}

/// Newton on `m(0)` for one load level from `guess`; `None` if it does not converge.
fn newton(
    rod: &Rod,
    f: [f64; 3],
    moment: TipMoment,
    steps: usize,
    guess: [f64; 3],
) -> Option<([f64; 3], State, usize, f64)> {
    let scale = moment.norm() + rod.length * norm(f);
    let scale = if scale > 0.0 { scale } else { 1.0 };
    let mut m0 = guess;
    let mut y = integrate_rod(rod, f, m0, steps);
    let mut g = residual(&y, moment);
    let gnorm = |g: &[Dual; 3]| norm([g[0].v, g[1].v, g[2].v]);
    let mut gn = gnorm(&g);
    for it in 0..60 {
        if !gn.is_finite() {
            return None;
        }
        // round-off level of m(L): ~ steps * eps * scale at worst; 1e-15 is reached
        // in practice (compensated summation)
        if gn <= 1e-15 * scale {
            return Some((m0, y, it, gn / scale));
        }
        let jac = [g[0].d, g[1].d, g[2].d];
        let dm = solve3(jac, [-g[0].v, -g[1].v, -g[2].v])?;
        // damped step: halve while the residual does not decrease
        let mut lambda = 1.0;
        let mut accepted = false;
        for _ in 0..20 {
            let trial = [
                m0[0] + lambda * dm[0],
                m0[1] + lambda * dm[1],
                m0[2] + lambda * dm[2],
            ];
            let yt = integrate_rod(rod, f, trial, steps);
            let gt = residual(&yt, moment);
            let gtn = gnorm(&gt);
            if gtn.is_finite() && gtn < gn {
                m0 = trial;
                y = yt;
                g = gt;
                let small = norm(dm) * lambda <= 1e-15 * norm(m0).max(scale);
                gn = gtn;
                accepted = true;
                if small && gn <= 1e-12 * scale {
                    // the update is below round-off of m(0): converged at the noise floor
                    return Some((m0, y, it + 1, gn / scale));
                }
                break;
            }
            lambda *= 0.5;
        }
        if !accepted {
            // no decrease possible: at the noise floor if small, otherwise a failure
            return (gn <= 1e-12 * scale).then_some((m0, y, it + 1, gn / scale));
        }
    }
    None
}

/// Solves the cantilever under the dead tip force `force` and the tip moment `moment` with
/// `steps` integration steps; load continuation from the unloaded state.
pub fn shoot(rod: &Rod, force: [f64; 3], moment: TipMoment, steps: usize) -> Result<Shot, String> {
    let mut lam = 0.0f64;
    let mut dlam = 1.0f64;
    let mut m0 = [0.0; 3];
    let mut total = 0;
    // linear (small-load) root moment per unit load factor: M + (L e1) x F
    let lin = {
        let mm = match moment {
            TipMoment::Dead(m) => m,
            TipMoment::PaperTorque(t) => [t, 0.0, 0.0],
        };
        let c = cross([rod.length, 0.0, 0.0], force);
        [mm[0] + c[0], mm[1] + c[1], mm[2] + c[2]]
    };
    let mut last: Option<(State, f64)> = None;
    while lam < 1.0 {
        let target = (lam + dlam).min(1.0);
        let guess = if lam == 0.0 {
            [lin[0] * target, lin[1] * target, lin[2] * target]
        } else {
            let k = target / lam;
            [m0[0] * k, m0[1] * k, m0[2] * k]
        };
        let f = [force[0] * target, force[1] * target, force[2] * target];
        match newton(rod, f, moment.scaled(target), steps, guess) {
            Some((m, y, it, res)) => {
                m0 = m;
                lam = target;
                total += it;
                last = Some((y, res));
                dlam *= 1.5;
            }
            None => {
                dlam *= 0.5;
                if dlam < 1e-4 {
                    return Err(format!(
                        "shooting: continuation stalled at load factor {lam}"
                    ));
                }
            }
        }
    }
    let (y, res) = last.expect("at least one increment");
    let v = |i: usize| y[i].v;
    let frame = [[v(3), v(4), v(5)], [v(6), v(7), v(8)], [v(9), v(10), v(11)]];
    let mut defect = 0.0f64;
    for i in 0..3 {
        for j in 0..3 {
            let want = if i == j { 1.0 } else { 0.0 };
            defect = defect.max((dot(frame[i], frame[j]) - want).abs());
        }
    }
    Ok(Shot {
        r: [v(0), v(1), v(2)],
        frame,
        m_tip: [v(12), v(13), v(14)],
        m0,
        steps,
        newton: total,
        residual: res,
        frame_defect: defect,
    })
}
