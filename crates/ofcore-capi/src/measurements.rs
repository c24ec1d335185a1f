//! [`OfMeasurements`]: one step's measurements at the C boundary, and their conversion.

use crate::codes::{OF_FLOW_KIND_AFFINE, OF_FLOW_KIND_NED, OF_FLOW_KIND_NONE, OF_MAX_OBSTACLES};
use crate::params::BadCode;
use crate::OfVec3;
use ofcore::affine_flow::AffineDisplacement;
use ofcore::controller::{FlowSample, FrameImu, Measurements};
use ofcore::obstacle_avoidance::ObstacleMeasurement;
use ofcore::{Attitude, Mat2, Vec2};

/// One obstacle's measurement.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OfObstacleMeasurement {
    /// Non-zero when this slot was measured this step.
    pub valid: u8,
    /// `p_o`, body frame.
    pub bearing_body: OfVec3,
    /// `w_o`, NED, 1/s.
    pub w_ned_1_s: OfVec3,
}

/// Everything measured in one step. Start from [`crate::of_measurements_none`]. A `has_*` flag
/// is true when non-zero (any value).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfMeasurements {
    /// Non-zero when `q_body_to_ned_wxyz` is valid.
    pub has_attitude: u8,
    /// Attitude quaternion, body to NED, `[w, x, y, z]` (norm within 1 % of one, else refused).
    pub q_body_to_ned_wxyz: [f32; 4],
    /// Non-zero when `omega_body_rad_s` is valid.
    pub has_rates: u8,
    /// Body rates, rad/s.
    pub omega_body_rad_s: OfVec3,
    /// `OF_FLOW_KIND_NONE`, `OF_FLOW_KIND_NED` or `OF_FLOW_KIND_AFFINE` (any other value:
    /// `OF_ERR_BAD_INPUT`).
    pub flow_kind: u8,
    /// Translational flow, NED, 1/s.
    pub w_ned_1_s: OfVec3,
    /// `A`, row-major `[A_xx, A_xy, A_yx, A_yy]`.
    pub affine_a: [f32; 4],
    /// `b`, px.
    pub affine_b_px: [f32; 2],
    /// Frame interval of the affine sample, s.
    pub frame_dt_s: f32,
    /// Flow quality 0-255.
    pub flow_quality: u8,
    /// Non-zero when `frame_omega_body_rad_s` and `frame_q_body_to_ned_wxyz` hold the IMU of the
    /// affine sample's own frame interval: eq (28) then derotates with them, not with this
    /// step's attitude and rates (give them when the sample arrives late; `FrameImu` in the
    /// Rust docs).
    pub has_frame_imu: u8,
    /// Body rates averaged over the frame interval, rad/s.
    pub frame_omega_body_rad_s: OfVec3,
    /// Attitude at the second frame, body to NED, `[w, x, y, z]`.
    pub frame_q_body_to_ned_wxyz: [f32; 4],
    /// Non-zero when `target_bearing_body` is valid.
    pub has_target: u8,
    /// Target bearing, body frame.
    pub target_bearing_body: OfVec3,
    /// Obstacle slots.
    pub obstacles: [OfObstacleMeasurement; OF_MAX_OBSTACLES],
    /// Non-zero when `height_m` is valid: set it in the steps the height was measured in only
    /// (its rate flies a flow held near the ground), zero between.
    pub has_height: u8,
    /// Height above ground, m.
    pub height_m: f32,
    /// Age of the flow sample, s: from its frames' exposure (the later frame, on the IMU's
    /// clock) to this step; 0 when taken now. Predicted to the present when
    /// `params.delay.max_age_s > 0`; an age outside `[0, max_age_s]` refuses the sample.
    pub flow_age_s: f32,
    /// Age of the target bearing, s (as `flow_age_s`).
    pub target_age_s: f32,
}

impl OfMeasurements {
    /// Nothing measured.
    pub const NONE: Self = Self {
        has_attitude: 0,
        q_body_to_ned_wxyz: [1.0, 0.0, 0.0, 0.0],
        has_rates: 0,
        omega_body_rad_s: OfVec3::ZERO,
        flow_kind: OF_FLOW_KIND_NONE,
        w_ned_1_s: OfVec3::ZERO,
        affine_a: [1.0, 0.0, 0.0, 1.0],
        affine_b_px: [0.0; 2],
        frame_dt_s: 0.0,
        flow_quality: 0,
        has_frame_imu: 0,
        frame_omega_body_rad_s: OfVec3::ZERO,
        frame_q_body_to_ned_wxyz: [1.0, 0.0, 0.0, 0.0],
        has_target: 0,
        target_bearing_body: OfVec3::ZERO,
        obstacles: [OfObstacleMeasurement {
            valid: 0,
            bearing_body: OfVec3::ZERO,
            w_ned_1_s: OfVec3::ZERO,
        }; OF_MAX_OBSTACLES],
        has_height: 0,
        height_m: 0.0,
        flow_age_s: 0.0,
        target_age_s: 0.0,
    };
}

/// The affine sample. A frame IMU whose quaternion is not a rotation refuses the sample
/// (quality 0: counted as rejected), rather than derotating with this step's IMU instead.
fn affine_sample(c: &OfMeasurements) -> FlowSample {
    let [a11, a12, a21, a22] = c.affine_a;
    let [b1, b2] = c.affine_b_px;
    let frame_attitude = Attitude::from_wxyz(c.frame_q_body_to_ned_wxyz);
    let has_frame_imu = c.has_frame_imu != 0;
    FlowSample::Affine {
        displacement: AffineDisplacement {
            a: Mat2::new(a11, a12, a21, a22),
            b_px: Vec2::new(b1, b2),
        },
        frame_dt_s: c.frame_dt_s,
        quality: if has_frame_imu && frame_attitude.is_err() {
            0
        } else {
            c.flow_quality
        },
        frame_imu: frame_attitude
            .ok()
            .filter(|_| has_frame_imu)
            .map(|attitude| FrameImu {
                omega_body_rad_s: c.frame_omega_body_rad_s.into(),
                attitude,
            }),
    }
}

impl TryFrom<&OfMeasurements> for Measurements<OF_MAX_OBSTACLES> {
    type Error = BadCode;

    /// An attitude quaternion that is not one is a missing attitude (the controller holds the
    /// last); only a flow kind that names none is an error.
    fn try_from(c: &OfMeasurements) -> Result<Self, BadCode> {
        let flow = match c.flow_kind {
            OF_FLOW_KIND_NONE => FlowSample::Missing,
            OF_FLOW_KIND_NED => FlowSample::Ned {
                w_ned_1_s: c.w_ned_1_s.into(),
                quality: c.flow_quality,
            },
            OF_FLOW_KIND_AFFINE => affine_sample(c),
            _ => return Err(BadCode),
        };
        Ok(Self {
            attitude: (c.has_attitude != 0)
                .then(|| Attitude::from_wxyz(c.q_body_to_ned_wxyz).ok())
                .flatten(),
            omega_body_rad_s: (c.has_rates != 0).then(|| c.omega_body_rad_s.into()),
            flow,
            target_bearing_body: (c.has_target != 0).then(|| c.target_bearing_body.into()),
            obstacles: c.obstacles.map(|o| {
                (o.valid != 0).then(|| ObstacleMeasurement {
                    bearing_body: o.bearing_body.into(),
                    w_ned_1_s: o.w_ned_1_s.into(),
                })
            }),
            height_m: (c.has_height != 0).then_some(c.height_m),
            flow_age_s: c.flow_age_s,
            target_age_s: c.target_age_s,
        })
    }
}
