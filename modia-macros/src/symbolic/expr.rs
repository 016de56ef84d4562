//! The expression tree that every compiler pass works on.

/// An arithmetic expression of the flat model.
///
/// Variables and parameters are referred to by their index in the flat
/// model, so passes need no name lookups.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A numeric constant.
    Const(f64),
    /// The independent variable `time`.
    Time,
    /// Parameter number `i`.
    Param(usize),
    /// The value of variable number `i`.
    Var(usize),
    /// The time derivative of variable number `i`.
    Der(usize),
    /// `-e`.
    Neg(Box<Expr>),
    /// `a op b`.
    Bin(BinOp, Box<Expr>, Box<Expr>),
    /// A built-in function.
    Call(Func, Vec<Expr>),
    /// `powi(e, n)`: an integer power.
    Powi(Box<Expr>, i32),
    /// A user's Rust function, generic over the scalar; evaluated, never
    /// solved through.
    User(syn::Path, Vec<Expr>),
    /// `if cond { a } else { b }`.
    If(Box<Cond>, Box<Expr>, Box<Expr>),
    /// Shared local number `k` of generated code, introduced by
    /// common-subexpression elimination ([`super::cse`]).
    Shared(usize),
}

/// The four arithmetic operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
}

/// A condition of an `if` expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Cond {
    /// A comparison of two expressions (on their real parts).
    Cmp(CmpOp, Expr, Expr),
    /// `a && b`.
    And(Box<Cond>, Box<Cond>),
    /// `a || b`.
    Or(Box<Cond>, Box<Cond>),
    /// `!a`.
    Not(Box<Cond>),
}

/// Comparison operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CmpOp {
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `==`
    Eq,
    /// `!=`
    Ne,
}

/// The built-in functions of the language (except `powi`, which takes an
/// integer literal and is [`Expr::Powi`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Ln,
    Sqrt,
    Abs,
    Sign,
    Floor,
    Ceil,
    Min,
    Max,
    Pow,
}

impl Func {
    /// Every built-in function with its name and number of arguments.
    pub const ALL: [(Func, &'static str, usize); 20] = [
        (Func::Sin, "sin", 1),
        (Func::Cos, "cos", 1),
        (Func::Tan, "tan", 1),
        (Func::Asin, "asin", 1),
        (Func::Acos, "acos", 1),
        (Func::Atan, "atan", 1),
        (Func::Atan2, "atan2", 2),
        (Func::Sinh, "sinh", 1),
        (Func::Cosh, "cosh", 1),
        (Func::Tanh, "tanh", 1),
        (Func::Exp, "exp", 1),
        (Func::Ln, "ln", 1),
        (Func::Sqrt, "sqrt", 1),
        (Func::Abs, "abs", 1),
        (Func::Sign, "sign", 1),
        (Func::Floor, "floor", 1),
        (Func::Ceil, "ceil", 1),
        (Func::Min, "min", 2),
        (Func::Max, "max", 2),
        (Func::Pow, "pow", 2),
    ];

    /// The built-in function called `name`, with its arity. `log` is the
    /// natural logarithm, as in Modelica (`ln` is the same function).
    pub fn by_name(name: &str) -> Option<(Func, usize)> {
        let name = if name == "log" { "ln" } else { name };
        Func::ALL
            .iter()
            .find(|(_, n, _)| *n == name)
            .map(|&(f, _, a)| (f, a))
    }

    /// The function's name in the language (and in `modia_runtime::math`).
    pub fn name(self) -> &'static str {
        Func::ALL
            .iter()
            .find(|(f, _, _)| *f == self)
            .map(|&(_, n, _)| n)
            .expect("every Func is listed")
    }
}

/// Chains of more terms than this are built as balanced trees.
const BALANCE_ABOVE: usize = 32;

impl BinOp {
    /// The operator that undoes this one (`+` ↔ `-`, `*` ↔ `/`).
    fn inverse(self) -> BinOp {
        match self {
            BinOp::Add => BinOp::Sub,
            BinOp::Sub => BinOp::Add,
            BinOp::Mul => BinOp::Div,
            BinOp::Div => BinOp::Mul,
        }
    }
}

