//! `syn::Parse` implementations of the surface language.

use super::arrays::{self, RawDef};
use super::ast::{
    Assignment, Component, DefKind, DerivativeDecl, Equation, EquationItem, Extends, ForEquation,
    INITIAL, IfEquation, Import, KeyedDef, ModelBlock, ModelDef, Modification, ParamDecl,
    RawConnect, Tag, VarAttr, VarDecl, VarKind, WhenClause, WhenStatement,
};
use crate::dimensions::Unit;
use proc_macro2::TokenStream;
use syn::ext::IdentExt;
use syn::parse::{Parse, ParseStream, Parser};
use syn::punctuated::Punctuated;
use syn::{Attribute, Expr, Ident, Path, Token, Visibility, braced, bracketed, parenthesized};

mod kw {
    syn::custom_keyword!(model);
    syn::custom_keyword!(connector);
    syn::custom_keyword!(partial);
    syn::custom_keyword!(param);
    syn::custom_keyword!(var);
    syn::custom_keyword!(potential);
    syn::custom_keyword!(flow);
    syn::custom_keyword!(equations);
    syn::custom_keyword!(extends);
    syn::custom_keyword!(connect);
    syn::custom_keyword!(remove);
    syn::custom_keyword!(tag);
    syn::custom_keyword!(replace);
    syn::custom_keyword!(init);
    syn::custom_keyword!(unit);
    syn::custom_keyword!(start);
    syn::custom_keyword!(import);
    syn::custom_keyword!(def);
    syn::custom_keyword!(derivative);
    syn::custom_keyword!(discrete);
    syn::custom_keyword!(when);
    syn::custom_keyword!(initial);
}

impl Parse for ModelBlock {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let mut imports = Vec::new();
        while input.peek(Token![@]) {
            imports.push(input.parse()?);
        }
        let mut models = Vec::new();
        let mut derivatives = Vec::new();
        while !input.is_empty() {
            if input.peek(kw::derivative) {
                derivatives.push(input.parse()?);
            } else {
                models.push(input.parse()?);
            }
        }
        Ok(ModelBlock {
            imports,
            models,
            derivatives,
        })
    }
}

impl Parse for Import {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        input.parse::<Token![@]>()?;
        input.parse::<kw::import>()?;
        let path;
        bracketed!(path in input);
        let path: Path = path.parse()?;
        input.parse::<Token![=>]>()?;
        let root = input.parse()?;
        let body;
        braced!(body in input);
        let mut defs = Vec::new();
        while !body.is_empty() {
            defs.push(body.parse()?);
        }
        Ok(Import { path, root, defs })
    }
}

impl Parse for KeyedDef {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        input.parse::<kw::def>()?;
        let key = input.parse()?;
        let entries;
        bracketed!(entries in input);
        let scope =
            Punctuated::<(Path, Ident), Token![,]>::parse_terminated_with(&entries, |entry| {
                let path;
                parenthesized!(path in entry);
                let path = path.parse()?;
                entry.parse::<Token![=>]>()?;
                Ok((path, entry.parse()?))
            })?;
        Ok(KeyedDef {
            key,
            scope: scope.into_iter().collect(),
            def: input.parse()?,
        })
    }
}

impl Parse for ModelDef {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        parse_def(input, &[])
    }
}

/// The definition as written in `tokens` (a [`ModelDef::tokens`]), parsed
/// again with its constants overridden by `overrides`.
pub fn reparse(tokens: TokenStream, overrides: &[(String, i64)]) -> syn::Result<ModelDef> {
    (|input: ParseStream| parse_def(input, overrides)).parse2(tokens)
}

/// A definition with its constants overridden by `overrides` (name and
/// value, as a component's modifications give them), scalarised.
fn parse_def(input: ParseStream, overrides: &[(String, i64)]) -> syn::Result<ModelDef> {
    let begin = input.cursor();
    let attrs = input.call(Attribute::parse_outer)?;
    let vis: Visibility = input.parse()?;
    let lookahead = input.lookahead1();
    let kind = if lookahead.peek(kw::partial) {
        input.parse::<kw::partial>()?;
        input.parse::<kw::model>()?;
        DefKind::Partial
    } else if lookahead.peek(kw::model) {
        input.parse::<kw::model>()?;
        DefKind::Model
    } else if lookahead.peek(kw::connector) {
        input.parse::<kw::connector>()?;
        DefKind::Connector
    } else {
        return Err(lookahead.error());
    };
    let name: Ident = input.parse()?;
    let body;
    braced!(body in input);
    let mut def = ModelDef {
        attrs,
        vis,
        kind,
        name,
        extends: Vec::new(),
        consts: Vec::new(),
        params: Vec::new(),
        vars: Vec::new(),
        components: Vec::new(),
        connects: Vec::new(),
        equations: Vec::new(),
        whens: Vec::new(),
        removes: Vec::new(),
        tags: Vec::new(),
        tokens: TokenStream::new(),
    };
    let mut raw = RawDef::default();
    if kind == DefKind::Connector {
        parse_connector_body(&body, &mut def)?;
    } else {
        while !body.is_empty() {
            parse_model_item(&body, &mut def, &mut raw)?;
        }
    }
    def.tokens = tokens_between(begin, input);
    arrays::scalarise(&mut def, raw, overrides)?;
    Ok(def)
}

