//! Name resolution and checking of expressions: `syn::Expr` → [`Expr`].

use super::connect::connection_equations;
use super::flat::{FlatAction, FlatEquation, FlatModel, FlatParam, FlatVar, FlatWhen, WhenCond};
use super::instance::{Instances, Site, Value, WhenInst, instantiate};
use super::library::Library;
use super::print::print_expr;
use crate::diag::Errors;
use crate::symbolic::{BinOp, CmpOp, Cond, DerivativeRule, Expr, Func};
use crate::syntax::arrays::demangle;
use crate::syntax::{DerivativeDecl, ModelDef};
use quote::ToTokens;
use std::collections::HashMap;
use syn::spanned::Spanned;

/// Flattens one model definition that uses no other model (the form the
/// unit tests of later passes use).
#[cfg(test)]
pub fn flatten(def: &ModelDef) -> syn::Result<FlatModel> {
    flatten_entry(&Library::single(def), 0)
}

/// Flattens entry `k` of `lib` with all its components and bases,
/// reporting every error it finds. Array elements are named as in
/// Modelica from here on (`C[3].v`).
pub fn flatten_entry(lib: &Library, k: usize) -> syn::Result<FlatModel> {
    let def = lib.entries[k].def;
    let mut errors = Errors::default();
    let inst = instantiate(lib, k, &mut errors);
    let (names, components) = declare(&inst, &mut errors);
    let (names, components) = (&names, &components);
    let params = inst
        .params
        .iter()
        .map(|p| FlatParam {
            name: demangle(&p.name),
            span: p.span,
            default: Scope::new(names, components, Context::Parameter, &p.value.site)
                .expr(p.value.expr, &mut errors),
            unit: p.unit.cloned(),
        })
        .collect();
    let vars = inst
        .vars
        .iter()
        .map(|v| {
            let mut attr = |value: &Option<Value>| {
                value.as_ref().map(|a| {
                    Scope::new(names, components, Context::Attribute, &a.site)
                        .expr(a.expr, &mut errors)
                })
            };
            FlatVar {
                name: demangle(&v.name),
                span: v.span,
                init: attr(&v.init),
                start: attr(&v.start),
                discrete: v.discrete,
                unit: v.unit.cloned(),
            }
        })
        .collect();
    for eq in &inst.equations {
        check_attributes(&eq.eq.attrs, &mut errors);
    }
    let mut equations: Vec<FlatEquation> = inst
        .equations
        .iter()
        .map(|e| {
            let s = Scope {
                rules: &lib.derivatives,
                ..Scope::new(names, components, Context::Equation, &e.site)
            };
            FlatEquation {
                lhs: s.expr(&e.eq.lhs, &mut errors),
                rhs: s.expr(&e.eq.rhs, &mut errors),
                text: String::new(),
                tokens: e.tokens.clone(),
                attrs: e
                    .eq
                    .attrs
                    .iter()
                    .chain(e.tags.iter().copied())
                    .cloned()
                    .collect(),
                scope: e.site.prefix.clone(),
            }
        })
        .collect();
    let whens = inst
        .whens
        .iter()
        .map(|w| {
            let s = Scope {
                rules: &lib.derivatives,
                ..Scope::new(names, components, Context::Equation, &w.site)
            };
            s.when_clause(w, &mut errors)
        })
        .collect();
    let (connections, mut connection_sets) = connection_equations(&inst, &mut errors);
    for set in &mut connection_sets {
        for c in &mut set.connectors {
            *c = demangle(c);
        }
    }
    equations.extend(connections.into_iter().map(|c| FlatEquation {
        lhs: c.lhs,
        rhs: c.rhs,
        text: String::new(),
        tokens: c.tokens,
        attrs: Vec::new(),
        scope: String::new(),
    }));

    let model = FlatModel {
        name: def.name.clone(),
        vis: def.vis.clone(),
        docs: docs(def),
        params,
        vars,
        equations: Vec::new(),
        initial: Vec::new(),
        aliases: Vec::new(),
        derivatives: lib.derivatives.clone(),
        connection_sets,
        whens,
        events: Default::default(),
    };
    let var_names: Vec<String> = model.vars.iter().map(|v| v.name.clone()).collect();
    let param_names: Vec<String> = model.params.iter().map(|p| p.name.clone()).collect();
    for eq in &mut equations {
        eq.text = format!(
            "{} = {}",
            print_expr(&eq.lhs, &var_names, &param_names),
            print_expr(&eq.rhs, &var_names, &param_names)
        );
    }
    let (initial, equations) = equations
        .into_iter()
        .partition(|eq| crate::syntax::is_initial(&eq.attrs));
    let model = FlatModel {
        equations,
        initial,
        ..model
    };
    crate::dimensions::check(&model, &mut errors);
    errors.finish(model)
}

