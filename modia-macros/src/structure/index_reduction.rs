//! Index reduction of a flat model: Pantelides' algorithm chooses the
//! equations to differentiate, [`time_derivative`] differentiates them,
//! dummy derivatives choose the states, and the result is again a flat
//! model (of index 1) whose `der(x)` are exactly the chosen states'
//! derivatives; the dummy derivatives are ordinary variables `der(y)`.

use super::matching::maximum_matching;
use super::pantelides::pantelides;
use super::state_selection::dummy_derivatives;
use crate::flatten::FlatModel;
use crate::symbolic::{Expr, time_derivative};
use quote::ToTokens;

/// A model after index reduction.
#[derive(Debug)]
pub struct IndexReduced {
    /// The original equations (same indices) followed by the derivatives
    /// that were added; the original variables followed by the dummy
    /// derivatives.
    pub model: FlatModel,
    /// `derivative_of[e]`: for an added equation, the one it differentiates.
    pub derivative_of: Vec<Option<usize>>,
    /// The names of the dummy derivatives.
    pub dummies: Vec<String>,
}

/// Reduces the index of `model`, or `Ok(None)` if Pantelides' algorithm
/// finds nothing to differentiate or the system is structurally singular
/// (the caller then reports the matching's errors). Errors: an equation to
/// differentiate calls a user function without a derivative rule; state
/// selection would make a derivative itself a state.
pub fn reduce_index(model: &FlatModel) -> syn::Result<Option<IndexReduced>> {
    let n = model.vars.len();
    if structurally_singular(model) {
        return Ok(None);
    }
    // Augmented variables: the model's, then one per `der(v)` used.
    let mut a: Vec<Option<usize>> = vec![None; n];
    let is_state = model.state_flags();
    for v in 0..n {
        if is_state[v] {
            a[v] = Some(a.len());
            a.push(None);
        }
    }
    let to_aug = |e: &Expr| -> Expr {
        map_leaves(e, &|l| match l {
            Expr::Der(v) => Expr::Var(a[*v].expect("a state has a derivative")),
            other => other.clone(),
        })
    };
    let mut eqs: Vec<(Expr, Expr)> = model
        .equations
        .iter()
        .map(|eq| (to_aug(&eq.lhs), to_aug(&eq.rhs)))
        .collect();
    let incidence: Vec<Vec<usize>> = eqs.iter().map(|(l, r)| vars_of(&[l, r])).collect();
    let n_eq = eqs.len();
    let Some(reduced) = pantelides(&incidence, &a, 10 * n_eq + 20) else {
        return Ok(None);
    };
    if reduced.b.iter().all(Option::is_none) {
        return Ok(None);
    }
    // Differentiate in order of creation: an equation's source comes first.
    let mut source = vec![None; reduced.b.len()];
    let mut root = (0..reduced.b.len()).collect::<Vec<usize>>();
    for (l, m) in reduced.b.iter().enumerate() {
        if let Some(m) = *m {
            source[m] = Some(l);
        }
    }
    for m in n_eq..reduced.incidence.len() {
        let l = source[m].expect("every added equation differentiates one");
        root[m] = root[l];
        let leaf = |e: &Expr| match e {
            Expr::Var(k) => Expr::Var(reduced.a[*k].expect("Pantelides differentiated it")),
            _ => unreachable!("augmented equations have no der()"),
        };
        let (lhs, rhs) = &eqs[l];
        let derived = time_derivative(lhs, &leaf, &model.derivatives)
            .and_then(|l| Ok((l, time_derivative(rhs, &leaf, &model.derivatives)?)));
        match derived {
            Ok(pair) => eqs.push(pair),
            Err(path) => {
                let eq = &model.equations[root[m]];
                let f = path.to_token_stream().to_string().replace(' ', "");
                return Err(syn::Error::new_spanned(
                    &eq.tokens,
                    format!(
                        "index reduction must differentiate `{}` with respect to time, but it calls the user function `{f}`, which has no derivative rule; declare one in the `model!` block (`derivative {f}(a, ..) = [∂{f}/∂a, ..];`, one partial derivative per argument) or write the constraint with built-in functions",
                        eq.text
                    ),
                ));
            }
        }
    }
    // Names and preferences of the augmented variables.
    let n_aug = reduced.a.len();
    let mut pred = vec![None; n_aug];
    for (u, d) in reduced.a.iter().enumerate() {
        if let Some(d) = *d {
            pred[d] = Some(u);
        }
    }
    let base = |mut v: usize| {
        while let Some(u) = pred[v] {
            v = u;
        }
        v
    };
    let name = |v: usize| {
        let mut name = model.vars[base(v)].name.clone();
        let mut k = v;
        while let Some(u) = pred[k] {
            name = format!("der({name})");
            k = u;
        }
        name
    };
    let keep: Vec<bool> = (0..n_aug)
        .map(|v| model.vars[base(v)].init.is_some())
        .collect();
    let Some(dummy) = dummy_derivatives(&reduced, n_eq, &keep) else {
        return Ok(None);
    };
    let state = |v: usize| reduced.a[v].is_some_and(|d| !dummy[d]);
    if let Some(v) = (n..n_aug).find(|&v| state(v)) {
        return Err(syn::Error::new(
            model.vars[base(v)].span,
            format!(
                "state selection would make `{}` a state of model `{}`; give `init` values to the variables that should be states instead",
                name(v),
                model.name
            ),
        ));
    }
    // The reduced model's variables: the model's, then the dummy derivatives.
    let mut vars = model.vars.clone();
    let mut index = vec![None; n_aug];
    let mut dummies = Vec::new();
    for v in n..n_aug {
        if dummy[v] {
            index[v] = Some(vars.len());
            dummies.push(name(v));
            let mut var = model.vars[base(v)].clone();
            (var.name, var.init, var.start) = (name(v), None, None);
            vars.push(var);
        }
    }
    let back = |e: &Expr| {
        map_leaves(e, &|l| match l {
            Expr::Var(k) if *k < n => Expr::Var(*k),
            Expr::Var(k) => match index[*k] {
                Some(i) => Expr::Var(i),
                None => Expr::Der(pred[*k].expect("a derivative")),
            },
            other => other.clone(),
        })
    };
    let mut reduced_model = FlatModel {
        vars,
        equations: Vec::new(),
        ..model.clone()
    };
    let equations = eqs
        .iter()
        .enumerate()
        .map(|(m, (l, r))| {
            let (lhs, rhs) = (back(l), back(r));
            let original = &model.equations[root[m]];
            let mut eq = original.clone();
            eq.text = format!(
                "{} = {}",
                reduced_model.print(&lhs),
                reduced_model.print(&rhs)
            );
            (eq.lhs, eq.rhs) = (lhs, rhs);
            if m >= n_eq {
                eq.attrs.clear();
            }
            eq
        })
        .collect();
    reduced_model.equations = equations;
    Ok(Some(IndexReduced {
        model: reduced_model,
        derivative_of: source,
        dummies,
    }))
}

