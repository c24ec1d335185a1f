//! Vision in the loop: the paper's tracking flown on rendered frames through the default
//! estimator, eq (28) and the filter lands at the target under 0.5 m/s.
#![allow(clippy::unwrap_used)]

use ofsim::scenario::Scenario;
use ofsim::sim::ExitStatus;
use std::path::PathBuf;

#[test]
fn vision_in_the_loop_lands_at_the_target() {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios/vision_tracking.toml");
    let sc = Scenario::load(&p, &[]).unwrap();
    let (s, est) = ofvision::in_loop::fly(&sc, None, None).unwrap();
    assert_eq!(s.exit, ExitStatus::Landed, "{}", s.exit_reason);
    assert!(s.impact_speed_m_s.unwrap() < 0.5);
    assert!(s.landing_error_m.unwrap() < 0.5);
    assert!(est.frames > 400, "{} frames", est.frames);
    assert!(
        est.failures * 20 < est.frames,
        "{} of {} estimates failed",
        est.failures,
        est.frames
    );
    // ofsim alone refuses the vision mode with a clear reason
    let refused = ofsim::sim::run(&sc, None);
    assert!(
        refused.exit_reason.contains("ofvision"),
        "{}",
        refused.exit_reason
    );
}
