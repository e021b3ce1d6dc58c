//! Error-free transformations of f64 arithmetic (Knuth's TwoSum, TwoProduct by a fused
//! multiply-add; Ogita, Rump & Oishi, "Accurate sum and dot product", SIAM J. Sci. Comput.
//! 26, 2005): the building blocks of the double-double residual of the refinement
//! (`enbeam::solve::newton`) and of the compensated tangent scatter of the element loops
//! ([`crate::element_loop`], `enbeam::assembly::Discretization::assemble_compensated`).
//! Written here: two three-line functions, which no crate of the dependency tree exports.

/// `a + b = s + e` exactly (Knuth's TwoSum), `s` the rounded sum.
#[inline(always)]
pub fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `a b = p + e` exactly (TwoProduct by `mul_add`), `p` the rounded product. Exact where
/// `mul_add` is a fused multiply-add (hardware FMA, or the correctly rounded software one).
#[inline(always)]
pub fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// `v += x`, compensated where `lo` is given: `v` gets the rounded sum (the same bits as
/// without), its rounding error is added to `lo` (TwoSum), so `v + lo` keeps the exact sum
/// of everything added (the tangent scatter of the element loops).
#[inline(always)]
pub fn add_compensated(v: &mut f64, lo: Option<&mut f64>, x: f64) {
    match lo {
        None => *v += x,
        Some(l) => {
            let (s, e) = two_sum(*v, x);
            *v = s;
            *l += e;
        }
    }
}
