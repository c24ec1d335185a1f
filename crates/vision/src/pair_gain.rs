//! The gain and offset between two frames where they show the same ground: what
//! [`crate::photometric`]'s per-frame normalisation gets wrong when the view's content changes.
//!
//! Normalising each frame to a common mean and contrast cancels an exposure step, but only if
//! both frames show ground of the same statistics. When the motion brings other ground into
//! view (sky or a bright roof leaving a 200 px section by 20 px, a road entering it), each
//! frame's mean and contrast move with its content, and the same ground gets other gray levels
//! in the two normalised frames. Lucas-Kanade matches intensities, so its tracks slide: on a
//! real photo (a city under a grey sky, 20-30 px shifts across the skyline) the per-frame
//! normalisation left 7-12 gray levels of mean absolute difference between the tracked
//! windows at their true positions and a median track error of 0.20-0.30 px; carrying the
//! second frame onto the first by the gain and offset of the pixels both show left 2-5 gray
//! levels and 0.03-0.06 px.
//!
//! [`PairGain::over_overlap`] measures that map where the two frames show the same ground: the
//! tracks' least-squares affine map carries a grid of the first frame's pixels into the
//! second, and the moments of the first (normalised) frame's pixels and of the second (raw)
//! frame's pixels they land on (the nearest, so that no interpolation smooths one side) give
//! `gain = std_1 / std_2`, `offset = mean_1 - gain mean_2` (moment matching, symmetric in the
//! two frames, unlike a regression, which noise would bias), and its gap from the second
//! frame's own normalisation: the rms over the samples of the difference of the two maps, in
//! gray levels. Gray levels either normalisation clips are left out, and the map is fitted
//! again ([`TRIM_ROUNDS`] times) without the samples more than [`TRIM_MADS`] robust standard
//! deviations off the last fit: pixels that do not follow the ground's map (a sphere, a car) made it worse than none
//! in `vision_avoidance` (the raw flow's rms error 0.043 against 0.031 1/s; trimmed, 0.031).
//! (The moments of the
//! tracked windows alone, tried first, are biased by the interpolation at the tracks'
//! sub-pixel ends: 1.8-2.8 gray levels of gap between frames 0.5 px apart.)

use crate::photometric::{mean_std, normalise_with, MIN_STD_GRAY, TARGET_MEAN, TARGET_STD};
use crate::GrayImage;

/// A track: its point in the first frame and in the second, pixel coordinates.
pub type Track = ((f32, f32), (f32, f32));

/// Gray-level samples the map needs at least.
const MIN_SAMPLES: f64 = 200.0;

/// Tracks the least-squares map needs at least.
const MIN_TRACKS: usize = 3;

/// The grid of the first frame's pixels sampled, px, at least (a 200 x 200 section: 2500
/// samples).
const GRID_STEP_PX: usize = 4;

/// Samples at most: larger frames are sampled on a coarser grid.
const MAX_SAMPLES: usize = 40_000;

/// The map from the second frame's raw gray levels onto the first's normalised ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairGain {
    /// Gain, normalised gray levels per raw gray level.
    pub gain: f64,
    /// Offset, gray levels.
    pub offset_gray: f64,
    /// Rms gap between this map and the second frame's own normalisation over the samples,
    /// gray levels.
    pub gap_gray: f64,
}

impl PairGain {
    /// The map measured where the first frame's pixels land in the second under the
    /// least-squares affine map of `tracks` (`(from, to)`: `from` in `prev_n`, the first frame
    /// normalised; `to` in `curr`, the second raw; pixel coordinates); none when the tracks
    /// are too few or degenerate, too few pixels land inside, or either side has no contrast.
    pub fn over_overlap(prev_n: &GrayImage, curr: &GrayImage, tracks: &[Track]) -> Option<Self> {
        Self::over_overlap_measured(prev_n, (curr, mean_std(curr)), tracks)
    }

