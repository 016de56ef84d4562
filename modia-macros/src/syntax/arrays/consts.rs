//! Integer constant expressions: sizes, ranges, indices and the
//! conditions of `if` on loop indices, folded while scalarising.

use std::collections::HashMap;
use syn::{BinOp, Expr, UnOp};

/// The integers in scope: the definition's constants and the indices of
/// the enclosing for-equations (an inner index shadows an outer one).
#[derive(Clone, Default)]
pub struct Env {
    values: HashMap<String, i64>,
    /// The sizes of the array literals that parameters default to or are
    /// given, for `size(P, d)`.
    shapes: HashMap<String, Vec<usize>>,
}

/// Why an expression is not an integer constant.
pub enum NotConst {
    /// It uses a name that is not a constant or loop index (a parameter,
    /// a variable), or a construct that is not integer arithmetic.
    Symbolic,
    /// It is integer arithmetic that fails: this message at this span.
    Error(syn::Error),
}

impl Env {
    /// Binds `name` to `value`, shadowing an earlier binding.
    pub fn bind(&mut self, name: &str, value: i64) {
        self.values.insert(name.to_owned(), value);
    }

    /// Records that parameter `name`'s value has the sizes `shape` (empty
    /// for a scalar), which `size(name, d)` reads.
    pub fn shape(&mut self, name: &str, shape: Vec<usize>) {
        self.shapes.insert(name.to_owned(), shape);
    }

    /// The value of `name`, if it is a constant or loop index.
    pub fn get(&self, name: &str) -> Option<i64> {
        self.values.get(name).copied()
    }

