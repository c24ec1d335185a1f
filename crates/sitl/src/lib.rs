//! # ofsitl: the simulator as the autopilot
//!
//! The simulated RMAX ([`ofsim`]) flown by a MAVLink autopilot of ours ([`autopilot`]: PX4's
//! Hold, Offboard and Land modes) that a companion-computer runtime (`ofrt`) talks to as it
//! would to PX4: [`mav`] speaks MAVLink on two UDP endpoints (the companion's and the ground
//! station's), [`frame_stream`] streams the rendered frames over TCP. The simulation runs in
//! real time (or `speed` times it): the autopilot's clock is the simulation time.
//!
//! Fault injection for the runtime's watchdogs: the frames stop, the IMU stops, the link drops
//! (everything the autopilot sends stops), each from a given time.
//!
//! [`run_lockstep`] flies the same autopilot with a [`Companion`] stepped in lockstep instead:
//! no network and no wall clock, the messages and frames handed over at each controller step,
//! so that a runtime on a manual clock (`ofrt::Runtime::scripted`) flies the same flight bit for
//! bit on any machine, as fast as it can.

pub mod autopilot;
pub mod companion;
pub mod frame_stream;
pub mod mav;

use autopilot::{Autopilot, AutopilotParams, FlightMode};
use frame_stream::{FrameStreamer, Outbox};
use mav::Endpoint;
use mavlink::dialects::common::MavMessage;
use offrame::wire::WireFrame;
use ofsim::metrics::Summary;
use ofsim::scenario::Scenario;
use ofsim::sitl::{ExternalPilot, PilotCommand, PilotInput};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// After the mode leaves Offboard the autopilot sends its heartbeat at once; setpoints that
/// arrive within this time were on their way before the runtime could know, s (a heartbeat's
/// one-way trip and one controller step of 10 ms, with margin).
pub const HANDOVER_GRACE_S: f64 = 0.05;

/// Where the SITL listens, and its faults.
#[derive(Debug, Clone, PartialEq)]
pub struct SitlOptions {
    /// The companion computer's endpoint (`udpin:127.0.0.1:14540`).
    pub companion_url: String,
    /// The ground station's endpoint (`udpin:127.0.0.1:14550`).
    pub gcs_url: String,
    /// The frame stream's TCP address (`127.0.0.1:5600`).
    pub frames_addr: String,
    /// Simulated seconds per wall second. 1: real time.
    pub speed: f64,
    /// The normalised thrust of hover. Ours: 0.5.
    pub hover_normalized: f64,
    /// Frames stop from this simulation time, s.
    pub frames_stop_at_s: Option<f64>,
    /// The IMU messages stop from this time, s.
    pub imu_stop_at_s: Option<f64>,
    /// Everything the autopilot sends stops from this time, s (a lost link).
    pub link_drop_at_s: Option<f64>,
    /// The ground station switches to Hold at this time, s (a mode change mid-flight).
    pub hold_at_s: Option<f64>,
    /// Start in Offboard (no ground station needed).
    pub start_offboard: bool,
    /// Refuse the switch to Offboard unless setpoints are arriving, as PX4 does
    /// ([`autopilot::AutopilotParams::offboard_needs_stream`]).
    pub px4_offboard_check: bool,
}

impl Default for SitlOptions {
    fn default() -> Self {
        Self {
            companion_url: "udpin:127.0.0.1:14540".into(),
            gcs_url: "udpin:127.0.0.1:14550".into(),
            frames_addr: "127.0.0.1:5600".into(),
            speed: 1.0,
            hover_normalized: 0.5,
            frames_stop_at_s: None,
            imu_stop_at_s: None,
            link_drop_at_s: None,
            hold_at_s: None,
            start_offboard: false,
            px4_offboard_check: false,
        }
    }
}

