//! Common-subexpression elimination over the solutions of one generated
//! function.
//!
//! The solutions are evaluated one after the other as straight-line code.
//! A sub-expression that the function would evaluate twice becomes a shared
//! local, defined just before the first solution that needs it; where a
//! function needs both `sin(e)` and `cos(e)`, one `sin_cos(e)` defines both.
//!
//! The expressions are hash-consed bottom-up into a DAG: a node's key is its
//! kind with the ids of its children (constants by their bits, user
//! functions by their path), so equal sub-trees get equal ids in time linear
//! in the size of the expressions. Every rewrite is exact: a shared local
//! holds the very value that the inline code would compute (no
//! reassociation, no reordering of operands).
//!
//! Code inside the branches of an `if` is evaluated only when its branch is
//! taken, so it is never hoisted: branches (and the right operands of `&&`
//! and `||`) are opaque. The parts of a condition that are always evaluated
//! take part like any other code.

use super::expr::{BinOp, Cond, Expr, Func};
use quote::ToTokens;
use std::borrow::Borrow;
use std::collections::HashMap;

/// A definition of shared locals, emitted before the expression that first
/// needs it. Shared locals are numbered in order of definition across the
/// whole function, so they are referred to by [`Expr::Shared`].
#[derive(Debug, Clone, PartialEq)]
pub enum Def {
    /// `let shared_local = value;`
    Value { local: usize, value: Expr },
    /// `let (sin_local, cos_local) = sin_cos(arg);`
    SinCos { sin: usize, cos: usize, arg: Expr },
}

/// One expression of the sequence after elimination.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The shared locals that this expression is the first to need, in the
    /// order in which they must be defined (a definition may use earlier ones).
    pub defs: Vec<Def>,
    /// The expression, referring to shared locals.
    pub expr: Expr,
}

/// Shares the repeated sub-expressions of `exprs`, a function's expressions
/// in evaluation order: one [`Step`] per expression.
///
/// Candidates are the nodes that cost something: binary operations, calls
/// of built-in and user functions and integer powers that are not constant
/// expressions. Leaves and negations are never shared themselves (their
/// operands may be).
pub fn eliminate<E: Borrow<Expr>>(exprs: &[E]) -> Vec<Step> {
    let mut dag = Dag::default();
    let roots: Vec<Id> = exprs.iter().map(|e| dag.intern(e.borrow())).collect();
    let plan = Plan::new(&dag, &roots);
    let mut rewriter = Rewriter {
        dag: &dag,
        local: vec![None; dag.nodes.len()],
        next: 0,
        plan,
    };
    roots
        .iter()
        .map(|&root| {
            let mut defs = Vec::new();
            let expr = rewriter.rewrite(root, &mut defs);
            Step { defs, expr }
        })
        .collect()
}

/// A node of the DAG.
type Id = usize;

/// What makes two nodes equal: their kind and their children's ids.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum Key {
    Const(u64),
    Time,
    Param(usize),
    Var(usize),
    Der(usize),
    Shared(usize),
    Neg(Id),
    Bin(BinOp, Id, Id),
    Call(Func, Vec<Id>),
    Powi(Id, i32),
    /// A user function by the number of its path.
    User(usize, Vec<Id>),
    /// An `if`, by its own id: never merged with another.
    If(Id),
}

struct Node<'a> {
    /// The first occurrence, for the parts that are not children (operator,
    /// function, path, `if` branches).
    expr: &'a Expr,
    /// The operands (for an `if`, the always-evaluated expressions of its
    /// condition), in evaluation order.
    children: Vec<Id>,
    /// Whether the node may become a shared local.
    candidate: bool,
    /// Whether the node is an `f64` constant expression (constants and
    /// arithmetic on them), which is never worth a local.
    constant: bool,
}

#[derive(Default)]
struct Dag<'a> {
    nodes: Vec<Node<'a>>,
    ids: HashMap<Key, Id>,
    paths: HashMap<String, usize>,
}

impl<'a> Dag<'a> {
    /// The id of `e`, interning it and its sub-expressions.
    fn intern(&mut self, e: &'a Expr) -> Id {
        crate::stack::deep(|| self.intern_one(e))
    }

