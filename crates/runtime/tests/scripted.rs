//! The runtime's timing on a manual clock: a scripted autopilot (heartbeat, attitude and IMU
//! at 100 Hz, TIMESYNC answered) and a scripted camera (25 Hz) drive `Runtime::step` one
//! millisecond at a time, so that the heartbeat, TIMESYNC, the IMU wait, the controller's rate
//! and the watchdogs are checked to the millisecond on any machine, however loaded (the SITL
//! tests fly the same runtime in real time over UDP).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, ATTITUDE_QUATERNION_DATA,
    HEARTBEAT_DATA, HIGHRES_IMU_DATA, LOCAL_POSITION_NED_DATA, SCALED_IMU_DATA, TIMESYNC_DATA,
};
use mavlink::MavHeader;
use ofio::GrayImage;
use ofrt::frames::{Frame, Stamp};
use ofrt::log::Log;
use ofrt::runtime::{Message, IMU_WAIT};
use ofrt::{Clock, RuntimeConfig, Script};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Duration;

/// The autopilot's clock runs this far ahead of the runtime's (another boot), µs.
const AUTOPILOT_AHEAD_US: u64 = 7_000_000;

/// The loop's pass: 1 ms of the manual clock.
const PASS: Duration = Duration::from_millis(1);

/// A configuration of defaults (its link and frame source are not opened when scripted).
fn config() -> RuntimeConfig {
    let text = "[link]\nurl = \"udpout:127.0.0.1:9\"\n[camera]\nsource = \"stream:127.0.0.1:9\"\nf_px = 300.0\n";
    RuntimeConfig::from_toml(text, "scripted.toml").unwrap()
}

/// The autopilot and the camera, scripted on the runtime's clock; the autopilot answers in
/// the pass it reads the request.
struct World {
    clock: Clock,
    script: Script,
    /// Everything the runtime sent, with the runtime's time (µs) it was read at.
    sent: Vec<(u64, MavMessage)>,
    armed_offboard: bool,
    heartbeats: bool,
    imu: bool,
    /// LOCAL_POSITION_NED at 50 Hz: hovering 10 m up.
    positions: bool,
    frames: bool,
    frame_index: u32,
}

impl World {
    fn now_us(&self) -> u64 {
        self.clock.now().as_micros() as u64
    }

    fn send(&self, msg: MavMessage) {
        self.send_as((1, 1), msg);
    }

    /// `msg` from system and component `from`.
    fn send_as(&self, from: (u32, u8), msg: MavMessage) {
        let h = MavHeader {
            system_id: from.0,
            component_id: from.1,
            sequence: 0,
        };
        self.script.to_runtime.try_send((h, msg)).unwrap();
    }

    fn heartbeat(&self) {
        let (base_mode, custom_mode) = if self.armed_offboard {
            (MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED, 6 << 16)
        } else {
            (MavModeFlag::empty(), 3 << 16)
        };
        self.send(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode,
            mavtype: MavType::MAV_TYPE_HELICOPTER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }));
    }

    /// Level, still: the attitude and the IMU stamped on the autopilot's clock.
    fn imu_sample(&self) {
        let t_us = self.now_us() + AUTOPILOT_AHEAD_US;
        self.send(MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
            time_boot_ms: (t_us / 1000) as u32,
            q1: 1.0,
            ..ATTITUDE_QUATERNION_DATA::DEFAULT
        }));
        self.send(MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
            time_usec: t_us,
            ..HIGHRES_IMU_DATA::DEFAULT
        }));
    }

    /// A 300 x 300 frame of textured ground moved 1 px a frame, exposed now (the autopilot's
    /// clock).
    fn frame(&mut self) {
        self.frame_index += 1;
        let shift = f64::from(self.frame_index);
        let (w, h) = (300u32, 300u32);
        let mut data = Vec::with_capacity((w * h) as usize);
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (f64::from(x) + shift, f64::from(y));
                let g = 128.0
                    + 50.0 * (u * 0.21).sin() * (v * 0.17).sin()
                    + 30.0 * (u * 0.057 + v * 0.031).sin()
                    + 20.0 * (v * 0.093 - u * 0.011).cos();
                data.push(g.clamp(0.0, 255.0) as u8);
            }
        }
        self.script.frames.put(Frame {
            exposure: Stamp::Autopilot(self.now_us() + AUTOPILOT_AHEAD_US),
            arrival: self.clock.now(),
            image: GrayImage::from_raw(w, h, data).unwrap(),
        });
    }

    /// The autopilot's side of this millisecond: its streams, and the answers to the
    /// runtime's TIMESYNC requests (at once: a zero round trip).
    fn tick(&mut self) {
        let ms = self.now_us() / 1000;
        if self.heartbeats && ms.is_multiple_of(1000) {
            self.heartbeat();
        }
        if self.imu && ms.is_multiple_of(10) {
            self.imu_sample();
        }
        if self.positions && ms.is_multiple_of(20) {
            self.send(MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: ((self.now_us() + AUTOPILOT_AHEAD_US) / 1000) as u32,
                z: -10.0,
                ..LOCAL_POSITION_NED_DATA::DEFAULT
            }));
        }
        if self.frames && ms.is_multiple_of(40) {
            self.frame();
        }
    }

    /// What the runtime sent since the last look, TIMESYNC requests answered on the
    /// autopilot's clock now.
    fn read(&mut self) {
        let now = self.now_us();
        let got: Vec<Message> = self.script.from_runtime.try_iter().collect();
        for (_, msg) in got {
            if let MavMessage::TIMESYNC(t) = &msg {
                if t.tc1 == 0 {
                    self.send(MavMessage::TIMESYNC(TIMESYNC_DATA {
                        tc1: (now + AUTOPILOT_AHEAD_US) as i64 * 1000,
                        ts1: t.ts1,
                    }));
                }
            }
            self.sent.push((now, msg));
        }
    }
}

