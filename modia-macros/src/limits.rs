//! The sizes the compiler is held to, each compiled through [`crate::compile`]
//! in a measured thread ([`crate::budget`]): a sum of 10⁵ terms, nesting
//! 10³ deep, a structurally singular model with many equations, and an
//! array ladder whose compilation must do work linear in its size. The
//! heap bounds are asserted; the deadlines only catch a hang (the times
//! measured on the development machine are in each test's comment).

use crate::budget::{self, Outcome};
use std::str::FromStr;
use std::time::Duration;

/// Compiles `source`: `Ok` with the length of the output, which must
/// parse as a Rust file, or the error messages.
fn compile(source: String, ceiling: usize) -> Outcome<Result<usize, Vec<String>>> {
    budget::run(Duration::from_secs(120), ceiling, move || {
        let tokens = proc_macro2::TokenStream::from_str(&source).expect("tokens");
        match crate::compile(tokens, "limits") {
            Ok(out) => {
                let text = out.to_string();
                crate::stack::entry(|| syn::parse_str::<syn::File>(&text))
                    .unwrap_or_else(|e| panic!("the output does not parse: {e}"));
                Ok(text.len())
            }
            Err(errors) => Err(errors.iter().map(|e| e.to_string()).collect()),
        }
    })
}

fn model(equations: &str) -> String {
    format!("model Big {{ var x(init = 1.0), y; equations {{ der(x) = -x; {equations} }} }}")
}

#[test]
fn a_sum_of_100000_terms_compiles() {
    // About 3 s (with the parse of the output) and 274 MB of heap for
    // distinct terms `k * x`; 0.6 s and 97 MB for the same term.
    let terms: Vec<String> = (1..=100_000).map(|k| format!("{k} * x")).collect();
    let distinct = compile(model(&format!("y = {};", terms.join(" + "))), 1 << 30);
    let length = distinct.result.expect("no panic").expect("it compiles");
    assert!(length > 1_000_000, "{length}");
    assert!(distinct.peak < 400 << 20, "{} bytes", distinct.peak);
    // `x + x + … + x`, the sum that overflowed rustc's stack at 1250 terms.
    let same = compile(
        model(&format!("y = {};", vec!["x"; 100_000].join(" + "))),
        1 << 30,
    );
    same.result.expect("no panic").expect("it compiles");
    assert!(same.peak < 400 << 20, "{} bytes", same.peak);
    eprintln!(
        "10^5 terms: {:?} and {} MB, the same term: {:?} and {} MB",
        distinct.time,
        distinct.peak >> 20,
        same.time,
        same.peak >> 20
    );
}

#[test]
fn nesting_1000_deep_compiles() {
    let n = 1000;
    for nested in [
        format!("{}x{}", "(".repeat(n), ")".repeat(n)),
        format!("{}x{}", "sin(".repeat(n), ")".repeat(n)),
        format!("{}x{}", "-(".repeat(n), ")".repeat(n)),
        format!(
            "{}x{}",
            "if time < 1 { ".repeat(n),
            " } else { 0 }".repeat(n)
        ),
    ] {
        let outcome = compile(model(&format!("y = {nested};")), 1 << 30);
        outcome.result.expect("no panic").expect("it compiles");
        assert!(outcome.peak < 64 << 20, "{} bytes", outcome.peak);
        eprintln!(
            "{}…: {:?} and {} MB",
            &nested[..8],
            outcome.time,
            outcome.peak >> 20
        );
    }
}

#[test]
fn nesting_that_would_crash_rustc_is_an_error() {
    // rustc overflows its stack at some thousands of nested calls (and at
    // about 800 nested `if`s, which are emitted flat).
    let calls = format!("{}x{}", "sin(".repeat(5000), ")".repeat(5000));
    let outcome = compile(model(&format!("y = {calls};")), 1 << 30);
    let errors = outcome.result.expect("no panic").unwrap_err();
    assert_eq!(
        errors,
        [
            "this equation nests too deep for rustc to compile its code: 5000 levels, where rustc's stack holds 4000 (an `if` or an operator in parentheses counts 5, a function call 1); give parts of it variables of their own"
        ]
    );
}

