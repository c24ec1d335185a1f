//! The flow sensor: the true flow, the true affine displacement with the errors of the paper's
//! Table I, or (vision in the loop) the rendered frames' estimate.

use crate::camera::CameraParams;
use crate::rng::{gauss, rng, Stream};
use crate::vehicle::{VehicleState, V3};
use ofcore::affine_flow::AffineDisplacement;
use ofcore::Attitude;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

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
    /// turn it into `w*`. Needs a vision layer handed to `sim::run_with_vision` (the
    /// `ofvision` crate provides them; `ofsim` alone refuses this mode).
    Vision {
        /// The estimator, by the name `ofvision` gives it (`klt`, `lk`, ...); absent: ofvision's
        /// default. The simulator does not know the estimators: the layer that flies vision in
        /// the loop (`ofloop`) resolves the name when it loads the scenario, and refuses one
        /// it does not know.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        estimator: Option<String>,
        /// Parameters over the estimator's defaults, by the names `ofvision`'s
        /// `estimators::tuning` gives them (`[flow.estimator_params]` `max_corners = 120`,
        /// `ecc_epsilon = 1e-6`); absent: none. Resolved and checked by `ofloop`, as the
        /// estimator is.
        #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
        estimator_params: std::collections::BTreeMap<String, f64>,
        /// Sensor noise of the rendered frames, gray levels (0-255), 1 sigma. Ours: 2.
        #[serde(default = "default_pixel_noise")]
        pixel_noise: f64,
    },
}

/// The rendered frames' sensor noise, gray levels, 1 sigma (ours: 2).
pub const DEFAULT_PIXEL_NOISE: f64 = 2.0;

/// The largest sensor noise, gray levels, 1 sigma: the whole gray range (beyond it a frame is
/// nothing but saturated noise, and the pad's search over it took minutes a flight).
pub const MAX_PIXEL_NOISE: f64 = 255.0;

/// True when `sigma` is a sensor noise the renderer takes: 0 to [`MAX_PIXEL_NOISE`].
pub fn pixel_noise_ok(sigma: f64) -> bool {
    (0.0..=MAX_PIXEL_NOISE).contains(&sigma)
}

/// What [`pixel_noise_ok`] refuses, in words.
pub const PIXEL_NOISE_RANGE: &str = "must be 0 to 255 gray levels (1 sigma)";

fn default_pixel_noise() -> f64 {
    DEFAULT_PIXEL_NOISE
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
            &v.cast::<f32>(),
            &o.cast::<f32>(),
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
