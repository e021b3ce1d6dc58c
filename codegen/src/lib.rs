//! enbeam-codegen: lowers derived weak forms to straight-line Rust kernels.
//!
//! Pipeline per variant of `kernels.toml` ([`Config`]): derive the weak form
//! ([`source::derive`]), build the kernel's expressions with their sparse derivatives
//! ([`source::KernelSource`]), lower them to optimised straight-line programs
//! ([`lower`]), emit Rust ([`emit`], [`kernel_file`]). [`generate`] does all variants and
//! returns the files of `generated/` as bytes; `build.rs` writes those that changed, and the
//! freshness test compares them with the committed ones.

pub mod emit;
pub mod loads;
pub mod lower;
pub mod source;

/// The derivation API this crate is written against.
pub use enbeam_derive::beam;

use beam::{Fields, Theory};
use emit::{Names, Param, Role};
use lower::{Binding, Builder, Counts, Input, Program};
use proc_macro2::{Literal, TokenStream};
use quote::quote;
use source::{jet_symbol, Derived, KernelSource, Sparse, Variant, FIELDS, THEORIES};
use std::time::Instant;

/// Errors of code generation.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The derivation failed.
    #[error("derivation: {0}")]
    Derive(String),
    /// A CAS operation failed.
    #[error("CAS: {0}")]
    Cas(String),
    /// The derived expressions do not fit the kernel calling convention.
    #[error("calling convention: {0}")]
    Convention(String),
    /// Emission or formatting failed.
    #[error("emit: {0}")]
    Emit(String),
    /// `kernels.toml` is invalid.
    #[error("kernels.toml: {0}")]
    Config(String),
}

/// The variants to emit, from `kernels.toml`.
#[derive(Clone, Debug)]
pub struct Config {
    /// Variants in canonical order (theory, fields, inertia).
    pub variants: Vec<Variant>,
    /// Variants of the product left out, with the reason given.
    pub excluded: Vec<(String, String)>,
}

fn theory_of(name: &str) -> Option<Theory> {
    THEORIES.into_iter().find(|t| t.name() == name)
}

fn fields_of(name: &str) -> Option<Fields> {
    FIELDS.into_iter().find(|f| f.name() == name)
}

impl Config {
    /// Parse `kernels.toml`: `theories`, `fields`, `inertia` lists under `[kernels]`, and an
    /// optional `[exclude]` table `variant_name = "reason"`.
    pub fn parse(text: &str) -> Result<Config, Error> {
        let table: toml::Table = text.parse().map_err(|e| Error::Config(format!("{e}")))?;
        let k = table
            .get("kernels")
            .and_then(|v| v.as_table())
            .ok_or_else(|| Error::Config("missing table [kernels]".into()))?;
        let list = |key: &str| -> Result<Vec<String>, Error> {
            k.get(key)
                .and_then(|v| v.as_array())
                .ok_or_else(|| Error::Config(format!("[kernels].{key}: expected a list")))?
                .iter()
                .map(|x| {
                    x.as_str()
                        .map(str::to_string)
                        .ok_or_else(|| Error::Config(format!("[kernels].{key}: expected strings")))
                })
                .collect()
        };
        let theories = list("theories")?;
        let fields = list("fields")?;
        let inertia = list("inertia")?;
        for t in &theories {
            theory_of(t).ok_or_else(|| {
                Error::Config(format!(
                    "[kernels].theories: unknown theory `{t}` (enhanced, naive, linear, exact, rod)"
                ))
            })?;
        }
        for f in &fields {
            fields_of(f).ok_or_else(|| {
                Error::Config(format!(
                    "[kernels].fields: unknown field set `{f}` (3d, planar)"
                ))
            })?;
        }
        for i in &inertia {
            if i != "static" && i != "dynamic" {
                return Err(Error::Config(format!(
                    "[kernels].inertia: unknown `{i}` (static, dynamic)"
                )));
            }
        }
        let mut excluded = Vec::new();
        if let Some(ex) = table.get("exclude") {
            let ex = ex
                .as_table()
                .ok_or_else(|| Error::Config("[exclude]: expected a table".into()))?;
            for (name, why) in ex {
                let why = why.as_str().ok_or_else(|| {
                    Error::Config(format!("[exclude].{name}: expected a reason string"))
                })?;
                excluded.push((name.clone(), why.to_string()));
            }
        }
        let mut variants = Vec::new();
        for t in THEORIES {
            if !theories.iter().any(|x| x == t.name()) {
                continue;
            }
            for f in FIELDS {
                if !fields.iter().any(|x| x == f.name()) {
                    continue;
                }
                for dynamic in [false, true] {
                    let key = if dynamic { "dynamic" } else { "static" };
                    if !inertia.iter().any(|x| x == key) {
                        continue;
                    }
                    let v = Variant {
                        theory: t,
                        fields: f,
                        dynamic,
                    };
                    if excluded.iter().all(|(n, _)| *n != v.name()) {
                        variants.push(v);
                    }
                }
            }
        }
        for (n, _) in &excluded {
            let known = THEORIES.iter().any(|t| {
                FIELDS.iter().any(|f| {
                    [false, true].iter().any(|&d| {
                        Variant {
                            theory: *t,
                            fields: *f,
                            dynamic: d,
                        }
                        .name()
                            == *n
                    })
                })
            });
            if !known {
                return Err(Error::Config(format!("[exclude]: unknown variant `{n}`")));
            }
        }
        Ok(Config { variants, excluded })
    }
}

