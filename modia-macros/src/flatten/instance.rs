//! Instantiation: the tree of components of a model, walked once, gives
//! every parameter, variable, equation and connector a hierarchical name
//! (`R.R`, `C.p.v`) and applies the modifications (an outer one overrides
//! an inner one, a derived model's overrides its base's).

use super::extends::merge;
use super::library::Library;
use crate::diag::Errors;
use crate::dimensions::Unit;
use crate::syntax::{Component, Connect, DefKind, Equation, Modification, VarKind, WhenClause};
use proc_macro2::{Span, TokenStream};
use std::collections::HashMap;
use std::rc::Rc;
use syn::{Expr, Ident};

/// The instance whose names an expression uses.
#[derive(Debug)]
pub struct Site {
    /// Prefix of the instance's names: `""` for the model itself, `"R."`
    /// for its component `R`.
    pub prefix: String,
    /// The instance's model, for messages.
    pub model: String,
}

/// An expression as written, and the instance it is resolved in.
pub struct Value<'a> {
    /// The expression.
    pub expr: &'a Expr,
    /// Where its names are looked up.
    pub site: Rc<Site>,
}

/// A parameter of the instance tree.
pub struct ParamInst<'a> {
    /// Hierarchical name.
    pub name: String,
    /// Where to point diagnostics.
    pub span: Span,
    /// The default, or the modification that overrides it.
    pub value: Value<'a>,
    /// Its declared unit.
    pub unit: Option<&'a Unit>,
    /// The instance that declares it.
    pub owner: Rc<Site>,
}

/// A variable of the instance tree.
pub struct VarInst<'a> {
    /// Hierarchical name.
    pub name: String,
    /// Where to point diagnostics.
    pub span: Span,
    /// Its declared name, for diagnostics of its attributes.
    pub ident: &'a Ident,
    /// `init`, as declared or modified.
    pub init: Option<Value<'a>>,
    /// `start`, as declared or modified.
    pub start: Option<Value<'a>>,
    /// Declared `discrete var`.
    pub discrete: bool,
    /// Its declared unit.
    pub unit: Option<&'a Unit>,
    /// The instance that declares it.
    pub owner: Rc<Site>,
}

/// An equation of the instance tree.
pub struct EqInst<'a> {
    /// The equation as written.
    pub eq: &'a Equation,
    /// Attributes attached by `tag` items of derived definitions.
    pub tags: Vec<&'a syn::Attribute>,
    /// The instance it belongs to.
    pub site: Rc<Site>,
    /// What diagnostics underline: the equation itself, or the declaration
    /// of the top-level component it comes from.
    pub tokens: &'a TokenStream,
}

/// A `when` clause of the instance tree.
pub struct WhenInst<'a> {
    /// The clause as written.
    pub when: &'a WhenClause,
    /// The instance it belongs to.
    pub site: Rc<Site>,
    /// The declaration of the top-level component it comes from, which
    /// diagnostics underline instead of the clause (as for equations).
    pub anchor: Option<&'a TokenStream>,
}

/// A port: an instance of a connector.
pub struct ConnectorInst<'a> {
    /// Hierarchical name (`R.p`).
    pub name: String,
    /// Prefix of the instance that declares the port (`"R."`).
    pub owner: String,
    /// The connector's name, for messages.
    pub type_name: String,
    /// Its variables: local name, kind and index among the variables.
    pub vars: Vec<(String, VarKind, usize)>,
    /// The top-level declaration it belongs to, for diagnostics.
    pub tokens: &'a TokenStream,
}

/// Everything the instance tree of a model declares.
#[derive(Default)]
pub struct Instances<'a> {
    /// Parameters in tree order (a model's own before its components').
    pub params: Vec<ParamInst<'a>>,
    /// Variables in tree order.
    pub vars: Vec<VarInst<'a>>,
    /// Equations in tree order.
    pub equations: Vec<EqInst<'a>>,
    /// `when` clauses in tree order.
    pub whens: Vec<WhenInst<'a>>,
    /// Ports in tree order.
    pub connectors: Vec<ConnectorInst<'a>>,
    /// `connect` statements with the instance they are written in.
    pub connects: Vec<(Rc<Site>, &'a Connect, &'a TokenStream)>,
    /// Every instance below the model itself (components, their ports and
    /// sub-components), for messages about their members.
    pub components: Vec<Rc<Site>>,
}

