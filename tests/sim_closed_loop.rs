//! The paper's scenarios flown on the rigid-body simulator end as the paper says; the dynamics
//! agree with the point-mass closed loop when the attitude lag is off; runs are bit-for-bit
//! reproducible; broken assumptions are refused.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use ofcore::controller::Mode;
use ofsim::scenario::{overrides, Scenario};
use ofsim::sim::{run, ExitStatus, LogRow, Summary};
use ofsim::sweep::{merge, run_sweep, write_rows, Shard, SweepError};
use ofsim::vehicle::VehicleModel;
use std::path::PathBuf;

fn scenario(name: &str, pairs: &[(&str, &str)]) -> Scenario {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("data/scenarios/{name}.toml"));
    Scenario::load(&path, &overrides(pairs)).unwrap()
}

fn fly(sc: &Scenario) -> (Summary, Vec<LogRow>) {
    let mut rows = Vec::new();
    let s = run(sc, Some(&mut rows));
    (s, rows)
}

fn assert_landed(s: &Summary) {
    assert_eq!(s.exit, ExitStatus::Landed, "{}", s.exit_reason);
    let v = s.impact_speed_m_s.unwrap();
    assert!(v < 0.5, "impact {v} m/s");
}

#[test]
fn tracking_lands_at_the_target_under_half_a_metre_per_second() {
    let (s, _) = fly(&scenario("tracking", &[]));
    assert_landed(&s);
    // The approach line from [20; 20; -20] has slope 1: touchdown at 0.2 m height is 0.28 m off.
    assert!(s.landing_error_m.unwrap() < 0.35, "{:?}", s.landing_error_m);
}

#[test]
fn avoidance_enters_once_leaves_never_collides_and_lands() {
    for name in ["avoidance", "avoidance_on_path"] {
        let sc = scenario(name, &[]);
        let (s, _) = fly(&sc);
        assert_landed(&s);
        assert!(
            s.influence_entries <= 1,
            "{name}: entered {} times",
            s.influence_entries
        );
        assert_eq!(
            s.influence_exits, s.influence_entries,
            "{name}: did not leave B_o"
        );
        assert!(
            s.min_obstacle_clearance_m.unwrap() > 0.0,
            "{name}: collided"
        );
        // The repulsion acted: same start without it passes closer and stays longer.
        let mut off = sc.clone();
        off.controller.mode = Mode::Tracking;
        let (w, _) = fly(&off);
        assert_eq!(
            w.influence_entries, 1,
            "{name}: the unperturbed path must cross B_o"
        );
        assert!(
            s.min_obstacle_distance_m > w.min_obstacle_distance_m,
            "{name}: no more clearance"
        );
        assert!(
            s.time_inside_influence_s < w.time_inside_influence_s,
            "{name}: not pushed out sooner"
        );
        if name == "avoidance_on_path" {
            let gain = s.min_obstacle_distance_m.unwrap() - w.min_obstacle_distance_m.unwrap();
            assert!(
                gain > 0.02,
                "on the flown path the repulsion must move the vehicle: {gain} m"
            );
        }
    }
}

/// The collision scenarios: without the repulsion the tracking law flies into the obstacle; with
/// it the vehicle lands, over several seeds (the start jittered as campaigns jitter it).
#[test]
fn the_repulsion_turns_a_collision_into_a_landing() {
    for name in ["avoidance_collision", "avoidance_two_obstacles"] {
        for seed in 1..=4u64 {
            let mut sc = scenario(name, &[]);
            sc.seed = seed;
            let (s, _) = fly(&sc);
            assert_landed(&s);
            assert!(
                s.min_obstacle_clearance_m.unwrap() > 0.5,
                "{name} seed {seed}: clearance {:?}",
                s.min_obstacle_clearance_m
            );
            let mut off = sc.clone();
            off.controller.mode = Mode::Tracking;
            let (w, _) = fly(&off);
            assert_eq!(
                w.exit,
                ExitStatus::Collision,
                "{name} seed {seed}: without the repulsion: {}",
                w.exit_reason
            );
        }
    }
}

#[test]
fn noisy_flow_lands_over_several_seeds() {
    for seed in 1..=8 {
        let sc = scenario("noisy_tracking", &[("seed", &seed.to_string())]);
        let (s, _) = fly(&sc);
        assert_landed(&s);
    }
}

