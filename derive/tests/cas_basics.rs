//! Basic canonical-form facts of the CAS.

use enbeam_derive::cas::{eval, Expr, Rational, Symbol};

#[test]
#[allow(clippy::erasing_op)] // `a * 0` is the point of the check
fn canonical_forms() {
    let a = Expr::sym("a");
    let b = Expr::sym("b");
    assert_eq!(a + b, b + a);
    assert_eq!(a * b, b * a);
    assert_eq!(a + a, 2 * a);
    assert_eq!(a * a, a.powi(2));
    assert_eq!(a - a, Expr::zero());
    assert_eq!(a * 0, Expr::zero());
    assert_eq!(a.powi(0), Expr::one());
    assert_eq!((a * b).powi(2) / b, a.powi(2) * b);
    assert_eq!(((a + b) * 2) / 2, a + b);
    let p = Symbol::positive("p").expr();
    assert_eq!(p.powi(2).sqrt(), p);
    assert_eq!(p.abs(), p);
    assert_eq!(Expr::zero().atan2(p), Expr::zero());
    assert_eq!(Expr::zero().sin(), Expr::zero());
    assert_eq!(Expr::zero().cos(), Expr::one());
    assert_eq!(a.powi(2).sqrt(), a.abs());
    assert_eq!(Expr::int(4).sqrt(), Expr::int(2));
    assert!(Expr::zero().recip().check().is_err());
    assert_eq!((a + b) * (a + b).recip(), Expr::one());
    let _ = Rational::HALF;
}

#[test]
fn derivatives() {
    let x = Symbol::new("x");
    let y = Symbol::new("y");
    let (xe, ye) = (x.expr(), y.expr());
    let f = xe.powi(3) * ye + xe.sin();
    assert_eq!(f.diff(x), 3 * xe.powi(2) * ye + xe.cos());
    assert_eq!(f.diff(y), xe.powi(3));
    let g = (xe.powi(2) + ye.powi(2)).sqrt();
    assert_eq!(g.diff(x), xe / g);
    println!("{}", f);
    assert_eq!(f.to_string(), "x**3*y + sin(x)");
    let h = (xe - 2 * ye) / (xe.powi(2) * ye + 1);
    println!("{}", h);
    let v = eval::eval_f64(h, &|s| if s == x { Some(1.0) } else { Some(2.0) }).unwrap();
    assert!((v - (-3.0 / 3.0)).abs() < 1e-15);
}

/// The example in README.md.
#[test]
fn readme_example() {
    let p = Symbol::positive("p");
    let v2 = Expr::sym("v2");
    let kz = v2 / p.expr();
    assert_eq!(kz.diff(p).to_string(), "-v2/p**2");
    assert_eq!(p.expr().powi(2).sqrt(), p.expr());
}