#[test]
fn a_structurally_singular_model_with_many_equations_is_an_error_at_once() {
    // `a = 1` and `2 * a = 3` overdetermine `a`, nothing determines `b`;
    // index reduction used to differentiate the two until rustc ran out of
    // memory. 10 more equations: a few ms and well under 1 MB.
    let extra: String = (1..=10).map(|k| format!("y{k} = {k} * x + y0; ")).collect();
    let vars: String = (1..=10).map(|k| format!(", y{k}")).collect();
    let source = format!(
        "model Singular {{ var a, b, x(init = 0.0), y0{vars}; equations {{ der(x) = b; a = 1; 2 * a = 3; y0 = x; {extra}}} }}"
    );
    let outcome = compile(source, 64 << 20);
    let errors = outcome.result.expect("no panic").unwrap_err();
    assert_eq!(
        errors,
        [
            "model `Singular` is structurally singular: the 2 equations `a = 1`, `2 * a = 3` involve only 1 unknown [`a`], while no equation is left to determine `b`"
        ]
    );
    assert!(outcome.peak < 1 << 20, "{} bytes", outcome.peak);
    eprintln!("singular: {:?} and {} kB", outcome.time, outcome.peak >> 10);
}

/// An RC ladder of `n` sections written with arrays, its components
/// defined in the block.
fn array_ladder(n: usize) -> String {
    format!(
        "connector Pin {{ potential v; flow i; }}
        partial model OnePort {{
            p: Pin; n: Pin; var v, i;
            equations {{ v = p.v - n.v; 0 = p.i + n.i; i = p.i; }}
        }}
        model Resistor {{ extends OnePort; param R = 1.0; equations {{ R * i = v; }} }}
        model Capacitor {{ extends OnePort; param C = 1.0; equations {{ C * der(v) = i; }} }}
        model Source {{ extends OnePort; param V = 1.0; equations {{ v = V; }} }}
        model Ground {{ p: Pin; equations {{ p.v = 0.0; }} }}
        model Ladder {{
            const N = {n};
            V: Source; ground: Ground; R: [Resistor; N]; C: [Capacitor; N];
            equations {{
                connect(V.n, ground.p); connect(V.p, R[1].p);
                for k in 1..=N {{
                    connect(R[k].n, C[k].p); connect(C[k].n, ground.p);
                    if k < N {{ connect(R[k].n, R[k + 1].p); }}
                }}
            }}
        }}"
    )
}

#[test]
fn the_work_of_compiling_an_array_ladder_grows_linearly_with_its_sections() {
    // Allocations count the work without the noise of a clock: a pass that
    // copied a table of every name per section would show as a ratio near
    // 100 for 10 times the sections (a search that allocates nothing would
    // not; the timings below would). In-process at
    // opt-level 3, the compile took 0.74 s at N = 1000 and 6.2 s at 10⁴.
    let [small, large] = [100, 1000].map(|n| compile(array_ladder(n), 1 << 30));
    for run in [&small, &large] {
        let length = run.result.as_ref().expect("no panic").as_ref();
        assert!(*length.expect("it compiles") > 10_000);
    }
    let allocations = large.allocations as f64 / small.allocations as f64;
    let peak = large.peak as f64 / small.peak as f64;
    eprintln!(
        "N = 100 → 1000: allocations {} → {} ({allocations:.2}×), peak heap {} → {} MB ({peak:.2}×), {:?} → {:?}",
        small.allocations,
        large.allocations,
        small.peak >> 20,
        large.peak >> 20,
        small.time,
        large.time
    );
    assert!(allocations <= 11.0, "{allocations}");
    assert!(peak <= 11.0, "{peak}");
}