/// A runtime of `cfg` and its world, nothing streaming yet.
fn world(cfg: RuntimeConfig) -> (ofrt::Runtime, World) {
    let clock = Clock::manual();
    let (rt, script) = ofrt::Runtime::scripted(cfg, Log::none(), clock.clone()).unwrap();
    let w = World {
        clock,
        script,
        sent: Vec::new(),
        armed_offboard: false,
        heartbeats: false,
        imu: false,
        positions: false,
        frames: false,
        frame_index: 0,
    };
    (rt, w)
}

/// Step the world and the runtime for `d`, one [`PASS`] at a time.
fn run(rt: &mut ofrt::Runtime, w: &mut World, d: Duration) {
    run_with(rt, w, d, |_| {});
}

/// [`run`], `also` acting on the world after each pass's reading.
fn run_with(rt: &mut ofrt::Runtime, w: &mut World, d: Duration, mut also: impl FnMut(&mut World)) {
    let end = w.clock.now() + d;
    while w.clock.now() < end {
        w.tick();
        rt.step();
        w.read();
        also(w);
        w.clock.sleep(PASS);
    }
}

fn count(sent: &[(u64, MavMessage)], what: fn(&MavMessage) -> bool) -> usize {
    sent.iter().filter(|(_, m)| what(m)).count()
}

#[test]
fn heartbeats_and_timesync_requests_go_out_once_a_second_and_nothing_else_unengaged() {
    let (mut rt, mut w) = world(config());
    run(&mut rt, &mut w, Duration::from_millis(3500));
    let beats: Vec<u64> = w
        .sent
        .iter()
        .filter(|(_, m)| matches!(m, MavMessage::HEARTBEAT(_)))
        .map(|(t, _)| *t)
        .collect();
    assert_eq!(beats, [0, 1_000_000, 2_000_000, 3_000_000]);
    let requests: Vec<i64> = w
        .sent
        .iter()
        .filter_map(|(_, m)| match m {
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => Some(t.ts1),
            _ => None,
        })
        .collect();
    assert_eq!(requests, [0, 1_000_000_000, 2_000_000_000, 3_000_000_000]);
    // The controller steps at 100 Hz from the first pass (0 ms to 3490 ms), but sends nothing.
    assert_eq!(rt.report().steps, 350);
    assert_eq!(w.sent.len(), 8, "{:?}", w.sent);
    assert_eq!(rt.state(), ofrt::safety::State::Standby);
}

#[test]
fn a_timesync_request_is_answered_with_the_runtimes_clock() {
    let (mut rt, mut w) = world(config());
    run(&mut rt, &mut w, Duration::from_millis(500));
    w.send(MavMessage::TIMESYNC(TIMESYNC_DATA {
        tc1: 0,
        ts1: 123_456,
    }));
    run(&mut rt, &mut w, PASS);
    let replies: Vec<(u64, TIMESYNC_DATA)> = w
        .sent
        .iter()
        .filter_map(|(t, m)| match m {
            MavMessage::TIMESYNC(d) if d.tc1 != 0 => Some((*t, d.clone())),
            _ => None,
        })
        .collect();
    assert_eq!(replies.len(), 1, "{replies:?}");
    assert_eq!(replies[0].1.ts1, 123_456);
    assert_eq!(replies[0].1.tc1, 500_000_000);
}

