//! Events: the pass that turns the event language of a flat model
//! (relations on variables, `abs`/`sign`/`min`/`max`, `floor`/`ceil`,
//! `noEvent`, `pre`, `discrete` variables and `when` clauses) into ordinary
//! variables and equations plus the [`EventTable`] that `Model::EVENTS` is
//! made of.
//!
//! - A discrete variable `d` gets the equation `der(d) = 0`, so
//!   causalization makes it a state that the solvers keep constant.
//! - A relation `a ⋚ b` on variables in an `if` condition is read from its
//!   *mode* `$mode[a ⋚ b]` (a state with `der = 0`, `1` while the relation
//!   holds), and its *difference* `$difference[a ⋚ b] = a - b` is a new
//!   observed variable whose sign change the runtime locates.
//! - `floor(e)` and `ceil(e)` of a varying `e` read a discrete state
//!   `$floor[e]` (`$ceil[e]`) that an implicit `when` clause keeps equal to
//!   the integer ([`rounding`]).
//! - A `when` clause's condition becomes postfix terms over relations and
//!   clocks, and each statement's value a new observed variable
//!   `$value[..]`, which the runtime reads before it assigns.
//!
//! The runtime sets every mode at the initial event; until then it is `0`.

mod rewrite;
mod rounding;
mod when;

use super::flat::{EventTable, FlatEquation, FlatModel, FlatVar};
use crate::diag::Errors;
use crate::symbolic::{CmpOp, Expr};
use proc_macro2::TokenStream;
use rewrite::Place;
pub(super) use rewrite::only_in_when;

/// `model` with its events lowered: no `when` clauses, `pre`, `noEvent`
/// or relations on variables left in its equations, and
/// [`FlatModel::events`] describing them; or every misuse of the event
/// language, each at its span.
pub fn lower_events(mut model: FlatModel) -> syn::Result<FlatModel> {
    let whens = std::mem::take(&mut model.whens);
    let equations = std::mem::take(&mut model.equations);
    let readable = readable_before_events(&model, &equations);
    let mut pass = Lowering {
        model,
        readable,
        table: EventTable::default(),
        relations: Vec::new(),
        rounded: Vec::new(),
        added: Vec::new(),
        errors: Errors::default(),
    };
    let equations: Vec<FlatEquation> = equations.into_iter().map(|eq| pass.equation(eq)).collect();
    pass.discrete_states();
    pass.whens(&whens);
    pass.rounding_clauses();
    let Lowering {
        mut model,
        table,
        added,
        errors,
        ..
    } = pass;
    model.equations = equations;
    model.equations.extend(added);
    model.events = table;
    errors.finish(model)
}

/// The state of the pass over one model.
struct Lowering {
    /// The model, whose variables grow by the modes, differences and values.
    model: FlatModel,
    /// Whether `pre(v)` may be used outside a `when`: `v` is a state or a
    /// discrete variable.
    readable: Vec<bool>,
    table: EventTable,
    /// Each relation of `table.relations` as compared, to share one mode
    /// between relations that are the same, with its mode's variable.
    relations: Vec<(CmpOp, Expr, Expr, usize)>,
    /// The calls of `floor` and `ceil` made discrete states, whose
    /// clauses follow the user's.
    rounded: Vec<rounding::Rounded>,
    /// The equations of the new variables.
    added: Vec<FlatEquation>,
    errors: Errors,
}

/// Which variables have a value before an event outside a `when`: those
/// that appear differentiated, and the discrete ones.
fn readable_before_events(model: &FlatModel, equations: &[FlatEquation]) -> Vec<bool> {
    let mut flags: Vec<bool> = model.vars.iter().map(|v| v.discrete).collect();
    for eq in equations {
        for side in [&eq.lhs, &eq.rhs] {
            side.visit(&mut |e| {
                if let Expr::Der(v) = e {
                    flags[*v] = true;
                }
            });
        }
    }
    flags
}

impl Lowering {
    /// A model equation with its relations frozen, after checking that it
    /// does not define a discrete variable.
    fn equation(&mut self, eq: FlatEquation) -> FlatEquation {
        self.check_discrete_use(&eq);
        let lhs = self.rewrite(&eq.lhs, Place::Equation, &eq.tokens);
        let rhs = self.rewrite(&eq.rhs, Place::Equation, &eq.tokens);
        FlatEquation { lhs, rhs, ..eq }
    }

