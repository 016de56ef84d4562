//! Pantelides' index reduction (1988), as ModiaBase's `pantelides!`: find
//! the minimal set of equations whose time derivatives must be added so
//! that the highest derivatives can be matched.
//!
//! Variables and equations are indices; `a[v]` is the variable that is the
//! time derivative of `v`, `b[e]` the equation that is the time derivative
//! of `e`. Only the highest derivatives (`a[v] == None`) are unknowns of
//! the matching; an equation that cannot be matched is differentiated
//! together with every equation on its failed augmenting path, and the
//! variables on that path get derivatives.

/// The result of index reduction: the extended graph and its matching.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reduced {
    /// Incidence of every equation, the added derivatives at the end.
    pub incidence: Vec<Vec<usize>>,
    /// `a[v]`: the derivative of variable `v`, if any.
    pub a: Vec<Option<usize>>,
    /// `b[e]`: the derivative of equation `e`, if it was differentiated.
    pub b: Vec<Option<usize>>,
    /// `assign[v]`: the equation that variable `v` was last matched to.
    pub assign: Vec<Option<usize>>,
}

/// Runs Pantelides' algorithm on `incidence` with derivative vector `a`.
/// `None` if the system stays singular after `max_equations` equations in
/// total, or once an equation would be differentiated more often than
/// there are equations (a structurally singular system is differentiated
/// for ever; the caller checks for one first, this only bounds the work).
pub fn pantelides(
    incidence: &[Vec<usize>],
    a: &[Option<usize>],
    max_equations: usize,
) -> Option<Reduced> {
    let mut g = incidence.to_vec();
    let mut a = a.to_vec();
    let mut assign: Vec<Option<usize>> = vec![None; a.len()];
    let mut b: Vec<Option<usize>> = vec![None; g.len()];
    // How often each equation's original has been differentiated to get it.
    let mut order = vec![0; g.len()];
    for k in 0..incidence.len() {
        let mut i = k;
        loop {
            let active: Vec<bool> = a.iter().map(Option::is_none).collect();
            let mut v_colour = vec![false; a.len()];
            let mut e_colour = vec![false; g.len()];
            if augment(&g, i, &mut assign, &mut v_colour, &mut e_colour, &active) {
                break;
            }
            for j in 0..v_colour.len() {
                if v_colour[j] {
                    a[j] = Some(a.len());
                    a.push(None);
                    assign.push(None);
                }
            }
            for l in 0..e_colour.len() {
                if e_colour[l] {
                    // The derivative involves the variables and their derivatives, each once.
                    let mut row = g[l].clone();
                    for &j in &g[l] {
                        if let Some(d) = a[j]
                            && !row.contains(&d)
                        {
                            row.push(d);
                        }
                    }
                    b[l] = Some(g.len());
                    g.push(row);
                    b.push(None);
                    order.push(order[l] + 1);
                }
            }
            if g.len() > max_equations || order.last().is_some_and(|&o| o > incidence.len()) {
                return None;
            }
            for j in 0..v_colour.len() {
                if v_colour[j] {
                    let dj = a[j].expect("coloured variables were differentiated");
                    assign[dj] = assign[j].and_then(|e| b[e]);
                }
            }
            i = b[i].expect("the failed equation was differentiated");
        }
    }
    Some(Reduced {
        incidence: g,
        a,
        b,
        assign,
    })
}

