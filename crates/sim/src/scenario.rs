//! Scenarios: TOML files (`data/scenarios/*.toml`), strictly parsed (unknown keys refused),
//! validated, and turned into ofcore's controller parameters. Errors name the file, the key
//! and the reason.

use crate::params::VehicleParams;
use crate::sensors::{CameraParams, DetectionParams, FlowSensorMode, ImuParams};
use crate::vehicle::V3;
use crate::world::{Obstacle, WindParams, SKID_HEIGHT_M};
use ofcore::command_mapping::Inversion;
use ofcore::controller::{ControllerParams, IntegralGain, Mode};
use ofcore::obstacle_avoidance::{
    check_influence_spheres, InfluenceSphere, MergePolicy, ObstacleParams,
};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// Obstacle slots of the simulated controller (ofcore's default capacity).
pub const CAPACITY: usize = ofcore::obstacle_avoidance::DEFAULT_OBSTACLE_CAPACITY;

/// A scenario error: where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The file (or `<inline>`).
    pub file: String,
    /// The key, dotted, when known.
    pub key: Option<String>,
    /// Why.
    pub reason: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.key {
            Some(k) => write!(f, "{}: `{k}`: {}", self.file, self.reason),
            None => write!(f, "{}: {}", self.file, self.reason),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Initial state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// `xi(0)`, NED, m.
    pub position_ned_m: [f64; 3],
    /// `v(0)`, NED, m/s.
    #[serde(default)]
    pub velocity_ned_m_s: [f64; 3],
    /// Attitude `(roll, pitch, yaw)`, rad.
    #[serde(default)]
    pub attitude_rpy_rad: [f64; 3],
}

/// The target (on the ground).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// NED, m; `z` must be 0.
    pub position_ned_m: [f64; 3],
}

/// The control mode, as written in a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ModeSpec {
    /// Eq (9).
    #[default]
    Tracking,
    /// Eq (13)/(18).
    TrackingWithAvoidance,
    /// Eq (29).
    ConstantFlow,
    /// Flow braking.
    Hover,
}

impl From<ModeSpec> for Mode {
    fn from(m: ModeSpec) -> Self {
        match m {
            ModeSpec::Tracking => Mode::Tracking,
            ModeSpec::TrackingWithAvoidance => Mode::TrackingWithAvoidance,
            ModeSpec::ConstantFlow => Mode::ConstantFlow,
            ModeSpec::Hover => Mode::Hover,
        }
    }
}

/// The controller settings a scenario may change (the rest is `ControllerParams::paper`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSpec {
    /// Mode.
    pub mode: ModeSpec,
    /// Controller rate, Hz. Ours: 100.
    pub rate_hz: f64,
    /// `k_P`, m/s. Paper: 2.5.
    pub k_p_m_s: f64,
    /// `k_I'`, 1/s. Paper: 0.25 (`k_I = k_I' / <p, eta>` at the start).
    pub k_i_prime_1_s: f64,
    /// Flow filter cut-off, Hz (0: off). Ours: 2 (ofcore's default).
    pub flow_cutoff_hz: f64,
    /// Attitude loop natural frequency, rad/s. Ours: 12 (ofcore's `RMAX_OMEGA_N_RAD_S`).
    pub attitude_omega_n_rad_s: f64,
    /// Attitude loop damping. Ours: 0.8.
    pub attitude_zeta: f64,
    /// Tilt limit, rad. Ours: 0.5.
    pub max_tilt_rad: f64,
    /// Use the paper's small-angle inversion of eq (22).
    pub paper_inversion: bool,
    /// Constant-flow order `alpha` on x, 1/s. Paper: 0.15.
    pub flow_ref_x_1_s: f64,
    /// Constant-flow height reference, m; 0 takes the initial height.
    pub height_ref_m: f64,
    /// The flow-bias observer's natural frequency, rad/s (ofcore's `flow_bias_observer`; not
    /// in the paper); 0 flies the paper's law on the measured flow. Ours: 0.5.
    pub flow_bias_omega_rad_s: f64,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            mode: ModeSpec::Tracking,
            rate_hz: 100.0,
            k_p_m_s: 2.5,
            k_i_prime_1_s: 0.25,
            flow_cutoff_hz: 2.0,
            attitude_omega_n_rad_s: f64::from(ofcore::attitude_loop::RMAX_OMEGA_N_RAD_S),
            attitude_zeta: f64::from(ofcore::attitude_loop::RMAX_ZETA),
            max_tilt_rad: 0.5,
            paper_inversion: false,
            flow_ref_x_1_s: 0.15,
            height_ref_m: 0.0,
            flow_bias_omega_rad_s: f64::from(
                ofcore::flow_bias_observer::FlowBiasObserverParams::OURS.omega_rad_s,
            ),
        }
    }
}

