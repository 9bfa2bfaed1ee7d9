//! The risk model: how likely a move fails, given the slope it climbs or descends.

use crate::{ConfigError, Error};

/// The failure model of a move between neighbouring cells, and the scale of the risk cost.
///
/// A move from cell `u` to a 4-neighbour `v` fails with probability
///
/// ```text
/// p_fail(u, v) = min(p_max, p_min + gain * |elev(v) - elev(u)| / run)
/// ```
///
/// where `run` is the horizontal distance between the cell centres in metres (the cell width for east-west
/// moves, its height for north-south moves, *at the grid's current resolution*: a resampled grid has larger
/// or smaller cells) and elevations are metres, so `|dh| / run` is the grade (rise over run; 0.1 = 10 %,
/// about 5.7°). Failure grows linearly with the grade, uphill and downhill alike (slipping, tipping, wheel
/// spin), from `p_min` on flat ground, and saturates at `p_max < 1` so that every move keeps a chance to
/// succeed. On failure the robot lands on a uniformly chosen 4-neighbour of `u` (see [`crate::build_world`]).
///
/// The risk cost of a move is `risk_scale * p_fail` (with the default 100, risk is the failure probability
/// in percent) and its length cost is 1.
///
/// The defaults are calibrated on the shipped Jacksboro map, whose grades between neighbours at native
/// resolution (~75 m x 92 m cells) have median 0.13 and 90th percentile 0.35 (a coarser resampling smooths
/// them): typical moves fail with probability 0.05 to 0.2 and the steepest hit `p_max`, and a risk-averse
/// path through the gentler cells pays a few units of risk per step (the paper reports 486.1 over 122.5 steps,
/// about 4 per step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiskModel {
    /// Failure probability of a move on flat ground. Default 0.01.
    pub p_min: f64,
    /// Added failure probability per unit of grade (per metre of rise per metre of run). Default 0.5.
    pub gain: f64,
    /// The largest failure probability, reached on steep slopes; must be below 1. Default 0.5.
    pub p_max: f64,
    /// Risk cost per unit of failure probability: the risk cost of a move is `risk_scale * p_fail`.
    /// Default 100 (percent).
    pub risk_scale: f64,
}

impl Default for RiskModel {
    fn default() -> Self {
        RiskModel { p_min: 0.01, gain: 0.5, p_max: 0.5, risk_scale: 100.0 }
    }
}

/// The largest risk cost a move may get, `risk_scale * p_max`: far beyond any meaningful scale, and small
/// enough that sums of costs over any number of moves a planner or simulation meets (and their squares, in
/// statistics) stay finite.
pub(crate) const MAX_RISK_COST: f64 = 1e100;

