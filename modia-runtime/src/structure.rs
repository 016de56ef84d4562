//! The causalization report of a compiled model, readable at run time.

use std::fmt;

/// What the compiler decided about a model: which variable each equation
/// computes, the order of evaluation, and which variables are states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Structure {
    /// Every equation of the flat model, in source order.
    pub equations: &'static [EquationInfo],
    /// The blocks in evaluation order (BLT).
    pub blocks: &'static [BlockInfo],
    /// The states, in the order of the state vector.
    pub states: &'static [&'static str],
    /// The dummy derivatives of index reduction: derivatives (and
    /// variables) that state selection made algebraic unknowns, e.g.
    /// `der(phi1)` of an inertia rigidly geared to another.
    pub dummy_derivatives: &'static [&'static str],
    /// The ANN slots (`#[replace_with_ann]`), in order of their first equation.
    pub slots: &'static [SlotInfo],
    /// The variables that alias elimination removed before matching
    /// (mostly what `connect` produces: `R.p.v = V.p.v`, `C.n.v = 0`), in
    /// declaration order. Their equations are not in [`Structure::equations`];
    /// the observer still reports each under its own name.
    pub aliases: &'static [AliasInfo],
    /// The declared units (`unit = "V"`) of the reported names: states,
    /// variables, aliases (their own unit, or else their representative's),
    /// state derivatives `der(x)` (the unit of `x` per second) and
    /// parameters. Names without a unit are not listed.
    pub units: &'static [UnitInfo],
    /// The relations, `when` clauses, clocks and discrete variables (the
    /// model's [`crate::Model::EVENTS`]).
    pub events: crate::Events,
    /// The equations of `initial equations { }` (the model's own and its
    /// components'), as flattened: at the start time they determine the
    /// states that [`Structure::starts`] marks [`StateStart::Solved`].
    pub initial_equations: &'static [&'static str],
    /// How each state gets its initial value, in the order of
    /// [`Structure::states`].
    pub starts: &'static [StateStart],
}

/// How a state gets its initial value (see [`Structure::starts`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateStart {
    /// Its `init` expression at the parameters.
    Init,
    /// Solved (by Newton, from its `start` value or 0) from the initial
    /// equations, together with the other solved states; `equation` is the
    /// one it was matched to (an index into [`Structure::initial_equations`]).
    Solved {
        /// The initial equation matched to this state.
        equation: usize,
    },
    /// Its `start` expression: no `init`, and no initial equation determines it.
    Start,
    /// 0: it has neither `init` nor `start`, and no initial equation
    /// determines it.
    Default,
}

impl StateStart {
    /// The report's words for a state that starts this way.
    fn describe(self, equations: &[&str]) -> String {
        match self {
            StateStart::Init => "init".to_owned(),
            StateStart::Solved { equation } => format!(
                "solved from the initial equations, matched to [{equation}] {} (Newton from its start, or 0)",
                equations.get(equation).copied().unwrap_or("?")
            ),
            StateStart::Start => "starts at its start value".to_owned(),
            StateStart::Default => "starts at 0 (default)".to_owned(),
        }
    }
}

/// A variable removed by alias elimination and what it is computed from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AliasInfo {
    /// The eliminated variable's hierarchical name, e.g. `C.n.v`.
    pub name: &'static str,
    /// Its value in terms of what remains: `±` a variable, `±` a
    /// parameter or a constant (`C.v`, `-R.i`, `V.V`, `0`).
    pub value: &'static str,
}

/// The unit of one reported name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnitInfo {
    /// The name, as [`crate::Solution`] and [`crate::Model::PARAMETERS`] give it.
    pub name: &'static str,
    /// Its unit, a Modelica unit string (`V`, `N.m/rad`, `m/s`).
    pub unit: &'static str,
}

impl fmt::Display for AliasInfo {
    /// `name = value`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}", self.name, self.value)
    }
}

/// Where the equations of one `#[replace_with_ann(slot)]` tag ended up after
/// causalization: what a network in their place must take and produce.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlotInfo {
    /// The slot's name.
    pub name: &'static str,
    /// Its equations (indices into [`Structure::equations`]).
    pub equations: &'static [usize],
    /// What it computes for the rest of the model, in equation order
    /// (`der(x)` where a tagged equation determines a state derivative).
    pub outputs: &'static [&'static str],
    /// What it reads: the given `inputs = [..]`, or else every parameter,
    /// variable and `time` its equations read from outside the slot, in
    /// order of first appearance (equations in source order, left to right).
    pub inputs: &'static [&'static str],
    /// Whether `inputs` was given in the tag.
    pub inputs_given: bool,
    /// Variables computed by the slot's equations that only the slot reads;
    /// they are NaN in results when a network replaces the physics.
    pub internals: &'static [&'static str],
    /// The states whose derivatives depend on the slot's outputs.
    pub influences: &'static [&'static str],
    /// The block of [`Structure::blocks`] that holds the slot if it lies in
    /// an algebraic loop.
    pub algebraic_loop: Option<usize>,
}

