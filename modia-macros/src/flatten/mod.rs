//! From the model AST to one flat system of equations over indexed
//! variables and parameters.

mod flat;
mod params;
mod print;
mod resolve;

pub use flat::FlatModel;
pub use params::parameter_order;
pub use resolve::flatten;

/// Prints `e` with the names of `model`, as the tests of later passes read it.
#[cfg(test)]
pub fn print_for_tests(model: &FlatModel, e: &crate::symbolic::Expr) -> String {
    let vars: Vec<String> = model.vars.iter().map(|v| v.name.clone()).collect();
    let params: Vec<String> = model.params.iter().map(|p| p.name.clone()).collect();
    print::print_expr(e, &vars, &params)
}
