//! The dimensional check of a flat model: every equation, with the units
//! of its variables and parameters as declared, must have the same unit on
//! both sides, and so must the terms of a sum, the arguments of `min` and
//! `max`, the branches of an `if`, the sides of a comparison and the
//! connected variables of ports.
//!
//! What has no declared unit is not checked: a variable or parameter
//! without a unit, a user function's result, and a term that contains
//! either; a number alone in a sum is any unit (`x + 1`, as OpenModelica
//! accepts it) and a number in a product a dimensionless factor (`2 * x`
//! has the unit of `x`). `time` is in seconds and `der(x)` has the unit of
//! `x` per second, but they alone never make an error: a model without
//! units is never rejected. The same dimension at another scale (`km`
//! against `m`) is an error too, since the numbers would be silently off.

use super::{Dimension, Unit};
use crate::diag::Errors;
use crate::flatten::{ConnectionSet, FlatModel};
use crate::symbolic::{BinOp, Cond, Expr, Func};

/// Reports, at each equation, the first place where it is dimensionally
/// inconsistent, and at each `connect` ports whose variables carry
/// different units. A model that declares no unit is not looked at.
pub fn check(model: &FlatModel, errors: &mut Errors) {
    let declares = |u: &Option<Unit>| u.is_some();
    if !model.vars.iter().any(|v| declares(&v.unit))
        && !model.params.iter().any(|p| declares(&p.unit))
    {
        return;
    }
    let mut in_bad_sets = vec![false; model.vars.len()];
    for set in &model.connection_sets {
        if let Err(message) = connection(model, set) {
            errors.spanned(&set.tokens, message);
            set.variables.iter().for_each(|&v| in_bad_sets[v] = true);
        }
    }
    let checker = Checker {
        model,
        print: Box::new(model.printer()),
    };
    for eq in &model.equations {
        // The equations of a connection already reported.
        let mut only_bad = true;
        for side in [&eq.lhs, &eq.rhs] {
            side.visit(&mut |e| {
                if let Expr::Var(v) | Expr::Der(v) = e {
                    only_bad &= in_bad_sets[*v];
                }
            });
        }
        if only_bad && in_bad_sets.iter().any(|&b| b) {
            continue;
        }
        let result = checker.infer(&eq.lhs).and_then(|left| {
            let right = checker.infer(&eq.rhs)?;
            agree(left, right, |a, b| {
                format!("the left side has unit {a}, the right side {b}")
            })
        });
        if let Err(message) = result {
            errors.spanned(&eq.tokens, format!("equation `{}`: {message}", eq.text));
        }
    }
}

/// The first pair of variables of the same name in two ports of `set`
/// whose declared units differ.
fn connection(model: &FlatModel, set: &ConnectionSet) -> Result<(), String> {
    // Each variable's port, the longest connector name that prefixes it.
    let port_of = |name: &str| {
        (set.connectors.iter())
            .filter(|c| name.len() > c.len() && name.starts_with(c.as_str()))
            .filter(|c| name.as_bytes()[c.len()] == b'.')
            .max_by_key(|c| c.len())
    };
    let mut seen: Vec<(&str, &str, &Unit)> = Vec::new();
    for &v in &set.variables {
        let var = &model.vars[v];
        let (Some(unit), Some(port)) = (&var.unit, port_of(&var.name)) else {
            continue;
        };
        let local = &var.name[port.len() + 1..];
        match seen.iter().find(|(l, _, _)| *l == local) {
            Some((_, other, first)) if !first.dimension.same_unit(&unit.dimension) => {
                return Err(format!(
                    "the ports `{other}` and `{port}` are connected, but their variables `{local}` have different units: `{other}.{local}` is in {}, `{port}.{local}` in {}",
                    show_unit(first),
                    show_unit(unit)
                ));
            }
            Some(_) => {}
            None => seen.push((local, port, unit)),
        }
    }
    Ok(())
}

/// A declared unit as messages write it: `V (kg.m2/(s3.A))`.
fn show_unit(unit: &Unit) -> String {
    show(&Known {
        dimension: unit.dimension,
        text: Some(unit.text.clone()),
        declared: true,
    })
}

