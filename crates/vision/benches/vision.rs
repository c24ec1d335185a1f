//! Estimator speed: each estimator on the frames of `data/sequences/translation` in order (a
//! stream, as a flight gives them; one core for OpenCV), and the repetition test alone at the
//! searches the loop (a gyro prior: about 9 px) and a pair without a prior (about 55 px) make.
//! Vision in the loop is timed by `cargo bench -p ofloop --bench loop`.
//!
//! `cargo bench -p ofvision --bench vision`

use criterion::{criterion_group, criterion_main, Criterion};
use ofvision::recorded::Sequence;
use std::hint::black_box;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn estimators(c: &mut Criterion) {
    ofvision::set_opencv_threads(1).expect("opencv threads");
    let mut seq = Sequence::open(&root().join("data/sequences/translation")).expect("sequence");
    let frames: Vec<_> = (0..seq.rows.len())
        .map(|i| seq.section(i).expect("frame"))
        .collect();
    let mut g = c.benchmark_group("estimators_per_pair");
    for kind in ofvision::EstimatorKind::ALL {
        let name = kind.name();
        let mut est = kind.build().expect("estimator");
        let mut k = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                // The pairs in order, round and round: a stream but for one pair a lap.
                let i = k % (frames.len() - 1);
                k += 1;
                black_box(est.estimate(&frames[i], &frames[i + 1]))
            })
        });
    }
    g.finish();
}

fn repetition(c: &mut Criterion) {
    ofvision::set_opencv_threads(1).expect("opencv threads");
    let mut seq = Sequence::open(&root().join("data/sequences/translation")).expect("sequence");
    let frame = seq.section(0).expect("frame");
    let mut g = c.benchmark_group("repetition");
    for radius_px in [9.0, 55.0] {
        g.bench_function(format!("radius_{radius_px}_px"), |b| {
            b.iter(|| black_box(ofvision::repetition::nearest_repeat(&frame, radius_px)))
        });
    }
    g.finish();
}

criterion_group!(benches, estimators, repetition);
criterion_main!(benches);