    /// [`PairGain::over_overlap`] with the second frame's own mean and standard deviation
    /// ([`mean_std`], gray levels) given, as its normalisation measured them.
    pub fn over_overlap_measured(
        prev_n: &GrayImage,
        (curr, (mean, std)): (&GrayImage, (f64, f64)),
        tracks: &[Track],
    ) -> Option<Self> {
        let map = Affine::fit(tracks)?;
        let own = |x: f64| TARGET_MEAN + TARGET_STD / std * (x - mean);
        // Gray levels the normalisations clip carry no gain.
        let unclipped = |v: f64| (1.0..=254.0).contains(&v);
        let (w, h) = (prev_n.width as usize, prev_n.height as usize);
        let step = GRID_STEP_PX.max((w * h / MAX_SAMPLES).isqrt() + 1);
        let mut samples = Vec::with_capacity(w.div_ceil(step) * h.div_ceil(step));
        for row in (0..h).step_by(step) {
            for col in (0..w).step_by(step) {
                let (x, y) = map.apply(col as f64, row as f64);
                // The first frame's pixel is the grid's own (its nearest is itself).
                let a = prev_n.data.get(row * w + col).map(|v| f64::from(*v));
                let (Some(a), Some(b)) = (a, pixel(curr, x, y)) else {
                    continue;
                };
                if unclipped(a) && unclipped(own(b)) {
                    samples.push((b, a));
                }
            }
        }
        trimmed(&samples, (mean, std))
    }

    /// `curr` carried onto the first frame's normalised gray levels.
    pub fn apply(&self, curr: &GrayImage) -> GrayImage {
        normalise_with(curr, self.gain, self.offset_gray)
    }
}

/// The map from `samples` (`(x, y)`: the second frame's gray level, the first's), fitted
/// [`TRIM_ROUNDS`] times more to the samples within [`TRIM_MADS`] robust standard deviations of
/// the last fit: pixels that do not follow the ground's map (a sphere, a car, a track's error)
/// left out (one round leaves half the bias of a mid-gray square over a ninth of the frame).
fn trimmed(samples: &[(f64, f64)], frame: (f64, f64)) -> Option<PairGain> {
    let mut fit = Moments::of(samples.iter()).pair_gain(frame)?;
    let (mut r, mut order) = (Vec::new(), Vec::new());
    // The samples the last fit was fitted to, and those the next would be.
    let (mut fitted, mut kept) = (vec![true; samples.len()], Vec::with_capacity(samples.len()));
    for _ in 0..TRIM_ROUNDS {
        let residual = |&(x, y): &(f64, f64)| (y - (fit.gain * x + fit.offset_gray)).abs();
        r.clear();
        r.extend(samples.iter().map(residual));
        // The median by the bits: a residual is an absolute value (its sign bit clear), whose
        // bits order as the value does.
        order.clear();
        order.extend(r.iter().map(|v: &f64| v.to_bits()));
        if order.is_empty() {
            return Some(fit);
        }
        let mid = order.len() / 2;
        let (_, &mut mad, _) = order.select_nth_unstable(mid);
        let bound = TRIM_MADS * 1.4826 * f64::from_bits(mad).max(0.5);
        kept.clear();
        kept.extend(r.iter().map(|v| *v <= bound));
        if kept == fitted {
            // The same samples give the same fit, and every round after it the same again.
            break;
        }
        let chosen = samples.iter().zip(&kept).filter(|(_, k)| **k);
        fit = Moments::of(chosen.map(|(s, _)| s)).pair_gain(frame)?;
        std::mem::swap(&mut fitted, &mut kept);
    }
    Some(fit)
}

/// Rounds of trimming: each fits the map again to the samples the last one left.
pub const TRIM_ROUNDS: usize = 4;

/// Robust standard deviations (1.4826 median absolute deviations) a sample may lie off the
/// first map and count in the second.
pub const TRIM_MADS: f64 = 3.0;

/// An affine map of pixel coordinates: `(x, y) -> (x_x x + x_y y + x_1, ...)`.
#[derive(Debug, Clone, Copy)]
struct Affine {
    x: [f64; 3],
    y: [f64; 3],
}

