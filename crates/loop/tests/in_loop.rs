//! Vision in the loop: the paper's tracking (and its tracking with avoidance) flown on rendered
//! frames through the default estimator, eq (28) and the filter lands at the target under
//! 0.5 m/s (and clear of the obstacle).
#![allow(clippy::unwrap_used)]

use ofsim::campaign::{run_scenario, Profile};
use ofsim::metrics::Summary;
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
    // Every frame rendered is counted with its time, the first without an estimate.
    assert_eq!(est.frames_fetched, est.frames + 1);
    assert!(est.fetch_s > 0.0 && est.ms_per_frame_fetched().is_finite());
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

/// Exposure steps in flight (an auto-exposure's, up to 50 % either way about every 10 frames):
/// the frames are normalised for gain and bias and the pair's gray levels re-matched, so the
/// flow is refused no more often and the landing is as without them. The log carries each
/// frame's gain; a scenario with nothing from frames refuses the fault.
#[test]
fn vision_in_the_loop_lands_through_exposure_steps() {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios/vision_tracking.toml");
    let steps = [
        ("faults.exposure_step_rate", "0.1"),
        ("faults.exposure_gain_max", "1.5"),
    ];
    let sc = Scenario::load(&p, &overrides(&steps)).unwrap();
    let mut rows = Vec::new();
    let (s, est) = ofloop::fly(&sc, None, None, Some(&mut rows)).unwrap();
    assert_eq!(s.exit, ExitStatus::Landed, "{}", s.exit_reason);
    assert!(s.impact_speed_m_s.unwrap() < 0.5);
    assert!(s.landing_error_m.unwrap() < 0.5);
    assert!(
        est.failures * 20 < est.frames,
        "{} of {}",
        est.failures,
        est.frames
    );
    let gains: Vec<f64> = rows.iter().map(|r| r.exposure_gain).collect();
    let changes = gains.windows(2).filter(|w| w[0] != w[1]).count();
    // About one frame in ten of ~465.
    assert!((20..80).contains(&changes), "{changes} steps");
    assert!(gains.iter().all(|g| (1.0 / 1.5..=1.5).contains(g)));
    let ideal =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios/tracking.toml");
    let e = Scenario::load(&ideal, &overrides(&steps)).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("faults.exposure_step_rate"), "{e}");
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

/// A flow from frames on a section smaller than any estimator measures is an impossible
/// scenario, refused at load with its key (it flew to the time limit, every frame refused);
/// the smallest section that can be measured loads, and a section that small is no error when
/// only the target comes from the frames.
#[test]
fn a_section_too_small_to_measure_is_refused_at_load() {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios/vision_tracking.toml");
    let px = |v: u32| ("camera.section_px".to_string(), v.to_string());
    let load = |sets: &[(String, String)]| {
        let sets: Vec<(&str, &str)> = sets.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
        ofloop::load(&p, &overrides(&sets))
    };
    for small in [1, ofvision::MIN_FRAME_PX - 1] {
        let e = load(&[px(small)]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("camera.section_px"), "{e}");
        assert!(matches!(e.kind, ScenarioErrorKind::OutOfRange(_)), "{e}");
        assert!(e.to_string().contains(&format!("is {small} px")), "{e}");
    }
    load(&[px(ofvision::MIN_FRAME_PX)]).unwrap();
    let ideal_flow =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios/tracking.toml");
    let target_only = [("sensing.target", "vision"), ("camera.section_px", "1")];
    ofloop::load(&ideal_flow, &overrides(&target_only)).unwrap();
}