/// Armed in OFFBOARD with every stream live for `d`.
fn engaged(d: Duration) -> (ofrt::Runtime, World) {
    let (mut rt, mut w) = world(config());
    (w.armed_offboard, w.heartbeats, w.imu, w.frames) = (true, true, true, true);
    w.positions = true;
    run(&mut rt, &mut w, d);
    (rt, w)
}

#[test]
fn engaged_it_flies_at_its_rate_and_stamps_its_setpoints_on_the_autopilots_clock() {
    let (rt, w) = engaged(Duration::from_secs(2));
    assert_eq!(rt.state(), ofrt::safety::State::Active);
    let r = rt.report();
    // 50 frames in 2 s, every one but the first with the IMU of its interval.
    assert_eq!(r.frames, 50);
    assert_eq!(r.frames_without_imu, 1);
    assert_eq!(r.frames_dropped, 0);
    let setpoints: Vec<(u64, u32)> = w
        .sent
        .iter()
        .filter_map(|(t, m)| match m {
            MavMessage::SET_ATTITUDE_TARGET(s) => Some((*t, s.time_boot_ms)),
            _ => None,
        })
        .collect();
    assert_eq!(setpoints.len() as u64, r.setpoints);
    // Engaged from the first frame with every input fresh: a setpoint at each of its steps.
    assert!(r.setpoints >= 195 && r.setpoints <= r.steps, "{r:?}");
    // Each on the autopilot's clock, to the millisecond: TIMESYNC's offset once its first
    // answer is in (the answer comes back a pass after the request: the offset is half that
    // round trip, 0.5 ms, short), the last attitude's stamp carried on before.
    for (t_us, boot_ms) in &setpoints {
        let autopilot_ms = (t_us + AUTOPILOT_AHEAD_US) / 1000;
        let short_ms = autopilot_ms - u64::from(*boot_ms);
        assert!(
            short_ms <= 1,
            "{t_us} us: {boot_ms} ms against {autopilot_ms}"
        );
    }
    // On the manual clock a frame's pipeline takes no time: it reaches a setpoint in the pass
    // it arrives in.
    assert_eq!(r.latency_ms(0.99), Some(0.0));
}

#[test]
fn a_frame_waits_for_the_imu_of_its_exposure_at_most_the_imu_wait() {
    let (mut rt, mut w) = engaged(Duration::from_millis(1005));
    (w.frames, w.imu) = (false, false);
    let frames = rt.report().frames;
    let without = rt.report().frames_without_imu;
    // A frame exposed now, the IMU last at 1000 ms: held for the sample of its exposure.
    w.frame();
    let held_at = w.clock.now();
    run(&mut rt, &mut w, IMU_WAIT - PASS);
    assert_eq!(
        rt.report().frames,
        frames,
        "measured before its IMU or the wait"
    );
    // The wait ends: measured without its IMU (its flow missing).
    run(&mut rt, &mut w, 2 * PASS);
    assert_eq!(rt.report().frames, frames + 1);
    assert_eq!(rt.report().frames_without_imu, without + 1);
    assert!(w.clock.now() - held_at <= IMU_WAIT + 2 * PASS);
    // A frame whose IMU comes within the wait is measured with it, when it comes.
    w.frame();
    run(&mut rt, &mut w, Duration::from_millis(20));
    assert_eq!(rt.report().frames, frames + 1);
    w.imu_sample();
    run(&mut rt, &mut w, PASS);
    assert_eq!(rt.report().frames, frames + 2);
    assert_eq!(rt.report().frames_without_imu, without + 1);
}

