//! Sensors: the IMU ([`imu`]), the flow sensor ([`flow`]) and the target and obstacle
//! detection from the true geometry ([`detection`]), each with seeded noise from its own stream
//! ([`crate::rng`]); and the interface of a vision layer that measures them from rendered
//! frames instead ([`vision`]).

pub mod detection;
pub mod flow;
pub mod imu;
pub mod vision;

pub use detection::{DetectionParams, Detector, TargetSighting};
pub use flow::{AffineErrorModel, FlowOut, FlowSensor, FlowSensorMode, NoiseTable};
pub use imu::{Imu, ImuParams, ImuSample};
pub use vision::{FrameReport, FrameRequest, FrameSource, FrameVision, Source};