    fn intern_one(&mut self, e: &'a Expr) -> Id {
        let (key, children) = match e {
            Expr::Const(c) => (Key::Const(c.to_bits()), vec![]),
            Expr::Time => (Key::Time, vec![]),
            Expr::Param(i) => (Key::Param(*i), vec![]),
            Expr::Var(i) => (Key::Var(*i), vec![]),
            Expr::Der(i) => (Key::Der(*i), vec![]),
            Expr::Shared(i) => (Key::Shared(*i), vec![]),
            Expr::Neg(a) => {
                let a = self.intern(a);
                (Key::Neg(a), vec![a])
            }
            Expr::Bin(op, a, b) => {
                let (a, b) = (self.intern(a), self.intern(b));
                (Key::Bin(*op, a, b), vec![a, b])
            }
            Expr::Call(f, args) => {
                let ids: Vec<Id> = args.iter().map(|a| self.intern(a)).collect();
                (Key::Call(*f, ids.clone()), ids)
            }
            Expr::Powi(a, n) => {
                let a = self.intern(a);
                (Key::Powi(a, *n), vec![a])
            }
            Expr::User(path, args) => {
                let name = path.to_token_stream().to_string();
                let n = self.paths.len();
                let path = *self.paths.entry(name).or_insert(n);
                let ids: Vec<Id> = args.iter().map(|a| self.intern(a)).collect();
                (Key::User(path, ids.clone()), ids)
            }
            Expr::If(c, _, _) => {
                let mut ids = Vec::new();
                unconditional(c, &mut |e| ids.push(self.intern(e)));
                (Key::If(self.nodes.len()), ids)
            }
        };
        if let Some(&id) = self.ids.get(&key) {
            return id;
        }
        let constant = match e {
            Expr::Const(_) => true,
            Expr::Neg(_) | Expr::Bin(..) => children.iter().all(|&c| self.nodes[c].constant),
            _ => false,
        };
        let candidate = !constant
            && matches!(
                e,
                Expr::Bin(..) | Expr::Call(..) | Expr::Powi(..) | Expr::User(..)
            );
        let id = self.nodes.len();
        self.nodes.push(Node {
            expr: e,
            children,
            candidate,
            constant,
        });
        self.ids.insert(key, id);
        id
    }
}

/// Calls `f` on the expressions of `c` that are evaluated whenever `c` is:
/// both sides of a comparison, the left operand of `&&` and `||`.
fn unconditional<'a>(c: &'a Cond, f: &mut impl FnMut(&'a Expr)) {
    match c {
        Cond::Cmp(_, a, b) => {
            f(a);
            f(b);
        }
        Cond::And(a, _) | Cond::Or(a, _) => unconditional(a, f),
        Cond::Not(a) => unconditional(a, f),
    }
}

/// Which nodes become shared locals.
struct Plan {
    /// Whether node `id` is shared.
    shared: Vec<bool>,
    /// The `cos` node of a shared `sin` node, and the other way round.
    partner: Vec<Option<Id>>,
}

impl Plan {
    fn new(dag: &Dag<'_>, roots: &[Id]) -> Plan {
        let n = dag.nodes.len();
        // How often each node is evaluated if every candidate that is
        // referred to more than once is evaluated once: a shared node
        // evaluates its children once, any other node at each reference.
        let mut uses = vec![0u32; n];
        fn refer(dag: &Dag<'_>, uses: &mut [u32], id: Id) {
            uses[id] += 1;
            let node = &dag.nodes[id];
            if !node.candidate || uses[id] == 1 {
                for &c in &node.children {
                    refer(dag, uses, c);
                }
            }
        }
        for &r in roots {
            refer(dag, &mut uses, r);
        }

        // Pair `sin(e)` with `cos(e)`; one `sin_cos` evaluates `e` once, not twice.
        let mut partner = vec![None; n];
        fn release(dag: &Dag<'_>, uses: &mut [u32], id: Id) {
            uses[id] -= 1;
            let node = &dag.nodes[id];
            if !node.candidate {
                for &c in &node.children {
                    release(dag, uses, c);
                }
            }
        }
        for (id, node) in dag.nodes.iter().enumerate() {
            if let Expr::Call(Func::Sin, _) = node.expr {
                let arg = node.children[0];
                if let Some(&cos) = dag.ids.get(&Key::Call(Func::Cos, vec![arg])) {
                    partner[id] = Some(cos);
                    partner[cos] = Some(id);
                    release(dag, &mut uses, arg);
                }
            }
        }

        let shared = (0..n)
            .map(|id| partner[id].is_some() || (dag.nodes[id].candidate && uses[id] >= 2))
            .collect();
        Plan { shared, partner }
    }
}

