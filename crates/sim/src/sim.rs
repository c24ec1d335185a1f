//! The closed loop of the paper's Fig. 3, one flat loop:
//!
//! ```text
//! every camera frame:      flow sample (if frame based), target detection  -> latency queues
//! every controller step:   IMU -> latency queue; measurements -> ofcore Controller (f32, the
//!                          firmware's code) -> thrust, attitude setpoint, torque (eq (22), (23))
//! every physics step:      RK4 of the rigid body (eq (1)); touchdown, collision, divergence
//! ```

use crate::render::{GrayImage, Renderer, Texture};
use crate::scenario::{Scenario, VehicleModel, CAPACITY};
use crate::sensors::{
    Detector, FlowOut, FlowSensor, FlowSensorMode, FrameEstimator, Imu, ImuSample, TargetSighting,
};
use crate::vehicle::{ActuatorCommand, RigidBody, VehicleState, V3};
use crate::world::{Wind, SKID_HEIGHT_M};
use nalgebra::UnitQuaternion;
use ofcore::controller::{Controller, FlowSample, FrameImu, Measurements, Mode};
use ofcore::obstacle_avoidance::ObstacleMeasurement;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExitStatus {
    /// The skids touched the ground.
    Landed,
    /// The target left the camera's field of view.
    TargetLeftView,
    /// The vehicle hit an obstacle.
    Collision,
    /// The time limit passed.
    Timeout,
    /// The state became non-finite, flew away or turned over.
    Diverged,
}

/// What a run writes in its JSON summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Exit status.
    pub exit: ExitStatus,
    /// Why, in words.
    pub exit_reason: String,
    /// Flight time, s.
    pub flight_time_s: f64,
    /// Speed at touchdown, m/s (landed only).
    pub impact_speed_m_s: Option<f64>,
    /// Horizontal distance from the target at touchdown, m (landed only).
    pub landing_error_m: Option<f64>,
    /// Smallest distance from the centre of mass to an obstacle point, m.
    pub min_obstacle_distance_m: Option<f64>,
    /// Smallest clearance to an obstacle's surface (distance minus its radius), m.
    pub min_obstacle_clearance_m: Option<f64>,
    /// Time spent inside influence spheres, s.
    pub time_inside_influence_s: f64,
    /// Entries into influence spheres.
    pub influence_entries: u32,
    /// Exits from influence spheres.
    pub influence_exits: u32,
    /// Largest tilt, rad.
    pub max_tilt_rad: f64,
    /// Largest speed, m/s.
    pub max_speed_m_s: f64,
    /// Controller steps spent in a fallback law.
    pub fallback_steps: u64,
    /// Measurements the controller refused as invalid.
    pub rejected_measurements: u64,
}

/// One logged sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogRow {
    /// Time, s.
    pub t_s: f64,
    /// Position, NED, m.
    pub pos_ned_m: V3,
    /// Velocity, NED, m/s.
    pub vel_ned_m_s: V3,
    /// Attitude (roll, pitch, yaw), rad.
    pub rpy_rad: V3,
    /// Attitude setpoint (roll, pitch, yaw), rad.
    pub rpy_sp_rad: V3,
    /// Body rates, rad/s.
    pub omega_body_rad_s: V3,
    /// Thrust (actuator), N.
    pub thrust_n: f64,
    /// True flow `-v/d`, NED, 1/s.
    pub w_true_ned_1_s: V3,
    /// The flow the controller used (filtered, less the bias estimate), NED, 1/s.
    pub w_used_ned_1_s: V3,
    /// The latest raw `w*` of eq (28) before the filter, NED, 1/s (frame-based flow only).
    pub w_raw_ned_1_s: Option<V3>,
    /// `gamma` of obstacle slot 0.
    pub gamma0: Option<f64>,
    /// Target pixel, from the principal point.
    pub target_px: Option<(f64, f64)>,
    /// The flow-bias estimate the controller subtracted, NED, 1/s.
    pub flow_bias_ned_1_s: V3,
}

struct Delay<T> {
    latency_s: f64,
    queue: VecDeque<(f64, T)>,
}

impl<T: Copy> Delay<T> {
    fn new(latency_s: f64) -> Self {
        Self {
            latency_s,
            queue: VecDeque::new(),
        }
    }

    fn push(&mut self, t_s: f64, x: T) {
        self.queue.push_back((t_s + self.latency_s, x));
    }

