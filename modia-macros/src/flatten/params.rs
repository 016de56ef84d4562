//! The evaluation order of parameter defaults.

use super::flat::FlatModel;
use crate::symbolic::Expr;

/// Parameter indices in an order where every default comes after the
/// parameters it uses; a cycle of defaults is an error at each member.
pub fn parameter_order(model: &FlatModel) -> syn::Result<Vec<usize>> {
    let n = model.params.len();
    let deps: Vec<Vec<usize>> = model
        .params
        .iter()
        .map(|p| {
            let mut d = Vec::new();
            p.default.visit(&mut |e| {
                if let Expr::Param(j) = e {
                    d.push(*j);
                }
            });
            d
        })
        .collect();
    // Depth-first topological sort; `state`: 0 new, 1 in progress, 2 done.
    let mut state = vec![0u8; n];
    let mut order = Vec::with_capacity(n);
    for root in 0..n {
        let mut stack = vec![(root, 0usize)];
        while let Some(&(p, k)) = stack.last() {
            if k == 0 {
                if state[p] == 2 {
                    stack.pop();
                    continue;
                }
                state[p] = 1;
            }
            if let Some(&q) = deps[p].get(k) {
                stack.last_mut().expect("non-empty").1 += 1;
                match state[q] {
                    0 => stack.push((q, 0)),
                    1 => {
                        let start = stack
                            .iter()
                            .position(|&(s, _)| s == q)
                            .expect("q is in progress");
                        let cycle: Vec<&str> = stack[start..]
                            .iter()
                            .map(|&(s, _)| model.params[s].name.as_str())
                            .collect();
                        let mut err = syn::Error::new(
                            model.params[q].span,
                            format!(
                                "the defaults of the parameters {} depend on each other in a cycle",
                                cycle.join(" → ")
                            ),
                        );
                        for &(s, _) in &stack[start + 1..] {
                            err.combine(syn::Error::new(
                                model.params[s].span,
                                "part of the cycle of parameter defaults",
                            ));
                        }
                        return Err(err);
                    }
                    _ => {}
                }
            } else {
                state[p] = 2;
                order.push(p);
                stack.pop();
            }
        }
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::ModelBlock;

    fn order(src: &str) -> syn::Result<Vec<usize>> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        parameter_order(&crate::flatten::flatten(&block.models[0]).unwrap())
    }

    #[test]
    fn defaults_come_after_what_they_use() {
        assert_eq!(
            order("model M { param c = a + b, a = 2 * b, b = 1; }").unwrap(),
            vec![2, 1, 0]
        );
    }

    #[test]
    fn a_cycle_is_named() {
        let err = order("model M { param a = b, b = c + 1, c = a; }").unwrap_err();
        assert!(err.to_string().contains("a → b → c"), "{err}");
    }
}