impl Expr {
    /// `first op₁ t₁ op₂ t₂ …` as written, with operators of one precedence
    /// (`+ -` or `* /`). Up to [`BALANCE_ABOVE`] terms it is the left-deep
    /// tree of the source; a longer chain becomes a balanced tree of the
    /// same value (`a - b - c - d` as `(a - b) - (c + d)`), so that a
    /// 10⁵-term sum is 17 levels deep for every later pass and for rustc.
    pub fn chain(first: Expr, rest: Vec<(BinOp, Expr)>) -> Expr {
        if rest.len() <= BALANCE_ABOVE {
            return rest.into_iter().fold(first, |acc, (op, t)| {
                Expr::Bin(op, Box::new(acc), Box::new(t))
            });
        }
        let (ops, rest): (Vec<BinOp>, Vec<Expr>) = rest.into_iter().unzip();
        let mut terms: Vec<Option<Expr>> = std::iter::once(first).chain(rest).map(Some).collect();
        let n = terms.len();
        balanced(&mut terms, &ops, 0, n, false)
    }

    /// `a op b`, folding constants.
    pub fn bin(op: BinOp, a: Expr, b: Expr) -> Expr {
        match (op, &a, &b) {
            (_, Expr::Const(x), Expr::Const(y)) => Expr::Const(match op {
                BinOp::Add => x + y,
                BinOp::Sub => x - y,
                BinOp::Mul => x * y,
                BinOp::Div => x / y,
            }),
            (BinOp::Add, Expr::Const(z), _) if *z == 0.0 => b,
            (BinOp::Add | BinOp::Sub, _, Expr::Const(z)) if *z == 0.0 => a,
            (BinOp::Sub, Expr::Const(z), _) if *z == 0.0 => b.neg(),
            (BinOp::Mul, Expr::Const(o), _) if *o == 1.0 => b,
            (BinOp::Mul | BinOp::Div, _, Expr::Const(o)) if *o == 1.0 => a,
            (BinOp::Mul, Expr::Const(m), _) if *m == -1.0 => b.neg(),
            (BinOp::Mul | BinOp::Div, _, Expr::Const(m)) if *m == -1.0 => a.neg(),
            _ => Expr::Bin(op, Box::new(a), Box::new(b)),
        }
    }

    /// `-self`, folding constants and double negation.
    #[allow(clippy::should_implement_trait)]
    pub fn neg(self) -> Expr {
        match self {
            Expr::Const(c) => Expr::Const(-c),
            Expr::Neg(e) => *e,
            e => Expr::Neg(Box::new(e)),
        }
    }

    /// The value of an expression of constants and `+ - * /` only (folded
    /// in `f64`), `None` if it refers to anything else. Iterative, so a
    /// long sum does not exhaust the stack.
    pub fn constant_value(&self) -> Option<f64> {
        enum Task<'a> {
            Visit(&'a Expr),
            Neg,
            Bin(BinOp),
        }
        let mut tasks = vec![Task::Visit(self)];
        let mut values: Vec<f64> = Vec::new();
        while let Some(task) = tasks.pop() {
            match task {
                Task::Visit(Expr::Const(c)) => values.push(*c),
                Task::Visit(Expr::Neg(a)) => tasks.extend([Task::Neg, Task::Visit(a)]),
                Task::Visit(Expr::Bin(op, a, b)) => {
                    tasks.extend([Task::Bin(*op), Task::Visit(b), Task::Visit(a)]);
                }
                Task::Visit(_) => return None,
                Task::Neg => {
                    let a = values.pop()?;
                    values.push(-a);
                }
                Task::Bin(op) => {
                    let (b, a) = (values.pop()?, values.pop()?);
                    values.push(match op {
                        BinOp::Add => a + b,
                        BinOp::Sub => a - b,
                        BinOp::Mul => a * b,
                        BinOp::Div => a / b,
                    });
                }
            }
        }
        values.pop()
    }

