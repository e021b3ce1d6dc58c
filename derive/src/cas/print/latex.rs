//! The LaTeX printer: `\frac` for products with denominators, braced powers, `\sqrt{}`,
//! `\left( \right)` only where precedence needs them, the paper's notation for jets
//! (`u2` is `u''`, `v1_t` is `\dot{v}'`, `g0` is `\gamma`) and for the formal derivative
//! (`D(x, 1)` is `\left\langle x \right\rangle'`, the `< ... >'` grouping of Eq. 18).
//!
//! Deterministic: the output depends only on the expression's structure.

use super::fraction;
use crate::cas::func::Func;
use crate::cas::number::Rational;
use crate::cas::store::{node, Expr, Node};

/// Binding strength of a printed form.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    Sum = 1,
    Product = 2,
    Power = 3,
    Atom = 4,
}

/// A printed form: the text, its binding strength, and whether it already carries a
/// superscript (`u^{(4)}`), so that raising it to a power needs parentheses.
struct Out {
    s: String,
    prec: Prec,
    sup: bool,
}

impl Out {
    fn new(s: String, prec: Prec) -> Out {
        Out {
            s,
            prec,
            sup: false,
        }
    }
}

/// Print `e` as LaTeX (math mode, without delimiters).
///
/// ```
/// use enbeam_derive::cas::{print::latex::latex, Expr, Symbol};
/// let p = Symbol::positive("p").expr();
/// let v2 = Expr::sym("v2");
/// assert_eq!(latex(Expr::sym("EI") * v2 / p.powi(2)), r"\frac{EI v''}{p^{2}}");
/// assert_eq!(latex(Expr::sym("kappa_x").sqrt()), r"\sqrt{\kappa_{x}}");
/// ```
pub fn latex(e: Expr) -> String {
    latex_with(e, &|_| None)
}

/// Print `e` as LaTeX with a symbol-name hook: `names(name)` returns the LaTeX for a
/// symbol, or `None` for the default rendering ([`symbol_latex`]).
pub fn latex_with(e: Expr, names: &dyn Fn(&str) -> Option<String>) -> String {
    Printer { names }.print(e).s
}

const GREEK: [&str; 33] = [
    "alpha",
    "beta",
    "gamma",
    "delta",
    "epsilon",
    "varepsilon",
    "zeta",
    "eta",
    "theta",
    "vartheta",
    "iota",
    "kappa",
    "lambda",
    "mu",
    "nu",
    "xi",
    "pi",
    "rho",
    "sigma",
    "tau",
    "upsilon",
    "phi",
    "varphi",
    "chi",
    "psi",
    "omega",
    "Gamma",
    "Delta",
    "Theta",
    "Lambda",
    "Sigma",
    "Phi",
    "Omega",
];

fn greek(name: &str) -> Option<String> {
    GREEK
        .contains(&name)
        .then(|| format!("\\{name}"))
        .or_else(|| match name {
            "Psi" | "Pi" | "Xi" | "Upsilon" => Some(format!("\\{name}")),
            _ => None,
        })
}

/// Primes for `n` derivatives: `'`, `''`, `'''`, then `^{(n)}`. Returns the text and
/// whether it is a superscript.
fn primes(n: usize) -> (String, bool) {
    match n {
        0..=3 => ("'".repeat(n), false),
        _ => (format!("^{{({n})}}"), true),
    }
}

/// A jet name `u2`, `v1_t`, `w_tt`, `g0`: field (`u v w`, or `g` = gamma with a digit),
/// `ds` digits, optional `_t...`. Returns (field LaTeX, ds, dt).
fn jet(name: &str) -> Option<(&'static str, usize, usize)> {
    let (head, dt) = match name.split_once('_') {
        Some((h, t)) if !t.is_empty() && t.bytes().all(|b| b == b't') => (h, t.len()),
        Some(_) => return None,
        None => (name, 0),
    };
    let mut chars = head.chars();
    let field = chars.next()?;
    let digits = chars.as_str();
    if !digits.bytes().all(|b| b.is_ascii_digit()) || digits.len() > 2 {
        return None;
    }
    let ds = if digits.is_empty() {
        0
    } else {
        digits.parse().ok()?
    };
    let tex = match field {
        'u' => "u",
        'v' => "v",
        'w' => "w",
        'g' if !digits.is_empty() => "\\gamma",
        _ => return None,
    };
    Some((tex, ds, dt))
}

