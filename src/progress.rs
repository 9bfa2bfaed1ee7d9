//! Progress on stderr for phases that take more than about a second, silent otherwise.

use std::io::Write;
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Shows `label...` on stderr once a phase has run for a second, and `done in X s` when it ends.
pub struct Phase {
    tx: Option<mpsc::Sender<()>>,
    handle: Option<JoinHandle<()>>,
}

impl Phase {
    /// Starts a phase; prints nothing unless `enabled` and the phase lasts longer than a second.
    pub fn start(enabled: bool, label: String) -> Phase {
        if !enabled {
            return Phase { tx: None, handle: None };
        }
        let (tx, rx) = mpsc::channel::<()>();
        let start = Instant::now();
        let handle = std::thread::spawn(move || {
            if rx.recv_timeout(Duration::from_secs(1)) != Err(mpsc::RecvTimeoutError::Timeout) {
                return;
            }
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "{label}...");
            let _ = err.flush();
            drop(err);
            let _ = rx.recv();
            eprintln!(" done in {:.1} s", start.elapsed().as_secs_f64());
        });
        Phase { tx: Some(tx), handle: Some(handle) }
    }
}

impl Drop for Phase {
    fn drop(&mut self) {
        if let Some(tx) = self.tx.take() {
            let _ = tx.send(());
        }
        if let Some(h) = self.handle.take() {
            let _ = h.join();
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
