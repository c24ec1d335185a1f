//! The corruption suite on the procedural ground, each estimator, as markdown.
//!
//! `cargo run --release -p ofvision --example corruption [PAIRS_PER_LEVEL [SEED [GROUND]]]
//! [NAME=VALUE ...]` (each `NAME=VALUE` an estimator parameter, as `flow-bench --param` sets
//! it): `SEED` draws the pairs (default 1), `GROUND` the procedural texture they are cut from
//! (default 5; the unrelated frames from the next one), so that the suite's promise is checked
//! on other draws and other ground than the tests'.

use ofsim::render::Texture;
use ofvision::corrupt::{markdown, score, suite, summarise, Source};
use ofvision::estimators::Tuning;
use ofvision::EstimatorKind;

/// The procedural ground, 5 cm a pixel, around `(x0, y0)` m.
struct Ground(Texture, f64, f64);

impl Source for Ground {
    fn at(&self, x: f64, y: f64) -> f64 {
        let s = 0.05;
        f64::from(self.0.sample(x * s + self.1, y * s + self.2, s)) * 255.0
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (assignments, args): (Vec<String>, Vec<String>) =
        std::env::args().skip(1).partition(|a| a.contains('='));
    let tuning = assignments
        .iter()
        .try_fold(Tuning::new(), |t, a| t.with(a))?;
    let arg = |k: usize, default: u64| args.get(k).and_then(|s| s.parse().ok()).unwrap_or(default);
    let (per_level, seed, ground) = (arg(0, 8) as usize, arg(1, 1), arg(2, 5));
    let source = Ground(Texture::procedural(ground), 7.0, 3.0);
    let other = Ground(Texture::procedural(ground + 1), 300.0, -200.0);
    let cases = suite(&source, &other, 200, per_level, seed)?;
    ofvision::set_opencv_threads(1)?;
    for kind in EstimatorKind::ALL {
        let outcomes = score(&cases, &mut || kind.build_tuned(&tuning))?;
        println!("{}", markdown(kind.name(), &summarise(&outcomes)));
    }
    Ok(())
}
