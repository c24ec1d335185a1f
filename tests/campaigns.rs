//! Reduced Monte Carlo campaigns, one per fault profile (seconds): each at a level it is known
//! to fly, asserting the stated success rate and zero collisions and divergences. The
//! 10 000-run figures and the limits are in the closing notes (`ofsim campaign ... --runs 10000`).
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use ofsim::campaign::{campaign_tally, merge_parts, Plan, Profile, ProfileSummary, ShardPart};
use ofsim::scenario::Scenario;
use ofsim::sweep::Shard;
use std::path::PathBuf;

fn scenario(name: &str) -> Scenario {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("data/scenarios/{name}.toml"));
    Scenario::load(&p, &[]).unwrap()
}

/// `runs` runs of profile `p` at `level`, flown by ofsim.
fn campaign(sc: &Scenario, p: Profile, level: f64, runs: u64) -> ProfileSummary {
    let plan = Plan {
        base: sc,
        replay_prefix: "ofsim campaign test".into(),
        runs,
        shard: Shard::ALL,
    };
    ofsim::campaign::campaign(&plan, p, level, &|s| ofsim::sim::run(s, None), &|| ()).unwrap()
}

/// (profile, level, scenario, least successes of 24): the level and rate measured over 1000 or
/// 10 000 runs (`ofsim campaign --runs 1000 --levels ...`; the closing notes), with a binomial
/// margin for 24 runs.
const CASES: &[(Profile, f64, &str, u64)] = &[
    (Profile::Nominal, 0.0, "noisy_tracking", 24), // 100 % of 10 000
    (Profile::FrameDrop, 0.3, "noisy_tracking", 22), // 97.4 % of 10 000
    (Profile::Latency, 0.03, "noisy_tracking", 23), // 99.9 % of 1000
    (Profile::GyroBias, 0.01, "noisy_tracking", 24), // 100 % of 1000
    (Profile::FlowOutliers, 0.05, "noisy_tracking", 23), // 99.7 % of 10 000
    (Profile::TargetDropout, 0.5, "noisy_tracking", 24), // 100 % of 10 000
    (Profile::Wind, 1.5, "noisy_tracking", 24),    // 99.97 % of 10 000
    (Profile::ThrustSaturation, 1.15, "noisy_tracking", 24), // 100 % of 10 000
    (Profile::LateObstacle, 1.0, "avoidance_on_path", 24), // 100 % of 10 000
    (Profile::LatencyJitter, 0.1, "noisy_tracking", 24), // 100 % of 10 000
    (Profile::Heading, std::f64::consts::PI, "noisy_tracking", 24), // 100 % of 10 000
    // 86.8 % of 1000: the rest lose the target from the view in the last decimetres (99.8 %
    // land with `sim.stop_when_target_leaves_view = false`; README, the campaigns).
    (Profile::HighDescent, 4.0, "noisy_tracking", 18),
];

#[test]
fn every_fault_profile_flies_at_its_stated_rate_without_collision() {
    for (name, level, sc_name, least) in CASES {
        let sc = scenario(sc_name);
        let s = campaign(&sc, *name, *level, 24);
        println!(
            "{name} at {level}: {}/24 (worst impact {:?})",
            s.succeeded, s.worst_impact_m_s
        );
        assert!(
            s.succeeded >= *least,
            "{name} at {level}: {} of 24 succeeded, stated {least}: {:?}",
            s.succeeded,
            s.failures.first()
        );
        assert_eq!(s.collisions, 0, "{name}: collisions");
        assert_eq!(s.diverged, 0, "{name}: diverged");
    }
}

#[test]
fn a_stuck_flow_sensor_is_detected_and_the_vehicle_climbs_to_hover() {
    // The stuck sensor repeats its last sample: ofcore refuses it as stuck, climbs, then holds
    // hover thrust, so the vehicle neither lands on stale flow nor diverges. (A sensor that sticks
    // in the last metre can still end in a hard touchdown: detection, hold and climb need about
    // a metre; the 10 000-run campaign in the notes counts them.)
    let sc = scenario("noisy_tracking");
    let s = campaign(&sc, Profile::StuckFlow, 10.0, 12);
    assert_eq!(s.collisions + s.diverged, 0);
    assert!(
        s.timeouts >= 8,
        "only {} of 12 climbed to hover: {:?}",
        s.timeouts,
        s.failures.first()
    );
}

