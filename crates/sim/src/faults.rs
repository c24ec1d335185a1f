//! Injected faults: their parameters (a scenario's `[faults]`) and their draws, every one from
//! the scenario's seed (stream `Faults`).

use crate::rng::{rng, Stream};
use crate::sensors::FlowOut;
use crate::vehicle::V3;
use serde::{Deserialize, Serialize};

/// Injected faults; every draw comes from the scenario's seed (stream `Faults`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Faults {
    /// Probability that a camera frame is lost (no flow sample, no target detection), in [0, 1).
    pub frame_drop_rate: f64,
    /// Probability that a flow sample is an outlier, in [0, 1).
    pub flow_outlier_rate: f64,
    /// Scale of an outlier: a Cauchy draw of this scale added to each flow component, 1/s (for
    /// frame-based sensors it enters `b` as `scale f dt` px).
    pub flow_outlier_scale_1_s: f64,
    /// Probability that the target is in view but not detected in a frame, in [0, 1).
    pub target_dropout_rate: f64,
    /// From this time on the flow sensor repeats its last sample (stuck), s; negative: never.
    pub flow_stuck_after_s: f64,
    /// Obstacles are detected only within this range, m; 0: always (the paper's assumption).
    pub obstacle_detection_range_m: f64,
    /// Probability that the camera's exposure changes at a frame, in [0, 1): an auto-exposure
    /// step (a cloud, the sun behind the vehicle's shadow, a bright roof entering the view).
    /// It changes the rendered frames only: vision in the loop.
    pub exposure_step_rate: f64,
    /// The exposure's largest departure from the scenario's own, as a ratio of the frame's
    /// brightness, 1 to 4: a step draws the new gain `max^u`, `u` uniform in [-1, 1] (1.25: from
    /// 1 / 1.25 to 25 % brighter), as an auto-exposure settles near the right exposure instead
    /// of wandering. One step between two frames is then at most `max^2` (a random walk of the
    /// gain instead, tried first, reached the bound of four after 120 steps and saturated the
    /// frames).
    pub exposure_gain_max: f64,
}

impl Default for Faults {
    fn default() -> Self {
        Self {
            frame_drop_rate: 0.0,
            flow_outlier_rate: 0.0,
            flow_outlier_scale_1_s: 0.0,
            target_dropout_rate: 0.0,
            flow_stuck_after_s: -1.0,
            obstacle_detection_range_m: 0.0,
            exposure_step_rate: 0.0,
            exposure_gain_max: 1.25,
        }
    }
}

impl Faults {
    /// Check the parameters; the error is `(key, reason)`.
    pub fn validate(&self) -> Result<(), (&'static str, &'static str)> {
        let rate = |x: f64| (0.0..1.0).contains(&x);
        if !rate(self.frame_drop_rate)
            || !rate(self.flow_outlier_rate)
            || !rate(self.target_dropout_rate)
            || !rate(self.exposure_step_rate)
        {
            return Err(("faults", "rates must be in [0, 1)"));
        }
        if !(self.flow_outlier_scale_1_s >= 0.0 && self.flow_outlier_scale_1_s.is_finite()) {
            return Err(("faults.flow_outlier_scale_1_s", "must be non-negative"));
        }
        if !self.flow_stuck_after_s.is_finite() {
            return Err((
                "faults.flow_stuck_after_s",
                "must be finite (negative: never)",
            ));
        }
        if !(self.obstacle_detection_range_m >= 0.0 && self.obstacle_detection_range_m.is_finite())
        {
            return Err((
                "faults.obstacle_detection_range_m",
                "must be non-negative (0: always)",
            ));
        }
        if !(1.0..=4.0).contains(&self.exposure_gain_max) {
            return Err((
                "faults.exposure_gain_max",
                "must be 1 to 4 (a ratio of brightness)",
            ));
        }
        Ok(())
    }
}

/// The fault draws of a run (stream `Faults` of the scenario's seed).
pub struct FaultState {
    faults: Faults,
    rng: rand_chacha::ChaCha8Rng,
    last_flow: Option<FlowOut>,
}

impl FaultState {
    /// The draws of `faults` from `seed`.
    pub fn new(faults: Faults, seed: u64) -> Self {
        Self {
            faults,
            rng: rng(seed, Stream::Faults),
            last_flow: None,
        }
    }

