//! Sensors: the IMU, the camera with its target detection, the obstacle sensing and the flow
//! sensor, each with seeded noise. Every random draw comes from a [`ChaCha8Rng`] seeded from the
//! scenario's seed and a fixed stream per sensor, so that adding one sensor never shifts
//! another's draws and the same seed gives the same run, bit for bit.

use crate::vehicle::{VehicleState, V3};
use nalgebra::UnitQuaternion;
use ofcore::affine_flow::AffineDisplacement;
use ofcore::Attitude;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// The random streams of the sensors (stream ids of [`ChaCha8Rng`]).
#[derive(Debug, Clone, Copy)]
pub enum Stream {
    /// IMU noise and bias.
    Imu = 1,
    /// Flow noise.
    Flow = 2,
    /// Target detection noise.
    Target = 3,
    /// Obstacle sensing noise.
    Obstacles = 4,
    /// Wind gusts.
    Wind = 5,
    /// Random starts and fault draws of campaigns.
    Campaign = 6,
    /// The procedural texture and the rendered frames' noise.
    Render = 7,
    /// Fault draws (dropped frames, outliers, dropouts).
    Faults = 8,
}

/// A generator for `stream` of the scenario's `seed`.
pub fn rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream as u64);
    r
}

/// A standard normal draw.
#[inline]
pub fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

fn gauss3(rng: &mut ChaCha8Rng) -> V3 {
    V3::new(gauss(rng), gauss(rng), gauss(rng))
}

/// The pinhole camera: at the centre of mass on the body axes, looking along `+z_b`; image x
/// along body x, image y along body y (ofcore's convention).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraParams {
    /// Focal length, px. Ours: 300 px (the paper does not give its camera). With the image below
    /// it sees 56.3 deg off-axis along x and y, 64.7 deg along the diagonals: the paper's start
    /// `[20; 20; -20]` puts the target 54.7 deg off the vertical, and accelerating towards it
    /// tilts the camera away by up to 6 deg, so a narrower lens loses the target at once.
    pub f_px: f64,
    /// Image width, px. Ours: 900.
    pub width_px: u32,
    /// Image height, px. Ours: 900.
    pub height_px: u32,
    /// Side of the central section the flow is estimated on, px. Paper: 200.
    pub section_px: u32,
    /// Frame rate, Hz. Ours: 25 (the paper does not give it).
    pub rate_hz: f64,
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            f_px: 300.0,
            width_px: 900,
            height_px: 900,
            section_px: 200,
            rate_hz: 25.0,
        }
    }
}

impl CameraParams {
    /// Half field of view along x and y, rad.
    pub fn half_fov_rad(&self) -> (f64, f64) {
        (
            (0.5 * f64::from(self.width_px) / self.f_px).atan(),
            (0.5 * f64::from(self.height_px) / self.f_px).atan(),
        )
    }

    /// The pixel (from the principal point) of a body-frame direction, if it is in the image.
    pub fn project(&self, p_body: &V3) -> Option<(f64, f64)> {
        if p_body.z.is_nan() || p_body.z <= 1e-9 {
            return None;
        }
        let (u, v) = (
            self.f_px * p_body.x / p_body.z,
            self.f_px * p_body.y / p_body.z,
        );
        let inside =
            u.abs() <= 0.5 * f64::from(self.width_px) && v.abs() <= 0.5 * f64::from(self.height_px);
        inside.then_some((u, v))
    }

    /// Check the parameters.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.f_px > 0.0 && self.f_px.is_finite()) {
            return Err("camera.f_px must be positive".into());
        }
        if self.width_px == 0 || self.height_px == 0 || self.section_px == 0 {
            return Err("camera image and section sizes must be positive".into());
        }
        if self.section_px > self.width_px.min(self.height_px) {
            return Err("camera.section_px is larger than the image".into());
        }
        if !(self.rate_hz > 0.0 && self.rate_hz.is_finite()) {
            return Err("camera.rate_hz must be positive".into());
        }
        Ok(())
    }
}

/// IMU noise: attitude and gyro.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ImuParams {
    /// Attitude noise per axis (small rotation), rad, 1 sigma. Paper's scenarios: 0.
    pub attitude_noise_rad: f64,
    /// Gyro white noise per axis, rad/s, 1 sigma. Paper's scenarios: 0.
    pub gyro_noise_rad_s: f64,
    /// Gyro bias per axis, rad/s: a constant drawn once per run with this sigma.
    pub gyro_bias_sigma_rad_s: f64,
}