#[test]
fn constant_flow_holds_its_reference_and_the_speed_becomes_constant() {
    let sc = scenario("constant_flow", &[]);
    let (s, rows) = fly(&sc);
    assert_eq!(s.exit, ExitStatus::Timeout, "{}", s.exit_reason);
    let tail: Vec<&LogRow> = rows
        .iter()
        .filter(|r| r.t_s > sc.sim.t_max_s - 20.0)
        .collect();
    assert!(tail.len() > 100);
    for r in &tail {
        // w_x settles at -alpha = -0.15 1/s within 0.005 1/s ...
        assert!(
            (r.w_used_ned_1_s.x + 0.15).abs() < 0.005,
            "w_x {}",
            r.w_used_ned_1_s.x
        );
        // ... which at 20 m is v_x = 3 m/s, held constant within 0.05 m/s, at the held height
        assert!(
            (r.vel_ned_m_s.x - 3.0).abs() < 0.05,
            "v_x {}",
            r.vel_ned_m_s.x
        );
        assert!((r.pos_ned_m.z + 20.0).abs() < 0.2, "z {}", r.pos_ned_m.z);
        assert!(r.pos_ned_m.y.abs() < 0.1);
    }
}

#[test]
fn field_of_view_domain_is_bounded_and_shards_merge_to_the_whole() {
    let mut sc = scenario("fov_domain", &[]);
    let mut spec = sc.sweep.unwrap();
    spec.x_m.count = 9;
    spec.y_m.count = 9;
    sc.sweep = Some(spec);
    let all = run_sweep(&sc, &spec, Shard::ALL, &|| ());
    let inside: Vec<_> = all.iter().filter(|r| r.in_domain()).collect();
    assert!(!inside.is_empty(), "the domain is empty");
    assert!(
        all.iter()
            .any(|r| r.x0_ned_m == 0.0 && r.y0_ned_m == 0.0 && r.in_domain()),
        "overhead start not in"
    );
    for r in &all {
        // 40 m off at 20 m up is 63-70 deg off the vertical: beyond the 56-65 deg field of view
        if r.x0_ned_m.abs() >= 40.0 || r.y0_ned_m.abs() >= 40.0 {
            assert!(
                !r.in_domain(),
                "far start {:?} kept the target",
                (r.x0_ned_m, r.y0_ned_m)
            );
            assert_eq!(r.exit, ExitStatus::TargetLeftView);
        }
    }
    // Two shards, written and merged, are the whole sweep.
    let dir = std::env::temp_dir().join(format!("ofuav-sweep-{}", std::process::id()));
    let parts: Vec<PathBuf> = (0..2)
        .map(|k| {
            let p = dir.join(format!("part{k}.csv"));
            write_rows(&p, &run_sweep(&sc, &spec, Shard { k, n: 2 }, &|| ())).unwrap();
            p
        })
        .collect();
    let refs: Vec<&std::path::Path> = parts.iter().map(PathBuf::as_path).collect();
    let merged = merge(&refs, Some(spec.len())).unwrap();
    assert_eq!(merged, all);
    assert!(matches!(
        merge(&refs[..1], Some(spec.len())),
        Err(SweepError::Missing { .. })
    ));
    assert!(matches!(
        merge(&[refs[0], refs[0]], None),
        Err(SweepError::Duplicate { .. })
    ));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn same_seed_gives_a_bit_identical_log() {
    let overrides = [
        ("imu.attitude_noise_rad", "0.002"),
        ("imu.gyro_noise_rad_s", "0.01"),
        ("imu.gyro_bias_sigma_rad_s", "0.005"),
        ("wind.gust_sigma_m_s", "1.0"),
        ("wind.gust_time_constant_s", "2.0"),
        ("vehicle.drag_n_per_m2_s2", "0.37"),
    ];
    let sc = scenario("noisy_tracking", &overrides);
    let a = ofsim::log::log_csv(&fly(&sc).1).unwrap();
    let b = ofsim::log::log_csv(&fly(&sc).1).unwrap();
    assert!(a.len() > 10_000);
    assert!(a == b, "same seed, different logs");
    let mut other = sc.clone();
    other.seed += 1;
    let c = ofsim::log::log_csv(&fly(&other).1).unwrap();
    assert!(a != c, "a different seed must change the noise");
}

#[test]
fn broken_assumptions_are_refused_with_a_clear_error() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/avoidance.toml");
    // Assumption 2: the start inside B_o
    let e = Scenario::load(
        &path,
        &overrides(&[("initial.position_ned_m", "[3.2, 3.0, -2.5]")]),
    )
    .unwrap_err();
    // The file alone is sound: the override that moved the start is to blame.
    assert_eq!(
        e.origin,
        ofsim::scenario::Origin::Override("initial.position_ned_m=[3.2, 3.0, -2.5]".into())
    );
    assert!(e.to_string().contains("Assumption 2"), "{e}");
    // Assumptions 2/4: the target inside B_o
    let o = "[{position_ned_m = [0.1, 0.0, -0.3]}]";
    let e = Scenario::load(&path, &overrides(&[("obstacles", o)])).unwrap_err();
    assert!(e.to_string().contains("target lies inside"), "{e}");
    // Assumption 4: intersecting spheres, unless a merge is asked for
    let o = "[{position_ned_m = [3.0, 3.0, -2.5]}, {position_ned_m = [3.6, 3.0, -2.5]}]";
    let e = Scenario::load(&path, &overrides(&[("obstacles", o)])).unwrap_err();
    assert!(e.to_string().contains("Assumption 4"), "{e}");
    let merged = Scenario::load(
        &path,
        &overrides(&[("obstacles", o), ("merge_obstacles", "true")]),
    )
    .unwrap();
    assert_eq!(merged.influence_spheres().unwrap().len(), 1);
}

