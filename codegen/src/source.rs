//! What a kernel computes, as CAS expressions: the stresses of a derived weak form, their
//! tangent, and (dynamic variants) the inertia forces with their mass, gyroscopic and
//! inertia-stiffness derivatives, each sparse output with its structural pattern.

use crate::beam::{self, Fields, Theory};
use crate::Error;
use enbeam_derive::cas::eval::{zero_test, ZeroTest};
use enbeam_derive::cas::print::text::text;
use enbeam_derive::cas::{Expr, Symbol};

/// One kernel variant: `theory x fields x inertia`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Variant {
    /// The ordering of variation and substitution.
    pub theory: Theory,
    /// The active fields.
    pub fields: Fields,
    /// Whether the kernel provides inertia.
    pub dynamic: bool,
}

impl Variant {
    /// `{theory}_{3d|planar}_{static|dynamic}`.
    pub fn name(&self) -> String {
        format!(
            "{}_{}_{}",
            self.theory.name(),
            self.fields.name(),
            if self.dynamic { "dynamic" } else { "static" }
        )
    }
}

/// Every theory, in canonical order.
pub const THEORIES: [Theory; 5] = [
    Theory::Enhanced,
    Theory::Naive,
    Theory::Linear,
    Theory::Exact,
    Theory::Rod,
];
/// Every field set, in canonical order.
pub const FIELDS: [Fields; 2] = [Fields::Spatial, Fields::Planar];

/// Stress jets of a field set, in kernel order (see `numerics/kernel.rs`).
pub fn stress_jets(f: Fields) -> &'static [&'static str] {
    match f {
        Fields::Spatial => &["u1", "u2", "v1", "v2", "w1", "w2", "g0", "g1"],
        Fields::Planar => &["u1", "u2", "v1", "v2"],
    }
}

/// Inertia jets of a field set, in kernel order (see `numerics/kernel.rs`).
pub fn inertia_jets(f: Fields) -> &'static [&'static str] {
    match f {
        Fields::Spatial => &["u", "v", "w", "u1", "v1", "w1", "g0"],
        Fields::Planar => &["u", "v", "u1", "v1"],
    }
}

/// The symbol a jet value is read from: `u1` enters the expressions through `p = 1 + u1`.
pub fn jet_symbol(name: &str) -> Symbol {
    if name == "u1" {
        Symbol::positive("p")
    } else {
        Symbol::new(name)
    }
}

/// A sparse output: values on a `(row, col)` pattern, row-major.
#[derive(Clone, Debug, Default)]
pub struct Sparse {
    /// Structural non-zeros `(row, col)`.
    pub pattern: Vec<(u8, u8)>,
    /// The expression of each structural non-zero.
    pub exprs: Vec<Expr>,
}

/// Everything a kernel computes, symbolically.
#[derive(Clone, Debug)]
pub struct KernelSource {
    /// The variant.
    pub variant: Variant,
    /// Stress jet names, in input order.
    pub jets: Vec<&'static str>,
    /// `N_j`, one per stress jet.
    pub stress: Vec<Expr>,
    /// `dN_j / d jet_k`.
    pub tangent: Sparse,
    /// Inertia jet names (empty for static variants).
    pub inertia_jets: Vec<&'static str>,
    /// `F_j(qd, qv, qa)`, one per inertia jet.
    pub inertia: Vec<Expr>,
    /// `dF_j / d qa_k`.
    pub mass: Sparse,
    /// `dF_j / d qv_k`.
    pub gyro: Sparse,
    /// `dF_j / d qd_k`.
    pub stiffness: Sparse,
    /// FNV-1a 64 of the text of every derived expression (stresses, then inertia).
    pub source_hash: String,
}

/// `e` in `f64` at a fixed pseudo-random point (every symbol gets a value in `[0.3, 1.3)`
/// from a hash of its name), or `None` where that point is outside its domain.
pub fn probe(e: Expr) -> Option<f64> {
    let env = |s: Symbol| {
        let h = fnv1a(s.name().as_bytes(), 0xcbf2_9ce4_8422_2325);
        Some(0.3 + (h >> 11) as f64 / (1u64 << 53) as f64)
    };
    enbeam_derive::cas::eval::eval_f64(e, &env)
        .ok()
        .filter(|x| x.is_finite())
}

/// Whether `e` is identically zero: structurally, or by the CAS's zero test. A cheap
/// numeric probe first settles the (usual) case of a clearly non-zero value.
pub fn is_zero(e: Expr) -> Result<bool, Error> {
    if e.is_zero() {
        return Ok(true);
    }
    if let Some(x) = probe(e) {
        if x.abs() > 1e-9 {
            return Ok(false);
        }
    }
    Ok(zero_test(e, 3).map_err(|x| Error::Cas(x.to_string()))? == ZeroTest::Zero)
}

