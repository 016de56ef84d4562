//! Reverse-mode differentiation of straight-line code: from the
//! assignments that compute a function's outputs to the statements of the
//! reverse sweep that accumulate the adjoints of everything they read.
//!
//! The forward sweep is the code itself. The reverse sweep visits its
//! assignments last to first; when it reaches `z = e`, the adjoint `z̄` is
//! complete (every later use of `z` has added to it), and `z̄` is pulled
//! back through the tree of `e` to its leaves. Adjoints of inner nodes are
//! bound to locals, so that every statement is an adjoint times one local
//! partial and the sweep is linear in the size of the code. The partials
//! are written in terms of the forward expressions themselves (`exp(x)` for
//! `exp`, `x / y` for a quotient, `sqrt(x)` for a root), so that
//! common-subexpression elimination over both sweeps shares them.
//!
//! Adjoints only flow into the branch of an `if` that is taken: every
//! statement pulled back through a branch is guarded by its condition, so
//! the code of the branch that is not taken is never evaluated (a guarded
//! value is zero). User functions are opaque: a [`Statement::Gradient`]
//! asks for their partials (generated code evaluates them in dual
//! numbers). Slots and torn loops are [`Forward::Unit`]s, whose reverse
//! the code generator writes: the pass hands it the adjoints of the
//! unit's outputs and accumulates what it returns for the inputs.
//!
//! Locals of the reverse sweep (adjoints, partials) are referred to as
//! [`Expr::Shared`]`(first + k)` for local `k`, where `first` is chosen by
//! the caller above every other shared local.

use super::expr::{BinOp, CmpOp, Cond, Expr, Func};
use std::collections::HashMap;

/// One step of the forward sweep.
#[derive(Debug, Clone)]
pub enum Forward<'a> {
    /// `target = value`, `target` a [`Expr::Var`] or [`Expr::Der`] that is
    /// assigned nowhere else.
    Assign {
        /// The variable or derivative computed.
        target: Expr,
        /// Its expression.
        value: &'a Expr,
    },
    /// A part whose reverse the caller writes (a slot, a torn loop): it
    /// reads the leaves `inputs` and computes the leaves `outputs`.
    Unit {
        /// Leaves read (variables, derivatives, parameters, time).
        inputs: Vec<Expr>,
        /// Leaves computed.
        outputs: Vec<Expr>,
        /// Assignments that also compute the outputs when the caller's
        /// condition holds (a slot's physics); their reverse is
        /// [`Statement::Unit::physics`].
        physics: Vec<Forward<'a>>,
    },
}

/// What a local of the reverse sweep holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Local {
    /// The adjoint of a leaf, accumulated (`Var`, `Der` or `Param`).
    Adjoint(Expr),
    /// The adjoint of an inner node of an expression.
    Node,
    /// The partial of a user function in argument `arg`.
    Partial {
        /// The argument's position.
        arg: usize,
    },
    /// The adjoint of input `input` of unit `unit`, from the caller's code.
    Input {
        /// The unit's number, in the order of the forward sweep.
        unit: usize,
        /// The input's position.
        input: usize,
    },
}

