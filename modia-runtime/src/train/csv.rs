//! The CSV form of an experiment's measurements: a header
//! `time,<variable>,...` (names optionally double-quoted, as
//! [`crate::Solution::write_csv`] writes them, a quote inside a quoted name
//! doubled), optionally a row of units that starts with `"s"` (the unit of
//! time, which `write_csv` writes for a model with units; skipped), then
//! one row per sample, cells separated by commas with
//! optional surrounding whitespace, an empty cell for a missing sample;
//! blank lines may follow the last row.
//!
//! This module reads and writes the table only, and reports the errors of
//! its form (header, row lengths, cells that are not numbers) with
//! `file:line:field`; what the numbers must satisfy (finite, increasing
//! times) is checked by [`super::Experiment`] for data from files and from
//! code alike. So a file's errors of form, on any line, are reported before
//! those of its values.

use super::dataset::{DatasetError, Location};
use crate::files::write_atomic;
use std::io::Write;
use std::path::Path;

/// The line of the first sample (the header is line 1) of a file without
/// a row of units, and of a table made in code.
pub(super) const FIRST_SAMPLE_LINE: usize = 2;

/// The columns and rows of a CSV file of measurements, as written: no
/// value checked but that it is a number.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Table {
    /// The names of the columns after `time`.
    pub variables: Vec<String>,
    /// The first cell of every row.
    pub times: Vec<f64>,
    /// The other cells of every row, `None` where empty.
    pub samples: Vec<Vec<Option<f64>>>,
    /// The line of the first sample: sample `k` is on line `first_line + k`
    /// ([`FIRST_SAMPLE_LINE`], or one more after a row of units).
    pub first_line: usize,
}

/// Reads the table of the CSV file `path`.
pub(super) fn read(path: &Path) -> Result<Table, DatasetError> {
    let text = std::fs::read_to_string(path).map_err(|source| DatasetError::Read {
        path: path.to_owned(),
        source,
    })?;
    let at = |line: usize, column: usize| Location::File {
        path: path.to_owned(),
        line,
        column,
    };
    // A byte-order mark (as spreadsheet programs write) is not part of the header.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let lines: Vec<&str> = text.lines().collect();
    let header = match lines.first() {
        Some(line) if !line.trim().is_empty() => fields(line),
        _ => return Err(DatasetError::NoHeader { at: at(1, 1) }),
    };
    let names = header
        .iter()
        .enumerate()
        .map(|(c, field)| {
            unquote(field).ok_or_else(|| DatasetError::BadName {
                at: at(1, c + 1),
                reason: "a column name with an unmatched double quote",
            })
        })
        .collect::<Result<Vec<String>, _>>()?;
    if names[0] != "time" {
        return Err(DatasetError::FirstColumn {
            at: at(1, 1),
            found: names[0].clone(),
        });
    }
    let last = lines
        .iter()
        .rposition(|l| !l.trim().is_empty())
        .unwrap_or(0);
    // The units under the names, as `Solution::write_csv` writes them.
    let units_row = lines
        .get(1)
        .is_some_and(|line| fields(line)[0].trim() == "\"s\"");
    let first_line = FIRST_SAMPLE_LINE + usize::from(units_row);
    let mut table = Table {
        variables: names[1..].to_vec(),
        times: Vec::new(),
        samples: Vec::new(),
        first_line,
    };
    for (k, line) in lines[first_line - 1..=last].iter().enumerate() {
        let n = k + first_line;
        if line.trim().is_empty() {
            return Err(DatasetError::BlankLine { at: at(n, 1) });
        }
        let cells = fields(line);
        if cells.len() != names.len() {
            return Err(DatasetError::Count {
                at: at(n, cells.len().min(names.len()) + 1),
                found: cells.len(),
                what: "cells",
                expected: names.len(),
                of: "columns of the header",
            });
        }
        let number = |c: usize| -> Result<Option<f64>, DatasetError> {
            let text = cells[c].trim();
            if text.is_empty() {
                return Ok(None);
            }
            text.parse()
                .map(Some)
                .map_err(|_| DatasetError::NotANumber {
                    at: at(n, c + 1),
                    text: text.to_string(),
                })
        };
        let time = number(0)?.ok_or(DatasetError::MissingTime { at: at(n, 1) })?;
        table.times.push(time);
        table
            .samples
            .push((1..cells.len()).map(number).collect::<Result<_, _>>()?);
    }
    Ok(table)
}

