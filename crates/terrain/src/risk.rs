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

impl RiskModel {
    /// Checks the parameters: `0 <= p_min <= p_max < 1`, `gain >= 0`, `risk_scale >= 0`, all finite.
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
        Ok(())
    }

    /// The failure probability of a move that changes elevation by `dh` metres over `run` metres.
    #[inline]
    pub fn p_fail(&self, dh: f64, run: f64) -> f64 {
        (self.p_min + self.gain * dh.abs() / run).min(self.p_max)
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
    }
}
