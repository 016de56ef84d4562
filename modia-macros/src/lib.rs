//! The `model!` macro of modia-rs: an acausal-model compiler that runs while
//! `cargo build` does.
//!
//! This file only wires the entry point; each pass is a plain function over
//! data, unit-tested without the macro:
//!
//! 1. [`syntax`]: tokens → model AST (`syn::Parse`);
//! 2. [`flatten`]: name resolution and checks → a flat system of scalar
//!    equations over indexed variables and parameters;
//! 3. [`structure`]: incidence, maximum matching (Hopcroft–Karp), BLT
//!    (Tarjan), symbolic solution of each block;
//! 4. [`codegen`]: a type implementing `modia_runtime::Model`, with
//!    straight-line `derivatives` and `observe` generic over the scalar.

use proc_macro::TokenStream;

mod codegen;
mod diag;
mod flatten;
mod slots;
mod structure;
mod symbolic;
mod syntax;

/// Compiles acausal models into types that implement `modia_runtime::Model`.
///
/// See the `modia_runtime` crate documentation for the language.
#[proc_macro]
pub fn model(input: TokenStream) -> TokenStream {
    match syn::parse::<syntax::ModelBlock>(input).and_then(|block| compile(&block)) {
        Ok(tokens) => tokens.into(),
        Err(err) => err.to_compile_error().into(),
    }
}

/// Causalizes a flat model, places its slots and generates its code.
fn compile_flat(flat: &flatten::FlatModel) -> syn::Result<proc_macro2::TokenStream> {
    let tags = slots::collect_tags(flat)?;
    let causal = structure::causalize(flat)?;
    let slots = slots::analyze(flat, &causal, &tags)?;
    let steps = slots::schedule(flat, &causal, &slots)?;
    codegen::generate(flat, &causal, &slots, &steps)
}

/// Compiles every model of a block; the errors of all models are reported together.
fn compile(block: &syntax::ModelBlock) -> syn::Result<proc_macro2::TokenStream> {
    let mut errors = diag::Errors::default();
    let mut out = proc_macro2::TokenStream::new();
    for def in &block.models {
        let result = flatten::flatten(def).and_then(|flat| compile_flat(&flat));
        match result {
            Ok(tokens) => out.extend(tokens),
            Err(err) => errors.push(err),
        }
    }
    errors.finish(out)
}