/// Writes `times` and `samples` under the header `time,<variables>` to
/// `path` (atomically), in the form [`read`] reads: names quoted,
/// numbers in the shortest form that reads back to the same `f64`, an
/// empty cell for `None`.
pub(super) fn write(
    path: &Path,
    variables: &[String],
    times: &[f64],
    samples: &[Vec<Option<f64>>],
) -> Result<(), DatasetError> {
    write_atomic(path, |out| {
        let header: Vec<String> = std::iter::once("time")
            .chain(variables.iter().map(String::as_str))
            .map(|n| format!("\"{}\"", n.replace('"', "\"\"")))
            .collect();
        writeln!(out, "{}", header.join(","))?;
        for (t, row) in times.iter().zip(samples) {
            write!(out, "{t:?}")?;
            for value in row {
                match value {
                    Some(v) => write!(out, ",{v:?}")?,
                    None => write!(out, ",")?,
                }
            }
            writeln!(out)?;
        }
        Ok(())
    })
    .map_err(DatasetError::Write)
}

/// The fields of a line, split at the commas outside double quotes.
fn fields(line: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut start = 0;
    let mut quoted = false;
    for (i, c) in line.char_indices() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => {
                out.push(&line[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&line[start..]);
    out
}

/// A header field as a name: trimmed, and if double-quoted, unquoted with
/// `""` read as `"`; `None` for an unmatched quote.
fn unquote(field: &str) -> Option<String> {
    let field = field.trim();
    match field
        .strip_prefix('"')
        .and_then(|rest| rest.strip_suffix('"'))
    {
        Some(inner) if !inner.replace("\"\"", "").contains('"') => {
            Some(inner.replace("\"\"", "\""))
        }
        None if !field.contains('"') => Some(field.to_string()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::dataset::tests::{file, folder, message};

    /// The error of reading `text` as a CSV file `m.csv`, with the
    /// folder's path written `DIR`.
    fn error_of(test: &str, text: &str) -> String {
        let dir = folder(test);
        let err = read(&file(&dir, "m.csv", text)).unwrap_err();
        std::fs::remove_dir_all(&dir).unwrap();
        message(err, &dir)
    }

    #[test]
    fn reads_quoted_names_whitespace_gaps_and_trailing_blank_lines() {
        let dir = folder("csv-read");
        let text = "\u{feff}\"time\", \"der(x)\" ,C[3].v,\"a \"\"b\"\", c\"\r\n\
                    0, 1.5, ,-2e-3\r\n 0.25 ,inf,NaN,\n\n  \n";
        let table = read(&file(&dir, "m.csv", text)).unwrap();
        assert_eq!(table.variables, ["der(x)", "C[3].v", "a \"b\", c"]);
        assert_eq!(table.times, [0.0, 0.25]);
        assert_eq!(table.samples[0], [Some(1.5), None, Some(-2e-3)]);
        // Non-finite numbers are read; the experiment refuses them.
        assert_eq!(table.samples[1][0], Some(f64::INFINITY));
        assert!(table.samples[1][1].unwrap().is_nan());
        assert_eq!(table.samples[1][2], None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_row_of_units_under_the_names_is_skipped() {
        let dir = folder("csv-units");
        let text = "\"time\",\"C.v\",\"k\"\n\"s\",\"V\",\"\"\n0,1,2\n1,x,3\n";
        let err = read(&file(&dir, "m.csv", text)).unwrap_err();
        // The samples start on line 3.
        assert_eq!(message(err, &dir), "DIR/m.csv:4:2: `x` is not a number");
        let text = "\"time\",\"C.v\"\n\"s\",\"V\"\n0,1\n0.5,2\n";
        let table = read(&file(&dir, "m.csv", text)).unwrap();
        assert_eq!((table.times, table.first_line), (vec![0.0, 0.5], 3));
        assert_eq!(table.samples, [[Some(1.0)], [Some(2.0)]]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn writes_what_it_reads_bit_for_bit() {
        let dir = folder("csv-write");
        let path = dir.join("w.csv");
        let tiny = f64::from_bits(1); // the smallest subnormal
        let table = Table {
            variables: vec!["x".into(), "say \"hi\"".into()],
            times: vec![-0.0, 0.1, 1e300],
            samples: vec![
                vec![Some(0.1 + 0.2), None],
                vec![None, Some(tiny)],
                vec![Some(-1.0 / 3.0), Some(-0.0)],
            ],
            first_line: FIRST_SAMPLE_LINE,
        };
        write(&path, &table.variables, &table.times, &table.samples).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            "\"time\",\"x\",\"say \"\"hi\"\"\"\n\
             -0.0,0.30000000000000004,\n\
             0.1,,5e-324\n\
             1e300,-0.3333333333333333,-0.0\n"
        );
        let back = read(&path).unwrap();
        let bits = |t: &Table| -> Vec<Option<u64>> {
            let times = t.times.iter().map(|x| Some(x.to_bits()));
            let cells = t.samples.iter().flatten().map(|v| v.map(f64::to_bits));
            times.chain(cells).collect()
        };
        assert_eq!(back.variables, table.variables);
        assert_eq!(bits(&back), bits(&table));
        std::fs::remove_dir_all(&dir).unwrap();
        // A folder that does not exist is an error naming the file.
        let err = write(&path, &table.variables, &table.times, &table.samples).unwrap_err();
        assert!(
            err.to_string()
                .starts_with(&format!("cannot write {}: ", path.display())),
            "{err}"
        );
    }

    #[test]
    fn a_file_that_cannot_be_read_is_an_error_with_the_reason() {
        let path =
            std::env::temp_dir().join(format!("modia-csv-{}-absent.csv", std::process::id()));
        let err = read(&path).unwrap_err();
        assert!(
            matches!(&err, DatasetError::Read { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
        );
        let os = std::fs::read(&path).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!("{}: cannot read: {os}", path.display())
        );
        assert!(std::error::Error::source(&err).is_some());
    }

    #[test]
    fn errors_of_form_name_file_line_and_field() {
        let cases = [
            (
                "hdr-empty",
                "",
                "DIR/m.csv:1:1: no header: the first line must name the columns, `time,<variable>,...`",
            ),
            (
                "hdr-blank",
                "  \n0,1\n",
                "DIR/m.csv:1:1: no header: the first line must name the columns, `time,<variable>,...`",
            ),
            (
                "hdr-first",
                "t,x\n0,1\n",
                "DIR/m.csv:1:1: the first column is `t`; it must be `time`",
            ),
            (
                "hdr-quote",
                "time,\"x\n0,1\n",
                "DIR/m.csv:1:2: a column name with an unmatched double quote",
            ),
            (
                "hdr-inner",
                "time,a\"b\n0,1\n",
                "DIR/m.csv:1:2: a column name with an unmatched double quote",
            ),
            (
                "long-row",
                "time,x\n0,1\n0.5,1,5\n",
                "DIR/m.csv:3:3: 3 cells for 2 columns of the header",
            ),
            (
                "short-row",
                "time,x,y\n0,1\n",
                "DIR/m.csv:2:3: 2 cells for 3 columns of the header",
            ),
            (
                "text",
                "time,x\n0,1\n1,abc\n",
                "DIR/m.csv:3:2: `abc` is not a number",
            ),
            (
                "comma",
                "time,x\n0,\"1,5\"\n",
                "DIR/m.csv:2:2: `\"1,5\"` is not a number",
            ),
            (
                "time-empty",
                "time,x\n0,1\n ,2\n",
                "DIR/m.csv:3:1: no time: every row needs its time",
            ),
            (
                "time-text",
                "time,x\n0s,1\n",
                "DIR/m.csv:2:1: `0s` is not a number",
            ),
            (
                "blank",
                "time,x\n0,1\n\n1,2\n",
                "DIR/m.csv:3:1: a blank line between samples; only trailing blank lines are allowed",
            ),
        ];
        for (test, text, message) in cases {
            assert_eq!(error_of(test, text), message, "{text:?}");
        }
    }
}
