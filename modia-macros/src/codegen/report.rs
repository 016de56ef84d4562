//! The `Structure` constant: the causalization, readable at run time.

use crate::flatten::FlatModel;
use crate::structure::{Block, Causal};
use proc_macro2::TokenStream;
use quote::quote;

/// A `modia_runtime::Structure` expression for `static` initialisation.
pub fn structure(model: &FlatModel, causal: &Causal) -> TokenStream {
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
    quote! {
        ::modia_runtime::Structure {
            equations: &[#(#equations),*],
            blocks: &[#(#blocks),*],
            states: &[#(#states),*],
        }
    }
}
