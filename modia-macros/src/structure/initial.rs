//! The initial system: which state each initial equation determines.
//!
//! Every quantity in an initial equation (a state, `der(x)`, an algebraic
//! variable) is computed by the causalized code from the states, the
//! parameters and `time`, so at `t0` the initial equations are a system
//! `G(x_free; x_fixed, p, t0) = 0` over the states without `init` (the
//! free states). An equation depends on the states that its variables are
//! computed from, through the blocks in evaluation order; it must be
//! matched to one free state of its own (Hopcroft–Karp, the states it
//! names first). An equation left without one is over-determining the
//! start: a compile error naming the states it could fix and why each is
//! taken. Free states that no equation is matched to start at their
//! `start` value, or at 0.

use super::causalize::Causal;
use super::matching::maximum_matching;
use crate::diag::Errors;
use crate::flatten::FlatModel;
use crate::symbolic::Expr;

/// How a state gets its initial value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// From its `init` expression.
    Init,
    /// Determined by initial equation `.0` (index into `FlatModel::initial`),
    /// with its `start` (or 0) as the Newton guess.
    Solved(usize),
    /// From its `start` expression, no initial equation determining it.
    Guess,
    /// At 0: it has neither `init` nor `start` and no initial equation
    /// determines it.
    Default,
}

/// How each state of `causal.states` (in order) starts, or an error at
/// every initial equation that cannot be matched to a free state of its own.
pub fn initial_starts(model: &FlatModel, causal: &Causal) -> syn::Result<Vec<Start>> {
    let position = state_positions(causal);
    let free: Vec<bool> = causal
        .states
        .iter()
        .map(|&v| model.vars[v].init.is_none())
        .collect();
    let mut errors = Errors::default();
    for eq in &model.initial {
        if let Some(tag) = (eq.attrs.iter()).find(|a| a.path().is_ident("replace_with_ann")) {
            errors.spanned(
                tag,
                format!(
                    "`#[replace_with_ann]` cannot tag the initial equation `{}`: a slot replaces equations of the simulation, and initial equations hold at the start only",
                    eq.text
                ),
            );
        }
    }
    let incidence: Vec<Vec<usize>> = if model.initial.is_empty() {
        Vec::new()
    } else {
        let deps = dependencies(model, causal, &position);
        model
            .initial
            .iter()
            .map(|eq| depends_on(model, causal, eq, &deps, &position, &mut errors))
            .collect()
    };
    errors.take()?;
    let free_incidence: Vec<Vec<usize>> = incidence
        .iter()
        .map(|states| states.iter().copied().filter(|&k| free[k]).collect())
        .collect();
    let matching = maximum_matching(&free_incidence, causal.states.len());
    let name = |k: usize| &model.vars[causal.states[k]].name;
    for (i, eq) in model.initial.iter().enumerate() {
        if matching.equation_to_unknown[i].is_some() {
            continue;
        }
        let reasons: Vec<String> = incidence[i]
            .iter()
            .map(|&k| match matching.unknown_to_equation[k] {
                _ if !free[k] => format!("`{}` has `init`", name(k)),
                Some(j) => format!("`{}` is determined by `{}`", name(k), model.initial[j].text),
                None => {
                    unreachable!("a maximum matching leaves no free state of an unmatched equation")
                }
            })
            .collect();
        let message = if reasons.is_empty() {
            format!(
                "the initial equation `{}` depends on no state: it cannot determine the start of the model; an initial equation must involve a state without `init`",
                eq.text
            )
        } else {
            format!(
                "the initial equation `{}` has no state left to determine: {} (the initial values are over-determined; remove an equation or an `init`)",
                eq.text,
                reasons.join(", ")
            )
        };
        errors.spanned(&eq.tokens, message);
    }
    errors.take()?;
    Ok(causal
        .states
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let var = &model.vars[v];
            match matching.unknown_to_equation[k] {
                _ if var.init.is_some() => Start::Init,
                Some(i) => Start::Solved(i),
                None if var.start.is_some() => Start::Guess,
                None => Start::Default,
            }
        })
        .collect())
}

/// `position[v]`: variable `v`'s place in the state vector, if it is a state.
fn state_positions(causal: &Causal) -> Vec<Option<usize>> {
    let mut position = vec![None; causal.is_state.len()];
    for (k, &v) in causal.states.iter().enumerate() {
        position[v] = Some(k);
    }
    position
}

/// The states each unknown is computed from.
struct Dependencies {
    /// `value[v]` for an algebraic variable `v` (sorted state positions).
    value: Vec<Vec<usize>>,
    /// `derivative[v]` for the derivative of a state `v`.
    derivative: Vec<Vec<usize>>,
}

/// The states every unknown depends on, through the blocks in evaluation
/// order: the union of what the block's equations read (a conservative
/// bound for a loop, whose unknowns all get the same set).
fn dependencies(model: &FlatModel, causal: &Causal, position: &[Option<usize>]) -> Dependencies {
    let n = model.vars.len();
    let mut deps = Dependencies {
        value: vec![Vec::new(); n],
        derivative: vec![Vec::new(); n],
    };
    for block in &causal.blocks {
        let mut reads = Vec::new();
        for e in block.equations() {
            let eq = &model.equations[e];
            for side in [&eq.lhs, &eq.rhs] {
                side.visit(&mut |x| match x {
                    Expr::Var(u) => match position[*u] {
                        Some(k) => reads.push(k),
                        None => reads.extend(&deps.value[*u]),
                    },
                    Expr::Der(u) => reads.extend(&deps.derivative[*u]),
                    _ => {}
                });
            }
        }
        reads.sort_unstable();
        reads.dedup();
        for v in block.vars() {
            if causal.is_state[v] {
                deps.derivative[v] = reads.clone();
            } else {
                deps.value[v] = reads.clone();
            }
        }
    }
    deps
}

