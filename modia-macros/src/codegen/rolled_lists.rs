//! Large models: the parameter defaults and the start values, one entry
//! per element, as loops where they are regular ([`crate::reroll`]), as
//! `derivatives` is (`rolled.rs`).
//!
//! Each entry writes one position from an expression of parameters; the
//! loop reads those parameters from the parameter array by position, so
//! an entry no longer needs a local of its own.

use super::expr::Emitter;
use super::rolled::affine;
use super::{Generator, index};
use crate::reroll::order::{Unit, plan};
use crate::reroll::runs::runs;
use crate::reroll::{Place, Row, Space};
use crate::symbolic::Expr;
use proc_macro2::{Ident, TokenStream};
use quote::quote;

/// Entries of one shape needed for a loop.
const MIN_RUN: usize = 8;

/// One entry of a list: it writes position `pos` from `value`, an
/// expression of parameters.
pub(super) struct Entry<'e> {
    pub pos: usize,
    pub value: &'e Expr,
}

impl Generator<'_> {
    /// The statements of `entries` in order, as loops where they are
    /// regular, or `None` for a short list, one without runs, or a value
    /// that reads anything but parameters. `reads[s]` lists the entries
    /// whose results entry `s` reads; `body(at, value)` is the statement
    /// that stores `value` (in `ty`) at the position `at`.
    pub(super) fn rolled_list(
        &self,
        entries: &[Entry<'_>],
        reads: &[Vec<usize>],
        ty: &TokenStream,
        body: &dyn Fn(&TokenStream, TokenStream) -> TokenStream,
    ) -> Option<Vec<TokenStream>> {
        if entries.len() <= super::split::SPLIT_ABOVE {
            return None;
        }
        let mut shapes = Vec::with_capacity(entries.len());
        for entry in entries {
            let foreign = entry
                .value
                .any(&|e| matches!(e, Expr::Var(_) | Expr::Der(_) | Expr::Time));
            let mut leaves = Vec::new();
            let template = super::rolled::abstract_leaves(entry.value, &mut leaves);
            if foreign {
                return None;
            }
            let places = std::iter::once(Place {
                space: Space::Out,
                pos: entry.pos,
            })
            .chain(leaves.iter().map(|l| match l {
                Expr::Param(i) => Place {
                    space: Space::Params,
                    pos: *i,
                },
                _ => unreachable!("the leaves are parameters"),
            }))
            .collect();
            shapes.push((
                template.clone(),
                Row {
                    key: format!("{template:?}"),
                    places,
                },
            ));
        }
        let rows: Vec<Row> = shapes.iter().map(|(_, r)| r.clone()).collect();
        let found = runs(&rows, MIN_RUN);
        if found.is_empty() {
            return None;
        }
        let planned = plan(entries.len(), reads, found);
        let mut fresh = self.locals.fresh();
        let counter = fresh.name("c");
        let code = planned.units.iter().map(|unit| {
            let (first, len, at): (usize, usize, Box<dyn Fn(usize) -> TokenStream>) = match *unit {
                Unit::Single(s) => {
                    let places = shapes[s].1.places.clone();
                    (
                        s,
                        1,
                        Box::new(move |j: usize| {
                            let i = index(places[j].pos);
                            quote!(#i)
                        }),
                    )
                }
                Unit::Loop(k) => {
                    let run = planned.runs[k].clone();
                    let counter = counter.clone();
                    (
                        run.rows[0],
                        run.rows.len(),
                        Box::new(move |j: usize| affine(run.start[j], run.stride[j], &counter)),
                    )
                }
            };
            let (template, row) = &shapes[first];
            let fresh = &mut fresh.clone();
            let leaves: Vec<Ident> = (1..row.places.len())
                .map(|j| fresh.name(&format!("leaf_{}", j - 1)))
                .collect();
            let loads = leaves.iter().enumerate().map(|(j, leaf)| {
                let i = at(j + 1);
                quote!(let #leaf = params[#i];)
            });
            let emitter = Emitter {
                locals: &self.locals,
                shared: &leaves,
                ty: ty.clone(),
            };
            let statement = body(&at(0), emitter.scalar(template));
            if len == 1 {
                quote!({ #(#loads)* #statement })
            } else {
                let len = index(len);
                quote! {
                    for #counter in 0..#len {
                        #(#loads)*
                        #statement
                    }
                }
            }
        });
        Some(code.collect())
    }
}