/// Checks and lowers the `derivative` rules of a block; `Var(i)` stands
/// for argument `i` in the partials.
pub fn derivative_rules(decls: &[DerivativeDecl], errors: &mut Errors) -> Vec<DerivativeRule> {
    let mut rules: Vec<DerivativeRule> = Vec::new();
    for decl in decls {
        let shown = crate::symbolic::path_key(&decl.func);
        let builtin = decl.func.get_ident().is_some_and(|i| {
            let name = i.to_string();
            name == "der" || name == "powi" || Func::by_name(&name).is_some()
        });
        if builtin {
            errors.spanned(
                &decl.func,
                format!("`{shown}` is a built-in function, whose derivative is known; derivative rules are for user functions"),
            );
            continue;
        }
        if rules
            .iter()
            .any(|r| crate::symbolic::path_key(&r.func) == shown)
        {
            errors.spanned(
                &decl.func,
                format!("a derivative rule for `{shown}` is already declared in this block"),
            );
            continue;
        }
        let mut names = HashMap::new();
        let mut ok = true;
        for (i, a) in decl.args.iter().enumerate() {
            if names.insert(a.to_string(), Name::Var(i)).is_some() {
                errors.at(a.span(), format!("the argument `{a}` is named twice"));
                ok = false;
            }
        }
        let (n, k) = (decl.args.len(), decl.partials.len());
        if n != k {
            let plural =
                |m: usize, what: &str| format!("{m} {what}{}", if m == 1 { "" } else { "s" });
            errors.spanned(
                &decl.partials_tokens,
                format!(
                    "`{shown}` takes {}, so its rule needs {}, one per argument in order, but {} given",
                    plural(n, "argument"),
                    plural(n, "partial derivative"),
                    match k {
                        1 => "1 is".to_owned(),
                        k => format!("{k} are"),
                    }
                ),
            );
            continue;
        }
        let args: Vec<String> = decl.args.iter().map(|a| a.to_string()).collect();
        let model = format!("the derivative rule of `{shown}`");
        let scope = Scope {
            names: &names,
            components: &HashMap::new(),
            kind: Context::Rule,
            prefix: "",
            model: &model,
            args: &args,
            rules: &[],
        };
        let partials: Vec<Expr> = decl
            .partials
            .iter()
            .map(|p| scope.expr(p, errors))
            .collect();
        if ok {
            rules.push(DerivativeRule {
                func: decl.func.clone(),
                partials,
            });
        }
    }
    rules
}

/// Attributes an equation may carry; later passes interpret them.
/// The attributes an equation may carry; `doc` (a `///` comment) is
/// documentation only.
const EQUATION_ATTRIBUTES: [&str; 5] = [
    "name",
    "replaces",
    "replace_with_ann",
    "doc",
    crate::syntax::INITIAL,
];

fn check_attributes(attrs: &[syn::Attribute], errors: &mut Errors) {
    for attr in attrs {
        let path = attr.path();
        if !EQUATION_ATTRIBUTES.iter().any(|a| path.is_ident(a)) {
            let shown = path.to_token_stream().to_string().replace(' ', "");
            errors.at(
                path.span(),
                format!("unknown equation attribute `{shown}`; equations take `#[name(..)]`, `#[replaces(..)]` and `#[replace_with_ann(..)]`"),
            );
        }
    }
}

fn docs(def: &ModelDef) -> Vec<syn::Attribute> {
    def.attrs
        .iter()
        .filter(|a| a.path().is_ident("doc"))
        .cloned()
        .collect()
}

/// What a name in a model refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Name {
    Param(usize),
    Var(usize),
}

/// Builds the table of hierarchical names, reporting duplicates and
/// reserved names, and the components (`R`, `R.p`) that own them, each
/// with its model's name, for messages.
fn declare(
    inst: &Instances,
    errors: &mut Errors,
) -> (HashMap<String, Name>, HashMap<String, String>) {
    let mut names = HashMap::new();
    let mut components = HashMap::new();
    let declared = inst
        .params
        .iter()
        .enumerate()
        .map(|(i, p)| (&p.name, p.span, &p.owner, Name::Param(i)))
        .chain(
            inst.vars
                .iter()
                .enumerate()
                .map(|(i, v)| (&v.name, v.span, &v.owner, Name::Var(i))),
        );
    for site in &inst.components {
        if let Some(component) = site.prefix.strip_suffix('.') {
            components.insert(component.to_owned(), site.model.clone());
        }
    }
    for (text, span, owner, name) in declared {
        let local = &text[owner.prefix.len()..];
        if local == "time" || local == "der" {
            errors.at(
                span,
                format!("`{local}` is reserved in models and cannot be declared"),
            );
        } else if names.insert(text.clone(), name).is_some() {
            errors.at(
                span,
                format!("`{local}` is declared twice in model `{}`", owner.model),
            );
        }
    }
    (names, components)
}

/// Where an expression stands, which decides what it may refer to.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Context {
    /// A parameter default: parameters and constants only.
    Parameter,
    /// An `init`/`start` value: parameters and constants only.
    Attribute,
    /// An equation: everything.
    Equation,
    /// A partial derivative of a `derivative` rule: its arguments (as
    /// variables) and constants.
    Rule,
}

/// What the names of one expression may refer to.
struct Scope<'a> {
    names: &'a HashMap<String, Name>,
    /// The model of each component instance (`R` → `Resistor`), by full name.
    components: &'a HashMap<String, String>,
    kind: Context,
    /// The instance's prefix, put before every name looked up.
    prefix: &'a str,
    /// The instance's model, for messages.
    model: &'a str,
    /// The arguments of a derivative rule, for messages.
    args: &'a [String],
    /// The block's derivative rules, for `der()` of an expression.
    rules: &'a [DerivativeRule],
}