fn jet_latex(name: &str) -> Option<(String, bool)> {
    let (field, ds, dt) = jet(name)?;
    let base = match dt {
        0 => field.to_string(),
        1 => format!("\\dot{{{field}}}"),
        2 => format!("\\ddot{{{field}}}"),
        3 => format!("\\dddot{{{field}}}"),
        _ => format!("\\partial_t^{{{dt}}} {field}"),
    };
    let (pr, sup) = primes(ds);
    Some((format!("{base}{pr}"), sup || dt > 3))
}

/// One name piece without underscores: Greek, `I`-constants (`Iy` is `I_y`), letters with
/// a trailing number (`a1` is `a_{1}`), long words upright, else as is.
fn piece(name: &str) -> String {
    if let Some(g) = greek(name) {
        return g;
    }
    if name.len() > 1 && name.starts_with('I') && name[1..].bytes().all(|b| b.is_ascii_lowercase())
    {
        return format!("I_{{{}}}", &name[1..]);
    }
    let split = name.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    if split > 0 && split < name.len() {
        return format!("{}_{{{}}}", piece(&name[..split]), &name[split..]);
    }
    if name.len() >= 3 && name.bytes().all(|b| b.is_ascii_alphabetic()) {
        return format!("\\mathrm{{{name}}}");
    }
    name.to_string()
}

/// The default LaTeX of a symbol name, and whether it ends in a superscript.
///
/// Jets print with primes and dots (`u1` is `u'`, `u4` is `u^{(4)}`, `v1_t` is
/// `\dot{v}'`, `u_tt` is `\ddot{u}`, `g1` is `\gamma'`); Greek names (`alpha` ... `Omega`)
/// as Greek letters; `name_sub` as `name_{sub}` (`kappa_x` is `\kappa_{x}`); `delta_<jet>`
/// as the variation `\delta u'`; `Iy` as `I_{y}`; words of three or more letters upright.
pub fn symbol_latex(name: &str) -> (String, bool) {
    if let Some(j) = jet_latex(name) {
        return j;
    }
    if let Some((head, tail)) = name.split_once('_') {
        if !head.is_empty() && !tail.is_empty() {
            if head == "delta" {
                if let Some((j, sup)) = jet_latex(tail) {
                    return (format!("\\delta {j}"), sup);
                }
            }
            let subs: Vec<String> = tail.split('_').map(piece).collect();
            return (format!("{}_{{{}}}", piece(head), subs.join(",")), false);
        }
    }
    (piece(name), false)
}

fn frac(n: i128, d: i128) -> String {
    format!("\\frac{{{n}}}{{{d}}}")
}

fn number(r: Rational) -> Out {
    let neg = r.is_negative();
    let (n, d) = (r.numer().abs(), r.denom());
    let body = if d == 1 { n.to_string() } else { frac(n, d) };
    match (neg, d == 1) {
        (false, true) => Out::new(body, Prec::Atom),
        (false, false) => Out::new(body, Prec::Product),
        (true, _) => Out::new(format!("-{body}"), Prec::Sum),
    }
}

fn paren(s: &str) -> String {
    format!("\\left({s}\\right)")
}

fn exponent(k: Rational) -> String {
    if k.is_integer() {
        k.to_string()
    } else {
        let sign = if k.is_negative() { "-" } else { "" };
        format!("{sign}{}", frac(k.numer().abs(), k.denom()))
    }
}