/// What the SITL saw besides the flight's summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SitlReport {
    /// SET_ATTITUDE_TARGET received in Offboard.
    pub setpoints_in_offboard: u64,
    /// SET_ATTITUDE_TARGET received outside Offboard, later than [`HANDOVER_GRACE_S`] after
    /// leaving it (the companion must send none).
    pub setpoints_outside_offboard: u64,
    /// Of them, those before Offboard was first entered (a PX4 priming stream).
    pub setpoints_before_offboard: u64,
    /// Simulation time of the first setpoint in Offboard, s.
    pub first_setpoint_s: Option<f64>,
    /// The mode changes: time (s) and the mode.
    pub modes: Vec<(f64, String)>,
    /// Frames streamed and dropped.
    pub frames_sent: u64,
    /// Frames dropped before they could be sent.
    pub frames_dropped: u64,
    /// Mean time drawing a whole frame, ms.
    pub render_ms: f64,
    /// The longest, ms.
    pub render_max_ms: f64,
    /// The vehicle's position at the last controller step, NED, m (at touchdown, where the
    /// flight ended on the ground).
    pub last_position_ned_m: [f64; 3],
    /// Wall time since the SITL started when the first fault took effect, s (a slow machine's
    /// simulation lags real time: the runtime's watchdogs are judged against this); in
    /// lockstep the simulation's time (the companion's clock).
    pub fault_wall_s: Option<f64>,
}

impl SitlReport {
    /// As JSON.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "setpoints_in_offboard": self.setpoints_in_offboard,
            "setpoints_outside_offboard": self.setpoints_outside_offboard,
            "setpoints_before_offboard": self.setpoints_before_offboard,
            "first_setpoint_s": self.first_setpoint_s,
            "modes": self.modes,
            "frames_sent": self.frames_sent,
            "frames_dropped": self.frames_dropped,
            "render_ms": self.render_ms,
            "render_max_ms": self.render_max_ms,
            "last_position_ned_m": self.last_position_ned_m,
            "fault_wall_s": self.fault_wall_s,
        })
    }
}

/// A companion computer stepped in lockstep with the simulation ([`run_lockstep`]).
pub trait Companion {
    /// The simulation is at `t_s` (the autopilot's clock, s): the messages the autopilot sent
    /// since the last step and the newest frame exposed since, in; the companion's messages
    /// out, which the autopilot reads at its next step (one controller step of latency, as a
    /// link has some).
    fn step(
        &mut self,
        t_s: f64,
        from_autopilot: Vec<MavMessage>,
        frame: Option<WireFrame>,
    ) -> Vec<MavMessage>;
}

struct Pilot<'a> {
    /// In lockstep: the companion; in real time, none.
    lockstep: Option<&'a mut dyn Companion>,
    /// The frames drawn, released at each step once its IMU is out.
    frames: Arc<Outbox>,
    opts: SitlOptions,
    ap: Autopilot,
    companion: Endpoint,
    gcs: Endpoint,
    wall0: Instant,
    next_heartbeat_s: f64,
    next_position_s: f64,
    left_offboard_s: f64,
    report: SitlReport,
}

