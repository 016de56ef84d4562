//! Rewriting expressions for events: `pre(v)` becomes `v`, `noEvent(e)`
//! becomes `e` compiled literally, `abs`/`sign`/`min`/`max` of variables
//! become `if`s on relations, `floor`/`ceil` of variables read discrete
//! states, and relations on variables in `if` conditions read their modes.

use super::{Lowering, rounding};
use crate::symbolic::{CmpOp, Cond, Expr, Func};
use proc_macro2::TokenStream;

/// Where an expression stands, which decides what its relations become.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// In a model equation: relations on variables are events.
    Equation,
    /// Inside `noEvent(..)`: compiled literally.
    NoEvent,
    /// In a `when` clause, which is evaluated at events only: compiled
    /// literally, and `pre(v)` is `v` for every variable.
    When,
}

/// The functions that only the event language gives a meaning.
const MARKERS: [&str; 5] = ["pre", "noEvent", "sample", "initial", "terminal"];

/// Why `sample`, `initial` or `terminal` (`name`) is misplaced.
pub(in crate::flatten) fn only_in_when(name: &str) -> String {
    let call = if name == "sample" {
        "sample(start, interval)"
    } else {
        &format!("{name}()")
    };
    format!(
        "`{call}` can only be used in the condition of a `when` clause (`when {call} {{ .. }}`)"
    )
}

/// Whether `e` is `noEvent(..)` (the flattener marks both operands of a
/// relation written inside `noEvent` so).
fn is_no_event(e: &Expr) -> bool {
    matches!(e, Expr::User(path, _) if path.is_ident("noEvent"))
}

/// Whether `e` changes during a solve: it depends on a variable, a
/// derivative or `time` (not only on parameters and constants).
fn varies(e: &Expr) -> bool {
    e.any(&|s| matches!(s, Expr::Var(_) | Expr::Der(_) | Expr::Time))
}

/// Whether `a ⋚ b` is a time event: `time` itself on one side, parameters
/// and constants on the other (the solver steps onto those times, see
/// `codegen::events::event_times`); every other relation that varies is a
/// state event, `sin(w * time) > 0` included.
fn is_time_event(a: &Expr, b: &Expr) -> bool {
    match (a, b) {
        (Expr::Time, e) | (e, Expr::Time) => !varies(e),
        _ => false,
    }
}

/// `abs`, `sign`, `min`, `max` of `args` as `if`s on relations (`abs(e)`
/// is `if e >= 0 { e } else { -e }`), each condition made by `cmp`; `None`
/// for other functions.
fn as_branches(
    f: Func,
    args: &[Expr],
    cmp: &mut impl FnMut(CmpOp, &Expr, &Expr) -> Cond,
) -> Option<Expr> {
    let mut pick = |op: CmpOp, a: &Expr, b: &Expr, then: Expr, other: Expr| {
        Expr::If(Box::new(cmp(op, a, b)), Box::new(then), Box::new(other))
    };
    let zero = Expr::Const(0.0);
    Some(match (f, args) {
        (Func::Abs, [e]) => pick(CmpOp::Ge, e, &zero, e.clone(), e.clone().neg()),
        (Func::Sign, [e]) => {
            let (positive, negative) = (cmp(CmpOp::Gt, e, &zero), cmp(CmpOp::Lt, e, &zero));
            let branch = |c: Cond, then: f64, other: Expr| {
                Expr::If(Box::new(c), Box::new(Expr::Const(then)), Box::new(other))
            };
            branch(positive, 1.0, branch(negative, -1.0, zero))
        }
        (Func::Min, [a, b]) => pick(CmpOp::Le, a, b, a.clone(), b.clone()),
        (Func::Max, [a, b]) => pick(CmpOp::Ge, a, b, a.clone(), b.clone()),
        _ => return None,
    })
}

impl Lowering {
    /// `e` rewritten for `place`; misuses of `pre`, `noEvent`, `sample`,
    /// `initial` and `terminal` are recorded, with `0` in their place. New
    /// equations point at `tokens`.
    pub(super) fn rewrite(&mut self, e: &Expr, place: Place, tokens: &TokenStream) -> Expr {
        crate::stack::deep(|| self.rewrite_one(e, place, tokens))
    }