/// A modification on its way down the tree: `path[depth..]` is what it
/// targets relative to the instance at hand.
#[derive(Clone)]
struct Pending<'a> {
    m: &'a Modification,
    depth: usize,
    site: Rc<Site>,
}

impl<'a> Pending<'a> {
    fn rest(&self) -> &'a [Ident] {
        &self.m.target[self.depth..]
    }

    fn key(&self) -> String {
        self.rest()
            .iter()
            .map(Ident::to_string)
            .collect::<Vec<_>>()
            .join(".")
    }

    fn value(&self) -> Value<'a> {
        Value {
            expr: &self.m.value,
            site: self.site.clone(),
        }
    }
}

/// The declarations of entry `k` of `lib` and of all its components.
pub fn instantiate<'a>(lib: &Library<'a>, k: usize, errors: &mut Errors) -> Instances<'a> {
    let mut out = Instances::default();
    Walker {
        lib,
        out: &mut out,
        errors,
    }
    .instance(k, String::new(), Vec::new(), None);
    out
}

struct Walker<'l, 'a, 'o> {
    lib: &'l Library<'a>,
    out: &'o mut Instances<'a>,
    errors: &'o mut Errors,
}

impl<'a> Walker<'_, 'a, '_> {
    /// Instantiates entry `k` under `prefix` with the modifications that
    /// reach it from outside (`incoming`, lowest priority first).
    fn instance(
        &mut self,
        k: usize,
        prefix: String,
        incoming: Vec<Pending<'a>>,
        anchor: Option<&'a Component>,
    ) {
        let merged = merge(self.lib, k, self.errors);
        let site = Rc::new(Site {
            prefix: prefix.clone(),
            model: merged.name.to_string(),
        });
        if !prefix.is_empty() {
            self.out.components.push(site.clone());
        }
        let mut pending: Vec<Pending<'a>> = merged
            .mods
            .iter()
            .map(|m| Pending {
                m,
                depth: 0,
                site: site.clone(),
            })
            .collect();
        pending.extend(incoming);
        let mut used = vec![false; pending.len()];
        // The highest-priority modification of each target.
        let mut latest: HashMap<String, usize> = HashMap::new();
        for (i, p) in pending.iter().enumerate() {
            latest.insert(p.key(), i);
        }
        let take_exact = |key: &str, used: &mut Vec<bool>| -> Option<Value<'a>> {
            let i = *latest.get(key)?;
            for (j, p) in pending.iter().enumerate() {
                if p.key() == key {
                    used[j] = true;
                }
            }
            Some(pending[i].value())
        };
        // An element `k__2` (or `x__2.init`) takes its own modification, or
        // its element of one of the whole array (`k = [..]`, `x(init = [..])`).
        let take = |key: &str, used: &mut Vec<bool>| -> Option<Value<'a>> {
            if let Some(value) = take_exact(key, used) {
                return Some(value);
            }
            let (name, attr) = key.split_once('.').map_or((key, ""), |(n, a)| (n, a));
            let (array, indices) = crate::syntax::arrays::element(name)?;
            let whole = if attr.is_empty() {
                array.to_owned()
            } else {
                format!("{array}.{attr}")
            };
            let value = take_exact(&whole, used)?;
            Some(Value {
                expr: element_of(value.expr, &indices),
                site: value.site,
            })
        };
        let span_of = |ident: &Ident| anchor.map_or(ident.span(), |c| c.name.span());

        for p in &merged.params {
            let value = take(&p.name.to_string(), &mut used).unwrap_or(Value {
                expr: &p.default,
                site: site.clone(),
            });
            self.out.params.push(ParamInst {
                name: format!("{prefix}{}", p.name),
                span: span_of(&p.name),
                value,
                unit: p.unit.as_ref(),
                owner: site.clone(),
            });
        }
        let first_var = self.out.vars.len();
        for v in &merged.vars {
            let declared = |key: &str| {
                v.attrs.iter().rev().find(|a| a.key == key).map(|a| Value {
                    expr: &a.value,
                    site: site.clone(),
                })
            };
            let init = take(&format!("{}.init", v.name), &mut used).or_else(|| declared("init"));
            let start = take(&format!("{}.start", v.name), &mut used).or_else(|| declared("start"));
            self.out.vars.push(VarInst {
                name: format!("{prefix}{}", v.name),
                span: span_of(&v.name),
                ident: &v.name,
                init,
                start,
                discrete: v.discrete,
                unit: v.unit.as_ref(),
                owner: site.clone(),
            });
        }
        let tokens_of = |own: &'a TokenStream| anchor.map_or(own, |c| &c.tokens);
        for m in &merged.equations {
            self.out.equations.push(EqInst {
                eq: m.eq,
                tags: m.tags.clone(),
                site: site.clone(),
                tokens: tokens_of(&m.eq.tokens),
            });
        }
        for &when in &merged.whens {
            self.out.whens.push(WhenInst {
                when,
                site: site.clone(),
                anchor: anchor.map(|c| &c.tokens),
            });
        }
        for c in &merged.connects {
            self.out
                .connects
                .push((site.clone(), c, tokens_of(&c.tokens)));
        }
        for merged_component in &merged.components {
            let c = merged_component.decl;
            let mut down: Vec<Pending<'a>> = merged_component
                .mods()
                .map(|m| Pending {
                    m,
                    depth: 0,
                    site: site.clone(),
                })
                .collect();
            for (i, p) in pending.iter().enumerate() {
                if p.rest().len() > 1 && p.rest()[0] == c.name {
                    used[i] = true;
                    down.push(Pending {
                        depth: p.depth + 1,
                        ..p.clone()
                    });
                }
            }
            let Some(ty) = merged_component.model(self.lib) else {
                continue;
            };
            // Constants were given by specialising the type.
            let consts = &self.lib.entries[ty].def.consts;
            down.retain(|p| {
                let rest = p.rest();
                !(rest.len() == 1 && consts.iter().any(|k| rest[0] == k.name))
            });
            let child_prefix = format!("{prefix}{}.", c.name);
            let vars_before = self.out.vars.len();
            self.instance(ty, child_prefix, down, anchor.or(Some(c)));
            let def = self.lib.entries[ty].def;
            if def.kind == DefKind::Connector {
                let vars = def
                    .vars
                    .iter()
                    .zip(vars_before..)
                    .map(|(v, i)| (v.name.to_string(), v.kind, i))
                    .collect();
                self.out.connectors.push(ConnectorInst {
                    name: format!("{prefix}{}", c.name),
                    owner: prefix.clone(),
                    type_name: def.name.to_string(),
                    vars,
                    tokens: anchor.map_or(&c.tokens, |a| &a.tokens),
                });
            }
        }
        for (p, _) in pending.iter().zip(&used).filter(|(_, u)| !**u) {
            self.errors.push(unknown_target(
                p,
                &merged_names(&merged.params, &self.out.vars[first_var..]),
                &site.model,
            ));
        }
    }
}

