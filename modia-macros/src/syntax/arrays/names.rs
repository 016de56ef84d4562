//! The names of array elements. Inside the compiler an element is an
//! identifier of its own, `x__3` or `A__1_2` (so that every later pass
//! sees scalars); every name shown to a modeller, or handed to the
//! runtime, reads `x[3]` and `A[1,2]` as in Modelica.

/// The identifier of element `indices` (1-based) of the array `base`.
pub fn mangle(base: &str, indices: &[usize]) -> String {
    let shown: Vec<String> = indices.iter().map(usize::to_string).collect();
    format!("{base}__{}", shown.join("_"))
}

/// Whether a declared identifier has the form of an element's
/// identifier, which only scalarisation may create.
pub fn is_reserved(name: &str) -> bool {
    split(name).is_some()
}

/// `x__3` → (`x`, `3`); `A__1_2` → (`A`, `1_2`); `None` for any
/// other identifier.
fn split(ident: &str) -> Option<(&str, &str)> {
    let at = ident.rfind("__")?;
    let (base, rest) = (&ident[..at], &ident[at + 2..]);
    let mut parts = rest.split('_');
    let digits = |p: &str| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit());
    let ok = !base.is_empty() && !base.ends_with('_') && parts.all(digits);
    ok.then_some((base, rest))
}

/// The array and the indices (1-based) of an element's identifier.
pub fn element(ident: &str) -> Option<(&str, Vec<usize>)> {
    let (base, rest) = split(ident)?;
    let indices = rest
        .split('_')
        .map(|i| i.parse().ok())
        .collect::<Option<_>>()?;
    Some((base, indices))
}

/// `text` with every element identifier in Modelica form: `C__3.v` reads
/// `C[3].v`, `der(A__1_2)` reads `der(A[1,2])`.
pub fn demangle(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut word = String::new();
    let flush = |word: &mut String, out: &mut String| {
        match split(word) {
            Some((base, rest)) => {
                out.push_str(base);
                out.push('[');
                out.push_str(&rest.replace('_', ","));
                out.push(']');
            }
            None => out.push_str(word),
        }
        word.clear();
    };
    for c in text.chars() {
        if c.is_alphanumeric() || c == '_' {
            word.push(c);
        } else {
            flush(&mut word, &mut out);
            out.push(c);
        }
    }
    flush(&mut word, &mut out);
    out
}

/// Whether `text` names an element in its inner form.
pub fn has_mangled(text: &str) -> bool {
    demangle(text) != text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_names_round_trip_to_modelica_form() {
        assert_eq!(mangle("x", &[3]), "x__3");
        assert_eq!(mangle("A", &[1, 2]), "A__1_2");
        assert_eq!(demangle("C__3.v"), "C[3].v");
        assert_eq!(
            demangle("der(A__1_2) = L.R__10.i"),
            "der(A[1,2]) = L.R[10].i"
        );
        assert_eq!(demangle("my__var__2"), "my__var[2]");
        // Not elements: no digits, a trailing underscore, no base.
        for plain in ["x__", "x__a", "x___3", "__3", "x_3", "r#x"] {
            assert_eq!(demangle(plain), plain);
            assert!(!is_reserved(plain), "{plain}");
        }
        assert!(is_reserved("x__3"));
        assert_eq!(element("A__1_2"), Some(("A", vec![1, 2])));
        assert_eq!(element("A_1"), None);
        assert!(has_mangled("`T__1` is unknown"));
    }
}
