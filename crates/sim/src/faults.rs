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
