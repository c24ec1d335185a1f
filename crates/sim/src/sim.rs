//! The closed loop of the paper's Fig. 3, in stages, each physics step:
//!
//! ```text
//! sense    every controller step: the IMU -> its latency queue
//! camera   every camera frame:    the flow sample (frame based), the target detection -> queues
//! control  every controller step: measurements -> ofcore Controller (f32, the firmware's code)
//!                                 -> thrust, attitude setpoint, torque (eq (22), (23))
//! record   every log period:      a log row
//! step     every physics step:    the vehicle model (RK4 of eq (1), or the ideal attitude)
//! measure  every physics step:    tilt, speed, influence spheres ([`crate::metrics`])
//! exit     every physics step:    collision, divergence, touchdown ([`crate::exits`])
//! ```
//!
//! The order within a step is part of the model (a frame taken at a step carries that step's
//! IMU) and of its reproducibility: every random stream is drawn in the same order, so the same
//! seed gives the same run, bit for bit.

use crate::exits::Exit;
use crate::faults::FaultState;
use crate::frames::{Frames, Truth, VisionRow};
use crate::metrics::{Metrics, SAFE_IMPACT_M_S};
use crate::render::{obstacle_spheres, LandingPad, Renderer, Texture};
use crate::rng::{gauss, rng, Stream};
use crate::scenario::{Scenario, CAPACITY};
use crate::sensors::{
    Detector, FlowOut, FlowSensor, FlowSensorMode, FrameVision, Imu, ImuSample, Source,
    TargetSighting,
};
use crate::sitl::{ExternalPilot, PilotCommand, PilotInput};
use crate::timing::{Delay, RateMean};
use crate::vehicle::{ActuatorCommand, Vehicle, VehicleState, V3};
use crate::world::{Wind, SKID_HEIGHT_M};
use nalgebra::UnitQuaternion;
use ofcore::controller::{Controller, FlowSample, FrameImu, Measurements, Mode, Output};
use ofcore::obstacle_avoidance::ObstacleMeasurement;
use rand_chacha::ChaCha8Rng;

pub use crate::exits::ExitStatus;
pub use crate::log::LogRow;
pub use crate::metrics::Summary;

/// Fly `scenario` once. `log`, when given, receives a row every `sim.log_every_s`. A scenario
/// that measures something from rendered frames (`[flow] mode = "vision"`, `[sensing]` target or
/// obstacles `vision`) is refused here: use [`run_with_vision`].
pub fn run(scenario: &Scenario, log: Option<&mut Vec<LogRow>>) -> Summary {
    if scenario.needs_vision() {
        return Summary::refused(
            scenario,
            "vision sensing needs a vision layer: fly it with `ofvision fly`",
        );
    }
    fly(scenario, log, None, None, None)
}

/// Fly `scenario` with vision in the loop: every camera frame is rendered as `vision` asks and
/// measured by it ([`crate::sensors::vision`]). `log` receives a row every `sim.log_every_s`,
/// `vision_log` one every frame.
pub fn run_with_vision<'a>(
    scenario: &'a Scenario,
    log: Option<&mut Vec<LogRow>>,
    vision_log: Option<&mut Vec<VisionRow>>,
    vision: &'a mut dyn FrameVision,
) -> Summary {
    fly(scenario, log, vision_log, Some(vision), None)
}

/// Fly `scenario` with an autopilot outside the simulator ([`crate::sitl`]): each controller
/// step `pilot` gets the IMU and the true state and answers with the thrust and attitude
/// setpoint the vehicle flies; the frames go to `vision` (which may ship them to the pilot's
/// companion computer). The simulator's own controller does not fly; the log's rows are not
/// recorded (the pilot logs).
pub fn run_sitl<'a>(
    scenario: &'a Scenario,
    vision: Option<&'a mut dyn FrameVision>,
    pilot: &'a mut dyn ExternalPilot,
) -> Summary {
    fly(scenario, None, None, vision, Some(pilot))
}

