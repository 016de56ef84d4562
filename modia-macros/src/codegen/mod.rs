//! From a causalized flat model to the Rust type that implements
//! `modia_runtime::Model`.

mod events;
mod expr;
mod initial;
mod loops;
pub mod misspelt;
mod names;
mod pretty;
mod report;
mod rolled;
mod rolled_lists;
mod rolled_vjp;
mod slot;
mod split;
mod vjp;

use crate::flatten::FlatModel;
use crate::slots::{Slot, Step};
use crate::structure::{Block, Causal, Start};
use crate::symbolic::Expr;
use crate::symbolic::cse::{self, Def};
use expr::Emitter;
use names::Locals;
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

/// The generated type and its `Model` implementation; `starts` says how
/// each state starts (`structure::initial_starts`).
pub fn generate(
    model: &FlatModel,
    causal: &Causal,
    slots: &[Slot],
    steps: &[Step],
    starts: &[Start],
) -> syn::Result<TokenStream> {
    let generator = Generator::new(model, causal, slots, steps);
    let name = &model.name;
    let vis = &model.vis;
    let docs = &model.docs;
    let items = generator.items(starts)?;
    let source = pretty::pretty(&quote! {
        impl ::modia_runtime::Model for #name { #(#items)* }
    });
    // A misspelt built-in resolves to a deprecated stand-in: an error here.
    let deny = misspelt::calls_a_stand_in(model).then(|| quote!(#[deny(deprecated)]));
    Ok(quote! {
        #(#docs)*
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
        #vis struct #name;

        #deny
        #[allow(non_snake_case, unused_variables, unused_mut, unused_parens, unused_doc_comments, clippy::all)]
        impl ::modia_runtime::Model for #name {
            const SOURCE: &'static str = #source;
            #(#items)*
        }
    })
}

/// An index or length as an unsuffixed literal (`3`, not `3usize`).
fn index(k: usize) -> proc_macro2::Literal {
    proc_macro2::Literal::usize_unsuffixed(k)
}

/// An identifier's text without a raw prefix, to build other names from.
fn bare(i: &Ident) -> String {
    let s = i.to_string();
    s.strip_prefix("r#").map_or(s.clone(), str::to_owned)
}

struct Generator<'a> {
    model: &'a FlatModel,
    causal: &'a Causal,
    slots: &'a [Slot],
    steps: &'a [Step],
    locals: Locals,
    /// Each variable's position among the states, if it is one.
    state_of: Vec<Option<usize>>,
    /// The equation of the explicit block that computes each variable.
    explicit_of: Vec<Option<usize>>,
}

/// Signals of `observe`, in `Model::VARIABLES` order.
enum Signal {
    Value(usize),
    /// A variable removed by alias elimination, computed from its representative.
    Alias(usize),
    Derivative(usize),
}

impl<'a> Generator<'a> {
    fn new(model: &'a FlatModel, causal: &'a Causal, slots: &'a [Slot], steps: &'a [Step]) -> Self {
        let mut state_of = vec![None; model.vars.len()];
        for (k, &v) in causal.states.iter().enumerate() {
            state_of[v] = Some(k);
        }
        let mut explicit_of = vec![None; model.vars.len()];
        for block in &causal.blocks {
            if let Block::Explicit { equation, var, .. } = block {
                explicit_of[*var] = Some(*equation);
            }
        }
        Generator {
            model,
            causal,
            slots,
            steps,
            locals: Locals::new(model),
            state_of,
            explicit_of,
        }
    }

    /// The local of variable `v`'s unknown: its derivative for a state.
    fn target(&self, v: usize) -> &Ident {
        if self.causal.is_state[v] {
            &self.locals.ders[v]
        } else {
            &self.locals.vars[v]
        }
    }

