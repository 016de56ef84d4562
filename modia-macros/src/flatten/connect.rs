//! `connect` with Modelica's connection-set semantics: connections that
//! share a connector form one set; in a set the potentials are equal and
//! the flows sum to zero, a port of the connecting model itself (an
//! *outside* connector) counted with a minus sign; the flows of a
//! component's port that is connected nowhere are zero.

use super::flat::ConnectionSet;
use super::instance::{ConnectorInst, Instances};
use crate::diag::Errors;
use crate::symbolic::{BinOp, Expr};
use crate::syntax::VarKind;
use proc_macro2::TokenStream;
use std::collections::HashMap;
use syn::Ident;

/// One equation that the connections imply.
pub struct ConnectionEquation {
    /// Left-hand side.
    pub lhs: Expr,
    /// Right-hand side.
    pub rhs: Expr,
    /// The connect statement (or the component declaration, for an
    /// unconnected port) it comes from.
    pub tokens: TokenStream,
}

/// A connector seen from the model that connects it.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
struct Element {
    connector: usize,
    /// A port of a component (`R.p`) rather than of the model itself (`p`).
    inside: bool,
}

/// The equations of every connection set of `inst`, and the zero flows of
/// unconnected component ports; and the sets.
pub fn connection_equations(
    inst: &Instances,
    errors: &mut Errors,
) -> (Vec<ConnectionEquation>, Vec<ConnectionSet>) {
    let by_name: HashMap<&str, usize> = inst
        .connectors
        .iter()
        .enumerate()
        .map(|(k, c)| (c.name.as_str(), k))
        .collect();
    let mut sets = Sets::default();
    for (site, connect, tokens) in &inst.connects {
        let mut first: Option<(Element, &[Ident])> = None;
        let mut seen: Vec<Element> = Vec::new();
        for end in &connect.ends {
            let Some(element) = locate(inst, &by_name, &site.prefix, &site.model, end, errors)
            else {
                continue;
            };
            if seen.contains(&element) {
                errors.spanned(
                    *tokens,
                    format!(
                        "`{}` is connected to itself; `connect` joins different connectors",
                        dotted(end)
                    ),
                );
                continue;
            }
            seen.push(element);
            match first {
                None => {
                    sets.add(element, tokens);
                    first = Some((element, end));
                }
                Some((a, a_end)) => {
                    if compatible(
                        &inst.connectors[a.connector],
                        &inst.connectors[element.connector],
                    ) {
                        sets.union(a, element, tokens);
                    } else {
                        errors.spanned(
                            *tokens,
                            format!(
                                "cannot connect `{}` ({}) with `{}` ({})",
                                dotted(a_end),
                                describe(&inst.connectors[a.connector]),
                                dotted(end),
                                describe(&inst.connectors[element.connector]),
                            ),
                        );
                    }
                }
            }
        }
    }
    let mut equations = Vec::new();
    let mut described = Vec::new();
    for set in sets.groups() {
        described.push(ConnectionSet {
            connectors: set
                .iter()
                .map(|(e, _)| inst.connectors[e.connector].name.clone())
                .collect(),
            variables: set
                .iter()
                .flat_map(|(e, _)| inst.connectors[e.connector].vars.iter().map(|v| v.2))
                .collect(),
            tokens: set[0].1.clone(),
        });
        let (head, _) = set[0];
        let head_conn = &inst.connectors[head.connector];
        for (k, (_, kind, _)) in head_conn.vars.iter().enumerate() {
            let var = |e: Element| Expr::Var(inst.connectors[e.connector].vars[k].2);
            match kind {
                VarKind::Flow => {
                    let terms: Vec<Expr> = set
                        .iter()
                        .map(|&(e, _)| if e.inside { var(e) } else { var(e).neg() })
                        .collect();
                    let sum = flow_sum(terms);
                    equations.push(ConnectionEquation {
                        lhs: sum,
                        rhs: Expr::Const(0.0),
                        tokens: set[0].1.clone(),
                    });
                }
                _ => {
                    for &(e, tokens) in &set[1..] {
                        equations.push(ConnectionEquation {
                            lhs: var(head),
                            rhs: var(e),
                            tokens: tokens.clone(),
                        });
                    }
                }
            }
        }
    }
    for (k, c) in inst.connectors.iter().enumerate() {
        let element = Element {
            connector: k,
            inside: true,
        };
        if c.owner.is_empty() || sets.contains(element) {
            continue;
        }
        for &(_, kind, v) in &c.vars {
            if kind == VarKind::Flow {
                equations.push(ConnectionEquation {
                    lhs: Expr::Var(v),
                    rhs: Expr::Const(0.0),
                    tokens: c.tokens.clone(),
                });
            }
        }
    }
    (equations, described)
}

