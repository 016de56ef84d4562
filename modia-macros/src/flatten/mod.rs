//! From the model AST to one flat system of equations over indexed
//! variables and parameters: the library of definitions a block can use,
//! inheritance, the instance tree with its modifications, connections,
//! name resolution, and alias elimination.

mod alias;
mod connect;
mod events;
mod export;
mod extends;
mod flat;
mod instance;
mod library;
mod params;
mod print;
mod resolve;

pub use alias::eliminate_aliases;
pub use events::lower_events;
pub use export::{callback_call, component_type, exports};
pub use flat::{ConnectionSet, EventTerm, FlatEquation, FlatModel};
pub use library::Library;
pub use params::parameter_order;
pub use print::format_number;
#[cfg(test)]
pub use resolve::flatten;
pub use resolve::flatten_entry;

/// Whether entry `k` becomes a simulatable `Model`: a model, not partial,
/// without ports of its own (a model with ports is a component).
pub fn is_simulated(lib: &Library, k: usize) -> bool {
    let merged = extends::merge(lib, k, &mut crate::diag::Errors::default());
    merged.kind == crate::syntax::DefKind::Model
        && merged.components.iter().all(|c| {
            c.model(lib)
                .is_none_or(|t| lib.entries[t].def.kind != crate::syntax::DefKind::Connector)
        })
}

/// Prints `e` with the names of `model`, as the tests of later passes read it.
#[cfg(test)]
pub fn print_for_tests(model: &FlatModel, e: &crate::symbolic::Expr) -> String {
    let vars: Vec<String> = model.vars.iter().map(|v| v.name.clone()).collect();
    let params: Vec<String> = model.params.iter().map(|p| p.name.clone()).collect();
    print::print_expr(e, &vars, &params)
}
