//! A parser for the `text` form (see [`super::print::text`]): `parse(&text(x)) == x`, the
//! same handle, for every canonical expression.
//!
//! Grammar (Python's precedence, as SymPy's `sympify` reads it):
//!
//! ```text
//! sum     := product (('+' | '-') product)*
//! product := unary (('*' | '/') unary)*
//! unary   := ('-' | '+') unary | power
//! power   := atom ('**' unary)?          // right-associative; -x**2 = -(x**2)
//! atom    := number | name | name '(' sum (',' sum)* ')' | '(' sum ')'
//! ```
//!
//! Numbers are non-negative integers or decimals (`0.25` is the exact rational `1/4`);
//! rationals come in as divisions (`3/2`). Exponents must evaluate to rational numbers.
//! Functions: `sin cos atan atan2 exp log ln sqrt Abs sign` and the formal derivative
//! `D(x, n)` with an integer literal `n`. Every other name is a symbol (created without
//! assumptions if new; an existing symbol keeps its declared positivity). Arithmetic
//! errors (`1/0`) do not fail the parse: they give sticky error nodes, as the operators do.

use super::func::Func;
use super::number::Rational;
use super::simplify;
use super::store::{Expr, Node, Symbol};

/// A syntax error: where it happened and what the parser expected there.
#[derive(thiserror::Error, Debug, Clone, PartialEq, Eq)]
#[error("parse error at byte {pos}: expected {expected}, found {found}")]
pub struct ParseError {
    /// Byte offset into the source where the error was detected.
    pub pos: usize,
    /// What the parser expected at `pos`.
    pub expected: String,
    /// What it found there (a token, or `end of input`).
    pub found: String,
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(Rational),
    Name(String),
    Plus,
    Minus,
    Star,
    Slash,
    Pow,
    LParen,
    RParen,
    Comma,
    End,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::Num(r) => format!("number `{r}`"),
            Tok::Name(n) => format!("name `{n}`"),
            Tok::Plus => "`+`".into(),
            Tok::Minus => "`-`".into(),
            Tok::Star => "`*`".into(),
            Tok::Slash => "`/`".into(),
            Tok::Pow => "`**`".into(),
            Tok::LParen => "`(`".into(),
            Tok::RParen => "`)`".into(),
            Tok::Comma => "`,`".into(),
            Tok::End => "end of input".into(),
        }
    }
}

fn err(pos: usize, expected: &str, found: String) -> ParseError {
    ParseError {
        pos,
        expected: expected.to_string(),
        found,
    }
}

fn lex(src: &str) -> Result<Vec<(Tok, usize)>, ParseError> {
    let bytes = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let start = i;
        match c {
            b' ' | b'\t' | b'\n' | b'\r' => {
                i += 1;
                continue;
            }
            b'0'..=b'9' | b'.' => {
                while i < bytes.len() && bytes[i].is_ascii_digit() {
                    i += 1;
                }
                let int_part = &src[start..i];
                let mut frac_part = "";
                if i < bytes.len() && bytes[i] == b'.' {
                    i += 1;
                    let fs = i;
                    while i < bytes.len() && bytes[i].is_ascii_digit() {
                        i += 1;
                    }
                    frac_part = &src[fs..i];
                }
                if int_part.is_empty() && frac_part.is_empty() {
                    return Err(err(start, "a number", "`.`".into()));
                }
                let digits = format!("{int_part}{frac_part}");
                let overflow = || err(start, "a number that fits i128", src[start..i].into());
                let n: i128 = digits.parse().map_err(|_| overflow())?;
                let d = 10i128
                    .checked_pow(frac_part.len() as u32)
                    .ok_or_else(overflow)?;
                let r = Rational::new(n, d).map_err(|_| overflow())?;
                out.push((Tok::Num(r), start));
                continue;
            }
            b'a'..=b'z' | b'A'..=b'Z' | b'_' => {
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
                out.push((Tok::Name(src[start..i].to_string()), start));
                continue;
            }
            b'*' if bytes.get(i + 1) == Some(&b'*') => {
                out.push((Tok::Pow, start));
                i += 2;
                continue;
            }
            b'^' => {
                // Accepted as a synonym of `**` (never printed).
                out.push((Tok::Pow, start));
            }
            b'+' => out.push((Tok::Plus, start)),
            b'-' => out.push((Tok::Minus, start)),
            b'*' => out.push((Tok::Star, start)),
            b'/' => out.push((Tok::Slash, start)),
            b'(' => out.push((Tok::LParen, start)),
            b')' => out.push((Tok::RParen, start)),
            b',' => out.push((Tok::Comma, start)),
            _ => {
                let ch = src[start..].chars().next().unwrap_or('?');
                return Err(err(
                    start,
                    "a number, a name, an operator or a parenthesis",
                    format!("`{ch}`"),
                ));
            }
        }
        i += 1;
    }
    out.push((Tok::End, src.len()));
    Ok(out)
}

struct Parser {
    toks: Vec<(Tok, usize)>,
    at: usize,
}

impl Parser {
    fn peek(&self) -> &Tok {
        &self.toks[self.at].0
    }
    fn pos(&self) -> usize {
        self.toks[self.at].1
    }
    fn bump(&mut self) -> Tok {
        let t = self.toks[self.at].0.clone();
        if self.at + 1 < self.toks.len() {
            self.at += 1;
        }
        t
    }
    fn fail<T>(&self, expected: &str) -> Result<T, ParseError> {
        Err(err(self.pos(), expected, self.peek().describe()))
    }
    fn expect(&mut self, t: Tok, expected: &str) -> Result<(), ParseError> {
        if *self.peek() == t {
            self.bump();
            Ok(())
        } else {
            self.fail(expected)
        }
    }

