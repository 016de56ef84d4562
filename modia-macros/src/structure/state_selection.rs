//! State selection by dummy derivatives (Mattsson & Söderlind, 1993) after
//! Pantelides' index reduction.
//!
//! Step 1 takes the differentiated equations in their highest form and
//! the highest derivatives in them; as many of those as there are
//! equations, with a structurally non-singular Jacobian, become *dummy
//! derivatives*: algebraic unknowns instead of derivatives of states. Each
//! further step takes the equations differentiated at least once more,
//! one derivative lower, and chooses among the antiderivatives of the
//! dummies just chosen. Candidates are tried in order of preference
//! (variables without an `init` first, higher derivatives first), and a
//! candidate is kept if the chosen set can still be matched to distinct
//! equations (the greedy basis of a transversal matroid).

use super::matching::maximum_matching;
use super::pantelides::Reduced;

/// Dummy flags for every variable of `reduced`. `keep_state[v]`: variable
/// `v` (or the variable it is a derivative of) has an `init`, so it should
/// rather stay a state; `n_original` equations were there before index
/// reduction. `None` if no structurally regular choice exists.
pub fn dummy_derivatives(
    reduced: &Reduced,
    n_original: usize,
    keep_state: &[bool],
) -> Option<Vec<bool>> {
    let n = reduced.a.len();
    let mut pred = vec![None; n];
    for (u, d) in reduced.a.iter().enumerate() {
        if let Some(d) = *d {
            pred[d] = Some(u);
        }
    }
    let order = |mut v: usize| {
        let mut k = 0;
        while let Some(u) = pred[v] {
            v = u;
            k += 1;
        }
        k
    };
    let chains: Vec<Vec<usize>> = (0..n_original)
        .map(|e| {
            let mut chain = vec![e];
            while let Some(next) = reduced.b[*chain.last().expect("non-empty")] {
                chain.push(next);
            }
            chain
        })
        .collect();
    let mut dummy = vec![false; n];
    let mut previous: Vec<usize> = Vec::new();
    for step in 1.. {
        let rows: Vec<usize> = chains
            .iter()
            .filter(|c| c.len() > step)
            .map(|c| c[c.len() - step])
            .collect();
        if rows.is_empty() {
            break;
        }
        let mut cols: Vec<usize> = Vec::new();
        for &r in &rows {
            for &v in &reduced.incidence[r] {
                let candidate = if step == 1 {
                    reduced.a[v].is_none() && pred[v].is_some()
                } else {
                    reduced.a[v].is_some_and(|d| previous.contains(&d))
                };
                if candidate && !cols.contains(&v) {
                    cols.push(v);
                }
            }
        }
        cols.sort_by_key(|&v| (keep_state[v], std::cmp::Reverse(order(v)), v));
        let mut chosen: Vec<usize> = Vec::new();
        for &c in &cols {
            if chosen.len() == rows.len() {
                break;
            }
            chosen.push(c);
            let inc: Vec<Vec<usize>> = chosen
                .iter()
                .map(|&v| {
                    (0..rows.len())
                        .filter(|&k| reduced.incidence[rows[k]].contains(&v))
                        .collect()
                })
                .collect();
            let m = maximum_matching(&inc, rows.len());
            if m.equation_to_unknown.iter().any(Option::is_none) {
                chosen.pop();
            }
        }
        if chosen.len() < rows.len() {
            return None;
        }
        for &v in &chosen {
            dummy[v] = true;
        }
        previous = chosen;
    }
    Some(dummy)
}

#[cfg(test)]
mod tests {
    use super::super::pantelides::pantelides;
    use super::super::pantelides::tests::pendulum;
    use super::*;

    #[test]
    fn the_pendulum_keeps_x_and_w_when_they_have_inits() {
        // x, y, w, z, x', y', w', z', T as in ModiaBase's test.
        let (g, a) = pendulum();
        let r = pantelides(&g, &a, 100).unwrap();
        // Variables 9 and 10 are x'' and y''; x and w (and so x'', w') are kept.
        let mut keep = vec![false; r.a.len()];
        for v in [0, 2, 4, 6, 9] {
            keep[v] = true;
        }
        let dummy = dummy_derivatives(&r, 5, &keep).unwrap();
        let dummies: Vec<usize> = (0..dummy.len()).filter(|&v| dummy[v]).collect();
        // y', z' and y'' are dummy derivatives, and x'' (the derivative of
        // x', not of a user's variable) rather than w'; y and z follow.
        assert_eq!(dummies, vec![5, 7, 9, 10]);
        let states: Vec<usize> = (0..r.a.len())
            .filter(|&v| r.a[v].is_some_and(|d| !dummy[d]))
            .collect();
        assert_eq!(states, vec![0, 2]);
    }
}
