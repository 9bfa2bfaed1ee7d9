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