    fn sum(&mut self) -> Result<Expr, ParseError> {
        let mut acc = self.product()?;
        loop {
            match self.peek() {
                Tok::Plus => {
                    self.bump();
                    acc += self.product()?;
                }
                Tok::Minus => {
                    self.bump();
                    acc -= self.product()?;
                }
                _ => return Ok(acc),
            }
        }
    }

    fn product(&mut self) -> Result<Expr, ParseError> {
        let mut acc = self.unary()?;
        loop {
            match self.peek() {
                Tok::Star => {
                    self.bump();
                    acc *= self.unary()?;
                }
                Tok::Slash => {
                    self.bump();
                    acc = acc / self.unary()?;
                }
                _ => return Ok(acc),
            }
        }
    }

    fn unary(&mut self) -> Result<Expr, ParseError> {
        match self.peek() {
            Tok::Minus => {
                self.bump();
                Ok(-self.unary()?)
            }
            Tok::Plus => {
                self.bump();
                self.unary()
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<Expr, ParseError> {
        let base = self.atom()?;
        if *self.peek() != Tok::Pow {
            return Ok(base);
        }
        self.bump();
        let pos = self.pos();
        let exp = self.unary()?;
        match exp.node() {
            Node::Num(r) => Ok(base.pow(r)),
            Node::Error(_) => Ok(exp),
            _ => Err(err(
                pos,
                "a rational exponent",
                format!("`{}`", super::print::text::text(exp)),
            )),
        }
    }

    fn atom(&mut self) -> Result<Expr, ParseError> {
        let pos = self.pos();
        match self.bump() {
            Tok::Num(r) => Ok(Expr::num(r)),
            Tok::LParen => {
                let e = self.sum()?;
                self.expect(Tok::RParen, "`)`")?;
                Ok(e)
            }
            Tok::Name(name) => {
                if *self.peek() == Tok::LParen {
                    self.bump();
                    self.call(&name, pos)
                } else if name == "nan" {
                    Err(err(
                        pos,
                        "an expression (`nan` is an error node)",
                        "`nan`".into(),
                    ))
                } else {
                    Ok(Symbol::new(&name).expr())
                }
            }
            t => Err(err(
                pos,
                "a number, a name or `(`",
                t.describe().to_string(),
            )),
        }
    }

    fn call(&mut self, name: &str, pos: usize) -> Result<Expr, ParseError> {
        if name == "D" {
            let x = self.sum()?;
            self.expect(Tok::Comma, "`,` and the derivative order of `D(x, n)`")?;
            let npos = self.pos();
            let n = match self.bump() {
                Tok::Num(r) => r
                    .to_i64()
                    .and_then(|v| u8::try_from(v).ok())
                    .ok_or_else(|| err(npos, "an integer order 0..=255", format!("`{r}`")))?,
                t => return Err(err(npos, "an integer order 0..=255", t.describe())),
            };
            self.expect(Tok::RParen, "`)`")?;
            return Ok(x.formal_ds(n));
        }
        let f = match name {
            "sqrt" => None,
            "ln" => Some(Func::Ln),
            _ => match Func::NAMED.iter().find(|f| f.name() == name) {
                Some(&f) => Some(f),
                None => {
                    return Err(err(
                        pos,
                        "a function (sin cos atan atan2 exp log ln sqrt Abs sign D)",
                        format!("`{name}(`"),
                    ))
                }
            },
        };
        let mut args = vec![self.sum()?];
        while *self.peek() == Tok::Comma {
            self.bump();
            args.push(self.sum()?);
        }
        let arity = f.map_or(1, |f| f.arity());
        if args.len() != arity {
            return self.fail(&format!("{arity} argument(s) to `{name}`, then `)`"));
        }
        self.expect(Tok::RParen, "`,` or `)`")?;
        Ok(match f {
            None => args[0].sqrt(),
            Some(f) => simplify::fun(f, &args),
        })
    }
}

/// Parse the text form back into a canonical expression.
///
/// ```
/// use enbeam_derive::cas::{parse::parse, Expr};
/// let x = Expr::sym("x");
/// assert_eq!(parse("-x**2 + 3/2").unwrap(), -x.powi(2) + Expr::rational(3, 2));
/// assert!(parse("x**y").is_err());
/// ```
pub fn parse(src: &str) -> Result<Expr, ParseError> {
    let toks = lex(src)?;
    let mut p = Parser { toks, at: 0 };
    let e = p.sum()?;
    if *p.peek() != Tok::End {
        return p.fail("an operator or end of input");
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence() {
        let x = Expr::sym("x");
        let y = Expr::sym("y");
        assert_eq!(parse("-x**2").unwrap(), -(x.powi(2)));
        assert_eq!(parse("2**-1").unwrap(), Expr::rational(1, 2));
        assert_eq!(parse("x**2**3").unwrap(), x.powi(8));
        assert_eq!(parse("x - y - x").unwrap(), -y);
        assert_eq!(parse("x / y / x").unwrap(), y.recip());
        assert_eq!(parse("0.25*x").unwrap(), x / 4);
        assert_eq!(
            parse("x**(3/2)").unwrap(),
            x.pow(Rational::new(3, 2).unwrap())
        );
    }

    #[test]
    fn errors_name_the_position() {
        let e = parse("x + * y").unwrap_err();
        assert_eq!(e.pos, 4);
        let e = parse("x**y").unwrap_err();
        assert_eq!(e.pos, 3);
        assert!(e.expected.contains("rational exponent"));
        assert!(parse("sin(x, y)").is_err());
        assert!(parse("foo(x)").is_err());
        assert!(parse("(x").is_err());
        assert!(parse("x $ y").is_err());
        assert!(parse("").is_err());
        assert!(parse("D(x, y)").is_err());
    }
}