impl Affine {
    /// The least-squares map of `from` onto `to`, none for fewer than [`MIN_TRACKS`] tracks,
    /// tracks on one line or not finite.
    fn fit(tracks: &[Track]) -> Option<Self> {
        if tracks.len() < MIN_TRACKS {
            return None;
        }
        let n = tracks.len() as f64;
        let c = tracks.iter().fold((0.0, 0.0), |c, (a, _)| {
            (c.0 + f64::from(a.0) / n, c.1 + f64::from(a.1) / n)
        });
        // Normal equations about the centroid c: [sxx sxy; sxy syy] and the right sides.
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        let (mut rx, mut ry, mut mean_to) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        for (a, b) in tracks {
            let (u, v) = (f64::from(a.0) - c.0, f64::from(a.1) - c.1);
            let (p, q) = (f64::from(b.0), f64::from(b.1));
            (sxx, sxy, syy) = (sxx + u * u, sxy + u * v, syy + v * v);
            rx = [rx[0] + u * p, rx[1] + v * p];
            ry = [ry[0] + u * q, ry[1] + v * q];
            mean_to = [mean_to[0] + p / n, mean_to[1] + q / n];
        }
        let det = sxx * syy - sxy * sxy;
        if !(det.is_finite() && det > 1e-9 * (sxx + syy).powi(2)) {
            return None;
        }
        let solve = |r: [f64; 2]| {
            [
                (syy * r[0] - sxy * r[1]) / det,
                (sxx * r[1] - sxy * r[0]) / det,
            ]
        };
        let (gx, gy) = (solve(rx), solve(ry));
        Some(Self {
            x: [gx[0], gx[1], mean_to[0] - gx[0] * c.0 - gx[1] * c.1],
            y: [gy[0], gy[1], mean_to[1] - gy[0] * c.0 - gy[1] * c.1],
        })
    }

    fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.x[0] * x + self.x[1] * y + self.x[2],
            self.y[0] * x + self.y[1] * y + self.y[2],
        )
    }
}

/// Sums of the samples: `x` the second frame's, `y` the first's.
#[derive(Debug, Default)]
struct Moments {
    n: f64,
    x: f64,
    x2: f64,
    y: f64,
    y2: f64,
}

impl Moments {
    /// The sums of `samples`, in their order.
    fn of<'a>(samples: impl Iterator<Item = &'a (f64, f64)>) -> Self {
        let mut m = Self::default();
        samples.for_each(|&(x, y)| m.add(x, y));
        m
    }

    fn add(&mut self, x: f64, y: f64) {
        self.n += 1.0;
        self.x += x;
        self.x2 += x * x;
        self.y += y;
        self.y2 += y * y;
    }

    /// The map, and its gap from the normalisation of a frame of `(mean, std)`.
    fn pair_gain(&self, (mean, std): (f64, f64)) -> Option<PairGain> {
        if self.n < MIN_SAMPLES || std < MIN_STD_GRAY {
            return None;
        }
        let (mx, my) = (self.x / self.n, self.y / self.n);
        let ex2 = self.x2 / self.n;
        let sx = (ex2 - mx * mx).max(0.0).sqrt();
        let sy = (self.y2 / self.n - my * my).max(0.0).sqrt();
        if sx < MIN_STD_GRAY || sy < MIN_STD_GRAY {
            return None;
        }
        let gain = sy / sx;
        let offset_gray = my - gain * mx;
        // The difference of the two maps is linear in the gray level v: alpha v + beta.
        let own = TARGET_STD / std;
        let alpha = gain - own;
        let beta = offset_gray - (TARGET_MEAN - own * mean);
        let gap2 = alpha * alpha * ex2 + 2.0 * alpha * beta * mx + beta * beta;
        Some(PairGain {
            gain,
            offset_gray,
            gap_gray: gap2.max(0.0).sqrt(),
        })
    }
}

/// `img`'s pixel nearest `(x, y)` (pixel centres at whole coordinates); none outside.
fn pixel(img: &GrayImage, x: f64, y: f64) -> Option<f64> {
    let (c, r) = (nearest(x, img.width)?, nearest(y, img.height)?);
    img.data
        .get(r * img.width as usize + c)
        .map(|v| f64::from(*v))
}

