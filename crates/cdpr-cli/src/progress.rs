//! Progress of a run: an indicatif bar (ETA, live loop rate) when stderr is a terminal, plain log lines
//! every two seconds when it is not, nothing with `--quiet`. Always on stderr.

use std::io::IsTerminal as _;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Progress reporter.
pub enum Progress {
    /// Nothing.
    Quiet,
    /// Plain lines.
    Lines { last: Instant, total: usize },
    /// A bar.
    Bar(ProgressBar),
}

impl Progress {
    /// A reporter for `total` samples.
    pub fn new(total: usize, quiet: bool) -> Progress {
        if quiet {
            return Progress::Quiet;
        }
        if std::io::stderr().is_terminal() {
            let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr_with_hz(5));
            let style = ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} samples  ETA {eta}  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            Progress::Bar(bar)
        } else {
            Progress::Lines { last: Instant::now(), total }
        }
    }

    /// Reports sample `k`, the live loop rate and the current error.
    pub fn update(&mut self, k: usize, phase: &str, rate_hz: f64, error_m: f64) {
        match self {
            Progress::Quiet => {}
            Progress::Bar(b) => {
                b.set_position(k as u64);
                if k % 16 == 0 {
                    b.set_message(format!("{phase}  {rate_hz:.0} Hz  err {:.2} mm", error_m * 1e3));
                }
            }
            Progress::Lines { last, total } => {
                if last.elapsed() >= Duration::from_secs(2) {
                    *last = Instant::now();
                    eprintln!(
                        "cdpr-cli: {phase}: sample {k}/{total}, loop {rate_hz:.0} Hz, tracking error {:.2} mm",
                        error_m * 1e3
                    );
                }
            }
        }
    }

    /// A log line that does not garble the bar.
    pub fn note(&self, msg: &str) {
        match self {
            Progress::Quiet => {}
            Progress::Bar(b) => b.println(format!("cdpr-cli: {msg}")),
            Progress::Lines { .. } => eprintln!("cdpr-cli: {msg}"),
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Progress::Bar(b) = self {
            b.finish_and_clear();
        }
    }
}
