//! The model AST: what the user wrote, with spans, before name resolution.

use crate::dimensions::Unit;
use proc_macro2::TokenStream;
use syn::{Attribute, Expr, Ident, Path, Visibility};

/// The contents of one `model! { ... }` invocation.
#[derive(Debug)]
pub struct ModelBlock {
    /// Definitions of other blocks, added in front of the block by the
    /// callbacks of [`crate::reuse`] (never written by users).
    pub imports: Vec<Import>,
    /// The models and connectors, in source order.
    pub models: Vec<ModelDef>,
    /// `derivative f(a, b) = [..];` items: derivative rules of user
    /// functions, for every model of the block.
    pub derivatives: Vec<DerivativeDecl>,
}

/// `derivative f(a, b) = [df_da, df_db];`: the partial derivatives of a
/// user function, one per argument, each an expression of the arguments.
#[derive(Debug)]
pub struct DerivativeDecl {
    /// The function, as models call it.
    pub func: Path,
    /// The names of its arguments.
    pub args: Vec<Ident>,
    /// The partial derivatives with respect to each argument, in order.
    pub partials: Vec<Expr>,
    /// The bracketed list of partials, for diagnostics.
    pub partials_tokens: TokenStream,
}

/// `@import [path] => root { def ... }`: the definitions that a model of
/// another block needs, delivered by that model's callback macro.
#[derive(Debug)]
pub struct Import {
    /// The path by which this block refers to the model.
    pub path: Path,
    /// The key of the model itself among `defs`.
    pub root: Ident,
    /// The model and every definition it depends on.
    pub defs: Vec<KeyedDef>,
}

/// `def KEY [(path) => KEY, ...] model ...`: one definition of an import,
/// with the keys of the definitions its references resolve to.
#[derive(Debug)]
pub struct KeyedDef {
    /// A name unique across crates (the model's name and a hash).
    pub key: Ident,
    /// What each model reference inside the definition resolves to.
    pub scope: Vec<(Path, Ident)>,
    /// The definition itself.
    pub def: ModelDef,
}

/// What a definition is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DefKind {
    /// `model`: simulatable unless it has ports of its own.
    Model,
    /// `partial model`: only a base or component, never simulated alone.
    Partial,
    /// `connector`: potential and flow variables, used as a port.
    Connector,
}

/// `pub model Name { ... }` or `pub connector Name { ... }`.
#[derive(Debug)]
pub struct ModelDef {
    /// Doc comments and other outer attributes, passed on to the generated type.
    pub attrs: Vec<Attribute>,
    /// Visibility of the generated type.
    pub vis: Visibility,
    /// Model, partial model or connector.
    pub kind: DefKind,
    /// The model's name.
    pub name: Ident,
    /// `extends` clauses, in source order.
    pub extends: Vec<Extends>,
    /// `const N = 20;` declarations with their values, in source order
    /// (the values as overridden where the definition is specialised).
    pub consts: Vec<ConstDecl>,
    /// `param` declarations, in source order.
    pub params: Vec<ParamDecl>,
    /// `var` (and, in connectors, `potential`/`flow`) declarations, in
    /// source order (one entry per declared name).
    pub vars: Vec<VarDecl>,
    /// Components and ports, in source order.
    pub components: Vec<Component>,
    /// `connect` statements, in source order.
    pub connects: Vec<Connect>,
    /// Equations of all `equations { }` sections, in source order.
    pub equations: Vec<Equation>,
    /// `when` clauses of all `equations { }` sections, in source order;
    /// one per index value for a clause inside a for-equation.
    pub whens: Vec<WhenClause>,
    /// Names of inherited equations that `remove a, b;` drops.
    pub removes: Vec<Ident>,
    /// `#[replace_with_ann(..)] tag a, b;` items: attributes attached to
    /// named inherited equations without restating them.
    pub tags: Vec<Tag>,
    /// The definition as written, so other blocks can receive it.
    pub tokens: TokenStream,
}

