//! The result of a simulation, by name: every state and every observed
//! variable of the model at the save points, and any of them at any time of
//! the span from the dense output.
//!
//! ```
//! use modia_runtime::{Options, Simulation, model};
//!
//! model! {
//!     model Drag {
//!         param m = 2.0, c = 0.5;
//!         var v(init = 10.0), force;
//!         equations { force = -c * v; m * der(v) = force; }
//!     }
//! }
//!
//! let sol = Simulation::new(Drag).simulate(0.0, 10.0, &Options::default())?;
//! let v: &[f64] = &sol["v"]; // at sol.t()
//! let f = sol.at("force", 2.5)?; // an algebraic variable between steps
//! assert!((f + 0.5 * 10.0 * (-0.25f64 * 2.5).exp()).abs() < 1e-6);
//! assert_eq!(v.len(), sol.t().len());
//! # Ok::<(), modia_runtime::SimError>(())
//! ```

use crate::trajectory::{Stats, Trajectory};
use crate::{Model, ModelError, SimError, Slots};
use std::collections::HashMap;
use std::fmt;
use std::ops::Index;
use std::sync::Arc;

/// Evaluates a model's observed variables at a state (the model, slots and
/// parameters of the run, bound together and type-erased).
trait Observer: Send + Sync {
    fn observe(&self, t: f64, x: &[f64], out: &mut [f64]) -> Result<(), ModelError>;
}

struct Bound<M, S> {
    model: M,
    slots: S,
    p: Vec<f64>,
}

impl<M: Model + Send + Sync, S: Slots + Send + Sync> Observer for Bound<M, S> {
    fn observe(&self, t: f64, x: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        self.model.observe(t, x, &self.p, &self.slots, out)
    }
}

/// Observes every variable at `(t, x)` into `out`; a model error, or a
/// variable among `checked` (indices into `names`) that is not finite, is
/// the error, with the time.
fn observe_finite(
    observer: &dyn Observer,
    names: &[&'static str],
    checked: impl IntoIterator<Item = usize>,
    t: f64,
    x: &[f64],
    out: &mut [f64],
) -> Result<(), SimError> {
    observer
        .observe(t, x, out)
        .map_err(|source| SimError::Model { t, source })?;
    match checked.into_iter().find(|&j| !out[j].is_finite()) {
        Some(j) => Err(SimError::NonFiniteVariable {
            t,
            variable: names[j],
            value: out[j],
        }),
        None => Ok(()),
    }
}

/// Whether each of [`Model::VARIABLES`] is computed by this run: all are,
/// but the internals of a slot that a network replaces (no physics), which
/// are NaN by design (see [`crate::structure::SlotInfo::internals`]).
fn computed<M: Model, S: Slots>(model: &M, slots: &S) -> Vec<bool> {
    let mut computed = vec![true; M::VARIABLES.len()];
    for (k, slot) in model.structure().slots.iter().enumerate() {
        if !slots.needs_physics(k) {
            for name in slot.internals {
                if let Some(j) = M::VARIABLES.iter().position(|v| v == name) {
                    computed[j] = false;
                }
            }
        }
    }
    computed
}

/// Where a named signal comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Source {
    /// Index in [`Model::VARIABLES`] (what `observe` writes), if there.
    variable: Option<usize>,
    /// Index in [`Model::STATES`], if the signal is a state.
    state: Option<usize>,
}

/// Every variable of a simulated model at the save points, by name.
///
/// Keeps the model, slots and parameters of the run so that
/// [`Solution::at`] can observe algebraic variables between save points.
#[derive(Clone)]
pub struct Solution {
    model_name: &'static str,
    names: Vec<&'static str>,
    sources: Vec<Source>,
    index: HashMap<&'static str, usize>,
    /// Variable-major: variable `v` at `columns[v·len..(v+1)·len]`.
    columns: Vec<f64>,
    /// [`Model::VARIABLES`]: what the observer writes.
    variables: &'static [&'static str],
    /// Per variable of `variables`: whether the run computes it (see
    /// [`computed`]), and so whether it must be finite.
    computed: Vec<bool>,
    parameters: Vec<f64>,
    trajectory: Trajectory<f64>,
    observer: Arc<dyn Observer>,
    /// The declared units ([`crate::Structure::units`]).
    units: &'static [crate::UnitInfo],
}