struct Rewriter<'d, 'a> {
    dag: &'d Dag<'a>,
    plan: Plan,
    /// The shared local of each node, once it is defined.
    local: Vec<Option<usize>>,
    /// The number of the next shared local.
    next: usize,
}

impl Rewriter<'_, '_> {
    /// Node `id` as an expression, pushing to `defs` the definitions of the
    /// shared locals it is the first to use.
    fn rewrite(&mut self, id: Id, defs: &mut Vec<Def>) -> Expr {
        crate::stack::deep(|| self.rewrite_one(id, defs))
    }

    fn rewrite_one(&mut self, id: Id, defs: &mut Vec<Def>) -> Expr {
        if let Some(k) = self.local[id] {
            return Expr::Shared(k);
        }
        if let Some(partner) = self.plan.partner[id] {
            let dag = self.dag;
            let node = &dag.nodes[id];
            let (sin, cos) = match node.expr {
                Expr::Call(Func::Sin, _) => (id, partner),
                _ => (partner, id),
            };
            let arg = self.rewrite(node.children[0], defs);
            let k = self.next;
            self.next += 2;
            self.local[sin] = Some(k);
            self.local[cos] = Some(k + 1);
            defs.push(Def::SinCos {
                sin: k,
                cos: k + 1,
                arg,
            });
            return Expr::Shared(if id == sin { k } else { k + 1 });
        }
        let e = self.build(id, defs);
        if self.plan.shared[id] {
            let k = self.next;
            self.next += 1;
            self.local[id] = Some(k);
            defs.push(Def::Value { local: k, value: e });
            Expr::Shared(k)
        } else {
            e
        }
    }

    /// Node `id` with its children rewritten, operands left to right.
    fn build(&mut self, id: Id, defs: &mut Vec<Def>) -> Expr {
        let dag = self.dag;
        let node = &dag.nodes[id];
        let mut kids = node.children.iter();
        let mut next = |this: &mut Self, defs: &mut Vec<Def>| {
            let c = *kids.next().expect("one child per operand");
            this.rewrite(c, defs)
        };
        match node.expr {
            Expr::Const(_)
            | Expr::Time
            | Expr::Param(_)
            | Expr::Var(_)
            | Expr::Der(_)
            | Expr::Shared(_) => node.expr.clone(),
            Expr::Neg(_) => Expr::Neg(Box::new(next(self, defs))),
            Expr::Bin(op, _, _) => {
                let a = next(self, defs);
                let b = next(self, defs);
                Expr::Bin(*op, Box::new(a), Box::new(b))
            }
            Expr::Call(f, args) => Expr::Call(*f, args.iter().map(|_| next(self, defs)).collect()),
            Expr::Powi(_, n) => Expr::Powi(Box::new(next(self, defs)), *n),
            Expr::User(path, args) => Expr::User(
                path.clone(),
                args.iter().map(|_| next(self, defs)).collect(),
            ),
            Expr::If(c, a, b) => {
                let c = self.condition(c, &mut |this, defs| next(this, defs), defs);
                Expr::If(Box::new(c), a.clone(), b.clone())
            }
        }
    }

