//! Everything the commands write: the all-or-nothing output folder, single files written atomically, and
//! stdout.
//!
//! All-or-nothing output of a run: every file is written into a staging folder inside the output folder,
//! moved into place (one rename per file) only when the whole run succeeded, and `COMPLETE` is written last.
//!
//! A reader that finds `DIR/COMPLETE` knows that every file it lists is from the same, finished run, and that
//! no file of an earlier run is left beside them: when a run commits, the files of the earlier runs into `DIR`
//! that it does not write itself are removed (those their `COMPLETE` listed, and files with the names `lcmdp`
//! writes, [`KNOWN`], for a folder whose earlier run left no list), so that an infeasible run, which writes no
//! policy, does not leave the earlier run's policy.json beside its report. A run that fails removes its staging
//! folder; a run that is killed leaves neither `COMPLETE` nor a half-written file in `DIR` (only
//! `DIR/.partial-<pid>/`, removed by the next run into `DIR`). The earlier runs' lists are kept in
//! `DIR/.lcmdp.previous` from the start of a run to its commit, so that a failed or killed run does not lose
//! them. A lock file (`DIR/.lcmdp.lock`, holding the writer's process id) keeps two runs out of one folder; a
//! lock left by a process that no longer exists is taken over.
//!
//! stdout: every command prints through [`print_stdout`]; a full or closed stdout is recorded and `main` exits
//! 4 once the command's files are written ([`stdout_error`]).

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::Error;

/// The marker written last: the list of files of the finished run, one per line.
pub(crate) const COMPLETE: &str = "COMPLETE";
const LOCK: &str = ".lcmdp.lock";
/// The lists of the earlier runs' files, from the start of a run to its commit.
const PREVIOUS: &str = ".lcmdp.previous";
/// The lock file holds a process id: anything longer is not ours (it is read through the bounded reader, so a
/// fifo or a device put in its place cannot block or exhaust the run).
const MAX_LOCK_BYTES: u64 = 64;
/// The largest `COMPLETE` (or earlier list) read: one line per file of a run.
const MAX_LIST_BYTES: u64 = 16 << 20;

/// The fixed names of the files `lcmdp` writes into an output folder (`run`, `sweep`'s plots aside, `scaling`,
/// `tradeoff`, `collect`), and `policy-<k>.json` of `tradeoff --policies`: a file with one of these names in a
/// folder whose earlier run left no `COMPLETE` is taken for that run's and removed when a run commits. Names a
/// user may give an input (`model.drn`, `product.drn`, `jobs.json`, experiment files) are not in it: those go
/// only when a `COMPLETE` lists them.
pub(crate) const KNOWN: &[&str] = &[
    "report.json",
    "policy.json",
    "policy.csv",
    "plans.json",
    "induced.drn",
    "lp.mps",
    "terrain.png",
    "terrain.svg",
    "risk.png",
    "risk.svg",
    "regions.png",
    "regions.svg",
    "trajectories.png",
    "trajectories.svg",
    "policy_0.png",
    "policy_0.svg",
    "policy_1.png",
    "policy_1.svg",
    "policy_2.png",
    "policy_2.svg",
    "risks.png",
    "risks.svg",
    "lengths.png",
    "lengths.svg",
    "tradeoff.csv",
    "tradeoff.json",
    "tradeoff.png",
    "tradeoff.svg",
    "scaling.md",
    "scaling.csv",
    "scaling.png",
    "scaling.svg",
    "jobs.txt",
    "slurm.sh",
];

/// Whether `name` is one of the names `lcmdp` writes ([`KNOWN`], or `policy-<k>.json`).
fn is_known(name: &str) -> bool {
    KNOWN.contains(&name)
        || name
            .strip_prefix("policy-")
            .and_then(|r| r.strip_suffix(".json"))
            .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
}

/// An output folder being written.
pub(crate) struct Output {
    dir: PathBuf,
    stage: PathBuf,
    /// The files of the earlier runs (their `COMPLETE` lists).
    previous: BTreeSet<String>,
    /// Names this run writes straight into the folder (not staged), listed in its `COMPLETE`.
    adopted: RefCell<BTreeSet<String>>,
    /// Inputs of this run: never removed as an earlier run's file.
    protected: RefCell<Vec<PathBuf>>,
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

/// The names a list file (`COMPLETE`, `.lcmdp.previous`) holds: plain file names only (a line with a path
/// separator, `.` or `..` is not ours and is ignored). A missing or unreadable list is empty.
fn read_list(file: &Path) -> Vec<String> {
    let Ok(bytes) = lcmdp::files::read_bounded(file, MAX_LIST_BYTES) else { return Vec::new() };
    String::from_utf8_lossy(&bytes)
        .lines()
        .map(str::trim)
        .filter(|n| !n.is_empty() && *n != "." && *n != ".." && !n.contains(['/', '\\']))
        .map(str::to_string)
        .collect()
}

/// Whether `a` and `b` are the same file: the same canonical path, or (Unix) the same device and inode, so a
/// symbolic or hard link to a file is that file. `a` need not exist (then its folder's canonical path and its
/// name are compared).
pub(crate) fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b))
            && (x.dev(), x.ino()) == (y.dev(), y.ino())
        {
            return true;
        }
    }
    let canonical = |p: &Path| {
        std::fs::canonicalize(p).ok().or_else(|| {
            let parent = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            Some(std::fs::canonicalize(parent).ok()?.join(p.file_name()?))
        })
    };
    matches!((canonical(a), canonical(b)), (Some(x), Some(y)) if x == y)
}

