//! Workspace-level integration tests of modia-rs live in `tests/`; this
//! library only compiles and runs the README's example as a doctest.

#[doc = include_str!("../../README.md")]
mod readme {}