/// `#[replace_with_ann(slot, inputs = [..])] tag a, b;`: tags the named
/// inherited equations as if the attribute were written on each of them.
#[derive(Debug)]
pub struct Tag {
    /// The attributes written before `tag`.
    pub attrs: Vec<Attribute>,
    /// The `tag` keyword, for diagnostics.
    pub keyword: Ident,
    /// The names of the inherited equations (`#[name(..)]`).
    pub names: Vec<Ident>,
}

/// `extends Base(modifications);`
#[derive(Debug)]
pub struct Extends {
    /// The base model: a name of this block or a Rust path.
    pub base: Path,
    /// Modifications of the base's parameters and variable attributes.
    pub mods: Vec<Modification>,
    /// `replace name: Model(modifications)`: components of the base
    /// declared again with another model, which must have the ports of the
    /// one it replaces (Modelica's `redeclare`).
    pub replaces: Vec<Component>,
}

/// `name: Type(modifications);`: a component or a port.
#[derive(Debug)]
pub struct Component {
    /// The component's name.
    pub name: Ident,
    /// Its model or connector: a name of this block or a Rust path.
    pub ty: Path,
    /// Modifications of its parameters and variable attributes.
    pub mods: Vec<Modification>,
    /// The sizes of a component array `name: [Type(..); N]`, as written;
    /// empty after [`crate::syntax::arrays`] has scalarised the definition.
    pub dims: Vec<Expr>,
    /// The declaration's tokens, for diagnostics.
    pub tokens: TokenStream,
}

/// `const N = 20;`: an integer structural constant, usable in sizes,
/// ranges and indices, and overridable where the model is a component.
#[derive(Debug, Clone)]
pub struct ConstDecl {
    /// The constant's name.
    pub name: Ident,
    /// Its value.
    pub value: i64,
    /// Its value as written (`20`, `size(table, 1)`), evaluated again
    /// where a component's modifications give the arrays it measures.
    pub written: Expr,
}

/// One leaf of a modification, with nesting flattened:
/// `C(v(init = 0.1))` and `C.v(init = 0.1)` both become `C.v.init = 0.1`.
#[derive(Debug, Clone)]
pub struct Modification {
    /// The modified element: a parameter (`R`, `C.R`) or a variable
    /// attribute (`v.init`, `C.v.start`).
    pub target: Vec<Ident>,
    /// The new value, an expression of the modifying model's parameters.
    pub value: Expr,
}

/// `connect(a, b, ...);` as written: each end an expression such as
/// `C[i + 1].p`, whose indices [`crate::syntax::arrays`] folds.
#[derive(Debug)]
pub struct RawConnect {
    /// The connected connectors as written.
    pub ends: Vec<Expr>,
    /// The statement's tokens, for diagnostics.
    pub tokens: TokenStream,
}

/// An item of an `equations { }` section as written, before for-equations
/// are unrolled and arrays scalarised.
#[derive(Debug)]
pub enum EquationItem {
    /// `lhs = rhs;`, scalar or on whole arrays.
    Equation(Box<Equation>),
    /// `connect(..);`
    Connect(RawConnect),
    /// `for i in a..=b { items }`.
    For(ForEquation),
    /// `if cond { items } else { items }` on loop indices and constants.
    If(IfEquation),
    /// `when cond { statements }`, scalarised like an equation (once per
    /// index value inside a for-equation).
    When(WhenClause),
}

/// `for i in a..=b { items }`: the items once for each index.
#[derive(Debug)]
pub struct ForEquation {
    /// The loop index.
    pub index: Ident,
    /// The range, a constant expression `a..=b` (or `a..b`).
    pub range: Expr,
    /// The items of the body.
    pub body: Vec<EquationItem>,
}

/// `if cond { items } else { items }`, decided while unrolling.
#[derive(Debug)]
pub struct IfEquation {
    /// The condition: comparisons of constant integer expressions.
    pub cond: Expr,
    /// The items when it holds.
    pub then: Vec<EquationItem>,
    /// The items otherwise (`else if` is a nested `IfEquation`).
    pub otherwise: Vec<EquationItem>,
}

/// `connect(a, b, ...);`
#[derive(Debug)]
pub struct Connect {
    /// The connected connectors: `p` (a port of this model) or `R.p` (a
    /// port of a component).
    pub ends: Vec<Vec<Ident>>,
    /// The statement's tokens, for diagnostics.
    pub tokens: TokenStream,
}