/// The tokens from `begin` up to where `input` now stands.
fn tokens_between(begin: syn::buffer::Cursor, input: ParseStream) -> TokenStream {
    let end = input.cursor();
    let mut cursor = begin;
    let mut tokens = TokenStream::new();
    while cursor != end {
        let Some((tt, next)) = cursor.token_tree() else {
            break;
        };
        tokens.extend([tt]);
        cursor = next;
    }
    tokens
}

/// `potential a, b; flow i;` declarations of a connector.
fn parse_connector_body(body: ParseStream, def: &mut ModelDef) -> syn::Result<()> {
    while !body.is_empty() {
        let lookahead = body.lookahead1();
        let kind = if lookahead.peek(kw::potential) {
            body.parse::<kw::potential>()?;
            VarKind::Potential
        } else if lookahead.peek(kw::flow) {
            body.parse::<kw::flow>()?;
            VarKind::Flow
        } else {
            return Err(lookahead.error());
        };
        for mut var in comma_list::<VarDecl>(body)? {
            var.kind = kind;
            def.vars.push(var);
        }
        body.parse::<Token![;]>()?;
    }
    Ok(())
}

/// One item of a model body; constants and the items of `equations { }`
/// go to `raw`, for [`arrays::scalarise`].
fn parse_model_item(body: ParseStream, def: &mut ModelDef, raw: &mut RawDef) -> syn::Result<()> {
    if body.peek(Ident) && body.peek2(Token![:]) && !body.peek2(Token![::]) {
        def.components.push(body.parse()?);
        return Ok(());
    }
    if body.peek(Token![#]) {
        def.tags.push(body.parse()?);
        return Ok(());
    }
    let lookahead = body.lookahead1();
    if lookahead.peek(Token![const]) {
        body.parse::<Token![const]>()?;
        raw.consts.extend(
            comma_list::<ConstItem>(body)?
                .into_iter()
                .map(|c| (c.name, c.value)),
        );
        body.parse::<Token![;]>()?;
    } else if lookahead.peek(kw::param) {
        body.parse::<kw::param>()?;
        def.params.extend(comma_list::<ParamDecl>(body)?);
        body.parse::<Token![;]>()?;
    } else if lookahead.peek(kw::var) {
        body.parse::<kw::var>()?;
        def.vars.extend(comma_list::<VarDecl>(body)?);
        body.parse::<Token![;]>()?;
    } else if lookahead.peek(kw::discrete) {
        body.parse::<kw::discrete>()?;
        body.parse::<kw::var>().map_err(|e| {
            syn::Error::new(
                e.span(),
                "expected `var` after `discrete`: `discrete var n(init = 0);`",
            )
        })?;
        def.vars
            .extend(comma_list::<VarDecl>(body)?.into_iter().map(|v| VarDecl {
                discrete: true,
                ..v
            }));
        body.parse::<Token![;]>()?;
    } else if lookahead.peek(kw::extends) {
        body.parse::<kw::extends>()?;
        let base = body.call(Path::parse_mod_style)?;
        let (mods, replaces) = parse_extends_arguments(body)?;
        body.parse::<Token![;]>()?;
        def.extends.push(Extends {
            base,
            mods,
            replaces,
        });
    } else if lookahead.peek(kw::connect) {
        raw.items.push(EquationItem::Connect(body.parse()?));
    } else if lookahead.peek(kw::remove) {
        body.parse::<kw::remove>()?;
        def.removes.extend(comma_list::<Ident>(body)?);
        body.parse::<Token![;]>()?;
    } else if lookahead.peek(kw::tag) {
        def.tags.push(body.parse()?);
    } else if lookahead.peek(kw::equations) {
        body.parse::<kw::equations>()?;
        raw.items.extend(parse_section(body)?);
    } else if lookahead.peek(kw::initial) {
        let keyword = body.call(Ident::parse_any)?;
        body.parse::<kw::equations>().map_err(|e| {
            syn::Error::new(
                e.span(),
                "expected `equations` after `initial`: `initial equations { der(x) = 0; }`",
            )
        })?;
        let mut items = parse_section(body)?;
        mark_initial(&mut items, &keyword)?;
        raw.items.extend(items);
    } else {
        let mut err = lookahead.error();
        err.combine(syn::Error::new(
            body.span(),
            "or a component `name: Model(modifications);`",
        ));
        return Err(err);
    }
    Ok(())
}

/// The braced items of an `equations { }` or `initial equations { }`
/// section (after its keywords).
fn parse_section(body: ParseStream) -> syn::Result<Vec<EquationItem>> {
    let eqs;
    let brace = braced!(eqs in body);
    // `.*`, `./` and `a:b` in brackets, which syn cannot read, first;
    // in braces that stand where the closing one does, so that a
    // missing `;` at the end is reported there.
    let tokens = arrays::rewrite_tokens(eqs.parse::<TokenStream>()?);
    let mut group = proc_macro2::Group::new(proc_macro2::Delimiter::Brace, tokens);
    group.set_span(brace.span.close());
    let items = (|input: ParseStream| {
        let inner;
        braced!(inner in input);
        parse_equation_items(&inner)
    })
    .parse2(proc_macro2::TokenTree::Group(group).into())?;
    reject_initial_attribute(&items)?;
    Ok(items)
}

/// Rejects `#[initial]` written on an equation: the attribute is how the
/// parser marks the equations of `initial equations { }`, not a user's.
fn reject_initial_attribute(items: &[EquationItem]) -> syn::Result<()> {
    for item in items {
        match item {
            EquationItem::Equation(eq) => {
                if let Some(attr) = eq.attrs.iter().find(|a| a.path().is_ident(INITIAL)) {
                    return Err(syn::Error::new_spanned(
                        attr,
                        "`#[initial]` is not an equation attribute: write initial equations in an `initial equations { }` section",
                    ));
                }
            }
            EquationItem::Connect(_) | EquationItem::When(_) => {}
            EquationItem::For(f) => reject_initial_attribute(&f.body)?,
            EquationItem::If(i) => {
                reject_initial_attribute(&i.then)?;
                reject_initial_attribute(&i.otherwise)?;
            }
        }
    }
    Ok(())
}

/// Marks the equations of an `initial equations { }` section with
/// `#[initial]` (at the keyword `initial`), which carries them through
/// arrays, `extends` and components to [`crate::flatten`]; a `connect`
/// or a `when` among them is an error.
fn mark_initial(items: &mut [EquationItem], keyword: &Ident) -> syn::Result<()> {
    for item in items {
        match item {
            EquationItem::Equation(eq) => {
                eq.attrs
                    .push(syn::parse_quote_spanned!(keyword.span()=> #[initial]));
            }
            EquationItem::Connect(c) => {
                return Err(syn::Error::new_spanned(
                    &c.tokens,
                    "`connect` belongs in the model body or in `equations { }`, not in `initial equations { }`",
                ));
            }
            EquationItem::When(w) => {
                return Err(syn::Error::new_spanned(
                    &w.tokens,
                    "a `when` clause belongs in `equations { }`, not in `initial equations { }`",
                ));
            }
            EquationItem::For(f) => mark_initial(&mut f.body, keyword)?,
            EquationItem::If(i) => {
                mark_initial(&mut i.then, keyword)?;
                mark_initial(&mut i.otherwise, keyword)?;
            }
        }
    }
    Ok(())
}

/// The items of an `equations { }` section or of the body of a `for` or
/// `if` in it.
fn parse_equation_items(input: ParseStream) -> syn::Result<Vec<EquationItem>> {
    let mut items = Vec::new();
    while !input.is_empty() {
        if input.peek(kw::connect) && input.peek2(syn::token::Paren) {
            items.push(EquationItem::Connect(input.parse()?));
        } else if input.peek(kw::when) && !input.peek2(Token![=]) {
            items.push(EquationItem::When(input.parse()?));
        } else if input.peek(Token![for]) {
            items.push(EquationItem::For(parse_for(input)?));
        } else if input.peek(Token![if]) && input.fork().parse::<Equation>().is_err() {
            items.push(EquationItem::If(parse_if(input)?));
        } else {
            items.push(EquationItem::Equation(Box::new(input.parse()?)));
        }
    }
    Ok(items)
}

/// `for i in a..=b { items }`.
fn parse_for(input: ParseStream) -> syn::Result<ForEquation> {
    input.parse::<Token![for]>()?;
    let index: Ident = input.parse()?;
    input.parse::<Token![in]>()?;
    let range = Expr::parse_without_eager_brace(input)?;
    let body;
    braced!(body in input);
    let body = parse_equation_items(&body)?;
    Ok(ForEquation { index, range, body })
}

/// `if cond { items } else if cond { items } else { items }`.
fn parse_if(input: ParseStream) -> syn::Result<IfEquation> {
    input.parse::<Token![if]>()?;
    let cond = Expr::parse_without_eager_brace(input)?;
    let then;
    braced!(then in input);
    let then = parse_equation_items(&then)?;
    let mut otherwise = Vec::new();
    if input.parse::<Option<Token![else]>>()?.is_some() {
        if input.peek(Token![if]) {
            otherwise.push(EquationItem::If(parse_if(input)?));
        } else {
            let inner;
            braced!(inner in input);
            otherwise = parse_equation_items(&inner)?;
        }
    }
    Ok(IfEquation {
        cond,
        then,
        otherwise,
    })
}

/// `N = 20` of a `const` item.
struct ConstItem {
    name: Ident,
    value: Expr,
}

impl Parse for ConstItem {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name = input.parse()?;
        input.parse::<Token![=]>()?;
        Ok(ConstItem {
            name,
            value: parse_value(input)?,
        })
    }
}

/// Optional `[d1, d2]` sizes after a declared name.
fn parse_dims(input: ParseStream) -> syn::Result<Vec<Expr>> {
    if !input.peek(syn::token::Bracket) {
        return Ok(Vec::new());
    }
    let inner;
    bracketed!(inner in input);
    let dims = Punctuated::<Expr, Token![,]>::parse_terminated(&inner)?;
    Ok(dims.into_iter().collect())
}

/// `a, b, c` up to (not including) the `;`.
fn comma_list<T: Parse>(input: ParseStream) -> syn::Result<Vec<T>> {
    let mut items = vec![input.parse()?];
    while input.parse::<Option<Token![,]>>()?.is_some() {
        items.push(input.parse()?);
    }
    Ok(items)
}

impl Parse for Tag {
    /// `#[attr] ... tag a, b;` (the attributes are checked by `extends`).
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let attrs = input.call(Attribute::parse_outer)?;
        if !input.peek(kw::tag) {
            return Err(input.error(
                "expected `tag` after an attribute in a model body: `#[replace_with_ann(slot)] tag name, ...;` tags named inherited equations (attributes of an equation go inside `equations { }`)",
            ));
        }
        let keyword = input.call(Ident::parse_any)?;
        let names = comma_list::<Ident>(input)?;
        input.parse::<Token![;]>()?;
        Ok(Tag {
            attrs,
            keyword,
            names,
        })
    }
}

impl Parse for DerivativeDecl {
    /// `derivative f(a, b) = [df_da, df_db];`
    fn parse(input: ParseStream) -> syn::Result<Self> {
        input.parse::<kw::derivative>()?;
        let func = input.call(Path::parse_mod_style)?;
        let args;
        parenthesized!(args in input);
        let args = Punctuated::<Ident, Token![,]>::parse_terminated(&args)?;
        input.parse::<Token![=]>().map_err(|e| {
            syn::Error::new(
                e.span(),
                "expected `= [..]` with the partial derivatives, one per argument: `derivative f(a, b) = [df_da, df_db];`",
            )
        })?;
        if !input.peek(syn::token::Bracket) {
            return Err(input.error(
                "expected `[..]` with the partial derivatives, one per argument: `derivative f(a, b) = [df_da, df_db];`",
            ));
        }
        let begin = input.cursor();
        let partials;
        bracketed!(partials in input);
        let partials = Punctuated::<Expr, Token![,]>::parse_terminated(&partials)?;
        let partials_tokens = tokens_between(begin, input);
        input.parse::<Token![;]>()?;
        Ok(DerivativeDecl {
            func,
            args: args.into_iter().collect(),
            partials: partials.into_iter().collect(),
            partials_tokens,
        })
    }
}

impl Parse for Component {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let begin = input.cursor();
        let name = input.parse()?;
        input.parse::<Token![:]>()?;
        let (ty, mods, dims) = if input.peek(syn::token::Bracket) {
            // `[Type(modifications); N]`: an array of components.
            let inner;
            bracketed!(inner in input);
            let ty = inner.call(Path::parse_mod_style)?;
            let mods = parse_modifications(&inner)?;
            inner.parse::<Token![;]>().map_err(|e| {
                syn::Error::new(
                    e.span(),
                    "expected `; size` in an array of components: `R: [Resistor(R = 1.0); N];`",
                )
            })?;
            let size: Expr = inner.parse()?;
            (ty, mods, vec![size])
        } else {
            let ty = input.call(Path::parse_mod_style)?;
            (ty, parse_modifications(input)?, Vec::new())
        };
        let tokens = tokens_between(begin, input);
        input.parse::<Token![;]>()?;
        Ok(Component {
            name,
            ty,
            mods,
            dims,
            tokens,
        })
    }
}

