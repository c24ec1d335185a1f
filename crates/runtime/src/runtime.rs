//! The loop: MAVLink in (its own thread), frames in (their own thread, newest wins), each frame
//! through the vision pipeline into a late measurement with its age, ofcore's controller at
//! `rate_hz`, the safety state machine, SET_ATTITUDE_TARGET out, every step and every frame
//! logged.

use crate::clock::Clock;
use crate::config::RuntimeConfig;
use crate::frames::{self, Frame, Slot, Stamp};
use crate::image_views::ImageViews;
use crate::imu_buffer::ImuBuffer;
use crate::link::{self, TimeSync, Vehicle};
use crate::log::{FrameRow, Log, StepRow};
use crate::mcap_log::Input;
use crate::safety::{self, Action, Inputs, State};
use crate::setpoint;
use mavlink::dialects::common::MavMessage;
use mavlink::{MavConnection, MavHeader};
use ofcore::affine_flow::AffineDisplacement;
use ofcore::controller::{Controller, FlowSample, FrameImu, Measurements, Mode};
use ofcore::marker_height::height_from_marker_scale;
use ofcore::obstacle_avoidance::{ObstacleMeasurement, DEFAULT_OBSTACLE_CAPACITY as SLOTS};
use ofcore::obstacle_flow::obstacle_from_region;
use ofcore::{Attitude, Vec3};
use offrame::slots::ObstacleSlots;
use offrame::{FrameReport, FrameRequest, FrameVision};
use ofvision::pipeline::InLoop;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::time::Duration;

/// How long a frame waits for the IMU sample at or after its exposure before it is measured
/// without (its flow then missing): 50 ms, five periods of ofsitl's 100 Hz IMU stream, a
/// fifth of the safety's default frame timeout (`safety.frame_timeout_s`, 0.25 s). Ours.
pub const IMU_WAIT: Duration = Duration::from_millis(50);

type Conn = Arc<mavlink::Connection<MavMessage>>;

/// Messages queued from the link thread, at most.
pub const LINK_QUEUE: usize = 4096;

/// A measurement made from a frame, waiting for the next controller step.
#[derive(Debug, Clone, Copy)]
struct Pending {
    flow: FlowSample,
    target_body: Option<Vec3>,
    /// The height from the pad's apparent size and the frame's attitude, m.
    height_m: Option<f32>,
    exposure_us: u64,
    arrival: Duration,
}

/// Why the runtime could not start.
#[derive(Debug)]
pub struct StartError(pub String);

impl std::fmt::Display for StartError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for StartError {}

/// What a run did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunReport {
    /// Controller steps.
    pub steps: u64,
    /// Setpoints sent.
    pub setpoints: u64,
    /// Frames measured.
    pub frames: u64,
    /// Frames dropped (the runtime was busy).
    pub frames_dropped: u64,
    /// Frames measured without the IMU of their interval, their flow missing: the first (it
    /// has no interval), and any whose exposure the IMU had not reached within [`IMU_WAIT`].
    pub frames_without_imu: u64,
    /// Frame-arrival-to-setpoint latencies, ms, one per frame that reached a setpoint.
    pub latencies_ms: Vec<f64>,
    /// Setpoints replaced by hover for a non-finite command (never seen).
    pub non_finite: u64,
    /// The state changes: time (s) and the new state's name, with its cause.
    pub transitions: Vec<(f64, String)>,
    /// Land requests sent.
    pub land_requests: u64,
    /// Priming setpoints sent outside OFFBOARD (`safety.prime_offboard`).
    pub primes: u64,
    /// The frame source's errors as they happened: time (s) and the error (a folder that
    /// does not open, a device that fails, a broken stream); consecutive repeats kept once.
    pub frame_source_errors: Vec<(f64, String)>,
}

impl RunReport {
    /// The latency percentile `q` (0-1), ms.
    pub fn latency_ms(&self, q: f64) -> Option<f64> {
        let mut v = self.latencies_ms.clone();
        v.sort_by(f64::total_cmp);
        let i = ((v.len() as f64 - 1.0) * q).round();
        v.get(i.max(0.0) as usize).copied()
    }

