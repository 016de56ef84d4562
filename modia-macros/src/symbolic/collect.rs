//! Collecting like terms: an expression as a sum `Σ cᵢ·termᵢ + c₀` with
//! numeric coefficients, each term a product of factors in a canonical
//! order, so that terms which cancel symbolically (`y - y`, `0 * der(x)`,
//! `2*x*y - y*x*2`) are seen to cancel.
//!
//! Sums and products are walked with explicit stacks, so a sum of 10⁵
//! terms needs no deep recursion; only sums inside products and function
//! arguments recurse. Products of sums are not expanded, and `x / x` is
//! not cancelled (it is undefined where `x = 0`).

use super::expr::{BinOp, Expr};
use std::collections::HashMap;
use std::fmt::Write;

/// A coefficient whose magnitude is at most this fraction of the largest
/// contribution to it counts as zero (the rounding of `0.1 + 0.2 - 0.3`).
const RELATIVE_ZERO: f64 = 1e-12;

/// One collected term: `coeff · Π factorᵢ^(±1)`.
#[derive(Debug, Clone)]
pub struct Term {
    /// The numeric coefficient.
    pub coeff: f64,
    /// The factors, each in the numerator (`true`) or the denominator, in
    /// canonical order; never empty.
    pub factors: Vec<(Expr, bool)>,
    /// The largest magnitude among the coefficients added into this one.
    scale: f64,
}

/// `Σ terms + constant`, like terms collected, in order of first occurrence.
#[derive(Debug, Clone, Default)]
pub struct Sum {
    /// The non-constant terms whose coefficients do not cancel.
    pub terms: Vec<Term>,
    /// The constant term.
    pub constant: f64,
}

impl Sum {
    /// `e` with its like terms collected; `None` if a coefficient is not
    /// finite (a division by a zero constant), where collecting could drop
    /// a `NaN`.
    pub fn of(e: &Expr) -> Option<Sum> {
        let mut collector = Collector::default();
        collector.add(e);
        collector.finish()
    }

    /// The sum as an expression.
    pub fn to_expr(&self) -> Expr {
        let product = |up: bool, t: &Term| {
            t.factors
                .iter()
                .filter(|f| f.1 == up)
                .map(|f| f.0.clone())
                .reduce(|a, b| Expr::bin(BinOp::Mul, a, b))
        };
        let mut out: Option<Expr> = None;
        for t in &self.terms {
            let mut body = product(true, t).unwrap_or(Expr::Const(1.0));
            if let Some(den) = product(false, t) {
                body = Expr::bin(BinOp::Div, body, den);
            }
            let magnitude = Expr::bin(BinOp::Mul, Expr::Const(t.coeff.abs()), body);
            out = Some(match out {
                None if t.coeff < 0.0 => magnitude.neg(),
                None => magnitude,
                Some(acc) if t.coeff < 0.0 => Expr::bin(BinOp::Sub, acc, magnitude),
                Some(acc) => Expr::bin(BinOp::Add, acc, magnitude),
            });
        }
        match out {
            None => Expr::Const(self.constant),
            Some(acc) => Expr::bin(BinOp::Add, acc, Expr::Const(self.constant)),
        }
    }
}

/// `e` with like terms collected in every sum, also inside function
/// arguments and `if` branches.
pub fn simplify(e: &Expr) -> Expr {
    match e {
        Expr::Bin(..) | Expr::Neg(_) => Sum::of(e).map_or_else(|| e.clone(), |s| s.to_expr()),
        Expr::Const(_)
        | Expr::Time
        | Expr::Param(_)
        | Expr::Var(_)
        | Expr::Der(_)
        | Expr::Shared(_) => e.clone(),
        Expr::Call(f, args) => Expr::Call(*f, args.iter().map(simplify).collect()),
        Expr::User(path, args) => Expr::User(path.clone(), args.iter().map(simplify).collect()),
        Expr::Powi(_, 0) => Expr::Const(1.0),
        Expr::Powi(a, n) => Expr::Powi(Box::new(simplify(a)), *n),
        Expr::If(c, a, b) => Expr::If(c.clone(), Box::new(simplify(a)), Box::new(simplify(b))),
    }
}

#[derive(Default)]
struct Collector {
    terms: Vec<Term>,
    /// The index of each term by the key of its factors.
    index: HashMap<String, usize>,
    constant: f64,
    constant_scale: f64,
}