    /// The value of the integer expression `e`.
    pub fn eval(&self, e: &Expr) -> Result<i64, NotConst> {
        match e {
            Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Int(i),
                ..
            }) if i.suffix().is_empty() => i.base10_parse::<i64>().map_err(NotConst::Error),
            Expr::Path(p) => p
                .path
                .get_ident()
                .and_then(|i| self.get(&i.to_string()))
                .ok_or(NotConst::Symbolic),
            Expr::Paren(p) => self.eval(&p.expr),
            Expr::Group(g) => self.eval(&g.expr),
            Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => Ok(-self.eval(&u.expr)?),
            Expr::Binary(b) => {
                let (l, r) = (self.eval(&b.left)?, self.eval(&b.right)?);
                let fail = |what: &str| {
                    NotConst::Error(syn::Error::new_spanned(
                        e,
                        format!("{what} in the integer expression `{}`", super::shown(e)),
                    ))
                };
                match b.op {
                    BinOp::Add(_) => l.checked_add(r).ok_or_else(|| fail("overflow")),
                    BinOp::Sub(_) => l.checked_sub(r).ok_or_else(|| fail("overflow")),
                    BinOp::Mul(_) => l.checked_mul(r).ok_or_else(|| fail("overflow")),
                    BinOp::Div(_) if r == 0 => Err(fail("division by zero")),
                    BinOp::Div(_) if l % r != 0 => Err(fail(&format!(
                        "{l} / {r} is not an integer (write `div({l}, {r})` for the integer quotient)"
                    ))),
                    BinOp::Div(_) => Ok(l / r),
                    BinOp::Rem(_) if r == 0 => Err(fail("division by zero")),
                    BinOp::Rem(_) => Ok(l % r),
                    _ => Err(NotConst::Symbolic),
                }
            }
            Expr::Call(c) if c.args.len() == 2 && call_is(c, "size") => self.size(e, c),
            Expr::Call(c) if c.args.len() == 2 && call_is(c, "div") => {
                let (l, r) = (self.eval(&c.args[0])?, self.eval(&c.args[1])?);
                if r == 0 {
                    return Err(NotConst::Error(syn::Error::new_spanned(
                        e,
                        "division by zero in `div`",
                    )));
                }
                Ok(l.div_euclid(r))
            }
            _ => Err(NotConst::Symbolic),
        }
    }

    /// `size(P, d)`: the size of dimension `d` of the array literal that
    /// the parameter `P` has (Modelica's `size`), so that a model's sizes
    /// follow the table it is given.
    fn size(&self, e: &Expr, c: &syn::ExprCall) -> Result<i64, NotConst> {
        let Expr::Path(p) = &c.args[0] else {
            return Err(NotConst::Symbolic);
        };
        let Some(name) = p.path.get_ident().map(|i| i.to_string()) else {
            return Err(NotConst::Symbolic);
        };
        let shape = self.shapes.get(&name).ok_or(NotConst::Symbolic)?;
        let d = self.eval(&c.args[1])?;
        match usize::try_from(d)
            .ok()
            .and_then(|d| shape.get(d.checked_sub(1)?))
        {
            Some(&n) => Ok(n as i64),
            None => Err(NotConst::Error(syn::Error::new_spanned(
                e,
                format!(
                    "`{name}` has {} dimension{}, so `{}` does not exist",
                    shape.len(),
                    if shape.len() == 1 { "" } else { "s" },
                    super::shown(e)
                ),
            ))),
        }
    }

    /// The value of the condition `e` (comparisons of integer expressions
    /// combined with `&&`, `||`, `!`), or `None` if it is not constant.
    pub fn condition(&self, e: &Expr) -> Result<Option<bool>, syn::Error> {
        let int = |e: &Expr| match self.eval(e) {
            Ok(v) => Ok(Some(v)),
            Err(NotConst::Symbolic) => Ok(None),
            Err(NotConst::Error(err)) => Err(err),
        };
        Ok(match e {
            Expr::Paren(p) => self.condition(&p.expr)?,
            Expr::Group(g) => self.condition(&g.expr)?,
            Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Bool(b),
                ..
            }) => Some(b.value),
            Expr::Unary(u) if matches!(u.op, UnOp::Not(_)) => self.condition(&u.expr)?.map(|b| !b),
            Expr::Binary(b) if matches!(b.op, BinOp::And(_) | BinOp::Or(_)) => {
                let (l, r) = (self.condition(&b.left)?, self.condition(&b.right)?);
                match (l, r, b.op) {
                    (Some(l), Some(r), BinOp::And(_)) => Some(l && r),
                    (Some(l), Some(r), _) => Some(l || r),
                    _ => None,
                }
            }
            Expr::Binary(b) => match (int(&b.left)?, int(&b.right)?) {
                (Some(l), Some(r)) => match b.op {
                    BinOp::Eq(_) => Some(l == r),
                    BinOp::Ne(_) => Some(l != r),
                    BinOp::Lt(_) => Some(l < r),
                    BinOp::Le(_) => Some(l <= r),
                    BinOp::Gt(_) => Some(l > r),
                    BinOp::Ge(_) => Some(l >= r),
                    _ => None,
                },
                _ => None,
            },
            _ => None,
        })
    }

    /// The value of `e`, which must be an integer constant expression;
    /// `what` says where it stands, for the error.
    pub fn require(&self, e: &Expr, what: &str) -> syn::Result<i64> {
        self.eval(e).map_err(|err| match err {
            NotConst::Error(err) => err,
            NotConst::Symbolic => syn::Error::new_spanned(
                e,
                format!(
                    "{what} must be a constant integer expression (integer literals, `const` names and loop indices with `+ - * / %`), not `{}`",
                    super::shown(e)
                ),
            ),
        })
    }

    /// The indices of the range `a..=b` or `a..b`, which must be constant.
    pub fn range(&self, e: &Expr, what: &str) -> syn::Result<Vec<i64>> {
        let Expr::Range(r) = e else {
            return Err(syn::Error::new_spanned(
                e,
                format!(
                    "{what} is a range `a..=b` (or `a:b` in brackets), not `{}`",
                    super::shown(e)
                ),
            ));
        };
        let (Some(from), Some(to)) = (&r.start, &r.end) else {
            return Err(syn::Error::new_spanned(
                e,
                format!("{what} needs both ends: `a..=b`"),
            ));
        };
        let from = self.require(from, "the start of a range")?;
        let mut to = self.require(to, "the end of a range")?;
        if matches!(r.limits, syn::RangeLimits::HalfOpen(_)) {
            to -= 1;
        }
        Ok((from..=to).collect())
    }
}

