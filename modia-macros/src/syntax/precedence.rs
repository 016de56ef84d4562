//! Modelica's precedence for the power operator `^`.
//!
//! Equations are parsed as Rust expressions, where `^` (exclusive or)
//! binds more loosely than `+ - * /` and unary minus more tightly than
//! everything: `R * i^2` parses as `(R * i) ^ 2` and `-x^2` as `(-x) ^ 2`.
//! In Modelica `^` binds tightest, so [`reassociate`] reads the operators
//! of an arithmetic expression again in that order before it is lowered:
//! `R * (i ^ 2)` and `-(x ^ 2)`. `a ^ b ^ c` is ambiguous in Modelica and
//! an error here.

use syn::{BinOp, Expr, ExprBinary, ExprUnary, UnOp};

/// One item of an arithmetic expression read left to right.
enum Item<'a> {
    /// An operand that is not itself arithmetic (a name, a number, a call,
    /// a parenthesized expression, an `if`).
    Operand(&'a Expr),
    /// A binary operator.
    Op(&'a BinOp),
    /// A unary minus.
    Neg(&'a UnOp),
}

/// Whether `e` is an operator node of an arithmetic expression.
fn arithmetic(e: &Expr) -> bool {
    match e {
        Expr::Binary(b) => matches!(
            b.op,
            BinOp::Add(_) | BinOp::Sub(_) | BinOp::Mul(_) | BinOp::Div(_) | BinOp::BitXor(_)
        ),
        Expr::Unary(u) => matches!(u.op, UnOp::Neg(_)),
        _ => false,
    }
}

/// `e` with its operators in Modelica's precedence, or `None` when Rust's
/// reading of it is already Modelica's (there is no `^` whose operands are
/// arithmetic, or a `^` with a negated base).
pub fn reassociate(e: &Expr) -> syn::Result<Option<Expr>> {
    let items = read(e);
    let misread = walk(e).any(|node| match node {
        Expr::Binary(b) if matches!(b.op, BinOp::BitXor(_)) => {
            arithmetic(&b.left) || (arithmetic(&b.right) && !matches!(*b.right, Expr::Unary(_)))
        }
        _ => false,
    });
    if !misread {
        return Ok(None);
    }
    let mut parser = Parser { items, at: 0 };
    let rebuilt = parser.sum()?;
    Ok(Some(rebuilt))
}

/// The operator nodes of the arithmetic expression `e`, without recursion
/// (a sum of 10⁵ terms nests 10⁵ deep).
fn walk(e: &Expr) -> impl Iterator<Item = &Expr> {
    let mut stack = vec![e];
    std::iter::from_fn(move || {
        let node = stack.pop()?;
        match node {
            Expr::Binary(b) if arithmetic(node) => {
                stack.extend([&*b.left, &*b.right].into_iter().filter(|c| arithmetic(c)));
            }
            Expr::Unary(u) if arithmetic(&u.expr) => stack.push(&u.expr),
            _ => {}
        }
        Some(node)
    })
}

/// The items of `e` left to right, without recursion.
fn read(e: &Expr) -> Vec<Item<'_>> {
    enum Work<'a> {
        Visit(&'a Expr),
        Emit(&'a BinOp),
    }
    let mut items = Vec::new();
    let mut work = vec![Work::Visit(e)];
    while let Some(next) = work.pop() {
        match next {
            Work::Emit(op) => items.push(Item::Op(op)),
            Work::Visit(node) if !arithmetic(node) => items.push(Item::Operand(node)),
            Work::Visit(Expr::Binary(b)) => {
                work.extend([
                    Work::Visit(&b.right),
                    Work::Emit(&b.op),
                    Work::Visit(&b.left),
                ]);
            }
            Work::Visit(Expr::Unary(u)) => {
                items.push(Item::Neg(&u.op));
                work.push(Work::Visit(&u.expr));
            }
            Work::Visit(_) => unreachable!("arithmetic nodes are binary or unary"),
        }
    }
    items
}

/// Precedence climbing over the items: sums of products of (negated)
/// powers, `^` not associative.
struct Parser<'a> {
    items: Vec<Item<'a>>,
    at: usize,
}

impl Parser<'_> {
    /// `product (('+' | '-') product)*`.
    fn sum(&mut self) -> syn::Result<Expr> {
        let mut left = self.product()?;
        while let Some(op) = self.op(|op| matches!(op, BinOp::Add(_) | BinOp::Sub(_))) {
            left = binary(left, op, self.product()?);
        }
        Ok(left)
    }

    /// `negation (('*' | '/') negation)*`.
    fn product(&mut self) -> syn::Result<Expr> {
        let mut left = self.negation()?;
        while let Some(op) = self.op(|op| matches!(op, BinOp::Mul(_) | BinOp::Div(_))) {
            left = binary(left, op, self.negation()?);
        }
        Ok(left)
    }

    /// `'-' negation | operand ('^' exponent)?`.
    fn negation(&mut self) -> syn::Result<Expr> {
        if let Some(neg) = self.neg() {
            return Ok(unary(neg, self.negation()?));
        }
        let base = self.operand();
        let Some(op) = self.op(|op| matches!(op, BinOp::BitXor(_))) else {
            return Ok(base);
        };
        let power = binary(base, op, self.exponent());
        if let Some(again) = self.op(|op| matches!(op, BinOp::BitXor(_))) {
            return Err(syn::Error::new_spanned(
                again,
                "`a ^ b ^ c` is ambiguous: write `(a ^ b) ^ c` or `a ^ (b ^ c)`",
            ));
        }
        Ok(power)
    }

    /// `'-' exponent | operand`.
    fn exponent(&mut self) -> Expr {
        match self.neg() {
            Some(neg) => unary(neg, self.exponent()),
            None => self.operand(),
        }
    }

    fn operand(&mut self) -> Expr {
        let Some(Item::Operand(e)) = self.items.get(self.at) else {
            unreachable!("the items of an expression alternate operands and operators");
        };
        self.at += 1;
        (*e).clone()
    }

    fn op(&mut self, wanted: impl Fn(&BinOp) -> bool) -> Option<BinOp> {
        match self.items.get(self.at) {
            Some(Item::Op(op)) if wanted(op) => {
                self.at += 1;
                Some(**op)
            }
            _ => None,
        }
    }

    fn neg(&mut self) -> Option<UnOp> {
        match self.items.get(self.at) {
            Some(Item::Neg(op)) => {
                self.at += 1;
                Some(**op)
            }
            _ => None,
        }
    }
}