impl Pilot<'_> {
    fn pace(&self, t_s: f64) {
        if self.lockstep.is_some() {
            return;
        }
        let due = Duration::try_from_secs_f64((t_s / self.opts.speed).max(0.0)).ok();
        if let Some(wait) = due.and_then(|d| d.checked_sub(self.wall0.elapsed())) {
            std::thread::sleep(wait);
        }
    }

    /// The mode changed at `t_s`: tell both links at once, and note it.
    fn mode_changed(&mut self, t_s: f64) {
        self.report.modes.push((t_s, format!("{:?}", self.ap.mode)));
        if self.ap.mode != FlightMode::Offboard {
            self.left_offboard_s = t_s;
        }
        if !self.link_down(t_s) {
            let hb = mav::heartbeat(&self.ap);
            self.companion.send(&hb);
            self.gcs.send(&hb);
        }
    }

    fn link_down(&self, t_s: f64) -> bool {
        self.opts.link_drop_at_s.is_some_and(|t| t_s >= t)
    }

    fn receive(&mut self, t_s: f64) {
        let mode = self.ap.mode;
        let companion = self.companion.drain();
        let gcs = self.gcs.drain();
        if self.link_down(t_s) {
            // A lost link: what the companion sends is lost too.
            return;
        }
        for (from_gcs, m) in companion
            .into_iter()
            .map(|m| (false, m))
            .chain(gcs.into_iter().map(|m| (true, m)))
        {
            if matches!(
                m,
                mavlink::dialects::common::MavMessage::SET_ATTITUDE_TARGET(_)
            ) {
                if self.ap.mode == FlightMode::Offboard {
                    self.report.setpoints_in_offboard += 1;
                    self.report.first_setpoint_s.get_or_insert(t_s);
                } else if t_s - self.left_offboard_s > HANDOVER_GRACE_S {
                    self.report.setpoints_outside_offboard += 1;
                    if self.report.first_setpoint_s.is_none() {
                        self.report.setpoints_before_offboard += 1;
                    }
                }
            }
            if let Some(reply) = mav::handle(&mut self.ap, &m, t_s) {
                if from_gcs {
                    self.gcs.send(&reply)
                } else {
                    self.companion.send(&reply)
                }
            }
        }
        if self.opts.hold_at_s.is_some_and(|h| t_s >= h) && self.ap.mode == FlightMode::Offboard {
            self.opts.hold_at_s = None;
            self.ap.set_mode(FlightMode::Hold, t_s);
        }
        if self.ap.mode != mode {
            self.mode_changed(t_s);
        }
    }

    fn transmit(&mut self, x: &PilotInput) {
        if self.link_down(x.t_s) {
            return;
        }
        if x.t_s >= self.next_heartbeat_s {
            let hb = mav::heartbeat(&self.ap);
            self.companion.send(&hb);
            self.gcs.send(&hb);
            self.next_heartbeat_s += 1.0;
        }
        if !self.opts.imu_stop_at_s.is_some_and(|t| x.t_s >= t) {
            for m in mav::imu_messages(x) {
                self.companion.send(&m);
            }
        }
        if x.t_s >= self.next_position_s {
            self.companion.send(&mav::local_position(x));
            self.next_position_s += 0.1;
        }
    }

    /// In lockstep, the companion's turn: what the autopilot sent and the newest frame to it,
    /// its messages back to the autopilot's endpoint.
    fn companion_turn(&mut self, t_s: f64) {
        let Some(companion) = self.lockstep.as_mut() else {
            return;
        };
        let sent = self.companion.take_sent();
        let frame = self.frames.take();
        let replies = companion.step(t_s, sent, frame);
        self.companion.deliver(replies);
    }

    /// When the first fault took effect: wall time in real time, the simulation's in lockstep
    /// (the companion's clock).
    fn fault_time_s(&self, t_s: f64) -> f64 {
        if self.lockstep.is_some() {
            t_s
        } else {
            self.wall0.elapsed().as_secs_f64()
        }
    }
}

impl ExternalPilot for Pilot<'_> {
    fn step(&mut self, x: &PilotInput) -> PilotCommand {
        self.report.last_position_ned_m = x.pos_ned_m.into();
        self.pace(x.t_s);
        let o = &self.opts;
        let fault = [
            o.frames_stop_at_s,
            o.imu_stop_at_s,
            o.link_drop_at_s,
            o.hold_at_s,
        ]
        .iter()
        .flatten()
        .any(|t| x.t_s >= *t);
        if fault && self.report.fault_wall_s.is_none() {
            self.report.fault_wall_s = Some(self.fault_time_s(x.t_s));
        }
        self.receive(x.t_s);
        self.transmit(x);
        // The frame drawn at this instant (or since the last step) follows its IMU out.
        self.frames.release();
        self.companion_turn(x.t_s);
        let mode = self.ap.mode;
        let c = self.ap.command(x);
        if self.ap.mode != mode {
            // Offboard lost its setpoints: the autopilot's own failsafe.
            self.report
                .modes
                .push((x.t_s, format!("{:?}", self.ap.mode)));
        }
        c
    }
}

