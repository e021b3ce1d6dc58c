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

/// The low parts of a compensated tangent (`enbeam::assembly::Discretization::
/// assemble_compensated`): f32 multiples of a power-of-two `scale`, the low part of entry `i`
/// being `values[i] as f64 * scale`. Each low part is the sum of a few TwoSum errors, each at
/// most half an ulp of its entry, so it needs no more than f32's 24 bits (6e-8 of itself,
/// about `eps^2 / 10^8` of the entry) and half the memory traffic of f64; the scale, fixed
/// before the assembly from the section's stiffnesses, keeps them inside f32's exponent range.
pub struct LowParts<'a> {
    /// The scaled low parts, one per value of the tangent's pattern.
    pub values: &'a mut [f32],
    /// The power of two they are multiples of.
    pub scale: f64,
}

/// `vals[i] += x`, compensated where `lo` is given: `vals[i]` gets the rounded sum (the same
/// bits as without), its rounding error in units of the low parts' scale is added to the low
/// part `i` (TwoSum; [`LowParts`]).
#[inline(always)]
pub fn add_at(vals: &mut [f64], lo: Option<&mut LowParts<'_>>, i: usize, x: f64) {
    match lo {
        None => vals[i] += x,
        Some(l) => {
            let (s, e) = two_sum(vals[i], x);
            vals[i] = s;
            // The scale is a power of two: the division is exact (unless it underflows).
            l.values[i] += (e / l.scale) as f32;
        }
    }
}