fn binary(left: Expr, op: BinOp, right: Expr) -> Expr {
    Expr::Binary(ExprBinary {
        attrs: Vec::new(),
        left: Box::new(left),
        op,
        right: Box::new(right),
    })
}

fn unary(op: UnOp, expr: Expr) -> Expr {
    Expr::Unary(ExprUnary {
        attrs: Vec::new(),
        op,
        expr: Box::new(expr),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use quote::ToTokens;

    /// The expression as Modelica reads it, fully parenthesized.
    fn modelica(src: &str) -> String {
        let e: Expr = syn::parse_str(src).unwrap();
        let e = reassociate(&e).unwrap().unwrap_or(e);
        shown(&e)
    }

    fn shown(e: &Expr) -> String {
        match e {
            Expr::Binary(b) => format!(
                "({} {} {})",
                shown(&b.left),
                b.op.to_token_stream(),
                shown(&b.right)
            ),
            Expr::Unary(u) => format!("(-{})", shown(&u.expr)),
            other => other.to_token_stream().to_string(),
        }
    }

    #[test]
    fn power_binds_tighter_than_products_and_negation() {
        assert_eq!(modelica("R * i^2"), "(R * (i ^ 2))");
        assert_eq!(modelica("-x^2"), "(-(x ^ 2))");
        assert_eq!(
            modelica("a + b * c^d / e - f"),
            "((a + ((b * (c ^ d)) / e)) - f)"
        );
        assert_eq!(modelica("2 * -x^2"), "(2 * (-(x ^ 2)))");
        assert_eq!(modelica("x^-2 * y"), "((x ^ (-2)) * y)");
        assert_eq!(modelica("(a + b)^2"), "((a + b) ^ 2)");
        assert_eq!(modelica("a^2 + b^2"), "((a ^ 2) + (b ^ 2))");
    }

    #[test]
    fn what_rust_reads_as_modelica_does_stays() {
        for src in ["a + b * c", "-a * b", "a ^ b", "(a * b) ^ c", "x ^ -2"] {
            let e: Expr = syn::parse_str(src).unwrap();
            assert!(reassociate(&e).unwrap().is_none(), "{src}");
        }
    }

    #[test]
    fn a_chain_of_powers_is_ambiguous() {
        let e: Expr = syn::parse_str("a ^ b ^ c * d").unwrap();
        let err = reassociate(&e).unwrap_err();
        assert_eq!(
            err.to_string(),
            "`a ^ b ^ c` is ambiguous: write `(a ^ b) ^ c` or `a ^ (b ^ c)`"
        );
    }

    #[test]
    fn a_long_sum_with_a_power_is_read_without_recursion() {
        let src = format!("{} + x^2", vec!["x"; 100_000].join(" + "));
        let e: Expr = crate::stack::entry(|| syn::parse_str(&src).unwrap());
        let items = read(&e).len();
        assert_eq!(items, 2 * 100_002 - 1);
        let rebuilt = crate::stack::entry(|| reassociate(&e).unwrap().expect("misread"));
        let Expr::Binary(top) = &rebuilt else {
            panic!()
        };
        assert_eq!(shown(&top.right), "(x ^ 2)");
        crate::stack::entry(|| drop((e, rebuilt)));
    }
}