/// A scenario built or changed in code skips `Scenario::load`'s checks; flying it checks them
/// again and refuses it with the key: a `sim.dt_s` of 0 looped for ever, a NaN start flew to
/// "target left the view", a camera at 0 Hz to a timeout.
#[test]
fn a_scenario_changed_in_code_is_checked_when_flown() {
    let base = scenario("tracking", &[]);
    let mut cases: Vec<(Scenario, &str)> = Vec::new();
    let mut sc = base.clone();
    sc.sim.dt_s = 0.0;
    cases.push((sc, "sim.dt_s"));
    let mut sc = base.clone();
    sc.initial.position_ned_m[0] = f64::NAN;
    cases.push((sc, "initial.position_ned_m"));
    let mut sc = base.clone();
    sc.camera.rate_hz = 0.0;
    cases.push((sc, "camera.rate_hz"));
    for (sc, key) in cases {
        let (s, log) = fly(&sc);
        assert!(log.is_empty(), "{key}: flown");
        assert!(
            s.exit_reason
                .starts_with(&format!("refused: invalid scenario: `{key}`")),
            "{key}: {}",
            s.exit_reason
        );
    }
    assert_landed(&fly(&base).0);
}

#[test]
fn without_attitude_lag_the_translational_path_is_the_point_mass_closed_loop() {
    // GIVEN the sim with the attitude following its setpoint at once, controller and camera
    // every 2 ms step, and the point mass of the ofcore tests with the same step
    let sc = scenario(
        "tracking",
        &[
            ("vehicle_model", "\"ideal_attitude\""),
            ("sim.dt_s", "0.002"),
            ("controller.rate_hz", "500"),
            ("camera.rate_hz", "500"),
            ("vehicle.thrust_time_constant_s", "0"),
            ("vehicle.torque_time_constant_s", "0"),
            ("sim.log_every_s", "0.002"),
        ],
    );
    assert_eq!(sc.vehicle_model, VehicleModel::IdealAttitude);
    let (s, rows) = fly(&sc);
    let params = sc.controller_params().unwrap();
    let mut ctrl = ofcore::controller::Controller::new(params).unwrap();
    let none = [None; ofsim::scenario::CAPACITY];
    let flight =
        ofuav::point_mass::PointMassFlight::paper(&none, ofcore::controller::Mode::Tracking);
    let mut pm = Vec::new();
    let outcome = ofuav::point_mass::fly(&mut ctrl, &flight, |x| pm.push(x.xi_ned_m));
    let ofuav::point_mass::Outcome::Landed {
        impact_speed_m_s,
        t_s,
        ..
    } = outcome
    else {
        panic!("point mass did not land")
    };
    // THEN the same landing and the same path, within f32 rounding of the point mass
    assert!(
        (s.flight_time_s - f64::from(t_s)).abs() < 0.01,
        "{} vs {t_s}",
        s.flight_time_s
    );
    assert!((s.impact_speed_m_s.unwrap() - f64::from(impact_speed_m_s)).abs() < 1e-3);
    let mut worst = 0.0f64;
    for (r, p) in rows.iter().zip(pm.iter()) {
        let d = (r.pos_ned_m
            - nalgebra::Vector3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z)))
        .norm();
        worst = worst.max(d);
    }
    assert!(rows.len() > 5000);
    assert!(worst < 0.01, "paths differ by {worst} m");
}

