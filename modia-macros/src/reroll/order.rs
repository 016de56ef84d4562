//! The order of the re-rolled code: each run a loop, counted in the
//! direction its own dependencies allow, and the loops and single
//! statements sorted so that every statement comes after those it reads.
//!
//! A run whose members read each other both ways, or that sits on a cycle
//! of dependencies between units (`x[k]` from `y[k - 1]`, `y[k]` from
//! `x[k]`: neither loop can run first), is given back as single statements;
//! the original order is a valid order of those, so the plan always exists.

use super::runs::Run;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// One piece of the planned code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// A statement on its own (an index into the caller's list).
    Single(usize),
    /// A loop over run number `k` of [`Plan::runs`].
    Loop(usize),
}

/// The runs kept (in the direction their loops count) and the units in a
/// dependency order.
#[derive(Debug)]
pub struct Plan {
    /// The loops' runs.
    pub runs: Vec<Run>,
    /// Every statement exactly once, as a single or in a loop.
    pub units: Vec<Unit>,
}

/// Plans `n` statements given in a valid order, where `reads[s]` lists the
/// statements whose results statement `s` reads, and `runs` are candidate
/// loops (disjoint).
pub fn plan(n: usize, reads: &[Vec<usize>], mut runs: Vec<Run>) -> Plan {
    loop {
        runs = runs
            .into_iter()
            .filter_map(|run| directed(&run, reads))
            .collect();
        let units = Units::new(n, &runs, reads);
        let cyclic = units.cyclic_loops();
        if cyclic.is_empty() {
            return Plan {
                units: units.sorted(),
                runs,
            };
        }
        runs = (runs.into_iter().enumerate())
            .filter(|(k, _)| !cyclic.contains(k))
            .map(|(_, r)| r)
            .collect();
    }
}

/// The run counted so that each member comes after the members it reads,
/// or `None` if neither direction does.
fn directed(run: &Run, reads: &[Vec<usize>]) -> Option<Run> {
    let counter: std::collections::HashMap<usize, usize> =
        run.rows.iter().enumerate().map(|(c, &s)| (s, c)).collect();
    let (mut forward, mut backward) = (true, true);
    for (c, &s) in run.rows.iter().enumerate() {
        for r in &reads[s] {
            if let Some(&c2) = counter.get(r) {
                forward &= c2 < c;
                backward &= c2 > c;
            }
        }
    }
    if forward {
        Some(run.clone())
    } else if backward {
        Some(run.reversed())
    } else {
        None
    }
}

/// The dependency graph between units.
struct Units {
    /// Every unit, loops first.
    list: Vec<Unit>,
    /// The unit of each statement.
    of: Vec<usize>,
    /// The units each unit reads from (without repetitions).
    preds: Vec<Vec<usize>>,
    /// The number of loops (the first units of `list`).
    loops: usize,
}

impl Units {
    fn new(n: usize, runs: &[Run], reads: &[Vec<usize>]) -> Units {
        let mut list: Vec<Unit> = (0..runs.len()).map(Unit::Loop).collect();
        let mut of = vec![usize::MAX; n];
        for (k, run) in runs.iter().enumerate() {
            for &s in &run.rows {
                of[s] = k;
            }
        }
        for (s, unit) in of.iter_mut().enumerate() {
            if *unit == usize::MAX {
                *unit = list.len();
                list.push(Unit::Single(s));
            }
        }
        let mut preds = vec![Vec::new(); list.len()];
        for (s, rs) in reads.iter().enumerate() {
            for &r in rs {
                if of[r] != of[s] {
                    preds[of[s]].push(of[r]);
                }
            }
        }
        for p in &mut preds {
            p.sort_unstable();
            p.dedup();
        }
        Units {
            list,
            of,
            preds,
            loops: runs.len(),
        }
    }

    /// The first statement of unit `u` in the original order.
    fn first(&self, u: usize, runs_first: &[usize]) -> usize {
        match self.list[u] {
            Unit::Single(s) => s,
            Unit::Loop(k) => runs_first[k],
        }
    }