impl Parse for RawConnect {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let begin = input.cursor();
        input.parse::<kw::connect>()?;
        let inner;
        parenthesized!(inner in input);
        let ends = Punctuated::<Expr, Token![,]>::parse_terminated(&inner)?;
        let tokens = tokens_between(begin, input);
        input.parse::<Token![;]>()?;
        if ends.len() < 2 {
            return Err(syn::Error::new_spanned(
                &tokens,
                "`connect` takes at least two connectors",
            ));
        }
        Ok(RawConnect {
            ends: ends.into_iter().collect(),
            tokens,
        })
    }
}

/// `a.b.c`, where each name may take integer indices (`R[1].R`), which
/// name the element of a component array.
fn dotted(input: ParseStream) -> syn::Result<Vec<Ident>> {
    let mut names = vec![indexed_name(input)?];
    while input.peek(Token![.]) {
        input.parse::<Token![.]>()?;
        names.push(indexed_name(input)?);
    }
    Ok(names)
}

/// `a` or `a[1]`, `a[1, 2]`: an element's name as scalarisation gives it.
fn indexed_name(input: ParseStream) -> syn::Result<Ident> {
    let name: Ident = input.parse()?;
    if !input.peek(syn::token::Bracket) {
        return Ok(name);
    }
    let inner;
    bracketed!(inner in input);
    let indices = Punctuated::<syn::LitInt, Token![,]>::parse_terminated(&inner).map_err(|e| {
        syn::Error::new(
            e.span(),
            "the index of an element in a modification is an integer literal: `R[1](R = 0.5)`",
        )
    })?;
    let indices = indices
        .iter()
        .map(|i| i.base10_parse::<usize>())
        .collect::<syn::Result<Vec<usize>>>()?;
    Ok(Ident::new(
        &arrays::mangle(&name.to_string(), &indices),
        name.span(),
    ))
}