/// `flow.estimator_params` tunes the estimator a scenario flies (its parameters recorded in
/// the provenance), and a name no estimator has or a value out of its range is refused at load
/// with its key.
#[test]
fn estimator_params_tune_the_flight_and_bad_ones_are_refused_at_load() {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios/vision_tracking.toml");
    let set = |k: &str, v: &str| ofloop::load(&p, &overrides(&[(k, v)]));
    let sc = set("flow.estimator_params.max_corners", "80").unwrap();
    let (s, est) = ofloop::fly(&sc, None, None, None).unwrap();
    assert_eq!(s.exit, ExitStatus::Landed, "{}", s.exit_reason);
    let params = est.estimator.parameters();
    assert_eq!((params.name, params.features.max_corners), ("klt", 80));
    let recorded = ofloop::provenance(&sc, est.estimator.as_ref());
    let json = serde_json::to_value(&recorded).unwrap();
    assert_eq!(json["estimator"]["features"]["max_corners"], 80, "{json}");
    // ECC's names are plain keys too (`ecc_`, not `ecc.`: `--set` splits at dots).
    let sc = ofloop::load(
        &p,
        &overrides(&[
            ("flow.estimator", "lk-ecc"),
            ("flow.estimator_params.ecc_max_iterations", "7"),
        ]),
    )
    .unwrap();
    let kind = ofloop::estimator_of(&sc).unwrap();
    let built = ofloop::build_estimator(&sc, kind).unwrap();
    assert_eq!(built.parameters().ecc.map(|e| e.max_iterations), Some(7));
    let e = set("flow.estimator_params.max_corner", "80").unwrap_err();
    assert_eq!(
        e.key.as_deref(),
        Some("flow.estimator_params.max_corner"),
        "{e}"
    );
    let e = set("flow.estimator_params.min_distance_px", "inf").unwrap_err();
    assert_eq!(
        e.key.as_deref(),
        Some("flow.estimator_params.min_distance_px")
    );
    assert!(
        e.to_string().ends_with("must be 0 to 1024 px (is inf)"),
        "{e}"
    );
    let e = set("flow.estimator_params.lk_levels", "2.5").unwrap_err();
    assert!(e.to_string().contains("a whole number"), "{e}");
}

fn load(name: &str, pairs: &[(&str, &str)]) -> Scenario {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../data/scenarios/{name}.toml"));
    Scenario::load(&p, &overrides(pairs)).unwrap()
}

/// Run `run` of the campaign of scenario `name` with `pairs` set, at `profile`'s `level`, flown
/// as `ofvision campaign --replay` flies it.
fn replay(name: &str, pairs: &[(&str, &str)], profile: Profile, level: f64, run: u64) -> Summary {
    let sc = run_scenario(&load(name, pairs), profile, level, run).unwrap();
    ofloop::fly(&sc, None, None, None).unwrap().0
}

/// Every input from the frames: the flow, and the target's bearing from the pad the renderer
/// draws at the target (found from the 20 m start to the skids).
#[test]
fn with_the_target_from_the_frames_it_lands_on_the_pad() {
    let sc = load("vision_all_tracking", &[]);
    let (s, _) = ofloop::fly(&sc, None, None, None).unwrap();
    assert_eq!(s.exit, ExitStatus::Landed, "{}", s.exit_reason);
    assert!(s.impact_speed_m_s.unwrap() < 0.5);
    assert!(s.landing_error_m.unwrap() < 0.5, "{:?}", s.landing_error_m);
    let v = s.vision.unwrap();
    assert!(
        v.target_found * 100 >= v.target_frames * 95,
        "target found in {} of {} frames",
        v.target_found,
        v.target_frames
    );
    // A pixel of the 640 px, 60 degree camera is 1.6e-3 rad.
    let p99 = v.target_error_p99_rad.unwrap();
    assert!(p99 < 3e-3, "bearing error p99 {p99} rad");
    // The height the no-flow fallback holds on near the ground, from the pad's size.
    let p99 = v.pad_height_error_p99_rel.unwrap();
    assert!(p99 < 0.02, "pad height error p99 {p99}");
}

/// The same at other headings (the start's yaw and the setpoint turned alike, as the `heading`
/// campaign profile turns them): the pad is seen turned in the image, its cells at any angle
/// to the pixel grid (OpenCV's fixed corner window drew the centre 3 px off there, at yaw 0
/// not: with it, `sensing.pad_corner_window_px = 5`, the first flight's p99 is 5.6e-3 rad
/// against 1.4e-3).
#[test]
fn with_the_target_from_the_frames_it_lands_at_any_heading() {
    for (start, yaw) in [
        ("[8.0, -6.0, -20.0]", "0.8"),
        ("[-10.0, 4.0, -18.0]", "-2.4"),
    ] {
        let rpy = format!("[0.0, 0.0, {yaw}]");
        let sc = load(
            "vision_all_tracking",
            &[
                ("initial.position_ned_m", start),
                ("initial.attitude_rpy_rad", &rpy),
                ("controller.yaw_sp_rad", yaw),
            ],
        );
        let (s, _) = ofloop::fly(&sc, None, None, None).unwrap();
        assert_eq!(s.exit, ExitStatus::Landed, "yaw {yaw}: {}", s.exit_reason);
        assert!(s.impact_speed_m_s.unwrap() < 0.5, "yaw {yaw}");
        assert!(s.landing_error_m.unwrap() < 0.5, "yaw {yaw}");
        let v = s.vision.unwrap();
        let p99 = v.target_error_p99_rad.unwrap();
        println!(
            "yaw {yaw}: found {}/{}, bearing p99 {p99:.2e} rad, height p99 {:?}",
            v.target_found, v.target_frames, v.pad_height_error_p99_rel
        );
        assert!(v.target_found * 100 >= v.target_frames * 95, "yaw {yaw}");
        assert!(p99 < 3e-3, "yaw {yaw}: bearing error p99 {p99} rad");
        let p99 = v.pad_height_error_p99_rel.unwrap();
        assert!(p99 < 0.02, "yaw {yaw}: pad height error p99 {p99}");
    }
}