    /// The loops that lie on a cycle of units (a strongly connected
    /// component of more than one unit).
    fn cyclic_loops(&self) -> Vec<usize> {
        crate::structure::strongly_connected_components(&self.preds)
            .into_iter()
            .filter(|component| component.len() > 1)
            .flatten()
            .filter(|&u| u < self.loops)
            .collect()
    }

    /// The units in a dependency order, each as early in the original
    /// order as its dependencies allow (Kahn's algorithm, smallest first
    /// statement first).
    fn sorted(&self) -> Vec<Unit> {
        let n = self.list.len();
        let mut runs_first = vec![usize::MAX; self.loops];
        for (s, &u) in self.of.iter().enumerate() {
            if u < self.loops {
                runs_first[u] = runs_first[u].min(s);
            }
        }
        let mut succs = vec![Vec::new(); n];
        let mut missing: Vec<usize> = self.preds.iter().map(Vec::len).collect();
        for (u, ps) in self.preds.iter().enumerate() {
            for &p in ps {
                succs[p].push(u);
            }
        }
        let mut ready: BinaryHeap<Reverse<(usize, usize)>> = (0..n)
            .filter(|&u| missing[u] == 0)
            .map(|u| Reverse((self.first(u, &runs_first), u)))
            .collect();
        let mut out = Vec::with_capacity(n);
        while let Some(Reverse((_, u))) = ready.pop() {
            out.push(self.list[u]);
            for &w in &succs[u] {
                missing[w] -= 1;
                if missing[w] == 0 {
                    ready.push(Reverse((self.first(w, &runs_first), w)));
                }
            }
        }
        debug_assert_eq!(out.len(), n, "the unit graph is acyclic here");
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(rows: &[usize]) -> Run {
        Run {
            rows: rows.to_vec(),
            start: vec![0],
            stride: vec![1],
        }
    }

    #[test]
    fn loops_are_ordered_after_what_they_read_and_single_statements_keep_their_place() {
        // a[k] (0, 2, 4) from nothing; b[k] (1, 3, 5) from a[k]; 6 reads b[3].
        let reads = vec![vec![], vec![0], vec![], vec![2], vec![], vec![4], vec![5]];
        let p = plan(7, &reads, vec![run(&[1, 3, 5]), run(&[0, 2, 4])]);
        assert_eq!(p.units, vec![Unit::Loop(1), Unit::Loop(0), Unit::Single(6)]);
        assert_eq!(p.runs.len(), 2);
    }

    #[test]
    fn a_recurrence_counts_its_loop_in_the_direction_it_allows() {
        // x[k] from x[k + 1]: statements 0..3 hold x[1..4], in the order
        // of the sort (x[4] first).
        let reads = vec![vec![], vec![0], vec![1], vec![2]];
        let p = plan(4, &reads, vec![run(&[3, 2, 1, 0])]);
        assert_eq!(p.runs[0].rows, vec![0, 1, 2, 3]);
        assert_eq!(p.runs[0].stride, vec![-1]);
        // Members that read one ahead and one behind in the counter: no loop.
        let both = vec![vec![], vec![0], vec![], vec![2]];
        let p = plan(4, &both, vec![run(&[1, 0, 2, 3])]);
        assert!(p.runs.is_empty());
        let singles: Vec<Unit> = (0..4).map(Unit::Single).collect();
        assert_eq!(p.units, singles);
    }

    #[test]
    fn loops_on_a_cycle_of_units_become_single_statements() {
        // x[k] (0, 2, 4) from y[k - 1]; y[k] (1, 3, 5) from x[k]; a third
        // run (6, 7, 8) downstream of them stays a loop.
        let reads = vec![
            vec![],
            vec![0],
            vec![1],
            vec![2],
            vec![3],
            vec![4],
            vec![5],
            vec![5],
            vec![5],
        ];
        let p = plan(
            9,
            &reads,
            vec![run(&[0, 2, 4]), run(&[1, 3, 5]), run(&[6, 7, 8])],
        );
        assert_eq!(p.runs.len(), 1);
        assert_eq!(p.runs[0].rows, vec![6, 7, 8]);
        let mut expected: Vec<Unit> = (0..6).map(Unit::Single).collect();
        expected.push(Unit::Loop(0));
        assert_eq!(p.units, expected);
    }
}