    fn emitter(&self, ty: TokenStream) -> Emitter<'_> {
        Emitter {
            locals: &self.locals,
            shared: &[],
            ty,
        }
    }

    fn signals(&self) -> Vec<Signal> {
        let states = self.causal.states.iter().map(|&v| Signal::Value(v));
        let algebraic = (0..self.model.vars.len())
            .filter(|&v| !self.causal.is_state[v])
            .map(Signal::Value);
        let aliases = (0..self.model.aliases.len()).map(Signal::Alias);
        let ders = self.causal.states.iter().map(|&v| Signal::Derivative(v));
        states.chain(algebraic).chain(aliases).chain(ders).collect()
    }

    fn signal_name(&self, s: &Signal) -> String {
        match s {
            Signal::Value(v) => self.model.vars[*v].name.clone(),
            Signal::Alias(a) => self.model.aliases[*a].name.clone(),
            Signal::Derivative(v) => format!("der({})", self.model.vars[*v].name),
        }
    }

    fn items(&self, starts: &[Start]) -> syn::Result<Vec<TokenStream>> {
        let name = self.model.name.to_string();
        let states: Vec<&str> = self
            .causal
            .states
            .iter()
            .map(|&v| self.model.vars[v].name.as_str())
            .collect();
        let params: Vec<&str> = self.model.params.iter().map(|p| p.name.as_str()).collect();
        let variables: Vec<String> = self.signals().iter().map(|s| self.signal_name(s)).collect();
        let structure = report::structure(self.model, self.causal, self.slots, starts);
        let resolve = self.resolve_parameters()?;
        let partials = self.parameter_partials()?;
        let initial = self.initial_state();
        let derivatives = self.derivatives();
        let vjp = self.derivatives_vjp();
        let observe = self.observe();
        let events = events::events_const(self.model, &states, &variables)?;
        Ok(vec![
            quote!(const NAME: &'static str = #name;),
            quote!(const STATES: &'static [&'static str] = &[#(#states),*];),
            quote!(const PARAMETERS: &'static [&'static str] = &[#(#params),*];),
            quote!(const VARIABLES: &'static [&'static str] = &[#(#variables),*];),
            resolve,
            partials,
            initial,
            self.check_initial(),
            self.initial_residuals(),
            derivatives,
            vjp.unwrap_or_default(),
            observe,
            events::time_events(self.model, &self.locals),
            events,
            quote! {
                fn structure(&self) -> &'static ::modia_runtime::Structure {
                    static STRUCTURE: ::modia_runtime::Structure = #structure;
                    &STRUCTURE
                }
            },
        ])
    }

    /// Parameters in dependency order, each its override or its default.
    fn resolve_parameters(&self) -> syn::Result<TokenStream> {
        let n = index(self.model.params.len());
        let lines = self.parameter_lines(quote!(f64), false)?;
        Ok(quote! {
            fn resolve_parameters(&self, given: &[Option<f64>], params: &mut [f64]) {
                assert!(given.len() == #n && params.len() == #n, "resolve_parameters needs {} entries", #n);
                #(#lines)*
            }
        })
    }

    /// `Model::parameter_partials`: the defaults evaluated again in dual
    /// numbers with the seeded parameter's part 1, when some default uses
    /// a parameter (otherwise the trait's: none).
    fn parameter_partials(&self) -> syn::Result<TokenStream> {
        let dependent = self.model.params.iter().any(|p| {
            let mut uses = false;
            p.default
                .visit(&mut |e| uses |= matches!(e, Expr::Param(_)));
            uses
        });
        if !dependent {
            return Ok(TokenStream::new());
        }
        let n = index(self.model.params.len());
        let lines = self.parameter_lines(quote!(::modia_runtime::__private::Dual64), true)?;
        Ok(quote! {
            #[allow(non_snake_case)]
            fn parameter_partials(&self, given: &[Option<f64>], seed: usize) -> Vec<(usize, f64)> {
                assert!(given.len() == #n, "parameter_partials needs {} entries", #n);
                let mut params = vec![<::modia_runtime::__private::Dual64>::from(0.0); #n];
                #(#lines)*
                params
                    .iter()
                    .enumerate()
                    .filter(|&(j, p)| j != seed && p.eps != 0.0)
                    .map(|(j, p)| (j, p.eps))
                    .collect()
            }
        })
    }

    /// Every parameter in dependency order, in `ty`: its override or its
    /// default, stored in `params`; with `seeded`, parameter `seed` gets
    /// the derivative part 1.
    fn parameter_lines(&self, ty: TokenStream, seeded: bool) -> syn::Result<Vec<TokenStream>> {
        let order = crate::flatten::parameter_order(self.model)?;
        if let Some(lines) = self.rolled_parameter_lines(&order, &ty, seeded) {
            return Ok(lines);
        }
        let emitter = self.emitter(ty.clone());
        Ok(order
            .iter()
            .map(|&i| {
                let local = &self.locals.params[i];
                let default = emitter.scalar(&self.model.params[i].default);
                let i = index(i);
                let seed = seeded.then(|| {
                    quote! {
                        let #local: #ty = if seed == #i {
                            <#ty as ::modia_runtime::Scalar>::with_partials(#local.re, &[1.0])
                        } else {
                            #local
                        };
                    }
                });
                quote! {
                    let #local: #ty = match given[#i] { Some(value) => <#ty>::from(value), None => #default };
                    #seed
                    params[#i] = #local;
                }
            })
            .collect())
    }

    /// [`Self::parameter_lines`] as loops where the defaults are regular:
    /// each reads the parameters it uses from `params`.
    fn rolled_parameter_lines(
        &self,
        order: &[usize],
        ty: &TokenStream,
        seeded: bool,
    ) -> Option<Vec<TokenStream>> {
        let entries: Vec<rolled_lists::Entry> = order
            .iter()
            .map(|&i| rolled_lists::Entry {
                pos: i,
                value: &self.model.params[i].default,
            })
            .collect();
        let mut at_order = vec![0; self.model.params.len()];
        for (s, &i) in order.iter().enumerate() {
            at_order[i] = s;
        }
        let reads: Vec<Vec<usize>> = order
            .iter()
            .map(|&i| {
                let mut reads = Vec::new();
                self.model.params[i].default.visit(&mut |e| {
                    if let Expr::Param(j) = e {
                        reads.push(at_order[*j]);
                    }
                });
                reads
            })
            .collect();
        let body = |at: &TokenStream, default: TokenStream| {
            let seed = seeded.then(|| {
                quote! {
                    let value: #ty = if seed == #at {
                        <#ty as ::modia_runtime::Scalar>::with_partials(value.re, &[1.0])
                    } else {
                        value
                    };
                }
            });
            quote! {
                let value: #ty = match given[#at] { Some(value) => <#ty>::from(value), None => #default };
                #seed
                params[#at] = value;
            }
        };
        self.rolled_list(&entries, &reads, ty, &body)
    }

    fn initial_state(&self) -> TokenStream {
        let zero = Expr::Const(0.0);
        let entries: Vec<rolled_lists::Entry> = (self.causal.states.iter().enumerate())
            .map(|(k, &v)| {
                let var = &self.model.vars[v];
                rolled_lists::Entry {
                    pos: k,
                    value: var.init.as_ref().or(var.start.as_ref()).unwrap_or(&zero),
                }
            })
            .collect();
        let reads = vec![Vec::new(); entries.len()];
        let store = |at: &TokenStream, value: TokenStream| quote!(x0[#at] = #value;);
        if let Some(lines) = self.rolled_list(&entries, &reads, &quote!(T), &store) {
            return quote! {
                fn initial_state<T: ::modia_runtime::Scalar>(&self, params: &[T], x0: &mut [T]) {
                    #(#lines)*
                }
            };
        }
        let emitter = self.emitter(quote!(T));
        let values: Vec<TokenStream> = self
            .causal
            .states
            .iter()
            .map(|&v| {
                let var = &self.model.vars[v];
                match var.init.as_ref().or(var.start.as_ref()) {
                    Some(e) => emitter.scalar(e),
                    None => quote!(<T>::from(0.0)),
                }
            })
            .collect();
        let used: Vec<&Expr> = self
            .causal
            .states
            .iter()
            .filter_map(|&v| {
                self.model.vars[v]
                    .init
                    .as_ref()
                    .or(self.model.vars[v].start.as_ref())
            })
            .collect();
        let loads = self.load_params(&used);
        let stores = values.iter().enumerate().map(|(k, value)| {
            let k = index(k);
            quote!(x0[#k] = #value;)
        });
        quote! {
            fn initial_state<T: ::modia_runtime::Scalar>(&self, params: &[T], x0: &mut [T]) {
                #(#loads)*
                #(#stores)*
            }
        }
    }

    /// The steps that the state derivatives depend on, in order.
    fn derivative_steps(&self) -> Vec<Step> {
        let needed = self.needed_steps();
        self.steps
            .iter()
            .zip(&needed)
            .filter(|(_, n)| **n)
            .map(|(s, _)| *s)
            .collect()
    }

    fn derivatives(&self) -> TokenStream {
        let steps = self.derivative_steps();
        let checks = self.dimension_checks(quote!(ders), "derivatives", self.causal.states.len());
        let body = if let Some(rolled) = self.rolled(&steps) {
            self.rolled_derivatives(&steps, &rolled)
        } else if steps.len() > split::SPLIT_ABOVE {
            let position: std::collections::HashMap<usize, usize> = (self.causal.states)
                .iter()
                .enumerate()
                .map(|(k, &v)| (v, k))
                .collect();
            let store = |value: split::Value| match value {
                split::Value::Der(v) => position.get(&v).copied(),
                split::Value::Var(_) => None,
            };
            let ders = format_ident!("ders");
            let n = self.causal.states.len();
            self.split("derivatives", &steps, &ders, n, &store)
        } else {
            let body = self.evaluate(&steps);
            let stores = self.causal.states.iter().enumerate().map(|(k, &v)| {
                let (local, k) = (&self.locals.ders[v], index(k));
                quote!(ders[#k] = #local;)
            });
            quote!(#body #(#stores)*)
        };
        quote! {
            fn derivatives<T: ::modia_runtime::Scalar, S: ::modia_runtime::Slots>(
                &self, time: T, states: &[T], params: &[T], slots: &S, ders: &mut [T],
            ) -> ::core::result::Result<(), ::modia_runtime::ModelError> {
                #checks
                #body
                Ok(())
            }
        }
    }

    fn observe(&self) -> TokenStream {
        let signals = self.signals();
        let checks = self.dimension_checks(quote!(out), "outputs", signals.len());
        let body = if let Some(rolled) = self.rolled(self.steps) {
            self.rolled_observe(&rolled)
        } else if self.steps.len() > split::SPLIT_ABOVE {
            let position = split::observe_positions(&signals);
            let store = |value: split::Value| position.get(&value).copied();
            let out = format_ident!("out");
            let body = self.split("observe", self.steps, &out, signals.len(), &store);
            let n_x = index(self.causal.states.len());
            let first_alias = signals
                .iter()
                .position(|s| matches!(s, Signal::Alias(_)))
                .unwrap_or(signals.len());
            let aliases = self.split_aliases(&position, first_alias);
            quote! {
                out[..#n_x].copy_from_slice(states);
                #body
                #aliases
            }
        } else {
            let body = self.evaluate(self.steps);
            let stores = signals.iter().enumerate().map(|(k, s)| {
                let local = match s {
                    Signal::Value(v) => &self.locals.vars[*v],
                    Signal::Alias(a) => &self.locals.aliases[*a],
                    Signal::Derivative(v) => &self.locals.ders[*v],
                };
                let k = index(k);
                quote!(out[#k] = #local;)
            });
            let aliases = self
                .model
                .aliases
                .iter()
                .zip(&self.locals.aliases)
                .map(|(a, local)| {
                    let value = names::alias_value(&a.value, &self.locals);
                    quote!(let #local = #value;)
                });
            quote!(#body #(#aliases)* #(#stores)*)
        };
        quote! {
            fn observe<T: ::modia_runtime::Scalar, S: ::modia_runtime::Slots>(
                &self, time: T, states: &[T], params: &[T], slots: &S, out: &mut [T],
            ) -> ::core::result::Result<(), ::modia_runtime::ModelError> {
                #checks
                #body
                Ok(())
            }
        }
    }

    /// Length checks that turn the argument slices into arrays, so that the
    /// straight-line code below indexes without bounds checks.
    fn dimension_checks(&self, output: TokenStream, what: &str, n_out: usize) -> TokenStream {
        let (n_x, n_p, n_out) = (
            index(self.causal.states.len()),
            index(self.model.params.len()),
            index(n_out),
        );
        quote! {
            let states: &[T; #n_x] = ::modia_runtime::__private::fixed(states, "states")?;
            let (params, weights): (&[T; #n_p], &[T]) = ::modia_runtime::__private::split_parameters(params, slots)?;
            let #output: &mut [T; #n_out] = ::modia_runtime::__private::fixed_mut(#output, #what)?;
        }
    }

    /// Loads of the states and of the parameters that the steps use, then
    /// the steps in order: one assignment per block, each slot as a unit.
    fn evaluate(&self, steps: &[Step]) -> TokenStream {
        let loads = self.loads(steps);
        let code = self.step_code(steps);
        quote!(#loads #(#code)*)
    }

    /// Loads of the states and of the parameters that the steps use.
    fn loads(&self, steps: &[Step]) -> TokenStream {
        let blocks: Vec<&Block> = steps
            .iter()
            .filter_map(|s| match s {
                Step::Block(b) => Some(&self.causal.blocks[*b]),
                Step::Slot(_) => None,
            })
            .collect();
        let mut used: Vec<&Expr> = blocks.iter().filter_map(|b| block_solution(b)).collect();
        let slot_steps: Vec<usize> = steps
            .iter()
            .filter_map(|s| {
                if let Step::Slot(k) = s {
                    Some(*k)
                } else {
                    None
                }
            })
            .collect();
        let slot_params: Vec<Expr> = slot_steps
            .iter()
            .flat_map(|&k| self.slot_parameter_reads(k))
            .collect();
        used.extend(&slot_params);
        let loads = self.load_params(&used);
        let states = self.causal.states.iter().enumerate().map(|(k, &v)| {
            let (local, k) = (&self.locals.vars[v], index(k));
            quote!(let #local = states[#k];)
        });
        quote!(#(#states)* #(#loads)*)
    }

    /// The statements of the steps in order: one assignment per block, each
    /// slot as a unit.
    fn step_code(&self, steps: &[Step]) -> Vec<TokenStream> {
        let blocks: Vec<&Block> = steps
            .iter()
            .filter_map(|s| match s {
                Step::Block(b) => Some(&self.causal.blocks[*b]),
                Step::Slot(_) => None,
            })
            .collect();
        let mut assignments = self.assignments(&blocks).into_iter();
        let code = steps.iter().map(|s| match s {
            Step::Block(_) => assignments.next().expect("one assignment per block"),
            Step::Slot(k) => self.slot_code(*k),
        });
        code.collect()
    }

    /// One assignment per block, each preceded by the shared
    /// sub-expressions that it is the first to need (shared within `blocks`).
    fn assignments(&self, blocks: &[&Block]) -> Vec<TokenStream> {
        let solutions: Vec<&Expr> = blocks.iter().filter_map(|b| block_solution(b)).collect();
        let steps = cse::eliminate(&solutions);
        let shared = self.shared_names(&solutions, &steps);
        let mut steps = steps.iter();
        let emitter = Emitter {
            locals: &self.locals,
            shared: &shared,
            ty: quote!(T),
        };
        blocks
            .iter()
            .map(|block| {
                let (equation, var) = match block {
                    Block::Explicit { equation, var, .. } => (equation, var),
                    Block::Torn(torn) => return self.torn_block(torn),
                };
                let step = steps.next().expect("one step per explicit block");
                let target = self.target(*var);
                let defs = step.defs.iter().map(|def| def_code(def, &emitter));
                let value = emitter.scalar(&step.expr);
                let comment = format!(" {}", self.model.equations[*equation].text);
                let doc = format_ident!("doc");
                // The equation's text heads the code that evaluates it.
                let statements: Vec<TokenStream> =
                    defs.chain([quote!(let #target = #value;)]).collect();
                let (first, rest) = (&statements[0], &statements[1..]);
                quote! {
                    #[#doc = #comment]
                    #first
                    #(#rest)*
                }
            })
            .collect()
    }

    /// Readable locals for the shared sub-expressions of `steps`: `sin_psi`
    /// for a built-in or user function of one variable, `sin_shared_1` and
    /// `cos_shared_1` for a pair on another argument, else `shared_1`, ...
    fn shared_names(&self, solutions: &[&Expr], steps: &[cse::Step]) -> Vec<Ident> {
        let mut fresh = self.locals.fresh();
        // A local would shadow a function called by a one-segment path.
        for e in solutions {
            e.visit(&mut |e| {
                if let Expr::User(path, _) = e
                    && let Some(f) = path.get_ident()
                {
                    fresh.reserve(&f.to_string());
                }
            });
        }
        let mut names: Vec<Ident> = Vec::new();
        let mut unnamed = 0;
        let mut anonymous = || {
            unnamed += 1;
            format!("shared_{unnamed}")
        };
        for def in steps.iter().flat_map(|s| &s.defs) {
            match def {
                Def::Value { local, value } => {
                    debug_assert_eq!(*local, names.len());
                    let base = self.call_name(value).unwrap_or_else(&mut anonymous);
                    names.push(fresh.name(&base));
                }
                Def::SinCos { sin, arg, .. } => {
                    debug_assert_eq!(*sin, names.len());
                    let arg = match arg {
                        Expr::Shared(k) => Some(bare(&names[*k])),
                        e => self.leaf_name(e),
                    }
                    .unwrap_or_else(&mut anonymous);
                    let sin = fresh.name(&format!("sin_{arg}"));
                    let cos = fresh.name(&format!("cos_{arg}"));
                    names.extend([sin, cos]);
                }
            }
        }
        names
    }

    /// `f_x` for a call `f(x)` on a variable, parameter, derivative or time.
    fn call_name(&self, e: &Expr) -> Option<String> {
        let (f, arg) = match e {
            Expr::Call(f, args) if args.len() == 1 => (f.name().to_owned(), &args[0]),
            Expr::User(path, args) if args.len() == 1 => {
                (bare(&path.segments.last()?.ident), &args[0])
            }
            _ => return None,
        };
        Some(format!("{f}_{}", self.leaf_name(arg)?))
    }

    /// The local of a variable, parameter or derivative, or `time`.
    fn leaf_name(&self, e: &Expr) -> Option<String> {
        match e {
            Expr::Var(v) => Some(bare(&self.locals.vars[*v])),
            Expr::Der(v) => Some(bare(&self.locals.ders[*v])),
            Expr::Param(i) => Some(bare(&self.locals.params[*i])),
            Expr::Time => Some("time".to_owned()),
            _ => None,
        }
    }

    fn load_params(&self, exprs: &[&Expr]) -> Vec<TokenStream> {
        let mut used = vec![false; self.model.params.len()];
        for e in exprs {
            e.visit(&mut |s| {
                if let Expr::Param(i) = s {
                    used[*i] = true;
                }
            });
        }
        (0..used.len())
            .filter(|&i| used[i])
            .map(|i| {
                let (local, i) = (&self.locals.params[i], index(i));
                quote!(let #local = params[#i];)
            })
            .collect()
    }

    /// Which steps the state derivatives depend on.
    fn needed_steps(&self) -> Vec<bool> {
        let reads = crate::slots::equation_reads(self.model, self.causal);
        let mut producer = vec![None; self.model.vars.len()];
        let mut step_reads: Vec<Vec<crate::slots::Input>> = Vec::new();
        for (n, step) in self.steps.iter().enumerate() {
            let (equations, extra) = match step {
                Step::Block(b) => (
                    crate::slots::block_equations(&self.causal.blocks[*b]),
                    Vec::new(),
                ),
                Step::Slot(k) => (
                    self.slots[*k].equations.clone(),
                    self.slots[*k].inputs.clone(),
                ),
            };
            for &e in &equations {
                producer[self.causal.matched[e]] = Some(n);
            }
            step_reads.push(
                equations
                    .iter()
                    .flat_map(|&e| reads[e].iter().copied())
                    .chain(extra)
                    .collect(),
            );
        }
        let mut needed = vec![false; self.steps.len()];
        let mut work: Vec<usize> = self
            .causal
            .states
            .iter()
            .filter_map(|&v| producer[v])
            .collect();
        while let Some(n) = work.pop() {
            if std::mem::replace(&mut needed[n], true) {
                continue;
            }
            for input in &step_reads[n] {
                // A state's value is an input; derivatives and algebraic
                // variables are results of other steps.
                let v = match *input {
                    crate::slots::Input::Der(v) => v,
                    crate::slots::Input::Var(v) if !self.causal.is_state[v] => v,
                    _ => continue,
                };
                work.extend(producer[v]);
            }
        }
        needed
    }
}

/// The definition of shared locals `def`.
fn def_code(def: &Def, emitter: &Emitter<'_>) -> TokenStream {
    let shared = emitter.shared;
    match def {
        Def::Value { local, value } => {
            let (name, value) = (&shared[*local], emitter.scalar(value));
            quote!(let #name = #value;)
        }
        Def::SinCos { sin, cos, arg } => {
            let (s, c, arg) = (&shared[*sin], &shared[*cos], emitter.scalar(arg));
            quote!(let (#s, #c) = ::modia_runtime::__private::sin_cos(#arg);)
        }
    }
}

/// The expression an explicit block assigns (torn blocks read their
/// parameters themselves).
fn block_solution(block: &Block) -> Option<&Expr> {
    match block {
        Block::Explicit { solution, .. } => Some(solution),
        Block::Torn(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    /// The position of `line` among the trimmed lines of the generated
    /// `src` (a panic showing `src` if it is not there).
    pub(super) fn line_of(src: &str, line: &str) -> usize {
        src.lines()
            .position(|l| l.trim() == line)
            .unwrap_or_else(|| panic!("no `{line}` in\n{src}"))
    }

    /// The formatted `derivatives` of the first model in `src`.
    fn derivatives_source(src: &str) -> String {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        let causal = crate::structure::causalize(&flat, &[]).unwrap();
        let steps: Vec<Step> = (0..causal.blocks.len()).map(Step::Block).collect();
        let item = Generator::new(&flat, &causal, &[], &steps).derivatives();
        pretty::pretty(&quote!(impl M for N { #item }))
    }

    #[test]
    fn shared_sub_expressions_are_computed_once_under_readable_names() {
        let src = derivatives_source(
            "model M {
                param l = 2;
                var x(init = 0), y(init = 1), sin_x, z;
                equations {
                    sin_x = sin(x) * g(y) + exp(x * l);
                    z = cos(x) / g(y) - exp(x * l) + sin_x;
                    der(x) = z;
                    der(y) = -g(y) * if time < 1 { exp(x * l) } else { 0 };
                }
            }",
        );
        let find = |line: &str| line_of(&src, line);
        // The model's own `sin_x` keeps its name; the shared sine gets another.
        let pair = find("let (sin_x_, cos_x) = ::modia_runtime::__private::sin_cos(x);");
        let g = find("let g_y = ::modia_runtime::__private::user_fn::<T, _, _>(g, (y,));");
        let e = find("let shared_1 = ::modia_runtime::__private::exp(x * l);");
        let first = find("let sin_x = (sin_x_ * g_y) + shared_1;");
        assert!(pair < first && g < first && e < first, "{src}");
        find("let z = ((cos_x / g_y) - shared_1) + sin_x;");
        // Nothing is hoisted out of a branch.
        let der_y = find(
            "let der_y = (-g_y) * (if ::modia_runtime::__private::value(time) < 1.0 { ::modia_runtime::__private::exp(x * l) } else { <T>::from(0.0) });",
        );
        assert!(first < der_y, "{src}");
        assert_eq!(src.matches("__private::sin_cos").count(), 1, "{src}");
        // The equation's text heads the code that evaluates it.
        let doc = find("/// sin_x = sin(x) * g(y) + exp(x * l)");
        assert!(doc < pair, "{src}");
    }

    #[test]
    fn shared_locals_do_not_shadow_functions_the_code_calls() {
        let src = derivatives_source(
            "model M {
                var x(init = 0), y;
                equations {
                    y = sin_x(sin(x)) + sin(x);
                    der(x) = y * sin(x);
                }
            }",
        );
        assert!(
            src.contains("let sin_x_ = ::modia_runtime::__private::sin(x);"),
            "{src}"
        );
        assert!(
            src.contains("user_fn::<T, _, _>(sin_x, (sin_x_,))"),
            "{src}"
        );
    }
}
