//! Scalarisation of one expression: an expression over arrays becomes the
//! array of its elements' scalar expressions (row-major), with constant
//! indices folded into element names (`x[i + 1]` → `x__4` at `i = 3`),
//! element-wise arithmetic broadcast, and matrix products ([`super::matrix`])
//! and reductions (`sum`, `product`, `min`, `max`) written out.

use super::consts::{Env, NotConst, call_is};
use super::names::mangle;
use super::{matrix, shown, tokens};
use proc_macro2::Span;
use std::collections::{HashMap, HashSet};
use syn::spanned::Spanned;
use syn::{BinOp, Expr, Ident};

/// An expression after scalarisation.
#[derive(Clone, Debug)]
pub enum Value {
    /// A scalar expression.
    Scalar(Expr),
    /// An array: its sizes and its elements in row-major order.
    Array(Vec<usize>, Vec<Expr>),
}

impl Value {
    /// The sizes, empty for a scalar.
    pub fn dims(&self) -> &[usize] {
        match self {
            Value::Scalar(_) => &[],
            Value::Array(dims, _) => dims,
        }
    }

    /// The value as one expression: an array as a (nested) array literal.
    pub fn into_expr(self) -> Expr {
        match self {
            Value::Scalar(e) => e,
            Value::Array(dims, elems) => literal(&dims, &elems),
        }
    }

    /// Sub-array `k` along the first dimension (a scalar of a vector).
    pub fn slice(&self, k: usize) -> Value {
        match self {
            Value::Scalar(e) => Value::Scalar(e.clone()),
            Value::Array(dims, elems) if dims.len() == 1 => Value::Scalar(elems[k].clone()),
            Value::Array(dims, elems) => {
                let n: usize = dims[1..].iter().product();
                Value::Array(dims[1..].to_vec(), elems[k * n..(k + 1) * n].to_vec())
            }
        }
    }
}

/// A selection of sizes `dims` (none: one element) of `elems`.
fn shaped(dims: Vec<usize>, mut elems: Vec<Expr>) -> Value {
    if dims.is_empty() {
        Value::Scalar(elems.pop().expect("one element"))
    } else {
        Value::Array(dims, elems)
    }
}

/// `[..]` literal of `elems` with sizes `dims`.
fn literal(dims: &[usize], elems: &[Expr]) -> Expr {
    let n: usize = dims[1..].iter().product();
    let items = (0..dims[0]).map(|k| {
        if dims.len() == 1 {
            elems[k].clone()
        } else {
            literal(&dims[1..], &elems[k * n..(k + 1) * n])
        }
    });
    Expr::Array(syn::ExprArray {
        attrs: Vec::new(),
        bracket_token: Default::default(),
        elems: items.collect(),
    })
}

/// What the names of a definition are, for scalarisation.
#[derive(Default)]
pub struct Decls {
    /// Arrays (variables, parameters, components) and their sizes.
    pub arrays: HashMap<String, Vec<usize>>,
    /// Scalar variables, parameters and components, which take no index.
    pub scalars: HashSet<String>,
}

/// Scalarises expressions with the integers of `env` and the arrays of `decls`.
pub struct Scalariser<'a> {
    /// Constants and loop indices.
    pub env: &'a Env,
    /// The definition's declarations.
    pub decls: &'a Decls,
}

/// An integer literal for `v` at `span` (negative values parenthesised).
pub fn int_expr(v: i64, span: Span) -> Expr {
    let lit = Expr::Lit(syn::ExprLit {
        attrs: Vec::new(),
        lit: syn::Lit::Int(syn::LitInt::new(&v.unsigned_abs().to_string(), span)),
    });
    if v >= 0 {
        return lit;
    }
    paren(Expr::Unary(syn::ExprUnary {
        attrs: Vec::new(),
        op: syn::UnOp::Neg(syn::Token![-](span)),
        expr: Box::new(lit),
    }))
}

/// `(e)`.
pub(super) fn paren(e: Expr) -> Expr {
    Expr::Paren(syn::ExprParen {
        attrs: Vec::new(),
        paren_token: Default::default(),
        expr: Box::new(e),
    })
}

fn ident_expr(name: &str, span: Span) -> Expr {
    Expr::Path(syn::ExprPath {
        attrs: Vec::new(),
        qself: None,
        path: Ident::new(name, span).into(),
    })
}