/// Whether no differentiation can make `model` solvable: Pantelides'
/// algorithm terminates if and only if the equations can be matched to
/// the variables with a variable and its derivatives counted as one
/// (Pantelides 1988); otherwise it would differentiate for ever.
fn structurally_singular(model: &FlatModel) -> bool {
    let merged: Vec<Vec<usize>> = model
        .equations
        .iter()
        .map(|eq| {
            let base = |e: &Expr| {
                map_leaves(e, &|leaf| match leaf {
                    Expr::Der(v) => Expr::Var(*v),
                    other => other.clone(),
                })
            };
            vars_of(&[&base(&eq.lhs), &base(&eq.rhs)])
        })
        .collect();
    let matching = maximum_matching(&merged, model.vars.len());
    matching.equation_to_unknown.iter().any(Option::is_none)
}

/// `e` with every variable and derivative leaf replaced by `f(leaf)`.
fn map_leaves(e: &Expr, f: &impl Fn(&Expr) -> Expr) -> Expr {
    let r = |e: &Expr| Box::new(map_leaves(e, f));
    crate::stack::deep(|| match e {
        Expr::Var(_) | Expr::Der(_) => f(e),
        Expr::Const(_) | Expr::Time | Expr::Param(_) | Expr::Shared(_) => e.clone(),
        Expr::Neg(a) => Expr::Neg(r(a)),
        Expr::Bin(op, a, b) => Expr::Bin(*op, r(a), r(b)),
        Expr::Powi(a, n) => Expr::Powi(r(a), *n),
        Expr::Call(g, args) => Expr::Call(*g, args.iter().map(|a| map_leaves(a, f)).collect()),
        Expr::User(p, args) => {
            Expr::User(p.clone(), args.iter().map(|a| map_leaves(a, f)).collect())
        }
        Expr::If(c, a, b) => Expr::If(Box::new(map_cond(c, f)), r(a), r(b)),
    })
}