/// What the IMU reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Attitude, body to NED.
    pub attitude: Attitude,
    /// Body rates, rad/s.
    pub omega_body_rad_s: V3,
}

/// The IMU.
#[derive(Debug, Clone)]
pub struct Imu {
    params: ImuParams,
    bias_rad_s: V3,
    rng: ChaCha8Rng,
}

impl Imu {
    /// An IMU with its bias drawn from `seed`.
    pub fn new(params: ImuParams, seed: u64) -> Self {
        let mut rng = rng(seed, Stream::Imu);
        let bias_rad_s = gauss3(&mut rng) * params.gyro_bias_sigma_rad_s;
        Self {
            params,
            bias_rad_s,
            rng,
        }
    }

    /// The gyro bias of this run, rad/s.
    pub fn bias_rad_s(&self) -> V3 {
        self.bias_rad_s
    }

    /// One sample of the true state.
    pub fn sample(&mut self, s: &VehicleState) -> ImuSample {
        let mut q = s.q_body_to_ned;
        if self.params.attitude_noise_rad > 0.0 {
            q *= UnitQuaternion::new(gauss3(&mut self.rng) * self.params.attitude_noise_rad);
        }
        let mut omega = s.omega_body_rad_s + self.bias_rad_s;
        if self.params.gyro_noise_rad_s > 0.0 {
            omega += gauss3(&mut self.rng) * self.params.gyro_noise_rad_s;
        }
        let qq = q.quaternion();
        let attitude = Attitude::from_wxyz([qq.w as f32, qq.i as f32, qq.j as f32, qq.k as f32])
            .unwrap_or_default();
        ImuSample {
            attitude,
            omega_body_rad_s: omega,
        }
    }
}

/// The rows of the paper's Table I: the error model of eq (25) for `A|b`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseTable {
    /// ONERA's EVA library (the paper's flight choice).
    Eva,
    /// OpenCV: Harris + estimateRigidTransform.
    Opencv,
}

/// Mean and standard deviation of the errors of `(A_xx, A_xy, A_yx, A_yy)` and `(b_x, b_y)` (px).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AffineErrorModel {
    /// Means of the A errors.
    pub mean_a: [f64; 4],
    /// Standard deviations of the A errors.
    pub sigma_a: [f64; 4],
    /// Means of the b errors, px.
    pub mean_b_px: [f64; 2],
    /// Standard deviations of the b errors, px.
    pub sigma_b_px: [f64; 2],
}

impl NoiseTable {
    /// The row of Table I.
    pub fn model(self) -> AffineErrorModel {
        match self {
            Self::Eva => AffineErrorModel {
                mean_a: [-1.1543e-4, 1.4080e-4, -2.0342e-4, 3.6142e-4],
                sigma_a: [0.0022, 0.0032, 0.0034, 0.0038],
                mean_b_px: [-0.0391, 0.9360],
                sigma_b_px: [2.0141, 2.9976],
            },
            Self::Opencv => AffineErrorModel {
                mean_a: [0.0025, -7.8512e-4, 9.7957e-4, -5.3694e-4],
                sigma_a: [0.0110, 0.0114, 0.0120, 0.0116],
                mean_b_px: [-0.0413, 0.9741],
                sigma_b_px: [2.0106, 3.0523],
            },
        }
    }
}

/// How the flow reaches the controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "mode", deny_unknown_fields)]
pub enum FlowSensorMode {
    /// The true `w = -v/d` at every controller step, as in the paper's noise-free runs.
    #[default]
    Ideal,
    /// At each camera frame, the true affine displacement (first order, eq (26)-(27)) with the
    /// errors of eq (25) from a row of Table I, converted by ofcore's eq (28) and filter.
    ///
    /// Table I's errors were measured on the paper's camera, whose focal length and frame
    /// interval the paper does not give. We keep the errors of the *flow* they imply: an error
    /// `e_A` on `A` is an error `e_A / dt` on `w_z`, and `e_b` px is `e_b / (f dt)` on `w_x, w_y`.
    /// So Table I's A errors are scaled by `dt / paper_frame_dt_s` and its b errors by
    /// `f dt / (paper_f_px paper_frame_dt_s)` before they enter our frames. **Assumption**: the
    /// paper's camera had `f` = 554 px (640 px wide with a 60 deg lens) and ran at 12.5 Hz
    /// (EVA's 60 ms chain plus capture on the PIP22). Set both to our camera's values to apply
    /// Table I in our pixels unscaled.
    Noisy {
        /// The row of Table I.
        table: NoiseTable,
        /// The paper's camera focal length, px (assumed 554).
        #[serde(default = "paper_f_px")]
        paper_f_px: f64,
        /// The paper's frame interval, s (assumed 0.08).
        #[serde(default = "paper_frame_dt_s")]
        paper_frame_dt_s: f64,
    },
    /// Vision in the loop: each camera frame's section is rendered ([`crate::render`]), an
    /// image estimator measures `A|b` between consecutive frames, and ofcore's eq (28) and filter
    /// turn it into `w*`. Needs an estimator handed to [`crate::sim::run_with_vision`] (the
    /// `ofvision` crate provides them; `ofsim` alone refuses this mode).
    Vision {
        /// The estimator's name (for the log and the caller's choice).
        #[serde(default = "default_estimator")]
        estimator: String,
        /// Sensor noise of the rendered frames, gray levels (0-255), 1 sigma. Ours: 2.
        #[serde(default = "default_pixel_noise")]
        pixel_noise: f64,
    },
}

