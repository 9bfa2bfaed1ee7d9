//! Everything the commands write: the all-or-nothing output folder, single files written atomically, and
//! stdout.
//!
//! All-or-nothing output of a run: every file is written into a staging folder inside the output folder,
//! moved into place (one rename per file) only when the whole run succeeded, and `COMPLETE` is written last.
//!
//! A reader that finds `DIR/COMPLETE` knows that every file it lists is from the same, finished run. A run
//! that fails removes its staging folder; a run that is killed leaves neither `COMPLETE` nor a half-written
//! file in `DIR` (only `DIR/.partial-<pid>/`, removed by the next run into `DIR`). A lock file
//! (`DIR/.lcmdp.lock`, holding the writer's process id) keeps two runs out of one folder; a lock left by a
//! process that no longer exists is taken over.

use std::path::{Path, PathBuf};

use crate::error::Error;

/// The marker written last: the list of files of the finished run, one per line.
pub const COMPLETE: &str = "COMPLETE";
const LOCK: &str = ".lcmdp.lock";
/// The lock file holds a process id: anything longer is not ours (it is read through the bounded reader, so a
/// fifo or a device put in its place cannot block or exhaust the run).
const MAX_LOCK_BYTES: u64 = 64;

/// An output folder being written.
pub struct Output {
    dir: PathBuf,
    stage: PathBuf,
    committed: bool,
}

fn input(dir: &Path, e: &dyn std::fmt::Display) -> Error {
    Error::Input(format!("{}: --out: cannot write the results here: {e}", dir.display()))
}

fn write_error(file: &Path, e: &dyn std::fmt::Display) -> Error {
    Error::write(file, e)
}

/// The process id in a lock file, if it holds one.
fn holder(lock: &Path) -> Option<u32> {
    let bytes = lcmdp::files::read_bounded(lock, MAX_LOCK_BYTES).ok()?;
    std::str::from_utf8(&bytes).ok()?.trim().parse().ok()
}

fn alive(pid: u32) -> bool {
    // Linux: /proc/<pid>. Elsewhere a lock is never considered stale.
    !Path::new("/proc/self").exists() || Path::new(&format!("/proc/{pid}")).exists()
}

impl Output {
    /// Creates `dir` if needed, checks that it can be written, takes its lock, removes the previous run's
    /// `COMPLETE` marker and stale staging folders, and opens a staging folder.
    ///
    /// # Errors
    /// [`Error::Input`] naming the folder: it is a file, cannot be written, or another run holds its lock.
    pub fn begin(dir: &Path) -> Result<Output, Error> {
        if dir.exists() && !dir.is_dir() {
            return Err(input(dir, &"it is a file, not a folder"));
        }
        std::fs::create_dir_all(dir).map_err(|e| input(dir, &e))?;
        let me = std::process::id();
        let lock = dir.join(LOCK);
        loop {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&lock) {
                Ok(mut f) => {
                    use std::io::Write;
                    f.write_all(me.to_string().as_bytes()).map_err(|e| input(dir, &e))?;
                    break;
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => match holder(&lock) {
                    Some(pid) if pid != me && alive(pid) => {
                        return Err(input(dir, &format!("another lcmdp run (process {pid}) is writing into it")));
                    }
                    _ => std::fs::remove_file(&lock).map_err(|e| input(dir, &e))?,
                },
                Err(e) => return Err(input(dir, &e)),
            }
        }
        let out = Output { dir: dir.to_path_buf(), stage: dir.join(format!(".partial-{me}")), committed: false };
        let _ = std::fs::remove_file(dir.join(COMPLETE));
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(".partial-") {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        std::fs::create_dir_all(&out.stage).map_err(|e| input(dir, &e))?;
        Ok(out)
    }

    /// The folder the files end up in.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The staging folder to write into (file names are kept when they move into place).
    pub fn stage(&self) -> &Path {
        &self.stage
    }

    /// Writes `bytes` as `name` in the staging folder.
    ///
    /// # Errors
    /// [`Error::Write`] naming the final file.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<(), Error> {
        std::fs::write(self.stage.join(name), bytes).map_err(|e| write_error(&self.dir.join(name), &e))
    }

    /// Streams `name` into the staging folder through `f`.
    ///
    /// # Errors
    /// [`Error::Write`] naming the final file.
    pub fn write_with(
        &self,
        name: &str,
        f: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
    ) -> Result<(), Error> {
        use std::io::Write;
        let file = std::fs::File::create(self.stage.join(name)).map_err(|e| write_error(&self.dir.join(name), &e))?;
        let mut w = std::io::BufWriter::new(file);
        f(&mut w).and_then(|_| w.flush()).map_err(|e| write_error(&self.dir.join(name), &e))
    }

    /// Moves every staged file into place and writes `COMPLETE` last. Returns the final paths.
    ///
    /// # Errors
    /// [`Error::Write`] when a move or the marker fails (the marker is then not written).
    pub fn commit(mut self) -> Result<Vec<PathBuf>, Error> {
        let mut names: Vec<String> = std::fs::read_dir(&self.stage)
            .map_err(|e| write_error(&self.stage, &e))?
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        let mut done = Vec::with_capacity(names.len());
        for n in &names {
            let to = self.dir.join(n);
            std::fs::rename(self.stage.join(n), &to).map_err(|e| write_error(&to, &e))?;
            done.push(to);
        }
        let marker = self.stage.join(COMPLETE);
        std::fs::write(&marker, names.join("\n") + "\n").map_err(|e| write_error(&self.dir.join(COMPLETE), &e))?;
        std::fs::rename(&marker, self.dir.join(COMPLETE)).map_err(|e| write_error(&self.dir.join(COMPLETE), &e))?;
        self.committed = true;
        Ok(done)
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.stage);
        let lock = self.dir.join(LOCK);
        if holder(&lock) == Some(std::process::id()) {
            let _ = std::fs::remove_file(lock);
        }
        let _ = self.committed;
    }
}

/// Writes one file all-or-nothing: into a temporary file beside it (`.NAME.partial-<pid>`), renamed over `file`
/// when complete; the temporary file is removed on failure.
///
/// # Errors
/// [`Error::Write`] naming `file`.
pub fn write_atomic(file: &Path, bytes: &[u8]) -> Result<(), Error> {
    use std::io::Write;
    let name = file.file_name().map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let tmp = file.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    let result = std::fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(bytes).and_then(|_| f.sync_all()))
        .and_then(|_| std::fs::rename(&tmp, file));
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        write_error(file, &e)
    })
}

/// Prints `text` on stdout; a closed or full stdout ends the output quietly instead of panicking (the results
/// are written before anything is printed). Every command prints through here.
pub fn print_stdout(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|_| out.flush());
}