/// Optional `( modifications )`, flattened into leaves.
fn parse_modifications(input: ParseStream) -> syn::Result<Vec<Modification>> {
    let mut mods = Vec::new();
    if input.peek(syn::token::Paren) {
        let inner;
        parenthesized!(inner in input);
        parse_modification_list(&inner, &[], &mut mods)?;
    }
    Ok(mods)
}

/// The optional `(..)` of `extends Base(..)`: modifications, and
/// `replace name: Model(modifications)` items that declare a component of
/// the base again with another model (Modelica's `redeclare`).
fn parse_extends_arguments(input: ParseStream) -> syn::Result<(Vec<Modification>, Vec<Component>)> {
    let mut mods = Vec::new();
    let mut replaces = Vec::new();
    if input.peek(syn::token::Paren) {
        let inner;
        parenthesized!(inner in input);
        while !inner.is_empty() {
            if inner.peek(kw::replace) && inner.peek2(Ident) && inner.peek3(Token![:]) {
                let begin = inner.cursor();
                inner.parse::<kw::replace>()?;
                let name = inner.parse()?;
                inner.parse::<Token![:]>()?;
                let ty = inner.call(Path::parse_mod_style)?;
                let own = parse_modifications(&inner)?;
                replaces.push(Component {
                    name,
                    ty,
                    mods: own,
                    dims: Vec::new(),
                    tokens: tokens_between(begin, &inner),
                });
            } else {
                parse_modification(&inner, &[], &mut mods)?;
            }
            if inner.parse::<Option<Token![,]>>()?.is_none() {
                break;
            }
        }
        if !inner.is_empty() {
            return Err(inner.error("expected `,` or `)` after a modification"));
        }
    }
    Ok((mods, replaces))
}

