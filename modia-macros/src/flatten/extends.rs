//! Inheritance: a model's own declarations merged with those of its bases
//! (TinyModia's `|`), with named equations replaced, removed or tagged.

use super::library::Library;
use crate::diag::Errors;
use crate::syntax::{
    Component, Connect, DefKind, Equation, Modification, ParamDecl, Tag, VarDecl, WhenClause,
};
use syn::{Attribute, Ident};

/// A definition with everything it inherits, in one namespace.
pub struct Merged<'a> {
    /// The definition's name, for messages.
    pub name: &'a Ident,
    /// Model, partial model or connector.
    pub kind: DefKind,
    /// Parameters: the bases' first, in `extends` order, then the own.
    pub params: Vec<&'a ParamDecl>,
    /// Variables, in the same order.
    pub vars: Vec<&'a VarDecl>,
    /// Components, each as declared or as a derived definition replaced it.
    pub components: Vec<MergedComponent<'a>>,
    /// `connect` statements.
    pub connects: Vec<&'a Connect>,
    /// Equations, an inherited equation replaced in place.
    pub equations: Vec<MergedEquation<'a>>,
    /// `when` clauses: the bases' first, then the own.
    pub whens: Vec<&'a WhenClause>,
    /// Modifications of `extends` clauses, lowest priority first (a more
    /// derived model's modification overrides its base's).
    pub mods: Vec<&'a Modification>,
}

/// A component of a merged definition.
#[derive(Clone, Copy)]
pub struct MergedComponent<'a> {
    /// The entry whose scope resolves the declaration's model.
    pub from: usize,
    /// The declaration as written.
    pub decl: &'a Component,
    /// The `replace name: Model(..)` of a derived definition that declares
    /// it again, with the entry whose scope resolves that model.
    pub replaced: Option<(usize, &'a Component)>,
}

impl<'a> MergedComponent<'a> {
    /// The component's name.
    pub fn name(&self) -> &'a Ident {
        &self.decl.name
    }

    /// The entry of its model: the replacing one if it was replaced.
    pub fn model(&self, lib: &Library) -> Option<usize> {
        match self.replaced {
            Some((from, r)) => lib.component_type(from, r),
            None => lib.component_type(self.from, self.decl),
        }
    }

    /// Its modifications, lowest priority first: the declaration's, then
    /// those of the replacing declaration.
    pub fn mods(&self) -> impl Iterator<Item = &'a Modification> {
        let decl: &'a Component = self.decl;
        let replaced = self.replaced.map(|(_, r)| r);
        decl.mods
            .iter()
            .chain(replaced.into_iter().flat_map(|r| r.mods.iter()))
    }
}

/// An equation of a merged definition.
#[derive(Clone)]
pub struct MergedEquation<'a> {
    /// The equation as written.
    pub eq: &'a Equation,
    /// Attributes that `tag` items of this or a derived definition attach
    /// to it (after the equation's own ones).
    pub tags: Vec<&'a Attribute>,
}

impl<'a> From<&'a Equation> for MergedEquation<'a> {
    fn from(eq: &'a Equation) -> Self {
        MergedEquation {
            eq,
            tags: Vec::new(),
        }
    }
}

/// The name under which an equation can be replaced or removed: its own
/// `#[name(..)]`, or the name of the inherited equation it replaces.
pub fn equation_name(eq: &Equation) -> Option<Ident> {
    eq.name().or_else(|| eq.replaces())
}

