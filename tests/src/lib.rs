//! Integration tests of modia-rs live in `tests/`.