fn map_cond(c: &crate::symbolic::Cond, f: &impl Fn(&Expr) -> Expr) -> crate::symbolic::Cond {
    use crate::symbolic::Cond;
    match c {
        Cond::Cmp(op, a, b) => Cond::Cmp(*op, map_leaves(a, f), map_leaves(b, f)),
        Cond::And(a, b) => Cond::And(Box::new(map_cond(a, f)), Box::new(map_cond(b, f))),
        Cond::Or(a, b) => Cond::Or(Box::new(map_cond(a, f)), Box::new(map_cond(b, f))),
        Cond::Not(a) => Cond::Not(Box::new(map_cond(a, f))),
    }
}

/// The variables of `sides`, in order of first occurrence.
fn vars_of(sides: &[&Expr]) -> Vec<usize> {
    let mut vars = Vec::new();
    for side in sides {
        side.visit(&mut |e| {
            if let Expr::Var(v) = e
                && !vars.contains(v)
            {
                vars.push(*v);
            }
        });
    }
    vars
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    fn reduce(src: &str) -> syn::Result<Option<IndexReduced>> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        reduce_index(&crate::flatten::flatten(&block.models[0]).unwrap())
    }

    const GEAR: &str = "model Gear {
        param J1 = 0.0025, J2 = 170, r = 105;
        var phi1, w1, tau1, phi2(init = 0.5), w2(init = 0), tau2;
        equations {
            w1 = der(phi1);
            J1 * der(w1) = 1 - tau1;
            phi1 = r * phi2;
            r * tau1 = tau2;
            w2 = der(phi2);
            J2 * der(w2) = tau2;
        }
    }";

    #[test]
    fn two_inertias_on_an_ideal_gear_keep_the_states_with_inits() {
        let r = reduce(GEAR).unwrap().unwrap();
        let m = &r.model;
        let states: Vec<&str> = (0..m.vars.len())
            .filter(|&v| m.state_flags()[v])
            .map(|v| m.vars[v].name.as_str())
            .collect();
        assert_eq!(states, vec!["phi2", "w2"]);
        assert_eq!(
            r.dummies,
            vec!["der(phi1)", "der(w1)", "der(der(phi1))", "der(der(phi2))"]
        );
        let texts: Vec<&str> = m.equations[6..].iter().map(|e| e.text.as_str()).collect();
        assert_eq!(
            texts,
            vec![
                "der(phi1) = r * der(phi2)",
                "der(w1) = der(der(phi1))",
                "der(w2) = der(der(phi2))",
                "der(der(phi1)) = r * der(der(phi2))",
            ]
        );
        assert_eq!(r.derivative_of[6..], [Some(2), Some(0), Some(4), Some(6)]);
    }

    #[test]
    fn a_constraint_through_a_user_function_cannot_be_differentiated() {
        let err = reduce("model M { var x(init = 1), y; equations { der(x) = y; f(x) = 1; } }")
            .unwrap_err();
        assert!(err.to_string().contains("user function `f`"), "{err}");
    }

    #[test]
    fn a_structurally_singular_model_is_not_differentiated() {
        // `a = 1` and `2 * a = 3` overdetermine `a`, `b` is free: Pantelides
        // would differentiate the two for ever.
        let r = reduce(
            "model M { var a, b, x(init = 0.0), y0; equations { der(x) = b; a = 1; 2 * a = 3; y0 = x; } }",
        );
        assert!(r.unwrap().is_none());
    }

    #[test]
    fn an_index_one_model_needs_no_reduction() {
        assert!(
            reduce("model M { var x; equations { der(x) = -x; } }")
                .unwrap()
                .is_none()
        );
    }
}