#[test]
fn the_watchdogs_fire_on_time_no_frames_then_the_link_lost() {
    let (mut rt, mut w) = engaged(Duration::from_secs(2));
    assert_eq!(rt.state(), ofrt::safety::State::Active);
    // The last frame at 1960 ms; the camera stops.
    w.frames = false;
    run(&mut rt, &mut w, Duration::from_millis(500));
    let (t, what) = rt.report().transitions.last().cloned().unwrap();
    assert_eq!(what, "hover (no frames)");
    // Fired at the first 10 ms step more than 0.25 s after the last frame.
    let since_frame_s = t - 1.96;
    assert!(
        since_frame_s > 0.25 && since_frame_s <= 0.26 + 1e-9,
        "{since_frame_s}"
    );
    // The autopilot falls silent: nothing more is sent once the link is lost (1.5 s after
    // its last heartbeat, at 2000 ms).
    (w.heartbeats, w.imu) = (false, false);
    run(&mut rt, &mut w, Duration::from_millis(1600));
    let (t, what) = rt.report().transitions.last().cloned().unwrap();
    assert_eq!(what, "standby");
    assert!(t > 3.5 && t <= 3.51 + 1e-9, "{t}");
    let last_setpoint = w
        .sent
        .iter()
        .filter(|(_, m)| matches!(m, MavMessage::SET_ATTITUDE_TARGET(_)))
        .map(|(t, _)| *t)
        .max()
        .unwrap();
    assert!(last_setpoint as f64 * 1e-6 < t, "{last_setpoint} {t}");
    assert!(count(&w.sent, |m| matches!(m, MavMessage::HEARTBEAT(_))) >= 5);
}

/// A float a corrupted or hostile message may carry.
fn nasty_f32(rng: &mut ChaCha8Rng) -> f32 {
    const NASTY: [f32; 9] = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        0.0,
        -0.0,
        1e30,
        -1e30,
        f32::MIN_POSITIVE,
        1.0,
    ];
    if rng.random_bool(0.5) {
        NASTY[rng.random_range(0..NASTY.len())]
    } else {
        rng.random_range(-10.0..10.0)
    }
}

fn nasty_u64(rng: &mut ChaCha8Rng, now: u64) -> u64 {
    match rng.random_range(0..5) {
        0 => 0,
        1 => u64::MAX,
        2 => now.saturating_sub(rng.random_range(0..5_000_000)),
        3 => now + rng.random_range(0..5_000_000),
        _ => rng.random(),
    }
}

fn nasty_i64(rng: &mut ChaCha8Rng, now: u64) -> i64 {
    match rng.random_range(0..4) {
        0 => i64::MIN,
        1 => i64::MAX,
        2 => -1,
        _ => nasty_u64(rng, now) as i64,
    }
}

/// One hostile message or frame: every field of the autopilot's messages the runtime reads,
/// non-finite, huge, out of order or from another component; frames empty, flat, noise, or
/// stamped anywhere.
fn hostile(w: &mut World, rng: &mut ChaCha8Rng) {
    let now_us = w.now_us() + AUTOPILOT_AHEAD_US;
    let msg = match rng.random_range(0..7) {
        0 => MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
            time_boot_ms: (nasty_u64(rng, now_us) / 1000) as u32,
            q1: nasty_f32(rng),
            q2: nasty_f32(rng),
            q3: nasty_f32(rng),
            q4: nasty_f32(rng),
            rollspeed: nasty_f32(rng),
            pitchspeed: nasty_f32(rng),
            yawspeed: nasty_f32(rng),
        }),
        1 => MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
            time_usec: nasty_u64(rng, now_us),
            xgyro: nasty_f32(rng),
            ygyro: nasty_f32(rng),
            zgyro: nasty_f32(rng),
            ..HIGHRES_IMU_DATA::DEFAULT
        }),
        2 => MavMessage::SCALED_IMU(SCALED_IMU_DATA {
            time_boot_ms: (nasty_u64(rng, now_us) / 1000) as u32,
            xgyro: rng.random(),
            ygyro: rng.random(),
            zgyro: rng.random(),
            ..SCALED_IMU_DATA::DEFAULT
        }),
        3 => MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: (now_us / 1000) as u32,
            x: nasty_f32(rng),
            y: nasty_f32(rng),
            z: nasty_f32(rng),
            vx: nasty_f32(rng),
            vy: nasty_f32(rng),
            vz: nasty_f32(rng),
        }),
        4 => MavMessage::TIMESYNC(TIMESYNC_DATA {
            tc1: nasty_i64(rng, now_us * 1000),
            ts1: nasty_i64(rng, now_us * 1000),
        }),
        5 => MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: rng.random(),
            mavtype: MavType::MAV_TYPE_HELICOPTER,
            autopilot: if rng.random_bool(0.5) {
                MavAutopilot::MAV_AUTOPILOT_PX4
            } else {
                MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA
            },
            base_mode: MavModeFlag::from_bits_truncate(rng.random()),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }),
        _ => return hostile_frame(w, rng, now_us),
    };
    // Mostly from our autopilot (another system's messages are not read).
    let (system_id, component_id) = if rng.random_bool(0.8) {
        (1, 1)
    } else {
        (rng.random_range(0..256), rng.random())
    };
    let h = MavHeader {
        system_id,
        component_id,
        sequence: rng.random(),
    };
    let _ = w.script.to_runtime.try_send((h, msg));
}