/// The identifier of the last segment of a name expression, for indexing it.
fn last_name(e: &Expr) -> Option<&Ident> {
    match e {
        Expr::Path(p) if p.qself.is_none() => p.path.get_ident(),
        Expr::Field(f) => match &f.member {
            syn::Member::Named(i) => Some(i),
            syn::Member::Unnamed(_) => None,
        },
        _ => None,
    }
}

/// `e` with the last segment of its name replaced by `name`.
fn rename_last(e: &Expr, name: &str) -> Expr {
    match e {
        Expr::Field(f) => {
            let mut f = f.clone();
            f.member = syn::Member::Named(Ident::new(name, f.member.span()));
            Expr::Field(f)
        }
        other => ident_expr(name, other.span()),
    }
}

/// The element `at` (0-based per dimension) of an array of sizes `dims`
/// as a row-major offset.
fn offset(dims: &[usize], at: &[usize]) -> usize {
    dims.iter().zip(at).fold(0, |acc, (d, i)| acc * d + i)
}

/// Every index tuple (1-based) of an array of sizes `dims`, row-major.
pub fn index_tuples(dims: &[usize]) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new()];
    for &d in dims {
        out = out
            .into_iter()
            .flat_map(|t| {
                (1..=d).map(move |i| {
                    let mut t = t.clone();
                    t.push(i);
                    t
                })
            })
            .collect();
    }
    out
}

/// One index of an element access: a single position or a range.
enum Sel {
    At(usize),
    Range(Vec<usize>),
}

