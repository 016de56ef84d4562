//! For-equations unrolled, `if` on loop indices decided, and equations and
//! `connect`s on whole arrays expanded into scalar ones, in source order;
//! a `when` clause inside a for-equation once per index value.

use super::super::ast::{Connect, Equation, EquationItem, RawConnect, WhenClause, WhenStatement};
use super::expand::{Scalariser, Value, empty_range, size_text};
use super::names::mangle;
use super::shown;
use crate::diag::Errors;
use syn::{Expr, Ident};

/// The scalar equations and connections of a definition.
#[derive(Default)]
pub struct Unrolled {
    /// Scalar equations in source order.
    pub equations: Vec<Equation>,
    /// Connections between scalar connectors.
    pub connects: Vec<Connect>,
    /// `when` clauses on scalars, in source order.
    pub whens: Vec<WhenClause>,
    /// How many scalar equations each written equation has given so far.
    counts: std::collections::HashMap<*const Equation, usize>,
}

/// Unrolls `items` with the constants of `s`; scalar equations outside
/// loops are kept as they are.
pub fn unroll(items: Vec<EquationItem>, s: &Scalariser, errors: &mut Errors) -> Unrolled {
    let mut out = Unrolled::default();
    for item in items {
        match item {
            EquationItem::Equation(eq)
                if !s.changes(&eq.lhs) && !s.changes(&eq.rhs) && !has_slot(&eq.attrs) =>
            {
                out.equations.push(*eq)
            }
            other => items_into(std::slice::from_ref(&other), s, false, &mut out, errors),
        }
    }
    out
}

fn items_into(
    items: &[EquationItem],
    s: &Scalariser,
    in_loop: bool,
    out: &mut Unrolled,
    errors: &mut Errors,
) {
    for item in items {
        match item {
            EquationItem::Equation(eq) => equation(eq, s, in_loop, out, errors),
            EquationItem::Connect(c) => connect(c, s, out, errors),
            EquationItem::When(w) => when(w, s, out, errors),
            EquationItem::For(f) => {
                let values = match s.env.range(&f.range, "the range of a for-equation") {
                    Ok(v) if v.is_empty() => {
                        errors.push(empty_range(&f.range));
                        continue;
                    }
                    Ok(v) => v,
                    Err(e) => {
                        errors.push(e);
                        continue;
                    }
                };
                let index = f.index.to_string();
                for v in values {
                    let mut env = s.env.clone();
                    env.bind(&index, v);
                    let inner = Scalariser {
                        env: &env,
                        decls: s.decls,
                    };
                    items_into(&f.body, &inner, true, out, errors);
                }
            }
            EquationItem::If(i) => match s.env.condition(&i.cond) {
                Ok(Some(true)) => items_into(&i.then, s, in_loop, out, errors),
                Ok(Some(false)) => items_into(&i.otherwise, s, in_loop, out, errors),
                Ok(None) => errors.spanned(
                    &i.cond,
                    format!(
                        "the condition `{}` of an `if` among equations must be decided at compile time (compare loop indices and constants); a condition on variables chooses a value: `y = if c {{ a }} else {{ b }};`",
                        shown(&i.cond)
                    ),
                ),
                Err(e) => errors.push(e),
            },
        }
    }
}

/// Appends the scalar equations of `eq`: one, or one per element.
fn equation(eq: &Equation, s: &Scalariser, in_loop: bool, out: &mut Unrolled, errors: &mut Errors) {
    let (lhs, rhs) = match (s.value(&eq.lhs), s.value(&eq.rhs)) {
        (Ok(l), Ok(r)) => (l, r),
        (l, r) => {
            l.err()
                .into_iter()
                .chain(r.err())
                .for_each(|e| errors.push(e));
            return;
        }
    };
    let pairs = match (lhs, rhs) {
        (Value::Scalar(l), Value::Scalar(r)) => vec![(l, r)],
        (Value::Array(dl, l), Value::Array(dr, r)) if dl == dr => l.into_iter().zip(r).collect(),
        (l, r) => {
            let size = |v: &Value| match v {
                Value::Scalar(_) => "a scalar".to_owned(),
                Value::Array(d, _) => format!("an array of size {}", size_text(d)),
            };
            errors.spanned(
                &eq.tokens,
                format!(
                    "size mismatch: the left side `{}` is {} and the right side `{}` is {}",
                    shown(&eq.lhs),
                    size(&l),
                    shown(&eq.rhs),
                    size(&r)
                ),
            );
            return;
        }
    };
    // A named equation that stands for several scalar ones names them
    // `n[1]`, `n[2]`, ... in the order they are unrolled.
    let numbered = in_loop || pairs.len() > 1;
    let attrs = match eq
        .attrs
        .iter()
        .map(|a| slot_inputs(a, s))
        .collect::<syn::Result<Vec<_>>>()
    {
        Ok(attrs) => attrs,
        Err(e) => {
            errors.push(e);
            return;
        }
    };
    for (lhs, rhs) in pairs {
        let attrs = if numbered {
            let k = out.counts.entry(eq as *const Equation).or_default();
            *k += 1;
            attrs.iter().map(|a| numbered_name(a, *k)).collect()
        } else {
            attrs.clone()
        };
        out.equations.push(Equation {
            attrs,
            lhs,
            rhs,
            tokens: eq.tokens.clone(),
        });
    }
}