fn fly<'a>(
    sc: &'a Scenario,
    log: Option<&mut Vec<LogRow>>,
    vision_log: Option<&mut Vec<VisionRow>>,
    vision: Option<&'a mut dyn FrameVision>,
    pilot: Option<&'a mut dyn ExternalPilot>,
) -> Summary {
    let mut flight = match Flight::new(sc, vision) {
        Ok(f) => f,
        Err(why) => return Summary::refused(sc, &why),
    };
    flight.pilot = pilot;
    let mut summary = flight.fly(log);
    if let Some(frames) = flight.frames.as_mut() {
        summary.vision = Some(frames.finish());
        if let Some(v) = vision_log {
            v.append(&mut frames.rows);
        }
    }
    summary
}

impl Flight<'_> {
    /// The stages, step by step, to an exit or the time limit.
    fn fly(&mut self, mut log: Option<&mut Vec<LogRow>>) -> Summary {
        let steps = (self.sc.sim.t_max_s / self.dt).ceil() as u64;
        for k in 0..steps {
            let t = k as f64 * self.dt;
            let k = k as usize;
            let ctrl_now = k.is_multiple_of(self.ctrl_every);
            // The IMU, before the camera: a frame taken this step carries this step's IMU.
            let imu_now = if ctrl_now { self.sense(t) } else { None };
            if k.is_multiple_of(self.cam_every) {
                if let Some(exit) = self.camera_frame(k, t) {
                    return self.summary.clone().finish(exit);
                }
            }
            if ctrl_now {
                if self.pilot.is_some() {
                    self.piloted(t, imu_now);
                } else {
                    self.control(t, imu_now);
                }
            }
            if let (Some(log), true) = (log.as_deref_mut(), k.is_multiple_of(self.log_every)) {
                self.record(t, log);
            }
            if let Some(exit) = self.step(t) {
                return self.summary.clone().finish(exit);
            }
        }
        self.summary.clone()
    }
}

/// Everything a run holds.
struct Flight<'a> {
    sc: &'a Scenario,
    dt: f64,
    ctrl_every: usize,
    cam_every: usize,
    log_every: usize,
    vehicle: Vehicle,
    state: VehicleState,
    ctrl: Controller<CAPACITY>,
    mode: Mode,
    imu: Imu,
    flow: FlowSensor,
    /// Vision in the loop (when something is measured from frames).
    frames: Option<Frames<'a>>,
    /// What the frames are judged against.
    truth: Truth,
    faults: FaultState,
    detector: Detector,
    wind: Wind,
    target: V3,
    /// The influence spheres' centres (the obstacle points the controller measures).
    obstacle_points: Vec<V3>,
    imu_q: Delay<ImuSample>,
    /// Each flow sample with the IMU of its frames (when `latency.flow_frame_imu`).
    flow_q: Delay<(FlowOut, Option<FrameImu>)>,
    target_q: Delay<Option<TargetSighting>>,
    /// The draws of the frames' delay jitter.
    jitter_rng: ChaCha8Rng,
    /// This frame's jitter, s.
    frame_jitter_s: f64,
    last_imu: Option<ImuSample>,
    frame_rates: RateMean,
    cmd: ActuatorCommand,
    meas: Measurements<CAPACITY>,
    last_out: Option<Output>,
    last_w_raw: Option<V3>,
    last_target_px: Option<(f64, f64)>,
    metrics: Metrics,
    summary: Summary,
    /// An autopilot outside the simulator, flying instead of the controller.
    pilot: Option<&'a mut dyn ExternalPilot>,
}