    /// Calls `f` on this expression and every sub-expression, conditions included.
    pub fn visit(&self, f: &mut impl FnMut(&Expr)) {
        f(self);
        crate::stack::deep(|| match self {
            Expr::Const(_)
            | Expr::Time
            | Expr::Param(_)
            | Expr::Var(_)
            | Expr::Der(_)
            | Expr::Shared(_) => {}
            Expr::Neg(e) | Expr::Powi(e, _) => e.visit(f),
            Expr::Bin(_, a, b) => {
                a.visit(f);
                b.visit(f);
            }
            Expr::Call(_, args) | Expr::User(_, args) => args.iter().for_each(|a| a.visit(f)),
            Expr::If(c, a, b) => {
                c.visit(f);
                a.visit(f);
                b.visit(f);
            }
        })
    }

    /// This expression with every node for which `f` gives a replacement
    /// replaced (outermost first; replacements are not visited again),
    /// conditions included.
    pub fn rewrite(&self, f: &mut impl FnMut(&Expr) -> Option<Expr>) -> Expr {
        if let Some(e) = f(self) {
            return e;
        }
        crate::stack::deep(|| match self {
            Expr::Const(_)
            | Expr::Time
            | Expr::Param(_)
            | Expr::Var(_)
            | Expr::Der(_)
            | Expr::Shared(_) => self.clone(),
            Expr::Neg(a) => Expr::Neg(Box::new(a.rewrite(f))),
            Expr::Powi(a, n) => Expr::Powi(Box::new(a.rewrite(f)), *n),
            Expr::Bin(op, a, b) => Expr::Bin(*op, Box::new(a.rewrite(f)), Box::new(b.rewrite(f))),
            Expr::Call(func, args) => {
                Expr::Call(*func, args.iter().map(|a| a.rewrite(f)).collect())
            }
            Expr::User(p, args) => {
                Expr::User(p.clone(), args.iter().map(|a| a.rewrite(f)).collect())
            }
            Expr::If(c, a, b) => Expr::If(
                Box::new(c.rewrite(f)),
                Box::new(a.rewrite(f)),
                Box::new(b.rewrite(f)),
            ),
        })
    }

    /// Whether `pred` holds for this expression or any sub-expression.
    pub fn any(&self, pred: &impl Fn(&Expr) -> bool) -> bool {
        let mut found = false;
        self.visit(&mut |e| found |= pred(e));
        found
    }
}

/// Terms `lo..hi` of a chain as a balanced tree; `ops[i - 1]` stands before
/// term `i`, inverted where `flip` (the range is subtracted or divided by).
fn balanced(terms: &mut [Option<Expr>], ops: &[BinOp], lo: usize, hi: usize, flip: bool) -> Expr {
    if hi - lo == 1 {
        return terms[lo].take().expect("each term is used once");
    }
    let mid = lo + (hi - lo) / 2;
    let left = balanced(terms, ops, lo, mid, flip);
    let op = if flip {
        ops[mid - 1].inverse()
    } else {
        ops[mid - 1]
    };
    // a − (b + c) = a − b − c: the right half's own operators invert.
    let right = balanced(
        terms,
        ops,
        mid,
        hi,
        flip ^ matches!(op, BinOp::Sub | BinOp::Div),
    );
    Expr::Bin(op, Box::new(left), Box::new(right))
}

impl Cond {
    /// The condition with its expressions rewritten by `f` ([`Expr::rewrite`]).
    pub fn rewrite(&self, f: &mut impl FnMut(&Expr) -> Option<Expr>) -> Cond {
        match self {
            Cond::Cmp(op, a, b) => Cond::Cmp(*op, a.rewrite(f), b.rewrite(f)),
            Cond::And(a, b) => Cond::And(Box::new(a.rewrite(f)), Box::new(b.rewrite(f))),
            Cond::Or(a, b) => Cond::Or(Box::new(a.rewrite(f)), Box::new(b.rewrite(f))),
            Cond::Not(a) => Cond::Not(Box::new(a.rewrite(f))),
        }
    }