impl Solution {
    /// Observes every variable of `M` at the save points of `trajectory`.
    pub(crate) fn new<M: Model + Send + Sync + 'static, S: Slots + Send + Sync + 'static>(
        model: M,
        slots: S,
        parameters: Vec<f64>,
        trajectory: Trajectory<f64>,
    ) -> Result<Solution, SimError> {
        // The compiler's own signals for events (modes, differences,
        // assigned values: `$…`) are not results.
        let listed = |name: &&str| !name.starts_with('$');
        let mut names: Vec<&'static str> = M::VARIABLES.iter().copied().filter(listed).collect();
        // By hash, not by search: a model of 10⁴ sections has 10⁵ names.
        let state_of: HashMap<&str, usize> =
            M::STATES.iter().enumerate().map(|(i, &s)| (s, i)).collect();
        let mut sources: Vec<Source> = M::VARIABLES
            .iter()
            .enumerate()
            .filter(|(_, name)| listed(name))
            .map(|(v, name)| Source {
                variable: Some(v),
                state: state_of.get(name).copied(),
            })
            .collect();
        // A state missing from VARIABLES is still a result.
        let variables: std::collections::HashSet<&str> = names.iter().copied().collect();
        for (i, s) in M::STATES.iter().enumerate() {
            if listed(s) && !variables.contains(s) {
                names.push(s);
                sources.push(Source {
                    variable: None,
                    state: Some(i),
                });
            }
        }
        let index = names
            .iter()
            .enumerate()
            .map(|(k, &name)| (name, k))
            .collect();
        let computed = computed(&model, &slots);
        let units = model.structure().units;
        let checked: Vec<usize> = (0..computed.len()).filter(|&j| computed[j]).collect();
        let observer: Arc<dyn Observer> = Arc::new(Bound {
            model,
            slots,
            p: parameters.clone(),
        });
        let len = trajectory.len();
        let mut columns = vec![0.0; names.len() * len];
        let mut out = vec![0.0; M::VARIABLES.len()];
        for (k, &t) in trajectory.times().iter().enumerate() {
            let x = trajectory.saved(k);
            observe_finite(
                &*observer,
                M::VARIABLES,
                checked.iter().copied(),
                t,
                x,
                &mut out,
            )?;
            for (v, src) in sources.iter().enumerate() {
                columns[v * len + k] = match (src.state, src.variable) {
                    (Some(i), _) => x[i],
                    (None, Some(j)) => out[j],
                    (None, None) => unreachable!("every name has a source"),
                };
            }
        }
        Ok(Solution {
            model_name: M::NAME,
            names,
            sources,
            index,
            columns,
            variables: M::VARIABLES,
            computed,
            parameters,
            trajectory,
            observer,
            units,
        })
    }

    /// The events of the run, in time order, each with the state on both
    /// sides (see [`crate::Event`]); at each, every-step saving keeps two
    /// save points of the same time, left and right value.
    pub fn events(&self) -> &[crate::Event<f64>] {
        self.trajectory.events()
    }

    /// The save times.
    pub fn t(&self) -> &[f64] {
        self.trajectory.times()
    }

    /// Number of save points.
    pub fn len(&self) -> usize {
        self.trajectory.len()
    }

    /// Whether there are no save points.
    pub fn is_empty(&self) -> bool {
        self.trajectory.is_empty()
    }

    /// Every name that [`Solution::get`] and [`Solution::at`] accept: the
    /// model's variables (states first, then algebraic variables, then `der(x)`).
    pub fn names(&self) -> &[&'static str] {
        &self.names
    }