impl Scalariser<'_> {
    /// Whether scalarisation changes `e` at all: it names an array, a
    /// constant or a loop index, or indexes, reduces or writes an array.
    /// Scalar expressions pass through as they are (and cost no copy).
    pub fn changes(&self, e: &Expr) -> bool {
        crate::stack::deep(|| match e {
            Expr::Lit(_) => tokens::is_mark(e),
            Expr::Path(p) => p.path.get_ident().is_some_and(|i| {
                let name = i.to_string();
                self.env.get(&name).is_some() || self.decls.arrays.contains_key(&name)
            }),
            Expr::Field(f) => self.changes(&f.base),
            Expr::Paren(p) => self.changes(&p.expr),
            Expr::Group(g) => self.changes(&g.expr),
            Expr::Unary(u) => self.changes(&u.expr),
            Expr::Binary(b) => self.changes(&b.left) || self.changes(&b.right),
            Expr::Call(c) => {
                let reduces = ["sum", "product", "min", "max", "div"]
                    .iter()
                    .any(|r| call_is(c, r));
                reduces || c.args.iter().any(|a| self.changes(a))
            }
            Expr::If(i) => {
                self.changes(&i.cond)
                    || i.then_branch.stmts.iter().any(|s| match s {
                        syn::Stmt::Expr(x, None) => self.changes(x),
                        _ => true,
                    })
                    || i.else_branch.as_ref().is_some_and(|(_, x)| self.changes(x))
            }
            Expr::Block(b) => b.block.stmts.iter().any(|s| match s {
                syn::Stmt::Expr(x, None) => self.changes(x),
                _ => true,
            }),
            _ => true,
        })
    }

    /// `e`, which must be a scalar; `what` says where it stands.
    pub fn scalar(&self, e: &Expr, what: &str) -> syn::Result<Expr> {
        match self.value(e)? {
            Value::Scalar(s) => Ok(s),
            Value::Array(dims, _) => Err(syn::Error::new_spanned(
                e,
                format!(
                    "`{}` is an array of size {}, used where a scalar is expected ({what}); take an element `x[i]` or a reduction such as `sum(..)`",
                    shown(e),
                    size_text(&dims)
                ),
            )),
        }
    }

    /// The scalarised value of `e`.
    pub fn value(&self, e: &Expr) -> syn::Result<Value> {
        crate::stack::deep(|| self.value_one(e))
    }

    fn value_one(&self, e: &Expr) -> syn::Result<Value> {
        match e {
            Expr::Path(p) if p.qself.is_none() && p.path.get_ident().is_some() => {
                let ident = p.path.get_ident().expect("checked");
                let name = ident.to_string();
                if let Some(v) = self.env.get(&name) {
                    return Ok(Value::Scalar(int_expr(v, ident.span())));
                }
                match self.decls.arrays.get(&name) {
                    Some(dims) => Ok(Value::Array(
                        dims.clone(),
                        index_tuples(dims)
                            .iter()
                            .map(|t| ident_expr(&mangle(&name, t), ident.span()))
                            .collect(),
                    )),
                    None => Ok(Value::Scalar(e.clone())),
                }
            }
            Expr::Field(f) => {
                let base = self.value(&f.base)?;
                Ok(self.map1(base, |b| {
                    Expr::Field(syn::ExprField {
                        attrs: f.attrs.clone(),
                        base: Box::new(b),
                        dot_token: f.dot_token,
                        member: f.member.clone(),
                    })
                }))
            }
            Expr::Index(ix) => self.index(ix),
            Expr::Paren(p) => {
                let inner = self.value(&p.expr)?;
                Ok(self.map1(inner, |x| {
                    Expr::Paren(syn::ExprParen {
                        attrs: p.attrs.clone(),
                        paren_token: p.paren_token,
                        expr: Box::new(x),
                    })
                }))
            }
            Expr::Group(g) => self.value(&g.expr),
            Expr::Unary(u) => {
                let inner = self.value(&u.expr)?;
                Ok(self.map1(inner, |x| {
                    Expr::Unary(syn::ExprUnary {
                        attrs: u.attrs.clone(),
                        op: u.op,
                        expr: Box::new(x),
                    })
                }))
            }
            Expr::Binary(b) => self.binary(e, b),
            Expr::Call(c) => self.call(e, c),
            Expr::If(i) => self.if_expr(e, i),
            Expr::Block(b) => self.block(e, &b.block),
            Expr::Array(a) => self.array_literal(e, a),
            Expr::Range(_) => {
                let values = self.env.range(e, "a range used as an array")?;
                if values.is_empty() {
                    return Err(empty_range(e));
                }
                Ok(Value::Array(
                    vec![values.len()],
                    values.iter().map(|&v| int_expr(v, e.span())).collect(),
                ))
            }
            Expr::Lit(_) if tokens::is_mark(e) => Err(syn::Error::new_spanned(
                e,
                "`.*` multiplies two operands element by element: `a .* b`",
            )),
            _ => Ok(Value::Scalar(e.clone())),
        }
    }

    /// `a op b`: element by element, or the matrix product for `*` with a
    /// matrix on one side (`.*` stays element-wise). A `^` that Rust read
    /// in its own precedence is read again in Modelica's first, so that
    /// `A * x ^ 2` multiplies `A` by `x ^ 2`.
    fn binary(&self, e: &Expr, b: &syn::ExprBinary) -> syn::Result<Value> {
        if matches!(b.op, BinOp::BitXor(_))
            && let Some(read) = crate::syntax::reassociate(e)?
        {
            return self.value(&read);
        }
        let marked = match b.op {
            BinOp::Mul(_) => tokens::element_wise(&b.left),
            _ => None,
        };
        let left = marked.unwrap_or(&b.left);
        let (l, r) = (self.value(left)?, self.value(&b.right)?);
        if matches!(b.op, BinOp::Mul(_))
            && marked.is_none()
            && let Some(product) = matrix::product(e, (left, &l), (&b.right, &r))
        {
            return product;
        }
        self.zip(e, vec![l, r], |mut args| {
            let right = Box::new(args.pop().expect("two"));
            let left = Box::new(args.pop().expect("two"));
            Expr::Binary(syn::ExprBinary {
                attrs: b.attrs.clone(),
                left,
                op: b.op,
                right,
            })
        })
    }

    /// Applies `f` to the scalar or to every element.
    fn map1(&self, v: Value, f: impl Fn(Expr) -> Expr) -> Value {
        match v {
            Value::Scalar(s) => Value::Scalar(f(s)),
            Value::Array(dims, elems) => Value::Array(dims, elems.into_iter().map(f).collect()),
        }
    }

    /// Applies `f` element by element to `args`, scalars broadcast; the
    /// arrays among them must have one size.
    fn zip(&self, e: &Expr, args: Vec<Value>, f: impl Fn(Vec<Expr>) -> Expr) -> syn::Result<Value> {
        let mut dims: Option<&[usize]> = None;
        for a in &args {
            if let Value::Array(d, _) = a {
                match dims {
                    Some(seen) if seen != d.as_slice() => {
                        return Err(syn::Error::new_spanned(
                            e,
                            format!(
                                "size mismatch in the element-wise `{}`: an array of size {} and one of size {}",
                                shown(e),
                                size_text(seen),
                                size_text(d)
                            ),
                        ));
                    }
                    _ => dims = Some(d),
                }
            }
        }
        let Some(dims) = dims.map(<[usize]>::to_vec) else {
            let scalars = args.into_iter().map(Value::into_expr).collect();
            return Ok(Value::Scalar(f(scalars)));
        };
        let n: usize = dims.iter().product();
        let elems = (0..n)
            .map(|k| {
                f(args
                    .iter()
                    .map(|a| match a {
                        Value::Scalar(s) => s.clone(),
                        Value::Array(_, elems) => elems[k].clone(),
                    })
                    .collect())
            })
            .collect();
        Ok(Value::Array(dims, elems))
    }

    fn index(&self, ix: &syn::ExprIndex) -> syn::Result<Value> {
        let written: Vec<&Expr> = match &*ix.index {
            Expr::Tuple(t) => t.elems.iter().collect(),
            other => vec![other],
        };
        // An array of this definition by name: only the selected elements
        // are named (`x[i]` in a loop costs one name, not `N`).
        if let Expr::Path(p) = &*ix.expr
            && let Some(ident) = p.path.get_ident()
            && self.env.get(&ident.to_string()).is_none()
            && let Some(dims) = self.decls.arrays.get(&ident.to_string())
        {
            let name = ident.to_string();
            let (out_dims, picked) = self.select(ix, dims, &written)?;
            let elems = picked
                .iter()
                .map(|at| {
                    let at: Vec<usize> = at.iter().map(|i| i + 1).collect();
                    ident_expr(&mangle(&name, &at), ident.span())
                })
                .collect();
            return Ok(shaped(out_dims, elems));
        }
        match self.value(&ix.expr)? {
            Value::Array(dims, elems) => {
                let (out_dims, picked) = self.select(ix, &dims, &written)?;
                let chosen = picked
                    .iter()
                    .map(|at| elems[offset(&dims, at)].clone())
                    .collect();
                Ok(shaped(out_dims, chosen))
            }
            Value::Scalar(s) => {
                // An array this definition does not declare (a component's,
                // a base model's): its element by name, checked later.
                let Some(name) = last_name(&s) else {
                    return Err(syn::Error::new_spanned(
                        ix,
                        format!("`{}` is not an array and takes no index", shown(&ix.expr)),
                    ));
                };
                let local = matches!(&*ix.expr, Expr::Path(_));
                if local && self.decls.scalars.contains(&name.to_string()) {
                    return Err(syn::Error::new_spanned(
                        ix,
                        format!("`{name}` is not an array and takes no index"),
                    ));
                }
                let mut at = Vec::new();
                for w in &written {
                    let i = self.env.require(
                        w,
                        &format!("an index of `{name}` declared in another model"),
                    )?;
                    if i < 1 {
                        return Err(syn::Error::new_spanned(
                            w,
                            format!("index {i} of `{name}` is out of range: indices start at 1"),
                        ));
                    }
                    at.push(i as usize);
                }
                Ok(Value::Scalar(rename_last(
                    &s,
                    &mangle(&name.to_string(), &at),
                )))
            }
        }
    }

    /// The elements of an array of sizes `dims` at the written indices:
    /// the sizes of the selection (none for one element) and the index
    /// tuples (0-based) of its elements, row-major.
    fn select(
        &self,
        ix: &syn::ExprIndex,
        dims: &[usize],
        written: &[&Expr],
    ) -> syn::Result<(Vec<usize>, Vec<Vec<usize>>)> {
        let name = shown(&ix.expr);
        if written.len() > dims.len() {
            return Err(syn::Error::new_spanned(
                ix,
                format!(
                    "`{name}` has {} dimension(s) and takes at most {} index(es), not {}",
                    dims.len(),
                    dims.len(),
                    written.len()
                ),
            ));
        }
        let mut sels = Vec::new();
        for (d, w) in dims.iter().zip(written) {
            let check = |i: i64, at: &Expr| {
                if i < 1 || i as usize > *d {
                    Err(syn::Error::new_spanned(
                        at,
                        format!("index {i} of `{name}` is out of range 1..={d}"),
                    ))
                } else {
                    Ok(i as usize - 1)
                }
            };
            match w {
                Expr::Range(_) => {
                    let values = self.env.range(w, &format!("an index range of `{name}`"))?;
                    if values.is_empty() {
                        return Err(empty_range(w));
                    }
                    sels.push(Sel::Range(
                        values
                            .iter()
                            .map(|&i| check(i, w))
                            .collect::<syn::Result<_>>()?,
                    ));
                }
                _ => match self.env.eval(w) {
                    Ok(i) => sels.push(Sel::At(check(i, w)?)),
                    Err(NotConst::Error(err)) => return Err(err),
                    Err(NotConst::Symbolic) => {
                        return Err(syn::Error::new_spanned(
                            w,
                            format!(
                                "the index `{}` of `{name}` is not constant: indices are integer expressions of literals, `const` names and loop indices",
                                shown(w)
                            ),
                        ));
                    }
                },
            }
        }
        // Missing trailing indices take the whole dimension.
        for &d in &dims[written.len()..] {
            sels.push(Sel::Range((0..d).collect()));
        }
        let mut picked: Vec<Vec<usize>> = vec![Vec::new()];
        let mut out_dims = Vec::new();
        for sel in &sels {
            let options: Vec<usize> = match sel {
                Sel::At(i) => vec![*i],
                Sel::Range(r) => {
                    out_dims.push(r.len());
                    r.clone()
                }
            };
            picked = picked
                .into_iter()
                .flat_map(|p| {
                    options.iter().map(move |&i| {
                        let mut p = p.clone();
                        p.push(i);
                        p
                    })
                })
                .collect();
        }
        Ok((out_dims, picked))
    }

    fn call(&self, e: &Expr, c: &syn::ExprCall) -> syn::Result<Value> {
        let reduction = ["sum", "product", "min", "max"]
            .into_iter()
            .find(|r| call_is(c, r) && c.args.len() == 1);
        if let Some(r) = reduction {
            return match self.value(&c.args[0])? {
                Value::Array(_, elems) => Ok(Value::Scalar(paren(reduce(r, &c.func, elems)))),
                Value::Scalar(_) => Err(syn::Error::new_spanned(
                    e,
                    format!(
                        "`{r}` of one argument reduces an array (`{r}(x)`, `{r}(x[2:N])`), and `{}` is a scalar",
                        shown(&c.args[0])
                    ),
                )),
            };
        }
        if call_is(c, "div")
            && c.args.len() == 2
            && let Ok(v) = self.env.eval(e)
        {
            return Ok(Value::Scalar(int_expr(v, e.span())));
        }
        let args = c
            .args
            .iter()
            .map(|a| self.value(a))
            .collect::<syn::Result<Vec<_>>>()?;
        self.zip(e, args, |args| {
            Expr::Call(syn::ExprCall {
                attrs: c.attrs.clone(),
                func: c.func.clone(),
                paren_token: c.paren_token,
                args: args.into_iter().collect(),
            })
        })
    }

    /// The value of a block `{ e }` (a branch of an `if`).
    fn block(&self, e: &Expr, block: &syn::Block) -> syn::Result<Value> {
        match block.stmts.as_slice() {
            [syn::Stmt::Expr(inner, None)] => self.value(inner),
            _ => Ok(Value::Scalar(e.clone())),
        }
    }

    fn if_expr(&self, e: &Expr, i: &syn::ExprIf) -> syn::Result<Value> {
        let otherwise = i.else_branch.as_ref().map(|(_, e)| &**e);
        // On constants and loop indices: decided now, the other branch unread.
        if let Some(holds) = self.env.condition(&i.cond)? {
            return match (holds, otherwise) {
                (true, _) => self.block(e, &i.then_branch),
                (false, Some(other)) => self.value(other),
                (false, None) => Ok(Value::Scalar(e.clone())),
            };
        }
        let Some(other) = otherwise else {
            return Ok(Value::Scalar(e.clone()));
        };
        let args = vec![
            self.value(&i.cond)?,
            self.block(e, &i.then_branch)?,
            self.value(other)?,
        ];
        self.zip(e, args, |mut args| {
            let other = args.pop().expect("three");
            let then = args.pop().expect("three");
            let cond = args.pop().expect("three");
            Expr::If(syn::ExprIf {
                attrs: i.attrs.clone(),
                if_token: i.if_token,
                cond: Box::new(cond),
                then_branch: block_of(then),
                else_branch: Some((
                    Default::default(),
                    Box::new(Expr::Block(syn::ExprBlock {
                        attrs: Vec::new(),
                        label: None,
                        block: block_of(other),
                    })),
                )),
            })
        })
    }

    fn array_literal(&self, e: &Expr, a: &syn::ExprArray) -> syn::Result<Value> {
        let items = a
            .elems
            .iter()
            .map(|x| self.value(x))
            .collect::<syn::Result<Vec<_>>>()?;
        let Some(first) = items.first() else {
            return Err(syn::Error::new_spanned(
                e,
                "an array literal needs at least one element",
            ));
        };
        let inner = first.dims().to_vec();
        if let Some(odd) = items.iter().find(|v| v.dims() != inner.as_slice()) {
            return Err(syn::Error::new_spanned(
                e,
                format!(
                    "the elements of `{}` differ in size: {} and {}",
                    shown(e),
                    size_text(&inner),
                    size_text(odd.dims())
                ),
            ));
        }
        let mut dims = vec![items.len()];
        dims.extend(&inner);
        let elems = items
            .into_iter()
            .flat_map(|v| match v {
                Value::Scalar(s) => vec![s],
                Value::Array(_, elems) => elems,
            })
            .collect();
        Ok(Value::Array(dims, elems))
    }
}