/// The whole number nearest `x` (halves away from zero, as `f64::round`) when it is in
/// `0..n`; none otherwise or for a `x` not finite. Without `f64::round`, a library call on
/// baseline x86-64: `x` truncated, its fraction exact.
fn nearest(x: f64, n: u32) -> Option<usize> {
    // round(x) >= 0 exactly when x > -0.5, round(x) < n when x < n - 0.5 (exact in f64).
    if !(x > -0.5 && x < f64::from(n) - 0.5) {
        return None;
    }
    let whole = x as i64;
    let up = x - whole as f64 >= 0.5;
    usize::try_from(whole + i64::from(up)).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::photometric::normalise;

    /// A frame of `side` px: a texture plus `step` gray levels below row `edge`, its content
    /// moved up by `dy` px.
    fn frame(side: u32, dy: f32, edge: f32, step: f64) -> GrayImage {
        let tex = |x: f32, y: f32| 60.0 + 30.0 * ((0.31 * x).sin() * (0.23 * y).cos());
        let data = (0..side * side)
            .map(|k| {
                let (x, y) = ((k % side) as f32, (k / side) as f32 + dy);
                let v = f64::from(tex(x, y)) + if y > edge { step } else { 0.0 };
                v.round().clamp(0.0, 255.0) as u8
            })
            .collect();
        GrayImage {
            width: side,
            height: side,
            data,
        }
    }

    fn tracks(dy: f32) -> Vec<Track> {
        [(20.0, 60.0), (60.0, 50.0), (100.0, 100.0), (40.0, 95.0)]
            .iter()
            .map(|&(x, y)| ((x, y), (x, y - dy)))
            .collect()
    }

    /// The mean gray-level difference between `a` and `b` moved by `dy`, where both show the
    /// same ground.
    fn gap(a: &GrayImage, b: &GrayImage, dy: usize) -> f64 {
        let w = a.width as usize;
        let d: Vec<f64> = (dy * w..a.data.len())
            .map(|k| (f64::from(a.data[k]) - f64::from(b.data[k - dy * w])).abs())
            .collect();
        d.iter().sum::<f64>() / d.len() as f64
    }

    #[test]
    fn a_change_of_content_is_seen_and_carried_over() {
        // The second frame is the first moved up 30 px: more of the bright lower part shows,
        // so its own normalisation gives the same ground other gray levels.
        let (prev, curr) = (frame(120, 0.0, 80.0, 90.0), frame(120, 30.0, 80.0, 90.0));
        let prev_n = normalise(&prev);
        let m = PairGain::over_overlap(&prev_n, &curr, &tracks(30.0)).unwrap();
        assert!(m.gap_gray > 5.0, "{m:?}");
        let (carried, own) = (m.apply(&curr), normalise(&curr));
        assert!(
            gap(&prev_n, &carried, 30) < 1.0,
            "{}",
            gap(&prev_n, &carried, 30)
        );
        assert!(gap(&prev_n, &own, 30) > 5.0, "{}", gap(&prev_n, &own, 30));
    }

    #[test]
    fn a_large_frame_is_sampled_on_a_coarser_grid() {
        // 1500 x 1500 px: a 4 px grid would be 140 000 samples; the same map from 40 000.
        let (prev, curr) = (
            frame(1500, 0.0, 700.0, 90.0),
            frame(1500, 30.0, 700.0, 90.0),
        );
        let prev_n = normalise(&prev);
        let t: Vec<Track> = [(200.0, 600.0), (1200.0, 500.0), (900.0, 1300.0)]
            .iter()
            .map(|&(x, y)| ((x, y), (x, y - 30.0)))
            .collect();
        let m = PairGain::over_overlap(&prev_n, &curr, &t).unwrap();
        assert!(gap(&prev_n, &m.apply(&curr), 30) < 1.0, "{m:?}");
    }

    /// The trimming as first written: every one of [`TRIM_ROUNDS`] rounds fitted.
    fn trimmed_every_round(samples: &[(f64, f64)], frame: (f64, f64)) -> Option<PairGain> {
        let mut fit = Moments::of(samples.iter()).pair_gain(frame)?;
        for _ in 0..TRIM_ROUNDS {
            let residual = |&(x, y): &(f64, f64)| (y - (fit.gain * x + fit.offset_gray)).abs();
            let r: Vec<f64> = samples.iter().map(residual).collect();
            let mut order: Vec<u64> = r.iter().map(|v| v.to_bits()).collect();
            if order.is_empty() {
                return Some(fit);
            }
            let mid = order.len() / 2;
            let (_, &mut mad, _) = order.select_nth_unstable(mid);
            let bound = TRIM_MADS * 1.4826 * f64::from_bits(mad).max(0.5);
            let kept = samples.iter().zip(&r).filter(|(_, v)| **v <= bound);
            fit = Moments::of(kept.map(|(s, _)| s)).pair_gain(frame)?;
        }
        Some(fit)
    }

    #[test]
    fn stopping_when_the_trimming_settles_changes_no_bit() {
        // Seeded samples of a gain and offset with noise, a share of them off the map (a
        // sphere), from none to half: the trimming settles early or not at all.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for outliers in [0.0, 0.02, 0.1, 0.3, 0.5] {
            for noise in [0.0, 0.5, 3.0] {
                let samples: Vec<(f64, f64)> = (0..2500)
                    .map(|_| {
                        let x = 20.0 + 200.0 * next();
                        let off = next() < outliers;
                        let y = if off { 255.0 * next() } else { 1.3 * x - 12.0 };
                        (x, y + noise * (next() - 0.5))
                    })
                    .collect();
                let frame = (110.0, 55.0);
                let (ours, reference) = (
                    trimmed(&samples, frame),
                    trimmed_every_round(&samples, frame),
                );
                let bits = |g: Option<PairGain>| {
                    g.map(|g| {
                        (
                            g.gain.to_bits(),
                            g.offset_gray.to_bits(),
                            g.gap_gray.to_bits(),
                        )
                    })
                };
                assert_eq!(bits(ours), bits(reference), "{outliers} off, noise {noise}");
                assert!(ours.is_some());
            }
        }
    }

    #[test]
    fn pixels_off_the_grounds_map_are_trimmed() {
        // A bright square (a sphere, a car) over a ninth of the second frame: its pixels pair
        // with ground in the first that they do not show.
        let prev = frame(120, 0.0, 1e9, 0.0);
        let mut curr = frame(120, 0.0, 1e9, 0.0);
        for k in 0..curr.data.len() {
            if (k % 120) < 40 && (k / 120) < 40 {
                curr.data[k] = 140;
            }
        }
        let prev_n = normalise(&prev);
        let m = PairGain::over_overlap(&prev_n, &curr, &tracks(0.0)).unwrap();
        let carried = m.apply(&curr);
        let ground = |k: &usize| (k % 120) >= 40 || (k / 120) >= 40;
        let d: Vec<f64> = (0..curr.data.len())
            .filter(ground)
            .map(|k| (f64::from(prev_n.data[k]) - f64::from(carried.data[k])).abs())
            .collect();
        let gap = d.iter().sum::<f64>() / d.len() as f64;
        assert!(gap < 1.0, "{gap} {m:?}");
    }

    #[test]
    fn the_same_content_has_no_gap_and_too_little_has_no_map() {
        let prev = frame(120, 0.0, 1e9, 0.0);
        let curr = frame(120, 0.5, 1e9, 0.0);
        let prev_n = normalise(&prev);
        let m = PairGain::over_overlap(&prev_n, &curr, &tracks(0.5)).unwrap();
        assert!(m.gap_gray < 0.5, "{m:?}");
        let none = |t: &[Track]| PairGain::over_overlap(&prev_n, &curr, t);
        assert_eq!(none(&tracks(0.5)[..2]), None);
        let on_a_line: Vec<_> = (0..5)
            .map(|k| ((k as f32, 2.0 * k as f32), (k as f32, 2.0 * k as f32)))
            .collect();
        assert_eq!(none(&on_a_line), None);
        let nan = [((f32::NAN, 5.0), (5.0, 1e30)); 4];
        assert_eq!(none(&nan), None);
        // Mapped wholly outside the second frame.
        let away: Vec<_> = tracks(0.0)
            .iter()
            .map(|&(a, b)| (a, (b.0 + 1e6, b.1)))
            .collect();
        assert_eq!(none(&away), None);
        let flat = GrayImage {
            data: vec![9; 120 * 120],
            ..curr.clone()
        };
        assert_eq!(PairGain::over_overlap(&prev_n, &flat, &tracks(0.0)), None);
    }

    #[test]
    fn the_nearest_pixel_is_f64_rounds() {
        let n = 7u32;
        let by_round = |x: f64| {
            let c = x.round();
            (c >= 0.0 && c < f64::from(n)).then_some(c as usize)
        };
        let mut xs = vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e300,
            -1e300,
            -0.0,
        ];
        for k in -4..=40 {
            let half = f64::from(k) * 0.25 - 1.0;
            xs.extend([half, half.next_up(), half.next_down()]);
        }
        xs.extend([0.499_999_999_999_999_94, 6.499_999_999_999_999, 6.5]);
        for x in xs {
            assert_eq!(nearest(x, n), by_round(x), "{x}");
        }
        assert_eq!(nearest(0.0, 0), None);
    }
}
