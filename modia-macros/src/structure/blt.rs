//! Strongly connected components (Tarjan, O(V + E)), iterative so that deep
//! dependency chains do not overflow the stack.

/// The strongly connected components of the graph with edges
/// `v → successors[v]`, each component listed once, in an order where every
/// component comes after all components it has edges to.
///
/// With "equation → equations that compute its inputs" as edges this is the
/// evaluation order of the block-lower-triangular form.
pub fn strongly_connected_components(successors: &[Vec<usize>]) -> Vec<Vec<usize>> {
    const UNVISITED: usize = usize::MAX;
    let n = successors.len();
    let mut index = vec![UNVISITED; n];
    let mut low = vec![0usize; n];
    let mut on_stack = vec![false; n];
    let mut stack = Vec::new();
    let mut components = Vec::new();
    let mut counter = 0;
    // Call stack of (node, position in its successor list).
    let mut calls: Vec<(usize, usize)> = Vec::new();
    for root in 0..n {
        if index[root] != UNVISITED {
            continue;
        }
        calls.push((root, 0));
        while let Some(&(v, pos)) = calls.last() {
            if pos == 0 && index[v] == UNVISITED {
                index[v] = counter;
                low[v] = counter;
                counter += 1;
                stack.push(v);
                on_stack[v] = true;
            }
            if let Some(&w) = successors[v].get(pos) {
                calls.last_mut().expect("v is on the call stack").1 += 1;
                if index[w] == UNVISITED {
                    calls.push((w, 0));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
                continue;
            }
            calls.pop();
            if let Some(&(parent, _)) = calls.last() {
                low[parent] = low[parent].min(low[v]);
            }
            if low[v] == index[v] {
                let mut component = Vec::new();
                loop {
                    let w = stack.pop().expect("v is on the stack");
                    on_stack[w] = false;
                    component.push(w);
                    if w == v {
                        break;
                    }
                }
                component.sort_unstable();
                components.push(component);
            }
        }
    }
    components
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_components_after_their_dependencies() {
        // 0 → 1 → 2 → 1, 2 → 3, 4 isolated.
        let g = vec![vec![1], vec![2], vec![1, 3], vec![], vec![]];
        let c = strongly_connected_components(&g);
        assert_eq!(c, vec![vec![3], vec![1, 2], vec![0], vec![4]]);
    }

    #[test]
    fn finds_the_components_of_a_textbook_graph() {
        // The 8-node example of Cormen et al. (a→b, b→c,e,f, c→d,g, d→c,h,
        // e→a,f, f→g, g→f,h, h→h): components {a,b,e} {c,d} {f,g} {h}.
        let (a, b, c, d, e, f, g, h) = (0, 1, 2, 3, 4, 5, 6, 7);
        let succ = vec![
            vec![b],
            vec![c, e, f],
            vec![d, g],
            vec![c, h],
            vec![a, f],
            vec![g],
            vec![f, h],
            vec![h],
        ];
        let comps = strongly_connected_components(&succ);
        assert_eq!(comps, vec![vec![h], vec![f, g], vec![c, d], vec![a, b, e]]);
        // Every edge goes to the same or an earlier component.
        let pos = |v: usize| comps.iter().position(|c| c.contains(&v)).unwrap();
        for (v, ws) in succ.iter().enumerate() {
            for &w in ws {
                assert!(pos(w) <= pos(v));
            }
        }
    }

    #[test]
    fn handles_a_chain_deeper_than_any_call_stack() {
        let n = 200_000;
        let g: Vec<Vec<usize>> = (0..n)
            .map(|k| if k + 1 < n { vec![k + 1] } else { vec![] })
            .collect();
        let c = strongly_connected_components(&g);
        assert_eq!(c.len(), n);
        assert_eq!(c[0], vec![n - 1]);
    }

    /// Tarjan (1972), "Depth-first search and linear graph algorithms",
    /// Fig. 3, p. 158, as in ModiaBase's `test/TestBLTandPantelides.jl`
    /// (there 1-based: `G = [[2], [3,8], [4,7], [5], [3,6], [], [4,6],
    /// [1,7]]`, `assign == [8,1,2,7,4,5,3,0]`, and with `assign = 1:8` the
    /// components `[[6], [7,5,4,3], [8,2,1]]`). Here 0-based.
    fn tarjan_graph() -> Vec<Vec<usize>> {
        vec![
            vec![1],
            vec![2, 7],
            vec![3, 6],
            vec![4],
            vec![2, 5],
            vec![],
            vec![3, 5],
            vec![0, 6],
        ]
    }

    #[test]
    fn matches_tarjans_graph_as_modiabase_does() {
        let g = tarjan_graph();
        let m = super::super::matching::maximum_matching(&g, 8);
        // ModiaBase: assign == [8,1,2,7,4,5,3,0] (variable → equation, 1-based).
        assert_eq!(
            m.unknown_to_equation,
            vec![
                Some(7),
                Some(0),
                Some(1),
                Some(6),
                Some(3),
                Some(4),
                Some(2),
                None
            ]
        );
        assert_eq!(
            m.equation_to_unknown,
            vec![
                Some(1),
                Some(2),
                Some(6),
                Some(4),
                Some(5),
                None,
                Some(3),
                Some(0)
            ]
        );
    }

    #[test]
    fn finds_the_components_of_tarjans_graph() {
        // With the identity assignment the graph itself: ModiaBase's
        // components [[6], [7,5,4,3], [8,2,1]], each sorted here.
        let g = tarjan_graph();
        assert_eq!(
            strongly_connected_components(&g),
            vec![vec![5], vec![2, 3, 4, 6], vec![0, 1, 7]]
        );
        // With the maximum matching above, "equation → equations computing
        // the other unknowns it reads" is acyclic: eight single blocks.
        let m = super::super::matching::maximum_matching(&g, 8);
        let successors: Vec<Vec<usize>> = g
            .iter()
            .enumerate()
            .map(|(e, vars)| {
                vars.iter()
                    .filter(|&&v| m.equation_to_unknown[e] != Some(v))
                    .filter_map(|&v| m.unknown_to_equation[v])
                    .collect()
            })
            .collect();
        assert_eq!(
            successors,
            vec![
                vec![],
                vec![],
                vec![6],
                vec![],
                vec![1],
                vec![],
                vec![4],
                vec![2]
            ]
        );
        assert_eq!(
            strongly_connected_components(&successors),
            vec![
                vec![0],
                vec![1],
                vec![4],
                vec![6],
                vec![2],
                vec![3],
                vec![5],
                vec![7]
            ]
        );
    }
}
