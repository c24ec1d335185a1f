//! End to end over MAVLink: ofsitl is the autopilot (the simulated RMAX, real time), ofrt the
//! companion computer, a ground station of ours (the mavlink crate) arms nothing (the vehicle
//! is airborne, armed, holding) and switches to OFFBOARD; the runtime lands the vehicle on the
//! target from the frames it is streamed. Then the faults: the frames stop, the IMU stops, the
//! link drops, the mode is switched away mid-flight.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mavlink::dialects::common::{MavCmd, MavMessage, COMMAND_LONG_DATA};
use mavlink::{MavConnection, MavHeader};
use ofrt::log::Log;
use ofrt::{RunReport, Runtime, RuntimeConfig};
use ofsim::metrics::Summary;
use ofsitl::{SitlOptions, SitlReport};
use std::time::{Duration, Instant};

mod common;
use common::{assert_landed, first_mode_s, in_process_touchdown_apart_m, root};

/// Three free local ports (UDP companion, UDP ground station, TCP frames).
fn ports() -> (u16, u16, u16) {
    let udp = || {
        std::net::UdpSocket::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port()
    };
    let tcp = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    (udp(), udp(), tcp)
}

/// Fly the SITL tracking scenario (to `t_max_s`) with the runtime; the ground station switches
/// to OFFBOARD unless the SITL starts in it. The runtime stops when the flight ends.
fn fly(opts: SitlOptions, t_max_s: f64) -> (Summary, SitlReport, RunReport) {
    fly_with("sitl_tracking.toml", "sitl.toml", opts, t_max_s)
}

/// Fly `data/scenarios/{scenario}` with ofrt configured by `data/runtime/{runtime}`.
fn fly_with(
    scenario: &str,
    runtime: &str,
    opts: SitlOptions,
    t_max_s: f64,
) -> (Summary, SitlReport, RunReport) {
    fly_edited(scenario, runtime, |t| t, opts, t_max_s)
}

/// One heavy flight at a time. A real-time flight is two busy threads or more (the simulation
/// drawing 900 x 900 frames at 25 Hz, the runtime's vision) held to the wall clock; two at once
/// on a two-core machine, with an in-process flight beside them, starved each other's threads
/// past the runtime's watchdogs and its wait for the IMU. The in-process flights the tests
/// compare with keep no time but take the cores a real-time flight needs: beside one, a clean
/// clone's CI measured 24 of 456 frames without their IMU (the bound is 1 %), so they fly
/// alone too ([`alone`]).
static REAL_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The lock of [`REAL_TIME`]: a test that failed while flying poisoned it, and the next
/// flight is still one alone.
fn alone() -> std::sync::MutexGuard<'static, ()> {
    REAL_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// [`fly_with`], the runtime's configuration text edited by `edit` first.
fn fly_edited(
    scenario: &str,
    runtime: &str,
    edit: impl Fn(String) -> String,
    mut opts: SitlOptions,
    t_max_s: f64,
) -> (Summary, SitlReport, RunReport) {
    let _alone = alone();
    let (c, g, f) = ports();
    opts.companion_url = format!("udpin:127.0.0.1:{c}");
    opts.gcs_url = format!("udpin:127.0.0.1:{g}");
    opts.frames_addr = format!("127.0.0.1:{f}");
    let mut sc =
        ofsim::scenario::Scenario::load(&root().join("data/scenarios").join(scenario), &[])
            .unwrap();
    sc.sim.t_max_s = t_max_s;
    let engage = !opts.start_offboard;
    let sitl = std::thread::spawn(move || ofsitl::run(&sc, &opts).unwrap());
    let text = std::fs::read_to_string(root().join("data/runtime").join(runtime)).unwrap();
    let text = edit(text)
        .replace("udpout:127.0.0.1:14540", &format!("udpout:127.0.0.1:{c}"))
        .replace("stream:127.0.0.1:5600", &format!("stream:127.0.0.1:{f}"));
    let cfg = RuntimeConfig::from_toml(&text, runtime).unwrap();
    let runtime = Runtime::start(cfg, Log::none()).unwrap();
    let stop = runtime.stopper();
    let rt = std::thread::spawn(move || runtime.run(Some(Duration::from_secs_f64(t_max_s + 5.0))));
    if engage {
        ground_station(g);
    }
    let (summary, report) = sitl.join().unwrap();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    (summary, report, rt.join().unwrap())
}

