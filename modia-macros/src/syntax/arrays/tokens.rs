//! Two spellings of the array syntax that Rust's tokens carry but syn's
//! expression grammar does not, rewritten before the equations are parsed:
//!
//! - the element-wise operators `./` and `.^` become `/` and `^`, which
//!   act element by element on arrays of one shape anyway; `.*` becomes
//!   `* ".*" *`, a product with a mark that [`element_wise`] recognises
//!   (Rust reads `a .* b` as `(a * ".*") * b`, in the precedence of `*`),
//!   since `*` of a matrix is the matrix product;
//! - a range `a:b` between brackets (`x[2:N]`, `inputs = [T[1:N]]`)
//!   becomes `a..=b`, inclusive as in Modelica;
//! - the indices of an element of a two-dimensional array, `A[i, j]`,
//!   become one tuple, `A[(i, j)]` (an array literal `[a, b]` stays).

use proc_macro2::{Delimiter, Group, Literal, Punct, Spacing, TokenStream, TokenTree};
use syn::{BinOp, Expr};

/// The string that marks a product as element-wise.
const MARK: &str = ".*";

/// The left operand of `a .* b` (read `(a * ".*") * b`) when `e` is
/// the left operand `a * ".*"` of such a product.
pub fn element_wise(e: &Expr) -> Option<&Expr> {
    match e {
        Expr::Binary(b) if matches!(b.op, BinOp::Mul(_)) && is_mark(&b.right) => Some(&b.left),
        _ => None,
    }
}

/// Whether `e` is the mark of `.*`.
pub fn is_mark(e: &Expr) -> bool {
    matches!(e, Expr::Lit(syn::ExprLit { lit: syn::Lit::Str(s), .. }) if s.value() == MARK)
}

/// `text`, an expression as tokens print it, with `.*` as written.
pub fn shown_marks(text: &str) -> String {
    text.replace(&format!(" * {MARK:?} * "), " .* ")
}

/// `tokens` with `.*`, `./`, `.^` and bracketed `a:b` rewritten.
pub fn rewrite_tokens(tokens: TokenStream) -> TokenStream {
    rewrite(tokens, false)
}

fn rewrite(tokens: TokenStream, in_brackets: bool) -> TokenStream {
    let trees: Vec<TokenTree> = tokens.into_iter().collect();
    let mut out = Vec::with_capacity(trees.len());
    for (k, tree) in trees.iter().enumerate() {
        match tree {
            TokenTree::Group(g) => {
                let bracket = g.delimiter() == Delimiter::Bracket;
                let mut inner = rewrite(g.stream(), bracket);
                if bracket && k > 0 && indexes(&trees[k - 1]) && top_level_comma(&inner) {
                    let mut tuple = Group::new(Delimiter::Parenthesis, inner);
                    tuple.set_span(g.span());
                    inner = TokenTree::Group(tuple).into();
                }
                let mut group = Group::new(g.delimiter(), inner);
                group.set_span(g.span());
                out.push(TokenTree::Group(group));
            }
            // `.*` → `* ".*" *`: the mark and a `*` before the written one.
            TokenTree::Punct(p) if p.as_char() == '.' && is_punct_at(&trees, k + 1, '*') => {
                let mut times = Punct::new('*', Spacing::Alone);
                times.set_span(p.span());
                let mut mark = Literal::string(MARK);
                mark.set_span(p.span());
                out.extend([TokenTree::Punct(times), TokenTree::Literal(mark)]);
            }
            // `./` → `/`, `.^` → `^`: the dot is dropped.
            TokenTree::Punct(p)
                if p.as_char() == '.'
                    && (is_punct_at(&trees, k + 1, '/') || is_punct_at(&trees, k + 1, '^')) => {}
            TokenTree::Punct(p) if in_brackets && p.as_char() == ':' && lone_colon(&trees, k) => {
                for (c, spacing) in [
                    ('.', Spacing::Joint),
                    ('.', Spacing::Joint),
                    ('=', Spacing::Alone),
                ] {
                    let mut punct = Punct::new(c, spacing);
                    punct.set_span(p.span());
                    out.push(TokenTree::Punct(punct));
                }
            }
            other => out.push(other.clone()),
        }
    }
    out.into_iter().collect()
}

/// Whether a bracket after `before` indexes it (`A[..]`, `f(x)[..]`,
/// `A[1][..]`) rather than opening an array literal.
fn indexes(before: &TokenTree) -> bool {
    match before {
        TokenTree::Ident(i) => !["in", "return", "if", "else"].iter().any(|k| i == k),
        TokenTree::Group(g) => matches!(g.delimiter(), Delimiter::Parenthesis | Delimiter::Bracket),
        _ => false,
    }
}

fn top_level_comma(tokens: &TokenStream) -> bool {
    tokens.clone().into_iter().any(|t| is_punct(&t, ','))
}

fn is_punct(tree: &TokenTree, c: char) -> bool {
    matches!(tree, TokenTree::Punct(p) if p.as_char() == c)
}

/// Whether the token at `k` is the punctuation `c`.
fn is_punct_at(trees: &[TokenTree], k: usize, c: char) -> bool {
    trees.get(k).is_some_and(|t| is_punct(t, c))
}

/// Whether the `:` at `k` is neither half of a `::`.
fn lone_colon(trees: &[TokenTree], k: usize) -> bool {
    let joint_before = k > 0
        && matches!(&trees[k - 1], TokenTree::Punct(p) if p.as_char() == ':' && p.spacing() == Spacing::Joint);
    let joint_after = matches!(&trees[k], TokenTree::Punct(p) if p.spacing() == Spacing::Joint)
        && trees.get(k + 1).is_some_and(|t| is_punct(t, ':'));
    !joint_before && !joint_after
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rewritten(src: &str) -> String {
        rewrite_tokens(src.parse().unwrap()).to_string()
    }

    #[test]
    fn element_wise_operators_and_bracketed_ranges() {
        assert_eq!(
            rewritten("der(T) = (Q - G .* T) ./ C"),
            "der (T) = (Q - G * \".*\" * T) / C"
        );
        let product: Expr = syn::parse2(rewrite_tokens("a .* b + c".parse().unwrap())).unwrap();
        let Expr::Binary(sum) = &product else {
            panic!("{product:?}")
        };
        let Expr::Binary(times) = &*sum.left else {
            panic!("{product:?}")
        };
        let a = element_wise(&times.left).expect("marked");
        assert!(matches!(a, Expr::Path(p) if p.path.is_ident("a")));
        assert!(element_wise(&sum.right).is_none());
        assert_eq!(shown_marks("G * \".*\" * T"), "G .* T");
        assert_eq!(rewritten("y = x.^2"), "y = x ^ 2");
        assert_eq!(rewritten("s = sum(x[2:N])"), "s = sum (x [2 ..= N])");
        assert_eq!(
            rewritten("#[a(inputs = [T[1:N], b])]"),
            "# [a (inputs = [T [1 ..= N] , b])]"
        );
        assert_eq!(
            rewritten("y = A[i, 1:2] + [a, b]"),
            "y = A [(i , 1 ..= 2)] + [a , b]"
        );
        // Paths, ranges and fields are left alone; `:` outside brackets too.
        assert_eq!(
            rewritten("[a::b(x)] x[1..=3] a.b c: D"),
            "[a :: b (x)] x [1 ..= 3] a . b c : D"
        );
    }
}
