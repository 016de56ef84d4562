//! Large regular models: `derivatives` and `observe` with loops where the
//! sorted assignments repeat one shape over array positions (the plan is
//! [`crate::reroll`]'s).
//!
//! Every computed value has a position in one layout: the algebraic
//! variables in variable order, then the state derivatives in state order,
//! which is the order of `observe`'s outputs without the states and the
//! aliases. An assignment's shape is its solution with each variable,
//! derivative and parameter replaced by a numbered leaf; assignments of one
//! shape whose positions move by constant strides run as one loop, which
//! reads its leaves from the arrays (`states`, `params`, the computed
//! values) and writes its value there. `derivatives` keeps the values that
//! loops read or write in one vector; `observe` keeps them in its output
//! array. The remaining steps (irregular assignments, torn loops, slots)
//! stay straight-line code between the loops, reading loop results into
//! locals where they need them.

use super::expr::Emitter;
use super::split::Value;
use super::{Generator, index};
use crate::reroll::order::{Plan, Unit, plan};
use crate::reroll::runs::{Run, runs};
use crate::reroll::{Place, Row, Space};
use crate::slots::Step;
use crate::structure::Block;
use crate::symbolic::Expr;
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use std::collections::{HashMap, HashSet};

/// Assignments of one shape needed for a loop.
const MIN_RUN: usize = 8;

/// A step list planned with loops.
pub(super) struct Rolled {
    /// The runs and units over step indices.
    pub(super) plan: Plan,
    /// The shape of each explicit step: its template (leaves as
    /// `Expr::Shared(j)`) and its row.
    pub(super) shapes: HashMap<usize, (Expr, Row)>,
    /// The layout of the computed values.
    pub(super) positions: Positions,
    /// What each step reads and computes.
    pub(super) ios: Vec<super::split::StepIo>,
}

/// Which function the code is for.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Target {
    Derivatives,
    Observe,
    /// The forward sweep of `derivatives_vjp`: every computed value kept
    /// for the reverse sweep, no outputs.
    Vjp,
}

