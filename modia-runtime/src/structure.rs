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
}

/// One flat equation and the unknown it was matched to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquationInfo {
    /// The equation as written (after flattening).
    pub text: &'static str,
    /// The unknown this equation is solved for (`der(x)` for a state equation).
    pub solved_for: &'static str,
}

/// One block of the block-lower-triangular form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockInfo {
    /// Indices into [`Structure::equations`].
    pub equations: &'static [usize],
    /// The unknowns the block computes.
    pub unknowns: &'static [&'static str],
}

impl Structure {
    /// The unknown that equation number `equation` was matched to.
    pub fn solved_for(&self, equation: usize) -> Option<&'static str> {
        self.equations.get(equation).map(|e| e.solved_for)
    }
}

impl fmt::Display for Structure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "states: {}", self.states.join(", "))?;
        writeln!(f, "blocks in evaluation order:")?;
        for (k, block) in self.blocks.iter().enumerate() {
            writeln!(f, "  block {k}: solve for {}", block.unknowns.join(", "))?;
            for &e in block.equations {
                writeln!(f, "    [{e}] {}", self.equations[e].text)?;
            }
        }
        Ok(())
    }
}
