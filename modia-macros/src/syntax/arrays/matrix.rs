//! Modelica's matrix product: `*` with a matrix on one side and an array
//! on the other is the product of linear algebra, written out element by
//! element as sums of products (`(A * x)[i] = A[i, 1] * x[1] + ...`).

use super::expand::{Value, operand, paren, reduce, size_text};
use super::shown;
use syn::spanned::Spanned;
use syn::{BinOp, Expr};

/// `left * right` with the values `l` and `r` as a matrix product: a
/// matrix `[n, m]` times a vector `[m]` (a vector `[n]`) or a matrix
/// `[m, k]` (a matrix `[n, k]`), or a vector `[n]` times a matrix
/// `[n, m]` (a vector `[m]`). `None` when neither side is a matrix, or
/// one is a scalar: the product is then element by element.
pub fn product(
    e: &Expr,
    (left, l): (&Expr, &Value),
    (right, r): (&Expr, &Value),
) -> Option<syn::Result<Value>> {
    let (Value::Array(ld, le), Value::Array(rd, re)) = (l, r) else {
        return None;
    };
    // Rows of the left and columns of the right, `None` for a vector.
    let (rows, inner) = match ld.as_slice() {
        [n, m] => (Some(*n), *m),
        [m] => (None, *m),
        _ => return None,
    };
    let (inner_right, cols) = match rd.as_slice() {
        [m, k] => (*m, Some(*k)),
        [m] => (*m, None),
        _ => return None,
    };
    if rows.is_none() && cols.is_none() {
        return None;
    }
    if inner != inner_right {
        return Some(Err(syn::Error::new_spanned(
            e,
            format!(
                "size mismatch in the matrix product `{}`: `{}` has size {} and `{}` has size {}, so the {} of the left ({inner}) differ from the {} of the right ({inner_right}); `.*` multiplies element by element",
                shown(e),
                shown(left),
                size_text(ld),
                shown(right),
                size_text(rd),
                if rows.is_some() {
                    "columns"
                } else {
                    "elements"
                },
                if cols.is_some() { "rows" } else { "elements" },
            ),
        )));
    }
    let span = e.span();
    let (n, k) = (rows.unwrap_or(1), cols.unwrap_or(1));
    let elems = (0..n)
        .flat_map(|i| (0..k).map(move |j| (i, j)))
        .map(|(i, j)| {
            let terms = (0..inner)
                .map(|p| {
                    Expr::Binary(syn::ExprBinary {
                        attrs: Vec::new(),
                        left: Box::new(operand(le[i * inner + p].clone())),
                        op: BinOp::Mul(syn::Token![*](span)),
                        right: Box::new(operand(re[p * k + j].clone())),
                    })
                })
                .collect();
            paren(reduce("sum", e, terms))
        })
        .collect();
    let dims = rows.into_iter().chain(cols).collect();
    Some(Ok(Value::Array(dims, elems)))
}
