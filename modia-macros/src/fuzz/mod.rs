//! A seeded mutation fuzzer of the compiler, run as a normal test.
//!
//! The seeds are the project's own models: every `model! { .. }` block in
//! the integration and ui tests, the runtime's sources (its library) and
//! the vehicle experiment, read from the workspace when the test runs, and
//! the cases in `modia-macros/fuzz/corpus/*.model` (mutants that once
//! failed, kept as regressions). Case `k` of run `MODIA_FUZZ_SEED`
//! (default 0) mutates one seed one to three times (see [`mutate`]); the
//! first `MODIA_FUZZ_CASES` cases (default 5000) run.
//!
//! Every case must end in `Ok` with output that parses as a Rust file, or
//! in errors that are all spanned: at tokens of the input, except the
//! parser's errors at the end of the input ("unexpected end of input",
//! "expected `;`"), which stand at the macro invocation (the call site)
//! when the block itself ends too early. No case may panic, run
//! longer than [`DEADLINE`] or hold more than [`CEILING`] bytes of heap.

mod mutate;

use crate::budget::{self, Failure};
use mutate::{Node, Rng, mutate, nodes, text};
use proc_macro2::{TokenStream, TokenTree};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

/// The time one case may take before it counts as a hang.
const DEADLINE: Duration = Duration::from_secs(2);

/// The heap one case may hold.
const CEILING: usize = 256 << 20;

/// How a case ended, when it ended well.
#[derive(Debug, PartialEq, Eq)]
enum Verdict {
    /// Code that parses as Rust.
    Compiled,
    /// Spanned errors.
    Rejected,
}

/// Compiles `source` and checks the outcome; `Err` says what is wrong.
fn check(source: &str) -> Result<Verdict, String> {
    let tokens =
        TokenStream::from_str(source).map_err(|e| format!("a case must be tokens: {e}"))?;
    match crate::compile(tokens, "fuzz") {
        Ok(out) => match syn::parse2::<syn::File>(out) {
            Ok(_) => Ok(Verdict::Compiled),
            Err(e) => Err(format!("the output does not parse as Rust: {e}")),
        },
        Err(errors) => {
            for error in errors.iter().flat_map(|e| e.clone()) {
                let range = error.span().byte_range();
                let message = error.to_string();
                let at_end = range == (0..0)
                    && (message.starts_with("unexpected end of input")
                        || message.starts_with("expected"));
                if !at_end && (range.start >= range.end || range.end > source.len()) {
                    return Err(format!("an error without a span in the input: {message}"));
                }
            }
            Ok(Verdict::Rejected)
        }
    }
}

/// Runs [`check`] within the deadline and the ceiling; also returns the
/// time and the heap it took.
fn run_case(source: String) -> (Result<Verdict, String>, Duration, usize) {
    let outcome = budget::run(DEADLINE, CEILING, move || check(&source));
    let result = match outcome.result {
        Ok(result) => result,
        Err(Failure::Panicked(message)) => Err(format!("the compiler panicked: {message}")),
        Err(Failure::TimedOut) => Err(format!("no result within {DEADLINE:?}")),
        Err(Failure::OutOfMemory) => Err(format!("more than {CEILING} bytes of heap")),
    };
    (result, outcome.time, outcome.peak)
}

/// `source`, shortened to a readable length for a report.
fn excerpt(source: &str) -> String {
    match source.char_indices().nth(4000) {
        Some((end, _)) => format!("{} …", &source[..end]),
        None => source.to_owned(),
    }
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the crate is in the workspace")
        .to_path_buf()
}

/// The `.rs` files under `dir`, in name order.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|x| x == "rs") {
            out.push(path);
        }
    }
}

/// The bodies of the `model! { .. }` invocations in `tokens`.
fn model_bodies(tokens: TokenStream, out: &mut Vec<TokenStream>) {
    let trees: Vec<TokenTree> = tokens.into_iter().collect();
    for (k, tree) in trees.iter().enumerate() {
        match (tree, trees.get(k + 1), trees.get(k + 2)) {
            (TokenTree::Ident(i), Some(TokenTree::Punct(p)), Some(TokenTree::Group(g)))
                if i == "model" && p.as_char() == '!' =>
            {
                out.push(g.stream());
            }
            (TokenTree::Group(g), ..) => model_bodies(g.stream(), out),
            _ => {}
        }
    }
}

