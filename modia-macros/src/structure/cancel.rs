//! Unknowns that cancel symbolically (`y - y = x`, `0 * der(x) = -x`) do
//! not count as incident: such an equation is rewritten with its like terms
//! collected before matching, so that the cancellation shows up as a
//! structural error instead of a division by zero in the generated code.
//! Equations that involve no unknown at all (`0 = 1`, `time = 1`, `y = y`)
//! are errors of their own.

use crate::diag::Errors;
use crate::flatten::FlatModel;
use crate::symbolic::{BinOp, Expr, collect};

/// The equations of a model with the unknowns that cancel out of them.
pub struct Cancellation {
    /// The model with each equation in which an unknown cancels rewritten
    /// as `collected(lhs - rhs) = 0`; `None` if nothing cancels.
    pub model: Option<FlatModel>,
    /// For each equation, the `Var`/`Der` leaves that cancel out of it.
    pub lost: Vec<Vec<Expr>>,
}

/// The distinct `Var` and `Der` leaves of an equation, in order.
fn leaves(lhs: &Expr, rhs: &Expr) -> Vec<Expr> {
    let mut out: Vec<Expr> = Vec::new();
    // By hash: a node's current balance has one leaf per connected pin.
    let mut seen = std::collections::HashSet::new();
    for side in [lhs, rhs] {
        side.visit(&mut |e| {
            let key = match *e {
                Expr::Var(v) => (false, v),
                Expr::Der(v) => (true, v),
                _ => return,
            };
            if seen.insert(key) {
                out.push(e.clone());
            }
        });
    }
    out
}

/// Collects the like terms of every equation of `model` except the
/// `skip`ped ones (equations a slot may replace stay as written).
pub fn cancel(model: &FlatModel, skip: &[usize]) -> Cancellation {
    let mut lost = vec![Vec::new(); model.equations.len()];
    let mut rewritten = Vec::new();
    for (e, eq) in model.equations.iter().enumerate() {
        if skip.contains(&e) {
            continue;
        }
        let before = leaves(&eq.lhs, &eq.rhs);
        let residual = Expr::bin(BinOp::Sub, eq.lhs.clone(), eq.rhs.clone());
        let simplified = collect::simplify(&residual);
        let after = leaves(&simplified, &Expr::Const(0.0));
        if after.len() < before.len() {
            lost[e] = before.into_iter().filter(|l| !after.contains(l)).collect();
            rewritten.push((e, simplified));
        }
    }
    if rewritten.is_empty() {
        return Cancellation { model: None, lost };
    }
    let mut simplified = model.clone();
    for (e, lhs) in rewritten {
        simplified.equations[e].lhs = lhs;
        simplified.equations[e].rhs = Expr::Const(0.0);
    }
    Cancellation {
        model: Some(simplified),
        lost,
    }
}

impl Cancellation {
    /// The model to causalize: the rewritten one, or `original`.
    pub fn model<'a>(&'a self, original: &'a FlatModel) -> &'a FlatModel {
        self.model.as_ref().unwrap_or(original)
    }

    fn shown(original: &FlatModel, leaves: &[Expr]) -> String {
        let names: Vec<String> = leaves
            .iter()
            .map(|l| format!("`{}`", original.print(l)))
            .collect();
        names.join(", ")
    }

    /// Errors for equations without unknowns and for derivatives that
    /// cancel out of every equation that contains them.
    pub fn check(&self, original: &FlatModel) -> syn::Result<()> {
        let mut errors = Errors::default();
        let model = self.model(original);
        for (e, eq) in model.equations.iter().enumerate() {
            if !leaves(&eq.lhs, &eq.rhs).is_empty() {
                continue;
            }
            let written = &original.equations[e];
            let message = if !self.lost[e].is_empty() {
                format!(
                    "equation `{}` determines no unknown: {} cancels out of it (its terms add up to zero); remove it, or write the relation it should state",
                    written.text,
                    Self::shown(original, &self.lost[e])
                )
            } else if written.lhs.any(&|s| *s == Expr::Time)
                || written.rhs.any(&|s| *s == Expr::Time)
            {
                format!(
                    "equation `{}` has no unknown: `time` is the independent variable, which an equation cannot assign; an equation must involve a variable",
                    written.text
                )
            } else {
                format!(
                    "equation `{}` has no unknown: it involves only constants and parameters, so it determines no variable; remove it, or declare the unknown it should determine with `var`",
                    written.text
                )
            };
            errors.spanned(&written.tokens, message);
        }
        let was_state = original.state_flags();
        let is_state = model.state_flags();
        for (e, lost) in self.lost.iter().enumerate() {
            for leaf in lost {
                let Expr::Der(v) = *leaf else { continue };
                if was_state[v] && !is_state[v] {
                    let written = &original.equations[e];
                    let der = original.print(leaf);
                    errors.spanned(
                        &written.tokens,
                        format!(
                            "`{der}` cancels out of equation `{}` (its terms add up to zero), and no other equation contains it, so nothing determines `{der}`; write the equation without the terms that cancel",
                            written.text
                        ),
                    );
                }
            }
        }
        errors.take()
    }

