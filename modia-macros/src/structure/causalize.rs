//! Causalization of a flat model: states, matching, BLT order, and the
//! explicit solution of every scalar block.

use super::blt::strongly_connected_components;
use super::cancel::cancel;
use super::index_reduction::reduce_index;
use super::linear_rank::{constant_matrix, rank};
use super::matching::maximum_matching;
use super::tearing::{LoopUnit, Step, is_linear, tear};
use super::units::{OrderError, Unit, internal_order, link_units};
use crate::diag::Errors;
use crate::flatten::{ConnectionSet, FlatModel};
use crate::symbolic::Expr;
use std::collections::VecDeque;

/// A flat model in evaluation order.
#[derive(Debug)]
pub struct Causal {
    /// `is_state[v]`: variable `v` appears differentiated.
    pub is_state: Vec<bool>,
    /// State variables in state-vector order (declaration order).
    pub states: Vec<usize>,
    /// `matched[e]`: the variable whose unknown (its value, or its
    /// derivative for a state) equation `e` computes.
    pub matched: Vec<usize>,
    /// Blocks in evaluation order.
    pub blocks: Vec<Block>,
    /// `derivative_of[e]`: for an equation added by index reduction, the
    /// equation it is the time derivative of.
    pub derivative_of: Vec<Option<usize>>,
    /// The names of the dummy derivatives chosen by state selection.
    pub dummy_derivatives: Vec<String>,
    /// The model after index reduction, if it needed one: the original
    /// equations and variables (same indices), the added derivatives of
    /// equations and the dummy derivatives. Later passes use it in place
    /// of the flattened model.
    pub reduced: Option<FlatModel>,
}

/// One step of the evaluation order.
#[derive(Debug)]
pub enum Block {
    /// Equation `equation` solved explicitly for the unknown of `var`.
    Explicit {
        /// The equation's index in the flat model.
        equation: usize,
        /// The variable whose unknown it computes.
        var: usize,
        /// The expression that computes it from earlier results.
        solution: Expr,
    },
    /// An algebraic loop (or one equation that cannot be solved
    /// symbolically), torn and solved numerically.
    Torn(Torn),
}

/// A torn algebraic loop; variables stand for their unknowns
/// ([`Causal::unknown`]).
#[derive(Debug)]
pub struct Torn {
    /// The block's position in [`Causal::blocks`].
    pub index: usize,
    /// The loop's equations (flat indices), in source order.
    pub equations: Vec<usize>,
    /// The variables whose unknowns the loop computes.
    pub vars: Vec<usize>,
    /// The tearing variables, a subset of `vars`.
    pub tearing: Vec<usize>,
    /// The residual equations, one per tearing variable.
    pub residuals: Vec<usize>,
    /// The steps that compute the other variables, in order.
    pub inner: Vec<Inner>,
    /// Whether every residual is affine in the tearing variables.
    pub linear: bool,
}

/// One step inside a torn loop.
#[derive(Debug)]
pub enum Inner {
    /// Equation `.0` solved for the unknown of variable `.1` as `.2`.
    Solved(usize, usize, Expr),
    /// Unit number `unit` of [`causalize`]'s list, evaluated as a whole.
    /// `physics` solves its equations one after another (equation,
    /// variable, solution); a variable that is a tearing variable of the
    /// loop is not assigned: its equation is a residual, `variable − the
    /// unit's value`.
    Unit {
        /// The unit's index.
        unit: usize,
        /// Its equations solved in order.
        physics: Vec<(usize, usize, Expr)>,
    },
}

impl Block {
    /// The variables whose unknowns this block computes.
    pub fn vars(&self) -> Vec<usize> {
        match self {
            Block::Explicit { var, .. } => vec![*var],
            Block::Torn(t) => t.vars.clone(),
        }
    }

    /// The block's equations (flat indices).
    pub fn equations(&self) -> Vec<usize> {
        match self {
            Block::Explicit { equation, .. } => vec![*equation],
            Block::Torn(t) => t.equations.clone(),
        }
    }
}

impl Causal {
    /// The expression of variable `v`'s unknown: `der(v)` for a state, `v` otherwise.
    pub fn unknown(&self, v: usize) -> Expr {
        if self.is_state[v] {
            Expr::Der(v)
        } else {
            Expr::Var(v)
        }
    }
}