    /// The newest sample available at `t_s`, dropping older ones.
    fn pop_latest(&mut self, t_s: f64) -> Option<T> {
        let mut out = None;
        while let Some((t, x)) = self.queue.front().copied() {
            if t <= t_s + 1e-12 {
                out = Some(x);
                self.queue.pop_front();
            } else {
                break;
            }
        }
        out
    }
}

fn f32v(v: &V3) -> ofcore::Vec3 {
    ofcore::Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

fn f64v(v: &ofcore::Vec3) -> V3 {
    V3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

fn rpy(q: &UnitQuaternion<f64>) -> V3 {
    let (r, p, y) = q.euler_angles();
    V3::new(r, p, y)
}

/// Fly `scenario` once. `log`, when given, receives a row every `sim.log_every_s`. A scenario
/// whose flow sensor is `vision` is refused here: use [`run_with_vision`].
pub fn run(scenario: &Scenario, log: Option<&mut Vec<LogRow>>) -> Summary {
    if matches!(scenario.flow, FlowSensorMode::Vision { .. }) {
        return refused(
            scenario,
            "flow mode `vision` needs an image estimator: fly it with `ofvision fly`",
        );
    }
    run_inner(scenario, log, None)
}

/// Fly `scenario` with vision in the loop: every camera frame's section is rendered and
/// `estimator` measures `A|b` between consecutive frames.
pub fn run_with_vision(
    scenario: &Scenario,
    log: Option<&mut Vec<LogRow>>,
    estimator: &mut dyn FrameEstimator,
) -> Summary {
    run_inner(scenario, log, Some(estimator))
}

fn run_inner(
    scenario: &Scenario,
    mut log: Option<&mut Vec<LogRow>>,
    mut estimator: Option<&mut dyn FrameEstimator>,
) -> Summary {
    let sc = scenario;
    let g = sc.sim.gravity_m_s2;
    let dt = sc.sim.dt_s;
    let body = RigidBody::new(sc.vehicle, g);
    // validate() has built these parameters once already; a failure here is a bug.
    let params = match sc.controller_params() {
        Ok(p) => p,
        Err((k, r)) => return refused(sc, &format!("{k}: {r}")),
    };
    let mut ctrl = match Controller::<CAPACITY>::new(params) {
        Ok(c) => c,
        Err(e) => return refused(sc, &e.to_string()),
    };
    let mode: Mode = sc.controller.mode.into();
    let mut imu = Imu::new(sc.imu, sc.seed);
    let mut flow = FlowSensor::new(sc.flow.clone(), sc.camera, sc.seed);
    let mut renderer = match (&sc.flow, estimator.is_some()) {
        (FlowSensorMode::Vision { pixel_noise, .. }, true) => {
            let spheres = crate::scenario::obstacle_spheres(&sc.obstacles);
            Some(Renderer::new(
                sc.camera,
                Texture::procedural(sc.seed),
                spheres,
                *pixel_noise,
                sc.seed,
            ))
        }
        _ => None,
    };
    // The last frame rendered, and its step: after a lost frame the next pair spans two frame
    // intervals, and eq (28) must be given that interval.
    let mut prev_frame: Option<(GrayImage, usize)> = None;
    let mut faults = FaultState::new(sc);
    let mut detector = Detector::new(sc.detection, sc.camera, sc.seed);
    let mut wind = Wind::new(sc.wind, sc.seed);
    let target = V3::from(sc.target.position_ned_m);
    let spheres = match sc.influence_spheres() {
        Ok(s) => s,
        Err((k, r)) => return refused(sc, &format!("{k}: {r}")),
    };
    let obstacles: Vec<V3> = spheres.iter().map(|(s, _)| f64v(&s.center_ned_m)).collect();
    let influence: Vec<f64> = spheres.iter().map(|(s, _)| f64::from(s.radius_m)).collect();

    let mut state = VehicleState::hovering(V3::from(sc.initial.position_ned_m), &sc.vehicle, g);
    state.vel_ned_m_s = V3::from(sc.initial.velocity_ned_m_s);
    let [r0, p0, y0] = sc.initial.attitude_rpy_rad;
    state.q_body_to_ned = UnitQuaternion::from_euler_angles(r0, p0, y0);

    let ctrl_every = sc.controller_every();
    let cam_every = sc.camera_every();
    let dt_ctrl = dt * ctrl_every as f64;
    let dt_frame = dt * cam_every as f64;
    let log_every = ((sc.sim.log_every_s / dt).round() as usize).max(1);
    let mut imu_q: Delay<ImuSample> = Delay::new(sc.latency.imu_s);
    // Each flow sample with the IMU of its frames (when `latency.flow_frame_imu`).
    let mut flow_q: Delay<(FlowOut, Option<FrameImu>)> = Delay::new(sc.latency.flow_s);
    let mut last_imu: Option<ImuSample> = None;
    let mut frame_rates = RateMean::default();
    let mut target_q: Delay<Option<TargetSighting>> = Delay::new(sc.latency.target_s);

    let mut cmd = ActuatorCommand {
        thrust_n: state.thrust_n,
        torque_body_nm: V3::zeros(),
    };
    let mut last_out = None;
    let mut last_w_raw: Option<V3> = None;
    let mut last_target_px = None;
    let mut summary = Summary::new(
        sc,
        ExitStatus::Timeout,
        format!("no touchdown within {} s", sc.sim.t_max_s),
        sc.sim.t_max_s,
    );
    let mut inside = vec![false; obstacles.len()];
    let steps = (sc.sim.t_max_s / dt).ceil() as u64;
    let mut meas = Measurements::<CAPACITY>::none();

    for k in 0..steps {
        let t = k as f64 * dt;
        let k = k as usize;
        // The IMU, before the camera: a frame taken this step carries this step's IMU.
        let ctrl_now = k.is_multiple_of(ctrl_every);
        let mut imu_now = None;
        if ctrl_now {
            imu_q.push(t, imu.sample(&state));
            imu_now = imu_q.pop_latest(t);
            if let Some(s) = imu_now {
                last_imu = Some(s);
                frame_rates.add(s.omega_body_rad_s);
            }
        }
        let frame_imu = |omega: Option<V3>| {
            sc.latency
                .flow_frame_imu
                .then(|| {
                    last_imu.and_then(|s| {
                        omega.map(|w| FrameImu {
                            omega_body_rad_s: f32v(&w),
                            attitude: s.attitude,
                        })
                    })
                })
                .flatten()
        };
        // Camera frame: flow and target detection.
        let frame_now = k.is_multiple_of(cam_every);
        let frame_lost = frame_now && faults.frame_lost();
        if frame_now {
            if frame_lost {
                // A lost frame: nothing measured (vision keeps its previous frame).
            } else if let (Some(r), Some(est)) = (renderer.as_mut(), estimator.as_deref_mut()) {
                let frame = r.render(&state.q_body_to_ned, &state.pos_ned_m);
                if let Some((prev, k_prev)) = &prev_frame {
                    let (d, quality) = est
                        .estimate_frames(prev, &frame)
                        .unwrap_or((ofcore::affine_flow::AffineDisplacement::identity(), 0));
                    let interval_s = dt * (k - k_prev) as f64;
                    // The rates averaged over the pair's interval (the rotation between the two
                    // frames is their integral).
                    let imu = frame_imu(frame_rates.mean());
                    flow_q.push(
                        t,
                        (
                            faults.flow(t, FlowOut::Affine(d, interval_s, quality), sc.camera.f_px),
                            imu,
                        ),
                    );
                }
                prev_frame = Some((frame, k));
                frame_rates.restart();
            } else if flow.frame_based() {
                // The noisy sensor forms its sample from this instant's rates: its IMU is this
                // instant's.
                let sample = flow.sample(&state, dt_frame);
                let imu = frame_imu(last_imu.map(|s| s.omega_body_rad_s));
                flow_q.push(t, (faults.flow(t, sample, sc.camera.f_px), imu));
            }
            let sighting = detector.target(&state, &target);
            if sighting.is_none() && sc.sim.stop_when_target_leaves_view {
                summary.exit = ExitStatus::TargetLeftView;
                summary.exit_reason = format!("target left the field of view at t = {t:.2} s");
                summary.flight_time_s = t;
                break;
            }
            if !frame_lost {
                target_q.push(t, sighting.filter(|_| !faults.target_dropped()));
            }
        }
        // Controller step.
        if ctrl_now {
            wind.step(dt_ctrl);
            if !flow.frame_based() {
                let sample = flow.sample(&state, dt_ctrl);
                flow_q.push(t, (faults.flow(t, sample, sc.camera.f_px), None));
            }
            meas.attitude = imu_now.map(|s| s.attitude);
            meas.omega_body_rad_s = imu_now.map(|s| f32v(&s.omega_body_rad_s));
            let (flow_now, flow_imu) = match flow_q.pop_latest(t) {
                Some((f, imu)) => (Some(f), imu),
                None => (None, None),
            };
            meas.flow = match flow_now {
                None => FlowSample::Missing,
                Some(FlowOut::Ned(w)) => FlowSample::Ned {
                    w_ned_1_s: f32v(&w),
                    quality: 255,
                },
                Some(FlowOut::Affine(d, frame_dt_s, quality)) => {
                    // The log's raw flow: eq (28) with the IMU the controller uses.
                    let derotation = flow_imu
                        .map(|f| (f.omega_body_rad_s, f.attitude))
                        .or_else(|| imu_now.map(|s| (f32v(&s.omega_body_rad_s), s.attitude)));
                    if let Some((omega, attitude)) = derotation {
                        last_w_raw = ofcore::affine_flow::flow_from_affine(
                            &d,
                            frame_dt_s as f32,
                            &omega,
                            &attitude,
                            &ctrl.params().affine,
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
            };
            meas.target_bearing_body = match target_q.pop_latest(t) {
                Some(Some(s)) => {
                    last_target_px = Some(s.pixel);
                    Some(f32v(&s.bearing_body))
                }
                _ => None,
            };
            for (slot, o) in meas.obstacles.iter_mut().zip(obstacles.iter()) {
                let range = sc.faults.obstacle_detection_range_m;
                *slot = if range > 0.0 && (o - state.pos_ned_m).norm() > range {
                    None
                } else {
                    let (bearing, w) = detector.obstacle(&state, o);
                    Some(ObstacleMeasurement {
                        bearing_body: f32v(&bearing),
                        w_ned_1_s: f32v(&w),
                    })
                };
            }
            meas.height_m = Some(state.height_m() as f32);
            let out = ctrl.update(&meas, mode, dt_ctrl as f32);
            if out.status.fallback != ofcore::controller::Fallback::None {
                summary.fallback_steps += 1;
            }
            summary.rejected_measurements += u64::from(out.status.rejected);
            cmd = ActuatorCommand {
                thrust_n: f64::from(out.thrust_n),
                torque_body_nm: f64v(&out.torque_body_nm),
            };
            if sc.vehicle_model == VehicleModel::IdealAttitude {
                let sp = out.attitude_sp_rad;
                state.q_body_to_ned = UnitQuaternion::from_euler_angles(
                    f64::from(sp.x),
                    f64::from(sp.y),
                    f64::from(sp.z),
                );
                state.omega_body_rad_s = V3::zeros();
                state.thrust_n = f64::from(out.thrust_n);
            }
            last_out = Some(out);
        }
        if let (Some(log), true) = (log.as_deref_mut(), k.is_multiple_of(log_every)) {
            if let Some(out) = &last_out {
                log.push(LogRow {
                    t_s: t,
                    pos_ned_m: state.pos_ned_m,
                    vel_ned_m_s: state.vel_ned_m_s,
                    rpy_rad: rpy(&state.q_body_to_ned),
                    rpy_sp_rad: f64v(&out.attitude_sp_rad),
                    omega_body_rad_s: state.omega_body_rad_s,
                    thrust_n: state.thrust_n,
                    w_true_ned_1_s: -state.vel_ned_m_s / state.height_m(),
                    w_used_ned_1_s: f64v(&out.w_ned_1_s),
                    w_raw_ned_1_s: last_w_raw,
                    gamma0: ctrl.obstacles().gamma(0).map(f64::from),
                    target_px: last_target_px,
                    flow_bias_ned_1_s: f64v(&out.status.flow_bias_ned_1_s),
                });
            }
        }

        // Physics.
        let mut step_cmd = cmd;
        if sc.vehicle_model == VehicleModel::IdealAttitude {
            step_cmd.torque_body_nm = V3::zeros();
        }
        let prev = state;
        state = body.step(&state, &step_cmd, &wind.velocity_ned_m_s(), dt);
        if sc.vehicle_model == VehicleModel::IdealAttitude {
            state.q_body_to_ned = prev.q_body_to_ned;
            state.omega_body_rad_s = V3::zeros();
            state.thrust_n = step_cmd.thrust_n.clamp(0.0, sc.vehicle.max_thrust_n);
        }
        let t_next = t + dt;

        // Bookkeeping and exits.
        let tilt = (state.q_body_to_ned * V3::z()).z.clamp(-1.0, 1.0).acos();
        summary.max_tilt_rad = summary.max_tilt_rad.max(tilt);
        summary.max_speed_m_s = summary.max_speed_m_s.max(state.vel_ned_m_s.norm());
        for (i, o) in obstacles.iter().enumerate() {
            let d = (state.pos_ned_m - o).norm();
            summary.min_obstacle_distance_m =
                Some(summary.min_obstacle_distance_m.map_or(d, |m: f64| m.min(d)));
            let now = d <= influence[i];
            if now {
                summary.time_inside_influence_s += dt;
            }
            if now && !inside[i] {
                summary.influence_entries += 1;
            }
            if !now && inside[i] {
                summary.influence_exits += 1;
            }
            inside[i] = now;
        }
        for o in &sc.obstacles {
            let c = (state.pos_ned_m - o.center()).norm() - o.collision_radius_m;
            summary.min_obstacle_clearance_m = Some(
                summary
                    .min_obstacle_clearance_m
                    .map_or(c, |m: f64| m.min(c)),
            );
            if c <= 0.0 {
                summary.exit = ExitStatus::Collision;
                summary.exit_reason = format!(
                    "hit the obstacle at {:?} at t = {t_next:.2} s",
                    o.position_ned_m
                );
                summary.flight_time_s = t_next;
                return summary;
            }
        }
        let finite = state
            .pos_ned_m
            .iter()
            .chain(state.vel_ned_m_s.iter())
            .all(|x| x.is_finite());
        if !finite || state.pos_ned_m.norm() > 1e4 || tilt > std::f64::consts::FRAC_PI_2 {
            summary.exit = ExitStatus::Diverged;
            summary.exit_reason = format!(
                "diverged at t = {t_next:.2} s (finite {finite}, |xi| {:.0} m, tilt {:.2} rad)",
                state.pos_ned_m.norm(),
                tilt
            );
            summary.flight_time_s = t_next;
            return summary;
        }
        if state.height_m() <= SKID_HEIGHT_M {
            let (h0, h1) = (prev.height_m(), state.height_m());
            let frac = ((h0 - SKID_HEIGHT_M) / (h0 - h1)).clamp(0.0, 1.0);
            let v = prev.vel_ned_m_s + (state.vel_ned_m_s - prev.vel_ned_m_s) * frac;
            let x = prev.pos_ned_m + (state.pos_ned_m - prev.pos_ned_m) * frac;
            let err = x - target;
            summary.exit = ExitStatus::Landed;
            summary.flight_time_s = t + dt * frac;
            summary.impact_speed_m_s = Some(v.norm());
            summary.landing_error_m = Some((err.x * err.x + err.y * err.y).sqrt());
            summary.exit_reason = format!(
                "landed at t = {:.2} s, impact {:.3} m/s, {:.2} m from the target",
                summary.flight_time_s,
                v.norm(),
                (err.x * err.x + err.y * err.y).sqrt()
            );
            return summary;
        }
    }
    summary
}

/// The fault draws of a run (stream `Faults` of the scenario's seed).
struct FaultState {
    faults: crate::scenario::Faults,
    rng: rand_chacha::ChaCha8Rng,
    last_flow: Option<FlowOut>,
}

impl FaultState {
    fn new(sc: &Scenario) -> Self {
        Self {
            faults: sc.faults,
            rng: crate::sensors::rng(sc.seed, crate::sensors::Stream::Faults),
            last_flow: None,
        }
    }

    fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && rand::Rng::random::<f64>(&mut self.rng) < p
    }

    fn frame_lost(&mut self) -> bool {
        let p = self.faults.frame_drop_rate;
        self.chance(p)
    }

    fn target_dropped(&mut self) -> bool {
        let p = self.faults.target_dropout_rate;
        self.chance(p)
    }

    fn cauchy(&mut self) -> f64 {
        let u: f64 = rand::Rng::random(&mut self.rng);
        (std::f64::consts::PI * (u - 0.5)).tan()
    }

    /// Outliers, then a stuck sensor.
    fn flow(&mut self, t_s: f64, sample: FlowOut, f_px: f64) -> FlowOut {
        let f = self.faults;
        if f.flow_stuck_after_s >= 0.0 && t_s >= f.flow_stuck_after_s {
            if let Some(last) = self.last_flow {
                return last;
            }
        }
        let mut out = sample;
        if self.chance(f.flow_outlier_rate) {
            let s = f.flow_outlier_scale_1_s;
            out = match out {
                FlowOut::Ned(w) => {
                    FlowOut::Ned(w + V3::new(self.cauchy(), self.cauchy(), self.cauchy()) * s)
                }
                FlowOut::Affine(mut d, dt, q) => {
                    d.b_px.x += (self.cauchy() * s * f_px * dt) as f32;
                    d.b_px.y += (self.cauchy() * s * f_px * dt) as f32;
                    FlowOut::Affine(d, dt, q)
                }
            };
        }
        self.last_flow = Some(out);
        out
    }
}

/// The mean of the IMU rates over a frame interval, by the trapezoid rule over the samples from
/// the one at the earlier frame to the one at the later.
#[derive(Debug, Default, Clone, Copy)]
struct RateMean {
    first: Option<V3>,
    last: Option<V3>,
    sum: V3,
    n: u32,
}

impl RateMean {
    fn add(&mut self, omega: V3) {
        if self.first.is_none() {
            self.first = Some(omega);
        } else {
            self.sum += omega;
            self.n += 1;
        }
        self.last = Some(omega);
    }

    /// The mean since the last restart (the last sample alone if there is only one).
    fn mean(&self) -> Option<V3> {
        match (self.first, self.last) {
            (Some(first), Some(last)) if self.n > 0 => {
                Some((first * 0.5 + self.sum - last * 0.5) / f64::from(self.n))
            }
            (_, last) => last,
        }
    }

    /// A new interval, from the last sample.
    fn restart(&mut self) {
        *self = Self {
            first: self.last,
            last: self.last,
            sum: V3::zeros(),
            n: 0,
        };
    }
}

fn refused(sc: &Scenario, why: &str) -> Summary {
    Summary::refused(sc, why)
}

impl Summary {
    /// A run that was not flown: `exit_reason` is `refused: ` and why (its exit status is
    /// [`ExitStatus::Diverged`], so that no campaign counts it as a success).
    pub fn refused(sc: &Scenario, why: &str) -> Self {
        Self::new(sc, ExitStatus::Diverged, format!("refused: {why}"), 0.0)
    }

    /// A summary with nothing measured yet.
    fn new(sc: &Scenario, exit: ExitStatus, exit_reason: String, flight_time_s: f64) -> Self {
        Self {
            scenario: sc.name.clone(),
            seed: sc.seed,
            exit,
            exit_reason,
            flight_time_s,
            impact_speed_m_s: None,
            landing_error_m: None,
            min_obstacle_distance_m: None,
            min_obstacle_clearance_m: None,
            time_inside_influence_s: 0.0,
            influence_entries: 0,
            influence_exits: 0,
            max_tilt_rad: 0.0,
            max_speed_m_s: 0.0,
            fallback_steps: 0,
            rejected_measurements: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_mean_is_the_trapezoid_over_the_frame_interval() {
        let mut m = RateMean::default();
        assert_eq!(m.mean(), None);
        m.add(V3::new(1.0, 0.0, 0.0));
        // One sample: itself.
        assert_eq!(m.mean(), Some(V3::new(1.0, 0.0, 0.0)));
        m.restart();
        // From the sample at the earlier frame, (1, 0, 0), to the one at the later in four
        // steps: x a ramp 1..5, whose trapezoid mean is exact (3); y 0, -2, -3, -4, -5 and z 0,
        // 0.5, ...: the end samples count half.
        for w in [2.0, 3.0, 4.0, 5.0] {
            m.add(V3::new(w, -w, 0.5));
        }
        let mean = m.mean().unwrap();
        let expected = V3::new(3.0, (-14.0 + 2.5) / 4.0, (2.0 - 0.25) / 4.0);
        assert!((mean - expected).norm() < 1e-12, "{mean:?}");
        // The next interval starts from the last sample.
        m.restart();
        m.add(V3::new(7.0, -7.0, 0.5));
        let mean = m.mean().unwrap();
        assert!((mean - V3::new(6.0, -6.0, 0.5)).norm() < 1e-12, "{mean:?}");
    }
}
