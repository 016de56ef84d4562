//! The surface language: tokens of a `model!` block → the model AST.
//!
//! One `Parse` impl per construct; expressions stay `syn::Expr` here and are
//! checked and resolved by [`crate::flatten`].

pub mod arrays;
mod ast;
mod check;
mod parse;
mod precedence;

pub use ast::{
    Assignment, Component, Connect, DefKind, DerivativeDecl, Equation, INITIAL, ModelBlock,
    ModelDef, Modification, ParamDecl, Tag, VarDecl, VarKind, WhenClause, is_initial,
};
pub use check::check;
pub use parse::reparse;
pub use precedence::reassociate;