/// Why the SITL could not start.
#[derive(Debug)]
pub struct SitlError(pub String);

impl std::fmt::Display for SitlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SitlError {}

/// Fly `sc` as the autopilot of a companion computer, to its end (touchdown, a failure, or
/// its time limit).
pub fn run(sc: &Scenario, opts: &SitlOptions) -> Result<(Summary, SitlReport), SitlError> {
    check(sc)?;
    let stop = Arc::new(AtomicBool::new(false));
    let mut streamer = FrameStreamer::listen(&opts.frames_addr, stop.clone())
        .map_err(|e| SitlError(format!("frame stream {}: {e}", opts.frames_addr)))?;
    let open = |url: &str| Endpoint::open(url).map_err(|e| SitlError(format!("{url}: {e}")));
    let endpoints = (open(&opts.companion_url)?, open(&opts.gcs_url)?);
    let result = fly(sc, opts, &mut streamer, endpoints, None);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    Ok(result)
}

/// Fly `sc` with `companion` in lockstep (module doc): no network, no wall clock (the
/// `*_url` and `frames_addr` options unused, `speed` ignored; no ground station, so
/// `start_offboard` is how Offboard is entered unless the companion commands it). The frames
/// come whole, as the stream carries them.
pub fn run_lockstep(
    sc: &Scenario,
    opts: &SitlOptions,
    companion: &mut dyn Companion,
) -> Result<(Summary, SitlReport), SitlError> {
    check(sc)?;
    let mut streamer = FrameStreamer::to_outbox();
    let endpoints = (Endpoint::lockstep(), Endpoint::none());
    Ok(fly(sc, opts, &mut streamer, endpoints, Some(companion)))
}

fn check(sc: &Scenario) -> Result<(), SitlError> {
    if sc.needs_vision() {
        return Ok(());
    }
    Err(SitlError(format!(
        "{}: a SITL scenario renders frames: its flow or target must be `vision`",
        sc.name
    )))
}

/// The flight, to its end, through `streamer` and the (companion, ground station) endpoints.
fn fly(
    sc: &Scenario,
    opts: &SitlOptions,
    streamer: &mut FrameStreamer,
    (companion, gcs): (Endpoint, Endpoint),
    lockstep: Option<&mut dyn Companion>,
) -> (Summary, SitlReport) {
    streamer.stop_at_s = opts.frames_stop_at_s;
    let outbox: Arc<Outbox> = streamer.outbox();
    let mut ap = Autopilot::new(AutopilotParams {
        mass_kg: sc.vehicle.mass_kg,
        gravity_m_s2: sc.sim.gravity_m_s2,
        hover_normalized: opts.hover_normalized,
        offboard_loss_s: 0.5,
        land_speed_m_s: 0.5,
        offboard_needs_stream: opts.px4_offboard_check,
    });
    if opts.start_offboard {
        ap.set_mode(FlightMode::Offboard, 0.0);
    }
    let mut pilot = Pilot {
        lockstep,
        frames: outbox.clone(),
        opts: opts.clone(),
        ap,
        companion,
        gcs,
        wall0: Instant::now(),
        next_heartbeat_s: 0.0,
        next_position_s: 0.0,
        left_offboard_s: f64::NEG_INFINITY,
        report: SitlReport::default(),
    };
    let summary = ofsim::sim::run_sitl(sc, Some(streamer), &mut pilot);
    let mut report = pilot.report;
    report.frames_sent = outbox.sent.load(std::sync::atomic::Ordering::Relaxed);
    report.frames_dropped = outbox.dropped.load(std::sync::atomic::Ordering::Relaxed);
    report.render_ms = 1e3 * streamer.render_s / streamer.rendered.max(1) as f64;
    report.render_max_ms = 1e3 * streamer.render_max_s;
    (summary, report)
}
