//! Every definition a block can use: its own models and connectors, and
//! those that other blocks delivered as imports, each under a key that is
//! unique across crates, with its references resolved to other entries.

use crate::diag::Errors;
use crate::symbolic::DerivativeRule;
use crate::syntax::{ModelBlock, ModelDef};
use proc_macro2::TokenStream;
use quote::ToTokens;
use std::collections::HashMap;
use syn::Path;

/// The definitions of one block and of its imports.
pub struct Library<'a> {
    /// All entries; the block's own come first, in source order.
    pub entries: Vec<Entry<'a>>,
    /// The block's `derivative` rules, for every model it compiles.
    pub derivatives: Vec<DerivativeRule>,
    /// Components whose modifications override constants of their type
    /// (`L: Line(N = 50)`): (entry, component name) → the entry of the
    /// type specialised to those values.
    specialised: HashMap<(usize, String), usize>,
    /// Each entry's references by the text of their path, for [`Library::resolve`].
    by_path: Vec<HashMap<String, usize>>,
}

/// A definition specialised to other values of its constants: the
/// definition as written parsed again with `overrides`.
pub struct Specialised {
    /// The key of the definition it specialises.
    origin: String,
    /// The constants' new values, by name.
    overrides: Vec<(String, i64)>,
    /// The specialised definition.
    def: ModelDef,
}

/// A specialisation still to parse: the key of the definition, the
/// constants, the definition as written.
type Missing = (String, Vec<(String, i64)>, TokenStream);

/// What a component asks for: its type (by entry) with other constants.
struct Request {
    from: usize,
    component: String,
    origin: usize,
    overrides: Vec<(String, i64)>,
}

/// The key of the `index`-th `extends` among the uses of types that
/// specialisation answers (component names never hold a `#`).
fn base_key(index: usize) -> String {
    format!("extends#{index}")
}

/// One definition.
pub struct Entry<'a> {
    /// Unique across crates: the definition's name and a hash of where and
    /// what it is.
    pub key: String,
    /// The definition.
    pub def: &'a ModelDef,
    /// Whether the block defines it (rather than an import).
    pub local: bool,
    /// Each reference of the definition (base or component type, by its
    /// path as written) and the entry it resolves to.
    pub refs: Vec<(&'a Path, usize)>,
}

/// Paths of a block that name models of other blocks which have not been
/// delivered yet: the block must be expanded through their callbacks first.
pub type Unresolved<'a> = Vec<&'a Path>;

