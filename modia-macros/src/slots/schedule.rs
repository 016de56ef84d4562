//! The evaluation order with each slot as one step. Causalization keeps a
//! slot's equations together ([`crate::structure::Unit`]): either as
//! consecutive explicit blocks, which become one step here, or inside one
//! torn loop, whose block evaluates the slot itself.

use super::analysis::Slot;
use crate::structure::{Block, Causal};

/// One step of generated code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Block number `i` of [`Causal::blocks`].
    Block(usize),
    /// Slot number `k`, outside algebraic loops.
    Slot(usize),
}

/// The equations a block solves.
pub fn block_equations(block: &Block) -> Vec<usize> {
    block.equations()
}

/// The blocks in BLT order, the explicit blocks of each slot merged into
/// one step.
pub fn schedule(causal: &Causal, slots: &[Slot]) -> Vec<Step> {
    let slot_of = |e: usize| slots.iter().position(|s| s.equations.contains(&e));
    let mut steps: Vec<Step> = Vec::with_capacity(causal.blocks.len());
    for (b, block) in causal.blocks.iter().enumerate() {
        let step = match block {
            Block::Explicit { equation, .. } => {
                slot_of(*equation).map_or(Step::Block(b), Step::Slot)
            }
            Block::Torn(_) => Step::Block(b),
        };
        if !(matches!(step, Step::Slot(_)) && steps.last() == Some(&step)) {
            steps.push(step);
        }
    }
    steps
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flatten::FlatModel;
    use crate::slots::{analyze, collect_tags, units};
    use crate::syntax::ModelBlock;

    fn plan(src: &str) -> (FlatModel, Causal, Vec<Step>) {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        let tags = collect_tags(&flat).unwrap();
        let causal = crate::structure::causalize(&flat, &units(&flat, &tags)).unwrap();
        let slots = analyze(&flat, &causal, &tags).unwrap();
        let steps = schedule(&causal, &slots);
        (flat, causal, steps)
    }

    #[test]
    fn a_slot_runs_after_its_inputs_and_before_its_readers() {
        // The slot's two equations sit on both sides of `c` in BLT order.
        let (flat, causal, steps) = plan(
            "model M { var x(init = 1.0), a, b, c, d; equations {
                der(x) = d;
                #[replace_with_ann(s)] a = 2 * x;
                c = x + 1;
                #[replace_with_ann(s)] b = a * c;
                d = b - a;
            } }",
        );
        let name = |s: &Step| match s {
            Step::Slot(_) => "slot".to_owned(),
            Step::Block(b) => flat.vars[causal.matched[block_equations(&causal.blocks[*b])[0]]]
                .name
                .clone(),
        };
        let names: Vec<String> = steps.iter().map(name).collect();
        assert_eq!(names.len(), 4);
        let pos = |n: &str| names.iter().position(|x| x == n).unwrap();
        assert!(
            pos("c") < pos("slot") && pos("slot") < pos("d") && pos("d") < pos("x"),
            "{names:?}"
        );
    }

    #[test]
    fn an_input_computed_from_the_outputs_closes_an_algebraic_loop() {
        // With a network, a = net(c) and c = a + 1 must be solved together.
        let (_, causal, steps) = plan(
            "model M { var x(init = 1.0), a, c; equations {
                der(x) = c;
                #[replace_with_ann(s, inputs = [c])] a = 2 * x;
                c = a + 1;
            } }",
        );
        assert!(
            !steps.iter().any(|s| matches!(s, Step::Slot(_))),
            "{steps:?}"
        );
        let torn = crate::structure::torn_blocks(&causal);
        assert_eq!(torn.len(), 1);
        assert_eq!(torn[0].equations, [1, 2]);
        // The slot is evaluated whole; the other equation is the residual.
        assert_eq!(torn[0].residuals, [2]);
        assert!(!torn[0].linear);
    }
}