impl RiskModel {
    /// Checks the parameters: `0 <= p_min <= p_max < 1`, `gain >= 0`, `risk_scale >= 0`, all finite, and
    /// `risk_scale * p_max <= MAX_RISK_COST` (so that no risk cost, nor a sum of them, overflows).
    ///
    /// # Errors
    /// [`Error::Config`] naming the parameter and the range expected.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |field: &'static str, value: f64, expected: &'static str| {
            Err(ConfigError::RiskModel { field, value, expected }.into())
        };
        if !(self.p_min.is_finite() && (0.0..1.0).contains(&self.p_min)) {
            return bad("p_min", self.p_min, "a probability in [0, 1)");
        }
        if !(self.p_max.is_finite() && self.p_max >= self.p_min && self.p_max < 1.0) {
            return bad("p_max", self.p_max, "a probability in [p_min, 1)");
        }
        if !(self.gain.is_finite() && self.gain >= 0.0) {
            return bad("gain", self.gain, "a finite number >= 0");
        }
        if !(self.risk_scale.is_finite() && self.risk_scale >= 0.0) {
            return bad("risk_scale", self.risk_scale, "a finite number >= 0");
        }
        let top = self.risk_scale * self.p_max;
        if !(top.is_finite() && top <= MAX_RISK_COST) {
            return bad(
                "risk_scale",
                self.risk_scale,
                "a number with risk_scale * p_max <= 1e100 (risk costs overflow)",
            );
        }
        Ok(())
    }

    /// The failure probability of a move that changes elevation by `dh` metres over `run` metres.
    #[inline]
    pub fn p_fail(&self, dh: f64, run: f64) -> f64 {
        // `gain = 0` ignores the slope even if it overflowed to infinity (0 * inf would be NaN); a NaN or
        // infinite grade otherwise saturates at `p_max`.
        let slope = if self.gain > 0.0 { self.gain * dh.abs() / run } else { 0.0 };
        (self.p_min + slope).min(self.p_max)
    }

    /// The risk cost of a move that fails with probability `p_fail`.
    #[inline]
    pub fn risk_cost(&self, p_fail: f64) -> f64 {
        self.risk_scale * p_fail
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failure_grows_with_grade_and_saturates() {
        let m = RiskModel::default();
        // Flat: p_min. 9 m over 90 m is a grade of 0.1: 0.01 + 0.5 * 0.1 = 0.06, whichever the sign.
        assert_eq!(m.p_fail(0.0, 90.0), 0.01);
        assert!((m.p_fail(9.0, 90.0) - 0.06).abs() < 1e-15);
        assert!((m.p_fail(-9.0, 90.0) - 0.06).abs() < 1e-15);
        // A cliff (grade 10): capped at p_max.
        assert_eq!(m.p_fail(900.0, 90.0), 0.5);
        assert!((m.risk_cost(0.06) - 6.0).abs() < 1e-12);
    }

    #[test]
    fn invalid_parameters_are_named() {
        let e = RiskModel { p_max: 1.0, ..Default::default() }.validate().unwrap_err().to_string();
        assert_eq!(e, "world config: risk model: p_max is 1, expected a probability in [p_min, 1)");
        let e = RiskModel { gain: -1.0, ..Default::default() }.validate().unwrap_err().to_string();
        assert!(e.contains("gain is -1"), "{e}");
        let e = RiskModel { p_min: 0.6, ..Default::default() }.validate().unwrap_err().to_string();
        assert!(e.contains("p_max is 0.5"), "{e}");
        let e = RiskModel { risk_scale: f64::NAN, ..Default::default() }.validate().unwrap_err().to_string();
        assert!(e.contains("risk_scale is NaN"), "{e}");
        assert!(RiskModel::default().validate().is_ok());
        for v in [f64::INFINITY, f64::NEG_INFINITY] {
            let e = RiskModel { risk_scale: v, ..Default::default() }.validate().unwrap_err().to_string();
            assert!(e.contains(&format!("risk_scale is {v}")), "{e}");
            let e = RiskModel { gain: v, ..Default::default() }.validate().unwrap_err().to_string();
            assert!(e.contains(&format!("gain is {v}")), "{e}");
        }
        for field in ["p_min", "p_max"] {
            let mut m = RiskModel::default();
            *(if field == "p_min" { &mut m.p_min } else { &mut m.p_max }) = f64::NAN;
            let e = m.validate().unwrap_err().to_string();
            assert!(e.contains(&format!("{field} is NaN")), "{e}");
        }
    }

    #[test]
    fn risk_scales_whose_costs_overflow_are_rejected() {
        let e = RiskModel { risk_scale: 1e308, ..Default::default() }.validate().unwrap_err().to_string();
        // Huge values are written in scientific notation, not in their 309 digits.
        assert!(e.starts_with("world config: risk model: risk_scale is 1e308,"), "{e}");
        assert!(e.ends_with(", expected a number with risk_scale * p_max <= 1e100 (risk costs overflow)"), "{e}");
        assert!(RiskModel { risk_scale: f64::MAX, ..Default::default() }.validate().is_err());
        // The bound is on the largest cost: 2e100 * p_max 0.5 = 1e100 passes.
        let m = RiskModel { risk_scale: 2e100, ..Default::default() };
        assert!(m.validate().is_ok());
        assert!(m.risk_cost(m.p_fail(1e308, 1.0)).is_finite());
        // Overflowing slopes saturate (or are ignored with gain 0) instead of giving NaN.
        assert_eq!(m.p_fail(f64::INFINITY, 1.0), 0.5);
        assert_eq!(m.p_fail(f64::NAN, 1.0), 0.5);
        assert_eq!(RiskModel { gain: 0.0, ..m }.p_fail(f64::INFINITY, 1.0), 0.01);
    }
}
