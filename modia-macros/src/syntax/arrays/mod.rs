//! Arrays, structural constants and for-equations, scalarised while a
//! definition is parsed: `const N = 20; var T[N]; equations { for i in
//! 2..=N { .. } }` becomes the scalar definition that every later pass
//! already compiles (Modelica's semantics: structural analysis runs on the
//! scalar system), with elements named `T__1` inside and `T[1]` outside
//! ([`names`]).

mod consts;
mod csv;
mod expand;
mod matrix;
mod names;
mod tokens;
mod unroll;

use super::ast::{ConstDecl, EquationItem, ModelDef, VarAttr};
use crate::diag::Errors;
use consts::Env;
pub use csv::take_read_files;
use expand::{Decls, Scalariser, Value, index_tuples, size_text};
pub use names::{demangle, element, has_mangled, mangle};
use quote::ToTokens;
use syn::{Expr, Ident};
pub use tokens::rewrite_tokens;

/// What a definition declares beyond its scalar AST, as parsed.
#[derive(Default)]
pub struct RawDef {
    /// `const N = expr;` in source order.
    pub consts: Vec<(Ident, Expr)>,
    /// The items of its `equations { }` sections and its `connect`s.
    pub items: Vec<EquationItem>,
}

/// `e` as written, compactly (`x[i + 1]`, `C[3].v`), for messages.
pub fn shown(e: &impl ToTokens) -> String {
    let text = e.to_token_stream().to_string();
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        let next = chars.peek().copied();
        let tight_after = matches!(c, '[' | '(' | '.');
        let tight_before = matches!(next, Some('[' | '(' | ')' | ']' | ',' | '.'));
        if c == ' ' && (tight_before || out.ends_with(['[', '(', '.'])) {
            continue;
        }
        out.push(c);
        if tight_after && next == Some(' ') {
            chars.next();
        }
    }
    tokens::shown_marks(&out.replace(" ..= ", "..=").replace("..= ", "..="))
}

/// Scalarises `def` in place: evaluates its constants (`overrides` first),
/// expands its array declarations into one declaration per element,
/// unrolls its for-equations and expands its array equations, so that
/// it holds only scalars; every error is reported at its span.
pub fn scalarise(def: &mut ModelDef, raw: RawDef, overrides: &[(String, i64)]) -> syn::Result<()> {
    let mut errors = Errors::default();
    csv::expand_files(def, &mut errors);
    let (env, resized) = constants(def, &raw.consts, overrides, &mut errors);
    check_reserved(def, &mut errors);
    let decls = declarations(def, &env, &mut errors);
    errors.take()?;
    drop_resized_defaults(def, &resized, &decls);
    let s = Scalariser {
        env: &env,
        decls: &decls,
    };
    expand_vars(def, &s, &decls, &mut errors);
    expand_params(def, &s, &decls, &mut errors);
    expand_components(def, &s, &decls, &mut errors);
    let unrolled = unroll::unroll(raw.items, &s, &mut errors);
    for tag in &mut def.tags {
        for attr in &mut tag.attrs {
            match unroll::slot_inputs(attr, &s) {
                Ok(a) => *attr = a,
                Err(e) => errors.push(e),
            }
        }
    }
    def.equations = unrolled.equations;
    def.connects = unrolled.connects;
    def.whens = unrolled.whens;
    errors.take()
}

/// The constants' values in source order, `overrides` replacing defaults;
/// `size(P, d)` measures the array literal that parameter `P` defaults to.
/// Also the parameters that an overridden constant measures (resized by
/// the array a component is given).
fn constants(
    def: &mut ModelDef,
    written: &[(Ident, Expr)],
    overrides: &[(String, i64)],
    errors: &mut Errors,
) -> (Env, Vec<String>) {
    let mut resized = Vec::new();
    let mut env = Env::default();
    for p in &def.params {
        env.shape(&p.name.to_string(), consts::literal_shape(&p.default));
    }
    for (name, expr) in written {
        let key = name.to_string();
        if def.consts.iter().any(|c| c.name == key) {
            errors.at(
                name.span(),
                format!("the constant `{key}` is declared twice"),
            );
            continue;
        }
        let given = overrides.iter().find(|(n, _)| *n == key).map(|&(_, v)| v);
        if given.is_some() {
            resized.extend(consts::measured(expr));
        }
        let value = match given {
            Some(v) => v,
            None => match env.require(expr, &format!("the value of the constant `{key}`")) {
                Ok(v) => v,
                Err(e) => {
                    errors.push(e);
                    continue;
                }
            },
        };
        env.bind(&key, value);
        def.consts.push(ConstDecl {
            name: name.clone(),
            value,
            written: expr.clone(),
        });
    }
    (env, resized)
}