/// `m, m, ...` where `m` is `a.b = value` or `a.b(m, ...)`, each leaf
/// prefixed by `prefix`.
fn parse_modification_list(
    input: ParseStream,
    prefix: &[Ident],
    out: &mut Vec<Modification>,
) -> syn::Result<()> {
    while !input.is_empty() {
        parse_modification(input, prefix, out)?;
        if input.parse::<Option<Token![,]>>()?.is_none() {
            break;
        }
    }
    if !input.is_empty() {
        return Err(input.error("expected `,` or `)` after a modification"));
    }
    Ok(())
}

/// One `a.b = value` or `a.b(m, ...)`, each leaf prefixed by `prefix`.
fn parse_modification(
    input: ParseStream,
    prefix: &[Ident],
    out: &mut Vec<Modification>,
) -> syn::Result<()> {
    let mut target = prefix.to_vec();
    target.extend(dotted(input)?);
    if input.peek(syn::token::Paren) {
        let inner;
        parenthesized!(inner in input);
        parse_modification_list(&inner, &target, out)
    } else {
        input.parse::<Token![=]>().map_err(|e| {
            syn::Error::new(
                e.span(),
                "expected `= value` or `(attribute = value)` in a modification",
            )
        })?;
        let value = parse_value(input)?;
        out.push(Modification { target, value });
        Ok(())
    }
}

