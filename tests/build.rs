//! Writes the models of `tests/large_expressions.rs`, which are too large
//! to write by hand: sums of 10⁵ terms and expressions nested 10³ deep,
//! the sizes the compiler is held to (issue 10). They are written to
//! cargo's `OUT_DIR`, which cargo rebuilds when the script changes.

use std::fmt::Write;

const TERMS: usize = 100_000;
const DEPTH: usize = 1000;

fn main() {
    let mut distinct = String::from("x");
    for k in 2..=TERMS {
        write!(distinct, " + {k} * x").expect("a string");
    }
    let same = vec!["x"; TERMS].join(" + ");
    let nested =
        |open: &str, close: &str| format!("{}x{}", open.repeat(DEPTH), close.repeat(DEPTH));
    let (parens, sines, negations) = (nested("(", ")"), nested("sin(", ")"), nested("-(", ")"));
    // Level k exits with k when x ≥ 1.0005 − k/1000 (the nest in `then`
    // and in `else` by turns), so the value tells the level: 500 at x = 0.5.
    let mut ifs = String::from("x");
    for k in (0..DEPTH).rev() {
        let c = 1.0005 - k as f64 / 1000.0;
        ifs = if k % 2 == 0 {
            format!("if x < {c} {{ {ifs} }} else {{ {k} }}")
        } else {
            format!("if x >= {c} {{ {k} }} else {{ {ifs} }}")
        };
    }
    let source = format!(
        "model! {{
    /// `y` is `x + 2 * x + … + {TERMS} * x`, `s` is `x + x + … + x` ({TERMS} terms).
    pub model LargeSums {{
        var x(init = 1.0), y, s;
        equations {{ der(x) = -x; y = {distinct}; s = {same}; }}
    }}

    /// {DEPTH} nested parentheses, sines, negations and `if`s (emitted flat: rustc itself overflows at about 800 nested `if`s).
    pub model DeepNesting {{
        var x(init = 1.0), w, z, u, v;
        equations {{ der(x) = -x; w = {parens}; z = {sines}; u = {negations}; v = {ifs}; }}
    }}
}}
"
    );
    let out = std::path::Path::new(&std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"))
        .join("large_expressions.rs");
    // Written under another name and renamed, so that a build killed
    // mid-write leaves no truncated model that cargo would take as fresh
    // (the script reruns only when it changes). `modia_runtime::files`
    // cannot serve here: a build script would build the runtime again.
    let tmp = out.with_extension("rs.tmp");
    std::fs::write(&tmp, source)
        .and_then(|()| std::fs::rename(&tmp, &out))
        .unwrap_or_else(|e| panic!("{}: {e}", out.display()));
    println!("cargo::rerun-if-changed=build.rs");
}
