//! Code for torn algebraic loops: a local type implementing
//! `modia_runtime::nonlinear::TornBlock`, whose residual function (generic
//! over the scalar) computes the inner unknowns from the tearing variables
//! in sequence and returns the residuals, and a call of the runtime's
//! linear or Newton solver on it.
//!
//! A loop that contains an ANN slot evaluates the slot as one step of that
//! sequence. Its type then holds the model's slots and weights, and its
//! residual function takes the weights as a `Weights` view: by value in
//! the Newton iterations, with their derivative parts in the final step.

use super::expr::Emitter;
use super::{Generator, bare, index};
use crate::slots::Input;
use crate::structure::{Inner, Torn};
use crate::symbolic::{BinOp, Expr};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

impl Generator<'_> {
    /// Whether equation `e` belongs to a slot.
    fn in_slot(&self, e: usize) -> bool {
        self.slots.iter().any(|s| s.equations.contains(&e))
    }

    /// Every expression whose leaves a torn block reads: the solutions of
    /// its inner steps, the inputs of its slots, its residuals and the
    /// `start` values of its tearing variables.
    pub(super) fn torn_reads(&self, block: &Torn) -> Vec<Expr> {
        let mut exprs = Vec::new();
        for step in &block.inner {
            match step {
                Inner::Solved(_, _, solution) => exprs.push(solution.clone()),
                Inner::Unit { unit, physics } => {
                    exprs.extend(physics.iter().map(|(_, _, s)| s.clone()));
                    exprs.extend(self.slots[*unit].inputs.iter().filter_map(Input::expr));
                }
            }
        }
        exprs.extend(
            block
                .residuals
                .iter()
                .filter(|&&e| !self.in_slot(e))
                .map(|&e| {
                    let eq = &self.model.equations[e];
                    Expr::bin(BinOp::Sub, eq.lhs.clone(), eq.rhs.clone())
                }),
        );
        exprs.extend(
            block
                .tearing
                .iter()
                .filter_map(|&v| self.model.vars[v].start.clone()),
        );
        exprs
    }

    /// The statements that solve `block` and bind its unknowns to their locals.
    pub(super) fn torn_block(&self, block: &Torn) -> TokenStream {
        let TornParts {
            heading,
            definition,
            solve,
            outputs,
            ..
        } = self.torn_parts(block);
        quote! {
            #[doc = #heading]
            let (#(#outputs,)*) = {
                #definition
                #solve
            };
        }
    }

    /// The pieces of the code of `block`, for `derivatives` and for the
    /// reverse sweep.
    pub(super) fn torn_parts(&self, block: &Torn) -> TornParts {
        let (model, locals) = (self.model, &self.locals);
        let unknowns: Vec<Expr> = block.vars.iter().map(|&v| self.causal.unknown(v)).collect();
        let starts: Vec<Option<&Expr>> = block
            .tearing
            .iter()
            .map(|&v| model.vars[v].start.as_ref())
            .collect();

        // The inputs: every variable, derivative and parameter the loop
        // reads that it does not compute itself.
        let mut known: Vec<Expr> = Vec::new();
        for e in &self.torn_reads(block) {
            e.visit(&mut |s| {
                if matches!(s, Expr::Var(_) | Expr::Der(_) | Expr::Param(_))
                    && !unknowns.contains(s)
                    && !known.contains(s)
                {
                    known.push(s.clone());
                }
            });
        }
        let leaf = |e: &Expr| -> &Ident {
            match e {
                Expr::Var(v) => &locals.vars[*v],
                Expr::Der(v) => &locals.ders[*v],
                Expr::Param(i) => &locals.params[*i],
                _ => unreachable!("only leaves are inputs"),
            }
        };
        let loads = known.iter().enumerate().map(|(k, e)| {
            let (local, k) = (leaf(e), index(k));
            quote!(let #local = known[#k];)
        });
        let inputs = known.iter().map(|e| match e {
            Expr::Param(i) => {
                let i = index(*i);
                quote!(params[#i])
            }
            e => {
                let local = leaf(e);
                quote!(#local)
            }
        });

        let generic = self.emitter(quote!(U));
        let tear_loads = block.tearing.iter().enumerate().map(|(k, &v)| {
            let (local, k) = (self.target(v), index(k));
            quote!(let #local = tear[#k];)
        });
        let (inner, inner_vars, slot_values) = self.inner_steps(block, &generic);
        let residual_values = block.residuals.iter().map(|&e| {
            let doc = format!(" residual of {}", model.equations[e].text);
            let value = match slot_values
                .iter()
                .find(|(v, _)| *v == self.causal.matched[e])
            {
                Some((v, value)) => {
                    let tear = self.target(*v);
                    quote!(#tear - #value)
                }
                None => {
                    let eq = &model.equations[e];
                    generic.scalar(&Expr::bin(BinOp::Sub, eq.lhs.clone(), eq.rhs.clone()))
                }
            };
            quote!(#[doc = #doc] { #value })
        });
        let plain = self.emitter(quote!(f64));
        let start_values = starts.iter().map(|s| match s {
            Some(e) => plain.scalar(e),
            None => quote!(0.0),
        });
        let start_loads = known.iter().enumerate().filter_map(|(k, e)| {
            let used = starts.iter().flatten().any(|s| s.any(&|x| x == e));
            let (local, k) = (leaf(e), index(k));
            used.then(|| quote!(let #local = known[#k];))
        });
        let tearing_names = block.tearing.iter().map(|&v| self.unknown_name(v));

        let (n, m, i) = (
            index(block.tearing.len()),
            index(known.len()),
            index(inner_vars.len()),
        );
        let ty = format_ident!("Loop{}", block.index);
        let number = index(block.index);
        let solver = if block.linear {
            quote!(solve_linear)
        } else {
            quote!(solve_nonlinear)
        };
        let outputs = block
            .tearing
            .iter()
            .chain(&inner_vars)
            .map(|&v| self.target(v));
        let values = (0..block.tearing.len())
            .map(|k| {
                let k = index(k);
                quote!(tear[#k])
            })
            .chain((0..inner_vars.len()).map(|k| {
                let k = index(k);
                quote!(inner[#k])
            }));
        let texts: Vec<&str> = block
            .equations
            .iter()
            .map(|&e| model.equations[e].text.as_str())
            .collect();
        let heading = format!(
            " {} loop (block {}): {}",
            if block.linear { "linear" } else { "nonlinear" },
            block.index,
            texts.join("; ")
        );
        let body = quote! {
            #(#loads)*
            #(#tear_loads)*
            #(#inner)*
            [#(#residual_values),*]
        };
        let constants = quote! {
            const BLOCK: usize = #number;
            const TEARING: [&'static str; #n] = [#(#tearing_names),*];
            fn start(&self, known: &[f64; #m]) -> [f64; #n] {
                #(#start_loads)*
                [#(#start_values),*]
            }
        };
        let (definition, value) = if !has_slot(block) {
            (
                quote! {
                    struct #ty;
                    impl<T: ::modia_runtime::Scalar> ::modia_runtime::__private::TornBlock<T, #n, #m, #i> for #ty {
                        #constants
                        fn residuals<U: ::modia_runtime::Scalar>(
                            &self, time: U, known: &[U; #m], tear: &[U; #n], inner: &mut [U; #i],
                        ) -> [U; #n] {
                            #body
                        }
                    }
                },
                quote!(#ty),
            )
        } else {
            (
                quote! {
                    struct #ty<'a, S, W> {
                        slots: &'a S,
                        weights: &'a [W],
                    }
                    impl<S: ::modia_runtime::Slots, T: ::modia_runtime::Scalar> #ty<'_, S, T> {
                        #[inline]
                        fn eval<U: ::modia_runtime::Scalar, W: ::modia_runtime::Weights<U>>(
                            &self, weights: W, time: U, known: &[U; #m], tear: &[U; #n], inner: &mut [U; #i],
                        ) -> [U; #n] {
                            #body
                        }
                    }
                    impl<S: ::modia_runtime::Slots, T: ::modia_runtime::Scalar> ::modia_runtime::__private::TornBlock<T, #n, #m, #i> for #ty<'_, S, T> {
                        #constants
                        fn residuals<U: ::modia_runtime::Scalar>(
                            &self, time: U, known: &[U; #m], tear: &[U; #n], inner: &mut [U; #i],
                        ) -> [U; #n] {
                            self.eval(::modia_runtime::Constant(self.weights), time, known, tear, inner)
                        }
                        fn residuals_exact(
                            &self, time: T, known: &[T; #m], tear: &[T; #n], inner: &mut [T; #i],
                        ) -> [T; #n] {
                            self.eval(self.weights, time, known, tear, inner)
                        }
                        fn residuals_weighted<U: ::modia_runtime::Scalar>(
                            &self, weights: &[U], time: U, known: &[U; #m], tear: &[U; #n], inner: &mut [U; #i],
                        ) -> [U; #n] {
                            self.eval(weights, time, known, tear, inner)
                        }
                    }
                },
                quote!(#ty { slots, weights }),
            )
        };
        let inputs: Vec<TokenStream> = inputs.collect();
        TornParts {
            heading,
            solve: quote! {
                let (tear, inner) = ::modia_runtime::__private::#solver(&#value, time, &[#(#inputs),*])?;
                (#(#values,)*)
            },
            definition,
            value,
            inputs,
            known,
            outputs: outputs.cloned().collect(),
            vars: block.tearing.iter().chain(&inner_vars).copied().collect(),
            slots: has_slot(block),
        }
    }

    /// The code of the inner steps (each result also stored in `inner`),
    /// the variables stored in `inner` in order, and for each slot output
    /// that is a tearing variable the local holding the slot's value.
    fn inner_steps(
        &self,
        block: &Torn,
        generic: &Emitter<'_>,
    ) -> (Vec<TokenStream>, Vec<usize>, Vec<(usize, Ident)>) {
        let mut code = Vec::new();
        let mut fresh = self.locals.fresh();
        let mut stored: Vec<usize> = Vec::new();
        let mut slot_values = Vec::new();
        let mut store = |v: usize, code: &mut Vec<TokenStream>| {
            let (local, k) = (self.target(v), index(stored.len()));
            code.push(quote!(inner[#k] = #local;));
            stored.push(v);
        };
        for step in &block.inner {
            match step {
                Inner::Solved(e, v, solution) => {
                    let (local, value) = (self.target(*v), generic.scalar(solution));
                    let doc = format!(" {}", self.model.equations[*e].text);
                    code.push(quote! {
                        #[doc = #doc]
                        let #local = #value;
                    });
                    store(*v, &mut code);
                }
                Inner::Unit { unit, physics } => {
                    let slot = &self.slots[*unit];
                    let physics_code = physics
                        .iter()
                        .map(|(e, v, solution)| {
                            let (local, value) = (self.target(*v), generic.scalar(solution));
                            let doc = format!(" {}", self.model.equations[*e].text);
                            quote! {
                                #[doc = #doc]
                                let #local = #value;
                            }
                        })
                        .collect();
                    let targets: Vec<Ident> = slot
                        .outputs
                        .iter()
                        .map(|&v| {
                            let local = self.target(v);
                            if block.tearing.contains(&v) {
                                let value =
                                    fresh.name(&format!("{}_from_{}", bare(local), slot.name));
                                slot_values.push((v, value.clone()));
                                value
                            } else {
                                local.clone()
                            }
                        })
                        .collect();
                    code.push(self.slot_call(
                        *unit,
                        physics_code,
                        &quote!(U),
                        &quote!(self.slots),
                        &targets,
                    ));
                    for &v in slot.outputs.iter().chain(&slot.internals) {
                        if !block.tearing.contains(&v) {
                            store(v, &mut code);
                        }
                    }
                }
            }
        }
        (code, stored, slot_values)
    }
}

/// The code of a torn block in pieces.
pub(super) struct TornParts {
    /// The comment that heads it.
    pub heading: String,
    /// The loop's type and its `TornBlock` implementation.
    pub definition: TokenStream,
    /// The loop's value (`Loop3`, or `Loop3 { slots, weights }`).
    pub value: TokenStream,
    /// The block expression's statements that solve it and yield its outputs.
    pub solve: TokenStream,
    /// The known inputs' values, in order.
    pub inputs: Vec<TokenStream>,
    /// The known inputs as leaves.
    pub known: Vec<Expr>,
    /// The locals of its outputs: the tearing variables, then the inner unknowns.
    pub outputs: Vec<Ident>,
    /// The variables of the outputs, in the same order.
    pub vars: Vec<usize>,
    /// Whether a slot is evaluated inside it.
    pub slots: bool,
}

/// Whether a slot is evaluated inside `block`.
fn has_slot(block: &Torn) -> bool {
    block.inner.iter().any(|s| matches!(s, Inner::Unit { .. }))
}
