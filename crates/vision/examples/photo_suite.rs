//! The corruption suite and the levels past it on your own photos: sections of `SOURCE` (any
//! image OpenCV reads, gray, scaled by `SCALE`), with `OTHER` for the occlusions and the
//! unrelated frames. For each estimator, the pairs refused and the rows where an estimate more
//! than 1 px off was accepted, with the highest quality such an estimate carried.
//!
//! A source must be at least [`ofvision::corrupt::min_source_side`] px a side (420 for the 200 px sections) after
//! scaling; `OTHER` likewise. With `PHOTO_SUITE_DETAIL` set, each suite pair `klt` accepts
//! above quality 50 more than 1 px off is printed with its numbers; with `PHOTO_SUITE_TABLE`,
//! each estimator's table of the suite (as the `corruption` example prints it). A photo is a
//! source through bicubic interpolation: its `b` carries a few hundredths of a pixel of that
//! ([`FrameSource`]).
//!
//! `cargo run --release -p ofvision --example photo_suite -- SOURCE OTHER [SCALE] [PAIRS_PER_LEVEL] [NAME=VALUE ...]`
//!
//! Each `NAME=VALUE` sets an estimator parameter for every estimator that has it, as
//! `flow-bench --param` does (`rematch_gap_gray=2`, `max_corners=120`).

use ofvision::corrupt::{
    corner_error_px, levels, levels_beyond, score_with, suite_at, summarise, verdict_line, Case,
    FrameSource,
};
use ofvision::estimators::Tuning;
use ofvision::{EstimatorKind, GrayImage, Prior};
use opencv::core::{Mat, Size};
use opencv::prelude::*;
use opencv::{imgcodecs, imgproc};

fn load(path: &str, scale: f64) -> Result<GrayImage, Box<dyn std::error::Error>> {
    let m = imgcodecs::imread(path, imgcodecs::IMREAD_GRAYSCALE)?;
    if m.empty() {
        return Err(format!("{path}: OpenCV cannot read it").into());
    }
    let mut small = Mat::default();
    let size = Size::new(
        (f64::from(m.cols()) * scale).round() as i32,
        (f64::from(m.rows()) * scale).round() as i32,
    );
    imgproc::resize(&m, &mut small, size, 0.0, 0.0, imgproc::INTER_AREA)?;
    Ok(GrayImage {
        width: small.cols() as u32,
        height: small.rows() as u32,
        data: small.data_bytes()?.to_vec(),
    })
}

fn report(title: &str, cases: &[Case], tuning: &Tuning) -> Result<(), Box<dyn std::error::Error>> {
    println!("## {title} ({} pairs)\n", cases.len());
    for kind in EstimatorKind::ALL {
        let rows = summarise(&score_with(
            cases,
            &mut || kind.build_tuned(tuning),
            &|_| None,
        )?);
        println!("{}", verdict_line(kind.name(), &rows));
    }
    println!();
    Ok(())
}

/// Each suite pair `klt` accepts above quality 50 more than 1 px off: its numbers against
/// the truth.
fn detail(cases: &[Case], tuning: &Tuning) -> Result<(), Box<dyn std::error::Error>> {
    for (i, c) in cases.iter().enumerate() {
        let mut est = EstimatorKind::Klt.build_tuned(tuning)?;
        let (Ok(e), Some(t)) = (est.estimate_with(&c.prev, &c.curr, None), c.truth) else {
            continue;
        };
        let p = Prior {
            a: e.a,
            b_px: e.b_px,
        };
        let err = corner_error_px(&p, &t, 200);
        if err > 1.0 && e.quality > 50 {
            println!(
                "pair {i}, {} {}: {err:.2} px off at quality {} ({} tracked, {} inliers, \
                 residual {:.3} px, corner sigma {:.3} px); A {:?} b {:?} against A {:?} b {:?}",
                c.class.name(),
                c.level,
                e.quality,
                e.tracked,
                e.inliers,
                e.residual_px,
                e.corner_sigma_px,
                e.a,
                e.b_px,
                t.a,
                t.b_px
            );
        }
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (assignments, args): (Vec<String>, Vec<String>) =
        std::env::args().skip(1).partition(|a| a.contains('='));
    let tuning = assignments
        .iter()
        .try_fold(Tuning::new(), |t, a| t.with(a))?;
    let (Some(src), Some(other)) = (args.first(), args.get(1)) else {
        return Err(
            "usage: photo_suite SOURCE OTHER [SCALE] [PAIRS_PER_LEVEL] [NAME=VALUE ...]".into(),
        );
    };
    let scale: f64 = match args.get(2) {
        None => 1.0,
        Some(s) => s
            .parse()
            .ok()
            .filter(|v: &f64| *v > 0.0 && *v <= 4.0)
            .ok_or_else(|| format!("SCALE `{s}` is not a number over 0 and at most 4"))?,
    };
    let per_level: usize = match args.get(3) {
        None => 8,
        Some(s) => s
            .parse()
            .ok()
            .filter(|n| (1..=1000).contains(n))
            .ok_or_else(|| format!("PAIRS_PER_LEVEL `{s}` is not a whole number 1 to 1000"))?,
    };
    ofvision::set_opencv_threads(1)?;
    let source = FrameSource::new(load(src, scale)?, 200).map_err(|e| format!("{src}: {e}"))?;
    let other = FrameSource::new(load(other, 1.0)?, 200).map_err(|e| format!("{other}: {e}"))?;
    let cases = suite_at(&source, &other, 200, per_level, 1, levels)?;
    if std::env::var_os("PHOTO_SUITE_DETAIL").is_some() {
        detail(&cases, &tuning)?;
    }
    if std::env::var_os("PHOTO_SUITE_TABLE").is_some() {
        for kind in EstimatorKind::ALL {
            let make = &mut || kind.build_tuned(&tuning);
            let rows = summarise(&score_with(&cases, make, &|_| None)?);
            println!("{}", ofvision::corrupt::markdown(kind.name(), &rows));
        }
    }
    report("suite", &cases, &tuning)?;
    let beyond = suite_at(&source, &other, 200, per_level, 2, levels_beyond)?;
    report("beyond", &beyond, &tuning)?;
    Ok(())
}