fn default_estimator() -> String {
    "default".into()
}

fn default_pixel_noise() -> f64 {
    2.0
}

fn paper_f_px() -> f64 {
    554.0
}

fn paper_frame_dt_s() -> f64 {
    0.08
}

/// A flow sample for the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FlowOut {
    /// The translational flow, NED, 1/s.
    Ned(V3),
    /// An affine displacement over `frame_dt_s` with its quality (0-255).
    Affine(AffineDisplacement, f64, u8),
}

/// The flow sensor.
#[derive(Debug, Clone)]
pub struct FlowSensor {
    mode: FlowSensorMode,
    camera: CameraParams,
    rng: ChaCha8Rng,
}

impl FlowSensor {
    /// A flow sensor with its own noise stream.
    pub fn new(mode: FlowSensorMode, camera: CameraParams, seed: u64) -> Self {
        let mode = mode.clone();
        Self {
            mode,
            camera,
            rng: rng(seed, Stream::Flow),
        }
    }

    /// True when it delivers at camera frames only.
    pub fn frame_based(&self) -> bool {
        !matches!(self.mode, FlowSensorMode::Ideal)
    }

    /// The mode.
    pub fn mode(&self) -> &FlowSensorMode {
        &self.mode
    }

    /// The true affine displacement over a frame interval of the state `s`.
    pub fn true_displacement(&self, s: &VehicleState, frame_dt_s: f64) -> AffineDisplacement {
        let q = s.q_body_to_ned.quaternion();
        let att = Attitude::from_wxyz([q.w as f32, q.i as f32, q.j as f32, q.k as f32])
            .unwrap_or_default();
        let v = s.vel_ned_m_s;
        let o = s.omega_body_rad_s;
        AffineDisplacement::first_order(
            &att,
            &ofcore::Vec3::new(v.x as f32, v.y as f32, v.z as f32),
            &ofcore::Vec3::new(o.x as f32, o.y as f32, o.z as f32),
            s.height_m().max(1e-3) as f32,
            self.camera.f_px as f32,
            frame_dt_s as f32,
        )
    }

    /// A sample of the state `s` (`frame_dt_s` since the previous frame when frame based).
    pub fn sample(&mut self, s: &VehicleState, frame_dt_s: f64) -> FlowOut {
        match self.mode {
            FlowSensorMode::Ideal => FlowOut::Ned(-s.vel_ned_m_s / s.height_m().max(1e-3)),
            FlowSensorMode::Noisy {
                table,
                paper_f_px,
                paper_frame_dt_s,
            } => {
                let m = table.model();
                let a_scale = frame_dt_s / paper_frame_dt_s;
                let b_scale = self.camera.f_px * frame_dt_s / (paper_f_px * paper_frame_dt_s);
                let mut d = self.true_displacement(s, frame_dt_s);
                let idx = [(0, 0), (0, 1), (1, 0), (1, 1)];
                for (k, (i, j)) in idx.iter().enumerate() {
                    d.a[(*i, *j)] +=
                        (a_scale * (m.mean_a[k] + m.sigma_a[k] * gauss(&mut self.rng))) as f32;
                }
                for k in 0..2 {
                    d.b_px[k] += (b_scale
                        * (m.mean_b_px[k] + m.sigma_b_px[k] * gauss(&mut self.rng)))
                        as f32;
                }
                FlowOut::Affine(d, frame_dt_s, 255)
            }
            // The loop renders and estimates; here the truth stands in (never reached by run_with_vision).
            FlowSensorMode::Vision { .. } => {
                FlowOut::Affine(self.true_displacement(s, frame_dt_s), frame_dt_s, 255)
            }
        }
    }
}