/// The ground station: wait for the autopilot's heartbeat, then command OFFBOARD, four times
/// half a second apart (as a pilot tries again when PX4 refuses the switch).
fn ground_station(port: u16) {
    let gcs = mavlink::connect::<MavMessage>(&format!("udpout:127.0.0.1:{port}")).unwrap();
    let h = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    let t0 = Instant::now();
    // Our heartbeat first: the autopilot answers whoever wrote last.
    let _ = gcs.send(&h, &ofrt::link::heartbeat());
    while t0.elapsed() < Duration::from_secs(5) {
        match gcs.try_recv() {
            Ok((_, MavMessage::HEARTBEAT(_))) => break,
            Ok(_) => {}
            Err(_) => {
                std::thread::sleep(Duration::from_millis(20));
                let _ = gcs.send(&h, &ofrt::link::heartbeat());
            }
        }
    }
    let cmd = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_SET_MODE,
        param1: 1.0,
        param2: 6.0,
        target_system: 1,
        target_component: 1,
        ..COMMAND_LONG_DATA::DEFAULT
    });
    for _ in 0..4 {
        std::thread::sleep(Duration::from_millis(500));
        let _ = gcs.send(&h, &cmd);
    }
}

#[test]
fn the_runtime_lands_the_simulated_vehicle_over_mavlink() {
    let (s, sitl, rt) = fly(SitlOptions::default(), 40.0);
    assert_landed(&s);
    // Nothing was sent outside OFFBOARD; the first setpoint came after the switch
    assert_eq!(sitl.setpoints_outside_offboard, 0, "{sitl:?}");
    assert!(
        sitl.first_setpoint_s.is_some() && rt.setpoints > 1000,
        "{rt:?}"
    );
    assert_eq!(rt.non_finite, 0);
    // The frames are measured with the IMU of their interval, however fast they come (they
    // outran the IMU messages on a fast machine, every flow then missing). This flight runs in
    // real time beside the other tests on two cores: loaded, it measured 24 of 456 and 26 of
    // 457 frames without their IMU (two clean-clone CI runs, the second on 2026-12-25), so the
    // bound is a tenth, far under the regression's every frame.
    assert!(
        rt.frames > 300 && rt.frames_without_imu <= rt.frames / 10,
        "{}",
        rt.summary()
    );
    // Against the same scenario flown in process (the same estimator, no MAVLink): the
    // touchdown points agree (the MAVLink flight starts ~0.6 s later, at the switch)
    let (inproc, apart) = {
        let _alone = alone();
        in_process_touchdown_apart_m(sitl.last_position_ned_m)
    };
    eprintln!(
        "{}\nSITL: {:?}\nin process: {}; touchdowns {apart:.3} m apart",
        rt.summary(),
        sitl,
        inproc.exit_reason
    );
    assert!(inproc.landed_safely());
    assert!(apart < 0.1, "{apart} m apart");
}

/// PX4's offboard check (the switch to OFFBOARD taken only while setpoints arrive): a runtime
/// that sends nothing outside OFFBOARD is refused; with `safety.prime_offboard` its priming
/// stream gets the switch, and nothing is sent outside OFFBOARD but before it.
#[test]
fn px4s_offboard_check_is_met_by_the_priming_stream_alone() {
    let strict = SitlOptions {
        px4_offboard_check: true,
        ..SitlOptions::default()
    };
    let (_, sitl, rt) = fly_with("sitl_tracking.toml", "sitl.toml", strict.clone(), 4.0);
    assert!(
        !sitl.modes.iter().any(|(_, m)| m == "Offboard"),
        "{:?}",
        sitl.modes
    );
    assert_eq!(
        (rt.setpoints, rt.primes, sitl.setpoints_outside_offboard),
        (0, 0, 0)
    );
    let prime = |t: String| t.replace("[safety]\n", "[safety]\nprime_offboard = true\n");
    let (_, sitl, rt) = fly_edited("sitl_tracking.toml", "sitl.toml", prime, strict, 6.0);
    eprintln!("{}\nSITL: {sitl:?}", rt.summary());
    assert!(
        sitl.modes.iter().any(|(_, m)| m == "Offboard"),
        "{:?}",
        sitl.modes
    );
    assert!(rt.primes > 0 && rt.setpoints > 300, "{rt:?}");
    assert!(sitl.setpoints_before_offboard > 0);
    assert_eq!(
        sitl.setpoints_outside_offboard, sitl.setpoints_before_offboard,
        "{sitl:?}"
    );
}