impl<'a> Scope<'a> {
    fn new(
        names: &'a HashMap<String, Name>,
        components: &'a HashMap<String, String>,
        kind: Context,
        site: &'a Site,
    ) -> Scope<'a> {
        Scope {
            names,
            components,
            kind,
            prefix: &site.prefix,
            model: &site.model,
            args: &[],
            rules: &[],
        }
    }

    /// What `name`, written in this scope's instance, refers to.
    fn lookup(&self, name: &str) -> Option<Name> {
        self.names.get(&format!("{}{name}", self.prefix)).copied()
    }

    /// Lowers `e`; on error records it and returns a placeholder constant so
    /// that the rest of the model is still checked.
    fn expr(&self, e: &syn::Expr, errors: &mut Errors) -> Expr {
        self.lower(e).unwrap_or_else(|err| {
            errors.push(err);
            Expr::Const(0.0)
        })
    }

    fn lower(&self, e: &syn::Expr) -> syn::Result<Expr> {
        crate::stack::deep(|| self.lower_one(e))
    }

    fn lower_one(&self, e: &syn::Expr) -> syn::Result<Expr> {
        match e {
            syn::Expr::Lit(lit) => number(&lit.lit),
            syn::Expr::Paren(p) => self.lower(&p.expr),
            syn::Expr::Group(g) => self.lower(&g.expr),
            syn::Expr::Path(_) | syn::Expr::Field(_) => self.name(e),
            syn::Expr::Unary(u) => match u.op {
                syn::UnOp::Neg(_) => Ok(self.lower(&u.expr)?.neg()),
                _ => Err(syn::Error::new_spanned(
                    u,
                    "only unary minus is allowed in an arithmetic expression",
                )),
            },
            syn::Expr::Binary(b) => match crate::syntax::reassociate(e)? {
                Some(modelica) => self.lower(&modelica),
                None => self.binary(b),
            },
            syn::Expr::Call(call) => self.call(call),
            syn::Expr::If(i) => self.if_expr(i),
            syn::Expr::Block(b) if b.block.stmts.len() == 1 => self.lower(single_expr(&b.block)?),
            other => Err(syn::Error::new_spanned(
                other,
                "unsupported expression: models use numbers, names, `+ - * / ^`, function calls, `der(x)` and `if c { a } else { b }`",
            )),
        }
    }

    /// A chain `a op b op c …` of operators of one precedence, gathered
    /// along its left spine without recursion: syn nests a 10⁵-term sum
    /// 10⁵ deep on the left.
    fn binary(&self, b: &syn::ExprBinary) -> syn::Result<Expr> {
        let arithmetic = |op: &syn::BinOp| match op {
            syn::BinOp::Add(_) => Some((BinOp::Add, 0)),
            syn::BinOp::Sub(_) => Some((BinOp::Sub, 0)),
            syn::BinOp::Mul(_) => Some((BinOp::Mul, 1)),
            syn::BinOp::Div(_) => Some((BinOp::Div, 1)),
            _ => None,
        };
        if let syn::BinOp::BitXor(_) = b.op {
            return self.power(&b.left, &b.right);
        }
        let Some((_, level)) = arithmetic(&b.op) else {
            return Err(syn::Error::new_spanned(
                b.op,
                "expected one of `+ - * / ^` here; comparisons and `&& ||` belong in an `if` condition",
            ));
        };
        let mut rights = Vec::new();
        let mut node = b;
        loop {
            let (op, _) = arithmetic(&node.op).expect("an operator of the chain");
            rights.push((op, &*node.right));
            match &*node.left {
                syn::Expr::Binary(left)
                    if arithmetic(&left.op).is_some_and(|(_, l)| l == level) =>
                {
                    node = left;
                }
                _ => break,
            }
        }
        let first = self.lower(&node.left)?;
        let rest = rights
            .into_iter()
            .rev()
            .map(|(op, right)| {
                let lowered = self.lower(right)?;
                if op == BinOp::Div {
                    check_divisor(right, &lowered)?;
                }
                Ok((op, lowered))
            })
            .collect::<syn::Result<Vec<_>>>()?;
        Ok(Expr::chain(first, rest))
    }

    /// `base ^ exponent`: an integer power when the exponent is an integer
    /// literal (as `powi`), otherwise `pow`.
    fn power(&self, base: &syn::Expr, exponent: &syn::Expr) -> syn::Result<Expr> {
        let base = self.lower(base)?;
        let mut bare = exponent;
        while let syn::Expr::Paren(syn::ExprParen { expr, .. }) = bare {
            bare = expr;
        }
        Ok(match integer(bare) {
            Ok(n) => Expr::Powi(Box::new(base), n),
            Err(_) => Expr::Call(Func::Pow, vec![base, self.lower(exponent)?]),
        })
    }

    /// A (possibly dotted) name: `time`, a parameter or a variable.
    fn name(&self, e: &syn::Expr) -> syn::Result<Expr> {
        let text = dotted_name(e).ok_or_else(|| syn::Error::new_spanned(e, "expected a name"))?;
        if text == "time" {
            return match self.kind {
                Context::Equation => Ok(Expr::Time),
                Context::Rule => Err(syn::Error::new_spanned(
                    e,
                    "`time` cannot be used in a derivative rule; its partials are expressions of the function's arguments",
                )),
                _ => Err(syn::Error::new_spanned(
                    e,
                    "`time` cannot be used in a parameter default or an initial value",
                )),
            };
        }
        match self.lookup(&text) {
            Some(Name::Param(i)) => Ok(Expr::Param(i)),
            Some(Name::Var(i)) if matches!(self.kind, Context::Equation | Context::Rule) => {
                Ok(Expr::Var(i))
            }
            None if self.kind == Context::Rule => Err(syn::Error::new_spanned(
                e,
                format!(
                    "unknown identifier `{text}` in {}: its partials may use only the arguments `{}`",
                    self.model,
                    self.args.join("`, `")
                ),
            )),
            Some(Name::Var(_)) => Err(syn::Error::new_spanned(
                e,
                format!(
                    "`{text}` is a variable; parameter defaults and `init`/`start` values may only use parameters"
                ),
            )),
            None => Err(syn::Error::new_spanned(e, self.unknown(&text))),
        }
    }

    /// Why `text` names nothing: a missing member of a component, a
    /// component used as a value, or an undeclared name.
    fn unknown(&self, text: &str) -> String {
        let segments: Vec<&str> = text.split('.').collect();
        for k in (1..=segments.len()).rev() {
            let component = format!("{}{}", self.prefix, segments[..k].join("."));
            let Some(model) = self.components.get(&component) else {
                continue;
            };
            let shown = segments[..k].join(".");
            let members = self.members(&component, false);
            let article = if model.starts_with(['A', 'E', 'I', 'O', 'U']) {
                "an"
            } else {
                "a"
            };
            return match segments.get(k) {
                Some(member) => format!(
                    "`{shown}` ({article} `{model}`) has no member `{member}`; its members are {members}"
                ),
                None => format!(
                    "`{shown}` is a component ({article} `{model}`), not a variable or parameter; use one of its members: {members}"
                ),
            };
        }
        if segments.len() > 1 {
            return format!(
                "unknown identifier `{text}`: model `{}` has no component `{}`; its components are {}",
                self.model,
                segments[0],
                self.members(self.prefix.strip_suffix('.').unwrap_or(""), true)
            );
        }
        format!(
            "unknown identifier `{text}`: it is neither a variable nor a parameter of model `{}` (declare it with `var {text};` or `param {text} = ...;`)",
            self.model
        )
    }

    /// The names one level below `owner` (`""` for the model itself):
    /// the members of a component, or only its components.
    fn members(&self, owner: &str, only_components: bool) -> String {
        let start = if owner.is_empty() {
            String::new()
        } else {
            format!("{owner}.")
        };
        let below = |n: &String| {
            n.strip_prefix(start.as_str())
                .map(|rest| rest.split('.').next().unwrap_or(rest).to_owned())
        };
        let mut found: Vec<String> = self
            .names
            .keys()
            .chain(self.components.keys())
            .filter_map(below)
            .filter(|m| !only_components || self.components.contains_key(&format!("{start}{m}")))
            .collect();
        found.sort_unstable();
        found.dedup();
        if found.is_empty() {
            return "none".to_owned();
        }
        let list: Vec<String> = found.iter().map(|m| format!("`{m}`")).collect();
        list.join(", ")
    }

    fn call(&self, call: &syn::ExprCall) -> syn::Result<Expr> {
        let syn::Expr::Path(func) = &*call.func else {
            return Err(syn::Error::new_spanned(
                &call.func,
                "expected a function name",
            ));
        };
        let path = &func.path;
        let args: Vec<&syn::Expr> = call.args.iter().collect();
        if let Some(ident) = path.get_ident() {
            let name = ident.to_string();
            let arity = |n: usize| -> syn::Result<()> {
                if args.len() == n {
                    Ok(())
                } else {
                    let plural = if n == 1 { "argument" } else { "arguments" };
                    let given = match args.len() {
                        1 => "1 was given".to_owned(),
                        k => format!("{k} were given"),
                    };
                    Err(syn::Error::new_spanned(
                        call,
                        format!("`{name}` takes {n} {plural}, but {given}"),
                    ))
                }
            };
            if name == "der" {
                arity(1)?;
                return self.der(args[0]);
            }
            if name == "powi" {
                arity(2)?;
                let n = integer(args[1])?;
                return Ok(Expr::Powi(Box::new(self.lower(args[0])?), n));
            }
            if let Some((f, n)) = Func::by_name(&name) {
                arity(n)?;
                return Ok(Expr::Call(
                    f,
                    args.iter()
                        .map(|a| self.lower(a))
                        .collect::<syn::Result<_>>()?,
                ));
            }
        }
        Ok(Expr::User(
            path.clone(),
            args.iter()
                .map(|a| self.lower(a))
                .collect::<syn::Result<_>>()?,
        ))
    }

    fn der(&self, arg: &syn::Expr) -> syn::Result<Expr> {
        if self.kind != Context::Equation {
            return Err(syn::Error::new_spanned(
                arg,
                "`der()` can only be used in equations",
            ));
        }
        let shown = written(arg);
        match dotted_name(arg).and_then(|n| self.lookup(&n)) {
            Some(Name::Var(i)) => Ok(Expr::Der(i)),
            Some(Name::Param(_)) => Err(syn::Error::new_spanned(
                arg,
                format!(
                    "`der({shown})`: `{shown}` is a parameter, which is constant in time; only variables can be differentiated"
                ),
            )),
            // `time` is the independent variable: its derivative is 1.
            None if dotted_name(arg).as_deref() == Some("time") => Ok(Expr::Const(1.0)),
            None if dotted_name(arg).is_some() => self.name(arg),
            None => self.der_of_expression(arg, &shown),
        }
    }

    /// `der(m * v)`: the expression differentiated symbolically, each
    /// variable `x` in it becoming `der(x)`.
    fn der_of_expression(&self, arg: &syn::Expr, shown: &str) -> syn::Result<Expr> {
        let e = self.lower(arg)?;
        if e.any(&|n| matches!(n, Expr::Der(_))) {
            return Err(syn::Error::new_spanned(
                arg,
                format!(
                    "`der({shown})` would need a second derivative; introduce a variable for the inner `der()` (`var w;` with `w = der(...);`) and differentiate it"
                ),
            ));
        }
        let leaf = |v: &Expr| match v {
            Expr::Var(i) => Expr::Der(*i),
            other => unreachable!("no der() inside, checked: {other:?}"),
        };
        crate::symbolic::time_derivative(&e, &leaf, self.rules).map_err(|f| {
            let f = crate::symbolic::path_key(&f);
            syn::Error::new_spanned(
                arg,
                format!(
                    "`der({shown})` needs the derivative of the user function `{f}`: declare a rule for it (`derivative {f}(..) = [..];`) or introduce a variable for the expression and differentiate that"
                ),
            )
        })
    }

    fn if_expr(&self, i: &syn::ExprIf) -> syn::Result<Expr> {
        let cond = self.cond(&i.cond)?;
        let then = self.lower(single_expr(&i.then_branch)?)?;
        let Some((_, otherwise)) = &i.else_branch else {
            return Err(syn::Error::new_spanned(
                i,
                "an `if` expression in a model needs an `else` branch",
            ));
        };
        Ok(Expr::If(
            Box::new(cond),
            Box::new(then),
            Box::new(self.lower(otherwise)?),
        ))
    }

    /// The condition of an `if`: relations combined with `&&`, `||`, `!`,
    /// and `noEvent(..)` of such a condition.
    fn cond(&self, e: &syn::Expr) -> syn::Result<Cond> {
        let call = |call: &syn::ExprCall, e: &syn::Expr| match call_name(call).as_deref() {
            // `noEvent(c)`: every operand of its relations is marked, so
            // that `lower_events` leaves them literal.
            Some("noEvent") if call.args.len() == 1 => {
                let syn::Expr::Path(func) = &*call.func else {
                    unreachable!("a named call")
                };
                let mark = |e: Expr| Expr::User(func.path.clone(), vec![e]);
                Ok(map_comparisons(self.cond(&call.args[0])?, &mark))
            }
            Some(name @ ("initial" | "terminal" | "sample")) => Err(syn::Error::new_spanned(
                call,
                super::events::only_in_when(name),
            )),
            _ => Err(condition_error(e)),
        };
        self.logic(e, &call, &condition_error)
    }

    /// A condition: comparisons (lowered), `&&`, `||`, `!` and parentheses
    /// walked here, calls left to `call`, anything else an error `error`.
    fn logic<C: Logic>(
        &self,
        e: &syn::Expr,
        call: &dyn Fn(&syn::ExprCall, &syn::Expr) -> syn::Result<C>,
        error: &dyn Fn(&syn::Expr) -> syn::Error,
    ) -> syn::Result<C> {
        let logic = |e: &syn::Expr| self.logic(e, call, error);
        crate::stack::deep(|| match e {
            syn::Expr::Paren(p) => logic(&p.expr),
            syn::Expr::Group(g) => logic(&g.expr),
            syn::Expr::Unary(u) if matches!(u.op, syn::UnOp::Not(_)) => Ok(C::not(logic(&u.expr)?)),
            syn::Expr::Binary(b) => match (b.op, comparison(&b.op)) {
                (syn::BinOp::And(_), _) => Ok(C::and(logic(&b.left)?, logic(&b.right)?)),
                (syn::BinOp::Or(_), _) => Ok(C::or(logic(&b.left)?, logic(&b.right)?)),
                (_, Some(op)) => Ok(C::relation(op, self.lower(&b.left)?, self.lower(&b.right)?)),
                _ => Err(error(e)),
            },
            syn::Expr::Call(c) => call(c, e),
            _ => Err(error(e)),
        })
    }

    /// A `when` clause: its condition, and each statement's target and value.
    fn when_clause(&self, w: &WhenInst, errors: &mut Errors) -> FlatWhen {
        let clause = w.when;
        let tokens = |own: &proc_macro2::TokenStream| w.anchor.unwrap_or(own).clone();
        let cond = self.when_cond(&clause.cond).unwrap_or_else(|err| {
            errors.push(err);
            WhenCond::Initial
        });
        let actions = clause
            .body
            .iter()
            .filter_map(|st| {
                let target = match dotted_name(&st.target).map(|n| (self.lookup(&n), n)) {
                    Some((Some(Name::Var(i)), _)) => i,
                    Some((Some(Name::Param(_)), n)) => {
                        errors.spanned(
                            &st.target,
                            format!("`{n}` is a parameter, which is constant; a `when` clause assigns discrete variables and `reinit`s states"),
                        );
                        return None;
                    }
                    Some((None, n)) => {
                        errors.spanned(&st.target, self.unknown(&n));
                        return None;
                    }
                    None => {
                        errors.spanned(
                            &st.target,
                            "expected the name of a variable: a `when` clause assigns discrete variables (`n = value;`) and `reinit`s states (`reinit(x, value);`)",
                        );
                        return None;
                    }
                };
                Some(FlatAction {
                    kind: st.kind,
                    target,
                    value: self.expr(&st.value, errors),
                    tokens: tokens(&st.tokens),
                })
            })
            .collect();
        FlatWhen {
            text: demangle(&written(&clause.cond)),
            cond,
            actions,
            tokens: tokens(&clause.tokens),
        }
    }

    /// The condition of a `when`: relations, clocks, `initial()` and
    /// `terminal()`, combined with `&&`, `||`, `!`.
    fn when_cond(&self, e: &syn::Expr) -> syn::Result<WhenCond> {
        let error = |e: &syn::Expr| {
            syn::Error::new_spanned(
                e,
                "expected the condition of a `when`: a comparison (`< <= > >= == !=`), `sample(start, interval)`, `initial()` or `terminal()`, combined with `&&`, `||` or `!`",
            )
        };
        let call = |call: &syn::ExprCall, e: &syn::Expr| {
            let arity = |n: usize, usage: &str| {
                if call.args.len() == n {
                    Ok(())
                } else {
                    Err(syn::Error::new_spanned(call, format!("expected `{usage}`")))
                }
            };
            match call_name(call).as_deref() {
                Some("initial") => arity(0, "initial()").map(|()| WhenCond::Initial),
                Some("terminal") => arity(0, "terminal()").map(|()| WhenCond::Terminal),
                Some("sample") => {
                    arity(2, "sample(start, interval)")?;
                    Ok(WhenCond::Sample {
                        start: self.lower(&call.args[0])?,
                        interval: self.lower(&call.args[1])?,
                        text: written(e),
                        tokens: call.to_token_stream(),
                    })
                }
                _ => Err(error(e)),
            }
        };
        self.logic(e, &call, &error)
    }
}