/// What the check knows of the unit of an expression.
#[derive(Debug, Clone, PartialEq)]
enum Quantity {
    /// Not known: not checked.
    Unknown,
    /// A number: any unit in a sum, a dimensionless factor in a product.
    Literal,
    /// A known unit.
    Known(Known),
}

/// A known unit and how to write it.
#[derive(Debug, Clone, PartialEq)]
struct Known {
    dimension: Dimension,
    /// The unit composed of the declared ones as written (`Ohm.A3`), where
    /// every part has one.
    text: Option<String>,
    /// Whether a declared unit contributes (not only `time`): only then
    /// can a mismatch be an error.
    declared: bool,
}

/// A known unit as messages write it: as composed from the declared ones
/// and in base units, `Ohm.A3 (kg.m2.A/s3)`, or only the latter where they
/// are the same or nothing was written.
fn show(k: &Known) -> String {
    let base = k.dimension.to_string();
    match &k.text {
        Some(text) if *text != base => format!("{text} ({base})"),
        _ => base,
    }
}

/// `a` and `b`, which must have the same unit (the sides of an equation,
/// the terms of a sum): the unit they share, or the error that `what`
/// words with the two units.
fn agree(
    a: Quantity,
    b: Quantity,
    what: impl Fn(&str, &str) -> String,
) -> Result<Quantity, String> {
    match (a, b) {
        (Quantity::Unknown, _) | (_, Quantity::Unknown) => Ok(Quantity::Unknown),
        (Quantity::Literal, other) | (other, Quantity::Literal) => Ok(other),
        (Quantity::Known(a), Quantity::Known(b)) => {
            if !(a.declared || b.declared) || a.dimension.same_unit(&b.dimension) {
                let text = a.text.clone().or(b.text);
                return Ok(Quantity::Known(Known {
                    text,
                    declared: a.declared || b.declared,
                    ..a
                }));
            }
            let message = what(&show(&a), &show(&b));
            if !a.dimension.same_dimension(&b.dimension) {
                return Err(message);
            }
            let name = |k: &Known| k.text.clone().unwrap_or_else(|| k.dimension.to_string());
            Err(format!(
                "{message}: unit mismatch: {} vs {}, the same dimension at another scale, so the numbers would be wrong; declare both in one unit, or convert with a parameter whose unit is the ratio (`param k(unit = \"m/km\") = 1000;` makes `k * x` of `x` in km a value in m)",
                name(&a),
                name(&b)
            ))
        }
    }
}

/// `text` as a factor of a product or quotient: in parentheses if it is a
/// quotient itself.
fn factor(text: &str) -> String {
    if text.contains('/') {
        format!("({text})")
    } else {
        text.to_owned()
    }
}

/// The product (`divide` false) or quotient of two known units.
fn combine(a: &Known, b: &Known, divide: bool) -> Known {
    let text = match (&a.text, &b.text) {
        (Some(x), Some(y)) if divide && (y.contains('.') || y.contains('/')) => {
            Some(format!("{}/({y})", factor(x)))
        }
        (Some(x), Some(y)) if divide => Some(format!("{}/{y}", factor(x))),
        (Some(x), Some(y)) => Some(format!("{}.{}", factor(x), factor(y))),
        _ => None,
    };
    Known {
        dimension: if divide {
            a.dimension.div(b.dimension)
        } else {
            a.dimension.mul(b.dimension)
        },
        text,
        declared: a.declared || b.declared,
    }
}

/// `k` to the power `n`: `A3`, `(N.m)2`.
fn power(k: &Known, n: i32) -> Known {
    let text = k.text.as_ref().map(|t| {
        if t.chars().all(|c| c.is_ascii_alphabetic()) {
            format!("{t}{n}")
        } else {
            format!("({t}){n}")
        }
    });
    Known {
        dimension: k.dimension.powi(n),
        text,
        declared: k.declared,
    }
}

/// Infers the units of the expressions of one model.
struct Checker<'a> {
    model: &'a FlatModel,
    print: Box<dyn Fn(&Expr) -> String + 'a>,
}