/// A target lost near the ground off to the side (2.9 m off at 1.3 m, 66 deg off the axis, the
/// camera sees 56 deg): the vehicle climbs at a constant flow until it is in view again, then
/// lands on it; with the search disabled it hovers where it lost it until the time limit.
#[test]
fn a_target_lost_near_the_ground_is_found_again_by_climbing() {
    let set = [
        ("initial.position_ned_m", "[2.4, -1.75, -1.3]"),
        ("sim.stop_when_target_leaves_view", "false"),
        ("sim.t_max_s", "60"),
    ];
    let (s, rows) = fly(&scenario("tracking", &set));
    assert_landed(&s);
    assert!(s.landing_error_m.unwrap() < 0.5, "{}", s.exit_reason);
    let top = rows.iter().map(|r| -r.pos_ned_m.z).fold(0.0, f64::max);
    // In view again at 1.67 m: 2.4 m along x is 431 px from the centre of the 900 px image.
    assert!((1.5..4.0).contains(&top), "climbed to {top} m");
    let mut off = set.to_vec();
    off.extend([
        ("controller.target_search.climb_flow_1_s", "0"),
        ("controller.target_search.climb_s", "0"),
    ]);
    let (s, _) = fly(&scenario("tracking", &off));
    assert_eq!(s.exit, ExitStatus::Timeout, "{}", s.exit_reason);
}

/// The worst distance between two flights' positions, row by row, m.
fn departure(a: &[LogRow], b: &[LogRow]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(a, b)| (a.pos_ned_m - b.pos_ned_m).norm())
        .fold(0.0, f64::max)
}

/// The law is written in NED and the heading is the yaw loop's alone: the paper's tracking
/// flown at another heading (the start's yaw and the setpoint turned alike) flies the same
/// path. With the attitude following its setpoint (eq (2)) only rounding differs (under 1e-6 m
/// here); on the rigid body the attitude loop's axes differ too (the RMAX's roll and pitch
/// inertias differ by six times, each axis with its own gains of eq (23) but one torque limit
/// and the gyroscopic coupling; 2.5 cm here). The start is 35 deg off the vertical, inside the
/// camera's field of view at every heading (the paper's, 55 deg off, is inside its diagonal
/// only: at most headings it starts outside the view).
#[test]
fn the_tracking_flies_the_same_path_at_any_heading() {
    let start = ("initial.position_ned_m", "[10.0, 10.0, -20.0]");
    for (name, tol_m) in [("ideal_attitude", 1e-5), ("rigid_body", 0.05)] {
        let model = ("vehicle_model", &*format!("\"{name}\""));
        let (s0, rows0) = fly(&scenario("tracking", &[start, model]));
        assert_landed(&s0);
        for yaw in ["0.8", "-2.4", "3.1"] {
            let rpy = format!("[0.0, 0.0, {yaw}]");
            let turned = [
                start,
                model,
                ("initial.attitude_rpy_rad", &rpy),
                ("controller.yaw_sp_rad", yaw),
            ];
            let (s, rows) = fly(&scenario("tracking", &turned));
            assert_landed(&s);
            let worst = departure(&rows, &rows0);
            println!("{name} yaw {yaw}: {} rows, worst {worst:.2e} m", rows.len());
            assert!(
                worst < tol_m,
                "{name} yaw {yaw}: the path departs by {worst} m"
            );
            let dt = (s.flight_time_s - s0.flight_time_s).abs();
            assert!(dt < 0.05, "{name} yaw {yaw}: flight time differs by {dt} s");
        }
    }
}