impl<'a> Flight<'a> {
    /// The run's state at `t = 0`; the error says why the scenario cannot fly (its checks
    /// passed, so this is a bug).
    fn new(sc: &'a Scenario, vision: Option<&'a mut dyn FrameVision>) -> Result<Self, String> {
        // A scenario built in code has not been through `Scenario::load`'s checks: a `dt_s`
        // of 0 looped for ever, a NaN start flew.
        sc.validate().map_err(|e| match e.key {
            Some(key) => format!("invalid scenario: `{key}`: {}", e.kind),
            None => format!("invalid scenario: {}", e.kind),
        })?;
        let g = sc.sim.gravity_m_s2;
        let params = sc.controller_params().map_err(|e| e.to_string())?;
        let ctrl = Controller::<CAPACITY>::new(params).map_err(|e| e.to_string())?;
        let spheres = sc.influence_spheres().map_err(|e| e.to_string())?;
        let spheres: Vec<(V3, f64)> = spheres
            .iter()
            .map(|(s, _)| (s.center_ned_m.cast::<f64>(), f64::from(s.radius_m)))
            .collect();
        let mut state = VehicleState::hovering(V3::from(sc.initial.position_ned_m), &sc.vehicle, g);
        state.vel_ned_m_s = V3::from(sc.initial.velocity_ned_m_s);
        let [r0, p0, y0] = sc.initial.attitude_rpy_rad;
        state.q_body_to_ned = UnitQuaternion::from_euler_angles(r0, p0, y0);
        let dt = sc.sim.dt_s;
        Ok(Self {
            sc,
            dt,
            ctrl_every: sc.controller_every(),
            cam_every: sc.camera_every(),
            log_every: ((sc.sim.log_every_s / dt).round() as usize).max(1),
            vehicle: Vehicle::new(sc.vehicle_model, sc.vehicle, g),
            cmd: ActuatorCommand {
                thrust_n: state.thrust_n,
                torque_body_nm: V3::zeros(),
            },
            state,
            ctrl,
            mode: sc.controller.mode,
            imu: Imu::new(sc.imu, sc.seed),
            flow: FlowSensor::new(sc.flow.clone(), sc.camera, sc.seed),
            frames: frames(sc, vision),
            truth: Truth {
                target_ned_m: V3::from(sc.target.position_ned_m),
                obstacles: sc
                    .obstacles
                    .iter()
                    .map(|o| (o.center(), o.collision_radius_m))
                    .collect(),
                min_target_confidence: sc.sensing.min_target_confidence,
            },
            faults: FaultState::new(sc.faults, sc.seed),
            detector: Detector::new(sc.detection, sc.camera, sc.seed),
            wind: Wind::new(sc.wind, sc.seed),
            target: V3::from(sc.target.position_ned_m),
            obstacle_points: spheres.iter().map(|(c, _)| *c).collect(),
            imu_q: Delay::new(sc.latency.imu_s),
            flow_q: Delay::new(sc.latency.flow_s).dropping_after(sc.latency.drop_late_s),
            target_q: Delay::new(sc.latency.target_s).dropping_after(sc.latency.drop_late_s),
            jitter_rng: rng(sc.seed, Stream::Latency),
            frame_jitter_s: 0.0,
            last_imu: None,
            frame_rates: RateMean::default(),
            meas: Measurements::none(),
            last_out: None,
            last_w_raw: None,
            last_target_px: None,
            metrics: Metrics::new(spheres),
            summary: Summary::new(sc),
            pilot: None,
        })
    }

    /// The frame IMU of a sample formed with the rates `omega` (when `latency.flow_frame_imu`).
    fn frame_imu(&self, omega: Option<V3>) -> Option<FrameImu> {
        let imu = self.last_imu.filter(|_| self.sc.latency.flow_frame_imu)?;
        omega.map(|w| FrameImu {
            omega_body_rad_s: f32v(&w),
            attitude: imu.attitude,
        })
    }

    /// A frame's delay jitter, s (none drawn without jitter).
    fn draw_jitter(&mut self) -> f64 {
        let sigma = self.sc.latency.jitter_s;
        if sigma > 0.0 {
            sigma * gauss(&mut self.jitter_rng)
        } else {
            0.0
        }
    }

