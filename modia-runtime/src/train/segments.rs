//! Where every experiment is cut for multiple shooting, and which
//! segments a growing horizon covers.
//!
//! An experiment's `N` samples are split into `S` consecutive groups of
//! nearly equal size (group `k` holds samples `⌊kN/S⌋..⌊(k+1)N/S⌋`).
//! Segment `k > 0` starts at the last sample of group `k − 1`, so that its
//! initial state can be taken from the data where it is measured there;
//! segment 0 starts at the experiment's `t0`. Each segment ends at its
//! group's last sample within the horizon.

use super::TrainError;
use super::dataset::Dataset;
use std::ops::Range;

/// One segment's problem at a horizon.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Segment {
    /// Its experiment.
    pub(crate) experiment: usize,
    /// Start of its simulation.
    pub(crate) start: f64,
    /// End of its simulation: its last sample within the horizon.
    pub(crate) end: f64,
    /// Its samples (indices into the experiment's times).
    pub(crate) samples: Range<usize>,
    /// Where its initial state sits among the segment states (none for the
    /// first segment, which starts from the experiment's initial state).
    pub(crate) unknown: Option<usize>,
    /// Where the next segment's initial state sits, when the next segment
    /// is within the horizon (its end is then pulled towards it).
    pub(crate) next_unknown: Option<usize>,
}

/// The cuts of every experiment.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Segments {
    /// Per experiment: `t0`, the sample times, and the first sample of each group.
    experiments: Vec<(f64, Vec<f64>, Vec<usize>)>,
    /// Offset of each experiment's first segment state.
    offsets: Vec<usize>,
    /// Per experiment: the start times of its segments after the first.
    starts: Vec<Vec<f64>>,
    n_states: usize,
}

impl Segments {
    /// `segments` per experiment of `data` (clamped to its number of
    /// samples) for a model of `n_states` states; an experiment whose
    /// first segment would span no time is an error.
    pub(crate) fn new(
        data: &Dataset,
        segments: usize,
        n_states: usize,
    ) -> Result<Self, TrainError> {
        if segments == 0 {
            return Err(TrainError::Invalid(
                "multiple shooting needs at least one segment per experiment".into(),
            ));
        }
        let mut experiments = Vec::new();
        let mut offsets = Vec::new();
        let mut starts = Vec::new();
        let mut offset = 0;
        for e in data.experiments() {
            let times = e.times().to_vec();
            let n = times.len();
            let s = segments.min(n);
            let firsts: Vec<usize> = (0..s).map(|k| k * n / s).collect();
            let ends: Vec<f64> = (0..s).map(|k| times[(k + 1) * n / s - 1]).collect();
            let begin = std::iter::once(e.t0()).chain(ends.iter().copied().take(s - 1));
            if let Some((k, (a, b))) = begin
                .zip(&ends)
                .enumerate()
                .find(|(_, (a, b))| b.partial_cmp(&a) != Some(std::cmp::Ordering::Greater))
            {
                return Err(TrainError::Invalid(format!(
                    "experiment `{}`: shooting segment {k} would span [{a}, {b}]; use fewer segments",
                    e.name()
                )));
            }
            offsets.push(offset);
            offset += (s - 1) * n_states;
            starts.push(ends[..s - 1].to_vec());
            experiments.push((e.t0(), times, firsts));
        }
        Ok(Segments {
            experiments,
            offsets,
            starts,
            n_states,
        })
    }

    /// The number of segment states among the unknowns.
    pub(crate) fn extra_unknowns(&self) -> usize {
        self.starts.iter().map(Vec::len).sum::<usize>() * self.n_states
    }

    /// The start times of the segments after the first of experiment `e`.
    pub(crate) fn starts(&self, e: usize) -> &[f64] {
        &self.starts[e]
    }

    /// The segments with samples among the first `horizon` of their
    /// experiment (all samples for `None`), experiment after experiment.
    pub(crate) fn active(&self, horizon: Option<usize>) -> Vec<Segment> {
        let mut out = Vec::new();
        for (e, (t0, times, firsts)) in self.experiments.iter().enumerate() {
            let limit = horizon.unwrap_or(times.len()).clamp(1, times.len());
            let s = firsts.len();
            for k in 0..s {
                let first = firsts[k];
                if first >= limit {
                    break;
                }
                let next = if k + 1 < s {
                    firsts[k + 1]
                } else {
                    times.len()
                };
                let last = next.min(limit);
                let unknown = |k: usize| self.offsets[e] + (k - 1) * self.n_states;
                out.push(Segment {
                    experiment: e,
                    start: if k == 0 { *t0 } else { times[first - 1] },
                    end: times[last - 1],
                    samples: first..last,
                    unknown: (k > 0).then(|| unknown(k)),
                    next_unknown: (k + 1 < s && next < limit).then(|| unknown(k + 1)),
                });
            }
        }
        out
    }
}