/// The default of a parameter that a component's array resized (`table`
/// of `const n = size(table, 1)`, given 4 rows where it defaults to 2)
/// no longer fits; it becomes a fill, never used, since the array given
/// sets every element.
fn drop_resized_defaults(def: &mut ModelDef, resized: &[String], decls: &Decls) {
    for p in &mut def.params {
        let name = p.name.to_string();
        if resized.contains(&name)
            && decls.arrays.get(&name).map(Vec::as_slice)
                != Some(&consts::literal_shape(&p.default))
        {
            p.default = syn::parse_quote_spanned!(p.name.span()=> 0.0);
        }
    }
}

/// The constants of `def`'s type `ty` that a component's modifications
/// change: those it gives (`N = 50`, each `(name, value)` in `given`) and
/// those that measure an array it gives (`const n = size(table, 1)` with
/// `table = [[..], ..]` in `arrays`), with their values; the others keep
/// their defaults.
pub fn overridden_constants(
    ty: &ModelDef,
    given: &[(String, i64)],
    arrays: &[(String, &Expr)],
) -> Vec<(String, i64)> {
    let mut env = Env::default();
    for (name, value) in arrays {
        env.shape(name, consts::literal_shape(value));
    }
    let mut out = Vec::new();
    for c in &ty.consts {
        let key = c.name.to_string();
        let value = match given.iter().find(|(n, _)| *n == key) {
            Some(&(_, v)) => v,
            None => env.eval(&c.written).unwrap_or(c.value),
        };
        env.bind(&key, value);
        if value != c.value || given.iter().any(|(n, _)| *n == key) {
            out.push((key, value));
        }
    }
    out
}

/// The value of the integer constant expression `e` written in `def`
/// (a modification that gives a constant of a component's type).
pub fn const_value(def: &ModelDef, e: &Expr) -> syn::Result<i64> {
    let mut env = Env::default();
    for c in &def.consts {
        env.bind(&c.name.to_string(), c.value);
    }
    env.require(e, "a constant of a component")
}

/// Declared names of the inner form of elements are refused.
fn check_reserved(def: &ModelDef, errors: &mut Errors) {
    let names = def
        .vars
        .iter()
        .map(|v| &v.name)
        .chain(def.params.iter().map(|p| &p.name))
        .chain(def.components.iter().map(|c| &c.name))
        .chain(def.consts.iter().map(|c| &c.name));
    for name in names {
        let text = name.to_string();
        if names::is_reserved(&text) {
            errors.at(
                name.span(),
                format!(
                    "`{text}` has the form the compiler gives to array elements (it reads `{}`); rename it",
                    demangle(&text)
                ),
            );
        }
    }
}

/// The sizes of every array declaration, and the scalar names.
fn declarations(def: &ModelDef, env: &Env, errors: &mut Errors) -> Decls {
    let mut decls = Decls::default();
    let all = def
        .vars
        .iter()
        .map(|v| (&v.name, &v.dims))
        .chain(def.params.iter().map(|p| (&p.name, &p.dims)))
        .chain(def.components.iter().map(|c| (&c.name, &c.dims)));
    for (name, dims) in all {
        if dims.is_empty() {
            decls.scalars.insert(name.to_string());
            continue;
        }
        let mut sizes = Vec::new();
        for d in dims {
            match env.require(d, &format!("the size of `{name}`")) {
                Ok(n) if n >= 1 => sizes.push(n as usize),
                Ok(n) => errors.spanned(
                    d,
                    format!("the size of `{name}` is {n}; an array has at least one element"),
                ),
                Err(e) => errors.push(e),
            }
        }
        if dims.len() > 2 {
            errors.spanned(
                &dims[2],
                format!(
                    "`{name}` has {} dimensions; arrays have one or two",
                    dims.len()
                ),
            );
        }
        decls.arrays.insert(name.to_string(), sizes);
    }
    decls
}

