//! Calls of unknown functions, reported in the language's terms.
//!
//! A name that is not a built-in calls the user's Rust function of that
//! name, which only rustc can look up. Where the name looks like a
//! misspelt built-in (`tahn`, `Sqrt`, `squrt`) or is a Modelica function
//! the language lacks (`log10`, `mod`), the block also brings into scope,
//! by a glob import, a stand-in of that name whose use fails with a
//! message that lists the built-ins and the nearest one. A function of
//! the user's that is defined or imported by name shadows the glob, so a
//! call that rustc can resolve is never affected; only a glob import of
//! the user's own providing the same name would clash with it.

use crate::flatten::FlatModel;
use crate::symbolic::{Expr, Func};
use proc_macro2::{Ident, Span, TokenStream};
use quote::{format_ident, quote_spanned};

/// Modelica's functions that the language does not have, with what to
/// write instead.
const MODELICA: [(&str, &str); 7] = [
    ("log10", "`ln(x) / ln(10)`"),
    ("integer", "`floor(x)`"),
    (
        "rem",
        "`x - y * (if x / y < 0 { ceil(x / y) } else { floor(x / y) })`",
    ),
    ("smooth", "the expression itself: `smooth(n, e)` is `e`"),
    (
        "homotopy",
        "the actual expression: `homotopy(actual, simplified)` is `actual`",
    ),
    ("semiLinear", "`if x >= 0 { x * a } else { x * b }`"),
    ("delay", "a state of its own (a delay line is not built in)"),
];

/// The single-name user functions that `flat` calls, with the number of
/// arguments of their first call, in order of first use.
pub fn user_calls(flat: &FlatModel) -> Vec<(Ident, usize)> {
    let mut out: Vec<(Ident, usize)> = Vec::new();
    for eq in &flat.equations {
        for side in [&eq.lhs, &eq.rhs] {
            side.visit(&mut |e| {
                if let Expr::User(path, args) = e
                    && let Some(name) = path.get_ident()
                    && !out.iter().any(|(n, _)| n == name)
                {
                    out.push((name.clone(), args.len()));
                }
            });
        }
    }
    out
}

/// What to suggest for the unknown function `name`: the nearest built-in
/// or Modelica's replacement, or `None` if `name` does not look like one
/// (then it is the user's function, and rustc reports it if it is not).
pub fn suggestion(name: &str) -> Option<String> {
    if let Some((_, instead)) = MODELICA.iter().find(|(m, _)| *m == name) {
        return Some(format!(
            "`{name}` is a Modelica function that the language does not have; write {instead}"
        ));
    }
    let builtins = Func::ALL.iter().map(|(_, n, _)| *n).chain(["log", "powi"]);
    let lower = name.to_lowercase();
    // The nearest, and of two as near the one of the same length
    // (`tahn` is a swap away from `tanh`, a deletion from `tan`).
    let (distance, _, nearest) = builtins
        .map(|b| {
            let d = if lower == b {
                0
            } else {
                edit_distance(name, b)
            };
            (d, name.len().abs_diff(b.len()), b)
        })
        .min()?;
    // Short names are the user's more often than typing errors.
    let allowed = match name.chars().count() {
        0..=3 => 0,
        4..=5 => 1,
        _ => 2,
    };
    (distance <= allowed && name != nearest).then(|| format!("did you mean `{nearest}`?"))
}

/// The number of single-character insertions, deletions, substitutions
/// and swaps of neighbours that turn `a` into `b`.
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut best = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                best = best.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = best;
        }
    }
    d[a.len()][b.len()]
}

