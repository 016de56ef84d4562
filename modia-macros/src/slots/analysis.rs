//! The slot report: what each slot's equations compute for the rest of the
//! model (outputs), what they read from it (inputs), and which state
//! derivatives depend on them.

use super::tags::SlotTag;
use crate::diag::Errors;
use crate::flatten::FlatModel;
use crate::structure::Causal;
use crate::symbolic::Expr;
use proc_macro2::Span;

/// Something a slot reads from the rest of the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// A parameter.
    Param(usize),
    /// A variable's value (a state, or an algebraic variable computed outside the slot).
    Var(usize),
    /// A state derivative computed outside the slot.
    Der(usize),
    /// `time`.
    Time,
}

impl Input {
    /// The input as an expression (`None` for `time`, which generated
    /// functions take as an argument).
    pub fn expr(&self) -> Option<Expr> {
        match *self {
            Input::Param(p) => Some(Expr::Param(p)),
            Input::Var(v) => Some(Expr::Var(v)),
            Input::Der(v) => Some(Expr::Der(v)),
            Input::Time => None,
        }
    }
}

/// One slot after causalization.
#[derive(Debug)]
pub struct Slot {
    /// The slot's name.
    pub name: String,
    /// Its equations in source order.
    pub equations: Vec<usize>,
    /// Variables its equations compute that the rest of the model reads
    /// (a state's entry stands for its derivative), in equation order.
    pub outputs: Vec<usize>,
    /// Variables its equations compute that only the slot itself reads.
    pub internals: Vec<usize>,
    /// What it reads: the given `inputs` list, or every parameter, variable,
    /// derivative and `time` its equations read from outside, in order of
    /// first appearance (equations in source order, each left to right).
    pub inputs: Vec<Input>,
    /// Whether `inputs` was given by the modeler.
    pub inputs_given: bool,
    /// The states whose derivatives depend on the slot's outputs.
    pub influences: Vec<usize>,
}

/// Analyzes every tagged slot of a causalized model.
pub fn analyze(model: &FlatModel, causal: &Causal, tags: &[SlotTag]) -> syn::Result<Vec<Slot>> {
    let mut errors = Errors::default();
    let mut owner: Vec<Option<usize>> = vec![None; model.equations.len()];
    for (k, tag) in tags.iter().enumerate() {
        for &e in &tag.equations {
            if let Some(other) = owner[e].replace(k) {
                errors.spanned(
                    &model.equations[e].tokens,
                    format!(
                        "this equation is tagged for two slots, `{}` and `{}`",
                        tags[other].name, tag.name
                    ),
                );
            }
        }
    }
    errors.take()?;
    let reads = equation_reads(model, causal);
    let slots: Vec<Slot> = tags
        .iter()
        .enumerate()
        .map(|(k, tag)| {
            let computed: Vec<usize> = tag.equations.iter().map(|&e| causal.matched[e]).collect();
            let read_outside = |v: usize| {
                (0..model.equations.len())
                    .any(|e| owner[e] != Some(k) && reads[e].contains(&Input::Var(v)))
            };
            let (outputs, internals): (Vec<usize>, Vec<usize>) = computed
                .iter()
                .partition(|&&v| causal.is_state[v] || read_outside(v));
            if outputs.is_empty() {
                errors.at(
                    tag.span,
                    format!(
                        "slot `{}` computes nothing that the rest of the model reads",
                        tag.name
                    ),
                );
            }
            let inputs = match &tag.inputs {
                Some(given) => {
                    resolve_inputs(model, causal, tag, given, &computed, &outputs, &mut errors)
                }
                None => derived_inputs(model, causal, &tag.equations, &computed),
            };
            let influences = influenced_states(model, causal, &reads, &outputs);
            Slot {
                name: tag.name.clone(),
                equations: tag.equations.clone(),
                outputs,
                internals,
                inputs,
                inputs_given: tag.inputs.is_some(),
                influences,
            }
        })
        .collect();
    errors.finish(slots)
}

