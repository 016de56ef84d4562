//! A block of equations that is linear in its unknowns with numeric
//! coefficients (`x = y; y = x;`) is singular when its coefficient
//! matrix is: then the block has no unique solution, which is known at
//! compile time. Coefficients that involve parameters or known variables
//! are left to the run time.

use crate::symbolic::{BinOp, Expr, collect::Sum};

/// A pivot at most this large, after each row is scaled to a largest
/// entry of 1, counts as zero.
const PIVOT_ZERO: f64 = 1e-10;

/// The coefficient matrix (`rows[e][u]`) of `equations` (`lhs = rhs`) in
/// `unknowns`, if every equation is affine in them with numeric
/// coefficients.
pub fn constant_matrix(equations: &[(&Expr, &Expr)], unknowns: &[Expr]) -> Option<Vec<Vec<f64>>> {
    let mut rows = Vec::with_capacity(equations.len());
    for &(lhs, rhs) in equations {
        let sum = Sum::of(&Expr::bin(BinOp::Sub, lhs.clone(), rhs.clone()))?;
        let mut row = vec![0.0; unknowns.len()];
        for term in &sum.terms {
            let unknown = match term.factors.as_slice() {
                [(f, true)] => unknowns.iter().position(|u| u == f),
                _ => None,
            };
            match unknown {
                Some(u) => row[u] += term.coeff,
                None => {
                    let involves = |f: &Expr| f.any(&|s| unknowns.contains(s));
                    if term.factors.iter().any(|(f, _)| involves(f)) {
                        return None;
                    }
                }
            }
        }
        rows.push(row);
    }
    Some(rows)
}

/// The rank of `rows` by Gaussian elimination with partial pivoting, each
/// row scaled to a largest entry of 1 first.
pub fn rank(mut rows: Vec<Vec<f64>>) -> usize {
    for row in &mut rows {
        let max = row.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if max > 0.0 {
            row.iter_mut().for_each(|x| *x /= max);
        }
    }
    let columns = rows.first().map_or(0, Vec::len);
    let mut rank = 0;
    for col in 0..columns {
        let Some(pivot) = (rank..rows.len())
            .filter(|&r| rows[r][col].abs() > PIVOT_ZERO)
            .max_by(|&a, &b| rows[a][col].abs().total_cmp(&rows[b][col].abs()))
        else {
            continue;
        };
        rows.swap(rank, pivot);
        let (done, rest) = rows.split_at_mut(rank + 1);
        let pivot_row = &done[rank];
        for row in rest {
            let factor = row[col] / pivot_row[col];
            if factor != 0.0 {
                for (x, p) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                    *x -= factor * p;
                }
            }
        }
        rank += 1;
    }
    rank
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::build::v;

    #[test]
    fn reads_the_coefficients_of_a_constant_linear_block() {
        // x = y, 2*y - 3 = x + z, z = 0.5*x
        let eqs = [
            (v(0), v(1)),
            (
                Expr::bin(
                    BinOp::Sub,
                    Expr::bin(BinOp::Mul, Expr::Const(2.0), v(1)),
                    Expr::Const(3.0),
                ),
                Expr::bin(BinOp::Add, v(0), v(2)),
            ),
            (v(2), Expr::bin(BinOp::Mul, Expr::Const(0.5), v(0))),
        ];
        let pairs: Vec<(&Expr, &Expr)> = eqs.iter().map(|(l, r)| (l, r)).collect();
        let m = constant_matrix(&pairs, &[v(0), v(1), v(2)]).unwrap();
        assert_eq!(
            m,
            [
                vec![1.0, -1.0, 0.0],
                vec![-1.0, 2.0, -1.0],
                vec![-0.5, 0.0, 1.0]
            ]
        );
        assert_eq!(rank(m), 3);
        // A parameter or a product of unknowns is not a numeric coefficient.
        let p = [(Expr::bin(BinOp::Mul, Expr::Param(0), v(0)), v(1))];
        let pairs: Vec<(&Expr, &Expr)> = p.iter().map(|(l, r)| (l, r)).collect();
        assert!(constant_matrix(&pairs, &[v(0), v(1)]).is_none());
        // A known variable may appear in the constant part.
        let k = [(v(0), Expr::bin(BinOp::Mul, v(5), v(5)))];
        let pairs: Vec<(&Expr, &Expr)> = k.iter().map(|(l, r)| (l, r)).collect();
        assert_eq!(constant_matrix(&pairs, &[v(0)]).unwrap(), [vec![1.0]]);
    }

    #[test]
    fn finds_the_rank_of_singular_cycles() {
        assert_eq!(rank(vec![vec![1.0, -1.0], vec![-1.0, 1.0]]), 1);
        let cycle = vec![
            vec![1.0, -1.0, 0.0],
            vec![0.0, 1.0, -1.0],
            vec![-1.0, 0.0, 1.0],
        ];
        assert_eq!(rank(cycle), 2);
        assert_eq!(rank(vec![vec![1e-3, 1.0], vec![1.0, 1e3]]), 1);
        assert_eq!(rank(vec![vec![1e-3, 1.0], vec![1.0, 0.0]]), 2);
    }
}
