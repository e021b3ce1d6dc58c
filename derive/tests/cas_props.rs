//! Property tests of the CAS on random expression trees.
//!
//! The trees are plain data ([`T`], [`P`]) so that proptest can print and shrink them; each
//! test builds the `Expr` in its own thread's store. Symbols: `x`, `y` (no assumptions) and
//! `p`, `q` (declared positive). [`P`] trees are positive by construction (positive leaves,
//! `+ * /`, powers, square roots), so `T` uses them as denominators and under `sqrt` and
//! `log`, and every value stays finite at the sample points (`x, y` in `[-1.5, 1.5]`, `p, q`
//! in `[0.25, 2]`). `exp` of a large argument can still overflow: such cases are discarded
//! (`prop_assume!`).

use enbeam_derive::cas::eval::{eval_exact, eval_f64, zero_test, ZeroTest};
use enbeam_derive::cas::expand::{collect, expand};
use enbeam_derive::cas::parse::parse;
use enbeam_derive::cas::print::text::text;
use enbeam_derive::cas::{product, simplify, sum, walk, Expr, Node, Rational, Symbol};
use proptest::prelude::*;

/// A positive expression.
#[derive(Clone, Debug)]
enum P {
    /// `p` (false) or `q` (true).
    Sym(bool),
    /// `(n + 1) / (d + 1)`.
    C(u8, u8),
    Add(Box<P>, Box<P>),
    Mul(Box<P>, Box<P>),
    Div(Box<P>, Box<P>),
    Pow(Box<P>, i8),
    Sqrt(Box<P>),
}

/// Any expression.
#[derive(Clone, Debug)]
enum T {
    /// `x y p q` by index.
    Sym(u8),
    /// `n / (d + 1)`.
    C(i8, u8),
    Pos(P),
    Add(Box<T>, Box<T>),
    Sub(Box<T>, Box<T>),
    Mul(Box<T>, Box<T>),
    Div(Box<T>, P),
    Pow(Box<T>, u8),
    Neg(Box<T>),
    Sin(Box<T>),
    Cos(Box<T>),
    Exp(Box<T>),
    Atan(Box<T>),
    Ln(P),
}

fn syms() -> [Symbol; 4] {
    [
        Symbol::new("x"),
        Symbol::new("y"),
        Symbol::positive("p"),
        Symbol::positive("q"),
    ]
}

fn build_p(t: &P) -> Expr {
    let s = syms();
    match t {
        P::Sym(b) => s[2 + *b as usize].expr(),
        P::C(n, d) => Expr::rational(*n as i64 % 5 + 1, *d as i64 % 4 + 1),
        P::Add(a, b) => build_p(a) + build_p(b),
        P::Mul(a, b) => build_p(a) * build_p(b),
        P::Div(a, b) => build_p(a) / build_p(b),
        P::Pow(a, k) => build_p(a).powi(*k as i64),
        P::Sqrt(a) => build_p(a).sqrt(),
    }
}

fn build(t: &T) -> Expr {
    let s = syms();
    match t {
        T::Sym(i) => s[*i as usize % 4].expr(),
        T::C(n, d) => Expr::rational(*n as i64, *d as i64 % 4 + 1),
        T::Pos(p) => build_p(p),
        T::Add(a, b) => build(a) + build(b),
        T::Sub(a, b) => build(a) - build(b),
        T::Mul(a, b) => build(a) * build(b),
        T::Div(a, b) => build(a) / build_p(b),
        T::Pow(a, k) => build(a).powi(*k as i64 % 4),
        T::Neg(a) => -build(a),
        T::Sin(a) => build(a).sin(),
        T::Cos(a) => build(a).cos(),
        T::Exp(a) => build(a).exp(),
        T::Atan(a) => build(a).atan(),
        T::Ln(p) => build_p(p).ln(),
    }
}