/// The value of a declaration's expression for each element of an array
/// of sizes `dims`: one value for all, or an array of those sizes.
fn per_element(s: &Scalariser, e: &Expr, dims: &[usize], what: &str) -> syn::Result<Vec<Expr>> {
    let n: usize = dims.iter().product();
    match s.value(e)? {
        Value::Scalar(x) => Ok(vec![x; n]),
        Value::Array(d, elems) if d == dims => Ok(elems),
        Value::Array(d, _) => Err(syn::Error::new_spanned(
            e,
            format!(
                "size mismatch: {what} has size {}, and `{}` has size {}",
                size_text(dims),
                shown(e),
                size_text(&d)
            ),
        )),
    }
}

fn expand_vars(def: &mut ModelDef, s: &Scalariser, decls: &Decls, errors: &mut Errors) {
    let mut out = Vec::with_capacity(def.vars.len());
    for v in std::mem::take(&mut def.vars) {
        let name = v.name.to_string();
        let dims = if v.dims.is_empty() {
            Vec::new()
        } else {
            decls.arrays[&name].clone()
        };
        let mut attrs: Vec<(Ident, Vec<Expr>)> = Vec::new();
        for a in &v.attrs {
            match per_element(s, &a.value, &dims, &format!("`{name}`")) {
                Ok(values) => attrs.push((a.key.clone(), values)),
                Err(e) => errors.push(e),
            }
        }
        if dims.is_empty() {
            let attrs = attrs
                .into_iter()
                .map(|(key, mut values)| VarAttr {
                    key,
                    value: values.pop().expect("one value"),
                })
                .collect();
            out.push(super::VarDecl { attrs, ..v });
            continue;
        }
        for (k, at) in index_tuples(&dims).iter().enumerate() {
            out.push(super::VarDecl {
                name: Ident::new(&mangle(&name, at), v.name.span()),
                dims: Vec::new(),
                kind: v.kind,
                discrete: v.discrete,
                unit: v.unit.clone(),
                attrs: attrs
                    .iter()
                    .map(|(key, values)| VarAttr {
                        key: key.clone(),
                        value: values[k].clone(),
                    })
                    .collect(),
            });
        }
    }
    def.vars = out;
}

fn expand_params(def: &mut ModelDef, s: &Scalariser, decls: &Decls, errors: &mut Errors) {
    let mut out = Vec::with_capacity(def.params.len());
    for p in std::mem::take(&mut def.params) {
        let name = p.name.to_string();
        if p.dims.is_empty() {
            match s.scalar(
                &p.default,
                &format!("the value of the scalar parameter `{name}`"),
            ) {
                Ok(default) => out.push(super::ParamDecl { default, ..p }),
                Err(e) => errors.push(e),
            }
            continue;
        }
        let dims = &decls.arrays[&name];
        match per_element(s, &p.default, dims, &format!("`{name}`")) {
            Ok(values) => {
                for (at, default) in index_tuples(dims).iter().zip(values) {
                    out.push(super::ParamDecl {
                        name: Ident::new(&mangle(&name, at), p.name.span()),
                        dims: Vec::new(),
                        default,
                        unit: p.unit.clone(),
                    });
                }
            }
            Err(e) => errors.push(e),
        }
    }
    def.params = out;
}

fn expand_components(def: &mut ModelDef, s: &Scalariser, decls: &Decls, errors: &mut Errors) {
    let mut out = Vec::with_capacity(def.components.len());
    for c in std::mem::take(&mut def.components) {
        let mut values = Vec::new();
        for m in &c.mods {
            match s.value(&m.value) {
                Ok(v) => values.push(v),
                Err(e) => errors.push(e),
            }
        }
        if values.len() != c.mods.len() {
            continue;
        }
        if c.dims.is_empty() {
            let mods = c
                .mods
                .iter()
                .zip(values)
                .map(|(m, v)| super::Modification {
                    value: v.into_expr(),
                    ..m.clone()
                })
                .collect();
            out.push(super::Component { mods, ..c });
            continue;
        }
        if c.dims.len() > 1 {
            errors.spanned(&c.dims[1], "an array of components has one dimension");
            continue;
        }
        let name = c.name.to_string();
        let n = decls.arrays[&name][0];
        for k in 0..n {
            // An array value of the array's size is distributed, one element
            // each (Modelica's rule); anything else is given to every element.
            let mods = c
                .mods
                .iter()
                .zip(&values)
                .map(|(m, v)| super::Modification {
                    value: match v.dims().first() {
                        Some(&len) if len == n => v.slice(k).into_expr(),
                        _ => v.clone().into_expr(),
                    },
                    ..m.clone()
                })
                .collect();
            out.push(super::Component {
                name: Ident::new(&mangle(&name, &[k + 1]), c.name.span()),
                ty: c.ty.clone(),
                mods,
                dims: Vec::new(),
                tokens: c.tokens.clone(),
            });
        }
    }
    def.components = out;
}