/// One statement of the reverse sweep.
#[derive(Debug, Clone, PartialEq)]
pub enum Statement {
    /// `let local = value;`
    Let {
        /// The local defined.
        local: usize,
        /// Its value.
        value: Expr,
    },
    /// `adjoint += value` (`let mut adjoint = value` when `first`).
    Accumulate {
        /// The [`Local::Adjoint`] added to.
        local: usize,
        /// The leaf whose adjoint it is.
        leaf: Expr,
        /// What is added.
        value: Expr,
        /// Whether this is the first contribution (the local is defined here).
        first: bool,
    },
    /// The partials of a user function at `args`, bound to `partials`
    /// (`None` where an argument needs none); all zero unless `guard` holds.
    Gradient {
        /// The function.
        path: syn::Path,
        /// Its arguments.
        args: Vec<Expr>,
        /// The [`Local::Partial`] of each argument that needs one.
        partials: Vec<Option<usize>>,
        /// The condition under which the call is evaluated.
        guard: Option<Cond>,
    },
    /// The reverse of unit `unit`: given the adjoints of its outputs, the
    /// caller binds the adjoints of its inputs to `inputs` (`None` for an
    /// input without adjoint, time); `physics` is the reverse of the
    /// unit's physics, to run where the forward code ran it.
    Unit {
        /// The unit's number, in the order of the forward sweep.
        unit: usize,
        /// The adjoint of each output (zero where nothing reads it).
        outputs: Vec<Expr>,
        /// The [`Local::Input`] of each input.
        inputs: Vec<Option<usize>>,
        /// Adjoints that `physics` is the first to add to, which the caller
        /// defines as zero before the unit.
        declared: Vec<usize>,
        /// The reverse sweep of the unit's physics.
        physics: Vec<Statement>,
    },
}

/// The reverse sweep of a function.
#[derive(Debug, Clone, PartialEq)]
pub struct Reverse {
    /// Its statements, in order.
    pub statements: Vec<Statement>,
    /// Its locals, by number.
    pub locals: Vec<Local>,
}