/// What each equation reads: parameters, `time`, variable values and
/// derivatives, except the unknown it computes.
pub fn equation_reads(model: &FlatModel, causal: &Causal) -> Vec<Vec<Input>> {
    model
        .equations
        .iter()
        .enumerate()
        .map(|(e, eq)| {
            let mut seen = Vec::new();
            for side in [&eq.lhs, &eq.rhs] {
                side.visit(&mut |x| {
                    let input = match x {
                        Expr::Param(i) => Input::Param(*i),
                        Expr::Time => Input::Time,
                        Expr::Var(v) => Input::Var(*v),
                        Expr::Der(v) => Input::Der(*v),
                        _ => return,
                    };
                    let own = causal.matched.get(e).is_some_and(|&m| {
                        input
                            == if causal.is_state[m] {
                                Input::Der(m)
                            } else {
                                Input::Var(m)
                            }
                    });
                    if !own && !seen.contains(&input) {
                        seen.push(input);
                    }
                });
            }
            seen
        })
        .collect()
}

/// Inputs in order of first appearance, skipping what the slot computes.
fn derived_inputs(
    model: &FlatModel,
    causal: &Causal,
    equations: &[usize],
    computed: &[usize],
) -> Vec<Input> {
    let mut inputs = Vec::new();
    for &e in equations {
        for side in [&model.equations[e].lhs, &model.equations[e].rhs] {
            side.visit(&mut |x| {
                let input = match x {
                    Expr::Param(i) => Input::Param(*i),
                    Expr::Time => Input::Time,
                    Expr::Var(v) if causal.is_state[*v] || !computed.contains(v) => Input::Var(*v),
                    Expr::Der(v) if !computed.contains(v) => Input::Der(*v),
                    _ => return,
                };
                if !inputs.contains(&input) {
                    inputs.push(input);
                }
            });
        }
    }
    inputs
}

fn resolve_inputs(
    model: &FlatModel,
    causal: &Causal,
    tag: &SlotTag,
    given: &[(String, Span)],
    computed: &[usize],
    outputs: &[usize],
    errors: &mut Errors,
) -> Vec<Input> {
    let mut inputs = Vec::new();
    for (name, span) in given {
        let input = if name == "time" {
            Input::Time
        } else if let Some(i) = model.params.iter().position(|p| &p.name == name) {
            Input::Param(i)
        } else if let Some(v) = model.vars.iter().position(|x| &x.name == name) {
            if outputs.contains(&v) && !causal.is_state[v] {
                errors.at(
                    *span,
                    format!(
                        "`{name}` is an output of slot `{}`; it cannot also be one of its inputs",
                        tag.name
                    ),
                );
                continue;
            }
            if computed.contains(&v) && !causal.is_state[v] {
                errors.at(
                    *span,
                    format!(
                        "`{name}` is computed inside slot `{}`; it cannot be one of its inputs",
                        tag.name
                    ),
                );
                continue;
            }
            Input::Var(v)
        } else {
            errors.at(
                *span,
                format!("unknown input `{name}` of slot `{}`: it is neither a variable nor a parameter of model `{}`", tag.name, model.name),
            );
            continue;
        };
        if inputs.contains(&input) {
            errors.at(
                *span,
                format!(
                    "`{name}` is listed twice in the inputs of slot `{}`",
                    tag.name
                ),
            );
        }
        inputs.push(input);
    }
    inputs
}

