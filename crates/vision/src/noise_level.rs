//! A frame's sensor noise, measured from the frame alone: the median absolute response of the
//! Laplacian-difference mask (Immerkaer, "Fast noise variance estimation", CVIU 1996) over its
//! interior pixels, scaled to a standard deviation.
//!
//! The mask `[1 -2 1; -2 4 -2; 1 -2 1]` is the difference of two Laplacians: it cancels any
//! gray-level ramp and nearly cancels smooth texture, and on white noise of standard deviation
//! `s` its response has standard deviation `6 s` (the root of the sum of its squared weights,
//! 36). Immerkaer averages the absolute responses; the median is taken here instead, so that
//! the few pixels on strong edges (a marker's black and white cells) do not count as noise:
//! for a Gaussian response, `median |r| = 0.6745 * 6 s`.
//!
//! Texture that changes within a pixel or two (grass seen sharp, a checkerboard at its
//! resolution) reads as noise too: the figure is an upper bound of the noise, which is what a
//! detector choosing to smooth a frame needs (smoothing a sharp frame a little costs little).

use crate::GrayImage;

/// `median |r| / (0.6745 * 6)`: a Gaussian's median absolute value is 0.6745 of its standard
/// deviation, and the mask's gain on white noise is 6.
const MEDIAN_TO_SIGMA: f64 = 1.0 / (0.674_489_75 * 6.0);

/// Largest mask response on 8-bit frames: `16 * 255`.
const MAX_RESPONSE: usize = 16 * 255;

/// The standard deviation of `img`'s noise, gray levels (module doc); `None` for a frame
/// smaller than 3 x 3 px or whose data does not match its size.
pub fn noise_sigma_gray(img: &GrayImage) -> Option<f64> {
    let (w, h) = (img.width as usize, img.height as usize);
    if w < 3 || h < 3 || img.data.len() != w * h {
        return None;
    }
    let mut histogram = vec![0u32; MAX_RESPONSE + 1];
    let px = |i: usize| i32::from(img.data.get(i).copied().unwrap_or(0));
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let (up, mid, down) = ((y - 1) * w + x, y * w + x, (y + 1) * w + x);
            let ring = |c: usize| px(c - 1) + px(c + 1);
            let r = ring(up) + ring(down) - 2 * (px(up) + px(down) + ring(mid)) + 4 * px(mid);
            if let Some(n) = histogram.get_mut(r.unsigned_abs() as usize) {
                *n += 1;
            }
        }
    }
    let count = ((w - 2) * (h - 2)) as u64;
    Some(median_of(&histogram, count) * MEDIAN_TO_SIGMA)
}

/// The median of `count` values given as a histogram of integers, halfway between the two
/// middle values for an even count.
fn median_of(histogram: &[u32], count: u64) -> f64 {
    let nth = |k: u64| {
        let mut seen = 0u64;
        for (value, &n) in histogram.iter().enumerate() {
            seen += u64::from(n);
            if seen > k {
                return value as f64;
            }
        }
        0.0
    };
    if count % 2 == 1 {
        nth(count / 2)
    } else {
        0.5 * (nth(count / 2 - 1) + nth(count / 2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A smooth ramp-and-waves frame plus Gaussian noise of `sigma`, rounded.
    fn frame(sigma: f64, seed: u64) -> GrayImage {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, sigma).unwrap();
        let (w, h) = (160u32, 120u32);
        let data = (0..w * h)
            .map(|k| {
                let (x, y) = (f64::from(k % w), f64::from(k / w));
                let base = 60.0 + 0.5 * x + 30.0 * (0.05 * y).sin();
                (base + noise.sample(&mut rng)).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        GrayImage {
            width: w,
            height: h,
            data,
        }
    }

    #[test]
    fn the_noise_of_smooth_frames_is_measured_to_ten_per_cent() {
        for sigma in [3.0, 5.0, 10.0, 20.0] {
            let s = noise_sigma_gray(&frame(sigma, 7)).unwrap();
            assert!((s - sigma).abs() < 0.1 * sigma, "{sigma}: {s}");
        }
        // Rounding alone: at most a few tenths of a gray level.
        assert!(noise_sigma_gray(&frame(0.0, 7)).unwrap() < 0.5);
    }

    #[test]
    fn strong_edges_do_not_read_as_noise() {
        // Black and white cells of 8 px (a marker's), with 2 gray levels of noise.
        let mut img = frame(2.0, 3);
        let w = img.width as usize;
        for (k, v) in img.data.iter_mut().enumerate() {
            let cell = (k % w / 8 + k / w / 8) % 2;
            *v = if cell == 0 {
                v.saturating_sub(40)
            } else {
                v.saturating_add(60)
            };
        }
        let s = noise_sigma_gray(&img).unwrap();
        assert!(s < 3.0, "{s}");
    }

    #[test]
    fn frames_too_small_or_malformed_have_no_figure() {
        let img = GrayImage {
            width: 2,
            height: 5,
            data: vec![0; 10],
        };
        assert_eq!(noise_sigma_gray(&img), None);
        let bad = GrayImage {
            width: 4,
            height: 4,
            data: vec![0; 3],
        };
        assert_eq!(noise_sigma_gray(&bad), None);
    }
}
