//! The `model!` macro of modia-rs: an acausal-model compiler that runs while
//! `cargo build` does.
//!
//! This file only wires the entry point; each pass is a plain function over
//! data, unit-tested without the macro:
//!
//! 1. [`syntax`]: tokens → model AST (`syn::Parse`);
//! 2. [`flatten`]: name resolution and checks → a flat system of scalar
//!    equations over indexed variables and parameters, whose units
//!    [`dimensions`] checks;
//! 3. [`structure`]: incidence, maximum matching (Hopcroft–Karp), BLT
//!    (Tarjan), symbolic solution of each block;
//! 4. [`codegen`]: a type implementing `modia_runtime::Model`, with
//!    straight-line `derivatives` and `observe` generic over the scalar.

use proc_macro::TokenStream;

#[cfg(test)]
mod budget;
mod codegen;
mod diag;
mod dimensions;
mod flatten;
#[cfg(test)]
mod fuzz;
#[cfg(test)]
mod limits;
mod reroll;
mod slots;
mod stack;
mod structure;
mod symbolic;
mod syntax;

/// Compiles acausal models into types that implement `modia_runtime::Model`.
///
/// The language is described, construct by construct and with runnable
/// examples, in `docs/language.md` of the repository, which is also the
/// `modia_runtime::language` module of the runtime's documentation.
///
/// # Expressions
///
/// Numbers, names, `+ - * /`, `^` (a power, binding tighter than `*`, `/`
/// and unary minus as in Modelica: `R * i^2` is `R·i²`, `-x^2` is `-(x²)`;
/// `a ^ b ^ c` must be parenthesized), the built-in functions (`sin`, `cos`,
/// `tan`, `asin`, `acos`, `atan`, `atan2`, `sinh`, `cosh`, `tanh`, `exp`,
/// `log` or `ln` for the natural logarithm, `sqrt`, `abs`, `sign`, `floor`,
/// `ceil`, `min`, `max`, `pow`, `powi`; `floor` and `ceil` of variables make
/// events), user functions, `if c { a } else { b }` and `der(..)`. `der()` of an expression is differentiated symbolically:
/// `der(m * v) = F` is `der(m)·v + m·der(v) = F`.
///
/// # Varying a base model equation by equation
///
/// A derived model (`extends Base(modifications);`) inherits the base's
/// declarations and equations. Equations named with `#[name(..)]` can then
/// be changed without copying the others:
///
/// ```text
/// model Vehicle { ... equations { #[name(load_f)] f_Fz = ...; #[name(load_r)] f_Rz = ...; } }
///
/// model Quadratic {
///     extends Vehicle;
///     equations { #[replaces(drag)] f_d = c * v * abs(v); }  // restated, in place
/// }
/// model Frictionless {
///     extends Vehicle;
///     remove drag;                                            // dropped
///     equations { f_d = 0; }
/// }
/// model GreyBox {
///     extends Vehicle;
///     #[replace_with_ann(fxz, inputs = [h, m, g])]            // tagged, not restated
///     tag load_f, load_r;
/// }
/// ```
///
/// `#[replace_with_ann(..)] tag a, b;` attaches the attribute to the named
/// inherited equations exactly as if it had been written on each of them
/// in the base, so a grey-box variant derives from an untagged base and its
/// `Physics` slot is the base bit for bit. Several `tag` items may tag one
/// slot; the tags are inherited by models that extend the variant, and an
/// equation that a further derived model replaces loses them with it. Only
/// `#[replace_with_ann]` can be attached this way. Replacing, removing or
/// tagging a name that the model does not inherit is a compile error at
/// that name, listing the names it does inherit.
///
/// # Derivative rules of user functions
///
/// An equation may call a user's Rust function `fn f<T: Scalar>(a: T, ..) -> T`.
/// Index reduction differentiates the constraints of a higher-index model
/// symbolically, which it can do through a user function only with the
/// function's partial derivatives, declared by a `derivative` item of the
/// block, next to its models:
///
/// ```text
/// fn len<T: Scalar>(x: T, y: T) -> T { (x * x + y * y).sqrt() }
///
/// model! {
///     model Pendulum { ... equations { ...; len(x, y) = L; } }
///
///     derivative len(x, y) = [x / len(x, y), y / len(x, y)];
/// }
/// ```
///
/// `derivative f(a, b) = [∂f/∂a, ∂f/∂b];` names the function as models
/// call it (a name or a path such as `my::f`), its arguments, and in
/// brackets one partial derivative per argument, in order, each an
/// expression of the arguments only (no parameters, variables, `time` or
/// `der`). Index reduction applies the chain rule, `d f(u, v)/dt =
/// ∂f/∂a(u, v)·u' + ∂f/∂b(u, v)·v'`; the partials may call user functions
/// themselves (including `f`), which need rules of their own only where
/// a further derivative goes through them. A rule applies to every model
/// of its block that calls `f`, including components that other blocks
/// deliver; it is not exported with a model, so a block that simulates a
/// model of another block that needs it declares the rule again. It is a
/// compile error at the rule to give a number of partials other than the
/// number of arguments, to declare a rule for a built-in function (whose
/// derivative is known) or to declare two rules for one function; a
/// constraint that must be differentiated through a function without a
/// rule is a compile error at the equation.
///
/// # Reuse across blocks and crates
///
/// Models and
/// connectors of one block are used by other blocks and other crates
/// through their Rust path (`R: my_crate::circuits::Resistor;`, or after a
/// `use`): every definition also expands to a hidden callback macro under
/// its own name that hands its definition to the block that needs it. The
/// module `flatten::export` describes the protocol. User functions called
/// by a model that other crates reuse should be written by absolute path.
#[proc_macro]
pub fn model(input: TokenStream) -> TokenStream {
    match compile(input.into(), &call_site()) {
        Ok(tokens) => tokens.into(),
        Err(errors) => errors.to_compile_error().into(),
    }
}