/// Merges entry `k` of `lib` with its bases (the library has no cycles).
pub fn merge<'a>(lib: &Library<'a>, k: usize, errors: &mut Errors) -> Merged<'a> {
    let def = lib.entries[k].def;
    let mut merged = Merged {
        name: &def.name,
        kind: def.kind,
        params: Vec::new(),
        vars: Vec::new(),
        components: Vec::new(),
        connects: Vec::new(),
        equations: Vec::new(),
        whens: Vec::new(),
        mods: Vec::new(),
    };
    for (index, ext) in def.extends.iter().enumerate() {
        let Some(base) = lib.base_type(k, index, &ext.base) else {
            continue;
        };
        let inherited = merge(lib, base, errors);
        if inherited.kind == DefKind::Connector {
            errors.spanned(
                &ext.base,
                format!(
                    "`{}` is a connector; a model extends models, and uses connectors as ports (`p: {}`)",
                    inherited.name, inherited.name
                ),
            );
            continue;
        }
        merged.params.extend(inherited.params);
        merged.vars.extend(inherited.vars);
        let first = merged.components.len();
        merged.components.extend(inherited.components);
        for r in &ext.replaces {
            replace_component(
                lib,
                k,
                &mut merged.components[first..],
                r,
                inherited.name,
                errors,
            );
        }
        merged.connects.extend(inherited.connects);
        merged.equations.extend(inherited.equations);
        merged.whens.extend(inherited.whens);
        merged.mods.extend(inherited.mods);
        // Constants were given by specialising the base.
        let consts = &lib.entries[base].def.consts;
        merged.mods.extend(
            ext.mods
                .iter()
                .filter(|m| !(m.target.len() == 1 && consts.iter().any(|c| m.target[0] == c.name))),
        );
    }
    remove_equations(&mut merged.equations, &def.removes, &def.name, errors);
    for tag in &def.tags {
        tag_equations(&mut merged.equations, tag, &def.name, errors);
    }
    for eq in &def.equations {
        match eq.replaces() {
            Some(target) => {
                if def.tags.iter().any(|t| t.names.contains(&target)) {
                    errors.at(
                        target.span(),
                        format!("model `{}` both tags and replaces `{target}`; put `#[replace_with_ann(..)]` on the replacing equation instead", def.name),
                    );
                }
                replace_equation(&mut merged.equations, eq, &target, &def.name, errors)
            }
            None => merged.equations.push(eq.into()),
        }
    }
    check_unique_names(&merged.equations, errors);
    merged.params.extend(&def.params);
    merged.vars.extend(&def.vars);
    merged
        .components
        .extend(def.components.iter().map(|decl| MergedComponent {
            from: k,
            decl,
            replaced: None,
        }));
    merged.connects.extend(&def.connects);
    merged.whens.extend(&def.whens);
    merged
}

/// Declares the inherited component `r.name` again with `r`'s model
/// (written in entry `k`), which must have each of the old model's ports
/// with the same connector, so that every `connect` of the base still fits.
fn replace_component<'a>(
    lib: &Library<'a>,
    k: usize,
    inherited: &mut [MergedComponent<'a>],
    r: &'a Component,
    base: &Ident,
    errors: &mut Errors,
) {
    let Some(c) = inherited.iter_mut().find(|c| *c.name() == r.name) else {
        let names: Vec<String> = inherited
            .iter()
            .map(|c| format!("`{}`", c.name()))
            .collect();
        errors.at(
            r.name.span(),
            format!(
                "`replace {}`: model `{base}` has no component `{}`; {}",
                r.name,
                r.name,
                if names.is_empty() {
                    "it has no components".to_owned()
                } else {
                    format!("its components are {}", names.join(", "))
                }
            ),
        );
        return;
    };
    let (Some(old), Some(new)) = (c.model(lib), lib.resolve(k, &r.ty)) else {
        return;
    };
    let old_ports = ports(lib, old);
    let new_ports = ports(lib, new);
    let old_name = &lib.entries[old].def.name;
    let new_name = &lib.entries[new].def.name;
    if lib.entries[new].def.kind != DefKind::Model {
        errors.spanned(
            &r.ty,
            format!("`replace {}`: `{new_name}` is not a model; a component is replaced by a model with the ports of `{old_name}`", r.name),
        );
        return;
    }
    for (port, connector) in &old_ports {
        let found = new_ports.iter().find(|(p, _)| p == port);
        if found.is_none_or(|(_, t)| t != connector) {
            let connector_name = &lib.entries[*connector].def.name;
            errors.spanned(
                &r.ty,
                format!(
                    "`replace {}: {new_name}`: `{old_name}` has the port `{port}: {connector_name}`, which `{new_name}` {}; a replacing model needs every port of the one it replaces",
                    r.name,
                    match found {
                        None => "lacks".to_owned(),
                        Some((_, t)) => format!("declares as `{port}: {}`", lib.entries[*t].def.name),
                    }
                ),
            );
        }
    }
    c.replaced = Some((k, r));
}

