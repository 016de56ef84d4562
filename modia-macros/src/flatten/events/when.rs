//! `when` clauses: conditions in postfix order over relations and clocks,
//! and one observed value per statement.

use super::Lowering;
use super::rewrite::Place;
use crate::flatten::flat::{
    EventAction, EventSample, EventTerm, EventWhen, FlatAction, FlatWhen, WhenCond,
};
use crate::symbolic::Expr;
use crate::syntax::Assignment;
use proc_macro2::TokenStream;

impl Lowering {
    /// Lowers every clause, checking that each variable is assigned by one
    /// statement only, and with the right statement for its kind.
    pub(super) fn whens(&mut self, whens: &[FlatWhen]) {
        let mut assigned: Vec<(usize, String)> = Vec::new();
        for clause in whens {
            let mut condition = Vec::new();
            self.postfix(&clause.cond, &clause.tokens, &mut condition);
            let actions = clause
                .actions
                .iter()
                .filter_map(|a| {
                    let earlier = assigned.iter().find(|(v, _)| *v == a.target);
                    if let Some((_, by)) = earlier {
                        let name = &self.model.vars[a.target].name;
                        self.errors.spanned(
                            &a.tokens,
                            format!("`{name}` is already assigned by `when {by}`; a variable is assigned by one statement of one `when` clause (combine the conditions with `||`)"),
                        );
                        return None;
                    }
                    assigned.push((a.target, clause.text.clone()));
                    self.action(a)
                })
                .collect();
            self.table.whens.push(EventWhen {
                text: clause.text.clone(),
                condition,
                actions,
            });
        }
    }

    /// Appends the postfix terms of `cond` to `out`.
    fn postfix(&mut self, cond: &WhenCond, tokens: &TokenStream, out: &mut Vec<EventTerm>) {
        crate::stack::deep(|| match cond {
            WhenCond::Relation(op, a, b) => {
                let a = self.rewrite(a, Place::When, tokens);
                let b = self.rewrite(b, Place::When, tokens);
                out.push(EventTerm::Relation(self.relation(*op, a, b, tokens)));
            }
            WhenCond::Sample {
                start,
                interval,
                text,
                tokens,
            } => out.push(EventTerm::Sample(
                self.sample(start, interval, text, tokens),
            )),
            WhenCond::Initial => out.push(EventTerm::Initial),
            WhenCond::Terminal => out.push(EventTerm::Terminal),
            WhenCond::And(a, b) | WhenCond::Or(a, b) => {
                self.postfix(a, tokens, out);
                self.postfix(b, tokens, out);
                out.push(if matches!(cond, WhenCond::And(..)) {
                    EventTerm::And
                } else {
                    EventTerm::Or
                });
            }
            WhenCond::Not(a) => {
                self.postfix(a, tokens, out);
                out.push(EventTerm::Not);
            }
        })
    }

    /// The index of a new clock `sample(start, interval)`, whose arguments
    /// must be expressions of parameters.
    fn sample(&mut self, start: &Expr, interval: &Expr, text: &str, tokens: &TokenStream) -> usize {
        let k = self.table.samples.len();
        let mut signal = |what: &str, e: &Expr| {
            let e = self.rewrite(e, Place::When, tokens);
            if e.any(&|s| matches!(s, Expr::Var(_) | Expr::Der(_) | Expr::Time)) {
                self.errors.spanned(
                    tokens,
                    format!("`{text}`: the {what} of a clock must be an expression of parameters and numbers, fixed for the whole simulation (use a relation such as `time >= t_next` for a time that varies)"),
                );
            }
            self.signal(format!("$sample[{k}].{what}"), e, tokens)
        };
        let start = signal("start", start);
        let interval = signal("interval", interval);
        self.table.samples.push(EventSample {
            text: text.to_owned(),
            start,
            interval,
        });
        k
    }

    /// One statement: its value as a new observed variable; `None` (with
    /// an error) for a `reinit` of a discrete variable or an assignment
    /// of a continuous one.
    fn action(&mut self, a: &FlatAction) -> Option<EventAction> {
        let var = &self.model.vars[a.target];
        let name = var.name.clone();
        let message = match (a.kind, var.discrete) {
            (Assignment::Reinit, true) => Some(format!(
                "`{name}` is a discrete variable: assign it, `{name} = value;`, instead of `reinit` (which is for continuous states)"
            )),
            (Assignment::Discrete, false) => Some(format!(
                "`{name}` is not a discrete variable: a `when` clause changes a state with `reinit({name}, value);`, and assigns only variables declared `discrete var {name};`"
            )),
            _ => None,
        };
        if let Some(message) = message {
            self.errors.spanned(&a.tokens, message);
            return None;
        }
        let label = match a.kind {
            Assignment::Reinit => format!("$value[reinit({name})]"),
            Assignment::Discrete => format!("$value[{name}]"),
        };
        let value = self.rewrite(&a.value, Place::When, &a.tokens);
        let value = self.signal(label, value, &a.tokens);
        Some(EventAction {
            state: name,
            value,
            tokens: a.tokens.clone(),
        })
    }
}
