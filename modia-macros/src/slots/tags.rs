//! Reading `#[replace_with_ann(slot)]` and
//! `#[replace_with_ann(slot, inputs = [a, b, c])]` off the equations.

use crate::diag::Errors;
use crate::flatten::FlatModel;
use crate::structure::Unit;
use proc_macro2::Span;
use syn::parse::ParseStream;
use syn::{Ident, Token};

/// The equations tagged with one slot name, in source order.
#[derive(Debug)]
pub struct SlotTag {
    /// The slot's name, e.g. `fxz`.
    pub name: String,
    /// Where the name was first written.
    pub span: Span,
    /// Indices of the tagged equations.
    pub equations: Vec<usize>,
    /// The inputs fixed by `inputs = [..]`, in the given order, with spans.
    pub inputs: Option<Vec<(String, Span)>>,
}

/// The slots of `model`, in order of their first tagged equation.
pub fn collect_tags(model: &FlatModel) -> syn::Result<Vec<SlotTag>> {
    let mut errors = Errors::default();
    let mut tags: Vec<SlotTag> = Vec::new();
    for (e, eq) in model.equations.iter().enumerate() {
        for attr in eq
            .attrs
            .iter()
            .filter(|a| a.path().is_ident("replace_with_ann"))
        {
            let (ident, inputs) = match attr.parse_args_with(parse_tag) {
                Ok(parsed) => parsed,
                Err(err) => {
                    errors.push(err);
                    continue;
                }
            };
            // Names written in a component are that component's.
            let name = format!("{}{ident}", eq.scope);
            let inputs = inputs.map(|given| {
                given
                    .into_iter()
                    .map(|(input, span)| (format!("{}{input}", eq.scope), span))
                    .collect::<Vec<_>>()
            });
            match tags.iter_mut().find(|t| name == t.name) {
                Some(tag) => {
                    tag.equations.push(e);
                    match (&tag.inputs, inputs) {
                        (_, None) => {}
                        (None, Some(given)) => tag.inputs = Some(given),
                        (Some(first), Some(given)) => {
                            let names = |l: &[(String, Span)]| {
                                l.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>()
                            };
                            if names(first) != names(&given) {
                                errors.at(ident.span(), format!("slot `{name}` is given two different `inputs` lists; give it once"));
                            }
                        }
                    }
                }
                None => tags.push(SlotTag {
                    name,
                    span: ident.span(),
                    equations: vec![e],
                    inputs,
                }),
            }
        }
    }
    errors.finish(tags)
}

/// The slots as units for causalization: each slot's equations, and the
/// variables among its given inputs (names that are not variables are
/// left to the slot analysis to report).
pub fn units(model: &FlatModel, tags: &[SlotTag]) -> Vec<Unit> {
    tags.iter()
        .map(|tag| Unit {
            equations: tag.equations.clone(),
            reads: tag
                .inputs
                .iter()
                .flatten()
                .filter_map(|(name, _)| model.vars.iter().position(|v| &v.name == name))
                .collect(),
        })
        .collect()
}

type Parsed = (Ident, Option<Vec<(String, Span)>>);

/// `slot` or `slot, inputs = [a, b.c, ...]`.
fn parse_tag(input: ParseStream) -> syn::Result<Parsed> {
    let name: Ident = input.parse()?;
    if input.is_empty() {
        return Ok((name, None));
    }
    input.parse::<Token![,]>()?;
    let key: Ident = input.parse()?;
    if key != "inputs" {
        return Err(syn::Error::new(
            key.span(),
            format!("unknown slot option `{key}`; expected `inputs = [..]`"),
        ));
    }
    input.parse::<Token![=]>()?;
    let list: syn::ExprArray = input.parse()?;
    let inputs = list
        .elems
        .iter()
        .map(|e| {
            dotted(e)
                .map(|n| {
                    (
                        crate::syntax::arrays::demangle(&n),
                        syn::spanned::Spanned::span(e),
                    )
                })
                .ok_or_else(|| syn::Error::new_spanned(e, "expected a variable or parameter name"))
        })
        .collect::<syn::Result<_>>()?;
    Ok((name, Some(inputs)))
}

fn dotted(e: &syn::Expr) -> Option<String> {
    match e {
        syn::Expr::Path(p) => p.path.get_ident().map(|i| i.to_string()),
        syn::Expr::Field(f) => match &f.member {
            syn::Member::Named(m) => Some(format!("{}.{m}", dotted(&f.base)?)),
            syn::Member::Unnamed(_) => None,
        },
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    fn tags(src: &str) -> syn::Result<Vec<SlotTag>> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        collect_tags(&crate::flatten::flatten(&block.models[0]).unwrap())
    }

    #[test]
    fn groups_tagged_equations_by_slot() {
        let t = tags(
            "model M { param k = 1; var x, a, b; equations {
                der(x) = a + b;
                #[replace_with_ann(f, inputs = [x, k])] a = k * x;
                #[replace_with_ann(g)] b = sin(x);
                #[replace_with_ann(f)] 0 = 0 * a;
            } }",
        )
        .unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(
            (t[0].name.as_str(), t[0].equations.clone()),
            ("f", vec![1, 3])
        );
        let inputs: Vec<String> = t[0]
            .inputs
            .as_ref()
            .unwrap()
            .iter()
            .map(|(n, _)| n.clone())
            .collect();
        assert_eq!(inputs, ["x", "k"]);
        assert!(t[1].inputs.is_none());
    }

    #[test]
    fn rejects_unknown_options_and_conflicting_inputs() {
        let err = tags(
            "model M { var x; equations { #[replace_with_ann(f, input = [x])] der(x) = 1; } }",
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("unknown slot option `input`"),
            "{err}"
        );
        let err = tags(
            "model M { var x, a; equations { #[replace_with_ann(f, inputs = [x])] der(x) = a; #[replace_with_ann(f, inputs = [a])] a = 1; } }",
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("two different `inputs` lists"),
            "{err}"
        );
    }
}
