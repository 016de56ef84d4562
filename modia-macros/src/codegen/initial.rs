//! What the start of a simulation needs beyond the `init` values:
//!
//! - the residuals of the initial equations (`Model::initial_residuals`),
//!   with every quantity read from `observe` at the state, which the
//!   runtime solves for the states they determine;
//! - the run-time check of the `init` values of variables that did not
//!   become states, and of aliases whose `init` stayed with them because
//!   their representative has its own (`Model::check_initial`): each is
//!   computed by `observe` from the initial state and compared with its
//!   `init` expression at the parameters, so that a consistent `init` is
//!   honoured and an inconsistent one is an error naming the variable,
//!   the requested and the computed value (Modia's behaviour). The values
//!   depend on the parameters, so the check cannot be done at compile
//!   time.

use super::{Generator, Signal, index};
use crate::symbolic::Expr;
use proc_macro2::TokenStream;
use quote::quote;

impl Generator<'_> {
    /// `fn check_initial`, or nothing (the trait's default accepts every
    /// initial state) if no variable outside the states has an `init`.
    pub(super) fn check_initial(&self) -> TokenStream {
        let signals = self.signals();
        // (position in `observe`'s output, name, init expression)
        let checked: Vec<(usize, &str, &Expr)> = signals
            .iter()
            .enumerate()
            .filter_map(|(k, s)| match s {
                Signal::Value(v) if !self.causal.is_state[*v] => {
                    let var = &self.model.vars[*v];
                    var.init.as_ref().map(|e| (k, var.name.as_str(), e))
                }
                Signal::Alias(a) => {
                    let alias = &self.model.aliases[*a];
                    alias.init.as_ref().map(|e| (k, alias.name.as_str(), e))
                }
                _ => None,
            })
            .collect();
        if checked.is_empty() {
            return TokenStream::new();
        }
        let inits: Vec<&Expr> = checked.iter().map(|(_, _, e)| *e).collect();
        let loads = self.load_params(&inits);
        let emitter = self.emitter(quote!(f64));
        let checks = checked.iter().map(|(k, name, e)| {
            let (k, value) = (index(*k), emitter.scalar(e));
            quote!(::modia_runtime::__private::check_init(#name, #value, out[#k])?;)
        });
        let (n_out, n_p) = (index(signals.len()), index(self.model.params.len()));
        quote! {
            fn check_initial<S: ::modia_runtime::Slots>(
                &self, t0: f64, x0: &[f64], params: &[f64], slots: &S,
            ) -> ::core::result::Result<(), ::modia_runtime::ModelError> {
                let mut out = [0.0f64; #n_out];
                ::modia_runtime::Model::observe(self, t0, x0, params, slots, &mut out)?;
                let (params, _): (&[f64; #n_p], &[f64]) =
                    ::modia_runtime::__private::split_parameters(params, slots)?;
                #(#loads)*
                #(#checks)*
                Ok(())
            }
        }
    }

    /// `fn initial_residuals`: `lhs − rhs` of each initial equation, with
    /// its variables and derivatives read from `observe` at the state
    /// (which computes them as the simulation does); nothing (the trait's
    /// default) for a model without initial equations.
    pub(super) fn initial_residuals(&self) -> TokenStream {
        let initial = &self.model.initial;
        if initial.is_empty() {
            return TokenStream::new();
        }
        let signals = self.signals();
        let sides: Vec<&Expr> = initial.iter().flat_map(|eq| [&eq.lhs, &eq.rhs]).collect();
        let mut used = vec![false; signals.len()];
        for side in &sides {
            side.visit(&mut |e| {
                let signal = signals.iter().position(|s| match (s, e) {
                    (Signal::Value(v), Expr::Var(u)) | (Signal::Derivative(v), Expr::Der(u)) => {
                        v == u
                    }
                    _ => false,
                });
                if let Some(k) = signal {
                    used[k] = true;
                }
            });
        }
        let reads = signals
            .iter()
            .enumerate()
            .filter(|(k, _)| used[*k])
            .map(|(k, s)| {
                let local = match s {
                    Signal::Derivative(v) => &self.locals.ders[*v],
                    Signal::Value(v) => &self.locals.vars[*v],
                    Signal::Alias(a) => &self.locals.aliases[*a],
                };
                let k = index(k);
                quote!(let #local = out[#k];)
            });
        let loads = self.load_params(&sides);
        let emitter = self.emitter(quote!(T));
        let residuals = initial.iter().enumerate().map(|(k, eq)| {
            let (k, lhs, rhs) = (index(k), emitter.scalar(&eq.lhs), emitter.scalar(&eq.rhs));
            quote!(residuals[#k] = (#lhs) - (#rhs);)
        });
        let (n_out, n_p, n_r) = (
            index(signals.len()),
            index(self.model.params.len()),
            index(initial.len()),
        );
        quote! {
            fn initial_residuals<T: ::modia_runtime::Scalar, S: ::modia_runtime::Slots>(
                &self, time: T, states: &[T], params: &[T], slots: &S, residuals: &mut [T],
            ) -> ::core::result::Result<(), ::modia_runtime::ModelError> {
                let mut out = [<T>::from(0.0); #n_out];
                ::modia_runtime::Model::observe(self, time, states, params, slots, &mut out)?;
                let (params, _): (&[T; #n_p], &[T]) =
                    ::modia_runtime::__private::split_parameters(params, slots)?;
                let residuals: &mut [T; #n_r] =
                    ::modia_runtime::__private::fixed_mut(residuals, "initial residuals")?;
                #(#reads)*
                #(#loads)*
                #(#residuals)*
                Ok(())
            }
        }
    }
}
