//! From a causalized flat model to the Rust type that implements
//! `modia_runtime::Model`.

mod expr;
mod names;
mod report;

use crate::flatten::FlatModel;
use crate::structure::{Block, Causal};
use crate::symbolic::Expr;
use expr::Emitter;
use names::Locals;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// The generated type and its `Model` implementation.
pub fn generate(model: &FlatModel, causal: &Causal) -> syn::Result<TokenStream> {
    let generator = Generator::new(model, causal);
    let name = &model.name;
    let vis = &model.vis;
    let docs = &model.docs;
    let items = generator.items()?;
    let source = pretty(&quote! {
        impl ::modia_runtime::Model for #name { #(#items)* }
    })?;
    Ok(quote! {
        #(#docs)*
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
        #vis struct #name;

        #[allow(non_snake_case, unused_variables, unused_parens, unused_doc_comments, clippy::all)]
        impl ::modia_runtime::Model for #name {
            const SOURCE: &'static str = #source;
            #(#items)*
        }
    })
}

/// An index or length as an unsuffixed literal (`3`, not `3usize`).
fn index(k: usize) -> proc_macro2::Literal {
    proc_macro2::Literal::usize_unsuffixed(k)
}

/// The generated code as formatted Rust source.
fn pretty(tokens: &TokenStream) -> syn::Result<String> {
    let file: syn::File = syn::parse2(tokens.clone())?;
    Ok(prettyplease::unparse(&file))
}

struct Generator<'a> {
    model: &'a FlatModel,
    causal: &'a Causal,
    locals: Locals,
}

/// Signals of `observe`, in `Model::VARIABLES` order.
enum Signal {
    Value(usize),
    Derivative(usize),
}

impl<'a> Generator<'a> {
    fn new(model: &'a FlatModel, causal: &'a Causal) -> Self {
        Generator {
            model,
            causal,
            locals: Locals::new(model),
        }
    }

