//! `derivatives_vjp`: the reverse-mode code of the right-hand side.
//!
//! The forward sweep is the code of `derivatives` in `f64`; the reverse
//! sweep is [`crate::symbolic::reverse`] of it. Both sweeps go through one
//! common-subexpression elimination, so the partials the reverse needs
//! (`cos(x)` beside `sin(x)`, `exp(x)`, `x / y`) are the forward's locals.
//! A slot's reverse calls `Slots::vjp` and, where the slot runs its
//! physics, the physics' own reverse; a torn loop's reverse is
//! `nonlinear::torn_vjp` (the implicit function theorem).

use super::expr::Emitter;
use super::loops::TornParts;
use super::names::Fresh;
use super::{Generator, bare, def_code, index};
use crate::slots::{Input, Step};
use crate::structure::Block;
use crate::symbolic::cse;
use crate::symbolic::reverse::{Forward, Local, Statement, reverse};
use crate::symbolic::{Cond, Expr};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

/// The number of the first reverse local among the shared locals, above
/// every local that common-subexpression elimination hands out.
const FIRST: usize = 1 << 40;

/// What the forward sweep of a unit is.
enum Unit<'a> {
    Slot(usize),
    Torn(Box<TornParts>, &'a crate::structure::Torn),
}

/// One item of a sequence of generated statements with shared locals.
enum Item<'s, 'e> {
    /// `let target = value;` headed by the equation's text.
    Assign(&'e Ident, String, &'e Expr),
    /// A reverse statement.
    Reverse(&'s Statement),
}

/// The two sweeps of a run of steps.
pub(super) struct Sweep {
    /// The forward sweep: the steps' code in `f64`, sharing sub-expressions
    /// with the reverse.
    pub(super) forward: Vec<TokenStream>,
    /// The reverse sweep, after the seeds' adjoints are defined.
    pub(super) reverse: Vec<TokenStream>,
    /// The locals of the seeds' adjoints, which the caller defines
    /// (mutable) between the sweeps.
    pub(super) seeds: Vec<Ident>,
    /// Every leaf that the reverse sweep accumulates an adjoint for outside
    /// the argument arrays, with its local.
    pub(super) adjoints: Vec<(Expr, Ident)>,
}

impl Sweep {
    /// The local of `leaf`'s adjoint, if anything adds to it.
    pub(super) fn adjoint(&self, leaf: &Expr) -> Option<&Ident> {
        self.adjoints
            .iter()
            .find(|(l, _)| l == leaf)
            .map(|(_, a)| a)
    }
}

impl Generator<'_> {
    /// The generated `derivatives_vjp`, or `None` where the default (forward
    /// mode) stays: slots whose physics holds a torn loop and user
    /// functions of more than eight arguments. A model whose `derivatives`
    /// is split into parts gets one reverse function per part.
    pub(super) fn derivatives_vjp(&self) -> Option<TokenStream> {
        let steps = self.derivative_steps();
        let body = if let Some(rolled) = self.rolled(&steps) {
            self.rolled_vjp(&steps, &rolled)?
        } else if steps.len() > super::split::SPLIT_ABOVE {
            self.split_vjp(&steps)?
        } else {
            let seeds: Vec<Expr> = self.causal.states.iter().map(|&v| Expr::Der(v)).collect();
            let sweep = self.sweep(&steps, &seeds)?;
            let seeds_code = sweep.seeds.iter().enumerate().map(|(k, name)| {
                let k = index(k);
                quote!(let mut #name = ders_bar[#k];)
            });
            let loads = self.loads(&steps);
            let (forward, reverse) = (&sweep.forward, &sweep.reverse);
            quote! {
                #loads
                #(#forward)*
                #(#seeds_code)*
                #(#reverse)*
            }
        };
        let (n_x, n_p) = (
            index(self.causal.states.len()),
            index(self.model.params.len()),
        );
        Some(quote! {
            fn derivatives_vjp<S: ::modia_runtime::Slots>(
                &self, time: f64, states: &[f64], params: &[f64], slots: &S,
                ders_bar: &[f64], states_bar: &mut [f64], params_bar: &mut [f64],
            ) -> ::core::result::Result<(), ::modia_runtime::ModelError> {
                type T = f64;
                let states: &[T; #n_x] = ::modia_runtime::__private::fixed(states, "states")?;
                let (params, weights): (&[T; #n_p], &[T]) = ::modia_runtime::__private::split_parameters(params, slots)?;
                let ders_bar: &[T; #n_x] = ::modia_runtime::__private::fixed(ders_bar, "derivative adjoints")?;
                let states_bar: &mut [T; #n_x] = ::modia_runtime::__private::fixed_mut(states_bar, "state adjoints")?;
                let (params_bar, weights_bar): (&mut [T; #n_p], &mut [T]) = ::modia_runtime::__private::split_parameters_mut(params_bar, slots)?;
                #body
                Ok(())
            }
        })
    }

    /// The body of a split model's `derivatives_vjp`: the forward parts of
    /// `derivatives` in `f64` (binding the values that later parts read),
    /// then, last part first, one reverse function per part that evaluates
    /// its steps again, seeds the adjoints of the state derivatives it
    /// computes (`ders_bar`) and of its values that later parts read (what
    /// their reverse returned), and returns the adjoints of the values of
    /// earlier parts that it reads.
    fn split_vjp(&self, steps: &[Step]) -> Option<TokenStream> {
        let parts = self.parts(steps);
        let later: Vec<super::split::Value> =
            parts.iter().flat_map(|p| p.outputs.clone()).collect();
        let slot =
            |v: &super::split::Value| index(later.iter().position(|l| l == v).expect("read later"));
        let state = |v: &super::split::Value| match v {
            super::split::Value::Der(v) => self.causal.states.iter().position(|s| s == v),
            super::split::Value::Var(_) => None,
        };
        let mut fresh = self.locals.fresh();
        let (unused, bar, returned) = (
            fresh.name("unused"),
            fresh.name("bar"),
            fresh.name("earlier_bar"),
        );
        let (earlier, later_bar) = (fresh.name("earlier"), fresh.name("later_bar"));
        let forward = self.split("derivatives_vjp_forward", steps, &unused, 0, &|_| None);
        let (n_x, n_p, n_later) = (
            index(self.causal.states.len()),
            index(self.model.params.len()),
            index(later.len()),
        );
        let mut reverse = Vec::new();
        for (k, part) in parts.iter().enumerate().rev() {
            let seeds: Vec<&super::split::Value> = (part.defines.iter())
                .filter(|d| state(d).is_some() || part.outputs.contains(d))
                .collect();
            let leaves: Vec<Expr> = seeds.iter().map(|v| v.expr()).collect();
            let sweep = self.sweep(part.steps, &leaves)?;
            let seeds_code = seeds.iter().zip(&sweep.seeds).map(|(v, name)| {
                let from_ders = state(v).map(|k| {
                    let k = index(k);
                    quote!(ders_bar[#k])
                });
                let from_later = part.outputs.iter().position(|o| o == *v).map(|j| {
                    let j = index(j);
                    quote!(#later_bar[#j])
                });
                let terms = from_ders.into_iter().chain(from_later);
                quote!(let mut #name = 0.0 #(+ #terms)*;)
            });
            let inputs_bar = part.inputs.iter().map(|v| match sweep.adjoint(&v.expr()) {
                Some(a) => quote!(#a),
                None => quote!(0.0),
            });
            let input_locals = self.value_locals(&part.inputs);
            let name = format_ident!("derivatives_vjp_part_{}", k + 1);
            let (n_in, n_out) = (index(part.inputs.len()), index(part.outputs.len()));
            let (doc, loads) = (&part.doc, self.loads(part.steps));
            let (forward, reverse_code) = (&sweep.forward, &sweep.reverse);
            let outputs_bar = part.outputs.iter().map(|o| {
                let at = slot(o);
                quote!(#bar[#at])
            });
            let accumulate = part.inputs.iter().enumerate().map(|(j, v)| {
                let (at, j) = (slot(v), index(j));
                quote!(#bar[#at] += #returned[#j];)
            });
            reverse.push(quote! {
                #[doc = #doc]
                #[inline(never)]
                #[allow(clippy::too_many_arguments)]
                fn #name<S: ::modia_runtime::Slots>(
                    time: f64, states: &[f64; #n_x], params: &[f64; #n_p], weights: &[f64], slots: &S,
                    ders_bar: &[f64; #n_x], states_bar: &mut [f64; #n_x], params_bar: &mut [f64; #n_p],
                    weights_bar: &mut [f64], #earlier: [f64; #n_in], #later_bar: [f64; #n_out],
                ) -> ::core::result::Result<[f64; #n_in], ::modia_runtime::ModelError> {
                    type T = f64;
                    let [#(#input_locals),*] = #earlier;
                    #loads
                    #(#forward)*
                    #(#seeds_code)*
                    #(#reverse_code)*
                    Ok([#(#inputs_bar),*])
                }
                let #returned = #name(
                    time, states, params, weights, slots, ders_bar, states_bar, params_bar,
                    weights_bar, [#(#input_locals),*], [#(#outputs_bar),*],
                )?;
                #(#accumulate)*
            });
        }
        Some(quote! {
            let #unused: &mut [T; 0] = &mut [];
            #forward
            let mut #bar = [0.0; #n_later];
            #(#reverse)*
        })
    }

    /// The forward and reverse sweeps of `steps`, whose outputs are the
    /// leaves `seeds`; `None` where a slot's physics holds a torn loop or a
    /// user function takes more than eight arguments.
    pub(super) fn sweep(&self, steps: &[Step], seeds: &[Expr]) -> Option<Sweep> {
        let mut units: Vec<Unit> = Vec::new();
        let mut forward: Vec<Forward> = Vec::new();
        // The forward sweep: per step, the pass's view and the code (`None`
        // for an assignment, emitted with the shared locals).
        let mut layout: Vec<Option<TokenStream>> = Vec::new();
        for step in steps {
            match *step {
                Step::Block(b) => match &self.causal.blocks[b] {
                    Block::Explicit { var, solution, .. } => {
                        forward.push(Forward::Assign {
                            target: self.causal.unknown(*var),
                            value: solution,
                        });
                        layout.push(None);
                    }
                    Block::Torn(torn) => {
                        let parts = self.torn_parts(torn);
                        forward.push(Forward::Unit {
                            inputs: parts.known.clone(),
                            outputs: parts.vars.iter().map(|&v| self.causal.unknown(v)).collect(),
                            physics: Vec::new(),
                        });
                        let (heading, definition, solve, outputs) = (
                            &parts.heading,
                            &parts.definition,
                            &parts.solve,
                            &parts.outputs,
                        );
                        layout.push(Some(quote! {
                            #[doc = #heading]
                            #definition
                            let (#(#outputs,)*) = { #solve };
                        }));
                        units.push(Unit::Torn(Box::new(parts), torn));
                    }
                },
                Step::Slot(k) => {
                    let mut physics = Vec::new();
                    for block in self.slot_blocks(k) {
                        match block {
                            Block::Explicit { var, solution, .. } => {
                                physics.push(Forward::Assign {
                                    target: self.causal.unknown(*var),
                                    value: solution,
                                })
                            }
                            Block::Torn(_) => return None,
                        }
                    }
                    let slot = &self.slots[k];
                    forward.push(Forward::Unit {
                        inputs: slot
                            .inputs
                            .iter()
                            .map(|i| i.expr().unwrap_or(Expr::Time))
                            .collect(),
                        outputs: slot
                            .outputs
                            .iter()
                            .map(|&v| self.causal.unknown(v))
                            .collect(),
                        physics,
                    });
                    layout.push(Some(self.slot_code(k)));
                    units.push(Unit::Slot(k));
                }
            }
        }
        let wide = |e: &Expr| e.any(&|e| matches!(e, Expr::User(_, args) if args.len() > 8));
        if forward.iter().any(|f| match f {
            Forward::Assign { value, .. } => wide(value),
            Forward::Unit { physics, .. } => physics
                .iter()
                .any(|p| matches!(p, Forward::Assign { value, .. } if wide(value))),
        }) {
            return None;
        }
        let rev = reverse(&forward, seeds, FIRST);
        let names = self.reverse_names(&rev, &units);

        // Forward assignments and reverse statements, with units in between.
        let mut items: Vec<Item> = Vec::new();
        let mut pieces: Vec<Option<TokenStream>> = Vec::new();
        let mut assigns = forward.iter();
        for code in &layout {
            match code {
                None => {
                    let Some(Forward::Assign { target, value }) = assigns.next() else {
                        unreachable!()
                    };
                    let (v, equation) = self.explicit_of(target);
                    items.push(Item::Assign(self.target(v), equation, value));
                    pieces.push(None);
                }
                Some(code) => {
                    assigns.next();
                    pieces.push(Some(code.clone()));
                }
            }
        }
        let split_at = items.len();
        items.extend(rev.statements.iter().map(Item::Reverse));
        let code = self.sequence(&items, &names, &units);
        // Interleave: the forward items with the units' code, then the reverse.
        let mut forward_items = code[..split_at].iter();
        let forward = pieces
            .iter()
            .map(|p| match p {
                Some(code) => code.clone(),
                None => forward_items
                    .next()
                    .expect("one item per assignment")
                    .clone(),
            })
            .collect();
        let adjoints = (rev.locals.iter().zip(&names))
            .filter_map(|(l, name)| match l {
                Local::Adjoint(leaf) => Some((leaf.clone(), name.clone())),
                _ => None,
            })
            .collect();
        Some(Sweep {
            forward,
            reverse: code[split_at..].to_vec(),
            seeds: names[..seeds.len()].to_vec(),
            adjoints,
        })
    }

    /// The variable of an assignment's target and the text of its equation.
    fn explicit_of(&self, target: &Expr) -> (usize, String) {
        let v = match target {
            Expr::Var(v) | Expr::Der(v) => *v,
            _ => unreachable!("assignments target variables"),
        };
        let equation = self.explicit_of[v].expect("an explicit block computes the target");
        (v, format!(" {}", self.model.equations[equation].text))
    }

    /// Readable names of the reverse locals: `x_bar` for the adjoint of
    /// `x`, `bar_1`, … for inner nodes, `d_f_1` for the partial of `f` in
    /// its first argument, `slot_bar_u` for a unit's input `u`.
    fn reverse_names(&self, rev: &crate::symbolic::reverse::Reverse, units: &[Unit]) -> Vec<Ident> {
        let mut fresh = self.locals.fresh();
        for s in self.slots {
            for what in ["inputs", "outputs", "internals"] {
                fresh.reserve(&format!("{}_{what}", s.name));
            }
        }
        let mut partials: Vec<Option<String>> = vec![None; rev.locals.len()];
        fn visit(statements: &[Statement], partials: &mut Vec<Option<String>>) {
            for s in statements {
                match s {
                    Statement::Gradient {
                        path, partials: ps, ..
                    } => {
                        let f = bare(&path.segments.last().expect("a path").ident);
                        for (k, p) in ps.iter().enumerate() {
                            if let Some(p) = p {
                                partials[*p] = Some(format!("d_{f}_{}", k + 1));
                            }
                        }
                    }
                    Statement::Unit { physics, .. } => visit(physics, partials),
                    _ => {}
                }
            }
        }
        visit(&rev.statements, &mut partials);
        let mut nodes = 0;
        rev.locals
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let base = match l {
                    Local::Adjoint(leaf) => format!("{}_bar", self.leaf_local(leaf)),
                    Local::Node => {
                        nodes += 1;
                        format!("bar_{nodes}")
                    }
                    Local::Partial { .. } => partials[k].clone().expect("named by its call"),
                    Local::Input { unit, input } => match &units[*unit] {
                        Unit::Slot(s) => {
                            let slot = &self.slots[*s];
                            let leaf = match &slot.inputs[*input] {
                                Input::Time => "time".to_owned(),
                                i => self.leaf_local(&i.expr().expect("not time")),
                            };
                            format!("{}_bar_{leaf}", slot.name)
                        }
                        Unit::Torn(parts, torn) => {
                            format!(
                                "loop{}_bar_{}",
                                torn.index,
                                self.leaf_local(&parts.known[*input])
                            )
                        }
                    },
                };
                fresh.name(&base)
            })
            .collect()
    }

    fn leaf_local(&self, leaf: &Expr) -> String {
        bare(match leaf {
            Expr::Var(v) => &self.locals.vars[*v],
            Expr::Der(v) => &self.locals.ders[*v],
            Expr::Param(i) => &self.locals.params[*i],
            other => unreachable!("no local for {other:?}"),
        })
    }

    /// The code of `items`, one entry per item, with the sub-expressions
    /// they repeat shared (the reverse locals named by `names`).
    fn sequence(&self, items: &[Item], names: &[Ident], units: &[Unit]) -> Vec<TokenStream> {
        let mut exprs: Vec<&Expr> = Vec::new();
        for item in items {
            match item {
                Item::Assign(_, _, value) => exprs.push(value),
                Item::Reverse(s) => match s {
                    Statement::Let { value, .. } | Statement::Accumulate { value, .. } => {
                        exprs.push(value)
                    }
                    Statement::Gradient { args, .. } => exprs.extend(args),
                    Statement::Unit { outputs, .. } => exprs.extend(outputs),
                },
            }
        }
        let steps = cse::eliminate(&exprs);
        let mut shared = self.shared_names(&exprs, &steps);
        let n = shared.len();
        shared.extend(names.iter().cloned());
        let emitter = Emitter {
            locals: &self.locals,
            shared: &shared,
            ty: quote!(T),
        };
        // One expression after elimination: its definitions, then its code.
        let mut steps = steps.into_iter();
        let mut next = || {
            let step = steps.next().expect("one step per expression");
            let defs: Vec<TokenStream> = step
                .defs
                .iter()
                .map(|d| def_code(&renumber_def(d, n), &emitter))
                .collect();
            (defs, emitter.scalar(&renumber(&step.expr, n)))
        };
        items
            .iter()
            .map(|item| match item {
                Item::Assign(target, doc, _) => {
                    let (defs, value) = next();
                    let doc_ident = format_ident!("doc");
                    let statements: Vec<TokenStream> = defs
                        .into_iter()
                        .chain([quote!(let #target = #value;)])
                        .collect();
                    let (first, rest) = (&statements[0], &statements[1..]);
                    quote! {
                        #[#doc_ident = #doc]
                        #first
                        #(#rest)*
                    }
                }
                Item::Reverse(s) => match s {
                    Statement::Let { local, value: _ } => {
                        let (defs, value) = next();
                        let name = &names[*local];
                        quote!(#(#defs)* let #name = #value;)
                    }
                    Statement::Accumulate {
                        local, leaf, first, ..
                    } => {
                        let (defs, value) = next();
                        let target = self.accumulator(leaf, &names[*local]);
                        if *first && !target.1 {
                            let t = target.0;
                            quote!(#(#defs)* let mut #t = #value;)
                        } else {
                            let t = target.0;
                            quote!(#(#defs)* #t += #value;)
                        }
                    }
                    Statement::Gradient {
                        path,
                        args,
                        partials,
                        guard,
                    } => {
                        let mut defs = Vec::new();
                        let values: Vec<TokenStream> = args
                            .iter()
                            .map(|_| {
                                let (d, v) = next();
                                defs.extend(d);
                                v
                            })
                            .collect();
                        let bound = partials.iter().map(|p| match p {
                            Some(p) => {
                                let name = &names[*p];
                                quote!(#name)
                            }
                            None => quote!(_),
                        });
                        let call =
                            quote!(::modia_runtime::__private::user_fn_gradient(#path, (#(#values,)*)));
                        let value = self.guard(guard.as_ref(), call, args.len(), &emitter);
                        quote!(#(#defs)* let [#(#bound),*] = #value;)
                    }
                    Statement::Unit {
                        unit,
                        outputs,
                        inputs,
                        declared,
                        physics,
                    } => {
                        let mut defs = Vec::new();
                        let adjoints: Vec<TokenStream> = outputs
                            .iter()
                            .map(|_| {
                                let (d, v) = next();
                                defs.extend(d);
                                v
                            })
                            .collect();
                        let bound: Vec<TokenStream> = inputs
                            .iter()
                            .map(|p| match p {
                                Some(p) => {
                                    let name = &names[*p];
                                    quote!(#name)
                                }
                                None => quote!(_),
                            })
                            .collect();
                        let declared = declared.iter().map(|l| {
                            let name = &names[*l];
                            quote!(let mut #name = 0.0;)
                        });
                        let body = match &units[*unit] {
                            Unit::Slot(k) => {
                                self.slot_reverse(*k, &adjoints, &bound, physics, names, units)
                            }
                            Unit::Torn(parts, torn) => {
                                torn_reverse(parts, torn.tearing.len(), &adjoints, &bound)
                            }
                        };
                        quote!(#(#defs)* #(#declared)* #body)
                    }
                },
            })
            .collect()
    }

    /// `(target, in_array)`: where an adjoint accumulates: `states_bar[k]`
    /// for a state, `params_bar[i]` for a parameter (both only added to),
    /// else its local.
    fn accumulator(&self, leaf: &Expr, local: &Ident) -> (TokenStream, bool) {
        match leaf {
            Expr::Var(v) if self.causal.is_state[*v] => {
                let k = index(self.state_of[*v].expect("a state"));
                (quote!(states_bar[#k]), true)
            }
            Expr::Param(i) => {
                let i = index(*i);
                (quote!(params_bar[#i]), true)
            }
            _ => (quote!(#local), false),
        }
    }

    /// `value` (an array of `n`) where `guard` holds, zeros elsewhere.
    fn guard(
        &self,
        guard: Option<&Cond>,
        value: TokenStream,
        n: usize,
        emitter: &Emitter,
    ) -> TokenStream {
        match guard {
            None => value,
            Some(c) => {
                let n = index(n);
                let cond = emitter.cond(c);
                quote!(if #cond { #value } else { [0.0; #n] })
            }
        }
    }

    /// The reverse of slot `k`: `Slots::vjp` with the adjoints of its
    /// outputs, and, where the slot runs its physics, the physics again
    /// (its own values) and its reverse.
    fn slot_reverse(
        &self,
        k: usize,
        adjoints: &[TokenStream],
        bound: &[TokenStream],
        physics: &[Statement],
        names: &[Ident],
        units: &[Unit],
    ) -> TokenStream {
        let slot = &self.slots[k];
        let mut fresh: Fresh = self.locals.fresh();
        let inputs = fresh.name(&format!("{}_inputs", slot.name));
        let outputs_bar = fresh.name(&format!("{}_outputs_bar", slot.name));
        let inputs_bar = fresh.name(&format!("{}_inputs_bar", slot.name));
        let n_in = index(slot.inputs.len());
        let slot_index = index(k);
        let comment = format!(" reverse of slot `{}`", slot.name);
        // The physics' values and their reverse, sharing sub-expressions.
        let mut items: Vec<Item> = Vec::new();
        let assigned: Vec<(usize, String, &Expr)> = self
            .slot_blocks(k)
            .into_iter()
            .filter_map(|b| match b {
                Block::Explicit {
                    var,
                    solution,
                    equation,
                } => Some((
                    *var,
                    format!(" {}", self.model.equations[*equation].text),
                    solution,
                )),
                Block::Torn(_) => None,
            })
            .collect();
        for (v, doc, value) in &assigned {
            items.push(Item::Assign(self.target(*v), doc.clone(), value));
        }
        items.extend(physics.iter().map(Item::Reverse));
        let physics_code = self.sequence(&items, names, units);
        quote! {
            #[doc = #comment]
            let #outputs_bar = [#(#adjoints),*];
            let mut #inputs_bar = [0.0; #n_in];
            slots.vjp(#slot_index, &#inputs, weights, &#outputs_bar, &mut #inputs_bar, weights_bar);
            if slots.needs_physics(#slot_index) {
                #(#physics_code)*
            }
            let [#(#bound),*] = #inputs_bar;
        }
    }
}

/// The reverse of a torn loop by `nonlinear::torn_vjp`.
fn torn_reverse(
    parts: &TornParts,
    n_tear: usize,
    adjoints: &[TokenStream],
    bound: &[TokenStream],
) -> TokenStream {
    let TornParts {
        value,
        inputs,
        outputs,
        slots,
        ..
    } = parts;
    let tear = &outputs[..n_tear];
    let (tear_bar, inner_bar) = adjoints.split_at(n_tear);
    let (weights, weights_bar) = if *slots {
        (quote!(weights), quote!(weights_bar))
    } else {
        (quote!(&[]), quote!(&mut []))
    };
    quote! {
        /// reverse of the loop by the implicit function theorem
        let [#(#bound),*] = ::modia_runtime::__private::torn_vjp(
            &#value, time, &[#(#inputs),*], &[#(#tear),*], #weights,
            (&[#(#tear_bar),*], &[#(#inner_bar),*]), #weights_bar,
        )?;
    }
}

/// `e` with the reverse locals (`Expr::Shared(FIRST + k)`) numbered from
/// `n` on, after the `n` shared locals of common-subexpression elimination.
fn renumber(e: &Expr, n: usize) -> Expr {
    e.rewrite(&mut |e| match e {
        Expr::Shared(k) if *k >= FIRST => Some(Expr::Shared(k - FIRST + n)),
        _ => None,
    })
}

fn renumber_def(d: &cse::Def, n: usize) -> cse::Def {
    match d {
        cse::Def::Value { local, value } => cse::Def::Value {
            local: *local,
            value: renumber(value, n),
        },
        cse::Def::SinCos { sin, cos, arg } => cse::Def::SinCos {
            sin: *sin,
            cos: *cos,
            arg: renumber(arg, n),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::line_of;
    use super::*;
    use crate::syntax::ModelBlock;

    /// The formatted `derivatives_vjp` of the first model in `src`.
    pub(super) fn vjp_source(src: &str) -> String {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        let causal = crate::structure::causalize(&flat, &[]).unwrap();
        let steps: Vec<Step> = (0..causal.blocks.len()).map(Step::Block).collect();
        let item = Generator::new(&flat, &causal, &[], &steps)
            .derivatives_vjp()
            .unwrap();
        super::super::pretty::pretty(&quote!(impl M for N { #item }))
    }

    #[test]
    fn the_reverse_sweep_shares_the_forward_partials_and_guards_branches() {
        let src = vjp_source(
            "model M { param k = 2; var x(init = 1), y(init = 0), u; equations { u = sin(x) * k + if time < 1 { exp(y) } else { x / y }; der(x) = u * y; der(y) = -x + g(u, y); } }",
        );
        let find = |line: &str| line_of(&src, line);
        // The cosine the reverse needs comes with the forward sine.
        let pair = find("let (sin_x, cos_x) = ::modia_runtime::__private::sin_cos(x);");
        let seed = find("let mut der_x_bar = ders_bar[0];");
        assert!(pair < seed, "{src}");
        find("states_bar[0] += bar_1 * cos_x;");
        find("params_bar[0] += u_bar * sin_x;");
        // A user function's partials, by dual numbers.
        find("let [d_g_1, d_g_2] = ::modia_runtime::__private::user_fn_gradient(g, (u, y));");
        // Each branch gets the adjoint only where it is taken.
        find(
            "states_bar[0] += if !(::modia_runtime::__private::value(time) < 1.0) { u_bar / y } else { <T>::from(0.0) };",
        );
        find(
            "states_bar[1] += if ::modia_runtime::__private::value(time) < 1.0 { u_bar * (::modia_runtime::__private::exp(y)) } else { <T>::from(0.0) };",
        );
    }

    /// `x' = a_250` with `a_1 = sin(x)`, `a_k = a_(k−1)·x` (`+ x` where 3 or
    /// 7 divides `k`, so that no run is regular enough for a loop): 251
    /// steps, split into three parts of which each reads the last value of
    /// the one before.
    #[test]
    fn a_split_model_reverses_its_parts_last_first_passing_adjoints_back() {
        let n = 250;
        let vars: Vec<String> = (1..=n).map(|k| format!("a{k}")).collect();
        let equations: String = (2..=n)
            .map(|k| {
                let op = if k % 3 == 0 || k % 7 == 0 { '+' } else { '*' };
                format!("a{k} = a{} {op} x; ", k - 1)
            })
            .collect();
        let src = vjp_source(&format!(
            "model M {{ var x(init = 1), {}; equations {{ a1 = sin(x); {equations} der(x) = a{n}; }} }}",
            vars.join(", ")
        ));
        let find = |line: &str| line_of(&src, line);
        // The forward parts bind the values that later parts read; the
        // last, which computes none, is left to its reverse.
        let forward = find(
            "let [a200] = derivatives_vjp_forward_part_2(time, states, params, weights, slots, unused, [a100])?;",
        );
        assert!(!src.contains("derivatives_vjp_forward_part_3("), "{src}");
        // Last part first, each seeded with the adjoints of what the later
        // ones read and handing back those of what it reads.
        let call = |k: usize, earlier: &str, later: &str| {
            find(&format!(
                "let earlier_bar = derivatives_vjp_part_{k}(time, states, params, weights, slots, ders_bar, states_bar, params_bar, weights_bar, {earlier}, {later})?;"
            ))
        };
        let third = call(3, "[a200]", "[]");
        let second = call(2, "[a100]", "[bar[1]]");
        let first = call(1, "[]", "[bar[0]]");
        assert!(forward < third && third < second && second < first, "{src}");
        assert_eq!(find("bar[1] += earlier_bar[0];"), third + 1);
        assert_eq!(find("bar[0] += earlier_bar[0];"), second + 1);
        find("let mut der_x_bar = 0.0 + ders_bar[0];");
        find("Ok([a200_bar])");
        find("let mut a200_bar = 0.0 + later_bar[0];");
        find("Ok([a100_bar])");
        find("Ok([])");
    }
}