impl<'a> Library<'a> {
    /// The library of `block`, whose call site is described by `site` (it
    /// makes the keys of local definitions unique), and the references that
    /// still need an import.
    pub fn build(
        block: &'a ModelBlock,
        site: &str,
        specialised: &'a [Specialised],
    ) -> syn::Result<(Library<'a>, Unresolved<'a>)> {
        let mut errors = Errors::default();
        let mut entries: Vec<Entry<'a>> = Vec::new();
        let mut by_key: HashMap<String, usize> = HashMap::new();
        let mut local_names: HashMap<String, usize> = HashMap::new();
        for def in &block.models {
            let name = def.name.to_string();
            if local_names.contains_key(&name) {
                errors.at(
                    def.name.span(),
                    format!("a model or connector named `{name}` is already defined in this block"),
                );
                continue;
            }
            crate::syntax::check(def, &mut errors);
            check_primitive_types(def, &mut errors);
            let key = local_key(def, site);
            local_names.insert(name, entries.len());
            by_key.insert(key.clone(), entries.len());
            entries.push(Entry {
                key,
                def,
                local: true,
                refs: Vec::new(),
            });
        }
        let mut scopes: Vec<(usize, &'a [(Path, syn::Ident)])> = Vec::new();
        for import in &block.imports {
            for keyed in &import.defs {
                let key = keyed.key.to_string();
                if by_key.contains_key(&key) {
                    continue;
                }
                by_key.insert(key.clone(), entries.len());
                scopes.push((entries.len(), &keyed.scope));
                entries.push(Entry {
                    key,
                    def: &keyed.def,
                    local: false,
                    refs: Vec::new(),
                });
            }
        }
        let imported: HashMap<String, usize> = block
            .imports
            .iter()
            .filter_map(|i| Some((path_key(&i.path), *by_key.get(&i.root.to_string())?)))
            .collect();
        let mut unresolved: Unresolved<'a> = Vec::new();
        for entry in entries.iter_mut().filter(|e| e.local) {
            for path in references(entry.def).filter(|p| !is_primitive(p)) {
                let local = path
                    .get_ident()
                    .and_then(|i| local_names.get(&i.to_string()).copied());
                match local.or_else(|| imported.get(&path_key(path)).copied()) {
                    Some(target) => entry.refs.push((path, target)),
                    None if !unresolved.iter().any(|p| path_key(p) == path_key(path)) => {
                        unresolved.push(path)
                    }
                    None => {}
                }
            }
        }
        for (k, scope) in scopes {
            for (path, key) in scope {
                match by_key.get(&key.to_string()) {
                    Some(&target) => entries[k].refs.push((path, target)),
                    None => errors.spanned(
                        path,
                        format!(
                            "the import of `{}` is incomplete: `{key}` is missing",
                            path_key(path)
                        ),
                    ),
                }
            }
        }
        let derivatives = super::resolve::derivative_rules(&block.derivatives, &mut errors);
        let by_path = entries.iter().map(paths_of).collect();
        let mut library = Library {
            entries,
            derivatives,
            specialised: HashMap::new(),
            by_path,
        };
        if unresolved.is_empty() {
            library.check_cycles(&mut errors);
        }
        errors.take()?;
        library.add_specialised(specialised, &mut errors);
        errors.finish((library, unresolved))
    }

    /// The definitions that the components of `block` need specialised to
    /// other values of their constants (also those that the specialised
    /// definitions need in turn), parsed.
    pub fn specialise(block: &ModelBlock, site: &str) -> syn::Result<Vec<Specialised>> {
        let mut done: Vec<Specialised> = Vec::new();
        loop {
            let mut errors = Errors::default();
            let (lib, unresolved) = Library::build(block, site, &done)?;
            if !unresolved.is_empty() {
                return Ok(done);
            }
            let missing: Vec<Missing> = lib
                .requests(&mut errors)
                .into_iter()
                .filter(|r| lib.find(&done, r).is_none())
                .map(|r| {
                    let origin = &lib.entries[r.origin];
                    (origin.key.clone(), r.overrides, origin.def.tokens.clone())
                })
                .collect();
            errors.take()?;
            if missing.is_empty() {
                return Ok(done);
            }
            for (origin, overrides, tokens) in missing {
                if done
                    .iter()
                    .any(|d| d.origin == origin && d.overrides == overrides)
                {
                    continue;
                }
                let def = crate::syntax::reparse(tokens, &overrides)?;
                done.push(Specialised {
                    origin,
                    overrides,
                    def,
                });
            }
        }
    }

    /// Every component, and every `extends`, whose modifications give
    /// constants of its type (`line: Line(N = 50)`, `extends Line(N = 50)`,
    /// or an array that a `size(..)` constant measures).
    fn requests(&self, errors: &mut Errors) -> Vec<Request> {
        let mut out = Vec::new();
        for (from, entry) in self.entries.iter().enumerate() {
            let uses = entry
                .def
                .components
                .iter()
                .map(|c| (&c.ty, &c.mods, c.name.to_string()))
                .chain(
                    (entry.def.extends.iter().enumerate())
                        .map(|(i, e)| (&e.base, &e.mods, base_key(i))),
                );
            for (ty, mods, key) in uses {
                if let Some(r) = self.request(from, ty, mods, key, errors) {
                    out.push(r);
                }
            }
        }
        out
    }

    /// The request of a use of the type `ty` in entry `from` with `mods`,
    /// if they change its constants.
    fn request(
        &self,
        from: usize,
        ty: &Path,
        mods: &[crate::syntax::Modification],
        key: String,
        errors: &mut Errors,
    ) -> Option<Request> {
        let origin = self.resolve(from, ty)?;
        let def = self.entries[origin].def;
        let mut given: Vec<(String, i64)> = Vec::new();
        let mut arrays: Vec<(String, &syn::Expr)> = Vec::new();
        for m in mods.iter().filter(|m| m.target.len() == 1) {
            let name = m.target[0].to_string();
            if def.consts.iter().any(|k| k.name == name) {
                match crate::syntax::arrays::const_value(self.entries[from].def, &m.value) {
                    Ok(v) => given.push((name, v)),
                    Err(e) => errors.push(e),
                }
            } else if matches!(m.value, syn::Expr::Array(_)) {
                arrays.push((name, &m.value));
            }
        }
        let mut overrides = crate::syntax::arrays::overridden_constants(def, &given, &arrays);
        if overrides.is_empty() {
            return None;
        }
        overrides.sort();
        Some(Request {
            from,
            component: key,
            origin,
            overrides,
        })
    }

    /// The specialisation among `done` that answers `r`.
    fn find(&self, done: &[Specialised], r: &Request) -> Option<usize> {
        let key = &self.entries[r.origin].key;
        done.iter()
            .position(|d| d.origin == *key && d.overrides == r.overrides)
    }

    /// Adds the specialised definitions as entries (with the references of
    /// the definitions they specialise) and points the components at them.
    fn add_specialised(&mut self, specialised: &'a [Specialised], errors: &mut Errors) {
        let first = self.entries.len();
        for d in specialised {
            let Some(origin) = self.entries[..first].iter().position(|e| e.key == d.origin) else {
                continue;
            };
            let shown: Vec<String> = d.overrides.iter().map(|(n, v)| format!("{n}{v}")).collect();
            let refs = self.entries[origin].refs.clone();
            self.by_path.push(self.by_path[origin].clone());
            self.entries.push(Entry {
                key: format!("{}_{}", d.origin, shown.join("_")),
                def: &d.def,
                local: false,
                refs,
            });
        }
        for r in self.requests(errors) {
            if let Some(j) = self.find(specialised, &r) {
                let k = first + j;
                self.specialised.insert((r.from, r.component), k);
            }
        }
    }

    /// The entry of the type of component `c` of entry `from`: its type,
    /// or the type specialised to the constants it gives.
    pub fn component_type(&self, from: usize, c: &crate::syntax::Component) -> Option<usize> {
        match self.specialised.get(&(from, c.name.to_string())) {
            Some(&k) => Some(k),
            None => self.resolve(from, &c.ty),
        }
    }

    /// The entry of the base of the `index`-th `extends` of entry `from`:
    /// `path`, or the base specialised to the constants it gives.
    pub fn base_type(&self, from: usize, index: usize, path: &Path) -> Option<usize> {
        match self.specialised.get(&(from, base_key(index))) {
            Some(&k) => Some(k),
            None => self.resolve(from, path),
        }
    }

    /// The library of a single definition that refers to no other model.
    #[cfg(test)]
    pub fn single(def: &'a ModelDef) -> Library<'a> {
        Library {
            entries: vec![Entry {
                key: def.name.to_string(),
                def,
                local: true,
                refs: Vec::new(),
            }],
            derivatives: Vec::new(),
            specialised: HashMap::new(),
            by_path: vec![HashMap::new()],
        }
    }

    /// The entry that `path`, written in entry `from`, refers to.
    pub fn resolve(&self, from: usize, path: &Path) -> Option<usize> {
        self.by_path[from].get(&path_key(path)).copied()
    }

    /// The entries that entry `k` depends on, transitively, with `k` last
    /// and every entry after the ones it uses.
    pub fn closure(&self, k: usize) -> Vec<usize> {
        fn visit(lib: &Library, k: usize, seen: &mut Vec<bool>, out: &mut Vec<usize>) {
            if std::mem::replace(&mut seen[k], true) {
                return;
            }
            for &(_, j) in &lib.entries[k].refs {
                visit(lib, j, seen, out);
            }
            out.push(k);
        }
        let mut seen = vec![false; self.entries.len()];
        let mut out = Vec::new();
        visit(self, k, &mut seen, &mut out);
        out
    }

    /// A model that extends or contains itself, directly or through others,
    /// is an error at the reference that closes the cycle.
    fn check_cycles(&self, errors: &mut Errors) {
        // 0 new, 1 on the stack, 2 done.
        let mut state = vec![0u8; self.entries.len()];
        let mut stack: Vec<usize> = Vec::new();
        for root in 0..self.entries.len() {
            self.dfs(root, &mut state, &mut stack, errors);
        }
    }

    fn dfs(&self, k: usize, state: &mut [u8], stack: &mut Vec<usize>, errors: &mut Errors) {
        if state[k] != 0 {
            return;
        }
        state[k] = 1;
        stack.push(k);
        for &(path, j) in &self.entries[k].refs {
            if state[j] == 1 {
                let start = stack.iter().position(|&s| s == j).expect("on the stack");
                let names: Vec<String> = stack[start..]
                    .iter()
                    .chain([&j])
                    .map(|&s| self.entries[s].def.name.to_string())
                    .collect();
                let how = if self.entries[k]
                    .def
                    .extends
                    .iter()
                    .any(|e| std::ptr::eq(&e.base, path))
                {
                    "extends"
                } else {
                    "contains"
                };
                errors.spanned(
                    path,
                    format!(
                        "model `{}` {how} itself: {}",
                        self.entries[j].def.name,
                        names.join(" → ")
                    ),
                );
            } else {
                self.dfs(j, state, stack, errors);
            }
        }
        stack.pop();
        state[k] = 2;
    }
}

/// The references of `entry` by the text of their path (the first of
/// equal paths, which all resolve alike).
fn paths_of(entry: &Entry) -> HashMap<String, usize> {
    let mut map = HashMap::new();
    for (path, k) in &entry.refs {
        map.entry(path_key(path)).or_insert(*k);
    }
    map
}

/// The model references of a definition: its bases and component types.
fn references(def: &ModelDef) -> impl Iterator<Item = &Path> {
    def.extends
        .iter()
        .map(|e| &e.base)
        .chain(def.components.iter().map(|c| &c.ty))
        .chain(
            def.extends
                .iter()
                .flat_map(|e| e.replaces.iter().map(|c| &c.ty)),
        )
}

/// Rust's primitive types, which a model may not use as a component or base.
const PRIMITIVE_TYPES: [&str; 18] = [
    "f32", "f64", "i8", "i16", "i32", "i64", "i128", "isize", "u8", "u16", "u32", "u64", "u128",
    "usize", "bool", "char", "str", "String",
];

fn is_primitive(path: &Path) -> bool {
    path.get_ident()
        .is_some_and(|i| PRIMITIVE_TYPES.contains(&i.to_string().as_str()))
}

/// A primitive type as a component's type or a base is an error that says
/// what a component and a variable are.
fn check_primitive_types(def: &ModelDef, errors: &mut Errors) {
    for c in def.components.iter().filter(|c| is_primitive(&c.ty)) {
        errors.spanned(
            &c.ty,
            format!(
                "`{}` is not a model: a component's type is a model or connector (`R: Resistor;`); a variable is declared with `var {};` and is a scalar of the model's number type",
                path_key(&c.ty),
                c.name
            ),
        );
    }
    for e in def.extends.iter().filter(|e| is_primitive(&e.base)) {
        errors.spanned(
            &e.base,
            format!(
                "`{}` is not a model: `extends` takes a model whose declarations and equations this model inherits",
                path_key(&e.base)
            ),
        );
    }
}

/// A path as text, to compare references: `a :: b :: C`.
pub fn path_key(path: &Path) -> String {
    path.to_token_stream().to_string()
}

/// `Name_` and a hash of the block's site and the definition's tokens.
fn local_key(def: &ModelDef, site: &str) -> String {
    // FNV-1a: stable across compiler versions, unlike `DefaultHasher`.
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let text = format!("{site}\n{}", def.tokens);
    for byte in text.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{}_{hash:016x}", def.name)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(src: &str) -> ModelBlock {
        syn::parse_str(src).unwrap()
    }

    #[test]
    fn local_names_resolve_and_other_paths_wait_for_imports() {
        let b = block(
            "connector Pin { potential v; flow i; }
             model R { p: Pin; q: lib::Pin; extends other::Base; }",
        );
        let (lib, unresolved) = Library::build(&b, "site", &[]).unwrap();
        assert_eq!(lib.entries.len(), 2);
        assert!(lib.entries[0].key.starts_with("Pin_"));
        let paths: Vec<String> = unresolved.iter().map(|p| path_key(p)).collect();
        assert_eq!(paths, ["other :: Base", "lib :: Pin"]);
        let pin: Path = syn::parse_str("Pin").unwrap();
        assert_eq!(lib.resolve(1, &pin), Some(0));
        assert_eq!(lib.closure(1), vec![0, 1]);
    }

    #[test]
    fn keys_differ_by_site_and_definition() {
        let b = block("model A { var x; } model B { var x; }");
        let (one, _) = Library::build(&b, "a.rs:1:1", &[]).unwrap();
        let (two, _) = Library::build(&b, "a.rs:9:1", &[]).unwrap();
        assert_ne!(one.entries[0].key, two.entries[0].key);
        assert_ne!(one.entries[0].key, one.entries[1].key);
    }

    #[test]
    fn cycles_of_extends_and_containment_are_named() {
        let b = block("model A { extends B; } model B { extends C; } model C { a: A; }");
        let Err(err) = Library::build(&b, "s", &[]) else {
            panic!("a cycle")
        };
        assert!(
            err.to_string()
                .contains("model `A` contains itself: A → B → C → A"),
            "{err}"
        );
        let b = block("model A { extends A; }");
        let Err(err) = Library::build(&b, "s", &[]) else {
            panic!("a cycle")
        };
        assert!(
            err.to_string().contains("model `A` extends itself: A → A"),
            "{err}"
        );
    }

    #[test]
    fn imports_resolve_by_path_and_carry_their_scopes() {
        let b = block(
            "@import [lib::R] => R_1 {
                 def Pin_2 [] connector Pin { potential v; flow i; }
                 def R_1 [(Pin) => Pin_2] model R { p: Pin; }
             }
             model Top { r: lib::R; }",
        );
        let (lib, unresolved) = Library::build(&b, "s", &[]).unwrap();
        assert!(unresolved.is_empty());
        let r: Path = syn::parse_str("lib::R").unwrap();
        let k = lib.resolve(0, &r).unwrap();
        assert_eq!(lib.entries[k].key, "R_1");
        let pin: Path = syn::parse_str("Pin").unwrap();
        assert_eq!(lib.entries[lib.resolve(k, &pin).unwrap()].key, "Pin_2");
    }

