//! Sample summaries with 95% confidence intervals.

/// The two-sided 95% normal quantile used by every interval here.
pub const Z95: f64 = 1.96;

/// The mean of a sample with its standard deviation and a normal 95% confidence interval of the mean.
///
/// `ci95 = mean -+ 1.96 * std_dev / sqrt(n)`; `std_dev` is the sample standard deviation (divisor `n - 1`,
/// 0 for a single sample). An empty sample gives NaN everywhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (divisor `n - 1`).
    pub std_dev: f64,
    /// `[mean - 1.96 sd / sqrt(n), mean + 1.96 sd / sqrt(n)]`.
    pub ci95: [f64; 2],
}

impl Summary {
    /// The summary of a slice of samples (Welford's one-pass algorithm).
    pub fn from_samples(samples: &[f64]) -> Summary {
        let mut m = Moments::default();
        for &x in samples {
            m.push(x);
        }
        m.summary()
    }

    /// The standard error of the mean, `std_dev / sqrt(n)`, recovered from the interval.
    pub fn std_error(&self) -> f64 {
        (self.ci95[1] - self.ci95[0]) / (2.0 * Z95)
    }
}

/// A proportion with its Wilson score 95% interval (which, unlike the normal interval, stays inside [0, 1]
/// and is sensible for proportions near 0 or 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proportion {
    /// The observed proportion `successes / n` (NaN for `n = 0`).
    pub p: f64,
    /// The Wilson score interval at z = 1.96 (`[0, 1]` for `n = 0`).
    pub ci95: [f64; 2],
}

impl Proportion {
    /// The proportion `successes / n` with its Wilson score interval:
    /// `(p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`.
    pub fn wilson(successes: usize, n: usize) -> Proportion {
        if n == 0 {
            return Proportion { p: f64::NAN, ci95: [0.0, 1.0] };
        }
        let nf = n as f64;
        let p = successes as f64 / nf;
        let z2 = Z95 * Z95;
        let denom = 1.0 + z2 / nf;
        let center = (p + z2 / (2.0 * nf)) / denom;
        let half = Z95 / denom * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
        Proportion { p, ci95: [(center - half).max(0.0), (center + half).min(1.0)] }
    }
}

/// Whether `value` lies in the closed interval `ci` (`ci[0] <= value <= ci[1]`).
pub fn within(value: f64, ci: [f64; 2]) -> bool {
    ci[0] <= value && value <= ci[1]
}

/// Running count, mean and sum of squared deviations (Welford), mergeable in a fixed order (Chan et al.), so
/// block-wise parallel sums are reproducible.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Moments {
    n: u64,
    mean: f64,
    m2: f64,
}

impl Moments {
    #[inline]
    pub(crate) fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Adds the samples of `other` (which come after those of `self`).
    pub(crate) fn merge(&mut self, other: &Moments) {
        if other.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *other;
            return;
        }
        let n = self.n + other.n;
        let d = other.mean - self.mean;
        self.mean += d * other.n as f64 / n as f64;
        self.m2 += other.m2 + d * d * (self.n as f64 * other.n as f64 / n as f64);
        self.n = n;
    }

    pub(crate) fn summary(&self) -> Summary {
        if self.n == 0 {
            return Summary { mean: f64::NAN, std_dev: f64::NAN, ci95: [f64::NAN, f64::NAN] };
        }
        let sd = if self.n > 1 { (self.m2.max(0.0) / (self.n - 1) as f64).sqrt() } else { 0.0 };
        let half = Z95 * sd / (self.n as f64).sqrt();
        Summary { mean: self.mean, std_dev: sd, ci95: [self.mean - half, self.mean + half] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_of_a_small_sample() {
        // By hand: 1, 2, 3, 4 has mean 2.5, squared deviations 2.25 + 0.25 + 0.25 + 2.25 = 5, variance 5/3,
        // sd = 1.290994..., half width 1.96 * sd / 2 = 1.265174...
        let s = Summary::from_samples(&[1.0, 2.0, 3.0, 4.0]);
        assert!((s.mean - 2.5).abs() < 1e-15);
        assert!((s.std_dev - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        let half = 1.96 * (5.0f64 / 3.0).sqrt() / 2.0;
        assert!((s.ci95[0] - (2.5 - half)).abs() < 1e-14 && (s.ci95[1] - (2.5 + half)).abs() < 1e-14);
        assert!((s.std_error() - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-14);
        // One sample: no spread.
        assert_eq!(Summary::from_samples(&[7.0]), Summary { mean: 7.0, std_dev: 0.0, ci95: [7.0, 7.0] });
        assert!(Summary::from_samples(&[]).mean.is_nan());
    }

    #[test]
    fn merged_moments_equal_one_pass_moments() {
        // Chan's merge must agree with a single Welford pass over the concatenation.
        let xs: Vec<f64> = (0..50).map(|i| ((i * 37) % 11) as f64 * 0.5 + 1.0).collect();
        let whole = Summary::from_samples(&xs);
        let mut a = Moments::default();
        let mut b = Moments::default();
        xs[..17].iter().for_each(|&x| a.push(x));
        xs[17..].iter().for_each(|&x| b.push(x));
        a.merge(&b);
        let merged = a.summary();
        assert!((merged.mean - whole.mean).abs() < 1e-12);
        assert!((merged.std_dev - whole.std_dev).abs() < 1e-12);
    }

    #[test]
    fn wilson_interval_matches_textbook_values() {
        // 50 of 100: the interval is symmetric around 0.5, half width
        // 1.96 / (1 + 3.8416/100) * sqrt(0.25/100 + 3.8416/40000) = 0.096170..., i.e. [0.4038, 0.5962] (the
        // value in Newcombe 1998, table I, rounded to 4 places).
        let w = Proportion::wilson(50, 100);
        assert_eq!(w.p, 0.5);
        assert!((w.ci95[0] - 0.40383).abs() < 1e-4 && (w.ci95[1] - 0.59617).abs() < 1e-4, "{w:?}");
        // 0 of n: the lower end is 0 and the upper end z^2 / (n + z^2) = 3.8416 / 103.8416.
        let w = Proportion::wilson(0, 100);
        assert_eq!(w.ci95[0], 0.0);
        assert!((w.ci95[1] - 3.8416 / 103.8416).abs() < 1e-12);
        // n of n mirrors it.
        let w = Proportion::wilson(100, 100);
        assert!((w.ci95[0] - 100.0 / 103.8416).abs() < 1e-12 && (w.ci95[1] - 1.0).abs() < 1e-12, "{w:?}");
        assert_eq!(Proportion::wilson(0, 0).ci95, [0.0, 1.0]);
    }

    #[test]
    fn within_is_a_closed_interval() {
        assert!(within(1.0, [1.0, 2.0]) && within(2.0, [1.0, 2.0]) && within(1.5, [1.0, 2.0]));
        assert!(!within(0.999, [1.0, 2.0]) && !within(f64::NAN, [1.0, 2.0]));
    }
}