/// The Jacobian of `rows` with respect to `cols`, keeping only entries that are not
/// identically zero.
pub fn jacobian(rows: &[Expr], cols: &[Symbol]) -> Result<Sparse, Error> {
    let mut out = Sparse::default();
    for (j, &f) in rows.iter().enumerate() {
        for (k, &s) in cols.iter().enumerate() {
            let d = f.diff(s);
            d.check().map_err(|x| Error::Cas(x.to_string()))?;
            if !is_zero(d)? {
                out.pattern.push((j as u8, k as u8));
                out.exprs.push(d);
            }
        }
    }
    Ok(out)
}

fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// A deterministic hash of named expressions' text.
pub fn source_hash(named: &[(&str, Expr)]) -> String {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for (n, e) in named {
        h = fnv1a(n.as_bytes(), h);
        h = fnv1a(b"=", h);
        h = fnv1a(text(*e).as_bytes(), h);
        h = fnv1a(b"\n", h);
    }
    format!("{h:016x}")
}

/// A derived weak form, reduced to the expressions codegen needs (derive once per
/// `theory x fields`; static and dynamic variants share it).
#[derive(Clone, Debug)]
pub struct Derived {
    /// Stresses in kernel order.
    pub stress: Vec<Expr>,
    /// Inertia forces in kernel order.
    pub inertia: Vec<Expr>,
    /// The tangent of the stresses.
    pub tangent: Sparse,
}

/// Run the derivation for `theory x fields` and check its jets against the calling convention.
pub fn derive(theory: Theory, fields: Fields) -> Result<Derived, Error> {
    let wf = beam::weak_form(theory, fields).map_err(|e| Error::Derive(e.to_string()))?;
    let names: Vec<String> = wf.stresses.iter().map(|(j, _)| j.name()).collect();
    if names != stress_jets(fields) {
        return Err(Error::Convention(format!(
            "{}_{}: stress jets {names:?}, expected {:?}",
            theory.name(),
            fields.name(),
            stress_jets(fields)
        )));
    }
    let inames: Vec<String> = wf.inertia.iter().map(|(j, _)| j.name()).collect();
    if !inames.is_empty() && inames != inertia_jets(fields) {
        return Err(Error::Convention(format!(
            "{}_{}: inertia jets {inames:?}, expected {:?}",
            theory.name(),
            fields.name(),
            inertia_jets(fields)
        )));
    }
    let stress: Vec<Expr> = wf.stresses.iter().map(|(_, e)| *e).collect();
    let syms: Vec<Symbol> = stress_jets(fields).iter().map(|n| jet_symbol(n)).collect();
    let tangent = jacobian(&stress, &syms)?;
    Ok(Derived {
        stress,
        inertia: wf.inertia.iter().map(|(_, e)| *e).collect(),
        tangent,
    })
}

impl KernelSource {
    /// Build the kernel's expressions from a derived weak form.
    pub fn new(variant: Variant, d: &Derived) -> Result<KernelSource, Error> {
        let jets = stress_jets(variant.fields).to_vec();
        let tangent = d.tangent.clone();
        let mut named: Vec<(&str, Expr)> =
            jets.iter().copied().zip(d.stress.iter().copied()).collect();
        let (mut ij, mut inertia) = (Vec::new(), Vec::new());
        let (mut mass, mut gyro, mut stiffness) = Default::default();
        if variant.dynamic {
            if d.inertia.is_empty() {
                return Err(Error::Convention(format!(
                    "{}: the derivation gives no inertia",
                    variant.name()
                )));
            }
            ij = inertia_jets(variant.fields).to_vec();
            inertia = d.inertia.clone();
            let qd: Vec<Symbol> = ij.iter().map(|n| jet_symbol(n)).collect();
            let qv: Vec<Symbol> = ij.iter().map(|n| Symbol::new(&format!("{n}_t"))).collect();
            let qa: Vec<Symbol> = ij.iter().map(|n| Symbol::new(&format!("{n}_tt"))).collect();
            mass = jacobian(&inertia, &qa)?;
            gyro = jacobian(&inertia, &qv)?;
            stiffness = jacobian(&inertia, &qd)?;
            named.extend(ij.iter().copied().zip(inertia.iter().copied()));
        }
        Ok(KernelSource {
            variant,
            jets,
            stress: d.stress.clone(),
            tangent,
            inertia_jets: ij,
            inertia,
            mass,
            gyro,
            stiffness,
            source_hash: source_hash(&named),
        })
    }

    /// Whether `self` and `other` compute the same functions (handle equality, then the
    /// zero test of the differences).
    pub fn same_as(&self, other: &KernelSource) -> Result<bool, Error> {
        if self.variant.fields != other.variant.fields
            || self.variant.dynamic != other.variant.dynamic
            || self.stress.len() != other.stress.len()
            || self.inertia.len() != other.inertia.len()
        {
            return Ok(false);
        }
        let pairs = self
            .stress
            .iter()
            .zip(&other.stress)
            .chain(self.inertia.iter().zip(&other.inertia));
        for (&a, &b) in pairs {
            if a == b {
                continue;
            }
            if let (Some(x), Some(y)) = (probe(a), probe(b)) {
                if (x - y).abs() > 1e-9 * (1.0 + x.abs().max(y.abs())) {
                    return Ok(false);
                }
            }
            if !is_zero(a - b)? {
                return Ok(false);
            }
        }
        Ok(true)
    }
}
