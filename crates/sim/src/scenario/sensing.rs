//! `[sensing]`: what measures the target and the obstacles (the flow's sensor is `[flow]`), and
//! how the frames are rendered.

use crate::render::RenderMode;
use crate::sensors::vision::Source;
use serde::{Deserialize, Serialize};

/// What measures each input, and how frames are rendered.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sensing {
    /// The target's bearing: `truth` (the true geometry with `[detection]`'s noise, the
    /// paper's) or `vision` (the landing pad found in the frames).
    pub target: Source,
    /// The obstacles' bearings and flows: `truth` (the paper's) or `vision` (the regions of
    /// the frames whose motion departs from the ground's). From the frames, an obstacle's
    /// `gamma` starts when it is first seen, so its sphere of influence is `alpha` times the
    /// distance it is first seen from (the paper's `B_o` is `alpha` times the distance at the
    /// start); the detections fill the scenario's obstacle slots in the order they appear.
    pub obstacles: Source,
    /// How frames are rendered: `atlas` (ours) or `exact` (the reference).
    pub render: RenderMode,
    /// A target found with a lower confidence (0-1) is no measurement. Ours: 0.2 (a marker of
    /// about 18 px; ofvision's confidence).
    pub min_target_confidence: f64,
    /// The pad's corner refinement, view px: 0 (ours) sizes each marker's `cornerSubPix` window
    /// to its cells and its turn in the image; 1 to 20 is OpenCV's own subpixel refinement over
    /// that fixed half-window, 5 its default and ofvision's before
    /// (`ofvision::target::PadDetector::with_corner_window`). Ours: 0.
    pub pad_corner_window_px: u32,
}

/// The largest fixed corner window `sensing.pad_corner_window_px` takes, view px.
pub const MAX_PAD_CORNER_WINDOW_PX: u32 = 20;

impl Default for Sensing {
    fn default() -> Self {
        Self {
            target: Source::Truth,
            obstacles: Source::Truth,
            render: RenderMode::Atlas,
            min_target_confidence: 0.2,
            pad_corner_window_px: 0,
        }
    }
}