/// The sizes of the array literal `e` (`[[1, 2], [3, 4]]` is `[2, 2]`),
/// empty for anything else; a ragged literal measures its first rows.
pub fn literal_shape(e: &Expr) -> Vec<usize> {
    match e {
        Expr::Array(a) => {
            let mut shape = vec![a.elems.len()];
            if let Some(first) = a.elems.first() {
                shape.extend(literal_shape(first));
            }
            shape
        }
        Expr::Paren(p) => literal_shape(&p.expr),
        Expr::Group(g) => literal_shape(&g.expr),
        _ => Vec::new(),
    }
}

/// The parameters whose sizes `e` measures (`P` of every `size(P, d)`).
pub fn measured(e: &Expr) -> Vec<String> {
    struct Finder(Vec<String>);
    impl<'a> syn::visit::Visit<'a> for Finder {
        fn visit_expr_call(&mut self, c: &'a syn::ExprCall) {
            if call_is(c, "size")
                && let Some(Expr::Path(p)) = c.args.first()
                && let Some(name) = p.path.get_ident()
            {
                self.0.push(name.to_string());
            }
            syn::visit::visit_expr_call(self, c);
        }
    }
    let mut finder = Finder(Vec::new());
    syn::visit::Visit::visit_expr(&mut finder, e);
    finder.0
}

/// Whether `call` calls the plain function `name`.
pub fn call_is(call: &syn::ExprCall, name: &str) -> bool {
    matches!(&*call.func, Expr::Path(p) if p.path.is_ident(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env() -> Env {
        let mut env = Env::default();
        env.bind("N", 20);
        env.bind("i", 3);
        env
    }

    fn eval(src: &str) -> Result<i64, String> {
        env()
            .eval(&syn::parse_str(src).unwrap())
            .map_err(|e| match e {
                NotConst::Symbolic => "symbolic".to_owned(),
                NotConst::Error(e) => e.to_string(),
            })
    }

    #[test]
    fn folds_integer_arithmetic_of_constants_and_indices() {
        assert_eq!(eval("N + 1"), Ok(21));
        assert_eq!(eval("2 * (i - 1) % 3"), Ok(1));
        assert_eq!(eval("N / 4"), Ok(5));
        assert_eq!(eval("div(N, 3)"), Ok(6));
        assert_eq!(eval("-i"), Ok(-3));
        assert_eq!(eval("k + 1"), Err("symbolic".to_owned()));
        assert_eq!(eval("1.5"), Err("symbolic".to_owned()));
        assert!(
            eval("N / 3")
                .unwrap_err()
                .contains("20 / 3 is not an integer")
        );
        let cond = |s: &str| env().condition(&syn::parse_str(s).unwrap()).unwrap();
        let mut shaped = env();
        shaped.shape("table", vec![4, 3]);
        let size = |s: &str| shaped.eval(&syn::parse_str(s).unwrap());
        assert!(matches!(size("size(table, 1)"), Ok(4)));
        assert!(matches!(size("size(table, 2) - 1"), Ok(2)));
        assert!(matches!(size("size(other, 1)"), Err(NotConst::Symbolic)));
        match size("size(table, 3)") {
            Err(NotConst::Error(e)) => assert_eq!(
                e.to_string(),
                "`table` has 2 dimensions, so `size(table, 3)` does not exist"
            ),
            _ => panic!("size(table, 3) evaluated"),
        }
        assert_eq!(
            literal_shape(&syn::parse_str("[[1, 2, 3], [4, 5, 6]]").unwrap()),
            [2, 3]
        );
        assert!(literal_shape(&syn::parse_str("1.5").unwrap()).is_empty());
        assert_eq!(
            measured(&syn::parse_str("size(table, 2) - size(u, 1)").unwrap()),
            ["table", "u"]
        );
        assert_eq!(cond("i == 3 && N > 2"), Some(true));
        assert_eq!(cond("i == 1 || i == N"), Some(false));
        assert_eq!(cond("x > 1"), None);
        let range = env()
            .range(&syn::parse_str("2..=i + 1").unwrap(), "r")
            .unwrap();
        assert_eq!(range, [2, 3, 4]);
        assert!(
            env()
                .range(&syn::parse_str("1..4").unwrap(), "r")
                .unwrap()
                .len()
                == 3
        );
    }
}