/// The stand-ins of the calls in `calls` that look like misspelt
/// built-ins, in a module of their own (named after `site`) brought into
/// scope by a glob import; nothing if there are none.
pub fn stand_ins(calls: &[(Ident, usize)], site: &str) -> TokenStream {
    let items: Vec<TokenStream> = calls
        .iter()
        .filter_map(|(name, arity)| {
            let hint = suggestion(&name.to_string())?;
            Some(stand_in(name, *arity, &hint))
        })
        .collect();
    if items.is_empty() {
        return TokenStream::new();
    }
    // Named by the block's line and column (the end of `site`), which
    // tell apart the blocks of one module, wherever the crate is built.
    let at: Vec<&str> = site.rsplit(':').take(2).collect();
    let module = format_ident!(
        "__modia_unknown_functions_{}_{}",
        at.get(1).copied().unwrap_or("0"),
        at.first().copied().unwrap_or("0")
    );
    quote_spanned! {Span::call_site()=>
        #[doc(hidden)]
        #[allow(non_snake_case, non_camel_case_types, dead_code)]
        mod #module {
            #(#items)*
        }
        #[allow(unused_imports)]
        use #module::*;
    }
}

/// A function `name` of `arity` arguments, deprecated with the message
/// for `name`: the model's code, which calls it, denies the use of
/// deprecated items (see [`calls_a_stand_in`]), so each call is one error
/// with this message (rustc reports identical errors once), and a
/// function of the user's that shadows the stand-in is not affected.
fn stand_in(name: &Ident, arity: usize, hint: &str) -> TokenStream {
    let builtins: Vec<&str> = Func::ALL.iter().map(|(_, n, _)| *n).collect();
    let note = format!(
        "not a built-in function of the modeling language, and no Rust function `{name}` is in scope; {hint} The built-ins are {}, `log` (= `ln`) and `powi`; any other name calls the user's Rust function `fn {name}<T: Scalar>(..) -> T`, which must be in scope",
        builtins.join(", ")
    );
    let args: Vec<Ident> = (0..arity).map(|k| format_ident!("a{k}")).collect();
    quote_spanned! {name.span()=>
        #[deprecated(note = #note)]
        pub fn #name<T>(#(#args: T),*) -> T { unreachable!() }
    }
}

/// Whether `flat` calls a function that gets a stand-in, so that its code
/// must deny deprecated items.
pub fn calls_a_stand_in(flat: &FlatModel) -> bool {
    user_calls(flat)
        .iter()
        .any(|(name, _)| suggestion(&name.to_string()).is_some())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn misspelt_builtins_are_recognised_and_user_names_are_not() {
        assert_eq!(suggestion("tahn").as_deref(), Some("did you mean `tanh`?"));
        assert_eq!(suggestion("Sqrt").as_deref(), Some("did you mean `sqrt`?"));
        assert_eq!(suggestion("squrt").as_deref(), Some("did you mean `sqrt`?"));
        assert_eq!(suggestion("expo").as_deref(), Some("did you mean `exp`?"));
        assert_eq!(suggestion("Exp").as_deref(), Some("did you mean `exp`?"));
        assert!(suggestion("log10").unwrap().contains("`ln(x) / ln(10)`"));
        // The built-ins themselves, and names of the user's.
        for name in [
            "tanh", "sqrt", "log", "sq", "sqr", "steer", "tyre", "len", "f", "drag", "sat",
        ] {
            assert_eq!(suggestion(name), None, "{name}");
        }
    }

    #[test]
    fn edit_distance_counts_swaps_as_one() {
        assert_eq!(edit_distance("tahn", "tanh"), 1);
        assert_eq!(edit_distance("squrt", "sqrt"), 1);
        assert_eq!(edit_distance("abc", "abc"), 0);
        assert_eq!(edit_distance("", "sin"), 3);
    }

    #[test]
    fn only_suspicious_names_get_a_stand_in() {
        let calls = vec![(format_ident!("tahn"), 1), (format_ident!("my_law"), 2)];
        let text = stand_ins(&calls, "a.rs:1:1").to_string();
        assert!(text.contains("pub fn tahn"), "{text}");
        assert!(!text.contains("my_law"), "{text}");
        assert!(stand_ins(&calls[1..], "a.rs:1:1").is_empty());
    }
}
