//! The surface language: tokens of a `model!` block → the model AST.
//!
//! One `Parse` impl per construct; expressions stay `syn::Expr` here and are
//! checked and resolved by [`crate::lower`].

mod ast;
mod parse;

pub use ast::{ModelBlock, ModelDef, VarDecl};
