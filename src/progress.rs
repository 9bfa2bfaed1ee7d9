//! Progress on stderr for phases that take more than about a second, silent otherwise: an indicatif spinner
//! with the phase's description and its elapsed time, replaced by `... done in X s` when the phase ends.

use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A phase shown on stderr once it has run for a second.
pub struct Phase {
    bar: Option<ProgressBar>,
}

impl Phase {
    /// Starts a phase; shows nothing unless `enabled`, and nothing during the phase's first second.
    pub fn start(enabled: bool, label: String) -> Phase {
        if !enabled {
            return Phase { bar: None };
        }
        // Hidden for the first second: a phase that ends sooner leaves no trace.
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
        let style = ProgressStyle::with_template("{spinner} {msg} [{elapsed_precise}]")
            .unwrap_or_else(|_| ProgressStyle::default_spinner());
        bar.set_style(style);
        bar.set_message(label);
        let shown = bar.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs(1));
            if !shown.is_finished() {
                shown.set_draw_target(ProgressDrawTarget::stderr());
                shown.enable_steady_tick(Duration::from_millis(120));
            }
        });
        Phase { bar: Some(bar) }
    }
}

impl Drop for Phase {
    fn drop(&mut self) {
        if let Some(bar) = self.bar.take() {
            let seconds = bar.elapsed().as_secs_f64();
            if seconds >= 1.0 {
                let msg = bar.message();
                bar.finish_and_clear();
                eprintln!("{msg}... done in {seconds:.1} s");
            } else {
                bar.finish_and_clear();
            }
        }
    }
}

/// The planner observer of the command line: each stage that lasts longer than a second shows on stderr,
/// when stderr is a terminal and the run is not `--quiet`.
pub struct Progress {
    enabled: bool,
    current: std::sync::Mutex<Option<Phase>>,
}

impl Progress {
    /// Shows progress if `wanted` and stderr is a terminal.
    pub fn new(wanted: bool) -> Self {
        use std::io::IsTerminal;
        Progress { enabled: wanted && std::io::stderr().is_terminal(), current: std::sync::Mutex::new(None) }
    }
}

impl planner::Observer for Progress {
    fn started(&self, _stage: planner::Stage, what: &str) {
        if let Ok(mut c) = self.current.lock() {
            *c = Some(Phase::start(self.enabled, what.to_string()));
        }
    }

    fn finished(&self, _stage: planner::Stage, _seconds: f64) {
        if let Ok(mut c) = self.current.lock() {
            c.take();
        }
    }
}
