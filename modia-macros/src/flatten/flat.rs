//! The flat model: parameters, variables and equations, all by index.

use crate::dimensions::Unit;
use crate::symbolic::{CmpOp, DerivativeRule, Expr};
use crate::syntax::Assignment;
use proc_macro2::{Span, TokenStream};
use syn::{Attribute, Ident, Visibility};

/// A model reduced to scalar variables, parameters and equations.
#[derive(Debug, Clone)]
pub struct FlatModel {
    /// The model's name, which becomes the generated type's name.
    pub name: Ident,
    /// Visibility of the generated type.
    pub vis: Visibility,
    /// Doc comments, passed on to the generated type.
    pub docs: Vec<Attribute>,
    /// Parameters in declaration order; `p[i]` in generated code.
    pub params: Vec<FlatParam>,
    /// Variables in declaration order.
    pub vars: Vec<FlatVar>,
    /// Equations in source order (a model's own, then its components',
    /// then those of the connections).
    pub equations: Vec<FlatEquation>,
    /// The equations of `initial equations { }` sections (the model's own
    /// and its components'), in the same order: they hold at the start
    /// only, and take no part in matching the equations above.
    pub initial: Vec<FlatEquation>,
    /// Variables removed by alias elimination ([`super::eliminate_aliases`]):
    /// still observed under their own names, computed from `value`.
    pub aliases: Vec<FlatAlias>,
    /// The derivative rules of user functions (`derivative f(a) = [..];`),
    /// which index reduction differentiates through.
    pub derivatives: Vec<DerivativeRule>,
    /// The connection sets, for messages in the modeler's terms; only in
    /// the model as written (alias elimination renumbers the variables and
    /// leaves this empty).
    pub connection_sets: Vec<ConnectionSet>,
    /// The `when` clauses as written, which [`super::lower_events`] turns
    /// into variables, equations and [`FlatModel::events`] (and empties).
    pub whens: Vec<FlatWhen>,
    /// The relations, clauses, clocks and discrete states of the model,
    /// made by [`super::lower_events`].
    pub events: EventTable,
}

/// A `when` clause with its names resolved.
#[derive(Debug, Clone)]
pub struct FlatWhen {
    /// The condition as written, for messages and the runtime's reports.
    pub text: String,
    /// The condition.
    pub cond: WhenCond,
    /// The statements, in source order.
    pub actions: Vec<FlatAction>,
    /// Where diagnostics about the clause point.
    pub tokens: TokenStream,
}

/// The condition of a `when` clause.
#[derive(Debug, Clone)]
pub enum WhenCond {
    /// `a op b`.
    Relation(CmpOp, Expr, Expr),
    /// `sample(start, interval)`.
    Sample {
        /// The first tick.
        start: Expr,
        /// The time between ticks.
        interval: Expr,
        /// The call as written.
        text: String,
        /// The call's tokens, for diagnostics.
        tokens: TokenStream,
    },
    /// `initial()`.
    Initial,
    /// `terminal()`.
    Terminal,
    /// `a && b`.
    And(Box<WhenCond>, Box<WhenCond>),
    /// `a || b`.
    Or(Box<WhenCond>, Box<WhenCond>),
    /// `!a`.
    Not(Box<WhenCond>),
}

/// One statement of a `when` clause: `reinit(x, value)` or `n = value`.
#[derive(Debug, Clone)]
pub struct FlatAction {
    /// `reinit` or an assignment of a discrete variable.
    pub kind: Assignment,
    /// The assigned variable.
    pub target: usize,
    /// The new value (`pre(v)` in it is still marked).
    pub value: Expr,
    /// The statement's tokens, for diagnostics.
    pub tokens: TokenStream,
}

/// What `Model::EVENTS` lists, with variables named rather than numbered:
/// alias elimination and index reduction renumber the variables, and the
/// names are what `STATES` and `VARIABLES` list in the end.
#[derive(Debug, Clone, Default)]
pub struct EventTable {
    /// The relations frozen between events, in order of appearance.
    pub relations: Vec<EventRelation>,
    /// The `when` clauses, in source order.
    pub whens: Vec<EventWhen>,
    /// The clocks of the `when` conditions.
    pub samples: Vec<EventSample>,
    /// The `discrete` variables, in declaration order.
    pub discrete: Vec<String>,
}

impl EventTable {
    /// Whether the model has no relations, clauses or discrete variables.
    pub fn is_empty(&self) -> bool {
        self.relations.is_empty() && self.whens.is_empty() && self.discrete.is_empty()
    }
}

/// A relation `a op b`, frozen in its mode between events.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRelation {
    /// The relation as the flat model prints it (`h < 0`).
    pub text: String,
    /// The comparison.
    pub op: CmpOp,
    /// The variable holding `a - b`.
    pub difference: String,
    /// The state holding the relation's value (`1` true, `0` false).
    pub mode: String,
}

/// A `when` clause: its condition in postfix order and its assignments.
#[derive(Debug, Clone)]
pub struct EventWhen {
    /// The condition as written.
    pub text: String,
    /// The condition in postfix order.
    pub condition: Vec<EventTerm>,
    /// The assignments, in source order.
    pub actions: Vec<EventAction>,
}

