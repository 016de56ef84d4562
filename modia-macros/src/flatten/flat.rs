//! The flat model: parameters, variables and equations, all by index.

use crate::symbolic::{DerivativeRule, Expr};
use proc_macro2::{Span, TokenStream};
use syn::{Attribute, Ident, Visibility};

/// A model reduced to scalar variables, parameters and equations.
#[derive(Debug, Clone)]
pub struct FlatModel {
    /// The model's name, which becomes the generated type's name.
    pub name: Ident,
    /// Visibility of the generated type.
    pub vis: Visibility,
    /// Doc comments, passed on to the generated type.
    pub docs: Vec<Attribute>,
    /// Parameters in declaration order; `p[i]` in generated code.
    pub params: Vec<FlatParam>,
    /// Variables in declaration order.
    pub vars: Vec<FlatVar>,
    /// Equations in source order (a model's own, then its components',
    /// then those of the connections).
    pub equations: Vec<FlatEquation>,
    /// Variables removed by alias elimination ([`super::eliminate_aliases`]):
    /// still observed under their own names, computed from `value`.
    pub aliases: Vec<FlatAlias>,
    /// The derivative rules of user functions (`derivative f(a) = [..];`),
    /// which index reduction differentiates through.
    pub derivatives: Vec<DerivativeRule>,
    /// The connection sets, for messages in the modeler's terms; only in
    /// the model as written (alias elimination renumbers the variables and
    /// leaves this empty).
    pub connection_sets: Vec<ConnectionSet>,
}

/// Connectors joined by `connect` into one set.
#[derive(Debug, Clone)]
pub struct ConnectionSet {
    /// The connectors as named in the model (`R.p`), in order of connection.
    pub connectors: Vec<String>,
    /// The variables of all of them (potentials and flows).
    pub variables: Vec<usize>,
    /// The first `connect` of the set, where messages about it point.
    pub tokens: proc_macro2::TokenStream,
}

/// A variable that alias elimination removed.
#[derive(Debug, Clone)]
pub struct FlatAlias {
    /// Hierarchical name.
    pub name: String,
    /// Its value: `±` a remaining variable, a constant or `±` a parameter.
    pub value: Expr,
    /// Its `init`, when that could not move to its representative (which
    /// has one of its own, or is a constant): checked at the start.
    pub init: Option<Expr>,
}

/// A parameter with its default expression (over other parameters).
#[derive(Debug, Clone)]
pub struct FlatParam {
    /// Hierarchical name, e.g. `T` or `R.R`.
    pub name: String,
    /// Where it was declared.
    pub span: Span,
    /// The default value.
    pub default: Expr,
}

/// An unknown of the model.
#[derive(Debug, Clone)]
pub struct FlatVar {
    /// Hierarchical name.
    pub name: String,
    /// Where it was declared.
    pub span: Span,
    /// `init`: the initial value if the variable becomes a state.
    pub init: Option<Expr>,
    /// `start`: a guess for iterations.
    pub start: Option<Expr>,
}

/// One scalar equation `lhs = rhs`.
#[derive(Debug, Clone)]
pub struct FlatEquation {
    /// Left-hand side.
    pub lhs: Expr,
    /// Right-hand side.
    pub rhs: Expr,
    /// The equation as readable text, for reports and comments.
    pub text: String,
    /// Its tokens as written, for diagnostics that underline the whole equation.
    pub tokens: TokenStream,
    /// Its attributes (`#[name(..)]`, `#[replace_with_ann(..)]`), checked
    /// for known names; later passes interpret them.
    pub attrs: Vec<Attribute>,
}

impl FlatModel {
    /// `e` as readable text with this model's names.
    pub fn print(&self, e: &Expr) -> String {
        let vars: Vec<String> = self.vars.iter().map(|v| v.name.clone()).collect();
        let params: Vec<String> = self.params.iter().map(|p| p.name.clone()).collect();
        super::print::print_expr(e, &vars, &params)
    }

    /// Whether variable `v` appears differentiated anywhere, i.e. is a state.
    pub fn state_flags(&self) -> Vec<bool> {
        let mut flags = vec![false; self.vars.len()];
        for eq in &self.equations {
            for side in [&eq.lhs, &eq.rhs] {
                side.visit(&mut |e| {
                    if let Expr::Der(v) = e {
                        flags[*v] = true;
                    }
                });
            }
        }
        flags
    }
}