/// The two kinds of conditions, built alike: `Cond` of an `if` and
/// `WhenCond` of a `when`.
trait Logic: Sized {
    fn relation(op: CmpOp, a: Expr, b: Expr) -> Self;
    fn and(a: Self, b: Self) -> Self;
    fn or(a: Self, b: Self) -> Self;
    fn not(a: Self) -> Self;
}

impl Logic for Cond {
    fn relation(op: CmpOp, a: Expr, b: Expr) -> Self {
        Cond::Cmp(op, a, b)
    }
    fn and(a: Self, b: Self) -> Self {
        Cond::And(Box::new(a), Box::new(b))
    }
    fn or(a: Self, b: Self) -> Self {
        Cond::Or(Box::new(a), Box::new(b))
    }
    fn not(a: Self) -> Self {
        Cond::Not(Box::new(a))
    }
}

impl Logic for WhenCond {
    fn relation(op: CmpOp, a: Expr, b: Expr) -> Self {
        WhenCond::Relation(op, a, b)
    }
    fn and(a: Self, b: Self) -> Self {
        WhenCond::And(Box::new(a), Box::new(b))
    }
    fn or(a: Self, b: Self) -> Self {
        WhenCond::Or(Box::new(a), Box::new(b))
    }
    fn not(a: Self) -> Self {
        WhenCond::Not(Box::new(a))
    }
}

