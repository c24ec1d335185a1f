//! The runtime and the simulated autopilot in lockstep: ofrt on a manual clock
//! (`ofsitl::companion::Ofrt`, over `Runtime::scripted`) is handed the autopilot's messages
//! and frames at each controller step (`ofsitl::run_lockstep`), so the whole MAVLink landing (vision, controller, safety,
//! setpoints, the autopilot's Offboard) flies without the network or the wall clock: the same
//! flight bit for bit on any machine however loaded, and the watchdogs' timing exact. The real
//! time tests (`mavlink_landing.rs`) fly the same over UDP and TCP.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ofrt::log::Log;
use ofrt::{RunReport, RuntimeConfig};
use ofsim::metrics::Summary;
use ofsitl::companion::Ofrt;
use ofsitl::{SitlOptions, SitlReport};

mod common;
use common::{assert_landed, first_mode_s, in_process_touchdown_apart_m, root};

/// `data/scenarios/{scenario}` to `t_max_s` flown by ofrt configured by `data/runtime/sitl.toml`,
/// in lockstep, started in Offboard.
fn fly(scenario: &str, opts: SitlOptions, t_max_s: f64) -> (Summary, SitlReport, RunReport) {
    fly_with(scenario, "sitl.toml", opts, t_max_s)
}

/// As [`fly`], ofrt configured by `data/runtime/{config}`.
fn fly_with(
    scenario: &str,
    config: &str,
    opts: SitlOptions,
    t_max_s: f64,
) -> (Summary, SitlReport, RunReport) {
    let mut sc =
        ofsim::scenario::Scenario::load(&root().join("data/scenarios").join(scenario), &[])
            .unwrap();
    sc.sim.t_max_s = t_max_s;
    let text = std::fs::read_to_string(root().join("data/runtime").join(config)).unwrap();
    let cfg = RuntimeConfig::from_toml(&text, config).unwrap();
    let mut companion = Ofrt::new(cfg, Log::none()).unwrap();
    let opts = SitlOptions {
        start_offboard: true,
        ..opts
    };
    let (summary, report) = ofsitl::run_lockstep(&sc, &opts, &mut companion).unwrap();
    (summary, report, companion.finish())
}

#[test]
fn in_lockstep_the_runtime_lands_the_vehicle_the_same_flight_twice() {
    let (s, sitl, rt) = fly("sitl_tracking.toml", SitlOptions::default(), 40.0);
    eprintln!("{}\nSITL: {sitl:?}\n{}", rt.summary(), s.exit_reason);
    assert_landed(&s);
    assert_eq!(sitl.setpoints_outside_offboard, 0, "{sitl:?}");
    assert_eq!(rt.non_finite, 0);
    // Every frame handed over was measured, each but the first with its IMU.
    assert_eq!(rt.frames, sitl.frames_sent, "{}", rt.summary());
    assert_eq!(rt.frames_without_imu, 1, "{}", rt.summary());
    assert_eq!(sitl.frames_dropped, 0);
    // The touchdown where the same scenario flown in process (the same estimator and
    // controller, no runtime, no MAVLink) touches down.
    let (inproc, apart) = in_process_touchdown_apart_m(sitl.last_position_ned_m);
    assert!(inproc.landed_safely() && apart < 0.1, "{apart} m apart");
    // Bit for bit again: nothing in the loop reads the wall clock.
    let (again, sitl_again, rt_again) = fly("sitl_tracking.toml", SitlOptions::default(), 40.0);
    assert_eq!(
        again.impact_speed_m_s.map(f64::to_bits),
        s.impact_speed_m_s.map(f64::to_bits)
    );
    assert_eq!(again.exit_reason, s.exit_reason);
    assert_eq!(sitl_again.last_position_ned_m, sitl.last_position_ned_m);
    assert_eq!(
        (rt_again.steps, rt_again.setpoints, rt_again.transitions),
        (rt.steps, rt.setpoints, rt.transitions)
    );
}