/// `e` ready to be an operand: names, numbers and calls as they are,
/// anything else parenthesised.
pub(super) fn operand(e: Expr) -> Expr {
    match e {
        Expr::Path(_) | Expr::Lit(_) | Expr::Call(_) | Expr::Field(_) | Expr::Paren(_) => e,
        other => paren(other),
    }
}

/// `{ e }`.
fn block_of(e: Expr) -> syn::Block {
    syn::Block {
        brace_token: Default::default(),
        stmts: vec![syn::Stmt::Expr(e, None)],
    }
}

/// The reduction `r` of `elems`: a sum or product written left to right
/// (as a written sum parses) with the span of `func`, `min`/`max` as a
/// balanced tree of calls of `func`.
pub(super) fn reduce(r: &str, func: &Expr, mut elems: Vec<Expr>) -> Expr {
    let op = |span| match r {
        "sum" => syn::BinOp::Add(syn::Token![+](span)),
        _ => syn::BinOp::Mul(syn::Token![*](span)),
    };
    if r == "sum" || r == "product" {
        let span = func.span();
        let mut iter = elems.into_iter();
        let first = iter.next().expect("arrays are not empty");
        return iter.fold(first, |acc, x| {
            Expr::Binary(syn::ExprBinary {
                attrs: Vec::new(),
                left: Box::new(acc),
                op: op(span),
                right: Box::new(operand(x)),
            })
        });
    }
    while elems.len() > 1 {
        let mut next = Vec::with_capacity(elems.len().div_ceil(2));
        let mut iter = elems.into_iter();
        while let Some(a) = iter.next() {
            next.push(match iter.next() {
                Some(b) => Expr::Call(syn::ExprCall {
                    attrs: Vec::new(),
                    func: Box::new(func.clone()),
                    paren_token: Default::default(),
                    args: [a, b].into_iter().collect(),
                }),
                None => a,
            });
        }
        elems = next;
    }
    elems.pop().expect("arrays are not empty")
}

/// `[3]`, `[2, 3]` as a size is shown, or `scalar`.
pub fn size_text(dims: &[usize]) -> String {
    let shown: Vec<String> = dims.iter().map(usize::to_string).collect();
    format!("[{}]", shown.join(", "))
}

/// The error for a range without indices.
pub fn empty_range(e: &Expr) -> syn::Error {
    syn::Error::new_spanned(e, format!("the range `{}` is empty", shown(e)))
}