/// Longest run of terms summed left to right in one flow balance; longer
/// sums are split in halves.
const CHAIN: usize = 16;

/// `t1 + t2 - t3 ...`, left to right for a few terms as written; a longer
/// sum (the ground node of a ladder of a thousand sections) is a balanced
/// tree of such runs, so that its depth, and the recursion of every later
/// pass over it, grows with the logarithm of the number of terms.
fn flow_sum(mut terms: Vec<Expr>) -> Expr {
    let combine = |acc: Expr, term: Expr| match term {
        Expr::Neg(t) => Expr::bin(BinOp::Sub, acc, *t),
        t => Expr::bin(BinOp::Add, acc, t),
    };
    if terms.len() <= CHAIN {
        return terms
            .into_iter()
            .reduce(combine)
            .expect("a set is not empty");
    }
    let right = terms.split_off(terms.len() / 2);
    combine(flow_sum(terms), flow_sum(right))
}

/// The connector that `end`, written in the instance `prefix`, names.
fn locate(
    inst: &Instances,
    by_name: &HashMap<&str, usize>,
    prefix: &str,
    model: &str,
    end: &[Ident],
    errors: &mut Errors,
) -> Option<Element> {
    let name = format!("{prefix}{}", dotted(end));
    let found = by_name
        .get(name.as_str())
        .map(|&k| (k, &inst.connectors[k]));
    match found {
        Some((k, c)) if c.owner == prefix => Some(Element {
            connector: k,
            inside: false,
        }),
        Some((k, c)) if end.len() == 2 && c.owner == format!("{prefix}{}.", end[0]) => {
            Some(Element {
                connector: k,
                inside: true,
            })
        }
        _ => {
            let is_var = inst.vars.iter().any(|v| v.name == name);
            let deeper = found.is_some() && end.len() > 2;
            let what = if is_var {
                format!("`{}` is a variable, not a connector", dotted(end))
            } else if deeper {
                let (outer, port) = (&end[0], dotted(&end[1..]));
                format!(
                    "`{}` is a connector of a component of `{outer}`, which `connect` does not reach: it joins the model's own ports and those of its direct components, so give the model of `{outer}` a port of its own, connect it there to `{port}`, and connect `{outer}`'s port here",
                    dotted(end)
                )
            } else {
                format!(
                    "`{}` is not a connector of model `{model}` or of one of its components",
                    dotted(end)
                )
            };
            errors.at(
                end[0].span(),
                format!("{what}; `connect` takes ports such as `p` or `R.p`"),
            );
            None
        }
    }
}

/// Connectors are compatible when they have the same variables of the
/// same kinds, in the same order.
fn compatible(a: &ConnectorInst, b: &ConnectorInst) -> bool {
    a.vars.len() == b.vars.len()
        && a.vars
            .iter()
            .zip(&b.vars)
            .all(|(x, y)| x.0 == y.0 && x.1 == y.1)
}

/// `a Pin: potential v, flow i`.
fn describe(c: &ConnectorInst) -> String {
    let vars: Vec<String> = c
        .vars
        .iter()
        .map(|(n, kind, _)| match kind {
            VarKind::Flow => format!("flow {n}"),
            _ => format!("potential {n}"),
        })
        .collect();
    format!("a `{}`: {}", c.type_name, vars.join(", "))
}

fn dotted(end: &[Ident]) -> String {
    end.iter()
        .map(Ident::to_string)
        .collect::<Vec<_>>()
        .join(".")
}

/// Union–find over connector elements, remembering for each element the
/// statement that first mentioned it.
#[derive(Default)]
struct Sets<'t> {
    index: HashMap<Element, usize>,
    elements: Vec<(Element, &'t TokenStream)>,
    parent: Vec<usize>,
}