/// Over the pad the section sees only the markers' cells and the ground flow fails frame
/// after frame, which ofcore flies through on the target's flow (`no_flow.from_target_below_m`).
/// The runtime's watchdog counted those failures as flown blind: in `sitl_avoidance` it fired
/// after 100 of them at 1.5 m, hovered, and handed the vehicle to the autopilot's own landing,
/// which touched down at 0.499 m/s 0.91 m off the pad (measured before the count left them out).
#[test]
fn in_lockstep_the_runtime_flies_the_target_flow_over_the_pad_without_hovering() {
    let (s, sitl, rt) = fly_with(
        "sitl_avoidance.toml",
        "sitl_avoidance.toml",
        SitlOptions::default(),
        40.0,
    );
    eprintln!("{}\nSITL: {sitl:?}\n{}", rt.summary(), s.exit_reason);
    assert_landed(&s);
    assert!(s.min_obstacle_clearance_m.unwrap() > 0.0, "{s:?}");
    assert!(
        rt.transitions.iter().all(|(_, state)| state == "active"),
        "{:?}",
        rt.transitions
    );
    assert_eq!(rt.land_requests, 0);
}

#[test]
fn in_lockstep_each_watchdog_fires_on_its_time() {
    let at = 4.0;
    // The first transition to `name` at or after the fault, s after it.
    let after = |rt: &RunReport, name: &str| -> f64 {
        rt.transitions
            .iter()
            .find(|(t, s)| *t >= at && s.starts_with(name))
            .map(|(t, _)| *t - at)
            .unwrap_or_else(|| panic!("no {name}: {:?}", rt.transitions))
    };
    // The frames stop at 4 s (the last at 3.96 s): hover at the first 10 ms step past 0.25 s.
    let opts = SitlOptions {
        frames_stop_at_s: Some(at),
        ..SitlOptions::default()
    };
    let (_, _, rt) = fly("sitl_tracking.toml", opts, 5.0);
    let dt = after(&rt, "hover (no frames)");
    assert!(
        dt > 0.21 - 1e-9 && dt <= 0.23 + 1e-9,
        "{dt}: {:?}",
        rt.transitions
    );
    // The IMU stops (its last sample at 3.99 s): hover past `imu_timeout_s`, 0.3 s.
    let opts = SitlOptions {
        imu_stop_at_s: Some(at),
        ..SitlOptions::default()
    };
    let (_, _, rt) = fly("sitl_tracking.toml", opts, 5.0);
    let dt = after(&rt, "hover (no IMU)");
    assert!(
        dt > 0.29 - 1e-9 && dt <= 0.32 + 1e-9,
        "{dt}: {:?}",
        rt.transitions
    );
    // The link drops at 4 s, before that second's heartbeat: hover for the IMU, then standby
    // past `link_timeout_s`, 1.5 s after the last heartbeat (3 s); the autopilot holds on its
    // own offboard timeout (0.5 s without setpoints).
    let opts = SitlOptions {
        link_drop_at_s: Some(at),
        ..SitlOptions::default()
    };
    let (_, sitl, rt) = fly("sitl_tracking.toml", opts, 7.0);
    assert!(after(&rt, "hover (no IMU)") < after(&rt, "standby"));
    let standby = after(&rt, "standby") + at - 3.0;
    assert!(
        standby > 1.5 && standby <= 1.51 + 1e-9,
        "{standby}: {:?}",
        rt.transitions
    );
    let hold = first_mode_s(&sitl, "Hold");
    assert!(
        hold.is_some_and(|h| h > at + 0.49 && h <= at + 0.52),
        "{:?}",
        sitl.modes
    );
    // Switched to Hold: standby at the next heartbeat, not one setpoint more past the handover.
    let opts = SitlOptions {
        hold_at_s: Some(at),
        ..SitlOptions::default()
    };
    let (_, sitl, rt) = fly("sitl_tracking.toml", opts, 5.0);
    let dt = after(&rt, "standby");
    assert!(dt <= 0.03, "{dt}: {:?}", rt.transitions);
    assert_eq!(sitl.setpoints_outside_offboard, 0, "{sitl:?}");
}