    fn emitter(&self, ty: TokenStream) -> Emitter<'_> {
        Emitter {
            locals: &self.locals,
            ty,
        }
    }

    fn signals(&self) -> Vec<Signal> {
        let states = self.causal.states.iter().map(|&v| Signal::Value(v));
        let algebraic = (0..self.model.vars.len())
            .filter(|&v| !self.causal.is_state[v])
            .map(Signal::Value);
        let ders = self.causal.states.iter().map(|&v| Signal::Derivative(v));
        states.chain(algebraic).chain(ders).collect()
    }

    fn signal_name(&self, s: &Signal) -> String {
        match s {
            Signal::Value(v) => self.model.vars[*v].name.clone(),
            Signal::Derivative(v) => format!("der({})", self.model.vars[*v].name),
        }
    }

    fn items(&self) -> syn::Result<Vec<TokenStream>> {
        let name = self.model.name.to_string();
        let states: Vec<&str> = self
            .causal
            .states
            .iter()
            .map(|&v| self.model.vars[v].name.as_str())
            .collect();
        let params: Vec<&str> = self.model.params.iter().map(|p| p.name.as_str()).collect();
        let variables: Vec<String> = self.signals().iter().map(|s| self.signal_name(s)).collect();
        let structure = report::structure(self.model, self.causal);
        let resolve = self.resolve_parameters()?;
        let initial = self.initial_state();
        let derivatives = self.derivatives();
        let observe = self.observe();
        Ok(vec![
            quote!(const NAME: &'static str = #name;),
            quote!(const STATES: &'static [&'static str] = &[#(#states),*];),
            quote!(const PARAMETERS: &'static [&'static str] = &[#(#params),*];),
            quote!(const VARIABLES: &'static [&'static str] = &[#(#variables),*];),
            resolve,
            initial,
            derivatives,
            observe,
            quote! {
                fn structure(&self) -> &'static ::modia_runtime::Structure {
                    static STRUCTURE: ::modia_runtime::Structure = #structure;
                    &STRUCTURE
                }
            },
        ])
    }

    /// Parameters in dependency order, each its override or its default.
    fn resolve_parameters(&self) -> syn::Result<TokenStream> {
        let order = crate::flatten::parameter_order(self.model)?;
        let emitter = self.emitter(quote!(f64));
        let n = index(self.model.params.len());
        let lines = order.iter().map(|&i| {
            let local = &self.locals.params[i];
            let default = emitter.scalar(&self.model.params[i].default);
            let i = index(i);
            quote! {
                let #local: f64 = match given[#i] { Some(value) => value, None => #default };
                params[#i] = #local;
            }
        });
        Ok(quote! {
            fn resolve_parameters(&self, given: &[Option<f64>], params: &mut [f64]) {
                assert!(given.len() == #n && params.len() == #n, "resolve_parameters needs {} entries", #n);
                #(#lines)*
            }
        })
    }

    fn initial_state(&self) -> TokenStream {
        let emitter = self.emitter(quote!(T));
        let values: Vec<TokenStream> = self
            .causal
            .states
            .iter()
            .map(|&v| {
                let var = &self.model.vars[v];
                match var.init.as_ref().or(var.start.as_ref()) {
                    Some(e) => emitter.scalar(e),
                    None => quote!(<T>::from(0.0)),
                }
            })
            .collect();
        let used: Vec<&Expr> = self
            .causal
            .states
            .iter()
            .filter_map(|&v| {
                self.model.vars[v]
                    .init
                    .as_ref()
                    .or(self.model.vars[v].start.as_ref())
            })
            .collect();
        let loads = self.load_params(&used);
        let stores = values.iter().enumerate().map(|(k, value)| {
            let k = index(k);
            quote!(x0[#k] = #value;)
        });
        quote! {
            fn initial_state<T: ::modia_runtime::Scalar>(&self, params: &[T], x0: &mut [T]) {
                #(#loads)*
                #(#stores)*
            }
        }
    }

    fn derivatives(&self) -> TokenStream {
        let needed = self.needed_blocks();
        let blocks: Vec<&Block> = self
            .causal
            .blocks
            .iter()
            .zip(&needed)
            .filter(|(_, n)| **n)
            .map(|(b, _)| b)
            .collect();
        let body = self.evaluate(&blocks);
        let checks = self.dimension_checks(quote!(ders), "derivatives", self.causal.states.len());
        let stores = self.causal.states.iter().enumerate().map(|(k, &v)| {
            let (local, k) = (&self.locals.ders[v], index(k));
            quote!(ders[#k] = #local;)
        });
        quote! {
            fn derivatives<T: ::modia_runtime::Scalar, S: ::modia_runtime::Slots>(
                &self, time: T, states: &[T], params: &[T], slots: &S, ders: &mut [T],
            ) -> ::core::result::Result<(), ::modia_runtime::ModelError> {
                #checks
                #body
                #(#stores)*
                Ok(())
            }
        }
    }

    fn observe(&self) -> TokenStream {
        let blocks: Vec<&Block> = self.causal.blocks.iter().collect();
        let body = self.evaluate(&blocks);
        let signals = self.signals();
        let checks = self.dimension_checks(quote!(out), "outputs", signals.len());
        let stores = signals.iter().enumerate().map(|(k, s)| {
            let local = match s {
                Signal::Value(v) => &self.locals.vars[*v],
                Signal::Derivative(v) => &self.locals.ders[*v],
            };
            let k = index(k);
            quote!(out[#k] = #local;)
        });
        quote! {
            fn observe<T: ::modia_runtime::Scalar, S: ::modia_runtime::Slots>(
                &self, time: T, states: &[T], params: &[T], slots: &S, out: &mut [T],
            ) -> ::core::result::Result<(), ::modia_runtime::ModelError> {
                #checks
                #body
                #(#stores)*
                Ok(())
            }
        }
    }

    /// Length checks that turn the argument slices into arrays, so that the
    /// straight-line code below indexes without bounds checks.
    fn dimension_checks(&self, output: TokenStream, what: &str, n_out: usize) -> TokenStream {
        let (n_x, n_p, n_out) = (
            index(self.causal.states.len()),
            index(self.model.params.len()),
            index(n_out),
        );
        quote! {
            let states: &[T; #n_x] = ::modia_runtime::model::fixed(states, "states")?;
            let params: &[T; #n_p] = ::modia_runtime::model::fixed(params, "parameters")?;
            let #output: &mut [T; #n_out] = ::modia_runtime::model::fixed_mut(#output, #what)?;
        }
    }

    /// Loads of the states and of the parameters that `exprs` use, then one
    /// assignment per block.
    fn evaluate(&self, blocks: &[&Block]) -> TokenStream {
        let solutions: Vec<&Expr> = blocks
            .iter()
            .map(|Block::Explicit { solution, .. }| solution)
            .collect();
        let loads = self.load_params(&solutions);
        let states = self.causal.states.iter().enumerate().map(|(k, &v)| {
            let (local, k) = (&self.locals.vars[v], index(k));
            quote!(let #local = states[#k];)
        });
        let emitter = self.emitter(quote!(T));
        let assignments = blocks.iter().map(
            |Block::Explicit {
                 equation,
                 var,
                 solution,
             }| {
                let target = if self.causal.is_state[*var] {
                    &self.locals.ders[*var]
                } else {
                    &self.locals.vars[*var]
                };
                let value = emitter.scalar(solution);
                let comment = format!(" {}", self.model.equations[*equation].text);
                let doc = format_ident!("doc");
                quote! {
                    #[#doc = #comment]
                    let #target = #value;
                }
            },
        );
        quote!(#(#states)* #(#loads)* #(#assignments)*)
    }

    fn load_params(&self, exprs: &[&Expr]) -> Vec<TokenStream> {
        let mut used = vec![false; self.model.params.len()];
        for e in exprs {
            e.visit(&mut |s| {
                if let Expr::Param(i) = s {
                    used[*i] = true;
                }
            });
        }
        (0..used.len())
            .filter(|&i| used[i])
            .map(|i| {
                let (local, i) = (&self.locals.params[i], index(i));
                quote!(let #local = params[#i];)
            })
            .collect()
    }

    /// Which blocks the state derivatives depend on.
    fn needed_blocks(&self) -> Vec<bool> {
        let blocks = &self.causal.blocks;
        let position: std::collections::HashMap<usize, usize> = blocks
            .iter()
            .enumerate()
            .map(|(k, Block::Explicit { var, .. })| (*var, k))
            .collect();
        let mut needed = vec![false; blocks.len()];
        let mut work: Vec<usize> = self.causal.states.iter().map(|v| position[v]).collect();
        while let Some(k) = work.pop() {
            if std::mem::replace(&mut needed[k], true) {
                continue;
            }
            let Block::Explicit { solution, .. } = &blocks[k];
            solution.visit(&mut |e| {
                // A state's value is an input; its derivative and algebraic
                // variables are results of other blocks.
                let computed = match e {
                    Expr::Der(v) => Some(v),
                    Expr::Var(v) if !self.causal.is_state[*v] => Some(v),
                    _ => None,
                };
                if let Some(&j) = computed.and_then(|v| position.get(v)) {
                    work.push(j);
                }
            });
        }
        needed
    }
}