/// The programs and figures of one emitted kernel.
#[derive(Clone, Debug)]
pub struct Kernel {
    /// The expressions.
    pub source: KernelSource,
    /// Other variant names that resolve to this kernel.
    pub aliases: Vec<String>,
    /// `section_block(c)`: the section-constant products the point programs read
    /// (output `b`, see [`lower::split_section`]), computed once per section.
    pub section: Program,
    /// `stress_block(q, b, n)`: the point program of `stress`.
    pub stress: Program,
    /// `stress_tangent_block(q, b, n, t)`: the point program of `stress_tangent`.
    pub stress_tangent: Program,
    /// `inertia(qd, qv, qa, c, f, mass, gyro, stiffness)` (dynamic variants).
    pub inertia: Option<Program>,
    /// Counts before optimisation: stress, stress + tangent, inertia.
    pub before: [Counts; 3],
    /// Counts after optimisation: stress, stress + tangent (the point calls `*_block`, the
    /// section block excluded), inertia.
    pub after: [Counts; 3],
    /// Counts of the section block (once per section, shared by both point calls).
    pub section_counts: Counts,
    /// Seconds spent lowering and emitting this kernel.
    pub emit_seconds: f64,
    /// The emitted kernel whose identical `stress` and `stress_tangent` this file re-exports
    /// instead of emitting them again (a dynamic variant and its static sibling).
    pub stress_from: Option<String>,
    /// The emitted kernel of another theory (same fields) whose identical inertia this file
    /// re-exports instead of emitting it again (the rod's and the exact theory's: both take
    /// the exact `Omega` with nothing substituted).
    pub inertia_from: Option<String>,
}

fn section_bindings() -> Vec<(enbeam_derive::cas::Symbol, Binding)> {
    [
        ("E", "e"),
        ("G", "g"),
        ("A", "a"),
        ("Iy", "iy"),
        ("Iz", "iz"),
        ("rho", "rho"),
    ]
    .into_iter()
    .map(|(s, f)| {
        (
            enbeam_derive::cas::Symbol::new(s),
            Binding::Input(Input::Section(f)),
        )
    })
    .collect()
}

fn stress_bindings(jets: &[&str]) -> Vec<(enbeam_derive::cas::Symbol, Binding)> {
    let mut b = section_bindings();
    b.extend(jet_bindings(jets));
    b
}

/// The jets `q[k]` (`u1` read as `p = 1 + q[k]`).
fn jet_bindings(jets: &[&str]) -> Vec<(enbeam_derive::cas::Symbol, Binding)> {
    let mut b = Vec::with_capacity(jets.len());
    for (k, n) in jets.iter().enumerate() {
        let i = Input::Q(k as u8);
        b.push((
            jet_symbol(n),
            if *n == "u1" {
                Binding::OnePlus(i)
            } else {
                Binding::Input(i)
            },
        ));
    }
    b
}

