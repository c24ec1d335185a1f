//! What the controller is given each step: the measurements (each may be missing) and the mode.

use crate::affine_flow::AffineDisplacement;
use crate::obstacle_avoidance::{ObstacleMeasurement, DEFAULT_OBSTACLE_CAPACITY};
use crate::{Attitude, Vec3};

/// One flow measurement.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum FlowSample {
    /// No new flow this step.
    #[default]
    Missing,
    /// The translational flow `w = -v/d` already computed (eq (5), or a flow sensor), NED, 1/s,
    /// with its quality (0-255).
    Ned {
        /// `w`, NED, 1/s.
        w_ned_1_s: Vec3,
        /// Quality, 0 (invalid) to 255.
        quality: u8,
    },
    /// The affine displacement of the image section between two frames `frame_dt_s` apart, to
    /// be turned into `w*` by eq (28): with the IMU of the frame interval when given, else with
    /// this step's attitude and rates.
    Affine {
        /// `A|b`.
        displacement: AffineDisplacement,
        /// Frame interval, s.
        frame_dt_s: f32,
        /// Quality, 0 (invalid) to 255.
        quality: u8,
        /// The IMU over the frame interval. Give it when the sample reaches the controller
        /// later than the frames were taken (see [`FrameImu`]).
        frame_imu: Option<FrameImu>,
    },
}

/// The IMU over the interval of an affine flow sample, for eq (28)'s derotation.
///
/// Eq (28) removes the rotation `Omega` the camera turned through between the two frames. The
/// paper evaluates it with the current rates; that is exact only when the sample is used the
/// moment its second frame is taken. A sample that arrives `tau` late (image processing,
/// transport) derotated with the rates of `tau` later removes the wrong rotation, and the
/// error grows with the attitude loop's activity. In `ofsim`'s latency campaigns this, not the
/// delay of the translational flow itself, cost most of the landings (`ofsim campaign
/// data/scenarios/noisy_tracking.toml --profiles latency --levels 0.03,0.05,0.08 --runs 1000`:
/// 82.7 %, 29.7 %, 3.1 % land with this step's IMU; 99.9 %, 94.0 %, 59.3 % with the frame's).
/// Flow sensors report the gyro integrated over their own interval for this reason (PX4's
/// `OPTICAL_FLOW_RAD`). Not in the paper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameImu {
    /// The body rates averaged over the frame interval (the gyro integrated from the first frame
    /// to the second, over `frame_dt_s`), rad/s.
    pub omega_body_rad_s: Vec3,
    /// The attitude, body to NED, at the second frame.
    pub attitude: Attitude,
}

/// Everything measured in one step. Each entry may be missing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurements<const N: usize = DEFAULT_OBSTACLE_CAPACITY> {
    /// `R`, body to NED (IMU).
    pub attitude: Option<Attitude>,
    /// `Omega`, body frame, rad/s (IMU).
    pub omega_body_rad_s: Option<Vec3>,
    /// The flow.
    pub flow: FlowSample,
    /// `p`, the target's bearing in the body frame (need not be unit).
    pub target_bearing_body: Option<Vec3>,
    /// Obstacle `i`'s bearing and flow, slot by slot.
    pub obstacles: [Option<ObstacleMeasurement>; N],
    /// Height above ground, m: the constant-flow mode's vertical hold flies on it, and below
    /// `no_flow.hold_below_m` a lost flow is held instead of climbing, its vertical part from
    /// the heights' rate ([`crate::height_flow`]) while it is older than the last height (a
    /// height from the pad: [`crate::marker_height`]). Give it in the steps it was measured
    /// in (`None` between), so that its rate is taken over the right interval.
    pub height_m: Option<f32>,
    /// Age of this step's flow sample, s: from its frames' exposure (the later frame's
    /// timestamp, on the IMU's clock) to this step. 0: taken now. With
    /// `params.delay.max_age_s > 0` a late sample is predicted to the present
    /// ([`crate::delay_prediction`]); an age that is not a number in `[0, max_age_s]` refuses it.
    pub flow_age_s: f32,
    /// Age of this step's target bearing, s (as `flow_age_s`).
    pub target_age_s: f32,
}

impl<const N: usize> Measurements<N> {
    /// Nothing measured.
    pub fn none() -> Self {
        Self {
            attitude: None,
            omega_body_rad_s: None,
            flow: FlowSample::Missing,
            target_bearing_body: None,
            obstacles: [None; N],
            height_m: None,
            flow_age_s: 0.0,
            target_age_s: 0.0,
        }
    }
}

/// The control mode. Its discriminant is its code at the C ABI ([`Mode::from_code`]).
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Mode {
    /// Eq (9).
    #[default]
    Tracking = 0,
    /// Eq (13)/(18).
    TrackingWithAvoidance = 1,
    /// Eq (29) with the vertical hold.
    ConstantFlow = 2,
    /// Flow braking, `u = -m g e_z + m k_P w`: holds the velocity at zero.
    Hover = 3,
}

impl Mode {
    /// Every mode, in code order.
    pub const ALL: [Self; 4] = [
        Self::Tracking,
        Self::TrackingWithAvoidance,
        Self::ConstantFlow,
        Self::Hover,
    ];

    /// The mode of a code (its discriminant), `None` for any other value.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|m| *m as u8 == code)
    }
}
