//! `csv("file")`: an array literal read from a file at build time, where
//! a parameter's value or a modification stands (`param table[n, 2] =
//! csv("data/input.csv")`, `CombiTimeTable(table = csv("drive.csv"))`).
//!
//! The file holds one row per line, its numbers separated by commas,
//! semicolons, tabs or spaces; blank lines and lines starting with `#` are
//! skipped, and so is a first line that is not all numbers (a header). A
//! relative path starts at the package's directory (`CARGO_MANIFEST_DIR`),
//! as `include_str!` does from its file; every file read is recorded, so
//! that the generated code includes it and cargo builds again when it
//! changes.

use super::super::ast::ModelDef;
use crate::diag::Errors;
use proc_macro2::Span;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use syn::visit_mut::VisitMut;
use syn::{Expr, LitStr};

thread_local! {
    /// The files read since [`take_read_files`] last ran.
    static READ: RefCell<Vec<PathBuf>> = const { RefCell::new(Vec::new()) };
}

/// The files read since the last call, each once, emptying the record.
pub fn take_read_files() -> Vec<PathBuf> {
    READ.with(|r| {
        let mut files = std::mem::take(&mut *r.borrow_mut());
        files.sort();
        files.dedup();
        files
    })
}

/// Replaces every `csv("file")` in `def`'s parameter values and
/// modifications by the literal of the file's numbers.
pub fn expand_files(def: &mut ModelDef, errors: &mut Errors) {
    let mut reader = Reader { errors };
    for p in &mut def.params {
        reader.visit_expr_mut(&mut p.default);
    }
    for c in &mut def.components {
        for m in &mut c.mods {
            reader.visit_expr_mut(&mut m.value);
        }
    }
}

/// The visitor that reads the files, reporting errors at their calls.
struct Reader<'a> {
    errors: &'a mut Errors,
}

impl VisitMut for Reader<'_> {
    fn visit_expr_mut(&mut self, e: &mut Expr) {
        let Expr::Call(c) = e else {
            return syn::visit_mut::visit_expr_mut(self, e);
        };
        if !super::consts::call_is(c, "csv") {
            return syn::visit_mut::visit_expr_mut(self, e);
        }
        let path = match c.args.iter().collect::<Vec<_>>()[..] {
            [
                Expr::Lit(syn::ExprLit {
                    lit: syn::Lit::Str(s),
                    ..
                }),
            ] => s.clone(),
            _ => {
                self.errors.spanned(
                    &*e,
                    "`csv` takes one string, the file's path: `csv(\"data/input.csv\")`",
                );
                return;
            }
        };
        match read(&path) {
            Ok(literal) => *e = literal,
            Err(message) => self.errors.at(path.span(), message),
        }
    }
}

/// The literal of the numbers in the file `path` names.
fn read(path: &LitStr) -> Result<Expr, String> {
    let written = path.value();
    let full = resolve(Path::new(&written));
    let text = std::fs::read_to_string(&full)
        .map_err(|e| format!("cannot read the table `{}`: {e}", full.display()))?;
    let rows = parse(&text).map_err(|e| format!("in the table `{}`: {e}", full.display()))?;
    READ.with(|r| r.borrow_mut().push(full));
    Ok(literal(&rows, path.span()))
}

/// `path` from the package's directory, unless it is absolute.
fn resolve(path: &Path) -> PathBuf {
    match std::env::var_os("CARGO_MANIFEST_DIR") {
        Some(dir) if path.is_relative() => Path::new(&dir).join(path),
        _ => path.to_path_buf(),
    }
}

/// The rows of numbers of a table file; every row as long as the first.
pub fn parse(text: &str) -> Result<Vec<Vec<f64>>, String> {
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut first_line = true;
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line
            .split([',', ';', '\t', ' '])
            .map(str::trim)
            .filter(|f| !f.is_empty())
            .collect();
        let numbers: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
        let header = std::mem::replace(&mut first_line, false);
        match numbers {
            Ok(row) => {
                if let Some(bad) = row.iter().find(|v| !v.is_finite()) {
                    return Err(format!("line {}: the value {bad} is not finite", k + 1));
                }
                if let Some(first) = rows.first()
                    && first.len() != row.len()
                {
                    return Err(format!(
                        "line {} has {} values, the first row {}",
                        k + 1,
                        row.len(),
                        first.len()
                    ));
                }
                rows.push(row);
            }
            Err(_) if header => {}
            Err(_) => {
                let bad = fields.iter().find(|f| f.parse::<f64>().is_err());
                return Err(format!(
                    "line {}: `{}` is not a number",
                    k + 1,
                    bad.copied().unwrap_or_default()
                ));
            }
        }
    }
    if rows.is_empty() {
        return Err("it holds no rows of numbers".to_owned());
    }
    Ok(rows)
}

/// `[[a, b], [c, d]]` of `rows`, at `span`.
fn literal(rows: &[Vec<f64>], span: Span) -> Expr {
    let number = |v: f64| -> Expr {
        // `{:?}` is the shortest text that reads back as the same f64.
        let lit = syn::LitFloat::new(&format!("{:?}", v.abs()), span);
        let positive: Expr = syn::parse_quote_spanned!(span=> #lit);
        if v.is_sign_negative() && v != 0.0 {
            syn::parse_quote_spanned!(span=> -#positive)
        } else {
            positive
        }
    };
    let rows = rows.iter().map(|row| {
        let values = row.iter().map(|&v| number(v));
        quote::quote_spanned!(span=> [#(#values),*])
    });
    syn::parse_quote_spanned!(span=> [#(#rows),*])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_rows_with_any_separator_a_header_and_comments() {
        let text = "time, u1, u2\n# the drive\n0, 0.5, -1\n\n1.5;2e-3;4\n3\t4 5\n";
        assert_eq!(
            parse(text).unwrap(),
            [
                vec![0.0, 0.5, -1.0],
                vec![1.5, 2e-3, 4.0],
                vec![3.0, 4.0, 5.0]
            ]
        );
    }

    #[test]
    fn names_the_line_of_a_bad_row() {
        assert_eq!(
            parse("0, 1\n1, 2, 3\n").unwrap_err(),
            "line 2 has 3 values, the first row 2"
        );
        assert_eq!(
            parse("t, y\n0, 1\n1, x\n").unwrap_err(),
            "line 3: `x` is not a number"
        );
        assert_eq!(
            parse("# only a comment\n").unwrap_err(),
            "it holds no rows of numbers"
        );
        assert_eq!(
            parse("0, inf\n").unwrap_err(),
            "line 1: the value inf is not finite"
        );
    }

    #[test]
    fn a_missing_file_is_named_with_its_full_path() {
        let err = read(&LitStr::new("no/such/table.csv", Span::call_site())).unwrap_err();
        let full = resolve(Path::new("no/such/table.csv"));
        assert!(
            err.starts_with(&format!("cannot read the table `{}`: ", full.display())),
            "{err}"
        );
        assert!(full.is_absolute());
    }

    #[test]
    fn the_literal_keeps_every_value_exactly() {
        let rows = vec![vec![0.0, -1.25], vec![0.1, 1e-300]];
        let e = literal(&rows, Span::call_site());
        assert_eq!(super::super::consts::literal_shape(&e), [2, 2]);
        let text = quote::ToTokens::to_token_stream(&e).to_string();
        assert_eq!(text, "[[0.0 , - 1.25] , [0.1 , 1e-300]]");
    }
}
