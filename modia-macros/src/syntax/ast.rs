//! The model AST: what the user wrote, with spans, before name resolution.

use proc_macro2::TokenStream;
use syn::{Attribute, Expr, Ident, Visibility};

/// The contents of one `model! { ... }` invocation.
#[derive(Debug)]
pub struct ModelBlock {
    /// The models, in source order.
    pub models: Vec<ModelDef>,
}

/// `pub model Name { ... }`.
#[derive(Debug)]
pub struct ModelDef {
    /// Doc comments and other outer attributes, passed on to the generated type.
    pub attrs: Vec<Attribute>,
    /// Visibility of the generated type.
    pub vis: Visibility,
    /// The model's name.
    pub name: Ident,
    /// `param` declarations, in source order.
    pub params: Vec<ParamDecl>,
    /// `var` declarations, in source order (one entry per declared name).
    pub vars: Vec<VarDecl>,
    /// Equations of all `equations { }` sections, in source order.
    pub equations: Vec<Equation>,
}

/// `param NAME = EXPR;`
#[derive(Debug)]
pub struct ParamDecl {
    /// The parameter's name.
    pub name: Ident,
    /// Its default value; may refer to other parameters.
    pub default: Expr,
}

/// One name of a `var a, b(init = 1.0);` declaration.
#[derive(Debug)]
pub struct VarDecl {
    /// The variable's name.
    pub name: Ident,
    /// Attributes given in parentheses.
    pub attrs: Vec<VarAttr>,
}

/// An attribute of a variable declaration.
#[derive(Debug)]
pub struct VarAttr {
    /// `init` or `start`.
    pub key: Ident,
    /// The value; an expression of parameters.
    pub value: Expr,
}

/// `#[attr] LHS = RHS;`
#[derive(Debug)]
pub struct Equation {
    /// Attributes written before the equation (`#[name(..)]`, `#[replace_with_ann(..)]`).
    pub attrs: Vec<Attribute>,
    /// Left-hand side.
    pub lhs: Expr,
    /// Right-hand side.
    pub rhs: Expr,
    /// The equation's tokens, so diagnostics can underline all of it.
    pub tokens: TokenStream,
}
