//! The `model!` macro.
use proc_macro::TokenStream;

/// Compiles acausal models into `modia_runtime::Model` implementations.
#[proc_macro]
pub fn model(input: TokenStream) -> TokenStream {
    let _ = input;
    TokenStream::new()
}