/// Causalizes `model`, reporting structural errors in the modeler's terms.
///
/// A square system whose highest derivatives cannot be matched is reduced
/// to index 1 first (Pantelides, dummy derivatives); if that fails too,
/// the matching's errors of the original system are reported. Each of
/// `units` ends up in one block: as explicit blocks of its own, or whole
/// inside a torn loop.
///
/// Unknowns that cancel symbolically out of an equation do not count as
/// incident ([`super::cancel`]); the rewritten equations are then part of
/// [`Causal::reduced`].
pub fn causalize(model: &FlatModel, units: &[Unit]) -> syn::Result<Causal> {
    let tagged: Vec<usize> = units.iter().flat_map(|u| u.equations.clone()).collect();
    let cancellation = cancel(model, &tagged);
    cancellation.check(model)?;
    let simplified = cancellation.model(model);
    match causalize_reduced(simplified, units) {
        Ok(causal) if causal.reduced.is_none() => Ok(Causal {
            reduced: cancellation.model.clone(),
            ..causal
        }),
        Ok(causal) => Ok(causal),
        Err(err) => Err(cancellation.explain(model, err)),
    }
}

/// Causalizes `model`, reducing its index where needed.
fn causalize_reduced(model: &FlatModel, units: &[Unit]) -> syn::Result<Causal> {
    match causalize_index_one(model, units) {
        Err(err) if model.equations.len() == model.vars.len() => {
            let Some(reduced) = reduce_index(model)? else {
                return Err(err);
            };
            let mut errors = Errors::default();
            for &e in units.iter().flat_map(|u| &u.equations) {
                if reduced.derivative_of.contains(&Some(e)) {
                    errors.spanned(
                        &model.equations[e].tokens,
                        format!(
                            "the tagged equation `{}` constrains the states: index reduction must differentiate it, and a slot's outputs cannot be differentiated symbolically, so tagging it would leave the model unsolvable; tag equations that are not constraints",
                            model.equations[e].text
                        ),
                    );
                }
            }
            errors.take()?;
            let causal = causalize_index_one(&reduced.model, units)?;
            Ok(Causal {
                derivative_of: reduced.derivative_of,
                dummy_derivatives: reduced.dummies,
                reduced: Some(reduced.model),
                ..causal
            })
        }
        result => result,
    }
}