#[cfg(test)]
mod tests {
    use crate::syntax::ModelBlock;

    /// The flat model's equations as text, `lhs = rhs` each.
    fn equations(src: &str) -> Vec<String> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        flat.equations.iter().map(|e| e.text.clone()).collect()
    }

    fn error(src: &str) -> String {
        match syn::parse_str::<ModelBlock>(src) {
            Ok(_) => panic!("`{src}` compiled"),
            Err(e) => e
                .into_iter()
                .map(|e| super::demangle(&e.to_string()))
                .collect::<Vec<_>>()
                .join("\n"),
        }
    }

    #[test]
    fn a_for_equation_with_boundary_sections_unrolls() {
        let eqs = equations(
            "model Rod { const N = 3; param G = 2.0; var T[N](init = [1.0, 2.0, 3.0]);
             equations { for i in 1..=N {
                 if i == 1 { der(T[i]) = G * (T[i + 1] - T[i]); }
                 else if i == N { der(T[i]) = G * (T[i - 1] - T[i]); }
                 else { der(T[i]) = G * (T[i - 1] - 2 * T[i] + T[i + 1]); }
             } } }",
        );
        assert_eq!(
            eqs,
            [
                "der(T[1]) = G * (T[2] - T[1])",
                "der(T[2]) = G * (T[1] - 2 * T[2] + T[3])",
                "der(T[3]) = G * (T[2] - T[3])",
            ]
        );
    }

    #[test]
    fn whole_array_equations_are_element_wise_and_reductions_written_out() {
        let eqs = equations(
            "model M { const N = 2; param G[N] = 10.0; param C[N] = [1.0, 2.0];
             var T[N](init = 0.0), Q[N], s, m;
             equations {
                 der(T) = (Q - G .* T) ./ C;
                 Q = [1.0, 2.0 * s];
                 s = sum(T[1:N]) + product(T);
                 m = max(T .^ 2);
             } }",
        );
        assert_eq!(
            eqs,
            [
                "der(T[1]) = (Q[1] - G[1] * T[1]) / C[1]",
                "der(T[2]) = (Q[2] - G[2] * T[2]) / C[2]",
                "Q[1] = 1",
                "Q[2] = 2 * s",
                "s = T[1] + T[2] + T[1] * T[2]",
                "m = max(powi(T[1], 2), powi(T[2], 2))",
            ]
        );
    }

    #[test]
    fn star_of_a_matrix_is_the_matrix_product_and_dot_star_element_wise() {
        let eqs = equations(
            "model M { param A[2, 2] = [[1, 2], [3, 4]], B[2, 3] = 1.0, C[1, 2] = [[1, 0]], D = 0.5;
             var x[2](init = 1.0), y[3], z, w[2], P[2, 3], Q[2, 2], u;
             equations {
                 der(x) = A * x;
                 y = x * B;
                 z = (C * x + D * u)[1];
                 w = A .* A * x .* x;
                 P = (A + A) * B;
                 Q = A .* A;
                 u = sum(x .* x) + x[1] .* 2;
             } }",
        );
        assert_eq!(
            eqs,
            [
                "der(x[1]) = A[1,1] * x[1] + A[1,2] * x[2]",
                "der(x[2]) = A[2,1] * x[1] + A[2,2] * x[2]",
                "y[1] = x[1] * B[1,1] + x[2] * B[2,1]",
                "y[2] = x[1] * B[1,2] + x[2] * B[2,2]",
                "y[3] = x[1] * B[1,3] + x[2] * B[2,3]",
                "z = C[1,1] * x[1] + C[1,2] * x[2] + D * u",
                "w[1] = (A[1,1] * A[1,1] * x[1] + A[1,2] * A[1,2] * x[2]) * x[1]",
                "w[2] = (A[2,1] * A[2,1] * x[1] + A[2,2] * A[2,2] * x[2]) * x[2]",
                "P[1,1] = (A[1,1] + A[1,1]) * B[1,1] + (A[1,2] + A[1,2]) * B[2,1]",
                "P[1,2] = (A[1,1] + A[1,1]) * B[1,2] + (A[1,2] + A[1,2]) * B[2,2]",
                "P[1,3] = (A[1,1] + A[1,1]) * B[1,3] + (A[1,2] + A[1,2]) * B[2,3]",
                "P[2,1] = (A[2,1] + A[2,1]) * B[1,1] + (A[2,2] + A[2,2]) * B[2,1]",
                "P[2,2] = (A[2,1] + A[2,1]) * B[1,2] + (A[2,2] + A[2,2]) * B[2,2]",
                "P[2,3] = (A[2,1] + A[2,1]) * B[1,3] + (A[2,2] + A[2,2]) * B[2,3]",
                "Q[1,1] = A[1,1] * A[1,1]",
                "Q[1,2] = A[1,2] * A[1,2]",
                "Q[2,1] = A[2,1] * A[2,1]",
                "Q[2,2] = A[2,2] * A[2,2]",
                "u = x[1] * x[1] + x[2] * x[2] + x[1] * 2",
            ]
        );
        // `^` binds tighter than the product, as in Modelica.
        let eqs = equations(
            "model M { param A[2, 2] = 1.0; var x[2](init = 1.0);
             equations { der(x) = A * x ^ 2; } }",
        );
        assert_eq!(
            eqs[0],
            "der(x[1]) = A[1,1] * powi(x[1], 2) + A[1,2] * powi(x[2], 2)"
        );
        let with = |eq: &str| {
            error(&format!(
                "model M {{ param A[2, 3] = 1.0; var x[2], y[2], z[2, 3]; equations {{ {eq} }} }}"
            ))
        };
        assert_eq!(
            with("y = A * x;"),
            "size mismatch in the matrix product `A * x`: `A` has size [2, 3] and `x` has size [2], so the columns of the left (3) differ from the elements of the right (2); `.*` multiplies element by element"
        );
        assert_eq!(
            with("z = A * A;"),
            "size mismatch in the matrix product `A * A`: `A` has size [2, 3] and `A` has size [2, 3], so the columns of the left (3) differ from the rows of the right (2); `.*` multiplies element by element"
        );
        assert_eq!(
            with("z = A .* x;"),
            "size mismatch in the element-wise `A .* x`: an array of size [2, 3] and one of size [2]"
        );
    }

    #[test]
    fn declarations_expand_per_element() {
        let block: ModelBlock = syn::parse_str(
            "model M { const N = 1 + 2; param k[N] = [1.0, 2.0, 3.0], A[2, 2] = [[1, 2], [3, 4]];
             var x[N](init = k), y[2](start = 0.5);
             equations { der(x) = -x; y = [A[1, 2], A[2][1]]; } }",
        )
        .unwrap();
        let m = &block.models[0];
        let names = |v: Vec<String>| {
            v.into_iter()
                .map(|n| super::demangle(&n))
                .collect::<Vec<_>>()
        };
        assert_eq!(
            names(m.params.iter().map(|p| p.name.to_string()).collect()),
            [
                "k[1]", "k[2]", "k[3]", "A[1,1]", "A[1,2]", "A[2,1]", "A[2,2]"
            ]
        );
        assert_eq!(
            names(m.vars.iter().map(|v| v.name.to_string()).collect()),
            ["x[1]", "x[2]", "x[3]", "y[1]", "y[2]"]
        );
        assert_eq!(super::shown(&m.vars[1].attrs[0].value), "k__2");
        let block: ModelBlock = syn::parse_str(
            "model B { var x[2](init = 1.0); equations { der(x) = [x[2], -9.81];
               when x[1] < 0 { reinit(x[2], -0.8 * pre(x[2])); } } }",
        )
        .unwrap();
        let when = &block.models[0].whens[0];
        assert_eq!(super::shown(&when.cond), "x__1 < 0");
        assert_eq!(super::shown(&when.body[0].target), "x__2");
        assert_eq!(super::shown(&when.body[0].value), "- 0.8 * pre(x__2)");
        assert_eq!(m.consts[0].value, 3);
        let eqs = equations(
            "model M { param A[2, 2] = [[1, 2], [3, 4]]; var y[2];
             equations { y = [A[1, 2], A[2][1]]; } }",
        );
        assert_eq!(eqs, ["y[1] = A[1,2]", "y[2] = A[2,1]"]);
    }

    #[test]
    fn a_when_in_a_for_equation_is_one_clause_per_index() {
        let block: ModelBlock = syn::parse_str(
            "model Balls { const N = 3; param e = 0.8; var h[N](init = [1.0, 2.0, 3.0]), v[N](init = 0.0);
               discrete var n[N](init = 0.0);
               equations {
                 for i in 1..=N {
                   der(h[i]) = v[i]; der(v[i]) = -9.81;
                   when h[i] < 0 { reinit(v[i], -e * pre(v[i])); n[i] = pre(n[i]) + i; }
                   if i > 1 { when h[i] < h[i - 1] { n[i - 1] = 0; } }
                 }
                 when h[N] > 5 { reinit(h[N], 5.0); }
               } }",
        )
        .unwrap();
        let whens = &block.models[0].whens;
        let text = |e: &syn::Expr| super::demangle(&super::shown(e));
        let conds: Vec<String> = whens.iter().map(|w| text(&w.cond)).collect();
        assert_eq!(
            conds,
            [
                "h[1] < 0",
                "h[2] < 0",
                "h[2] < h[1]",
                "h[3] < 0",
                "h[3] < h[2]",
                "h[3] > 5"
            ]
        );
        let statements: Vec<Vec<String>> = whens
            .iter()
            .map(|w| {
                w.body
                    .iter()
                    .map(|st| format!("{} := {}", text(&st.target), text(&st.value)))
                    .collect()
            })
            .collect();
        assert_eq!(
            statements[0],
            ["v[1] := - e * pre(v[1])", "n[1] := pre(n[1]) + 1"]
        );
        assert_eq!(
            statements[3],
            ["v[3] := - e * pre(v[3])", "n[3] := pre(n[3]) + 3"]
        );
        assert_eq!(statements[4], ["n[2] := 0"]);
        assert_eq!(statements[5], ["h[3] := 5.0"]);
        let with = |eqs: &str| {
            error(&format!(
                "model M {{ const N = 3; param k = 1.0; var h[N], v[N]; discrete var n[N]; equations {{ {eqs} }} }}"
            ))
        };
        assert_eq!(
            with("for i in 1..=N { when h[i] < 0 { reinit(v[i + 1], 0.0); } }"),
            "index 4 of `v` is out of range 1..=3"
        );
        assert_eq!(
            with("for i in 0..=N - 1 { when h[i] < 0 { n[i + 1] = 1; } }"),
            "index 0 of `h` is out of range 1..=3"
        );
        assert!(
            with("for i in 1..=N { when h[k] < 0 { reinit(v[i], 0.0); } }")
                .starts_with("the index `k` of `h` is not constant"),
        );
        // Once per index value (rustc shows identical errors once).
        let whole = with("for i in 1..=N { when h < 0 { reinit(v[i], 0.0); } }");
        assert_eq!(whole.lines().count(), 3);
        assert_eq!(
            whole.lines().next().unwrap(),
            "`h < 0` is an array of size [3], used where a scalar is expected (the condition of `when`); take an element `x[i]` or a reduction such as `sum(..)`"
        );
        assert_eq!(
            error(
                "model M { var x[2]; initial equations { for i in 1..=2 { when x[i] > 1 { reinit(x[i], 0); } } } }"
            ),
            "a `when` clause belongs in `equations { }`, not in `initial equations { }`"
        );
    }

    #[test]
    fn component_arrays_and_connections_in_loops() {
        let block: ModelBlock = syn::parse_str(
            "model L { const N = 3;
               R: [Resistor(R = [1.0, 2.0, 3.0], T = 300.0); N];
               equations { for i in 1..=N - 1 { connect(R[i].n, R[i + 1].p); } connect(p, R[1].p); } }",
        )
        .unwrap();
        let m = &block.models[0];
        assert_eq!(m.components.len(), 3);
        assert_eq!(super::demangle(&m.components[2].name.to_string()), "R[3]");
        assert_eq!(super::shown(&m.components[1].mods[0].value), "2.0");
        assert_eq!(super::shown(&m.components[1].mods[1].value), "300.0");
        let ends: Vec<String> = m
            .connects
            .iter()
            .map(|c| {
                let ends: Vec<String> = c
                    .ends
                    .iter()
                    .map(|e| {
                        e.iter()
                            .map(|i| super::demangle(&i.to_string()))
                            .collect::<Vec<_>>()
                            .join(".")
                    })
                    .collect();
                ends.join(" ~ ")
            })
            .collect();
        assert_eq!(ends, ["R[1].n ~ R[2].p", "R[2].n ~ R[3].p", "p ~ R[1].p"]);
    }

    #[test]
    fn arrays_of_ports_connect_element_by_element() {
        let block: ModelBlock = syn::parse_str(
            "model Bus { const N = 2; P: [Pin; N]; R: [Resistor; N]; n: Pin;
               equations { connect(P, R.p); for k in 1..=N { connect(R[k].n, n); } } }",
        )
        .unwrap();
        let ends: Vec<String> = block.models[0]
            .connects
            .iter()
            .map(|c| {
                let ends: Vec<String> = c
                    .ends
                    .iter()
                    .map(|e| {
                        e.iter()
                            .map(|i| super::demangle(&i.to_string()))
                            .collect::<Vec<_>>()
                            .join(".")
                    })
                    .collect();
                ends.join(" ~ ")
            })
            .collect();
        assert_eq!(
            ends,
            ["P[1] ~ R[1].p", "P[2] ~ R[2].p", "R[1].n ~ n", "R[2].n ~ n"]
        );
        let err =
            error("model Bus { P: [Pin; 2]; R: [Resistor; 3]; equations { connect(P, R.p); } }");
        assert!(err.starts_with("size mismatch in `connect`"), "{err}");
    }

    #[test]
    fn errors_point_at_what_is_wrong() {
        let with = |eq: &str| {
            error(&format!(
                "model M {{ const N = 3; param k = 1.0; var x[N], y; equations {{ {eq} }} }}"
            ))
        };
        assert_eq!(with("y = x[4];"), "index 4 of `x` is out of range 1..=3");
        assert_eq!(
            with("for i in 1..=N { y = x[i + 1]; }"),
            "index 4 of `x` is out of range 1..=3"
        );
        assert!(with("x = [1.0, 2.0];").starts_with(
            "size mismatch: the left side `x` is an array of size [3] and the right side `[1.0, 2.0]` is an array of size [2]"
        ));
        assert!(with("y = x[2] + x[1:2] .* x;").starts_with("size mismatch in the element-wise"));
        assert!(with("y = x;").contains("the left side `y` is a scalar"));
        assert!(
            with("y = x[k];").starts_with("the index `k` of `x` is not constant"),
            "{}",
            with("y = x[k];")
        );
        assert_eq!(
            with("for i in 3..=1 { y = x[i]; }"),
            "the range `3..=1` is empty"
        );
        assert!(with("y = k[1];").starts_with("`k` is not an array"));
        assert!(with("y = sum(k);").starts_with("`sum` of one argument reduces an array"));
        // The dead branch of an `if` on a loop index is not checked.
        let block: ModelBlock = syn::parse_str(
            "model M { const N = 3; var x[N]; equations { for i in 1..=N {
               der(x[i]) = if i == N { 0.0 } else { x[i + 1] }; } } }",
        )
        .unwrap();
        assert_eq!(block.models[0].equations.len(), 3);
        let err = error("model M { param k[2] = 1.0; param p = k; }");
        assert!(
            err.starts_with("`k` is an array of size [2], used where a scalar is expected"),
            "{err}"
        );
        let err = error("model M { var x__2; }");
        assert!(
            err.contains("has the form the compiler gives to array elements"),
            "{err}"
        );
    }
}
