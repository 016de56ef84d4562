//! Rust identifiers for the locals of generated code.

use crate::flatten::FlatModel;
use proc_macro2::{Ident, Span};
use std::collections::HashSet;

/// Names of the arguments of generated functions; model names that clash
/// with them get a trailing underscore.
const RESERVED: [&str; 18] = [
    "time",
    "states",
    "params",
    "slots",
    "weights",
    "ders",
    "out",
    "given",
    "x0",
    "self",
    "Ok",
    "known",
    "tear",
    "inner",
    "ders_bar",
    "states_bar",
    "params_bar",
    "weights_bar",
];

/// The local identifier of every variable, parameter and state derivative.
pub struct Locals {
    /// Local of variable `v`'s value.
    pub vars: Vec<Ident>,
    /// Local of variable `v`'s derivative (meaningful for states).
    pub ders: Vec<Ident>,
    /// Local of parameter `i`.
    pub params: Vec<Ident>,
    /// Local of alias `a` (a variable removed by alias elimination).
    pub aliases: Vec<Ident>,
    /// The names above and the reserved ones.
    taken: HashSet<String>,
}

impl Locals {
    /// Readable, unique locals: `C.v` becomes `C_v`, `der(x)` becomes `der_x`.
    pub fn new(model: &FlatModel) -> Locals {
        let mut taken = Fresh {
            inherited: None,
            taken: RESERVED.iter().map(|s| s.to_string()).collect(),
        };
        let params = model
            .params
            .iter()
            .map(|p| taken.name(&sanitize(&p.name)))
            .collect();
        let vars = model
            .vars
            .iter()
            .map(|v| taken.name(&sanitize(&v.name)))
            .collect();
        let ders = model
            .vars
            .iter()
            .map(|v| taken.name(&format!("der_{}", sanitize(&v.name))))
            .collect();
        let aliases = model
            .aliases
            .iter()
            .map(|a| taken.name(&sanitize(&a.name)))
            .collect();
        Locals {
            vars,
            ders,
            params,
            aliases,
            taken: taken.taken,
        }
    }

    /// A source of further locals (for one generated function) that clash
    /// with none of these. It borrows these names instead of copying them:
    /// a model of 10⁴ sections has 10⁵ of them, and codegen asks for fresh
    /// names once per function and per straight run between loops.
    pub fn fresh(&self) -> Fresh<'_> {
        Fresh {
            inherited: Some(&self.taken),
            taken: HashSet::new(),
        }
    }
}

/// Hands out identifiers that differ from every one handed out before
/// (and from every one it inherited).
#[derive(Clone)]
pub struct Fresh<'a> {
    inherited: Option<&'a HashSet<String>>,
    taken: HashSet<String>,
}

impl Fresh<'_> {
    /// `base`, or `base` with trailing underscores if that is taken.
    pub fn name(&mut self, base: &str) -> Ident {
        // A base may hold a hierarchical name (a slot `load.fxz` of a
        // component, a leaf `C.v`).
        let mut name = sanitize(base);
        while self.inherited.is_some_and(|b| b.contains(&name)) || !self.taken.insert(name.clone())
        {
            name.push('_');
        }
        Ident::new(&name, Span::call_site())
    }

    /// Keeps `name` from being handed out (e.g. a function that a local
    /// would shadow).
    pub fn reserve(&mut self, name: &str) {
        self.taken.insert(name.to_owned());
    }
}

/// The value of an alias (`±` a variable, a constant or `±` a parameter),
/// reading parameters straight from `params`, which `observe` may not have
/// loaded into locals.
pub fn alias_value(value: &crate::symbolic::Expr, locals: &Locals) -> proc_macro2::TokenStream {
    use crate::symbolic::Expr;
    match value {
        Expr::Var(v) => {
            let local = &locals.vars[*v];
            quote::quote!(#local)
        }
        Expr::Param(i) => {
            let i = proc_macro2::Literal::usize_unsuffixed(*i);
            quote::quote!(params[#i])
        }
        Expr::Const(c) => {
            let c = super::expr::number(*c);
            quote::quote!(<T>::from(#c))
        }
        Expr::Neg(e) => {
            let e = alias_value(e, locals);
            quote::quote!(-#e)
        }
        other => unreachable!("alias elimination yields no value like {other:?}"),
    }
}

/// A hierarchical name as a Rust identifier.
fn sanitize(name: &str) -> String {
    // `der(C.v)`, a dummy derivative of index reduction, becomes `der_C_v`,
    // and `$mode[C.v < 0]`, a variable of the events pass, `mode_C_v_0`:
    // every run of other characters is one `_`, none at either end (a raw
    // identifier keeps its `r#`).
    if name.starts_with("r#") {
        return name.to_owned();
    }
    let mut out = String::with_capacity(name.len());
    for part in name
        .split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .filter(|p| !p.is_empty())
    {
        if !out.is_empty() {
            out.push('_');
        }
        out.push_str(part);
    }
    if out.starts_with(|c: char| c.is_ascii_digit()) || out.is_empty() {
        out.insert(0, '_');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    #[test]
    fn locals_are_unique_and_avoid_argument_names() {
        let block: ModelBlock =
            syn::parse_str("model M { param states = 1; var x, der_x, time_; equations { der(x) = 1; der_x = 2; time_ = 3; } }").unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        let l = Locals::new(&flat);
        assert_eq!(l.params[0], "states_");
        assert_eq!(l.vars[0], "x");
        assert_eq!(l.vars[1], "der_x");
        assert_eq!(l.ders[0], "der_x_");
        let mut fresh = l.fresh();
        fresh.reserve("sin_x");
        assert_eq!(fresh.name("der_x"), "der_x__");
        assert_eq!(fresh.name("sin_x"), "sin_x_");
        assert_eq!(fresh.name("sin_x"), "sin_x__");
        assert_eq!(l.fresh().name("cos_x"), "cos_x");
    }
}