/// Causalizes a model of index 0 or 1.
fn causalize_index_one(model: &FlatModel, units: &[Unit]) -> syn::Result<Causal> {
    let is_state = model.state_flags();
    let states: Vec<usize> = (0..model.vars.len()).filter(|&v| is_state[v]).collect();
    let incidence = incidence(model, &is_state);
    let matching = unit_matching(model, &is_state, &incidence, units)
        .unwrap_or_else(|| maximum_matching(&incidence, model.vars.len()));

    let mut errors = Errors::default();
    let unmatched_eqs: Vec<usize> = (0..incidence.len())
        .filter(|&e| matching.equation_to_unknown[e].is_none())
        .collect();
    let unmatched_vars: Vec<usize> = (0..model.vars.len())
        .filter(|&v| matching.unknown_to_equation[v].is_none())
        .collect();
    let unknown_name = |v: usize| {
        if is_state[v] {
            format!("der({})", model.vars[v].name)
        } else {
            model.vars[v].name.clone()
        }
    };
    let counts = format!(
        "{} for {}",
        count(model.equations.len(), "equation"),
        count(model.vars.len(), "unknown")
    );
    match (unmatched_eqs.is_empty(), unmatched_vars.is_empty()) {
        (true, true) => {}
        (true, false) => {
            for &v in &unmatched_vars {
                errors.at(
                    model.vars[v].span,
                    format!(
                        "no equation determines `{}`: model `{}` is underdetermined ({counts}); add an equation for it",
                        unknown_name(v),
                        model.name
                    ),
                );
            }
        }
        (false, true) => {
            for &e in &unmatched_eqs {
                errors.spanned(
                    &model.equations[e].tokens,
                    format!(
                        "equation `{}` is surplus: model `{}` is overdetermined ({counts}); the other equations already determine every unknown",
                        model.equations[e].text, model.name
                    ),
                );
            }
        }
        (false, false) => {
            let (eqs, vars) =
                overconstrained(&incidence, &matching.unknown_to_equation, &unmatched_eqs);
            let eq_list = eqs
                .iter()
                .map(|&e| format!("`{}`", model.equations[e].text))
                .collect::<Vec<_>>()
                .join(", ");
            let var_list = vars
                .iter()
                .map(|&v| format!("`{}`", unknown_name(v)))
                .collect::<Vec<_>>()
                .join(", ");
            let free = unmatched_vars
                .iter()
                .map(|&v| format!("`{}`", unknown_name(v)))
                .collect::<Vec<_>>()
                .join(", ");
            let message = format!(
                "model `{}` is structurally singular: the {} equations {eq_list} involve only {} [{var_list}], while no equation is left to determine {free}",
                model.name,
                eqs.len(),
                count(vars.len(), "unknown")
            );
            errors.spanned(&model.equations[unmatched_eqs[0]].tokens, message);
        }
    }
    errors.take()?;
    let matched: Vec<usize> = matching
        .equation_to_unknown
        .iter()
        .map(|u| u.expect("perfect matching"))
        .collect();

    // Equation e depends on the equations that compute its other unknowns.
    let mut successors: Vec<Vec<usize>> = incidence
        .iter()
        .enumerate()
        .map(|(e, us)| {
            us.iter()
                .filter(|&&u| u != matched[e])
                .map(|&u| matching.unknown_to_equation[u].expect("perfect"))
                .collect()
        })
        .collect();
    link_units(&mut successors, units, |v| {
        (!is_state[v])
            .then(|| matching.unknown_to_equation[v])
            .flatten()
    });
    let causal = Causal {
        is_state: is_state.clone(),
        states,
        matched,
        blocks: Vec::new(),
        derivative_of: vec![None; model.equations.len()],
        dummy_derivatives: Vec::new(),
        reduced: None,
    };
    let mut blocks = Vec::new();
    let mut floating = false;
    for component in strongly_connected_components(&successors) {
        let explicit = explicit_blocks(model, &causal, units, &component, &mut errors);
        match explicit {
            Some(explicit) => blocks.extend(explicit),
            None => {
                let ctx = (model, &causal, units);
                check_linear_rank(ctx, &component, &mut floating, &mut errors);
                let torn = torn_block(model, &causal, units, &component, blocks.len(), &mut errors);
                blocks.push(Block::Torn(torn));
            }
        }
    }
    errors.finish(Causal { blocks, ..causal })
}

/// A perfect matching in which each unit equation written `x = ...` (or
/// `der(x) = ...`) computes `x`, as the modeler who tagged it means: the
/// unknowns it computes are the slot's outputs. `None` if there is none.
fn unit_matching(
    model: &FlatModel,
    is_state: &[bool],
    incidence: &[Vec<usize>],
    units: &[Unit],
) -> Option<super::matching::Matching> {
    let mut restricted = incidence.to_vec();
    let mut any = false;
    for &e in units.iter().flat_map(|u| &u.equations) {
        let lhs = match model.equations[e].lhs {
            Expr::Var(v) if !is_state[v] => v,
            Expr::Der(v) => v,
            _ => continue,
        };
        restricted[e] = vec![lhs];
        any = true;
    }
    if !any {
        return None;
    }
    let matching = maximum_matching(&restricted, model.vars.len());
    matching
        .equation_to_unknown
        .iter()
        .all(Option::is_some)
        .then_some(matching)
}

/// The explicit blocks of `component`, if it is one equation solvable for
/// its unknown, or exactly one unit whose equations are solvable one after
/// another (an error if a unit's equations are not).
fn explicit_blocks(
    model: &FlatModel,
    causal: &Causal,
    units: &[Unit],
    component: &[usize],
    errors: &mut Errors,
) -> Option<Vec<Block>> {
    let unit = units.iter().find(|u| u.equations.contains(&component[0]));
    let equations: Vec<usize> = match unit {
        Some(u) if component.len() == u.equations.len() => u.equations.clone(),
        Some(_) => return None,
        None if component.len() == 1 => component.to_vec(),
        None => return None,
    };
    match unit_physics(model, causal, &equations) {
        Ok(physics) => Some(
            physics
                .into_iter()
                .map(|(equation, var, solution)| Block::Explicit {
                    equation,
                    var,
                    solution,
                })
                .collect(),
        ),
        Err(_) if unit.is_none() => None,
        Err(err) => {
            unit_error(model, causal, &equations, &err, errors);
            Some(Vec::new())
        }
    }
}