impl Checker<'_> {
    /// A declared unit, or unknown.
    fn declared(unit: &Option<Unit>) -> Quantity {
        match unit {
            Some(u) => Quantity::Known(Known {
                dimension: u.dimension,
                text: Some(u.text.clone()),
                declared: true,
            }),
            None => Quantity::Unknown,
        }
    }

    /// The unit of `e`, or the first inconsistency in it.
    fn infer(&self, e: &Expr) -> Result<Quantity, String> {
        crate::stack::deep(|| self.infer_one(e))
    }

    fn infer_one(&self, e: &Expr) -> Result<Quantity, String> {
        Ok(match e {
            Expr::Const(_) => Quantity::Literal,
            Expr::Time => Quantity::Known(Known {
                dimension: Dimension::SECOND,
                text: Some("s".to_owned()),
                declared: false,
            }),
            Expr::Param(i) => Self::declared(&self.model.params[*i].unit),
            Expr::Var(i) => Self::declared(&self.model.vars[*i].unit),
            Expr::Der(i) => match Self::declared(&self.model.vars[*i].unit) {
                Quantity::Known(k) => Quantity::Known(combine(
                    &k,
                    &Known {
                        dimension: Dimension::SECOND,
                        text: Some("s".to_owned()),
                        declared: true,
                    },
                    true,
                )),
                other => other,
            },
            Expr::Neg(a) => self.infer(a)?,
            Expr::Bin(op, a, b) => self.binary(e, *op, self.infer(a)?, self.infer(b)?)?,
            Expr::Powi(a, n) => match self.infer(a)? {
                Quantity::Known(k) => Quantity::Known(power(&k, *n)),
                other => other,
            },
            Expr::Call(f, args) => self.call(e, *f, args)?,
            Expr::User(..) | Expr::Shared(_) => Quantity::Unknown,
            Expr::If(c, a, b) => {
                self.cond(c)?;
                agree(self.infer(a)?, self.infer(b)?, |x, y| {
                    format!(
                        "the branches of `{}` have units {x} and {y}",
                        (self.print)(e)
                    )
                })?
            }
        })
    }

    fn binary(&self, e: &Expr, op: BinOp, a: Quantity, b: Quantity) -> Result<Quantity, String> {
        let shown = || (self.print)(e);
        Ok(match (op, a, b) {
            (BinOp::Add, a, b) => agree(a, b, |x, y| format!("`{}` adds {x} to {y}", shown()))?,
            (BinOp::Sub, a, b) => {
                agree(a, b, |x, y| format!("`{}` subtracts {y} from {x}", shown()))?
            }
            (_, Quantity::Unknown, _) | (_, _, Quantity::Unknown) => Quantity::Unknown,
            (_, Quantity::Literal, Quantity::Literal) => Quantity::Literal,
            (BinOp::Mul, Quantity::Literal, k) | (_, k, Quantity::Literal) => k,
            (BinOp::Mul, Quantity::Known(a), Quantity::Known(b)) => {
                Quantity::Known(combine(&a, &b, false))
            }
            (BinOp::Div, Quantity::Literal, Quantity::Known(b)) => {
                Quantity::Known(combine(&dimensionless(b.declared), &b, true))
            }
            (BinOp::Div, Quantity::Known(a), Quantity::Known(b)) => {
                Quantity::Known(combine(&a, &b, true))
            }
        })
    }

    fn call(&self, e: &Expr, f: Func, args: &[Expr]) -> Result<Quantity, String> {
        let shown = || (self.print)(e);
        let arg = self.infer(&args[0])?;
        Ok(match f {
            Func::Abs | Func::Floor | Func::Ceil => arg,
            Func::Min | Func::Max => agree(arg, self.infer(&args[1])?, |x, y| {
                format!("the arguments of `{}` have units {x} and {y}", shown())
            })?,
            Func::Atan2 => {
                let both = agree(arg, self.infer(&args[1])?, |x, y| {
                    format!("the arguments of `{}` have units {x} and {y}", shown())
                })?;
                of_dimensionless(both)
            }
            Func::Sign => of_dimensionless(arg),
            Func::Sqrt => match arg {
                Quantity::Known(k) => match k.dimension.sqrt() {
                    Some(dimension) => Quantity::Known(Known {
                        dimension,
                        text: k.text.map(|t| format!("sqrt({t})")),
                        declared: k.declared,
                    }),
                    None if !k.declared => Quantity::Unknown,
                    None => {
                        return Err(format!(
                            "`{}` takes the square root of {}, which has an odd exponent",
                            shown(),
                            show(&k)
                        ));
                    }
                },
                other => other,
            },
            Func::Pow => {
                let exponent = self.infer(&args[1])?;
                self.dimensionless_argument(&shown, &exponent, "its exponent")?;
                match (&arg, &args[1]) {
                    (Quantity::Known(k), Expr::Const(c)) => self.real_power(&shown, k, *c)?,
                    _ => {
                        self.dimensionless_argument(&shown, &arg, "its base")?;
                        of_dimensionless(arg)
                    }
                }
            }
            Func::Sin
            | Func::Cos
            | Func::Tan
            | Func::Asin
            | Func::Acos
            | Func::Atan
            | Func::Sinh
            | Func::Cosh
            | Func::Tanh
            | Func::Exp
            | Func::Ln => {
                self.dimensionless_argument(&shown, &arg, "its argument")?;
                of_dimensionless(arg)
            }
        })
    }

    /// Requires `q` (a function's `what`) to be dimensionless and unscaled
    /// (`rad` or `1`, not `deg`), if a declared unit contributes to it.
    fn dimensionless_argument(
        &self,
        shown: &dyn Fn() -> String,
        q: &Quantity,
        what: &str,
    ) -> Result<(), String> {
        match q {
            Quantity::Known(k) if k.declared && !k.dimension.same_unit(&Dimension::ONE) => {
                Err(format!(
                    "`{}` needs {what} dimensionless (rad or 1), but it has unit {}",
                    shown(),
                    show(k)
                ))
            }
            _ => Ok(()),
        }
    }

    /// `k` to the power `c`, a number: each exponent times `c` must be an
    /// integer (`(m2)^0.5` is `m`).
    fn real_power(
        &self,
        shown: &dyn Fn() -> String,
        k: &Known,
        c: f64,
    ) -> Result<Quantity, String> {
        let exponents = k.dimension.exponents.map(|e| f64::from(e) * c);
        if exponents.iter().all(|e| e.fract() == 0.0) {
            return Ok(Quantity::Known(Known {
                dimension: Dimension {
                    exponents: exponents.map(|e| e as i32),
                    scale: k.dimension.scale.powf(c),
                },
                text: None,
                declared: k.declared,
            }));
        }
        if !k.declared {
            return Ok(Quantity::Unknown);
        }
        Err(format!(
            "`{}` raises {} to the power {}, which gives no unit with integer exponents",
            shown(),
            show(k),
            crate::flatten::format_number(c)
        ))
    }

    fn cond(&self, c: &Cond) -> Result<(), String> {
        match c {
            Cond::Cmp(op, a, b) => {
                let shown = || self.model.print_relation(*op, a, b);
                agree(self.infer(a)?, self.infer(b)?, |x, y| {
                    format!("`{}` compares {x} with {y}", shown())
                })
                .map(|_| ())
            }
            Cond::And(a, b) | Cond::Or(a, b) => self.cond(a).and_then(|_| self.cond(b)),
            Cond::Not(a) => self.cond(a),
        }
    }
}