/// The reverse sweep of `forward`, whose outputs are the leaves `seeds`:
/// locals `0..seeds.len()` are their adjoints, which the caller defines
/// (mutable) before the sweep. Reverse locals are `Expr::Shared(first + k)`.
pub fn reverse(forward: &[Forward<'_>], seeds: &[Expr], first: usize) -> Reverse {
    let mut pass = Pass {
        first,
        locals: Vec::new(),
        adjoints: HashMap::new(),
        declared: None,
    };
    for s in seeds {
        pass.new_adjoint(s);
    }
    let mut statements = Vec::new();
    let mut unit = forward
        .iter()
        .filter(|s| matches!(s, Forward::Unit { .. }))
        .count();
    for step in forward.iter().rev() {
        match step {
            Forward::Assign { target, value } => pass.assignment(target, value, &mut statements),
            Forward::Unit {
                inputs,
                outputs,
                physics,
            } => {
                unit -= 1;
                pass.unit(unit, inputs, outputs, physics, &mut statements);
            }
        }
    }
    Reverse {
        statements,
        locals: pass.locals,
    }
}

/// A leaf as a key: its kind and index.
type LeafKey = (u8, usize);

fn leaf_key(e: &Expr) -> LeafKey {
    match e {
        Expr::Var(v) => (0, *v),
        Expr::Der(v) => (1, *v),
        Expr::Param(i) => (2, *i),
        other => unreachable!("no adjoint for {other:?}"),
    }
}

struct Pass {
    first: usize,
    locals: Vec<Local>,
    /// The local of each leaf's adjoint.
    adjoints: HashMap<LeafKey, usize>,
    /// Inside a unit's physics: the adjoints first added to there, which
    /// the caller defines (zero) before the unit.
    declared: Option<Vec<usize>>,
}

/// Whether `e` reads a leaf that has an adjoint (everything but time and
/// constants).
fn active(e: &Expr) -> bool {
    e.any(&|e| matches!(e, Expr::Var(_) | Expr::Der(_) | Expr::Param(_)))
}

fn mul(a: Expr, b: Expr) -> Expr {
    Expr::bin(BinOp::Mul, a, b)
}

fn div(a: Expr, b: Expr) -> Expr {
    Expr::bin(BinOp::Div, a, b)
}

fn call(f: Func, args: &[&Expr]) -> Expr {
    Expr::Call(f, args.iter().map(|&a| a.clone()).collect())
}

fn and(guard: &Option<Cond>, c: Cond) -> Option<Cond> {
    Some(match guard {
        Some(g) => Cond::And(Box::new(g.clone()), Box::new(c)),
        None => c,
    })
}

fn not(c: Cond) -> Cond {
    Cond::Not(Box::new(c))
}

/// `value` where `guard` holds, zero elsewhere.
fn guarded(guard: &Option<Cond>, value: Expr) -> Expr {
    match guard {
        Some(g) => Expr::If(
            Box::new(g.clone()),
            Box::new(value),
            Box::new(Expr::Const(0.0)),
        ),
        None => value,
    }
}

impl Pass {
    fn shared(&self, local: usize) -> Expr {
        Expr::Shared(self.first + local)
    }

    fn local(&mut self, l: Local) -> usize {
        self.locals.push(l);
        self.locals.len() - 1
    }

    fn new_adjoint(&mut self, leaf: &Expr) -> usize {
        let l = self.local(Local::Adjoint(leaf.clone()));
        self.adjoints.insert(leaf_key(leaf), l);
        l
    }

    /// `leaf`'s adjoint, if anything added to it so far.
    fn adjoint(&self, leaf: &Expr) -> Option<Expr> {
        let l = self.adjoints.get(&leaf_key(leaf))?;
        Some(self.shared(*l))
    }

    /// The reverse of `target = value`.
    fn assignment(&mut self, target: &Expr, value: &Expr, out: &mut Vec<Statement>) {
        if let Some(a) = self.adjoint(target) {
            self.pull(value, a, &None, out);
        }
    }

    /// The reverse of unit `unit`.
    fn unit(
        &mut self,
        unit: usize,
        inputs: &[Expr],
        outputs: &[Expr],
        physics: &[Forward<'_>],
        out: &mut Vec<Statement>,
    ) {
        let adjoints: Vec<Expr> = outputs
            .iter()
            .map(|o| self.adjoint(o).unwrap_or(Expr::Const(0.0)))
            .collect();
        let physics_targets = physics.iter().map(|s| match s {
            Forward::Assign { target, .. } => target,
            Forward::Unit { .. } => unreachable!("a unit's physics holds no unit"),
        });
        let mut read = physics_targets.chain(outputs);
        if !read.any(|o| self.adjoint(o).is_some()) {
            return;
        }
        let mut reverse_physics = Vec::new();
        let outer = self.declared.replace(Vec::new());
        for step in physics.iter().rev() {
            if let Forward::Assign { target, value } = step {
                self.assignment(target, value, &mut reverse_physics);
            }
        }
        let declared = std::mem::replace(&mut self.declared, outer).unwrap_or_default();
        let locals: Vec<Option<usize>> = inputs
            .iter()
            .enumerate()
            .map(|(k, i)| active(i).then(|| self.local(Local::Input { unit, input: k })))
            .collect();
        out.push(Statement::Unit {
            unit,
            outputs: adjoints,
            inputs: locals.clone(),
            declared,
            physics: reverse_physics,
        });
        for (input, local) in inputs.iter().zip(locals) {
            if let Some(l) = local {
                let a = self.shared(l);
                self.pull(input, a, &None, out);
            }
        }
    }

    /// Adds `a`, the adjoint of `e`, to the adjoints of `e`'s leaves
    /// (through the nodes of `e`), where `guard` holds.
    fn pull(&mut self, e: &Expr, a: Expr, guard: &Option<Cond>, out: &mut Vec<Statement>) {
        crate::stack::deep(|| self.pull_one(e, a, guard, out))
    }

    /// Pulls `a` into a child `e`: an inner child gets its adjoint bound
    /// to a local first, so that no statement grows with the depth.
    fn child(&mut self, e: &Expr, a: Expr, guard: &Option<Cond>, out: &mut Vec<Statement>) {
        if !active(e) {
            return;
        }
        let simple = matches!(a, Expr::Shared(_))
            || matches!(&a, Expr::Neg(x) if matches!(**x, Expr::Shared(_)));
        let leaf = matches!(e, Expr::Var(_) | Expr::Der(_) | Expr::Param(_));
        if simple || leaf {
            return self.pull(e, a, guard, out);
        }
        let local = self.local(Local::Node);
        out.push(Statement::Let {
            local,
            value: guarded(guard, a),
        });
        let a = self.shared(local);
        self.pull(e, a, guard, out);
    }

    fn pull_one(&mut self, e: &Expr, a: Expr, guard: &Option<Cond>, out: &mut Vec<Statement>) {
        match e {
            Expr::Const(_) | Expr::Time => {}
            Expr::Var(_) | Expr::Der(_) | Expr::Param(_) => {
                let (local, first) = match self.adjoints.get(&leaf_key(e)) {
                    Some(&l) => (l, false),
                    None => (self.new_adjoint(e), true),
                };
                // Inside physics, the caller defines the adjoint before the unit.
                let first = match &mut self.declared {
                    Some(declared) if first => {
                        declared.push(local);
                        false
                    }
                    _ => first,
                };
                out.push(Statement::Accumulate {
                    local,
                    leaf: e.clone(),
                    value: guarded(guard, a),
                    first,
                });
            }
            Expr::Shared(_) => unreachable!("the reverse pass runs before sharing"),
            Expr::Neg(x) => self.child(x, a.neg(), guard, out),
            Expr::Bin(op, x, y) => match op {
                BinOp::Add => {
                    self.child(x, a.clone(), guard, out);
                    self.child(y, a, guard, out);
                }
                BinOp::Sub => {
                    self.child(x, a.clone(), guard, out);
                    self.child(y, a.neg(), guard, out);
                }
                BinOp::Mul => {
                    self.child(x, mul(a.clone(), (**y).clone()), guard, out);
                    self.child(y, mul(a, (**x).clone()), guard, out);
                }
                BinOp::Div => {
                    // x / y: x̄ += ā / y, ȳ -= (ā / y) · (x / y).
                    let over = div(a, (**y).clone());
                    self.child(x, over.clone(), guard, out);
                    self.child(y, mul(over, e.clone()).neg(), guard, out);
                }
            },
            Expr::Powi(x, n) => {
                let slope = match n {
                    0 => return,
                    1 => Expr::Const(1.0),
                    2 => mul(Expr::Const(2.0), (**x).clone()),
                    n => mul(Expr::Const(f64::from(*n)), Expr::Powi(x.clone(), n - 1)),
                };
                self.child(x, mul(a, slope), guard, out);
            }
            Expr::Call(f, args) => self.builtin(*f, args, e, a, guard, out),
            Expr::User(path, args) => {
                let partials: Vec<Option<usize>> = args
                    .iter()
                    .enumerate()
                    .map(|(arg, x)| active(x).then(|| self.local(Local::Partial { arg })))
                    .collect();
                out.push(Statement::Gradient {
                    path: path.clone(),
                    args: args.clone(),
                    partials: partials.clone(),
                    guard: guard.clone(),
                });
                for (x, p) in args.iter().zip(partials) {
                    if let Some(p) = p {
                        let slope = self.shared(p);
                        self.child(x, mul(a.clone(), slope), guard, out);
                    }
                }
            }
            Expr::If(c, x, y) => {
                self.child(x, a.clone(), &and(guard, (**c).clone()), out);
                self.child(y, a, &and(guard, not((**c).clone())), out);
            }
        }
    }

    /// The adjoints of a built-in function's arguments (`e` is the call).
    fn builtin(
        &mut self,
        f: Func,
        args: &[Expr],
        e: &Expr,
        a: Expr,
        guard: &Option<Cond>,
        out: &mut Vec<Statement>,
    ) {
        let x = &args[0];
        let one = Expr::Const(1.0);
        let square = |x: &Expr| mul(x.clone(), x.clone());
        let slope = |a: Expr, s: Expr| mul(a, s);
        let xa = match f {
            Func::Sin => slope(a, call(Func::Cos, &[x])),
            Func::Cos => slope(a, call(Func::Sin, &[x])).neg(),
            Func::Tan => slope(
                a,
                Expr::bin(BinOp::Add, one, Expr::Powi(Box::new(e.clone()), 2)),
            ),
            Func::Asin => div(a, sqrt(Expr::bin(BinOp::Sub, one, square(x)))),
            Func::Acos => div(a, sqrt(Expr::bin(BinOp::Sub, one, square(x)))).neg(),
            Func::Atan => div(a, Expr::bin(BinOp::Add, one, square(x))),
            Func::Sinh => slope(a, call(Func::Cosh, &[x])),
            Func::Cosh => slope(a, call(Func::Sinh, &[x])),
            // 1 / cosh², not 1 − tanh², which cancels at large |x|.
            Func::Tanh => div(a, Expr::Powi(Box::new(call(Func::Cosh, &[x])), 2)),
            Func::Exp => slope(a, e.clone()),
            Func::Ln => div(a, x.clone()),
            Func::Sqrt => div(mul(a, Expr::Const(0.5)), e.clone()),
            Func::Abs => Expr::If(
                Box::new(Cond::Cmp(CmpOp::Lt, x.clone(), Expr::Const(0.0))),
                Box::new(a.clone().neg()),
                Box::new(a),
            ),
            Func::Sign | Func::Floor | Func::Ceil => return,
            Func::Atan2 => {
                // atan2(y, x): ȳ += ā·x / (x² + y²), x̄ −= ā·y / (x² + y²).
                let (y, x) = (&args[0], &args[1]);
                let r2 = Expr::bin(BinOp::Add, square(x), square(y));
                let over = div(a, r2);
                self.child(y, mul(over.clone(), x.clone()), guard, out);
                self.child(x, mul(over, y.clone()).neg(), guard, out);
                return;
            }
            Func::Min | Func::Max => {
                // The second argument where it is strictly smaller (larger).
                let op = if f == Func::Min { CmpOp::Lt } else { CmpOp::Gt };
                let second = Cond::Cmp(op, args[1].clone(), x.clone());
                self.child(&args[1], a.clone(), &and(guard, second.clone()), out);
                self.child(x, a, &and(guard, not(second)), out);
                return;
            }
            Func::Pow => {
                // x^n: x̄ += ā·n·x^(n−1); n̄ += ā·ln(x)·x^n, zero at x = 0
                // with n > 0, as `math::pow` has it.
                let n = &args[1];
                if *n == Expr::Const(0.0) {
                    return; // `x^0` is 1 with zero slope.
                }
                let n_minus_1 = Expr::bin(BinOp::Sub, n.clone(), one);
                let power = Expr::Call(Func::Pow, vec![x.clone(), n_minus_1]);
                self.child(x, mul(a.clone(), mul(n.clone(), power)), guard, out);
                let zero_base = Cond::And(
                    Box::new(Cond::Cmp(CmpOp::Eq, x.clone(), Expr::Const(0.0))),
                    Box::new(Cond::Cmp(CmpOp::Gt, n.clone(), Expr::Const(0.0))),
                );
                let ln = call(Func::Ln, &[x]);
                self.child(
                    n,
                    mul(a, mul(ln, e.clone())),
                    &and(guard, not(zero_base)),
                    out,
                );
                return;
            }
        };
        self.child(x, xa, guard, out);
    }
}

fn sqrt(x: Expr) -> Expr {
    Expr::Call(Func::Sqrt, vec![x])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::build::{b, c, v};

    /// Reverse locals start here in the tests.
    const FIRST: usize = 1000;

    fn eval(e: &Expr, vars: &[f64], locals: &[f64]) -> f64 {
        crate::symbolic::build::eval(e, &leaf(vars, locals))
    }

    fn leaf<'a>(vars: &'a [f64], locals: &'a [f64]) -> impl Fn(&Expr) -> f64 + 'a {
        move |e| match e {
            Expr::Var(i) => vars[*i],
            Expr::Shared(k) => locals[k - FIRST],
            other => panic!("not needed here: {other:?}"),
        }
    }

    /// `out = e(v0, v1)` run forward then in reverse with seed 1: the
    /// adjoints of `v0` and `v1`.
    fn gradient(e: &Expr, at: [f64; 2]) -> [f64; 2] {
        let forward = [Forward::Assign {
            target: v(2),
            value: e,
        }];
        let rev = reverse(&forward, &[v(2)], FIRST);
        let mut vars = vec![at[0], at[1], 0.0];
        vars[2] = eval(e, &vars, &[]);
        let mut locals = vec![0.0; rev.locals.len()];
        locals[0] = 1.0;
        for s in &rev.statements {
            match s {
                Statement::Let { local, value } => locals[*local] = eval(value, &vars, &locals),
                Statement::Accumulate {
                    local,
                    value,
                    first,
                    ..
                } => {
                    let x = eval(value, &vars, &locals);
                    locals[*local] = if *first { x } else { locals[*local] + x };
                }
                other => panic!("not expected here: {other:?}"),
            }
        }
        let of = |leaf: Expr| match rev
            .locals
            .iter()
            .position(|l| *l == Local::Adjoint(leaf.clone()))
        {
            Some(l) => locals[l],
            None => 0.0,
        };
        [of(v(0)), of(v(1))]
    }

    /// Every built-in function, the arithmetic and both branches of an
    /// `if`, against central differences.
    #[test]
    fn every_rule_agrees_with_central_differences() {
        let (x, y) = (v(0), v(1));
        let f = |f: Func, args: Vec<Expr>| Expr::Call(f, args);
        let small = |e: Expr| b(BinOp::Mul, c(0.3), e);
        let mut exprs: Vec<Expr> = Func::ALL
            .iter()
            .filter(|(func, _, _)| *func != Func::Sign)
            .map(|&(func, _, arity)| match arity {
                1 => f(func, vec![small(b(BinOp::Mul, x.clone(), y.clone()))]),
                _ => f(func, vec![y.clone(), x.clone()]),
            })
            .collect();
        exprs.extend([
            b(
                BinOp::Div,
                f(Func::Sin, vec![x.clone()]),
                b(BinOp::Sub, y.clone(), x.clone()),
            ),
            Expr::Powi(Box::new(b(BinOp::Add, x.clone(), y.clone())), 3),
            Expr::If(
                Box::new(Cond::Cmp(CmpOp::Lt, x.clone(), y.clone())),
                Box::new(f(Func::Exp, vec![b(BinOp::Mul, x.clone(), y.clone())])),
                Box::new(b(BinOp::Div, y.clone(), x.clone()).neg()),
            ),
        ]);
        for at in [[0.4, 1.3], [1.7, 0.6]] {
            for e in &exprs {
                let got = gradient(e, at);
                for j in 0..2 {
                    let h = 1e-6;
                    let (mut lo, mut hi) = (at.to_vec(), at.to_vec());
                    lo[j] -= h;
                    hi[j] += h;
                    let fd = (eval(e, &hi, &[]) - eval(e, &lo, &[])) / (2.0 * h);
                    assert!(
                        (got[j] - fd).abs() < 1e-7 * fd.abs().max(1.0),
                        "{e:?} at {at:?}, d/dv{j}: {} against {fd}",
                        got[j]
                    );
                }
            }
        }
    }

    /// The adjoint of the branch not taken is not evaluated: a root of a
    /// negative number there leaves the gradient finite.
    #[test]
    fn the_branch_not_taken_gets_no_adjoint() {
        let (x, y) = (v(0), v(1));
        let e = Expr::If(
            Box::new(Cond::Cmp(CmpOp::Gt, x.clone(), c(0.0))),
            Box::new(b(BinOp::Mul, x.clone(), y.clone())),
            Box::new(Expr::Call(Func::Sqrt, vec![x.clone()])),
        );
        assert_eq!(gradient(&e, [2.0, 3.0]), [3.0, 2.0]);
    }
}