fn hostile_frame(w: &mut World, rng: &mut ChaCha8Rng, now_us: u64) {
    let (wd, ht) = match rng.random_range(0..4) {
        0 => (1, 1),
        1 => (0, 0),
        _ => (300, 300),
    };
    let flat = rng.random_bool(0.5);
    let data: Vec<u8> = (0..wd * ht)
        .map(|_| if flat { 77 } else { rng.random() })
        .collect();
    let Ok(image) = GrayImage::from_raw(wd, ht, data) else {
        return;
    };
    let exposure = if rng.random_bool(0.5) {
        Stamp::Autopilot(nasty_u64(rng, now_us))
    } else {
        Stamp::Local(Duration::from_micros(nasty_u64(rng, w.now_us()) >> 20))
    };
    w.script.frames.put(Frame {
        exposure,
        arrival: w.clock.now(),
        image,
    });
}

/// Every setpoint on the wire is a unit quaternion and a thrust in `[0, 1]`.
fn assert_setpoints_sane(sent: &[(u64, MavMessage)]) -> usize {
    let mut n = 0;
    for (t, m) in sent {
        if let MavMessage::SET_ATTITUDE_TARGET(s) = m {
            let norm = s.q.iter().map(|x| x * x).sum::<f32>().sqrt();
            assert!((norm - 1.0).abs() < 1e-4, "{t} us: q {:?}", s.q);
            assert!(
                (0.0..=1.0).contains(&s.thrust),
                "{t} us: thrust {}",
                s.thrust
            );
            n += 1;
        }
    }
    n
}

#[test]
fn hostile_messages_and_frames_never_put_a_non_finite_setpoint_on_the_wire() {
    for seed in 0..4u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut rt, mut w) = engaged(Duration::from_secs(1));
        for _ in 0..4000 {
            if rng.random_bool(0.3) {
                hostile(&mut w, &mut rng);
            }
            run(&mut rt, &mut w, PASS);
        }
        // Then a clean second: every frame but the first measured with its IMU again.
        run(&mut rt, &mut w, Duration::from_millis(100));
        let (frames, without) = (rt.report().frames, rt.report().frames_without_imu);
        run(&mut rt, &mut w, Duration::from_secs(1));
        let r = rt.report();
        assert!(r.frames >= frames + 24, "seed {seed}: {r:?}");
        assert!(r.frames_without_imu <= without + 1, "seed {seed}: {r:?}");
        let n = assert_setpoints_sane(&w.sent);
        let r = rt.finish();
        // The loop went on stepping at its rate through it all.
        assert!(r.steps >= 600, "seed {seed}: {r:?}");
        assert!(n > 0, "seed {seed}: no setpoint at all");
    }
}

#[test]
fn a_non_finite_position_does_not_clear_the_altitude_envelope() {
    let (mut rt, mut w) = engaged(Duration::from_secs(1));
    let position = |z: f32| {
        MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            z,
            ..LOCAL_POSITION_NED_DATA::DEFAULT
        })
    };
    // 50 m up, above the 40 m envelope: hover.
    w.positions = false;
    w.send(position(-50.0));
    run(&mut rt, &mut w, Duration::from_millis(20));
    let (_, what) = rt.report().transitions.last().cloned().unwrap();
    assert_eq!(what, "hover (altitude envelope)");
    let fired = rt.report().transitions.len();
    // Then only corrupted positions, 2.4 s of them (a cleared cause lets go after 1 s): the
    // vehicle is still as high as last known.
    for z in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for _ in 0..80 {
            w.send(position(z));
            run(&mut rt, &mut w, Duration::from_millis(10));
        }
    }
    let after = &rt.report().transitions[fired..];
    assert!(after.is_empty(), "{after:?}");
    assert!(matches!(
        rt.state(),
        ofrt::safety::State::Hover {
            cause: ofrt::safety::Cause::Altitude,
            ..
        }
    ));
}