impl Collector {
    /// Adds the terms of `e`.
    fn add(&mut self, e: &Expr) {
        let mut stack = vec![(e, 1.0)];
        while let Some((e, c)) = stack.pop() {
            match e {
                Expr::Bin(BinOp::Add, a, b) => stack.extend([(&**b, c), (&**a, c)]),
                Expr::Bin(BinOp::Sub, a, b) => stack.extend([(&**b, -c), (&**a, c)]),
                Expr::Neg(a) => stack.push((a, -c)),
                other => {
                    let (k, factors) = product(other);
                    self.add_term(c * k, factors);
                }
            }
        }
    }

    fn add_term(&mut self, coeff: f64, factors: Vec<(Expr, bool)>) {
        if factors.is_empty() {
            self.constant += coeff;
            self.constant_scale = self.constant_scale.max(coeff.abs());
            return;
        }
        let mut key = String::new();
        for (f, up) in &factors {
            key.push(if *up { '*' } else { '/' });
            write_key(f, &mut key);
        }
        match self.index.get(&key) {
            Some(&i) => {
                let t = &mut self.terms[i];
                t.coeff += coeff;
                t.scale = t.scale.max(coeff.abs());
            }
            None => {
                self.index.insert(key, self.terms.len());
                self.terms.push(Term {
                    coeff,
                    factors,
                    scale: coeff.abs(),
                });
            }
        }
    }

    fn finish(mut self) -> Option<Sum> {
        let finite = self.constant.is_finite() && self.terms.iter().all(|t| t.coeff.is_finite());
        if !finite {
            return None;
        }
        self.terms
            .retain(|t| t.coeff.abs() > RELATIVE_ZERO * t.scale);
        if self.constant.abs() <= RELATIVE_ZERO * self.constant_scale {
            self.constant = 0.0;
        }
        Some(Sum {
            terms: self.terms,
            constant: self.constant,
        })
    }
}

/// A product as its numeric coefficient and its other factors, simplified
/// and in canonical order.
fn product(e: &Expr) -> (f64, Vec<(Expr, bool)>) {
    let mut coeff = 1.0;
    let mut factors: Vec<(Expr, bool)> = Vec::new();
    let mut stack = vec![(e, true)];
    while let Some((e, up)) = stack.pop() {
        let factor = match e {
            Expr::Bin(BinOp::Mul, a, b) => {
                stack.extend([(&**b, up), (&**a, up)]);
                continue;
            }
            Expr::Bin(BinOp::Div, a, b) => {
                stack.extend([(&**b, !up), (&**a, up)]);
                continue;
            }
            Expr::Neg(a) => {
                coeff = -coeff;
                stack.push((a, up));
                continue;
            }
            other => simplify(other),
        };
        match factor {
            Expr::Const(k) if up => coeff *= k,
            Expr::Const(k) => coeff /= k,
            f => factors.push((f, up)),
        }
    }
    factors.sort_by_cached_key(|(f, up)| {
        let mut key = String::from(if *up { "*" } else { "/" });
        write_key(f, &mut key);
        key
    });
    (coeff, factors)
}