    fn rewrite_one(&mut self, e: &Expr, place: Place, tokens: &TokenStream) -> Expr {
        let all = |args: &[Expr], this: &mut Self, place| -> Vec<Expr> {
            args.iter()
                .map(|a| this.rewrite(a, place, tokens))
                .collect()
        };
        match e {
            Expr::User(path, args) => match path.get_ident().map(|i| i.to_string()) {
                Some(name) if MARKERS.contains(&name.as_str()) => {
                    self.marker(&name, path, args, place, tokens)
                }
                _ => Expr::User(path.clone(), all(args, self, place)),
            },
            Expr::Call(f, args) => {
                let args = all(args, self, place);
                if place == Place::Equation
                    && let Some(arg) = rounding::event_argument(*f, &args)
                {
                    return self.rounded(*f, arg.clone(), tokens);
                }
                let frozen = if place == Place::Equation && args.iter().any(varies) {
                    as_branches(*f, &args, &mut |op, a, b| {
                        self.freeze(op, a.clone(), b.clone(), tokens)
                    })
                } else {
                    None
                };
                frozen.unwrap_or_else(|| Expr::Call(*f, args))
            }
            Expr::If(c, a, b) => {
                let c = self.condition(c, place, tokens);
                Expr::If(
                    Box::new(c),
                    Box::new(self.rewrite(a, place, tokens)),
                    Box::new(self.rewrite(b, place, tokens)),
                )
            }
            Expr::Neg(a) => Expr::Neg(Box::new(self.rewrite(a, place, tokens))),
            Expr::Bin(op, a, b) => Expr::Bin(
                *op,
                Box::new(self.rewrite(a, place, tokens)),
                Box::new(self.rewrite(b, place, tokens)),
            ),
            Expr::Powi(a, n) => Expr::Powi(Box::new(self.rewrite(a, place, tokens)), *n),
            Expr::Const(_)
            | Expr::Time
            | Expr::Param(_)
            | Expr::Var(_)
            | Expr::Der(_)
            | Expr::Shared(_) => e.clone(),
        }
    }

    /// `a op b` as it reads in an equation: `mode > 0.5` of its relation
    /// if `a` or `b` varies and it is not a time event, else as it is.
    fn freeze(&mut self, op: CmpOp, a: Expr, b: Expr, tokens: &TokenStream) -> Cond {
        if !(varies(&a) || varies(&b)) || is_time_event(&a, &b) {
            return Cond::Cmp(op, a, b);
        }
        let k = self.relation(op, a, b, tokens);
        Cond::Cmp(CmpOp::Gt, Expr::Var(self.relations[k].3), Expr::Const(0.5))
    }

    /// The condition `c` of an `if` rewritten for `place`, its relations
    /// frozen in an equation unless they are marked by `noEvent`.
    fn condition(&mut self, c: &Cond, place: Place, tokens: &TokenStream) -> Cond {
        let both = |a: &Cond, b: &Cond, this: &mut Self| {
            (
                Box::new(this.condition(a, place, tokens)),
                Box::new(this.condition(b, place, tokens)),
            )
        };
        match c {
            Cond::Cmp(op, a, b) => {
                let literal = place != Place::Equation || is_no_event(a) || is_no_event(b);
                let (a, b) = (
                    self.rewrite(a, place, tokens),
                    self.rewrite(b, place, tokens),
                );
                if literal {
                    Cond::Cmp(*op, a, b)
                } else {
                    self.freeze(*op, a, b, tokens)
                }
            }
            Cond::And(a, b) => {
                let (a, b) = both(a, b, self);
                Cond::And(a, b)
            }
            Cond::Or(a, b) => {
                let (a, b) = both(a, b, self);
                Cond::Or(a, b)
            }
            Cond::Not(a) => Cond::Not(Box::new(self.condition(a, place, tokens))),
        }
    }

    /// `pre(v)`, `noEvent(e)`, or a clock or `initial()`/`terminal()`
    /// outside a `when` condition (an error).
    fn marker(
        &mut self,
        name: &str,
        path: &syn::Path,
        args: &[Expr],
        place: Place,
        tokens: &TokenStream,
    ) -> Expr {
        match (name, args) {
            ("noEvent", [e]) => {
                let inner = if place == Place::When {
                    Place::When
                } else {
                    Place::NoEvent
                };
                self.rewrite(e, inner, tokens)
            }
            ("noEvent", _) => {
                self.errors
                    .spanned(path, "`noEvent` takes 1 argument: `noEvent(expression)`");
                Expr::Const(0.0)
            }
            ("pre", [Expr::Var(v)]) => {
                if place != Place::When && !self.readable[*v] {
                    let name = &self.model.vars[*v].name;
                    self.errors.spanned(
                        path,
                        format!("`pre({name})`: `{name}` is neither a state nor a discrete variable, so outside a `when` clause it has no value of its own before an event; use `{name}` itself, or `pre` of a state or a `discrete var`"),
                    );
                }
                Expr::Var(*v)
            }
            ("pre", _) => {
                self.errors.spanned(
                    path,
                    "`pre` takes one variable: `pre(v)` is the value of `v` just before an event",
                );
                Expr::Const(0.0)
            }
            _ => {
                self.errors.spanned(path, only_in_when(name));
                Expr::Const(0.0)
            }
        }
    }
}