/// One augmenting path from equation `i` over the active variables,
/// depth first, colouring what it visits.
fn augment(
    g: &[Vec<usize>],
    i: usize,
    assign: &mut [Option<usize>],
    v_colour: &mut [bool],
    e_colour: &mut [bool],
    active: &[bool],
) -> bool {
    e_colour[i] = true;
    for &j in &g[i] {
        if active[j] && assign[j].is_none() {
            assign[j] = Some(i);
            return true;
        }
    }
    for &j in &g[i] {
        if active[j] && !v_colour[j] {
            v_colour[j] = true;
            let k = assign[j].expect("an assigned variable");
            if augment(g, k, assign, v_colour, e_colour, active) {
                assign[j] = Some(i);
                return true;
            }
        }
    }
    false
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Pantelides' planar pendulum as in ModiaBase's tests: the incidence of
    /// its 5 equations over x, y, w, z, der(x), der(y), der(w), der(z), T,
    /// and the assignment of the derivatives to their defining equations.
    pub(crate) fn pendulum() -> (Vec<Vec<usize>>, [Option<usize>; 9]) {
        let g = vec![
            vec![2, 4],
            vec![3, 5],
            vec![0, 6, 8],
            vec![1, 7, 8],
            vec![0, 1],
        ];
        let a = [
            Some(4),
            Some(5),
            Some(6),
            Some(7),
            None,
            None,
            None,
            None,
            None,
        ];
        (g, a)
    }

    /// 1-based index lists as in ModiaBase's tests (0 for none).
    fn one_based(v: &[Option<usize>]) -> Vec<usize> {
        v.iter().map(|x| x.map_or(0, |i| i + 1)).collect()
    }

    #[test]
    fn the_planar_pendulum_of_pantelides_as_in_modiabase() {
        // Variables x, y, w, z, der(x), der(y), der(w), der(z), T;
        // der(x) = w, der(y) = z, der(w) = T x, der(z) = T y − g, 0 = x² + y² − L².
        let (g, a) = pendulum();
        let r = pantelides(&g, &a, 100).unwrap();
        // ModiaBase test/TestBLTandPantelides.jl, "testPendulum 2"
        // (Pantelides 1988, pages 224-225).
        assert_eq!(one_based(&r.assign), vec![0, 0, 0, 0, 1, 2, 7, 4, 3, 9, 8]);
        assert_eq!(one_based(&r.a), vec![5, 6, 7, 8, 10, 11, 0, 0, 0, 0, 0]);
        assert_eq!(one_based(&r.b), vec![7, 8, 0, 0, 6, 9, 0, 0, 0]);
    }

    #[test]
    fn the_exothermic_reactor_of_pantelides_as_in_modiabase() {
        let g = vec![vec![0, 2, 4], vec![1, 3, 4, 5], vec![0, 1, 4], vec![0]];
        let a = [Some(2), Some(3), None, None, None, None];
        let r = pantelides(&g, &a, 100).unwrap();
        // ModiaBase "testReactor".
        assert_eq!(one_based(&r.assign), vec![0, 0, 1, 7, 3, 2, 8, 6]);
    }

    #[test]
    fn a_singular_system_is_given_up() {
        // Two equations in the same single variable.
        assert_eq!(pantelides(&[vec![0], vec![0]], &[None], 50), None);
    }

    #[test]
    fn a_singular_system_is_given_up_after_as_many_differentiations_as_equations() {
        // der(x) = b; a = 1; 2 a = 3; y0 = x over a, b, x, y0, der(x):
        // `a = 1` and `2 a = 3` would be differentiated for ever, and with
        // no bound on the total their rows doubled each time.
        let g = vec![vec![4, 1], vec![0], vec![0], vec![3, 2]];
        let a = [None, None, Some(4), None, None];
        assert_eq!(pantelides(&g, &a, usize::MAX), None);
    }

    #[test]
    fn a_derivative_row_has_each_variable_once() {
        // der(x) + x = v; der(v) = F; x = 0 over x, v, F, der(x), der(v):
        // the constraint makes der(x) a dummy, so the first equation, which
        // has x and der(x), is differentiated: to x, der(x), v, der(der(x))
        // and der(v), with der(x) once.
        let g = vec![vec![3, 0, 1], vec![4, 2], vec![0]];
        let a = [Some(3), Some(4), None, None, None];
        let r = pantelides(&g, &a, 100).unwrap();
        let derivative = r.b[0].expect("the first equation is differentiated");
        assert_eq!(r.incidence[derivative], vec![3, 0, 1, 5, 4]);
        for row in &r.incidence {
            let mut unique = row.clone();
            unique.sort_unstable();
            unique.dedup();
            assert_eq!(unique.len(), row.len(), "{:?}", r.incidence);
        }
    }
}