/// Element `indices` of an array literal, or `value` itself for a value
/// that every element takes.
fn element_of<'a>(value: &'a Expr, indices: &[usize]) -> &'a Expr {
    match (value, indices.split_first()) {
        (Expr::Array(a), Some((&i, rest))) if (1..=a.elems.len()).contains(&i) => {
            element_of(&a.elems[i - 1], rest)
        }
        _ => value,
    }
}

/// The local names of the parameters and variables, to tell what a wrong
/// modification targets.
fn merged_names(
    params: &[&crate::syntax::ParamDecl],
    vars: &[VarInst],
) -> (Vec<String>, Vec<String>) {
    (
        params.iter().map(|p| p.name.to_string()).collect(),
        vars.iter().map(|v| v.ident.to_string()).collect(),
    )
}

/// The error for a modification that matches nothing.
fn unknown_target(
    p: &Pending,
    (params, vars): &(Vec<String>, Vec<String>),
    model: &str,
) -> syn::Error {
    let rest = p.rest();
    let head = &rest[0];
    let name = head.to_string();
    let shown = p.key();
    if vars.contains(&name) {
        return match rest.get(1) {
            None => syn::Error::new(
                head.span(),
                format!(
                    "`{name}` is a variable of `{model}`, not a parameter; give it an initial value or a guess with `{name}(init = ..)` or `{name}(start = ..)`"
                ),
            ),
            Some(attr) => syn::Error::new(
                attr.span(),
                format!(
                    "`{attr}` is not an attribute of a variable (in `{shown}`): variables take `init` and `start`"
                ),
            ),
        };
    }
    if params.contains(&name) {
        return syn::Error::new(
            rest[1].span(),
            format!("`{name}` is a parameter of `{model}`; set it with `{name} = value`"),
        );
    }
    let context = if rest.len() > 1 {
        format!(" (in the modification of `{shown}`)")
    } else {
        String::new()
    };
    syn::Error::new(
        head.span(),
        format!("`{model}` has no parameter, variable or component `{name}`{context}"),
    )
}
