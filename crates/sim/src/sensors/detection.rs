//! Target and obstacle detection from the true geometry, with seeded noise.

use crate::camera::CameraParams;
use crate::rng::{gauss, gauss3, rng, Stream};
use crate::vehicle::{VehicleState, V3};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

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
    /// Pixel from the principal point (the ideal pinhole's, through a lens).
    pub pixel: (f64, f64),
    /// The pad's scale, camera pixels a metre, when it is seen in the frames (a height from
    /// it: [`ofcore::marker_height`]); `None` from the true geometry.
    pub px_per_m: Option<f64>,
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
        // The sensor's pixel (noise is a sensor's) to the ideal pinhole's, as vision reports it.
        Some(TargetSighting {
            bearing_body: self.camera.bearing_of(u, v)?,
            pixel: self.camera.ideal_px(u, v)?,
            px_per_m: None,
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