/// The unit `1`, declared or not.
fn dimensionless(declared: bool) -> Known {
    Known {
        dimension: Dimension::ONE,
        text: None,
        declared,
    }
}

/// The result of a function whose result is dimensionless: unknown for an
/// unknown argument, a number for a number.
fn of_dimensionless(arg: Quantity) -> Quantity {
    match arg {
        Quantity::Known(k) => Quantity::Known(dimensionless(k.declared)),
        other => other,
    }
}

#[cfg(test)]
mod tests {
    /// The messages of flattening the last model of `src` (which checks
    /// units), none if it is accepted.
    fn messages(src: &str) -> Vec<String> {
        let block: crate::syntax::ModelBlock = syn::parse_str(src).unwrap();
        let (lib, _) = crate::flatten::Library::build(&block, "s", &[]).unwrap();
        match crate::flatten::flatten_entry(&lib, lib.entries.len() - 1) {
            Ok(_) => Vec::new(),
            Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
        }
    }

    /// The one message for the equations of a model with `decls`.
    fn error(decls: &str, equations: &str) -> String {
        let errors = messages(&format!(
            "model M {{ {decls} equations {{ {equations} }} }}"
        ));
        assert_eq!(errors.len(), 1, "{errors:?}");
        errors[0].clone()
    }