    /// One paragraph for the terminal.
    pub fn summary(&self) -> String {
        let ms = |q| {
            self.latency_ms(q)
                .map_or_else(|| "-".into(), |x| format!("{x:.2}"))
        };
        format!(
            "ofrt: {} steps, {} setpoints ({} priming), {} frames ({} dropped, {} without their IMU), frame-to-setpoint latency median {} ms, p99 {} ms; {} land requests; states: {:?}",
            self.steps,
            self.setpoints,
            self.primes,
            self.frames,
            self.frames_dropped,
            self.frames_without_imu,
            ms(0.5),
            ms(0.99),
            self.land_requests,
            self.transitions
        ) + &self
            .frame_source_errors
            .iter()
            .map(|(t, e)| format!("; frame source failed at {t:.2} s: {e}"))
            .collect::<String>()
    }
}

/// A MAVLink message with its header, as the link carries it.
pub type Message = (MavHeader, MavMessage);

/// Where the runtime's messages go.
enum Outbox {
    /// The autopilot's link.
    Link(Conn),
    /// The caller's channel ([`Runtime::scripted`]); a full or closed one drops.
    Channel(SyncSender<Message>),
}

/// The ends a caller drives a [`Runtime::scripted`] runtime by, in place of the link and the
/// frame source.
#[derive(Debug)]
pub struct Script {
    /// The autopilot's messages into the runtime (at most [`LINK_QUEUE`] waiting).
    pub to_runtime: SyncSender<Message>,
    /// The runtime's messages (at most [`LINK_QUEUE`] waiting; past them they are dropped).
    pub from_runtime: Receiver<Message>,
    /// The frames' slot: [`Slot::put`] a frame, stamped on the runtime's clock.
    pub frames: Arc<Slot>,
}

/// The runtime's ends: its messages out and in, its frames, its threads' stop flag.
struct Io {
    outbox: Outbox,
    inbox: Receiver<Message>,
    slot: Arc<Slot>,
    stop: Arc<AtomicBool>,
}

/// When the loop last stepped the controller and when it next steps it and sends the
/// heartbeat, on the runtime's clock.
#[derive(Debug, Clone, Copy)]
struct Ticks {
    next: Duration,
    last_step: Duration,
    next_heartbeat: Duration,
}

/// The runtime.
pub struct Runtime {
    cfg: RuntimeConfig,
    outbox: Outbox,
    inbox: Receiver<Message>,
    slot: Arc<Slot>,
    stop: Arc<AtomicBool>,
    ctrl: Controller,
    vision: InLoop,
    imu: ImuBuffer,
    sync: TimeSync,
    vehicle: Vehicle,
    clock: Clock,
    ticks: Option<Ticks>,
    state: State,
    failed_estimates: u32,
    last_frame_s: Option<f64>,
    prev_exposure_us: Option<u64>,
    /// A frame waiting for the IMU sample of its exposure ([`IMU_WAIT`]).
    held: Option<Frame>,
    pending: Option<Pending>,
    /// The controller's enabled obstacle slots, in order (none: obstacles are not sensed).
    obstacle_slots: Vec<usize>,
    slots: ObstacleSlots,
    /// The last frame's obstacles, held until the next frame.
    obstacles: [Option<ObstacleMeasurement>; SLOTS],
    awaiting_setpoint: Vec<Duration>,
    report: RunReport,
    log: Log,
    seq: u8,
}

impl Runtime {
    /// Connect to the autopilot, start the frame source; the wall clock.
    pub fn start(cfg: RuntimeConfig, log: Log) -> Result<Self, StartError> {
        check(&cfg)?;
        let conn: Conn = Arc::new(
            mavlink::connect::<MavMessage>(&cfg.link.url)
                .map_err(|e| StartError(format!("link {}: {e}", cfg.link.url)))?,
        );
        let source: frames::Source = cfg.camera.source.parse().map_err(StartError)?;
        let (tx, inbox) = sync_channel(LINK_QUEUE);
        let io = Io {
            outbox: Outbox::Link(conn.clone()),
            inbox,
            slot: Arc::default(),
            stop: Arc::new(AtomicBool::new(false)),
        };
        let rt = Self::new(cfg, log, Clock::wall(), io)?;
        // The threads start once nothing more can fail.
        let (slot, stop) = (rt.slot.clone(), rt.stop.clone());
        let delay_s = rt.cfg.camera.capture_delay_s;
        frames::spawn(source, delay_s, (slot, stop.clone()), rt.clock.clone());
        spawn_receiver(conn, stop, tx);
        Ok(rt)
    }