    #[test]
    fn derivative_rules_are_checked_and_lowered() {
        let b = block(
            "model M { var x; equations { der(x) = -x; } }
             derivative my::f(a, b) = [2 * a, cos(b)];",
        );
        let (lib, _) = Library::build(&b, "site", &[]).unwrap();
        assert_eq!(lib.derivatives.len(), 1);
        use crate::symbolic::{BinOp, Expr, Func};
        assert_eq!(
            lib.derivatives[0].partials,
            [
                Expr::bin(BinOp::Mul, Expr::Const(2.0), Expr::Var(0)),
                Expr::Call(Func::Cos, vec![Expr::Var(1)])
            ]
        );
        let messages = |src: &str| -> Vec<String> {
            let b = block(src);
            match Library::build(&b, "site", &[]) {
                Ok(_) => Vec::new(),
                Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
            }
        };
        let msgs = messages(
            "derivative sin(a) = [cos(a)];
             derivative f(a) = [1];
             derivative f(a) = [2];
             derivative g(a, b) = [1, 2, 3];
             derivative h(a) = [a * z];
             derivative k(a, a) = [1, 1];",
        );
        assert_eq!(msgs.len(), 5, "{msgs:?}");
        assert!(msgs[0].contains("`sin` is a built-in function"), "{msgs:?}");
        assert!(msgs[1].contains("a derivative rule for `f` is already declared"));
        assert!(
            msgs[2].contains("`g` takes 2 arguments, so its rule needs 2 partial derivatives")
                && msgs[2].contains("but 3 are given"),
            "{msgs:?}"
        );
        assert!(
            msgs[3].contains("unknown identifier `z` in the derivative rule of `h`"),
            "{msgs:?}"
        );
        assert!(
            msgs[4].contains("the argument `a` is named twice"),
            "{msgs:?}"
        );
    }
}