/// The sides of `equations` and the unknowns they are matched to.
fn matched_equations<'m>(
    model: &'m FlatModel,
    causal: &Causal,
    equations: &[usize],
) -> (Vec<(&'m Expr, &'m Expr)>, Vec<Expr>) {
    let pairs = equations
        .iter()
        .map(|&e| (&model.equations[e].lhs, &model.equations[e].rhs))
        .collect();
    let unknowns = equations
        .iter()
        .map(|&e| causal.unknown(causal.matched[e]))
        .collect();
    (pairs, unknowns)
}

/// `equations` solved one after another for their matched unknowns.
fn unit_physics(
    model: &FlatModel,
    causal: &Causal,
    equations: &[usize],
) -> Result<Vec<(usize, usize, Expr)>, OrderError> {
    let (pairs, unknowns) = matched_equations(model, causal, equations);
    let order = internal_order(&pairs, &unknowns)?;
    Ok(order
        .into_iter()
        .map(|(i, s)| (equations[i], causal.matched[equations[i]], s))
        .collect())
}

/// The error for a unit whose equations cannot be evaluated one after another.
fn unit_error(
    model: &FlatModel,
    causal: &Causal,
    equations: &[usize],
    err: &OrderError,
    errors: &mut Errors,
) {
    let text = |e: usize| format!("`{}`", model.equations[e].text);
    match err {
        OrderError::Cycle(local) => {
            let list: Vec<String> = local.iter().map(|&i| text(equations[i])).collect();
            errors.spanned(
                &model.equations[equations[local[0]]].tokens,
                format!(
                    "the equations {} of one `#[replace_with_ann]` slot need each other's results: the slot's own equations form an algebraic loop, which its physics cannot evaluate one after another; tag fewer of them",
                    list.join(", ")
                ),
            );
        }
        OrderError::Unsolvable(i) => {
            let e = equations[*i];
            let v = causal.matched[e];
            let name = if causal.is_state[v] {
                format!("der({})", model.vars[v].name)
            } else {
                model.vars[v].name.clone()
            };
            errors.spanned(
                &model.equations[e].tokens,
                format!(
                    "the tagged equation {} cannot be solved symbolically for `{name}`, so the slot's physics cannot compute it; write it solved for `{name}`",
                    text(e)
                ),
            );
        }
    }
}

/// Tears the strongly connected `component` (equation indices) into
/// block number `index`, keeping the units in it whole.
fn torn_block(
    model: &FlatModel,
    causal: &Causal,
    units: &[Unit],
    component: &[usize],
    index: usize,
    errors: &mut Errors,
) -> Torn {
    let vars: Vec<usize> = component.iter().map(|&e| causal.matched[e]).collect();
    let equations: Vec<(&Expr, &Expr)> = component
        .iter()
        .map(|&e| (&model.equations[e].lhs, &model.equations[e].rhs))
        .collect();
    let unknowns: Vec<Expr> = vars.iter().map(|&v| causal.unknown(v)).collect();
    let has_start: Vec<bool> = vars
        .iter()
        .map(|&v| model.vars[v].start.is_some())
        .collect();
    let local = |e: usize| component.iter().position(|&c| c == e);
    let inside: Vec<usize> = (0..units.len())
        .filter(|&k| units[k].equations.iter().any(|&e| local(e).is_some()))
        .collect();
    let loop_units: Vec<LoopUnit> = inside
        .iter()
        .map(|&k| {
            let own: Vec<usize> = units[k]
                .equations
                .iter()
                .filter_map(|&e| local(e))
                .collect();
            let reads = (0..vars.len())
                .filter(|u| !own.contains(u))
                .filter(|&u| {
                    units[k].reads.contains(&vars[u])
                        || own.iter().any(|&i| {
                            let (l, r) = equations[i];
                            l.any(&|s| *s == unknowns[u]) || r.any(&|s| *s == unknowns[u])
                        })
                })
                .collect();
            LoopUnit {
                equations: own,
                reads,
            }
        })
        .collect();
    let torn = tear(&equations, &unknowns, &has_start, &loop_units);
    let linear = is_linear(&equations, &unknowns, &torn);
    let mut inner = Vec::with_capacity(torn.inner.len());
    for step in torn.inner {
        inner.push(match step {
            Step::Solved(s) => Inner::Solved(component[s.equation], vars[s.unknown], s.solution),
            Step::Unit(k) => {
                let (unit, equations) = (inside[k], &units[inside[k]].equations);
                let physics = unit_physics(model, causal, equations).unwrap_or_else(|err| {
                    unit_error(model, causal, equations, &err, errors);
                    Vec::new()
                });
                Inner::Unit { unit, physics }
            }
        });
    }
    Torn {
        index,
        equations: component.to_vec(),
        vars: vars.clone(),
        tearing: torn.tearing.iter().map(|&u| vars[u]).collect(),
        residuals: torn.residuals.iter().map(|&r| component[r]).collect(),
        inner,
        linear,
    }
}

