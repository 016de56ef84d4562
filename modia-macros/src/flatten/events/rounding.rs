//! `floor(e)` and `ceil(e)` of expressions that vary: as in Modelica, each
//! is a discrete state `k = $floor[e]` (`$ceil[e]`), constant between
//! events, which implicit `when` clauses set to the integer at the start
//! and whenever `e` leaves the interval on which that integer is right.
//! For `floor` (`e` in `[k, k + 1)`):
//!
//! ```text
//! when initial()    { k = floor(e); }
//! when e < k        { k = min(floor(e), k - 1); }
//! when e >= k + 1   { k = max(floor(e), k + 1); }
//! ```
//!
//! and for `ceil` (`e` in `(k - 1, k]`) the same with `ceil`, `e <= k - 1`
//! and `e > k`. The runtime locates the relations on `e − k` like any
//! other. It judges a relation whose difference is within its resolution of
//! zero by where the difference is heading, so at an integer (from the
//! start, or at an event of another relation) a clause may fire while
//! `floor(e)` still gives the old integer: the `min` and `max` step past it
//! then, in the direction the relation says. Equal calls share one state.

use super::Lowering;
use crate::flatten::flat::{EventAction, EventTerm, EventWhen};
use crate::symbolic::{BinOp, CmpOp, Expr, Func};
use proc_macro2::TokenStream;

/// One `floor(e)` or `ceil(e)` made a discrete state.
pub(super) struct Rounded {
    /// `Floor` or `Ceil`.
    func: Func,
    /// The argument, rewritten for events.
    arg: Expr,
    /// The discrete state holding the integer.
    state: usize,
    /// Where the call was written.
    tokens: TokenStream,
}

/// The argument of `f(args)` if, in an equation, the call becomes a
/// discrete state: `floor` or `ceil` of an expression of variables or
/// `time`.
pub(super) fn event_argument(f: Func, args: &[Expr]) -> Option<&Expr> {
    match (f, args) {
        (Func::Floor | Func::Ceil, [arg])
            if arg.any(&|s| matches!(s, Expr::Var(_) | Expr::Der(_) | Expr::Time)) =>
        {
            Some(arg)
        }
        _ => None,
    }
}

impl Lowering {
    /// The discrete state that `f(arg)` (`floor` or `ceil`) reads, the one
    /// of an equal call if there was one.
    pub(super) fn rounded(&mut self, f: Func, arg: Expr, tokens: &TokenStream) -> Expr {
        if let Some(r) = self.rounded.iter().find(|r| r.func == f && r.arg == arg) {
            return Expr::Var(r.state);
        }
        let name = format!("${}[{}]", f.name(), self.model.print(&arg));
        let state = self.new_var(name, Some(Expr::Const(0.0)), tokens);
        self.rounded.push(Rounded {
            func: f,
            arg,
            state,
            tokens: tokens.clone(),
        });
        Expr::Var(state)
    }

    /// For every rounded call: `der(k) = 0`, its place among the discrete
    /// variables, and its clauses (after the user's clauses, whose indices
    /// stay those of the source).
    pub(super) fn rounding_clauses(&mut self) {
        for r in std::mem::take(&mut self.rounded) {
            let k = Expr::Var(r.state);
            let shifted = |op: BinOp| Expr::bin(op, k.clone(), Expr::Const(1.0));
            let (below, above) = match r.func {
                Func::Floor => ((CmpOp::Lt, k.clone()), (CmpOp::Ge, shifted(BinOp::Add))),
                _ => ((CmpOp::Le, shifted(BinOp::Sub)), (CmpOp::Gt, k.clone())),
            };
            let name = self.model.vars[r.state].name.clone();
            self.constant_in_time(r.state, r.tokens.clone());
            self.table.discrete.push(name.clone());
            let literal = Expr::Call(r.func, vec![r.arg.clone()]);
            let step = |f: Func, op: BinOp| Expr::Call(f, vec![literal.clone(), shifted(op)]);
            let clauses = [
                (None, "", literal.clone()),
                (Some(below), ".down", step(Func::Min, BinOp::Sub)),
                (Some(above), ".up", step(Func::Max, BinOp::Add)),
            ];
            for (relation, suffix, value) in clauses {
                let (text, condition) = match relation {
                    None => ("initial()".to_owned(), EventTerm::Initial),
                    Some((op, bound)) => {
                        let k = self.relation(op, r.arg.clone(), bound, &r.tokens);
                        (self.table.relations[k].text.clone(), EventTerm::Relation(k))
                    }
                };
                let value = self.signal(format!("$value[{name}]{suffix}"), value, &r.tokens);
                self.table.whens.push(EventWhen {
                    text,
                    condition: vec![condition],
                    actions: vec![EventAction {
                        state: name.clone(),
                        value,
                        tokens: r.tokens.clone(),
                    }],
                });
            }
        }
    }
}
