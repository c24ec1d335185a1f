//! The sensor: a texture value to a gray level, with its noise.

use super::texture::{to_fixed, FRAC_BITS};

/// A value (1 the full scale, more clips: an exposure's gain) plus `noise_gray` gray levels to
/// a gray level (0-255), rounded to the nearest: the floor of `g + 1/2` (`f64::round` is a libm
/// call on baseline x86-64).
#[inline]
pub(super) fn gray_level(value: f32, noise_gray: f64) -> u8 {
    let g = f64::from(value) * 255.0 + noise_gray;
    (to_fixed(g.clamp(0.0, 255.0) + 0.5) >> FRAC_BITS) as u8
}

/// The atlas path's pixel noise: a SplitMix64 sequence per row of a frame key, each draw four
/// 16-bit uniforms summed (Irwin-Hall, n = 4), scaled to unit variance.
///
/// Zero mean, unit variance, tails bounded at +-3.46 sigma (a Gaussian's are not; a sensor's
/// read noise is not Gaussian either), about 1 ns a pixel against ChaCha8 and the ziggurat's
/// 5-8 ns. Row `r` of a frame is the same whatever the number of threads.
#[derive(Debug, Clone)]
pub(super) struct FastNoise {
    state: u64,
}

/// `sqrt(3)`: an Irwin-Hall sum of four uniforms has variance 1/3.
const SQRT_3: f64 = 1.732_050_807_568_877_2;

impl FastNoise {
    /// Row `row` of the frame with `key`.
    pub(super) fn new(key: u64, row: u64) -> Self {
        let mut n = Self {
            state: key ^ row.wrapping_mul(0xD1B5_4A32_D192_ED03),
        };
        n.next_u64();
        n
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        mix(self.state)
    }

    /// A draw of zero mean and unit variance.
    #[inline]
    pub(super) fn next(&mut self) -> f64 {
        unit_draw(self.next_u64())
    }

    /// The next `out.len()` draws, as many calls of `next` would give them, bit for bit. Each
    /// is computed from its own counter (SplitMix64's state is its start plus a multiple of
    /// its increment), so that the loop has no chain from draw to draw and vectorises.
    #[inline(always)]
    pub(super) fn fill(&mut self, out: &mut [f64]) {
        let start = self.state;
        for (j, o) in (1u64..).zip(out.iter_mut()) {
            *o = unit_draw(mix(start.wrapping_add(j.wrapping_mul(GAMMA))));
        }
        self.state = start.wrapping_add((out.len() as u64).wrapping_mul(GAMMA));
    }
}

/// SplitMix64's increment.
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output of state `z`.
#[inline(always)]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The draw of zero mean and unit variance of 64 random bits `x`: four 16-bit uniforms summed.
#[inline(always)]
fn unit_draw(x: u64) -> f64 {
    let sum = (x & 0xffff) + ((x >> 16) & 0xffff) + ((x >> 32) & 0xffff) + (x >> 48);
    // Each uniform is (k + 1/2) / 65536: the sum's mean is 2.
    ((sum as f64 + 2.0) * (1.0 / 65536.0) - 2.0) * SQRT_3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_noise_has_zero_mean_and_unit_variance() {
        let mut n = FastNoise::new(42, 7);
        let draws: Vec<f64> = (0..200_000).map(|_| n.next()).collect();
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        let var = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / draws.len() as f64;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.01, "{var}");
        assert!(draws.iter().all(|x| x.abs() <= 2.0 * SQRT_3));
        // Rows differ; the same row repeats.
        assert_ne!(FastNoise::new(42, 8).next(), FastNoise::new(42, 7).next());
        assert_eq!(FastNoise::new(42, 7).next(), FastNoise::new(42, 7).next());
    }

    #[test]
    fn a_filled_run_of_draws_is_the_sequence_drawn_one_by_one() {
        let (mut one, mut filled) = (FastNoise::new(9, 3), FastNoise::new(9, 3));
        let mut buf = [0.0; 37];
        for len in [0, 1, 5, 32, 37] {
            filled.fill(&mut buf[..len]);
            for (k, &x) in buf[..len].iter().enumerate() {
                assert_eq!(x.to_bits(), one.next().to_bits(), "run of {len}, draw {k}");
            }
        }
        assert_eq!(filled.next().to_bits(), one.next().to_bits());
    }

    #[test]
    fn gray_levels_round_and_clip() {
        assert_eq!(gray_level(0.0, -3.0), 0);
        assert_eq!(gray_level(1.0, 3.0), 255);
        assert_eq!(gray_level(0.5, 0.0), 128); // 127.5 rounds up
        assert_eq!(gray_level(0.5, -0.6), 127);
    }
}
