// PLACEHOLDER: replaced by codegen
//! Shared helpers of the hand-written placeholder kernels (closed forms of EQUATIONS.md).
//! Forward-mode dual numbers give the exact tangent of the closed-form stresses.
#![allow(dead_code)]

use crate::kernel::SectionConstants;

/// Theory of a placeholder kernel.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Theory {
    Enhanced,
    Naive,
    Linear,
}

#[derive(Clone, Copy)]
struct D {
    v: f64,
    d: [f64; 8],
}

impl D {
    fn c(v: f64) -> D {
        D { v, d: [0.0; 8] }
    }
    fn var(v: f64, i: usize) -> D {
        let mut d = [0.0; 8];
        d[i] = 1.0;
        D { v, d }
    }
    fn add(self, o: D) -> D {
        let mut d = self.d;
        for (x, y) in d.iter_mut().zip(o.d) {
            *x += y;
        }
        D { v: self.v + o.v, d }
    }
    fn sub(self, o: D) -> D {
        self.add(o.scale(-1.0))
    }
    fn scale(self, s: f64) -> D {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x *= s;
        }
        D { v: self.v * s, d }
    }
    fn mul(self, o: D) -> D {
        let mut d = [0.0; 8];
        for (i, x) in d.iter_mut().enumerate() {
            *x = self.d[i] * o.v + self.v * o.d[i];
        }
        D { v: self.v * o.v, d }
    }
    fn recip(self) -> D {
        let r = 1.0 / self.v;
        let mut d = self.d;
        for x in d.iter_mut() {
            *x *= -r * r;
        }
        D { v: r, d }
    }
}

/// Stresses of the 3D jets `u1, u2, v1, v2, w1, w2, g0, g1` (dual numbers).
fn stress3(t: Theory, q: &[D; 8], c: &SectionConstants) -> [D; 8] {
    let [u1, u2, _v1, v2, _w1, w2, _g0, g1] = *q;
    let (e, g, a, iy, iz) = (c.e, c.g, c.a, c.iy, c.iz);
    let z = D::c(0.0);
    if t == Theory::Linear {
        return [u1.scale(e * a), z, z, v2.scale(e * iz), z, w2.scale(e * iy), z, g1.scale(g * (iy + iz))];
    }
    let p = u1.add(D::c(1.0));
    let ip = p.recip();
    let ip2 = ip.mul(ip);
    let ip3 = ip2.mul(ip);
    let n_u1 = u1.scale(e * a).sub(v2.mul(v2).scale(e * iz).add(w2.mul(w2).scale(e * iy)).mul(ip3));
    let mut n_v1 = u2.mul(v2).mul(ip3).scale(-e * iz);
    let n_v2 = v2.mul(ip2).scale(e * iz);
    let mut n_w1 = u2.mul(w2).mul(ip3).scale(-e * iy).add(g1.mul(v2).mul(ip2).scale(g * (iy + iz)));
    let n_w2 = w2.mul(ip2).scale(e * iy);
    let n_g0 = v2.mul(w2).mul(ip2).scale(e * (iz - iy));
    let n_g1 = g1.scale(g * (iy + iz));
    if t == Theory::Enhanced {
        n_v1 = n_v1.sub(g1.mul(w2).mul(ip2).scale((e - g) * iy));
        n_w1 = n_w1.add(g1.mul(v2).mul(ip2).scale((e - g) * iz));
    }
    [n_u1, z, n_v1, n_v2, n_w1, n_w2, n_g0, n_g1]
}

/// Dense row-major pattern of an `n x n` tangent.
pub const fn dense<const M: usize>(n: usize) -> [(u8, u8); M] {
    let mut out = [(0u8, 0u8); M];
    let mut i = 0;
    while i < M {
        out[i] = ((i / n) as u8, (i % n) as u8);
        i += 1;
    }
    out
}

/// Stress and (dense) tangent; `n = 8` (3d) or `n = 4` (planar: u1, u2, v1, v2).
pub fn eval(t: Theory, q: &[f64], c: &SectionConstants, n: &mut [f64], tan: Option<&mut [f64]>) {
    let nj = n.len();
    let mut qq = [D::c(0.0); 8];
    for (i, x) in q.iter().enumerate() {
        qq[i] = D::var(*x, i);
    }
    let s = stress3(t, &qq, c);
    for j in 0..nj {
        n[j] = s[j].v;
    }
    if let Some(tan) = tan {
        for j in 0..nj {
            for k in 0..nj {
                tan[j * nj + k] = s[j].d[k];
            }
        }
    }
}

/// Placeholder inertia (3d jets `u, v, w, u1, v1, w1, g0`; planar `u, v, u1, v1`):
/// translational `rho A` and linear rotary inertia `rho I v1_tt / p^2`, torsion `rho (Iy+Iz) g0_tt`.
/// Mass pattern: the diagonal listed in the variant; stiffness pattern: `(rot, u1)`.
pub fn inertia(planar: bool, qd: &[f64], qa: &[f64], c: &SectionConstants, f: &mut [f64], mass: &mut [f64], stiff: &mut [f64]) {
    let r = c.rho;
    if planar {
        let p = 1.0 + qd[2];
        let m = [r * c.a, r * c.a, 0.0, r * c.iz / (p * p)];
        for i in 0..4 {
            f[i] = m[i] * qa[i];
        }
        mass.copy_from_slice(&[m[0], m[1], m[3]]);
        stiff[0] = -2.0 * r * c.iz * qa[3] / (p * p * p);
    } else {
        let p = 1.0 + qd[3];
        let m = [r * c.a, r * c.a, r * c.a, 0.0, r * c.iz / (p * p), r * c.iy / (p * p), r * (c.iy + c.iz)];
        for i in 0..7 {
            f[i] = m[i] * qa[i];
        }
        mass.copy_from_slice(&[m[0], m[1], m[2], m[4], m[5], m[6]]);
        stiff[0] = -2.0 * r * c.iz * qa[4] / (p * p * p);
        stiff[1] = -2.0 * r * c.iy * qa[5] / (p * p * p);
    }
}
