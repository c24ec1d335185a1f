//! The contract between a camera's frames and a vision layer, below both the simulator and
//! the flight runtime: whoever has the frames (the simulator's renderer, a real camera, a
//! recorded folder) offers them as a [`FrameSource`]; a vision layer ([`FrameVision`]:
//! ofvision's pipeline) asks for the views it wants and reports what it measured in them
//! ([`FrameReport`]).
//!
//! Each camera frame the owner calls [`FrameVision::frame`] with what to measure
//! ([`FrameRequest`]) and a [`FrameSource`] that draws the section and any other view of the
//! image on demand. The owner turns the report into the controller's measurements: the affine
//! displacement through eq (28), the target's pixel into a bearing through the camera model,
//! an obstacle's region into `p_o` and `w_o` through ofcore's [`ofcore::obstacle_flow`].

use ofcore::affine_flow::AffineDisplacement;
use ofcore::obstacle_flow::ObstacleRegion;
use ofio::{GrayImage, View};

pub mod slots;
pub mod wire;

/// What the owner of the frames asks of one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameRequest {
    /// The frame's time (its exposure), s.
    pub t_s: f64,
    /// Estimate the ground's affine displacement from the last frame measured.
    pub flow: bool,
    /// Find the target.
    pub target: bool,
    /// Find the obstacles.
    pub obstacles: bool,
    /// Time since the last frame measured, s (two frame intervals after a lost frame).
    pub interval_s: f64,
    /// The body rates averaged over that interval (the gyros'), rad/s.
    pub omega_body_rad_s: [f64; 3],
    /// The camera's focal length, px (the ideal pinhole's, with a lens).
    pub f_px: f64,
    /// The image's size, px.
    pub image_px: (u32, u32),
    /// The real lens the frames are seen through, if not the pinhole of `f_px`. Views
    /// ([`FrameSource::view`]) are then in sensor pixels from the image centre, and the
    /// report's displacement, regions and target pixel in the ideal pinhole's pixels (the
    /// vision layer undistorts).
    pub lens: Option<ofio::Lens>,
}

/// Renders the current frame's views.
pub trait FrameSource {
    /// The central section the flow is estimated on.
    fn section(&mut self) -> GrayImage;
    /// Any view of the image; `None` for a view that cannot be drawn.
    fn view(&mut self, view: &View) -> Option<GrayImage>;
}

/// The flow estimate of a frame pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowReport {
    /// `A|b` (centred section coordinates).
    pub displacement: AffineDisplacement,
    /// Quality 1-255.
    pub quality: u8,
}

/// The estimator's evidence on a pair, accepted or not (for the vision log).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FlowStats {
    /// Tracks that survived the forward-backward check.
    pub tracked: u32,
    /// Inliers of the fit.
    pub inliers: u32,
    /// The fit's rms residual, px.
    pub residual_px: Option<f64>,
    /// Time of the estimate, ms.
    pub ms: f64,
    /// Why the estimate was refused.
    pub failure: Option<String>,
}

/// The target found in a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetReport {
    /// Its pixel, camera pixels from the principal point (the ideal pinhole's, with a lens).
    pub pixel: (f64, f64),
    /// Confidence, 0 to 1.
    pub confidence: f64,
    /// Its scale: camera pixels a metre of the pad where it is seen (a height from it).
    pub px_per_m: f64,
}

/// An obstacle found in a frame pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleReport {
    /// The vision layer's id of it (the same while it tracks it).
    pub id: u64,
    /// Its region and the region's displacement from the last frame, camera pixels (the ideal
    /// pinhole's, with a lens).
    pub region: ObstacleRegion,
    /// Tracks in the region.
    pub features: u32,
}

/// What a frame gave.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameReport {
    /// The flow estimate, when asked for and accepted.
    pub flow: Option<FlowReport>,
    /// The estimator's evidence, when asked for and a pair was there.
    pub flow_stats: Option<FlowStats>,
    /// The target, when asked for and found.
    pub target: Option<TargetReport>,
    /// Why the target was not found, when asked for.
    pub target_miss: Option<String>,
    /// The obstacles, when asked for.
    pub obstacles: Vec<ObstacleReport>,
    /// Time finding the target and the obstacles, ms.
    pub detect_ms: f64,
}

/// A vision layer.
pub trait FrameVision {
    /// Measure this frame: render what it needs through `source`.
    fn frame(&mut self, request: &FrameRequest, source: &mut dyn FrameSource) -> FrameReport;
}