/// Every seed with its name: the project's models, then the corpus.
fn seeds() -> Vec<(String, Vec<Node>)> {
    let root = workspace();
    let mut files = Vec::new();
    for dir in ["tests/tests", "modia-runtime/src", "gbm-vehicle/src"] {
        rust_files(&root.join(dir), &mut files);
    }
    let mut seeds = Vec::new();
    for file in files {
        let source =
            std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        // `csv("..")` reads relative to the seed's package, not this one.
        let package = (file.ancestors())
            .find(|d| d.join("Cargo.toml").exists())
            .expect("a package");
        let source = source.replace("csv(\"", &format!("csv(\"{}/", package.display()));
        let tokens =
            TokenStream::from_str(&source).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let mut bodies = Vec::new();
        model_bodies(tokens, &mut bodies);
        let name = file
            .strip_prefix(&root)
            .unwrap_or(&file)
            .display()
            .to_string();
        for (k, body) in bodies.into_iter().enumerate() {
            seeds.push((format!("{name} #{}", k + 1), nodes(body)));
        }
    }
    for (name, source) in corpus() {
        let tokens = TokenStream::from_str(&source).unwrap_or_else(|e| panic!("{name}: {e}"));
        seeds.push((name, nodes(tokens)));
    }
    seeds
}

/// The cases of `modia-macros/fuzz/corpus`, by file name.
fn corpus() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "model"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let source =
                std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                source,
            )
        })
        .collect()
}

fn env_number(name: &str, default: u64) -> u64 {
    match std::env::var(name) {
        Ok(value) => value
            .parse()
            .unwrap_or_else(|_| panic!("{name}={value} is not a number")),
        Err(_) => default,
    }
}

#[test]
fn every_seed_compiles_or_fails_at_a_span() {
    let seeds = seeds();
    assert!(seeds.len() > 30, "{} seeds", seeds.len());
    for (name, nodes) in &seeds {
        let source = text(nodes);
        let verdict = run_case(source.clone())
            .0
            .unwrap_or_else(|problem| panic!("seed {name}: {problem}\n{}", excerpt(&source)));
        // The ui tests' models and the corpus's cases are wrong on purpose
        // (or ask another block for a definition, which compiles); every
        // other model compiles.
        let wrong = name.starts_with("tests/tests/ui/") || name.ends_with(".model");
        assert!(
            wrong || verdict == Verdict::Compiled,
            "seed {name}\n{source}"
        );
    }
}

#[test]
fn mutated_models_compile_or_fail_at_a_span() {
    let cases = env_number("MODIA_FUZZ_CASES", 5000);
    let run = env_number("MODIA_FUZZ_SEED", 0);
    let seeds = seeds();
    let (mut compiled, mut rejected, mut failures) = (0, 0, Vec::new());
    let (mut slowest, mut largest) = (Duration::ZERO, 0);
    for case in 0..cases {
        let mut rng = Rng::new(run, case);
        let (name, seed) = &seeds[rng.below(seeds.len())];
        let mut mutant = seed.clone();
        mutate(&mut mutant, &mut rng);
        let source = text(&mutant);
        let (result, time, peak) = run_case(source.clone());
        (slowest, largest) = (slowest.max(time), largest.max(peak));
        match result {
            Ok(Verdict::Compiled) => compiled += 1,
            Ok(Verdict::Rejected) => rejected += 1,
            Err(problem) => {
                let hung = problem.starts_with("no result") || problem.starts_with("more than");
                let source = excerpt(&source);
                failures.push(format!(
                    "case {case} of run {run}, from {name}: {problem}\n{source}"
                ));
                if hung || failures.len() == 20 {
                    break; // its thread is left behind
                }
            }
        }
    }
    eprintln!(
        "fuzz: {cases} cases of run {run}: {compiled} compiled, {rejected} rejected; the slowest took {slowest:?}, the largest {} kB",
        largest >> 10
    );
    assert!(
        failures.is_empty(),
        "{} failing cases:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}