/// One term of a postfix `when` condition (as `modia_runtime::events::Term`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventTerm {
    /// Relation `k` of [`EventTable::relations`].
    Relation(usize),
    /// Clock `k` of [`EventTable::samples`].
    Sample(usize),
    /// `initial()`.
    Initial,
    /// `terminal()`.
    Terminal,
    /// `&&` of the two values on top.
    And,
    /// `||` of the two values on top.
    Or,
    /// `!` of the value on top.
    Not,
}

/// One assignment of a `when` clause.
#[derive(Debug, Clone)]
pub struct EventAction {
    /// The assigned state (a continuous state or a discrete variable).
    pub state: String,
    /// The variable holding the new value.
    pub value: String,
    /// The statement, where "not a state" errors point.
    pub tokens: TokenStream,
}

/// A clock `sample(start, interval)`.
#[derive(Debug, Clone, PartialEq)]
pub struct EventSample {
    /// The call as written.
    pub text: String,
    /// The variable holding `start`.
    pub start: String,
    /// The variable holding `interval`.
    pub interval: String,
}

/// Connectors joined by `connect` into one set.
#[derive(Debug, Clone)]
pub struct ConnectionSet {
    /// The connectors as named in the model (`R.p`), in order of connection.
    pub connectors: Vec<String>,
    /// The variables of all of them (potentials and flows).
    pub variables: Vec<usize>,
    /// The first `connect` of the set, where messages about it point.
    pub tokens: proc_macro2::TokenStream,
}

/// A variable that alias elimination removed.
#[derive(Debug, Clone)]
pub struct FlatAlias {
    /// Hierarchical name.
    pub name: String,
    /// Its value: `±` a remaining variable, a constant or `±` a parameter.
    pub value: Expr,
    /// Its `init`, when that could not move to its representative (which
    /// has one of its own, or is a constant): checked at the start.
    pub init: Option<Expr>,
    /// Its declared unit, or else its representative's.
    pub unit: Option<Unit>,
}

/// A parameter with its default expression (over other parameters).
#[derive(Debug, Clone)]
pub struct FlatParam {
    /// Hierarchical name, e.g. `T` or `R.R`.
    pub name: String,
    /// Where it was declared.
    pub span: Span,
    /// The default value.
    pub default: Expr,
    /// Its declared unit, if any.
    pub unit: Option<Unit>,
}

/// An unknown of the model.
#[derive(Debug, Clone)]
pub struct FlatVar {
    /// Hierarchical name.
    pub name: String,
    /// Where it was declared.
    pub span: Span,
    /// `init`: the initial value if the variable becomes a state.
    pub init: Option<Expr>,
    /// `start`: a guess for iterations.
    pub start: Option<Expr>,
    /// Declared `discrete var`: changed only by `when` clauses.
    pub discrete: bool,
    /// Its declared unit, if any (after alias elimination, one of an alias
    /// it represents if it declared none itself).
    pub unit: Option<Unit>,
}

/// One scalar equation `lhs = rhs`.
#[derive(Debug, Clone)]
pub struct FlatEquation {
    /// Left-hand side.
    pub lhs: Expr,
    /// Right-hand side.
    pub rhs: Expr,
    /// The equation as readable text, for reports and comments.
    pub text: String,
    /// Its tokens as written, for diagnostics that underline the whole equation.
    pub tokens: TokenStream,
    /// Its attributes (`#[name(..)]`, `#[replace_with_ann(..)]`), checked
    /// for known names; later passes interpret them.
    pub attrs: Vec<Attribute>,
    /// The prefix of the instance the equation is written in (`""` for
    /// the model's own, `"load."` for its component `load`): the names in
    /// its attributes (a slot's name and its `inputs`) are relative to it.
    pub scope: String,
}

impl FlatModel {
    /// `e` as readable text with this model's names.
    pub fn print(&self, e: &Expr) -> String {
        self.printer()(e)
    }

    /// What [`FlatModel::print`] does, with the names collected once: for
    /// printing many expressions (one per alias of a large model).
    pub fn printer(&self) -> impl Fn(&Expr) -> String + '_ {
        let vars: Vec<String> = self.vars.iter().map(|v| v.name.clone()).collect();
        let params: Vec<String> = self.params.iter().map(|p| p.name.clone()).collect();
        move |e| super::print::print_expr(e, &vars, &params)
    }

    /// The relation `a op b` as readable text with this model's names.
    pub fn print_relation(&self, op: CmpOp, a: &Expr, b: &Expr) -> String {
        let vars: Vec<String> = self.vars.iter().map(|v| v.name.clone()).collect();
        let params: Vec<String> = self.params.iter().map(|p| p.name.clone()).collect();
        let relation = crate::symbolic::Cond::Cmp(op, a.clone(), b.clone());
        super::print::print_cond(&relation, &vars, &params)
    }

    /// Whether variable `v` appears differentiated anywhere, i.e. is a state.
    pub fn state_flags(&self) -> Vec<bool> {
        let mut flags = vec![false; self.vars.len()];
        for eq in &self.equations {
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
}
