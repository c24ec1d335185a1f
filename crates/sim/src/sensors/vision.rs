//! Vision in the loop: the simulator renders what the camera sees and a vision layer it does
//! not know measures it, through the contract of the `offrame` crate (re-exported here), and
//! [`Source`]: which inputs a scenario measures from the frames.

use serde::{Deserialize, Serialize};

pub use offrame::{
    FlowReport, FlowStats, FrameReport, FrameRequest, FrameSource, FrameVision, ObstacleReport,
    TargetReport,
};

/// What measures an input: the true geometry, or the rendered frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The true geometry (with the scenario's detection noise).
    #[default]
    Truth,
    /// The rendered frames (vision in the loop).
    Vision,
}

impl Source {
    /// Its name in scenarios and summaries.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Truth => "truth",
            Self::Vision => "vision",
        }
    }
}
