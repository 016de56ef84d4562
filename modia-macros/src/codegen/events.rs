//! `Model::time_events`: the times at which an `if` condition comparing
//! `time` with an expression of parameters changes, so that the solver
//! steps onto them exactly (piecewise inputs without user tstops); and
//! `Model::EVENTS`, the state events that `flatten::lower_events` made.

use super::expr::Emitter;
use super::index;
use super::names::Locals;
use crate::flatten::{EventTerm, FlatModel};
use crate::symbolic::CmpOp;
use crate::symbolic::{Cond, Expr};
use proc_macro2::TokenStream;
use quote::quote;

/// The event times of `model`: for every comparison `time ⋚ e` (either way
/// round) in an `if` condition where `e` depends on parameters and
/// constants only, the expression `e`, each once, in order of appearance.
pub fn event_times(model: &FlatModel) -> Vec<Expr> {
    let mut times: Vec<Expr> = Vec::new();
    let fixed = |e: &Expr| !e.any(&|s| matches!(s, Expr::Time | Expr::Var(_) | Expr::Der(_)));
    let visit_cond = |c: &Cond, times: &mut Vec<Expr>| {
        let mut stack = vec![c];
        while let Some(c) = stack.pop() {
            match c {
                Cond::Cmp(_, a, b) => {
                    let other = match (a, b) {
                        (Expr::Time, e) | (e, Expr::Time) => e,
                        _ => continue,
                    };
                    if fixed(other) && !times.contains(other) {
                        times.push(other.clone());
                    }
                }
                Cond::And(a, b) | Cond::Or(a, b) => {
                    stack.push(b);
                    stack.push(a);
                }
                Cond::Not(a) => stack.push(a),
            }
        }
    };
    for eq in &model.equations {
        for side in [&eq.lhs, &eq.rhs] {
            side.visit(&mut |e| {
                if let Expr::If(c, _, _) = e {
                    visit_cond(c, &mut times);
                }
            });
        }
    }
    times
}

/// The `time_events` method, or nothing if the model has no time events
/// (the trait's default returns none).
pub fn time_events(model: &FlatModel, locals: &Locals) -> TokenStream {
    let times = event_times(model);
    if times.is_empty() {
        return quote!();
    }
    let mut used = vec![false; model.params.len()];
    for e in &times {
        e.visit(&mut |s| {
            if let Expr::Param(i) = s {
                used[*i] = true;
            }
        });
    }
    let loads = (0..used.len()).filter(|&i| used[i]).map(|i| {
        let (local, i) = (&locals.params[i], index(i));
        quote!(let #local = p[#i];)
    });
    let emitter = Emitter {
        locals,
        shared: &[],
        ty: quote!(f64),
    };
    let values = times.iter().map(|e| emitter.scalar(e));
    quote! {
        fn time_events(&self, p: &[f64]) -> ::std::vec::Vec<f64> {
            #(#loads)*
            ::std::vec![#(#values),*]
        }
    }
}

/// `const EVENTS`, with every name of the model's event table turned into
/// its index in `states` (`STATES`) or `variables` (`VARIABLES`); nothing
/// for a model without events (the trait's default has none). A `reinit`
/// of a variable that causalization did not make a state is an error at
/// the statement.
pub fn events_const(
    model: &FlatModel,
    states: &[&str],
    variables: &[String],
) -> syn::Result<TokenStream> {
    let table = &model.events;
    if table.is_empty() {
        return Ok(quote!());
    }
    let state = |name: &str| states.iter().position(|s| *s == name).map(index);
    let variable = |name: &str| {
        let k = variables.iter().position(|s| s == name);
        index(k.expect("every signal of the event table is observed"))
    };
    let mode = |name: &str| state(name).expect("a mode is a state");
    let relations = table.relations.iter().map(|r| {
        let (text, difference, mode) = (&r.text, variable(&r.difference), mode(&r.mode));
        let op = match r.op {
            CmpOp::Lt => quote!(Lt),
            CmpOp::Le => quote!(Le),
            CmpOp::Gt => quote!(Gt),
            CmpOp::Ge => quote!(Ge),
            CmpOp::Eq => quote!(Eq),
            CmpOp::Ne => quote!(Ne),
        };
        quote!(::modia_runtime::events::Relation {
            text: #text,
            op: ::modia_runtime::events::Compare::#op,
            difference: #difference,
            mode: #mode,
        })
    });
    let mut errors = crate::diag::Errors::default();
    let whens: Vec<TokenStream> = table
        .whens
        .iter()
        .map(|w| {
            let terms = w.condition.iter().map(|t| match t {
                EventTerm::Relation(k) => {
                    let k = index(*k);
                    quote!(Relation(#k))
                }
                EventTerm::Sample(k) => {
                    let k = index(*k);
                    quote!(Sample(#k))
                }
                EventTerm::Initial => quote!(Initial),
                EventTerm::Terminal => quote!(Terminal),
                EventTerm::And => quote!(And),
                EventTerm::Or => quote!(Or),
                EventTerm::Not => quote!(Not),
            });
            let actions: Vec<TokenStream> = w
                .actions
                .iter()
                .filter_map(|a| {
                    let Some(target) = state(&a.state) else {
                        errors.spanned(
                            &a.tokens,
                            format!("`reinit({}, ..)`: `{}` is not a state of the model (the equations determine it from the states, so it cannot jump on its own); `reinit` a variable whose `der()` the model uses", a.state, a.state),
                        );
                        return None;
                    };
                    let value = variable(&a.value);
                    Some(quote!(::modia_runtime::events::Assign { state: #target, value: #value }))
                })
                .collect();
            let text = &w.text;
            quote!(::modia_runtime::events::When {
                text: #text,
                condition: &[#(::modia_runtime::events::Term::#terms),*],
                actions: &[#(#actions),*],
            })
        })
        .collect();
    errors.take()?;
    let samples = table.samples.iter().map(|s| {
        let (text, start, interval) = (&s.text, variable(&s.start), variable(&s.interval));
        quote!(::modia_runtime::events::Sample { text: #text, start: #start, interval: #interval })
    });
    let discrete = table.discrete.iter().map(|d| mode(d));
    Ok(quote! {
        const EVENTS: ::modia_runtime::Events = ::modia_runtime::Events {
            relations: &[#(#relations),*],
            whens: &[#(#whens),*],
            samples: &[#(#samples),*],
            discrete: &[#(#discrete),*],
        };
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    fn times(src: &str) -> Vec<String> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        event_times(&flat)
            .iter()
            .map(|e| crate::flatten::print_for_tests(&flat, e))
            .collect()
    }

    #[test]
    fn comparisons_of_time_with_parameters_are_events() {
        let t = times(
            "model M { param t1 = 1, T = 2; var x;
               equations { der(x) = if time < t1 { 1 } else if 2 * T <= time && x > 0 { -1 } else if time < t1 { 3 } else { 0 }; } }",
        );
        assert_eq!(t, vec!["t1", "2 * T"]);
    }

    #[test]
    fn comparisons_with_variables_are_not() {
        assert!(
            times("model M { var x; equations { der(x) = if time < x { 1 } else { 0 }; } }")
                .is_empty()
        );
        assert!(
            times("model M { var x; equations { der(x) = if x < 1 { 1 } else { 0 }; } }")
                .is_empty()
        );
    }
}
