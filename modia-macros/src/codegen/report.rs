//! The `Structure` constant: the causalization, readable at run time.

use crate::flatten::FlatModel;
use crate::slots::{Input, Slot};
use crate::structure::{Block, Causal};
use proc_macro2::TokenStream;
use quote::quote;

/// A `modia_runtime::Structure` expression for `static` initialisation.
pub fn structure(model: &FlatModel, causal: &Causal, slots: &[Slot]) -> TokenStream {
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
        quote!(::modia_runtime::EquationInfo { text: #text, solved_for: #solved_for })
    });
    let blocks = causal
        .blocks
        .iter()
        .map(|Block::Explicit { equation, var, .. }| {
            let unknown = unknown(*var);
            quote!(::modia_runtime::BlockInfo { equations: &[#equation], unknowns: &[#unknown] })
        });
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
        quote! {
            ::modia_runtime::SlotInfo {
                name: #name,
                equations: &[#(#equations),*],
                outputs: &[#(#outputs),*],
                inputs: &[#(#inputs),*],
                inputs_given: #given,
                internals: &[#(#internals),*],
                influences: &[#(#influences),*],
                algebraic_loop: None,
            }
        }
    });
    quote! {
        ::modia_runtime::Structure {
            equations: &[#(#equations),*],
            blocks: &[#(#blocks),*],
            states: &[#(#states),*],
            slots: &[#(#slots),*],
        }
    }
}
