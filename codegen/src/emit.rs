//! Emission: programs -> Rust tokens (`quote!`), formatted by `prettyplease`; file headers
//! rendered with `tera`.

use crate::lower::{Input, Op, Program, V};
use crate::Error;
use enbeam_derive::cas::{Func, Rational};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

/// Names of the inputs of one function.
pub struct Names<'a> {
    /// Stress jets (`q`).
    pub jets: &'a [&'a str],
    /// Inertia jets (`qd`; `qv`, `qa` add `_t`, `_tt`).
    pub inertia: &'a [&'a str],
}

/// A parameter of an emitted function.
pub struct Param {
    /// Its name.
    pub name: &'static str,
    /// Its type.
    pub ty: TokenStream,
    /// What it is, for the unused-parameter check.
    pub role: Role,
}

/// The role of a parameter.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `q`, read by `Input::Q`.
    Q,
    /// `qd`.
    Qd,
    /// `qv`.
    Qv,
    /// `qa`.
    Qa,
    /// The section constants.
    Section,
    /// `m`, the load components of a load kernel.
    Load,
    /// `b`, the per-section constant block read by `Input::Block`.
    Block,
    /// An output array (always written).
    Out,
}

fn lit(r: Rational) -> TokenStream {
    let x = r.to_f64();
    let l = Literal::f64_unsuffixed(x.abs());
    if x < 0.0 {
        quote!(-#l)
    } else {
        quote!(#l)
    }
}

fn input_name(i: Input, names: &Names) -> String {
    match i {
        Input::Q(k) => names.jets[k as usize].to_string(),
        Input::Qd(k) => names.inertia[k as usize].to_string(),
        Input::Qv(k) => format!("{}_t", names.inertia[k as usize]),
        Input::Qa(k) => format!("{}_tt", names.inertia[k as usize]),
        Input::Section(s) => s.to_string(),
        Input::Load(k) => ["mx", "my", "mz"][k as usize].to_string(),
        Input::Block(k) => format!("b{k}"),
    }
}

fn is_u1(i: Input, names: &Names) -> bool {
    match i {
        Input::Q(k) => names.jets[k as usize] == "u1",
        Input::Qd(k) => names.inertia[k as usize] == "u1",
        _ => false,
    }
}

/// Programs with more instructions than this keep their temporaries in a scratch array.
pub const BIG: usize = 400;

/// Functions of more instructions than this are emitted `#[inline(never)]`, the others
/// `#[inline]`. A call costs a few instructions against hundreds here (the exact and rod 3D
/// kernels: 582-3803 operations), so the run time is the same (callgrind of
/// `examples/assembly_point` for `rod_3d_static`: 82.21 M instructions inlined, 82.14 M
/// called). LLVM kept most calls to them out of line anyway, but `#[inline]` made rustc
/// compile and optimise a copy of each in every codegen unit and crate that called it (a
/// binary held three identical copies of `rod_3d_static::stress_tangent_block`):
/// enbeam-numerics' unit took 94 s of CPU with them `#[inline]`, 50 s without
/// (docs/BENCHMARKS.md, "Session 9").
pub const INLINE_LIMIT: usize = 500;

/// Emit one function computing `prog`, writing its outputs through `params` (`#[inline]`
/// up to [`INLINE_LIMIT`] instructions, `#[inline(never)]` above).
pub fn function(
    name: &str,
    doc: &str,
    params: &[Param],
    prog: &Program,
    names: &Names,
    allow_many_args: bool,
) -> Result<TokenStream, Error> {
    function_impl(name, doc, params, prog, names, allow_many_args, None)
}

/// Emit one function (`#[inline]` or not as in [`function`]) computing `prog` and returning
/// its single output array (`-> ret`, a local `[f64; len]` named after the output).
pub fn returning_function(
    name: &str,
    doc: &str,
    params: &[Param],
    prog: &Program,
    names: &Names,
    ret: TokenStream,
) -> Result<TokenStream, Error> {
    function_impl(name, doc, params, prog, names, false, Some(ret))
}

fn function_impl(
    name: &str,
    doc: &str,
    params: &[Param],
    prog: &Program,
    names: &Names,
    allow_many_args: bool,
    ret: Option<TokenStream>,
) -> Result<TokenStream, Error> {
    let ops = &prog.ops;
    // Uses by other instructions, and by outputs.
    let mut uses = vec![0u32; ops.len()];
    for op in ops {
        for a in crate::lower::operands_of(op) {
            uses[a as usize] += 1;
        }
    }
    let mut out_uses = vec![0u32; ops.len()];
    for o in &prog.outputs {
        for &v in &o.values {
            out_uses[v as usize] += 1;
        }
    }
    let mut expr: Vec<TokenStream> = vec![TokenStream::new(); ops.len()];
    let mut body = Vec::new();
    let mut used_roles = Vec::new();
    let mut tmp = 0usize;
    let one = Rational::ONE;
    let big = ops.len() > BIG;
    for (v, op) in ops.iter().enumerate() {
        let e = |x: &V| expr[*x as usize].clone();
        let rhs = match op {
            Op::Const(r) => {
                expr[v] = lit(*r);
                continue;
            }
            Op::Input(i) => {
                let (arr, idx): (TokenStream, Option<usize>) = match *i {
                    Input::Q(k) => {
                        used_roles.push(Role::Q);
                        (quote!(q), Some(k as usize))
                    }
                    Input::Qd(k) => {
                        used_roles.push(Role::Qd);
                        (quote!(qd), Some(k as usize))
                    }
                    Input::Qv(k) => {
                        used_roles.push(Role::Qv);
                        (quote!(qv), Some(k as usize))
                    }
                    Input::Qa(k) => {
                        used_roles.push(Role::Qa);
                        (quote!(qa), Some(k as usize))
                    }
                    Input::Section(_) => {
                        used_roles.push(Role::Section);
                        (quote!(c), None)
                    }
                    Input::Load(k) => {
                        used_roles.push(Role::Load);
                        (quote!(m), Some(k as usize))
                    }
                    Input::Block(k) => {
                        // Read in place: the block is already a local array.
                        used_roles.push(Role::Block);
                        let k = Literal::usize_unsuffixed(k as usize);
                        expr[v] = quote!(b[#k]);
                        continue;
                    }
                };
                let id = Ident::new(&input_name(*i, names), Span::call_site());
                let read = match idx {
                    Some(k) => {
                        let k = Literal::usize_unsuffixed(k);
                        quote!(#arr[#k])
                    }
                    None => {
                        let f = Ident::new(&input_name(*i, names), Span::call_site());
                        quote!(#arr.#f)
                    }
                };
                body.push(quote!(let #id = #read;));
                expr[v] = quote!(#id);
                continue;
            }
            Op::Add(a, b) => {
                let (ea, eb) = (e(a), e(b));
                quote!(#ea + #eb)
            }
            Op::Sub(a, b) => {
                let (ea, eb) = (e(a), e(b));
                quote!(#ea - #eb)
            }
            Op::Mul(a, b) => {
                let (ea, eb) = (e(a), e(b));
                quote!(#ea * #eb)
            }
            Op::Div(a, b) => {
                let (ea, eb) = (e(a), e(b));
                quote!(#ea / #eb)
            }
            Op::Neg(a) => {
                let ea = e(a);
                quote!(-#ea)
            }
            Op::Sqrt(a) => {
                let ea = e(a);
                quote!(f64::sqrt(#ea))
            }
            Op::Powf(a, k) => {
                let (ea, ek) = (e(a), lit(*k));
                quote!(f64::powf(#ea, #ek))
            }
            Op::Prod(..) => {
                return Err(Error::Emit(
                    "unexpanded product (Builder::finish expands them)".into(),
                ))
            }
            Op::Call(f, xs) => {
                let a: Vec<TokenStream> = xs.iter().map(e).collect();
                let a0 = &a[0];
                match f {
                    Func::Sin => quote!(f64::sin(#a0)),
                    Func::Cos => quote!(f64::cos(#a0)),
                    Func::Atan => quote!(f64::atan(#a0)),
                    Func::Atan2 => {
                        let a1 = &a[1];
                        quote!(f64::atan2(#a0, #a1))
                    }
                    Func::Exp => quote!(f64::exp(#a0)),
                    Func::Ln => quote!(f64::ln(#a0)),
                    Func::Abs => quote!(f64::abs(#a0)),
                    Func::Sign => {
                        quote!(if #a0 > 0.0 { 1.0 } else if #a0 < 0.0 { -1.0 } else { 0.0 })
                    }
                    Func::Ds(_) => {
                        return Err(Error::Convention("formal derivative in a kernel".into()))
                    }
                }
            }
        };
        // `p = 1 + u1` keeps its name.
        let is_p = matches!(op, Op::Add(a, b)
            if [(*a, *b), (*b, *a)].iter().any(|(x, y)|
                matches!(ops[*x as usize], Op::Const(r) if r == one)
                && matches!(ops[*y as usize], Op::Input(i) if is_u1(i, names))));
        if !is_p && uses[v] == 0 && out_uses[v] == 1 {
            // Used once, by an output: assigned there.
            expr[v] = rhs;
            continue;
        }
        if is_p {
            body.push(quote!(let p = #rhs;));
            expr[v] = quote!(p);
        } else if big {
            // Thousands of `let`s nest thousands of debug-info scopes (rustc's DWARF
            // emission recurses per scope): large kernels use one scratch array instead.
            let i = Literal::usize_unsuffixed(tmp);
            body.push(quote!(x[#i] = #rhs;));
            expr[v] = quote!(x[#i]);
            tmp += 1;
        } else {
            let id = format_ident!("t{}", tmp);
            tmp += 1;
            body.push(quote!(let #id = #rhs;));
            expr[v] = quote!(#id);
        }
    }
    if big {
        let len = Literal::usize_unsuffixed(tmp);
        body.insert(0, quote!(let mut x = [0.0f64; #len];));
    }
    for o in &prog.outputs {
        let arr = Ident::new(o.name, Span::call_site());
        for (k, &v) in o.values.iter().enumerate() {
            let k = Literal::usize_unsuffixed(k);
            let rhs = &expr[v as usize];
            body.push(quote!(#arr[#k] = #rhs;));
        }
    }
    let fname = Ident::new(name, Span::call_site());
    let (ret_ty, ret_val) = match (&ret, prog.outputs.as_slice()) {
        (Some(ty), [o]) => {
            let arr = Ident::new(o.name, Span::call_site());
            let len = Literal::usize_unsuffixed(o.values.len());
            let decl = if o.values.is_empty() {
                quote!(let #arr = [0.0f64; 0];)
            } else {
                quote!(let mut #arr = [0.0f64; #len];)
            };
            body.insert(0, decl);
            (quote!(-> #ty), quote!(#arr))
        }
        (Some(_), _) => {
            return Err(Error::Emit(format!(
                "{name}: a returning function has exactly one output array"
            )))
        }
        (None, _) => (quote!(), quote!()),
    };
    let ps: Vec<TokenStream> = params
        .iter()
        .map(|p| {
            let used = match p.role {
                Role::Out => prog
                    .outputs
                    .iter()
                    .any(|o| o.name == p.name && !o.values.is_empty()),
                r => used_roles.contains(&r),
            };
            let id = if used {
                Ident::new(p.name, Span::call_site())
            } else {
                format_ident!("_{}", p.name)
            };
            let ty = &p.ty;
            quote!(#id: #ty)
        })
        .collect();
    let allow = if allow_many_args {
        quote!(#[allow(clippy::too_many_arguments)])
    } else {
        quote!()
    };
    let inline = if ops.len() > INLINE_LIMIT {
        quote!(#[inline(never)])
    } else {
        quote!(#[inline])
    };
    Ok(quote! {
        #[doc = #doc]
        #inline
        #allow
        pub fn #fname(#(#ps),*) #ret_ty {
            #(#body)*
            #ret_val
        }
    })
}

/// Format tokens as a Rust file (prettyplease).
pub fn format_file(tokens: TokenStream) -> Result<String, Error> {
    let file: syn::File = syn::parse2(tokens).map_err(|e| Error::Emit(e.to_string()))?;
    Ok(prettyplease::unparse(&file))
}
