//! Runs: statements of one shape whose every position is an affine
//! function of a counter.

use super::Row;
use std::collections::HashMap;

/// Statements `rows` (indices into the caller's list) of one shape, in the
/// order of a counter `c = 0..rows.len()`: place `j` of the statement at
/// `c` is at `start[j] + stride[j] · c`, in the same array for every `c`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Run {
    /// The statements, in counter order.
    pub rows: Vec<usize>,
    /// The position of each place at `c = 0`.
    pub start: Vec<usize>,
    /// How far each place moves per step of the counter.
    pub stride: Vec<isize>,
}

impl Run {
    /// The same statements counted the other way round.
    pub fn reversed(&self) -> Run {
        let last = self.rows.len() as isize - 1;
        Run {
            rows: self.rows.iter().rev().copied().collect(),
            start: (self.start.iter().zip(&self.stride))
                .map(|(&s, &d)| (s as isize + d * last) as usize)
                .collect(),
            stride: self.stride.iter().map(|d| -d).collect(),
        }
    }
}

/// The runs of at least `min_len` statements among `rows`: rows of one key
/// sorted by the position they write, cut where a position stops moving by
/// a constant stride. A row belongs to at most one run; rows in no run stay
/// single statements.
pub fn runs(rows: &[Row], min_len: usize) -> Vec<Run> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut by_key: HashMap<(&str, usize), usize> = HashMap::new();
    for (r, row) in rows.iter().enumerate() {
        let key = (row.key.as_str(), row.places.len());
        let g = *by_key.entry(key).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[g].push(r);
    }
    let mut found = Vec::new();
    for mut group in groups {
        if group.len() < min_len {
            continue;
        }
        group.sort_by_key(|&r| rows[r].places[0].pos);
        let mut current: Vec<usize> = Vec::new();
        for r in group {
            if !extends(rows, &current, r) {
                close(rows, std::mem::take(&mut current), min_len, &mut found);
            }
            current.push(r);
        }
        close(rows, current, min_len, &mut found);
    }
    found
}

/// Whether row `r` continues the run `current` (its places in the same
/// arrays, each one stride further).
fn extends(rows: &[Row], current: &[usize], r: usize) -> bool {
    let Some(&last) = current.last() else {
        return true;
    };
    let (last, next) = (&rows[last].places, &rows[r].places);
    let same_arrays = last.iter().zip(next).all(|(a, b)| a.space == b.space);
    if !same_arrays || next[0].pos == last[0].pos {
        return false;
    }
    match current {
        [_] => true,
        [.., before, _] => {
            let before = &rows[*before].places;
            (before.iter().zip(last).zip(next)).all(|((a, b), c)| {
                b.pos as isize - a.pos as isize == c.pos as isize - b.pos as isize
            })
        }
        [] => unreachable!("a run is not empty here"),
    }
}

fn close(rows: &[Row], current: Vec<usize>, min_len: usize, found: &mut Vec<Run>) {
    if current.len() < min_len.max(2) {
        return;
    }
    let first = &rows[current[0]].places;
    let second = &rows[current[1]].places;
    found.push(Run {
        start: first.iter().map(|p| p.pos).collect(),
        stride: (first.iter().zip(second))
            .map(|(a, b)| b.pos as isize - a.pos as isize)
            .collect(),
        rows: current,
    });
}

#[cfg(test)]
mod tests {
    use super::super::{Place, Space};
    use super::*;

    fn row(key: &str, places: &[(Space, usize)]) -> Row {
        Row {
            key: key.to_owned(),
            places: places
                .iter()
                .map(|&(space, pos)| Place { space, pos })
                .collect(),
        }
    }

    #[test]
    fn rows_of_one_shape_with_affine_positions_form_one_run_in_counter_order() {
        use Space::*;
        // v[k] = s[k - 1] - s[k] for k = 4, 2, 3, 1 (out of order), and a
        // statement of another shape between them.
        let rows = vec![
            row("a", &[(Values, 8), (States, 3), (States, 4)]),
            row("a", &[(Values, 4), (States, 1), (States, 2)]),
            row("b", &[(Values, 9), (Params, 0)]),
            row("a", &[(Values, 6), (States, 2), (States, 3)]),
            row("a", &[(Values, 2), (States, 0), (States, 1)]),
        ];
        let found = runs(&rows, 3);
        assert_eq!(
            found,
            vec![Run {
                rows: vec![4, 1, 3, 0],
                start: vec![2, 0, 1],
                stride: vec![2, 1, 1],
            }]
        );
        let back = found[0].reversed();
        assert_eq!(back.rows, vec![0, 3, 1, 4]);
        assert_eq!((back.start, back.stride), (vec![8, 3, 4], vec![-2, -1, -1]));
    }

    #[test]
    fn a_run_ends_where_a_stride_changes_or_an_array_differs() {
        use Space::*;
        let rows = vec![
            row("a", &[(Values, 0), (Params, 0)]),
            row("a", &[(Values, 1), (Params, 1)]),
            row("a", &[(Values, 2), (Params, 2)]),
            // The parameter jumps: a new run starts here.
            row("a", &[(Values, 3), (Params, 7)]),
            row("a", &[(Values, 4), (Params, 8)]),
            row("a", &[(Values, 5), (Params, 9)]),
            // Another array: too short for a run of its own.
            row("a", &[(Values, 6), (States, 0)]),
        ];
        let found = runs(&rows, 3);
        let members: Vec<Vec<usize>> = found.iter().map(|r| r.rows.clone()).collect();
        assert_eq!(members, vec![vec![0, 1, 2], vec![3, 4, 5]]);
        assert_eq!(found[1].start, vec![3, 7]);
        // A place read by every member is a stride of 0.
        let same = vec![
            row("c", &[(Values, 0), (Params, 5)]),
            row("c", &[(Values, 1), (Params, 5)]),
            row("c", &[(Values, 2), (Params, 5)]),
        ];
        assert_eq!(runs(&same, 3)[0].stride, vec![1, 0]);
        assert!(runs(&same, 4).is_empty());
    }
}