    /// The IMU of this controller step, through its latency.
    fn sense(&mut self, t: f64) -> Option<ImuSample> {
        self.imu_q.push(t, self.imu.sample(&self.state));
        let imu_now = self.imu_q.pop_latest(t).map(|(_, s)| s);
        if let Some(s) = imu_now {
            self.last_imu = Some(s);
            self.frame_rates.add(s.omega_body_rad_s);
        }
        imu_now
    }

    /// A camera frame: the flow sample (rendered and estimated, or the noisy sensor's) and the
    /// target (found in the frame, or the true geometry's). The exit when the target left the
    /// view and the scenario stops then.
    fn camera_frame(&mut self, k: usize, t: f64) -> Option<Exit> {
        let f_px = self.sc.camera.f_px;
        self.frame_jitter_s = self.draw_jitter();
        let frame_lost = self.faults.frame_lost();
        self.exposure_step();
        let from_frames = if frame_lost {
            // A lost frame: nothing measured (vision keeps its previous frame).
            None
        } else {
            self.vision_frame(k, t)
        };
        if !frame_lost && self.frames.is_none() && self.flow.frame_based() {
            // The noisy sensor forms its sample from this instant's rates: its IMU is this
            // instant's.
            let dt_frame = self.dt * self.cam_every as f64;
            let sample = self.flow.sample(&self.state, dt_frame);
            let imu = self.frame_imu(self.last_imu.map(|s| s.omega_body_rad_s));
            let sample = self.faults.flow(t, sample, f_px);
            self.flow_q
                .push_jittered(t, self.frame_jitter_s, (sample, imu));
        }
        let (sighting, in_view) = if self.sc.sensing.target == Source::Vision {
            let p = self
                .state
                .q_body_to_ned
                .inverse_transform_vector(&(self.target - self.state.pos_ned_m));
            (from_frames.flatten(), self.sc.camera.project(&p).is_some())
        } else {
            let s = self.detector.target(&self.state, &self.target);
            (s, s.is_some())
        };
        if !in_view && self.sc.sim.stop_when_target_leaves_view {
            return Some(Exit::target_left_view(t));
        }
        if !frame_lost {
            // A dropout is drawn only for a target in view.
            let seen = sighting.filter(|_| !self.faults.target_dropped());
            self.target_q.push_jittered(t, self.frame_jitter_s, seen);
        }
        None
    }

    /// An exposure step of the camera at this frame ([`crate::faults::Faults::exposure_step_rate`],
    /// drawn at every frame, lost or not): the renderer's gain from now on.
    fn exposure_step(&mut self) {
        let Some(gain) = self.faults.exposure_step() else {
            return;
        };
        if let Some(frames) = self.frames.as_mut() {
            // The gain is within [1/4, 4] (the faults' checks): never refused.
            let _ = frames.renderer.set_exposure_gain(gain as f32);
        }
    }

    /// Vision in the loop's frame: render and measure, queue the flow sample; the target found
    /// (when the target is sensed from the frames).
    fn vision_frame(&mut self, k: usize, t: f64) -> Option<Option<TargetSighting>> {
        let omega = self
            .frame_rates
            .mean()
            .or(self.last_imu.map(|s| s.omega_body_rad_s))
            .unwrap_or_else(V3::zeros);
        let out = self
            .frames
            .as_mut()?
            .frame(k, self.dt, &self.state, omega, &self.truth);
        if let Some((d, quality, interval_s)) = out.flow {
            // The rates averaged over the pair's interval (the rotation between the two frames
            // is their integral).
            let imu = self.frame_imu(self.frame_rates.mean());
            let sample = self.faults.flow(
                t,
                FlowOut::Affine(d, interval_s, quality),
                self.sc.camera.f_px,
            );
            self.flow_q
                .push_jittered(t, self.frame_jitter_s, (sample, imu));
        }
        self.frame_rates.restart();
        out.target
    }