impl<'t> Sets<'t> {
    fn add(&mut self, e: Element, tokens: &'t TokenStream) -> usize {
        if let Some(&i) = self.index.get(&e) {
            return i;
        }
        let i = self.elements.len();
        self.index.insert(e, i);
        self.elements.push((e, tokens));
        self.parent.push(i);
        i
    }

    fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    fn union(&mut self, a: Element, b: Element, tokens: &'t TokenStream) {
        let (a, b) = (self.add(a, tokens), self.add(b, tokens));
        let (ra, rb) = (self.find(a), self.find(b));
        // The root is the earlier element, so a set is listed in order of appearance.
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        self.parent[hi] = lo;
    }

    fn contains(&self, e: Element) -> bool {
        self.index.contains_key(&e)
    }

    /// The sets with at least two elements, each in order of appearance.
    fn groups(&mut self) -> Vec<Vec<(Element, &'t TokenStream)>> {
        let mut by_root: HashMap<usize, usize> = HashMap::new();
        let mut groups: Vec<Vec<(Element, &'t TokenStream)>> = Vec::new();
        for i in 0..self.elements.len() {
            let r = self.find(i);
            let g = *by_root.entry(r).or_insert_with(|| {
                groups.push(Vec::new());
                groups.len() - 1
            });
            groups[g].push(self.elements[i]);
        }
        groups.retain(|g| g.len() > 1);
        groups
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A port two levels down is named as such, with the way to reach it.
    #[test]
    fn a_port_of_a_components_component_is_explained() {
        let src = "connector Pin { potential v; flow i; }
            model R { p: Pin; n: Pin; equations { p.i + n.i = 0; p.v - n.v = p.i; } }
            model RC { r: R; }
            model Top { rc: RC; a: R; connect(a.p, rc.r.p); }";
        let block: crate::syntax::ModelBlock = syn::parse_str(src).unwrap();
        let (lib, _) = crate::flatten::Library::build(&block, "s", &[]).unwrap();
        let errors: Vec<String> = crate::flatten::flatten_entry(&lib, 3)
            .unwrap_err()
            .into_iter()
            .map(|e| e.to_string())
            .collect();
        assert_eq!(
            errors,
            [
                "`rc.r.p` is a connector of a component of `rc`, which `connect` does not reach: it joins the model's own ports and those of its direct components, so give the model of `rc` a port of its own, connect it there to `r.p`, and connect `rc`'s port here; `connect` takes ports such as `p` or `R.p`"
            ]
        );
    }

    fn depth(e: &Expr) -> usize {
        match e {
            Expr::Bin(_, a, b) => 1 + depth(a).max(depth(b)),
            Expr::Neg(a) => 1 + depth(a),
            _ => 1,
        }
    }

    #[test]
    fn a_long_flow_balance_is_a_shallow_tree_with_every_term_once() {
        let terms = |n: usize| {
            (0..n).map(|v| {
                if v % 3 == 0 {
                    Expr::Var(v).neg()
                } else {
                    Expr::Var(v)
                }
            })
        };
        // Few terms: left to right, as written.
        let short = flow_sum(terms(3).collect());
        assert_eq!(
            short,
            Expr::bin(
                BinOp::Add,
                Expr::bin(BinOp::Add, Expr::Var(0).neg(), Expr::Var(1)),
                Expr::Var(2)
            )
        );
        let long = flow_sum(terms(4000).collect());
        assert!(depth(&long) < 2 * CHAIN, "{}", depth(&long));
        // Every variable once, with its sign.
        let mut signs = vec![0.0; 4000];
        fn collect(e: &Expr, sign: f64, out: &mut [f64]) {
            match e {
                Expr::Var(v) => out[*v] += sign,
                Expr::Neg(a) => collect(a, -sign, out),
                Expr::Bin(BinOp::Add, a, b) => {
                    collect(a, sign, out);
                    collect(b, sign, out);
                }
                Expr::Bin(BinOp::Sub, a, b) => {
                    collect(a, sign, out);
                    collect(b, -sign, out);
                }
                other => panic!("{other:?}"),
            }
        }
        collect(&long, 1.0, &mut signs);
        for (v, s) in signs.iter().enumerate() {
            assert_eq!(*s, if v % 3 == 0 { -1.0 } else { 1.0 }, "{v}");
        }
    }
}