/// An image estimator of the affine displacement `A|b` between two rendered sections (centred
/// coordinates, eq (24)), for vision in the loop.
pub trait FrameEstimator {
    /// `A|b` from `prev` to `curr` with its quality (0-255), or `None` when it fails.
    fn estimate_frames(
        &mut self,
        prev: &crate::render::GrayImage,
        curr: &crate::render::GrayImage,
    ) -> Option<(AffineDisplacement, u8)>;
}

/// Noise of the target detection and the obstacle sensing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct DetectionParams {
    /// Target detection noise in the image, px, 1 sigma. Paper: 0.
    pub target_noise_px: f64,
    /// Obstacle bearing noise per axis, rad, 1 sigma. Paper: 0.
    pub obstacle_bearing_noise_rad: f64,
    /// Obstacle flow noise per axis, 1/s, 1 sigma. Paper: 0.
    pub obstacle_flow_noise_1_s: f64,
}

/// Target and obstacle detection from the true geometry.
#[derive(Debug, Clone)]
pub struct Detector {
    params: DetectionParams,
    camera: CameraParams,
    target_rng: ChaCha8Rng,
    obstacle_rng: ChaCha8Rng,
}

/// A detected target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetSighting {
    /// Bearing in the body frame (unit).
    pub bearing_body: V3,
    /// Pixel from the principal point.
    pub pixel: (f64, f64),
}

impl Detector {
    /// A detector with its own noise streams.
    pub fn new(params: DetectionParams, camera: CameraParams, seed: u64) -> Self {
        Self {
            params,
            camera,
            target_rng: rng(seed, Stream::Target),
            obstacle_rng: rng(seed, Stream::Obstacles),
        }
    }

    /// The target's bearing if it is in the image.
    pub fn target(&mut self, s: &VehicleState, target_ned_m: &V3) -> Option<TargetSighting> {
        let p_body = s
            .q_body_to_ned
            .inverse_transform_vector(&(target_ned_m - s.pos_ned_m));
        let (mut u, mut v) = self.camera.project(&p_body)?;
        if self.params.target_noise_px > 0.0 {
            u += self.params.target_noise_px * gauss(&mut self.target_rng);
            v += self.params.target_noise_px * gauss(&mut self.target_rng);
        }
        Some(TargetSighting {
            bearing_body: V3::new(u, v, self.camera.f_px).normalize(),
            pixel: (u, v),
        })
    }

    /// An obstacle point's bearing (body) and flow `-v/d_o` (NED).
    pub fn obstacle(&mut self, s: &VehicleState, obstacle_ned_m: &V3) -> (V3, V3) {
        let p_ned = obstacle_ned_m - s.pos_ned_m;
        let d = p_ned.norm().max(1e-6);
        let mut bearing = s.q_body_to_ned.inverse_transform_vector(&p_ned) / d;
        let mut w = -s.vel_ned_m_s / d;
        if self.params.obstacle_bearing_noise_rad > 0.0 {
            bearing += gauss3(&mut self.obstacle_rng) * self.params.obstacle_bearing_noise_rad;
        }
        if self.params.obstacle_flow_noise_1_s > 0.0 {
            w += gauss3(&mut self.obstacle_rng) * self.params.obstacle_flow_noise_1_s;
        }
        (bearing, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_fov_holds_the_papers_start() {
        let c = CameraParams::default();
        // Level at [20; 20; -20], target at the origin: direction (-1, -1, 1) in the body
        assert!(c.project(&V3::new(-20.0, -20.0, 20.0)).is_some());
        assert!(c.project(&V3::new(-32.0, -32.0, 20.0)).is_none());
        assert!(c.project(&V3::new(0.0, 0.0, -1.0)).is_none());
        let (hx, hy) = c.half_fov_rad();
        assert!((hx.to_degrees() - 56.31).abs() < 0.01 && hx == hy);
    }

    #[test]
    fn same_seed_same_draws_other_stream_other_draws() {
        let mut a = rng(7, Stream::Flow);
        let mut b = rng(7, Stream::Flow);
        let mut c = rng(7, Stream::Imu);
        let (x, y, z) = (gauss(&mut a), gauss(&mut b), gauss(&mut c));
        assert_eq!(x.to_bits(), y.to_bits());
        assert_ne!(x.to_bits(), z.to_bits());
    }
}