/// `param NAME = EXPR;`
#[derive(Debug)]
pub struct ParamDecl {
    /// The parameter's name.
    pub name: Ident,
    /// The sizes of an array parameter `k[3]`, as written; empty after
    /// scalarisation.
    pub dims: Vec<Expr>,
    /// Its default value; may refer to other parameters.
    pub default: Expr,
    /// `unit = "Ohm"` in parentheses after the name: an attribute for
    /// dimensional checking, which never changes the value.
    pub unit: Option<Unit>,
}

/// What a variable is in connections.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarKind {
    /// `var`: an ordinary unknown.
    Plain,
    /// `potential`: equal across a connection.
    Potential,
    /// `flow`: sums to zero across a connection.
    Flow,
}

/// One name of a `var a, b(init = 1.0);` declaration.
#[derive(Debug)]
pub struct VarDecl {
    /// The variable's name.
    pub name: Ident,
    /// The sizes of an array variable `T[N]`, as written; empty after
    /// scalarisation.
    pub dims: Vec<Expr>,
    /// Plain, potential or flow.
    pub kind: VarKind,
    /// Declared `discrete var`: piecewise constant, assigned only in `when`.
    pub discrete: bool,
    /// Attributes given in parentheses.
    pub attrs: Vec<VarAttr>,
    /// `unit = "V"` among the attributes: for dimensional checking only.
    pub unit: Option<Unit>,
}

/// An attribute of a variable declaration.
#[derive(Debug)]
pub struct VarAttr {
    /// `init` or `start`.
    pub key: Ident,
    /// The value; an expression of parameters.
    pub value: Expr,
}

/// `#[attr] LHS = RHS;`
#[derive(Debug)]
pub struct Equation {
    /// Attributes written before the equation (`#[name(..)]`, `#[replace_with_ann(..)]`).
    pub attrs: Vec<Attribute>,
    /// Left-hand side.
    pub lhs: Expr,
    /// Right-hand side.
    pub rhs: Expr,
    /// The equation's tokens, so diagnostics can underline all of it.
    pub tokens: TokenStream,
}

/// The attribute that marks the equations of an `initial equations { }`
/// section (the parser adds it; users cannot write it).
pub const INITIAL: &str = "initial";

/// Whether equation attributes `attrs` mark an initial equation.
pub fn is_initial(attrs: &[Attribute]) -> bool {
    attrs.iter().any(|a| a.path().is_ident(INITIAL))
}

impl Equation {
    /// The name given by `#[name(x)]`, if any.
    pub fn name(&self) -> Option<Ident> {
        self.ident_attr("name")
    }

    /// The inherited equation that `#[replaces(x)]` replaces, if any.
    pub fn replaces(&self) -> Option<Ident> {
        self.ident_attr("replaces")
    }

    fn ident_attr(&self, key: &str) -> Option<Ident> {
        self.attrs
            .iter()
            .find(|a| a.path().is_ident(key))
            .and_then(|a| a.parse_args::<Ident>().ok())
    }
}

/// `when condition { statements }` among the equations: statements that
/// run once each time `condition` becomes true.
#[derive(Debug)]
pub struct WhenClause {
    /// The condition: relations, `sample(start, interval)`, `initial()`,
    /// `terminal()`, combined with `&&`, `||` and `!`.
    pub cond: Expr,
    /// The statements, in source order.
    pub body: Vec<WhenStatement>,
    /// The clause's tokens up to its body, for diagnostics.
    pub tokens: TokenStream,
}

/// What a statement of a `when` clause assigns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Assignment {
    /// `reinit(x, value);`: a new value for the state `x`.
    Reinit,
    /// `n = value;`: a new value for the discrete variable `n`.
    Discrete,
}

/// One statement of a `when` clause.
#[derive(Debug)]
pub struct WhenStatement {
    /// `reinit` or an assignment.
    pub kind: Assignment,
    /// The assigned variable as written (`v`, `c.n`).
    pub target: Expr,
    /// The new value.
    pub value: Expr,
    /// The statement's tokens, for diagnostics.
    pub tokens: TokenStream,
}