/// The target flow beside the pad (README): the avoidance campaign comes down beside the pad,
/// where the target's direction is far from the vertical and the pad height's rate enters the
/// flow times `|q|`. With directions up to 60 degrees off the vertical, run 44 (flown with the
/// target flow) met a jump of the pad's measured height at 0.5 m (0.54 to 0.60 m), a spike of
/// 1 1/s in the horizontal flow, a growing oscillation, and touched down at 3.3 m/s; with
/// directions up to 30 degrees (`ofcore::target_flow::MIN_COS_FROM_VERTICAL`) it lands (0.082
/// m/s measured).
#[test]
fn beside_the_pad_the_target_flow_keeps_to_directions_near_the_vertical_and_it_lands() {
    let pairs = [("controller.no_flow.from_target_below_m", "5")];
    let s = replay(
        "vision_avoidance_collision",
        &pairs,
        Profile::Nominal,
        0.0,
        44,
    );
    let impact = s.impact_speed_m_s.unwrap_or(f64::NAN);
    assert!(
        s.exit == ExitStatus::Landed && impact < 0.2,
        "{:?} at {impact} m/s: {}",
        s.exit,
        s.exit_reason
    );
}

/// The class of the all-vision hard touchdowns (README): in the last decimetre the section
/// sees a few cells of the smallest marker, the flow is refused past its hold, the no-flow
/// fallback climbs, and the flow it comes back to reads the climb as a large one. Run 592 of
/// the 1000-run campaign is one: without the near-ground hold, and with the innovation gate
/// comparing with a filtered flow of any age, it touches down above 0.5 m/s (0.535); with the
/// hold (the pad's height under `no_flow.hold_below_m`) it lands softly (0.051). The gate's
/// bound on its reference's age alone lands it at 0.317 m/s.
#[test]
fn near_the_pad_a_lost_flow_is_held_and_the_touchdown_is_soft() {
    let impact = |hold: &str| {
        let gate_age = if hold == "0" { "1000" } else { "0.25" };
        let pairs = [
            ("controller.no_flow.hold_below_m", hold),
            ("controller.validity.max_gate_reference_age_s", gate_age),
            // The campaign was flown without the target flow, with OpenCV's fixed corner
            // window and without the gray levels' re-match: replayed so (with the re-match this
            // run lands at 0.27 m/s even without the hold).
            ("controller.no_flow.from_target_below_m", "0"),
            ("sensing.pad_corner_window_px", "5"),
            ("flow.estimator_params.rematch_gap_gray", "inf"),
        ];
        let s = replay("vision_all_tracking", &pairs, Profile::Nominal, 0.0, 592);
        (s.exit, s.impact_speed_m_s.unwrap_or(f64::NAN))
    };
    let (exit, off) = impact("0");
    assert!(
        exit != ExitStatus::Landed && off > 0.5,
        "{exit:?} at {off} m/s"
    );
    let (exit, on) = impact("0.5");
    assert!(
        exit == ExitStatus::Landed && on < 0.2,
        "{exit:?} at {on} m/s"
    );
}

/// The class the near-ground hold made (README): the flow lost at 0.3 m, the last one read a
/// climb, the thrust cut by it while the vehicle falls. Run 956 of the all-vision avoidance
/// campaign touched down at 0.91 m/s with the held flow as it was; with its vertical part from
/// the pad height's rate (`ofcore::height_flow`) it lands softly (0.23 m/s measured). Flown
/// without the target flow, as the campaign was (which would fly the held flow's place).
#[test]
fn a_flow_held_near_the_pad_flies_the_height_rate_and_the_touchdown_is_soft() {
    let s = replay(
        "vision_avoidance_collision",
        &[("controller.no_flow.from_target_below_m", "0")],
        Profile::Nominal,
        0.0,
        956,
    );
    let impact = s.impact_speed_m_s.unwrap_or(f64::NAN);
    assert!(
        s.exit == ExitStatus::Landed && impact < 0.3,
        "{:?} at {impact} m/s: {}",
        s.exit,
        s.exit_reason
    );
}