impl Output {
    /// Creates `dir` if needed, checks that it can be written, takes its lock, sets the earlier runs' lists of
    /// files aside (`COMPLETE` is removed), removes stale staging folders, and opens a staging folder.
    ///
    /// # Errors
    /// [`Error::Input`] naming the folder: it is a file, cannot be written, or another run holds its lock.
    pub(crate) fn begin(dir: &Path) -> Result<Output, Error> {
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
        let mut out = Output {
            dir: dir.to_path_buf(),
            stage: dir.join(format!(".partial-{me}")),
            previous: BTreeSet::new(),
            adopted: RefCell::new(BTreeSet::new()),
            protected: RefCell::new(Vec::new()),
        };
        // The earlier runs' lists: the last finished run's COMPLETE and what runs that did not finish kept. They
        // are saved (atomically) before COMPLETE goes, so a run killed from here on loses nothing.
        out.previous.extend(read_list(&dir.join(PREVIOUS)));
        let complete = read_list(&dir.join(COMPLETE));
        if !complete.is_empty() {
            out.previous.extend(complete);
            let text: String = out.previous.iter().map(|n| format!("{n}\n")).collect();
            write_atomic(&dir.join(PREVIOUS), text.as_bytes()).map_err(|e| input(dir, &e))?;
        }
        match std::fs::remove_file(dir.join(COMPLETE)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(input(dir, &e)),
            _ => {}
        }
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
    pub(crate) fn dir(&self) -> &Path {
        &self.dir
    }

    /// The staging folder to write into (file names are kept when they move into place).
    pub(crate) fn stage(&self) -> &Path {
        &self.stage
    }

    /// Declares `name`, written straight into the folder rather than staged (a child run's subfolder), part of
    /// this run: it is listed in `COMPLETE` and not removed as an earlier run's.
    pub(crate) fn adopt(&self, name: &str) {
        self.adopted.borrow_mut().insert(name.to_string());
    }

    /// Declares `file` an input of this run: it is never removed as an earlier run's file, whatever its name.
    pub(crate) fn protect(&self, file: &Path) {
        self.protected.borrow_mut().push(file.to_path_buf());
    }

    /// Writes `bytes` as `name` in the staging folder.
    ///
    /// # Errors
    /// [`Error::Write`] naming the final file.
    pub(crate) fn write(&self, name: &str, bytes: &[u8]) -> Result<(), Error> {
        std::fs::write(self.stage.join(name), bytes).map_err(|e| write_error(&self.dir.join(name), &e))
    }

    /// Streams `name` into the staging folder through `f`.
    ///
    /// # Errors
    /// [`Error::Write`] naming the final file.
    pub(crate) fn write_with(
        &self,
        name: &str,
        f: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
    ) -> Result<(), Error> {
        use std::io::Write;
        let file = std::fs::File::create(self.stage.join(name)).map_err(|e| write_error(&self.dir.join(name), &e))?;
        let mut w = std::io::BufWriter::new(file);
        f(&mut w).and_then(|_| w.flush()).map_err(|e| write_error(&self.dir.join(name), &e))
    }

    /// The files of earlier runs in the folder that this run, writing `names`, does not write: those the
    /// earlier runs listed, and files with a [`KNOWN`] name; never this run's inputs, the lock, the lists or
    /// staging folders.
    fn stale(&self, names: &BTreeSet<String>) -> Vec<PathBuf> {
        let adopted = self.adopted.borrow();
        let protected = self.protected.borrow();
        let ours = |n: &str| names.contains(n) || adopted.contains(n);
        let internal = |n: &str| n == COMPLETE || n == LOCK || n == PREVIOUS || n.starts_with(".partial-");
        let mut out = Vec::new();
        let mut consider = |name: &str, listed: bool| {
            if ours(name) || internal(name) {
                return;
            }
            let path = self.dir.join(name);
            let Ok(meta) = std::fs::symlink_metadata(&path) else { return };
            // A folder goes only when a list names it (a child run's folder of `lcmdp scaling`).
            if meta.is_dir() && !listed {
                return;
            }
            if protected.iter().any(|p| same_file(&path, p)) {
                return;
            }
            out.push(path);
        };
        for name in &self.previous {
            consider(name, true);
        }
        if let Ok(entries) = std::fs::read_dir(&self.dir) {
            let mut known: Vec<String> = entries
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| is_known(n) && !self.previous.contains(n))
                .collect();
            known.sort();
            for name in &known {
                consider(name, false);
            }
        }
        out
    }

