//! Printing expressions of the flat model as readable text.

use crate::symbolic::{BinOp, CmpOp, Cond, Expr};
use quote::ToTokens;

/// Writes `e` with the smallest number of parentheses, naming variables and
/// parameters by `var_names` and `param_names`.
pub fn print_expr(e: &Expr, var_names: &[String], param_names: &[String]) -> String {
    Printer {
        var_names,
        param_names,
    }
    .expr(e, 0)
}

/// Writes the condition `c` as [`print_expr`] writes expressions.
pub fn print_cond(c: &Cond, var_names: &[String], param_names: &[String]) -> String {
    Printer {
        var_names,
        param_names,
    }
    .cond(c)
}

struct Printer<'a> {
    var_names: &'a [String],
    param_names: &'a [String],
}

/// Binding strength: sums 1, products 2, unary minus 3, atoms 4.
fn precedence(e: &Expr) -> u8 {
    match e {
        Expr::Bin(BinOp::Add | BinOp::Sub, ..) => 1,
        Expr::Bin(BinOp::Mul | BinOp::Div, ..) => 2,
        Expr::Neg(_) => 3,
        Expr::Const(c) if *c < 0.0 => 3,
        Expr::If(..) => 0,
        _ => 4,
    }
}

impl Printer<'_> {
    fn expr(&self, e: &Expr, min: u8) -> String {
        let text = match e {
            Expr::Const(c) => format_number(*c),
            Expr::Time => "time".to_owned(),
            Expr::Param(i) => self.param_names[*i].clone(),
            Expr::Var(i) => self.var_names[*i].clone(),
            Expr::Der(i) => format!("der({})", self.var_names[*i]),
            Expr::Shared(k) => format!("shared_{k}"),
            Expr::Neg(a) => format!("-{}", self.expr(a, 4)),
            Expr::Bin(op, a, b) => {
                let (p, sym) = match op {
                    BinOp::Add => (1, "+"),
                    BinOp::Sub => (1, "-"),
                    BinOp::Mul => (2, "*"),
                    BinOp::Div => (2, "/"),
                };
                // Left-associative: the right operand of - and / needs a tighter bound.
                let right_min = if matches!(op, BinOp::Sub | BinOp::Div) {
                    p + 1
                } else {
                    p
                };
                format!("{} {sym} {}", self.expr(a, p), self.expr(b, right_min))
            }
            Expr::Call(f, args) => format!("{}({})", f.name(), self.args(args)),
            Expr::Powi(a, n) => format!("powi({}, {n})", self.expr(a, 0)),
            Expr::User(path, args) => {
                let path = path.to_token_stream().to_string().replace(' ', "");
                format!("{path}({})", self.args(args))
            }
            Expr::If(c, a, b) => {
                format!(
                    "if {} {{ {} }} else {{ {} }}",
                    self.cond(c),
                    self.expr(a, 0),
                    self.expr(b, 0)
                )
            }
        };
        if precedence(e) < min {
            format!("({text})")
        } else {
            text
        }
    }

    fn args(&self, args: &[Expr]) -> String {
        args.iter()
            .map(|a| self.expr(a, 0))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn cond(&self, c: &Cond) -> String {
        match c {
            Cond::Cmp(op, a, b) => {
                let sym = match op {
                    CmpOp::Lt => "<",
                    CmpOp::Le => "<=",
                    CmpOp::Gt => ">",
                    CmpOp::Ge => ">=",
                    CmpOp::Eq => "==",
                    CmpOp::Ne => "!=",
                };
                format!("{} {sym} {}", self.expr(a, 1), self.expr(b, 1))
            }
            Cond::And(a, b) => format!("({} && {})", self.cond(a), self.cond(b)),
            Cond::Or(a, b) => format!("({} || {})", self.cond(a), self.cond(b)),
            Cond::Not(a) => format!("!({})", self.cond(a)),
        }
    }
}

/// A number as a modeler would write it: `2`, `0.5`, `1e-6`.
pub fn format_number(c: f64) -> String {
    if c == c.trunc() && c.abs() < 1e15 {
        format!("{c:.0}")
    } else {
        format!("{c}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prints_with_minimal_parentheses() {
        let names = vec!["x".to_owned(), "y".to_owned()];
        let params = vec!["T".to_owned()];
        let bin = |op, a, b| Expr::Bin(op, Box::new(a), Box::new(b));
        // (2 - x) / T
        let e = bin(
            BinOp::Div,
            bin(BinOp::Sub, Expr::Const(2.0), Expr::Var(0)),
            Expr::Param(0),
        );
        assert_eq!(print_expr(&e, &names, &params), "(2 - x) / T");
        // x - (y - 1) keeps its parentheses, x + y*T needs none
        let e = bin(
            BinOp::Sub,
            Expr::Var(0),
            bin(BinOp::Sub, Expr::Var(1), Expr::Const(1.0)),
        );
        assert_eq!(print_expr(&e, &names, &params), "x - (y - 1)");
        let e = bin(
            BinOp::Add,
            Expr::Var(0),
            bin(BinOp::Mul, Expr::Var(1), Expr::Param(0)),
        );
        assert_eq!(print_expr(&e, &names, &params), "x + y * T");
        assert_eq!(print_expr(&Expr::Der(1), &names, &params), "der(y)");
        assert_eq!(format_number(1e-6), "0.000001");
        assert_eq!(format_number(0.25), "0.25");
    }
}
