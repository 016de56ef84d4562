//! ANN slots: equations tagged `#[replace_with_ann(slot)]`, what they
//! compute after causalization (the slot report), and where the generated
//! code evaluates them.

mod analysis;
mod schedule;
mod tags;

pub use analysis::{Input, Slot, analyze, equation_reads};
pub use schedule::{Step, block_equations, schedule};
pub use tags::{collect_tags, units};
