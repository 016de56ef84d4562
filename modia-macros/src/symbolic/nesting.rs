//! How deep rustc recurses to compile the code generated for an expression.
//!
//! Generated code nests as the expression does, and rustc's stack (8 MB)
//! holds only so much: plain Rust overflows it at about 1000 nested
//! parenthesized operators `(x + (x + …))`, 800 nested `if`s or some
//! thousands of nested calls. [`rustc_nesting`] weighs each level by what
//! it costs rustc (measured with rustc 1.9x), so that the compiler can
//! reject, with a message, what rustc would crash on. Long sums and
//! products are balanced trees ([`super::Expr::chain`]) and cost little.

use super::{Cond, Expr};

/// The most [`rustc_nesting`] that generated code may have.
pub const RUSTC_NESTING: usize = 4000;

/// The weight of an operator (with its parentheses) or an `if`.
const COMPOUND: usize = 5;

/// The weighted depth of the code generated for `e`: [`COMPOUND`] per
/// operator or `if`, 1 per function call, along the deepest path.
pub fn rustc_nesting(e: &Expr) -> usize {
    crate::stack::deep(|| match e {
        Expr::Const(_)
        | Expr::Time
        | Expr::Param(_)
        | Expr::Var(_)
        | Expr::Der(_)
        | Expr::Shared(_) => 0,
        Expr::Neg(a) => COMPOUND + rustc_nesting(a),
        Expr::Bin(_, a, b) => COMPOUND + rustc_nesting(a).max(rustc_nesting(b)),
        Expr::Powi(a, _) => 1 + rustc_nesting(a),
        Expr::Call(_, args) | Expr::User(_, args) => {
            1 + args.iter().map(rustc_nesting).max().unwrap_or(0)
        }
        Expr::If(c, a, b) => COMPOUND + cond_nesting(c).max(rustc_nesting(a)).max(rustc_nesting(b)),
    })
}

fn cond_nesting(c: &Cond) -> usize {
    crate::stack::deep(|| match c {
        Cond::Cmp(_, a, b) => 1 + rustc_nesting(a).max(rustc_nesting(b)),
        Cond::And(a, b) | Cond::Or(a, b) => COMPOUND + cond_nesting(a).max(cond_nesting(b)),
        Cond::Not(a) => COMPOUND + cond_nesting(a),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::{BinOp, CmpOp, Func};

    #[test]
    fn weighs_operators_and_ifs_over_calls() {
        let x = || Expr::Var(0);
        let sum = Expr::chain(x(), (0..100_000).map(|_| (BinOp::Add, x())).collect());
        assert_eq!(rustc_nesting(&sum), 17 * COMPOUND);
        let mut sines = x();
        for _ in 0..1000 {
            sines = Expr::Call(Func::Sin, vec![sines]);
        }
        assert_eq!(rustc_nesting(&sines), 1000);
        let cond = Cond::Cmp(CmpOp::Lt, Expr::Time, Expr::Const(1.0));
        let mut ifs = x();
        for _ in 0..1000 {
            ifs = Expr::If(
                Box::new(cond.clone()),
                Box::new(ifs),
                Box::new(Expr::Const(0.0)),
            );
        }
        assert_eq!(rustc_nesting(&ifs), 1000 * COMPOUND + 1);
    }
}