    /// The runtime on `clock`, its link and its frames the caller's: the [`Script`]'s ends in
    /// place of `link.url` and `camera.source` (neither is opened). With [`Clock::manual`], a
    /// test or a replay drives it by [`Runtime::step`], moving the clock on between steps: the
    /// same timing on every machine.
    pub fn scripted(
        cfg: RuntimeConfig,
        log: Log,
        clock: Clock,
    ) -> Result<(Self, Script), StartError> {
        check(&cfg)?;
        let (to_runtime, inbox) = sync_channel(LINK_QUEUE);
        let (out, from_runtime) = sync_channel(LINK_QUEUE);
        let frames = Arc::new(Slot::default());
        let io = Io {
            outbox: Outbox::Channel(out),
            inbox,
            slot: frames.clone(),
            stop: Arc::new(AtomicBool::new(false)),
        };
        let rt = Self::new(cfg, log, clock, io)?;
        let script = Script {
            to_runtime,
            from_runtime,
            frames,
        };
        Ok((rt, script))
    }

    /// The runtime of a checked `cfg` on `io`.
    fn new(cfg: RuntimeConfig, log: Log, clock: Clock, io: Io) -> Result<Self, StartError> {
        let estimator = cfg
            .vision
            .build()
            .map_err(|(key, reason)| StartError(format!("{key}: {reason}")))?;
        ofvision::set_opencv_threads(cfg.vision.opencv_threads)
            .map_err(|e| StartError(format!("vision.opencv_threads: {e}")))?;
        let ctrl = Controller::new(cfg.controller).map_err(|e| StartError(e.to_string()))?;
        let obstacle_slots: Vec<usize> = (0..SLOTS)
            .filter(|i| cfg.controller.obstacles.get(*i).is_some_and(|o| o.enabled))
            .collect();
        Ok(Self {
            cfg,
            outbox: io.outbox,
            inbox: io.inbox,
            slot: io.slot,
            stop: io.stop,
            ctrl,
            vision: InLoop::new(estimator),
            imu: ImuBuffer::default(),
            sync: TimeSync::default(),
            vehicle: Vehicle::default(),
            clock,
            ticks: None,
            state: State::Standby,
            failed_estimates: 0,
            last_frame_s: None,
            prev_exposure_us: None,
            held: None,
            pending: None,
            slots: ObstacleSlots::new(obstacle_slots.len()),
            obstacle_slots,
            obstacles: [None; SLOTS],
            awaiting_setpoint: Vec::new(),
            report: RunReport::default(),
            log,
            seq: 0,
        })
    }