/// Positive trees; `roots` allows `sqrt`.
fn pos(roots: bool) -> impl Strategy<Value = P> {
    let leaf = prop_oneof![
        any::<bool>().prop_map(P::Sym),
        (0u8..5, 0u8..4).prop_map(|(n, d)| P::C(n, d)),
    ];
    leaf.prop_recursive(3, 12, 2, move |inner| {
        let mut v = vec![
            (inner.clone(), inner.clone())
                .prop_map(|(a, b)| P::Add(Box::new(a), Box::new(b)))
                .boxed(),
            (inner.clone(), inner.clone())
                .prop_map(|(a, b)| P::Mul(Box::new(a), Box::new(b)))
                .boxed(),
            (inner.clone(), inner.clone())
                .prop_map(|(a, b)| P::Div(Box::new(a), Box::new(b)))
                .boxed(),
            (inner.clone(), -2i8..=3)
                .prop_map(|(a, k)| P::Pow(Box::new(a), k))
                .boxed(),
        ];
        if roots {
            v.push(inner.prop_map(|a| P::Sqrt(Box::new(a))).boxed());
        }
        proptest::strategy::Union::new(v)
    })
}

/// Expression trees; `transcendental` allows `sin cos exp atan log sqrt`, otherwise the
/// trees are rational functions.
fn tree(transcendental: bool) -> impl Strategy<Value = T> {
    let leaf = prop_oneof![
        4 => (0u8..4).prop_map(T::Sym),
        2 => (-4i8..=4, 0u8..4).prop_map(|(n, d)| T::C(n, d)),
        1 => pos(transcendental).prop_map(T::Pos),
    ];
    leaf.prop_recursive(4, 24, 2, move |inner| {
        let b = |t: T| Box::new(t);
        let mut v = vec![
            (inner.clone(), inner.clone())
                .prop_map(move |(x, y)| T::Add(b(x), b(y)))
                .boxed(),
            (inner.clone(), inner.clone())
                .prop_map(move |(x, y)| T::Sub(b(x), b(y)))
                .boxed(),
            (inner.clone(), inner.clone())
                .prop_map(move |(x, y)| T::Mul(b(x), b(y)))
                .boxed(),
            (inner.clone(), pos(transcendental))
                .prop_map(move |(x, y)| T::Div(b(x), y))
                .boxed(),
            (inner.clone(), 0u8..4)
                .prop_map(move |(x, k)| T::Pow(b(x), k))
                .boxed(),
            inner.clone().prop_map(move |x| T::Neg(b(x))).boxed(),
        ];
        if transcendental {
            v.push(inner.clone().prop_map(move |x| T::Sin(b(x))).boxed());
            v.push(inner.clone().prop_map(move |x| T::Cos(b(x))).boxed());
            v.push(inner.clone().prop_map(move |x| T::Exp(b(x))).boxed());
            v.push(inner.clone().prop_map(move |x| T::Atan(b(x))).boxed());
            v.push(pos(true).prop_map(T::Ln).boxed());
        }
        proptest::strategy::Union::new(v)
    })
}

/// A sample point: values of `x y p q`.
fn point() -> impl Strategy<Value = [f64; 4]> {
    (-1.5f64..1.5, -1.5f64..1.5, 0.25f64..2.0, 0.25f64..2.0).prop_map(|(a, b, c, d)| [a, b, c, d])
}

fn env(v: [f64; 4]) -> impl Fn(Symbol) -> Option<f64> {
    let s = syms();
    move |x| s.iter().position(|&t| t == x).map(|i| v[i])
}

fn ev(e: Expr, v: [f64; 4]) -> f64 {
    eval_f64(e, &env(v)).unwrap_or(f64::NAN)
}