    /// The camera's new exposure gain when its exposure changes at this frame: `max^u`, `u`
    /// uniform in [-1, 1] (`max` [`Faults::exposure_gain_max`]). No draw at a rate of 0, so that
    /// a scenario without the fault draws what it drew before.
    pub fn exposure_step(&mut self) -> Option<f64> {
        let f = self.faults;
        if !self.chance(f.exposure_step_rate) {
            return None;
        }
        let u: f64 = rand::Rng::random_range(&mut self.rng, -1.0..=1.0);
        Some(f.exposure_gain_max.powf(u))
    }

    fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && rand::Rng::random::<f64>(&mut self.rng) < p
    }

    /// Whether this camera frame is lost.
    pub fn frame_lost(&mut self) -> bool {
        let p = self.faults.frame_drop_rate;
        self.chance(p)
    }

    /// Whether the target, in view, is missed in this frame.
    pub fn target_dropped(&mut self) -> bool {
        let p = self.faults.target_dropout_rate;
        self.chance(p)
    }

    fn cauchy(&mut self) -> f64 {
        let u: f64 = rand::Rng::random(&mut self.rng);
        (std::f64::consts::PI * (u - 0.5)).tan()
    }

    /// Outliers, then a stuck sensor.
    /// The flow sample after the outliers and the stuck sensor.
    pub fn flow(&mut self, t_s: f64, sample: FlowOut, f_px: f64) -> FlowOut {
        let f = self.faults;
        if f.flow_stuck_after_s >= 0.0 && t_s >= f.flow_stuck_after_s {
            if let Some(last) = self.last_flow {
                return last;
            }
        }
        let mut out = sample;
        if self.chance(f.flow_outlier_rate) {
            let s = f.flow_outlier_scale_1_s;
            out = match out {
                FlowOut::Ned(w) => {
                    FlowOut::Ned(w + V3::new(self.cauchy(), self.cauchy(), self.cauchy()) * s)
                }
                FlowOut::Affine(mut d, dt, q) => {
                    d.b_px.x += (self.cauchy() * s * f_px * dt) as f32;
                    d.b_px.y += (self.cauchy() * s * f_px * dt) as f32;
                    FlowOut::Affine(d, dt, q)
                }
            };
        }
        self.last_flow = Some(out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exposure_steps_are_checked_and_drawn_only_when_asked_for() {
        let with = |rate: f64, max: f64| Faults {
            exposure_step_rate: rate,
            exposure_gain_max: max,
            frame_drop_rate: 0.3,
            ..Faults::default()
        };
        assert!(with(0.04, 1.25).validate().is_ok());
        for (rate, max) in [
            (1.0, 1.25),
            (-0.1, 1.25),
            (0.04, 0.9),
            (0.04, 4.5),
            (0.04, f64::NAN),
        ] {
            assert!(with(rate, max).validate().is_err(), "{rate} {max}");
        }
        // At a rate of 0 nothing is drawn: the other faults' draws are what they were.
        let (mut a, mut b) = (
            FaultState::new(with(0.0, 2.0), 7),
            FaultState::new(with(0.0, 2.0), 7),
        );
        for _ in 0..200 {
            assert_eq!(b.exposure_step(), None);
            assert_eq!(a.frame_lost(), b.frame_lost());
        }
    }

    #[test]
    fn an_exposure_step_draws_a_gain_within_its_bounds_symmetric_in_log() {
        let faults = Faults {
            exposure_step_rate: 0.5,
            exposure_gain_max: 1.25,
            ..Faults::default()
        };
        let mut s = FaultState::new(faults, 11);
        let gains: Vec<f64> = (0..2000).filter_map(|_| s.exposure_step()).collect();
        // Binomial(2000, 0.5): 1000 +- 22 (1 sigma).
        assert!((900..1100).contains(&gains.len()), "{} steps", gains.len());
        assert!(gains.iter().all(|g| (1.0 / 1.25..=1.25).contains(g)));
        // ln g = u ln 1.25, u uniform in [-1, 1]: mean 0, sd 0.129 a step, 0.004 over 1000.
        let mean_ln = gains.iter().map(|g| g.ln()).sum::<f64>() / gains.len() as f64;
        assert!(mean_ln.abs() < 0.02, "{mean_ln}");
        let (lo, hi) = gains
            .iter()
            .fold((f64::MAX, 0.0f64), |(l, h), g| (l.min(*g), h.max(*g)));
        assert!(lo < 0.82 && hi > 1.22, "{lo} {hi}");
    }
}