struct Printer<'a> {
    names: &'a dyn Fn(&str) -> Option<String>,
}

impl Printer<'_> {
    fn print(&self, e: Expr) -> Out {
        match node(e) {
            Node::Num(r) => number(r),
            Node::Sym(s) => {
                let name = s.name();
                let (tex, sup) = match (self.names)(&name) {
                    Some(t) => {
                        let sup = t.contains('^');
                        (t, sup)
                    }
                    None => symbol_latex(&name),
                };
                Out {
                    s: tex,
                    prec: Prec::Atom,
                    sup,
                }
            }
            Node::Error(err) => Out::new(format!("\\mathrm{{error}}\\ ({err})"), Prec::Atom),
            Node::Fun(f, args) => self.function(f, &args, None),
            Node::Mul(..) => {
                let (s, neg) = self.unsigned_product(e);
                if neg {
                    let inner = if s.prec < Prec::Product {
                        paren(&s.s)
                    } else {
                        s.s
                    };
                    Out::new(format!("-{inner}"), Prec::Sum)
                } else {
                    s
                }
            }
            Node::Add(c, ts) => {
                let mut out = String::new();
                let mut items: Vec<(Expr, Rational)> = ts.to_vec();
                if !c.is_zero() {
                    items.push((Expr::one(), c));
                }
                for (i, (t, k)) in items.into_iter().enumerate() {
                    let term = crate::cas::simplify::mul_all(&[Expr::num(k), t]);
                    let (s, neg) = match node(term) {
                        Node::Num(r) => {
                            let mut o = number(r);
                            if r.is_negative() {
                                o = number(r.neg().unwrap_or(r));
                            }
                            (o, r.is_negative())
                        }
                        Node::Mul(..) => self.unsigned_product(term),
                        _ => (self.print(term), false),
                    };
                    let s = if s.prec < Prec::Product {
                        paren(&s.s)
                    } else {
                        s.s
                    };
                    if i == 0 {
                        out.push_str(if neg { "-" } else { "" });
                    } else {
                        out.push_str(if neg { " - " } else { " + " });
                    }
                    out.push_str(&s);
                }
                Out::new(out, Prec::Sum)
            }
        }
    }

    /// A function application; `power` is an integer exponent to attach to the name
    /// (`\sin^{2}\left(x\right)`).
    fn function(&self, f: Func, args: &[Expr], power: Option<Rational>) -> Out {
        let a: Vec<String> = args.iter().map(|&x| self.print(x).s).collect();
        let call = |name: &str| {
            let sup = power.map_or(String::new(), |k| format!("^{{{}}}", exponent(k)));
            Out::new(format!("{name}{sup}{}", paren(&a.join(", "))), Prec::Atom)
        };
        match f {
            Func::Sin => call("\\sin"),
            Func::Cos => call("\\cos"),
            Func::Atan => call("\\arctan"),
            Func::Atan2 => call("\\operatorname{atan2}"),
            Func::Exp => call("\\exp"),
            Func::Ln => call("\\ln"),
            Func::Sign => call("\\operatorname{sign}"),
            Func::Abs => Out::new(format!("\\left|{}\\right|", a[0]), Prec::Atom),
            Func::Ds(n) => {
                let (pr, sup) = primes(n as usize);
                Out {
                    s: format!("\\left\\langle {} \\right\\rangle{pr}", a[0]),
                    prec: Prec::Atom,
                    sup,
                }
            }
        }
    }

    /// `b^k` for `k > 0` (as it appears in a numerator or denominator).
    fn power(&self, b: Expr, k: Rational) -> Out {
        if k.is_one() {
            return self.print(b);
        }
        if k.numer() == 1 && k.denom() > 1 {
            let inner = self.print(b).s;
            let s = if k.denom() == 2 {
                format!("\\sqrt{{{inner}}}")
            } else {
                format!("\\sqrt[{}]{{{inner}}}", k.denom())
            };
            return Out::new(s, Prec::Atom);
        }
        if let Node::Fun(f @ (Func::Sin | Func::Cos), args) = node(b) {
            if k.is_integer() && k.is_positive() {
                return self.function(f, &args, Some(k));
            }
        }
        let base = self.print(b);
        let bs = if base.prec < Prec::Atom || base.sup {
            paren(&base.s)
        } else {
            base.s
        };
        Out::new(format!("{bs}^{{{}}}", exponent(k)), Prec::Power)
    }

    /// Juxtaposed factors (with `\cdot` before a factor that starts with a digit), the
    /// coefficient first unless it is one. Returns the text, its precedence and the number
    /// of parts.
    fn juxtapose(&self, fs: &[(Expr, Rational)], coef: i128) -> (String, Prec, usize) {
        let mut parts: Vec<Out> = Vec::new();
        if coef != 1 {
            parts.push(Out::new(coef.to_string(), Prec::Atom));
        }
        for &(b, k) in fs {
            parts.push(self.power(b, k));
        }
        match parts.len() {
            0 => ("1".into(), Prec::Atom, 0),
            1 => {
                let p = parts.pop().expect("one part");
                (p.s, p.prec, 1)
            }
            n => {
                let mut s = String::new();
                for (i, p) in parts.into_iter().enumerate() {
                    let text = if p.prec < Prec::Product {
                        paren(&p.s)
                    } else {
                        p.s
                    };
                    if i > 0 {
                        let digit = text.starts_with(|c: char| c.is_ascii_digit());
                        s.push_str(if digit { " \\cdot " } else { " " });
                    }
                    s.push_str(&text);
                }
                (s, Prec::Product, n)
            }
        }
    }

    /// A product without its sign, as `\frac{num}{den}` when it has a denominator; returns
    /// the printed form and whether the product is negative.
    fn unsigned_product(&self, e: Expr) -> (Out, bool) {
        let f = fraction(e);
        let (num, nprec, _) = self.juxtapose(&f.num, f.coef_num);
        if f.den.is_empty() && f.coef_den == 1 {
            return (Out::new(num, nprec.max(Prec::Product)), f.negative);
        }
        let (den, _, _) = self.juxtapose(&f.den, f.coef_den);
        (
            Out::new(format!("\\frac{{{num}}}{{{den}}}"), Prec::Product),
            f.negative,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symbol_names() {
        assert_eq!(symbol_latex("u1").0, "u'");
        assert_eq!(symbol_latex("u2").0, "u''");
        assert_eq!(symbol_latex("u3").0, "u'''");
        assert_eq!(symbol_latex("u4"), ("u^{(4)}".to_string(), true));
        assert_eq!(symbol_latex("v1_t").0, "\\dot{v}'");
        assert_eq!(symbol_latex("u_tt").0, "\\ddot{u}");
        assert_eq!(symbol_latex("g0").0, "\\gamma");
        assert_eq!(symbol_latex("g1").0, "\\gamma'");
        assert_eq!(symbol_latex("g2").0, "\\gamma''");
        assert_eq!(symbol_latex("g").0, "g");
        assert_eq!(symbol_latex("p").0, "p");
        assert_eq!(symbol_latex("Iy").0, "I_{y}");
        assert_eq!(symbol_latex("Iz").0, "I_{z}");
        assert_eq!(symbol_latex("rho").0, "\\rho");
        assert_eq!(symbol_latex("Omega").0, "\\Omega");
        assert_eq!(symbol_latex("kappa_x").0, "\\kappa_{x}");
        assert_eq!(symbol_latex("epsilon").0, "\\epsilon");
        assert_eq!(symbol_latex("delta_v2").0, "\\delta v''");
        assert_eq!(symbol_latex("x1").0, "x_{1}");
        assert_eq!(symbol_latex("EA").0, "EA");
        assert_eq!(symbol_latex("mass").0, "\\mathrm{mass}");
    }
}