#[test]
fn a_level_the_scenario_refuses_is_an_error_before_any_run() {
    let sc = scenario("noisy_tracking");
    let plan = Plan {
        base: &sc,
        replay_prefix: String::new(),
        runs: 10,
        shard: Shard::ALL,
    };
    let fly = |s: &Scenario| ofsim::sim::run(s, None);
    for (p, level) in [
        (Profile::FrameDrop, 1.0),
        (Profile::FrameDrop, f64::NAN),
        (Profile::Latency, -0.1),
        (Profile::ThrustSaturation, f64::INFINITY),
    ] {
        let e = ofsim::campaign::campaign(&plan, p, level, &fly, &|| ()).unwrap_err();
        let named = match &e {
            ofsim::campaign::CampaignError::Scenario(s) => s.key.is_some(),
            ofsim::campaign::CampaignError::Level(_) => true,
            _ => false,
        };
        assert!(named, "{p} at {level}: {e}");
    }
    for runs in [0, u64::MAX] {
        let plan = Plan {
            runs,
            ..plan.clone()
        };
        let e = ofsim::campaign::campaign(&plan, Profile::Nominal, 0.0, &fly, &|| ()).unwrap_err();
        assert_eq!(e, ofsim::campaign::CampaignError::Runs(runs));
    }
}

/// A campaign split into shards and merged gives the unsharded summaries, bit for bit (the
/// failures listed, the extremes, every count), whatever the order of the parts.
#[test]
fn shards_merge_to_the_unsharded_campaign() {
    let sc = scenario("noisy_tracking");
    let fly = |s: &Scenario| ofsim::sim::run(s, None);
    let whole_plan = Plan {
        base: &sc,
        replay_prefix: "ofsim campaign x".into(),
        runs: 40,
        shard: Shard::ALL,
    };
    let cases = [(Profile::FrameDrop, 0.5), (Profile::Latency, 0.08)];
    let whole: Vec<ProfileSummary> = cases
        .iter()
        .map(|(p, l)| ofsim::campaign::campaign(&whole_plan, *p, *l, &fly, &|| ()).unwrap())
        .collect();
    assert!(
        whole.iter().any(|r| !r.failures.is_empty()),
        "no failure to merge"
    );
    let mut parts: Vec<ShardPart> = (0..3)
        .map(|k| {
            let plan = Plan {
                shard: Shard { k, n: 3 },
                ..whole_plan.clone()
            };
            ShardPart {
                replay_prefix: plan.replay_prefix.clone(),
                seed: sc.seed,
                runs: plan.runs,
                shard: (k, 3),
                tallies: cases
                    .iter()
                    .map(|(p, l)| (*p, *l, campaign_tally(&plan, *p, *l, &fly, &|| ()).unwrap()))
                    .collect(),
                provenance: Some(ofsim::provenance::Provenance::of(&sc)),
            }
        })
        .collect();
    parts.reverse();
    let merged = merge_parts(&parts).unwrap();
    assert_eq!(
        serde_json::to_vec(&merged).unwrap(),
        serde_json::to_vec(&whole).unwrap()
    );
    // A shard missing, or twice, is refused.
    assert!(merge_parts(&parts[..2]).is_err());
    let twice = vec![parts[0].clone(), parts[0].clone(), parts[1].clone()];
    assert!(merge_parts(&twice).is_err());
    // A part made from another scenario (another --set) is of another campaign.
    let mut other = parts.clone();
    let mut changed = sc.clone();
    changed.controller.params.k_p_m_s += 0.1;
    other[0].provenance = Some(ofsim::provenance::Provenance::of(&changed));
    assert!(merge_parts(&other).is_err());
}

#[test]
fn a_failing_run_replays_bit_for_bit() {
    let sc = scenario("noisy_tracking");
    let p = Profile::FrameDrop;
    let run = || ofsim::campaign::run_scenario(&sc, p, 0.5, 7).unwrap();
    let a = ofsim::sim::run(&run(), None);
    let b = ofsim::sim::run(&run(), None);
    assert_eq!(a, b);
}

/// Nominal run 63 starts 33 deg off the vertical; Table I's EVA bias on `b_y` (0.02 1/s of
/// flow) turns its line of sight until the target leaves the field of view near touchdown. The
/// flow-bias observer lands it.
#[test]
fn the_flow_bias_observer_keeps_a_biased_descent_on_target() {
    let sc = scenario("noisy_tracking");
    let mut run = ofsim::campaign::run_scenario(&sc, Profile::Nominal, 0.0, 63).unwrap();
    let with = ofsim::sim::run(&run, None);
    assert!(with.landed_safely(), "{}", with.exit_reason);
    run.controller.params.flow_bias.omega_rad_s = 0.0;
    let without = ofsim::sim::run(&run, None);
    assert_eq!(
        without.exit,
        ofsim::sim::ExitStatus::TargetLeftView,
        "{}",
        without.exit_reason
    );
}

