//! Outdoor corruptions the suite does not make: motion blur, a gamma change, over- and
//! under-exposure with clipping, JPEG compression, vignetting, dead pixels, low light, a cloud's
//! shadow, and a few together; each on pairs moved 3 and 20 px, without a prior and from one
//! 3 px off the motion. For each estimator: the pairs refused, the worst error of an accepted
//! estimate, and the highest quality an estimate more than 1 px off carried.
//!
//! `cargo run --release -p ofvision --example outdoor_suite [PAIRS_PER_LEVEL] [NAME=VALUE ...]`
//! (each `NAME=VALUE` an estimator parameter, as `flow-bench --param` sets it)

use ofsim::render::Texture;
use ofvision::corrupt::{prior_off, score_with, suite_at, Class, Source};
use ofvision::estimators::Tuning;
use ofvision::outdoor::{outdoor, Outdoor};
use ofvision::EstimatorKind;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The procedural ground, 5 cm a pixel, around `(x0, y0)` m.
struct Ground(Texture, f64, f64);

impl Source for Ground {
    fn at(&self, x: f64, y: f64) -> f64 {
        let s = 0.05;
        f64::from(self.0.sample(x * s + self.1, y * s + self.2, s)) * 255.0
    }
}

fn shifts(class: Class) -> &'static [f64] {
    match class {
        Class::Shift => &[3.0, 20.0],
        _ => &[],
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (assignments, args): (Vec<String>, Vec<String>) =
        std::env::args().skip(1).partition(|a| a.contains('='));
    let tuning = assignments
        .iter()
        .try_fold(Tuning::new(), |t, a| t.with(a))?;
    let per_level = args.first().and_then(|s| s.parse().ok()).unwrap_or(8);
    ofvision::set_opencv_threads(1)?;
    let ground = Ground(Texture::procedural(5), 7.0, 3.0);
    let far = Ground(Texture::procedural(6), 300.0, -200.0);
    let base = suite_at(&ground, &far, 200, per_level, 3, shifts)?;
    let mut r = ChaCha8Rng::seed_from_u64(4);
    println!("| corruption | estimator | prior | pairs | refused | worst error px | worst quality over 1 px |");
    println!("|---|---|---|---|---|---|---|");
    for kind in Outdoor::ALL {
        let cases = base
            .iter()
            .map(|c| outdoor(c, kind, &mut r))
            .collect::<Result<Vec<_>, _>>()?;
        for est in EstimatorKind::ALL {
            for (label, off) in [("none", None), ("3 px off", Some(3.0))] {
                let prior = |c: &_| off.and_then(|d| prior_off(c, d, 0.0));
                let out = score_with(&cases, &mut || est.build_tuned(&tuning), &prior)?;
                let refused = out.iter().filter(|o| o.verdict.is_err()).count();
                let worst = out.iter().filter_map(|o| o.error_px).fold(0.0f64, f64::max);
                let bad_q = out
                    .iter()
                    .filter(|o| o.error_px.is_some_and(|e| e > 1.0))
                    .filter_map(|o| o.verdict.as_ref().ok().copied())
                    .max();
                println!(
                    "| {} | {} | {label} | {} | {refused} | {worst:.2} | {} |",
                    kind.name(),
                    est.name(),
                    out.len(),
                    bad_q.map_or("-".to_owned(), |q| q.to_string())
                );
            }
        }
    }
    Ok(())
}