/// The comparison that `op` writes, if it is one.
fn comparison(op: &syn::BinOp) -> Option<CmpOp> {
    match op {
        syn::BinOp::Lt(_) => Some(CmpOp::Lt),
        syn::BinOp::Le(_) => Some(CmpOp::Le),
        syn::BinOp::Gt(_) => Some(CmpOp::Gt),
        syn::BinOp::Ge(_) => Some(CmpOp::Ge),
        syn::BinOp::Eq(_) => Some(CmpOp::Eq),
        syn::BinOp::Ne(_) => Some(CmpOp::Ne),
        _ => None,
    }
}

/// The name of a function called by a plain identifier (`sample(..)`).
fn call_name(call: &syn::ExprCall) -> Option<String> {
    match &*call.func {
        syn::Expr::Path(p) if p.qself.is_none() => p.path.get_ident().map(|i| i.to_string()),
        _ => None,
    }
}

/// `c` with `f` applied to both operands of each of its comparisons.
fn map_comparisons(c: Cond, f: &impl Fn(Expr) -> Expr) -> Cond {
    match c {
        Cond::Cmp(op, a, b) => Cond::Cmp(op, f(a), f(b)),
        Cond::And(a, b) => Cond::And(
            Box::new(map_comparisons(*a, f)),
            Box::new(map_comparisons(*b, f)),
        ),
        Cond::Or(a, b) => Cond::Or(
            Box::new(map_comparisons(*a, f)),
            Box::new(map_comparisons(*b, f)),
        ),
        Cond::Not(a) => Cond::Not(Box::new(map_comparisons(*a, f))),
    }
}