/// A flow sample 50 ms late, without the delay compensation: derotated with the IMU of its own
/// frames (ofcore's `FrameImu`, the simulator's default) the campaign lands 94 % of 1000 runs;
/// derotated with the IMU of the step it arrives at, as the paper reads eq (28), 30 %. (With
/// the compensation: 100 % and 95 %; at 0.1 s 100 % and 58 %.)
#[test]
fn a_late_flow_sample_derotated_with_its_frame_imu_lands() {
    let mut sc = scenario("noisy_tracking");
    sc.controller.params.delay.max_age_s = 0.0;
    let with = campaign(&sc, Profile::Latency, 0.05, 24);
    let mut paper = sc.clone();
    paper.latency.flow_frame_imu = false;
    let without = campaign(&paper, Profile::Latency, 0.05, 24);
    assert!(
        with.succeeded >= 20,
        "{} of 24 with the frame IMU",
        with.succeeded
    );
    assert!(
        without.succeeded <= 14,
        "{} of 24 with this step's IMU",
        without.succeeded
    );
    assert_eq!(with.collisions + with.diverged, 0);
}

/// A camera pipeline's latency (plus 10 ms of jitter): with ofcore's delay compensation every
/// run lands at 0.1 s and 0.15 s (10 000 of 10 000 each, `ofsim campaign
/// data/scenarios/noisy_tracking.toml --profiles latency_jitter --levels 0.1,0.15 --runs
/// 10000`); without it (`controller.delay.max_age_s = 0`) 22 % and 8.6 % of 1000.
#[test]
fn delay_compensation_lands_through_a_camera_pipelines_latency() {
    let sc = scenario("noisy_tracking");
    let mut off = sc.clone();
    off.controller.params.delay.max_age_s = 0.0;
    for level in [0.1, 0.15] {
        let with = campaign(&sc, Profile::LatencyJitter, level, 48);
        let without = campaign(&off, Profile::LatencyJitter, level, 48);
        assert!(
            with.succeeded >= 47,
            "{level} s: {} of 48 with",
            with.succeeded
        );
        assert!(
            without.succeeded <= 24,
            "{level} s: {} of 48 without",
            without.succeeded
        );
        assert_eq!(with.collisions + with.diverged, 0);
    }
}

/// Jittered delays are drawn from the run's seed: a run replays bit for bit; and at zero
/// latency the compensation changes nothing (every sample is taken as of now).
#[test]
fn jittered_runs_replay_and_zero_latency_is_untouched() {
    let sc = scenario("noisy_tracking");
    let run = || ofsim::campaign::run_scenario(&sc, Profile::LatencyJitter, 0.1, 3).unwrap();
    let (mut la, mut lb) = (Vec::new(), Vec::new());
    let a = ofsim::sim::run(&run(), Some(&mut la));
    let b = ofsim::sim::run(&run(), Some(&mut lb));
    assert_eq!((a, la), (b, lb));
    let mut off = sc.clone();
    off.controller.params.delay.max_age_s = 0.0;
    let (mut lon, mut loff) = (Vec::new(), Vec::new());
    let on = ofsim::sim::run(&sc, Some(&mut lon));
    let without = ofsim::sim::run(&off, Some(&mut loff));
    assert_eq!(lon, loff);
    assert_eq!(on.impact_speed_m_s, without.impact_speed_m_s);
}

/// The `heading` profile turns each run's start yaw and yaw setpoint alike, over the whole
/// circle, and leaves the start where the nominal run has it (the draw comes after the
/// start's); another profile's run (latency) keeps the nominal's heading.
#[test]
fn the_heading_profile_turns_the_start_and_the_setpoint_alike() {
    use ofsim::campaign::run_scenario;
    let sc = scenario("noisy_tracking");
    let pi = std::f64::consts::PI;
    let mut yaws = Vec::new();
    for i in 0..64 {
        let nominal = run_scenario(&sc, Profile::Nominal, 0.0, i).unwrap();
        let turned = run_scenario(&sc, Profile::Heading, pi, i).unwrap();
        let yaw = turned.initial.attitude_rpy_rad[2];
        assert_eq!(
            turned.initial.position_ned_m,
            nominal.initial.position_ned_m
        );
        assert!(yaw > -pi && yaw <= pi, "{yaw}");
        assert!((f64::from(turned.controller.params.yaw_sp_rad) - yaw).abs() < 1e-6);
        let lat = run_scenario(&sc, Profile::Latency, 0.05, i).unwrap();
        assert_eq!(
            lat.initial.attitude_rpy_rad,
            nominal.initial.attitude_rpy_rad
        );
        yaws.push(yaw);
    }
    // Uniform over the circle: every quadrant drawn.
    for q in 0..4 {
        let lo = -pi + f64::from(q) * pi / 2.0;
        assert!(
            yaws.iter().any(|y| (lo..lo + pi / 2.0).contains(y)),
            "{yaws:?}"
        );
    }
    // A level of 0 is the nominal run; a small level stays within it.
    let zero = run_scenario(&sc, Profile::Heading, 0.0, 5).unwrap();
    assert_eq!(
        zero.initial.attitude_rpy_rad[2],
        sc.initial.attitude_rpy_rad[2]
    );
    let small = run_scenario(&sc, Profile::Heading, 0.1, 5).unwrap();
    assert!(small.initial.attitude_rpy_rad[2].abs() <= 0.1);
}