    /// A discrete variable changes only in `when` clauses: an equation may
    /// read it, but not define it (`n = x`) nor differentiate it.
    fn check_discrete_use(&mut self, eq: &FlatEquation) {
        let discrete = |e: &Expr| match e {
            Expr::Var(v) | Expr::Der(v) if self.model.vars[*v].discrete => Some(*v),
            _ => None,
        };
        let mut differentiated = None;
        for side in [&eq.lhs, &eq.rhs] {
            side.visit(&mut |e| {
                if let (Expr::Der(_), Some(v)) = (e, discrete(e)) {
                    differentiated.get_or_insert(v);
                }
            });
        }
        if let Some(v) = differentiated {
            let name = &self.model.vars[v].name;
            self.errors.spanned(
                &eq.tokens,
                format!("`der({name})`: `{name}` is a discrete variable, which is constant between events (its derivative is 0) and changes only where a `when` clause assigns it (`when cond {{ {name} = value; }}`)"),
            );
        } else if let Expr::Var(v) = eq.lhs
            && self.model.vars[v].discrete
        {
            let name = &self.model.vars[v].name;
            self.errors.spanned(
                &eq.tokens,
                format!("`{name}` is a discrete variable: only a `when` clause assigns it (`when cond {{ {name} = value; }}`); an equation may read it but not define it (declare a `var` for a continuous variable)"),
            );
        }
    }

    /// `der(d) = 0` for every discrete variable `d`.
    fn discrete_states(&mut self) {
        for v in 0..self.model.vars.len() {
            let var = &self.model.vars[v];
            if var.discrete {
                self.table.discrete.push(var.name.clone());
                let tokens = quote::quote_spanned!(var.span=> discrete);
                self.constant_in_time(v, tokens);
            }
        }
    }

    /// Adds the equation `der(v) = 0`.
    fn constant_in_time(&mut self, v: usize, tokens: TokenStream) {
        self.define(Expr::Der(v), Expr::Const(0.0), tokens);
    }

    /// Adds the equation `lhs = rhs`.
    fn define(&mut self, lhs: Expr, rhs: Expr, tokens: TokenStream) {
        let text = format!("{} = {}", self.model.print(&lhs), self.model.print(&rhs));
        self.added.push(FlatEquation {
            lhs,
            rhs,
            text,
            tokens,
            attrs: Vec::new(),
            scope: String::new(),
        });
    }

    /// A new variable named `name` with the equation `name = value`.
    fn signal(&mut self, name: String, value: Expr, tokens: &TokenStream) -> String {
        let v = self.new_var(name.clone(), None, tokens);
        self.define(Expr::Var(v), value, tokens.clone());
        name
    }

    /// Appends a variable; diagnostics about it point at `tokens`.
    fn new_var(&mut self, name: String, init: Option<Expr>, tokens: &TokenStream) -> usize {
        let span = tokens
            .clone()
            .into_iter()
            .next()
            .map_or_else(proc_macro2::Span::call_site, |t| t.span());
        self.model.vars.push(FlatVar {
            name,
            span,
            init,
            start: None,
            discrete: false,
            unit: None,
        });
        self.readable.push(false);
        self.model.vars.len() - 1
    }

    /// The index in `table.relations` of `a op b`: an existing one if the
    /// same relation was seen before, else a new one with its mode and
    /// difference.
    fn relation(&mut self, op: CmpOp, a: Expr, b: Expr, tokens: &TokenStream) -> usize {
        if let Some(k) = self
            .relations
            .iter()
            .position(|(o, x, y, _)| *o == op && *x == a && *y == b)
        {
            return k;
        }
        let text = self.model.print_relation(op, &a, &b);
        let mode = self.new_var(format!("$mode[{text}]"), Some(Expr::Const(0.0)), tokens);
        self.constant_in_time(mode, tokens.clone());
        let difference = self.signal(
            format!("$difference[{text}]"),
            Expr::bin(crate::symbolic::BinOp::Sub, a.clone(), b.clone()),
            tokens,
        );
        self.table.relations.push(super::flat::EventRelation {
            mode: self.model.vars[mode].name.clone(),
            text,
            op,
            difference,
        });
        self.relations.push((op, a, b, mode));
        self.relations.len() - 1
    }
}

#[cfg(test)]
mod tests;
