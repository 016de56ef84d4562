//! `derivatives_vjp` of a rolled model: the forward sweep is the rolled
//! code of `derivatives` in `f64`, keeping every computed value in one
//! array; the reverse sweep visits the units last to first with the
//! adjoints of the computed values in a second array of the same layout.
//!
//! A loop's reverse is a loop counted the other way, whose body is
//! [`crate::symbolic::reverse`] of the loop's template: it reads its leaves
//! again, takes its value's adjoint from the array and adds to the
//! adjoints of its leaves (states, parameters or computed values). A run
//! of straight-line steps between loops is reversed by the sweep of
//! `vjp.rs`, seeded from the array and adding what it returns for its
//! inputs back to it.

use super::expr::Emitter;
use super::rolled::{Positions, Rolled, Target, affine};
use super::split::Value;
use super::{Generator, index};
use crate::reroll::Space;
use crate::reroll::order::Unit;
use crate::slots::Step;
use crate::symbolic::Expr;
use crate::symbolic::reverse::{Forward, Local, Statement, reverse};
use proc_macro2::{Ident, TokenStream};
use quote::quote;
use std::collections::HashSet;

/// The number of the first reverse local of a loop body, above its leaves.
const FIRST: usize = 1 << 40;

impl Generator<'_> {
    /// The body of a rolled model's `derivatives_vjp`, or `None` where a
    /// loop calls a user function or a straight-line run has no generated
    /// reverse (the forward-mode default stays).
    pub(super) fn rolled_vjp(&self, steps: &[Step], rolled: &Rolled) -> Option<TokenStream> {
        let mut fresh = self.locals.fresh();
        let (values, bar) = (fresh.name("values"), fresh.name("bar"));
        // The reverse loops count with the forward loops' counter name.
        let counter = fresh.clone().name("c");
        let forward = self.rolled_units(steps, rolled, Target::Vjp, &values, &mut fresh);
        let positions = &rolled.positions;
        // The layout holds the algebraic variables, then the derivatives.
        let n = self.causal.is_state.len();
        let n_alg = index(positions.algebraic());
        let mut reverse_code = Vec::new();
        let mut batch: Vec<usize> = Vec::new();
        for unit in rolled.plan.units.iter().rev() {
            match *unit {
                Unit::Single(s) => batch.push(s),
                Unit::Loop(k) => {
                    if !batch.is_empty() {
                        reverse_code.push(self.batch_reverse(steps, &batch, &bar, positions)?);
                        batch.clear();
                    }
                    reverse_code
                        .push(self.loop_reverse(rolled, k, &bar, &values, &counter, &fresh)?);
                }
            }
        }
        if !batch.is_empty() {
            reverse_code.push(self.batch_reverse(steps, &batch, &bar, positions)?);
        }
        let zeros = super::rolled::values_array(n);
        let forward = forward.code;
        Some(quote! {
            let mut #values = #zeros;
            #forward
            let mut #bar = #zeros;
            #bar[#n_alg..].copy_from_slice(ders_bar);
            #(#reverse_code)*
        })
    }

    /// The reverse of straight-line steps `batch` (in reverse order of the
    /// plan): their forward code again, their values' adjoints from `bar`,
    /// the sweep, and the adjoints of what they read from elsewhere added
    /// to `bar`.
    fn batch_reverse(
        &self,
        steps: &[Step],
        batch: &[usize],
        bar: &Ident,
        positions: &Positions,
    ) -> Option<TokenStream> {
        let mut batch: Vec<usize> = batch.to_vec();
        batch.reverse();
        let batch_steps: Vec<Step> = batch.iter().map(|&s| steps[s]).collect();
        let ios: Vec<_> = batch_steps.iter().map(|s| self.step_io(s)).collect();
        let defines: Vec<Value> = ios.iter().flat_map(|io| io.defines.clone()).collect();
        let defined: HashSet<Value> = defines.iter().copied().collect();
        let seeds: Vec<Expr> = defines.iter().map(|v| v.expr()).collect();
        let sweep = self.sweep(&batch_steps, &seeds)?;
        let seeds_code = defines.iter().zip(&sweep.seeds).map(|(&d, name)| {
            let at = index(positions.of(d));
            quote!(let mut #name = #bar[#at];)
        });
        let mut inputs: Vec<Value> = Vec::new();
        for io in &ios {
            for &r in &io.reads {
                if !defined.contains(&r) && !inputs.contains(&r) {
                    inputs.push(r);
                }
            }
        }
        let back = inputs.iter().filter_map(|&r| {
            let a = sweep.adjoint(&r.expr())?;
            let at = index(positions.of(r));
            Some(quote!(#bar[#at] += #a;))
        });
        let (forward, reverse) = (&sweep.forward, &sweep.reverse);
        Some(quote! {
            {
                #(#forward)*
                #(#seeds_code)*
                #(#reverse)*
                #(#back)*
            }
        })
    }

    /// The reverse of loop `k`: counted backwards, each pass reads its
    /// leaves again and pulls its value's adjoint back to them.
    fn loop_reverse(
        &self,
        rolled: &Rolled,
        k: usize,
        bar: &Ident,
        values: &Ident,
        counter: &Ident,
        fresh: &super::names::Fresh,
    ) -> Option<TokenStream> {
        let run = &rolled.plan.runs[k];
        let (template, row) = &rolled.shapes[&run.rows[0]];
        if template.any(&|e| matches!(e, Expr::User(..))) {
            return None;
        }
        let fresh = &mut fresh.clone();
        let is_der = row.places.get(1).is_some_and(|p| p.space == Space::Out);
        let first_leaf = if is_der { 2 } else { 1 };
        let n_leaves = row.places.len() - first_leaf;
        // The template with its leaves as variables `0..n`, for the pass.
        let as_vars = template.rewrite(&mut |e| match e {
            Expr::Shared(j) => Some(Expr::Var(*j)),
            _ => None,
        });
        let target = Expr::Var(n_leaves);
        let rev = reverse(
            &[Forward::Assign {
                target: target.clone(),
                value: &as_vars,
            }],
            std::slice::from_ref(&target),
            FIRST,
        );
        // Shared locals: the leaves, then the reverse locals.
        let mut shared: Vec<Ident> = (0..n_leaves)
            .map(|j| fresh.name(&format!("leaf_{j}")))
            .collect();
        let mut nodes = 0;
        for local in &rev.locals {
            let base = match local {
                Local::Adjoint(Expr::Var(j)) if *j == n_leaves => "value_bar".to_owned(),
                Local::Adjoint(_) => "leaf_bar".to_owned(),
                _ => {
                    nodes += 1;
                    format!("bar_{nodes}")
                }
            };
            shared.push(fresh.name(&base));
        }
        let back = |e: &Expr| {
            e.rewrite(&mut |e| match e {
                Expr::Var(j) => Some(Expr::Shared(*j)),
                Expr::Shared(k) if *k >= FIRST => Some(Expr::Shared(k - FIRST + n_leaves)),
                _ => None,
            })
        };
        let emitter = Emitter {
            locals: &self.locals,
            shared: &shared,
            ty: quote!(T),
        };
        let at = |j: usize| affine(run.start[j], run.stride[j], counter);
        let place_of = |j: usize| {
            let i = at(j);
            match row.places[j].space {
                Space::States => (quote!(states), i),
                Space::Params => (quote!(params), i),
                Space::Values | Space::Out => (quote!(#values), i),
            }
        };
        let loads = (0..n_leaves).map(|j| {
            let (array, i) = place_of(first_leaf + j);
            let leaf = &shared[j];
            quote!(let #leaf = #array[#i];)
        });
        let seed = &shared[n_leaves];
        let target_at = at(0);
        let mut statements = Vec::new();
        for s in &rev.statements {
            match s {
                Statement::Let { local, value } => {
                    let (name, value) = (&shared[n_leaves + local], emitter.scalar(&back(value)));
                    statements.push(quote!(let #name = #value;));
                }
                Statement::Accumulate { leaf, value, .. } => {
                    let Expr::Var(j) = leaf else {
                        unreachable!("the leaves are variables here")
                    };
                    let value = emitter.scalar(&back(value));
                    let i = at(first_leaf + j);
                    let array = match row.places[first_leaf + j].space {
                        Space::States => quote!(states_bar),
                        Space::Params => quote!(params_bar),
                        Space::Values | Space::Out => quote!(#bar),
                    };
                    statements.push(quote!(#array[#i] += #value;));
                }
                Statement::Gradient { .. } | Statement::Unit { .. } => return None,
            }
        }
        let len = index(run.rows.len());
        Some(quote! {
            for #counter in (0..#len).rev() {
                #(#loads)*
                let #seed = #bar[#target_at];
                #(#statements)*
            }
        })
    }
}