    /// `err` with a note at each equation out of which an unknown cancels,
    /// which explains structural errors that name it.
    pub fn explain(&self, original: &FlatModel, err: syn::Error) -> syn::Error {
        let mut errors = Errors::default();
        errors.push(err);
        for (e, lost) in self.lost.iter().enumerate() {
            if lost.is_empty() {
                continue;
            }
            let written = &original.equations[e];
            let verb = if lost.len() == 1 { "cancels" } else { "cancel" };
            errors.spanned(
                &written.tokens,
                format!(
                    "{} {verb} out of equation `{}` (its terms add up to zero), so the equation does not determine {}",
                    Self::shown(original, lost),
                    written.text,
                    if lost.len() == 1 { "it" } else { "them" }
                ),
            );
        }
        errors.take().expect_err("an error was pushed")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flatten::flatten;
    use crate::syntax::ModelBlock;

    fn flat(src: &str) -> FlatModel {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        flatten(&block.models[0]).unwrap()
    }

    fn check(src: &str) -> Vec<String> {
        let model = flat(src);
        match cancel(&model, &[]).check(&model) {
            Ok(()) => Vec::new(),
            Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
        }
    }

    #[test]
    fn an_unknown_that_cancels_is_dropped_from_its_equation() {
        let model = flat("model M { var x, y; equations { y - y = x; y = 2; } }");
        let c = cancel(&model, &[]);
        assert_eq!(c.lost, [vec![Expr::Var(1)], vec![]]);
        let m = c.model.unwrap();
        assert_eq!(m.equations[0].lhs, Expr::Neg(Box::new(Expr::Var(0))));
        assert_eq!(m.equations[0].rhs, Expr::Const(0.0));
        assert_eq!(m.equations[0].text, "y - y = x");
        // Nothing cancels: nothing is rewritten.
        let model = flat("model M { var x, y; equations { y - 2 * x = x; y = 2; } }");
        assert!(cancel(&model, &[]).model.is_none());
        // A skipped equation stays as written.
        let model = flat("model M { var x, y; equations { y - y = x; y = 2; } }");
        assert!(cancel(&model, &[0]).model.is_none());
    }

    #[test]
    fn equations_without_unknowns_are_named() {
        let msgs = check(
            "model M { param p = 1; var x, y; equations { der(x) = -x; 0 = 1; p = 2; time = 1; y = y; } }",
        );
        assert_eq!(msgs.len(), 4, "{msgs:?}");
        assert!(
            msgs[0].starts_with(
                "equation `0 = 1` has no unknown: it involves only constants and parameters"
            ),
            "{msgs:?}"
        );
        assert!(
            msgs[1].starts_with("equation `p = 2` has no unknown"),
            "{msgs:?}"
        );
        assert!(
            msgs[2].contains("`time` is the independent variable, which an equation cannot assign"),
            "{msgs:?}"
        );
        assert!(
            msgs[3].starts_with("equation `y = y` determines no unknown: `y` cancels out of it"),
            "{msgs:?}"
        );
    }

    #[test]
    fn a_derivative_that_cancels_everywhere_is_an_error() {
        let msgs = check("model M { var x(init = 1); equations { 0 * der(x) = -x; } }");
        assert_eq!(msgs.len(), 1, "{msgs:?}");
        assert!(
            msgs[0].starts_with("`der(x)` cancels out of equation `0 * der(x) = -x`"),
            "{msgs:?}"
        );
        // Where it remains in another equation, `x` is still a state.
        assert!(check("model M { var x(init = 1), y; equations { der(x) = -x; y + der(x) - der(x) = 1; } }").is_empty());
        // A state that only appears as a value is a constraint, not an error.
        assert!(check("model M { var x, v; equations { der(x) = v; x = sin(time); } }").is_empty());
    }
}
