//! Known values: LaTeX strings, Taylor coefficients, and errors (never panics) for
//! overflow, division by zero and bad input.

use enbeam_derive::cas::eval::{eval_exact, eval_f64, zero_test};
use enbeam_derive::cas::expand::{coefficient, collect, expand};
use enbeam_derive::cas::parse::parse;
use enbeam_derive::cas::print::latex::{latex, latex_with};
use enbeam_derive::cas::print::text::text;
use enbeam_derive::cas::series::series;
use enbeam_derive::cas::{product, walk, CasError, Expr, Rational, Symbol};

fn r(n: i128, d: i128) -> Rational {
    Rational::new(n, d).unwrap()
}

#[test]
fn latex_of_known_expressions() {
    let p = Symbol::positive("p").expr();
    let (u1, v2, w2, g1) = (
        Expr::sym("u1"),
        Expr::sym("v2"),
        Expr::sym("w2"),
        Expr::sym("g1"),
    );
    let (ei, iy, rho) = (Expr::sym("E"), Expr::sym("Iy"), Expr::sym("rho"));
    let (x, y) = (Expr::sym("x"), Expr::sym("y"));
    let one = Expr::one();
    let cases: Vec<(Expr, &str)> = vec![
        (ei * iy * v2 / p.powi(2), r"\frac{E I_{y} v''}{p^{2}}"),
        ((u1 + one).sqrt(), r"\sqrt{u' + 1}"),
        (
            -(x.powi(2)) / 2 + Expr::rational(3, 2) * y,
            r"\frac{3 y}{2} - \frac{x^{2}}{2}",
        ),
        (
            (x + y).powi(2) / (x - y),
            r"\frac{\left(x + y\right)^{2}}{x - y}",
        ),
        (
            x.sin().powi(2) + x.cos(),
            r"\sin^{2}\left(x\right) + \cos\left(x\right)",
        ),
        (
            y.atan2(x) + x.atan() + x.ln() + x.abs() + x.exp(),
            r"\arctan\left(x\right) + \operatorname{atan2}\left(y, x\right) + \exp\left(x\right) + \ln\left(x\right) + \left|x\right|",
        ),
        (
            (v2 * w2 / p).formal_ds(1),
            r"\left\langle \frac{v'' w''}{p} \right\rangle'",
        ),
        (
            (v2 * w2).formal_ds(2) - v2.formal_ds(4),
            r"\left\langle v'' w'' \right\rangle'' - \left\langle v'' \right\rangle^{(4)}",
        ),
        (
            rho * Expr::sym("v1_t").powi(2) + Expr::sym("u_tt") + Expr::sym("u4").powi(2),
            r"\ddot{u} + \left(u^{(4)}\right)^{2} + \rho \dot{v}'^{2}",
        ),
        (
            Expr::sym("kappa_x").powi(2) * g1 + Expr::sym("Omega") + Expr::sym("g0"),
            r"\Omega + \gamma + \gamma' \kappa_{x}^{2}",
        ),
        (
            Expr::sym("alpha") + Expr::sym("beta") * Expr::sym("delta") + Expr::sym("epsilon"),
            r"\alpha + \epsilon + \beta \delta",
        ),
        (
            Expr::sym("g2") * Expr::sym("Iz") * Expr::sym("sigma"),
            r"I_{z} \gamma'' \sigma",
        ),
        (x.recip(), r"\frac{1}{x}"),
        (-x.recip() * y.sqrt(), r"-\frac{\sqrt{y}}{x}"),
        (Expr::int(2).sqrt() * 3, r"3 \sqrt{2}"),
        (
            Expr::int(2).pow(r(2, 3)) * 3 * x,
            r"3 \cdot 2^{\frac{2}{3}} x",
        ),
        (
            (x + one).pow(r(-3, 2)),
            r"\frac{1}{\left(x + 1\right)^{\frac{3}{2}}}",
        ),
        ((x + one).pow(r(1, 3)), r"\sqrt[3]{x + 1}"),
        (-(x + y) * 2, r"-2 \left(x + y\right)"),
        (
            (x * y).powi(-2) * Expr::rational(-3, 5),
            r"-\frac{3}{5 x^{2} y^{2}}",
        ),
        (u1.powi(2) - Expr::rational(1, 2), r"u'^{2} - \frac{1}{2}"),
    ];
    for (e, want) in cases {
        assert_eq!(latex(e), want, "latex of {}", text(e));
    }
    let hooked = latex_with(Expr::sym("EA") * x, &|n| {
        (n == "EA").then(|| "EA_0".to_string())
    });
    assert_eq!(hooked, "EA_0 x");
}