impl Parse for ParamDecl {
    /// `R = 10.0`, `R(unit = "Ohm") = 10.0`, `k[3](unit = "m") = [..]`.
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name = input.parse()?;
        let dims = parse_dims(input)?;
        let mut unit = None;
        if input.peek(syn::token::Paren) {
            let inner;
            parenthesized!(inner in input);
            while !inner.is_empty() {
                if !inner.peek(kw::unit) {
                    return Err(inner.error(
                        "a parameter takes only a `unit` attribute: `R(unit = \"Ohm\") = 10.0`",
                    ));
                }
                parse_unit_attr(&inner, &mut unit)?;
                if inner.parse::<Option<Token![,]>>()?.is_none() {
                    break;
                }
            }
            if !inner.is_empty() {
                return Err(inner.error("expected `,` or `)` after a parameter attribute"));
            }
        }
        input.parse::<Token![=]>()?;
        let default = parse_value(input)?;
        Ok(ParamDecl {
            name,
            dims,
            default,
            unit,
        })
    }
}

impl Parse for VarDecl {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name = input.parse()?;
        let dims = parse_dims(input)?;
        let mut attrs = Vec::new();
        let mut unit = None;
        if input.peek(syn::token::Paren) {
            let inner;
            parenthesized!(inner in input);
            while !inner.is_empty() {
                if inner.peek(kw::unit) {
                    parse_unit_attr(&inner, &mut unit)?;
                } else {
                    attrs.push(inner.parse()?);
                }
                if inner.parse::<Option<Token![,]>>()?.is_none() {
                    break;
                }
            }
            if !inner.is_empty() {
                return Err(inner.error("expected `,` or `)` after a variable attribute"));
            }
        }
        Ok(VarDecl {
            name,
            dims,
            kind: VarKind::Plain,
            discrete: false,
            attrs,
            unit,
        })
    }
}

/// `unit = "N.m"` into `unit`: the string must be a Modelica unit
/// ([`crate::dimensions`]) and given once.
fn parse_unit_attr(input: ParseStream, unit: &mut Option<Unit>) -> syn::Result<()> {
    let key = input.parse::<kw::unit>()?;
    if unit.is_some() {
        return Err(syn::Error::new(key.span, "`unit` is given twice"));
    }
    input.parse::<Token![=]>()?;
    let text: syn::LitStr = input.parse().map_err(|e| {
        syn::Error::new(
            e.span(),
            "expected a unit string in double quotes: `unit = \"N.m\"`",
        )
    })?;
    *unit = Some(Unit::new(&text.value()).map_err(|e| syn::Error::new(text.span(), e))?);
    Ok(())
}

impl Parse for VarAttr {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let lookahead = input.lookahead1();
        if !(lookahead.peek(kw::init) || lookahead.peek(kw::start)) {
            // Listed among the expected attributes, though parsed by `VarDecl`.
            lookahead.peek(kw::unit);
            return Err(lookahead.error());
        }
        let key: Ident = input.parse()?;
        input.parse::<Token![=]>()?;
        let value = parse_value(input)?;
        Ok(VarAttr { key, value })
    }
}

impl Parse for Equation {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        // Attributes belong to the equation, not to its left-hand side.
        let attrs = input.call(Attribute::parse_outer)?;
        let begin = input.cursor();
        let expr: Expr = input.parse()?;
        // As written, without walking the tree (which nests as deep as a sum is long).
        let tokens = tokens_between(begin, input);
        input.parse::<Token![;]>()?;
        match expr {
            Expr::Assign(assign) => Ok(Equation {
                attrs,
                lhs: *assign.left,
                rhs: *assign.right,
                tokens,
            }),
            other => Err(syn::Error::new_spanned(
                other,
                "expected an equation `left = right;`",
            )),
        }
    }
}