impl Generator<'_> {
    /// The position in `observe`'s outputs of layout position `p`.
    fn out_pos(&self, positions: &Positions, p: usize) -> usize {
        let n_x = self.causal.states.len();
        if p < positions.algebraic() {
            n_x + p
        } else {
            p + n_x + self.model.aliases.len()
        }
    }

    pub(super) fn state_index(&self, v: usize) -> usize {
        self.state_of[v].expect("a state")
    }

    /// The plan of `steps` with loops, if the model is large and has runs.
    pub(super) fn rolled(&self, steps: &[Step]) -> Option<Rolled> {
        if steps.len() <= super::split::SPLIT_ABOVE {
            return None;
        }
        let positions = Positions::new(self);
        let mut shapes = HashMap::new();
        let mut rows = Vec::new();
        let mut row_step = Vec::new();
        for (s, step) in steps.iter().enumerate() {
            if let Some(shape) = self.shape(step, &positions) {
                rows.push(shape.1.clone());
                row_step.push(s);
                shapes.insert(s, shape);
            }
        }
        let found: Vec<Run> = runs(&rows, MIN_RUN)
            .into_iter()
            .map(|mut run| {
                run.rows = run.rows.iter().map(|&r| row_step[r]).collect();
                run
            })
            .collect();
        if found.is_empty() {
            return None;
        }
        let mut producer: HashMap<Value, usize> = HashMap::new();
        let ios: Vec<_> = steps.iter().map(|s| self.step_io(s)).collect();
        for (s, io) in ios.iter().enumerate() {
            for &d in &io.defines {
                producer.insert(d, s);
            }
        }
        let reads: Vec<Vec<usize>> = ios
            .iter()
            .map(|io| {
                io.reads
                    .iter()
                    .filter_map(|r| producer.get(r).copied())
                    .collect()
            })
            .collect();
        let plan = plan(steps.len(), &reads, found);
        if plan.runs.is_empty() {
            return None;
        }
        Some(Rolled {
            plan,
            shapes,
            positions,
            ios,
        })
    }

    /// The template and row of an explicit step.
    fn shape(&self, step: &Step, positions: &Positions) -> Option<(Expr, Row)> {
        let Step::Block(b) = step else { return None };
        let Block::Explicit { var, solution, .. } = &self.causal.blocks[*b] else {
            return None;
        };
        let mut leaves = Vec::new();
        let template = abstract_leaves(solution, &mut leaves);
        let target = self.computed(*var);
        let mut places = vec![Place {
            space: Space::Values,
            pos: positions.of(target),
        }];
        let mut kinds = String::new();
        if let Value::Der(v) = target {
            places.push(Place {
                space: Space::Out,
                pos: self.state_index(v),
            });
            kinds.push('d');
        }
        for leaf in &leaves {
            let (place, kind) = match *leaf {
                Expr::Var(v) if self.causal.is_state[v] => (
                    Place {
                        space: Space::States,
                        pos: self.state_index(v),
                    },
                    's',
                ),
                Expr::Var(v) => (
                    Place {
                        space: Space::Values,
                        pos: positions.of(Value::Var(v)),
                    },
                    'v',
                ),
                Expr::Der(v) => (
                    Place {
                        space: Space::Values,
                        pos: positions.of(Value::Der(v)),
                    },
                    'd',
                ),
                Expr::Param(i) => (
                    Place {
                        space: Space::Params,
                        pos: i,
                    },
                    'p',
                ),
                _ => unreachable!("leaves are variables, derivatives and parameters"),
            };
            places.push(place);
            kinds.push(kind);
        }
        let key = format!("{kinds}|{template:?}");
        Some((template, Row { key, places }))
    }

    /// `derivatives`' body for a rolled plan: the units in order, then the
    /// stores of the state derivatives that straight-line code computed.
    pub(super) fn rolled_derivatives(&self, steps: &[Step], rolled: &Rolled) -> TokenStream {
        let mut fresh = self.locals.fresh();
        let values = fresh.name("values");
        let body = self.rolled_units(steps, rolled, Target::Derivatives, &values, &mut fresh);
        // The layout holds the algebraic variables, then the derivatives.
        let n = if body.uses_values {
            let zeros = values_array(self.causal.is_state.len());
            quote!(let mut #values = #zeros;)
        } else {
            TokenStream::new()
        };
        let code = body.code;
        quote!(#n #code)
    }

    /// `observe`'s body for a rolled plan: the states, the units in order
    /// (each storing what it computes into `out`), then the aliases.
    pub(super) fn rolled_observe(&self, rolled: &Rolled) -> TokenStream {
        let mut fresh = self.locals.fresh();
        let out = format_ident!("out");
        let body = self.rolled_units(self.steps, rolled, Target::Observe, &out, &mut fresh);
        let n_x = index(self.causal.states.len());
        let aliases = self.rolled_aliases(&mut fresh);
        let code = body.code;
        quote! {
            out[..#n_x].copy_from_slice(states);
            #code
            #aliases
        }
    }

    /// The code of the units of `rolled` for `target`; `store` names the
    /// array of computed values (`values`, or `out` in `observe`).
    pub(super) fn rolled_units(
        &self,
        steps: &[Step],
        rolled: &Rolled,
        target: Target,
        store: &Ident,
        fresh: &mut super::names::Fresh,
    ) -> Body {
        let (positions, ios) = (&rolled.positions, &rolled.ios);
        let in_loop: HashSet<usize> = rolled
            .plan
            .runs
            .iter()
            .flat_map(|r| r.rows.clone())
            .collect();
        let reads_of = |in_loops: bool| -> HashSet<Value> {
            (0..steps.len())
                .filter(|s| in_loop.contains(s) == in_loops)
                .flat_map(|s| ios[s].reads.iter().copied())
                .collect()
        };
        let loop_defined: HashSet<Value> = in_loop
            .iter()
            .flat_map(|&s| ios[s].defines.clone())
            .collect();
        // The values kept in the array: everything in `observe`; in
        // `derivatives` what loops read, and what they compute that
        // straight-line code reads.
        let stored: HashSet<Value> = match target {
            Target::Observe | Target::Vjp => ios.iter().flat_map(|io| io.defines.clone()).collect(),
            Target::Derivatives => {
                let single_reads = reads_of(false);
                let mut stored = reads_of(true);
                stored.extend(loop_defined.intersection(&single_reads).copied());
                stored
            }
        };
        let offset = |p: usize| match target {
            Target::Derivatives | Target::Vjp => p,
            Target::Observe => self.out_pos(positions, p),
        };
        // Loads of the states and parameters that straight-line code reads.
        let singles: Vec<Step> = (0..steps.len())
            .filter(|s| !in_loop.contains(s))
            .map(|s| steps[s])
            .collect();
        let mut code = vec![self.single_loads(&singles)];
        let mut loaded: HashSet<Value> = HashSet::new();
        let mut batch: Vec<usize> = Vec::new();
        let flush =
            |batch: &mut Vec<usize>, code: &mut Vec<TokenStream>, loaded: &mut HashSet<Value>| {
                if batch.is_empty() {
                    return;
                }
                for &s in batch.iter() {
                    for &r in &ios[s].reads {
                        if loop_defined.contains(&r) && loaded.insert(r) {
                            let (local, at) = (self.value_local(r), index(offset(positions.of(r))));
                            code.push(quote!(let #local = #store[#at];));
                        }
                    }
                }
                let batch_steps: Vec<Step> = batch.iter().map(|&s| steps[s]).collect();
                code.extend(self.step_code(&batch_steps));
                for &s in batch.iter() {
                    for &d in &ios[s].defines {
                        loaded.insert(d);
                        let local = self.value_local(d);
                        if stored.contains(&d) {
                            let at = index(offset(positions.of(d)));
                            code.push(quote!(#store[#at] = #local;));
                        }
                        if let (Target::Derivatives, Value::Der(v)) = (target, d) {
                            let k = index(self.state_index(v));
                            code.push(quote!(ders[#k] = #local;));
                        }
                    }
                }
                batch.clear();
            };
        let counter = fresh.name("c");
        for unit in &rolled.plan.units {
            match *unit {
                Unit::Single(s) => batch.push(s),
                Unit::Loop(k) => {
                    flush(&mut batch, &mut code, &mut loaded);
                    let run = &rolled.plan.runs[k];
                    let text = self.step_text(steps[run.rows[0]]);
                    let looped = Loop {
                        run,
                        text,
                        target,
                        store,
                        counter: &counter,
                    };
                    code.push(self.loop_code(&looped, rolled, &stored, fresh));
                }
            }
        }
        flush(&mut batch, &mut code, &mut loaded);
        Body {
            code: quote!(#(#code)*),
            uses_values: !stored.is_empty(),
        }
    }

    /// The equation text of an explicit step.
    fn step_text(&self, step: Step) -> String {
        match step {
            Step::Block(b) => match &self.causal.blocks[b] {
                Block::Explicit { equation, .. } => self.model.equations[*equation].text.clone(),
                Block::Torn(_) => unreachable!("runs hold explicit blocks"),
            },
            Step::Slot(_) => unreachable!("runs hold explicit blocks"),
        }
    }

    /// The loop of one run.
    fn loop_code(
        &self,
        looped: &Loop<'_>,
        rolled: &Rolled,
        stored: &HashSet<Value>,
        fresh: &super::names::Fresh,
    ) -> TokenStream {
        let positions = &rolled.positions;
        // Each loop's locals are its own.
        let fresh = &mut fresh.clone();
        let Loop {
            run,
            text,
            target,
            store,
            counter,
        } = looped;
        let target = *target;
        let (template, row) = &rolled.shapes[&run.rows[0]];
        let is_der = row.places.get(1).is_some_and(|p| p.space == Space::Out);
        let first_leaf = if is_der { 2 } else { 1 };
        // Leaf locals, avoiding the functions the template calls.
        template.visit(&mut |e| {
            if let Expr::User(path, _) = e
                && let Some(f) = path.get_ident()
            {
                fresh.reserve(&f.to_string());
            }
        });
        let leaves: Vec<Ident> = (first_leaf..row.places.len())
            .map(|j| fresh.name(&format!("leaf_{}", j - first_leaf)))
            .collect();
        let at = |j: usize, extra: usize| affine(run.start[j] + extra, run.stride[j], counter);
        let offset_of = |p: usize| match target {
            Target::Derivatives | Target::Vjp => 0,
            Target::Observe => self.out_pos(positions, p) - p,
        };
        let loads = (first_leaf..row.places.len())
            .zip(&leaves)
            .map(|(j, leaf)| {
                let place = row.places[j];
                let read = match place.space {
                    Space::States => {
                        let i = at(j, 0);
                        quote!(states[#i])
                    }
                    Space::Params => {
                        let i = at(j, 0);
                        quote!(params[#i])
                    }
                    Space::Values => {
                        let i = at(j, offset_of(place.pos));
                        quote!(#store[#i])
                    }
                    Space::Out => unreachable!("a leaf is read, not written"),
                };
                quote!(let #leaf = #read;)
            });
        let emitter = Emitter {
            locals: &self.locals,
            shared: &leaves,
            ty: quote!(T),
        };
        let value = emitter.scalar(template);
        let result = fresh.name("value");
        let mut stores = Vec::new();
        let keep = run.rows.iter().any(|s| {
            let (_, r) = &rolled.shapes[s];
            stored.contains(&positions.value_at(r.places[0].pos))
        });
        if keep {
            let i = at(0, offset_of(row.places[0].pos));
            stores.push(quote!(#store[#i] = #result;));
        }
        if is_der && target == Target::Derivatives {
            let i = at(1, 0);
            stores.push(quote!(ders[#i] = #result;));
        }
        let len = index(run.rows.len());
        let doc = format!(" {text} ({} times)", run.rows.len());
        quote! {
            #[doc = #doc]
            for #counter in 0..#len {
                #(#loads)*
                let #result = #value;
                #(#stores)*
            }
        }
    }
}

/// One run to emit as a loop.
struct Loop<'r> {
    run: &'r Run,
    /// The equation text of its first statement.
    text: String,
    target: Target,
    /// The array of computed values.
    store: &'r Ident,
    counter: &'r Ident,
}

/// The code of a rolled function body, and whether it uses the array of
/// computed values.
pub(super) struct Body {
    pub(super) code: TokenStream,
    pub(super) uses_values: bool,
}

/// Positions of the computed values in the layout, both ways.
pub(super) struct Positions {
    of: HashMap<Value, usize>,
    at: Vec<Value>,
    /// How many algebraic variables come before the derivatives.
    algebraic: usize,
}

impl Positions {
    pub(super) fn new(g: &Generator<'_>) -> Positions {
        let algebraic = (0..g.model.vars.len())
            .filter(|&v| !g.causal.is_state[v])
            .map(Value::Var);
        let ders = g.causal.states.iter().map(|&v| Value::Der(v));
        let at: Vec<Value> = algebraic.chain(ders).collect();
        let of = at.iter().enumerate().map(|(p, &v)| (v, p)).collect();
        let algebraic = at.len() - g.causal.states.len();
        Positions { of, at, algebraic }
    }

    /// The position of the first derivative: the number of algebraic
    /// variables.
    pub(super) fn algebraic(&self) -> usize {
        self.algebraic
    }

    pub(super) fn of(&self, v: Value) -> usize {
        self.of[&v]
    }

    fn value_at(&self, p: usize) -> Value {
        self.at[p]
    }
}

/// `e` with every variable, derivative and parameter replaced by
/// `Expr::Shared(j)`, `j` its position in `leaves` (first appearance).
pub(super) fn abstract_leaves(e: &Expr, leaves: &mut Vec<Expr>) -> Expr {
    // By hash: a reduction over a whole array has as many leaves.
    let mut seen: HashMap<(u8, usize), usize> = HashMap::new();
    e.rewrite(&mut |e| {
        let key = match *e {
            Expr::Var(v) => (0, v),
            Expr::Der(v) => (1, v),
            Expr::Param(i) => (2, i),
            _ => return None,
        };
        let j = *seen.entry(key).or_insert_with(|| {
            leaves.push(e.clone());
            leaves.len() - 1
        });
        Some(Expr::Shared(j))
    })
}

impl Generator<'_> {
    /// Loads of the states and parameters that the straight-line steps
    /// `singles` read.
    pub(super) fn single_loads(&self, singles: &[Step]) -> TokenStream {
        let (mut states, mut params) = (HashSet::new(), Vec::new());
        for s in singles {
            let io = self.step_io(s);
            states.extend(io.states);
            params.extend(io.params);
        }
        let state_loads = self
            .causal
            .states
            .iter()
            .enumerate()
            .filter(|(_, v)| states.contains(*v))
            .map(|(k, &v)| {
                let (local, k) = (&self.locals.vars[v], index(k));
                quote!(let #local = states[#k];)
            });
        let params: Vec<&Expr> = params.iter().collect();
        let param_loads = self.load_params(&params);
        quote!(#(#state_loads)* #(#param_loads)*)
    }

    /// The alias copies of a rolled `observe`: loops over runs of aliases
    /// of one form (`±` a state, a variable or a parameter, or one
    /// constant) whose positions move by constant strides, single copies
    /// for the others.
    fn rolled_aliases(&self, fresh: &mut super::names::Fresh) -> TokenStream {
        let signals = self.signals();
        let position = super::split::observe_positions(&signals);
        let first_alias = (signals.iter())
            .position(|s| matches!(s, super::Signal::Alias(_)))
            .unwrap_or(signals.len());
        let rows: Vec<Row> = (self.model.aliases.iter().enumerate())
            .map(|(a, alias)| {
                let (negated, leaf) = match &alias.value {
                    Expr::Neg(e) => ("-", &**e),
                    e => ("+", e),
                };
                let dst = Place {
                    space: Space::Out,
                    pos: first_alias + a,
                };
                let (form, src) = match leaf {
                    Expr::Var(v) => (
                        "x".to_owned(),
                        Some(Place {
                            space: Space::Out,
                            pos: position[&Value::Var(*v)],
                        }),
                    ),
                    Expr::Param(i) => (
                        "p".to_owned(),
                        Some(Place {
                            space: Space::Params,
                            pos: *i,
                        }),
                    ),
                    other => (format!("{other:?}"), None),
                };
                Row {
                    key: format!("{negated}{form} {}", family(&alias.name)),
                    places: std::iter::once(dst).chain(src).collect(),
                }
            })
            .collect();
        let found = runs(&rows, MIN_RUN);
        let counter = fresh.name("c");
        let mut looped = vec![false; rows.len()];
        let loops: Vec<TokenStream> = found
            .iter()
            .map(|run| {
                run.rows.iter().for_each(|&r| looped[r] = true);
                let alias = &self.model.aliases[run.rows[0]];
                let at = |j: usize| affine(run.start[j], run.stride[j], &counter);
                let dst = at(0);
                let src = match run.start.len() {
                    1 => super::split::alias_from_out(&alias.value, &position),
                    _ => {
                        let i = at(1);
                        let read = match rows[run.rows[0]].places[1].space {
                            Space::Params => quote!(params[#i]),
                            _ => quote!(out[#i]),
                        };
                        match &alias.value {
                            Expr::Neg(_) => quote!(-#read),
                            _ => read,
                        }
                    }
                };
                let len = index(run.rows.len());
                quote! {
                    for #counter in 0..#len {
                        out[#dst] = #src;
                    }
                }
            })
            .collect();
        let singles = (self.model.aliases.iter().enumerate())
            .filter(|(a, _)| !looped[*a])
            .map(|(a, alias)| {
                let at = index(first_alias + a);
                let value = super::split::alias_from_out(&alias.value, &position);
                quote!(out[#at] = #value;)
            });
        quote!(#(#loops)* #(#singles)*)
    }
}

/// Computed values kept on the stack up to this many (2048 values are
/// 278 kB in 16-lane dual numbers); more go to the heap.
const ON_STACK: usize = 2048;

/// An array of `n` zeros in `T` for the computed values: on the stack for
/// a small model (no allocation per call), on the heap for a large one.
pub(super) fn values_array(n: usize) -> TokenStream {
    let len = index(n);
    if n <= ON_STACK {
        quote!([<T>::from(0.0); #len])
    } else {
        quote!(::modia_runtime::__private::zeros::<T, #len>())
    }
}

/// A name with its indices left out: `R[].p.v` for `R[3].p.v`, so that
/// the elements of one array of components are one family.
fn family(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    let mut depth = 0;
    for ch in name.chars() {
        match ch {
            '[' => {
                depth += 1;
                out.push(ch);
            }
            ']' => {
                depth -= 1;
                out.push(ch);
            }
            _ if depth > 0 => {}
            _ => out.push(ch),
        }
    }
    out
}

/// The index `start + stride · counter` as tokens.
pub(super) fn affine(start: usize, stride: isize, counter: &Ident) -> TokenStream {
    let start = index(start);
    let m = index(stride.unsigned_abs());
    match stride {
        0 => quote!(#start),
        1 => quote!(#start + #counter),
        -1 => quote!(#start - #counter),
        d if d > 0 => quote!(#start + #m * #counter),
        _ => quote!(#start - #m * #counter),
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::line_of;
    use super::*;
    use crate::syntax::ModelBlock;

    /// `derivatives` and `derivatives_vjp` of the first model in `src`.
    fn sources(src: &str) -> (String, String) {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        let causal = crate::structure::causalize(&flat, &[]).unwrap();
        let steps: Vec<Step> = (0..causal.blocks.len()).map(Step::Block).collect();
        let g = Generator::new(&flat, &causal, &[], &steps);
        let (d, v) = (g.derivatives(), g.derivatives_vjp().unwrap());
        let pretty = |item| super::super::pretty::pretty(&quote!(impl M for N { #item }));
        (pretty(d), pretty(v))
    }

    /// `x' = a_250` with `a_1 = sin(x)` and `a_k = a_(k−1)·x`: a recurrence,
    /// one loop that reads the value its previous pass wrote.
    #[test]
    fn a_recurrence_becomes_one_loop_forwards_and_one_backwards() {
        let n = 250;
        let vars: Vec<String> = (1..=n).map(|k| format!("a{k}")).collect();
        let equations: String = (2..=n)
            .map(|k| format!("a{k} = a{} * x; ", k - 1))
            .collect();
        let (d, v) = sources(&format!(
            "model M {{ var x(init = 1), {}; equations {{ a1 = sin(x); {equations} der(x) = a{n}; }} }}",
            vars.join(", ")
        ));
        let find = |src: &str, line: &str| line_of(src, line);
        let head = find(&d, "/// a2 = a1 * x (249 times)");
        let each = find(&d, "let leaf_0 = values[0 + c];");
        find(&d, "let value = leaf_0 * leaf_1;");
        find(&d, "values[1 + c] = value;");
        assert!(head < each, "{d}");
        // The last value is read back for the derivative.
        find(&d, "let a250 = values[249];");
        find(&d, "ders[0] = der_x;");
        // The reverse counts down, adding to the adjoint of the previous pass.
        find(&v, "for c in (0..249).rev() {");
        find(&v, "let value_bar = bar[1 + c];");
        find(&v, "bar[0 + c] += value_bar * leaf_1;");
        find(&v, "states_bar[0] += value_bar * leaf_0;");
    }
}
