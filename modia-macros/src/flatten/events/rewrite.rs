//! Rewriting expressions for events: `pre(v)` becomes `v`, `noEvent(e)`
//! becomes `e` compiled literally, `abs`/`sign`/`min`/`max` of variables
//! become `if`s on relations, and relations on variables in `if`
//! conditions read their modes.

use super::Lowering;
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

/// Whether `e` depends on a variable or derivative (not only on `time`,
/// parameters and constants).
fn varies(e: &Expr) -> bool {
    e.any(&|s| matches!(s, Expr::Var(_) | Expr::Der(_)))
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
            let negative = pick(CmpOp::Lt, e, &zero, Expr::Const(-1.0), zero.clone());
            pick(CmpOp::Gt, e, &zero, Expr::Const(1.0), negative)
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
                let frozen = if place == Place::Equation && args.iter().any(varies) {
                    as_branches(*f, &args, &mut |op, a, b| {
                        self.freeze(Cond::Cmp(op, a.clone(), b.clone()), tokens)
                    })
                } else {
                    None
                };
                frozen.unwrap_or_else(|| Expr::Call(*f, args))
            }
            Expr::If(c, a, b) => {
                let mut c = self.rewrite_cond(c, place, tokens);
                if place == Place::Equation {
                    c = self.freeze(c, tokens);
                }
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

    /// `c` with each relation on variables replaced by `mode > 0.5`.
    fn freeze(&mut self, c: Cond, tokens: &TokenStream) -> Cond {
        match c {
            Cond::Cmp(op, a, b) if varies(&a) || varies(&b) => {
                let k = self.relation(op, a, b, tokens);
                Cond::Cmp(CmpOp::Gt, Expr::Var(self.relations[k].3), Expr::Const(0.5))
            }
            Cond::Cmp(..) => c,
            Cond::And(a, b) => Cond::And(
                Box::new(self.freeze(*a, tokens)),
                Box::new(self.freeze(*b, tokens)),
            ),
            Cond::Or(a, b) => Cond::Or(
                Box::new(self.freeze(*a, tokens)),
                Box::new(self.freeze(*b, tokens)),
            ),
            Cond::Not(a) => Cond::Not(Box::new(self.freeze(*a, tokens))),
        }
    }

    /// The operands of every comparison of `c` rewritten for `place`.
    fn rewrite_cond(&mut self, c: &Cond, place: Place, tokens: &TokenStream) -> Cond {
        match c {
            Cond::Cmp(op, a, b) => Cond::Cmp(
                *op,
                self.rewrite(a, place, tokens),
                self.rewrite(b, place, tokens),
            ),
            Cond::And(a, b) => Cond::And(
                Box::new(self.rewrite_cond(a, place, tokens)),
                Box::new(self.rewrite_cond(b, place, tokens)),
            ),
            Cond::Or(a, b) => Cond::Or(
                Box::new(self.rewrite_cond(a, place, tokens)),
                Box::new(self.rewrite_cond(b, place, tokens)),
            ),
            Cond::Not(a) => Cond::Not(Box::new(self.rewrite_cond(a, place, tokens))),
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
                self.errors.spanned(
                    path,
                    format!("`{name}()` can only be used in the condition of a `when` clause (`when {name}(..) {{ .. }}`)"),
                );
                Expr::Const(0.0)
            }
        }
    }
}