/// The `high_descent` profile starts each run 35-50 m up, nearly over the target, descending at
/// up to its level, the starts spread over that whole box; the draw comes after the usual
/// start's, so another profile's run (heading) keeps the nominal's start.
#[test]
fn the_high_descent_profile_starts_high_and_descending_and_moves_no_other_profile() {
    use ofsim::campaign::{run_scenario, HIGH_START_M, HIGH_START_RATIO, HIGH_START_SIDEWAYS_M_S};
    let sc = scenario("noisy_tracking");
    let (mut heights, mut descents) = (Vec::new(), Vec::new());
    for i in 0..64 {
        let high = run_scenario(&sc, Profile::HighDescent, 4.0, i).unwrap();
        let [x, y, z] = high.initial.position_ned_m;
        let [vx, vy, vz] = high.initial.velocity_ned_m_s;
        let t = sc.target.position_ned_m;
        assert!(
            (HIGH_START_M.0..HIGH_START_M.1).contains(&-z),
            "height {}",
            -z
        );
        assert!(
            (x - t[0]).hypot(y - t[1]) <= HIGH_START_RATIO * -z,
            "run {i}"
        );
        assert!((0.0..=4.0).contains(&vz), "descent {vz}");
        assert!(
            vx.abs().max(vy.abs()) <= HIGH_START_SIDEWAYS_M_S,
            "{vx} {vy}"
        );
        let nominal = run_scenario(&sc, Profile::Nominal, 0.0, i).unwrap();
        let turned = run_scenario(&sc, Profile::Heading, 1.0, i).unwrap();
        assert_eq!(
            turned.initial.position_ned_m,
            nominal.initial.position_ned_m
        );
        assert_eq!(nominal.initial.velocity_ned_m_s, [0.0; 3]);
        heights.push(-z);
        descents.push(vz);
    }
    // The whole box drawn: low and high starts, slow and fast descents.
    let spread =
        |v: &[f64], lo: f64, hi: f64| v.iter().any(|&a| a < lo) && v.iter().any(|&a| a > hi);
    assert!(spread(&heights, 38.0, 47.0), "{heights:?}");
    assert!(spread(&descents, 0.5, 3.5), "{descents:?}");
    // With obstacles the scenario's start stays (jittered as every profile's) and the descent
    // is added to its own velocity.
    let ob = scenario("avoidance_collision");
    let high = run_scenario(&ob, Profile::HighDescent, 4.0, 3).unwrap();
    let nominal = run_scenario(&ob, Profile::Nominal, 0.0, 3).unwrap();
    assert_eq!(high.initial.position_ned_m, nominal.initial.position_ned_m);
    let dv: Vec<f64> = (0..3)
        .map(|k| high.initial.velocity_ned_m_s[k] - ob.initial.velocity_ned_m_s[k])
        .collect();
    assert!(
        dv[2] >= 0.0 && dv[2] <= 4.0 && dv[0].abs() <= HIGH_START_SIDEWAYS_M_S,
        "{dv:?}"
    );
}

/// The summary names the run of the worst impact: replayed, it touches down at exactly that
/// speed, and no other run of the campaign touches down harder.
#[test]
fn the_worst_impacts_run_replays_to_it() {
    let sc = scenario("noisy_tracking");
    let s = campaign(&sc, Profile::FrameDrop, 0.3, 24);
    let (worst, i) = (s.worst_impact_m_s.unwrap(), s.worst_impact_run.unwrap());
    let run = |i| {
        let r = ofsim::campaign::run_scenario(&sc, Profile::FrameDrop, 0.3, i).unwrap();
        ofsim::sim::run(&r, None).impact_speed_m_s
    };
    assert_eq!(run(i), Some(worst), "run {i}");
    let others = (0..24).filter_map(run).fold(0.0, f64::max);
    assert_eq!(others, worst);
}
