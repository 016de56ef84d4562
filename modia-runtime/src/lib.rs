//! Runtime of modia-rs: what `model!`-generated code implements and calls,
//! and what users simulate models with. The modeling language is described
//! in [`language`].
//!
//! # Layers
//!
//! The numerical modules depend only downwards, from the bottom:
//! `scalar` (the number type), `linalg` (LU and stage combinations),
//! `autodiff` (dual seeding, forward-mode VJPs, Jacobians of a model),
//! `nonlinear` (torn loops), `dense` (interpolants), `trajectory` (the
//! result of a solve), `solvers` (methods, the loop, step planning, and the
//! taped solve and backward sweep of the adjoint), `sensitivity`
//! (gradients by forward mode and by the adjoint), `train`. A unit test
//! reads the `crate::` paths of every source file and fails on an import
//! cycle through any of these layers. The contract between models and the
//! runtime (`model`, `slots`, `autodiff`, `error`) sits below them and is
//! mutually referential by design: a model's default VJP is autodiff's,
//! whose Jacobians take models.

// Lets generated code refer to `::modia_runtime` inside this crate too
// (the component library is written in the modeling language).
extern crate self as modia_runtime;

#[doc(hidden)]
pub mod __private;

pub mod ann;
mod autodiff;
pub mod dense;
pub mod error;
pub mod events;
pub mod files;
pub mod initial;
#[doc = include_str!("../../docs/language.md")]
pub mod language {}
pub mod library;
mod linalg;
mod math;
mod model;
mod nonlinear;
pub mod options;
pub mod parameters;
#[cfg(feature = "plot")]
pub mod plot;
pub mod scalar;
pub mod sensitivity;
pub mod simulation;
pub mod slots;
pub mod solution;
pub mod solvers;
pub mod structure;
mod sweep;
pub mod train;
pub mod trajectory;

#[cfg(test)]
mod test_models;

pub use error::{LossError, OptionsError, RequestError, SetupError, SimError};
pub use events::Events;
pub use model::{INIT_TOLERANCE, Model, ModelError};
pub use modia_macros::model;
pub use nonlinear::{NewtonStats, newton_stats, reset_newton_stats};
pub use options::{ErrorNorm, Options, Solver};
pub(crate) use options::{SaveAt, Tolerance};
pub use parameters::SavedParameters;
pub use scalar::Scalar;
pub use sensitivity::{
    CheckpointMse, Direction, FinalValue, Gradient, GradientError, Loss, Method,
    SensitivityProblem, TrajectorySensitivities, Wrt,
};
pub use simulation::Simulation;
pub use slots::{Constant, Slot, SlotShape, Slots, Weights};
pub use solution::Solution;
pub use solvers::solve;
pub use structure::{
    AliasInfo, BlockInfo, BlockKind, EquationInfo, SlotInfo, StateStart, Structure, UnitInfo,
};
pub use trajectory::{Event, Stats, Trajectory};

/// Dual-number types and traits used by generated code and by users.
pub use num_dual;

#[cfg(test)]
mod layering {
    use std::collections::{BTreeMap, BTreeSet};
    use std::path::Path;

    /// The top-level module a `crate::` path names, with the root's
    /// re-exports (`crate::Trajectory` is `trajectory`) resolved.
    fn module_of(
        name: &str,
        modules: &BTreeSet<String>,
        reexports: &BTreeMap<String, String>,
    ) -> Option<String> {
        if modules.contains(name) {
            Some(name.to_string())
        } else {
            reexports.get(name).cloned()
        }
    }