impl Parse for WhenClause {
    /// `when cond { reinit(x, e); n = e; ... }`
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let begin = input.cursor();
        input.parse::<kw::when>()?;
        let cond = Expr::parse_without_eager_brace(input)?;
        let tokens = tokens_between(begin, input);
        if !input.peek(syn::token::Brace) {
            return Err(input.error(
                "expected `{ .. }` after the condition of `when`, with `reinit(x, value);` and `n = value;` statements",
            ));
        }
        let inner;
        braced!(inner in input);
        let mut body = Vec::new();
        while !inner.is_empty() {
            if inner.peek(kw::when) && !inner.peek2(Token![=]) {
                return Err(inner.error(
                    "a `when` clause cannot be nested in another `when`; write the clauses one after the other, combining conditions with `&&`",
                ));
            }
            body.push(inner.parse()?);
        }
        Ok(WhenClause { cond, body, tokens })
    }
}

impl Parse for WhenStatement {
    /// `reinit(x, value);` or `n = value;`
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let begin = input.cursor();
        let expr: Expr = input.parse()?;
        let tokens = tokens_between(begin, input);
        input.parse::<Token![;]>()?;
        let reinit = |call: &syn::ExprCall| matches!(&*call.func, Expr::Path(p) if p.path.is_ident("reinit"));
        match expr {
            Expr::Assign(a) => Ok(WhenStatement {
                kind: Assignment::Discrete,
                target: *a.left,
                value: *a.right,
                tokens,
            }),
            Expr::Call(call) if reinit(&call) && call.args.len() == 2 => {
                let mut args = call.args.into_iter();
                Ok(WhenStatement {
                    kind: Assignment::Reinit,
                    target: args.next().expect("two arguments"),
                    value: args.next().expect("two arguments"),
                    tokens,
                })
            }
            Expr::Call(call) if reinit(&call) => Err(syn::Error::new_spanned(
                call,
                "`reinit` takes 2 arguments: the state and its new value, `reinit(x, value)`",
            )),
            other => Err(syn::Error::new_spanned(
                other,
                "expected `reinit(x, value);` or an assignment `n = value;` of a discrete variable in a `when` clause",
            )),
        }
    }
}