/// States whose derivative depends, through the equations, on `outputs`.
fn influenced_states(
    model: &FlatModel,
    causal: &Causal,
    reads: &[Vec<Input>],
    outputs: &[usize],
) -> Vec<usize> {
    let mut reached = vec![false; model.vars.len()];
    let mut work: Vec<usize> = outputs.to_vec();
    while let Some(v) = work.pop() {
        if std::mem::replace(&mut reached[v], true) {
            continue;
        }
        // A state's entry is its derivative, which no equation reads as a value.
        let read = if causal.is_state[v] {
            Input::Der(v)
        } else {
            Input::Var(v)
        };
        for (e, r) in reads.iter().enumerate() {
            if r.contains(&read) {
                work.push(causal.matched[e]);
            }
        }
    }
    causal
        .states
        .iter()
        .copied()
        .filter(|&s| reached[s])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slots::collect_tags;
    use crate::syntax::ModelBlock;

    /// The vehicle's normal-load equations with their inputs computed by
    /// stand-in equations.
    const LOADS: &str = "model M {
        param h = 0.4, l_F = 1.1, l_R = 1.59, m = 1450, g = 9.81;
        var v(init = 1.0), delta, mu_Fx, mu_Fy, mu_Rx, A, f_Rz, f_Fz, f;
        equations {
            delta = 0.1 * time; mu_Fx = 0.1 * v; mu_Fy = 0.2 * v; mu_Rx = 0.05 * v;
            #[replace_with_ann(fxz TAG)] A = h * (mu_Fx * cos(delta) - mu_Fy * sin(delta)) + l_F;
            #[replace_with_ann(fxz)] f_Rz = m * g * A / (A - h * mu_Rx + l_R);
            #[replace_with_ann(fxz)] f_Fz = m * g - f_Rz;
            f = mu_Fx * f_Fz + mu_Rx * f_Rz;
            m * der(v) = f;
        }
    }";

    fn slots(tag: &str) -> syn::Result<(FlatModel, Vec<Slot>)> {
        let block: ModelBlock = syn::parse_str(&LOADS.replace("TAG", tag)).unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        let tags = collect_tags(&flat)?;
        let causal =
            crate::structure::causalize(&flat, &crate::slots::units(&flat, &tags)).unwrap();
        analyze(&flat, &causal, &tags).map(|s| (flat, s))
    }

    fn input_names(flat: &FlatModel, slot: &Slot) -> Vec<String> {
        slot.inputs
            .iter()
            .map(|i| match i {
                Input::Param(p) => flat.params[*p].name.clone(),
                Input::Var(v) => flat.vars[*v].name.clone(),
                Input::Der(v) => format!("der({})", flat.vars[*v].name),
                Input::Time => "time".into(),
            })
            .collect()
    }

    #[test]
    fn derives_the_papers_inputs_in_order_of_appearance() {
        let (flat, s) = slots("").unwrap();
        let var = |v: &usize| flat.vars[*v].name.clone();
        assert_eq!(
            s[0].outputs.iter().map(var).collect::<Vec<_>>(),
            ["f_Rz", "f_Fz"]
        );
        assert_eq!(s[0].internals.iter().map(var).collect::<Vec<_>>(), ["A"]);
        assert_eq!(
            input_names(&flat, &s[0]),
            [
                "h", "mu_Fx", "delta", "mu_Fy", "l_F", "m", "g", "mu_Rx", "l_R"
            ]
        );
        assert_eq!(s[0].influences.iter().map(var).collect::<Vec<_>>(), ["v"]);
        assert!(!s[0].inputs_given);
    }

    #[test]
    fn keeps_a_given_input_order() {
        let (flat, s) =
            slots(", inputs = [m, g, h, l_F, l_R, mu_Fx, mu_Fy, mu_Rx, delta]").unwrap();
        assert_eq!(
            input_names(&flat, &s[0]),
            [
                "m", "g", "h", "l_F", "l_R", "mu_Fx", "mu_Fy", "mu_Rx", "delta"
            ]
        );
        assert!(s[0].inputs_given);
    }

    #[test]
    fn rejects_bad_inputs() {
        let msg = |tag: &str| slots(tag).unwrap_err().to_string();
        assert!(msg(", inputs = [mu_Fx, speed]").contains("unknown input `speed` of slot `fxz`"));
        assert!(msg(", inputs = [mu_Fx, f_Rz]").contains("`f_Rz` is an output of slot `fxz`"));
        assert!(msg(", inputs = [A]").contains("`A` is computed inside slot `fxz`"));
        assert!(msg(", inputs = [h, h]").contains("listed twice"));
    }
}