fn inertia_bindings(jets: &[&str]) -> Vec<(enbeam_derive::cas::Symbol, Binding)> {
    let mut b = section_bindings();
    for (k, n) in jets.iter().enumerate() {
        let k = k as u8;
        b.push((
            jet_symbol(n),
            if *n == "u1" {
                Binding::OnePlus(Input::Qd(k))
            } else {
                Binding::Input(Input::Qd(k))
            },
        ));
        b.push((
            enbeam_derive::cas::Symbol::new(&format!("{n}_t")),
            Binding::Input(Input::Qv(k)),
        ));
        b.push((
            enbeam_derive::cas::Symbol::new(&format!("{n}_tt")),
            Binding::Input(Input::Qa(k)),
        ));
    }
    b
}

fn program(
    bindings: &[(enbeam_derive::cas::Symbol, Binding)],
    outputs: &[(&'static str, &[enbeam_derive::cas::Expr])],
) -> Result<Program, Error> {
    let mut b = Builder::new(bindings);
    for (name, exprs) in outputs {
        b.output(name, exprs)?;
    }
    Ok(b.finish())
}

impl Kernel {
    /// Lower the kernel's expressions.
    pub fn build(source: KernelSource, aliases: Vec<String>) -> Result<Kernel, Error> {
        Self::build_with(source, aliases, None)
    }

    /// [`Kernel::build`], reusing the stress programs of a kernel of the same derivation.
    pub fn build_with(
        source: KernelSource,
        aliases: Vec<String>,
        same_stress: Option<&Kernel>,
    ) -> Result<Kernel, Error> {
        let t0 = Instant::now();
        let (section, stress, stress_tangent) = match same_stress {
            Some(k) => (
                k.section.clone(),
                k.stress.clone(),
                k.stress_tangent.clone(),
            ),
            None => {
                let sb = stress_bindings(&source.jets);
                let s = program(&sb, &[("n", &source.stress)])?;
                let st = program(&sb, &[("n", &source.stress), ("t", &source.tangent.exprs)])?;
                let (section, mut points) = lower::split_section(&[&s, &st]);
                let st = points.pop().expect("two programs in, two out");
                let s = points.pop().expect("two programs in, two out");
                (section, s, st)
            }
        };
        let mut st_exprs = source.stress.clone();
        st_exprs.extend(&source.tangent.exprs);
        let mut before = [
            lower::naive_counts(&source.stress),
            lower::naive_counts(&st_exprs),
            Counts::default(),
        ];
        let mut after = [stress.counts(), stress_tangent.counts(), Counts::default()];
        let section_counts = section.counts();
        let inertia = if source.variant.dynamic {
            let ib = inertia_bindings(&source.inertia_jets);
            let p = program(
                &ib,
                &[
                    ("f", &source.inertia),
                    ("mass", &source.mass.exprs),
                    ("gyro", &source.gyro.exprs),
                    ("stiffness", &source.stiffness.exprs),
                ],
            )?;
            let mut all = source.inertia.clone();
            all.extend(&source.mass.exprs);
            all.extend(&source.gyro.exprs);
            all.extend(&source.stiffness.exprs);
            before[2] = lower::naive_counts(&all);
            after[2] = p.counts();
            Some(p)
        } else {
            None
        };
        Ok(Kernel {
            source,
            aliases,
            section,
            section_counts,
            stress,
            stress_tangent,
            inertia,
            before,
            after,
            emit_seconds: t0.elapsed().as_secs_f64(),
            stress_from: None,
            inertia_from: None,
        })
    }

    /// The variant name.
    pub fn name(&self) -> String {
        self.source.variant.name()
    }
}

fn counts_text(c: &Counts) -> String {
    format!(
        "{} = {} + {} + {} + {} + {}",
        c.total(),
        c.adds,
        c.muls,
        c.divs,
        c.sqrts,
        c.transcendental
    )
}

fn counts_tokens(c: &Counts) -> TokenStream {
    let (a, m, d, s, t) = (c.adds, c.muls, c.divs, c.sqrts, c.transcendental);
    quote!(OpCounts { adds: #a, muls: #m, divs: #d, sqrts: #s, transcendental: #t })
}

fn pattern_tokens(s: &Sparse) -> TokenStream {
    let es = s.pattern.iter().map(|(j, k)| {
        let (j, k) = (Literal::u8_unsuffixed(*j), Literal::u8_unsuffixed(*k));
        quote!((#j, #k))
    });
    quote!([#(#es),*])
}

fn arr(n: usize) -> TokenStream {
    let n = Literal::usize_unsuffixed(n);
    quote!([f64; #n])
}

/// The Rust source of one kernel file (`generated/kernels/<variant>.rs`).
pub fn kernel_file(k: &Kernel) -> Result<String, Error> {
    let src = &k.source;
    let v = src.variant;
    let name = v.name();
    let nj = src.jets.len();
    let ni = src.inertia_jets.len();
    let names = Names {
        jets: &src.jets,
        inertia: &src.inertia_jets,
    };
    // Header.
    let mut ctx = tera::Context::new();
    ctx.insert("name", &name);
    ctx.insert("theory", v.theory.name());
    ctx.insert("fields", v.fields.name());
    ctx.insert("dynamic", &v.dynamic);
    ctx.insert("aliases", &k.aliases);
    ctx.insert("hash", &src.source_hash);
    let mut rows = vec![
        (
            "stress (point call `stress_block`)".to_string(),
            counts_text(&k.before[0]),
            counts_text(&k.after[0]),
        ),
        (
            "stress + tangent (point call `stress_tangent_block`)".to_string(),
            counts_text(&k.before[1]),
            counts_text(&k.after[1]),
        ),
        (
            "section block (`section_block`, once per section)".to_string(),
            "-".to_string(),
            counts_text(&k.section_counts),
        ),
    ];
    if v.dynamic {
        rows.push((
            "inertia".into(),
            counts_text(&k.before[2]),
            counts_text(&k.after[2]),
        ));
    }
    ctx.insert("rows", &rows);
    ctx.insert("tangent_nnz", &src.tangent.pattern.len());
    ctx.insert("tangent_dense", &(nj * nj));
    ctx.insert("mass_nnz", &src.mass.pattern.len());
    ctx.insert("gyro_nnz", &src.gyro.pattern.len());
    ctx.insert("stiffness_nnz", &src.stiffness.pattern.len());
    ctx.insert("inertia_dense", &(ni * ni));
    let header = tera::Tera::one_off(include_str!("../templates/kernel_header.tera"), &ctx, false)
        .map_err(|e| Error::Emit(format!("header template: {e:?}")))?;

    // Functions.
    let (qa, sec) = (arr(nj), quote!(&SectionConstants));
    let q_param = || Param {
        name: "q",
        ty: quote!(&#qa),
        role: Role::Q,
    };
    let c_param = || Param {
        name: "c",
        ty: sec.clone(),
        role: Role::Section,
    };
    let nt = src.tangent.pattern.len();
    let (n_ty, t_ty) = (arr(nj), arr(nt));
    let nb = k.section.outputs.first().map_or(0, |o| o.values.len());
    let b_ty = arr(nb);
    let b_param = || Param {
        name: "b",
        ty: quote!(&#b_ty),
        role: Role::Block,
    };
    let n_param = || Param {
        name: "n",
        ty: quote!(&mut #n_ty),
        role: Role::Out,
    };
    let t_param = || Param {
        name: "t",
        ty: quote!(&mut #t_ty),
        role: Role::Out,
    };
    let section_fn = emit::returning_function(
        "section_block",
        " The section-constant products the point calls read (`b[i]`): computed once per \
         section.",
        &[c_param()],
        &k.section,
        &names,
        quote!([f64; N_SECTION]),
    )?;
    let stress_block_fn = emit::function(
        "stress_block",
        " `n[j] = N_j(q)`: the generalised stresses, from the section block `b = section_block(c)`.",
        &[q_param(), b_param(), n_param()],
        &k.stress,
        &names,
        false,
    )?;
    let st_block_fn = emit::function(
        "stress_tangent_block",
        " `n[j] = N_j(q)` and `t[i] = dN_j/dq_k` at `TANGENT_PATTERN[i] = (j, k)`, from the \
         section block `b = section_block(c)`.",
        &[q_param(), b_param(), n_param(), t_param()],
        &k.stress_tangent,
        &names,
        false,
    )?;
    let nb_lit = Literal::usize_unsuffixed(nb);
    let stress_items = quote! {
        /// Number of slots of the section block.
        pub const N_SECTION: usize = #nb_lit;
        #section_fn
        #stress_block_fn
        #st_block_fn
        /// `n[j] = N_j(q)`: the generalised stresses.
        #[inline]
        pub fn stress(q: &#qa, c: &SectionConstants, n: &mut #n_ty) {
            stress_block(q, &section_block(c), n)
        }
        /// `n[j] = N_j(q)` and `t[i] = dN_j/dq_k` at `TANGENT_PATTERN[i] = (j, k)`.
        #[inline]
        pub fn stress_tangent(q: &#qa, c: &SectionConstants, n: &mut #n_ty, t: &mut #t_ty) {
            stress_tangent_block(q, &section_block(c), n, t)
        }
    };
    // A sibling with the same derivation already emits these functions: re-export them.
    let stress_items = match &k.stress_from {
        Some(sibling) => {
            let m = proc_macro2::Ident::new(sibling, proc_macro2::Span::call_site());
            quote! {
                pub use super::#m::{
                    section_block, stress, stress_block, stress_tangent, stress_tangent_block,
                    N_SECTION,
                };
            }
        }
        None => stress_items,
    };
    let tp = pattern_tokens(&src.tangent);
    let nt_lit = Literal::usize_unsuffixed(nt);
    let nj_lit = Literal::usize_unsuffixed(nj);
    let jets = src.jets.iter();
    let ijets = src.inertia_jets.iter();
    let aliases = k.aliases.iter();
    let (theory, fields, dynamic) = (v.theory.name(), v.fields.name(), v.dynamic);
    let (before, after) = (counts_tokens(&k.before[1]), counts_tokens(&k.after[1]));
    let hash = &src.source_hash;
    let mut inertia_items = quote!();
    let mut inertia_impl = quote!();
    let (mp, gp, sp) = if let Some(prog) = &k.inertia {
        let (nm, ng, ns) = (
            src.mass.pattern.len(),
            src.gyro.pattern.len(),
            src.stiffness.pattern.len(),
        );
        let (ia, ma, ga, sa) = (arr(ni), arr(nm), arr(ng), arr(ns));
        let f = emit::function(
            "inertia",
            " Inertia forces `f[j] = F_j(qd, qv, qa)` and their derivatives on `MASS_PATTERN` \
             (`dF/dqa`), `GYRO_PATTERN` (`dF/dqv`) and `STIFFNESS_PATTERN` (`dF/dqd`).",
            &[
                Param {
                    name: "qd",
                    ty: quote!(&#ia),
                    role: Role::Qd,
                },
                Param {
                    name: "qv",
                    ty: quote!(&#ia),
                    role: Role::Qv,
                },
                Param {
                    name: "qa",
                    ty: quote!(&#ia),
                    role: Role::Qa,
                },
                c_param(),
                Param {
                    name: "f",
                    ty: quote!(&mut #ia),
                    role: Role::Out,
                },
                Param {
                    name: "mass",
                    ty: quote!(&mut #ma),
                    role: Role::Out,
                },
                Param {
                    name: "gyro",
                    ty: quote!(&mut #ga),
                    role: Role::Out,
                },
                Param {
                    name: "stiffness",
                    ty: quote!(&mut #sa),
                    role: Role::Out,
                },
            ],
            prog,
            &names,
            true,
        )?;
        let (mpt, gpt, spt) = (
            pattern_tokens(&src.mass),
            pattern_tokens(&src.gyro),
            pattern_tokens(&src.stiffness),
        );
        let (nml, ngl, nsl, nil) = (
            Literal::usize_unsuffixed(nm),
            Literal::usize_unsuffixed(ng),
            Literal::usize_unsuffixed(ns),
            Literal::usize_unsuffixed(ni),
        );
        inertia_items = quote! {
            /// Number of inertia jets.
            pub const N_INERTIA_JETS: usize = #nil;
            /// Structural non-zeros `(j, k)` of `dF_j / d qa_k`.
            pub const MASS_PATTERN: [(u8, u8); #nml] = #mpt;
            /// Structural non-zeros `(j, k)` of `dF_j / d qv_k`.
            pub const GYRO_PATTERN: [(u8, u8); #ngl] = #gpt;
            /// Structural non-zeros `(j, k)` of `dF_j / d qd_k`.
            pub const STIFFNESS_PATTERN: [(u8, u8); #nsl] = #spt;
            #f
        };
        inertia_impl = quote! {
            fn inertia(
                &self,
                qd: &[f64],
                qv: &[f64],
                qa: &[f64],
                c: &SectionConstants,
                f: &mut [f64],
                mass: &mut [f64],
                gyro: &mut [f64],
                stiffness: &mut [f64],
            ) {
                inertia(
                    qd.try_into().expect("qd: one value per inertia jet"),
                    qv.try_into().expect("qv: one value per inertia jet"),
                    qa.try_into().expect("qa: one value per inertia jet"),
                    c,
                    f.try_into().expect("f: one value per inertia jet"),
                    mass.try_into().expect("mass: one value per MASS_PATTERN entry"),
                    gyro.try_into().expect("gyro: one value per GYRO_PATTERN entry"),
                    stiffness.try_into().expect("stiffness: one value per STIFFNESS_PATTERN entry"),
                )
            }
        };
        (
            quote!(&MASS_PATTERN),
            quote!(&GYRO_PATTERN),
            quote!(&STIFFNESS_PATTERN),
        )
    } else {
        (quote!(&[]), quote!(&[]), quote!(&[]))
    };
    // Another theory's kernel already emits this identical inertia: re-export it.
    if let Some(sibling) = &k.inertia_from {
        let m = proc_macro2::Ident::new(sibling, proc_macro2::Span::call_site());
        inertia_items = quote! {
            pub use super::#m::{inertia, GYRO_PATTERN, MASS_PATTERN, N_INERTIA_JETS, STIFFNESS_PATTERN};
        };
    }
    let tokens = quote! {
        use crate::kernel::{KernelInfo, OpCounts, PointKernel, SectionConstants};

        /// Number of stress jets.
        pub const N_JETS: usize = #nj_lit;
        /// Structural non-zeros `(j, k)` of `dN_j / d jet_k`, row-major.
        pub const TANGENT_PATTERN: [(u8, u8); #nt_lit] = #tp;
        #inertia_items

        /// The variant's static description.
        pub static INFO: KernelInfo = KernelInfo {
            name: #name,
            theory: #theory,
            fields: #fields,
            dynamic: #dynamic,
            aliases: &[#(#aliases),*],
            jets: &[#(#jets),*],
            tangent_pattern: &TANGENT_PATTERN,
            inertia_jets: &[#(#ijets),*],
            mass_pattern: #mp,
            gyro_pattern: #gp,
            inertia_stiffness_pattern: #sp,
            ops_before: #before,
            ops_after: #after,
            source_hash: #hash,
        };

        #stress_items

        /// The kernel as a [`PointKernel`].
        pub struct Kernel;

        impl PointKernel for Kernel {
            fn info(&self) -> &'static KernelInfo {
                &INFO
            }
            fn stress(&self, q: &[f64], c: &SectionConstants, n: &mut [f64]) {
                stress(
                    q.try_into().expect("q: one value per stress jet"),
                    c,
                    n.try_into().expect("n: one value per stress jet"),
                )
            }
            fn stress_tangent(&self, q: &[f64], c: &SectionConstants, n: &mut [f64], t: &mut [f64]) {
                stress_tangent(
                    q.try_into().expect("q: one value per stress jet"),
                    c,
                    n.try_into().expect("n: one value per stress jet"),
                    t.try_into().expect("t: one value per TANGENT_PATTERN entry"),
                )
            }
            #inertia_impl
        }
    };
    Ok(format!("{header}{}", emit::format_file(tokens)?))
}

/// The Rust source of `generated/mod.rs`.
pub fn mod_file(kernels: &[Kernel]) -> Result<String, Error> {
    let mut names: Vec<(String, String)> = kernels
        .iter()
        .map(|k| {
            let desc = if k.aliases.is_empty() {
                "emitted".to_string()
            } else {
                format!(
                    "emitted, also serves {}",
                    k.aliases
                        .iter()
                        .map(|a| format!("`{a}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            };
            (k.name(), desc)
        })
        .collect();
    names.sort();
    let mut ctx = tera::Context::new();
    ctx.insert("variants", &names);
    let header = tera::Tera::one_off(include_str!("../templates/mod_header.tera"), &ctx, false)
        .map_err(|e| Error::Emit(format!("mod template: {e:?}")))?;
    let mods = names.iter().map(|(n, _)| {
        let id = proc_macro2::Ident::new(n, proc_macro2::Span::call_site());
        quote!(pub mod #id;)
    });
    let refs = names.iter().map(|(n, _)| {
        let id = proc_macro2::Ident::new(n, proc_macro2::Span::call_site());
        quote!(&kernels::#id::Kernel)
    });
    let tokens = quote! {
        /// One module per emitted variant.
        pub mod kernels {
            #(#mods)*
        }
        /// The load kernels (configuration-dependent loads: the dead moment).
        pub mod loads;
        /// Every emitted kernel, sorted by name.
        pub static KERNELS: &[&dyn crate::kernel::PointKernel] = &[#(#refs),*];
    };
    Ok(format!("{header}{}", emit::format_file(tokens)?))
}

/// Everything [`generate`] produces.
#[derive(Debug)]
pub struct Generated {
    /// Files relative to the crate root (`generated/...`) with their contents, sorted.
    pub files: Vec<(String, String)>,
    /// The emitted kernels.
    pub kernels: Vec<Kernel>,
    /// The emitted load kernels (always both field sets: they are small).
    pub loads: Vec<loads::LoadKernel>,
    /// Variants left out by `kernels.toml`, with reasons.
    pub excluded: Vec<(String, String)>,
    /// Seconds spent in the derivation, per `theory x fields` derived.
    pub derive_seconds: Vec<(String, f64)>,
    /// Total seconds (derive + lower + emit + format).
    pub total_seconds: f64,
}

/// Derive, lower and emit every variant of `config`.
pub fn generate(config: &Config) -> Result<Generated, Error> {
    let t0 = Instant::now();
    let mut derived: Vec<((Theory, Fields), Derived)> = Vec::new();
    let mut derive_seconds = Vec::new();
    let mut emitted: Vec<(KernelSource, Vec<String>)> = Vec::new();
    for &v in &config.variants {
        let key = (v.theory, v.fields);
        if !derived.iter().any(|d| d.0 == key) {
            let t = Instant::now();
            let d = source::derive(v.theory, v.fields)?;
            derive_seconds.push((
                format!("{}_{}", v.theory.name(), v.fields.name()),
                t.elapsed().as_secs_f64(),
            ));
            derived.push((key, d));
        }
        let d = &derived
            .iter()
            .find(|d| d.0 == key)
            .expect("derived above")
            .1;
        let src = KernelSource::new(v, d)?;
        let mut alias_of = None;
        for (i, (e, _)) in emitted.iter().enumerate() {
            if e.same_as(&src)? {
                alias_of = Some(i);
                break;
            }
        }
        match alias_of {
            Some(i) => emitted[i].1.push(v.name()),
            None => emitted.push((src, Vec::new())),
        }
    }
    let mut kernels: Vec<Kernel> = Vec::new();
    for (src, aliases) in emitted {
        let v = src.variant;
        let same = kernels.iter().find(|k| {
            let w = k.source.variant;
            (w.theory, w.fields) == (v.theory, v.fields) && k.source.stress == src.stress
        });
        let stress_from = same.map(Kernel::name);
        let mut k = Kernel::build_with(src, aliases, same)?;
        k.stress_from = stress_from;
        if v.dynamic {
            k.inertia_from = kernels
                .iter()
                .find(|o| {
                    let w = o.source.variant;
                    w.dynamic
                        && w.fields == v.fields
                        && o.inertia_from.is_none()
                        && o.source.inertia == k.source.inertia
                })
                .map(Kernel::name);
        }
        kernels.push(k);
    }
    let mut files = Vec::new();
    for k in &kernels {
        files.push((
            format!("generated/kernels/{}.rs", k.name()),
            kernel_file(k)?,
        ));
    }
    files.push(("generated/mod.rs".to_string(), mod_file(&kernels)?));
    let load_kernels = FIELDS
        .into_iter()
        .map(loads::dead_moment)
        .collect::<Result<Vec<_>, Error>>()?;
    files.push((
        "generated/loads.rs".to_string(),
        loads::loads_file(&load_kernels)?,
    ));
    let t = Instant::now();
    files.push((
        "generated/equations.json".to_string(),
        enbeam_derive::beam::equations_json(),
    ));
    files.push((
        "generated/equations.tex".to_string(),
        enbeam_derive::beam::equations_latex(),
    ));
    derive_seconds.push(("equations".to_string(), t.elapsed().as_secs_f64()));
    files.sort();
    Ok(Generated {
        files,
        kernels,
        loads: load_kernels,
        excluded: config.excluded.clone(),
        derive_seconds,
        total_seconds: t0.elapsed().as_secs_f64(),
    })
}

/// [`generate`] for the `kernels.toml` text.
pub fn generate_from_toml(text: &str) -> Result<Generated, Error> {
    generate(&Config::parse(text)?)
}

fn json_str(s: &str) -> String {
    let mut o = String::from("\"");
    for ch in s.chars() {
        match ch {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            c if (c as u32) < 0x20 => o.push_str(&format!("\\u{:04x}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

fn counts_json(c: &Counts) -> String {
    format!(
        "{{\"adds\": {}, \"muls\": {}, \"divs\": {}, \"sqrts\": {}, \"transcendental\": {}, \"total\": {}}}",
        c.adds, c.muls, c.divs, c.sqrts, c.transcendental, c.total()
    )
}

impl Generated {
    /// The build report (JSON; see `codegen/README.md` for the format). `extra` are
    /// additional top-level `(key, raw JSON value)` pairs (e.g. the build script's timings).
    pub fn report_json(&self, extra: &[(&str, String)]) -> String {
        let mut s = String::from("{\n  \"schema\": \"enbeam-build-report/1\",\n");
        s.push_str(&format!(
            "  \"generate_seconds\": {:.6},\n",
            self.total_seconds
        ));
        for (k, v) in extra {
            s.push_str(&format!("  {}: {},\n", json_str(k), v));
        }
        s.push_str("  \"derive_seconds\": {");
        let d: Vec<String> = self
            .derive_seconds
            .iter()
            .map(|(n, t)| format!("{}: {:.6}", json_str(n), t))
            .collect();
        s.push_str(&d.join(", "));
        s.push_str("},\n  \"excluded\": {");
        let d: Vec<String> = self
            .excluded
            .iter()
            .map(|(n, t)| format!("{}: {}", json_str(n), json_str(t)))
            .collect();
        s.push_str(&d.join(", "));
        s.push_str("},\n  \"variants\": [\n");
        let vs: Vec<String> = self
            .kernels
            .iter()
            .map(|k| {
                let al: Vec<String> = k.aliases.iter().map(|a| json_str(a)).collect();
                format!(
                    "    {{\"name\": {}, \"aliases\": [{}], \"emit_seconds\": {:.6}, \"source_hash\": {}, \"tangent_nnz\": {}, \"stress_ops\": {}, \"stress_tangent_ops_before\": {}, \"stress_tangent_ops_after\": {}, \"inertia_ops_after\": {}}}",
                    json_str(&k.name()),
                    al.join(", "),
                    k.emit_seconds,
                    json_str(&k.source.source_hash),
                    k.source.tangent.pattern.len(),
                    counts_json(&k.after[0]),
                    counts_json(&k.before[1]),
                    counts_json(&k.after[1]),
                    counts_json(&k.after[2]),
                )
            })
            .collect();
        s.push_str(&vs.join(",\n"));
        s.push_str("\n  ]\n}\n");
        s
    }
}
