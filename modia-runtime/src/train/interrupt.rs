//! Stopping a run cleanly on SIGINT (Ctrl-C) or SIGTERM. The first signal
//! only records itself; the run checks for it between its steps (each
//! simulation, each file, each training iteration), so that it stops with
//! every file it wrote complete and can save the weights it reached. A
//! second signal ends the process at once.

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::flag;
use std::fmt;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Watches SIGINT and SIGTERM for a run.
#[derive(Debug, Clone)]
pub struct Interrupt {
    /// Set by the first signal; a second one then ends the process.
    any: Arc<AtomicBool>,
    /// The number of the last signal received, 0 before any.
    signal: Arc<AtomicUsize>,
}

impl Interrupt {
    /// Installs the handlers: from now on SIGINT and SIGTERM no longer end
    /// the process, but make [`Interrupt::check`] fail; a second signal
    /// ends it with the shell's code for the signal (128 + its number).
    pub fn watch() -> std::io::Result<Self> {
        let interrupt = Interrupt {
            any: Arc::new(AtomicBool::new(false)),
            signal: Arc::new(AtomicUsize::new(0)),
        };
        for signal in [SIGINT, SIGTERM] {
            // Registered first, so it sees the flag as the previous signal left it.
            flag::register_conditional_shutdown(signal, 128 + signal, interrupt.any.clone())?;
            flag::register_usize(signal, interrupt.signal.clone(), signal as usize)?;
            flag::register(signal, interrupt.any.clone())?;
        }
        Ok(interrupt)
    }

    /// `Err` once a signal has been received.
    pub fn check(&self) -> Result<(), Interrupted> {
        match self.signal.load(Ordering::SeqCst) {
            0 => Ok(()),
            signal => Err(Interrupted {
                signal: signal as i32,
            }),
        }
    }
}

/// The run was stopped by a signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interrupted {
    /// The signal's number (2 for SIGINT, 15 for SIGTERM).
    pub signal: i32,
}

impl Interrupted {
    /// The exit code a shell reports for a process ended by the signal.
    pub fn exit_code(&self) -> u8 {
        u8::try_from(128 + self.signal).unwrap_or(u8::MAX)
    }
}

impl fmt::Display for Interrupted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.signal {
            SIGINT => f.write_str("interrupted by SIGINT"),
            SIGTERM => f.write_str("interrupted by SIGTERM"),
            n => write!(f, "interrupted by signal {n}"),
        }
    }
}

impl std::error::Error for Interrupted {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_message_and_the_code_name_the_signal() {
        let int = Interrupted { signal: SIGINT };
        assert_eq!(
            (int.to_string().as_str(), int.exit_code()),
            ("interrupted by SIGINT", 130)
        );
        let term = Interrupted { signal: SIGTERM };
        assert_eq!(
            (term.to_string().as_str(), term.exit_code()),
            ("interrupted by SIGTERM", 143)
        );
    }
}
