//! A guard that runs faer sequentially while it lives (the crates above solve sparse LU systems with faer).

use std::sync::Mutex;

/// How many [`SequentialFaer`] guards are alive, and the parallelism to restore when the last one drops.
static GUARDS: Mutex<(usize, Option<faer::Par>)> = Mutex::new((0, None));

/// Sets faer's global parallelism to sequential while alive, and restores the previous setting when the last
/// live guard drops. faer's sparse LU and its solves round differently on more threads; run under this guard,
/// their numbers do not depend on the number of threads. Guards may live on several threads at once (the
/// evaluations of a mixture's plans run in parallel): faer's setting is global, so the guards count
/// themselves, and only the first one saves the setting and only the last one restores it.
///
/// ```
/// let seq = lcmdp::SequentialFaer::new();
/// assert!(matches!(faer::get_global_parallelism(), faer::Par::Seq));
/// drop(seq);
/// ```
#[derive(Debug)]
pub struct SequentialFaer(());

impl SequentialFaer {
    /// Switches faer to sequential until the last live guard is dropped.
    #[allow(clippy::new_without_default)]
    pub fn new() -> Self {
        let mut g = GUARDS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if g.0 == 0 {
            g.1 = Some(faer::get_global_parallelism());
            faer::set_global_parallelism(faer::Par::Seq);
        }
        g.0 += 1;
        SequentialFaer(())
    }
}

impl Drop for SequentialFaer {
    fn drop(&mut self) {
        let mut g = GUARDS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        g.0 -= 1;
        if g.0 == 0
            && let Some(previous) = g.1.take()
        {
            faer::set_global_parallelism(previous);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlapping_guards_keep_faer_sequential_until_the_last_one_drops() {
        // The interleaving that two parallel evaluations can produce: a second guard made while the first
        // lives, the first dropped before the second. With one saved setting per guard, the first drop
        // restored the parallel setting under the second guard's solve, and the second drop left faer
        // sequential for good.
        // Parallel before the guards, whatever faer's default, so that a wrong restore is seen.
        let before = faer::get_global_parallelism();
        faer::set_global_parallelism(faer::Par::rayon(2));
        let a = SequentialFaer::new();
        let b = SequentialFaer::new();
        drop(a);
        assert!(matches!(faer::get_global_parallelism(), faer::Par::Seq));
        drop(b);
        assert_eq!(format!("{:?}", faer::get_global_parallelism()), format!("{:?}", faer::Par::rayon(2)));
        faer::set_global_parallelism(before);
    }
}
