//! The random streams: every draw of a run comes from a [`ChaCha8Rng`] seeded from the
//! scenario's seed and a fixed stream per role, so that adding one sensor never shifts
//! another's draws and the same seed gives the same run, bit for bit.

use crate::vehicle::V3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The random streams (stream ids of [`ChaCha8Rng`]).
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
    /// The jitter of frames' delays.
    Latency = 9,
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

/// Three standard normal draws, x then y then z.
pub fn gauss3(rng: &mut ChaCha8Rng) -> V3 {
    V3::new(gauss(rng), gauss(rng), gauss(rng))
}

#[cfg(test)]
mod tests {
    use super::*;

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
