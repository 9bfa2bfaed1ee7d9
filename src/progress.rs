//! Progress on stderr for phases that take more than about a second, silent otherwise: an indicatif spinner
//! with the phase's description and its elapsed time, replaced by `... done in X s` when the phase ends.

use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A phase shown on stderr once it has run for a second.
pub(crate) struct Phase {
    bar: Option<ProgressBar>,
    /// The label without details (empty until the first detail).
    label: String,
}

impl Phase {
    /// Starts a phase; shows nothing unless `enabled`, and nothing during the phase's first second.
    pub(crate) fn start(enabled: bool, label: String) -> Phase {
        if !enabled {
            return Phase { bar: None, label: String::new() };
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
        Phase { bar: Some(bar), label: String::new() }
    }

    /// Adds `detail` to the phase's label (replacing the last detail).
    fn detail(&mut self, detail: &str) {
        if let Some(bar) = &self.bar {
            if self.label.is_empty() {
                self.label = bar.message();
            }
            bar.set_message(format!("{}: {detail}", self.label));
        }
    }
}

impl Drop for Phase {
    fn drop(&mut self) {
        if let Some(bar) = self.bar.take() {
            let seconds = bar.elapsed().as_secs_f64();
            if seconds >= 1.0 {
                let msg = if self.label.is_empty() { bar.message() } else { std::mem::take(&mut self.label) };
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
pub(crate) struct Progress {
    enabled: bool,
    current: std::sync::Mutex<Option<Phase>>,
}

impl Progress {
    /// Shows progress if `wanted` and stderr is a terminal.
    pub(crate) fn new(wanted: bool) -> Self {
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

    /// The decomposition's iterations: phase, iteration, the objective, the certified lower bound and gap, and
    /// the sweep rate. (No estimate of the time left: column generation's iteration count is not known in
    /// advance, and extrapolating the gap's decrease was tried and was 30 times too long on the paper's
    /// experiment at 300 x 300, where the gap shrinks unevenly and then drops at once.)
    fn solver_iteration(&self, it: &lp_solver::Iteration) {
        if let Ok(mut c) = self.current.lock()
            && let Some(phase) = c.as_mut()
        {
            let rate = if it.seconds > 0.0 { it.sweeps as f64 / it.seconds } else { 0.0 };
            phase.detail(&format!(
                "phase {}, iteration {}, objective {:.6}, bound {:.6}, certified gap {:.1e}, {} sweeps ({rate:.0}/s)",
                it.phase, it.iteration, it.objective, it.lower_bound, it.gap, it.sweeps
            ));
        }
    }
}
