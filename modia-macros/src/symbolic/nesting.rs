//! How deep rustc recurses to compile the code generated for an expression.
//!
//! Generated code nests as the expression does, and rustc's stack (8 MB)
//! holds only so much: plain Rust overflows it at about 1000 nested
//! parenthesized operators `(x + (x + …))`, 800 nested `if`s or some
//! thousands of nested calls. [`rustc_nesting`] weighs each level by what
//! it costs rustc (measured with rustc 1.9x), so that the compiler can
//! reject, with a message, what rustc would crash on. Long sums and
//! products are balanced trees ([`super::Expr::chain`]) and cost little,
//! and a deep nest of `if`s is emitted flat ([`if_spine`]).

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
        Expr::If(c, a, b) => match if_spine(e) {
            // One block of `if`s side by side.
            Some(spine) => {
                let exits = spine
                    .exits
                    .iter()
                    .map(|x| COMPOUND + cond_nesting(x.cond).max(rustc_nesting(x.value)));
                COMPOUND + exits.max().unwrap_or(0).max(rustc_nesting(spine.last))
            }
            None => COMPOUND + cond_nesting(c).max(rustc_nesting(a)).max(rustc_nesting(b)),
        },
    })
}

/// Nests of at least this many `if`s are emitted flat (shorter ones, the
/// usual `if … elseif …` of a model, stay as written).
pub const IF_SPINE: usize = 16;

/// A nest of `if`s read as a sequence of early exits: each level's
/// shallower branch leaves with its value, the deeper one goes on.
///
/// `if c₁ { a } else { if c₂ { … } else { b } }` is the same as
/// `'l: { if c₁ { break 'l a; } if !c₂ { break 'l b; } … }`, which rustc
/// compiles without nesting and which evaluates only the branch taken, as
/// the nest does.
pub struct IfSpine<'a> {
    /// The levels, outermost first.
    pub exits: Vec<Exit<'a>>,
    /// The value when no exit is taken: the innermost level's deeper branch.
    pub last: &'a Expr,
}

/// One level of an [`IfSpine`]: when `cond` is `taken_when`, the value is `value`.
pub struct Exit<'a> {
    /// The level's condition.
    pub cond: &'a Cond,
    /// `true`: exit when the condition holds (the deeper branch was the
    /// `else`); `false`: when it does not.
    pub taken_when: bool,
    /// The shallower branch.
    pub value: &'a Expr,
}

/// The spine of `e` if it is a nest of at least [`IF_SPINE`] `if`s.
pub fn if_spine(e: &Expr) -> Option<IfSpine<'_>> {
    let mut exits = Vec::new();
    let mut at = e;
    while let Expr::If(c, a, b) = at {
        let then_deeper = match (&**a, &**b) {
            (Expr::If(..), Expr::If(..)) => rustc_nesting(a) > rustc_nesting(b),
            (Expr::If(..), _) => true,
            _ => false,
        };
        let (value, deeper) = if then_deeper { (b, a) } else { (a, b) };
        exits.push(Exit {
            cond: c,
            taken_when: !then_deeper,
            value,
        });
        at = deeper;
    }
    (exits.len() >= IF_SPINE).then_some(IfSpine { exits, last: at })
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
        // A nest of ifs is one flat block.
        assert_eq!(rustc_nesting(&ifs), 2 * COMPOUND + 1);
        let short = Expr::If(
            Box::new(cond.clone()),
            Box::new(Expr::If(Box::new(cond), Box::new(x()), Box::new(x()))),
            Box::new(x()),
        );
        assert_eq!(rustc_nesting(&short), 2 * COMPOUND + 1);
    }

    /// Each level exits with its shallower branch, in either position, and
    /// the innermost deeper branch is the value when no exit is taken.
    #[test]
    fn an_if_nest_is_a_sequence_of_exits() {
        let cond = |k: f64| Cond::Cmp(CmpOp::Lt, Expr::Time, Expr::Const(k));
        let mut e = Expr::Var(0);
        for k in 0..IF_SPINE {
            let (a, b) = (Box::new(e), Box::new(Expr::Const(k as f64)));
            // Odd levels nest in `then`, even ones in `else`.
            let (a, b) = if k.is_multiple_of(2) { (b, a) } else { (a, b) };
            e = Expr::If(Box::new(cond(k as f64)), a, b);
        }
        let spine = if_spine(&e).expect("a spine");
        assert_eq!(spine.exits.len(), IF_SPINE);
        assert_eq!(spine.last, &Expr::Var(0));
        for (level, exit) in spine.exits.iter().enumerate() {
            let k = IF_SPINE - 1 - level;
            assert_eq!(exit.cond, &cond(k as f64));
            assert_eq!(exit.taken_when, k.is_multiple_of(2));
            assert_eq!(exit.value, &Expr::Const(k as f64));
        }
        let Expr::If(_, inner, _) = &e else {
            unreachable!()
        };
        assert!(if_spine(inner).is_none(), "one level short");
    }
}