/// Which vehicle model flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum VehicleModel {
    /// The rigid body of eq (1) with the attitude loop (23) and actuator lags.
    #[default]
    RigidBody,
    /// The attitude and thrust follow their setpoints at once: the translational dynamics (2).
    IdealAttitude,
}

/// Sensor latencies, s (each a delay on that measurement), and how a late flow sample is
/// derotated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Latency {
    /// IMU, s. Paper: 0.
    pub imu_s: f64,
    /// Flow, s. Paper: 0.
    pub flow_s: f64,
    /// Target detection, s. Paper: 0.
    pub target_s: f64,
    /// An affine flow sample carries the IMU of its own frames (ofcore's `FrameImu`: for
    /// rendered frames the rates averaged over the frame interval, for the noisy sensor the
    /// rates it was formed with; the attitude at the later frame), as PX4's flow messages
    /// carry their integrated gyro, and eq (28) derotates with it. Ours: true. `false`
    /// derotates with the IMU of the step the sample arrives at, as the paper reads eq (28):
    /// the same without flow latency, wrong by the rotation of the delay with it.
    pub flow_frame_imu: bool,
}

impl Default for Latency {
    fn default() -> Self {
        Self {
            imu_s: 0.0,
            flow_s: 0.0,
            target_s: 0.0,
            flow_frame_imu: true,
        }
    }
}

/// Integration and stopping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// RK4 step, s. Ours: 0.001 (1 kHz).
    pub dt_s: f64,
    /// Time limit, s.
    pub t_max_s: f64,
    /// Log period, s (0: every step).
    pub log_every_s: f64,
    /// Stop when the target leaves the field of view (the paper's simulator does).
    pub stop_when_target_leaves_view: bool,
    /// Gravity, m/s^2.
    pub gravity_m_s2: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt_s: 0.001,
            t_max_s: 120.0,
            log_every_s: 0.02,
            stop_when_target_leaves_view: true,
            gravity_m_s2: f64::from(ofcore::STANDARD_GRAVITY_M_S2),
        }
    }
}

/// Injected faults; every draw comes from the scenario's seed (stream `Faults`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Faults {
    /// Probability that a camera frame is lost (no flow sample, no target detection), in [0, 1).
    pub frame_drop_rate: f64,
    /// Probability that a flow sample is an outlier, in [0, 1).
    pub flow_outlier_rate: f64,
    /// Scale of an outlier: a Cauchy draw of this scale added to each flow component, 1/s (for
    /// frame-based sensors it enters `b` as `scale f dt` px).
    pub flow_outlier_scale_1_s: f64,
    /// Probability that the target is in view but not detected in a frame, in [0, 1).
    pub target_dropout_rate: f64,
    /// From this time on the flow sensor repeats its last sample (stuck), s; negative: never.
    pub flow_stuck_after_s: f64,
    /// Obstacles are detected only within this range, m; 0: always (the paper's assumption).
    pub obstacle_detection_range_m: f64,
}

impl Default for Faults {
    fn default() -> Self {
        Self {
            frame_drop_rate: 0.0,
            flow_outlier_rate: 0.0,
            flow_outlier_scale_1_s: 0.0,
            target_dropout_rate: 0.0,
            flow_stuck_after_s: -1.0,
            obstacle_detection_range_m: 0.0,
        }
    }
}