    /// The controller step: measurements in, the actuator command out.
    fn control(&mut self, t: f64, imu_now: Option<ImuSample>) {
        let dt_ctrl = self.dt * self.ctrl_every as f64;
        self.wind.step(dt_ctrl);
        self.measure(t, dt_ctrl, imu_now);
        let out = self.ctrl.update(&self.meas, self.mode, dt_ctrl as f32);
        if out.status.fallback != ofcore::controller::Fallback::None {
            self.summary.fallback_steps += 1;
        }
        self.summary.rejected_measurements += u64::from(out.status.rejected);
        self.cmd = ActuatorCommand {
            thrust_n: f64::from(out.thrust_n),
            torque_body_nm: f64v(&out.torque_body_nm),
        };
        // ofcore promises a finite command; should one ever not be, the vehicle flies none
        // (its actuators take zero) and the fault is counted, not hidden.
        if !(self.cmd.thrust_n.is_finite() && self.cmd.torque_body_nm.iter().all(|x| x.is_finite()))
        {
            self.summary.non_finite_commands += 1;
        }
        self.vehicle
            .on_command(&mut self.state, &self.cmd, &f64v(&out.attitude_sp_rad));
        self.last_out = Some(out);
    }

    /// This step's measurements into `self.meas`, as the controller gets them: the flow (a
    /// non-frame sensor samples now), the target, the obstacles, the IMU and the height.
    fn measure(&mut self, t: f64, dt_ctrl: f64, imu_now: Option<ImuSample>) {
        if !self.flow.frame_based() {
            let sample = self.flow.sample(&self.state, dt_ctrl);
            let sample = self.faults.flow(t, sample, self.sc.camera.f_px);
            let jitter_s = self.draw_jitter();
            self.flow_q.push_jittered(t, jitter_s, (sample, None));
        }
        self.meas.attitude = imu_now.map(|s| s.attitude);
        self.meas.omega_body_rad_s = imu_now.map(|s| f32v(&s.omega_body_rad_s));
        self.meas.flow = self.flow_measurement(t, imu_now);
        let sighting = match self.target_q.pop_latest(t) {
            Some((exposure_s, Some(s))) => {
                self.last_target_px = Some(s.pixel);
                self.meas.target_age_s = (t - exposure_s) as f32;
                Some(s)
            }
            _ => None,
        };
        self.meas.target_bearing_body = sighting.map(|s| f32v(&s.bearing_body));
        self.measure_obstacles();
        self.meas.height_m = if self.mode == Mode::ConstantFlow {
            // The constant-flow mode's height sensor (the paper's vertical hold).
            Some(self.state.height_m() as f32)
        } else {
            // The pad's, when it is seen in the frames.
            sighting.and_then(|s| self.pad_height_m(&s, imu_now.as_ref()))
        };
    }

    /// The height from the pad's apparent size, with the measured attitude
    /// ([`ofcore::marker_height`]).
    fn pad_height_m(&self, s: &TargetSighting, imu: Option<&ImuSample>) -> Option<f32> {
        ofcore::marker_height::height_from_marker_scale(
            s.px_per_m? as f32,
            self.sc.camera.f_px as f32,
            &f32v(&s.bearing_body),
            &imu?.attitude,
        )
    }

