//! Maximum bipartite matching of equations to unknowns (Hopcroft–Karp,
//! O(E·√V)).

use std::collections::VecDeque;

/// A matching between equations (left) and unknowns (right).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Matching {
    /// `equation_to_unknown[e]`: the unknown equation `e` is matched to.
    pub equation_to_unknown: Vec<Option<usize>>,
    /// `unknown_to_equation[u]`: the equation unknown `u` is matched to.
    pub unknown_to_equation: Vec<Option<usize>>,
}

/// A maximum matching of the bipartite graph where equation `e` is adjacent
/// to the unknowns `incidence[e]`, with `n_unknowns` unknowns.
///
/// Adjacency lists are tried in their given order, so the result is
/// deterministic.
pub fn maximum_matching(incidence: &[Vec<usize>], n_unknowns: usize) -> Matching {
    let n_eq = incidence.len();
    let mut eq_to = vec![usize::MAX; n_eq];
    let mut un_to = vec![usize::MAX; n_unknowns];
    let mut dist = vec![0usize; n_eq];
    let mut queue = VecDeque::new();
    const FREE: usize = usize::MAX;
    loop {
        // Breadth-first layering from the free equations.
        queue.clear();
        for e in 0..n_eq {
            if eq_to[e] == FREE {
                dist[e] = 0;
                queue.push_back(e);
            } else {
                dist[e] = usize::MAX;
            }
        }
        let mut found = false;
        while let Some(e) = queue.pop_front() {
            for &u in &incidence[e] {
                match un_to[u] {
                    FREE => found = true,
                    e2 if dist[e2] == usize::MAX => {
                        dist[e2] = dist[e] + 1;
                        queue.push_back(e2);
                    }
                    _ => {}
                }
            }
        }
        if !found {
            break;
        }
        // Depth-first augmentation along the layers, iteratively.
        let mut next = vec![0usize; n_eq];
        for root in 0..n_eq {
            if eq_to[root] != FREE {
                continue;
            }
            let mut stack = vec![root];
            while let Some(&e) = stack.last() {
                if next[e] == incidence[e].len() {
                    dist[e] = usize::MAX; // dead end for this phase
                    stack.pop();
                    continue;
                }
                let u = incidence[e][next[e]];
                next[e] += 1;
                let owner = un_to[u];
                if owner == FREE {
                    // Augment along the stack: each equation takes the unknown it tried last.
                    for &se in stack.iter().rev() {
                        let su = incidence[se][next[se] - 1];
                        eq_to[se] = su;
                        un_to[su] = se;
                    }
                    break;
                } else if dist[owner] == dist[e] + 1 {
                    stack.push(owner);
                }
            }
        }
    }
    let wrap = |v: Vec<usize>| v.into_iter().map(|x| (x != FREE).then_some(x)).collect();
    Matching {
        equation_to_unknown: wrap(eq_to),
        unknown_to_equation: wrap(un_to),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn size(m: &Matching) -> usize {
        m.equation_to_unknown.iter().flatten().count()
    }

    fn check_valid(inc: &[Vec<usize>], m: &Matching) {
        for (e, u) in m.equation_to_unknown.iter().enumerate() {
            if let Some(u) = u {
                assert!(
                    inc[e].contains(u),
                    "equation {e} matched to non-incident {u}"
                );
                assert_eq!(m.unknown_to_equation[*u], Some(e));
            }
        }
    }

    #[test]
    fn finds_a_perfect_matching_that_needs_augmenting_paths() {
        // Greedy would match e0-u0 and then fail on e1; the maximum is perfect.
        let inc = vec![vec![0, 1], vec![0], vec![1, 2]];
        let m = maximum_matching(&inc, 3);
        check_valid(&inc, &m);
        assert_eq!(m.equation_to_unknown, vec![Some(1), Some(0), Some(2)]);
    }

    #[test]
    fn reports_the_size_of_a_deficient_matching() {
        // Two equations that both only involve unknown 0: one stays unmatched.
        let inc = vec![vec![0], vec![0], vec![1, 2]];
        let m = maximum_matching(&inc, 3);
        check_valid(&inc, &m);
        assert_eq!(size(&m), 2);
    }

    #[test]
    fn agrees_with_brute_force_on_random_graphs() {
        // Deterministic pseudo-random graphs; brute force over permutations of small sizes.
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as usize
        };
        for _ in 0..200 {
            let n = 1 + rnd() % 6;
            let inc: Vec<Vec<usize>> = (0..n)
                .map(|_| (0..n).filter(|_| rnd() % 3 == 0).collect())
                .collect();
            let m = maximum_matching(&inc, n);
            check_valid(&inc, &m);
            assert_eq!(
                size(&m),
                brute_force(&inc, 0, &mut vec![false; n]),
                "{inc:?}"
            );
        }
    }

    fn brute_force(inc: &[Vec<usize>], e: usize, used: &mut Vec<bool>) -> usize {
        if e == inc.len() {
            return 0;
        }
        let mut best = brute_force(inc, e + 1, used);
        for &u in &inc[e] {
            if !used[u] {
                used[u] = true;
                best = best.max(1 + brute_force(inc, e + 1, used));
                used[u] = false;
            }
        }
        best
    }

    #[test]
    fn scales_to_long_chains() {
        // x_k depends on x_{k-1}: a chain of 100 000 equations.
        let n = 100_000;
        let inc: Vec<Vec<usize>> = (0..n)
            .map(|k| if k == 0 { vec![0] } else { vec![k - 1, k] })
            .collect();
        assert_eq!(size(&maximum_matching(&inc, n)), n);
    }
}