impl Faults {
    fn validate(&self) -> Result<(), (&'static str, &'static str)> {
        let rate = |x: f64| (0.0..1.0).contains(&x);
        if !rate(self.frame_drop_rate)
            || !rate(self.flow_outlier_rate)
            || !rate(self.target_dropout_rate)
        {
            return Err(("faults", "rates must be in [0, 1)"));
        }
        if !(self.flow_outlier_scale_1_s >= 0.0 && self.flow_outlier_scale_1_s.is_finite()) {
            return Err(("faults.flow_outlier_scale_1_s", "must be non-negative"));
        }
        if !self.flow_stuck_after_s.is_finite() {
            return Err((
                "faults.flow_stuck_after_s",
                "must be finite (negative: never)",
            ));
        }
        if !(self.obstacle_detection_range_m >= 0.0 && self.obstacle_detection_range_m.is_finite())
        {
            return Err((
                "faults.obstacle_detection_range_m",
                "must be non-negative (0: always)",
            ));
        }
        Ok(())
    }
}

/// A `min, max, count` range of a sweep axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// First value.
    pub min: f64,
    /// Last value.
    pub max: f64,
    /// Number of values (>= 1).
    pub count: usize,
}

impl Axis {
    /// The `i`-th value.
    pub fn value(&self, i: usize) -> f64 {
        if self.count <= 1 {
            self.min
        } else {
            self.min + (self.max - self.min) * i as f64 / (self.count - 1) as f64
        }
    }
}

/// A grid of initial positions (the field-of-view domain, Fig. 8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// North offsets of the start, m.
    pub x_m: Axis,
    /// East offsets of the start, m.
    pub y_m: Axis,
    /// Height of the start, m.
    pub altitude_m: f64,
}

impl SweepSpec {
    /// Number of starts.
    pub fn len(&self) -> usize {
        self.x_m.count * self.y_m.count
    }

    /// True when the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Start `i` (row-major over x then y), NED, m.
    pub fn start(&self, i: usize) -> [f64; 3] {
        let (ix, iy) = (i / self.y_m.count.max(1), i % self.y_m.count.max(1));
        [self.x_m.value(ix), self.y_m.value(iy), -self.altitude_m]
    }
}

/// A scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (file stem by convention).
    pub name: String,
    /// What it reproduces.
    #[serde(default)]
    pub description: String,
    /// The seed of every random draw.
    #[serde(default)]
    pub seed: u64,
    /// Initial state.
    pub initial: Initial,
    /// Target.
    #[serde(default)]
    pub target: Target,
    /// Obstacles (at most [`CAPACITY`]).
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Merge intersecting influence spheres (Assumption 4) instead of refusing them.
    #[serde(default)]
    pub merge_obstacles: bool,
    /// Controller.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// Vehicle model.
    #[serde(default)]
    pub vehicle_model: VehicleModel,
    /// Vehicle parameters.
    #[serde(default)]
    pub vehicle: VehicleParams,
    /// Wind.
    #[serde(default)]
    pub wind: WindParams,
    /// Camera.
    #[serde(default)]
    pub camera: CameraParams,
    /// IMU.
    #[serde(default)]
    pub imu: ImuParams,
    /// Flow sensor.
    #[serde(default)]
    pub flow: FlowSensorMode,
    /// Target and obstacle detection noise.
    #[serde(default)]
    pub detection: DetectionParams,
    /// Latencies.
    #[serde(default)]
    pub latency: Latency,
    /// Integration.
    #[serde(default)]
    pub sim: SimParams,
    /// A sweep of initial positions, for `ofsim sweep`.
    #[serde(default)]
    pub sweep: Option<SweepSpec>,
    /// Injected faults.
    #[serde(default)]
    pub faults: Faults,
}

fn err(file: &str, key: Option<&str>, reason: impl Into<String>) -> ScenarioError {
    ScenarioError {
        file: file.into(),
        key: key.map(str::to_owned),
        reason: reason.into(),
    }
}