    fn accepts(decls: &str, equations: &str) {
        let errors = messages(&format!(
            "model M {{ {decls} equations {{ {equations} }} }}"
        ));
        assert!(errors.is_empty(), "{errors:?}");
    }

    const CIRCUIT: &str = r#"param R(unit = "Ohm") = 10.0; param C(unit = "F") = 1e-3;
        var v(unit = "V"), i(unit = "A"), u;"#;

    #[test]
    fn a_consistent_model_with_units_is_accepted() {
        accepts(CIRCUIT, "v = R * i; C * der(v) = i; u = 2 * v;");
        // Numbers as factors are dimensionless, alone in a sum any unit.
        accepts(CIRCUIT, "v = 2 * R * i / 4 + 1; der(v) = i / C - 0.5;");
        // Prefixed and composite units agree with their definitions.
        accepts(
            r#"param k(unit = "N.m/rad") = 2.0; var phi(unit = "rad"), tau(unit = "J");"#,
            "tau = k * phi; phi = tau / k;",
        );
        accepts(
            r#"param L(unit = "mH") = 1.0; var i(unit = "mA"), v(unit = "uV");"#,
            "v = L * der(i);",
        );
    }

    #[test]
    fn adding_volts_to_amperes_names_the_equation_and_both_units() {
        assert_eq!(
            error(CIRCUIT, "v = R * i + i; C * der(v) = i;"),
            "equation `v = R * i + i`: `R * i + i` adds Ohm.A (kg.m2/(s3.A)) to A"
        );
        assert_eq!(
            error(CIRCUIT, "v = R * i; C * der(v) = i - v;"),
            "equation `C * der(v) = i - v`: `i - v` subtracts V (kg.m2/(s3.A)) from A"
        );
    }

    #[test]
    fn a_wrong_exponent_names_both_sides() {
        assert_eq!(
            error(CIRCUIT, "v = R * i^3; C * der(v) = i;"),
            "equation `v = R * powi(i, 3)`: the left side has unit V (kg.m2/(s3.A)), the right side Ohm.A3 (kg.m2.A/s3)"
        );
        // der(v) is v per second.
        assert_eq!(
            error(CIRCUIT, "v = R * i; der(v) = i;"),
            "equation `der(v) = i`: the left side has unit V/s (kg.m2/(s4.A)), the right side A"
        );
    }

    #[test]
    fn another_scale_of_the_same_dimension_is_a_mismatch() {
        assert_eq!(
            error(
                r#"var x(unit = "km"), y(unit = "m");"#,
                "x = y; der(y) = 1;"
            ),
            "equation `x = y`: the left side has unit km (1000 m), the right side m: unit mismatch: km vs m, the same dimension at another scale, so the numbers would be wrong; declare both in one unit, or convert with a parameter whose unit is the ratio (`param k(unit = \"m/km\") = 1000;` makes `k * x` of `x` in km a value in m)"
        );
    }

    #[test]
    fn unknown_units_are_not_checked() {
        // `u` has no unit: every term with it is unchecked.
        accepts(
            CIRCUIT,
            "v = R * i; C * der(v) = i + u; u = sin(u) * v + time;",
        );
        // A model without units is never rejected, not even `sin(time)`.
        accepts(
            "param w = 2.0; var x, y;",
            "der(x) = sin(time) + x; y = sqrt(time) + exp(x * time);",
        );
        // A user function's result is unknown.
        accepts(CIRCUIT, "v = my::f(i); C * der(v) = i;");
    }