/// The ports of entry `k`'s model: each component whose model is a
/// connector, by name, with the connector's entry.
fn ports(lib: &Library, k: usize) -> Vec<(String, usize)> {
    merge(lib, k, &mut Errors::default())
        .components
        .iter()
        .filter_map(|c| {
            let t = c.model(lib)?;
            (lib.entries[t].def.kind == DefKind::Connector).then(|| (c.name().to_string(), t))
        })
        .collect()
}

fn position(equations: &[MergedEquation], name: &Ident) -> Option<usize> {
    equations
        .iter()
        .position(|m| equation_name(m.eq).is_some_and(|n| n == *name))
}

/// The names of `equations`, for "did you mean" lists.
fn named(equations: &[MergedEquation]) -> String {
    let names: Vec<String> = equations
        .iter()
        .filter_map(|m| equation_name(m.eq))
        .map(|n| format!("`{n}`"))
        .collect();
    if names.is_empty() {
        "it inherits no named equations; name one with `#[name(..)]`".to_owned()
    } else {
        format!("its inherited equations are named {}", names.join(", "))
    }
}

fn remove_equations(
    equations: &mut Vec<MergedEquation>,
    removes: &[Ident],
    model: &Ident,
    errors: &mut Errors,
) {
    for name in removes {
        match position(equations, name) {
            Some(i) => {
                equations.remove(i);
            }
            None => errors.at(
                name.span(),
                format!(
                    "`remove {name}`: model `{model}` inherits no equation named `{name}`; {}",
                    named(equations)
                ),
            ),
        }
    }
}

/// Attaches the attributes of `tag` to each inherited equation it names.
/// Only `#[replace_with_ann(..)]` may be attached this way.
fn tag_equations<'a>(
    equations: &mut [MergedEquation<'a>],
    tag: &'a Tag,
    model: &Ident,
    errors: &mut Errors,
) {
    if tag.attrs.is_empty() {
        errors.at(
            tag.keyword.span(),
            "`tag` needs the attribute to attach, e.g. `#[replace_with_ann(slot)] tag name;`",
        );
    }
    for attr in &tag.attrs {
        if !attr.path().is_ident("replace_with_ann") {
            errors.spanned(
                attr,
                "`tag` attaches `#[replace_with_ann(..)]` to inherited equations; to rename or replace an equation, restate it with `#[replaces(..)]`",
            );
        }
    }
    for name in &tag.names {
        match position(equations, name) {
            Some(i) => equations[i].tags.extend(&tag.attrs),
            None => errors.at(
                name.span(),
                format!(
                    "`tag {name}`: model `{model}` inherits no equation named `{name}`; {}",
                    named(equations)
                ),
            ),
        }
    }
}

fn replace_equation<'a>(
    equations: &mut [MergedEquation<'a>],
    eq: &'a Equation,
    target: &Ident,
    model: &Ident,
    errors: &mut Errors,
) {
    match position(equations, target) {
        Some(i) => equations[i] = eq.into(),
        None => errors.at(
            target.span(),
            format!(
                "`#[replaces({target})]`: model `{model}` inherits no equation named `{target}`; {}",
                named(equations)
            ),
        ),
    }
}