#[test]
fn taylor_coefficients() {
    let x = Symbol::new("x");
    let xe = x.expr();
    let a = Expr::sym("a");
    let one = Expr::one();
    let poly = |cs: &[(i128, i128)]| {
        enbeam_derive::cas::sum(
            cs.iter()
                .enumerate()
                .map(|(k, &(n, d))| Expr::num(r(n, d)) * xe.powi(k as i64)),
        )
    };
    // exp, sin, cos, 1/(1-x), sqrt(1+x), ln(1+x), atan.
    assert_eq!(
        series(xe.exp(), x, 5),
        poly(&[(1, 1), (1, 1), (1, 2), (1, 6), (1, 24), (1, 120)])
    );
    assert_eq!(
        series(xe.sin(), x, 7),
        poly(&[
            (0, 1),
            (1, 1),
            (0, 1),
            (-1, 6),
            (0, 1),
            (1, 120),
            (0, 1),
            (-1, 5040)
        ])
    );
    assert_eq!(
        series(xe.cos(), x, 6),
        poly(&[(1, 1), (0, 1), (-1, 2), (0, 1), (1, 24), (0, 1), (-1, 720)])
    );
    assert_eq!(
        series((one - xe).recip(), x, 4),
        poly(&[(1, 1), (1, 1), (1, 1), (1, 1), (1, 1)])
    );
    assert_eq!(
        series((one + xe).sqrt(), x, 4),
        poly(&[(1, 1), (1, 2), (-1, 8), (1, 16), (-5, 128)])
    );
    assert_eq!(
        series((one + xe).ln(), x, 4),
        poly(&[(0, 1), (1, 1), (-1, 2), (1, 3), (-1, 4)])
    );
    assert_eq!(
        series(xe.atan(), x, 5),
        poly(&[(0, 1), (1, 1), (0, 1), (-1, 3), (0, 1), (1, 5)])
    );
    // Symbolic coefficients: exp(a x) = 1 + a x + a^2 x^2 / 2.
    assert_eq!(
        series((a * xe).exp(), x, 2),
        one + a * xe + a.powi(2) * xe.powi(2) / 2
    );
    // A polynomial is its own series once the order reaches its degree.
    let q = expand((xe + a).powi(3));
    assert_eq!(expand(series(q, x, 3)), q);
    assert_eq!(series(q, x, 0), a.powi(3));
    // Singular at zero: errors, not panics.
    assert_eq!(series(xe.ln(), x, 2).check(), Err(CasError::NotReal));
    assert_eq!(
        series(xe.sqrt(), x, 1).check(),
        Err(CasError::DivisionByZero)
    );
    assert_eq!(
        series(xe.recip(), x, 1).check(),
        Err(CasError::DivisionByZero)
    );
    // k! leaves i128 beyond order 33.
    assert_eq!(series(xe.exp(), x, 40).check(), Err(CasError::Overflow));
}

#[test]
fn expand_and_collect() {
    let (x, y) = (Symbol::new("x"), Symbol::new("y"));
    let (xe, ye) = (x.expr(), y.expr());
    let a = Expr::sym("a");
    let e = (xe + ye).powi(2) * (a + Expr::one());
    assert_eq!(
        collect(e, &[x, y]),
        vec![
            (xe.powi(2), a + Expr::one()),
            (xe * ye, 2 * a + Expr::int(2)),
            (ye.powi(2), a + Expr::one()),
        ]
    );
    // With respect to x alone, x y is the monomial x with coefficient y.
    assert_eq!(coefficient(e, x), expand(2 * ye * (a + Expr::one())));
    assert_eq!(coefficient(xe.powi(2) + xe.sin(), x), Expr::zero());
    assert_eq!(coefficient(a * xe + xe * ye + ye, x), a + ye);
    // Expansion inside functions and under negative powers.
    assert_eq!(
        expand(((xe + Expr::one()).powi(2)).sin() / (xe + ye)),
        (xe.powi(2) + Expr::int(2) * xe + Expr::one()).sin() / (xe + ye)
    );
}

