//! The evaluation order with each slot as one step: a slot's equations are
//! evaluated together (physics or network), after everything they and the
//! given inputs read, before everything that reads their outputs.

use super::analysis::{Input, Slot, equation_reads};
use crate::flatten::FlatModel;
use crate::structure::{Block, Causal};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// One step of generated code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Block number `i` of [`Causal::blocks`].
    Block(usize),
    /// Slot number `k`.
    Slot(usize),
}

/// The equations a block solves.
pub fn block_equations(block: &Block) -> Vec<usize> {
    block.equations()
}

/// Orders the blocks outside slots and the slots, keeping the BLT order
/// wherever dependencies allow. A slot whose inputs depend on its own
/// outputs cannot be one step: that is an error at the slot's name.
pub fn schedule(model: &FlatModel, causal: &Causal, slots: &[Slot]) -> syn::Result<Vec<Step>> {
    let mut slot_of = vec![None; model.equations.len()];
    for (k, s) in slots.iter().enumerate() {
        for &e in &s.equations {
            slot_of[e] = Some(k);
        }
    }
    // Nodes: the steps, each with the BLT position of its first block.
    let mut steps: Vec<(Step, usize)> = Vec::new();
    let mut step_of_block = vec![0usize; causal.blocks.len()];
    let mut step_of_slot = vec![None; slots.len()];
    for (b, block) in causal.blocks.iter().enumerate() {
        let owner = block_equations(block).iter().find_map(|&e| slot_of[e]);
        step_of_block[b] = match owner {
            Some(k) => *step_of_slot[k].get_or_insert_with(|| {
                steps.push((Step::Slot(k), b));
                steps.len() - 1
            }),
            None => {
                steps.push((Step::Block(b), b));
                steps.len() - 1
            }
        };
    }
    // Which step computes each variable's unknown.
    let mut producer = vec![None; model.vars.len()];
    for (b, block) in causal.blocks.iter().enumerate() {
        for e in block_equations(block) {
            producer[causal.matched[e]] = Some(step_of_block[b]);
        }
    }
    let reads = equation_reads(model, causal);
    let mut deps: Vec<Vec<usize>> = vec![Vec::new(); steps.len()];
    let add = |node: usize, input: &Input, deps: &mut Vec<Vec<usize>>| {
        let v = match *input {
            Input::Var(v) if !causal.is_state[v] => v,
            Input::Der(v) => v,
            _ => return,
        };
        if let Some(p) = producer[v]
            && p != node
            && !deps[node].contains(&p)
        {
            deps[node].push(p);
        }
    };
    for (b, block) in causal.blocks.iter().enumerate() {
        for e in block_equations(block) {
            for input in &reads[e] {
                add(step_of_block[b], input, &mut deps);
            }
        }
    }
    for (k, s) in slots.iter().enumerate() {
        if let Some(node) = step_of_slot[k] {
            for input in &s.inputs {
                add(node, input, &mut deps);
            }
        }
    }
    // Kahn's algorithm, smallest BLT position first.
    let mut waiting: Vec<usize> = deps.iter().map(Vec::len).collect();
    let mut users: Vec<Vec<usize>> = vec![Vec::new(); steps.len()];
    for (n, ds) in deps.iter().enumerate() {
        for &d in ds {
            users[d].push(n);
        }
    }
    let mut ready: BinaryHeap<Reverse<(usize, usize)>> = (0..steps.len())
        .filter(|&n| waiting[n] == 0)
        .map(|n| Reverse((steps[n].1, n)))
        .collect();
    let mut order = Vec::with_capacity(steps.len());
    while let Some(Reverse((_, n))) = ready.pop() {
        order.push(steps[n].0);
        for &u in &users[n] {
            waiting[u] -= 1;
            if waiting[u] == 0 {
                ready.push(Reverse((steps[u].1, u)));
            }
        }
    }
    if order.len() < steps.len() {
        let stuck = (0..steps.len()).find_map(|n| match steps[n].0 {
            Step::Slot(k) if waiting[n] > 0 => Some(k),
            _ => None,
        });
        let k = stuck.expect("only a slot step can close a cycle of explicit blocks");
        return Err(syn::Error::new(
            slots[k].span,
            format!(
                "slot `{}` cannot be evaluated as one step: some of its inputs are computed from its own outputs, so tagging these equations would leave the model unsolvable",
                slots[k].name
            ),
        ));
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slots::{analyze, collect_tags};
    use crate::syntax::ModelBlock;

    fn plan(src: &str) -> syn::Result<(FlatModel, Causal, Vec<Step>)> {
        let block: ModelBlock = syn::parse_str(src).unwrap();
        let flat = crate::flatten::flatten(&block.models[0]).unwrap();
        let causal = crate::structure::causalize(&flat).unwrap();
        let slots = analyze(&flat, &causal, &collect_tags(&flat).unwrap()).unwrap();
        schedule(&flat, &causal, &slots).map(|s| (flat, causal, s))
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
        )
        .unwrap();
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
    fn an_input_that_depends_on_the_outputs_is_an_error() {
        let err = plan(
            "model M { var x(init = 1.0), a, c; equations {
                der(x) = c;
                #[replace_with_ann(s, inputs = [c])] a = 2 * x;
                c = a + 1;
            } }",
        )
        .unwrap_err();
        assert!(
            err.to_string()
                .contains("slot `s` cannot be evaluated as one step"),
            "{err}"
        );
    }
}
