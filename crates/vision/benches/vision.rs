//! Vision speed: the paper's tracking flown with vision in the loop (rendering, the default
//! estimator, eq (28), the filter and the controller; the whole landing, so that the real-time
//! factor is the flight time over the median), and each estimator on the frames of
//! `data/sequences/translation` in order (a stream, as a flight gives them; one core for OpenCV).
//!
//! `cargo bench -p ofvision --bench vision`

use criterion::{criterion_group, criterion_main, Criterion};
use ofsim::scenario::Scenario;
use ofvision::recorded::Sequence;
use std::hint::black_box;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn in_loop(c: &mut Criterion) {
    let sc =
        Scenario::load(&root().join("data/scenarios/vision_tracking.toml"), &[]).expect("scenario");
    let (s, _) = ofvision::in_loop::fly(&sc, None, None).expect("vision in the loop");
    let mut g = c.benchmark_group("vision_in_the_loop");
    g.sample_size(10);
    g.bench_function(
        format!("tracking_landing_{:.1}_s_of_flight", s.flight_time_s),
        |b| b.iter(|| black_box(ofvision::in_loop::fly(&sc, None, None))),
    );
    g.finish();
}

fn estimators(c: &mut Criterion) {
    ofvision::set_opencv_threads(1).expect("opencv threads");
    let mut seq = Sequence::open(&root().join("data/sequences/translation")).expect("sequence");
    let frames: Vec<_> = (0..seq.rows.len())
        .map(|i| seq.section(i).expect("frame"))
        .collect();
    let mut g = c.benchmark_group("estimators_per_pair");
    for &name in ofvision::estimators::NAMES {
        let mut est = ofvision::estimators::by_name(name).expect("estimator");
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

criterion_group!(benches, in_loop, estimators);
criterion_main!(benches);
