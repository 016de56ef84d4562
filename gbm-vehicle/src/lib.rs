//! The grey-box vehicle experiment.
