//! Checks of a definition as written that parsing lets through: every
//! equation name, variable attribute, modification and tagged name is
//! given once and in its one form, so that none is silently dropped or
//! overridden by a later one.

use super::ast::{Equation, ModelDef, Modification, Tag};
use crate::diag::Errors;
use quote::ToTokens;
use syn::Ident;

/// Records an error for each attribute, modification or name of `def`
/// that is malformed or given twice.
pub fn check(def: &ModelDef, errors: &mut Errors) {
    for eq in &def.equations {
        check_equation_attributes(eq, errors);
    }
    for var in &def.vars {
        let mut seen: Vec<&Ident> = Vec::new();
        for attr in &var.attrs {
            if seen.contains(&&attr.key) {
                errors.at(
                    attr.key.span(),
                    format!(
                        "`{}` is given twice for `{}`; give each attribute of a variable one value",
                        attr.key, var.name
                    ),
                );
            }
            seen.push(&attr.key);
        }
    }
    for component in &def.components {
        let what = format!("`{}: {}(..)`", component.name, path_text(&component.ty));
        check_modifications(&component.mods, &what, errors);
    }
    for ext in &def.extends {
        let what = format!("`extends {}(..)`", path_text(&ext.base));
        check_modifications(&ext.mods, &what, errors);
    }
    check_tags(&def.tags, errors);
}

fn path_text(path: &syn::Path) -> String {
    path.to_token_stream().to_string().replace(' ', "")
}

/// `#[name(a)]` and `#[replaces(a)]`: one identifier each, once per equation.
fn check_equation_attributes(eq: &Equation, errors: &mut Errors) {
    for (key, what) in [
        ("name", "names the equation"),
        ("replaces", "names the inherited equation it replaces"),
    ] {
        let attrs: Vec<&syn::Attribute> =
            eq.attrs.iter().filter(|a| a.path().is_ident(key)).collect();
        for attr in &attrs {
            let single =
                matches!(attr.meta, syn::Meta::List(_)) && attr.parse_args::<Ident>().is_ok();
            if !single {
                errors.spanned(
                    attr,
                    format!("`#[{key}(..)]` {what} with one identifier, as in `#[{key}(drag)]`"),
                );
            }
        }
        if let Some(second) = attrs.get(1) {
            errors.spanned(
                second,
                format!("an equation takes one `#[{key}(..)]`; this is its second"),
            );
        }
    }
}

/// Each leaf of one modification list targets a different element.
fn check_modifications(mods: &[Modification], what: &str, errors: &mut Errors) {
    for (i, m) in mods.iter().enumerate() {
        if mods[..i].iter().any(|earlier| earlier.target == m.target) {
            let shown: Vec<String> = m.target.iter().map(Ident::to_string).collect();
            let last = m.target.last().expect("a modification has a target");
            errors.at(
                last.span(),
                format!(
                    "`{}` is modified twice in {what}; give it one value",
                    shown.join(".")
                ),
            );
        }
    }
}

/// A name is tagged once by one model.
fn check_tags(tags: &[Tag], errors: &mut Errors) {
    let mut seen: Vec<&Ident> = Vec::new();
    for name in tags.iter().flat_map(|t| &t.names) {
        if seen.contains(&name) {
            errors.at(
                name.span(),
                format!("`{name}` is tagged twice by this model; name each equation once"),
            );
        }
        seen.push(name);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    fn messages(src: &str) -> Vec<String> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let mut errors = Errors::default();
        for def in &block.models {
            check(def, &mut errors);
        }
        match errors.finish(()) {
            Ok(()) => Vec::new(),
            Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
        }
    }

    #[test]
    fn equation_names_take_one_identifier_once() {
        let msgs = messages(
            "model M { var a, b, c, d; equations {
                #[name(a, b)] a = 1; #[name = \"b\"] b = 2; #[name()] c = 3;
                #[name(d)] #[name(e)] #[replaces(f)] #[replaces(g)] d = 4; } }",
        );
        assert_eq!(
            msgs,
            [
                "`#[name(..)]` names the equation with one identifier, as in `#[name(drag)]`",
                "`#[name(..)]` names the equation with one identifier, as in `#[name(drag)]`",
                "`#[name(..)]` names the equation with one identifier, as in `#[name(drag)]`",
                "an equation takes one `#[name(..)]`; this is its second",
                "an equation takes one `#[replaces(..)]`; this is its second",
            ]
        );
        assert!(
            messages("model M { var a; equations { #[name(a)] #[replaces(b)] a = 1; } }")
                .is_empty()
        );
    }

    #[test]
    fn attributes_and_modifications_are_given_once() {
        let msgs = messages(
            "model M { var x(init = 1, start = 0, init = 2); c: C(k = 1, v(init = 1), k = 2, v.init = 3, v(start = 1)); extends B(k = 1, k = 2); }",
        );
        assert_eq!(
            msgs,
            [
                "`init` is given twice for `x`; give each attribute of a variable one value",
                "`k` is modified twice in `c: C(..)`; give it one value",
                "`v.init` is modified twice in `c: C(..)`; give it one value",
                "`k` is modified twice in `extends B(..)`; give it one value",
            ]
        );
    }

    #[test]
    fn a_name_is_tagged_once() {
        let msgs = messages(
            "model M { extends B; #[replace_with_ann(s)] tag d, e, d; #[replace_with_ann(s)] tag e; }",
        );
        assert_eq!(
            msgs,
            [
                "`d` is tagged twice by this model; name each equation once",
                "`e` is tagged twice by this model; name each equation once",
            ]
        );
    }
}
