//! Past the corruption suite: each estimator at the levels of [`levels_beyond`] (shifts to
//! 150 px, rotations to 180 deg, scales 0.6-1.5, exposure x0.4-2, blur to 6 px, noise to 60 gray
//! levels, 90 % occluded, unrelated sections of the same ground), then on a repetitive ground
//! (a checkerboard of sines, period 24 or 32 px, with a little of the procedural ground in it)
//! at the suite's own levels, without a prior and from one 3 px off the motion (a gyro prior's
//! error). For each estimator, the pairs refused and the rows where an estimate more than 1 px
//! off was accepted, with the highest quality such an estimate carried.
//!
//! `cargo run --release -p ofvision --example beyond_suite [PAIRS_PER_LEVEL] [NAME=VALUE ...]`
//! (each `NAME=VALUE` an estimator parameter, as `flow-bench --param` sets it)

use ofsim::render::Texture;
use ofvision::corrupt::{
    levels, levels_beyond, prior_off, score_with, suite_at, summarise, verdict_line, Case,
    Repetitive, Source,
};
use ofvision::estimators::Tuning;
use ofvision::EstimatorKind;
use ofvision::Prior;

/// The procedural ground, 5 cm a pixel, around `(x0, y0)` m.
struct Ground(Texture, f64, f64);

impl Source for Ground {
    fn at(&self, x: f64, y: f64) -> f64 {
        let s = 0.05;
        f64::from(self.0.sample(x * s + self.1, y * s + self.2, s)) * 255.0
    }
}

fn report(
    title: &str,
    cases: &[Case],
    tuning: &Tuning,
    prior: &dyn Fn(&Case) -> Option<Prior>,
) -> Result<(), Box<dyn std::error::Error>> {
    println!("## {title} ({} pairs)\n", cases.len());
    for kind in EstimatorKind::ALL {
        let rows = summarise(&score_with(cases, &mut || kind.build_tuned(tuning), prior)?);
        println!("{}", verdict_line(kind.name(), &rows));
    }
    println!();
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (assignments, args): (Vec<String>, Vec<String>) =
        std::env::args().skip(1).partition(|a| a.contains('='));
    let tuning = assignments
        .iter()
        .try_fold(Tuning::new(), |t, a| t.with(a))?;
    let per_level = args.first().and_then(|s| s.parse().ok()).unwrap_or(12);
    ofvision::set_opencv_threads(1)?;
    let ground = || Ground(Texture::procedural(5), 7.0, 3.0);
    // Occluders and unrelated sections from the same ground, 25 m away.
    let far = Ground(Texture::procedural(5), 27.0, -12.0);
    let cases = suite_at(&ground(), &far, 200, per_level, 1, levels_beyond)?;
    report("past the suite's levels", &cases, &tuning, &|_| None)?;
    for (period_px, share) in [(24.0, 0.1), (32.0, 0.02)] {
        let source = Repetitive {
            period_px,
            share,
            ground: ground(),
        };
        let cases = suite_at(&source, &far, 200, per_level, 1, levels)?;
        let title = format!("repetitive ground, period {period_px} px, {share} of texture");
        report(&title, &cases, &tuning, &|_| None)?;
        // A prior 2.97 px off the motion (a gyro prior's error).
        let off = |c: &Case| prior_off(c, 2.1, -2.1);
        report(&format!("{title}, a prior 3 px off"), &cases, &tuning, &off)?;
    }
    Ok(())
}