/// A value expression that stops before `,`, `;` or `)`.
fn parse_value(input: ParseStream) -> syn::Result<Expr> {
    let expr: Expr = input.parse()?;
    if let Expr::Assign(a) = &expr {
        return Err(syn::Error::new(
            a.eq_token.span,
            "unexpected `=` in a value",
        ));
    }
    Ok(expr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::is_initial;
    use quote::ToTokens;

    fn parse(src: &str) -> syn::Result<ModelBlock> {
        syn::parse_str(src)
    }

    #[test]
    fn parses_declarations_and_equations() {
        let block = parse(
            "/// doc\n pub model M { param T = 0.2, k = 2.0 * T; var x(init = 0.5), y(start = 1.0), z;
             equations { T * der(x) + x = 2; #[name(out)] y = 2 * x; z = y; } }
             model N { var a; equations { der(a) = -a; } }",
        )
        .unwrap();
        assert_eq!(block.models.len(), 2);
        let m = &block.models[0];
        assert_eq!(m.name, "M");
        assert_eq!(
            m.params
                .iter()
                .map(|p| p.name.to_string())
                .collect::<Vec<_>>(),
            ["T", "k"]
        );
        assert_eq!(
            m.vars
                .iter()
                .map(|v| v.name.to_string())
                .collect::<Vec<_>>(),
            ["x", "y", "z"]
        );
        assert_eq!(m.vars[0].attrs[0].key, "init");
        assert_eq!(m.vars[1].attrs[0].key, "start");
        assert_eq!(m.equations.len(), 3);
        assert!(m.equations[1].attrs[0].path().is_ident("name"));
        assert!(m.attrs[0].path().is_ident("doc"));
    }

    #[test]
    fn rejects_a_statement_that_is_not_an_equation() {
        let err = parse("model M { var x; equations { der(x) + 1; } }").unwrap_err();
        assert!(err.to_string().contains("expected an equation"), "{err}");
    }

    #[test]
    fn names_the_expected_keywords() {
        let err = parse("model M { varr x; }").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("param") && msg.contains("var") && msg.contains("equations"),
            "{msg}"
        );
    }

    #[test]
    fn parses_derivative_rules_between_models() {
        let block = parse(
            "model M { var x; equations { der(x) = -x; } }
             derivative my::f(a, b) = [2 * a, cos(b)];
             derivative g(x) = [1];",
        )
        .unwrap();
        assert_eq!(block.models.len(), 1);
        assert_eq!(block.derivatives.len(), 2);
        let f = &block.derivatives[0];
        assert_eq!(f.func.to_token_stream().to_string(), "my :: f");
        assert_eq!(f.args, ["a", "b"]);
        assert_eq!(f.partials.len(), 2);
        let err = parse("derivative g(x) = 1;").unwrap_err();
        assert!(err.to_string().contains("expected `[..]`"), "{err}");
    }

    #[test]
    fn parses_tag_items_with_their_attributes() {
        let block = parse(
            "model D { extends B; remove x; #[replace_with_ann(s, inputs = [a])] tag f, g; tag h; tag: Pin; }",
        )
        .unwrap();
        let d = &block.models[0];
        assert_eq!(d.tags.len(), 2);
        assert!(d.tags[0].attrs[0].path().is_ident("replace_with_ann"));
        assert_eq!(d.tags[0].names, ["f", "g"]);
        assert!(d.tags[1].attrs.is_empty());
        // `tag` stays usable as a component name.
        assert_eq!(d.components[0].name, "tag");
        let err = parse("model D { #[replace_with_ann(s)] var x; }").unwrap_err();
        assert!(
            err.to_string()
                .contains("expected `tag` after an attribute"),
            "{err}"
        );
    }

    #[test]
    fn initial_equations_are_marked_and_kept_apart_from_what_they_may_not_hold() {
        let block = parse(
            "model M { var x; equations { der(x) = -x; } initial equations { der(x) = 0; for i in 1..=2 { x = i; } } initial: Pin; }",
        )
        .unwrap();
        let m = &block.models[0];
        let marked: Vec<bool> = m.equations.iter().map(|e| is_initial(&e.attrs)).collect();
        assert_eq!(marked, [false, true, true, true]);
        // `initial` stays usable as a component name.
        assert_eq!(m.components[0].name, "initial");
        let message = |src: &str| parse(src).unwrap_err().to_string();
        assert_eq!(
            message("model M { var x; equations { #[initial] der(x) = -x; } }"),
            "`#[initial]` is not an equation attribute: write initial equations in an `initial equations { }` section"
        );
        assert_eq!(
            message("model M { var x; initial equations { when x > 1 { reinit(x, 0); } } }"),
            "a `when` clause belongs in `equations { }`, not in `initial equations { }`"
        );
        assert_eq!(
            message("model M { a: P; b: P; initial equations { connect(a, b); } }"),
            "`connect` belongs in the model body or in `equations { }`, not in `initial equations { }`"
        );
        assert_eq!(
            message("model M { var x; initial { der(x) = 0; } }"),
            "expected `equations` after `initial`: `initial equations { der(x) = 0; }`"
        );
    }

    #[test]
    fn parses_units_of_parameters_variables_arrays_and_connectors() {
        let block = parse(
            r#"connector Pin { potential v(unit = "V"); flow i(unit = "A"); }
             model M { const N = 2; param R(unit = "Ohm") = 10.0, k[N](unit = "N.m/rad") = [1, 2], g = 9.81;
               var x(init = 0.1, unit = "m"), y[N](unit = "m/s2"), z; equations { der(x) = z; } }"#,
        )
        .unwrap();
        let unit = |u: &Option<Unit>| u.as_ref().map(|u| u.text.clone());
        let pin = &block.models[0];
        assert_eq!(unit(&pin.vars[0].unit).as_deref(), Some("V"));
        assert_eq!(unit(&pin.vars[1].unit).as_deref(), Some("A"));
        let m = &block.models[1];
        let params: Vec<_> = m.params.iter().map(|p| unit(&p.unit)).collect();
        let n_m = Some("N.m/rad".to_owned());
        assert_eq!(params, [Some("Ohm".to_owned()), n_m.clone(), n_m, None]);
        let vars: Vec<_> = m.vars.iter().map(|v| unit(&v.unit)).collect();
        let acc = Some("m/s2".to_owned());
        assert_eq!(vars, [Some("m".to_owned()), acc.clone(), acc, None]);
        assert_eq!(m.vars[0].attrs[0].key, "init");
    }

    #[test]
    fn bad_unit_attributes_are_errors_at_the_string() {
        let err = parse(r#"model M { var v(unit = "Volt"); }"#).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("in the unit \"Volt\": `Volt` is not a unit"),
            "{err}"
        );
        let err = parse(r#"model M { param R(unit = "Ohm", unit = "V") = 1; }"#).unwrap_err();
        assert_eq!(err.to_string(), "`unit` is given twice");
        let err = parse(r#"model M { param R(init = 1) = 1; }"#).unwrap_err();
        assert_eq!(
            err.to_string(),
            "a parameter takes only a `unit` attribute: `R(unit = \"Ohm\") = 10.0`"
        );
        let err = parse(r#"model M { var v(unit = V); }"#).unwrap_err();
        assert_eq!(
            err.to_string(),
            "expected a unit string in double quotes: `unit = \"N.m\"`"
        );
        let err = parse(r#"model M { var v(units = "V"); }"#).unwrap_err();
        assert_eq!(err.to_string(), "expected one of: `init`, `start`, `unit`");
    }
}