#[test]
fn under_hostile_input_the_log_folder_is_written_whole_and_reads_back() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rt");
    let clock = Clock::manual();
    let log = Log::create(&dir).unwrap();
    let (mut rt, script) = ofrt::Runtime::scripted(config(), log, clock.clone()).unwrap();
    let mut w = World {
        clock,
        script,
        sent: Vec::new(),
        armed_offboard: true,
        heartbeats: true,
        imu: true,
        positions: true,
        frames: true,
        frame_index: 0,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    run(&mut rt, &mut w, Duration::from_secs(1));
    for _ in 0..2000 {
        if rng.random_bool(0.3) {
            hostile(&mut w, &mut rng);
        }
        run(&mut rt, &mut w, PASS);
    }
    assert!(!dir.exists(), "the folder appears only when the run ends");
    let r = rt.finish();
    let lines = |name: &str| {
        std::fs::read_to_string(dir.join(name))
            .unwrap()
            .lines()
            .count() as u64
    };
    assert_eq!(lines("steps.csv"), r.steps + 1);
    assert_eq!(lines("frames.csv"), r.frames + 1);
    let bytes = std::fs::read(dir.join("run.mcap")).unwrap();
    let mut messages = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        serde_json::from_slice::<serde_json::Value>(&m.data).unwrap();
        messages += 1;
    }
    assert!(messages as u64 > r.steps + r.frames, "{messages}");
}

#[test]
fn another_vehicle_on_the_link_neither_engages_the_runtime_nor_enters_its_inputs() {
    let (mut rt, mut w) = world(config());
    (w.heartbeats, w.imu, w.positions, w.frames) = (true, true, true, true);
    // Vehicle 2 (its autopilot, component 1 too) armed in OFFBOARD, rolled 90 degrees, its
    // clock 100 s ahead; it answers our TIMESYNC requests with its own clock.
    let other = |w: &mut World| {
        let t_us = w.now_us() + 100_000_000;
        let ms = w.now_us() / 1000;
        let from = (2, 1);
        if ms.is_multiple_of(1000) {
            w.send_as(
                from,
                MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                    custom_mode: 6 << 16,
                    mavtype: MavType::MAV_TYPE_QUADROTOR,
                    autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
                    base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
                    system_status: MavState::MAV_STATE_ACTIVE,
                    mavlink_version: 3,
                }),
            );
        }
        if ms.is_multiple_of(10) {
            let h = std::f32::consts::FRAC_1_SQRT_2;
            w.send_as(
                from,
                MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
                    time_boot_ms: (t_us / 1000) as u32,
                    q1: h,
                    q2: h,
                    rollspeed: 3.0,
                    ..ATTITUDE_QUATERNION_DATA::DEFAULT
                }),
            );
            w.send_as(
                from,
                MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
                    time_usec: t_us,
                    xgyro: 3.0,
                    ..HIGHRES_IMU_DATA::DEFAULT
                }),
            );
        }
        let requests: Vec<i64> = w
            .sent
            .iter()
            .filter_map(|(t, m)| match m {
                MavMessage::TIMESYNC(d) if d.tc1 == 0 && *t == w.now_us() => Some(d.ts1),
                _ => None,
            })
            .collect();
        for ts1 in requests {
            let tc1 = t_us as i64 * 1000;
            w.send_as(from, MavMessage::TIMESYNC(TIMESYNC_DATA { tc1, ts1 }));
        }
    };
    run_with(&mut rt, &mut w, Duration::from_secs(2), other);
    assert_eq!(rt.state(), ofrt::safety::State::Standby);
    let setpoints = |m: &MavMessage| matches!(m, MavMessage::SET_ATTITUDE_TARGET(_));
    assert_eq!(count(&w.sent, setpoints), 0);
    // Ours engages: its frames have its IMU, its setpoints its clock and its attitude.
    w.armed_offboard = true;
    run_with(&mut rt, &mut w, Duration::from_secs(2), other);
    assert_eq!(rt.state(), ofrt::safety::State::Active);
    assert_eq!(rt.report().frames_without_imu, 1, "{:?}", rt.report());
    assert!(count(&w.sent, setpoints) > 150);
    for (t_us, m) in &w.sent {
        if let MavMessage::SET_ATTITUDE_TARGET(s) = m {
            let autopilot_ms = (t_us + AUTOPILOT_AHEAD_US) / 1000;
            let short_ms = autopilot_ms.abs_diff(u64::from(s.time_boot_ms));
            assert!(short_ms <= 1, "{t_us}: {}", s.time_boot_ms);
            // Near level: our vehicle's attitude, not the other's roll.
            assert!(s.q[0] > 0.95, "{:?}", s.q);
        }
    }
}