/// A loop (`component`, without slot equations) that is linear with
/// numeric coefficients and whose coefficient matrix is singular is an
/// error naming its equations and unknowns; when its unknowns are all
/// variables of connection sets, the model floats (a circuit without a
/// ground), which is said once (`floating`), naming the sets.
fn check_linear_rank(
    (model, causal, units): (&FlatModel, &Causal, &[Unit]),
    component: &[usize],
    floating: &mut bool,
    errors: &mut Errors,
) {
    if units
        .iter()
        .any(|u| u.equations.iter().any(|e| component.contains(e)))
    {
        return;
    }
    let (equations, unknowns) = matched_equations(model, causal, component);
    let Some(matrix) = constant_matrix(&equations, &unknowns) else {
        return;
    };
    let r = rank(matrix);
    if r == component.len() {
        return;
    }
    if let Some(sets) = floating_sets(model, &unknowns) {
        if !std::mem::replace(floating, true) {
            errors.spanned(&sets[0].tokens, floating_message(model, &sets));
        }
        return;
    }
    let eq_list: Vec<String> = component
        .iter()
        .map(|&e| format!("`{}`", model.equations[e].text))
        .collect();
    let var_list: Vec<String> = unknowns
        .iter()
        .map(|u| format!("`{}`", model.print(u)))
        .collect();
    errors.spanned(
        &model.equations[component[0]].tokens,
        format!(
            "model `{}` is singular: the {} equations {} are linear in {} with constant coefficients, and their matrix has rank {r}, not {}, so they have no unique solution (they restate or contradict each other); replace one of them by an equation that fixes a value",
            model.name,
            component.len(),
            eq_list.join(", "),
            var_list.join(", "),
            component.len()
        ),
    );
}

/// The connection sets of `unknowns` if every one of them is a variable of
/// a connection set.
fn floating_sets<'m>(model: &'m FlatModel, unknowns: &[Expr]) -> Option<Vec<&'m ConnectionSet>> {
    let mut sets: Vec<&ConnectionSet> = Vec::new();
    for u in unknowns {
        let Expr::Var(v) = u else { return None };
        let set = model
            .connection_sets
            .iter()
            .find(|s| s.variables.contains(v))?;
        if !sets.iter().any(|s| std::ptr::eq(*s, set)) {
            sets.push(set);
        }
    }
    Some(sets)
}

fn floating_message(model: &FlatModel, sets: &[&ConnectionSet]) -> String {
    let shown: Vec<String> = sets
        .iter()
        .map(|s| format!("{{{}}}", s.connectors.join(", ")))
        .collect();
    let example = &sets[0].connectors[0];
    format!(
        "model `{}` floats: nothing fixes an absolute value in the connection sets {}, which are connected only to each other, so their potentials (and the flows balanced through them) are fixed only up to a constant; connect one of them to a reference, as a circuit needs a ground (`G: Ground;` and `connect({example}, G.p);`)",
        model.name,
        shown.join(", ")
    )
}

/// `n thing` or `n things`.
fn count(n: usize, thing: &str) -> String {
    if n == 1 {
        format!("1 {thing}")
    } else {
        format!("{n} {thing}s")
    }
}

/// For each equation, the variables whose unknowns it contains, in order of
/// first occurrence.
pub fn incidence(model: &FlatModel, is_state: &[bool]) -> Vec<Vec<usize>> {
    model
        .equations
        .iter()
        .map(|eq| {
            let mut vars = Vec::new();
            for side in [&eq.lhs, &eq.rhs] {
                side.visit(&mut |e| {
                    let v = match e {
                        Expr::Var(v) if !is_state[*v] => *v,
                        Expr::Der(v) => *v,
                        _ => return,
                    };
                    if !vars.contains(&v) {
                        vars.push(v);
                    }
                });
            }
            vars
        })
        .collect()
}