/// The innovation gate against a stale filtered flow: run 23 of the all-vision avoidance
/// campaign loses most estimates in its last second at 0.25 m; the few good ones were refused
/// against a filtered flow a second old while the vehicle drifted sideways, and it touched down
/// at 0.52 m/s. With the gate comparing only with a filtered flow at most
/// `validity.max_gate_reference_age_s` old, the first good estimate restarts the filter and it
/// lands softly (0.07 m/s measured).
#[test]
fn a_stale_filtered_flow_does_not_gate_the_estimates_that_land_the_vehicle() {
    let impact = |age: &str| {
        let pairs = [
            ("controller.validity.max_gate_reference_age_s", age),
            // The campaign was flown without the target flow, with OpenCV's fixed corner
            // window and without the gray levels' re-match: replayed so (with the re-match this
            // run lands at 0.09 m/s even with the gate as it was; with the target flow it
            // crashes at 1.5 m/s, docs/vision-in-the-loop.md).
            ("controller.no_flow.from_target_below_m", "0"),
            ("sensing.pad_corner_window_px", "5"),
            ("flow.estimator_params.rematch_gap_gray", "inf"),
        ];
        let s = replay(
            "vision_avoidance_collision",
            &pairs,
            Profile::Nominal,
            0.0,
            23,
        );
        (s.exit, s.impact_speed_m_s.unwrap_or(f64::NAN))
    };
    let (exit, on) = impact("0.25");
    assert!(
        exit == ExitStatus::Landed && on < 0.2,
        "{exit:?} at {on} m/s"
    );
    // The gate as it was (any age a reference): the hard touchdown.
    let (exit, off) = impact("1000");
    assert!(
        exit != ExitStatus::Landed && off > 0.5,
        "{exit:?} at {off} m/s"
    );
}

/// The obstacle from the frames: the sphere found as the region whose flow departs from the
/// ground's, its bearing and flow through eq (28). With the repulsion the vehicle lands clear
/// of it; without, on the same start, it flies into it.
#[test]
fn with_the_obstacle_from_the_frames_the_repulsion_prevents_the_collision() {
    let sc = load("vision_avoidance_collision", &[]);
    let (s, _) = ofloop::fly(&sc, None, None, None).unwrap();
    assert_eq!(s.exit, ExitStatus::Landed, "{}", s.exit_reason);
    assert!(s.impact_speed_m_s.unwrap() < 0.5);
    let clearance = s.min_obstacle_clearance_m.unwrap();
    assert!(clearance > 1.0, "clearance {clearance} m");
    let v = s.vision.unwrap();
    assert!(v.obstacle_detections > 0, "the obstacle was never seen");
    // Seen before the vehicle is inside its sphere of influence (10 m).
    let first = v.first_obstacle_detection_m.unwrap();
    assert!(first > 10.0, "first seen at {first} m");
    let off = load(
        "vision_avoidance_collision",
        &[("controller.mode", "tracking")],
    );
    let (w, _) = ofloop::fly(&off, None, None, None).unwrap();
    assert_eq!(w.exit, ExitStatus::Collision, "{}", w.exit_reason);
}

/// The class the target flow mends (README): over the pad the section sees a few of its
/// markers' large cells from 3 m down, the ground flow is refused in most frames (and some
/// wrong ones pass), the no-flow fallback climbs and then coasts, and the vehicle drifts off the
/// pad until the target leaves the view. Run 197 of the 1000-run campaign at any heading
/// (`--profiles heading`, yaw 1.67 rad) is one: it loses the target at 11 s. With the flow from
/// the target's bearing and the pad height's rate below `no_flow.from_target_below_m`
/// (`ofcore::target_flow`) it lands (0.072 m/s, 0.10 m from the target, measured).
#[test]
fn over_the_pad_a_refused_ground_flow_is_flown_from_the_target_and_it_lands() {
    let fly = |below_m: &str| {
        let pairs = [("controller.no_flow.from_target_below_m", below_m)];
        replay(
            "vision_all_tracking",
            &pairs,
            Profile::Heading,
            std::f64::consts::PI,
            197,
        )
    };
    let off = fly("0");
    assert_eq!(off.exit, ExitStatus::TargetLeftView, "{}", off.exit_reason);
    let on = fly("5");
    let impact = on.impact_speed_m_s.unwrap_or(f64::NAN);
    let error = on.landing_error_m.unwrap_or(f64::NAN);
    assert!(
        on.exit == ExitStatus::Landed && impact < 0.2 && error < 0.3,
        "{:?} at {impact} m/s, {error} m: {}",
        on.exit,
        on.exit_reason
    );
}