    /// The flag that ends [`run`](Self::run) when set (from another thread).
    pub fn stopper(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    fn now_s(&self) -> f64 {
        self.clock.now().as_secs_f64()
    }

    fn now_ns(&self) -> i64 {
        i64::try_from(self.clock.now().as_nanos()).unwrap_or(i64::MAX)
    }

    /// What the run has done so far.
    pub fn report(&self) -> &RunReport {
        &self.report
    }

    /// The safety state now.
    pub fn state(&self) -> State {
        self.state
    }

    /// The autopilot's clock now, µs (through TIMESYNC; before it, from the last attitude).
    fn autopilot_now_us(&self) -> Option<u64> {
        if let Some(off) = self.sync.offset_ns() {
            return u64::try_from(self.now_ns().checked_add(off)? / 1000).ok();
        }
        let (t_us, _, _) = self.vehicle.attitude?;
        let since = self.now_s() - self.vehicle.attitude_s?;
        Some(t_us.saturating_add((since.max(0.0) * 1e6) as u64))
    }

    fn send(&mut self, msg: &MavMessage) {
        let header = MavHeader {
            system_id: u32::from(self.cfg.link.system_id),
            component_id: self.cfg.link.component_id,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        // A send that fails (the link is down) is the link watchdog's to notice.
        match &self.outbox {
            Outbox::Link(conn) => {
                let _ = conn.send(&header, msg);
            }
            Outbox::Channel(tx) => {
                let _ = tx.try_send((header, msg.clone()));
            }
        }
    }

    /// Run until `until` on its clock (or forever), or until `stop` is set: [`Runtime::step`]
    /// every 0.5 ms (a manual clock moved on by as much each time), then [`Runtime::finish`].
    pub fn run(mut self, until: Option<Duration>) -> RunReport {
        while until.is_none_or(|u| self.clock.now() < u) && !self.stop.load(Ordering::Relaxed) {
            self.step();
            self.clock.sleep(Duration::from_micros(500));
        }
        self.finish()
    }

    /// One pass of the loop at the clock's time: the link's messages, a frame measured (and
    /// the controller stepped at once on it), the heartbeat and a TIMESYNC request once a
    /// second, the controller at `rate_hz`. The first pass starts the heartbeat and the rate.
    pub fn step(&mut self) {
        let period = Duration::from_secs_f64(1.0 / self.cfg.rate_hz);
        let now = self.clock.now();
        let mut t = self.ticks.unwrap_or(Ticks {
            next: now,
            last_step: now,
            next_heartbeat: now,
        });
        let dt_s =
            |last: Duration, now: Duration| (now.saturating_sub(last)).as_secs_f64().max(1e-4);
        self.drain_link();
        self.note_source_error();
        if let Some(f) = self.next_frame() {
            self.measure(f);
            // A new measurement goes out at once (a step of the time since the last),
            // not at the next tick: the frame's latency is the pipeline's alone.
            self.drain_link();
            let now = self.clock.now();
            self.control(dt_s(t.last_step, now));
            t.last_step = self.clock.now();
            t.next = t.last_step + period;
        }
        if self.clock.now() >= t.next_heartbeat {
            self.send(&link::heartbeat());
            let now_ns = self.now_ns();
            self.send(&link::timesync_request(now_ns));
            self.sync.requested(now_ns);
            t.next_heartbeat += Duration::from_secs(1);
        }
        let now = self.clock.now();
        if now >= t.next {
            self.control(dt_s(t.last_step, now));
            t.last_step = self.clock.now();
            t.next += period;
            if t.next < self.clock.now() {
                t.next = self.clock.now() + period;
            }
        }
        self.ticks = Some(t);
    }

    /// End the run: the frame source and the link threads stopped, the log closed; what the
    /// run did.
    pub fn finish(mut self) -> RunReport {
        self.stop.store(true, Ordering::Relaxed);
        self.note_source_error();
        self.report.frames_dropped = self.slot.dropped.load(Ordering::Relaxed);
        self.log.finish();
        self.report
    }

    /// The frame source's error, if it failed since the last look, into the report.
    fn note_source_error(&mut self) {
        let Some(e) = self.slot.take_error() else {
            return;
        };
        let now_s = self.now_s();
        let errors = &mut self.report.frame_source_errors;
        if errors.last().is_none_or(|(_, last)| *last != e) {
            errors.push((now_s, e));
        }
    }

    fn drain_link(&mut self) {
        while let Ok((h, msg)) = self.inbox.try_recv() {
            self.on_message(&h, &msg);
        }
    }

    /// A message from the link. Only our autopilot's (`link.target_system`,
    /// `link.target_component`) are inputs and TIMESYNC replies: on a link shared with another
    /// vehicle or a ground station, another system's OFFBOARD heartbeat engaged the runtime
    /// and its attitude and IMU entered ours. Anyone's TIMESYNC request is answered.
    fn on_message(&mut self, h: &MavHeader, msg: &MavMessage) {
        let now_s = self.now_s();
        let link = &self.cfg.link;
        let ours =
            h.system_id == u32::from(link.target_system) && h.component_id == link.target_component;
        if let Some(input) = input_of(msg).filter(|_| ours) {
            self.log.input(now_s, &input);
            self.apply(now_s, &input);
        }
        match msg {
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                let now_ns = self.now_ns();
                self.send(&MavMessage::TIMESYNC(
                    mavlink::dialects::common::TIMESYNC_DATA {
                        tc1: now_ns,
                        ts1: t.ts1,
                    },
                ));
            }
            MavMessage::TIMESYNC(t) if ours => {
                let now_ns = self.now_ns();
                self.sync.reply(t.tc1, t.ts1, now_ns);
            }
            _ => {}
        }
    }

    /// An autopilot input into what the runtime knows of the vehicle. A message with a
    /// number that is not finite is corrupted and changes nothing (the last good one holds and
    /// ages): a NaN altitude or speed cleared the envelope, a NaN rate refreshed the IMU's
    /// watchdog.
    fn apply(&mut self, now_s: f64, input: &Input<'_>) {
        let v3 = |v: &[f32; 3]| Vec3::new(v[0], v[1], v[2]);
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        match input {
            Input::Heartbeat {
                armed, offboard, ..
            } => {
                self.vehicle.heartbeat_s = Some(now_s);
                self.vehicle.armed = *armed;
                self.vehicle.offboard = *offboard;
            }
            Input::Attitude {
                time_boot_ms,
                q_wxyz,
                rates_rad_s,
            } => {
                let Ok(att) = Attitude::from_wxyz(*q_wxyz) else {
                    return;
                };
                if !finite(rates_rad_s) {
                    return;
                }
                let t_us = u64::from(*time_boot_ms) * 1000;
                self.imu.push_attitude(t_us, att);
                self.vehicle.attitude = Some((t_us, att, v3(rates_rad_s)));
                self.vehicle.attitude_s = Some(now_s);
            }
            Input::Imu {
                time_us,
                gyro_rad_s,
            } => self.imu.push_rates(*time_us, v3(gyro_rad_s)),
            Input::LocalPosition {
                position_ned_m,
                velocity_ned_m_s,
            } => {
                if finite(position_ned_m) && finite(velocity_ned_m_s) {
                    self.vehicle.local = Some((v3(position_ned_m), v3(velocity_ned_m_s)));
                }
            }
            Input::Section { .. } => {}
        }
    }

    /// The frame's section into the log (the flow's input; the views the detectors draw are
    /// not kept).
    fn log_section(&mut self, now_s: f64, exposure_us: u64, views: &ImageViews<'_>) {
        if !self.log.enabled() {
            return;
        }
        if let Some(image) = views.draw(&ofio::View::centred(self.cfg.camera.section_px)) {
            let input = Input::Section {
                exposure_us,
                image: &image,
            };
            self.log.input(now_s, &input);
        }
    }

    /// The exposure of a frame on the autopilot's clock, µs.
    fn exposure_us(&self, f: &Frame) -> Option<u64> {
        match f.exposure {
            Stamp::Autopilot(t) => Some(t),
            Stamp::Local(at) => {
                let local_ns = i64::try_from(at.as_nanos()).ok()?;
                u64::try_from(local_ns.checked_add(self.sync.offset_ns()?)? / 1000).ok()
            }
        }
    }

    /// The frame to measure now: the held one once the IMU reaches its exposure or it has
    /// waited [`IMU_WAIT`] since its arrival; a new one from the slot is held in turn. A frame
    /// measured before the IMU of its exposure has arrived has no IMU for its interval and its
    /// flow is missing: where the frames come faster than the autopilot's IMU messages (a
    /// camera on the companion, ofsitl's stream on a fast machine) every flow would be.
    fn next_frame(&mut self) -> Option<Frame> {
        if self.held.is_none() {
            self.held = self.slot.take();
        }
        let f = self.held.take()?;
        // No exposure time or no IMU yet (a dry run without an autopilot's IMU): nothing to
        // wait for.
        let reached = self.imu.latest_us().is_none()
            || self
                .exposure_us(&f)
                .is_none_or(|exposure_us| self.imu.reaches(exposure_us));
        if reached || self.clock.now().saturating_sub(f.arrival) >= IMU_WAIT {
            Some(f)
        } else {
            self.held = Some(f);
            None
        }
    }

    /// A frame through the vision pipeline into the pending measurement.
    fn measure(&mut self, f: Frame) {
        let now_s = self.now_s();
        self.last_frame_s = Some(now_s);
        let Some(exposure_us) = self.exposure_us(&f) else {
            return;
        };
        let interval = self
            .prev_exposure_us
            .filter(|p| *p < exposure_us)
            .and_then(|p| self.imu.interval(p, exposure_us).map(|i| (p, i)));
        self.report.frames_without_imu += u64::from(interval.is_none());
        let interval_s = interval.map_or(0.0, |(p, _)| (exposure_us - p) as f64 * 1e-6);
        let omega = interval.map_or(Vec3::zeros(), |(_, i)| i.mean_omega_body_rad_s);
        let req = FrameRequest {
            t_s: exposure_us as f64 * 1e-6,
            flow: true,
            target: true,
            obstacles: !self.obstacle_slots.is_empty(),
            interval_s,
            omega_body_rad_s: [f64::from(omega.x), f64::from(omega.y), f64::from(omega.z)],
            f_px: self.cfg.camera.f_px,
            image_px: (f.image.width, f.image.height),
            lens: None,
        };
        let mut views = ImageViews {
            image: &f.image,
            section_px: self.cfg.camera.section_px,
            spent_s: 0.0,
        };
        let report = self.vision.frame(&req, &mut views);
        let views_ms = views.spent_s * 1e3;
        self.log_section(now_s, exposure_us, &views);
        self.prev_exposure_us = Some(exposure_us);
        let failure = report.flow_stats.as_ref().and_then(|s| s.failure.clone());
        if report.flow_stats.is_some() {
            self.failed_estimates = if report.flow.is_some() {
                0
            } else {
                self.failed_estimates + 1
            };
        }
        let flow = flow_sample(report.flow.as_ref(), interval.map(|(_, i)| i), interval_s);
        self.obstacles = match interval {
            Some((_, imu)) => self.obstacles_of(
                &report,
                interval_s,
                &imu.mean_omega_body_rad_s,
                &imu.attitude,
            ),
            None => [None; SLOTS],
        };
        let attitude = interval.map(|(_, imu)| imu.attitude);
        let (target_body, height_m) = target_of(&report, self.cfg.camera.f_px, attitude.as_ref());
        self.report.frames += 1;
        self.pending = Some(Pending {
            flow,
            target_body,
            height_m,
            exposure_us,
            arrival: f.arrival,
        });
        self.log.frame(&FrameRow {
            t_s: now_s,
            exposure_us,
            arrival_to_measured_ms: self.clock.now().saturating_sub(f.arrival).as_secs_f64() * 1e3,
            views_ms,
            estimate_ms: report.flow_stats.as_ref().map_or(0.0, |s| s.ms),
            detect_ms: report.detect_ms,
            flow_quality: report.flow.map(|r| r.quality),
            flow_failure: failure,
            target_px: report.target.map(|t| t.pixel),
            target_confidence: report.target.map(|t| t.confidence),
            target_miss: report.target_miss.clone(),
            pad_height_m: height_m,
            obstacles: report.obstacles.len() as u32,
            obstacles_measured: self.obstacles.iter().flatten().count() as u32,
        });
    }

    /// The frame's obstacles in the controller's slots: `p_o` and `w_o` from each region
    /// (ofcore's `obstacle_flow`, eq (10)-(12) with eq (28)'s derotation), each in the slot
    /// [`ObstacleSlots`] gives it; past the slots an obstacle is ignored.
    fn obstacles_of(
        &mut self,
        report: &FrameReport,
        interval_s: f64,
        omega_body_rad_s: &Vec3,
        attitude: &Attitude,
    ) -> [Option<ObstacleMeasurement>; SLOTS] {
        let mut out = [None; SLOTS];
        let f_px = self.cfg.camera.f_px as f32;
        for o in &report.obstacles {
            let Ok(m) = obstacle_from_region(
                &o.region,
                interval_s as f32,
                omega_body_rad_s,
                attitude,
                f_px,
            ) else {
                continue;
            };
            let dir_ned = attitude.body_to_ned(&m.bearing_body).cast::<f64>();
            let slot = self
                .slots
                .slot_of(o.id, &dir_ned)
                .and_then(|k| self.obstacle_slots.get(k));
            if let Some(s) = slot.and_then(|i| out.get_mut(*i)) {
                *s = Some(m);
            }
        }
        out
    }

    fn measurements(&mut self) -> (Measurements, Option<Duration>) {
        let mut m = Measurements::none();
        if let Some((_, att, rates)) = self.vehicle.attitude {
            m.attitude = Some(att);
            m.omega_body_rad_s = Some(rates);
        }
        // The last frame's obstacles hold until the next frame, while frames come.
        let fresh = self
            .last_frame_s
            .is_some_and(|t| self.now_s() - t <= self.cfg.safety.frame_timeout_s);
        if fresh {
            m.obstacles = self.obstacles;
        }
        let now_us = self.autopilot_now_us();
        let Some(p) = self.pending.take() else {
            return (m, None);
        };
        let age_s = now_us.map_or(0.0, |n| n.saturating_sub(p.exposure_us) as f32 * 1e-6);
        m.flow = p.flow;
        m.flow_age_s = age_s;
        m.target_bearing_body = p.target_body;
        m.target_age_s = age_s;
        m.height_m = p.height_m;
        (m, Some(p.arrival))
    }

    /// A step that flies the target's flow in the ground flow's place (over the pad) flies a
    /// measured flow: the failed estimates before it were not flown blind, the watchdog's
    /// reason, and their count restarts.
    fn count_flown_through(&mut self, out: &ofcore::controller::Output) {
        if out.status.flow_from_target {
            self.failed_estimates = 0;
        }
    }

    fn inputs(&self) -> Inputs {
        let now_s = self.now_s();
        let since = |t: Option<f64>| t.map_or(f64::INFINITY, |t| now_s - t);
        Inputs {
            now_s,
            armed: self.vehicle.armed,
            offboard: self.vehicle.offboard,
            since_heartbeat_s: since(self.vehicle.heartbeat_s),
            since_imu_s: since(self.vehicle.attitude_s),
            since_frame_s: since(self.last_frame_s),
            failed_estimates: self.failed_estimates,
            altitude_m: self.vehicle.local.map(|(p, _)| f64::from(-p.z)),
            speed_m_s: self.vehicle.local.map(|(_, v)| f64::from(v.norm())),
        }
    }

    /// SET_ATTITUDE_TARGET of `sp`, stamped on the autopilot's clock.
    fn send_setpoint(&mut self, sp: &setpoint::Setpoint) {
        let time_boot_ms = self.autopilot_now_us().map_or(0, |t| (t / 1000) as u32);
        let target = (self.cfg.link.target_system, self.cfg.link.target_component);
        self.send(&link::attitude_target(
            time_boot_ms,
            sp.q_wxyz,
            sp.thrust,
            target,
        ));
    }

    /// One controller step.
    fn control(&mut self, dt_s: f64) {
        self.report.steps += 1;
        let (m, arrival) = self.measurements();
        let age_ms = arrival.map(|_| f64::from(m.flow_age_s) * 1e3);
        if let Some(a) = arrival {
            self.awaiting_setpoint.push(a);
        }
        let x = self.inputs();
        let (state, action) = safety::step(self.state, &self.cfg.safety, &x);
        // A watchdog's hover is ofcore's: flow braking, or without flow its climb then level
        // hover, or without attitude the level hover at hover thrust.
        let mode = match action {
            Action::Hover => Mode::Hover,
            _ if self.obstacle_slots.is_empty() => Mode::Tracking,
            _ => Mode::TrackingWithAvoidance,
        };
        if state == State::Active && matches!(self.state, State::Standby | State::Handback) {
            // Engaged: the controller starts from what the vehicle flies from now on (its
            // delay history and integrators saw the autopilot's own flight until here).
            self.ctrl.reset();
        }
        let out = self.ctrl.update(&m, mode, dt_s as f32);
        self.count_flown_through(&out);
        if state.name() != self.state.name() {
            let cause = match state {
                State::Hover { cause, .. } => format!(" ({cause})"),
                _ => String::new(),
            };
            self.report
                .transitions
                .push((x.now_s, format!("{}{cause}", state.name())));
        }
        self.state = state;
        if action == Action::Prime {
            // PX4's priming stream: the vehicle's own attitude at hover thrust.
            self.awaiting_setpoint.clear();
            let sp = self.vehicle.attitude.map(|(_, att, _)| setpoint::Setpoint {
                q_wxyz: att.wxyz(),
                thrust: self.cfg.thrust.hover_normalized as f32,
            });
            if let Some(sp) = sp {
                self.send_setpoint(&sp);
                self.report.primes += 1;
            }
            self.log
                .step(&StepRow::of(x.now_s, state.name(), &out, sp, age_ms));
            return;
        }
        if matches!(action, Action::Nothing | Action::Land) {
            // The controller flies on (its state stays warm) but nothing goes out; a frame's
            // latency is only counted for one that reached a setpoint.
            self.awaiting_setpoint.clear();
            if action == Action::Land {
                self.report.land_requests += 1;
                let target = (self.cfg.link.target_system, self.cfg.link.target_component);
                self.send(&link::land(target));
            }
            self.log
                .step(&StepRow::of(x.now_s, state.name(), &out, None, age_ms));
            return;
        }
        let (sp, finite) = setpoint::setpoint(
            &out.attitude_sp_rad,
            f64::from(out.thrust_n),
            &self.cfg.thrust,
        );
        self.report.non_finite += u64::from(!finite);
        self.send_setpoint(&sp);
        self.report.setpoints += 1;
        let sent = self.clock.now();
        for a in self.awaiting_setpoint.drain(..) {
            self.report
                .latencies_ms
                .push(sent.saturating_sub(a).as_secs_f64() * 1e3);
        }
        self.log
            .step(&StepRow::of(x.now_s, state.name(), &out, Some(sp), age_ms));
    }
}

/// The autopilot's message as an input (what the log keeps and the runtime flies on).
fn input_of(msg: &MavMessage) -> Option<Input<'static>> {
    let v = |x: f32, y: f32, z: f32| [x, y, z];
    Some(match msg {
        MavMessage::HEARTBEAT(hb) => Input::Heartbeat {
            armed: hb
                .base_mode
                .contains(mavlink::dialects::common::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
            offboard: link::flies_offboard(hb),
            custom_mode: hb.custom_mode,
        },
        MavMessage::ATTITUDE_QUATERNION(a) => Input::Attitude {
            time_boot_ms: a.time_boot_ms,
            q_wxyz: [a.q1, a.q2, a.q3, a.q4],
            rates_rad_s: v(a.rollspeed, a.pitchspeed, a.yawspeed),
        },
        MavMessage::HIGHRES_IMU(i) => Input::Imu {
            time_us: i.time_usec,
            gyro_rad_s: v(i.xgyro, i.ygyro, i.zgyro),
        },
        // ArduPilot's and older stacks' IMU: mrad/s, stamped in ms.
        MavMessage::SCALED_IMU(i) => Input::Imu {
            time_us: u64::from(i.time_boot_ms) * 1000,
            gyro_rad_s: v(
                f32::from(i.xgyro) * 1e-3,
                f32::from(i.ygyro) * 1e-3,
                f32::from(i.zgyro) * 1e-3,
            ),
        },
        MavMessage::LOCAL_POSITION_NED(p) => Input::LocalPosition {
            position_ned_m: v(p.x, p.y, p.z),
            velocity_ned_m_s: v(p.vx, p.vy, p.vz),
        },
        _ => return None,
    })
}

/// A configuration built or changed in code (its fields are public) is checked as a file is:
/// out of range, a rate of 1e-300 Hz overflowed the loop's period.
fn check(cfg: &RuntimeConfig) -> Result<(), StartError> {
    cfg.check()
        .map_err(|(key, reason)| StartError(format!("invalid configuration: {key}: {reason}")))
}

/// The flow measurement of a frame: its estimate with the IMU of its interval, or missing.
fn flow_sample(
    flow: Option<&offrame::FlowReport>,
    imu: Option<crate::imu_buffer::IntervalImu>,
    interval_s: f64,
) -> FlowSample {
    match (flow, imu) {
        (Some(r), Some(imu)) => FlowSample::Affine {
            displacement: AffineDisplacement {
                a: r.displacement.a,
                b_px: r.displacement.b_px,
            },
            frame_dt_s: interval_s as f32,
            quality: r.quality,
            frame_imu: Some(FrameImu {
                omega_body_rad_s: imu.mean_omega_body_rad_s,
                attitude: imu.attitude,
            }),
        },
        _ => FlowSample::Missing,
    }
}

/// The link thread: every message into a bounded queue (a full queue drops, never blocks).
fn spawn_receiver(conn: Conn, stop: Arc<AtomicBool>, tx: SyncSender<Message>) {
    std::thread::spawn(move || {
        while !stop.load(Ordering::Relaxed) {
            match conn.recv() {
                Ok(m) => match tx.try_send(m) {
                    Ok(()) | Err(TrySendError::Full(_)) => {}
                    Err(TrySendError::Disconnected(_)) => return,
                },
                Err(_) => std::thread::sleep(Duration::from_millis(1)),
            }
        }
    });
}

/// The target's bearing (body frame, unit) in the frame of `report`, and the height from the
/// pad's apparent size with the frame's `attitude` (ofcore's `marker_height`), m.
fn target_of(
    report: &FrameReport,
    f_px: f64,
    attitude: Option<&Attitude>,
) -> (Option<Vec3>, Option<f32>) {
    let Some(t) = report.target else {
        return (None, None);
    };
    let p = Vec3::new(t.pixel.0 as f32, t.pixel.1 as f32, f_px as f32).normalize();
    let h = attitude.and_then(|a| height_from_marker_scale(t.px_per_m as f32, f_px as f32, &p, a));
    (Some(p), h)
}