/// Appends `w` with its condition and statements on scalars: indices
/// (loop indices among them) folded into element names and checked.
fn when(w: &WhenClause, s: &Scalariser, out: &mut Unrolled, errors: &mut Errors) {
    let scalar = |e: &Expr, what: &str, errors: &mut Errors| match s.scalar(e, what) {
        Ok(x) => x,
        Err(err) => {
            errors.push(err);
            e.clone()
        }
    };
    let cond = scalar(&w.cond, "the condition of `when`", errors);
    let body = w
        .body
        .iter()
        .map(|st| WhenStatement {
            kind: st.kind,
            target: scalar(&st.target, "a statement of `when`", errors),
            value: scalar(&st.value, "a statement of `when`", errors),
            tokens: st.tokens.clone(),
        })
        .collect();
    out.whens.push(WhenClause {
        cond,
        body,
        tokens: w.tokens.clone(),
    });
}

/// Whether `attrs` tag a slot.
fn has_slot(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| a.path().is_ident("replace_with_ann"))
}

/// `#[replace_with_ann(slot, inputs = [..])]` with its inputs scalarised
/// (`T[1:N]` becomes `T__1, ..., T__N`); other attributes, and slot
/// attributes of another form (which the slot pass reports), as they are.
pub fn slot_inputs(attr: &syn::Attribute, s: &Scalariser) -> syn::Result<syn::Attribute> {
    use syn::parse::{ParseStream, Parser};
    let syn::Meta::List(list) = &attr.meta else {
        return Ok(attr.clone());
    };
    if !attr.path().is_ident("replace_with_ann") {
        return Ok(attr.clone());
    }
    let tokens = super::rewrite_tokens(list.tokens.clone());
    let parsed = (|input: ParseStream| {
        let slot: Ident = input.parse()?;
        input.parse::<syn::Token![,]>()?;
        let key: Ident = input.parse()?;
        input.parse::<syn::Token![=]>()?;
        let inputs: syn::ExprArray = input.parse()?;
        Ok((slot, key, inputs))
    })
    .parse2(tokens);
    let Ok((slot, key, inputs)) = parsed else {
        return Ok(attr.clone());
    };
    let mut names = Vec::new();
    for e in &inputs.elems {
        match s.value(e)? {
            Value::Scalar(x) => names.push(x),
            Value::Array(_, xs) => names.extend(xs),
        }
    }
    let mut out = attr.clone();
    if let syn::Meta::List(list) = &mut out.meta {
        list.tokens = quote::quote!(#slot, #key = [#(#names),*]);
    }
    Ok(out)
}

/// `#[name(n)]` or `#[replaces(n)]` with `n` numbered `k`; other
/// attributes as they are.
fn numbered_name(attr: &syn::Attribute, k: usize) -> syn::Attribute {
    let key = ["name", "replaces"]
        .into_iter()
        .find(|key| attr.path().is_ident(key));
    let (Some(key), Ok(n)) = (key, attr.parse_args::<Ident>()) else {
        return attr.clone();
    };
    let key = Ident::new(key, attr.path().segments[0].ident.span());
    let named = Ident::new(&mangle(&n.to_string(), &[k]), n.span());
    syn::parse_quote!(#[#key(#named)])
}

/// Appends the connections of `c`: one, or one per element of array ends.
fn connect(c: &RawConnect, s: &Scalariser, out: &mut Unrolled, errors: &mut Errors) {
    let mut values = Vec::new();
    for end in &c.ends {
        match s.value(end) {
            Ok(v) => values.push(v),
            Err(e) => errors.push(e),
        }
    }
    if values.len() != c.ends.len() {
        return;
    }
    let n = values
        .iter()
        .find_map(|v| v.dims().first().copied())
        .unwrap_or(1);
    if let Some(odd) = values
        .iter()
        .find(|v| !v.dims().is_empty() && v.dims() != [n])
    {
        errors.spanned(
            &c.tokens,
            format!(
                "size mismatch in `connect`: arrays of ports of size [{n}] and {}",
                size_text(odd.dims())
            ),
        );
        return;
    }
    for k in 0..n {
        let mut ends = Vec::new();
        for (v, written) in values.iter().zip(&c.ends) {
            let element = match v.slice(k) {
                Value::Scalar(e) => e,
                Value::Array(..) => unreachable!("one-dimensional"),
            };
            match dotted(&element) {
                Some(path) => ends.push(path),
                None => {
                    errors.spanned(
                        written,
                        format!(
                            "`{}` is not a connector: `connect` takes ports `p`, `R.p` or `C[i].p`",
                            shown(written)
                        ),
                    );
                    return;
                }
            }
        }
        out.connects.push(Connect {
            ends,
            tokens: c.tokens.clone(),
        });
    }
}

/// `a.b.c` as its names, if `e` is such a name.
fn dotted(e: &Expr) -> Option<Vec<Ident>> {
    match e {
        Expr::Path(p) if p.qself.is_none() => Some(vec![p.path.get_ident()?.clone()]),
        Expr::Field(f) => {
            let mut names = dotted(&f.base)?;
            match &f.member {
                syn::Member::Named(i) => names.push(i.clone()),
                syn::Member::Unnamed(_) => return None,
            }
            Some(names)
        }
        _ => None,
    }
}
