//! Code for one ANN slot: its inputs gathered, the original equations
//! evaluated if the slot implementation asks for them, the slot called, and
//! its outputs bound for the rest of the model.

use super::{Generator, index};
use crate::slots::Input;
use crate::structure::Block;
use crate::symbolic::Expr;
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

impl Generator<'_> {
    /// The blocks of slot `k`'s equations, in BLT order.
    pub(super) fn slot_blocks(&self, k: usize) -> Vec<&Block> {
        let equations = &self.slots[k].equations;
        self.causal
            .blocks
            .iter()
            .filter(|b| {
                crate::slots::block_equations(b)
                    .iter()
                    .any(|e| equations.contains(e))
            })
            .collect()
    }

    /// Every parameter that slot `k`'s code reads, as expressions, so that
    /// the function loads them.
    pub(super) fn slot_parameter_reads(&self, k: usize) -> Vec<Expr> {
        let inputs = self.slots[k].inputs.iter().filter_map(|i| match i {
            Input::Param(p) => Some(Expr::Param(*p)),
            _ => None,
        });
        let physics = self
            .slot_blocks(k)
            .into_iter()
            .filter_map(|b| super::block_solution(b).cloned());
        inputs.chain(physics).collect()
    }

    /// The statements that evaluate slot `k` outside algebraic loops.
    pub(super) fn slot_code(&self, k: usize) -> TokenStream {
        let physics = self.assignments(&self.slot_blocks(k));
        let targets: Vec<Ident> = self.slots[k]
            .outputs
            .iter()
            .map(|&v| self.target(v).clone())
            .collect();
        self.slot_call(k, physics, &quote!(T), &quote!(slots), &targets)
    }

    /// The statements that evaluate slot `k` in scalar `ty` through the
    /// slot set `slots` with the `weights` in scope: its inputs gathered,
    /// `physics` (which binds the locals of its outputs and internals) run
    /// if the implementation asks for it, the slot called, its outputs
    /// bound to `targets` and its internals to their locals.
    pub(super) fn slot_call(
        &self,
        k: usize,
        physics: Vec<TokenStream>,
        ty: &TokenStream,
        slots: &TokenStream,
        targets: &[Ident],
    ) -> TokenStream {
        let slot = &self.slots[k];
        let mut fresh = self.locals.fresh();
        let inputs = fresh.name(&format!("{}_inputs", slot.name));
        let outputs = fresh.name(&format!("{}_outputs", slot.name));
        let internals = fresh.name(&format!("{}_internals", slot.name));
        let input_values = slot.inputs.iter().map(|i| match i {
            Input::Param(p) => {
                let l = &self.locals.params[*p];
                quote!(#l)
            }
            Input::Var(v) => {
                let l = &self.locals.vars[*v];
                quote!(#l)
            }
            Input::Der(v) => {
                let l = &self.locals.ders[*v];
                quote!(#l)
            }
            Input::Time => quote!(time),
        });
        let out_locals: Vec<&Ident> = slot.outputs.iter().map(|&v| self.target(v)).collect();
        let int_locals: Vec<&Ident> = slot.internals.iter().map(|&v| self.target(v)).collect();
        let (n_out, n_int) = (index(out_locals.len()), index(int_locals.len()));
        let slot_index = index(k);
        let comment = format!(
            " slot `{}`: {} from ({})",
            slot.name,
            slot.outputs
                .iter()
                .map(|&v| self.unknown_name(v))
                .collect::<Vec<_>>()
                .join(", "),
            slot.inputs
                .iter()
                .map(|i| self.input_name(i))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let doc = format_ident!("doc");
        let (declare_internals, store_internals, bind_internals) = if int_locals.is_empty() {
            (quote!(), quote!(), quote!())
        } else {
            (
                // Values of the original equations only; NaN when a network replaces them.
                quote!(let mut #internals = [<#ty>::from(f64::NAN); #n_int];),
                quote!(#internals = [#(#int_locals),*];),
                quote!(let [#(#int_locals),*] = #internals;),
            )
        };
        quote! {
            #[#doc = #comment]
            let #inputs = [#(#input_values),*];
            let mut #outputs = [<#ty>::from(0.0); #n_out];
            #declare_internals
            if #slots.needs_physics(#slot_index) {
                #(#physics)*
                #outputs = [#(#out_locals),*];
                #store_internals
            }
            #slots.eval(#slot_index, &#inputs, weights, &mut #outputs);
            let [#(#targets),*] = #outputs;
            #bind_internals
        }
    }

    /// `x`, or `der(x)` for a state.
    pub(super) fn unknown_name(&self, v: usize) -> String {
        let name = &self.model.vars[v].name;
        if self.causal.is_state[v] {
            format!("der({name})")
        } else {
            name.clone()
        }
    }

    /// A slot input as the modeler wrote it.
    pub(super) fn input_name(&self, input: &Input) -> String {
        match input {
            Input::Param(p) => self.model.params[*p].name.clone(),
            Input::Var(v) => self.model.vars[*v].name.clone(),
            Input::Der(v) => format!("der({})", self.model.vars[*v].name),
            Input::Time => "time".to_owned(),
        }
    }
}
