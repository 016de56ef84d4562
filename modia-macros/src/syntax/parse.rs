//! `syn::Parse` implementations of the surface language.

use super::ast::{Equation, ModelBlock, ModelDef, ParamDecl, VarAttr, VarDecl};
use quote::ToTokens;
use syn::parse::{Parse, ParseStream};
use syn::{Attribute, Expr, Ident, Token, Visibility, braced, parenthesized};

mod kw {
    syn::custom_keyword!(model);
    syn::custom_keyword!(param);
    syn::custom_keyword!(var);
    syn::custom_keyword!(equations);
    syn::custom_keyword!(init);
    syn::custom_keyword!(start);
}

impl Parse for ModelBlock {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let mut models = Vec::new();
        while !input.is_empty() {
            models.push(input.parse()?);
        }
        Ok(ModelBlock { models })
    }
}

impl Parse for ModelDef {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let attrs = input.call(Attribute::parse_outer)?;
        let vis: Visibility = input.parse()?;
        input.parse::<kw::model>()?;
        let name: Ident = input.parse()?;
        let body;
        braced!(body in input);
        let mut def = ModelDef {
            attrs,
            vis,
            name,
            params: Vec::new(),
            vars: Vec::new(),
            equations: Vec::new(),
        };
        while !body.is_empty() {
            let lookahead = body.lookahead1();
            if lookahead.peek(kw::param) {
                body.parse::<kw::param>()?;
                loop {
                    def.params.push(body.parse()?);
                    if body.parse::<Option<Token![,]>>()?.is_none() {
                        break;
                    }
                }
                body.parse::<Token![;]>()?;
            } else if lookahead.peek(kw::var) {
                body.parse::<kw::var>()?;
                loop {
                    def.vars.push(body.parse()?);
                    if body.parse::<Option<Token![,]>>()?.is_none() {
                        break;
                    }
                }
                body.parse::<Token![;]>()?;
            } else if lookahead.peek(kw::equations) {
                body.parse::<kw::equations>()?;
                let eqs;
                braced!(eqs in body);
                while !eqs.is_empty() {
                    def.equations.push(eqs.parse()?);
                }
            } else {
                return Err(lookahead.error());
            }
        }
        Ok(def)
    }
}

impl Parse for ParamDecl {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name = input.parse()?;
        input.parse::<Token![=]>()?;
        let default = parse_value(input)?;
        Ok(ParamDecl { name, default })
    }
}

impl Parse for VarDecl {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name = input.parse()?;
        let mut attrs = Vec::new();
        if input.peek(syn::token::Paren) {
            let inner;
            parenthesized!(inner in input);
            while !inner.is_empty() {
                attrs.push(inner.parse()?);
                if inner.parse::<Option<Token![,]>>()?.is_none() {
                    break;
                }
            }
            if !inner.is_empty() {
                return Err(inner.error("expected `,` or `)` after a variable attribute"));
            }
        }
        Ok(VarDecl { name, attrs })
    }
}

impl Parse for VarAttr {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let lookahead = input.lookahead1();
        if !(lookahead.peek(kw::init) || lookahead.peek(kw::start)) {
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
        let expr: Expr = input.parse()?;
        input.parse::<Token![;]>()?;
        let tokens = expr.to_token_stream();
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
}