/// Split command-line `KEY=VALUE` overrides (`--set`).
pub fn parse_set_args(args: &[String]) -> Result<Vec<(String, String)>, String> {
    args.iter()
        .map(|s| {
            s.split_once('=')
                .map(|(k, v)| (k.trim().to_owned(), v.trim().to_owned()))
                .ok_or_else(|| format!("--set `{s}`: expected KEY=VALUE"))
        })
        .collect()
}

/// The obstacles as the renderer draws them: spheres of their collision radius.
pub fn obstacle_spheres(obstacles: &[Obstacle]) -> Vec<crate::render::Sphere> {
    obstacles
        .iter()
        .map(|o| crate::render::Sphere {
            center_ned_m: o.center(),
            radius_m: o.collision_radius_m,
        })
        .collect()
}

/// Set `key` (dotted) of a TOML table to `value` (TOML syntax; a bare word is a string).
pub fn set_override(table: &mut toml::Table, key: &str, value: &str) -> Result<(), String> {
    let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_owned()));
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts
        .pop()
        .filter(|s| !s.is_empty())
        .ok_or_else(|| format!("empty key in override `{key}`"))?;
    let mut t = table;
    for p in parts {
        let entry = t
            .entry(p.to_owned())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` in `{key}` is not a table"))?;
    }
    t.insert(last.to_owned(), parsed);
    Ok(())
}

impl Scenario {
    /// Parse TOML text; `file` names it in errors. `overrides` are `key=value` pairs applied
    /// before parsing.
    pub fn from_toml(
        text: &str,
        file: &str,
        overrides: &[(String, String)],
    ) -> Result<Self, ScenarioError> {
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| err(file, None, e.to_string()))?;
        for (k, v) in overrides {
            set_override(&mut table, k, v).map_err(|e| err(file, Some(k), e))?;
        }
        let s: Scenario = table
            .try_into()
            .map_err(|e: toml::de::Error| err(file, None, e.message().to_owned()))?;
        s.validate(file)?;
        Ok(s)
    }

    /// Read and parse a scenario file.
    pub fn load(path: &Path, overrides: &[(String, String)]) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(&file, None, format!("cannot read: {e}")))?;
        Self::from_toml(&text, &file, overrides)
    }

    /// Check ranges, the sampling rates and Assumptions 2 and 4.
    pub fn validate(&self, file: &str) -> Result<(), ScenarioError> {
        let finite3 = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
        let i = &self.initial;
        if !finite3(&i.position_ned_m)
            || !finite3(&i.velocity_ned_m_s)
            || !finite3(&i.attitude_rpy_rad)
        {
            return Err(err(file, Some("initial"), "values must be finite"));
        }
        if -i.position_ned_m[2] <= SKID_HEIGHT_M {
            return Err(err(
                file,
                Some("initial.position_ned_m"),
                format!(
                    "start must be above the skid height ({SKID_HEIGHT_M} m): z < -{SKID_HEIGHT_M}"
                ),
            ));
        }
        if i.attitude_rpy_rad[0].abs() >= 1.2 || i.attitude_rpy_rad[1].abs() >= 1.2 {
            return Err(err(
                file,
                Some("initial.attitude_rpy_rad"),
                "roll and pitch must be below 1.2 rad",
            ));
        }
        let t = &self.target.position_ned_m;
        if !finite3(t) || t[2] != 0.0 {
            return Err(err(
                file,
                Some("target.position_ned_m"),
                "the target sits on the ground: z must be 0",
            ));
        }
        if self.obstacles.len() > CAPACITY {
            return Err(err(
                file,
                Some("obstacles"),
                format!("at most {CAPACITY} obstacles (ofcore's capacity)"),
            ));
        }
        for (k, o) in self.obstacles.iter().enumerate() {
            let key = format!("obstacles[{k}]");
            let ok = finite3(&o.position_ned_m)
                && o.collision_radius_m >= 0.0
                && o.influence_radius_m > o.collision_radius_m
                && o.influence_radius_m.is_finite()
                && o.k_o_m_s2 >= 0.0
                && o.k_o_m_s2.is_finite();
            if !ok {
                return Err(err(
                    file,
                    Some(&key),
                    "needs a finite position, 0 <= collision radius < influence radius, k_o >= 0",
                ));
            }
        }
        let c = &self.controller;
        let pos = |x: f64| x > 0.0 && x.is_finite();
        for (name, v) in [
            ("controller.rate_hz", c.rate_hz),
            ("controller.k_p_m_s", c.k_p_m_s),
            ("controller.k_i_prime_1_s", c.k_i_prime_1_s),
            (
                "controller.attitude_omega_n_rad_s",
                c.attitude_omega_n_rad_s,
            ),
            ("controller.attitude_zeta", c.attitude_zeta),
            ("controller.max_tilt_rad", c.max_tilt_rad),
            ("sim.dt_s", self.sim.dt_s),
            ("sim.t_max_s", self.sim.t_max_s),
            ("sim.gravity_m_s2", self.sim.gravity_m_s2),
        ] {
            if !pos(v) {
                return Err(err(file, Some(name), "must be a positive finite number"));
            }
        }
        if !(c.flow_cutoff_hz >= 0.0 && c.height_ref_m >= 0.0 && c.flow_ref_x_1_s.is_finite()) {
            return Err(err(
                file,
                Some("controller"),
                "flow_cutoff_hz and height_ref_m must be >= 0",
            ));
        }
        if !(c.flow_bias_omega_rad_s >= 0.0 && c.flow_bias_omega_rad_s <= 100.0) {
            return Err(err(
                file,
                Some("controller.flow_bias_omega_rad_s"),
                "must be in [0, 100] rad/s (0 disables the observer)",
            ));
        }
        self.vehicle
            .validate()
            .map_err(|e| err(file, Some("vehicle"), e))?;
        self.camera
            .validate()
            .map_err(|e| err(file, Some("camera"), e))?;
        self.steps_per("controller.rate_hz", c.rate_hz, file)?;
        self.steps_per("camera.rate_hz", self.camera.rate_hz, file)?;
        for (name, v) in [
            ("latency.imu_s", self.latency.imu_s),
            ("latency.flow_s", self.latency.flow_s),
            ("latency.target_s", self.latency.target_s),
            ("imu.attitude_noise_rad", self.imu.attitude_noise_rad),
            ("imu.gyro_noise_rad_s", self.imu.gyro_noise_rad_s),
            ("imu.gyro_bias_sigma_rad_s", self.imu.gyro_bias_sigma_rad_s),
            ("detection.target_noise_px", self.detection.target_noise_px),
            ("wind.gust_sigma_m_s", self.wind.gust_sigma_m_s),
            ("sim.log_every_s", self.sim.log_every_s),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(err(
                    file,
                    Some(name),
                    "must be a non-negative finite number",
                ));
            }
        }
        if let FlowSensorMode::Vision { pixel_noise, .. } = &self.flow {
            if !(pixel_noise >= &0.0 && pixel_noise.is_finite()) {
                return Err(err(file, Some("flow.pixel_noise"), "must be non-negative"));
            }
        }
        if let FlowSensorMode::Noisy {
            paper_f_px,
            paper_frame_dt_s,
            ..
        } = self.flow
        {
            if !(pos(paper_f_px) && pos(paper_frame_dt_s)) {
                return Err(err(
                    file,
                    Some("flow"),
                    "paper_f_px and paper_frame_dt_s must be positive",
                ));
            }
        }
        if let Some(s) = &self.sweep {
            if s.x_m.count == 0
                || s.y_m.count == 0
                || !pos(s.altitude_m)
                || s.altitude_m <= SKID_HEIGHT_M
            {
                return Err(err(
                    file,
                    Some("sweep"),
                    "counts must be >= 1 and the altitude above the skid height",
                ));
            }
        }
        self.faults
            .validate()
            .map_err(|(key, reason)| err(file, Some(key), reason))?;
        self.controller_params()
            .map_err(|(key, reason)| err(file, Some(&key), reason))?;
        Ok(())
    }

    fn steps_per(&self, key: &str, rate_hz: f64, file: &str) -> Result<usize, ScenarioError> {
        let n = 1.0 / (rate_hz * self.sim.dt_s);
        if n < 0.999 || (n - n.round()).abs() > 1e-6 * n {
            return Err(err(
                file,
                Some(key),
                format!("1 / ({key} * sim.dt_s) must be a whole number of steps, got {n}"),
            ));
        }
        Ok(n.round() as usize)
    }

    /// Physics steps per controller step.
    pub fn controller_every(&self) -> usize {
        (1.0 / (self.controller.rate_hz * self.sim.dt_s))
            .round()
            .max(1.0) as usize
    }

    /// Physics steps per camera frame.
    pub fn camera_every(&self) -> usize {
        (1.0 / (self.camera.rate_hz * self.sim.dt_s))
            .round()
            .max(1.0) as usize
    }

    /// The influence spheres after the Assumption 2/4 checks (merged if asked), with their
    /// `k_o` (the largest of a merged group's).
    pub fn influence_spheres(&self) -> Result<Vec<(InfluenceSphere, f64)>, (String, String)> {
        let start = to_f32(&self.initial.position_ned_m);
        let target = to_f32(&self.target.position_ned_m);
        let mut spheres: Vec<InfluenceSphere> = self
            .obstacles
            .iter()
            .map(|o| InfluenceSphere {
                center_ned_m: to_f32(&o.position_ned_m),
                radius_m: o.influence_radius_m as f32,
            })
            .collect();
        let policy = if self.merge_obstacles {
            MergePolicy::Merge
        } else {
            MergePolicy::Refuse
        };
        let n = check_influence_spheres(&start, &target, &mut spheres, policy)
            .map_err(|e| ("obstacles".to_owned(), e.to_string()))?;
        spheres.truncate(n);
        let k_o_max = self
            .obstacles
            .iter()
            .map(|o| o.k_o_m_s2)
            .fold(0.0, f64::max);
        Ok(spheres
            .into_iter()
            .map(|s| {
                // Each merged sphere keeps the largest k_o of the obstacles it holds.
                let k = self
                    .obstacles
                    .iter()
                    .filter(|o| s.contains(&to_f32(&o.position_ned_m)))
                    .map(|o| o.k_o_m_s2)
                    .fold(0.0, f64::max);
                (s, if k > 0.0 { k } else { k_o_max })
            })
            .collect())
    }

    /// ofcore's parameters for this scenario; the error is `(key, reason)`.
    pub fn controller_params(&self) -> Result<ControllerParams<CAPACITY>, (String, String)> {
        let c = &self.controller;
        let mut p = ControllerParams::<CAPACITY>::paper();
        p.mass_kg = self.vehicle.mass_kg as f32;
        p.gravity_m_s2 = self.sim.gravity_m_s2 as f32;
        p.k_p_m_s = c.k_p_m_s as f32;
        p.k_i = IntegralGain::FromLineOfSight {
            k_i_prime_1_s: c.k_i_prime_1_s as f32,
            min_cos_line_of_sight: 0.1,
        };
        p.flow_cutoff_hz = c.flow_cutoff_hz as f32;
        p.flow_bias.omega_rad_s = c.flow_bias_omega_rad_s as f32;
        let j = self.vehicle.inertia_kg_m2;
        p.attitude_gains = ofcore::attitude_loop::AttitudeGains::from_response(
            &ofcore::Vec3::new(j[0] as f32, j[1] as f32, j[2] as f32),
            c.attitude_omega_n_rad_s as f32,
            c.attitude_zeta as f32,
        );
        p.command.max_tilt_rad = c.max_tilt_rad as f32;
        p.command.max_thrust_n = self.vehicle.max_thrust_n as f32;
        if c.paper_inversion {
            p.command.inversion = Inversion::Paper;
        }
        p.affine.f_px = self.camera.f_px as f32;
        p.constant_flow.flow_ref_x_1_s = c.flow_ref_x_1_s as f32;
        p.constant_flow.height_ref_m = if c.height_ref_m > 0.0 {
            c.height_ref_m as f32
        } else {
            -self.initial.position_ned_m[2] as f32
        };
        let start = V3::from(self.initial.position_ned_m);
        for (slot, (sphere, k_o)) in p.obstacles.iter_mut().zip(self.influence_spheres()?) {
            let d0 = (V3::new(
                f64::from(sphere.center_ned_m.x),
                f64::from(sphere.center_ned_m.y),
                f64::from(sphere.center_ned_m.z),
            ) - start)
                .norm();
            *slot = ObstacleParams {
                enabled: true,
                alpha: (f64::from(sphere.radius_m) / d0) as f32,
                k_o_m_s2: k_o as f32,
            };
        }
        p.validate()
            .map_err(|e| ("controller".to_owned(), e.to_string()))?;
        Ok(p)
    }
}

fn to_f32(v: &[f64; 3]) -> ofcore::Vec3 {
    ofcore::Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = "name = \"t\"\n[initial]\nposition_ned_m = [20.0, 20.0, -20.0]\n";

    #[test]
    fn minimal_scenario_is_the_papers_defaults() {
        let s = Scenario::from_toml(MIN, "t.toml", &[]).unwrap();
        assert_eq!(s.controller.k_p_m_s, 2.5);
        assert_eq!(s.controller_every(), 10);
        assert_eq!(s.camera_every(), 40);
    }

    #[test]
    fn errors_name_the_file_the_key_and_the_reason() {
        let e = Scenario::from_toml(&format!("{MIN}bogus = 1\n"), "x.toml", &[]).unwrap_err();
        assert!(
            e.to_string().starts_with("x.toml") && e.to_string().contains("bogus"),
            "{e}"
        );
        let e =
            Scenario::from_toml(MIN, "x.toml", &[("sim.dt_s".into(), "-1".into())]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("sim.dt_s"));
        let e = Scenario::from_toml(
            MIN,
            "x.toml",
            &[("controller.rate_hz".into(), "300".into())],
        )
        .unwrap_err();
        assert!(e.reason.contains("whole number"), "{e}");
        let e = Scenario::from_toml(
            MIN,
            "x.toml",
            &[("target.position_ned_m".into(), "[0, 0, -1]".into())],
        )
        .unwrap_err();
        assert_eq!(e.key.as_deref(), Some("target.position_ned_m"));
        let e = Scenario::from_toml(
            MIN,
            "x.toml",
            &[("controller.mode".into(), "fly_to_the_moon".into())],
        )
        .unwrap_err();
        assert!(e.reason.contains("unknown variant"), "{e}");
        let e = Scenario::from_toml(
            MIN,
            "x.toml",
            &[("controller.flow_bias_omega_rad_s".into(), "-0.5".into())],
        )
        .unwrap_err();
        assert_eq!(e.key.as_deref(), Some("controller.flow_bias_omega_rad_s"));
        let off = Scenario::from_toml(
            MIN,
            "x.toml",
            &[("controller.flow_bias_omega_rad_s".into(), "0".into())],
        )
        .unwrap();
        assert_eq!(off.controller_params().unwrap().flow_bias.omega_rad_s, 0.0);
    }

    #[test]
    fn broken_assumptions_are_refused() {
        // An obstacle whose influence sphere holds the target (Assumption 2/4)
        let text = format!("{MIN}[[obstacles]]\nposition_ned_m = [0.0, 0.0, -0.3]\n");
        let e = Scenario::from_toml(&text, "a.toml", &[]).unwrap_err();
        assert!(e.reason.contains("Assumption"), "{e}");
        // Two intersecting spheres, refused unless merged
        let text = format!(
            "{MIN}[[obstacles]]\nposition_ned_m = [5.0, 5.0, -5.0]\n[[obstacles]]\nposition_ned_m = [5.5, 5.0, -5.0]\n"
        );
        let e = Scenario::from_toml(&text, "b.toml", &[]).unwrap_err();
        assert!(e.reason.contains("Assumption 4"), "{e}");
        let s = Scenario::from_toml(
            &text,
            "b.toml",
            &[("merge_obstacles".into(), "true".into())],
        )
        .unwrap();
        let p = s.controller_params().unwrap();
        assert!(p.obstacles[0].enabled && !p.obstacles[1].enabled);
    }
}
