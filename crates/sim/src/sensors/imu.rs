//! The IMU: attitude and body rates with seeded noise and a per-run gyro bias.

use crate::rng::{gauss3, rng, Stream};
use crate::vehicle::{VehicleState, V3};
use nalgebra::UnitQuaternion;
use ofcore::Attitude;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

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