/// The whole compiler as a plain function of the block's tokens, which
/// tests call without the macro: the generated items, or every error found,
/// each at its span. `site` makes the keys of the block's definitions
/// unique across crates (the macro passes where it is invoked).
pub(crate) fn compile(
    input: proc_macro2::TokenStream,
    site: &str,
) -> Result<proc_macro2::TokenStream, diag::Errors> {
    // The block's trees are parsed, compiled and dropped on this stack.
    stack::entry(|| {
        syntax::arrays::take_read_files();
        let tokens = syn::parse2::<syntax::ModelBlock>(input.clone())
            .and_then(|block| compile_block(&block, &input, site))
            .map_err(|err| diag::Errors::from(element_names(err)))?;
        // The tables read with `csv(..)`: included, so that cargo builds
        // the block again when one changes.
        let files = syntax::arrays::take_read_files();
        let files = files.iter().map(|f| f.to_string_lossy().into_owned());
        Ok(quote::quote! { #tokens #(const _: &[u8] = include_bytes!(#files);)* })
    })
}

/// Whether `path` can name the callback macro of a definition in another
/// block: plain segments, and no `Self`, nor `self`, `super` or `crate` at
/// its end.
fn names_a_macro(path: &syn::Path) -> bool {
    let n = path.segments.len();
    path.segments.iter().enumerate().all(|(k, s)| {
        let keyword = ["self", "super", "crate"].iter().any(|w| s.ident == w);
        s.arguments.is_none() && s.ident != "Self" && !(keyword && k + 1 == n)
    })
}

/// `err` with the names of array elements in Modelica form (`x[3]`, not
/// the compiler's `x__3`); the errors that name none are left as they are.
fn element_names(err: syn::Error) -> syn::Error {
    let mut errors = diag::Errors::default();
    for e in err {
        let text = e.to_string();
        if syntax::arrays::has_mangled(&text) {
            errors.at(e.span(), syntax::arrays::demangle(&text));
        } else {
            errors.push(e);
        }
    }
    errors.take().expect_err("at least one error")
}

/// Where this invocation stands, which makes the keys of its definitions
/// unique across crates.
fn call_site() -> String {
    let span = proc_macro::Span::call_site();
    format!("{}:{}:{}", span.file(), span.line(), span.column())
}

/// Causalizes a flat model, places its slots and generates its code.
fn compile_flat(flat: &flatten::FlatModel) -> syn::Result<proc_macro2::TokenStream> {
    let mut timer = PassTimer::new(&flat.name);
    let tags = slots::collect_tags(flat)?;
    let causal = structure::causalize(flat, &slots::units(flat, &tags))?;
    timer.pass("causalize");
    let flat = causal.reduced.as_ref().unwrap_or(flat);
    let slots = slots::analyze(flat, &causal, &tags)?;
    let steps = slots::schedule(&causal, &slots);
    timer.pass("slots");
    let starts = structure::initial_starts(flat, &causal)?;
    let tokens = codegen::generate(flat, &causal, &slots, &steps, &starts);
    timer.pass("codegen");
    tokens
}

/// With `MODIA_TIME_PASSES` set in the environment of the build, prints the
/// time of each pass of each model to stderr (`tests/bench/rc_ladder.sh`
/// uses it); otherwise does nothing.
struct PassTimer {
    model: Option<String>,
    last: std::time::Instant,
}

impl PassTimer {
    fn new(model: &syn::Ident) -> PassTimer {
        PassTimer {
            model: std::env::var_os("MODIA_TIME_PASSES").map(|_| model.to_string()),
            last: std::time::Instant::now(),
        }
    }

    fn pass(&mut self, pass: &str) {
        if let Some(model) = &self.model {
            let now = std::time::Instant::now();
            eprintln!(
                "modia: {model}: {pass} {:.3} s",
                (now - self.last).as_secs_f64()
            );
            self.last = now;
        }
    }
}

/// Rejects equations whose generated code would nest deeper than rustc's
/// stack allows (rustc would crash on it).
fn check_nesting(flat: &flatten::FlatModel) -> syn::Result<()> {
    let mut errors = diag::Errors::default();
    for eq in &flat.equations {
        let nesting = symbolic::rustc_nesting(&eq.lhs).max(symbolic::rustc_nesting(&eq.rhs));
        if nesting > symbolic::RUSTC_NESTING {
            errors.spanned(
                &eq.tokens,
                format!(
                    "this equation nests too deep for rustc to compile its code: {nesting} levels, where rustc's stack holds {} (an `if` or an operator in parentheses counts 5, a function call 1); give parts of it variables of their own",
                    symbolic::RUSTC_NESTING
                ),
            );
        }
    }
    errors.take()
}

/// Compiles entry `k` without its aliases. A structural error is reported
/// on the model as written (before alias elimination), in the modeler's terms.
/// Also the single-name user functions it calls, with their arities.
fn compile_model(
    library: &flatten::Library,
    k: usize,
) -> syn::Result<(proc_macro2::TokenStream, Vec<(syn::Ident, usize)>)> {
    let mut timer = PassTimer::new(&library.entries[k].def.name);
    let flat = flatten::lower_events(flatten::flatten_entry(library, k)?)?;
    let calls = codegen::misspelt::user_calls(&flat);
    check_nesting(&flat)?;
    timer.pass("flatten");
    let flat = flatten::eliminate_aliases(flat);
    timer.pass("aliases");
    let tokens = compile_flat(&flat).map_err(|err| {
        let as_written = flatten::flatten_entry(library, k).and_then(|f| {
            let f = flatten::lower_events(f)?;
            let tags = slots::collect_tags(&f)?;
            structure::causalize(&f, &slots::units(&f, &tags))
        });
        match as_written {
            Err(as_written) => as_written,
            Ok(_) => err,
        }
    })?;
    Ok((tokens, calls))
}

/// Compiles every definition of a block, or first asks the callback of a
/// model of another block for its definition; the errors of all models are
/// reported together, each once.
fn compile_block(
    block: &syntax::ModelBlock,
    input: &proc_macro2::TokenStream,
    site: &str,
) -> syn::Result<proc_macro2::TokenStream> {
    let specialised = flatten::Library::specialise(block, site)?;
    let (library, unresolved) = flatten::Library::build(block, site, &specialised)?;
    let mut errors = diag::Errors::default();
    for path in unresolved.iter().filter(|p| !names_a_macro(p)) {
        let shown = quote::ToTokens::to_token_stream(path)
            .to_string()
            .replace(' ', "");
        errors.spanned(
            path,
            format!("`{shown}` does not name a model or connector: use its name or its path"),
        );
    }
    errors.take()?;
    if let Some(path) = unresolved.first() {
        return Ok(flatten::callback_call(path, input.clone()));
    }
    let mut seen = std::collections::HashSet::new();
    let mut out = proc_macro2::TokenStream::new();
    let mut calls: Vec<(syn::Ident, usize)> = Vec::new();
    for k in (0..library.entries.len()).filter(|&k| library.entries[k].local) {
        out.extend(flatten::exports(&library, k));
        let result = if flatten::is_simulated(&library, k) {
            compile_model(&library, k).map(|(tokens, called)| {
                for (name, arity) in called {
                    if !calls.iter().any(|(c, _)| *c == name) {
                        calls.push((name, arity));
                    }
                }
                tokens
            })
        } else {
            flatten::flatten_entry(&library, k).map(|_| flatten::component_type(&library, k))
        };
        match result {
            Ok(tokens) => out.extend(tokens),
            // A component's errors show again in every model that uses it.
            Err(err) => err
                .into_iter()
                .filter(|e| seen.insert((format!("{:?}", e.span()), e.to_string())))
                .for_each(|e| errors.push(e)),
        }
    }
    out.extend(codegen::misspelt::stand_ins(&calls, site));
    errors.finish(out)
}
