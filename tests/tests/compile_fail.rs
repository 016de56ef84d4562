//! Errors in models are compile errors at the offending span, with messages
//! pinned here.

#[test]
fn model_errors_are_reported_at_their_spans() {
    trybuild::TestCases::new().compile_fail("tests/ui/*.rs");
}