    /// Removes the earlier runs' files this run does not write, moves every staged file into place and writes
    /// `COMPLETE` last (the staged files and the adopted names). Returns the final paths of the staged files.
    ///
    /// # Errors
    /// [`Error::Write`] when a removal, a move or the marker fails (the marker is then not written).
    pub(crate) fn commit(self) -> Result<Vec<PathBuf>, Error> {
        let staged: BTreeSet<String> = std::fs::read_dir(&self.stage)
            .map_err(|e| write_error(&self.stage, &e))?
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        for path in self.stale(&staged) {
            let removed = match std::fs::symlink_metadata(&path) {
                Ok(m) if m.is_dir() => std::fs::remove_dir_all(&path),
                Ok(_) => std::fs::remove_file(&path),
                Err(_) => Ok(()),
            };
            removed.map_err(|e| write_error(&path, &format!("cannot remove this file of an earlier run: {e}")))?;
        }
        let mut done = Vec::with_capacity(staged.len());
        for n in &staged {
            let to = self.dir.join(n);
            // An earlier run's folder of the same name is replaced whole (a rename cannot replace a folder).
            if self.previous.contains(n) && std::fs::symlink_metadata(&to).is_ok_and(|m| m.is_dir()) {
                std::fs::remove_dir_all(&to).map_err(|e| write_error(&to, &e))?;
            }
            std::fs::rename(self.stage.join(n), &to).map_err(|e| write_error(&to, &e))?;
            done.push(to);
        }
        let mut listed: BTreeSet<String> = staged;
        listed.extend(self.adopted.borrow().iter().cloned());
        let list: String = listed.iter().map(|n| format!("{n}\n")).collect();
        let marker = self.stage.join(COMPLETE);
        std::fs::write(&marker, list).map_err(|e| write_error(&self.dir.join(COMPLETE), &e))?;
        std::fs::rename(&marker, self.dir.join(COMPLETE)).map_err(|e| write_error(&self.dir.join(COMPLETE), &e))?;
        let _ = std::fs::remove_file(self.dir.join(PREVIOUS));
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
    }
}

/// Writes one file all-or-nothing: into a temporary file beside it (`.NAME.partial-<pid>`), renamed over `file`
/// when complete; the temporary file is removed on failure.
///
/// # Errors
/// [`Error::Write`] naming `file`.
pub(crate) fn write_atomic(file: &Path, bytes: &[u8]) -> Result<(), Error> {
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

/// The first failure to write stdout, if any.
static STDOUT_ERROR: Mutex<Option<String>> = Mutex::new(None);

/// Whether stdout was closed when the command started ([`check_stdout`]).
static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

/// Notes a stdout that was closed when the command started. Rust's runtime reopens a closed descriptor 1 on
/// `/dev/null` before `main` (read and write, where a shell's `> /dev/null` opens it write-only), and its writes
/// then succeed: [`print_stdout`] is told here instead. Linux only (`/proc/self/fdinfo/1`); elsewhere a closed
/// stdout goes unnoticed. Call it first thing in `main`.
pub(crate) fn check_stdout() {
    let Ok(target) = std::fs::read_link("/proc/self/fd/1") else { return };
    let Ok(info) = std::fs::read_to_string("/proc/self/fdinfo/1") else { return };
    let flags = info.lines().find_map(|l| l.strip_prefix("flags:")).and_then(|f| u32::from_str_radix(f.trim(), 8).ok());
    // O_ACCMODE = 3, O_RDWR = 2.
    if target == Path::new("/dev/null") && flags.is_some_and(|f| f & 3 == 2) {
        STDOUT_CLOSED.store(true, Ordering::Relaxed);
    }
}

fn record_stdout_error(message: &str) {
    let mut slot = STDOUT_ERROR.lock().unwrap_or_else(|e| e.into_inner());
    slot.get_or_insert_with(|| message.to_string());
}

/// Prints `text` on stdout. A closed or full stdout does not stop the command (its files are written before
/// it prints): the failure is recorded, and `main` reports it and exits 4 ([`stdout_error`]). Every command
/// prints through here.
pub(crate) fn print_stdout(text: &str) {
    use std::io::Write;
    if text.is_empty() {
        return;
    }
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        record_stdout_error("it is closed (Bad file descriptor)");
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        record_stdout_error(&e.to_string());
    }
}

/// The error of the first write to stdout that failed ([`print_stdout`]), as [`Error::Write`] naming `stdout`.
pub(crate) fn stdout_error() -> Option<Error> {
    let slot = STDOUT_ERROR.lock().unwrap_or_else(|e| e.into_inner());
    slot.as_ref().map(|m| Error::Write { file: "stdout".into(), message: m.clone() })
}
