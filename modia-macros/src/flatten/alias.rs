//! Alias elimination: equations that only say two variables are equal (up
//! to sign) or that a variable is a constant, `a = b`, `a = -b`,
//! `a + b = 0`, `a = 2.5`, `a = p` (the bulk of what connections produce),
//! are removed before matching and their variables substituted, so the
//! generated code has no trivial copies. The removed variables are kept as
//! [`FlatAlias`]es, which the observer still computes.
//!
//! Equations are read after the substitutions found so far, so chains
//! collapse (`C.v = C.p.v - C.n.v` becomes an alias once `C.n.v = 0` is
//! known), and a sum whose terms cancel (`-R.i + R.i + ground.p.i = 0`)
//! is seen as what it is.

use super::flat::{FlatAlias, FlatModel};
use crate::symbolic::{BinOp, Expr};
use proc_macro2::{TokenStream, TokenTree};
use quote::ToTokens;
use std::collections::HashMap;

/// `model` without its alias equations and the variables they remove.
///
/// Of two aliased variables a state (one that appears differentiated) is
/// kept; two aliased states become one (`der` of the removed one is `±`
/// `der` of the kept one). A variable that an equation tagged
/// `#[replace_with_ann]` uses or names is never removed, and tagged
/// equations stay as they were written.
pub fn eliminate_aliases(mut model: FlatModel) -> FlatModel {
    let n = model.vars.len();
    let is_state = model.state_flags();
    let protected = protected(&model);
    let mut classes = Classes::new(n);
    let mut removed = vec![false; model.equations.len()];
    loop {
        let mut changed = false;
        for (e, eq) in model.equations.iter().enumerate() {
            if removed[e] || is_tagged(&eq.attrs) {
                continue;
            }
            let Some(alias) = linear(&eq.lhs, &eq.rhs, &mut classes).and_then(|l| l.alias()) else {
                continue;
            };
            let eligible = |v: usize| !protected[v];
            // Kept first: states, then variables with an `init`, then
            // shallower names, then earlier ones.
            let rank = |v: usize| {
                let var = &model.vars[v];
                (
                    !is_state[v],
                    var.init.is_none(),
                    var.name.matches('.').count(),
                    v,
                )
            };
            if classes.merge(alias, &eligible, &rank) {
                removed[e] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }

    // Renumber the remaining variables.
    let mut kept = 0;
    let new_index: Vec<Option<usize>> = (0..n)
        .map(|v| {
            classes.is_free_root(v).then(|| {
                kept += 1;
                kept - 1
            })
        })
        .collect();
    let subst = |e: &Expr, classes: &mut Classes| substitute(e, classes, &new_index);
    let mut equations = Vec::new();
    for (eq, gone) in std::mem::take(&mut model.equations)
        .into_iter()
        .zip(&removed)
    {
        if !gone {
            equations.push(crate::flatten::flat::FlatEquation {
                lhs: subst(&eq.lhs, &mut classes),
                rhs: subst(&eq.rhs, &mut classes),
                ..eq
            });
        }
    }
    let initial = std::mem::take(&mut model.initial)
        .into_iter()
        .map(|eq| crate::flatten::flat::FlatEquation {
            lhs: subst(&eq.lhs, &mut classes),
            rhs: subst(&eq.rhs, &mut classes),
            ..eq
        })
        .collect();
    let mut vars: Vec<Option<super::flat::FlatVar>> = std::mem::take(&mut model.vars)
        .into_iter()
        .map(Some)
        .collect();
    let mut aliases = Vec::new();
    // Attributes of a removed variable move to its representative.
    for v in 0..n {
        if new_index[v].is_some() {
            continue;
        }
        let var = vars[v].take().expect("visited once");
        let mut init = var.init.clone();
        if let (sign, Some(root)) = classes.find(v)
            && new_index[root].is_some()
        {
            let signed = |e: Expr| if sign < 0.0 { e.neg() } else { e };
            let target = vars[root].as_mut().expect("roots are kept");
            if target.start.is_none() {
                target.start = var.start.clone().map(signed);
            }
            if target.init.is_none() {
                target.init = init.take().map(signed);
            }
            if target.unit.is_none() {
                target.unit = var.unit.clone();
            }
        }
        aliases.push(FlatAlias {
            name: var.name,
            value: subst(&Expr::Var(v), &mut classes),
            init: init.map(|e| subst(&e, &mut classes)),
            unit: var.unit,
        });
    }
    let vars: Vec<super::flat::FlatVar> = vars.into_iter().flatten().collect();
    // An alias without a unit of its own reports its representative's.
    for alias in aliases.iter_mut().filter(|a| a.unit.is_none()) {
        let unsigned = match &alias.value {
            Expr::Neg(e) => &**e,
            e => e,
        };
        alias.unit = match unsigned {
            Expr::Var(k) => vars[*k].unit.clone(),
            Expr::Param(k) => model.params[*k].unit.clone(),
            _ => None,
        };
    }
    FlatModel {
        vars,
        equations,
        initial,
        aliases,
        connection_sets: Vec::new(),
        ..model
    }
}

/// Whether an equation carries `#[replace_with_ann(..)]`.
fn is_tagged(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| a.path().is_ident("replace_with_ann"))
}

/// Variables used by tagged equations or named in their attributes.
fn protected(model: &FlatModel) -> Vec<bool> {
    let by_name: HashMap<&str, usize> = model
        .vars
        .iter()
        .enumerate()
        .map(|(i, v)| (v.name.as_str(), i))
        .collect();
    let mut flags = vec![false; model.vars.len()];
    for eq in model.equations.iter().filter(|eq| is_tagged(&eq.attrs)) {
        for side in [&eq.lhs, &eq.rhs] {
            side.visit(&mut |e| {
                if let Expr::Var(v) | Expr::Der(v) = e {
                    flags[*v] = true;
                }
            });
        }
        for attr in &eq.attrs {
            for name in dotted_names(attr.meta.to_token_stream()) {
                if let Some(&v) = by_name.get(format!("{}{name}", eq.scope).as_str()) {
                    flags[v] = true;
                }
            }
        }
    }
    flags
}

/// Every `a` or `a.b.c` in `tokens`, groups included.
fn dotted_names(tokens: TokenStream) -> Vec<String> {
    let mut names = Vec::new();
    let mut current: Option<String> = None;
    let mut after_dot = false;
    for tt in tokens {
        match tt {
            TokenTree::Ident(i) => {
                match (&mut current, after_dot) {
                    (Some(name), true) => name.push_str(&format!(".{i}")),
                    _ => {
                        names.extend(current.take());
                        current = Some(i.to_string());
                    }
                }
                after_dot = false;
            }
            TokenTree::Punct(p) if p.as_char() == '.' && current.is_some() => after_dot = true,
            TokenTree::Group(g) => {
                names.extend(current.take());
                names.extend(dotted_names(g.stream()));
                after_dot = false;
            }
            _ => {
                names.extend(current.take());
                after_dot = false;
            }
        }
    }
    names.extend(current);
    names
}

/// What an alias equation says.
#[derive(Debug, PartialEq)]
enum Alias {
    /// `a = sign * b`.
    Vars { a: usize, sign: f64, b: usize },
    /// `a = value`, a constant or `±` a parameter.
    Known { a: usize, value: Expr },
}

/// `Σ coefficient · variable + numeric + Σ coefficient · parameter`,
/// variables as their current representatives.
#[derive(Default)]
struct Linear {
    vars: Vec<(usize, f64)>,
    numeric: f64,
    params: Vec<(usize, f64)>,
    /// Where each variable stands in `vars` once they are many (a node's
    /// current balance has one term per connected pin), likewise `params`.
    var_at: std::collections::HashMap<usize, usize>,
    param_at: std::collections::HashMap<usize, usize>,
}

impl Linear {
    fn add_var(&mut self, v: usize, c: f64) {
        add_term(&mut self.vars, &mut self.var_at, v, c);
    }

    fn add_param(&mut self, p: usize, c: f64) {
        add_term(&mut self.params, &mut self.param_at, p, c);
    }

    /// The alias that `self = 0` states, if it is one.
    fn alias(mut self) -> Option<Alias> {
        self.vars.retain(|&(_, c)| c != 0.0);
        self.params.retain(|&(_, c)| c != 0.0);
        let unit = |c: f64| c == 1.0 || c == -1.0;
        match (self.vars.as_slice(), self.params.as_slice()) {
            ([(a, ca), (b, cb)], []) if unit(*ca) && unit(*cb) && self.numeric == 0.0 => {
                Some(Alias::Vars {
                    a: *a,
                    sign: -cb / ca,
                    b: *b,
                })
            }
            ([(a, ca)], []) if unit(*ca) => Some(Alias::Known {
                a: *a,
                // `+ 0.0` turns `-0` into `0`.
                value: Expr::Const(-self.numeric / ca + 0.0),
            }),
            ([(a, ca)], [(p, cp)]) if unit(*ca) && unit(*cp) && self.numeric == 0.0 => {
                let value = Expr::Param(*p);
                Some(Alias::Known {
                    a: *a,
                    value: if -cp / ca < 0.0 { value.neg() } else { value },
                })
            }
            _ => None,
        }
    }
}

/// `lhs - rhs` as a linear form over the current representatives, if it is
/// a sum of variables, constants and parameters.
fn linear(lhs: &Expr, rhs: &Expr, classes: &mut Classes) -> Option<Linear> {
    let mut form = Linear::default();
    collect(lhs, 1.0, &mut form, classes)?;
    collect(rhs, -1.0, &mut form, classes)?;
    Some(form)
}

fn collect(e: &Expr, c: f64, form: &mut Linear, classes: &mut Classes) -> Option<()> {
    match e {
        Expr::Const(k) => form.numeric += c * k,
        Expr::Param(p) => form.add_param(*p, c),
        Expr::Var(v) => match classes.find(*v) {
            (sign, Some(root)) => form.add_var(root, c * sign),
            (sign, None) => collect(&classes.known_value(*v), c * sign, form, classes)?,
        },
        Expr::Neg(a) => collect(a, -c, form, classes)?,
        Expr::Bin(BinOp::Add, a, b) => {
            collect(a, c, form, classes)?;
            collect(b, c, form, classes)?;
        }
        Expr::Bin(BinOp::Sub, a, b) => {
            collect(a, c, form, classes)?;
            collect(b, -c, form, classes)?;
        }
        _ => return None,
    }
    Some(())
}

/// Adds `c` to the coefficient of `w` in `terms`: a short list is
/// searched, a long one indexed by `at` from then on.
fn add_term(
    terms: &mut Vec<(usize, f64)>,
    at: &mut std::collections::HashMap<usize, usize>,
    w: usize,
    c: f64,
) {
    if at.is_empty() && terms.len() < 16 {
        match terms.iter_mut().find(|(u, _)| *u == w) {
            Some(t) => t.1 += c,
            None => terms.push((w, c)),
        }
        return;
    }
    if at.is_empty() {
        at.extend(terms.iter().enumerate().map(|(k, &(u, _))| (u, k)));
    }
    match at.get(&w) {
        Some(&k) => terms[k].1 += c,
        None => {
            at.insert(w, terms.len());
            terms.push((w, c));
        }
    }
}

/// `e` with every variable replaced by its representative (renumbered by
/// `new_index`) or its known value, constants folded.
fn substitute(e: &Expr, classes: &mut Classes, new_index: &[Option<usize>]) -> Expr {
    let signed = |sign: f64, e: Expr| if sign < 0.0 { e.neg() } else { e };
    match e {
        Expr::Var(v) | Expr::Der(v) => {
            let der = matches!(e, Expr::Der(_));
            match classes.find(*v) {
                (sign, Some(root)) => {
                    let r = new_index[root].expect("free roots are kept");
                    signed(sign, if der { Expr::Der(r) } else { Expr::Var(r) })
                }
                (_, None) if der => Expr::Const(0.0),
                (sign, None) => signed(sign, classes.known_value(*v)),
            }
        }
        Expr::Const(_) | Expr::Time | Expr::Param(_) | Expr::Shared(_) => e.clone(),
        Expr::Neg(a) => substitute(a, classes, new_index).neg(),
        Expr::Bin(op, a, b) => Expr::bin(
            *op,
            substitute(a, classes, new_index),
            substitute(b, classes, new_index),
        ),
        Expr::Call(f, args) => Expr::Call(
            *f,
            args.iter()
                .map(|a| substitute(a, classes, new_index))
                .collect(),
        ),
        Expr::User(p, args) => Expr::User(
            p.clone(),
            args.iter()
                .map(|a| substitute(a, classes, new_index))
                .collect(),
        ),
        Expr::Powi(a, k) => Expr::Powi(Box::new(substitute(a, classes, new_index)), *k),
        Expr::If(c, a, b) => Expr::If(
            Box::new(substitute_cond(c, classes, new_index)),
            Box::new(substitute(a, classes, new_index)),
            Box::new(substitute(b, classes, new_index)),
        ),
    }
}

fn substitute_cond(
    c: &crate::symbolic::Cond,
    classes: &mut Classes,
    new_index: &[Option<usize>],
) -> crate::symbolic::Cond {
    use crate::symbolic::Cond;
    match c {
        Cond::Cmp(op, a, b) => Cond::Cmp(
            *op,
            substitute(a, classes, new_index),
            substitute(b, classes, new_index),
        ),
        Cond::And(a, b) => Cond::And(
            Box::new(substitute_cond(a, classes, new_index)),
            Box::new(substitute_cond(b, classes, new_index)),
        ),
        Cond::Or(a, b) => Cond::Or(
            Box::new(substitute_cond(a, classes, new_index)),
            Box::new(substitute_cond(b, classes, new_index)),
        ),
        Cond::Not(a) => Cond::Not(Box::new(substitute_cond(a, classes, new_index))),
    }
}

/// Signed union–find over variables: each variable is `sign ·` its parent;
/// a root may instead be known (a constant or `±` a parameter).
struct Classes {
    parent: Vec<(f64, usize)>,
    known: Vec<Option<Expr>>,
}

impl Classes {
    fn new(n: usize) -> Classes {
        Classes {
            parent: (0..n).map(|v| (1.0, v)).collect(),
            known: vec![None; n],
        }
    }

    /// `v = sign · root` with the root, or `(sign, None)` when `v = sign ·`
    /// a known value (see [`Classes::known_value`]).
    fn find(&mut self, v: usize) -> (f64, Option<usize>) {
        let (root, sign) = self.root(v);
        if self.known[root].is_some() {
            (sign, None)
        } else {
            (sign, Some(root))
        }
    }

    fn root(&mut self, v: usize) -> (usize, f64) {
        let (s, p) = self.parent[v];
        if p == v {
            return (v, 1.0);
        }
        let (root, s2) = self.root(p);
        self.parent[v] = (s * s2, root);
        (root, s * s2)
    }

    /// The known value of `v`'s root (so `v = sign · known_value`).
    fn known_value(&mut self, v: usize) -> Expr {
        let (root, _) = self.root(v);
        self.known[root].clone().expect("a known root")
    }

    /// Whether `v` stays a variable of the model.
    fn is_free_root(&mut self, v: usize) -> bool {
        self.parent[v].1 == v && self.known[v].is_none()
    }

    /// Records `alias` if it removes a variable; `false` if it is redundant
    /// or would remove a variable that must stay. Of two variables, the one
    /// with the smaller `rank` stays.
    fn merge(
        &mut self,
        alias: Alias,
        eligible: &impl Fn(usize) -> bool,
        rank: &impl Fn(usize) -> (bool, bool, usize, usize),
    ) -> bool {
        match alias {
            Alias::Known { a, value } => {
                // `a` is already a representative.
                if !eligible(a) || self.known[a].is_some() {
                    return false;
                }
                self.known[a] = Some(value);
                true
            }
            Alias::Vars { a, sign, b } => {
                if a == b {
                    return false;
                }
                let (keep, gone) = match (eligible(a), eligible(b)) {
                    (true, true) if rank(a) <= rank(b) => (a, b),
                    (true, true) | (true, false) => (b, a),
                    (false, true) => (a, b),
                    (false, false) => return false,
                };
                // `a = sign · b` and `b = sign · a` alike, as sign is ±1.
                self.parent[gone] = (sign, keep);
                true
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flatten::print::print_expr;

    /// Each alias as `name = value`, as the tests read them.
    fn describe_aliases(model: &FlatModel) -> Vec<String> {
        let vars: Vec<String> = model.vars.iter().map(|v| v.name.clone()).collect();
        let params: Vec<String> = model.params.iter().map(|p| p.name.clone()).collect();
        model
            .aliases
            .iter()
            .map(|a| format!("{} = {}", a.name, print_expr(&a.value, &vars, &params)))
            .collect()
    }

    use crate::syntax::ModelBlock;

    fn reduced(src: &str) -> FlatModel {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        eliminate_aliases(crate::flatten::flatten(&block.models[0]).unwrap())
    }

    fn texts(m: &FlatModel) -> Vec<String> {
        let vars: Vec<String> = m.vars.iter().map(|v| v.name.clone()).collect();
        let params: Vec<String> = m.params.iter().map(|p| p.name.clone()).collect();
        m.equations
            .iter()
            .map(|e| {
                format!(
                    "{} = {}",
                    print_expr(&e.lhs, &vars, &params),
                    print_expr(&e.rhs, &vars, &params)
                )
            })
            .collect()
    }

    #[test]
    fn every_form_of_alias_is_removed_and_chains_collapse() {
        let m = reduced(
            "model M { param k = 2; var x(init = 1), a, b, c, d, e, f;
             equations { der(x) = -c; a = x; b = -a; c + b = 0; d = 3; e = k; f - d = e - d + 0; } }",
        );
        assert_eq!(m.vars.iter().map(|v| &v.name).collect::<Vec<_>>(), ["x"]);
        assert_eq!(texts(&m), ["der(x) = -x"]);
        assert_eq!(
            describe_aliases(&m),
            ["a = x", "b = -x", "c = x", "d = 3", "e = k", "f = k"]
        );
    }

    #[test]
    fn a_sum_whose_terms_cancel_is_seen_through() {
        let m = reduced(
            "model M { var x(init = 1), i, j, g; equations { der(x) = i; j = -i; i + j + g = 0; i = x - 2 * x * x; } }",
        );
        assert_eq!(describe_aliases(&m), ["j = -i", "g = 0"]);
        assert_eq!(m.vars.len(), 2);
    }

    #[test]
    fn tagged_equations_and_redundant_aliases_stay_and_states_merge() {
        let m = reduced(
            "model M { var x(init = 1), y(init = 2), u, w, z;
             equations { der(x) = u; der(y) = -u; x = -y; #[replace_with_ann(s, inputs = [w])] u = z; w = x; z = w; } }",
        );
        // The tagged `u = z` and the variable `w` it names stay, so the
        // state `x` becomes `w`, and `y` is `-w`.
        assert_eq!(texts(&m), ["der(w) = u", "-der(w) = -u", "u = z", "z = w"]);
        assert_eq!(describe_aliases(&m), ["x = w", "y = -w"]);
        assert_eq!(
            m.vars[m.vars.iter().position(|v| v.name == "w").unwrap()].init,
            Some(Expr::Const(1.0))
        );
        // `y`'s init cannot move to `w` as well: it stays, to be checked.
        let inits: Vec<_> = m.aliases.iter().map(|a| a.init.clone()).collect();
        assert_eq!(inits, [None, Some(Expr::Const(2.0))]);
        let m = reduced("model M { var a, b; equations { a = b; b = a; } }");
        assert_eq!(texts(&m), ["a = a"]);
    }

    #[test]
    fn the_shallower_name_is_kept_and_attributes_move_to_it() {
        let m = reduced(
            "model M { var x(init = 0), a, b(start = 3); equations { der(x) = a; b = -a; a = 1 - x; } }",
        );
        assert_eq!(describe_aliases(&m), ["b = -a"]);
        assert_eq!(m.vars[1].start, Some(Expr::Const(-3.0)));
        assert_eq!(
            dotted_names(quote::quote!(s, inputs = [a.b, c])),
            ["s", "inputs", "a.b", "c"]
        );
    }
}