    /// The external pilot's step: the IMU and the true state out, its setpoint flown through
    /// eq (23) with the scenario's attitude gains (the autopilot's attitude controller).
    fn piloted(&mut self, t: f64, imu_now: Option<ImuSample>) {
        let dt_ctrl = self.dt * self.ctrl_every as f64;
        self.wind.step(dt_ctrl);
        let wants = self
            .pilot
            .as_deref()
            .is_some_and(|p| p.wants_measurements());
        if wants {
            self.measure(t, dt_ctrl, imu_now);
        }
        let input = PilotInput {
            t_s: t,
            imu: imu_now,
            pos_ned_m: self.state.pos_ned_m,
            vel_ned_m_s: self.state.vel_ned_m_s,
            measurements: wants.then_some(self.meas),
        };
        let Some(pilot) = self.pilot.as_deref_mut() else {
            return;
        };
        let PilotCommand {
            thrust_n,
            attitude_sp_rad,
        } = pilot.step(&input);
        let (r, p, y) = self.state.q_body_to_ned.euler_angles();
        let torque = ofcore::attitude_loop::attitude_torque_body(
            &self.ctrl.params().attitude_gains,
            &f32v(&attitude_sp_rad),
            &f32v(&V3::new(r, p, y)),
            &f32v(&self.state.omega_body_rad_s),
        );
        self.cmd = ActuatorCommand {
            thrust_n,
            torque_body_nm: f64v(&torque),
        };
        self.vehicle
            .on_command(&mut self.state, &self.cmd, &attitude_sp_rad);
    }

    /// The flow sample due now, and for the log the raw `w*` of eq (28) with the IMU the
    /// controller derotates it with.
    fn flow_measurement(&mut self, t: f64, imu_now: Option<ImuSample>) -> FlowSample {
        let Some((exposure_s, (flow, flow_imu))) = self.flow_q.pop_latest(t) else {
            return FlowSample::Missing;
        };
        self.meas.flow_age_s = (t - exposure_s) as f32;
        match flow {
            FlowOut::Ned(w) => FlowSample::Ned {
                w_ned_1_s: f32v(&w),
                quality: 255,
            },
            FlowOut::Affine(d, frame_dt_s, quality) => {
                let derotation = flow_imu
                    .map(|f| (f.omega_body_rad_s, f.attitude))
                    .or_else(|| imu_now.map(|s| (f32v(&s.omega_body_rad_s), s.attitude)));
                if let Some((omega, attitude)) = derotation {
                    self.last_w_raw = ofcore::affine_flow::flow_from_affine(
                        &d,
                        frame_dt_s as f32,
                        &omega,
                        &attitude,
                        &self.ctrl.params().affine,
                    )
                    .ok()
                    .map(|w| f64v(&w));
                }
                FlowSample::Affine {
                    displacement: d,
                    frame_dt_s: frame_dt_s as f32,
                    quality,
                    frame_imu: flow_imu,
                }
            }
        }
    }

    /// Each obstacle point's bearing and flow (beyond the detection range: none); from the
    /// frames, the last frame's.
    fn measure_obstacles(&mut self) {
        if self.sc.sensing.obstacles == Source::Vision {
            if let Some(f) = &self.frames {
                self.meas.obstacles = f.obstacles;
            }
            return;
        }
        let range = self.sc.faults.obstacle_detection_range_m;
        for (slot, o) in self
            .meas
            .obstacles
            .iter_mut()
            .zip(self.obstacle_points.iter())
        {
            *slot = if range > 0.0 && (o - self.state.pos_ned_m).norm() > range {
                None
            } else {
                let (bearing, w) = self.detector.obstacle(&self.state, o);
                Some(ObstacleMeasurement {
                    bearing_body: f32v(&bearing),
                    w_ned_1_s: f32v(&w),
                })
            };
        }
    }

    /// A log row (once the controller has run).
    fn record(&self, t: f64, log: &mut Vec<LogRow>) {
        let Some(out) = &self.last_out else {
            return;
        };
        let s = &self.state;
        let (r, p, y) = s.q_body_to_ned.euler_angles();
        log.push(LogRow {
            t_s: t,
            pos_ned_m: s.pos_ned_m,
            vel_ned_m_s: s.vel_ned_m_s,
            rpy_rad: V3::new(r, p, y),
            rpy_sp_rad: f64v(&out.attitude_sp_rad),
            omega_body_rad_s: s.omega_body_rad_s,
            thrust_n: s.thrust_n,
            w_true_ned_1_s: -s.vel_ned_m_s / s.height_m(),
            w_used_ned_1_s: f64v(&out.w_ned_1_s),
            w_raw_ned_1_s: self.last_w_raw,
            gamma0: self.ctrl.obstacles().gamma(0).map(f64::from),
            target_px: self.last_target_px,
            flow_bias_ned_1_s: f64v(&out.status.flow_bias_ned_1_s),
            obstacle_dirs_ned: std::array::from_fn(|i| {
                self.ctrl.obstacles().direction_ned(i).map(|d| f64v(&d))
            }),
        });
    }

