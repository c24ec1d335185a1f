//! Gain and bias compensation: each frame scaled to a common mean and contrast before it is
//! tracked, so that an exposure step between two frames (a cloud, the auto-exposure) does not
//! bias the Lucas-Kanade fit, which matches intensities.
//!
//! `I' = 128 + 48 (I - mean) / std`, clamped to 0-255: two frames of the same ground that differ
//! by a gain and an offset map to the same frame (but for clipping and rounding). A frame whose
//! standard deviation is under [`MIN_STD_GRAY`] has no texture to normalise and is left as it
//! is (the estimators then find too few corners on it).
//!
//! Each frame's own mean and contrast move with its content: when the motion brings other
//! ground into view, the same ground gets other gray levels in the two normalised frames.
//! The module `pair_gain` measures that and carries one frame onto the other's gray levels.

use crate::GrayImage;

/// The contrast of a frame with no texture, gray levels (its standard deviation).
pub const MIN_STD_GRAY: f64 = 2.0;

/// The mean and the standard deviation a normalised frame has, gray levels.
pub(crate) const TARGET_MEAN: f64 = 128.0;
pub(crate) const TARGET_STD: f64 = 48.0;

/// The frame's mean and standard deviation, gray levels.
pub fn mean_std(img: &GrayImage) -> (f64, f64) {
    let n = img.data.len().max(1) as f64;
    let (mut s, mut s2) = (0u64, 0u64);
    // Summed in blocks in 32 bits (a block's squares stay below 2^32), which vectorises; the
    // same integers.
    for block in img.data.chunks(SUM_BLOCK) {
        let (mut bs, mut bs2) = (0u32, 0u32);
        for &v in block {
            bs += u32::from(v);
            bs2 += u32::from(v) * u32::from(v);
        }
        s += u64::from(bs);
        s2 += u64::from(bs2);
    }
    let mean = s as f64 / n;
    (mean, (s2 as f64 / n - mean * mean).max(0.0).sqrt())
}

/// `img` scaled to mean 128 and standard deviation 48 (module doc); a textureless frame as it
/// is.
pub fn normalise(img: &GrayImage) -> GrayImage {
    normalise_measured(img).0
}

/// [`normalise`], and the frame's own mean and standard deviation ([`mean_std`]), gray levels,
/// for a caller that needs both (the pair's gain, in `pair_gain`).
pub fn normalise_measured(img: &GrayImage) -> (GrayImage, (f64, f64)) {
    let (mean, std) = mean_std(img);
    if std < MIN_STD_GRAY {
        return (img.clone(), (mean, std));
    }
    let gain = TARGET_STD / std;
    (
        mapped(img, |v| TARGET_MEAN + gain * (v - mean)),
        (mean, std),
    )
}

/// `img` through the map `gain v + offset_gray` of its gray levels `v`, rounded and clamped to
/// 0-255.
pub fn normalise_with(img: &GrayImage, gain: f64, offset_gray: f64) -> GrayImage {
    mapped(img, |v| offset_gray + gain * v)
}

/// Pixels summed in 32 bits at a time by [`mean_std`]: `SUM_BLOCK * 255^2 < 2^32`.
const SUM_BLOCK: usize = 65_536;

/// `img` through `map` of its gray levels, rounded and clamped to 0-255.
fn mapped(img: &GrayImage, map: impl Fn(f64) -> f64) -> GrayImage {
    let mut lut = [0u8; 256];
    for (v, out) in (0u8..=255).zip(lut.iter_mut()) {
        *out = map(f64::from(v)).round().clamp(0.0, 255.0) as u8;
    }
    GrayImage {
        width: img.width,
        height: img.height,
        // A `u8` indexes the 256 entries: no bounds check.
        data: img.data.iter().map(|&v| lut[usize::from(v)]).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_moments_of_a_frame_larger_than_a_block_are_its_own() {
        // 900 x 900 bright pixels: thirteen blocks, the last partial, each near its 32-bit bound.
        let data: Vec<u8> = (0..900 * 900u32).map(|k| (255 - k % 7) as u8).collect();
        let (s, s2) = data.iter().fold((0u64, 0u64), |(s, s2), &v| {
            (s + u64::from(v), s2 + u64::from(v) * u64::from(v))
        });
        let n = data.len() as f64;
        let mean = s as f64 / n;
        let std = (s2 as f64 / n - mean * mean).max(0.0).sqrt();
        let img = GrayImage {
            width: 900,
            height: 900,
            data,
        };
        let (m, d) = mean_std(&img);
        assert_eq!((m.to_bits(), d.to_bits()), (mean.to_bits(), std.to_bits()));
    }

    #[test]
    fn a_gain_and_an_offset_vanish() {
        let base: Vec<u8> = (0..64 * 64).map(|k| (40 + (k * 37 % 120)) as u8).collect();
        let img = GrayImage {
            width: 64,
            height: 64,
            data: base.clone(),
        };
        let brighter = GrayImage {
            data: base
                .iter()
                .map(|&v| (f64::from(v) * 1.2 + 5.0).round() as u8)
                .collect(),
            ..img.clone()
        };
        let (a, b) = (normalise(&img), normalise(&brighter));
        let worst = a
            .data
            .iter()
            .zip(&b.data)
            .map(|(x, y)| x.abs_diff(*y))
            .max();
        assert!(worst <= Some(1), "{worst:?}");
        let (m, s) = mean_std(&a);
        assert!((m - 128.0).abs() < 1.0 && (s - 48.0).abs() < 1.0, "{m} {s}");
        let flat = GrayImage {
            data: vec![7; 64 * 64],
            ..img
        };
        assert_eq!(normalise(&flat), flat);
    }
}
