//! `floor(e)` and `ceil(e)` of expressions that vary: as in Modelica, each
//! is a discrete state `k = $floor[e]` (`$ceil[e]`), constant between
//! events, which implicit `when` clauses set to the integer at the start
//! and whenever `e` leaves the interval on which that integer is right:
//!
//! - `floor`: `when initial() || e < k || e >= k + 1 { k = noEvent(floor(e)); }`
//! - `ceil`: `when initial() || e <= k - 1 || e > k { k = noEvent(ceil(e)); }`
//!
//! (each as two clauses, `when initial()` and `when` the relations, which
//! assign the same value).
//!
//! The runtime locates the relations on `e − k` like any other and assigns
//! the new integer from the values before the event. Equal calls share one
//! state.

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
            let [(lower_text, lower), (upper_text, upper)] = [below, above].map(|(op, bound)| {
                let k = self.relation(op, r.arg.clone(), bound, &r.tokens);
                (self.table.relations[k].text.clone(), EventTerm::Relation(k))
            });
            let name = self.model.vars[r.state].name.clone();
            self.constant_in_time(r.state, r.tokens.clone());
            self.table.discrete.push(name.clone());
            let literal = Expr::Call(r.func, vec![r.arg]);
            let value = self.signal(format!("$value[{name}]"), literal, &r.tokens);
            let clause = |text: String, condition: Vec<EventTerm>| EventWhen {
                text,
                condition,
                actions: vec![EventAction {
                    state: name.clone(),
                    value: value.clone(),
                    tokens: r.tokens.clone(),
                }],
            };
            // Two clauses, not one `initial() || ..`: the runtime takes the
            // relations at the initial instant to have held before it, so a
            // relation true from the start would hide the `initial()` edge.
            let initial = clause("initial()".to_owned(), vec![EventTerm::Initial]);
            let leaving = clause(
                format!("{lower_text} || {upper_text}"),
                vec![lower, upper, EventTerm::Or],
            );
            self.table.whens.extend([initial, leaving]);
        }
    }
}
