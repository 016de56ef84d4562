//! What a run shows while it trains: an `indicatif` progress bar on a
//! terminal (stage, iteration, loss, `d_max`, rate), plain log lines on
//! standard error otherwise, or nothing.

use super::Iteration;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// How a run reports its progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Progress {
    /// A bar when standard error is a terminal, log lines otherwise.
    #[default]
    Auto,
    /// Always the bar.
    Bar,
    /// Log lines: one per finished stage and at most one per second.
    Log,
    /// Nothing.
    Quiet,
}

/// The live display of one run.
pub(crate) enum Display {
    Bar(ProgressBar),
    Log { last: Option<Instant> },
    Quiet,
}

impl Display {
    /// The display for `progress` over `stages` stages.
    pub(crate) fn new(progress: Progress, stages: usize) -> Display {
        let bar = || {
            let bar =
                ProgressBar::with_draw_target(Some(stages as u64), ProgressDrawTarget::stderr());
            let style = ProgressStyle::with_template(
                "{bar:30} stage {pos}/{len} {msg} [{elapsed_precise}]",
            )
            .expect("a valid template");
            bar.set_style(style);
            Display::Bar(bar)
        };
        match progress {
            Progress::Auto if std::io::stderr().is_terminal() => bar(),
            Progress::Auto | Progress::Log => Display::Log { last: None },
            Progress::Bar => bar(),
            Progress::Quiet => Display::Quiet,
        }
    }

    /// Shows an evaluation; `rate` is iterations per second so far.
    pub(crate) fn iteration(&mut self, it: &Iteration, stage: usize, rate: f64) {
        let line = format!(
            "iteration {} · loss {:.4e} · d_max {:.4e} · {:.1} it/s",
            it.iteration, it.loss, it.d_max, rate
        );
        match self {
            Display::Bar(bar) => {
                bar.set_position(stage as u64);
                bar.set_message(line);
            }
            Display::Log { last } => {
                if last.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
                    eprintln!("training: stage {}: {line}", stage + 1);
                    *last = Some(Instant::now());
                }
            }
            Display::Quiet => {}
        }
    }

    /// Shows a finished stage.
    pub(crate) fn stage(&mut self, stage: usize, it: &Iteration) {
        match self {
            Display::Bar(bar) => bar.set_position(stage as u64 + 1),
            Display::Log { .. } => eprintln!(
                "training: stage {} done after {} iterations: loss {:.4e}, d_max {:.4e}",
                stage + 1,
                it.iteration,
                it.loss,
                it.d_max
            ),
            Display::Quiet => {}
        }
    }

    /// Ends the display with `message`.
    pub(crate) fn finish(&mut self, message: &str) {
        match self {
            Display::Bar(bar) => bar.finish_with_message(message.to_string()),
            Display::Log { .. } => eprintln!("training: {message}"),
            Display::Quiet => {}
        }
    }
}