fn condition_error(e: &syn::Expr) -> syn::Error {
    syn::Error::new_spanned(
        e,
        "expected a condition: a comparison (`< <= > >= == !=`), combined with `&&`, `||` or `!`",
    )
}

/// `a`, `a.b.c` as one dotted string.
fn dotted_name(e: &syn::Expr) -> Option<String> {
    match e {
        syn::Expr::Path(p) if p.qself.is_none() => p.path.get_ident().map(|i| i.to_string()),
        syn::Expr::Field(f) => match &f.member {
            syn::Member::Named(m) => Some(format!("{}.{m}", dotted_name(&f.base)?)),
            syn::Member::Unnamed(_) => None,
        },
        _ => None,
    }
}

fn single_expr(block: &syn::Block) -> syn::Result<&syn::Expr> {
    match block.stmts.as_slice() {
        [syn::Stmt::Expr(e, None)] => Ok(e),
        _ => Err(syn::Error::new(
            block.brace_token.span.join(),
            "expected a single expression in braces",
        )),
    }
}

/// A numeric literal as a finite `f64`; a type suffix (`1u8`, `2.0f32`)
/// is an error, since every number of a model is a scalar.
fn number(lit: &syn::Lit) -> syn::Result<Expr> {
    let (value, suffix) = match lit {
        syn::Lit::Float(f) => (f.base10_parse::<f64>()?, f.suffix()),
        syn::Lit::Int(i) => (i.base10_parse::<f64>()?, i.suffix()),
        other => return Err(syn::Error::new_spanned(other, "expected a number")),
    };
    let shown = lit.to_token_stream().to_string();
    if !suffix.is_empty() {
        let bare = shown.strip_suffix(suffix).unwrap_or(&shown);
        return Err(syn::Error::new_spanned(
            lit,
            format!(
                "`{shown}`: numbers in models take no type suffix (`{suffix}`); every value is a scalar of the model's number type, so write `{bare}`"
            ),
        ));
    }
    if !value.is_finite() {
        return Err(syn::Error::new_spanned(
            lit,
            format!(
                "`{shown}` is not a finite number: it is beyond the range of `f64` (about ±1.8e308)"
            ),
        ));
    }
    Ok(Expr::Const(value))
}

