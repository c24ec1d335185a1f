//! Sensors: the IMU ([`imu`]), the flow sensor ([`flow`]) and the target and obstacle
//! detection ([`detection`]), each with seeded noise from its own stream ([`crate::rng`]); and
//! the interface of an image estimator for vision in the loop ([`FrameEstimator`]).

pub mod detection;
pub mod flow;
pub mod imu;

pub use detection::{DetectionParams, Detector, TargetSighting};
pub use flow::{AffineErrorModel, FlowOut, FlowSensor, FlowSensorMode, NoiseTable};
pub use imu::{Imu, ImuParams, ImuSample};

use ofcore::affine_flow::AffineDisplacement;
use ofio::GrayImage;

/// An image estimator of the affine displacement `A|b` between two rendered sections (centred
/// coordinates, eq (24)), for vision in the loop.
pub trait FrameEstimator {
    /// `A|b` from `prev` to `curr` with its quality (0-255), or `None` when it fails.
    fn estimate_frames(
        &mut self,
        prev: &GrayImage,
        curr: &GrayImage,
    ) -> Option<(AffineDisplacement, u8)>;
}