/// Two equations of one model may not share a name; the later one is blamed.
fn check_unique_names(equations: &[MergedEquation], errors: &mut Errors) {
    for (i, m) in equations.iter().enumerate() {
        let Some(name) = m.eq.name() else { continue };
        let clash = equations[..i]
            .iter()
            .any(|other| equation_name(other.eq).is_some_and(|n| n == name));
        if clash {
            errors.at(
                name.span(),
                format!("two equations are named `{name}`; to change an inherited equation, use `#[replaces({name})]`"),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;
    use quote::ToTokens;

    fn merged_texts(src: &str, model: usize) -> Result<Vec<String>, Vec<String>> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let (lib, _) = Library::build(&block, "s", &[]).unwrap();
        let mut errors = Errors::default();
        let m = merge(&lib, model, &mut errors);
        let texts = m
            .equations
            .iter()
            .map(|e| {
                let tags = e.tags.iter().map(|a| a.to_token_stream().to_string());
                let mut text: Vec<String> = tags.collect();
                text.push(e.eq.tokens.to_string());
                text.join(" ")
            })
            .collect();
        errors
            .finish(texts)
            .map_err(|e| e.into_iter().map(|e| e.to_string()).collect())
    }

    #[test]
    fn a_base_is_specialised_to_the_constants_that_extends_gives() {
        let src = "model Line { const N = 2; param k = 1.0; var x[N];
                       equations { for i in 1..=N { der(x[i]) = -k * x[i]; } } }
                   model Long { extends Line(N = 4, k = 2.0); }
                   model Short { extends Line; }";
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let specialised = Library::specialise(&block, "s").unwrap();
        let (lib, _) = Library::build(&block, "s", &specialised).unwrap();
        let mut errors = Errors::default();
        let long = merge(&lib, 1, &mut errors);
        let short = merge(&lib, 2, &mut errors);
        errors.take().unwrap();
        assert_eq!((long.vars.len(), long.equations.len()), (4, 4));
        assert_eq!((short.vars.len(), short.equations.len()), (2, 2));
        // `N = 4` went into the specialisation; `k = 2.0` stays a modification.
        let mods: Vec<String> = long.mods.iter().map(|m| m.target[0].to_string()).collect();
        assert_eq!(mods, ["k"]);
    }

    const BASE: &str = "model Base { param k = 1; var x, y; equations { #[name(drag)] y = k * x; #[name(lift)] x = 1; der(x) = y; } }";

    #[test]
    fn a_named_equation_is_replaced_in_place_over_several_levels() {
        let src = format!(
            "{BASE} model Mid {{ extends Base(k = 2); equations {{ #[replaces(drag)] y = 3 * x; }} }}
             model Top {{ extends Mid; equations {{ #[replaces(drag)] y = 4 * x; }} }}"
        );
        assert_eq!(
            merged_texts(&src, 2).unwrap(),
            ["y = 4 * x", "x = 1", "der (x) = y"]
        );
    }

    #[test]
    fn a_named_equation_is_removed() {
        let src = format!("{BASE} model D {{ extends Base; remove lift; equations {{ x = 2; }} }}");
        assert_eq!(
            merged_texts(&src, 1).unwrap(),
            ["y = k * x", "der (x) = y", "x = 2"]
        );
    }

    #[test]
    fn unknown_and_duplicate_names_are_errors() {
        let src = format!(
            "{BASE} model D {{ extends Base; remove lfit; equations {{ #[replaces(darg)] y = 0; #[name(drag)] x = 0; }} }}"
        );
        let msgs = merged_texts(&src, 1).unwrap_err();
        assert_eq!(msgs.len(), 3, "{msgs:?}");
        assert!(msgs[0].contains("`remove lfit`: model `D` inherits no equation named `lfit`; its inherited equations are named `drag`, `lift`"), "{msgs:?}");
        assert!(msgs[1].contains("`#[replaces(darg)]`"), "{msgs:?}");
        assert!(
            msgs[2].contains("two equations are named `drag`"),
            "{msgs:?}"
        );
    }

    #[test]
    fn tag_attaches_its_attribute_to_named_inherited_equations_over_levels() {
        let src = format!(
            "{BASE} model Mid {{ extends Base; #[replace_with_ann(s, inputs = [x])] tag drag; }}
             model Top {{ extends Mid; #[replace_with_ann(s)] tag lift; }}"
        );
        assert_eq!(
            merged_texts(&src, 2).unwrap(),
            [
                "# [replace_with_ann (s , inputs = [x])] y = k * x",
                "# [replace_with_ann (s)] x = 1",
                "der (x) = y"
            ]
        );
        // A replacement further down drops the tag with the equation it replaces.
        let src = format!(
            "{BASE} model Mid {{ extends Base; #[replace_with_ann(s)] tag drag; }}
             model Top {{ extends Mid; equations {{ #[replaces(drag)] y = 0; }} }}"
        );
        assert_eq!(merged_texts(&src, 2).unwrap()[0], "y = 0");
    }

    #[test]
    fn tag_errors_name_the_unknown_equation_and_the_wrong_attribute() {
        let src = format!(
            "{BASE} model D {{ extends Base; #[replace_with_ann(s)] tag darg; #[name(n)] tag lift; }}
             model E {{ extends Base; #[replace_with_ann(s)] tag drag; equations {{ #[replaces(drag)] y = 0; }} }}"
        );
        let msgs = merged_texts(&src, 1).unwrap_err();
        assert_eq!(msgs.len(), 2, "{msgs:?}");
        assert!(msgs[0].contains("`tag darg`: model `D` inherits no equation named `darg`; its inherited equations are named `drag`, `lift`"), "{msgs:?}");
        assert!(
            msgs[1].contains("`tag` attaches `#[replace_with_ann(..)]`"),
            "{msgs:?}"
        );
        let msgs = merged_texts(&src, 2).unwrap_err();
        assert!(
            msgs[0].contains("model `E` both tags and replaces `drag`"),
            "{msgs:?}"
        );
    }

    /// Two connectors, two components with a pin, two without, and a
    /// circuit of the first (entries 0 to 6).
    const CIRCUIT: &str = "connector Pin { potential v; flow i; }
        connector Other { potential s; }
        model R { p: Pin; param R = 1; var v; equations { v = p.v; p.i = v / R; } }
        model D { p: Pin; param R = 1, s = 2; var v; equations { v = p.v; p.i = s * v / R; } }
        model Bare { o: Other; equations { o.s = 0; } }
        model W { p: Other; equations { p.s = 0; } }
        model Circuit { r: R(R = 5); equations { r.p.v = 1; } }";

    /// The model of each component of entry `k` and its modifications.
    fn components(src: &str, k: usize) -> Result<Vec<(String, Vec<String>)>, Vec<String>> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let (lib, _) = Library::build(&block, "s", &[]).unwrap();
        let mut errors = Errors::default();
        let m = merge(&lib, k, &mut errors);
        let out = m
            .components
            .iter()
            .map(|c| {
                let model = lib.entries[c.model(&lib).unwrap()].def.name.to_string();
                let mods = c
                    .mods()
                    .map(|m| {
                        let target: Vec<String> = m.target.iter().map(|i| i.to_string()).collect();
                        format!("{} = {}", target.join("."), m.value.to_token_stream())
                    })
                    .collect();
                (model, mods)
            })
            .collect();
        errors
            .finish(out)
            .map_err(|e| e.into_iter().map(|e| e.to_string()).collect())
    }

    #[test]
    fn a_replaced_component_takes_the_new_model_and_keeps_the_modifications() {
        let src = format!(
            "{CIRCUIT} model Top {{ extends Circuit(replace r: D(s = 3)); }}
             model Again {{ extends Top(replace r: R); }}"
        );
        assert_eq!(
            components(&src, 7).unwrap(),
            [("D".to_owned(), vec!["R = 5".to_owned(), "s = 3".to_owned()])]
        );
        // Replaced again further down: the latest model, the declaration's
        // modifications.
        assert_eq!(
            components(&src, 8).unwrap(),
            [("R".to_owned(), vec!["R = 5".to_owned()])]
        );
    }

    #[test]
    fn a_replacement_needs_the_component_and_every_port_of_the_same_connector() {
        let src = format!(
            "{CIRCUIT} model A {{ extends Circuit(replace q: D); }}
             model B {{ extends Circuit(replace r: Bare); }}
             model C {{ extends Circuit(replace r: W); }}
             model E {{ extends Circuit(replace r: Pin); }}"
        );
        let msgs = components(&src, 7).unwrap_err();
        assert_eq!(
            msgs,
            ["`replace q`: model `Circuit` has no component `q`; its components are `r`"]
        );
        let msgs = components(&src, 8).unwrap_err();
        assert_eq!(
            msgs,
            [
                "`replace r: Bare`: `R` has the port `p: Pin`, which `Bare` lacks; a replacing model needs every port of the one it replaces"
            ]
        );
        let msgs = components(&src, 9).unwrap_err();
        assert_eq!(
            msgs,
            [
                "`replace r: W`: `R` has the port `p: Pin`, which `W` declares as `p: Other`; a replacing model needs every port of the one it replaces"
            ]
        );
        let msgs = components(&src, 10).unwrap_err();
        assert_eq!(
            msgs,
            [
                "`replace r`: `Pin` is not a model; a component is replaced by a model with the ports of `R`"
            ]
        );
    }
}