/// One flat equation and the unknown it was matched to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquationInfo {
    /// The equation as written (after flattening).
    pub text: &'static str,
    /// The unknown this equation is solved for (`der(x)` for a state equation).
    pub solved_for: &'static str,
    /// For an equation added by index reduction: the equation it is the
    /// time derivative of.
    pub derivative_of: Option<usize>,
}

/// One block of the block-lower-triangular form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockInfo {
    /// Indices into [`Structure::equations`].
    pub equations: &'static [usize],
    /// The unknowns the block computes.
    pub unknowns: &'static [&'static str],
    /// How the block is solved.
    pub kind: BlockKind,
    /// The tearing (iteration) variables of a loop; empty for an explicit block.
    pub tearing_variables: &'static [&'static str],
    /// The residual equations of a loop (indices into
    /// [`Structure::equations`]), one per tearing variable.
    pub residuals: &'static [usize],
}

/// How a block of the evaluation order is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockKind {
    /// One equation solved symbolically for its unknown.
    Explicit,
    /// A torn loop whose residuals are affine in the tearing variables:
    /// one linear solve.
    Linear,
    /// A torn nonlinear loop: Newton on the tearing variables.
    Nonlinear,
}

impl Structure {
    /// The unknown that equation number `equation` was matched to.
    pub fn solved_for(&self, equation: usize) -> Option<&'static str> {
        self.equations.get(equation).map(|e| e.solved_for)
    }
}

impl Structure {
    /// The structure of a hand-written model: its states, nothing else.
    pub const fn states_only(states: &'static [&'static str]) -> Structure {
        Structure {
            equations: &[],
            blocks: &[],
            states,
            dummy_derivatives: &[],
            slots: &[],
            aliases: &[],
            units: &[],
            events: crate::Events::NONE,
            initial_equations: &[],
            starts: &[],
        }
    }

    /// The initial equations as a system: the positions in the state
    /// vector of the states they determine, each with the initial equation
    /// it is matched to, in state order (empty without initial equations).
    pub fn solved_starts(&self) -> Vec<(usize, usize)> {
        self.starts
            .iter()
            .enumerate()
            .filter_map(|(k, s)| match *s {
                StateStart::Solved { equation } => Some((k, equation)),
                _ => None,
            })
            .collect()
    }

    /// The alias that eliminated variable `name`, if alias elimination removed it.
    pub fn alias(&self, name: &str) -> Option<&'static AliasInfo> {
        self.aliases.iter().find(|a| a.name == name)
    }

    /// The declared unit of the state, variable, alias, derivative or
    /// parameter `name`, if it has one.
    pub fn unit(&self, name: &str) -> Option<&'static str> {
        self.units.iter().find(|u| u.name == name).map(|u| u.unit)
    }

    /// The slot called `name`.
    pub fn slot(&self, name: &str) -> Option<&'static SlotInfo> {
        self.slots.iter().find(|s| s.name == name)
    }
}

impl fmt::Display for SlotInfo {
    /// A readable table: the slot's outputs, inputs, internals, loop
    /// membership and influenced state derivatives.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let given = if self.inputs_given {
            "given"
        } else {
            "derived"
        };
        writeln!(
            f,
            "slot `{}` ({} equations)",
            self.name,
            self.equations.len()
        )?;
        writeln!(
            f,
            "  outputs ({}): {}",
            self.outputs.len(),
            self.outputs.join(", ")
        )?;
        writeln!(
            f,
            "  inputs  ({}, {given}): {}",
            self.inputs.len(),
            self.inputs.join(", ")
        )?;
        if !self.internals.is_empty() {
            writeln!(f, "  internal: {}", self.internals.join(", "))?;
        }
        match self.algebraic_loop {
            Some(b) => writeln!(f, "  in the algebraic loop of block {b}")?,
            None => writeln!(f, "  not in an algebraic loop")?,
        }
        let ders: Vec<String> = self
            .influences
            .iter()
            .map(|s| format!("der({s})"))
            .collect();
        writeln!(f, "  influences: {}", ders.join(", "))
    }
}