/// The states initial equation `eq` depends on: those it names first (a
/// state, or the state of a `der(x)` computed from `x`, in order of
/// appearance), then the others its variables are computed from, in state
/// order. `der()` of a variable that
/// is not a state is an error.
fn depends_on(
    model: &FlatModel,
    causal: &Causal,
    eq: &crate::flatten::FlatEquation,
    deps: &Dependencies,
    position: &[Option<usize>],
    errors: &mut Errors,
) -> Vec<usize> {
    let (mut named, mut through) = (Vec::new(), Vec::new());
    for side in [&eq.lhs, &eq.rhs] {
        side.visit(&mut |x| match x {
            Expr::Var(u) => match position[*u] {
                Some(k) => named.push(k),
                None => through.extend(&deps.value[*u]),
            },
            Expr::Der(u) if causal.is_state[*u] => {
                let own = position[*u].filter(|k| deps.derivative[*u].contains(k));
                named.extend(own);
                through.extend(&deps.derivative[*u]);
            }
            Expr::Der(u) => errors.spanned(
                &eq.tokens,
                format!(
                    "the initial equation `{}` uses `der({})`, but `{}` is not a state: initial equations may use states, their derivatives, algebraic variables, parameters and `time`",
                    eq.text, model.vars[*u].name, model.vars[*u].name
                ),
            ),
            _ => {}
        });
    }
    through.sort_unstable();
    let mut order = Vec::new();
    for k in named.into_iter().chain(through) {
        if !order.contains(&k) {
            order.push(k);
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    /// The starts of the first model in `src`, or the error messages.
    fn starts(src: &str) -> Result<Vec<Start>, Vec<String>> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        let causal = crate::structure::causalize(&flat, &[]).unwrap();
        initial_starts(&flat, &causal).map_err(|e| e.into_iter().map(|e| e.to_string()).collect())
    }

    #[test]
    fn a_steady_state_matches_each_derivative_to_the_state_it_is_computed_from() {
        // der(x) = v depends on v only; der(v) on x and v: x is left for the second.
        let got = starts(
            "model M {
                param k = 2, d = 0.5, F = 1;
                var x, v, z(init = 3), w(start = 2), u;
                equations { der(x) = v; der(v) = F - k * x - d * v; der(z) = -z; der(w) = -w; der(u) = 0; }
                initial equations { der(x) = 0; der(v) = 0; }
            }",
        );
        assert_eq!(
            got,
            Ok(vec![
                Start::Solved(1),
                Start::Solved(0),
                Start::Init,
                Start::Guess,
                Start::Default
            ])
        );
    }

    #[test]
    fn an_algebraic_variable_reaches_the_state_it_is_computed_from() {
        let got = starts(
            "model M {
                var x, y;
                equations { der(x) = 1 - x; y = 2 * x; }
                initial equations { y = 2.0; }
            }",
        );
        assert_eq!(got, Ok(vec![Start::Solved(0)]));
    }

    #[test]
    fn over_determined_starts_name_the_states_and_why_each_is_taken() {
        let got = starts(
            "model M {
                param c = 1;
                var x(init = 1), y, z;
                equations { der(x) = -x; der(y) = -y; z = 2 * c; }
                initial equations { der(x) = 0; y = 1; der(y) = 0; z = 2; }
            }",
        );
        assert_eq!(
            got,
            Err(vec![
                "the initial equation `der(x) = 0` has no state left to determine: `x` has `init` (the initial values are over-determined; remove an equation or an `init`)".to_owned(),
                "the initial equation `der(y) = 0` has no state left to determine: `y` is determined by `y = 1` (the initial values are over-determined; remove an equation or an `init`)".to_owned(),
                "the initial equation `z = 2` depends on no state: it cannot determine the start of the model; an initial equation must involve a state without `init`".to_owned(),
            ])
        );
    }

    #[test]
    fn a_slot_cannot_tag_an_initial_equation() {
        let got = starts(
            "model M {
                var x;
                equations { der(x) = 1 - x; }
                initial equations { #[replace_with_ann(s)] der(x) = 0; }
            }",
        );
        assert_eq!(
            got,
            Err(vec!["`#[replace_with_ann]` cannot tag the initial equation `der(x) = 0`: a slot replaces equations of the simulation, and initial equations hold at the start only".to_owned()])
        );
    }

    #[test]
    fn der_of_an_algebraic_variable_is_an_error() {
        let got = starts(
            "model M {
                var x, y;
                equations { der(x) = -x; y = x; }
                initial equations { der(y) = 0; }
            }",
        );
        assert_eq!(
            got,
            Err(vec!["the initial equation `der(y) = 0` uses `der(y)`, but `y` is not a state: initial equations may use states, their derivatives, algebraic variables, parameters and `time`".to_owned()])
        );
    }
}
