//! Collecting every error of a model, so the user sees all of them in one
//! compile (as `serde_derive`'s `Ctxt` does).

use proc_macro2::Span;
use std::fmt::Display;

/// A list of compile errors, each at its span.
#[derive(Default)]
pub struct Errors {
    list: Vec<syn::Error>,
}

impl Errors {
    /// Records an error at `span`.
    pub fn at(&mut self, span: Span, message: impl Display) {
        self.list.push(syn::Error::new(span, message));
    }

    /// Records an error that underlines all of `tokens`.
    pub fn spanned(&mut self, tokens: &impl quote::ToTokens, message: impl Display) {
        self.list.push(syn::Error::new_spanned(tokens, message));
    }

    /// Records an already built error.
    pub fn push(&mut self, error: syn::Error) {
        self.list.push(error);
    }

    /// Returns the errors recorded so far as one error, leaving the list
    /// empty; `Ok(())` if there are none. For passes that cannot go on
    /// after an error.
    pub fn take(&mut self) -> syn::Result<()> {
        std::mem::take(self).finish(())
    }

    /// The errors recorded, in order.
    #[cfg(test)]
    pub fn iter(&self) -> impl Iterator<Item = &syn::Error> {
        self.list.iter()
    }

    /// The `compile_error!` invocations that report every error at its span.
    pub fn to_compile_error(&self) -> proc_macro2::TokenStream {
        self.list.iter().map(syn::Error::to_compile_error).collect()
    }

    /// All errors combined into one, or `Ok(value)` if there are none.
    pub fn finish<T>(self, value: T) -> syn::Result<T> {
        let mut iter = self.list.into_iter();
        match iter.next() {
            None => Ok(value),
            Some(mut first) => {
                first.extend(iter);
                Err(first)
            }
        }
    }
}

impl From<syn::Error> for Errors {
    /// The errors combined in `error`, each on its own.
    fn from(error: syn::Error) -> Errors {
        Errors {
            list: error.into_iter().collect(),
        }
    }
}
