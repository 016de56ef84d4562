//! Reuse across blocks and crates by Rust path.
//!
//! A proc macro sees only its own input, so a block that uses a model of
//! another block (`R: lib::electrical::Resistor;`) cannot read that model's
//! definition. Every definition therefore also expands to a callback, a
//! hidden `#[macro_export] macro_rules!` re-exported under the definition's
//! own name (macros and types live in different namespaces, so
//! `lib::electrical::Resistor` names both the type and the callback, and a
//! `use` imports both):
//!
//! ```text
//! macro_rules! __modia_Resistor_<hash> {
//!     ([$($path:tt)*] $($rest:tt)*) => {
//!         ::modia_runtime::model! { @import [$($path)*] => Resistor_<hash> { <definitions> } $($rest)* }
//!     };
//! }
//! pub use __modia_Resistor_<hash> as Resistor;
//! ```
//!
//! The definitions are the model's own tokens and those of everything it
//! uses, transitively, each under a key unique across crates and with the
//! keys its references resolve to. A block that refers to a path it has no
//! definition for expands to `path! { [path] <the block> }`: the callback
//! puts the definitions in front of the block and calls `model!` again,
//! once per such path, until every reference resolves.

use super::library::Library;
use crate::syntax::DefKind;
use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;

/// The callback items of local entry `k`.
pub fn exports(lib: &Library, k: usize) -> TokenStream {
    let entry = &lib.entries[k];
    let key = Ident::new(&entry.key, Span::call_site());
    let callback = Ident::new(&format!("__modia_{}", entry.key), Span::call_site());
    let name = &entry.def.name;
    let vis = &entry.def.vis;
    let defs = lib.closure(k).into_iter().map(|j| {
        let e = &lib.entries[j];
        let key = Ident::new(&e.key, Span::call_site());
        let scope = e.refs.iter().map(|(path, target)| {
            let target = Ident::new(&lib.entries[*target].key, Span::call_site());
            quote!((#path) => #target)
        });
        let tokens = &e.def.tokens;
        quote!(def #key [#(#scope),*] #tokens)
    });
    quote! {
        #[doc(hidden)]
        #[macro_export]
        macro_rules! #callback {
            ([$($path:tt)*] $($rest:tt)*) => {
                ::modia_runtime::model! { @import [$($path)*] => #key { #(#defs)* } $($rest)* }
            };
        }
        #[doc(hidden)]
        #[allow(unused_imports)]
        #vis use #callback as #name;
    }
}

/// The expansion of a block that still refers to `path` without its
/// definition: a call of the definition's callback with the whole block.
pub fn callback_call(path: &syn::Path, block: TokenStream) -> TokenStream {
    quote!(#path ! { [#path] #block })
}

/// The type that a definition that is not simulated on its own (a
/// connector, a partial model, a model with ports) becomes: documentation
/// and a name for the callback's `use`.
pub fn component_type(lib: &Library, k: usize) -> TokenStream {
    let def = lib.entries[k].def;
    let docs = def.attrs.iter().filter(|a| a.path().is_ident("doc"));
    let (vis, name) = (&def.vis, &def.name);
    let what = match def.kind {
        DefKind::Connector => {
            "A connector of the modeling language (see the `model!` block that defines it)."
        }
        _ => {
            "A component or base model of the modeling language; it is used in other models and not simulated on its own."
        }
    };
    quote! {
        #(#docs)*
        #[doc = ""]
        #[doc = #what]
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
        #vis struct #name;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    #[test]
    fn a_callback_delivers_the_closure_of_its_model() {
        let block: ModelBlock = syn::parse_str(
            "connector Pin { potential v; flow i; } model Other { var x; } pub model R { p: Pin; }",
        )
        .unwrap();
        let (lib, _) = Library::build(&block, "s", &[]).unwrap();
        let text = exports(&lib, 2).to_string();
        assert!(
            text.contains(&format!("macro_rules ! __modia_{}", lib.entries[2].key)),
            "{text}"
        );
        assert!(
            text.contains(&format!("pub use __modia_{} as R", lib.entries[2].key)),
            "{text}"
        );
        // Pin, then R, which refers to it by key; not the unrelated model.
        let pin = text.find("connector Pin").unwrap();
        let r = text.find("model R").unwrap();
        assert!(pin < r && !text.contains("Other"), "{text}");
        assert!(
            text.contains(&format!("[(Pin) => {}]", lib.entries[0].key)),
            "{text}"
        );
        // What the callback delivers parses as an import.
        let delivered = format!(
            "@import [lib::R] => {} {{ {} }} model Top {{ r: lib::R; }}",
            lib.entries[2].key,
            text[text.find("{ def").unwrap() + 1..text.find("} $").unwrap()].trim()
        );
        let block: ModelBlock = syn::parse_str(&delivered).unwrap();
        assert_eq!(block.imports[0].defs.len(), 2);
    }

    #[test]
    fn an_unresolved_path_calls_its_callback_with_the_block() {
        let path: syn::Path = syn::parse_str("lib::R").unwrap();
        let call = callback_call(&path, quote!(model Top { r: lib::R; }));
        assert_eq!(
            call.to_string(),
            "lib :: R ! { [lib :: R] model Top { r : lib :: R ; } }"
        );
    }
}