    /// The first identifiers of the paths after each `crate::` in `code`
    /// (`crate::{a, b::c}` gives `a` and `b`).
    fn crate_paths(code: &str) -> Vec<String> {
        let ident = |s: &str| -> String {
            s.trim_start()
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect()
        };
        let mut out = Vec::new();
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            if let Some(group) = rest.strip_prefix('{') {
                let (mut depth, mut start) = (0usize, 0usize);
                for (k, c) in group.char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' if depth == 0 => {
                            out.push(ident(&group[start..k]));
                            break;
                        }
                        '}' => depth -= 1,
                        ',' if depth == 0 => {
                            out.push(ident(&group[start..k]));
                            start = k + 1;
                        }
                        _ => {}
                    }
                }
            } else {
                out.push(ident(rest));
            }
        }
        out.retain(|s| !s.is_empty());
        out
    }

    /// Code without comments and without its test module (an inline
    /// `#[cfg(test)] mod … {`; `#[cfg(test)] mod name;` declarations stay).
    fn code_of(text: &str) -> String {
        let mut end = text.len();
        for (i, _) in text.match_indices("#[cfg(test)]") {
            let next = text[i..].lines().nth(1).unwrap_or("");
            if next.contains("mod ") && next.trim_end().ends_with('{') {
                end = i;
                break;
            }
        }
        let text = &text[..end];
        text.lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn top_level_modules_have_no_import_cycles() {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
        let lib_code = code_of(&lib);
        let modules: BTreeSet<String> = lib_code
            .lines()
            .filter_map(|l| {
                let l = l.trim();
                let l = l.strip_prefix("pub ").unwrap_or(l);
                l.strip_prefix("mod ")?
                    .strip_suffix(';')
                    .map(str::to_string)
            })
            .collect();
        let mut reexports = BTreeMap::new();
        for statement in lib_code.split(';') {
            let Some(path) = statement.trim().strip_prefix("pub use ") else {
                continue;
            };
            let module = path.split("::").next().unwrap().to_string();
            if !modules.contains(&module) {
                continue;
            }
            let names = match path.find('{') {
                Some(i) => path[i + 1..path.rfind('}').unwrap()].to_string(),
                None => path.rsplit("::").next().unwrap().to_string(),
            };
            for name in names.split(',') {
                let name = name.trim().rsplit("::").next().unwrap().trim().to_string();
                reexports.insert(name, module.clone());
            }
        }
        // Multi-line `pub use` groups (the gradient names).
        for (name, module) in [
            ("CheckpointMse", "sensitivity"),
            ("Gradient", "sensitivity"),
        ] {
            reexports
                .entry(name.to_string())
                .or_insert(module.to_string());
        }
        let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        let mut stack = vec![src.clone()];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    stack.push(path);
                    continue;
                }
                let rel = path.strip_prefix(&src).unwrap();
                let top = rel
                    .components()
                    .next()
                    .unwrap()
                    .as_os_str()
                    .to_string_lossy()
                    .trim_end_matches(".rs")
                    .to_string();
                if !modules.contains(&top) || top == "test_models" {
                    continue;
                }
                let code = code_of(&std::fs::read_to_string(&path).unwrap());
                for name in crate_paths(&code) {
                    if let Some(m) = module_of(&name, &modules, &reexports)
                        && m != top
                    {
                        edges.entry(top.clone()).or_default().insert(m);
                    }
                }
            }
        }
        // The layering the docs describe holds ...
        for (from, to) in [
            ("solvers", "sensitivity"),
            ("linalg", "solvers"),
            ("nonlinear", "solvers"),
            ("trajectory", "solvers"),
            ("autodiff", "sensitivity"),
            ("autodiff", "solvers"),
        ] {
            assert!(
                !edges.get(from).is_some_and(|e| e.contains(to)),
                "{from} imports {to}"
            );
        }
        assert!(edges["solvers"].contains("autodiff") && edges["sensitivity"].contains("solvers"));
        // ... and none of the numerical layers reaches itself. (The contract
        // modules model, slots and autodiff refer to each other: the
        // model's default VJP is autodiff's, whose Jacobians take models.)
        let layers = [
            "linalg",
            "dense",
            "nonlinear",
            "trajectory",
            "solvers",
            "sensitivity",
            "train",
        ];
        for start in layers
            .map(String::from)
            .iter()
            .filter(|m| edges.contains_key(*m))
        {
            let mut seen = BTreeSet::new();
            let mut todo: Vec<&String> = edges[start].iter().collect();
            while let Some(m) = todo.pop() {
                assert!(m != start, "import cycle through {start}: {edges:?}");
                if seen.insert(m.clone()) {
                    todo.extend(edges.get(m).into_iter().flatten());
                }
            }
        }
    }
}
