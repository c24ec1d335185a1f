//! The world: flat ground at `z = 0`, the target on it, spherical obstacles, and the wind.

use crate::rng::{gauss, rng, Stream};
use crate::vehicle::V3;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Height of the centre of mass above the ground when the skids touch, m (paper, Sec. IV).
pub const SKID_HEIGHT_M: f64 = 0.2;

/// One obstacle: a point `P_o` (the paper's Assumption 3: small and spherical) with a physical
/// radius for collisions and an influence sphere for the repulsion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Centre, NED, m.
    pub position_ned_m: [f64; 3],
    /// Physical radius, m: closer than this is a collision. Ours: 0.1 m (a "small" obstacle).
    #[serde(default = "default_collision_radius")]
    pub collision_radius_m: f64,
    /// Radius of the influence sphere `B_o`, m: `alpha = radius / d_o(0)`. Paper: 0.5 m.
    #[serde(default = "default_influence_radius")]
    pub influence_radius_m: f64,
    /// `k_o`, m/s^2. Paper: 21.
    #[serde(default = "default_k_o")]
    pub k_o_m_s2: f64,
}

fn default_collision_radius() -> f64 {
    0.1
}
fn default_influence_radius() -> f64 {
    0.5
}
fn default_k_o() -> f64 {
    21.0
}

impl Obstacle {
    /// Centre as a vector.
    pub fn center(&self) -> V3 {
        V3::from(self.position_ned_m)
    }
}

/// Wind: steady plus first-order Gauss-Markov gusts per axis (it acts through the drag only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct WindParams {
    /// Steady wind, NED, m/s (the velocity of the air). Paper: none.
    pub steady_ned_m_s: [f64; 3],
    /// Gust standard deviation per axis, m/s. Paper: none.
    pub gust_sigma_m_s: f64,
    /// Gust correlation time, s. Ours: 2 s when gusts are on.
    pub gust_time_constant_s: f64,
}

/// The wind's state.
#[derive(Debug, Clone)]
pub struct Wind {
    params: WindParams,
    gust_ned_m_s: V3,
    rng: ChaCha8Rng,
}

impl Wind {
    /// Wind with its own random stream.
    pub fn new(params: WindParams, seed: u64) -> Self {
        let mut rng = rng(seed, Stream::Wind);
        let gust_ned_m_s = if params.gust_sigma_m_s > 0.0 {
            V3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)) * params.gust_sigma_m_s
        } else {
            V3::zeros()
        };
        Self {
            params,
            gust_ned_m_s,
            rng,
        }
    }

    /// Advance the gusts by `dt_s` (exact discretisation of the Gauss-Markov process).
    pub fn step(&mut self, dt_s: f64) {
        let p = &self.params;
        if p.gust_sigma_m_s > 0.0 && p.gust_time_constant_s > 0.0 {
            let a = (-dt_s / p.gust_time_constant_s).exp();
            let s = p.gust_sigma_m_s * (1.0 - a * a).sqrt();
            let n = V3::new(
                gauss(&mut self.rng),
                gauss(&mut self.rng),
                gauss(&mut self.rng),
            );
            self.gust_ned_m_s = self.gust_ned_m_s * a + n * s;
        }
    }

    /// The air velocity now, NED, m/s.
    pub fn velocity_ned_m_s(&self) -> V3 {
        V3::from(self.params.steady_ned_m_s) + self.gust_ned_m_s
    }
}