/// Writes a text that identifies `e` structurally, without recursion.
fn write_key(e: &Expr, out: &mut String) {
    enum Item<'a> {
        Expr(&'a Expr),
        Text(&'static str),
    }
    let mut stack = vec![Item::Expr(e)];
    while let Some(item) = stack.pop() {
        let e = match item {
            Item::Text(t) => {
                out.push_str(t);
                continue;
            }
            Item::Expr(e) => e,
        };
        let _ = match e {
            Expr::Const(c) => write!(out, "{c:e}"),
            Expr::Time => write!(out, "t"),
            Expr::Param(i) => write!(out, "p{i}"),
            Expr::Var(i) => write!(out, "v{i}"),
            Expr::Der(i) => write!(out, "d{i}"),
            Expr::Shared(i) => write!(out, "s{i}"),
            Expr::Neg(a) => {
                stack.extend([Item::Text(")"), Item::Expr(a)]);
                write!(out, "-(")
            }
            Expr::Bin(op, a, b) => {
                stack.extend([
                    Item::Text(")"),
                    Item::Expr(b),
                    Item::Text(","),
                    Item::Expr(a),
                ]);
                write!(out, "{op:?}(")
            }
            Expr::Powi(a, n) => {
                stack.extend([Item::Text(")"), Item::Expr(a)]);
                write!(out, "powi{n}(")
            }
            Expr::Call(_, args) | Expr::User(_, args) => {
                stack.push(Item::Text(")"));
                for a in args.iter().rev() {
                    stack.extend([Item::Expr(a), Item::Text(",")]);
                }
                match e {
                    Expr::Call(f, _) => write!(out, "{}(", f.name()),
                    Expr::User(path, _) => write!(out, "{}(", super::path_key(path)),
                    _ => unreachable!("a call"),
                }
            }
            Expr::If(c, a, b) => {
                stack.extend([
                    Item::Text(")"),
                    Item::Expr(b),
                    Item::Text(","),
                    Item::Expr(a),
                ]);
                write!(out, "if({c:?},")
            }
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::Func;
    use crate::symbolic::build::{b, c, v};

    #[test]
    fn terms_that_cancel_disappear() {
        // y - y, 0 * der(x), der(x) - der(x), 2*x*y - y*x*2
        assert_eq!(simplify(&b(BinOp::Sub, v(0), v(0))), c(0.0));
        assert_eq!(simplify(&b(BinOp::Mul, c(0.0), Expr::Der(1))), c(0.0));
        assert_eq!(simplify(&b(BinOp::Sub, Expr::Der(1), Expr::Der(1))), c(0.0));
        let xy2 = b(BinOp::Mul, b(BinOp::Mul, c(2.0), v(0)), v(1));
        let yx2 = b(BinOp::Mul, b(BinOp::Mul, v(1), v(0)), c(2.0));
        assert_eq!(simplify(&b(BinOp::Sub, xy2, yx2)), c(0.0));
        // (x - x) * y inside a function, 0.1 + 0.2 - 0.3 up to rounding.
        let inner = b(BinOp::Mul, b(BinOp::Sub, v(0), v(0)), v(1));
        assert_eq!(
            simplify(&Expr::Call(Func::Sin, vec![inner])),
            Expr::Call(Func::Sin, vec![c(0.0)])
        );
        let tenths = b(
            BinOp::Sub,
            b(
                BinOp::Add,
                b(BinOp::Mul, c(0.1), v(0)),
                b(BinOp::Mul, c(0.2), v(0)),
            ),
            b(BinOp::Mul, c(0.3), v(0)),
        );
        assert_eq!(simplify(&tenths), c(0.0));
    }

    #[test]
    fn terms_that_remain_are_collected() {
        // 3*y + x - y/2 + 1 → 2.5*y + x + 1
        let e = b(
            BinOp::Add,
            b(
                BinOp::Sub,
                b(BinOp::Add, b(BinOp::Mul, c(3.0), v(1)), v(0)),
                b(BinOp::Div, v(1), c(2.0)),
            ),
            c(1.0),
        );
        let s = Sum::of(&e).unwrap();
        assert_eq!(s.constant, 1.0);
        let coeffs: Vec<(f64, Vec<(Expr, bool)>)> = s
            .terms
            .iter()
            .map(|t| (t.coeff, t.factors.clone()))
            .collect();
        assert_eq!(
            coeffs,
            [(2.5, vec![(v(1), true)]), (1.0, vec![(v(0), true)])]
        );
        assert_eq!(
            s.to_expr(),
            b(
                BinOp::Add,
                b(BinOp::Add, b(BinOp::Mul, c(2.5), v(1)), v(0)),
                c(1.0)
            )
        );
    }

    #[test]
    fn a_long_sum_is_collected_without_deep_recursion() {
        let n = 100_000;
        let mut e = v(0);
        for _ in 1..n {
            e = b(BinOp::Add, e, v(0));
        }
        let s = Sum::of(&e).unwrap();
        assert_eq!(s.terms.len(), 1);
        assert_eq!(s.terms[0].coeff, n as f64);
        // Dropped piecewise: a recursive drop of 10⁵ levels is not what is tested.
        let mut e = e;
        while let Expr::Bin(_, a, _) = e {
            e = *a;
        }
    }

    #[test]
    fn a_division_by_a_zero_constant_is_left_alone() {
        let e = b(BinOp::Mul, c(0.0), b(BinOp::Div, v(0), c(0.0)));
        assert!(Sum::of(&e).is_none());
        assert_eq!(simplify(&e), e);
    }
}
