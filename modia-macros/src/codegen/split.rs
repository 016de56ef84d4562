//! Large models: `derivatives` and `observe` as a sequence of calls of
//! separate functions (parts), each evaluating a run of consecutive steps.
//!
//! LLVM's optimisation time grows faster than linearly with the size of a
//! function, so one straight-line function of thousands of statements takes
//! minutes to build in release. Above [`SPLIT_ABOVE`] steps the steps are cut
//! into parts of [`PART_STEPS`]; each part is a nested `#[inline(never)]`
//! generic function that receives the values of earlier parts it reads as an
//! array, loads the states and parameters it reads, evaluates its steps,
//! stores its results into the output array itself and returns the values
//! that later parts read. Smaller models keep their single function.
//! `derivatives_vjp` is split the same way (see `vjp.rs`): the parts'
//! forward values, then one reverse function per part, last part first.

use super::{Generator, Signal, index};
use crate::slots::Step;
use crate::structure::Block;
use crate::symbolic::Expr;
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use std::collections::HashMap;

/// Functions with more steps than this are split into parts.
pub const SPLIT_ABOVE: usize = 200;
/// Steps per part.
const PART_STEPS: usize = 100;
/// Alias copies per part of `observe`.
const PART_ALIASES: usize = 500;

/// A value that a step computes: an algebraic variable or a state derivative.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum Value {
    Var(usize),
    Der(usize),
}

impl Value {
    /// The value as a leaf of expressions.
    pub(super) fn expr(self) -> Expr {
        match self {
            Value::Var(v) => Expr::Var(v),
            Value::Der(v) => Expr::Der(v),
        }
    }
}

/// One part of a split function.
pub(super) struct Part<'s> {
    /// Its steps, in order.
    pub steps: &'s [Step],
    /// The values of earlier parts that it reads, by local name.
    pub inputs: Vec<Value>,
    /// The values it computes that later parts read, in order.
    pub outputs: Vec<Value>,
    /// Every value it computes, in order.
    pub defines: Vec<Value>,
    /// The states its steps read (with repetitions).
    pub states: Vec<usize>,
    /// The parameters its steps read (as expressions, for `load_params`).
    pub params: Vec<Expr>,
    /// Its doc comment: which steps it evaluates.
    pub doc: String,
}

/// What one step reads and computes.
pub(super) struct StepIo {
    /// Computed values that the step reads.
    pub reads: Vec<Value>,
    /// States whose values the step reads.
    pub states: Vec<usize>,
    /// Parameters the step reads (as expressions, for `load_params`).
    pub params: Vec<Expr>,
    /// The values the step computes.
    pub defines: Vec<Value>,
}

