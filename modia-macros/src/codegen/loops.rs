//! Code for torn algebraic loops: a local type implementing
//! `modia_runtime::nonlinear::TornBlock`, whose residual function (generic
//! over the scalar) computes the inner unknowns from the tearing variables
//! in sequence and returns the residuals, and a call of the runtime's
//! linear or Newton solver on it.

use super::expr::Emitter;
use super::index;
use super::names::Locals;
use crate::flatten::FlatModel;
use crate::structure::{Causal, Torn};
use crate::symbolic::{BinOp, Expr};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

/// The statements that solve `block` and bind its unknowns to their locals.
pub fn torn_block(
    model: &FlatModel,
    causal: &Causal,
    locals: &Locals,
    block: &Torn,
) -> TokenStream {
    let target = |v: usize| -> &Ident {
        if causal.is_state[v] {
            &locals.ders[v]
        } else {
            &locals.vars[v]
        }
    };
    let unknowns: Vec<Expr> = block.vars.iter().map(|&v| causal.unknown(v)).collect();
    let residuals: Vec<Expr> = block
        .residuals
        .iter()
        .map(|&e| {
            let eq = &model.equations[e];
            Expr::bin(BinOp::Sub, eq.lhs.clone(), eq.rhs.clone())
        })
        .collect();
    let starts: Vec<Option<&Expr>> = block
        .tearing
        .iter()
        .map(|&v| model.vars[v].start.as_ref())
        .collect();

    // The inputs: every variable, derivative and parameter the loop reads
    // that it does not compute itself.
    let mut known: Vec<Expr> = Vec::new();
    let exprs = block
        .inner
        .iter()
        .map(|(_, _, s)| s)
        .chain(&residuals)
        .chain(starts.iter().flatten().copied());
    for e in exprs {
        e.visit(&mut |s| {
            if matches!(s, Expr::Var(_) | Expr::Der(_) | Expr::Param(_))
                && !unknowns.contains(s)
                && !known.contains(s)
            {
                known.push(s.clone());
            }
        });
    }
    let leaf = |e: &Expr| -> &Ident {
        match e {
            Expr::Var(v) => &locals.vars[*v],
            Expr::Der(v) => &locals.ders[*v],
            Expr::Param(i) => &locals.params[*i],
            _ => unreachable!("only leaves are inputs"),
        }
    };
    let loads: Vec<TokenStream> = known
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let (local, k) = (leaf(e), index(k));
            quote!(let #local = known[#k];)
        })
        .collect();
    let inputs = known.iter().map(|e| match e {
        Expr::Param(i) => {
            let i = index(*i);
            quote!(params[#i])
        }
        e => {
            let local = leaf(e);
            quote!(#local)
        }
    });

    let generic = Emitter {
        locals,
        shared: &[],
        ty: quote!(U),
    };
    let tear_loads = block.tearing.iter().enumerate().map(|(k, &v)| {
        let (local, k) = (target(v), index(k));
        quote!(let #local = tear[#k];)
    });
    let inner = block.inner.iter().enumerate().map(|(k, (e, v, solution))| {
        let (local, k) = (target(*v), index(k));
        let value = generic.scalar(solution);
        let doc = format!(" {}", model.equations[*e].text);
        quote! {
            #[doc = #doc]
            let #local = #value;
            inner[#k] = #local;
        }
    });
    let residual_values = residuals.iter().zip(&block.residuals).map(|(r, &e)| {
        let value = generic.scalar(r);
        let doc = format!(" residual of {}", model.equations[e].text);
        quote!(#[doc = #doc] { #value })
    });
    let plain = Emitter {
        locals,
        shared: &[],
        ty: quote!(f64),
    };
    let start_values = starts.iter().map(|s| match s {
        Some(e) => plain.scalar(e),
        None => quote!(0.0),
    });
    let start_loads = known.iter().enumerate().filter_map(|(k, e)| {
        let used = starts.iter().flatten().any(|s| s.any(&|x| x == e));
        let (local, k) = (leaf(e), index(k));
        used.then(|| quote!(let #local = known[#k];))
    });
    let tearing_names = block.tearing.iter().map(|&v| {
        let name = &model.vars[v].name;
        if causal.is_state[v] {
            format!("der({name})")
        } else {
            name.clone()
        }
    });

    let (n, m, i) = (
        index(block.tearing.len()),
        index(known.len()),
        index(block.inner.len()),
    );
    let ty = format_ident!("Loop{}", block.index);
    let number = index(block.index);
    let solver = if block.linear {
        quote!(solve_linear)
    } else {
        quote!(solve_nonlinear)
    };
    let outputs = block
        .tearing
        .iter()
        .map(|&v| target(v))
        .chain(block.inner.iter().map(|(_, v, _)| target(*v)));
    let values = (0..block.tearing.len())
        .map(|k| {
            let k = index(k);
            quote!(tear[#k])
        })
        .chain((0..block.inner.len()).map(|k| {
            let k = index(k);
            quote!(inner[#k])
        }));
    let texts: Vec<&str> = block
        .equations
        .iter()
        .map(|&e| model.equations[e].text.as_str())
        .collect();
    let heading = format!(
        " {} loop (block {}): {}",
        if block.linear { "linear" } else { "nonlinear" },
        block.index,
        texts.join("; ")
    );
    quote! {
        #[doc = #heading]
        let (#(#outputs,)*) = {
            struct #ty;
            impl ::modia_runtime::nonlinear::TornBlock<#n, #m, #i> for #ty {
                const BLOCK: usize = #number;
                const TEARING: [&'static str; #n] = [#(#tearing_names),*];
                fn residuals<U: ::modia_runtime::Scalar>(
                    &self, time: U, known: &[U; #m], tear: &[U; #n], inner: &mut [U; #i],
                ) -> [U; #n] {
                    #(#loads)*
                    #(#tear_loads)*
                    #(#inner)*
                    [#(#residual_values),*]
                }
                fn start(&self, known: &[f64; #m]) -> [f64; #n] {
                    #(#start_loads)*
                    [#(#start_values),*]
                }
            }
            let (tear, inner) = ::modia_runtime::nonlinear::#solver(&#ty, time, &[#(#inputs),*])?;
            (#(#values,)*)
        };
    }
}
