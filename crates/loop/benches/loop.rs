//! Vision in the loop: the paper's tracking flown with rendered frames, the default estimator,
//! eq (28), the filter and the controller; the whole landing, so that the real-time factor is
//! the flight time over the median.
//!
//! `cargo bench -p ofloop --bench loop`

use criterion::{criterion_group, criterion_main, Criterion};
use ofsim::scenario::Scenario;
use std::hint::black_box;
use std::path::PathBuf;

fn in_loop(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let sc = match Scenario::load(&root.join("data/scenarios/vision_tracking.toml"), &[]) {
        Ok(sc) => sc,
        Err(e) => return eprintln!("{e}"),
    };
    let Ok((s, _)) = ofloop::fly(&sc, None, None, None) else {
        return eprintln!("vision in the loop failed");
    };
    let mut g = c.benchmark_group("vision_in_the_loop");
    g.sample_size(10);
    g.bench_function(
        format!("tracking_landing_{:.1}_s_of_flight", s.flight_time_s),
        |b| b.iter(|| black_box(ofloop::fly(&sc, None, None, None).is_ok())),
    );
    g.finish();
}

criterion_group!(benches, in_loop);
criterion_main!(benches);
