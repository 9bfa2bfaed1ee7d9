//! A guard that runs faer sequentially while it lives (the crates above solve sparse LU systems with faer).

/// Sets faer's global parallelism to sequential while alive, and restores the previous setting on drop. faer's
/// sparse LU and its solves round differently on more threads; run under this guard, their numbers do not
/// depend on the number of threads.
///
/// ```
/// let seq = lcmdp::SequentialFaer::new();
/// assert!(matches!(faer::get_global_parallelism(), faer::Par::Seq));
/// drop(seq);
/// ```
#[derive(Debug)]
pub struct SequentialFaer(faer::Par);

impl SequentialFaer {
    /// Switches faer to sequential until the guard is dropped.
    #[allow(clippy::new_without_default)]
    pub fn new() -> Self {
        let previous = faer::get_global_parallelism();
        faer::set_global_parallelism(faer::Par::Seq);
        SequentialFaer(previous)
    }
}

impl Drop for SequentialFaer {
    fn drop(&mut self) {
        faer::set_global_parallelism(self.0);
    }
}
