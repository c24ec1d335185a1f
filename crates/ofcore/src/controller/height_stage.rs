//! The height stage: the measured height validated, held between frames (the pad's heights
//! come at the camera's rate), and its rate as a vertical flow ([`crate::height_flow`]).

use super::hold::Held;
use super::params::ControllerParams;
use super::status::Status;
use crate::height_flow::HeightFlow;

/// The measured height in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HeightNow {
    /// This step's height, m, when valid.
    pub fresh_m: Option<f32>,
    /// The last valid height, m, while held (`hold.target_s`).
    pub held_m: Option<f32>,
    /// Time since it was measured, s.
    pub age_s: f32,
    /// `w_z` from the heights' rate, 1/s.
    pub w_z_1_s: Option<f32>,
}

/// The stage's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HeightStage {
    held: Held<f32>,
    rate: HeightFlow,
}

impl HeightStage {
    /// The rate low-passed at `cutoff_hz` (the flow's).
    pub const fn new(cutoff_hz: f32) -> Self {
        Self {
            held: Held::empty(),
            rate: HeightFlow::new(cutoff_hz),
        }
    }

    /// This step's height (`None` when none was measured) in, over `dt_s`; a height outside
    /// `(0, validity.max_height_m]` is refused and counted.
    pub fn update<const N: usize>(
        &mut self,
        height_m: Option<f32>,
        dt_s: f32,
        p: &ControllerParams<N>,
        status: &mut Status,
    ) -> HeightNow {
        let fresh_m = height_m.filter(|h| *h > 0.0 && *h <= p.validity.max_height_m);
        status.reject(height_m.is_some() && fresh_m.is_none());
        let (held_m, _) = self.held.step(fresh_m, dt_s, p.hold.target_s);
        HeightNow {
            fresh_m,
            held_m,
            age_s: self.held.age_s(),
            w_z_1_s: self.rate.update(fresh_m, dt_s, p.hold.target_s),
        }
    }
}