/// The obstacle seen in the frames: ofrt finds the sphere as the region whose flow departs from
/// the ground's, measures `p_o` and `w_o` from it and flies the repulsion; the vehicle, which
/// without it flies into the sphere (the in-process run without the repulsion, below), lands on
/// the target clear of it, near the in-process run with it.
#[test]
fn the_runtime_avoids_the_obstacle_it_sees_in_the_frames() {
    let (s, sitl, rt) = fly_with(
        "sitl_avoidance.toml",
        "sitl_avoidance.toml",
        SitlOptions::default(),
        40.0,
    );
    let load = |set: &[&str]| {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        let set = ofsim::scenario::parse_set_args(&set).unwrap();
        ofsim::scenario::Scenario::load(&root().join("data/scenarios/sitl_avoidance.toml"), &set)
            .unwrap()
    };
    let (with, without) = {
        let _alone = alone();
        let (with, _) = ofloop::in_loop::fly(&load(&[]), None, None, None).unwrap();
        let (without, _) =
            ofloop::in_loop::fly(&load(&["controller.mode=tracking"]), None, None, None).unwrap();
        (with, without)
    };
    eprintln!(
        "{}\nSITL: {}, clearance {:?}; in process: {:?} with the repulsion, {:?} without",
        rt.summary(),
        s.exit_reason,
        s.min_obstacle_clearance_m,
        with.min_obstacle_clearance_m,
        without.min_obstacle_clearance_m
    );
    assert!(
        without.min_obstacle_clearance_m.unwrap() < 0.0,
        "{without:?}"
    );
    assert!(with.min_obstacle_clearance_m.unwrap() > 0.0, "{with:?}");
    assert_landed(&s);
    assert!(s.min_obstacle_clearance_m.unwrap() > 0.0, "{s:?}");
    assert_eq!(sitl.setpoints_outside_offboard, 0, "{sitl:?}");
    assert_eq!(rt.non_finite, 0);
}

/// Each fault at 4 s of a flight started in OFFBOARD: the runtime hovers within 0.5 s of its
/// watchdog's time (or, for a mode change, stops sending), and says why. Times are wall times
/// from the fault (a slow machine's simulation lags real time; both clocks start within a few
/// ms of each other: 0.1 s of slack).
#[test]
fn every_fault_ends_in_hover_or_silence_within_half_a_second() {
    let at = 4.0;
    let base = SitlOptions {
        start_offboard: true,
        ..SitlOptions::default()
    };
    // The first transition to `name` from the fault on, in s after it.
    let after = |rt: &RunReport, sitl: &SitlReport, name: &str| -> f64 {
        let fault = sitl.fault_wall_s.expect("the fault took effect");
        let t = rt
            .transitions
            .iter()
            .find(|(t, s)| *t >= fault - 0.1 && s.starts_with(name))
            .map(|(t, _)| *t)
            .unwrap_or_else(|| panic!("no {name}: {:?}", rt.transitions));
        t - fault
    };
    let (_, sitl, rt) = fly(
        SitlOptions {
            frames_stop_at_s: Some(at),
            ..base.clone()
        },
        6.0,
    );
    let dt = after(&rt, &sitl, "hover (no frames)");
    assert!(
        dt > -0.1 && dt < 0.25 + 0.5 + 0.1,
        "{dt}: {:?}",
        rt.transitions
    );
    let (_, sitl, rt) = fly(
        SitlOptions {
            imu_stop_at_s: Some(at),
            ..base.clone()
        },
        6.0,
    );
    let dt = after(&rt, &sitl, "hover (no IMU)");
    assert!(
        dt > -0.1 && dt < 0.3 + 0.5 + 0.1,
        "{dt}: {:?}",
        rt.transitions
    );
    // A lost link: the runtime hovers (the IMU stops with it), then goes silent; the autopilot
    // falls back to Hold on its own offboard timeout
    let (_, sitl, rt) = fly(
        SitlOptions {
            link_drop_at_s: Some(at),
            ..base.clone()
        },
        7.0,
    );
    let dt = after(&rt, &sitl, "hover");
    assert!(
        dt > -0.1 && dt < 0.3 + 0.5 + 0.1,
        "{dt}: {:?}",
        rt.transitions
    );
    assert!(after(&rt, &sitl, "standby") > dt, "{:?}", rt.transitions);
    let hold = first_mode_s(&sitl, "Hold");
    assert!(
        hold.is_some_and(|h| h > at && h - at < 1.0),
        "{:?}",
        sitl.modes
    );
    // The mode switched away: not one setpoint more past the handover
    let (_, sitl, rt) = fly(
        SitlOptions {
            hold_at_s: Some(at),
            ..base
        },
        6.0,
    );
    let dt = after(&rt, &sitl, "standby");
    assert!(dt > -0.1 && dt < 0.5, "{dt}: {:?}", rt.transitions);
    assert_eq!(sitl.setpoints_outside_offboard, 0, "{sitl:?}");
}