#[test]
fn errors_not_panics() {
    let x = Expr::sym("x");
    // 0^(-1), 1/0, 0^(-1/2): division by zero.
    assert_eq!(Expr::zero().powi(-1).check(), Err(CasError::DivisionByZero));
    assert_eq!((x / Expr::zero()).check(), Err(CasError::DivisionByZero));
    assert_eq!(
        Expr::zero().pow(r(-1, 2)).check(),
        Err(CasError::DivisionByZero)
    );
    assert_eq!(Expr::rational(1, 0).check(), Err(CasError::DivisionByZero));
    // Huge rational products overflow i128.
    let big = Expr::num(r(i128::MAX / 3, 1));
    assert_eq!((big * Expr::int(4)).check(), Err(CasError::Overflow));
    assert_eq!((big * x * big).check(), Err(CasError::Overflow));
    assert_eq!(Expr::int(10).powi(40).check(), Err(CasError::Overflow));
    assert_eq!(
        product((0..200).map(|_| Expr::int(3))).check(),
        Err(CasError::Overflow)
    );
    let huge = x.pow(r(i128::MAX / 2, 1));
    assert_eq!((huge * huge * huge).check(), Err(CasError::Overflow));
    assert_eq!((big + big + big + big).check(), Err(CasError::Overflow));
    // Errors are sticky through every operation.
    let err = Expr::zero().recip();
    for e in [
        err + x,
        err * x,
        err.sin(),
        err.powi(2),
        err.diff(Symbol::new("x")),
        err.subs(&[(x, Expr::one())]),
        expand(err),
        -err,
    ] {
        assert_eq!(e.check(), Err(CasError::DivisionByZero));
    }
    assert!(!text(err).is_empty());
    assert!(!latex(err).is_empty());
    // No real value.
    assert_eq!(Expr::int(-1).sqrt().check(), Err(CasError::NotReal));
    assert_eq!(Expr::zero().ln().check(), Err(CasError::NotReal));
    // Evaluation reports instead of panicking.
    let none = |_: Symbol| None;
    assert_eq!(eval_f64(x, &none), Err(CasError::Unbound));
    assert_eq!(
        eval_exact(x.sin(), &|_| Some(r(1, 2))),
        Err(CasError::NotExact)
    );
    assert_eq!(
        eval_exact(x.recip(), &|_| Some(Rational::ZERO)),
        Err(CasError::DivisionByZero)
    );
    assert_eq!(
        eval_exact(x.powi(30), &|_| Some(r(1 << 20, 1))),
        Err(CasError::Overflow)
    );
    assert!(zero_test(err, 3).is_err());
    assert_eq!(
        x.formal_ds(1).diff(Symbol::new("x")).check(),
        Err(CasError::Formal)
    );
}

#[test]
fn parse_errors_name_position_and_expectation() {
    let e = parse("x + (y * ").unwrap_err();
    assert_eq!(e.pos, 9);
    assert!(e.expected.contains("number"), "{e}");
    let e = parse("x**y").unwrap_err();
    assert_eq!((e.pos, e.expected.as_str()), (3, "a rational exponent"));
    let e = parse("sin(x))").unwrap_err();
    assert_eq!(e.pos, 6);
    let e = parse("atan2(x)").unwrap_err();
    assert!(e.expected.contains("2 argument"), "{e}");
    assert!(parse("x @ y").unwrap_err().to_string().contains("byte 2"));
    assert!(parse("99999999999999999999999999999999999999999").is_err());
    // Arithmetic errors are not syntax errors: they parse to error nodes.
    assert_eq!(parse("1/0").unwrap().check(), Err(CasError::DivisionByZero));
    // Python precedence: unary minus binds looser than `**`.
    let x = Expr::sym("x");
    assert_eq!(parse("-x**2").unwrap(), -(x.powi(2)));
    assert_eq!(parse("(-x)**2").unwrap(), x.powi(2));
    assert_eq!(
        parse("D(x**2, 2) + log(x) - ln(x)").unwrap(),
        x.powi(2).formal_ds(2)
    );
}

#[test]
fn deep_expressions_do_not_overflow_the_stack() {
    // A 20 000-level chain on the default test-thread stack: diff, subs, expand, postorder
    // and eval use explicit stacks. (Each level adds `k x` so that the derivative is a sum
    // `cos(e) e' + k` a level: a pure chain `sin(sin(...))` would give one flattened
    // product of all the cosines, quadratic in the depth.)
    let x = Symbol::new("x");
    let mut e = x.expr();
    for k in 1..=20_000 {
        e = e.sin() + Expr::int(k) * x.expr();
    }
    let d = e.diff(x);
    assert!(walk::dag_size(&[d]) > 20_000);
    let s = e.subs(&[(x.expr(), Expr::zero())]);
    assert!(s.check().is_ok());
    let v = eval_f64(d, &|_| Some(0.5)).unwrap();
    assert!(v.is_finite());
    assert!(expand(e).check().is_ok());
}