    #[test]
    fn functions_take_and_give_dimensionless_values() {
        let decls = r#"param w(unit = "rad/s") = 1.0; param A(unit = "m") = 1.0;
            var x(unit = "m"), phi(unit = "rad"), a(unit = "m2"), t(unit = "s");"#;
        accepts(
            decls,
            "x = A * sin(w * time); phi = atan2(x, A); a = x * x; der(t) = 1 + 0 * sqrt(a) / x;",
        );
        assert_eq!(
            error(
                decls,
                "x = A * exp(x); phi = w * time; a = x^2; der(t) = 1;"
            ),
            "equation `x = A * exp(x)`: `exp(x)` needs its argument dimensionless (rad or 1), but it has unit m"
        );
        assert_eq!(
            error(
                decls,
                "x = sqrt(a * x); phi = w * time; a = x^2; der(t) = 1;"
            ),
            "equation `x = sqrt(a * x)`: `sqrt(a * x)` takes the square root of m2.m (m3), which has an odd exponent"
        );
        assert_eq!(
            error(
                decls,
                "x = sqrt(a); phi = w * time; a = x^2; der(t) = min(t, x);"
            ),
            "equation `der(t) = min(t, x)`: the arguments of `min(t, x)` have units s and m"
        );
        // `time` is in seconds, `pow` with a number scales the exponents.
        assert_eq!(
            error(
                decls,
                "x = A * time; phi = w * time; a = pow(x, 2); der(t) = 1;"
            ),
            "equation `x = A * time`: the left side has unit m, the right side m.s"
        );
        accepts(
            decls,
            "x = pow(a, 0.5); phi = w * time; a = x^2; der(t) = abs(t) / t;",
        );
        let degrees = r#"var x(unit = "m"), d(unit = "deg");"#;
        assert_eq!(
            error(degrees, "x = 2 * cos(d); der(d) = 1;"),
            "equation `x = 2 * cos(d)`: `cos(d)` needs its argument dimensionless (rad or 1), but it has unit deg (0.017453292519943295 1)"
        );
    }

    #[test]
    fn branches_and_comparisons_must_agree() {
        let decls = r#"var x(unit = "m"), v(unit = "m/s");"#;
        accepts(decls, "der(x) = v; v = if x > 1 { -v } else { 2 * v };");
        assert_eq!(
            error(decls, "der(x) = v; v = if x > v { v } else { 0 };"),
            "equation `v = if x > v { v } else { 0 }`: `x > v` compares m with m/s"
        );
        assert_eq!(
            error(decls, "der(x) = v; v = if x > 0 { v } else { x };"),
            "equation `v = if x > 0 { v } else { x }`: the branches of `if x > 0 { v } else { x }` have units m/s and m"
        );
    }

    #[test]
    fn connected_ports_must_carry_the_same_units() {
        let src = r#"connector Pin { potential v(unit = "V"); flow i(unit = "A"); }
            connector Wrong { potential v(unit = "A"); flow i(unit = "A"); }
            connector Free { potential v; flow i; }
            model Top { a: Pin; b: Pin; c: Free; d: Wrong; connect(a, b, c); connect(a, d); }"#;
        assert_eq!(
            messages(src),
            [
                "the ports `a` and `d` are connected, but their variables `v` have different units: `a.v` is in V (kg.m2/(s3.A)), `d.v` in A"
            ]
        );
        // A port without units joins any.
        let src = r#"connector Pin { potential v(unit = "V"); flow i(unit = "A"); }
            connector Free { potential v; flow i; }
            model Top { a: Pin; b: Pin; c: Free; connect(a, b, c); }"#;
        assert_eq!(messages(src), Vec::<String>::new());
    }

    #[test]
    fn units_of_components_are_checked_in_their_instances() {
        let src = r#"model R { param R(unit = "Ohm") = 1.0; var v(unit = "V"), i(unit = "A");
                equations { v = R * i * i; } }
            model Top { r: R; equations { r.i = 1; } }"#;
        assert_eq!(
            messages(src),
            [
                "equation `r.v = r.R * r.i * r.i`: the left side has unit V (kg.m2/(s3.A)), the right side Ohm.A.A (kg.m2/s3)"
            ]
        );
    }
}
