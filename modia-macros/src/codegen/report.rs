//! The `Structure` constant: the causalization, readable at run time.

use crate::flatten::FlatModel;
use crate::slots::{Input, Slot};
use crate::structure::{Block, Causal, Start};
use proc_macro2::TokenStream;
use quote::quote;

/// A `modia_runtime::Structure` expression for `static` initialisation;
/// `starts` says how each state starts.
pub fn structure(
    model: &FlatModel,
    causal: &Causal,
    slots: &[Slot],
    starts: &[Start],
) -> TokenStream {
    let unknown = |v: usize| {
        let name = &model.vars[v].name;
        if causal.is_state[v] {
            format!("der({name})")
        } else {
            name.clone()
        }
    };
    let equations = model.equations.iter().enumerate().map(|(e, eq)| {
        let text = &eq.text;
        let solved_for = unknown(causal.matched[e]);
        let derivative_of = match causal.derivative_of.get(e).copied().flatten() {
            Some(d) => quote!(Some(#d)),
            None => quote!(None),
        };
        quote! {
            ::modia_runtime::EquationInfo { text: #text, solved_for: #solved_for, derivative_of: #derivative_of }
        }
    });
    let blocks = causal.blocks.iter().map(|block| {
        let equations = block.equations();
        let unknowns = block.vars().into_iter().map(unknown);
        let (kind, tearing, residuals) = match block {
            Block::Explicit { .. } => (quote!(Explicit), Vec::new(), Vec::new()),
            Block::Torn(t) => (
                if t.linear {
                    quote!(Linear)
                } else {
                    quote!(Nonlinear)
                },
                t.tearing.iter().map(|&v| unknown(v)).collect(),
                t.residuals.clone(),
            ),
        };
        quote! {
            ::modia_runtime::BlockInfo {
                equations: &[#(#equations),*],
                unknowns: &[#(#unknowns),*],
                kind: ::modia_runtime::BlockKind::#kind,
                tearing_variables: &[#(#tearing),*],
                residuals: &[#(#residuals),*],
            }
        }
    });
    let dummies = &causal.dummy_derivatives;
    let states = causal.states.iter().map(|&v| &model.vars[v].name);
    let slots = slots.iter().map(|slot| {
        let name = &slot.name;
        let equations = &slot.equations;
        let outputs = slot.outputs.iter().map(|&v| unknown(v));
        let inputs = slot.inputs.iter().map(|i| match i {
            Input::Param(p) => model.params[*p].name.clone(),
            Input::Var(v) => model.vars[*v].name.clone(),
            Input::Der(v) => format!("der({})", model.vars[*v].name),
            Input::Time => "time".to_owned(),
        });
        let given = slot.inputs_given;
        let internals = slot.internals.iter().map(|&v| unknown(v));
        let influences = slot.influences.iter().map(|&v| &model.vars[v].name);
        let in_loop = causal.blocks.iter().position(|b| {
            matches!(b, Block::Torn(_)) && b.equations().iter().any(|e| slot.equations.contains(e))
        });
        let algebraic_loop = match in_loop {
            Some(b) => quote!(Some(#b)),
            None => quote!(None),
        };
        quote! {
            ::modia_runtime::SlotInfo {
                name: #name,
                equations: &[#(#equations),*],
                outputs: &[#(#outputs),*],
                inputs: &[#(#inputs),*],
                inputs_given: #given,
                internals: &[#(#internals),*],
                influences: &[#(#influences),*],
                algebraic_loop: #algebraic_loop,
            }
        }
    });
    let print = model.printer();
    let aliases = model.aliases.iter().map(|alias| {
        let name = &alias.name;
        let value = print(&alias.value);
        quote!(::modia_runtime::AliasInfo { name: #name, value: #value })
    });
    let initial = model.initial.iter().map(|eq| &eq.text);
    let starts = starts.iter().map(|s| match *s {
        Start::Init => quote!(::modia_runtime::StateStart::Init),
        Start::Solved(equation) => {
            quote!(::modia_runtime::StateStart::Solved { equation: #equation })
        }
        Start::Guess => quote!(::modia_runtime::StateStart::Start),
        Start::Default => quote!(::modia_runtime::StateStart::Default),
    });
    let units = units(model, causal)
        .into_iter()
        .map(|(name, unit)| quote!(::modia_runtime::UnitInfo { name: #name, unit: #unit }));
    let model_name = &model.name;
    quote! {
        ::modia_runtime::Structure {
            equations: &[#(#equations),*],
            blocks: &[#(#blocks),*],
            states: &[#(#states),*],
            dummy_derivatives: &[#(#dummies),*],
            slots: &[#(#slots),*],
            aliases: &[#(#aliases),*],
            units: &[#(#units),*],
            events: <#model_name as ::modia_runtime::Model>::EVENTS,
            initial_equations: &[#(#initial),*],
            starts: &[#(#starts),*],
        }
    }
}

/// The declared units of the reported names: variables, then aliases,
/// state derivatives (`der(x)` in the unit of `x` per second) and
/// parameters, each with a unit.
fn units(model: &FlatModel, causal: &Causal) -> Vec<(String, String)> {
    let vars = model.vars.iter().enumerate();
    let own = vars
        .clone()
        .filter_map(|(_, v)| Some((v.name.clone(), v.unit.as_ref()?.text.clone())));
    let aliases = (model.aliases.iter())
        .filter_map(|a| Some((a.name.clone(), a.unit.as_ref()?.text.clone())));
    let ders = vars
        .filter(|&(v, _)| causal.is_state[v])
        .filter_map(|(_, v)| {
            let unit = &v.unit.as_ref()?.text;
            Some((
                format!("der({})", v.name),
                crate::dimensions::per_second(unit),
            ))
        });
    let params =
        (model.params.iter()).filter_map(|p| Some((p.name.clone(), p.unit.as_ref()?.text.clone())));
    own.chain(aliases).chain(ders).chain(params).collect()
}