    /// A variable at the save points, or `None` for an unknown name.
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        let len = self.len();
        self.index
            .get(name)
            .map(|&v| &self.columns[v * len..(v + 1) * len])
    }

    /// A variable at any time `t` of the span: states from the dense output,
    /// other variables observed at the interpolated state.
    ///
    /// Fails with [`SimError::NonFiniteVariable`] if the variable is NaN or
    /// infinite there (but for the internals of a slot that a network
    /// replaces, which are NaN by design).
    pub fn at(&self, name: &str, t: f64) -> Result<f64, SimError> {
        let &v = self.index.get(name).ok_or_else(|| self.unknown(name))?;
        let mut x = vec![0.0; self.trajectory.n_states()];
        self.trajectory.interpolate(t, &mut x)?;
        let src = self.sources[v];
        if let Some(i) = src.state {
            return Ok(x[i]);
        }
        let j = src.variable.unwrap_or(0);
        let mut out = vec![0.0; self.variables.len()];
        let checked = Some(j).filter(|&j| self.computed[j]);
        observe_finite(&*self.observer, self.variables, checked, t, &x, &mut out)?;
        Ok(out[j])
    }

    /// The state at the end of the span, ordered as the model's states.
    pub fn final_state(&self) -> &[f64] {
        self.trajectory.final_state()
    }

    /// The time reached (the end of the span).
    pub fn final_time(&self) -> f64 {
        self.trajectory.final_time()
    }

    /// Steps and evaluations spent.
    pub fn stats(&self) -> Stats {
        self.trajectory.stats()
    }

    /// The parameter vector the run used (defaults resolved).
    pub fn parameters(&self) -> &[f64] {
        &self.parameters
    }

    /// The name of the simulated model.
    pub fn model_name(&self) -> &'static str {
        self.model_name
    }

    /// The underlying states-only trajectory.
    pub fn trajectory(&self) -> &Trajectory<f64> {
        &self.trajectory
    }

    /// The declared unit (`unit = "V"`) of the variable, state
    /// derivative or parameter `name` (a Modelica unit string such as `V`
    /// or `N.m/rad`), `None` if it has none or is not a name of the model.
    /// An alias has its own unit, or else its representative's; `der(x)`
    /// the unit of `x` per second.
    pub fn unit(&self, name: &str) -> Option<&'static str> {
        self.units.iter().find(|u| u.name == name).map(|u| u.unit)
    }

    /// Writes every variable at the save points to the CSV file `path`, as
    /// OpenModelica writes its results: a header `"time","x",...` with the
    /// names quoted, then one row per save point, every number in the
    /// shortest form that reads back to the same `f64`.
    ///
    /// A model that declares units has a second header row with them,
    /// quoted, under the names: `"s"` for `time`, `""` for a name without
    /// a unit (`"time","C.v","k"` then `"s","V",""`). The names row stays
    /// as it is, so readers look names up as before; the units row tells
    /// itself apart by its first cell, `"s"`, which is no number
    /// ([`crate::train::Experiment::read_csv`] skips it). A model without
    /// units writes the names row only, as OpenModelica does.
    ///
    /// The file is written atomically ([`crate::files::write_atomic`]): on
    /// failure no partial file is left and the error names `path`.
    pub fn write_csv(&self, path: &std::path::Path) -> Result<(), crate::files::FileError> {
        use std::io::Write;
        let quoted = |n: &str| format!("\"{}\"", n.replace('"', "\"\""));
        crate::files::write_atomic(path, |out| {
            let header: Vec<String> = std::iter::once("time")
                .chain(self.names.iter().copied())
                .map(quoted)
                .collect();
            writeln!(out, "{}", header.join(","))?;
            let units: Vec<Option<&str>> = self.names.iter().map(|n| self.unit(n)).collect();
            if units.iter().any(Option::is_some) {
                let row: Vec<String> = std::iter::once(Some("s"))
                    .chain(units)
                    .map(|u| quoted(u.unwrap_or("")))
                    .collect();
                writeln!(out, "{}", row.join(","))?;
            }
            let len = self.len();
            for (k, t) in self.t().iter().enumerate() {
                write!(out, "{t:?}")?;
                for v in 0..self.names.len() {
                    write!(out, ",{:?}", self.columns[v * len + k])?;
                }
                writeln!(out)?;
            }
            Ok(())
        })
    }

    fn unknown(&self, name: &str) -> SimError {
        SimError::UnknownName {
            kind: "variable",
            name: name.to_string(),
            valid: self.names.clone(),
        }
    }
}

impl Index<&str> for Solution {
    type Output = [f64];

    /// The variable `name` at the save points.
    ///
    /// # Panics
    /// If `name` is not a variable of the model (use [`Solution::get`] to
    /// test); the message lists the valid names.
    fn index(&self, name: &str) -> &[f64] {
        match self.get(name) {
            Some(v) => v,
            None => panic!("{}", self.unknown(name)),
        }
    }
}

impl fmt::Debug for Solution {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Solution")
            .field("model", &self.model_name)
            .field("names", &self.names)
            .field("save_points", &self.len())
            .field("final_time", &self.final_time())
            .field("stats", &self.stats())
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use crate::test_models::Oscillator;
    use crate::{Options, Simulation};

    /// The file reads back to exactly the solution's numbers, under quoted
    /// names with `time` first; a folder that does not exist is an error
    /// naming the file.
    #[test]
    fn write_csv_reads_back_exactly() {
        let sol = Simulation::new(Oscillator)
            .simulate(0.0, 1.0, &Options::default().saveat_every(0.25))
            .unwrap();
        let dir = std::env::temp_dir().join(format!("modia-solution-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("oscillator.csv");
        sol.write_csv(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines = text.lines();
        let header: Vec<String> = sol.names().iter().map(|n| format!("\"{n}\"")).collect();
        assert_eq!(
            lines.next(),
            Some(format!("\"time\",{}", header.join(",")).as_str())
        );
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), sol.len());
        for (k, row) in rows.iter().enumerate() {
            assert_eq!(row[0], sol.t()[k]);
            for (name, value) in sol.names().iter().zip(&row[1..]) {
                assert_eq!(*value, sol[name][k], "{name} at row {k}");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
        let missing = dir.join("no-such-folder").join("x.csv");
        let err = sol.write_csv(&missing).unwrap_err();
        assert_eq!(err.path, missing);
    }
}
