//! How much of an estimator's `b` error on a photo is the photo's resampling: pure shifts of
//! `SOURCE` (gray, as `photo_suite` reads it), the two frames sampled from it at chosen subpixel
//! phases through [`FrameSource`]'s bicubic interpolation, the error's bias and standard
//! deviation per axis for each way of sampling:
//!
//! * `prev on pixels`: the first frame on the photo's own pixels, the second at any phase;
//! * `same phase`: both at one random phase (a whole-pixel shift between them);
//! * `two phases`: each at its own random phase, as the corruption suite draws its pairs.
//!
//! `cargo run --release -p ofvision --example photo_phases -- SOURCE [SHIFT_PX [PAIRS [ESTIMATOR]]]`
//! (defaults 20 px, 24 pairs, `klt`; the shifts' directions and phases from a fixed seed).

use ofvision::corrupt::{self, FrameSource};
use ofvision::{EstimatorKind, GrayImage, Prior};
use opencv::imgcodecs;
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The 200 x 200 section whose centre sits at `(dx, dy)` px from the photo's centre (none
/// for a centre not finite).
fn section(src: &FrameSource, (dx, dy): (f64, f64)) -> Option<GrayImage> {
    let shift = Prior {
        b_px: [dx, dy],
        ..Prior::IDENTITY
    };
    corrupt::section(src, 200, &shift)
}

/// Where the two frames' centres are for a shift `t`, a random phase `j` and the sampling.
fn centres(sampling: &str, t: (f64, f64), j: (f64, f64)) -> ((f64, f64), (f64, f64)) {
    match sampling {
        "prev on pixels" => ((0.0, 0.0), t),
        "same phase" => (j, (j.0 + t.0.round(), j.1 + t.1.round())),
        _ => (j, (j.0 + t.0, j.1 + t.1)),
    }
}

/// Mean and sample standard deviation (of at least two values).
fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|e| (e - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .ok_or("usage: photo_phases SOURCE [SHIFT_PX [PAIRS [ESTIMATOR]]]")?;
    let shift_px: f64 = args.get(1).map_or(Ok(20.0), |s| s.parse())?;
    let pairs: usize = args.get(2).map_or(Ok(24), |s| s.parse())?;
    let kind: EstimatorKind = args.get(3).map_or("klt", String::as_str).parse()?;
    let m = imgcodecs::imread(path, imgcodecs::IMREAD_GRAYSCALE)?;
    if m.empty() {
        return Err(format!("{path}: OpenCV cannot read it").into());
    }
    let frame = GrayImage::from_raw(m.cols() as u32, m.rows() as u32, m.data_bytes()?.to_vec())?;
    let src = FrameSource::new(frame, 200)?;
    ofvision::set_opencv_threads(1)?;
    println!("| sampling | pairs measured | b bias x, y px | b std x, y px |\n|---|---|---|---|");
    for sampling in ["prev on pixels", "same phase", "two phases"] {
        let mut r = ChaCha8Rng::seed_from_u64(1);
        let (mut ex, mut ey) = (Vec::new(), Vec::new());
        for _ in 0..pairs {
            let dir = r.random_range(0.0..std::f64::consts::TAU);
            let j = (r.random_range(-0.5..0.5), r.random_range(-0.5..0.5));
            let t = (shift_px * dir.cos(), shift_px * dir.sin());
            let (c0, c1) = centres(sampling, t, j);
            let (Some(prev), Some(curr)) = (section(&src, c0), section(&src, c1)) else {
                continue;
            };
            let mut est = kind.build()?;
            if let Ok(e) = est.estimate(&prev, &curr) {
                ex.push(e.b_px[0] - (c1.0 - c0.0));
                ey.push(e.b_px[1] - (c1.1 - c0.1));
            }
        }
        if ex.len() < 2 {
            println!("| {sampling} | {} of {pairs} | - | - |", ex.len());
            continue;
        }
        let ((mx, sx), (my, sy)) = (mean_std(&ex), mean_std(&ey));
        println!(
            "| {sampling} | {} of {pairs} | {mx:+.4}, {my:+.4} | {sx:.4}, {sy:.4} |",
            ex.len()
        );
    }
    Ok(())
}