impl fmt::Display for Structure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "states: {}", self.states.join(", "))?;
        if !self.dummy_derivatives.is_empty() {
            writeln!(
                f,
                "dummy derivatives: {}",
                self.dummy_derivatives.join(", ")
            )?;
        }
        writeln!(f, "blocks in evaluation order:")?;
        for (k, block) in self.blocks.iter().enumerate() {
            let how = match block.kind {
                BlockKind::Explicit => String::new(),
                BlockKind::Linear | BlockKind::Nonlinear => format!(
                    " ({} loop, tearing variables {}; residuals {:?})",
                    if block.kind == BlockKind::Linear {
                        "linear"
                    } else {
                        "nonlinear"
                    },
                    block.tearing_variables.join(", "),
                    block.residuals
                ),
            };
            writeln!(
                f,
                "  block {k}: solve for {}{how}",
                block.unknowns.join(", ")
            )?;
            for &e in block.equations {
                match self.equations[e].derivative_of {
                    Some(d) => writeln!(
                        f,
                        "    [{e}] {} (derivative of [{d}])",
                        self.equations[e].text
                    )?,
                    None => writeln!(f, "    [{e}] {}", self.equations[e].text)?,
                }
            }
        }
        if !self.aliases.is_empty() {
            writeln!(
                f,
                "aliases eliminated before matching ({}):",
                self.aliases.len()
            )?;
            for alias in self.aliases {
                writeln!(f, "  {alias}")?;
            }
        }
        if !self.units.is_empty() {
            let units: Vec<String> = (self.units.iter())
                .map(|u| format!("{} [{}]", u.name, u.unit))
                .collect();
            writeln!(f, "units: {}", units.join(", "))?;
        }
        for slot in self.slots {
            write!(f, "{slot}")?;
        }
        self.write_events(f)?;
        self.write_starts(f)
    }
}

impl Structure {
    /// The initial values section of the report: the initial equations,
    /// and how each state without `init` starts (nothing if every state
    /// has an `init`).
    fn write_starts(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.initial_equations.is_empty() {
            writeln!(f, "initial equations:")?;
        }
        for (k, eq) in self.initial_equations.iter().enumerate() {
            writeln!(f, "  [{k}] {eq}")?;
        }
        let free: Vec<(&str, StateStart)> = (self.states.iter().zip(self.starts))
            .filter(|(_, s)| **s != StateStart::Init)
            .map(|(name, s)| (*name, *s))
            .collect();
        if !free.is_empty() {
            writeln!(f, "initial values of the states without init:")?;
        }
        for (name, start) in free {
            writeln!(f, "  {name}: {}", start.describe(self.initial_equations))?;
        }
        Ok(())
    }

    /// The events section of the report: zero crossings, `when` clauses
    /// with what they assign, clocks and discrete variables.
    fn write_events(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let events = &self.events;
        if events.is_empty() {
            return Ok(());
        }
        let state = |i: usize| self.states.get(i).copied().unwrap_or("?");
        if !events.relations.is_empty() {
            writeln!(f, "zero crossings (relations frozen between events):")?;
        }
        for (k, r) in events.relations.iter().enumerate() {
            let located = if r.op.crosses() {
                ""
            } else {
                " (evaluated at events only)"
            };
            writeln!(f, "  [{k}] {}{located}", r.text)?;
        }
        if !events.whens.is_empty() {
            writeln!(f, "when clauses:")?;
        }
        for (w, when) in events.whens.iter().enumerate() {
            let actions: Vec<String> = (when.actions.iter())
                .map(|a| match events.discrete.contains(&a.state) {
                    true => format!("{} = ..", state(a.state)),
                    false => format!("reinit({}, ..)", state(a.state)),
                })
                .collect();
            writeln!(f, "  [{w}] when {}: {}", when.text, actions.join("; "))?;
        }
        for s in events.samples {
            writeln!(f, "clock: {}", s.text)?;
        }
        if !events.discrete.is_empty() {
            let names: Vec<&str> = events.discrete.iter().map(|&i| state(i)).collect();
            writeln!(f, "discrete variables: {}", names.join(", "))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_are_looked_up_by_name_and_listed_in_the_report() {
        let with_units = Structure {
            units: &[
                UnitInfo {
                    name: "x",
                    unit: "m",
                },
                UnitInfo {
                    name: "der(x)",
                    unit: "m/s",
                },
            ],
            ..Structure::states_only(&["x"])
        };
        assert_eq!(with_units.unit("der(x)"), Some("m/s"));
        assert_eq!(with_units.unit("y"), None);
        let report = with_units.to_string();
        assert!(report.ends_with("units: x [m], der(x) [m/s]\n"), "{report}");
        let without = Structure::states_only(&["x"]).to_string();
        assert!(!without.contains("units"), "{without}");
    }
}