/// 96 cases a property (about a second in debug), or `PROPTEST_CASES`.
fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(96);
    // A fixed stream (seed 0, or `PROPTEST_RNG_SEED`) so that CI runs the same cases every
    // time; other streams are one environment variable away.
    let seed = std::env::var("PROPTEST_RNG_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    /// `diff` agrees with central differences `(f(v+h) - f(v-h)) / 2h`, `h = 1e-4`.
    ///
    /// Tolerance: the truncation error is `h^2/6 |f'''(xi)|` for some `xi` in `[v-h, v+h]`;
    /// we bound `|f'''|` on that interval by twice its largest value at `v-h, v, v+h`
    /// (computed exactly by the CAS), giving `h^2/3 M3`. Round-off: each value of `f` is
    /// computed with an absolute error of at most `K eps (1 + |f|)` with `K = 1000` (a few
    /// dozen operations, modest cancellation), and the difference quotient divides the
    /// error of two values by `2h`, giving `K eps (1 + max|f|) / h` (about `2.2e-9 (1 +
    /// |f|)` for this `h`). Cases with `|f| > 1e4` or `|f'''| > 1e8` are discarded.
    #[test]
    fn diff_matches_central_differences(t in tree(true), v in point(), var in prop_oneof![Just(0usize), Just(2usize)]) {
        let f = build(&t);
        let s = syms()[var];
        let d = f.diff(s);
        let d3 = d.diff(s).diff(s);
        let h = 1e-4;
        let mut lo = v;
        let mut hi = v;
        lo[var] -= h;
        hi[var] += h;
        let (f0, fl, fh) = (ev(f, v), ev(f, lo), ev(f, hi));
        let m3 = [ev(d3, lo), ev(d3, v), ev(d3, hi)].iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let fmax = f0.abs().max(fl.abs()).max(fh.abs());
        prop_assume!(f0.is_finite() && fl.is_finite() && fh.is_finite() && m3.is_finite());
        prop_assume!(fmax < 1e4 && m3 < 1e8);
        let exact = ev(d, v);
        let fd = (fh - fl) / (2.0 * h);
        let tol = h * h / 3.0 * m3 + 1e3 * f64::EPSILON * (1.0 + fmax) / h;
        prop_assert!(
            (exact - fd).abs() <= tol,
            "f = {}, d = {}, exact {exact}, fd {fd}, tol {tol}", text(f), text(d)
        );
    }

    /// Substituting then evaluating equals evaluating with the substituted values
    /// (simultaneous substitution: `x -> g(x, y, ...)`, `p -> positive tree`, `y -> c`).
    #[test]
    fn subs_then_eval(t in tree(true), g in tree(true), pp in pos(true), c in -3i64..=3, v in point()) {
        let s = syms();
        let f = build(&t);
        let (ge, pe) = (build(&g), build_p(&pp));
        let ce = Expr::rational(c, 2);
        let fs = f.subs(&[(s[0].expr(), ge), (s[2].expr(), pe), (s[1].expr(), ce)]);
        let mut w = v;
        w[0] = ev(ge, v);
        w[2] = ev(pe, v);
        w[1] = c as f64 / 2.0;
        let (a, b) = (ev(fs, v), ev(f, w));
        prop_assume!(a.is_finite() && b.is_finite() && w.iter().all(|x| x.is_finite()));
        prop_assume!(a.abs() < 1e6 && b.abs() < 1e6);
        // Discard points where f itself is ill-conditioned (e.g. cos of an argument of 1e11):
        // there the two routes' round-off, amplified, says nothing about `subs`. A relative
        // perturbation of 1e-13 of the values must move f by less than 1e-9 (1 + |f|).
        let wp = w.map(|x| x * (1.0 + 1e-13));
        let bp = ev(f, wp);
        prop_assume!(bp.is_finite() && (bp - b).abs() <= 1e-9 * (1.0 + b.abs()));
        prop_assert!((a - b).abs() <= 1e-7 * (1.0 + a.abs() + b.abs()), "{a} vs {b}: {}", text(fs));
    }

    /// Exact version on rational trees: `eval_exact(subs(f))` equals `eval_exact(f)` at the
    /// substituted rational values (skipping overflow).
    #[test]
    fn subs_then_eval_exact(t in tree(false), g in tree(false), xv in -5i64..=5, yv in -5i64..=5, pv in 1i64..=6) {
        let s = syms();
        let f = build(&t);
        let ge = build(&g);
        let r = |n: i64, d: i64| Rational::new(n as i128, d as i128).unwrap();
        let point = [r(xv, 3), r(yv, 2), r(pv, 4), r(5, 3)];
        let at = |vals: [Rational; 4]| move |x: Symbol| s.iter().position(|&t| t == x).map(|i| vals[i]);
        let fs = f.subs(&[(s[0].expr(), ge)]);
        let (Ok(gv), Ok(a)) = (eval_exact(ge, &at(point)), eval_exact(fs, &at(point))) else {
            return Ok(());
        };
        let mut w = point;
        w[0] = gv;
        if let Ok(b) = eval_exact(f, &at(w)) {
            prop_assert_eq!(a, b);
        }
    }

    /// Canonical forms: order-independent, associative, and idempotent (rebuilding any
    /// node from its parts gives the same handle).
    #[test]
    fn canonical_forms(a in tree(true), b in tree(true), c in tree(true)) {
        let (a, b, c) = (build(&a), build(&b), build(&c));
        prop_assert_eq!(a + b, b + a);
        prop_assert_eq!(a * b, b * a);
        prop_assert_eq!((a + b) + c, a + (b + c));
        prop_assert_eq!(sum([a, b, c]), sum([c, b, a]));
        prop_assert_eq!(product([a, b, c]), product([c, a, b]));
        prop_assert_eq!(a - a, Expr::zero());
        for e in [a, b, c, a + b * c] {
            for x in walk::postorder(&[e]) {
                let r = match x.node() {
                    Node::Add(k, ts) => {
                        sum(std::iter::once(Expr::num(k)).chain(ts.iter().map(|&(t, q)| Expr::num(q) * t)))
                    }
                    Node::Mul(k, fs) => {
                        product(std::iter::once(Expr::num(k)).chain(fs.iter().map(|&(f, q)| f.pow(q))))
                    }
                    Node::Fun(f, args) => simplify::fun(f, &args),
                    _ => x,
                };
                prop_assert_eq!(r, x, "rebuilding {} gave {}", text(x), text(r));
            }
        }
    }

    /// Print/parse round trip: the same handle (also through `Abs`, `sign`, `atan2` and
    /// the formal derivative `D(x, n)`, which the other trees lack).
    #[test]
    fn print_parse_round_trip(t in tree(true), u in tree(true), n in 1u8..6) {
        let (a, b) = (build(&t), build(&u));
        for e in [a, a.abs() - b.sign(), a.atan2(b), (a * b).formal_ds(n) + a.formal_ds(1) * b, (a - b).abs().powi(3) / (Expr::one() + b.powi(2))] {
            prop_assume!(e.check().is_ok());
            let s = text(e);
            let back = parse(&s);
            prop_assert_eq!(back.clone().map_err(|_| ()), Ok(e), "text {} parsed to {:?}", s, back.map(text));
        }
    }

    /// `expand` preserves the value (exactly, by the zero test, for rational functions),
    /// is idempotent, and leaves no product of sums behind.
    #[test]
    fn expand_preserves_value(t in tree(false)) {
        let e = build(&t);
        prop_assume!(e.check().is_ok());
        let x = expand(e);
        prop_assume!(x.check().is_ok());
        prop_assert_eq!(zero_test(e - x, 3), Ok(ZeroTest::Zero), "{} vs {}", text(e), text(x));
        prop_assert_eq!(expand(x), x);
        for n in walk::postorder(&[x]) {
            if let Node::Mul(_, fs) = n.node() {
                for &(b, k) in fs.iter() {
                    let sum_base = matches!(b.node(), Node::Add(..));
                    prop_assert!(!(sum_base && k.is_integer() && k.is_positive()), "{}", text(x));
                }
            }
        }
    }

    /// `expand` of transcendental trees agrees numerically.
    #[test]
    fn expand_preserves_value_numerically(t in tree(true), v in point()) {
        let e = build(&t);
        let x = expand(e);
        let (a, b) = (ev(e, v), ev(x, v));
        prop_assume!(a.is_finite() && b.is_finite() && a.abs() < 1e4);
        prop_assert!((a - b).abs() <= 1e-8 * (1.0 + a.abs()), "{a} vs {b}");
    }

    /// `collect` splits the expansion into monomials times coefficients free of the
    /// symbols, and the parts add back up to the expression.
    #[test]
    fn collect_reassembles(t in tree(false)) {
        let s = syms();
        let e = build(&t);
        prop_assume!(e.check().is_ok());
        let parts = collect(e, &[s[0], s[2]]);
        let back = sum(parts.iter().map(|&(m, c)| m * c));
        prop_assert_eq!(zero_test(e - back, 3), Ok(ZeroTest::Zero));
        for w in parts.windows(2) {
            prop_assert!(simplify::cmp(w[0].0, w[1].0).is_lt());
        }
        for (_, c) in parts {
            prop_assert!(!walk::contains(c, s[0]) && !walk::contains(c, s[2]));
        }
    }
}