/// The over-constrained part of a structurally singular system: the
/// equations reachable from the unmatched ones by alternating paths, and the
/// unknowns they involve (the Dulmage–Mendelsohn over-determined block).
fn overconstrained(
    incidence: &[Vec<usize>],
    unknown_to_equation: &[Option<usize>],
    unmatched_eqs: &[usize],
) -> (Vec<usize>, Vec<usize>) {
    let mut seen_eq = vec![false; incidence.len()];
    let mut seen_var = vec![false; unknown_to_equation.len()];
    let mut queue: VecDeque<usize> = unmatched_eqs.iter().copied().collect();
    for &e in unmatched_eqs {
        seen_eq[e] = true;
    }
    while let Some(e) = queue.pop_front() {
        for &u in &incidence[e] {
            if !seen_var[u] {
                seen_var[u] = true;
                if let Some(e2) = unknown_to_equation[u]
                    && !seen_eq[e2]
                {
                    seen_eq[e2] = true;
                    queue.push_back(e2);
                }
            }
        }
    }
    let pick = |flags: Vec<bool>| {
        flags
            .iter()
            .enumerate()
            .filter(|(_, f)| **f)
            .map(|(i, _)| i)
            .collect()
    };
    (pick(seen_eq), pick(seen_var))
}

/// The torn blocks of `causal`, for tests.
#[cfg(test)]
pub fn torn_blocks(causal: &Causal) -> Vec<&Torn> {
    causal
        .blocks
        .iter()
        .filter_map(|b| match b {
            Block::Torn(t) => Some(t),
            Block::Explicit { .. } => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flatten::flatten;
    use crate::syntax::ModelBlock;

    fn causal(src: &str) -> syn::Result<(FlatModel, Causal)> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = flatten(&block.models[0]).unwrap();
        causalize(&flat, &[]).map(|c| (flat, c))
    }

    fn error(src: &str) -> String {
        causal(src)
            .unwrap_err()
            .into_iter()
            .map(|e| e.to_string())
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn sorts_equations_written_in_any_order() {
        let (flat, c) = causal("model M { param T = 0.2; var y, u, x; equations { y = 2*x; T*der(x) + x = u; u = sin(time); } }").unwrap();
        assert_eq!(c.states, vec![2]);
        assert_eq!(c.matched, vec![0, 2, 1]);
        let order: Vec<usize> = c.blocks.iter().flat_map(Block::equations).collect();
        // u before der(x); y only needs the state, so it may come first.
        let pos = |e| order.iter().position(|&x| x == e).unwrap();
        assert!(pos(2) < pos(1));
        assert_eq!(order.len(), 3);
        let Block::Explicit { solution, .. } = &c.blocks[pos(1)] else {
            panic!("an explicit block")
        };
        let text = crate::flatten::print_for_tests(&flat, solution);
        assert_eq!(text, "(u - x) / T");
    }

    /// A loop of components with no reference: the connection sets are
    /// named once (flows and potentials fail alike), and a ground mends it.
    #[test]
    fn a_circuit_without_a_ground_floats() {
        let parts = "connector Pin { potential v; flow i; }
            model Two { p: Pin; n: Pin; var v, i; equations { v = p.v - n.v; 0 = p.i + n.i; i = p.i; } }
            model Source { extends Two; equations { v = 1; } }
            model Cap { extends Two; equations { der(v) = i; } }
            model Res { extends Two; equations { i = v; } }
            model Ground { p: Pin; equations { p.v = 0; } }";
        let run = |circuit: &str| {
            let src = format!("{parts} model Circuit {{ S: Source; R: Res; C: Cap; {circuit} }}");
            let block: ModelBlock = syn::parse_str(&src).unwrap();
            let (lib, _) = crate::flatten::Library::build(&block, "s", &[]).unwrap();
            let flat = crate::flatten::flatten_entry(&lib, 6).unwrap();
            causalize(&flat, &[]).map(|_| ())
        };
        let ring = "connect(S.p, R.p); connect(R.n, C.p); connect(C.n, S.n);";
        let errors: Vec<String> = run(ring)
            .unwrap_err()
            .into_iter()
            .map(|e| e.to_string())
            .collect();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(
            errors[0].starts_with("model `Circuit` floats: nothing fixes an absolute value in the connection sets {C.n, S.n}, {S.p, R.p}, {R.n, C.p}"),
            "{errors:?}"
        );
        assert!(
            errors[0].ends_with("(`G: Ground;` and `connect(C.n, G.p);`)"),
            "{errors:?}"
        );
        run(&format!("{ring} G: Ground; connect(C.n, G.p);")).expect("grounded");
    }

    #[test]
    fn names_the_unknowns_of_an_underdetermined_model() {
        let msg = error("model M { var x, y, z; equations { der(x) = y; } }");
        assert!(msg.contains("no equation determines `y`"), "{msg}");
        assert!(msg.contains("no equation determines `z`"), "{msg}");
        assert!(msg.contains("1 equation for 3 unknowns"), "{msg}");
    }

    #[test]
    fn names_the_surplus_equation_of_an_overdetermined_model() {
        let msg = error("model M { var x, y; equations { der(x) = -x; y = x; y = 2*x; } }");
        assert!(msg.contains("equation `y = 2 * x` is surplus"), "{msg}");
        assert!(
            msg.contains("overdetermined (3 equations for 2 unknowns)"),
            "{msg}"
        );
    }

    #[test]
    fn explains_a_structurally_singular_subsystem() {
        // Two equations fix a, while b is free (no differentiation helps).
        let msg = error("model M { var a, b, x; equations { der(x) = b; a = 1; 2*a = 3; } }");
        assert!(msg.contains("structurally singular"), "{msg}");
        assert!(
            msg.contains("the 2 equations `a = 1`, `2 * a = 3` involve only 1 unknown [`a`]"),
            "{msg}"
        );
        assert!(msg.contains("determine `b`"), "{msg}");
    }

    #[test]
    fn tears_loops_and_nonlinear_equations() {
        let (_, c) =
            causal("model M { var a, b, x; equations { der(x) = a; a = b + x; b = 2*a; } }")
                .unwrap();
        let torn = torn_blocks(&c);
        assert_eq!(torn.len(), 1);
        assert_eq!(torn[0].equations, vec![1, 2]);
        assert_eq!(torn[0].tearing.len(), 1);
        assert!(torn[0].linear);
        let (_, c) = causal("model M { var a, x; equations { der(x) = a; sin(a) = x; } }").unwrap();
        let Block::Torn(t) = &c.blocks[0] else {
            panic!("{:?}", c.blocks)
        };
        assert_eq!((t.tearing.clone(), t.residuals.clone()), (vec![0], vec![1]));
        assert!(!t.linear && t.inner.is_empty());
    }

    fn unit(equations: &[usize]) -> Unit {
        Unit {
            equations: equations.to_vec(),
            reads: Vec::new(),
        }
    }

    #[test]
    fn a_tagged_equation_computes_its_left_hand_side_inside_a_loop() {
        let src =
            "model M { param R = 100; var vS, vR, vD(start = 0.6), i, vC(init = 0); equations {
            vS = sin(time); vS = vR + vD + vC; vR = R * i; i = exp(vD) - 1; der(vC) = i; } }";
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = flatten(&block.models[0]).unwrap();
        let c = causalize(&flat, &[unit(&[3])]).unwrap();
        assert_eq!(flat.vars[c.matched[3]].name, "i");
        let torn = torn_blocks(&c)[0];
        assert!(
            torn.inner
                .iter()
                .any(|s| matches!(s, Inner::Unit { unit: 0, physics } if physics.len() == 1))
        );
        assert!(!torn.residuals.contains(&3) && !torn.linear);
    }

    #[test]
    fn a_tagged_equation_the_physics_cannot_solve_is_an_error() {
        let block: ModelBlock =
            syn::parse_str("model M { var a, x(init = 1); equations { der(x) = a; sin(a) = x; } }")
                .unwrap();
        let flat = flatten(&block.models[0]).unwrap();
        let msg = causalize(&flat, &[unit(&[1])]).unwrap_err().to_string();
        assert!(
            msg.contains(
                "cannot be solved symbolically for `a`, so the slot's physics cannot compute it"
            ),
            "{msg}"
        );
    }
}