    /// Calls `f` on every expression in the condition.
    pub fn visit(&self, f: &mut impl FnMut(&Expr)) {
        match self {
            Cond::Cmp(_, a, b) => {
                a.visit(f);
                b.visit(f);
            }
            Cond::And(a, b) | Cond::Or(a, b) => {
                a.visit(f);
                b.visit(f);
            }
            Cond::Not(a) => a.visit(f),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folds_constants_and_neutral_elements() {
        let x = Expr::Var(0);
        assert_eq!(
            Expr::bin(BinOp::Mul, Expr::Const(2.0), Expr::Const(3.0)),
            Expr::Const(6.0)
        );
        assert_eq!(Expr::bin(BinOp::Add, Expr::Const(0.0), x.clone()), x);
        assert_eq!(
            Expr::bin(BinOp::Sub, Expr::Const(0.0), x.clone()),
            Expr::Neg(Box::new(x.clone()))
        );
        assert_eq!(Expr::bin(BinOp::Div, x.clone(), Expr::Const(1.0)), x);
        assert_eq!(x.clone().neg().neg(), x);
    }

    #[test]
    fn finds_sub_expressions_inside_conditions() {
        let e = Expr::If(
            Box::new(Cond::Cmp(CmpOp::Lt, Expr::Time, Expr::Param(1))),
            Box::new(Expr::Const(1.0)),
            Box::new(Expr::Var(2)),
        );
        assert!(e.any(&|e| *e == Expr::Param(1)));
        assert!(e.any(&|e| *e == Expr::Var(2)));
        assert!(!e.any(&|e| matches!(e, Expr::Der(_))));
    }

    fn eval(e: &Expr) -> f64 {
        crate::symbolic::build::eval(e, &|leaf| panic!("{leaf:?}"))
    }

    fn depth(e: &Expr) -> usize {
        match e {
            Expr::Bin(_, a, b) => 1 + depth(a).max(depth(b)),
            _ => 0,
        }
    }

    #[test]
    fn long_chains_are_balanced_trees_of_the_same_value() {
        // Integers and powers of two: every order of evaluation is exact.
        let sums = |n: usize| -> Vec<(BinOp, Expr)> {
            (1..n)
                .map(|i| {
                    let op = if i % 3 == 1 { BinOp::Sub } else { BinOp::Add };
                    (op, Expr::Const(i as f64))
                })
                .collect()
        };
        let products = |n: usize| -> Vec<(BinOp, Expr)> {
            (1..n)
                .map(|i| {
                    let op = if i % 3 == 0 { BinOp::Mul } else { BinOp::Div };
                    (op, Expr::Const(if i % 2 == 0 { 2.0 } else { 0.5 }))
                })
                .collect()
        };
        for n in [1, 2, 33, 34, 100, 1000, 100_000] {
            for rest in [sums(n), products(n)] {
                let expected = rest.iter().fold(7.0, |acc, (op, t)| {
                    eval(&Expr::Bin(
                        *op,
                        Box::new(Expr::Const(acc)),
                        Box::new(t.clone()),
                    ))
                });
                let e = Expr::chain(Expr::Const(7.0), rest);
                assert_eq!(eval(&e), expected, "{n} terms");
                let bound = if n <= 33 {
                    n - 1
                } else {
                    n.ilog2() as usize + 1
                };
                assert!(depth(&e) <= bound, "{n} terms: depth {}", depth(&e));
            }
        }
    }

    #[test]
    fn knows_every_builtin_with_its_arity() {
        assert_eq!(Func::by_name("atan2"), Some((Func::Atan2, 2)));
        assert_eq!(Func::by_name("ln"), Some((Func::Ln, 1)));
        assert_eq!(Func::by_name("log"), Some((Func::Ln, 1)));
        assert_eq!(Func::by_name("log10"), None);
        for (f, name, _) in Func::ALL {
            assert_eq!(f.name(), name);
        }
    }
}