/// A divisor that is zero by constant folding (`x / 0`, `x / (1 - 1)`) is
/// an error at the divisor.
fn check_divisor(written: &syn::Expr, divisor: &Expr) -> syn::Result<()> {
    if divisor.constant_value() != Some(0.0) {
        return Ok(());
    }
    let message = match written {
        syn::Expr::Lit(_) => "division by zero".to_owned(),
        other => format!(
            "division by zero: the divisor `{}` is 0",
            other.to_token_stream()
        ),
    };
    Err(syn::Error::new_spanned(written, message))
}

/// The integer literal (possibly negated) of `powi`'s exponent.
/// `e` as a modeler wrote it, near enough: tokens with spaces between
/// them, but none between a function's name and its arguments.
fn written(e: &syn::Expr) -> String {
    let text = e.to_token_stream().to_string();
    let mut out = String::with_capacity(text.len());
    for (k, ch) in text.char_indices() {
        let rest = &text[k + 1..];
        let call =
            rest.starts_with('(') && out.ends_with(|c: char| c.is_alphanumeric() || c == '_');
        // `f(a , b)` and `! a` as written: `f(a, b)`, `!a` (but `a != b`).
        let tight = rest.starts_with(',') || (out.ends_with('!') && !rest.starts_with('='));
        if !(ch == ' ' && (call || tight)) {
            out.push(ch);
        }
    }
    out
}

