//! Enough stack for deeply nested models.
//!
//! The passes recurse over expression trees, and so do syn's parser and
//! the drop glue of its trees, which this crate cannot change. Long sums
//! and products are lowered to balanced trees, so only real nesting
//! (parentheses, calls inside calls) makes trees deep; this module gives
//! that nesting the stack it needs, on the same thread (the `proc_macro`
//! bridge lives in thread-local state), as rustc's own
//! `ensure_sufficient_stack` does.

/// Stack that the whole compilation of a block gets at its start: syn
/// parses 10³ nested parentheses in a few MB and drops a 10⁵-term
/// left-deep sum (as it parses it) in about 10 MB; the rest is margin.
const ENTRY: usize = 256 << 20;

/// What a recursive pass keeps free before it recurses once more.
const RED_ZONE: usize = 1 << 20;

/// The size of each stack segment a recursive pass adds when it runs out.
const SEGMENT: usize = 16 << 20;

/// Runs `f` with at least [`ENTRY`] bytes of stack (mapped lazily: pages
/// that are never touched cost no memory).
pub fn entry<R>(f: impl FnOnce() -> R) -> R {
    stacker::maybe_grow(ENTRY, ENTRY, f)
}

/// Runs one level of a recursive pass: `f` directly while the stack has
/// room, else on a fresh segment.
#[inline]
pub fn deep<R>(f: impl FnOnce() -> R) -> R {
    stacker::maybe_grow(RED_ZONE, SEGMENT, f)
}