    /// The physics step from `t`, its measures, and the exit it ends in, if any.
    fn step(&mut self, t: f64) -> Option<Exit> {
        let prev = self.state;
        self.state = self
            .vehicle
            .step(&prev, &self.cmd, &self.wind.velocity_ned_m_s(), self.dt);
        let tilt = self
            .metrics
            .observe(&mut self.summary, &self.state, self.dt);
        self.exit(&prev, t, t + self.dt, tilt)
    }

    /// A collision, a divergence or a touchdown after the step from `prev` (at `t`) to
    /// `t_next`.
    fn exit(&mut self, prev: &VehicleState, t: f64, t_next: f64, tilt: f64) -> Option<Exit> {
        let s = &self.state;
        for o in &self.sc.obstacles {
            let c = (s.pos_ned_m - o.center()).norm() - o.collision_radius_m;
            let m = &mut self.summary.min_obstacle_clearance_m;
            *m = Some(m.map_or(c, |m: f64| m.min(c)));
            if c <= 0.0 {
                return Some(Exit::collision(&o.position_ned_m, t_next));
            }
        }
        let finite = s
            .pos_ned_m
            .iter()
            .chain(s.vel_ned_m_s.iter())
            .all(|x| x.is_finite());
        if !finite || s.pos_ned_m.norm() > 1e4 || tilt > std::f64::consts::FRAC_PI_2 {
            return Some(Exit::diverged(t_next, finite, s.pos_ned_m.norm(), tilt));
        }
        if s.height_m() > SKID_HEIGHT_M {
            return None;
        }
        let (h0, h1) = (prev.height_m(), s.height_m());
        let frac = ((h0 - SKID_HEIGHT_M) / (h0 - h1)).clamp(0.0, 1.0);
        let v = prev.vel_ned_m_s + (s.vel_ned_m_s - prev.vel_ned_m_s) * frac;
        let x = prev.pos_ned_m + (s.pos_ned_m - prev.pos_ned_m) * frac;
        let err = x - self.target;
        let error_m = (err.x * err.x + err.y * err.y).sqrt();
        Some(Exit::touchdown(
            t + self.dt * frac,
            &v,
            error_m,
            SAFE_IMPACT_M_S,
        ))
    }
}

/// Vision in the loop for a scenario that measures something from frames, given a vision layer.
fn frames<'a>(sc: &Scenario, vision: Option<&'a mut dyn FrameVision>) -> Option<Frames<'a>> {
    let vision = vision.filter(|_| sc.needs_vision())?;
    let pixel_noise = match &sc.flow {
        FlowSensorMode::Vision { pixel_noise, .. } => *pixel_noise,
        _ => crate::sensors::flow::DEFAULT_PIXEL_NOISE,
    };
    let renderer = Renderer::new(
        sc.camera,
        Texture::procedural(sc.seed),
        obstacle_spheres(&sc.obstacles),
        pixel_noise,
        sc.seed,
    )
    .with_mode(sc.sensing.render)
    .with_pad(LandingPad::new(
        sc.pad(),
        V3::from(sc.target.position_ned_m),
    ));
    Some(Frames::new(sc, renderer, vision))
}

fn f32v(v: &V3) -> ofcore::Vec3 {
    v.cast::<f32>()
}

fn f64v(v: &ofcore::Vec3) -> V3 {
    v.cast::<f64>()
}
