//! Vision in the loop: the paper's tracking (and its tracking with avoidance) flown on rendered
//! frames through the default estimator, eq (28) and the filter lands at the target under
//! 0.5 m/s (and clear of the obstacle).
#![allow(clippy::unwrap_used)]

use ofsim::scenario::{overrides, Scenario, ScenarioErrorKind};
use ofsim::sim::ExitStatus;
use std::path::PathBuf;

#[test]
fn vision_in_the_loop_lands_at_the_target() {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios/vision_tracking.toml");
    let sc = Scenario::load(&p, &[]).unwrap();
    let (s, est) = ofloop::fly(&sc, None, None, None).unwrap();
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

/// Fig. 5-6 with vision: the obstacle sphere crosses the section for about half a second near
/// t = 9.5 s (its pixels move unlike the ground's: outliers the robust fit must refuse), and the
/// vehicle still lands at the target without touching it.
#[test]
fn vision_in_the_loop_avoids_the_obstacle_and_lands() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/scenarios/vision_avoidance.toml");
    let sc = Scenario::load(&p, &[]).unwrap();
    let (s, est) = ofloop::fly(&sc, None, None, None).unwrap();
    assert_eq!(s.exit, ExitStatus::Landed, "{}", s.exit_reason);
    assert!(s.impact_speed_m_s.unwrap() < 0.5);
    assert!(s.landing_error_m.unwrap() < 0.5);
    // The sphere's collision radius is 0.1 m; the clearance is measured from it.
    let clearance = s.min_obstacle_clearance_m.unwrap();
    assert!(clearance > 0.1, "clearance {clearance} m");
    assert!(
        est.failures * 20 < est.frames,
        "{} of {} estimates failed",
        est.failures,
        est.frames
    );
}

/// Lost camera frames with vision: the pair after a lost frame spans two frame intervals, and
/// eq (28) is given that interval (given one, it doubled the flow and the rotation's share of
/// `A|b`, and the target left the view). A third of the frames lost, the landing is unchanged.
#[test]
fn vision_in_the_loop_lands_through_lost_frames() {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios/vision_tracking.toml");
    let sc = Scenario::load(&p, &overrides(&[("faults.frame_drop_rate", "0.3")])).unwrap();
    let (s, est) = ofloop::fly(&sc, None, None, None).unwrap();
    assert_eq!(s.exit, ExitStatus::Landed, "{}", s.exit_reason);
    assert!(s.impact_speed_m_s.unwrap() < 0.5);
    assert!(s.landing_error_m.unwrap() < 0.5);
    // About 30 % of the ~465 frames lost: the estimator saw about 325.
    assert!((250..400).contains(&est.frames), "{} frames", est.frames);
    assert!(est.failures * 20 < est.frames);
}

/// The estimator a scenario names is one of ofvision's, checked when the scenario is loaded for
/// vision: a misspelt one is refused with its key, as a scenario that is not a vision one.
#[test]
fn a_misspelt_estimator_is_refused_at_load() {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios/vision_tracking.toml");
    let e = ofloop::load(&p, &overrides(&[("flow.estimator", "sift")])).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("flow.estimator"));
    assert!(matches!(e.kind, ScenarioErrorKind::WrongType(_)), "{e}");
    assert!(e.to_string().contains("vision_tracking.toml"), "{e}");
    let klt = ofloop::load(&p, &overrides(&[("flow.estimator", "lk")])).unwrap();
    assert_eq!(
        ofloop::estimator_of(&klt).unwrap(),
        ofvision::EstimatorKind::Lk
    );
    let not_vision =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios/tracking.toml");
    let e = ofloop::load(&not_vision, &[]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("flow.mode"));
}