    /// `c` with its always-evaluated expressions (in the order of
    /// [`unconditional`]) taken from `next`, the rest unchanged.
    fn condition(
        &mut self,
        c: &Cond,
        next: &mut impl FnMut(&mut Self, &mut Vec<Def>) -> Expr,
        defs: &mut Vec<Def>,
    ) -> Cond {
        match c {
            Cond::Cmp(op, _, _) => {
                let a = next(self, defs);
                let b = next(self, defs);
                Cond::Cmp(*op, a, b)
            }
            Cond::And(a, b) => Cond::And(Box::new(self.condition(a, next, defs)), b.clone()),
            Cond::Or(a, b) => Cond::Or(Box::new(self.condition(a, next, defs)), b.clone()),
            Cond::Not(a) => Cond::Not(Box::new(self.condition(a, next, defs))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::CmpOp;
    use crate::symbolic::build::{b as bin, c, v};

    fn p(i: usize) -> Expr {
        Expr::Param(i)
    }
    fn s(k: usize) -> Expr {
        Expr::Shared(k)
    }
    fn add(a: Expr, b: Expr) -> Expr {
        bin(BinOp::Add, a, b)
    }
    fn mul(a: Expr, b: Expr) -> Expr {
        bin(BinOp::Mul, a, b)
    }
    fn call(f: Func, a: Expr) -> Expr {
        Expr::Call(f, vec![a])
    }
    fn sin(a: Expr) -> Expr {
        call(Func::Sin, a)
    }
    fn cos(a: Expr) -> Expr {
        call(Func::Cos, a)
    }
    fn value(local: usize, value: Expr) -> Def {
        Def::Value { local, value }
    }
    fn step(defs: Vec<Def>, expr: Expr) -> Step {
        Step { defs, expr }
    }

    /// Substitutes the shared locals back: the rewrite must mean the same.
    fn expand(steps: &[Step]) -> Vec<Expr> {
        let mut locals: Vec<Option<Expr>> = Vec::new();
        fn subst(e: &Expr, locals: &[Option<Expr>]) -> Expr {
            let r = |e: &Expr| Box::new(subst(e, locals));
            match e {
                Expr::Shared(k) => locals[*k].clone().expect("defined before use"),
                Expr::Neg(a) => Expr::Neg(r(a)),
                Expr::Bin(op, a, b) => Expr::Bin(*op, r(a), r(b)),
                Expr::Call(f, args) => {
                    Expr::Call(*f, args.iter().map(|a| subst(a, locals)).collect())
                }
                Expr::Powi(a, n) => Expr::Powi(r(a), *n),
                Expr::User(path, args) => Expr::User(
                    path.clone(),
                    args.iter().map(|a| subst(a, locals)).collect(),
                ),
                Expr::If(c, a, b) => {
                    assert!(
                        !a.any(&|e| matches!(e, Expr::Shared(_))),
                        "hoisted from a branch"
                    );
                    assert!(
                        !b.any(&|e| matches!(e, Expr::Shared(_))),
                        "hoisted from a branch"
                    );
                    let c = match &**c {
                        Cond::Cmp(op, x, y) => Cond::Cmp(*op, subst(x, locals), subst(y, locals)),
                        other => other.clone(),
                    };
                    Expr::If(Box::new(c), a.clone(), b.clone())
                }
                leaf => leaf.clone(),
            }
        }
        let mut out = Vec::new();
        for st in steps {
            for d in &st.defs {
                match d {
                    Def::Value { local, value } => {
                        let e = subst(value, &locals);
                        locals.resize(local + 1, None);
                        locals[*local] = Some(e);
                    }
                    Def::SinCos {
                        sin: ks,
                        cos: kc,
                        arg,
                    } => {
                        let a = subst(arg, &locals);
                        locals.resize(kc + 1, None);
                        locals[*ks] = Some(sin(a.clone()));
                        locals[*kc] = Some(cos(a));
                    }
                }
            }
            out.push(subst(&st.expr, &locals));
        }
        out
    }

    fn check(exprs: &[Expr]) -> Vec<Step> {
        let steps = eliminate(exprs);
        assert_eq!(expand(&steps), exprs, "the rewrite changes the meaning");
        steps
    }

    #[test]
    fn shares_a_subtree_repeated_across_expressions_before_its_first_use() {
        // y0 = x0 + 1;  y1 = (x0 * p0) + x1;  y2 = (x0 * p0) / 2
        let xp = mul(v(0), p(0));
        let exprs = [
            add(v(0), c(1.0)),
            add(xp.clone(), v(1)),
            bin(BinOp::Div, xp.clone(), c(2.0)),
        ];
        let steps = check(&exprs);
        assert_eq!(
            steps,
            [
                step(vec![], exprs[0].clone()),
                step(vec![value(0, xp)], add(s(0), v(1))),
                step(vec![], bin(BinOp::Div, s(0), c(2.0))),
            ]
        );
    }

    #[test]
    fn a_repetition_inside_one_expression_is_shared_too() {
        let e = mul(add(v(0), v(1)), add(v(0), v(1)));
        let steps = check(std::slice::from_ref(&e));
        assert_eq!(
            steps,
            [step(vec![value(0, add(v(0), v(1)))], mul(s(0), s(0)))]
        );
    }

    #[test]
    fn nested_shared_nodes_are_defined_inner_first() {
        // a = exp(x0) * p0 occurs twice, exp(x0) once more on its own.
        let ex = call(Func::Exp, v(0));
        let a = mul(ex.clone(), p(0));
        let exprs = [add(a.clone(), c(1.0)), ex.clone(), a.clone()];
        let steps = check(&exprs);
        assert_eq!(
            steps,
            [
                step(
                    vec![value(0, ex), value(1, mul(s(0), p(0)))],
                    add(s(1), c(1.0))
                ),
                step(vec![], s(0)),
                step(vec![], s(1)),
            ]
        );
        // A sub-expression used only through one shared node stays inline in its definition.
        let inner = add(v(0), v(1));
        let outer = call(Func::Sqrt, inner.clone());
        let steps = check(&[outer.clone(), outer]);
        assert_eq!(
            steps,
            [
                step(vec![value(0, call(Func::Sqrt, inner))], s(0)),
                step(vec![], s(0)),
            ]
        );
    }

    #[test]
    fn leaves_negations_and_constant_expressions_are_not_shared() {
        let k = mul(c(2.0), c(3.0));
        let exprs = [
            add(v(0), k.clone()),
            mul(v(0).neg(), k.clone()),
            mul(v(0).neg(), p(1)),
            Expr::Time,
            Expr::Time,
        ];
        let steps = check(&exprs);
        assert!(steps.iter().all(|st| st.defs.is_empty()), "{steps:?}");
        // The operand of a repeated negation is shared.
        let e = call(Func::Exp, v(0)).neg();
        let steps = check(&[e.clone(), e]);
        assert_eq!(steps[0].defs, [value(0, call(Func::Exp, v(0)))]);
        assert_eq!(steps[1].expr, s(0).neg());
    }

    #[test]
    fn user_functions_and_powers_are_shared_by_path_and_exponent() {
        let f: syn::Path = syn::parse_str("crate::f").unwrap();
        let g: syn::Path = syn::parse_str("g").unwrap();
        let fx = Expr::User(f.clone(), vec![v(0)]);
        let gx = Expr::User(g, vec![v(0)]);
        let exprs = [
            add(fx.clone(), gx.clone()),
            mul(fx.clone(), Expr::Powi(Box::new(v(1)), 2)),
            add(Expr::Powi(Box::new(v(1)), 2), Expr::Powi(Box::new(v(1)), 3)),
        ];
        let steps = check(&exprs);
        assert_eq!(steps[0].defs, [value(0, fx)]);
        assert_eq!(steps[0].expr, add(s(0), gx));
        assert_eq!(steps[1].defs, [value(1, Expr::Powi(Box::new(v(1)), 2))]);
        assert!(steps[2].defs.is_empty());
        // Different constants are different nodes, -0 and 0 included.
        let steps = check(&[mul(v(0), c(0.0)), mul(v(0), c(-0.0))]);
        assert!(steps.iter().all(|st| st.defs.is_empty()));
    }

    #[test]
    fn nothing_is_hoisted_out_of_the_branches_of_an_if() {
        // if x0 * p0 < 1 { exp(x1) } else { exp(x1) * 2 } + exp(x1) + x0 * p0
        let xp = mul(v(0), p(0));
        let ex = call(Func::Exp, v(1));
        let cond = Cond::Cmp(CmpOp::Lt, xp.clone(), c(1.0));
        let guarded = Cond::And(
            Box::new(Cond::Cmp(CmpOp::Gt, Expr::Time, c(0.0))),
            Box::new(Cond::Cmp(CmpOp::Lt, ex.clone(), c(3.0))),
        );
        let iff = Expr::If(
            Box::new(cond),
            Box::new(ex.clone()),
            Box::new(mul(ex.clone(), c(2.0))),
        );
        let exprs = [
            add(add(iff, ex.clone()), xp.clone()),
            Expr::If(
                Box::new(guarded.clone()),
                Box::new(ex.clone()),
                Box::new(c(0.0)),
            ),
        ];
        let steps = check(&exprs);
        // The condition is always evaluated, so x0 * p0 is shared with the
        // sum; exp(x1) occurs once outside the branches and stays inline.
        assert_eq!(steps[0].defs, [value(0, xp)]);
        let Expr::Bin(_, sum, last) = &steps[0].expr else {
            panic!()
        };
        assert_eq!(**last, s(0));
        let Expr::Bin(_, iff, rest) = &**sum else {
            panic!()
        };
        assert_eq!(**rest, ex);
        let Expr::If(c0, a, b) = &**iff else { panic!() };
        assert_eq!(**c0, Cond::Cmp(CmpOp::Lt, s(0), c(1.0)));
        assert_eq!((&**a, &**b), (&ex, &mul(ex.clone(), c(2.0))));
        // The right operand of `&&` is conditional too.
        assert_eq!(steps[1].defs, []);
        assert_eq!(
            steps[1].expr,
            Expr::If(Box::new(guarded), Box::new(ex), Box::new(c(0.0)))
        );
    }

    #[test]
    fn sine_and_cosine_of_one_argument_come_from_one_sin_cos() {
        // v_x = cos(psi) * a + sin(psi) * b;  w = sin(psi + d) ... cos(psi + d)
        let psi = v(2);
        let pd = add(v(2), v(3));
        let exprs = [
            add(mul(cos(psi.clone()), v(0)), mul(sin(psi.clone()), v(1))),
            sin(pd.clone()),
            mul(v(0), cos(pd.clone())),
            sin(v(5)),
            sin(v(5)),
        ];
        let steps = check(&exprs);
        assert_eq!(
            steps,
            [
                step(
                    vec![Def::SinCos {
                        sin: 0,
                        cos: 1,
                        arg: psi
                    }],
                    add(mul(s(1), v(0)), mul(s(0), v(1)))
                ),
                // psi + d is evaluated once, by the sin_cos: not shared itself.
                step(
                    vec![Def::SinCos {
                        sin: 2,
                        cos: 3,
                        arg: pd
                    }],
                    s(2)
                ),
                step(vec![], mul(v(0), s(3))),
                // Without its cosine a sine is an ordinary candidate.
                step(vec![value(4, sin(v(5)))], s(4)),
                step(vec![], s(4)),
            ]
        );
        // A shared argument is defined before the pair.
        let e = call(Func::Exp, v(0));
        let steps = check(&[sin(e.clone()), add(cos(e.clone()), e.clone())]);
        assert_eq!(
            steps[0].defs,
            [
                value(0, e),
                Def::SinCos {
                    sin: 1,
                    cos: 2,
                    arg: s(0)
                }
            ]
        );
    }

    #[test]
    fn runs_in_linear_time_on_a_long_chain() {
        // The trees are 100k levels deep: recursion needs a big stack.
        let worker = std::thread::Builder::new()
            .stack_size(1 << 30)
            .spawn(|| {
                let n = 100_000;
                let mut chain = v(0);
                for k in 0..n {
                    chain = add(mul(chain, p(k % 3)), sin(v(k % 5)));
                }
                let exprs = [chain.clone(), chain];
                let start = std::time::Instant::now();
                let steps = eliminate(&exprs);
                let elapsed = start.elapsed();
                // sin(x0..x4) and the whole chain are shared; nothing else repeats.
                assert_eq!(steps[0].defs.len(), 6);
                assert_eq!(steps[1].defs.len(), 0);
                assert_eq!(steps[1].expr, s(5));
                assert_eq!(steps[0].expr, s(5));
                elapsed
            })
            .unwrap();
        let elapsed = worker.join().unwrap();
        assert!(
            elapsed < std::time::Duration::from_secs(2),
            "took {elapsed:?}"
        );
    }
}