fn integer(e: &syn::Expr) -> syn::Result<i32> {
    match e {
        syn::Expr::Lit(syn::ExprLit {
            lit: syn::Lit::Int(i),
            ..
        }) => i.base10_parse(),
        syn::Expr::Unary(syn::ExprUnary {
            op: syn::UnOp::Neg(_),
            expr,
            ..
        }) => Ok(-integer(expr)?),
        other => Err(syn::Error::new_spanned(
            other,
            "the exponent of `powi` must be an integer literal; use `pow` for other exponents",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    fn flat(src: &str) -> syn::Result<FlatModel> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        flatten(&block.models[0])
    }

    fn messages(src: &str) -> Vec<String> {
        flat(src)
            .unwrap_err()
            .into_iter()
            .map(|e| e.to_string())
            .collect()
    }

    #[test]
    fn resolves_names_to_indices() {
        let m = flat("model M { param T = 0.2, k = 2 * T; var x(init = k), y; equations { T*der(x) + x = sin(time); y = powi(x, 2); } }").unwrap();
        assert_eq!(
            m.params[1].default,
            Expr::Bin(
                BinOp::Mul,
                Box::new(Expr::Const(2.0)),
                Box::new(Expr::Param(0))
            )
        );
        assert_eq!(m.vars[0].init, Some(Expr::Param(1)));
        assert_eq!(m.equations[0].text, "T * der(x) + x = sin(time)");
        assert_eq!(m.equations[1].rhs, Expr::Powi(Box::new(Expr::Var(0)), 2));
        assert_eq!(m.state_flags(), vec![true, false]);
    }

    #[test]
    fn reports_every_error_of_a_model_at_once() {
        let msgs = messages(
            "model M { param T = 1; var x, x; equations { der(x) = foo + 1; y = atan2(x); der(T) = 1; der(x + der(x)) = 0; } }",
        );
        assert_eq!(msgs.len(), 6, "{msgs:?}");
        assert!(msgs[0].contains("`x` is declared twice"));
        assert!(msgs[1].contains("unknown identifier `foo`"));
        assert!(msgs[2].contains("unknown identifier `y`"));
        assert!(msgs[3].contains("`atan2` takes 2 arguments, but 1 was given"));
        assert!(msgs[4].contains("`T` is a parameter"));
        assert!(msgs[5].contains("`der(x + der(x))` would need a second derivative"));
    }

    #[test]
    fn unknown_equation_attributes_are_rejected() {
        let msgs =
            messages("model M { var x; equations { #[nmae(a)] der(x) = 1; #[name(b)] x = 1; } }");
        assert_eq!(msgs.len(), 1, "{msgs:?}");
        assert!(
            msgs[0].contains("unknown equation attribute `nmae`"),
            "{msgs:?}"
        );
    }

    #[test]
    fn der_of_an_expression_is_differentiated() {
        let m = flat(
            "model M { param m = 2; var x, v; equations { der(m * v * x + time) = 1; v = x; } }",
        )
        .unwrap();
        let d = |e: &Expr, dv: f64, dx: f64, t: f64| {
            let env = |n: &Expr| match n {
                Expr::Param(0) => 2.0,
                Expr::Var(1) => 3.0,
                Expr::Var(0) => 5.0,
                Expr::Der(1) => dv,
                Expr::Der(0) => dx,
                Expr::Time => t,
                other => panic!("{other:?}"),
            };
            crate::symbolic::build::eval(e, &env)
        };
        let lhs = &m.equations[0].lhs;
        // 2·(dv·5 + 3·dx) + 1.
        assert_eq!(d(lhs, 7.0, 11.0, 0.0), 2.0 * (7.0 * 5.0 + 3.0 * 11.0) + 1.0);
        let msgs = messages("model M { var x; equations { der(f(x)) = 0; } }");
        assert_eq!(
            msgs,
            [
                "`der(f(x))` needs the derivative of the user function `f`: declare a rule for it (`derivative f(..) = [..];`) or introduce a variable for the expression and differentiate that"
            ]
        );
    }

    #[test]
    fn a_doc_comment_on_an_equation_is_documentation() {
        let m = flat("model M { var x; equations { /// decays\n der(x) = -x; } }").unwrap();
        assert_eq!(m.equations[0].text, "der(x) = -x");
        let msgs = messages("model M { var x; equations { #[note] der(x) = -x; } }");
        assert!(
            msgs[0].starts_with("unknown equation attribute `note`"),
            "{msgs:?}"
        );
    }

    #[test]
    fn powers_bind_tighter_than_products_and_log_is_ln() {
        let m = flat("model M { param R = 2; var i, p, q, r; equations { p = R * i^2; q = -i^-2; r = log(i) + i^R; i = 3; } }").unwrap();
        let i = || Box::new(Expr::Var(0));
        assert_eq!(
            m.equations[0].rhs,
            Expr::Bin(
                BinOp::Mul,
                Box::new(Expr::Param(0)),
                Box::new(Expr::Powi(i(), 2))
            )
        );
        assert_eq!(m.equations[1].rhs, Expr::Powi(i(), -2).neg());
        assert_eq!(
            m.equations[2].rhs,
            Expr::Bin(
                BinOp::Add,
                Box::new(Expr::Call(Func::Ln, vec![Expr::Var(0)])),
                Box::new(Expr::Call(Func::Pow, vec![Expr::Var(0), Expr::Param(0)]))
            )
        );
        let msgs = messages("model M { var x; equations { x = 2 ^ 3 ^ 2; } }");
        assert_eq!(
            msgs,
            ["`a ^ b ^ c` is ambiguous: write `(a ^ b) ^ c` or `a ^ (b ^ c)`"]
        );
    }

    #[test]
    fn parameters_may_not_use_variables_or_time() {
        let msgs =
            messages("model M { param a = x; var x(init = time); equations { der(x) = a; } }");
        assert!(msgs[0].contains("`x` is a variable"), "{msgs:?}");
        assert!(msgs[1].contains("`time` cannot be used"), "{msgs:?}");
    }

    #[test]
    fn literals_and_zero_divisors_are_checked() {
        let msgs = messages(
            "model M { var a, b, c, d, x; equations { a = 1.0f32 * x; b = x / (2 - 2 * 1); c = 1e400; d = x / 0.5; der(x) = der(time); } }",
        );
        assert_eq!(msgs.len(), 3, "{msgs:?}");
        assert!(
            msgs[0].starts_with("`1.0f32`: numbers in models take no type suffix (`f32`)"),
            "{msgs:?}"
        );
        assert!(msgs[0].ends_with("so write `1.0`"), "{msgs:?}");
        assert_eq!(msgs[1], "division by zero: the divisor `(2 - 2 * 1)` is 0");
        assert!(
            msgs[2].starts_with("`1e400` is not a finite number"),
            "{msgs:?}"
        );
        let m = flat("model M { var x; equations { der(x) = 2 * der(time); } }").unwrap();
        assert_eq!(
            m.equations[0].rhs,
            Expr::Bin(
                BinOp::Mul,
                Box::new(Expr::Const(2.0)),
                Box::new(Expr::Const(1.0))
            )
        );
    }

    #[test]
    fn unknown_members_of_components_are_listed() {
        let block: ModelBlock = syn::parse_str(
            "connector Pin { potential v; flow i; }
             model Inductor { p: Pin; param k = 1; var u; }
             model Top { r: Inductor; var a, b, c; equations { a = r.zz; b = r.p.w; c = s.v; r.u = r; } }",
        )
        .unwrap();
        let (lib, _) = Library::build(&block, "s", &[]).unwrap();
        let msgs: Vec<String> = flatten_entry(&lib, 2)
            .unwrap_err()
            .into_iter()
            .map(|e| e.to_string())
            .collect();
        assert_eq!(
            msgs,
            [
                "`r` (an `Inductor`) has no member `zz`; its members are `k`, `p`, `u`",
                "`r.p` (a `Pin`) has no member `w`; its members are `i`, `v`",
                "unknown identifier `s.v`: model `Top` has no component `s`; its components are `r`",
                "`r` is a component (an `Inductor`), not a variable or parameter; use one of its members: `k`, `p`, `u`",
            ]
        );
    }

    #[test]
    fn user_functions_keep_their_path() {
        let m = flat("model M { var x; equations { der(x) = my::f(x, 2); } }").unwrap();
        let Expr::User(path, args) = &m.equations[0].rhs else {
            panic!()
        };
        assert_eq!(path.to_token_stream().to_string(), "my :: f");
        assert_eq!(args.len(), 2);
    }
}