impl Generator<'_> {
    /// The value variable `v`'s equation computes: its derivative for a state.
    pub(super) fn computed(&self, v: usize) -> Value {
        if self.causal.is_state[v] {
            Value::Der(v)
        } else {
            Value::Var(v)
        }
    }

    pub(super) fn value_local(&self, value: Value) -> &Ident {
        match value {
            Value::Var(v) => &self.locals.vars[v],
            Value::Der(v) => &self.locals.ders[v],
        }
    }

    pub(super) fn step_io(&self, step: &Step) -> StepIo {
        let mut exprs: Vec<Expr> = Vec::new();
        let defines: Vec<usize> = match step {
            Step::Block(b) => {
                let block = &self.causal.blocks[*b];
                match block {
                    Block::Explicit { solution, .. } => exprs.push(solution.clone()),
                    Block::Torn(torn) => exprs.extend(self.torn_reads(torn)),
                }
                block.vars()
            }
            Step::Slot(k) => {
                let slot = &self.slots[*k];
                exprs.extend(slot.inputs.iter().filter_map(crate::slots::Input::expr));
                exprs.extend(self.slot_parameter_reads(*k));
                slot.outputs
                    .iter()
                    .chain(&slot.internals)
                    .copied()
                    .collect()
            }
        };
        let mut io = StepIo {
            reads: Vec::new(),
            states: Vec::new(),
            params: Vec::new(),
            defines: defines.into_iter().map(|v| self.computed(v)).collect(),
        };
        for e in &exprs {
            e.visit(&mut |leaf| match leaf {
                Expr::Var(v) if self.causal.is_state[*v] => io.states.push(*v),
                Expr::Var(v) => io.reads.push(Value::Var(*v)),
                Expr::Der(v) => io.reads.push(Value::Der(*v)),
                Expr::Param(_) => io.params.push(leaf.clone()),
                _ => {}
            });
        }
        io
    }

    /// `steps` cut into parts of [`PART_STEPS`], each with the values of
    /// earlier parts that it reads and those that later parts read from it.
    pub(super) fn parts<'s>(&self, steps: &'s [Step]) -> Vec<Part<'s>> {
        let chunks: Vec<&[Step]> = steps.chunks(PART_STEPS).collect();
        let ios: Vec<Vec<StepIo>> = chunks
            .iter()
            .map(|p| p.iter().map(|s| self.step_io(s)).collect())
            .collect();
        // The part that computes each value, and the last part that reads it.
        let mut producer: HashMap<Value, usize> = HashMap::new();
        let mut last_reader: HashMap<Value, usize> = HashMap::new();
        for (k, part) in ios.iter().enumerate() {
            for io in part {
                for &r in &io.reads {
                    if producer.get(&r).is_some_and(|&p| p < k) {
                        last_reader.insert(r, k);
                    }
                }
                for &d in &io.defines {
                    producer.insert(d, k);
                }
            }
        }
        let first = |k: usize| k * PART_STEPS + 1;
        (chunks.iter().zip(ios).enumerate())
            .map(|(k, (steps, part))| {
                let mut inputs: Vec<Value> = Vec::new();
                let mut states: Vec<usize> = Vec::new();
                let mut params: Vec<Expr> = Vec::new();
                for io in &part {
                    for &r in &io.reads {
                        if producer.get(&r).is_some_and(|&p| p < k) && !inputs.contains(&r) {
                            inputs.push(r);
                        }
                    }
                    states.extend(&io.states);
                    params.extend(io.params.iter().cloned());
                }
                inputs.sort_by_key(|&v| self.value_local(v).to_string());
                let defines: Vec<Value> = part.iter().flat_map(|io| io.defines.clone()).collect();
                let outputs = (defines.iter().copied())
                    .filter(|d| last_reader.get(d).is_some_and(|&r| r > k))
                    .collect();
                Part {
                    steps,
                    inputs,
                    outputs,
                    defines,
                    states,
                    params,
                    doc: format!(
                        " Steps {} to {} of {}.",
                        first(k),
                        first(k) + steps.len() - 1,
                        chunks.iter().map(|p| p.len()).sum::<usize>()
                    ),
                }
            })
            .collect()
    }

    /// The statements of a split function body: one nested function per
    /// part of `steps`, then their calls in order. `output` names the output
    /// array (`&mut [T; n_out]`), `store` gives a computed value's position
    /// in it, if it is stored. The calls bind the values that later parts
    /// read to their locals; a part that stores nothing and computes nothing
    /// that a later part reads is left out.
    pub(super) fn split(
        &self,
        function: &str,
        steps: &[Step],
        output: &Ident,
        n_out: usize,
        store: &dyn Fn(Value) -> Option<usize>,
    ) -> TokenStream {
        let (n_x, n_p, n_out) = (
            index(self.causal.states.len()),
            index(self.model.params.len()),
            index(n_out),
        );
        let mut functions = Vec::new();
        let mut calls = Vec::new();
        for (k, part) in self.parts(steps).iter().enumerate() {
            let name = format_ident!("{function}_part_{}", k + 1);
            let stores: Vec<TokenStream> = (part.defines.iter())
                .filter_map(|&d| {
                    let (local, at) = (self.value_local(d), index(store(d)?));
                    Some(quote!(#output[#at] = #local;))
                })
                .collect();
            if stores.is_empty() && part.outputs.is_empty() {
                // Nothing reads what it computes.
                continue;
            }
            let mut loaded = vec![false; self.causal.states.len()];
            let state_loads = self.causal.states.iter().enumerate().filter_map(|(i, &v)| {
                if !part.states.contains(&v) || std::mem::replace(&mut loaded[i], true) {
                    return None;
                }
                let (local, i) = (&self.locals.vars[v], index(i));
                Some(quote!(let #local = states[#i];))
            });
            let params: Vec<&Expr> = part.params.iter().collect();
            let param_loads = self.load_params(&params);
            let code = self.step_code(part.steps);
            let input_locals = self.value_locals(&part.inputs);
            let output_locals = self.value_locals(&part.outputs);
            let (n_in, n_res) = (index(part.inputs.len()), index(part.outputs.len()));
            let doc = &part.doc;
            functions.push(quote! {
                #[doc = #doc]
                #[inline(never)]
                fn #name<T: ::modia_runtime::Scalar, S: ::modia_runtime::Slots>(
                    time: T, states: &[T; #n_x], params: &[T; #n_p], weights: &[T], slots: &S,
                    #output: &mut [T; #n_out], earlier: [T; #n_in],
                ) -> ::core::result::Result<[T; #n_res], ::modia_runtime::ModelError> {
                    let [#(#input_locals),*] = earlier;
                    #(#state_loads)*
                    #(#param_loads)*
                    #(#code)*
                    #(#stores)*
                    Ok([#(#output_locals),*])
                }
            });
            calls.push(quote! {
                let [#(#output_locals),*] =
                    #name(time, states, params, weights, slots, #output, [#(#input_locals),*])?;
            });
        }
        quote!(#(#functions)* #(#calls)*)
    }

    /// The locals of `values`.
    pub(super) fn value_locals(&self, values: &[Value]) -> Vec<&Ident> {
        values.iter().map(|&v| self.value_local(v)).collect()
    }

    /// The alias copies of a split `observe`, in parts, each reading its
    /// representative from `out` (`position` gives a signal's place there).
    pub(super) fn split_aliases(
        &self,
        position: &HashMap<Value, usize>,
        first: usize,
    ) -> TokenStream {
        let (n_p, n_out) = (index(self.model.params.len()), index(self.signals().len()));
        let copies: Vec<TokenStream> = self
            .model
            .aliases
            .iter()
            .enumerate()
            .map(|(a, alias)| {
                let at = index(first + a);
                let value = alias_from_out(&alias.value, position);
                quote!(out[#at] = #value;)
            })
            .collect();
        let parts = copies.chunks(PART_ALIASES).enumerate().map(|(k, copies)| {
            let name = format_ident!("observe_aliases_{}", k + 1);
            quote! {
                #[inline(never)]
                fn #name<T: ::modia_runtime::Scalar>(params: &[T; #n_p], out: &mut [T; #n_out]) {
                    #(#copies)*
                }
                #name(params, out);
            }
        });
        quote!(#(#parts)*)
    }
}

/// An alias's value (`±` a variable, a constant or `±` a parameter),
/// reading the variable from `out`.
pub(super) fn alias_from_out(value: &Expr, position: &HashMap<Value, usize>) -> TokenStream {
    match value {
        Expr::Var(v) => {
            let at = index(position[&Value::Var(*v)]);
            quote!(out[#at])
        }
        Expr::Param(i) => {
            let i = index(*i);
            quote!(params[#i])
        }
        Expr::Const(c) => {
            let c = super::expr::number(*c);
            quote!(<T>::from(#c))
        }
        Expr::Neg(e) => {
            let e = alias_from_out(e, position);
            quote!(-#e)
        }
        other => unreachable!("alias elimination yields no value like {other:?}"),
    }
}

/// Where `observe` stores each computed value: positions in `VARIABLES`.
pub(super) fn observe_positions(signals: &[Signal]) -> HashMap<Value, usize> {
    signals
        .iter()
        .enumerate()
        .filter_map(|(k, s)| match s {
            Signal::Value(v) => Some((Value::Var(*v), k)),
            Signal::Derivative(v) => Some((Value::Der(*v), k)),
            Signal::Alias(_) => None,
        })
        .collect()
}
